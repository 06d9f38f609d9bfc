//! The attributes of one DICOM file that a volume needs, read without its pixel data, and
//! the slices (frames) it contributes.

use std::path::{Path, PathBuf};

use std::borrow::Cow;
use std::sync::Arc;

use dicom_core::dictionary::{DataDictionary, DataDictionaryEntry, VirtualVr};
use dicom_core::{DataElement, PrimitiveValue, VR};
use dicom_dictionary_std::{tags, StandardDataDictionary};
use dicom_object::mem::InMemElement;
use dicom_object::{InMemDicomObject, OpenFileOptions};

use crate::IoError;

/// One 2D slice of a series: a single-frame file, or one frame of a multi-frame file.
#[derive(Debug, Clone)]
pub(crate) struct SliceMeta {
    /// The file.
    pub file: usize,
    /// The frame inside it.
    pub frame: u32,
    /// Image Position (Patient), if given.
    pub position: Option<[f64; 3]>,
    /// Image Orientation (Patient): row and column cosines, if given.
    pub orientation: Option<[f64; 6]>,
    /// Pixel Spacing (row spacing, column spacing), if given.
    pub pixel_spacing: Option<[f64; 2]>,
    /// Rescale Slope and Intercept (1, 0 when absent).
    pub rescale: (f64, f64),
    /// Instance Number (for the fallback order only).
    pub instance: i64,
}

/// The attributes of one file.
#[derive(Debug, Clone)]
pub(crate) struct FileMeta {
    /// The file.
    pub path: PathBuf,
    /// Series Instance UID ("" when empty or absent).
    pub series: String,
    /// Series Description.
    pub description: String,
    /// Modality.
    pub modality: String,
    /// Transfer Syntax UID.
    pub transfer_syntax: String,
    /// Rows.
    pub rows: u32,
    /// Columns.
    pub columns: u32,
    /// Samples per Pixel.
    pub samples: u16,
    /// Bits Allocated.
    pub bits_allocated: u16,
    /// Bits Stored.
    pub bits_stored: u16,
    /// High Bit.
    pub high_bit: u16,
    /// Pixel Representation 1 (two's complement).
    pub signed: bool,
    /// Photometric Interpretation.
    pub photometric: String,
    /// Number of Frames (1 when absent).
    pub frames: u32,
    /// Spacing Between Slices, else Slice Thickness.
    pub slice_step: Option<f64>,
    /// True when the frames carry their own positions (enhanced multi-frame objects).
    pub per_frame_positions: bool,
    /// What looked wrong in the file but was read anyway (warnings, without the path).
    pub notes: Vec<String>,
    /// The Modality LUT Sequence's table (0028,3000), applied instead of any rescale.
    pub modality_lut: Option<Arc<ModalityLut>>,
    /// True when Rescale Slope or Intercept is given beside a Modality LUT Sequence (the
    /// standard makes them mutually exclusive; the LUT is applied).
    pub lut_and_rescale: bool,
}

/// A Modality LUT (PS3.3 C.11.1): stored values `first`, `first + 1`, … map to `entries`;
/// values below `first` take the first entry, values past the last mapped one the last.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ModalityLut {
    /// The first stored value mapped (LUT Descriptor value 2).
    pub first: i64,
    /// The output values (LUT Data, LUT Descriptor value 1 of them; never empty).
    pub entries: Vec<i32>,
}

impl ModalityLut {
    /// The output value of the stored value `v`.
    pub fn apply(&self, v: f64) -> f64 {
        let last = self.entries.len() as i64 - 1;
        let i = (v as i64).saturating_sub(self.first).clamp(0, last);
        self.entries[i as usize] as f64
    }
}

