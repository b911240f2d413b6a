# Parallel lateral force test of an axle with a steering system, the steering wheel FREE.
#
# What a physical K&C rig does: as lateral_parallel, but the steering robot lets the wheel go (the
# rig's "wheel free" mode: it holds the steering-wheel torque at swt_Nm, here zero). The rack then
# finds its own place: the trackrods' push is held only by what steers the wheels back (the
# bushings' torsional rates and the wheel load's self-centring), so the lateral steer is the
# free-wheel compliance steer, and the steering-wheel angle it turns is the channel
# steering.wheel_angle_deg (docs/steering.md).
name: lateral_parallel_free
description: >
  Lateral force at both contact patches in the same direction, -1 kN to +1 kN and back, static
  wheel loads held (4709 N per wheel), the steering wheel free (no torque on it).
model: double_wishbone_axle_steering.yaml
requires: {left_right_wheels: true, steering_system: true}
reports:
  - lateral_steer
  - axle_lateral_steer
  - rack_lateral_compliance    # the rack's free travel per kN
base:
  Fz_N: 4709                   # static load on every wheel, N
  swt_Nm: 0                    # the wheel free, no torque on it: the rig's free-wheel mode
phases:
  - name: static
    steps:
      - {label: static}
  - name: lateral
    load_at: contact_patch
    sweep:
      Fy_N: {from: -1000, to: 1000, steps: 9}
    up_down: true
