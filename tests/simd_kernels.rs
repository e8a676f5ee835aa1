//! Every pair and wall kernel this CPU runs (AVX-512 blocks, the AVX2
//! lanes, the scalar loop) and the parallel passes give the same bits as
//! the scalar contact law, slot by slot: touching and open pairs, sticking
//! and slipping springs, springs along the normal, with and without
//! friction.
//!
//! On a CPU without AVX2 that is the scalar loop against itself: the
//! tests say so on stderr. They fail unless every SIMD kernel the CPU has
//! is offered, and the widest is chosen (unless `SILO_KERNEL` names one).

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use silo::contact::{ContactParams, Damping};
use silo::forces::{
    pair_pass, pair_pass_with, wall_pass, wall_pass_with, ChunkSums, ForceInputs, ForceParams,
    Kernel, SlotForce,
};
use silo::math::Vec3;
use silo::neighbor::{PairSlot, WallSlot};
use silo::particles::Particles;
use silo::team::with_team;
use silo::threads::with_threads;

mod common;

const R: f64 = 0.006;

fn at<'a>(p: &'a Particles, fp: &'a ForceParams, spring_dt: f64) -> ForceInputs<'a> {
    ForceInputs { p, fp, spring_dt }
}

/// Does this CPU have what the AVX-512 kernels need (AVX-512F and VL)?
/// Asked here, not of the library, so that a wrong detection there fails.
fn cpu_has_avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512vl")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Does this CPU have AVX2 (the 4-lane kernels)?
fn cpu_has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The kernels to compare with the scalar law, after checking that each
/// SIMD kernel the CPU can run is among them and that the widest is the
/// passes' choice (unless `SILO_KERNEL` asks for one), and warning loudly
/// where none can be compared.
fn kernels() -> Vec<Kernel> {
    static WARN: std::sync::Once = std::sync::Once::new();
    let available = Kernel::available();
    let asked = std::env::var("SILO_KERNEL").is_ok();
    for (has, kernel) in [
        (cpu_has_avx2(), Kernel::Avx2),
        (cpu_has_avx512(), Kernel::Avx512),
    ] {
        assert!(
            !has || available.contains(&kernel),
            "this CPU runs {kernel:?}, but Kernel::available() is {available:?}"
        );
    }
    let widest = if cpu_has_avx512() {
        Kernel::Avx512
    } else if cpu_has_avx2() {
        Kernel::Avx2
    } else {
        Kernel::Scalar
    };
    assert!(
        asked || Kernel::detect() == widest,
        "this CPU's widest kernel is {widest:?}, but Kernel::detect() is {:?}",
        Kernel::detect()
    );
    if available.len() == 1 {
        // Straight to stderr: the test harness captures eprintln!.
        WARN.call_once(|| {
            use std::io::Write;
            let _ = writeln!(
                std::io::stderr(),
                "simd_kernels: SIMD COMPARISON SKIPPED: this CPU has neither AVX2 nor \
                 AVX-512 (or is not x86_64), so only the scalar loop is compared with itself"
            );
        });
    }
    available
}

fn random_vec(rng: &mut Pcg64, scale: f64) -> Vec3 {
    Vec3::new(
        rng.random_range(-scale..scale),
        rng.random_range(-scale..scale),
        rng.random_range(-scale..scale),
    )
}

