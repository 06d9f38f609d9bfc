//! Compositing the sheared slices into the intermediate image (Lacroute and Levoy 1994,
//! §4.1–4.3).
//!
//! Slice k is resampled onto the intermediate pixels with weights that are the same for the
//! whole slice: pixel (u, v) sits at `(u, v) − t(k)` in the slice, between voxel columns
//! `i0 = u − ⌊t_a⌋ − 1` and `i1 = i0 + 1` with weights `f_a` and `1 − f_a` (`f_a` the
//! fraction of `t_a`), and likewise between rows. The loop walks, for each intermediate
//! scanline, the runs of the two voxel scanlines that feed it: pixels that only transparent
//! voxels feed are never visited (the RLE skip). Pixels that reached the early-termination
//! opacity are linked past (the opaque-pixel skip): `next[u]` points at or before the first
//! pixel from u on that still takes samples, with path compression, so later slices jump
//! over runs of opaque pixels in near-constant time.
//!
//! Parallel work: bands of [`BAND`] intermediate scanlines, each composited through every
//! slice by one task. A pixel only ever sees its own samples in slice order, so the image
//! does not depend on the thread count.

use glam::{DVec3, Vec3, Vec4};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};

use super::normal::ShadeTable;
use super::rle::{ClassifiedVoxel, RunLengthVolume, Scanline};
use super::Factorization;
use crate::classify::lut::TransferLut;
use crate::render::{RenderError, RenderStats};

/// Intermediate scanlines per parallel task.
pub(crate) const BAND: usize = 8;

/// Tolerance (voxels) on the bounds of a sample position, as the ray caster's clipping has.
const EPS: f64 = 1e-9;

/// How one slice lands on the intermediate image.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SlicePlan {
    /// The slice index along c.
    k: usize,
    /// `⌊t(k)⌋`: voxel `(i, j)` lands at pixel `(i, j) + shift` (plus the fraction).
    shift: [i64; 2],
    /// `t(k)`, for the bounds of the sample positions.
    translation: [f64; 2],
    /// Weights on the lower and upper voxel column, `[f_a, 1 − f_a]` (or 0/1 for nearest).
    wa: [f32; 2],
    /// Weights on the lower and upper voxel row.
    wb: [f32; 2],
    /// The intermediate rows whose samples lie inside the kept part, inclusive.
    rows: [i64; 2],
}

/// Everything the bands share: the encoding, the slices in compositing order, the kept
/// part of the volume.
pub(crate) struct Plan<'a> {
    pub encoding: &'a RunLengthVolume,
    pub slices: Vec<SlicePlan>,
    pub size: [usize; 2],
    /// Kept sample positions along a and b (voxels): the bounds or the crop box.
    pub keep_a: [f64; 2],
    /// Clip planes in permuted voxel coordinates: keep `n·(x, y, k) ≥ d`.
    pub planes: Vec<(DVec3, f64)>,
}

impl<'a> Plan<'a> {
    /// The plan of `factorization` over `encoding`, keeping `[lo, hi]` (voxels, storage
    /// axes) and the voxel-space half-spaces `planes` (`n·p ≥ d`); slices farthest first
    /// when `reverse`, nearest first otherwise. `nearest` rounds the weights to 0 and 1.
    pub fn new(
        factorization: &Factorization,
        encoding: &'a RunLengthVolume,
        keep: ([f64; 3], [f64; 3]),
        planes: &[(DVec3, f64)],
        nearest: bool,
        reverse: bool,
    ) -> Plan<'a> {
        let [a, b, c] = factorization.axes();
        let (lo, hi) = keep;
        let weights = |f: f64| -> [f32; 2] {
            if nearest {
                // The nearest of the two voxels, rounding half up as `Nearest` does.
                if f <= 0.5 {
                    [0.0, 1.0]
                } else {
                    [1.0, 0.0]
                }
            } else {
                [f as f32, (1.0 - f) as f32]
            }
        };
        let mut order: Vec<usize> = factorization.slices_front_to_back().collect();
        if reverse {
            order.reverse();
        }
        let slices = order
            .into_iter()
            .filter(|&k| k as f64 >= lo[c] - EPS && k as f64 <= hi[c] + EPS)
            .map(|k| {
                let t = factorization.translation(k);
                let shift = t.map(|x| x.floor() as i64);
                let f = [t[0] - shift[0] as f64, t[1] - shift[1] as f64];
                SlicePlan {
                    k,
                    shift,
                    translation: t,
                    wa: weights(f[0]),
                    wb: weights(f[1]),
                    rows: [(lo[b] + t[1] - EPS).ceil() as i64, (hi[b] + t[1] + EPS).floor() as i64],
                }
            })
            .collect();
        let permute = |n: DVec3| DVec3::new(n[a], n[b], n[c]);
        Plan {
            encoding,
            slices,
            size: factorization.intermediate_size(),
            keep_a: [lo[a], hi[a]],
            planes: planes.iter().map(|&(n, d)| (permute(n), d)).collect(),
        }
    }

    /// The pixels of row `v` whose samples in `slice` lie inside the kept part, inclusive
    /// (empty when the first exceeds the second).
    fn kept_pixels(&self, slice: &SlicePlan, v: i64) -> [i64; 2] {
        let ta = slice.translation[0];
        let mut lo = (self.keep_a[0] + ta - EPS).ceil();
        let mut hi = (self.keep_a[1] + ta + EPS).floor();
        let y = v as f64 - slice.translation[1];
        for (n, d) in &self.planes {
            // n_a·(u − t_a) + n_b·y + n_c·k ≥ d.
            let rest = d - n.y * y - n.z * slice.k as f64;
            if n.x.abs() < 1e-12 {
                if rest > 0.0 {
                    return [0, -1];
                }
            } else if n.x > 0.0 {
                lo = lo.max((rest / n.x + ta - EPS).ceil());
            } else {
                hi = hi.min((rest / n.x + ta + EPS).floor());
            }
        }
        let w = self.size[0] as f64;
        [lo.max(0.0) as i64, hi.min(w - 1.0) as i64]
    }
}

