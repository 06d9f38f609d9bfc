//! `voxcast slice` end to end: an axis slice of a u8 volume is its voxel plane, window/level
//! and TF colouring, and bad planes are one-line errors with exit code 2.

mod common;
use common::{ok, refused, voxcast};
use voxcast_testkit::{read_png, scratch};

use std::path::{Path, PathBuf};

/// A 5×4×3 u8 volume with distinct voxels 0..60·4, as a raw file named with its layout.
fn raw_volume(dir: &Path) -> (PathBuf, Vec<u8>) {
    let data: Vec<u8> = (0..60u32).map(|v| (v * 4) as u8).collect();
    let path = dir.join("v_5x4x3_uint8.raw");
    std::fs::write(&path, &data).unwrap();
    (path, data)
}

#[test]
fn an_axis_slice_with_the_full_window_is_the_voxel_plane() {
    let dir = scratch("axis");
    let (input, data) = raw_volume(&dir);
    let out = dir.join("z.png");
    // Window 255 at level 127.5: grey = v/255, so the 8-bit image holds the voxels.
    let args = [
        "slice",
        input.to_str().unwrap(),
        "--axis",
        "z",
        "--index",
        "2",
        "--window",
        "255",
        "--level",
        "127.5",
        "--background",
        "black",
        "-o",
        out.to_str().unwrap(),
    ];
    ok(&voxcast(&args));
    let (info, pixels) = read_png(&out);
    assert_eq!((info.width, info.height, info.color_type), (5, 4, png::ColorType::Rgb));
    let grey: Vec<u8> = pixels.chunks(3).map(|p| p[0]).collect();
    assert_eq!(grey, data[40..60].to_vec());
    // Across x: rows k, columns j.
    let args = [
        "slice",
        input.to_str().unwrap(),
        "--axis",
        "x",
        "--index",
        "1",
        "--window",
        "255",
        "--level",
        "127.5",
        "-o",
        out.to_str().unwrap(),
    ];
    ok(&voxcast(&args));
    let (info, pixels) = read_png(&out);
    assert_eq!((info.width, info.height, info.color_type), (4, 3, png::ColorType::Rgba));
    let expect: Vec<u8> =
        (0..3).flat_map(|k| (0..4).map(move |j| 1 + 5 * j + 20 * k)).map(|i| data[i]).collect();
    assert_eq!(pixels.chunks(4).map(|p| p[0]).collect::<Vec<_>>(), expect);
}

#[test]
fn oblique_slices_and_transfer_functions() {
    let dir = scratch("oblique");
    let out = dir.join("o.png");
    let o = out.to_str().unwrap();
    ok(&voxcast(&[
        "slice",
        "phantom:shepp-logan:32",
        "--origin",
        "15.5,15.5,15.5",
        "--normal",
        "1,1,1",
        "--preset",
        "hot",
        "--size",
        "40x30",
        "-o",
        o,
    ]));
    let (info, pixels) = read_png(&out);
    assert_eq!((info.width, info.height), (40, 30));
    // Transparent outside the volume (the corners of the image), something inside.
    assert_eq!(pixels[3], 0);
    assert!(pixels.chunks(4).any(|p| p[3] > 0));
    ok(&voxcast(&[
        "slice",
        "phantom:sphere:16",
        "--origin",
        "7.5,7.5,7.5",
        "--normal",
        "0,0,-2",
        "--spacing-px",
        "0.5",
        "-o",
        o,
    ]));
    let (info, _) = read_png(&out);
    assert_eq!((info.width, info.height), (31, 31));
}

#[test]
fn bad_planes_are_one_line_errors() {
    let dir = scratch("bad");
    let out = dir.join("b.png");
    let o = out.to_str().unwrap();
    let input = "phantom:sphere:16";
    refused(&["slice", input, "--origin", "1,2,3", "--normal", "0,0,0", "-o", o], "normal");
    refused(&["slice", input, "--axis", "z", "--index", "16", "-o", o], "out of range");
    refused(&["slice", input, "--origin", "0,0,100", "--normal", "0,0,1", "-o", o], "misses");
    refused(&["slice", input, "--axis", "w", "--index", "1", "-o", o], "axis");
    refused(&["slice", input, "-o", o], "plane");
    refused(&["slice", input, "--axis", "z", "--index", "3", "--window", "-5", "-o", o], "window");
    assert!(!out.exists());
}
