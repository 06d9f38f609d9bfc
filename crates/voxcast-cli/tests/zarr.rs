//! OME-Zarr through the CLI: a level renders as the volume it holds, `--level auto` reads
//! fewer bytes at small image sizes, a missing chunk reads as the fill value, and damaged
//! stores are one line with exit code 2. (Interchange with zarr-python and ome-zarr-py:
//! scripts/zarr-interop/.)

mod common;
use common::{ok, refused, voxcast};
use voxcast_testkit::{read_png, scratch};

/// Writes a pyramid of `input` at `dir/name` with 16-voxel chunks.
fn pyramid(dir: &std::path::Path, input: &str, name: &str, extra: &[&str]) -> String {
    let out = dir.join(name).to_str().unwrap().to_owned();
    let mut args = vec!["convert", input, &out, "--chunk", "16"];
    args.extend_from_slice(extra);
    ok(&voxcast(&args));
    out
}

/// The 16-bit samples of a PNG.
fn samples(path: &std::path::Path) -> Vec<u16> {
    let (_, bytes) = read_png(path);
    bytes.chunks_exact(2).map(|b| u16::from_be_bytes([b[0], b[1]])).collect()
}

/// The bytes read, from render's report line.
fn bytes_read(stderr: &[u8]) -> u64 {
    let text = String::from_utf8_lossy(stderr);
    let at = text.find("read ").unwrap_or_else(|| panic!("no report in {text}"));
    text[at + 5..].split_whitespace().next().unwrap().parse().unwrap()
}

