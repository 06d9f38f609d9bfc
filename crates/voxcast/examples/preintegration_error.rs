//! Pre-integrated against post-classified DVR: RMS error to the converged image (step 0.05)
//! at steps 2, 1 and 0.5, on the tooth (if the shared data is there) and on Marschner–Lobb
//! with a sharp, narrow TF peak.
//!
//! `cargo run --release -p voxcast --example preintegration_error`

use voxcast::camera::{Camera, Orbit};
use voxcast::classify::{ColorPoint, OpacityPoint, TransferFunction};
use voxcast::phantom::Phantom;
use voxcast::render::{render, Classification, Mode, RenderSettings};
use voxcast::{Geometry, Volume, VoxelData, VoxelType};
use voxcast_testkit::rmse;

fn peak(centre: f64, half_width: f64, alpha: f32) -> TransferFunction {
    TransferFunction::new(
        vec![ColorPoint { value: 0.0, rgb: [1.0, 0.85, 0.6] }],
        vec![
            OpacityPoint { value: centre - half_width, alpha: 0.0 },
            OpacityPoint { value: centre, alpha },
            OpacityPoint { value: centre + half_width, alpha: 0.0 },
        ],
    )
    .expect("valid TF")
}

fn report(name: &str, volume: &Volume, tf: &TransferFunction) {
    let orbit = Orbit { azimuth: 30.0, elevation: 20.0, ..Orbit::default() };
    let camera = Camera::orbit(volume.geometry(), &orbit, 256, 256).expect("camera");
    let at = |step: f64, classification: Classification| {
        let s = RenderSettings {
            step,
            early_ray_termination: 1.0,
            mode: Mode::Dvr(classification),
            ..RenderSettings::default()
        };
        render(volume, &camera, tf, &s).expect("render").0
    };
    let reference = at(0.05, Classification::PostClassified);
    println!("{name}: RMS error to step 0.05 (colour in [0, 1])");
    println!("  step   post-classified   pre-integrated");
    for step in [2.0, 1.0, 0.5] {
        let post = rmse(&at(step, Classification::PostClassified), &reference);
        let pre = rmse(&at(step, Classification::PreIntegrated), &reference);
        println!("  {step:<5}  {post:<16.5}  {pre:.5}");
    }
}

fn main() {
    let ml = Phantom::MarschnerLobb.generate(128, VoxelType::U8).expect("phantom");
    report("marschner-lobb 128³ u8, peak at 128 ± 3", &ml, &peak(128.0, 3.0, 0.6));
    let data = std::env::var("VOXCAST_DATA").unwrap_or_else(|_| "../shared/data".into());
    let path = format!("{data}/tooth/tooth_103x94x161_uint8.raw");
    match std::fs::read(&path) {
        Ok(bytes) => {
            let g = Geometry::new([103, 94, 161]).expect("dims");
            let tooth = Volume::new(g, VoxelData::U8(bytes.into())).expect("tooth");
            report("tooth, peak at 160 ± 4", &tooth, &peak(160.0, 4.0, 0.5));
        }
        Err(e) => println!("tooth skipped: {path}: {e}"),
    }
}
