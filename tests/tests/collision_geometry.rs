//! Collision geometry against independent references: the spatial hash against brute
//! force (and, for 100k boxes, a sweep along x), the closest point on a triangle
//! against its definition (a dense sampling, the three edges, the optimality
//! condition of a projection onto a convex set), the contact queries against hand
//! calculations and finite differences of the contact constraint, and the broad phase
//! against the allocator (no allocation after warm-up).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use glam::{DVec3, Vec3};
use proptest::prelude::*;
use viscera::geometry::collide::{
    closest_point_on_triangle, sphere_aabb, sphere_plane, sphere_sphere, sphere_triangle,
    triangle_aabb, Aabb, SpatialHash,
};

// ---------------------------------------------------------------------------------
// Counting allocator (per thread, so that other tests running at the same time are
// not counted).

struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn note_alloc() {
    let on = COUNTING.try_with(Cell::get).unwrap_or(false);
    if on {
        let _ = ALLOCS.try_with(|a| a.set(a.get() + 1));
    }
}

// SAFETY: every call is forwarded unchanged to the system allocator; the counter has
// no effect on the memory handed out.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note_alloc();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note_alloc();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note_alloc();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn count_allocs(f: impl FnOnce()) -> usize {
    ALLOCS.with(|a| a.set(0));
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    ALLOCS.with(Cell::get)
}

// ---------------------------------------------------------------------------------
// References.

fn brute(boxes: &[Aabb], filter: impl Fn(u32, u32) -> bool) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    for i in 0..boxes.len() {
        if !boxes[i].is_valid() {
            continue;
        }
        for j in i + 1..boxes.len() {
            if boxes[j].is_valid() && boxes[i].overlaps(&boxes[j]) && filter(i as u32, j as u32) {
                out.push((i as u32, j as u32));
            }
        }
    }
    out
}

fn brute_between(a: &[Aabb], b: &[Aabb], filter: impl Fn(u32, u32) -> bool) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    for (i, x) in a.iter().enumerate() {
        if !x.is_valid() {
            continue;
        }
        for (j, y) in b.iter().enumerate() {
            if y.is_valid() && x.overlaps(y) && filter(i as u32, j as u32) {
                out.push((i as u32, j as u32));
            }
        }
    }
    out
}

/// Sweep and prune along x: an O(n log n + k) reference for large scenes.
fn sweep(boxes: &[Aabb]) -> Vec<(u32, u32)> {
    let mut order: Vec<u32> = (0..boxes.len() as u32)
        .filter(|&i| boxes[i as usize].is_valid())
        .collect();
    order.sort_by(|&i, &j| boxes[i as usize].min.x.total_cmp(&boxes[j as usize].min.x));
    let mut out = Vec::new();
    for (k, &i) in order.iter().enumerate() {
        let bi = &boxes[i as usize];
        for &j in &order[k + 1..] {
            let bj = &boxes[j as usize];
            if bj.min.x > bi.max.x {
                break;
            }
            if bi.overlaps(bj) {
                out.push((i.min(j), i.max(j)));
            }
        }
    }
    out.sort_unstable();
    out
}

fn strictly_sorted(p: &[(u32, u32)]) -> bool {
    p.windows(2).all(|w| w[0] < w[1])
}

/// SplitMix64.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
    fn vec(&mut self) -> Vec3 {
        Vec3::new(self.unit(), self.unit(), self.unit())
    }
}

/// `n` boxes in the unit cube: half sides log-uniform in `[1e-4, max_half]`, about 1%
/// large (half sides up to 0.4), about 1% NaN.
fn big_scene(n: usize, seed: u64, max_half: f32) -> Vec<Aabb> {
    let mut r = Rng(seed);
    let lo = 1e-4f32.ln();
    let span = max_half.ln() - lo;
    (0..n)
        .map(|_| {
            let c = r.vec();
            let kind = r.next() % 100;
            let h = Vec3::new(
                (lo + span * r.unit()).exp(),
                (lo + span * r.unit()).exp(),
                (lo + span * r.unit()).exp(),
            );
            match kind {
                0 => Aabb::new(Vec3::NAN, c),
                1 => Aabb::new(c - 0.4 * r.vec(), c + 0.4 * r.vec()),
                _ => Aabb::new(c - h, c + h),
            }
        })
        .collect()
}