/// A dense random cloud, all pairs within 2.5 r listed, random springs:
/// zero, small (sticking), large (slipping) and along the normal.
fn random_state(seed: u64, n: usize) -> (Particles, Vec<PairSlot>) {
    let mut rng = Pcg64::seed_from_u64(seed);
    let side = 0.05;
    let pos: Vec<Vec3> = (0..n)
        .map(|_| {
            Vec3::new(
                rng.random_range(0.0..side),
                rng.random_range(0.0..side),
                rng.random_range(0.0..side),
            )
        })
        .collect();
    let mut p = Particles::at_rest(pos);
    for k in 0..n {
        p.vel[k] = random_vec(&mut rng, 0.5);
        p.omega[k] = random_vec(&mut rng, 50.0);
    }
    let mut pairs = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            let d = p.pos[j] - p.pos[i];
            if d.norm() < 2.5 * R {
                let spring = match rng.random_range(0..4) {
                    0 => Vec3::zeros(),
                    1 => random_vec(&mut rng, 1e-6),
                    2 => random_vec(&mut rng, 1e-3),
                    _ => d * rng.random_range(-1e-3..1e-3),
                };
                pairs.push(PairSlot {
                    i: i as u32,
                    j: j as u32,
                    spring,
                });
            }
        }
    }
    (p, pairs)
}

fn params(mu: f64) -> ForceParams {
    let m = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    ForceParams {
        pair: ContactParams::new(1e4, 0.9, 0.3, mu, 0.5 * m),
        wall: ContactParams::new(1e4, 0.9, 0.3, mu, m),
        radius: R,
    }
}

/// The law's variants (`material.damping_coefficient`,
/// `tangential_stiffness_ratio`, `dashpot_pulls`): one eta of 1 N s/m,
/// k_t / k_n = 0.5, and a dashpot that may pull.
fn variant_params(mu: f64) -> ForceParams {
    let m = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let law = |mu, m_eff| ContactParams::with(1e4, 0.5, Damping::Coefficient(1.0), mu, m_eff, true);
    ForceParams {
        pair: law(mu, 0.5 * m),
        wall: law(mu, m),
        radius: R,
    }
}

/// The Hertzian law (`material.contact_law: hertzian`) with a damping
/// rate and beta_t = beta_n: Rycroft et al.'s law, every coefficient times
/// sqrt(delta / d), one more square root per contact.
fn hertz_params(mu: f64) -> ForceParams {
    let m = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let law = |mu, m_eff| {
        ContactParams::with(1e4, 2.0 / 7.0, Damping::Rate(300.0), mu, m_eff, false)
            .with_tangential_damping(1.0)
            .hertzian(2.0 * R)
    };
    ForceParams {
        pair: law(mu, 0.5 * m),
        wall: law(mu, m),
        radius: R,
    }
}

fn bits(v: &Vec3) -> [u64; 3] {
    [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]
}

fn sum_bits(s: &ChunkSums) -> Vec<[u64; 3]> {
    (0..s.chunks())
        .flat_map(|c| {
            s.chunk(c)
                .iter()
                .flat_map(|e| [bits(&e.force), bits(&e.torque_dir)])
        })
        .collect()
}

/// Per particle, the chunk sums added up: what `forces::accumulate` adds.
fn particle_sums(s: &ChunkSums, n: usize) -> Vec<(Vec3, Vec3)> {
    let mut out = vec![(Vec3::zeros(), Vec3::zeros()); n];
    for c in 0..s.chunks() {
        for (e, a) in s.chunk(c).iter().enumerate() {
            let k = s.reach[c].particle(e) as usize;
            out[k].0 += a.force;
            out[k].1 += a.torque_dir;
        }
    }
    out
}

fn check(seed: u64, n: usize, mu: f64, dt: f64) {
    check_law(seed, n, mu, dt, params(mu));
}

