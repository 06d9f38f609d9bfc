//! Issue 24: one request must not take the viewer from everyone else. A frame over the work
//! budget is refused at once with the budget in the message; a frame under it renders beside
//! another client's small frame (fair turns) and is cancelled at the render timeout; the
//! budget and the timeout are in `/api/info`.

mod common;

use common::{get, post, start};
use serde_json::{json, Value};
use std::net::SocketAddr;
use std::time::{Duration, Instant};
use voxcast_web::Limits;

/// The issue's volume.
const INPUT: &str = "phantom:marschner-lobb:256:u8";

/// The issue's bound on another client's small frame.
const SMALL_FRAME_BOUND: Duration = Duration::from_secs(2);

/// The most samples a ray takes through a 256³ volume of unit spacing at `step` (the
/// library's bound: the diagonal over the step, and the first sample).
fn samples_per_ray_256(step: f64) -> u64 {
    (255.0 * 3f64.sqrt() / step).floor() as u64 + 1
}

/// A shaded frame without early ray termination (the dearest samples) of client `a`, as
/// large as `budget` allows at step 0.5.
fn heavy_under(budget: u64) -> Value {
    let side = ((budget / samples_per_ray_256(0.5)) as f64).sqrt().floor() as u64;
    json!({
        "scene": {"size": format!("{side}x{side}"), "step": 0.5, "ert": 1.0, "shading": true,
                  "azimuth": 30, "elevation": 20},
        "format": "jpeg", "client": "a", "seq": 1,
    })
}

/// Client b's 128×128 frame, and how long its answer took.
async fn small_frame(addr: SocketAddr, seq: u64) -> (common::Answer, Duration) {
    let sent = Instant::now();
    let body = json!({"scene": {"size": "128x128"}, "client": "b", "seq": seq});
    let answer = post(addr, "/api/render", &body).await;
    (answer, sent.elapsed())
}

async fn wait_for(addr: SocketAddr, key: &str, at_least: u64) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while get(addr, "/api/stats").await.json()[key].as_u64().unwrap_or(0) < at_least {
        assert!(Instant::now() < deadline, "{key} never reached {at_least}");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
}

