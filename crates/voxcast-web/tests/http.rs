//! HTTP tests against a server on a free loopback port: path traversal, bad parameters,
//! many clients at once, stale renders dropped or cancelled part-way, and the new modes'
//! controls.

mod common;

use common::{get, post, request, start};
use serde_json::{json, Value};
use std::time::{Duration, Instant};
use voxcast_testkit::scratch;
use voxcast_web::Limits;

/// A scratch folder holding the server's data folder (`data`, with a subfolder, a volume and
/// a link to a volume outside it) and a volume beside it, outside (not the shared datasets).
fn data_dir() -> (std::path::PathBuf, std::path::PathBuf) {
    let root = scratch("web-http");
    let inside = root.join("data");
    std::fs::create_dir_all(inside.join("sub")).expect("temp dir");
    std::fs::write(inside.join("vol_8x8x8_uint8.raw"), vec![7u8; 512]).expect("write");
    std::fs::write(root.join("secret_8x8x8_uint8.raw"), vec![9u8; 512]).expect("write");
    #[cfg(unix)]
    {
        let link = inside.join("link_8x8x8_uint8.raw");
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink(root.join("secret_8x8x8_uint8.raw"), &link).expect("symlink");
    }
    (root, inside)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn traversal_out_of_the_data_dir_is_refused() {
    let (_root, inside) = data_dir();
    let s = start("phantom:sphere:16", Some(inside), Limits::default()).await;
    let ok = get(s.addr, "/api/info?volume=vol_8x8x8_uint8.raw").await;
    assert_eq!(ok.status, 200, "{}", ok.text());
    assert_eq!(ok.json()["dims"], json!([8, 8, 8]));
    let refused = [
        "../secret_8x8x8_uint8.raw",
        "%2e%2e%2fsecret_8x8x8_uint8.raw",
        "%2E%2E/secret_8x8x8_uint8.raw",
        "sub/..%2f..%2fsecret_8x8x8_uint8.raw",
        "sub%2F..%2F..%2Fsecret_8x8x8_uint8.raw",
        "..%5csecret_8x8x8_uint8.raw",
        "/etc/passwd",
        "%2Fetc%2Fpasswd",
        "%2e%2e%2f%2e%2e%2f%2e%2e%2fetc%2fpasswd",
        "link_8x8x8_uint8.raw",
        "%00",
    ];
    for name in refused {
        for path in
            [format!("/api/info?volume={name}"), format!("/api/preset?name=grey&volume={name}")]
        {
            let a = get(s.addr, &path).await;
            assert!(matches!(a.status, 403 | 404), "{path}: {} {}", a.status, a.text());
        }
    }
    let render = post(s.addr, "/api/render", &json!({"volume": "../secret_8x8x8_uint8.raw"})).await;
    assert_eq!(render.status, 403, "{}", render.text());
    assert_eq!(get(s.addr, "/api/info?volume=missing.raw").await.status, 404);
    for path in [
        "/../Cargo.toml",
        "/static/../../Cargo.toml",
        "/static/..%2f..%2fCargo.toml",
        "/static/%2e%2e%2f%2e%2e%2fCargo.toml",
        "/%2e%2e/%2e%2e/etc/passwd",
        "/static//etc/passwd",
    ] {
        let a = get(s.addr, path).await;
        assert!(matches!(a.status, 403 | 404), "{path}: {} {}", a.status, a.text());
    }
    let listed = get(s.addr, "/api/volumes").await.json();
    assert!(!listed.to_string().contains("secret"), "{listed}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_parameters_get_400_with_a_message() {
    let s = start("phantom:sphere:16", None, Limits::default()).await;
    let bad = [
        json!({"scene": {"size": "100000x100000"}}),
        json!({"scene": {"size": "4097x16"}}),
        json!({"scene": {"size": "0x16"}}),
        json!({"scene": {"size": "huge"}}),
        json!({"scene": {"step": 0}}),
        json!({"scene": {"mode": "nope"}}),
        json!({"scene": {"zoom": -1}}),
        json!({"scene": {"background": "mauve"}}),
        json!({"scene": {"mode": "mip", "shading": true}}),
        json!({"scene": {"stepp": 1}}),
        json!({"scene": {"tf": "/etc/passwd"}}),
        json!({"tf": {"color": [[0, 0, 0]], "opacity": [[0, 0]]}}),
        json!({"format": "gif"}),
        json!({"format": "jpeg", "quality": 0}),
        json!({"scene": {"pan": [1e9, 0]}}),
        json!({"scene": {"pan": [0, 0], "view": "x"}}),
        json!({"scene": {"mode": "iso"}}),
        json!({"scene": {"mode": "iso", "iso": ["1e9"]}}),
        json!({"scene": {"mode": "iso", "iso": ["0.5:#zz0000"]}}),
        json!({"scene": {"iso": ["0.5"]}}),
        json!({"scene": {"mode": "mip", "lmip-threshold": 0.5}}),
        json!({"scene": {"mode": "slice", "slice-normal": [0, 0, 0]}}),
        json!({"scene": {"mode": "slice", "shading": true}}),
        json!({"slice": {"normal": "z", "position": 0.5}}),
        json!({"scene": {"mode": "slice"}, "slice": {"normal": "w", "position": 0.5}}),
        json!({"scene": {"mode": "slice"}, "slice": {"normal": "z", "position": 2}}),
        json!({"scene": {"mode": "slice", "slice-origin": [0, 0, 0]}, "slice": {"normal": "z", "position": 0.5}}),
        json!({"scene": {"crop": [0, 99, 0, 1, 0, 1]}}),
        json!({"volume": "phantom:sphere:4096"}),
        json!({"scene": {"level": 1}}),
        json!({"scene": {"channel": 0}}),
        json!({"interacting": "yes"}),
        json!({"unknown": 1}),
    ];
    for body in bad {
        let a = post(s.addr, "/api/render", &body).await;
        assert_eq!(a.status, 400, "{body}: {}", a.text());
        assert!(a.json()["error"].as_str().is_some_and(|m| !m.is_empty()), "{body}: {}", a.text());
    }
    let malformed = request(s.addr, "POST", "/api/render", Some("{not json")).await;
    assert_eq!(malformed.status, 400, "{}", malformed.text());
    let huge = format!("{{\"volume\": \"{}\"}}", "x".repeat(2 << 20));
    assert_eq!(request(s.addr, "POST", "/api/render", Some(&huge)).await.status, 413);
    assert_eq!(get(s.addr, "/api/preset?name=nope").await.status, 400);
    assert_eq!(get(s.addr, "/api/info?bogus=1").await.status, 400);
    let tf =
        request(s.addr, "POST", "/api/tf", Some(r#"{"color": [[0,0,0,0]], "opacity": [[0, 2]]}"#))
            .await;
    assert_eq!(tf.status, 400, "{}", tf.text());
    let ok = post(s.addr, "/api/render", &json!({"scene": {"size": "32x24"}})).await;
    assert_eq!(ok.status, 200, "{}", ok.text());
    assert_eq!(ok.header("x-image-size"), Some("32x24"));
    let info = get(s.addr, "/api/info").await.json();
    let iso =
        info["mode_options"].as_array().and_then(|o| o.iter().find(|o| o["field"] == "iso-value"));
    let (lo, hi) =
        (iso.expect("an isovalue control")["min"].clone(), iso.expect("one")["max"].clone());
    assert!(info["world_bounds"]["lo"].is_array() && info["modes"].to_string().contains("slice"));
    for good in [
        json!({"scene": {"mode": "iso", "iso": [format!("{lo}"), format!("{hi}:#ff8000:0.5")], "shading": true}}),
        json!({"scene": {"mode": "lmip", "lmip-threshold": 0.3, "jitter": true}}),
        json!({"scene": {"mode": "slice"}}),
        json!({"scene": {"mode": "slice", "pan": [0.2, 0]}, "slice": {"normal": "view", "position": 0.3}}),
        json!({"scene": {"crop": [2, 10, 0, 15, 0, 15], "clip-plane": [[8, 8, 8, 1, 0, 0]]}}),
        json!({"scene": {"projection": "perspective", "pan": [-0.5, 0.5]}}),
    ] {
        let a = post(s.addr, "/api/render", &good).await;
        assert_eq!(a.status, 200, "{good}: {}", a.text());
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn fifty_concurrent_clients_get_a_frame_or_a_clean_503() {
    let limits = Limits { max_concurrent_renders: 1, max_queued_renders: 8, ..Limits::default() };
    let s = start("phantom:sphere:32", None, limits).await;
    let tasks: Vec<_> = (0..50)
        .map(|i| {
            let addr = s.addr;
            tokio::spawn(async move {
                let body = json!({"scene": {"size": "64x64", "azimuth": i}, "client": format!("c{i}"), "seq": 1});
                post(addr, "/api/render", &body).await
            })
        })
        .collect();
    let (mut frames, mut busy) = (0, 0);
    for t in tasks {
        let a = t.await.expect("task");
        match a.status {
            200 => {
                assert!(a.body.starts_with(b"\x89PNG"), "a PNG frame");
                frames += 1;
            }
            503 => {
                assert!(a.json()["error"].is_string(), "{}", a.text());
                busy += 1;
            }
            other => panic!("status {other}: {}", a.text()),
        }
    }
    println!("50 clients: {frames} frames, {busy} refused with 503");
    assert!(frames >= 9, "at least the running and queued ones render");
    assert_eq!(frames + busy, 50);
    let stats = get(s.addr, "/api/stats").await.json();
    assert_eq!(stats["refused"], json!(busy));
    assert_eq!(get(s.addr, "/api/info").await.status, 200, "still up");
    assert_eq!(post(s.addr, "/api/render", &json!({})).await.status, 200, "still renders");
}

async fn wait_for(addr: std::net::SocketAddr, key: &str, at_least: u64) {
    let deadline = Instant::now() + Duration::from_secs(30);
    while get(addr, "/api/stats").await.json()[key].as_u64().unwrap_or(0) < at_least {
        assert!(Instant::now() < deadline, "{key} never reached {at_least}");
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
}

/// A big frame is rendered once to time it, then again for a client that asks for a new
/// frame a fifth of the way in: the stale render must stop part-way (its time well under a
/// whole frame's) and soon after its flag was set (the cancel latency).
async fn stale_render_stops_part_way(projection: &str) {
    let limits = Limits { max_concurrent_renders: 1, ..Limits::default() };
    let s = start("phantom:shepp-logan:64", None, limits).await;
    let addr = s.addr;
    let scene = json!({"size": "1024x1024", "step": 0.25, "projection": projection});
    let whole = post(addr, "/api/render", &json!({"scene": scene, "format": "jpeg"})).await;
    assert_eq!(whole.status, 200, "{}", whole.text());
    let whole_ms: f64 = whole.header("x-render-ms").and_then(|v| v.parse().ok()).expect("a time");
    let big = json!({"scene": scene, "client": "c", "seq": 1});
    let stale = tokio::spawn(async move { post(addr, "/api/render", &big).await });
    wait_for(addr, "started", 2).await;
    tokio::time::sleep(Duration::from_secs_f64(whole_ms / 5e3)).await;
    let sent = Instant::now();
    let newer =
        post(addr, "/api/render", &json!({"scene": {"size": "64x64"}, "client": "c", "seq": 2}))
            .await;
    let newer_after = sent.elapsed();
    let stale = stale.await.expect("task");
    assert_eq!(newer.status, 200, "{}", newer.text());
    assert_eq!(stale.status, 409, "{}", stale.text());
    let stats = get(addr, "/api/stats").await.json();
    assert_eq!(stats["cancelled"], json!(1), "{stats}");
    let ms = |key: &str| stats[key].as_u64().unwrap_or(u64::MAX) as f64 / 1e3;
    let (ran, latency) = (ms("cancelled_us"), ms("cancel_latency_us_last"));
    println!(
        "{projection} 1024² frame: whole {whole_ms:.0} ms; stale one stopped after {ran:.0} ms \
         ({:.0}%), {latency:.1} ms after its flag was set; the newer 64² frame came {:?} \
         after it was asked for",
        100.0 * ran / whole_ms,
        newer_after
    );
    assert!(ran < 0.75 * whole_ms, "the stale frame ran {ran:.0} of {whole_ms:.0} ms");
    assert!(latency < 0.25 * whole_ms, "it stopped {latency:.1} ms after its flag was set");
}

// One test, so that the two timings do not share the cores with each other.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stale_renders_stop_part_way_orthographic_and_perspective() {
    stale_render_stops_part_way("orthographic").await;
    stale_render_stops_part_way("perspective").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stale_request_still_queued_is_dropped_before_it_starts() {
    let limits = Limits { max_concurrent_renders: 1, ..Limits::default() };
    let s = start("phantom:shepp-logan:64", None, limits).await;
    let addr = s.addr;
    let blocker = json!({"scene": {"size": "512x512"}, "client": "a", "seq": 1});
    let first = tokio::spawn(async move { post(addr, "/api/render", &blocker).await });
    wait_for(addr, "started", 1).await;
    let queued = json!({"scene": {"size": "64x64"}, "client": "b", "seq": 1});
    let old = tokio::spawn(async move { post(addr, "/api/render", &queued).await });
    wait_for(addr, "in_progress", 2).await;
    let new =
        post(addr, "/api/render", &json!({"scene": {"size": "64x64"}, "client": "b", "seq": 2}))
            .await;
    assert_eq!(new.status, 200, "{}", new.text());
    assert_eq!(old.await.expect("task").status, 409);
    assert_eq!(first.await.expect("task").status, 200);
    let stats = get(addr, "/api/stats").await.json();
    println!(
        "requested {} started {} dropped {}",
        stats["requested"], stats["started"], stats["dropped"]
    );
    assert_eq!(stats["dropped"], json!(1));
    assert_eq!(stats["requested"], json!(3));
    assert_eq!(stats["started"], json!(2), "the stale request never rendered");
}

/// A damaged DICOM (an RLE header naming 4·10⁹ segments, which dicom-rs would reserve as
/// 16 GiB) and a NRRD that declares more voxels than the viewer's limit each answer their
/// request with a 400 naming the cause; the server goes on serving everyone.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn damaged_and_oversized_volumes_answer_errors_and_the_server_goes_on() {
    let (_root, inside) = data_dir();
    let seed =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/seeds/dicom/rle.dcm");
    let mut dicom = std::fs::read(seed).expect("seed");
    let at = dicom.windows(8).position(|w| w == [1, 0, 0, 0, 64, 0, 0, 0]).expect("RLE header");
    dicom[at..at + 4].copy_from_slice(&0xF000_0000u32.to_le_bytes());
    std::fs::write(inside.join("damaged.dcm"), dicom).expect("write");
    std::fs::write(
        inside.join("huge.nrrd"),
        b"NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4096 4096 4096\nencoding: gzip\n\nnot gzip",
    )
    .expect("write");
    let limits = Limits { max_volume_bytes: 1 << 20, ..Limits::default() };
    let s = start("phantom:sphere:16", Some(inside), limits).await;
    for (name, cause) in [("damaged.dcm", "segments"), ("huge.nrrd", "over the limit")] {
        for _ in 0..2 {
            let a = get(s.addr, &format!("/api/info?volume={name}")).await;
            assert_eq!(a.status, 400, "{name}: {}", a.text());
            assert!(a.text().contains(cause), "{name}: {}", a.text());
            let body = json!({"volume": name, "scene": {"size": "32x32"}});
            let r = post(s.addr, "/api/render", &body).await;
            assert_eq!(r.status, 400, "{name}: {}", r.text());
        }
    }
    let ok = get(s.addr, "/api/info?volume=vol_8x8x8_uint8.raw").await;
    assert_eq!(ok.status, 200, "{}", ok.text());
    let frame = post(s.addr, "/api/render", &json!({"scene": {"size": "32x32"}})).await;
    assert_eq!(frame.status, 200, "{}", frame.text());
}

/// Precomputed normals take 2 bytes per voxel, kept with the volume: `precomputed` for more
/// than the server's voxel cap is a 400 that says so; `auto`'s budget is lowered to the cap
/// (so auto shades on the fly there, as a budget below the need does); within the cap it is
/// drawn.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn precomputed_gradients_are_capped_by_the_volume_limit() {
    // The phantom's normals take (24³ + 1) · 2 = 27650 bytes.
    let frame = |extra: Value| {
        let mut scene = json!({"size": "32x32", "shading": true, "preset": "grey"});
        scene.as_object_mut().unwrap().extend(extra.as_object().unwrap().clone());
        json!({ "scene": scene, "format": "png" })
    };
    let small =
        start("phantom:sphere:24", None, Limits { max_volume_bytes: 20_000, ..Limits::default() })
            .await;
    let r = post(small.addr, "/api/render", &frame(json!({"gradients": "precomputed"}))).await;
    assert_eq!(r.status, 400, "{}", r.text());
    assert!(r.text().contains("27650 bytes, over the server's limit"), "{}", r.text());
    let fly = post(small.addr, "/api/render", &frame(json!({}))).await;
    let auto = post(small.addr, "/api/render", &frame(json!({"gradients": "auto"}))).await;
    assert_eq!((fly.status, auto.status), (200, 200), "{}", auto.text());
    assert!(fly.body == auto.body, "auto over the cap shades on the fly");
    let big = start("phantom:sphere:24", None, Limits::default()).await;
    let pre = post(big.addr, "/api/render", &frame(json!({"gradients": "precomputed"}))).await;
    let auto = post(big.addr, "/api/render", &frame(json!({"gradients": "auto"}))).await;
    assert_eq!((pre.status, auto.status), (200, 200), "{}", pre.text());
    assert!(pre.body == auto.body, "auto within the cap is precomputed (orthographic)");
    assert!(pre.body != fly.body, "precomputed had no effect");
}
