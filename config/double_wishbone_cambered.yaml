# A cambered and toed front corner: the paper's double wishbone (config/double_wishbone.yaml,
# Magri et al. 2024, Tables 1 and 2) with a hub whose spin axis leans 2.5 deg (camber, top
# inward) and turns 0.15 deg (toe-in) at design, as nearly every real wheel does (road cars run
# -0.5 to -2.5 deg of static camber). Everything else is the paper's corner.
#
# The spin axis is declared under `wheel:` (static_camber_deg, static_toe_deg; docs/model_format.md,
# "The wheel's spin axis"): toe, camber, steer and the side view angle are read from that axis as it
# turns with the upright, as Adams/Car and the K&C rigs read them. Without the declaration the
# channels would take the upright's design Y axis, and bump steer would read wrong (README,
# "A cambered wheel").
#
# Units follow the paper: lengths mm, forces N, moments N*mm, angles deg.
# Frame: X forward, Y left, Z up, origin at the front axle centre. This is the LEFT front corner.
name: cambered_double_wishbone
description: >
  The paper's double wishbone (Tables 1 and 2) with -2.5 deg static camber and 0.15 deg static
  toe-in declared on its spin axis; the contact patch lies under the wheel centre in the cambered
  wheel plane. 32 unknowns.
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
  CP:   [0, 764, 0]        # contact patch: on the ground in the cambered wheel plane, 14 mm outboard
                           # of the wheel centre (320 mm * tan(2.5 deg) = 13.97 mm)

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
  trackrod:
    role: trackrod
    end_masses_kg: [0.3, 0.3]   # kg at end 1, end 2
    ends: [TRc, TRw]            # end 1 on the rack, end 2 on the upright
    axial: {type: linear, rate: 5000}  # N/mm (Eq. 94's linear term, 1000 * 5 N)

bushings:
  UAFc: {connects: [chassis, upper_arm], at: UAFc, stiffness: chassis_side}
  UARc: {connects: [chassis, upper_arm], at: UARc, stiffness: chassis_side}
  UAW:  {connects: [upper_arm, upright], at: UAW, stiffness: wheel_side}
  LAFc: {connects: [chassis, lower_arm], at: LAFc, stiffness: chassis_side}
  LARc: {connects: [chassis, lower_arm], at: LARc, stiffness: chassis_side}
  LAW:  {connects: [lower_arm, upright], at: LAW, stiffness: wheel_side}
  TRc:  {connects: [rack, trackrod], at: TRc, stiffness: chassis_side}   # moves with rack travel
  TRw:  {connects: [trackrod, upright], at: TRw, stiffness: wheel_side}
  Sc:   {connects: [chassis, spring], at: Sc, stiffness: chassis_side}
  Sw:   {connects: [lower_arm, spring], at: Sw, stiffness: wheel_side}
# All bushings are oriented like the GRS (Section 4), so orientation_deg is left at [0, 0, 0].

rack: {axis: [0, 1, 0]}         # rack travel moves the TRc anchor along +Y (Eq. 74)
# Steering (kingpin) axis: the upper and the lower ball joint of the upright (virtual_kc.analysis.metrics).
# The spin axis at design, ISO 8855 signs: camber negative top inward, toe positive toe-in.
wheel: {carrier: upright, centre: WC, contact_patch: CP, radius_mm: 320, width_mm: 205, steering_axis: [UAW, LAW],
        static_camber_deg: -2.5, static_toe_deg: 0.15}

# Vehicle data for anti-dive / anti-lift (the paper gives none: assumed values of a C-segment car,
# front-wheel drive, outboard brakes). Only the anti-feature channels use them.
vehicle:
  wheelbase_mm: 2700
  cg_height_mm: 550
  brake_front_fraction: 0.7   # 70 % of the braking force on the front axle
  brakes: outboard
  drive_front_fraction: 1.0   # front-wheel drive
