# A twist-beam REAR AXLE of a mid-size front-wheel-drive car (virtual_kc issue 30, item 4).
#
# The usual rear of a C-segment FWD car (VW Golf, Opel Astra, Renault Megane class): two trailing
# arms, each pivoting on one rubber bushing in the body, joined by a transverse open-section beam
# welded to them between the pivots and the wheels. In bounce both arms turn together about the
# pivot axis and the beam only turns with them; in roll they turn opposite ways and the beam
# twists (and bends): it is the axle's anti-roll bar. Its shear centre lies behind (and off) the
# pivot axis, so in roll each arm turns about a line from its pivot bushing towards the beam's
# shear centre at mid-track, not about the pivot axis: that tilt of the arm's roll axis gives the
# axle its roll steer and roll camber (Reimpell, Betzler, Stoll: The Automotive Chassis, 2nd ed.,
# Section 1.3.3 "Twist-beam axles"; Heissing, Ersoy: Chassis Handbook, Section 6.3.3.2).
#
# Plausible values, not a real car's: wheelbase 2640 mm (origin at the FRONT axle centre, so the
# rear wheel centres are at X = -2640 mm), rear track 1520 mm, 205/55 R16 tyres (loaded radius
# 300 mm), about 540 kg on the rear axle (2650 N per wheel).
#
# The beam (beams:, docs/model_format.md "Beams"): a pressed steel V profile opening downwards
# (apex up), two legs 100 mm x 6.5 mm at 45 deg from the vertical, 1120 mm long between the welds.
#   - torsion (open thin-walled section, St Venant): J = sum(b t^3 / 3) = 2 * 100 * 6.5^3 / 3
#     = 18 308 mm^4, GJ = 80 770 MPa * J = 1.479e9 N*mm^2 (warping restraint at the welds, which
#     stiffens a real beam by some 10-30 %, is not included);
#   - area A = 2 * 100 * 6.5 = 1300 mm^2, EA = 210 000 MPa * A = 2.73e8 N;
#   - vertical bending (about the horizontal section axis, the section's y here): each leg
#     t b^3 / 12 sin^2(45) = 2.71e5 mm^4, both legs' centroids at one height: I = 5.42e5 mm^4,
#     EI_y = 1.138e11 N*mm^2;
#   - horizontal bending (about the vertical axis, z): 2 * (2.71e5 + 650 * 35.4^2) = 2.17e6 mm^4,
#     EI_z = 4.55e11 N*mm^2;
#   - the shear centre of a V section is its apex, 35 mm above the centroid: the beam's axis (its
#     ends BEAM_L, BEAM_R) runs through the apexes, 180 mm behind the pivot axis and 20 mm above
#     it. The centroid's offset from the shear centre is not modelled (docs/model_format.md).
#   The shear centre's height over the pivot axis sets the sign of the roll steer: 20 mm above
#   gives roll understeer (+0.047 deg/deg), 20 mm below the same oversteer (docs/axles.md).
#   Hand value of the beam's roll stiffness in pure torsion, (t / l)^2 GJ / L with the pads
#   l = 470 mm behind the pivots: (1520 / 470)^2 * 1.479e9 / 1120 = 1.381e7 N*mm/rad = 241 N*m/deg;
#   tests/test_beam.py compares the model with it and with the hinged-arm hand value.
# Pivot bushings: a twist beam's large front bushing, soft longitudinally for ride comfort and
#   stiffer vertically, soft in torsion about its own axis (Y) and moderately stiff in the conical
#   directions (catalogue orders of magnitude, e.g. Chassis Handbook Fig. 6-39: radial 1-3 kN/mm,
#   axial 0.3-0.8 kN/mm).
# Springs: coil springs on seats at the arm-beam junction, 32 N/mm, motion ratio about 0.85:
#   about 23 N/mm of wheel rate from the springs, preloaded by the static wheel load.
#
# Units: mm, N, N*mm, deg. Frame: X forward, Y left, Z up, origin at the FRONT axle centre.
name: twist_beam_axle
description: >
  Twist-beam rear axle of a mid-size FWD car: two trailing arms on pivot bushings, a V-section
  beam (shear centre 180 mm behind and 20 mm above the pivot axis, 2 elements) and coil springs.
  Two arms + spring rods + one beam node: 2 x 6 + 2 x 7 + 6 = 32 unknowns.
units: {length: mm, force: N, moment: N*mm, angle: deg}

