//! The run-length-encoded classified volume (Lacroute and Levoy 1994, §4.1).
//!
//! For one principal axis c the volume is stored slice by slice (along c), each slice row by
//! row (along b), each row (a scanline, along a) as alternating runs of transparent and
//! non-transparent voxels, starting with a transparent run (possibly empty). Only the
//! non-transparent voxels are stored, in scanline order; the compositing loop walks the runs
//! and never touches a transparent voxel. A voxel is transparent when the transfer function
//! gives it zero opacity (times its gradient-opacity factor, when the TF has one). For MIP
//! the runs are on the value instead: a voxel is left out when neither it nor any of its
//! eight neighbours in the slice exceeds the largest value the TF shows as nothing, so that
//! a sample missing one of its four voxels cannot show.
//!
//! A stored voxel keeps its value (its colour and opacity are the TF's at that value,
//! looked up per frame so that the opacity can be corrected for the view's sample distance),
//! its quantised gradient normal and its gradient-opacity factor.

use glam::{Mat3, Vec3};
use rayon::prelude::*;

use super::normal::{self, NO_NORMAL};
use crate::classify::lut::TransferLut;
use crate::classify::GradientOpacity;
use crate::volume::Voxel;

/// One non-transparent voxel of the classified volume.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClassifiedVoxel {
    /// The voxel's value (data units).
    pub value: f32,
    /// The quantised direction of its world gradient ([`super::NO_NORMAL`] where the gradient
    /// vanished or normals were not computed).
    pub normal: u16,
    /// Its gradient-opacity factor in units of 1/65535 (65535 when the TF has none).
    pub opacity_factor: u16,
}

/// The classified volume run-length encoded for one principal axis.
#[derive(Debug, Clone, PartialEq)]
pub struct RunLengthVolume {
    /// Voxel axes `[a, b, c]`: along scanlines, along rows of a slice, across slices.
    axes: [usize; 3],
    /// Voxels along a, b and c.
    dims: [usize; 3],
    /// Run lengths of every scanline, scanline after scanline.
    runs: Vec<u32>,
    /// Where each scanline's runs start in `runs` (one more entry than scanlines).
    row_runs: Vec<usize>,
    /// Where each scanline's voxels start in `voxels` (one more entry than scanlines).
    row_voxels: Vec<usize>,
    /// The non-transparent voxels in scanline order.
    voxels: Vec<ClassifiedVoxel>,
}

/// One scanline: its runs (transparent first, alternating) and its stored voxels.
#[derive(Debug, Clone, Copy)]
pub struct Scanline<'a> {
    /// Run lengths; even positions are transparent runs, odd ones non-transparent.
    pub runs: &'a [u32],
    /// The non-transparent voxels, in order.
    pub voxels: &'a [ClassifiedVoxel],
}

impl<'a> Scanline<'a> {
    /// The non-transparent runs as `(first voxel index along a, its voxels)`.
    pub fn visible_runs(&self) -> impl Iterator<Item = (usize, &'a [ClassifiedVoxel])> + 'a {
        let (runs, voxels) = (self.runs, self.voxels);
        let mut start = 0usize;
        let mut stored = 0usize;
        runs.iter().enumerate().filter_map(move |(r, &len)| {
            let len = len as usize;
            let here = (start, stored);
            start += len;
            if r % 2 == 1 {
                stored += len;
                Some((here.0, &voxels[here.1..here.1 + len]))
            } else {
                None
            }
        })
    }
}

impl RunLengthVolume {
    /// Voxel axes `[a, b, c]`: along scanlines, along the rows of a slice, across slices.
    pub fn axes(&self) -> [usize; 3] {
        self.axes
    }

    /// Voxels along a, b and c.
    pub fn permuted_dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Scanline `j` (along b) of slice `k` (along c).
    #[inline]
    pub fn scanline(&self, j: usize, k: usize) -> Scanline<'_> {
        let r = k * self.dims[1] + j;
        Scanline {
            runs: &self.runs[self.row_runs[r]..self.row_runs[r + 1]],
            voxels: &self.voxels[self.row_voxels[r]..self.row_voxels[r + 1]],
        }
    }

