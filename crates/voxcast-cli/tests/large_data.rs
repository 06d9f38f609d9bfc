//! Large data end to end: the brick path through the CLI gives the whole-volume PNG; a raw
//! file of 2 GiB renders out of core under `--memory-limit 512M` with its peak resident
//! memory (measured by the OS) under 768 MiB and the in-memory render's image; bad brick
//! requests are one-line errors with exit code 2 and leave no PNG.

mod common;
use common::{ok, refused, voxcast};
use voxcast_testkit::{read_png, run_measured, scratch};

use std::io::{Seek, SeekFrom, Write};
use std::path::Path;
use std::process::Command;

/// The largest difference between two 16-bit PNGs' samples.
fn png16_difference(a: &Path, b: &Path) -> u16 {
    let (ia, da) = read_png(a);
    let (ib, db) = read_png(b);
    assert_eq!((ia.width, ia.height), (ib.width, ib.height));
    assert_eq!(ia.bit_depth, png::BitDepth::Sixteen);
    let samples = |d: &[u8]| -> Vec<u16> {
        d.chunks_exact(2).map(|c| u16::from_be_bytes([c[0], c[1]])).collect()
    };
    let (sa, sb) = (samples(&da), samples(&db));
    assert_eq!(sa.len(), sb.len());
    sa.iter().zip(&sb).map(|(x, y)| x.abs_diff(*y)).max().unwrap_or(0)
}

#[test]
fn bricks_on_gives_the_whole_volume_png() {
    let dir = scratch("bricks-cli");
    for (mode, extra) in [
        ("dvr", &["--shading", "on"][..]),
        ("iso", &["--iso", "0.45"][..]),
        ("lmip", &["--lmip-threshold", "0.5"][..]),
        ("average", &[][..]),
    ] {
        let mut outs = Vec::new();
        for bricks in [&["--bricks", "off"][..], &["--brick", "9"][..]] {
            let out = dir.join(format!("{mode}-{}.png", outs.len()));
            let mut args = vec![
                "render",
                "phantom:marschner-lobb:40:f32",
                "--mode",
                mode,
                "--ert",
                "1",
                "--projection",
                "perspective",
                "--dolly",
                "4",
                "--azimuth",
                "30",
                "--elevation",
                "20",
                "--size",
                "64x64",
                "--depth",
                "16",
                "-o",
                out.to_str().unwrap(),
            ];
            args.extend_from_slice(extra);
            args.extend_from_slice(bricks);
            ok(&voxcast(&args));
            outs.push(out);
        }
        let d = png16_difference(&outs[0], &outs[1]);
        assert!(d <= 2, "{mode}: the brick path differs by {d}/65535");
    }
}

#[test]
fn bad_brick_requests_are_refused_and_leave_no_png() {
    let dir = scratch("bricks-bad");
    let out = dir.join("x.png");
    let o = out.to_str().unwrap();
    refused(&["render", "phantom:sphere:16", "--brick", "0", "-o", o], "at least 1 cell");
    refused(
        &["render", "phantom:sphere:16", "--bricks", "on", "--traversal", "dda", "-o", o],
        "--bricks on",
    );
    refused(&["render", "phantom:sphere:16", "--dolly", "0", "-o", o], "dolly");
    // A raw file above the limit, with a limit below one brick and the images.
    let raw = dir.join("v_32x32x32_u16.raw");
    std::fs::write(&raw, vec![0u8; 32 * 32 * 32 * 2]).unwrap();
    let r = raw.to_str().unwrap();
    refused(&["render", r, "--memory-limit", "16K", "-o", o], "below one brick");
    refused(&["render", r, "--memory-limit", "32K", "--brick", "16", "-o", o], "below one brick");
    // A file shorter than its layout says.
    let short = dir.join("s_32x32x32_u16.raw");
    std::fs::write(&short, vec![0u8; 32 * 32 * 32 * 2 - 7]).unwrap();
    refused(
        &["render", short.to_str().unwrap(), "--memory-limit", "16K", "-o", o],
        "s_32x32x32_u16.raw",
    );
    assert!(!out.exists(), "a refused render left {}", out.display());
}

