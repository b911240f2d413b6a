# The nine parameters of the example correlation, in the study engine's factor language
# (docs/studies.md): each factor's range is the fit's bounds. make_measured.py builds the "true"
# car from the values in its TRUTH table; fit.yaml fits the same nine to the measured files.
- {bushing_rate: chassis, directions: [x], scale: [0.5, 2.0], name: chassis_x}   # chassis-side bushings, fore-aft
- {bushing_rate: chassis, directions: [y], scale: [0.5, 2.0], name: chassis_y}   # chassis-side bushings, lateral
- {bushing_rate: wheel, directions: [x, y, z], scale: [0.5, 2.0], name: wheel_xyz}  # wheel-side, translation
- {spring_rate: spring, scale: [0.7, 1.4]}           # the coil spring's rate
- {trackrod_rate: trackrod, scale: [0.3, 3.0]}       # the trackrod's axial rate
- {hardpoint: TRc, axis: z, range_mm: [-5, 5]}       # inner trackrod point height, mm
- {hardpoint: TRw, axis: z, range_mm: [-5, 5]}       # outer trackrod point height, mm
- {hardpoint: LAW, axis: z, range_mm: [-5, 5]}       # lower ball joint height, mm
- {spring_preload: spring, range_N: [-800, 800]}     # spring preload offset, N
