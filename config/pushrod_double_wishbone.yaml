# A racing-style pushrod double wishbone, LEFT front corner, with an inboard spring on a rocker.
#
# The car: a closed-wheel sports prototype of about 1000 kg with driver (LMP3 / CN class), 42 %
# on the front axle: about 2100 N of static load per front wheel. The bundled sequences apply
# 4709 N, which on this car reads as the static load plus about 2600 N of aerodynamic downforce
# per front wheel at speed (some 1000 kg of total downforce near 250 km/h). Racing cars are set
# up at their at-speed ride height, so the spring preload below makes 4709 N the load at the
# design position. Hardpoints are plausible for the class, not a real car.
#
# The layout (front view, X forward, Y left, Z up):
# - wide-based unequal-length wishbones on spherical bearings (rod ends), the upper shorter;
# - a PUSHROD from the lower wishbone, just inboard of the lower ball joint, up and inboard to a
#   ROCKER on the top of the monocoque near the car's centre line;
# - the rocker turns about its pivot axis (a shaft on two needle bearings), which runs forward
#   and up 6 deg (the monocoque top rises towards the nose);
# - the SPRING (coil-over damper) runs across the top of the footwell from the rocker's lower arm
#   outward to a mount on the monocoque; in bump the rocker turns and compresses it;
# - the rack sits ahead of the axle, its trackrod nearly parallel to the lower wishbone in front
#   view (small bump steer).
#
# Compliance: every part is rigid and every joint a spherical bearing, so the lateral and
# longitudinal compliances come out small (lateral 0.007 mm/kN, lateral camber -0.005 deg/kN,
# longitudinal 0.03 mm/kN). A real car's come mostly from the flex of its upright, hub, wheel and
# wishbones, which this file leaves out (a hub body on a bearing bushing would add it; see
# multilink_5link.yaml). Flex in the pushrod's load path would also lower the motion ratio a little.
#
# How the paper's elements map onto it (Section 2; see docs/rockers_pushrods.md):
# - the rocker is a RIGID ELEMENT on one chassis bushing (its pivot), rigid in translation and in
#   the two rotations across the pivot axis and soft about it; the bushing's local x axis is the
#   pivot axis (orientation_deg);
# - the pushrod and the trackrod are LINK spring rods with a ball joint at each end;
# - the spring is a SPRING spring rod between the rocker and the chassis (the damper in it has no
#   force in a quasi-static test).
#
# Units: mm, N, N*mm, deg. Frame: the paper's vehicle frame, X forward, Y left, Z up, origin at the
# front axle centre. 4 rigid elements + 3 spring rods = 45 unknowns.
name: pushrod_double_wishbone
description: >
  Racing double wishbone, left front: pushrod from the lower wishbone to a rocker near the centre
  line, inboard 250 N/mm spring, spherical bearings, rack ahead of the axle. 4 rigid elements +
  3 spring rods = 45 unknowns.
units: {length: mm, force: N, moment: N*mm, angle: deg}
side: left

