# The paper's double wishbone front axle (config/double_wishbone_axle.yaml) with a STEERING SYSTEM
# (virtual_kc issue 30, docs/steering.md): the rack is a body that slides in a rubber-mounted
# housing, driven through the pinion by the torsion bar and the column, instead of a prescribed
# chassis-fixed anchor. With the steering wheel held (the rig's "wheel locked" mode), a parallel
# lateral or aligning-torque load moves the rack and twists the column; an opposed one does not.
#
# Units: mm, N, N*mm, deg; frame: X forward, Y left, Z up, origin at the axle centre. The corners,
# the bar and the rack axis (+Y) are those of config/double_wishbone_axle.yaml. The steering values
# are not in the paper; they are ours, of the order the steering literature gives for a mid-size car:
#   - c-factor 54 mm of rack per pinion revolution: with this axle's 0.418 deg of road-wheel steer
#     per mm of rack (the steer sequence), 360 / 54 / 0.418 = 15.9:1 overall ratio on centre, the
#     usual 14-18:1 of passenger cars (Pfeffer & Harrer, Steering Handbook, Springer 2017, ch. 6:
#     c-factors of about 40-60 mm/rev);
#   - torsion bar 2 N*m/deg, the usual 1.5-2.5 N*m/deg of an electric or hydraulic power steering's
#     torque sensor (Pfeffer & Harrer ch. 7; Harrer, Pfeffer, Johnston, "Steering feel", 2006);
#   - column and intermediate shaft 25 N*m/deg in series (assumed: a column with two universal
#     joints is an order of magnitude stiffer than the torsion bar);
#   - housing mounts: rubber bushes of 8 kN/mm radially and 3 kN/mm along the rack (assumed, the
#     order of rack-mount bushes; stiff housing mounts are what a sharp on-centre feel asks for).
name: paper_double_wishbone_axle_steering
description: >
  Front axle of two paper double wishbones with an anti-roll bar and a rack-and-pinion steering
  system: rack body in a housing on two rubber mounts, 54 mm/rev pinion, 2 N*m/deg torsion bar,
  25 N*m/deg column. 90 unknowns of config/double_wishbone_axle.yaml + 12 for housing and rack.
units: {length: mm, force: N, moment: N*mm, angle: deg}

corners:
  front_left:  {file: double_wishbone.yaml, suffix: _L}
  front_right: {file: double_wishbone.yaml, mirror: true, suffix: _R}

hardpoints:
  ARB_pivot_L: [-250, 330, 260]
  ARB_pivot_R: [-250, -330, 260]
  ARB_arm_L:   [-50, 520, 320]
  ARB_arm_R:   [-50, -520, 320]
  ARB_link_L:  [-50, 520, 200]
  ARB_link_R:  [-50, -520, 200]
  SG_pinion:   [120, 250, 460]    # where the pinion meshes with the rack, on the rack axis (left-hand drive)
  SG_mount_L:  [150, 300, 440]    # housing mounts on the chassis (cross member), 30 mm ahead of and
  SG_mount_R:  [150, -300, 440]   # 20 mm below the rack axis (the trackrods' inner joints at X 120, Z 460)

anti_roll_bars:
  front_bar:
    pivots: [ARB_pivot_L, ARB_pivot_R]
    arm_ends: [ARB_arm_L, ARB_arm_R]
    drop_links:
      - {to: ARB_link_L, body: lower_arm_L}
      - {to: ARB_link_R, body: lower_arm_R}
    rate_Nm_per_deg: 20

steering:
  pinion: SG_pinion
  housing_mounts: [SG_mount_L, SG_mount_R]
  housing_stiffness:              # each mount, vehicle frame: N/mm, N*mm/deg
    x: 8000                       # radial (fore-aft)
    y: 3000                       # along the rack
    z: 8000                       # radial (vertical)
    rx: 50000
    ry: 50000
    rz: 50000
  c_factor_mm_per_rev: 54         # mm of rack travel per pinion revolution
  torsion_bar_Nm_per_deg: 2.0     # torque sensor's torsion bar
  column_Nm_per_deg: 25           # column and intermediate shaft, in series with the torsion bar
  # boost:                        # power assist: force on the rack (N) against torsion-bar torque (N*m);
  #   type: table                 # default none (a manual rack), e.g. an assist that starts at 1 N*m:
  #   points: [[-6, -9000], [-1, 0], [1, 0], [6, 9000]]
