//! The `voxcast` binary end to end: renders, scene files, info, bench, bad input, and the
//! real raw datasets of `../shared/data`.

mod common;
use common::{ok, refused, voxcast};
use voxcast_testkit::{data_dir, read_png, run_measured, scratch};

use std::path::Path;

#[test]
fn renders_a_phantom_to_png() {
    let dir = scratch("phantom");
    let out = dir.join("sl.png");
    ok(&voxcast(&[
        "render",
        "phantom:shepp-logan:48",
        "--size",
        "40x30",
        "-o",
        out.to_str().unwrap(),
    ]));
    let (info, pixels) = read_png(&out);
    assert_eq!((info.width, info.height), (40, 30));
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert!(pixels.iter().any(|p| *p > 0), "image is all black");
}

#[test]
fn sixteen_bit_and_transparent_output() {
    let dir = scratch("depth");
    let out = dir.join("t.png");
    let o = out.to_str().unwrap();
    ok(&voxcast(&[
        "render",
        "phantom:sphere:24",
        "--background",
        "transparent",
        "--depth",
        "16",
        "-o",
        o,
    ]));
    let (info, _) = read_png(&out);
    assert_eq!(info.color_type, png::ColorType::Rgba);
    assert_eq!(info.bit_depth, png::BitDepth::Sixteen);
}

#[test]
fn mip_axis_view_of_a_raw_file_is_the_column_maximum() {
    let dir = scratch("raw");
    let (nx, ny, nz) = (5usize, 4usize, 3usize);
    let voxels: Vec<u8> = (0..nx * ny * nz).map(|i| ((i * 37) % 256) as u8).collect();
    let mut with_extremes = voxels.clone();
    with_extremes[0] = 0;
    with_extremes[1] = 255;
    let raw = dir.join(format!("v_{nx}x{ny}x{nz}_uint8.raw"));
    std::fs::write(&raw, &with_extremes).unwrap();
    let out = dir.join("mip.png");
    ok(&voxcast(&[
        "render",
        raw.to_str().unwrap(),
        "--view",
        "z",
        "--mode",
        "mip",
        "-o",
        out.to_str().unwrap(),
    ]));
    let (info, pixels) = read_png(&out);
    assert_eq!((info.width as usize, info.height as usize), (nx, ny));
    for j in 0..ny {
        for i in 0..nx {
            let max = (0..nz).map(|k| with_extremes[i + nx * (j + ny * k)]).max().unwrap();
            assert_eq!(pixels[3 * (i + nx * j)], max, "pixel ({i}, {j})");
        }
    }
}

#[test]
fn scene_file_reproduces_the_render_and_flags_win() {
    let dir = scratch("scene");
    let (a, b, c, scene) =
        (dir.join("a.png"), dir.join("b.png"), dir.join("c.png"), dir.join("s.json"));
    ok(&voxcast(&[
        "render",
        "phantom:marschner-lobb:32",
        "--azimuth",
        "30",
        "--elevation",
        "20",
        "--size",
        "48x40",
        "--shading",
        "on",
        "--step",
        "1",
        "-o",
        a.to_str().unwrap(),
        "--save-scene",
        scene.to_str().unwrap(),
    ]));
    ok(&voxcast(&["render", "--scene-file", scene.to_str().unwrap(), "-o", b.to_str().unwrap()]));
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    let text = std::fs::read_to_string(&scene).unwrap();
    assert!(text.contains("\"azimuth\": 30.0"), "{text}");
    // A flag over the file changes the image.
    ok(&voxcast(&[
        "render",
        "--scene-file",
        scene.to_str().unwrap(),
        "--azimuth",
        "60",
        "-o",
        c.to_str().unwrap(),
    ]));
    assert_ne!(std::fs::read(&a).unwrap(), std::fs::read(&c).unwrap());
}

