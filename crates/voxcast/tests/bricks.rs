//! The brick path gives the whole-volume image: every mode, orthographic and perspective
//! views from all eight octants, an eye inside the volume, jitter, crop boxes and clip
//! planes, uneven bricks and bricks of one cell — compared as 16-bit output (at most 2/65535
//! per channel), on float and 16-bit data so that a brick that restarted the sample lattice
//! at its own entry would show. A colour-by-brick frame shows the visibility order.

use glam::{DVec3, Vec3};
use voxcast::camera::{Camera, Orbit, Projection};
use voxcast::classify::{ColorPoint, OpacityPoint, TransferFunction};
use voxcast::render::bricks::{brick_colour, visibility_order};
use voxcast::render::raycast::RaySpace;
use voxcast::render::{
    render, Bricking, Clip, CropBox, IsoSurface, Mode, Plane, RenderError, RenderSettings,
};
use voxcast::shade::BlinnPhong;
use voxcast::volume::{BrickError, BrickGrid};
use voxcast::{Volume, VoxelType};

mod parts;

use parts::{field, levels, transfer};

/// The largest difference in 16-bit levels between the whole and the brick path.
fn brick_difference(
    volume: &Volume,
    camera: &Camera,
    settings: &RenderSettings,
    size: usize,
) -> u16 {
    let tf = transfer();
    let (whole, a) = render(volume, camera, &tf, settings).unwrap();
    let bricked =
        settings.clone().with_ray_casting(|r| r.bricks = Some(Bricking { size, tint: false }));
    let (parts, b) = render(volume, camera, &tf, &bricked).unwrap();
    assert!(a.samples > 0, "no samples");
    assert!(b.samples >= a.samples.min(1), "no brick samples");
    let (x, y) = (levels(&whole), levels(&parts));
    x.iter().zip(&y).map(|(p, q)| p.abs_diff(*q)).max().unwrap_or(0)
}

fn modes() -> Vec<(&'static str, RenderSettings)> {
    let plain = RenderSettings { early_ray_termination: 1.0, ..RenderSettings::default() };
    let shaded = RenderSettings { shading: Some(BlinnPhong::default()), ..plain.clone() };
    let iso = vec![
        IsoSurface { value: 300.0, rgb: Vec3::new(0.3, 0.6, 1.0), alpha: 0.4 },
        IsoSurface { value: 700.0, rgb: Vec3::new(1.0, 0.8, 0.3), alpha: 1.0 },
    ];
    vec![
        ("dvr", plain.clone()),
        ("dvr shaded", shaded.clone()),
        (
            "dvr back to front",
            RenderSettings { order: voxcast::Order::BackToFront, ..plain.clone() },
        ),
        (
            "dvr pre-integrated",
            plain.clone().with_mode(Mode::Dvr(voxcast::render::Classification::PreIntegrated)),
        ),
        ("iso", shaded.clone().with_mode(Mode::Iso(iso))),
        ("mip", plain.clone().with_mode(Mode::Mip)),
        ("minip", plain.clone().with_mode(Mode::Minip)),
        ("average", plain.clone().with_mode(Mode::Average)),
        ("lmip", plain.clone().with_mode(Mode::Lmip { threshold: 450.0 })),
    ]
}

fn octants(projection: Projection, dolly: f64) -> Vec<Orbit> {
    let mut out = Vec::new();
    for azimuth in [35.0, 125.0, 215.0, 305.0] {
        for elevation in [-30.0, 30.0] {
            out.push(Orbit { azimuth, elevation, projection, dolly, ..Orbit::default() });
        }
    }
    out
}

#[test]
fn every_mode_equals_the_whole_volume_from_every_octant() {
    let volume = field([21, 18, 15], VoxelType::F32);
    let mut views = octants(Projection::Orthographic, 1.0);
    views.extend(octants(Projection::Perspective, 1.0));
    for (name, settings) in modes() {
        for (v, orbit) in views.iter().enumerate() {
            let camera = Camera::orbit(volume.geometry(), orbit, 40, 36).unwrap();
            let d = brick_difference(&volume, &camera, &settings, 6);
            assert!(d <= 2, "{name}, view {v} ({orbit:?}): {d}/65535");
        }
    }
}

