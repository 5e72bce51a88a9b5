//! Writing meshes: VTK legacy, Gmsh 2.2, TetGen, OBJ and STL.
//!
//! Every writer checks its mesh before writing anything: an element index out of
//! range or a non-finite position is refused with [`io::ErrorKind::InvalidInput`]
//! (the readers would refuse the file). Numbers are written as the shortest decimal
//! that reads back to the same `f32` (plain between 1e-4 and 1e7, with an exponent
//! outside), so reading a written file at scale 1 gives the positions bit for bit.
//! Node numbers start at 1 in Gmsh, TetGen and OBJ files and at 0 in VTK; STL has
//! none.

use super::MeshFormat;
use crate::geometry::{TetMesh, TriMesh};
use glam::{DVec3, Vec3};
use std::ffi::OsString;
use std::fmt;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// An `f32` as the shortest decimal that reads back to it.
struct Num(f32);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        if x == 0.0 {
            f.write_str("0")
        } else if (1e-4..1e7).contains(&x.abs()) {
            write!(f, "{x}")
        } else {
            write!(f, "{x:e}")
        }
    }
}

/// A point as three numbers.
struct Point(Vec3);

impl fmt::Display for Point {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {} {}", Num(self.0.x), Num(self.0.y), Num(self.0.z))
    }
}

pub(super) fn invalid(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg)
}

/// Checks that every position is finite and every index of `elements` is in range.
pub(super) fn check<const N: usize>(
    positions: &[Vec3],
    elements: &[[u32; N]],
    kind: &str,
) -> io::Result<()> {
    if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
        return Err(invalid(format!("node {i} has a non-finite position")));
    }
    let n = positions.len();
    for (e, el) in elements.iter().enumerate() {
        if let Some(&i) = el.iter().find(|&&i| i as usize >= n) {
            return Err(invalid(format!(
                "{kind} {e} refers to node {i}, but there are {n} nodes"
            )));
        }
    }
    Ok(())
}

/// Writes a tet mesh as a VTK legacy ASCII unstructured grid (`POINTS`, `CELLS`,
/// `CELL_TYPES` 10), which ParaView opens.
///
/// # Errors
/// An index out of range or a non-finite position ([`io::ErrorKind::InvalidInput`],
/// before anything is written), or any error of `w`.
pub fn write_vtk_unstructured<W: Write>(w: &mut W, mesh: &TetMesh) -> io::Result<()> {
    check(&mesh.positions, &mesh.tets, "tet")?;
    let n = mesh.tets.len();
    writeln!(w, "# vtk DataFile Version 3.0")?;
    writeln!(w, "viscera tet mesh")?;
    writeln!(w, "ASCII")?;
    writeln!(w, "DATASET UNSTRUCTURED_GRID")?;
    writeln!(w, "POINTS {} float", mesh.positions.len())?;
    for &p in &mesh.positions {
        writeln!(w, "{}", Point(p))?;
    }
    writeln!(w, "CELLS {n} {}", 5 * n)?;
    for [a, b, c, d] in &mesh.tets {
        writeln!(w, "4 {a} {b} {c} {d}")?;
    }
    writeln!(w, "CELL_TYPES {n}")?;
    for _ in 0..n {
        writeln!(w, "10")?;
    }
    Ok(())
}

/// Writes a triangle surface as VTK legacy ASCII polydata.
fn write_vtk_polydata<W: Write>(w: &mut W, mesh: &TriMesh) -> io::Result<()> {
    check(&mesh.positions, &mesh.triangles, "triangle")?;
    let n = mesh.triangles.len();
    writeln!(w, "# vtk DataFile Version 3.0")?;
    writeln!(w, "viscera surface")?;
    writeln!(w, "ASCII")?;
    writeln!(w, "DATASET POLYDATA")?;
    writeln!(w, "POINTS {} float", mesh.positions.len())?;
    for &p in &mesh.positions {
        writeln!(w, "{}", Point(p))?;
    }
    writeln!(w, "POLYGONS {n} {}", 4 * n)?;
    for [a, b, c] in &mesh.triangles {
        writeln!(w, "3 {a} {b} {c}")?;
    }
    Ok(())
}