#[test]
fn thread_count_gives_the_same_file() {
    let dir = scratch("threads");
    let (a, b) = (dir.join("1.png"), dir.join("2.png"));
    let base = ["render", "phantom:hydrogen:40", "--shading", "on", "--size", "64x64"];
    ok(&voxcast(&[&base[..], &["--threads", "1", "-o", a.to_str().unwrap()]].concat()));
    ok(&voxcast(&[&base[..], &["--threads", "2", "-o", b.to_str().unwrap()]].concat()));
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn back_to_front_gives_the_same_image() {
    let dir = scratch("order");
    let (a, b) = (dir.join("f.png"), dir.join("b.png"));
    let base = ["render", "phantom:shepp-logan:40", "--size", "48x48", "--ert", "1"];
    ok(&voxcast(&[&base[..], &["-o", a.to_str().unwrap()]].concat()));
    ok(&voxcast(&[&base[..], &["--order", "back-to-front", "-o", b.to_str().unwrap()]].concat()));
    let (pa, pb) = (read_png(&a).1, read_png(&b).1);
    assert!(pa.iter().zip(&pb).all(|(x, y)| x.abs_diff(*y) <= 1));
}

#[test]
fn info_json_has_the_keys() {
    let out = voxcast(&["info", "phantom:ramp:9:u8", "--json"]);
    ok(&out);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["dims"], serde_json::json!([9, 9, 9]));
    assert_eq!(v["type"], "u8");
    assert_eq!(v["min"], 0.0);
    assert_eq!(v["max"], 255.0);
    for key in ["spacing", "origin", "mean", "histogram"] {
        assert!(!v[key].is_null(), "{key} missing");
    }
    ok(&voxcast(&["info", "phantom:ramp:9"]));
}

#[test]
fn bench_json_has_the_keys() {
    let out =
        voxcast(&["bench", "phantom:sphere:24", "--size", "32x32", "--frames", "3", "--json"]);
    ok(&out);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in ["median_ms", "min_ms", "samples", "samples_per_s"] {
        assert!(v[key].as_f64().is_some(), "{key} missing: {v}");
    }
    assert!(v["samples"].as_f64().unwrap() > 0.0);
    assert!(v["setup_ms"].is_null(), "ray casting keeps nothing between frames: {v}");
    // Shear-warp's classification and Fourier's 3D FFT are timed apart from the frames.
    for (strategy, mode) in [("shear-warp", "dvr"), ("fourier", "average")] {
        let out = voxcast(&[
            "bench",
            "phantom:sphere:24",
            "--size",
            "32x32",
            "--frames",
            "2",
            "--strategy",
            strategy,
            "--mode",
            mode,
            "--json",
        ]);
        ok(&out);
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert!(v["setup_ms"].as_f64().is_some_and(|ms| ms >= 0.0), "{strategy}: {v}");
        assert_eq!(v["strategy"], strategy);
    }
}

#[test]
fn bad_input_is_one_line_and_exit_2() {
    let dir = scratch("bad");
    let raw = dir.join("small.raw");
    std::fs::write(&raw, [0u8; 100]).unwrap();
    let raw = raw.to_str().unwrap();
    let o = dir.join("x.png");
    let o = o.to_str().unwrap();
    refused(&["render", "phantom:nonesuch", "-o", o], "nonesuch");
    refused(&["render", "/no/such/file.raw", "-o", o], "no/such/file.raw");
    refused(&["render", raw, "--dims", "4,4,4", "--type", "u8", "-o", o], "100 bytes");
    refused(&["render", raw, "-o", o], "--dims");
    refused(&["render", raw, "--dims", "0,4,4", "--type", "u8", "-o", o], "dims");
    refused(&["render", raw, "--dims", "100000,100000,100000", "--type", "u8", "-o", o], "exceed");
    refused(&["render", "phantom:sphere:100000", "-o", o], "100000");
    refused(&["render", "phantom:sphere:16", "--preset", "nonesuch", "-o", o], "nonesuch");
    let tf = dir.join("bad-tf.json");
    std::fs::write(&tf, "{ \"color\": [[0, 1, 1]] ").unwrap();
    refused(&["render", "phantom:sphere:16", "--tf", tf.to_str().unwrap(), "-o", o], "bad-tf.json");
    let scene = dir.join("bad-scene.json");
    std::fs::write(&scene, "{ \"stepp\": 1 }").unwrap();
    refused(&["render", "--scene-file", scene.to_str().unwrap(), "-o", o], "bad-scene.json");
    refused(&["render", "phantom:sphere:16", "--step", "0", "-o", o], "step");
    refused(&["render", "phantom:sphere:16", "--size", "0x10", "-o", o], "size");
    refused(&["render", "phantom:sphere:16", "--size", "100000x100000", "-o", o], "size");
    refused(&["render", "phantom:sphere:16", "--view", "z", "--azimuth", "10", "-o", o], "--view");
    refused(&["render", "vol.nrrd", "-o", o], "vol.nrrd");
    let nrrd = dir.join("v.nrrd");
    std::fs::write(&nrrd, "NRRD0004\n").unwrap();
    refused(&["render", nrrd.to_str().unwrap(), "-o", o], "NRRD");
    assert!(!Path::new(o).exists(), "a failed render left an image");
}

