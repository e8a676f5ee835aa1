//! `silo-tools profile`: radial profiles of v_z in a revolved vessel, on
//! made-up frames of a known velocity field (plug flow, a parabola).

mod analysis_common;
use analysis_common::{frame_at_zero, rng, scratch, write_frames, TestFrame};
use rand::RngExt;
use silo::analysis::field::{Frame, FrameInfo};
use silo::analysis::profile::{disk_in_circle, profiles_of, ring_volumes, Binning, ProfileSpec};
use std::process::Command;

const R: f64 = 0.5;

/// `n` points uniform in the cylinder r < R, 0 < z < 1, with v_z = f(r).
fn frame(k: usize, n: usize, seed: u64, f: impl Fn(f64) -> f64) -> Frame {
    let mut g = rng(seed);
    let (mut position, mut velocity) = (Vec::new(), Vec::new());
    for _ in 0..n {
        // Uniform in area: r = R sqrt(u).
        let r = R * g.random::<f64>().sqrt();
        let a = 2.0 * std::f64::consts::PI * g.random::<f64>();
        position.push([r * a.cos(), r * a.sin(), g.random::<f64>()]);
        velocity.push([0.01, -0.02, f(r)]);
    }
    Frame {
        info: FrameInfo {
            name: format!("frame_{k:06}"),
            time: k as f64,
            step: k as u64,
            particles: n,
        },
        id: (0..n as u64).collect(),
        position,
        velocity,
        passes: None,
    }
}

fn spec(binning: Binning, normalise: bool) -> ProfileSpec {
    ProfileSpec {
        heights: vec![0.3, 0.7],
        thickness: 0.1,
        bins: 8,
        binning,
        radius: R,
        from: None,
        to: None,
        normalise,
        diameter: None,
        batches: None,
    }
}

#[test]
fn plug_flow_gives_one_velocity_at_every_radius() {
    let u = -3e-3;
    let frames: Vec<Frame> = (0..5)
        .map(|k| frame(k, 20_000, 10 + k as u64, |_| u))
        .collect();
    for binning in [Binning::Width, Binning::Area] {
        let p = profiles_of(&frames, &spec(binning, false)).unwrap();
        assert_eq!(p.len(), 2);
        for q in &p {
            // The mean of equal numbers is that number to round-off.
            assert!((q.mean_vz - u).abs() < 1e-15, "{}", q.mean_vz);
            for b in &q.bins {
                assert!(b.frames == 5 && b.samples > 0, "{b:?}");
                assert!((b.vz - u).abs() < 1e-15, "{b:?}");
                assert!(b.err < 1e-15, "{b:?}");
            }
        }
        let p = profiles_of(&frames, &spec(binning, true)).unwrap();
        for b in p.iter().flat_map(|q| &q.bins) {
            assert!((b.vz - 1.0).abs() < 1e-12, "{b:?}");
        }
    }
}

#[test]
fn a_parabolic_profile_gives_each_annulus_its_mean() {
    let u = -2e-3;
    let f = |r: f64| u * (1.0 - r * r / (R * R));
    let frames: Vec<Frame> = (0..16)
        .map(|k| frame(k, 20_000, 100 + k as u64, f))
        .collect();
    for binning in [Binning::Width, Binning::Area] {
        let s = spec(binning, false);
        let edges = s.edges();
        assert_eq!(edges.len(), 9);
        assert!((edges[8] - R).abs() < 1e-15);
        if binning == Binning::Area {
            // Equal areas: r_k^2 in equal steps.
            for w in edges.windows(2) {
                assert!(((w[1] * w[1] - w[0] * w[0]) - R * R / 8.0).abs() < 1e-15);
            }
        }
        let p = profiles_of(&frames, &s).unwrap();
        for q in &p {
            for b in &q.bins {
                // Over an annulus [a, b] uniform in area, the mean of
                // 1 - r^2/R^2 is 1 - (a^2 + b^2) / 2R^2.
                let want = u * (1.0 - (b.r_lo * b.r_lo + b.r_hi * b.r_hi) / (2.0 * R * R));
                // The frames' own scatter sets the error bar; with 16
                // frames (t, 15 degrees of freedom) 5 of them leaves a true
                // bin out about once in 6000.
                assert!(b.err > 0.0, "{b:?}");
                assert!((b.vz - want).abs() < 5.0 * b.err, "{b:?} against {want}");
                // And it is small: a bin of a few hundred spheres.
                assert!(b.err < 0.02 * u.abs(), "{b:?}");
            }
            // The flux of the parabola over the disk is half the centre's.
            assert!(
                (q.mean_vz - 0.5 * u).abs() < 0.01 * u.abs(),
                "{}",
                q.mean_vz
            );
        }
        let p = profiles_of(&frames, &spec(binning, true)).unwrap();
        let inner = &p[0].bins[0];
        let want = 2.0 * (1.0 - (inner.r_lo.powi(2) + inner.r_hi.powi(2)) / (2.0 * R * R));
        assert!(
            (inner.vz - want).abs() < 5.0 * inner.err + 0.02,
            "{inner:?}"
        );
    }
}

