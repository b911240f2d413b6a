double_wishbone.yaml  # <-- error
