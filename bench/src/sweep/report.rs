//! Reports: the Pareto front, the fastest setting within each error budget, CSV and JSON.

use super::*;

/// The error budgets the report names the fastest setting for.
pub const BUDGETS: [f64; 3] = [0.01, 0.05, 0.1];

/// The scenes of a sweep, in its order.
#[must_use]
pub fn scene_names(s: &Sweep) -> Vec<&'static str> {
    s.references.iter().map(|r| r.scene).collect()
}

/// The sweep as CSV: a header line, then one line per point (`fem_error` empty
/// outside the liver; `inf` for runs that did not stay finite).
#[must_use]
pub fn csv(s: &Sweep) -> String {
    let mut out = String::from(
        "scene,substeps,iterations,solver,spring_mode,ms_per_frame,error,fem_error,value,finite,pareto\n",
    );
    let fronts: Vec<(&str, Vec<&Point>)> = scene_names(s)
        .into_iter()
        .map(|n| (n, pareto(&s.points, n)))
        .collect();
    for p in &s.points {
        let on = on_front(&fronts, p);
        out.push_str(&format!(
            "{},{},{},{},{},{:.4},{:.6e},{},{:.6e},{},{}\n",
            p.scene,
            p.substeps,
            p.iterations,
            p.solver,
            p.spring_mode,
            p.ms_per_frame,
            p.error,
            p.fem_error.map_or(String::new(), |e| format!("{e:.6e}")),
            p.value,
            p.finite,
            on
        ));
    }
    out
}

fn on_front(fronts: &[(&str, Vec<&Point>)], p: &Point) -> bool {
    fronts
        .iter()
        .filter(|(n, _)| *n == p.scene)
        .any(|(_, f)| f.iter().any(|q| std::ptr::eq(*q, p)))
}

fn setting_label(p: &Point) -> String {
    format!(
        "{} {} {} x {}",
        p.solver, p.spring_mode, p.substeps, p.iterations
    )
}

/// The sweep as a readable table: per scene its reference, every point (the Pareto
/// front marked), and the fastest setting per error budget; then the fastest setting
/// within each budget on all scenes at once.
#[must_use]
pub fn table(s: &Sweep) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    for r in &s.references {
        let _ = write!(
            out,
            "{}: reference ({} x {} explicit) measure {:.6} m at {:.2} ms per frame",
            r.scene, s.reference.substeps, s.reference.iterations, r.value, r.ms_per_frame
        );
        if let Some(e) = r.fem_error {
            let _ = write!(out, ", its error against the FEM {:.3} %", 100.0 * e);
        }
        out.push('\n');
        let liver = r.fem_error.is_some();
        let _ = writeln!(
            out,
            "  solver        spring mode  substeps  iterations  ms/frame     error{}  pareto",
            if liver { "  fem_error" } else { "" }
        );
        let front = pareto(&s.points, r.scene);
        for p in s.points.iter().filter(|p| p.scene == r.scene) {
            let on = front.iter().any(|f| std::ptr::eq(*f, p));
            let _ = writeln!(
                out,
                "  {:<12}  {:<11}  {:>8}  {:>10}  {:>8.3}  {:>8.2e}{}  {}",
                p.solver,
                p.spring_mode,
                p.substeps,
                p.iterations,
                p.ms_per_frame,
                p.error,
                p.fem_error
                    .map_or(String::new(), |e| format!("  {e:>9.2e}")),
                if on { "*" } else { "" }
            );
        }
        for b in BUDGETS {
            match fastest_within(&s.points, r.scene, b) {
                Some(p) => {
                    let _ = writeln!(
                        out,
                        "  fastest within {:>2.0} %: {}, {:.3} ms per frame (error {:.2e})",
                        100.0 * b,
                        setting_label(p),
                        p.ms_per_frame,
                        p.error
                    );
                }
                None => {
                    let _ = writeln!(out, "  fastest within {:>2.0} %: none", 100.0 * b);
                }
            }
        }
    }
    let names = scene_names(s);
    if names.len() > 1 {
        let _ = writeln!(out, "all scenes ({}):", names.join(", "));
        for b in BUDGETS {
            match fastest_overall(&s.points, &names, b) {
                Some(o) => {
                    let _ = writeln!(
                        out,
                        "  fastest within {:>2.0} % on every scene: {}, {:.3} ms per frame summed (largest error {:.2e})",
                        100.0 * b,
                        setting_label(o.per_scene[0]),
                        o.ms_per_frame,
                        o.error
                    );
                }
                None => {
                    let _ = writeln!(
                        out,
                        "  fastest within {:>2.0} % on every scene: none",
                        100.0 * b
                    );
                }
            }
        }
    }
    out
}

