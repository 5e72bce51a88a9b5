//! The seed paper's six experiments meet their acceptance figures. Each figure is
//! recomputed here from the raw series the experiment returns, independently of the
//! experiment's own checks.

use std::collections::HashMap;
use viscera::experiments::{self, interp, Experiment, Param, Series};

fn col<'a>(s: &'a Series, name: &str) -> &'a [f64] {
    s.column(name)
        .unwrap_or_else(|| panic!("series has no column {name}"))
}

fn num(s: &Series, name: &str) -> f64 {
    match s.params.iter().find(|(n, _)| *n == name) {
        Some((_, Param::Num(x))) => *x,
        _ => panic!("series has no numeric param {name}"),
    }
}

fn print(ex: &Experiment) {
    for (k, v) in &ex.summary {
        println!("{} {k} = {v:.6}", ex.name);
    }
    for c in &ex.checks {
        println!(
            "{} [{}] {}: {}",
            ex.name,
            if c.passed { "pass" } else { "FAIL" },
            c.name,
            c.detail
        );
    }
}

/// Secant slope of a curve between `a` and `b` (m), recomputed from the samples.
fn secant(d: &[f64], f: &[f64], a: f64, b: f64) -> f64 {
    (interp(d, f, b) - interp(d, f, a)) / (b - a)
}

#[test]
fn nonlinearity() {
    let ex = experiments::nonlinearity();
    print(&ex);
    let law: Vec<&Series> = ex.series.iter().filter(|s| num(s, "k1") > 0.0).collect();
    let control = ex
        .series
        .iter()
        .find(|s| num(s, "k1") == 0.0)
        .expect("the linear control");
    assert!(law.len() >= 3);
    let mut speeds = Vec::new();
    for s in &law {
        let (d, f) = (col(s, "displacement"), col(s, "force"));
        assert!(
            d.last().copied().unwrap_or(0.0) >= 0.033 - 1e-9,
            "reaches 33 mm"
        );
        assert!(
            f.windows(2).all(|w| w[1] >= w[0] - 1e-9),
            "force grows monotonically"
        );
        speeds.push((num(s, "speed"), *s));
    }
    // The three regimes on the slowest curve, recomputed here; the same figures of
    // the control must fail the first.
    let shape = |s: &Series| {
        let (d, f) = (col(s, "displacement"), col(s, "force"));
        (
            secant(d, f, 0.008, 0.010) / secant(d, f, 0.001, 0.003),
            secant(d, f, 0.031, 0.033) / secant(d, f, 0.029, 0.031),
        )
    };
    speeds.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (start, middle) = shape(speeds[0].1);
    assert!(start > 2.0, "cubic start: slope ratio {start}");
    assert!((middle - 1.0).abs() < 0.15, "near-linear middle: {middle}");
    let (c_start, c_middle) = shape(control);
    assert!(
        c_start < 2.0,
        "the linear control must fail the cubic-start check: {c_start}"
    );
    println!("control: start ratio {c_start:.3}, middle ratio {c_middle:.3}");
    // The experiment's own checks agree, the control's verdict included.
    assert!(ex.passed(), "every check passes");
    let slopes =
        |s: &Series| experiments::nonlinearity_slopes(col(s, "displacement"), col(s, "force"));
    assert!(experiments::cubic_start(&slopes(speeds[0].1)));
    assert!(!experiments::cubic_start(&slopes(control)));
    // The strain limits engage within the stroke, not at its start.
    let active = col(speeds[0].1, "active_strain_limits");
    assert_eq!(active[1], 0.0);
    assert!(active.iter().any(|n| *n > 0.0));
    for w in speeds.windows(2) {
        for at in [0.005, 0.010] {
            let slow = interp(col(w[0].1, "displacement"), col(w[0].1, "force"), at);
            let fast = interp(col(w[1].1, "displacement"), col(w[1].1, "force"), at);
            assert!(
                fast > slow,
                "at {at} m: {} m/s needs {fast} N > {slow} N",
                w[1].0
            );
        }
    }
}

