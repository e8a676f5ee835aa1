//! The causes table's rule (`silo::analysis::causes`): z against the
//! control on both error bars, and the verdict, first that applies.

use silo::analysis::causes::{against_control, read_score, Estimate, LineTest, Score, Verdict};

fn e(value: f64, se: f64) -> Estimate {
    Estimate { value, se }
}

fn line(what: &str) -> LineTest {
    LineTest {
        what: what.into(),
        evident: false,
        p_value: 0.5,
        power_fraction: 0.02,
        paper_freq: 3.333,
    }
}

/// A control like the committed one: no contrast.
fn control() -> Score {
    Score {
        table2: [
            e(0.42, 0.03),
            e(-0.48, 0.02),
            e(0.46, 0.01),
            e(-0.58, 0.005),
        ],
        contrast: [e(0.03, 0.03), e(-0.1, 0.6), e(0.7, 0.6)],
        contrast_agrees: [false; 3],
        lines: [line("<F> at 600/min"), line("<V> at 6000/min")],
        pipeline: "declared".into(),
        rule: "{}".into(),
    }
}

#[test]
fn z_is_the_difference_over_the_combined_error() {
    let z = e(1.0, 0.3).z_against(&e(0.5, 0.4));
    assert!((z - 1.0).abs() < 1e-12, "{z}");
    let c = control();
    let mut s = control();
    s.contrast[0] = e(0.03 + 0.06, 0.03);
    let r = against_control("x", &s, &c);
    let want = 0.06 / (2.0f64 * 0.03 * 0.03).sqrt();
    assert!((r.contrast_z[0] - want).abs() < 1e-12);
    let nine_in_ten = 2.0 + 1.2816;
    assert!((r.detectable[0] - nine_in_ten * (2.0f64 * 0.03 * 0.03).sqrt()).abs() < 1e-12);
}

#[test]
fn the_verdict_is_the_first_rule_that_applies() {
    let c = control();
    let verdict = |f: &dyn Fn(&mut Score)| {
        let mut s = control();
        f(&mut s);
        against_control("x", &s, &c).verdict
    };
    assert_eq!(verdict(&|_| {}), Verdict::NothingDetectable);
    // Just under 2 combined errors: nothing.
    assert_eq!(
        verdict(&|s| s.contrast[0].value = 0.03 + 1.99 * (2.0f64).sqrt() * 0.03),
        Verdict::NothingDetectable
    );
    assert_eq!(
        verdict(&|s| s.contrast[0].value = 0.03 + 2.01 * (2.0f64).sqrt() * 0.03),
        Verdict::MovesTheContrast
    );
    assert_eq!(
        verdict(&|s| s.contrast[2].value = 0.7 - 3.0),
        Verdict::MovesItAway
    );
    // Towards the paper on one measure and away on another: it moves.
    assert_eq!(
        verdict(&|s| {
            s.contrast[1].value = 3.0;
            s.contrast[2].value = -3.0;
        }),
        Verdict::MovesTheContrast
    );
    assert_eq!(
        verdict(&|s| s.table2[1].value = -0.6),
        Verdict::ChangesTable2
    );
    // A contrast move outranks a Table 2 change.
    assert_eq!(
        verdict(&|s| {
            s.table2[1].value = -0.6;
            s.contrast[2].value = -3.0;
        }),
        Verdict::MovesItAway
    );
    // The compare's three contrast verdicts agree: it reproduces, whatever the z.
    assert_eq!(
        verdict(&|s| s.contrast_agrees = [true; 3]),
        Verdict::Reproduces
    );
    assert_eq!(
        verdict(&|s| s.contrast_agrees = [true, true, false]),
        Verdict::NothingDetectable
    );
}

#[test]
fn the_committed_control_reads_and_a_foreign_file_is_refused_by_name() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let s = read_score(&dir.join("docs/reproduction/data/causes/control/score.json")).unwrap();
    assert!((s.table2[0].value - 0.4237).abs() < 1e-3, "{:?}", s.table2);
    assert!((s.contrast[0].value - 0.0323).abs() < 1e-3);
    assert!(!s.lines[1].evident);
    assert!((s.lines[1].power_fraction - 0.022).abs() < 1e-3);
    let p = std::env::temp_dir().join(format!("silo-causes-{}.json", std::process::id()));
    std::fs::write(&p, r#"{"runs": []}"#).unwrap();
    let m = read_score(&p).unwrap_err().to_string();
    assert!(
        m.contains(&p.display().to_string()) && m.contains("no reference.rows"),
        "{m}"
    );
    // A zero error bar (z would be NaN and pass every threshold), and an
    // unknown verdict, are refused by name.
    let committed =
        std::fs::read_to_string(dir.join("docs/reproduction/data/causes/control/score.json"))
            .unwrap();
    let mut j: serde_json::Value = serde_json::from_str(&committed).unwrap();
    j["reference"]["contrast"][0]["se"] = 0.0.into();
    std::fs::write(&p, j.to_string()).unwrap();
    let m = read_score(&p).unwrap_err().to_string();
    assert!(m.contains("an error bar above 0"), "{m}");
    let mut j: serde_json::Value = serde_json::from_str(&committed).unwrap();
    j["reference"]["contrast"][1]["verdict"] = "maybe".into();
    std::fs::write(&p, j.to_string()).unwrap();
    let m = read_score(&p).unwrap_err().to_string();
    assert!(m.contains("not agrees or differs"), "{m}");
}

#[test]
fn a_case_scored_under_another_pipeline_is_refused() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let committed =
        std::fs::read_to_string(root.join("docs/reproduction/data/causes/control/score.json"))
            .unwrap();
    let dir = std::env::temp_dir().join(format!("silo-causes-dir-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    for case in ["control", "other"] {
        std::fs::create_dir_all(dir.join(case)).unwrap();
    }
    std::fs::write(dir.join("control/score.json"), &committed).unwrap();
    let mut j: serde_json::Value = serde_json::from_str(&committed).unwrap();
    j["pipeline"] = "another window".into();
    std::fs::write(dir.join("other/score.json"), j.to_string()).unwrap();
    let m = silo::analysis::causes::score_cases(&dir, "control")
        .unwrap_err()
        .to_string();
    assert!(
        m.contains("scored with another pipeline or rule than the control"),
        "{m}"
    );
}
