//! Output: files and pictures of a world's state.
//!
//! - [`vtk`]: VTK legacy ASCII PolyData surfaces with point fields, for ParaView
//!   ([`write_vtk_polydata`], and [`write_world_surfaces`] for one file per body of a
//!   frame).
//! - [`render`]: a small software rasterizer (flat Lambert shading, z-buffer,
//!   perspective camera) and PNG images ([`render_world`], [`tile`],
//!   [`Image::save_png`]).

pub mod render;
pub mod vtk;

pub use render::{
    draw_mesh, draw_spheres, fit_camera, render_world, render_world_from, tile, world_camera,
    Camera, Image,
};
pub use vtk::{write_vtk_polydata, write_world_surfaces};
