//! The Marschner–Lobb test signal on [−1, 1]³.
//!
//! S. R. Marschner and R. J. Lobb, "An evaluation of reconstruction filters for volume
//! rendering", Proc. IEEE Visualization '94, pp. 100–107:
//!
//! ρ(x, y, z) = (1 − sin(πz/2) + α(1 + ρ_r(√(x² + y²)))) / (2(1 + α)),
//! ρ_r(r) = cos(2π f_M cos(πr/2)),
//!
//! with α = 0.25 and f_M = 6. The values lie in [0, 1]: 1 where z = −1 and ρ_r = 1, 0 where
//! z = 1 and ρ_r = −1. Most of its energy is below the Nyquist rate of a 41³ sampling, but not
//! all, which is what makes it a test of reconstruction filters.

use std::f64::consts::PI;

use super::{axis, sample as sample_grid, Region};
use crate::volume::{VoxelData, VoxelType};

/// The weight α of the radial term.
pub const ML_ALPHA: f64 = 0.25;
/// The frequency f_M of the radial term.
pub const ML_FREQUENCY: f64 = 6.0;

/// The Marschner–Lobb function ρ(x, y, z), in [0, 1] on [−1, 1]³.
pub fn marschner_lobb(x: f64, y: f64, z: f64) -> f64 {
    combine(axial(z), radial((x * x + y * y).sqrt()))
}

/// 1 − sin(πz/2).
fn axial(z: f64) -> f64 {
    1.0 - (PI * z / 2.0).sin()
}

/// α(1 + ρ_r(r)), ρ_r(r) = cos(2π f_M cos(πr/2)).
fn radial(r: f64) -> f64 {
    ML_ALPHA * (1.0 + (2.0 * PI * ML_FREQUENCY * (PI * r / 2.0).cos()).cos())
}

fn combine(axial: f64, radial: f64) -> f64 {
    (axial + radial) / (2.0 * (1.0 + ML_ALPHA))
}

pub(super) fn sample(n: usize, ty: VoxelType, range: [f64; 2], region: &Region) -> VoxelData {
    let c = axis(n, 1.0);
    // The radial term depends on (x, y) only and the axial term on z only: tabulate both, so
    // that a voxel costs one addition (the same operations as `marschner_lobb`, bit for bit).
    let axial: Vec<f64> = c.iter().map(|&z| axial(z)).collect();
    let radial: Vec<f64> = (0..n * n)
        .map(|ij| {
            let (x, y) = (c[ij % n], c[ij / n]);
            radial((x * x + y * y).sqrt())
        })
        .collect();
    sample_grid(n, ty, range, region, |i, j, k| combine(axial[k], radial[i + n * j]))
}

#[cfg(test)]
mod tests {
    use super::super::{domain_coordinate, Phantom};
    use super::*;

    /// The formula written out once more, independently of the helpers above.
    fn reference(x: f64, y: f64, z: f64) -> f64 {
        let (alpha, f_m) = (0.25, 6.0);
        let rho_r = |r: f64| (2.0 * PI * f_m * (PI * r / 2.0).cos()).cos();
        (1.0 - (PI * z / 2.0).sin() + alpha * (1.0 + rho_r((x * x + y * y).sqrt())))
            / (2.0 * (1.0 + alpha))
    }

    #[test]
    fn known_points() {
        // Origin: (1 + 0.25 · (1 + cos 12π)) / 2.5 = 0.6.
        assert!((marschner_lobb(0.0, 0.0, 0.0) - 0.6).abs() < 1e-12);
        // z = −1 on the axis: (2 + 0.5) / 2.5 = 1; z = 1: 0.5 / 2.5 = 0.2.
        assert!((marschner_lobb(0.0, 0.0, -1.0) - 1.0).abs() < 1e-12);
        assert!((marschner_lobb(0.0, 0.0, 1.0) - 0.2).abs() < 1e-12);
        // r = 1: cos(π/2) = 0, ρ_r = 1, same as the axis.
        assert!((marschner_lobb(1.0, 0.0, 0.0) - 0.6).abs() < 1e-12);
        // r = 2/3·… where cos(πr/2) = 1/12: ρ_r = cos(π) = −1, value (1 + 0) / 2.5 = 0.4.
        let r = 2.0 / PI * (1.0f64 / 12.0).acos();
        assert!((marschner_lobb(0.0, r, 0.0) - 0.4).abs() < 1e-12);
        for (x, y, z) in [(0.3, -0.7, 0.2), (-0.9, 0.1, -0.4), (0.5, 0.5, 0.5)] {
            assert!((marschner_lobb(x, y, z) - reference(x, y, z)).abs() < 1e-12);
        }
    }

    #[test]
    fn f32_voxels_equal_the_formula() {
        let n = 41;
        let v = Phantom::MarschnerLobb.generate(n, VoxelType::F32).unwrap();
        assert!((v.value(20, 20, 20) - 0.6).abs() < 1e-6);
        let c = |t| domain_coordinate(t, n, 1.0);
        for k in 0..n {
            for (i, j) in [(0, 0), (3, 17), (20, 20), (40, 7), (29, 33)] {
                let expected = reference(c(i), c(j), c(k));
                assert!((v.value(i, j, k) as f64 - expected).abs() < 1e-6, "({i}, {j}, {k})");
            }
        }
    }

    #[test]
    fn u8_voxels_are_rounded_255_f() {
        let n = 32;
        let v = Phantom::MarschnerLobb.generate(n, VoxelType::U8).unwrap();
        let c = |t| domain_coordinate(t, n, 1.0);
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let f = marschner_lobb(c(i), c(j), c(k));
                    assert_eq!(v.value(i, j, k), (255.0 * f).round() as f32, "({i}, {j}, {k})");
                }
            }
        }
    }

    #[test]
    fn u16_and_i16_use_their_full_range() {
        let n = 21; // voxel 10 is the origin
        let u = Phantom::MarschnerLobb.generate(n, VoxelType::U16).unwrap();
        let s = Phantom::MarschnerLobb.generate(n, VoxelType::I16).unwrap();
        assert_eq!(u.value(10, 10, 10), (65535.0f64 * 0.6).round() as f32);
        assert_eq!(s.value(10, 10, 10), (32767.0f64 * 0.6).round() as f32);
        assert_eq!(u.value(10, 10, 0), 65535.0); // z = −1 on the axis: 1
    }
}
