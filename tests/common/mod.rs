//! Shared scene builders for the physics tests.
#![allow(dead_code)] // each test binary uses a different subset of the helpers

use silo::config::Config;
use silo::math::Vec3;
use silo::particles::Particles;
use silo::step::{Phase, Simulation};

/// An input with the paper's material in a box profile [0, w] x [0, h],
/// depth `depth`, gravity `g`, and `extra` YAML lines appended at top level.
pub fn box_config(
    depth: f64,
    w: f64,
    h: f64,
    e: f64,
    mu: f64,
    g: [f64; 3],
    count: usize,
) -> Config {
    let text = format!(
        "geometry:
  depth: {depth}
  profile: [[0.0, {h}], [0.0, 0.0], [{w}, 0.0], [{w}, {h}]]
particles: {{count: {count}, diameter: 0.012, density: 2500}}
material: {{stiffness: 1.0e4, restitution: {e}, poisson_ratio: 0.3, friction: {mu}}}
gravity: [{}, {}, {}]
time: {{dt: 1.0e-5, end_time: 1.0}}
",
        g[0], g[1], g[2]
    );
    Config::from_yaml(&text).expect("test input is valid")
}

/// A simulation of particles at `pos` with velocities `vel`.
pub fn sim_with(cfg: &Config, pos: Vec<Vec3>, vel: Vec<Vec3>) -> Simulation {
    let mut p = Particles::at_rest(pos);
    p.vel = vel;
    let scene = cfg.scene().expect("valid scene");
    Simulation::new(cfg, Phase::Production, scene, p)
}

/// Number of wall slots of particle `k` with a non-zero force.
pub fn active_walls(sim: &Simulation, k: usize) -> usize {
    let l = &sim.lists;
    let (a, b) = (l.wall_start[k] as usize, l.wall_start[k + 1] as usize);
    sim.contact_forces.wall_force[a..b]
        .iter()
        .filter(|s| s.force != Vec3::zeros())
        .count()
}

/// The small silo most bed tests use: 0.12 m wide, 0.3 m tall, 3 d slot.
pub const SMALL_SILO: &str =
    "{width: 0.12, height: 0.3, hopper_angle_deg: 30, orifice_width: 0.036}";

/// The paper's material in the silo `silo` (YAML flow mapping) with `count`
/// particles at dt = 1e-5 s; `extra` YAML lines are appended at top level.
pub fn silo_config(silo: &str, count: usize, extra: &str) -> Config {
    Config::from_yaml(&format!(
        "geometry:
  depth: 0.04
  silo: {silo}
particles: {{count: {count}, diameter: 0.012, density: 2500}}
material: {{stiffness: 1.0e4, restitution: 0.9, friction: 0.3}}
time: {{dt: 1.0e-5, end_time: 1.0}}
{extra}"
    ))
    .expect("test input is valid")
}

/// Each particle's position, velocity, spin and force bits, indexed by id
/// (ids 0..n): what "the same bits whatever the layout" compares.
#[allow(dead_code)]
pub fn bits_by_id(p: &silo::particles::Particles) -> Vec<[u64; 12]> {
    let mut by_id = vec![[0u64; 12]; p.len()];
    for k in 0..p.len() {
        let row = &mut by_id[p.id[k] as usize];
        for (c, v) in [p.pos[k], p.vel[k], p.omega[k], p.force[k]]
            .iter()
            .enumerate()
        {
            for a in 0..3 {
                row[3 * c + a] = v[a].to_bits();
            }
        }
    }
    by_id
}
