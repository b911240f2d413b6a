# Bad input: a sequence restricted to other models.
name: bad_sequence
model: macpherson.yaml
applies_to: [double_wishbone*.yaml]  # <-- error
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
