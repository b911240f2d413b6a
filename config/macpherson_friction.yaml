# The MacPherson corner of config/macpherson.yaml with FRICTION (rate-independent Jenkins
# elements, docs/hysteresis.md) whose limits GROW WITH THE LOAD, as a real strut's and ball joint's do:
# - Lower ball joint, about each axis: 0.5 N*m of preload torque plus mu |F| r with mu = 0.04 and a
#   ball radius of 14 mm (a greased POM/PTFE-lined ball: mu of a few hundredths): 1.5 N*m at the
#   static 1.8 kN joint force, 5.2 N*m at a 6 kN braking force. Service manuals give 1-3.5 N*m of
#   rotating torque for new, unloaded ball joints (see config/double_wishbone_friction.yaml).
# - Strut (the damper's rod guide and piston): 60 N plus 0.06 times its side load: 100 N at the
#   static 663 N side load, 161 N at 4 kN lateral force. The damper makes up to 80 % of a
#   suspension's friction (10.1177/09544070241289270) and its friction grows with the side load the
#   tyre's lateral force puts on it (Deubel and Prokop, 10.1177/10775463221140324); issue 29's range
#   for strut friction is 50-150 N. The 0.06 is an effective coefficient: it carries the guide's
#   and the piston's lever ratio (docs/hysteresis.md).
# Everything else is macpherson.yaml's, so the loops are the friction's alone.
#
# A MacPherson strut front suspension, LEFT front corner, of a C-segment passenger car
# (1600 kg class, about 4.7 kN static front wheel load as in the paper's Table 4).
#
# Hardpoints are plausible, not a real car: they follow the usual MacPherson layout of textbook
# and multibody-template geometry (Reimpell, Stoll & Betzler, "The Automotive Chassis", ch. 1 and 3;
# the MacPherson template of MSC Adams/Car): kingpin inclination about 14 deg, caster about 3 deg,
# small positive scrub radius, tie rod at wheel-centre height ahead of the axle (front steer).
# Bushing rates are typical catalogue orders of magnitude for this class.
#
# Mapping onto the paper's elements (Section 2): the strut is a SPRING ROD from the top mount
# (bushing to the chassis) to the knuckle, where its bushing is RIGID (the strut tube is clamped
# to the knuckle); its axial characteristic is the coil spring plus the bump stop. The lower
# control arm is a RIGID ELEMENT; the tie rod is a spring rod whose inner end moves with the rack.
#
# Units: mm, N, N*mm, deg. Frame: X forward, Y left, Z up, origin at the front axle centre.
name: macpherson_front_left_friction
description: MacPherson strut, L-shaped lower control arm, rack-and-pinion steering, left front; ball joint and strut friction.
units: {length: mm, force: N, moment: N*mm, angle: deg}
side: left

hardpoints:
  LCA_front:   [60, 350, 180]     # lower control arm front bushing (chassis), axis along X
  LCA_rear:    [-260, 380, 190]   # lower control arm rear bushing (chassis), vertical axis
  LCA_ball:    [0, 700, 150]      # lower ball joint on the knuckle
  strut_top:   [-30, 560, 720]    # top mount (chassis)
  strut_lower: [-10, 640, 330]    # strut clamp on the knuckle
  TR_inner:    [150, 380, 272]    # tie rod inner joint (rack); height set for near-zero bump steer
  TR_outer:    [140, 680, 260]    # tie rod outer ball joint (steering arm)
  WC:          [0, 760, 310]      # wheel centre (wheel radius 310 mm)
  CP:          [0, 760, 0]        # contact patch

bushing_types:
  lca_front:            # axis along X: x is axial, y/z radial; rx torsion, ry/rz conical
    x: 900
    y: 6500
    z: 6500
    rx: 3000
    ry: 40000
    rz: 40000
  lca_rear:             # vertical-axis bushing, soft radially in X for longitudinal compliance
    x: 1800
    y: 3500
    z: 700
    rx: 30000
    ry: 30000
    rz: 3000
  top_mount:            # strut top mount, local z along the strut axis (see orientation_deg)
    x: 1500
    y: 1500
    z: {type: table, interpolation: smooth,       # progressive axial rate (measured-style table)
        points: [[-6, -9000], [-3, -3600], [0, 0], [3, 3600], [6, 9000]]}
    rx: 250             # conical, N*mm/deg (about 0.25 N*m/deg)
    ry: 250
    rz: 5               # the strut bearing turns freely with the steering
  rack_mount:           # tie rod inner joint plus rack housing compliance along the rack (Y)
    x: 100000
    y: 4000
    z: 100000
    rx: 1
    ry: 1
    rz: 1

