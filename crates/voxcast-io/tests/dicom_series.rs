//! DICOM series: the shared series against the reference decode (uncompressed MR and
//! JPEG 2000 CT), ordering by position not by name, truncated files, mixed sizes, series
//! choice, and the warnings for missing slices.

#![cfg(feature = "dicom")]

mod common;

use std::path::{Path, PathBuf};

use common::*;
use voxcast::volume::VoxelType;
use voxcast_io::dicom::{list_series, read_dicom_series, DicomOptions};
use voxcast_io::{AnatomicalSpace, IoError, Limits, Opened};
use voxcast_testkit::{data_dir, scratch};

fn read(dir: &Path) -> Result<Opened, IoError> {
    read_dicom_series(&[dir.to_path_buf()], &DicomOptions::default(), &Limits::default())
}

fn dicom_files(dir: &Path) -> Vec<PathBuf> {
    let mut f: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "dcm"))
        .collect();
    f.sort();
    f
}

#[test]
fn shared_series_match_the_reference_decode() {
    let Some(data) = data_dir() else { return };
    let cases = [
        ("dicom-mr-t1-brain", VoxelType::U16),
        // Stored uint16, intercept -1024: Hounsfield units in i16.
        ("dicom-ct-j2k", VoxelType::I16),
    ];
    for (folder, ty) in cases {
        let r = reference(&data, folder);
        let opened = read(&data.join(folder)).unwrap_or_else(|e| panic!("{folder}: {e}"));
        let v = &opened.volume;
        assert_eq!(v.voxel_type(), ty, "{folder}");
        assert_eq!(opened.space, Some(AnatomicalSpace::Lps));
        check_against_reference(v, &r);
        let g = &r["geometry"];
        assert_close3(v.geometry().spacing(), &g["spacing"], 1e-9, folder);
        assert_close3(v.geometry().origin(), &g["origin"], 1e-6, folder);
        assert_close33(v.geometry().direction(), &g["direction"], 1e-9, folder);
        assert!(opened.warnings.is_empty(), "{folder}: {:?}", opened.warnings);
    }
}

#[test]
fn voxcast_info_lists_the_series_of_a_folder() {
    let Some(data) = data_dir() else { return };
    let found = list_series(&[data.join("dicom-ct-j2k")]).unwrap();
    assert_eq!(found.len(), 1);
    assert_eq!(found[0].uid, "", "the files leave SeriesInstanceUID empty");
    assert_eq!((found[0].files, found[0].slices, found[0].size), (20, 20, (512, 512)));
}

/// Copies `files` into `dir` under the given names.
fn copy_as(files: &[PathBuf], dir: &Path, name: impl Fn(usize) -> String) {
    for (i, f) in files.iter().enumerate() {
        std::fs::copy(f, dir.join(name(i))).unwrap();
    }
}

#[test]
fn slices_are_ordered_by_position_not_by_name() {
    let Some(data) = data_dir() else { return };
    let src = data.join("dicom-mr-t1-brain");
    let reference = read(&src).unwrap().volume;
    let files = dicom_files(&src);
    let dir = scratch("dicom-shuffle");
    // Names in a scrambled order (and without the .dcm extension).
    let n = files.len();
    copy_as(&files, &dir, |i| format!("IM{:04}", (i * 17 + 5) % n));
    let shuffled = read(&dir).unwrap().volume;
    assert_eq!(shuffled, reference);
    // Through open_volume: a folder with DICOM files is a series.
    let v = voxcast_io::open_volume(dir.to_str().unwrap(), &Default::default()).unwrap();
    assert_eq!(v, reference);
}

#[test]
fn missing_slices_are_reported() {
    let Some(data) = data_dir() else { return };
    let files = dicom_files(&data.join("dicom-ct-j2k"));
    let dir = scratch("dicom-gap");
    let kept: Vec<PathBuf> =
        files.iter().enumerate().filter(|(i, _)| *i != 7).map(|(_, f)| f.clone()).collect();
    copy_as(&kept, &dir, |i| format!("{i}.dcm"));
    let opened = read(&dir).unwrap();
    assert_eq!(opened.volume.dims(), [512, 512, 19]);
    assert_eq!(opened.warnings.len(), 1, "{:?}", opened.warnings);
    assert!(opened.warnings[0].contains("missing slices"), "{}", opened.warnings[0]);
}

