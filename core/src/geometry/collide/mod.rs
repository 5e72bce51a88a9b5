//! Collision geometry: finding which primitives may touch, then how they touch.
//!
//! Collision detection runs in two phases.
//!
//! - The **broad phase** ([`hash`]) bounds every primitive (a node's sphere, a surface
//!   triangle) by an axis-aligned box and finds all pairs of overlapping boxes with a
//!   spatial hash, in time linear in the number of boxes for boxes of comparable size.
//!   Pairs come out once each, sorted by index, so downstream work is deterministic.
//!   A caller filter rejects pairs that must not collide (same body, adjacent
//!   elements, a node and a triangle it belongs to).
//! - The **narrow phase** ([`narrow`]) takes each candidate pair and computes the
//!   actual contact: sphere against sphere, plane or triangle, with the closest point
//!   on a triangle found by its seven Voronoi regions.
//!
//! Every contact's normal points from the other object toward the sphere, and its
//! depth is positive when they overlap: for a sphere of centre `p`, radius `r`,
//! against a triangle with closest point `q = Σ_k b_k x_k`, the constraint
//! `C = |p − q| − r ≥ 0` has `∇_p C = n` and `∇_{x_k} C = −b_k n`, and
//! `depth = −C`. Everything is in metres, and non-finite input never panics (it
//! gives no pairs and no contacts).
//!
//! ```
//! use viscera::geometry::collide::{sphere_aabb, sphere_triangle, triangle_aabb, SpatialHash};
//! use glam::Vec3;
//!
//! let nodes = [Vec3::new(0.2, 0.2, 0.004), Vec3::new(3.0, 0.0, 0.0)];
//! let tri = [Vec3::ZERO, Vec3::X, Vec3::Y];
//! let r = 0.005;
//! let spheres: Vec<_> = nodes.iter().map(|&p| sphere_aabb(p, r)).collect();
//! let triangles = [triangle_aabb(tri[0], tri[1], tri[2])];
//! let mut hash = SpatialHash::new();
//! let pairs = hash.find_pairs_between(&spheres, &triangles, |_, _| true);
//! assert_eq!(pairs, &[(0, 0)]);
//! let c = sphere_triangle(nodes[0], r, tri[0], tri[1], tri[2]).expect("contact");
//! assert!((c.depth - 0.001).abs() < 1e-6);
//! assert!((c.normal - Vec3::Z).length() < 1e-6);
//! ```

pub mod hash;
pub mod narrow;

pub use hash::{Aabb, SpatialHash};
pub use narrow::{
    closest_point_on_triangle, sphere_aabb, sphere_plane, sphere_sphere, sphere_triangle,
    triangle_aabb, Contact, TriContact,
};
