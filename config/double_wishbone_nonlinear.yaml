# The paper's double wishbone with NONLINEAR bushings, trackrod and bump stop
# (Magri et al. 2024, DOI 10.1115/1.4066092, Section 5, Eq. 90-95). Same hardpoints as
# double_wishbone.yaml (Table 1). Units: mm, N, N*mm, deg. Frame: X forward, Y left, Z up.
#
# Eq. 90, Fb_NL(ub) = (ub o cx)^5 + 1000 * cx o ub o cy, with ub in mm and rad and cx = 1 for
# translations, 180/pi for rotations. Two OCR decisions, taken from the physics and the text:
#  - the exponent is 5 ("a fifth-degree polynomial", and Eq. 94 prints ^5), not 0.5;
#  - with cx = 180/pi the rotational deflection enters in degrees, so in config units (mm, deg)
#    every curve is  F = u^5 + rate * u  with rate = 1000 * cy:
#      translations 1000, 2000, 3000 N/mm (cy = 1, 2, 3 N) and c5 = 1 N/mm^5;
#      chassis-side rotations 1500, 30000, 30000 N*mm/deg (cy = 1.5, 30, 30 N*mm), c5 = 1 N*mm/deg^5;
#      wheel-side rotations one tenth of the chassis side (the text; Eq. 93 as printed is a copy
#      of Eq. 92): 150, 3000, 3000 N*mm/deg, with the same c5 (cy does not multiply the 5th power).
# For small deflections these are the linear model's Table 2 rates, as the paper intends.
name: paper_double_wishbone_nonlinear
description: >
  Double wishbone of Magri et al. 2024, Section 5: fifth-degree bushing curves (Eq. 90),
  nonlinear trackrod (Eq. 94), 60 N/mm spring with a bump stop at 40 mm clearance (Eq. 95).
units: {length: mm, force: N, moment: N*mm, angle: deg}
side: left

hardpoints:            # Table 1, mm
  UAFc: [50, 400, 480]
  UARc: [-180, 420, 470]
  UAW:  [-30, 660, 450]
  LAFc: [0, 300, 210]
  LARc: [-300, 350, 220]
  LAW:  [30, 700, 200]
  TRc:  [120, 400, 460]
  TRw:  [100, 660, 450]
  Sc:   [20, 400, 700]
  Sw:   [0, 600, 180]
  WC:   [0, 750, 320]
  CP:   [0, 750, 0]

bushing_types:
  chassis_side:         # Eq. 91-92
    x:  {type: magri, rate: 1000, c5: 1}     # N/mm, N/mm^5
    y:  {type: magri, rate: 2000, c5: 1}
    z:  {type: magri, rate: 3000, c5: 1}
    rx: {type: magri, rate: 1500, c5: 1}     # N*mm/deg, N*mm/deg^5
    ry: {type: magri, rate: 30000, c5: 1}
    rz: {type: magri, rate: 30000, c5: 1}
  wheel_side:           # Eq. 93 corrected: rotational rates one tenth of the chassis side
    x:  {type: magri, rate: 1000, c5: 1}
    y:  {type: magri, rate: 2000, c5: 1}
    z:  {type: magri, rate: 3000, c5: 1}
    rx: {type: magri, rate: 150, c5: 1}
    ry: {type: magri, rate: 3000, c5: 1}
    rz: {type: magri, rate: 3000, c5: 1}

# Masses (optional; only `virtual-kc modes` uses them, see docs/modes.md). Not in the paper:
# plausible values for a mid-size car's corner. kg; centre of mass in mm (vehicle frame);
# inertia tensors about the centre of mass in kg*mm^2 (1 kg*m^2 = 1e6 kg*mm^2), vehicle axes.
bodies:
  upper_arm: {points: [UAFc, UARc, UAW], reference: UAFc,   # forged steel arm, 1.5 kg
              inertia: {mass_kg: 1.5, centre_of_mass: [-53, 493, 467], inertia_kgmm2: {xx: 1.0e4, yy: 6.0e3, zz: 1.4e4}}}
  lower_arm: {points: [LAFc, LARc, LAW, Sw], reference: LAFc,   # pressed steel arm with the spring seat, 3 kg
              inertia: {mass_kg: 3.0, centre_of_mass: [-90, 450, 210], inertia_kgmm2: {xx: 4.0e4, yy: 2.5e4, zz: 6.0e4}}}
  upright:   {points: [UAW, LAW, TRw, WC, CP], reference: UAW,   # upright 3 + hub and bearing 2 + disc and caliper 5 + wheel and tyre 15 kg
              inertia: {mass_kg: 25.0, centre_of_mass: [0, 730, 320], inertia_kgmm2: {xx: 6.0e5, yy: 1.0e6, zz: 6.0e5}}}

spring_rods:
  spring:
    role: spring
    end_masses_kg: [0.8, 0.8]   # coil spring 1.6 kg, half at each end (kg)
    ends: [Sc, Sw]
    axial: {type: linear, rate: 60}          # Eq. 95: k_s = 60 N/mm
    preload: {force_N: 7200}                 # as in the linear model (see double_wishbone.yaml)
    bump_stop:                               # Eq. 95: ((u - cl)^5 + 1000 (u - cl)) * 0.2 N beyond cl = 40 mm
      clearance_mm: 40
      curve: {type: polynomial, coefficients: [200, 0, 0, 0, 0.2]}
  trackrod:
    role: trackrod
    end_masses_kg: [0.3, 0.3]   # kg at end 1, end 2
    ends: [TRc, TRw]
    axial: {type: magri, rate: 5000, c5: 1}  # Eq. 94: ua^5 + 1000 * 5 * ua

bushings:
  UAFc: {connects: [chassis, upper_arm], at: UAFc, stiffness: chassis_side}
  UARc: {connects: [chassis, upper_arm], at: UARc, stiffness: chassis_side}
  UAW:  {connects: [upper_arm, upright], at: UAW, stiffness: wheel_side}
  LAFc: {connects: [chassis, lower_arm], at: LAFc, stiffness: chassis_side}
  LARc: {connects: [chassis, lower_arm], at: LARc, stiffness: chassis_side}
  LAW:  {connects: [lower_arm, upright], at: LAW, stiffness: wheel_side}
  TRc:  {connects: [rack, trackrod], at: TRc, stiffness: chassis_side}
  TRw:  {connects: [trackrod, upright], at: TRw, stiffness: wheel_side}
  Sc:   {connects: [chassis, spring], at: Sc, stiffness: chassis_side}
  Sw:   {connects: [lower_arm, spring], at: Sw, stiffness: wheel_side}

rack: {axis: [0, 1, 0]}
# Steering (kingpin) axis: the upper and the lower ball joint of the upright (virtual_kc.analysis.metrics).
wheel: {carrier: upright, centre: WC, contact_patch: CP, radius_mm: 320, width_mm: 205, steering_axis: [UAW, LAW]}

# Vehicle data for anti-dive / anti-lift (the paper gives none: assumed values of a C-segment car,
# front-wheel drive, outboard brakes). Only the anti-feature channels use them.
vehicle:
  wheelbase_mm: 2700
  cg_height_mm: 550
  brake_front_fraction: 0.7   # 70 % of the braking force on the front axle
  brakes: outboard
  drive_front_fraction: 1.0   # front-wheel drive
