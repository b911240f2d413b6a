# Two corners with the same suffix: their names would clash.
name: bad_axle
units: {length: mm, force: N, moment: N*mm, angle: deg}
corners:
  front_left:  {file: double_wishbone.yaml, suffix: _X}
  front_right: {file: double_wishbone.yaml, mirror: true, suffix: _X}   # <-- error
