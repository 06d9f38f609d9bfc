//! The default transfer function of direct volume rendering, derived from the data
//! (docs/transfer-function.md, "The default"): transparent over the background, then an
//! opacity ramp with viridis's colours over the object's values.
//!
//! The rule, on a [`ValueSummary`] (256 equal bins over the value range):
//!
//! 1. **The background** is the value below which three quarters of the voxels on the
//!    volume's faces lie (bin `b`): air around a head or a body, a microscope's dark field,
//!    a simulation's far field — and a scanner's padding outside its field of view, which a
//!    plain histogram peak would take for the background while air stays opaque.
//! 2. **The object's first value `t0`** is Otsu's threshold of the whole histogram, chosen
//!    among the bins above `b`: the split into two classes with the largest between-class
//!    variance w₀w₁(μ₀ − μ₁)², the background and anything below it in the lower class.
//! 3. **The ramp's top `t1`** is the 99.5th percentile of the values from `t0` up (a few
//!    bright voxels — metal, noise — do not flatten the ramp).
//! 4. Opacity 0 up to `t0`, rising linearly to [`AUTO_OPACITY`] at `t1` and kept above it
//!    (per voxel of the smallest spacing, as every preset); colour viridis from its quarter
//!    point at `t0` to its end at `t1` (its darkest quarter is nearly black under shading).
//!
//! A volume with one value, or whose faces hold its largest values, gets the `grey` preset.

use super::presets::preset;
use super::transfer::{OpacityPoint, TransferFunction};
use crate::volume::{Histogram, ValueRange, ValueSummary};

/// The name the scene gives this transfer function (`--preset auto`).
pub const AUTO: &str = "auto";

/// The opacity at the top of the ramp, per unit distance.
pub const AUTO_OPACITY: f32 = 0.6;

/// Where on viridis (0…1) the object's first value falls.
const COLOR_START: f64 = 0.25;

/// The fraction of the face voxels at or below the background value.
const BORDER_QUANTILE: f64 = 0.75;

/// The fraction of the object's voxels at or below the ramp's top.
const TOP_QUANTILE: f64 = 0.995;

/// The default transfer function for the volume `summary` describes (see the module).
pub fn auto_transfer(summary: &ValueSummary) -> TransferFunction {
    let h = &summary.all;
    let range = ValueRange { min: h.min, max: h.max, mean: 0.5 * (h.min + h.max) };
    let grey = || preset("grey", &range).expect("the grey preset fits every range");
    let n = h.counts.len();
    if h.max.partial_cmp(&h.min) != Some(std::cmp::Ordering::Greater) || n < 3 {
        return grey();
    }
    let background = quantile_bin(&summary.border, BORDER_QUANTILE).unwrap_or(0);
    let Some(first) = otsu_above(h, background) else {
        return grey();
    };
    let top = quantile_bin_from(h, first, TOP_QUANTILE).unwrap_or(n - 1).max(first);
    let edge = |i: usize| h.min + (h.max - h.min) * i as f64 / n as f64;
    let (t0, t1) = (edge(first), edge(top + 1));
    // Viridis spread so that t0 falls on its quarter point: its darkest quarter would be
    // nearly black under shading.
    let below = (t1 - t0) * COLOR_START / (1.0 - COLOR_START);
    let span = ValueRange { min: t0 - below, max: t1, mean: 0.5 * (t0 + t1) };
    let colors =
        preset("viridis", &span).expect("viridis fits every range").color_points().to_vec();
    let opacity = vec![
        OpacityPoint { value: t0, alpha: 0.0 },
        OpacityPoint { value: t1, alpha: AUTO_OPACITY },
    ];
    TransferFunction::new(colors, opacity).expect("finite points in range")
}

/// The first bin at which the cumulative count reaches `q` of the total; `None` when empty.
fn quantile_bin(h: &Histogram, q: f64) -> Option<usize> {
    quantile_bin_from(h, 0, q)
}

/// [`quantile_bin`] over the bins from `start` on.
fn quantile_bin_from(h: &Histogram, start: usize, q: f64) -> Option<usize> {
    let counts = h.counts.get(start..)?;
    let total: u64 = counts.iter().sum();
    if total == 0 {
        return None;
    }
    let target = (q * total as f64).ceil().max(1.0) as u64;
    let mut sum = 0u64;
    counts
        .iter()
        .position(|&c| {
            sum += c;
            sum >= target
        })
        .map(|i| start + i)
}

