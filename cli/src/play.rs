//! The one run path of `viscera run`, for the embedded scenes and the scene files
//! alike: a [`ScriptedScene`] played frame by frame (its script, then a timed step),
//! the outputs (VTK series, PNG picture, CSV rows), the per-phase tally and the
//! summary. What differs between the kinds is asked of the scene: its phases, its
//! drives, a file's `[output]`, and the summary's heading ([`heading`],
//! [`linked_springs`], [`json_head`]) and the picture's moments ([`shots`]).

use super::summary::{Span, Tally};
use serde_json::{json, Value};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;
use viscera::glam::Vec3;
use viscera::output::{self, render};
use viscera::scenes::EmbeddedScene;
use viscera::scripted::ScriptedScene;

/// What a run was asked for besides the scene (each output, when given, replaces the
/// scene file's).
pub(crate) struct Play<'a> {
    pub(crate) json: bool,
    pub(crate) frames: Option<usize>,
    pub(crate) vtk: Option<&'a Path>,
    pub(crate) png: Option<&'a Path>,
    pub(crate) csv: Option<&'a Path>,
}

/// A drive's force over the run: the largest (by magnitude) and the last (N).
#[derive(Clone, Copy, Default)]
struct DriveStats {
    peak: Vec3,
    last: Vec3,
}

/// The summary's first line.
fn heading(scene: &ScriptedScene) -> String {
    match scene {
        ScriptedScene::Embedded(EmbeddedScene::Cholecystectomy(_)) => "viscera default scene: laparoscopic cholecystectomy (liver, gallbladder, membrane, grasper)".to_owned(),
        ScriptedScene::Embedded(EmbeddedScene::Liver(s)) => format!(
            "viscera scene liver: liver-like solid pinned at its ligaments, under gravity, its left lobe pulled by {:.1} N (ramped over {} s) on a patch of {} nodes",
            viscera::scenes::liver::PULL.length(),
            viscera::scenes::liver::RAMP,
            s.patch.len()
        ),
        ScriptedScene::Embedded(EmbeddedScene::Beam(s)) => format!(
            "viscera scene beam: {} x {} x {} m cantilever of {} x {} x {} cells, x = 0 face pinned, under gravity",
            viscera::scenes::beam::LENGTH,
            viscera::scenes::beam::WIDTH,
            viscera::scenes::beam::WIDTH,
            s.cells[0],
            s.cells[1],
            s.cells[2]
        ),
        ScriptedScene::File(s) => match &s.description {
            Some(d) => format!("viscera scene file {}: {}: {d}", s.path.display(), s.name),
            None => format!("viscera scene file {}: {}", s.path.display(), s.name),
        },
    }
}

/// The springs that join bodies, for the node line: the cholecystectomy's membrane
/// (always named), a scene file's `[[connect]]` springs (named when there are any).
fn linked_springs(scene: &ScriptedScene) -> Option<(usize, &'static str)> {
    match scene {
        ScriptedScene::Embedded(EmbeddedScene::Cholecystectomy(c)) => {
            Some((c.membrane_springs, "membrane"))
        }
        ScriptedScene::Embedded(_) => None,
        ScriptedScene::File(s) => {
            (s.connection_springs > 0).then_some((s.connection_springs, "connections"))
        }
    }
}

/// The JSON summary's own fields: the scene and its tissue nodes; a file's path and
/// connection springs.
fn json_head(scene: &ScriptedScene) -> Value {
    let mut head = json!({
        "scene": scene.name(),
        "tissue_nodes": scene.tissue_nodes(),
    });
    if let Some(s) = scene.file() {
        head["scene_file"] = json!(s.path.display().to_string());
        head["connection_springs"] = json!(s.connection_springs);
    }
    head
}

/// The frames the picture shows: for the cholecystectomy 0.5, 2.5, 4.5 and 5 s; for
/// a scene file with one to three phases the middle of each and the end; otherwise
/// the quarters of the run.
fn shots(scene: &ScriptedScene, frames: usize) -> Vec<usize> {
    let quarters = || (1..=4).map(|q| (q * frames / 4).max(1)).collect();
    match scene {
        ScriptedScene::Embedded(EmbeddedScene::Cholecystectomy(_)) => [0.5, 2.5, 4.5, 5.0]
            .iter()
            .map(|t| ((t * 60.0) as usize).clamp(1, frames.max(1)))
            .collect(),
        ScriptedScene::Embedded(_) => quarters(),
        ScriptedScene::File(s) if s.phases.is_empty() || s.phases.len() > 3 => quarters(),
        ScriptedScene::File(s) => {
            let frame_dt = f64::from(s.world.settings().frame_dt);
            let mut v: Vec<usize> = s
                .phases
                .iter()
                .map(|p| {
                    ((0.5 * (p.start + p.end) / frame_dt).round() as usize).clamp(1, frames.max(1))
                })
                .collect();
            v.push(frames.max(1));
            v
        }
    }
}

