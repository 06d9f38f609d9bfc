//! The 3D Shepp–Logan head phantom: a sum of ten uniform ellipsoids on [−1, 1]³.
//!
//! f(p) = Σₑ Aₑ · [p inside ellipsoid e], where p is inside e when, with d = p − centre and
//! d rotated by −φ about z (x′ = dx cos φ + dy sin φ, y′ = −dx sin φ + dy cos φ, z′ = dz),
//! (x′/a)² + (y′/b)² + (z′/c)² ≤ 1. The ellipsoid's own x axis thus points at angle φ
//! counter-clockwise from +x in the xy plane.
//!
//! **Geometry** (centres, semi-axes, angles): the 3D extension of Shepp and Logan's head in
//! A. C. Kak and M. Slaney, *Principles of Computerized Tomographic Imaging*, IEEE Press, 1988,
//! ch. 3 (the 3D table, p. 102). **Densities**: the high-contrast values of Yu, Ye and Wang,
//! "Katsevich-type algorithms for variable radius spiral cone-beam CT", Proc. SPIE 5535
//! (2004), which apply Toft's modification (P. Toft, *The Radon Transform*, 1996: 2 → 1,
//! −0.98 → −0.8, ±0.02 → ±0.2, 0.01 → 0.1) to Kak and Slaney's densities so that the inner
//! structures are visible. The table was checked against three independent transcriptions:
//! `kak_slaney()` and `yu_ye_wang()` of tsadakane/sl3d (`sl3d.py`), the `yu_ye_wang` table of
//! a phantom3d.m derivative of M. Schabel's MATLAB code, and the `DSLP` table of Sparco's
//! `ellipsoids.m` (van den Berg and Friedlander; Yu, Zhao and Wang's differentiable phantom,
//! the same except for the second ellipsoid's axes). Centres are centres: the ellipsoid is
//! translated, then rotated about its own centre (as sl3d does for this table).
//!
//! The values are: 0 outside the head, 1 in the skull, 0.2 in the brain, 0 in the ventricles
//! and the dark spot above them, and 0.3 to 0.6 in the small bright features; so the natural
//! range is [0, 1].

use super::{axis, sample_rows, Region};
use crate::volume::{VoxelData, VoxelType};

/// One ellipsoid of the phantom: a uniform density added inside it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipsoid {
    /// Centre (x0, y0, z0) in the [−1, 1]³ domain.
    pub center: [f64; 3],
    /// Semi-axes (a, b, c) along the ellipsoid's own x, y and z axes.
    pub semi_axes: [f64; 3],
    /// Rotation about z, in degrees, counter-clockwise from +x.
    pub phi_degrees: f64,
    /// The density added inside.
    pub density: f64,
}

const fn ellipsoid(center: [f64; 3], semi_axes: [f64; 3], phi: f64, density: f64) -> Ellipsoid {
    Ellipsoid { center, semi_axes, phi_degrees: phi, density }
}

/// The ten ellipsoids: Kak and Slaney's 3D geometry with Yu, Ye and Wang's densities.
#[rustfmt::skip]
pub const SHEPP_LOGAN_ELLIPSOIDS: [Ellipsoid; 10] = [
    //         centre                  semi-axes               φ°     density
    ellipsoid([ 0.00,  0.000,  0.000], [0.6900, 0.920, 0.900],   0.0,  1.0), // skull
    ellipsoid([ 0.00,  0.000,  0.000], [0.6624, 0.874, 0.880],   0.0, -0.8), // brain
    ellipsoid([-0.22,  0.000, -0.250], [0.4100, 0.160, 0.210], 108.0, -0.2), // ventricles
    ellipsoid([ 0.22,  0.000, -0.250], [0.3100, 0.110, 0.220],  72.0, -0.2),
    ellipsoid([ 0.00,  0.350, -0.250], [0.2100, 0.250, 0.500],   0.0,  0.2),
    ellipsoid([ 0.00,  0.100, -0.250], [0.0460, 0.046, 0.046],   0.0,  0.2),
    ellipsoid([-0.08, -0.650, -0.250], [0.0460, 0.023, 0.020],   0.0,  0.1),
    ellipsoid([ 0.06, -0.650, -0.250], [0.0460, 0.023, 0.020],  90.0,  0.1),
    ellipsoid([ 0.06, -0.105,  0.625], [0.0560, 0.040, 0.100],  90.0,  0.2),
    ellipsoid([ 0.00,  0.100,  0.625], [0.0560, 0.056, 0.100],   0.0, -0.2),
];

/// The natural range of the phantom (outside and ventricles 0, skull 1).
pub(super) const RANGE: [f64; 2] = [0.0, 1.0];

