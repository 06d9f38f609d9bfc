//! Issue 24: a minute of mixed traffic on 127.0.0.1 — clients dragging (small frames,
//! superseded ones), a client whose frames run past the render timeout, frames over the
//! budget, bad requests, a client that hangs up mid-render, and the page's polls — gets an
//! answer for every request, and the server's memory stays flat.
//!
//! Alone in its test binary, so that its process is the server's: the memory is this
//! process's resident set (`VmRSS` of `/proc/self/status`).

mod common;

use common::{get, post, start};
use serde_json::json;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::io::AsyncWriteExt;
use voxcast_web::Limits;

/// How long the traffic runs.
const TRAFFIC: Duration = Duration::from_secs(60);
/// The resident set measured after this much traffic is the baseline.
const WARM_UP: Duration = Duration::from_secs(15);
/// The most the resident set may grow from the baseline to the end.
const FLAT_BOUND_MIB: f64 = 32.0;
/// The render timeout of the server under test.
const TIMEOUT: Duration = Duration::from_millis(500);

/// This process's resident set in MiB (`None` where `/proc` is not there).
fn rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

/// Answers by status, shared by the clients.
#[derive(Default)]
struct Tally {
    by_status: [AtomicU64; 6],
    slowest_ms: AtomicU64,
}

const STATUSES: [u16; 6] = [200, 400, 409, 413, 503, 0];

impl Tally {
    fn count(&self, status: u16, took: Duration) {
        let i = STATUSES.iter().position(|&s| s == status).unwrap_or(5);
        self.by_status[i].fetch_add(1, Ordering::Relaxed);
        self.slowest_ms.fetch_max(took.as_millis() as u64, Ordering::Relaxed);
    }
    fn summary(&self) -> String {
        let n: Vec<String> = STATUSES
            .iter()
            .zip(&self.by_status)
            .map(|(s, c)| format!("{s}: {}", c.load(Ordering::Relaxed)))
            .collect();
        format!("{} (slowest {} ms)", n.join(", "), self.slowest_ms.load(Ordering::Relaxed))
    }
}

