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

/// A `voxcast serve` child, killed when dropped.
struct Serving {
    child: std::process::Child,
    addr: String,
}

impl Drop for Serving {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Starts `voxcast serve` on a free port (the drivers hidden where `hide`), and waits for the
/// line saying where it listens.
fn serve(args: &[&str], hide: bool) -> Serving {
    use std::io::BufRead;
    let mut command = Command::new(env!("CARGO_BIN_EXE_voxcast"));
    command.args(["serve", "phantom:marschner-lobb:16", "--port", "0"]).args(args);
    if hide {
        command
            .env("WGPU_BACKEND", "vulkan")
            .env("VK_ICD_FILENAMES", "/nonexistent.json")
            .env("VK_DRIVER_FILES", "/nonexistent.json");
    }
    let mut child = command
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run voxcast serve");
    let stdout = child.stdout.take().expect("stdout");
    let mut line = String::new();
    std::io::BufReader::new(stdout).read_line(&mut line).expect("reads stdout");
    let addr = line
        .trim()
        .strip_prefix("voxcast viewer: open http://")
        .and_then(|a| a.strip_suffix('/'))
        .unwrap_or_else(|| panic!("not the viewer's address: {line:?}"))
        .to_string();
    Serving { child, addr }
}

/// One HTTP/1.1 request on a fresh connection: the status, the header block, the body.
fn http(addr: &str, method: &str, path: &str, body: &str) -> (u16, String, Vec<u8>) {
    use std::io::{Read, Write};
    let mut s = std::net::TcpStream::connect(addr).expect("connects");
    s.set_read_timeout(Some(std::time::Duration::from_secs(60))).expect("timeout");
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: x\r\nConnection: close\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )
    .expect("writes");
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).expect("reads");
    let split = raw.windows(4).position(|w| w == b"\r\n\r\n").expect("headers");
    let head = String::from_utf8_lossy(&raw[..split]).to_lowercase();
    let status = head[9..12].parse().expect("a status");
    (status, head, raw[split + 4..].to_vec())
}

fn info_backend(addr: &str) -> serde_json::Value {
    let (status, _, body) = http(addr, "GET", "/api/info", "");
    assert_eq!(status, 200);
    let info: serde_json::Value = serde_json::from_slice(&body).expect("JSON");
    info["backend"].clone()
}

#[test]
fn serve_takes_the_backend() {
    // No adapter: gpu stops before serving, in one line, exit 2 (a server that started
    // instead is killed after a minute and fails the test).
    let mut child = Command::new(env!("CARGO_BIN_EXE_voxcast"))
        .args(["serve", "phantom:marschner-lobb:16", "--port", "0", "--backend", "gpu"])
        .env("WGPU_BACKEND", "vulkan")
        .env("VK_ICD_FILENAMES", "/nonexistent.json")
        .env("VK_DRIVER_FILES", "/nonexistent.json")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run voxcast serve");
    let started = std::time::Instant::now();
    while child.try_wait().expect("waits").is_none() {
        if started.elapsed() > std::time::Duration::from_secs(60) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("serve --backend gpu without an adapter did not exit");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let out = child.wait_with_output().expect("output");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    assert!(err.contains("no GPU adapter found"), "{err}");
    assert!(out.stdout.is_empty(), "served: {}", String::from_utf8_lossy(&out.stdout));
    // No adapter: auto serves on the CPU, with a notice.
    let mut auto = serve(&["--backend", "auto"], true);
    assert_eq!(info_backend(&auto.addr)["name"], "cpu");
    let _ = auto.child.kill();
    let mut err = String::new();
    std::io::Read::read_to_string(&mut auto.child.stderr.take().expect("stderr"), &mut err)
        .expect("reads stderr");
    assert!(err.contains("rendering on the CPU: no GPU adapter found"), "{err}");
    // The default is the CPU.
    let cpu = serve(&[], false);
    assert_eq!(info_backend(&cpu.addr)["name"], "cpu");
    drop(cpu);
    if !has_adapter() {
        return;
    }
    // With one, frames are drawn on the GPU and say so.
    let gpu = serve(&["--backend", "gpu"], false);
    let backend = info_backend(&gpu.addr);
    assert_eq!(backend["name"], "gpu", "{backend}");
    let request = r#"{"scene": {"size": "32x32", "mode": "mip"}}"#;
    let (status, head, body) = http(&gpu.addr, "POST", "/api/render", request);
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&body));
    assert!(head.contains("x-voxcast-backend: gpu"), "{head}");
    assert_eq!(info_backend(&gpu.addr)["volume_uploads"], 1);
}
