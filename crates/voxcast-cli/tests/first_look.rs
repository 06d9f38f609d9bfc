//! Issue 22, "the first look": presets that fit the data (a warning for Hounsfield-unit
//! presets on data that cannot be HU, and `NAME:relative`), and progress that stays off
//! stderr when it is not a terminal.

mod common;
use common::{ok, refused, voxcast};
use voxcast_testkit::{read_png, scratch};

/// The alpha channel, 0…1, of an RGBA8 PNG.
fn alphas(path: &std::path::Path) -> Vec<f64> {
    let (info, pixels) = read_png(path);
    assert_eq!(info.color_type, png::ColorType::Rgba);
    pixels.chunks(4).map(|p| f64::from(p[3]) / 255.0).collect()
}

#[test]
fn a_hu_preset_on_data_that_cannot_be_hu_warns_once_and_renders() {
    let dir = scratch("preset-warning");
    let out = dir.join("skin.png");
    let o = out.to_str().unwrap();
    let phantom = "phantom:shepp-logan:32";
    for command in ["render", "bench"] {
        let mut args = vec![command, phantom, "--preset", "ct-skin", "--size", "16x16"];
        if command == "render" {
            args.extend(["-o", o]);
        } else {
            args.extend(["--frames", "1"]);
        }
        let run = voxcast(&args);
        ok(&run);
        let err = String::from_utf8_lossy(&run.stderr);
        let lines: Vec<&str> = err.lines().collect();
        assert_eq!(lines.len(), 1, "{command}: {err}");
        assert!(
            lines[0].starts_with(
                "warning: --preset ct-skin is in Hounsfield units, but the data range is 0..1: "
            ),
            "{command}: {err}"
        );
        assert!(lines[0].contains("(use --preset ct-skin:relative"), "{command}: {err}");
    }
    assert!(out.exists(), "the render still happens");
    for preset in ["mri", "ct-skin:relative", "grey"] {
        let run = voxcast(&["render", phantom, "--preset", preset, "--size", "16x16", "-o", o]);
        ok(&run);
        assert_eq!(String::from_utf8_lossy(&run.stderr), "", "{preset}");
    }
    let cmp = dir.join("cmp.png");
    let run = voxcast(&[
        "compare",
        phantom,
        "--preset",
        "ct-bone",
        "-o",
        cmp.to_str().unwrap(),
        "--size",
        "16x16",
    ]);
    ok(&run);
    assert!(String::from_utf8_lossy(&run.stderr).contains("warning: --preset ct-bone is in"));
}

#[test]
fn relative_ct_skin_on_a_phantom_is_not_an_opaque_box() {
    let dir = scratch("preset-relative");
    let render = |preset: &str| {
        let out = dir.join(format!("{}.png", preset.replace(':', "-")));
        ok(&voxcast(&[
            "render",
            "phantom:shepp-logan:48",
            "--preset",
            preset,
            "--size",
            "64x64",
            "--background",
            "transparent",
            "-o",
            out.to_str().unwrap(),
        ]));
        alphas(&out)
    };
    let mean = |a: &[f64]| a.iter().sum::<f64>() / a.len() as f64;
    let relative = render("ct-skin:relative");
    let absolute = render("ct-skin");
    // In HU, 0…1 is all soft tissue: every ray through the box is opaque. Relative, only
    // the skull (1.0, above the rise at ≈ 47 % of the range) shows, over a clear background.
    let most = relative.iter().copied().fold(0.0, f64::max);
    assert!(mean(&relative) < 0.99, "mean alpha {}", mean(&relative));
    assert_eq!(relative[0], 0.0, "a corner shows the background");
    assert!(most > 0.3, "the skull shows: max alpha {most}");
    assert!(mean(&relative) < mean(&absolute), "{} vs {}", mean(&relative), mean(&absolute));
}

#[test]
fn an_unknown_preset_suffix_is_refused() {
    let dir = scratch("preset-suffix");
    let o = dir.join("x.png");
    refused(
        &["render", "phantom:sphere:16", "--preset", "ct-skin:absolute", "-o", o.to_str().unwrap()],
        "NAME or NAME:relative",
    );
}

#[test]
fn no_progress_when_stderr_is_not_a_terminal() {
    let dir = scratch("progress-pipe");
    let png = dir.join("p.png");
    let nrrd = dir.join("p.nrrd");
    for args in [
        vec!["render", "phantom:marschner-lobb:48", "--size", "96x96", "-o", png.to_str().unwrap()],
        vec!["bench", "phantom:sphere:24", "--size", "32x32", "--frames", "5"],
        vec!["convert", "phantom:sphere:24", nrrd.to_str().unwrap()],
    ] {
        let run = voxcast(&args);
        ok(&run);
        assert_eq!(String::from_utf8_lossy(&run.stderr), "", "{args:?}");
    }
}
