//! Reconstruction: the value and the gradient of the field at a voxel-space point.
//!
//! Points are in voxel space: (i, j, k) as reals, voxel centres at the integers, bounds
//! `[0, n − 1]` per axis (docs/conventions.md, "Grid"). Points outside are clamped to the
//! bounds.
//!
//! Gradients are central differences of the reconstructed field in world units per axis,
//! `(f(p + e) − f(p − e)) / 2h` with h one voxel (the spacing) — exact for a linear field
//! under either filter. Where `p ± e` leaves the bounds, the difference is taken one-sidedly
//! over the part that remains (`(f(b) − f(a)) / (b − a)·h` with a, b clamped), and along an
//! axis of a single voxel the derivative is zero.

use glam::{Vec3, Vec4};

use crate::volume::{Geometry, Voxel};

/// The reconstruction filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Filter {
    /// The value of the nearest voxel centre.
    Nearest,
    /// Trilinear interpolation between the eight surrounding voxel centres.
    #[default]
    Trilinear,
}

crate::choice::choice!(Filter, "filter", [
    Filter::Nearest => "nearest",
    Filter::Trilinear => "trilinear" | "linear",
]);

/// Value and gradient of a reconstructed field at voxel-space points.
pub trait Sampler: Sync {
    /// The reconstructed value at `p_voxel` (clamped into the bounds).
    fn value(&self, p_voxel: Vec3) -> f32;

    /// The geometry of the grid being sampled.
    fn layout(&self) -> GridLayout;

    /// The gradient along the voxel axes, in data units per world unit (central differences
    /// with the spacing, one-sided at the border). Multiply by the geometry's
    /// `D^{-T}` to get the world-space gradient (identity for an axis-aligned volume).
    #[inline(always)]
    fn axis_gradient(&self, p_voxel: Vec3) -> Vec3 {
        central_differences(self, p_voxel)
    }

    /// [`Sampler::value`] and [`Sampler::axis_gradient`] at one point, for callers that need
    /// both: a sampler may share the work (the value is the same as `value`'s).
    #[inline(always)]
    fn value_and_axis_gradient(&self, p_voxel: Vec3) -> (f32, Vec3) {
        (self.value(p_voxel), self.axis_gradient(p_voxel))
    }
}

/// The gradient by its definition (module docs): `(f(b) − f(a)) / ((b − a)·h)` per axis with
/// `a, b = p ∓ 1` clamped into the bounds, zero along an axis of one voxel.
#[inline(always)]
pub fn central_differences<S: Sampler + ?Sized>(sampler: &S, p_voxel: Vec3) -> Vec3 {
    let g = sampler.layout();
    let mut out = [0.0f32; 3];
    for (axis, o) in out.iter_mut().enumerate() {
        let hi = g.hi[axis];
        if hi <= 0.0 {
            continue;
        }
        let x = p_voxel[axis].clamp(0.0, hi);
        let a = (x - 1.0).max(0.0);
        let b = (x + 1.0).min(hi);
        let (mut pa, mut pb) = (p_voxel, p_voxel);
        pa[axis] = a;
        pb[axis] = b;
        *o = (sampler.value(pb) - sampler.value(pa)) / ((b - a) * g.spacing[axis]);
    }
    Vec3::from(out)
}

/// A borrowed view of a volume's voxels with their dims and spacing.
#[derive(Debug, Clone, Copy)]
pub struct VoxelGrid<'a, T> {
    data: &'a [T],
    dims: [usize; 3],
    /// `dims − 1` as f32: the upper bound of voxel space per axis.
    pub(crate) hi: [f32; 3],
    spacing: [f32; 3],
    /// Index offsets to the next voxel along x, y, z (0 along an axis of one voxel).
    strides: [usize; 3],
    /// Highest lower-corner index per axis for trilinear cells: `max(n − 2, 0)`, as i32 for
    /// the cheap float conversions (voxel coordinates are f32, so axes beyond 2³¹ voxels
    /// could not be addressed anyway).
    pub(crate) cell_hi: [i32; 3],
    /// Index offsets to the next voxel along x, y, z, whatever the dims: `1, nx, nx·ny`.
    pub(crate) rows: [usize; 3],
    /// `1 / 2h` per axis: the central difference's divisor.
    pub(crate) inv_two_spacing: [f32; 3],
}

