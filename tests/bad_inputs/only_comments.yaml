# Bad input: a file with comments only.
# a model file whose content was deleted
# name: x
