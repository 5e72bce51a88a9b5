//! `viscera-bench`: accuracy comparisons of viscera against reference solutions.
//!
//! `viscera-bench liver` runs the seed paper's liver comparison against the FEM
//! reference (see `viscera_bench::liver_fem` and `docs/accuracy.md`);
//! `viscera-bench accuracy` the speed-against-error sweep, the independence runs
//! (`viscera_bench::sweep`), its chart (`viscera_bench::chart`) and the liver
//! comparison.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;
use viscera_bench::liver_fem::{self, Config};
use viscera_bench::sweep;

/// Accuracy comparisons of viscera against reference solutions.
#[derive(Parser)]
#[command(name = "viscera-bench", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The seed paper's liver comparison: the right lobe fixed, a downward load on the
    /// left lobe's tip, no gravity; viscera's method (springs + strain limits + tet
    /// volumes), PBD (distance constraints + tet volumes) and a mass-spring model
    /// (springs only) settled and compared with a Mooney-Rivlin FEM solution on the same
    /// mesh by Q = sum over surface nodes of |x - x_FEM|. Each variant's stiffness
    /// scale is fitted to the FEM (and the untouched presets reported beside).
    Liver(LiverArgs),
    /// Speed against error: the beam, the creep cube and the liver under load swept
    /// over substeps x iterations x solver x spring mode, each point timed and measured
    /// against a converged run of the same scene (the liver also against the FEM); the
    /// Pareto fronts and the fastest setting per error budget (table, CSV, PNG chart,
    /// JSON); the seed's independence claim measured on the beam and the liver
    /// (viscera beside classic PBD); and the liver comparison of `liver`.
    Accuracy(AccuracyArgs),
    /// The resolution study: the procedural liver at several node counts, one total
    /// force (set at the coarsest so the FEM moves 10 % of the organ), the FEM's
    /// largest displacement against viscera's with `Tissue::liver()` (elastic part) and
    /// with `Material::liver_calibrated()` (per-spring, fitted at 650 nodes), and the
    /// spread across resolutions.
    Resolution(ResolutionArgs),
    /// The default cholecystectomy against its own converged run (explicit, 64
    /// substeps x 16 sweeps): each setting's mean organ-node distance to it over the
    /// 300 frames (every 10th sampled), its time per frame, the faults and the
    /// gallbladder's largest volume error.
    Chole(CholeArgs),
}

#[derive(Args)]
struct CholeArgs {
    /// Settings (comma separated): `default` (the scene as shipped) or
    /// `MODE:SUBSTEPSxSWEEPS`, e.g. `vbd:4x2`.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "default,explicit:8x4,constraint:8x4,vbd:1x4,vbd:2x2,vbd:3x2,vbd:4x2,vbd:4x4,vbd:8x4"
    )]
    settings: Vec<String>,
    /// Print one JSON object after the table.
    #[arg(long)]
    json: bool,
}

/// `default` or `MODE:SxI`.
fn chole_setting(s: &str) -> Result<viscera_bench::chole::CholeSetting, String> {
    use viscera_bench::chole::CholeSetting;
    if s == "default" {
        return Ok(CholeSetting::shipped());
    }
    let bad =
        || format!("setting `{s}`: expected `default` or MODE:SUBSTEPSxSWEEPS (e.g. vbd:4x2)");
    let (mode, counts) = s.split_once(':').ok_or_else(bad)?;
    let mode: viscera::SpringMode = mode.parse().map_err(|e| format!("setting `{s}`: {e}"))?;
    let (a, b) = counts.split_once('x').ok_or_else(bad)?;
    let sub: u32 = a.parse().map_err(|_| bad())?;
    let sw: u32 = b.parse().map_err(|_| bad())?;
    if sub == 0 || sw == 0 {
        return Err(format!(
            "setting `{s}`: substeps and sweeps must be at least 1"
        ));
    }
    Ok(CholeSetting::fixed(mode, sub, sw))
}

