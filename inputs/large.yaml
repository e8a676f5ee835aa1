# The paper's silo widened and deepened for beds beyond one machine
# (issue 15): twice the width and eight times the depth of
# inputs/paper.yaml, the orifice scaled with the width, the same height,
# spheres, contact law and step: 16 x 15210 = 243360 spheres (a slab 27
# spheres deep). The height stays the paper's: a bed twice as tall packs
# with overlaps above output.max_overlap_fraction under the paper's soft
# spring (12.6 % at 6e4 spheres). tools/scaling.sh derives the 6e4 and 1e6
# beds from it by depth.
name: paper silo widened and deepened, 2.4e5 spheres
geometry:
  depth: 0.32
  silo:
    width: 1.6
    height: 1.0
    hopper_angle_deg: 30
    orifice_width: 0.24
particles:
  count: 243360
  diameter: 0.012
  density: 2500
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
  skin: 0.003
  reorder_every: 20
packing:
  dt: 5.0e-5
  fill_fraction: 0.3
  rest_mean_speed: 1.0e-4
  rest_max_speed: 1.0e-2
  rest_hold_time: 0.05
  max_time: 10.0
discharge:
  rate_per_min: 6000
  insert_tries: 50
output:
  log_interval: 1.0e-3
  frame_interval: 0.1
  checkpoint_interval: 1.0
  checkpoint_wall_interval: 600
  max_overlap_fraction: 0.1
