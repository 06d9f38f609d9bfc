//! NIfTI-1 and NIfTI-2 (`.nii`, `.nii.gz`, `.hdr`/`.img` pairs, the `.img` gzipped or not),
//! after the NIfTI-1 header definition (`nifti1.h`, NIfTI DFWG) and NIfTI-2 (`nifti2.h`).
//!
//! **Read:**
//! - Byte order from `sizeof_hdr` (348 for NIfTI-1, 540 for NIfTI-2, read in either order;
//!   the data has the header's byte order). gzip is told by its magic, not by the name.
//! - Magics `n+1`/`n+2` (one file; the data at `vox_offset`, after the header and any
//!   extensions, which are skipped) and `ni1`/`ni2` (a `.hdr` with its `.img` or `.img.gz`).
//! - Every integer and real `datatype`: uint8, int16, uint16 and float32 are kept;
//!   int8, int32, uint32, int64, uint64 and float64 convert by [`crate::scalar`]'s rule (the
//!   smallest native type that holds every value exactly, else f32; so the int32 CT of
//!   `ct-abdomen-nifti` becomes i16).
//! - `scl_slope`/`scl_inter`: a slope of 0 or not finite means no scaling, as does (1, 0).
//!   Otherwise the rescaled values become the smallest native integer type that holds them
//!   exactly when they are all integers, else f32 (`nifti/rescale.rs`).
//! - Geometry in **RAS+** (NIfTI's world; [`crate::Opened::space`] is
//!   [`AnatomicalSpace::Ras`]): the sform when `sform_code > 0` (spacing = the norms of its
//!   columns, direction = the normalised columns, origin = its offsets), else the qform when
//!   `qform_code > 0` (quaternion, `pixdim[1..4]`, `qoffset`, `qfac = pixdim[0]`, 0 taken as
//!   1), else the spec's "method 1": spacing `pixdim[1..4]` (absolute; 0 becomes 1), origin 0,
//!   identity, and no anatomical space. Spatial units (`xyzt_units`) are not converted.
//! - Dims 1 to 7: dims 1–3 are x, y, z (missing ones are 1); dims 4–7 together count the 3D
//!   frames. The first frame is read unless [`NiftiOptions::frame`] chooses another, and a
//!   file with several frames gets a warning that says which was read.
//!
//! **Rejected:** ANALYZE 7.5 headers (no NIfTI magic), complex, RGB, binary and float128
//! datatypes, `bitpix` that contradicts `datatype`, dims below 1, a `vox_offset` inside the
//! header, a frame past the last, and data shorter than the header claims (the error says
//! how many bytes were expected and found). Sizes are checked against [`Limits`] before any
//! allocation, and gzip data is inflated no further than the frame read.
//!
//! **Written** ([`write_nifti`]): NIfTI-1 single files, see [`write`].

mod header;
pub(crate) mod rescale;
mod write;

pub use header::{Header, Version};
pub use write::{write_nifti, write_nifti_in_space};

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use voxcast::volume::Geometry;
use voxcast::Volume;

use crate::limits::{check_file_holds, Limits};
use crate::opened::{geometry_from_axes, Opened};
use crate::orientation::AnatomicalSpace;
use crate::scalar::decode_scalars;
use crate::IoError;

/// The format's name in messages.
pub const FORMAT: &str = "NIfTI";

/// What to read from a NIfTI file.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct NiftiOptions {
    /// The 3D frame of a 4D (or higher) file, from 0.
    pub frame: usize,
}

/// True for the names NIfTI claims: `.nii`, `.nii.gz`, `.hdr`, `.hdr.gz`, `.img`, `.img.gz`.
pub fn is_nifti_name(path: &Path) -> bool {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("").to_ascii_lowercase();
    let name = name.strip_suffix(".gz").unwrap_or(&name);
    name.ends_with(".nii") || name.ends_with(".hdr") || name.ends_with(".img")
}

/// True when `path` (an `.img` or `.img.gz`) has a `.hdr` beside it (a NIfTI or ANALYZE pair).
pub fn has_header_beside(path: &Path) -> bool {
    let (header, _) = pair_paths(path);
    header != path && header.exists()
}

/// A file opened for reading, inflated on the fly when it starts with the gzip magic.
struct Source {
    reader: Box<dyn Read>,
    /// The file's length when it is not compressed (then `reader` may seek through `file`).
    plain_len: Option<u64>,
    /// Bytes consumed so far.
    position: u64,
}

