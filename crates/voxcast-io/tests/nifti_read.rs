//! NIfTI: the shared datasets against the reference decode, truncation, the writer's round
//! trip, qform, 4D frames, rescale, NIfTI-2 and .hdr/.img pairs.

mod common;

use std::io::{Read, Write};
use std::path::Path;

use common::*;
use voxcast::volume::{Geometry, Volume, VoxelData, VoxelType};
use voxcast_io::nifti::{read_nifti, NiftiOptions};
use voxcast_io::{write_nifti, AnatomicalSpace, IoError, Limits};
use voxcast_testkit::{data_dir, scratch};

fn read(path: &Path) -> Result<voxcast_io::Opened, IoError> {
    read_nifti(path, &NiftiOptions::default(), &Limits::default())
}

#[test]
fn shared_nifti_files_match_the_reference_decode() {
    let Some(data) = data_dir() else { return };
    // (folder, file, voxel type by our conversion rule, spacing)
    let cases = [
        ("avg152-nifti", "avg152T1_RL_nifti.nii.gz", VoxelType::U8, [2.0, 2.0, 2.0]),
        // int32 Hounsfield units, -1207..3382: i16 holds them exactly.
        ("ct-abdomen-nifti", "example_ct.nii.gz", VoxelType::I16, [3.0, 3.0, 3.0]),
    ];
    for (folder, file, ty, spacing) in cases {
        let r = reference(&data, folder);
        let opened =
            read(&data.join(folder).join(file)).unwrap_or_else(|e| panic!("{folder}: {e}"));
        let v = &opened.volume;
        assert_eq!(v.voxel_type(), ty, "{folder}");
        assert_eq!(v.geometry().spacing(), spacing, "{folder}");
        assert_eq!(opened.space, Some(AnatomicalSpace::Ras), "{folder}");
        assert_eq!(opened.orientation().as_deref(), Some("RAS"), "{folder}");
        check_against_reference(v, &r);
        let g = &r["geometry"];
        assert_close3(v.geometry().origin(), &g["origin"], 1e-4, folder);
        assert_close33(v.geometry().direction(), &g["direction"], 1e-9, folder);
        assert!(opened.warnings.is_empty(), "{folder}: {:?}", opened.warnings);
    }
}

/// The inflated bytes of a .nii.gz.
fn inflate(path: &Path) -> Vec<u8> {
    let mut out = Vec::new();
    flate2::read::MultiGzDecoder::new(std::fs::File::open(path).unwrap())
        .read_to_end(&mut out)
        .unwrap();
    out
}

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    e.write_all(bytes).unwrap();
    e.finish().unwrap()
}

#[test]
fn truncated_files_are_errors_not_panics() {
    let Some(data) = data_dir() else { return };
    let dir = scratch("nifti-trunc");
    for (folder, file) in
        [("avg152-nifti", "avg152T1_RL_nifti.nii.gz"), ("ct-abdomen-nifti", "example_ct.nii.gz")]
    {
        let full = inflate(&data.join(folder).join(file));
        let len = full.len();
        // Header boundaries (sizeof_hdr, dim, datatype, pixdim, vox_offset, the srows, the
        // magic, the extension flag) and points inside the data.
        let cuts = [
            0,
            1,
            3,
            4,
            40,
            56,
            70,
            76,
            108,
            112,
            252,
            280,
            328,
            344,
            347,
            348,
            351,
            352,
            353,
            len / 2,
            len - 1,
        ];
        for cut in cuts {
            for zipped in [false, true] {
                let name = if zipped { "t.nii.gz" } else { "t.nii" };
                let p = dir.join(name);
                let bytes = if zipped { gzip(&full[..cut]) } else { full[..cut].to_vec() };
                std::fs::write(&p, bytes).unwrap();
                let err =
                    read(&p).err().unwrap_or_else(|| panic!("{folder} cut at {cut} ({name}) read"));
                let msg = err.to_string();
                assert!(msg.contains(name), "{msg}");
                assert!(!msg.contains('\n'), "one line: {msg}");
            }
        }
        // A gzip stream cut in the middle.
        let raw = std::fs::read(data.join(folder).join(file)).unwrap();
        for cut in [10, raw.len() / 3, raw.len() - 9] {
            let p = dir.join("cut.nii.gz");
            std::fs::write(&p, &raw[..cut]).unwrap();
            assert!(read(&p).is_err(), "{folder}: gzip cut at {cut}");
        }
    }
}