fn chole(a: &CholeArgs) -> Result<(), String> {
    use viscera_bench::chole;
    let settings = a
        .settings
        .iter()
        .map(|s| chole_setting(s))
        .collect::<Result<Vec<_>, _>>()?;
    let (reference, (res_mean, res_max)) = chole::reference()?;
    let points = chole::measure(&settings, &reference)?;
    println!(
        "reference: explicit {}x{} ({:.2} ms/frame); against {}x{}: mean {:.4} mm, largest sample {:.4} mm",
        chole::REFERENCE_SUBSTEPS,
        chole::REFERENCE_SWEEPS,
        reference.ms_per_frame,
        chole::REFERENCE_SUBSTEPS / 2,
        chole::REFERENCE_SWEEPS,
        1e3 * res_mean,
        1e3 * res_max
    );
    println!(
        "{:<30} {:>9} {:>9} {:>10} {:>10} {:>9} {:>7} {:>9}",
        "setting", "ms/frame", "substeps", "mean mm", "max mm", "rel %", "faults", "vol err %"
    );
    for p in &points {
        println!(
            "{:<30} {:>9.3} {:>9.2} {:>10.4} {:>10.4} {:>9.4} {:>7} {:>9.3}",
            p.setting.label(),
            p.ms_per_frame,
            p.mean_substeps,
            p.mean_mm,
            p.max_mm,
            100.0 * p.relative,
            p.faults,
            100.0 * p.volume_error
        );
    }
    if a.json {
        let rows: Vec<String> = points
            .iter()
            .map(|p| {
                format!(
                    "{{\"setting\":\"{}\",\"ms_per_frame\":{:.4},\"mean_substeps\":{:.3},\"mean_mm\":{:.6},\"max_mm\":{:.6},\"relative\":{:.6e},\"faults\":{},\"volume_error\":{:.6e}}}",
                    p.setting.label(),
                    p.ms_per_frame,
                    p.mean_substeps,
                    p.mean_mm,
                    p.max_mm,
                    p.relative,
                    p.faults,
                    p.volume_error
                )
            })
            .collect();
        println!(
            "{{\"reference_resolution_mm\":[{:.6},{:.6}],\"points\":[{}]}}",
            1e3 * res_mean,
            1e3 * res_max,
            rows.join(",")
        );
    }
    Ok(())
}

#[derive(Args)]
struct ResolutionArgs {
    /// Node counts (comma separated), coarsest first.
    #[arg(long, value_delimiter = ',', default_value = "650,2500,10000")]
    nodes: Vec<usize>,
    /// Print one JSON object after the table.
    #[arg(long)]
    json: bool,
    /// Print progress to standard error.
    #[arg(long)]
    verbose: bool,
    /// Frame cap of each settling run.
    #[arg(long, default_value_t = 1800)]
    max_frames: usize,
    /// Substeps per frame.
    #[arg(long, default_value_t = 8)]
    substeps: u32,
    /// Projection sweeps per substep.
    #[arg(long, default_value_t = 4)]
    iterations: u32,
    /// The tissue's spring mapping: volume-weighted (default) or lloyd.
    #[arg(long, default_value = "volume-weighted")]
    mapping: String,
    /// Diagnostic: a compressible tissue instead of the liver, `Elasticity::Young`
    /// with the liver's μ0 and this Poisson's ratio, against the neo-Hookean FEM of the
    /// same moduli (the load is still the Mooney-Rivlin search's).
    #[arg(long)]
    poisson: Option<f64>,
    /// Solve the FEM only on meshes of at most this many nodes (the 40k liver's FEM
    /// takes about 20 minutes here); larger meshes report viscera alone.
    #[arg(long)]
    fem_max_nodes: Option<usize>,
}

#[derive(Args)]
struct AccuracyArgs {
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
    /// Write the points as CSV to this file.
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Write the chart (time per frame against error, log-log, Pareto fronts and the
    /// 1/5/10 % budgets marked) as PNG to this file.
    #[arg(long, value_name = "FILE")]
    png: Option<PathBuf>,
    /// Scenes to sweep (comma separated: beam, cube_creep, liver).
    #[arg(long, value_delimiter = ',', default_value = "beam,cube_creep,liver")]
    scenes: Vec<sweep::SweepScene>,
    /// Beam node count.
    #[arg(long, default_value_t = 650)]
    nodes: usize,
    /// Substep counts to sweep (comma separated).
    #[arg(long, value_delimiter = ',', default_value = "2,4,8,16,32")]
    substeps: Vec<u32>,
    /// Sweep counts to sweep (comma separated).
    #[arg(long, value_delimiter = ',', default_value = "1,2,4,8")]
    iterations: Vec<u32>,
    /// Solver variants to sweep (comma separated: gauss_seidel, jacobi, hybrid).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "gauss_seidel,jacobi,hybrid"
    )]
    solvers: Vec<sweep::Solver>,
    /// Spring modes to sweep (comma separated: explicit, constraint, vbd).
    #[arg(long, value_delimiter = ',', default_value = "explicit,constraint,vbd")]
    spring_modes: Vec<viscera::SpringMode>,
    /// Requested node count of the sweep's and the independence runs' liver.
    #[arg(long, default_value_t = sweep::LIVER_NODES)]
    liver_nodes: usize,
    /// Simulated time of a liver sweep run (s).
    #[arg(long, default_value_t = sweep::LIVER_SECONDS)]
    liver_seconds: f64,
    /// The liver's substep counts (default: --substeps).
    #[arg(long, value_delimiter = ',')]
    liver_substeps: Option<Vec<u32>>,
    /// The liver's sweep counts (default: --iterations).
    #[arg(long, value_delimiter = ',')]
    liver_iterations: Option<Vec<u32>>,
    /// Requested node count of the liver comparison against the FEM (by default the
    /// sweep's liver; `liver` itself defaults to 650, a run of about 100 s).
    #[arg(long, default_value_t = sweep::LIVER_NODES)]
    comparison_nodes: usize,
    /// Skip the liver comparison (the JSON then has no `liver`).
    #[arg(long)]
    no_liver: bool,
    /// Skip the independence runs.
    #[arg(long)]
    no_independence: bool,
    /// Simulated time of an independence run (s).
    #[arg(long, default_value_t = 3.0)]
    independence_seconds: f64,
    /// Substeps per 1/60 s frame of the independence runs that vary the iterations.
    #[arg(long, default_value_t = sweep::IndependenceConfig::default().iteration_substeps)]
    independence_substeps: u32,
    /// One line per point to standard error.
    #[arg(long)]
    verbose: bool,
}