impl Source {
    fn open(path: &Path) -> Result<Source, IoError> {
        let mut file = File::open(path).map_err(|e| IoError::os(path, e))?;
        let len = file.metadata().map_err(|e| IoError::os(path, e))?.len();
        let mut magic = [0u8; 2];
        let n = read_up_to(&mut file, &mut magic).map_err(|e| IoError::os(path, e))?;
        file.seek(SeekFrom::Start(0)).map_err(|e| IoError::os(path, e))?;
        if n == 2 && magic == [0x1f, 0x8b] {
            let reader = flate2::read::MultiGzDecoder::new(std::io::BufReader::new(file));
            Ok(Source { reader: Box::new(reader), plain_len: None, position: 0 })
        } else {
            Ok(Source { reader: Box::new(file), plain_len: Some(len), position: 0 })
        }
    }

    /// Reads up to `buf.len()` bytes; fewer only at the end of the stream.
    fn fill(&mut self, path: &Path, what: &str, buf: &mut [u8]) -> Result<usize, IoError> {
        let n = read_up_to(&mut self.reader, buf).map_err(|e| stream_error(path, what, e))?;
        self.position += n as u64;
        Ok(n)
    }

    /// Skips forward to byte `to` of the (decompressed) stream.
    fn skip_to(&mut self, path: &Path, what: &str, to: u64) -> Result<(), IoError> {
        let n = to.saturating_sub(self.position);
        let copied = std::io::copy(&mut (&mut self.reader).take(n), &mut std::io::sink())
            .map_err(|e| stream_error(path, what, e))?;
        self.position += copied;
        if copied < n {
            return Err(IoError::Truncated {
                path: path.into(),
                what: what.into(),
                expected: to,
                found: self.position,
            });
        }
        Ok(())
    }
}

