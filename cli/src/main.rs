//! The `viscera` command: run the embedded default scene (or another embedded scene),
//! step many scenes as a batch, or reproduce the seed paper's experiments.

use clap::{Args, Parser, Subcommand, ValueEnum};
use serde_json::{json, Map, Value};
use std::io::Write;
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;
use viscera::experiments::{self, Experiment, Param};
use viscera::output::{self, render};
use viscera::scenes::{
    build_scene, DefaultScene, Phase, Scene, SceneName, GALLBLADDER_NODES, LIVER_NODES, PHASES,
};
use viscera::{batch as vbatch, Kernels, SpringMode, World};

mod mesh_cmd;
mod scene_run;
mod summary;

use summary::percentile;

/// Real-time soft-tissue deformation: viscoelastic mass-spring-dampers inside XPBD.
#[derive(Parser)]
#[command(name = "viscera", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Which kernels the step uses.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum KernelsArg {
    /// One element at a time (the reference).
    Scalar,
    /// Eight elements per instruction.
    Simd,
}

impl From<KernelsArg> for Kernels {
    fn from(k: KernelsArg) -> Self {
        match k {
            KernelsArg::Scalar => Self::Scalar,
            KernelsArg::Simd => Self::Simd,
        }
    }
}

fn kernels_name(k: Kernels) -> &'static str {
    match k {
        Kernels::Scalar => "scalar",
        Kernels::Simd => "simd",
    }
}

/// How the springs enter the step.
#[derive(Clone, Copy, Debug, ValueEnum)]
enum SpringModeArg {
    /// Spring forces computed at each substep's start, in the prediction (the method's).
    Explicit,
    /// Each spring a compliant distance constraint projected with the others.
    Constraint,
}

impl From<SpringModeArg> for SpringMode {
    fn from(m: SpringModeArg) -> Self {
        match m {
            SpringModeArg::Explicit => Self::Explicit,
            SpringModeArg::Constraint => Self::Constraint,
        }
    }
}

fn spring_mode_name(m: SpringMode) -> &'static str {
    match m {
        SpringMode::Explicit => "explicit",
        SpringMode::Constraint => "constraint",
    }
}

/// Parallelism and solver overrides shared by `run` and `batch`.
#[derive(Args, Clone, Copy)]
struct SolverArgs {
    /// Run in a pool of this many threads (default: rayon's global pool, one thread per
    /// core).
    #[arg(long, value_name = "T")]
    threads: Option<usize>,
    /// Kernels: scalar or simd (default: the scene's, simd).
    #[arg(long, value_enum)]
    kernels: Option<KernelsArg>,
    /// Substeps per frame (default: the scene's, 8).
    #[arg(long, value_name = "S")]
    substeps: Option<u32>,
    /// Projection sweeps per substep (default: the scene's, 4).
    #[arg(long, value_name = "I")]
    iterations: Option<u32>,
    /// Springs as explicit forces or as constraints (default: the scene's, explicit).
    #[arg(long, value_enum, value_name = "MODE")]
    spring_mode: Option<SpringModeArg>,
    /// Most substeps adaptive substepping may split a frame into (default: the
    /// scene's, 512); at or below --substeps it is off.
    #[arg(long, value_name = "S")]
    max_substeps: Option<u32>,
}

impl SolverArgs {
    /// The settings `s` with these overrides.
    fn apply(&self, mut s: viscera::SolverSettings) -> viscera::SolverSettings {
        if let Some(k) = self.kernels {
            s.kernels = k.into();
        }
        if let Some(n) = self.substeps {
            s.substeps = n;
        }
        if let Some(n) = self.iterations {
            s.iterations = n;
        }
        if let Some(m) = self.spring_mode {
            s.spring_mode = m.into();
        }
        if let Some(n) = self.max_substeps {
            s.max_substeps = n;
        }
        s
    }
}