spring_rods:
  strut:
    role: strut
    end_masses_kg: [1.5, 3.0]   # top mount and upper spring half 1.5 kg; damper tube and lower spring half 3 kg
    ends: [strut_top, strut_lower]
    axial: {type: linear, rate: 28}            # coil spring, N/mm (about 1:1 motion ratio)
    preload: {force_N: 5200}                   # holds the 4.7 kN static wheel load near design height
    friction: {limit_N: 60, rate_N_per_mm: 2000, mu: 0.06}   # the damper's rod friction, 60 N + 0.06 x side load (see the top)
    bump_stop:
      clearance_mm: 55
      curve: {type: polynomial, coefficients: [150, 0, 0, 0, 0.05]}
    rebound_stop:
      clearance_mm: 80
      curve: {type: linear, rate: 2000}
  tie_rod:
    role: trackrod
    end_masses_kg: [0.3, 0.3]   # kg at end 1, end 2
    ends: [TR_inner, TR_outer]
    axial: {type: linear, rate: 30000}         # steel rod, N/mm

# Masses (optional; only `virtual-kc modes` uses them, see docs/modes.md). Not in the paper:
# plausible values for a mid-size car's corner. kg; centre of mass in mm (vehicle frame);
# inertia tensors about the centre of mass in kg*mm^2 (1 kg*m^2 = 1e6 kg*mm^2), vehicle axes.
bodies:
  lower_arm: {points: [LCA_front, LCA_rear, LCA_ball], reference: LCA_front,   # pressed steel arm, 2.5 kg
              inertia: {mass_kg: 2.5, centre_of_mass: [-67, 477, 173], inertia_kgmm2: {xx: 3.0e4, yy: 2.0e4, zz: 4.5e4}}}
  knuckle:   {points: [LCA_ball, strut_lower, TR_outer, WC, CP], reference: LCA_ball,   # knuckle 3 + hub 2 + disc and caliper 5 + wheel and tyre 14 kg
              inertia: {mass_kg: 24.0, centre_of_mass: [0, 735, 310], inertia_kgmm2: {xx: 6.0e5, yy: 1.0e6, zz: 6.0e5}}}

bushings:
  LCA_front: {connects: [chassis, lower_arm], at: LCA_front, stiffness: lca_front}
  LCA_rear:  {connects: [chassis, lower_arm], at: LCA_rear, stiffness: lca_rear}
  LCA_ball:  {connects: [lower_arm, knuckle], at: LCA_ball, stiffness: ball_joint,   # ball joint, 0.5 N*m + 0.04 |F| 14 mm
              friction: {rx: {limit_Nmm: 500, rate_Nmm_per_deg: 20000, mu: 0.04, radius_mm: 14},
                         ry: {limit_Nmm: 500, rate_Nmm_per_deg: 20000, mu: 0.04, radius_mm: 14},
                         rz: {limit_Nmm: 500, rate_Nmm_per_deg: 20000, mu: 0.04, radius_mm: 14}}}
  strut_top:                                 # local z tilted along the strut axis: 11.6 deg about X, -2.9 deg about Y
    connects: [chassis, strut]
    at: strut_top
    orientation_deg: [11.6, -2.9, 0]
    stiffness: top_mount
  strut_lower: {connects: [strut, knuckle], at: strut_lower, stiffness: rigid}   # clamped strut tube
  TR_inner:  {connects: [rack, tie_rod], at: TR_inner, stiffness: rack_mount}
  TR_outer:  {connects: [tie_rod, knuckle], at: TR_outer, stiffness: ball_joint}

rack: {axis: [0, 1, 0]}
# Steering (kingpin) axis of a MacPherson: the strut top mount (carried by the strut, which is clamped
# to the knuckle) and the lower ball joint.
wheel: {carrier: knuckle, centre: WC, contact_patch: CP, radius_mm: 310, width_mm: 205,
        steering_axis: [strut_top, LCA_ball]}

# Vehicle data for anti-dive / anti-lift (assumed, C-segment front-wheel-drive car, outboard brakes).
vehicle:
  wheelbase_mm: 2650
  cg_height_mm: 540
  brake_front_fraction: 0.7   # 70 % of the braking force on the front axle
  brakes: outboard
  drive_front_fraction: 1.0   # front-wheel drive
