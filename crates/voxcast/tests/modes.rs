//! The modes beyond DVR and the classification and clipping options, against their
//! definitions: LMIP, first-hit isosurfaces, slices, 2D and pre-integrated transfer
//! functions, crop boxes and clip planes.

use glam::{DVec3, Vec3};
use std::sync::Arc;
use voxcast::camera::{AxisView, Camera, Orbit, Projection};
use voxcast::classify::{ColorPoint, OpacityPoint, TransferFunction, TransferFunction2d};
use voxcast::phantom::{sphere_center, Phantom};
use voxcast::render::iso::first_hit;
use voxcast::render::{
    render, Classification, Clip, CropBox, IsoSurface, Mode, Plane, RenderSettings,
};
use voxcast::sample::Filter;
use voxcast::shade::BlinnPhong;
use voxcast::{Geometry, Image, Volume, VoxelData, VoxelType};

use voxcast_testkit::{max_difference, rmse, with_threads};

fn settings(mode: Mode, step: f64) -> RenderSettings {
    RenderSettings { mode, step, early_ray_termination: 1.0, ..RenderSettings::default() }
}

/// A volume whose every column along z is `profile`.
fn columns(profile: &[f32]) -> Volume {
    let g = Geometry::new([2, 2, profile.len()]).unwrap();
    Volume::from_fn(g, VoxelType::F32, |_, _, k| profile[k])
}

#[test]
fn lmip_takes_the_first_local_maximum_above_the_threshold() {
    let volume = columns(&[0.0, 5.0, 3.0, 9.0]);
    let tf = TransferFunction::grey_ramp(0.0, 9.0);
    let camera = Camera::axis_view(volume.geometry(), AxisView::Z, None).unwrap();
    for (threshold, expect) in [(4.0, 5.0), (6.0, 9.0), (9.5, 9.0)] {
        let s = settings(Mode::Lmip { threshold }, 1.0);
        let (image, _) = render(&volume, &camera, &tf, &s).unwrap();
        assert!((image.pixel(0, 0).x - expect / 9.0).abs() < 1e-6, "T = {threshold}");
    }
    // LMIP stops early: fewer samples than MIP.
    let s = settings(Mode::Lmip { threshold: 4.0 }, 1.0);
    let (_, lmip) = render(&volume, &camera, &tf, &s).unwrap();
    let (_, mip) = render(&volume, &camera, &tf, &settings(Mode::Mip, 1.0)).unwrap();
    assert!(lmip.samples < mip.samples);
}

/// LMIP equals MIP where the threshold is above every ray's maximum, and where every ray has a
/// single maximum (a Gaussian blob sampled at voxel centres) and the threshold is below the
/// smallest of them.
#[test]
fn lmip_equals_mip_when_the_threshold_cannot_pick_an_earlier_peak() {
    let g = Geometry::new([15, 13, 17]).unwrap();
    let blob = Volume::from_fn(g, VoxelType::F32, |i, j, k| {
        let d = (i as f32 - 6.3).powi(2) + (j as f32 - 7.1).powi(2) + (k as f32 - 8.4).powi(2);
        (-d / 30.0).exp()
    });
    let tf = TransferFunction::grey_ramp(0.0, 1.0);
    let camera = Camera::axis_view(blob.geometry(), AxisView::Z, None).unwrap();
    let (mip, _) = render(&blob, &camera, &tf, &settings(Mode::Mip, 1.0)).unwrap();
    let smallest_max = mip.pixels().iter().map(|p| p.x).fold(f32::MAX, f32::min);
    for threshold in [smallest_max * 0.5, 2.0] {
        let s = settings(Mode::Lmip { threshold }, 1.0);
        let (lmip, _) = render(&blob, &camera, &tf, &s).unwrap();
        assert_eq!(max_difference(&lmip, &mip), 0.0, "threshold {threshold}");
    }
}

