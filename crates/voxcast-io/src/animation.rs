//! Animations of rendered frames (an orbit): animated PNG (APNG, every frame exact, alpha
//! kept) and GIF (256 colours per frame, NeuQuant; 1-bit transparency), each written whole.

use std::path::Path;

use crate::atomic::write_bytes_atomically;
use crate::png::samples8;
use crate::IoError;

/// An animation's file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AnimationFormat {
    /// Animated PNG: lossless, 8-bit RGB or RGBA.
    Apng,
    /// GIF89a: a palette of at most 256 colours per frame.
    Gif,
}

impl AnimationFormat {
    /// The format a file name asks for: `.gif` is GIF, `.png` and `.apng` APNG.
    pub fn from_path(path: &Path) -> Option<AnimationFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "gif" => Some(AnimationFormat::Gif),
            "png" | "apng" => Some(AnimationFormat::Apng),
            _ => None,
        }
    }
}

/// Frames of one size, 8-bit RGBA each, shown `delay_ms` apart, looping forever.
#[derive(Debug, Clone, Copy)]
pub struct Frames<'a> {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Each frame's RGBA bytes, row 0 at the top.
    pub rgba: &'a [&'a [u8]],
    /// The time each frame is shown.
    pub delay_ms: u16,
    /// Keep the alpha channel (a transparent background); otherwise the frames are opaque.
    pub alpha: bool,
}

/// Encodes `frames` as `format`.
pub fn encode_animation(frames: &Frames<'_>, format: AnimationFormat) -> std::io::Result<Vec<u8>> {
    let bad = |m: String| std::io::Error::new(std::io::ErrorKind::InvalidInput, m);
    let expected = frames.width.checked_mul(frames.height).and_then(|n| n.checked_mul(4));
    if frames.rgba.is_empty() {
        return Err(bad("an animation needs at least one frame".into()));
    }
    if let Some(i) = frames.rgba.iter().position(|f| Some(f.len()) != expected) {
        return Err(bad(format!(
            "frame {i} is not {}x{} RGBA pixels",
            frames.width, frames.height
        )));
    }
    match format {
        AnimationFormat::Apng => encode_apng(frames),
        AnimationFormat::Gif => encode_gif(frames),
    }
}

/// Encodes `frames` and writes them to `path` whole (a temporary file renamed).
pub fn write_animation(
    frames: &Frames<'_>,
    format: AnimationFormat,
    path: &Path,
) -> Result<(), IoError> {
    let bytes = encode_animation(frames, format).map_err(|e| IoError::os(path, e))?;
    write_bytes_atomically(path, &bytes)
}

fn encode_apng(frames: &Frames<'_>) -> std::io::Result<Vec<u8>> {
    let side = |n: usize| {
        u32::try_from(n).map_err(|_| std::io::Error::other(format!("side {n} is too large")))
    };
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut out, side(frames.width)?, side(frames.height)?);
        encoder.set_color(if frames.alpha { png::ColorType::Rgba } else { png::ColorType::Rgb });
        encoder.set_depth(png::BitDepth::Eight);
        let count = u32::try_from(frames.rgba.len()).map_err(std::io::Error::other)?;
        encoder.set_animated(count, 0).map_err(std::io::Error::other)?;
        encoder.set_frame_delay(frames.delay_ms, 1000).map_err(std::io::Error::other)?;
        let mut writer = encoder.write_header().map_err(std::io::Error::other)?;
        for rgba in frames.rgba {
            writer
                .write_image_data(&samples8(rgba, frames.alpha))
                .map_err(std::io::Error::other)?;
        }
        writer.finish().map_err(std::io::Error::other)?;
    }
    Ok(out)
}

fn encode_gif(frames: &Frames<'_>) -> std::io::Result<Vec<u8>> {
    let side = |n: usize| {
        u16::try_from(n).map_err(|_| {
            std::io::Error::other(format!("GIF sides are at most 65535 pixels, not {n}"))
        })
    };
    let (w, h) = (side(frames.width)?, side(frames.height)?);
    let mut out = Vec::new();
    {
        let mut encoder = gif::Encoder::new(&mut out, w, h, &[]).map_err(std::io::Error::other)?;
        encoder.set_repeat(gif::Repeat::Infinite).map_err(std::io::Error::other)?;
        for rgba in frames.rgba {
            let mut pixels = rgba.to_vec();
            if !frames.alpha {
                pixels.chunks_exact_mut(4).for_each(|p| p[3] = 255);
            }
            // Speed 10: NeuQuant's own default trade of quality for time.
            let mut frame = gif::Frame::from_rgba_speed(w, h, &mut pixels, 10);
            frame.delay = frames.delay_ms.div_ceil(10);
            frame.dispose = gif::DisposalMethod::Background;
            encoder.write_frame(&frame).map_err(std::io::Error::other)?;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_frames() -> (Vec<u8>, Vec<u8>) {
        let a: Vec<u8> = (0..4 * 3 * 2).map(|i| (i * 10) as u8).collect();
        let b: Vec<u8> = a.iter().map(|v| 255 - v).collect();
        (a, b)
    }

    /// The APNG holds every frame exactly, and its frame count and delay.
    #[test]
    fn apng_frames_decode_exactly() {
        let (a, b) = two_frames();
        let rgba = [&a[..], &b[..]];
        let frames = Frames { width: 3, height: 2, rgba: &rgba, delay_ms: 80, alpha: true };
        let bytes = encode_animation(&frames, AnimationFormat::Apng).unwrap();
        let mut reader = png::Decoder::new(std::io::Cursor::new(bytes)).read_info().unwrap();
        let control = reader.info().animation_control.unwrap();
        assert_eq!((control.num_frames, control.num_plays), (2, 0));
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        for want in [&a, &b] {
            let info = reader.next_frame(&mut buf).unwrap();
            assert_eq!(&buf[..info.buffer_size()], &want[..]);
            let fc = reader.info().frame_control.unwrap();
            assert_eq!((fc.delay_num, fc.delay_den), (80, 1000));
        }
    }

    /// The GIF has one image per frame, of the size given, looping.
    #[test]
    fn gif_has_every_frame() {
        let (a, b) = two_frames();
        let rgba = [&a[..], &b[..]];
        let frames = Frames { width: 3, height: 2, rgba: &rgba, delay_ms: 100, alpha: false };
        let bytes = encode_animation(&frames, AnimationFormat::Gif).unwrap();
        assert!(bytes.starts_with(b"GIF89a"));
        let mut decoder = gif::DecodeOptions::new();
        decoder.set_color_output(gif::ColorOutput::RGBA);
        let mut d = decoder.read_info(std::io::Cursor::new(bytes)).unwrap();
        let mut n = 0;
        while let Some(frame) = d.read_next_frame().unwrap() {
            assert_eq!((frame.width, frame.height, frame.delay), (3, 2, 10));
            n += 1;
        }
        assert_eq!(n, 2);
    }

    #[test]
    fn refuses_frames_of_the_wrong_size_and_none() {
        let a = [0u8; 10];
        let rgba = [&a[..]];
        let frames = Frames { width: 3, height: 2, rgba: &rgba, delay_ms: 100, alpha: false };
        assert!(encode_animation(&frames, AnimationFormat::Gif).is_err());
        let none = Frames { rgba: &[], ..frames };
        assert!(encode_animation(&none, AnimationFormat::Apng).is_err());
        assert_eq!(AnimationFormat::from_path(Path::new("o.GIF")), Some(AnimationFormat::Gif));
        assert_eq!(AnimationFormat::from_path(Path::new("o.mp4")), None);
    }
}
