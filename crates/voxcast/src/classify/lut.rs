//! The baked transfer function: a lookup table of colour and step-corrected opacity.
//!
//! Opacity correction (docs/conventions.md, "Transfer functions"): a TF opacity α is that of
//! a slab of thickness `unit_distance`; at a step Δs the opacity used is
//! `α' = 1 − (1 − α)^(Δs/unit)`. The table stores α' per entry, so the inner loop does one
//! lookup and one lerp.

use glam::Vec4;

use super::TransferFunction;
use crate::volume::VoxelType;

/// Entries of a table for float data, or for integer data too wide for one entry per value.
pub const LUT_ENTRIES: usize = 4096;

/// `1 − (1 − α)^exponent`, the opacity of a slab `exponent` unit distances thick.
#[inline]
pub fn corrected_opacity(alpha: f32, exponent: f64) -> f32 {
    if alpha >= 1.0 {
        return 1.0;
    }
    (1.0 - (1.0 - alpha as f64).powf(exponent)) as f32
}

/// Colour and corrected opacity sampled at equal steps over a value range, interpolated
/// linearly between entries and clamped outside.
#[derive(Debug, Clone)]
pub struct TransferLut {
    lo: f32,
    scale: f32,
    last: usize,
    /// `last` as f32, the top of the index range.
    top: f32,
    entries: Vec<Vec4>,
    /// `visible_before[e]`: how many of the entries before `e` have opacity above zero.
    visible_before: Vec<u32>,
    /// The largest opacity of each run of [`CHUNK`] entries.
    chunk_max: Vec<f32>,
}

/// Entries per chunk of [`TransferLut::max_opacity`]'s summary.
const CHUNK: usize = 64;

impl TransferLut {
    /// Bakes `tf` over `[lo, hi]` with `entries` entries (at least 2), the opacity corrected
    /// with `opacity_exponent` (Δs / unit distance; 1 for no correction).
    pub fn bake(
        tf: &TransferFunction,
        lo: f64,
        hi: f64,
        entries: usize,
        opacity_exponent: f64,
    ) -> TransferLut {
        TransferLut::sampled(lo, hi, entries, |v| {
            let [r, g, b] = tf.color_at(v);
            Vec4::new(r, g, b, corrected_opacity(tf.opacity_at(v), opacity_exponent))
        })
    }

    /// A table of `entries` (at least 2) values of `f` at equal steps over `[lo, hi]`.
    pub fn sampled(lo: f64, hi: f64, entries: usize, f: impl Fn(f64) -> Vec4) -> TransferLut {
        let entries = entries.max(2);
        let hi = if hi > lo { hi } else { lo + 1.0 };
        let step = (hi - lo) / (entries - 1) as f64;
        let table: Vec<Vec4> = (0..entries).map(|e| f(lo + e as f64 * step)).collect();
        let mut visible_before = Vec::with_capacity(entries + 1);
        let mut count = 0u32;
        visible_before.push(0);
        for e in &table {
            count += u32::from(e.w > 0.0);
            visible_before.push(count);
        }
        let chunk_max =
            table.chunks(CHUNK).map(|c| c.iter().map(|e| e.w).fold(0.0, f32::max)).collect();
        TransferLut {
            lo: lo as f32,
            scale: (1.0 / step) as f32,
            last: entries - 1,
            top: (entries - 1) as f32,
            entries: table,
            visible_before,
            chunk_max,
        }
    }

    /// The number of entries [`TransferLut::for_range`] uses for a volume's range and type.
    pub fn entries_for(min: f64, max: f64, voxel_type: VoxelType) -> usize {
        let width = max - min;
        if voxel_type != VoxelType::F32 && width + 1.0 <= LUT_ENTRIES as f64 {
            width as usize + 1
        } else {
            LUT_ENTRIES
        }
    }

    /// A table of `f` laid out as [`TransferLut::for_range`] lays out a volume's range.
    pub fn from_fn(
        min: f64,
        max: f64,
        voxel_type: VoxelType,
        f: impl Fn(f64) -> Vec4,
    ) -> TransferLut {
        TransferLut::sampled(min, max, TransferLut::entries_for(min, max, voxel_type), f)
    }

