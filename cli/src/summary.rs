//! What `viscera run` gathers frame by frame and prints at the end, for the embedded
//! scenes and for scene files alike: milliseconds per frame, per-phase physics and
//! collision time, contacts and tool force, the largest volume error and penetration,
//! the solve's iteration counts; then the summary as text or as one JSON object.

use serde_json::{json, Value};
use viscera::tool::ToolId;
use viscera::World;

/// A reporting phase: name, start and end (s).
pub(crate) struct Span {
    pub(crate) name: String,
    pub(crate) start: f64,
    pub(crate) end: f64,
}

/// The 99th (or any) percentile of sorted samples; NaN for none.
pub(crate) fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let k = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[k.min(sorted.len() - 1)]
}

/// The median of samples (sorts them).
pub(crate) fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    percentile(v, 0.5)
}

/// One phase's samples.
#[derive(Default)]
pub(crate) struct PhaseStats {
    pub(crate) frames: usize,
    pub(crate) physics_ms: Vec<f64>,
    pub(crate) collision_ms: Vec<f64>,
    pub(crate) contacts: f64,
    pub(crate) tool_force: [f64; 3],
}

/// A run's figures, gathered frame by frame.
pub(crate) struct Tally {
    spans: Vec<Span>,
    phases: Vec<PhaseStats>,
    ms: Vec<f64>,
    max_volume_error: f64,
    max_penetration: f32,
    dashpot_iterations: usize,
    /// Substeps the frames took: the most and the sum.
    substeps_max: u32,
    substeps_sum: u64,
    /// Tissue bodies: the first this many of the world's bodies.
    tissue: usize,
    /// The tools whose force is summed.
    tools: Vec<ToolId>,
}

impl Tally {
    /// A tally over `spans` (at least one; the last takes any later frame).
    pub(crate) fn new(spans: Vec<Span>, frames: usize, tissue: usize, tools: Vec<ToolId>) -> Self {
        let phases = spans.iter().map(|_| PhaseStats::default()).collect();
        Self {
            spans,
            phases,
            ms: Vec::with_capacity(frames),
            max_volume_error: 0.0,
            max_penetration: 0.0,
            dashpot_iterations: 0,
            substeps_max: 0,
            substeps_sum: 0,
            tissue,
            tools,
        }
    }

    /// Record the frame that ended at time `t` (s) and took `total_ms` of wall clock;
    /// returns the force (N) on the tools, summed.
    pub(crate) fn frame(&mut self, world: &World, t: f64, total_ms: f64) -> [f64; 3] {
        self.ms.push(total_ms);
        self.dashpot_iterations += world.system().dashpot_iterations();
        self.substeps_max = self.substeps_max.max(world.last_substeps());
        self.substeps_sum += u64::from(world.last_substeps());
        let stats = world.contact_stats();
        self.max_penetration = self.max_penetration.max(stats.max_penetration);
        let half = 0.5 * f64::from(world.settings().frame_dt);
        let k = self
            .spans
            .iter()
            .position(|p| t < p.end + half)
            .unwrap_or(self.spans.len() - 1);
        let ph = &mut self.phases[k];
        let coll = stats.collision_seconds * 1e3;
        ph.frames += 1;
        ph.collision_ms.push(coll);
        ph.physics_ms.push(total_ms - coll);
        ph.contacts += stats.active as f64;
        let mut force = [0.0_f64; 3];
        for &id in &self.tools {
            let (f, _) = world.tool_wrench(id);
            for c in 0..3 {
                force[c] += f64::from(f[c]);
            }
        }
        for (sum, f) in ph.tool_force.iter_mut().zip(force) {
            *sum += f;
        }
        for b in 0..self.tissue {
            self.max_volume_error = self
                .max_volume_error
                .max((world.volume_ratio(b) - 1.0).abs());
        }
        force
    }

