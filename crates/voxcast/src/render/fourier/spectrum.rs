//! The 3D spectrum of the zero-padded, deapodised volume, and its interpolation at any
//! frequency.
//!
//! Voxel p sits at DFT index `m = (p − s) mod M` per axis, s = ⌊(n − 1)/2⌋, so the volume's
//! centre is at the DFT origin (up to half a voxel; the projection's phase accounts for the
//! rest). Before the transform each voxel is divided by the kernel's transform at its offset,
//! `Π_a Ĉ_a(m_a / M_a)`, so that interpolating the spectrum with the kernel gives back the
//! spectrum of the volume itself, up to the aliased copies that the padding pushes out of
//! the kernel's spatial window (see [`super::kernel`]).
//!
//! The data are real, so only `kx = 0 … M_x/2` is kept (a real-to-complex FFT along x), plus a
//! halo of W/2 + 1 columns on each side filled from the Hermitian symmetry
//! `X(−k) = conj X(k)`, so that every tap along x reads one contiguous run. The transform runs
//! x rows, then y columns plane by plane, then z columns by y row, each stage over a fixed
//! partition with rayon; every 1D FFT is the same computation whichever thread runs it, so the
//! spectrum does not depend on the thread count.

use rayon::prelude::*;
use realfft::RealFftPlanner;
use rustfft::num_complex::Complex;
use rustfft::FftPlanner;
use std::sync::atomic::{AtomicBool, Ordering};

use super::kernel::{KaiserBessel, MAX_TAPS};
use crate::render::RenderError;
use crate::volume::{Volume, Voxel};
use crate::with_voxels;

/// The half spectrum, `[kz][ky][kx]` with kx fastest (halo included).
#[derive(Clone)]
pub(crate) struct Spectrum {
    /// Padded sizes M per axis.
    pub sizes: [usize; 3],
    /// The DFT origin s per axis (in voxel indices).
    pub origin: [usize; 3],
    /// Columns per row: M_x/2 + 1 + 2·halo.
    row: usize,
    /// Columns of halo on each side.
    halo: usize,
    /// One kernel per axis (β follows each axis' oversampling).
    kernels: [KaiserBessel; 3],
    data: Vec<Complex<f32>>,
}

impl std::fmt::Debug for Spectrum {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Spectrum")
            .field("sizes", &self.sizes)
            .field("origin", &self.origin)
            .field("taps", &self.kernels[0].taps())
            .field("bytes", &self.bytes())
            .finish()
    }
}

/// Bytes the spectrum of `dims` at `sizes` takes, or `None` on overflow.
pub(crate) fn spectrum_bytes(sizes: [usize; 3], taps: usize) -> Option<u64> {
    let row = (sizes[0] / 2 + 1 + 2 * halo(taps)) as u64;
    row.checked_mul(sizes[1] as u64)?
        .checked_mul(sizes[2] as u64)?
        .checked_mul(std::mem::size_of::<Complex<f32>>() as u64)
}

fn halo(taps: usize) -> usize {
    taps / 2 + 1
}

fn cancelled(cancel: Option<&AtomicBool>) -> bool {
    cancel.is_some_and(|c| c.load(Ordering::Relaxed))
}

impl Spectrum {
    /// The spectrum of `volume` padded to `sizes` (each at least the dims), with kernels of
    /// `taps` taps. The caller has checked the memory limit and that the values are finite.
    pub(crate) fn build(
        volume: &Volume,
        sizes: [usize; 3],
        taps: usize,
        cancel: Option<&AtomicBool>,
    ) -> Result<Spectrum, RenderError> {
        let dims = volume.dims();
        let kernels: [KaiserBessel; 3] =
            std::array::from_fn(|a| KaiserBessel::new(taps, sizes[a] as f64 / dims[a] as f64));
        let origin = dims.map(|n| (n - 1) / 2);
        let halo = halo(taps);
        let row = sizes[0] / 2 + 1 + 2 * halo;
        let mut spectrum = Spectrum {
            sizes,
            origin,
            row,
            halo,
            kernels,
            data: vec![Complex::new(0.0, 0.0); row * sizes[1] * sizes[2]],
        };
        with_voxels!(volume.data(), v => spectrum.transform_rows(v, dims));
        if cancelled(cancel) {
            return Err(RenderError::Cancelled);
        }
        spectrum.transform_columns();
        if cancelled(cancel) {
            return Err(RenderError::Cancelled);
        }
        spectrum.transform_depth();
        spectrum.fill_halo();
        Ok(spectrum)
    }