#[test]
fn spheres_outside_the_slab_or_the_radius_are_left_out() {
    let mut f = frame(0, 8000, 7, |_| -1e-3);
    // Ones above the slabs, and ones beyond R, moving up fast: any of them
    // counted would show.
    f.position.push([0.1, 0.0, 0.36]);
    f.velocity.push([0.0, 0.0, 5.0]);
    f.position.push([0.6, 0.0, 0.3]);
    f.velocity.push([0.0, 0.0, 5.0]);
    f.id.extend([8000, 8001]);
    let p = profiles_of(&[f], &spec(Binning::Width, false)).unwrap();
    for b in p.iter().flat_map(|q| &q.bins) {
        assert!((b.vz + 1e-3).abs() < 1e-15, "{b:?}");
        // One frame: no spread to take an error bar from.
        assert!(b.err.is_nan());
    }
}

#[test]
fn bad_settings_are_refused_with_the_option_named() {
    let frames = [frame(0, 100, 3, |_| 1e-3)];
    let e = profiles_of(&frames, &spec(Binning::Width, true)).unwrap_err();
    assert!(
        e.message().contains("--normalise") && e.message().contains("not downward"),
        "{e}"
    );
    let mut s = spec(Binning::Width, false);
    s.heights.clear();
    assert!(profiles_of(&frames, &s)
        .unwrap_err()
        .message()
        .contains("--height"));
    let mut s = spec(Binning::Width, false);
    s.radius = 0.0;
    assert!(profiles_of(&frames, &s)
        .unwrap_err()
        .message()
        .contains("--radius must be > 0"));
    let mut s = spec(Binning::Area, false);
    s.bins = 0;
    assert!(profiles_of(&frames, &s)
        .unwrap_err()
        .message()
        .contains("--bins"));
    let mut s = spec(Binning::Width, false);
    s.diameter = Some(-0.06);
    assert!(profiles_of(&frames, &s)
        .unwrap_err()
        .message()
        .contains("--diameter must be > 0"));
}