#[derive(Subcommand)]
enum Command {
    /// Step an embedded scene, by default the laparoscopic cholecystectomy (liver,
    /// gallbladder, the membrane between them, a grasper in three scripted phases: rest,
    /// drag, clamp), and print a summary: element counts, solver settings, milliseconds
    /// per frame (median and 99th percentile), per phase the physics and collision
    /// milliseconds, contacts and tool force, the largest volume error and the deepest
    /// penetration. The other scenes (liver, beam) report one phase, "all".
    Run {
        /// A scene file (TOML, see docs/scene-format.md) to run instead of an embedded
        /// scene; --frames, --vtk, --png and the solver options apply to it too.
        #[arg(value_name = "SCENE", conflicts_with_all = ["scene", "nodes", "liver_nodes", "gallbladder_nodes"])]
        file: Option<std::path::PathBuf>,
        /// Print the summary as one JSON object.
        #[arg(long)]
        json: bool,
        /// The scene: cholecystectomy, liver (the liver alone, pinned, its left lobe
        /// pulled) or beam (a cantilever under gravity).
        #[arg(long, default_value_t = SceneName::Cholecystectomy, value_name = "NAME")]
        scene: SceneName,
        /// About this many tissue nodes (the cholecystectomy splits them 450:200
        /// between liver and gallbladder; default 650).
        #[arg(long, value_name = "N", conflicts_with_all = ["liver_nodes", "gallbladder_nodes"])]
        nodes: Option<usize>,
        /// Frames to step (default: the scene's scripted run, 300 frames (5 s) for the
        /// cholecystectomy, 120 (2 s) for the others).
        #[arg(long)]
        frames: Option<usize>,
        /// Write every frame as VTK files (ParaView) into DIR: each body's surface, each
        /// solid's tets with displacement, velocity and per-tet volume ratio, and
        /// series.pvd, which opens them all as one time series.
        #[arg(long, value_name = "DIR")]
        vtk: Option<std::path::PathBuf>,
        /// Render four moments of the run (one per phase and the end; quarters of the
        /// run for the other scenes) side by side into a PNG picture.
        #[arg(long, value_name = "FILE")]
        png: Option<std::path::PathBuf>,
        /// Scene files only: write one CSV row per frame to FILE (time, contacts,
        /// energies, volume ratios, tool force, each drive's offset and force),
        /// replacing the file's `output.csv`.
        #[arg(long, value_name = "FILE", requires = "file")]
        csv: Option<std::path::PathBuf>,
        /// Cholecystectomy only: liver resolution, about this many nodes (100 to
        /// 1,000,000; default 450).
        #[arg(long)]
        liver_nodes: Option<usize>,
        /// Cholecystectomy only: gallbladder resolution, about this many nodes (100 to
        /// 1,000,000; default 200).
        #[arg(long)]
        gallbladder_nodes: Option<usize>,
        #[command(flatten)]
        solver: SolverArgs,
    },
    /// Step COUNT copies of an embedded scene together, in parallel (one scene per task,
    /// the way a robot-learning pipeline steps its environments), for one untimed
    /// warm-up frame and then FRAMES timed frames, and print the throughput in
    /// scene-steps per second.
    Batch {
        /// Print the summary as one JSON object.
        #[arg(long)]
        json: bool,
        /// The scene: cholecystectomy, liver or beam.
        #[arg(long, default_value_t = SceneName::Cholecystectomy, value_name = "NAME")]
        scene: SceneName,
        /// About this many tissue nodes per scene (default 650).
        #[arg(long, value_name = "N")]
        nodes: Option<usize>,
        /// Number of scenes.
        #[arg(long, value_name = "K", default_value_t = 64)]
        count: usize,
        /// Timed frames.
        #[arg(long, value_name = "F", default_value_t = 60)]
        frames: usize,
        #[command(flatten)]
        solver: SolverArgs,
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
        /// Also plot the curves to this PNG file (one panel per quantity against the
        /// first column, one line per series); with "all", one file per experiment.
        #[arg(long, value_name = "FILE")]
        plot: Option<std::path::PathBuf>,
    },
    /// Inspect or convert mesh files: Gmsh .msh (v1, 2.2, 4.1 ASCII), TetGen
    /// .node/.ele/.face, VTK legacy .vtk, Wavefront .obj, STL.
    Mesh {
        #[command(subcommand)]
        command: MeshCommand,
    },
    /// Run the stress matrix: hostile inputs (time steps up to 0.1 s, stiffness from
    /// 1 Pa to 1 GPa, hard constraints, masses over six orders, a 1e9 N load, an
    /// inverted body, every node pinned, one tet, coincident nodes, a tool yanked
    /// through the liver at 10 m/s), each with viscera's method and with the
    /// conventional mass-spring model, reported as held, recovered or failed (or
    /// refused, where the builder rejects the scene). Exits with status 1 if a case
    /// of the method failed.
    Stress {
        /// Print one JSON object {"cases": [{"name", "model", "outcome", "detail"}]}.
        #[arg(long)]
        json: bool,
    },
    /// Calibrate the liver material: fit the springs' k1 and k2 and the tet-volume
    /// compliance to a Mooney-Rivlin FEM solution of the procedural liver under several
    /// loads (and, beside it, the constraints-only and springs-only models' own
    /// parameters), then the spring dashpot b1 (and, as a comparison, a Maxwell branch)
    /// to the creep of the seed's Prony series. Prints every fit's error; the shipped
    /// preset Material::liver_calibrated() is the result of the default run (about ten
    /// minutes on 2 cores).
    Calibrate {
        /// Print one JSON object instead of the report.
        #[arg(long)]
        json: bool,
        /// Requested node count of the procedural liver.
        #[arg(long, default_value_t = 650)]
        nodes: usize,
        /// FEM largest displacements of the static loads, as fractions of the organ's
        /// largest dimension (comma separated, each in (0, 0.5)).
        #[arg(long, value_delimiter = ',', default_value = "0.05,0.1,0.15")]
        loads: Vec<f64>,
        /// Nelder-Mead iterations per model of the static fit.
        #[arg(long, default_value_t = 30)]
        iterations: u64,
        /// Nelder-Mead iterations of each creep fit.
        #[arg(long, default_value_t = 15)]
        creep_iterations: u64,
        /// Print one line per evaluation to standard error.
        #[arg(long)]
        verbose: bool,
        /// Skip the fit: score the shipped fitted parameters (method, pbd, msd) against
        /// the FEM on the fit's loads and on held-out ones (a 12 and a 20 % load, a sideways and
        /// an oblique load, a 2000-node mesh); about a minute. --nodes, --loads,
        /// --held-out-nodes and the iteration counts do not apply.
        #[arg(long)]
        held_out: bool,
        /// Node count of the held-out check's mesh of another resolution, scored after
        /// the fit (0 skips the held-out check there).
        #[arg(long, default_value_t = 2000)]
        held_out_nodes: usize,
    },
}

