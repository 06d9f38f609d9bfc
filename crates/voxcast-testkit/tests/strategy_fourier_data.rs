//! The fourier strategy on real data: X-ray (`average`) images of the tooth (103×94×161 u8)
//! and of headsq (64×64×93 i16, spacing 3.2×3.2×1.5: anisotropic) against the ray caster's
//! average with a fine step (0.25 voxel), for an axis view and an oblique orbit view.
//! Tolerances (grey values in [0, 1], the data range mapped onto the grey ramp) are set a
//! little above the errors measured; see `render::fourier` for where the difference comes
//! from.

use voxcast::camera::{AxisView, Camera, Orbit};
use voxcast::classify::TransferFunction;
use voxcast::render::fourier::FourierVolume;
use voxcast::render::{render, Mode, RenderSettings, Strategy};
use voxcast_io::{open_volume, RawOptions};
use voxcast_testkit::{data_dir, grey_max_difference, grey_rmse, psnr};

/// (name, file, RMSE tolerance, max tolerance) per view: axis z, then oblique.
type Case = (&'static str, &'static str, [f64; 2], [f64; 2]);

const CASES: [Case; 2] = [
    ("tooth", "tooth/tooth_103x94x161_uint8.raw", [1e-3, 1e-3], [1e-2, 1e-2]),
    ("headsq", "headsq/quarter.nhdr", [1e-3, 1e-3], [1e-2, 1e-2]),
];

#[test]
fn average_matches_ray_casting_on_real_data() {
    let Some(data) = data_dir() else { return };
    let mut report = Vec::new();
    let mut failures = Vec::new();
    for (name, file, rmse_tol, max_tol) in CASES {
        let path = data.join(file);
        let volume = open_volume(path.to_str().unwrap(), &RawOptions::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let range = volume.value_range();
        let tf = TransferFunction::grey_ramp(range.min, range.max);
        let fourier = FourierVolume::new(&volume).unwrap();
        let orbit = Orbit { azimuth: 30.0, elevation: 20.0, ..Orbit::default() };
        let views = [
            ("z", Camera::axis_view(volume.geometry(), AxisView::Z, None).unwrap()),
            ("oblique", Camera::orbit(volume.geometry(), &orbit, 96, 96).unwrap()),
        ];
        for (v, (view, camera)) in views.iter().enumerate() {
            let settings = |strategy, step| RenderSettings {
                mode: Mode::Average,
                step,
                strategy,
                ..RenderSettings::default()
            };
            let (f, _) = fourier.project(camera, &tf, &settings(Strategy::Fourier, 0.5)).unwrap();
            let (r, _) =
                render(&volume, camera, &tf, &settings(Strategy::default(), 0.25)).unwrap();
            let (e, m) = (grey_rmse(&f, &r), grey_max_difference(&f, &r));
            let db = psnr(e);
            report.push(format!("{name} {view}: RMSE {e:.2e} (PSNR {db:.1} dB), max {m:.2e}"));
            if e > rmse_tol[v] || m > max_tol[v] {
                failures.push(format!("{name} {view}: RMSE {e:.2e} max {m:.2e}"));
            }
        }
    }
    eprintln!("{}", report.join("\n"));
    assert!(failures.is_empty(), "fourier vs ray casting:\n{}", failures.join("\n"));
}