#[derive(Args)]
struct LiverArgs {
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
    /// Requested node count of the procedural liver.
    #[arg(long, default_value_t = Config::default().nodes)]
    nodes: usize,
    /// Total load in newtons (default: searched so that the FEM's largest
    /// displacement is --target of the organ's largest dimension).
    #[arg(long, value_name = "N")]
    force: Option<f64>,
    /// Target FEM largest displacement for the force search, as a fraction of the
    /// organ's largest dimension.
    #[arg(long, default_value_t = Config::default().target_displacement)]
    target: f64,
    /// Only the presets: no stiffness fit.
    #[arg(long)]
    no_fit: bool,
    /// Golden-section evaluations per fitted variant (after the bracket).
    #[arg(long, default_value_t = Config::default().fit_evaluations)]
    fit_evaluations: usize,
    /// Frame cap of one settling run.
    #[arg(long, default_value_t = Config::default().max_frames)]
    max_frames: usize,
    /// Settling threshold on the largest node speed (m/s).
    #[arg(long, default_value_t = Config::default().speed_threshold)]
    speed: f32,
    /// Node damping b0 of every variant (N s/m; the equilibrium does not depend on it).
    #[arg(long, default_value_t = Config::default().node_damping)]
    b0: f32,
    /// Substeps per 60 Hz frame.
    #[arg(long, default_value_t = Config::default().substeps)]
    substeps: u32,
    /// Largest explicit-spring stability ratio (Gershgorin, springs at their linear
    /// slope) before the substeps are raised; 0 never raises them.
    #[arg(long, default_value_t = Config::default().max_stability)]
    max_stability: f32,
    /// Projection sweeps per substep.
    #[arg(long, default_value_t = Config::default().iterations)]
    iterations: u32,
    /// Print one line per settling run to standard error.
    #[arg(long)]
    verbose: bool,
    /// FEM load steps.
    #[arg(long, default_value_t = Config::default().fem_load_steps)]
    load_steps: u32,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Liver(a) => {
            let cfg = Config {
                nodes: a.nodes,
                force: a.force,
                target_displacement: a.target,
                fit: !a.no_fit,
                fit_evaluations: a.fit_evaluations,
                max_frames: a.max_frames,
                speed_threshold: a.speed,
                node_damping: a.b0,
                substeps: a.substeps,
                max_stability: a.max_stability,
                iterations: a.iterations,
                fem_load_steps: a.load_steps,
                verbose: a.verbose,
                ..Config::default()
            };
            match liver_fem::run(&cfg) {
                Ok(report) => {
                    if a.json {
                        println!("{}", report.to_json());
                    } else {
                        print!("{}", report.table());
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("viscera-bench liver: {e}");
                    ExitCode::FAILURE
                }
            }
        }
        Command::Resolution(a) => {
            let mut cfg = viscera_bench::resolution::ResolutionConfig {
                nodes: a.nodes,
                ..Default::default()
            };
            cfg.base.max_frames = a.max_frames;
            cfg.base.substeps = a.substeps;
            cfg.base.iterations = a.iterations;
            cfg.poisson = a.poisson;
            cfg.fem_max_nodes = a.fem_max_nodes.unwrap_or(usize::MAX);
            cfg.mapping = match a.mapping.as_str() {
                "volume-weighted" => viscera::SpringMapping::VolumeWeighted,
                "lloyd" => viscera::SpringMapping::Lloyd,
                other => {
                    eprintln!("viscera-bench resolution: unknown mapping '{other}' (volume-weighted, lloyd)");
                    return ExitCode::FAILURE;
                }
            };
            match viscera_bench::resolution::run(&cfg, a.verbose) {
                Ok(r) => {
                    print!("{}", r.table());
                    if a.json {
                        println!("{}", r.to_json());
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("viscera-bench resolution: {e}");
                    ExitCode::FAILURE
                }
            }
        }
        Command::Chole(a) => match chole(&a) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("viscera-bench chole: {e}");
                ExitCode::FAILURE
            }
        },
        Command::Accuracy(a) => match accuracy(&a) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("viscera-bench accuracy: {e}");
                ExitCode::FAILURE
            }
        },
    }
}

