//! Shear-warp (`--strategy shear-warp`) against its definitions and against ray casting:
//! the factorisation equals the camera's projection, the run-length encoding decodes back to
//! the classified volume, the intermediate image equals a plain reference composite, the
//! final image agrees with ray casting within the error of the two resamplings, any thread
//! count gives the same bits, and what is not supported is refused.

use glam::{DVec3, Vec3, Vec4};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use voxcast::camera::{AxisView, Camera, Orbit, Projection};
use voxcast::classify::lut::TransferLut;
use voxcast::classify::{
    ColorPoint, GradientOpacity, OpacityPoint, TransferFunction, TransferFunction2d, Widget,
};
use voxcast::composite::Background;
use voxcast::phantom::Phantom;
use voxcast::render::shear_warp::{normal, ClassifiedVolume, Factorization, NO_NORMAL};
use voxcast::render::{
    render, Classification, Clip, CropBox, Feature, Mode, ModeKind, Order, Plane, RenderError,
    RenderSettings, Strategy, StrategyKind, Unsupported,
};
use voxcast::sample::Filter;
use voxcast::shade::BlinnPhong;
use voxcast::{Geometry, Image, Volume, VoxelType};
use voxcast_testkit::{
    bits, marschner_lobb, max_difference, max_pixel_difference, psnr, rmse, with_threads,
};

/// A principal axis and whether rays run towards increasing index along it.
type Principal = (usize, bool);

fn orbit(azimuth: f64, elevation: f64) -> Orbit {
    Orbit { azimuth, elevation, ..Orbit::default() }
}

fn shear_warp(shading: Option<BlinnPhong>) -> RenderSettings {
    RenderSettings { strategy: Strategy::ShearWarp, shading, ..RenderSettings::default() }
}

/// A denser TF for the same phantom, so that rays terminate early.
fn dense_tf() -> TransferFunction {
    TransferFunction::new(
        vec![
            ColorPoint { value: 90.0, rgb: [0.2, 0.3, 0.9] },
            ColorPoint { value: 128.0, rgb: [1.0, 0.6, 0.2] },
            ColorPoint { value: 170.0, rgb: [1.0, 1.0, 1.0] },
        ],
        vec![
            OpacityPoint { value: 0.0, alpha: 0.0 },
            OpacityPoint { value: 90.0, alpha: 0.0 },
            OpacityPoint { value: 128.0, alpha: 0.7 },
            OpacityPoint { value: 255.0, alpha: 0.9 },
        ],
    )
    .unwrap()
}

/// The RMSE over the pixels whose 3 × 3 neighbourhood lies inside the footprint of
/// `reference` (opacity 1), the volume's outline left out.
fn rmse_inside(image: &Image, reference: &Image) -> f64 {
    let (w, h) = (reference.width(), reference.height());
    let (mut sum, mut count) = (0.0f64, 0usize);
    for y in 1..h.saturating_sub(1) {
        for x in 1..w.saturating_sub(1) {
            let inside =
                (y - 1..=y + 1).all(|v| (x - 1..=x + 1).all(|u| reference.pixel(u, v).w >= 0.999));
            if inside {
                let d = (image.pixel(x, y) - reference.pixel(x, y)).truncate();
                sum += d.length_squared() as f64;
                count += 1;
            }
        }
    }
    assert!(count > w * h / 4, "the footprint covers a quarter of the image");
    (sum / (3 * count) as f64).sqrt()
}

/// The ray caster at the shear-warp's sample distance (the same Δ between samples).
fn ray_cast_like(
    volume: &Volume,
    camera: &Camera,
    tf: &TransferFunction,
    settings: &RenderSettings,
) -> Image {
    let f = Factorization::new(volume.geometry(), camera).unwrap();
    let step = f.sample_distance() / volume.geometry().min_spacing();
    let s = RenderSettings { strategy: Strategy::default(), step, ..settings.clone() };
    render(volume, camera, tf, &s).unwrap().0
}

