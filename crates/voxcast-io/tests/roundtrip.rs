//! Writers: every dataset of part A's formats, written as NRRD (raw and gzip) and read back,
//! is the same voxel for voxel, with the same geometry and space.

mod common;

use common::DATASETS;
use voxcast_io::nrrd::{read_nrrd, write_nrrd, NrrdEncoding, NrrdWriteOptions};
use voxcast_io::{open, Limits, RawOptions};
use voxcast_testkit::{data_dir, scratch};

#[test]
fn datasets_round_trip_through_nrrd() {
    let Some(data) = data_dir() else { return };
    let dir = scratch("roundtrip");
    for (folder, file) in DATASETS {
        let path = data.join(folder).join(file);
        let original =
            open(path.to_str().unwrap(), &RawOptions::default(), &Limits::default()).unwrap();
        for encoding in [NrrdEncoding::Raw, NrrdEncoding::Gzip] {
            let out = dir.join(format!("{folder}.nrrd"));
            write_nrrd(
                &out,
                &original.volume,
                &NrrdWriteOptions { encoding, space: original.space },
            )
            .unwrap();
            let back = read_nrrd(&out, &Limits::default()).unwrap();
            assert_eq!(back.volume.data(), original.volume.data(), "{folder} {encoding:?} voxels");
            assert_eq!(back.space, original.space, "{folder} space");
            let (a, b) = (back.volume.geometry(), original.volume.geometry());
            assert_eq!(a.dims(), b.dims());
            assert_eq!(a.origin(), b.origin(), "{folder} origin");
            for j in 0..3 {
                assert!(
                    (a.spacing()[j] - b.spacing()[j]).abs() <= 1e-12 * b.spacing()[j],
                    "{folder} spacing"
                );
                for i in 0..3 {
                    assert!(
                        (a.direction()[i][j] - b.direction()[i][j]).abs() <= 1e-12,
                        "{folder} direction"
                    );
                }
            }
            assert!(back.warnings.is_empty(), "{folder}: {:?}", back.warnings);
        }
    }
    std::fs::remove_dir_all(dir).unwrap();
}
