//! What each strategy can render: one capability table for the whole library.
//!
//! A request uses a set of [`Feature`]s (its mode, its classification, shading, the
//! filter, jitter, clipping, the projection, ray casting's traversal and adaptive step).
//! [`StrategyKind::supports`] says which features each strategy renders; a few pairs of
//! features exclude each other whatever the strategy ([`excludes`]). [`check`] refuses a
//! request with the first feature (or pair) that fails, as a typed [`Unsupported`] whose
//! wording names concepts; front ends map the features to their own words (flags, keys).
//!
//! Options that only make a frame faster (empty-space skipping, ray packets) and options a
//! strategy reads in its own way (the step; 2D slicing, splatting and shear-warp sample on
//! the voxel slices) are not features.

use std::fmt;

use super::mode::{Classification, ModeKind};
use super::strategy::{StrategyKind, Traversal};
use super::RenderSettings;
use crate::camera::{Camera, Projection};
use crate::sample::Filter;

/// One thing a request asks of a strategy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Feature {
    /// The mode.
    Mode(ModeKind),
    /// DVR with pre-integrated classification.
    PreIntegration,
    /// DVR with a 2D transfer function.
    TransferFunction2d,
    /// Blinn–Phong shading.
    Shading,
    /// The nearest-neighbour filter (trilinear is the default).
    NearestFilter,
    /// Back-to-front compositing (DVR; front to back is the default).
    BackToFront,
    /// A per-pixel offset of the first sample.
    Jitter,
    /// A crop box or clip planes.
    Clipping,
    /// A perspective camera.
    Perspective,
    /// Ray casting with a traversal other than uniform steps.
    Traversal(Traversal),
    /// Ray casting's adaptive step.
    AdaptiveStep,
    /// Ray casting brick by brick, the partial images composited ([`super::bricks`]).
    Bricks,
    /// Ray casting's shaded DVR with precomputed normals ([`super::Gradients::Precomputed`]).
    PrecomputedGradients,
}

impl Feature {
    /// Every feature a request can use, for tables and tests.
    pub fn all() -> Vec<Feature> {
        let modes = ModeKind::ALL.iter().map(|&m| Feature::Mode(m));
        let traversals = Traversal::ALL
            .iter()
            .filter(|&&t| t != Traversal::Uniform)
            .map(|&t| Feature::Traversal(t));
        modes
            .chain([
                Feature::PreIntegration,
                Feature::TransferFunction2d,
                Feature::Shading,
                Feature::NearestFilter,
                Feature::BackToFront,
                Feature::Jitter,
                Feature::Clipping,
                Feature::Perspective,
                Feature::AdaptiveStep,
                Feature::Bricks,
                Feature::PrecomputedGradients,
            ])
            .chain(traversals)
            .collect()
    }
}

impl fmt::Display for Feature {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Feature::Mode(m) => write!(f, "{m} mode"),
            Feature::PreIntegration => f.write_str("pre-integrated classification"),
            Feature::TransferFunction2d => f.write_str("2D transfer functions"),
            Feature::Shading => f.write_str("shading"),
            Feature::NearestFilter => f.write_str("the nearest filter"),
            Feature::BackToFront => f.write_str("back-to-front compositing"),
            Feature::Jitter => f.write_str("jitter"),
            Feature::Clipping => f.write_str("cropping and clip planes"),
            Feature::Perspective => f.write_str("perspective cameras"),
            Feature::Traversal(t) => write!(f, "the {t} traversal"),
            Feature::AdaptiveStep => f.write_str("the adaptive step"),
            Feature::Bricks => f.write_str("rendering by bricks"),
            Feature::PrecomputedGradients => f.write_str("precomputed gradients"),
        }
    }
}

/// A request a strategy cannot render: `option`, or `option` together with `with`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub struct Unsupported {
    /// The strategy asked for.
    pub strategy: StrategyKind,
    /// The feature it cannot render.
    pub option: Feature,
    /// The feature that rules `option` out, where it is a pair.
    pub with: Option<Feature>,
}

impl fmt::Display for Unsupported {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let strategy = self.strategy.description();
        match self.with {
            None => write!(f, "{strategy} does not support {}", self.option),
            Some(with) => write!(f, "{strategy} does not support {} with {with}", self.option),
        }
    }
}

impl StrategyKind {
    /// The capability table: true when this strategy renders `feature` (pairs that exclude
    /// each other are [`excludes`]'s).
    pub fn supports(self, feature: Feature) -> bool {
        use Feature as F;
        use ModeKind as M;
        use StrategyKind as S;
        match (self, feature) {
            (S::RayCast, _) => true,
            // Ray casting's own options exist only under ray casting.
            (_, F::Traversal(_) | F::AdaptiveStep | F::Bricks | F::PrecomputedGradients) => false,
            (S::Splat, F::Mode(M::Dvr) | F::Shading | F::BackToFront | F::Perspective) => true,
            (S::Splat, _) => false,
            (S::Slice2d | S::Slice3d, F::Mode(m)) => !matches!(m, M::Iso | M::Slice),
            (S::Slice2d | S::Slice3d, F::TransferFunction2d | F::Jitter) => false,
            (S::Slice2d | S::Slice3d, _) => true,
            (S::ShearWarp, F::Mode(m)) => matches!(m, M::Dvr | M::Mip),
            (S::ShearWarp, F::Shading | F::NearestFilter | F::BackToFront | F::Clipping) => true,
            (S::ShearWarp, _) => false,
            (S::Fourier, F::Mode(m)) => m == M::Average,
            (S::Fourier, _) => false,
        }
    }
}

