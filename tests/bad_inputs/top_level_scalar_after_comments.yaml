# Bad input: the whole file is one scalar, after comments and a document marker.
# A model file must be a mapping; the error names the scalar's line, not line 1.

---
double_wishbone.yaml  # <-- error