fn sphere_error(volume: &Volume, camera: &Camera, radius: f64) -> (f64, usize) {
    let c = DVec3::from(sphere_center(volume.dims()[0]));
    let (mut worst, mut hits) = (0.0f64, 0);
    for y in 0..camera.height() {
        for x in 0..camera.width() {
            if let Some(p) =
                first_hit(volume, &camera.ray(x, y), radius as f32, 0.5, Filter::Trilinear)
            {
                worst = worst.max(((p - c).length() - radius).abs());
                hits += 1;
            }
        }
    }
    (worst, hits)
}

/// Isosurface hits on the sphere phantom lie on the analytic sphere within 0.01 voxel, for
/// axis-aligned, oblique orthographic and perspective rays. The bound is the trilinear
/// reconstruction error of the distance field, at most tr(∇²|p|)/8 = 1/(4r) voxel (0.0125 at
/// r = 20, 0.0083 at r = 30); the refinement itself adds less than 1e-4.
#[test]
fn iso_hits_lie_on_the_sphere() {
    check_sphere_hits(64, 20.0, 1.0 / 80.0 + 1e-4);
    check_sphere_hits(80, 30.0, 0.01);
}

fn check_sphere_hits(n: usize, radius: f64, tolerance: f64) {
    let volume = Phantom::Sphere.generate(n, VoxelType::F32).unwrap();
    let orbit = Orbit { azimuth: 30.0, elevation: 20.0, ..Orbit::default() };
    let cameras = [
        Camera::axis_view(volume.geometry(), AxisView::Z, None).unwrap(),
        Camera::orbit(volume.geometry(), &orbit, 48, 48).unwrap(),
        Camera::orbit(
            volume.geometry(),
            &Orbit { projection: Projection::Perspective, ..orbit },
            48,
            48,
        )
        .unwrap(),
    ];
    for camera in &cameras {
        let (worst, hits) = sphere_error(&volume, camera, radius);
        assert!(hits > 100, "only {hits} hits");
        assert!(worst < tolerance, "r = {radius}: hit radius off by {worst}");
    }
}

#[test]
fn iso_renders_the_disc_and_composites_translucent_surfaces() {
    let volume = Phantom::Sphere.generate(33, VoxelType::F32).unwrap();
    let camera = Camera::axis_view(volume.geometry(), AxisView::Z, None).unwrap();
    let tf = TransferFunction::grey_ramp(0.0, 1.0);
    let white = IsoSurface { value: 10.0, rgb: Vec3::ONE, alpha: 1.0 };
    let s = settings(Mode::Iso(vec![white]), 0.5);
    let (image, _) = render(&volume, &camera, &tf, &s).unwrap();
    // Inside the disc of radius 10 lit, outside the background.
    assert!(image.pixel(16, 16).x > 0.5);
    assert_eq!(image.pixel(16 + 12, 16).x, 0.0);
    // A translucent red shell at 14 in front of the white one tints it.
    let red = IsoSurface { value: 14.0, rgb: Vec3::new(1.0, 0.0, 0.0), alpha: 0.5 };
    let s = settings(Mode::Iso(vec![white, red]), 0.5);
    let (both, _) = render(&volume, &camera, &tf, &s).unwrap();
    let p = both.pixel(16, 16);
    assert!(p.x > p.y && p.y > 0.2, "{p}");
    // Iso values outside the data range are refused.
    let s = settings(Mode::Iso(vec![IsoSurface { value: 1e6, ..white }]), 0.5);
    assert!(render(&volume, &camera, &tf, &s).is_err());
}

