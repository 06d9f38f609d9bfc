//! Helpers shared by the tests of the voxcast crates, a dev-dependency of each: the shared
//! data folder, image comparisons, the Marschner–Lobb benchmark scene, bit-exact image
//! comparison, thread pools of a given size, scratch folders and PNG decoding.
//!
//! Its own `tests/` folder holds the renderer's tests on the real datasets of
//! `../shared/data` (the golden images, the strategies against ray casting): they open files,
//! which the library does not, so they live here rather than in `voxcast`.
//!
//! Each comparison states exactly what it computes (which channels, in which precision), since
//! the tests' tolerances were measured with it. Not for `#[cfg(test)]` unit tests inside a
//! crate's `src/` (that would be a second copy of the crate); integration tests, examples and
//! benches only.

mod memory;

pub use memory::{run_measured, Measured};

use std::path::{Path, PathBuf};

use glam::Vec4;
use voxcast::classify::TransferFunction;
use voxcast::phantom::Phantom;
use voxcast::volume::ValueRange;
use voxcast::{Image, Volume, VoxelType};

/// The workspace root (the folder of the root `Cargo.toml`).
pub fn workspace_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The shared data folder: `VOXCAST_DATA`, else `<workspace>/../shared/data`. `None` (with a
/// notice on stderr) when it is absent, except under `CI=true`, where that fails the test.
pub fn data_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("VOXCAST_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_dir().join("../shared/data"));
    if dir.is_dir() {
        return Some(dir);
    }
    assert!(
        std::env::var("CI").as_deref() != Ok("true"),
        "CI=true but the datasets are missing at {}",
        dir.display()
    );
    eprintln!("skipped: datasets not found at {} (set VOXCAST_DATA)", dir.display());
    None
}

/// The transfer function `examples/tf/{name}.json` of the workspace, for `range`.
pub fn example_tf(name: &str, range: &ValueRange) -> TransferFunction {
    let path = workspace_dir().join(format!("examples/tf/{name}.json"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    TransferFunction::from_json_str(&text, range)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Marschner–Lobb n³ with the benchmark's TF (`examples/tf/marschner-lobb.json`: visible
/// only between 90 and 170).
pub fn marschner_lobb(n: usize, voxel_type: VoxelType) -> (Volume, TransferFunction) {
    let volume = Phantom::MarschnerLobb.generate(n, voxel_type).unwrap();
    let tf = example_tf("marschner-lobb", &volume.value_range());
    (volume, tf)
}

/// Root-mean-square difference over the RGB channels of two images' pixels (as
/// [`Image::pixels`] holds them), alpha left out: each pixel's squared RGB distance in `f32`,
/// summed in `f64` and divided by 3 × the pixel count.
pub fn rmse(a: &Image, b: &Image) -> f64 {
    let sum: f64 = a
        .pixels()
        .iter()
        .zip(b.pixels())
        .map(|(p, q)| (*p - *q).truncate().length_squared() as f64)
        .sum();
    (sum / (3 * a.pixels().len()) as f64).sqrt()
}

/// Root-mean-square difference over all four channels (RGBA, alpha included): each pixel's
/// squared RGBA distance in `f32`, summed in `f64` and divided by 4 × the pixel count.
pub fn rmse_rgba(a: &Image, b: &Image) -> f64 {
    let sum: f64 =
        a.pixels().iter().zip(b.pixels()).map(|(p, q)| (*p - *q).length_squared() as f64).sum();
    (sum / (4 * a.pixels().len()) as f64).sqrt()
}

/// Root-mean-square difference of the grey values of two grey images: the red channel only,
/// in `f64`, divided by the pixel count.
pub fn grey_rmse(a: &Image, b: &Image) -> f64 {
    let sum: f64 =
        a.pixels().iter().zip(b.pixels()).map(|(p, q)| ((p.x - q.x) as f64).powi(2)).sum();
    (sum / a.pixels().len() as f64).sqrt()
}

/// Peak signal-to-noise ratio in dB of an RMSE on a [0, 1] scale.
pub fn psnr(rmse: f64) -> f64 {
    20.0 * (1.0 / rmse).log10()
}

/// Largest absolute difference in any channel (RGBA, alpha included) of any pixel.
pub fn max_difference(a: &Image, b: &Image) -> f32 {
    max_pixel_difference(a.pixels(), b.pixels())
}

/// [`max_difference`] of two lists of RGBA pixels that are not an [`Image`] (an intermediate
/// image, say).
pub fn max_pixel_difference(a: &[Vec4], b: &[Vec4]) -> f32 {
    a.iter().zip(b).map(|(p, q)| (*p - *q).abs().max_element()).fold(0.0, f32::max)
}

/// Largest absolute difference in the RGB channels (alpha left out) of any pixel.
pub fn max_difference_rgb(a: &Image, b: &Image) -> f32 {
    a.pixels()
        .iter()
        .zip(b.pixels())
        .map(|(p, q)| (*p - *q).truncate().abs().max_element())
        .fold(0.0, f32::max)
}

/// Largest absolute difference of the grey values (the red channel) of any pixel, in `f64`.
pub fn grey_max_difference(a: &Image, b: &Image) -> f64 {
    a.pixels().iter().zip(b.pixels()).map(|(p, q)| (p.x - q.x).abs() as f64).fold(0.0, f64::max)
}

/// The bits of every channel of every pixel: images are bitwise equal when these are.
pub fn bits(image: &Image) -> Vec<[u32; 4]> {
    image.pixels().iter().map(|p| p.to_array().map(f32::to_bits)).collect()
}

/// Runs `f` in a fresh rayon pool of `threads` threads (for thread-independence checks).
pub fn with_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(f)
}

/// A fresh, empty scratch folder for one test: `voxcast-test-<process id>-<name>` in the
/// system's temporary folder (removed first if a run left it there).
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxcast-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Decodes a PNG (8- or 16-bit, any colour type, as stored) into its info and sample bytes.
pub fn decode_png(bytes: &[u8]) -> (png::OutputInfo, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().expect("a PNG");
    let mut buf = vec![0; reader.output_buffer_size().expect("a buffer size")];
    let info = reader.next_frame(&mut buf).expect("a frame");
    buf.truncate(info.buffer_size());
    (info, buf)
}

/// Reads and decodes the PNG file at `path` (see [`decode_png`]).
pub fn read_png(path: &Path) -> (png::OutputInfo, Vec<u8>) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    decode_png(&bytes)
}
