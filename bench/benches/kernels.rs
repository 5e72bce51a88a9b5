//! Criterion benchmarks of the `viscera-simd` hot kernels: each kernel's scalar twin
//! against its eight-lane (`wide::f32x8`) twin, in element throughput, at two sizes:
//!
//! - `in_cache`: a 9 × 9 × 9 node lattice (729 nodes, ~4.2k springs, ~3.1k tets;
//!   every kernel's arrays fit in L2, most in L1);
//! - `out_of_cache`: a 53 × 53 × 53 node lattice (~149k nodes, ~1.0M springs,
//!   ~844k tets; tens of MB per kernel).
//!
//! The inputs are built here, without the core crate: a jittered lattice of nodes
//! 1 cm apart (lattice order), springs along the lattice edges, one face diagonal per
//! face and one body diagonal per cube (the edges of the Freudenthal 6-tet split of
//! each cube, whose tets are the volume constraints), the bottom layer pinned. Tets and
//! strain-limit edges are coloured with [`Colouring::greedy`] (64 colours at most, as
//! the core crate does) and permuted into colour order, as [`TetSet`] and
//! [`StrainSet`] require. Material values are those of the experiment cube
//! (`k2 = 50 N/m`, `e* = 4 mm`, `b1 = 0.5 N·s/m`, strain compliance `1 / (10 k2)`,
//! volume compliance `1 / 50 kPa`, no constraint damping), Δt = 1/960 s.
//!
//! Benchmark ids are `kernels/<kernel>/<size>/<scalar|simd>`. The group
//! `kernels/limit/<size>/<kernel>` is a streaming pass over buffers of the kernel's
//! compulsory byte volume (what it must read and write at least once: its
//! per-element arrays plus the node arrays it gathers from and scatters to), reported
//! in bytes/s, to compare the kernel's bytes/s (elements/s × compulsory bytes per
//! element) against the memory bandwidth at that size. `kernels/limit/arith/...`
//! measures the throughput of the operations that bound the arithmetic (f32 division,
//! square root, multiply + add) for one lane and for eight. Before the benchmarks the
//! run prints, once per size, each kernel's bytes per element (as the source loads and
//! stores them, and compulsory) and floating-point operations per element (counted from
//! the kernel source in `simd/src/kernels.rs`).
//!
//! One thread by default: the kernels hand arrays of `PARALLEL_ARRAY` elements or more
//! and colours of `PARALLEL_COLOUR` constraints or more to rayon, and the benchmarks
//! run on a global pool of `RAYON_NUM_THREADS` threads (default 1, so that the twins
//! are compared per core; the out-of-cache inputs take the block-split paths, the
//! in-cache ones the direct paths). Before timing, each SIMD twin is checked
//! bit-identical to its scalar twin on the benchmark inputs.

use criterion::measurement::WallTime;
use criterion::{criterion_group, criterion_main, BenchmarkGroup, Criterion, Throughput};
use std::hint::black_box;
use std::time::Duration;
use viscera_simd::kernels::PARALLEL_ARRAY;
use viscera_simd::{
    gather_per_node, per_spring_forces, project_strain_limits, project_tets, Colouring,
    NodeAdjacency, ProjectState, Slack, SpringParams, StrainOut, StrainSet, SubstepConstants,
    TetOut, TetSet, PARALLEL_COLOUR,
};
use wide::f32x8;

/// Lattice spacing (m).
const H: f32 = 0.01;
/// Substep length (s): 60 frames per second, 16 substeps.
const DT: f32 = 1.0 / 960.0;
/// Colour limit of the constraint colourings (the core crate's `MAX_COLOURS`).
const MAX_COLOURS: usize = 64;
/// Linear spring stiffness `k2` (N/m).
const K2: f32 = 50.0;
/// Extension where the spring law turns linear (m).
const E_STAR: f32 = 0.004;
/// Spring dashpot `b1` (N·s/m).
const B1: f32 = 0.5;
/// Inverse node mass (1/kg): 1 g per node.
const INV_MASS: f32 = 1000.0;
/// Volume compliance as an inverse bulk modulus (1/Pa).
const VOLUME_COMPLIANCE: f32 = 1.0 / 50.0e3;
/// Block of the streaming pass (f32 values, 16 KiB).
const BLOCK: usize = 4096;

/// One problem size.
#[derive(Clone, Copy, Debug)]
struct Size {
    /// Name used in benchmark ids.
    name: &'static str,
    /// Lattice nodes along x, y, z.
    dims: [usize; 3],
    /// Large input: few samples, short measurement.
    big: bool,
}

/// The two sizes.
const SIZES: [Size; 2] = [
    Size {
        name: "in_cache",
        dims: [9, 9, 9],
        big: false,
    },
    Size {
        name: "out_of_cache",
        dims: [53, 53, 53],
        big: true,
    },
];

/// Deterministic xorshift generator of uniform values.
struct Rng(u64);

