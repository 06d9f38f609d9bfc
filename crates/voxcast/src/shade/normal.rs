//! Quantised gradient directions and the per-frame shading table (Lacroute and Levoy 1994,
//! §4.2: "the normal vector is quantised and used as an index into a shading table").
//!
//! Shading is two-sided (`|N·L|`), so a normal and its opposite shade alike: a normal is
//! folded onto the hemisphere `z ≥ 0` and stored in the hemi-octahedral map (Cigolle et al.,
//! "A survey of efficient representations for independent unit vectors", JCGT 2014) on a
//! 255 × 255 grid. The grid spacing is 2/254 in map coordinates, so a decoded direction is
//! within about 0.5° of the true one (measured over a sweep in the tests: 0.53° at worst,
//! where the map is most compressed).

use glam::Vec3;
use rayon::prelude::*;

use crate::shade::BlinnPhong;

/// The normal index of a voxel whose gradient vanished (shown unshaded, as the ray caster
/// does) or whose normal was not computed.
pub const NO_NORMAL: u16 = u16::MAX;

/// Levels per axis of the hemi-octahedral grid.
const LEVELS: u16 = 255;

/// The index of the direction of `n` (either sign; `n` need not be unit length), or
/// [`NO_NORMAL`] when `n` is not finite or zero.
pub fn encode(n: Vec3) -> u16 {
    if !n.is_finite() {
        return NO_NORMAL;
    }
    let n = if n.z < 0.0 { -n } else { n };
    let mut l1 = n.x.abs() + n.y.abs() + n.z;
    let n = if l1.is_finite() {
        n
    } else {
        // (Components near f32::MAX: scaled down first, the direction unchanged.)
        let scaled = n / n.abs().max_element();
        l1 = scaled.x.abs() + scaled.y.abs() + scaled.z;
        scaled
    };
    if l1 <= 0.0 {
        return NO_NORMAL;
    }
    let (px, py) = (n.x / l1, n.y / l1);
    // Rotate the diamond |x| + |y| ≤ 1 onto the square [−1, 1]².
    let (s, t) = (px + py, px - py);
    let q = |x: f32| round_non_negative((x.clamp(-1.0, 1.0) + 1.0) * 0.5 * (LEVELS - 1) as f32);
    q(s) * LEVELS + q(t)
}

/// `x.round() as u16` for `0 ≤ x < 2¹⁶`, without the library call that `f32::round` is on
/// a baseline x86-64 (the difference `x − ⌊x⌋` is exact there).
#[inline(always)]
fn round_non_negative(x: f32) -> u16 {
    let whole = x as u16;
    if x - whole as f32 >= 0.5 {
        whole + 1
    } else {
        whole
    }
}

/// The unit vector of index `index` (on the hemisphere `z ≥ 0`); `None` for indices that
/// encode no direction.
pub fn decode(index: u16) -> Option<Vec3> {
    if index >= LEVELS * LEVELS {
        return None;
    }
    let q = |i: u16| i as f32 / (LEVELS - 1) as f32 * 2.0 - 1.0;
    let (s, t) = (q(index / LEVELS), q(index % LEVELS));
    let (px, py) = (0.5 * (s + t), 0.5 * (s - t));
    let z = 1.0 - px.abs() - py.abs();
    Some(Vec3::new(px, py, z).normalize())
}

/// Per-frame shading factors by normal index: a voxel of straight colour `rgb` is shaded to
/// `rgb·a + s` with `[a, s]` the entry, `a = k_a + k_d·|N·L|` and `s = k_s·|N·L|^n` (the
/// formula of [`BlinnPhong::shade`]). [`NO_NORMAL`] and unused indices give `[1, 0]`.
#[derive(Debug, Clone)]
pub struct ShadeTable {
    entries: Vec<[f32; 2]>,
}

impl ShadeTable {
    /// The table for `shading` with the light along `light` (unit, world).
    pub fn new(shading: &BlinnPhong, light: Vec3) -> ShadeTable {
        let entries = (0..=u16::MAX)
            .into_par_iter()
            .map(|index| match decode(index) {
                None => [1.0, 0.0],
                Some(n) => {
                    let x = n.dot(light).abs();
                    let s = if shading.specular > 0.0 {
                        shading.specular * super::power(x, shading.shininess)
                    } else {
                        0.0
                    };
                    [shading.ambient + shading.diffuse * x, s]
                }
            })
            .collect();
        ShadeTable { entries }
    }

    /// `[a, s]` for a normal index.
    #[inline(always)]
    pub fn get(&self, index: u16) -> [f32; 2] {
        self.entries[index as usize]
    }
}

/// [`ShadeTable`] in 32 bits per entry, for the ray caster's precomputed gradients: `a` in
/// the low 16 bits and `s` in the high 16, each a fixed-point fraction of the table's largest
/// (finite) value, so the 2¹⁶ entries take 256 KiB (a cache's share, where the `f32` pairs
/// take 512 KiB) and one 32-bit read per sample. A factor is read back as `q·scale`, one
/// `f32` product, which the scalar path and the packet kernel compute alike; it is within
/// about `scale / 2` (the largest value over 131 070, and an `f32` rounding) of the table's.
#[derive(Debug, Clone)]
pub struct PackedShadeTable {
    entries: Vec<u32>,
    scale: [f32; 2],
}

