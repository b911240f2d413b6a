# Steering test (toe per rack travel).
#
# What a physical K&C rig does: body clamped, wheels standing on low-friction turntable pads
# that hold the static wheel load, and the steering is driven (by the steering robot or
# the rack directly) from lock to lock. The rig records toe (steer) angle against rack
# travel and reports the steering gain at the straight-ahead (deg/mm) from a straight-line fit
# over +-5 mm. +-30 mm is a fair part of a passenger car's rack stroke (about +-75 mm lock to
# lock), enough for the Ackermann shape of the curve to show.
name: steer
description: >
  Rack travel from -30 mm to +30 mm and back, static wheel load held (front wheel 4709 N).
model: double_wishbone.yaml
reports:
  - toe_per_rack               # toe-in per mm of rack travel towards the wheel's side, deg/mm
  - steering_gain              # road-wheel steer angle (ISO 8855, positive left) per mm of rack travel, deg/mm
  - {name: steering_ratio, window: 5}   # with a steering system: overall ratio on centre, over +-5 mm
base:
  Fz_N: 4709
phases:
  - name: static
    steps:
      - {label: static}
  - name: steer
    sweep:
      rack_mm: {from: -30, to: 30, steps: 25}   # 2.5 mm steps
    up_down: true
