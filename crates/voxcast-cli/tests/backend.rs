//! `--backend cpu|gpu|auto` and `voxcast info --backends` (issue 21): without an adapter
//! `gpu` is one line and exit 2 and `auto` renders on the CPU with a notice; with one (in CI,
//! lavapipe) `gpu` draws the CPU's picture within the GPU backend's tolerance.

#![cfg(feature = "gpu")]

mod common;

use std::process::{Command, Output};

use common::voxcast;

/// voxcast with every Vulkan driver and the GL backend hidden from wgpu.
fn without_adapters(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_voxcast"))
        .args(args)
        .env("WGPU_BACKEND", "vulkan")
        .env("VK_ICD_FILENAMES", "/nonexistent.json")
        .env("VK_DRIVER_FILES", "/nonexistent.json")
        .output()
        .expect("run voxcast")
}

fn scene(out: &std::path::Path, mode: &str) -> Vec<String> {
    ["render", "phantom:marschner-lobb:32", "--size", "48x48", "--mode", mode, "-o"]
        .iter()
        .map(|s| s.to_string())
        .chain([out.display().to_string()])
        .collect()
}

#[test]
fn gpu_without_an_adapter_is_one_line_and_exit_2() {
    let dir = voxcast_testkit::scratch("backend-none");
    let out_png = dir.join("gpu.png");
    let mut args = scene(&out_png, "mip");
    args.extend(["--backend".into(), "gpu".into()]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = without_adapters(&args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("voxcast")).collect();
    assert_eq!(lines.len(), 1, "not one line: {err}");
    assert!(lines[0].contains("no GPU adapter found"), "{err}");
    assert!(!out_png.exists());
}

#[test]
fn auto_without_an_adapter_renders_on_the_cpu_with_a_notice() {
    let dir = voxcast_testkit::scratch("backend-auto");
    let (auto_png, cpu_png) = (dir.join("auto.png"), dir.join("cpu.png"));
    let mut args = scene(&auto_png, "mip");
    args.extend(["--backend".into(), "auto".into()]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = without_adapters(&args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("rendering on the CPU: no GPU adapter found"), "{err}");
    let args = scene(&cpu_png, "mip");
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    common::ok(&voxcast(&args));
    assert_eq!(std::fs::read(&auto_png).unwrap(), std::fs::read(&cpu_png).unwrap());
}

#[test]
fn info_lists_the_backends() {
    let out = without_adapters(&["info", "--backends"]);
    common::ok(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.starts_with("cpu: "), "{text}");
    assert!(text.contains("gpu: no adapter found"), "{text}");
}

/// Whether voxcast finds an adapter (in CI, lavapipe): outside CI, a notice where it does
/// not; under `CI=true`, a failure.
fn has_adapter() -> bool {
    let listed = voxcast(&["info", "--backends"]);
    common::ok(&listed);
    let found = String::from_utf8_lossy(&listed.stdout)
        .lines()
        .any(|l| l.starts_with("gpu: ") && !l.contains("no adapter") && !l.contains("not built"));
    if !found {
        assert!(std::env::var("CI").as_deref() != Ok("true"), "CI=true and no GPU adapter");
        eprintln!("skipping the GPU part: no GPU adapter");
    }
    found
}

#[test]
fn gpu_draws_the_cpu_picture_where_there_is_an_adapter() {
    if !has_adapter() {
        return;
    }
    let dir = voxcast_testkit::scratch("backend-gpu");
    let (gpu_png, cpu_png) = (dir.join("gpu.png"), dir.join("cpu.png"));
    for mode in ["dvr", "mip", "iso"] {
        let mut args = scene(&gpu_png, mode);
        args.extend(["--backend".into(), "gpu".into()]);
        if mode == "iso" {
            args.extend(["--iso".into(), "0.5".into()]);
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        common::ok(&voxcast(&args));
        let mut args = scene(&cpu_png, mode);
        if mode == "iso" {
            args.extend(["--iso".into(), "0.5".into()]);
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        common::ok(&voxcast(&args));
        let (_, a) = voxcast_testkit::read_png(&gpu_png);
        let (_, b) = voxcast_testkit::read_png(&cpu_png);
        let max = a.iter().zip(&b).map(|(x, y)| x.abs_diff(*y)).max().unwrap();
        let mean =
            a.iter().zip(&b).map(|(x, y)| f64::from(x.abs_diff(*y))).sum::<f64>() / a.len() as f64;
        assert!(max <= 4 && mean <= 1.0, "{mode}: max {max}, mean {mean}");
    }
    // What the GPU does not render is refused in one line.
    let mut args = scene(&gpu_png, "mip");
    args.extend(["--backend".into(), "gpu".into(), "--strategy".into(), "shear-warp".into()]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    common::refused(&args, "the GPU backend does not render the shear-warp strategy");
}

#[test]
fn compare_and_bench_take_the_backend() {
    let dir = voxcast_testkit::scratch("backend-compare");
    let sheet = dir.join("sheet.png");
    let sheet_arg = sheet.display().to_string();
    let compare = ["compare", "phantom:marschner-lobb:24", "--size", "32x32", "-o", &sheet_arg];
    // No adapter: gpu is one line and exit 2, auto renders every panel on the CPU.
    let out = without_adapters(&[&compare[..], &["--backend", "gpu"]].concat());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("no GPU adapter found"), "{err}");
    let out = without_adapters(&[&compare[..], &["--backend", "auto"]].concat());
    common::ok(&out);
    assert!(String::from_utf8_lossy(&out.stderr).contains("rendering on the CPU"));
    assert!(sheet.exists());
    let bench =
        ["bench", "phantom:marschner-lobb:24", "--size", "32x32", "--frames", "2", "--json"];
    let out = without_adapters(&[&bench[..], &["--backend", "gpu"]].concat());
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    let out = without_adapters(&[&bench[..], &["--backend", "auto"]].concat());
    common::ok(&out);
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["backend"], "cpu");
    // --strategies compares the CPU's strategies.
    common::refused(
        &[&compare[..], &["--strategies", "--backend", "gpu"]].concat(),
        "--strategies compares the CPU's strategies",
    );
    if !has_adapter() {
        return;
    }
    let out = voxcast(&[&bench[..], &["--backend", "gpu"]].concat());
    common::ok(&out);
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["backend"], "gpu");
    // The slice panel is drawn on the CPU, the others on the GPU, and the labels say so.
    let out = voxcast(&[&compare[..], &["--backend", "gpu"]].concat());
    common::ok(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("the slice panel on the CPU"), "{err}");
}
