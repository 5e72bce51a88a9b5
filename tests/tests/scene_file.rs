//! Scene files: every example in `scenes/` parses, builds and runs; files describing
//! the embedded scenes and experiments give the same worlds as the Rust
//! constructions (bit for bit where the construction is the same); a parsed file
//! writes back to an equal one; errors name the file, line and field; tool paths
//! interpolate as computed by hand.

use glam::{Quat, Vec3};
use std::path::{Path, PathBuf};
use viscera::geometry::procedural::icosphere;
use viscera::geometry::procedural::{box_tets, gallbladder, liver};
use viscera::scene_file::{self, LoadedScene, SceneFile, SceneFileError};
use viscera::scenes::{
    BeamScene, DefaultScene, LiverScene, GALLBLADDER_CENTER, GALLBLADDER_NODES, LIVER_CENTER,
    LIVER_NODES,
};
use viscera::{
    Elasticity, Material, NodeId, NodeKind, PronyTerm, SceneBuilder, SolverSettings, SpringMapping,
    SpringMode, StrainLimit, Tissue, World,
};

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes")
}

fn scene_files() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(scenes_dir())
        .expect("scenes/ exists")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

fn load(name: &str) -> LoadedScene {
    let file = scene_file::load(scenes_dir().join(name)).unwrap_or_else(|e| panic!("{e}"));
    file.build().unwrap_or_else(|e| panic!("{e}"))
}

fn bits(w: &World) -> Vec<[u32; 3]> {
    w.positions()
        .iter()
        .map(|p| p.to_array().map(f32::to_bits))
        .collect()
}

/// The settings of the embedded scenes, spelled out: 60 frames/s, 8 substeps, 4
/// sweeps, standard gravity.
fn sixty_hz() -> SolverSettings {
    SolverSettings {
        frame_dt: 1.0 / 60.0,
        substeps: 8,
        iterations: 4,
        gravity: Vec3::new(0.0, 0.0, -9.81),
        ..SolverSettings::default()
    }
}

#[test]
fn every_scene_file_parses_builds_and_runs() {
    let files = scene_files();
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for want in [
        "beam.toml",
        "beam_volume.toml",
        "cholecystectomy.toml",
        "cube_creep.toml",
        "gallbladder.toml",
        "liver.toml",
        "liver_tissue.toml",
        "nonlinearity.toml",
        "recovery.toml",
        "relaxation.toml",
    ] {
        assert!(names.iter().any(|n| n == want), "scenes/{want} is missing");
    }
    for path in &files {
        let file = scene_file::load(path).unwrap_or_else(|e| panic!("{e}"));
        let mut scene = file.build().unwrap_or_else(|e| panic!("{e}"));
        assert!(scene.frames > 0, "{}", path.display());
        for _ in 0..5 {
            scene.advance();
        }
        assert_eq!(scene.world.frame(), 5);
        assert!(
            scene.world.positions().iter().all(|p| p.is_finite()),
            "{}: non-finite positions",
            path.display()
        );
    }
}

#[test]
fn beam_file_equals_the_builder_bit_for_bit() {
    let mut from_file = load("beam.toml");
    // The same cantilever built by hand.
    let mesh = box_tets(
        Vec3::new(0.0, -0.02, -0.02),
        Vec3::new(0.2, 0.04, 0.04),
        [25, 4, 4],
    );
    let mut b = SceneBuilder::new();
    let beam = b.solid("beam", &mesh, &Material::soft_tissue());
    let pinned = b.pin_where(beam, |p| p.x < 1e-6);
    assert_eq!(pinned, 25);
    b.settings(sixty_hz());
    let (mut by_hand, _) = b.build().expect("valid");
    // And the embedded scene of the same size.
    let mut embedded = BeamScene::with_nodes(650).expect("valid");
    assert_eq!(from_file.world.nodes().len(), 26 * 25);
    assert_eq!(from_file.frames, embedded.frames);
    assert_eq!(bits(&from_file.world), bits(&by_hand));
    for _ in 0..30 {
        from_file.advance();
        by_hand.step();
        embedded.world.step();
    }
    assert_eq!(bits(&from_file.world), bits(&by_hand));
    assert_eq!(bits(&from_file.world), bits(&embedded.world));
    // It sagged: not a trivially equal state.
    let tip = from_file.world.positions()[650 - 1];
    assert!(tip.z < 0.02 - 0.01, "tip z {}", tip.z);
}

#[test]
fn liver_file_equals_the_embedded_liver_scene_bit_for_bit() {
    let mut from_file = load("liver.toml");
    let mut embedded = LiverScene::with_nodes(650).expect("valid");
    assert_eq!(from_file.world.nodes().len(), embedded.world.nodes().len());
    let kinds = |w: &World| w.nodes().kinds.clone();
    assert_eq!(kinds(&from_file.world), kinds(&embedded.world));
    // Past the 0.5 s ramp of the pull (30 frames).
    for _ in 0..40 {
        from_file.advance();
        let t = embedded.world.time() + f64::from(embedded.world.settings().frame_dt);
        embedded.drive(t);
        embedded.world.step();
    }
    assert_eq!(bits(&from_file.world), bits(&embedded.world));
    // The pull is 1 N in all, shared by the patch.
    let total: Vec3 = embedded
        .patch
        .iter()
        .map(|&n| from_file.world.nodes().external_forces[n.0 as usize])
        .sum();
    assert!((total - Vec3::Z).length() < 1e-5, "total pull {total}");
}

#[test]
fn cube_creep_file_equals_the_experiment_bit_for_bit() {
    use viscera::experiments::{cube_material, cube_scene, cube_settings};
    let mut from_file = load("cube_creep.toml");
    let (mut exp, test) = cube_scene(&cube_material(1.0), cube_settings(), false);
    assert_eq!(test, NodeId(318));
    exp.set_external_force(test, Vec3::new(0.0, 0.0, -0.15))
        .expect("node exists");
    assert_eq!(from_file.frames, 180);
    for _ in 0..30 {
        from_file.advance();
        exp.step();
    }
    assert_eq!(bits(&from_file.world), bits(&exp));
    assert!(exp.positions()[318].z < 0.06 - 1e-4);
}

/// Runs a scene file with one drive for all its frames: (time, offset along z, force
/// the drive applies along −z) after each frame.
fn drive_curve(name: &str) -> Vec<(f64, f64, f64)> {
    let mut scene = load(name);
    assert_eq!(scene.drives.len(), 1, "{name}");
    assert_eq!(scene.drive_index("probe"), Some(0));
    assert_eq!(scene.drives[0].nodes, vec![NodeId(318)]);
    assert_eq!(
        scene.world.nodes().kinds[318],
        NodeKind::Kinematic,
        "a driven node is kinematic"
    );
    let mut out = Vec::new();
    for _ in 0..scene.frames {
        scene.advance();
        let t = scene.world.time();
        let off = scene.drive_offset(0, t).expect("drive 0");
        // The node sits where the drive put it.
        let x = scene.world.positions()[318];
        assert_eq!(x, scene.drives[0].start[0] + off);
        let f = scene.drive_force(0).expect("drive 0");
        out.push((t, f64::from(off.z), -f64::from(f.z)));
    }
    out
}

