//! Placeholder: the Amanatides–Woo traversal is being built; it marches uniformly for now.

use glam::Vec4;

use super::integrate::Integrator;
use super::raycast::{Frame, Traced};
use crate::camera::Ray;
use crate::sample::Sampler;

impl Frame<'_> {
    /// One ray, one sample per cell crossed (placeholder: uniform steps).
    pub(super) fn trace_dda<S: Sampler, I: Integrator>(
        &self,
        sampler: &S,
        integrator: &I,
        ray: Ray,
        jitter: f64,
        reverse: bool,
    ) -> Traced {
        let _ = Vec4::ZERO;
        self.trace(sampler, integrator, ray, jitter, reverse)
    }
}