impl Rng {
    /// A uniform value in `[-1, 1)`.
    fn sym(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        ((self.0 >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
    }
}

/// Node data and connectivity of a jittered lattice.
struct Mesh {
    /// Number of nodes.
    n: usize,
    /// Rest positions (m), packed `x, y, z`.
    rest_x: Vec<f32>,
    /// Current positions (m): rest plus a small deformation.
    x: Vec<f32>,
    /// Velocities (m/s).
    v: Vec<f32>,
    /// Inverse masses (1/kg); 0 on the pinned bottom layer.
    w: Vec<f32>,
    /// First endpoint of each spring (lattice order).
    a: Vec<u32>,
    /// Second endpoint of each spring.
    b: Vec<u32>,
    /// Tets of the Freudenthal split, positively oriented at rest (cube order).
    tets: Vec<[u32; 4]>,
}

/// Distance between nodes `i` and `j` of the packed positions `x`.
fn dist(x: &[f32], i: usize, j: usize) -> f32 {
    let d = [
        x[3 * j] - x[3 * i],
        x[3 * j + 1] - x[3 * i + 1],
        x[3 * j + 2] - x[3 * i + 2],
    ];
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}

/// Six times the signed volume of the tet `t` at positions `x`.
fn six_volume(x: &[f32], t: [u32; 4]) -> f32 {
    let p = t.map(|i| {
        [
            x[3 * i as usize],
            x[3 * i as usize + 1],
            x[3 * i as usize + 2],
        ]
    });
    let e = |k: usize| [p[k][0] - p[0][0], p[k][1] - p[0][1], p[k][2] - p[0][2]];
    let (e1, e2, e3) = (e(1), e(2), e(3));
    let c = [
        e2[1] * e3[2] - e2[2] * e3[1],
        e2[2] * e3[0] - e2[0] * e3[2],
        e2[0] * e3[1] - e2[1] * e3[0],
    ];
    e1[0] * c[0] + e1[1] * c[1] + e1[2] * c[2]
}

impl Mesh {
    /// The lattice of `dims` nodes, spacing [`H`], jittered by ±10 % of `H` at rest and
    /// deformed by a further ±3 % of `H`.
    fn lattice(dims: [usize; 3]) -> Self {
        let [nx, ny, nz] = dims;
        let n = nx * ny * nz;
        let id = |i: usize, j: usize, k: usize| (i + nx * (j + ny * k)) as u32;
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
        let mut rest_x = Vec::with_capacity(3 * n);
        let mut x = Vec::with_capacity(3 * n);
        let mut v = Vec::with_capacity(3 * n);
        let mut w = Vec::with_capacity(n);
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    for c in [i, j, k] {
                        let r = c as f32 * H + 0.1 * H * rng.sym();
                        rest_x.push(r);
                        x.push(r + 0.03 * H * rng.sym());
                        v.push(0.01 * rng.sym());
                    }
                    w.push(if k == 0 { 0.0 } else { INV_MASS });
                }
            }
        }
        // The edges of the Freudenthal split: 3 lattice edges, 3 face diagonals and 1
        // body diagonal from each node towards +x, +y, +z.
        const STEPS: [[usize; 3]; 7] = [
            [1, 0, 0],
            [0, 1, 0],
            [0, 0, 1],
            [1, 1, 0],
            [1, 0, 1],
            [0, 1, 1],
            [1, 1, 1],
        ];
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    for s in STEPS {
                        let (i2, j2, k2) = (i + s[0], j + s[1], k + s[2]);
                        if i2 < nx && j2 < ny && k2 < nz {
                            a.push(id(i, j, k));
                            b.push(id(i2, j2, k2));
                        }
                    }
                }
            }
        }
        // Six tets per cube, one per axis order, along the path from corner 000 to 111.
        const ORDERS: [[usize; 3]; 6] = [
            [0, 1, 2],
            [0, 2, 1],
            [1, 0, 2],
            [1, 2, 0],
            [2, 0, 1],
            [2, 1, 0],
        ];
        let mut tets = Vec::new();
        for k in 0..nz - 1 {
            for j in 0..ny - 1 {
                for i in 0..nx - 1 {
                    for o in ORDERS {
                        let mut c = [i, j, k];
                        let v0 = id(c[0], c[1], c[2]);
                        c[o[0]] += 1;
                        let v1 = id(c[0], c[1], c[2]);
                        c[o[1]] += 1;
                        let v2 = id(c[0], c[1], c[2]);
                        let v3 = id(i + 1, j + 1, k + 1);
                        let mut t = [v0, v1, v2, v3];
                        if six_volume(&rest_x, t) < 0.0 {
                            t.swap(1, 2);
                        }
                        tets.push(t);
                    }
                }
            }
        }
        Self {
            n,
            rest_x,
            x,
            v,
            w,
            a,
            b,
            tets,
        }
    }
}

/// Per-spring parameters of the spring kernels (spring order as generated).
struct Springs {
    /// Rest lengths (m).
    rest: Vec<f32>,
    /// Cubic coefficients (N/m³).
    k1: Vec<f32>,
    /// Linear stiffnesses (N/m).
    k2: Vec<f32>,
    /// Dashpots (N·s/m).
    b1: Vec<f32>,
}

impl Springs {
    /// The experiment cube's springs over the mesh's edges.
    fn new(m: &Mesh) -> Self {
        let rest: Vec<f32> = (0..m.a.len())
            .map(|s| dist(&m.rest_x, m.a[s] as usize, m.b[s] as usize))
            .collect();
        let s = rest.len();
        Self {
            rest,
            k1: vec![K2 / (3.0 * E_STAR * E_STAR); s],
            k2: vec![K2; s],
            b1: vec![B1; s],
        }
    }

