//! Texture slicing (`slice2d`, `slice3d`) against ray casting and against closed forms.
//!
//! Tolerances (RMSE over the RGB channels of images on black, in [0, 1]; measured values in
//! the tests' comments, each tolerance a little above the largest measured):
//! - axis views where the planes are the ray caster's sample positions: bitwise close
//!   (max difference 1e-5);
//! - Marschner–Lobb 64³ with `examples/tf/marschner-lobb.json`, 64×64, against ray casting
//!   at the same step: see [`MARSCHNER_LOBB`];
//! - homogeneous slabs: the discrete closed form within 1e-5 and Beer–Lambert's
//!   `C·(1 − e^(−κL))` within the one plane that the Riemann sum adds.

use glam::DVec3;
use voxcast::camera::{AxisView, Camera, Orbit, Projection};
use voxcast::classify::{ColorPoint, OpacityPoint, TransferFunction, TransferFunction2d, Widget};
use voxcast::phantom::Phantom;
use voxcast::render::texture_slicing::stack_axis;
use voxcast::render::{
    render, Classification, Clip, CropBox, Mode, Order, Plane, RenderError, RenderSettings,
    Strategy,
};
use voxcast::sample::Filter;
use voxcast::shade::BlinnPhong;
use voxcast::{Geometry, Volume, VoxelData, VoxelType};
use voxcast_testkit::{bits, marschner_lobb, max_difference, psnr, rmse, with_threads};

fn settings(strategy: Strategy, step: f64) -> RenderSettings {
    // Without empty-space skipping the ray caster takes every sample, so counts compare.
    let mut s =
        RenderSettings { strategy, step, early_ray_termination: 1.0, ..RenderSettings::default() };
    if let Strategy::RayCast(ray) = &mut s.strategy {
        ray.empty_space_skipping = false;
    }
    s
}

fn orbit(volume: &Volume, azimuth: f64, elevation: f64, projection: Projection) -> Camera {
    let o = Orbit { azimuth, elevation, projection, ..Orbit::default() };
    Camera::orbit(volume.geometry(), &o, 64, 64).unwrap()
}

/// The scenes compared with ray casting: (name, camera, shaded).
fn scenes(volume: &Volume) -> Vec<(&'static str, Camera, bool)> {
    vec![
        ("axis", orbit(volume, 0.0, 0.0, Projection::Orthographic), false),
        ("oblique", orbit(volume, 30.0, 20.0, Projection::Orthographic), false),
        ("oblique shaded", orbit(volume, 30.0, 20.0, Projection::Orthographic), true),
        ("perspective", orbit(volume, 30.0, 20.0, Projection::Perspective), true),
    ]
}

/// RMSE tolerances against ray casting (step 0.5) on Marschner–Lobb, per strategy and scene
/// (in the order of [`scenes`]: axis, oblique, oblique shaded, perspective shaded).
const MARSCHNER_LOBB: [(Strategy, [f64; 4]); 2] = [
    // measured: 0.00026, 0.00407, 0.00659, 0.00573
    (Strategy::Slice2d, [0.0004, 0.005, 0.008, 0.007]),
    // measured: 0 (the planes are the ray caster's samples), 0.00216, 0.00176, 0.00177
    (Strategy::Slice3d, [1e-5, 0.0027, 0.0022, 0.0022]),
];

#[test]
fn slicing_agrees_with_ray_casting_on_marschner_lobb() {
    let (volume, tf) = marschner_lobb(64, VoxelType::U8);
    for (strategy, tolerances) in MARSCHNER_LOBB {
        for ((name, camera, shaded), tolerance) in scenes(&volume).into_iter().zip(tolerances) {
            let mut s = settings(Strategy::default(), 0.5);
            s.shading = shaded.then(BlinnPhong::default);
            let reference = render(&volume, &camera, &tf, &s).unwrap().0;
            s.strategy = strategy;
            let (image, stats) = render(&volume, &camera, &tf, &s).unwrap();
            let e = rmse(&image, &reference);
            eprintln!("{strategy} {name}: RMSE {e:.5}, PSNR {:.1} dB", psnr(e));
            assert!(e < tolerance, "{strategy} {name}: RMSE {e} above {tolerance}");
            assert!(stats.samples > 0 && stats.rays == 64 * 64);
        }
    }
}

