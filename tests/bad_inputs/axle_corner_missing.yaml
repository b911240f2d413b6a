# An axle whose corner file does not exist.
name: bad_axle
units: {length: mm, force: N, moment: N*mm, angle: deg}
corners:
  front_left:  {file: no_such_corner.yaml}   # <-- error
  front_right: {file: double_wishbone.yaml, mirror: true, suffix: _R}