    /// The summary's figures: the JSON fields every run reports (`extra` adds or
    /// replaces fields) and the phases.
    pub(crate) fn finish(mut self, world: &World, build_seconds: f64) -> Summary {
        self.ms.sort_by(f64::total_cmp);
        let frames = self.ms.len();
        let has_tools = !self.tools.is_empty();
        let phases: Vec<Value> = self
            .spans
            .iter()
            .zip(&mut self.phases)
            .map(|(p, st)| {
                let n = st.frames.max(1) as f64;
                let mut v = json!({
                    "name": p.name,
                    "frames": st.frames,
                    "physics_ms": median(&mut st.physics_ms),
                    "collision_ms": median(&mut st.collision_ms),
                    "contacts": st.contacts / n,
                });
                if p.start.is_finite() && p.end.is_finite() {
                    v["start"] = json!(p.start);
                    v["end"] = json!(p.end);
                }
                if has_tools {
                    v["tool_force"] = json!([
                        st.tool_force[0] / n,
                        st.tool_force[1] / n,
                        st.tool_force[2] / n
                    ]);
                }
                v
            })
            .collect();
        let sys = world.system();
        let s = world.settings();
        let (n_strain, n_tet, n_surface) = sys.internal_constraint_counts();
        let (median_ms, p99) = (percentile(&self.ms, 0.5), percentile(&self.ms, 0.99));
        let fields = json!({
            "threads": rayon::current_num_threads(),
            "kernels": s.kernels.name(),
            "spring_mode": s.spring_mode.name(),
            "build_seconds": build_seconds,
            "nodes": world.nodes().len(),
            "springs": world.spring_count(),
            "islands": sys.islands.len(),
            "parallel_islands": sys.parallel_islands,
            "constraints": {
                "strain_limit": n_strain,
                "tet_volume": n_tet,
                "surface_volume": n_surface,
                "attachment": sys.attachments.len(),
                "plane": sys.planes.len(),
            },
            "frames": frames,
            "substeps": s.substeps,
            "max_substeps": s.max_substeps,
            "substeps_taken": {
                "max": self.substeps_max,
                "mean": self.substeps_sum as f64 / frames.max(1) as f64,
            },
            "iterations": s.iterations,
            "ms_per_frame": {"median": median_ms, "p99": p99},
            "max_volume_error": self.max_volume_error,
            "phases": phases,
            "max_penetration": self.max_penetration,
            "dashpot_iterations": self.dashpot_iterations as f64 / frames.max(1) as f64,
            "collision_primitives": {
                "spheres": sys.colliders.sphere_nodes.len(),
                "triangles": sys.colliders.triangles.len(),
            },
        });
        Summary {
            fields,
            has_tools,
            build_seconds,
        }
    }
}

/// A finished run's figures.
pub(crate) struct Summary {
    /// The JSON fields every run reports.
    pub(crate) fields: Value,
    has_tools: bool,
    build_seconds: f64,
}

impl Summary {
    /// The JSON object: `head` (the scene's own fields, first) and then the common
    /// fields.
    pub(crate) fn json(&self, head: Value) -> Value {
        let mut v = head;
        if let (Some(obj), Some(common)) = (v.as_object_mut(), self.fields.as_object()) {
            for (k, x) in common {
                obj.insert(k.clone(), x.clone());
            }
        }
        v
    }

    /// Print the lines from the constraint counts to the largest errors (the scene's
    /// heading and node line are the caller's).
    pub(crate) fn print_body(&self, world: &World) {
        let v = &self.fields;
        let sys = world.system();
        let s = world.settings();
        let c = &v["constraints"];
        println!(
            "  constraints  strain limit {}, tet volume {}, surface volume {}, attachment slots {}",
            c["strain_limit"], c["tet_volume"], c["surface_volume"], c["attachment"]
        );
        println!(
            "  collision    {} spheres, {} triangles",
            sys.colliders.sphere_nodes.len(),
            sys.colliders.triangles.len()
        );
        println!(
            "  solver       {} frames of {:.2} ms, {} substeps, {} iterations, {} kernels, {} threads",
            v["frames"],
            1e3 * s.frame_dt,
            s.substeps,
            s.iterations,
            s.kernels.name(),
            v["threads"]
        );
        let taken = &v["substeps_taken"];
        if taken["max"].as_u64().unwrap_or(0) > u64::from(s.substeps) {
            println!(
                "  adaptive     frames split further to stay stable: up to {} substeps, {:.2} on average",
                taken["max"],
                taken["mean"].as_f64().unwrap_or(f64::NAN)
            );
        }
        println!("  build        {:.3} s", self.build_seconds);
        println!(
            "  ms/frame     median {:.3}, p99 {:.3}",
            v["ms_per_frame"]["median"].as_f64().unwrap_or(f64::NAN),
            v["ms_per_frame"]["p99"].as_f64().unwrap_or(f64::NAN)
        );
        for p in v["phases"].as_array().into_iter().flatten() {
            print!(
                "  phase {:6} {:4} frames, physics {:.3} ms, collision {:.3} ms, {:.1} contacts",
                p["name"].as_str().unwrap_or(""),
                p["frames"],
                p["physics_ms"].as_f64().unwrap_or(f64::NAN),
                p["collision_ms"].as_f64().unwrap_or(f64::NAN),
                p["contacts"].as_f64().unwrap_or(f64::NAN),
            );
            if self.has_tools {
                print!(
                    ", tool force [{:.3}, {:.3}, {:.3}] N",
                    p["tool_force"][0].as_f64().unwrap_or(f64::NAN),
                    p["tool_force"][1].as_f64().unwrap_or(f64::NAN),
                    p["tool_force"][2].as_f64().unwrap_or(f64::NAN),
                );
            }
            println!();
        }
        println!(
            "  max volume error {:.3}%, max penetration {:.3} mm",
            100.0 * v["max_volume_error"].as_f64().unwrap_or(f64::NAN),
            1e3 * v["max_penetration"].as_f64().unwrap_or(f64::NAN)
        );
    }
}
