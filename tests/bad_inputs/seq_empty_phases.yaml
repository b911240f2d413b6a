# Bad input: an empty list of phases.
name: bad_sequence
model: double_wishbone.yaml
reports:
  - lateral_steer
base:
  Fz_N: 4709
phases: []  # <-- error
