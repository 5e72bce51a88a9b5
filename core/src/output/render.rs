//! A small software rasterizer: flat-shaded, z-buffered triangle surfaces and
//! shaded sphere discs, seen through a perspective camera, into an RGB image that can
//! be saved as PNG.
//!
//! # Conventions
//! - The camera looks from `eye` toward `target`; `up` picks the roll (it need not be
//!   orthogonal to the view direction; if it is parallel or degenerate, +Z, +Y or +X
//!   is used instead, the first that is not parallel). `fov_y_degrees` is the full
//!   vertical field of view, clamped to 1°..179° (45° if not finite). Pixels are
//!   square, so the horizontal field follows from the image's aspect ratio.
//! - Image rows run top to bottom; pixel `(x, y)` has its centre at `(x + ½, y + ½)`
//!   and is covered by a triangle when that centre is inside it. Centres exactly on
//!   an edge follow the top-left rule, so two triangles sharing an edge never both
//!   cover (or both miss) a pixel.
//! - The depth buffer holds, per pixel, the view depth (distance along the view axis,
//!   in scene units) of what is drawn there; [`Image::depth_buffer`] makes one filled
//!   with `+∞`. Depth is interpolated perspective-correctly (`1/z` is linear on the
//!   screen) and a fragment is kept when strictly nearer than what is stored.
//! - The near plane sits at a thousandth of the eye–target distance in front of the
//!   eye. Triangles are clipped against it (the part in front is drawn); a sphere that
//!   reaches it is skipped.
//! - Shading is Lambert with a headlight (the light sits at the eye): a triangle's
//!   brightness is `a + (1 − a)|n · v|` with `n` its unit normal, `v` the unit
//!   direction from the eye to its centroid and the ambient term `a` =
//!   [`AMBIENT`]. The absolute value makes it two-sided. A sphere's pixel uses the
//!   sphere normal's component toward the viewer the same way.
//! - Nothing here panics on bad input: triangles with an out-of-range index, a
//!   non-finite vertex or no area are skipped, as are spheres with a non-finite centre
//!   or a radius that is not finite and positive; a degenerate camera (eye on the
//!   target, or non-finite) or a depth buffer of the wrong length draws nothing.

use crate::World;
use glam::Vec3;
use std::collections::HashSet;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// Ambient share of the shading: the brightness of a surface seen edge-on.
pub const AMBIENT: f32 = 0.22;

/// Background of [`render_world`] (light grey).
pub const BACKGROUND: [u8; 3] = [236, 237, 240];

/// Direction from the scene toward the camera that [`render_world`] uses: from the
/// front (+y), above and to the +x side, so that in the default scene both lobes of
/// the liver and the gallbladder under its front edge show.
pub const VIEW_FROM: Vec3 = Vec3::new(0.45, 1.0, 0.65);

/// Vertical field of view (degrees) of [`render_world`].
pub const FOV_Y_DEGREES: f32 = 30.0;

/// Colour of the tools (their spheres, and free attachment targets) in
/// [`render_world`].
pub const TOOL_COLOR: [u8; 3] = [150, 155, 165];

/// A perspective camera (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Where the camera is (scene units, m).
    pub eye: Vec3,
    /// The point it looks at; it appears at the image centre.
    pub target: Vec3,
    /// The direction that appears upward in the image.
    pub up: Vec3,
    /// Full vertical field of view (degrees).
    pub fov_y_degrees: f32,
}

/// An 8-bit RGB image, rows top to bottom, 3 bytes a pixel.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    /// Width (pixels).
    pub width: u32,
    /// Height (pixels).
    pub height: u32,
    /// `width × height × 3` bytes, row-major from the top-left pixel.
    pub rgb: Vec<u8>,
}

impl Image {
    /// An image of `width × height` pixels filled with `background`.
    #[must_use]
    pub fn new(width: u32, height: u32, background: [u8; 3]) -> Self {
        let n = width as usize * height as usize;
        let mut rgb = Vec::with_capacity(3 * n);
        for _ in 0..n {
            rgb.extend_from_slice(&background);
        }
        Self { width, height, rgb }
    }

    /// Number of pixels.
    #[must_use]
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// A depth buffer for this image: one `+∞` per pixel.
    #[must_use]
    pub fn depth_buffer(&self) -> Vec<f32> {
        vec![f32::INFINITY; self.pixel_count()]
    }

    /// Whether `rgb` has the length the size says.
    fn is_consistent(&self) -> bool {
        self.rgb.len() == 3 * self.pixel_count()
    }