/// The Modality LUT Sequence's first item (PS3.3 C.11.1.1.1), or None when absent.
///
/// LUT Descriptor: the number of entries (0 means 65536), the first stored value mapped (SS
/// when the pixel representation is signed, else US, whatever VR the file gives it), and the
/// bits per entry (1 to 16). LUT Data: one entry per 16-bit word (US or OW, masked to the
/// bits per entry; SS kept signed).
fn modality_lut(
    path: &Path,
    obj: &InMemDicomObject,
    signed: bool,
) -> Result<Option<ModalityLut>, IoError> {
    let Some(lut) = item(obj, tags::MODALITY_LUT_SEQUENCE) else { return Ok(None) };
    let field = "ModalityLUTSequence";
    let descriptor = lut
        .element_opt(tags::LUT_DESCRIPTOR)
        .ok()
        .flatten()
        .and_then(|e| e.to_multi_int::<i64>().ok())
        .filter(|d| d.len() == 3)
        .ok_or_else(|| IoError::header(path, field, "has no LUT Descriptor of 3 numbers"))?;
    let count = match descriptor[0] & 0xFFFF {
        0 => 65536,
        n => n as usize,
    };
    let word = (descriptor[1] & 0xFFFF) as u16;
    let first = if signed { word as i16 as i64 } else { word as i64 };
    let bits = descriptor[2];
    if !(1..=16).contains(&bits) {
        return Err(IoError::header(
            path,
            field,
            format!("LUT Descriptor gives {bits} bits per entry (8 or 16 expected)"),
        ));
    }
    let mask = ((1u32 << bits) - 1) as i32;
    let data = lut.element_opt(tags::LUT_DATA).ok().flatten();
    let entries: Vec<i32> = match data.and_then(|e| e.value().primitive()) {
        Some(PrimitiveValue::U16(v)) => v.iter().map(|&w| w as i32 & mask).collect(),
        Some(PrimitiveValue::I16(v)) => v.iter().map(|&w| w as i32).collect(),
        Some(PrimitiveValue::U8(b)) => {
            b.chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]]) as i32 & mask).collect()
        }
        Some(other) => other
            .to_multi_int::<i64>()
            .map_err(|e| IoError::header(path, field, format!("LUT Data: {e}")))?
            .into_iter()
            .map(|w| (w & 0xFFFF) as i32 & mask)
            .collect(),
        None => return Err(IoError::header(path, field, "has no LUT Data")),
    };
    if entries.len() < count {
        return Err(IoError::header(
            path,
            field,
            format!("LUT Data holds {} entries, the LUT Descriptor says {count}", entries.len()),
        ));
    }
    let mut entries = entries;
    entries.truncate(count);
    Ok(Some(ModalityLut { first, entries }))
}

/// `tag` of `obj`, its value re-read by the VR the standard dictionary gives where the file
/// stores it as UN (PS3.5 §6.2.2: a UN value is the bytes of the element's real VR; dicom-rs
/// keeps them as bytes, so a DS of "10\\10" would read as the numbers 49, 48, …).
fn element(obj: &InMemDicomObject, tag: dicom_object::Tag) -> Option<Cow<'_, InMemElement>> {
    let e = obj.element_opt(tag).ok().flatten()?;
    if e.vr() != VR::UN {
        return Some(Cow::Borrowed(e));
    }
    let vr = match StandardDataDictionary.by_tag(tag).map(|d| d.vr()) {
        Some(VirtualVr::Exact(vr)) => vr,
        Some(VirtualVr::Xs) => VR::US,
        _ => return Some(Cow::Borrowed(e)),
    };
    let bytes = e.value().to_bytes().ok()?;
    let words = |n: usize| bytes.chunks_exact(n).map(|c| c.to_vec()).collect::<Vec<_>>();
    let value = match vr {
        VR::DS
        | VR::IS
        | VR::CS
        | VR::UI
        | VR::LO
        | VR::SH
        | VR::ST
        | VR::LT
        | VR::UT
        | VR::UC
        | VR::PN
        | VR::DA
        | VR::TM
        | VR::DT
        | VR::AS
        | VR::AE => {
            let text = String::from_utf8_lossy(&bytes);
            let parts: Vec<String> = text
                .trim_end_matches(['\0', ' '])
                .split('\\')
                .map(|p| p.trim().to_string())
                .collect();
            PrimitiveValue::Strs(parts.into())
        }
        VR::US => {
            PrimitiveValue::U16(words(2).iter().map(|c| u16::from_le_bytes([c[0], c[1]])).collect())
        }
        VR::UL => PrimitiveValue::U32(
            words(4).iter().map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect(),
        ),
        VR::SS => {
            PrimitiveValue::I16(words(2).iter().map(|c| i16::from_le_bytes([c[0], c[1]])).collect())
        }
        VR::FL => PrimitiveValue::F32(
            words(4).iter().map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect(),
        ),
        VR::FD => PrimitiveValue::F64(
            words(8).iter().map(|c| f64::from_le_bytes(c[..8].try_into().expect("8"))).collect(),
        ),
        _ => return Some(Cow::Borrowed(e)),
    };
    Some(Cow::Owned(DataElement::new(tag, vr, value)))
}