#[test]
fn a_sphere_cut_by_rings_and_planes_has_the_solid_geometry_volumes() {
    use std::f64::consts::PI;
    let a = 0.03;
    let ball = 4.0 / 3.0 * PI * a * a * a;
    let close = |got: f64, want: f64| (got - want).abs() <= 2e-5 * ball;
    // Lens areas: the disk inside the circle, the circle inside the disk,
    // the two apart, and two equal circles each through the other's
    // centre, 2 q^2 (pi/3 - sqrt(3)/4).
    let near = |got: f64, want: f64| (got - want).abs() < 1e-15;
    assert!(near(disk_in_circle(0.01, 0.0, 0.02), PI * 1e-4));
    assert!(near(disk_in_circle(0.03, 0.005, 0.02), PI * 4e-4));
    assert_eq!(disk_in_circle(0.01, 0.5, 0.02), 0.0);
    let q = 0.02;
    let lens = 2.0 * q * q * (PI / 3.0 - 3f64.sqrt() / 4.0);
    assert!(
        (disk_in_circle(q, q, q) - lens).abs() < 1e-15,
        "{}",
        disk_in_circle(q, q, q)
    );
    // On the axis, inside the cylinder r < rho < a: the sphere less its two
    // caps beyond the cylinder, 4 pi/3 (a^3 - (a^2 - rho^2)^(3/2)).
    let rho = 0.018;
    let v = ring_volumes(&[[0.0, 0.0, 1.0]], a, &[0.0, rho, 0.1], 0.0, 2.0);
    let inner = 4.0 * PI / 3.0 * (a.powi(3) - (a * a - rho * rho).powf(1.5));
    assert!(close(v[0], inner), "{} {inner}", v[0]);
    assert!(close(v[0] + v[1], ball), "{v:?}");
    // Off the axis, across three rings: the whole ball over the rings; a
    // plane through the centre takes half; a plane a/2 above the centre
    // leaves the ball less its cap of height a/2, pi h^2 (3a - h) / 3.
    let c = [[0.05, 0.02, 1.0]];
    let edges = [0.0, 0.04, 0.055, 0.09, 0.2];
    let whole: f64 = ring_volumes(&c, a, &edges, 0.0, 2.0).iter().sum();
    assert!(close(whole, ball), "{whole} {ball}");
    let half: f64 = ring_volumes(&c, a, &edges, 0.0, 1.0).iter().sum();
    assert!(close(half, 0.5 * ball), "{half}");
    let h = 0.5 * a;
    let capped: f64 = ring_volumes(&c, a, &edges, 0.0, 1.0 + a - h).iter().sum();
    assert!(
        close(capped, ball - PI * h * h * (3.0 * a - h) / 3.0),
        "{capped}"
    );
    // Every ring gets a share, and none a negative one.
    let rings = ring_volumes(&c, a, &edges, 0.0, 2.0);
    assert!(
        rings[..3].iter().all(|&v| v > 0.0) && rings[3] == 0.0,
        "{rings:?}"
    );
}

#[test]
fn a_cubic_lattice_of_touching_spheres_reads_pi_over_six() {
    // Spheres of diameter d on a cubic lattice of spacing d filling the
    // cylinder: pi/6 = 0.5236 in every ring far from the cylinder's wall,
    // the slab four layers thick. Counted by centre a ring would read the
    // lattice's rows, not its volume.
    let d = 0.02;
    let (mut position, mut velocity) = (Vec::new(), Vec::new());
    for i in -30..=30 {
        for j in -30..=30 {
            for k in 0..20 {
                let p = [i as f64 * d + 0.003, j as f64 * d - 0.007, k as f64 * d];
                if p[0].hypot(p[1]) < R + d {
                    position.push(p);
                    velocity.push([0.0, 0.0, -1e-3]);
                }
            }
        }
    }
    let f = frame_at_zero(position, velocity);
    let mut s = spec(Binning::Area, false);
    s.heights = vec![0.2];
    s.thickness = 4.0 * d;
    s.radius = 0.4;
    s.diameter = Some(d);
    let p = profiles_of(&[f], &s).unwrap();
    for b in &p[0].bins {
        assert!(
            (b.solid_fraction - std::f64::consts::PI / 6.0).abs() < 0.01,
            "{b:?}"
        );
        assert!(b.solid_fraction_err.is_nan());
    }
}

#[test]
fn the_command_prints_writes_csv_and_the_figure() {
    let dir = scratch("profile_cli");
    let path = dir.join("frames.h5");
    let tf: Vec<TestFrame> = (0..3)
        .map(|k| {
            let f = frame(k, 3000, 50 + k as u64, |_| -1e-3);
            TestFrame {
                time: k as f64,
                position: f.position,
                velocity: f.velocity,
            }
        })
        .collect();
    write_frames(&path, "silo-frames", 1, &tf);
    let (csv, png) = (dir.join("p.csv"), dir.join("p.png"));
    let out = Command::new(env!("CARGO_BIN_EXE_silo-tools"))
        .args([
            "profile",
            path.to_str().unwrap(),
            "--height",
            "0.5",
            "--radius",
            "0.5",
        ])
        .args([
            "--thickness",
            "0.2",
            "--bins",
            "4",
            "--binning",
            "area",
            "--normalise",
            "--diameter",
            "0.012",
        ])
        .arg("--csv")
        .arg(&csv)
        .arg("--plot")
        .arg(&png)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("4 bins of equal area"), "{stdout}");
    assert!(stdout.contains("solid_fraction"), "{stdout}");
    assert_eq!(stdout.matches("1.00000e0").count(), 4, "{stdout}");
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 5);
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
}

