//! Every file of part A's formats in the shared data folder, truncated at every header line
//! boundary and at a few points inside its data, gives an error, never a panic (after
//! image-rs's `tests/truncate_images.rs`).

mod common;

use std::path::Path;

use common::{copy_folder, DATASETS};
use voxcast_io::{open, Limits, RawOptions};
use voxcast_testkit::{data_dir, scratch};

/// Opens `path`; a panic fails the test with the cut named.
fn must_fail(path: &Path, what: &str) {
    let p = path.to_str().unwrap().to_string();
    let result = std::panic::catch_unwind(|| open(&p, &RawOptions::default(), &Limits::default()));
    match result {
        Err(_) => panic!("{what}: the reader panicked"),
        Ok(Ok(_)) => panic!("{what}: a truncated file opened"),
        Ok(Err(e)) => {
            let msg = e.to_string();
            assert!(!msg.contains('\n'), "{what}: the error is not one line: {msg}");
        }
    }
}

/// Where the data of a file starts and ends (the end excludes trailing markup and the
/// checksums of compressed streams, whose loss is not a loss of data).
fn data_span(file: &str, bytes: &[u8]) -> (usize, usize) {
    let find = |pat: &[u8]| bytes.windows(pat.len()).position(|w| w == pat);
    match file {
        "brain1_image.nrrd" => (find(b"\n\n").unwrap() + 2, bytes.len() - 64),
        "ironProt.vtk" => (find(b"LOOKUP_TABLE default\n").unwrap() + 21, bytes.len() - 1),
        "hydrogen.vti" => {
            let start = find(b"format=\"binary\"").unwrap();
            let start = start + bytes[start..].iter().position(|b| *b == b'>').unwrap() + 1;
            (start, find(b"</DataArray>").unwrap())
        }
        name if name.ends_with("zraw") => (0, bytes.len() - 64),
        _ => (0, bytes.len()),
    }
}

fn cuts_inside(start: usize, end: usize) -> Vec<usize> {
    vec![start + 1, start + (end - start) / 3, start + (end - start) / 2, end - 1]
}

#[test]
fn truncated_files_give_errors() {
    let Some(data) = data_dir() else { return };
    for (folder, file) in DATASETS {
        let dir = scratch(&format!("truncate-{folder}"));
        copy_folder(&data.join(folder), &dir);
        let main = dir.join(file);
        let original = std::fs::read(&main).unwrap();
        // The header: every line boundary before the data (with and without the line end).
        let (start, end) = data_span(file, &original);
        let header_end = if start > 0 { start } else { original.len() };
        // (A detached header without its last line end is still whole: not a cut.)
        let mut cuts: Vec<usize> = (0..header_end)
            .filter(|i| original[*i] == b'\n')
            .flat_map(|i| [i, i + 1])
            .filter(|c| *c < header_end && !(start == 0 && *c == original.len() - 1))
            .collect();
        cuts.push(0);
        if start > 0 {
            cuts.extend(cuts_inside(start, end));
        }
        for cut in cuts {
            std::fs::write(&main, &original[..cut]).unwrap();
            must_fail(&main, &format!("{folder}/{file} cut at {cut}"));
        }
        std::fs::write(&main, &original).unwrap();
        // Detached data files: cut inside each one's data.
        let data_files: Vec<String> = match folder {
            "headsq" => vec!["quarter.1".into(), "quarter.50".into(), "quarter.93".into()],
            "nucleon" => vec!["nucleon.raw".into()],
            "headmr-mhd" => vec!["HeadMRVolume.raw".into()],
            "frogtissue-mhd" => vec!["frogtissue.zraw".into()],
            _ => vec![],
        };
        for name in data_files {
            let path = dir.join(&name);
            let bytes = std::fs::read(&path).unwrap();
            let (s, e) = data_span(&name, &bytes);
            for cut in [0].into_iter().chain(cuts_inside(s, e)) {
                std::fs::write(&path, &bytes[..cut]).unwrap();
                must_fail(&main, &format!("{folder}/{name} cut at {cut}"));
            }
            std::fs::write(&path, &bytes).unwrap();
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
