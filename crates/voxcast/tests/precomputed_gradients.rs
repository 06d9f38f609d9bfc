//! Precomputed gradients (`Gradients::Precomputed`, and `Auto` where it chooses them):
//! shaded DVR takes each sample's nearest voxel's quantised normal instead of the gradient
//! at the sample.
//!
//! What must hold, and the tolerances:
//! - the packet kernel and the scalar path give bitwise the same image, and so do 1 and 2
//!   threads (every pixel is independent of the others);
//! - unshaded frames are bitwise those of on-the-fly gradients (the option changes shading
//!   only), and on-the-fly frames are bitwise as before (their path is not touched);
//! - the shaded picture differs from the on-the-fly one by at most a stated bound in 8-bit
//!   levels of RGB: here mean ≤ 1.5 and max ≤ 48 on the Marschner–Lobb phantom 64³ (measured:
//!   mean 1.0–1.2, max 31–37, orthographic and perspective, uniform and DDA);
//!   docs/conventions.md, "Precomputed gradients", states the bound for real data, mean ≤ 2.5
//!   and max ≤ 140 (measured on ML 256³, tooth and walnut at 512²: mean 0.55–1.28, max 26–99);
//! - each voxel's stored normal is within 0.6° of its central-difference direction;
//! - the volume keeps one set of normals, built once, reused by later frames;
//! - `Auto` is precomputed for orthographic views within the budget, on the fly otherwise.

use glam::Vec3;
use voxcast::camera::{Camera, Orbit, Projection};
use voxcast::classify::TransferFunction;
use voxcast::render::{ray_packets_available, render, Gradients, Mode, RenderSettings, Traversal};
use voxcast::shade::normal::{decode, NO_NORMAL};
use voxcast::shade::BlinnPhong;
use voxcast::volume::{EncodedNormals, Geometry};
use voxcast::{Image, Volume, VoxelType};

use voxcast_testkit::{bits, marschner_lobb, with_threads};

fn camera(volume: &Volume, projection: Projection, size: usize) -> Camera {
    let orbit = Orbit { azimuth: 30.0, elevation: 20.0, projection, ..Orbit::default() };
    Camera::orbit(volume.geometry(), &orbit, size, size).unwrap()
}

fn shaded(gradients: Gradients) -> RenderSettings {
    RenderSettings { shading: Some(BlinnPhong::default()), ..RenderSettings::default() }
        .with_ray_casting(|r| r.gradients = gradients)
}

fn draw(volume: &Volume, camera: &Camera, tf: &TransferFunction, s: &RenderSettings) -> Image {
    render(volume, camera, tf, s).unwrap().0
}

/// Mean and max difference in 8-bit levels over the RGB of every pixel.
fn levels(a: &Image, b: &Image) -> (f64, f64) {
    let (a, b) = (a.to_rgba8(), b.to_rgba8());
    let (mut sum, mut max, mut n) = (0.0, 0.0f64, 0usize);
    for (p, q) in a.chunks(4).zip(b.chunks(4)) {
        for c in 0..3 {
            let d = (p[c] as f64 - q[c] as f64).abs();
            sum += d;
            max = max.max(d);
            n += 1;
        }
    }
    (sum / n as f64, max)
}

#[test]
fn packets_and_threads_give_bitwise_the_same_image() {
    if !ray_packets_available() {
        println!("notice: this CPU has no AVX2; both runs take the scalar path");
    }
    for ty in [VoxelType::U8, VoxelType::U16] {
        let (volume, tf) = marschner_lobb(48, ty);
        for projection in [Projection::Orthographic, Projection::Perspective] {
            let cam = camera(&volume, projection, 64);
            let s = shaded(Gradients::Precomputed);
            let what = format!("{ty:?} {projection:?}");
            let on = with_threads(1, || draw(&volume, &cam, &tf, &s));
            let off =
                draw(&volume, &cam, &tf, &s.clone().with_ray_casting(|r| r.ray_packets = false));
            let two = with_threads(2, || draw(&volume, &cam, &tf, &s));
            assert!(bits(&on) == bits(&off), "{what}: packets differ from the scalar path");
            assert!(bits(&on) == bits(&two), "{what}: 1 and 2 threads differ");
            // It is precomputed shading, not the on-the-fly one.
            let fly = draw(&volume, &cam, &tf, &shaded(Gradients::OnTheFly));
            assert!(bits(&on) != bits(&fly), "{what}: the same as on the fly");
        }
    }
}

#[test]
fn the_picture_stays_within_the_stated_bound_of_on_the_fly() {
    let (volume, tf) = marschner_lobb(64, VoxelType::U8);
    let mut report = vec![];
    for projection in [Projection::Orthographic, Projection::Perspective] {
        let cam = camera(&volume, projection, 128);
        let fly = draw(&volume, &cam, &tf, &shaded(Gradients::OnTheFly));
        for traversal in [Traversal::Uniform, Traversal::Dda] {
            let s = shaded(Gradients::Precomputed).with_ray_casting(|r| r.traversal = traversal);
            let fly_t = if traversal == Traversal::Uniform {
                fly.clone()
            } else {
                let t = shaded(Gradients::OnTheFly).with_ray_casting(|r| r.traversal = traversal);
                draw(&volume, &cam, &tf, &t)
            };
            let pre = draw(&volume, &cam, &tf, &s);
            let (mean, max) = levels(&pre, &fly_t);
            report.push(format!("{projection:?} {traversal}: mean {mean:.2}, max {max}"));
            assert!(mean <= 1.5 && max <= 48.0, "{projection:?} {traversal}: {mean} / {max}");
            assert!(mean > 0.0, "{projection:?} {traversal}: no difference at all");
        }
    }
    println!("precomputed vs on-the-fly, 8-bit levels: {}", report.join("; "));
}

