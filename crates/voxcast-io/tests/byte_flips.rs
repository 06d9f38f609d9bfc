//! Every byte of small files of each format flipped in turn, and each file cut at every byte
//! of its header: reading any of them is a correct read or an error — never a panic, an
//! abort or a runaway allocation (the sweep runs in a child process under a 1 GiB
//! address-space limit, so an allocation out of proportion to the file aborts it and fails
//! the test), and never slower than a second.
//!
//! The files: NRRD (raw and gzip), MetaImage, NIfTI, VTK legacy and XML, and DICOM
//! (explicit and implicit VR with a sequence, RLE Lossless, 12-bit JPEG Extended) made here; with the shared data,
//! a JPEG 2000 CT slice (its header every fourth byte, its code stream every 997th). The
//! inputs fuzzing found (`fuzz/regressions/TARGET/`) are read too, each as it is.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use voxcast::phantom::PhantomSpec;
use voxcast_io::nrrd::{write_nrrd, NrrdEncoding, NrrdWriteOptions};
use voxcast_io::{open, write_nifti, Limits, RawOptions};
use voxcast_testkit::{data_dir, scratch};

#[cfg(feature = "dicom")]
mod dicom_files;

const CHILD: &str = "VOXCAST_BYTE_FLIP_CHILD";

/// The files to damage: (name, bytes, how many leading bytes are header).
fn samples(dir: &Path) -> Vec<(String, Vec<u8>, usize)> {
    let v = PhantomSpec::parse("shepp-logan:6:u16").unwrap().generate().unwrap();
    let mut out = Vec::new();
    let mut add =
        |name: &str, bytes: Vec<u8>, header: usize| out.push((name.to_string(), bytes, header));
    let nrrd = dir.join("s.nrrd");
    write_nrrd(&nrrd, &v, &NrrdWriteOptions { encoding: NrrdEncoding::Raw, space: None }).unwrap();
    let bytes = std::fs::read(&nrrd).unwrap();
    add("raw.nrrd", bytes.clone(), bytes.len() - 6 * 6 * 6 * 2);
    write_nrrd(&nrrd, &v, &NrrdWriteOptions { encoding: NrrdEncoding::Gzip, space: None }).unwrap();
    let bytes = std::fs::read(&nrrd).unwrap();
    let header = bytes.windows(2).position(|w| w == b"\n\n").unwrap() + 2;
    add("gzip.nrrd", bytes, header);
    let nii = dir.join("s.nii");
    write_nifti(&v, &nii, false).unwrap();
    add("s.nii", std::fs::read(&nii).unwrap(), 352);
    let voxels: Vec<u8> = (0..4 * 3 * 2).map(|i| (i * 11) as u8).collect();
    let mut mha = b"ObjectType = Image\nNDims = 3\nDimSize = 4 3 2\nElementSpacing = 0.5 1 2\nOffset = 1 2 3\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n".to_vec();
    let header = mha.len();
    mha.extend_from_slice(&voxels);
    add("s.mha", mha, header);
    let mut vtk = b"# vtk DataFile Version 3.0\nsmall\nBINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 4 3 2\nSPACING 1 1 1\nORIGIN 0 0 0\nPOINT_DATA 24\nSCALARS s unsigned_char 1\nLOOKUP_TABLE default\n".to_vec();
    let header = vtk.len();
    vtk.extend_from_slice(&voxels);
    add("s.vtk", vtk, header);
    let values: Vec<String> = voxels.iter().map(|v| v.to_string()).collect();
    let vti = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"0.1\" byte_order=\"LittleEndian\">\n<ImageData WholeExtent=\"0 3 0 2 0 1\" Origin=\"0 0 0\" Spacing=\"1 1 1\">\n<Piece Extent=\"0 3 0 2 0 1\">\n<PointData Scalars=\"s\">\n<DataArray type=\"UInt8\" Name=\"s\" format=\"ascii\">{}</DataArray>\n</PointData>\n</Piece>\n</ImageData>\n</VTKFile>\n",
        values.join(" ")
    );
    let header = vti.len();
    add("s.vti", vti.into_bytes(), header);
    #[cfg(feature = "dicom")]
    for (name, bytes) in dicom_files::small_slices(dir) {
        let header =
            bytes.windows(4).rposition(|w| w == [0xE0, 0x7F, 0x10, 0x00]).unwrap_or(bytes.len());
        add(&name, bytes, header);
    }
    out
}

/// What one damaged file did.
#[derive(Default, Debug)]
struct Tally {
    read: usize,
    refused: usize,
    panics: Vec<String>,
    slow: Vec<String>,
}

