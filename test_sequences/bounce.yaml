# Bounce (vertical kinematics) test, in displacement control.
#
# What a physical K&C rig does: body clamped, the wheel pad moves the wheel vertically from
# rebound to bump and back at a slow rate (the pad is position-controlled; its load cell reads
# the wheel load). The rig reports bump steer (deg/m), camber gain (deg/m), wheel recession
# (mm/m), track change (mm/m) and the wheel rate (N/mm) from straight-line fits against the
# wheel-centre vertical travel over +-20 mm around the design position. +-60 mm is a typical
# front-wheel travel of a passenger car; the nonlinear model's bump stop engages in bump.
name: bounce
description: >
  Wheel travel from -60 mm (rebound) to +60 mm (bump) and back, imposed at the contact patch by a
  stiff wheel pad (displacement control); the pad force is the wheel load.
model: double_wishbone.yaml
reports:
  - bump_steer                 # toe-in per m of bump, deg/m
  - camber_gain                # camber per m of bump, deg/m
  - wheel_recession            # rearward wheel-centre motion per m of bump, mm/m
  - track_change               # outward wheel-centre motion per m of bump, mm/m
  - wheel_rate                 # pad force per mm of bump, N/mm
  - ride_rate                  # pad force per mm of pad travel (the wheel rate in series with wheel.tyre), N/mm
  - track_change_cp            # outward contact-patch motion (tread change) per m of bump, mm/m
  - caster_change              # caster angle change per m of bump, deg/m
  - kingpin_inclination_change # kingpin inclination change per m of bump, deg/m
  - roll_centre_migration      # roll centre height change per m of bump, mm/m
base:
  wheel_travel_mm: 0           # the design position (the spring preload holds the wheel load)
phases:
  - name: bounce
    sweep:
      wheel_travel_mm: {from: -60, to: 60, steps: 25}   # 5 mm steps
    up_down: true
