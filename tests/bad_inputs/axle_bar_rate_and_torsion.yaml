# A bar with both a rate and a torsion curve.
name: bad_axle
units: {length: mm, force: N, moment: N*mm, angle: deg}
corners:
  front_left:  {file: double_wishbone.yaml, suffix: _L}
  front_right: {file: double_wishbone.yaml, mirror: true, suffix: _R}
hardpoints:
  P_L: [-250, 330, 260]
  P_R: [-250, -330, 260]
  A_L: [-50, 520, 320]
  A_R: [-50, -520, 320]
  D_L: [-50, 520, 200]
  D_R: [-50, -520, 200]
anti_roll_bars:
  bar:   # <-- error
    pivots: [P_L, P_R]
    arm_ends: [A_L, A_R]
    drop_links:
      - {to: D_L, body: lower_arm_L}
      - {to: D_R, body: lower_arm_R}
    rate_Nm_per_deg: 20
    torsion: {type: linear, rate: 20000}