#[test]
fn an_eye_inside_the_volume_and_on_a_split_plane() {
    let volume = field([25, 25, 25], VoxelType::U16);
    for (name, settings) in modes() {
        for orbit in octants(Projection::Perspective, 4.0) {
            let camera = Camera::orbit(volume.geometry(), &orbit, 32, 32).unwrap();
            assert!(camera.eye().is_some());
            // Bricks of 6 cells put the centre (12, 12, 12) on split planes; 5 do not.
            for size in [5, 6] {
                let d = brick_difference(&volume, &camera, &settings, size);
                assert!(d <= 2, "{name}, eye inside, {orbit:?}, bricks of {size}: {d}/65535");
            }
        }
    }
}

#[test]
fn jitter_crop_and_clip_planes_and_uneven_bricks() {
    let volume = field([23, 17, 13], VoxelType::F32);
    let crop = Clip {
        crop: Some(CropBox { lo: [3.3, 1.0, 2.5], hi: [19.0, 15.2, 12.0] }),
        planes: vec![],
    };
    let plane = Clip {
        crop: None,
        planes: vec![Plane {
            point: volume.geometry().world_center(),
            normal: DVec3::new(1.0, 0.4, -0.3),
        }],
    };
    let orbit = Orbit { azimuth: 40.0, elevation: 25.0, ..Orbit::default() };
    let perspective = Orbit { projection: Projection::Perspective, ..orbit };
    for (name, settings) in modes() {
        for (what, clip, jitter) in [
            ("jitter", Clip::default(), true),
            ("crop", crop.clone(), false),
            ("plane", plane.clone(), true),
        ] {
            let s = RenderSettings { clip: clip.clone(), jitter, ..settings.clone() };
            for o in [orbit, perspective] {
                let camera = Camera::orbit(volume.geometry(), &o, 36, 30).unwrap();
                for size in [4, 7, 100] {
                    let d = brick_difference(&volume, &camera, &s, size);
                    assert!(
                        d <= 2,
                        "{name}, {what}, {:?}, bricks of {size}: {d}/65535",
                        o.projection
                    );
                }
            }
        }
    }
}

#[test]
fn bricks_of_one_cell() {
    let volume = field([7, 6, 5], VoxelType::F32);
    for (name, settings) in modes() {
        for orbit in [
            Orbit { azimuth: 20.0, elevation: 15.0, ..Orbit::default() },
            Orbit {
                azimuth: 200.0,
                elevation: -40.0,
                projection: Projection::Perspective,
                ..Orbit::default()
            },
        ] {
            let camera = Camera::orbit(volume.geometry(), &orbit, 24, 24).unwrap();
            let d = brick_difference(&volume, &camera, &settings, 1);
            assert!(d <= 2, "{name}, one-cell bricks, {orbit:?}: {d}/65535");
        }
    }
}

