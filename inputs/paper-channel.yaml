# The paper's bed with a 2.5 d deep outlet channel below the slot, as the
# LIGGGHTS reference bed has it (tools/liggghts/gen_hopper_stl.py): the
# geometry of the side-by-side timing (tools/liggghts-compare.sh).
name: paper silo bed with a 0.03 m outlet channel
geometry:
  depth: 0.04
  silo:
    width: 0.8
    height: 1.0
    hopper_angle_deg: 30
    orifice_width: 0.12
    outlet_channel_depth: 0.03
particles:
  count: 15210
  diameter: 0.012
  density: 2500        # not in the paper; inferred from its eta/k ~ 3e-5 (spec 7)
material:
  stiffness: 1.0e4
  restitution: 0.9
  poisson_ratio: 0.3
  friction: 0.3
gravity: [0.0, 0.0, -9.81]
time:
  dt: 1.0e-5
  end_time: 200.0
neighbor:
  skin: 0.003          # 0.25 d
  reorder_every: 20
packing:
  dt: 5.0e-5
  fill_fraction: 0.3
  rest_mean_speed: 1.0e-4
  rest_max_speed: 1.0e-2     # a lone sphere rolling in a cavity on the orifice floor keeps mm/s
  rest_hold_time: 0.05
  max_time: 10.0
discharge:
  rate_per_min: 600
  insert_tries: 50
output:
  log_interval: 1.0e-3
  frame_interval: 0.1
  checkpoint_interval: 1.0
  checkpoint_wall_interval: 600
  max_overlap_fraction: 0.1
seed: 1
