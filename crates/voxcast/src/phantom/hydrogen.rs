//! The probability density of the hydrogen 3d_z² orbital, on [−20, 20]³ Bohr radii.
//!
//! The orbital is n = 3, l = 2, m = 0: the radial function R₃₂ ∝ r² e^(−r/3) times the
//! spherical harmonic Y₂⁰ ∝ 3 cos²θ − 1 (see e.g. D. J. Griffiths, *Introduction to Quantum
//! Mechanics*, §4.2, the hydrogen atom). In Bohr radii, up to normalisation,
//!
//! ψ₃₂₀ ∝ r² e^(−r/3) (3 cos²θ − 1) = (3z² − r²) e^(−r/3),
//!
//! so |ψ|² ∝ (3z² − r²)² e^(−2r/3): two lobes along ±z and a torus in the xy plane, split by
//! the nodal cones cos²θ = 1/3. The maximum is on the z axis at r = 6 (where
//! d/dr [4r⁴ e^(−2r/3)] = 0), with value 4·6⁴·e⁻⁴; dividing by it gives the natural range
//! [0, 1]. On the xy plane the density peaks at a quarter of that, and at the faces of the
//! ±20 cube along z it has fallen to about 1 %.

use super::{axis, sample as sample_grid, Region};
use crate::volume::{VoxelData, VoxelType};

/// Half the width of the sampled cube, in Bohr radii.
pub const HYDROGEN_HALF_WIDTH: f64 = 20.0;

/// |ψ₃₂₀|² at (x, y, z) in Bohr radii, normalised so that its maximum (at (0, 0, ±6)) is 1.
pub fn hydrogen_3dz2(x: f64, y: f64, z: f64) -> f64 {
    // The maximum of (3z² − r²)² e^(−2r/3): 4·6⁴·e⁻⁴ on the z axis at r = 6.
    let peak = 4.0 * 6f64.powi(4) * (-4.0f64).exp();
    let r2 = x * x + y * y + z * z;
    let angular = 3.0 * z * z - r2;
    angular * angular * (-2.0 * r2.sqrt() / 3.0).exp() / peak
}

pub(super) fn sample(n: usize, ty: VoxelType, range: [f64; 2], region: &Region) -> VoxelData {
    let c = axis(n, HYDROGEN_HALF_WIDTH);
    sample_grid(n, ty, range, region, |i, j, k| hydrogen_3dz2(c[i], c[j], c[k]))
}

#[cfg(test)]
mod tests {
    use super::super::{domain_coordinate, Phantom};
    use super::*;

    #[test]
    fn peak_lobes_torus_and_nodes() {
        assert!((hydrogen_3dz2(0.0, 0.0, 6.0) - 1.0).abs() < 1e-12);
        assert!((hydrogen_3dz2(0.0, 0.0, -6.0) - 1.0).abs() < 1e-12);
        assert!(hydrogen_3dz2(0.0, 0.0, 5.9) < 1.0 && hydrogen_3dz2(0.0, 0.0, 6.1) < 1.0);
        // The torus: (−r²)² vs (2r²)² on the axis, a quarter.
        assert!((hydrogen_3dz2(6.0, 0.0, 0.0) - 0.25).abs() < 1e-12);
        assert!((hydrogen_3dz2(0.0, -6.0, 0.0) - 0.25).abs() < 1e-12);
        // On the nodal cone (3z² = r², i.e. z² = (x² + y²)/2) and at the nucleus: zero.
        assert!(hydrogen_3dz2(2.0, 0.0, 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(hydrogen_3dz2(0.0, 0.0, 0.0), 0.0);
        // Symmetric about the z axis and the xy plane.
        let a = hydrogen_3dz2(1.5, 2.5, 3.0);
        assert!((hydrogen_3dz2(2.5, -1.5, -3.0) - a).abs() < 1e-15);
    }

    #[test]
    fn grid_samples_the_function() {
        // n = 41 puts centres on whole Bohr radii, so (0, 0, ±6) is a voxel: i = 20 ± 6.
        let n = 41;
        let v = Phantom::Hydrogen.generate(n, VoxelType::F32).unwrap();
        assert_eq!(domain_coordinate(26, n, HYDROGEN_HALF_WIDTH), 6.0);
        assert!((v.value(20, 20, 26) - 1.0).abs() < 1e-6);
        assert!((v.value(20, 20, 14) - 1.0).abs() < 1e-6);
        assert!((v.value(26, 20, 20) - 0.25).abs() < 1e-6);
        assert!((v.value_range().max - 1.0).abs() < 1e-6);
        let q = Phantom::Hydrogen.generate(n, VoxelType::U8).unwrap();
        assert_eq!(q.value(20, 20, 26), 255.0);
        assert_eq!(q.value(26, 20, 20), 64.0); // round(63.75)
        assert_eq!(q.value(20, 20, 20), 0.0);
    }
}
