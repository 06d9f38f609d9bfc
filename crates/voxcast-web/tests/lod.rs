//! Levels of detail in the viewer: an interacting frame draws a coarser level than a still
//! one at the same size, and says so; both show the volume in the same place, as bright; an
//! OME-Zarr store under the data dir is listed as one volume, opens with only its coarsest
//! level read, and a frame reads only the level it draws; a level over the memory limit is
//! never read.

mod common;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use common::{get, post, start, Answer};
use serde_json::{json, Value};
use voxcast::VoxelType;
use voxcast_io::zarr::{write_pyramid, PyramidOptions};
use voxcast_scene::Scene;
use voxcast_testkit::{decode_png, scratch};
use voxcast_web::Limits;

/// A frame's pixels as straight RGBA.
fn rgba(frame: &Answer) -> (Vec<u8>, usize, usize) {
    let (info, buf) = decode_png(&frame.body);
    assert_eq!(info.color_type.samples(), 4, "RGBA frames");
    (buf, info.width as usize, info.height as usize)
}

/// What a picture of the volume looks like from afar: the luminance-weighted centroid, the
/// bounding box of the pixels lit above `LIT`, and the mean luminance.
struct Footprint {
    centroid: [f64; 2],
    lo: [usize; 2],
    hi: [usize; 2],
    mean: f64,
}

const LIT: f64 = 8.0;

fn footprint((pixels, w, _h): &(Vec<u8>, usize, usize)) -> Footprint {
    let (mut sum, mut sx, mut sy) = (0.0, 0.0, 0.0);
    let (mut lo, mut hi) = ([usize::MAX; 2], [0; 2]);
    for (i, p) in pixels.chunks_exact(4).enumerate() {
        let (x, y) = (i % w, i / w);
        let l = 0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64;
        (sum, sx, sy) = (sum + l, sx + l * x as f64, sy + l * y as f64);
        if l > LIT {
            lo = [lo[0].min(x), lo[1].min(y)];
            hi = [hi[0].max(x), hi[1].max(y)];
        }
    }
    assert!(sum > 0.0, "the frame is black");
    let n = (pixels.len() / 4) as f64;
    Footprint { centroid: [sx / sum, sy / sum], lo, hi, mean: sum / n }
}

fn level_header(a: &Answer) -> String {
    a.header("x-voxcast-level").unwrap_or("none").to_string()
}

/// The request for one frame of the scene `scene` of the server's own volume.
fn frame(scene: &Value, interacting: bool) -> Value {
    json!({"scene": scene, "format": "png", "interacting": interacting})
}