/// Writes a tet mesh, and optionally surface triangles indexing the same positions,
/// as a Gmsh 2.2 ASCII `.msh` file: nodes numbered from 1, triangles (type 2, physical
/// and elementary tag 1) then tets (type 4, tags 2), elements numbered from 1.
///
/// # Errors
/// An index out of range or a non-finite position ([`io::ErrorKind::InvalidInput`],
/// before anything is written), or any error of `w`.
pub fn write_gmsh22<W: Write>(
    w: &mut W,
    mesh: &TetMesh,
    surface: Option<&[[u32; 3]]>,
) -> io::Result<()> {
    let tris = surface.unwrap_or_default();
    check(&mesh.positions, &mesh.tets, "tet")?;
    check(&mesh.positions, tris, "triangle")?;
    writeln!(w, "$MeshFormat\n2.2 0 8\n$EndMeshFormat")?;
    writeln!(w, "$Nodes\n{}", mesh.positions.len())?;
    for (i, &p) in mesh.positions.iter().enumerate() {
        writeln!(w, "{} {}", i + 1, Point(p))?;
    }
    writeln!(w, "$EndNodes")?;
    writeln!(w, "$Elements\n{}", tris.len() + mesh.tets.len())?;
    let mut id = 0usize;
    for t in tris {
        id += 1;
        let [a, b, c] = t.map(|i| u64::from(i) + 1);
        writeln!(w, "{id} 2 2 1 1 {a} {b} {c}")?;
    }
    for t in &mesh.tets {
        id += 1;
        let [a, b, c, d] = t.map(|i| u64::from(i) + 1);
        writeln!(w, "{id} 4 2 2 2 {a} {b} {c} {d}")?;
    }
    writeln!(w, "$EndElements")?;
    Ok(())
}

/// `base` with `ext` appended (`liver.1` → `liver.1.node`).
fn with_suffix(base: &Path, ext: &str) -> PathBuf {
    let mut s = OsString::from(base.as_os_str());
    s.push(ext);
    PathBuf::from(s)
}

fn create(path: &Path) -> io::Result<BufWriter<File>> {
    File::create(path)
        .map(BufWriter::new)
        .map_err(|e| io::Error::new(e.kind(), format!("{}: {e}", path.display())))
}

/// Writes the nodes of a TetGen mesh (a `.node` file: header `n 3 0 0`, nodes
/// numbered from 1).
///
/// # Errors
/// A non-finite position ([`io::ErrorKind::InvalidInput`], before anything is
/// written), or any error of `w`.
pub fn write_tetgen_node<W: Write>(w: &mut W, positions: &[Vec3]) -> io::Result<()> {
    check::<0>(positions, &[], "node")?;
    writeln!(w, "# viscera: node x y z")?;
    writeln!(w, "{} 3 0 0", positions.len())?;
    for (i, &p) in positions.iter().enumerate() {
        writeln!(w, "{} {}", i + 1, Point(p))?;
    }
    Ok(())
}

/// Writes the tets of a TetGen mesh (an `.ele` file: header `n 4 0`, tets and
/// their nodes numbered from 1).
///
/// # Errors
/// An index out of range or a non-finite position ([`io::ErrorKind::InvalidInput`],
/// before anything is written), or any error of `w`.
pub fn write_tetgen_ele<W: Write>(w: &mut W, mesh: &TetMesh) -> io::Result<()> {
    check(&mesh.positions, &mesh.tets, "tet")?;
    writeln!(w, "# viscera: tet n1 n2 n3 n4")?;
    writeln!(w, "{} 4 0", mesh.tets.len())?;
    for (i, t) in mesh.tets.iter().enumerate() {
        let [a, b, c, d] = t.map(|i| u64::from(i) + 1);
        writeln!(w, "{} {a} {b} {c} {d}", i + 1)?;
    }
    Ok(())
}

/// Writes triangles as a TetGen `.face` file (header `n 0`, faces and their nodes
/// numbered from 1).
///
/// # Errors
/// An index out of range or a non-finite position ([`io::ErrorKind::InvalidInput`],
/// before anything is written), or any error of `w`.
pub fn write_tetgen_face<W: Write>(w: &mut W, mesh: &TriMesh) -> io::Result<()> {
    check(&mesh.positions, &mesh.triangles, "triangle")?;
    writeln!(w, "# viscera: face n1 n2 n3")?;
    writeln!(w, "{} 0", mesh.triangles.len())?;
    for (i, t) in mesh.triangles.iter().enumerate() {
        let [a, b, c] = t.map(|i| u64::from(i) + 1);
        writeln!(w, "{} {a} {b} {c}", i + 1)?;
    }
    Ok(())
}

