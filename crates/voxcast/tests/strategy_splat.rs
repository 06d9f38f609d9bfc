//! Splatting against closed forms and against ray casting.
//!
//! Tolerances (measured values in the comments, each tolerance a little above the largest):
//! - one voxel alone: its splatted opacity summed over the image is `α'` times the pixels per
//!   unit of sheet area, within 1e-3 relative (the kernel's normalisation);
//! - a homogeneous slab: the sheets' opacity `1 − (1 − α')^n` within 2.5e-3 (a sheet of
//!   footprints sums to 1 within 0.25 %), equal to ray casting along an axis within the same;
//! - Marschner–Lobb 64³ with `examples/tf/marschner-lobb.json`, 64×64: see [`MARSCHNER_LOBB`].

use glam::DVec3;
use voxcast::camera::{AxisView, Camera, Orbit, Projection};
use voxcast::classify::{ColorPoint, GradientOpacity, OpacityPoint, TransferFunction};
use voxcast::phantom::Phantom;
use voxcast::render::texture_slicing::stack_axis;
use voxcast::render::{
    render, Classification, Clip, CropBox, Mode, Order, Plane, RenderError, RenderSettings,
    Strategy, StrategyKind,
};
use voxcast::sample::Filter;
use voxcast::shade::BlinnPhong;
use voxcast::{Background, Geometry, Volume, VoxelData, VoxelType};
use voxcast_testkit::{bits, marschner_lobb, max_difference, psnr, rmse, with_threads};

fn settings(strategy: Strategy) -> RenderSettings {
    RenderSettings { strategy, step: 0.5, early_ray_termination: 1.0, ..RenderSettings::default() }
}

fn orbit(
    g: &Geometry,
    azimuth: f64,
    elevation: f64,
    projection: Projection,
    size: usize,
) -> Camera {
    let o = Orbit { azimuth, elevation, projection, ..Orbit::default() };
    Camera::orbit(g, &o, size, size).unwrap()
}

fn constant_tf(alpha: f32) -> TransferFunction {
    TransferFunction::new(
        vec![ColorPoint { value: 0.0, rgb: [1.0, 0.5, 0.25] }],
        vec![OpacityPoint { value: 0.0, alpha: 0.0 }, OpacityPoint { value: 1.0, alpha }],
    )
    .unwrap()
}

/// One visible voxel in a transparent volume: its footprint carries exactly its opacity,
/// spread over the pixels that cover one unit of the sheet plane.
#[test]
fn one_voxel_splats_its_opacity() {
    let g = Geometry::new([9, 9, 9]).unwrap();
    let volume =
        Volume::from_fn(
            g.clone(),
            VoxelType::F32,
            |i, j, k| {
                if (i, j, k) == (4, 4, 4) {
                    1.0
                } else {
                    0.0
                }
            },
        );
    let alpha = 0.3f64;
    let tf = constant_tf(alpha as f32);
    let mut s = settings(Strategy::Splat);
    s.background = Background::Transparent;
    // Axis view, one pixel per voxel: the footprint sampled on the unit lattice.
    let camera = Camera::axis_view(&g, AxisView::Z, None).unwrap();
    let (image, stats) = render(&volume, &camera, &tf, &s).unwrap();
    let total: f64 = image.pixels().iter().map(|p| p.w as f64).sum();
    assert!((total - alpha).abs() < 1e-3 * alpha, "axis view: {total}");
    assert_eq!((stats.samples, stats.skipped), (1, 9 * 9 * 9 - 1));
    // Oblique views with pixels finer than a voxel: Σ α = α'(Δ) / (sheet area of a pixel).
    for (azimuth, elevation, projection) in [
        (30.0, 20.0, Projection::Orthographic),
        (-65.0, 40.0, Projection::Orthographic),
        (30.0, 20.0, Projection::Perspective),
    ] {
        let camera = orbit(&g, azimuth, elevation, projection, 96);
        let (image, _) = render(&volume, &camera, &tf, &s).unwrap();
        let total: f64 = image.pixels().iter().map(|p| p.w as f64).sum();
        // Three neighbouring pixel rays near the voxel, cut by the voxel's sheet: the sheet
        // area of one pixel there.
        let centre = DVec3::splat(4.0);
        let (axis, _) = stack_axis(&g, &camera);
        let q = camera.projector().project(centre).unwrap();
        let (x0, y0) = (q.x.round() as usize, q.y.round() as usize);
        let hit = |x: usize, y: usize| {
            let ray = camera.ray(x, y);
            ray.origin + (centre[axis] - ray.origin[axis]) / ray.dir[axis] * ray.dir
        };
        let p00 = hit(x0, y0);
        let area = (hit(x0 + 1, y0) - p00).cross(hit(x0, y0 + 1) - p00)[axis].abs();
        // The sheet distance along the voxel's own ray.
        let dir = match camera.eye() {
            Some(eye) => (centre - eye).normalize(),
            None => camera.forward(),
        };
        let delta = 1.0 / dir[axis].abs();
        let expected = (1.0 - (1.0 - alpha).powf(delta)) / area;
        let relative = (total - expected).abs() / expected;
        eprintln!("one voxel az {azimuth} el {elevation} {projection:?}: {total} vs {expected} ({relative:.2e})");
        assert!(
            relative < 1e-3,
            "az {azimuth} el {elevation} {projection:?}: {total} vs {expected}"
        );
    }
}