    /// Bakes over a volume's value range. For integer data whose range spans at most
    /// [`LUT_ENTRIES`] values there is one entry per integer, so voxel values are exact.
    pub fn for_range(
        tf: &TransferFunction,
        min: f64,
        max: f64,
        voxel_type: VoxelType,
        opacity_exponent: f64,
    ) -> TransferLut {
        let entries = TransferLut::entries_for(min, max, voxel_type);
        TransferLut::bake(tf, min, max, entries, opacity_exponent)
    }

    /// `(lo, scale, top, entries)`: [`TransferLut::lookup`] reads entries ⌊x⌋ and ⌊x⌋ + 1
    /// (clamped to the last) at `x = clamp((value − lo)·scale, 0, top)` and blends them by
    /// the fraction `x − ⌊x⌋`. The entries are straight colour (rgb) with the corrected
    /// opacity (w); entry `e` holds the TF at `lo + e / scale`, and `top` is the last index
    /// as f32. A renderer elsewhere (a GPU's shader) reproduces the lookup from these four.
    pub fn layout(&self) -> (f32, f32, f32, &[Vec4]) {
        (self.lo, self.scale, self.top, &self.entries)
    }

    /// The entries: straight colour (rgb) and corrected opacity (w), at equal steps over
    /// the value range ([`TransferLut::layout`] says where).
    pub fn entries(&self) -> &[Vec4] {
        &self.entries
    }

    /// Colour (rgb) and corrected opacity (w) at `value`.
    #[inline(always)]
    pub fn lookup(&self, value: f32) -> Vec4 {
        // NaN maps to the first entry (`max` drops NaN).
        let x = ((value - self.lo) * self.scale).max(0.0).min(self.top);
        // x is in [0, last]: i32 truncates as usize would, in one instruction each way, and
        // the fraction x − ⌊x⌋ is exact and below 1.
        let i = x as i32 as usize;
        let f = x - i as f32;
        let a = self.entries[i];
        let b = self.entries[(i + 1).min(self.last)];
        a + (b - a) * f
    }

    /// True when some value in `[lo, hi]` can look up a non-zero opacity: an entry that
    /// [`TransferLut::lookup`] interpolates for a value in the range, widened by `margin`
    /// entries on each side, has opacity above zero.
    pub fn any_visible(&self, lo: f32, hi: f32, margin: usize) -> bool {
        if lo.is_nan() || hi.is_nan() || lo > hi {
            // An empty or NaN range: only NaN can reach it, and NaN looks up the first entry.
            return self.entries[0].w > 0.0;
        }
        let index = |v: f32| ((v - self.lo) * self.scale).max(0.0).min(self.last as f32);
        let a = floor_index(index(lo)).saturating_sub(margin);
        let b = (ceil_index(index(hi)) + margin).min(self.last);
        self.visible_before[b + 1] > self.visible_before[a]
    }

    /// The largest opacity [`TransferLut::lookup`] can give for a value in `[lo, hi]`.
    pub fn max_opacity(&self, lo: f32, hi: f32) -> f32 {
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return self.entries[0].w;
        }
        let index = |v: f32| ((v - self.lo) * self.scale).max(0.0).min(self.last as f32);
        let (a, b) = (floor_index(index(lo)), ceil_index(index(hi)).min(self.last));
        let entry_max = |r: std::ops::RangeInclusive<usize>| {
            self.entries[r].iter().map(|e| e.w).fold(0.0, f32::max)
        };
        let (ca, cb) = (a / CHUNK, b / CHUNK);
        if ca == cb {
            return entry_max(a..=b);
        }
        let ends = entry_max(a..=(ca + 1) * CHUNK - 1).max(entry_max(cb * CHUNK..=b));
        self.chunk_max[ca + 1..cb].iter().copied().fold(ends, f32::max)
    }

    /// True when every entry is fully transparent.
    pub fn is_invisible(&self) -> bool {
        self.entries.iter().all(|e| e.w <= 0.0)
    }
}

/// `⌊x⌋` of a table position (non-negative and finite), without a call to `floorf`: the
/// truncation is the floor there.
fn floor_index(x: f32) -> usize {
    x as usize
}