/// Posts `body` and checks that the answer is one of `allowed` and came within the render
/// timeout and a generous margin (a request left unanswered fails here).
async fn expect(addr: SocketAddr, body: serde_json::Value, allowed: &[u16], tally: &Tally) {
    let sent = Instant::now();
    let answer = tokio::time::timeout(TIMEOUT + Duration::from_secs(20), async {
        post(addr, "/api/render", &body).await
    })
    .await
    .unwrap_or_else(|_| panic!("no answer to {body}"));
    let took = sent.elapsed();
    assert!(allowed.contains(&answer.status), "{body}: {} {}", answer.status, answer.text());
    if answer.status != 200 {
        assert!(answer.json()["error"].is_string(), "{}", answer.text());
    }
    tally.count(answer.status, took);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_minute_of_mixed_traffic_answers_every_request_and_memory_stays_flat() {
    let limits = Limits { render_timeout: TIMEOUT, ..Limits::default() };
    let s = start("phantom:marschner-lobb:64:u8", None, limits).await;
    let addr = s.addr;
    let start_rss = rss_mib().unwrap_or(0.0);
    let began = Instant::now();
    let running = move || began.elapsed() < TRAFFIC;
    let tally = Arc::new(Tally::default());
    let mut tasks = Vec::new();

    // Three clients dragging: small frames, now and then two at once (the first one
    // superseded: 409, or 200 when it was done first).
    for c in 0..3u64 {
        let tally = tally.clone();
        tasks.push(tokio::spawn(async move {
            let mut seq = 0;
            while running() {
                seq += 1;
                let side = 64 + 32 * ((seq + c) % 5);
                let scene = json!({"size": format!("{side}x{side}"), "azimuth": seq % 360});
                let body = json!({"scene": scene, "client": format!("drag{c}"), "seq": seq,
                                  "interacting": seq % 2 == 0, "format": "jpeg"});
                if seq % 5 == 0 {
                    let (t, first) = (tally.clone(), body.clone());
                    let older =
                        tokio::spawn(async move { expect(addr, first, &[200, 409], &t).await });
                    seq += 1;
                    let newer = json!({"scene": scene, "client": format!("drag{c}"), "seq": seq});
                    expect(addr, newer, &[200], &tally).await;
                    older.await.expect("task");
                } else {
                    expect(addr, body, &[200], &tally).await;
                }
            }
        }));
    }
    // A client whose shaded frames (under the budget: 600² rays × 1109 samples at most)
    // run past the timeout on any machine: ≈ 10⁸ samples, every one taken (the grey ramp,
    // no empty-space skipping), where the ray caster takes ≈ 6·10⁷ a second on two cores.
    let t = tally.clone();
    tasks.push(tokio::spawn(async move {
        let mut seq = 0;
        while running() {
            seq += 1;
            let scene = json!({"size": "600x600", "step": 0.1, "ert": 1.0, "shading": true,
                               "preset": "grey", "empty-space-skipping": false});
            let body = json!({"scene": scene, "client": "heavy", "seq": seq});
            expect(addr, body, &[200, 503], &t).await;
        }
    }));
    // Frames over the budget and bad requests, without a client id.
    let t = tally.clone();
    tasks.push(tokio::spawn(async move {
        while running() {
            let scene = json!({"size": "4096x4096", "step": 0.01, "ert": 1.0, "shading": true});
            expect(addr, json!({"scene": scene}), &[413], &t).await;
            expect(addr, json!({"scene": {"step": -1}}), &[400], &t).await;
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }));
    // A client that hangs up while its frame renders.
    tasks.push(tokio::spawn(async move {
        let mut seq = 0;
        while running() {
            seq += 1;
            let body = json!({"scene": {"size": "256x256", "shading": true}, "client": "gone",
                              "seq": seq})
            .to_string();
            if let Ok(mut stream) = tokio::net::TcpStream::connect(addr).await {
                let head = format!(
                    "POST /api/render HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\n\
                     Content-Length: {}\r\n\r\n{body}",
                    body.len()
                );
                let _ = stream.write_all(head.as_bytes()).await;
                tokio::time::sleep(Duration::from_millis(30)).await;
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }));
    // The page's polls, and the resident set once a second.
    let t = tally.clone();
    let sampler = tokio::spawn(async move {
        let (mut warm, mut peak) = (None, 0.0f64);
        while running() {
            for path in ["/api/info", "/api/stats"] {
                let sent = Instant::now();
                let a = get(addr, path).await;
                assert_eq!(a.status, 200, "{path}: {}", a.text());
                t.count(200, sent.elapsed());
            }
            let rss = rss_mib().unwrap_or(0.0);
            peak = peak.max(rss);
            if warm.is_none() && began.elapsed() >= WARM_UP {
                warm = Some(rss);
            }
            tokio::time::sleep(Duration::from_secs(1)).await;
        }
        (warm.unwrap_or(0.0), peak)
    });

    for task in tasks {
        task.await.expect("a client failed");
    }
    let (warm, peak) = sampler.await.expect("sampler");
    let end = rss_mib().unwrap_or(0.0);
    // Everything answered: nothing left in the queue.
    let deadline = Instant::now() + Duration::from_secs(10);
    let stats = loop {
        let stats = get(addr, "/api/stats").await.json();
        if stats["in_progress"] == json!(0) || Instant::now() > deadline {
            break stats;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    println!(
        "{:?} of traffic: answers {}; resident set {start_rss:.1} MiB at the start, \
         {warm:.1} MiB after {WARM_UP:?}, {end:.1} MiB at the end (peak {peak:.1}); {stats}",
        began.elapsed(),
        tally.summary()
    );
    assert_eq!(stats["in_progress"], json!(0), "{stats}");
    assert!(stats["timed_out"].as_u64().unwrap_or(0) > 0, "the timeout was exercised: {stats}");
    assert!(stats["over_budget"].as_u64().unwrap_or(0) > 0, "{stats}");
    if rss_mib().is_some() {
        assert!(
            end <= warm + FLAT_BOUND_MIB,
            "the resident set grew from {warm:.1} to {end:.1} MiB"
        );
    }
}