    /// The colour of pixel `(x, y)`, if it exists.
    #[must_use]
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = 3 * (y as usize * self.width as usize + x as usize);
        self.rgb.get(i..i + 3).map(|p| [p[0], p[1], p[2]])
    }

    /// Set pixel `(x, y)`; nothing happens outside the image.
    pub fn set_pixel(&mut self, x: u32, y: u32, color: [u8; 3]) {
        if x >= self.width || y >= self.height {
            return;
        }
        let i = 3 * (y as usize * self.width as usize + x as usize);
        if let Some(p) = self.rgb.get_mut(i..i + 3) {
            p.copy_from_slice(&color);
        }
    }

    /// Encode as an 8-bit RGB PNG into `w`.
    ///
    /// # Errors
    /// [`io::ErrorKind::InvalidInput`] for an empty image (PNG needs at least one
    /// pixel) or one whose `rgb` length does not match its size; any error of `w`.
    pub fn write_png<W: Write>(&self, w: W) -> io::Result<()> {
        if self.width == 0 || self.height == 0 {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "a PNG needs at least one pixel; the image is {}x{}",
                    self.width, self.height
                ),
            ));
        }
        if !self.is_consistent() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "image of {}x{} pixels holds {} bytes, expected {}",
                    self.width,
                    self.height,
                    self.rgb.len(),
                    3 * self.pixel_count()
                ),
            ));
        }
        let mut enc = png::Encoder::new(w, self.width, self.height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header()?;
        writer.write_image_data(&self.rgb)?;
        writer.finish()?;
        Ok(())
    }

    /// Save as an 8-bit RGB PNG file at `path` (created or replaced).
    ///
    /// # Errors
    /// As [`Image::write_png`], and if the file cannot be created.
    pub fn save_png(&self, path: &Path) -> io::Result<()> {
        let mut out = BufWriter::new(File::create(path)?);
        self.write_png(&mut out)?;
        out.flush()
    }

    /// Copy `other` into this image with its top-left pixel at `(x, y)`; what falls
    /// outside this image is dropped (for tiling frames side by side).
    pub fn blit(&mut self, other: &Image, x: u32, y: u32) {
        if !self.is_consistent() || !other.is_consistent() {
            return;
        }
        let cols = other.width.min(self.width.saturating_sub(x)) as usize;
        let rows = other.height.min(self.height.saturating_sub(y)) as usize;
        for r in 0..rows {
            let src = 3 * r * other.width as usize;
            let dst = 3 * ((y as usize + r) * self.width as usize + x as usize);
            self.rgb[dst..dst + 3 * cols].copy_from_slice(&other.rgb[src..src + 3 * cols]);
        }
    }

    /// This image shrunk by an integer `factor`, each pixel the mean of a
    /// `factor × factor` block (a box filter for supersampling); leftover edge pixels
    /// are dropped.
    fn downsample(&self, factor: u32) -> Image {
        let factor = factor.max(1);
        let (w, h) = (self.width / factor, self.height / factor);
        let mut out = Image::new(w, h, [0; 3]);
        if !self.is_consistent() {
            return out;
        }
        let f = factor as usize;
        let count = (f * f) as u32;
        for y in 0..h as usize {
            for x in 0..w as usize {
                let mut sum = [0u32; 3];
                for dy in 0..f {
                    let row = (y * f + dy) * self.width as usize;
                    for dx in 0..f {
                        let i = 3 * (row + x * f + dx);
                        for (s, v) in sum.iter_mut().zip(&self.rgb[i..i + 3]) {
                            *s += u32::from(*v);
                        }
                    }
                }
                let o = 3 * (y * w as usize + x);
                for (c, s) in out.rgb[o..o + 3].iter_mut().zip(sum) {
                    *c = ((s + count / 2) / count) as u8;
                }
            }
        }
        out
    }
}

/// The camera turned into what projection needs.
struct View {
    eye: Vec3,
    right: Vec3,
    up: Vec3,
    fwd: Vec3,
    /// Pixels per unit of `x/z` (and `y/z`).
    focal: f32,
    cx: f32,
    cy: f32,
    near: f32,
}

/// The orthonormal camera basis `(right, up)` for a unit forward direction, with the
/// fallbacks of the module docs.
fn basis(fwd: Vec3, up: Vec3) -> (Vec3, Vec3) {
    let hint = [up, Vec3::Z, Vec3::Y, Vec3::X]
        .into_iter()
        .filter_map(Vec3::try_normalize)
        .find(|u| fwd.cross(*u).length_squared() > 1e-6)
        .unwrap_or(Vec3::Z);
    let right = fwd.cross(hint).normalize();
    (right, right.cross(fwd))
}

fn sane_fov(fov_y_degrees: f32) -> f32 {
    if fov_y_degrees.is_finite() {
        fov_y_degrees.clamp(1.0, 179.0)
    } else {
        45.0
    }
}

impl View {
    fn new(cam: &Camera, width: u32, height: u32) -> Option<Self> {
        if width == 0 || height == 0 || !cam.eye.is_finite() || !cam.target.is_finite() {
            return None;
        }
        let d = cam.target - cam.eye;
        let dist = d.length();
        if !(dist.is_finite() && dist > 0.0) {
            return None;
        }
        let fwd = d / dist;
        let (right, up) = basis(fwd, cam.up);
        let half = (sane_fov(cam.fov_y_degrees) * 0.5).to_radians();
        Some(Self {
            eye: cam.eye,
            right,
            up,
            fwd,
            focal: 0.5 * height as f32 / half.tan(),
            cx: 0.5 * width as f32,
            cy: 0.5 * height as f32,
            near: dist * 1e-3,
        })
    }

    /// Camera coordinates: x right, y up, z depth along the view axis.
    fn to_cam(&self, p: Vec3) -> Vec3 {
        let q = p - self.eye;
        Vec3::new(q.dot(self.right), q.dot(self.up), q.dot(self.fwd))
    }

    /// Screen position (pixels, y down) and inverse depth of a camera-space point in
    /// front of the near plane.
    fn project(&self, c: Vec3) -> Vec3 {
        let iz = 1.0 / c.z;
        Vec3::new(
            self.cx + self.focal * c.x * iz,
            self.cy - self.focal * c.y * iz,
            iz,
        )
    }
}

/// `color` scaled by a brightness in `[0, 1]`.
fn shade(color: [u8; 3], brightness: f32) -> [u8; 3] {
    let b = brightness.clamp(0.0, 1.0);
    color.map(|c| (f32::from(c) * b).round().clamp(0.0, 255.0) as u8)
}