/// The three timings in one test, so that they do not share the cores with each other.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_heavy_frame_never_holds_another_clients_small_frame() {
    let s = start(INPUT, None, Limits::default()).await;
    let addr = s.addr;
    let budget = Limits::default().max_samples_per_frame;
    // Warm up: the volume's tables and levels are built by the first frames.
    let (warm, _) = small_frame(addr, 1).await;
    assert_eq!(warm.status, 200, "{}", warm.text());

    // 1. The issue's request: refused at once, the budget in the message.
    let issue = json!({
        "scene": {"size": "4096x4096", "step": 0.01, "ert": 1.0, "shading": true},
        "client": "a", "seq": 1,
    });
    let sent = Instant::now();
    let refused = post(addr, "/api/render", &issue).await;
    let refused_after = sent.elapsed();
    assert_eq!(refused.status, 413, "{}", refused.text());
    let why = refused.json()["error"].as_str().unwrap_or_default().to_string();
    assert!(why.contains(&format!("budget of {budget} samples per frame")), "{why}");
    assert!(why.contains("4096x4096 rays × 44168 samples per ray"), "{why}");
    let (b, b_after) = small_frame(addr, 2).await;
    assert_eq!(b.status, 200, "{}", b.text());
    println!("the issue's frame: refused in {refused_after:?} ({why}); b's 128² frame then took {b_after:?}");
    assert!(b_after < SMALL_FRAME_BOUND, "b waited {b_after:?}");

    // 2. A frame just under the budget in flight: b's frame renders beside it.
    let heavy = heavy_under(budget);
    let a = tokio::spawn(async move {
        let sent = Instant::now();
        let answer = post(addr, "/api/render", &heavy).await;
        (answer, sent.elapsed())
    });
    wait_for(addr, "started", 3).await;
    tokio::time::sleep(Duration::from_millis(200)).await;
    let (b, b_after) = small_frame(addr, 3).await;
    let (a, a_after) = a.await.expect("task");
    assert_eq!(b.status, 200, "{}", b.text());
    assert!(
        a.status == 200 || (a.status == 503 && a.text().contains("render timeout")),
        "{}: {}",
        a.status,
        a.text()
    );
    println!(
        "with a's frame ({} samples, answered {} after {a_after:?}) in flight, b's 128² frame \
         took {b_after:?}",
        a.header("x-voxcast-samples").unwrap_or("-"),
        a.status
    );
    assert!(b_after < SMALL_FRAME_BOUND, "b waited {b_after:?} behind a");
    assert!(a_after < Limits::default().render_timeout + Duration::from_secs(5));

    // 3. The same frame with a quarter-second timeout: cut off at the deadline.
    let limits = Limits { render_timeout: Duration::from_millis(250), ..Limits::default() };
    let s = start(INPUT, None, limits).await;
    let (warm, _) = small_frame(s.addr, 1).await;
    assert_eq!(warm.status, 200, "{}", warm.text());
    let sent = Instant::now();
    let cut = post(s.addr, "/api/render", &heavy_under(budget)).await;
    let cut_after = sent.elapsed();
    assert_eq!(cut.status, 503, "{}", cut.text());
    assert!(cut.text().contains("render timeout of 0.25 s"), "{}", cut.text());
    let stats = get(s.addr, "/api/stats").await.json();
    println!("cut off at the 0.25 s deadline: answered after {cut_after:?}; {stats}");
    assert_eq!(stats["timed_out"], json!(1), "{stats}");
    assert_eq!(stats["cancelled"], json!(1), "the render itself stopped: {stats}");
    assert_eq!(stats["in_progress"], json!(0), "nothing left running: {stats}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn info_reports_the_budget_and_a_frame_at_the_budget_renders() {
    let frame = json!({"scene": {"size": "96x80", "step": 0.7}});
    let s = start("phantom:sphere:32", None, Limits::default()).await;
    let info = get(s.addr, "/api/info").await.json();
    assert_eq!(info["max_samples_per_frame"], json!(Limits::default().max_samples_per_frame));
    assert_eq!(info["render_timeout_s"], json!(30.0));
    let probe = post(s.addr, "/api/render", &frame).await;
    assert_eq!(probe.status, 200, "{}", probe.text());
    let samples: u64 = probe.header("x-voxcast-samples").and_then(|v| v.parse().ok()).unwrap();
    // 31·√3 / 0.7 = 76.7: 77 samples per ray.
    assert_eq!(samples, 96 * 80 * 77);

    // A budget of exactly that work: this frame renders, one row more is refused.
    let limits = Limits {
        max_samples_per_frame: samples,
        render_timeout: Duration::from_millis(1500),
        ..Limits::default()
    };
    let s = start("phantom:sphere:32", None, limits).await;
    let info = get(s.addr, "/api/info").await.json();
    assert_eq!(info["max_samples_per_frame"], json!(samples));
    assert_eq!(info["render_timeout_s"], json!(1.5));
    let at = post(s.addr, "/api/render", &frame).await;
    assert_eq!(at.status, 200, "{}", at.text());
    let over = post(s.addr, "/api/render", &json!({"scene": {"size": "96x81", "step": 0.7}})).await;
    assert_eq!(over.status, 413, "{}", over.text());
    let why = over.json()["error"].as_str().unwrap_or_default().to_string();
    assert_eq!(
        why,
        format!(
            "this frame asks for up to 96x81 rays × 77 samples per ray = {} samples, over the \
             server's budget of {samples} samples per frame (max-samples-per-frame): use a \
             larger step or a smaller size",
            96 * 81 * 77
        )
    );
    let stats = get(s.addr, "/api/stats").await.json();
    assert_eq!(stats["over_budget"], json!(1));
    assert_eq!(stats["started"], json!(1), "the refused frame never started");
}
