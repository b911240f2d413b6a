# The five-link REAR AXLE with an anti-roll bar (virtual_kc issue 13).
#
# Both corners are config/multilink_5link.yaml (left as it is, right mirrored, suffixes _L / _R).
# The rear wheels are not steered: the toe links' inner joints are fixed to the chassis in the
# corner file, so the axle has no rack travel. The bar is ours: behind the axle, its drop links on
# the spring links 270 mm out from their chassis pivots (a motion ratio of about 0.73 of the wheel
# travel) on 170 mm arms.
# Rate: 6 N*m/deg: 2 * 6e3 N*mm/deg * (180/pi) * (0.73 / 170 mm)^2 = about 13 N/mm of roll
# wheel rate per wheel, a rear bar of a car tuned for understeer (the front bar takes more).
# Units: mm, N, N*mm, deg; frame: X forward, Y left, Z up, origin at the FRONT axle centre.
name: multilink_5link_rear_axle
description: >
  Rear axle of two five-link corners (left as in multilink_5link.yaml, right mirrored) with an
  anti-roll bar on the spring links.
units: {length: mm, force: N, moment: N*mm, angle: deg}

corners:
  rear_left:  {file: multilink_5link.yaml, suffix: _L}
  rear_right: {file: multilink_5link.yaml, mirror: true, suffix: _R}

hardpoints:                     # the bar's points, mm
  ARB_pivot_L: [-3000, 320, 300]  # bar bearing on the rear subframe, left
  ARB_pivot_R: [-3000, -320, 300]
  ARB_arm_L:   [-2830, 600, 300]  # arm end = drop link top joint
  ARB_arm_R:   [-2830, -600, 300]
  ARB_link_L:  [-2830, 600, 163]  # drop link lower joint, on the spring link
  ARB_link_R:  [-2830, -600, 163]

anti_roll_bars:
  rear_bar:
    pivots: [ARB_pivot_L, ARB_pivot_R]
    arm_ends: [ARB_arm_L, ARB_arm_R]
    drop_links:
      - {to: ARB_link_L, body: spring_link_L}
      - {to: ARB_link_R, body: spring_link_R}
    rate_Nm_per_deg: 6
