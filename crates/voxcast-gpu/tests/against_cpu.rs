//! The GPU image against the CPU image of the same scene, for every mode, voxel type and
//! projection, shaded and not, with and without crop, clip planes and jitter: at most 1 level
//! in the mean and 4 levels at any pixel (8-bit), iso hit depths within 1e-3 of the volume's
//! diagonal (issue 21).
//!
//! Runs on whatever adapter wgpu finds — in CI, Mesa's lavapipe (a Vulkan rasteriser on the
//! CPU), so volumes and images are small. Without an adapter the tests print a notice and
//! pass, except where `CI=true`: there a missing adapter is a failure.

use std::sync::OnceLock;

use glam::{DVec3, Vec3};
use voxcast::camera::{Camera, Orbit, Projection};
use voxcast::classify::{ColorPoint, GradientOpacity, OpacityPoint, TransferFunction};
use voxcast::render::{
    render_with, Clip, Cpu, CropBox, FrameContext, IsoSurface, Mode, Order, Plane, Renderer,
};
use voxcast::sample::Filter;
use voxcast::shade::BlinnPhong;
use voxcast::{Background, Geometry, Image, RenderSettings, Volume, VoxelType};
use voxcast_gpu::Gpu;

const TYPES: [VoxelType; 4] = [VoxelType::U8, VoxelType::U16, VoxelType::I16, VoxelType::F32];
const PROJECTIONS: [Projection; 2] = [Projection::Orthographic, Projection::Perspective];
const SIZE: usize = 64;

/// The device shared by the tests; `None` (with a notice) where there is none, outside CI.
fn gpu() -> Option<&'static Gpu> {
    static GPU: OnceLock<Option<Gpu>> = OnceLock::new();
    GPU.get_or_init(|| {
        if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
            // The Vulkan loader's WSI layers complain without it.
            let dir = std::env::temp_dir().join("voxcast-gpu-tests-xdg");
            let _ = std::fs::create_dir_all(&dir);
            std::env::set_var("XDG_RUNTIME_DIR", dir);
        }
        match Gpu::new() {
            Ok(g) => {
                eprintln!("GPU tests on {}", g.adapter());
                Some(g)
            }
            Err(e) if std::env::var("CI").is_ok_and(|v| v == "true") => {
                panic!("CI=true and no GPU adapter: {e}")
            }
            Err(e) => {
                eprintln!("skipping the GPU tests: {e}");
                None
            }
        }
    })
    .as_ref()
}

/// Values 0 … 1 of a smooth field with blobs and a shell, on a grid of unequal spacing.
fn field(i: usize, j: usize, k: usize, n: [usize; 3]) -> f64 {
    let p = DVec3::new(i as f64, j as f64, k as f64)
        / DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64);
    let blob = |c: DVec3, r: f64| (-(p - c).length_squared() / (r * r)).exp();
    let shell = {
        let d = (p - DVec3::splat(0.5)).length();
        (-((d - 0.38) / 0.05).powi(2)).exp()
    };
    (0.55 * blob(DVec3::new(0.35, 0.4, 0.5), 0.18)
        + 0.8 * blob(DVec3::new(0.65, 0.6, 0.45), 0.12)
        + 0.45 * shell
        + 0.15 * (9.0 * p.x).sin() * (7.0 * p.y).cos())
    .clamp(0.0, 1.0)
}

/// The value range each type is filled over.
fn span(t: VoxelType) -> (f64, f64) {
    match t {
        VoxelType::U8 => (0.0, 255.0),
        VoxelType::U16 => (0.0, 4000.0),
        VoxelType::I16 => (-1000.0, 1500.0),
        VoxelType::F32 => (-0.5, 2.0),
    }
}

fn volume(t: VoxelType) -> Volume {
    let dims = [36, 32, 28];
    let g = Geometry::with_spacing(dims, [1.0, 1.1, 1.3]).unwrap();
    let (lo, hi) = span(t);
    Volume::from_fn(g, t, |i, j, k| {
        let v = lo + (hi - lo) * field(i, j, k, dims);
        if t == VoxelType::F32 {
            v as f32
        } else {
            v.round() as f32
        }
    })
}