/// `check` with the law `fp`; returns how many slots pull (a negative
/// normal force: only a dashpot that may pull gives one).
fn check_law(seed: u64, n: usize, mu: f64, dt: f64, fp: ForceParams) -> usize {
    let (p, pairs) = random_state(seed, n);
    // The last slots play the extra slots of fast particles (no chunk).
    let listed = pairs.len() - 37;
    let mut b = pairs.clone();
    let mut fb = vec![SlotForce::default(); pairs.len()];
    let mut sb = ChunkSums::for_pairs(&pairs[..listed]);
    assert!(sb.chunks() > 2, "several chunks ({})", sb.chunks());
    pair_pass_with(
        Kernel::Scalar,
        &mut b,
        &mut fb,
        &mut sb,
        at(&p, &fp, dt),
        true,
    );
    let touching = fb.iter().filter(|f| f.force != Vec3::zeros()).count();
    let slipping = (0..pairs.len())
        .filter(|&k| fb[k].force != Vec3::zeros() && b[k].spring.norm() > 0.0)
        .filter(|&k| {
            // |n x F_t| = |F_t|, and |F|^2 = F_n^2 + F_t^2.
            let ft = fb[k].torque_dir.norm();
            let f_n = (fb[k].force.norm_squared() - ft * ft).max(0.0).sqrt();
            ft > 0.0 && (ft - mu * f_n).abs() < 1e-6 * ft
        })
        .count();
    assert!(touching > 100, "the state has touching pairs ({touching})");

    // The chunk sums are the slot forces summed per particle (i gets F,
    // j gets -F, both get n x F_t), up to the order of the additions.
    let mut want = vec![(Vec3::zeros(), Vec3::zeros()); n];
    for (s, f) in pairs[..listed].iter().zip(&fb) {
        want[s.i as usize].0 += f.force;
        want[s.j as usize].0 -= f.force;
        want[s.i as usize].1 += f.torque_dir;
        want[s.j as usize].1 += f.torque_dir;
    }
    let scale = fb.iter().map(|f| f.force.norm()).fold(0.0, f64::max);
    for (k, (got, want)) in particle_sums(&sb, n).iter().zip(&want).enumerate() {
        assert!((got.0 - want.0).norm() <= 1e-12 * scale, "force sum of {k}");
        assert!(
            (got.1 - want.1).norm() <= 1e-12 * scale,
            "torque sum of {k}"
        );
    }

    let mut runs = Vec::new();
    for kernel in kernels() {
        let mut a = pairs.clone();
        let mut fa = vec![SlotForce::default(); pairs.len()];
        let mut sa = ChunkSums::for_pairs(&pairs[..listed]);
        pair_pass_with(kernel, &mut a, &mut fa, &mut sa, at(&p, &fp, dt), true);
        runs.push((kernel.name(), a, fa, sa));
    }
    let mut a = pairs.clone();
    let mut fa = vec![SlotForce::default(); pairs.len()];
    // The pass adds onto zeroed arrays (the per-particle sums zero them as
    // they read them: tests/neighbor.rs checks that).
    let mut sa = ChunkSums::for_pairs(&pairs[..listed]);
    // A team of three on the machine's cores: members take each other's
    // tasks.
    with_threads(3, || {
        with_team(|team| pair_pass(team, &mut a, &mut fa, &mut sa, at(&p, &fp, dt), true))
    });
    runs.push(("parallel pass", a, fa, sa));
    // Without recording, the listed slots' forces are left as they were;
    // the springs, the sums and the extra slots' forces are the same.
    for kernel in kernels() {
        let mut a = pairs.clone();
        let stale = SlotForce {
            force: Vec3::new(7.0, 8.0, 9.0),
            torque_dir: Vec3::zeros(),
        };
        let mut fa = vec![stale; pairs.len()];
        let mut sa = ChunkSums::for_pairs(&pairs[..listed]);
        pair_pass_with(kernel, &mut a, &mut fa, &mut sa, at(&p, &fp, dt), false);
        assert!(
            fa[..listed].iter().all(|f| *f == stale),
            "{kernel:?} left the slots"
        );
        assert!(
            sum_bits(&sa) == sum_bits(&sb),
            "{kernel:?} unrecorded: chunk sums"
        );
        for k in 0..pairs.len() {
            assert_eq!(
                bits(&a[k].spring),
                bits(&b[k].spring),
                "{kernel:?}: spring {k}"
            );
        }
        for k in listed..pairs.len() {
            assert_eq!(
                bits(&fa[k].force),
                bits(&fb[k].force),
                "{kernel:?}: extra {k}"
            );
        }
    }
    for (name, a, fa, sa) in &runs {
        for k in 0..pairs.len() {
            assert_eq!(
                bits(&a[k].spring),
                bits(&b[k].spring),
                "{name}: spring of slot {k}"
            );
            assert_eq!(
                bits(&fa[k].force),
                bits(&fb[k].force),
                "{name}: force of slot {k}"
            );
            assert_eq!(
                bits(&fa[k].torque_dir),
                bits(&fb[k].torque_dir),
                "{name}: torque of slot {k}"
            );
        }
        assert!(sum_bits(sa) == sum_bits(&sb), "{name}: chunk sums");
    }
    if mu > 0.0 {
        assert!(slipping > 0 || touching == 0, "some pairs slip");
    }
    // The force on i along the separation towards j: attraction.
    (0..pairs.len())
        .filter(|&k| {
            let (i, j) = (pairs[k].i as usize, pairs[k].j as usize);
            fb[k].force.dot(&(p.pos[j] - p.pos[i])) > 0.0
        })
        .count()
}