fn text(obj: &InMemDicomObject, tag: dicom_object::Tag) -> String {
    element(obj, tag)
        .and_then(|e| e.to_str().ok().map(|s| s.trim_matches(['\0', ' ']).to_string()))
        .unwrap_or_default()
}

fn floats(obj: &InMemDicomObject, tag: dicom_object::Tag) -> Option<Vec<f64>> {
    element(obj, tag).and_then(|e| e.to_multi_float64().ok()).filter(|v| !v.is_empty())
}

fn float(obj: &InMemDicomObject, tag: dicom_object::Tag) -> Option<f64> {
    floats(obj, tag).map(|v| v[0])
}

fn uint(
    path: &Path,
    obj: &InMemDicomObject,
    tag: dicom_object::Tag,
    name: &str,
) -> Result<Option<u32>, IoError> {
    match element(obj, tag) {
        None => Ok(None),
        Some(e) => e
            .to_int::<u32>()
            .map(Some)
            .map_err(|err| IoError::header(path, name, format!("is not a number ({err})"))),
    }
}

fn required(
    path: &Path,
    obj: &InMemDicomObject,
    tag: dicom_object::Tag,
    name: &str,
) -> Result<u32, IoError> {
    uint(path, obj, tag, name)?.ok_or_else(|| IoError::header(path, name, "is missing"))
}

/// The first item of sequence `tag` in `obj`.
fn item(obj: &InMemDicomObject, tag: dicom_object::Tag) -> Option<&InMemDicomObject> {
    obj.element_opt(tag).ok().flatten().and_then(|e| e.items()).and_then(|items| items.first())
}

/// An attribute looked up in a functional-group item (per-frame first, then shared).
fn grouped(
    groups: [Option<&InMemDicomObject>; 2],
    sequence: dicom_object::Tag,
    tag: dicom_object::Tag,
) -> Option<Vec<f64>> {
    groups.into_iter().flatten().find_map(|g| item(g, sequence).and_then(|s| floats(s, tag)))
}

fn array<const N: usize>(
    path: &Path,
    v: Option<Vec<f64>>,
    name: &str,
) -> Result<Option<[f64; N]>, IoError> {
    match v {
        None => Ok(None),
        Some(v) if v.len() >= N && v.iter().all(|x| x.is_finite()) => {
            Ok(Some(std::array::from_fn(|i| v[i])))
        }
        Some(v) => Err(IoError::header(path, name, format!("{v:?} needs {N} finite numbers"))),
    }
}

/// True when the file has the DICOM magic `DICM` at byte 128 (a Part 10 file).
pub fn is_dicom_file(path: &Path) -> bool {
    use std::io::Read;
    let mut head = [0u8; 132];
    std::fs::File::open(path).and_then(|mut f| f.read_exact(&mut head)).is_ok()
        && &head[128..] == b"DICM"
}

