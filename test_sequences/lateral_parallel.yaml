# Parallel lateral force test of an axle: both contact patches pushed the same way, as in a turn.
#
# What a physical K&C rig does: body clamped, both wheel pads hold the static wheel loads and
# their lateral actuators push both contact patches in the same direction of the vehicle frame
# (-Y then +Y and back): one wheel is pushed inward, the other outward, as the cornering forces
# of a turn do. Per wheel the rig reports lateral steer and camber (deg per kN of outward force)
# and the lateral compliance (mm/kN), from fits over +-1 kN. Unprefixed Fy_N and Fz_N act on
# every wheel, in the vehicle frame (the same sign on both sides: parallel).
name: lateral_parallel
description: >
  Lateral force at both contact patches in the same direction, -4 kN to +4 kN and back, static
  wheel loads held (4709 N per wheel).
model: double_wishbone_axle.yaml
requires: {left_right_wheels: true}   # an axle of one left and one right wheel, whatever its file is called
reports:
  - lateral_steer
  - lateral_camber
  - lateral_compliance
  - axle_lateral_steer         # the axle's mean ISO steer per kN of lateral force at each wheel, understeer positive
  - steering_lateral_steer     # with a steering system: the share of it the rack's travel gives (docs/steering.md)
  - rack_lateral_compliance    # with a steering system: rack travel per kN (the steering wheel held)
base:
  Fz_N: 4709                   # static load on every wheel, N
phases:
  - name: static
    steps:
      - {label: static}
  - name: lateral
    load_at: contact_patch
    sweep:
      Fy_N: {from: -4000, to: 4000, steps: 17}   # every wheel, the same direction
    up_down: true
