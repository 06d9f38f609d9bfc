//! Image stacks: multi-page TIFF files (`.tif`, `.tiff`), and folders of numbered 2D slices
//! (PNG or TIFF, one slice per file), through the `tiff` and `png` crates.
//!
//! **Read:**
//! - Every page (TIFF) or file (folder) is one slice: x = columns, y = rows (row 0 first),
//!   z = the page order, or the numeric order of the folder's file names (the last run of
//!   digits in each name: `slice2.png` before `slice10.png`). Files of other extensions in
//!   the folder are ignored; gaps in the numbering are reported as a warning.
//! - Greyscale samples: TIFF 8/16/32/64-bit unsigned and signed integers and 16/32/64-bit
//!   floats (`SampleFormat`); PNG 1/2/4/8/16-bit grey. u8, u16, i16 and f32 stay as they are,
//!   the other types convert by [`crate::scalar`]'s rule, f16 and f64 become f32. RGB and
//!   RGBA pages (TIFF or PNG) whose colour channels are all equal are read as grey (alpha is
//!   dropped); TIFF compression: none, LZW, Deflate, PackBits.
//! - Spacing from the caller (`--spacing`; 1, 1, 1 otherwise): TIFF resolution tags are not
//!   read. The origin is 0 and the direction the identity; there is no anatomical space.
//!
//! **Rejected** (the message names the colour and its samples per pixel): colour that is not
//! grey, RGB stored one plane per sample (`PlanarConfiguration` 2), palette, CMYK, YCbCr,
//! Lab and multi-band pages, JPEG- and fax-compressed TIFF, pages or slices whose size or
//! sample type differ from the first, a multi-page TIFF inside a slice folder, duplicate
//! slice numbers, and anything over the [`Limits`] (checked page by page before each is
//! decoded).

use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use tiff::decoder::{Decoder, DecodingResult};
use tiff::ColorType;
use voxcast::volume::Geometry;
use voxcast::Volume;

use crate::limits::Limits;
use crate::opened::Opened;
use crate::raw::Endian;
use crate::scalar::{decode_scalars, ScalarType};
use crate::IoError;

/// The format name of a multi-page TIFF.
pub const FORMAT_TIFF: &str = "TIFF stack";
/// The format name of a folder of slices.
pub const FORMAT_SLICES: &str = "image-slice folder";

/// One decoded slice: little-endian sample bytes of one type.
struct Slice {
    width: u32,
    height: u32,
    ty: ScalarType,
    bytes: Vec<u8>,
}

/// Slices gathered into one volume, checked against the first and the limits.
struct Stack<'a> {
    limits: &'a Limits,
    first: Option<(u32, u32, ScalarType)>,
    count: usize,
    bytes: Vec<u8>,
}

impl Stack<'_> {
    /// Checks that one more `width`×`height` slice of `ty` fits the limits (before decoding it).
    fn check_next(
        &self,
        path: &Path,
        width: u32,
        height: u32,
        ty: ScalarType,
    ) -> Result<(), IoError> {
        let dims = [width as usize, height as usize, self.count + 1];
        self.limits.check_volume(path, dims, ty.size_bytes()).map(|_| ())
    }

    fn push(&mut self, path: &Path, what: &str, slice: Slice) -> Result<(), IoError> {
        let this = (slice.width, slice.height, slice.ty);
        match self.first {
            None => self.first = Some(this),
            Some(first) if first != this => {
                return Err(IoError::header(
                    path,
                    what,
                    format!(
                        "{}x{} {} differs from the first slice's {}x{} {}",
                        this.0,
                        this.1,
                        this.2.name(),
                        first.0,
                        first.1,
                        first.2.name()
                    ),
                ))
            }
            Some(_) => {}
        }
        self.bytes.extend_from_slice(&slice.bytes);
        self.count += 1;
        Ok(())
    }

    fn finish(self, path: &Path, spacing: Option<[f64; 3]>) -> Result<Volume, IoError> {
        let (w, h, ty) =
            self.first.ok_or_else(|| IoError::header(path, "slices", "no image slices found"))?;
        let dims = [w as usize, h as usize, self.count];
        let data = decode_scalars(&self.bytes, ty, Endian::Little);
        let g = Geometry::with_spacing(dims, spacing.unwrap_or([1.0; 3]))?;
        Ok(Volume::new(g, data)?)
    }
}

