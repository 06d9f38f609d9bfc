//! The object-order strategies (splat, slice2d, slice3d) on real data against ray casting:
//! the tooth (103×94×161 u8) with `examples/tf/tooth.json`, shaded, and neghip (64³ u8) with
//! the grey preset, 64×64 frames at azimuth 30, elevation 20, orthographic and perspective.
//!
//! Tolerances: RMSE over RGB on black, in [0, 1], against ray casting at step 0.5; each a little
//! above the value measured (in [`TOLERANCES`]).

use voxcast::camera::{Camera, Orbit, Projection};
use voxcast::classify::{preset, TransferFunction};
use voxcast::render::{render, RenderSettings, Strategy};
use voxcast::shade::BlinnPhong;
use voxcast::Volume;
use voxcast_io::{open_volume, RawOptions};
use voxcast_testkit::{data_dir, example_tf, marschner_lobb, rmse};

/// (dataset, strategy, [orthographic, perspective] RMSE tolerance); measured values beside.
const TOLERANCES: [(&str, Strategy, [f64; 2]); 6] = [
    // measured: 0.01488, 0.01611 (Gaussian blur and per-voxel classification at the enamel)
    ("tooth", Strategy::Splat, [0.0165, 0.0178]),
    // measured: 0.00894, 0.01103
    ("tooth", Strategy::Slice2d, [0.0099, 0.0122]),
    // measured: 0.00260, 0.00232
    ("tooth", Strategy::Slice3d, [0.0029, 0.0026]),
    // measured: 0.00904, 0.00857
    ("neghip", Strategy::Splat, [0.0100, 0.0095]),
    // measured: 0.00373, 0.00359
    ("neghip", Strategy::Slice2d, [0.0042, 0.0040]),
    // measured: 0.00091, 0.00095
    ("neghip", Strategy::Slice3d, [0.0011, 0.0011]),
];

fn dataset(data: &std::path::Path, name: &str) -> (Volume, TransferFunction) {
    let file = match name {
        "tooth" => "tooth/tooth_103x94x161_uint8.raw",
        _ => "neghip/neghip_64x64x64_uint8.raw",
    };
    let path = data.join(file);
    let volume = open_volume(path.to_str().unwrap(), &RawOptions::default())
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let range = volume.value_range();
    let tf =
        if name == "tooth" { example_tf("tooth", &range) } else { preset("grey", &range).unwrap() };
    (volume, tf)
}

#[test]
fn object_order_strategies_agree_with_ray_casting_on_real_data() {
    let Some(data) = data_dir() else { return };
    let mut failures = Vec::new();
    for name in ["tooth", "neghip"] {
        let (volume, tf) = dataset(&data, name);
        for (p, projection) in
            [Projection::Orthographic, Projection::Perspective].into_iter().enumerate()
        {
            let orbit = Orbit { azimuth: 30.0, elevation: 20.0, projection, ..Orbit::default() };
            let camera = Camera::orbit(volume.geometry(), &orbit, 64, 64).unwrap();
            let mut s = RenderSettings {
                shading: Some(BlinnPhong::default()),
                ..RenderSettings::default()
            };
            let reference = render(&volume, &camera, &tf, &s).unwrap().0;
            for (dataset, strategy, tolerance) in TOLERANCES {
                if dataset != name {
                    continue;
                }
                s.strategy = strategy;
                let image = render(&volume, &camera, &tf, &s).unwrap().0;
                let e = rmse(&image, &reference);
                eprintln!("{name} {strategy} {projection:?}: RMSE {e:.5}");
                if e >= tolerance[p] {
                    failures.push(format!(
                        "{name} {strategy} {projection:?}: RMSE {e} ≥ {}",
                        tolerance[p]
                    ));
                }
            }
            s.strategy = Strategy::default();
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Frame times of the object-order strategies next to ray casting (it prints, it checks
/// nothing): az 30, el 20, 512×512, step 0.5, unshaded, five frames after one warm-up, the
/// median. Run it in release:
/// `cargo test --release -p voxcast-testkit --test strategy_objectorder_data -- --ignored --nocapture`.
#[test]
#[ignore]
fn print_frame_times() {
    let mut scenes = Vec::new();
    if let Some(data) = data_dir() {
        scenes.push(("tooth".to_string(), dataset(&data, "tooth")));
    }
    scenes.push(("marschner-lobb:256:u8".to_string(), marschner_lobb(256, voxcast::VoxelType::U8)));
    for (name, (volume, tf)) in &scenes {
        let orbit = Orbit { azimuth: 30.0, elevation: 20.0, ..Orbit::default() };
        let camera = Camera::orbit(volume.geometry(), &orbit, 512, 512).unwrap();
        for strategy in [Strategy::default(), Strategy::Splat, Strategy::Slice2d, Strategy::Slice3d]
        {
            let s = RenderSettings { strategy, ..RenderSettings::default() };
            let (_, stats) = render(volume, &camera, tf, &s).unwrap();
            let mut times: Vec<f64> = (0..5)
                .map(|_| {
                    let start = std::time::Instant::now();
                    render(volume, &camera, tf, &s).unwrap();
                    start.elapsed().as_secs_f64() * 1e3
                })
                .collect();
            times.sort_by(f64::total_cmp);
            eprintln!(
                "{name} {strategy}: median {:.1} ms (min {:.1}), {} samples, {} skipped, {} terminated, {} cores",
                times[2],
                times[0],
                stats.samples,
                stats.skipped,
                stats.terminated,
                std::thread::available_parallelism().map_or(1, |n| n.get())
            );
        }
    }
}
