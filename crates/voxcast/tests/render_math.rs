//! The renderer against closed-form answers: Beer–Lambert, axis-view projections, the
//! column composite, both compositing orders, convergence and thread independence.

use glam::Vec4;
use voxcast::camera::{AxisView, Camera, Orbit};
use voxcast::classify::{ColorPoint, OpacityPoint, TransferFunction};
use voxcast::composite::Background;
use voxcast::phantom::Phantom;
use voxcast::render::{render, Mode, Order, RenderSettings};
use voxcast::shade::BlinnPhong;
use voxcast::{Geometry, Image, Volume, VoxelData, VoxelType};

use voxcast_testkit::{bits, max_difference, with_threads};

/// A deterministic pseudo-random u8 volume that contains 0 and 255.
fn random_u8(dims: [usize; 3], seed: u64) -> Volume {
    let mut state = seed;
    let n = dims[0] * dims[1] * dims[2];
    let mut v: Vec<u8> = (0..n)
        .map(|_| {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 56) as u8
        })
        .collect();
    v[0] = 0;
    v[n - 1] = 255;
    Volume::new(Geometry::new(dims).unwrap(), VoxelData::U8(v.into())).unwrap()
}

fn settings(mode: Mode, step: f64) -> RenderSettings {
    RenderSettings { mode, step, early_ray_termination: 1.0, ..RenderSettings::default() }
}

fn ramp_tf() -> TransferFunction {
    TransferFunction::new(
        vec![
            ColorPoint { value: 0.0, rgb: [0.0, 0.2, 1.0] },
            ColorPoint { value: 128.0, rgb: [1.0, 0.5, 0.0] },
            ColorPoint { value: 255.0, rgb: [1.0, 1.0, 1.0] },
        ],
        vec![
            OpacityPoint { value: 0.0, alpha: 0.0 },
            OpacityPoint { value: 60.0, alpha: 0.05 },
            OpacityPoint { value: 255.0, alpha: 0.6 },
        ],
    )
    .unwrap()
}

