//! Limits and bad input: a header is checked before any allocation, a gzip bomb stops at a
//! small configured limit, short data says how many bytes were expected and found, and bad
//! files give one-line errors naming the file and the field.

use std::io::Write;
use std::time::Instant;

use voxcast_io::{open, IoError, Limits, RawOptions};
use voxcast_testkit::scratch;

/// 1 GiB of zeros, gzip-compressed as one stream, written in 1 MiB pieces (about 1 MiB).
fn gzip_bomb() -> Vec<u8> {
    let zeros = vec![0u8; 1 << 20];
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    for _ in 0..1024 {
        gz.write_all(&zeros).unwrap();
    }
    gz.finish().unwrap()
}

fn small_limits() -> Limits {
    Limits::new(1 << 40, 16 << 20)
}

fn open_with(path: &std::path::Path, limits: &Limits) -> Result<voxcast_io::Opened, IoError> {
    open(path.to_str().unwrap(), &RawOptions::default(), limits)
}

#[test]
fn gzip_bomb_stops_at_the_limit() {
    let dir = scratch("bomb");
    let bomb = gzip_bomb();
    assert!(bomb.len() < 8 << 20, "the bomb is {} bytes", bomb.len());

    // The header tells the truth (1 GiB): refused before anything is inflated.
    let p = dir.join("bomb.nrrd");
    let mut f = std::fs::File::create(&p).unwrap();
    f.write_all(b"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 1024 1024 1024\nencoding: gzip\n\n")
        .unwrap();
    f.write_all(&bomb).unwrap();
    drop(f);
    let t = Instant::now();
    let err = open_with(&p, &small_limits()).unwrap_err();
    assert!(matches!(err, IoError::LimitExceeded { limit, .. } if limit == 16 << 20), "{err}");
    assert!(t.elapsed().as_secs_f64() < 1.0, "the bomb was inflated before the check");

    // The same as MetaImage (zlib or gzip data).
    let p = dir.join("bomb.mhd");
    std::fs::write(&p, "NDims = 3\nDimSize = 1024 1024 1024\nElementType = MET_UCHAR\nCompressedData = True\nElementDataFile = bomb.gz\n").unwrap();
    std::fs::write(dir.join("bomb.gz"), &bomb).unwrap();
    let err = open_with(&p, &small_limits()).unwrap_err();
    assert!(matches!(err, IoError::LimitExceeded { .. }), "{err}");

    // The header lies (a small volume): the data holds more than its voxels, which is
    // refused (as pynrrd refuses it), and the rest of the stream is only counted, up to the
    // limit — never kept.
    let p = dir.join("liar.nrrd");
    let mut f = std::fs::File::create(&p).unwrap();
    f.write_all(b"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 64 64 64\nencoding: gzip\n\n")
        .unwrap();
    f.write_all(&bomb).unwrap();
    drop(f);
    let t = Instant::now();
    let err = open_with(&p, &small_limits()).unwrap_err().to_string();
    assert!(err.contains("more than") && err.contains("byte skip"), "{err}");
    assert!(t.elapsed().as_secs_f64() < 2.0, "inflation did not stop at the limit");

    // Data of no stated size: the stream is cut off at the limit.
    let limits = Limits::new(1 << 40, 1 << 20);
    let reader = flate2::read::GzDecoder::new(&bomb[..]);
    let err = limits.read_to_end(&p, "gzip data", reader).unwrap_err();
    assert!(
        matches!(err, IoError::LimitExceeded { requested, limit, .. } if limit == 1 << 20 && requested > limit),
        "{err}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn huge_claims_in_tiny_files_are_refused_or_cost_nothing() {
    let dir = scratch("claims");
    // Over the default voxel limit: refused from the header alone.
    let p = dir.join("huge.nrrd");
    std::fs::write(
        &p,
        "NRRD0004\ntype: float\ndimension: 3\nsizes: 100000 100000 100000\nencoding: raw\n\n",
    )
    .unwrap();
    let err = open_with(&p, &Limits::default()).unwrap_err();
    assert!(matches!(err, IoError::LimitExceeded { unit: "voxels", .. }), "{err}");
    // Within the limits but not in the file: an error, not a 4 GiB allocation.
    let p = dir.join("big.nrrd");
    std::fs::write(&p, "NRRD0004\ntype: float\ndimension: 3\nsizes: 1024 1024 1024\nendian: little\nencoding: gzip\n\n").unwrap();
    let err = open_with(&p, &Limits::default()).unwrap_err();
    assert!(matches!(err, IoError::InvalidData { .. } | IoError::Truncated { .. }), "{err}");
    let p = dir.join("big.vti");
    std::fs::write(&p, "<VTKFile type=\"ImageData\" compressor=\"vtkLZ4DataCompressor\"><ImageData WholeExtent=\"0 1023 0 1023 0 1023\"><Piece Extent=\"0 1023 0 1023 0 1023\"><PointData><DataArray type=\"Float32\" format=\"binary\">AQAAAAAAAEAAAAAAAQAAAA==AA==</DataArray></PointData></Piece></ImageData></VTKFile>").unwrap();
    let err = open_with(&p, &Limits::default()).unwrap_err();
    assert!(
        matches!(
            err,
            IoError::InvalidData { .. } | IoError::Truncated { .. } | IoError::InvalidHeader { .. }
        ),
        "{err}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn short_data_says_expected_and_found() {
    let dir = scratch("short");
    std::fs::write(dir.join("d.raw"), [0u8; 100]).unwrap();
    std::fs::write(dir.join("n.nhdr"), "NRRD0004\ntype: ushort\ndimension: 3\nsizes: 8 8 8\nendian: little\nencoding: raw\ndata file: d.raw\n").unwrap();
    let err = open_with(&dir.join("n.nhdr"), &Limits::default()).unwrap_err();
    assert!(matches!(err, IoError::Truncated { expected: 1024, found: 100, .. }), "{err}");
    let msg = err.to_string();
    assert!(msg.contains("d.raw") && msg.contains("1024") && msg.contains("100"), "{msg}");

    std::fs::write(dir.join("m.mhd"), "NDims = 3\nDimSize = 8 8 8\nElementType = MET_SHORT\nHeaderSize = 10\nElementDataFile = d.raw\n").unwrap();
    let err = open_with(&dir.join("m.mhd"), &Limits::default()).unwrap_err();
    assert!(matches!(err, IoError::Truncated { expected: 1034, found: 100, .. }), "{err}");

    let mut vtk = b"# vtk DataFile Version 3.0\nt\nBINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 4 4 4\nPOINT_DATA 64\nSCALARS s short\nLOOKUP_TABLE default\n".to_vec();
    let header = vtk.len() as u64;
    vtk.extend([0u8; 50]);
    std::fs::write(dir.join("v.vtk"), &vtk).unwrap();
    let err = open_with(&dir.join("v.vtk"), &Limits::default()).unwrap_err();
    assert!(
        matches!(err, IoError::Truncated { expected, found, .. } if expected == header + 128 && found == header + 50),
        "{err}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn bad_input_gives_one_line_errors_naming_file_and_field() {
    let dir = scratch("bad");
    let check = |name: &str, content: &[u8], field: &str| {
        let p = dir.join(name);
        std::fs::write(&p, content).unwrap();
        let msg = open_with(&p, &Limits::default()).unwrap_err().to_string();
        assert!(!msg.contains('\n'), "{msg}");
        assert!(msg.contains(name), "{msg} does not name the file");
        assert!(msg.contains(field), "{msg} does not name {field}");
    };
    check("unknown.xyz", b"\x00\x01garbage", "unknown file type");
    check(
        "enc.nrrd",
        b"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: zrl\n\n",
        "encoding 'zrl' is not supported",
    );
    check(
        "dims.nrrd",
        b"NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2\nencoding: raw\n\n",
        "sizes",
    );
    check("dims.vtk", b"# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 2 2\nPOINT_DATA 7\nSCALARS s float\n1 2 3 4 5 6 7\n", "POINT_DATA");
    check(
        "type.mha",
        b"NDims = 3\nDimSize = 2 2 2\nElementType = MET_COMPLEX\nElementDataFile = LOCAL\n",
        "ElementType",
    );
    check("comp.vti", b"<VTKFile type=\"ImageData\" compressor=\"vtkLZMADataCompressor\"><ImageData WholeExtent=\"0 0 0 0 0 0\"></ImageData></VTKFile>", "compressor");
    check(
        "ascii.nrrd",
        b"NRRD0004\ntype: short\ndimension: 1\nsizes: 3\nencoding: ascii\n\n1 2 x\n",
        "ascii data",
    );
    // A file whose name says nothing is recognised by its first bytes.
    let p = dir.join("noext");
    std::fs::write(&p, b"NRRD0004\ntype: uchar\ndimension: 1\nsizes: 2\nencoding: ascii\n\n7 8\n")
        .unwrap();
    assert_eq!(open_with(&p, &Limits::default()).unwrap().format, "NRRD");
    std::fs::remove_dir_all(dir).unwrap();
}