/// The largest difference between two sampled curves, relative to the reference's
/// largest magnitude.
fn relative_gap(got: &[f64], want: &[f64]) -> f64 {
    assert_eq!(got.len(), want.len());
    let peak = want.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let gap = got
        .iter()
        .zip(want)
        .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()));
    gap / peak
}

#[test]
fn relaxation_file_reproduces_the_experiment() {
    let curve = drive_curve("relaxation.toml");
    assert_eq!(curve.len(), 150);
    let ex = viscera::experiments::run("relaxation").expect("known experiment");
    // The experiment's first series is b1 = 1 N s/m, the file's; its first sample is
    // the unloaded start.
    let s = &ex.series[0];
    let want = &s.columns.iter().find(|c| c.0 == "force").expect("force").1[1..];
    let times = &s.columns.iter().find(|c| c.0 == "time").expect("time").1[1..];
    let got: Vec<f64> = curve.iter().map(|c| c.2).collect();
    for (c, t) in curve.iter().zip(times) {
        assert!((c.0 - t).abs() < 1e-9);
    }
    // The offsets: 20 mm at 0.5 s, held after.
    assert!((curve[29].1 + 0.02).abs() < 1e-8, "{:?}", curve[29]);
    assert!((curve[149].1 + 0.02).abs() < 1e-8);
    // The file's path is interpolated in f32, the experiment's in f64: the same
    // displacements to within a rounding, so the same forces to a fraction of a
    // per mille.
    let gap = relative_gap(&got, want);
    eprintln!(
        "relaxation: the file's force curve against the experiment's: relative gap {gap:.2e}"
    );
    assert!(gap < 1e-3, "relative gap {gap}");
    // And the curve relaxes: the force at the end of the hold is well below the
    // force when the push stops.
    assert!(got[149] < 0.9 * got[29], "{} vs {}", got[149], got[29]);
}

#[test]
fn nonlinearity_file_reproduces_the_experiment() {
    let curve = drive_curve("nonlinearity.toml");
    assert_eq!(curve.len(), 198);
    let ex = viscera::experiments::run("nonlinearity").expect("known experiment");
    // The first series is the slowest speed, 10 mm/s, the file's.
    let s = &ex.series[0];
    let col = |n: &str| &s.columns.iter().find(|c| c.0 == n).expect("column").1[1..];
    let (disp, want) = (col("displacement"), col("force"));
    for (c, d) in curve.iter().zip(disp) {
        assert!((-c.1 - d).abs() < 1e-8, "offset {} against {d}", c.1);
    }
    let got: Vec<f64> = curve.iter().map(|c| c.2).collect();
    let gap = relative_gap(&got, want);
    eprintln!(
        "nonlinearity: the file's force curve against the experiment's: relative gap {gap:.2e}"
    );
    assert!(gap < 1e-3, "relative gap {gap}");
    // The cubic start: the slope over 8-10 mm more than twice the slope over 1-3 mm
    // (frames 48, 60 and 6, 18 at 10 mm/s and 60 frames/s).
    let slope = |a: usize, b: usize| (got[b - 1] - got[a - 1]) / (disp[b - 1] - disp[a - 1]);
    assert!(
        slope(48, 60) > 2.0 * slope(6, 18),
        "{} vs {}",
        slope(48, 60),
        slope(6, 18)
    );
}

#[test]
fn recovery_file_starts_inverted() {
    let scene = load("recovery.toml");
    let w = &scene.world;
    let rest = &w.nodes().rest_positions;
    for (x, r) in w.positions().iter().zip(rest) {
        assert_eq!(*x, Vec3::new(r.x, r.y, -0.5 * r.z));
    }
    // Every tet inverted: the signed volume is negative, half the rest volume.
    let ratio = w.body_volume(0) / w.bodies()[0].rest_volume;
    assert!((ratio + 0.5).abs() < 1e-4, "volume ratio {ratio}");
}

#[test]
fn gallbladder_press_plane_follows_its_path() {
    let mut scene = load("gallbladder.toml");
    assert_eq!(scene.plane_paths.len(), 1);
    let path = &scene.plane_paths[0].1;
    // Held before 0.5 s, linear to 1.5 s, held after.
    assert_eq!(path.offset_at(0.0), Some(-0.03));
    assert!((path.offset_at(1.0).unwrap() - (-0.02)).abs() < 1e-7);
    assert_eq!(path.offset_at(2.0), Some(-0.01));
    let settled = {
        for _ in 0..30 {
            scene.advance();
        }
        let z = scene.world.positions().iter().map(|p| p.z);
        z.fold(f32::MIN, f32::max)
    };
    for _ in 30..90 {
        scene.advance();
    }
    // At 1.5 s the press is at 10 mm: no node above it, and the sac (settled about
    // 17 mm high) is pressed, as in the experiment.
    let top = scene
        .world
        .positions()
        .iter()
        .map(|p| p.z)
        .fold(f32::MIN, f32::max);
    assert!(top < 0.010 + 2e-3, "highest node {top}");
    assert!(
        settled > 0.015,
        "it settled above the press's end: {settled} m"
    );
}

#[test]
fn cholecystectomy_file_reproduces_the_default_scene() {
    let mut from_file = load("cholecystectomy.toml");
    let mut default = DefaultScene::new();
    let (fw, dw) = (&from_file.world, &default.world);
    assert_eq!(fw.nodes().len(), dw.nodes().len());
    assert_eq!(fw.spring_count(), dw.spring_count());
    assert_eq!(from_file.connection_springs, default.membrane_springs);
    assert_eq!(fw.nodes().kinds, dw.nodes().kinds);
    assert_eq!(fw.nodes().rest_positions, dw.nodes().rest_positions);
    assert_eq!(
        fw.system().colliders.triangles.len(),
        dw.system().colliders.triangles.len()
    );
    assert_eq!(from_file.frames, default.frames);
    assert_eq!(
        from_file
            .phases
            .iter()
            .map(|p| (p.name.as_str(), p.start, p.end))
            .collect::<Vec<_>>(),
        viscera::scenes::PHASES
            .iter()
            .map(|p| (p.name, p.start, p.end))
            .collect::<Vec<_>>()
    );
    // The keyframed path follows the script's smooth steps to rounding.
    let g = gallbladder(GALLBLADDER_CENTER, GALLBLADDER_NODES);
    let gmin = g
        .positions
        .iter()
        .fold(Vec3::splat(f32::MAX), |a, p| a.min(*p));
    assert_eq!(
        default.fundus,
        Vec3::new(gmin.x + 0.012, 0.055, gmin.z + 0.0005)
    );
    let path = &from_file.tool_paths[0];
    for f in 0..=330 {
        let t = f64::from(f) / 60.0;
        let a = path.pose_at(t);
        let b = DefaultScene::pose_at(t, default.fundus, default.body_point);
        assert!(
            (a.position - b.position).length() < 1e-6,
            "t {t}: {} vs {}",
            a.position,
            b.position
        );
        assert!((a.opening - b.opening).abs() < 1e-6, "t {t}");
        assert!(a.rotation.angle_between(b.rotation) < 1e-6, "t {t}");
    }
    // Through the grasp (1.5–1.7 s) the two runs stay together.
    for _ in 0..120 {
        from_file.advance();
        default.drive(default.world.time() + 1.0 / 60.0);
        default.world.step();
    }
    let worst = from_file
        .world
        .positions()
        .iter()
        .zip(default.world.positions())
        .map(|(a, b)| (*a - *b).length())
        .fold(0.0_f32, f32::max);
    assert!(worst < 1e-4, "largest node distance {worst} m after 2 s");
    assert_eq!(
        from_file.world.tools()[0].grasping,
        default.world.tools()[0].grasping
    );
    assert!(from_file.world.tools()[0].grasping);
}

