//! The page in headless Chromium (Debian's `chromium`, driven by playwright-core from npm
//! through `tests/browser/viewer.mjs`), on the README's volume: the first frame appears, a
//! drag changes it (and reduced frames keep coming meanwhile, at a coarser level of detail,
//! which the status line shows; the release shows level 0), moving a TF point changes it,
//! shift-drag pans, MIP changes it, iso shows a surface that the isovalue slider moves, a
//! slice renders (along z and along the view); the saved TF and the exported scenes (a
//! panned dvr view and a view-aligned slice) render with `voxcast::render` to the pixels
//! the page showed; an OME-Zarr store opens at its coarsest level and refines by itself to
//! the finest level under the memory limit, which the page names; screenshots land in the
//! test's output folder. Without a browser the test says so and passes, except under `CI=true`, where it
//! fails. `VOXCAST_UPDATE_SCREENSHOT=1` also copies the screenshot to docs/images/viewer.png.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use voxcast_scene::Scene;
use voxcast_web::Limits;

/// The volume the README's command opens (and its screenshot shows).
const INPUT: &str = "phantom:marschner-lobb:256:u8";

fn missing_tools(manifest: &Path, chromium: &Path) -> Option<String> {
    if !chromium.exists() {
        return Some(format!("no browser at {} (apt-get install chromium)", chromium.display()));
    }
    if Command::new("node").arg("--version").output().is_err() {
        return Some("no node on PATH".into());
    }
    if !manifest.join("node_modules/playwright-core").exists() {
        return Some("no playwright-core (npm ci in crates/voxcast-web)".into());
    }
    None
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_viewer_works_in_headless_chromium() {
    let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let chromium = PathBuf::from(
        std::env::var("VOXCAST_CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into()),
    );
    if let Some(why) = missing_tools(&manifest, &chromium) {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "browser tests cannot run in CI: {why}"
        );
        eprintln!("notice: skipping the browser tests: {why}");
        return;
    }
    let server = common::start(INPUT, None, Limits::default()).await;
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("viewer-browser");
    let _ = std::fs::remove_dir_all(&out);
    std::fs::create_dir_all(&out).expect("output folder");
    // A data dir with a 3-level store (64³ = 256 KiB, 32³, 16³) and a limit that leaves
    // level 0 out.
    let data = out.join("data");
    let volume = voxcast::phantom::Phantom::MarschnerLobb
        .generate(64, voxcast::VoxelType::U8)
        .expect("phantom");
    let options = voxcast_io::zarr::PyramidOptions { chunk: 16, ..Default::default() };
    voxcast_io::zarr::write_pyramid(&volume, &data.join("ml.ome.zarr"), "ml", &options, &|_, _| {})
        .expect("store");
    let limits = Limits { max_volume_bytes: 100_000, ..Limits::default() };
    let store_server = common::start("phantom:sphere:16", Some(data), limits).await;
    let script = manifest.join("tests/browser/viewer.mjs");
    let url = format!("http://{}/", server.addr);
    let store_url = format!("http://{}/", store_server.addr);
    let args = [
        script.into_os_string(),
        url.into(),
        out.clone().into(),
        chromium.into(),
        store_url.into(),
    ];
    let run = tokio::task::spawn_blocking(move || Command::new("node").args(args).output())
        .await
        .expect("joins")
        .expect("node runs");
    println!("{}", String::from_utf8_lossy(&run.stdout));
    assert!(
        run.status.success(),
        "browser checks failed: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    println!("screenshots and downloads in {}", out.display());
    the_saved_files_render_as_the_page_showed(&out);
    if std::env::var("VOXCAST_UPDATE_SCREENSHOT").as_deref() == Ok("1") {
        let docs = manifest.join("../../docs/images/viewer.png");
        std::fs::copy(out.join("viewer.png"), docs).expect("copy screenshot");
    }
}

/// The saved TF equals the exported scene's TF, and `voxcast::render` of each exported
/// scene gives the canvas's pixels.
fn the_saved_files_render_as_the_page_showed(out: &Path) {
    let read = |name: &str| std::fs::read_to_string(out.join(name)).expect(name);
    let (saved, exported) = (read("saved-tf.json"), read("voxcast-scene.tf.json"));
    assert_eq!(saved, exported, "the saved TF is the scene's TF");
    let volume = voxcast_io::open_volume(INPUT, &Default::default()).expect("volume");
    // The page names every scene's TF file voxcast-scene.tf.json; the test saved them apart.
    for (scene, canvas) in [("voxcast-scene", "canvas.rgba"), ("slice-scene", "slice-canvas.rgba")]
    {
        let (scene_file, tf_file) = (format!("{scene}.json"), format!("{scene}.tf.json"));
        let scene = Scene::from_json_str(&read(&scene_file)).expect("scene JSON");
        assert_eq!(scene.input.as_deref(), Some(INPUT));
        assert_eq!(scene.tf.as_deref(), Some(Path::new("voxcast-scene.tf.json")));
        let frame = scene.resolve(&volume, Some(&read(&tf_file))).expect("the scene resolves");
        let (settings, camera, tf) = (frame.settings, frame.camera, frame.transfer);
        let (w, h) = (camera.width(), camera.height());
        let (image, _) = voxcast::render(&volume, &camera, &tf, &settings).expect("renders");
        let expected = image.to_rgba8();
        let canvas = std::fs::read(out.join(canvas)).expect("canvas pixels");
        assert_eq!(canvas.len(), expected.len(), "{scene_file}: canvas is the full frame");
        let differing =
            canvas.chunks(4).zip(expected.chunks(4)).filter(|(a, b)| a[..3] != b[..3]).count();
        let worst = canvas.iter().zip(&expected).map(|(a, b)| a.abs_diff(*b)).max().unwrap_or(0);
        println!(
            "{scene_file} ({:?}, pan {:?}) vs canvas: {differing} of {} pixels differ, by at most {worst}",
            scene.mode,
            scene.pan,
            w * h
        );
        assert!(
            worst <= 1 && differing * 1000 <= w * h,
            "{scene_file}: {differing} pixels differ, by up to {worst}"
        );
    }
}
