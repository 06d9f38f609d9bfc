//! Fuzzes voxcast-io's DICOM series reader with arbitrary single Part 10 files: the element
//! structure check, dicom-rs' parser and pixel decoders (behind the containment), the RLE
//! and JPEG Extended decoders, and the series geometry.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    common::read_file("input.dcm", data, |path, limits| {
        let options = voxcast_io::dicom::DicomOptions::default();
        voxcast_io::dicom::read_dicom_series(&[path.to_path_buf()], &options, limits)
    });
});
