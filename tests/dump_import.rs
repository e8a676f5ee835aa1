//! Reading a LIGGGHTS/LAMMPS text dump for `silo import`.

mod common;

use silo::io::dump::read_dump;
use silo::pack::import;
use std::path::Path;

fn write(name: &str, text: &str) -> std::path::PathBuf {
    let p = std::env::temp_dir().join(format!("silo-dump-{}-{name}", std::process::id()));
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn atoms_come_back_ordered_by_id_with_velocities() {
    let p = write(
        "ok",
        "ITEM: TIMESTEP\n50000\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\nITEM: ATOMS id type x y z vx vy vz radius c_cn\n7 1 0.01 0.2 0.3 0.5 0 0 0.006 4\n3 1 0.02 0.4 0.1 0 -1 0 0.006 5\n",
    );
    let (pos, vel) = read_dump(&p).unwrap();
    assert_eq!(pos.len(), 2);
    assert_eq!(
        (pos[0].x, pos[0].y, pos[0].z),
        (0.02, 0.4, 0.1),
        "id 3 first"
    );
    assert_eq!(vel[0].y, -1.0);
    assert_eq!(vel[1].x, 0.5);
    std::fs::remove_file(&p).unwrap();
}

#[test]
fn bad_dumps_name_the_file_and_line() {
    let p = write("nohdr", "hello\n");
    assert!(read_dump(&p)
        .unwrap_err()
        .contains("not a LAMMPS/LIGGGHTS dump"));
    std::fs::remove_file(&p).unwrap();
    let p = write("text", "ITEM: ATOMS id x y z\n1 0.1 abc 0.3\n");
    let e = read_dump(&p).unwrap_err();
    assert!(
        e.contains("line 2") && e.contains("`abc`") && e.contains(p.to_str().unwrap()),
        "{e}"
    );
    std::fs::remove_file(&p).unwrap();
    let p = write("cols", "ITEM: ATOMS id x z\n1 0.1 0.3\n");
    assert!(read_dump(&p)
        .unwrap_err()
        .contains("lack one of id, x, y, z"));
    std::fs::remove_file(&p).unwrap();
}

fn two_atoms(name: &str, y1: f64) -> std::path::PathBuf {
    write(
        name,
        &format!("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\nITEM: ATOMS id x y z vx vy vz\n1 0.02 0.1 0.1 0 0 0\n2 0.02 {y1} 0.1 0 0.1 0\n"),
    )
}

#[test]
fn an_imported_bed_starts_at_time_zero_after_relaxing() {
    let cfg = common::box_config(0.04, 0.5, 0.5, 0.9, 0.3, [0.0, 0.0, -9.81], 2);
    let p = two_atoms("import-ok", 0.3);
    let (ck, stats) = import(&cfg, Path::new("box.yaml"), &p, 10).unwrap();
    assert_eq!(ck.state.particles.len(), 2);
    assert_eq!((ck.state.time, ck.state.step), (0.0, 0));
    assert_eq!(ck.dt, cfg.time.dt);
    assert_eq!(ck.config_yaml, cfg.to_yaml());
    assert_eq!(stats.max_overlap_d, 0.0, "the two spheres are apart");
    std::fs::remove_file(&p).unwrap();
}

#[test]
fn an_import_that_does_not_fit_names_the_dump_and_the_input() {
    let cfg = common::box_config(0.04, 0.5, 0.5, 0.9, 0.3, [0.0, 0.0, -9.81], 3);
    let p = two_atoms("import-count", 0.3);
    let e = import(&cfg, Path::new("box.yaml"), &p, 10).unwrap_err();
    let name = p.display().to_string();
    assert_eq!(e, format!("{name}: 2 particles, but box.yaml expects 3"));
    std::fs::remove_file(&p).unwrap();
    let cfg = common::box_config(0.04, 0.5, 0.5, 0.9, 0.3, [0.0, 0.0, -9.81], 2);
    let p = two_atoms("import-outside", 0.8);
    let e = import(&cfg, Path::new("box.yaml"), &p, 10).unwrap_err();
    let name = p.display().to_string();
    assert!(
        e.starts_with(&format!("{name}: particle 1 at "))
            && e.ends_with("is outside the walls of box.yaml"),
        "{e}"
    );
    std::fs::remove_file(&p).unwrap();
}

/// Issue 17 item 15: a dump with a duplicated id, or a speed of 1e6 m/s,
/// was imported silently.
#[test]
fn duplicated_ids_and_impossible_speeds_are_refused() {
    let p = write(
        "dup",
        "ITEM: ATOMS id x y z\n1 0.02 0.1 0.1\n2 0.02 0.3 0.1\n1 0.02 0.2 0.1\n",
    );
    let e = read_dump(&p).unwrap_err();
    assert!(
        e.ends_with("line 4: atom id 1 appears twice (first on line 2)"),
        "{e}"
    );
    std::fs::remove_file(&p).unwrap();
    let p = write("nan", "ITEM: ATOMS id x y z\n1 0.02 nan 0.1\n");
    let e = read_dump(&p).unwrap_err();
    assert!(
        e.ends_with("line 2: atom id 1: y is not a finite number"),
        "{e}"
    );
    std::fs::remove_file(&p).unwrap();
    let cfg = common::box_config(0.04, 0.5, 0.5, 0.9, 0.3, [0.0, 0.0, -9.81], 2);
    let p = write(
        "fast",
        "ITEM: ATOMS id x y z vx vy vz\n1 0.02 0.1 0.1 0 0 0\n2 0.02 0.3 0.1 0 1e6 0\n",
    );
    let e = import(&cfg, Path::new("box.yaml"), &p, 10).unwrap_err();
    assert!(e.contains("particle 1 moves at 1e6 m/s, above"), "{e}");
    assert!(e.contains("neighbor.skin"), "{e}");
    std::fs::remove_file(&p).unwrap();
}
