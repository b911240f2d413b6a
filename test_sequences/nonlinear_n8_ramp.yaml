# The paper's Fig. 14 (Magri et al. 2024, Section 5): load case N8 (cornering 0.7 g + braking
# 0.8 g, Table 4) applied in ten fractions from 10 % to 100 %, with the rack travel (-20 mm at
# 100 %) and the spring preload ramped in proportion, on the NONLINEAR double wishbone (Eq. 90-95).
# Run it with --model double_wishbone.yaml to compare with the linear model as Fig. 14 does.
#
# What a physical K&C rig would do: a combined-load ramp, body clamped, the wheel pad raising
# all six load components together in ten equal increments while the steering is moved in
# proportion; the spring preload has no rig equivalent (the rig's car always carries it), it is
# ramped here as in the paper, which starts every fraction from the unloaded design.
name: nonlinear_n8_ramp
description: >
  Load case N8 from 10 % to 100 % in ten steps, rack travel and spring preload ramped with it,
  nonlinear bushings, trackrod and bump stop.
model: double_wishbone_nonlinear.yaml
applies_to: [double_wishbone.yaml, double_wishbone_nonlinear.yaml]
phases:
  - name: n8_ramp
    load_at: contact_patch
    sweep:                                        # ten points, 10 % ... 100 %, in lockstep
      Fx_N:           {from: -408.096, to: -4080.96, steps: 10}
      Fy_N:           {from: -463, to: -4630, steps: 10}
      Fz_N:           {from: 800.9, to: 8009, steps: 10}
      Mz_Nm:          {from: 9.26, to: 92.6, steps: 10}
      rack_mm:        {from: -2, to: -20, steps: 10}
      preload_factor: {from: 0.1, to: 1.0, steps: 10}
