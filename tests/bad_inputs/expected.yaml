# Expected outcome of every bad input in this folder; see README.md here.
# kind: model | sequence; field: the exact field path of the ConfigError; fragment: text the
# message must contain. The line is the one marked '# <-- error' in the file, unless 'line:' is
# given. file: the error names another file (the sequence's model). known_gap: the line check
# is expected to fail (xfail strict) until the loader is fixed.
yaml_unclosed_bracket.yaml:
  kind: model
  field: <yaml>
  fragment: in a flow sequence started at line 7
yaml_bad_indent.yaml:
  kind: model
  field: <yaml>
  fragment: a YAML syntax error
yaml_tab_indent.yaml:
  kind: model
  field: <yaml>
  fragment: a YAML syntax error
empty.yaml:
  kind: model
  field: <top level>
  fragment: found an empty file
  line: 1
only_comments.yaml:
  kind: model
  field: <top level>
  fragment: found an empty file
  line: 1
top_level_list.yaml:
  kind: model
  field: <top level>
  fragment: found a list of 2 items
top_level_scalar.yaml:
  kind: model
  field: <top level>
  fragment: found the text 'double_wishbone.yaml'
top_level_scalar_after_comments.yaml:
  kind: model
  field: <top level>
  fragment: found the text 'double_wishbone.yaml'
python_tag.yaml:
  kind: model
  field: <yaml>
  fragment: a YAML syntax error
duplicate_hardpoint.yaml:
  kind: model
  field: hardpoints.B
  fragment: found the key 'B' a second time
duplicate_bushing.yaml:
  kind: model
  field: bushings.A
  fragment: found the key 'A' a second time
duplicate_key_in_flow.yaml:
  kind: model
  field: bushings.A.at
  fragment: found the key 'at' a second time
dw_duplicate_hardpoint.yaml:
  kind: model
  field: hardpoints.TRw
  fragment: found the key 'TRw' a second time
dw_duplicate_bushing_type.yaml:
  kind: model
  field: bushing_types.chassis_side
  fragment: found the key 'chassis_side' a second time
duplicate_body_rod_name.yaml:
  kind: model
  field: spring_rods.upright
  fragment: found the name 'upright' again
missing_name.yaml:
  kind: model
  field: name
  fragment: the required field 'name'
  line: 2
missing_wheel.yaml:
  kind: model
  field: wheel
  fragment: the required field 'wheel'
  line: 2
typo_top_level.yaml:
  kind: model
  field: bushing
  fragment: did you mean 'bushings'?
name_not_text.yaml:
  kind: model
  field: name
  fragment: found the number 42; expected a model name
side_wrong.yaml:
  kind: model
  field: side
  fragment: did you mean 'left'?
units_meters.yaml:
  kind: model
  field: units.length
  fragment: found the unit 'm'; expected mm
units_radians.yaml:
  kind: model
  field: units.angle
  fragment: found the unit 'rad'; expected deg
units_not_mapping.yaml:
  kind: model
  field: units
  fragment: found the text 'SI'
hardpoint_two_coords.yaml:
  kind: model
  field: hardpoints.B
  fragment: found a list of 2 items
hardpoint_text_coord.yaml:
  kind: model
  field: hardpoints.B[1]
  fragment: found the text '650mm'
hardpoint_nan.yaml:
  kind: model
  field: hardpoints.B[1]
  fragment: found the non-finite number nan
hardpoint_in_metres.yaml:
  kind: model
  field: hardpoints.B[2]
  fragment: beyond the plausible limit
hardpoint_huge_integer.yaml:
  kind: model
  field: hardpoints.B[2]
  fragment: too large
unknown_body_in_bushing.yaml:
  kind: model
  field: bushings.A.connects[1]
  fragment: found the unknown element 'uprigth'
unknown_hardpoint_in_bushing.yaml:
  kind: model
  field: bushings.A.at
  fragment: found the unknown hardpoint 'AA'
unknown_hardpoint_in_body.yaml:
  kind: model
  field: bodies.upright.points[3]
  fragment: found the unknown hardpoint 'CPP'
