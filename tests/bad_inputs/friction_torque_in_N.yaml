# Bad input: a rotational friction limit given in N (a torque is limit_Nmm).
name: bad_case
units: {length: mm, force: N, moment: N*mm, angle: deg}
side: left
hardpoints:
  A:  [0, 400, 300]
  B:  [0, 650, 300]
  S1: [0, 400, 600]
  WC: [0, 750, 320]
  CP: [0, 750, 0]
bushing_types:
  soft:
    x: 1000
    y: 2000
    z: 3000
    rx: 1500
    ry: 30000
    rz: 30000
bodies:
  upright: {points: [A, B, WC, CP], reference: A}
spring_rods:
  spring:
    role: spring
    ends: [S1, B]
    axial: {type: linear, rate: 60}
bushings:
  A:
    connects: [chassis, upright]
    at: A
    stiffness: soft
    friction:
      rz: {limit_N: 1500, rate_Nmm_per_deg: 20000}  # <-- error
  S1: {connects: [chassis, spring], at: S1, stiffness: soft}
  B:  {connects: [spring, upright], at: B, stiffness: soft}
wheel: {carrier: upright, centre: WC, contact_patch: CP}
