//! The capability table through the library: every strategy × option pair it refuses is
//! refused by `render` with a typed `Unsupported` naming the strategy and the option, and
//! every pair it accepts renders — and changes the picture, so that an accepted option is
//! never silently ignored. The expected support is written out here, from each strategy's
//! documentation, independently of the library's table.

use std::sync::Arc;

use glam::DVec3;
use voxcast::camera::{Camera, Orbit, Projection};
use voxcast::classify::{TransferFunction, TransferFunction2d, Widget};
use voxcast::phantom::Phantom;
use voxcast::render::{
    render, Bricking, Classification, Clip, Connectivity, CropBox, Feature, Gradients, IsoSurface,
    Mode, ModeKind, Order, Plane, RenderError, RenderSettings, Strategy, StrategyKind, Traversal,
    Unsupported,
};
use voxcast::sample::Filter;
use voxcast::shade::BlinnPhong;
use voxcast::{Volume, VoxelType};
use voxcast_testkit::bits;

/// What each strategy renders, as its module documentation states it.
fn expected_support(strategy: StrategyKind, feature: Feature) -> bool {
    use Feature as F;
    use ModeKind as M;
    match strategy {
        StrategyKind::RayCast => true,
        StrategyKind::Splat => {
            matches!(feature, F::Mode(M::Dvr) | F::Shading | F::BackToFront | F::Perspective)
        }
        StrategyKind::Slice2d | StrategyKind::Slice3d => matches!(
            feature,
            F::Mode(M::Dvr | M::Mip | M::Minip | M::Average | M::Lmip)
                | F::PreIntegration
                | F::Shading
                | F::NearestFilter
                | F::BackToFront
                | F::Clipping
                | F::Perspective
        ),
        StrategyKind::ShearWarp => matches!(
            feature,
            F::Mode(M::Dvr | M::Mip) | F::Shading | F::NearestFilter | F::BackToFront | F::Clipping
        ),
        StrategyKind::Fourier => feature == F::Mode(M::Average),
    }
}

struct Scene {
    volume: Volume,
    tf: TransferFunction,
}

fn scene() -> Scene {
    let volume = Phantom::MarschnerLobb.generate(24, VoxelType::U8).unwrap();
    let tf = TransferFunction::new(
        vec![voxcast::classify::ColorPoint { value: 0.0, rgb: [0.9, 0.6, 0.3] }],
        vec![
            voxcast::classify::OpacityPoint { value: 60.0, alpha: 0.0 },
            voxcast::classify::OpacityPoint { value: 200.0, alpha: 0.15 },
        ],
    )
    .unwrap();
    Scene { volume, tf }
}

fn camera(volume: &Volume, projection: Projection) -> Camera {
    let orbit = Orbit { azimuth: 30.0, elevation: 20.0, projection, ..Orbit::default() };
    Camera::orbit(volume.geometry(), &orbit, 24, 24).unwrap()
}

/// The mode of `kind` with data that shows something on the phantom.
fn mode(kind: ModeKind, volume: &Volume) -> Mode {
    let mid = volume.value_range().min as f32 + 0.5 * volume.value_range().width() as f32;
    match kind {
        ModeKind::Dvr => Mode::default(),
        ModeKind::Mip => Mode::Mip,
        ModeKind::Minip => Mode::Minip,
        ModeKind::Average => Mode::Average,
        ModeKind::Lmip => Mode::Lmip { threshold: mid },
        ModeKind::Iso => Mode::Iso(vec![IsoSurface { value: mid, ..IsoSurface::default() }]),
        ModeKind::Slice => {
            Mode::Slice(Plane { point: volume.geometry().world_center(), normal: DVec3::Z })
        }
    }
}

/// The base request of a strategy: DVR (average for Fourier, which makes nothing else),
/// early ray termination off so that the orders agree.
fn base(strategy: StrategyKind, volume: &Volume) -> RenderSettings {
    let kind = if strategy == StrategyKind::Fourier { ModeKind::Average } else { ModeKind::Dvr };
    RenderSettings {
        mode: mode(kind, volume),
        early_ray_termination: 1.0,
        strategy: strategy.with_defaults(),
        ..RenderSettings::default()
    }
}

