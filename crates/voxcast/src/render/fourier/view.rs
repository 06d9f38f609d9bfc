//! One view: the 2D grid of the projection, the central slice on it, and the inverse 2D DFT
//! evaluated at the pixel centres.
//!
//! Coordinates are the camera's pixel coordinates (x, y) (pixel centres at the integers) and
//! the depth t along the rays, so `B = [du dv dir]` maps them to world offsets and
//! `B⁻¹·A` (A = world-from-voxel) maps voxel offsets to them. For the projection P(x, y)
//! (world-unit line integrals), the projection-slice theorem reads
//! `P̂(κ) = |det A| / |det B| · e^{−2πi κ·q} · G(ω)`, `ω = (B⁻¹A)ᵀ·(κ_x, κ_y, 0)` cycles per
//! voxel, where G is the volume's spectrum about its DFT origin voxel and q that voxel's pixel
//! position; for the trilinear field G is weighted by the tent's `Π_a sinc²(ω_a)`.
//!
//! Along each image axis the grid either
//! - lies on the pixel centres, `k` points per pixel with `k > 2·κ_max` so that the kept
//!   spectrum does not wrap (any view), or
//! - lies on the projected planes of a voxel axis that is in the image plane and along this
//!   image axis (axis views, and orbits turned about one axis only): the projection is linear
//!   between those planes, and sampling on them folds the tent's lobes onto one period —
//!   `Σ_j sinc²(ω + j) = 1` — so that axis needs no weight and no cutoff, and linear
//!   interpolation between the planes is exact.
//!
//! The grid's period exceeds the projected reach of the field plus a margin, so that the
//! periodic copies of the projection do not overlap the pixels.

use glam::{DMat3, DVec3};
use rayon::prelude::*;
use rustfft::num_complex::Complex;
use rustfft::FftPlanner;
use std::sync::atomic::AtomicBool;

use super::spectrum::Spectrum;
use super::{cancelled, kernel, limited, FourierOptions, Reconstruction, MAX_GRID_SIDE};
use crate::camera::{Camera, ParallelGrid};
use crate::render::{Limitation, RenderError};
use crate::volume::Volume;

/// The grid along one image axis.
#[derive(Debug, Clone)]
struct AxisGrid {
    /// Pixel coordinate of grid index 0.
    origin: f64,
    /// Pixels between grid points.
    spacing: f64,
    /// Grid points per pixel when the grid lies on the pixel centres.
    per_pixel: Option<usize>,
    /// DFT size.
    size: usize,
    /// Kept frequency indices: |j| ≤ kmax.
    kmax: usize,
}

impl AxisGrid {
    /// Period in pixels.
    fn period(&self) -> f64 {
        self.size as f64 * self.spacing
    }

    /// The grid points that give pixel `p`'s value: (index, index, weight of the second).
    fn taps(&self, p: usize) -> (usize, usize, f64) {
        if let Some(k) = self.per_pixel {
            let i = (p * k) % self.size;
            return (i, i, 0.0);
        }
        let u = (p as f64 - self.origin) / self.spacing;
        let j = u.floor();
        let f = u - j;
        let n = self.size as i64;
        let i0 = (j as i64).rem_euclid(n) as usize;
        let i1 = (j as i64 + 1).rem_euclid(n) as usize;
        if f < 1e-9 {
            (i0, i0, 0.0)
        } else {
            (i0, i1, f)
        }
    }
}

/// The plan of one view.
#[derive(Debug, Clone)]
pub(crate) struct ViewPlan {
    axes: [AxisGrid; 2],
    /// Voxel-space frequency (cycles per voxel) per unit of the frequency index, per axis.
    omega: [DVec3; 2],
    /// Pixel position of the DFT origin voxel relative to each axis' grid origin.
    shift: [f64; 2],
    /// |det A| / |det B| / (L_x·L_y).
    scale: f64,
    /// Kept frequencies per voxel axis: |ω_a| ≤ cutoff, except on folded axes.
    cutoff: f64,
    /// Voxel axes folded onto knots (no tent weight, no cutoff).
    folded: [bool; 3],
    reconstruction: Reconstruction,
}

/// `sinc(x) = sin(πx)/(πx)`.
fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-8 {
        1.0
    } else {
        let p = std::f64::consts::PI * x;
        p.sin() / p
    }
}

