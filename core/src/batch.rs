//! Many independent scenes stepped together, in parallel (robot learning, parameter
//! sweeps).
//!
//! Each world is stepped exactly as [`World::step`] steps it alone, on one thread of
//! the current [rayon] pool (the global pool, or the one a caller runs this inside with
//! `ThreadPool::install`); the worlds share nothing, so the results are bit-identical
//! to stepping them one by one, whatever the thread count and the order the threads
//! take them in. The work is split over the worlds, not inside them: it pays when there
//! are at least as many worlds as threads.
//!
//! `step_scenes` (scenes driven by their scripts: the embedded scenes and scene files,
//! as `scripted::ScriptedScene`s) needs the `scenes` and `scene-file` features (or
//! `tooling`); the rest is the engine's. The example builds its worlds from an
//! embedded scene, so it runs with the `scenes` feature:
//!
//! ```
//! # #[cfg(feature = "scenes")]
//! # {
//! use viscera::batch;
//! use viscera::scenes::{build_scene, SceneName};
//!
//! let beam = build_scene(SceneName::Beam, Some(200)).expect("valid scene");
//! let mut worlds: Vec<_> = (0..4).map(|_| beam.world().clone()).collect();
//! batch::step_all(&mut worlds);
//! assert!(worlds.iter().all(|w| w.frame() == 1));
//! # }
//! ```

#[cfg(all(feature = "scenes", feature = "scene-file"))]
use crate::scripted::ScriptedScene;
use crate::World;
use rayon::prelude::*;

/// Step every world one frame, in parallel.
pub fn step_all(worlds: &mut [World]) {
    worlds.par_iter_mut().for_each(World::step);
}

/// Step every world one frame, in parallel, after `drive(i, world)` has set world `i`'s
/// inputs for that frame (tool poses, kinematic targets, forces; the frame ends at
/// `world.time() + world.settings().frame_dt` s). `drive` runs on the thread that then
/// steps the world.
pub fn step_all_with<F>(worlds: &mut [World], drive: F)
where
    F: Fn(usize, &mut World) + Sync,
{
    worlds.par_iter_mut().enumerate().for_each(|(i, w)| {
        drive(i, w);
        w.step();
    });
}

/// Advance every scene one frame ([`ScriptedScene::advance`]: drive, then step), in
/// parallel.
///
/// Needs the `scenes` and `scene-file` features (or `tooling`).
#[cfg(all(feature = "scenes", feature = "scene-file"))]
pub fn step_scenes(scenes: &mut [ScriptedScene]) {
    scenes.par_iter_mut().for_each(ScriptedScene::advance);
}
