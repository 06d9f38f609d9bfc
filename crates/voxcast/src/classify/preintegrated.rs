//! Pre-integrated classification (Engel, Kraus and Ertl, "High-Quality Pre-Integrated Volume
//! Rendering Using Hardware-Accelerated Pixel Shading", 2001).
//!
//! Between two samples the value is taken to vary linearly from the front value `s_f` to the
//! back value `s_b`. The table holds, for each pair, the slab's opacity and associated
//! colour integrated along the segment of length Δs:
//!
//!   α = 1 − exp(−∫₀^Δs κ(s(x)) dx),  C = ∫₀^Δs C(s(x)) κ(s(x)) exp(−∫₀^x κ) dx,
//!
//! with κ = −ln(1 − α_tf)/unit_distance (docs/conventions.md, "Transfer functions"). The
//! integrals are evaluated by compositing `m` equal sub-slabs, `m` growing with |s_b − s_f| so
//! that every transfer-function feature between the two values is crossed (one sub-slab per
//! fine-table entry passed). A constant transfer function gives exactly the post-classified
//! slab `1 − (1 − α)^(Δs/unit)`.

use glam::Vec4;

use super::lut::TransferLut;
use super::TransferFunction;

/// Entries per axis of the pre-integration table.
pub const PREINTEGRATED_ENTRIES: usize = 256;

/// Entries of the fine table the integrals are sampled from.
const FINE_ENTRIES: usize = 1024;

/// Opacities are kept below 1 so that κ stays finite.
const MAX_ALPHA: f32 = 1.0 - 1e-6;

/// The slab table over (front value, back value).
#[derive(Debug, Clone)]
pub struct PreintegratedLut {
    lo: f32,
    scale: f32,
    last: usize,
    n: usize,
    /// Associated rgb and opacity, front-major: `table[front · n + back]`.
    table: Vec<Vec4>,
}

impl PreintegratedLut {
    /// Integrates `tf` over `[lo, hi]` for slabs `length / unit_distance` units thick.
    pub fn bake(tf: &TransferFunction, lo: f64, hi: f64, thickness: f64) -> PreintegratedLut {
        let n = PREINTEGRATED_ENTRIES;
        let hi = if hi > lo { hi } else { lo + 1.0 };
        // Fine table of (straight colour, κ·unit) without step correction.
        let fine = TransferLut::bake(tf, lo, hi, FINE_ENTRIES, 1.0);
        let fine_step = (hi - lo) / (FINE_ENTRIES - 1) as f64;
        let extinction = |v: f64| -> (Vec4, f64) {
            let e = fine.lookup(v as f32);
            let alpha = e.w.min(MAX_ALPHA) as f64;
            (e, -(1.0 - alpha).ln())
        };
        let step = (hi - lo) / (n - 1) as f64;
        let mut table = Vec::with_capacity(n * n);
        for f in 0..n {
            let sf = lo + f as f64 * step;
            for b in 0..n {
                let sb = lo + b as f64 * step;
                let subslabs =
                    (((sb - sf).abs() / fine_step).ceil() as usize).clamp(1, FINE_ENTRIES);
                let h = thickness / subslabs as f64;
                let (mut c, mut a) = ([0.0f64; 3], 0.0f64);
                for m in 0..subslabs {
                    let s = sf + (sb - sf) * (m as f64 + 0.5) / subslabs as f64;
                    let (e, kappa) = extinction(s);
                    let am = 1.0 - (-kappa * h).exp();
                    let w = (1.0 - a) * am;
                    c[0] += w * e.x as f64;
                    c[1] += w * e.y as f64;
                    c[2] += w * e.z as f64;
                    a += w;
                }
                table.push(Vec4::new(c[0] as f32, c[1] as f32, c[2] as f32, a as f32));
            }
        }
        PreintegratedLut { lo: lo as f32, scale: (1.0 / step) as f32, last: n - 1, n, table }
    }

    /// Associated colour (xyz) and opacity (w) of the slab from `front` to `back`, bilinear
    /// between table entries.
    #[inline(always)]
    pub fn lookup(&self, front: f32, back: f32) -> Vec4 {
        let index = |v: f32| {
            let x = ((v - self.lo) * self.scale).max(0.0).min(self.last as f32);
            let i = (x as usize).min(self.last.saturating_sub(1));
            (i, x - i as f32)
        };
        let (i, fi) = index(front);
        let (j, fj) = index(back);
        let at = |a: usize, b: usize| self.table[a * self.n + b];
        let top = at(i, j) + (at(i, j + 1) - at(i, j)) * fj;
        let bottom = at(i + 1, j) + (at(i + 1, j + 1) - at(i + 1, j)) * fj;
        top + (bottom - top) * fi
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classify::lut::corrected_opacity;
    use crate::classify::{ColorPoint, OpacityPoint};

    #[test]
    fn constant_tf_equals_post_classification() {
        let tf = TransferFunction::new(
            vec![ColorPoint { value: 0.0, rgb: [0.25, 0.5, 1.0] }],
            vec![OpacityPoint { value: 0.0, alpha: 0.3 }],
        )
        .unwrap();
        let lut = PreintegratedLut::bake(&tf, 0.0, 255.0, 0.5);
        let alpha = corrected_opacity(0.3, 0.5);
        for (f, b) in [(0.0, 0.0), (10.0, 200.0), (255.0, 3.5)] {
            let e = lut.lookup(f, b);
            assert!((e.w - alpha).abs() < 1e-6, "{e}");
            assert!((e.x - 0.25 * alpha).abs() < 1e-6 && (e.z - alpha).abs() < 1e-6, "{e}");
        }
    }

    #[test]
    fn a_narrow_peak_between_samples_is_not_missed() {
        // Opaque only in 100..102: a slab from 0 to 255 crosses it.
        let tf = TransferFunction::new(
            vec![ColorPoint { value: 0.0, rgb: [1.0, 1.0, 1.0] }],
            vec![
                OpacityPoint { value: 99.0, alpha: 0.0 },
                OpacityPoint { value: 101.0, alpha: 0.9 },
                OpacityPoint { value: 103.0, alpha: 0.0 },
            ],
        )
        .unwrap();
        let lut = PreintegratedLut::bake(&tf, 0.0, 255.0, 1.0);
        assert!(lut.lookup(0.0, 255.0).w > 0.005);
        assert_eq!(lut.lookup(0.0, 50.0).w, 0.0);
        // Direction matters for colour only through attenuation; opacity is symmetric.
        assert!((lut.lookup(0.0, 255.0).w - lut.lookup(255.0, 0.0).w).abs() < 1e-6);
    }
}
