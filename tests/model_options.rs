//! The opt-in modelling choices of issue 39: where a sphere is put back
//! (`discharge.insert_height`, `discharge.insert_band`), the contact law's
//! variants (`material.damping_coefficient`, `dashpot_pulls`,
//! `tangential_stiffness_ratio`), `particles.lock_rotation` in a branch,
//! and the log's new columns (the normal force, the vertical velocity,
//! the lower bed). Each is refused by name when wrong, absent from a
//! stored input that does not set it, and a branch that sets them resumes
//! bit for bit. The law's closed forms are in tests/contact_law.rs and
//! tests/incline.rs, its lanes in tests/simd_kernels.rs.

mod common;
use common::*;
use silo::config::Config;
use silo::decomp::ThreadTransport;
use silo::diagnostics::measure;
use silo::discharge::{Discharge, DischargeGeometry};
use silo::io::{read_checkpoint, write_checkpoint};
use silo::math::Vec3;
use silo::particles::Particles;
use silo::restart::{checkpoint_of, resume_with};
use silo::state::State;
use silo::step::{Phase, Simulation};
use std::sync::OnceLock;

const R: f64 = 0.006;
const D: f64 = 0.012;

fn refused(cfg: &Config, sets: &[&str]) -> String {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    match Config::from_yaml_with(&cfg.to_yaml(), &sets) {
        Ok(_) => panic!("accepted: {sets:?}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn each_option_is_refused_by_name_with_its_reason() {
    let cfg = silo_config(SMALL_SILO, 300, "discharge: {rate_per_min: 6000}\n");
    for (sets, field, why) in [
        (
            vec!["discharge.insert_height=-0.01"],
            "discharge.insert_height",
            "zero or positive",
        ),
        (
            vec!["discharge.insert_band=[0.08, 0.04]"],
            "discharge.insert_band",
            "y_min < y_max",
        ),
        (
            // The walls are at y = 0 and 0.12: centres from 0.006 to 0.114.
            vec!["discharge.insert_band=[0.0, 0.06]"],
            "discharge.insert_band",
            "not inside",
        ),
        (vec!["discharge.insert_band=[0.05]"], "", "insert_band"),
        (
            vec!["material.damping_coefficient=-1"],
            "material.damping_coefficient",
            "zero or positive",
        ),
        (
            // Critical damping of a pair: 2 sqrt(m / 2 k_n) = 6.73 N s/m.
            vec!["material.damping_coefficient=7"],
            "material.damping_coefficient",
            "overdamps",
        ),
        (
            vec!["material.tangential_stiffness_ratio=0"],
            "material.tangential_stiffness_ratio",
            "positive",
        ),
        (
            // k_t = 2000 k_n with spin: the tangential mode's bound is
            // 7.8e-6 s, below the step of 1e-5 s.
            vec!["material.tangential_stiffness_ratio=2000"],
            "time.dt",
            "tangential particle-particle",
        ),
        (vec!["material.dashpot_pulls=3"], "", "dashpot_pulls"),
        (
            vec!["material.damping_rate=-5"],
            "material.damping_rate",
            "zero or positive",
        ),
        (
            vec![
                "material.damping_rate=100",
                "material.damping_coefficient=0.3",
            ],
            "material.damping_rate",
            "give one",
        ),
        (
            // The wall's critical rate: 2 sqrt(k_n / m) = 4207 1/s.
            vec!["material.damping_rate=4300"],
            "material.damping_rate",
            "overdamps a particle-wall contact",
        ),
        (
            vec!["material.tangential_damping_ratio=-1"],
            "material.tangential_damping_ratio",
            "zero or positive",
        ),
        (vec!["material.contact_law=cubic"], "", "hertzian"),
        (
            // Hertzian at 6e7 N/m: at the overlap limit 0.1 d the
            // tangential stiffness is sqrt(0.1) k_t, the mode's bound
            // 8.96e-6 s (Hookean 5.1e-6 s).
            vec!["material.contact_law=hertzian", "material.stiffness=6e7"],
            "time.dt",
            "tangential particle-particle",
        ),
        (
            vec!["output.lower_bed_height=.inf"],
            "output.lower_bed_height",
            "finite",
        ),
    ] {
        let e = refused(&cfg, &sets);
        assert!(
            e.starts_with(field) && e.contains(why),
            "{sets:?}: `{e}` should name {field} and say {why}"
        );
    }
    let ok = Config::from_yaml_with(
        &cfg.to_yaml(),
        &[
            "discharge.insert_height=0.012".into(),
            "discharge.insert_band=[0.04, 0.08]".into(),
            "material.damping_coefficient=0.3".into(),
            "material.dashpot_pulls=true".into(),
            "material.tangential_stiffness_ratio=0.5".into(),
            "output.lower_bed_height=0.15".into(),
        ],
    );
    assert!(ok.is_ok(), "{ok:?}");
    let hertz = Config::from_yaml_with(
        &cfg.to_yaml(),
        &[
            "material.contact_law=hertzian".into(),
            "material.damping_rate=300".into(),
            "material.tangential_damping_ratio=1".into(),
        ],
    );
    assert!(hertz.is_ok(), "{hertz:?}");
}

/// An input that sets none of the options stores the very YAML it stored
/// before they existed (a restart compares the stored input, and a
/// checkpoint of an older build must resume as it is); one that sets them
/// stores them.
#[test]
fn an_input_without_the_options_stores_the_same_yaml() {
    let cfg = silo_config(SMALL_SILO, 300, "discharge: {rate_per_min: 6000}\n");
    let yaml = cfg.to_yaml();
    for key in [
        "insert_height",
        "insert_band",
        "damping_coefficient",
        "dashpot_pulls",
        "tangential_stiffness_ratio",
        "damping_rate",
        "tangential_damping_ratio",
        "contact_law",
        "lower_bed_height",
    ] {
        assert!(!yaml.contains(key), "{key} in\n{yaml}");
    }
    // The material section as the build before the options wrote it.
    assert!(
        yaml.contains(
            "material:\n  stiffness: 10000.0\n  restitution: 0.9\n  poisson_ratio: 0.3\n  friction: 0.3\n  wall_friction: null\ngravity:"
        ),
        "{yaml}"
    );
    let set = Config::from_yaml_with(
        &yaml,
        &[
            "discharge.insert_height=0.012".into(),
            "material.dashpot_pulls=true".into(),
        ],
    )
    .unwrap();
    let text = set.to_yaml();
    assert!(text.contains("insert_height: 0.012") && text.contains("dashpot_pulls: true"));
    assert_eq!(Config::from_yaml(&text).unwrap(), set);
}

/// A bed of spheres on a grid at z about 0.1 m, each at a height of its
/// own, ids in order, and one sphere (the last) in the orifice.
fn grid_bed() -> Particles {
    let mut pos = Vec::new();
    let mut k = 0;
    for ix in 0..3 {
        for iy in 0..9 {
            let x = R + 0.0005 + ix as f64 * 0.0131;
            let y = R + 0.0005 + iy as f64 * 0.0131;
            pos.push(Vec3::new(x, y, 0.1 + 0.0007 * ((k * 7) % 11) as f64));
            k += 1;
        }
    }
    pos.push(Vec3::new(0.02, 0.06, R));
    Particles::at_rest(pos)
}

/// The rule `discharge.insert_height` states (docs/input.md): the highest
/// centre within d horizontally, plus d and the height, at most the top's
/// insertion height; the top's when no sphere is near.
fn expected_z(p: &Particles, me: usize, spot: &Vec3, h: f64, top: f64) -> f64 {
    let near = (0..p.len())
        .filter(|&k| k != me && p.pos[k].z < top + R)
        .filter(|&k| {
            let q = p.pos[k];
            (q.x - spot.x).powi(2) + (q.y - spot.y).powi(2) <= D * D
        })
        .map(|k| p.pos[k].z)
        .fold(f64::NEG_INFINITY, f64::max);
    if near.is_finite() {
        (near + D + h).min(top)
    } else {
        top
    }
}

/// Removal and reinsertion of the orifice's sphere, again and again: it
/// comes back at the height the rule gives above the spheres under it,
/// inside the band, never on a sphere or a wall; the same spot whatever
/// the order the spheres are stored in (as on ranks, which apply the
/// recirculation to the gathered bed); and with no option, at the top.
#[test]
fn reinsertion_above_the_bed_follows_the_stated_rule() {
    let cfg = silo_config(SMALL_SILO, 28, "discharge: {rate_per_min: 6000}\n");
    let scene = cfg.scene().unwrap();
    let top = scene.top() - R;
    let band = [0.03, 0.09];
    let h = 0.012;
    let geo = DischargeGeometry::new(&scene, R, D, 50, Some(h), Some(band)).unwrap();
    let plain = DischargeGeometry::new(&scene, R, D, 50, None, None).unwrap();
    let (mut below_top, mut near_bed) = (0, 0);
    for (geo, option) in [(geo, true), (plain, false)] {
        let mut p = grid_bed();
        let mut q = grid_bed();
        // q: the same spheres stored in reverse.
        let order: Vec<u32> = (0..q.len() as u32).rev().collect();
        q.permute(&order, &mut Default::default());
        let (mut d, mut e) = (
            Discharge::new(6000.0, 0.0, 3),
            Discharge::new(6000.0, 0.0, 3),
        );
        let me = p.len() - 1;
        for n in 1..=200 {
            // Mid-period: the schedule's sums of 0.01 never fall past it.
            let t = n as f64 * 0.01 + 0.005;
            let (mut c, mut m) = (Vec::new(), Vec::new());
            let ev = d.apply(t, &mut p, &geo, &scene, true, &mut c, &mut m);
            let me_q = q.id.iter().position(|&i| i as usize == me).unwrap();
            e.apply(t, &mut q, &geo, &scene, true, &mut c, &mut m);
            assert_eq!((ev.removed, ev.inserted), (1, 1), "removal {n}");
            let spot = p.pos[me];
            assert_eq!(
                spot.map(f64::to_bits),
                q.pos[me_q].map(f64::to_bits),
                "removal {n}: the layout moved the spot"
            );
            if option {
                assert!(
                    (band[0]..=band[1]).contains(&spot.y),
                    "y = {} outside the band",
                    spot.y
                );
                assert_eq!(spot.z, expected_z(&p, me, &spot, h, top), "removal {n}");
                below_top += usize::from(spot.z < top);
                near_bed += usize::from(spot.z < 0.135);
            } else {
                assert_eq!(spot.z, top);
            }
            for k in 0..p.len() - 1 {
                assert!((p.pos[k] - spot).norm() >= D, "removal {n}: on sphere {k}");
            }
            for &f in &scene.features {
                assert!(scene.touch(f, &spot, R).is_none(), "removal {n}: in a wall");
            }
            // Back into the orifice for the next removal.
            p.pos[me] = Vec3::new(0.02, 0.06, R);
            q.pos[me_q] = Vec3::new(0.02, 0.06, R);
        }
    }
    // Every (x, y) is within d of a sphere of the grid (its spacing,
    // 0.0131 m, puts no point further than 0.0093 m from one): each sphere
    // goes in a diameter and h above the grid's top (0.107 m).
    println!("{near_bed} of 200 put back just above the bed, {below_top} below the top");
    assert_eq!((near_bed, below_top), (200, 200));
}

/// The small silo, packed once for the tests of this file.
fn packed() -> &'static (Config, State) {
    static BED: OnceLock<(Config, State)> = OnceLock::new();
    BED.get_or_init(|| {
        let cfg = silo_config(
            SMALL_SILO,
            300,
            "discharge: {rate_per_min: 6000}\nsum_order: canonical\nseed: 9\n",
        );
        let (sim, _) = silo::pack::pack(&cfg, |_, _, _| {}).unwrap();
        (cfg, sim.snapshot())
    })
}

fn started(cfg: &Config, bed: &State) -> Simulation {
    let mut sim = Simulation::resume(cfg, Phase::Production, cfg.scene().unwrap(), bed.clone());
    sim.enable_discharge(cfg, None).unwrap();
    sim
}

fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("silo-options-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const BRANCH: [&str; 10] = [
    "discharge.insert_height=0.012",
    "discharge.insert_band=[0.03, 0.09]",
    "material.damping_coefficient=0.3",
    "material.dashpot_pulls=true",
    "material.tangential_stiffness_ratio=0.5",
    "material.tangential_damping_ratio=1",
    "material.contact_law=hertzian",
    "particles.lock_rotation=true",
    "output.lower_bed_height=0.06",
    "name=what-if",
];

/// A developed bed branched with every option set (`silo run --restart
/// CK --set ...`): the options are stored in the branch's checkpoint, the
/// spin is stopped at the branch point and stays zero, and the branch
/// stopped half way and resumed from its checkpoint file gives the bits
/// of the branch run straight through.
#[test]
fn a_branch_with_the_options_resumes_bit_for_bit() {
    let (cfg, bed) = packed();
    let mut main = started(cfg, bed);
    main.advance(3000).unwrap();
    let spinning = main
        .particles
        .omega
        .iter()
        .filter(|w| w.norm() > 0.0)
        .count();
    assert!(spinning > 100, "the developed bed spins ({spinning})");
    let dir = scratch("branch");
    let at = dir.join("at.h5");
    write_checkpoint(&at, &checkpoint_of(cfg, &main)).unwrap();
    let sets: Vec<String> = BRANCH.iter().map(|s| s.to_string()).collect();
    let (bcfg, mut straight, changed) =
        resume_with(read_checkpoint(&at).unwrap(), None, None, &sets).unwrap();
    assert_eq!(
        changed,
        [
            "particles.lock_rotation",
            "material",
            "discharge",
            "output",
            "name"
        ]
    );
    assert!(straight.particles.omega.iter().all(|w| *w == Vec3::zeros()));
    let (_, mut part, _) = resume_with(read_checkpoint(&at).unwrap(), None, None, &sets).unwrap();
    straight.advance(6000).unwrap();
    part.advance(2500).unwrap();
    let half = dir.join("half.h5");
    write_checkpoint(&half, &checkpoint_of(&bcfg, &part)).unwrap();
    let stored = read_checkpoint(&half).unwrap();
    for key in [
        "insert_height: 0.012",
        "dashpot_pulls: true",
        "lock_rotation: true",
        "contact_law: hertzian",
        "tangential_damping_ratio: 1.0",
    ] {
        assert!(
            stored.config_yaml.contains(key),
            "{key}: {}",
            stored.config_yaml
        );
    }
    let (_, mut resumed, changed) = resume_with(stored, None, None, &[]).unwrap();
    assert!(changed.is_empty());
    resumed.advance(3500).unwrap();
    let (a, b) = (
        bits_by_id(&straight.particles),
        bits_by_id(&resumed.particles),
    );
    let first = (0..a.len()).find(|&k| a[k] != b[k]);
    assert_eq!(first, None, "sphere {first:?} differs after the resume");
    assert_eq!(
        format!("{:?}", measure(&straight)),
        format!("{:?}", measure(&resumed))
    );
    assert!(straight.particles.omega.iter().all(|w| *w == Vec3::zeros()));
    let (d, _) = straight.recirculation.as_ref().unwrap();
    // 0.09 s at 6000/min: 9 removals, 6 of them into the branch.
    assert!(d.inserted >= 8, "recirculated ({})", d.inserted);
    let _ = std::fs::remove_dir_all(dir);
}

/// The drop height and the band on thread ranks (the MPI ranks' protocol):
/// the recirculation is applied to the gathered bed alike on every rank,
/// so 1 and 3 ranks give the bits of one simulation, and the log's new
/// columns too.
#[test]
fn reinsertion_above_the_bed_is_the_same_on_ranks() {
    let (cfg, bed) = packed();
    let cfg = Config::from_yaml_with(
        &cfg.to_yaml(),
        &BRANCH[..2]
            .iter()
            .chain(&["output.lower_bed_height=0.06"])
            .map(|s| s.to_string())
            .collect::<Vec<_>>(),
    )
    .unwrap();
    const STEPS: u64 = 4000;
    let mut one = started(&cfg, bed);
    one.advance(STEPS).unwrap();
    let reference = bits_by_id(&one.particles);
    let log_row = format!("{:?}", measure(&one));
    for k in [1, 3] {
        let (cfg, bed) = (cfg.clone(), bed.clone());
        let handles: Vec<_> = ThreadTransport::ranks(k)
            .into_iter()
            .map(|t| {
                let (cfg, bed) = (cfg.clone(), bed.clone());
                std::thread::spawn(move || {
                    let pool = rayon::ThreadPoolBuilder::new()
                        .num_threads(1)
                        .build()
                        .unwrap();
                    pool.install(|| {
                        let mut run = started(&cfg, &bed);
                        run.decompose(Box::new(t), 1.0, None).unwrap();
                        run.advance(STEPS).unwrap();
                        (run.whole_state(), format!("{:?}", run.whole_diagnostics()))
                    })
                })
            })
            .collect();
        let (end, row) = handles
            .into_iter()
            .map(|h| h.join().unwrap())
            .next()
            .unwrap();
        let got = bits_by_id(&end.particles);
        let differing = got.iter().zip(&reference).filter(|(a, b)| a != b).count();
        assert_eq!(differing, 0, "{k} ranks: {differing} spheres differ");
        assert_eq!(row, log_row, "{k} ranks: the log's scalars");
    }
    let d = measure(&one);
    assert!(d.lower_count > 50 && d.lower_count < 300, "{d:?}");
}

/// The new columns on a scene whose answers are written down: a sphere
/// sliding on the floor, two touching in the air, one falling alone.
#[test]
fn the_normal_force_vertical_velocity_and_lower_bed_columns() {
    let mut cfg = box_config(0.12, 0.12, 0.3, 0.9, 0.3, [0.0, 0.0, -9.81], 4);
    cfg.output.lower_bed_height = Some(0.05);
    let delta = 1e-4;
    let pos = vec![
        Vec3::new(0.03, 0.06, R - delta),
        Vec3::new(0.06, 0.06, 0.10),
        Vec3::new(0.06 + 2.0 * R - delta, 0.06, 0.10),
        Vec3::new(0.10, 0.06, 0.20),
    ];
    let vel = vec![
        Vec3::new(0.05, 0.0, 0.0),
        Vec3::new(0.0, 0.0, -0.5),
        Vec3::new(0.1, 0.0, 0.0),
        Vec3::new(0.3, 0.0, -1.2),
    ];
    let sim = sim_with(&cfg, pos, vel);
    let d = measure(&sim);
    let (pair, wall) = (sim.params().pair, sim.params().wall);
    let mg = sim.kind().mass * 9.81;
    // F_n = k delta + beta v_n: the floor's sphere has no normal motion; the
    // pair separates along x at 0.1 m/s.
    let fn_wall = wall.kn * delta;
    let fn_pair = pair.kn * delta - pair.beta_n * 0.1;
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-10 * b.abs();
    assert!(
        close(d.mean_normal_force, (fn_wall + 2.0 * fn_pair) / 4.0 / mg),
        "{d:?}"
    );
    // The sliding sphere's friction makes |F| larger than F_n.
    assert!(d.mean_force > d.mean_normal_force * (1.0 + 1e-3), "{d:?}");
    assert!(close(d.mean_vz, (-0.5 - 1.2) / 4.0), "{d:?}");
    assert_eq!(d.moving_down, 2);
    // Below 0.05 m: the floor's sphere alone, its one contact over one sphere.
    assert_eq!(d.lower_count, 1);
    let f_wall = sim
        .contact_forces
        .wall_force
        .iter()
        .map(|f| f.force.norm())
        .sum::<f64>();
    assert!(close(d.mean_force_lower, f_wall / mg), "{d:?}");
    assert!(close(d.mean_speed_lower, 0.05), "{d:?}");
    // Without the height the lower bed is empty.
    cfg.output.lower_bed_height = None;
    let plain = measure(&sim_with(
        &cfg,
        sim.particles.pos.clone(),
        sim.particles.vel.clone(),
    ));
    assert_eq!(
        (
            plain.lower_count,
            plain.mean_force_lower,
            plain.mean_speed_lower
        ),
        (0, 0.0, 0.0)
    );
}

/// The new columns add their tasks' exact partial sums in task order, as
/// the old ones: the same bits on 1, 2 and 4 threads.
#[test]
fn the_new_columns_are_the_same_on_1_2_and_4_threads() {
    let mut cfg = box_config(0.06, 0.2, 0.2, 0.9, 0.3, [0.0, 0.0, -9.81], 800);
    cfg.output.lower_bed_height = Some(0.03);
    let pos: Vec<Vec3> = (0..800)
        .map(|k| {
            let (ix, iy, iz) = (k % 4, (k / 4) % 14, k / 56);
            Vec3::new(
                R + 0.002 + ix as f64 * 0.0135,
                R + 0.002 + iy as f64 * 0.0135,
                R + 0.001 + iz as f64 * 0.0125,
            )
        })
        .collect();
    let mut sim = sim_with(&cfg, pos, vec![Vec3::new(0.0, 0.05, -0.3); 800]);
    sim.advance(4000).unwrap();
    let on = |t| silo::threads::with_threads(t, || measure(&sim));
    let one = on(1);
    assert!(sim.lists.pairs.len() > 2048, "several tasks of 1024 slots");
    assert!(
        one.lower_count > 50 && one.lower_count < 800 && one.moving_down > 0,
        "{one:?}"
    );
    assert!(
        one.mean_normal_force > 0.0 && one.mean_force_lower > 0.0,
        "{one:?}"
    );
    assert_eq!(format!("{one:?}"), format!("{:?}", on(2)));
    assert_eq!(format!("{one:?}"), format!("{:?}", on(4)));
    // Against plain serial sums.
    let p = &sim.particles;
    let vz = p.vel.iter().map(|v| v.z).sum::<f64>() / 800.0;
    assert!(
        (one.mean_vz - vz).abs() <= 1e-12 * vz.abs().max(1e-9),
        "{} vs {vz}",
        one.mean_vz
    );
    let down = p.vel.iter().filter(|v| v.z < 0.0).count();
    assert_eq!(one.moving_down, down);
    let lower = p.pos.iter().filter(|x| x.z < 0.03).count();
    assert_eq!(one.lower_count, lower);
}