hardpoints:
  PIVOT_L:  [-2170, 640, 330]    # trailing-arm pivot bushing centre, left (470 mm ahead of the wheel centre)
  PIVOT_R:  [-2170, -640, 330]
  BEAM_L:   [-2350, 560, 350]    # beam shear centre (V apex) at the left arm's weld
  BEAM_R:   [-2350, -560, 350]
  SEAT_L:   [-2570, 540, 240]    # spring seat on the arm, behind the beam, inboard of the wheel
  SEAT_R:   [-2570, -540, 240]
  TOP_L:    [-2570, 540, 520]    # spring top mount on the body
  TOP_R:    [-2570, -540, 520]
  WC_L:     [-2640, 760, 300]    # wheel centre (the stub axle is bolted to the arm)
  WC_R:     [-2640, -760, 300]
  CP_L:     [-2640, 760, 0]      # contact patch
  CP_R:     [-2640, -760, 0]

bushing_types:
  arm_pivot:            # trailing-arm front bushing, axis along Y
    x: 1800             # longitudinal (recession), N/mm
    y: 600              # axial (lateral), N/mm
    z: 3000             # vertical, N/mm
    rx: 40000           # conical, N*mm/deg (40 N*m/deg)
    ry: 5000            # torsion about the bushing axis, N*mm/deg (5 N*m/deg)
    rz: 40000           # conical, N*mm/deg
  spring_seat:          # rubber spring insulators, as the other bundled corners'
    x: 1500
    y: 1500
    z: 8000
    rx: 2000
    ry: 2000
    rz: 500

# Masses (optional; only `virtual-kc modes` uses them): the arm with half the beam 8 kg (a
# C-segment twist-beam axle weighs some 16 kg), the hub and brake 5 kg and the 16-inch wheel and
# tyre 15 kg at the wheel centre: 28 kg per side, centre of mass near the wheel (vehicle axes).
bodies:
  arm_L: {points: [PIVOT_L, BEAM_L, SEAT_L, WC_L, CP_L], reference: PIVOT_L,
          inertia: {mass_kg: 28.0, centre_of_mass: [-2560, 710, 300], inertia_kgmm2: {xx: 1.2e6, yy: 1.6e6, zz: 1.2e6}}}
  arm_R: {points: [PIVOT_R, BEAM_R, SEAT_R, WC_R, CP_R], reference: PIVOT_R,
          inertia: {mass_kg: 28.0, centre_of_mass: [-2560, -710, 300], inertia_kgmm2: {xx: 1.2e6, yy: 1.6e6, zz: 1.2e6}}}

spring_rods:
  spring_L: {ends: [SEAT_L, TOP_L], axial: 32, preload: {force_N: 3100}, role: spring}   # 32 N/mm; 3100 N holds 2650 N at the wheel
  spring_R: {ends: [SEAT_R, TOP_R], axial: 32, preload: {force_N: 3100}, role: spring}

bushings:
  pivot_L:  {connects: [chassis, arm_L], at: PIVOT_L, stiffness: arm_pivot}
  pivot_R:  {connects: [chassis, arm_R], at: PIVOT_R, stiffness: arm_pivot}
  seat_L:   {connects: [arm_L, spring_L], at: SEAT_L, stiffness: spring_seat}
  seat_R:   {connects: [arm_R, spring_R], at: SEAT_R, stiffness: spring_seat}
  top_L:    {connects: [chassis, spring_L], at: TOP_L, stiffness: spring_seat}
  top_R:    {connects: [chassis, spring_R], at: TOP_R, stiffness: spring_seat}

beams:
  twist_beam:
    connects: [arm_L, arm_R]
    ends: [BEAM_L, BEAM_R]        # the shear-centre line, left weld to right weld
    y_axis: [1, 0, 0]             # the section's y axis: horizontal, fore-aft (z is then vertical)
    section:
      EA_N: 2.73e8                # 210 000 MPa * 1300 mm^2
      EI_y_Nmm2: 1.138e11         # vertical bending (about the horizontal y axis)
      EI_z_Nmm2: 4.55e11          # horizontal bending (about the vertical z axis)
      GJ_Nmm2: 1.479e9            # St Venant torsion of the open V: 80 770 MPa * 18 308 mm^4
    elements: 2                   # two segments and a node at mid-track: exactly left/right symmetric

wheels:
  rear_left:  {carrier: arm_L, centre: WC_L, contact_patch: CP_L, side: left, radius_mm: 300, width_mm: 205}
  rear_right: {carrier: arm_R, centre: WC_R, contact_patch: CP_R, side: right, radius_mm: 300, width_mm: 205}

vehicle:
  wheelbase_mm: 2640
  cg_height_mm: 540
  brake_front_fraction: 0.75      # 75 % of the braking force on the front axle
  brakes: outboard
  drive_front_fraction: 1.0       # front-wheel drive: no traction on this axle