// ---------------------------------------------------------------------------------
// Random scenes for the property tests.

#[derive(Clone, Debug)]
struct Spec {
    centre: [f32; 3],
    log_half: [f32; 3],
    kind: u8,
    body: u8,
}

fn spec() -> impl Strategy<Value = Spec> {
    (
        prop::array::uniform3(0.0f32..1.0),
        prop::array::uniform3(-4.0f32..-0.3),
        0u8..60,
        0u8..4,
    )
        .prop_map(|(centre, log_half, kind, body)| Spec {
            centre,
            log_half,
            kind,
            body,
        })
}

/// Builds the boxes: kinds 0–4 are NaN, inverted, infinite, a point and a huge box;
/// the rest have half sides `10^log_half` (1e-4 to 0.5). `quantise` snaps centres to
/// 1/16 and half sides to multiples of 1/32, so many boxes touch exactly.
fn make(specs: &[Spec], quantise: bool) -> Vec<Aabb> {
    specs
        .iter()
        .map(|s| {
            let mut c = Vec3::from_array(s.centre);
            let mut h = Vec3::from_array(s.log_half.map(|e| 10f32.powf(e)));
            if quantise {
                c = (c * 16.0).round() / 16.0;
                h = (h * 32.0).round().max(Vec3::ONE) / 32.0;
            }
            match s.kind {
                0 => Aabb::new(Vec3::new(f32::NAN, c.y, c.z), c + h),
                1 => Aabb::new(c + h, c - h),
                2 => Aabb::new(c - h, Vec3::new(c.x, f32::INFINITY, c.z)),
                3 => Aabb::from_point(c),
                4 => Aabb::new(
                    c - 3.0 * h.max(Vec3::splat(0.3)),
                    c + 3.0 * h.max(Vec3::splat(0.3)),
                ),
                _ => Aabb::new(c - h, c + h),
            }
        })
        .collect()
}

fn filter_of(kind: u8, bodies: &[u8]) -> impl Fn(u32, u32) -> bool + '_ {
    move |i, j| match kind {
        0 => true,
        1 => bodies[i as usize] != bodies[j as usize],
        2 => (i + j) % 3 != 0,
        _ => (i.wrapping_mul(7) ^ j) & 1 == 1,
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn hash_matches_brute_force(
        specs in prop::collection::vec(spec(), 0..300),
        quantise in any::<bool>(),
        filter_kind in 0u8..4,
        split in 0.0f64..1.0,
    ) {
        let boxes = make(&specs, quantise);
        let bodies: Vec<u8> = specs.iter().map(|s| s.body).collect();
        let filter = filter_of(filter_kind, &bodies);
        let mut hash = SpatialHash::new();

        let want = brute(&boxes, &filter);
        let got = hash.find_pairs(&boxes, &filter).to_vec();
        prop_assert!(strictly_sorted(&got));
        prop_assert_eq!(&got, &want);

        // Two sets: a prefix against the rest, and the whole set against itself.
        let k = ((boxes.len() as f64) * split) as usize;
        let (a, b) = boxes.split_at(k);
        let filter_ab = |i: u32, j: u32| filter(i, j + k as u32);
        let want = brute_between(a, b, filter_ab);
        let got = hash.find_pairs_between(a, b, filter_ab).to_vec();
        prop_assert!(strictly_sorted(&got));
        prop_assert_eq!(&got, &want);
        let want = brute_between(b, a, |_, _| true);
        prop_assert_eq!(hash.find_pairs_between(b, a, |_, _| true), &want[..]);
        let want = brute_between(&boxes, &boxes, &filter);
        prop_assert_eq!(hash.find_pairs_between(&boxes, &boxes, &filter), &want[..]);

        // Reusing the hash gives the same answer.
        let want = brute(&boxes, &filter);
        prop_assert_eq!(hash.find_pairs(&boxes, &filter), &want[..]);
    }
}

