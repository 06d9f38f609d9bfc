//! Grouping files into series, ordering the slices along the normal, the geometry, and the
//! pixel data of the chosen series.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dicom_dictionary_std::tags;
use dicom_pixeldata::PixelDecoder;
use voxcast::volume::{Geometry, VoxelData};
use voxcast::Volume;

use super::jpeg::{decode_jpeg, JPEG_EXTENDED};
use super::meta::{
    cross, cross3, is_dicom_file, read_meta, read_meta_lenient, unit, FileMeta, SliceMeta,
};
use super::rle::{decode_rle, RLE_LOSSLESS};
use super::{FrameShape, FORMAT, SPACE};
use crate::contain::contained;
use crate::limits::Limits;
use crate::nifti::rescale::{from_real, rescale_scalars};
use crate::opened::Opened;
use crate::raw::Endian;
use crate::scalar::{decode_scalars, ScalarType};
use crate::IoError;

/// What to read from a DICOM folder.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct DicomOptions {
    /// The Series Instance UID to read (needed when the folder holds several series).
    pub series: Option<String>,
}

/// One series found in a folder.
#[derive(Debug, Clone, PartialEq)]
pub struct SeriesInfo {
    /// Series Instance UID ("" when the files leave it empty).
    pub uid: String,
    /// Modality (CT, MR, …).
    pub modality: String,
    /// Series Description.
    pub description: String,
    /// Files in the series.
    pub files: usize,
    /// 2D slices (frames) in the series.
    pub slices: usize,
    /// Rows × columns of its first file.
    pub size: (u32, u32),
}

/// Transfer syntaxes whose pixel data this build decodes.
const TRANSFER_SYNTAXES: &[(&str, &str)] = &[
    ("1.2.840.10008.1.2", "implicit VR little endian"),
    ("1.2.840.10008.1.2.1", "explicit VR little endian"),
    ("1.2.840.10008.1.2.1.99", "deflated explicit VR little endian"),
    ("1.2.840.10008.1.2.4.50", "JPEG baseline"),
    ("1.2.840.10008.1.2.4.51", "JPEG extended"),
    ("1.2.840.10008.1.2.4.57", "JPEG lossless"),
    ("1.2.840.10008.1.2.4.70", "JPEG lossless SV1"),
    ("1.2.840.10008.1.2.4.90", "JPEG 2000 lossless"),
    ("1.2.840.10008.1.2.4.91", "JPEG 2000"),
    ("1.2.840.10008.1.2.5", "RLE lossless"),
];

/// The DICOM files named by `inputs`: folders (their DICOM files, sorted by name, but no
/// DICOMDIR) and files, each with whether it was found in a folder.
fn collect_files(inputs: &[PathBuf]) -> Result<Vec<(PathBuf, bool)>, IoError> {
    let mut files = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let mut found = Vec::new();
            for entry in std::fs::read_dir(input).map_err(|e| IoError::os(input, e))? {
                let path = entry.map_err(|e| IoError::os(input, e))?.path();
                if path.is_file() && is_dicom_file(&path) && !crate::open::is_dicomdir(&path) {
                    found.push((path, true));
                }
            }
            found.sort();
            files.extend(found);
        } else if is_dicom_file(input) {
            files.push((input.clone(), false));
        } else {
            return Err(IoError::header(
                input,
                "preamble",
                "no 'DICM' magic at byte 128 (not a DICOM Part 10 file)",
            ));
        }
    }
    if files.is_empty() {
        let at = inputs.first().cloned().unwrap_or_default();
        return Err(IoError::header(
            &at,
            "files",
            "no DICOM files (with 'DICM' at byte 128) found",
        ));
    }
    Ok(files)
}

