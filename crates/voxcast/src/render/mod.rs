//! Rendering: settings, and the strategies that turn a volume into an image.
//!
//! [`render`] dispatches on [`Strategy`]: ray casting ([`raycast`], image order, with a
//! choice of [`Traversal`]), splatting ([`splat`]), texture slicing ([`slicing`]),
//! shear-warp ([`shear_warp`]) and Fourier projection ([`fourier`]). User choices (voxel
//! type, filter, mode, order) are enums matched once per frame into generic loops, so the
//! per-sample code is monomorphised (STYLE.md).

mod base_plane;
pub mod clip;
mod dda;
pub mod fourier;
mod integrate;
pub mod iso;
mod packet;
pub mod progressive;
pub mod raycast;
pub mod shear_warp;
mod skip;
pub mod slicing;
pub mod splat;
mod strategy;
mod template;

use serde::{Deserialize, Serialize};
use std::str::FromStr;
use thiserror::Error;

use crate::classify::TransferFunction2d;
use crate::composite::Background;
use std::sync::Arc;

use crate::sample::Filter;
use crate::shade::BlinnPhong;
pub use clip::{Clip, ClipError, CropBox, Plane};
pub use iso::IsoSurface;

pub use packet::available as ray_packets_available;
pub use strategy::{render, render_cancellable, Connectivity, Strategy, Traversal};

/// The smallest step a request may ask for, in voxels (a cap on samples per ray).
pub const MIN_STEP: f64 = 0.01;

/// How the samples of a ray become a pixel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Emission–absorption compositing through the transfer function.
    #[default]
    Dvr,
    /// Maximum intensity projection.
    Mip,
    /// Minimum intensity projection.
    Minip,
    /// Mean of the samples (synthetic X-ray).
    Average,
    /// Local maximum intensity projection: the first local maximum above a threshold
    /// (Sato et al. 1998), or the plain maximum where the ray never exceeds it.
    Lmip,
    /// First-hit isosurfaces, shaded with the gradient normal.
    Iso,
    /// A cutting plane shown in its 3D position.
    Slice,
}

/// The mode names `Mode::from_str` accepts.
pub const MODE_NAMES: &[&str] = &["dvr", "mip", "minip", "average", "lmip", "iso", "slice"];

impl Mode {
    /// True for the projections (one value per ray shown through the TF).
    pub fn is_projection(self) -> bool {
        matches!(self, Mode::Mip | Mode::Minip | Mode::Average | Mode::Lmip)
    }

    /// True where the TF's opacity is used as it is, not corrected for the step (everything
    /// but DVR).
    pub fn uses_raw_opacity(self) -> bool {
        !matches!(self, Mode::Dvr)
    }

    /// The name on the command line (one of [`MODE_NAMES`]).
    pub fn name(self) -> &'static str {
        match self {
            Mode::Dvr => "dvr",
            Mode::Mip => "mip",
            Mode::Minip => "minip",
            Mode::Average => "average",
            Mode::Lmip => "lmip",
            Mode::Iso => "iso",
            Mode::Slice => "slice",
        }
    }
}

impl FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "dvr" => Ok(Mode::Dvr),
            "mip" => Ok(Mode::Mip),
            "minip" => Ok(Mode::Minip),
            "average" | "mean" => Ok(Mode::Average),
            "lmip" => Ok(Mode::Lmip),
            "iso" => Ok(Mode::Iso),
            "slice" => Ok(Mode::Slice),
            other => Err(format!("unknown mode '{other}' (expected {})", MODE_NAMES.join(", "))),
        }
    }
}

/// The order in which samples are composited.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Order {
    /// Nearest first, with early ray termination.
    #[default]
    FrontToBack,
    /// Farthest first, starting from the background.
    BackToFront,
}

impl FromStr for Order {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "front-to-back" => Ok(Order::FrontToBack),
            "back-to-front" => Ok(Order::BackToFront),
            other => {
                Err(format!("unknown order '{other}' (expected front-to-back or back-to-front)"))
            }
        }
    }
}

/// How samples are classified in DVR.
#[derive(Debug, Clone, Default, PartialEq)]
pub enum Classification {
    /// Post-classification: the 1D TF at each sample, opacity corrected for the step.
    #[default]
    PostClassified,
    /// Pre-integrated slabs between samples (Engel et al. 2001) of the 1D TF.
    PreIntegrated,
    /// A 2D TF over (value, gradient magnitude), replacing the 1D TF.
    TwoD(Arc<TransferFunction2d>),
}