    /// The kernels' view.
    fn params<'a>(&'a self, m: &'a Mesh) -> SpringParams<'a> {
        SpringParams {
            a: &m.a,
            b: &m.b,
            rest: &self.rest,
            k1: &self.k1,
            k2: &self.k2,
            b1: &self.b1,
        }
    }
}

/// Tet-volume constraints in colour order.
struct Tets {
    /// Corners.
    tets: Vec<[u32; 4]>,
    /// Rest `6 V0` (m³).
    rest_6v: Vec<f32>,
    /// Compliances.
    alpha: Vec<f32>,
    /// Dampings.
    beta: Vec<f32>,
    /// Inverse masses of each tet's corners, per corner.
    w: [Vec<f32>; 4],
    /// Colour ranges.
    colours: Vec<u32>,
    /// First serial (overflow) colour.
    serial_from: usize,
}

impl Tets {
    /// The mesh's tets, coloured and permuted into colour order.
    fn new(m: &Mesh) -> Self {
        let c = Colouring::greedy(m.n, m.tets.len(), |e| &m.tets[e][..], MAX_COLOURS);
        let tets: Vec<[u32; 4]> = c.order.iter().map(|&k| m.tets[k as usize]).collect();
        let rest_6v: Vec<f32> = tets.iter().map(|&t| six_volume(&m.rest_x, t)).collect();
        // As the core crate's builder: α = 6 (6 V0) × compliance.
        let alpha = rest_6v
            .iter()
            .map(|&v6| 6.0 * v6 * VOLUME_COMPLIANCE)
            .collect();
        let w = [0, 1, 2, 3].map(|k| tets.iter().map(|t| m.w[t[k] as usize]).collect());
        Self {
            beta: vec![0.0; tets.len()],
            w,
            tets,
            rest_6v,
            alpha,
            colours: c.colours,
            serial_from: c.serial_from,
        }
    }

    /// The kernels' view.
    fn set(&self) -> TetSet<'_> {
        TetSet {
            tets: &self.tets,
            rest_6v: &self.rest_6v,
            alpha: &self.alpha,
            beta: &self.beta,
            w: [&self.w[0], &self.w[1], &self.w[2], &self.w[3]],
            colours: &self.colours,
            serial_from: self.serial_from,
        }
    }
}

/// Strain limits in colour order.
struct Strains {
    /// First nodes.
    a: Vec<u32>,
    /// Second nodes.
    b: Vec<u32>,
    /// Rest lengths (m).
    rest: Vec<f32>,
    /// Stretch limits.
    max_stretch: Vec<f32>,
    /// Compression limits.
    max_compression: Vec<f32>,
    /// Compliances.
    alpha: Vec<f32>,
    /// Dampings.
    beta: Vec<f32>,
    /// Inverse masses of the first and second nodes.
    w: [Vec<f32>; 2],
    /// Colour ranges.
    colours: Vec<u32>,
    /// First serial (overflow) colour.
    serial_from: usize,
}

impl Strains {
    /// Limits on every spring edge, coloured and permuted into colour order. `active`
    /// false: the experiment cube's limits (±50 % of the rest length), none of which the
    /// ±3 % deformation reaches, so the sweep only tests them. `active` true: rest
    /// lengths 1/1.2 of the current lengths and a 10 % stretch limit, so every limit
    /// starts violated (and stays active: its multiplier stays negative).
    fn new(m: &Mesh, c: &Colouring, active: bool) -> Self {
        let a: Vec<u32> = c.order.iter().map(|&k| m.a[k as usize]).collect();
        let b: Vec<u32> = c.order.iter().map(|&k| m.b[k as usize]).collect();
        let rest: Vec<f32> = a
            .iter()
            .zip(&b)
            .map(|(&i, &j)| {
                if active {
                    dist(&m.x, i as usize, j as usize) / 1.2
                } else {
                    dist(&m.rest_x, i as usize, j as usize)
                }
            })
            .collect();
        let s = rest.len();
        let w = [
            a.iter().map(|&i| m.w[i as usize]).collect(),
            b.iter().map(|&j| m.w[j as usize]).collect(),
        ];
        Self {
            w,
            a,
            b,
            rest,
            max_stretch: vec![if active { 0.1 } else { 0.5 }; s],
            max_compression: vec![0.5; s],
            alpha: vec![1.0 / (10.0 * K2); s],
            beta: vec![0.0; s],
            colours: c.colours.clone(),
            serial_from: c.serial_from,
        }
    }

    /// The colouring of the mesh's edges.
    fn colouring(m: &Mesh) -> Colouring {
        let pairs: Vec<[u32; 2]> = m.a.iter().zip(&m.b).map(|(&a, &b)| [a, b]).collect();
        Colouring::greedy(m.n, pairs.len(), |e| &pairs[e][..], MAX_COLOURS)
    }