/// `viscera mesh` subcommands.
#[derive(Subcommand)]
enum MeshCommand {
    /// Print what a mesh file holds: nodes, tets, triangles, skipped elements,
    /// bounding box, volume, whether the surface is closed, inverted tets.
    Info {
        /// The mesh file (format by extension).
        file: std::path::PathBuf,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Factor from the file's length unit to metres (0.001 for millimetres).
        #[arg(long, default_value_t = 1.0)]
        scale: f32,
    },
    /// Fill a closed surface (OBJ, STL, ...; or a tet mesh's boundary) with tets
    /// (isosurface stuffing on a body-centred cubic lattice) and write the tet mesh
    /// (.msh, .vtk or .node by OUT's extension), printing its quality.
    Tetrahedralize {
        /// The closed surface.
        input: std::path::PathBuf,
        /// The tet mesh to write.
        output: std::path::PathBuf,
        /// About how many nodes the tet mesh should have.
        #[arg(long, default_value_t = 2000)]
        nodes: usize,
        /// Lattice spacing in metres (overrides --nodes).
        #[arg(long)]
        spacing: Option<f32>,
        /// Factor from the input's length unit to metres.
        #[arg(long, default_value_t = 1.0)]
        scale: f32,
        /// Print the quality report as one JSON object.
        #[arg(long)]
        json: bool,
    },
}

