//! Issue 22, "the first look": the default (`auto`) transfer function on real CT and MRI,
//! jittered orbits that do not depend on the thread count, anatomical views, presets that fit
//! the data (a warning for Hounsfield-unit presets on data that cannot be HU, and
//! `NAME:relative`), and progress that stays off stderr when it is not a terminal.

mod common;
use common::{ok, refused, voxcast};
use std::path::{Path, PathBuf};
use voxcast_testkit::{data_dir, read_png, scratch};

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

/// Renders `args` to `dir/name.png` (transparent background) and returns its RGBA bytes.
fn render_rgba(dir: &Path, name: &str, args: &[&str]) -> Vec<u8> {
    let out = dir.join(format!("{name}.png"));
    let mut all = vec!["render"];
    all.extend_from_slice(args);
    all.extend(["--background", "transparent", "-o", out.to_str().unwrap()]);
    ok(&voxcast(&all));
    let (info, pixels) = read_png(&out);
    assert_eq!(info.color_type, png::ColorType::Rgba);
    pixels
}

/// The shared datasets' CT (HU, int32 NIfTI) and MRIs (int16 NRRD, uint16 DICOM series).
fn ct_and_mri() -> Option<Vec<(&'static str, PathBuf)>> {
    let data = data_dir()?;
    Some(vec![
        ("ct-abdomen", data.join("ct-abdomen-nifti/example_ct.nii.gz")),
        ("mri-nrrd", data.join("brain-mri-nrrd/brain1_image.nrrd")),
        ("mri-dicom", data.join("dicom-mr-t1-brain")),
    ])
}

/// Opacity of `dvr` (RGBA8) over the object's silhouette and over the background: the
/// pixels whose ray crosses the box (`solid`'s alpha, a render with opacity 1 everywhere)
/// and whose MIP rises above a tenth of its range (object), or does not (background, air and
/// the scanner's noise floor). Returns (silhouette pixels, mean alpha there, background
/// pixels, mean alpha there).
fn opacity_inside_and_outside(dvr: &[u8], mip: &[u8], solid: &[u8]) -> (usize, f64, usize, f64) {
    let alpha = |px: &[u8], i: usize| f64::from(px[4 * i + 3]) / 255.0;
    let n = dvr.len() / 4;
    let grey = |i: usize| f64::from(mip[4 * i]) * alpha(mip, i);
    let top = (0..n).map(grey).fold(0.0, f64::max);
    let (mut inside, mut outside) = (Vec::new(), Vec::new());
    for i in (0..n).filter(|&i| alpha(solid, i) > 0.0) {
        if grey(i) > 0.1 * top {
            inside.push(i)
        } else {
            outside.push(i)
        }
    }
    let mean =
        |set: &[usize]| set.iter().map(|&i| alpha(dvr, i)).sum::<f64>() / set.len().max(1) as f64;
    (inside.len(), mean(&inside), outside.len(), mean(&outside))
}

/// With no `--tf`/`--preset`, DVR's `auto` transfer function leaves the background (air
/// around the patient, the scanner's noise floor) transparent and shows the object. Seen
/// from above (`--view superior`, where the air in the corners of the axial slices lies in
/// the picture — from the front, the torso fills the CT's box): inside the object's
/// silhouette the mean opacity is at least 0.5, over the rest of the box at most 0.05, and
/// the corner pixels of the box (the crossed pixels nearest the image's corners) are empty.
/// The same checks on `--preset grey` (an opaque box) fail, as they must.
#[test]
fn default_tf_shows_the_object_and_not_the_background() {
    let Some(cases) = ct_and_mri() else { return };
    let dir = scratch("first-look-auto");
    let size = ["--size", "96x96"];
    let solid_tf = dir.join("solid.json");
    std::fs::write(
        &solid_tf,
        r#"{"space": "normalized", "color": [[0, 1, 1, 1], [1, 1, 1, 1]], "opacity": [[0, 1], [1, 1]]}"#,
    )
    .unwrap();
    for (name, path) in cases {
        let input = path.to_str().unwrap();
        let view = |tag: &str, extra: &[&str]| {
            let mut args = vec![input, size[0], size[1], "--view", "superior"];
            args.extend_from_slice(extra);
            if !extra.contains(&"mip") {
                args.extend(["--shading", "on"]);
            }
            render_rgba(&dir, &format!("{name}-{tag}"), &args)
        };
        let mip = view("mip", &["--mode", "mip"]);
        let solid = view("solid", &["--tf", solid_tf.to_str().unwrap()]);
        let split = |dvr: &[u8]| opacity_inside_and_outside(dvr, &mip, &solid);
        let auto = view("auto", &[]);
        let (inside, opaque, outside, clear) = split(&auto);
        eprintln!(
            "{name}: mean opacity {opaque:.3} over the silhouette ({inside} px), \
             {clear:.3} over the background ({outside} px)"
        );
        assert!(inside > 96 * 96 / 20 && outside > 96 * 96 / 20, "{name}: {inside} / {outside} px");
        assert!(opaque >= 0.5, "{name}: mean opacity inside the silhouette {opaque:.3} < 0.5");
        assert!(clear <= 0.05, "{name}: mean opacity over the background {clear:.3} > 0.05");
        // The corners of the box's footprint: the crossed pixels nearest the image's corners.
        for (cx, cy) in [(0, 0), (95, 0), (0, 95), (95, 95)] {
            let corner = (0..96 * 96)
                .filter(|&i| solid[4 * i + 3] > 0)
                .min_by_key(|&i| (i % 96).abs_diff(cx).pow(2) + (i / 96).abs_diff(cy).pow(2))
                .unwrap();
            assert_eq!(
                auto[4 * corner + 3],
                0,
                "{name}: the box's corner pixel {corner} is not background"
            );
        }
        if name.starts_with("mri") {
            // The issue's box: a HU preset on MRI values fills the box with skin colour.
            let (_, _, _, boxed) = split(&view("ct-skin", &["--preset", "ct-skin"]));
            assert!(boxed > 0.5, "{name}: ct-skin's box should fail the check ({boxed:.3})");
        }
    }
}