    /// The kernels' view.
    fn set(&self) -> StrainSet<'_> {
        StrainSet {
            a: &self.a,
            b: &self.b,
            wa: &self.w[0],
            wb: &self.w[1],
            rest: &self.rest,
            max_stretch: &self.max_stretch,
            max_compression: &self.max_compression,
            alpha: &self.alpha,
            beta: &self.beta,
            colours: &self.colours,
            serial_from: self.serial_from,
            backward: false,
        }
    }

    /// Fraction of the limits the kernel would project at positions `x` with
    /// multipliers `lambdas` (the kernel's `active` test).
    fn active_fraction(&self, x: &[f32], lambdas: &[f32]) -> f64 {
        let mut on = 0usize;
        for (s, &lam) in lambdas.iter().enumerate().take(self.a.len()) {
            let l = dist(x, self.a[s] as usize, self.b[s] as usize);
            let hi = (1.0 + self.max_stretch[s]) * self.rest[s];
            let lo = (1.0 - self.max_compression[s]) * self.rest[s];
            let upper = hi < l || lam < 0.0;
            let lower = l < lo || lam > 0.0;
            on += usize::from(l > f32::MIN_POSITIVE && (upper || lower));
        }
        on as f64 / self.a.len().max(1) as f64
    }
}

/// Memory traffic and arithmetic of one kernel at one size, per element.
struct Cost {
    /// Kernel name (as in the benchmark ids).
    name: &'static str,
    /// Elements per call.
    elements: usize,
    /// What one element is.
    unit: &'static str,
    /// Bytes loaded and stored per element as the source does it (gathers included,
    /// 4 bytes per `f32`/`u32` access).
    touched: f64,
    /// Compulsory bytes read per element: the per-element arrays plus the node arrays
    /// read once, shared over the elements.
    read: f64,
    /// Compulsory bytes written per element.
    write: f64,
    /// Floating-point operations (`+ − × ÷ √`) per element, divisions and square
    /// roots included.
    flops: f64,
    /// Divisions per element.
    div: f64,
    /// Square roots per element.
    sqrt: f64,
}

/// The costs of every kernel on a mesh of `n` nodes, `m` springs (also the strain
/// limits) and `t` tets, counted from `simd/src/kernels.rs` (dashpot on, no constraint
/// damping, no impulse recording).
fn costs(n: usize, m: usize, t: usize) -> Vec<Cost> {
    let (nf, mf, tf) = (n as f64, m as f64, t as f64);
    let per_m = nf / mf;
    let per_t = nf / tf;
    let degree = 2.0 * mf / nf;
    vec![
        // a, b 8; rest, k1, k2, b1 16; x_a, x_b, v_a, v_b 48 | out 12.
        // d 3, |d|² 5, √ 1, n = d/l 3÷, e 1, law 13 (1÷ 1√), dashpot 10, F = f n 3.
        Cost {
            name: "springs",
            elements: m,
            unit: "spring",
            touched: 84.0,
            read: 24.0 + 24.0 * per_m,
            write: 12.0,
            flops: 39.0,
            div: 4.0,
            sqrt: 2.0,
        },
        // Per node: offsets 8, per entry (2 m / n of them) the entry 4 and the
        // spring's share 12 | out 12. 3 adds per entry, 6 at the end.
        Cost {
            name: "gather",
            elements: n,
            unit: "node",
            touched: 8.0 + 16.0 * degree + 12.0,
            read: 4.0 + 20.0 * mf / nf,
            write: 12.0,
            flops: 3.0 * degree + 6.0,
            div: 0.0,
            sqrt: 0.0,
        },
        // Compute: corners 16, x 48, w 16, α, β 8, λ 4, 6V0 4; write-back: corners
        // and w again 32 | λ 4, x 48 (the block buffer `TetOut` in between, 52 B stored
        // and reloaded per tet, is not counted). Edges 9, 3 crosses 27, g0 6, 6V 5,
        // Σ w |g|² 27, α̃ 1, γ 2 (1÷), C 1, Δλ 8 (1÷), λ 1, corner moves 28.
        Cost {
            name: "tets",
            elements: t,
            unit: "tet",
            touched: 180.0,
            read: 32.0 + 16.0 * per_t,
            write: 4.0 + 12.0 * per_t,
            flops: 115.0,
            div: 2.0,
            sqrt: 0.0,
        },
        // a, b 8; x_a, x_b 24; l0, s⁺, s⁻ 12; λ 4. d 3, |d|² 5, √ 1, bounds 4.
        Cost {
            name: "strain_idle",
            elements: m,
            unit: "edge",
            touched: 48.0,
            read: 24.0 + 12.0 * per_m,
            write: 0.0,
            flops: 13.0,
            div: 0.0,
            sqrt: 1.0,
        },
        // Idle's 48 + w_a, w_b 8, α, β 8, write-back a, b, w 16 | λ 4, x 24 (the
        // block buffer `StrainOut`, 29 B per edge, not counted).
        // Idle's 13 + n 3÷, α̃ 1, γ 2 (1÷), C 1, w sum 1, Δλ 8 (1÷), clamp 2,
        // moves 14 (the impulse n Δλ only when recording).
        Cost {
            name: "strain_active",
            elements: m,
            unit: "edge",
            touched: 108.0,
            read: 32.0 + 16.0 * per_m,
            write: 4.0 + 12.0 * per_m,
            flops: 45.0,
            div: 5.0,
            sqrt: 1.0,
        },
    ]
}

