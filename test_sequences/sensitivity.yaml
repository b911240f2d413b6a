# The paper's sensitivity analysis (Magri et al. 2024, Section 6, Fig. 16): camber and track
# against a longitudinal force Fx from -7000 N to +7000 N and the parameter K, which multiplies
# the fifth-degree term of every chassis-side bushing curve (Eq. 96), K = 0.4 ... 2.0 in steps of
# 0.2, on the nonlinear double wishbone, with the spring made (practically) infinitely stiff so
# that only the bushings contribute.
#
# The spring: the parameter spring_rate_scale multiplies the spring's axial rate (60 N/mm) by
# 10^4, i.e. 600 kN/mm, 200 times the stiffest bushing rate: a rigid strut for the purpose
# (its remaining compliance moves the wheel centre by well under 1 % of the bushing deflections).
#
# The paper does not say where Fx acts, so both ways are swept: at the contact patch (a braking
# / ground force) and at the wheel centre (a hub force). The static wheel load is held, as on a
# rig. The "inversion of the sign of the track compliance" of Fig. 16 appears only with the hub
# force: there d(track)/d(Fx) is positive at large braking forces and negative at large traction
# forces, and the force at which it changes sign moves with K (see the report's heat maps).
#
# What a physical K&C rig would do: a longitudinal compliance test repeated on nine sets of
# bushings of different progressivity, with the spring replaced by a rigid strut.
name: sensitivity
description: >
  Section 6 of the paper: Fx from -7 kN to +7 kN at the contact patch and at the wheel centre,
  times K from 0.4 to 2.0 (chassis-side bushing fifth-degree term), spring practically rigid.
model: double_wishbone_nonlinear.yaml
applies_to: [double_wishbone.yaml, double_wishbone_nonlinear.yaml]
parameters:
  K:
    bushing_scale: {group: chassis, part: nonlinear}   # Eq. 96
  spring_rate_scale:
    rod_rate_scale: {rod: spring}
reports:
  - {name: longitudinal_track, by: K}                      # mm/kN, one fit per K, Fx at the contact patch
  - {name: longitudinal_camber, by: K}
  - {name: longitudinal_track, input: Fx_wc_N, by: K}      # Fx at the wheel centre
  - {name: longitudinal_camber, input: Fx_wc_N, by: K}
base:
  Fz_N: 4709                    # static front wheel load
  spring_rate_scale: 10000      # 60 N/mm -> 600 kN/mm: the "infinitely stiff" spring
phases:
  - name: ground
    description: Fx at the contact patch for each K
    load_at: contact_patch
    for_each:
      K: {from: 0.4, to: 2.0, steps: 9}
    sweep:
      Fx_N: {from: -7000, to: 7000, steps: 15}     # 1 kN steps
  - name: hub
    description: Fx at the wheel centre for each K
    for_each:
      K: {from: 0.4, to: 2.0, steps: 9}
    sweep:
      Fx_wc_N: {from: -7000, to: 7000, steps: 15}
