# Bad input: a misspelt requirement.
name: bad_sequence
requires: {left_and_right_wheels: true}  # <-- error
phases:
  - name: static
    steps:
      - {label: static}
