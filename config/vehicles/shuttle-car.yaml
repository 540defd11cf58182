%YAML:1.0
# A 20 t class electric shuttle car (coal haulage from the continuous miner). Figures of the
# class as manufacturers publish them (about 8.5 m long, 3.2 m wide, 1.6 m high at the
# canopy, 0.3 m ground clearance, four-wheel steering with a turning radius near 7 m);
# replace them with your machine's data sheet.
name: shuttle-car
length_m: 8.5
width_m: 3.2
height_m: 1.6
margin_m: 0.2
ground_clearance_m: 0.3
max_slope_deg: 15
max_step_m: 0.15
min_turning_radius_m: 7.0
