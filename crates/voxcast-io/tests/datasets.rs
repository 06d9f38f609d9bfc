//! Each NRRD, MetaImage and VTK file of the shared data folder opens with the dims, type,
//! spacing and geometry that MANIFEST.md and reference.json give, and its voxels match the
//! reference decode (sha256 of the voxel array, min, max, sum and mean).

mod common;

use common::{reference, stats, DATASETS};
use voxcast_io::{open, Limits, RawOptions};
use voxcast_testkit::data_dir;

#[test]
fn datasets_match_the_reference_decode() {
    let Some(data) = data_dir() else { return };
    for (folder, file) in DATASETS {
        let path = data.join(folder).join(file);
        assert!(path.exists(), "{} missing", path.display());
        let opened = open(path.to_str().unwrap(), &RawOptions::default(), &Limits::default())
            .unwrap_or_else(|e| panic!("{folder}: {e}"));
        let volume = &opened.volume;
        let r = reference(&data, folder);
        // frogtissue: MetaIO's primary record drops data the file holds; the complete volume
        // is the record's "expected".
        let want = if r.get("expected").is_some() { &r["expected"] } else { &r };
        let dims: Vec<u64> =
            r["dims"].as_array().unwrap().iter().map(|d| d.as_u64().unwrap()).collect();
        assert_eq!(volume.dims().map(|d| d as u64).to_vec(), dims, "{folder} dims");
        let s = stats(volume.data());
        assert_eq!(s.dtype, r["dtype"].as_str().unwrap(), "{folder} type");
        assert_eq!(s.sha256, want["sha256"].as_str().unwrap(), "{folder} sha256");
        assert_eq!(s.min, want["min"].as_f64().unwrap(), "{folder} min");
        assert_eq!(s.max, want["max"].as_f64().unwrap(), "{folder} max");
        assert_eq!(s.mean, want["mean"].as_f64().unwrap(), "{folder} mean");
        match s.sum_int {
            Some(sum) => {
                assert_eq!(Some(sum), want["sum"].as_i64().map(i128::from), "{folder} sum")
            }
            None => assert_eq!(s.sum, want["sum"].as_f64().unwrap(), "{folder} sum"),
        }
        let g = volume.geometry();
        let geometry = &r["geometry"];
        let close = |a: f64, b: &serde_json::Value, what: &str| {
            let b = b.as_f64().unwrap();
            assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0), "{folder} {what}: {a} vs {b}");
        };
        for j in 0..3 {
            close(g.spacing()[j], &geometry["spacing"][j], "spacing");
            close(g.origin()[j], &geometry["origin"][j], "origin");
            for i in 0..3 {
                close(g.direction()[i][j], &geometry["direction"][i][j], "direction");
            }
        }
        if folder == "frogtissue-mhd" {
            assert!(
                opened.warnings.iter().any(|w| w.contains("CompressedDataSize")),
                "frogtissue must warn about its CompressedDataSize: {:?}",
                opened.warnings
            );
        }
        eprintln!(
            "{folder}: ok ({} {:?}, orientation {:?})",
            s.dtype,
            volume.dims(),
            opened.orientation()
        );
    }
}

#[test]
fn orientation_codes_of_the_datasets() {
    let Some(data) = data_dir() else { return };
    let code = |folder: &str, file: &str| {
        let p = data.join(folder).join(file);
        open(p.to_str().unwrap(), &RawOptions::default(), &Limits::default()).unwrap().orientation()
    };
    // brain1: LPS space with y flipped: +j points anterior.
    assert_eq!(code("brain-mri-nrrd", "brain1_image.nrrd").as_deref(), Some("LAS"));
    assert_eq!(code("headmr-mhd", "HeadMRVolume.mhd").as_deref(), Some("LPS"));
    // headsq's space is 3D-left-handed, not anatomical; VTK defines no space.
    assert_eq!(code("headsq", "quarter.nhdr"), None);
    assert_eq!(code("ironprot", "ironProt.vtk"), None);
}
