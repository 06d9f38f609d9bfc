//! Per-ray integrators: what happens at each sample, and how a ray becomes a pixel.
//!
//! [`Emission`] classifies, shades and composites (DVR); [`Projection`] reduces the values
//! (MIP, MinIP, average, LMIP) and shows the result through the TF; [`FirstHit`] finds and
//! shades isosurfaces. All are generic over the sampler, and `Emission` over the compositor
//! and the classification, so the per-sample code is monomorphised.

use glam::{Mat3, Vec3, Vec4};
use std::marker::PhantomData;
use std::ops::ControlFlow;

use super::iso::{crosses, refine, IsoSurface};
use super::mode::MAX_ISOSURFACES;
use super::normals::PrecomputedShading;
use super::skip::Block;
use crate::classify::lut::TransferLut;
use crate::classify::preintegrated::PreintegratedLut;
use crate::classify::tf2d::TransferLut2d;
use crate::classify::GradientOpacity;
use crate::composite::{BackToFront, Background, Compositor, FrontToBack, Reducer};
use crate::sample::Sampler;
use crate::shade::BlinnPhong;

/// What a ray knows when it starts.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RayContext {
    /// Unit direction towards the light (the camera), world space.
    pub light: Vec3,
    /// Offset from one sample to the next, voxel space.
    pub step: Vec3,
}

/// What a ray does with its samples.
pub(crate) trait Integrator: Sync {
    /// Per-ray state.
    type State;
    /// Starts a ray.
    fn begin(&self, ray: RayContext) -> Self::State;
    /// Takes the sample at voxel-space point `p`; `Break` ends the ray.
    fn sample<S: Sampler>(&self, state: &mut Self::State, sampler: &S, p: Vec3) -> ControlFlow<()>;
    /// Takes a sample that stands for `weight` nominal steps of the ray (traversals whose
    /// samples are not equally spaced): DVR corrects its opacity to
    /// `1 − (1 − α')^weight`; the other integrators take it as a plain sample.
    #[inline(always)]
    fn sample_weighted<S: Sampler>(
        &self,
        state: &mut Self::State,
        sampler: &S,
        p: Vec3,
        weight: f32,
    ) -> ControlFlow<()> {
        let _ = weight;
        self.sample(state, sampler, p)
    }
    /// The pixel, associated RGBA.
    fn finish(&self, state: Self::State) -> Vec4;
    /// True when no sample in `block` can change the ray's result from `state` on (empty-space
    /// skipping). The default never skips.
    #[inline(always)]
    fn skippable(&self, state: &Self::State, block: Block) -> bool {
        let _ = (state, block);
        false
    }
    /// Called after a leap whose last skipped sample was at `p`; returns the samples it took.
    #[inline(always)]
    fn after_skip<S: Sampler>(&self, state: &mut Self::State, sampler: &S, p: Vec3) -> u64 {
        let _ = (state, sampler, p);
        0
    }
}

/// A compositor that can be started for a ray.
pub(crate) trait StartCompositor: Compositor {
    /// A fresh compositor for one ray.
    fn start(early_ray_termination: f32, background: Background) -> Self;
}

impl StartCompositor for FrontToBack {
    fn start(early_ray_termination: f32, _background: Background) -> Self {
        FrontToBack::new(early_ray_termination)
    }
}

impl StartCompositor for BackToFront {
    fn start(_early_ray_termination: f32, background: Background) -> Self {
        BackToFront::new(background)
    }
}

/// A classified sample: straight colour and step-corrected opacity, and the world gradient
/// if classification needed it.
pub(crate) struct Classified {
    pub rgba: Vec4,
    pub gradient: Option<Vec3>,
}

/// How a DVR sample gets its colour and opacity.
pub(crate) trait Classify: Sync {
    /// Classifies the sample at `p` (the slab from `p` to `p + step` for pre-integration).
    fn classify<S: Sampler>(
        &self,
        sampler: &S,
        p: Vec3,
        step: Vec3,
        grad: &WorldGradient,
    ) -> Classified;
}

/// The per-axis gradient mapped to world space: `D^{-T}`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct WorldGradient(pub Mat3);

impl WorldGradient {
    #[inline(always)]
    pub fn at<S: Sampler>(&self, sampler: &S, p: Vec3) -> Vec3 {
        self.0 * sampler.axis_gradient(p)
    }
}