    /// The number of stored (non-transparent) voxels.
    pub fn stored_voxels(&self) -> usize {
        self.voxels.len()
    }

    /// The number of runs over all scanlines.
    pub fn run_count(&self) -> usize {
        self.runs.len()
    }

    /// Bytes the encoding takes (runs, scanline offsets and voxels).
    pub fn bytes(&self) -> usize {
        self.runs.len() * 4
            + (self.row_runs.len() + self.row_voxels.len()) * std::mem::size_of::<usize>()
            + self.voxels.len() * std::mem::size_of::<ClassifiedVoxel>()
    }

    /// Expands the runs back into one entry per voxel, in the volume's storage order (x
    /// fastest): `None` for the transparent voxels.
    pub fn decode(&self) -> Vec<Option<ClassifiedVoxel>> {
        let [a, b, c] = self.axes;
        let [na, nb, nc] = self.dims;
        let mut dims = [0usize; 3];
        (dims[a], dims[b], dims[c]) = (na, nb, nc);
        let mut out = vec![None; na * nb * nc];
        for k in 0..nc {
            for j in 0..nb {
                for (start, voxels) in self.scanline(j, k).visible_runs() {
                    for (n, v) in voxels.iter().enumerate() {
                        let mut p = [0usize; 3];
                        (p[a], p[b], p[c]) = (start + n, j, k);
                        out[p[0] + dims[0] * (p[1] + dims[1] * p[2])] = Some(*v);
                    }
                }
            }
        }
        out
    }
}

/// Decides, voxel by voxel, what the classified volume stores.
pub(crate) struct Classifier<'a, T> {
    pub data: &'a [T],
    pub dims: [usize; 3],
    pub spacing: [f32; 3],
    /// `D^{-T}`: per-axis gradient to world gradient.
    pub world_gradient: Mat3,
    /// Gradients shorter than this count as vanished (no shading there).
    pub min_gradient: f32,
    /// The TF with its own (uncorrected) opacity.
    pub lut: &'a TransferLut,
    pub gradient_opacity: Option<&'a GradientOpacity>,
    /// Whether to store gradient normals (for shading).
    pub normals: bool,
    /// For a projection (MIP), the value at or below which a voxel cannot show: the voxels
    /// stored are those within one voxel, in their slice, of a value above it, so that every
    /// bilinear sample that could show has its four voxels. `None` for DVR.
    pub projection: Option<f32>,
}