/// Slice mode along z through a voxel plane shows exactly that plane.
#[test]
fn slice_mode_shows_the_plane_in_place() {
    let g = Geometry::new([5, 4, 6]).unwrap();
    let volume = Volume::from_fn(g, VoxelType::F32, |i, j, k| (i * 7 + j * 3 + k * 11) as f32);
    let tf = TransferFunction::grey_ramp(0.0, 100.0);
    let camera = Camera::axis_view(volume.geometry(), AxisView::Z, None).unwrap();
    let plane = Plane { point: DVec3::new(0.0, 0.0, 2.0), normal: DVec3::new(0.0, 0.0, 1.0) };
    let s = settings(Mode::Slice(plane), 0.5);
    let (image, _) = render(&volume, &camera, &tf, &s).unwrap();
    for j in 0..4 {
        for i in 0..5 {
            assert!((image.pixel(i, j).x - volume.value(i, j, 2) / 100.0).abs() < 1e-6);
        }
    }
    // A plane the rays never meet inside the volume leaves the background.
    let outside = Plane { point: DVec3::new(0.0, 0.0, 9.0), ..plane };
    let s = settings(Mode::Slice(outside), 0.5);
    let (image, _) = render(&volume, &camera, &tf, &s).unwrap();
    assert!(image.pixels().iter().all(|p| p.x == 0.0));
}

fn tf_1d() -> TransferFunction {
    TransferFunction::new(
        vec![
            ColorPoint { value: 0.0, rgb: [0.1, 0.2, 0.9] },
            ColorPoint { value: 0.6, rgb: [1.0, 0.7, 0.2] },
        ],
        vec![
            OpacityPoint { value: 0.3, alpha: 0.0 },
            OpacityPoint { value: 0.5, alpha: 0.2 },
            OpacityPoint { value: 0.7, alpha: 0.0 },
        ],
    )
    .unwrap()
}

fn ml_scene() -> (Volume, Camera) {
    let volume = Phantom::MarschnerLobb.generate(40, VoxelType::F32).unwrap();
    let orbit = Orbit { azimuth: 30.0, elevation: 20.0, ..Orbit::default() };
    let camera = Camera::orbit(volume.geometry(), &orbit, 48, 48).unwrap();
    (volume, camera)
}

/// A 2D TF whose only widget is a 1D profile over all gradients renders exactly like the 1D TF.
#[test]
fn gradient_blind_2d_tf_equals_the_1d_tf() {
    let (volume, camera) = ml_scene();
    let tf = tf_1d();
    let tf2d = TransferFunction2d::from_json_str(
        r#"{"widgets": [{"type": "profile",
            "color": [[0, 0.1, 0.2, 0.9], [0.6, 1.0, 0.7, 0.2]],
            "opacity": [[0.3, 0], [0.5, 0.2], [0.7, 0]]}]}"#,
    )
    .unwrap();
    let shaded =
        RenderSettings { shading: Some(BlinnPhong::default()), ..settings(Mode::default(), 0.5) };
    let (one, _) = render(&volume, &camera, &tf, &shaded).unwrap();
    let s = RenderSettings { mode: Mode::Dvr(Classification::TwoD(Arc::new(tf2d))), ..shaded };
    let (two, _) = render(&volume, &camera, &tf, &s).unwrap();
    assert_eq!(max_difference(&one, &two), 0.0);
}

/// A 2D rectangle that admits only small gradients hides the boundaries a 1D TF shows.
#[test]
fn gradient_range_of_a_2d_widget_matters() {
    let (volume, camera) = ml_scene();
    let tf = tf_1d();
    let low = TransferFunction2d::from_json_str(
        r#"{"widgets": [{"type": "rectangle", "value": [0.4, 0.6], "gradient": [0, 0.05],
            "color": [1, 1, 1], "opacity": 0.2}]}"#,
    )
    .unwrap();
    let all = TransferFunction2d::from_json_str(
        r#"{"widgets": [{"type": "rectangle", "value": [0.4, 0.6],
            "color": [1, 1, 1], "opacity": 0.2}]}"#,
    )
    .unwrap();
    let with = |t: TransferFunction2d| {
        let s = RenderSettings {
            mode: Mode::Dvr(Classification::TwoD(Arc::new(t))),
            ..settings(Mode::default(), 0.5)
        };
        render(&volume, &camera, &tf, &s).unwrap().0
    };
    let (a, b) = (with(low), with(all));
    let brightness = |i: &Image| i.pixels().iter().map(|p| p.x as f64).sum::<f64>();
    assert!(brightness(&a) < 0.9 * brightness(&b), "{} vs {}", brightness(&a), brightness(&b));
}