/// Test 1: the shear then the warp put every voxel centre where the camera projects it, for
/// views along each principal axis in both senses and oblique ones, on a plain grid and on
/// one with anisotropic spacing, an origin and a rotated direction.
#[test]
fn shear_then_warp_is_the_camera_projection() {
    let (s, c) = (0.6f64.sin(), 0.6f64.cos());
    let geometries = [
        Geometry::new([9, 7, 5]).unwrap(),
        Geometry::with_spacing([6, 8, 5], [1.0, 0.5, 2.0])
            .unwrap()
            .with_origin([3.0, -1.0, 2.0])
            .unwrap()
            .with_direction([[c, -s, 0.0], [s * 0.8, c * 0.8, 0.6], [-s * 0.6, -c * 0.6, 0.8]])
            .unwrap(),
    ];
    // (azimuth, elevation) and, for the plain grid, the principal axis and whether rays run
    // towards increasing index.
    let views: [(f64, f64, Option<Principal>); 12] = [
        (0.0, 0.0, Some((2, false))),
        (180.0, 0.0, Some((2, true))),
        (90.0, 0.0, Some((0, false))),
        (-90.0, 0.0, Some((0, true))),
        (0.0, 89.0, Some((1, false))),
        (0.0, -89.0, Some((1, true))),
        (30.0, 20.0, None),
        (-135.0, 40.0, None),
        (60.0, -70.0, None),
        (200.0, -30.0, None),
        (45.0, 35.264, None),
        (10.0, 5.0, None),
    ];
    let mut worst = 0.0f64;
    for (g, geometry) in geometries.iter().enumerate() {
        let [nx, ny, nz] = geometry.dims();
        for &(az, el, expect) in &views {
            let camera = Camera::orbit(geometry, &orbit(az, el), 40, 30).unwrap();
            let f = Factorization::new(geometry, &camera).unwrap();
            if let (0, Some((axis, increasing))) = (g, expect) {
                assert_eq!(f.principal_axis(), axis, "az {az} el {el}");
                let first = f.slices_front_to_back().next().unwrap();
                let n = geometry.dims()[axis];
                assert_eq!(first, if increasing { 0 } else { n - 1 }, "az {az} el {el}");
            }
            assert!(f.shear().iter().all(|s| s.abs() <= 1.0 + 1e-12));
            let projector = camera.projector();
            let [w, h] = f.intermediate_size();
            let [a, b, c] = f.axes();
            for k in 0..nz {
                for j in 0..ny {
                    for i in 0..nx {
                        let p = DVec3::new(i as f64, j as f64, k as f64);
                        let uv = f.intermediate_from_voxel(p);
                        // The shear is a translation per slice.
                        let t = f.translation(p[c] as usize);
                        assert!(
                            (uv.x - p[a] - t[0]).abs() < 1e-9 && (uv.y - p[b] - t[1]).abs() < 1e-9
                        );
                        assert!(uv.x > -1e-9 && uv.x < (w - 1) as f64 + 1e-9, "u {uv}");
                        assert!(uv.y > -1e-9 && uv.y < (h - 1) as f64 + 1e-9, "v {uv}");
                        let xy = f.image_from_intermediate(uv);
                        let q = projector.project(geometry.world_from_voxel(p)).unwrap();
                        let e = (xy.x - q.x).abs().max((xy.y - q.y).abs());
                        worst = worst.max(e);
                        assert!(e < 1e-9, "geometry {g} az {az} el {el} voxel {p}: {xy} vs {q}");
                        let back = f.intermediate_from_image(xy);
                        assert!((back - uv).length() < 1e-9);
                    }
                }
            }
            // Consecutive slices along one ray are sample_distance apart (world).
            let mut step = DVec3::ZERO;
            (step[a], step[b], step[c]) = (-f.shear()[0], -f.shear()[1], 1.0);
            let p = DVec3::new(1.0, 2.0, 1.0);
            let q0 = projector.project(geometry.world_from_voxel(p)).unwrap();
            let q1 = projector.project(geometry.world_from_voxel(p + step)).unwrap();
            assert!((q0.x - q1.x).abs() < 1e-9 && (q0.y - q1.y).abs() < 1e-9);
            assert!(((q1.z - q0.z).abs() - f.sample_distance()).abs() < 1e-9);
        }
    }
    eprintln!("factorisation: worst disagreement {worst:e} pixels");
}

