//! Fourier volume rendering: X-ray (line-integral) projections by the Fourier
//! projection-slice theorem (Malzbender, "Fourier volume rendering", ACM TOG 1993; Totsuka
//! and Levoy, "Frequency domain volume rendering", SIGGRAPH 1993). It makes `Mode::Average`
//! for orthographic cameras: the mean of the field along each ray's chord through the bounds.
//!
//! **Once per volume** ([`FourierVolume::new`]): the voxels (as f32) are zero-padded by
//! σ = [`FourierOptions::oversampling`] per axis (1.5 by default, FFT-friendly sizes), the
//! volume centre at the DFT origin, divided by the gridding kernel's transform
//! (deapodisation), and transformed by one 3D FFT (real-to-complex along x, then y, then z;
//! rayon over a fixed partition of rows).
//!
//! **Per view** ([`FourierVolume::project`]), O(n² log n): the central slice perpendicular to
//! the view direction is sampled on the 2D grid of the view's pixel coordinates (see
//! `view.rs`), each sample interpolated from the 3D spectrum with a separable Kaiser–Bessel
//! kernel of W = [`FourierOptions::kernel_taps`] = 6 taps per axis (216 taps per sample) and
//! β after Beatty et al. (2005); then one inverse 2D FFT (pruned to the kept band, half of it
//! by Hermitian symmetry) gives the line integrals at the pixel centres, in world units
//! (`|det A|/|det B|` with A = world-from-voxel and B the pixel grid), the projection of the
//! volume centre placed by a phase factor.
//!
//! **Why this kernel and padding.** Trilinear interpolation in frequency space is poor
//! (its spatial roll-off is sinc², which deapodisation cannot undo near the edges and which
//! aliases strongly). With Kaiser–Bessel gridding and exact deapodisation, the only error is
//! the aliased copy of the volume one padded period away, weighted by the kernel's spatial
//! window there; it falls fast with W and σ. Measured on the Gaussian of the tests (relative
//! RMS line-integral error, oblique view): σ 2 / W 4: 4.9e-4; σ 1.5 / W 4: 1.1e-3;
//! σ 1.25 / W 6: 3.9e-5; σ 1.5 / W 6: 1.3e-5; σ 2 / W 6: 3.9e-6. σ 1.5 with 6 taps is within
//! a few 1e-5 at 0.42× the memory of σ 2 (256³ voxels: 384³ padded, 237 MiB for the
//! half spectrum in complex f32, against 556 MiB at σ 2).
//!
//! **Which field.** [`Reconstruction::Trilinear`] (what the strategy renders) projects the
//! ray caster's trilinear field: the spectrum is weighted by the tent's `Π sinc²(ω_a)` and
//! kept up to 1 cycle per voxel per axis ([`FourierOptions::lobes`]), where that weight has
//! a double zero. Where a voxel axis lies in the image plane along an image axis (axis views;
//! orbits turned about one axis only) the 2D grid sits on that axis' voxel planes, which
//! folds all the tent's lobes exactly (`Σ_j sinc²(ω + j) = 1`) and makes the projection
//! linear between grid lines: no truncation there. The tent reaches one voxel beyond the
//! bounds where the ray caster stops, so that part of each ray is integrated directly and
//! taken off; and a chord shorter than [`FourierOptions::direct_chord`] (2 voxels) is
//! integrated directly (exactly: two-point Gauss–Legendre per cell crossing), since dividing
//! the Fourier integral's absolute error by a vanishing chord would blow it up at the
//! silhouette. [`Reconstruction::BandLimited`] is classic FVR's ideal sinc field (spectrum
//! inside `|ω_a| ≤ ½`), available through [`FourierVolume::line_integrals`].
//!
//! **Accuracy** (measured by the tests, grey values in [0, 1]; `tests/strategy_fourier.rs`
//! and the testkit's `strategy_fourier_data.rs` state the tolerances): Gaussian line
//! integrals within 2.7e-5 (axis view) and 1.1e-5 (oblique) relative RMS of the closed form;
//! trilinear line integrals within 5.5e-5 to 8.2e-5 relative RMS of a cell-by-cell
//! quadrature (the residue is the spectrum's truncation at 1 cycle per voxel, largest for
//! views a little off an axis); `average` images against ray casting at step 0.25 within
//! RMSE 4.9e-4 (axis) and 1.6e-4 (oblique) on Shepp–Logan 64³, 3.4e-5 and 9.4e-4 on
//! Marschner–Lobb 64³, and 1.3e-4 to 2.2e-4 on the tooth and headsq — there much of the
//! difference is the ray caster's own Riemann sum.
//!
//! **Options.** Refused by the capability table ([`RenderError::Unsupported`]): modes other
//! than average, perspective cameras, shading, crop boxes and clip planes, the nearest
//! filter and jitter; and ([`RenderError::Limited`]) non-finite voxels and a spectrum above
//! [`FourierOptions::max_bytes`] (4 GiB by default, checked before allocating). Without
//! samples along rays, the step and early ray termination have nothing to act on. The
//! background and the transfer function are applied as ray casting's projections do.
//! [`RenderStats`]: `rays` = pixels, `samples` = slice samples interpolated (W³ taps each).
//!
//! Every stage runs over a fixed partition and adds in a fixed order, so the image does not
//! depend on the thread count.

