//! Regressions found by the fuzzing and property tests of the builder: a surface
//! made of pieces wound differently is repaired piece by piece; a node in use whose
//! mass comes out zero is a mass error, not an unused node; a huge but finite plane
//! normal is normalised, not silently zeroed; a body may be referred to before it is
//! added.

use viscera::geometry::procedural::{box_tets, icosphere};
use viscera::geometry::{TetMesh, TriMesh};
use viscera::glam::Vec3;
use viscera::{BodyId, BuildError, Material, SceneBuilder};

#[test]
fn mixed_winding_pieces_are_flipped_one_by_one() {
    let a = icosphere(Vec3::new(-0.05, 0.0, 0.0), 0.02, 1);
    let mut b = icosphere(Vec3::new(0.05, 0.0, 0.0), 0.02, 1);
    for t in &mut b.triangles {
        t.swap(1, 2); // inward
    }
    let off = a.positions.len() as u32;
    let mesh = TriMesh {
        positions: a.positions.iter().chain(&b.positions).copied().collect(),
        triangles: a
            .triangles
            .iter()
            .copied()
            .chain(b.triangles.iter().map(|t| t.map(|i| i + off)))
            .collect(),
    };
    let want = a.volume() + (-b.volume());
    let mut s = SceneBuilder::new();
    s.hollow("two sacs", &mesh, &Material::gallbladder());
    let (world, report) = s.build().expect("valid after repair");
    assert_eq!(report.flipped_surfaces, vec![0]);
    let got = world.body_volume(0);
    println!("volume {got:.6e} m³, want {want:.6e} m³");
    assert!(
        (got - want).abs() < 1e-6 * want,
        "both pieces count positively"
    );
}

#[test]
fn zero_mass_of_a_used_node_is_a_mass_error() {
    let mesh = box_tets(Vec3::ZERO, Vec3::splat(0.01), [1, 1, 1]);
    let m = Material {
        density: 1e-40,
        ..Material::soft_tissue()
    };
    let mut s = SceneBuilder::new();
    s.solid("feather", &mesh, &m);
    match s.build() {
        Err(BuildError::InvalidMass {
            body: 0,
            node,
            mass,
            ..
        }) => {
            assert!(node < 8 && mass == 0.0, "node {node}, mass {mass}");
        }
        other => panic!("expected InvalidMass, got {other:?}"),
    }
}

#[test]
fn unused_node_is_reported_even_with_a_mass_override() {
    let mut mesh: TetMesh = box_tets(Vec3::ZERO, Vec3::splat(0.01), [1, 1, 1]);
    mesh.positions.push(Vec3::splat(0.5));
    let mut s = SceneBuilder::new();
    let b = s.solid("box", &mesh, &Material::soft_tissue());
    s.node_mass(b, 8, 0.001);
    assert!(matches!(
        s.build(),
        Err(BuildError::UnusedNode { node: 8, .. })
    ));
}

#[test]
fn huge_plane_normal_is_normalised() {
    let mut s = SceneBuilder::new();
    s.solid(
        "box",
        &box_tets(Vec3::new(0.0, 0.0, 0.01), Vec3::splat(0.01), [1, 1, 1]),
        &Material::soft_tissue(),
    );
    s.plane(Vec3::new(0.0, 0.0, 3.0e38), 0.0, 0.0);
    let (mut world, _) = s.build().expect("valid");
    assert_eq!(world.system().planes.normals[0], Vec3::Z);
    for _ in 0..120 {
        world.step();
    }
    let lowest = world
        .positions()
        .iter()
        .map(|p| p.z)
        .fold(f32::MAX, f32::min);
    assert!(lowest > -1e-4, "the plane holds the box: lowest z {lowest}");
}

#[test]
fn body_referred_to_before_it_is_added() {
    let mut s = SceneBuilder::new();
    s.pin(BodyId(1), &[0]);
    s.solid(
        "a",
        &box_tets(Vec3::ZERO, Vec3::splat(0.01), [1, 1, 1]),
        &Material::soft_tissue(),
    );
    s.solid(
        "b",
        &box_tets(Vec3::X, Vec3::splat(0.01), [1, 1, 1]),
        &Material::soft_tissue(),
    );
    let (world, _) = s.build().expect("body 1 exists at build time");
    assert_eq!(world.nodes().kinds[8], viscera::NodeKind::Pinned);
    let mut s = SceneBuilder::new();
    s.pin(BodyId(3), &[0]);
    s.solid(
        "a",
        &box_tets(Vec3::ZERO, Vec3::splat(0.01), [1, 1, 1]),
        &Material::soft_tissue(),
    );
    assert!(matches!(
        s.build(),
        Err(BuildError::BodyOutOfRange {
            body: 3,
            body_count: 1,
            ..
        })
    ));
}
