//! Energy bookkeeping: elastic (e = 1), frictionless particles in a closed
//! box under gravity conserve kinetic + potential + spring energy under
//! velocity Verlet; a grazing frictional impact stores no energy that no
//! work put in.

mod common;
use common::*;
use silo::diagnostics::measure;
use silo::math::Vec3;
use silo::step::Simulation;

#[test]
fn elastic_gas_in_a_box_conserves_energy() {
    elastic_gas(&[]);
}

/// The Hertzian law's springs store 2/5 k_n sqrt(delta / d) delta^2
/// (`ContactParams::normal_energy`): with it the sum is conserved as well.
#[test]
fn a_hertzian_elastic_gas_conserves_energy() {
    elastic_gas(&["material.contact_law=hertzian"]);
}

fn elastic_gas(law: &[&str]) {
    let sets: Vec<String> = law.iter().map(|s| s.to_string()).collect();
    let cfg = silo::config::Config::from_yaml_with(
        &box_config(0.12, 0.12, 0.3, 1.0, 0.0, [0.0, 0.0, -9.81], 324).to_yaml(),
        &sets,
    )
    .unwrap();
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
        sim.advance(100).unwrap();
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

/// The uncapped 1/2 k_t |xi|^2 of the wall springs, J: what the energy
/// bookkeeping counted before the tangential energy was capped.
fn uncapped_wall_spring_energy(sim: &Simulation) -> f64 {
    let kt = sim.params().wall.kt;
    sim.lists
        .walls
        .iter()
        .map(|s| 0.5 * kt * s.spring.norm_squared())
        .sum()
}

#[test]
fn grazing_impact_with_backspin_stores_no_energy_that_no_work_put_in() {
    // 1 m/s at 3 degrees onto the floor, backspin v / r: the contact point
    // slips at ~2 m/s, where the tangential dashpot alone (beta_t v_t ~ 0.6 N)
    // is far above mu F_n (< 0.1 N). The slip rule then sets the spring
    // against the slip: kinetic energy plus the uncapped 1/2 k_t xi^2 rises
    // by 1.25 % during contact, while the kinetic energy only falls.
    let r = 0.006;
    let (v, angle) = (1.0, 3f64.to_radians());
    let cfg = box_config(0.1, 0.5, 0.3, 0.9, 0.3, [0.0; 3], 1);
    let gap = 1e-5;
    let mut sim = sim_with(
        &cfg,
        vec![Vec3::new(0.05, 0.1, r + gap)],
        vec![Vec3::new(0.0, v * angle.cos(), -v * angle.sin())],
    );
    sim.particles.omega[0] = Vec3::new(v / r, 0.0, 0.0);
    let start = measure(&sim);
    let e0 = start.total_energy();
    let (mut previous, mut steps_on) = (e0, 0usize);
    let (mut worst_step_rise, mut uncapped_peak, mut tangential_peak) = (f64::MIN, 0.0f64, 0.0f64);
    for _ in 0..20_000 {
        sim.advance(1).unwrap();
        let d = measure(&sim);
        let total = d.total_energy();
        worst_step_rise = worst_step_rise.max(total - previous);
        previous = total;
        if d.contacts_wall > 0 {
            steps_on += 1;
            // Slipping throughout: the contact point still moves forward.
            let p = &sim.particles;
            assert!(p.vel[0].y + r * p.omega[0].x > 1.0, "not in gross slip");
        }
        tangential_peak = tangential_peak.max(d.elastic_tangential);
        let uncapped = d.ke_trans + d.ke_rot + d.elastic_normal + uncapped_wall_spring_energy(&sim);
        uncapped_peak = uncapped_peak.max(uncapped / e0 - 1.0);
        if sim.particles.pos[0].z > r + 2.0 * gap {
            break;
        }
    }
    let end = measure(&sim);
    let lost = 1.0 - end.total_energy() / e0;
    println!(
        "{steps_on} contact steps; uncapped kinetic + elastic rose by {:.3} % at most, \
         the total's largest one-step rise {worst_step_rise:.3e} J of {e0:.3e} J, \
         tangential energy up to {tangential_peak:.3e} J; {:.2} % lost",
        100.0 * uncapped_peak,
        100.0 * lost
    );
    assert!(
        steps_on > 100 && end.contacts_wall == 0,
        "one whole contact"
    );
    // The old count rises by about 1.25 %: the test can tell the two apart.
    assert!(uncapped_peak > 1e-2, "uncapped rise {uncapped_peak}");
    // The capped spring still holds energy, (mu F_n)^2 / (2 k_t) ~ 3e-7 J at
    // the peak of F_n (the test is not of a zero) ...
    assert!(
        tangential_peak > 1e-4 * e0,
        "tangential energy {tangential_peak}"
    );
    // ... and the total never rises, to round-off, in any step.
    assert!(
        worst_step_rise <= 1e-14 * e0,
        "the total rose by {worst_step_rise} J in one step"
    );
    assert!(lost > 0.05, "slip must dissipate: {lost}");
}