#[test]
fn batch_error_bars_follow_a_correlated_series_that_frame_to_frame_ones_miss() {
    use silo::analysis::profile::over_frames;
    // One bin's values over 40 frames that hold one level for 10 frames
    // at a time: frame to frame they look like 40 samples, but there are 4.
    let levels = [-1.0, -3.0, -2.0, -4.0];
    let values: Vec<f64> = (0..40).map(|k| levels[k / 10]).collect();
    let (m, naive) = over_frames(&values, None);
    let (mb, batched) = over_frames(&values, Some(4));
    assert_eq!(m, -2.5);
    assert_eq!(mb, m);
    // The 4 batch means are the levels: their spread over sqrt(4).
    let s = (levels.iter().map(|l| (l + 2.5f64).powi(2)).sum::<f64>() / 3.0).sqrt();
    assert!((batched - s / 2.0).abs() < 1e-12, "{batched}");
    assert!(batched > 2.5 * naive, "{batched} against {naive}");
    // Uncorrelated values: the two agree to within their own noise.
    let mut g = rng(7);
    let white: Vec<f64> = (0..4000).map(|_| g.random::<f64>()).collect();
    let (_, a) = over_frames(&white, None);
    let (_, b) = over_frames(&white, Some(20));
    assert!((b / a - 1.0).abs() < 0.4, "{b} against {a}");
    // Unequal batches (41 into 4): sizes 10, 10, 10, 11.
    let v: Vec<f64> = (0..41).map(|k| k as f64).collect();
    let (_, e) = over_frames(&v, Some(4));
    let means = [4.5, 14.5, 24.5, 35.0];
    let mm = means.iter().sum::<f64>() / 4.0;
    let sd = (means.iter().map(|x| (x - mm).powi(2)).sum::<f64>() / 3.0).sqrt();
    assert!((e - sd / 2.0).abs() < 1e-12, "{e}");
    // Fewer than two frames a batch: the mean, no error bar.
    let (m3, e3) = over_frames(&[1.0, 2.0, 3.0], Some(4));
    assert_eq!(m3, 2.0);
    assert!(e3.is_nan());
    let seven: Vec<f64> = (0..7).map(f64::from).collect();
    assert!(over_frames(&seven, Some(4)).1.is_nan());
    assert!(over_frames(&[seven.clone(), vec![7.0]].concat(), Some(4))
        .1
        .is_finite());
}

#[test]
fn the_profile_takes_its_error_bars_from_batches_when_asked() {
    // A slab whose plug-flow speed holds for 5 frames at a time.
    let speeds = [-1e-3, -3e-3, -2e-3, -4e-3];
    let frames: Vec<Frame> = (0..20)
        .map(|k| frame(k, 4_000, 40 + k as u64, |_| speeds[k / 5]))
        .collect();
    let mut sp = spec(Binning::Area, false);
    let naive = profiles_of(&frames, &sp).unwrap();
    sp.batches = Some(4);
    let batched = profiles_of(&frames, &sp).unwrap();
    for (a, b) in naive[0].bins.iter().zip(&batched[0].bins) {
        assert_eq!(a.vz, b.vz);
        assert!(b.err > 2.0 * a.err, "{} against {}", b.err, a.err);
    }
    sp.batches = Some(1);
    let e = profiles_of(&frames, &sp).unwrap_err().to_string();
    assert!(e.contains("--batches must lie in 2..=10000"), "{e}");
}
