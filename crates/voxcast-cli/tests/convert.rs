//! `voxcast convert` and the orientation line of `voxcast info`: every NRRD, MetaImage and
//! VTK dataset of the shared folder converts to NRRD (raw and gzip) and NIfTI and reads back
//! the same (info's JSON, which includes the value range, matches).

mod common;
use common::voxcast;
use voxcast_testkit::{data_dir, scratch};

fn info(path: &str) -> serde_json::Value {
    let out = voxcast(&["info", path, "--json"]);
    assert!(out.status.success(), "info {path}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn same_geometry(a: &serde_json::Value, b: &serde_json::Value, what: &str) {
    for key in ["spacing", "origin"] {
        for j in 0..3 {
            let (x, y) = (a[key][j].as_f64().unwrap(), b[key][j].as_f64().unwrap());
            assert!((x - y).abs() <= 1e-9 * x.abs().max(1.0), "{what} {key}: {x} vs {y}");
        }
    }
    for i in 0..3 {
        for j in 0..3 {
            let (x, y) =
                (a["direction"][i][j].as_f64().unwrap(), b["direction"][i][j].as_f64().unwrap());
            assert!((x - y).abs() <= 1e-9, "{what} direction: {x} vs {y}");
        }
    }
}

#[test]
fn datasets_convert_losslessly() {
    let Some(data) = data_dir() else { return };
    let dir = scratch("convert");
    let cases = [
        "headsq/quarter.nhdr",
        "nucleon/nucleon.nrrd",
        "brain-mri-nrrd/brain1_image.nrrd",
        "headmr-mhd/HeadMRVolume.mhd",
        "ironprot/ironProt.vtk",
        "hydrogen-vti/hydrogen.vti",
    ];
    for case in cases {
        let input = data.join(case);
        let input = input.to_str().unwrap();
        let original = info(input);
        for (name, extra) in
            [("o.nrrd", &["--encoding", "raw"][..]), ("o.nrrd", &["--encoding", "gzip"][..])]
        {
            let out = dir.join(name);
            let out = out.to_str().unwrap();
            let run = voxcast(&[&["convert", input, out][..], extra].concat());
            assert!(
                run.status.success(),
                "convert {case}: {}",
                String::from_utf8_lossy(&run.stderr)
            );
            let back = info(out);
            for key in ["dims", "type", "min", "max", "mean", "histogram", "orientation"] {
                assert_eq!(back[key], original[key], "{case} {extra:?}: {key}");
            }
            same_geometry(&back, &original, case);
        }
    }
    // NIfTI keeps the anatomical orientation (LPS geometry is turned into RAS on the way).
    let brain = data.join("brain-mri-nrrd/brain1_image.nrrd");
    let nii = dir.join("b.nii.gz");
    let run = voxcast(&["convert", brain.to_str().unwrap(), nii.to_str().unwrap()]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let (a, b) = (info(brain.to_str().unwrap()), info(nii.to_str().unwrap()));
    assert_eq!(a["orientation"], "LAS");
    for key in ["dims", "type", "min", "max", "mean", "orientation"] {
        assert_eq!(a[key], b[key], "nii {key}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn raw_output_and_bad_outputs() {
    let dir = scratch("convert-raw");
    let raw = dir.join("p_16x16x16_i16.raw");
    let run = voxcast(&["convert", "phantom:shepp-logan:16:i16", raw.to_str().unwrap()]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    assert_eq!(std::fs::metadata(&raw).unwrap().len(), 16 * 16 * 16 * 2);
    let a = info("phantom:shepp-logan:16:i16");
    let b = info(raw.to_str().unwrap());
    for key in ["dims", "type", "min", "max", "mean"] {
        assert_eq!(a[key], b[key], "{key}");
    }
    // Phantoms and raw files have no anatomical space.
    assert_eq!(b["orientation"], serde_json::Value::Null);
    let bad = voxcast(&["convert", "phantom:sphere:8", dir.join("x.xyz").to_str().unwrap()]);
    assert_eq!(bad.status.code(), Some(2));
    let msg = String::from_utf8_lossy(&bad.stderr);
    assert_eq!(msg.lines().count(), 1, "{msg}");
    assert!(msg.contains("x.xyz"), "{msg}");
    let bad = voxcast(&["convert", "phantom:sphere:8", "o.nrrd", "--encoding", "bzip2"]);
    assert_eq!(bad.status.code(), Some(2));
    std::fs::remove_dir_all(&dir).unwrap();
}