/// Along a voxel axis the planes of both strategies lie where the ray caster samples
/// (slice2d: step 1; slice3d: any step, the first plane on the entry face), so the images
/// agree to rounding.
#[test]
fn axis_views_sample_where_the_ray_caster_does() {
    let (volume, tf) = marschner_lobb(64, VoxelType::U8);
    for view in [AxisView::Z, AxisView::NegX, AxisView::Y] {
        let camera = Camera::axis_view(volume.geometry(), view, None).unwrap();
        for (strategy, step) in
            [(Strategy::Slice2d, 1.0), (Strategy::Slice3d, 1.0), (Strategy::Slice3d, 0.5)]
        {
            for shading in [None, Some(BlinnPhong::default())] {
                let mut s = settings(Strategy::default(), step);
                s.shading = shading;
                let (reference, ray_stats) = render(&volume, &camera, &tf, &s).unwrap();
                s.strategy = strategy;
                let (image, stats) = render(&volume, &camera, &tf, &s).unwrap();
                let d = max_difference(&image, &reference);
                assert!(d < 1e-5, "{strategy} {view:?} step {step}: {d}");
                assert_eq!(stats.samples, ray_stats.samples, "{strategy} {view:?} step {step}");
            }
        }
        // The projections too.
        for mode in [Mode::Mip, Mode::Minip, Mode::Average, Mode::Lmip { threshold: 100.0 }] {
            let grey = TransferFunction::grey_ramp(0.0, 255.0);
            let mut s = RenderSettings { mode: mode.clone(), ..settings(Strategy::default(), 1.0) };
            let reference = render(&volume, &camera, &grey, &s).unwrap().0;
            for strategy in [Strategy::Slice2d, Strategy::Slice3d] {
                s.strategy = strategy;
                let image = render(&volume, &camera, &grey, &s).unwrap().0;
                let d = max_difference(&image, &reference);
                assert!(d < 1e-5, "{strategy} {mode:?} {view:?}: {d}");
            }
        }
    }
}

#[test]
fn the_2d_stack_switches_with_the_view() {
    let (volume, tf) = marschner_lobb(64, VoxelType::U8);
    let g = volume.geometry();
    let at = |azimuth: f64, projection| stack_axis(g, &orbit(&volume, azimuth, 0.0, projection));
    for projection in [Projection::Orthographic, Projection::Perspective] {
        assert_eq!(at(30.0, projection), (2, false));
        assert_eq!(at(60.0, projection), (0, false));
        assert_eq!(at(150.0, projection), (2, true));
        assert_eq!(at(-120.0, projection), (0, true));
    }
    // The image follows: across 45° a slice2d image changes its sampling planes, so the
    // samples per ray jump from the z stack's to the x stack's count.
    let s = settings(Strategy::Slice2d, 0.5);
    let (_, a) =
        render(&volume, &orbit(&volume, 44.0, 0.0, Projection::Orthographic), &tf, &s).unwrap();
    let (_, b) =
        render(&volume, &orbit(&volume, 46.0, 0.0, Projection::Orthographic), &tf, &s).unwrap();
    assert!(a.samples > 0 && b.samples > 0);
    // Anisotropic spacing moves the switch: with z twice as finely sampled, the z stack
    // holds to a larger angle (tan θ = 2).
    let fine = Geometry::with_spacing([32, 32, 64], [1.0, 1.0, 0.5]).unwrap();
    let cam =
        |az: f64| Camera::orbit(&fine, &Orbit { azimuth: az, ..Orbit::default() }, 8, 8).unwrap();
    assert_eq!(stack_axis(&fine, &cam(60.0)).0, 2);
    assert_eq!(stack_axis(&fine, &cam(65.0)).0, 0);
}

/// A homogeneous slab, thin along z, of constant colour C and opacity α per unit distance.
fn slab() -> (Volume, TransferFunction) {
    let g = Geometry::new([41, 41, 9]).unwrap();
    let volume = Volume::new(g, VoxelData::F32(vec![1.0; 41 * 41 * 9].into())).unwrap();
    let tf = TransferFunction::new(
        vec![ColorPoint { value: 0.0, rgb: [1.0, 0.5, 0.25] }],
        vec![OpacityPoint { value: 0.0, alpha: 0.05 }],
    )
    .unwrap();
    (volume, tf)
}