/// A progress bar over `frames` frames on standard error: drawn only when that is a
/// terminal (indicatif draws nothing when it is piped or redirected) and not for
/// `quiet` runs (JSON output).
pub(crate) fn progress(frames: usize, quiet: bool) -> indicatif::ProgressBar {
    if quiet {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(frames as u64);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{spinner} frame {pos}/{len} [{bar:40}] {elapsed_precise} (eta {eta})",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Run {
            file: Some(path),
            json,
            frames,
            vtk,
            png,
            csv,
            solver,
            ..
        } => {
            let opts = scene_run::FileRun {
                json,
                frames,
                vtk: vtk.as_deref(),
                png: png.as_deref(),
                csv: csv.as_deref(),
                solver,
            };
            scene_run::run(&path, &opts)
        }
        Command::Run {
            file: None,
            json,
            scene,
            nodes,
            frames,
            vtk,
            png,
            liver_nodes,
            gallbladder_nodes,
            solver,
            csv: _,
        } => {
            let opts = RunOptions {
                json,
                scene,
                nodes,
                frames,
                vtk: vtk.as_deref(),
                png: png.as_deref(),
                organ_nodes: (liver_nodes, gallbladder_nodes),
                solver,
            };
            in_pool(solver.threads, || run(&opts))
        }
        Command::Batch {
            json,
            scene,
            nodes,
            count,
            frames,
            solver,
        } => in_pool(solver.threads, || {
            batch(json, scene, nodes, count, frames, &solver)
        }),
        Command::Experiment {
            name,
            json,
            csv,
            plot,
        } => experiment(&name, json, csv.as_deref(), plot.as_deref()),
        Command::Stress { json } => stress(json),
        Command::Mesh { command } => match command {
            MeshCommand::Info { file, json, scale } => mesh_cmd::info(&file, json, scale),
            MeshCommand::Tetrahedralize {
                input,
                output,
                nodes,
                spacing,
                scale,
                json,
            } => mesh_cmd::tetrahedralize_cmd(&mesh_cmd::TetArgs {
                input: &input,
                output: &output,
                nodes,
                spacing,
                scale,
                json,
            }),
        },
        Command::Calibrate {
            json,
            nodes,
            loads,
            iterations,
            creep_iterations,
            verbose,
            held_out,
            held_out_nodes,
        } => {
            use viscera_bench::calibrate::{calibrate, CalibrationConfig};
            if held_out {
                use viscera_bench::held_out::{held_out, Case};
                return match held_out(&Case::standard(), verbose) {
                    Ok(h) => {
                        if json {
                            println!("{}", h.to_json());
                        } else {
                            print!("{}", h.table());
                        }
                        ExitCode::SUCCESS
                    }
                    Err(e) => {
                        eprintln!("error: held-out check failed: {e}");
                        ExitCode::FAILURE
                    }
                };
            }
            let cfg = CalibrationConfig {
                nodes,
                loads,
                max_iterations: iterations,
                creep_iterations,
                verbose,
                held_out_nodes,
                ..CalibrationConfig::default()
            };
            match calibrate(&cfg) {
                Ok(c) => {
                    if json {
                        println!("{}", c.to_json());
                    } else {
                        print!("{}", c.table());
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: calibration failed: {e}");
                    ExitCode::FAILURE
                }
            }
        }
    }
}