/// A sparse raw file of 1024³ u16 voxels (2 GiB): zero but for a ball of radius 120 in the
/// middle, written row by row.
fn sparse_ball(path: &Path) {
    let n = 1024usize;
    let mut f = std::fs::File::create(path).unwrap();
    f.set_len((n * n * n * 2) as u64).unwrap();
    let (c, r) = (n as f64 / 2.0 - 10.0, 120.0f64);
    let lo = (c - r).floor() as usize;
    let hi = (c + r).ceil() as usize;
    let mut row = vec![0u8; (hi - lo) * 2];
    for k in lo..hi {
        for j in lo..hi {
            let mut any = false;
            for (x, i) in (lo..hi).enumerate() {
                let d = ((i as f64 - c).powi(2) + (j as f64 - c).powi(2) + (k as f64 - c).powi(2))
                    .sqrt();
                let v = if d < r {
                    (60000.0 * (1.0 - d / r) + 1000.0 * ((i + j) % 7) as f64) as u16
                } else {
                    0
                };
                any |= v > 0;
                row[2 * x..2 * x + 2].copy_from_slice(&v.to_le_bytes());
            }
            if any {
                f.seek(SeekFrom::Start((((k * n + j) * n + lo) * 2) as u64)).unwrap();
                f.write_all(&row).unwrap();
            }
        }
    }
}

#[test]
fn a_2_gib_raw_file_renders_out_of_core_within_the_memory_limit() {
    let dir = scratch("out-of-core");
    let input = dir.join("ball_1024x1024x1024_u16.raw");
    sparse_ball(&input);
    let cache = dir.join("cache");
    let render_from = |input: &Path, limit: &str, out: &Path| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_voxcast"));
        c.env("VOXCAST_CACHE", &cache).args([
            "render",
            input.to_str().unwrap(),
            "--preset",
            "ct-bone",
            "--azimuth",
            "30",
            "--elevation",
            "25",
            "--size",
            "96x96",
            "--step",
            "1",
            "--ert",
            "1",
            "--depth",
            "16",
            "--memory-limit",
            limit,
            "-o",
            out.to_str().unwrap(),
        ]);
        let m = run_measured(&mut c).unwrap();
        assert!(m.status.success(), "{}", String::from_utf8_lossy(&m.stderr));
        (m.peak_bytes, String::from_utf8_lossy(&m.stderr).into_owned())
    };
    let render = |limit: &str, out: &Path| render_from(&input, limit, out).0;
    let (bricked, whole) = (dir.join("bricked.png"), dir.join("whole.png"));
    let peak = render("512M", &bricked);
    println!("out of core: peak resident memory {} MiB", peak >> 20);
    assert!(peak < 768 << 20, "peak resident memory {} MiB", peak >> 20);
    let peak_whole = render("64G", &whole);
    println!("in memory: peak resident memory {} MiB", peak_whole >> 20);
    assert!(peak_whole > 2 << 30, "the in-memory render should hold the 2 GiB volume");
    let d = png16_difference(&bricked, &whole);
    assert!(d <= 2, "out of core differs from in memory by {d}/65535");
    // info and convert stream too.
    let streamed = |args: &[&str]| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_voxcast"));
        c.env("VOXCAST_CACHE", &cache).args(args).args(["--memory-limit", "512M"]);
        let started = std::time::Instant::now();
        let m = run_measured(&mut c).unwrap();
        assert!(m.status.success(), "{args:?}: {}", String::from_utf8_lossy(&m.stderr));
        println!(
            "{}: {:.1} s, peak {} MiB",
            args[0],
            started.elapsed().as_secs_f64(),
            m.peak_bytes >> 20
        );
        assert!(m.peak_bytes < 768 << 20, "{args:?}: peak {} MiB", m.peak_bytes >> 20);
        String::from_utf8_lossy(&m.stdout).into_owned()
    };
    let info = streamed(&["info", input.to_str().unwrap(), "--json"]);
    let info: serde_json::Value = serde_json::from_str(&info).unwrap();
    assert_eq!(info["dims"], serde_json::json!([1024, 1024, 1024]));
    assert_eq!(info["memory"]["renders"], "brick by brick");
    assert_eq!(info["min"], 0.0);
    assert!(info["max"].as_f64().unwrap() > 60000.0, "{info}");
    let counts: u64 =
        info["histogram"]["counts"].as_array().unwrap().iter().map(|c| c.as_u64().unwrap()).sum();
    assert_eq!(counts, 1 << 30);
    let nrrd = dir.join("ball.nrrd");
    // Gzip: the output stays small on disk; its trailer holds the bytes it inflates to.
    streamed(&["convert", input.to_str().unwrap(), nrrd.to_str().unwrap(), "--encoding", "gzip"]);
    let header = {
        use std::io::Read;
        let mut h = vec![0u8; 400];
        std::fs::File::open(&nrrd).unwrap().read_exact(&mut h).unwrap();
        String::from_utf8_lossy(&h).into_owned()
    };
    let header_len = header.find("\n\n").unwrap() as u64 + 2;
    assert!(
        header.contains("sizes: 1024 1024 1024") && header.contains("type: ushort"),
        "{header}"
    );
    assert!(header.contains("encoding: gzip"), "{header}");
    let bytes = std::fs::read(&nrrd).unwrap();
    let body = header_len as usize;
    assert_eq!(&bytes[body..body + 2], &[0x1f, 0x8b], "a gzip stream");
    let inflated = u32::from_le_bytes(bytes[bytes.len() - 4..].try_into().unwrap());
    assert_eq!(inflated, (2u64 << 30) as u32, "the stream inflates to 2 GiB (mod 2^32)");
    std::fs::remove_file(&nrrd).unwrap();
    // OME-Zarr: the pyramid written in a stream, level 0 rendered out of core from the chunks
    // each brick needs: the same picture.
    let zarr = dir.join("ball.ome.zarr");
    let started = std::time::Instant::now();
    streamed(&["convert", input.to_str().unwrap(), zarr.to_str().unwrap(), "--chunk", "128"]);
    println!("convert to OME-Zarr: {:.0} MB/s", 2147.5 / started.elapsed().as_secs_f64());
    let from_zarr = dir.join("zarr.png");
    let started = std::time::Instant::now();
    let (peak, report) = render_from(&zarr, "512M", &from_zarr);
    println!(
        "OME-Zarr level 0 out of core: {:.1} s, peak {} MiB; {}",
        started.elapsed().as_secs_f64(),
        peak >> 20,
        report.trim()
    );
    assert!(peak < 768 << 20, "peak resident memory {} MiB", peak >> 20);
    let d = png16_difference(&from_zarr, &whole);
    assert!(d <= 2, "OME-Zarr out of core differs from in memory by {d}/65535");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Raw-encoded NRRD, uncompressed NIfTI and MetaImage above the limit render brick by brick
