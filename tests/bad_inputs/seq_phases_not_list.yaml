# Bad input: phases as a mapping instead of a list.
name: bad_sequence
phases:  # <-- error
  static: {steps: [{label: static}]}