/// A colourful TF over the type's range: clear below a fifth, then rising.
fn tf(t: VoxelType) -> TransferFunction {
    let (lo, hi) = span(t);
    let at = |f: f64| lo + (hi - lo) * f;
    TransferFunction::new(
        vec![
            ColorPoint { value: at(0.0), rgb: [0.1, 0.2, 0.9] },
            ColorPoint { value: at(0.4), rgb: [0.9, 0.3, 0.1] },
            ColorPoint { value: at(0.7), rgb: [1.0, 0.9, 0.4] },
            ColorPoint { value: at(1.0), rgb: [1.0, 1.0, 1.0] },
        ],
        vec![
            OpacityPoint { value: at(0.2), alpha: 0.0 },
            OpacityPoint { value: at(0.45), alpha: 0.08 },
            OpacityPoint { value: at(0.7), alpha: 0.35 },
            OpacityPoint { value: at(1.0), alpha: 0.8 },
        ],
    )
    .unwrap()
}

fn camera(v: &Volume, projection: Projection) -> Camera {
    let orbit = Orbit { azimuth: 30.0, elevation: 20.0, projection, ..Orbit::default() };
    Camera::orbit(v.geometry(), &orbit, SIZE, SIZE).unwrap()
}

/// 8-bit differences: (mean over every channel, largest).
fn levels(a: &Image, b: &Image) -> (f64, u8) {
    let (a, b) = (a.to_rgba8(), b.to_rgba8());
    let mut sum = 0u64;
    let mut max = 0u8;
    for (x, y) in a.iter().zip(&b) {
        let d = x.abs_diff(*y);
        sum += u64::from(d);
        max = max.max(d);
    }
    (sum as f64 / a.len() as f64, max)
}

/// Renders on both and checks the tolerance; returns the GPU frame.
fn compare(
    gpu: &Gpu,
    name: &str,
    v: &Volume,
    cam: &Camera,
    tf: &TransferFunction,
    s: &RenderSettings,
) -> voxcast_gpu::GpuFrame {
    let frame = FrameContext::new(v, cam, tf, s, None);
    let t = std::time::Instant::now();
    let (cpu, _) = render_with(&Cpu, &frame).unwrap();
    let cpu_ms = t.elapsed().as_secs_f64() * 1e3;
    let t = std::time::Instant::now();
    frame.settings.validate_for(v).unwrap();
    gpu.supports(s, cam).unwrap();
    let out = gpu.render_frame(&frame).unwrap();
    let gpu_ms = t.elapsed().as_secs_f64() * 1e3;
    let (mean, max) = levels(&cpu, &out.image);
    let float = voxcast_testkit::max_difference(&cpu, &out.image);
    eprintln!(
        "{name:<40} {:?} {:?}: mean {mean:.4} max {max} levels, largest float difference {float:.1e} (cpu {cpu_ms:.1} ms, gpu {gpu_ms:.1} ms)",
        v.voxel_type(),
        cam.projection()
    );
    // The scene must show something, or the comparison proves nothing.
    let lit = cpu.to_rgba8().chunks(4).filter(|p| p[0] > 5 || p[1] > 5 || p[2] > 5).count();
    assert!(lit > SIZE * SIZE / 20, "{name}: the CPU image is nearly empty ({lit} pixels)");
    assert!(
        mean <= 1.0 && max <= 4,
        "{name} {:?} {:?}: GPU differs from CPU by mean {mean} levels, max {max}",
        v.voxel_type(),
        cam.projection()
    );
    out
}

fn each_case(mode: Mode, change: impl Fn(&mut RenderSettings)) {
    let Some(gpu) = gpu() else { return };
    for t in TYPES {
        let v = volume(t);
        for p in PROJECTIONS {
            let mut s = RenderSettings::new().with_mode(mode.clone());
            change(&mut s);
            let tf = if mode.is_projection() {
                let r = v.value_range();
                TransferFunction::grey_ramp(r.min, r.max)
            } else {
                tf(t)
            };
            let name = if s.shading.is_some() { "dvr shaded" } else { mode.name() };
            compare(gpu, name, &v, &camera(&v, p), &tf, &s);
        }
    }
}

#[test]
fn dvr_matches_the_cpu() {
    each_case(Mode::default(), |_| {});
}