fn oblique_volume(ty: VoxelType) -> Volume {
    let (c, s) = (0.4f64.cos(), 0.4f64.sin());
    let g = Geometry::with_spacing([5, 4, 3], [0.5, 1.25, 2.0])
        .unwrap()
        .with_origin([-10.5, 20.25, 3.0])
        .unwrap()
        .with_direction([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        .unwrap();
    Volume::from_fn(g, ty, |i, j, k| (i as f32 - 2.0) * 10.0 + j as f32 * 3.5 + k as f32 * 100.0)
}

#[test]
fn writer_round_trips_every_native_type() {
    let dir = scratch("nifti-write");
    for ty in [VoxelType::U8, VoxelType::U16, VoxelType::I16, VoxelType::F32] {
        let v = oblique_volume(ty);
        for gz in [false, true] {
            let p = dir.join(if gz { "o.nii.gz" } else { "o.nii" });
            write_nifti(&v, &p, gz).unwrap();
            let back = read(&p).unwrap().volume;
            assert_eq!(back.data(), v.data(), "{ty} gzip={gz}");
            assert_eq!(back.dims(), v.dims());
            let (a, b) = (back.geometry(), v.geometry());
            for i in 0..3 {
                assert!((a.spacing()[i] - b.spacing()[i]).abs() < 1e-6);
                assert!((a.origin()[i] - b.origin()[i]).abs() < 1e-5);
                for j in 0..3 {
                    assert!((a.direction()[i][j] - b.direction()[i][j]).abs() < 1e-6);
                }
            }
        }
    }
}

#[test]
fn shared_files_round_trip_through_the_writer() {
    let Some(data) = data_dir() else { return };
    let dir = scratch("nifti-rt");
    let original = read(&data.join("ct-abdomen-nifti/example_ct.nii.gz")).unwrap().volume;
    let p = dir.join("ct.nii.gz");
    write_nifti(&original, &p, true).unwrap();
    let back = read(&p).unwrap().volume;
    assert_eq!(back, original);
}

/// A header with the sform switched off reads through the qform the writer also wrote, to
/// the same geometry; with both off, through pixdim alone.
#[test]
fn qform_and_pixdim_fallbacks() {
    let dir = scratch("nifti-qform");
    let v = oblique_volume(VoxelType::I16);
    let p = dir.join("q.nii");
    write_nifti(&v, &p, false).unwrap();
    let mut bytes = std::fs::read(&p).unwrap();
    bytes[254..256].copy_from_slice(&0i16.to_le_bytes()); // sform_code 0
    std::fs::write(&p, &bytes).unwrap();
    let q = read(&p).unwrap();
    assert_eq!(q.space, Some(AnatomicalSpace::Ras));
    let (a, b) = (q.volume.geometry(), v.geometry());
    for i in 0..3 {
        assert!((a.origin()[i] - b.origin()[i]).abs() < 1e-5);
        for j in 0..3 {
            assert!(
                (a.direction()[i][j] - b.direction()[i][j]).abs() < 1e-6,
                "{:?}",
                a.direction()
            );
        }
    }
    // qfac 0 is taken as 1; a left-handed qform (qfac -1) flips the third axis.
    bytes[76..80].copy_from_slice(&0f32.to_le_bytes());
    std::fs::write(&p, &bytes).unwrap();
    assert_eq!(read(&p).unwrap().volume.geometry().direction()[2][2], 1.0);
    bytes[76..80].copy_from_slice(&(-1f32).to_le_bytes());
    std::fs::write(&p, &bytes).unwrap();
    assert_eq!(read(&p).unwrap().volume.geometry().direction()[2][2], -1.0);
    bytes[252..254].copy_from_slice(&0i16.to_le_bytes()); // qform_code 0
    std::fs::write(&p, &bytes).unwrap();
    let m = read(&p).unwrap();
    assert_eq!(m.space, None);
    assert_eq!(m.volume.geometry().origin(), [0.0; 3]);
    assert_eq!(m.volume.geometry().spacing(), [0.5, 1.25, 2.0]);
}

/// A NIfTI-1 or NIfTI-2 header, byte by byte, in either byte order.
fn header(
    version: u8,
    big: bool,
    dim: [i64; 8],
    datatype: i16,
    bitpix: i16,
    slope: f64,
    inter: f64,
) -> Vec<u8> {
    let size = if version == 1 { 348 } else { 540 };
    let mut h = vec![0u8; size + 4];
    macro_rules! put {
        ($at:expr, $v:expr) => {{
            let b = if big { $v.to_be_bytes() } else { $v.to_le_bytes() };
            h[$at..$at + b.len()].copy_from_slice(&b);
        }};
    }
    put!(0, size as i32);
    if version == 1 {
        for (i, d) in dim.iter().enumerate() {
            put!(40 + 2 * i, *d as i16);
        }
        put!(70, datatype);
        put!(72, bitpix);
        for i in 0..4 {
            put!(76 + 4 * i, 1f32);
        }
        put!(108, (size + 4) as f32);
        put!(112, slope as f32);
        put!(116, inter as f32);
        h[344..348].copy_from_slice(b"n+1\0");
    } else {
        h[4..12].copy_from_slice(b"n+2\0\r\n\x1a\n");
        put!(12, datatype);
        put!(14, bitpix);
        for (i, d) in dim.iter().enumerate() {
            put!(16 + 8 * i, *d);
        }
        for i in 0..4 {
            put!(104 + 8 * i, 1f64);
        }
        put!(168, (size + 4) as i64);
        put!(176, slope);
        put!(184, inter);
    }
    h
}

#[test]
fn datatypes_byte_orders_versions_and_rescale() {
    let dir = scratch("nifti-types");
    let p = dir.join("t.nii");
    let dim = [3, 2, 2, 1, 1, 1, 1, 1];
    for version in [1, 2] {
        for big in [false, true] {
            // int32 that fits u16 only: u16 by the narrowing rule.
            let mut f = header(version, big, dim, 8, 32, 0.0, 0.0);
            for v in [0i32, 1, 40000, 65535] {
                f.extend(if big { v.to_be_bytes() } else { v.to_le_bytes() });
            }
            std::fs::write(&p, &f).unwrap();
            assert_eq!(
                read(&p).unwrap().volume.data(),
                &VoxelData::U16(vec![0, 1, 40000, 65535].into()),
                "v{version} big={big}"
            );
            // float64 becomes f32.
            let mut f = header(version, big, dim, 64, 64, 0.0, 0.0);
            for v in [0.5f64, -1.0, 2.0, 3.25] {
                f.extend(if big { v.to_be_bytes() } else { v.to_le_bytes() });
            }
            std::fs::write(&p, &f).unwrap();
            assert_eq!(
                read(&p).unwrap().volume.data(),
                &VoxelData::F32(vec![0.5, -1.0, 2.0, 3.25].into())
            );
            // int8 with an integral rescale (x * 2 - 1024) stays an integer type: i16.
            let mut f = header(version, big, dim, 256, 8, 2.0, -1024.0);
            f.extend([0u8, 1, 0xff, 127]);
            std::fs::write(&p, &f).unwrap();
            assert_eq!(
                read(&p).unwrap().volume.data(),
                &VoxelData::I16(vec![-1024, -1022, -1026, -770].into())
            );
            // uint8 with a fractional slope becomes f32.
            let mut f = header(version, big, dim, 2, 8, 0.5, 0.0);
            f.extend([0u8, 1, 2, 3]);
            std::fs::write(&p, &f).unwrap();
            assert_eq!(
                read(&p).unwrap().volume.data(),
                &VoxelData::F32(vec![0.0, 0.5, 1.0, 1.5].into())
            );
        }
    }
    // Unsupported datatypes and a bitpix that contradicts the datatype are refused by field.
    let mut f = header(1, false, dim, 32, 64, 0.0, 0.0);
    f.extend([0u8; 32]);
    std::fs::write(&p, &f).unwrap();
    let e = read(&p).unwrap_err().to_string();
    assert!(e.contains("datatype") && e.contains("complex64"), "{e}");
    let mut f = header(1, false, dim, 4, 8, 0.0, 0.0);
    f.extend([0u8; 8]);
    std::fs::write(&p, &f).unwrap();
    assert!(read(&p).unwrap_err().to_string().contains("bitpix"));
    // Absurd dims stop at the limits before anything is allocated.
    let mut f = header(2, false, [3, 1 << 20, 1 << 20, 1 << 20, 1, 1, 1, 1], 2, 8, 0.0, 0.0);
    f.extend([0u8; 8]);
    std::fs::write(&p, &f).unwrap();
    assert!(matches!(read(&p).unwrap_err(), IoError::LimitExceeded { .. }));
}

#[test]
fn frames_of_a_4d_file() {
    let dir = scratch("nifti-4d");
    let p = dir.join("t.nii.gz");
    let mut f = header(1, false, [4, 2, 1, 1, 3, 1, 1, 1], 2, 8, 0.0, 0.0);
    f.extend([1u8, 2, 3, 4, 5, 6]);
    std::fs::write(&p, gzip(&f)).unwrap();
    let first = read(&p).unwrap();
    assert_eq!(first.volume.data(), &VoxelData::U8(vec![1, 2].into()));
    assert_eq!(first.warnings.len(), 1, "{:?}", first.warnings);
    let third = read_nifti(&p, &NiftiOptions { frame: 2 }, &Limits::default()).unwrap();
    assert_eq!(third.volume.data(), &VoxelData::U8(vec![5, 6].into()));
    let err =
        read_nifti(&p, &NiftiOptions { frame: 3 }, &Limits::default()).unwrap_err().to_string();
    assert!(err.contains("--frame") && err.contains("holds 3"), "{err}");
}

#[test]
fn hdr_img_pairs() {
    let dir = scratch("nifti-pair");
    let mut h = header(1, true, [3, 2, 2, 1, 1, 1, 1, 1], 4, 16, 0.0, 0.0);
    h.truncate(348);
    h[344..348].copy_from_slice(b"ni1\0");
    h[108..112].copy_from_slice(&0f32.to_be_bytes()); // vox_offset 0 in the .img
    std::fs::write(dir.join("p.hdr"), &h).unwrap();
    let img: Vec<u8> = [-5i16, 6, 7, -8].iter().flat_map(|v| v.to_be_bytes()).collect();
    std::fs::write(dir.join("p.img"), &img).unwrap();
    let expect = VoxelData::I16(vec![-5, 6, 7, -8].into());
    assert_eq!(read(&dir.join("p.hdr")).unwrap().volume.data(), &expect);
    assert_eq!(read(&dir.join("p.img")).unwrap().volume.data(), &expect);
    std::fs::write(dir.join("p.img"), &img[..5]).unwrap();
    let err = read(&dir.join("p.hdr")).unwrap_err();
    assert!(matches!(err, IoError::Truncated { expected: 8, found: 5, .. }), "{err}");
    // Through open_volume, by extension.
    std::fs::write(dir.join("p.img"), &img).unwrap();
    let v =
        voxcast_io::open_volume(dir.join("p.hdr").to_str().unwrap(), &Default::default()).unwrap();
    assert_eq!(v.data(), &expect);
}