fn read_up_to(reader: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match reader.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

fn stream_error(path: &Path, what: &str, e: std::io::Error) -> IoError {
    match e.kind() {
        std::io::ErrorKind::InvalidInput
        | std::io::ErrorKind::InvalidData
        | std::io::ErrorKind::UnexpectedEof => IoError::data(path, what, e.to_string()),
        _ => IoError::os(path, e),
    }
}

/// Reads the header of a NIfTI file (from a `.hdr` for a pair).
pub fn read_header(path: &Path) -> Result<Header, IoError> {
    let (header_path, _) = pair_paths(path);
    let mut source = Source::open(&header_path)?;
    read_header_from(&header_path, &mut source)
}

fn read_header_from(path: &Path, source: &mut Source) -> Result<Header, IoError> {
    let mut bytes = [0u8; header::NIFTI2_SIZE];
    let n = source.fill(path, "the NIfTI header", &mut bytes[..4])?;
    if n < 4 {
        return Err(IoError::Truncated {
            path: path.into(),
            what: "the NIfTI header".into(),
            expected: 4,
            found: n as u64,
        });
    }
    let (version, _) = header::detect(path, bytes[..4].try_into().expect("4 bytes"))?;
    let size = match version {
        Version::One => header::NIFTI1_SIZE,
        Version::Two => header::NIFTI2_SIZE,
    };
    let n = 4 + source.fill(path, "the NIfTI header", &mut bytes[4..size])?;
    header::parse(path, &bytes[..n])
}

/// The header file and the data file of `path`: the same file for `.nii`, the `.hdr` and
/// its `.img` (or `.img.gz`, whichever exists) for a pair named by either.
fn pair_paths(path: &Path) -> (PathBuf, PathBuf) {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    let lower = name.to_ascii_lowercase();
    let (stem_len, gz) = match lower.strip_suffix(".gz") {
        Some(s) => (s.len(), true),
        None => (lower.len(), false),
    };
    let base = &lower[..stem_len];
    let sibling = |ext: &str| -> PathBuf {
        let stem = &name[..stem_len - 4];
        let plain = path.with_file_name(format!("{stem}{ext}"));
        let zipped = path.with_file_name(format!("{stem}{ext}.gz"));
        let upper = path.with_file_name(format!("{stem}{}", ext.to_ascii_uppercase()));
        let first = if gz { zipped.clone() } else { plain.clone() };
        let found = [first, plain.clone(), zipped, upper].into_iter().find(|p| p.exists());
        found.unwrap_or(plain)
    };
    if base.ends_with(".hdr") {
        (path.to_path_buf(), sibling(".img"))
    } else if base.ends_with(".img") {
        (sibling(".hdr"), path.to_path_buf())
    } else {
        (path.to_path_buf(), path.to_path_buf())
    }
}

/// Where the voxels of the frame `options` chooses lie, when they can be read in place:
/// uncompressed (`.nii`, or a pair's `.img`), a type kept native (u8, u16, i16, f32) and no
/// rescaling. `None` for the rest (gzip, converted types, `scl_slope`), which only
/// [`read_nifti`] reads. The frame and the file's size are checked as [`read_nifti`] checks
/// them.
pub fn placement(
    path: &Path,
    options: &NiftiOptions,
) -> Result<Option<crate::bricks::Placement>, IoError> {
    let (header_path, data_path) = pair_paths(path);
    let mut source = Source::open(&header_path)?;
    let h = read_header_from(&header_path, &mut source)?;
    let Some(voxel_type) = h.scalar_type(&header_path)?.native() else { return Ok(None) };
    if h.rescale().is_some() {
        return Ok(None);
    }
    let (dims, frames) = h.dims_and_frames(&header_path)?;
    check_frame(&header_path, options, frames)?;
    let data_file = data_file(&h, &header_path, &data_path)?.to_path_buf();
    let data = if data_file == header_path { source } else { Source::open(&data_file)? };
    if data.plain_len.is_none() {
        return Ok(None);
    }
    let frame_bytes =
        Limits::unlimited().check_volume(&header_path, dims, voxel_type.size_bytes())?;
    let offset = frame_start(&header_path, &h, options, frame_bytes)?;
    let (geometry, space) = geometry(&header_path, &h, dims)?;
    Ok(Some(crate::bricks::Placement {
        file: data_file,
        offset,
        geometry,
        voxel_type,
        endian: h.endian,
        space,
    }))
}

/// Refuses a frame past the last.
fn check_frame(path: &Path, options: &NiftiOptions, frames: u64) -> Result<(), IoError> {
    if options.frame as u64 >= frames {
        return Err(IoError::InvalidRequest {
            path: path.into(),
            option: "--frame",
            message: format!(
                "frame {} asked, but the file holds {frames} (0 to {})",
                options.frame,
                frames - 1
            ),
        });
    }
    Ok(())
}

/// Where the chosen frame starts in the data file.
fn frame_start(
    path: &Path,
    h: &Header,
    options: &NiftiOptions,
    frame_bytes: u64,
) -> Result<u64, IoError> {
    let offset = h.data_offset(path)?;
    (options.frame as u64)
        .checked_mul(frame_bytes)
        .and_then(|b| b.checked_add(offset))
        .ok_or_else(|| IoError::header(path, "dim", "the frame's offset overflows"))
}

/// The file that holds the voxels: the header's own for `n+1`/`n+2`, the `.img` for a pair
/// (the magic and the name must agree).
fn data_file<'a>(
    h: &Header,
    header_path: &'a Path,
    data_path: &'a Path,
) -> Result<&'a Path, IoError> {
    if h.single_file {
        if data_path != header_path {
            return Err(IoError::header(
                header_path,
                "magic",
                "a .hdr/.img pair must have the magic ni1/ni2, not n+1/n+2",
            ));
        }
        Ok(header_path)
    } else {
        if data_path == header_path {
            return Err(IoError::header(
                header_path,
                "magic",
                "ni1/ni2 says the data is in a separate .img file; name the .hdr",
            ));
        }
        Ok(data_path)
    }
}

