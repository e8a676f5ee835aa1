//! Convex and concave corners of the wall profile: one force per corner,
//! overlaps equal to the true distance, correct rebounds, no leaks.

mod common;
use common::*;
use silo::config::Config;
use silo::contact::analytic::head_on;
use silo::math::Vec3;

const R: f64 = 0.006;

fn silo_cfg(channel: f64) -> Config {
    let text = format!(
        "geometry:
  depth: 0.05
  silo: {{width: 0.3, height: 0.3, hopper_angle_deg: 30, orifice_width: 0.06, outlet_channel_depth: {channel}}}
particles: {{count: 1, diameter: 0.012, density: 2500}}
material: {{stiffness: 1.0e4, restitution: 0.9, friction: 0.0}}
gravity: [0, 0, 0]
time: {{dt: 1.0e-5, end_time: 1.0}}
"
    );
    Config::from_yaml(&text).unwrap()
}

/// Distance from (y, z) to the profile polyline (brute force oracle).
fn distance_to_profile(points: &[[f64; 2]], y: f64, z: f64) -> f64 {
    points
        .windows(2)
        .map(|w| {
            let (a, b) = (w[0], w[1]);
            let d = [b[0] - a[0], b[1] - a[1]];
            let l2 = d[0] * d[0] + d[1] * d[1];
            let t = (((y - a[0]) * d[0] + (z - a[1]) * d[1]) / l2).clamp(0.0, 1.0);
            ((y - a[0] - t * d[0]).powi(2) + (z - a[1] - t * d[1]).powi(2)).sqrt()
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn convex_corner_gives_exactly_one_contact_with_the_true_overlap() {
    let scene = silo_cfg(0.03).scene().unwrap();
    let v = [0.12, 0.0];
    let mut probes = 0;
    for a in 0..200 {
        for b in 0..200 {
            let p = Vec3::new(
                0.025,
                v[0] - 0.012 + 0.00012 * a as f64,
                v[1] - 0.012 + 0.00012 * b as f64,
            );
            if !scene.contains(&p) {
                continue;
            }
            let truth = distance_to_profile(&scene.points, p.y, p.z);
            if !(1e-4..R).contains(&truth) {
                continue;
            }
            let touches: Vec<_> = scene.features[2..]
                .iter()
                .filter_map(|&f| scene.touch(f, &p, R))
                .collect();
            // One and only one profile feature acts near a convex corner...
            assert_eq!(touches.len(), 1, "at {:?}: {:?}", p, touches);
            // ...with the overlap of the true closest point (1e-12 m: rounding).
            assert!((touches[0].delta - (R - truth)).abs() < 1e-12);
            probes += 1;
        }
    }
    assert!(probes > 1000, "probed {probes} points");
}

#[test]
fn particle_fired_at_a_convex_corner_rebounds_radially() {
    let cfg = silo_cfg(0.03);
    let u = Vec3::new(0.0, 30f64.to_radians().cos(), 30f64.to_radians().sin());
    let corner = Vec3::new(0.025, 0.12, 0.0);
    let v0 = 1.0;
    let mut sim = sim_with(&cfg, vec![corner + (R + 1e-4) * u], vec![-v0 * u]);
    let scene = sim.scene().clone();
    for _ in 0..5000 {
        sim.advance(1).unwrap();
        assert!(active_walls(&sim, 0) <= 1, "double force at the corner");
        assert!(scene.contains(&sim.particles.pos[0]));
    }
    let out = sim.particles.vel[0];
    let a = head_on(
        sim.params().wall.kn,
        sim.params().wall.beta_n,
        sim.kind().mass,
        v0,
    );
    // Rebound straight back along the radius, at the wall restitution
    // (0.5 %, as for the flat-wall impact).
    assert!((out.normalize() - u).norm() < 1e-9, "direction {out:?}");
    assert!((out.norm() / v0 / a.restitution - 1.0).abs() < 5e-3);
}

#[test]
fn particle_fired_into_a_concave_corner_rebounds_along_the_bisector() {
    let cfg = silo_cfg(0.0);
    // Hopper (30 deg) meets the orifice floor at (0.12, 0): interior angle
    // 150 deg, bisector at 75 deg, each face normal 15 deg off it.
    let b = Vec3::new(0.0, 75f64.to_radians().cos(), 75f64.to_radians().sin());
    let corner = Vec3::new(0.025, 0.12, 0.0);
    let reach = (R + 1e-4) / 75f64.to_radians().sin();
    let v0 = 1.0;
    let mut sim = sim_with(&cfg, vec![corner + reach * b], vec![-v0 * b]);
    let scene = sim.scene().clone();
    let mut both = 0;
    for _ in 0..5000 {
        sim.advance(1).unwrap();
        let n = active_walls(&sim, 0);
        assert!(n <= 2);
        if n == 2 {
            both += 1;
        }
        assert!(scene.contains(&sim.particles.pos[0]), "left the bed");
    }
    assert!(both > 50, "the sphere must press both faces at once");
    // Two faces at 15 deg to the bisector act as one spring-dashpot with
    // k and beta scaled by 2 cos^2(15 deg) along the bisector.
    let c2 = 2.0 * 15f64.to_radians().cos().powi(2);
    let w = sim.params().wall;
    let a = head_on(c2 * w.kn, c2 * w.beta_n, sim.kind().mass, v0);
    let out = sim.particles.vel[0];
    println!("concave rebound {} (model {})", out.norm(), a.restitution);
    assert!((out.normalize() - b).norm() < 1e-9, "direction {out:?}");
    assert!((out.norm() / v0 / a.restitution - 1.0).abs() < 5e-3);
}

#[test]
fn fast_particle_does_not_tunnel_through_a_wall() {
    // 10 m/s into the floor: the overlap peaks near 0.8 r but the centre
    // never reaches the wall, and it comes back out.
    let cfg = box_config(0.05, 0.3, 0.3, 0.9, 0.3, [0.0; 3], 1);
    let mut sim = sim_with(
        &cfg,
        vec![Vec3::new(0.025, 0.15, R + 1e-3)],
        vec![Vec3::new(0.0, 3.0, -10.0)],
    );
    let mut lowest = f64::INFINITY;
    for _ in 0..3000 {
        sim.advance(1).unwrap();
        lowest = lowest.min(sim.particles.pos[0].z);
    }
    assert!(lowest > 0.0, "centre reached z = {lowest}");
    assert!(sim.particles.vel[0].z > 0.0, "it must bounce back");
}