#[test]
fn a_failed_render_leaves_the_old_image_alone() {
    let dir = scratch("atomic");
    let out = dir.join("keep.png");
    std::fs::write(&out, b"previous").unwrap();
    let out_s = out.to_str().unwrap();
    let missing_dir = dir.join("nope").join("x.png");
    refused(&["render", "phantom:sphere:16", "--preset", "nonesuch", "-o", out_s], "nonesuch");
    assert_eq!(std::fs::read(&out).unwrap(), b"previous");
    let o = voxcast(&["render", "phantom:sphere:16", "-o", missing_dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "temporary files left behind");
}

/// The raw datasets of the shared data folder render, with the dims MANIFEST.md gives.
#[test]
fn real_raw_datasets_render() {
    let Some(data) = data_dir() else { return };
    let dir = scratch("datasets");
    let cases: [(&str, &[&str], [u64; 3]); 3] = [
        ("tooth/tooth_103x94x161_uint8.raw", &[], [103, 94, 161]),
        ("neghip/neghip_64x64x64_uint8.raw", &[], [64, 64, 64]),
        (
            "walnut/walnut.raw",
            &["--dims", "128,96,114", "--type", "u16", "--endian", "little"],
            [128, 96, 114],
        ),
    ];
    for (file, extra, dims) in cases {
        let path = data.join(file);
        assert!(path.exists(), "{} missing", path.display());
        let p = path.to_str().unwrap();
        let info = voxcast(&[&["info", p, "--json"][..], extra].concat());
        ok(&info);
        let v: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
        assert_eq!(v["dims"], serde_json::json!(dims), "{file}");
        let out = dir.join("d.png");
        let args = [
            &[
                "render",
                p,
                "--size",
                "64x64",
                "--azimuth",
                "30",
                "--shading",
                "on",
                "-o",
                out.to_str().unwrap(),
            ][..],
            extra,
        ]
        .concat();
        ok(&voxcast(&args));
        let (_, pixels) = read_png(&out);
        assert!(pixels.iter().any(|x| *x > 0), "{file} rendered black");
    }
}

#[test]
fn every_mode_renders_and_compare_makes_a_sheet() {
    let dir = scratch("modes");
    let o = dir.join("m.png");
    let o = o.to_str().unwrap();
    let base = ["render", "phantom:sphere:32", "--size", "32x32", "--azimuth", "20"];
    for extra in [
        &["--mode", "lmip", "--lmip-threshold", "5"][..],
        &["--mode", "iso", "--iso", "10:#ff8800:0.5", "--iso", "6"],
        &["--mode", "slice", "--slice-normal", "0,1,1"],
        &["--mode", "dvr", "--preintegrated"],
        // The grey ramp: `auto` shows the sphere field's far corners, which the crop removes.
        &["--crop", "2,20,0,31,4,31", "--clip-plane", "16,16,16,1,0,0", "--preset", "grey"],
    ] {
        ok(&voxcast(&[&base[..], extra, &["-o", o]].concat()));
        let (_, pixels) = read_png(Path::new(o));
        assert!(pixels.iter().any(|p| *p > 0), "{extra:?} rendered black");
    }
    let tf2d = dir.join("tf2d.json");
    std::fs::write(&tf2d, r#"{"widgets": [{"type": "triangle", "value": 10, "radius": 1, "color": [1, 1, 1], "opacity": 0.9}]}"#).unwrap();
    ok(&voxcast(&[&base[..], &["--tf2d", tf2d.to_str().unwrap(), "-o", o]].concat()));
    let sheet = dir.join("sheet.png");
    ok(&voxcast(&[
        "compare",
        "phantom:hydrogen:32",
        "--size",
        "40x40",
        "-o",
        sheet.to_str().unwrap(),
    ]));
    let (info, _) = read_png(&sheet);
    assert_eq!((info.width, info.height), (120, 2 * (40 + 22)));
    // Every strategy on one sheet: six panels, each with a two-line label.
    let strategies = dir.join("strategies.png");
    let out = voxcast(&[
        "compare",
        "--strategies",
        "phantom:marschner-lobb:24:u8",
        "--size",
        "40x40",
        "-o",
        strategies.to_str().unwrap(),
    ]);
    ok(&out);
    let (info, pixels) = read_png(&strategies);
    assert_eq!((info.width, info.height), (120, 2 * (40 + 44)));
    assert!(pixels.iter().any(|p| *p > 0));
}

#[test]
fn bad_mode_options_are_one_line_and_exit_2() {
    let dir = scratch("badmodes");
    let o = dir.join("x.png");
    let o = o.to_str().unwrap();
    let s = "phantom:sphere:16";
    refused(&["render", s, "--mode", "iso", "-o", o], "iso value");
    refused(&["render", s, "--mode", "iso", "--iso", "500", "-o", o], "outside the data range");
    refused(&["render", s, "--mode", "slice", "--slice-normal", "0,0,0", "-o", o], "normal");
    refused(&["render", s, "--crop", "0,40,0,15,0,15", "-o", o], "crop box");
    refused(&["render", s, "--clip-plane", "1,1,1,0,0,0", "-o", o], "normal");
    refused(&["render", s, "--iso", "5", "-o", o], "--iso applies to --mode iso");
    let bad = dir.join("bad2d.json");
    std::fs::write(&bad, r#"{"widgets": [{"type": "blob"}]}"#).unwrap();
    refused(&["render", s, "--tf2d", bad.to_str().unwrap(), "-o", o], "bad2d.json");
    refused(&["render", s, "--mode", "nonesuch", "-o", o], "nonesuch");
}

#[test]
fn gradients_flags_render_or_are_refused_with_the_flag_named() {
    let dir = scratch("gradients");
    let s = "phantom:marschner-lobb:32";
    let out = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let (fly, pre, auto) = (out("fly.png"), out("pre.png"), out("auto.png"));
    let render = |o: &str, extra: &[&str]| {
        let mut args = vec!["render", s, "--size", "48x48", "--shading", "on", "-o", o];
        args.extend_from_slice(extra);
        ok(&voxcast(&args));
        read_png(Path::new(o)).1
    };
    let a = render(&fly, &[]);
    let b = render(&pre, &["--gradients", "precomputed"]);
    let c = render(&auto, &["--gradients", "auto", "--gradient-budget", "1000000"]);
    assert!(a != b, "--gradients precomputed had no effect");
    assert_eq!(b, c, "auto within its budget is precomputed in an orthographic view");
    let o = out("x.png");
    let o = o.as_str();
    refused(
        &["render", s, "--gradients", "precomputed", "-o", o],
        "--gradients precomputed needs --shading on",
    );
    refused(
        &["render", s, "--shading", "on", "--gradient-budget", "10", "-o", o],
        "--gradient-budget needs --gradients auto",
    );
    refused(
        &["render", s, "--strategy", "splat", "--gradients", "auto", "-o", o],
        "--gradients applies to --strategy raycast",
    );
    refused(
        &["render", s, "--shading", "on", "--gradients", "precomputed", "--bricks", "on", "-o", o],
        "--gradients precomputed with --bricks on",
    );
    refused(&["render", s, "--gradients", "nonesuch", "-o", o], "on-the-fly, precomputed, auto");
}

/// Frame after frame, a process reuses the memory its last frame freed (src/allocator.rs):
/// with glibc's default thresholds each 256² frame on one thread touched some 480 pages
/// afresh (2 000 at 512², 2–5 % of a small volume's frame).
#[test]
fn later_frames_touch_no_new_pages() {
    let faults = |frames: &str| {
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_voxcast"));
        c.args(["bench", "phantom:marschner-lobb:32", "--size", "256x256", "--threads", "1"]);
        c.args(["--frames", frames]);
        let m = run_measured(&mut c).unwrap();
        assert!(m.status.success(), "{}", String::from_utf8_lossy(&m.stderr));
        m.minor_faults
    };
    let (two, ten) = (faults("2"), faults("10"));
    let per_frame = ten.saturating_sub(two) as f64 / 8.0;
    println!("minor page faults: {two} in 2 frames, {ten} in 10 ({per_frame:.1} per later frame)");
    if cfg!(all(target_os = "linux", target_env = "gnu")) {
        assert!(per_frame <= 32.0, "{per_frame} page faults per frame");
    }
}
