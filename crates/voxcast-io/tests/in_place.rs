//! Voxels read in place (what out-of-core rendering reads): for every format whose voxels
//! can lie uncompressed in a file — raw, NRRD, MetaImage, NIfTI — the placement that
//! `open::placement` finds reads, box by box, exactly the volume `open` reads: the same
//! voxels and the same grid, for the whole grid and for a box inside it. Encodings that
//! cannot be read in place (gzip, ASCII, converted types, rescaling) have no placement.

mod common;

use std::ops::Range;
use std::path::Path;

use common::DATASETS;
use voxcast::phantom::PhantomSpec;
use voxcast::volume::Geometry;
use voxcast::Volume;
use voxcast_io::bricks::RawBricks;
use voxcast_io::nrrd::{write_nrrd, NrrdEncoding, NrrdWriteOptions};
use voxcast_io::open::placement;
use voxcast_io::{open, write_nifti, Limits, RawOptions};
use voxcast_testkit::{data_dir, scratch};

fn assert_same_grid(a: &Geometry, b: &Geometry, what: &str) {
    assert_eq!(a.dims(), b.dims(), "{what}: dims");
    for i in 0..3 {
        assert!((a.spacing()[i] - b.spacing()[i]).abs() < 1e-12, "{what}: spacing");
        assert!((a.origin()[i] - b.origin()[i]).abs() < 1e-9, "{what}: origin");
        for j in 0..3 {
            assert!((a.direction()[i][j] - b.direction()[i][j]).abs() < 1e-12, "{what}: axes");
        }
    }
}

/// `input` read in place equals `input` opened: whole, and one box inside.
fn reads_in_place(input: &Path, raw: &RawOptions) {
    let what = input.display().to_string();
    let name = input.to_str().unwrap();
    let opened = open(name, raw, &Limits::unlimited()).unwrap_or_else(|e| panic!("{what}: {e}"));
    let placed = placement(name, raw)
        .unwrap_or_else(|e| panic!("{what}: {e}"))
        .unwrap_or_else(|| panic!("{what}: no placement"));
    let file = RawBricks::at(placed).unwrap_or_else(|e| panic!("{what}: {e}"));
    assert_same_grid(file.geometry(), opened.volume.geometry(), &what);
    assert_eq!(file.space(), opened.space, "{what}: space");
    let dims = opened.volume.dims();
    let whole = dims.map(|d| 0..d);
    let read = file.read_region(&whole).unwrap();
    assert_eq!(read.data(), opened.volume.data(), "{what}: voxels");
    assert_same_grid(read.geometry(), opened.volume.geometry(), &what);
    let inner: [Range<usize>; 3] = dims.map(|d| d / 3..(2 * d / 3 + 1).min(d));
    let a = file.read_region(&inner).unwrap();
    let b = opened.volume.region(&inner).unwrap();
    assert_eq!(a.data(), b.data(), "{what}: a box's voxels");
    assert_same_grid(a.geometry(), b.geometry(), &format!("{what} (a box)"));
}

fn none_in_place(input: &Path) {
    let what = input.display().to_string();
    let placed = placement(input.to_str().unwrap(), &RawOptions::default())
        .unwrap_or_else(|e| panic!("{what}: {e}"));
    assert!(placed.is_none(), "{what}: cannot be read in place");
}

fn phantom(spec: &str) -> Volume {
    PhantomSpec::parse(spec).unwrap().generate().unwrap()
}

