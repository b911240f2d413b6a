# A five-link independent rear suspension, LEFT rear corner, of a 1600 kg rear-wheel-drive car
# (the paper's Table 3 vehicle: wheelbase 2750 mm, so the rear axle is at X = -2750 mm).
#
# Layout after the Mercedes W201 five-link (Von der Ohe, SAE 831045, the paper's Ref. [1]):
# two upper links (a forward "traction" strut and a rear camber link), two lower links (a
# forward tension strut and the toe/track rod) and a lower SPRING LINK that carries the coil
# spring. Hardpoints are plausible, not a real car; rates are catalogue orders of magnitude.
#
# Mapping onto the paper's elements (Section 2): "a multilink suspension can be modelled using
# five spring rods for the arms and a rigid element with five bushings for the hub carrier".
# Here four links are SPRING RODS (steel, 100 kN/mm axially) and the spring link is a RIGID
# ELEMENT because the coil spring (another spring rod) sits on it. The hub is a separate RIGID
# ELEMENT on the carrier through a wheel-bearing bushing (Section 1: wheel bearing stiffness);
# with the brake locked, as on a K&C rig, the bearing is stiff about the spin axis too.
#
# Units: mm, N, N*mm, deg. Frame: X forward, Y left, Z up, origin at the FRONT axle centre.
name: multilink_5link_rear_left
description: Five-link rear suspension with spring link, hub on a bearing bushing, left rear.
units: {length: mm, force: N, moment: N*mm, angle: deg}
side: left

hardpoints:
  UF_c:   [-2480, 450, 430]   # upper front (traction) link, chassis
  UF_w:   [-2710, 690, 450]   # upper front link, carrier
  UR_c:   [-2900, 400, 420]   # upper rear (camber) link, chassis
  UR_w:   [-2810, 680, 440]   # upper rear link, carrier
  LF_c:   [-2450, 380, 200]   # lower front (tension) strut, chassis
  LF_w:   [-2670, 700, 180]   # lower front strut, carrier
  TL_c:   [-2950, 380, 230]   # toe link, chassis
  TL_w:   [-2900, 690, 220]   # toe link, carrier
  SL_c:   [-2810, 330, 170]   # spring link, chassis pivot
  SL_w:   [-2790, 700, 150]   # spring link, carrier
  SL_s:   [-2780, 560, 165]   # spring seat on the spring link (slightly ahead of the link axis)
  S_top:  [-2780, 540, 470]   # spring top, chassis
  WC:     [-2750, 760, 320]   # wheel centre
  CP:     [-2750, 760, 0]     # contact patch

bushing_types:
  link_chassis:         # rubber bushing at the body end of a link
    x: 4000
    y: 6000
    z: 4000
    rx: 8000
    ry: 8000
    rz: 8000
  link_wheel:           # stiffer bushing at the carrier end
    x: 10000
    y: 12000
    z: 10000
    rx: 20000
    ry: 20000
    rz: 20000
  spring_link_pivot:    # the spring link's large chassis bushing, soft along X for recession
    x: 1500
    y: 8000
    z: 5000
    rx: 60000
    ry: 5000
    rz: 60000
  spring_seat:          # spring insulators (top and bottom)
    x: 1500
    y: 1500
    z: 8000
    rx: 2000
    ry: 2000
    rz: 500
  wheel_bearing:        # hub bearing: radial/axial N/mm, tilt about 1.2 kN*m/deg, brake locked about Y
    x: 400000
    y: 300000
    z: 400000
    rx: 1200000
    ry: 10000000        # brake locked: as stiff as the "rigid" shorthand (1e7 N*mm/deg)
    rz: 1200000

