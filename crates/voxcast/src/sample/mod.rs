//! Reconstruction: the value and the gradient of the field at a voxel-space point.
//!
//! Points are in voxel space: (i, j, k) as reals, voxel centres at the integers, bounds
//! `[0, n − 1]` per axis (DESIGN.md, "Grid"). Points outside are clamped to the bounds.
//!
//! Gradients are central differences of the reconstructed field in world units per axis,
//! `(f(p + e) − f(p − e)) / 2h` with h one voxel (the spacing) — exact for a linear field
//! under either filter. Where `p ± e` leaves the bounds, the difference is taken one-sidedly
//! over the part that remains (`(f(b) − f(a)) / (b − a)·h` with a, b clamped), and along an
//! axis of a single voxel the derivative is zero.

use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::str::FromStr;

use crate::volume::{Geometry, Voxel};

/// The reconstruction filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Filter {
    /// The value of the nearest voxel centre.
    Nearest,
    /// Trilinear interpolation between the eight surrounding voxel centres.
    #[default]
    Trilinear,
}

impl FromStr for Filter {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "nearest" => Ok(Filter::Nearest),
            "trilinear" | "linear" => Ok(Filter::Trilinear),
            other => Err(format!("unknown filter '{other}' (expected nearest or trilinear)")),
        }
    }
}

/// Value and gradient of a reconstructed field at voxel-space points.
pub trait Sampler: Sync {
    /// The reconstructed value at `p_voxel` (clamped into the bounds).
    fn value(&self, p_voxel: Vec3) -> f32;

    /// The geometry of the grid being sampled.
    fn layout(&self) -> GridLayout;

    /// The gradient along the voxel axes, in data units per world unit (central differences
    /// with the spacing, one-sided at the border). Multiply by the geometry's
    /// `D^{-T}` to get the world-space gradient (identity for an axis-aligned volume).
    fn axis_gradient(&self, p_voxel: Vec3) -> Vec3 {
        let g = self.layout();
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
            *o = (self.value(pb) - self.value(pa)) / ((b - a) * g.spacing[axis]);
        }
        Vec3::from(out)
    }
}

/// A borrowed view of a volume's voxels with their dims and spacing.
#[derive(Debug, Clone, Copy)]
pub struct VoxelGrid<'a, T> {
    data: &'a [T],
    dims: [usize; 3],
    /// `dims − 1` as f32: the upper bound of voxel space per axis.
    hi: [f32; 3],
    spacing: [f32; 3],
    /// Index offsets to the next voxel along x, y, z (0 along an axis of one voxel).
    strides: [usize; 3],
    /// Highest lower-corner index per axis for trilinear cells: `max(n − 2, 0)`.
    cell_hi: [usize; 3],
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
            cell_hi: dims.map(|n| n.saturating_sub(2)),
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
        // is 0 and both corners are the same voxel.
        let i = (x as usize).min(g.cell_hi[0]);
        let j = (y as usize).min(g.cell_hi[1]);
        let k = (z as usize).min(g.cell_hi[2]);
        let (fx, fy, fz) = (x - i as f32, y - j as f32, z - k as f32);
        let [sx, sy, sz] = g.strides;
        let base = i + g.dims[0] * (j + g.dims[1] * k);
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::{Volume, VoxelData, VoxelType};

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
    fn nearest_picks_the_closest_voxel() {
        let v = linear_volume([1.0; 3]);
        let s = Nearest(VoxelGrid::new(f32_data(&v), v.geometry()));
        assert_eq!(s.value(Vec3::new(1.4, 2.6, 0.2)), v.value(1, 3, 0));
        assert_eq!(s.value(Vec3::new(-3.0, 9.0, 9.0)), v.value(0, 3, 5));
    }

    #[test]
    fn gradient_is_zero_along_a_single_voxel_axis() {
        let g = Geometry::new([3, 1, 1]).unwrap();
        let v = Volume::new(g, VoxelData::U8(vec![0, 10, 30])).unwrap();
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