/// Post-classification through the 1D table.
pub(crate) struct PostClassify<'a>(pub &'a TransferLut);

impl Classify for PostClassify<'_> {
    #[inline(always)]
    fn classify<S: Sampler>(&self, sampler: &S, p: Vec3, _: Vec3, _: &WorldGradient) -> Classified {
        Classified { rgba: self.0.lookup(sampler.value(p)), gradient: None }
    }
}

/// Pre-integrated slabs from `p` to `p + step`.
pub(crate) struct PreIntegrate<'a>(pub &'a PreintegratedLut);

impl Classify for PreIntegrate<'_> {
    #[inline(always)]
    fn classify<S: Sampler>(
        &self,
        sampler: &S,
        p: Vec3,
        step: Vec3,
        _: &WorldGradient,
    ) -> Classified {
        let slab = self.0.lookup(sampler.value(p), sampler.value(p + step));
        // The table is associated; the compositor takes straight colour.
        let rgb = if slab.w > 0.0 { slab.truncate() / slab.w } else { Vec3::ZERO };
        Classified { rgba: rgb.extend(slab.w), gradient: None }
    }
}

/// 2D classification over (value, gradient magnitude).
pub(crate) struct Classify2d<'a>(pub &'a TransferLut2d);

impl Classify for Classify2d<'_> {
    #[inline(always)]
    fn classify<S: Sampler>(
        &self,
        sampler: &S,
        p: Vec3,
        _: Vec3,
        grad: &WorldGradient,
    ) -> Classified {
        let (value, axis_gradient) = sampler.value_and_axis_gradient(p);
        let g = grad.0 * axis_gradient;
        Classified { rgba: self.0.lookup(value, g.length()), gradient: Some(g) }
    }
}

/// Emission–absorption: classify, shade, composite.
pub(crate) struct Emission<'a, C, K> {
    pub classify: K,
    pub shading: Option<BlinnPhong>,
    /// Shading with precomputed normals instead of the gradient at the sample.
    pub normals: Option<&'a PrecomputedShading>,
    pub gradient_opacity: Option<&'a GradientOpacity>,
    pub world_gradient: WorldGradient,
    /// Gradients shorter than this count as vanished: no shading there.
    pub min_gradient: f32,
    pub early_ray_termination: f32,
    pub background: Background,
    pub compositor: PhantomData<fn() -> C>,
}

impl<C: StartCompositor, K: Classify> Integrator for Emission<'_, C, K> {
    type State = (C, RayContext);

    fn begin(&self, ray: RayContext) -> Self::State {
        (C::start(self.early_ray_termination, self.background), ray)
    }

    #[inline(always)]
    fn sample<S: Sampler>(&self, state: &mut Self::State, sampler: &S, p: Vec3) -> ControlFlow<()> {
        self.sample_weighted(state, sampler, p, 1.0)
    }

    #[inline(always)]
    fn sample_weighted<S: Sampler>(
        &self,
        (compositor, ray): &mut Self::State,
        sampler: &S,
        p: Vec3,
        weight: f32,
    ) -> ControlFlow<()> {
        let classified = self.classify.classify(sampler, p, ray.step, &self.world_gradient);
        let mut alpha = classified.rgba.w;
        if alpha <= 0.0 {
            return ControlFlow::Continue(());
        }
        if weight != 1.0 {
            alpha = if alpha >= 1.0 { 1.0 } else { 1.0 - (1.0 - alpha).powf(weight) };
        }
        let mut rgb = classified.rgba.truncate();
        // Gradients only where the sample is visible and something needs them.
        let on_the_fly = self.shading.is_some() && self.normals.is_none();
        if on_the_fly || self.gradient_opacity.is_some() {
            let gradient =
                classified.gradient.unwrap_or_else(|| self.world_gradient.at(sampler, p));
            let magnitude = gradient.length();
            if let Some(g) = self.gradient_opacity {
                alpha *= g.factor_at(magnitude as f64);
                if alpha <= 0.0 {
                    return ControlFlow::Continue(());
                }
            }
            if let (Some(s), true) = (&self.shading, on_the_fly) {
                if magnitude > self.min_gradient {
                    rgb = s.shade(rgb, gradient / magnitude, ray.light);
                }
            }
        }
        if let (Some(s), Some(normals)) = (&self.shading, self.normals) {
            rgb = normals.shade(s, rgb, p, ray.light);
        }
        compositor.add(rgb, alpha)
    }

    fn finish(&self, (compositor, _): Self::State) -> Vec4 {
        compositor.finish(self.background)
    }

    #[inline(always)]
    fn skippable(&self, _: &Self::State, block: Block) -> bool {
        !block.visible
    }
}