/// `⌈x⌉` of a table position (non-negative and finite): exact, since `t as f32` is exact
/// below 2²⁴ and every f32 from there on is a whole number.
fn ceil_index(x: f32) -> usize {
    let t = x as usize;
    t + usize::from((t as f32) < x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classify::{ColorPoint, OpacityPoint};

    fn tf() -> TransferFunction {
        TransferFunction::new(
            vec![
                ColorPoint { value: 0.0, rgb: [0.0, 0.0, 0.0] },
                ColorPoint { value: 255.0, rgb: [1.0, 1.0, 1.0] },
            ],
            vec![
                OpacityPoint { value: 0.0, alpha: 0.0 },
                OpacityPoint { value: 100.0, alpha: 0.5 },
                OpacityPoint { value: 255.0, alpha: 1.0 },
            ],
        )
        .unwrap()
    }

    #[test]
    fn integer_data_gets_one_entry_per_value() {
        let lut = TransferLut::for_range(&tf(), 0.0, 255.0, VoxelType::U8, 1.0);
        assert_eq!(lut.entries.len(), 256);
        for v in [0.0f32, 37.0, 100.0, 254.0, 255.0] {
            let e = lut.lookup(v);
            assert!((e.w - tf().opacity_at(v as f64)).abs() < 1e-6);
            assert!((e.x - v / 255.0).abs() < 1e-6);
        }
    }

    #[test]
    fn opacity_correction_composes() {
        // Two half steps equal one full step: 1 − (1 − α')² = α.
        for a in [0.0f32, 0.1, 0.5, 0.99] {
            let half = corrected_opacity(a, 0.5);
            assert!(((1.0 - (1.0 - half).powi(2)) - a).abs() < 1e-6);
        }
        assert_eq!(corrected_opacity(1.0, 0.25), 1.0);
    }

    #[test]
    fn visibility_follows_the_interpolated_entries() {
        let tf = TransferFunction::new(
            vec![ColorPoint { value: 0.0, rgb: [1.0, 1.0, 1.0] }],
            vec![
                OpacityPoint { value: 0.0, alpha: 0.0 },
                OpacityPoint { value: 100.0, alpha: 0.0 },
                OpacityPoint { value: 101.0, alpha: 0.5 },
                OpacityPoint { value: 102.0, alpha: 0.0 },
            ],
        )
        .unwrap();
        let lut = TransferLut::for_range(&tf, 0.0, 255.0, VoxelType::U8, 1.0);
        assert!(!lut.any_visible(0.0, 100.0, 0));
        assert!(lut.any_visible(0.0, 100.01, 0));
        assert!(lut.any_visible(101.0, 101.0, 0));
        assert!(!lut.any_visible(102.0, 255.0, 0));
        assert!(lut.any_visible(102.0, 255.0, 1));
        assert!(lut.any_visible(f32::NEG_INFINITY, f32::INFINITY, 0));
        assert!(!lut.any_visible(-50.0, -10.0, 0));
        assert_eq!(lut.max_opacity(0.0, 255.0), 0.5);
        assert_eq!(lut.max_opacity(0.0, 100.0), 0.0);
        assert_eq!(lut.max_opacity(100.5, 100.5), 0.5);
        // Brute force: the test agrees with lookups over a fine sweep of each range.
        for (lo, hi) in [(0.0f32, 100.5), (99.0, 100.0), (101.5, 103.0), (102.0, 102.0)] {
            let seen = (0..=1000).any(|s| lut.lookup(lo + (hi - lo) * s as f32 / 1000.0).w > 0.0);
            assert!(!seen || lut.any_visible(lo, hi, 0), "{lo}..{hi}");
        }
        // Across chunks of a wide table.
        let wide = TransferLut::sampled(0.0, 4095.0, 4096, |v| Vec4::new(0.0, 0.0, 0.0, v as f32));
        assert_eq!(wide.max_opacity(10.0, 3000.2), 3001.0);
        assert_eq!(wide.max_opacity(63.0, 64.0), 64.0);
        assert_eq!(wide.max_opacity(0.0, 5000.0), 4095.0);
    }

    #[test]
    fn clamps_outside_and_survives_nan() {
        let lut = TransferLut::for_range(&tf(), 0.0, 255.0, VoxelType::F32, 1.0);
        assert_eq!(lut.lookup(-50.0), lut.lookup(0.0));
        assert_eq!(lut.lookup(1e9), Vec4::ONE);
        // f32 index arithmetic: within one part in 10⁶ at the top of a float table.
        assert!((lut.lookup(255.0) - Vec4::ONE).abs().max_element() < 1e-6);
        assert_eq!(lut.lookup(f32::NAN), lut.lookup(0.0));
    }
}
