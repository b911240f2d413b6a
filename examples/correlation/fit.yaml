# Correlate the paper's double wishbone with the five "measured" tests of measured/ (made by
# make_measured.py on a car that differs in nine parameters; docs/correlation.md).
#   virtual-kc fit examples/correlation/fit.yaml --out runs/fit-example
# Paths are relative to this file; the model may also be a bundled name.
name: example_correlation
description: the paper's double wishbone fitted to five loops of a car that differs in nine parameters
model: double_wishbone
objective: channels          # channels | gradients | both
tests:                       # each re-run along its own measured input path
  - {file: measured/bounce.csv, channels: [dX_mm, dY_mm, dZ_mm, dCamber_deg, dToe_deg, pad_force_N]}
  - {file: measured/lateral.csv}                 # every wheel channel it carries
  - {file: measured/longitudinal_braking.csv}
  - {file: measured/aligning_torque.csv}
  - {file: measured/steer.csv}
# noise (1 sigma) per test, by channel or unit, e.g. noise: {mm: 0.01, deg: 0.002}; without it the
# noise is estimated from the data (docs/correlation.md, "Weights")
parameters:                  # the study language; the range is the bound (parameters.yaml, commented)
  - {bushing_rate: chassis, directions: [x], scale: [0.5, 2.0], name: chassis_x}
  - {bushing_rate: chassis, directions: [y], scale: [0.5, 2.0], name: chassis_y}
  - {bushing_rate: wheel, directions: [x, y, z], scale: [0.5, 2.0], name: wheel_xyz}
  - {spring_rate: spring, scale: [0.7, 1.4]}
  - {trackrod_rate: trackrod, scale: [0.3, 3.0]}
  - {hardpoint: TRc, axis: z, range_mm: [-5, 5]}
  - {hardpoint: TRw, axis: z, range_mm: [-5, 5]}
  - {hardpoint: LAW, axis: z, range_mm: [-5, 5]}
  - {spring_preload: spring, range_N: [-800, 800]}