/// Test 3: every axis's runs decode to the classified volume: exactly the voxels the TF
/// gives zero opacity are left out, the stored ones keep their value, a normal within half a
/// degree of the central-difference gradient and the gradient-opacity factor.
#[test]
fn runs_decode_to_the_classified_volume() {
    let (volume, tf) = marschner_lobb(32, VoxelType::U8);
    let go = GradientOpacity::new(vec![(0.0, 0.0), (40.0, 1.0)]).unwrap();
    let range = volume.value_range();
    let [nx, ny, nz] = volume.dims();
    let settings = shear_warp(Some(BlinnPhong::default()));
    for tf in [tf.clone(), tf.with_gradient_opacity(go)] {
        let classified = ClassifiedVolume::classify(&volume, &tf, &settings).unwrap();
        let lut = TransferLut::for_range(&tf, range.min, range.max, VoxelType::U8, 1.0);
        let mut first: Option<Vec<_>> = None;
        for axis in 0..3 {
            assert!(!classified.is_encoded(axis), "encodings are built lazily");
            let encoding = classified.encoding(axis);
            assert!(classified.is_encoded(axis));
            let [na, nb, nc] = encoding.permuted_dims();
            for k in 0..nc {
                for j in 0..nb {
                    let line = encoding.scanline(j, k);
                    assert_eq!(line.runs.iter().map(|&r| r as usize).sum::<usize>(), na);
                    assert!(
                        line.runs.iter().skip(1).all(|&r| r > 0),
                        "only the first run may be empty"
                    );
                }
            }
            let decoded = encoding.decode();
            let mut visible = 0;
            for k in 0..nz {
                for j in 0..ny {
                    for i in 0..nx {
                        let value = volume.value(i, j, k);
                        let g = gradient(&volume, [i, j, k]);
                        let factor =
                            tf.gradient_opacity().map_or(1.0, |go| go.factor_at(g.length() as f64));
                        let q = (factor * 65535.0).round() as u16;
                        let expect = lut.lookup(value).w > 0.0 && q > 0;
                        let got = decoded[i + nx * (j + ny * k)];
                        assert_eq!(got.is_some(), expect, "axis {axis} voxel ({i}, {j}, {k})");
                        let Some(v) = got else { continue };
                        visible += 1;
                        assert_eq!(v.value, value);
                        assert_eq!(
                            v.opacity_factor,
                            if tf.gradient_opacity().is_some() { q } else { u16::MAX }
                        );
                        if g.length() > 1e-3 {
                            let n = normal::decode(v.normal).unwrap();
                            let angle = n.dot(g.normalize()).abs().min(1.0).acos().to_degrees();
                            assert!(angle < 0.5, "voxel ({i}, {j}, {k}): normal off by {angle}°");
                        } else {
                            assert_eq!(v.normal, NO_NORMAL);
                        }
                    }
                }
            }
            assert_eq!(encoding.stored_voxels(), visible);
            assert!(visible > 0 && visible < nx * ny * nz, "the TF leaves some voxels out");
            match &first {
                None => first = Some(decoded),
                Some(d) => assert_eq!(d, &decoded, "axis {axis} decodes like axis 0"),
            }
        }
    }
}

/// The central-difference gradient at a voxel centre (unit spacing, identity direction).
fn gradient(volume: &Volume, p: [usize; 3]) -> Vec3 {
    let dims = volume.dims();
    let mut g = [0.0f32; 3];
    for (a, out) in g.iter_mut().enumerate() {
        let (lo, hi) = (p[a].saturating_sub(1), (p[a] + 1).min(dims[a] - 1));
        let (mut pa, mut pb) = (p, p);
        (pa[a], pb[a]) = (lo, hi);
        *out = (volume.value(pb[0], pb[1], pb[2]) - volume.value(pa[0], pa[1], pa[2]))
            / (hi - lo) as f32;
    }
    Vec3::from(g)
}

/// A plain reference for the intermediate image: for every pixel, every slice front to
/// back, the four voxels classified from the TF (colour, corrected opacity, shading by the
/// stored normal) and interpolated, composited with early termination. No runs, no skips.
fn reference_intermediate(
    volume: &Volume,
    tf: &TransferFunction,
    classified: &ClassifiedVolume<'_>,
    f: &Factorization,
    settings: &RenderSettings,
) -> Vec<Vec4> {
    let range = volume.value_range();
    let lut = TransferLut::for_range(tf, range.min, range.max, VoxelType::U8, f.sample_distance());
    let [a, b, c] = f.axes();
    let [na, nb, _] = f.permuted_dims();
    let decoded = classified.encoding(c).decode();
    let dims = volume.dims();
    let light = (-f.direction()).as_vec3();
    let voxel = |i: i64, j: i64, k: usize| -> Vec4 {
        if !(0..na as i64).contains(&i) || !(0..nb as i64).contains(&j) {
            return Vec4::ZERO;
        }
        let mut p = [0usize; 3];
        (p[a], p[b], p[c]) = (i as usize, j as usize, k);
        let Some(v) = decoded[p[0] + dims[0] * (p[1] + dims[1] * p[2])] else {
            return Vec4::ZERO;
        };
        let e = lut.lookup(volume.value(p[0], p[1], p[2]));
        let alpha = match tf.gradient_opacity() {
            Some(_) => e.w * (v.opacity_factor as f32 / 65535.0),
            None => e.w,
        };
        let mut rgb = e.truncate();
        if let (Some(s), Some(n)) = (&settings.shading, normal::decode(v.normal)) {
            rgb = s.shade(rgb, n, light);
        }
        (rgb * alpha).extend(alpha)
    };
    let [w, h] = f.intermediate_size();
    let mut out = vec![Vec4::ZERO; w * h];
    for v in 0..h {
        for u in 0..w {
            let mut acc = Vec4::ZERO;
            for k in f.slices_front_to_back() {
                let t = f.translation(k);
                let (x, y) = (u as f64 - t[0], v as f64 - t[1]);
                let inside = |z: f64, n: usize| z > -1e-9 && z < (n - 1) as f64 + 1e-9;
                if !inside(x, na) || !inside(y, nb) {
                    continue;
                }
                let (i0, j0) = (x.floor(), y.floor());
                let (fx, fy) = ((x - i0) as f32, (y - j0) as f32);
                let (i0, j0) = (i0 as i64, j0 as i64);
                let s = (1.0 - fy) * ((1.0 - fx) * voxel(i0, j0, k) + fx * voxel(i0 + 1, j0, k))
                    + fy * ((1.0 - fx) * voxel(i0, j0 + 1, k) + fx * voxel(i0 + 1, j0 + 1, k));
                acc += (1.0 - acc.w) * s;
                if acc.w >= settings.early_ray_termination {
                    break;
                }
            }
            out[v * w + u] = acc;
        }
    }
    out
}