/// Print the cost table of a size (once per size, before its benchmarks).
fn print_costs(size: &Size, costs: &[Cost]) {
    eprintln!(
        "\n[kernels] {} cost per element (bytes as the source loads/stores them; compulsory = \
         per-element arrays + node arrays once):",
        size.name
    );
    eprintln!(
        "[kernels]   {:<14} {:>9} {:>7} {:>9} {:>9} {:>9} {:>9} {:>6} {:>5} {:>9}",
        "kernel", "elements", "unit", "touched", "read", "write", "total", "flops", "div", "sqrt"
    );
    for c in costs {
        eprintln!(
            "[kernels]   {:<14} {:>9} {:>7} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>6.1} {:>5.1} {:>9.1}",
            c.name,
            c.elements,
            c.unit,
            c.touched,
            c.read,
            c.write,
            c.read + c.write,
            c.flops,
            c.div,
            c.sqrt
        );
    }
}

/// Bit patterns, to compare the twins' outputs exactly.
fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Apply the group timing of a size: large inputs get 10 samples.
fn configure(g: &mut BenchmarkGroup<'_, WallTime>, big: bool) {
    if big {
        g.sample_size(10)
            .warm_up_time(Duration::from_millis(500))
            .measurement_time(Duration::from_millis(2000));
    } else {
        g.sample_size(30)
            .warm_up_time(Duration::from_millis(300))
            .measurement_time(Duration::from_millis(1000));
    }
}

/// A streaming pass of a fixed byte volume: reads `src` once and writes `dst` once.
struct Stream {
    /// Values read.
    src: Vec<f32>,
    /// Values written.
    dst: Vec<f32>,
}

impl Stream {
    /// Buffers of `read` and `write` bytes (rounded to whole `f32`s).
    fn new(read: f64, write: f64) -> Self {
        let r = (read / 4.0).ceil() as usize;
        let w = (write / 4.0).ceil() as usize;
        Self {
            src: (0..r).map(|k| (k % 7) as f32 * 0.125).collect(),
            dst: vec![0.0; w],
        }
    }

    /// The pass: `dst[i] = Σ_j src[i + j · len(dst)]` over the `src` pieces that reach
    /// `i` (0 where none), one block of `dst` at a time so that `dst` is written once
    /// and `src` read once; without `dst`, a sum of `src`.
    fn run(&mut self) -> f32 {
        let w = self.dst.len();
        let src = &self.src[..];
        if w == 0 {
            let mut acc = [0.0f32; 32];
            let mut chunks = src.chunks_exact(32);
            for ch in &mut chunks {
                for (a, s) in acc.iter_mut().zip(ch) {
                    *a += *s;
                }
            }
            return acc.iter().sum::<f32>() + chunks.remainder().iter().sum::<f32>();
        }
        for (bi, block) in self.dst.chunks_mut(BLOCK).enumerate() {
            let o = bi * BLOCK;
            let first = &src[o.min(src.len())..(o + block.len()).min(src.len())];
            block[..first.len()].copy_from_slice(first);
            block[first.len()..].fill(0.0);
            let mut p = o + w;
            while p < src.len() {
                let piece = &src[p..(p + block.len()).min(src.len())];
                for (d, s) in block.iter_mut().zip(piece) {
                    *d += *s;
                }
                p += w;
            }
        }
        self.dst[0]
    }
}

/// Benchmark `scalar` and `simd` closures as `kernels/<kernel>/<size>/{scalar,simd}`.
fn twin(
    c: &mut Criterion,
    kernel: &str,
    size: &Size,
    elements: usize,
    mut scalar: impl FnMut(),
    mut simd: impl FnMut(),
) {
    let mut g = c.benchmark_group(format!("kernels/{kernel}/{}", size.name));
    configure(&mut g, size.big);
    g.throughput(Throughput::Elements(elements as u64));
    g.bench_function("scalar", |b| b.iter(&mut scalar));
    g.bench_function("simd", |b| b.iter(&mut simd));
    g.finish();
}

