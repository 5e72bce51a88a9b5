//! The `viscera` command: run the embedded default scene (or another embedded scene),
//! step many scenes as a batch, or reproduce the seed paper's experiments.

use clap::builder::TypedValueParser as _;
use clap::{Args, Parser, Subcommand};
use serde_json::{json, Map, Value};
use std::io::Write;
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;
use viscera::experiments::{self, Experiment, Param};
use viscera::scenes::{
    build_scene, DefaultScene, EmbeddedScene, SceneName, GALLBLADDER_NODES, LIVER_NODES,
};
use viscera::scripted::ScriptedScene;
use viscera::{batch as vbatch, Kernels, SpringMode, World};

mod batch_cmd;
mod experiment_cmd;
mod mesh_cmd;
mod play;
mod run_cmd;
mod stress_cmd;
mod summary;

use batch_cmd::batch;
use experiment_cmd::experiment;
use run_cmd::{make_scene, run, RunOptions};
use stress_cmd::stress;

use summary::percentile;

/// Real-time soft-tissue deformation: viscoelastic mass-spring-dampers inside XPBD.
#[derive(Parser)]
#[command(name = "viscera", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// The command-line parser of a settings enumeration: its names (listed by `--help`
/// and in the error) parsed by the engine's own `FromStr` (`viscera::names`).
fn setting<T>(names: &'static [&'static str]) -> impl clap::builder::TypedValueParser<Value = T>
where
    T: std::str::FromStr<Err = viscera::names::UnknownName> + Clone + Send + Sync + 'static,
{
    clap::builder::PossibleValuesParser::new(names).try_map(|s| s.parse::<T>())
}

/// Parallelism and solver overrides shared by `run` and `batch`.
#[derive(Args, Clone, Copy)]
struct SolverArgs {
    /// Run in a pool of this many threads (default: rayon's global pool, one thread per
    /// core).
    #[arg(long, value_name = "T")]
    threads: Option<usize>,
    /// Kernels: scalar or simd (default: the scene's, simd).
    #[arg(long, value_parser = setting::<Kernels>(Kernels::NAMES))]
    kernels: Option<Kernels>,
    /// Substeps per frame (default: the scene's, 8).
    #[arg(long, value_name = "S")]
    substeps: Option<u32>,
    /// Projection sweeps per substep (default: the scene's, 4).
    #[arg(long, value_name = "I")]
    iterations: Option<u32>,
    /// Springs as explicit forces or as constraints (default: the scene's, explicit).
    #[arg(long, value_name = "MODE", value_parser = setting::<SpringMode>(SpringMode::NAMES))]
    spring_mode: Option<SpringMode>,
    /// Most substeps adaptive substepping may split a frame into (default: the
    /// scene's, 512); at or below --substeps it is off.
    #[arg(long, value_name = "S")]
    max_substeps: Option<u32>,
}

impl SolverArgs {
    /// The settings `s` with these overrides.
    fn apply(&self, mut s: viscera::SolverSettings) -> viscera::SolverSettings {
        if let Some(k) = self.kernels {
            s.kernels = k;
        }
        if let Some(n) = self.substeps {
            s.substeps = n;
        }
        if let Some(n) = self.iterations {
            s.iterations = n;
        }
        if let Some(m) = self.spring_mode {
            s.spring_mode = m;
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
        /// Fit physical constants instead of per-spring ones: the shear and bulk moduli
        /// of a Tissue (factors on Tissue::liver()'s mu0 = 377.8 Pa, kappa = 37.78 kPa,
        /// its elastic part mapped onto the mesh) to the same FEM loads and score, by
        /// the same Nelder-Mead; prints the fitted mu, kappa, E and nu, then scores the
        /// fitted tissue and the per-spring Material::liver_calibrated() on the
        /// --held-out-nodes mesh. The preset Tissue::liver_calibrated() is the result of
        /// the default run (about seven minutes on 2 cores). No creep fit (the tissue
        /// keeps the seed's Prony series).
        #[arg(long, conflicts_with = "held_out")]
        tissue: bool,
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
        /// Turn an inside-out file (a closed surface wound inward, tets with negative
        /// volume) the right way round as it is read.
        #[arg(long)]
        flip_inside_out: bool,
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
        /// Turn an inside-out input the right way round as it is read.
        #[arg(long)]
        flip_inside_out: bool,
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
            file,
            json,
            scene,
            nodes,
            frames,
            vtk,
            png,
            liver_nodes,
            gallbladder_nodes,
            solver,
            csv,
        } => run(&RunOptions {
            file: file.as_deref(),
            scene,
            nodes,
            organ_nodes: (liver_nodes, gallbladder_nodes),
            solver,
            play: play::Play {
                json,
                frames,
                vtk: vtk.as_deref(),
                png: png.as_deref(),
                csv: csv.as_deref(),
            },
        }),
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
            MeshCommand::Info {
                file,
                json,
                scale,
                flip_inside_out,
            } => mesh_cmd::info(&file, json, scale, flip_inside_out),
            MeshCommand::Tetrahedralize {
                input,
                output,
                nodes,
                spacing,
                scale,
                flip_inside_out,
                json,
            } => mesh_cmd::tetrahedralize_cmd(&mesh_cmd::TetArgs {
                input: &input,
                output: &output,
                nodes,
                spacing,
                scale,
                flip_inside_out,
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
            tissue,
        } => {
            use viscera_lab::calibrate::{calibrate, calibrate_tissue, CalibrationConfig};
            if held_out {
                use viscera_lab::held_out::{held_out, Case};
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
            if tissue {
                return match calibrate_tissue(&cfg) {
                    Ok(t) => {
                        if json {
                            println!("{}", t.to_json());
                        } else {
                            print!("{}", t.table());
                        }
                        ExitCode::SUCCESS
                    }
                    Err(e) => {
                        eprintln!("error: tissue calibration failed: {e}");
                        ExitCode::FAILURE
                    }
                };
            }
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
