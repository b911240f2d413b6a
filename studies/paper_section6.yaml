# The paper's sensitivity analysis (Magri et al. 2024, Section 6, Fig. 16) as a study.
#
# K multiplies the fifth-degree term of every chassis-side bushing curve (Eq. 96) of the nonlinear
# double wishbone, K = 0.4 ... 2.0 in steps of 0.2: a full-factorial design of one factor, nine
# variants. Each variant runs one longitudinal compliance test, Fx from -7 kN to +7 kN at the
# contact patch and then at the wheel centre, with the static wheel load held and the spring made
# practically rigid (its axial rate times 10^4, as in test_sequences/sensitivity.yaml), and keeps
# the longitudinal track and camber compliances of both. The responses equal the per-K gradients
# of `virtual-kc run --sequence sensitivity` (tests/test_study.py checks them to 1e-9).
#
# What a physical K&C rig would do: the longitudinal compliance test on nine sets of bushings of
# different progressivity, with the spring replaced by a rigid strut.
name: paper_section6
description: >
  Section 6 of the paper: K (chassis-side bushing fifth-degree term, Eq. 96) from 0.4 to 2.0;
  longitudinal track and camber compliance, Fx at the contact patch and at the wheel centre.
model: double_wishbone_nonlinear.yaml

evaluate:
  - sequence:
      name: section6_longitudinal
      description: Fx -7 to +7 kN at the contact patch, then at the wheel centre; spring rigid
      parameters:
        spring_rate_scale: {rod_rate_scale: {rod: spring}}
      reports:
        - longitudinal_track                        # mm/kN, Fx at the contact patch
        - longitudinal_camber                       # deg/kN
        - {name: longitudinal_track, input: Fx_wc_N}
        - {name: longitudinal_camber, input: Fx_wc_N}
      base:
        Fz_N: 4709                                  # static front wheel load
        spring_rate_scale: 10000                    # 60 N/mm -> 600 kN/mm: the "infinitely stiff" spring
      phases:
        - name: ground
          load_at: contact_patch
          sweep: {Fx_N: {from: -7000, to: 7000, steps: 15}}      # 1 kN steps
        - name: hub
          sweep: {Fx_wc_N: {from: -7000, to: 7000, steps: 15}}
    responses:
      - longitudinal_track_mm_per_kN
      - longitudinal_camber_deg_per_kN
      - longitudinal_track_mm_per_kN@Fx_wc_N
      - longitudinal_camber_deg_per_kN@Fx_wc_N

factors:
  - bushing_rate: chassis                           # every chassis-side bushing
    part: nonlinear                                 # the fifth-degree term only (Eq. 96)
    name: K
    values: [0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8, 2.0]

design:
  type: full_factorial
