//! The `viscera` command: run the embedded default scene, or reproduce the seed
//! paper's experiments.

use clap::{Parser, Subcommand};
use serde_json::{json, Map, Value};
use std::io::Write;
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;
use viscera::experiments::{self, Experiment, Param};
use viscera::output::{self, render};
use viscera::scenes::{DefaultScene, PHASES};

/// Real-time soft-tissue deformation: viscoelastic mass-spring-dampers inside XPBD.
#[derive(Parser)]
#[command(name = "viscera", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Step the embedded default scene, a laparoscopic cholecystectomy (liver,
    /// gallbladder, the membrane between them, a grasper in three scripted phases: rest,
    /// drag, clamp), and print a summary: element counts, solver settings, milliseconds
    /// per frame (median and 99th percentile), per phase the physics and collision
    /// milliseconds, contacts and tool force, the largest volume error and the deepest
    /// penetration.
    Run {
        /// Print the summary as one JSON object.
        #[arg(long)]
        json: bool,
        /// Frames to step (default: the scripted 300, i.e. 5 s).
        #[arg(long)]
        frames: Option<usize>,
        /// Write every frame's organ and tool surfaces as VTK files (ParaView) into DIR.
        #[arg(long, value_name = "DIR")]
        vtk: Option<std::path::PathBuf>,
        /// Render four moments of the run (one per phase and the end) side by side
        /// into a PNG picture.
        #[arg(long, value_name = "FILE")]
        png: Option<std::path::PathBuf>,
        /// Liver resolution: about this many nodes (100 to 1,000,000).
        #[arg(long, default_value_t = viscera::scenes::LIVER_NODES)]
        liver_nodes: usize,
        /// Gallbladder resolution: about this many nodes (100 to 1,000,000).
        #[arg(long, default_value_t = viscera::scenes::GALLBLADDER_NODES)]
        gallbladder_nodes: usize,
    },
    /// Reproduce one of the seed paper's experiments: nonlinearity, creep, relaxation,
    /// beam-volume, gallbladder-volume, recovery (or "all"). Prints the acceptance
    /// checks and summary figures; exits with status 1 if a check fails.
    Experiment {
        /// The experiment's name.
        name: String,
        /// Print one JSON object {"experiment", "series", "summary", "checks"}.
        #[arg(long)]
        json: bool,
        /// Also write every series as CSV to this file (one row per sample).
        #[arg(long, value_name = "FILE")]
        csv: Option<std::path::PathBuf>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Run {
            json,
            frames,
            vtk,
            png,
            liver_nodes,
            gallbladder_nodes,
        } => run(
            json,
            frames,
            vtk.as_deref(),
            png.as_deref(),
            (liver_nodes, gallbladder_nodes),
        ),
        Command::Experiment { name, json, csv } => experiment(&name, json, csv.as_deref()),
    }
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let k = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[k.min(sorted.len() - 1)]
}

#[derive(Default)]
struct PhaseStats {
    frames: usize,
    physics_ms: Vec<f64>,
    collision_ms: Vec<f64>,
    contacts: f64,
    tool_force: [f64; 3],
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    percentile(v, 0.5)
}