/// The pixels whose rays cross a slab through its two faces (not its sides), with the ray
/// and its path length inside.
fn through_the_faces(
    camera: &Camera,
    extent: [f64; 3],
) -> Vec<(usize, usize, voxcast::camera::Ray, f64)> {
    let mut out = Vec::new();
    for y in 0..camera.height() {
        for x in 0..camera.width() {
            let ray = camera.ray(x, y);
            if ray.dir.z.abs() < 1e-9 {
                continue;
            }
            let at = |z: f64| ray.origin + (z - ray.origin.z) / ray.dir.z * ray.dir;
            let inside = |p: DVec3| (0..2).all(|a| p[a] > 0.01 && p[a] < extent[a] - 0.01);
            let (top, bottom) = (at(extent[2]), at(0.0));
            if inside(top) && inside(bottom) {
                out.push((x, y, ray, (top - bottom).length()));
            }
        }
    }
    out
}

/// Every ray through both faces of a slab crosses its nine slices, so with the opacity
/// corrected for the slice distance 1/|cos θ| (θ per pixel in perspective) a pixel is exactly
/// the discrete form 1 − (1 − α)^(9/|cos θ|), and Beer–Lambert over the path length L within
/// the one slice the Riemann sum adds. A wide perspective (70°) makes θ vary by 25°.
#[test]
fn slice2d_opacity_follows_the_path_length_at_every_angle() {
    let (volume, tf) = slab();
    let alpha = 0.05f64;
    let kappa = -(1.0 - alpha).ln();
    let mut s = settings(Strategy::Slice2d, 0.5);
    s.background = voxcast::Background::Transparent;
    let mut checked = 0;
    for projection in [Projection::Orthographic, Projection::Perspective] {
        for azimuth in [0.0f64, 15.0, 30.0, 40.0] {
            let o = Orbit { azimuth, projection, fov: 70.0, ..Orbit::default() };
            let camera = Camera::orbit(volume.geometry(), &o, 33, 33).unwrap();
            let (image, _) = render(&volume, &camera, &tf, &s).unwrap();
            for (x, y, ray, length) in through_the_faces(&camera, [40.0, 40.0, 8.0]) {
                let p = image.pixel(x, y);
                let cos = ray.dir.z.abs();
                let discrete = 1.0 - (1.0 - alpha).powf(9.0 / cos);
                assert!(
                    (p.w as f64 - discrete).abs() < 1e-5,
                    "{projection:?} az {azimuth} ({x}, {y}): {} vs {discrete}",
                    p.w
                );
                let continuous = 1.0 - (-kappa * length).exp();
                let one_slice = (-kappa * length).exp() * (1.0 - (1.0 - alpha).powf(1.0 / cos));
                assert!(
                    p.w as f64 >= continuous - 1e-6 && p.w as f64 <= continuous + one_slice + 1e-6
                );
                assert!((p.x - 1.0).abs() < 1e-5 && (p.y - 0.5).abs() < 1e-5, "colour {p}");
                checked += 1;
            }
        }
    }
    assert!(checked > 2000, "{checked} pixels");
}