impl<'a, T: Voxel> VoxelGrid<'a, T> {
    /// A view of `data` laid out by `geometry` (x fastest). `data.len()` must equal the voxel
    /// count (a [`crate::Volume`] guarantees it).
    pub fn new(data: &'a [T], geometry: &Geometry) -> Self {
        let dims = geometry.dims();
        assert_eq!(data.len(), geometry.voxel_count(), "voxel count must match the dims");
        VoxelGrid {
            data,
            dims,
            hi: dims.map(|n| (n - 1) as f32),
            spacing: geometry.spacing().map(|s| s as f32),
            strides: [
                usize::from(dims[0] > 1),
                dims[0] * usize::from(dims[1] > 1),
                dims[0] * dims[1] * usize::from(dims[2] > 1),
            ],
            cell_hi: dims.map(|n| n.saturating_sub(2).min(i32::MAX as usize) as i32),
            rows: [1, dims[0], dims[0] * dims[1]],
            inv_two_spacing: geometry.spacing().map(|s| (0.5 / s) as f32),
        }
    }

    /// Voxel (i, j, k) as f32; the indices must be in bounds.
    #[inline(always)]
    pub fn at(&self, i: usize, j: usize, k: usize) -> f32 {
        self.data[i + self.dims[0] * (j + self.dims[1] * k)].to_f32()
    }

    /// The dims.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Bounds and spacing as a sampler reports them.
    pub fn layout(&self) -> GridLayout {
        GridLayout { hi: self.hi, spacing: self.spacing }
    }
}

/// The extent of voxel space and the spacing, in f32 for the samplers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridLayout {
    /// `dims − 1` per axis: voxel space runs over `[0, hi]`.
    pub hi: [f32; 3],
    /// World distance between voxel centres per axis.
    pub spacing: [f32; 3],
}

/// Nearest-neighbour reconstruction.
#[derive(Debug, Clone, Copy)]
pub struct Nearest<'a, T>(pub VoxelGrid<'a, T>);

/// Trilinear reconstruction.
#[derive(Debug, Clone, Copy)]
pub struct Trilinear<'a, T>(pub VoxelGrid<'a, T>);

impl<T: Voxel> Sampler for Nearest<'_, T> {
    #[inline(always)]
    fn value(&self, p: Vec3) -> f32 {
        let g = &self.0;
        // Round half up; clamp into the bounds.
        let i = (p.x.clamp(0.0, g.hi[0]) + 0.5) as usize;
        let j = (p.y.clamp(0.0, g.hi[1]) + 0.5) as usize;
        let k = (p.z.clamp(0.0, g.hi[2]) + 0.5) as usize;
        g.at(i.min(g.dims[0] - 1), j.min(g.dims[1] - 1), k.min(g.dims[2] - 1))
    }
    fn layout(&self) -> GridLayout {
        self.0.layout()
    }
}

