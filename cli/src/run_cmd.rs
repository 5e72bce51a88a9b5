//! `viscera run` on an embedded scene: building it with the solver overrides, stepping it, and its summary.

use super::*;

/// Build the scene `run` and `batch` step and apply the solver overrides.
pub(crate) fn make_scene(
    name: SceneName,
    nodes: Option<usize>,
    (liver_nodes, gallbladder_nodes): (Option<usize>, Option<usize>),
    solver: &SolverArgs,
) -> Result<EmbeddedScene, String> {
    let organs = liver_nodes.is_some() || gallbladder_nodes.is_some();
    let mut scene = if name == SceneName::Cholecystectomy && nodes.is_none() {
        let l = liver_nodes.unwrap_or(LIVER_NODES);
        let g = gallbladder_nodes.unwrap_or(GALLBLADDER_NODES);
        EmbeddedScene::Cholecystectomy(
            DefaultScene::try_with_resolution(l, g).map_err(|e| e.to_string())?,
        )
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
pub(crate) struct RunOptions<'a> {
    pub(crate) json: bool,
    pub(crate) scene: SceneName,
    pub(crate) nodes: Option<usize>,
    pub(crate) frames: Option<usize>,
    pub(crate) vtk: Option<&'a Path>,
    pub(crate) png: Option<&'a Path>,
    pub(crate) organ_nodes: (Option<usize>, Option<usize>),
    pub(crate) solver: SolverArgs,
}

/// The one phase of the scenes without a script.
const ALL: [Phase; 1] = [Phase {
    name: "all",
    start: 0.0,
    end: f64::INFINITY,
}];

fn scene_line(scene: &EmbeddedScene) -> String {
    match scene {
        EmbeddedScene::Cholecystectomy(_) => "viscera default scene: laparoscopic cholecystectomy (liver, gallbladder, membrane, grasper)".to_owned(),
        EmbeddedScene::Liver(s) => format!(
            "viscera scene liver: liver-like solid pinned at its ligaments, under gravity, its left lobe pulled by {:.1} N (ramped over {} s) on a patch of {} nodes",
            viscera::scenes::liver::PULL.length(),
            viscera::scenes::liver::RAMP,
            s.patch.len()
        ),
        EmbeddedScene::Beam(s) => format!(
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

pub(crate) fn run(opts: &RunOptions<'_>) -> ExitCode {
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
    let scripted = matches!(scene, EmbeddedScene::Cholecystectomy(_));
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
        if let EmbeddedScene::Cholecystectomy(c) = &scene {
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
