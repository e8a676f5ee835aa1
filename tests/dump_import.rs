//! Reading a LIGGGHTS/LAMMPS text dump for `silo import`.

use silo::io::dump::read_dump;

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
