//! The fourier strategy against closed forms and against ray casting: the projection-slice
//! theorem on a Gaussian blob (analytic line integrals), the trilinear field's line integrals
//! against a plain cell-by-cell quadrature, `average` images against the ray caster, thread
//! independence, reuse of one spectrum for many views, and the refusals.

use glam::{DVec3, Vec3};
use voxcast::camera::{AxisView, Camera, Orbit, Projection};
use voxcast::classify::TransferFunction;
use voxcast::phantom::Phantom;
use voxcast::render::fourier::{FourierOptions, FourierVolume, LineIntegrals, Reconstruction};
use voxcast::render::raycast::RaySpace;
use voxcast::render::{render, Clip, CropBox, Feature, Limitation, Mode, RenderError};
use voxcast::render::{RenderSettings, Strategy, StrategyKind};
use voxcast::sample::{Filter, Sampler, Trilinear, VoxelGrid};
use voxcast::shade::BlinnPhong;
use voxcast::{Geometry, Volume, VoxelData, VoxelType};
use voxcast_testkit::{bits, grey_max_difference, grey_rmse, psnr, with_threads};

fn average_settings(strategy: Strategy, step: f64) -> RenderSettings {
    RenderSettings { mode: Mode::Average, step, strategy, ..RenderSettings::default() }
}

/// A Gaussian blob of world standard deviation `sigma` centred at `centre` (world), sampled
/// at the voxel centres of `geometry`.
fn gaussian(geometry: Geometry, centre: DVec3, sigma: f64) -> Volume {
    let g = geometry.clone();
    Volume::from_fn(geometry, VoxelType::F32, move |i, j, k| {
        let p = g.world_from_voxel(DVec3::new(i as f64, j as f64, k as f64));
        (-(p - centre).length_squared() / (2.0 * sigma * sigma)).exp() as f32
    })
}

/// Relative RMS error of `got` against `want(x, y)` over the pixels that hit the bounds.
fn relative_rms(got: &LineIntegrals, want: impl Fn(usize, usize) -> f64) -> f64 {
    let (mut err, mut norm) = (0.0, 0.0);
    for y in 0..got.height {
        for x in 0..got.width {
            if let Some(l) = got.at(x, y) {
                let w = want(x, y);
                err += (l.integral - w).powi(2);
                norm += w * w;
            }
        }
    }
    (err / norm).sqrt()
}

/// The line integral of the trilinear field inside the bounds along pixel (x, y)'s ray: a
/// plain reference, two-point Gauss–Legendre on every cell crossing (exact for the cubic the
/// field is along a line inside a cell), with the library's trilinear sampler.
fn reference_line_integral(volume: &Volume, camera: &Camera, x: usize, y: usize) -> Option<f64> {
    let VoxelData::F32(v) = volume.data() else { panic!("f32 volumes only") };
    let g = volume.geometry();
    let sampler = Trilinear(VoxelGrid::new(v, g));
    let space = RaySpace::new(g, g.min_spacing(), &Clip::default());
    let ray = camera.ray(x, y);
    let (o, d) = space.to_voxel(&ray);
    let (t0, t1) = space.interval(o, d)?;
    let mut breaks = vec![t0, t1];
    for a in 0..3 {
        if d[a].abs() > 1e-12 {
            let (p0, p1) = (o[a] + t0 * d[a], o[a] + t1 * d[a]);
            let mut k = p0.min(p1).floor() + 1.0;
            while k < p0.max(p1) {
                breaks.push((k - o[a]) / d[a]);
                k += 1.0;
            }
        }
    }
    breaks.sort_by(f64::total_cmp);
    let g2 = 0.5 / 3f64.sqrt();
    let at = |t: f64| sampler.value((o + t * d).as_vec3()) as f64;
    Some(
        breaks
            .windows(2)
            .map(|w| {
                let (m, h) = (0.5 * (w[0] + w[1]), w[1] - w[0]);
                0.5 * h * (at(m - g2 * h) + at(m + g2 * h))
            })
            .sum(),
    )
}

fn oblique(geometry: &Geometry, size: usize) -> Camera {
    let orbit = Orbit { azimuth: 30.0, elevation: 20.0, ..Orbit::default() };
    Camera::orbit(geometry, &orbit, size, size).unwrap()
}