/// What a slice sample does to an intermediate pixel: DVR front to back or back to front, or
/// MIP.
pub(crate) trait Accumulate: Sync {
    /// True when pixels can become opaque (early ray termination, opaque-pixel skip).
    const TERMINATES: bool;
    /// What a stored voxel contributes (DVR: its associated, shaded colour and corrected
    /// opacity).
    fn load(&self, voxel: &ClassifiedVoxel) -> Vec4;
    /// Adds `sample` (the weighted sum of four loaded voxels) to `pixel`; true when the pixel
    /// cannot change any more (opaque).
    fn add(&self, pixel: &mut Vec4, sample: Vec4) -> bool;
}

/// Post-classification at the voxels through the frame's table (opacity corrected for the
/// sample distance), optionally shaded through a normal table and scaled by the
/// gradient-opacity factor; composited front to back (`BACK = false`, with early ray
/// termination at `threshold`) or back to front.
pub(crate) struct Dvr<'a, const SHADE: bool, const GRADIENT_OPACITY: bool, const BACK: bool> {
    pub lut: &'a TransferLut,
    pub shade: Option<&'a ShadeTable>,
    pub threshold: f32,
}

impl<const SHADE: bool, const GRADIENT_OPACITY: bool, const BACK: bool> Accumulate
    for Dvr<'_, SHADE, GRADIENT_OPACITY, BACK>
{
    const TERMINATES: bool = !BACK;

    #[inline(always)]
    fn load(&self, v: &ClassifiedVoxel) -> Vec4 {
        let c = self.lut.lookup(v.value);
        let mut alpha = c.w;
        if GRADIENT_OPACITY {
            alpha *= v.opacity_factor as f32 * (1.0 / 65535.0);
        }
        let mut rgb = c.truncate();
        if SHADE {
            if let Some(table) = self.shade {
                let [a, s] = table.get(v.normal);
                rgb = rgb * a + Vec3::splat(s);
            }
        }
        (rgb * alpha).extend(alpha)
    }

    #[inline(always)]
    fn add(&self, pixel: &mut Vec4, sample: Vec4) -> bool {
        if sample.w <= 0.0 {
            return false;
        }
        if BACK {
            *pixel = sample + (1.0 - sample.w) * *pixel;
            false
        } else {
            *pixel += (1.0 - pixel.w) * sample;
            pixel.w >= self.threshold
        }
    }
}

/// Maximum intensity projection: a pixel holds `(maximum, 0, 0, 1)` once a sample reached
/// it (all zero before). A voxel loads as `(value, 1, 0, 0)`, so a sample's second component
/// is the weight of its stored voxels: below 1, one of its voxels was left out, which the
/// encoding allows only where none of the four can show, and the sample is passed over. A
/// pixel that reaches `ceiling` (the data maximum) cannot change any more: it counts as
/// terminated and is skipped from then on.
pub(crate) struct Mip {
    pub ceiling: f32,
}

impl Accumulate for Mip {
    const TERMINATES: bool = true;

    #[inline(always)]
    fn load(&self, v: &ClassifiedVoxel) -> Vec4 {
        Vec4::new(v.value, 1.0, 0.0, 0.0)
    }

    #[inline(always)]
    fn add(&self, pixel: &mut Vec4, sample: Vec4) -> bool {
        if sample.y < 0.999 || sample.x.is_nan() {
            return false;
        }
        if pixel.w == 0.0 || sample.x > pixel.x {
            *pixel = Vec4::new(sample.x, 0.0, 0.0, 1.0);
        }
        pixel.x >= self.ceiling
    }
}

