//! Placeholder: texture slicing is being built.

use std::sync::atomic::AtomicBool;

use super::{RenderError, RenderSettings, RenderStats};
use crate::camera::Camera;
use crate::classify::TransferFunction;
use crate::image::Image;
use crate::volume::Volume;

/// Not built yet: refuses with a clear message.
pub(crate) fn render_2d(
    _volume: &Volume,
    _camera: &Camera,
    _tf: &TransferFunction,
    _settings: &RenderSettings,
    _cancel: Option<&AtomicBool>,
) -> Result<(Image, RenderStats), RenderError> {
    Err(RenderError::Unsupported("the slice2d strategy is not built yet".into()))
}

/// Not built yet: refuses with a clear message.
pub(crate) fn render_3d(
    _volume: &Volume,
    _camera: &Camera,
    _tf: &TransferFunction,
    _settings: &RenderSettings,
    _cancel: Option<&AtomicBool>,
) -> Result<(Image, RenderStats), RenderError> {
    Err(RenderError::Unsupported("the slice3d strategy is not built yet".into()))
}