/// The files of a folder read.
struct Scan {
    /// The readable files' attributes.
    metas: Vec<FileMeta>,
    /// Their slices.
    slices: Vec<SliceMeta>,
    /// Files of a folder whose attributes were read but whose pixel data is damaged: their
    /// Series Instance UID and the damage.
    damaged: Vec<(String, IoError)>,
    /// Files of a folder that could not be read (damaged before their pixel data, or not
    /// images: RT Plan, SR, …).
    skipped: Vec<IoError>,
}

/// Reads the attributes of every file. A file named on its own must read; a file found in
/// a folder that does not is set aside ([`Scan::damaged`], [`Scan::skipped`]), as a DICOM
/// browser imports what it can, unless no file of the folder reads (then the first error).
fn scan(inputs: &[PathBuf]) -> Result<Scan, IoError> {
    let files = collect_files(inputs)?;
    let mut scan =
        Scan { metas: Vec::new(), slices: Vec::new(), damaged: Vec::new(), skipped: Vec::new() };
    for (f, in_folder) in &files {
        let index = scan.metas.len();
        if !in_folder {
            let (m, s) = read_meta(index, f)?;
            scan.metas.push(m);
            scan.slices.extend(s);
            continue;
        }
        match read_meta_lenient(index, f) {
            Ok((m, s, None)) => {
                scan.metas.push(m);
                scan.slices.extend(s);
            }
            Ok((m, _, Some(damage))) => scan.damaged.push((m.series, damage)),
            Err(e) => scan.skipped.push(e),
        }
    }
    if scan.metas.is_empty() {
        if !scan.damaged.is_empty() {
            return Err(scan.damaged.swap_remove(0).1);
        }
        if !scan.skipped.is_empty() {
            return Err(scan.skipped.swap_remove(0));
        }
    }
    Ok(scan)
}

/// The series among `inputs` (folders or files), in the order of their UIDs.
pub fn list_series(inputs: &[PathBuf]) -> Result<Vec<SeriesInfo>, IoError> {
    let scan = scan(inputs)?;
    Ok(group(&scan.metas, &scan.slices))
}

fn group(metas: &[FileMeta], slices: &[SliceMeta]) -> Vec<SeriesInfo> {
    let mut series: BTreeMap<&str, SeriesInfo> = BTreeMap::new();
    for m in metas {
        let s = series.entry(&m.series).or_insert_with(|| SeriesInfo {
            uid: m.series.clone(),
            modality: m.modality.clone(),
            description: m.description.clone(),
            files: 0,
            slices: 0,
            size: (m.rows, m.columns),
        });
        s.files += 1;
    }
    for sl in slices {
        if let Some(s) = series.get_mut(metas[sl.file].series.as_str()) {
            s.slices += 1;
        }
    }
    series.into_values().collect()
}

/// How many files of a folder that could not be read are named in warnings (the rest are
/// counted).
const SKIPPED_SHOWN: usize = 3;

