# Bushing-rate DOE on the paper's double wishbone: a Latin hypercube over the chassis-side bushings.
#
# Each of the six chassis-side bushings (upper and lower arm front and rear, trackrod rack end,
# spring top) gets one factor: a scale of its rates in all six directions, 0.6 to 1.4 (a soft to
# a hard compound), sampled by a Latin hypercube of 256 points. Each variant runs a short lateral
# and longitudinal force test (static wheel load held) and keeps the compliance gradients.
#
# What a physical K&C rig would do: the lateral and longitudinal compliance tests on 256
# prototype sets of bushings. The report ranks the bushings by their standardised regression
# coefficients (tornado chart): which bushing to tune for which gradient.
name: bushing_doe
description: >
  Latin hypercube, 256 points: the rates of the six chassis-side bushings each scaled 0.6 to 1.4;
  lateral steer, camber and compliance, brake steer, longitudinal compliance.
model: double_wishbone.yaml

evaluate:
  - sequence:
      name: doe_forces
      description: Fy and then Fx at the contact patch, +-1 kN, static wheel load held
      reports: [lateral_steer, lateral_camber, lateral_compliance, brake_steer, longitudinal_compliance]
      base: {Fz_N: 4709}              # static front wheel load, N
      phases:
        - name: forces
          steps:
            - {label: static}
            - {label: lateral_in, Fy_N: -1000}
            - {label: lateral_out, Fy_N: 1000}
            - {label: braking, Fx_N: -1000}
            - {label: traction, Fx_N: 1000}
    responses:
      - lateral_steer
      - lateral_camber
      - lateral_compliance
      - brake_steer
      - longitudinal_compliance
      - {channel: dToe_deg, step: static, name: static_toe_deg}   # toe change under the static load

factors:                              # rate scale factors (1 = the model's Table 2 rates)
  - {bushing_rate: UAFc, scale: [0.6, 1.4]}
  - {bushing_rate: UARc, scale: [0.6, 1.4]}
  - {bushing_rate: LAFc, scale: [0.6, 1.4]}
  - {bushing_rate: LARc, scale: [0.6, 1.4]}
  - {bushing_rate: TRc, scale: [0.6, 1.4]}
  - {bushing_rate: Sc, scale: [0.6, 1.4]}

design:
  type: latin_hypercube
  samples: 256
  seed: 7

chunk_size: 64