fn tiff_error(path: &Path, e: tiff::TiffError) -> IoError {
    match e {
        tiff::TiffError::IoError(e) if e.kind() != std::io::ErrorKind::UnexpectedEof => {
            IoError::os(path, e)
        }
        tiff::TiffError::UnsupportedError(u) => {
            IoError::unsupported_field(path, "TIFF", u.to_string(), "")
        }
        tiff::TiffError::LimitsExceeded => IoError::LimitExceeded {
            path: path.into(),
            what: "a TIFF page".into(),
            requested: u64::MAX,
            limit: u64::MAX,
            unit: "bytes",
        },
        other => IoError::data(path, "TIFF data", other.to_string()),
    }
}

fn open_tiff(path: &Path, limits: &Limits) -> Result<Decoder<BufReader<File>>, IoError> {
    let file = File::open(path).map_err(|e| IoError::os(path, e))?;
    let mut tl = tiff::decoder::Limits::default();
    tl.decoding_buffer_size = usize::try_from(limits.max_bytes).unwrap_or(usize::MAX);
    Ok(Decoder::new(BufReader::new(file)).map_err(|e| tiff_error(path, e))?.with_limits(tl))
}

/// What voxcast reads of TIFF colour, for messages.
const GREY_PAGES: &str =
    "voxcast reads grey pages, and interleaved RGB ones whose channels are all equal: convert to grey first";

/// A page's colour in words, with its samples per pixel (for messages).
fn colour_words(color: ColorType) -> String {
    let (what, samples) = match color {
        ColorType::Gray(_) => ("grey", 1),
        ColorType::GrayA(_) => ("grey with alpha", 2),
        ColorType::RGB(_) => ("RGB", 3),
        ColorType::RGBA(_) => ("RGBA", 4),
        ColorType::Palette(_) => ("palette (colour-mapped)", 1),
        ColorType::CMYK(_) => ("CMYK", 4),
        ColorType::CMYKA(_) => ("CMYK with alpha", 5),
        ColorType::YCbCr(_) => ("YCbCr", 3),
        ColorType::Lab(_) => ("CIE L*a*b*", 3),
        ColorType::Multiband { num_samples, .. } => ("multi-band", num_samples),
        _ => ("unknown colour", 0),
    };
    match samples {
        0 => what.to_string(),
        1 => format!("{what}, 1 sample per pixel"),
        n => format!("{what}, {n} samples per pixel"),
    }
}

/// The first value of an unsigned tag: writers may give one per sample (`SampleFormat` 1, 1,
/// 1 for RGB), which a single-value read refuses as "tag has invalid type".
fn first_value(
    path: &Path,
    decoder: &mut Decoder<BufReader<File>>,
    tag: tiff::tags::Tag,
) -> Result<Option<u16>, IoError> {
    let values = decoder.find_tag_unsigned_vec::<u16>(tag).map_err(|e| tiff_error(path, e))?;
    Ok(values.and_then(|v| v.first().copied()))
}