/// The compositing loop (runs, opaque-pixel skip, the reuse of voxel columns) gives the
/// plain reference's intermediate image, shaded or not, with gradient opacity, with early
/// termination, for views along each principal axis. Measured: at most 2.4e-7; tolerance 1e-6.
#[test]
fn intermediate_image_equals_the_plain_reference() {
    let (volume, _) = marschner_lobb(32, VoxelType::U8);
    let go = GradientOpacity::new(vec![(0.0, 0.2), (30.0, 1.0)]).unwrap();
    let mut worst = 0.0f32;
    let cases = [
        (dense_tf(), None),
        (dense_tf(), Some(BlinnPhong::default())),
        (dense_tf().with_gradient_opacity(go), Some(BlinnPhong::default())),
    ];
    for (tf, shading) in cases {
        let settings = RenderSettings { early_ray_termination: 0.95, ..shear_warp(shading) };
        let classified = ClassifiedVolume::classify(&volume, &tf, &settings).unwrap();
        for (az, el) in [(30.0, 20.0), (100.0, -30.0), (-20.0, 70.0), (180.0, 0.0)] {
            let camera = Camera::orbit(volume.geometry(), &orbit(az, el), 64, 64).unwrap();
            let (f, image, stats) = classified.intermediate(&camera, &settings).unwrap();
            assert_eq!(
                (image.width, image.height),
                (f.intermediate_size()[0], f.intermediate_size()[1])
            );
            let reference = reference_intermediate(&volume, &tf, &classified, &f, &settings);
            let e = max_pixel_difference(&image.pixels, &reference);
            worst = worst.max(e);
            assert!(e < 1e-6, "az {az} el {el} shading {}: {e}", shading.is_some());
            assert!(stats.terminated > 0, "the TF is dense enough to stop rays");
            assert!(stats.skipped > 0 && stats.samples > 0);
            assert_eq!(stats.rays, (image.width * image.height) as u64);
        }
    }
    eprintln!("intermediate vs reference: worst {worst:e}");
}

/// An opaque TF: each pixel takes exactly one sample and terminates (the opaque-pixel skip
/// leaves it alone afterwards); a transparent TF takes none and shows the background.
#[test]
fn opaque_pixels_take_one_sample_and_transparent_voxels_none() {
    let (volume, _) = marschner_lobb(32, VoxelType::U8);
    let camera = Camera::orbit(volume.geometry(), &orbit(30.0, 20.0), 64, 64).unwrap();
    let opaque = TransferFunction::grey_ramp(0.0, 255.0);
    let settings = shear_warp(None);
    let (_, stats) = render(&volume, &camera, &opaque, &settings).unwrap();
    assert_eq!(stats.samples, stats.terminated);
    assert!(stats.samples > 0 && stats.samples <= stats.rays);
    assert!(stats.skipped > 10 * stats.samples, "later slices skip the opaque pixels");
    let clear = TransferFunction::new(
        vec![ColorPoint { value: 0.0, rgb: [1.0; 3] }],
        vec![OpacityPoint { value: 0.0, alpha: 0.0 }],
    )
    .unwrap();
    let grey = Background::Color(Vec3::splat(0.25));
    let s = RenderSettings { background: grey, ..settings };
    let (image, stats) = render(&volume, &camera, &clear, &s).unwrap();
    assert_eq!(stats.samples, 0);
    assert!(stats.skipped > 0);
    assert!(image.pixels().iter().all(|p| *p == Vec4::new(0.25, 0.25, 0.25, 1.0)));
}