#[test]
fn creep() {
    let ex = experiments::creep();
    print(&ex);
    assert!(ex.series.len() >= 3);
    let mut runs: Vec<(f64, f64, f64)> = Vec::new();
    for s in &ex.series {
        let (t, d) = (col(s, "time"), col(s, "displacement"));
        let end = *t.last().unwrap();
        assert!(end >= 2.0 - 1e-9, "runs at least 2 s");
        let last = *d.last().unwrap();
        let before = interp(t, d, 0.9 * end);
        assert!(last > 0.0, "the load pushes the point down");
        assert!(
            (last - before).abs() < 0.02 * last,
            "settles: {before} -> {last}"
        );
        runs.push((num(s, "b1"), interp(t, d, 0.1), last));
    }
    runs.sort_by(|a, b| a.0.total_cmp(&b.0));
    for w in runs.windows(2) {
        assert!(
            w[1].1 < w[0].1,
            "at 0.1 s, b1 = {} creeps less than b1 = {}",
            w[1].0,
            w[0].0
        );
    }
    let hi = runs.iter().map(|r| r.2).fold(f64::MIN, f64::max);
    let lo = runs.iter().map(|r| r.2).fold(f64::MAX, f64::min);
    assert!(
        (hi - lo) / hi < 0.05,
        "settled displacements agree: {lo}..{hi}"
    );
}

