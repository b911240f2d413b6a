# Roll test of an axle, in displacement control.
#
# What a physical K&C rig does: body clamped, the two wheel pads move in opposite directions
# (one wheel in bump, the other in rebound by the same amount: the axle rolls relative to the
# body) from -50 to +50 mm and back, while the spring preloads hold the static wheel loads at the
# design position. The rig reports the roll stiffness (N*m/deg of roll, from the pad forces), the
# anti-roll bar's share of it, roll steer and roll camber (deg per deg of roll) from straight-line
# fits over +-20 mm of pad travel around the design position.
# Inputs: left.wheel_travel_mm moves the left wheel's pad, right.wheel_travel_mm the right one's;
# swept together (lockstep) they are opposed. Roll angle is positive right side down (ISO 8855).
name: roll
description: >
  Opposed wheel travel, -50 mm to +50 mm on the left pad and +50 to -50 mm on the right one and
  back (displacement control at both contact patches), static loads held by the spring preloads.
model: double_wishbone_axle.yaml
requires: {left_right_wheels: true}   # an axle of one left and one right wheel, whatever its file is called
reports:
  - roll_stiffness             # roll moment per deg of roll, N*m/deg
  - bar_roll_stiffness         # the part of it the anti-roll bar carries, N*m/deg (per bar)
  - roll_steer                 # toe-in per deg of roll, deg/deg (per wheel)
  - roll_camber                # camber per deg of roll, deg/deg (per wheel)
  - axle_roll_steer            # the axle's mean ISO steer per deg of roll, understeer positive, deg/deg
  - axle_roll_camber_body      # the wheels' mean lean relative to the body per deg of roll, deg/deg
  - axle_roll_camber_ground    # ... relative to the ground (body + 1), deg/deg
  - axle_roll_track_change     # lateral contact-patch motion per deg of roll, outward at the wheel in bump, mm/deg
base:
  wheel_travel_mm: 0           # both pads at the design position
phases:
  - name: roll
    sweep:
      left.wheel_travel_mm:  {from: -50, to: 50, steps: 21}   # 5 mm steps
      right.wheel_travel_mm: {from: 50, to: -50, steps: 21}
    up_down: true
