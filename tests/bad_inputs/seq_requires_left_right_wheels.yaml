# Bad input: an axle test (one left and one right wheel) on a single corner.
name: bad_sequence
model: macpherson.yaml
requires:
  left_right_wheels: true  # <-- error
base:
  Fz_N: 4709
phases:
  - name: opposed
    load_at: contact_patch
    sweep:
      left.Fy_N: {from: -1000, to: 1000, steps: 3}
