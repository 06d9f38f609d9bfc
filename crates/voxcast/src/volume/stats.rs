//! Value statistics: range, mean and histogram, for transfer-function defaults and editing.

use super::Voxel;
use serde::Serialize;

/// The values a block of cells can take, `[min, max]` in the voxels' f32 values: what
/// empty-space skipping judges a block by ([`super::Macrocells`]). [`Span::EMPTY`] holds
/// nothing; a block that holds a NaN voxel spans everything ([`Span::ALL`]), so that it is
/// never skipped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Span {
    /// Smallest value.
    pub min: f32,
    /// Largest value.
    pub max: f32,
}

impl Span {
    /// No value: the start of a union.
    pub const EMPTY: Span = Span { min: f32::INFINITY, max: f32::NEG_INFINITY };
    /// Every value.
    pub const ALL: Span = Span { min: f32::NEG_INFINITY, max: f32::INFINITY };

    /// `[min, max]`.
    pub const fn new(min: f32, max: f32) -> Span {
        Span { min, max }
    }

    /// The smallest span holding both.
    #[inline(always)]
    pub fn union(self, other: Span) -> Span {
        Span { min: self.min.min(other.min), max: self.max.max(other.max) }
    }
}

/// The smallest and largest value of a volume, and its mean. NaN voxels are ignored.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ValueRange {
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Mean of the values.
    pub mean: f64,
}

impl ValueRange {
    /// The range and mean of `values` (0, 0, 0 when none is finite).
    pub fn of<T: Voxel>(values: &[T]) -> ValueRange {
        let (mut lo, mut hi, mut sum, mut n) = (f32::INFINITY, f32::NEG_INFINITY, 0.0f64, 0u64);
        // Sum in chunks so that the f64 sum stays accurate and the loop vectorises.
        for chunk in values.chunks(4096) {
            let mut s = 0.0f64;
            for v in chunk {
                let x = v.to_f32();
                if x.is_nan() {
                    continue;
                }
                lo = lo.min(x);
                hi = hi.max(x);
                s += x as f64;
                n += 1;
            }
            sum += s;
        }
        if n == 0 {
            return ValueRange { min: 0.0, max: 0.0, mean: 0.0 };
        }
        ValueRange { min: lo as f64, max: hi as f64, mean: sum / n as f64 }
    }

    /// `max - min`.
    pub fn width(&self) -> f64 {
        self.max - self.min
    }
}

/// Counts of values in equal bins over a value range.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Histogram {
    /// Lower edge of the first bin.
    pub min: f64,
    /// Upper edge of the last bin.
    pub max: f64,
    /// Voxel count per bin; the last bin includes `max`.
    pub counts: Vec<u64>,
}

impl Histogram {
    /// The histogram of `values` over `range` in `bins` bins (at least one).
    pub fn of<T: Voxel>(values: &[T], range: ValueRange, bins: usize) -> Histogram {
        let bins = bins.max(1);
        let mut counts = vec![0u64; bins];
        let width = range.width();
        for v in values {
            let x = v.to_f32() as f64;
            if x.is_nan() {
                continue;
            }
            let b = if width > 0.0 { ((x - range.min) / width * bins as f64) as usize } else { 0 };
            counts[b.min(bins - 1)] += 1;
        }
        Histogram { min: range.min, max: range.max, counts }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_counts_every_voxel() {
        let values: Vec<u8> = (0..=255).collect();
        let r = ValueRange::of(&values);
        let h = Histogram::of(&values, r, 4);
        assert_eq!(h.counts, vec![64, 64, 64, 64]);
        assert_eq!(r.mean, 127.5);
    }

    #[test]
    fn nan_is_ignored() {
        let values = [1.0f32, f32::NAN, 3.0];
        let r = ValueRange::of(&values);
        assert_eq!((r.min, r.max, r.mean), (1.0, 3.0, 2.0));
    }
}