impl<T: Voxel> Sampler for Trilinear<'_, T> {
    #[inline(always)]
    fn value(&self, p: Vec3) -> f32 {
        let g = &self.0;
        // max/min rather than clamp: no check of the bounds' order, and NaN goes to 0.
        let x = p.x.max(0.0).min(g.hi[0]);
        let y = p.y.max(0.0).min(g.hi[1]);
        let z = p.z.max(0.0).min(g.hi[2]);
        // Lower corner, kept one below the top so that the upper corner exists; the
        // fraction then reaches 1 at the last voxel. Along an axis of one voxel the stride
        // is 0 and both corners are the same voxel. (i32 conversions: a single instruction
        // each way, where usize needs a sequence; x ≥ 0, so they truncate alike.)
        let i = (x as i32).min(g.cell_hi[0]);
        let j = (y as i32).min(g.cell_hi[1]);
        let k = (z as i32).min(g.cell_hi[2]);
        let (fx, fy, fz) = (x - i as f32, y - j as f32, z - k as f32);
        let [sx, sy, sz] = g.strides;
        let base = i as usize + g.rows[1] * j as usize + g.rows[2] * k as usize;
        // One bounds check for the whole cell.
        let cell = &g.data[base..=base + sx + sy + sz];
        let at = |o: usize| cell[o].to_f32();
        let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
        let c00 = lerp(at(0), at(sx), fx);
        let c10 = lerp(at(sy), at(sy + sx), fx);
        let c01 = lerp(at(sz), at(sz + sx), fx);
        let c11 = lerp(at(sz + sy), at(sz + sy + sx), fx);
        lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz)
    }

    fn layout(&self) -> GridLayout {
        self.0.layout()
    }

    #[inline(always)]
    fn axis_gradient(&self, p: Vec3) -> Vec3 {
        self.value_and_axis_gradient(p).1
    }

    /// Away from the border, one pass over the cell: a shift by exactly one voxel keeps the
    /// trilinear weights, so `f(p + e) − f(p − e)` is the trilinear blend, with p's own
    /// weights, of the corner differences `V[c + e] − V[c − e]` over p's cell — 32 voxels
    /// (the cell and a 2×2 face beyond each of its sides) and one blend of (∂x, ∂y, ∂z, v)
    /// instead of 56 voxels and 7 blends. The value lane is blended in `value`'s order, so
    /// it is bitwise `value(p)`. Where `p ± 1` leaves the bounds on some axis, the
    /// definition's one-sided rule ([`central_differences`]).
    #[inline(always)]
    fn value_and_axis_gradient(&self, p: Vec3) -> (f32, Vec3) {
        let g = &self.0;
        // p ± 1 inside on every axis, and the cell's neighbours (lower corner − 1 and
        // + 2) exist. False for NaN.
        let inside = |a: usize| p[a] >= 1.0 && p[a] < g.hi[a] - 1.0;
        if !(inside(0) && inside(1) && inside(2)) {
            return (self.value(p), central_differences(self, p));
        }
        let (i, j, k) = (p.x as i32, p.y as i32, p.z as i32);
        let (fx, fy, fz) = (p.x - i as f32, p.y - j as f32, p.z - k as f32);
        // Every axis has at least four voxels here, so the strides are the rows.
        let [sx, sy, sz] = g.rows;
        let base = i as usize + sy * j as usize + sz * k as usize;
        let lo = base - sx - sy - sz;
        // One bounds check for the cell and its faces; `o` is relative to the lower corner.
        let block = &g.data[lo..=base + 2 * (sx + sy + sz)];
        let origin = sx + sy + sz;
        let at = |o: usize| block[origin + o].to_f32();
        let before = |o: usize, s: usize| block[origin + o - s].to_f32();
        // Corner c: (∂x, ∂y, ∂z) as differences over two voxels, and the value.
        let corner = |o: usize| {
            Vec4::new(
                at(o + sx) - before(o, sx),
                at(o + sy) - before(o, sy),
                at(o + sz) - before(o, sz),
                at(o),
            )
        };
        let lerp = |a: Vec4, b: Vec4, t: f32| a + (b - a) * t;
        let c00 = lerp(corner(0), corner(sx), fx);
        let c10 = lerp(corner(sy), corner(sy + sx), fx);
        let c01 = lerp(corner(sz), corner(sz + sx), fx);
        let c11 = lerp(corner(sz + sy), corner(sz + sy + sx), fx);
        let v = lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz);
        let [hx, hy, hz] = g.inv_two_spacing;
        (v.w, Vec3::new(v.x * hx, v.y * hy, v.z * hz))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::{Volume, VoxelData, VoxelType};
    use crate::with_voxels;

    fn linear_volume(spacing: [f64; 3]) -> Volume {
        let g = Geometry::with_spacing([5, 4, 6], spacing).unwrap();
        // f = 2x + 3y − z + 7 in world units (x = i·sx, …).
        Volume::from_fn(g, VoxelType::F32, |i, j, k| {
            (2.0 * i as f64 * spacing[0] + 3.0 * j as f64 * spacing[1] - k as f64 * spacing[2]
                + 7.0) as f32
        })
    }

    fn f32_data(v: &Volume) -> &[f32] {
        match v.data() {
            VoxelData::F32(d) => d,
            _ => unreachable!(),
        }
    }

    #[test]
    fn trilinear_is_exact_on_a_linear_field_and_gradient_is_constant() {
        for spacing in [[1.0, 1.0, 1.0], [0.5, 2.0, 1.25]] {
            let v = linear_volume(spacing);
            let s = Trilinear(VoxelGrid::new(f32_data(&v), v.geometry()));
            for p in [[0.0, 0.0, 0.0], [1.3, 2.7, 4.9], [4.0, 3.0, 5.0], [3.99, 0.01, 2.5]] {
                let p = Vec3::from(p);
                let expect = 2.0 * p.x as f64 * spacing[0] + 3.0 * p.y as f64 * spacing[1]
                    - p.z as f64 * spacing[2]
                    + 7.0;
                assert!((s.value(p) as f64 - expect).abs() < 1e-4, "{p}: {}", s.value(p));
                let g = s.axis_gradient(p);
                assert!((g - Vec3::new(2.0, 3.0, -1.0)).abs().max_element() < 1e-4, "{p}: {g}");
            }
        }
    }

    #[test]
    fn fused_gradient_matches_the_central_differences_inside_and_at_the_borders() {
        // A smooth, non-linear field on a grid with unequal spacing, in u8 and f32.
        let g = Geometry::with_spacing([9, 7, 11], [0.5, 2.0, 1.25]).unwrap();
        let field = |i: usize, j: usize, k: usize| {
            let (x, y, z) = (i as f32 * 0.5, j as f32 * 2.0, k as f32 * 1.25);
            100.0 + 60.0 * (0.7 * x).sin() * (0.3 * y).cos() + 4.0 * z - 0.2 * z * z
        };
        for voxel_type in [VoxelType::U8, VoxelType::F32] {
            let v = Volume::from_fn(g.clone(), voxel_type, field);
            let check = |s: &dyn Fn(Vec3) -> (f32, Vec3, f32, Vec3)| {
                // A lattice of points through the interior, the borders and beyond them.
                let mut n = 0;
                for a in 0..=40 {
                    for b in 0..=30 {
                        for c in 0..=50 {
                            let p = Vec3::new(
                                -0.5 + a as f32 * 0.225,
                                -0.5 + b as f32 * 0.233,
                                -0.5 + c as f32 * 0.219,
                            );
                            let (value, fused, expect_value, expect) = s(p);
                            assert_eq!(value.to_bits(), expect_value.to_bits(), "value at {p}");
                            let tolerance = 1e-4 * expect.length().max(1.0);
                            assert!(
                                (fused - expect).abs().max_element() <= tolerance,
                                "{voxel_type:?} at {p}: {fused} vs {expect}"
                            );
                            n += 1;
                        }
                    }
                }
                assert!(n > 60_000);
            };
            with_voxels!(v.data(), d => {
                let s = Trilinear(VoxelGrid::new(d, v.geometry()));
                check(&|p| {
                    let (value, fused) = s.value_and_axis_gradient(p);
                    (value, fused, s.value(p), central_differences(&s, p))
                });
                assert_eq!(s.axis_gradient(Vec3::new(4.3, 3.1, 5.7)),
                    s.value_and_axis_gradient(Vec3::new(4.3, 3.1, 5.7)).1);
            });
        }
    }

    #[test]
    fn nearest_picks_the_closest_voxel() {
        let v = linear_volume([1.0; 3]);
        let s = Nearest(VoxelGrid::new(f32_data(&v), v.geometry()));
        assert_eq!(s.value(Vec3::new(1.4, 2.6, 0.2)), v.value(1, 3, 0));
        assert_eq!(s.value(Vec3::new(-3.0, 9.0, 9.0)), v.value(0, 3, 5));
    }

    #[test]
    fn gradient_is_zero_along_a_single_voxel_axis() {
        let g = Geometry::new([3, 1, 1]).unwrap();
        let v = Volume::new(g, VoxelData::U8(vec![0, 10, 30].into())).unwrap();
        let data = match v.data() {
            VoxelData::U8(d) => d,
            _ => unreachable!(),
        };
        let s = Trilinear(VoxelGrid::new(data, v.geometry()));
        assert_eq!(s.axis_gradient(Vec3::new(1.0, 0.0, 0.0)), Vec3::new(15.0, 0.0, 0.0));
        // One-sided at the border.
        assert_eq!(s.axis_gradient(Vec3::new(0.0, 0.0, 0.0)), Vec3::new(10.0, 0.0, 0.0));
        assert_eq!(s.axis_gradient(Vec3::new(2.0, 0.0, 0.0)), Vec3::new(20.0, 0.0, 0.0));
    }
}
