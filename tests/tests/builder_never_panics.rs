//! `SceneBuilder::build` never panics on arbitrary small scenes (NaN, infinite, huge and coincident positions, out-of-range and repeated indices, bad materials, pins, loads, attachments, planes and settings); a scene it accepts steps 3 frames without panicking, and one built from bounded, explicitly stable inputs keeps finite positions.

use proptest::prelude::*;
use viscera::geometry::procedural::{box_tets, icosphere};
use viscera::geometry::{TetMesh, TriMesh};
use viscera::glam::Vec3;
use viscera::{BodyId, Dashpot, Material, SceneBuilder, SolverSettings, StrainLimit};

/// Values that break naive code: signed zeros, NaN, infinities, huge, tiny and
/// subnormal numbers.
const SPECIALS: [f32; 14] = [
    0.0,
    -0.0,
    -1.0,
    f32::NAN,
    f32::INFINITY,
    f32::NEG_INFINITY,
    f32::MAX,
    f32::MIN,
    f32::MIN_POSITIVE,
    1.0e-40,
    1.0e-30,
    -1.0e-30,
    1.0e30,
    -1.0e30,
];

/// Probability that a single drawn value is a bad one (special, arbitrary bits or
/// an out-of-range reference). Each scene draws one level, so some scenes are clean
/// (and build) and others are noisy.
const NOISE_LEVELS: [f64; 4] = [0.0, 0.01, 0.05, 0.25];

/// In `lo..=hi` (sometimes exactly `lo`), or with probability `p` a special value or
/// any bit pattern.
fn param(p: f64, lo: f32, hi: f32) -> impl Strategy<Value = f32> {
    let good = prop_oneof![15 => lo..hi, 1 => Just(lo)];
    let bad = prop_oneof![
        3 => prop::sample::select(SPECIALS.to_vec()),
        1 => prop::num::f32::ANY,
    ];
    (prop::bool::weighted(p), good, bad).prop_map(|(is_bad, g, b)| if is_bad { b } else { g })
}

fn vec3(p: f64, lo: f32, hi: f32) -> impl Strategy<Value = Vec3> {
    (param(p, lo, hi), param(p, lo, hi), param(p, lo, hi)).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

/// A reference to a node or body: `In(k)` means `k` modulo the count (always in
/// range), `Raw(k)` is used as given (out of range, or in range by chance).
#[derive(Clone, Copy, Debug)]
enum Ref {
    In(u32),
    Raw(u32),
}

impl Ref {
    fn resolve(self, count: usize) -> u32 {
        match self {
            Self::In(k) if count > 0 => k % count as u32,
            Self::In(k) | Self::Raw(k) => k,
        }
    }
}

fn reference(p: f64) -> impl Strategy<Value = Ref> {
    let raw = prop_oneof![
        3 => 0u32..16,
        1 => prop::sample::select(vec![100u32, 1 << 31, u32::MAX - 1, u32::MAX]),
    ];
    (prop::bool::weighted(p), any::<u32>(), raw).prop_map(|(is_bad, k, r)| {
        if is_bad {
            Ref::Raw(r)
        } else {
            Ref::In(k)
        }
    })
}

fn resolve<const N: usize>(elems: &[[Ref; N]], count: usize) -> Vec<[u32; N]> {
    elems.iter().map(|e| e.map(|r| r.resolve(count))).collect()
}

/// What a body is made of, before it is given to the builder.
#[derive(Clone, Debug)]
enum Shape {
    Solid(TetMesh),
    Hollow(TriMesh),
    Custom {
        positions: Vec<Vec3>,
        masses: Vec<f32>,
        edges: Vec<[u32; 2]>,
    },
}

impl Shape {
    fn node_count(&self) -> usize {
        match self {
            Self::Solid(m) => m.positions.len(),
            Self::Hollow(m) => m.positions.len(),
            Self::Custom { positions, .. } => positions.len(),
        }
    }
}

/// A change that breaks (or may break) a valid mesh.
#[derive(Clone, Debug)]
enum Mutation {
    /// Move node `k % n` to a value.
    Move(usize, Vec3),
    /// Put node `k % n` onto node `j % n`.
    Coincide(usize, usize),
    /// Set slot `s` of element `e % m` to a node.
    Index(usize, usize, Ref),
    /// Swap two slots of element `e % m` (inverts a tet or a triangle).
    Invert(usize),
    /// Remove element `e % m`.
    Remove(usize),
    /// Append a node no element uses.
    Stray(Vec3),
}

fn mutation(p: f64) -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), vec3(p, -0.1, 0.1)).prop_map(|(k, x)| Mutation::Move(k, x)),
        (any::<usize>(), any::<usize>()).prop_map(|(k, j)| Mutation::Coincide(k, j)),
        (any::<usize>(), 0usize..4, reference(p.max(0.2)))
            .prop_map(|(e, s, i)| Mutation::Index(e, s, i)),
        any::<usize>().prop_map(Mutation::Invert),
        any::<usize>().prop_map(Mutation::Remove),
        vec3(p, -0.1, 0.1).prop_map(Mutation::Stray),
    ]
}