/// The sample type of a TIFF page, before it is decoded.
fn tiff_page_type(
    path: &Path,
    decoder: &mut Decoder<BufReader<File>>,
) -> Result<ScalarType, IoError> {
    // Palette pages: the decoder refuses them with words of its own; name them here.
    let photometric = first_value(path, decoder, tiff::tags::Tag::PhotometricInterpretation)?;
    if photometric == Some(3) {
        return Err(IoError::unsupported_field(
            path,
            "PhotometricInterpretation",
            format!("3: {}", colour_words(ColorType::Palette(0))),
            GREY_PAGES,
        ));
    }
    let color = decoder.colortype().map_err(|e| tiff_error(path, e))?;
    let bits = match color {
        ColorType::Gray(b) => b,
        ColorType::RGB(b) | ColorType::RGBA(b) | ColorType::GrayA(b) => {
            // One plane per sample: the decoder gives the first plane only, so the page would
            // look short; say what it is instead.
            let planar =
                first_value(path, decoder, tiff::tags::Tag::PlanarConfiguration)?.unwrap_or(1);
            if planar == 2 {
                return Err(IoError::unsupported_field(
                    path,
                    "PlanarConfiguration",
                    format!("2: {} in separate planes", colour_words(color)),
                    GREY_PAGES,
                ));
            }
            b
        }
        other => {
            return Err(IoError::unsupported_field(
                path,
                "PhotometricInterpretation",
                colour_words(other),
                GREY_PAGES,
            ))
        }
    };
    let format = first_value(path, decoder, tiff::tags::Tag::SampleFormat)?.unwrap_or(1);
    let ty = match (format, bits) {
        (1, 8) => ScalarType::U8,
        (1, 16) => ScalarType::U16,
        (1, 32) => ScalarType::U32,
        (1, 64) => ScalarType::U64,
        (2, 8) => ScalarType::I8,
        (2, 16) => ScalarType::I16,
        (2, 32) => ScalarType::I32,
        (2, 64) => ScalarType::I64,
        (3, 16) | (3, 32) => ScalarType::F32,
        (3, 64) => ScalarType::F64,
        _ => {
            return Err(IoError::unsupported_field(
                path,
                "BitsPerSample",
                format!("{bits} (SampleFormat {format})"),
                "8, 16, 32 and 64-bit integer and 16, 32, 64-bit float samples are read",
            ))
        }
    };
    Ok(ty)
}

/// Decodes the current TIFF page into grey little-endian bytes.
fn tiff_page(
    path: &Path,
    decoder: &mut Decoder<BufReader<File>>,
    ty: ScalarType,
) -> Result<Slice, IoError> {
    let (width, height) = decoder.dimensions().map_err(|e| tiff_error(path, e))?;
    let color = decoder.colortype().map_err(|e| tiff_error(path, e))?;
    let channels = match color {
        ColorType::Gray(_) => 1,
        ColorType::GrayA(_) => 2,
        ColorType::RGB(_) => 3,
        ColorType::RGBA(_) => 4,
        _ => unreachable!("checked by tiff_page_type"),
    };
    let image = decoder.read_image().map_err(|e| tiff_error(path, e))?;
    macro_rules! grey {
        ($v:expr, $x:ident => $to:expr) => {{
            let v = $v;
            let pixels = (width as usize) * (height as usize);
            if v.len() < pixels * channels {
                return Err(IoError::data(
                    path,
                    "TIFF data",
                    format!(
                        "the page holds {} samples, fewer than {width}x{height} pixels of {} need",
                        v.len(),
                        colour_words(color)
                    ),
                ));
            }
            let mut bytes = Vec::with_capacity(pixels * ty.size_bytes());
            for px in v.chunks_exact(channels).take(pixels) {
                let colour = if channels >= 3 { &px[..3] } else { &px[..1] };
                if colour.iter().any(|c| *c != colour[0]) {
                    return Err(IoError::unsupported_field(
                        path,
                        "PhotometricInterpretation",
                        format!("{} with colour", colour_words(color)),
                        GREY_PAGES,
                    ));
                }
                let $x = colour[0];
                bytes.extend_from_slice(&$to);
            }
            bytes
        }};
    }
    let bytes = match image {
        DecodingResult::U8(v) => grey!(v, x => [x]),
        DecodingResult::U16(v) => grey!(v, x => x.to_le_bytes()),
        DecodingResult::U32(v) => grey!(v, x => x.to_le_bytes()),
        DecodingResult::U64(v) => grey!(v, x => x.to_le_bytes()),
        DecodingResult::I8(v) => grey!(v, x => x.to_le_bytes()),
        DecodingResult::I16(v) => grey!(v, x => x.to_le_bytes()),
        DecodingResult::I32(v) => grey!(v, x => x.to_le_bytes()),
        DecodingResult::I64(v) => grey!(v, x => x.to_le_bytes()),
        DecodingResult::F16(v) => grey!(v, x => x.to_f32().to_le_bytes()),
        DecodingResult::F32(v) => grey!(v, x => x.to_le_bytes()),
        DecodingResult::F64(v) => grey!(v, x => x.to_le_bytes()),
    };
    Ok(Slice { width, height, ty, bytes })
}

