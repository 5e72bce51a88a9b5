//! Mesh import and export: the file formats organ meshes come in.
//!
//! [`load_mesh`] reads a file by its extension into a [`MeshFile`]: node positions
//! (scaled to metres by [`ImportOptions::scale`]), the tetrahedra and triangles it
//! holds (other element types are skipped and counted), and the file's own node ids.
//! Malformed input is refused with a [`MeshError`] that names the file and the line
//! (text formats) or byte offset (binary ones).
//!
//! # Readers
//! Each reader also works on bytes in memory ([`parse_mesh`] picks one by format):
//!
//! | format | reader | subset read |
//! | --- | --- | --- |
//! | Gmsh `.msh` | [`parse_gmsh`] | ASCII versions 1, 2.x and 4.1 ([`gmsh`]) |
//! | TetGen `.node`/`.ele`/`.face` | [`parse_tetgen`] | 4- and 10-node tets ([`tetgen`]) |
//! | VTK legacy `.vtk` | [`parse_vtk`] | unstructured grid and polydata, ASCII and binary, both cell layouts ([`vtk`]) |
//! | VTK XML `.vtu` | [`parse_vtu`] | unstructured grid: ascii, base64 and appended (raw or base64) arrays, zlib or not, several pieces ([`vtk_xml`]) |
//! | VTK XML `.vtp` | [`parse_vtp`] | polydata: polygons and strips as triangles, same encodings ([`vtk_xml`]) |
//! | Wavefront `.obj` | [`parse_obj`] | vertices and faces ([`obj`]) |
//! | STL `.stl` | [`parse_stl`] | ASCII and binary, vertices welded ([`stl`]) |
//!
//! Linear tets and triangles are kept. What happens to the rest:
//!
//! - Gmsh and VTK unstructured grids (legacy and XML): linear hexahedra, wedges
//!   (prisms) and pyramids are split into 6, 3 and 2 tets along diagonals chosen by
//!   the smallest node index, so that neighbouring cells conform and a cell wound
//!   the right way gives positive tets; VTK XML quads become two triangles. Every
//!   other element type (lines, points, second-order elements, ...) is skipped and
//!   counted in [`MeshFile::skipped`] under a name such as `line2`, `quad4`,
//!   `tet10`.
//! - TetGen 10-node tets are read as the linear tet of their four corners (the edge
//!   nodes are left unused).
//! - Polygons with more than three corners (OBJ faces, VTK polydata `POLYGONS`) are
//!   split into a fan of triangles around their first corner.
//! - STL facets that welding leaves without area are skipped (`degenerate_facet`).
//!
//! Every reader is meant to return an error, never panic, on any input; a header's
//! count never makes it reserve more than the rest of the input could hold. The
//! fuzz targets `parse_*` (in `fuzz/`) check that.
//!
//! # Writers and summary
//! [`write`](mod@write) has a writer per format ([`write_vtk_unstructured`], [`write_gmsh22`],
//! [`write_tetgen`], [`write_obj`], [`write_stl_ascii`], [`write_stl_binary`]; the VTK
//! XML [`write_vtu`] and [`write_vtp`] in any [`VtkXmlEncoding`]) and
//! [`save_mesh`], which picks one by extension; what they write reads back exactly.
//! [`MeshInfo::of`] summarises a mesh: counts, bounds, volume, whether the surface is
//! closed, inverted tets, unused nodes.
//!
//! # Example
//!
//! An octahedron with its corners 10 mm from the centre, written in millimetres and
//! read in metres:
//!
//! ```
//! use viscera::io::{parse_obj, ImportOptions, MeshInfo};
//!
//! let obj = b"# octahedron, mm
//! v 10 0 0
//! v -10 0 0
//! v 0 10 0
//! v 0 -10 0
//! v 0 0 10
//! v 0 0 -10
//! f 1 3 5
//! f 1 6 3
//! f 1 5 4
//! f 1 4 6
//! f 2 5 3
//! f 2 3 6
//! f 2 4 5
//! f 2 6 4
//! ";
//! let mesh = parse_obj(obj, &ImportOptions { scale: 0.001, ..Default::default() }).expect("valid OBJ");
//! assert_eq!((mesh.positions.len(), mesh.triangles.len(), mesh.tets.len()), (6, 8, 0));
//! assert!((mesh.positions[0].x - 0.01).abs() < 1e-9); // metres
//!
//! let info = MeshInfo::of(&mesh);
//! assert!(info.closed, "closed and consistently wound");
//! // (4/3) r³ with r = 10 mm; positive: wound outward.
//! assert!((info.volume / (4.0 / 3.0 * 1e-6) - 1.0).abs() < 1e-5, "{}", info.volume);
//! assert_eq!(info.unused_nodes, 0);
//! println!("{info}"); // what `viscera mesh info` prints
//!
//! // Bad input is an error naming the line, never a panic.
//! let err = parse_obj(b"v 0 0 0\nf 1 2 3\n", &ImportOptions::default()).unwrap_err();
//! assert_eq!(err.location, viscera::io::Location::Line(2));
//! ```
//!
//! A surface read this way is a hollow body as it stands
//! ([`SceneBuilder::hollow`](crate::SceneBuilder::hollow) with [`MeshFile::surface`]),
//! or the input of [`tetrahedralize`](crate::geometry::tetrahedralize::tetrahedralize)
//! for a solid; a file with tets gives [`MeshFile::tet_mesh`] for
//! [`SceneBuilder::solid`](crate::SceneBuilder::solid). [`load_mesh`] does the same from
//! a path.