mod kernel;
mod line;
mod spectrum;
mod view;

use glam::{DVec3, Vec4};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};

use super::capability;
use super::clip::Clip;
use super::integrate::show_value;
use super::raycast::RaySpace;
use super::{Feature, FrameContext, Limitation, RenderError, RenderSettings, RenderStats};
use super::{StrategyKind, Unsupported};
use crate::camera::{Camera, ParallelGrid};
use crate::classify::TransferFunction;
use crate::image::Image;
use crate::volume::{Volume, Voxel};
use crate::with_voxels;
use kernel::MAX_TAPS;
use line::{slab, ZeroExtended};
use spectrum::{spectrum_bytes, Spectrum};
use view::ViewPlan;

/// The most bytes a [`FourierVolume`] may allocate for its spectrum by default (4 GiB).
pub const DEFAULT_MAX_BYTES: u64 = 4 << 30;

/// The largest 2D grid side a view may need (points per axis of its inverse FFT).
pub const MAX_GRID_SIDE: usize = 1 << 18;

/// How the field between voxel centres is reconstructed for the projection.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Reconstruction {
    /// The ray caster's trilinear field: the spectrum times the tent's transfer function
    /// `Π_a sinc²(ω_a)`, kept up to [`FourierOptions::lobes`] cycles per voxel along each axis
    /// (where the weight has a double zero). Line integrals stop at the bounds, as the ray
    /// caster's do.
    #[default]
    Trilinear,
    /// Ideal band-limited (sinc) interpolation: the spectrum inside `|ω_a| ≤ ½` cycles per
    /// voxel, as in classic Fourier volume rendering. Line integrals run over the whole line
    /// (the field is not confined to the bounds).
    BandLimited,
}

/// The accuracy and cost parameters of a [`FourierVolume`].
#[derive(Debug, Clone, PartialEq)]
pub struct FourierOptions {
    /// Zero-padding (oversampling) ratio σ of the 3D FFT per axis (1.25 to 4).
    pub oversampling: f64,
    /// Taps of the Kaiser–Bessel interpolation kernel per axis (2 to 8).
    pub kernel_taps: usize,
    /// For [`Reconstruction::Trilinear`]: the spectrum is kept up to this many cycles per
    /// voxel along each axis (1 to 3).
    pub lobes: u32,
    /// Rays whose chord through the bounds is shorter than this many voxels are integrated
    /// directly (exactly, cell by cell) instead of dividing the Fourier line integral by the
    /// short chord (0 turns it off; at most 16).
    pub direct_chord: f64,
    /// The most bytes the spectrum may take.
    pub max_bytes: u64,
}

impl Default for FourierOptions {
    fn default() -> Self {
        FourierOptions {
            oversampling: 1.5,
            kernel_taps: 6,
            lobes: 1,
            direct_chord: 2.0,
            max_bytes: DEFAULT_MAX_BYTES,
        }
    }
}

impl FourierOptions {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), RenderError> {
        let checks = [
            ("fourier oversampling", self.oversampling, 1.25, 4.0),
            ("fourier kernel taps", self.kernel_taps as f64, 2.0, MAX_TAPS as f64),
            ("fourier lobes", f64::from(self.lobes), 1.0, 3.0),
            ("fourier direct chord", self.direct_chord, 0.0, 16.0),
        ];
        for (option, value, min, max) in checks {
            if !(value.is_finite() && (min..=max).contains(&value)) {
                return Err(RenderError::OutOfRange { option, value, min, max });
            }
        }
        Ok(())
    }
}

/// The line integral of one pixel's ray and the length of its chord through the bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineIntegral {
    /// `∫ f dt` along the ray, t in world units.
    pub integral: f64,
    /// Length of the ray inside the bounds `[0, n − 1]³`, world units.
    pub chord: f64,
}

