# Bad input: a NaN force.
name: bad_sequence
model: double_wishbone.yaml
reports:
  - lateral_steer
base:
  Fz_N: .nan  # <-- error
phases:
  - name: static
    steps:
      - {label: static}
  - name: lateral
    load_at: contact_patch
    sweep:
      Fy_N: {from: -4000, to: 4000, steps: 17}
    up_down: true