#[test]
fn hash_matches_brute_force_on_10k_boxes() {
    let boxes = big_scene(10_000, 42, 0.02);
    let bodies: Vec<u8> = (0..boxes.len()).map(|i| (i % 5) as u8).collect();
    let mut hash = SpatialHash::new();

    let want = brute(&boxes, |_, _| true);
    let got = hash.find_pairs(&boxes, |_, _| true).to_vec();
    assert_eq!(got.len(), want.len());
    assert_eq!(got, want);
    eprintln!(
        "10k boxes: {} pairs, cell {:.4} m",
        got.len(),
        hash.cell_size()
    );

    let filter = |i: u32, j: u32| bodies[i as usize] != bodies[j as usize];
    let want = brute(&boxes, filter);
    assert_eq!(hash.find_pairs(&boxes, filter), &want[..]);

    let (a, b) = boxes.split_at(4_000);
    let want = brute_between(a, b, |i, j| (i ^ j) & 3 != 0);
    let got = hash
        .find_pairs_between(a, b, |i, j| (i ^ j) & 3 != 0)
        .to_vec();
    assert_eq!(got, want);
    eprintln!("4k × 6k boxes: {} pairs", got.len());
}

#[test]
fn hash_matches_sweep_on_100k_boxes() {
    let boxes = big_scene(100_000, 7, 0.01);
    let mut hash = SpatialHash::new();
    let want = sweep(&boxes);
    let got = hash.find_pairs(&boxes, |_, _| true);
    assert_eq!(got, &want[..]);
    eprintln!("100k boxes: {} pairs", got.len());
}

#[test]
fn hash_does_not_allocate_after_warm_up() {
    let boxes = big_scene(20_000, 5, 0.02);
    let mut hash = SpatialHash::new();
    let first = hash.find_pairs(&boxes, |_, _| true).len();
    let first_between = hash
        .find_pairs_between(&boxes[..10_000], &boxes[10_000..], |_, _| true)
        .len();
    assert!(first > 1000 && first_between > 100);
    let n = count_allocs(|| {
        let mut total = 0;
        for _ in 0..3 {
            total += hash.find_pairs(&boxes, |i, j| (i + j) % 2 == 0).len();
            total += hash.find_pairs(&boxes, |_, _| true).len();
            // Prefixes: fewer boxes, no more pairs.
            for m in [15_000, 5_000, 100, 1, 0] {
                total += hash.find_pairs(&boxes[..m], |_, _| true).len();
                total += hash
                    .find_pairs_between(&boxes[..m / 2], &boxes[m / 2..m], |_, _| true)
                    .len();
            }
            total += hash
                .find_pairs_between(&boxes[..10_000], &boxes[10_000..], |_, _| true)
                .len();
        }
        std::hint::black_box(total);
    });
    assert_eq!(n, 0, "{n} allocations after warm-up");

    // A hash made with capacity for the boxes allocates only its pair list.
    let mut fresh = SpatialHash::with_capacity(boxes.len());
    let n = count_allocs(|| {
        std::hint::black_box(fresh.find_pairs(&boxes, |_, _| true).len());
    });
    assert!(n <= 40, "{n} allocations with reserved tables");
}