#[test]
fn lanes_match_the_scalar_law_of_each_variant() {
    // One eta for every contact, k_t / k_n = 0.5, a pulling dashpot: the
    // AVX2 and AVX-512 lanes run the same law (its pull a branch on a
    // flag shared by every lane), bit for bit.
    let mut pulling = 0;
    for seed in 40..43 {
        pulling += check_law(seed, 600, 0.3, 1e-5, variant_params(0.3));
    }
    pulling += check_law(43, 600, 0.0, 1e-5, variant_params(0.0));
    assert!(pulling > 0, "no slot pulls: the variant is not tested");
    // The Hertzian law: one more square root, the same in every lane.
    for (seed, mu) in [(44, 0.3), (45, 0.0), (46, 0.5)] {
        assert_eq!(check_law(seed, 600, mu, 1e-5, hertz_params(mu)), 0);
    }
    // The spec's law never pulls.
    assert_eq!(check_law(40, 600, 0.3, 1e-5, params(0.3)), 0);
}

#[test]
fn lanes_match_the_scalar_law_with_friction() {
    eprintln!("kernels on this CPU: {:?}", kernels());
    for seed in 0..4 {
        check(seed, 600, 0.3, 1e-5);
    }
}

#[test]
fn lanes_match_the_scalar_law_without_friction() {
    check(7, 600, 0.0, 1e-5);
}

#[test]
fn lanes_match_on_the_first_evaluation() {
    // spring_dt = 0: the very first evaluation of a new state.
    check(11, 500, 0.3, 0.0);
}

#[test]
fn blocks_with_a_remainder_and_few_pairs() {
    // 203 particles: a slot count that is not a multiple of the block size.
    for seed in 20..24 {
        check(seed, 450 + seed as usize, 0.3, 1e-5);
    }
}

/// Wall slots of random particles near the walls of the small silo (planes,
/// hopper segments, orifice lips) with random springs, and the scene. With
/// `planes_only`, the particles are in the middle of the upper bin, where
/// only the x planes are near (the kernels' plane lanes).
fn random_wall_state(
    seed: u64,
    n: usize,
    planes_only: bool,
) -> (Particles, Vec<WallSlot>, silo::scene::Scene) {
    let cfg = common::silo_config(common::SMALL_SILO, 10, "");
    let scene = cfg.scene().unwrap();
    let (y0, y1, z0) = scene.extent();
    let (ys, zs) = if planes_only {
        let mid = 0.5 * (y0 + y1);
        (mid - 0.02..mid + 0.02, 0.2..0.28)
    } else {
        (y0 - R..y1 + R, z0 - R..z0 + 0.15)
    };
    let mut rng = Pcg64::seed_from_u64(seed);
    let pos: Vec<Vec3> = (0..n)
        .map(|_| {
            Vec3::new(
                rng.random_range(-0.2 * R..scene.depth + 0.2 * R),
                rng.random_range(ys.clone()),
                rng.random_range(zs.clone()),
            )
        })
        .collect();
    let mut p = Particles::at_rest(pos);
    for k in 0..n {
        p.vel[k] = random_vec(&mut rng, 0.5);
        p.omega[k] = random_vec(&mut rng, 50.0);
    }
    let mut walls = Vec::new();
    for k in 0..n {
        for (f, &feature) in scene.features.iter().enumerate() {
            if scene.distance(feature, &p.pos[k]) < 1.5 * R {
                let spring = match rng.random_range(0..3) {
                    0 => Vec3::zeros(),
                    1 => random_vec(&mut rng, 1e-6),
                    _ => random_vec(&mut rng, 1e-3),
                };
                walls.push(WallSlot {
                    i: k as u32,
                    feature: f as u32,
                    spring,
                });
            }
        }
    }
    (p, walls, scene)
}