/// Clip a camera-space triangle to `z ≥ near`: a polygon of 0, 3 or 4 vertices.
fn clip_near(t: [Vec3; 3], near: f32) -> ([Vec3; 4], usize) {
    let mut out = [Vec3::ZERO; 4];
    let mut n = 0;
    for i in 0..3 {
        let (a, b) = (t[i], t[(i + 1) % 3]);
        let (a_in, b_in) = (a.z >= near, b.z >= near);
        if a_in {
            out[n] = a;
            n += 1;
        }
        if a_in != b_in {
            // One end is in front of the plane and one behind, so b.z ≠ a.z.
            let s = (near - a.z) / (b.z - a.z);
            let mut p = a + (b - a) * s;
            p.z = near;
            out[n] = p;
            n += 1;
        }
    }
    (out, n)
}

/// Edge function: twice the signed area of `(a, b, p)` on the screen.
fn edge(a: Vec3, b: Vec3, px: f32, py: f32) -> f32 {
    (b.x - a.x) * (py - a.y) - (b.y - a.y) * (px - a.x)
}

/// Whether edge `a → b` of a positively wound screen triangle is a top or a left
/// edge (pixels exactly on it are covered).
fn top_left(a: Vec3, b: Vec3) -> bool {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    (dy == 0.0 && dx > 0.0) || dy < 0.0
}

/// Pixel range `[lo, hi]` whose centres may lie in `[min, max]`, clipped to
/// `0..size`; `None` if empty.
fn pixel_span(min: f32, max: f32, size: u32) -> Option<(u32, u32)> {
    let lo = (min - 0.5).ceil().max(0.0);
    let hi = (max - 0.5).floor().min(size as f32 - 1.0);
    (lo <= hi).then_some((lo as u32, hi as u32))
}

/// Rasterize a camera-space triangle (all vertices at `z ≥ near`) in one colour.
fn raster_triangle(img: &mut Image, zbuf: &mut [f32], view: &View, tri: [Vec3; 3], color: [u8; 3]) {
    let [s0, mut s1, mut s2] = tri.map(|c| view.project(c));
    if !(s0.is_finite() && s1.is_finite() && s2.is_finite()) {
        return;
    }
    let mut area = edge(s0, s1, s2.x, s2.y);
    if area.is_nan() || area.abs() <= 1e-12 {
        return;
    }
    if area < 0.0 {
        std::mem::swap(&mut s1, &mut s2);
        area = -area;
    }
    let Some((x0, x1)) = pixel_span(
        s0.x.min(s1.x).min(s2.x),
        s0.x.max(s1.x).max(s2.x),
        img.width,
    ) else {
        return;
    };
    let Some((y0, y1)) = pixel_span(
        s0.y.min(s1.y).min(s2.y),
        s0.y.max(s1.y).max(s2.y),
        img.height,
    ) else {
        return;
    };
    let tl = [top_left(s1, s2), top_left(s2, s0), top_left(s0, s1)];
    let inside = |e: f32, tl: bool| e > 0.0 || (e == 0.0 && tl);
    let inv_area = 1.0 / area;
    let w = img.width as usize;
    for y in y0..=y1 {
        let py = y as f32 + 0.5;
        for x in x0..=x1 {
            let px = x as f32 + 0.5;
            let e0 = edge(s1, s2, px, py);
            let e1 = edge(s2, s0, px, py);
            let e2 = edge(s0, s1, px, py);
            if !(inside(e0, tl[0]) && inside(e1, tl[1]) && inside(e2, tl[2])) {
                continue;
            }
            let iz = (e0 * s0.z + e1 * s1.z + e2 * s2.z) * inv_area;
            let z = 1.0 / iz;
            let k = y as usize * w + x as usize;
            if z < zbuf[k] {
                zbuf[k] = z;
                img.rgb[3 * k..3 * k + 3].copy_from_slice(&color);
            }
        }
    }
}

/// Whether an image and a depth buffer can be drawn into.
fn drawable(img: &Image, zbuf: &[f32]) -> bool {
    img.is_consistent() && zbuf.len() == img.pixel_count()
}

/// Draw a surface in a flat colour (Lambert shading with a headlight, two-sided),
/// z-buffered. `zbuf` must have one entry per pixel (see [`Image::depth_buffer`]);
/// see the module docs for clipping and what is skipped.
pub fn draw_mesh(
    img: &mut Image,
    zbuf: &mut [f32],
    cam: &Camera,
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    color: [u8; 3],
) {
    if !drawable(img, zbuf) {
        return;
    }
    let Some(view) = View::new(cam, img.width, img.height) else {
        return;
    };
    for tri in triangles {
        let (Some(&a), Some(&b), Some(&c)) = (
            positions.get(tri[0] as usize),
            positions.get(tri[1] as usize),
            positions.get(tri[2] as usize),
        ) else {
            continue;
        };
        if !(a.is_finite() && b.is_finite() && c.is_finite()) {
            continue;
        }
        let Some(n) = (b - a).cross(c - a).try_normalize() else {
            continue;
        };
        let Some(v) = ((a + b + c) / 3.0 - view.eye).try_normalize() else {
            continue;
        };
        let col = shade(color, AMBIENT + (1.0 - AMBIENT) * n.dot(v).abs());
        let (poly, count) = clip_near([a, b, c].map(|p| view.to_cam(p)), view.near);
        for k in 1..count.saturating_sub(1) {
            raster_triangle(img, zbuf, &view, [poly[0], poly[k], poly[k + 1]], col);
        }
    }
}