    /// The deapodisation weights 1/Ĉ(m/M) of one axis, per voxel index.
    fn deapodisation(&self, axis: usize, n: usize) -> Vec<f32> {
        let (s, m) = (self.origin[axis] as f64, self.sizes[axis] as f64);
        (0..n).map(|p| (1.0 / self.kernels[axis].transform((p as f64 - s) / m)) as f32).collect()
    }

    /// Where voxel index `p` of `axis` lands in the padded grid.
    fn padded_index(&self, axis: usize, p: usize) -> usize {
        let m = self.sizes[axis];
        (p + m - self.origin[axis]) % m
    }

    /// Stage 1: every x row holding voxels, deapodised, through a real-to-complex FFT.
    fn transform_rows<T: Voxel>(&mut self, voxels: &[T], dims: [usize; 3]) {
        let [nx, ny, nz] = dims;
        let [mx, my, mz] = self.sizes;
        let weights =
            [self.deapodisation(0, nx), self.deapodisation(1, ny), self.deapodisation(2, nz)];
        // Which voxel row (y, z) lands at each padded (iy, iz), if any.
        let mut source_y = vec![None; my];
        for y in 0..ny {
            source_y[self.padded_index(1, y)] = Some(y);
        }
        let mut source_z = vec![None; mz];
        for z in 0..nz {
            source_z[self.padded_index(2, z)] = Some(z);
        }
        let x_index: Vec<usize> = (0..nx).map(|x| self.padded_index(0, x)).collect();
        let fft = RealFftPlanner::<f32>::new().plan_fft_forward(mx);
        let (row, halo) = (self.row, self.halo);
        self.data.par_chunks_mut(row * my).enumerate().for_each(|(iz, plane)| {
            let Some(z) = source_z[iz] else { return };
            let mut input = fft.make_input_vec();
            let mut output = fft.make_output_vec();
            let mut scratch = fft.make_scratch_vec();
            for (iy, out) in plane.chunks_mut(row).enumerate() {
                let Some(y) = source_y[iy] else { continue };
                input.iter_mut().for_each(|v| *v = 0.0);
                let wyz = weights[1][y] * weights[2][z];
                let base = nx * (y + ny * z);
                for (x, &ix) in x_index.iter().enumerate() {
                    input[ix] = voxels[base + x].to_f32() * (weights[0][x] * wyz);
                }
                fft.process_with_scratch(&mut input, &mut output, &mut scratch)
                    .expect("buffer sizes come from the plan");
                out[halo..halo + output.len()].copy_from_slice(&output);
            }
        });
    }

    /// Stage 2: the y transform, plane by plane (planes without voxels stay zero).
    fn transform_columns(&mut self) {
        let [mx, my, _] = self.sizes;
        let (row, halo, width) = (self.row, self.halo, mx / 2 + 1);
        let fft = FftPlanner::<f32>::new().plan_fft_forward(my);
        self.data.par_chunks_mut(row * my).for_each(|plane| {
            if plane.iter().all(|c| c.re == 0.0 && c.im == 0.0) {
                return;
            }
            let mut buffer = vec![Complex::new(0.0f32, 0.0); width * my];
            for (iy, r) in plane.chunks(row).enumerate() {
                for kx in 0..width {
                    buffer[kx * my + iy] = r[halo + kx];
                }
            }
            fft.process(&mut buffer);
            for (iy, r) in plane.chunks_mut(row).enumerate() {
                for kx in 0..width {
                    r[halo + kx] = buffer[kx * my + iy];
                }
            }
        });
    }