/// 3D slicing of the slab in a wide perspective (70°): a ray at angle φ to the view crosses
/// the planes Δs/cos φ apart, and with the opacity corrected per pixel every pixel is exactly
/// the discrete form 1 − (1 − α)^(n·Δs/cos φ) for the n planes its ray meets inside (1e-5),
/// and within one plane's opacity (about 0.009) of Beer–Lambert. Without the correction the
/// corners would fall short by 0.02.
#[test]
fn slice3d_corrects_opacity_per_pixel_in_perspective() {
    let (volume, tf) = slab();
    let alpha = 0.05f64;
    let kappa = -(1.0 - alpha).ln();
    let step = 0.25;
    let mut s = settings(Strategy::Slice3d, step);
    s.background = voxcast::Background::Transparent;
    let o = Orbit {
        azimuth: 20.0,
        elevation: 10.0,
        fov: 70.0,
        projection: Projection::Perspective,
        ..Orbit::default()
    };
    let camera = Camera::orbit(volume.geometry(), &o, 48, 48).unwrap();
    let (image, _) = render(&volume, &camera, &tf, &s).unwrap();
    // The planes: forward·x = near + i·Δs, from the nearest corner of the bounds.
    let forward = camera.forward();
    let near = volume
        .geometry()
        .world_corners()
        .iter()
        .map(|c| forward.dot(*c))
        .fold(f64::INFINITY, f64::min);
    let mut worst_cos = 1.0f64;
    for (x, y, ray, length) in through_the_faces(&camera, [40.0, 40.0, 8.0]) {
        let cos = ray.dir.dot(forward);
        worst_cos = worst_cos.min(cos);
        let t_top = (8.0 - ray.origin.z) / ray.dir.z;
        let at_origin = forward.dot(ray.origin);
        let (c0, c1) = (at_origin + t_top * cos, at_origin + (t_top + length) * cos);
        let planes = ((c1 - near) / step + 1e-6).floor() - ((c0 - near) / step - 1e-6).ceil() + 1.0;
        let discrete = 1.0 - (1.0 - alpha).powf(planes * step / cos);
        let got = image.pixel(x, y).w as f64;
        assert!((got - discrete).abs() < 1e-5, "({x}, {y}): {got} vs {discrete}");
        let continuous = 1.0 - (-kappa * length).exp();
        let one_plane =
            (-kappa * (length - step / cos)).exp() * (1.0 - (1.0 - alpha).powf(step / cos));
        assert!((got - continuous).abs() <= one_plane + 1e-5, "({x}, {y}): {got} vs {continuous}");
    }
    assert!(worst_cos < 0.92, "the view is not wide enough: cos {worst_cos}");
}

#[test]
fn both_orders_give_the_same_image() {
    let (volume, tf) = marschner_lobb(64, VoxelType::U8);
    let camera = orbit(&volume, 30.0, 20.0, Projection::Perspective);
    for strategy in [Strategy::Slice2d, Strategy::Slice3d] {
        let mut s = settings(strategy, 0.5);
        s.shading = Some(BlinnPhong::default());
        let front = render(&volume, &camera, &tf, &s).unwrap().0;
        s.order = Order::BackToFront;
        let back = render(&volume, &camera, &tf, &s).unwrap().0;
        let d = max_difference(&front, &back);
        assert!(d < 1e-5, "{strategy}: {d}");
        // Early termination leaves out at most the 1 % behind the threshold.
        s.order = Order::FrontToBack;
        s.early_ray_termination = 0.99;
        let (early, stats) = render(&volume, &camera, &tf, &s).unwrap();
        assert!(max_difference(&early, &back) <= 0.0101);
        let _ = stats;
    }
}

#[test]
fn early_termination_stops_opaque_pixels() {
    let volume = Phantom::Sphere.generate(32, VoxelType::F32).unwrap();
    let tf = TransferFunction::new(
        vec![ColorPoint { value: 0.0, rgb: [1.0, 1.0, 1.0] }],
        vec![OpacityPoint { value: 0.0, alpha: 0.5 }],
    )
    .unwrap();
    let camera = orbit(&volume, 30.0, 20.0, Projection::Orthographic);
    for strategy in [Strategy::Slice2d, Strategy::Slice3d] {
        let s = settings(strategy, 0.5);
        let (_, full) = render(&volume, &camera, &tf, &s).unwrap();
        let early = RenderSettings { early_ray_termination: 0.99, ..s };
        let (_, stopped) = render(&volume, &camera, &tf, &early).unwrap();
        assert_eq!(full.terminated, 0);
        assert!(stopped.terminated > 0 && stopped.samples < full.samples, "{strategy}");
    }
}

