# The pebble-bed core of Rycroft, Grest, Landry and Bazant, "Analysis of
# granular flow in a pebble-bed nuclear reactor", Phys. Rev. E 74, 021306
# (2006), arXiv cond-mat/0602395, scaled down to about 4e4 pebbles so
# that it packs and drains on one 2-core machine (issue 40; the setup,
# their numbers beside these and the planned comparison:
# docs/pebble-bed.md; the full core: inputs/pebble-bed-full.yaml).
#
# Where each of their numbers comes from (docs/pebble-bed.md, "Where
# their numbers come from"; their Sec. II could not be read). From the
# abstract: 6 cm pebbles, a cylinder 3.5 m across and 10 m high, bottom
# funnels of 30 or 60 degrees, up to 440,000 pebbles. From the companion
# paper's set-up (Rycroft et al., PRE 73, 051306 (2006), as restated in
# Powder Technol. 200, 1 (2010), Table 1(a)): k_n = 2e5 m g / d, k_t =
# 2/7 k_n, gamma_n = gamma_t = 50 sqrt(g / d), mu = mu_w = 0.5, a step
# of 1e-4 sqrt(d / g), in the Hertzian law of Silbert et al. (2001),
# which silo states as the papers write it (below). From memory,
# unchecked: the exit pipe (orifice) 1 m across (16.7 pebble diameters).
#
# What the scaling keeps: the pebble (d = 6 cm), the contact law in their
# units (so the overlaps, 2.9e-4 d under a pebble's weight, and the
# collisions' length in steps), the 30-degree funnel and the orifice-to-pebble
# ratio (radius 0.5 m = 8.3 d). What it changes: the cylinder's radius,
# 1.0 m (16.7 d) instead of 1.75 m (29.2 d), so the orifice spans half
# the vessel instead of 2/7 of it and the funnel is 0.29 m high instead
# of 0.72 m; and the bed, about 2.5 m high instead of about 9 m (their
# 440,000 pebbles), so the flow has less height to develop above the
# funnel: how far up its profiles look like theirs is part of the
# comparison.
name: pebble bed (Rycroft et al. 2006), scaled to 4e4 pebbles
geometry:
  cylinder:
    radius: 1.0
    # About 1 m of room over the settled bed for the reinserted pebbles.
    height: 3.5
    funnel_angle_deg: 30
    # Their 1 m exit pipe: D_o / d = 16.7, as in the full core.
    orifice_radius: 0.5
particles:
  count: 40000
  diameter: 0.06
  # Graphite. Their units are m, d and g; the density only sets the SI
  # value of k_n (m = 0.1979 kg, m g / d = 32.36 N/m).
  density: 1750
material:
  # Silbert et al.'s Hertzian law: every term of the contact force times
  # sqrt(overlap / d) (docs/input.md), so k_n below is the stiffness at
  # an overlap of one diameter, and a pebble's weight alone presses it
  # 2.9e-4 d into the floor.
  contact_law: hertzian
  # k_n = 2e5 m g / d = 2e5 x 32.36 N/m.
  stiffness: 6.472e6
  # gamma_n = 50 sqrt(g / d) = 639.3 1/s on each contact's effective mass
  # (m / 2 a pair, m a wall). With the Hertzian factor a binary collision
  # rebounds with e = 0.984 at 0.1 m/s and 0.974 at 1 m/s between pebbles,
  # 0.975 and 0.961 on a wall (docs/pebble-bed.md): far less dissipative
  # than the Hookean reading of the same numbers (e = 0.883).
  damping_rate: 639.3
  # Their k_t = 2/7 k_n, given as the ratio (poisson_ratio then sets
  # nothing), and gamma_t = gamma_n.
  tangential_stiffness_ratio: 0.2857142857142857
  tangential_damping_ratio: 1.0
  friction: 0.5
  # The companion's walls have the pebbles' friction; the paper's
  # wall-friction study changes it: `--set material.wall_friction=...`.
  wall_friction: 0.5
gravity: [0.0, 0.0, -9.81]
time:
  # 1e-4 sqrt(d / g) = 7.82e-6 s. A Hertzian collision is shorter the
  # faster it is: between pebbles it lasts 2.2e-3 s (278 steps) at 0.1
  # m/s and 1.1e-3 s (140 steps) at 3 m/s.
  dt: 7.8e-6
  # Five turnovers of the bed at the drain rate below (4e4 pebbles at
  # 1000/s: one pass every 40 s on average).
  end_time: 200.0
packing:
  # A jittered cubic lattice filled from the funnel up (docs/input.md):
  # the bed starts about 3.3 m deep and compacts by about 0.8 m into a
  # random packing, where a random cloud (at most 0.4) would fall 5 m.
  start: lattice
  fill_fraction: 0.45
  # A background drag while settling (none in production): the Hertzian
  # collisions rebound with e near 0.98, and without it the bed rings,
  # its mean speed at 3e-3 m/s 4 s in and falling by e in about 5 s, with
  # surface pebbles hopping on it at 0.3 m/s; with it the bed is at rest
  # after 2.35 s simulated, 4.3 minutes on one core (docs/pebble-bed.md).
  drag_time: 0.3
  # Only the packed rest state matters: 22 steps a collision at 3 m/s,
  # far under the stability bound.
  dt: 5.0e-5
  max_time: 20.0
  # As inputs/pebble-bed-small.yaml (the same pebbles): the paper bed's
  # rest speeds scaled as sqrt(g d).
  rest_mean_speed: 2.2e-4
  rest_max_speed: 2.2e-2
discharge:
  # 1000 pebbles/s, an eighth of what a free 1 m orifice would pass
  # (Beverloo, C = 0.58, k = 1.5: about 7700/s), so the removal, not the
  # orifice, sets the rate; at it the bed descends at 0.06 m/s above the
  # funnel. Their drain is a free one, with times rescaled to a reactor's
  # far slower rate, which assumes a rate-independent (quasi-static) flow;
  # silo's controlled rate makes the same assumption.
  rate_per_min: 60000
output:
  log_interval: 1.0e-2
  # 0.5 s: the residence times (about 40 s) to 1 %; 3.7 MB a frame.
  frame_interval: 0.5
  checkpoint_interval: 10.0
seed: 1
