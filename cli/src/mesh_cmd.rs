//! `viscera mesh info` and `viscera mesh tetrahedralize`.

use serde_json::{json, Value};
use std::path::Path;
use std::process::ExitCode;
use viscera::geometry::tetrahedralize::{tetrahedralize, QualityReport, TetrahedralizeOptions};
use viscera::io::{load_mesh, save_mesh, ImportOptions, MeshInfo};

/// The import options of a `--scale` (checked) and `--flip-inside-out`.
fn options(scale: f32, flip_inside_out: bool) -> Result<ImportOptions, String> {
    if scale.is_finite() && scale > 0.0 {
        Ok(ImportOptions {
            scale,
            flip_inside_out,
        })
    } else {
        Err(format!("--scale must be finite and > 0, got {scale}"))
    }
}

fn info_json(path: &Path, i: &MeshInfo) -> Value {
    json!({
        "file": path.display().to_string(),
        "nodes": i.nodes,
        "tets": i.tets,
        "triangles": i.triangles,
        "skipped": i.skipped.iter().map(|(n, c)| json!({"type": n, "count": c})).collect::<Vec<_>>(),
        "bounds": i.bounds.map(|(lo, hi)| json!({"min": lo.to_array(), "max": hi.to_array()})),
        "volume": i.volume,
        "surface_area": i.surface_area,
        "closed": i.closed,
        "inside_out": i.inside_out,
        "inverted": i.inverted,
        "unused_nodes": i.unused_nodes,
    })
}

/// `viscera mesh info FILE [--json] [--scale S] [--flip-inside-out]`.
pub fn info(path: &Path, json: bool, scale: f32, flip_inside_out: bool) -> ExitCode {
    let mesh = match options(scale, flip_inside_out)
        .and_then(|o| load_mesh(path, &o).map_err(|e| e.to_string()))
    {
        Ok(m) => m,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let i = MeshInfo::of(&mesh);
    if json {
        println!("{}", info_json(path, &i));
    } else {
        println!("{}", path.display());
        println!("{i}");
    }
    ExitCode::SUCCESS
}

fn quality_json(q: &QualityReport) -> Value {
    json!({
        "nodes": q.nodes,
        "tets": q.tets,
        "surface_nodes": q.surface_nodes,
        "min_dihedral_deg": q.min_dihedral_deg,
        "max_dihedral_deg": q.max_dihedral_deg,
        "min_volume": q.min_volume,
        "min_radius_ratio": q.min_radius_ratio,
        "mean_radius_ratio": q.mean_radius_ratio,
        "inverted": q.inverted,
        "volume": q.volume,
        "surface_volume": q.surface_volume,
        "volume_error": q.volume_error(),
        "max_boundary_distance": q.max_boundary_distance,
        "spacing": q.spacing,
        "surface_flipped": q.surface_flipped,
    })
}

/// Options of `viscera mesh tetrahedralize`.
pub struct TetArgs<'a> {
    /// Input surface (or tet mesh, whose boundary is used).
    pub input: &'a Path,
    /// Output tet mesh (format by extension).
    pub output: &'a Path,
    /// Target node count.
    pub nodes: usize,
    /// Lattice spacing (m), overriding `nodes`.
    pub spacing: Option<f32>,
    /// Input unit to metres.
    pub scale: f32,
    /// Turn an inside-out input the right way round (`--flip-inside-out`).
    pub flip_inside_out: bool,
    /// Print JSON.
    pub json: bool,
}

/// `viscera mesh tetrahedralize IN OUT [--nodes N] [--spacing H] [--scale S] [--json]`.
pub fn tetrahedralize_cmd(a: &TetArgs<'_>) -> ExitCode {
    let mesh = match options(a.scale, a.flip_inside_out)
        .and_then(|o| load_mesh(a.input, &o).map_err(|e| e.to_string()))
    {
        Ok(m) => m,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let surface = mesh.surface();
    let opts = TetrahedralizeOptions {
        target_nodes: a.nodes,
        spacing: a.spacing,
        ..TetrahedralizeOptions::default()
    };
    let result = match tetrahedralize(&surface, &opts) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {}: {e}", a.input.display());
            return ExitCode::from(2);
        }
    };
    let boundary = viscera::geometry::TriMesh {
        positions: result.mesh.positions.clone(),
        triangles: result.mesh.boundary_triangles(),
    };
    if let Err(e) = save_mesh(a.output, Some(&result.mesh), &boundary) {
        eprintln!("error: cannot write {}: {e}", a.output.display());
        return ExitCode::from(2);
    }
    if a.json {
        let mut v = quality_json(&result.quality);
        v["input"] = json!(a.input.display().to_string());
        v["output"] = json!(a.output.display().to_string());
        println!("{v}");
    } else {
        println!("{} -> {}", a.input.display(), a.output.display());
        println!("{}", result.quality);
    }
    ExitCode::SUCCESS
}
