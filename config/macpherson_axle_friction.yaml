# config/macpherson_axle.yaml with the friction corners of config/macpherson_friction.yaml
# (ball joint and strut friction, docs/hysteresis.md); everything else as macpherson_axle.yaml.
#
# A MacPherson FRONT AXLE with an anti-roll bar (virtual_kc issue 13).
#
# Both corners are config/macpherson.yaml: the left one as it is, the right one its mirror image
# (Y -> -Y); every name of a corner gets its suffix (_L, _R). They share the chassis and the rack
# (one rack travel moves both tie rods' inner joints). The bar is ours, in the usual MacPherson
# layout: a bar behind the axle whose drop links stand on the struts (here on the knuckle, which
# carries the strut tube rigidly: 90 mm above the strut clamp), which gives the bar nearly the
# full wheel travel (motion ratio about 0.9) on a short, 185 mm arm.
# Rate: 8 N*m/deg between the arms: 2 * 8e3 N*mm/deg * (180/pi) * (0.9 / 185 mm)^2 = about
# 22 N/mm of roll wheel rate per wheel; with this corner's spring and top mounts the bar takes about
# a third of the axle's roll stiffness (36 %: the roll sequence reports it), as a front bar of a
# front-heavy C-segment car typically does.
# Units: mm, N, N*mm, deg; frame: X forward, Y left, Z up, origin at the front axle centre.
name: macpherson_front_axle_friction
description: >
  Front axle of two MacPherson corners with friction (left as in macpherson_friction.yaml, right
  mirrored) with a strut-mounted anti-roll bar.
units: {length: mm, force: N, moment: N*mm, angle: deg}

corners:
  front_left:  {file: macpherson_friction.yaml, suffix: _L}
  front_right: {file: macpherson_friction.yaml, mirror: true, suffix: _R}

hardpoints:                     # the bar's points, mm
  ARB_pivot_L: [-200, 330, 260]   # bar bearing on the subframe, left
  ARB_pivot_R: [-200, -330, 260]
  ARB_arm_L:   [-15, 625, 280]    # arm end = drop link lower joint
  ARB_arm_R:   [-15, -625, 280]
  ARB_link_L:  [-15, 625, 420]    # drop link upper joint, on the strut (knuckle body)
  ARB_link_R:  [-15, -625, 420]

anti_roll_bars:
  front_bar:
    pivots: [ARB_pivot_L, ARB_pivot_R]
    arm_ends: [ARB_arm_L, ARB_arm_R]
    drop_links:
      - {to: ARB_link_L, body: knuckle_L}
      - {to: ARB_link_R, body: knuckle_R}
    rate_Nm_per_deg: 8            # torsional rate between the arms, N*m/deg
