# Parallel bounce of an axle (both wheels up and down together), in displacement control.
#
# What a physical K&C rig does: body clamped, both wheel pads move together from rebound to bump
# and back. The anti-roll bar does not twist (the axle moves in heave only), so the gradients are
# the corners' own: bump steer, camber gain, wheel recession, track change and wheel rate per
# wheel, from fits over +-20 mm of wheel-centre travel. An unprefixed wheel_travel_mm moves every
# wheel's pad.
name: bounce_parallel
description: >
  Parallel wheel travel of both wheels, -60 mm (rebound) to +60 mm (bump) and back, imposed at the
  contact patches by stiff wheel pads (displacement control).
model: double_wishbone_axle.yaml
requires: {left_right_wheels: true}   # an axle of one left and one right wheel, whatever its file is called
reports:
  - bump_steer                 # toe-in per m of bump, deg/m (per wheel)
  - camber_gain                # camber per m of bump, deg/m
  - wheel_recession            # rearward wheel-centre motion per m of bump, mm/m
  - track_change               # outward wheel-centre motion per m of bump, mm/m
  - wheel_rate                 # pad force per mm of bump, N/mm
  - ride_rate                  # pad force per mm of pad travel (the wheel rate in series with wheel.tyre), N/mm
base:
  wheel_travel_mm: 0
phases:
  - name: bounce
    sweep:
      wheel_travel_mm: {from: -60, to: 60, steps: 25}   # both pads, 5 mm steps
    up_down: true
