# The racing pushrod double wishbone as a FRONT AXLE with a rocker-mounted anti-roll bar
# (virtual_kc issue 13).
#
# Both corners are config/pushrod_double_wishbone.yaml (left as it is, right mirrored, suffixes
# _L / _R); they share the chassis and the rack. The bar is ours, in the usual layout of a
# prototype's front end: a short bar across the monocoque top, 100 mm behind the rocker pivots,
# whose drop links hang from a third arm of each rocker 50 mm inboard of its pivot (so the link
# moves up and down as the rocker turns about its near-longitudinal axis), on 100 mm bar arms.
# The drop link point moves about 0.38 mm per mm of wheel travel (pushrod-to-wheel 0.61 times
# 50 / 80 on the rocker).
# Rate: 50 N*m/deg: 2 * 50e3 N*mm/deg * (180/pi) * (0.38 / 100 mm)^2 = about 80 N/mm of roll
# wheel rate per wheel beside the spring's 148 N/mm: a third of the roll stiffness, the usual
# starting point of a front bar on an aero car.
# Units: mm, N, N*mm, deg; frame: X forward, Y left, Z up, origin at the front axle centre.
name: pushrod_double_wishbone_axle
description: >
  Front axle of two racing pushrod double wishbones (inboard springs on rockers) with an
  anti-roll bar driven by the rockers.
units: {length: mm, force: N, moment: N*mm, angle: deg}

corners:
  front_left:  {file: pushrod_double_wishbone.yaml, suffix: _L}
  front_right: {file: pushrod_double_wishbone.yaml, mirror: true, suffix: _R}

hardpoints:                     # the bar's points, mm
  ARB_pivot_L: [-100, 20, 480]    # bar bearing on the monocoque, left
  ARB_pivot_R: [-100, -20, 480]
  ARB_arm_L:   [0, 30, 480]       # arm end = drop link lower joint, 100 mm ahead of the bar axis
  ARB_arm_R:   [0, -30, 480]
  ARB_link_L:  [0, 30, 560]       # drop link upper joint, on the rocker 50 mm inboard of its pivot
  ARB_link_R:  [0, -30, 560]

anti_roll_bars:
  front_bar:
    pivots: [ARB_pivot_L, ARB_pivot_R]
    arm_ends: [ARB_arm_L, ARB_arm_R]
    drop_links:
      - {to: ARB_link_L, body: rocker_L}
      - {to: ARB_link_R, body: rocker_R}
    rate_Nm_per_deg: 50