/// Reads the voxels of one scanline by increasing index, walking its runs once.
struct Cursor<'a> {
    runs: &'a [u32],
    voxels: &'a [ClassifiedVoxel],
    /// The current run, its first voxel index and one past its last.
    run: usize,
    start: i64,
    end: i64,
    /// Stored voxels before the current run.
    stored: usize,
}

impl<'a> Cursor<'a> {
    fn new(line: Scanline<'a>) -> Cursor<'a> {
        let end = line.runs.first().map_or(i64::MAX, |&n| n as i64);
        Cursor { runs: line.runs, voxels: line.voxels, run: 0, start: 0, end, stored: 0 }
    }

    /// Voxel `i` if it is stored; `i` must not decrease between calls (below the current
    /// run, e.g. −1, gives `None`).
    #[inline(always)]
    fn get(&mut self, i: i64) -> Option<&'a ClassifiedVoxel> {
        if i < self.start {
            return None;
        }
        while i >= self.end {
            if self.run % 2 == 1 {
                self.stored += (self.end - self.start) as usize;
            }
            self.run += 1;
            self.start = self.end;
            self.end = match self.runs.get(self.run) {
                Some(&n) => self.start + n as i64,
                None => i64::MAX,
            };
        }
        // Past the last run the index is even or out of range: transparent either way.
        (self.run % 2 == 1 && self.run < self.runs.len())
            .then(|| &self.voxels[self.stored + (i - self.start) as usize])
    }
}

/// The first pixel from `u` on that still takes samples (path compression on the way).
#[inline(always)]
fn next_open(next: &mut [u32], u: usize) -> usize {
    let mut root = u;
    while next[root] as usize != root {
        root = next[root] as usize;
    }
    let mut x = u;
    while next[x] as usize != root {
        let n = next[x] as usize;
        next[x] = root as u32;
        x = n;
    }
    root
}

/// The pixel intervals `[start, end)` of a scanline that some non-transparent voxel of
/// `line` feeds, shifted by `shift`, widened by the columns the weights reach.
fn push_intervals(out: &mut Vec<(i64, i64)>, line: Scanline<'_>, shift: i64, wa: [f32; 2]) {
    // Voxel i feeds pixel i + shift through the upper weight, i + shift + 1 through the lower.
    let lo = if wa[1] > 0.0 { 0 } else { 1 };
    let hi = if wa[0] > 0.0 { 1 } else { 0 };
    for (start, voxels) in line.visible_runs() {
        let s = start as i64 + shift;
        out.push((s + lo, s + voxels.len() as i64 + hi));
    }
}

/// Merges two sorted interval lists (in `buf[..split]` and `buf[split..]`) into their union,
/// in order, into `out`.
fn merge_intervals(buf: &[(i64, i64)], split: usize, out: &mut Vec<(i64, i64)>) {
    out.clear();
    let (mut x, mut y) = (0usize, split);
    let mut current: Option<(i64, i64)> = None;
    while x < split || y < buf.len() {
        let take_x = y >= buf.len() || (x < split && buf[x].0 <= buf[y].0);
        let next = if take_x {
            x += 1;
            buf[x - 1]
        } else {
            y += 1;
            buf[y - 1]
        };
        current = match current {
            Some((s, e)) if next.0 <= e => Some((s, e.max(next.1))),
            Some(done) => {
                out.push(done);
                Some(next)
            }
            None => Some(next),
        };
    }
    out.extend(current);
}

/// The intermediate image (associated RGBA, row-major, `size[0]` wide) and the counts.
pub(crate) fn intermediate<A: Accumulate>(
    plan: &Plan<'_>,
    acc: &A,
    cancel: Option<&AtomicBool>,
) -> Result<(Vec<Vec4>, RenderStats), RenderError> {
    let [width, height] = plan.size;
    let bands: Vec<Option<(Vec<Vec4>, RenderStats)>> = (0..height.div_ceil(BAND))
        .into_par_iter()
        .map(|band| {
            let rows = band * BAND..((band + 1) * BAND).min(height);
            composite_band(plan, acc, rows, cancel)
        })
        .collect();
    let mut pixels = Vec::with_capacity(width * height);
    let mut stats = RenderStats::default();
    for band in bands {
        let (part, counts) = band.ok_or(RenderError::Cancelled)?;
        pixels.extend_from_slice(&part);
        stats.merge(&counts);
    }
    Ok((pixels, stats))
}