/// Draw spheres (for tools) as shaded discs, z-buffered.
///
/// Sphere `i` has centre `centers[i]` and radius `radii[i]` (extra entries of the
/// longer slice are ignored). Each is drawn as a disc of the radius its silhouette has
/// when seen straight on (`f r / √(z² − r²)` pixels at depth `z`, with `f` the focal
/// length in pixels), shaded and depth-tested per pixel as the sphere's front
/// surface. Spheres reaching the near plane are skipped.
pub fn draw_spheres(
    img: &mut Image,
    zbuf: &mut [f32],
    cam: &Camera,
    centers: &[Vec3],
    radii: &[f32],
    color: [u8; 3],
) {
    if !drawable(img, zbuf) {
        return;
    }
    let Some(view) = View::new(cam, img.width, img.height) else {
        return;
    };
    let w = img.width as usize;
    for (&center, &r) in centers.iter().zip(radii) {
        if !(center.is_finite() && r.is_finite() && r > 0.0) {
            continue;
        }
        let q = view.to_cam(center);
        if q.z - r <= view.near {
            continue;
        }
        let rp = view.focal * r / (q.z * q.z - r * r).sqrt();
        let s = view.project(q);
        if !(s.is_finite() && rp.is_finite() && rp > 0.0) {
            continue;
        }
        let (Some((x0, x1)), Some((y0, y1))) = (
            pixel_span(s.x - rp, s.x + rp, img.width),
            pixel_span(s.y - rp, s.y + rp, img.height),
        ) else {
            continue;
        };
        for y in y0..=y1 {
            let dy = (y as f32 + 0.5 - s.y) / rp;
            for x in x0..=x1 {
                let dx = (x as f32 + 0.5 - s.x) / rp;
                let d2 = dx * dx + dy * dy;
                if d2 >= 1.0 {
                    continue;
                }
                let nz = (1.0 - d2).sqrt();
                let z = q.z - r * nz;
                let k = y as usize * w + x as usize;
                if z < zbuf[k] {
                    zbuf[k] = z;
                    let col = shade(color, AMBIENT + (1.0 - AMBIENT) * nz);
                    img.rgb[3 * k..3 * k + 3].copy_from_slice(&col);
                }
            }
        }
    }
}

/// A camera that looks at the centre of the bounding box of `points` from direction
/// `view_from` (pointing from the scene toward the eye), backed off just far enough
/// that every point projects inside an image of aspect ratio `aspect` (width over
/// height), with a 6 % margin. Non-finite points are ignored; with none left the
/// camera frames a unit box at the origin. Degenerate directions fall back as in the
/// module docs (`view_from` to +y).
#[must_use]
pub fn fit_camera(
    points: &[Vec3],
    view_from: Vec3,
    up: Vec3,
    fov_y_degrees: f32,
    aspect: f32,
) -> Camera {
    let mut pts: Vec<Vec3> = points.iter().copied().filter(|p| p.is_finite()).collect();
    if pts.is_empty() {
        pts = (0..8)
            .map(|k| Vec3::new((k & 1) as f32, ((k >> 1) & 1) as f32, (k >> 2) as f32) - 0.5)
            .collect();
    }
    let (lo, hi) = pts.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(a, b), p| (a.min(*p), b.max(*p)),
    );
    let center = 0.5 * (lo + hi);
    let extent = (hi - lo).length().max(1e-6);
    let from = view_from.try_normalize().unwrap_or(Vec3::Y);
    let fwd = -from;
    let (right, cam_up) = basis(fwd, up);
    let fov = sane_fov(fov_y_degrees);
    let tan_v = (0.5 * fov).to_radians().tan();
    let aspect = if aspect.is_finite() && aspect > 0.0 {
        aspect
    } else {
        1.0
    };
    let tan_h = tan_v * aspect;
    const MARGIN: f32 = 1.06;
    // Eye at centre + from·d: a point at camera offset (x, y, z) from the centre has
    // depth d + z and must satisfy |x| ≤ (d + z) tan_h, |y| ≤ (d + z) tan_v.
    let mut d = 0.1 * extent;
    for p in &pts {
        let q = *p - center;
        let (x, y, z) = (q.dot(right), q.dot(cam_up), q.dot(fwd));
        d = d
            .max(MARGIN * x.abs() / tan_h - z)
            .max(MARGIN * y.abs() / tan_v - z)
            .max(0.05 * extent - z);
    }
    Camera {
        eye: center + from * d,
        target: center,
        up: cam_up,
        fov_y_degrees: fov,
    }
}

/// Colour of body `index` named `name` in [`render_world`]: reddish brown for a
/// liver, green for a gallbladder (matched by name, case-insensitively), otherwise
/// one of a few distinct colours by index.
#[must_use]
pub fn body_color(index: usize, name: &str) -> [u8; 3] {
    const PALETTE: [[u8; 3]; 6] = [
        [205, 170, 120],
        [90, 125, 200],
        [195, 110, 165],
        [210, 190, 80],
        [100, 175, 185],
        [170, 120, 90],
    ];
    let n = name.to_ascii_lowercase();
    if n.contains("liver") || n.contains("hepat") {
        [160, 68, 50]
    } else if n.contains("gall") || n.contains("bile") {
        [88, 150, 64]
    } else {
        PALETTE[index % PALETTE.len()]
    }
}

/// The points [`world_camera`] frames: the nodes of every body's surface and the
/// tools' sphere centres, or every node when there are none of those.
fn scene_points(world: &World) -> Vec<Vec3> {
    let x = world.positions();
    let mut pts: Vec<Vec3> = world
        .bodies()
        .iter()
        .flat_map(|b| b.surface.iter().flatten())
        .filter_map(|&i| x.get(i as usize).copied())
        .collect();
    pts.extend(tool_spheres(world).0);
    if pts.is_empty() {
        pts = x.to_vec();
    }
    pts
}