#[test]
fn the_liver_and_gallbladder_meshes_are_those_of_the_embedded_scenes() {
    // The shapes the files name are the procedural generators' at the same
    // parameters.
    let scene = load("cholecystectomy.toml");
    let l = liver(LIVER_CENTER, LIVER_NODES);
    let body = &scene.world.bodies()[scene.body("liver").unwrap().0 as usize];
    assert_eq!(body.node_count(), l.positions.len());
    assert_eq!(body.tets.len(), l.tets.len());
    assert_eq!(scene.body("gallbladder").map(|b| b.0), Some(1));
    assert_eq!(scene.tool("grasper").map(|t| t.0), Some(0));
    assert_eq!(scene.tissue_bodies(), 2);
}

#[test]
fn scene_files_round_trip() {
    for path in scene_files() {
        let a = scene_file::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let text = a.to_toml_string().expect("serializes");
        let b = scene_file::parse_str(&text, &path)
            .unwrap_or_else(|e| panic!("{}: written back:\n{text}\n{e}", path.display()));
        assert_eq!(a, b, "{}", path.display());
        // And the text is stable from there on.
        assert_eq!(b.to_toml_string().expect("serializes"), text);
    }
}

const EVERYTHING: &str = r#"
version = 1
name = "everything"
description = "one of every key"

[settings]
frame_dt = 0.01
substeps = 4
iterations = 2
gravity = [0.0, 0.0, -1.0]
dashpot = "implicit"
kernels = "scalar"
spring_mode = "constraint"
solver = "hybrid"
renumber_nodes = true
frames = 7
threads = 2

[materials.stiff]
preset = "liver_calibrated"
density = 1100.0
strain_limit = false
volume_compliance = 1e-4

[materials.soft]
preset = "gallbladder_calibrated"
strain_limit = { max_stretch = 0.2 }
volume_compliance = false
maxwell_stiffness = 1.0
maxwell_viscosity = 2.0

[tissues.wall]
preset = "gallbladder"
young = 2e4
poisson = 0.4
prony = [{ g = 0.2, tau = 0.1 }]
density = 1050.0
thickness = 0.002
mass_damping = 2.0
stiffness_damping = 0.001
strain_limit = { max_stretch = 0.3 }
toe_strain = 0.05
pressure = 1.1
constraint_damping = 0.01
mapping = "lloyd"

[tissues.gel]
shear = 300.0
bulk = 3e4
prony = []
strain_limit = false

[tissues.rubber]
preset = "liver"
c10 = 100.0
c01 = 50.0
c20 = 0.0
c11 = 0.0
c02 = 0.0
bulk = 5e4

[[body]]
name = "block"
kind = "solid"
shape = { type = "box", min = [0.0, 0.0, 0.0], size = [0.04, 0.02, 0.02], cells = [4, 2, 2] }
rotate = [0.0, 0.0, 0.0, 1.0]
translate = [0.0, 0.0, 0.1]
material = "stiff"
pin = { box = { min = [-1.0, -1.0, 0.0], max = [0.001, 1.0, 1.0] } }
kinematic = [{ nodes = [4] }, { nodes = [9], surface = true }]
collision = { surface = 0.001, spheres = [{ node = 2, radius = 0.003 }], self_collision = true }
initial = { translate = [0.0, 0.0, 0.001] }

[[body.load]]
node = 3
force = [0.0, 0.0, -0.01]

[[body.load]]
select = { above = [{ axis = "x", value = -0.001, relative_to = "max" }, { axis = "z", value = 0.0, relative_to = "center" }] }
total = [0.0, 0.0, 0.02]
ramp = 0.05

[[body.mass]]
node = 5
mass = 0.002

[[body.attach]]
node = 6
target = [0.01, 0.0, 0.1]
compliance = 1e-3

[[body]]
name = "ball"
kind = "hollow"
shape = { type = "icosphere", center = [0.02, 0.01, 0.2], radius = 0.01, subdivisions = 1 }
rotate = { axis = [0.0, 0.0, 1.0], angle = 0.5 }
material = "soft"
collision = { surface = 0.001 }

[[body]]
name = "egg"
kind = "hollow"
shape = { type = "ellipsoid", center = [0.0, 0.1, 0.2], radii = [0.01, 0.008, 0.006], subdivisions = 1 }
material = "wall"

[[body]]
name = "pair"
kind = "custom"
shape = { type = "points", positions = [[0.1, 0.0, 0.1], [0.11, 0.0, 0.1]], masses = [0.001, 0.001], edges = [[0, 1]] }
pin = { nodes = [0] }

[[plane]]
normal = [0.0, 0.0, 1.0]
offset = 0.0
compliance = 0.0

[[plane]]
normal = [0.0, 0.0, -1.0]
path = [{ t = 0.0, offset = -0.5 }, { t = 1.0, offset = -0.3 }]

[contact]
compliance = 1e-6
static_friction = 0.5
dynamic_friction = 0.4

[[connect]]
a = "block"
b = "pair"
material = "soft"
pairs = [[7, 1]]

[[connect]]
a = "ball"
b = "block"
material = "soft_tissue"
nearest = { max_distance = 0.2 }
a_nodes = { below = { axis = "z", value = 1.0, relative_to = "node", node = 0 } }
b_nodes = { surface = true }

[[tool]]
name = "grasper"
kind = "grasper"
grasp_margin = 0.002
grasp_compliance = 1e-4
max_grasp = 10
grasp_below = 0.1
release_above = 0.2

[[tool.path]]
t = 0.0
position = [0.0, 0.05, 0.3]
rotation = [0.0, 0.0, 0.0, 1.0]
jaw = 0.5

[[tool.path]]
t = 0.05
position = [0.0, 0.05, 0.25]
ease = "smooth"

[[phase]]
name = "all of it"
start = 0.0
end = 0.07

[output]
vtk = "out/vtk"
every = 2
png = "out/picture.png"
csv = "out/frames.csv"
"#;