fn mutate<const N: usize>(positions: &mut Vec<Vec3>, elems: &mut Vec<[u32; N]>, m: &Mutation) {
    let n = positions.len();
    match *m {
        Mutation::Move(k, x) if n > 0 => positions[k % n] = x,
        Mutation::Coincide(k, j) if n > 0 => positions[k % n] = positions[j % n],
        Mutation::Index(e, s, i) if !elems.is_empty() => {
            let l = elems.len();
            elems[e % l][s % N] = i.resolve(n);
        }
        Mutation::Invert(e) if !elems.is_empty() => {
            let l = elems.len();
            elems[e % l].swap(0, 1);
        }
        Mutation::Remove(e) if !elems.is_empty() => {
            let l = elems.len();
            elems.remove(e % l);
        }
        Mutation::Stray(x) => positions.push(x),
        _ => {}
    }
}

/// Random soups of nodes and elements, or valid procedural meshes with a few
/// mutations (none, mostly, in clean scenes).
fn shape(p: f64) -> impl Strategy<Value = Shape> {
    let positions = move || prop::collection::vec(vec3(p, -0.05, 0.05), 0..10);
    let mutations = move |max: usize| {
        let max = if p == 0.0 { 1 } else { max };
        prop::collection::vec(mutation(p), 0..max)
    };
    let soup_solid = (
        positions(),
        prop::collection::vec(prop::array::uniform4(reference(p)), 0..6),
    )
        .prop_map(|(positions, tets)| {
            let tets = resolve(&tets, positions.len());
            Shape::Solid(TetMesh { positions, tets })
        });
    let soup_hollow = (
        positions(),
        prop::collection::vec(prop::array::uniform3(reference(p)), 0..8),
    )
        .prop_map(|(positions, triangles)| {
            let triangles = resolve(&triangles, positions.len());
            Shape::Hollow(TriMesh {
                positions,
                triangles,
            })
        });
    let soup_custom = (
        positions(),
        prop::collection::vec(param(p, 1e-4, 1e-2), 10),
        prop::collection::vec(prop::array::uniform2(reference(p)), 0..10),
        prop::bool::weighted(p),
    )
        .prop_map(|(positions, mut masses, edges, wrong_count)| {
            let edges = resolve(&edges, positions.len());
            masses.truncate(positions.len() + usize::from(wrong_count));
            Shape::Custom {
                positions,
                masses,
                edges,
            }
        });
    let boxes = (
        vec3(p, -0.05, 0.05),
        (0.005f32..0.08, 0.005f32..0.08, 0.005f32..0.08),
        [1u32..3, 1u32..3, 1u32..3],
        mutations(3),
    )
        .prop_map(|(origin, (sx, sy, sz), cells, muts)| {
            let mut m = box_tets(origin, Vec3::new(sx, sy, sz), cells);
            for mu in &muts {
                mutate(&mut m.positions, &mut m.tets, mu);
            }
            Shape::Solid(m)
        });
    let spheres = (
        vec3(p, -0.05, 0.05),
        0.005f32..0.05,
        0u32..2,
        any::<bool>(),
        mutations(3),
    )
        .prop_map(|(center, r, sub, inward, muts)| {
            let mut m = icosphere(center, r, sub);
            if inward {
                for t in &mut m.triangles {
                    t.swap(1, 2);
                }
            }
            for mu in &muts {
                mutate(&mut m.positions, &mut m.triangles, mu);
            }
            Shape::Hollow(m)
        });
    let chain = (vec3(p, -0.05, 0.05), 2usize..6, mutations(2)).prop_map(|(o, n, muts)| {
        let mut positions: Vec<Vec3> = (0..n)
            .map(|i| o + Vec3::new(0.01 * i as f32, 0.0, 0.0))
            .collect();
        let mut edges: Vec<[u32; 2]> = (0..n as u32 - 1).map(|i| [i, i + 1]).collect();
        for mu in &muts {
            mutate(&mut positions, &mut edges, mu);
        }
        Shape::Custom {
            masses: vec![0.001; positions.len()],
            positions,
            edges,
        }
    });
    prop_oneof![
        1 => soup_solid,
        1 => soup_hollow,
        1 => soup_custom,
        3 => boxes,
        2 => spheres,
        1 => chain,
    ]
}

