//! The speed-against-error chart of a [`Sweep`], as PNG.
//!
//! Log–log: the error against the scene's converged run on `x` (relative; for the
//! liver the mean surface-node distance over the organ's largest dimension), the
//! wall time per frame in milliseconds on `y`. One colour per scene, one marker shape
//! per spring mode (circle: explicit springs; triangle: springs as constraints) and one
//! fill per solver variant (filled: coloured Gauss–Seidel; hollow: Jacobi; hollow with
//! a cross: the hybrid). Each scene's Pareto front ([`pareto`]) is drawn as a line in
//! its colour, the error budgets ([`BUDGETS`]) as dashed vertical lines.
//!
//! What cannot go on a log axis is not drawn but counted in the chart's footnote:
//! points whose run did not stay finite (infinite error) or whose time is not finite
//! and positive are left out; an error of exactly 0 is drawn at the axis' left edge.
//!
//! The text is set in DejaVu Sans, embedded in the binary ([`viscera_lab::font`],
//! `lab/assets/`, licence beside it), so no system font is needed.

use plotters::coord::Shift;
use plotters::element::{Drawable, PointCollection};
use plotters::prelude::*;
use plotters_backend::{BackendCoord, DrawingErrorKind};
use viscera_lab::font::{font, FAMILY};

use crate::sweep::{pareto, scene_names, Point, Sweep, BUDGETS};

/// Width of the chart (pixels).
pub const WIDTH: u32 = 1400;
/// Height of the chart (pixels).
pub const HEIGHT: u32 = 900;

/// The marker of a point: shape by spring mode, fill by solver (see the
/// [module docs](self)), drawn at one coordinate.
struct Glyph<C> {
    at: C,
    constraint: bool,
    solver: &'static str,
    colour: RGBColor,
}

impl<C> Glyph<C> {
    fn new(at: C, mode: &str, solver: &'static str, colour: RGBColor) -> Self {
        Self {
            at,
            constraint: mode == "constraint",
            solver,
            colour,
        }
    }
}

impl<'a, C> PointCollection<'a, C> for &'a Glyph<C> {
    type Point = &'a C;
    type IntoIter = std::iter::Once<&'a C>;
    fn point_iter(self) -> Self::IntoIter {
        std::iter::once(&self.at)
    }
}

impl<C, DB: DrawingBackend> Drawable<DB> for Glyph<C> {
    fn draw<I: Iterator<Item = BackendCoord>>(
        &self,
        mut pos: I,
        backend: &mut DB,
        _: (u32, u32),
    ) -> Result<(), DrawingErrorKind<DB::ErrorType>> {
        const R: i32 = 5;
        let Some((x, y)) = pos.next() else {
            return Ok(());
        };
        let filled = self.solver == "gauss_seidel";
        let line = self.colour.stroke_width(2);
        if self.constraint {
            let tri = [(x, y - R - 1), (x + R + 1, y + R), (x - R - 1, y + R)];
            if filled {
                backend.fill_polygon(tri, &self.colour.to_rgba())?;
            } else {
                backend.draw_path([tri[0], tri[1], tri[2], tri[0]], &line)?;
            }
        } else {
            backend.draw_circle((x, y), R as u32, &line, filled)?;
        }
        if self.solver == "hybrid" {
            let c = self.colour.stroke_width(1);
            let r = R - 2;
            backend.draw_line((x - r, y - r), (x + r, y + r), &c)?;
            backend.draw_line((x - r, y + r), (x + r, y - r), &c)?;
        }
        Ok(())
    }
}

/// What the chart could draw of the points.
struct Layout {
    /// `(point, x)`: `x` the error, or the left edge for an error of 0.
    shown: Vec<(usize, f64)>,
    /// Left out: error or time not finite (or time not positive).
    skipped: usize,
    /// Drawn at the left edge: error 0.
    clamped: usize,
    x: (f64, f64),
    y: (f64, f64),
}

fn layout(points: &[Point]) -> Layout {
    let ok = |p: &Point| {
        p.error.is_finite() && p.error >= 0.0 && p.ms_per_frame.is_finite() && p.ms_per_frame > 0.0
    };
    let positive = points
        .iter()
        .filter(|p| ok(p) && p.error > 0.0)
        .map(|p| p.error);
    let (emin, emax) = positive.fold((f64::INFINITY, 0.0_f64), |(a, b), e| (a.min(e), b.max(e)));
    // The axis spans the data and the budgets, with some room.
    let (bmin, bmax) = (BUDGETS[0], BUDGETS[BUDGETS.len() - 1]);
    let xlo = emin.min(bmin) / 2.0;
    let xhi = emax.max(bmax) * 2.0;
    let times = points.iter().filter(|p| ok(p)).map(|p| p.ms_per_frame);
    let (tmin, tmax) = times.fold((f64::INFINITY, 0.0_f64), |(a, b), t| (a.min(t), b.max(t)));
    let (ylo, yhi) = if tmin.is_finite() {
        (tmin / 1.5, tmax * 1.5)
    } else {
        (0.1, 10.0)
    };
    let mut out = Layout {
        shown: Vec::new(),
        skipped: 0,
        clamped: 0,
        x: (xlo, xhi),
        y: (ylo, yhi),
    };
    for (k, p) in points.iter().enumerate() {
        if !ok(p) {
            out.skipped += 1;
        } else if p.error == 0.0 {
            out.clamped += 1;
            out.shown.push((k, xlo));
        } else {
            out.shown.push((k, p.error));
        }
    }
    out
}

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