/// A homogeneous slab, thin along z.
fn slab(alpha: f32) -> (Volume, TransferFunction) {
    let g = Geometry::new([41, 41, 9]).unwrap();
    let volume = Volume::new(g, VoxelData::F32(vec![1.0; 41 * 41 * 9].into())).unwrap();
    (volume, constant_tf(alpha))
}

/// Inside a homogeneous slab every sheet adds the corrected opacity α' of one sheet distance
/// Δ along the ray, so the centre pixel is 1 − (1 − α)^(9Δ) (nine sheets) at any angle; along
/// the axis that is ray casting at step 1 exactly.
#[test]
fn a_homogeneous_interior_gets_the_ray_casters_opacity() {
    let alpha = 0.1f64;
    let (volume, tf) = slab(alpha as f32);
    let g = volume.geometry();
    let mut s = settings(Strategy::Splat);
    s.background = Background::Transparent;
    let camera = Camera::axis_view(g, AxisView::Z, None).unwrap();
    let splat = render(&volume, &camera, &tf, &s).unwrap().0;
    let ray = RenderSettings { strategy: Strategy::default(), step: 1.0, ..s.clone() };
    let reference = render(&volume, &camera, &tf, &ray).unwrap().0;
    let (a, b) = (splat.pixel(20, 20).w as f64, reference.pixel(20, 20).w as f64);
    eprintln!("slab axis: splat {a}, ray cast {b}");
    assert!((a - b).abs() < 2.5e-3, "splat {a} vs ray cast {b}");
    for (azimuth, projection) in [
        (25.0, Projection::Orthographic),
        (40.0, Projection::Orthographic),
        (25.0, Projection::Perspective),
    ] {
        let camera = orbit(g, azimuth, 0.0, projection, 65);
        let image = render(&volume, &camera, &tf, &s).unwrap().0;
        let cos = camera.ray(32, 32).dir.z.abs();
        let expected = 1.0 - (1.0 - alpha).powf(9.0 / cos);
        let got = image.pixel(32, 32).w as f64;
        eprintln!("slab az {azimuth} {projection:?}: {got} vs {expected}");
        assert!(
            (got - expected).abs() < 2.5e-3,
            "az {azimuth} {projection:?}: {got} vs {expected}"
        );
        let p = image.pixel(32, 32);
        assert!((p.x - 1.0).abs() < 1e-5 && (p.y - 0.5).abs() < 1e-5, "colour {p}");
    }
}

/// RMSE tolerances against ray casting (step 0.5) on Marschner–Lobb, per scene of
/// [`scenes`]. Splatting blurs more than trilinear interpolation (the Gaussian's response at
/// the phantom's ring frequencies, 1/10 to 1/3.4 cycles per voxel, is 0.95–0.54 against
/// trilinear's 0.97–0.75) and classifies voxels rather than samples; the oblique views, whose
/// rays cut across the rings, show it most.
// measured: 0.00179, 0.01246, 0.01036, 0.00605, 0.00977
const MARSCHNER_LOBB: [f64; 5] = [0.0022, 0.0137, 0.0115, 0.0067, 0.0108];

/// (name, camera, shaded, gradient opacity).
fn scenes(g: &Geometry) -> Vec<(&'static str, Camera, bool, bool)> {
    vec![
        ("axis", orbit(g, 0.0, 0.0, Projection::Orthographic, 64), false, false),
        ("oblique", orbit(g, 30.0, 20.0, Projection::Orthographic, 64), false, false),
        ("oblique shaded", orbit(g, 30.0, 20.0, Projection::Orthographic, 64), true, false),
        ("gradient opacity", orbit(g, 30.0, 20.0, Projection::Orthographic, 64), true, true),
        ("perspective", orbit(g, 30.0, 20.0, Projection::Perspective, 64), true, false),
    ]
}

#[test]
fn splatting_agrees_with_ray_casting_on_marschner_lobb() {
    let (volume, tf) = marschner_lobb(64, VoxelType::U8);
    for ((name, camera, shaded, gradient), tolerance) in
        scenes(volume.geometry()).into_iter().zip(MARSCHNER_LOBB)
    {
        let tf = if gradient {
            tf.clone()
                .with_gradient_opacity(GradientOpacity::new(vec![(0.0, 0.2), (40.0, 1.0)]).unwrap())
        } else {
            tf.clone()
        };
        let mut s = settings(Strategy::default());
        s.shading = shaded.then(BlinnPhong::default);
        let reference = render(&volume, &camera, &tf, &s).unwrap().0;
        s.strategy = Strategy::Splat;
        let image = render(&volume, &camera, &tf, &s).unwrap().0;
        if let Some(dir) = std::env::var_os("SPLAT_DUMP") {
            for (tag, im) in [("splat", &image), ("ray", &reference)] {
                let mut bytes = format!("P6 {} {} 255\n", im.width(), im.height()).into_bytes();
                for p in im.pixels() {
                    bytes.extend(
                        p.truncate().to_array().map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8),
                    );
                }
                std::fs::write(std::path::Path::new(&dir).join(format!("{name}-{tag}.ppm")), bytes)
                    .unwrap();
            }
        }
        let e = rmse(&image, &reference);
        eprintln!("splat {name}: RMSE {e:.5}, PSNR {:.1} dB", psnr(e));
        assert!(e < tolerance, "{name}: RMSE {e} above {tolerance}");
    }
}