impl<T: Voxel> Classifier<'_, T> {
    #[inline(always)]
    fn at(&self, i: usize, j: usize, k: usize) -> f32 {
        self.data[i + self.dims[0] * (j + self.dims[1] * k)].to_f32()
    }

    /// The per-axis gradient at voxel centre `p`, as [`crate::sample::Sampler::axis_gradient`]
    /// gives it there: central differences, one-sided at the border, zero along an axis of
    /// one voxel.
    fn axis_gradient(&self, p: [usize; 3]) -> Vec3 {
        let mut out = [0.0f32; 3];
        for (axis, o) in out.iter_mut().enumerate() {
            let n = self.dims[axis];
            if n <= 1 {
                continue;
            }
            let (lo, hi) = (p[axis].saturating_sub(1), (p[axis] + 1).min(n - 1));
            let (mut pa, mut pb) = (p, p);
            pa[axis] = lo;
            pb[axis] = hi;
            let fa = self.at(pa[0], pa[1], pa[2]);
            let fb = self.at(pb[0], pb[1], pb[2]);
            *o = (fb - fa) / ((hi - lo) as f32 * self.spacing[axis]);
        }
        Vec3::from(out)
    }

    /// Voxel `p` (storage axes) classified, or `None` when it is transparent.
    #[inline]
    pub fn classify(&self, p: [usize; 3]) -> Option<ClassifiedVoxel> {
        let value = self.at(p[0], p[1], p[2]);
        if self.lut.lookup(value).w <= 0.0 {
            return None;
        }
        if !self.normals && self.gradient_opacity.is_none() {
            return Some(ClassifiedVoxel { value, normal: NO_NORMAL, opacity_factor: u16::MAX });
        }
        let g = self.world_gradient * self.axis_gradient(p);
        let magnitude = g.length();
        let opacity_factor = match self.gradient_opacity {
            None => u16::MAX,
            Some(go) => (go.factor_at(magnitude as f64).clamp(0.0, 1.0) * 65535.0).round() as u16,
        };
        if opacity_factor == 0 {
            return None;
        }
        let normal = if self.normals && magnitude > self.min_gradient {
            normal::encode(g / magnitude)
        } else {
            NO_NORMAL
        };
        Some(ClassifiedVoxel { value, normal, opacity_factor })
    }

    /// For a projection: which voxels of slice `k` (scanline-major, `n_a × n_b`) are within
    /// one voxel of a value above `threshold` (a 3 × 3 dilation in the slice).
    fn near_visible(&self, axes: [usize; 3], k: usize, threshold: f32) -> Vec<bool> {
        let [a, b, c] = axes;
        let (na, nb) = (self.dims[a], self.dims[b]);
        let mut p = [0usize; 3];
        p[c] = k;
        // Along the scanline, then across the rows.
        let mut along = vec![false; na * nb];
        for j in 0..nb {
            p[b] = j;
            for i in 0..na {
                p[a] = i;
                if self.at(p[0], p[1], p[2]) > threshold {
                    let row = &mut along[j * na..(j + 1) * na];
                    row[i.saturating_sub(1)..(i + 2).min(na)].iter_mut().for_each(|x| *x = true);
                }
            }
        }
        let mut near = vec![false; na * nb];
        for j in 0..nb {
            for dj in j.saturating_sub(1)..(j + 2).min(nb) {
                for i in 0..na {
                    near[j * na + i] |= along[dj * na + i];
                }
            }
        }
        near
    }

    /// The encoding for scanlines along `axes[0]`, rows along `axes[1]` and slices along
    /// `axes[2]`; slices are classified in parallel and joined in order.
    pub fn encode(&self, axes: [usize; 3]) -> RunLengthVolume {
        let [a, b, c] = axes;
        let dims = [self.dims[a], self.dims[b], self.dims[c]];
        let slices: Vec<(Vec<u32>, Vec<usize>, Vec<ClassifiedVoxel>)> = (0..dims[2])
            .into_par_iter()
            .map(|k| {
                let (mut runs, mut run_ends, mut voxels) = (Vec::new(), Vec::new(), Vec::new());
                let near = self.projection.map(|t| self.near_visible(axes, k, t));
                let mut p = [0usize; 3];
                p[c] = k;
                for j in 0..dims[1] {
                    p[b] = j;
                    let (mut visible, mut len) = (false, 0u32);
                    for i in 0..dims[0] {
                        p[a] = i;
                        let voxel = match &near {
                            None => self.classify(p),
                            Some(near) => near[j * dims[0] + i].then(|| ClassifiedVoxel {
                                value: self.at(p[0], p[1], p[2]),
                                normal: NO_NORMAL,
                                opacity_factor: u16::MAX,
                            }),
                        };
                        if voxel.is_some() != visible {
                            runs.push(len);
                            (visible, len) = (!visible, 0);
                        }
                        len += 1;
                        voxels.extend(voxel);
                    }
                    runs.push(len);
                    run_ends.push(runs.len());
                    run_ends.push(voxels.len());
                }
                (runs, run_ends, voxels)
            })
            .collect();
        let scanlines = dims[1] * dims[2];
        let mut out = RunLengthVolume {
            axes,
            dims,
            runs: Vec::with_capacity(slices.iter().map(|s| s.0.len()).sum()),
            row_runs: Vec::with_capacity(scanlines + 1),
            row_voxels: Vec::with_capacity(scanlines + 1),
            voxels: Vec::with_capacity(slices.iter().map(|s| s.2.len()).sum()),
        };
        out.row_runs.push(0);
        out.row_voxels.push(0);
        for (runs, ends, voxels) in slices {
            let (r0, v0) = (out.runs.len(), out.voxels.len());
            for end in ends.chunks_exact(2) {
                out.row_runs.push(r0 + end[0]);
                out.row_voxels.push(v0 + end[1]);
            }
            out.runs.extend_from_slice(&runs);
            out.voxels.extend_from_slice(&voxels);
        }
        out
    }
}
