//! Ray packets (eight rays in SIMD lanes) and the ordered MIP walk are fast paths of ray
//! casting; the scalar paths are their references. Both are asserted **bitwise** equal to
//! them: the packet kernel performs the scalar floating-point operations in the scalar order,
//! and the ordered walk leaves out only samples that cannot change the reduction.

use glam::DVec3;
use voxcast::camera::{Camera, Orbit, Projection};
use voxcast::classify::TransferFunction;
use voxcast::render::progressive::render_progressive;
use voxcast::render::{
    ray_packets_available, render, Clip, CropBox, Mode, Plane, RenderSettings, RenderStats,
};
use voxcast::shade::BlinnPhong;
use voxcast::volume::Geometry;
use voxcast::{Volume, VoxelType};

use voxcast_testkit::{bits, marschner_lobb, with_threads};

fn camera(volume: &Volume, azimuth: f64, projection: Projection, size: usize) -> Camera {
    let orbit = Orbit { azimuth, elevation: 20.0, projection, ..Orbit::default() };
    Camera::orbit(volume.geometry(), &orbit, size, size).unwrap()
}

/// Renders with packets on and off; asserts the pixels are bitwise equal and returns the
/// counts of both.
fn same_as_scalar(
    what: &str,
    volume: &Volume,
    camera: &Camera,
    tf: &TransferFunction,
    settings: &RenderSettings,
) -> [RenderStats; 2] {
    let on = settings.clone().with_ray_casting(|r| r.ray_packets = true);
    let off = settings.clone().with_ray_casting(|r| r.ray_packets = false);
    let (a, sa) = render(volume, camera, tf, &on).unwrap();
    let (b, sb) = render(volume, camera, tf, &off).unwrap();
    let (a, b) = (bits(&a), bits(&b));
    let differing = a.iter().zip(&b).filter(|(p, q)| p != q).count();
    assert_eq!(differing, 0, "{what}: {differing} pixels differ from the scalar path");
    assert!(sa.samples > 0, "{what}: no samples");
    assert_eq!(sa.rays, sb.rays, "{what}: rays");
    [sa, sb]
}

fn shaded() -> Option<BlinnPhong> {
    Some(BlinnPhong::default())
}

#[test]
fn packets_match_the_scalar_path_bitwise() {
    if !ray_packets_available() {
        println!("notice: this CPU has no AVX2; ray packets fall back to the scalar path");
    }
    let (volume, tf) = marschner_lobb(48, VoxelType::U8);
    let plain = RenderSettings::default();
    let cases: Vec<(&str, RenderSettings, Projection)> = vec![
        ("unshaded", plain.clone(), Projection::Orthographic),
        ("shaded", RenderSettings { shading: shaded(), ..plain.clone() }, Projection::Orthographic),
        (
            "shaded, perspective",
            RenderSettings { shading: shaded(), ..plain.clone() },
            Projection::Perspective,
        ),
        (
            "jitter, no skipping",
            RenderSettings { jitter: true, ..plain.clone() }
                .with_ray_casting(|r| r.empty_space_skipping = false),
            Projection::Orthographic,
        ),
        (
            "early termination 0.3, step 0.37",
            RenderSettings { early_ray_termination: 0.3, step: 0.37, ..plain.clone() },
            Projection::Orthographic,
        ),
        (
            "no early termination, shininess 2.5",
            RenderSettings {
                early_ray_termination: 1.0,
                shading: Some(BlinnPhong { shininess: 2.5, ..BlinnPhong::default() }),
                ..plain.clone()
            },
            Projection::Orthographic,
        ),
        (
            "crop box and clip plane",
            RenderSettings {
                shading: shaded(),
                clip: Clip {
                    crop: Some(CropBox { lo: [3.0, 0.0, 5.5], hi: [40.0, 47.0, 44.0] }),
                    planes: vec![Plane { point: DVec3::ZERO, normal: DVec3::new(1.0, -0.5, 0.25) }],
                },
                ..plain.clone()
            },
            Projection::Perspective,
        ),
    ];
    for (what, settings, projection) in &cases {
        for azimuth in [30.0, 137.0] {
            let cam = camera(&volume, azimuth, *projection, 61);
            same_as_scalar(&format!("{what}, azimuth {azimuth}"), &volume, &cam, &tf, settings);
        }
    }
}