/// Orbit views jitter their first samples by default (no wood-grain rings), and the jitter
/// depends on the pixel only: one thread and two give the same bits. `--jitter off` is the
/// exact lattice again, which differs.
#[test]
fn jittered_orbits_are_the_same_for_one_and_two_threads() {
    let dir = scratch("first-look-jitter");
    let scene = ["phantom:marschner-lobb:48", "--shading", "on", "--size", "64x64"];
    let with = |name: &str, extra: &[&str]| {
        let mut args = scene.to_vec();
        args.extend_from_slice(extra);
        render_rgba(&dir, name, &args)
    };
    let one = with("t1", &["--threads", "1"]);
    let two = with("t2", &["--threads", "2"]);
    assert!(one == two, "1 and 2 threads differ");
    let explicit = with("on", &["--threads", "2", "--jitter", "on"]);
    assert!(explicit == two, "the default is --jitter on for orbits");
    let exact = with("off", &["--threads", "2", "--jitter", "off"]);
    assert!(exact != two, "--jitter off gives the exact lattice, not the jittered image");
}

/// An anatomical view is the orbit that it names. In RAS (+x right, +y anterior, +z
/// superior), superior — from above, anterior up — is VTK's start itself (camera on +z, +y
/// up); anterior is the start raised by 90° and rolled half a turn (camera on +y, +z up);
/// and `--view anterior --azimuth 30 --elevation 20` is the default of data with a patient
/// space. Bitwise where the angles are exact; anterior's roll is atan2's π, so within one level.
#[test]
fn an_anatomical_view_equals_the_orbit_that_it_names() {
    let dir = scratch("first-look-views");
    let scene = ["phantom:shepp-logan:32", "--size", "48x48", "--jitter", "off"];
    let with = |name: &str, extra: &[&str]| {
        let mut args = scene.to_vec();
        args.extend_from_slice(extra);
        render_rgba(&dir, name, &args)
    };
    let superior = with("superior", &["--space", "ras", "--view", "superior"]);
    let start = with("start", &["--azimuth", "0", "--elevation", "0"]);
    assert!(superior == start, "superior in RAS is VTK's start");
    let anterior = with("anterior", &["--space", "ras", "--view", "anterior"]);
    let raised = with("raised", &["--elevation", "90", "--roll", "180"]);
    let most = anterior.iter().zip(&raised).map(|(a, b)| a.abs_diff(*b)).max().unwrap();
    assert!(most <= 1, "anterior vs elevation 90 roll 180: {most} levels apart");
    assert!(anterior != start, "anterior is not the start");
    let default = with("default", &["--space", "ras", "--azimuth", "30", "--elevation", "20"]);
    let named = with(
        "named",
        &["--space", "ras", "--view", "anterior", "--azimuth", "30", "--elevation", "20"],
    );
    assert!(default == named, "the default orbit of data with a space starts from anterior");
}

#[test]
fn a_side_without_a_patient_space_is_refused() {
    let dir = scratch("first-look-no-space");
    let o = dir.join("x.png");
    refused(
        &["render", "phantom:sphere:16", "--view", "anterior", "-o", o.to_str().unwrap()],
        "patient space",
    );
}
