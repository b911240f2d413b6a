# The paper's double wishbone as a FRONT AXLE with an anti-roll bar (virtual_kc issue 13).
#
# Both corners are config/double_wishbone.yaml (Magri et al. 2024, Tables 1 and 2): the left one as
# it is, the right one its mirror image (Y -> -Y). Every name of a corner gets the corner's suffix
# (UAFc -> UAFc_L, upright -> upright_R, ...), so channels and topics stay unambiguous. The two
# corners share the chassis and the rack: a rack travel moves both trackrods' inner points.
#
# Units: mm, N, N*mm, deg (the paper's); frame: X forward, Y left, Z up, origin at the axle centre.
# The bar is not in the paper: its geometry and rate are ours, chosen so that it takes about a third
# of the axle's roll stiffness, as a front bar of a 1600 kg car typically does:
#   - bar axis along Y, 250 mm behind the axle at 260 mm height, bearings 330 mm either side;
#   - arms 200 mm long, pointing forward, so the drop links (vertical, 120 mm) act 200 mm from
#     the bar axis;
#   - drop links on the lower arms at Y +-520 mm, about half way out (a lever ratio of about 0.53
#     of the wheel travel);
#   - 20 N*m/deg of twist between the arms: 2 * 20e3 N*mm/deg * (180/pi) * (0.53 / 200 mm)^2
#     = about 16 N/mm of roll wheel rate per wheel, beside the spring's 35 N/mm.
name: paper_double_wishbone_axle
description: >
  Front axle of two paper double wishbones (left as in the paper, right mirrored) with an anti-roll
  bar on the lower arms. 2 x 32 unknowns for the corners + 26 for the bar = 90 unknowns.
units: {length: mm, force: N, moment: N*mm, angle: deg}

corners:                        # wheel name -> the corner file it is made of
  front_left:  {file: double_wishbone.yaml, suffix: _L}
  front_right: {file: double_wishbone.yaml, mirror: true, suffix: _R}

hardpoints:                     # the bar's points, mm (the corners bring their own)
  ARB_pivot_L: [-250, 330, 260]   # bar bearing on the chassis, left
  ARB_pivot_R: [-250, -330, 260]
  ARB_arm_L:   [-50, 520, 320]    # arm end = drop link top joint
  ARB_arm_R:   [-50, -520, 320]
  ARB_link_L:  [-50, 520, 200]    # drop link lower joint, on the lower arm
  ARB_link_R:  [-50, -520, 200]

anti_roll_bars:
  front_bar:
    pivots: [ARB_pivot_L, ARB_pivot_R]       # left first; the bar axis is the line through them
    arm_ends: [ARB_arm_L, ARB_arm_R]
    drop_links:                               # from each arm end down to a body of each corner
      - {to: ARB_link_L, body: lower_arm_L}
      - {to: ARB_link_R, body: lower_arm_R}
    rate_Nm_per_deg: 20                       # torsional rate of the bar between the arms, N*m/deg