fn draw(root: &Area<'_>, s: &Sweep) -> Result<(), String> {
    root.fill(&WHITE).map_err(err)?;
    let names = scene_names(s);
    let lay = layout(&s.points);
    let (body, foot) = root.split_vertically(HEIGHT - 40);
    let mut chart = ChartBuilder::on(&body)
        .caption(
            "viscera-bench accuracy: wall time per frame against error",
            (FAMILY, 24),
        )
        .margin(16)
        .x_label_area_size(56)
        .y_label_area_size(72)
        .build_cartesian_2d(
            (lay.x.0..lay.x.1).log_scale(),
            (lay.y.0..lay.y.1).log_scale(),
        )
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("error against the converged run (relative; liver: mean surface-node distance / largest dimension)")
        .y_desc("wall time per frame (ms)")
        .x_labels(12)
        .y_labels(16)
        .x_label_formatter(&|v| format!("{v:.0e}"))
        .y_label_formatter(&|v| {
            if *v >= 1.0 {
                format!("{v:.0}")
            } else if *v >= 0.1 {
                format!("{v:.1}")
            } else {
                format!("{v:.2}")
            }
        })
        .label_style((FAMILY, 15))
        .axis_desc_style((FAMILY, 17))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(205, 205, 205))
        .draw().map_err(err)?;

    // The budgets.
    let grey = RGBColor(110, 110, 110);
    for b in BUDGETS {
        chart
            .draw_series(DashedLineSeries::new(
                [(b, lay.y.0), (b, lay.y.1)],
                8,
                6,
                grey.stroke_width(1),
            ))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(Text::new(
                format!("{:.0} %", 100.0 * b),
                (b * 1.06, lay.y.1 / 1.25),
                (FAMILY, 15).into_font().color(&grey),
            )))
            .map_err(err)?;
    }

    // The Pareto fronts, under the markers.
    for (k, &scene) in names.iter().enumerate() {
        let front = pareto(&s.points, scene);
        let colour = viscera_lab::plot::colour(k);
        let line: Vec<(f64, f64)> = front
            .iter()
            .map(|p| (p.error.max(lay.x.0), p.ms_per_frame))
            .collect();
        if line.is_empty() {
            continue;
        }
        chart
            .draw_series(LineSeries::new(line, colour.mix(0.7).stroke_width(2)))
            .map_err(err)?
            .label(format!("{scene}: Pareto front"))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x - 10, y), (x + 10, y)], colour.stroke_width(2))
            });
    }

    // The points, one series per scene × spring mode × solver. (The legend goes to the
    // lower left: faster and more accurate than every front, that corner is empty.)
    let mut groups: Vec<(usize, &'static str, &'static str)> = Vec::new();
    for &(k, _) in &lay.shown {
        let p = &s.points[k];
        let scene = names.iter().position(|&n| n == p.scene).unwrap_or(0);
        let g = (scene, p.spring_mode, p.solver);
        if !groups.contains(&g) {
            groups.push(g);
        }
    }
    for (scene, mode, solver) in groups {
        let colour = viscera_lab::plot::colour(scene);
        let members = lay.shown.iter().filter(|&&(k, _)| {
            let p = &s.points[k];
            p.scene == names[scene] && p.spring_mode == mode && p.solver == solver
        });
        chart
            .draw_series(
                members
                    .map(|&(k, x)| Glyph::new((x, s.points[k].ms_per_frame), mode, solver, colour)),
            )
            .map_err(err)?
            .label(format!("{}, {mode} springs, {solver}", names[scene]))
            .legend(move |c| Glyph::new(c, mode, solver, colour));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerLeft)
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(150, 150, 150))
        .label_font((FAMILY, 14))
        .draw()
        .map_err(err)?;

    let note = format!(
        "dashed: error budgets. Not drawn: {} point(s) whose run did not stay finite or whose time is not finite. Drawn at the left edge: {} point(s) with an error of 0. Times are wall clock, on whatever else the machine ran.",
        lay.skipped, lay.clamped
    );
    foot.draw(&Text::new(
        note,
        (16, 8),
        (FAMILY, 13).into_font().color(&grey),
    ))
    .map_err(err)?;
    Ok(())
}

/// The chart of `s` (see the [module docs](self)) as PNG bytes.
///
/// # Errors
/// The embedded font does not load, drawing fails, or the PNG encoder fails.
pub fn png(s: &Sweep) -> Result<Vec<u8>, String> {
    font()?;
    let mut rgb = vec![0_u8; (WIDTH * HEIGHT * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (WIDTH, HEIGHT)).into_drawing_area();
        draw(&root, s).map_err(|e| format!("chart: {e}"))?;
        root.present().map_err(|e| format!("chart: {e}"))?;
    }
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, WIDTH, HEIGHT);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(|e| format!("png: {e}"))?;
        w.write_image_data(&rgb).map_err(|e| format!("png: {e}"))?;
    }
    Ok(out)
}