/// All kernels and their streaming passes at one size.
#[allow(clippy::too_many_lines)]
fn bench_size(c: &mut Criterion, size: &Size) {
    let t0 = std::time::Instant::now();
    let mesh = Mesh::lattice(size.dims);
    let springs = Springs::new(&mesh);
    let p = springs.params(&mesh);
    let (n, m) = (mesh.n, mesh.a.len());
    let tets = Tets::new(&mesh);
    let edge_colours = Strains::colouring(&mesh);
    let idle = Strains::new(&mesh, &edge_colours, false);
    let active = Strains::new(&mesh, &edge_colours, true);
    drop(edge_colours);
    let adj = NodeAdjacency::build(n, &mesh.a, &mesh.b);
    let k = SubstepConstants {
        dt: DT,
        inv_dt2: 1.0 / (DT * DT),
    };
    let cost = costs(n, m, tets.tets.len());
    print_costs(size, &cost);
    // Constraints in the overflow colour (`colours[serial_from..]`; none when
    // `serial_from` is the last index).
    let overflow = |colours: &[u32], from: usize| {
        colours[colours.len() - 1] - colours[from.min(colours.len() - 1)]
    };
    eprintln!(
        "[kernels]   {} nodes, {} springs, {} tets; tets in {} colours ({} in the serial \
         overflow colour), edges in {} colours ({} overflow); node arrays x = {:.1} KiB; \
         inputs built in {:.2} s",
        n,
        m,
        tets.tets.len(),
        tets.colours.len() - 1,
        overflow(&tets.colours, tets.serial_from),
        idle.colours.len() - 1,
        overflow(&idle.colours, idle.serial_from),
        (12 * n) as f64 / 1024.0,
        t0.elapsed().as_secs_f64()
    );

    // Spring forces (dashpot on, as when any spring has b1 > 0).
    let mut out_s = vec![0.0f32; 3 * m];
    let mut out_v = vec![0.0f32; 3 * m];
    per_spring_forces::<f32>(&mesh.x, &mesh.v, &p, true, &mut out_s);
    per_spring_forces::<f32x8>(&mesh.x, &mesh.v, &p, true, &mut out_v);
    assert_eq!(bits(&out_s), bits(&out_v), "springs twins differ");
    twin(
        c,
        "springs",
        size,
        m,
        || {
            per_spring_forces::<f32>(&mesh.x, &mesh.v, &p, true, &mut out_s);
            black_box(out_s.as_mut_ptr());
        },
        || {
            per_spring_forces::<f32x8>(&mesh.x, &mesh.v, &p, true, &mut out_v);
            black_box(out_v.as_mut_ptr());
        },
    );
    let per_spring = out_s.clone();

    drop(out_v);

    // Gather per node (one width only: the scalar sum the engine uses after either twin).
    let mut f = vec![0.0f32; 3 * n];
    {
        let mut g = c.benchmark_group(format!("kernels/gather/{}", size.name));
        configure(&mut g, size.big);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_function("scalar", |b| {
            b.iter(|| {
                gather_per_node(&adj, &per_spring, &[], &mut f);
                black_box(f.as_mut_ptr());
            });
        });
        g.finish();
    }
    drop((out_s, per_spring, f));

    // Tet volumes: one Gauss–Seidel sweep per iteration, state carried over (the
    // arithmetic does not depend on it).
    let (mut xs, mut xv) = (mesh.x.clone(), mesh.x.clone());
    let t = tets.tets.len();
    let (mut ls, mut lv) = (vec![0.0f32; t], vec![0.0f32; t]);
    let (mut scr_s, mut scr_v) = (Vec::<TetOut>::new(), Vec::<TetOut>::new());
    let set = tets.set();
    {
        let mut none: [f32; 0] = [];
        let mut st = ProjectState {
            x: &mut xs,
            x_prev: &mesh.x,
            w: &mesh.w,
            imp: &mut none,
        };
        project_tets::<f32>(&mut st, &set, &mut ls, &k, &mut scr_s, 0);
        let mut st = ProjectState {
            x: &mut xv,
            x_prev: &mesh.x,
            w: &mesh.w,
            imp: &mut none,
        };
        project_tets::<f32x8>(&mut st, &set, &mut lv, &k, &mut scr_v, 0);
        assert_eq!(bits(&xs), bits(&xv), "tets twins differ");
        assert_eq!(bits(&ls), bits(&lv), "tets twins differ");
    }
    twin(
        c,
        "tets",
        size,
        t,
        || {
            let mut none: [f32; 0] = [];
            let mut st = ProjectState {
                x: &mut xs,
                x_prev: &mesh.x,
                w: &mesh.w,
                imp: &mut none,
            };
            project_tets::<f32>(&mut st, &set, &mut ls, &k, &mut scr_s, 0);
            black_box(xs.as_mut_ptr());
        },
        || {
            let mut none: [f32; 0] = [];
            let mut st = ProjectState {
                x: &mut xv,
                x_prev: &mesh.x,
                w: &mesh.w,
                imp: &mut none,
            };
            project_tets::<f32x8>(&mut st, &set, &mut lv, &k, &mut scr_v, 0);
            black_box(xv.as_mut_ptr());
        },
    );

    // Strain limits, idle and active.
    for (name, strains) in [("strain_idle", &idle), ("strain_active", &active)] {
        let (mut xs, mut xv) = (mesh.x.clone(), mesh.x.clone());
        let (mut ls, mut lv) = (vec![0.0f32; m], vec![0.0f32; m]);
        let (mut scr_s, mut scr_v) = (Vec::<StrainOut>::new(), Vec::<StrainOut>::new());
        // Every sweep records (an empty reference): the full kernel, nothing skipped.
        let (mut sl_s, mut sl_v) = (vec![0.0f32; m], vec![0.0f32; m]);
        let set = strains.set();
        let before = strains.active_fraction(&xs, &ls);
        {
            let mut none: [f32; 0] = [];
            let mut st = ProjectState {
                x: &mut xs,
                x_prev: &mesh.x,
                w: &mesh.w,
                imp: &mut none,
            };
            project_strain_limits::<f32>(
                &mut st,
                &set,
                &mut ls,
                &k,
                &mut scr_s,
                &mut full_sweep(&mut sl_s),
                0,
            );
            let mut st = ProjectState {
                x: &mut xv,
                x_prev: &mesh.x,
                w: &mesh.w,
                imp: &mut none,
            };
            project_strain_limits::<f32x8>(
                &mut st,
                &set,
                &mut lv,
                &k,
                &mut scr_v,
                &mut full_sweep(&mut sl_v),
                0,
            );
            assert_eq!(bits(&xs), bits(&xv), "{name} twins differ");
            assert_eq!(bits(&ls), bits(&lv), "{name} twins differ");
        }
        twin(
            c,
            name,
            size,
            m,
            || {
                let mut none: [f32; 0] = [];
                let mut st = ProjectState {
                    x: &mut xs,
                    x_prev: &mesh.x,
                    w: &mesh.w,
                    imp: &mut none,
                };
                project_strain_limits::<f32>(
                    &mut st,
                    &set,
                    &mut ls,
                    &k,
                    &mut scr_s,
                    &mut full_sweep(&mut sl_s),
                    0,
                );
                black_box(xs.as_mut_ptr());
            },
            || {
                let mut none: [f32; 0] = [];
                let mut st = ProjectState {
                    x: &mut xv,
                    x_prev: &mesh.x,
                    w: &mesh.w,
                    imp: &mut none,
                };
                project_strain_limits::<f32x8>(
                    &mut st,
                    &set,
                    &mut lv,
                    &k,
                    &mut scr_v,
                    &mut full_sweep(&mut sl_v),
                    0,
                );
                black_box(xv.as_mut_ptr());
            },
        );
        eprintln!(
            "[kernels]   {name}/{}: active fraction {:.3} at the start, {:.3} (scalar) / \
             {:.3} (simd) after the runs",
            size.name,
            before,
            strains.active_fraction(&xs, &ls),
            strains.active_fraction(&xv, &lv)
        );
    }

    // Contacts: every other tet's first corner as a sphere against the triangle of its
    // other three corners, contact distance H (so every pair penetrates at the
    // start), coloured as the engine colours the candidate pairs.
    {
        let pairs: Vec<(u32, [u32; 3])> = mesh
            .tets
            .iter()
            .step_by(2)
            .map(|t| (t[0], [t[1], t[2], t[3]]))
            .collect();
        let mut col = viscera_simd::Colouring::default();
        col.colour(
            n,
            pairs.len(),
            |e| {
                let (p, o) = pairs[e];
                [p, o[0], o[1], o[2]]
            },
            viscera_simd::MAX_PAIR_COLOURS,
            viscera_simd::Within::Element,
        );
        let sp: Vec<u32> = col.order.iter().map(|&e| pairs[e as usize].0).collect();
        let so: Vec<[u32; 3]> = col.order.iter().map(|&e| pairs[e as usize].1).collect();
        let reach = vec![H; sp.len()];
        let set = viscera_simd::ContactSet {
            p: &sp,
            other: &so,
            reach: &reach,
            colours: &col.colours,
            serial_from: col.serial_from,
        };
        let kc = viscera_simd::ContactConstants {
            alpha_tilde: 0.0,
            friction: true,
            static_friction: 0.4,
            dynamic_friction: 0.3,
        };
        use viscera_simd::contacts::project_sphere_triangles;
        let (mut xs, mut xv) = (mesh.x.clone(), mesh.x.clone());
        let (mut ls, mut lv) = (vec![0.0f32; sp.len()], vec![0.0f32; sp.len()]);
        let sweep = |x: &mut [f32], l: &mut [f32], simd: bool| {
            let mut none: [f32; 0] = [];
            let mut st = ProjectState {
                x,
                x_prev: &mesh.x,
                w: &mesh.w,
                imp: &mut none,
            };
            if simd {
                project_sphere_triangles::<f32x8>(&mut st, &set, l, &kc);
            } else {
                project_sphere_triangles::<f32>(&mut st, &set, l, &kc);
            }
        };
        sweep(&mut xs, &mut ls, false);
        sweep(&mut xv, &mut lv, true);
        assert_eq!(bits(&xs), bits(&xv), "contact twins differ");
        eprintln!(
            "[kernels]   contacts/{}: {} sphere-triangle pairs in {} colours, {} carrying load after a sweep",
            size.name,
            sp.len(),
            col.colours.len() - 1,
            ls.iter().filter(|&&l| l > 0.0).count()
        );
        twin(
            c,
            "contacts",
            size,
            sp.len(),
            || {
                sweep(&mut xs, &mut ls, false);
                black_box(xs.as_mut_ptr());
            },
            || {
                sweep(&mut xv, &mut lv, true);
                black_box(xv.as_mut_ptr());
            },
        );
    }

    // The machine limit: a streaming pass of each kernel's compulsory volume.
    let mut g = c.benchmark_group(format!("kernels/limit/{}", size.name));
    configure(&mut g, size.big);
    for cst in &cost {
        let (r, w) = (
            cst.read * cst.elements as f64,
            cst.write * cst.elements as f64,
        );
        let mut s = Stream::new(r, w);
        g.throughput(Throughput::Bytes(4 * (s.src.len() + s.dst.len()) as u64));
        g.bench_function(cst.name, |b| b.iter(|| black_box(s.run())));
    }
    g.finish();
}

