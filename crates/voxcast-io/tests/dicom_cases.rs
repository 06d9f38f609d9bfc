//! DICOM objects as other projects' test data has them (pydicom's `rtdose.dcm`,
//! `rtplan.dcm`, …), made small here: each read as the reference readers read it, or refused
//! with its real cause.

#![cfg(feature = "dicom")]

mod dicom_files;

use dicom_core::{DataElement, PrimitiveValue, VR};
use dicom_dictionary_std::tags;
use dicom_files::{mr_slice, put_u16_pixels, strings, write, EXPLICIT};
use voxcast::volume::VoxelData;
use voxcast_io::{open, Limits, RawOptions};
use voxcast_testkit::scratch;

fn read(path: &std::path::Path) -> Result<voxcast_io::Opened, voxcast_io::IoError> {
    open(path.to_str().unwrap(), &RawOptions::default(), &Limits::default())
}

/// An RT Dose grid: one multi-frame object whose frames lie where its Grid Frame Offset
/// Vector says, relative to the position (first offset 0) or as coordinates along the normal.
#[test]
fn rt_dose_frames_lie_at_their_grid_frame_offsets() {
    let dir = scratch("dicom-rtdose");
    for (offsets, z0) in [(["0", "5", "10"], -761.87), (["-761.87", "-756.87", "-751.87"], -761.87)]
    {
        let mut obj = mr_slice(16);
        strings(&mut obj, tags::IMAGE_POSITION_PATIENT, VR::DS, &["189.4", "199.4", "-761.87"]);
        strings(&mut obj, tags::NUMBER_OF_FRAMES, VR::IS, &["3"]);
        strings(&mut obj, tags::GRID_FRAME_OFFSET_VECTOR, VR::DS, &offsets);
        put_u16_pixels(&mut obj, 3);
        let path = write(obj, &dir.join("dose.dcm"), EXPLICIT);
        let opened = read(&path).unwrap();
        let g = opened.volume.geometry();
        assert_eq!(g.dims(), [4, 4, 3]);
        assert_eq!(g.spacing(), [0.5, 0.5, 5.0], "{offsets:?}");
        let o = g.origin();
        assert!((o[0] - 189.4).abs() < 1e-9 && (o[2] - z0).abs() < 1e-9, "{o:?}");
        assert!(opened.warnings.is_empty(), "{:?}", opened.warnings);
        // Frame 2's first pixel is 0·100 + 2.
        assert_eq!(opened.volume.data().value_f32(32), 2.0);
    }
}

/// Pixel Spacing 0\0 is treated as a missing one: 1 mm, with a warning.
#[test]
fn zero_pixel_spacing_warns_and_reads() {
    let dir = scratch("dicom-spacing");
    let mut obj = mr_slice(16);
    strings(&mut obj, tags::PIXEL_SPACING, VR::DS, &["0", "0"]);
    put_u16_pixels(&mut obj, 1);
    let opened = read(&write(obj, &dir.join("s.dcm"), EXPLICIT)).unwrap();
    assert_eq!(opened.volume.geometry().spacing()[..2], [1.0, 1.0]);
    assert!(opened.warnings.iter().any(|w| w.contains("PixelSpacing")), "{:?}", opened.warnings);
    assert!(matches!(opened.volume.data(), VoxelData::U16(_)));
}

