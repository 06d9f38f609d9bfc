//! What the default transfer function is derived from: the histogram of every voxel and the
//! histogram of the voxels on the volume's six faces, in the same bins
//! ([`crate::classify::auto`]).

use super::{Histogram, ValueRange, Voxel};

/// The number of bins of a [`ValueSummary`].
pub const SUMMARY_BINS: usize = 256;

/// The histograms of a volume's values, all of them and those on its outer faces, in
/// [`SUMMARY_BINS`] equal bins over the value range.
#[derive(Debug, Clone, PartialEq)]
pub struct ValueSummary {
    /// Every voxel.
    pub all: Histogram,
    /// The voxels on the six faces of the grid (each counted once): where the background
    /// (air, the scanner's padding) shows itself in nearly every scan.
    pub border: Histogram,
}

impl ValueSummary {
    /// The summary of `values` (x fastest) on a grid of `dims`, over `range`.
    pub fn of<T: Voxel>(values: &[T], dims: [usize; 3], range: ValueRange) -> ValueSummary {
        let all = Histogram::of(values, range, SUMMARY_BINS);
        let mut border = vec![0u64; SUMMARY_BINS];
        let [nx, ny, nz] = dims;
        let mut count = |v: &T| {
            if let Some(b) = bin(v.to_f32() as f64, &range) {
                border[b] += 1;
            }
        };
        for k in 0..nz {
            for j in 0..ny {
                let row = &values[(k * ny + j) * nx..][..nx];
                if k == 0 || k + 1 == nz || j == 0 || j + 1 == ny {
                    row.iter().for_each(&mut count);
                } else if let (Some(first), Some(last)) = (row.first(), row.last()) {
                    count(first);
                    if nx > 1 {
                        count(last);
                    }
                }
            }
        }
        let border = Histogram { min: range.min, max: range.max, counts: border };
        ValueSummary { all, border }
    }

    /// A summary from its two histograms (a volume known only by them, e.g. read brick by
    /// brick); they must share their bins.
    pub fn from_histograms(all: Histogram, border: Histogram) -> Option<ValueSummary> {
        let same = all.min == border.min
            && all.max == border.max
            && all.counts.len() == border.counts.len()
            && !all.counts.is_empty();
        same.then_some(ValueSummary { all, border })
    }
}

/// The bin of `x` by [`Histogram::of`]'s rule; `None` for NaN.
fn bin(x: f64, range: &ValueRange) -> Option<usize> {
    if x.is_nan() {
        return None;
    }
    let width = range.width();
    let b = if width > 0.0 { ((x - range.min) / width * SUMMARY_BINS as f64) as usize } else { 0 };
    Some(b.min(SUMMARY_BINS - 1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn border_counts_each_face_voxel_once() {
        // 4×3×2: every voxel is on a face.
        let values: Vec<u8> = (0..24).collect();
        let r = ValueRange::of(&values);
        let s = ValueSummary::of(&values, [4, 3, 2], r);
        assert_eq!(s.border.counts.iter().sum::<u64>(), 24);
        // 5×5×5: 125 − 27 inner voxels.
        let values = vec![7u8; 125];
        let r = ValueRange::of(&values);
        let s = ValueSummary::of(&values, [5, 5, 5], r);
        assert_eq!(s.border.counts.iter().sum::<u64>(), 98);
        assert_eq!(s.all.counts.iter().sum::<u64>(), 125);
    }
}