#[test]
fn packets_marched_together_match_the_scalar_path_bitwise() {
    // At 400, 150 and 90 pixels a 4×2 packet spans about 0.5, 1.5 and 2.3 voxels, so
    // packets whose rays enter close together skip by one leading ray's blocks (the packet's
    // "together" walk) at each margin, narrowest first; at the coarser sizes above, a packet
    // spans more than a fine block and skips lane by lane. All must give the scalar pixels.
    let (volume, tf) = marschner_lobb(40, VoxelType::U8);
    let plain = RenderSettings::default();
    let cases: Vec<(&str, RenderSettings, Projection)> = vec![
        ("unshaded", plain.clone(), Projection::Orthographic),
        ("shaded", RenderSettings { shading: shaded(), ..plain.clone() }, Projection::Perspective),
        (
            "jitter, early termination 0.3, step 0.37",
            RenderSettings {
                jitter: true,
                early_ray_termination: 0.3,
                step: 0.37,
                ..plain.clone()
            },
            Projection::Orthographic,
        ),
        (
            "crop box, step 1.9",
            RenderSettings {
                clip: Clip {
                    crop: Some(CropBox { lo: [3.0, 0.5, 5.5], hi: [33.0, 39.0, 36.0] }),
                    planes: vec![],
                },
                step: 1.9,
                ..plain.clone()
            },
            // (Orthographic: pixels away from the crop box's footprint skip the ray setup.)
            Projection::Orthographic,
        ),
    ];
    for (what, settings, projection) in &cases {
        for (azimuth, size) in [(30.0, 150), (137.0, 150), (30.0, 400), (250.0, 90)] {
            let cam = camera(&volume, azimuth, *projection, size);
            let case = format!("{what}, azimuth {azimuth}, {size} px");
            same_as_scalar(&case, &volume, &cam, &tf, settings);
        }
    }
}

#[test]
fn packets_match_on_u16_and_on_rotated_anisotropic_grids() {
    // u16 voxels: the kernel's other gather (ML over 0 … 65535, the benchmark's TF scaled).
    let (volume, _) = marschner_lobb(40, VoxelType::U16);
    let tf = TransferFunction::from_json_str(
        r#"{"color": [[0, 0, 0, 0], [23130, 0.2, 0.3, 0.9], [32896, 1, 0.6, 0.2], [43690, 1, 1, 1], [65535, 1, 1, 1]],
            "opacity": [[0, 0], [23130, 0], [32896, 0.08], [43690, 0], [65535, 0]]}"#,
        &volume.value_range(),
    )
    .unwrap();
    let cam = camera(&volume, 60.0, Projection::Orthographic, 57);
    for shading in [None, shaded()] {
        let s = RenderSettings { shading, ..RenderSettings::default() };
        same_as_scalar("u16", &volume, &cam, &tf, &s);
    }
    // A rotated grid with unequal spacing, small on one axis (the border gradient lanes).
    let (c, s) = (0.6f64, 0.8f64);
    let geometry = Geometry::with_spacing([23, 17, 5], [1.0, 0.5, 2.0])
        .unwrap()
        .with_direction([[c, -s, 0.0], [s * 0.8, c * 0.8, 0.6], [-s * 0.6, -c * 0.6, 0.8]])
        .unwrap();
    for voxel_type in [VoxelType::U8, VoxelType::U16] {
        let volume = Volume::from_fn(geometry.clone(), voxel_type, |i, j, k| {
            let (x, y, z) = (i as f32 - 11.0, j as f32 * 0.5 - 4.0, k as f32 * 2.0 - 4.0);
            (255.0 - 9.0 * (x * x + y * y + z * z).sqrt()).clamp(0.0, 255.0)
        });
        let tf = TransferFunction::from_json_str(
            r#"{"color": [[0, 0.1, 0.2, 0.9], [200, 1, 0.8, 0.3]], "opacity": [[0, 0], [120, 0], [200, 0.4], [255, 0.9]]}"#,
            &volume.value_range(),
        )
        .unwrap();
        for projection in [Projection::Orthographic, Projection::Perspective] {
            let cam = camera(&volume, 75.0, projection, 45);
            let s = RenderSettings { shading: shaded(), step: 0.3, ..RenderSettings::default() };
            same_as_scalar(
                &format!("rotated {voxel_type:?} {projection:?}"),
                &volume,
                &cam,
                &tf,
                &s,
            );
        }
    }
}

