# Bad input: the same sweep bound twice in the second phase (the path has a list index).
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
      Fy_N:
        from: -4000
        to: 4000
        from: -3000  # <-- error
        steps: 17
    up_down: true