/// The request for one frame of the scene `scene` of the data dir's store, with a TF in data
/// units (so it does not hang on the value range of any level).
fn store_frame(scene: &Value, interacting: bool) -> Value {
    let tf =
        json!({"color": [[0, 0.2, 0.4, 1], [255, 1, 0.9, 0.8]], "opacity": [[40, 0], [255, 0.4]]});
    json!({"volume": "ml.ome.zarr", "scene": scene, "tf": tf, "format": "png", "interacting": interacting})
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_interacting_frame_draws_a_coarser_level_in_the_same_place() {
    const INPUT: &str = "phantom:shepp-logan:128";
    let s = start(INPUT, None, Limits::default()).await;
    let info = get(s.addr, "/api/info").await.json();
    let dims: Vec<Value> =
        info["levels"].as_array().expect("levels").iter().map(|l| l["dims"].clone()).collect();
    assert_eq!(dims, [json!([128, 128, 128]), json!([64, 64, 64])], "{info}");
    assert_eq!(info["levels"][1]["state"], "loaded");
    assert_eq!(info["histogram_level"], 0);
    // Turned and panned: a camera framed on another level's grid would move the picture.
    let scene = json!({"size": "256x256", "azimuth": 30, "elevation": 20, "pan": [0.3, -0.2]});
    let fine = post(s.addr, "/api/render", &frame(&scene, false)).await;
    let coarse = post(s.addr, "/api/render", &frame(&scene, true)).await;
    assert_eq!((fine.status, coarse.status), (200, 200), "{} {}", fine.text(), coarse.text());
    assert_eq!(level_header(&fine), "0/2");
    assert_eq!(level_header(&coarse), "1/2", "the interacting frame is coarser");
    assert_eq!(fine.header("x-voxcast-level-dims"), Some("128x128x128"));
    assert_eq!(coarse.header("x-voxcast-level-dims"), Some("64x64x64"));
    assert!(
        fine.header("x-voxcast-loading").is_none() && coarse.header("x-voxcast-loading").is_none()
    );
    let ms =
        |a: &Answer| a.header("x-render-ms").and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);

    // The fine frame is the library's image of level 0 (the TF's pinned unit distance is
    // level 0's own voxel): what `voxcast render` draws.
    let volume = voxcast_io::open_volume(INPUT, &Default::default()).expect("volume");
    let resolved =
        Scene::from_json_str(&scene.to_string()).unwrap().resolve(&volume, None).unwrap();
    let (image, _) =
        voxcast::render(&volume, &resolved.camera, &resolved.transfer, &resolved.settings).unwrap();
    assert!(rgba(&fine).0 == image.to_rgba8(), "the fine frame is the library's image of level 0");

    let (a, b) = (footprint(&rgba(&fine)), footprint(&rgba(&coarse)));
    let moved =
        ((a.centroid[0] - b.centroid[0]).powi(2) + (a.centroid[1] - b.centroid[1]).powi(2)).sqrt();
    let edges =
        (0..2).map(|i| a.lo[i].abs_diff(b.lo[i]).max(a.hi[i].abs_diff(b.hi[i]))).max().unwrap_or(0);
    let brightness = b.mean / a.mean;
    // A ramp TF on the coarse level with its unit distance at level 0's voxel (what the
    // server pins) and at the level's own voxel (twice as long: half the opacity per world
    // length), against the fine frame.
    let (lo, hi) = (info["range"]["min"].as_f64().unwrap(), info["range"]["max"].as_f64().unwrap());
    let voxel = info["spacing"][0].as_f64().unwrap();
    let ramp =
        json!({"color": [[lo, 1, 1, 1]], "opacity": [[lo, 0], [hi, 0.2]], "unit_distance": voxel});
    let mut pinned = frame(&scene, true);
    pinned["tf"] = ramp;
    let mut own_unit = pinned.clone();
    own_unit["tf"]["unit_distance"] = json!(2.0 * voxel);
    let (own, pin) =
        (post(s.addr, "/api/render", &own_unit).await, post(s.addr, "/api/render", &pinned).await);
    let mut fine_ramp = pinned.clone();
    fine_ramp["interacting"] = json!(false);
    let fine_ramp = post(s.addr, "/api/render", &fine_ramp).await;
    let [own, pin, fine_ramp] = [&own, &pin, &fine_ramp].map(|f| footprint(&rgba(f)).mean);
    println!(
        "128³ at 256²: still frame level {} ({:.1} ms), interacting level {} ({:.1} ms); \
         centroids {:.2} px apart, lit boxes' edges within {edges} px, mean luminance {:.1} vs \
         {:.1} ({:.3}× with the grey preset); ramp TF: coarse/fine brightness {:.3} with the \
         unit pinned to level 0's voxel, {:.3} with the level's own",
        level_header(&fine),
        ms(&fine),
        level_header(&coarse),
        ms(&coarse),
        moved,
        a.mean,
        b.mean,
        brightness,
        pin / fine_ramp,
        own / fine_ramp,
    );
    assert!(moved <= 2.0, "the centroid moved {moved:.2} px between levels");
    assert!(edges <= 2, "the lit box moved {edges} px between levels");
    // The grey preset's opacity sits in narrow value bands, which block means blur away in
    // part: its coarse frame is darker for that reason, not for the opacity correction, so
    // only the smooth ramp's brightness is held to the fine frame's.
    let (pinned_ratio, own_ratio) = (pin / fine_ramp, own / fine_ramp);
    assert!((0.95..=1.05).contains(&pinned_ratio), "coarse/fine brightness {pinned_ratio:.3}");
    assert!(
        (pinned_ratio - 1.0).abs() < (own_ratio - 1.0).abs(),
        "pinning the unit keeps the brightness closer ({pinned_ratio:.3} vs {own_ratio:.3})"
    );
}