/// Reads one series of `inputs` (folders or files) as a volume.
pub fn read_dicom_series(
    inputs: &[PathBuf],
    options: &DicomOptions,
    limits: &Limits,
) -> Result<Opened, IoError> {
    let at = inputs.first().cloned().unwrap_or_default();
    let Scan { metas, slices, mut damaged, skipped } = scan(inputs)?;
    let found = group(&metas, &slices);
    if let Some(i) = damaged.iter().position(|(s, _)| options.series.as_ref() == Some(s)) {
        return Err(damaged.swap_remove(i).1);
    }
    let uid = match (&options.series, found.as_slice()) {
        (Some(uid), _) => {
            if !found.iter().any(|s| &s.uid == uid) {
                return Err(IoError::InvalidRequest {
                    path: at,
                    option: "--series",
                    message: format!("no series '{uid}' here (found: {})", uids(&found)),
                });
            }
            uid.clone()
        }
        (None, [one]) => one.uid.clone(),
        (None, _) => {
            return Err(IoError::InvalidRequest {
                path: at,
                option: "--series",
                message: format!("{} series found, choose one: {}", found.len(), uids(&found)),
            })
        }
    };
    // A file of the series whose pixel data is damaged fails the series, naming it.
    if let Some(i) = damaged.iter().position(|(s, _)| *s == uid) {
        return Err(damaged.swap_remove(i).1);
    }
    let mut slices: Vec<SliceMeta> =
        slices.into_iter().filter(|s| metas[s.file].series == uid).collect();
    let first = &metas[slices[0].file];
    check_consistent(&metas, &slices)?;
    let mut warnings = Vec::new();
    let (geometry, order_warnings) = order_and_geometry(&at, first, &mut slices)?;
    warnings.extend(order_warnings);
    let unread: Vec<&IoError> = skipped.iter().chain(damaged.iter().map(|(_, e)| e)).collect();
    warnings.extend(unread.iter().take(SKIPPED_SHOWN).map(|e| format!("skipped {e}")));
    if unread.len() > SKIPPED_SHOWN {
        warnings.push(format!(
            "skipped {} more files of the folder that could not be read",
            unread.len() - SKIPPED_SHOWN
        ));
    }
    let mut files: Vec<usize> = slices.iter().map(|s| s.file).collect();
    files.dedup();
    for m in files.iter().map(|&f| &metas[f]) {
        warnings.extend(m.notes.iter().map(|n| format!("{}: {n}", m.path.display())));
    }
    if let Some(m) = slices.iter().map(|s| &metas[s.file]).find(|m| m.lut_and_rescale) {
        warnings.push(format!(
            "{}: both a Modality LUT Sequence and Rescale Slope/Intercept (mutually exclusive, PS3.3 C.11.1): the LUT is applied",
            m.path.display()
        ));
    }
    if first.photometric == "MONOCHROME1" {
        warnings.push("MONOCHROME1: the values are kept as stored (higher values display darker in DICOM viewers)".into());
    }
    let dims = geometry.dims();
    let container = (first.bits_allocated / 8) as usize;
    limits.check_volume(&at, dims, container)?;
    let data = pixels(&metas, &slices, limits)?;
    let volume = Volume::new(geometry, data)?;
    Ok(Opened { volume, format: FORMAT, space: Some(SPACE), warnings })
}

fn uids(found: &[SeriesInfo]) -> String {
    found
        .iter()
        .map(|s| if s.uid.is_empty() { "(empty UID)".to_string() } else { s.uid.clone() })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Every file of the series must match the first in size, bits, sign and be decodable.
fn check_consistent(metas: &[FileMeta], slices: &[SliceMeta]) -> Result<(), IoError> {
    let first = &metas[slices[0].file];
    let mut seen = std::collections::BTreeSet::new();
    for s in slices {
        if !seen.insert(s.file) {
            continue;
        }
        let m = &metas[s.file];
        let p = &m.path;
        if !TRANSFER_SYNTAXES.iter().any(|(uid, _)| *uid == m.transfer_syntax) {
            return Err(IoError::unsupported_field(
                p,
                "TransferSyntaxUID",
                &m.transfer_syntax,
                "uncompressed little endian, deflate, JPEG, JPEG lossless, RLE and JPEG 2000 are read",
            ));
        }
        if m.samples != 1 {
            return Err(IoError::unsupported_field(
                p,
                "SamplesPerPixel",
                m.samples.to_string(),
                "grey images (1 sample) are read",
            ));
        }
        if m.photometric == "PALETTE COLOR" {
            return Err(IoError::unsupported_field(
                p,
                "PhotometricInterpretation",
                &m.photometric,
                "colour through a palette; voxcast reads grey images",
            ));
        }
        if ![8, 16, 32].contains(&m.bits_allocated) {
            return Err(IoError::unsupported_field(
                p,
                "BitsAllocated",
                m.bits_allocated.to_string(),
                "8, 16 or 32",
            ));
        }
        if m.bits_stored == 0
            || m.bits_stored > m.bits_allocated
            || m.high_bit >= m.bits_allocated
            || m.high_bit + 1 < m.bits_stored
        {
            return Err(IoError::header(
                p,
                "BitsStored",
                format!(
                    "{} with HighBit {} does not fit BitsAllocated {}",
                    m.bits_stored, m.high_bit, m.bits_allocated
                ),
            ));
        }
        let mixed = |field: &str, a: String, b: String| {
            IoError::header(
                p,
                field,
                format!(
                    "{a} differs from {b} in {} (a series with mixed sizes)",
                    first.path.display()
                ),
            )
        };
        if (m.rows, m.columns) != (first.rows, first.columns) {
            return Err(mixed(
                "Rows/Columns",
                format!("{}x{}", m.rows, m.columns),
                format!("{}x{}", first.rows, first.columns),
            ));
        }
        if (m.bits_allocated, m.bits_stored, m.signed)
            != (first.bits_allocated, first.bits_stored, first.signed)
        {
            return Err(mixed(
                "BitsAllocated/BitsStored/PixelRepresentation",
                format!("{}/{}/{}", m.bits_allocated, m.bits_stored, m.signed as u8),
                format!("{}/{}/{}", first.bits_allocated, first.bits_stored, first.signed as u8),
            ));
        }
    }
    Ok(())
}

fn close(a: &[f64], b: &[f64], tolerance: f64) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tolerance)
}

