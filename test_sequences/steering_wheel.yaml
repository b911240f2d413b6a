# Steering-wheel sweep of an axle with a steering system (docs/steering.md): the overall ratio.
#
# What a physical K&C rig does: body clamped, wheels on low-friction turntable pads that hold the
# static wheel loads, and the steering robot turns the steering wheel (the rig's "wheel locked"
# mode: the robot holds the angle it is given) from -90 to +90 deg and back. The rig reports the
# overall steering ratio on centre (steering-wheel angle per deg of the mean road-wheel steer
# angle) from a straight-line fit over +-30 deg, and the steering-wheel torque it takes to turn.
name: steering_wheel
description: >
  Steering-wheel angle from -90 to +90 deg and back, the wheel held at each angle, static wheel
  loads held (4709 N per wheel).
model: double_wishbone_axle_steering.yaml
requires: {left_right_wheels: true, steering_system: true}   # an axle with a steering: block
reports:
  - steering_ratio             # overall ratio on centre, steering-wheel deg per road-wheel deg
base:
  Fz_N: 4709
phases:
  - name: static
    steps:
      - {label: static}
  - name: steer
    sweep:
      swa_deg: {from: -90, to: 90, steps: 25}   # 7.5 deg steps
    up_down: true
