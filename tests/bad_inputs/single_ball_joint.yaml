# Bad input: a body held by a single ball joint with no rotational stiffness (free to spin).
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
bushings:  # <-- error
  A:  {connects: [chassis, upright], at: A,
       stiffness: {x: 1000, y: 1000, z: 1000, rx: 0, ry: 0, rz: 0}}
wheel: {carrier: upright, centre: WC, contact_patch: CP}