/// Objects that are not images, and an image of 0 rows, are refused with that cause.
#[test]
fn non_images_and_empty_images_name_the_cause() {
    let dir = scratch("dicom-not-images");
    let mut plan = dicom_object::InMemDicomObject::new_empty();
    plan.put(DataElement::new(
        tags::SOP_CLASS_UID,
        VR::UI,
        PrimitiveValue::from("1.2.840.10008.5.1.4.1.1.481.5"),
    ));
    plan.put(DataElement::new(tags::MODALITY, VR::CS, PrimitiveValue::from("RTPLAN")));
    let err = read(&write(plan, &dir.join("plan.dcm"), EXPLICIT)).unwrap_err().to_string();
    assert!(err.contains("not an image") && err.contains("RT Plan Storage"), "{err}");

    let mut empty = mr_slice(16);
    empty.put(DataElement::new(tags::ROWS, VR::US, PrimitiveValue::from(0u16)));
    put_u16_pixels(&mut empty, 0);
    let err = read(&write(empty, &dir.join("empty.dcm"), EXPLICIT)).unwrap_err().to_string();
    assert!(err.contains("Rows") && err.contains("is 0"), "{err}");
}

/// Values stored with VR UN are read by the VR the dictionary gives (pydicom does the same):
/// a Pixel Spacing of "0.7\0.7", a Rescale Slope of "2" and an intercept of "-5".
#[test]
fn values_stored_as_un_are_read_by_their_dictionary_vr() {
    let dir = scratch("dicom-un");
    let mut obj = mr_slice(16);
    let un = |text: &[u8]| PrimitiveValue::U8(text.to_vec().into());
    obj.put(DataElement::new(tags::PIXEL_SPACING, VR::UN, un(b"0.7\\0.7 ")));
    obj.put(DataElement::new(tags::RESCALE_SLOPE, VR::UN, un(b"2 ")));
    obj.put(DataElement::new(tags::RESCALE_INTERCEPT, VR::UN, un(b"-5")));
    put_u16_pixels(&mut obj, 1);
    let opened = read(&write(obj, &dir.join("un.dcm"), EXPLICIT)).unwrap();
    assert_eq!(opened.volume.geometry().spacing()[..2], [0.7, 0.7]);
    assert_eq!(opened.volume.dims(), [4, 4, 1]);
    // Pixel 3 is 300: 2·300 − 5.
    assert_eq!(opened.volume.data().value_f32(3), 595.0);
}

/// A Modality LUT Sequence (0028,3000) with `descriptor` and `data` (VR US).
fn put_modality_lut(obj: &mut dicom_object::InMemDicomObject, descriptor: [u16; 3], data: &[u16]) {
    let mut lut = dicom_object::InMemDicomObject::new_empty();
    lut.put(DataElement::new(
        tags::LUT_DESCRIPTOR,
        VR::US,
        PrimitiveValue::U16(descriptor.to_vec().into()),
    ));
    lut.put(DataElement::new(tags::LUT_DATA, VR::US, PrimitiveValue::U16(data.to_vec().into())));
    obj.put(DataElement::new(
        tags::MODALITY_LUT_SEQUENCE,
        VR::SQ,
        dicom_core::value::DataSetSequence::from(vec![lut]),
    ));
}

