# Overload (reliability) test: a lateral force far beyond what the suspension can carry.
#
# What a physical K&C rig does: nothing like this, on purpose; a rig stops at its load limits.
# This sequence checks that the virtual rig fails CLEARLY: the static wheel load is held and the
# lateral force at the contact patch is ramped inward in 2 kN steps up to 100 kN (about 20 times
# the cornering force of the paper's case 10). On the linear double wishbone the linkage is
# pulled through ever larger, unphysical deflections (at 34 kN the wheel centre has moved about
# 230 mm inward and 270 mm down, the trackrod carries 34 kN) until no equilibrium is found near
# 34.3 kN: the solver halves its load step down to its limit and reports the step as not
# converged with the load fraction it reached. The run must end with exit code 1 and a summary
# that names the failed step; `expect: non_convergence` says so.
# The nonlinear model (fifth-degree bushing curves) keeps stiffening and does carry 100 kN, so
# the sequence does not apply to it.
name: overload
description: >
  Lateral force ramp at the contact patch to -100 kN with the static wheel load held; expected to
  stop at a non-converged step (about -34 kN on the linear double wishbone).
model: double_wishbone.yaml
applies_to: [double_wishbone.yaml]
expect: non_convergence
base:
  Fz_N: 4709
phases:
  - name: overload
    load_at: contact_patch
    sweep:
      Fy_N: {from: 0, to: -100000, steps: 51}     # 2 kN steps