#[test]
fn touching_grid_of_triangles_and_spheres() {
    // A 20 × 20 grid of right triangles (two per square) and a sphere on every grid
    // vertex, radius exactly half the spacing: each sphere box touches its neighbours'.
    let s = 0.05f32;
    let mut tris = Vec::new();
    let mut corners = Vec::new();
    for i in 0..20 {
        for j in 0..20 {
            let o = Vec3::new(i as f32 * s, j as f32 * s, 0.0);
            let (a, b, c, d) = (
                o,
                o + Vec3::X * s,
                o + Vec3::Y * s,
                o + Vec3::new(s, s, 0.0),
            );
            corners.push([a, b, d]);
            corners.push([a, d, c]);
            tris.push(triangle_aabb(a, b, d));
            tris.push(triangle_aabb(a, d, c));
        }
    }
    let nodes: Vec<Aabb> = (0..21 * 21)
        .map(|k| {
            let p = Vec3::new((k % 21) as f32 * s, (k / 21) as f32 * s, 0.0);
            sphere_aabb(p, s / 2.0)
        })
        .collect();
    let mut hash = SpatialHash::new();
    assert_eq!(
        hash.find_pairs_between(&nodes, &tris, |_, _| true),
        &brute_between(&nodes, &tris, |_, _| true)[..]
    );
    assert_eq!(
        hash.find_pairs(&nodes, |_, _| true),
        &brute(&nodes, |_, _| true)[..]
    );
    assert_eq!(
        hash.find_pairs(&tris, |_, _| true),
        &brute(&tris, |_, _| true)[..]
    );
    let _ = corners;
}

// ---------------------------------------------------------------------------------
// Closest point on a triangle.

fn d(v: Vec3) -> DVec3 {
    v.as_dvec3()
}

/// Closest point on a segment, in f64, written independently of the crate.
fn seg_closest(p: DVec3, a: DVec3, b: DVec3) -> DVec3 {
    let e = b - a;
    let l = e.dot(e);
    if l == 0.0 {
        return a;
    }
    let t = ((p - a).dot(e) / l).clamp(0.0, 1.0);
    a + e * t
}

