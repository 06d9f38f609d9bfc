//! The splatting kernel, its footprint table and the footprint's ellipse in the image.
//!
//! **Kernel.** A 3D Gaussian, isotropic in voxel space (an ellipsoid in world space where the
//! spacing is anisotropic), of standard deviation [`KERNEL_SIGMA`] = 0.6 voxels, cut off at
//! radius [`KERNEL_RADIUS`] = 2 voxels and normalised to integrate to 1 over its ball:
//! `h(x) = C·exp(−|x|²/2σ²)` for `|x| < R`, 0 beyond. On the unit lattice it is nearly a
//! partition of unity: the footprints of one whole sheet of voxels sum to 1 within 0.25 %
//! at every point (measured over axis-aligned and oblique directions), which is what makes a
//! homogeneous interior splat to the ray caster's opacity.
//!
//! **Footprint.** Integrated along a line at distance `r` from its centre the kernel gives
//! `p(r) = C·e^{−r²/2σ²}·∫_{−L}^{L} e^{−s²/2σ²} ds` with `L = √(R² − r²)` (Westover 1990,
//! "Footprint evaluation"). [`FootprintTable`] tabulates `p` over `r²` once (Simpson's rule);
//! its integral over the plane is 1.
//!
//! **In the image.** A ray with voxel-space direction `d` crosses the sheets (planes
//! perpendicular to voxel axis `k`) `1/|d_k|` voxels of `d` apart. A voxel's share of one
//! sheet along the ray is the kernel integrated over the ray parametrised by that axis,
//! `p(r⊥)/|e|` with `e = d/d_k` and `r⊥` the voxel's distance from the ray. For pixel offsets
//! `δ` from the voxel's projected centre, `r⊥²` is a quadratic form in `δ` ([`Ellipse`]): the
//! footprint is an ellipse in the image, the same for every voxel of an orthographic view,
//! scaled by the depth for a perspective one.

use glam::DVec3;

/// The kernel's standard deviation, in voxels.
pub const KERNEL_SIGMA: f64 = 0.6;
/// The kernel's radius (where it is cut off), in voxels.
pub const KERNEL_RADIUS: f64 = 2.0;

/// Entries of the footprint table, at equal steps of `r²` over `[0, R²]`.
const ENTRIES: usize = 1024;

/// The kernel's line integral `p(r)` at equal steps of `r²` over `[0, R²]`, interpolated
/// linearly.
#[derive(Debug, Clone)]
pub struct FootprintTable {
    entries: Vec<f32>,
    /// Entries per unit of `r²`.
    scale: f32,
}

impl Default for FootprintTable {
    fn default() -> Self {
        FootprintTable::new()
    }
}

/// Simpson's rule for `f` over `[a, b]` with `n` (even) intervals.
fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    let h = (b - a) / n as f64;
    let inner: f64 = (1..n).map(|i| f(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 }).sum();
    (f(a) + inner + f(b)) * h / 3.0
}

impl FootprintTable {
    /// Tabulates the footprint of the kernel of [`KERNEL_SIGMA`] and [`KERNEL_RADIUS`].
    pub fn new() -> FootprintTable {
        let (sigma, radius) = (KERNEL_SIGMA, KERNEL_RADIUS);
        let g = |r2: f64| (-r2 / (2.0 * sigma * sigma)).exp();
        // C: the Gaussian's mass inside the ball, 4π ∫₀^R ρ² g(ρ²) dρ.
        let mass = 4.0 * std::f64::consts::PI * simpson(|r| r * r * g(r * r), 0.0, radius, 2048);
        let c = 1.0 / mass;
        let r2_max = radius * radius;
        let entries = (0..ENTRIES)
            .map(|e| {
                let r2 = r2_max * e as f64 / (ENTRIES - 1) as f64;
                let half = (r2_max - r2).max(0.0).sqrt();
                let along = 2.0 * simpson(|s| g(s * s), 0.0, half, 256);
                (c * g(r2) * along) as f32
            })
            .collect();
        FootprintTable { entries, scale: ((ENTRIES - 1) as f64 / r2_max) as f32 }
    }

    /// `p` at squared distance `r2` (voxels²); 0 at and beyond the radius.
    #[inline(always)]
    pub fn at(&self, r2: f32) -> f32 {
        let x = r2 * self.scale;
        let last = ENTRIES - 1;
        if x.is_nan() || x >= last as f32 {
            return 0.0;
        }
        let i = x as usize;
        let f = x - i as f32;
        let (a, b) = (self.entries[i], self.entries[i + 1]);
        a + (b - a) * f
    }

    /// The table's integral over the plane, `2π ∫ p(r) r dr = π ∫ p d(r²)` (trapezoids over
    /// the entries, as [`FootprintTable::at`] interpolates them): 1 for a normalised kernel.
    pub fn integral(&self) -> f64 {
        let h = 1.0 / self.scale as f64;
        let inner: f64 = self.entries[1..ENTRIES - 1].iter().map(|&e| e as f64).sum();
        let ends = 0.5 * (self.entries[0] as f64 + self.entries[ENTRIES - 1] as f64);
        std::f64::consts::PI * h * (inner + ends)
    }
}

/// A voxel's footprint in the image: `r⊥² = qxx·δx² + 2·qxy·δx·δy + qyy·δy²` for pixel
/// offsets `δ` from its projected centre, its bounding box and its weight scale `1/|e|`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Ellipse {
    pub qxx: f32,
    /// Twice the cross term.
    pub qxy2: f32,
    pub qyy: f32,
    /// Half extents of the bounding box of `r⊥ < R`, pixels.
    pub half: [f64; 2],
    /// `|d_k| / |d|`: the weight of a unit line integral in one sheet.
    pub scale: f32,
}