#[test]
fn series_are_chosen_by_uid_and_mixed_sizes_refused() {
    let Some(data) = data_dir() else { return };
    let dir = scratch("dicom-two");
    copy_as(&dicom_files(&data.join("dicom-ct-j2k"))[..3], &dir, |i| format!("ct{i}.dcm"));
    copy_as(&dicom_files(&data.join("dicom-mr-t1-brain"))[..3], &dir, |i| format!("mr{i}.dcm"));
    let found = list_series(std::slice::from_ref(&dir)).unwrap();
    assert_eq!(found.len(), 2);
    let err = read(&dir).unwrap_err().to_string();
    assert!(err.contains("--series") && err.contains("2 series"), "{err}");
    let mr = found.iter().find(|s| s.modality == "MR").unwrap();
    let opts = DicomOptions { series: Some(mr.uid.clone()) };
    let v =
        read_dicom_series(std::slice::from_ref(&dir), &opts, &Limits::default()).unwrap().volume;
    assert_eq!(v.dims(), [256, 256, 3]);
    let opts = DicomOptions { series: Some("1.2.3".into()) };
    assert!(read_dicom_series(std::slice::from_ref(&dir), &opts, &Limits::default()).is_err());
    // The same files named one by one, with the series UIDs forced together, are a
    // series of mixed sizes: an error naming the field.
    let ct = dicom_files(&data.join("dicom-ct-j2k"));
    let mr = dicom_files(&data.join("dicom-mr-t1-brain"));
    let err = read_dicom_series(
        &[ct[0].clone(), mr[0].clone()],
        &DicomOptions::default(),
        &Limits::default(),
    );
    // Two different series UIDs (one empty): a choice is needed.
    assert!(err.is_err());
    // One MR slice patched to 255 rows: a series of mixed sizes, refused by field.
    let dir = scratch("dicom-mixed");
    copy_as(&mr[..3], &dir, |i| format!("mr{i}.dcm"));
    let p = dir.join("mr1.dcm");
    let mut bytes = std::fs::read(&p).unwrap();
    let rows_tag = [0x28, 0x00, 0x10, 0x00, b'U', b'S', 0x02, 0x00];
    let at = bytes.windows(8).position(|w| w == rows_tag).expect("Rows in explicit VR") + 8;
    bytes[at..at + 2].copy_from_slice(&255u16.to_le_bytes());
    std::fs::write(&p, bytes).unwrap();
    let err = read(&dir).unwrap_err().to_string();
    assert!(err.contains("Rows/Columns") && err.contains("mixed sizes"), "{err}");
    // Limits stop a series before its pixels are decoded.
    let small = Limits::new(1000, 1 << 30);
    let err =
        read_dicom_series(&[data.join("dicom-mr-t1-brain")], &DicomOptions::default(), &small)
            .unwrap_err();
    assert!(matches!(err, IoError::LimitExceeded { .. }), "{err}");
}

#[test]
fn truncated_files_are_errors_not_panics() {
    let Some(data) = data_dir() else { return };
    let dir = scratch("dicom-trunc");
    for folder in ["dicom-mr-t1-brain", "dicom-ct-j2k"] {
        let file = &dicom_files(&data.join(folder))[0];
        let bytes = std::fs::read(file).unwrap();
        let len = bytes.len();
        // The preamble, the magic, the file meta group, the data set and the pixel data.
        let whole = read_dicom_series(
            std::slice::from_ref(file),
            &DicomOptions::default(),
            &Limits::default(),
        )
        .unwrap();
        for cut in
            [0, 100, 128, 131, 132, 140, 200, 400, 1000, 2000, len / 2, len - 100, len - 9, len - 1]
        {
            let p = dir.join("t.dcm");
            std::fs::write(&p, &bytes[..cut]).unwrap();
            let r = read_dicom_series(
                std::slice::from_ref(&p),
                &DicomOptions::default(),
                &Limits::default(),
            );
            match r {
                Err(err) => assert!(!err.to_string().contains('\n'), "{err}"),
                // Encapsulated pixel data ends with an 8-byte sequence delimiter that
                // dicom-rs may do without: only a cut inside it may still read, and then
                // it must give every voxel.
                Ok(o) if cut >= len - 8 => {
                    assert_eq!(o.volume, whole.volume, "{folder} cut at {cut}")
                }
                Ok(_) => panic!("{folder} cut at {cut} read"),
            }
        }
    }
}