#[test]
fn wall_kernels_match_the_scalar_law() {
    // The law: 0 the spec's, 1 the variants' (a dashpot that pulls), 2
    // the Hertzian.
    let cases = [
        (31, 0.3, false, 0),
        (32, 0.3, false, 0),
        (33, 0.0, false, 0),
        (34, 0.3, true, 0),
        (35, 0.3, false, 1),
        (36, 0.3, true, 1),
        (37, 0.3, false, 2),
        (38, 0.0, true, 2),
    ];
    for (seed, mu, planes_only, law) in cases {
        let variant = law == 1;
        let (p, walls, scene) = random_wall_state(seed, 3000, planes_only);
        let planes = walls.iter().filter(|w| w.feature < 2).count();
        assert!(!planes_only || planes == walls.len(), "planes only");
        let fp = match law {
            0 => params(mu),
            1 => variant_params(mu),
            _ => hertz_params(mu),
        };
        let mut b = walls.clone();
        let mut fb = vec![SlotForce::default(); walls.len()];
        wall_pass_with(Kernel::Scalar, &mut b, &mut fb, &scene, at(&p, &fp, 1e-5));
        let touching = fb.iter().filter(|f| f.force != Vec3::zeros()).count();
        assert!(
            touching > 200,
            "the state has wall contacts ({touching} of {})",
            walls.len()
        );
        // Slots whose force pulls the sphere into its wall (`t.normal`
        // points from the wall to the sphere): the variant's, never the
        // spec law's.
        let pulling = (0..walls.len())
            .filter(|&k| {
                let feature = scene.features[walls[k].feature as usize];
                scene
                    .touch(feature, &p.pos[walls[k].i as usize], R)
                    .is_some_and(|t| fb[k].force.dot(&t.normal) < 0.0)
            })
            .count();
        assert_eq!(
            pulling > 0,
            variant,
            "seed {seed}: {pulling} pulling wall slots"
        );
        let mut runs = Vec::new();
        for kernel in kernels() {
            let mut a = walls.clone();
            let mut fa = vec![SlotForce::default(); walls.len()];
            wall_pass_with(kernel, &mut a, &mut fa, &scene, at(&p, &fp, 1e-5));
            runs.push((kernel.name(), a, fa));
        }
        let mut a = walls.clone();
        let mut fa = vec![SlotForce::default(); walls.len()];
        with_threads(3, || {
            with_team(|team| wall_pass(team, &mut a, &mut fa, &scene, at(&p, &fp, 1e-5)))
        });
        runs.push(("parallel pass", a, fa));
        for (name, a, fa) in &runs {
            for k in 0..walls.len() {
                assert_eq!(
                    bits(&a[k].spring),
                    bits(&b[k].spring),
                    "{name}: spring of wall slot {k}"
                );
                assert_eq!(
                    bits(&fa[k].force),
                    bits(&fb[k].force),
                    "{name}: force of wall slot {k}"
                );
                assert_eq!(
                    bits(&fa[k].torque_dir),
                    bits(&fb[k].torque_dir),
                    "{name}: torque of wall slot {k}"
                );
            }
        }
    }
}