#[test]
fn packets_match_every_progressive_level_and_thread_count() {
    let (volume, tf) = marschner_lobb(40, VoxelType::U8);
    let cam = camera(&volume, 30.0, Projection::Orthographic, 50);
    let settings = RenderSettings { shading: shaded(), ..RenderSettings::default() };
    let progressive = |s: &RenderSettings| {
        let mut levels = Vec::new();
        let (image, _) = render_progressive(&volume, &cam, &tf, s, None, &[4, 2, 1], |l| {
            levels.push(bits(l.image))
        })
        .unwrap();
        (bits(&image), levels)
    };
    let on = progressive(&settings.clone().with_ray_casting(|r| r.ray_packets = true));
    let off = progressive(&settings.clone().with_ray_casting(|r| r.ray_packets = false));
    assert!(on == off, "progressive levels differ between packets and the scalar path");
    let (full, _) = render(&volume, &cam, &tf, &settings).unwrap();
    assert!(on.0 == bits(&full), "the last progressive level differs from a full render");
    let one = with_threads(1, || render(&volume, &cam, &tf, &settings).unwrap().0);
    let three = with_threads(3, || render(&volume, &cam, &tf, &settings).unwrap().0);
    assert!(bits(&one) == bits(&three), "packets differ between 1 and 3 threads");
}

#[test]
fn packet_skipping_counts_add_up_and_save_samples() {
    let (volume, tf) = marschner_lobb(64, VoxelType::U8);
    // 64 pixels: packets mostly skip lane by lane; 200: mostly together (see above).
    for size in [64, 200] {
        let cam = camera(&volume, 30.0, Projection::Orthographic, size);
        let s = RenderSettings { early_ray_termination: 1.0, ..RenderSettings::default() };
        let [on, off] = same_as_scalar("skipping", &volume, &cam, &tf, &s);
        let plain = s.clone().with_ray_casting(|r| r.empty_space_skipping = false);
        let [all, _] = same_as_scalar("no skipping", &volume, &cam, &tf, &plain);
        // Without termination every sample position is either taken or skipped.
        assert_eq!(on.samples + on.skipped, all.samples, "{size}: packets: taken + skipped");
        assert_eq!(off.samples + off.skipped, all.samples, "{size}: scalar: taken + skipped");
        // A packet samples all its lanes while one of them sees its block, and a packet
        // marched together decides on blocks dilated by one, so it takes more samples than
        // single rays; it must still skip most of what they skip. (Measured: 83 % at 64
        // pixels, 73 % at 200; on the 256³ benchmark the share skipped drops from 55 % to
        // 52 % of the positions.)
        println!(
            "{size} pixels, skipped: packets {} scalar {} of {}",
            on.skipped, off.skipped, all.samples
        );
        assert!(on.skipped as f64 >= 0.7 * off.skipped as f64 && on.skipped > 0, "{size}");
    }
}

#[test]
fn ordered_mip_and_minip_equal_the_plain_walk_with_fewer_samples() {
    // Runs reduced in SIMD lanes (u8, u16) and one sample at a time (packets off, f32).
    let cases = [
        (VoxelType::U8, true),
        (VoxelType::U16, true),
        (VoxelType::U8, false),
        (VoxelType::F32, true),
    ];
    for (voxel_type, ray_packets) in cases {
        let (volume, _) = marschner_lobb(48, voxel_type);
        let range = volume.value_range();
        let grey = TransferFunction::grey_ramp(range.min, range.max);
        for mode in [Mode::Mip, Mode::Minip] {
            for projection in [Projection::Orthographic, Projection::Perspective] {
                let what = format!("{voxel_type:?} packets {ray_packets} {mode:?} {projection:?}");
                let cam = camera(&volume, 30.0, projection, 64);
                let ordered = RenderSettings { mode: mode.clone(), ..RenderSettings::default() }
                    .with_ray_casting(|r| r.ray_packets = ray_packets);
                let plain = ordered.clone().with_ray_casting(|r| {
                    r.empty_space_skipping = false;
                    r.ray_packets = false;
                });
                let (a, sa) = render(&volume, &cam, &grey, &ordered).unwrap();
                let (b, sb) = render(&volume, &cam, &grey, &plain).unwrap();
                assert!(bits(&a) == bits(&b), "{what}: ordered walk differs");
                assert_eq!(sa.samples + sa.skipped, sb.samples, "{what}: taken + skipped");
                println!("{what}: {} of {} samples taken", sa.samples, sb.samples);
                assert!(sa.samples * 2 < sb.samples, "{what}: the ordered walk saves little");
            }
        }
    }
}