/// Reference closest point: the projection onto the plane when its barycentric
/// coordinates (solved as a 2 × 2 system) are all non-negative, else the nearest
/// closest point of the three edges.
fn reference(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    let (e1, e2, r) = (b - a, c - a, p - a);
    let (g11, g12, g22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let det = g11 * g22 - g12 * g12;
    if det > 1e-12 * (g11 + g22) * (g11 + g22) {
        let (r1, r2) = (r.dot(e1), r.dot(e2));
        let u = (g22 * r1 - g12 * r2) / det;
        let v = (g11 * r2 - g12 * r1) / det;
        if u >= 0.0 && v >= 0.0 && u + v <= 1.0 {
            return a + e1 * u + e2 * v;
        }
    }
    let cands = [
        seg_closest(p, a, b),
        seg_closest(p, b, c),
        seg_closest(p, c, a),
    ];
    cands
        .into_iter()
        .min_by(|x, y| {
            (p - *x)
                .length_squared()
                .total_cmp(&(p - *y).length_squared())
        })
        .unwrap_or(a)
}

/// Checks everything the definition says; `scale` is the size of the scene.
fn check_closest(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> Result<(), TestCaseError> {
    let (q, w) = closest_point_on_triangle(p, a, b, c);
    let scale = 1.0f64
        .max((d(p) - d(a)).length())
        .max((d(b) - d(a)).length())
        .max((d(c) - d(a)).length());
    prop_assert!(q.is_finite() && w.iter().all(|x| x.is_finite()));
    for x in w {
        prop_assert!(x >= -1e-6, "weights {:?}", w);
    }
    prop_assert!(
        (w.iter().sum::<f32>() - 1.0).abs() < 1e-5,
        "weights {:?}",
        w
    );
    let combo = d(a) * f64::from(w[0]) + d(b) * f64::from(w[1]) + d(c) * f64::from(w[2]);
    prop_assert!(
        (combo - d(q)).length() < 1e-5 * scale,
        "q {} vs Σ w x {}",
        q,
        combo
    );

    let (pd, qd) = (d(p), d(q));
    let dist = (pd - qd).length();
    // Optimality of a projection onto a convex set: (p − q)·(x − q) ≤ 0 for every
    // corner x (hence for every point of the triangle).
    for x in [a, b, c] {
        let g = (pd - qd).dot(d(x) - qd);
        prop_assert!(
            g <= 1e-5 * scale * scale,
            "(p − q)·(x − q) = {} for x = {}",
            g,
            x
        );
    }
    // No sample of the triangle is closer.
    let n = 50;
    for i in 0..=n {
        for j in 0..=n - i {
            let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
            let s = d(a) + (d(b) - d(a)) * u + (d(c) - d(a)) * v;
            prop_assert!(
                dist <= (pd - s).length() + 1e-5 * scale,
                "sample {} closer",
                s
            );
        }
    }
    // Nor any edge's closest point, and q is the reference point.
    for (x, y) in [(a, b), (b, c), (c, a)] {
        let e = seg_closest(pd, d(x), d(y));
        prop_assert!(dist <= (pd - e).length() + 1e-5 * scale);
    }
    let r = reference(pd, d(a), d(b), d(c));
    prop_assert!(
        (dist - (pd - r).length()).abs() < 1e-5 * scale,
        "dist {} vs {}",
        dist,
        (pd - r).length()
    );
    prop_assert!(
        (qd - r).length() < 2e-3 * scale,
        "q {} vs reference {}",
        q,
        r
    );
    Ok(())
}

fn v3() -> impl Strategy<Value = Vec3> {
    prop::array::uniform3(-1.0f32..1.0).prop_map(Vec3::from_array)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1024, ..ProptestConfig::default() })]

    #[test]
    fn closest_point_matches_definition(a in v3(), b in v3(), c in v3(), p in v3(), far in 0.0f32..3.0) {
        check_closest(p * (1.0 + far), a, b, c)?;
    }

    #[test]
    fn closest_point_on_degenerate_triangles(
        a in v3(), b in v3(), p in v3(), t in -1.0f32..2.0, kind in 0u8..5, tiny in -1e-4f32..1e-4,
    ) {
        let c = match kind {
            0 => a + (b - a) * t,          // collinear
            1 => a,                         // two corners coincide
            2 => b,
            3 => a + (b - a) * t + (b - a).any_orthogonal_vector() * tiny, // sliver
            _ => a + (b - a) * t + Vec3::splat(tiny * 1e-3),
        };
        check_closest(p, a, b, c)?;
        // And all three at one point.
        let (q, w) = closest_point_on_triangle(p, a, a, a);
        prop_assert!(q == a && w.iter().sum::<f32>() == 1.0);
        if kind <= 2 {
            // Exactly degenerate: the closest point of the segment spanned.
            let pts = [d(a), d(b), d(c)];
            let dir = d(b) - d(a);
            let key = |x: &DVec3| x.dot(dir);
            let lo = pts.iter().copied().min_by(|x, y| key(x).total_cmp(&key(y))).unwrap_or(d(a));
            let hi = pts.iter().copied().max_by(|x, y| key(x).total_cmp(&key(y))).unwrap_or(d(a));
            let want = seg_closest(d(p), lo, hi);
            let (q, _) = closest_point_on_triangle(p, a, b, c);
            prop_assert!((d(q) - want).length() < 1e-5, "q {} vs {}", q, want);
        }
    }

    #[test]
    fn sphere_triangle_is_consistent(a in v3(), b in v3(), c in v3(), p in v3(), r in 0.0f32..1.5) {
        let (q, w) = closest_point_on_triangle(p, a, b, c);
        let dist = (p - q).length();
        match sphere_triangle(p, r, a, b, c) {
            None => prop_assert!(dist >= r - 1e-6, "missed: dist {} < r {}", dist, r),
            Some(k) => {
                prop_assert!(dist < r + 1e-6);
                prop_assert!(k.depth > 0.0 && (k.depth - (r - dist)).abs() < 1e-5);
                prop_assert!((k.normal.length() - 1.0).abs() < 1e-5);
                prop_assert!((k.point - q).length() < 1e-6 && k.weights == w);
                if dist > 1e-3 {
                    prop_assert!((k.normal - (p - q) / dist).length() < 1e-3, "normal {}", k.normal);
                }
            }
        }
    }

    #[test]
    fn contact_gradients_match_finite_differences(
        a in v3(), b in v3(), c in v3(), p in v3(),
    ) {
        // Only well-shaped triangles with p at a fair distance: C is smooth there.
        let n = (b - a).cross(c - a);
        prop_assume!(n.length() > 0.2 * (b - a).length().max((c - a).length()).powi(2));
        let (q, w) = closest_point_on_triangle(p, a, b, c);
        prop_assume!((p - q).length() > 0.05);
        let r = 10.0;
        let k = sphere_triangle(p, r, a, b, c).expect("contact within r = 10");
        let cval = |p: Vec3, a: Vec3, b: Vec3, c: Vec3| -> f64 {
            -f64::from(sphere_triangle(p, r, a, b, c).map_or(0.0, |k| k.depth))
        };
        let h = 1e-3f32;
        for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
            let dp = (cval(p + axis * h, a, b, c) - cval(p - axis * h, a, b, c)) / (2.0 * f64::from(h));
            prop_assert!((dp - f64::from(k.normal.dot(axis))).abs() < 2e-2, "∂C/∂p {} vs {}", dp, k.normal.dot(axis));
            let corners = [a, b, c];
            for m in 0..3 {
                let mut plus = corners;
                let mut minus = corners;
                plus[m] += axis * h;
                minus[m] -= axis * h;
                let dx = (cval(p, plus[0], plus[1], plus[2]) - cval(p, minus[0], minus[1], minus[2]))
                    / (2.0 * f64::from(h));
                let want = -f64::from(w[m] * k.normal.dot(axis));
                prop_assert!((dx - want).abs() < 2e-2, "∂C/∂x_{} {} vs {}", m, dx, want);
            }
        }
    }

    #[test]
    fn sphere_sphere_and_plane_match_formulas(p in v3(), q in v3(), rp in 0.0f32..1.0, rq in 0.0f32..1.0, n in v3(), dd in -1.0f32..1.0) {
        let dist = (p - q).length();
        match sphere_sphere(p, rp, q, rq) {
            None => prop_assert!(dist >= rp + rq - 1e-6),
            Some(k) => {
                prop_assert!(k.depth > 0.0 && (k.depth - (rp + rq - dist)).abs() < 1e-5);
                prop_assert!((k.normal.length() - 1.0).abs() < 1e-5);
                if dist > 1e-4 {
                    prop_assert!((k.normal - (p - q) / dist).length() < 1e-3);
                }
            }
        }
        prop_assume!(n.length() > 0.1);
        let n = n.normalize();
        let s = n.dot(p) - dd;
        match sphere_plane(p, rp, n, dd) {
            None => prop_assert!(s >= rp - 1e-6),
            Some(k) => prop_assert!(k.normal == n && (k.depth - (rp - s)).abs() < 1e-5),
        }
    }
}