/// A Modality LUT Sequence is applied as PS3.3 C.11.1 says (pydicom-data's `mlut_18.dcm`):
/// values below the first mapped one take the first entry, values past the last the last;
/// a Rescale Slope beside it is not applied (with a warning); the voxel type is the smallest
/// that holds the output.
#[test]
fn a_modality_lut_sequence_maps_the_stored_values() {
    let dir = scratch("dicom-modality-lut");
    // Pixels are 0, 100, …, 1500: 200 is the first mapped value.
    let mut obj = mr_slice(16);
    // 301 entries from 200 on, entry i being 200·i.
    let data: Vec<u16> = (0..301).map(|i| 200 * i).collect();
    put_modality_lut(&mut obj, [301, 200, 16], &data);
    strings(&mut obj, tags::RESCALE_SLOPE, VR::DS, &["2"]);
    strings(&mut obj, tags::RESCALE_INTERCEPT, VR::DS, &["0"]);
    put_u16_pixels(&mut obj, 1);
    let opened = read(&write(obj, &dir.join("lut.dcm"), EXPLICIT)).unwrap();
    let VoxelData::U16(v) = opened.volume.data() else {
        panic!("{:?}", opened.volume.data().voxel_type())
    };
    assert_eq!(v[..7], [0, 0, 0, 20000, 40000, 60000, 60000]);
    assert!(
        opened.warnings.iter().any(|w| w.contains("the LUT is applied")),
        "{:?}",
        opened.warnings
    );
    assert!(!opened.warnings.iter().any(|w| w.contains("not applied")), "{:?}", opened.warnings);

    // 8 bits per entry, and a first mapped value that is negative for signed pixels
    // (65535 read as −1): pixel 0 is entry 1, every later one the last entry.
    let mut obj = mr_slice(16);
    obj.put(DataElement::new(tags::PIXEL_REPRESENTATION, VR::US, PrimitiveValue::from(1u16)));
    put_modality_lut(&mut obj, [3, 65535, 8], &[10, 20, 0x1FF]);
    put_u16_pixels(&mut obj, 1);
    let opened = read(&write(obj, &dir.join("lut8.dcm"), EXPLICIT)).unwrap();
    let VoxelData::U8(v) = opened.volume.data() else {
        panic!("{:?}", opened.volume.data().voxel_type())
    };
    assert_eq!(v[..3], [20, 255, 255]);
    assert!(opened.warnings.is_empty(), "{:?}", opened.warnings);

    // LUT Data shorter than the descriptor says: refused, naming it.
    let mut obj = mr_slice(16);
    put_modality_lut(&mut obj, [0, 0, 16], &[1, 2, 3]);
    put_u16_pixels(&mut obj, 1);
    let err = read(&write(obj, &dir.join("short.dcm"), EXPLICIT)).unwrap_err().to_string();
    assert!(err.contains("LUT Data holds 3 entries, the LUT Descriptor says 65536"), "{err}");
}

/// Rounded direction cosines (pydicom's `J2K_pixelrep_mismatch.dcm`: 0.9272\\−0.3746, of
/// length 1.0000125) are made unit vectors, so that an axis is as long as the Pixel Spacing
/// says (0.5, not 0.50000625).
#[test]
fn rounded_direction_cosines_become_unit_vectors() {
    let dir = scratch("dicom-cosines");
    let mut obj = mr_slice(16);
    strings(
        &mut obj,
        tags::IMAGE_ORIENTATION_PATIENT,
        VR::DS,
        &["1", "0", "0", "0", "0.9272", "-0.3746"],
    );
    put_u16_pixels(&mut obj, 1);
    let opened = read(&write(obj, &dir.join("oblique.dcm"), EXPLICIT)).unwrap();
    let d = opened.volume.geometry().direction();
    for axis in 0..3 {
        let length = (0..3).map(|i| d[i][axis] * d[i][axis]).sum::<f64>().sqrt();
        assert!((length - 1.0).abs() < 1e-12, "axis {axis}: {length} ({d:?})");
    }
    assert!(opened.warnings.is_empty(), "{:?}", opened.warnings);

    // Row and column cosines 84° apart are refused, naming the attribute.
    let mut obj = mr_slice(16);
    strings(&mut obj, tags::IMAGE_ORIENTATION_PATIENT, VR::DS, &["1", "0", "0", "0.1", "1", "0"]);
    put_u16_pixels(&mut obj, 1);
    let err = read(&write(obj, &dir.join("skew.dcm"), EXPLICIT)).unwrap_err().to_string();
    assert!(err.contains("ImageOrientationPatient") && err.contains("not perpendicular"), "{err}");
}

/// A PALETTE COLOR image (pydicom's `examples_palette.dcm`) is colour through a palette,
/// not grey values: refused naming its photometric interpretation.
#[test]
fn palette_colour_is_refused_naming_it() {
    let dir = scratch("dicom-palette");
    let mut obj = mr_slice(16);
    strings(&mut obj, tags::PHOTOMETRIC_INTERPRETATION, VR::CS, &["PALETTE COLOR"]);
    put_u16_pixels(&mut obj, 1);
    let err = read(&write(obj, &dir.join("palette.dcm"), EXPLICIT)).unwrap_err().to_string();
    assert!(err.contains("PALETTE COLOR") && err.contains("colour through a palette"), "{err}");
}