/// `e^{−2πi·f}` for a phase of `f` cycles.
fn phase(f: f64) -> Complex<f64> {
    let f = f - f.round();
    let (s, c) = (-2.0 * std::f64::consts::PI * f).sin_cos();
    Complex::new(c, s)
}

/// The voxel axis that image axis `i` follows alone, if any: row i of `pixel_from_voxel`
/// has one non-zero entry a, and the other image axis does not depend on axis a.
fn aligned_axis(pixel_from_voxel: &DMat3, i: usize) -> Option<usize> {
    let (row, other) = (pixel_from_voxel.row(i), pixel_from_voxel.row(1 - i));
    let a = (0..3).max_by(|&p, &q| row[p].abs().total_cmp(&row[q].abs()))?;
    let tiny = |v: DVec3, b: usize| v[b].abs() <= 1e-9 * v.abs().max_element();
    let alone = (0..3).filter(|&b| b != a).all(|b| tiny(row, b));
    (alone && tiny(other, a) && row[a] != 0.0).then_some(a)
}

impl ViewPlan {
    pub(crate) fn new(
        volume: &Volume,
        camera: &Camera,
        grid: &ParallelGrid,
        reconstruction: Reconstruction,
        options: &FourierOptions,
    ) -> Result<ViewPlan, RenderError> {
        let geometry = volume.geometry();
        let dims = geometry.dims();
        let a = geometry.world_from_voxel_linear();
        let b = DMat3::from_cols(grid.du, grid.dv, grid.dir);
        let (det_a, det_b) = (a.determinant().abs(), b.determinant().abs());
        if !(det_b.is_finite() && det_b > 1e-300) {
            return Err(limited(Limitation::DegenerateView));
        }
        let pixel_from_voxel = b.inverse() * a;
        let cutoff = match reconstruction {
            Reconstruction::Trilinear => options.lobes as f64,
            Reconstruction::BandLimited => 0.5,
        };
        // The projected reach of the field: the tent reaches one voxel past the bounds.
        let projector = camera.projector();
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for c in 0..8 {
            let pick = |bit: usize| c & (1 << bit) != 0;
            let outer = DVec3::new(
                if pick(0) { dims[0] as f64 } else { -1.0 },
                if pick(1) { dims[1] as f64 } else { -1.0 },
                if pick(2) { dims[2] as f64 } else { -1.0 },
            );
            let inner = DVec3::new(
                if pick(0) { (dims[0] - 1) as f64 } else { 0.0 },
                if pick(1) { (dims[1] - 1) as f64 } else { 0.0 },
                if pick(2) { (dims[2] - 1) as f64 } else { 0.0 },
            );
            let q = projector.project(geometry.world_from_voxel(outer)).expect("orthographic");
            // The bounds must lie ahead of the rays' origins, where the ray caster integrates.
            let depth = projector.project(geometry.world_from_voxel(inner)).expect("orthographic");
            if depth.z < -1e-9 * (1.0 + depth.z.abs()) {
                return Err(limited(Limitation::RaysStartInside));
            }
            for i in 0..2 {
                lo[i] = lo[i].min(q[i]);
                hi[i] = hi[i].max(q[i]);
            }
        }
        let s = DVec3::from_array([0, 1, 2].map(|a| ((dims[a] - 1) / 2) as f64));
        let q = projector.project(geometry.world_from_voxel(s)).expect("orthographic");
        let voxel_from_world = geometry.voxel_from_world_linear();
        let steps = [grid.du, grid.dv].map(|s| voxel_from_world * s);
        let mut folded = [false; 3];
        let mut axes = Vec::with_capacity(2);
        for i in 0..2 {
            let extent = 1.1 * (hi[i] - lo[i]) + 4.0;
            let knots = match reconstruction {
                Reconstruction::Trilinear => aligned_axis(&pixel_from_voxel, i),
                Reconstruction::BandLimited => None,
            };
            let axis = if let Some(a) = knots {
                // Knots on the projected voxel planes of axis a, one period of ω_a.
                folded[a] = true;
                let spacing = pixel_from_voxel.row(i)[a].abs();
                let need = extent / spacing;
                check_side(need)?;
                // Odd, so that the bins are symmetric about 0 and all of them are kept.
                let size = odd_fast_size(need.ceil() as usize);
                AxisGrid { origin: q[i], spacing, per_pixel: None, size, kmax: (size - 1) / 2 }
            } else {
                // |κ| ≤ cutoff·‖A⁻¹·step‖₁ bounds every kept frequency (cycles per pixel).
                let kappa = cutoff * steps[i].abs().element_sum();
                let per_pixel = (2.0 * kappa).floor() + 1.0;
                let need = per_pixel * extent;
                check_side(need)?;
                let size = kernel::fast_size(need.ceil() as usize, false);
                let spacing = 1.0 / per_pixel;
                let period = size as f64 * spacing;
                let kmax = (kappa * period).floor() as usize;
                debug_assert!(2 * kmax < size);
                AxisGrid { origin: 0.0, spacing, per_pixel: Some(per_pixel as usize), size, kmax }
            };
            axes.push(axis);
        }
        let axes: [AxisGrid; 2] = [axes[0].clone(), axes[1].clone()];
        let periods = [axes[0].period(), axes[1].period()];
        Ok(ViewPlan {
            omega: [pixel_from_voxel.row(0) / periods[0], pixel_from_voxel.row(1) / periods[1]],
            shift: [q.x - axes[0].origin, q.y - axes[1].origin],
            scale: det_a / det_b / (periods[0] * periods[1]),
            axes,
            cutoff,
            folded,
            reconstruction,
        })
    }

