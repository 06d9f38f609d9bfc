//! Shear-warp (Lacroute and Levoy, "Fast volume rendering using a shear-warp factorization
//! of the viewing transformation", SIGGRAPH 1994), for orthographic views.
//!
//! The frame in four steps:
//! 1. **Factor** the view ([`Factorization`]): the principal axis c (the voxel axis most
//!    parallel to the rays in voxel space), a shear that translates slice k by
//!    `(k·s_a, k·s_b)` so that rays run perpendicular to the slices, and a 2D affine warp
//!    from the intermediate (base-plane) image to the final image.
//! 2. **Classify** once per transfer function ([`ClassifiedVolume::classify`]): every
//!    voxel's opacity through the TF decides whether it is stored; the non-transparent ones
//!    are kept with their value, quantised gradient normal and gradient-opacity factor, in a
//!    run-length encoding per principal axis ([`RunLengthVolume`]). The three encodings are
//!    built **lazily**: an axis is encoded the first time a view needs it
//!    ([`ClassifiedVolume::encoding`]), then kept.
//! 3. **Composite** the slices front to back into the intermediate image (one pixel per
//!    voxel of the base plane): each slice is resampled bilinearly with weights that are the
//!    same for the whole slice, its voxels coloured through the TF (opacity corrected for the
//!    sample distance `Δ = 1/|d_c|` world units: `α' = 1 − (1 − α)^(Δ/unit)`), shaded per
//!    frame through a table indexed by the normal (the light is the view direction, as the
//!    ray caster's headlight). Runs of transparent voxels are skipped without being read,
//!    and pixels that reached the early-ray-termination opacity are skipped through links
//!    (the opaque-pixel skip). Back-to-front order visits the slices farthest first.
//! 4. **Warp** the intermediate image bilinearly onto the final image and composite it over
//!    the background.
//!
//! What differs from ray casting, and why the images agree only within a tolerance:
//! - samples lie on the slices, `Δ = 1/|d_c|` apart (1 to √3 voxels along c); `settings.step`
//!   does not apply (shear-warp takes one sample per slice);
//! - classification and shading happen at the voxels and the classified, shaded colours
//!   are interpolated (Lacroute's order: classify and shade the voxels, then resample), where the ray
//!   caster interpolates the value and the gradient and classifies and shades the sample;
//!   with `Filter::Nearest` both orders agree;
//! - the warp is a second resampling (bilinear, of the intermediate image);
//! - normals are quantised to about 0.5° (see [`normal`]).
//!
//! Measured against the ray caster at the same sample distance (RMSE over RGB; the tests in
//! `strategy_shear_warp.rs` and `strategy_shear_warp_data.rs` state each tolerance):
//! Marschner–Lobb 64³ 0.012–0.016 (PSNR 36–39 dB), most of it the two resamplings of a
//! signal near the grid's Nyquist limit; a smooth 48³ sphere 0.0006 (trilinear) and 0.0015
//! (nearest); the tooth and headsq CTs 0.004–0.015. The intermediate image equals a plain
//! reference (classify every voxel, resample each slice, composite) within 2.4e-7.
//!
//! MIP uses the same loop with the maximum instead of "over": the runs are on the value (a
//! voxel is left out when it and its neighbours in the slice lie at or below the largest
//! value the TF shows as nothing), the projected value is shown through the TF with its own
//! opacity, and a pixel that reaches the data maximum is skipped from then on.
//!
//! Supported: DVR with the 1D TF (`Classification::PostClassified`), shaded or not, with
//! gradient opacity, nearest or trilinear (bilinear in the slice) filtering, both orders,
//! early ray termination, crop box and clip planes, any background; MIP with the same
//! filters, clipping and backgrounds. Refused with [`RenderError::Unsupported`]: perspective
//! cameras, the other modes (minip, average, lmip, iso, slice), pre-integrated and 2D
//! classification, jitter.

