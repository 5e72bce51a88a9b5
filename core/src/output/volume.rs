//! Solid bodies as VTK legacy ASCII unstructured grids, and ParaView collections
//! (`.pvd`) that make a folder of per-frame files one time series.
//!
//! [`write_world_volumes`] writes each solid body of a world as its tets (cell type
//! 10) with point fields `displacement` (position − rest position, m) and `velocity`
//! (m/s) and the cell field `volume_ratio`, `V / V0` of each tet against its rest
//! shape (1 at rest, below 1 compressed, negative inverted). Numbers are written as
//! the shortest decimal that reads back to the same `f32`; a non-finite value is
//! written as 0.
//!
//! [`PvdSeries`] records, frame by frame, the files written and the simulated time,
//! and writes the `.pvd` XML collection ParaView opens as one animated dataset (one
//! `DataSet` per file, `timestep` in seconds, `part` per body).

use super::file_stem;
use crate::geometry::measure::tet_volume;
use crate::World;
use glam::Vec3;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// `x`, or 0 if it is not finite.
fn finite(x: f32) -> f32 {
    if x.is_finite() {
        x
    } else {
        0.0
    }
}

/// Writes `v` as three numbers on a line.
fn vec_line<W: Write>(w: &mut W, v: Vec3) -> io::Result<()> {
    writeln!(w, "{} {} {}", finite(v.x), finite(v.y), finite(v.z))
}

/// Writes every solid body of `world` to `dir/NAME_volume_FRAME.vtk` (module docs)
/// and returns the paths with each body's index. `dir` is created if missing; bodies
/// without tets are left out. Two bodies whose names clean to the same file name get
/// their index appended.
///
/// # Errors
/// Creating `dir` or a file, or writing, fails; or a body's tet refers to a node
/// outside the body ([`io::ErrorKind::InvalidData`]).
pub fn write_world_volumes(
    dir: &Path,
    frame: usize,
    world: &World,
) -> io::Result<Vec<(usize, PathBuf)>> {
    std::fs::create_dir_all(dir)?;
    let nodes = world.nodes();
    let (x, rest, vel) = (&nodes.positions, &nodes.rest_positions, &nodes.velocities);
    let mut used = std::collections::HashSet::new();
    let mut out = Vec::new();
    for (b, body) in world.bodies().iter().enumerate() {
        if body.tets.is_empty() {
            continue;
        }
        let (start, end) = (body.nodes.start as usize, body.nodes.end as usize);
        let in_body = |i: u32| (start..end).contains(&(i as usize)) && (i as usize) < x.len();
        if let Some(t) = body
            .tets
            .iter()
            .position(|t| !t.iter().all(|&i| in_body(i)))
        {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                format!(
                    "body {b} ({:?}): tet {t} refers to a node outside the body",
                    body.name
                ),
            ));
        }
        let mut name = file_stem(&body.name);
        if !used.insert(name.clone()) {
            name = format!("{name}_{b}");
            used.insert(name.clone());
        }
        let path = dir.join(format!("{name}_volume_{frame:05}.vtk"));
        let mut w = BufWriter::new(File::create(&path)?);
        writeln!(w, "# vtk DataFile Version 3.0")?;
        writeln!(w, "viscera solid {name} frame {frame} t={} s", world.time())?;
        writeln!(w, "ASCII\nDATASET UNSTRUCTURED_GRID")?;
        let n = end - start;
        writeln!(w, "POINTS {n} float")?;
        for p in &x[start..end] {
            vec_line(&mut w, *p)?;
        }
        let t = body.tets.len();
        writeln!(w, "CELLS {t} {}", 5 * t)?;
        for tet in &body.tets {
            let l = tet.map(|i| i as usize - start);
            writeln!(w, "4 {} {} {} {}", l[0], l[1], l[2], l[3])?;
        }
        writeln!(w, "CELL_TYPES {t}")?;
        for _ in 0..t {
            writeln!(w, "10")?;
        }
        writeln!(w, "POINT_DATA {n}")?;
        writeln!(w, "VECTORS displacement float")?;
        for i in start..end {
            vec_line(&mut w, x[i] - rest[i])?;
        }
        writeln!(w, "VECTORS velocity float")?;
        for v in &vel[start..end] {
            vec_line(&mut w, *v)?;
        }
        writeln!(w, "CELL_DATA {t}")?;
        writeln!(w, "SCALARS volume_ratio float 1\nLOOKUP_TABLE default")?;
        for tet in &body.tets {
            let now = tet_volume(tet.map(|i| x[i as usize]));
            let v0 = tet_volume(tet.map(|i| rest[i as usize]));
            writeln!(w, "{}", finite(now / v0))?;
        }
        w.flush()?;
        out.push((b, path));
    }
    Ok(out)
}

/// A ParaView collection being recorded: `(time s, part, file)` per dataset.
#[derive(Clone, Debug, Default)]
pub struct PvdSeries {
    entries: Vec<(f64, usize, PathBuf)>,
}

impl PvdSeries {
    /// An empty series.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Records `file` as part `part` (for example the body index) at time `t` (s).
    pub fn push(&mut self, t: f64, part: usize, file: PathBuf) {
        self.entries.push((t, part, file));
    }

    /// Number of datasets recorded.
    #[must_use]
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether nothing has been recorded.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Writes the collection to `path`. Files inside `path`'s folder are referred to
    /// by their path relative to it (so the folder can be moved); others as given.
    ///
    /// # Errors
    /// Creating or writing the file fails.
    pub fn write(&self, path: &Path) -> io::Result<()> {
        let base = path.parent().unwrap_or(Path::new(""));
        let mut w = BufWriter::new(File::create(path)?);
        writeln!(w, "<?xml version=\"1.0\"?>")?;
        writeln!(
            w,
            "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">"
        )?;
        writeln!(w, "  <Collection>")?;
        for (t, part, file) in &self.entries {
            let rel = file.strip_prefix(base).unwrap_or(file);
            let name = xml_escape(&rel.to_string_lossy());
            let t = if t.is_finite() { *t } else { 0.0 };
            writeln!(
                w,
                "    <DataSet timestep=\"{t}\" group=\"\" part=\"{part}\" file=\"{name}\"/>"
            )?;
        }
        writeln!(w, "  </Collection>\n</VTKFile>")?;
        w.flush()
    }
}

/// `s` with the five XML special characters escaped.
fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// Writes one frame of `world` into `dir` for ParaView: every body's surface
/// ([`write_world_surfaces`](super::write_world_surfaces)) and every solid's tets
/// ([`write_world_volumes`]), recording each file in `series` at the world's time
/// (surfaces as part `b`, volumes as part `bodies + b`). Call
/// [`PvdSeries::write`] with `dir/series.pvd` at the end of the run.
///
/// # Errors
/// As the two writers.
pub fn write_vtk_frame(
    dir: &Path,
    frame: usize,
    world: &World,
    series: &mut PvdSeries,
) -> io::Result<()> {
    let t = world.time();
    for (b, path) in super::write_world_surfaces(dir, frame, world)?
        .into_iter()
        .enumerate()
    {
        series.push(t, b, path);
    }
    let bodies = world.bodies().len();
    for (b, path) in write_world_volumes(dir, frame, world)? {
        series.push(t, bodies + b, path);
    }
    Ok(())
}