/// Reads every page of a multi-page TIFF as the slices of a volume.
pub fn read_tiff_stack(
    path: &Path,
    spacing: Option<[f64; 3]>,
    limits: &Limits,
) -> Result<Opened, IoError> {
    let mut decoder = open_tiff(path, limits)?;
    let mut stack = Stack { limits, first: None, count: 0, bytes: Vec::new() };
    loop {
        let ty = tiff_page_type(path, &mut decoder)?;
        let (w, h) = decoder.dimensions().map_err(|e| tiff_error(path, e))?;
        stack.check_next(path, w, h, ty)?;
        let slice = tiff_page(path, &mut decoder, ty)?;
        stack.push(path, &format!("page {}", stack.count), slice)?;
        if !decoder.more_images() {
            break;
        }
        decoder.next_image().map_err(|e| tiff_error(path, e))?;
    }
    let volume = stack.finish(path, spacing)?;
    Ok(Opened::plain(volume, FORMAT_TIFF))
}

/// The image files of a folder, in the numeric order of the last number in their names,
/// with a warning when the numbers have gaps.
pub fn numbered_slices(dir: &Path) -> Result<(Vec<PathBuf>, Vec<String>), IoError> {
    let mut found: Vec<(u128, String, PathBuf)> = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| IoError::os(dir, e))? {
        let entry = entry.map_err(|e| IoError::os(dir, e))?;
        let path = entry.path();
        let Some(name) = path.file_name().and_then(|n| n.to_str()).map(str::to_owned) else {
            continue;
        };
        let lower = name.to_ascii_lowercase();
        if name.starts_with('.')
            || !(lower.ends_with(".png") || lower.ends_with(".tif") || lower.ends_with(".tiff"))
        {
            continue;
        }
        let stem = &name[..name.rfind('.').unwrap_or(name.len())];
        let number = last_number(stem).ok_or_else(|| {
            IoError::header(&path, "file name", "has no number to order the slices by")
        })?;
        found.push((number, name, path));
    }
    found.sort();
    if let Some(w) = found.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(IoError::header(
            dir,
            "file names",
            format!("'{}' and '{}' have the same slice number {}", w[0].1, w[1].1, w[0].0),
        ));
    }
    let mut warnings = Vec::new();
    if let (Some(first), Some(last)) = (found.first(), found.last()) {
        let span = last.0 - first.0 + 1;
        if span != found.len() as u128 {
            warnings.push(format!(
                "slice numbers {}..{} have {} gaps (missing slices?)",
                first.0,
                last.0,
                span - found.len() as u128
            ));
        }
    }
    Ok((found.into_iter().map(|(_, _, p)| p).collect(), warnings))
}

/// The last run of ASCII digits in `s` (at most 38 digits), as a number.
fn last_number(s: &str) -> Option<u128> {
    let end = s.rfind(|c: char| c.is_ascii_digit())? + 1;
    let start = s[..end].rfind(|c: char| !c.is_ascii_digit()).map(|i| i + 1).unwrap_or(0);
    s[start..end].parse().ok()
}