fn material(p: f64) -> impl Strategy<Value = Material> {
    let strain = prop::option::weighted(
        0.7,
        (param(p, 0.0, 1.0), param(p, 0.0, 0.99), param(p, 0.0, 1e-3)).prop_map(
            |(max_stretch, max_compression, compliance)| StrainLimit {
                max_stretch,
                max_compression,
                compliance,
            },
        ),
    );
    (
        (param(p, 100.0, 2000.0), param(p, 5e-4, 5e-3), any::<bool>()),
        (
            param(p, 0.0, 2e5),
            param(p, 0.0, 20.0),
            param(p, 0.0, 0.2),
            param(p, 0.0, 0.05),
        ),
        (
            prop_oneof![Just(0.0f32), param(p, 0.0, 20.0)],
            param(p, 0.01, 10.0),
        ),
        strain,
        prop::option::weighted(0.7, param(p, 1e-6, 1e-4)),
        (param(p, 0.5, 2.0), param(p, 0.0, 1e-3)),
    )
        .prop_map(
            |(
                (density, thickness, springs),
                (k1, k2, b1, b0),
                (maxwell_stiffness, maxwell_viscosity),
                strain_limit,
                volume_compliance,
                (pressure, constraint_damping),
            )| Material {
                density,
                thickness,
                springs,
                k1,
                k2,
                b1,
                b0,
                maxwell_stiffness,
                maxwell_viscosity,
                strain_limit,
                volume_compliance,
                pressure,
                constraint_damping,
            },
        )
}

/// A count in `1..max`, or with probability `p` one out of the valid range.
fn count(p: f64, max: u32) -> impl Strategy<Value = u32> {
    (
        prop::bool::weighted(p),
        1..max,
        prop::sample::select(vec![0u32, 100_001, u32::MAX]),
    )
        .prop_map(|(is_bad, g, b)| if is_bad { b } else { g })
}

fn settings(p: f64) -> impl Strategy<Value = SolverSettings> {
    (
        param(p, 1e-3, 0.02),
        count(p, 12),
        count(p, 6),
        vec3(p, -20.0, 20.0),
        any::<bool>(),
    )
        .prop_map(
            |(frame_dt, substeps, iterations, gravity, explicit)| SolverSettings {
                frame_dt,
                substeps,
                iterations,
                gravity,
                dashpot: if explicit {
                    Dashpot::Explicit
                } else {
                    Dashpot::Implicit
                },
                ..SolverSettings::default()
            },
        )
}