/// Shows a value through the TF (its own opacity, no step correction) over the background.
#[inline]
pub(crate) fn show_value(lut: &TransferLut, value: Option<f32>, background: Background) -> Vec4 {
    let bg = background.rgba();
    match value {
        None => bg,
        Some(v) => {
            let c = lut.lookup(v);
            (c.truncate() * c.w).extend(c.w) + (1.0 - c.w) * bg
        }
    }
}

/// A projection: reduce the values, then colour the result through the TF.
pub(crate) struct Projection<'a, R> {
    pub lut: &'a TransferLut,
    pub background: Background,
    /// The LMIP threshold (ignored by the other reducers).
    pub threshold: f32,
    /// A brick's partial image: the reducer's state as a pixel ([`Reducer::partial`]), not
    /// its value through the TF.
    pub partial: bool,
    pub reducer: PhantomData<fn() -> R>,
}

impl<R: Reducer> Integrator for Projection<'_, R> {
    type State = R;

    fn begin(&self, _ray: RayContext) -> R {
        R::start(self.threshold)
    }

    #[inline(always)]
    fn sample<S: Sampler>(&self, reducer: &mut R, sampler: &S, p: Vec3) -> ControlFlow<()> {
        reducer.add(sampler.value(p))
    }

    fn finish(&self, reducer: R) -> Vec4 {
        if self.partial {
            return reducer.partial();
        }
        show_value(self.lut, reducer.value(), self.background)
    }

    #[inline(always)]
    fn skippable(&self, reducer: &R, block: Block) -> bool {
        reducer.can_skip(block.range)
    }
}

/// First-hit isosurfaces, composited front to back.
pub(crate) struct FirstHit<'a> {
    /// Sorted by value.
    pub surfaces: &'a [IsoSurface],
    pub shading: BlinnPhong,
    pub world_gradient: WorldGradient,
    pub min_gradient: f32,
    pub early_ray_termination: f32,
    pub background: Background,
}

/// Per-ray state of [`FirstHit`].
pub(crate) struct HitState {
    compositor: FrontToBack,
    ray: RayContext,
    previous: Option<(Vec3, f32)>,
}

impl Integrator for FirstHit<'_> {
    type State = HitState;

    fn begin(&self, ray: RayContext) -> HitState {
        HitState { compositor: FrontToBack::new(self.early_ray_termination), ray, previous: None }
    }

    #[inline]
    fn sample<S: Sampler>(&self, st: &mut HitState, sampler: &S, p: Vec3) -> ControlFlow<()> {
        let v = sampler.value(p);
        let Some((a, fa)) = st.previous.replace((p, v)) else {
            return ControlFlow::Continue(());
        };
        // Every surface crossed in this segment, nearest first (the mode holds at most
        // MAX_ISOSURFACES surfaces, checked before the frame).
        let mut hits = [(0.0f32, 0usize); MAX_ISOSURFACES];
        let mut n = 0;
        for (k, s) in self.surfaces.iter().enumerate() {
            if crosses(fa, v, s.value) && n < hits.len() {
                hits[n] = (refine(sampler, a, p, fa, v, s.value), k);
                n += 1;
            }
        }
        hits[..n].sort_by(|x, y| x.0.total_cmp(&y.0));
        for &(t, k) in &hits[..n] {
            let surface = &self.surfaces[k];
            let q = a + (p - a) * t;
            let g = self.world_gradient.at(sampler, q);
            let m = g.length();
            let rgb = if m > self.min_gradient {
                self.shading.shade(surface.rgb, g / m, st.ray.light)
            } else {
                surface.rgb
            };
            st.compositor.add(rgb, surface.alpha)?;
        }
        ControlFlow::Continue(())
    }

    fn finish(&self, st: HitState) -> Vec4 {
        st.compositor.finish(self.background)
    }

    #[inline(always)]
    fn skippable(&self, _: &HitState, block: Block) -> bool {
        !block.visible
    }

    /// The next segment starts at the last skipped sample.
    fn after_skip<S: Sampler>(&self, st: &mut HitState, sampler: &S, p: Vec3) -> u64 {
        st.previous = Some((p, sampler.value(p)));
        1
    }
}
