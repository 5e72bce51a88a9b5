//! `viscera batch`: many independent scenes stepped in parallel.

use super::*;

pub(crate) fn batch(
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
    let mut scenes = vec![ScriptedScene::from(first); count];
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
            "kernels": s.kernels.name(),
            "spring_mode": s.spring_mode.name(),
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
            s.kernels.name(),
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