/// Test 2: against ray casting at the same sample distance (RMSE over RGB, tolerances a
/// little above the measured values given beside them): Marschner–Lobb 64³ with the example
/// TF, unshaded and shaded, where most of the difference is the two resamplings of a signal
/// near the grid's Nyquist limit; a smooth sphere with the nearest filter (classifying
/// before or after resampling agree, only the warp differs) and trilinear; the same voxels
/// on a grid with anisotropic spacing and a rotated direction, unshaded and shaded.
#[test]
fn agrees_with_ray_casting_within_the_resampling_error() {
    let (volume, tf) = marschner_lobb(64, VoxelType::U8);
    let mut report = Vec::new();
    // (shading, views, RMSE tolerance)
    // Measured RMSE: unshaded 0.0134 and 0.0155, shaded 0.0125 and 0.0117.
    for (shading, tolerance) in [(None, 0.018), (Some(BlinnPhong::default()), 0.015)] {
        for (az, el) in [(30.0, 20.0), (-110.0, 45.0)] {
            let camera = Camera::orbit(volume.geometry(), &orbit(az, el), 128, 128).unwrap();
            let settings = shear_warp(shading);
            let (sw, _) = render(&volume, &camera, &tf, &settings).unwrap();
            let rc = ray_cast_like(&volume, &camera, &tf, &settings);
            let e = rmse(&sw, &rc);
            report.push(format!(
                "ml64 shaded {} az {az} el {el}: rmse {e:.4} psnr {:.1}",
                shading.is_some(),
                psnr(e)
            ));
            assert!(e < tolerance, "{}", report.last().unwrap());
        }
    }
    // Gradient opacity: the factor taken at the voxels, the ray caster's at the samples
    // (measured 0.0072).
    let go = GradientOpacity::new(vec![(0.0, 0.0), (15.0, 1.0)]).unwrap();
    let with_go = tf.clone().with_gradient_opacity(go);
    let camera = Camera::orbit(volume.geometry(), &orbit(30.0, 20.0), 128, 128).unwrap();
    let settings = shear_warp(Some(BlinnPhong::default()));
    let (sw, _) = render(&volume, &camera, &with_go, &settings).unwrap();
    let e = rmse(&sw, &ray_cast_like(&volume, &camera, &with_go, &settings));
    report.push(format!("ml64 gradient opacity shaded: rmse {e:.4} psnr {:.1}", psnr(e)));
    assert!(e < 0.009, "{}", report.last().unwrap());
    let sphere = Phantom::Sphere.generate(48, VoxelType::U8).unwrap();
    let tf = TransferFunction::new(
        vec![
            ColorPoint { value: 0.0, rgb: [1.0, 0.8, 0.3] },
            ColorPoint { value: 255.0, rgb: [0.2, 0.4, 1.0] },
        ],
        vec![
            OpacityPoint { value: 0.0, alpha: 0.05 },
            OpacityPoint { value: 120.0, alpha: 0.02 },
            OpacityPoint { value: 150.0, alpha: 0.0 },
        ],
    )
    .unwrap();
    // The same voxels on a grid with anisotropic spacing and a rotated direction, shaded:
    // the factorisation, the sample distance in world units and the world normals.
    let (s, c) = (0.6f64.sin(), 0.6f64.cos());
    let tilted = Geometry::with_spacing([48; 3], [1.0, 0.8, 1.5])
        .unwrap()
        .with_direction([[c, -s, 0.0], [s * 0.8, c * 0.8, 0.6], [-s * 0.6, -c * 0.6, 0.8]])
        .unwrap();
    let tilted = Volume::new(tilted, sphere.data().clone()).unwrap();
    // Measured RMSE: 0.0015, 0.0006, 0.0005, 0.0003.
    let cases = [
        ("sphere48", &sphere, Filter::Nearest, None, 0.002),
        ("sphere48", &sphere, Filter::Trilinear, None, 0.001),
        ("tilted sphere48", &tilted, Filter::Trilinear, None, 0.001),
        ("tilted sphere48", &tilted, Filter::Trilinear, Some(BlinnPhong::default()), 0.001),
    ];
    for (name, volume, filter, shading, tolerance) in cases {
        let camera = Camera::orbit(volume.geometry(), &orbit(30.0, 20.0), 96, 96).unwrap();
        let settings = RenderSettings { filter, ..shear_warp(shading) };
        let (sw, _) = render(volume, &camera, &tf, &settings).unwrap();
        let rc = ray_cast_like(volume, &camera, &tf, &settings);
        let e = rmse(&sw, &rc);
        let shaded = shading.is_some();
        report.push(format!("{name} {filter:?} shaded {shaded}: rmse {e:.4} psnr {:.1}", psnr(e)));
        assert!(e < tolerance, "{}", report.last().unwrap());
    }
    eprintln!("{}", report.join("\n"));
}

/// Back to front visits the same samples in the other order: the same image as front to
/// back without early termination (to float rounding).
#[test]
fn back_to_front_equals_front_to_back() {
    let (volume, tf) = marschner_lobb(32, VoxelType::U8);
    let camera = Camera::orbit(volume.geometry(), &orbit(-60.0, 30.0), 64, 64).unwrap();
    let front =
        RenderSettings { early_ray_termination: 1.0, ..shear_warp(Some(BlinnPhong::default())) };
    let back = RenderSettings { order: Order::BackToFront, ..front.clone() };
    let (a, sa) = render(&volume, &camera, &tf, &front).unwrap();
    let (b, sb) = render(&volume, &camera, &tf, &back).unwrap();
    assert_eq!(sa.samples, sb.samples);
    let e = max_difference(&a, &b);
    assert!(e < 1e-5, "{e}");
}

