//! The DDA and template traversals against uniform ray casting.
//!
//! The reference is uniform stepping at step 0.1 with trilinear interpolation. Errors are over
//! the straight RGB of the images (values in [0, 1]): RMSE over all channels and the largest
//! absolute difference of any channel. The tolerances sit a little above the errors measured
//! when they were set (the measured values are in the comments).

use glam::DVec3;
use voxcast::camera::{AxisView, Camera, Orbit, Projection};
use voxcast::classify::{ColorPoint, OpacityPoint, TransferFunction};
use voxcast::phantom::Phantom;
use voxcast::render::{
    render, Classification, Clip, Connectivity, CropBox, Feature, Mode, Order, Plane, RayCasting,
    RenderError, RenderSettings, RenderStats, Strategy, Traversal,
};
use voxcast::sample::Filter;
use voxcast::shade::BlinnPhong;
use voxcast::{Image, Volume, VoxelType};
use voxcast_testkit::{bits, marschner_lobb, max_difference_rgb, rmse, with_threads};

const TEMPLATES: [Traversal; 3] = [
    Traversal::Template(Connectivity::TwentySix),
    Traversal::Template(Connectivity::Eighteen),
    Traversal::Template(Connectivity::Six),
];

/// The distance field with a translucent shell at radius 15 and a faint interior.
fn sphere() -> (Volume, TransferFunction) {
    let volume = Phantom::Sphere.generate(48, VoxelType::F32).unwrap();
    let tf = TransferFunction::new(
        vec![
            ColorPoint { value: 0.0, rgb: [1.0, 1.0, 0.2] },
            ColorPoint { value: 15.0, rgb: [0.2, 0.6, 1.0] },
        ],
        vec![
            OpacityPoint { value: 0.0, alpha: 0.02 },
            OpacityPoint { value: 12.0, alpha: 0.02 },
            OpacityPoint { value: 15.0, alpha: 0.35 },
            OpacityPoint { value: 18.0, alpha: 0.0 },
        ],
    )
    .unwrap();
    (volume, tf)
}

fn oblique(volume: &Volume, size: usize) -> Camera {
    let orbit = Orbit { azimuth: 30.0, elevation: 20.0, ..Orbit::default() };
    Camera::orbit(volume.geometry(), &orbit, size, size).unwrap()
}

fn settings(mode: Mode, step: f64, traversal: Traversal) -> RenderSettings {
    let ray = RayCasting { traversal, empty_space_skipping: false, ..RayCasting::default() };
    RenderSettings { mode, step, strategy: Strategy::RayCast(ray), ..RenderSettings::default() }
}

fn draw(volume: &Volume, camera: &Camera, tf: &TransferFunction, s: &RenderSettings) -> Image {
    render(volume, camera, tf, s).unwrap().0
}

fn stats(
    volume: &Volume,
    camera: &Camera,
    tf: &TransferFunction,
    s: &RenderSettings,
) -> RenderStats {
    render(volume, camera, tf, s).unwrap().1
}

/// (RMSE, largest absolute difference) over the RGB channels.
fn difference(a: &Image, b: &Image) -> (f64, f64) {
    (rmse(a, b), max_difference_rgb(a, b) as f64)
}

/// One comparison against the fine reference.
struct Case {
    name: &'static str,
    volume: Volume,
    tf: TransferFunction,
    camera: Camera,
    mode: Mode,
}