#[test]
fn a_file_with_every_key_round_trips_builds_and_runs() {
    let a = scene_file::parse_str(EVERYTHING, "everything.toml").unwrap_or_else(|e| panic!("{e}"));
    let text = a.to_toml_string().expect("serializes");
    let b =
        scene_file::parse_str(&text, "everything.toml").unwrap_or_else(|e| panic!("{text}\n{e}"));
    assert_eq!(a, b);
    // A changed value is a different scene.
    let mut c = b.clone();
    c.bodies[0].name = "other".into();
    assert_ne!(a, c);
    let mut s = a.build().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.frames, 7);
    assert_eq!(s.threads, Some(2));
    assert_eq!(s.connection_springs, 1 + 42);
    assert_eq!(s.output.every, Some(2));
    assert_eq!(s.output.png.as_deref(), Some(Path::new("out/picture.png")));
    let settings = *s.world.settings();
    assert_eq!(settings.substeps, 4);
    assert_eq!(settings.solver, viscera::Solver::Hybrid);
    assert_eq!(settings.spring_mode, viscera::SpringMode::Constraint);
    assert_eq!(s.world.bodies().len(), 5);
    let block = &s.world.bodies()[0];
    assert_eq!(block.material.density, 1100.0);
    assert_eq!(block.material.strain_limit, None);
    assert_eq!(block.material.volume_compliance, Some(1e-4));
    assert_eq!(s.world.bodies()[1].material.volume_compliance, None);
    let ball = &s.world.bodies()[1];
    let limit = ball.material.strain_limit.expect("on");
    assert_eq!(limit.max_stretch, 0.2);
    assert_eq!(limit.max_compression, 0.5);
    assert_eq!(ball.material.b1, Material::gallbladder_calibrated().b1);
    let egg = s.world.bodies()[2].tissue.as_ref().expect("a tissue body");
    assert_eq!(
        egg.elasticity,
        Elasticity::Young {
            young: 2e4,
            poisson: 0.4
        }
    );
    assert_eq!(egg.prony, vec![PronyTerm { g: 0.2, tau: 0.1 }]);
    assert_eq!(egg.mapping, SpringMapping::Lloyd);
    assert_eq!(
        egg.strain_limit,
        Some(StrainLimit {
            max_stretch: 0.3,
            max_compression: 0.5,
            compliance: 0.0
        })
    );
    assert_eq!(
        (egg.toe_strain, egg.pressure, egg.constraint_damping),
        (0.05, 1.1, 0.01)
    );
    assert!(s.world.bodies()[0].tissue.is_none());
    for _ in 0..7 {
        s.advance();
    }
    assert!(s.world.positions().iter().all(|p| p.is_finite()));
}

fn parse_err(text: &str) -> SceneFileError {
    match scene_file::parse_str(text, "scene.toml") {
        Ok(s) => match s.build() {
            Ok(_) => panic!("expected an error from:\n{text}"),
            Err(e) => e,
        },
        Err(e) => e,
    }
}

const CUBE: &str = "version = 1

