# Opposed lateral force test of an axle: both contact patches pushed outward, then inward.
#
# What a physical K&C rig does: body clamped, the lateral actuators of the two wheel pads push in
# opposite directions of the vehicle frame: both outward (left +Y, right -Y), then both inward,
# and back. This isolates each corner's lateral compliance from the body's side force (the rig's
# body restraint carries no net side force). Per wheel: lateral steer, camber and compliance per
# kN of outward force, from fits over +-1 kN. left.Fy_N and right.Fy_N address the wheels of
# each side; swept in lockstep with opposite signs they are opposed.
name: lateral_opposed
description: >
  Lateral force at both contact patches in opposite directions (outward -4 to +4 kN and back),
  static wheel loads held (4709 N per wheel).
model: double_wishbone_axle.yaml
requires: {left_right_wheels: true}   # an axle of one left and one right wheel, whatever its file is called
reports:
  - lateral_steer
  - lateral_camber
  - lateral_compliance
base:
  Fz_N: 4709
phases:
  - name: static
    steps:
      - {label: static}
  - name: lateral
    load_at: contact_patch
    sweep:
      left.Fy_N:  {from: -4000, to: 4000, steps: 17}   # +Y is outward on the left
      right.Fy_N: {from: 4000, to: -4000, steps: 17}   # -Y is outward on the right
    up_down: true
