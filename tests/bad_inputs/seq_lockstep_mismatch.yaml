# Bad input: two inputs swept together with different step counts.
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
    sweep:  # <-- error
      Fy_N: {from: -4000, to: 4000, steps: 17}
      Fx_N: {from: 0, to: 1000, steps: 9}
    up_down: true
