# The paper's double wishbone (config/double_wishbone.yaml, Magri et al. 2024) with FRICTION:
# rate-independent Jenkins elements (a spring in series with a Coulomb slider, docs/hysteresis.md)
# in the two ball joints of the upright and along the spring/damper unit. Everything else is the
# paper's model, unchanged, so the loops this file shows are the friction's alone.
#
# Where the values come from (plausible values, not measured on the paper's car):
# - Ball joints: the rotating (turning) torque that service manuals specify for new ball joints is
#   1-3.5 N*m, e.g. 1-3.5 N*m for the front lower arm ball joint of a 2009 Kia Optima and
#   1.0-3.4 N*m for the upper arm ball joint of a 2012 Lexus IS F (manufacturer's repair data,
#   https://manuals.autorepairshq.com/Kia/2009/Optima%20L4-2.4L/Repair%20and%20Diagnosis/Specifications/Mechanical%20Specifications/Suspension/Ball%20Joint
#   and https://myvehicle.help/Lexus/2012/IS%20F%20V8-5.0L%20%282UR-GSE%29/Repair%20and%20Diagnosis/Specifications/Mechanical%20Specifications/Suspension/Ball%20Joint).
#   Here 1.5 N*m = 1500 N*mm about each axis of the joints UAW and LAW (the paper models them as
#   the "wheel_side" bushings), with a pre-slip rate of 20000 N*mm/deg (the torque is reached
#   after 0.075 deg: a ball joint sticks until it turns).
# - Spring/damper unit: the damper makes up to 80 % of a suspension's friction
#   (10.1177/09544070241289270) and its friction depends on the tyre's lateral force (Deubel and
#   Prokop, 10.1177/10775463221140324), both as cited by issue 29, whose range for strut friction
#   is 50-150 N. Here 100 N along the spring rod, pre-slip rate 2000 N/mm (0.05 mm of pre-slip).
#   The paper's spring rod is the spring/damper unit between Sc and Sw.
#
# The paper's double wishbone front suspension, linear (Magri, Gadola, Chindamo, Sandrini,
# ASME J. Comput. Nonlinear Dynam. 2024, DOI 10.1115/1.4066092, Section 4, Tables 1 and 2).
# This is the default model of virtual_kc and the one the paper's Tables 6 and 7 validate.
#
# Units follow the paper: lengths mm, forces N, moments N*mm, angles deg.
# Frame: the paper's vehicle frame (GRS): X forward, Y left, Z up, origin at the front axle centre.
# This is the LEFT front corner (the upright is at +Y).
name: paper_double_wishbone_friction
description: >
  Double wishbone of Magri et al. 2024 (Tables 1 and 2), linear bushings, 60 N/mm spring with
  preload, 5000 N/mm trackrod, plus friction: 1.5 N*m in the upright's two ball joints and 100 N
  along the spring/damper unit (Jenkins elements). 3 rigid elements + 2 spring rods = 32 unknowns.
units: {length: mm, force: N, moment: N*mm, angle: deg}
side: left

hardpoints:            # Table 1, mm
  UAFc: [50, 400, 480]     # upper arm, front chassis bushing
  UARc: [-180, 420, 470]   # upper arm, rear chassis bushing
  UAW:  [-30, 660, 450]    # upper arm to upright (wheel side)
  LAFc: [0, 300, 210]      # lower arm, front chassis bushing
  LARc: [-300, 350, 220]   # lower arm, rear chassis bushing
  LAW:  [30, 700, 200]     # lower arm to upright
  TRc:  [120, 400, 460]    # trackrod, rack end
  TRw:  [100, 660, 450]    # trackrod, upright end
  Sc:   [20, 400, 700]     # spring, chassis end
  Sw:   [0, 600, 180]      # spring, lower arm end
  WC:   [0, 750, 320]      # wheel centre
  CP:   [0, 750, 0]        # contact patch (Table 5: loads applied at X 0, Y 750, Z 0)

# Table 2. Translational rates in N/mm, rotational rates in N*mm/deg.
# Decision on the table's rotational unit: the header prints "Nm/deg", but Eq. 92 (the linear term
# of the nonlinear curves, 1000 * cy with cy = 1.5, 30, 30 N*mm) gives 1500 N*mm/deg, and only
# N*mm/deg reproduces Tables 6 and 7 (read as N*m/deg the toe barely moves). So 1500 means
# 1.5 N*m/deg. The wheel-side bushings have one tenth of the chassis-side rotational stiffness
# (Section 4 text; Eq. 93 as printed is a copy of Eq. 92).
bushing_types:
  chassis_side:
    x: 1000
    y: 2000
    z: 3000
    rx: 1500
    ry: 30000
    rz: 30000
  wheel_side:
    x: 1000
    y: 2000
    z: 3000
    rx: 150
    ry: 3000
    rz: 3000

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
    ends: [Sc, Sw]              # end 1 on the chassis, end 2 on the lower arm
    axial: {type: linear, rate: 60}   # N/mm, Section 4 (the same k_s as Eq. 95)
    # The paper does not state the preload. Fitted to Table 7 (Simscape): the dZ of load cases
    # N1-N10 is matched best by a preload near 7.2 kN (about 120 mm of this 60 N/mm spring);
    # N1's dZ = 4.69 mm is very sensitive to it (100 N moves it by about 1.8 mm).
    # See tests/test_paper_tables.py, which prints the comparison.
    preload: {force_N: 7200}
    friction: {limit_N: 100, rate_N_per_mm: 2000}   # the damper's rod friction (see the top)
  trackrod:
    role: trackrod
    end_masses_kg: [0.3, 0.3]   # kg at end 1, end 2
    ends: [TRc, TRw]            # end 1 on the rack, end 2 on the upright
    axial: {type: linear, rate: 5000}  # N/mm (Eq. 94's linear term, 1000 * 5 N)

bushings:
  UAFc: {connects: [chassis, upper_arm], at: UAFc, stiffness: chassis_side}
  UARc: {connects: [chassis, upper_arm], at: UARc, stiffness: chassis_side}
  UAW:  {connects: [upper_arm, upright], at: UAW, stiffness: wheel_side,
         friction: {rx: {limit_Nmm: 1500, rate_Nmm_per_deg: 20000}, ry: {limit_Nmm: 1500, rate_Nmm_per_deg: 20000},
                   rz: {limit_Nmm: 1500, rate_Nmm_per_deg: 20000}}}   # ball joint, 1.5 N*m
  LAFc: {connects: [chassis, lower_arm], at: LAFc, stiffness: chassis_side}
  LARc: {connects: [chassis, lower_arm], at: LARc, stiffness: chassis_side}
  LAW:  {connects: [lower_arm, upright], at: LAW, stiffness: wheel_side,
         friction: {rx: {limit_Nmm: 1500, rate_Nmm_per_deg: 20000}, ry: {limit_Nmm: 1500, rate_Nmm_per_deg: 20000},
                   rz: {limit_Nmm: 1500, rate_Nmm_per_deg: 20000}}}   # ball joint, 1.5 N*m
  TRc:  {connects: [rack, trackrod], at: TRc, stiffness: chassis_side}   # moves with rack travel
  TRw:  {connects: [trackrod, upright], at: TRw, stiffness: wheel_side}
  Sc:   {connects: [chassis, spring], at: Sc, stiffness: chassis_side}
  Sw:   {connects: [lower_arm, spring], at: Sw, stiffness: wheel_side}
# All bushings are oriented like the GRS (Section 4), so orientation_deg is left at [0, 0, 0].

rack: {axis: [0, 1, 0]}         # rack travel moves the TRc anchor along +Y (Eq. 74)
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