/// A grid with uneven spacing, a rotation and an origin, so that the grid is checked.
fn placed_somewhere(v: Volume) -> Volume {
    let c = 0.6f64.cos();
    let s = 0.6f64.sin();
    let g = Geometry::with_spacing(v.dims(), [0.5, 0.75, 1.25])
        .unwrap()
        .with_direction([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        .unwrap()
        .with_origin([3.0, -2.0, 7.5])
        .unwrap();
    Volume::new(g, v.data().clone()).unwrap()
}

#[test]
fn nrrd_and_nifti_written_by_voxcast_read_in_place() {
    let dir = scratch("in-place-written");
    for spec in ["marschner-lobb:13:u8", "shepp-logan:12:u16", "sphere:11:i16", "ramp:10:f32"] {
        let v = placed_somewhere(phantom(spec));
        let tag = spec.replace(':', "-");
        let nrrd = dir.join(format!("{tag}.nrrd"));
        write_nrrd(&nrrd, &v, &NrrdWriteOptions { encoding: NrrdEncoding::Raw, space: None })
            .unwrap();
        reads_in_place(&nrrd, &RawOptions::default());
        let nii = dir.join(format!("{tag}.nii"));
        write_nifti(&v, &nii, false).unwrap();
        reads_in_place(&nii, &RawOptions::default());

        let gz = dir.join(format!("{tag}.gz.nrrd"));
        let options = NrrdWriteOptions { encoding: NrrdEncoding::Gzip, space: None };
        write_nrrd(&gz, &v, &options).unwrap();
        none_in_place(&gz);
        let niigz = dir.join(format!("{tag}.nii.gz"));
        write_nifti(&v, &niigz, true).unwrap();
        none_in_place(&niigz);
    }
}

/// NIfTI's scl_slope (bytes 112..116 of a NIfTI-1 header) makes the stored values not the
/// voxels: no placement. A 4D file's second frame lies one frame further on.
#[test]
fn nifti_rescaled_and_4d() {
    let dir = scratch("in-place-nifti");
    let v = phantom("sphere:9:i16");
    let nii = dir.join("b.nii");
    write_nifti(&v, &nii, false).unwrap();
    let mut bytes = std::fs::read(&nii).unwrap();
    let plain = bytes.clone();
    bytes[112..116].copy_from_slice(&2.0f32.to_le_bytes());
    let scaled = dir.join("scaled.nii");
    std::fs::write(&scaled, &bytes).unwrap();
    none_in_place(&scaled);

    // dim[0] = 4, dim[4] = 2: two frames, the second the first plus one.
    let mut four = plain.clone();
    four[40..42].copy_from_slice(&4i16.to_le_bytes());
    four[48..50].copy_from_slice(&2i16.to_le_bytes());
    let offset = f32::from_le_bytes(plain[108..112].try_into().unwrap()) as usize;
    let frame = &plain[offset..];
    four.extend(
        frame
            .chunks_exact(2)
            .flat_map(|c| i16::from_le_bytes([c[0], c[1]]).wrapping_add(1).to_le_bytes()),
    );
    let path = dir.join("four.nii");
    std::fs::write(&path, &four).unwrap();
    let second = RawOptions { frame: Some(1), ..Default::default() };
    reads_in_place(&path, &second);
    reads_in_place(&path, &RawOptions::default());
    let third = RawOptions { frame: Some(2), ..Default::default() };
    let err = placement(path.to_str().unwrap(), &third).unwrap_err();
    assert!(err.to_string().contains("frame 2"), "{err}");
}

/// MetaImage: data after the header (big-endian, rotated), in a file named by the header
/// with `HeaderSize` bytes before it, and at the end of a file (`HeaderSize = -1`), 4D
/// included; compressed, ASCII and converted types have no placement.
#[test]
fn metaimage_variants_read_in_place() {
    let dir = scratch("in-place-mha");
    let values: Vec<i16> = (0..5 * 4 * 3).map(|i| (i * 37 % 101 - 50) as i16).collect();
    let be: Vec<u8> = values.iter().flat_map(|v| v.to_be_bytes()).collect();
    let le: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();

    let local = dir.join("local.mha");
    let mut bytes = b"ObjectType = Image\nNDims = 3\nDimSize = 5 4 3\nElementSpacing = 0.5 2 3\nOffset = 1 2 3\nTransformMatrix = 0 1 0 -1 0 0 0 0 1\nElementByteOrderMSB = True\nElementType = MET_SHORT\nElementDataFile = LOCAL\n".to_vec();
    bytes.extend_from_slice(&be);
    std::fs::write(&local, bytes).unwrap();
    reads_in_place(&local, &RawOptions::default());

    let mut skipped = vec![0xAAu8; 17];
    skipped.extend_from_slice(&le);
    std::fs::write(dir.join("skip.raw"), &skipped).unwrap();
    let skip = dir.join("skip.mhd");
    std::fs::write(&skip, "NDims = 3\nDimSize = 5 4 3\nElementType = MET_SHORT\nHeaderSize = 17\nElementDataFile = skip.raw\n").unwrap();
    reads_in_place(&skip, &RawOptions::default());

    // 4D, the data at the end: the first volume starts where all the volumes' bytes do.
    let mut tail = vec![0x55u8; 9];
    tail.extend_from_slice(&le);
    tail.extend_from_slice(&le);
    std::fs::write(dir.join("tail.raw"), &tail).unwrap();
    let end = dir.join("tail.mhd");
    std::fs::write(&end, "NDims = 4\nDimSize = 5 4 3 2\nElementType = MET_SHORT\nHeaderSize = -1\nElementDataFile = tail.raw\n").unwrap();
    reads_in_place(&end, &RawOptions::default());

    let ascii = dir.join("ascii.mhd");
    std::fs::write(dir.join("a.txt"), "1 2").unwrap();
    std::fs::write(&ascii, "NDims = 3\nDimSize = 2 1 1\nBinaryData = False\nElementType = MET_UCHAR\nElementDataFile = a.txt\n").unwrap();
    none_in_place(&ascii);
    let double = dir.join("double.mhd");
    std::fs::write(dir.join("d.raw"), [0u8; 16]).unwrap();
    std::fs::write(
        &double,
        "NDims = 3\nDimSize = 2 1 1\nElementType = MET_DOUBLE\nElementDataFile = d.raw\n",
    )
    .unwrap();
    none_in_place(&double);
    let zipped = dir.join("zipped.mhd");
    std::fs::write(&zipped, "NDims = 3\nDimSize = 5 4 3\nElementType = MET_SHORT\nCompressedData = True\nElementDataFile = skip.raw\n").unwrap();
    none_in_place(&zipped);
}

/// A raw file: the layout from its name, and from options with a header to skip.
#[test]
fn raw_files_read_in_place() {
    let dir = scratch("in-place-raw");
    let v = phantom("shepp-logan:10:u16");
    let named = dir.join("head_10x10x10_uint16.raw");
    voxcast_io::raw::write_raw(&named, &v).unwrap();
    reads_in_place(&named, &RawOptions::default());
    let mut bytes = vec![1u8; 32];
    bytes.extend_from_slice(&std::fs::read(&named).unwrap());
    let headed = dir.join("headed.vol");
    std::fs::write(&headed, bytes).unwrap();
    let options = RawOptions {
        dims: Some([10, 10, 10]),
        voxel_type: Some(voxcast::VoxelType::U16),
        header_bytes: 32,
        spacing: Some([0.5, 1.0, 2.0]),
        ..Default::default()
    };
    reads_in_place(&headed, &options);
}

/// The shared datasets whose voxels lie uncompressed in a file read in place as they open;
/// the others have no placement.
#[test]
fn shared_datasets_read_in_place_where_they_can() {
    let Some(data) = data_dir() else { return };
    let mut placed = 0;
    for (folder, file) in DATASETS {
        let path = data.join(folder).join(file);
        let found = placement(path.to_str().unwrap(), &RawOptions::default())
            .unwrap_or_else(|e| panic!("{folder}: {e}"));
        if found.is_some() {
            reads_in_place(&path, &RawOptions::default());
            placed += 1;
        }
        eprintln!("{folder}: {}", if found.is_some() { "read in place" } else { "not in place" });
    }
    // HeadMRVolume.mhd (raw u8) at least.
    assert!(placed >= 1, "no shared dataset read in place");
}
