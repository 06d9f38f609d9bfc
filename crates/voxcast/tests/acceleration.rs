//! Accelerations change the speed, not the picture: empty-space skipping and early ray
//! termination against plain uniform stepping, every thread count alike.
//!
//! Tolerances: skipping leaves out only samples that cannot contribute, at the same sample
//! positions, so its images are equal to the unskipped ones (asserted bitwise for every mode
//! and classification here, with the issue's bound of 1/255 as the contract); early
//! termination at 0.999 leaves out at most 0.1 % of the opacity, so it stays within 1/255.

use std::sync::Arc;
use voxcast::camera::{Camera, Orbit, Projection};
use voxcast::classify::{ColorPoint, OpacityPoint, TransferFunction, TransferFunction2d};
use voxcast::phantom::Phantom;
use voxcast::render::{
    render, Classification, IsoSurface, Mode, Order, RenderSettings, RenderStats,
};
use voxcast::sample::Filter;
use voxcast::shade::BlinnPhong;
use voxcast::{Image, Volume, VoxelType};

use voxcast_testkit::{marschner_lobb, max_difference, rmse_rgba, with_threads};

/// Marschner–Lobb 64³ u8 with the TF of the benchmark (visible only between 90 and 170).
fn ml() -> (Volume, TransferFunction) {
    marschner_lobb(64, VoxelType::U8)
}

fn camera(volume: &Volume, projection: Projection) -> Camera {
    let orbit = Orbit { azimuth: 30.0, elevation: 20.0, projection, ..Orbit::default() };
    Camera::orbit(volume.geometry(), &orbit, 64, 64).unwrap()
}

fn both(
    volume: &Volume,
    camera: &Camera,
    tf: &TransferFunction,
    s: &RenderSettings,
) -> [(Image, RenderStats); 2] {
    let on = s.clone().with_ray_casting(|r| r.empty_space_skipping = true);
    let off = s.clone().with_ray_casting(|r| r.empty_space_skipping = false);
    [render(volume, camera, tf, &on).unwrap(), render(volume, camera, tf, &off).unwrap()]
}

#[test]
fn skipping_gives_the_same_image_in_every_mode() {
    let (volume, tf) = ml();
    let base = RenderSettings { early_ray_termination: 0.999, ..RenderSettings::default() };
    let tf2d = TransferFunction2d::from_json_str(
        r#"{"widgets": [{"type": "rectangle", "value": [100, 150], "gradient": [0, 2000],
            "color": [1, 0.8, 0.6], "opacity": 0.1}]}"#,
    )
    .unwrap();
    let cases = [
        ("dvr", RenderSettings { ..base.clone() }),
        ("dvr shaded", RenderSettings { shading: Some(BlinnPhong::default()), ..base.clone() }),
        ("dvr back to front", RenderSettings { order: Order::BackToFront, ..base.clone() }),
        ("dvr nearest", RenderSettings { filter: Filter::Nearest, ..base.clone() }),
        ("dvr jitter", RenderSettings { jitter: true, ..base.clone() }),
        ("dvr step 2", RenderSettings { step: 2.0, ..base.clone() }),
        (
            "preintegrated",
            RenderSettings { mode: Mode::Dvr(Classification::PreIntegrated), ..base.clone() },
        ),
        (
            "2d tf",
            RenderSettings {
                mode: Mode::Dvr(Classification::TwoD(Arc::new(tf2d))),
                ..base.clone()
            },
        ),
        ("mip", RenderSettings { mode: Mode::Mip, ..base.clone() }),
        ("minip", RenderSettings { mode: Mode::Minip, ..base.clone() }),
        (
            "iso",
            RenderSettings {
                mode: Mode::Iso(vec!["150:#ff8040:0.5".parse::<IsoSurface>().unwrap()]),
                ..base.clone()
            },
        ),
    ];
    for projection in [Projection::Orthographic, Projection::Perspective] {
        let camera = camera(&volume, projection);
        for (name, s) in &cases {
            let [(on, skipped), (off, plain)] = both(&volume, &camera, &tf, s);
            let d = max_difference(&on, &off);
            assert!(d <= 1.0 / 255.0, "{name} {projection:?}: {d}");
            assert_eq!(d, 0.0, "{name} {projection:?}: skipping changed the image");
            assert_eq!(plain.skipped, 0);
            assert!(skipped.samples + skipped.skipped >= plain.samples, "{name}");
            if !matches!(s.mode, Mode::Minip | Mode::Mip) {
                // ML's band of visible values leaves blocks to skip in every other case.
                assert!(skipped.skipped > 0, "{name} {projection:?}: nothing skipped");
                assert!(skipped.samples < plain.samples, "{name}");
            }
        }
    }
}