unknown_bushing_type.yaml:
  kind: model
  field: bushings.A.stiffness
  fragment: found the unknown bushing type 'sotf'
unknown_wheel_carrier.yaml:
  kind: model
  field: wheel.carrier
  fragment: found the unknown body 'knuckle'
reserved_body_name.yaml:
  kind: model
  field: bodies.chassis
  fragment: found the reserved name 'chassis'
typo_stifness.yaml:
  kind: model
  field: bushings.A.stifness
  fragment: did you mean 'stiffness'?
typo_direction.yaml:
  kind: model
  field: bushing_types.soft.rzz
  fragment: did you mean 'rz'?
typo_curve_key.yaml:
  kind: model
  field: spring_rods.spring.axial.rat
  fragment: did you mean 'rate'?
typo_curve_type.yaml:
  kind: model
  field: spring_rods.spring.axial.type
  fragment: did you mean 'linear'?
missing_stiffness.yaml:
  kind: model
  field: bushings.A.stiffness
  fragment: the required field 'stiffness'
missing_direction.yaml:
  kind: model
  field: bushing_types.soft.rz
  fragment: the required field 'rz'
stiffness_as_list.yaml:
  kind: model
  field: bushings.A.stiffness
  fragment: found a list of 6 items
stiffness_boolean.yaml:
  kind: model
  field: bushing_types.soft.x
  fragment: found the boolean True
connects_one_side.yaml:
  kind: model
  field: bushings.A.connects
  fragment: found a list of 1 items
