# Parallel aligning torque test of an axle: the same moment about Z on both contact patches.
#
# What a physical K&C rig does: body clamped, both wheel pads hold the static loads and turn the
# contact patches about the vertical axis with the same moment in the vehicle frame (both wheels
# pushed to steer the same way, as the tyres' aligning torques do in a turn), -200 to +200 N*m and
# back. Per wheel: the compliance steer in the direction of the moment per 100 N*m (the rack is
# held), from fits over +-100 N*m. Mz_Nm unprefixed acts on every wheel.
name: aligning_torque_parallel
description: >
  Moment about Z at both contact patches, the same in the vehicle frame, -200 to +200 N*m and
  back, static wheel loads held (4709 N per wheel), rack held.
model: double_wishbone_axle.yaml
requires: {left_right_wheels: true}   # an axle of one left and one right wheel, whatever its file is called
reports:
  - aligning_torque_steer
  - steering_compliance        # with a steering system: mean road-wheel steer per 100 N*m, the wheel held
base:
  Fz_N: 4709
phases:
  - name: static
    steps:
      - {label: static}
  - name: aligning_torque
    load_at: contact_patch
    sweep:
      Mz_Nm: {from: -200, to: 200, steps: 17}
    up_down: true