/// Rows `rows` of the intermediate image through every slice; `None` when cancelled.
fn composite_band<A: Accumulate>(
    plan: &Plan<'_>,
    acc: &A,
    rows: std::ops::Range<usize>,
    cancel: Option<&AtomicBool>,
) -> Option<(Vec<Vec4>, RenderStats)> {
    let width = plan.size[0];
    let n_b = plan.encoding.permuted_dims()[1] as i64;
    let mut pixels = vec![Vec4::ZERO; rows.len() * width];
    // Per row: next[u] = u for a pixel that takes samples; a sentinel at the end.
    let mut next: Vec<u32> = Vec::new();
    if A::TERMINATES {
        next = (0..rows.len()).flat_map(|_| 0..=width as u32).collect();
    }
    let mut stats = RenderStats { rays: (rows.len() * width) as u64, ..RenderStats::default() };
    let mut positions = 0u64;
    let (mut fed, mut merged) = (Vec::new(), Vec::new());
    let (first, last) = (rows.start as i64, rows.end as i64 - 1);
    for slice in &plan.slices {
        if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            return None;
        }
        for v in slice.rows[0].max(first)..=slice.rows[1].min(last) {
            let [u_lo, u_hi] = plan.kept_pixels(slice, v);
            if u_lo > u_hi {
                continue;
            }
            positions += (u_hi - u_lo + 1) as u64;
            // The voxel scanlines feeding row v: j1 − 1 (weight wb[0]) and j1.
            let j1 = v - slice.shift[1];
            let line = |j: i64, weight: f32| {
                (weight > 0.0 && (0..n_b).contains(&j))
                    .then(|| plan.encoding.scanline(j as usize, slice.k))
            };
            let lines = [line(j1 - 1, slice.wb[0]), line(j1, slice.wb[1])];
            // The pixels some non-transparent voxel feeds, inside the kept part.
            fed.clear();
            if let Some(l) = lines[0] {
                push_intervals(&mut fed, l, slice.shift[0], slice.wa);
            }
            let split = fed.len();
            if let Some(l) = lines[1] {
                push_intervals(&mut fed, l, slice.shift[0], slice.wa);
            }
            merge_intervals(&fed, split, &mut merged);
            for span in merged.iter_mut() {
                *span = (span.0.max(u_lo), span.1.min(u_hi + 1));
            }
            let row = (v - first) as usize;
            let line_next: &mut [u32] = if A::TERMINATES {
                &mut next[row * (width + 1)..(row + 1) * (width + 1)]
            } else {
                &mut []
            };
            let row = Row {
                pixels: &mut pixels[row * width..(row + 1) * width],
                next: line_next,
                cursors: lines.map(|l| l.map(Cursor::new)),
            };
            row.sample(acc, slice, &merged, &mut stats);
        }
    }
    stats.skipped = positions - stats.samples;
    Some((pixels, stats))
}

/// One intermediate row while one slice is composited into it.
struct Row<'r, 'e> {
    pixels: &'r mut [Vec4],
    /// The row's opaque-pixel links (empty when pixels cannot become opaque).
    next: &'r mut [u32],
    /// The two voxel scanlines feeding the row (absent where their weight is zero).
    cursors: [Option<Cursor<'e>>; 2],
}

impl Row<'_, '_> {
    /// Samples `slice` at the pixels of `spans` (sorted, disjoint) that are not opaque.
    #[inline(always)]
    fn sample<A: Accumulate>(
        mut self,
        acc: &A,
        slice: &SlicePlan,
        spans: &[(i64, i64)],
        stats: &mut RenderStats,
    ) {
        let w = [
            slice.wb[0] * slice.wa[0],
            slice.wb[0] * slice.wa[1],
            slice.wb[1] * slice.wa[0],
            slice.wb[1] * slice.wa[1],
        ];
        let use_left = slice.wa[0] > 0.0;
        let load = |cursor: &mut Option<Cursor<'_>>, i: i64| {
            cursor.as_mut().and_then(|c| c.get(i)).map_or(Vec4::ZERO, |v| acc.load(v))
        };
        // The right-hand column of the last pixel sampled, reused as the next one's left.
        let mut carry: Option<(i64, [Vec4; 2])> = None;
        for &(start, end) in spans {
            let mut u = start;
            while u < end {
                if A::TERMINATES {
                    u = next_open(self.next, u as usize) as i64;
                    if u >= end {
                        break;
                    }
                }
                let i1 = u - slice.shift[0];
                let left = match carry {
                    Some((p, c)) if p + 1 == u => c,
                    _ if use_left => {
                        [load(&mut self.cursors[0], i1 - 1), load(&mut self.cursors[1], i1 - 1)]
                    }
                    _ => [Vec4::ZERO; 2],
                };
                let right = [load(&mut self.cursors[0], i1), load(&mut self.cursors[1], i1)];
                carry = Some((u, right));
                let sample = w[0] * left[0] + w[1] * right[0] + w[2] * left[1] + w[3] * right[1];
                stats.samples += 1;
                if acc.add(&mut self.pixels[u as usize], sample) {
                    self.next[u as usize] = u as u32 + 1;
                    stats.terminated += 1;
                }
                u += 1;
            }
        }
    }
}
