//! One kernel body for both widths: the [`Lanes`] abstraction.
//!
//! Every hot kernel is written once, generic over `L: Lanes`, and instantiated twice:
//! with `f32` (one element at a time, the scalar reference) and with
//! [`wide::f32x8`] (eight elements per instruction). Both instantiations perform the
//! same IEEE-754 operations in the same order on every lane — `+ − × ÷ √`, compares and
//! selects, no fused multiply–add, no approximate reciprocal — so the SIMD kernel's
//! result on a lane is bit for bit the scalar kernel's result on that element. That is
//! what lets the tests pin the two paths equal, and lets the engine switch between them
//! without changing a single bit of its output.
//!
//! Minimum and maximum are spelled as a compare and a select (`a < b ? a : b`) on both
//! widths rather than through `f32::min`/`_mm256_min_ps`, whose treatment of signed
//! zeros and NaNs differ.

use core::ops::{Add, Div, Mul, Neg, Sub};
/// The eight-lane width (re-exported so that callers need no `wide` dependency).
pub use wide::f32x8;

/// A vector of `N` `f32` lanes (or one `f32`) with the operations the kernels use.
pub trait Lanes:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// Lane mask (`bool` for the scalar width).
    type Mask: Copy;
    /// Number of lanes.
    const N: usize;
    /// Every lane `v`.
    fn splat(v: f32) -> Self;
    /// All lanes as an array (lanes past `N` are 0).
    fn to_lanes(self) -> [f32; 8];
    /// The lanes as points: `out[k] = [x_k, y_k, z_k]` (lanes past `N` are 0).
    fn scatter3(x: Self, y: Self, z: Self) -> [[f32; 3]; 8];
    /// The points at packed offsets `i[k]` (`x, y, z` at `src[i[k]..i[k] + 3]`), as
    /// three lane vectors. The same values whichever way a width loads them.
    fn gather3(src: &[f32], i: &[usize; 8]) -> (Self, Self, Self);
    /// Load `src[start..start + count]` (`count <= N`); the padding lanes repeat
    /// `src[start]`.
    fn load(src: &[f32], start: usize, count: usize) -> Self;
    /// Correctly rounded square root.
    #[must_use]
    fn sqrt(self) -> Self;
    /// Absolute value (clears the sign bit).
    #[must_use]
    fn abs(self) -> Self;
    /// `|self|` with the sign of `sign`.
    #[must_use]
    fn copysign(self, sign: Self) -> Self;
    /// `self < o` per lane.
    fn lt(self, o: Self) -> Self::Mask;
    /// `self <= o` per lane.
    fn le(self, o: Self) -> Self::Mask;
    /// `self > o` per lane.
    fn gt(self, o: Self) -> Self::Mask;
    /// Both masks.
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// Either mask.
    fn or(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// `m ? a : b` per lane.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// Whether any lane of `m` is set.
    fn any(m: Self::Mask) -> bool;
    /// Per-lane minimum as `a < b ? a : b`.
    #[inline]
    #[must_use]
    fn min_(self, o: Self) -> Self {
        Self::select(self.lt(o), self, o)
    }
    /// Per-lane maximum as `a > b ? a : b`.
    #[inline]
    #[must_use]
    fn max_(self, o: Self) -> Self {
        Self::select(self.gt(o), self, o)
    }
}

