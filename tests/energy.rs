//! Elastic (e = 1), frictionless particles in a closed box under gravity:
//! kinetic + potential + spring energy is conserved by velocity Verlet.

mod common;
use common::*;
use silo::diagnostics::measure;
use silo::math::Vec3;

#[test]
fn elastic_gas_in_a_box_conserves_energy() {
    let cfg = box_config(0.12, 0.12, 0.3, 1.0, 0.0, [0.0, 0.0, -9.81], 324);
    let mut pos = Vec::new();
    let mut vel = Vec::new();
    let mut seed: u64 = 12345;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    for k in 0..9 {
        for j in 0..6 {
            for i in 0..6 {
                pos.push(Vec3::new(
                    0.01 + 0.02 * i as f64,
                    0.01 + 0.02 * j as f64,
                    0.01 + 0.02 * k as f64,
                ));
                vel.push(Vec3::new(rnd(), rnd(), rnd()));
            }
        }
    }
    let mut sim = sim_with(&cfg, pos, vel);
    let e0 = measure(&sim);
    let (mut worst, mut collisions) = (0.0f64, 0usize);
    for _ in 0..1000 {
        sim.run_steps(100).unwrap();
        let d = measure(&sim);
        collisions += d.contacts_pp;
        worst = worst.max((d.total_energy() - e0.total_energy()).abs());
    }
    let rel = worst / e0.total_energy();
    let rel_kin = worst / (e0.ke_trans + e0.ke_rot);
    println!(
        "energy {:.6e} J, worst deviation {worst:.3e} J: {rel:.2e} of the total, {rel_kin:.2e} of the initial kinetic energy; {collisions} contacts seen",
        e0.total_energy()
    );
    assert!(collisions > 100, "the gas must collide to test anything");
    // Issue's bound: drift below 1e-4 of the total energy over 1 s.
    assert!(rel < 1e-4, "relative energy drift {rel}");
    // And against the kinetic part alone, which gravity does not dilute.
    assert!(rel_kin < 1e-3, "drift relative to kinetic energy {rel_kin}");
}
