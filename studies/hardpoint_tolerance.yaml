# Hardpoint tolerance Monte Carlo on the paper's double wishbone (Magri et al. 2024, Table 1).
#
# Every hardpoint of the model (the wheel centre and contact patch too: wheel offset and rolling
# radius have tolerances as well) moves by a random offset in X, Y and Z: normal, +-0.5 mm at
# three standard deviations (sigma = 0.167 mm), 36 factors. Each variant runs two short K&C tests
# and keeps five gradients: lateral steer and camber, brake steer (a force test with the static
# wheel load held) and bump steer and camber gain (a wheel-travel test, the wheel pad holding the
# contact patch height).
#
# What a physical K&C rig would do: measure 10,000 cars off the line. The tests are short (each
# gradient is the slope between the two ends of its fit window, +-1 kN or +-20 mm: six solves a
# variant) so that a variant costs a few milliseconds.
#
#   virtual-kc study hardpoint_tolerance                  # local Dask cluster, one worker per core
#   virtual-kc study hardpoint_tolerance --serial         # no Dask: the reference
name: hardpoint_tolerance
description: >
  Monte Carlo, +-0.5 mm (3 sigma, normal) on every hardpoint of the paper's double wishbone;
  lateral steer and camber, brake steer, bump steer and camber gain.
model: double_wishbone.yaml

evaluate:
  - sequence:                         # an inline test sequence (the format of test_sequences/)
      name: tolerance_forces
      description: Fy and then Fx at the contact patch, +-1 kN, static wheel load held
      reports: [lateral_steer, lateral_camber, brake_steer]
      base: {Fz_N: 4709}              # static front wheel load, N
      phases:
        - name: forces
          steps:                      # each gradient: the slope between -1 kN and +1 kN
            - {label: lateral_in, Fy_N: -1000}
            - {label: lateral_out, Fy_N: 1000}
            - {label: braking, Fx_N: -1000}
            - {label: traction, Fx_N: 1000}
    responses: [lateral_steer, lateral_camber, brake_steer]
  - sequence:
      name: tolerance_bounce
      description: wheel travel +-20 mm (displacement control, wheel pad)
      reports: [bump_steer, camber_gain]
      phases:
        - name: bounce
          steps:                      # two points: the slope across +-20 mm of wheel travel
            - {label: rebound, wheel_travel_mm: -20}
            - {label: bump, wheel_travel_mm: 20}
    responses: [bump_steer, camber_gain]

factors:
  - {hardpoints: all, axes: [x, y, z], tolerance_mm: 0.5}   # offsets in mm, vehicle frame

design:
  type: monte_carlo
  distribution: normal                # tolerance_mm is +-sigmas standard deviations
  sigmas: 3
  samples: 10000
  seed: 20240601

chunk_size: 500                       # variants per task (warm starts chain within a task)