#[test]
fn shaded_dvr_matches_the_cpu() {
    each_case(Mode::default(), |s| s.shading = Some(BlinnPhong::default()));
}

#[test]
fn mip_matches_the_cpu() {
    each_case(Mode::Mip, |_| {});
}

#[test]
fn minip_matches_the_cpu() {
    each_case(Mode::Minip, |_| {});
}

#[test]
fn average_matches_the_cpu() {
    each_case(Mode::Average, |_| {});
}

#[test]
fn lmip_matches_the_cpu() {
    // A threshold at a third of each type's range.
    let Some(_) = gpu() else { return };
    for t in TYPES {
        let (lo, hi) = span(t);
        let threshold = (lo + (hi - lo) / 3.0) as f32;
        let mode = Mode::Lmip { threshold };
        let Some(gpu) = gpu() else { return };
        let v = volume(t);
        let r = v.value_range();
        let tf = TransferFunction::grey_ramp(r.min, r.max);
        for p in PROJECTIONS {
            let s = RenderSettings::new().with_mode(mode.clone());
            compare(gpu, "lmip", &v, &camera(&v, p), &tf, &s);
        }
    }
}

fn surfaces(t: VoxelType) -> Vec<IsoSurface> {
    let (lo, hi) = span(t);
    vec![
        IsoSurface {
            value: (lo + 0.3 * (hi - lo)) as f32,
            rgb: Vec3::new(0.4, 0.7, 1.0),
            alpha: 0.5,
        },
        IsoSurface {
            value: (lo + 0.55 * (hi - lo)) as f32,
            rgb: Vec3::new(1.0, 0.8, 0.5),
            alpha: 1.0,
        },
    ]
}

#[test]
fn iso_matches_the_cpu_and_hits_at_the_same_depth() {
    let Some(gpu) = gpu() else { return };
    for t in TYPES {
        let v = volume(t);
        let surfaces = surfaces(t);
        for p in PROJECTIONS {
            let cam = camera(&v, p);
            let s = RenderSettings::new().with_mode(Mode::Iso(surfaces.clone()));
            let out = compare(gpu, "iso (two surfaces)", &v, &cam, &tf(t), &s);
            // Depths: the first surface crossed, against the library's own search for the
            // nearer surface's value where the ray reaches it first.
            let single = RenderSettings::new().with_mode(Mode::Iso(vec![surfaces[0]]));
            let out1 = compare(gpu, "iso (one surface)", &v, &cam, &tf(t), &single);
            let diagonal = {
                let c = v.geometry().world_corners();
                (c[7] - c[0]).length()
            };
            let (mut both, mut differ, mut worst) = (0, 0, 0.0f64);
            for y in 0..SIZE {
                for x in 0..SIZE {
                    let ray = cam.ray(x, y);
                    let cpu = voxcast::render::iso::first_hit(
                        &v,
                        &ray,
                        surfaces[0].value,
                        s.step,
                        Filter::Trilinear,
                    );
                    match (cpu, out1.first_hits[y * SIZE + x]) {
                        (Some(a), Some(b)) => {
                            both += 1;
                            worst = worst.max((a - b).length() / diagonal);
                        }
                        (None, None) => {}
                        _ => differ += 1,
                    }
                }
            }
            eprintln!(
                "iso depth {t:?} {p:?}: {both} hits, {differ} differ in presence, worst {worst:.2e} of the diagonal"
            );
            assert!(both > SIZE * SIZE / 10, "too few hits ({both})");
            assert_eq!(differ, 0, "hit presence differs at {differ} pixels");
            assert!(worst <= 1e-3, "iso depth differs by {worst} of the diagonal");
            assert_eq!(out.first_hits.len(), SIZE * SIZE);
        }
    }
}

fn clip(v: &Volume) -> Clip {
    let [nx, ny, nz] = v.dims();
    let c = v.geometry().world_center();
    Clip {
        crop: Some(CropBox {
            lo: [3.5, 2.0, 1.25],
            hi: [nx as f64 - 5.0, ny as f64 - 3.5, nz as f64 - 2.0],
        }),
        planes: vec![Plane { point: c, normal: DVec3::new(0.3, -0.5, 0.8) }],
    }
}