hardpoints:
  # Wishbones: 440 mm wide bases for fore-aft stiffness; the upper arm (about 430 mm) is shorter
  # than the lower (about 530 mm), which gives the wheel negative camber in bump. Front-view swing
  # arm about 4.9 m, roll centre near the ground, as on most aero cars.
  UAFc: [200, 300, 470]      # upper wishbone, front chassis pivot
  UARc: [-200, 310, 465]     # upper wishbone, rear chassis pivot
  UAW:  [-15, 730, 520]      # upper ball joint
  LAFc: [220, 230, 120]      # lower wishbone, front chassis pivot
  LARc: [-220, 240, 125]     # lower wishbone, rear chassis pivot
  LAW:  [5, 760, 140]        # lower ball joint (deep in the 18 in wheel)
  # Kingpin LAW -> UAW: 4.5 deg inclination, 3.0 deg caster; at the ground it is 29 mm inboard of
  # the contact patch (scrub radius) and 12 mm ahead of it (mechanical trail).
  TRw:  [120, 745, 170]      # trackrod, steering arm end (115 mm ahead of the kingpin)
  TRc:  [120, 240, 148]      # trackrod, rack end: on the line from the outer point to the front-view
                             # instant centre, at the inboard pivots' line (the 2-D rule for zero
                             # bump steer; in 3-D the bounce sequence gives 2.2 deg/m toe-in)
  # Pushrod: picked up on the lower wishbone 60 mm inboard of the ball joint (a clevis 25 mm above
  # the wishbone), 730 mm long, 39 deg above the horizontal in front view.
  PRw:  [0, 700, 165]        # pushrod, wishbone end
  PRr:  [-6.5, 130, 622]     # pushrod, rocker end: 80 mm from the pivot, square to the pushrod
  # Rocker: pivot 80 mm from the centre line (the right rocker is 160 mm away), on the monocoque
  # top. Its two arms lie in the plane square to the pivot axis (x = -tan(6 deg) * dz from the
  # pivot): pushrod arm 80 mm, spring arm 100 mm, so the rocker multiplies the pushrod's travel by
  # about 1.25 at the spring.
  RP:   [0, 80, 560]         # rocker pivot (on the pivot axis)
  RS:   [10.5, 80, 460]      # rocker, spring end: 100 mm below the pivot
  Sc:   [10.5, 290, 460]     # spring, chassis end on the monocoque: a 210 mm eye-to-eye damper, horizontal
  WC:   [0, 800, 330]        # wheel centre (1600 mm front track)
  CP:   [0, 800, 0]          # contact patch (330 mm loaded radius)

bushing_types:
  # Spherical bearings everywhere else: the ball_joint shorthand (1e5 N/mm, 100 N*mm/deg; the
  # rotational rate is a rod end's friction order and fixes the free spin of the links).
  rocker_pivot:
    # The rocker shaft on two needle bearings 60 mm apart. Local x is the pivot axis
    # (orientation_deg below); rigid in translation and across the axis, and about the axis only
    # the bearings' drag and seals: 50 N*mm/deg, 0.1 % of what the spring puts on the rocker
    # (250 N/mm * (100 mm)^2 = 44 000 N*mm/deg), so it barely adds to the wheel rate.
    x: 1.0e5                 # N/mm, the rigid shorthand's rate
    y: 1.0e5
    z: 1.0e5
    rx: 50                   # N*mm/deg, about the pivot axis: the rocker's one freedom
    ry: 1.0e7                # N*mm/deg, the rigid shorthand's rate
    rz: 1.0e7

# Masses (only the modal analysis uses them: virtual-kc modes, docs/modes.md): kg, centre of mass
# in mm (vehicle frame), inertia tensors about the centre of mass in kg*mm^2, vehicle axes.
bodies:
  upper_arm: {points: [UAFc, UARc, UAW], reference: UAFc,   # steel tube wishbone, 1.2 kg
              inertia: {mass_kg: 1.2, centre_of_mass: [-5, 450, 490], inertia_kgmm2: {xx: 1.2e4, yy: 1.8e4, zz: 2.8e4}}}
  lower_arm: {points: [LAFc, LARc, LAW, PRw], reference: LAFc,   # steel tube wishbone with the pushrod clevis, 1.8 kg
              inertia: {mass_kg: 1.8, centre_of_mass: [0, 470, 130], inertia_kgmm2: {xx: 2.5e4, yy: 3.5e4, zz: 5.5e4}}}
  upright:   {points: [UAW, LAW, TRw, WC, CP], reference: LAW,   # upright 2.5 + hub 1.5 + brake 4 + 18 in wheel and slick 13 kg
              inertia: {mass_kg: 21.0, centre_of_mass: [0, 790, 330], inertia_kgmm2: {xx: 5.5e5, yy: 9.0e5, zz: 5.5e5}}}
  rocker:    {points: [RP, PRr, RS], reference: RP,   # machined aluminium rocker, 0.6 kg
              inertia: {mass_kg: 0.6, centre_of_mass: [0, 80, 550], inertia_kgmm2: {xx: 1.5e3, yy: 1.0e3, zz: 1.0e3}}}