/// Early ray termination is honoured: with it the frame takes fewer samples, and the image
/// changes by less than the opacity left (1 − threshold).
#[test]
fn early_ray_termination_is_honoured() {
    let (volume, _) = marschner_lobb(32, VoxelType::U8);
    let tf = dense_tf();
    let camera = Camera::orbit(volume.geometry(), &orbit(30.0, 20.0), 64, 64).unwrap();
    let on = RenderSettings { early_ray_termination: 0.95, ..shear_warp(None) };
    let off = RenderSettings { early_ray_termination: 1.0, ..on.clone() };
    let (a, sa) = render(&volume, &camera, &tf, &on).unwrap();
    let (b, sb) = render(&volume, &camera, &tf, &off).unwrap();
    assert!(sa.terminated > 0 && sb.terminated == 0);
    assert!(sa.samples < sb.samples, "{} vs {}", sa.samples, sb.samples);
    assert!(max_difference(&a, &b) <= 0.05 + 1e-6);
}

/// Crop box and clip planes keep the same part of the volume as ray casting does (measured
/// RMSE to ray casting 0.0103 and 0.0108; tolerance 0.013), and remove a visible part.
#[test]
fn crop_and_clip_planes_follow_the_ray_caster() {
    let (volume, tf) = marschner_lobb(48, VoxelType::U8);
    let camera = Camera::orbit(volume.geometry(), &orbit(30.0, 20.0), 96, 96).unwrap();
    let crop = Clip {
        crop: Some(CropBox { lo: [5.0, 0.0, 10.5], hi: [40.0, 30.0, 47.0] }),
        planes: vec![],
    };
    let plane = Clip {
        crop: None,
        planes: vec![Plane {
            point: DVec3::new(24.0, 20.0, 24.0),
            normal: DVec3::new(1.0, -0.5, 0.3),
        }],
    };
    let whole = render(&volume, &camera, &tf, &shear_warp(None)).unwrap().0;
    for (name, clip) in [("crop", crop), ("plane", plane)] {
        let settings = RenderSettings { clip, ..shear_warp(None) };
        let (sw, _) = render(&volume, &camera, &tf, &settings).unwrap();
        let rc = ray_cast_like(&volume, &camera, &tf, &settings);
        let e = rmse(&sw, &rc);
        let cut = rmse(&sw, &whole);
        eprintln!("{name}: rmse to ray casting {e:.4}, to the uncut image {cut:.4}");
        assert!(e < 0.013, "{name}: {e}");
        assert!(cut > 3.0 * e, "{name} removes part of the volume");
    }
}

/// Test 4: one thread and three give the same bits (and the same counts).
#[test]
fn thread_count_does_not_change_a_bit() {
    let (volume, _) = marschner_lobb(48, VoxelType::U8);
    let camera = Camera::orbit(volume.geometry(), &orbit(30.0, 20.0), 96, 96).unwrap();
    let settings =
        RenderSettings { early_ray_termination: 0.9, ..shear_warp(Some(BlinnPhong::default())) };
    let run = |threads: usize| {
        with_threads(threads, || render(&volume, &camera, &dense_tf(), &settings).unwrap())
    };
    let (one, s1) = run(1);
    let (three, s3) = run(3);
    assert_eq!(s1, s3);
    assert!(bits(&one) == bits(&three));
}

/// A classified volume renders many views; a shaded frame needs normals.
#[test]
fn one_classification_serves_many_views() {
    let (volume, tf) = marschner_lobb(32, VoxelType::U8);
    let unshaded = shear_warp(None);
    let classified = ClassifiedVolume::classify(&volume, &tf, &unshaded).unwrap();
    for az in [0.0, 45.0, 90.0, 135.0] {
        let camera = Camera::orbit(volume.geometry(), &orbit(az, 10.0), 48, 48).unwrap();
        let (image, _) = classified.render(&camera, &unshaded).unwrap();
        let settings = RenderSettings { strategy: Strategy::ShearWarp, ..unshaded.clone() };
        assert_eq!(image, render(&volume, &camera, &tf, &settings).unwrap().0);
    }
    let camera = Camera::orbit(volume.geometry(), &orbit(0.0, 0.0), 48, 48).unwrap();
    let err = classified.render(&camera, &shear_warp(Some(BlinnPhong::default()))).unwrap_err();
    assert_eq!(err, RenderError::ClassifiedWithoutNormals, "{err}");
    let mip = RenderSettings { mode: Mode::Mip, ..unshaded.clone() };
    let err = classified.render(&camera, &mip).unwrap_err();
    let wrong = RenderError::ClassifiedFor { classified: ModeKind::Dvr, requested: ModeKind::Mip };
    assert_eq!(err, wrong, "{err}");
    assert!(err.to_string().contains("classified for dvr"), "{err}");
    let cancel = AtomicBool::new(true);
    let err = classified.render_cancellable(&camera, &unshaded, Some(&cancel)).unwrap_err();
    assert_eq!(err, RenderError::Cancelled);
}