#[test]
fn cropped_and_clipped_frames_match_the_cpu() {
    let Some(gpu) = gpu() else { return };
    for t in TYPES {
        let v = volume(t);
        for p in PROJECTIONS {
            let cam = camera(&v, p);
            let mut s = RenderSettings::new().with_mode(Mode::default());
            s.clip = clip(&v);
            s.shading = Some(BlinnPhong::default());
            compare(gpu, "dvr shaded, crop + clip plane", &v, &cam, &tf(t), &s);
            let r = v.value_range();
            let grey = TransferFunction::grey_ramp(r.min, r.max);
            let s = RenderSettings { mode: Mode::Mip, shading: None, ..s };
            compare(gpu, "mip, crop + clip plane", &v, &cam, &grey, &s);
            let s = RenderSettings { mode: Mode::Iso(surfaces(t)), ..s };
            compare(gpu, "iso, crop + clip plane", &v, &cam, &tf(t), &s);
        }
    }
}

#[test]
fn jittered_frames_match_the_cpu() {
    let Some(gpu) = gpu() else { return };
    for t in TYPES {
        let v = volume(t);
        for p in PROJECTIONS {
            let cam = camera(&v, p);
            let mut s = RenderSettings::new();
            s.jitter = true;
            compare(gpu, "dvr, jitter", &v, &cam, &tf(t), &s);
            s.shading = Some(BlinnPhong::default());
            s.clip = clip(&v);
            compare(gpu, "dvr shaded, jitter, crop + clip", &v, &cam, &tf(t), &s);
            let r = v.value_range();
            let grey = TransferFunction::grey_ramp(r.min, r.max);
            let s = RenderSettings { mode: Mode::Average, shading: None, ..s };
            compare(gpu, "average, jitter, crop + clip", &v, &cam, &grey, &s);
        }
    }
}

#[test]
fn the_other_options_match_the_cpu() {
    let Some(gpu) = gpu() else { return };
    for t in [VoxelType::U16, VoxelType::F32] {
        let v = volume(t);
        let (lo, hi) = span(t);
        let per_world = (hi - lo) / 36.0;
        let go =
            GradientOpacity::new(vec![(0.2 * per_world, 0.1), (1.5 * per_world, 1.0)]).unwrap();
        for p in PROJECTIONS {
            let cam = camera(&v, p);
            let s = RenderSettings { order: Order::BackToFront, ..RenderSettings::new() };
            compare(gpu, "dvr back to front", &v, &cam, &tf(t), &s);
            let s = RenderSettings { shading: Some(BlinnPhong::default()), ..s };
            compare(gpu, "dvr shaded back to front", &v, &cam, &tf(t), &s);
            let s =
                RenderSettings { filter: Filter::Nearest, order: Order::FrontToBack, ..s.clone() };
            compare(gpu, "dvr shaded nearest", &v, &cam, &tf(t), &s);
            let s = RenderSettings { filter: Filter::Trilinear, step: 0.3, ..s };
            let with_go = tf(t).with_gradient_opacity(go.clone());
            compare(gpu, "dvr shaded, gradient opacity, step 0.3", &v, &cam, &with_go, &s);
            let s = RenderSettings {
                background: Background::Transparent,
                early_ray_termination: 1.0,
                shading: Some(BlinnPhong { shininess: 7.5, ..BlinnPhong::default() }),
                ..s
            };
            compare(gpu, "dvr transparent, no ERT, shininess 7.5", &v, &cam, &tf(t), &s);
            let s = RenderSettings {
                background: Background::Color(Vec3::new(0.2, 0.3, 0.4)),
                ..RenderSettings::new().with_mode(Mode::Minip)
            };
            let r = v.value_range();
            compare(
                gpu,
                "minip on a grey background",
                &v,
                &cam,
                &TransferFunction::grey_ramp(r.min, r.max),
                &s,
            );
        }
    }
}

