//! The viewer on the GPU backend (issue 21): a served frame matches the CPU-served frame of
//! the same scene within the GPU backend's tolerance (1 level in the mean, 4 at any pixel);
//! the volume goes to the device once for all frames and clients, a transfer-function change
//! uploads the table and nothing else; what the GPU does not render is drawn on the CPU and
//! said so; the render timeout still holds.
//!
//! Runs on whatever adapter wgpu finds — in CI, Mesa's lavapipe — on a 64³ phantom and 64²
//! frames. Without an adapter the tests print a notice and pass, except where `CI=true`.

#![cfg(feature = "gpu")]

mod common;

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use serde_json::{json, Value};
use voxcast_gpu::Gpu;
use voxcast_web::{Backend, Limits, ServerConfig};

use common::{get, post, Answer};

const INPUT: &str = "phantom:marschner-lobb:64";

/// A device of this test's own (its upload counters start at zero); `None` (with a notice)
/// where there is none, outside CI.
fn gpu() -> Option<Arc<Gpu>> {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        // The Vulkan loader's WSI layers complain without it.
        let dir = std::env::temp_dir().join("voxcast-web-gpu-tests-xdg");
        let _ = std::fs::create_dir_all(&dir);
        std::env::set_var("XDG_RUNTIME_DIR", dir);
    }
    match Gpu::new() {
        Ok(g) => Some(Arc::new(g)),
        Err(e) if std::env::var("CI").is_ok_and(|v| v == "true") => {
            panic!("CI=true and no GPU adapter: {e}")
        }
        Err(e) => {
            eprintln!("skipping the GPU viewer tests: {e}");
            None
        }
    }
}

async fn start(backend: Backend, limits: Limits) -> SocketAddr {
    start_with(INPUT, backend, limits).await
}

async fn start_with(input: &str, backend: Backend, limits: Limits) -> SocketAddr {
    let config = ServerConfig {
        port: 0,
        input: Some(input.to_string()),
        limits,
        backend,
        ..ServerConfig::default()
    };
    common::start_config(config).await.addr
}

/// The data value at fraction `f` of the volume's range.
async fn value_at(addr: SocketAddr, f: f64) -> f64 {
    let info = get(addr, "/api/info").await.json();
    let (lo, hi) = (info["range"]["min"].as_f64().unwrap(), info["range"]["max"].as_f64().unwrap());
    lo + f * (hi - lo)
}

fn rgba(answer: &Answer) -> Vec<u8> {
    let (info, buf) = voxcast_testkit::decode_png(&answer.body);
    assert_eq!(info.color_type.samples(), 4, "RGBA frames");
    buf
}

async fn frame(addr: SocketAddr, request: &Value) -> Answer {
    let answer = post(addr, "/api/render", request).await;
    assert_eq!(answer.status, 200, "{request}: {}", answer.text());
    answer
}

/// The backend's upload counters, as `/api/stats` reports them.
async fn uploads(addr: SocketAddr) -> (u64, u64) {
    let stats = get(addr, "/api/stats").await.json();
    let b = &stats["backend"];
    (b["volume_uploads"].as_u64().unwrap(), b["table_uploads"].as_u64().unwrap())
}