fn to_u8(c: f32) -> u8 {
    (c.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// Beer–Lambert on a homogeneous slab: C·(1 − (1 − α)^(n·Δs)) exactly as the samples are
/// counted (docs/conventions.md, "Sampling"), and the error to C·(1 − e^(−κL)) falls with the
/// step.
#[test]
fn homogeneous_slab_follows_beer_lambert() {
    let (alpha, color) = (0.2f32, [1.0f32, 0.5, 0.25]);
    let length = 10.0; // nz − 1 voxels of unit spacing
    let volume =
        Volume::new(Geometry::new([3, 3, 11]).unwrap(), VoxelData::F32(vec![7.0; 99].into()))
            .unwrap();
    let tf = TransferFunction::new(
        vec![ColorPoint { value: 0.0, rgb: color }],
        vec![OpacityPoint { value: 0.0, alpha }],
    )
    .unwrap();
    let camera = Camera::axis_view(volume.geometry(), AxisView::Z, None).unwrap();
    let kappa = -(1.0 - alpha as f64).ln();
    let mut last_error = f64::INFINITY;
    for step in [1.0, 0.5, 0.25, 0.1] {
        let (image, stats) =
            render(&volume, &camera, &tf, &settings(Mode::default(), step)).unwrap();
        let n = (length / step + 1e-9).floor() + 1.0;
        assert_eq!(stats.samples, 9 * n as u64, "samples at step {step}");
        let expected = 1.0 - (1.0 - alpha as f64).powf(n * step);
        let pixel = image.pixel(1, 1);
        for c in 0..3 {
            let want = color[c] as f64 * expected;
            assert!(
                (pixel[c] as f64 - want).abs() < 1e-4,
                "step {step} channel {c}: {} vs {want}",
                pixel[c]
            );
        }
        let continuous = color[0] as f64 * (1.0 - (-kappa * length).exp());
        let error = (pixel[0] as f64 - continuous).abs();
        assert!(error < last_error, "error {error} at step {step} did not fall below {last_error}");
        last_error = error;
    }
}

/// `--view z --mode mip` is the column maximum over z (numpy's `vol.max(axis=0)`) exactly, and
/// the other axis views reduce their own axes with the pixel layout of docs/conventions.md,
/// "Axis views".
#[test]
fn axis_view_mip_is_the_column_maximum() {
    let volume = random_u8([7, 5, 9], 3);
    let [nx, ny, nz] = volume.dims();
    let tf = TransferFunction::grey_ramp(0.0, 255.0);
    for view in [AxisView::Z, AxisView::NegZ, AxisView::Y, AxisView::X, AxisView::NegX] {
        let camera = Camera::axis_view(volume.geometry(), view, None).unwrap();
        let (image, _) = render(&volume, &camera, &tf, &settings(Mode::Mip, 1.0)).unwrap();
        let (axis, _) = view.axis();
        let (w, h) = match axis {
            0 => (ny, nz),
            1 => (nx, nz),
            _ => (nx, ny),
        };
        assert_eq!((image.width(), image.height()), (w, h));
        for row in 0..h {
            for col in 0..w {
                let column = (0..[nx, ny, nz][axis]).map(|t| match axis {
                    0 => volume.value(t, col, row),
                    1 => volume.value(col, t, row),
                    _ => volume.value(col, row, t),
                });
                let max = column.fold(f32::MIN, f32::max) as u8;
                let got = to_u8(image.pixel(col, row).x);
                assert_eq!(got, max, "{view:?} pixel ({col}, {row})");
            }
        }
    }
}

/// MinIP and average along z: the column minimum and mean.
#[test]
fn axis_view_minip_and_average() {
    let volume = random_u8([6, 4, 8], 11);
    let [nx, ny, nz] = volume.dims();
    let tf = TransferFunction::grey_ramp(0.0, 255.0);
    let camera = Camera::axis_view(volume.geometry(), AxisView::Z, None).unwrap();
    let (min_img, _) = render(&volume, &camera, &tf, &settings(Mode::Minip, 1.0)).unwrap();
    let (avg_img, _) = render(&volume, &camera, &tf, &settings(Mode::Average, 1.0)).unwrap();
    for j in 0..ny {
        for i in 0..nx {
            let column: Vec<f32> = (0..nz).map(|k| volume.value(i, j, k)).collect();
            let min = column.iter().copied().fold(f32::MAX, f32::min);
            let mean = column.iter().map(|v| *v as f64).sum::<f64>() / nz as f64;
            assert_eq!(to_u8(min_img.pixel(i, j).x), min as u8);
            assert!((avg_img.pixel(i, j).x as f64 - mean / 255.0).abs() < 1e-5);
        }
    }
}

/// The closed-form column composite Σ αᵢCᵢ Πⱼ<ᵢ(1 − αⱼ), computed here from the TF itself.
fn column_composite(volume: &Volume, tf: &TransferFunction, i: usize, j: usize) -> Vec4 {
    let mut sum = [0.0f64; 3];
    let mut transmittance = 1.0f64;
    for k in 0..volume.dims()[2] {
        let v = volume.value(i, j, k) as f64;
        let a = tf.opacity_at(v) as f64;
        let c = tf.color_at(v);
        for ch in 0..3 {
            sum[ch] += a * c[ch] as f64 * transmittance;
        }
        transmittance *= 1.0 - a;
    }
    Vec4::new(sum[0] as f32, sum[1] as f32, sum[2] as f32, (1.0 - transmittance) as f32)
}

#[test]
fn axis_view_dvr_is_the_closed_form_column_sum() {
    let volume = random_u8([6, 5, 12], 7);
    let tf = ramp_tf();
    let camera = Camera::axis_view(volume.geometry(), AxisView::Z, None).unwrap();
    let mut s = settings(Mode::default(), 1.0);
    s.background = Background::Transparent;
    for order in [Order::FrontToBack, Order::BackToFront] {
        s.order = order;
        let (image, _) = render(&volume, &camera, &tf, &s).unwrap();
        for j in 0..5 {
            for i in 0..6 {
                let want = column_composite(&volume, &tf, i, j);
                let p = image.pixel(i, j);
                // The image is straight alpha: compare associated colour.
                let got = (p.truncate() * p.w).extend(p.w);
                assert!(
                    (got - want).abs().max_element() < 1e-5,
                    "{order:?} ({i},{j}): {got} vs {want}"
                );
            }
        }
    }
}

fn mean_difference(a: &Image, b: &Image) -> f64 {
    let total: f64 = a
        .pixels()
        .iter()
        .zip(b.pixels())
        .map(|(p, q)| (*p - *q).truncate().abs().element_sum() as f64)
        .sum();
    total / (3 * a.pixels().len()) as f64
}

fn orbit_scene() -> (Volume, Camera, TransferFunction) {
    let volume = Phantom::MarschnerLobb.generate(40, VoxelType::F32).unwrap();
    let orbit = Orbit { azimuth: 30.0, elevation: 20.0, ..Orbit::default() };
    let camera = Camera::orbit(volume.geometry(), &orbit, 64, 64).unwrap();
    let tf = TransferFunction::new(
        vec![
            ColorPoint { value: 0.0, rgb: [0.2, 0.3, 0.9] },
            ColorPoint { value: 0.5, rgb: [1.0, 0.6, 0.2] },
            ColorPoint { value: 1.0, rgb: [1.0, 1.0, 1.0] },
        ],
        vec![
            OpacityPoint { value: 0.3, alpha: 0.0 },
            OpacityPoint { value: 0.5, alpha: 0.15 },
            OpacityPoint { value: 0.7, alpha: 0.0 },
        ],
    )
    .unwrap();
    (volume, camera, tf)
}

/// Front to back and back to front give the same image (exactly enough for 16-bit output).
#[test]
fn both_orders_give_the_same_image() {
    let (volume, camera, tf) = orbit_scene();
    let mut s = settings(Mode::default(), 0.5);
    s.shading = Some(BlinnPhong::default());
    let (front, _) = render(&volume, &camera, &tf, &s).unwrap();
    s.order = Order::BackToFront;
    let (back, _) = render(&volume, &camera, &tf, &s).unwrap();
    assert!(max_difference(&front, &back) < 1e-5);
    // With early ray termination at 0.99 the difference stays within the 1 % left behind.
    s.order = Order::FrontToBack;
    s.early_ray_termination = 0.99;
    let (early, stats_early) = render(&volume, &camera, &tf, &s).unwrap();
    assert!(max_difference(&early, &back) <= 0.0101);
    let (_, stats_full) = render(&volume, &camera, &tf, &settings(Mode::default(), 0.5)).unwrap();
    assert!(stats_early.samples <= stats_full.samples);
}

/// As the step halves, the change to the next finer image shrinks monotonically.
#[test]
fn images_converge_as_the_step_shrinks() {
    let (volume, camera, tf) = orbit_scene();
    let images: Vec<Image> = [2.0, 1.0, 0.5, 0.25, 0.125]
        .iter()
        .map(|step| render(&volume, &camera, &tf, &settings(Mode::default(), *step)).unwrap().0)
        .collect();
    let diffs: Vec<f64> = images.windows(2).map(|w| mean_difference(&w[0], &w[1])).collect();
    for pair in diffs.windows(2) {
        assert!(pair[1] < pair[0], "differences do not shrink: {diffs:?}");
    }
}

/// One thread and many give bitwise-identical images.
#[test]
fn thread_count_does_not_change_a_bit() {
    let (volume, camera, tf) = orbit_scene();
    let mut s = settings(Mode::default(), 0.5);
    s.shading = Some(BlinnPhong::default());
    let run =
        |threads: usize| with_threads(threads, || render(&volume, &camera, &tf, &s).unwrap().0);
    let one = run(1);
    for threads in [2, 3, 8] {
        let many = run(threads);
        assert!(bits(&one) == bits(&many), "{threads} threads differ from one");
    }
}

/// Where the gradient vanishes there is no shading: a constant volume looks the same shaded
/// and unshaded.
#[test]
fn no_shading_where_the_gradient_vanishes() {
    let volume =
        Volume::new(Geometry::new([4, 4, 4]).unwrap(), VoxelData::U8(vec![200; 64].into()))
            .unwrap();
    let tf = ramp_tf();
    let camera = Camera::orbit(volume.geometry(), &Orbit::default(), 8, 8).unwrap();
    let plain = render(&volume, &camera, &tf, &settings(Mode::default(), 0.5)).unwrap().0;
    let mut s = settings(Mode::default(), 0.5);
    s.shading = Some(BlinnPhong::default());
    let shaded = render(&volume, &camera, &tf, &s).unwrap().0;
    assert_eq!(plain, shaded);
}

/// Shading darkens a sphere's silhouette relative to its centre (the normal turns away
/// from the headlight), and shading changes the image.
#[test]
fn shading_follows_the_gradient() {
    let volume = Phantom::Sphere.generate(33, VoxelType::F32).unwrap();
    // Opaque shell at radius 10.
    let tf = TransferFunction::new(
        vec![ColorPoint { value: 0.0, rgb: [1.0, 1.0, 1.0] }],
        vec![
            OpacityPoint { value: 9.0, alpha: 0.0 },
            OpacityPoint { value: 9.5, alpha: 1.0 },
            OpacityPoint { value: 10.0, alpha: 0.0 },
        ],
    )
    .unwrap();
    let camera = Camera::axis_view(volume.geometry(), AxisView::Z, None).unwrap();
    let mut s = settings(Mode::default(), 0.25);
    s.shading = Some(BlinnPhong { ambient: 0.1, diffuse: 0.9, specular: 0.0, shininess: 1.0 });
    let (image, _) = render(&volume, &camera, &tf, &s).unwrap();
    let centre = image.pixel(16, 16).x;
    let rim = image.pixel(16 + 9, 16).x;
    assert!(centre > 0.9, "centre {centre}");
    assert!(rim < 0.75 * centre, "rim {rim} vs centre {centre}");
}

/// Nearest and trilinear agree on voxel centres.
#[test]
fn filters_agree_on_voxel_centres() {
    let volume = random_u8([5, 5, 5], 5);
    let tf = TransferFunction::grey_ramp(0.0, 255.0);
    let camera = Camera::axis_view(volume.geometry(), AxisView::Z, None).unwrap();
    let tri = render(&volume, &camera, &tf, &settings(Mode::Mip, 1.0)).unwrap().0;
    let mut s = settings(Mode::Mip, 1.0);
    s.filter = voxcast::sample::Filter::Nearest;
    let near = render(&volume, &camera, &tf, &s).unwrap().0;
    assert_eq!(tri, near);
}

/// A voxel type change that keeps the values keeps the image.
#[test]
fn voxel_types_render_alike() {
    let u8v = random_u8([6, 6, 6], 9);
    let as_u16: Vec<u16> = match u8v.data() {
        VoxelData::U8(v) => v.iter().map(|x| *x as u16).collect(),
        _ => unreachable!(),
    };
    let u16v = Volume::new(u8v.geometry().clone(), VoxelData::U16(as_u16.into())).unwrap();
    let tf = ramp_tf();
    let camera =
        Camera::orbit(u8v.geometry(), &Orbit { azimuth: 20.0, ..Orbit::default() }, 16, 16)
            .unwrap();
    let a = render(&u8v, &camera, &tf, &settings(Mode::default(), 0.5)).unwrap().0;
    let b = render(&u16v, &camera, &tf, &settings(Mode::default(), 0.5)).unwrap().0;
    assert!(max_difference(&a, &b) < 1e-5);
}
