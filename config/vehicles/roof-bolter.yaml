%YAML:1.0
# A twin-boom roof bolter while tramming, booms stowed, canopy down. Class figures (about
# 6.5 m long, 2.6 m wide, 2.3 m high, 0.25 m ground clearance, turning radius near 5 m);
# replace them with your machine's data sheet.
name: roof-bolter
length_m: 6.5
width_m: 2.6
height_m: 2.3
margin_m: 0.2
ground_clearance_m: 0.25
max_slope_deg: 15
max_step_m: 0.15
min_turning_radius_m: 5.0