/// True when `option` cannot be rendered together with `with`, whatever the strategy:
/// shading lights DVR and isosurfaces only; the adaptive step is for post-classified or 2D
/// DVR with uniform steps; pre-integration bakes slabs of one length, so it needs uniform
/// steps; ray templates are orthographic; bricks share out the uniform lattice's samples
/// (no other traversal, no adaptive step) and have no slice mode; precomputed gradients
/// shade DVR of a volume held whole (not bricks). (Jitter in slice mode and the order of
/// the order-free projections are accepted: they cannot change those images.)
pub fn excludes(option: Feature, with: Feature) -> bool {
    use Feature as F;
    match (option, with) {
        (F::Shading, F::Mode(m)) => !m.is_shaded(),
        (F::AdaptiveStep, F::Mode(m)) => m != ModeKind::Dvr,
        (F::AdaptiveStep, F::PreIntegration | F::Traversal(_)) => true,
        (F::PreIntegration, F::Traversal(_)) => true,
        (F::Perspective, F::Traversal(Traversal::Template(_))) => true,
        // Bricks take the uniform lattice's samples; a slice is one sample per ray.
        (F::Bricks, F::Traversal(_) | F::AdaptiveStep | F::Mode(ModeKind::Slice)) => true,
        (F::PrecomputedGradients, F::Mode(m)) => m != ModeKind::Dvr,
        (F::PrecomputedGradients, F::Bricks) => true,
        _ => false,
    }
}

/// The features `settings` uses, seen through `camera` (`None`: the camera is not known
/// yet, so perspective is not checked).
pub fn features(settings: &RenderSettings, camera: Option<&Camera>) -> Vec<Feature> {
    let mut used = vec![Feature::Mode(settings.mode.kind())];
    match settings.mode.classification() {
        Some(Classification::PreIntegrated) => used.push(Feature::PreIntegration),
        Some(Classification::TwoD(_)) => used.push(Feature::TransferFunction2d),
        _ => {}
    }
    let dvr = settings.mode.kind() == ModeKind::Dvr;
    let flags = [
        (settings.shading.is_some(), Feature::Shading),
        (settings.filter == Filter::Nearest, Feature::NearestFilter),
        (dvr && settings.order == super::Order::BackToFront, Feature::BackToFront),
        (settings.jitter, Feature::Jitter),
        (!settings.clip.is_empty(), Feature::Clipping),
        (camera.is_some_and(|c| c.projection() == Projection::Perspective), Feature::Perspective),
    ];
    used.extend(flags.iter().filter(|(on, _)| *on).map(|(_, f)| *f));
    if let Some(ray) = settings.strategy.ray_casting() {
        if ray.traversal != Traversal::Uniform {
            used.push(Feature::Traversal(ray.traversal));
        }
        if ray.adaptive_step {
            used.push(Feature::AdaptiveStep);
        }
        if ray.bricks.is_some() {
            used.push(Feature::Bricks);
        }
        if ray.gradients == super::Gradients::Precomputed {
            used.push(Feature::PrecomputedGradients);
        }
    }
    used
}

/// Refuses a request that `strategy` cannot render: the first feature it does not support,
/// else the first pair of features that exclude each other.
pub fn check(
    strategy: StrategyKind,
    settings: &RenderSettings,
    camera: Option<&Camera>,
) -> Result<(), Unsupported> {
    let used = features(settings, camera);
    if let Some(&option) = used.iter().find(|&&f| !strategy.supports(f)) {
        return Err(Unsupported { strategy, option, with: None });
    }
    for &option in &used {
        if let Some(&with) = used.iter().find(|&&w| excludes(option, w)) {
            return Err(Unsupported { strategy, option, with: Some(with) });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_concepts() {
        let e = Unsupported {
            strategy: StrategyKind::ShearWarp,
            option: Feature::Perspective,
            with: None,
        };
        assert_eq!(e.to_string(), "shear-warp does not support perspective cameras");
        let e = Unsupported {
            strategy: StrategyKind::RayCast,
            option: Feature::AdaptiveStep,
            with: Some(Feature::Mode(ModeKind::Mip)),
        };
        assert_eq!(e.to_string(), "ray casting does not support the adaptive step with mip mode");
        for f in Feature::all() {
            assert!(!f.to_string().contains("--"), "{f}");
        }
    }

    #[test]
    fn ray_casting_supports_every_feature_alone() {
        assert!(Feature::all().into_iter().all(|f| StrategyKind::RayCast.supports(f)));
        for &s in StrategyKind::ALL {
            assert!(s.supports(Feature::Mode(if s == StrategyKind::Fourier {
                ModeKind::Average
            } else {
                ModeKind::Dvr
            })));
        }
    }
}
