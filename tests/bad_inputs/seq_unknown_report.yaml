# Bad input: a gradient name with a typo.
name: bad_sequence
model: double_wishbone.yaml
reports:
  - lateral_stear  # <-- error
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