mod composite;
mod factor;
pub use crate::shade::normal;
mod rle;
mod warp;

pub use factor::Factorization;
pub use normal::NO_NORMAL;
pub use rle::{ClassifiedVoxel, RunLengthVolume, Scanline};

use glam::{DVec3, Vec4};
use std::sync::atomic::AtomicBool;
use std::sync::OnceLock;

use super::capability;
use super::context::{gradient_matrix, min_gradient};
use super::{
    FrameContext, ModeKind, Order, RenderError, RenderSettings, RenderStats, StrategyKind,
};
use crate::camera::Camera;
use crate::classify::lut::TransferLut;
use crate::classify::TransferFunction;
use crate::image::Image;
use crate::sample::Filter;
use crate::volume::Volume;
use crate::with_voxels;
use composite::{Dvr, Plan};
use normal::ShadeTable;

/// A volume classified through a transfer function, with its run-length encodings (built
/// per principal axis on first use). A TF change needs a new one; a view change does not.
#[derive(Debug)]
pub struct ClassifiedVolume<'a> {
    volume: &'a Volume,
    tf: TransferFunction,
    /// The TF with its own opacity: decides which voxels are transparent (DVR) and colours
    /// the projected value (MIP).
    lut: TransferLut,
    /// DVR or MIP.
    mode: ModeKind,
    /// MIP: the value at or below which the TF shows nothing.
    invisible_up_to: Option<f32>,
    normals: bool,
    encodings: [OnceLock<RunLengthVolume>; 3],
}

/// For MIP: the largest value the TF is sure to show as nothing (every value at or below it
/// looks up zero opacity), a thousandth of a table entry below the last transparent entry
/// before the first visible one; −∞ when the first entry is visible, +∞ when none is.
fn invisible_up_to(lut: &TransferLut, volume: &Volume) -> f32 {
    let range = volume.value_range();
    let entries = TransferLut::entries_for(range.min, range.max, volume.voxel_type());
    let hi = if range.max > range.min { range.max } else { range.min + 1.0 };
    let step = (hi - range.min) / (entries - 1) as f64;
    let at = |e: usize| range.min + e as f64 * step;
    match (0..entries).find(|&e| lut.lookup(at(e) as f32).w > 0.0) {
        None => f32::INFINITY,
        Some(0) => f32::NEG_INFINITY,
        Some(e) => (at(e - 1) - 1e-3 * step) as f32,
    }
}