mod build;
pub mod gmsh;
pub mod info;
pub mod obj;
pub mod split;
pub mod stl;
pub mod tetgen;
mod text;
pub mod vtk;
pub mod vtk_xml;
pub mod write;

pub use gmsh::parse_gmsh;
pub use info::MeshInfo;
pub use obj::parse_obj;
pub use stl::parse_stl;
pub use tetgen::{parse_tetgen, TetGenFile};
pub use vtk::parse_vtk;
pub use vtk_xml::{parse_vtp, parse_vtu, write_vtp, write_vtu, VtkXmlEncoding};
pub use write::{
    save_mesh, write_gmsh22, write_obj, write_stl_ascii, write_stl_binary, write_tetgen,
    write_tetgen_ele, write_tetgen_face, write_tetgen_node, write_vtk_unstructured,
};

use crate::geometry::{TetMesh, TriMesh};
use glam::Vec3;
use std::fmt;
use std::path::{Path, PathBuf};

/// A mesh file format [`load_mesh`] reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MeshFormat {
    /// Gmsh `.msh`, ASCII, versions 1, 2.2 and 4.1.
    Gmsh,
    /// TetGen `.node` with `.ele` and `.face` beside it.
    TetGen,
    /// VTK legacy `.vtk`: unstructured grid or polydata, ASCII or binary.
    VtkLegacy,
    /// VTK XML unstructured grid `.vtu`.
    Vtu,
    /// VTK XML polydata `.vtp`.
    Vtp,
    /// Wavefront `.obj` surface.
    Obj,
    /// STL surface, ASCII or binary.
    Stl,
}

impl MeshFormat {
    /// The format a path's extension names (`msh`, `node`/`ele`/`face`, `vtk`, `vtu`,
    /// `vtp`, `obj`, `stl`; case-insensitive), or `None`.
    #[must_use]
    pub fn from_path(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "msh" => Self::Gmsh,
            "node" | "ele" | "face" => Self::TetGen,
            "vtk" => Self::VtkLegacy,
            "vtu" => Self::Vtu,
            "vtp" => Self::Vtp,
            "obj" => Self::Obj,
            "stl" => Self::Stl,
            _ => return None,
        })
    }
}

/// How a file is read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImportOptions {
    /// Factor from the file's length unit to metres (for example `1e-3` for a file in
    /// millimetres). Must be finite and positive.
    pub scale: f32,
    /// Turn an inside-out file the right way round (default false): a closed
    /// triangle surface that encloses a negative volume (wound inward; see
    /// [`MeshInfo::inside_out`]) has every triangle reversed, and every tet with a
    /// negative signed volume has its corners 1 and 2 swapped. Surfaces that are not
    /// closed and consistently wound are left as they are.
    pub flip_inside_out: bool,
}

impl Default for ImportOptions {
    fn default() -> Self {
        Self {
            scale: 1.0,
            flip_inside_out: false,
        }
    }
}

/// What a mesh file holds, with node indices renumbered `0..positions.len()` in file
/// order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshFile {
    /// Node positions, metres (after [`ImportOptions::scale`]).
    pub positions: Vec<Vec3>,
    /// The file's own id of each node, in the same order (ids need not be contiguous).
    pub node_ids: Vec<u64>,
    /// Tetrahedra (linear, 4 nodes), indices into `positions`, as the file orders
    /// their corners.
    pub tets: Vec<[u32; 4]>,
    /// Triangles (linear, 3 nodes), indices into `positions`.
    pub triangles: Vec<[u32; 3]>,
    /// Elements of other types the file held and the reader skipped: (type name,
    /// count), sorted by name.
    pub skipped: Vec<(String, usize)>,
}

impl MeshFile {
    /// The tet mesh, if the file holds tets.
    #[must_use]
    pub fn tet_mesh(&self) -> Option<TetMesh> {
        (!self.tets.is_empty()).then(|| TetMesh {
            positions: self.positions.clone(),
            tets: self.tets.clone(),
        })
    }

    /// The surface: the file's triangles if it holds any, otherwise the boundary of
    /// its tets.
    #[must_use]
    pub fn surface(&self) -> TriMesh {
        let triangles = if self.triangles.is_empty() {
            TetMesh {
                positions: self.positions.clone(),
                tets: self.tets.clone(),
            }
            .boundary_triangles()
        } else {
            self.triangles.clone()
        };
        TriMesh {
            positions: self.positions.clone(),
            triangles,
        }
    }
}

