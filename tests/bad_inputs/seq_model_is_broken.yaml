# Bad input: a sequence whose model file is itself broken.
name: bad_sequence
model: ../bad_inputs/stiffness_nan.yaml
reports:
  - lateral_steer
base:
  Fz_N: 4709
phases:
  - name: static
    steps:
      - {label: static}
  - name: lateral
    load_at: contact_patch
    sweep:
      Fy_N: {from: -4000, to: 4000, steps: 17}
    up_down: true