impl<'a> ClassifiedVolume<'a> {
    /// Classifies `volume` through `tf` for the settings' mode (DVR or MIP; the others are
    /// refused). For DVR, gradient normals are stored when `settings.shading` is on (a volume
    /// classified without them refuses shaded frames). No voxel is read until a view needs an
    /// encoding.
    pub fn classify(
        volume: &'a Volume,
        tf: &TransferFunction,
        settings: &RenderSettings,
    ) -> Result<ClassifiedVolume<'a>, RenderError> {
        settings.validate_for(volume)?;
        capability::check(StrategyKind::ShearWarp, settings, None)?;
        let range = volume.value_range();
        let lut = TransferLut::for_range(tf, range.min, range.max, volume.voxel_type(), 1.0);
        let mode = settings.mode.kind();
        Ok(ClassifiedVolume {
            volume,
            tf: tf.clone(),
            invisible_up_to: (mode == ModeKind::Mip).then(|| invisible_up_to(&lut, volume)),
            lut,
            mode,
            normals: mode == ModeKind::Dvr && settings.shading.is_some(),
            encodings: Default::default(),
        })
    }

    /// The volume.
    pub fn volume(&self) -> &'a Volume {
        self.volume
    }

    /// True when the encodings store gradient normals (shaded frames are possible).
    pub fn has_normals(&self) -> bool {
        self.normals
    }

    /// The encoding for principal axis `axis` (0, 1 or 2), built now if no view needed it
    /// yet.
    pub fn encoding(&self, axis: usize) -> &RunLengthVolume {
        assert!(axis < 3, "axis {axis} must be 0, 1 or 2");
        self.encodings[axis].get_or_init(|| self.encode(axis))
    }

    /// True when the encoding for `axis` has been built.
    pub fn is_encoded(&self, axis: usize) -> bool {
        self.encodings.get(axis).is_some_and(|e| e.get().is_some())
    }

    fn encode(&self, axis: usize) -> RunLengthVolume {
        let axes = match axis {
            0 => [1, 2, 0],
            1 => [0, 2, 1],
            _ => [0, 1, 2],
        };
        let g = self.volume.geometry();
        let range = self.volume.value_range();
        with_voxels!(self.volume.data(), data => rle::Classifier {
            data,
            dims: g.dims(),
            spacing: g.spacing().map(|s| s as f32),
            world_gradient: gradient_matrix(g),
            min_gradient: min_gradient(&range, g),
            lut: &self.lut,
            gradient_opacity: self.tf.gradient_opacity(),
            normals: self.normals,
            projection: self.invisible_up_to,
        }
        .encode(axes))
    }

    /// Renders the view of `camera` (orthographic) with `settings` (mode and classification
    /// as classified; shading only if normals were stored).
    pub fn render(
        &self,
        camera: &Camera,
        settings: &RenderSettings,
    ) -> Result<(Image, RenderStats), RenderError> {
        self.render_cancellable(camera, settings, None)
    }

    /// [`ClassifiedVolume::render`], stopping with [`RenderError::Cancelled`] soon after
    /// `cancel` is set (it is checked before each slice of each band).
    pub fn render_cancellable(
        &self,
        camera: &Camera,
        settings: &RenderSettings,
        cancel: Option<&AtomicBool>,
    ) -> Result<(Image, RenderStats), RenderError> {
        let (factorization, intermediate, stats) = self.composite(camera, settings, cancel)?;
        let (width, height) = (camera.width(), camera.height());
        let image =
            warp::warp(&factorization, &intermediate.pixels, width, height, settings.background);
        Ok((Image::from_associated(width, height, image), stats))
    }

    /// The first two steps of [`ClassifiedVolume::render`]: the view's factorisation and its
    /// intermediate image, before the warp.
    pub fn intermediate(
        &self,
        camera: &Camera,
        settings: &RenderSettings,
    ) -> Result<(Factorization, IntermediateImage, RenderStats), RenderError> {
        self.composite(camera, settings, None)
    }

    /// Refuses settings this classification cannot render.
    fn check(&self, camera: &Camera, settings: &RenderSettings) -> Result<(), RenderError> {
        settings.validate_for(self.volume)?;
        capability::check(StrategyKind::ShearWarp, settings, Some(camera))?;
        let requested = settings.mode.kind();
        if requested != self.mode {
            return Err(RenderError::ClassifiedFor { classified: self.mode, requested });
        }
        if self.mode == ModeKind::Dvr && settings.shading.is_some() && !self.normals {
            return Err(RenderError::ClassifiedWithoutNormals);
        }
        Ok(())
    }

    /// The factorisation, the intermediate image (associated RGBA) and the counts of a view.
    fn composite(
        &self,
        camera: &Camera,
        settings: &RenderSettings,
        cancel: Option<&AtomicBool>,
    ) -> Result<(Factorization, IntermediateImage, RenderStats), RenderError> {
        self.check(camera, settings)?;
        let geometry = self.volume.geometry();
        let factorization = Factorization::new(geometry, camera)?;
        let keep = match &settings.clip.crop {
            Some(c) => (c.lo, c.hi),
            None => ([0.0; 3], geometry.dims().map(|n| (n - 1) as f64)),
        };
        let planes: Vec<(DVec3, f64)> =
            settings.clip.planes.iter().map(|p| p.in_voxel_space(geometry)).collect();
        let encoding = self.encoding(factorization.principal_axis());
        let back = self.mode == ModeKind::Dvr && settings.order == Order::BackToFront;
        let nearest = settings.filter == Filter::Nearest;
        let plan = Plan::new(&factorization, encoding, keep, &planes, nearest, back);
        let [width, height] = factorization.intermediate_size();
        if self.mode == ModeKind::Mip {
            // The maximum per pixel, then its colour and opacity through the TF.
            let ceiling = self.volume.value_range().max as f32;
            let (mut pixels, stats) =
                composite::intermediate(&plan, &composite::Mip { ceiling }, cancel)?;
            for p in &mut pixels {
                let c = if p.w > 0.0 { self.lut.lookup(p.x) } else { Vec4::ZERO };
                *p = (c.truncate() * c.w).extend(c.w);
            }
            return Ok((factorization, IntermediateImage { width, height, pixels }, stats));
        }
        // The frame's tables: opacity corrected for the distance between slice samples,
        // shading for this light.
        let context = FrameContext::new(self.volume, camera, &self.tf, settings, cancel);
        let lut = context.lut(factorization.sample_distance());
        let light = (-factorization.direction()).as_vec3();
        let shade = settings.shading.map(|s| ShadeTable::new(&s, light));
        let threshold = settings.early_ray_termination;
        let threshold = if threshold >= 1.0 { f32::INFINITY } else { threshold };
        let frame =
            Compositing { plan: &plan, lut: &lut, shade: shade.as_ref(), threshold, cancel };
        let gradient_opacity = self.tf.gradient_opacity().is_some();
        let (pixels, stats) = frame.run(gradient_opacity, back)?;
        Ok((factorization, IntermediateImage { width, height, pixels }, stats))
    }
}