/// `16 × iters` divisions in sixteen independent chains, one lane each; every value
/// passes through `black_box` so that the chains are not packed into vectors.
fn div_scalar(iters: usize, d: f32) -> f32 {
    let mut acc = [1.0f32; 16];
    for _ in 0..iters {
        for a in &mut acc {
            *a = black_box(*a / d);
        }
    }
    acc.iter().sum()
}

/// `16 × iters` square roots (`√(a + 2)`) in sixteen independent one-lane chains.
fn sqrt_scalar(iters: usize, c: f32) -> f32 {
    let mut acc = [1.0f32; 16];
    for _ in 0..iters {
        for a in &mut acc {
            *a = black_box((*a + c).sqrt());
        }
    }
    acc.iter().sum()
}

/// `16 × iters` multiply + add pairs (`a m + c`, unfused) in sixteen one-lane chains.
fn muladd_scalar(iters: usize, m: f32, c: f32) -> f32 {
    let mut acc = [1.0f32; 16];
    for _ in 0..iters {
        for a in &mut acc {
            *a = black_box(*a * m + c);
        }
    }
    acc.iter().sum()
}

/// `8 × iters` eight-lane divisions in eight independent chains.
fn div_x8(iters: usize, d: f32x8) -> f32x8 {
    let mut acc = [f32x8::splat(1.0); 8];
    for _ in 0..iters {
        for a in &mut acc {
            *a /= d;
        }
    }
    acc.iter().fold(f32x8::splat(0.0), |s, &a| s + a)
}

