//! `voxcast isosurface` and `voxcast voxelize` end to end: meshes in every format, the SDF
//! of a mesh meshed back, and bad input as one-line errors with exit code 2.

mod common;
use common::{ok, refused, voxcast};
use voxcast_testkit::scratch;

use std::path::Path;

use voxcast::mesh::{marching_cubes, IsoOptions};
use voxcast_io::mesh::read_mesh;
use voxcast_io::{Limits, RawOptions};

#[test]
fn isosurfaces_in_every_format() {
    let dir = scratch("iso");
    for name in ["s.ply", "s.obj", "s.stl"] {
        let out = dir.join(name);
        ok(&voxcast(&[
            "isosurface",
            "phantom:sphere:32:f32",
            "--iso",
            "10",
            "-o",
            out.to_str().unwrap(),
        ]));
        let m = read_mesh(&out, &Limits::default()).unwrap();
        assert!(m.is_closed(), "{name}");
        let area = m.area();
        let exact = 4.0 * std::f64::consts::PI * 100.0;
        assert!((area - exact).abs() / exact < 0.01, "{name}: {area}");
    }
    let out = dir.join("a.ply");
    ok(&voxcast(&[
        "isosurface",
        "phantom:shepp-logan:24",
        "--iso",
        "0.5",
        "--cap",
        "--ascii",
        "-o",
        out.to_str().unwrap(),
    ]));
    assert!(std::fs::read(&out).unwrap().starts_with(b"ply\nformat ascii 1.0\n"));
}

#[test]
fn a_voxelized_mesh_meshes_back() {
    let dir = scratch("vox");
    let sphere = dir.join("s.ply");
    ok(&voxcast(&[
        "isosurface",
        "phantom:sphere:32:f32",
        "--iso",
        "9",
        "-o",
        sphere.to_str().unwrap(),
    ]));
    let nrrd = dir.join("s.nrrd");
    ok(&voxcast(&[
        "voxelize",
        sphere.to_str().unwrap(),
        "--dims",
        "30",
        "-o",
        nrrd.to_str().unwrap(),
    ]));
    let v = voxcast_io::open_volume(nrrd.to_str().unwrap(), &RawOptions::default()).unwrap();
    assert_eq!(v.dims(), [30, 30, 30]);
    let h = v.geometry().spacing()[0];
    let m = marching_cubes(&v, 0.0, &IsoOptions::default()).unwrap();
    assert!(m.is_closed());
    let c = glam::DVec3::splat(15.5);
    for p in m.positions() {
        let r = (glam::Vec3::from(*p).as_dvec3() - c).length();
        assert!((r - 9.0).abs() < h, "vertex at radius {r} (voxel {h})");
    }
    // Raw output: the dims go into the name, and voxcast reads it back by that name.
    let raw = dir.join("c.raw");
    ok(&voxcast(&[
        "voxelize",
        sphere.to_str().unwrap(),
        "--dims",
        "20",
        "--mode",
        "coverage",
        "--padding",
        "1",
        "-o",
        raw.to_str().unwrap(),
    ]));
    let named = dir.join("c_20x20x20_float32.raw");
    let v = voxcast_io::open_volume(named.to_str().unwrap(), &RawOptions::default()).unwrap();
    assert_eq!((v.value_range().min, v.value_range().max), (0.0, 1.0));
    assert_eq!(v.value(10, 10, 10), 1.0);
}

#[test]
fn bad_input_is_one_line_errors() {
    let dir = scratch("bad");
    let out = dir.join("x.ply");
    let o = out.to_str().unwrap();
    refused(
        &["isosurface", "phantom:sphere:16", "--iso", "1000", "-o", o],
        "outside the data range",
    );
    refused(
        &[
            "isosurface",
            "phantom:sphere:16",
            "--iso",
            "3",
            "-o",
            dir.join("x.vtk").to_str().unwrap(),
        ],
        ".ply",
    );
    let broken = dir.join("broken.stl");
    std::fs::write(&broken, b"solid x\n facet normal 0 0 1\n outer loop\n vertex 0 0 0\n").unwrap();
    refused(
        &[
            "voxelize",
            broken.to_str().unwrap(),
            "--dims",
            "16",
            "-o",
            dir.join("v.nrrd").to_str().unwrap(),
        ],
        "endsolid",
    );
    let truncated = dir.join("t.ply");
    std::fs::write(&truncated, b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n\0\0").unwrap();
    refused(
        &[
            "voxelize",
            truncated.to_str().unwrap(),
            "--dims",
            "16",
            "-o",
            dir.join("v.nrrd").to_str().unwrap(),
        ],
        "holds",
    );
    refused(
        &[
            "voxelize",
            Path::new("missing.obj").to_str().unwrap(),
            "--dims",
            "16",
            "-o",
            dir.join("v.nrrd").to_str().unwrap(),
        ],
        "missing.obj",
    );
    assert!(!out.exists());
}