/// Writes a tet mesh as TetGen files `BASE.node` and `BASE.ele` (the extensions are
/// appended to `base_path`, so `out/liver.1` gives `out/liver.1.node`), nodes and
/// tets numbered from 1, no attributes or markers ([`write_tetgen_node`],
/// [`write_tetgen_ele`]).
///
/// # Errors
/// An index out of range or a non-finite position ([`io::ErrorKind::InvalidInput`],
/// before any file is created), or an error creating or writing a file.
pub fn write_tetgen(base_path: &Path, mesh: &TetMesh) -> io::Result<()> {
    check(&mesh.positions, &mesh.tets, "tet")?;
    let mut w = create(&with_suffix(base_path, ".node"))?;
    write_tetgen_node(&mut w, &mesh.positions)?;
    w.flush()?;
    let mut w = create(&with_suffix(base_path, ".ele"))?;
    write_tetgen_ele(&mut w, mesh)?;
    w.flush()
}

/// Writes a triangle surface as Wavefront OBJ (`v` and `f` lines, from 1).
///
/// # Errors
/// An index out of range or a non-finite position ([`io::ErrorKind::InvalidInput`],
/// before anything is written), or any error of `w`.
pub fn write_obj<W: Write>(w: &mut W, mesh: &TriMesh) -> io::Result<()> {
    check(&mesh.positions, &mesh.triangles, "triangle")?;
    writeln!(w, "# viscera surface")?;
    for &p in &mesh.positions {
        writeln!(w, "v {}", Point(p))?;
    }
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| u64::from(i) + 1);
        writeln!(w, "f {a} {b} {c}")?;
    }
    Ok(())
}

/// The unit normal of triangle `t` by its winding, or zero if it has no area.
fn normal(mesh: &TriMesh, t: &[u32; 3]) -> Vec3 {
    let [a, b, c] = t.map(|i| {
        mesh.positions
            .get(i as usize)
            .map_or(DVec3::ZERO, |p| p.as_dvec3())
    });
    (b - a).cross(c - a).normalize_or_zero().as_vec3()
}

/// Writes a triangle surface as ASCII STL (`solid viscera`, one `facet` a triangle,
/// its normal from the winding).
///
/// # Errors
/// An index out of range or a non-finite position ([`io::ErrorKind::InvalidInput`],
/// before anything is written), or any error of `w`.
pub fn write_stl_ascii<W: Write>(w: &mut W, mesh: &TriMesh) -> io::Result<()> {
    check(&mesh.positions, &mesh.triangles, "triangle")?;
    writeln!(w, "solid viscera")?;
    for t in &mesh.triangles {
        writeln!(w, "facet normal {}", Point(normal(mesh, t)))?;
        writeln!(w, "outer loop")?;
        for &i in t {
            let p = mesh.positions.get(i as usize).copied().unwrap_or_default();
            writeln!(w, "vertex {}", Point(p))?;
        }
        writeln!(w, "endloop\nendfacet")?;
    }
    writeln!(w, "endsolid viscera")?;
    Ok(())
}

/// Writes a triangle surface as binary STL (little-endian, normals from the winding,
/// attribute 0).
///
/// # Errors
/// An index out of range, a non-finite position or more than `u32::MAX` triangles
/// ([`io::ErrorKind::InvalidInput`], before anything is written), or any error of
/// `w`.
pub fn write_stl_binary<W: Write>(w: &mut W, mesh: &TriMesh) -> io::Result<()> {
    check(&mesh.positions, &mesh.triangles, "triangle")?;
    let n = u32::try_from(mesh.triangles.len())
        .map_err(|_| invalid("too many triangles for binary STL".to_owned()))?;
    let mut header = [b' '; 80];
    let title = b"binary STL written by viscera";
    header.iter_mut().zip(title).for_each(|(h, &c)| *h = c);
    w.write_all(&header)?;
    w.write_all(&n.to_le_bytes())?;
    let mut rec = [0u8; 50];
    for t in &mesh.triangles {
        let mut vals = [normal(mesh, t); 4];
        for (v, &i) in vals.iter_mut().skip(1).zip(t) {
            *v = mesh.positions.get(i as usize).copied().unwrap_or_default();
        }
        for (chunk, x) in rec
            .chunks_exact_mut(4)
            .zip(vals.iter().flat_map(|v| v.to_array()))
        {
            chunk.copy_from_slice(&x.to_le_bytes());
        }
        w.write_all(&rec)?;
    }
    Ok(())
}