#[test]
fn preintegration_of_a_constant_tf_equals_post_classification() {
    let (volume, camera) = ml_scene();
    let tf = TransferFunction::new(
        vec![ColorPoint { value: 0.0, rgb: [0.8, 0.5, 0.2] }],
        vec![OpacityPoint { value: 0.0, alpha: 0.03 }],
    )
    .unwrap();
    for step in [0.5, 2.0] {
        let (post, _) = render(&volume, &camera, &tf, &settings(Mode::default(), step)).unwrap();
        let s = RenderSettings {
            mode: Mode::Dvr(Classification::PreIntegrated),
            ..settings(Mode::default(), step)
        };
        let (pre, _) = render(&volume, &camera, &tf, &s).unwrap();
        assert!(max_difference(&post, &pre) < 1e-5, "step {step}");
    }
}

/// With a sharp, narrow TF peak, pre-integration at coarse steps is closer to the converged
/// image (step 0.05) than post-classification at the same step.
#[test]
fn preintegration_beats_post_classification_at_coarse_steps() {
    let (volume, camera) = ml_scene();
    let tf = TransferFunction::new(
        vec![ColorPoint { value: 0.0, rgb: [1.0, 0.9, 0.6] }],
        vec![
            OpacityPoint { value: 0.49, alpha: 0.0 },
            OpacityPoint { value: 0.5, alpha: 0.8 },
            OpacityPoint { value: 0.51, alpha: 0.0 },
        ],
    )
    .unwrap();
    let (reference, _) = render(&volume, &camera, &tf, &settings(Mode::default(), 0.05)).unwrap();
    for step in [2.0, 1.0, 0.5] {
        let (post, _) = render(&volume, &camera, &tf, &settings(Mode::default(), step)).unwrap();
        let s = RenderSettings {
            mode: Mode::Dvr(Classification::PreIntegrated),
            ..settings(Mode::default(), step)
        };
        let (pre, _) = render(&volume, &camera, &tf, &s).unwrap();
        let (e_post, e_pre) = (rmse(&post, &reference), rmse(&pre, &reference));
        assert!(e_pre < e_post, "step {step}: pre {e_pre} vs post {e_post}");
    }
}

fn random_volume(dims: [usize; 3]) -> Volume {
    Volume::from_fn(Geometry::new(dims).unwrap(), VoxelType::U8, |i, j, k| {
        let mut h = (i as u64) | ((j as u64) << 20) | ((k as u64) << 40);
        h = h.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        h ^= h >> 29;
        h = h.wrapping_mul(0xbf58476d1ce4e5b9);
        (h >> 56) as f32
    })
}

fn ramp() -> TransferFunction {
    TransferFunction::new(
        vec![
            ColorPoint { value: 0.0, rgb: [0.0, 0.3, 1.0] },
            ColorPoint { value: 255.0, rgb: [1.0, 1.0, 0.5] },
        ],
        vec![OpacityPoint { value: 0.0, alpha: 0.0 }, OpacityPoint { value: 255.0, alpha: 0.3 }],
    )
    .unwrap()
}