/// Sorts `slices` along the normal and works out the grid; warns about what looks wrong.
fn order_and_geometry(
    at: &Path,
    first: &FileMeta,
    slices: &mut [SliceMeta],
) -> Result<(Geometry, Vec<String>), IoError> {
    let mut warnings = Vec::new();
    let orientation = match slices[0].orientation {
        Some(o) => o,
        None => {
            warnings.push("no ImageOrientationPatient: axial slices assumed".into());
            [1.0, 0.0, 0.0, 0.0, 1.0, 0.0]
        }
    };
    let pixel_spacing = match slices[0].pixel_spacing {
        Some(s) if s.iter().all(|v| v.is_finite() && *v > 0.0) => s,
        Some(s) => {
            // As other viewers do (a missing one is treated alike).
            warnings.push(format!("PixelSpacing {s:?} is not positive: 1 mm assumed"));
            [1.0, 1.0]
        }
        None => {
            warnings.push("no PixelSpacing: 1 mm assumed".into());
            [1.0, 1.0]
        }
    };
    for s in slices.iter() {
        if let Some(o) = s.orientation {
            if !close(&o, &orientation, 1e-4) {
                return Err(IoError::header(
                    at,
                    "ImageOrientationPatient",
                    format!(
                        "{o:?} differs from {orientation:?} (slices of different orientations)"
                    ),
                ));
            }
        }
        if let Some(p) = s.pixel_spacing {
            if p != slices[0].pixel_spacing.unwrap_or(p) && !close(&p, &pixel_spacing, 1e-4) {
                return Err(IoError::header(
                    at,
                    "PixelSpacing",
                    format!("{p:?} differs from {pixel_spacing:?} (a series with mixed sizes)"),
                ));
            }
        }
    }
    let orientation = orthonormal(at, orientation, &mut warnings)?;
    let normal = cross(&orientation);
    let project = |p: &[f64; 3]| p[0] * normal[0] + p[1] * normal[1] + p[2] * normal[2];
    let n = slices.len();
    let step;
    let origin;
    if slices.iter().all(|s| s.position.is_some()) {
        slices.sort_by(|a, b| {
            let (pa, pb) = (project(&a.position.unwrap()), project(&b.position.unwrap()));
            pa.total_cmp(&pb).then(a.instance.cmp(&b.instance))
        });
        let d: Vec<f64> = slices.iter().map(|s| project(&s.position.unwrap())).collect();
        if let Some(i) = (1..n).find(|&i| (d[i] - d[i - 1]).abs() < 1e-4) {
            return Err(IoError::header(
                at,
                "ImagePositionPatient",
                format!("two slices lie at {:.4} mm along the normal (a multi-echo or 4D series?); voxcast reads 3D series", d[i]),
            ));
        }
        origin = slices[0].position.unwrap();
        if n > 1 {
            step = (d[n - 1] - d[0]) / (n - 1) as f64;
            spacing_warnings(&d, step, &mut warnings);
            let (p0, p1) = (slices[0].position.unwrap(), slices[n - 1].position.unwrap());
            let v: [f64; 3] = std::array::from_fn(|i| p1[i] - p0[i]);
            let along = project(&v);
            let off = (0..3).map(|i| (v[i] - along * normal[i]).powi(2)).sum::<f64>().sqrt();
            let degrees = off.atan2(along.abs()).to_degrees();
            if degrees > 0.05 {
                warnings.push(format!(
                    "slice positions drift off the slice normal by {degrees:.2}° (gantry tilt?); the volume is stacked along the normal"
                ));
            }
        } else {
            step = first.slice_step.unwrap_or(1.0);
        }
    } else {
        slices.sort_by_key(|s| s.instance);
        warnings.push("some slices have no ImagePositionPatient: ordered by InstanceNumber".into());
        origin = slices[0].position.unwrap_or([0.0; 3]);
        step = first.slice_step.unwrap_or(1.0);
    }
    let dims = [first.columns as usize, first.rows as usize, n];
    let direction = [
        [orientation[0], orientation[3], normal[0]],
        [orientation[1], orientation[4], normal[1]],
        [orientation[2], orientation[5], normal[2]],
    ];
    let bad =
        |field: &str, e: voxcast::volume::VolumeError| IoError::header(at, field, e.to_string());
    let g = Geometry::with_spacing(dims, [pixel_spacing[1], pixel_spacing[0], step])
        .map_err(|e| bad("PixelSpacing", e))?
        .with_direction(direction)
        .map_err(|e| bad("ImageOrientationPatient", e))?
        .with_origin(origin)
        .map_err(|e| bad("ImagePositionPatient", e))?;
    Ok((g, warnings))
}