/// `settings` with `feature` asked for, and the camera's projection; `None` where the
/// feature cannot be asked of the strategy (ray casting's own options).
fn with_feature(
    mut s: RenderSettings,
    feature: Feature,
    volume: &Volume,
) -> Option<(RenderSettings, Projection)> {
    let mut projection = Projection::Orthographic;
    let two_d = || {
        let widget = Widget::Rectangle {
            value: [60.0, 255.0],
            gradient: [0.0, 1e9],
            rgb: [0.2, 0.8, 0.4],
            alpha: 0.2,
        };
        Arc::new(TransferFunction2d::new(vec![widget]).unwrap())
    };
    match feature {
        Feature::Mode(kind) => s.mode = mode(kind, volume),
        Feature::PreIntegration => s.mode = Mode::Dvr(Classification::PreIntegrated),
        Feature::TransferFunction2d => s.mode = Mode::Dvr(Classification::TwoD(two_d())),
        Feature::Shading => s.shading = Some(BlinnPhong::default()),
        Feature::NearestFilter => s.filter = Filter::Nearest,
        Feature::BackToFront => s.order = Order::BackToFront,
        Feature::Jitter => s.jitter = true,
        Feature::Clipping => {
            s.clip = Clip {
                crop: Some(CropBox { lo: [0.0; 3], hi: [23.0, 11.0, 23.0] }),
                planes: vec![],
            }
        }
        Feature::Perspective => projection = Projection::Perspective,
        Feature::Traversal(t) => {
            let Strategy::RayCast(mut ray) = s.strategy else { return None };
            ray.traversal = t;
            s.strategy = Strategy::RayCast(ray);
        }
        Feature::AdaptiveStep => {
            let Strategy::RayCast(mut ray) = s.strategy else { return None };
            ray.adaptive_step = true;
            s.strategy = Strategy::RayCast(ray);
        }
        Feature::Bricks => {
            let Strategy::RayCast(mut ray) = s.strategy else { return None };
            ray.bricks = Some(Bricking { size: 7, tint: false });
            s.strategy = Strategy::RayCast(ray);
        }
        Feature::PrecomputedGradients => {
            let Strategy::RayCast(mut ray) = s.strategy else { return None };
            ray.gradients = Gradients::Precomputed;
            s.strategy = Strategy::RayCast(ray);
            s.shading = Some(BlinnPhong::default());
        }
    }
    Some((s, projection))
}

#[test]
fn every_refused_pair_is_refused_and_every_accepted_one_renders() {
    let Scene { volume, tf } = scene();
    let (mut refused, mut accepted) = (0, 0);
    for &strategy in StrategyKind::ALL {
        let plain = base(strategy, &volume);
        let (reference, _) =
            render(&volume, &camera(&volume, Projection::Orthographic), &tf, &plain).unwrap();
        for feature in Feature::all() {
            let Some((s, projection)) = with_feature(plain.clone(), feature, &volume) else {
                // Ray casting's options exist only under ray casting.
                assert_ne!(strategy, StrategyKind::RayCast);
                assert!(!strategy.supports(feature), "{strategy} × {feature}");
                continue;
            };
            let what = format!("{strategy} × {feature}");
            // A feature that implies DVR is refused as DVR where DVR is.
            let implied = match feature {
                Feature::PreIntegration | Feature::TransferFunction2d => {
                    Feature::Mode(ModeKind::Dvr)
                }
                other => other,
            };
            // The order applies to DVR only: a projection's is immaterial, never refused.
            let used = !(feature == Feature::BackToFront && plain.mode.kind() != ModeKind::Dvr);
            let first_refused =
                [implied, feature].into_iter().find(|&f| used && !expected_support(strategy, f));
            assert_eq!(
                strategy.supports(feature),
                expected_support(strategy, feature),
                "the library's table disagrees on {what}"
            );
            match (render(&volume, &camera(&volume, projection), &tf, &s), first_refused) {
                (Err(RenderError::Unsupported(u)), Some(option)) => {
                    assert_eq!(u, Unsupported { strategy, option, with: None }, "{what}");
                    assert!(u.to_string().contains(strategy.description()), "{what}: {u}");
                    refused += 1;
                }
                (Ok((image, stats)), None) => {
                    assert!(stats.rays > 0, "{what}");
                    // Back to front gives the front-to-back image (termination off), and the
                    // order of a projection is immaterial, bricks give the same image; every
                    // other option shows.
                    let same = [Feature::BackToFront, Feature::Bricks];
                    if !same.contains(&feature) && !matches!(feature, Feature::Mode(_)) {
                        assert!(bits(&image) != bits(&reference), "{what}: accepted but no effect");
                    }
                    accepted += 1;
                }
                (other, expected) => {
                    panic!("{what}: expected {expected:?}, got {:?}", other.map(|r| r.1))
                }
            }
        }
    }
    println!("{refused} strategy × option pairs refused, {accepted} accepted");
    assert!(refused >= 40 && accepted >= 30, "{refused} refused, {accepted} accepted");
}

