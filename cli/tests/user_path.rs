//! The path a user with only a surface mesh takes, through the `viscera` binary:
//! a closed OBJ surface in millimetres → `viscera mesh info` → `viscera mesh
//! tetrahedralize` → a scene file naming the tet mesh → `viscera run SCENE --vtk DIR
//! --json` → VTK files ParaView opens (read back here with viscera's own reader) and
//! a CSV of observables. Also: malformed inputs give located errors and exit 2.

use std::path::{Path, PathBuf};
use std::process::Command;
use viscera::geometry::procedural::icosphere;
use viscera::glam::Vec3;
use viscera::io::{load_mesh, write_obj, ImportOptions};

fn viscera() -> Command {
    Command::new(env!("CARGO_BIN_EXE_viscera"))
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("viscera-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn run_ok(cmd: &mut Command) -> String {
    let out = cmd.output().expect("run viscera");
    assert!(
        out.status.success(),
        "{cmd:?} failed: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8")
}

fn json(s: &str) -> serde_json::Value {
    serde_json::from_str(s.trim()).unwrap_or_else(|e| panic!("{e}: {s}"))
}

/// A 40 mm-radius sphere surface written in millimetres.
fn write_surface(dir: &Path) -> PathBuf {
    let mut s = icosphere(Vec3::ZERO, 40.0, 3);
    for p in &mut s.positions {
        *p += Vec3::new(0.0, 0.0, 100.0);
    }
    let path = dir.join("organ.obj");
    let mut f = std::fs::File::create(&path).expect("create");
    write_obj(&mut f, &s).expect("write obj");
    path
}

#[test]
fn surface_to_paraview() {
    let dir = temp_dir("path");
    let obj = write_surface(&dir);

    let info = json(&run_ok(
        viscera()
            .args(["mesh", "info"])
            .arg(&obj)
            .args(["--scale", "0.001", "--json"]),
    ));
    assert_eq!(info["closed"], true);
    assert_eq!(info["inside_out"], false);
    assert_eq!(info["tets"], 0);
    let v = info["volume"].as_f64().expect("volume");
    let sphere = 4.0 / 3.0 * std::f64::consts::PI * 0.04_f64.powi(3);
    // A 642-node icosphere encloses a little less than its circumscribed sphere.
    assert!(
        v < sphere && v > 0.97 * sphere,
        "surface volume {v} vs sphere {sphere}"
    );

    let msh = dir.join("organ.msh");
    let q = json(&run_ok(
        viscera()
            .args(["mesh", "tetrahedralize"])
            .arg(&obj)
            .arg(&msh)
            .args(["--nodes", "600", "--scale", "0.001", "--json"]),
    ));
    assert_eq!(q["inverted"], 0);
    assert!(
        q["min_dihedral_deg"].as_f64().expect("angle") >= 10.0,
        "{q}"
    );
    let nodes = q["nodes"].as_u64().expect("nodes");
    assert!((300..=900).contains(&nodes), "{nodes} nodes for 600 asked");
    let tets = load_mesh(&msh, &ImportOptions::default()).expect("the written mesh reads");
    assert_eq!(tets.positions.len() as u64, nodes);
    let tv: f64 = tets.tet_mesh().expect("tets").volume();
    assert!(
        (tv / v - 1.0).abs() < 0.05,
        "tet volume {tv} vs surface {v}"
    );

    let scene = dir.join("organ.toml");
    let csv = dir.join("out/organ.csv");
    std::fs::write(
        &scene,
        format!(
            "version = 1\n[settings]\nframes = 20\n[[body]]\nname = \"organ\"\nkind = \"solid\"\nmesh = \"organ.msh\"\nmaterial = \"liver\"\npin = {{ above = {{ axis = \"z\", value = -0.01, relative_to = \"max\" }} }}\n[output]\ncsv = \"{}\"\n",
            csv.display()
        ),
    )
    .expect("write scene");
    let vtk = dir.join("vtk");
    let run = json(&run_ok(
        viscera()
            .arg("run")
            .arg(&scene)
            .arg("--vtk")
            .arg(&vtk)
            .arg("--json"),
    ));
    assert_eq!(run["frames"], 20, "{run}");

    let pvd = std::fs::read_to_string(vtk.join("series.pvd")).expect("series.pvd");
    assert_eq!(
        pvd.matches("<DataSet").count(),
        40,
        "surface and volume per frame"
    );
    let last = load_mesh(
        &vtk.join("organ_volume_00020.vtk"),
        &ImportOptions::default(),
    )
    .expect("the volume file reads back");
    assert_eq!(last.tets, tets.tets);
    // Pinned at its top, the organ sags under gravity: its lowest point moves down.
    let low = |p: &[Vec3]| p.iter().map(|p| p.z).fold(f32::INFINITY, f32::min);
    assert!(low(&last.positions) < low(&tets.positions) - 1e-5);
    assert!(last.positions.iter().all(|p| p.is_finite()));

    let rows = std::fs::read_to_string(&csv).expect("csv");
    let header = rows.lines().next().expect("header");
    assert!(
        header.starts_with(
            "frame,time,ms,contacts,max_penetration,kinetic_energy,faults,volume_ratio_organ"
        ),
        "{header}"
    );
    assert_eq!(rows.lines().count(), 21);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn malformed_inputs_are_located() {
    let dir = temp_dir("bad");
    let obj = dir.join("bad.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n").expect("write");
    let out = viscera()
        .args(["mesh", "info"])
        .arg(&obj)
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.obj:4"), "{err}");

    let scene = dir.join("bad.toml");
    std::fs::write(
        &scene,
        "version = 1\n[settings]\nframes = 5\nsubstepz = 3\n",
    )
    .expect("write");
    let out = viscera().arg("run").arg(&scene).output().expect("run");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml:4"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