/// The phantom's value at (x, y, z) in [−1, 1]³. Convenient for single points; it prepares
/// the ellipsoids on every call, so loops should generate a volume instead.
pub fn shepp_logan(x: f64, y: f64, z: f64) -> f64 {
    Prepared::new().at(x, y, z)
}

/// An ellipsoid ready for point tests: its rotation, inverse squared semi-axes and density
/// in tenths.
struct Form {
    center: [f64; 3],
    cos: f64,
    sin: f64,
    inv_sq: [f64; 3],
    tenths: f64,
}

impl Form {
    /// Whether (x, y, z) is inside (boundary included).
    #[inline]
    fn contains(&self, x: f64, y: f64, z: f64) -> bool {
        let (dx, dy, dz) = (x - self.center[0], y - self.center[1], z - self.center[2]);
        let u = dx * self.cos + dy * self.sin;
        let v = -dx * self.sin + dy * self.cos;
        u * u * self.inv_sq[0] + v * v * self.inv_sq[1] + dz * dz * self.inv_sq[2] <= 1.0
    }

    /// An x interval that holds every x with (x, y, z) inside, slightly too wide; `None` when
    /// the line misses the (slightly inflated) ellipsoid. Along the line the quadric is
    /// p·dx² + q·dx + r ≤ 1 in dx = x − x0.
    fn x_span(&self, y: f64, z: f64) -> Option<[f64; 2]> {
        const SLACK: f64 = 1e-9;
        let (dy, dz) = (y - self.center[1], z - self.center[2]);
        let [ia, ib, ic] = self.inv_sq;
        let (c, s) = (self.cos, self.sin);
        let p = c * c * ia + s * s * ib;
        let q = 2.0 * dy * c * s * (ia - ib);
        let r = dy * dy * (s * s * ia + c * c * ib) + dz * dz * ic - (1.0 + SLACK);
        let discriminant = q * q - 4.0 * p * r;
        if discriminant < 0.0 {
            return None;
        }
        let root = discriminant.sqrt();
        let x0 = self.center[0];
        Some([x0 + (-q - root) / (2.0 * p), x0 + (-q + root) / (2.0 * p)])
    }
}

struct Prepared([Form; 10]);

impl Prepared {
    fn new() -> Prepared {
        Prepared(SHEPP_LOGAN_ELLIPSOIDS.map(|e| {
            let (sin, cos) = e.phi_degrees.to_radians().sin_cos();
            let tenths = (e.density * 10.0).round();
            debug_assert!((tenths - e.density * 10.0).abs() < 1e-9, "densities are tenths");
            Form { center: e.center, cos, sin, inv_sq: e.semi_axes.map(|s| 1.0 / (s * s)), tenths }
        }))
    }

    /// The sum of the densities of the ellipsoids holding (x, y, z). Every density is a whole
    /// number of tenths, so the sum is formed exactly in tenths and divided once: a voxel
    /// holds the f64 nearest to its table sum (0, not 1 − 0.8 − 0.2 ≈ −6·10⁻¹⁷).
    #[inline]
    fn at(&self, x: f64, y: f64, z: f64) -> f64 {
        let tenths: f64 = self.0.iter().filter(|e| e.contains(x, y, z)).map(|e| e.tenths).sum();
        tenths / 10.0
    }

    /// The values of one row, (x = `c[i]`, y, z) for every i: each ellipsoid is point-tested
    /// only over the voxels of its x span, which gives the same values as [`Prepared::at`].
    fn row(&self, c: &[f64], y: f64, z: f64, out: &mut [f64]) {
        out.fill(0.0);
        let n = c.len();
        let index = |x: f64| (x + 1.0) * (n - 1) as f64 / 2.0;
        for e in &self.0 {
            let Some([lo, hi]) = e.x_span(y, z) else { continue };
            let first = (index(lo).floor() - 1.0).max(0.0) as usize;
            let last = ((index(hi).ceil() + 1.0).max(0.0) as usize).min(n - 1);
            for i in first..=last {
                if e.contains(c[i], y, z) {
                    out[i] += e.tenths;
                }
            }
        }
        for v in out.iter_mut() {
            *v /= 10.0;
        }
    }
}

pub(super) fn sample(n: usize, ty: VoxelType, range: [f64; 2], region: &Region) -> VoxelData {
    let phantom = Prepared::new();
    let c = axis(n, 1.0);
    sample_rows(n, ty, range, region, |j, k, out| phantom.row(&c, c[j], c[k], out))
}

