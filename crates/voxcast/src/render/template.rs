//! Placeholder: ray templates are being built.

use super::integrate::Integrator;
use super::raycast::{Frame, Rendered};
use super::{Connectivity, RenderError};
use crate::sample::Sampler;

impl Frame<'_> {
    /// Every pixel from digital rays translated over the base plane (placeholder).
    pub(super) fn march_template<S: Sampler, I: Integrator>(
        &self,
        _sampler: &S,
        _integrator: &I,
        _connectivity: Connectivity,
        _reverse: bool,
    ) -> Rendered {
        Err(RenderError::Unsupported("template traversal is not built yet".into()))
    }
}