/// An enhanced object with `items` per-frame functional groups (each a Plane Position at
/// z = 2·i) for `frames` frames.
fn enhanced(frames: u16, items: usize) -> dicom_object::InMemDicomObject {
    let mut obj = mr_slice(16);
    strings(&mut obj, tags::NUMBER_OF_FRAMES, VR::IS, &[&frames.to_string()]);
    let items: Vec<_> = (0..items)
        .map(|i| {
            let mut position = dicom_object::InMemDicomObject::new_empty();
            let z = (2 * i).to_string();
            strings(&mut position, tags::IMAGE_POSITION_PATIENT, VR::DS, &["0", "0", &z]);
            let mut item = dicom_object::InMemDicomObject::new_empty();
            item.put(DataElement::new(
                tags::PLANE_POSITION_SEQUENCE,
                VR::SQ,
                dicom_core::value::DataSetSequence::from(vec![position]),
            ));
            item
        })
        .collect();
    obj.put(DataElement::new(
        tags::PER_FRAME_FUNCTIONAL_GROUPS_SEQUENCE,
        VR::SQ,
        dicom_core::value::DataSetSequence::from(items),
    ));
    put_u16_pixels(&mut obj, frames);
    obj
}

/// More per-frame functional groups than frames (pydicom's `liver_1frame.dcm`: 3 items for
/// 1 frame) are read as pydicom and GDCM read them: the first Number of Frames items, with
/// a warning. Fewer items than frames are refused.
#[test]
fn extra_per_frame_functional_groups_are_ignored_with_a_warning() {
    let dir = scratch("dicom-per-frame");
    let opened = read(&write(enhanced(2, 3), &dir.join("extra.dcm"), EXPLICIT)).unwrap();
    let g = opened.volume.geometry();
    assert_eq!(g.dims(), [4, 4, 2]);
    assert_eq!(g.spacing()[2], 2.0);
    assert!(
        opened.warnings.iter().any(|w| w.contains("3 items for 2 frames: the first 2 are read")),
        "{:?}",
        opened.warnings
    );
    let err = read(&write(enhanced(3, 2), &dir.join("few.dcm"), EXPLICIT)).unwrap_err();
    assert!(err.to_string().contains("has 2 items for 3 frames"), "{err}");
}

/// A study folder (series in subfolders) is not a volume: the error names the subfolders.
#[test]
fn a_folder_of_series_folders_names_them() {
    let dir = scratch("dicom-study");
    for series in ["series-a", "series-b"] {
        std::fs::create_dir_all(dir.join(series)).unwrap();
        let mut obj = mr_slice(16);
        put_u16_pixels(&mut obj, 1);
        write(obj, &dir.join(series).join("1.dcm"), EXPLICIT);
    }
    let err = read(&dir).unwrap_err().to_string();
    assert!(err.contains("2 of its subfolders hold DICOM files (series-a, series-b)"), "{err}");
}

/// A DICOMDIR-like object: the Media Storage Directory class, no image.
fn dicomdir(path: &std::path::Path) {
    let mut obj = dicom_object::InMemDicomObject::new_empty();
    obj.put(DataElement::new(
        tags::SOP_CLASS_UID,
        VR::UI,
        PrimitiveValue::from("1.2.840.10008.1.3.10"),
    ));
    obj.put(DataElement::new(tags::FILE_SET_ID, VR::CS, PrimitiveValue::from("TEST")));
    write(obj, path, EXPLICIT);
}