fn write_csv_header(f: &mut impl Write, scene: &ScriptedScene) -> std::io::Result<()> {
    write!(
        f,
        "frame,time,ms,contacts,max_penetration,kinetic_energy,faults"
    )?;
    for b in &scene.world().bodies()[..scene.tissue_bodies()] {
        write!(f, ",volume_ratio_{}", b.name)?;
    }
    if !scene.tools().is_empty() {
        write!(f, ",tool_force_x,tool_force_y,tool_force_z")?;
    }
    for d in scene.drives() {
        let n = &d.name;
        write!(
            f,
            ",drive_{n}_offset_x,drive_{n}_offset_y,drive_{n}_offset_z,drive_{n}_force_x,drive_{n}_force_y,drive_{n}_force_z"
        )?;
    }
    writeln!(f)
}

/// Creates the folder `path` is in, if it has one and it is missing.
fn create_parent(path: &Path) -> std::io::Result<()> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => std::fs::create_dir_all(dir),
        _ => Ok(()),
    }
}

/// Play `scene` (built in `build_seconds`) for the run `opts` asks for: step it, write
/// the outputs and print the summary.
pub(crate) fn play(mut scene: ScriptedScene, build_seconds: f64, opts: &Play<'_>) -> ExitCode {
    let frames = opts.frames.unwrap_or(scene.frames());
    let phases = scene.phases();
    let spans: Vec<Span> = if phases.is_empty() {
        vec![Span {
            name: "all".into(),
            start: 0.0,
            end: f64::INFINITY,
        }]
    } else {
        phases
            .iter()
            .map(|p| Span {
                name: p.name.to_owned(),
                start: p.start,
                end: p.end,
            })
            .collect()
    };
    let spec = scene.output().cloned().unwrap_or_default();
    // A scene file's outputs go where it says, folders made as needed; an embedded
    // scene's into existing folders.
    let make_folders = scene.file().is_some();
    let vtk: Option<PathBuf> = opts.vtk.map(Path::to_path_buf).or(spec.vtk);
    let every = spec.every.unwrap_or(1).max(1) as usize;
    let png: Option<PathBuf> = opts.png.map(Path::to_path_buf).or(spec.png);
    let csv_path = opts.csv.map(Path::to_path_buf).or(spec.csv);
    let mut csv = match &csv_path {
        Some(p) => match create_parent(p).and_then(|()| std::fs::File::create(p)) {
            Ok(f) => {
                let mut w = std::io::BufWriter::new(f);
                if let Err(e) = write_csv_header(&mut w, &scene) {
                    eprintln!("error: cannot write {}: {e}", p.display());
                    return ExitCode::from(2);
                }
                Some((p.clone(), w))
            }
            Err(e) => {
                eprintln!("error: cannot write {}: {e}", p.display());
                return ExitCode::from(2);
            }
        },
        None => None,
    };
    let tissue = scene.tissue_bodies();
    let tools = scene.tools();
    let has_tools = !tools.is_empty();
    let drives = scene.drives().len();
    let frame_dt = f64::from(scene.world().settings().frame_dt);
    let (w_px, h_px) = (480, 360);
    let camera = render::world_camera(scene.world(), w_px, h_px);
    let shots = shots(&scene, frames);
    let mut pictures = Vec::new();
    let mut series = output::PvdSeries::new();
    let mut tally = Tally::new(spans, frames, tissue, tools);
    let mut drive_stats = vec![DriveStats::default(); drives];
    let bar = crate::progress(frames, opts.json);
    for _ in 0..frames {
        bar.inc(1);
        let t = scene.world().time() + frame_dt;
        scene.drive(t);
        let start = Instant::now();
        scene.world_mut().step();
        let total = start.elapsed().as_secs_f64() * 1e3;
        let world = scene.world();
        let force = tally.frame(world, t, total);
        // Each drive's offset at the frame's end and the force it applies.
        let drive_now: Vec<(Vec3, Vec3)> = (0..drives)
            .map(|k| {
                (
                    scene.drive_offset(k, t).unwrap_or(Vec3::ZERO),
                    scene.drive_force(k).unwrap_or(Vec3::ZERO),
                )
            })
            .collect();
        for (st, &(_, f)) in drive_stats.iter_mut().zip(&drive_now) {
            if f.length() > st.peak.length() {
                st.peak = f;
            }
            st.last = f;
        }
        let frame = world.frame() as usize;
        if let Some((p, w)) = &mut csv {
            let stats = world.contact_stats();
            let mut line = format!(
                "{frame},{},{total},{},{},{},{}",
                world.time(),
                stats.active,
                stats.max_penetration,
                world.kinetic_energy(),
                world.fault_count()
            );
            for b in 0..tissue {
                line += &format!(",{}", world.volume_ratio(b));
            }
            if has_tools {
                line += &format!(",{},{},{}", force[0], force[1], force[2]);
            }
            for (o, f) in &drive_now {
                line += &format!(",{},{},{},{},{},{}", o.x, o.y, o.z, f.x, f.y, f.z);
            }
            if let Err(e) = writeln!(w, "{line}") {
                eprintln!("error: cannot write {}: {e}", p.display());
                return ExitCode::from(2);
            }
        }
        if let Some(dir) = &vtk {
            if frame % every == 0 {
                if let Err(e) = output::write_vtk_frame(dir, frame, world, &mut series) {
                    eprintln!("error: cannot write VTK files into {}: {e}", dir.display());
                    return ExitCode::from(2);
                }
            }
        }
        if png.is_some() && shots.contains(&frame) {
            pictures.push(render::render_world_from(world, &camera, w_px, h_px));
        }
    }
    if let Some((p, w)) = &mut csv {
        if let Err(e) = w.flush() {
            eprintln!("error: cannot write {}: {e}", p.display());
            return ExitCode::from(2);
        }
    }
    bar.finish_and_clear();
    if let Some(dir) = &vtk {
        let pvd = dir.join("series.pvd");
        if let Err(e) = series.write(&pvd) {
            eprintln!("error: cannot write {}: {e}", pvd.display());
            return ExitCode::from(2);
        }
    }
    if let Some(path) = &png {
        let made = if make_folders {
            create_parent(path)
        } else {
            Ok(())
        };
        let saved =
            made.and_then(|()| render::tile(&pictures, 2, render::BACKGROUND).save_png(path));
        if let Err(e) = saved {
            eprintln!("error: cannot write {}: {e}", path.display());
            return ExitCode::from(2);
        }
    }
    let w = scene.world();
    let finite = w.positions().iter().all(|p| p.is_finite());
    let result = tally.finish(w, build_seconds);
    if opts.json {
        let mut head = json_head(&scene);
        let drive_json: Vec<Value> = scene
            .drives()
            .iter()
            .zip(&drive_stats)
            .map(|(d, st)| {
                json!({
                    "name": d.name,
                    "nodes": d.nodes.len(),
                    "peak_force": st.peak.to_array(),
                    "final_force": st.last.to_array(),
                })
            })
            .collect();
        if !drive_json.is_empty() {
            head["drives"] = Value::Array(drive_json);
        }
        println!("{}", result.json(head));
    } else {
        println!("{}", heading(&scene));
        for warning in &scene.report().warnings {
            println!("  note: {warning}");
        }
        match linked_springs(&scene) {
            Some((n, what)) => println!(
                "  nodes        {} (springs {}, {n} of them {what})",
                w.nodes().len(),
                w.spring_count(),
            ),
            None => println!(
                "  nodes        {} (springs {})",
                w.nodes().len(),
                w.spring_count()
            ),
        }
        result.print_body(w);
        for (d, st) in scene.drives().iter().zip(&drive_stats) {
            println!(
                "  drive {} ({} nodes): peak force [{:.4}, {:.4}, {:.4}] N, final [{:.4}, {:.4}, {:.4}] N",
                d.name,
                d.nodes.len(),
                st.peak.x,
                st.peak.y,
                st.peak.z,
                st.last.x,
                st.last.y,
                st.last.z
            );
        }
    }
    if finite {
        ExitCode::SUCCESS
    } else {
        eprintln!("error: non-finite positions after the run");
        ExitCode::FAILURE
    }
}