/// Test 5: what shear-warp does not do is refused, saying why.
#[test]
fn unsupported_requests_are_refused() {
    let (volume, tf) = marschner_lobb(32, VoxelType::U8);
    let g = volume.geometry();
    let ortho = Camera::orbit(g, &orbit(30.0, 20.0), 32, 32).unwrap();
    let perspective = Orbit { projection: Projection::Perspective, ..orbit(30.0, 20.0) };
    let perspective = Camera::orbit(g, &perspective, 32, 32).unwrap();
    let base = shear_warp(None);
    let refused = |camera: &Camera, settings: RenderSettings, option: Feature| match render(
        &volume, camera, &tf, &settings,
    ) {
        Err(RenderError::Unsupported(u)) => {
            assert_eq!(u, Unsupported { strategy: StrategyKind::ShearWarp, option, with: None })
        }
        other => panic!("expected a refusal of {option}, got {other:?}"),
    };
    refused(&perspective, base.clone(), Feature::Perspective);
    let minip = RenderSettings { mode: Mode::Minip, ..base.clone() };
    refused(&ortho, minip, Feature::Mode(ModeKind::Minip));
    let average = RenderSettings { mode: Mode::Average, ..base.clone() };
    refused(&ortho, average, Feature::Mode(ModeKind::Average));
    let pre = RenderSettings { mode: Mode::Dvr(Classification::PreIntegrated), ..base.clone() };
    refused(&ortho, pre, Feature::PreIntegration);
    refused(&ortho, RenderSettings { jitter: true, ..base.clone() }, Feature::Jitter);
    let widget = Widget::Rectangle {
        value: [0.0, 255.0],
        gradient: [0.0, 100.0],
        rgb: [1.0; 3],
        alpha: 0.1,
    };
    let tf2d = Arc::new(TransferFunction2d::new(vec![widget]).unwrap());
    let two_d = RenderSettings { mode: Mode::Dvr(Classification::TwoD(tf2d)), ..base };
    refused(&ortho, two_d, Feature::TransferFunction2d);
}

/// A volume of dims 20 × 14 × 9 with values that change from voxel to voxel.
fn uneven() -> Volume {
    let g = Geometry::new([20, 14, 9]).unwrap();
    Volume::from_fn(g, VoxelType::U8, |i, j, k| ((i * 37 + j * 11 + k * 53 + i * j) % 256) as f32)
}

/// Axis views put pixel centres on voxel centres and rays along a voxel axis: no shear, an
/// identity warp, one sample per voxel. DVR then equals the ray caster at step 1 (the same
/// voxel centres, classified alike), and MIP the maximum along the axis (docs/conventions.md,
/// "Axis views"), for every axis and sense; a MIP TF that hides the low values skips voxels
/// and still agrees. Measured: DVR within 1.2e-7 of ray casting, MIP exact; tolerance 1e-6.
#[test]
fn axis_views_are_exact() {
    let volume = uneven();
    let tf = dense_tf();
    let ramp = TransferFunction::grey_ramp(0.0, 255.0);
    let hiding = TransferFunction::new(
        vec![ColorPoint { value: 0.0, rgb: [0.0; 3] }, ColorPoint { value: 255.0, rgb: [1.0; 3] }],
        vec![
            OpacityPoint { value: 0.0, alpha: 0.0 },
            OpacityPoint { value: 200.0, alpha: 0.0 },
            OpacityPoint { value: 201.0, alpha: 1.0 },
        ],
    )
    .unwrap();
    let [nx, ny, nz] = volume.dims();
    let mut worst = 0.0f32;
    let views =
        [AxisView::X, AxisView::Y, AxisView::Z, AxisView::NegX, AxisView::NegY, AxisView::NegZ];
    for view in views {
        let camera = Camera::axis_view(volume.geometry(), view, None).unwrap();
        let dvr = RenderSettings { early_ray_termination: 1.0, ..shear_warp(None) };
        let (sw, _) = render(&volume, &camera, &tf, &dvr).unwrap();
        let rc = RenderSettings { strategy: Strategy::default(), step: 1.0, ..dvr.clone() };
        let (rc, _) = render(&volume, &camera, &tf, &rc).unwrap();
        let e = max_difference(&sw, &rc);
        worst = worst.max(e);
        assert!(e < 1e-6, "{view:?} dvr: {e}");
        let mip = RenderSettings { mode: Mode::Mip, ..shear_warp(None) };
        let (image, _) = render(&volume, &camera, &ramp, &mip).unwrap();
        let (hidden, stats) = render(&volume, &camera, &hiding, &mip).unwrap();
        assert!(stats.skipped > 0, "{view:?}: the low values are skipped");
        let (axis, _) = view.axis();
        let (cols, rows) = view.image_axes();
        let n = [nx, ny, nz];
        for y in 0..n[rows] {
            for x in 0..n[cols] {
                let mut max = 0.0f32;
                for t in 0..n[axis] {
                    let mut p = [0usize; 3];
                    (p[cols], p[rows], p[axis]) = (x, y, t);
                    max = max.max(volume.value(p[0], p[1], p[2]));
                }
                let got = image.pixel(x, y);
                assert!((got.x - max / 255.0).abs() < 1e-6, "{view:?} ({x}, {y}): {got}");
                // Hidden below 201: the background where the maximum is lower.
                let want = if max > 200.0 { max / 255.0 } else { 0.0 };
                assert!((hidden.pixel(x, y).x - want).abs() < 1e-6, "{view:?} ({x}, {y})");
            }
        }
    }
    eprintln!("axis views: dvr within {worst:e} of ray casting");
}