    /// The central slice: the projection's 2D spectrum at `κ = (jx/L_x, jy/L_y)` for
    /// `jy = 0 … K_y`, `jx = −K_x … K_x` (the other half is its conjugate), scaled so that the
    /// inverse DFT gives line integrals; and the number of interpolated samples.
    pub(crate) fn slice(
        &self,
        spectrum: &Spectrum,
        cancel: Option<&AtomicBool>,
    ) -> Result<(Vec<Complex<f64>>, u64), RenderError> {
        let [kx, ky] = [self.axes[0].kmax as i64, self.axes[1].kmax as i64];
        let periods = [self.axes[0].period(), self.axes[1].period()];
        let columns = (2 * kx + 1) as usize;
        let bins = DVec3::from_array(spectrum.sizes.map(|m| m as f64));
        let phase_x: Vec<Complex<f64>> =
            (-kx..=kx).map(|j| phase(j as f64 * self.shift[0] / periods[0])).collect();
        let limit = self.cutoff * (1.0 + 1e-12);
        let rows: Vec<Option<(Vec<Complex<f64>>, u64)>> = (0..=ky)
            .into_par_iter()
            .map(|jy| {
                if cancelled(cancel) {
                    return None;
                }
                let row_phase = phase(jy as f64 * self.shift[1] / periods[1]) * self.scale;
                let mut out = vec![Complex::new(0.0, 0.0); columns];
                let mut samples = 0u64;
                for (c, jx) in (-kx..=kx).enumerate() {
                    let omega = jx as f64 * self.omega[0] + jy as f64 * self.omega[1];
                    let mut weight = 1.0;
                    let mut kept = true;
                    for a in (0..3).filter(|&a| !self.folded[a]) {
                        kept &= omega[a].abs() <= limit;
                        if self.reconstruction == Reconstruction::Trilinear {
                            weight *= sinc(omega[a]).powi(2);
                        }
                    }
                    if !kept {
                        continue;
                    }
                    let value = spectrum.interpolate((omega * bins).to_array());
                    out[c] = value * (phase_x[c] * row_phase * weight);
                    samples += 1;
                }
                Some((out, samples))
            })
            .collect();
        let mut slice = Vec::with_capacity(columns * (ky as usize + 1));
        let mut samples = 0;
        for row in rows {
            let (row, n) = row.ok_or(RenderError::Cancelled)?;
            slice.extend_from_slice(&row);
            samples += n;
        }
        Ok((slice, samples))
    }