/// A whole scene description (kept as data so a failure prints it). Body and node
/// references are resolved against the bodies when the builder is filled.
#[derive(Clone, Debug)]
struct Scene {
    bodies: Vec<(Shape, Material)>,
    pins: Vec<(Ref, Vec<Ref>)>,
    kinematic: Vec<(Ref, Vec<Ref>)>,
    loads: Vec<(Ref, Ref, Vec3)>,
    masses: Vec<(Ref, Ref, f32)>,
    attachments: Vec<(Ref, Ref, Vec3, f32)>,
    planes: Vec<(Vec3, f32, f32)>,
    settings: Option<SolverSettings>,
}

fn scene_at(p: f64) -> impl Strategy<Value = Scene> {
    let r = move || reference(p);
    (
        prop::collection::vec((shape(p), material(p)), 1..4),
        prop::collection::vec((r(), prop::collection::vec(r(), 0..4)), 0..3),
        prop::collection::vec((r(), prop::collection::vec(r(), 0..3)), 0..2),
        prop::collection::vec((r(), r(), vec3(p, -1.0, 1.0)), 0..3),
        prop::collection::vec((r(), r(), param(p, 1e-4, 1e-2)), 0..2),
        prop::collection::vec((r(), r(), vec3(p, -0.1, 0.1), param(p, 0.0, 1e-3)), 0..3),
        prop::collection::vec(
            (vec3(p, -1.0, 1.0), param(p, -0.1, 0.1), param(p, 0.0, 1e-3)),
            0..3,
        ),
        prop::option::weighted(0.8, settings(p)),
    )
        .prop_map(
            move |(bodies, pins, kinematic, loads, masses, attachments, planes, settings)| Scene {
                bodies,
                pins,
                kinematic,
                loads,
                masses,
                attachments,
                planes,
                settings,
            },
        )
}

fn scene() -> impl Strategy<Value = Scene> {
    prop::sample::select(NOISE_LEVELS.to_vec()).prop_flat_map(scene_at)
}

fn builder(scene: &Scene) -> SceneBuilder {
    let mut s = SceneBuilder::new();
    for (b, (shape, material)) in scene.bodies.iter().enumerate() {
        let name = format!("body{b}");
        match shape {
            Shape::Solid(m) => s.solid(&name, m, material),
            Shape::Hollow(m) => s.hollow(&name, m, material),
            Shape::Custom {
                positions,
                masses,
                edges,
            } => s.custom(&name, positions, masses, edges, material),
        };
    }
    let bodies = scene.bodies.len();
    let body = |r: Ref| BodyId(r.resolve(bodies));
    let node = |b: BodyId, r: Ref| {
        r.resolve(
            scene
                .bodies
                .get(b.0 as usize)
                .map_or(0, |(shape, _)| shape.node_count()),
        )
    };
    for (b, nodes) in &scene.pins {
        let b = body(*b);
        let nodes: Vec<u32> = nodes.iter().map(|&n| node(b, n)).collect();
        s.pin(b, &nodes);
    }
    for (b, nodes) in &scene.kinematic {
        let b = body(*b);
        let nodes: Vec<u32> = nodes.iter().map(|&n| node(b, n)).collect();
        s.kinematic(b, &nodes);
    }
    for &(b, n, f) in &scene.loads {
        let b = body(b);
        s.load(b, node(b, n), f);
    }
    for &(b, n, m) in &scene.masses {
        let b = body(b);
        s.node_mass(b, node(b, n), m);
    }
    for &(b, n, target, alpha) in &scene.attachments {
        let b = body(b);
        s.attach(b, node(b, n), target, alpha);
    }
    for &(normal, offset, alpha) in &scene.planes {
        s.plane(normal, offset, alpha);
    }
    if let Some(settings) = scene.settings {
        s.settings(settings);
    }
    s
}

fn within(x: f32, lo: f32, hi: f32) -> bool {
    (lo..=hi).contains(&x)
}

fn within3(v: Vec3, lo: f32, hi: f32) -> bool {
    v.to_array().iter().all(|&x| within(x, lo, hi))
}