/// `viscera stress`: the matrix, as a table or JSON.
fn stress(json: bool) -> ExitCode {
    use viscera::experiments::stress::{stress_matrix, Model, Outcome};
    let cases = stress_matrix();
    if json {
        let v: Vec<Value> = cases
            .iter()
            .map(|c| {
                json!({
                    "name": c.name,
                    "model": c.model.name(),
                    "outcome": c.outcome.name(),
                    "detail": c.detail,
                })
            })
            .collect();
        println!("{}", json!({ "cases": v }));
    } else {
        println!("{:<18} {:<17} {:<9} detail", "case", "model", "outcome");
        for c in &cases {
            println!(
                "{:<18} {:<17} {:<9} {}",
                c.name,
                c.model.name(),
                c.outcome.name(),
                c.detail
            );
        }
    }
    let failed = cases
        .iter()
        .any(|c| c.model == Model::Method && c.outcome == Outcome::Failed);
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

/// Run `job` inside a rayon pool of `threads` threads, or in the global pool.
fn in_pool(threads: Option<usize>, job: impl FnOnce() -> ExitCode + Send) -> ExitCode {
    let Some(t) = threads else {
        return job();
    };
    if t == 0 {
        eprintln!("error: --threads must be at least 1");
        return ExitCode::from(2);
    }
    match rayon::ThreadPoolBuilder::new().num_threads(t).build() {
        Ok(pool) => pool.install(job),
        Err(e) => {
            eprintln!("error: cannot start {t} threads: {e}");
            ExitCode::from(2)
        }
    }
}

/// Build the scene `run` and `batch` step and apply the solver overrides.
fn make_scene(
    name: SceneName,
    nodes: Option<usize>,
    (liver_nodes, gallbladder_nodes): (Option<usize>, Option<usize>),
    solver: &SolverArgs,
) -> Result<Scene, String> {
    let organs = liver_nodes.is_some() || gallbladder_nodes.is_some();
    let mut scene = if name == SceneName::Cholecystectomy && nodes.is_none() {
        let l = liver_nodes.unwrap_or(LIVER_NODES);
        let g = gallbladder_nodes.unwrap_or(GALLBLADDER_NODES);
        Scene::Cholecystectomy(DefaultScene::try_with_resolution(l, g).map_err(|e| e.to_string())?)
    } else if organs {
        return Err(format!(
            "--liver-nodes and --gallbladder-nodes apply to the cholecystectomy, not to '{name}'; use --nodes"
        ));
    } else {
        build_scene(name, nodes).map_err(|e| e.to_string())?
    };
    let w = scene.world_mut();
    let s = solver.apply(*w.settings());
    w.set_settings(s).map_err(|e| e.to_string())?;
    Ok(scene)
}

/// What `viscera run` was asked for.
struct RunOptions<'a> {
    json: bool,
    scene: SceneName,
    nodes: Option<usize>,
    frames: Option<usize>,
    vtk: Option<&'a Path>,
    png: Option<&'a Path>,
    organ_nodes: (Option<usize>, Option<usize>),
    solver: SolverArgs,
}

/// The one phase of the scenes without a script.
const ALL: [Phase; 1] = [Phase {
    name: "all",
    start: 0.0,
    end: f64::INFINITY,
}];

fn scene_line(scene: &Scene) -> String {
    match scene {
        Scene::Cholecystectomy(_) => "viscera default scene: laparoscopic cholecystectomy (liver, gallbladder, membrane, grasper)".to_owned(),
        Scene::Liver(s) => format!(
            "viscera scene liver: liver-like solid pinned at its ligaments, under gravity, its left lobe pulled by {:.1} N (ramped over {} s) on a patch of {} nodes",
            viscera::scenes::liver::PULL.length(),
            viscera::scenes::liver::RAMP,
            s.patch.len()
        ),
        Scene::Beam(s) => format!(
            "viscera scene beam: {} x {} x {} m cantilever of {} x {} x {} cells, x = 0 face pinned, under gravity",
            viscera::scenes::beam::LENGTH,
            viscera::scenes::beam::WIDTH,
            viscera::scenes::beam::WIDTH,
            s.cells[0],
            s.cells[1],
            s.cells[2]
        ),
    }
}

