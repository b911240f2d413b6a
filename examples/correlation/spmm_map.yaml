# Channel map of an SPMM-style K&C export, front left wheel (virtual_kc.measurement.channel_map;
# docs/correlation.md). An ABD SPMM names its channels <Axle><Side>wheel<quantity><unit>:
#   FrontLHwheelForceXN        longitudinal force at the contact patch, N (positive forward)
#   FrontLHwheelForceYN        lateral force at the contact patch, N (positive OUTWARD on each side)
#   FrontLHwheelForceZN        vertical force, N (positive up on the wheel)
#   FrontLHwheelMomentZNm      moment about Z at the contact patch, N*m
#   FrontLHwheelcentreXdispmm  wheel-centre displacement forward, mm, zeroed at set-up
#   FrontLHwheelcentreYdispmm  wheel-centre displacement OUTWARD, mm
#   FrontLHwheelcentreZdispmm  wheel-centre displacement up, mm
#   FrontLHwheeltoeindeg       toe, positive toe-in, deg
#   FrontLHwheelcamberdeg      camber, positive top outward, deg
# The right wheel's columns read FrontRH...; a rear axle's Rear... An axle map lists each wheel
# under `wheels:` with its side (see docs/correlation.md).
name: spmm_style_front_left
time: {name: Time_s}
wheel:
  side: left
  columns:
    Fx_N: {name: FrontLHwheelForceXN}
    Fy_N: {name: FrontLHwheelForceYN, outward: true}        # outward positive -> +Y (left: the same)
    Fz_N: {name: FrontLHwheelForceZN}
    Mz_Nm: {name: FrontLHwheelMomentZNm}
    dX_mm: {name: FrontLHwheelcentreXdispmm, zero: first}   # the export is zeroed at the first sample
    dY_mm: {name: FrontLHwheelcentreYdispmm, outward: true, zero: first}
    dZ_mm: {name: FrontLHwheelcentreZdispmm, zero: first}
    dToe_deg: {name: FrontLHwheeltoeindeg, zero: first}
    dCamber_deg: {name: FrontLHwheelcamberdeg, zero: first}