fn run(
    json: bool,
    frames: Option<usize>,
    vtk: Option<&Path>,
    png: Option<&Path>,
    (liver_nodes, gallbladder_nodes): (usize, usize),
) -> ExitCode {
    let mut scene = DefaultScene::with_resolution(liver_nodes, gallbladder_nodes);
    let frames = frames.unwrap_or(scene.frames);
    let (w_px, h_px) = (480, 360);
    let camera = render::world_camera(&scene.world, w_px, h_px);
    let shots: Vec<usize> = [0.5, 2.5, 4.5, 5.0]
        .iter()
        .map(|t| ((t * 60.0) as usize).clamp(1, frames.max(1)))
        .collect();
    let mut pictures = Vec::new();
    let mut ms = Vec::with_capacity(frames);
    let mut max_volume_error = 0.0_f64;
    let mut max_penetration = 0.0_f32;
    let mut phases: Vec<PhaseStats> = PHASES.iter().map(|_| PhaseStats::default()).collect();
    for _ in 0..frames {
        let t = scene.world.time() + f64::from(scene.world.settings().frame_dt);
        scene.drive(t);
        let start = Instant::now();
        scene.world.step();
        let total = start.elapsed().as_secs_f64() * 1e3;
        ms.push(total);
        let stats = scene.world.contact_stats();
        max_penetration = max_penetration.max(stats.max_penetration);
        let half = 0.5 * f64::from(scene.world.settings().frame_dt);
        let k = PHASES
            .iter()
            .position(|p| t < p.end + half)
            .unwrap_or(PHASES.len() - 1);
        let ph = &mut phases[k];
        let coll = stats.collision_seconds * 1e3;
        ph.frames += 1;
        ph.collision_ms.push(coll);
        ph.physics_ms.push(total - coll);
        ph.contacts += stats.active as f64;
        let (f, _) = scene.world.tool_wrench(scene.tool);
        for c in 0..3 {
            ph.tool_force[c] += f64::from(f[c]);
        }
        for b in 0..2 {
            max_volume_error = max_volume_error.max((scene.world.volume_ratio(b) - 1.0).abs());
        }
        let frame = scene.world.frame() as usize;
        if let Some(dir) = vtk {
            if let Err(e) = output::write_world_surfaces(dir, frame, &scene.world) {
                eprintln!("error: cannot write VTK files into {}: {e}", dir.display());
                return ExitCode::from(2);
            }
        }
        if png.is_some() && shots.contains(&frame) {
            pictures.push(render::render_world_from(&scene.world, &camera, w_px, h_px));
        }
    }
    if let Some(path) = png {
        if let Err(e) = render::tile(&pictures, 2, render::BACKGROUND).save_png(path) {
            eprintln!("error: cannot write {}: {e}", path.display());
            return ExitCode::from(2);
        }
    }
    let finite = scene.world.positions().iter().all(|p| p.is_finite());
    ms.sort_by(f64::total_cmp);
    let w = &scene.world;
    let sys = w.system();
    let s = w.settings();
    let constraints = json!({
        "strain_limit": sys.strain_limits.len(),
        "tet_volume": sys.tet_volumes.len(),
        "surface_volume": sys.surface_volumes.len(),
        "attachment": sys.attachments.len(),
        "plane": sys.planes.len(),
    });
    let (median_ms, p99) = (percentile(&ms, 0.5), percentile(&ms, 0.99));
    let phase_json: Vec<Value> = PHASES
        .iter()
        .zip(&mut phases)
        .map(|(p, st)| {
            let n = st.frames.max(1) as f64;
            json!({
                "name": p.name,
                "frames": st.frames,
                "physics_ms": median(&mut st.physics_ms),
                "collision_ms": median(&mut st.collision_ms),
                "contacts": st.contacts / n,
                "tool_force": [st.tool_force[0] / n, st.tool_force[1] / n, st.tool_force[2] / n],
            })
        })
        .collect();
    if json {
        let v = json!({
            "nodes": w.nodes().len(),
            "springs": w.springs().len(),
            "constraints": constraints,
            "frames": frames,
            "substeps": s.substeps,
            "iterations": s.iterations,
            "ms_per_frame": {"median": median_ms, "p99": p99},
            "max_volume_error": max_volume_error,
            "phases": phase_json,
            "max_penetration": max_penetration,
            "collision_primitives": {
                "spheres": sys.colliders.sphere_nodes.len(),
                "triangles": sys.colliders.triangles.len(),
            },
        });
        println!("{v}");
    } else {
        println!("viscera default scene: laparoscopic cholecystectomy (liver, gallbladder, membrane, grasper)");
        for warning in &scene.report.warnings {
            println!("  note: {warning}");
        }
        println!(
            "  nodes        {} (springs {}, {} of them membrane)",
            w.nodes().len(),
            w.springs().len(),
            scene.membrane_springs
        );
        println!(
            "  constraints  strain limit {}, tet volume {}, surface volume {}, attachment slots {}",
            sys.strain_limits.len(),
            sys.tet_volumes.len(),
            sys.surface_volumes.len(),
            sys.attachments.len()
        );
        println!(
            "  collision    {} spheres, {} triangles",
            sys.colliders.sphere_nodes.len(),
            sys.colliders.triangles.len()
        );
        println!(
            "  solver       {} frames of {:.2} ms, {} substeps, {} iterations",
            frames,
            1e3 * s.frame_dt,
            s.substeps,
            s.iterations
        );
        println!("  ms/frame     median {median_ms:.3}, p99 {p99:.3}");
        for p in &phase_json {
            println!(
                "  phase {:6} {:4} frames, physics {:.3} ms, collision {:.3} ms, {:.1} contacts, tool force [{:.3}, {:.3}, {:.3}] N",
                p["name"].as_str().unwrap_or(""),
                p["frames"],
                p["physics_ms"].as_f64().unwrap_or(f64::NAN),
                p["collision_ms"].as_f64().unwrap_or(f64::NAN),
                p["contacts"].as_f64().unwrap_or(f64::NAN),
                p["tool_force"][0].as_f64().unwrap_or(f64::NAN),
                p["tool_force"][1].as_f64().unwrap_or(f64::NAN),
                p["tool_force"][2].as_f64().unwrap_or(f64::NAN),
            );
        }
        println!(
            "  max volume error {:.3}%, max penetration {:.3} mm",
            100.0 * max_volume_error,
            1e3 * max_penetration
        );
    }
    if finite {
        ExitCode::SUCCESS
    } else {
        eprintln!("error: non-finite positions after the run");
        ExitCode::FAILURE
    }
}