fn run(opts: &RunOptions<'_>) -> ExitCode {
    let built = Instant::now();
    let mut scene = match make_scene(opts.scene, opts.nodes, opts.organ_nodes, &opts.solver) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let build_seconds = built.elapsed().as_secs_f64();
    let (json, vtk, png) = (opts.json, opts.vtk, opts.png);
    let frames = opts.frames.unwrap_or(scene.frames());
    let scripted = matches!(scene, Scene::Cholecystectomy(_));
    let phase_list: &[Phase] = if scripted { &PHASES } else { &ALL };
    let tool = scene.tool();
    let tissue = scene.tissue_bodies();
    let (w_px, h_px) = (480, 360);
    let camera = render::world_camera(scene.world(), w_px, h_px);
    let shots: Vec<usize> = if scripted {
        [0.5, 2.5, 4.5, 5.0]
            .iter()
            .map(|t| ((t * 60.0) as usize).clamp(1, frames.max(1)))
            .collect()
    } else {
        (1..=4).map(|q| (q * frames / 4).max(1)).collect()
    };
    let mut pictures = Vec::new();
    let mut series = output::PvdSeries::new();
    let spans = phase_list
        .iter()
        .map(|p| summary::Span {
            name: p.name.to_owned(),
            start: p.start,
            end: p.end,
        })
        .collect();
    let mut tally = summary::Tally::new(spans, frames, tissue, tool.into_iter().collect());
    let bar = progress(frames, json);
    for _ in 0..frames {
        bar.inc(1);
        let t = scene.world().time() + f64::from(scene.world().settings().frame_dt);
        scene.drive(t);
        let start = Instant::now();
        scene.world_mut().step();
        let total = start.elapsed().as_secs_f64() * 1e3;
        let world = scene.world();
        tally.frame(world, t, total);
        let frame = world.frame() as usize;
        if let Some(dir) = vtk {
            if let Err(e) = output::write_vtk_frame(dir, frame, world, &mut series) {
                eprintln!("error: cannot write VTK files into {}: {e}", dir.display());
                return ExitCode::from(2);
            }
        }
        if png.is_some() && shots.contains(&frame) {
            pictures.push(render::render_world_from(world, &camera, w_px, h_px));
        }
    }
    bar.finish_and_clear();
    if let Some(dir) = vtk {
        let pvd = dir.join("series.pvd");
        if let Err(e) = series.write(&pvd) {
            eprintln!("error: cannot write {}: {e}", pvd.display());
            return ExitCode::from(2);
        }
    }
    if let Some(path) = png {
        if let Err(e) = render::tile(&pictures, 2, render::BACKGROUND).save_png(path) {
            eprintln!("error: cannot write {}: {e}", path.display());
            return ExitCode::from(2);
        }
    }
    let finite = scene.world().positions().iter().all(|p| p.is_finite());
    let w = scene.world();
    let result = tally.finish(w, build_seconds);
    if json {
        let v = result.json(json!({
            "scene": scene.name().as_str(),
            "tissue_nodes": scene.tissue_nodes(),
        }));
        println!("{v}");
    } else {
        println!("{}", scene_line(&scene));
        for warning in &scene.report().warnings {
            println!("  note: {warning}");
        }
        if let Scene::Cholecystectomy(c) = &scene {
            println!(
                "  nodes        {} (springs {}, {} of them membrane)",
                w.nodes().len(),
                w.spring_count(),
                c.membrane_springs
            );
        } else {
            println!(
                "  nodes        {} (springs {})",
                w.nodes().len(),
                w.spring_count()
            );
        }
        result.print_body(w);
    }
    if finite {
        ExitCode::SUCCESS
    } else {
        eprintln!("error: non-finite positions after the run");
        ExitCode::FAILURE
    }
}

