//! Compile `c/drive.c` against the committed header and the static library cargo
//! built for this test run, run it, and check what it prints against viscera run
//! directly from Rust. Needs a C compiler (`$CC`, else `cc`) and, for the header's
//! C++ check, a C++ compiler (`$CXX`, else `c++`).

// The tests call the C functions, which are `unsafe extern "C" fn`s.
#![allow(unsafe_code)]

mod common;

use common::*;
use std::path::{Path, PathBuf};
use std::process::Command;
use viscera::scenes::DefaultScene;
use viscera::{Material, SceneBuilder, Tissue};

/// The static library of this crate: cargo writes it next to the test executable
/// (`target/<profile>/deps/`), or uplifts it one level up for `cargo build`.
fn static_lib() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let deps = exe.parent().expect("deps directory");
    let name = if cfg!(windows) {
        "viscera_capi.lib"
    } else {
        "libviscera_capi.a"
    };
    [deps, deps.parent().unwrap_or(deps)]
        .iter()
        .map(|d| d.join(name))
        .find(|p| p.exists())
        .unwrap_or_else(|| {
            panic!(
                "{name} not found in {} or its parent: `cargo test -p viscera-capi` builds it \
                 (crate-type staticlib)",
                deps.display()
            )
        })
}

fn compiler(var: &str, default: &str) -> String {
    std::env::var(var).unwrap_or_else(|_| default.to_owned())
}

fn run(cmd: &mut Command) -> std::process::Output {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("could not start {cmd:?}: {e}"));
    assert!(
        out.status.success(),
        "{cmd:?} failed ({}):\n{}{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn include_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("include")
}

/// The value after `key` on the line starting with `prefix`.
fn field<'a>(stdout: &'a str, prefix: &str, key: &str) -> &'a str {
    let line = stdout
        .lines()
        .find(|l| l.starts_with(prefix) && l.contains(key))
        .unwrap_or_else(|| panic!("no line '{prefix} ... {key}' in:\n{stdout}"));
    let rest = &line[line.find(key).unwrap() + key.len()..];
    rest.trim_start()
}

fn floats(s: &str, n: usize) -> Vec<f32> {
    s.split_whitespace()
        .take(n)
        .map(|x| x.parse::<f32>().expect("a float"))
        .collect()
}