#[test]
fn hand_made_regions() {
    let (a, b, c) = (
        Vec3::ZERO,
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(0.0, 2.0, 0.0),
    );
    let cases = [
        ("vertex a", Vec3::new(-1.0, -2.0, 1.0), a, [1.0, 0.0, 0.0]),
        ("vertex b", Vec3::new(3.0, -1.0, -1.0), b, [0.0, 1.0, 0.0]),
        ("vertex c", Vec3::new(-1.0, 3.0, 0.5), c, [0.0, 0.0, 1.0]),
        (
            "edge ab",
            Vec3::new(1.5, -1.0, 2.0),
            Vec3::new(1.5, 0.0, 0.0),
            [0.25, 0.75, 0.0],
        ),
        (
            "edge bc",
            Vec3::new(2.0, 2.0, -1.0),
            Vec3::new(1.0, 1.0, 0.0),
            [0.0, 0.5, 0.5],
        ),
        (
            "edge ca",
            Vec3::new(-3.0, 0.5, 0.0),
            Vec3::new(0.0, 0.5, 0.0),
            [0.75, 0.0, 0.25],
        ),
        (
            "face",
            Vec3::new(0.5, 1.0, -4.0),
            Vec3::new(0.5, 1.0, 0.0),
            [0.25, 0.25, 0.5],
        ),
    ];
    for (name, p, want, ww) in cases {
        let (q, w) = closest_point_on_triangle(p, a, b, c);
        assert!((q - want).length() < 1e-6, "{name}: {q} vs {want}");
        for k in 0..3 {
            assert!((w[k] - ww[k]).abs() < 1e-6, "{name}: {w:?} vs {ww:?}");
        }
        check_closest(p, a, b, c).expect(name);
    }
}