[[body]]
name = \"cube\"
kind = \"solid\"
shape = { type = \"box\", min = [0.0, 0.0, 0.0], size = [0.02, 0.02, 0.02], cells = [2, 2, 2] }
";

fn cube_with(extra: &str) -> String {
    format!("{CUBE}{extra}")
}

#[test]
fn a_syntax_error_names_its_line() {
    let e = parse_err("version = 1\n\n[[body]]\nname = \"cube\nkind = \"solid\"\n");
    assert_eq!((e.line, e.column), (4, 13), "{e}");
    assert_eq!(e.field, "body[0].name");
    assert!(e.message.contains("string"), "{e}");
    assert!(
        e.to_string().starts_with("scene.toml:4:13: body[0].name: "),
        "{e}"
    );
}

#[test]
fn an_unknown_field_names_its_line_and_path() {
    let e = parse_err(&cube_with("materal = \"liver\"\n"));
    assert_eq!((e.line, e.column), (7, 1), "{e}");
    assert_eq!(e.field, "body[0].materal");
    assert!(e.message.contains("unknown field `materal`"), "{e}");
    assert!(
        e.message.contains("`material`"),
        "lists the known fields: {e}"
    );
    // Inside an inline table.
    let e = parse_err(&CUBE.replace("cells =", "cels ="));
    assert_eq!(e.line, 6, "{e}");
    assert_eq!(e.field, "body[0].shape.cels");
}

#[test]
fn a_wrong_type_names_its_line_and_path() {
    let e = parse_err(&CUBE.replace("cells = [2, 2, 2]", "cells = [2, \"two\", 2]"));
    assert_eq!(e.line, 6, "{e}");
    assert_eq!(e.field, "body[0].shape.cells[1]");
    assert!(e.message.contains("invalid type"), "{e}");
    let e = parse_err(&cube_with("[settings]\nsubsteps = 2.5\n"));
    assert_eq!((e.line, e.field.as_str()), (8, "settings.substeps"), "{e}");
}

#[test]
fn an_unknown_material_names_its_line() {
    let e = parse_err(&cube_with("material = \"livr\"\n"));
    assert_eq!(
        e.to_string(),
        "scene.toml:7:1: body[0].material: unknown material 'livr' (defined: none; presets: \
         soft_tissue, liver, gallbladder, liver_calibrated, gallbladder_calibrated; tissue \
         presets: tissue:soft_tissue, tissue:liver, tissue:gallbladder)"
    );
    let e = parse_err(&cube_with(
        "material = \"tissue\"\n[materials.tissue]\npreset = \"soft_tisue\"\n",
    ));
    assert_eq!(
        (e.line, e.field.as_str()),
        (9, "materials.tissue.preset"),
        "{e}"
    );
    assert!(e.message.contains("unknown variant `soft_tisue`"), "{e}");
}

#[test]
fn an_out_of_range_node_names_its_line_and_index() {
    // 3 x 3 x 3 = 27 nodes.
    let e = parse_err(&cube_with("pin = { nodes = [0, 1, 27] }\n"));
    assert_eq!((e.line, e.column), (7, 24), "{e}");
    assert_eq!(e.field, "body[0].pin.nodes[2]");
    assert_eq!(
        e.message,
        "node 27 is out of range: body 'cube' has 27 nodes (0 to 26)"
    );
    let e = parse_err(&cube_with(
        "\n[[body.load]]\nnode = 99\nforce = [0.0, 0.0, 1.0]\n",
    ));
    assert_eq!(
        (e.line, e.field.as_str()),
        (9, "body[0].load[0].node"),
        "{e}"
    );
}

#[test]
fn a_selection_of_no_node_names_its_line() {
    let e = parse_err(&cube_with(
        "pin = [{ nodes = [0] }, { below = { axis = \"z\", value = -1.0 } }]\n",
    ));
    assert_eq!((e.line, e.field.as_str()), (7, "body[0].pin[1]"), "{e}");
    assert!(
        e.message
            .starts_with("selects no node of body 'cube' (27 nodes"),
        "{e}"
    );
}

#[test]
fn missing_and_future_versions_are_refused() {
    let e = parse_err(&CUBE.replace("version = 1\n", "# no version\n"));
    assert_eq!((e.line, e.field.as_str()), (1, "version"), "{e}");
    assert!(e.message.starts_with("missing `version`"), "{e}");
    let e = parse_err(&CUBE.replace("version = 1", "version = 2"));
    assert_eq!(
        e.to_string(),
        "scene.toml:1:1: version: unsupported scene file version 2; this viscera reads version 1"
    );
    let e = parse_err(&CUBE.replace("version = 1", "version = \"1\""));
    assert_eq!((e.line, e.field.as_str()), (1, "version"), "{e}");
}

#[test]
fn non_finite_numbers_are_refused() {
    let e = parse_err(&CUBE.replace("size = [0.02, 0.02, 0.02]", "size = [0.02, inf, 0.02]"));
    assert_eq!(
        (e.line, e.field.as_str()),
        (6, "body[0].shape.size[1]"),
        "{e}"
    );
    let e = parse_err(&cube_with("[settings]\ngravity = [0.0, 0.0, nan]\n"));
    assert_eq!(
        (e.line, e.field.as_str()),
        (8, "settings.gravity[2]"),
        "{e}"
    );
    let e = parse_err(&cube_with("[settings]\nframe_dt = 1e300\n"));
    assert_eq!((e.line, e.field.as_str()), (8, "settings.frame_dt"), "{e}");
}

#[test]
fn semantic_errors_point_at_their_field() {
    let cases: [(&str, usize, &str); 8] = [
        ("[settings]\nsubsteps = 0\n", 8, "settings.substeps"),
        ("[materials.m]\nk2 = -1.0\n", 8, "materials.m.k2"),
        (
            "[materials.m]\nstrain_limit = { max_compression = 1.5 }\n",
            8,
            "materials.m.strain_limit.max_compression",
        ),
        ("[[plane]]\nnormal = [0.0, 0.0, 0.0]\n", 8, "plane[0].normal"),
        (
            "[contact]\nstatic_friction = 0.1\ndynamic_friction = 0.2\n",
            9,
            "contact.dynamic_friction",
        ),
        (
            "[[tool]]\nname = \"g\"\npath = [{ t = 1.0, position = [0.0, 0.0, 0.0] }, { t = 0.5, position = [0.0, 0.0, 0.0] }]\n",
            9,
            "tool[0].path[1].t",
        ),
        (
            "[[connect]]\na = \"cube\"\nb = \"liver\"\nmaterial = \"liver\"\npairs = [[0, 0]]\n",
            9,
            "connect[0].b",
        ),
        ("[[phase]]\nname = \"p\"\nstart = 1.0\nend = 1.0\n", 10, "phase[0].end"),
    ];
    for (extra, line, field) in cases {
        let e = parse_err(&cube_with(extra));
        assert_eq!((e.line, e.field.as_str()), (line, field), "{extra}: {e}");
    }
    // Fields that do not go together.
    let e = parse_err(&CUBE.replace("cells = [2, 2, 2]", "cells = [2, 2, 2], radius = 0.1"));
    assert_eq!(
        (e.line, e.field.as_str()),
        (6, "body[0].shape.radius"),
        "{e}"
    );
    let e = parse_err(&CUBE.replace("kind = \"solid\"", "kind = \"hollow\""));
    assert_eq!((e.line, e.field.as_str()), (6, "body[0].shape.type"), "{e}");
    // A missing required key names the key, at its table.
    let e = parse_err("version = 1\n[[body]]\nkind = \"solid\"\n");
    assert_eq!((e.line, e.field.as_str()), (2, "body[0].name"), "{e}");
    // Duplicate names.
    let e = parse_err(&format!("{CUBE}{}", CUBE.replace("version = 1\n", "")));
    assert_eq!((e.line, e.field.as_str()), (9, "body[1].name"), "{e}");
}

#[test]
fn drive_errors_point_at_their_field() {
    let key = "path = [{ t = 0.0, offset = [0.0, 0.0, 0.0] }]\n";
    let cases: Vec<(String, usize, &str, &str)> = vec![
        (
            format!("pin = {{ below = {{ axis = \"z\", value = 1e-6 }} }}\n[[body.drive]]\nnode = 0\n{key}"),
            9,
            "body[0].drive[0].node",
            "node 0 of body 'cube' is pinned",
        ),
        (
            format!("[[body.drive]]\nnode = 4\n{key}[[body.drive]]\nselect = {{ nodes = [3, 4] }}\n{key}"),
            11,
            "body[0].drive[1].select",
            "node 4 of body 'cube' is in an earlier drive",
        ),
        (
            "[[body.drive]]\nnode = 0\npath = []\n".into(),
            9,
            "body[0].drive[0].path",
            "at least one keyframe",
        ),
        (
            format!("[[body.drive]]\n{key}"),
            7,
            "body[0].drive[0]",
            "needs `node` or `select`",
        ),
        (
            format!("[[body.drive]]\nnode = 99\n{key}"),
            8,
            "body[0].drive[0].node",
            "node 99 is out of range: body 'cube' has 27 nodes",
        ),
        (
            "[[body.drive]]\nnode = 0\npath = [{ t = 1.0, offset = [0.0, 0.0, 0.0] }, { t = 0.5, offset = [0.0, 0.0, 0.1] }]\n".into(),
            9,
            "body[0].drive[0].path[1].t",
            "must increase strictly",
        ),
        (
            format!("[[body.drive]]\nname = \"p\"\nnode = 0\n{key}[[body.drive]]\nname = \"p\"\nnode = 1\n{key}"),
            12,
            "body[0].drive[1].name",
            "a second drive is called 'p'",
        ),
        (
            format!("[[body.drive]]\nname = \"a,b\"\nnode = 0\n{key}"),
            8,
            "body[0].drive[0].name",
            "it names CSV columns",
        ),
        (
            "[[body.drive]]\nnode = 0\npath = [{ t = 0.0, offset = [0.0, nan, 0.0] }]\n".into(),
            9,
            "body[0].drive[0].path[0].offset[1]",
            "not a finite number",
        ),
    ];
    for (extra, line, field, message) in cases {
        let e = parse_err(&cube_with(&extra));
        assert_eq!((e.line, e.field.as_str()), (line, field), "{extra}: {e}");
        assert!(e.message.contains(message), "{extra}: {e}");
    }
    // A drive on a node that is also listed as kinematic is allowed, and the default
    // name counts the body's drives.
    let s = scene_file::parse_str(
        &cube_with(&format!("kinematic = {{ nodes = [26] }}\n[[body.drive]]\nnode = 26\n{key}[[body.drive]]\nnode = 25\n{key}")),
        "scene.toml",
    )
    .and_then(|f| f.build())
    .unwrap_or_else(|e| panic!("{e}"));
    let names: Vec<&str> = s.drives.iter().map(|d| d.name.as_str()).collect();
    assert_eq!(names, ["cube_drive_0", "cube_drive_1"]);
}

#[test]
fn renumbering_works_with_a_hollow_volume() {
    // Was refused while the builder's renumbering broke a hollow body's global volume
    // constraint (see renumber.rs, renumbered_sac_keeps_its_volume_constraint). With
    // and without renumbering the sac's nodes, looked up by mesh index, agree.
    let text = "version = 1\n[settings]\nrenumber_nodes = true\n[[body]]\nname = \"sac\"\nkind = \"hollow\"\nshape = { type = \"gallbladder\", nodes = 200 }\nmaterial = \"gallbladder\"\n";
    let run = |text: &str| {
        let mut s = scene_file::parse_str(text, "s.toml")
            .and_then(|f| f.build())
            .unwrap_or_else(|e| panic!("{e}"));
        for _ in 0..20 {
            s.advance();
        }
        let body = s.world.bodies()[0].clone();
        (0..body.node_count() as u32)
            .map(|l| s.world.positions()[body.node(l).expect("node").0 as usize])
            .collect::<Vec<_>>()
    };
    let renum = run(text);
    let plain = run(&text.replace("renumber_nodes = true", "renumber_nodes = false"));
    assert!(renum.iter().all(|p| p.is_finite()));
    let worst = renum
        .iter()
        .zip(&plain)
        .map(|(a, b)| (*a - *b).length())
        .fold(0.0_f32, f32::max);
    assert!(worst < 1e-6, "renumbered vs not: {worst} m");
}

#[test]
fn builder_errors_point_at_the_body() {
    // Two coincident nodes: the builder refuses the zero-length spring.
    let text = "version = 1\n\n[[body]]\nname = \"pair\"\nkind = \"custom\"\nshape = { type = \"points\", positions = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]], masses = [1.0, 1.0], edges = [[0, 1]] }\n";
    let e = parse_err(text);
    assert_eq!((e.line, e.field.as_str()), (6, "body[0].shape"), "{e}");
    assert!(e.message.contains("zero length"), "{e}");
}

#[test]
fn a_missing_mesh_file_is_reported_at_the_mesh_key() {
    let text = "version = 1\n[[body]]\nname = \"organ\"\nkind = \"solid\"\nmesh = \"no/such/organ.msh\"\nscale = 0.001\n";
    let e = parse_err(text);
    assert_eq!((e.line, e.field.as_str()), (5, "body[0].mesh"), "{e}");
    assert!(e.message.starts_with("cannot load the mesh: "), "{e}");
    assert!(e.message.contains("organ.msh"), "{e}");
}

#[test]
fn an_unreadable_scene_file_has_no_position() {
    let e = scene_file::load("/no/such/scene.toml").expect_err("no file");
    assert_eq!((e.line, e.column), (0, 0));
    assert!(
        e.to_string()
            .starts_with("/no/such/scene.toml: cannot read"),
        "{e}"
    );
}

#[test]
fn tool_paths_interpolate_as_computed_by_hand() {
    let text = r#"
version = 1
[[tool]]
name = "g"
path = [
  { t = 0.0, position = [0.0, 0.0, 0.0], jaw = 0.6 },
  { t = 2.0, position = [0.2, 0.0, 0.0], rotation = { axis = [0.0, 0.0, 1.0], angle = 1.5707963267948966 }, jaw = 0.0 },
  { t = 3.0, position = [0.2, 0.1, 0.0], rotation = { axis = [0.0, 0.0, 2.0], angle = 1.5707963267948966 }, jaw = 0.0, ease = "smooth" },
]
"#;
    let scene = scene_file::parse_str(text, "tool.toml")
        .unwrap_or_else(|e| panic!("{e}"))
        .build()
        .unwrap_or_else(|e| panic!("{e}"));
    let path = &scene.tool_paths[0];
    let close = |a: Vec3, b: Vec3| (a - b).length() < 1e-6;
    // Before the first keyframe: held.
    let p = path.pose_at(-1.0);
    assert_eq!(p.position, Vec3::ZERO);
    assert_eq!(p.rotation, Quat::IDENTITY);
    assert_eq!(p.opening, 0.6);
    // Halfway through the first (linear) segment: half the way, half the jaw, and
    // the rotation halfway, 45 degrees about z: (0, 0, sin 22.5°, cos 22.5°).
    let p = path.pose_at(1.0);
    assert!(
        close(p.position, Vec3::new(0.1, 0.0, 0.0)),
        "{}",
        p.position
    );
    assert!((p.opening - 0.3).abs() < 1e-6);
    let h = std::f32::consts::PI / 8.0;
    let q = Quat::from_xyzw(0.0, 0.0, h.sin(), h.cos());
    assert!(p.rotation.abs_diff_eq(q, 1e-6), "{:?}", p.rotation);
    // A quarter into the smooth segment: s = 3/16 - 2/64 = 0.15625 of the way.
    let p = path.pose_at(2.25);
    assert!(
        close(p.position, Vec3::new(0.2, 0.015625, 0.0)),
        "{}",
        p.position
    );
    let r = std::f32::consts::FRAC_PI_4;
    let quarter_turn = Quat::from_xyzw(0.0, 0.0, r.sin(), r.cos());
    assert!(p.rotation.abs_diff_eq(quarter_turn, 1e-6));
    assert_eq!(p.opening, 0.0);
    // After the last keyframe: held.
    let p = path.pose_at(10.0);
    assert!(close(p.position, Vec3::new(0.2, 0.1, 0.0)));
    // The starting pose is the path's at t = 0, and advance() sets the pose of the
    // frame's end.
    let mut scene = scene;
    assert_eq!(scene.world.tools()[0].pose.position, Vec3::ZERO);
    scene.advance();
    let t = 1.0 / 60.0_f64;
    let expect = Vec3::new((0.1 * t) as f32, 0.0, 0.0);
    assert!(close(scene.world.tools()[0].pose.position, expect));
}

/// A Gmsh 2.2 ASCII file of `mesh` in millimetres.
fn write_msh(path: &Path, mesh: &viscera::geometry::TetMesh) {
    let mut s = String::from("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n");
    s += &format!("{}\n", mesh.positions.len());
    for (i, p) in mesh.positions.iter().enumerate() {
        s += &format!("{} {} {} {}\n", i + 1, p.x * 1e3, p.y * 1e3, p.z * 1e3);
    }
    s += &format!("$EndNodes\n$Elements\n{}\n", mesh.tets.len());
    for (i, t) in mesh.tets.iter().enumerate() {
        s += &format!(
            "{} 4 2 0 1 {} {} {} {}\n",
            i + 1,
            t[0] + 1,
            t[1] + 1,
            t[2] + 1,
            t[3] + 1
        );
    }
    s += "$EndElements\n";
    std::fs::write(path, s).expect("write the mesh");
}

#[test]
fn a_mesh_body_loads_scales_and_moves() {
    let dir = std::env::temp_dir().join(format!("viscera-scene-file-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("meshes")).expect("temp dir");
    let mesh = box_tets(Vec3::ZERO, Vec3::splat(0.02), [2, 2, 2]);
    write_msh(&dir.join("meshes/cube.msh"), &mesh);
    let text = "version = 1\n[[body]]\nname = \"cube\"\nkind = \"solid\"\nmesh = \"meshes/cube.msh\"\nscale = 0.001\ntranslate = [0.0, 0.0, 0.5]\npin = { below = { axis = \"z\", value = 0.5001 } }\n";
    let file = dir.join("scene.toml");
    std::fs::write(&file, text).expect("write the scene");
    let scene = scene_file::load(&file)
        .unwrap_or_else(|e| panic!("{e}"))
        .build()
        .unwrap_or_else(|e| panic!("{e}"));
    let w = &scene.world;
    assert_eq!(w.nodes().len(), 27);
    for (x, r) in w.positions().iter().zip(&mesh.positions) {
        assert!((*x - (*r + Vec3::new(0.0, 0.0, 0.5))).length() < 1e-6);
    }
    let pinned = w
        .nodes()
        .kinds
        .iter()
        .filter(|k| **k == NodeKind::Pinned)
        .count();
    assert_eq!(pinned, 9);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_hollow_mesh_body_uses_the_file_surface() {
    let dir = std::env::temp_dir().join(format!("viscera-scene-hollow-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    // An octahedron as an OBJ surface.
    let obj = "v 1 0 0\nv -1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nv 0 0 -1\n\
               f 1 3 5\nf 3 2 5\nf 2 4 5\nf 4 1 5\nf 3 1 6\nf 2 3 6\nf 4 2 6\nf 1 4 6\n";
    std::fs::write(dir.join("octa.obj"), obj).expect("write");
    let text = "version = 1\n[[body]]\nname = \"sac\"\nkind = \"hollow\"\nmesh = \"octa.obj\"\nscale = 0.01\nmaterial = \"gallbladder\"\n";
    let scene = scene_file::parse_str(text, dir.join("scene.toml"))
        .unwrap_or_else(|e| panic!("{e}"))
        .build()
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(scene.world.nodes().len(), 6);
    assert_eq!(scene.world.bodies()[0].surface.len(), 8);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_scene_file_made_in_code_builds_and_reports_without_position() {
    let mut file = SceneFile::default();
    file.bodies.push(viscera::scene_file::spec::BodySpec {
        name: "cube".into(),
        kind: viscera::scene_file::spec::BodyKindSpec::Solid,
        shape: None,
        mesh: None,
        scale: None,
        rotate: None,
        translate: None,
        material: None,
        pin: None,
        kinematic: None,
        load: Vec::new(),
        mass: Vec::new(),
        attach: Vec::new(),
        drive: Vec::new(),
        collision: None,
        initial: None,
    });
    let e = file.build().expect_err("no shape");
    assert_eq!((e.line, e.column), (0, 0));
    assert_eq!(
        e.to_string(),
        ": body[0]: a body needs a `shape` or a `mesh`"
    );
    // With a shape, it builds.
    let s = scene_file::parse_str(CUBE, "cube.toml").expect("valid");
    file.bodies[0].shape = s.bodies[0].shape.clone();
    let scene = file.build().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(scene.world.nodes().len(), 27);
    assert_eq!(scene.name, "scene");
}

/// Parse, build and step `text` once; a panic anywhere fails (errors are fine).
fn never_panics(text: &str) -> bool {
    std::panic::catch_unwind(|| {
        if let Ok(file) = scene_file::parse_str(text, "fuzz.toml") {
            if let Ok(mut scene) = file.build() {
                scene.advance();
            }
        }
    })
    .is_ok()
}

#[test]
fn no_input_makes_it_panic() {
    let mut failures = Vec::new();
    // Every prefix, cut at a line end and mid-line.
    let bytes = EVERYTHING.as_bytes();
    for cut in (0..bytes.len()).step_by(5) {
        let text = String::from_utf8_lossy(&bytes[..cut]);
        if !never_panics(&text) {
            failures.push(format!("prefix of {cut} bytes"));
        }
    }
    // Every number replaced by hostile values.
    let hostile = [
        "-1",
        "0",
        "-0.0",
        "1e30",
        "-1e30",
        "3.4e38",
        "1e-45",
        "4294967296",
        "-4294967296",
        "18446744073709551615",
    ];
    let mut starts = Vec::new();
    let b = EVERYTHING.as_bytes();
    let mut i = 0;
    while i < b.len() {
        let starts_number = (b[i].is_ascii_digit() || b[i] == b'-')
            && (i == 0 || matches!(b[i - 1], b' ' | b'[' | b'='));
        if starts_number {
            let mut j = i + 1;
            while j < b.len() && (b[j].is_ascii_alphanumeric() || b"._-+".contains(&b[j])) {
                j += 1;
            }
            starts.push((i, j));
            i = j;
        } else {
            i += 1;
        }
    }
    assert!(starts.len() > 100, "{} numbers", starts.len());
    for &(i, j) in &starts {
        for h in hostile {
            let text = format!("{}{h}{}", &EVERYTHING[..i], &EVERYTHING[j..]);
            if !never_panics(&text) {
                failures.push(format!("{} -> {h} at byte {i}", &EVERYTHING[i..j]));
            }
        }
    }
    assert!(failures.is_empty(), "panics: {failures:#?}");
}

/// The spring arrays of every island, as bits: the constants the builder made.
fn spring_bits(w: &World) -> Vec<[u32; 6]> {
    w.islands()
        .iter()
        .flat_map(|i| {
            let s = &i.springs;
            (0..s.len()).map(move |k| {
                [
                    s.rest_lengths[k],
                    s.k1[k],
                    s.k2[k],
                    s.b1[k],
                    s.maxwell_stiffness[k],
                    s.maxwell_viscosity[k],
                ]
                .map(f32::to_bits)
            })
        })
        .collect()
}

const TISSUE_SCENE: &str = r#"
version = 1

[settings]
spring_mode = "constraint"

[tissues.firm]
preset = "liver"
shear = 500.0
bulk = 40000.0
prony = [{ g = 0.3, tau = 0.1 }, { g = 0.2, tau = 0.02 }]
toe_strain = 0.05
stiffness_damping = 0.002
strain_limit = { max_stretch = 0.4 }
mapping = "lloyd"

[[body]]
name = "block"
kind = "solid"
shape = { type = "box", min = [0.0, 0.0, 0.0], size = [0.06, 0.03, 0.03], cells = [4, 2, 2] }
material = "firm"
pin = { below = { axis = "x", value = 1e-6 } }

[[body]]
name = "sac"
kind = "hollow"
shape = { type = "icosphere", center = [0.03, 0.015, 0.1], radius = 0.01, subdivisions = 1 }
material = "tissue:soft_tissue"
"#;

/// A tissue body from a file: the same spring constants, tissue and motion as the
/// same `Tissue` given to the `SceneBuilder` by hand.
#[test]
fn a_tissue_body_equals_the_builder_bit_for_bit() {
    let file = scene_file::parse_str(TISSUE_SCENE, "tissue.toml").unwrap_or_else(|e| panic!("{e}"));
    let mut from_file = file.build().unwrap_or_else(|e| panic!("{e}"));
    let firm = Tissue {
        elasticity: Elasticity::ShearBulk {
            shear: 500.0,
            bulk: 40000.0,
        },
        prony: vec![
            PronyTerm { g: 0.3, tau: 0.1 },
            PronyTerm { g: 0.2, tau: 0.02 },
        ],
        toe_strain: 0.05,
        stiffness_damping: 0.002,
        strain_limit: Some(StrainLimit {
            max_stretch: 0.4,
            max_compression: 0.5,
            compliance: 0.0,
        }),
        mapping: SpringMapping::Lloyd,
        ..Tissue::liver()
    };
    let mut b = SceneBuilder::new();
    let mesh = box_tets(Vec3::ZERO, Vec3::new(0.06, 0.03, 0.03), [4, 2, 2]);
    let block = b.solid("block", &mesh, &firm);
    b.pin_where(block, |p| p.x < 1e-6);
    let sac = icosphere(Vec3::new(0.03, 0.015, 0.1), 0.01, 1);
    b.hollow("sac", &sac, &Tissue::soft_tissue());
    b.settings(SolverSettings {
        spring_mode: SpringMode::Constraint,
        ..SolverSettings::default()
    });
    let (mut by_hand, _) = b.build().expect("valid");
    let bodies = from_file.world.bodies();
    assert_eq!(bodies[0].tissue.as_ref(), Some(&firm));
    assert_eq!(bodies[1].tissue.as_ref(), Some(&Tissue::soft_tissue()));
    let springs = spring_bits(&from_file.world);
    // Two Prony terms: an extra Maxwell-only spring on every edge.
    assert!(springs.len() > 2 * 100, "{} springs", springs.len());
    assert_eq!(springs, spring_bits(&by_hand));
    for _ in 0..20 {
        from_file.advance();
        by_hand.step();
    }
    assert_eq!(bits(&from_file.world), bits(&by_hand));
    // It moved: the block sags, the sac falls.
    assert_ne!(bits(&from_file.world), {
        let (w, _) = b.build().expect("valid");
        bits(&w)
    });
}

/// `scenes/liver_tissue.toml` spells out `Tissue::liver()`.
#[test]
fn the_liver_tissue_file_is_the_liver_preset() {
    let scene = load("liver_tissue.toml");
    assert_eq!(
        scene.world.bodies()[0].tissue.as_ref(),
        Some(&Tissue::liver())
    );
    let named = scene_file::parse_str(
        &std::fs::read_to_string(scenes_dir().join("liver_tissue.toml"))
            .unwrap()
            .replace("material = \"liver\"", "material = \"tissue:liver\""),
        "liver_tissue.toml",
    )
    .unwrap_or_else(|e| panic!("{e}"))
    .build()
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(spring_bits(&named.world), spring_bits(&scene.world));
}

#[test]
fn tissue_errors_point_at_their_key() {
    let with = |table: &str| cube_with(&format!("material = \"t\"\n[tissues.t]\n{table}"));
    // (table body, line, field, a piece of the message); the table starts on line 9.
    let cases: [(&str, usize, &str, &str); 14] = [
        (
            "young = 1e4\npoisson = 0.45\nshear = 100.0\n",
            11,
            "tissues.t.shear",
            "`shear` and `young` belong to different elasticity forms",
        ),
        (
            "c10 = 100.0\nc01 = 0.0\nc20 = 0.0\nc11 = 0.0\nc02 = 0.0\nbulk = 1e5\npoisson = 0.3\n",
            9,
            "tissues.t.c10",
            "`c10` and `poisson` belong to different elasticity forms",
        ),
        ("young = 1e4\n", 8, "tissues.t", "needs `poisson` too"),
        ("bulk = 1e4\n", 9, "tissues.t.bulk", "`bulk` alone"),
        (
            "young = 1e4\npoisson = 0.2\n",
            10,
            "tissues.t.poisson",
            "is below 1/4",
        ),
        (
            "shear = 1000.0\nbulk = 1000.0\n",
            10,
            "tissues.t.bulk",
            "below 5/3 of the shear modulus",
        ),
        (
            "c10 = 10.0\nc01 = -20.0\nc20 = 0.0\nc11 = 0.0\nc02 = 0.0\nbulk = 1e5\n",
            9,
            "tissues.t.c10",
            "c10 + c01",
        ),
        (
            "prony = [{ g = 0.3, tau = 1.0 }, { g = 0.2, tau = -1.0 }]\n",
            9,
            "tissues.t.prony[1].tau",
            "got -1",
        ),
        (
            "prony = [{ g = 0.6, tau = 1.0 }, { g = 0.5, tau = 1.0 }]\n",
            9,
            "tissues.t.prony[1].g",
            "sums to 1 or more",
        ),
        (
            "density = 0.0\n",
            9,
            "tissues.t.density",
            "must be finite and > 0",
        ),
        (
            "strain_limit = { max_compression = 1.5 }\n",
            9,
            "tissues.t.strain_limit.max_compression",
            "must be in [0, 1)",
        ),
        ("toe_strain = -0.1\n", 9, "tissues.t.toe_strain", "got -0.1"),
        (
            "mapping = \"lloid\"\n",
            9,
            "tissues.t.mapping",
            "unknown variant `lloid`",
        ),
        ("yung = 1e4\n", 9, "tissues.t.yung", "unknown field `yung`"),
    ];
    for (table, line, field, message) in cases {
        let e = parse_err(&with(table));
        assert_eq!((e.line, e.field.as_str()), (line, field), "{table}: {e}");
        assert!(e.message.contains(message), "{table}: {e}");
    }
    // A name in both tables.
    let e = parse_err(&with(
        "young = 1e4\npoisson = 0.3\n[materials.t]\nk2 = 1.0\n",
    ));
    assert_eq!((e.line, e.field.as_str()), (8, "tissues.t"), "{e}");
    assert!(e.message.contains("defined in both"), "{e}");
    // An unknown tissue preset, in a body and in a table.
    let e = parse_err(&cube_with("material = \"tissue:kidney\"\n"));
    assert_eq!(
        e.to_string(),
        "scene.toml:7:1: body[0].material: unknown tissue preset 'kidney' (tissue presets: \
         tissue:soft_tissue, tissue:liver, tissue:gallbladder)"
    );
    let e = parse_err(&with("preset = \"liver_calibrated\"\n"));
    assert_eq!((e.line, e.field.as_str()), (9, "tissues.t.preset"), "{e}");
    // The prefix is kept for the presets.
    let e = parse_err(&cube_with("[materials.\"tissue:x\"]\nk2 = 1.0\n"));
    assert_eq!(e.field, "materials.\"tissue:x\"", "{e}");
    assert_eq!(e.line, 7, "{e}");
    // A custom body has nothing to map a tissue onto.
    let e = parse_err(
        "version = 1\n[[body]]\nname = \"pair\"\nkind = \"custom\"\nshape = { type = \"points\", \
         positions = [[0.0, 0.0, 0.0], [0.01, 0.0, 0.0]], masses = [1.0, 1.0], edges = [[0, 1]] }\n\
         material = \"tissue:liver\"\n",
    );
    assert_eq!((e.line, e.field.as_str()), (6, "body[0].material"), "{e}");
    assert!(e.message.contains("custom body"), "{e}");
    // A connection's springs take per-spring constants.
    let e = parse_err(&format!(
        "{}[[connect]]\na = \"cube\"\nb = \"cube\"\nmaterial = \"tissue:liver\"\npairs = [[0, 1]]\n",
        cube_with("")
    ));
    assert_eq!(
        (e.line, e.field.as_str()),
        (10, "connect[0].material"),
        "{e}"
    );
    assert!(e.message.contains("is a tissue"), "{e}");
}

#[test]
fn tissue_tables_round_trip() {
    let a = scene_file::parse_str(TISSUE_SCENE, "tissue.toml").unwrap_or_else(|e| panic!("{e}"));
    let text = a.to_toml_string().expect("serializes");
    assert!(text.contains("[tissues.firm]"), "{text}");
    let b = scene_file::parse_str(&text, "tissue.toml").unwrap_or_else(|e| panic!("{text}\n{e}"));
    assert_eq!(a, b);
    assert_eq!(b.to_toml_string().expect("serializes"), text);
    let mut c = b.clone();
    c.tissues.get_mut("firm").unwrap().toe_strain = Some(0.06);
    assert_ne!(a, c);
}