/// How far the squared length of a cosine vector may be from 1, and their dot product from
/// 0, for them to count as rounded unit vectors (GDCM's `DirectionCosines::IsValid`).
const COSINE_TOLERANCE: f64 = 1e-3;

/// The row and column cosines `o` made orthonormal, as ITK's GDCMImageIO does after GDCM's
/// check: normal = unit(row × column), row = unit(column × normal), column = normal × row
/// (the column keeps its direction; the row loses any part along it). Cosines within
/// [`COSINE_TOLERANCE`] of unit length are rounding and are fixed silently; longer or shorter
/// ones are scaled to unit length with a warning (GDCM: "DirectionCosines was not
/// normalized. Fixed"). Row and column not perpendicular after that, or a zero vector, are
/// refused: GDCM falls back to axial cosines there, which would place the volume wrongly.
fn orthonormal(at: &Path, o: [f64; 6], warnings: &mut Vec<String>) -> Result<[f64; 6], IoError> {
    let (row, column) = ([o[0], o[1], o[2]], [o[3], o[4], o[5]]);
    let length = |v: [f64; 3]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let (lr, lc) = (length(row), length(column));
    if lr == 0.0 || lc == 0.0 {
        return Err(IoError::header(
            at,
            "ImageOrientationPatient",
            format!("{o:?} has a zero vector"),
        ));
    }
    let (row, column) = (unit(row), unit(column));
    let dot: f64 = (0..3).map(|i| row[i] * column[i]).sum();
    if dot.abs() >= COSINE_TOLERANCE {
        return Err(IoError::header(
            at,
            "ImageOrientationPatient",
            format!(
                "{o:?}: the row and column cosines are not perpendicular (they meet at {:.2}°)",
                dot.clamp(-1.0, 1.0).acos().to_degrees()
            ),
        ));
    }
    if (lr * lr - 1.0).abs() >= COSINE_TOLERANCE || (lc * lc - 1.0).abs() >= COSINE_TOLERANCE {
        warnings.push(format!(
            "ImageOrientationPatient {o:?}: cosine vectors of length {lr:.4} and {lc:.4} scaled to unit length"
        ));
    }
    let normal = unit(cross3(row, column));
    let row = unit(cross3(column, normal));
    let column = cross3(normal, row);
    Ok([row[0], row[1], row[2], column[0], column[1], column[2]])
}

