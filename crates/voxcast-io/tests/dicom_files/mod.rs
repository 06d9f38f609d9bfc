//! Small DICOM files made with dicom-rs for the tests: a 4×4 MR slice in any transfer
//! syntax (uncompressed, RLE Lossless, or 12-bit JPEG Extended made by [`jpeg_encoder`]),
//! with a referenced-image sequence, and room to change or remove attributes.

#![allow(dead_code)]

pub mod jpeg_encoder;

use std::path::{Path, PathBuf};

use dicom_core::value::{DataSetSequence, PixelFragmentSequence};
use dicom_core::{DataElement, PrimitiveValue, Tag, VR};
use dicom_dictionary_std::tags;
use dicom_object::{FileMetaTableBuilder, InMemDicomObject};

/// Explicit VR little endian.
pub const EXPLICIT: &str = "1.2.840.10008.1.2.1";
/// Implicit VR little endian.
pub const IMPLICIT: &str = "1.2.840.10008.1.2";
/// RLE Lossless.
pub const RLE: &str = "1.2.840.10008.1.2.5";
/// JPEG Extended (Process 2 & 4).
pub const JPEG_EXTENDED: &str = "1.2.840.10008.1.2.4.51";

/// Sets `tag` to the strings `values` (backslash-separated in the file).
pub fn strings(obj: &mut InMemDicomObject, tag: Tag, vr: VR, values: &[&str]) {
    let v: Vec<String> = values.iter().map(|s| s.to_string()).collect();
    obj.put(DataElement::new(tag, vr, PrimitiveValue::Strs(v.into())));
}

/// The attributes of a 4×4 MR slice of `bits` (8 or 16) bits, without its pixel data.
pub fn mr_slice(bits: u16) -> InMemDicomObject {
    let mut obj = InMemDicomObject::new_empty();
    let put = |o: &mut InMemDicomObject, tag, vr, v: PrimitiveValue| {
        o.put(DataElement::new(tag, vr, v));
    };
    put(&mut obj, tags::SOP_CLASS_UID, VR::UI, "1.2.840.10008.5.1.4.1.1.4".into());
    put(&mut obj, tags::SOP_INSTANCE_UID, VR::UI, "1.2.3.4".into());
    put(&mut obj, tags::MODALITY, VR::CS, "MR".into());
    put(&mut obj, tags::SERIES_INSTANCE_UID, VR::UI, "1.2.3".into());
    let mut item = InMemDicomObject::new_empty();
    put(&mut item, tags::REFERENCED_SOP_CLASS_UID, VR::UI, "1.2.840.10008.5.1.4.1.1.4".into());
    put(&mut item, tags::REFERENCED_SOP_INSTANCE_UID, VR::UI, "1.2.3.5".into());
    obj.put(DataElement::new(
        tags::REFERENCED_IMAGE_SEQUENCE,
        VR::SQ,
        DataSetSequence::from(vec![item]),
    ));
    strings(&mut obj, tags::IMAGE_POSITION_PATIENT, VR::DS, &["0", "0", "0"]);
    strings(&mut obj, tags::IMAGE_ORIENTATION_PATIENT, VR::DS, &["1", "0", "0", "0", "1", "0"]);
    strings(&mut obj, tags::PIXEL_SPACING, VR::DS, &["0.5", "0.5"]);
    put(&mut obj, tags::SAMPLES_PER_PIXEL, VR::US, PrimitiveValue::from(1u16));
    put(&mut obj, tags::PHOTOMETRIC_INTERPRETATION, VR::CS, "MONOCHROME2".into());
    put(&mut obj, tags::ROWS, VR::US, PrimitiveValue::from(4u16));
    put(&mut obj, tags::COLUMNS, VR::US, PrimitiveValue::from(4u16));
    put(&mut obj, tags::BITS_ALLOCATED, VR::US, PrimitiveValue::from(bits));
    put(&mut obj, tags::BITS_STORED, VR::US, PrimitiveValue::from(bits));
    put(&mut obj, tags::HIGH_BIT, VR::US, PrimitiveValue::from(bits - 1));
    put(&mut obj, tags::PIXEL_REPRESENTATION, VR::US, PrimitiveValue::from(0u16));
    obj
}

/// `frames` 16-bit frames of 4×4 as uncompressed pixel data: pixel i of frame f is
/// 100·i + f.
pub fn put_u16_pixels(obj: &mut InMemDicomObject, frames: u16) {
    let pixels: Vec<u16> = (0..frames).flat_map(|f| (0..16u16).map(move |i| i * 100 + f)).collect();
    obj.put(DataElement::new(tags::PIXEL_DATA, VR::OW, PrimitiveValue::U16(pixels.into())));
}