/// Everything about a frame except the volume, the camera and the TF.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderSettings {
    /// How samples become a pixel.
    pub mode: Mode,
    /// Distance between samples in voxels of the smallest spacing.
    pub step: f64,
    /// Compositing order (DVR).
    pub order: Order,
    /// Early-ray-termination threshold on accumulated opacity; 1 turns it off.
    pub early_ray_termination: f32,
    /// Reconstruction filter.
    pub filter: Filter,
    /// Lighting; `None` for unshaded.
    pub shading: Option<BlinnPhong>,
    /// What lies behind the volume.
    pub background: Background,
    /// DVR classification.
    pub classification: Classification,
    /// LMIP threshold (data units).
    pub lmip_threshold: f32,
    /// Isosurfaces for `Mode::Iso`, any order.
    pub isosurfaces: Vec<IsoSurface>,
    /// The plane shown by `Mode::Slice` (world).
    pub slice_plane: Option<Plane>,
    /// Crop box and clip planes.
    pub clip: Clip,
    /// Offsets each ray's first sample by a per-pixel pseudo-random fraction of the step
    /// (against wood-grain artefacts); deterministic per pixel.
    pub jitter: bool,
    /// Which family of algorithms renders the frame.
    pub strategy: Strategy,
    /// How a ray cast visits the volume (ray casting only).
    pub traversal: Traversal,
    /// Leap over macrocells the transfer function makes invisible (ray casting).
    pub empty_space_skipping: bool,
    /// DVR ray casting: in macrocells whose largest step-corrected opacity is low, take
    /// every second or fourth sample, its opacity corrected for the longer step.
    pub adaptive_step: bool,
    /// Ray casting: trace eight rays at a time in SIMD lanes where the configuration and the
    /// CPU allow (post-classified DVR, front to back, uniform steps, trilinear, u8 or u16
    /// voxels; AVX2). The pixels are bitwise those of the scalar path.
    pub ray_packets: bool,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            mode: Mode::Dvr,
            step: 0.5,
            order: Order::FrontToBack,
            early_ray_termination: 0.99,
            filter: Filter::Trilinear,
            shading: None,
            background: Background::Color(glam::Vec3::ZERO),
            classification: Classification::PostClassified,
            lmip_threshold: 0.0,
            isosurfaces: Vec::new(),
            slice_plane: None,
            clip: Clip::default(),
            jitter: false,
            strategy: Strategy::RayCast,
            traversal: Traversal::Uniform,
            empty_space_skipping: true,
            adaptive_step: false,
            ray_packets: true,
        }
    }
}

/// Counts from one frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RenderStats {
    /// Rays cast (one per pixel).
    pub rays: u64,
    /// Samples taken (reconstructions of the field along rays).
    pub samples: u64,
    /// Rays stopped by early ray termination.
    pub terminated: u64,
    /// Sample positions leapt over by empty-space skipping.
    pub skipped: u64,
}

impl RenderStats {
    /// Counts one traced ray.
    pub(crate) fn add(&mut self, ray: &raycast::Traced) {
        self.rays += 1;
        self.samples += ray.samples;
        self.skipped += ray.skipped;
        self.terminated += u64::from(ray.terminated);
    }

    /// Adds another part of the frame's counts.
    pub fn merge(&mut self, other: &RenderStats) {
        self.rays += other.rays;
        self.samples += other.samples;
        self.terminated += other.terminated;
        self.skipped += other.skipped;
    }
}

/// A request the renderer refuses.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum RenderError {
    /// The step is not finite or below [`MIN_STEP`].
    #[error("step {0} must be at least {MIN_STEP} voxels")]
    BadStep(f64),
    /// The early-ray-termination threshold is outside (0, 1].
    #[error("early ray termination {0} must be in (0, 1]")]
    BadTermination(f32),
    /// Shading coefficients out of range.
    #[error("{0}")]
    BadShading(String),
    /// A background colour outside [0, 1].
    #[error("background colour components must be in [0, 1]")]
    BadBackground,
    /// Iso mode without isosurfaces, or an iso value outside the data range.
    #[error("{0}")]
    BadIso(String),
    /// Slice mode without a valid plane.
    #[error("slice plane: {0}")]
    BadSlice(String),
    /// The LMIP threshold is not finite.
    #[error("LMIP threshold {0} must be finite")]
    BadThreshold(f32),
    /// A clip request that does not fit the volume.
    #[error("{0}")]
    Clip(#[from] ClipError),
    /// A combination of strategy, mode and options that is not supported.
    #[error("{0}")]
    Unsupported(String),
    /// The frame was cancelled before it finished.
    #[error("render cancelled")]
    Cancelled,
}

impl RenderSettings {
    /// Checks the settings before a frame.
    pub fn validate(&self) -> Result<(), RenderError> {
        if !(self.step.is_finite() && self.step >= MIN_STEP) {
            return Err(RenderError::BadStep(self.step));
        }
        let t = self.early_ray_termination;
        if !(t > 0.0 && t <= 1.0) {
            return Err(RenderError::BadTermination(t));
        }
        if let Some(s) = &self.shading {
            s.validate().map_err(RenderError::BadShading)?;
        }
        if let Background::Color(c) = self.background {
            if !c.to_array().iter().all(|x| (0.0..=1.0).contains(x)) {
                return Err(RenderError::BadBackground);
            }
        }
        if !self.lmip_threshold.is_finite() {
            return Err(RenderError::BadThreshold(self.lmip_threshold));
        }
        if self.mode == Mode::Iso && self.isosurfaces.is_empty() {
            return Err(RenderError::BadIso("iso mode needs at least one iso value".into()));
        }
        for iso in &self.isosurfaces {
            iso.validate().map_err(RenderError::BadIso)?;
        }
        if self.mode == Mode::Slice {
            let plane = self
                .slice_plane
                .ok_or_else(|| RenderError::BadSlice("slice mode needs a plane".into()))?;
            plane.validate().map_err(|e| RenderError::BadSlice(e.to_string()))?;
        }
        Ok(())
    }

    /// Checks the settings against a volume: iso values within the data range, the crop box
    /// within the bounds.
    pub fn validate_for(&self, volume: &crate::Volume) -> Result<(), RenderError> {
        self.validate()?;
        let r = volume.value_range();
        if self.mode == Mode::Iso {
            for iso in &self.isosurfaces {
                if (iso.value as f64) < r.min || (iso.value as f64) > r.max {
                    return Err(RenderError::BadIso(format!(
                        "iso value {} is outside the data range [{}, {}]",
                        iso.value, r.min, r.max
                    )));
                }
            }
        }
        self.clip.validate(volume.geometry())?;
        Ok(())
    }
}
