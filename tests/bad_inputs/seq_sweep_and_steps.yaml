# Bad input: a phase with both sweep and steps.
name: bad_sequence
model: double_wishbone.yaml
reports:
  - lateral_steer
base:
  Fz_N: 4709
phases:
  - name: static  # <-- error
    steps:
      - {label: static}
    sweep: {Fy_N: {from: 0, to: 10, steps: 2}}
  - name: lateral
    load_at: contact_patch
    sweep:
      Fy_N: {from: -4000, to: 4000, steps: 17}
    up_down: true
