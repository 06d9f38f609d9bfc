//! Shear-warp on real data against ray casting at the same sample distance: the tooth (CT,
//! 103×94×161 u8) and headsq (CT, 64×64×93 i16, anisotropic spacing 3.2, 3.2, 1.5),
//! unshaded and shaded, 128×128. The tolerances are the measured RMSE rounded up (see
//! each case); the difference is that of the two resamplings (classified voxels
//! interpolated in the slice, then the warp) against the ray caster's trilinear
//! post-classification.

use voxcast::camera::{Camera, Orbit};
use voxcast::classify::{preset, ColorPoint, OpacityPoint, TransferFunction};
use voxcast::render::shear_warp::Factorization;
use voxcast::render::{render, RenderSettings, Strategy};
use voxcast::shade::BlinnPhong;
use voxcast::Volume;
use voxcast_io::{open_volume, RawOptions};
use voxcast_testkit::{data_dir, psnr, rmse};

/// Transparent below 110 (the tooth's background lies between 64 and 100), denser towards
/// the enamel.
fn tooth_tf() -> TransferFunction {
    TransferFunction::new(
        vec![
            ColorPoint { value: 110.0, rgb: [0.6, 0.35, 0.25] },
            ColorPoint { value: 160.0, rgb: [0.95, 0.85, 0.7] },
            ColorPoint { value: 255.0, rgb: [1.0, 1.0, 1.0] },
        ],
        vec![
            OpacityPoint { value: 0.0, alpha: 0.0 },
            OpacityPoint { value: 110.0, alpha: 0.0 },
            OpacityPoint { value: 150.0, alpha: 0.15 },
            OpacityPoint { value: 255.0, alpha: 0.6 },
        ],
    )
    .unwrap()
}

/// Shear-warp and ray casting (step = the shear-warp's sample distance) of one view:
/// RMSE over RGB.
fn compare(
    volume: &Volume,
    tf: &TransferFunction,
    shading: Option<BlinnPhong>,
    view: (f64, f64),
) -> f64 {
    let orbit = Orbit { azimuth: view.0, elevation: view.1, ..Orbit::default() };
    let camera = Camera::orbit(volume.geometry(), &orbit, 128, 128).unwrap();
    let sw = RenderSettings { strategy: Strategy::ShearWarp, shading, ..RenderSettings::default() };
    let f = Factorization::new(volume.geometry(), &camera).unwrap();
    let step = f.sample_distance() / volume.geometry().min_spacing();
    let rc = RenderSettings { strategy: Strategy::default(), step, ..sw.clone() };
    let (a, _) = render(volume, &camera, tf, &sw).unwrap();
    let (b, _) = render(volume, &camera, tf, &rc).unwrap();
    rmse(&a, &b)
}

#[test]
fn tooth_and_headsq_agree_with_ray_casting() {
    let Some(data) = data_dir() else { return };
    let tooth = data.join("tooth/tooth_103x94x161_uint8.raw");
    let tooth = open_volume(tooth.to_str().unwrap(), &RawOptions::default()).unwrap();
    let headsq = data.join("headsq/quarter.nhdr");
    let headsq = open_volume(headsq.to_str().unwrap(), &RawOptions::default()).unwrap();
    let headsq_tf = preset("grey", &headsq.value_range()).unwrap();
    // (name, volume, tf, shading, view, RMSE tolerance): the measured RMSE (PSNR) with about
    // 25 % of margin. Measured: tooth 0.0095 (40.4 dB), shaded 0.0111 (39.1 dB) and 0.0144
    // (36.8 dB); headsq 0.0037 (48.7 dB), shaded 0.0041 (47.8 dB). Most of the tooth's
    // difference lies on its outline, where the bilinear resampling in the slice and in the
    // warp softens the TF's edge at 110 more than the ray caster's trilinear samples do.
    let shaded = Some(BlinnPhong::default());
    let cases = [
        ("tooth", &tooth, tooth_tf(), None, (30.0, 20.0), 0.012),
        ("tooth", &tooth, tooth_tf(), shaded, (30.0, 20.0), 0.014),
        ("tooth", &tooth, tooth_tf(), shaded, (-100.0, 60.0), 0.018),
        ("headsq", &headsq, headsq_tf.clone(), None, (30.0, 20.0), 0.005),
        ("headsq", &headsq, headsq_tf, shaded, (120.0, -10.0), 0.005),
    ];
    let mut failed = Vec::new();
    for (name, volume, tf, shading, view, tolerance) in cases {
        let e = compare(volume, &tf, shading, view);
        let line = format!(
            "{name} shaded {} view {view:?}: rmse {e:.4} psnr {:.1} dB (tolerance {tolerance})",
            shading.is_some(),
            psnr(e)
        );
        eprintln!("{line}");
        if e >= tolerance {
            failed.push(line);
        }
    }
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}