fn tf(warm: bool) -> Value {
    let colour = if warm { [1.0, 0.6, 0.2] } else { [0.2, 0.6, 1.0] };
    json!({"color": [[0, 0.1, 0.1, 0.1], [1, colour[0], colour[1], colour[2]]],
           "opacity": [[0, 0], [0.3, 0.02], [1, 0.4]]})
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn served_gpu_frames_match_the_cpu_and_upload_the_volume_once() {
    let Some(gpu) = gpu() else { return };
    let on_gpu = start(Backend::Gpu(gpu.clone()), Limits::default()).await;
    let on_cpu = start(Backend::Cpu, Limits::default()).await;
    let info = get(on_gpu, "/api/info").await.json();
    assert_eq!(info["backend"]["name"], "gpu", "{}", info["backend"]);
    assert_eq!(get(on_cpu, "/api/info").await.json()["backend"]["name"], "cpu");
    let iso = format!("{}:#ff8040", value_at(on_cpu, 0.5).await);
    let lmip = value_at(on_cpu, 0.4).await;
    let base = json!({"size": "64x64", "azimuth": 30, "elevation": 20});
    let cases = [
        ("dvr", json!({})),
        ("dvr shaded, perspective", json!({"shading": true, "projection": "perspective"})),
        ("dvr jittered, cropped", json!({"jitter": true, "crop": [4, 60, 0, 63, 8, 50]})),
        ("mip", json!({"mode": "mip"})),
        ("lmip", json!({"mode": "lmip", "lmip-threshold": lmip})),
        ("iso", json!({"mode": "iso", "iso": [iso], "shading": true})),
    ];
    for (client, (name, extra)) in cases.iter().enumerate() {
        let mut scene = base.clone();
        for (k, v) in extra.as_object().unwrap() {
            scene[k] = v.clone();
        }
        // Several clients: the uploaded volume is shared between them.
        let request = json!({"scene": scene, "tf": tf(true), "client": format!("c{client}")});
        let t = std::time::Instant::now();
        let g = frame(on_gpu, &request).await;
        let gpu_ms = t.elapsed().as_secs_f64() * 1e3;
        let t = std::time::Instant::now();
        let c = frame(on_cpu, &request).await;
        let cpu_ms = t.elapsed().as_secs_f64() * 1e3;
        assert_eq!(g.header("x-voxcast-backend"), Some("gpu"), "{name}");
        assert_eq!(c.header("x-voxcast-backend"), Some("cpu"), "{name}");
        let (a, b) = (rgba(&g), rgba(&c));
        assert_eq!(a.len(), b.len(), "{name}");
        let max = a.iter().zip(&b).map(|(x, y)| x.abs_diff(*y)).max().unwrap_or(0);
        let mean =
            a.iter().zip(&b).map(|(x, y)| f64::from(x.abs_diff(*y))).sum::<f64>() / a.len() as f64;
        let lit = b.chunks(4).filter(|p| p[3] > 5).count();
        eprintln!(
            "{name:<28} mean {mean:.4} max {max} levels; served in {gpu_ms:.1} ms on the GPU, {cpu_ms:.1} ms on the CPU (render {} / {} ms)",
            g.header("x-render-ms").unwrap_or("?"),
            c.header("x-render-ms").unwrap_or("?"),
        );
        assert!(lit > 64 * 64 / 20, "{name}: the frame shows something ({lit} pixels)");
        assert!(mean <= 1.0 && max <= 4, "{name}: GPU differs by mean {mean}, max {max} levels");
    }
    // Six frames of six clients, one volume: one upload.
    assert_eq!(gpu.uploads().volumes, 1, "{:?}", gpu.uploads());
    assert_eq!(uploads(on_gpu).await.0, 1);
    let stats = get(on_gpu, "/api/stats").await.json();
    assert_eq!(stats["gpu_frames"], cases.len(), "{stats}");
    assert_eq!(stats["cpu_fallbacks"], 0, "{stats}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_transfer_function_change_uploads_the_table_only() {
    let Some(gpu) = gpu() else { return };
    let addr = start(Backend::Gpu(gpu), Limits::default()).await;
    let scene = |azimuth: f64| json!({"size": "64x64", "azimuth": azimuth, "shading": true});
    frame(addr, &json!({"scene": scene(0.0), "tf": tf(true)})).await;
    assert_eq!(uploads(addr).await, (1, 1));
    // A new view, the same TF: nothing of the volume or the table goes again.
    frame(addr, &json!({"scene": scene(40.0), "tf": tf(true)})).await;
    frame(addr, &json!({"scene": scene(80.0), "tf": tf(true), "format": "jpeg"})).await;
    assert_eq!(uploads(addr).await, (1, 1));
    // A new TF: its table only.
    frame(addr, &json!({"scene": scene(80.0), "tf": tf(false)})).await;
    assert_eq!(uploads(addr).await, (1, 2));
    // A preset is a TF too.
    let mut preset = scene(80.0);
    preset["preset"] = json!("grey");
    frame(addr, &json!({"scene": preset})).await;
    assert_eq!(uploads(addr).await, (1, 3));
    // Back to a TF seen before: its table is still on the device.
    frame(addr, &json!({"scene": scene(10.0), "tf": tf(true)})).await;
    assert_eq!(uploads(addr).await, (1, 3));
    // Slice mode is not rendered on the GPU: the CPU draws it, and says why.
    let slice = frame(addr, &json!({"scene": {"size": "64x64", "mode": "slice"}})).await;
    assert_eq!(slice.header("x-voxcast-backend"), Some("cpu"));
    let note = slice.header("x-voxcast-backend-note").unwrap_or("");
    assert!(note.contains("slice mode"), "{note}");
    let stats = get(addr, "/api/stats").await.json();
    assert_eq!(stats["cpu_fallbacks"], 1, "{stats}");
    assert_eq!(uploads(addr).await, (1, 3), "the CPU's frame uploads nothing");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_render_timeout_holds_on_the_gpu() {
    let Some(gpu) = gpu() else { return };
    let limits = Limits { render_timeout: Duration::from_millis(1), ..Limits::default() };
    let addr = start(Backend::Gpu(gpu), limits).await;
    let request = json!({"scene": {"size": "256x256", "shading": true, "step": 0.25},
                         "tf": tf(true)});
    let answer = post(addr, "/api/render", &request).await;
    assert_eq!(answer.status, 503, "{}", answer.text());
    // Cancelled before the dispatch or at the read-back (or, on a machine slow enough,
    // still waiting for its slot): never answered with a frame.
    eprintln!("past the deadline: {}", answer.text());
    let stats = get(addr, "/api/stats").await.json();
    assert_eq!(stats["timed_out"], 1, "{stats}");
    assert_eq!(stats["completed"], 0, "{stats}");
    // The work budget is checked before any of it, on the GPU as on the CPU.
    let limits = Limits { max_samples_per_frame: 1000, ..Limits::default() };
    let Some(gpu) = self::gpu() else { return };
    let addr = start(Backend::Gpu(gpu.clone()), limits).await;
    let answer = post(addr, "/api/render", &request).await;
    assert_eq!(answer.status, 413, "{}", answer.text());
    assert_eq!(gpu.uploads().volumes, 0, "refused before the volume went to the device");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn each_level_of_detail_uploads_once_and_a_volume_let_go_frees_its_buffer() {
    let Some(gpu) = gpu() else { return };
    // 128³: a level 1 of 64³ is built beside it, which frames drawn while dragging draw.
    let addr = start_with("phantom:marschner-lobb:128", Backend::Gpu(gpu), Limits::default()).await;
    let request = |azimuth: f64, interacting: bool| {
        json!({"scene": {"size": "128x128", "azimuth": azimuth}, "tf": tf(true),
               "interacting": interacting})
    };
    let still = frame(addr, &request(0.0, false)).await;
    assert_eq!(still.header("x-voxcast-level"), Some("0/2"));
    let dragged = frame(addr, &request(10.0, true)).await;
    assert_eq!(dragged.header("x-voxcast-level"), Some("1/2"));
    for azimuth in [20.0, 30.0] {
        frame(addr, &request(azimuth, true)).await;
    }
    frame(addr, &request(40.0, false)).await;
    // Two levels, each uploaded once; both kept while the server keeps the volume.
    assert_eq!(uploads(addr).await.0, 2);
    let stats = get(addr, "/api/stats").await.json();
    assert_eq!(stats["backend"]["volumes_on_device"], 2, "{stats}");
    assert_eq!(stats["gpu_frames"], 5, "{stats}");
    // A volume the server lets go (it keeps three besides its own) frees its buffer.
    for n in [16, 17, 18, 19] {
        let volume = format!("phantom:marschner-lobb:{n}");
        frame(addr, &json!({"volume": volume, "scene": {"size": "32x32"}, "tf": tf(true)})).await;
    }
    let stats = get(addr, "/api/stats").await.json();
    assert_eq!(stats["backend"]["volume_uploads"], 6, "{stats}");
    assert_eq!(stats["backend"]["volumes_on_device"], 2 + 3, "{stats}");
}