/// Warns when the steps between sorted slice positions `d` are not all `mean`.
fn spacing_warnings(d: &[f64], mean: f64, warnings: &mut Vec<String>) {
    let steps: Vec<f64> = d.windows(2).map(|w| w[1] - w[0]).collect();
    let tolerance = (0.01 * mean).max(0.01);
    if steps.iter().all(|s| (s - mean).abs() <= tolerance) {
        return;
    }
    let min = steps.iter().copied().fold(f64::INFINITY, f64::min);
    let max = steps.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let gaps = steps.iter().filter(|s| **s > 1.5 * min).count();
    let missing = if gaps > 0 {
        format!("; {gaps} steps of 1.5× the smallest or more (missing slices?)")
    } else {
        String::new()
    };
    warnings.push(format!(
        "irregular slice spacing: steps from {min:.4} to {max:.4} mm, {mean:.4} mm on average is used{missing}"
    ));
}

/// The stored type of the series' samples.
fn stored_type(m: &FileMeta) -> ScalarType {
    match (m.bits_allocated, m.signed) {
        (8, false) => ScalarType::U8,
        (8, true) => ScalarType::I8,
        (16, false) => ScalarType::U16,
        (16, true) => ScalarType::I16,
        (_, false) => ScalarType::U32,
        (_, true) => ScalarType::I32,
    }
}

