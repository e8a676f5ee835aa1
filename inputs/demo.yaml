# The paper's physics in a smaller bed (about 2000 particles) for the quick
# job and the tests: 0.3 m wide, 0.5 m tall, same depth, wedge and contact law.
name: demo silo bed
geometry:
  depth: 0.04
  silo:
    width: 0.3
    height: 0.5
    hopper_angle_deg: 30
    orifice_width: 0.06
particles:
  count: 2000
  diameter: 0.012
  density: 2500
material:
  stiffness: 1.0e4
  restitution: 0.9
  poisson_ratio: 0.3
  friction: 0.3
time:
  dt: 1.0e-5
  end_time: 5.0
neighbor:
  skin: 0.003
packing:
  dt: 5.0e-5
discharge:
  rate_per_min: 600
output:
  log_interval: 1.0e-3
  frame_interval: 0.1
  checkpoint_interval: 1.0
seed: 1
