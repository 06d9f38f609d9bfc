//! `voxcast serve`'s scene export is what `voxcast render --scene-file` reads: the viewer's
//! frame and the CLI's image of the exported scene are the same pixels, bit for bit, for
//! every mode, panned views, perspective, and the page's slice placement.

use serde_json::{json, Value};
use std::path::Path;
use std::process::Command;

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use voxcast_testkit::{decode_png, scratch};
use voxcast_web::{Server, ServerConfig};

/// POSTs JSON on a fresh connection; returns the status and the body.
async fn post(addr: std::net::SocketAddr, path: &str, body: &Value) -> (u16, Vec<u8>) {
    let mut s = tokio::net::TcpStream::connect(addr).await.expect("connects");
    let body = body.to_string();
    let head = format!(
        "POST {path} HTTP/1.1\r\nHost: x\r\nConnection: close\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n",
        body.len()
    );
    s.write_all(head.as_bytes()).await.expect("writes");
    s.write_all(body.as_bytes()).await.expect("writes");
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).await.expect("reads");
    let split = raw.windows(4).position(|w| w == b"\r\n\r\n").expect("headers");
    let status = String::from_utf8_lossy(&raw[9..12]).parse().expect("status");
    (status, raw[split + 4..].to_vec())
}

fn rgb(png_bytes: &[u8]) -> (Vec<u8>, u32, u32) {
    let (info, buf) = decode_png(png_bytes);
    let channels = info.color_type.samples();
    let rgb = buf.chunks(channels).flat_map(|p| p[..3].to_vec()).collect();
    (rgb, info.width, info.height)
}

