# The full pebble-bed core of Rycroft, Grest, Landry and Bazant,
# "Analysis of granular flow in a pebble-bed nuclear reactor", Phys. Rev.
# E 74, 021306 (2006), arXiv cond-mat/0602395: 440,000 pebbles of 6 cm in
# a cylinder 3.5 m across and 10 m high over a 30-degree funnel, for MPI
# ranks (`mpirun -n K silo pack inputs/pebble-bed-full.yaml -o pack.h5`,
# docs/mpi-design.md). The contact law, the step, the drain and every
# number's source are those of inputs/pebble-bed.yaml, its one-machine
# scaling, and docs/pebble-bed.md; only the vessel and the count differ.
#
# From the abstract: d = 6 cm, diameter 3.5 m, height 10 m, the 30-degree
# funnel (their other is 60), 440,000 pebbles. The contact law below is
# the companion paper's (inputs/pebble-bed.yaml); the orifice (exit pipe)
# 1 m across is from memory, unchecked.
#
# 440,000 pebbles at a solid fraction near 0.6 fill the funnel (0.72 m
# high) and about 8.3 m of the cylinder: the bed's top near z = 9 m,
# 1 m under the vessel's top.
name: pebble bed (Rycroft et al. 2006), the full 440,000-pebble core
geometry:
  cylinder:
    radius: 1.75
    height: 10.0
    funnel_angle_deg: 30
    orifice_radius: 0.5
particles:
  count: 440000
  diameter: 0.06
  density: 1750
material:
  # Silbert et al.'s Hertzian law, as inputs/pebble-bed.yaml.
  contact_law: hertzian
  # k_n = 2e5 m g / d (m g / d = 32.36 N/m for 1750 kg/m^3 graphite).
  stiffness: 6.472e6
  # gamma_n = gamma_t = 50 sqrt(g / d) on each contact's effective mass.
  damping_rate: 639.3
  # Their k_t = 2/7 k_n.
  tangential_stiffness_ratio: 0.2857142857142857
  tangential_damping_ratio: 1.0
  friction: 0.5
  wall_friction: 0.5
gravity: [0.0, 0.0, -9.81]
time:
  # 1e-4 sqrt(d / g).
  dt: 7.8e-6
  end_time: 200.0
packing:
  # The lattice start of inputs/pebble-bed.yaml: 440,000 pebbles start
  # about 11.5 m deep (the walls raised above the vessel's top) and compact
  # by about 3 m, where a random cloud would fall 15 m.
  start: lattice
  fill_fraction: 0.45
  # The drag while settling that inputs/pebble-bed.yaml needs, and that
  # packed the core under the Hookean law (docs/pebble-bed.md).
  drag_time: 0.3
  dt: 5.0e-5
  max_time: 30.0
  rest_mean_speed: 2.2e-4
  rest_max_speed: 2.2e-2
discharge:
  # The same removal rate as the scaled bed: 1000/s, 440 s a turnover
  # (their orifice, like the scaled one's, would pass about 7700/s free).
  rate_per_min: 60000
output:
  log_interval: 1.0e-2
  # 41 MB a frame.
  frame_interval: 1.0
  checkpoint_interval: 10.0
seed: 1
