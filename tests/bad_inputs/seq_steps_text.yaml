# Bad input: a step count with a unit.
name: bad_sequence
model: double_wishbone.yaml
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
      Fy_N: {from: -4000, to: 4000, steps: 17 steps}  # <-- error
    up_down: true