/// The independence runs as a readable table, with the spreads.
#[must_use]
pub fn independence_table(ind: &[IndependencePoint]) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    for scene in ["beam", "liver"] {
        let pts: Vec<&IndependencePoint> = ind.iter().filter(|p| p.scene == scene).collect();
        if pts.is_empty() {
            continue;
        }
        let _ = writeln!(
            out,
            "independence, {scene} (settled sag, m; {}):",
            if scene == "beam" {
                "the free end after the run"
            } else {
                "the loaded tip, mean of the last 0.5 s"
            }
        );
        let _ = writeln!(
            out,
            "  model   varied       frame_dt  substeps  substep_dt  iterations       sag"
        );
        for p in pts {
            let _ = writeln!(
                out,
                "  {:<6}  {:<10}  {:>9.4}  {:>8}  {:>10.5}  {:>10}  {:>8.5}{}",
                p.model,
                match p.varied {
                    Varied::Iterations => "iterations",
                    Varied::TimeStep => "time step",
                },
                p.frame_dt,
                p.substeps,
                p.substep_dt(),
                p.iterations,
                p.sag,
                if p.finite { "" } else { " (non-finite)" }
            );
        }
        for model in ["method", "pbd", "xpbd"] {
            for (varied, what) in [
                (Varied::Iterations, "iterations"),
                (Varied::TimeStep, "time steps"),
            ] {
                if let Some(sp) = spread(ind, scene, model, varied) {
                    let _ = writeln!(
                        out,
                        "  {model}: sag across {what} {:.5}..{:.5} m ({:.2} % spread)",
                        sp.lo,
                        sp.hi,
                        100.0 * sp.rel
                    );
                }
            }
        }
    }
    out
}

/// A finite number as JSON, anything else as `null`.
fn num(v: f64) -> serde_json::Value {
    if v.is_finite() {
        serde_json::json!(v)
    } else {
        serde_json::Value::Null
    }
}

/// One point as JSON.
fn point_json(p: &Point, pareto: bool) -> serde_json::Value {
    let mut v = serde_json::json!({
        "scene": p.scene,
        "substeps": p.substeps,
        "iterations": p.iterations,
        "solver": p.solver,
        "spring_mode": p.spring_mode,
        "ms_per_frame": num(p.ms_per_frame),
        "error": num(p.error),
        "value": num(p.value),
        "finite": p.finite,
        "pareto": pareto,
    });
    if let Some(e) = p.fem_error {
        v["fem_error"] = num(e);
    }
    v
}

/// The key of a substep length in the JSON (`"0.0333"` for 1/30 s).
#[must_use]
pub fn dt_key(dt: f64) -> String {
    format!("{dt:.4}")
}

/// `{"iterations": {"5": sag, …}, "dt": {"0.0333": sag, …}}` of one scene and model
/// (`null` for a run that did not stay finite).
fn independence_json(ind: &[IndependencePoint], scene: &str, model: &str) -> serde_json::Value {
    let mut its = serde_json::Map::new();
    let mut dts = serde_json::Map::new();
    for p in ind.iter().filter(|p| p.scene == scene && p.model == model) {
        let sag = if p.finite {
            num(p.sag)
        } else {
            serde_json::Value::Null
        };
        match p.varied {
            Varied::Iterations => its.insert(p.iterations.to_string(), sag),
            Varied::TimeStep => dts.insert(dt_key(p.substep_dt()), sag),
        };
    }
    let sp = |v| spread(ind, scene, model, v).map_or(serde_json::Value::Null, |s| num(s.rel));
    serde_json::json!({
        "iterations": its,
        "dt": dts,
        "spread": { "iterations": sp(Varied::Iterations), "dt": sp(Varied::TimeStep) },
    })
}

