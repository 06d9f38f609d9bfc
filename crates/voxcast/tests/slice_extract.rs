//! Slices: axis slices are the voxel planes exactly; oblique slices through a linear field
//! reproduce the field; bad planes are refused.

use glam::DVec3;
use voxcast::composite::Background;
use voxcast::reslice::{extract_slice, SliceAxis, SliceError, SliceOptions, SlicePlane};
use voxcast::volume::{Geometry, VoxelType};
use voxcast::{TransferFunction, Volume};

fn noise_volume() -> Volume {
    let g = Geometry::with_spacing([7, 5, 6], [1.0, 0.5, 2.0]).unwrap();
    Volume::from_fn(g, VoxelType::U16, |i, j, k| {
        ((i * 7919 + j * 104_729 + k * 1299) % 1000) as f32
    })
}

#[test]
fn axis_slices_equal_the_voxel_planes() {
    let v = noise_volume();
    let [nx, ny, nz] = v.dims();
    let o = SliceOptions::default();
    let s = extract_slice(&v, &SlicePlane::Axis { axis: SliceAxis::Z, index: 4 }, &o).unwrap();
    assert_eq!((s.width(), s.height()), (nx, ny));
    for j in 0..ny {
        for i in 0..nx {
            assert_eq!(s.value(i, j), Some(v.value(i, j, 4)));
        }
    }
    let s = extract_slice(&v, &SlicePlane::Axis { axis: SliceAxis::Y, index: 2 }, &o).unwrap();
    assert_eq!((s.width(), s.height()), (nx, nz));
    assert!((0..nz).all(|k| (0..nx).all(|i| s.value(i, k) == Some(v.value(i, 2, k)))));
    let s = extract_slice(&v, &SlicePlane::Axis { axis: SliceAxis::X, index: 6 }, &o).unwrap();
    assert_eq!((s.width(), s.height()), (ny, nz));
    assert!((0..nz).all(|k| (0..ny).all(|j| s.value(j, k) == Some(v.value(6, j, k)))));
}

/// f = 2x − 3y + 0.5z + 10 in world coordinates, on a grid with anisotropic spacing, an
/// origin and a rotated, non-axis direction.
fn linear_field() -> (Volume, impl Fn(DVec3) -> f64) {
    let (c, s) = (0.6f64, 0.8f64);
    let g = Geometry::with_spacing([12, 10, 9], [1.0, 1.5, 0.75])
        .unwrap()
        .with_origin([-3.0, 2.0, 1.0])
        .unwrap()
        .with_direction([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        .unwrap();
    let f = |p: DVec3| 2.0 * p.x - 3.0 * p.y + 0.5 * p.z + 10.0;
    let gg = g.clone();
    let v = Volume::from_fn(g, VoxelType::F32, move |i, j, k| {
        f(gg.world_from_voxel(DVec3::new(i as f64, j as f64, k as f64))) as f32
    });
    (v, f)
}

#[test]
fn oblique_slices_reproduce_a_linear_field() {
    let (v, f) = linear_field();
    let centre = v.geometry().world_center();
    for normal in
        [DVec3::new(1.0, 2.0, 3.0), DVec3::new(-0.3, 0.1, 1.0), DVec3::X, DVec3::new(1.0, 1.0, 0.0)]
    {
        let plane = SlicePlane::Oblique { origin: centre + DVec3::new(0.4, -0.2, 0.1), normal };
        let s = extract_slice(&v, &plane, &SliceOptions::default()).unwrap();
        let mut inside = 0;
        for y in 0..s.height() {
            for x in 0..s.width() {
                let p = s.world_position(x, y);
                // Every pixel centre lies in the plane.
                let d = (p - centre - DVec3::new(0.4, -0.2, 0.1)).dot(normal.normalize());
                assert!(d.abs() < 1e-9);
                if let Some(value) = s.value(x, y) {
                    inside += 1;
                    assert!(
                        (value as f64 - f(p)).abs() < 1e-3,
                        "{normal}: ({x}, {y}) {value} vs {}",
                        f(p)
                    );
                } else {
                    let q = v.geometry().voxel_from_world(p);
                    let hi = v.dims().map(|n| (n - 1) as f64);
                    assert!(
                        (0..3).any(|a| q[a] < -1e-7 || q[a] > hi[a] + 1e-7),
                        "{q} marked outside"
                    );
                }
            }
        }
        assert!(inside > 20, "{normal}: only {inside} pixels inside");
    }
}

#[test]
fn an_oblique_plane_along_z_through_a_voxel_plane_is_the_axis_slice() {
    let v = noise_volume();
    let origin = v.geometry().world_from_voxel(DVec3::new(0.0, 0.0, 3.0));
    let s = extract_slice(
        &v,
        &SlicePlane::Oblique { origin, normal: DVec3::Z },
        &SliceOptions { spacing_px: Some(0.5), size: None },
    )
    .unwrap();
    // Spacing 1 × 0.5 voxels: columns every half voxel of i, rows every voxel of j.
    assert_eq!((s.width(), s.height()), (13, 5));
    for j in 0..5 {
        for i in 0..7 {
            let got = s.value(2 * i, j).unwrap();
            assert!((got - v.value(i, j, 3)).abs() < 1e-3, "({i}, {j}): {got}");
        }
    }
}

#[test]
fn colouring_by_a_transfer_function_composites_over_the_background() {
    let (v, _) = linear_field();
    let plane = SlicePlane::Axis { axis: SliceAxis::Z, index: 0 };
    let s = extract_slice(&v, &plane, &SliceOptions { size: Some((30, 20)), spacing_px: None })
        .unwrap();
    let r = v.value_range();
    let tf =
        TransferFunction::from_json_str(r#"{"color": [[0, 1, 0, 0]], "opacity": [[0, 0.25]]}"#, &r)
            .unwrap();
    let img = s.classify(&tf, Background::Color(glam::Vec3::new(0.0, 0.0, 1.0)));
    assert_eq!((img.width(), img.height()), (30, 20));
    let p = img.pixel(15, 10);
    assert!((p - glam::Vec4::new(0.25, 0.0, 0.75, 1.0)).length() < 1e-6, "{p}");
    // With a size, the edge pixels lie half a voxel outside the bounds: background.
    assert_eq!(img.pixel(0, 0), glam::Vec4::new(0.0, 0.0, 1.0, 1.0));
    assert!(s.value(0, 0).is_none());
}

#[test]
fn bad_planes_are_refused() {
    let v = noise_volume();
    let o = SliceOptions::default();
    let err =
        extract_slice(&v, &SlicePlane::Axis { axis: SliceAxis::Z, index: 6 }, &o).unwrap_err();
    assert_eq!(err, SliceError::IndexOutOfRange { axis: SliceAxis::Z, index: 6, len: 6 });
    let zero = SlicePlane::Oblique { origin: DVec3::ZERO, normal: DVec3::ZERO };
    assert!(matches!(extract_slice(&v, &zero, &o), Err(SliceError::BadNormal(_))));
    let away = SlicePlane::Oblique { origin: DVec3::new(0.0, 0.0, 100.0), normal: DVec3::Z };
    assert_eq!(extract_slice(&v, &away, &o), Err(SliceError::MissesVolume));
    // Touching the bounds is not missing them.
    let touch = SlicePlane::Oblique { origin: DVec3::ZERO, normal: DVec3::Z };
    assert!(extract_slice(&v, &touch, &o).is_ok());
}
