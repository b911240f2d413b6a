# Bad input: rack travel on a model without a rack (a rear suspension).
name: bad_sequence
model: multilink_5link.yaml
reports:
  - toe_per_rack
base:
  Fz_N: 4709
phases:
  - name: static
    steps:
      - {label: static}
  - name: lateral
    load_at: contact_patch
    sweep:
      rack_mm: {from: -10, to: 10, steps: 5}  # <-- error
    up_down: true
