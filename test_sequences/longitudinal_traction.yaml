# Longitudinal (traction) force compliance test.
#
# What a physical K&C rig does: body clamped, static wheel load held by the wheel pad, and a
# longitudinal force applied at the wheel centre (through a hub adaptor / with the brakes off),
# which is how a drive force reaches the wheel of a car whose drive shafts react the drive
# torque: no brake-torque reaction on the upright, unlike the braking test. The rig reports
# traction steer (toe per kN of traction force) and the longitudinal compliance at the wheel
# centre from a straight-line fit over +-1 kN. 4 kN is about 0.5 g of acceleration on this wheel.
name: longitudinal_traction
description: >
  Longitudinal force at the wheel centre from -2 kN to +4 kN (traction) and back, static wheel
  load held (1600 kg car, front wheel 4709 N).
model: double_wishbone.yaml
reports:
  - traction_steer             # toe-in per kN of traction force at the wheel centre, deg/kN
  - longitudinal_compliance    # reported as longitudinal_compliance_mm_per_kN@Fx_wc_N
base:
  Fz_N: 4709                   # static front wheel load at the contact patch, N
phases:
  - name: static
    steps:
      - {label: static}
  - name: traction
    description: force at the wheel centre, up and back down
    sweep:
      Fx_wc_N: {from: -2000, to: 4000, steps: 13}   # 500 N steps
    up_down: true
