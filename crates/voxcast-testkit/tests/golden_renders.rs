//! Golden images: every dataset of `../shared/data` opened by its reader and rendered (MIP and
//! shaded DVR, 64×64, azimuth 30, elevation 20) must match the image committed in this
//! crate's `tests/golden/` within 2/255 per channel (mean within 0.25/255). On a mismatch the
//! actual image and a difference image are written beside the test's temporary folder and
//! their paths printed. `VOXCAST_UPDATE_GOLDEN=1 cargo test -p voxcast-testkit --test
//! golden_renders` rewrites the goldens.

use std::path::{Path, PathBuf};

use voxcast::camera::{Camera, Orbit};
use voxcast::classify::{preset, TransferFunction};
use voxcast::render::{render, Mode, RenderSettings};
use voxcast::shade::BlinnPhong;
use voxcast::Image;
use voxcast_io::png::{encode_png, BitDepth};
use voxcast_io::{open_volume, RawOptions};
use voxcast_testkit::{data_dir, decode_png};

/// (golden name, path under the data folder, raw layout where the file has no header).
fn datasets() -> Vec<(&'static str, &'static str, RawOptions)> {
    let walnut = RawOptions {
        dims: Some([128, 96, 114]),
        voxel_type: Some(voxcast::VoxelType::U16),
        ..RawOptions::default()
    };
    vec![
        ("tooth", "tooth/tooth_103x94x161_uint8.raw", RawOptions::default()),
        ("neghip", "neghip/neghip_64x64x64_uint8.raw", RawOptions::default()),
        ("walnut", "walnut/walnut.raw", walnut),
        ("nucleon", "nucleon/nucleon.nrrd", RawOptions::default()),
        ("headsq", "headsq/quarter.nhdr", RawOptions::default()),
        ("brain-mri-nrrd", "brain-mri-nrrd/brain1_image.nrrd", RawOptions::default()),
        ("ironprot", "ironprot/ironProt.vtk", RawOptions::default()),
        ("hydrogen-vti", "hydrogen-vti/hydrogen.vti", RawOptions::default()),
        ("headmr-mhd", "headmr-mhd/HeadMRVolume.mhd", RawOptions::default()),
        ("frogtissue-mhd", "frogtissue-mhd/frogtissue.mhd", RawOptions::default()),
        ("avg152-nifti", "avg152-nifti/avg152T1_RL_nifti.nii.gz", RawOptions::default()),
        ("ct-abdomen-nifti", "ct-abdomen-nifti/example_ct.nii.gz", RawOptions::default()),
        ("dicom-mr-t1-brain", "dicom-mr-t1-brain", RawOptions::default()),
        ("dicom-ct-j2k", "dicom-ct-j2k", RawOptions::default()),
    ]
}

fn frame(volume: &voxcast::Volume, mode: Mode) -> Image {
    let range = volume.value_range();
    let (tf, shading) = match mode {
        Mode::Dvr(_) => (preset("grey", &range).unwrap(), Some(BlinnPhong::default())),
        _ => (TransferFunction::grey_ramp(range.min, range.max), None),
    };
    let orbit = Orbit { azimuth: 30.0, elevation: 20.0, ..Orbit::default() };
    let camera = Camera::orbit(volume.geometry(), &orbit, 64, 64).unwrap();
    let settings = RenderSettings { mode, shading, ..RenderSettings::default() };
    render(volume, &camera, &tf, &settings).unwrap().0
}

/// The per-channel difference, magnified 32×, as an RGB PNG of the frame's size.
fn write_difference(path: &Path, diffs: &[u8]) {
    let file = std::fs::File::create(path).unwrap();
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), 64, 64);
    encoder.set_color(png::ColorType::Rgb);
    let magnified: Vec<u8> = diffs.iter().map(|d| d.saturating_mul(32)).collect();
    if magnified.len() == 64 * 64 * 3 {
        encoder.write_header().unwrap().write_image_data(&magnified).unwrap();
    }
}

#[test]
fn every_dataset_renders_like_its_golden_image() {
    let Some(data) = data_dir() else { return };
    let golden_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
    let update = std::env::var("VOXCAST_UPDATE_GOLDEN").as_deref() == Ok("1");
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("golden");
    std::fs::create_dir_all(&out).unwrap();
    let mut failures = Vec::new();
    for (name, file, raw) in datasets() {
        let input = data.join(file);
        let volume =
            open_volume(input.to_str().unwrap(), &raw).unwrap_or_else(|e| panic!("{name}: {e}"));
        for (mode, tag) in [(Mode::Mip, "mip"), (Mode::default(), "dvr")] {
            let actual = encode_png(&frame(&volume, mode), BitDepth::Eight, false).unwrap();
            let golden = golden_dir.join(format!("{name}-{tag}.png"));
            if update {
                std::fs::write(&golden, &actual).unwrap();
                continue;
            }
            let expected = std::fs::read(&golden).unwrap_or_else(|_| {
                panic!("{} missing (VOXCAST_UPDATE_GOLDEN=1 writes it)", golden.display())
            });
            let (a, e) = (decode_png(&actual).1, decode_png(&expected).1);
            let diffs: Vec<u8> = a.iter().zip(&e).map(|(x, y)| x.abs_diff(*y)).collect();
            let max = diffs.iter().copied().max().unwrap_or(0);
            let mean = diffs.iter().map(|d| *d as f64).sum::<f64>() / diffs.len().max(1) as f64;
            if a.len() != e.len() || max > 2 || mean > 0.25 {
                let actual_path = out.join(format!("{name}-{tag}-actual.png"));
                std::fs::write(&actual_path, &actual).unwrap();
                let diff_path = out.join(format!("{name}-{tag}-diff.png"));
                write_difference(&diff_path, &diffs);
                failures.push(format!(
                    "{name} {tag}: max {max}, mean {mean:.3}; actual {} diff {}",
                    actual_path.display(),
                    diff_path.display()
                ));
            }
        }
    }
    assert!(failures.is_empty(), "golden mismatches:\n{}", failures.join("\n"));
}
