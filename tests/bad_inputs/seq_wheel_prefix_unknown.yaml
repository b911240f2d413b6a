# A wheel prefix that names no wheel of the model.
name: bad_prefix
model: double_wishbone_axle.yaml
phases:
  - name: lateral
    sweep:
      rear_left.Fy_N: {from: -1000, to: 1000, steps: 3}   # <-- error