fn orbit(geometry: &Geometry, azimuth: f64, elevation: f64, size: usize) -> Camera {
    let orbit = Orbit { azimuth, elevation, ..Orbit::default() };
    Camera::orbit(geometry, &orbit, size, size).unwrap()
}

/// Test 1, the projection-slice theorem: a Gaussian blob (σ = 3.5 world units, well inside
/// the grid and far below its Nyquist rate, so its band-limited field is the Gaussian itself)
/// on an anisotropic, rotated grid has the line integral √(2π)·σ·e^{−d²/2σ²} at distance d from
/// its centre. Relative RMS error over the pixels that hit the bounds, band-limited
/// reconstruction, default options: measured 2.7e-5 (axis view) and 1.1e-5 (oblique);
/// tolerances 4e-5 and 2e-5.
#[test]
fn gaussian_line_integrals_follow_the_projection_slice_theorem() {
    let (c, s) = (20f64.to_radians().cos(), 20f64.to_radians().sin());
    let geometry = Geometry::with_spacing([48, 44, 52], [1.0, 1.2, 0.9])
        .unwrap()
        .with_origin([3.0, -2.0, 1.0])
        .unwrap()
        .with_direction([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        .unwrap();
    let centre = geometry.world_center() + DVec3::new(1.3, -0.7, 2.1);
    let sigma = 3.5;
    let blob = gaussian(geometry.clone(), centre, sigma);
    let fourier = FourierVolume::new(&blob).unwrap();
    let views = [
        ("z", Camera::axis_view(&geometry, AxisView::Z, None).unwrap(), 4e-5),
        ("oblique", oblique(&geometry, 64), 2e-5),
    ];
    for (name, camera, tolerance) in views {
        let (lines, stats) = fourier.line_integrals(&camera, Reconstruction::BandLimited).unwrap();
        assert_eq!(stats.rays, (camera.width() * camera.height()) as u64);
        assert!(stats.samples > 0);
        let error = relative_rms(&lines, |x, y| {
            let ray = camera.ray(x, y);
            let foot = ray.origin + (centre - ray.origin).dot(ray.dir) * ray.dir;
            let d2 = (foot - centre).length_squared();
            (2.0 * std::f64::consts::PI).sqrt() * sigma * (-d2 / (2.0 * sigma * sigma)).exp()
        });
        eprintln!("gaussian {name}: relative RMS {error:.2e}");
        assert!(error < tolerance, "{name}: relative RMS {error:.2e}");
    }
}

/// The trilinear field's line integrals inside the bounds against the plain cell-by-cell
/// quadrature, on Marschner–Lobb (non-zero up to the border, so the part of the tent beyond
/// the bounds must come off): an axis view with pixels on voxel centres and a stretched one
/// (the grid on the voxel planes, linear between them), an orbit about one axis (one image
/// axis on voxel planes), and an oblique orbit. Relative RMS error, measured 8.2e-5, 8.0e-5,
/// 5.6e-5 and 5.5e-5 (tolerances 1.2e-4, 1.2e-4, 8e-5, 8e-5).
#[test]
fn trilinear_line_integrals_match_cell_by_cell_quadrature() {
    let volume = Phantom::MarschnerLobb.generate(48, VoxelType::F32).unwrap();
    let g = volume.geometry();
    let fourier = FourierVolume::new(&volume).unwrap();
    let views = [
        ("z", Camera::axis_view(g, AxisView::Z, None).unwrap(), 1.2e-4),
        ("-x stretched", Camera::axis_view(g, AxisView::NegX, Some((80, 64))).unwrap(), 1.2e-4),
        ("azimuth 30", orbit(g, 30.0, 0.0, 72), 8e-5),
        ("oblique", oblique(g, 72), 8e-5),
    ];
    for (name, camera, tolerance) in views {
        let (lines, _) = fourier.line_integrals(&camera, Reconstruction::Trilinear).unwrap();
        let error = relative_rms(&lines, |x, y| {
            reference_line_integral(&volume, &camera, x, y).expect("hit where the reference hits")
        });
        eprintln!("trilinear {name}: relative RMS {error:.2e}");
        assert!(error < tolerance, "{name}: relative RMS {error:.2e}");
        // Hits and misses are the ray caster's.
        for y in 0..camera.height() {
            for x in 0..camera.width() {
                let reference = reference_line_integral(&volume, &camera, x, y);
                assert_eq!(lines.at(x, y).is_some(), reference.is_some(), "{name} ({x}, {y})");
            }
        }
    }
}

/// Test 2: `average` images against ray casting with a fine step (0.25 voxel, trilinear), on
/// Shepp–Logan and Marschner–Lobb 64³, for an axis view and an oblique orbit view. RMSE and
/// PSNR of the grey values in [0, 1]. Measured (RMSE, max): Shepp–Logan z 4.9e-4, 1.2e-3
/// (66 dB); oblique 1.6e-4, 1.6e-3 (76 dB); Marschner–Lobb z 3.4e-5, 1.2e-4 (89 dB);
/// oblique 9.4e-4, 1.0e-2 (60 dB). Tolerances (RMSE, max) a little above. Most of it is the ray
/// caster's Riemann sum (its mean of n samples over a chord of (n − 1)·Δs is off by O(Δs/L));
/// the line integrals themselves agree to 1e-4 (above).
#[test]
fn average_agrees_with_ray_casting() {
    let cases = [
        (Phantom::SheppLogan, [(7e-4, 1.6e-3), (2.5e-4, 2.5e-3)]),
        (Phantom::MarschnerLobb, [(5e-5, 2e-4), (1.3e-3, 1.4e-2)]),
    ];
    for (phantom, tolerances) in cases {
        let volume = phantom.generate(64, VoxelType::F32).unwrap();
        let range = volume.value_range();
        let tf = TransferFunction::grey_ramp(range.min, range.max);
        let g = volume.geometry();
        let views =
            [("z", Camera::axis_view(g, AxisView::Z, None).unwrap()), ("oblique", oblique(g, 96))];
        for ((view, camera), (max_rmse, max_abs)) in views.into_iter().zip(tolerances) {
            let (f, stats) =
                render(&volume, &camera, &tf, &average_settings(Strategy::Fourier, 0.5)).unwrap();
            let (r, _) =
                render(&volume, &camera, &tf, &average_settings(Strategy::default(), 0.25))
                    .unwrap();
            // Grey images (the TF is grey): the red channel over the whole image.
            let (e, m) = (grey_rmse(&f, &r), grey_max_difference(&f, &r));
            eprintln!("{phantom} {view}: RMSE {e:.2e} (PSNR {:.1} dB), max {m:.2e}", psnr(e));
            assert!(e < max_rmse && m < max_abs, "{phantom} {view}: RMSE {e:.2e}, max {m:.2e}");
            assert_eq!(stats.rays, (camera.width() * camera.height()) as u64);
        }
    }
}

/// Test 3: one thread and three give the same spectrum and the same image, bit for bit.
#[test]
fn same_image_for_one_and_three_threads() {
    let volume = Phantom::SheppLogan.generate(40, VoxelType::U8).unwrap();
    let tf = TransferFunction::grey_ramp(0.0, 255.0);
    let cameras = [oblique(volume.geometry(), 64), orbit(volume.geometry(), 0.0, 0.0, 48)];
    let frames = |threads: usize| {
        with_threads(threads, || {
            let fourier = FourierVolume::new(&volume).unwrap();
            let settings = average_settings(Strategy::Fourier, 0.5);
            cameras
                .iter()
                .map(|c| fourier.project(c, &tf, &settings).unwrap().0)
                .collect::<Vec<_>>()
        })
    };
    let (one, three) = (frames(1), frames(3));
    for (a, b) in one.iter().zip(&three) {
        assert!(bits(a) == bits(b));
    }
}

/// One spectrum serves many views: projecting from a kept [`FourierVolume`] gives what the
/// strategy's `render` gives; rays that miss the bounds show the background.
#[test]
fn one_spectrum_serves_many_views() {
    let volume = Phantom::Hydrogen.generate(32, VoxelType::F32).unwrap();
    let tf = TransferFunction::grey_ramp(0.0, 1.0);
    let background = voxcast::Background::Color(Vec3::new(0.2, 0.3, 0.4));
    let settings = RenderSettings { background, ..average_settings(Strategy::Fourier, 0.5) };
    let fourier = FourierVolume::new(&volume).unwrap();
    for azimuth in [10.0, 100.0, 250.0] {
        let o = Orbit { azimuth, elevation: -35.0, zoom: 0.8, ..Orbit::default() };
        let camera = Camera::orbit(volume.geometry(), &o, 40, 40).unwrap();
        let (kept, _) = fourier.project(&camera, &tf, &settings).unwrap();
        let (fresh, _) = render(&volume, &camera, &tf, &settings).unwrap();
        assert_eq!(kept.pixels(), fresh.pixels());
        let corner = kept.pixel(0, 0);
        assert_eq!(corner, Vec3::new(0.2, 0.3, 0.4).extend(1.0), "{corner}");
    }
}

/// Timings (run with `--ignored --nocapture`): the 3D FFT once, then views, next to ray
/// casting the same average.
#[test]
#[ignore]
fn timing() {
    let n: usize = std::env::var("FOURIER_N").ok().and_then(|s| s.parse().ok()).unwrap_or(256);
    let volume = Phantom::MarschnerLobb.generate(n, VoxelType::U8).unwrap();
    let tf = TransferFunction::grey_ramp(0.0, 255.0);
    let t = std::time::Instant::now();
    let fourier = FourierVolume::new(&volume).unwrap();
    println!(
        "{n}^3: FourierVolume::new {:?} (padded {:?}, {} MiB)",
        t.elapsed(),
        fourier.padded_dims(),
        fourier.spectrum_bytes() >> 20
    );
    let settings = average_settings(Strategy::Fourier, 0.5);
    for azimuth in [30.0, 75.0, 120.0] {
        let orbit = Orbit { azimuth, elevation: 20.0, ..Orbit::default() };
        let camera = Camera::orbit(volume.geometry(), &orbit, 512, 512).unwrap();
        let t = std::time::Instant::now();
        let (_, stats) = fourier.project(&camera, &tf, &settings).unwrap();
        let view = t.elapsed();
        let t = std::time::Instant::now();
        let (_, rstats) =
            render(&volume, &camera, &tf, &average_settings(Strategy::default(), 0.5)).unwrap();
        println!(
            "  azimuth {azimuth}: project {view:?} ({} slice samples), raycast {:?} ({} samples)",
            stats.samples,
            t.elapsed(),
            rstats.samples
        );
    }
}

#[test]
fn refusals() {
    let volume = Phantom::Sphere.generate(16, VoxelType::U8).unwrap();
    let tf = TransferFunction::grey_ramp(0.0, 255.0);
    let camera = oblique(volume.geometry(), 16);
    let fourier = average_settings(Strategy::Fourier, 0.5);
    let refused = |s: &RenderSettings, camera: &Camera| match render(&volume, camera, &tf, s) {
        Err(RenderError::Unsupported(u)) => {
            assert_eq!((u.strategy, u.with), (StrategyKind::Fourier, None), "{u}");
            u.option
        }
        other => panic!("expected Unsupported, got {other:?}"),
    };
    for mode in [Mode::default(), Mode::Mip, Mode::Minip, Mode::Lmip { threshold: 0.0 }] {
        let kind = mode.kind();
        let option = refused(&RenderSettings { mode, ..fourier.clone() }, &camera);
        assert_eq!(option, Feature::Mode(kind));
    }
    let perspective = Camera::orbit(
        volume.geometry(),
        &Orbit { projection: Projection::Perspective, ..Orbit::default() },
        16,
        16,
    )
    .unwrap();
    assert_eq!(refused(&fourier, &perspective), Feature::Perspective);
    let shaded = RenderSettings { shading: Some(BlinnPhong::default()), ..fourier.clone() };
    assert_eq!(refused(&shaded, &camera), Feature::Shading);
    let nearest = RenderSettings { filter: Filter::Nearest, ..fourier.clone() };
    assert_eq!(refused(&nearest, &camera), Feature::NearestFilter);
    let jittered = RenderSettings { jitter: true, ..fourier.clone() };
    assert_eq!(refused(&jittered, &camera), Feature::Jitter);
    let crop = CropBox { lo: [0.0; 3], hi: [8.0; 3] };
    let cropped = RenderSettings { clip: Clip { crop: Some(crop), planes: vec![] }, ..fourier };
    assert_eq!(refused(&cropped, &camera), Feature::Clipping);
    // The memory limit is checked before allocating.
    let tiny = FourierOptions { max_bytes: 1 << 16, ..FourierOptions::default() };
    match FourierVolume::with_options(&volume, &tiny) {
        Err(e @ RenderError::Limited { why: Limitation::TooMuchMemory { .. }, .. }) => {
            assert!(e.to_string().contains("MiB"), "{e}")
        }
        other => panic!("expected the memory limit, got {other:?}"),
    }
}
