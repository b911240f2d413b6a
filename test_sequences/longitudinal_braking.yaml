# Longitudinal (braking) force compliance test.
#
# What a physical K&C rig does: body clamped, static wheel load held by the wheel pad, brakes
# applied (the wheel is locked), and the pad's longitudinal actuator pulls the contact patch
# rearward (braking) and pushes it forward. The force acts at the ground, so it carries the
# brake-torque reaction of a real stop. The rig reports brake steer (toe per kN of braking
# force) and the longitudinal compliance (mm/kN) from a straight-line fit over +-1 kN.
# 6 kN is about 0.8 g braking plus a margin on this front wheel (paper Table 4: 4081 N at 0.8 g).
name: longitudinal_braking
description: >
  Longitudinal force at the contact patch from 6 kN braking to 2 kN forward and back,
  static wheel load held (1600 kg car, front wheel 4709 N).
model: double_wishbone.yaml
reports:
  - brake_steer                # toe-in per kN of braking force, deg/kN
  - longitudinal_compliance    # forward wheel-centre displacement per kN of forward force, mm/kN
  - longitudinal_camber        # camber per kN of forward force, deg/kN
base:
  Fz_N: 4709                   # static front wheel load, N
phases:
  - name: static
    steps:
      - {label: static}
  - name: braking
    description: force at the contact patch, braking (negative Fx) to forward and back
    load_at: contact_patch
    sweep:
      Fx_N: {from: -6000, to: 2000, steps: 17}   # 500 N steps
    up_down: true