/// A cropped render equals the render of the cropped sub-volume placed where it was.
#[test]
fn crop_equals_the_sub_volume() {
    let full = random_volume([14, 12, 10]);
    let (lo, hi) = ([2usize, 3, 1], [10usize, 11, 8]);
    let sub_dims = [hi[0] - lo[0] + 1, hi[1] - lo[1] + 1, hi[2] - lo[2] + 1];
    let g = Geometry::new(sub_dims)
        .unwrap()
        .with_origin([lo[0] as f64, lo[1] as f64, lo[2] as f64])
        .unwrap();
    let sub =
        Volume::from_fn(g, VoxelType::U8, |i, j, k| full.value(i + lo[0], j + lo[1], k + lo[2]));
    let tf = ramp();
    let orbit = Orbit { azimuth: 40.0, elevation: 25.0, ..Orbit::default() };
    let camera = Camera::orbit(full.geometry(), &orbit, 40, 40).unwrap();
    let crop = CropBox { lo: lo.map(|x| x as f64), hi: hi.map(|x| x as f64) };
    let s = RenderSettings {
        clip: Clip { crop: Some(crop), planes: vec![] },
        ..settings(Mode::default(), 0.5)
    };
    let (cropped, _) = render(&full, &camera, &tf, &s).unwrap();
    let (expected, _) = render(&sub, &camera, &tf, &settings(Mode::default(), 0.5)).unwrap();
    assert!(max_difference(&cropped, &expected) < 1e-5);
    // An axis-aligned clip plane at x = 2 keeps what a crop from x = 2 keeps.
    let plane = Plane { point: DVec3::new(2.0, 0.0, 0.0), normal: DVec3::X };
    let s = RenderSettings {
        clip: Clip { crop: None, planes: vec![plane] },
        ..settings(Mode::default(), 0.5)
    };
    let (clipped, _) = render(&full, &camera, &tf, &s).unwrap();
    let half = CropBox { lo: [2.0, 0.0, 0.0], hi: [13.0, 11.0, 9.0] };
    let s = RenderSettings {
        clip: Clip { crop: Some(half), planes: vec![] },
        ..settings(Mode::default(), 0.5)
    };
    let (cropped, _) = render(&full, &camera, &tf, &s).unwrap();
    assert!(max_difference(&clipped, &cropped) < 1e-5);
    // Bad requests.
    let outside = CropBox { lo: [0.0; 3], hi: [20.0, 5.0, 5.0] };
    let s = RenderSettings {
        clip: Clip { crop: Some(outside), planes: vec![] },
        ..settings(Mode::default(), 0.5)
    };
    assert!(render(&full, &camera, &tf, &s).is_err());
    let zero = Plane { point: DVec3::ZERO, normal: DVec3::ZERO };
    let s = RenderSettings {
        clip: Clip { crop: None, planes: vec![zero] },
        ..settings(Mode::default(), 0.5)
    };
    assert!(render(&full, &camera, &tf, &s).is_err());
}

#[test]
fn data_types_do_not_matter_to_slices() {
    let v = Volume::new(
        Geometry::new([2, 2, 2]).unwrap(),
        VoxelData::I16(vec![-5, 5, 0, 0, 1, 2, 3, 4].into()),
    )
    .unwrap();
    let camera = Camera::axis_view(v.geometry(), AxisView::Z, None).unwrap();
    let plane = Plane { point: DVec3::new(0.0, 0.0, 0.5), normal: DVec3::Z };
    let s = settings(Mode::Slice(plane), 0.5);
    let (image, _) = render(&v, &camera, &TransferFunction::grey_ramp(-5.0, 5.0), &s).unwrap();
    // Halfway between -5 and 1: -2 on the ramp from -5 to 5 is 0.3.
    assert!((image.pixel(0, 0).x - 0.3).abs() < 1e-6);
}

/// Jitter moves the samples (the image changes) but depends only on the pixel: any thread
/// count gives the same bits.
#[test]
fn jitter_is_deterministic_per_pixel() {
    let (volume, camera) = ml_scene();
    let tf = tf_1d();
    let s = RenderSettings { jitter: true, ..settings(Mode::default(), 1.0) };
    let run = |threads: usize, s: &RenderSettings| {
        with_threads(threads, || render(&volume, &camera, &tf, s).unwrap().0)
    };
    let one = run(1, &s);
    assert_eq!(max_difference(&one, &run(3, &s)), 0.0);
    let plain = run(2, &settings(Mode::default(), 1.0));
    assert!(max_difference(&one, &plain) > 1e-3);
}