#[test]
fn the_c_program_builds_steps_and_checks_errors() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("capi-drive");
    std::fs::create_dir_all(&dir).unwrap();
    let exe = dir.join("drive");
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/c/drive.c");
    let mut cc = Command::new(compiler("CC", "cc"));
    cc.args([
        "-std=c99",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-pedantic",
        "-O1",
    ])
    .arg("-I")
    .arg(include_dir())
    .arg(&src)
    .arg(static_lib())
    .args(["-lpthread", "-ldl", "-lm"])
    .arg("-o")
    .arg(&exe);
    run(&mut cc);
    let beam_file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/beam.toml");
    // A misspelt material on line 6.
    let bad_file = dir.join("bad.toml");
    std::fs::write(
        &bad_file,
        "version = 1\n[[body]]\nname = \"b\"\nkind = \"solid\"\nshape = { type = \"box\", \
         min = [0.0, 0.0, 0.0], size = [0.1, 0.1, 0.1], cells = [1, 1, 1] }\nmaterial = \"livr\"\n",
    )
    .unwrap();
    let bad_error = viscera::scene_file::load(&bad_file)
        .and_then(|f| f.build().map(|_| ()))
        .unwrap_err();
    assert_eq!(bad_error.line, 6, "{bad_error}");
    let out = run(Command::new(&exe).arg(&beam_file).arg(&bad_file));
    let stdout = String::from_utf8(out.stdout).expect("UTF-8 output");
    println!("{stdout}");

    for line in [
        format!("viscera {}, C ABI 1", env!("CARGO_PKG_VERSION")),
        "error: node 23 is not kinematic".to_owned(),
        "error: dst_len = 3 floats is too small: 24 nodes need 72".to_owned(),
        "scene: nodes=681 bodies=3 tools=1".to_owned(),
        "error: tool 3 does not exist (the world has 1 tools)".to_owned(),
        "error: builder is NULL".to_owned(),
        "error: body 0 'beam': tet 3 refers to node 99, but the body has 24 nodes".to_owned(),
        "error: no body is called 'liver' (the bodies: 'beam')".to_owned(),
        "error: no drive is called 'probe' (the drives: none)".to_owned(),
        "scene_file: nodes=650 frames=120 played=60".to_owned(),
        format!("error: {bad_error}"),
        "error: tissue.n_prony = 5 is more than VISC_MAX_PRONY (4)".to_owned(),
        "error: tissue.prony_tau[1] = -1 must be finite and > 0".to_owned(),
        "drive.c: all checks passed".to_owned(),
    ] {
        assert!(
            stdout.lines().any(|l| l == line),
            "missing line '{line}' in:\n{stdout}"
        );
    }
    assert!(
        stdout.contains("beam: nodes=24 tets=30 frames=120"),
        "{stdout}"
    );

    // The beam's tip, as viscera computes it when driven from Rust: the same bits.
    let mesh = beam_mesh();
    let mut scene = SceneBuilder::new();
    let b = scene.solid("beam", &mesh, &Material::liver());
    scene.pin(b, &pinned());
    let (mut world, _) = scene.build().unwrap();
    for _ in 0..FRAMES {
        world.step();
    }
    let tip = world.positions()[node_index(NX, 1, 1) as usize].z;
    let printed = floats(field(&stdout, "beam:", "tip_z="), 1)[0];
    assert_eq!(
        printed.to_bits(),
        tip.to_bits(),
        "C {printed} vs Rust {tip}"
    );

    // The same beam of the liver tissue, from Rust: the same bits.
    let mut scene = SceneBuilder::new();
    let b = scene.solid("beam", &mesh, &Tissue::liver());
    scene.pin(b, &pinned());
    let (mut world, _) = scene.build().unwrap();
    for _ in 0..FRAMES {
        world.step();
    }
    let tip = world.positions()[node_index(NX, 1, 1) as usize].z;
    let printed = floats(field(&stdout, "tissue:", "tip_z="), 1)[0];
    assert_eq!(
        printed.to_bits(),
        tip.to_bits(),
        "C {printed} vs Rust {tip}"
    );

    // beam.toml played for 60 frames from Rust: the same bits.
    let mut scene = viscera::scene_file::load(&beam_file)
        .unwrap()
        .build()
        .unwrap();
    for _ in 0..60 {
        scene.advance();
    }
    let last_z = scene.world.positions().last().unwrap().z;
    let printed = floats(field(&stdout, "scene_file:", "last_z="), 1)[0];
    assert_eq!(
        printed.to_bits(),
        last_z.to_bits(),
        "C {printed} vs Rust {last_z}"
    );

    // The grasper's force and torque after the same 2 s of script: the same bits.
    let mut s = DefaultScene::new();
    for frame in 1..=FRAMES {
        s.drive(f64::from(frame) / 60.0);
        s.world.step();
    }
    let (f, t) = s.world.tool_wrench(s.tool);
    let force = floats(field(&stdout, "scene:", "force="), 3);
    let torque = floats(field(&stdout, "scene:", "torque="), 3);
    assert_eq!(
        bits(&force),
        bits(&f.to_array()),
        "force C {force:?} vs Rust {f}"
    );
    assert_eq!(
        bits(&torque),
        bits(&t.to_array()),
        "torque C {torque:?} vs Rust {t}"
    );
}

#[test]
fn the_header_compiles_as_cpp() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("capi-cpp");
    std::fs::create_dir_all(&dir).unwrap();
    let src = dir.join("check.cpp");
    std::fs::write(
        &src,
        "#include \"viscera.h\"\n\
         static_assert(sizeof(ViscMaterial) == 68, \"ViscMaterial\");\n\
         static_assert(sizeof(ViscSettings) == 40, \"ViscSettings\");\n\
         static_assert(sizeof(ViscPose) == 32, \"ViscPose\");\n\
         static_assert(sizeof(ViscTissue) == 124, \"ViscTissue\");\n\
         int main() { ViscPose p; return viscera_pose_default(&p) == VISC_OK ? 0 : 1; }\n",
    )
    .unwrap();
    let mut cxx = Command::new(compiler("CXX", "c++"));
    cxx.args([
        "-std=c++11",
        "-fsyntax-only",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-pedantic",
    ])
    .arg("-I")
    .arg(include_dir())
    .arg(&src);
    run(&mut cxx);
}