/// Centres (m) and radii (m) of every tool sphere of `world`.
fn tool_spheres(world: &World) -> (Vec<Vec3>, Vec<f32>) {
    let x = world.positions();
    let (mut centers, mut radii) = (Vec::new(), Vec::new());
    for tool in world.tools() {
        for (sphere, &n) in tool.desc.spheres.iter().zip(&tool.nodes) {
            if let Some(&p) = x.get(n as usize) {
                centers.push(p);
                radii.push(sphere.radius);
            }
        }
    }
    (centers, radii)
}

/// The camera [`render_world`] uses: [`fit_camera`] over the world's surface nodes
/// and tool spheres, from [`VIEW_FROM`] with +z up and [`FOV_Y_DEGREES`]. To render several states of a
/// run with the same framing, take it once (e.g. from the first state) and pass it
/// to [`render_world_from`].
#[must_use]
pub fn world_camera(world: &World, width: u32, height: u32) -> Camera {
    let aspect = if height > 0 {
        width as f32 / height as f32
    } else {
        1.0
    };
    fit_camera(
        &scene_points(world),
        VIEW_FROM,
        Vec3::Z,
        FOV_Y_DEGREES,
        aspect,
    )
}

/// Supersampling factor of [`render_world_from`] (per axis).
const SUPERSAMPLE: u32 = 2;

/// Render every body of `world` from `cam` into a `width × height` image on
/// [`BACKGROUND`]: each body's surface in its [`body_color`], each tool as its
/// spheres in [`TOOL_COLOR`], and the targets of active attachments that no tool owns
/// (scripted grasp points) as small spheres in the same colour. Rendered at 2× per
/// axis and box-filtered, for smooth edges.
#[must_use]
pub fn render_world_from(world: &World, cam: &Camera, width: u32, height: u32) -> Image {
    let factor = match (
        width.checked_mul(SUPERSAMPLE),
        height.checked_mul(SUPERSAMPLE),
    ) {
        (Some(_), Some(_)) => SUPERSAMPLE,
        _ => 1,
    };
    let mut img = Image::new(width * factor, height * factor, BACKGROUND);
    let mut z = img.depth_buffer();
    let x = world.positions();
    for (b, body) in world.bodies().iter().enumerate() {
        draw_mesh(
            &mut img,
            &mut z,
            cam,
            x,
            &body.surface,
            body_color(b, &body.name),
        );
    }
    let (centers, radii) = tool_spheres(world);
    draw_spheres(&mut img, &mut z, cam, &centers, &radii, TOOL_COLOR);

    let owned: HashSet<u32> = world
        .tools()
        .iter()
        .flat_map(|t| t.slots.iter().map(|s| s.0))
        .collect();
    let att = &world.system().attachments;
    let targets: Vec<Vec3> = (0..att.len())
        .filter(|&k| !owned.contains(&(k as u32)))
        .filter(|&k| att.active.get(k).copied().unwrap_or(false))
        .filter_map(|k| att.targets.get(k).copied())
        .collect();
    if !targets.is_empty() {
        let (lo, hi) = scene_points(world).iter().filter(|p| p.is_finite()).fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(a, b), p| (a.min(*p), b.max(*p)),
        );
        let diag = (hi - lo).length();
        let r = if diag.is_finite() && diag > 0.0 {
            0.008 * diag
        } else {
            1e-3
        };
        let radii = vec![r; targets.len()];
        draw_spheres(&mut img, &mut z, cam, &targets, &radii, TOOL_COLOR);
    }
    if factor == 1 {
        img
    } else {
        img.downsample(factor)
    }
}

/// Render every body of a world (a distinct colour per body: liver reddish brown,
/// gallbladder green, see [`body_color`]) from a camera that frames the scene's
/// bounding box ([`world_camera`]), returning the image. See [`render_world_from`].
#[must_use]
pub fn render_world(world: &World, width: u32, height: u32) -> Image {
    render_world_from(world, &world_camera(world, width, height), width, height)
}

