# Lateral force compliance test.
#
# What a physical K&C rig (ABD SPMM, MTS) does: the body is clamped to the rig, the wheel stands
# on a wheel pad that holds the static wheel load, and the pad's lateral actuator pushes the
# contact patch sideways, first inward and then outward and back (both directions, loading and
# unloading, so any hysteresis shows). The rig reports the steer and camber compliance (deg/kN)
# and the lateral compliance at the wheel centre (mm/kN) from a straight-line fit over +-1 kN
# around zero lateral force. 4 kN is about 0.8 g of cornering on this wheel.
name: lateral
description: >
  Lateral force at the contact patch, -4 kN to +4 kN and back, static wheel load held
  (1600 kg car, front wheel 4709 N as in the paper's Table 4, case 1).
model: double_wishbone.yaml
reports:
  - lateral_steer          # toe-in per kN of outward force, deg/kN
  - lateral_camber         # camber per kN of outward force, deg/kN
  - lateral_compliance     # outward wheel-centre displacement per kN, mm/kN
  - lateral_compliance_cp  # outward contact-patch displacement per kN, mm/kN
  - scrub_change           # scrub radius change per kN of outward force, mm/kN
base:
  Fz_N: 4709               # static front wheel load, N, held throughout
phases:
  - name: static
    description: the wheel pad takes up the static load
    steps:
      - {label: static}
  - name: lateral
    description: lateral force sweep at the contact patch, up and back down
    load_at: contact_patch
    sweep:
      Fy_N: {from: -4000, to: 4000, steps: 17}   # 500 N steps
    up_down: true