fn cli_render(dir: &Path, scene: &Value, tf: &str) -> Vec<u8> {
    std::fs::write(dir.join("voxcast-scene.json"), scene.to_string()).expect("write");
    std::fs::write(dir.join("voxcast-scene.tf.json"), tf).expect("write");
    let out = Command::new(env!("CARGO_BIN_EXE_voxcast"))
        .current_dir(dir)
        .args(["render", "--scene-file", "voxcast-scene.json", "-o", "cli.png"])
        .output()
        .expect("runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    std::fs::read(dir.join("cli.png")).expect("read")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_exported_scene_renders_in_the_cli_as_in_the_viewer() {
    const INPUT: &str = "phantom:marschner-lobb:48";
    let config = ServerConfig { port: 0, input: Some(INPUT.into()), ..ServerConfig::default() };
    let server = Server::bind(config).await.expect("server");
    let addr = server.local_addr().expect("addr");
    tokio::spawn(server.run());
    let dir = scratch("serve-scene");
    let range = voxcast_io::open_volume(INPUT, &Default::default()).expect("volume").value_range();
    let at = |f: f64| range.min + f * (range.max - range.min);
    let tf = json!({"color": [[0, 0.1, 0.2, 0.9], [0.5, 1, 0.6, 0.2], [1, 1, 1, 1]],
                    "opacity": [[0, 0], [0.4, 0.02], [0.8, 0.3]]});
    let base = json!({"size": "96x80", "azimuth": 30, "elevation": 20, "step": 0.7,
                      "background": "#203040"});
    let with = |extra: Value| {
        let mut scene = base.clone();
        for (k, v) in extra.as_object().expect("an object") {
            scene[k] = v.clone();
        }
        scene
    };
    let iso = [format!("{}:#ff8040:0.6", at(0.3)), format!("{}", at(0.6))];
    let cases = [
        ("dvr shaded", with(json!({"shading": true})), None),
        ("dvr panned", with(json!({"size": "320x320", "shading": true, "pan": [0.3, -0.2]})), None),
        ("mip", with(json!({"mode": "mip"})), None),
        (
            "dvr perspective panned, jittered",
            with(json!({"projection": "perspective", "pan": [-0.2, 0.1], "jitter": true})),
            None,
        ),
        ("lmip", with(json!({"mode": "lmip", "lmip-threshold": at(0.4)})), None),
        ("iso", with(json!({"mode": "iso", "iso": iso, "shading": true, "pan": [0.1, 0.1]})), None),
        ("slice through the centre", with(json!({"mode": "slice"})), None),
        (
            "slice along the view, panned",
            with(json!({"mode": "slice", "azimuth": 40, "pan": [0.05, -0.1]})),
            Some(json!({"normal": "view", "position": 0.35})),
        ),
        (
            "dvr cropped and clipped",
            with(json!({"crop": [4, 40, 0, 47, 2, 30], "clip-plane": [[20, 20, 20, 1, 1, 0]]})),
            None,
        ),
    ];
    for (name, scene, slice) in cases {
        let mut request = json!({"scene": scene, "tf": tf, "format": "png"});
        if let Some(slice) = slice {
            request["slice"] = slice;
        }
        let (status, exported) = post(addr, "/api/scene", &request).await;
        assert_eq!(status, 200, "{name}: {}", String::from_utf8_lossy(&exported));
        let exported: Value = serde_json::from_slice(&exported).expect("JSON");
        let (status, frame) = post(addr, "/api/render", &request).await;
        assert_eq!(status, 200, "{name}: {}", String::from_utf8_lossy(&frame));
        let cli = cli_render(&dir, &exported["scene"], exported["tf"].as_str().expect("tf text"));
        let (a, w, h) = rgb(&frame);
        let (b, cw, ch) = rgb(&cli);
        assert_eq!((w, h), (cw, ch), "{name}");
        let differing = a.chunks(3).zip(b.chunks(3)).filter(|(p, q)| p != q).count();
        let covered = a.chunks(3).filter(|p| *p != [0x20, 0x30, 0x40]).count();
        println!(
            "{name} ({w}x{h}, {covered} pixels off the background): {differing} differ; scene {}",
            exported["scene"]
        );
        assert!(covered * 20 > (w * h) as usize, "{name}: the frame shows something");
        assert_eq!(differing, 0, "{name}: the viewer's frame must be bitwise the CLI's image");
    }
}

/// The viewer's export and `voxcast render --save-scene` write the same type, the one scene
/// model: the CLI, reading the viewer's export, saves back exactly that scene, and both files
/// render the viewer's pixels.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_viewer_export_and_save_scene_are_one_scene() {
    const INPUT: &str = "phantom:hydrogen:40";
    let config = ServerConfig { port: 0, input: Some(INPUT.into()), ..ServerConfig::default() };
    let server = Server::bind(config).await.expect("server");
    let addr = server.local_addr().expect("addr");
    tokio::spawn(server.run());
    let dir = scratch("serve-save");
    let tf = json!({"color": [[0, 0.2, 0.3, 0.9], [1, 1, 0.9, 0.6]],
                    "opacity": [[0, 0], [0.3, 0.05], [1, 0.4]]});
    for scene in [
        json!({"size": "64x48", "azimuth": 25, "elevation": -10, "shading": true, "jitter": true}),
        json!({"mode": "lmip", "lmip-threshold": 0.01, "view": "-y", "background": "#102030"}),
        json!({"mode": "slice", "slice-normal": [1, 1, 0], "projection": "perspective"}),
    ] {
        let request = json!({"scene": scene, "tf": tf, "format": "png"});
        let (status, body) = post(addr, "/api/scene", &request).await;
        assert_eq!(status, 200, "{}", String::from_utf8_lossy(&body));
        let exported: Value = serde_json::from_slice(&body).expect("JSON");
        let (_, frame) = post(addr, "/api/render", &request).await;
        std::fs::write(dir.join("voxcast-scene.json"), exported["scene"].to_string()).expect("w");
        std::fs::write(dir.join("voxcast-scene.tf.json"), exported["tf"].as_str().expect("tf"))
            .expect("write");
        let run = |args: &[&str]| {
            let out = Command::new(env!("CARGO_BIN_EXE_voxcast"))
                .current_dir(&dir)
                .args(args)
                .output()
                .expect("runs");
            assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        };
        run(&["render", "--scene-file", "voxcast-scene.json", "--save-scene", "saved.json"]);
        run(&["render", "--scene-file", "saved.json", "-o", "again.png"]);
        let read = |name: &str| {
            let text = std::fs::read_to_string(dir.join(name)).expect("read");
            voxcast_scene::Scene::from_json_str(&text).expect("a scene")
        };
        let (viewer, saved) = (read("voxcast-scene.json"), read("saved.json"));
        assert_eq!(viewer, saved, "{scene}: the CLI saves back the viewer's scene");
        assert_eq!(viewer.version, Some(voxcast_scene::SCENE_VERSION));
        let (a, w, h) = rgb(&frame);
        let (b, cw, ch) = rgb(&std::fs::read(dir.join("again.png")).expect("png"));
        assert_eq!((w, h), (cw, ch), "{scene}");
        assert!(a == b, "{scene}: the saved scene renders the viewer's pixels");
    }
}