/// Lay `images` out in a grid of `columns` columns (at least 1, at most the image
/// count), row by row, without gaps or captions. Every cell is as large as the
/// largest image; a smaller image is centred in its cell on `background`. No images
/// give a 0 × 0 image.
#[must_use]
pub fn tile(images: &[Image], columns: u32, background: [u8; 3]) -> Image {
    if images.is_empty() {
        return Image::new(0, 0, background);
    }
    let n = u32::try_from(images.len()).unwrap_or(u32::MAX);
    let cols = columns.clamp(1, n);
    let rows = n.div_ceil(cols);
    let cw = images.iter().map(|i| i.width).max().unwrap_or(0);
    let ch = images.iter().map(|i| i.height).max().unwrap_or(0);
    let (Some(w), Some(h)) = (cw.checked_mul(cols), ch.checked_mul(rows)) else {
        return Image::new(0, 0, background);
    };
    let mut out = Image::new(w, h, background);
    for (k, im) in images.iter().enumerate().take(n as usize) {
        let (col, row) = (k as u32 % cols, k as u32 / cols);
        let x = col * cw + (cw - im.width) / 2;
        let y = row * ch + (ch - im.height) / 2;
        out.blit(im, x, y);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::PI;

    const BG: [u8; 3] = [0, 0, 0];

    /// Looking down −z from `(0, 0, dist)` at the origin, +y up (+x right).
    fn front_camera(dist: f32) -> Camera {
        Camera {
            eye: Vec3::new(0.0, 0.0, dist),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_degrees: 60.0,
        }
    }

    fn covered(img: &Image) -> usize {
        img.rgb.chunks(3).filter(|p| *p != BG).count()
    }

    fn focal(img: &Image, cam: &Camera) -> f32 {
        0.5 * img.height as f32 / (0.5 * cam.fov_y_degrees).to_radians().tan()
    }

    #[test]
    fn triangle_covers_its_projected_area() {
        let cam = front_camera(1.0);
        let mut img = Image::new(300, 200, BG);
        let mut z = img.depth_buffer();
        let p = [
            Vec3::new(-0.3, -0.2, 0.0),
            Vec3::new(0.35, -0.25, 0.0),
            Vec3::new(0.05, 0.3, 0.0),
        ];
        draw_mesh(&mut img, &mut z, &cam, &p, &[[0, 1, 2]], [255, 255, 255]);
        let f = focal(&img, &cam);
        let area = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length() * f * f;
        let n = covered(&img) as f32;
        assert!((n / area - 1.0).abs() < 0.02, "{n} pixels, expected {area}");
        // Facing the camera: full brightness, and the depth is the plane's.
        assert_eq!(img.pixel(150, 100), Some([255, 255, 255]));
        assert!((z[100 * 300 + 150] - 1.0).abs() < 1e-5);
        // The winding does not matter (two-sided).
        let mut img2 = Image::new(300, 200, BG);
        let mut z2 = img2.depth_buffer();
        draw_mesh(&mut img2, &mut z2, &cam, &p, &[[0, 2, 1]], [255, 255, 255]);
        assert_eq!(img, img2);
    }

    #[test]
    fn shared_edges_cover_each_pixel_once() {
        // A square as two triangles, with pixel-aligned corners so many centres lie
        // exactly on the edges: the top-left rule gives exactly the square's pixels.
        let cam = Camera {
            fov_y_degrees: 90.0,
            ..front_camera(1.0)
        };
        // 100 px high, focal 50 px: x = ±0.4 is ±20 px from the centre.
        let mut img = Image::new(100, 100, BG);
        let mut z = img.depth_buffer();
        let p = [
            Vec3::new(-0.4, -0.4, 0.0),
            Vec3::new(0.4, -0.4, 0.0),
            Vec3::new(0.4, 0.4, 0.0),
            Vec3::new(-0.4, 0.4, 0.0),
        ];
        draw_mesh(
            &mut img,
            &mut z,
            &cam,
            &p,
            &[[0, 1, 2], [0, 2, 3]],
            [200, 0, 0],
        );
        assert_eq!(covered(&img), 40 * 40);
        // Drawn with additive counting: no pixel twice.
        let view = View::new(&cam, 100, 100).unwrap();
        let mut counts = vec![0u32; 100 * 100];
        for t in [[0usize, 1, 2], [0, 2, 3]] {
            let mut one = Image::new(100, 100, BG);
            let mut zz = one.depth_buffer();
            raster_triangle(
                &mut one,
                &mut zz,
                &view,
                t.map(|i| view.to_cam(p[i])),
                [1, 1, 1],
            );
            for (c, px) in counts.iter_mut().zip(one.rgb.chunks(3)) {
                *c += u32::from(px[0]);
            }
        }
        assert!(counts.iter().all(|&c| c <= 1));
        assert_eq!(counts.iter().sum::<u32>(), 1600);
    }

    #[test]
    fn nearer_triangle_hides_farther_one() {
        let cam = front_camera(1.0);
        let near_tri = [
            Vec3::new(-0.2, -0.2, 0.3),
            Vec3::new(0.2, -0.2, 0.3),
            Vec3::new(0.0, 0.2, 0.3),
        ];
        let far_tri = [
            Vec3::new(-0.5, -0.5, -0.2),
            Vec3::new(0.5, -0.5, -0.2),
            Vec3::new(0.0, 0.5, -0.2),
        ];
        for near_first in [true, false] {
            let mut img = Image::new(100, 100, BG);
            let mut z = img.depth_buffer();
            let mut draw = |p: &[Vec3; 3], c| draw_mesh(&mut img, &mut z, &cam, p, &[[0, 1, 2]], c);
            if near_first {
                draw(&near_tri, [255, 0, 0]);
                draw(&far_tri, [0, 0, 255]);
            } else {
                draw(&far_tri, [0, 0, 255]);
                draw(&near_tri, [255, 0, 0]);
            }
            let centre = img.pixel(50, 50).unwrap();
            assert!(centre[0] > 200 && centre[2] == 0, "{centre:?}");
            // Outside the near triangle the far one shows.
            let side = img.pixel(50, 85).unwrap();
            assert!(side[2] > 200 && side[0] == 0, "{side:?}");
        }
    }

    #[test]
    fn triangles_behind_or_through_the_camera_do_not_break() {
        let cam = front_camera(1.0);
        let mut img = Image::new(64, 48, BG);
        let mut z = img.depth_buffer();
        // Entirely behind the eye: nothing drawn.
        let behind = [
            Vec3::new(-1.0, -1.0, 2.0),
            Vec3::new(1.0, -1.0, 2.0),
            Vec3::new(0.0, 1.0, 2.0),
        ];
        draw_mesh(&mut img, &mut z, &cam, &behind, &[[0, 1, 2]], [255; 3]);
        assert_eq!(covered(&img), 0);
        // Through the eye plane, and one vertex exactly at the eye: clipped, drawn.
        let through = [
            Vec3::new(-0.3, -0.3, 0.0),
            Vec3::new(0.3, -0.3, 0.0),
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(0.0, 0.3, 3.0),
        ];
        draw_mesh(
            &mut img,
            &mut z,
            &cam,
            &through,
            &[[0, 1, 2], [0, 1, 3]],
            [255; 3],
        );
        assert!(covered(&img) > 0);
        assert!(
            z.iter().all(|d| *d > 0.0),
            "depths are positive and never NaN"
        );
        // NaN vertices, out-of-range indices and degenerate cameras draw nothing.
        let mut img = Image::new(64, 48, BG);
        let mut z = img.depth_buffer();
        let nan = [Vec3::new(f32::NAN, 0.0, 0.0), Vec3::X * 0.3, Vec3::Y * 0.3];
        draw_mesh(
            &mut img,
            &mut z,
            &cam,
            &nan,
            &[[0, 1, 2], [0, 1, 9]],
            [255; 3],
        );
        let bad_cams = [
            Camera {
                eye: Vec3::ZERO,
                ..cam
            },
            Camera {
                eye: Vec3::splat(f32::NAN),
                ..cam
            },
        ];
        let ok = [Vec3::new(-0.3, -0.3, 0.0), Vec3::X * 0.3, Vec3::Y * 0.3];
        for c in &bad_cams {
            draw_mesh(&mut img, &mut z, c, &ok, &[[0, 1, 2]], [255; 3]);
            draw_spheres(&mut img, &mut z, c, &[Vec3::ZERO], &[0.1], [255; 3]);
        }
        // A depth buffer of the wrong size draws nothing.
        draw_mesh(&mut img, &mut z[..10], &cam, &ok, &[[0, 1, 2]], [255; 3]);
        assert_eq!(covered(&img), 0);
        // An `up` parallel to the view and a silly field of view still draw.
        let odd = Camera {
            up: Vec3::Z,
            fov_y_degrees: f32::NAN,
            ..cam
        };
        draw_mesh(&mut img, &mut z, &odd, &ok, &[[0, 1, 2]], [255; 3]);
        assert!(covered(&img) > 0);
    }

    #[test]
    fn sphere_disc_covers_pi_r_squared() {
        let cam = front_camera(1.0);
        let mut img = Image::new(200, 200, BG);
        let mut z = img.depth_buffer();
        let r = 0.15;
        draw_spheres(&mut img, &mut z, &cam, &[Vec3::ZERO], &[r], [0, 255, 0]);
        let rp = focal(&img, &cam) * r / (1.0 - r * r).sqrt();
        let n = covered(&img) as f32;
        let expected = PI * rp * rp;
        assert!((n / expected - 1.0).abs() < 0.02, "{n} vs {expected}");
        // Brightest at the centre, nearest there (depth = distance − r).
        assert_eq!(img.pixel(100, 100).map(|p| p[1] > 250), Some(true));
        assert!((z[100 * 200 + 100] - (1.0 - r)).abs() < 1e-3);
        // The sphere hides a triangle behind it and is hidden by one in front.
        let tri = |zz: f32| {
            [
                Vec3::new(-0.05, -0.05, zz),
                Vec3::new(0.05, -0.05, zz),
                Vec3::new(0.0, 0.05, zz),
            ]
        };
        draw_mesh(
            &mut img,
            &mut z,
            &cam,
            &tri(-0.5),
            &[[0, 1, 2]],
            [255, 0, 0],
        );
        assert_eq!(img.pixel(100, 100).map(|p| p[0]), Some(0));
        draw_mesh(&mut img, &mut z, &cam, &tri(0.5), &[[0, 1, 2]], [255, 0, 0]);
        assert_eq!(img.pixel(100, 100).map(|p| p[0]), Some(255));
        // Spheres through the near plane, or with bad radii, are skipped.
        let mut img = Image::new(50, 50, BG);
        let mut z = img.depth_buffer();
        draw_spheres(
            &mut img,
            &mut z,
            &cam,
            &[Vec3::new(0.0, 0.0, 1.0), Vec3::ZERO, Vec3::ZERO, Vec3::ZERO],
            &[0.1, -1.0, f32::NAN, f32::INFINITY],
            [255; 3],
        );
        assert_eq!(covered(&img), 0);
    }

    #[test]
    fn png_round_trip() {
        let mut img = Image::new(7, 5, [10, 20, 30]);
        for y in 0..5 {
            for x in 0..7 {
                img.set_pixel(x, y, [(x * 30) as u8, (y * 50) as u8, (x * y) as u8]);
            }
        }
        let path =
            std::env::temp_dir().join(format!("viscera_render_test_{}.png", std::process::id()));
        img.save_png(&path).unwrap();
        let file = std::io::BufReader::new(File::open(&path).unwrap());
        let mut reader = png::Decoder::new(file).read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert_eq!((info.width, info.height), (7, 5));
        assert_eq!(info.color_type, png::ColorType::Rgb);
        assert_eq!(info.bit_depth, png::BitDepth::Eight);
        assert_eq!(&buf[..info.buffer_size()], img.rgb.as_slice());

        let empty = Image::new(0, 3, BG);
        let err = empty.write_png(Vec::new()).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
        let broken = Image {
            width: 2,
            height: 2,
            rgb: vec![0; 5],
        };
        let err = broken.write_png(Vec::new()).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
    }

    #[test]
    fn blit_and_tile_lay_images_out() {
        let a = Image::new(3, 2, [255, 0, 0]);
        let b = Image::new(2, 2, [0, 255, 0]);
        let c = Image::new(3, 1, [0, 0, 255]);
        let t = tile(&[a.clone(), b, c], 2, [9, 9, 9]);
        assert_eq!((t.width, t.height), (6, 4));
        assert_eq!(t.pixel(0, 0), Some([255, 0, 0]));
        assert_eq!(t.pixel(2, 1), Some([255, 0, 0]));
        // b is centred in a 3-wide cell: column 3 is background, 4..6 green.
        assert_eq!(t.pixel(3, 0), Some([0, 255, 0]));
        assert_eq!(t.pixel(5, 1), Some([9, 9, 9]));
        // c, one pixel high, in the second row's 2-high cell: at its top row (2 + 0).
        assert_eq!(t.pixel(0, 2), Some([0, 0, 255]));
        assert_eq!(t.pixel(0, 3), Some([9, 9, 9]));
        assert_eq!(t.pixel(4, 3), Some([9, 9, 9]));
        assert_eq!(tile(&[], 3, BG).pixel_count(), 0);
        let row = tile(&[a.clone(), a.clone()], 0, BG);
        assert_eq!((row.width, row.height), (3, 4));
        let row = tile(&[a.clone(), a.clone()], 10, BG);
        assert_eq!((row.width, row.height), (6, 2));
        // Blitting off the edge clips.
        let mut big = Image::new(4, 4, BG);
        big.blit(&a, 2, 3);
        assert_eq!(big.pixel(3, 3), Some([255, 0, 0]));
        assert_eq!(big.pixel(1, 3), Some(BG));
        big.blit(&a, 100, 100);
        assert_eq!(covered(&big), 2);
    }

    #[test]
    fn fit_camera_frames_every_point() {
        let pts: Vec<Vec3> = (0..50)
            .map(|i| {
                let t = i as f32 * 0.37;
                Vec3::new(t.sin() * 0.1, (2.0 * t).cos() * 0.05, t.cos() * 0.03 + 1.0)
            })
            .chain([Vec3::NAN])
            .collect();
        for aspect in [0.5, 1.0, 2.0] {
            let cam = fit_camera(&pts, VIEW_FROM, Vec3::Z, 30.0, aspect);
            let (w, h) = ((200.0 * aspect) as u32, 200);
            let view = View::new(&cam, w, h).unwrap();
            let mut max_frac: f32 = 0.0;
            for p in pts.iter().filter(|p| p.is_finite()) {
                let c = view.to_cam(*p);
                assert!(c.z > view.near);
                let s = view.project(c);
                assert!(s.x >= 0.0 && s.x <= w as f32 && s.y >= 0.0 && s.y <= h as f32);
                max_frac = max_frac
                    .max((s.x - view.cx).abs() / view.cx)
                    .max((s.y - view.cy).abs() / view.cy);
            }
            // Tight: some point comes close to the border.
            assert!(max_frac > 0.8, "{max_frac}");
        }
    }

    #[test]
    fn render_world_draws_bodies_and_tools() {
        use crate::geometry::procedural;
        use crate::{Material, SceneBuilder, ToolDesc, ToolPose};
        let mesh = procedural::box_tets(Vec3::ZERO, Vec3::splat(0.04), [2, 2, 2]);
        let mut scene = SceneBuilder::new();
        scene.solid("a box", &mesh, &Material::soft_tissue());
        let pose = ToolPose {
            position: Vec3::new(0.1, 0.02, 0.02),
            ..ToolPose::default()
        };
        scene.tool("grasper", &ToolDesc::grasper(), pose);
        let (world, _) = scene.build().expect("valid scene");
        let img = render_world(&world, 200, 150);
        // Pixels of the hue of `c`: `c` scaled by one shading factor (± rounding).
        let count = |c: [u8; 3]| {
            img.rgb
                .chunks(3)
                .filter(|p| {
                    let f = f32::from(p[0]) / f32::from(c[0]);
                    *p != BACKGROUND
                        && f > 0.1
                        && p.iter()
                            .zip(c)
                            .all(|(&v, k)| (f32::from(v) - f * f32::from(k)).abs() <= 3.0)
                })
                .count()
        };
        let body = count(body_color(0, "a box"));
        let tool = count(TOOL_COLOR);
        assert!(body > 1000, "body covers {body} pixels");
        assert!(tool > 50, "tool covers {tool} pixels");
    }

    // The embedded default scene: with `output` alone (no `scenes`) these two are left out.
    #[cfg(feature = "scenes")]
    #[test]
    fn default_scene_picture() {
        let scene = crate::scenes::DefaultScene::new();
        let img = render_world(&scene.world, 480, 360);
        assert_eq!((img.width, img.height), (480, 360));
        // Liver-ish (red-dominant) and gallbladder-ish (green-dominant) pixels both
        // take a fair share of the picture, and the shading varies across them.
        let (mut liver, mut gall) = (Vec::new(), Vec::new());
        for p in img.rgb.chunks(3) {
            let [r, g, b] = [p[0], p[1], p[2]].map(i32::from);
            if r > g + 30 && r > b + 30 {
                liver.push(r);
            } else if g > r + 20 && g > b + 20 {
                gall.push(g);
            }
        }
        let n = img.pixel_count();
        assert!(
            liver.len() > n / 6,
            "liver covers {} of {n} pixels",
            liver.len()
        );
        assert!(
            gall.len() > n / 100,
            "gallbladder covers {} of {n} pixels",
            gall.len()
        );
        let spread = |v: &[i32]| v.iter().max().unwrap() - v.iter().min().unwrap();
        assert!(spread(&liver) > 40 && spread(&gall) > 30);
        if let Some(path) = std::env::var_os("VISCERA_RENDER_OUT") {
            img.save_png(Path::new(&path)).unwrap();
        }
    }
}