impl LineIntegral {
    /// The mean value along the chord: what `Mode::Average` shows.
    pub fn average(&self) -> f64 {
        self.integral / self.chord
    }
}

/// Per pixel (row 0 at the top) the line integral of its ray, `None` where the ray misses
/// the bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct LineIntegrals {
    /// Image width.
    pub width: usize,
    /// Image height.
    pub height: usize,
    /// Row-major, `width × height`.
    pub pixels: Vec<Option<LineIntegral>>,
}

impl LineIntegrals {
    /// Pixel (x, y).
    pub fn at(&self, x: usize, y: usize) -> Option<LineIntegral> {
        self.pixels[y * self.width + x]
    }
}

/// A volume's 3D spectrum, computed once, from which any orthographic view's X-ray
/// projection is one 2D slice and one inverse 2D FFT.
#[derive(Debug, Clone)]
pub struct FourierVolume {
    volume: Volume,
    spectrum: Spectrum,
    options: FourierOptions,
}

/// A view or volume this strategy cannot render.
fn limited(why: Limitation) -> RenderError {
    RenderError::Limited { strategy: StrategyKind::Fourier, why }
}

fn cancelled(cancel: Option<&AtomicBool>) -> bool {
    cancel.is_some_and(|c| c.load(Ordering::Relaxed))
}

impl FourierVolume {
    /// The spectrum of `volume` with the default options.
    pub fn new(volume: &Volume) -> Result<FourierVolume, RenderError> {
        FourierVolume::with_options(volume, &FourierOptions::default())
    }

    /// The spectrum of `volume` with `options`.
    pub fn with_options(
        volume: &Volume,
        options: &FourierOptions,
    ) -> Result<FourierVolume, RenderError> {
        FourierVolume::build(volume, options, None)
    }

    /// [`FourierVolume::with_options`], stopping with [`RenderError::Cancelled`] between
    /// stages once `cancel` is set.
    pub fn build(
        volume: &Volume,
        options: &FourierOptions,
        cancel: Option<&AtomicBool>,
    ) -> Result<FourierVolume, RenderError> {
        options.validate()?;
        let dims = volume.dims();
        let minimum = 2 * MAX_TAPS + 2;
        let sizes = [0, 1, 2].map(|a| {
            let want = (dims[a] as f64 * options.oversampling).ceil() as usize;
            kernel::fast_size(want.max(dims[a] + 1).max(minimum), a == 0)
        });
        let bytes = spectrum_bytes(sizes, options.kernel_taps);
        if bytes.is_none_or(|b| b > options.max_bytes) {
            let what = format!(
                "spectrum of a {}x{}x{} volume padded to {}x{}x{}",
                dims[0], dims[1], dims[2], sizes[0], sizes[1], sizes[2]
            );
            return Err(limited(Limitation::TooMuchMemory {
                what,
                bytes,
                limit: options.max_bytes,
            }));
        }
        let finite = with_voxels!(volume.data(), v => v.par_iter().all(|x| x.to_f32().is_finite()));
        if !finite {
            return Err(limited(Limitation::NonFiniteVoxels));
        }
        let spectrum = Spectrum::build(volume, sizes, options.kernel_taps, cancel)?;
        Ok(FourierVolume { volume: volume.clone(), spectrum, options: options.clone() })
    }

    /// The padded grid of the 3D FFT.
    pub fn padded_dims(&self) -> [usize; 3] {
        self.spectrum.sizes
    }

    /// Bytes the spectrum holds.
    pub fn spectrum_bytes(&self) -> usize {
        self.spectrum.bytes()
    }

    /// The options it was built with.
    pub fn options(&self) -> &FourierOptions {
        &self.options
    }

    /// The volume it was built from.
    pub fn volume(&self) -> &Volume {
        &self.volume
    }

    /// The `Mode::Average` image of the view: each pixel's mean along its chord through the
    /// bounds, shown through `tf` over the background. `settings` must ask for what this
    /// strategy makes (average, trilinear, no shading, no clipping).
    pub fn project(
        &self,
        camera: &Camera,
        tf: &TransferFunction,
        settings: &RenderSettings,
    ) -> Result<(Image, RenderStats), RenderError> {
        self.project_cancellable(camera, tf, settings, None)
    }