/// Everything `viscera-bench accuracy --json` prints (see `docs/accuracy.md`): `liver`
/// (the liver comparison, if it ran), `independence` (`iterations`, `dt`: viscera's
/// beam; `pbd`: classic PBD's beam; `liver`: the same for the liver, with its own
/// `pbd`), `points`, `fastest` (per budget: the setting within it on every scene),
/// `fastest_per_scene`, `pareto` and `references`.
#[must_use]
pub fn json(
    s: &Sweep,
    ind: &[IndependencePoint],
    liver: Option<&liver_fem::Report>,
    case: Option<&LiverCase>,
) -> serde_json::Value {
    let names = scene_names(s);
    let fronts: Vec<(&str, Vec<&Point>)> =
        names.iter().map(|&n| (n, pareto(&s.points, n))).collect();
    let pj = |p: &Point| point_json(p, on_front(&fronts, p));
    let mut fastest = serde_json::Map::new();
    let mut per_scene = serde_json::Map::new();
    for b in BUDGETS {
        let v = fastest_overall(&s.points, &names, b).map_or(serde_json::Value::Null, |o| {
            let p = o.per_scene[0];
            serde_json::json!({
                "scene": names.join("+"),
                "substeps": p.substeps,
                "iterations": p.iterations,
                "solver": p.solver,
                "spring_mode": p.spring_mode,
                "ms_per_frame": num(o.ms_per_frame),
                "error": num(o.error),
                "per_scene": o.per_scene.iter().map(|q| pj(q)).collect::<Vec<_>>(),
            })
        });
        fastest.insert(format!("{b}"), v);
    }
    for &n in &names {
        let mut per = serde_json::Map::new();
        for b in BUDGETS {
            per.insert(
                format!("{b}"),
                fastest_within(&s.points, n, b).map_or(serde_json::Value::Null, pj),
            );
        }
        per_scene.insert(n.to_string(), serde_json::Value::Object(per));
    }
    let mut independence = serde_json::Map::new();
    if ind.iter().any(|p| p.scene == "beam") {
        if let serde_json::Value::Object(m) = independence_json(ind, "beam", "method") {
            independence.extend(m);
        }
        independence.insert("pbd".into(), independence_json(ind, "beam", "pbd"));
    }
    if ind.iter().any(|p| p.scene == "liver") {
        let mut l = independence_json(ind, "liver", "method");
        l["pbd"] = independence_json(ind, "liver", "pbd");
        if ind.iter().any(|p| p.scene == "liver" && p.model == "xpbd") {
            l["xpbd"] = independence_json(ind, "liver", "xpbd");
        }
        independence.insert("liver".into(), l);
    }
    let mut out = serde_json::json!({
        "points": s.points.iter().map(pj).collect::<Vec<_>>(),
        "fastest": fastest,
        "fastest_per_scene": per_scene,
        "pareto": fronts.iter().map(|(n, f)| {
            (n.to_string(), serde_json::json!(f.iter().map(|p| pj(p)).collect::<Vec<_>>()))
        }).collect::<serde_json::Map<_, _>>(),
        "references": s.references.iter().map(|r| {
            let mut v = serde_json::json!({
                "scene": r.scene, "value": num(r.value), "ms_per_frame": num(r.ms_per_frame)
            });
            if let Some(e) = r.fem_error {
                v["fem_error"] = num(e);
            }
            v
        }).collect::<Vec<_>>(),
        "independence": independence,
    });
    if let Some(r) = liver {
        let method = r
            .variants
            .iter()
            .find(|v| v.name == "method" && v.fitted == r.config.fit);
        let q = |name: &str| {
            r.variants
                .iter()
                .find(|v| v.name == name && v.fitted == r.config.fit)
                .map_or(serde_json::Value::Null, |v| num(v.q_m))
        };
        out["liver"] = serde_json::json!({
            "q": { "method": q("method"), "pbd": q("pbd"), "msd": q("msd") },
            "mean_rel": method.map_or(serde_json::Value::Null, |m| num(m.mean_rel)),
            "max_rel": method.map_or(serde_json::Value::Null, |m| num(m.max_rel)),
            "fitted": r.config.fit,
            "ratios": {
                "method_over_pbd": num(r.ratios.method_over_pbd),
                "method_over_msd": num(r.ratios.method_over_msd),
            },
            "report": r.to_json(),
        });
    }
    if let Some(c) = case {
        out["liver_scene"] = serde_json::json!({
            "nodes": c.nodes(),
            "tets": c.tets(),
            "surface_nodes": c.surface_nodes(),
            "largest_dimension_m": c.largest_dimension_m(),
            "force_n": c.force_n(),
            "fem_material": c.fem().material,
            "fem_max_displacement_m": c.fem().max_displacement_m,
            "fem_tip_sag_m": c.fem_sag(),
        });
    }
    out
}