#[test]
fn relaxation() {
    let ex = experiments::relaxation();
    print(&ex);
    assert!(ex.series.len() >= 3);
    let mut halves = Vec::new();
    for s in &ex.series {
        let (t, f) = (col(s, "time"), col(s, "force"));
        let ramp = 0.5;
        assert!(*t.last().unwrap() >= ramp + 2.0 - 1e-6, "holds 2 s");
        // Baseline: the first held frame, after the dashpots' instantaneous unloading.
        let first = t.iter().position(|x| *x > ramp + 1e-3).unwrap();
        let frame = t[1] - t[0];
        assert!((t[first] - ramp - frame).abs() < 1e-6);
        let end = *f.last().unwrap();
        assert!(end < 0.95 * f[first], "decays: {} -> {end}", f[first]);
        // Half-decay time at sub-frame resolution: invert the linear interpolation
        // between the bracketing samples (found here by bisection on `interp`).
        let half = end + 0.5 * (f[first] - end);
        let (mut lo, mut hi) = (t[first], *t.last().unwrap());
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if interp(t, f, mid) > half {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let mine = lo - t[first];
        let (_, theirs) = experiments::half_decay(t, f, ramp);
        assert!(
            (mine - theirs).abs() < 1e-6,
            "half-decay {mine} vs the experiment's {theirs}"
        );
        let b1 = num(s, "b1");
        let reported = ex.figure(&format!("half_decay_time_b1_{b1}")).unwrap();
        assert!((reported - mine).abs() < 1e-6);
        halves.push((b1, mine));
    }
    halves.sort_by(|a, b| a.0.total_cmp(&b.0));
    for w in halves.windows(2) {
        assert!(w[1].1 > w[0].1, "half-time grows with b1: {halves:?}");
    }
    // Sub-frame: not every half-time is a whole number of frames.
    let frame = 1.0 / 60.0;
    assert!(halves
        .iter()
        .any(|h| ((h.1 / frame) - (h.1 / frame).round()).abs() > 0.01));
}

#[test]
fn beam_volume() {
    let ex = experiments::beam_volume();
    print(&ex);
    let s = &ex.series[0];
    let (t, r) = (col(s, "time"), col(s, "volume_ratio"));
    assert!(*t.last().unwrap() >= 1.0 - 1e-6);
    let worst = r.iter().map(|v| (v - 1.0).abs()).fold(0.0, f64::max);
    assert!(worst < 0.01, "volume within 1%: {worst}");
    assert!(
        ex.figure("tip_sag").unwrap() > 0.002,
        "the beam actually sags"
    );
}

#[test]
fn gallbladder_volume() {
    let ex = experiments::gallbladder_volume();
    print(&ex);
    let find = |g: bool| {
        ex.series
            .iter()
            .find(|s| s.params.contains(&("global_volume", Param::Bool(g))))
            .expect("both runs")
    };
    let (with, without) = (find(true), find(false));
    let (t, h, press, floor) = (
        col(with, "time"),
        col(with, "height"),
        col(with, "press_force"),
        col(with, "floor_force"),
    );
    // The press reaches the sac: it carries load and the sac is at least 25 % lower
    // than where it settled before the press moved.
    let contact = press
        .iter()
        .position(|f| *f > 0.0)
        .expect("the press touches");
    let settled = interp(t, h, 0.5);
    let last = t.len() - 1;
    assert!(press[last] > 0.0, "press force at the end {}", press[last]);
    assert!(
        h[last] <= 0.75 * settled,
        "height {} against {settled} settled",
        h[last]
    );
    // The force measurement against an independent reference: at rest, floor minus
    // press carries the weight.
    let weight = ex.figure("weight").unwrap();
    assert!(
        ((floor[last] - press[last]) / weight - 1.0).abs() < 0.02,
        "floor {} - press {} vs weight {weight}",
        floor[last],
        press[last]
    );
    let worst = |s: &Series| {
        col(s, "volume_ratio")
            .iter()
            .skip(contact)
            .map(|v| (v - 1.0).abs())
            .fold(0.0, f64::max)
    };
    let (w, wo) = (worst(with), worst(without));
    assert!(w < 0.03, "within 3% while pressed: {w}");
    assert!(
        wo > 0.03 && wo > w,
        "the constraint is what keeps the volume: {wo} vs {w}"
    );
}

#[test]
fn recovery() {
    let ex = experiments::recovery();
    print(&ex);
    let method = ex
        .series
        .iter()
        .find(|s| {
            s.params
                .contains(&("model", Param::Text("xpbd+msd".into())))
        })
        .expect("method run");
    let (t, e) = (col(method, "time"), col(method, "max_error"));
    assert!(e[0] > 0.5, "starts far from rest (inverted): {}", e[0]);
    let at2 = interp(t, e, 2.0);
    assert!(
        at2 <= 0.01,
        "within 1% of the edge 2 s after release: {at2}"
    );
    assert!(
        ex.figure("xpbd+msd_volume_ratio_when_released").unwrap() < 0.0,
        "released inverted"
    );
    assert!(ex
        .series
        .iter()
        .any(|s| s.params.contains(&("model", Param::Text("msd".into())))));
}

/// The scale of a unit printed in docs/experiments.md's table, to SI.
fn unit_scale(unit: &str) -> Option<f64> {
    Some(match unit {
        "" | "N" | "N/m" | "s" | "m" => 1.0,
        "mm" => 1e-3,
        "%" => 1e-2,
        _ => return None,
    })
}

/// Every row `| experiment | `figure` | value unit |` of docs/experiments.md's tables
/// matches the experiment's summary figure to the precision printed (half a unit in
/// the last digit shown). Every experiment named in a row is run.
#[test]
fn docs_figures_match_the_experiments() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/experiments.md");
    let text = std::fs::read_to_string(path).expect("docs/experiments.md");
    let mut runs: HashMap<String, Experiment> = HashMap::new();
    let mut rows = 0;
    let mut bad = Vec::new();
    for line in text.lines() {
        let cells: Vec<&str> = line
            .trim()
            .trim_matches('|')
            .split('|')
            .map(str::trim)
            .collect();
        if cells.len() < 3 || !experiments::NAMES.contains(&cells[0]) {
            continue;
        }
        let key = cells[1].trim_matches('`');
        let mut parts = cells[2].split_whitespace();
        let value = parts.next().unwrap_or("");
        let unit = parts.next().unwrap_or("");
        let printed: f64 = value
            .parse()
            .unwrap_or_else(|_| panic!("row {line:?}: {value:?} is not a number"));
        let scale = unit_scale(unit).unwrap_or_else(|| panic!("row {line:?}: unit {unit:?}"));
        let decimals = value.split('.').nth(1).map_or(0, str::len);
        let tol = 0.5 * 10f64.powi(-(decimals as i32)) * (1.0 + 1e-9);
        let ex = runs
            .entry(cells[0].to_owned())
            .or_insert_with(|| experiments::run(cells[0]).expect("known experiment"));
        let Some(actual) = ex.figure(key) else {
            bad.push(format!("{}: no figure {key}", cells[0]));
            continue;
        };
        rows += 1;
        let shown = actual / scale;
        if (shown - printed).abs() > tol {
            bad.push(format!(
                "{} {key}: docs {value} {unit}, binary {shown:.prec$} {unit}",
                cells[0],
                prec = decimals + 2
            ));
        }
    }
    println!("{rows} figures compared");
    assert!(rows >= 20, "the table is there: {rows} rows");
    assert!(
        bad.is_empty(),
        "stale figures in docs/experiments.md:\n{}",
        bad.join("\n")
    );
}