impl Lanes for f32 {
    type Mask = bool;
    const N: usize = 1;
    #[inline(always)]
    fn splat(v: f32) -> Self {
        v
    }
    #[inline(always)]
    fn to_lanes(self) -> [f32; 8] {
        [self, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    }
    #[inline(always)]
    fn gather3(src: &[f32], i: &[usize; 8]) -> (Self, Self, Self) {
        (src[i[0]], src[i[0] + 1], src[i[0] + 2])
    }
    #[inline(always)]
    fn scatter3(x: Self, y: Self, z: Self) -> [[f32; 3]; 8] {
        let mut out = [[0.0; 3]; 8];
        out[0] = [x, y, z];
        out
    }
    #[inline(always)]
    fn load(src: &[f32], start: usize, _count: usize) -> Self {
        src[start]
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f32::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f32::abs(self)
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        f32::copysign(self, sign)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn le(self, o: Self) -> bool {
        self <= o
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn and(a: bool, b: bool) -> bool {
        a & b
    }
    #[inline(always)]
    fn or(a: bool, b: bool) -> bool {
        a | b
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
}

impl Lanes for f32x8 {
    type Mask = f32x8;
    const N: usize = 8;
    #[inline(always)]
    fn splat(v: f32) -> Self {
        f32x8::splat(v)
    }
    #[inline(always)]
    fn to_lanes(self) -> [f32; 8] {
        self.to_array()
    }
    /// Eight 16-byte loads (the point plus the next float, or a zero past the end)
    /// and two 4×4 transposes, instead of 24 single-lane inserts.
    #[inline(always)]
    fn gather3(src: &[f32], i: &[usize; 8]) -> (Self, Self, Self) {
        use wide::f32x4;
        let row = |o: usize| -> f32x4 {
            match src.get(o..o + 4) {
                Some(q) => f32x4::new([q[0], q[1], q[2], q[3]]),
                None => f32x4::new([src[o], src[o + 1], src[o + 2], 0.0]),
            }
        };
        let lo = f32x4::transpose([row(i[0]), row(i[1]), row(i[2]), row(i[3])]);
        let hi = f32x4::transpose([row(i[4]), row(i[5]), row(i[6]), row(i[7])]);
        let join = |a: f32x4, b: f32x4| {
            let (a, b) = (a.to_array(), b.to_array());
            f32x8::new([a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3]])
        };
        (join(lo[0], hi[0]), join(lo[1], hi[1]), join(lo[2], hi[2]))
    }
    /// Two 4×4 transposes of the halves instead of 24 single-lane extracts.
    #[inline(always)]
    fn scatter3(x: Self, y: Self, z: Self) -> [[f32; 3]; 8] {
        use wide::f32x4;
        let half = |v: f32x8| {
            let a = v.to_array();
            (
                f32x4::new([a[0], a[1], a[2], a[3]]),
                f32x4::new([a[4], a[5], a[6], a[7]]),
            )
        };
        let ((xl, xh), (yl, yh), (zl, zh)) = (half(x), half(y), half(z));
        let lo = f32x4::transpose([xl, yl, zl, f32x4::ZERO]);
        let hi = f32x4::transpose([xh, yh, zh, f32x4::ZERO]);
        let p = |r: f32x4| {
            let a = r.to_array();
            [a[0], a[1], a[2]]
        };
        [
            p(lo[0]),
            p(lo[1]),
            p(lo[2]),
            p(lo[3]),
            p(hi[0]),
            p(hi[1]),
            p(hi[2]),
            p(hi[3]),
        ]
    }
    #[inline(always)]
    fn load(src: &[f32], start: usize, count: usize) -> Self {
        if count == 8 {
            let a: [f32; 8] = src[start..start + 8].try_into().unwrap_or([0.0; 8]);
            f32x8::new(a)
        } else {
            f32x8::new(core::array::from_fn(|k| {
                src[start + if k < count { k } else { 0 }]
            }))
        }
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f32x8::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f32x8::abs(self)
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        f32x8::copysign(self, sign)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> f32x8 {
        self.simd_lt(o)
    }
    #[inline(always)]
    fn le(self, o: Self) -> f32x8 {
        self.simd_le(o)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> f32x8 {
        self.simd_gt(o)
    }
    #[inline(always)]
    fn and(a: f32x8, b: f32x8) -> f32x8 {
        a & b
    }
    #[inline(always)]
    fn or(a: f32x8, b: f32x8) -> f32x8 {
        a | b
    }
    #[inline(always)]
    fn select(m: f32x8, a: Self, b: Self) -> Self {
        m.select(a, b)
    }
    #[inline(always)]
    fn any(m: f32x8) -> bool {
        m.any()
    }
}

/// Three lanes-vectors: the `x`, `y`, `z` components of `N` points.
#[derive(Clone, Copy, Debug)]
pub struct V3<L>(pub L, pub L, pub L);

impl<L: Lanes> V3<L> {
    /// Gather the points `idx(k)` (packed `x, y, z` in `src`) into the lanes.
    #[inline(always)]
    pub fn gather(src: &[f32], mut idx: impl FnMut(usize) -> usize) -> Self {
        let mut i = [0usize; 8];
        for (k, ik) in i.iter_mut().enumerate().take(L::N) {
            *ik = 3 * idx(k);
        }
        let (x, y, z) = L::gather3(src, &i);
        V3(x, y, z)
    }
    /// The lanes unpacked: `out[k]` is lane `k`'s point.
    #[inline(always)]
    pub fn unpack(&self) -> [[f32; 3]; 8] {
        L::scatter3(self.0, self.1, self.2)
    }
    /// `self + o`.
    #[inline(always)]
    #[must_use]
    pub fn plus(self, o: Self) -> Self {
        V3(self.0 + o.0, self.1 + o.1, self.2 + o.2)
    }
    /// `self − o`.
    #[inline(always)]
    #[must_use]
    pub fn minus(self, o: Self) -> Self {
        V3(self.0 - o.0, self.1 - o.1, self.2 - o.2)
    }
    /// `self × s`.
    #[inline(always)]
    #[must_use]
    pub fn scale(self, s: L) -> Self {
        V3(self.0 * s, self.1 * s, self.2 * s)
    }
    /// `−self`.
    #[inline(always)]
    #[must_use]
    pub fn negated(self) -> Self {
        V3(-self.0, -self.1, -self.2)
    }
    /// Dot product, summed `x, y, z` left to right.
    #[inline(always)]
    pub fn dot(self, o: Self) -> L {
        self.0 * o.0 + self.1 * o.1 + self.2 * o.2
    }
    /// Cross product.
    #[inline(always)]
    #[must_use]
    pub fn cross(self, o: Self) -> Self {
        V3(
            self.1 * o.2 - self.2 * o.1,
            self.2 * o.0 - self.0 * o.2,
            self.0 * o.1 - self.1 * o.0,
        )
    }
}
