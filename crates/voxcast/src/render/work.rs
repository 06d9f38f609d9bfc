//! The work a frame asks for, known before it starts: the rays cast times the most samples a
//! ray can take.
//!
//! A ray samples the kept part of the volume (the crop box, or the whole bounds `[0, n − 1]`
//! per axis) every `step × min spacing` of world distance, so it takes at most
//! `⌊L / (step · min spacing)⌋ + 1` samples, `L` being the longest chord of the kept box in
//! world space — the longest of its diagonals (the box is a parallelepiped in world space,
//! and a convex body's longest chord joins two of its vertices). Clip planes, early ray
//! termination and empty-space skipping only take samples away, so
//! `rays × that` bounds every ray-cast frame's samples ([`RenderStats::samples`]); a slice
//! frame takes one sample per ray. The object-order strategies (splatting, shear-warp,
//! texture slicing, Fourier) are counted the same way, though their work goes with the
//! kept voxels more than with the pixels: for them the estimate is a measure of the frame's
//! size, not a bound, and a caller's deadline is what bounds them. The bound leaves out what
//! a sample costs (shading adds a gradient, six more reads); callers set their budgets in
//! samples of the dearest kind.
//!
//! [`RenderStats::samples`]: super::RenderStats::samples

use crate::camera::Camera;
use crate::volume::Geometry;

use super::{ModeKind, RenderSettings};

/// Frames whose [`WorkEstimate::samples`] exceed this are worth a warning before they start
/// (tens of seconds to minutes on two cores): `voxcast render` and the Python package warn.
pub const LONG_FRAME_SAMPLES: u64 = 20_000_000_000;

/// An upper bound on a frame's work, from its size, its step and the kept box.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WorkEstimate {
    /// Rays cast: one per pixel.
    pub rays: u64,
    /// The most samples one ray can take.
    pub samples_per_ray: u64,
}

impl WorkEstimate {
    /// Rays × the most samples per ray (saturating at `u64::MAX`).
    pub fn samples(&self) -> u64 {
        self.rays.saturating_mul(self.samples_per_ray)
    }

    /// A one-line account: `W×H rays × S samples per ray = N samples`.
    pub fn describe(&self, camera: &Camera) -> String {
        format!(
            "{}x{} rays × {} samples per ray = {} samples",
            camera.width(),
            camera.height(),
            self.samples_per_ray,
            self.samples()
        )
    }
}

impl RenderSettings {
    /// The most samples one ray can take through the kept part of a volume of `geometry`
    /// (module docs: `⌊L / (step · min spacing)⌋ + 1`; one in slice mode). `u64::MAX` for a
    /// step that is not a positive number (which [`RenderSettings::validate`] refuses).
    pub fn max_samples_per_ray(&self, geometry: &Geometry) -> u64 {
        if self.mode.kind() == ModeKind::Slice {
            return 1;
        }
        let world_step = self.step * geometry.min_spacing();
        if !(world_step.is_finite() && world_step > 0.0) {
            return u64::MAX;
        }
        let top = geometry.dims().map(|n| (n - 1) as f64);
        let (lo, hi) = match &self.clip.crop {
            Some(c) => (c.lo, c.hi),
            None => ([0.0; 3], top),
        };
        let corner = |c: usize| {
            let pick = |a: usize| if c & (1 << a) == 0 { lo[a] } else { hi[a] };
            geometry.world_from_voxel(glam::DVec3::new(pick(0), pick(1), pick(2)))
        };
        // The four diagonals join corner c and its opposite 7 − c.
        let chord = (0..4).map(|c| corner(c).distance(corner(7 - c))).fold(0.0, f64::max);
        let count = (chord / world_step).floor();
        if count.is_finite() && count < u64::MAX as f64 {
            count as u64 + 1
        } else {
            u64::MAX
        }
    }

    /// The work of a frame of a volume of `geometry` seen by `camera`: its pixels times
    /// [`RenderSettings::max_samples_per_ray`].
    pub fn work(&self, geometry: &Geometry, camera: &Camera) -> WorkEstimate {
        let rays = (camera.width() as u64).saturating_mul(camera.height() as u64);
        WorkEstimate { rays, samples_per_ray: self.max_samples_per_ray(geometry) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{AxisView, Orbit};
    use crate::classify::TransferFunction;
    use crate::phantom::Phantom;
    use crate::render::{render, CropBox, Mode};
    use crate::VoxelType;

    #[test]
    fn the_bound_is_the_diagonal_over_the_step() {
        let g = Geometry::with_spacing([65, 65, 65], [1.0; 3]).unwrap();
        let settings = RenderSettings::new();
        // At step 0.5: 64·√3 = 110.85 voxels, 221.7 steps; 221 steps and the first sample.
        assert_eq!(settings.max_samples_per_ray(&g), 222);
        let camera = Camera::axis_view(&g, AxisView::Z, Some((10, 20))).unwrap();
        let work = settings.work(&g, &camera);
        assert_eq!(work, WorkEstimate { rays: 200, samples_per_ray: 222 });
        assert_eq!(work.samples(), 44_400);
        assert_eq!(work.describe(&camera), "10x20 rays × 222 samples per ray = 44400 samples");
        // A crop box keeps a shorter diagonal; the smallest spacing sets the world step.
        let cropped = RenderSettings {
            clip: crate::render::Clip {
                crop: Some(CropBox { lo: [0.0; 3], hi: [3.0, 4.0, 0.0] }),
                ..Default::default()
            },
            step: 1.0,
            ..RenderSettings::new()
        };
        assert_eq!(cropped.max_samples_per_ray(&g), 6);
        let thin = Geometry::with_spacing([65, 65, 65], [0.5, 1.0, 1.0]).unwrap();
        // Diagonal √(32² + 64² + 64²) = 96 world units, step 0.5 · 0.5.
        assert_eq!(RenderSettings::new().max_samples_per_ray(&thin), 385);
        let slice = RenderSettings::new().with_mode(Mode::Slice(crate::render::Plane {
            point: glam::DVec3::splat(32.0),
            normal: glam::DVec3::Z,
        }));
        assert_eq!(slice.max_samples_per_ray(&g), 1);
        let bad = RenderSettings { step: f64::NAN, ..RenderSettings::new() };
        assert_eq!(bad.work(&g, &camera).samples(), u64::MAX);
    }

    #[test]
    fn a_frame_never_takes_more_samples_than_its_estimate() {
        let volume = Phantom::MarschnerLobb.generate(32, VoxelType::U8).unwrap();
        let tf = TransferFunction::grey_ramp(0.0, 255.0);
        let settings =
            RenderSettings { early_ray_termination: 1.0, jitter: true, ..RenderSettings::new() }
                .with_ray_casting(|r| r.empty_space_skipping = false);
        for azimuth in [0.0, 33.0, 45.0] {
            let orbit = Orbit { azimuth, elevation: 35.0, ..Orbit::default() };
            let camera = Camera::orbit(volume.geometry(), &orbit, 48, 40).unwrap();
            let (_, stats) = render(&volume, &camera, &tf, &settings).unwrap();
            let work = settings.work(volume.geometry(), &camera);
            assert!(stats.samples <= work.samples(), "{} > {}", stats.samples, work.samples());
            assert!(stats.samples > 0);
        }
    }
}
