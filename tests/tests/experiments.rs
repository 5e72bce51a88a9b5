//! The seed paper's six experiments meet their acceptance figures. Each figure is
//! recomputed here from the raw series the experiment returns, independently of the
//! experiment's own checks.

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

#[test]
fn nonlinearity() {
    let ex = experiments::nonlinearity();
    print(&ex);
    assert!(ex.series.len() >= 3);
    let mut speeds = Vec::new();
    for s in &ex.series {
        let (d, f) = (col(s, "displacement"), col(s, "force"));
        assert!(
            d.last().copied().unwrap_or(0.0) >= 0.020 - 1e-9,
            "reaches 20 mm"
        );
        assert!(
            f.windows(2).all(|w| w[1] >= w[0] - 1e-9),
            "force grows monotonically"
        );
        let slope = |a: f64, b: f64| (interp(d, f, b) - interp(d, f, a)) / (b - a);
        let (small, mid) = (slope(0.004, 0.005), slope(0.010, 0.015));
        assert!(
            small < mid,
            "convex: slope 4-5 mm {small} < slope 10-15 mm {mid}"
        );
        speeds.push((num(s, "speed"), s));
    }
    speeds.sort_by(|a, b| a.0.total_cmp(&b.0));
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
        let hold_start = interp(t, f, ramp);
        let end = *f.last().unwrap();
        assert!(*t.last().unwrap() >= ramp + 2.0 - 1e-6, "holds 2 s");
        assert!(end < 0.9 * hold_start, "decays: {hold_start} -> {end}");
        // Relaxation after the dashpots' instantaneous unloading: from the first
        // sample of the hold, time to lose half of what is left to lose.
        let first = t.iter().position(|x| *x > ramp + 1e-3).unwrap();
        let half = end + 0.5 * (f[first] - end);
        let k = (first..f.len()).find(|&k| f[k] <= half).unwrap();
        halves.push((num(s, "b1"), t[k] - t[first]));
    }
    halves.sort_by(|a, b| a.0.total_cmp(&b.0));
    for w in halves.windows(2) {
        assert!(w[1].1 > w[0].1, "half-time grows with b1: {halves:?}");
    }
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
    let with = ex
        .series
        .iter()
        .find(|s| s.params.contains(&("global_volume", Param::Bool(true))))
        .expect("run with the global volume");
    let worst = col(with, "volume_ratio")
        .iter()
        .map(|v| (v - 1.0).abs())
        .fold(0.0, f64::max);
    assert!(worst < 0.03, "within 3%: {worst}");
    let without = ex
        .series
        .iter()
        .find(|s| s.params.contains(&("global_volume", Param::Bool(false))))
        .expect("run without it");
    let lost = col(without, "volume_ratio")
        .iter()
        .map(|v| (v - 1.0).abs())
        .fold(0.0, f64::max);
    assert!(
        lost > worst,
        "the constraint is what keeps the volume: {lost} vs {worst}"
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