#[test]
fn refuses_what_it_does_not_render() {
    use voxcast::render::{Classification, Strategy, Traversal};
    let v = volume(VoxelType::U8);
    let cam = camera(&v, Projection::Orthographic);
    let refused = [
        RenderSettings::new().with_mode(Mode::Dvr(Classification::PreIntegrated)),
        RenderSettings::new().with_strategy(Strategy::ShearWarp),
        RenderSettings::new().with_ray_casting(|r| r.traversal = Traversal::Dda),
        RenderSettings::new().with_ray_casting(|r| r.adaptive_step = true),
    ];
    for s in &refused {
        let e = Gpu::check(s, &cam).unwrap_err();
        assert!(e.to_string().starts_with("the GPU backend does not render"), "{e}");
    }
    assert!(Gpu::check(&RenderSettings::new(), &cam).is_ok());
    let Some(gpu) = gpu() else { return };
    let tf = tf(VoxelType::U8);
    for s in &refused {
        let frame = FrameContext::new(&v, &cam, &tf, s, None);
        assert!(render_with(gpu, &frame).is_err());
    }
}

/// The viewer's path: a volume uploaded once draws frames straight into 8-bit RGBA, the
/// same bytes as the image of `render_frame`; the table is uploaded only when it changes,
/// and a cancelled frame stops before its dispatch.
#[test]
fn uploaded_volumes_draw_rgba8_and_tables_upload_when_they_change() {
    if gpu().is_none() {
        return;
    }
    // A device of its own: the shared one's counters move with the other tests.
    let gpu = &Gpu::new().unwrap();
    let v = volume(VoxelType::U16);
    let tf_a = tf(VoxelType::U16);
    let r = v.value_range();
    let tf_b = TransferFunction::grey_ramp(r.min, r.max);
    let s = RenderSettings { shading: Some(BlinnPhong::default()), ..RenderSettings::new() };
    let voxels = gpu.upload(&v).unwrap();
    assert!(voxels.holds(&v) && voxels.holds(&v.clone()));
    assert!(!voxels.holds(&volume(VoxelType::U16)), "another volume's voxels");
    let before = gpu.uploads();
    for (tf, projection) in [
        (&tf_a, Projection::Orthographic),
        (&tf_a, Projection::Perspective),
        (&tf_b, Projection::Perspective),
    ] {
        let cam = camera(&v, projection);
        let frame = FrameContext::new(&v, &cam, tf, &s, None);
        let out = gpu.render_rgba8(&voxels, &frame).unwrap();
        let whole = gpu.render_frame(&frame).unwrap();
        assert_eq!((out.width, out.height), (SIZE, SIZE));
        assert!(out.rgba == whole.image.to_rgba8(), "{projection:?}: the read-back's bytes");
    }
    let after = gpu.uploads();
    // `render_frame` keeps its own copy of the last volume: one upload, by it.
    assert_eq!(after.volumes - before.volumes, 1, "{before:?} → {after:?}");
    assert_eq!(after.tables - before.tables, 2, "one table per TF: {before:?} → {after:?}");
    let cancel = std::sync::atomic::AtomicBool::new(true);
    let cam = camera(&v, Projection::Orthographic);
    let frame = FrameContext::new(&v, &cam, &tf_a, &s, Some(&cancel));
    let e = gpu.render_rgba8(&voxels, &frame).unwrap_err();
    assert!(matches!(e, voxcast_gpu::GpuError::Render(voxcast::render::RenderError::Cancelled)));
    // Voxels of another volume are refused, not drawn.
    let other = volume(VoxelType::U8);
    let frame = FrameContext::new(&other, &cam, &tf_a, &s, None);
    assert!(gpu.render_rgba8(&voxels, &frame).is_err());
}

/// A 64³ u8 volume of the smooth field with a TF that hides all but its top values: most
/// macrocells are invisible.
fn sparse_scene() -> (Volume, TransferFunction) {
    let dims = [SIZE; 3];
    let v = Volume::from_fn(Geometry::new(dims).unwrap(), VoxelType::U8, |i, j, k| {
        (255.0 * field(i, j, k, dims)).round() as f32
    });
    let tf = TransferFunction::new(
        vec![
            ColorPoint { value: 0.0, rgb: [0.1, 0.2, 0.9] },
            ColorPoint { value: 140.0, rgb: [0.9, 0.3, 0.1] },
            ColorPoint { value: 255.0, rgb: [1.0, 1.0, 0.8] },
        ],
        vec![
            OpacityPoint { value: 110.0, alpha: 0.0 },
            OpacityPoint { value: 140.0, alpha: 0.3 },
            OpacityPoint { value: 255.0, alpha: 0.9 },
        ],
    )
    .unwrap();
    (v, tf)
}