/// A DICOMDIR beside a series (named DICOMDIR, or known by its Media Storage Directory
/// class, as pydicom's `DICOMDIR-implicit`) is skipped: the folder reads as its series; a
/// folder holding only a DICOMDIR and series folders (nested, as in pydicom's
/// `dicomdirtests/`) names them; a DICOMDIR named on its own says what it is.
#[test]
fn a_dicomdir_is_skipped_in_a_folder() {
    let dir = scratch("dicom-dicomdir");
    let series = dir.join("series");
    std::fs::create_dir_all(&series).unwrap();
    for z in 0..2 {
        let mut obj = mr_slice(16);
        strings(&mut obj, tags::IMAGE_POSITION_PATIENT, VR::DS, &["0", "0", &z.to_string()]);
        put_u16_pixels(&mut obj, 1);
        write(obj, &series.join(format!("{z}.dcm")), EXPLICIT);
    }
    dicomdir(&series.join("DICOMDIR"));
    dicomdir(&series.join("index-copy"));
    let opened = read(&series).unwrap();
    assert_eq!(opened.volume.dims(), [4, 4, 2]);
    assert!(opened.warnings.is_empty(), "{:?}", opened.warnings);

    // A file set: its DICOMDIR, and series folders nested under patient and study folders.
    dicomdir(&dir.join("DICOMDIR"));
    let nested = dir.join("patient").join("study").join("mr");
    std::fs::create_dir_all(&nested).unwrap();
    std::fs::copy(series.join("0.dcm"), nested.join("0.dcm")).unwrap();
    let err = read(&dir).unwrap_err().to_string();
    assert!(
        err.contains("2 of its subfolders hold DICOM files (patient/study/mr, series)"),
        "{err}"
    );
    let err = read(&dir.join("DICOMDIR")).unwrap_err().to_string();
    assert!(err.contains("a DICOMDIR"), "{err}");
}

/// A folder with files that cannot be read (pydicom-data's `data/`, holding
/// `emri_small_jpeg_2k_lossless_too_short.dcm`) reads as its series, with a warning naming
/// each skipped file and its cause, as a DICOM browser imports what it can; but a file of
/// the series being read whose pixel data is damaged fails the read, naming it.
#[test]
fn unreadable_files_of_a_folder_are_skipped_unless_in_the_series() {
    let dir = scratch("dicom-damaged");
    let slice = |z: usize, series: &str| {
        let mut obj = mr_slice(16);
        strings(&mut obj, tags::IMAGE_POSITION_PATIENT, VR::DS, &["0", "0", &z.to_string()]);
        strings(&mut obj, tags::SERIES_INSTANCE_UID, VR::UI, &[series]);
        put_u16_pixels(&mut obj, 1);
        obj
    };
    for z in 0..2 {
        write(slice(z, "1.2.3"), &dir.join(format!("{z}.dcm")), EXPLICIT);
    }
    // Another series' file cut inside its pixel data, and a file that is DICM and noise.
    let cut = write(slice(5, "1.2.9"), &dir.join("cut.dcm"), EXPLICIT);
    let bytes = std::fs::read(&cut).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() - 10]).unwrap();
    let mut noise = vec![0u8; 128];
    noise.extend_from_slice(b"DICM");
    noise.extend_from_slice(&[0xFF; 40]);
    std::fs::write(dir.join("noise.dcm"), noise).unwrap();
    let opened = read(&dir).unwrap();
    assert_eq!(opened.volume.dims(), [4, 4, 2]);
    for name in ["cut.dcm", "noise.dcm"] {
        assert!(
            opened.warnings.iter().any(|w| w.starts_with("skipped") && w.contains(name)),
            "{name}: {:?}",
            opened.warnings
        );
    }
    // The cut file said to be of the series read: the read fails, naming it.
    write(slice(5, "1.2.3"), &cut, EXPLICIT);
    let bytes = std::fs::read(&cut).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() - 10]).unwrap();
    let err = read(&dir).unwrap_err().to_string();
    assert!(err.contains("cut.dcm") && err.lines().count() == 1, "{err}");
}
