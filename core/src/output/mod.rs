//! Output: files and pictures of a world's state.
//!
//! - [`vtk`]: VTK legacy ASCII PolyData surfaces with point fields, for ParaView
//!   ([`write_vtk_polydata`], and [`write_world_surfaces`] for one file per body of a
//!   frame).
//! - [`volume`]: solid bodies as VTK unstructured grids with per-tet fields
//!   ([`write_world_volumes`]) and ParaView `.pvd` time series ([`PvdSeries`]).
//! - [`render`]: a small software rasterizer (flat Lambert shading, z-buffer,
//!   perspective camera) and PNG images ([`render_world`], [`tile`],
//!   [`Image::save_png`]).

pub mod render;
pub mod volume;
pub mod vtk;

pub use render::{
    draw_mesh, draw_spheres, fit_camera, render_world, render_world_from, tile, world_camera,
    Camera, Image,
};
pub use volume::{write_vtk_frame, write_world_volumes, PvdSeries};
pub use vtk::{write_vtk_polydata, write_world_surfaces};

/// A file-name-safe form of a body name, for the outputs' file names: ASCII letters,
/// digits, `-` and `_` kept, every other character `_`, at most 64 characters, and
/// `body` for an empty name.
pub(crate) fn file_stem(name: &str) -> String {
    let s: String = name
        .chars()
        .take(64)
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() {
        "body".to_owned()
    } else {
        s
    }
}