#[test]
fn a_level_renders_as_the_volume_it_holds() {
    let dir = scratch("zarr-levels");
    let p = pyramid(&dir, "phantom:shepp-logan:64:u16", "p.ome.zarr", &["--levels", "3"]);
    for level in ["0", "1", "2"] {
        let held = dir.join(format!("l{level}.nrrd"));
        ok(&voxcast(&["convert", &p, held.to_str().unwrap(), "--level", level]));
        let a = dir.join(format!("a{level}.png"));
        let b = dir.join(format!("b{level}.png"));
        let common = ["--size", "80x64", "--depth", "16", "--azimuth", "30", "--elevation", "20"];
        let mut args = vec!["render", &p, "--level", level, "-o", a.to_str().unwrap()];
        args.extend_from_slice(&common);
        ok(&voxcast(&args));
        let mut args = vec!["render", held.to_str().unwrap(), "-o", b.to_str().unwrap()];
        args.extend_from_slice(&common);
        ok(&voxcast(&args));
        let (sa, sb) = (samples(&a), samples(&b));
        let worst = sa.iter().zip(&sb).map(|(x, y)| x.abs_diff(*y)).max().unwrap();
        let lit = sa.iter().filter(|&&v| v > 1000).count();
        println!("level {level}: largest difference {worst}/65535, {lit} lit samples");
        assert!(worst <= 2, "level {level}: {worst}/65535");
        assert!(lit > sa.len() / 20, "level {level}: the picture is nearly empty");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn auto_reads_at_least_four_times_fewer_bytes_at_a_small_size() {
    let dir = scratch("zarr-auto");
    let p = pyramid(&dir, "phantom:marschner-lobb:128:u8", "m.ome.zarr", &[]);
    let run = |level: &str| {
        let out_png = dir.join(format!("{level}.png"));
        let out = voxcast(&[
            "render",
            &p,
            "--level",
            level,
            "--size",
            "48x48",
            // One transfer function for every level (`auto` is each level's own histogram's).
            "--preset",
            "grey",
            "-o",
            out_png.to_str().unwrap(),
        ]);
        ok(&out);
        (bytes_read(&out.stderr), String::from_utf8_lossy(&out.stderr).into_owned())
    };
    let (fine, a) = run("0");
    let (auto, b) = run("auto");
    println!("48x48: level 0 read {fine} bytes ({}); auto read {auto} ({})", a.trim(), b.trim());
    assert!(auto * 4 <= fine, "auto read {auto} bytes, level 0 {fine}");
    // Auto keeps level 0's brightness (the unit distance pinned to its voxel); the level it
    // chose, named explicitly, renders as the volume it holds: more transparent.
    let level = b.split("level ").nth(1).unwrap().split(' ').next().unwrap().to_owned();
    let explicit = dir.join("explicit.png");
    ok(&voxcast(&[
        "render",
        &p,
        "--level",
        &level,
        "--size",
        "48x48",
        "--preset",
        "grey",
        "-o",
        explicit.to_str().unwrap(),
    ]));
    let brightness = |name: &std::path::Path| {
        let (_, px) = read_png(name);
        px.chunks_exact(4).map(|c| c[..3].iter().map(|&v| f64::from(v)).sum::<f64>()).sum::<f64>()
    };
    let (fine, auto, named) =
        (brightness(&dir.join("0.png")), brightness(&dir.join("auto.png")), brightness(&explicit));
    println!(
        "brightness at level {level} / level 0: auto {:.3}, --level {level} {:.3}",
        auto / fine,
        named / fine
    );
    assert!((auto / fine - 1.0).abs() < 0.1, "auto: {:.3} of level 0's brightness", auto / fine);
    assert!(named < auto, "the explicit level should be the volume it holds, more transparent");
    // info describes the level auto picks for the same size.
    let info = voxcast(&["info", &p, "--level", "auto", "--size", "48x48", "--json"]);
    ok(&info);
    let info: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    let dims = info["zarr"]["levels"][level.parse::<usize>().unwrap()]["dims"].clone();
    assert_eq!(info["dims"], dims, "info --level auto describes level {level}");
    // At a large size auto draws level 0.
    let big = dir.join("big.png");
    let out = voxcast(&[
        "render",
        &p,
        "--level",
        "auto",
        "--size",
        "512x512",
        "-o",
        big.to_str().unwrap(),
    ]);
    ok(&out);
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("level 0 of"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_missing_chunk_is_the_fill_value_and_damage_is_refused() {
    let dir = scratch("zarr-damage");
    let p =
        pyramid(&dir, "phantom:sphere:32:u8", "s.ome.zarr", &["--levels", "2", "--codec", "zstd"]);
    let whole = dir.join("whole.raw");
    ok(&voxcast(&["convert", &p, whole.to_str().unwrap()]));
    let before = std::fs::read(&whole).unwrap();
    // The chunk at the centre (16..32 along each axis) holds part of the sphere.
    let chunk = std::path::Path::new(&p).join("0/c/1/1/1");
    let stored = std::fs::read(&chunk).unwrap();
    std::fs::remove_file(&chunk).unwrap();
    let gone = dir.join("gone.raw");
    ok(&voxcast(&["convert", &p, gone.to_str().unwrap()]));
    let after = std::fs::read(&gone).unwrap();
    let mut changed = 0;
    for (i, (a, b)) in before.iter().zip(&after).enumerate() {
        let (x, y, z) = (i % 32, i / 32 % 32, i / 1024);
        if x >= 16 && y >= 16 && z >= 16 {
            assert_eq!(*b, 0, "voxel {x},{y},{z} of the missing chunk is not the fill value");
            changed += usize::from(a != b);
        } else {
            assert_eq!(a, b, "voxel {x},{y},{z} outside the missing chunk changed");
        }
    }
    assert!(changed > 0, "the removed chunk held only zeros: the test proves nothing");
    // A damaged chunk: its bytes reversed, then cut short, then a zstd frame claiming 2^40 bytes.
    let out = dir.join("out.raw");
    let out = out.to_str().unwrap();
    let mut reversed = stored.clone();
    reversed.reverse();
    let mut claim = stored.clone();
    claim[4] = 0xE0; // single segment, an 8-byte content size
    claim.splice(5..5, (1u64 << 40).to_le_bytes());
    for bytes in [reversed, stored[..stored.len() / 2].to_vec(), claim] {
        std::fs::write(&chunk, bytes).unwrap();
        refused(&["convert", &p, out], "level 0");
        assert!(!std::path::Path::new(out).exists(), "a refused convert left its output");
    }
    std::fs::write(&chunk, &stored).unwrap();
    // Metadata that disagrees with the arrays: a scale of two values for three axes, and a
    // level with a different number of axes.
    let meta = std::path::Path::new(&p).join("zarr.json");
    let text = std::fs::read_to_string(&meta).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut short = v.clone();
    short["attributes"]["ome"]["multiscales"][0]["datasets"][1]["coordinateTransformations"][0]
        ["scale"] = serde_json::json!([2.0, 2.0]);
    std::fs::write(&meta, short.to_string()).unwrap();
    refused(&["info", &p], "scale");
    let mut four = v.clone();
    let axes = &mut four["attributes"]["ome"]["multiscales"][0]["axes"];
    axes.as_array_mut().unwrap().insert(0, serde_json::json!({"name": "c", "type": "channel"}));
    for ds in four["attributes"]["ome"]["multiscales"][0]["datasets"].as_array_mut().unwrap() {
        for t in ds["coordinateTransformations"].as_array_mut().unwrap() {
            for key in ["scale", "translation"] {
                if let Some(list) = t[key].as_array_mut() {
                    list.insert(0, serde_json::json!(if key == "scale" { 1.0 } else { 0.0 }));
                }
            }
        }
    }
    std::fs::write(&meta, four.to_string()).unwrap();
    refused(&["info", &p], "axes");
    std::fs::write(&meta, text).unwrap();
    refused(&["render", &p, "--level", "7", "-o", out], "level 7 does not exist");
    refused(&["render", &p, "--channel", "1", "-o", out], "channel 1 does not exist");
    std::fs::remove_dir_all(&dir).unwrap();
}