/// Every number of the scene lies in the ordinary range its generator draws from
/// (no special or arbitrary-bit value got in): finite inputs outside these ranges
/// (1e30 N loads, 1e-40 kg/m³ densities, 1e30 s frames) may legitimately overflow.
fn bounded(scene: &Scene) -> bool {
    let material = |m: &Material| {
        within(m.density, 100.0, 2000.0)
            && within(m.thickness, 5e-4, 5e-3)
            && within(m.k1, 0.0, 2e5)
            && within(m.k2, 0.0, 20.0)
            && within(m.b1, 0.0, 0.2)
            && within(m.b0, 0.0, 0.05)
            && within(m.maxwell_stiffness, 0.0, 20.0)
            && (m.maxwell_stiffness == 0.0 || within(m.maxwell_viscosity, 0.01, 10.0))
            && m.strain_limit.is_none_or(|s| {
                within(s.max_stretch, 0.0, 1.0)
                    && within(s.max_compression, 0.0, 0.99)
                    && within(s.compliance, 0.0, 1e-3)
            })
            && m.volume_compliance.is_none_or(|c| within(c, 1e-6, 1e-4))
            && within(m.pressure, 0.5, 2.0)
            && within(m.constraint_damping, 0.0, 1e-3)
    };
    let shape = |s: &Shape| match s {
        Shape::Solid(m) => m.positions.iter().all(|&p| within3(p, -0.2, 0.2)),
        Shape::Hollow(m) => m.positions.iter().all(|&p| within3(p, -0.2, 0.2)),
        Shape::Custom {
            positions, masses, ..
        } => {
            positions.iter().all(|&p| within3(p, -0.2, 0.2))
                && masses.iter().all(|&w| within(w, 1e-4, 1e-2))
        }
    };
    scene.bodies.iter().all(|(s, m)| shape(s) && material(m))
        && scene.loads.iter().all(|l| within3(l.2, -1.0, 1.0))
        && scene.masses.iter().all(|m| within(m.2, 1e-4, 1e-2))
        && scene
            .attachments
            .iter()
            .all(|a| within3(a.2, -0.1, 0.1) && within(a.3, 0.0, 1e-3))
        && scene
            .planes
            .iter()
            .all(|p| within3(p.0, -1.0, 1.0) && within(p.1, -0.1, 0.1) && within(p.2, 0.0, 1e-3))
        && scene
            .settings
            .is_none_or(|s| within(s.frame_dt, 1e-3, 0.02) && within3(s.gravity, -20.0, 20.0))
}
/// Build, and if the scene is accepted step it 3 frames. Returns whether it built and
/// whether its positions had to stay finite (and did: a panic otherwise).
fn build_and_step(scene: &Scene) -> Result<(bool, bool), TestCaseError> {
    let Ok((mut world, report)) = builder(scene).build() else {
        return Ok((false, false));
    };
    // Whatever got through validation is finite.
    prop_assert!(world.positions().iter().all(|p| p.is_finite()));
    let checked = bounded(scene) && viscera_tests::sufficient_stability_ratio(&world) <= 1.0;
    for _ in 0..3 {
        world.step();
    }
    if checked {
        prop_assert!(
            world.positions().iter().all(|p| p.is_finite()),
            "non-finite positions after 3 frames of a bounded, stable scene; report {:?}",
            report
        );
    }
    Ok((true, checked))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Build never panics; an accepted scene steps without panicking; a bounded scene
    /// within the explicit bound stays finite.
    #[test]
    fn build_never_panics_and_steps(scene in scene()) {
        build_and_step(&scene)?;
    }
}

/// The generator is not all noise: a good share of its scenes build (and so exercise
/// the step), and a good share of those are checked for finite positions.
#[test]
fn generator_reaches_the_step() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let strategy = scene();
    let (mut built, mut checked) = (0, 0);
    let n = 512;
    for _ in 0..n {
        let scene = strategy.new_tree(&mut runner).unwrap().current();
        let (b, c) = build_and_step(&scene).unwrap();
        built += usize::from(b);
        checked += usize::from(c);
    }
    assert!(built * 10 >= n, "only {built} of {n} scenes built");
    assert!(
        checked * 20 >= n,
        "only {checked} of {n} scenes were checked"
    );
}