/// A nearly opaque TF: the first sample of every ray hides the rest, so with each brick
/// tinted, a pixel shows the colour of the brick that owns its ray's first sample — and a
/// wrong visibility order would show one behind it.
#[test]
fn colour_by_brick_shows_the_nearest_brick_from_every_octant() {
    let volume = field([17, 17, 17], VoxelType::F32);
    let opaque = TransferFunction::new(
        vec![ColorPoint { value: 0.0, rgb: [1.0, 1.0, 1.0] }],
        vec![OpacityPoint { value: 0.0, alpha: 1.0 }],
    )
    .unwrap();
    let grid = BrickGrid::new(volume.dims(), 5).unwrap();
    let settings = RenderSettings { early_ray_termination: 1.0, ..RenderSettings::default() }
        .with_ray_casting(|r| r.bricks = Some(Bricking { size: 5, tint: true }));
    let mut views = octants(Projection::Orthographic, 1.0);
    views.extend(octants(Projection::Perspective, 1.0));
    views.extend(octants(Projection::Perspective, 4.0));
    for orbit in views {
        let camera = Camera::orbit(volume.geometry(), &orbit, 32, 32).unwrap();
        let (image, _) = render(&volume, &camera, &opaque, &settings).unwrap();
        let space = RaySpace::new(volume.geometry(), settings.step, &Clip::default());
        let order = visibility_order(&grid, &camera, volume.geometry());
        assert_eq!(order.len(), grid.len());
        let mut hit = 0;
        for y in 0..32 {
            for x in 0..32 {
                let pixel = image.pixels()[y * 32 + x];
                let Some(segment) = space.clip(&camera.ray(x, y)) else { continue };
                let p = segment.start;
                let index: [usize; 3] = std::array::from_fn(|a| grid.owner_along(a, p[a] as f64));
                let want = brick_colour(&grid.brick(index));
                let got = pixel.truncate();
                assert!(
                    (got - want).abs().max_element() < 1e-4,
                    "{orbit:?} pixel ({x}, {y}): {got} not brick {index:?}'s {want}"
                );
                hit += 1;
            }
        }
        assert!(hit > 100, "{orbit:?}: {hit} rays hit");
    }
}

#[test]
fn a_brick_of_no_cells_is_refused() {
    let volume = field([8, 8, 8], VoxelType::U8);
    let camera = Camera::orbit(volume.geometry(), &Orbit::default(), 8, 8).unwrap();
    let s = RenderSettings::default()
        .with_ray_casting(|r| r.bricks = Some(Bricking { size: 0, tint: false }));
    match render(&volume, &camera, &transfer(), &s) {
        Err(RenderError::Bricks(BrickError::ZeroSize)) => {}
        other => panic!("expected a refusal, got {:?}", other.map(|r| r.1)),
    }
}

/// Ray packets take a brick's samples as the scalar path does: bitwise the same partial
/// images, so the brick path with packets is the scalar one, and within 2/65535 of the whole.
#[test]
fn packets_in_bricks_match_the_scalar_path_bitwise() {
    let (volume, tf) = voxcast_testkit::marschner_lobb(40, VoxelType::U8);
    let plain = RenderSettings { early_ray_termination: 1.0, ..RenderSettings::default() };
    let shaded = RenderSettings { shading: Some(BlinnPhong::default()), ..plain.clone() };
    for settings in [plain, shaded] {
        for orbit in [
            Orbit { azimuth: 30.0, elevation: 20.0, ..Orbit::default() },
            Orbit {
                azimuth: 210.0,
                elevation: -35.0,
                projection: Projection::Perspective,
                ..Orbit::default()
            },
            Orbit {
                azimuth: 100.0,
                elevation: 10.0,
                projection: Projection::Perspective,
                dolly: 4.0,
                ..Orbit::default()
            },
        ] {
            let camera = Camera::orbit(volume.geometry(), &orbit, 64, 64).unwrap();
            for size in [8, 13] {
                let bricks = Some(Bricking { size, tint: false });
                let on = settings
                    .clone()
                    .with_ray_casting(|r| (r.bricks, r.ray_packets) = (bricks, true));
                let off = settings
                    .clone()
                    .with_ray_casting(|r| (r.bricks, r.ray_packets) = (bricks, false));
                let (a, _) = render(&volume, &camera, &tf, &on).unwrap();
                let (b, _) = render(&volume, &camera, &tf, &off).unwrap();
                assert!(
                    voxcast_testkit::bits(&a) == voxcast_testkit::bits(&b),
                    "{orbit:?}, bricks of {size}: packets differ from the scalar path"
                );
                let (whole, _) = render(&volume, &camera, &tf, &settings).unwrap();
                let d = levels(&whole)
                    .iter()
                    .zip(&levels(&a))
                    .map(|(p, q)| p.abs_diff(*q))
                    .max()
                    .unwrap();
                assert!(d <= 2, "{orbit:?}, bricks of {size}: {d}/65535");
            }
        }
    }
}