/// `8 × iters` eight-lane square roots (`√(a + 2)`) in eight independent chains.
fn sqrt_x8(iters: usize, c: f32x8) -> f32x8 {
    let mut acc = [f32x8::splat(1.0); 8];
    for _ in 0..iters {
        for a in &mut acc {
            *a = (*a + c).sqrt();
        }
    }
    acc.iter().fold(f32x8::splat(0.0), |s, &a| s + a)
}

/// `16 × iters` eight-lane multiply + add pairs (unfused) in sixteen chains.
fn muladd_x8(iters: usize, m: f32x8, c: f32x8) -> f32x8 {
    let mut acc = [f32x8::splat(1.0); 16];
    for _ in 0..iters {
        for a in &mut acc {
            *a = *a * m + c;
        }
    }
    acc.iter().fold(f32x8::splat(0.0), |s, &a| s + a)
}

/// The arithmetic limit: throughput of the operations the kernels are made of, in
/// single-lane operations per second (a `+ ×` pair counts two).
fn bench_arith(c: &mut Criterion) {
    const ITERS: usize = 4096;
    let mut g = c.benchmark_group("kernels/limit/arith");
    configure(&mut g, false);
    let (d, s, mm, cc) = (1.000_000_1f32, 2.0f32, 0.999f32, 0.001f32);
    g.throughput(Throughput::Elements(16 * ITERS as u64));
    g.bench_function("div/scalar", |b| {
        b.iter(|| div_scalar(ITERS, black_box(d)));
    });
    g.bench_function("sqrt/scalar", |b| {
        b.iter(|| sqrt_scalar(ITERS, black_box(s)));
    });
    g.throughput(Throughput::Elements(32 * ITERS as u64));
    g.bench_function("muladd/scalar", |b| {
        b.iter(|| muladd_scalar(ITERS, black_box(mm), black_box(cc)));
    });
    g.throughput(Throughput::Elements(64 * ITERS as u64));
    g.bench_function("div/simd", |b| {
        b.iter(|| div_x8(ITERS, black_box(f32x8::splat(d))));
    });
    g.bench_function("sqrt/simd", |b| {
        b.iter(|| sqrt_x8(ITERS, black_box(f32x8::splat(s))));
    });
    g.throughput(Throughput::Elements(256 * ITERS as u64));
    g.bench_function("muladd/simd", |b| {
        b.iter(|| {
            muladd_x8(
                ITERS,
                black_box(f32x8::splat(mm)),
                black_box(f32x8::splat(cc)),
            )
        });
    });
    g.finish();
}

/// Every benchmark of this file, on a rayon pool of `RAYON_NUM_THREADS` threads
/// (default 1: the kernels split arrays of [`PARALLEL_ARRAY`] elements or more and
/// colours of [`PARALLEL_COLOUR`] or more across the pool, and these benchmarks
/// compare the twins per core).
fn bench_kernels(c: &mut Criterion) {
    let threads = std::env::var("RAYON_NUM_THREADS")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
        .filter(|&t| t > 0)
        .unwrap_or(1);
    // Fails only when the global pool already exists; then the benches use that one.
    let built = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global()
        .is_ok();
    eprintln!(
        "[kernels] rayon pool: {} threads{}; kernels split arrays of >= {PARALLEL_ARRAY} \
         elements and colours of >= {PARALLEL_COLOUR} constraints across it",
        rayon::current_num_threads(),
        if built { "" } else { " (pool existed already)" }
    );
    for size in &SIZES {
        bench_size(c, size);
    }
    bench_arith(c);
}

criterion_group! {
    name = benches;
    // No plots: they take longer than the measurements here.
    config = Criterion::default().without_plots();
    targets = bench_kernels
}
criterion_main!(benches);

/// Slack bookkeeping of a sweep that records and skips nothing (the full kernel).
fn full_sweep(slack: &mut [f32]) -> Slack<'_> {
    Slack {
        reference: &[],
        slack,
        record: true,
        moved: 0.0,
        eps: 0.0,
    }
}