/// Reads the attributes of `path` (everything before the pixel data) and its slices.
pub(crate) fn read_meta(index: usize, path: &Path) -> Result<(FileMeta, Vec<SliceMeta>), IoError> {
    super::structure::check_structure(path)?;
    read_attributes(index, path)
}

/// [`read_meta`], except that a file damaged only in or after its pixel data still gives its
/// attributes, with the damage beside them (a folder read then knows which series the
/// damaged file belongs to).
pub(crate) fn read_meta_lenient(
    index: usize,
    path: &Path,
) -> Result<(FileMeta, Vec<SliceMeta>, Option<IoError>), IoError> {
    let damage = match super::structure::check_structure_reporting(path) {
        Ok(()) => None,
        Err(d) if d.after_header => Some(d.error),
        Err(d) => return Err(d.error),
    };
    let (meta, slices) = read_attributes(index, path)?;
    Ok((meta, slices, damage))
}

/// The attributes and slices of `path`, whose structure has been checked up to its pixel
/// data.
fn read_attributes(index: usize, path: &Path) -> Result<(FileMeta, Vec<SliceMeta>), IoError> {
    let obj = crate::contain::contained(path, "DICOM", || {
        OpenFileOptions::new()
            .read_until(tags::PIXEL_DATA)
            .open_file(path)
            .map_err(|e| IoError::data(path, "DICOM", e.to_string()))
    })?;
    let transfer_syntax = obj.meta().transfer_syntax().trim_matches(['\0', ' ']).to_string();
    if obj.element_opt(tags::ROWS).ok().flatten().is_none()
        && obj.element_opt(tags::COLUMNS).ok().flatten().is_none()
    {
        use dicom_core::dictionary::UidDictionary;
        let class = text(&obj, tags::SOP_CLASS_UID);
        let class = class.trim_end_matches('\0');
        let name = dicom_dictionary_std::StandardSopClassDictionary
            .by_uid(class)
            .map(|e| format!(" ({})", e.name))
            .unwrap_or_default();
        if obj.meta().media_storage_sop_class_uid().trim_end_matches(['\0', ' '])
            == "1.2.840.10008.1.3.10"
        {
            return Err(IoError::data(
                path,
                "DICOM",
                "not an image: a DICOMDIR (an index of the files of a study): name the folder of one series",
            ));
        }
        let what = if class.is_empty() {
            "an object without a SOP Class UID".to_string()
        } else {
            format!("a {class}{name} object")
        };
        return Err(IoError::data(
            path,
            "DICOM",
            format!("not an image: {what}, without Rows or Columns"),
        ));
    }
    let rows = required(path, &obj, tags::ROWS, "Rows")?;
    let columns = required(path, &obj, tags::COLUMNS, "Columns")?;
    for (n, field) in [(rows, "Rows"), (columns, "Columns")] {
        if n == 0 {
            return Err(IoError::header(path, field, "is 0: an image has at least one"));
        }
    }
    let bits_allocated = required(path, &obj, tags::BITS_ALLOCATED, "BitsAllocated")? as u16;
    let bits_stored = uint(path, &obj, tags::BITS_STORED, "BitsStored")?
        .map(|b| b as u16)
        .unwrap_or(bits_allocated);
    let high_bit = uint(path, &obj, tags::HIGH_BIT, "HighBit")?
        .map(|b| b as u16)
        .unwrap_or(bits_stored.saturating_sub(1));
    let frames = match obj.element_opt(tags::NUMBER_OF_FRAMES).ok().flatten() {
        None => 1,
        Some(e) => e.to_int::<i64>().ok().filter(|n| (1..=u32::MAX as i64).contains(n)).ok_or_else(
            || {
                IoError::header(
                    path,
                    "NumberOfFrames",
                    format!("'{}' is not a frame count", e.to_str().unwrap_or_default()),
                )
            },
        )? as u32,
    };
    let meta = FileMeta {
        path: path.to_path_buf(),
        series: text(&obj, tags::SERIES_INSTANCE_UID),
        description: text(&obj, tags::SERIES_DESCRIPTION),
        modality: text(&obj, tags::MODALITY),
        transfer_syntax,
        rows,
        columns,
        samples: uint(path, &obj, tags::SAMPLES_PER_PIXEL, "SamplesPerPixel")?.unwrap_or(1) as u16,
        bits_allocated,
        bits_stored,
        high_bit,
        signed: uint(path, &obj, tags::PIXEL_REPRESENTATION, "PixelRepresentation")?.unwrap_or(0)
            == 1,
        photometric: text(&obj, tags::PHOTOMETRIC_INTERPRETATION),
        frames,
        slice_step: float(&obj, tags::SPACING_BETWEEN_SLICES)
            .filter(|s| *s > 0.0)
            .or(float(&obj, tags::SLICE_THICKNESS))
            .filter(|s| s.is_finite() && *s > 0.0),
        per_frame_positions: false,
        notes: Vec::new(),
        modality_lut: None,
        lut_and_rescale: false,
    };
    let mut meta = meta;
    meta.modality_lut = modality_lut(path, &obj, meta.signed)?.map(Arc::new);
    meta.lut_and_rescale = meta.modality_lut.is_some()
        && (element(&obj, tags::RESCALE_SLOPE).is_some()
            || element(&obj, tags::RESCALE_INTERCEPT).is_some());
    let instance =
        element(&obj, tags::INSTANCE_NUMBER).and_then(|e| e.to_int::<i64>().ok()).unwrap_or(0);
    let rescale = |o: &InMemDicomObject| -> (f64, f64) {
        (
            float(o, tags::RESCALE_SLOPE).unwrap_or(1.0),
            float(o, tags::RESCALE_INTERCEPT).unwrap_or(0.0),
        )
    };
    let shared = item(&obj, tags::SHARED_FUNCTIONAL_GROUPS_SEQUENCE);
    let per_frame = obj
        .element_opt(tags::PER_FRAME_FUNCTIONAL_GROUPS_SEQUENCE)
        .ok()
        .flatten()
        .and_then(|e| e.items());
    let mut slices = Vec::new();
    match per_frame {
        Some(items) if !items.is_empty() => {
            // Enhanced multi-frame: position, orientation, spacing and rescale per frame,
            // falling back to the shared functional groups.
            // One item per frame (PS3.3 C.7.6.16.1). More items than frames (pydicom's
            // liver_1frame.dcm: 3 items, 1 frame) are read as pydicom and GDCM read them:
            // the first Number of Frames items, with a warning; fewer is refused.
            if items.len() < frames as usize {
                return Err(IoError::header(
                    path,
                    "PerFrameFunctionalGroupsSequence",
                    format!("has {} items for {frames} frames (one per frame needed)", items.len()),
                ));
            }
            if items.len() > frames as usize {
                meta.notes.push(format!(
                    "PerFrameFunctionalGroupsSequence has {} items for {frames} frames: the first {frames} are read",
                    items.len()
                ));
            }
            let items = &items[..frames as usize];
            for (f, it) in items.iter().enumerate() {
                let groups = [Some(it), shared];
                let transform = groups
                    .into_iter()
                    .flatten()
                    .find_map(|g| item(g, tags::PIXEL_VALUE_TRANSFORMATION_SEQUENCE))
                    .map(rescale);
                slices.push(SliceMeta {
                    file: index,
                    frame: f as u32,
                    position: array(
                        path,
                        grouped(
                            groups,
                            tags::PLANE_POSITION_SEQUENCE,
                            tags::IMAGE_POSITION_PATIENT,
                        ),
                        "ImagePositionPatient",
                    )?,
                    orientation: array(
                        path,
                        grouped(
                            groups,
                            tags::PLANE_ORIENTATION_SEQUENCE,
                            tags::IMAGE_ORIENTATION_PATIENT,
                        ),
                        "ImageOrientationPatient",
                    )?,
                    pixel_spacing: array(
                        path,
                        grouped(groups, tags::PIXEL_MEASURES_SEQUENCE, tags::PIXEL_SPACING),
                        "PixelSpacing",
                    )?,
                    rescale: transform.unwrap_or_else(|| rescale(&obj)),
                    instance: instance.saturating_mul(1 << 20).saturating_add(f as i64),
                });
            }
            meta.per_frame_positions = slices.iter().all(|s| s.position.is_some());
            if meta.slice_step.is_none() {
                meta.slice_step = grouped(
                    [shared, items.first()],
                    tags::PIXEL_MEASURES_SEQUENCE,
                    tags::SPACING_BETWEEN_SLICES,
                )
                .or_else(|| {
                    grouped(
                        [shared, items.first()],
                        tags::PIXEL_MEASURES_SEQUENCE,
                        tags::SLICE_THICKNESS,
                    )
                })
                .map(|v| v[0])
                .filter(|s| s.is_finite() && *s > 0.0);
            }
            Ok((meta, slices))
        }
        _ => {
            let position =
                array(path, floats(&obj, tags::IMAGE_POSITION_PATIENT), "ImagePositionPatient")?;
            let orientation = array(
                path,
                floats(&obj, tags::IMAGE_ORIENTATION_PATIENT),
                "ImageOrientationPatient",
            )?;
            let pixel_spacing = array(path, floats(&obj, tags::PIXEL_SPACING), "PixelSpacing")?;
            for f in 0..frames {
                slices.push(SliceMeta {
                    file: index,
                    frame: f,
                    // Frames of a plain multi-frame object share one position; they are
                    // stacked along the normal by the slice step (see series.rs).
                    position: if frames == 1 { position } else { None },
                    orientation,
                    pixel_spacing,
                    rescale: rescale(&obj),
                    instance: instance.saturating_mul(1 << 20).saturating_add(f as i64),
                });
            }
            let offsets = floats(&obj, tags::GRID_FRAME_OFFSET_VECTOR).filter(|o| {
                frames > 1 && o.len() == frames as usize && o.iter().all(|v| v.is_finite())
            });
            if let (Some(p), Some(offsets)) = (position, offsets) {
                // RT Dose (PS3.3 C.8.8.3.2): each frame's offset along the normal, relative
                // to the position when the first is 0, else the coordinate along the normal.
                let normal = orientation.map(|o| cross(&o)).unwrap_or([0.0, 0.0, 1.0]);
                let along: f64 = (0..3).map(|i| p[i] * normal[i]).sum();
                let base = if offsets[0] == 0.0 { 0.0 } else { along };
                for sl in &mut slices {
                    let t = offsets[sl.frame as usize] - base;
                    sl.position = Some(std::array::from_fn(|i| p[i] + t * normal[i]));
                }
            } else if frames > 1 {
                if let (Some(p), Some(s)) = (position, meta.slice_step) {
                    // Stack the frames from the file's position along the normal.
                    let normal = orientation.map(|o| cross(&o)).unwrap_or([0.0, 0.0, 1.0]);
                    for sl in &mut slices {
                        let t = sl.frame as f64 * s;
                        sl.position = Some(std::array::from_fn(|i| p[i] + t * normal[i]));
                    }
                }
            }
            meta.per_frame_positions = false;
            Ok((meta, slices))
        }
    }
}

/// The slice normal: row cosines × column cosines, scaled to unit length (the cosines of a
/// file are rounded, so their cross product is not quite a unit vector).
pub(crate) fn cross(o: &[f64; 6]) -> [f64; 3] {
    let (r, c) = ([o[0], o[1], o[2]], [o[3], o[4], o[5]]);
    unit(cross3(r, c))
}

/// `a` × `b`.
pub(crate) fn cross3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// `v` scaled to unit length (`v` itself when it is zero).
pub(crate) fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    if n > 0.0 {
        v.map(|x| x / n)
    } else {
        v
    }
}
