//! `viscera run`: build the scene, an embedded one (with the solver overrides) or a
//! scene file, as a [`ScriptedScene`] and play it on the one run path
//! ([`play`](crate::play)).

use super::*;
use crate::play::{play, Play};
use viscera::scene_file;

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

/// Load and build the scene file at `path` and apply the solver overrides.
fn load_file(path: &Path, solver: &SolverArgs) -> Result<ScriptedScene, String> {
    let mut scene: ScriptedScene = scene_file::load(path)
        .and_then(|f| f.build())
        .map_err(|e| e.to_string())?
        .into();
    let w = scene.world_mut();
    let s = solver.apply(*w.settings());
    w.set_settings(s).map_err(|e| e.to_string())?;
    Ok(scene)
}

/// What `viscera run` was asked for.
pub(crate) struct RunOptions<'a> {
    /// A scene file to run instead of an embedded scene.
    pub(crate) file: Option<&'a Path>,
    pub(crate) scene: SceneName,
    pub(crate) nodes: Option<usize>,
    pub(crate) organ_nodes: (Option<usize>, Option<usize>),
    pub(crate) solver: SolverArgs,
    pub(crate) play: Play<'a>,
}

/// Build the scene and play it. An embedded scene is built inside the pool of
/// `--threads`; a scene file is built first, then played in the pool of `--threads`
/// or, without it, of its `settings.threads`.
pub(crate) fn run(opts: &RunOptions<'_>) -> ExitCode {
    let build = || -> Result<(ScriptedScene, f64), ExitCode> {
        let built = Instant::now();
        let scene = match opts.file {
            Some(path) => load_file(path, &opts.solver),
            None => make_scene(opts.scene, opts.nodes, opts.organ_nodes, &opts.solver)
                .map(ScriptedScene::from),
        }
        .map_err(|e| {
            eprintln!("error: {e}");
            ExitCode::from(2)
        })?;
        Ok((scene, built.elapsed().as_secs_f64()))
    };
    if opts.file.is_some() {
        match build() {
            Ok((scene, build_seconds)) => {
                let threads = opts.solver.threads.or(scene.threads());
                in_pool(threads, move || play(scene, build_seconds, &opts.play))
            }
            Err(code) => code,
        }
    } else {
        in_pool(opts.solver.threads, || match build() {
            Ok((scene, build_seconds)) => play(scene, build_seconds, &opts.play),
            Err(code) => code,
        })
    }
}
