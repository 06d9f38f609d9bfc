//! PNG output of rendered images: 8- or 16-bit, RGB or RGBA, written atomically.

use std::path::Path;

use voxcast::Image;

use crate::atomic::write_atomically;
use crate::IoError;

/// Bits per channel in the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BitDepth {
    /// 8 bits per channel.
    #[default]
    Eight,
    /// 16 bits per channel.
    Sixteen,
}

/// Writes `image` as PNG; `alpha` keeps the alpha channel (for transparent backgrounds).
pub fn write_png(image: &Image, path: &Path, depth: BitDepth, alpha: bool) -> Result<(), IoError> {
    let bytes = encode_png(image, depth, alpha).map_err(|e| IoError::os(path, e))?;
    write_atomically(path, |w| std::io::Write::write_all(w, &bytes))
}

/// Encodes `image` as PNG bytes.
pub fn encode_png(image: &Image, depth: BitDepth, alpha: bool) -> std::io::Result<Vec<u8>> {
    let (w, h) = (image.width(), image.height());
    match depth {
        BitDepth::Eight => encode_rgba8(w, h, &image.to_rgba8(), alpha),
        BitDepth::Sixteen => {
            let channels = if alpha { 4 } else { 3 };
            let data: Vec<u8> = image
                .to_rgba16()
                .chunks_exact(4)
                .flat_map(|p| p[..channels].iter().flat_map(|c| c.to_be_bytes()))
                .collect();
            encode_samples(w, h, &data, png::BitDepth::Sixteen, alpha)
        }
    }
}

/// Encodes 8-bit RGBA pixels (`width × height × 4` bytes, row 0 at the top) as an 8-bit PNG:
/// the bytes [`encode_png`] writes for an image whose [`Image::to_rgba8`] they are.
pub fn encode_rgba8(
    width: usize,
    height: usize,
    rgba: &[u8],
    alpha: bool,
) -> std::io::Result<Vec<u8>> {
    if width.checked_mul(height).and_then(|n| n.checked_mul(4)) != Some(rgba.len()) {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{} bytes are not {width}x{height} RGBA pixels", rgba.len()),
        ));
    }
    encode_samples(width, height, &samples8(rgba, alpha), png::BitDepth::Eight, alpha)
}

/// 8-bit RGBA pixels as the samples of an RGBA (`alpha`) or RGB PNG.
pub(crate) fn samples8(rgba: &[u8], alpha: bool) -> Vec<u8> {
    if alpha {
        rgba.to_vec()
    } else {
        rgba.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect()
    }
}

/// RGB or RGBA samples, big-endian at 16 bits, as PNG bytes.
fn encode_samples(
    width: usize,
    height: usize,
    data: &[u8],
    depth: png::BitDepth,
    alpha: bool,
) -> std::io::Result<Vec<u8>> {
    let side = |n: usize| u32::try_from(n).map_err(std::io::Error::other);
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut out, side(width)?, side(height)?);
        encoder.set_color(if alpha { png::ColorType::Rgba } else { png::ColorType::Rgb });
        encoder.set_depth(depth);
        let mut writer = encoder.write_header().map_err(std::io::Error::other)?;
        writer.write_image_data(data).map_err(std::io::Error::other)?;
        writer.finish().map_err(std::io::Error::other)?;
    }
    Ok(out)
}
