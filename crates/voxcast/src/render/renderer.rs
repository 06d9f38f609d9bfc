//! The renderer seam: a [`Renderer`] turns a frame context into an image. [`Cpu`] is this
//! library's, dispatching on the settings' strategy; a backend in another crate (a GPU, a
//! cluster) implements the same trait and is chosen by the caller, so the library never
//! needs to know it.

use std::sync::atomic::AtomicBool;

use super::capability::{self, Unsupported};
use super::context::FrameContext;
use super::{
    bricks, fourier, raycast, shear_warp, splat, texture_slicing, RenderError, RenderSettings,
};
use super::{RenderStats, Strategy};
use crate::camera::Camera;
use crate::classify::TransferFunction;
use crate::image::Image;
use crate::volume::Volume;

/// What renders frames.
pub trait Renderer: Sync {
    /// A short name for reports (`cpu`, `gpu`, …).
    fn name(&self) -> &str;

    /// Refuses, before any work, what this renderer cannot draw of `settings` seen through
    /// `camera`.
    fn supports(&self, settings: &RenderSettings, camera: &Camera) -> Result<(), Unsupported>;

    /// Renders the frame (settings validated against the volume by the caller, or by
    /// [`render_with`]).
    fn render(&self, frame: &FrameContext<'_>) -> Result<(Image, RenderStats), RenderError>;
}

/// The library's own renderer: every strategy, on the CPU, in parallel with rayon.
#[derive(Debug, Clone, Copy, Default)]
pub struct Cpu;

impl Renderer for Cpu {
    fn name(&self) -> &str {
        "cpu"
    }

    fn supports(&self, settings: &RenderSettings, camera: &Camera) -> Result<(), Unsupported> {
        capability::check(settings.strategy.kind(), settings, Some(camera))
    }

    fn render(&self, frame: &FrameContext<'_>) -> Result<(Image, RenderStats), RenderError> {
        match frame.settings.strategy {
            Strategy::RayCast(r) => match r.bricks {
                Some(bricking) => bricks::render(frame, bricking),
                None => raycast::render_frame(frame),
            },
            Strategy::Splat => splat::render(frame),
            Strategy::Slice2d => texture_slicing::render_2d(frame),
            Strategy::Slice3d => texture_slicing::render_3d(frame),
            Strategy::ShearWarp => shear_warp::render(frame),
            Strategy::Fourier => fourier::render(frame),
        }
    }
}

/// Checks `settings` (against the volume, and the renderer's capabilities), then renders
/// with `renderer`.
pub fn render_with(
    renderer: &dyn Renderer,
    frame: &FrameContext<'_>,
) -> Result<(Image, RenderStats), RenderError> {
    frame.settings.validate_for(frame.volume)?;
    renderer.supports(frame.settings, frame.camera)?;
    renderer.render(frame)
}

/// Renders `volume` as seen by `camera` through `tf` with the settings' strategy, on the
/// CPU.
pub fn render(
    volume: &Volume,
    camera: &Camera,
    tf: &TransferFunction,
    settings: &RenderSettings,
) -> Result<(Image, RenderStats), RenderError> {
    render_cancellable(volume, camera, tf, settings, None)
}

/// [`render`], stopping with [`RenderError::Cancelled`] soon after `cancel` is set.
pub fn render_cancellable(
    volume: &Volume,
    camera: &Camera,
    tf: &TransferFunction,
    settings: &RenderSettings,
    cancel: Option<&AtomicBool>,
) -> Result<(Image, RenderStats), RenderError> {
    render_with(&Cpu, &FrameContext::new(volume, camera, tf, settings, cancel))
}