/// Writes a mesh to `path` in the format its extension names
/// ([`MeshFormat::from_path`]):
///
/// - `.msh` (Gmsh 2.2): the tets, if given, and the surface triangles;
/// - `.vtk`: the tets as an unstructured grid if given, otherwise the surface as
///   polydata;
/// - `.vtu` (VTK XML, base64 with zlib): the tets if given, otherwise the surface
///   triangles as cells; `.vtp`: the surface as polydata;
/// - `.node`, `.ele` or `.face` (TetGen, `tets` required): `.node` and `.ele` beside
///   `path`, and `.face` with the surface triangles if there are any;
/// - `.obj`, `.stl` (binary): the surface.
///
/// When `tets` is given and a format holds both (`.msh`, TetGen), the surface must
/// index the tets' positions (as [`MeshFile::surface`](super::MeshFile::surface)
/// does).
///
/// # Errors
/// An unknown extension, TetGen without tets, a surface over other positions than
/// the tets', an index out of range or a non-finite position
/// ([`io::ErrorKind::InvalidInput`]), or an error creating or writing the file.
pub fn save_mesh(path: &Path, tets: Option<&TetMesh>, surface: &TriMesh) -> io::Result<()> {
    let format = MeshFormat::from_path(path).ok_or_else(|| {
        invalid(format!(
            "{}: unknown mesh extension (expected .msh, .node, .vtk, .vtu, .vtp, .obj or .stl)",
            path.display()
        ))
    })?;
    let shared = |t: &TetMesh| {
        if surface.triangles.is_empty() || surface.positions == t.positions {
            Ok(())
        } else {
            Err(invalid(
                "the surface must index the tet mesh's positions".to_owned(),
            ))
        }
    };
    if format == MeshFormat::TetGen {
        let t = tets.ok_or_else(|| invalid("a TetGen mesh needs tets".to_owned()))?;
        shared(t)?;
        check(&t.positions, &t.tets, "tet")?;
        check(&t.positions, &surface.triangles, "triangle")?;
        let base = path.with_extension("");
        write_tetgen(&base, t)?;
        if !surface.triangles.is_empty() {
            let mut w = create(&with_suffix(&base, ".face"))?;
            write_tetgen_face(&mut w, surface)?;
            w.flush()?;
        }
        return Ok(());
    }
    if let (MeshFormat::Gmsh, Some(t)) = (format, tets) {
        shared(t)?;
    }
    let mut w = create(path)?;
    match (format, tets) {
        (MeshFormat::Gmsh, Some(t)) => write_gmsh22(&mut w, t, Some(&surface.triangles))?,
        (MeshFormat::Gmsh, None) => write_gmsh22(
            &mut w,
            &TetMesh {
                positions: surface.positions.clone(),
                tets: Vec::new(),
            },
            Some(&surface.triangles),
        )?,
        (MeshFormat::VtkLegacy, Some(t)) => write_vtk_unstructured(&mut w, t)?,
        (MeshFormat::VtkLegacy, None) => write_vtk_polydata(&mut w, surface)?,
        (MeshFormat::Vtu, Some(t)) => {
            super::write_vtu(&mut w, t, super::VtkXmlEncoding::BinaryZlib)?
        }
        (MeshFormat::Vtu, None) => {
            super::vtk_xml::write_vtu_triangles(
                &mut w,
                surface,
                super::VtkXmlEncoding::BinaryZlib,
            )?;
        }
        (MeshFormat::Vtp, _) => {
            super::write_vtp(&mut w, surface, super::VtkXmlEncoding::BinaryZlib)?
        }
        (MeshFormat::Obj, _) => write_obj(&mut w, surface)?,
        (MeshFormat::Stl, _) => write_stl_binary(&mut w, surface)?,
        (MeshFormat::TetGen, _) => {}
    }
    w.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_round_trip() {
        for x in [
            0.1f32, -1.0, 1e-9, 3.4e38, 1e-45, 123456.79, 1e7, 9.999e-5, -0.0,
        ] {
            let s = Num(x).to_string();
            assert_eq!(s.parse::<f32>().unwrap(), x, "{s}");
        }
        assert_eq!(Num(0.5).to_string(), "0.5");
        assert_eq!(Num(1e-9).to_string(), "1e-9");
    }

    #[test]
    fn bad_meshes_are_refused() {
        let mut out = Vec::new();
        let m = TetMesh {
            positions: vec![Vec3::ZERO; 3],
            tets: vec![[0, 1, 2, 3]],
        };
        let e = write_vtk_unstructured(&mut out, &m).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidInput);
        assert!(out.is_empty());
        let s = TriMesh {
            positions: vec![Vec3::NAN],
            triangles: vec![],
        };
        assert!(write_obj(&mut out, &s).is_err());
    }
}