/// Otsu's threshold over all of `h`: the bin `k` (the upper class's first) maximizing the
/// between-class variance, among `k > above` with both classes non-empty; `None` when no
/// such split exists (every voxel at or below `above`).
fn otsu_above(h: &Histogram, above: usize) -> Option<usize> {
    let total: f64 = h.counts.iter().map(|&c| c as f64).sum();
    let moment: f64 = h.counts.iter().enumerate().map(|(i, &c)| i as f64 * c as f64).sum();
    let (mut w0, mut m0) = (0.0f64, 0.0f64);
    let mut best: Option<(usize, f64)> = None;
    for (k, &c) in h.counts.iter().enumerate() {
        if k > above && w0 > 0.0 && w0 < total {
            let w1 = total - w0;
            let (mu0, mu1) = (m0 / w0, (moment - m0) / w1);
            let variance = w0 * w1 * (mu0 - mu1) * (mu0 - mu1);
            if best.is_none_or(|(_, v)| variance > v) {
                best = Some((k, variance));
            }
        }
        w0 += c as f64;
        m0 += k as f64 * c as f64;
    }
    best.map(|(k, _)| k)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::SUMMARY_BINS;

    /// A summary from per-bin counts of all voxels and of the faces' voxels.
    fn summary(all: &[(usize, u64)], border: &[(usize, u64)], min: f64, max: f64) -> ValueSummary {
        let hist = |points: &[(usize, u64)]| {
            let mut counts = vec![0; SUMMARY_BINS];
            for &(b, c) in points {
                counts[b] += c;
            }
            Histogram { min, max, counts }
        };
        ValueSummary::from_histograms(hist(all), hist(border)).unwrap()
    }

    fn value(bin: usize, min: f64, max: f64) -> f64 {
        min + (max - min) * bin as f64 / SUMMARY_BINS as f64
    }

    #[test]
    fn ct_with_padding_keeps_air_transparent() {
        // −3024 padding, air at −1000, tissue at 40, bone at 1200 (HU over −3024…3071).
        let (min, max) = (-3024.0, 3071.0);
        let bin = |hu: f64| ((hu - min) / (max - min) * SUMMARY_BINS as f64) as usize;
        let all = [(bin(-3024.0), 200), (bin(-1000.0), 400), (bin(40.0), 300), (bin(1200.0), 100)];
        let border = [(bin(-3024.0), 60), (bin(-1000.0), 35), (bin(40.0), 5)];
        let tf = auto_transfer(&summary(&all, &border, min, max));
        assert_eq!(tf.opacity_at(-3024.0), 0.0);
        assert_eq!(tf.opacity_at(-1000.0), 0.0, "air is background");
        assert!(tf.opacity_at(40.0) > 0.0, "tissue shows");
        assert!(tf.opacity_at(1200.0) > tf.opacity_at(40.0), "bone more than tissue");
        assert_eq!(tf.opacity_at(3071.0), AUTO_OPACITY);
    }

    #[test]
    fn mri_splits_background_from_all_tissue() {
        // Background 60 % at bin 2, grey matter 20 % at 100, white 20 % at 150.
        let all = [(2, 600), (3, 40), (100, 200), (150, 200)];
        let border = [(2, 90), (3, 10)];
        let tf = auto_transfer(&summary(&all, &border, 0.0, 255.0));
        let (bg, grey, white) =
            (value(3, 0.0, 255.0), value(100, 0.0, 255.0), value(150, 0.0, 255.0));
        assert_eq!(tf.opacity_at(bg), 0.0);
        assert!(tf.opacity_at(grey) > 0.0, "grey matter is part of the object");
        assert!(tf.opacity_at(white) > tf.opacity_at(grey));
    }

    #[test]
    fn the_top_ignores_a_few_bright_voxels() {
        let mut all: Vec<(usize, u64)> = vec![(0, 5000)];
        all.extend((50..150).map(|b| (b, 100)));
        all.push((255, 3)); // metal
        let tf = auto_transfer(&summary(&all, &[(0, 100)], 0.0, 255.0));
        assert_eq!(tf.opacity_at(value(151, 0.0, 255.0)), AUTO_OPACITY);
        assert!(tf.opacity_at(value(100, 0.0, 255.0)) < AUTO_OPACITY);
    }

    #[test]
    fn degenerate_volumes_get_grey() {
        let range = ValueRange { min: 0.0, max: 255.0, mean: 127.5 };
        let grey = preset("grey", &range).unwrap();
        // The faces hold the largest values: nothing above the background.
        let s = summary(&[(10, 5), (255, 5)], &[(255, 5)], 0.0, 255.0);
        assert_eq!(auto_transfer(&s), grey);
        // One value.
        let s = summary(&[(0, 5)], &[(0, 5)], 3.0, 3.0);
        let one = ValueRange { min: 3.0, max: 3.0, mean: 3.0 };
        assert_eq!(auto_transfer(&s), preset("grey", &one).unwrap());
    }
}