/// MIP on an oblique view against the ray caster's (step 0.25, so that its maximum is close
/// to the continuous one; shear-warp's samples lie on the slices). With an opaque grey ramp
/// the volume's outline is a hard edge in the ray-cast image and a bilinear ramp in the
/// warped one: those silhouette pixels (any of the 3 × 3 around them outside the ray-cast
/// footprint) differ by up to 0.6 and are left out. Measured over the rest on
/// Marschner–Lobb 64³: RMSE 0.0163, where ray casting itself at shear-warp's sample density
/// (step 1) is 0.0122 off; tolerance 1.5 × that and 0.02. The runs of a MIP encoding keep
/// exactly the voxels within one voxel of a value the TF can show.
#[test]
fn mip_agrees_with_ray_casting() {
    let (volume, _) = marschner_lobb(64, VoxelType::U8);
    let ramp = TransferFunction::grey_ramp(0.0, 255.0);
    let camera = Camera::orbit(volume.geometry(), &orbit(30.0, 20.0), 128, 128).unwrap();
    let background = Background::Transparent;
    let mip = RenderSettings { mode: Mode::Mip, background, ..shear_warp(None) };
    let (sw, _) = render(&volume, &camera, &ramp, &mip).unwrap();
    let fine = RenderSettings { strategy: Strategy::default(), step: 0.25, ..mip.clone() };
    let (rc, _) = render(&volume, &camera, &ramp, &fine).unwrap();
    let all = rmse(&sw, &rc);
    let e = rmse_inside(&sw, &rc);
    eprintln!("mip: rmse {e:.4} psnr {:.1} inside the outline, {all:.4} over all", psnr(e));
    // The ray caster's own error at shear-warp's sample density (one per slice).
    let coarse = RenderSettings { step: 1.0, ..fine };
    let (coarse, _) = render(&volume, &camera, &ramp, &coarse).unwrap();
    let floor = rmse_inside(&coarse, &rc);
    eprintln!("mip: ray casting at step 1: rmse {floor:.4}");
    assert!(e < 1.5 * floor && e < 0.02, "{e} against {floor}");
    // The encoding: a voxel is kept when a voxel of its 3 × 3 slice neighbourhood exceeds
    // 199.999 (the TF below shows 200 and less as nothing).
    let (small, _) = marschner_lobb(24, VoxelType::U8);
    let hiding = TransferFunction::new(
        vec![ColorPoint { value: 0.0, rgb: [1.0; 3] }],
        vec![OpacityPoint { value: 200.0, alpha: 0.0 }, OpacityPoint { value: 201.0, alpha: 1.0 }],
    )
    .unwrap();
    let classified = ClassifiedVolume::classify(&small, &hiding, &mip).unwrap();
    let n = small.dims();
    for axis in 0..3 {
        let decoded = classified.encoding(axis).decode();
        let (a, b) = match axis {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        for k in 0..n[2] {
            for j in 0..n[1] {
                for i in 0..n[0] {
                    let p = [i as i64, j as i64, k as i64];
                    let mut near = false;
                    for (da, db) in (-1..=1).flat_map(|x| (-1..=1).map(move |y| (x, y))) {
                        let mut q = p;
                        (q[a], q[b]) = (p[a] + da, p[b] + db);
                        if (0..3).all(|d| (0..n[d] as i64).contains(&q[d])) {
                            let v = small.value(q[0] as usize, q[1] as usize, q[2] as usize);
                            near |= v >= 200.0;
                        }
                    }
                    let stored = decoded[i + n[0] * (j + n[1] * k)];
                    assert_eq!(stored.is_some(), near, "axis {axis} ({i}, {j}, {k})");
                    if let Some(v) = stored {
                        assert_eq!(v.value, small.value(i, j, k));
                    }
                }
            }
        }
    }
}