fn param_json(p: &Param) -> Value {
    match p {
        Param::Num(x) => json!(x),
        Param::Bool(b) => json!(b),
        Param::Text(t) => json!(t),
    }
}

fn experiment_json(ex: &Experiment) -> Value {
    let series: Vec<Value> = ex
        .series
        .iter()
        .map(|s| {
            let mut m = Map::new();
            for (k, p) in &s.params {
                m.insert((*k).to_owned(), param_json(p));
            }
            for (k, c) in &s.columns {
                m.insert((*k).to_owned(), json!(c));
            }
            Value::Object(m)
        })
        .collect();
    let mut summary = Map::new();
    for (k, v) in &ex.summary {
        summary.insert(k.clone(), json!(v));
    }
    summary.insert("passed".into(), json!(ex.passed()));
    let checks: Vec<Value> = ex
        .checks
        .iter()
        .map(|c| json!({"name": c.name, "passed": c.passed, "detail": c.detail}))
        .collect();
    json!({"experiment": ex.name, "series": series, "summary": summary, "checks": checks})
}

fn write_csv(ex: &Experiment, path: &std::path::Path) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    for (k, s) in ex.series.iter().enumerate() {
        let params: Vec<String> = s.params.iter().map(|(n, _)| (*n).to_owned()).collect();
        let cols: Vec<String> = s.columns.iter().map(|(n, _)| (*n).to_owned()).collect();
        if k == 0 {
            writeln!(
                f,
                "series,{}",
                params
                    .iter()
                    .chain(&cols)
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(",")
            )?;
        }
        let pvals: Vec<String> = s
            .params
            .iter()
            .map(|(_, p)| match p {
                Param::Num(x) => x.to_string(),
                Param::Bool(b) => b.to_string(),
                Param::Text(t) => t.clone(),
            })
            .collect();
        let n = s.columns.first().map_or(0, |c| c.1.len());
        for i in 0..n {
            let vals: Vec<String> = s.columns.iter().map(|(_, c)| c[i].to_string()).collect();
            writeln!(f, "{k},{},{}", pvals.join(","), vals.join(","))?;
        }
    }
    f.flush()
}

fn experiment(name: &str, json: bool, csv: Option<&std::path::Path>) -> ExitCode {
    let names: Vec<&str> = if name == "all" {
        experiments::NAMES.to_vec()
    } else if experiments::NAMES.contains(&name) {
        vec![name]
    } else {
        eprintln!(
            "error: unknown experiment '{name}'; known: {}, all",
            experiments::NAMES.join(", ")
        );
        return ExitCode::from(2);
    };
    let mut ok = true;
    for n in names {
        let Some(ex) = experiments::run(n) else {
            continue;
        };
        ok &= ex.passed();
        if let Some(path) = csv {
            let path = if name == "all" {
                path.with_file_name(format!(
                    "{}-{n}.csv",
                    path.file_stem()
                        .and_then(|s| s.to_str())
                        .unwrap_or("experiment")
                ))
            } else {
                path.to_path_buf()
            };
            if let Err(e) = write_csv(&ex, &path) {
                eprintln!("error: cannot write {}: {e}", path.display());
                return ExitCode::from(2);
            }
        }
        if json {
            println!("{}", experiment_json(&ex));
        } else {
            println!("experiment {}", ex.name);
            for c in &ex.checks {
                println!(
                    "  [{}] {}: {}",
                    if c.passed { "pass" } else { "FAIL" },
                    c.name,
                    c.detail
                );
            }
            for (k, v) in &ex.summary {
                println!("  {k} = {v:.6}");
            }
        }
    }
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