#[test]
fn unshaded_frames_do_not_depend_on_the_option() {
    let (volume, tf) = marschner_lobb(40, VoxelType::U8);
    let cam = camera(&volume, Projection::Orthographic, 48);
    let plain = |g: Gradients| RenderSettings::default().with_ray_casting(|r| r.gradients = g);
    let reference = draw(&volume, &cam, &tf, &plain(Gradients::OnTheFly));
    for g in [Gradients::Precomputed, Gradients::Auto] {
        assert!(bits(&draw(&volume, &cam, &tf, &plain(g))) == bits(&reference), "{g}");
    }
    let mip = |g: Gradients| RenderSettings { mode: Mode::Mip, ..plain(g) };
    let reference = draw(&volume, &cam, &tf, &mip(Gradients::OnTheFly));
    assert!(bits(&draw(&volume, &cam, &tf, &mip(Gradients::Auto))) == bits(&reference));
    assert!(!volume.has_encoded_normals(), "unshaded frames built normals");
}

#[test]
fn auto_chooses_by_the_budget_and_the_projection() {
    let (volume, tf) = marschner_lobb(40, VoxelType::U16);
    let ortho = camera(&volume, Projection::Orthographic, 48);
    let persp = camera(&volume, Projection::Perspective, 48);
    let need = EncodedNormals::bytes_for(volume.geometry());
    assert_eq!(need, (40 * 40 * 40 + 1) * 2);
    let auto =
        |budget: u64| shaded(Gradients::Auto).with_ray_casting(|r| r.gradient_budget = budget);
    for cam in [&ortho, &persp] {
        let fly = bits(&draw(&volume, cam, &tf, &shaded(Gradients::OnTheFly)));
        let pre = bits(&draw(&volume, cam, &tf, &shaded(Gradients::Precomputed)));
        let within = bits(&draw(&volume, cam, &tf, &auto(need)));
        let over = bits(&draw(&volume, cam, &tf, &auto(need - 1)));
        assert!(over == fly, "over the budget: on the fly");
        if std::ptr::eq(cam, &ortho) {
            assert!(within == pre, "orthographic within the budget: precomputed");
        } else {
            assert!(within == fly, "perspective: on the fly");
        }
    }
}

#[test]
fn the_volume_keeps_one_set_of_normals() {
    let (volume, tf) = marschner_lobb(32, VoxelType::U8);
    assert!(!volume.has_encoded_normals());
    let cam = camera(&volume, Projection::Orthographic, 32);
    let s = shaded(Gradients::Precomputed);
    let first = draw(&volume, &cam, &tf, &s);
    assert!(volume.has_encoded_normals());
    let world = glam::Mat3::IDENTITY;
    // Another view reuses them: the same picture as a fresh volume's, the same set kept.
    let other = camera(&volume, Projection::Perspective, 32);
    let again = draw(&volume, &other, &tf, &s);
    let fresh = marschner_lobb(32, VoxelType::U8).0;
    assert!(bits(&again) == bits(&draw(&fresh, &other, &tf, &s)));
    assert!(bits(&first) == bits(&draw(&volume, &cam, &tf, &s)));
    // Asked for other inputs, the set is replaced (one kept), not added to.
    let a = volume.encoded_normals(world, 0.5);
    let b = volume.encoded_normals(world, 0.5);
    assert!(std::sync::Arc::ptr_eq(&a, &b), "built twice for the same inputs");
    let c = volume.encoded_normals(world, 0.25);
    assert!(!std::sync::Arc::ptr_eq(&a, &c));
    assert_eq!(c.bytes(), EncodedNormals::bytes_for(volume.geometry()));
}

#[test]
fn each_voxel_normal_is_within_0_6_degree_of_its_gradient() {
    // A sphere's field: the gradient at voxel (i, j, k) points along (i, j, k) − c, and
    // central differences of this quadratic field are exact.
    let n = 33;
    let c = 16.0f32;
    let volume = Volume::from_fn(Geometry::new([n, n, n]).unwrap(), VoxelType::F32, |i, j, k| {
        Vec3::new(i as f32 - c, j as f32 - c, k as f32 - c).length_squared()
    });
    let normals = volume.encoded_normals(glam::Mat3::IDENTITY, 1e-3);
    let mut worst = 0.0f32;
    for k in 1..n - 1 {
        for j in 1..n - 1 {
            for i in 1..n - 1 {
                let index = normals.indices()[i + n * j + n * n * k];
                let d = Vec3::new(i as f32 - c, j as f32 - c, k as f32 - c);
                if d == Vec3::ZERO {
                    assert_eq!(index, NO_NORMAL, "the centre's gradient vanishes");
                    continue;
                }
                let got = decode(index).expect("a normal");
                let want = d.normalize();
                let want = if want.z < 0.0 { -want } else { want };
                let angle = got.cross(want).length().atan2(got.dot(want)).to_degrees();
                worst = worst.max(angle);
            }
        }
    }
    println!("worst normal error: {worst:.3}°");
    assert!(worst < 0.6, "worst normal error {worst}°");
}