/// Marschner–Lobb 64³ (u8) with `examples/tf/marschner-lobb.json` and the sphere 48³, oblique
/// orthographic (azimuth 30°, elevation 20°) and axis views, DVR and MIP (MIP through a grey
/// ramp over the data range).
fn cases() -> Vec<Case> {
    let (ml, ml_tf) = marschner_lobb(64, VoxelType::U8);
    let (sp, sp_tf) = sphere();
    let ramp = |v: &Volume| TransferFunction::grey_ramp(v.value_range().min, v.value_range().max);
    let (ml_ramp, sp_ramp) = (ramp(&ml), ramp(&sp));
    let case = |name, volume: &Volume, tf: &TransferFunction, camera, mode| Case {
        name,
        volume: volume.clone(),
        tf: tf.clone(),
        camera,
        mode,
    };
    let ml_axis = Camera::axis_view(ml.geometry(), AxisView::Y, None).unwrap();
    let sp_axis = Camera::axis_view(sp.geometry(), AxisView::NegZ, None).unwrap();
    vec![
        case("ml oblique dvr", &ml, &ml_tf, oblique(&ml, 96), Mode::default()),
        case("ml oblique mip", &ml, &ml_ramp, oblique(&ml, 96), Mode::Mip),
        case("ml axis dvr", &ml, &ml_tf, ml_axis, Mode::default()),
        case("sphere oblique dvr", &sp, &sp_tf, oblique(&sp, 80), Mode::default()),
        case("sphere oblique mip", &sp, &sp_ramp, oblique(&sp, 80), Mode::Mip),
        case("sphere axis mip", &sp, &sp_ramp, sp_axis, Mode::Mip),
    ]
}

fn reference(case: &Case) -> Image {
    draw(
        &case.volume,
        &case.camera,
        &case.tf,
        &settings(case.mode.clone(), 0.1, Traversal::Uniform),
    )
}

fn error(case: &Case, fine: &Image, traversal: Traversal, step: f64) -> ((f64, f64), u64) {
    let s = settings(case.mode.clone(), step, traversal);
    let (image, n) = render(&case.volume, &case.camera, &case.tf, &s).unwrap();
    (difference(&image, fine), n.samples)
}

/// Prints the error of every traversal on every case, the table the tolerances below come
/// from: `cargo test -p voxcast --test traversal -- --ignored --nocapture`.
#[test]
#[ignore = "prints measurements; asserts nothing"]
fn report_errors_against_fine_uniform_stepping() {
    for case in cases() {
        let fine = reference(&case);
        for (label, traversal, step) in [
            ("uniform 0.5", Traversal::Uniform, 0.5),
            ("uniform 1.0", Traversal::Uniform, 1.0),
            ("dda", Traversal::Dda, 0.5),
            ("template-26", TEMPLATES[0], 0.5),
            ("template-18", TEMPLATES[1], 0.5),
            ("template-6", TEMPLATES[2], 0.5),
        ] {
            let ((rmse, max), samples) = error(&case, &fine, traversal, step);
            eprintln!(
                "{:20} {:12} rmse {rmse:.5} max {max:.4} samples {samples}",
                case.name, label
            );
        }
    }
}

/// Tolerances per case, each a little above the error measured when it was set.
struct Tolerance {
    rmse: f64,
    max: f64,
}

const fn tol(rmse: f64, max: f64) -> Tolerance {
    Tolerance { rmse, max }
}

fn check(case: &Case, fine: &Image, traversal: Traversal, tolerance: &Tolerance) -> u64 {
    let ((rmse, max), samples) = error(case, fine, traversal, 0.5);
    assert!(
        rmse <= tolerance.rmse && max <= tolerance.max,
        "{} {traversal}: rmse {rmse:.5} (tolerance {}), max {max:.4} (tolerance {})",
        case.name,
        tolerance.rmse,
        tolerance.max
    );
    samples
}

/// DDA against the fine reference, and against uniform steps of 0.5 and 1.0.
///
/// Measured (rmse / max; uniform 0.5 and 1.0 for comparison):
/// ml oblique dvr 0.00155 / 0.019 (0.00149 / 0.026, 0.00341 / 0.036), 81% of step 0.5's
/// samples; ml oblique mip 0.0059 / 0.053 (0.0050, 0.0106); ml axis dvr 0.0118 / 0.066
/// (0.0056, 0.0211); sphere oblique dvr 0.00036 / 0.0058 (0.00013, 0.00033); sphere oblique mip
/// 0.0047 / 0.015 (0.0016, 0.0046); sphere axis mip 0.0099 / 0.0125 (0, 0: the midpoints of the
/// cells miss the end voxels, where the distance field is largest).
#[test]
fn dda_is_close_to_fine_uniform_stepping() {
    let tolerances = [
        tol(0.0018, 0.022),
        tol(0.0065, 0.06),
        tol(0.013, 0.075),
        tol(0.0004, 0.007),
        tol(0.0052, 0.017),
        tol(0.011, 0.014),
    ];
    for (case, tolerance) in cases().iter().zip(&tolerances) {
        let fine = reference(case);
        let samples = check(case, &fine, Traversal::Dda, tolerance);
        // One sample per cell crossed: fewer than uniform steps of 0.5 (at most √3 cells per
        // voxel of length, and exactly one per voxel along an axis).
        let (_, uniform) = error(case, &fine, Traversal::Uniform, 0.5);
        assert!(samples < uniform, "{}: {samples} vs {uniform}", case.name);
    }
}