/// One 8-bit 4×4 frame as RLE Lossless (one literal run): pixel i is 9·i.
pub fn put_rle_pixels(obj: &mut InMemDicomObject) {
    let mut fragment = 1u32.to_le_bytes().to_vec();
    fragment.extend_from_slice(&64u32.to_le_bytes());
    fragment.resize(64, 0);
    fragment.push(15);
    fragment.extend((0..16u8).map(|i| i * 9));
    let seq = PixelFragmentSequence::new(vec![], vec![fragment]);
    obj.put(DataElement::new(tags::PIXEL_DATA, VR::OB, seq));
}

/// Encapsulated pixel data: `fragments` (each padded to an even length) after the Basic
/// Offset Table `offsets`.
pub fn put_fragments(obj: &mut InMemDicomObject, offsets: Vec<u32>, fragments: Vec<Vec<u8>>) {
    let fragments: Vec<Vec<u8>> = fragments
        .into_iter()
        .map(|mut f| {
            if f.len() % 2 == 1 {
                f.push(0);
            }
            f
        })
        .collect();
    let seq = PixelFragmentSequence::new(offsets, fragments);
    obj.put(DataElement::new(tags::PIXEL_DATA, VR::OB, seq));
}

/// Sets Rows, Columns, Bits Stored and High Bit.
pub fn set_size(obj: &mut InMemDicomObject, columns: u16, rows: u16, bits_stored: u16) {
    obj.put(DataElement::new(tags::ROWS, VR::US, PrimitiveValue::from(rows)));
    obj.put(DataElement::new(tags::COLUMNS, VR::US, PrimitiveValue::from(columns)));
    obj.put(DataElement::new(tags::BITS_STORED, VR::US, PrimitiveValue::from(bits_stored)));
    obj.put(DataElement::new(tags::HIGH_BIT, VR::US, PrimitiveValue::from(bits_stored - 1)));
}

/// One 12-bit 4×4 frame as JPEG Extended (quantisation by 2, a restart interval of 1):
/// pixel i is 250·i.
pub fn put_jpeg12_pixels(obj: &mut InMemDicomObject) {
    let pixels: Vec<u16> = (0..16u16).map(|i| 250 * i).collect();
    let o = jpeg_encoder::JpegOptions { quant: [2; 64], restart: 1, ..Default::default() };
    set_size(obj, 4, 4, 12);
    put_fragments(obj, vec![], vec![jpeg_encoder::encode_jpeg(&pixels, 4, 4, 1, &o)]);
}

/// Writes `obj` as a Part 10 file in `syntax`.
pub fn write(obj: InMemDicomObject, path: &Path, syntax: &str) -> PathBuf {
    let class = obj
        .element(tags::SOP_CLASS_UID)
        .ok()
        .and_then(|e| e.to_str().ok())
        .map(|s| s.trim_end_matches('\0').to_string())
        .unwrap_or_else(|| "1.2.840.10008.5.1.4.1.1.4".into());
    let meta = FileMetaTableBuilder::new()
        .transfer_syntax(syntax)
        .media_storage_sop_class_uid(class)
        .media_storage_sop_instance_uid("1.2.3.4");
    obj.with_meta(meta).unwrap().write_to_file(path).unwrap();
    path.to_path_buf()
}

/// The small slices of the byte-flip sweep: explicit and implicit VR (16 bits), RLE
/// (8 bits), JPEG Extended (12 bits), as (name, bytes).
pub fn small_slices(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    for (name, syntax) in [("explicit.dcm", EXPLICIT), ("implicit.dcm", IMPLICIT)] {
        let mut obj = mr_slice(16);
        put_u16_pixels(&mut obj, 1);
        let path = write(obj, &dir.join(name), syntax);
        out.push((name.to_string(), std::fs::read(path).unwrap()));
    }
    let mut obj = mr_slice(8);
    put_rle_pixels(&mut obj);
    let path = write(obj, &dir.join("rle.dcm"), RLE);
    out.push(("rle.dcm".to_string(), std::fs::read(path).unwrap()));
    let mut obj = mr_slice(16);
    put_jpeg12_pixels(&mut obj);
    let path = write(obj, &dir.join("jpeg12.dcm"), JPEG_EXTENDED);
    out.push(("jpeg12.dcm".to_string(), std::fs::read(path).unwrap()));
    out
}
