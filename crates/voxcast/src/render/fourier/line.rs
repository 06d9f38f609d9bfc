//! Exact line integrals of the trilinear field over short pieces of a ray, in voxel space.
//!
//! Inside one cell the trilinear field restricted to a line is a cubic polynomial in t, so
//! two-point Gauss–Legendre quadrature per cell crossing is exact (up to rounding). The field
//! here is the trilinear interpolation of the voxels extended by zero outside the grid: the
//! field whose spectrum the Fourier projection integrates, which reaches one voxel beyond the
//! bounds `[0, n − 1]` where the ray caster stops.

use glam::DVec3;

use crate::volume::Voxel;

/// The voxels with their dims, zero outside.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ZeroExtended<'a, T> {
    pub voxels: &'a [T],
    pub dims: [usize; 3],
}

impl<T: Voxel> ZeroExtended<'_, T> {
    #[inline]
    fn at(&self, i: i64, j: i64, k: i64) -> f64 {
        let [nx, ny, nz] = self.dims.map(|n| n as i64);
        if i < 0 || j < 0 || k < 0 || i >= nx || j >= ny || k >= nz {
            return 0.0;
        }
        self.voxels[(i + nx * (j + ny * k)) as usize].to_f32() as f64
    }

    /// The trilinear field at `p` (voxel space).
    #[inline]
    pub(crate) fn value(&self, p: DVec3) -> f64 {
        let base = p.floor();
        let f = p - base;
        let (i, j, k) = (base.x as i64, base.y as i64, base.z as i64);
        let mut sum = 0.0;
        for c in 0..8 {
            let (di, dj, dk) = ((c & 1) as i64, ((c >> 1) & 1) as i64, ((c >> 2) & 1) as i64);
            let w = (if di == 1 { f.x } else { 1.0 - f.x })
                * (if dj == 1 { f.y } else { 1.0 - f.y })
                * (if dk == 1 { f.z } else { 1.0 - f.z });
            if w != 0.0 {
                sum += w * self.at(i + di, j + dj, k + dk);
            }
        }
        sum
    }

    /// `∫ f(o + t·d) dt` over `[ta, tb]`, exact for the trilinear field: the interval is cut
    /// where the line crosses a cell face (`breaks` is scratch space) and each piece gets
    /// two-point Gauss–Legendre.
    pub(crate) fn integrate(
        &self,
        o: DVec3,
        d: DVec3,
        ta: f64,
        tb: f64,
        breaks: &mut Vec<f64>,
    ) -> f64 {
        if ta.is_nan() || tb.is_nan() || tb <= ta {
            return 0.0;
        }
        breaks.clear();
        breaks.push(ta);
        breaks.push(tb);
        for a in 0..3 {
            if d[a].abs() < 1e-12 {
                continue;
            }
            let (pa, pb) = (o[a] + ta * d[a], o[a] + tb * d[a]);
            let (lo, hi) = (pa.min(pb), pa.max(pb));
            let mut k = lo.floor() + 1.0;
            while k < hi {
                breaks.push((k - o[a]) / d[a]);
                k += 1.0;
            }
        }
        breaks.sort_by(f64::total_cmp);
        let g = 0.5 / 3f64.sqrt();
        let mut sum = 0.0;
        for w in breaks.windows(2) {
            let (t0, t1) = (w[0], w[1]);
            let h = t1 - t0;
            if h <= 0.0 {
                continue;
            }
            let mid = 0.5 * (t0 + t1);
            let a = self.value(o + (mid - g * h) * d);
            let b = self.value(o + (mid + g * h) * d);
            sum += 0.5 * h * (a + b);
        }
        sum
    }
}

/// The interval `[t0, t1]` (any sign of t) of `o + t·d` inside the box `[lo, hi]` per axis,
/// or `None` when the line misses it.
pub(crate) fn slab(o: DVec3, d: DVec3, lo: DVec3, hi: DVec3) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
    for a in 0..3 {
        if d[a].abs() < 1e-12 {
            if o[a] < lo[a] - 1e-9 || o[a] > hi[a] + 1e-9 {
                return None;
            }
        } else {
            let (ta, tb) = ((lo[a] - o[a]) / d[a], (hi[a] - o[a]) / d[a]);
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
    }
    (t1 >= t0 && t0.is_finite() && t1.is_finite()).then_some((t0, t1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrates_a_trilinear_field_exactly() {
        // f = 1 + i + 2j·k inside a 4×4×4 grid is reproduced exactly by trilinear
        // interpolation; integrate along an oblique segment inside the bounds.
        let dims = [4, 4, 4];
        let voxels: Vec<f32> = (0..64)
            .map(|n| {
                let (i, j, k) = (n % 4, (n / 4) % 4, n / 16);
                1.0 + i as f32 + 2.0 * (j * k) as f32
            })
            .collect();
        let field = ZeroExtended { voxels: &voxels, dims };
        let o = DVec3::new(0.2, 0.1, 0.3);
        let d = DVec3::new(0.7, 0.5, 0.4);
        let (ta, tb) = (0.0, 3.5);
        let got = field.integrate(o, d, ta, tb, &mut Vec::new());
        // Closed form of ∫ 1 + x + 2·y·z along p = o + t·d.
        let f = |t: f64| {
            let (x0, y0, z0) = (o.x, o.y, o.z);
            t + x0 * t
                + 0.5 * d.x * t * t
                + 2.0
                    * (y0 * z0 * t
                        + 0.5 * (y0 * d.z + z0 * d.y) * t * t
                        + d.y * d.z * t * t * t / 3.0)
        };
        let want = f(tb) - f(ta);
        assert!((got - want).abs() < 1e-12 * want.abs(), "{got} vs {want}");
    }

    #[test]
    fn zero_beyond_one_voxel_outside() {
        let voxels = vec![2.0f32; 8];
        let field = ZeroExtended { voxels: &voxels, dims: [2, 2, 2] };
        assert_eq!(field.value(DVec3::new(-1.0, 0.5, 0.5)), 0.0);
        assert!((field.value(DVec3::new(-0.5, 0.5, 0.5)) - 1.0).abs() < 1e-15);
        // Along x through the middle: 1 (ramp up) + 2 (inside) + 1 (ramp down).
        let line = field.integrate(DVec3::new(-2.0, 0.5, 0.5), DVec3::X, 0.0, 5.0, &mut Vec::new());
        assert!((line - 4.0).abs() < 1e-12, "{line}");
        assert_eq!(
            slab(DVec3::new(-2.0, 0.5, 0.5), DVec3::X, DVec3::ZERO, DVec3::ONE),
            Some((2.0, 3.0))
        );
        assert_eq!(slab(DVec3::new(-2.0, 1.5, 0.5), DVec3::X, DVec3::ZERO, DVec3::ONE), None);
    }
}