/// The per-frame inputs of the compositing loop.
struct Compositing<'f> {
    plan: &'f Plan<'f>,
    lut: &'f TransferLut,
    shade: Option<&'f ShadeTable>,
    threshold: f32,
    cancel: Option<&'f AtomicBool>,
}

type Composited = Result<(Vec<Vec4>, RenderStats), RenderError>;

impl Compositing<'_> {
    /// The intermediate image, with the options matched once into the compositing loop.
    fn run(&self, gradient_opacity: bool, back: bool) -> Composited {
        match (self.shade.is_some(), gradient_opacity, back) {
            (false, false, false) => self.with::<false, false, false>(),
            (false, false, true) => self.with::<false, false, true>(),
            (false, true, false) => self.with::<false, true, false>(),
            (false, true, true) => self.with::<false, true, true>(),
            (true, false, false) => self.with::<true, false, false>(),
            (true, false, true) => self.with::<true, false, true>(),
            (true, true, false) => self.with::<true, true, false>(),
            (true, true, true) => self.with::<true, true, true>(),
        }
    }

    fn with<const SHADE: bool, const GO: bool, const BACK: bool>(&self) -> Composited {
        let acc =
            Dvr::<SHADE, GO, BACK> { lut: self.lut, shade: self.shade, threshold: self.threshold };
        composite::intermediate(self.plan, &acc, self.cancel)
    }
}

/// The image the slices are composited into, before the warp: associated RGBA, row-major,
/// one pixel per voxel of the base plane (see [`Factorization::intermediate_size`]).
#[derive(Debug, Clone, PartialEq)]
pub struct IntermediateImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Associated RGBA, row-major.
    pub pixels: Vec<Vec4>,
}

/// Classifies and renders one frame (the shear-warp strategy's entry point).
pub(crate) fn render(frame: &FrameContext<'_>) -> Result<(Image, RenderStats), RenderError> {
    let (camera, settings) = (frame.camera, frame.settings);
    ClassifiedVolume::classify(frame.volume, frame.transfer, settings)?.render_cancellable(
        camera,
        settings,
        frame.cancel,
    )
}