spring_rods:
  pushrod:
    role: link
    ends: [PRw, PRr]         # end 1 on the lower wishbone, end 2 on the rocker
    # A 25 x 1.5 mm steel tube: E*A/L = 210 000 N/mm2 * 111 mm2 / 730 mm = 32 000 N/mm.
    axial: {type: linear, rate: 32000}
  spring:
    role: spring
    ends: [Sc, RS]           # end 1 on the chassis, end 2 on the rocker
    # 250 N/mm (1430 lb/in), a usual front spring of the class. The linkage's motion ratio is 0.77
    # mm of spring per mm of wheel travel (0.74 with the rod ends' and pushrod's compliance in
    # series; docs/rockers_pushrods.md), so the wheel rate is about 250 * 0.77^2 = 148 N/mm, plus
    # 5 N/mm from the rocker's rising ratio under the spring force: the bounce sequence reports
    # 148 N/mm. That is a ride frequency of sqrt(148 000 / 214) / (2 pi) = 4.2 Hz on the 214 kg
    # (2100 N) front corner: a stiff aero car, not a ground-effect one.
    # The spring is linear both ways: past about 34 mm of rebound from the design position it goes
    # into tension (a real coil-over's spring would come loose and the damper's droop stop take
    # over). The bundled bounce sequence's +-60 mm is a passenger car's travel, more than this
    # car's; its gradients are fitted over +-20 mm.
    axial: {type: linear, rate: 250}
    # Set so that the design position carries the bundled sequences' 4709 N (see the header): the
    # bounce sequence's pad force at zero travel is 4709 N within 1 N (tests/test_pushrod.py).
    preload: {force_N: 6358}
  trackrod:
    role: trackrod
    ends: [TRc, TRw]         # end 1 on the rack, end 2 on the steering arm
    # A 20 x 2 mm steel tube, 505 mm: 210 000 * 113 / 505 = 47 000 N/mm.
    axial: {type: linear, rate: 47000}

bushings:
  UAFc: {connects: [chassis, upper_arm], at: UAFc, stiffness: ball_joint}
  UARc: {connects: [chassis, upper_arm], at: UARc, stiffness: ball_joint}
  LAFc: {connects: [chassis, lower_arm], at: LAFc, stiffness: ball_joint}
  LARc: {connects: [chassis, lower_arm], at: LARc, stiffness: ball_joint}
  UBJ:  {connects: [upper_arm, upright], at: UAW, stiffness: ball_joint}
  LBJ:  {connects: [lower_arm, upright], at: LAW, stiffness: ball_joint}
  TRc:  {connects: [rack, trackrod], at: TRc, stiffness: ball_joint}      # moves with rack travel
  TRw:  {connects: [trackrod, upright], at: TRw, stiffness: ball_joint}
  PRw:  {connects: [lower_arm, pushrod], at: PRw, stiffness: ball_joint}
  PRr:  {connects: [rocker, pushrod], at: PRr, stiffness: ball_joint}
  rocker_pivot:
    connects: [chassis, rocker]
    at: RP
    stiffness: rocker_pivot
    # X1Z2Y3 angles (deg) of the local frame: a rotation of -6 deg about Y turns local x to
    # [cos 6, 0, sin 6], the pivot axis (forward and 6 deg up).
    orientation_deg: [0, -6, 0]
  Sc:   {connects: [chassis, spring], at: Sc, stiffness: ball_joint}      # damper eye, spherical bearing
  RS:   {connects: [rocker, spring], at: RS, stiffness: ball_joint}

rack: {axis: [0, 1, 0]}      # rack travel moves the TRc anchor along +Y
# The steering (kingpin) axis: the upper and lower ball joints (4.5 deg inclination, 3.0 deg caster).
wheel: {carrier: upright, centre: WC, contact_patch: CP, radius_mm: 330, width_mm: 300, steering_axis: [UAW, LAW]}

# Vehicle data for anti-dive / anti-lift (assumed: a 1000 kg prototype, 2750 mm wheelbase, low
# centre of mass, outboard brakes with a front bias of 60 %, rear-wheel drive). Only the
# anti-feature channels use them.
vehicle:
  wheelbase_mm: 2750
  cg_height_mm: 300
  brake_front_fraction: 0.6
  brakes: outboard
  drive_front_fraction: 0.0   # rear-wheel drive
