# A wheel prefix on rack travel, which acts on the whole model.
name: bad_prefix
model: double_wishbone_axle.yaml
phases:
  - name: steer
    sweep:
      left.rack_mm: {from: -10, to: 10, steps: 3}   # <-- error