#[cfg(test)]
mod tests {
    use super::super::{domain_coordinate, Phantom};
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn table_sums_at_known_points() {
        // Centre of the head: skull + brain = 1 − 0.8.
        assert!(close(shepp_logan(0.0, 0.0, 0.0), 0.2));
        // In the skull shell only (inside a = 0.92 along y, outside b = 0.874).
        assert!(close(shepp_logan(0.0, 0.9, 0.0), 1.0));
        // Outside the head.
        assert!(close(shepp_logan(0.0, 0.95, 0.0), 0.0));
        assert!(close(shepp_logan(1.0, 1.0, 1.0), 0.0));
        // Centres of the ventricles: 1 − 0.8 − 0.2.
        assert!(close(shepp_logan(-0.22, 0.0, -0.25), 0.0));
        assert!(close(shepp_logan(0.22, 0.0, -0.25), 0.0));
        // The small ellipsoids: 0.2 plus their own density.
        assert!(close(shepp_logan(-0.08, -0.65, -0.25), 0.3));
        assert!(close(shepp_logan(0.06, -0.65, -0.25), 0.3));
        assert!(close(shepp_logan(0.06, -0.105, 0.625), 0.4));
        assert!(close(shepp_logan(0.0, 0.1, 0.625), 0.0));
        // Ellipsoids 5 and 6 overlap below the centre of 5: 0.2 + 0.2 + 0.2.
        assert!(close(shepp_logan(0.0, 0.12, -0.25), 0.6));
        assert!(close(shepp_logan(0.0, 0.35, -0.25), 0.4));
    }

    #[test]
    fn ventricles_are_rotated_counter_clockwise() {
        // Ellipsoid 3's long semi-axis (0.41) points at 108° from +x: 0.4 along it is inside,
        // 0.19 along +x (its short axis 0.16 lies there) is outside.
        let (s, c) = 108f64.to_radians().sin_cos();
        assert!(close(shepp_logan(-0.22 + 0.4 * c, 0.4 * s, -0.25), 0.0));
        assert!(close(shepp_logan(-0.22 - 0.4 * c, -0.4 * s, -0.25), 0.0));
        assert!(close(shepp_logan(-0.22 - 0.19, 0.0, -0.25), 0.2));
        // Mirrored at 72° for ellipsoid 4.
        let (s, c) = 72f64.to_radians().sin_cos();
        assert!(close(shepp_logan(0.22 + 0.3 * c, 0.3 * s, -0.25), 0.0));
        assert!(close(shepp_logan(0.22 + 0.14, 0.0, -0.25), 0.2));
    }

    #[test]
    fn grid_voxels_match_the_table() {
        // n = 201 puts voxel centres on multiples of 0.01.
        let n = 201;
        let v = Phantom::SheppLogan.generate(n, VoxelType::F32).unwrap();
        let at = |x: f64, y: f64, z: f64| {
            let idx = |t: f64| ((t + 1.0) * 100.0).round() as usize;
            let (i, j, k) = (idx(x), idx(y), idx(z));
            assert!((domain_coordinate(i, n, 1.0) - x).abs() < 1e-12);
            v.value(i, j, k) as f64
        };
        assert!((at(0.0, 0.0, 0.0) - 0.2).abs() < 1e-6);
        assert!((at(0.0, 0.9, 0.0) - 1.0).abs() < 1e-6);
        assert_eq!(at(-0.22, 0.0, -0.25), 0.0); // exactly: densities are summed in tenths
        assert!((at(0.06, -0.65, -0.25) - 0.3).abs() < 1e-6);
        assert!((at(1.0, 1.0, 1.0)).abs() < 1e-6);
        let r = v.value_range();
        assert_eq!((r.min, r.max), (0.0, 1.0));

        let q = Phantom::SheppLogan.generate(n, VoxelType::U8).unwrap();
        assert_eq!(q.value(100, 190, 100), 255.0); // skull, y = 0.9
        assert_eq!(q.value(100, 100, 100), 51.0); // brain, 0.2 · 255
        assert_eq!(q.value(0, 0, 0), 0.0);
    }

    #[test]
    fn row_spans_give_the_point_test_everywhere() {
        // The span-limited row sampler must agree with the plain point test at every voxel,
        // boundaries included, for even and odd sizes.
        let phantom = Prepared::new();
        for n in [2, 3, 24, 65, 100] {
            let c = axis(n, 1.0);
            let mut row = vec![f64::NAN; n];
            for k in 0..n {
                for j in 0..n {
                    phantom.row(&c, c[j], c[k], &mut row);
                    for i in 0..n {
                        assert_eq!(row[i], phantom.at(c[i], c[j], c[k]), "n {n} ({i}, {j}, {k})");
                    }
                }
            }
        }
        let n = 24;
        let v = Phantom::SheppLogan.generate(n, VoxelType::F32).unwrap();
        let c = |t| domain_coordinate(t, n, 1.0);
        for (i, j, k) in [(0, 0, 0), (11, 12, 8), (5, 17, 20), (12, 3, 9), (23, 23, 23)] {
            assert_eq!(v.value(i, j, k), shepp_logan(c(i), c(j), c(k)) as f32);
        }
    }
}
