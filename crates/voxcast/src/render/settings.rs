//! Everything about a frame except the volume, the camera and the transfer function, and
//! what the renderer says when it cannot render a request.

use thiserror::Error;

use super::capability::Unsupported;
use super::clip::{Clip, ClipError};
use super::iso::IsoSurface;
use super::mode::{Mode, ModeKind, MAX_ISOSURFACES};
use super::strategy::{RayCasting, Strategy, StrategyKind};
use crate::choice::choice;
use crate::composite::Background;
use crate::sample::Filter;
use crate::shade::BlinnPhong;

/// The smallest step a request may ask for, in voxels (a cap on samples per ray).
pub const MIN_STEP: f64 = 0.01;

/// The order in which DVR samples are composited (both give the same image, up to early
/// ray termination).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Order {
    /// Nearest first, with early ray termination.
    #[default]
    FrontToBack,
    /// Farthest first, starting from the background.
    BackToFront,
}

choice!(Order, "order", [
    Order::FrontToBack => "front-to-back",
    Order::BackToFront => "back-to-front",
]);

/// Everything about a frame except the volume, the camera and the TF. Mode parameters live
/// in the [`Mode`], ray-casting options in [`Strategy::RayCast`].
#[derive(Debug, Clone, PartialEq)]
pub struct RenderSettings {
    /// How samples become a pixel, with the mode's data.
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
    /// Crop box and clip planes.
    pub clip: Clip,
    /// Offsets each ray's first sample by a per-pixel pseudo-random fraction of the step
    /// (against wood-grain artefacts); deterministic per pixel.
    pub jitter: bool,
    /// Which family of algorithms renders the frame, with its options.
    pub strategy: Strategy,
}

/// The defaults of the fields that have no natural zero.
mod defaults {
    /// Distance between samples, voxels.
    pub const STEP: f64 = 0.5;
    /// Early-ray-termination threshold.
    pub const EARLY_RAY_TERMINATION: f32 = 0.99;
}

impl RenderSettings {
    /// The default step and termination with everything else at its default: post-classified
    /// DVR, front to back, trilinear, unshaded, black background, ray casting.
    pub fn new() -> Self {
        RenderSettings {
            mode: Mode::default(),
            step: defaults::STEP,
            order: Order::FrontToBack,
            early_ray_termination: defaults::EARLY_RAY_TERMINATION,
            filter: Filter::Trilinear,
            shading: None,
            background: Background::Color(glam::Vec3::ZERO),
            clip: Clip::default(),
            jitter: false,
            strategy: Strategy::default(),
        }
    }

    /// These settings with `mode`.
    #[must_use]
    pub fn with_mode(self, mode: Mode) -> Self {
        RenderSettings { mode, ..self }
    }

    /// These settings with `strategy`.
    #[must_use]
    pub fn with_strategy(self, strategy: Strategy) -> Self {
        RenderSettings { strategy, ..self }
    }

