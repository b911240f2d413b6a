# Bad input: a bushing_scale parameter on a group the model lacks.
name: bad_sequence
model: double_wishbone.yaml
reports:
  - lateral_steer
parameters:
  K:
    bushing_scale: {group: chasis}  # <-- error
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