#[test]
fn hand_made_contacts() {
    // Sphere–sphere: centres 1.2 apart, radii 0.5 + 1.0 → depth 0.3 along −x.
    let k = sphere_sphere(Vec3::new(-1.2, 0.0, 0.0), 0.5, Vec3::ZERO, 1.0).expect("contact");
    assert!((k.depth - 0.3).abs() < 1e-6 && (k.normal + Vec3::X).length() < 1e-6);
    assert!(sphere_sphere(Vec3::new(0.0, 1.5, 0.0), 0.5, Vec3::ZERO, 1.0).is_none());
    let k = sphere_sphere(Vec3::splat(0.3), 0.5, Vec3::splat(0.3), 0.5).expect("contact");
    assert!(k.normal == Vec3::Z && (k.depth - 1.0).abs() < 1e-6);
    // Sphere–plane: n = (0.6, 0.8, 0), d = 1, p = (1, 1, 7): s = 0.4, r = 0.7.
    let n = Vec3::new(0.6, 0.8, 0.0);
    let k = sphere_plane(Vec3::new(1.0, 1.0, 7.0), 0.7, n, 1.0).expect("contact");
    assert!((k.depth - 0.3).abs() < 1e-6 && k.normal == n);
    assert!(sphere_plane(Vec3::new(1.0, 1.0, 7.0), 0.4, n, 1.0).is_none());
    // Sphere–triangle in the edge-bc region, out of plane: triangle (0,0,0), (2,0,0),
    // (0,2,0); p = (1.5, 1.5, 0.5): q = (1, 1, 0), |p − q| = √(0.25·2 + 0.25) = √0.75.
    let (a, b, c) = (
        Vec3::ZERO,
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(0.0, 2.0, 0.0),
    );
    let p = Vec3::new(1.5, 1.5, 0.5);
    let k = sphere_triangle(p, 1.0, a, b, c).expect("contact");
    let dist = 0.75f32.sqrt();
    assert!((k.depth - (1.0 - dist)).abs() < 1e-6);
    assert!((k.normal - Vec3::new(0.5, 0.5, 0.5) / dist).length() < 1e-6);
    assert!((k.point - Vec3::new(1.0, 1.0, 0.0)).length() < 1e-6);
    assert!((k.weights[1] - 0.5).abs() < 1e-6 && (k.weights[2] - 0.5).abs() < 1e-6);
    assert!(sphere_triangle(p, dist, a, b, c).is_none());
    // A point with thickness 0.01 just below the face: normal −z, depth 0.008.
    let k = sphere_triangle(Vec3::new(0.5, 0.5, -0.002), 0.01, a, b, c).expect("contact");
    assert!((k.normal + Vec3::Z).length() < 1e-6 && (k.depth - 0.008).abs() < 1e-6);
    // Coincident / on-triangle cases have no NaN.
    let k = sphere_triangle(Vec3::new(0.5, 0.5, 0.0), 0.01, a, b, c).expect("contact");
    assert_eq!(k.normal, Vec3::Z);
    let k = sphere_triangle(b, 0.01, b, b, b).expect("contact");
    assert!(k.normal.is_finite() && k.depth == 0.01);
}