/// Empty-space skipping on the GPU (DVR): the same image, bit for bit, as the GPU without
/// skipping, the CPU's image within the tolerance, and far fewer samples taken — each sample
/// position either taken or leapt over, so taken + skipped with skipping is the count taken
/// without.
#[test]
fn empty_space_skipping_leaps_without_changing_the_image() {
    let Some(gpu) = gpu() else { return };
    let (v, tf) = sparse_scene();
    let [nx, ny, nz] = v.dims();
    let crop =
        CropBox { lo: [6.5, 3.0, 9.25], hi: [nx as f64 - 12.0, ny as f64 - 4.5, nz as f64 - 7.0] };
    for p in PROJECTIONS {
        let cam = camera(&v, p);
        for cropped in [false, true] {
            for order in [Order::FrontToBack, Order::BackToFront] {
                let mut s = RenderSettings { order, ..RenderSettings::new() };
                if cropped {
                    s.clip = Clip { crop: Some(crop), planes: Vec::new() };
                }
                let name = format!("dvr skipping, crop {cropped}, {order:?}");
                let on = compare(gpu, &name, &v, &cam, &tf, &s);
                let off_settings = s.clone().with_ray_casting(|r| r.empty_space_skipping = false);
                let frame = FrameContext::new(&v, &cam, &tf, &off_settings, None);
                let off = gpu.render_frame(&frame).unwrap();
                assert_eq!(
                    voxcast_testkit::max_difference(&on.image, &off.image),
                    0.0,
                    "{name} {p:?}: skipping changed the GPU image"
                );
                assert_eq!(off.stats.skipped, 0, "{name} {p:?}: skipped with skipping off");
                assert_eq!(
                    on.stats.samples + on.stats.skipped,
                    off.stats.samples,
                    "{name} {p:?}: taken + skipped is not the unskipped count"
                );
                eprintln!(
                    "{name} {p:?}: {} samples with skipping, {} without ({} leapt over)",
                    on.stats.samples, off.stats.samples, on.stats.skipped
                );
                // The crop box cuts away most of the empty margin the skipping leaps over.
                let share = if cropped { 0.8 } else { 0.5 };
                assert!(
                    (on.stats.samples as f64) < share * off.stats.samples as f64,
                    "{name} {p:?}: skipping took {} of {} samples",
                    on.stats.samples,
                    off.stats.samples
                );
            }
        }
    }
}

/// For the record (`--ignored`): a 128³ frame at 256² with and without skipping, median of
/// five, on whatever adapter is found.
#[test]
#[ignore]
fn time_empty_space_skipping() {
    let Some(gpu) = gpu() else { return };
    let dims = [128; 3];
    let v = Volume::from_fn(Geometry::new(dims).unwrap(), VoxelType::U8, |i, j, k| {
        (255.0 * field(i, j, k, dims)).round() as f32
    });
    let (_, tf) = sparse_scene();
    for p in PROJECTIONS {
        let orbit = Orbit { azimuth: 30.0, elevation: 20.0, projection: p, ..Orbit::default() };
        let cam = Camera::orbit(v.geometry(), &orbit, 256, 256).unwrap();
        for skipping in [false, true] {
            let s = RenderSettings::new().with_ray_casting(|r| r.empty_space_skipping = skipping);
            let frame = FrameContext::new(&v, &cam, &tf, &s, None);
            let first = gpu.render_frame(&frame).unwrap();
            let mut times: Vec<f64> = (0..5)
                .map(|_| {
                    let t = std::time::Instant::now();
                    gpu.render_frame(&frame).unwrap();
                    t.elapsed().as_secs_f64() * 1e3
                })
                .collect();
            times.sort_by(f64::total_cmp);
            let t = std::time::Instant::now();
            render_with(&Cpu, &frame).unwrap();
            let cpu = t.elapsed().as_secs_f64() * 1e3;
            eprintln!(
                "{p:?} skipping {skipping}: gpu median {:.1} ms, {} samples, {} skipped (cpu {cpu:.1} ms)",
                times[2], first.stats.samples, first.stats.skipped
            );
        }
    }
}