/// A file's decoded frames: by dicom-rs, or by our own RLE ([`decode_rle`]) and JPEG
/// Extended ([`decode_jpeg`]) decoders (frames of `.1` bytes).
enum Frames {
    Decoded(dicom_pixeldata::DecodedPixelData<'static>),
    Own(Vec<u8>, usize),
}

impl Frames {
    fn frame(&self, path: &Path, frame: u32) -> Result<&[u8], IoError> {
        match self {
            Frames::Decoded(d) => d
                .frame_data(frame)
                .map_err(|e| IoError::data(path, "PixelData", format!("frame {frame}: {e}"))),
            Frames::Own(bytes, len) => {
                let at = frame as usize * len;
                bytes.get(at..at + len).ok_or_else(|| {
                    IoError::data(path, "PixelData", format!("frame {frame} is missing"))
                })
            }
        }
    }
}

/// Decodes the slices in order: each file once for its consecutive slices.
fn pixels(metas: &[FileMeta], slices: &[SliceMeta], limits: &Limits) -> Result<VoxelData, IoError> {
    let first = &metas[slices[0].file];
    let ty = stored_type(first);
    let container = (first.bits_allocated / 8) as usize;
    let frame_len = first.rows as usize * first.columns as usize * container;
    let shift = (first.high_bit + 1 - first.bits_stored) as u32;
    let bits = first.bits_stored as u32;
    let mut bytes: Vec<u8> = Vec::new();
    let mut cached: Option<(usize, Frames)> = None;
    for s in slices {
        let m = &metas[s.file];
        if cached.as_ref().map(|c| c.0) != Some(s.file) {
            let obj = contained(&m.path, "DICOM", || {
                dicom_object::open_file(&m.path)
                    .map_err(|e| IoError::data(&m.path, "DICOM", e.to_string()))
            })?;
            limits.check_bytes(&m.path, "the pixel data", frame_len as u64 * m.frames as u64)?;
            let pixel_data = obj.element(tags::PIXEL_DATA).ok();
            let native =
                pixel_data.and_then(|e| e.value().primitive().map(|_| e.header().len.get()));
            if let Some(stored) = native {
                // Uncompressed: the file must hold every frame before any is decoded.
                let need = frame_len as u64 * m.frames as u64;
                let stored = stored.map_or(0, u64::from);
                if stored < need {
                    return Err(IoError::data(
                        &m.path,
                        "PixelData",
                        format!(
                            "holds {stored} bytes; {} frames of {}x{} at {} bits need {need}",
                            m.frames, m.columns, m.rows, m.bits_allocated
                        ),
                    ));
                }
            }
            let fragments = pixel_data.and_then(|e| e.value().fragments());
            let offsets = pixel_data.and_then(|e| e.value().offset_table()).unwrap_or(&[]);
            let shape = FrameShape {
                rows: m.rows,
                columns: m.columns,
                samples: m.samples,
                bits_allocated: m.bits_allocated,
                frames: m.frames,
            };
            let frames = match (m.transfer_syntax.as_str(), fragments) {
                (RLE_LOSSLESS, Some(fragments)) => {
                    Frames::Own(decode_rle(&m.path, fragments, &shape)?, frame_len)
                }
                (JPEG_EXTENDED, Some(fragments)) => {
                    Frames::Own(decode_jpeg(&m.path, fragments, offsets, &shape)?, frame_len)
                }
                _ => Frames::Decoded(contained(&m.path, "PixelData", || {
                    obj.decode_pixel_data()
                        .map(|d| d.to_owned())
                        .map_err(|e| IoError::data(&m.path, "PixelData", e.to_string()))
                })?),
            };
            cached = Some((s.file, frames));
        }
        let frame = cached.as_ref().expect("just filled").1.frame(&m.path, s.frame)?;
        if frame.len() != frame_len {
            return Err(IoError::data(
                &m.path,
                "PixelData",
                format!("frame {} has {} bytes, {frame_len} expected", s.frame, frame.len()),
            ));
        }
        bytes.try_reserve(frame_len).map_err(|_| IoError::LimitExceeded {
            path: m.path.clone(),
            what: "the volume's data".into(),
            requested: (bytes.len() + frame_len) as u64,
            limit: limits.max_bytes,
            unit: "bytes",
        })?;
        push_masked(&mut bytes, frame, container, shift, bits, first.signed);
    }
    drop(cached);
    if slices.iter().any(|s| metas[s.file].modality_lut.is_some()) {
        // A Modality LUT (PS3.3 C.11.1) instead of the rescale, per file.
        return Ok(from_real(|| {
            bytes.chunks_exact(frame_len).zip(slices).flat_map(move |(chunk, s)| {
                let lut = metas[s.file].modality_lut.as_deref();
                let (slope, inter) = s.rescale;
                let rescaled = !identity_rescale(&s.rescale);
                chunk.chunks_exact(container).map(move |c| {
                    let v = sample(c, ty);
                    match lut {
                        Some(lut) => lut.apply(v),
                        None if rescaled => v * slope + inter,
                        None => v,
                    }
                })
            })
        }));
    }
    let rescales: Vec<(f64, f64)> = slices.iter().map(|s| s.rescale).collect();
    if rescales.iter().all(identity_rescale) {
        return Ok(decode_scalars(&bytes, ty, Endian::Little));
    }
    if rescales.iter().all(|r| *r == rescales[0]) {
        let (slope, inter) = rescales[0];
        return Ok(rescale_scalars(&bytes, ty, Endian::Little, slope, inter));
    }
    // A rescale per slice (PET, some MR): each slice its own slope and intercept.
    let per_slice = frame_len;
    Ok(from_real(|| {
        bytes.chunks_exact(per_slice).zip(&rescales).flat_map(move |(chunk, &(slope, inter))| {
            chunk.chunks_exact(container).map(move |c| sample(c, ty) * slope + inter)
        })
    }))
}

/// True when a Rescale Slope/Intercept leaves the values as stored (or is unusable).
fn identity_rescale(r: &(f64, f64)) -> bool {
    *r == (1.0, 0.0) || r.0 == 0.0 || !r.0.is_finite() || !r.1.is_finite()
}

/// A little-endian sample of `ty` as f64.
fn sample(c: &[u8], ty: ScalarType) -> f64 {
    match ty {
        ScalarType::U8 => c[0] as f64,
        ScalarType::I8 => c[0] as i8 as f64,
        ScalarType::U16 => u16::from_le_bytes([c[0], c[1]]) as f64,
        ScalarType::I16 => i16::from_le_bytes([c[0], c[1]]) as f64,
        ScalarType::U32 => u32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f64,
        _ => i32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f64,
    }
}

/// Appends the samples of `frame` (little-endian containers of `container` bytes) shifted
/// down to their high bit, masked to `bits` and sign-extended when `signed`.
fn push_masked(
    out: &mut Vec<u8>,
    frame: &[u8],
    container: usize,
    shift: u32,
    bits: u32,
    signed: bool,
) {
    let full = bits == 8 * container as u32 && shift == 0;
    if full {
        out.extend_from_slice(frame);
        return;
    }
    let mask: u32 = if bits >= 32 { u32::MAX } else { (1u32 << bits) - 1 };
    for c in frame.chunks_exact(container) {
        let mut raw = [0u8; 4];
        raw[..container].copy_from_slice(c);
        let mut v = (u32::from_le_bytes(raw) >> shift) & mask;
        if signed && bits < 32 && v & (1 << (bits - 1)) != 0 {
            v |= !mask;
        }
        out.extend_from_slice(&v.to_le_bytes()[..container]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masks_and_sign_extends() {
        let mut out = Vec::new();
        // 12 bits stored in 16: 0xF800 has overlay bits above bit 11.
        push_masked(&mut out, &0xF123u16.to_le_bytes(), 2, 0, 12, false);
        assert_eq!(u16::from_le_bytes([out[0], out[1]]), 0x0123);
        out.clear();
        push_masked(&mut out, &0x0FFFu16.to_le_bytes(), 2, 0, 12, true);
        assert_eq!(i16::from_le_bytes([out[0], out[1]]), -1);
    }

    /// Rounded cosines (J2K_pixelrep_mismatch.dcm's 0.9272\\−0.3746, of length 1.0000125)
    /// become unit vectors silently; far from unit ones with a warning; skew ones are refused.
    #[test]
    fn direction_cosines_are_made_orthonormal() {
        let at = Path::new("x.dcm");
        let mut w = Vec::new();
        let o = orthonormal(at, [1.0, 0.0, 0.0, 0.0, 0.9272, -0.3746], &mut w).unwrap();
        let len = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!((len(&o[..3]) - 1.0).abs() < 1e-15 && (len(&o[3..]) - 1.0).abs() < 1e-15);
        // The column keeps its direction.
        assert!((o[4] / o[5] - 0.9272 / -0.3746).abs() < 1e-12, "{o:?}");
        assert!(w.is_empty(), "{w:?}");
        let exact = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
        assert_eq!(orthonormal(at, exact, &mut w).unwrap(), exact);
        assert_eq!(orthonormal(at, [2.0, 0.0, 0.0, 0.0, 0.5, 0.0], &mut w).unwrap(), exact);
        assert_eq!(w.len(), 1, "{w:?}");
        let err = orthonormal(at, [1.0, 0.0, 0.0, 0.1, 1.0, 0.0], &mut w).unwrap_err();
        assert!(err.to_string().contains("not perpendicular"), "{err}");
    }

    #[test]
    fn irregular_steps_warn() {
        let mut w = Vec::new();
        spacing_warnings(&[0.0, 2.0, 4.0, 6.0], 2.0, &mut w);
        assert!(w.is_empty());
        spacing_warnings(&[0.0, 2.0, 6.0, 8.0], 8.0 / 3.0, &mut w);
        assert_eq!(w.len(), 1);
        assert!(w[0].contains("missing slices"), "{}", w[0]);
    }
}