/// Templates against the fine reference. They read the nearest voxel values and resample the
/// base-plane image bilinearly, so the tolerances are far wider than DDA's.
///
/// Measured (rmse / max, for 26-, 18- and 6-connected):
/// ml oblique dvr 0.0172 / 0.153, 0.0172 / 0.156, 0.0160 / 0.137;
/// ml oblique mip 0.0162 / 0.105, 0.0175 / 0.110, 0.0220 / 0.123;
/// ml axis dvr 0.0211 / 0.101 (all; the same as uniform steps of 1.0);
/// sphere oblique dvr 0.0089 / 0.177, 0.0092 / 0.177, 0.0088 / 0.149;
/// sphere oblique mip 0.0044 / 0.030, 0.0044 / 0.030, 0.0066 / 0.030;
/// sphere axis mip 0 / 0.
/// (Uniform steps of 1.0 give 0.0034, 0.0106, 0.0211, 0.0003, 0.0046 and 0 rmse.)
#[test]
fn templates_are_close_to_fine_uniform_stepping() {
    let tolerances = [
        tol(0.019, 0.17),
        tol(0.024, 0.13),
        tol(0.023, 0.11),
        tol(0.0100, 0.19),
        tol(0.0072, 0.033),
        tol(1e-6, 1e-6),
    ];
    for (case, tolerance) in cases().iter().zip(&tolerances) {
        let fine = reference(case);
        for traversal in TEMPLATES {
            check(case, &fine, traversal, tolerance);
        }
    }
}

/// Along an axis view with pixels on the voxel columns, every template is ray casting with
/// `Filter::Nearest` at step 1: MIP and DVR, in all six directions, also for a volume with
/// anisotropic spacing (MIP; ray casting then takes several samples per voxel, all nearest to
/// the voxels of the column). Measured difference: 0.
#[test]
fn axis_view_templates_equal_nearest_ray_casting_at_step_1() {
    let (ml, ml_tf) = marschner_lobb(64, VoxelType::U8);
    let ramp = TransferFunction::grey_ramp(0.0, 255.0);
    let geometry = voxcast::Geometry::with_spacing([20, 16, 12], [1.0, 0.5, 2.0]).unwrap();
    let skewed = Volume::from_fn(geometry, VoxelType::U8, |i, j, k| {
        ((i * 37 + j * 101 + k * 59 + i * j * k) % 256) as f32
    });
    let views =
        [AxisView::X, AxisView::Y, AxisView::Z, AxisView::NegX, AxisView::NegY, AxisView::NegZ];
    let nearest = |mode, traversal| RenderSettings {
        filter: Filter::Nearest,
        ..settings(mode, 1.0, traversal)
    };
    for view in views {
        for (volume, tf, mode) in
            [(&ml, &ramp, Mode::Mip), (&ml, &ml_tf, Mode::default()), (&skewed, &ramp, Mode::Mip)]
        {
            let camera = Camera::axis_view(volume.geometry(), view, None).unwrap();
            let want = draw(volume, &camera, tf, &nearest(mode.clone(), Traversal::Uniform));
            for traversal in TEMPLATES {
                // Either filter: at the voxel centres both give the voxel value.
                for filter in [Filter::Nearest, Filter::Trilinear] {
                    let s = RenderSettings { filter, ..nearest(mode.clone(), traversal) };
                    let got = draw(volume, &camera, tf, &s);
                    let (_, max) = difference(&got, &want);
                    assert!(max <= 1e-6, "{view:?} {mode:?} {traversal} {filter:?}: {max}");
                }
            }
        }
    }
}