/// from the file, as in memory; gzip-encoded ones are refused, naming the limit.
#[test]
fn header_formats_render_out_of_core_and_compressed_ones_are_refused() {
    let dir = scratch("headers-out-of-core");
    let phantom = "phantom:marschner-lobb:48:u16";
    let path = |name: &str| dir.join(name).to_str().unwrap().to_string();
    for name in ["ml.nrrd", "ml.nii", "ml.raw", "ml.nii.gz"] {
        ok(&voxcast(&["convert", phantom, &path(name)]));
    }
    ok(&voxcast(&["convert", phantom, &path("ml-gz.nrrd"), "--encoding", "gzip"]));
    std::fs::write(
        dir.join("ml.mhd"),
        "NDims = 3\nDimSize = 48 48 48\nElementSpacing = 1 1 1\nElementType = MET_USHORT\nElementDataFile = ml.raw\n",
    )
    .unwrap();
    // One space and one transfer function for all: the files carry a patient space (their
    // default orbit starts from anterior) and a volume read brick by brick has no histogram
    // for `auto`.
    let common = [
        "--space",
        "ras",
        "--preset",
        "grey",
        "--shading",
        "on",
        "--azimuth",
        "40",
        "--elevation",
        "15",
        "--size",
        "40x40",
        "--depth",
        "16",
    ];
    let reference = path("in-memory.png");
    let mut args = vec!["render", phantom, "-o", &reference];
    args.extend_from_slice(&common);
    ok(&voxcast(&args));
    for name in ["ml.nrrd", "ml.nii", "ml.mhd"] {
        let input = path(name);
        let out = path(&format!("{name}.png"));
        let mut args = vec!["render", &input, "--memory-limit", "200K", "-o", &out];
        args.extend_from_slice(&common);
        ok(&voxcast(&args));
        let d = png16_difference(Path::new(&out), Path::new(&reference));
        assert!(d <= 2, "{name}: out of core differs from in memory by {d}/65535");
        let info = voxcast(&["info", &input, "--memory-limit", "200K"]);
        ok(&info);
        assert!(
            String::from_utf8_lossy(&info.stdout).contains("renders brick by brick"),
            "{name}: info"
        );
    }
    // --save-scene out of core writes the scene that renders the same picture in memory.
    let (saved, again, first) = (path("saved.json"), path("again.png"), path("first.png"));
    let input = path("ml.nii");
    let mut args = vec!["render", &input, "--memory-limit", "200K", "-o", &first];
    args.extend_from_slice(&["--save-scene", &saved]);
    args.extend_from_slice(&common);
    ok(&voxcast(&args));
    ok(&voxcast(&["render", "--scene-file", &saved, "-o", &again, "--depth", "16"]));
    let d = png16_difference(Path::new(&first), Path::new(&again));
    assert!(d <= 2, "the saved scene renders differently in memory: {d}/65535");
    // Compressed inputs are read whole, within the limit, or refused.
    let out = path("refused.png");
    for name in ["ml-gz.nrrd", "ml.nii.gz"] {
        refused(&["render", &path(name), "--memory-limit", "1K", "-o", &out], "memory limit");
    }
}