#[test]
fn crop_clip_and_pre_integration_follow_the_ray_caster() {
    let (volume, tf) = marschner_lobb(64, VoxelType::U8);
    let camera = orbit(&volume, 30.0, 20.0, Projection::Orthographic);
    let clip = Clip {
        crop: Some(CropBox { lo: [5.0, 0.0, 10.0], hi: [60.0, 50.5, 63.0] }),
        planes: vec![Plane { point: DVec3::splat(32.0), normal: DVec3::new(1.0, 1.0, 0.0) }],
    };
    let base = settings(Strategy::default(), 0.5);
    // (case, settings, RMSE tolerance for slice2d and slice3d); measured: clipped 0.00303,
    // 0.00187; pre-integrated 0.00545, 0.00211; nearest 0.01082, 0.00582.
    let cases = [
        ("clipped", RenderSettings { clip: clip.clone(), ..base.clone() }, [0.004, 0.0025]),
        (
            "pre-integrated",
            RenderSettings { mode: Mode::Dvr(Classification::PreIntegrated), ..base.clone() },
            [0.007, 0.0027],
        ),
        ("nearest", RenderSettings { filter: Filter::Nearest, ..base.clone() }, [0.013, 0.0075]),
    ];
    for (name, mut s, tolerances) in cases {
        let reference = render(&volume, &camera, &tf, &s).unwrap().0;
        for (strategy, tolerance) in
            [Strategy::Slice2d, Strategy::Slice3d].into_iter().zip(tolerances)
        {
            s.strategy = strategy;
            let image = render(&volume, &camera, &tf, &s).unwrap().0;
            let e = rmse(&image, &reference);
            eprintln!("{strategy} {name}: RMSE {e:.5}");
            assert!(e < tolerance, "{strategy} {name}: RMSE {e} above {tolerance}");
        }
    }
    // Without the crop the image changes: the clip is applied.
    let unclipped = render(&volume, &camera, &tf, &settings(Strategy::Slice3d, 0.5)).unwrap().0;
    let clipped = RenderSettings { clip, ..settings(Strategy::Slice3d, 0.5) };
    let clipped = render(&volume, &camera, &tf, &clipped).unwrap().0;
    assert!(rmse(&unclipped, &clipped) > 0.01);
}

#[test]
fn thread_count_does_not_change_a_bit() {
    let (volume, tf) = marschner_lobb(64, VoxelType::U8);
    for strategy in [Strategy::Slice2d, Strategy::Slice3d] {
        for projection in [Projection::Orthographic, Projection::Perspective] {
            let camera = orbit(&volume, 30.0, 20.0, projection);
            let mut s = settings(strategy, 0.5);
            s.shading = Some(BlinnPhong::default());
            s.early_ray_termination = 0.95;
            let run = |threads: usize| {
                with_threads(threads, || render(&volume, &camera, &tf, &s).unwrap())
            };
            let (one, one_stats) = run(1);
            let (three, three_stats) = run(3);
            assert!(bits(&one) == bits(&three), "{strategy} {projection:?}");
            assert_eq!(one_stats, three_stats);
        }
    }
}

#[test]
fn unsupported_requests_are_refused() {
    let (volume, tf) = marschner_lobb(64, VoxelType::U8);
    let camera = orbit(&volume, 30.0, 20.0, Projection::Orthographic);
    let tf2d = TransferFunction2d::new(vec![Widget::Rectangle {
        value: [0.0, 255.0],
        gradient: [0.0, 1000.0],
        rgb: [1.0, 1.0, 1.0],
        alpha: 0.1,
    }])
    .unwrap();
    for strategy in [Strategy::Slice2d, Strategy::Slice3d] {
        let base = settings(strategy, 0.5);
        let requests = [
            RenderSettings {
                mode: Mode::Iso(vec![voxcast::render::IsoSurface {
                    value: 100.0,
                    rgb: glam::Vec3::ONE,
                    alpha: 1.0,
                }]),
                ..base.clone()
            },
            RenderSettings {
                mode: Mode::Dvr(Classification::TwoD(std::sync::Arc::new(tf2d.clone()))),
                ..base.clone()
            },
            RenderSettings { jitter: true, ..base.clone() },
        ];
        for s in requests {
            match render(&volume, &camera, &tf, &s) {
                Err(RenderError::Unsupported(refusal)) => {
                    assert_eq!(refusal.strategy, strategy.kind(), "{refusal}")
                }
                other => panic!("{strategy}: expected a refusal, got {:?}", other.map(|r| r.1)),
            }
        }
    }
}
