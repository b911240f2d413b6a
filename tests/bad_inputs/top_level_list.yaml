# Bad input: a list instead of a mapping at the top.
- name: bad_case  # <-- error
- side: left
