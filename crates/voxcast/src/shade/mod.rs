//! Local lighting: Blinn–Phong with the gradient as the surface normal.
//!
//! The light sits at the camera (a headlight), so the light and view directions coincide
//! and the half vector equals the light direction. Lighting is two-sided (the normal is
//! flipped towards the viewer, as VTK's volume mappers do), so
//! `C = C_tf·(k_a + k_d·|N·L|) + k_s·|N·L|^n` (Blinn 1977; Phong 1975).

pub mod normal;

use glam::Vec3;
use serde::{Deserialize, Serialize};

/// Blinn–Phong coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BlinnPhong {
    /// Ambient coefficient k_a.
    pub ambient: f32,
    /// Diffuse coefficient k_d.
    pub diffuse: f32,
    /// Specular coefficient k_s (white light).
    pub specular: f32,
    /// Specular exponent n.
    pub shininess: f32,
}

impl Default for BlinnPhong {
    /// VTK's volume-property defaults as ParaView sets them: 0.2, 0.7, 0.2, 10.
    fn default() -> Self {
        BlinnPhong { ambient: 0.2, diffuse: 0.7, specular: 0.2, shininess: 10.0 }
    }
}

impl BlinnPhong {
    /// True when every coefficient is finite and non-negative.
    pub fn is_valid(&self) -> bool {
        [self.ambient, self.diffuse, self.specular, self.shininess]
            .iter()
            .all(|c| c.is_finite() && *c >= 0.0)
    }

    /// The shaded colour of `rgb` for unit `normal` and unit `light` (towards the light).
    #[inline(always)]
    pub fn shade(&self, rgb: Vec3, normal: Vec3, light: Vec3) -> Vec3 {
        let n_dot_l = normal.dot(light).abs();
        let specular = if self.specular > 0.0 { power(n_dot_l, self.shininess) } else { 0.0 };
        rgb * (self.ambient + self.diffuse * n_dot_l) + Vec3::splat(self.specular * specular)
    }
}

/// `x^n` for x in [0, 1]: by repeated squaring where n is a whole number up to 64 (the
/// usual shininess; a few multiplications instead of `powf`'s exp and log), else `powf`.
#[inline(always)]
pub(crate) fn power(x: f32, n: f32) -> f32 {
    let whole = n as i32;
    if whole as f32 == n && (0..=64).contains(&whole) {
        let (mut base, mut e, mut acc) = (x, whole, 1.0f32);
        while e > 0 {
            if e & 1 == 1 {
                acc *= base;
            }
            base *= base;
            e >>= 1;
        }
        acc
    } else {
        x.powf(n)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn whole_powers_match_powf() {
        for n in [0.0f32, 1.0, 2.0, 5.0, 10.0, 64.0, 2.5, 100.0] {
            for x in [0.0f32, 0.01, 0.3, 0.5, 0.9, 0.999, 1.0] {
                let (a, b) = (super::power(x, n), x.powf(n));
                assert!((a - b).abs() <= 1e-5 * b + 1e-30, "{x}^{n}: {a} vs {b}");
            }
        }
    }

    use super::*;

    #[test]
    fn facing_light_gets_full_diffuse_and_specular() {
        let s = BlinnPhong::default();
        let c = s.shade(Vec3::new(1.0, 0.5, 0.0), Vec3::Z, Vec3::Z);
        assert!((c - Vec3::new(1.1, 0.65, 0.2)).abs().max_element() < 1e-6);
        // Grazing: ambient only.
        let g = s.shade(Vec3::ONE, Vec3::X, Vec3::Z);
        assert!((g - Vec3::splat(0.2)).abs().max_element() < 1e-6);
        // Two-sided.
        assert_eq!(s.shade(Vec3::ONE, -Vec3::Z, Vec3::Z), s.shade(Vec3::ONE, Vec3::Z, Vec3::Z));
    }
}