    /// These settings ray-cast, with ray casting's options (the current ones, or the
    /// defaults) changed by `change`.
    #[must_use]
    pub fn with_ray_casting(self, change: impl FnOnce(&mut RayCasting)) -> Self {
        let mut options = self.strategy.ray_casting().unwrap_or_default();
        change(&mut options);
        RenderSettings { strategy: Strategy::RayCast(options), ..self }
    }
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings::new()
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
    pub(crate) fn add(&mut self, ray: &super::raycast::Traced) {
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

/// Why a strategy cannot render a particular input although it supports every option the
/// request asks for.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Limitation {
    /// The camera's pixel grid (or the view of the grid) has no area.
    #[error("the view is degenerate")]
    DegenerateView,
    /// Whole-line integration needs the rays to start outside the volume.
    #[error("the camera's rays start inside the volume, and whole lines are integrated")]
    RaysStartInside,
    /// The view needs a projection grid larger than the limit.
    #[error("this view needs a {need:.0}-point projection grid (the limit is {limit}): zoom out, or use another strategy")]
    GridTooLarge {
        /// Points per side the view needs.
        need: f64,
        /// The most allowed.
        limit: usize,
    },
    /// The strategy's precomputed data would take more memory than allowed.
    #[error("the {what} needs {} (the limit is {} MiB): use a smaller volume or another strategy", .bytes.map_or_else(|| "more than 2^64 bytes".to_string(), |b| format!("{} MiB", b >> 20)), .limit >> 20)]
    TooMuchMemory {
        /// What would be built.
        what: String,
        /// Bytes it needs (`None`: more than fit a u64).
        bytes: Option<u64>,
        /// The limit in bytes.
        limit: u64,
    },
    /// The volume holds NaN or infinite voxels.
    #[error("the volume has NaN or infinite voxels")]
    NonFiniteVoxels,
    /// A 2D transfer function on a volume read brick by brick (its gradient axis spans the
    /// whole volume's gradients).
    #[error("2D transfer functions need the whole volume in memory")]
    TwoDOutOfCore,
    /// A mode whose parts do not composite pairwise, split among processes.
    #[error("{0} is not composited across processes (its parts fold only in order from the front): render it in one process")]
    NotComposited(&'static str),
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
    #[error("shading coefficients must be finite and non-negative (ambient {}, diffuse {}, specular {}, shininess {})", .0.ambient, .0.diffuse, .0.specular, .0.shininess)]
    BadShading(BlinnPhong),
    /// A background colour outside [0, 1].
    #[error("background colour components must be in [0, 1]")]
    BadBackground,
    /// Iso mode without isosurfaces.
    #[error("iso mode needs at least one iso value")]
    NoIsosurfaces,
    /// More isosurfaces than [`MAX_ISOSURFACES`].
    #[error("{0} isosurfaces asked for; at most {MAX_ISOSURFACES} are shown at once")]
    TooManyIsosurfaces(usize),
    /// An iso value that is not finite, or a colour or opacity outside [0, 1].
    #[error("iso {}: the value must be finite, the colour and opacity in [0, 1]", .0.value)]
    BadIsosurface(IsoSurface),
    /// An iso value outside the data range.
    #[error("iso value {value} is outside the data range [{min}, {max}]")]
    IsoOutsideRange {
        /// The iso value.
        value: f32,
        /// The data minimum.
        min: f64,
        /// The data maximum.
        max: f64,
    },
    /// Slice mode with a plane that has no direction.
    #[error("slice plane: {0}")]
    BadSlicePlane(ClipError),
    /// The LMIP threshold is not finite.
    #[error("LMIP threshold {0} must be finite")]
    BadThreshold(f32),
    /// A clip request that does not fit the volume.
    #[error("{0}")]
    Clip(#[from] ClipError),
    /// A strategy asked for something it does not render ([`super::capability`]).
    #[error("{0}")]
    Unsupported(#[from] Unsupported),
    /// A strategy cannot render this input ([`Limitation`]).
    #[error("{}: {why}", .strategy.description())]
    Limited {
        /// The strategy.
        strategy: StrategyKind,
        /// Why.
        why: Limitation,
    },
    /// A strategy's own option out of its range.
    #[error("{option} {value} must be in [{min}, {max}]")]
    OutOfRange {
        /// The option.
        option: &'static str,
        /// The value given.
        value: f64,
        /// The smallest allowed.
        min: f64,
        /// The largest allowed.
        max: f64,
    },
    /// A volume classified for one mode rendered in another.
    #[error("this volume was classified for {classified}; classify it again for {requested}")]
    ClassifiedFor {
        /// The mode it was classified for.
        classified: ModeKind,
        /// The mode asked for.
        requested: ModeKind,
    },
    /// A shaded frame of a volume classified without normals.
    #[error("this classified volume has no normals; classify it with shading on to render shaded frames")]
    ClassifiedWithoutNormals,
    /// Progressive-refinement levels that do not refine to one pixel.
    #[error("progressive levels {0:?} must decrease, each a multiple of the next, and end at 1")]
    BadLevels(Vec<usize>),
    /// The frame was cancelled before it finished.
    #[error("render cancelled")]
    Cancelled,
    /// A renderer in another crate (a GPU backend) failed on its own device.
    #[error("{backend}: {why}")]
    Backend {
        /// The renderer's name.
        backend: &'static str,
        /// What went wrong, in its words.
        why: String,
    },
    /// The brick request cannot be met.
    #[error("{0}")]
    Bricks(#[from] crate::volume::BrickError),
    /// A brick's voxels could not be had (a reader's error, in its words).
    #[error("brick {index:?}: {why}")]
    BrickVoxels {
        /// The brick's index per axis.
        index: [usize; 3],
        /// What went wrong.
        why: String,
    },
}

impl RenderSettings {
    /// Checks the settings before a frame: the ranges of the values, and the mode's data.
    pub fn validate(&self) -> Result<(), RenderError> {
        if !(self.step.is_finite() && self.step >= MIN_STEP) {
            return Err(RenderError::BadStep(self.step));
        }
        let t = self.early_ray_termination;
        if !(t > 0.0 && t <= 1.0) {
            return Err(RenderError::BadTermination(t));
        }
        if let Some(s) = &self.shading {
            if !s.is_valid() {
                return Err(RenderError::BadShading(*s));
            }
        }
        if let Background::Color(c) = self.background {
            if !c.to_array().iter().all(|x| (0.0..=1.0).contains(x)) {
                return Err(RenderError::BadBackground);
            }
        }
        if self.strategy.ray_casting().and_then(|r| r.bricks).is_some_and(|b| b.size == 0) {
            return Err(crate::volume::BrickError::ZeroSize.into());
        }
        self.mode.validate()
    }

    /// Checks the settings against a volume: iso values within the data range, the crop box
    /// within the bounds.
    pub fn validate_for(&self, volume: &crate::Volume) -> Result<(), RenderError> {
        self.validate_against(volume.geometry(), &volume.value_range())
    }

    /// [`RenderSettings::validate_for`] a volume of `geometry` and values `r` that is not
    /// in memory (one read brick by brick).
    pub fn validate_against(
        &self,
        geometry: &crate::Geometry,
        r: &crate::volume::ValueRange,
    ) -> Result<(), RenderError> {
        self.validate()?;
        if let Mode::Iso(surfaces) = &self.mode {
            for iso in surfaces {
                if (iso.value as f64) < r.min || (iso.value as f64) > r.max {
                    return Err(RenderError::IsoOutsideRange {
                        value: iso.value,
                        min: r.min,
                        max: r.max,
                    });
                }
            }
        }
        self.clip.validate(geometry)?;
        Ok(())
    }

    /// The mode without its data.
    pub fn mode_kind(&self) -> ModeKind {
        self.mode.kind()
    }
}