    /// [`FourierVolume::project`], stopping with [`RenderError::Cancelled`] once `cancel` is
    /// set.
    pub fn project_cancellable(
        &self,
        camera: &Camera,
        tf: &TransferFunction,
        settings: &RenderSettings,
        cancel: Option<&AtomicBool>,
    ) -> Result<(Image, RenderStats), RenderError> {
        settings.validate()?;
        capability::check(StrategyKind::Fourier, settings, Some(camera))?;
        let (lines, stats) =
            self.line_integrals_cancellable(camera, Reconstruction::Trilinear, cancel)?;
        let lut = FrameContext::new(&self.volume, camera, tf, settings, cancel).lut(1.0);
        let pixels: Vec<Vec4> = lines
            .pixels
            .par_iter()
            .map(|p| show_value(&lut, p.map(|l| l.average() as f32), settings.background))
            .collect();
        Ok((Image::from_associated(lines.width, lines.height, pixels), stats))
    }

    /// The line integral of every pixel's ray (orthographic cameras only).
    pub fn line_integrals(
        &self,
        camera: &Camera,
        reconstruction: Reconstruction,
    ) -> Result<(LineIntegrals, RenderStats), RenderError> {
        self.line_integrals_cancellable(camera, reconstruction, None)
    }

    fn line_integrals_cancellable(
        &self,
        camera: &Camera,
        reconstruction: Reconstruction,
        cancel: Option<&AtomicBool>,
    ) -> Result<(LineIntegrals, RenderStats), RenderError> {
        // The projection-slice theorem needs parallel rays.
        let grid = camera.parallel_grid().ok_or(RenderError::Unsupported(Unsupported {
            strategy: StrategyKind::Fourier,
            option: Feature::Perspective,
            with: None,
        }))?;
        let plan = ViewPlan::new(&self.volume, camera, &grid, reconstruction, &self.options)?;
        let (spectrum, samples) = plan.slice(&self.spectrum, cancel)?;
        let projection = plan.inverse(spectrum, camera.width(), camera.height(), cancel)?;
        let pixels = with_voxels!(self.volume.data(), v => self.finish(v, camera, &grid, reconstruction, &projection));
        let (width, height) = (camera.width(), camera.height());
        let stats =
            RenderStats { rays: (width * height) as u64, samples, ..RenderStats::default() };
        Ok((LineIntegrals { width, height, pixels }, stats))
    }

    /// Per pixel: clip the ray to the bounds, take the Fourier line integral less the part
    /// beyond the bounds, or integrate a short chord directly.
    fn finish<T: Voxel>(
        &self,
        voxels: &[T],
        camera: &Camera,
        grid: &ParallelGrid,
        reconstruction: Reconstruction,
        projection: &[f64],
    ) -> Vec<Option<LineIntegral>> {
        let geometry = self.volume.geometry();
        let dims = geometry.dims();
        let space = RaySpace::new(geometry, geometry.min_spacing(), &Clip::default());
        let field = ZeroExtended { voxels, dims };
        let hi = DVec3::new(dims[0] as f64, dims[1] as f64, dims[2] as f64);
        let (outer_lo, outer_hi) = (DVec3::splat(-1.0), hi);
        let width = camera.width();
        let d = geometry.voxel_from_world_linear() * grid.dir;
        let direct = self.options.direct_chord;
        let mut out = vec![None; width * camera.height()];
        out.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
            let mut breaks = Vec::new();
            for (x, pixel) in row.iter_mut().enumerate() {
                let ray = camera.ray(x, y);
                let (o, _) = space.to_voxel(&ray);
                let Some((t0, t1)) = space.interval(o, d) else { continue };
                let chord = t1 - t0;
                let integral = match reconstruction {
                    Reconstruction::BandLimited => projection[y * width + x],
                    Reconstruction::Trilinear if chord * d.length() < direct => {
                        field.integrate(o, d, t0, t1, &mut breaks)
                    }
                    Reconstruction::Trilinear => {
                        // The Fourier integral covers the tent's reach one voxel beyond the
                        // bounds; take that part off.
                        let (ta, tb) = slab(o, d, outer_lo, outer_hi).unwrap_or((t0, t1));
                        let shell = field.integrate(o, d, ta.min(t0), t0, &mut breaks)
                            + field.integrate(o, d, t1, tb.max(t1), &mut breaks);
                        projection[y * width + x] - shell
                    }
                };
                *pixel = Some(LineIntegral { integral, chord });
            }
        });
        out
    }
}

/// Renders the frame with the fourier strategy: one [`FourierVolume`], one projection
/// (settings checked by the caller).
pub(crate) fn render(frame: &FrameContext<'_>) -> Result<(Image, RenderStats), RenderError> {
    let fourier = FourierVolume::build(frame.volume, &FourierOptions::default(), frame.cancel)?;
    fourier.project_cancellable(frame.camera, frame.transfer, frame.settings, frame.cancel)
}