/// Translated over the base plane, the 26-connected template samples every voxel exactly
/// once (with early ray termination off); the 18- and 6-connected ones at least once.
#[test]
fn template_26_samples_every_voxel_once() {
    let (volume, tf) = marschner_lobb(64, VoxelType::U8);
    let voxels = volume.geometry().voxel_count() as u64;
    for (azimuth, elevation) in [(30.0, 20.0), (-75.0, 40.0), (135.0, -60.0), (45.0, 35.26)] {
        let orbit = Orbit { azimuth, elevation, ..Orbit::default() };
        let camera = Camera::orbit(volume.geometry(), &orbit, 40, 40).unwrap();
        let s = |traversal| RenderSettings {
            early_ray_termination: 1.0,
            ..settings(Mode::default(), 0.5, traversal)
        };
        assert_eq!(stats(&volume, &camera, &tf, &s(TEMPLATES[0])).samples, voxels);
        for traversal in &TEMPLATES[1..] {
            assert!(stats(&volume, &camera, &tf, &s(*traversal)).samples > voxels);
        }
    }
}

/// The same image for one thread and three, bit for bit, with and without jitter, shaded.
#[test]
fn thread_count_does_not_change_a_bit() {
    let (volume, tf) = marschner_lobb(64, VoxelType::U8);
    let camera = oblique(&volume, 72);
    for traversal in [Traversal::Dda, TEMPLATES[0], TEMPLATES[2]] {
        for jitter in [false, true] {
            let s = RenderSettings {
                jitter,
                shading: Some(BlinnPhong::default()),
                ..settings(Mode::default(), 0.5, traversal)
            };
            let run = |threads: usize| with_threads(threads, || draw(&volume, &camera, &tf, &s));
            assert!(bits(&run(1)) == bits(&run(3)), "{traversal} jitter {jitter}");
        }
    }
}

/// DDA with jitter moves each ray's samples within their cells (by the pixel's fraction, not
/// the midpoint): a different image, less close to the reference (measured rmse 0.0030
/// against 0.00155 at the midpoints; the midpoint rule is the better quadrature, jitter only
/// trades the DDA's grid-aligned pattern for noise). Templates ignore jitter: their samples
/// are the voxel centres.
#[test]
fn jitter_moves_dda_samples_within_their_cells() {
    let (volume, tf) = marschner_lobb(64, VoxelType::U8);
    let camera = oblique(&volume, 96);
    let fine = draw(&volume, &camera, &tf, &settings(Mode::default(), 0.1, Traversal::Uniform));
    let plain = settings(Mode::default(), 0.5, Traversal::Dda);
    let jittered = RenderSettings { jitter: true, ..plain.clone() };
    let (a, b) = (draw(&volume, &camera, &tf, &plain), draw(&volume, &camera, &tf, &jittered));
    assert!(bits(&a) != bits(&b));
    let (rmse, _) = difference(&b, &fine);
    assert!(rmse < 0.0033, "{rmse}");
    let template = settings(Mode::default(), 0.5, TEMPLATES[0]);
    let jittered = RenderSettings { jitter: true, ..template.clone() };
    let same = bits(&draw(&volume, &camera, &tf, &template))
        == bits(&draw(&volume, &camera, &tf, &jittered));
    assert!(same);
}

/// Back to front visits the same samples in reverse: the same image as front to back without
/// early ray termination (measured difference below 1e-6).
#[test]
fn back_to_front_equals_front_to_back() {
    let (volume, tf) = marschner_lobb(64, VoxelType::U8);
    let camera = oblique(&volume, 64);
    for traversal in [Traversal::Dda, TEMPLATES[0], TEMPLATES[1], TEMPLATES[2]] {
        let front = RenderSettings {
            early_ray_termination: 1.0,
            shading: Some(BlinnPhong::default()),
            ..settings(Mode::default(), 0.5, traversal)
        };
        let back = RenderSettings { order: Order::BackToFront, ..front.clone() };
        let (_, max) =
            difference(&draw(&volume, &camera, &tf, &front), &draw(&volume, &camera, &tf, &back));
        assert!(max < 1e-5, "{traversal}: {max}");
    }
}