/// Where in a file an error was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Location {
    /// A line of a text file, counted from 1.
    Line(usize),
    /// A byte offset into a binary file, counted from 0.
    Byte(u64),
    /// The file as a whole (a missing section, an empty file).
    File,
}

/// A mesh file that could not be read: which file, where, and what is wrong.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MeshError {
    /// The file, when read from a path.
    pub path: Option<PathBuf>,
    /// Where in it.
    pub location: Location,
    /// What is wrong, in words.
    pub message: String,
}

impl MeshError {
    /// An error at `location` with `message` and no path yet.
    #[must_use]
    pub fn new(location: Location, message: impl Into<String>) -> Self {
        Self {
            path: None,
            location,
            message: message.into(),
        }
    }

    /// The same error, naming `path`.
    #[must_use]
    pub fn in_file(mut self, path: &Path) -> Self {
        self.path = Some(path.to_path_buf());
        self
    }
}

impl fmt::Display for MeshError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(p) = &self.path {
            write!(f, "{}", p.display())?;
        } else {
            write!(f, "<input>")?;
        }
        match self.location {
            Location::Line(l) => write!(f, ":{l}")?,
            Location::Byte(b) => write!(f, ": byte {b}")?,
            Location::File => {}
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for MeshError {}

/// Reads a mesh held in memory, in `format`.
///
/// For [`MeshFormat::TetGen`], `bytes` is the `.node` file alone (use
/// [`parse_tetgen`] to give the `.ele` and `.face` files too).
///
/// # Errors
/// The reader's [`MeshError`] (see [`parse_gmsh`], [`parse_tetgen`], [`parse_vtk`],
/// [`parse_vtu`], [`parse_vtp`], [`parse_obj`], [`parse_stl`]).
pub fn parse_mesh(
    bytes: &[u8],
    format: MeshFormat,
    opts: &ImportOptions,
) -> Result<MeshFile, MeshError> {
    match format {
        MeshFormat::Gmsh => parse_gmsh(bytes, opts),
        MeshFormat::TetGen => parse_tetgen(bytes, None, None, opts),
        MeshFormat::VtkLegacy => parse_vtk(bytes, opts),
        MeshFormat::Vtu => parse_vtu(bytes, opts),
        MeshFormat::Vtp => parse_vtp(bytes, opts),
        MeshFormat::Obj => parse_obj(bytes, opts),
        MeshFormat::Stl => parse_stl(bytes, opts),
    }
}

fn read_file(path: &Path) -> Result<Vec<u8>, MeshError> {
    std::fs::read(path).map_err(|e| {
        MeshError::new(Location::File, format!("cannot read the file: {e}")).in_file(path)
    })
}

/// The TetGen sibling of `path` with extension `ext` (`node`, `ele`, `face`), in
/// the letter case of `path`'s own extension.
fn tetgen_sibling(path: &Path, ext: &str) -> PathBuf {
    let upper = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.chars().all(|c| c.is_ascii_uppercase()));
    if upper {
        path.with_extension(ext.to_ascii_uppercase())
    } else {
        path.with_extension(ext)
    }
}

/// Reads the mesh at `path`, its format chosen by the extension ([`MeshFormat::from_path`]).
///
/// A TetGen mesh may be named by any of its files (`x.node`, `x.ele`, `x.face`): the
/// `.node` file beside it is read (it must exist), and the `.ele` and `.face` files
/// when they exist. An error then names the file it is in.
///
/// # Errors
/// A [`MeshError`] naming the file and the line or byte where it is malformed, or
/// that the file cannot be read or its extension names no format.
pub fn load_mesh(path: &Path, opts: &ImportOptions) -> Result<MeshFile, MeshError> {
    let Some(format) = MeshFormat::from_path(path) else {
        return Err(MeshError::new(
            Location::File,
            "unknown mesh extension (expected .msh, .node, .ele, .face, .vtk, .vtu, .vtp, .obj or .stl)",
        )
        .in_file(path));
    };
    if format == MeshFormat::TetGen {
        let node_path = tetgen_sibling(path, "node");
        let ele_path = tetgen_sibling(path, "ele");
        let face_path = tetgen_sibling(path, "face");
        let node = read_file(&node_path)?;
        let optional = |p: &Path| -> Result<Option<Vec<u8>>, MeshError> {
            if p.is_file() {
                read_file(p).map(Some)
            } else {
                Ok(None)
            }
        };
        let ele = optional(&ele_path)?;
        let face = optional(&face_path)?;
        return tetgen::parse_parts(&node, ele.as_deref(), face.as_deref(), opts).map_err(
            |(file, e)| {
                e.in_file(match file {
                    TetGenFile::Node => &node_path,
                    TetGenFile::Ele => &ele_path,
                    TetGenFile::Face => &face_path,
                })
            },
        );
    }
    let bytes = read_file(path)?;
    parse_mesh(&bytes, format, opts).map_err(|e| e.in_file(path))
}
