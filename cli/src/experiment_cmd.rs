//! `viscera experiment`: the seed's experiments, their checks, JSON, CSV and plots.

use super::*;

fn param_json(p: &Param) -> Value {
    match p {
        Param::Num(x) => json!(x),
        Param::Bool(b) => json!(b),
        Param::Text(t) => json!(t),
    }
}

fn experiment_json(ex: &Experiment) -> Value {
    let series: Vec<Value> = ex
        .series
        .iter()
        .map(|s| {
            let mut m = Map::new();
            for (k, p) in &s.params {
                m.insert((*k).to_owned(), param_json(p));
            }
            for (k, c) in &s.columns {
                m.insert((*k).to_owned(), json!(c));
            }
            Value::Object(m)
        })
        .collect();
    let mut summary = Map::new();
    for (k, v) in &ex.summary {
        summary.insert(k.clone(), json!(v));
    }
    summary.insert("passed".into(), json!(ex.passed()));
    let checks: Vec<Value> = ex
        .checks
        .iter()
        .map(|c| json!({"name": c.name, "passed": c.passed, "detail": c.detail}))
        .collect();
    json!({"experiment": ex.name, "series": series, "summary": summary, "checks": checks})
}

fn write_csv(ex: &Experiment, path: &std::path::Path) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    for (k, s) in ex.series.iter().enumerate() {
        let params: Vec<String> = s.params.iter().map(|(n, _)| (*n).to_owned()).collect();
        let cols: Vec<String> = s.columns.iter().map(|(n, _)| (*n).to_owned()).collect();
        if k == 0 {
            writeln!(
                f,
                "series,{}",
                params
                    .iter()
                    .chain(&cols)
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(",")
            )?;
        }
        let pvals: Vec<String> = s
            .params
            .iter()
            .map(|(_, p)| match p {
                Param::Num(x) => x.to_string(),
                Param::Bool(b) => b.to_string(),
                Param::Text(t) => t.clone(),
            })
            .collect();
        let n = s.columns.first().map_or(0, |c| c.1.len());
        for i in 0..n {
            let vals: Vec<String> = s.columns.iter().map(|(_, c)| c[i].to_string()).collect();
            writeln!(f, "{k},{},{}", pvals.join(","), vals.join(","))?;
        }
    }
    f.flush()
}

/// `path`, or for a run of every experiment `path` with `-NAME` before its extension.
fn per_experiment(path: &std::path::Path, all: bool, n: &str, ext: &str) -> std::path::PathBuf {
    if all {
        path.with_file_name(format!(
            "{}-{n}.{ext}",
            path.file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("experiment")
        ))
    } else {
        path.to_path_buf()
    }
}

pub(crate) fn experiment(
    name: &str,
    json: bool,
    csv: Option<&std::path::Path>,
    plot: Option<&std::path::Path>,
) -> ExitCode {
    let names: Vec<&str> = if name == "all" {
        experiments::NAMES.to_vec()
    } else if experiments::NAMES.contains(&name) {
        vec![name]
    } else {
        eprintln!(
            "error: unknown experiment '{name}'; known: {}, all",
            experiments::NAMES.join(", ")
        );
        return ExitCode::from(2);
    };
    let mut ok = true;
    for n in names {
        let Some(ex) = experiments::run(n) else {
            continue;
        };
        ok &= ex.passed();
        if let Some(path) = csv {
            let path = per_experiment(path, name == "all", n, "csv");
            if let Err(e) = write_csv(&ex, &path) {
                eprintln!("error: cannot write {}: {e}", path.display());
                return ExitCode::from(2);
            }
        }
        if let Some(path) = plot {
            let path = per_experiment(path, name == "all", n, "png");
            let png = viscera_lab::plot::experiment_figure(&ex)
                .ok_or_else(|| format!("experiment {n} has no curve to plot"))
                .and_then(|fig| viscera_lab::plot::figure_png(&fig));
            let written = png.and_then(|bytes| {
                std::fs::write(&path, bytes)
                    .map_err(|e| format!("cannot write {}: {e}", path.display()))
            });
            if let Err(e) = written {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        }
        if json {
            println!("{}", experiment_json(&ex));
        } else {
            println!("experiment {}", ex.name);
            for c in &ex.checks {
                println!(
                    "  [{}] {}: {}",
                    if c.passed { "pass" } else { "FAIL" },
                    c.name,
                    c.detail
                );
            }
            for (k, v) in &ex.summary {
                println!("  {k} = {v:.6}");
            }
        }
    }
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