fn read_damaged(path: &Path, what: String, tally: &mut Tally) {
    let start = Instant::now();
    let input = path.to_str().unwrap().to_string();
    let result =
        std::panic::catch_unwind(|| open(&input, &RawOptions::default(), &Limits::default()));
    match result {
        Ok(Ok(_)) => tally.read += 1,
        Ok(Err(e)) => {
            let text = e.to_string();
            assert!(!text.contains('\n'), "{what}: a refusal of more than one line: {text}");
            tally.refused += 1;
        }
        Err(_) => tally.panics.push(what.clone()),
    }
    if start.elapsed() > Duration::from_secs(1) {
        tally.slow.push(format!("{what}: {:?}", start.elapsed()));
    }
}

/// Flips every `stride`-th byte of `bytes` (every `header_stride`-th of its `header` first
/// bytes), and cuts the file at those header bytes, reading each copy as `name`.
fn sweep(
    dir: &Path,
    name: &str,
    bytes: &[u8],
    header: usize,
    strides: (usize, usize),
    tally: &mut Tally,
) {
    let path = dir.join(name);
    let mut i = 0;
    while i < bytes.len() {
        let mut damaged = bytes.to_vec();
        damaged[i] ^= 0xFF;
        std::fs::write(&path, &damaged).unwrap();
        read_damaged(&path, format!("{name} byte {i} flipped"), tally);
        i += if i < header { strides.0 } else { strides.1 };
    }
    for cut in (0..header.min(bytes.len())).step_by(strides.0) {
        std::fs::write(&path, &bytes[..cut]).unwrap();
        read_damaged(&path, format!("{name} cut at {cut}"), tally);
    }
}

fn run_sweep() {
    let dir = scratch("byte-flips");
    let work = dir.join("damaged");
    std::fs::create_dir_all(&work).unwrap();
    let mut total = Tally::default();
    // (name, bytes, header length, (header stride, stride))
    type Damaged = (String, Vec<u8>, usize, (usize, usize));
    let mut files: Vec<Damaged> =
        samples(&dir).into_iter().map(|(n, b, h)| (n, b, h, (1, 1))).collect();
    if let Some(data) = data_dir() {
        let folder = data.join("dicom-ct-j2k");
        let mut names: Vec<PathBuf> = std::fs::read_dir(&folder)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "dcm"))
            .collect();
        names.sort();
        let bytes = std::fs::read(&names[0]).unwrap();
        let header = bytes.windows(4).rposition(|w| w == [0xE0, 0x7F, 0x10, 0x00]).unwrap();
        files.push(("ct-j2k.dcm".into(), bytes, header, (4, 997)));
    }
    // The inputs fuzzing found (fuzz/regressions/TARGET/), each read once as it is.
    let regressions =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/regressions");
    let mut found = Tally::default();
    for target in std::fs::read_dir(&regressions).unwrap() {
        let target = target.unwrap().path();
        if !target.is_dir() {
            continue; // the folder's README
        }
        for file in std::fs::read_dir(target).unwrap() {
            let path = file.unwrap().path();
            let what = path.display().to_string();
            read_damaged(&path, what, &mut found);
        }
    }
    eprintln!("fuzz regressions: {} read, {} refused", found.read, found.refused);
    total.panics.extend(found.panics);
    total.slow.extend(found.slow);
    for (name, bytes, header, strides) in &files {
        let mut tally = Tally::default();
        sweep(&work, name, bytes, *header, *strides, &mut tally);
        eprintln!(
            "{name}: {} bytes, {} damaged copies read, {} refused, {} panics, {} slow",
            bytes.len(),
            tally.read,
            tally.refused,
            tally.panics.len(),
            tally.slow.len()
        );
        total.read += tally.read;
        total.refused += tally.refused;
        total.panics.extend(tally.panics);
        total.slow.extend(tally.slow);
    }
    eprintln!("total: {} read, {} refused", total.read, total.refused);
    assert!(total.panics.is_empty(), "panics: {:?}", total.panics);
    assert!(total.slow.is_empty(), "slower than a second: {:?}", total.slow);
}

#[test]
fn damaged_files_are_read_or_refused_never_a_panic_or_an_abort() {
    if std::env::var_os(CHILD).is_some() {
        run_sweep();
        return;
    }
    // The sweep in a child under a 1 GiB address-space limit: an abort (an allocation the
    // limit refuses) ends the child and fails here.
    let me = std::env::current_exe().unwrap();
    let out = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 1048576 && exec \"$0\" \"$@\"")
        .arg(&me)
        .args([
            "--exact",
            "damaged_files_are_read_or_refused_never_a_panic_or_an_abort",
            "--nocapture",
            "--test-threads",
            "1",
        ])
        .env(CHILD, "1")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    eprintln!("{stderr}");
    assert!(out.status.success(), "the sweep failed or aborted ({}):\n{stderr}", out.status);
}