/// The bytes of the stored chunks of level `level` of the store at `store` (every file under
/// the level's folder but its metadata).
fn stored_bytes(store: &Path, level: usize) -> u64 {
    fn walk(dir: &Path) -> u64 {
        std::fs::read_dir(dir)
            .expect("a level folder")
            .flatten()
            .map(|e| {
                let path = e.path();
                if path.is_dir() {
                    walk(&path)
                } else if e.file_name() == "zarr.json" {
                    0
                } else {
                    e.metadata().map(|m| m.len()).unwrap_or(0)
                }
            })
            .sum()
    }
    walk(&store.join(level.to_string()))
}

/// A data dir holding a 3-level OME-Zarr store of a 64³ Marschner–Lobb (chunks of 16³:
/// 64³, 32³, 16³) and a raw file.
fn zarr_data_dir(name: &str) -> (PathBuf, PathBuf) {
    let dir = scratch(name);
    let volume = voxcast::phantom::Phantom::MarschnerLobb.generate(64, VoxelType::U8).unwrap();
    let store = dir.join("ml.ome.zarr");
    let options = PyramidOptions { chunk: 16, ..Default::default() };
    let written = write_pyramid(&volume, &store, "ml", &options, &|_, _| {}).expect("written");
    assert_eq!(written.levels.len(), 3);
    std::fs::write(dir.join("vol_8x8x8_uint8.raw"), vec![7u8; 512]).expect("write");
    (dir, store)
}

