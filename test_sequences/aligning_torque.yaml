# Aligning torque compliance test.
#
# What a physical K&C rig does: body clamped, static wheel load held, and the wheel pad's yaw
# actuator twists the contact patch about the vertical axis, both ways, as the tyre's
# self-aligning moment does in cornering. The rig reports the aligning torque compliance steer
# (deg per 100 N*m) from a straight-line fit over +-100 N*m. The paper's cornering cases carry
# 92.6 N*m (Table 4); 200 N*m covers hard cornering.
name: aligning_torque
description: >
  Moment about Z at the contact patch from -200 to +200 N*m and back, static wheel load held
  (1600 kg car, front wheel 4709 N).
model: double_wishbone.yaml
reports:
  - aligning_torque_steer      # steer in the moment's direction per 100 N*m
base:
  Fz_N: 4709
phases:
  - name: static
    steps:
      - {label: static}
  - name: aligning_torque
    sweep:
      Mz_Nm: {from: -200, to: 200, steps: 17}   # 25 N*m steps
    up_down: true