    /// The inverse 2D DFT of the slice at the grid points the pixels need, then the pixels
    /// (linear between knots): the line integral per pixel, row-major. Rows of the spectrum
    /// first (only the kept half: the projection is real), then one column per grid point
    /// needed along x.
    pub(crate) fn inverse(
        &self,
        slice: Vec<Complex<f64>>,
        width: usize,
        height: usize,
        cancel: Option<&AtomicBool>,
    ) -> Result<Vec<f64>, RenderError> {
        let [gx, gy] = &self.axes;
        let (nx, ny, kx) = (gx.size, gy.size, gx.kmax);
        let columns = 2 * kx + 1;
        let mut planner = FftPlanner::<f64>::new();
        let fft_x = planner.plan_fft_inverse(nx);
        let fft_y = planner.plan_fft_inverse(ny);
        let x_taps: Vec<(usize, usize, f64)> = (0..width).map(|x| gx.taps(x)).collect();
        let y_taps: Vec<(usize, usize, f64)> = (0..height).map(|y| gy.taps(y)).collect();
        let (x_needed, x_slot) = needed(&x_taps, nx);
        let (y_needed, y_slot) = needed(&y_taps, ny);
        // Along x, per kept row jy ≥ 0, at the needed x grid points.
        let rows: Vec<Vec<Complex<f64>>> = slice
            .par_chunks(columns)
            .map(|row| {
                let mut buffer = vec![Complex::new(0.0, 0.0); nx];
                for (c, v) in row.iter().enumerate() {
                    let j = c as i64 - kx as i64;
                    buffer[j.rem_euclid(nx as i64) as usize] = *v;
                }
                fft_x.process(&mut buffer);
                x_needed.iter().map(|&i| buffer[i]).collect()
            })
            .collect();
        if cancelled(cancel) {
            return Err(RenderError::Cancelled);
        }
        // Along y, per needed x grid point, with T[−jy] = conj T[jy].
        let grid: Vec<Vec<f64>> = (0..x_needed.len())
            .into_par_iter()
            .map(|c| {
                let mut buffer = vec![Complex::new(0.0, 0.0); ny];
                for (jy, row) in rows.iter().enumerate() {
                    buffer[jy] = row[c];
                    if jy > 0 {
                        buffer[ny - jy] = row[c].conj();
                    }
                }
                fft_y.process(&mut buffer);
                y_needed.iter().map(|&i| buffer[i].re).collect()
            })
            .collect();
        let at = |ix: usize, iy: usize| grid[x_slot[ix]][y_slot[iy]];
        let mut out = vec![0.0; width * height];
        out.par_chunks_mut(width).zip(&y_taps).for_each(|(row, &(y0, y1, fy))| {
            for (v, &(x0, x1, fx)) in row.iter_mut().zip(&x_taps) {
                let top = (1.0 - fx) * at(x0, y0) + fx * at(x1, y0);
                let bottom = (1.0 - fx) * at(x0, y1) + fx * at(x1, y1);
                *v = (1.0 - fy) * top + fy * bottom;
            }
        });
        Ok(out)
    }
}

/// The distinct grid indices that `taps` read, and each index's slot among them.
fn needed(taps: &[(usize, usize, f64)], size: usize) -> (Vec<usize>, Vec<usize>) {
    let mut slot = vec![usize::MAX; size];
    let mut list = Vec::new();
    for &(a, b, _) in taps {
        for i in [a, b] {
            if slot[i] == usize::MAX {
                slot[i] = list.len();
                list.push(i);
            }
        }
    }
    (list, slot)
}

fn check_side(need: f64) -> Result<(), RenderError> {
    if need.is_finite() && need <= MAX_GRID_SIDE as f64 {
        return Ok(());
    }
    Err(limited(Limitation::GridTooLarge { need, limit: MAX_GRID_SIDE }))
}

/// The smallest odd `n ≥ at_least` with prime factors 3, 5 and 7 only.
fn odd_fast_size(at_least: usize) -> usize {
    let mut n = at_least.max(1) | 1;
    loop {
        let mut m = n;
        for p in [3, 5, 7] {
            while m.is_multiple_of(p) {
                m /= p;
            }
        }
        if m == 1 {
            return n;
        }
        n += 2;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn odd_sizes() {
        assert_eq!(odd_fast_size(70), 75);
        assert_eq!(odd_fast_size(1), 1);
        assert_eq!(odd_fast_size(126), 135);
    }

    #[test]
    fn knots_interpolate_between_planes() {
        let g = AxisGrid { origin: 2.5, spacing: 2.0, per_pixel: None, size: 9, kmax: 4 };
        assert_eq!(g.taps(3), (0, 1, 0.25));
        assert_eq!(g.taps(0), (7, 8, 0.75));
        let p = AxisGrid { origin: 0.0, spacing: 0.5, per_pixel: Some(2), size: 10, kmax: 2 };
        assert_eq!(p.taps(6), (2, 2, 0.0));
    }
}