connects_same_twice.yaml:
  kind: model
  field: bushings.A.connects
  fragment: '''upright'' on both sides'
connects_chassis_rack.yaml:
  kind: model
  field: bushings.A.connects
  fragment: chassis or rack on both sides
wheel_radius_negative.yaml:
  kind: model
  field: wheel.radius_mm
  fragment: found the number -320;
rack_axis_zero.yaml:
  kind: model
  field: rack.axis
  fragment: found a zero vector
stiffness_nan.yaml:
  kind: model
  field: bushing_types.soft.x
  fragment: found the non-finite number nan
stiffness_inf.yaml:
  kind: model
  field: bushing_types.soft.x
  fragment: found the non-finite number inf
stiffness_negative.yaml:
  kind: model
  field: bushing_types.soft.x
  fragment: found the number -1000
stiffness_absurd.yaml:
  kind: model
  field: bushing_types.soft.x
  fragment: beyond the plausible limit 1e+12
rate_nan_inline.yaml:
  kind: model
  field: spring_rods.spring.axial.rate
  fragment: found the non-finite number nan
polynomial_too_long.yaml:
  kind: model
  field: spring_rods.spring.axial.coefficients
  fragment: at most 5 coefficients
polynomial_negative_rate.yaml:
  kind: model
  field: spring_rods.spring.axial.coefficients[0]
  fragment: a non-negative linear rate c1
magri_negative_c5.yaml:
  kind: model
  field: spring_rods.spring.axial.c5
  fragment: found the number -1
scale_zero.yaml:
  kind: model
  field: spring_rods.spring.axial.scale
  fragment: a positive scale factor
clearance_negative.yaml:
  kind: model
  field: spring_rods.spring.axial.clearance
  fragment: a non-negative clearance
valid_range_excludes_zero.yaml:
  kind: model
  field: spring_rods.spring.axial.valid_range
  fragment: zero deflection, must be inside
valid_range_one_number.yaml:
  kind: model
  field: bushing_types.soft.x.valid_range
  fragment: "found a list of 1 items; expected [lowest, highest] deflection in mm"
stop_travel_negative.yaml:
  kind: model
  field: spring_rods.spring.bump_stop.travel_mm
  fragment: a positive travel in mm beyond the clearance
table_not_increasing.yaml:
  kind: model
  field: spring_rods.spring.axial.points[2]
  fragment: found deflection 5.0 after 10.0
table_repeated_deflection.yaml:
  kind: model
  field: spring_rods.spring.axial.points[2]
  fragment: strictly increasing deflections
table_negative_stiffness.yaml:
  kind: model
  field: spring_rods.spring.axial.points[2]
  fragment: a negative stiffness
table_one_point.yaml:
  kind: model
  field: spring_rods.spring.axial.points
  fragment: found a list of 1 items
table_smooth_two_points.yaml:
  kind: model
  field: spring_rods.spring.axial.points
  fragment: found a list of 2 items; expected a list of at least 3
table_not_through_zero.yaml:
  kind: model
  field: spring_rods.spring.axial.points
  fragment: zero force at zero deflection
table_not_spanning_zero.yaml:
  kind: model
  field: spring_rods.spring.axial.points
  fragment: a table that spans zero deflection
table_bad_pair.yaml:
  kind: model
  field: spring_rods.spring.axial.points[1]
  fragment: found a list of 3 items
table_interpolation_typo.yaml:
  kind: model
  field: spring_rods.spring.axial.interpolation
  fragment: one of linear, smooth
rod_zero_length.yaml:
  kind: model
  field: spring_rods.spring.ends
  fragment: a spring rod of length 0 mm
rod_same_end_twice.yaml:
  kind: model
  field: spring_rods.spring.ends
  fragment: two distinct ends
rod_three_ends.yaml:
  kind: model
  field: spring_rods.spring.ends
  fragment: found a list of 3 items
rod_missing_axial.yaml:
  kind: model
  field: spring_rods.spring.axial
  fragment: the required field 'axial'
rod_end_without_bushing.yaml:
  kind: model
  field: spring_rods.spring.ends
  fragment: no bushing at end 'S1'
bushing_not_at_rod_end.yaml:
  kind: model
  field: bushings.S1.at
  fragment: not an end of spring rod 'spring'
preload_both.yaml:
  kind: model
  field: spring_rods.spring.preload
  fragment: exactly one of force_N, length_mm
bump_stop_no_clearance.yaml:
  kind: model
  field: spring_rods.spring.bump_stop.clearance_mm
  fragment: the required field 'clearance_mm'
rod_role_typo.yaml:
  kind: model
  field: spring_rods.spring.role
  fragment: did you mean 'spring'?
body_without_bushing.yaml:
  kind: model
  field: bodies.arm
  fragment: a body 'arm' that no bushing connects
no_path_to_chassis.yaml:
  kind: model
  field: bushings
  fragment: no elastic path to the chassis from arm, link
single_ball_joint.yaml:
  kind: model
  field: bushings
  fragment: 'a mechanism: the stiffness matrix is singular'
orientation_radians.yaml:
  kind: model
  field: bushings.A.orientation_deg
  fragment: which looks like radians (1*pi/2)
orientation_two_angles.yaml:
  kind: model
  field: bushings.A.orientation_deg
  fragment: found a list of 2 items
orientation_beyond_360.yaml:
  kind: model
  field: bushings.A.orientation_deg[2]
  fragment: beyond the plausible limit 360
description_list.yaml:
  kind: model
  field: description
  fragment: found a list of 2 items
number_with_comma.yaml:
  kind: model
  field: bushing_types.soft.x
  fragment: found the text '1,000'
yaml_unclosed_quote.yaml:
  kind: model
  field: <yaml>
  fragment: a YAML syntax error
table_rate_absurd.yaml:
  kind: model
  field: spring_rods.spring.axial.points[1]
  fragment: found a rate of 1e+14 N/mm
bushing_group_not_text.yaml:
  kind: model
  field: bushings.A.group
  fragment: found the number 3
dw_typo_stifness.yaml:
  kind: model
  field: bushings.LAW.stifness
  fragment: did you mean 'stiffness'?
dw_orientation_radians.yaml:
  kind: model
  field: bushings.UAFc.orientation_deg
  fragment: which looks like radians (1*pi/4)
dw_spring_zero_length.yaml:
  kind: model
  field: spring_rods.spring.ends
  fragment: a spring rod of length 0 mm
dw_units_metres.yaml:
  kind: model
  field: units.length
  fragment: found the unit 'm'
dw_trackrod_unknown_rack.yaml:
  kind: model
  field: bushings.TRc.connects[0]
  fragment: found the unknown element 'rak'
seq_steps_zero.yaml:
  kind: sequence
  field: phases[1].sweep.Fy_N.steps
  fragment: found the step count 0
seq_steps_negative.yaml:
  kind: sequence
  field: phases[1].sweep.Fy_N.steps
  fragment: found the step count -17
seq_steps_fraction.yaml:
  kind: sequence
  field: phases[1].sweep.Fy_N.steps
  fragment: found the number 16.5
seq_steps_huge.yaml:
  kind: sequence
  field: phases[1].sweep.Fy_N.steps
  fragment: at most 10000
seq_steps_text.yaml:
  kind: sequence
  field: phases[1].sweep.Fy_N.steps
  fragment: found the text '17 steps'
seq_steps_one_point.yaml:
  kind: sequence
  field: phases[1].sweep.Fy_N.steps
  fragment: at least 2 points
seq_unknown_input.yaml:
  kind: sequence
  field: phases[1].sweep.Fy
  fragment: did you mean 'Fy_N'?
seq_unknown_input_kN.yaml:
  kind: sequence
  field: phases[1].sweep.Fy_kN
  fragment: sequences use N, N*m and mm
seq_moment_in_Nmm.yaml:
  kind: sequence
  field: base.Mz_Nmm
  fragment: moments are in N*m in sequences
seq_missing_model.yaml:
  kind: sequence
  field: model
  fragment: the model file 'double_wishbone_v2.yaml', which does not exist
seq_missing_phases.yaml:
  kind: sequence
  field: phases
  fragment: the required field 'phases'
  line: 2
seq_empty_phases.yaml:
  kind: sequence
  field: phases
  fragment: found a list of 0 items
seq_sweep_and_steps.yaml:
  kind: sequence
  field: phases[0]
  fragment: exactly one of sweep (linear) or steps
seq_duplicate_phase_name.yaml:
  kind: sequence
  field: phases[1].name
  fragment: the phase name 'static' a second time
seq_typo_phase_key.yaml:
  kind: sequence
  field: phases[1].sweeep
  fragment: did you mean 'sweep'?
seq_typo_top_key.yaml:
  kind: sequence
  field: phase
  fragment: did you mean 'phases'?
seq_input_nan.yaml:
  kind: sequence
  field: base.Fz_N
  fragment: found the non-finite number nan
seq_input_inf.yaml:
  kind: sequence
  field: phases[1].sweep.Fy_N.from
  fragment: found the non-finite number -inf
seq_input_absurd.yaml:
  kind: sequence
  field: phases[1].sweep.Fy_N.to
  fragment: beyond the plausible limit 1e+06
seq_sweep_missing_to.yaml:
  kind: sequence
  field: phases[1].sweep.Fy_N.to
  fragment: the required field 'to'
seq_lockstep_mismatch.yaml:
  kind: sequence
  field: phases[1].sweep
  fragment: different step counts
seq_input_twice.yaml:
  kind: sequence
  field: phases[1].sweep
  fragment: the input 'Fy_N' in both set and sweep
seq_unknown_report.yaml:
  kind: sequence
  field: reports[0]
  fragment: the unknown gradient 'lateral_stear'
seq_yaml_syntax.yaml:
  kind: sequence
  field: <yaml>
  fragment: in a flow mapping started at line 15
seq_empty.yaml:
  kind: sequence
  field: <top level>
  fragment: found an empty file
  line: 1
seq_duplicate_key.yaml:
  kind: sequence
  field: base.Fz_N
  fragment: found the key 'Fz_N' a second time
seq_duplicate_key_in_phase.yaml:
  kind: sequence
  field: phases[1].sweep.Fy_N.from
  fragment: found the key 'from' a second time
seq_hold_negative.yaml:
  kind: sequence
  field: phases[1].hold
  fragment: found the number -3
seq_up_down_not_bool.yaml:
  kind: sequence
  field: phases[1].up_down
  fragment: found the text 'twice'
seq_load_at_typo.yaml:
  kind: sequence
  field: phases[1].load_at
  fragment: did you mean 'contact_patch'?
seq_expect_typo.yaml:
  kind: sequence
  field: expect
  fragment: did you mean 'convergence'?
seq_preload_negative.yaml:
  kind: sequence
  field: base.preload_factor
  fragment: found the number -1
seq_phases_not_list.yaml:
  kind: sequence
  field: phases
  fragment: found a mapping; expected a non-empty list of phases
seq_step_not_mapping.yaml:
  kind: sequence
  field: phases[0].steps[0]
  fragment: found the number 4709
seq_rack_without_rack.yaml:
  kind: sequence
  field: phases[1].sweep.rack_mm
  fragment: which has no rack
seq_applies_to_mismatch.yaml:
  kind: sequence
  field: applies_to
  fragment: a model the sequence applies to
seq_requires_left_right_wheels.yaml:
  kind: sequence
  field: requires.left_right_wheels
  fragment: which has 1 wheel
seq_requires_unknown.yaml:
  kind: sequence
  field: requires.left_and_right_wheels
  fragment: (did you mean 'left_right_wheels'?)
seq_parameter_unknown_group.yaml:
  kind: sequence
  field: parameters.K.bushing_scale.group
  fragment: the bushing group 'chasis'
seq_model_is_broken.yaml:
  kind: sequence
  field: bushing_types.soft.x
  fragment: 'stiffness_nan.yaml:13: bushing_types.soft.x: found the non-finite number nan'
  line: 13
  file: stiffness_nan.yaml
axle_corner_missing.yaml:
  kind: model
  field: corners.front_left.file
  fragment: the model file 'no_such_corner.yaml', which does not exist
axle_drop_link_unknown_body.yaml:
  kind: model
  field: anti_roll_bars.bar.drop_links[0].body
  fragment: the unknown element 'lower_arm'
axle_bar_pivots_right_first.yaml:
  kind: model
  field: anti_roll_bars.bar.pivots
  fragment: the left pivot first (Y > 0)
axle_bar_rate_and_torsion.yaml:
  kind: model
  field: anti_roll_bars.bar
  fragment: 'exactly one: rate_Nm_per_deg (N*m/deg) or torsion'
axle_same_suffix.yaml:
  kind: model
  field: corners.front_right
  fragment: again
seq_wheel_prefix_on_rack.yaml:
  kind: sequence
  field: phases[0].sweep.left.rack_mm
  fragment: (rack_mm acts on the whole model)
seq_wheel_prefix_unknown.yaml:
  kind: sequence
  field: phases[0].sweep.rear_left.Fy_N
  fragment: the wheel prefix 'rear_left', which addresses no wheel
dw_side_against_geometry.yaml:
  kind: model
  field: side
  fragment: "side: left, or the hardpoints of a right corner"
dw_hardpoints_in_metres.yaml:
  kind: model
  field: hardpoints
  fragment: "coordinates in metres"
dw_hardpoint_typo.yaml:
  kind: model
  field: bushings.UAFc.at
  fragment: "did you mean 'UAFc'?"
dw_bushing_type_typo.yaml:
  kind: model
  field: bushings.LAFc.stiffness
  fragment: "did you mean 'chassis_side'?"
dw_body_typo.yaml:
  kind: model
  field: bushings.LAW.connects[1]
  fragment: "did you mean 'upright'?"
dw_rod_typo.yaml:
  kind: model
  field: bushings.Sw.connects[1]
  fragment: "did you mean 'spring'?"
dw_carrier_case.yaml:
  kind: model
  field: wheel.carrier
  fragment: "did you mean 'upright'?"
friction_negative_rate.yaml:
  kind: model
  field: spring_rods.spring.friction.rate_N_per_mm
  fragment: a positive pre-slip rate in N/mm
friction_torque_in_N.yaml:
  kind: model
  field: bushings.A.friction.rz.limit_N
  fragment: an unknown field 'limit_N'