/// Reads a folder of numbered PNG or TIFF slices as a volume.
pub fn read_slice_folder(
    dir: &Path,
    spacing: Option<[f64; 3]>,
    limits: &Limits,
) -> Result<Opened, IoError> {
    let (files, warnings) = numbered_slices(dir)?;
    if files.is_empty() {
        return Err(IoError::header(
            dir,
            "slices",
            "the folder holds no .png, .tif or .tiff files",
        ));
    }
    let mut stack = Stack { limits, first: None, count: 0, bytes: Vec::new() };
    for file in &files {
        let lower = file.to_string_lossy().to_ascii_lowercase();
        let slice = if lower.ends_with(".png") {
            png_slice(file, &stack)?
        } else {
            let mut decoder = open_tiff(file, limits)?;
            let ty = tiff_page_type(file, &mut decoder)?;
            let (w, h) = decoder.dimensions().map_err(|e| tiff_error(file, e))?;
            stack.check_next(file, w, h, ty)?;
            let slice = tiff_page(file, &mut decoder, ty)?;
            if decoder.more_images() {
                return Err(IoError::header(
                    file,
                    "pages",
                    "a slice of a folder must be a single-page TIFF",
                ));
            }
            slice
        };
        stack.push(file, "size", slice)?;
    }
    let volume = stack.finish(dir, spacing)?;
    Ok(Opened { volume, format: FORMAT_SLICES, space: None, warnings })
}

/// Decodes one PNG slice into grey little-endian bytes.
fn png_slice(path: &Path, stack: &Stack<'_>) -> Result<Slice, IoError> {
    let file = File::open(path).map_err(|e| IoError::os(path, e))?;
    let mut decoder = png::Decoder::new(BufReader::new(file));
    decoder.set_transformations(png::Transformations::EXPAND);
    let png_error = |e: png::DecodingError| match e {
        png::DecodingError::IoError(e) if e.kind() != std::io::ErrorKind::UnexpectedEof => {
            IoError::os(path, e)
        }
        other => IoError::data(path, "PNG data", other.to_string()),
    };
    let mut reader = decoder.read_info().map_err(png_error)?;
    let info = reader.info();
    let (width, height) = (info.width, info.height);
    let color = info.color_type;
    if matches!(color, png::ColorType::Indexed) {
        return Err(IoError::unsupported_field(
            path,
            "PNG colour type",
            "palette",
            "grey PNGs are read",
        ));
    }
    let (out_color, depth) = reader.output_color_type();
    let ty = if depth == png::BitDepth::Sixteen { ScalarType::U16 } else { ScalarType::U8 };
    stack.check_next(path, width, height, ty)?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| IoError::data(path, "PNG data", "the image size overflows"))?;
    let mut buf = vec![0u8; size];
    let frame = reader.next_frame(&mut buf).map_err(png_error)?;
    let channels = out_color.samples();
    let sample = if ty == ScalarType::U16 { 2 } else { 1 };
    let line = frame.line_size;
    let mut bytes = Vec::with_capacity(width as usize * height as usize * sample);
    for row in buf.chunks(line).take(height as usize) {
        for px in row.chunks_exact(channels * sample).take(width as usize) {
            let colour = if channels >= 3 { &px[..3 * sample] } else { &px[..sample] };
            let first = &colour[..sample];
            if colour.chunks_exact(sample).any(|c| c != first) {
                return Err(IoError::unsupported_field(
                    path,
                    "PNG colour type",
                    "RGB with colour",
                    "grey PNGs (or RGB with equal channels) are read",
                ));
            }
            if sample == 2 {
                // PNG samples are big-endian.
                bytes.extend_from_slice(&[first[1], first[0]]);
            } else {
                bytes.push(first[0]);
            }
        }
    }
    Ok(Slice { width, height, ty, bytes })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_sort_numerically() {
        assert_eq!(last_number("slice_010"), Some(10));
        assert_eq!(last_number("a2b33"), Some(33));
        assert_eq!(last_number("scan"), None);
        assert_eq!(last_number("7"), Some(7));
    }
}
