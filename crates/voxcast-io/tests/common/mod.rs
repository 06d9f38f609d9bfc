//! Shared by the integration tests: the reference decode (`reference.json`), copies of
//! dataset folders. The data folder and scratch folders come from `voxcast-testkit`.

#![allow(dead_code)]

use std::path::Path;

use sha2::{Digest, Sha256};
use voxcast::volume::{Volume, VoxelData};

/// The record of `folder` in `reference.json`.
pub fn reference(data: &Path, folder: &str) -> serde_json::Value {
    let text = std::fs::read_to_string(data.join("reference.json")).expect("reference.json");
    let all: serde_json::Value = serde_json::from_str(&text).expect("reference.json parses");
    all.as_array()
        .expect("a list")
        .iter()
        .find(|r| r["folder"] == folder)
        .unwrap_or_else(|| panic!("{folder} is not in reference.json"))
        .clone()
}

/// What reference_decode.py's `stats` measures: sha256 of the little-endian bytes in the
/// canonical layout (ours already is x fastest), min, max, the exact sum (integers) or the
/// correctly rounded sum (floats, as `math.fsum`), and the mean to 6 significant digits.
#[derive(Debug)]
pub struct Stats {
    pub dtype: &'static str,
    pub sha256: String,
    pub min: f64,
    pub max: f64,
    pub sum: f64,
    pub sum_int: Option<i128>,
    pub mean: f64,
}

pub fn stats(data: &VoxelData) -> Stats {
    let mut hasher = Sha256::new();
    let (dtype, values): (&'static str, Vec<f64>) = match data {
        VoxelData::U8(v) => {
            hasher.update(v);
            ("uint8", v.iter().map(|x| *x as f64).collect())
        }
        VoxelData::U16(v) => {
            v.iter().for_each(|x| hasher.update(x.to_le_bytes()));
            ("uint16", v.iter().map(|x| *x as f64).collect())
        }
        VoxelData::I16(v) => {
            v.iter().for_each(|x| hasher.update(x.to_le_bytes()));
            ("int16", v.iter().map(|x| *x as f64).collect())
        }
        VoxelData::F32(v) => {
            v.iter().for_each(|x| hasher.update(x.to_le_bytes()));
            ("float32", v.iter().map(|x| *x as f64).collect())
        }
    };
    let sha256 = hasher.finalize().iter().map(|b| format!("{b:02x}")).collect();
    let finite: Vec<f64> = values.iter().copied().filter(|v| !v.is_nan()).collect();
    let min = finite.iter().copied().fold(f64::INFINITY, f64::min);
    let max = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let sum_int = (dtype != "float32").then(|| finite.iter().map(|v| *v as i128).sum::<i128>());
    let sum = match sum_int {
        Some(s) => s as f64,
        None => fsum(&finite),
    };
    let mean = sum / finite.len() as f64;
    Stats { dtype, sha256, min, max, sum, sum_int, mean: round6(mean) }
}

/// Python's `float(f"{x:.6g}")`: six significant digits.
pub fn round6(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    format!("{x:.5e}").parse::<f64>().expect("a float")
}

/// A correctly rounded sum (Shewchuk's algorithm, as Python's `math.fsum`).
pub fn fsum(values: &[f64]) -> f64 {
    let mut partials: Vec<f64> = Vec::new();
    for &x in values {
        let mut x = x;
        let mut i = 0;
        for j in 0..partials.len() {
            let mut y = partials[j];
            if x.abs() < y.abs() {
                std::mem::swap(&mut x, &mut y);
            }
            let hi = x + y;
            let lo = y - (hi - x);
            if lo != 0.0 {
                partials[i] = lo;
                i += 1;
            }
            x = hi;
        }
        partials.truncate(i);
        partials.push(x);
    }
    // Sum the partials from the top, with Python's half-way correction.
    let Some(mut hi) = partials.pop() else { return 0.0 };
    let mut lo = 0.0;
    while let Some(y) = partials.pop() {
        let x = hi;
        hi = x + y;
        let yr = hi - x;
        lo = y - yr;
        if lo != 0.0 {
            break;
        }
    }
    if let Some(&next) = partials.last() {
        if (lo < 0.0 && next < 0.0) || (lo > 0.0 && next > 0.0) {
            let y = lo * 2.0;
            let x = hi + y;
            if y == x - hi {
                hi = x;
            }
        }
    }
    hi
}

