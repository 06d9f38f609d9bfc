//! `voxcast render` under mpirun (the `mpi` feature; Open MPI): for 1, 2, 3, 4 and 8 ranks
//! and both compositing algorithms the image equals the one-process render (16-bit PNG, at
//! most 2/65535 per channel) over dvr (shaded and not), iso, mip, minip and average,
//! orthographic and perspective views from several octants, an eye inside the volume,
//! jitter and a crop box; each rank reads only its box of a raw file and its peak memory
//! follows its share; a rank that cannot read its part or fails while rendering stops every
//! rank with exit code 2 and the cause on stderr, within seconds.
#![cfg(feature = "mpi")]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use voxcast_testkit::{read_png, scratch};

/// `mpirun -np N voxcast ARGS` (oversubscribed, as root where needed, ranks yielding the
/// cores while they wait).
fn mpirun(ranks: usize, args: &[String]) -> Output {
    let start = Instant::now();
    let mut child = Command::new("mpirun")
        .args(["--oversubscribe", "--mca", "mpi_yield_when_idle", "1", "-np"])
        .arg(ranks.to_string())
        .arg(env!("CARGO_BIN_EXE_voxcast"))
        .args(args)
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env("OMPI_MCA_rmaps_base_oversubscribe", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("mpirun (apt-get install openmpi-bin libopenmpi-dev)");
    // No hang: a run that outlives this is killed and fails the test.
    loop {
        if child.try_wait().expect("wait").is_some() {
            break;
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("mpirun -np {ranks} {args:?} still running after 120 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().expect("output")
}

/// One process, no mpirun.
fn alone(args: &[String]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_voxcast")).args(args).output().expect("voxcast")
}

fn strings(args: &[&str]) -> Vec<String> {
    args.iter().map(|s| s.to_string()).collect()
}

/// The largest difference per channel between two 16-bit PNGs of the same size.
fn difference(a: &Path, b: &Path) -> u16 {
    let ((ia, pa), (ib, pb)) = (read_png(a), read_png(b));
    assert_eq!((ia.width, ia.height), (ib.width, ib.height));
    let level = |p: &[u8]| -> Vec<u16> {
        p.chunks_exact(2).map(|c| u16::from_be_bytes([c[0], c[1]])).collect()
    };
    level(&pa).iter().zip(level(&pb)).map(|(x, y)| x.abs_diff(y)).max().unwrap_or(0)
}

fn ok(out: &Output, what: &str) {
    assert!(
        out.status.success(),
        "{what}: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A raw u16 file with a smooth, asymmetric field, and the flags that read it.
fn raw_field(dir: &Path, n: [usize; 3]) -> (PathBuf, Vec<String>) {
    let path = dir.join("field.raw");
    let mut bytes = Vec::with_capacity(n.iter().product::<usize>() * 2);
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let (x, y, z) = (
                    i as f64 / n[0] as f64 - 0.5,
                    j as f64 / n[1] as f64 - 0.45,
                    k as f64 / n[2] as f64 - 0.55,
                );
                let r = (x * x + 0.7 * y * y + 1.3 * z * z).sqrt();
                let v = (1.0 - 2.2 * r).max(0.0) * (0.8 + 0.2 * (9.0 * x + 5.0 * y * z).sin());
                bytes.extend_from_slice(&((v * 60000.0) as u16).to_le_bytes());
            }
        }
    }
    std::fs::write(&path, bytes).unwrap();
    let dims = format!("{},{},{}", n[0], n[1], n[2]);
    let flags = strings(&["--dims", &dims, "--type", "u16", "--spacing", "1,0.8,1.3"]);
    (path, flags)
}

#[test]
fn every_rank_count_and_algorithm_gives_the_one_process_image() {
    let dir = scratch("mpi-images");
    let (raw, raw_flags) = raw_field(&dir, [29, 23, 19]);
    let raw = raw.to_str().unwrap().to_string();
    let ml = "phantom:marschner-lobb:33:f32".to_string();
    let common = strings(&["--ert", "1", "--size", "40x34", "--depth", "16"]);
    // (name, input, flags): every mode that composites, views from several octants.
    let scenes: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "dvr shaded perspective",
            ml.clone(),
            vec![
                "--preset",
                "grey",
                "--shading",
                "on",
                "--projection",
                "perspective",
                "--azimuth",
                "35",
                "--elevation",
                "25",
            ],
        ),
        (
            "iso",
            raw.clone(),
            vec![
                "--mode",
                "iso",
                "--iso",
                "20000:#ffcc66:0.6",
                "--iso",
                "40000",
                "--shading",
                "on",
                "--azimuth",
                "215",
                "--elevation",
                "-30",
            ],
        ),
        (
            "mip, eye inside",
            ml.clone(),
            vec!["--mode", "mip", "--projection", "perspective", "--dolly", "6", "--azimuth", "60"],
        ),
        (
            // Cropped to inside the field, where the minimum along a ray is not 0.
            "minip jitter, crop",
            raw.clone(),
            vec!["--mode", "minip", "--jitter", "--crop", "10,19,7,14,7,14", "--azimuth", "125"],
        ),
        (
            "average, crop",
            raw.clone(),
            vec![
                "--mode",
                "average",
                "--crop",
                "3,25,2,20,1,15",
                "--azimuth",
                "300",
                "--elevation",
                "-20",
            ],
        ),
        (
            "dvr",
            raw.clone(),
            // DVR pinned to the grey preset: across processes no rank holds the histogram
            // that the one-process default (`auto`) is derived from.
            vec![
                "--azimuth",
                "160",
                "--elevation",
                "10",
                "--projection",
                "perspective",
                "--preset",
                "grey",
            ],
        ),
    ];
    let mut runs = 0;
    for (s, (name, input, flags)) in scenes.iter().enumerate() {
        let mut args = vec!["render".to_string(), input.clone()];
        if input == &raw {
            args.extend(raw_flags.iter().cloned());
        }
        args.extend(common.iter().cloned());
        args.extend(flags.iter().map(|f| f.to_string()));
        let one = dir.join(format!("{s}-one.png"));
        let mut one_args = args.clone();
        one_args.extend(["-o".to_string(), one.to_str().unwrap().to_string()]);
        ok(&alone(&one_args), name);
        let (_, pixels) = read_png(&one);
        let lit = pixels.chunks_exact(8).filter(|p| p[..6].iter().any(|&b| b > 8)).count();
        assert!(lit * 50 > pixels.len() / 8, "{name}: the picture is nearly empty ({lit} lit)");
        // Every scene at two rank counts with both algorithms; every count and algorithm
        // across the scenes.
        for ranks in [[1, 3], [2, 8], [4, 3], [8, 5], [3, 2], [5, 4]][s] {
            for algorithm in ["tree", "binary-swap"] {
                let out = dir.join(format!("{s}-{ranks}-{algorithm}.png"));
                let mut a = args.clone();
                a.extend(strings(&["--compositing", algorithm, "-o", out.to_str().unwrap()]));
                ok(&mpirun(ranks, &a), &format!("{name}, {ranks} ranks, {algorithm}"));
                let d = difference(&one, &out);
                println!("{name}: {ranks} ranks, {algorithm}: {d}/65535");
                assert!(d <= 2, "{name}, {ranks} ranks, {algorithm}: {d}/65535");
                runs += 1;
            }
        }
    }
    assert_eq!(runs, 24);
}

#[test]
fn each_rank_reads_only_its_box_and_its_memory_follows_its_share() {
    let dir = scratch("mpi-memory");
    let n = [320, 320, 320];
    let (raw, flags) = raw_field(&dir, n);
    let file_bytes = std::fs::metadata(&raw).unwrap().len();
    let stats = dir.join("ranks.json");
    let mut args = vec!["render".to_string(), raw.to_str().unwrap().to_string()];
    args.extend(flags);
    args.extend(strings(&["--size", "256x256", "--threads", "1", "-o"]));
    args.push(dir.join("out.png").to_str().unwrap().to_string());
    args.extend(strings(&["--rank-stats", stats.to_str().unwrap()]));
    let ranks = 4;
    let out = mpirun(ranks, &args);
    ok(&out, "render on 4 ranks");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    let per_rank = report["ranks"].as_array().unwrap();
    assert_eq!(per_rank.len(), ranks);
    let images = 256 * 256 * 16 * 6; // partials, composites and messages, a few of each
    for r in per_rank {
        let read = r["bytes_read"].as_u64().unwrap();
        let held = r["voxels_held"].as_u64().unwrap() * 2;
        let peak = r["peak_resident_bytes"].as_u64().unwrap();
        println!(
            "rank {}: read {read} of {file_bytes} bytes, holds {held}, peak resident {} MiB",
            r["rank"],
            peak >> 20
        );
        assert_eq!(read, held, "a rank reads exactly the voxels it holds");
        assert!(read < file_bytes * 3 / 10, "rank {} read {read} of {file_bytes}", r["rank"]);
        // Its share with ghosts, the images, and the process itself (about 30 MiB).
        let bound = held + images + (48 << 20);
        assert!(peak < bound, "rank {} peak {peak} over {bound}", r["rank"]);
        assert!(peak < file_bytes, "rank {} peak {peak} holds the whole file", r["rank"]);
    }
}

/// Every rank exits 2 within seconds and the cause is on stderr, in one line from voxcast.
fn fails(ranks: usize, args: &[String], env: Option<&str>, cause: &str) {
    let start = Instant::now();
    let out = match env {
        Some(fault) => {
            let mut c = Command::new("mpirun");
            c.args(["--oversubscribe", "-x", "VOXCAST_TEST_FAIL", "-np"])
                .arg(ranks.to_string())
                .arg(env!("CARGO_BIN_EXE_voxcast"))
                .args(args)
                .env("VOXCAST_TEST_FAIL", fault)
                .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
                .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1");
            c.output().expect("mpirun")
        }
        None => mpirun(ranks, args),
    };
    let took = start.elapsed();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(took < Duration::from_secs(30), "took {took:?}");
    let ours: Vec<&str> = err.lines().filter(|l| l.starts_with("voxcast:")).collect();
    assert_eq!(ours.len(), 1, "one line from voxcast: {err}");
    assert!(ours[0].contains(cause), "'{cause}' not in {}", ours[0]);
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn a_rank_that_cannot_read_or_render_stops_every_rank() {
    let dir = scratch("mpi-faults");
    let (raw, flags) = raw_field(&dir, [20, 18, 16]);
    let render = |input: &str| {
        let mut a = vec!["render".to_string(), input.to_string()];
        a.extend(flags.iter().cloned());
        a.extend(strings(&["--size", "24x24", "-o", dir.join("x.png").to_str().unwrap()]));
        a
    };
    fails(4, &render(dir.join("missing.raw").to_str().unwrap()), None, "rank 0 of 4");
    // A file too short for the last rank's box (and so for the grid).
    let short = dir.join("short.raw");
    let bytes = std::fs::read(&raw).unwrap();
    std::fs::write(&short, &bytes[..bytes.len() - 100]).unwrap();
    fails(3, &render(short.to_str().unwrap()), None, "of 3");
    fails(4, &render(raw.to_str().unwrap()), Some("2:read"), "rank 2 of 4: cannot read its box");
    fails(3, &render(raw.to_str().unwrap()), Some("1:render"), "rank 1 of 3: the renderer failed");
    // A compressed input cannot be read a box at a time: refused on every rank.
    let gz = dir.join("field.nii.gz");
    let mut convert = vec!["convert".to_string(), raw.to_str().unwrap().to_string()];
    convert.extend(flags.iter().cloned());
    convert.push(gz.to_str().unwrap().to_string());
    ok(&alone(&convert), "convert");
    let mut args = vec!["render".to_string(), gz.to_str().unwrap().to_string()];
    args.extend(strings(&["--size", "24x24", "-o", dir.join("y.png").to_str().unwrap()]));
    fails(2, &args, None, "reads only its own box");
    // Other commands do not run across processes.
    fails(2, &strings(&["info", "phantom:sphere:16"]), None, "only `render` and `bench`");
    let _ = common::voxcast;
}

#[test]
fn bench_reports_render_compositing_and_bytes_per_rank() {
    let args = strings(&[
        "bench",
        "phantom:marschner-lobb:40:u8",
        "--size",
        "64x64",
        "--frames",
        "2",
        "--compositing",
        "binary-swap",
        "--json",
    ]);
    let out = mpirun(3, &args);
    ok(&out, "bench on 3 ranks");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["ranks"], 3);
    assert_eq!(report["compositing"], "binary-swap");
    let sent = report["bytes_sent_per_rank"].as_array().unwrap();
    assert_eq!(sent.len(), 3);
    // Binary swap on 3: rank 2 folds its whole image into rank 1 (64·64·16 bytes), rank 1
    // swaps half with rank 0 and sends rank 0 its quarter… every rank but 0 sends.
    assert!(sent[1].as_u64().unwrap() > 0 && sent[2].as_u64().unwrap() == 64 * 64 * 16);
    for key in ["render_ms", "composite_ms", "total_ms", "samples_per_s"] {
        assert!(report[key].as_f64().unwrap() > 0.0, "{key}: {report}");
    }
}
