//! Line plots of curves as PNG pictures: an experiment's series (creep, relaxation,
//! force against displacement, volume against time) or a run's observables.
//!
//! A [`Figure`] is a stack of panels sharing one x axis; each panel draws one or more
//! labelled lines of `(x, y)` points on linear axes fitted to the data (non-finite
//! points are left out). [`experiment_figure`] turns an
//! [`Experiment`] into one: its first column is the
//! x axis, every further column a panel, one line per series named by its parameters.

use plotters::prelude::*;
use viscera::experiments::{Experiment, Param};

use crate::font::{font, FAMILY};

/// Width of a figure (px).
pub const WIDTH: u32 = 1200;
/// Height of one panel (px).
pub const PANEL_HEIGHT: u32 = 420;

/// One labelled line of a panel.
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    /// Legend text.
    pub label: String,
    /// Points `(x, y)` in the axes' units.
    pub points: Vec<(f64, f64)>,
}

/// One panel: a y quantity against the figure's x.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// y axis label, with its unit.
    pub y_label: String,
    /// The lines drawn.
    pub lines: Vec<Line>,
}

/// A figure: a title, the shared x axis label and the panels, top to bottom.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// Title at the top.
    pub title: String,
    /// x axis label, with its unit.
    pub x_label: String,
    /// Panels, top to bottom.
    pub panels: Vec<Panel>,
}

/// Units of the experiment columns, by name.
fn unit(column: &str) -> &'static str {
    match column {
        "time" | "t" => " (s)",
        "displacement" | "sag" | "deflection" => " (m)",
        "force" => " (N)",
        "volume" => " (m³)",
        _ => "",
    }
}

/// The legend text of a series: its parameters, `name=value` joined by commas.
fn series_label(params: &[(&'static str, Param)], k: usize) -> String {
    if params.is_empty() {
        return format!("series {k}");
    }
    params
        .iter()
        .map(|(n, p)| match p {
            Param::Num(x) => format!("{n}={x:.4}"),
            Param::Bool(b) => format!("{n}={b}"),
            Param::Text(t) => format!("{n}={t}"),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The figure of `ex`: x is each series' first column, one panel per further column
/// (by name, across series), one line per series. `None` if no series has two
/// columns.
#[must_use]
pub fn experiment_figure(ex: &Experiment) -> Option<Figure> {
    let first = ex.series.iter().find(|s| s.columns.len() >= 2)?;
    let x_name = first.columns[0].0;
    let mut names: Vec<&'static str> = Vec::new();
    for s in &ex.series {
        for (n, _) in s.columns.iter().skip(1) {
            if !names.contains(n) {
                names.push(n);
            }
        }
    }
    let panels = names
        .iter()
        .map(|&name| Panel {
            y_label: format!("{name}{}", unit(name)),
            lines: ex
                .series
                .iter()
                .enumerate()
                .filter_map(|(k, s)| {
                    let x = s.columns.first()?.1.as_slice();
                    let y = s.column(name)?;
                    Some(Line {
                        label: series_label(&s.params, k),
                        points: x.iter().copied().zip(y.iter().copied()).collect(),
                    })
                })
                .collect(),
        })
        .collect();
    Some(Figure {
        title: format!("experiment {}", ex.name),
        x_label: format!("{x_name}{}", unit(x_name)),
        panels,
    })
}

/// The range of the finite values of `v`, widened a little (and made non-empty).
fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
            (lo.min(x), hi.max(x))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        0.5 * lo.abs().max(1e-12)
    };
    (lo - pad, hi + pad)
}

/// Colour of line `k`: eight distinguishable colours, then round again (the charts
/// of the bench crate use the same palette).
pub fn colour(k: usize) -> RGBColor {
    const C: [RGBColor; 8] = [
        RGBColor(31, 119, 180),
        RGBColor(230, 110, 0),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(90, 90, 90),
    ];
    C[k % C.len()]
}

/// `fig` as PNG bytes: [`WIDTH`] wide, [`PANEL_HEIGHT`] per panel plus a title band.
///
/// # Errors
/// The figure has no panel, the embedded font does not load, drawing fails, or the
/// PNG encoder fails.
pub fn figure_png(fig: &Figure) -> Result<Vec<u8>, String> {
    if fig.panels.is_empty() {
        return Err("a figure needs at least one panel".into());
    }
    font()?;
    let panels = u32::try_from(fig.panels.len()).map_err(|_| "too many panels")?;
    let height = 60 + PANEL_HEIGHT * panels;
    let mut rgb = vec![0_u8; (WIDTH * height * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (WIDTH, height)).into_drawing_area();
        let err = |e: DrawingAreaErrorKind<_>| format!("plot: {e}");
        root.fill(&WHITE).map_err(err)?;
        let (top, body) = root.split_vertically(60);
        top.titled(&fig.title, (FAMILY, 26)).map_err(err)?;
        let areas = body.split_evenly((fig.panels.len(), 1));
        for (panel, area) in fig.panels.iter().zip(&areas) {
            let points = || panel.lines.iter().flat_map(|l| l.points.iter());
            let (x0, x1) = range(points().map(|p| p.0));
            let (y0, y1) = range(points().map(|p| p.1));
            let mut chart = ChartBuilder::on(area)
                .margin(12)
                .x_label_area_size(44)
                .y_label_area_size(90)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc(&fig.x_label)
                .y_desc(&panel.y_label)
                .label_style((FAMILY, 15))
                .axis_desc_style((FAMILY, 17))
                .draw()
                .map_err(err)?;
            for (k, line) in panel.lines.iter().enumerate() {
                let c = colour(k);
                chart
                    .draw_series(LineSeries::new(
                        line.points
                            .iter()
                            .copied()
                            .filter(|p| p.0.is_finite() && p.1.is_finite()),
                        c.stroke_width(2),
                    ))
                    .map_err(err)?
                    .label(line.label.clone())
                    .legend(move |(x, y)| {
                        PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2))
                    });
            }
            if panel.lines.len() > 1 || panel.lines.iter().any(|l| !l.label.is_empty()) {
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.85))
                    .border_style(RGBColor(150, 150, 150))
                    .label_font((FAMILY, 14))
                    .draw()
                    .map_err(err)?;
            }
        }
        root.present().map_err(err)?;
    }
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, WIDTH, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(|e| format!("png: {e}"))?;
        w.write_image_data(&rgb).map_err(|e| format!("png: {e}"))?;
    }
    Ok(out)
}