/// Copies every file of `data/folder` into `to`.
pub fn copy_folder(from: &Path, to: &Path) {
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        if entry.file_type().unwrap().is_file() {
            let dst = to.join(entry.file_name());
            std::fs::copy(entry.path(), &dst).unwrap();
            let mut perm = std::fs::metadata(&dst).unwrap().permissions();
            #[allow(clippy::permissions_set_readonly_false)]
            perm.set_readonly(false);
            std::fs::set_permissions(&dst, perm).unwrap();
        }
    }
}

/// The datasets of part A's formats: folder, the file to open, and the reference entry to
/// compare with ("expected" for frogtissue, whose primary record is MetaIO's short read).
pub const DATASETS: [(&str, &str); 7] = [
    ("headsq", "quarter.nhdr"),
    ("nucleon", "nucleon.nrrd"),
    ("brain-mri-nrrd", "brain1_image.nrrd"),
    ("headmr-mhd", "HeadMRVolume.mhd"),
    ("frogtissue-mhd", "frogtissue.mhd"),
    ("ironprot", "ironProt.vtk"),
    ("hydrogen-vti", "hydrogen.vti"),
];

/// The voxels as `dtype` (numpy's name), little-endian: the bytes the reference hashes.
pub fn canonical_bytes(volume: &Volume, dtype: &str) -> Vec<u8> {
    let n = volume.data().len();
    let mut out = Vec::with_capacity(n * 4);
    let v = |i: usize| volume.data().value_f32(i) as f64;
    for i in 0..n {
        let x = v(i);
        match dtype {
            "uint8" => out.push(x as u8),
            "int16" => out.extend_from_slice(&(x as i16).to_le_bytes()),
            "uint16" => out.extend_from_slice(&(x as u16).to_le_bytes()),
            "int32" => out.extend_from_slice(&(x as i32).to_le_bytes()),
            "float32" => out.extend_from_slice(&(x as f32).to_le_bytes()),
            other => panic!("dtype {other} not handled"),
        }
    }
    out
}

/// Checks dims, checksum, min, max, mean and sum against the reference record.
pub fn check_against_reference(volume: &Volume, r: &serde_json::Value) {
    let folder = r["folder"].as_str().unwrap();
    let dims: Vec<usize> = serde_json::from_value(r["dims"].clone()).unwrap();
    assert_eq!(volume.dims().to_vec(), dims, "{folder}: dims");
    let dtype = r["dtype"].as_str().unwrap();
    let bytes = canonical_bytes(volume, dtype);
    let sha: String = Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect();
    assert_eq!(sha, r["sha256"].as_str().unwrap(), "{folder}: sha256 of the voxels as {dtype}");
    let range = volume.value_range();
    assert_eq!(range.min, r["min"].as_f64().unwrap(), "{folder}: min");
    assert_eq!(range.max, r["max"].as_f64().unwrap(), "{folder}: max");
    let sum: f64 = match volume.data() {
        VoxelData::U8(v) => v.iter().map(|x| *x as f64).sum(),
        VoxelData::U16(v) => v.iter().map(|x| *x as f64).sum(),
        VoxelData::I16(v) => v.iter().map(|x| *x as f64).sum(),
        VoxelData::F32(v) => v.iter().map(|x| *x as f64).sum(),
    };
    assert_eq!(sum, r["sum"].as_f64().unwrap(), "{folder}: sum");
    let mean = sum / volume.data().len() as f64;
    let want = r["mean"].as_f64().unwrap();
    assert!((mean - want).abs() <= 1e-5 * want.abs().max(1.0), "{folder}: mean {mean} vs {want}");
}

/// Asserts two 3-vectors agree within `tol`.
pub fn assert_close3(a: [f64; 3], b: &serde_json::Value, tol: f64, what: &str) {
    let b: Vec<f64> = serde_json::from_value(b.clone()).unwrap();
    for i in 0..3 {
        assert!((a[i] - b[i]).abs() <= tol, "{what}: {a:?} vs {b:?}");
    }
}

/// Asserts two 3×3 matrices (rows) agree within `tol`.
pub fn assert_close33(a: [[f64; 3]; 3], b: &serde_json::Value, tol: f64, what: &str) {
    let b: Vec<Vec<f64>> = serde_json::from_value(b.clone()).unwrap();
    for r in 0..3 {
        for c in 0..3 {
            assert!((a[r][c] - b[r][c]).abs() <= tol, "{what}: {a:?} vs {b:?}");
        }
    }
}