# Masses (optional; only `virtual-kc modes` uses them, see docs/modes.md). Not in the paper:
# plausible values for a mid-size car's corner. kg; centre of mass in mm (vehicle frame);
# inertia tensors about the centre of mass in kg*mm^2 (1 kg*m^2 = 1e6 kg*mm^2), vehicle axes.
bodies:
  carrier:    {points: [UF_w, UR_w, LF_w, TL_w, SL_w, WC],   # cast wheel carrier, 5 kg
               inertia: {mass_kg: 5.0, centre_of_mass: [-2750, 715, 300], inertia_kgmm2: {xx: 3.0e4, yy: 2.0e4, zz: 3.0e4}}}
  hub:        {points: [WC, CP], reference: WC,   # hub 2 + disc and caliper 4 + wheel and tyre 14 kg
               inertia: {mass_kg: 20.0, centre_of_mass: WC, inertia_kgmm2: {xx: 6.0e5, yy: 1.0e6, zz: 6.0e5}}}
  spring_link: {points: [SL_c, SL_w, SL_s], reference: SL_c,   # steel spring link with the seat, 2.5 kg
                inertia: {mass_kg: 2.5, centre_of_mass: [-2793, 530, 162], inertia_kgmm2: {xx: 3.0e4, yy: 1.0e4, zz: 3.5e4}}}

spring_rods:
  upper_front: {role: link, ends: [UF_c, UF_w], axial: 100000, end_masses_kg: [0.4, 0.4]}   # kg at end 1, end 2
  upper_rear:  {role: link, ends: [UR_c, UR_w], axial: 100000, end_masses_kg: [0.4, 0.4]}   # kg at end 1, end 2
  lower_front: {role: link, ends: [LF_c, LF_w], axial: 100000, end_masses_kg: [0.4, 0.4]}   # kg at end 1, end 2
  toe_link:    {role: trackrod, ends: [TL_c, TL_w], axial: 100000, end_masses_kg: [0.3, 0.3]}   # kg at end 1, end 2
  spring:
    role: spring
    end_masses_kg: [0.8, 0.8]   # coil spring 1.6 kg, half at each end (kg)
    ends: [S_top, SL_s]
    axial: {type: linear, rate: 65}           # N/mm coil spring
    preload: {force_N: 7000}                  # near design height at the static rear load
    bump_stop:
      clearance_mm: 45
      curve: {type: polynomial, coefficients: [250, 0, 0, 0, 0.1]}

bushings:
  UF_c: {connects: [chassis, upper_front], at: UF_c, stiffness: link_chassis}
  UF_w: {connects: [upper_front, carrier], at: UF_w, stiffness: link_wheel}
  UR_c: {connects: [chassis, upper_rear], at: UR_c, stiffness: link_chassis}
  UR_w: {connects: [upper_rear, carrier], at: UR_w, stiffness: link_wheel}
  LF_c: {connects: [chassis, lower_front], at: LF_c, stiffness: link_chassis}
  LF_w: {connects: [lower_front, carrier], at: LF_w, stiffness: link_wheel}
  TL_c: {connects: [chassis, toe_link], at: TL_c, stiffness: link_chassis}
  TL_w: {connects: [toe_link, carrier], at: TL_w, stiffness: link_wheel}
  SL_c: {connects: [chassis, spring_link], at: SL_c, stiffness: spring_link_pivot}
  SL_w: {connects: [spring_link, carrier], at: SL_w, stiffness: link_wheel}
  S_top: {connects: [chassis, spring], at: S_top, stiffness: spring_seat}
  SL_s: {connects: [spring_link, spring], at: SL_s, stiffness: spring_seat}
  bearing: {connects: [carrier, hub], at: WC, stiffness: wheel_bearing, group: bearing}

# No steering axis is declared: no two points define it (a virtual kingpin), so the metrics use the
# carrier's instantaneous screw axis under a toe-link lengthening with the spring travel locked.
wheel: {carrier: hub, centre: WC, contact_patch: CP, radius_mm: 320, width_mm: 225}

# Vehicle data for anti-lift / anti-squat (assumed: the frame's origin is the front axle centre, so
# this rear axle at X = -2750 gives the wheelbase; rear-wheel drive, outboard brakes).
vehicle:
  wheelbase_mm: 2750
  cg_height_mm: 550
  brake_front_fraction: 0.7   # 70 % of the braking force on the front axle, 30 % here
  brakes: outboard
  drive_front_fraction: 0.0   # rear-wheel drive