    /// Stage 3: the z transform, one y row of every plane at a time.
    fn transform_depth(&mut self) {
        let [mx, my, mz] = self.sizes;
        let (row, halo, width) = (self.row, self.halo, mx / 2 + 1);
        let fft = FftPlanner::<f32>::new().plan_fft_forward(mz);
        // Gather, per ky, the rows of that ky in every plane (disjoint mutable slices).
        let mut by_ky: Vec<Vec<&mut [Complex<f32>]>> =
            (0..my).map(|_| Vec::with_capacity(mz)).collect();
        for (r, chunk) in self.data.chunks_mut(row).enumerate() {
            by_ky[r % my].push(chunk);
        }
        by_ky.into_par_iter().for_each(|mut rows| {
            let mut buffer = vec![Complex::new(0.0f32, 0.0); width * mz];
            for (iz, r) in rows.iter().enumerate() {
                for kx in 0..width {
                    buffer[kx * mz + iz] = r[halo + kx];
                }
            }
            fft.process(&mut buffer);
            for (iz, r) in rows.iter_mut().enumerate() {
                for kx in 0..width {
                    r[halo + kx] = buffer[kx * mz + iz];
                }
            }
        });
    }

    /// The halo columns from `X(kx, ky, kz) = conj X(−kx, −ky, −kz)` (indices mod M).
    fn fill_halo(&mut self) {
        let [mx, my, mz] = self.sizes;
        let (row, halo, width) = (self.row, self.halo, mx / 2 + 1);
        let halo_columns: Vec<usize> = (0..halo).chain(halo + width..row).collect();
        let data = &self.data;
        let values: Vec<Complex<f32>> = (0..my * mz)
            .into_par_iter()
            .flat_map_iter(|r| {
                let (ky, kz) = (r % my, r / my);
                let mirror = ((mz - kz) % mz) * my + (my - ky) % my;
                halo_columns.iter().map(move |&c| {
                    let k = (c as i64 - halo as i64).rem_euclid(mx as i64) as usize;
                    if k <= mx / 2 {
                        data[r * row + halo + k]
                    } else {
                        data[mirror * row + halo + (mx - k)].conj()
                    }
                })
            })
            .collect();
        let per_row = halo_columns.len();
        self.data.par_chunks_mut(row).zip(values.par_chunks(per_row)).for_each(|(r, v)| {
            for (&c, &value) in halo_columns.iter().zip(v) {
                r[c] = value;
            }
        });
    }

    /// The spectrum at grid position `u` (bins per axis, any real values: the spectrum is
    /// periodic), interpolated with the kernel. Returns the value and the taps read.
    #[inline]
    pub(crate) fn interpolate(&self, u: [f64; 3]) -> Complex<f64> {
        let mut u = u;
        for (a, x) in u.iter_mut().enumerate() {
            let m = self.sizes[a] as f64;
            *x -= m * (*x / m).round();
        }
        // Real data: X(−u) = conj X(u), so interpolate on the stored half.
        let conjugate = u[0] < 0.0;
        if conjugate {
            u = u.map(|x| -x);
        }
        let taps = self.kernels[0].taps();
        let (fx, wx) = self.kernels[0].weights(u[0]);
        let (fy, wy) = self.kernels[1].weights(u[1]);
        let (fz, wz) = self.kernels[2].weights(u[2]);
        let [_, my, mz] = self.sizes;
        let column = (fx + self.halo as i64) as usize;
        let mut iy = [0usize; MAX_TAPS];
        for (t, i) in iy.iter_mut().enumerate().take(taps) {
            *i = (fy + t as i64).rem_euclid(my as i64) as usize;
        }
        let mut acc = Complex::new(0.0f32, 0.0);
        for (tz, &wz) in wz.iter().enumerate().take(taps) {
            let iz = (fz + tz as i64).rem_euclid(mz as i64) as usize;
            let mut plane = Complex::new(0.0f32, 0.0);
            for (&iy, &wy) in iy.iter().zip(&wy).take(taps) {
                let start = (iz * my + iy) * self.row + column;
                let run = &self.data[start..start + taps];
                let mut line = Complex::new(0.0f32, 0.0);
                for (v, &w) in run.iter().zip(&wx) {
                    line += v * w;
                }
                plane += line * wy;
            }
            acc += plane * wz;
        }
        let acc = Complex::new(acc.re as f64, acc.im as f64);
        if conjugate {
            acc.conj()
        } else {
            acc
        }
    }

    /// Bytes held.
    pub(crate) fn bytes(&self) -> usize {
        self.data.len() * std::mem::size_of::<Complex<f32>>()
    }
}
