# Bad input: an input in kN.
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
      Fy_kN: {from: -4, to: 4, steps: 17}  # <-- error
    up_down: true
