//! Eq. 5's parts in the log: the spheres that carry a contact force (the
//! bed) and those that touch nothing (in a recirculating silo, mostly the
//! reinserted spheres in flight), which add up to `mean_speed`.

mod common;
use common::*;
use silo::diagnostics::measure;
use silo::math::Vec3;

#[test]
fn a_sphere_that_touches_nothing_is_free_and_the_parts_add_up() {
    let cfg = box_config(0.12, 0.12, 0.3, 0.9, 0.3, [0.0, 0.0, -9.81], 4);
    let r = 0.006;
    let pos = vec![
        Vec3::new(0.03, 0.06, r - 1e-4),              // on the floor
        Vec3::new(0.06, 0.06, 0.10),                  // two spheres touching
        Vec3::new(0.06 + 2.0 * r - 1e-4, 0.06, 0.10), // each other in the air
        Vec3::new(0.10, 0.06, 0.20),                  // alone in the air
    ];
    let vel = vec![
        Vec3::new(0.05, 0.0, 0.0),
        Vec3::new(0.0, 0.0, -0.5),
        Vec3::new(0.1, 0.0, 0.0),
        Vec3::new(0.3, 0.0, -1.2),
    ];
    let speeds: Vec<f64> = vel.iter().map(|v| v.norm()).collect();
    let sim = sim_with(&cfg, pos, vel);
    let d = measure(&sim);
    assert_eq!(d.free, 1, "only the lone sphere touches nothing");
    assert_eq!(d.contacts_pp, 1);
    assert_eq!(d.contacts_wall, 1);
    let n = 4.0;
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-15 * b.abs();
    assert!(close(d.mean_speed_free, speeds[3] / n), "{d:?}");
    assert!(
        close(d.mean_speed_bed, (speeds[0] + speeds[1] + speeds[2]) / n),
        "{d:?}"
    );
    assert!(close(d.mean_speed, speeds.iter().sum::<f64>() / n), "{d:?}");
    assert!(close(d.mean_speed_bed + d.mean_speed_free, d.mean_speed));
}

#[test]
fn spheres_falling_freely_are_all_free_until_they_land() {
    // Three spheres dropped apart from 5, 10 and 15 cm: free until the
    // first reaches the floor (after sqrt(2 x 0.044 / g) = 95 ms), and
    // their whole speed is the free part.
    let cfg = box_config(0.12, 0.12, 0.3, 0.9, 0.3, [0.0, 0.0, -9.81], 3);
    let pos = (1..=3)
        .map(|k| Vec3::new(0.03 * k as f64, 0.06, 0.05 * k as f64))
        .collect();
    let mut sim = sim_with(&cfg, pos, vec![Vec3::zeros(); 3]);
    let mut landed_at = None;
    for ms in 1..=200 {
        sim.advance(100).unwrap();
        let d = measure(&sim);
        if d.free == 3 {
            assert_eq!(d.mean_speed_bed, 0.0);
            assert_eq!(d.mean_speed_free, d.mean_speed);
        } else if landed_at.is_none() {
            landed_at = Some(ms);
            assert_eq!(d.free, 2, "the lowest lands first");
            assert!(d.mean_speed_bed > 0.0);
        }
    }
    let ms = landed_at.expect("the lowest sphere lands within 0.2 s");
    assert!((90..=100).contains(&ms), "landed after {ms} ms");
}
