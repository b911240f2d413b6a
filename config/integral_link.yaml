# An integral-link independent rear suspension, LEFT rear corner (Ford's integral link, as on
# the global CD platform: Zandbergen and Girelli Consolaro, FISITA 2012, the paper's Ref. [6]).
# Rear axle at X = -2750 mm (the paper's Table 3 wheelbase). Hardpoints are plausible, not a
# real car; bushing rates are catalogue orders of magnitude.
#
# Mapping onto the paper's elements (Section 2): "an integral link suspension [is created by]
# attaching a spring rod between the wishbone and the upright". The large lower control arm is a
# RIGID ELEMENT with two chassis bushings, a rear bushing to the knuckle and the spring seat; the
# short vertical INTEGRAL LINK is a SPRING ROD from the lower arm to the knuckle, ahead of the
# wheel centre, that carries the knuckle's wind-up; the camber link and the toe link are spring
# rods to the chassis; the coil spring is a spring rod from the body to the lower arm.
#
# Units: mm, N, N*mm, deg. Frame: X forward, Y left, Z up, origin at the FRONT axle centre.
name: integral_link_rear_left
description: Integral-link rear suspension (lower arm, integral link, camber link, toe link), left rear.
units: {length: mm, force: N, moment: N*mm, angle: deg}
side: left

hardpoints:
  LA_front:  [-2600, 350, 180]   # lower arm front bushing, chassis
  LA_rear:   [-3000, 360, 190]   # lower arm rear bushing, chassis
  LA_knuckle: [-2830, 690, 160]  # lower arm to knuckle bushing, behind the wheel centre
  LA_seat:   [-2800, 560, 170]   # spring seat on the lower arm
  IL_low:    [-2690, 670, 150]   # integral link, lower end (lower arm)
  IL_up:     [-2690, 675, 265]   # integral link, upper end (knuckle)
  CL_c:      [-2790, 420, 430]   # camber link, chassis
  CL_w:      [-2770, 670, 440]   # camber link, knuckle
  TL_c:      [-2930, 380, 250]   # toe link, chassis
  TL_w:      [-2910, 680, 240]   # toe link, knuckle
  S_top:     [-2800, 540, 470]   # spring top, chassis
  WC:        [-2750, 760, 320]   # wheel centre
  CP:        [-2750, 760, 0]     # contact patch

bushing_types:
  arm_front:            # lower arm front bushing, stiff: lateral guidance
    x: 3000
    y: 9000
    z: 5000
    rx: 50000
    ry: 5000
    rz: 50000
  arm_rear:             # lower arm rear bushing, soft along X: longitudinal compliance
    x: 1200
    y: 7000
    z: 4000
    rx: 40000
    ry: 4000
    rz: 40000
  knuckle_bush:         # lower arm to knuckle
    x: 6000
    y: 8000
    z: 6000
    rx: 5000
    ry: 20000
    rz: 20000
  link_end:
    x: 6000
    y: 8000
    z: 6000
    rx: 6000
    ry: 6000
    rz: 6000
  spring_seat:
    x: 1500
    y: 1500
    z: 8000
    rx: 2000
    ry: 2000
    rz: 500

# Masses (optional; only `virtual-kc modes` uses them, see docs/modes.md). Not in the paper:
# plausible values for a mid-size car's corner. kg; centre of mass in mm (vehicle frame);
# inertia tensors about the centre of mass in kg*mm^2 (1 kg*m^2 = 1e6 kg*mm^2), vehicle axes.
bodies:
  lower_arm: {points: [LA_front, LA_rear, LA_knuckle, LA_seat, IL_low], reference: LA_front,   # steel lower arm with the spring seat, 4 kg
              inertia: {mass_kg: 4.0, centre_of_mass: [-2810, 467, 177], inertia_kgmm2: {xx: 5.0e4, yy: 4.0e4, zz: 8.0e4}}}
  knuckle:   {points: [LA_knuckle, IL_up, CL_w, TL_w, WC, CP], reference: LA_knuckle,   # knuckle 4 + hub 2 + disc and caliper 4 + wheel and tyre 15 kg
              inertia: {mass_kg: 25.0, centre_of_mass: [-2750, 735, 310], inertia_kgmm2: {xx: 6.0e5, yy: 1.0e6, zz: 6.0e5}}}

spring_rods:
  integral_link: {role: link, ends: [IL_low, IL_up], axial: 60000, end_masses_kg: [0.2, 0.2]}   # kg at end 1, end 2
  camber_link:   {role: link, ends: [CL_c, CL_w], axial: 100000, end_masses_kg: [0.4, 0.4]}   # kg at end 1, end 2
  toe_link:      {role: trackrod, ends: [TL_c, TL_w], axial: 100000, end_masses_kg: [0.3, 0.3]}   # kg at end 1, end 2
  spring:
    role: spring
    end_masses_kg: [0.8, 0.8]   # coil spring 1.6 kg, half at each end (kg)
    ends: [S_top, LA_seat]
    axial: {type: linear, rate: 60}
    preload: {force_N: 6800}
    bump_stop:
      clearance_mm: 45
      curve: {type: polynomial, coefficients: [250, 0, 0, 0, 0.1]}

bushings:
  LA_front:   {connects: [chassis, lower_arm], at: LA_front, stiffness: arm_front}
  LA_rear:    {connects: [chassis, lower_arm], at: LA_rear, stiffness: arm_rear}
  LA_knuckle: {connects: [lower_arm, knuckle], at: LA_knuckle, stiffness: knuckle_bush}
  IL_low:     {connects: [lower_arm, integral_link], at: IL_low, stiffness: link_end}
  IL_up:      {connects: [integral_link, knuckle], at: IL_up, stiffness: link_end}
  CL_c:       {connects: [chassis, camber_link], at: CL_c, stiffness: link_end}
  CL_w:       {connects: [camber_link, knuckle], at: CL_w, stiffness: link_end}
  TL_c:       {connects: [chassis, toe_link], at: TL_c, stiffness: link_end}
  TL_w:       {connects: [toe_link, knuckle], at: TL_w, stiffness: link_end}
  S_top:      {connects: [chassis, spring], at: S_top, stiffness: spring_seat}
  LA_seat:    {connects: [lower_arm, spring], at: LA_seat, stiffness: spring_seat}

# No steering axis is declared: no two points define it (a virtual kingpin), so the metrics use the
# carrier's instantaneous screw axis under a toe-link lengthening with the spring travel locked.
wheel: {carrier: knuckle, centre: WC, contact_patch: CP, radius_mm: 320, width_mm: 225}

# Vehicle data for anti-lift / anti-squat (assumed: the frame's origin is the front axle centre, so
# this rear axle at X = -2750 gives the wheelbase; rear-wheel drive, outboard brakes).
vehicle:
  wheelbase_mm: 2750
  cg_height_mm: 550
  brake_front_fraction: 0.7   # 70 % of the braking force on the front axle, 30 % here
  brakes: outboard
  drive_front_fraction: 0.0   # rear-wheel drive