/// MIP leaps over blocks whose maximum is not above the ray's maximum so far: after the
/// bright skull of the Shepp–Logan phantom, the dimmer interior.
#[test]
fn mip_skips_blocks_below_the_running_maximum() {
    let volume = Phantom::SheppLogan.generate(64, VoxelType::F32).unwrap();
    let r = volume.value_range();
    let tf = TransferFunction::grey_ramp(r.min, r.max);
    let camera = camera(&volume, Projection::Orthographic);
    let s = RenderSettings { mode: Mode::Mip, ..RenderSettings::default() };
    let [(on, skipped), (off, _)] = both(&volume, &camera, &tf, &s);
    assert_eq!(max_difference(&on, &off), 0.0);
    assert!(skipped.skipped > 0, "nothing skipped");
}

#[test]
fn early_termination_stays_within_one_level() {
    let (volume, tf) = ml();
    let camera = camera(&volume, Projection::Orthographic);
    // An opaque TF so that rays do terminate.
    let dense = TransferFunction::grey_ramp(0.0, 255.0);
    for tf in [&tf, &dense] {
        let off = RenderSettings { early_ray_termination: 1.0, ..RenderSettings::default() };
        let on = RenderSettings { early_ray_termination: 0.999, ..off.clone() };
        let (a, sa) = render(&volume, &camera, tf, &off).unwrap();
        let (b, sb) = render(&volume, &camera, tf, &on).unwrap();
        assert!(max_difference(&a, &b) <= 1.0 / 255.0, "{}", max_difference(&a, &b));
        assert_eq!(sa.terminated, 0);
        assert!(sb.samples <= sa.samples);
    }
    let on = RenderSettings { early_ray_termination: 0.999, ..RenderSettings::default() };
    let (_, stats) = render(&volume, &camera, &dense, &on).unwrap();
    assert!(stats.terminated > 0, "the opaque ramp terminates rays");
}

#[test]
fn thread_count_does_not_change_accelerated_images() {
    let (volume, tf) = ml();
    let camera = camera(&volume, Projection::Orthographic);
    for jitter in [false, true] {
        let s = RenderSettings {
            jitter,
            shading: Some(BlinnPhong::default()),
            ..RenderSettings::default()
        };
        let frames: Vec<Image> = [1, 2, 3]
            .iter()
            .map(|&n| with_threads(n, || render(&volume, &camera, &tf, &s).unwrap().0))
            .collect();
        assert_eq!(frames[0].pixels(), frames[1].pixels());
        assert_eq!(frames[0].pixels(), frames[2].pixels());
    }
}

/// The adaptive step takes fewer samples in faint blocks and stays close to uniform steps:
/// measured RMS 0.0010–0.0012 and largest difference 0.009 with half the samples (both orders), asserted
/// at 0.003 and 0.03; a block-constant opacity would make it exact.
#[test]
fn adaptive_step_saves_samples_and_stays_close() {
    let (volume, _) = ml();
    // A faint TF (opacity up to 0.03 per voxel): blocks sampled every 2nd or 4th step.
    let tf = TransferFunction::new(
        vec![
            ColorPoint { value: 0.0, rgb: [0.2, 0.3, 0.9] },
            ColorPoint { value: 255.0, rgb: [1.0, 0.9, 0.6] },
        ],
        vec![
            OpacityPoint { value: 0.0, alpha: 0.0 },
            OpacityPoint { value: 90.0, alpha: 0.0 },
            OpacityPoint { value: 170.0, alpha: 0.03 },
            OpacityPoint { value: 255.0, alpha: 0.0 },
        ],
    )
    .unwrap();
    let camera = camera(&volume, Projection::Orthographic);
    for order in [Order::FrontToBack, Order::BackToFront] {
        let plain =
            RenderSettings { order, early_ray_termination: 0.999, ..RenderSettings::default() };
        let adaptive = plain.clone().with_ray_casting(|r| r.adaptive_step = true);
        let (a, sa) = render(&volume, &camera, &tf, &plain).unwrap();
        let (b, sb) = render(&volume, &camera, &tf, &adaptive).unwrap();
        let (rms, max) = (rmse_rgba(&a, &b), max_difference(&a, &b));
        println!("{order:?}: rms {rms:.5}, max {max:.4}, samples {} vs {}", sb.samples, sa.samples);
        assert!(rms < 0.003 && max < 0.03, "{order:?}: rms {rms}, max {max}");
        assert!(sb.samples < sa.samples);
    }
}