fn batch(
    json: bool,
    name: SceneName,
    nodes: Option<usize>,
    count: usize,
    frames: usize,
    solver: &SolverArgs,
) -> ExitCode {
    if count == 0 {
        eprintln!("error: --count must be at least 1");
        return ExitCode::from(2);
    }
    let built = Instant::now();
    let first = match make_scene(name, nodes, (None, None), solver) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let mut scenes = vec![first; count];
    let build_seconds = built.elapsed().as_secs_f64();
    // One untimed frame: the first frame sizes the broad phase and the dashpot split.
    vbatch::step_scenes(&mut scenes);
    let mut ms = Vec::with_capacity(frames);
    let start = Instant::now();
    for _ in 0..frames {
        let t = Instant::now();
        vbatch::step_scenes(&mut scenes);
        ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let seconds = start.elapsed().as_secs_f64();
    ms.sort_by(f64::total_cmp);
    let finite = scenes
        .iter()
        .all(|s| s.world().positions().iter().all(|p| p.is_finite()));
    let w: &World = scenes[0].world();
    let s = w.settings();
    let threads = rayon::current_num_threads();
    let steps = (count * frames) as f64;
    let per_s = steps / seconds;
    let node_steps = per_s * scenes[0].tissue_nodes() as f64;
    let (median_ms, p99) = (percentile(&ms, 0.5), percentile(&ms, 0.99));
    if json {
        let v = json!({
            "scene": name.as_str(),
            "tissue_nodes": scenes[0].tissue_nodes(),
            "nodes": w.nodes().len(),
            "count": count,
            "frames": frames,
            "threads": threads,
            "kernels": kernels_name(s.kernels),
            "spring_mode": spring_mode_name(s.spring_mode),
            "substeps": s.substeps,
            "iterations": s.iterations,
            "build_seconds": build_seconds,
            "seconds": seconds,
            "scene_steps_per_second": per_s,
            "node_steps_per_second": node_steps,
            "ms_per_batch_step": {"median": median_ms, "p99": p99},
        });
        println!("{v}");
    } else {
        println!(
            "viscera batch: {count} x {name} ({} tissue nodes each), {frames} frames, {threads} threads, {} kernels, {} substeps, {} iterations",
            scenes[0].tissue_nodes(),
            kernels_name(s.kernels),
            s.substeps,
            s.iterations
        );
        println!("  build        {build_seconds:.3} s");
        println!("  batch step   median {median_ms:.3} ms, p99 {p99:.3} ms");
        println!("  throughput   {per_s:.1} scene-steps/s ({node_steps:.3e} node-steps/s)");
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

/// `path`, or for a run of every experiment `path` with `-NAME` before its extension.
fn per_experiment(path: &std::path::Path, all: bool, n: &str, ext: &str) -> std::path::PathBuf {
    if all {
        path.with_file_name(format!(
            "{}-{n}.{ext}",
            path.file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("experiment")
        ))
    } else {
        path.to_path_buf()
    }
}

fn experiment(
    name: &str,
    json: bool,
    csv: Option<&std::path::Path>,
    plot: Option<&std::path::Path>,
) -> ExitCode {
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
            let path = per_experiment(path, name == "all", n, "csv");
            if let Err(e) = write_csv(&ex, &path) {
                eprintln!("error: cannot write {}: {e}", path.display());
                return ExitCode::from(2);
            }
        }
        if let Some(path) = plot {
            let path = per_experiment(path, name == "all", n, "png");
            let png = viscera_bench::plot::experiment_figure(&ex)
                .ok_or_else(|| format!("experiment {n} has no curve to plot"))
                .and_then(|fig| viscera_bench::plot::figure_png(&fig));
            let written = png.and_then(|bytes| {
                std::fs::write(&path, bytes)
                    .map_err(|e| format!("cannot write {}: {e}", path.display()))
            });
            if let Err(e) = written {
                eprintln!("error: {e}");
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