/// Every voxel is counted once: the transparent ones as skipped, the others as samples.
#[test]
fn transparent_voxels_are_skipped_and_counted() {
    let (volume, tf) = marschner_lobb(32, VoxelType::U8);
    let camera = orbit(volume.geometry(), 30.0, 20.0, Projection::Orthographic, 64);
    let (_, stats) = render(&volume, &camera, &tf, &settings(Strategy::Splat)).unwrap();
    let transparent = match volume.data() {
        VoxelData::U8(v) => v.iter().filter(|&&x| tf.opacity_at(x as f64) <= 0.0).count() as u64,
        _ => unreachable!(),
    };
    assert_eq!(stats.skipped, transparent);
    assert_eq!(stats.samples, 32 * 32 * 32 - transparent);
    assert_eq!(stats.rays, 64 * 64);
}

#[test]
fn orders_and_early_termination() {
    let (volume, tf) = marschner_lobb(48, VoxelType::U8);
    let camera = orbit(volume.geometry(), 30.0, 20.0, Projection::Perspective, 64);
    let mut s = settings(Strategy::Splat);
    s.shading = Some(BlinnPhong::default());
    let front = render(&volume, &camera, &tf, &s).unwrap().0;
    s.order = Order::BackToFront;
    let back = render(&volume, &camera, &tf, &s).unwrap().0;
    let d = max_difference(&front, &back);
    assert!(d < 1e-5, "orders differ by {d}");
    // An opaque sphere: pixels stop, tiles stop, and the image keeps within the 1 % left out.
    let sphere = Phantom::Sphere.generate(32, VoxelType::F32).unwrap();
    let dense = constant_tf(0.6);
    let camera = orbit(sphere.geometry(), 30.0, 20.0, Projection::Orthographic, 64);
    let full = settings(Strategy::Splat);
    let (all, all_stats) = render(&sphere, &camera, &dense, &full).unwrap();
    let early = RenderSettings { early_ray_termination: 0.99, ..full };
    let (stopped, stopped_stats) = render(&sphere, &camera, &dense, &early).unwrap();
    assert_eq!(all_stats.terminated, 0);
    assert!(stopped_stats.terminated > 0);
    assert!(stopped_stats.samples < all_stats.samples);
    assert!(max_difference(&all, &stopped) <= 0.0101);
}

#[test]
fn thread_count_does_not_change_a_bit() {
    let (volume, tf) = marschner_lobb(48, VoxelType::U8);
    for projection in [Projection::Orthographic, Projection::Perspective] {
        let camera = orbit(volume.geometry(), 30.0, 20.0, projection, 64);
        let mut s = settings(Strategy::Splat);
        s.shading = Some(BlinnPhong::default());
        s.early_ray_termination = 0.95;
        let run =
            |threads: usize| with_threads(threads, || render(&volume, &camera, &tf, &s).unwrap());
        let (one, one_stats) = run(1);
        let (three, three_stats) = run(3);
        assert!(bits(&one) == bits(&three), "{projection:?}");
        assert_eq!(one_stats, three_stats);
    }
}

#[test]
fn unsupported_requests_are_refused() {
    let (volume, tf) = marschner_lobb(32, VoxelType::U8);
    let camera = orbit(volume.geometry(), 30.0, 20.0, Projection::Orthographic, 16);
    let base = settings(Strategy::Splat);
    let crop = Clip { crop: Some(CropBox { lo: [0.0; 3], hi: [20.0; 3] }), planes: vec![] };
    let plane =
        Clip { crop: None, planes: vec![Plane { point: DVec3::splat(16.0), normal: DVec3::X }] };
    let requests = [
        RenderSettings { mode: Mode::Mip, ..base.clone() },
        RenderSettings { mode: Mode::Average, ..base.clone() },
        RenderSettings { mode: Mode::Dvr(Classification::PreIntegrated), ..base.clone() },
        RenderSettings { clip: crop, ..base.clone() },
        RenderSettings { clip: plane, ..base.clone() },
        RenderSettings { filter: Filter::Nearest, ..base.clone() },
        RenderSettings { jitter: true, ..base.clone() },
    ];
    for s in requests {
        match render(&volume, &camera, &tf, &s) {
            Err(RenderError::Unsupported(refusal)) => {
                assert_eq!(refusal.strategy, StrategyKind::Splat, "{refusal}")
            }
            other => panic!("expected a refusal, got {:?}", other.map(|r| r.1)),
        }
    }
}
