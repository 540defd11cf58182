%YAML:1.0
# A small tracked inspection robot (skid-steer, turns on the spot) carrying a sensor mast; it clears
# the 0.14 m rails of a track roadway.
# Class figures of tracked mine-inspection platforms (about 1.8 m x 1.2 m, mast 1.4 m);
# replace them with your machine's data sheet.
name: inspection-robot
length_m: 1.8
width_m: 1.2
height_m: 1.4
margin_m: 0.15
ground_clearance_m: 0.25
max_slope_deg: 20
max_step_m: 0.25
min_turning_radius_m: 0