impl PackedShadeTable {
    /// `table` quantised (+inf saturates at the largest step; NaN and values ≤ 0 give 0).
    pub fn new(table: &ShadeTable) -> PackedShadeTable {
        let largest = |c: usize| {
            table.entries.iter().map(|e| e[c]).filter(|v| v.is_finite()).fold(0.0f32, f32::max)
        };
        let scale = [largest(0), largest(1)].map(|m| m / u16::MAX as f32);
        let quantise = |v: f32, scale: f32| {
            if scale > 0.0 && v > 0.0 {
                (v / scale).round().min(u16::MAX as f32) as u32
            } else {
                0
            }
        };
        let entries = table
            .entries
            .iter()
            .map(|&[a, s]| quantise(a, scale[0]) | quantise(s, scale[1]) << 16)
            .collect();
        PackedShadeTable { entries, scale }
    }

    /// The packed entries by normal index (all 2¹⁶ of them).
    pub fn entries(&self) -> &[u32] {
        &self.entries
    }

    /// What one step of `a` and of `s` is worth.
    pub fn scale(&self) -> [f32; 2] {
        self.scale
    }

    /// `[a, s]` for a normal index.
    #[inline(always)]
    pub fn get(&self, index: u16) -> [f32; 2] {
        let e = self.entries[index as usize];
        [(e & 0xffff) as f32 * self.scale[0], (e >> 16) as f32 * self.scale[1]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_within_0_6_degree() {
        let mut worst = 0.0f32;
        for i in 0..200 {
            for j in 0..100 {
                let (theta, phi) = (i as f32 * 0.0314159, j as f32 * 0.0314159 - 1.5);
                let n = Vec3::new(theta.cos() * phi.cos(), theta.sin() * phi.cos(), phi.sin());
                let back = decode(encode(n)).unwrap();
                // The angle from sine and cosine, exact near zero (acos is not, in f32).
                let n = if n.z < 0.0 { -n } else { n };
                let angle = back.cross(n).length().atan2(back.dot(n));
                worst = worst.max(angle.to_degrees());
            }
        }
        assert!(worst < 0.6, "worst error {worst}°");
        assert_eq!(encode(Vec3::new(f32::NAN, 0.0, 1.0)), NO_NORMAL);
        assert_eq!(encode(Vec3::ZERO), NO_NORMAL);
        // Any length: the direction is what is encoded.
        let n = Vec3::new(0.31, -0.52, 0.79);
        assert_eq!(encode(n * 1e-30), encode(n.normalize()));
        assert_eq!(encode(n * 3e38), encode(n.normalize()));
        assert!(decode(NO_NORMAL).is_none());
    }

    #[test]
    fn table_matches_blinn_phong() {
        let s = BlinnPhong::default();
        let light = Vec3::new(0.3, -0.5, 0.8).normalize();
        let table = ShadeTable::new(&s, light);
        let rgb = Vec3::new(0.9, 0.4, 0.1);
        for index in [0u16, 1000, 32000, 64000] {
            let n = decode(index).unwrap();
            let [a, sp] = table.get(index);
            assert!(
                (rgb * a + Vec3::splat(sp) - s.shade(rgb, n, light)).abs().max_element() < 1e-6
            );
        }
        assert_eq!(table.get(NO_NORMAL), [1.0, 0.0]);
    }

    #[test]
    fn packed_table_is_within_half_a_step() {
        let s = BlinnPhong::default();
        let light = Vec3::new(0.3, -0.5, 0.8).normalize();
        let table = ShadeTable::new(&s, light);
        let packed = PackedShadeTable::new(&table);
        let scale = packed.scale();
        // The largest a is NO_NORMAL's 1, and s the specular coefficient at most.
        assert!((scale[0] * 65535.0 - 1.0).abs() < 1e-6, "{scale:?}");
        assert!(scale[1] * 65535.0 <= s.specular * 1.000001, "{scale:?}");
        let mut worst = [0.0f32; 2];
        for index in 0..=u16::MAX {
            let (exact, read) = (table.get(index), packed.get(index));
            for c in 0..2 {
                worst[c] = worst[c].max((exact[c] - read[c]).abs() / scale[c]);
            }
        }
        // Half a step, and the f32 roundings of the quotient and the product.
        assert!(worst[0] <= 0.51 && worst[1] <= 0.51, "worst {worst:?} steps");
        // No specular term: every s is 0, and so is its scale.
        let matte = BlinnPhong { specular: 0.0, ..s };
        let packed = PackedShadeTable::new(&ShadeTable::new(&matte, light));
        assert_eq!(packed.scale()[1], 0.0);
        assert!((0..=u16::MAX).all(|i| packed.get(i)[1] == 0.0));
    }
}