/// A crop box and a clip plane: DDA walks the clipped segment, templates leave out the voxels
/// outside. Measured against the fine reference (rmse / max): DDA 0.00087 / 0.0146;
/// templates 0.0087 / 0.136 (26-connected), 0.0079 / 0.115 (6-connected).
#[test]
fn clipping_keeps_the_same_part_of_the_volume() {
    let (volume, tf) = marschner_lobb(64, VoxelType::U8);
    let camera = oblique(&volume, 96);
    let clip = Clip {
        crop: Some(CropBox { lo: [4.0, 10.5, 0.0], hi: [55.0, 63.0, 50.0] }),
        planes: vec![Plane {
            point: DVec3::new(32.0, 32.0, 32.0),
            normal: DVec3::new(1.0, -0.5, 0.3),
        }],
    };
    let s = |step, traversal| RenderSettings {
        clip: clip.clone(),
        ..settings(Mode::default(), step, traversal)
    };
    let fine = draw(&volume, &camera, &tf, &s(0.1, Traversal::Uniform));
    let whole = draw(&volume, &camera, &tf, &settings(Mode::default(), 0.1, Traversal::Uniform));
    assert!(difference(&whole, &fine).1 > 0.1, "the clip must matter");
    for (traversal, tolerance) in [
        (Traversal::Dda, tol(0.001, 0.017)),
        (TEMPLATES[0], tol(0.0097, 0.15)),
        (TEMPLATES[2], tol(0.0097, 0.15)),
    ] {
        let (rmse, max) = difference(&draw(&volume, &camera, &tf, &s(0.5, traversal)), &fine);
        assert!(rmse <= tolerance.rmse && max <= tolerance.max, "{traversal}: {rmse} {max}");
    }
}

/// Perspective: templates are refused with a clear message; DDA follows each ray (measured
/// against the fine reference: rmse 0.0015, max 0.0185).
#[test]
fn perspective_templates_are_refused_and_dda_works() {
    let (volume, tf) = marschner_lobb(64, VoxelType::U8);
    let orbit = Orbit {
        azimuth: 30.0,
        elevation: 20.0,
        projection: Projection::Perspective,
        ..Orbit::default()
    };
    let camera = Camera::orbit(volume.geometry(), &orbit, 80, 80).unwrap();
    for traversal in TEMPLATES {
        match render(&volume, &camera, &tf, &settings(Mode::default(), 0.5, traversal)) {
            Err(RenderError::Unsupported(refusal)) => {
                assert_eq!(refusal.option, Feature::Perspective, "{refusal}");
                assert_eq!(refusal.with, Some(Feature::Traversal(traversal)), "{refusal}");
            }
            other => panic!("{traversal}: expected a refusal, got {:?}", other.map(|r| r.1)),
        }
    }
    let fine = draw(&volume, &camera, &tf, &settings(Mode::default(), 0.1, Traversal::Uniform));
    let dda = draw(&volume, &camera, &tf, &settings(Mode::default(), 0.5, Traversal::Dda));
    let (rmse, max) = difference(&dda, &fine);
    assert!(rmse < 0.0017 && max < 0.021, "{rmse} {max}");
}

/// Pre-integration bakes slabs of one length; the traversals with unequal steps refuse it.
#[test]
fn pre_integration_is_refused_with_unequal_steps() {
    let (volume, tf) = marschner_lobb(64, VoxelType::U8);
    let camera = oblique(&volume, 16);
    for traversal in [Traversal::Dda, TEMPLATES[0]] {
        let s = RenderSettings {
            mode: Mode::Dvr(Classification::PreIntegrated),
            ..settings(Mode::default(), 0.5, traversal)
        };
        match render(&volume, &camera, &tf, &s) {
            Err(RenderError::Unsupported(refusal)) => {
                assert_eq!(refusal.option, Feature::PreIntegration, "{refusal}");
                assert_eq!(refusal.with, Some(Feature::Traversal(traversal)), "{refusal}");
            }
            other => panic!("{traversal}: expected a refusal, got {:?}", other.map(|r| r.1)),
        }
    }
}