/// Asks for `request` until the frame draws level `want` (the level being read meanwhile).
async fn frame_at_level(
    addr: std::net::SocketAddr,
    request: &Value,
    want: &str,
) -> (Answer, usize) {
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut asked = 0;
    loop {
        let a = post(addr, "/api/render", request).await;
        asked += 1;
        assert_eq!(a.status, 200, "{}", a.text());
        if level_header(&a) == want {
            return (a, asked);
        }
        assert!(
            a.header("x-voxcast-loading").is_some(),
            "level {} and nothing loading",
            level_header(&a)
        );
        assert!(Instant::now() < deadline, "level {want} never came");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

fn states(info: &Value) -> Vec<String> {
    info["levels"]
        .as_array()
        .expect("levels")
        .iter()
        .map(|l| l["state"].as_str().unwrap_or("").to_string())
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_zarr_store_opens_at_its_coarsest_level_and_a_frame_reads_only_the_level_drawn() {
    let (dir, store) = zarr_data_dir("web-lod-zarr");
    let s = start("phantom:sphere:16", Some(dir.clone()), Limits::default()).await;
    let listed = get(s.addr, "/api/volumes").await.json();
    assert_eq!(
        listed["entries"],
        json!(["ml.ome.zarr", "vol_8x8x8_uint8.raw"]),
        "one entry per store"
    );

    let info = get(s.addr, "/api/info?volume=ml.ome.zarr").await.json();
    assert_eq!(info["dims"], json!([64, 64, 64]), "{info}");
    assert_eq!(states(&info), ["not loaded", "not loaded", "loaded"]);
    assert_eq!(info["histogram_level"], 2);
    let stored: Vec<u64> = (0..3).map(|l| stored_bytes(&store, l)).collect();
    assert_eq!(info["bytes_read"], json!(stored[2]), "opening reads the coarsest level only");

    // A still frame wants level 0: drawn at level 2 while level 0 is read, then at 0.
    let scene = json!({"size": "256x256", "azimuth": 20, "elevation": 10});
    let still = store_frame(&scene, false);
    let first = post(s.addr, "/api/render", &still).await;
    assert_eq!(level_header(&first), "2/3", "the first frame draws what is in memory");
    assert_eq!(first.header("x-voxcast-loading"), Some("0"));
    let (fine, asked) = frame_at_level(s.addr, &still, "0/3").await;
    assert_eq!(fine.header("x-voxcast-level-dims"), Some("64x64x64"));
    let info = get(s.addr, "/api/info?volume=ml.ome.zarr").await.json();
    assert_eq!(states(&info), ["loaded", "not loaded", "loaded"]);
    let read = info["bytes_read"].as_u64().expect("bytes read");
    println!(
        "store of 64³/32³/16³ (stored {stored:?} bytes): read {read} bytes after the still \
         frame (level 0 drawn after {asked} more requests)"
    );
    assert_eq!(read, stored[2] + stored[0], "the still frame read level 0 and nothing else");

    // An interacting frame wants level 1: drawn at 2 (as near, and coarser) until it is read.
    let (coarse, _) = frame_at_level(s.addr, &store_frame(&scene, true), "1/3").await;
    assert_eq!(coarse.header("x-voxcast-level-dims"), Some("32x32x32"));
    let info = get(s.addr, "/api/info?volume=ml.ome.zarr").await.json();
    assert_eq!(info["bytes_read"], json!(stored.iter().sum::<u64>()));

    // The level-0 frame is the library's image of the store's level 0.
    let pyramid = voxcast_io::zarr::Pyramid::open(&store).unwrap();
    let level0 = pyramid.select(0, None, None).unwrap().read_all(&Default::default()).unwrap();
    let tf = still["tf"].to_string();
    let scene = Scene::from_json_str(&scene.to_string()).unwrap();
    let resolved = scene.resolve(&level0, Some(&tf)).unwrap();
    let (image, _) =
        voxcast::render(&level0, &resolved.camera, &resolved.transfer, &resolved.settings).unwrap();
    assert!(rgba(&fine).0 == image.to_rgba8(), "the level-0 frame is the library's image");
    // The page's controls span the coarsest level's values, inside level 0's.
    let (served, range) = (&info["range"], level0.value_range());
    assert!(served["min"].as_f64().unwrap() >= range.min, "{served}");
    assert!(served["max"].as_f64().unwrap() <= range.max, "{served}");
    std::fs::remove_dir_all(&dir).ok();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_level_over_the_memory_limit_is_never_read() {
    let (dir, store) = zarr_data_dir("web-lod-limit");
    // Level 0 takes 64³ = 262144 bytes, level 1 32768.
    let limits = Limits { max_volume_bytes: 100_000, ..Limits::default() };
    let s = start("phantom:sphere:16", Some(dir.clone()), limits).await;
    let info = get(s.addr, "/api/info?volume=ml.ome.zarr").await.json();
    assert_eq!(states(&info), ["over the limit", "not loaded", "loaded"], "{info}");
    assert_eq!(info["finest_level"], 1);
    assert_eq!(info["max_level_bytes"], 100_000);
    let scene = json!({"size": "256x256"});
    let request = json!({"volume": "ml.ome.zarr", "scene": scene, "format": "png"});
    let first = post(s.addr, "/api/render", &request).await;
    assert_eq!(first.header("x-voxcast-level-wanted"), Some("1"), "the finest loadable level");
    let (fine, _) = frame_at_level(s.addr, &request, "1/3").await;
    assert_eq!(fine.header("x-voxcast-level-dims"), Some("32x32x32"));
    let info = get(s.addr, "/api/info?volume=ml.ome.zarr").await.json();
    assert_eq!(states(&info), ["over the limit", "loaded", "loaded"]);
    let read = info["bytes_read"].as_u64().unwrap();
    println!("limit 100000 bytes: level 0 over it, still frames draw level 1; read {read} bytes");
    assert_eq!(read, stored_bytes(&store, 1) + stored_bytes(&store, 2), "level 0 never read");
    std::fs::remove_dir_all(&dir).ok();
}
