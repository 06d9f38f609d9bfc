//! Images and animations to PNG, APNG and GIF bytes and files, by voxcast-io's encoders (so
//! that `Image.save` writes the bytes `voxcast render -o` writes).

use std::path::PathBuf;

use glam::Vec4;
use numpy::{PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use voxcast::Image;
use voxcast_io::animation::{encode_animation, write_animation, AnimationFormat, Frames};
use voxcast_io::atomic::write_bytes_atomically;
use voxcast_io::png::{encode_png, encode_rgba8, BitDepth};

use crate::errors::{io_error, value_error};

/// An (H, W, 4) image array: uint8, or float32 straight RGBA.
#[derive(FromPyObject)]
pub enum ImageArray<'py> {
    /// 8-bit RGBA.
    Bytes(PyReadonlyArray3<'py, u8>),
    /// Straight RGBA in [0, 1].
    Floats(PyReadonlyArray3<'py, f32>),
}

impl ImageArray<'_> {
    fn size(&self) -> PyResult<(usize, usize)> {
        let shape = match self {
            ImageArray::Bytes(a) => a.shape(),
            ImageArray::Floats(a) => a.shape(),
        };
        match *shape {
            [h, w, 4] => Ok((w, h)),
            _ => Err(value_error(format!("an image is an (H, W, 4) array, not {shape:?}"))),
        }
    }

    /// The image's 8-bit RGBA bytes, C order.
    fn rgba8(&self) -> PyResult<Vec<u8>> {
        match self {
            ImageArray::Bytes(a) => Ok(a.as_array().iter().copied().collect()),
            ImageArray::Floats(_) => Ok(self.image()?.to_rgba8()),
        }
    }

    /// The library's image of a float array.
    fn image(&self) -> PyResult<Image> {
        let (w, h) = self.size()?;
        let ImageArray::Floats(a) = self else {
            return Err(value_error(
                "16-bit output needs a float32 image (render(..., dtype='float32'))",
            ));
        };
        let values: Vec<f32> = a.as_array().iter().copied().collect();
        let pixels = values.chunks_exact(4).map(Vec4::from_slice).collect();
        Image::from_straight(w, h, pixels).ok_or_else(|| value_error("image size mismatch"))
    }

    /// PNG bytes at `depth` bits.
    fn png(&self, alpha: bool, depth: u8) -> PyResult<Vec<u8>> {
        let (w, h) = self.size()?;
        let bytes = match depth {
            8 => encode_rgba8(w, h, &self.rgba8()?, alpha),
            16 => encode_png(&self.image()?, BitDepth::Sixteen, alpha),
            _ => return Err(value_error(format!("depth={depth} must be 8 or 16"))),
        };
        bytes.map_err(|e| value_error(e.to_string()))
    }
}

/// PNG bytes of an image (8 or 16 bits; RGB, or RGBA when `alpha`).
#[pyfunction]
#[pyo3(signature = (image, alpha=false, depth=8))]
pub fn encode_image<'py>(
    py: Python<'py>,
    image: ImageArray<'py>,
    alpha: bool,
    depth: u8,
) -> PyResult<Bound<'py, PyBytes>> {
    Ok(PyBytes::new(py, &image.png(alpha, depth)?))
}

/// Writes an image as a PNG file, whole or not at all.
#[pyfunction]
#[pyo3(signature = (path, image, alpha=false, depth=8))]
pub fn save_image(path: PathBuf, image: ImageArray<'_>, alpha: bool, depth: u8) -> PyResult<()> {
    let bytes = image.png(alpha, depth)?;
    write_bytes_atomically(&path, &bytes).map_err(|e| io_error(e.to_string()))
}

/// Encodes frames (image arrays of one size, float ones quantized as the PNG is) as `format` (`gif` or `apng`), or writes
/// them to `path` when given (format from the suffix when `format` is None). Returns the
/// bytes when no path is given.
#[pyfunction]
#[pyo3(signature = (frames, delay_ms=100, alpha=false, format=None, path=None))]
pub fn encode_frames<'py>(
    py: Python<'py>,
    frames: Vec<ImageArray<'py>>,
    delay_ms: u16,
    alpha: bool,
    format: Option<&str>,
    path: Option<PathBuf>,
) -> PyResult<Option<Bound<'py, PyBytes>>> {
    let format = match (format, &path) {
        (Some("gif"), _) => AnimationFormat::Gif,
        (Some("apng") | Some("png"), _) => AnimationFormat::Apng,
        (Some(other), _) => {
            return Err(value_error(format!("animation format '{other}' must be gif or apng")))
        }
        (None, Some(p)) => AnimationFormat::from_path(p).ok_or_else(|| {
            value_error(format!("{}: an animation is written as .gif or .png (APNG)", p.display()))
        })?,
        (None, None) => AnimationFormat::Apng,
    };
    let first =
        frames.first().ok_or_else(|| value_error("an animation needs at least one frame"))?;
    let (w, h) = first.size()?;
    let owned = frames.iter().map(|f| f.rgba8()).collect::<PyResult<Vec<Vec<u8>>>>()?;
    let rgba: Vec<&[u8]> = owned.iter().map(|f| f.as_slice()).collect();
    let frames = Frames { width: w, height: h, rgba: &rgba, delay_ms, alpha };
    match path {
        Some(path) => {
            py.detach(|| write_animation(&frames, format, &path))
                .map_err(|e| io_error(e.to_string()))?;
            Ok(None)
        }
        None => {
            let bytes = py
                .detach(|| encode_animation(&frames, format))
                .map_err(|e| value_error(e.to_string()))?;
            Ok(Some(PyBytes::new(py, &bytes)))
        }
    }
}