/// An output file, created before the long run so that a bad path fails at once.
struct Output {
    path: PathBuf,
    file: std::fs::File,
}

impl Output {
    fn create(path: &PathBuf) -> Result<Self, String> {
        let file = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(Self {
            path: path.clone(),
            file,
        })
    }

    fn write(mut self, bytes: &[u8]) -> Result<(), String> {
        use std::io::Write;
        self.file
            .write_all(bytes)
            .and_then(|()| self.file.flush())
            .map_err(|e| format!("{}: {e}", self.path.display()))
    }
}

/// `viscera-bench accuracy`: the sweep, the independence runs and the liver
/// comparison, then the outputs.
fn accuracy(a: &AccuracyArgs) -> Result<(), String> {
    let start = Instant::now();
    let cfg = sweep::SweepConfig {
        scenes: a.scenes.clone(),
        beam_nodes: a.nodes,
        substeps: a.substeps.clone(),
        iterations: a.iterations.clone(),
        liver_seconds: a.liver_seconds,
        liver_substeps: a.liver_substeps.clone(),
        liver_iterations: a.liver_iterations.clone(),
        solvers: a.solvers.clone(),
        spring_modes: a.spring_modes.clone(),
        verbose: a.verbose,
        ..sweep::SweepConfig::default()
    };
    cfg.validate()?;
    let ind_cfg = sweep::IndependenceConfig {
        seconds: a.independence_seconds,
        iteration_substeps: a.independence_substeps,
        ..sweep::IndependenceConfig::default()
    };
    if !(a.independence_seconds.is_finite() && a.independence_seconds > 0.0) {
        return Err("--independence-seconds must be finite and > 0".into());
    }
    if a.nodes < 8 {
        return Err(format!("--nodes {}: at least 8 are needed", a.nodes));
    }
    let csv = a.csv.as_ref().map(Output::create).transpose()?;
    let png = a.png.as_ref().map(Output::create).transpose()?;
    let phase = |what: &str, t: Instant| {
        eprintln!(
            "viscera-bench accuracy: {what} in {:.1} s ({:.1} s in all)",
            t.elapsed().as_secs_f64(),
            start.elapsed().as_secs_f64()
        );
    };
    let wants_liver = cfg.scenes.contains(&sweep::SweepScene::Liver) || !a.no_independence;
    let case = if wants_liver {
        let t = Instant::now();
        let c = sweep::LiverCase::new(a.liver_nodes)?;
        phase(
            &format!(
                "liver case ({} nodes, FEM under {:.4} N)",
                c.nodes(),
                c.force_n()
            ),
            t,
        );
        Some(c)
    } else {
        None
    };
    let t = Instant::now();
    let s = sweep::sweep(&cfg, case.as_ref())?;
    phase(&format!("sweep ({} points)", s.points.len()), t);
    let mut ind = Vec::new();
    if !a.no_independence {
        let t = Instant::now();
        ind = sweep::independence(a.nodes, &ind_cfg)?;
        if let Some(c) = &case {
            ind.extend(sweep::liver_independence(c, &ind_cfg)?);
        }
        phase("independence runs", t);
    }
    let liver = if a.no_liver {
        None
    } else {
        let t = Instant::now();
        let r = liver_fem::run(&Config {
            nodes: a.comparison_nodes,
            ..Config::default()
        })?;
        phase("liver comparison", t);
        Some(r)
    };
    if let Some(out) = csv {
        out.write(sweep::csv(&s).as_bytes())?;
    }
    if let Some(out) = png {
        out.write(&viscera_bench::chart::png(&s)?)?;
    }
    if a.json {
        println!("{}", sweep::json(&s, &ind, liver.as_ref(), case.as_ref()));
    } else {
        if let Some(c) = &case {
            println!(
                "liver scene: {} nodes, {} tets, {} surface nodes, largest dimension {:.3} m; load {:.5} N (FEM: {}, largest displacement {:.2} mm, tip sag {:.2} mm)",
                c.nodes(),
                c.tets(),
                c.surface_nodes(),
                c.largest_dimension_m(),
                c.force_n(),
                c.fem().material,
                1e3 * c.fem().max_displacement_m,
                1e3 * c.fem_sag()
            );
        }
        print!("{}", sweep::table(&s));
        print!("{}", sweep::independence_table(&ind));
        if let Some(r) = &liver {
            println!("liver comparison against the FEM (`viscera-bench liver`):");
            print!("{}", r.table());
        }
        println!("accuracy run: {:.1} s", start.elapsed().as_secs_f64());
    }
    Ok(())
}