/// Reads a NIfTI-1 or NIfTI-2 volume (one frame of it).
pub fn read_nifti(path: &Path, options: &NiftiOptions, limits: &Limits) -> Result<Opened, IoError> {
    let (header_path, data_path) = pair_paths(path);
    let mut source = Source::open(&header_path)?;
    let h = read_header_from(&header_path, &mut source)?;
    let ty = h.scalar_type(&header_path)?;
    let (dims, frames) = h.dims_and_frames(&header_path)?;
    let mut warnings = Vec::new();
    check_frame(&header_path, options, frames)?;
    if frames > 1 {
        warnings.push(format!(
            "the file holds {frames} volumes; volume {} is read (choose with --frame)",
            options.frame
        ));
    }
    let frame_bytes = limits.check_volume(&header_path, dims, ty.size_bytes())?;
    let start = frame_start(&header_path, &h, options, frame_bytes)?;
    let data_file = data_file(&h, &header_path, &data_path)?;
    if data_file != header_path {
        source = Source::open(data_file)?;
    }
    let what = "the voxel data";
    let bytes = match source.plain_len {
        Some(len) => {
            check_file_holds(data_file, what, len, start, frame_bytes)?;
            let mut file = File::open(data_file).map_err(|e| IoError::os(data_file, e))?;
            file.seek(SeekFrom::Start(start)).map_err(|e| IoError::os(data_file, e))?;
            limits.read_exact(data_file, what, file, frame_bytes)?
        }
        None => {
            source.skip_to(data_file, "gzip data", start)?;
            let found_before = source.position;
            limits
                .read_exact(data_file, "gzip data", &mut source.reader, frame_bytes)
                .map_err(|e| match e {
                    IoError::Truncated { path, what, found, .. } => IoError::Truncated {
                        path,
                        what,
                        expected: start + frame_bytes,
                        found: found_before + found,
                    },
                    other => other,
                })
                .and_then(|bytes| {
                    // Inflate a little past the frame so that a stream cut at its end (the
                    // gzip trailer, with its CRC) is caught; the rest of a 4D file is not read.
                    std::io::copy(&mut (&mut source.reader).take(1 << 20), &mut std::io::sink())
                        .map_err(|e| stream_error(data_file, "gzip data", e))?;
                    Ok(bytes)
                })?
        }
    };
    let data = match h.rescale() {
        None => decode_scalars(&bytes, ty, h.endian),
        Some((slope, inter)) => rescale::rescale_scalars(&bytes, ty, h.endian, slope, inter),
    };
    drop(bytes);
    let (geometry, space) = geometry(&header_path, &h, dims)?;
    let volume = Volume::new(geometry, data)?;
    Ok(Opened { volume, format: FORMAT, space, warnings })
}

/// The grid the header describes, and its space: sform, else qform, else pixdim alone.
pub fn geometry(
    path: &Path,
    h: &Header,
    dims: [usize; 3],
) -> Result<(Geometry, Option<AnatomicalSpace>), IoError> {
    if h.sform_code > 0 {
        let s = &h.srow;
        let axes = std::array::from_fn(|j| [s[0][j], s[1][j], s[2][j]]);
        let origin = [s[0][3], s[1][3], s[2][3]];
        return Ok((
            geometry_from_axes(path, "srow", dims, axes, origin)?,
            Some(AnatomicalSpace::Ras),
        ));
    }
    if h.qform_code > 0 {
        let [b, c, d] = h.quatern;
        let r = quaternion_rotation(b, c, d);
        let qfac = if h.pixdim[0] < 0.0 { -1.0 } else { 1.0 };
        let step = |p: f64| if p > 0.0 && p.is_finite() { p } else { 1.0 };
        let sizes = [step(h.pixdim[1]), step(h.pixdim[2]), step(h.pixdim[3]) * qfac];
        let axes = std::array::from_fn(|j| std::array::from_fn(|row| r[row][j] * sizes[j]));
        return Ok((
            geometry_from_axes(path, "quatern", dims, axes, h.qoffset)?,
            Some(AnatomicalSpace::Ras),
        ));
    }
    let spacing = std::array::from_fn(|i| {
        let p = h.pixdim[i + 1].abs();
        if p > 0.0 && p.is_finite() {
            p
        } else {
            1.0
        }
    });
    let g = Geometry::with_spacing(dims, spacing)
        .map_err(|e| IoError::header(path, "pixdim", e.to_string()))?;
    Ok((g, None))
}

/// The rotation matrix (rows) of the unit quaternion (a, b, c, d), a = √(1 − b² − c² − d²),
/// as `nifti_quatern_to_mat44` computes it (NIfTI-1 header, "METHOD 2").
pub fn quaternion_rotation(b: f64, c: f64, d: f64) -> [[f64; 3]; 3] {
    let (mut a, mut b, mut c, mut d) = (1.0 - (b * b + c * c + d * d), b, c, d);
    if a < 1e-7 {
        // A 180° rotation (or round-off past it): renormalise (b, c, d).
        let n = 1.0 / (b * b + c * c + d * d).sqrt();
        b *= n;
        c *= n;
        d *= n;
        a = 0.0;
    } else {
        a = a.sqrt();
    }
    [
        [a * a + b * b - c * c - d * d, 2.0 * (b * c - a * d), 2.0 * (b * d + a * c)],
        [2.0 * (b * c + a * d), a * a + c * c - b * b - d * d, 2.0 * (c * d - a * b)],
        [2.0 * (b * d - a * c), 2.0 * (c * d + a * b), a * a + d * d - c * c - b * b],
    ]
}
