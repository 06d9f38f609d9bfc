//! Shared by the integration tests: how far two images are apart, and the benchmark scene.

#![allow(dead_code)]

use voxcast::classify::TransferFunction;
use voxcast::phantom::Phantom;
use voxcast::{Image, Volume, VoxelType};

/// Marschner–Lobb n³ with the benchmark's TF (`examples/tf/marschner-lobb.json`: visible
/// only between 90 and 170).
pub fn marschner_lobb(n: usize, voxel_type: VoxelType) -> (Volume, TransferFunction) {
    let volume = Phantom::MarschnerLobb.generate(n, voxel_type).unwrap();
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/tf/marschner-lobb.json"
    ))
    .unwrap();
    let tf = TransferFunction::from_json_str(&text, &volume.value_range()).unwrap();
    (volume, tf)
}

/// Root-mean-square difference over the RGB channels (associated colour).
pub fn rmse(a: &Image, b: &Image) -> f64 {
    let sum: f64 = a
        .pixels()
        .iter()
        .zip(b.pixels())
        .map(|(p, q)| (*p - *q).truncate().length_squared() as f64)
        .sum();
    (sum / (3 * a.pixels().len()) as f64).sqrt()
}

/// Peak signal-to-noise ratio in dB of an RMSE on a [0, 1] scale.
pub fn psnr(rmse: f64) -> f64 {
    20.0 * (1.0 / rmse).log10()
}

/// Largest difference in any channel of any pixel.
pub fn max_difference(a: &Image, b: &Image) -> f32 {
    a.pixels()
        .iter()
        .zip(b.pixels())
        .map(|(p, q)| (*p - *q).abs().max_element())
        .fold(0.0, f32::max)
}