/// The pairs that exclude each other whatever the strategy, refused by ray casting (the
/// only strategy that supports each of them alone).
#[test]
fn pairs_that_exclude_each_other_are_refused() {
    let Scene { volume, tf } = scene();
    let ray = |change: &dyn Fn(&mut voxcast::render::RayCasting)| {
        RenderSettings { early_ray_termination: 1.0, ..RenderSettings::default() }
            .with_ray_casting(|r| change(r))
    };
    let adaptive = ray(&|r| r.adaptive_step = true);
    let dda = ray(&|r| r.traversal = Traversal::Dda);
    let template = Traversal::Template(Connectivity::Eighteen);
    let pre = Mode::Dvr(Classification::PreIntegrated);
    let shaded = Some(BlinnPhong::default());
    let bricks = Bricking { size: 7, tint: false };
    let mut cases: Vec<(RenderSettings, Projection, Feature, Feature)> = vec![
        (
            RenderSettings { mode: pre.clone(), ..adaptive.clone() },
            Projection::Orthographic,
            Feature::AdaptiveStep,
            Feature::PreIntegration,
        ),
        (
            adaptive.clone().with_ray_casting(|r| r.traversal = Traversal::Dda),
            Projection::Orthographic,
            Feature::AdaptiveStep,
            Feature::Traversal(Traversal::Dda),
        ),
        (
            RenderSettings { mode: pre, ..dda.clone() },
            Projection::Orthographic,
            Feature::PreIntegration,
            Feature::Traversal(Traversal::Dda),
        ),
        (
            ray(&|r| r.traversal = template),
            Projection::Perspective,
            Feature::Perspective,
            Feature::Traversal(template),
        ),
        (
            adaptive.clone().with_ray_casting(|r| r.bricks = Some(bricks)),
            Projection::Orthographic,
            Feature::Bricks,
            Feature::AdaptiveStep,
        ),
        (
            dda.clone().with_ray_casting(|r| r.bricks = Some(bricks)),
            Projection::Orthographic,
            Feature::Bricks,
            Feature::Traversal(Traversal::Dda),
        ),
        (
            RenderSettings {
                mode: mode(ModeKind::Slice, &volume),
                ..ray(&|r| r.bricks = Some(bricks))
            },
            Projection::Orthographic,
            Feature::Bricks,
            Feature::Mode(ModeKind::Slice),
        ),
        (
            RenderSettings {
                shading: shaded,
                ..ray(&|r| {
                    r.bricks = Some(bricks);
                    r.gradients = Gradients::Precomputed;
                })
            },
            Projection::Orthographic,
            Feature::PrecomputedGradients,
            Feature::Bricks,
        ),
        (
            RenderSettings { mode: Mode::Mip, ..ray(&|r| r.gradients = Gradients::Precomputed) },
            Projection::Orthographic,
            Feature::PrecomputedGradients,
            Feature::Mode(ModeKind::Mip),
        ),
    ];
    for &kind in ModeKind::ALL {
        if kind != ModeKind::Dvr {
            let s = RenderSettings { mode: mode(kind, &volume), ..adaptive.clone() };
            cases.push((s, Projection::Orthographic, Feature::AdaptiveStep, Feature::Mode(kind)));
        }
        if !kind.is_shaded() {
            let s = RenderSettings { mode: mode(kind, &volume), shading: shaded, ..dda.clone() };
            cases.push((s, Projection::Orthographic, Feature::Shading, Feature::Mode(kind)));
        }
    }
    for (s, projection, option, with) in cases {
        let what = format!("{option} with {with}");
        match render(&volume, &camera(&volume, projection), &tf, &s) {
            Err(RenderError::Unsupported(u)) => {
                let want =
                    Unsupported { strategy: StrategyKind::RayCast, option, with: Some(with) };
                assert_eq!(u, want, "{what}");
            }
            other => panic!("{what}: expected a refusal, got {:?}", other.map(|r| r.1)),
        }
    }
    // Each alone renders.
    for s in [adaptive, dda] {
        assert!(render(&volume, &camera(&volume, Projection::Perspective), &tf, &s).is_ok());
    }
    let lit = RenderSettings {
        mode: mode(ModeKind::Iso, &volume),
        shading: shaded,
        ..Default::default()
    };
    assert!(render(&volume, &camera(&volume, Projection::Orthographic), &tf, &lit).is_ok());
}