impl Ellipse {
    /// The footprint for pixel steps `du`, `dv` and ray direction `d` (all voxel space) with
    /// sheets perpendicular to `axis`; `None` when the view is degenerate.
    pub fn new(du: DVec3, dv: DVec3, d: DVec3, axis: usize) -> Option<Ellipse> {
        let length = d.length();
        if length.is_nan() || length <= 0.0 || d[axis] == 0.0 {
            return None;
        }
        let unit = d / length;
        let u = du - du.dot(unit) * unit;
        let v = dv - dv.dot(unit) * unit;
        let (qxx, qxy, qyy) = (u.dot(u), u.dot(v), v.dot(v));
        let det = qxx * qyy - qxy * qxy;
        if !(det > 0.0 && det.is_finite()) {
            return None;
        }
        let r = KERNEL_RADIUS;
        Some(Ellipse {
            qxx: qxx as f32,
            qxy2: (2.0 * qxy) as f32,
            qyy: qyy as f32,
            half: [r * (qyy / det).sqrt(), r * (qxx / det).sqrt()],
            scale: (d[axis].abs() / length) as f32,
        })
    }

    /// The same footprint with pixel steps `factor` times as long (a perspective voxel at
    /// depth `factor`).
    pub fn scaled(&self, factor: f64) -> Ellipse {
        let f2 = (factor * factor) as f32;
        Ellipse {
            qxx: self.qxx * f2,
            qxy2: self.qxy2 * f2,
            qyy: self.qyy * f2,
            half: self.half.map(|h| h / factor),
            scale: self.scale,
        }
    }

    /// `r⊥²` at pixel offset `(dx, dy)`.
    #[inline(always)]
    pub fn distance2(&self, dx: f32, dy: f32) -> f32 {
        (self.qxx * dx + self.qxy2 * dy) * dx + self.qyy * dy * dy
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_integrates_to_one() {
        let table = FootprintTable::new();
        assert!((table.integral() - 1.0).abs() < 1e-5, "{}", table.integral());
        // Away from the cut-off the footprint is the 2D Gaussian of the same σ, scaled by
        // the kernel's mass inside the ball.
        let s2 = KERNEL_SIGMA * KERNEL_SIGMA;
        let ratio = table.at(0.0) as f64 / (1.0 / (2.0 * std::f64::consts::PI * s2));
        assert!(ratio > 1.0 && ratio < 1.02, "{ratio}");
        assert_eq!(table.at((KERNEL_RADIUS * KERNEL_RADIUS) as f32), 0.0);
        assert_eq!(table.at(f32::NAN), 0.0);
    }

    /// The footprints of a whole sheet sum to 1 (within the stated 0.25 %) wherever a ray
    /// crosses it, for axis-aligned and oblique rays.
    #[test]
    fn a_sheet_of_footprints_is_a_partition_of_unity() {
        let table = FootprintTable::new();
        let mut worst = 0.0f64;
        for d in [DVec3::Z, DVec3::new(0.5, 0.3, 0.81), DVec3::new(0.57, 0.0, 0.82)] {
            let unit = d.normalize();
            let e = d.length() / d.z.abs();
            for (a, b) in [(0.0, 0.0), (0.25, 0.0), (0.5, 0.5), (0.1, 0.7), (0.33, 0.5)] {
                let mut sum = 0.0f64;
                for i in -5..=5 {
                    for j in -5..=5 {
                        let w = DVec3::new(a - i as f64, b - j as f64, 0.0);
                        let r2 = w.length_squared() - w.dot(unit).powi(2);
                        sum += table.at(r2 as f32) as f64 / e;
                    }
                }
                worst = worst.max((sum - 1.0).abs());
            }
        }
        assert!(worst < 0.0025, "worst deviation {worst}");
    }

    #[test]
    fn the_ellipse_is_the_perpendicular_distance() {
        let (du, dv, d) =
            (DVec3::new(1.0, 0.0, 0.2), DVec3::new(0.0, 0.5, 0.0), DVec3::new(0.3, 0.1, 1.0));
        let e = Ellipse::new(du, dv, d, 2).unwrap();
        let unit = d.normalize();
        for (dx, dy) in [(1.0, 0.0), (0.5, -2.0), (-1.5, 1.25)] {
            let w = dx * du + dy * dv;
            let want = w.length_squared() - w.dot(unit).powi(2);
            assert!((e.distance2(dx as f32, dy as f32) as f64 - want).abs() < 1e-5);
        }
        // The box touches the ellipse r⊥ = R.
        let (hx, hy) = (e.half[0], e.half[1]);
        let r2 = (KERNEL_RADIUS * KERNEL_RADIUS) as f32;
        let min_on_edge = (-100..=100)
            .map(|s| e.distance2(hx as f32, (s as f64 / 100.0 * hy) as f32))
            .fold(f32::INFINITY, f32::min);
        assert!((min_on_edge - r2).abs() < 1e-3 * r2, "{min_on_edge}");
        let s = e.scaled(2.0);
        assert!((s.distance2(0.5, 0.25) - e.distance2(1.0, 0.5)).abs() < 1e-6);
        assert!(Ellipse::new(du, dv, DVec3::new(1.0, 0.0, 0.0), 2).is_none());
    }
}
