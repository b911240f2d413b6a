# The ten load cases of Magri et al. 2024 (DOI 10.1115/1.4066092), Tables 4 and 5, each solved
# independently from the design state, as the paper does. Compare with its Table 6 (the paper's
# model) and Table 7 (Simscape Multibody); tests/test_run_cli.py checks the nRMSE per channel.
#
# What a physical K&C rig would do: a combined-load test, body clamped, the wheel pad applying
# the three forces and three moments of each case at the contact patch (X 0, Y 750, Z 0 mm) with
# the rack held at its travel, one case at a time, returning to the unloaded state in between.
#
# Reading of the tables (forces in N, moments in N*m as in Table 4; converted to N*mm by the rig):
# - Cases 6-8 (cornering) hold the rack at -20 mm (Table 5).
# - Case 10 (curb sideways) acts at Z = 200 mm (Table 5).
# - Case 5 (acceleration 0.4 g): Table 4 prints My = 0 and Table 5 Z = 320 mm, but the
#   combination that reproduces BOTH of the paper's result tables is the force at the contact
#   patch plus My = Fx * 320 mm = 3139.2 N * 0.32 m = 1004.544 N*m (the My printed in Table 4 for
#   case 7, the other traction case). Evidence, case 5 on the linear model (dCamber, dSWA, dToe
#   deg; dX, dY, dZ mm):
#     contact patch + My 1004.544 N*m: -0.63 -1.28 1.27 4.03 0.43 -8.99
#     all forces at Z = 320 mm:        -0.59 -1.12 1.16 3.99 0.34 -8.91
#     contact patch, no My (Table 4):   0.10  4.14 0.47 4.90 -1.15 -6.36
#     Table 7 (Simscape):              -0.63 -1.27 1.27 4.04 0.44 -8.90
#     Table 6 (paper's model):         -0.63 -1.26 1.26 4.02 0.40 -9.18
#   The Z = 320 reading misses dSWA by 0.15 deg and dToe by 0.11 deg; reading My = 0 at the
#   contact patch gets the sign of dSWA and dCamber wrong. With the chosen reading the nRMSE of
#   the ten cases against Table 7 is at most 1.6 % per channel (dToe) and against Table 6 at
#   most 4.8 % (dToe), inside the paper's own Table 8 (3.7 %, 2.9 %, 5.9 %, 3.3 %, 4.0 %, 1.7 %).
name: paper_load_cases
description: >
  Magri et al. 2024, Tables 4 and 5: static, braking, acceleration, cornering, combined,
  pothole and curb load cases on the paper's double wishbone, each from the design state.
model: double_wishbone.yaml
applies_to: [double_wishbone.yaml, double_wishbone_nonlinear.yaml]
phases:
  - name: paper_cases
    from_rest: true
    load_at: contact_patch           # Table 5: X 0, Y 750, Z 0 mm
    steps:
      - {label: N1_static_weight,        Fz_N: 4709}
      - {label: N2_static_weight_1.5g,   Fz_N: 7063.5}
      - {label: N3_braking_0.5g,         Fx_N: -2550.6, Fz_N: 5422}
      - {label: N4_braking_0.8g,         Fx_N: -4080.96, Fz_N: 5850}
      - {label: N5_acceleration_0.4g,    Fx_N: 3139.2, Fz_N: 4138, My_Nm: 1004.544}
      - {label: N6_cornering_0.7g,       Fy_N: -4630, Fz_N: 6867, Mz_Nm: 92.6, rack_mm: -20}
      - {label: N7_cornering_acc,        Fx_N: 3139.2, Fy_N: -4630, Fz_N: 4345, My_Nm: 1004.544, Mz_Nm: 92.6, rack_mm: -20}
      - {label: N8_cornering_braking,    Fx_N: -4080.96, Fy_N: -4630, Fz_N: 8009, Mz_Nm: 92.6, rack_mm: -20}
      - {label: N9_pothole_braking,      Fx_N: -8161.92, Fz_N: 7563}
      - {label: N10_curb_sideways,       Fy_N: -7500, Fz_N: 4709, load_at: [0, 750, 200]}
