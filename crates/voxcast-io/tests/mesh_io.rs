//! Mesh files: writers read back by our readers, every truncation an error (never a panic),
//! counts that the file cannot hold refused before allocating, and marching cubes on the
//! tooth closed at several iso values.

use std::path::Path;

use voxcast::mesh::{marching_cubes, Boundary, IsoOptions, TriangleMesh};
use voxcast::phantom::Phantom;
use voxcast::volume::VoxelType;
use voxcast_io::mesh::{obj, ply, read_mesh, stl, write_mesh, MeshFormat};
use voxcast_io::{IoError, Limits, RawOptions};
use voxcast_testkit::{data_dir, scratch};

fn sphere_mesh() -> TriangleMesh {
    let v = Phantom::Sphere.generate(16, VoxelType::F32).unwrap();
    marching_cubes(&v, 5.2, &IsoOptions::default()).unwrap()
}

fn tetrahedron() -> TriangleMesh {
    let p = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.5]];
    TriangleMesh::new(p, vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]).unwrap()
}

#[test]
fn writers_round_trip_through_the_readers() {
    let dir = scratch("round");
    let m = sphere_mesh();
    for (name, format) in [
        ("b.ply", MeshFormat::PlyBinary),
        ("a.ply", MeshFormat::PlyAscii),
        ("m.obj", MeshFormat::Obj),
        ("m.stl", MeshFormat::Stl),
    ] {
        let path = dir.join(name);
        write_mesh(&path, &m, format).unwrap();
        let back = read_mesh(&path, &Limits::default()).unwrap();
        assert_eq!(back.triangles().len(), m.triangles().len(), "{name}");
        assert!(back.is_closed() && back.is_consistently_oriented(), "{name}");
        assert!((back.area() - m.area()).abs() < 1e-9 * m.area(), "{name}");
        if format != MeshFormat::Stl {
            // Shortest round-trip numbers and binary floats: the same vertices exactly.
            assert_eq!(back.positions(), m.positions(), "{name}");
            assert_eq!(back.triangles(), m.triangles(), "{name}");
        } else {
            assert_eq!(back.positions().len(), m.positions().len(), "welded STL");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn big_endian_ply_with_extra_elements_and_quads() {
    let dir = scratch("be");
    let mut bytes = b"ply\nformat binary_big_endian 1.0\ncomment a square\nelement vertex 4\nproperty double x\nproperty float y\nproperty float z\nproperty uchar red\nelement material 1\nproperty list uchar int ids\nelement face 1\nproperty uchar flags\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    for (x, y) in [(0.0f64, 0.0f32), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
        bytes.extend(x.to_be_bytes());
        bytes.extend(y.to_be_bytes());
        bytes.extend(2.5f32.to_be_bytes());
        bytes.push(200);
    }
    bytes.extend([2]);
    bytes.extend(7i32.to_be_bytes());
    bytes.extend(8i32.to_be_bytes());
    bytes.extend([9, 4]);
    for i in 0..4i32 {
        bytes.extend(i.to_be_bytes());
    }
    let path = dir.join("q.ply");
    std::fs::write(&path, &bytes).unwrap();
    let m = read_mesh(&path, &Limits::default()).unwrap();
    assert_eq!(m.triangles(), &[[0, 1, 2], [0, 2, 3]]);
    assert_eq!(m.positions()[2], [1.0, 1.0, 2.5]);
    assert!((m.area() - 1.0).abs() < 1e-12);
    std::fs::remove_dir_all(&dir).unwrap();
}

fn encode(
    m: &TriangleMesh,
    f: impl Fn(&mut Vec<u8>, &TriangleMesh) -> std::io::Result<()>,
) -> Vec<u8> {
    let mut out = Vec::new();
    f(&mut out, m).unwrap();
    out
}

/// Parses every proper prefix of `bytes`; each must be an error when `must_fail(len)`, and
/// none may panic.
fn truncations(
    name: &str,
    bytes: &[u8],
    parse: impl Fn(&Path, &[u8]) -> Result<TriangleMesh, IoError>,
    must_fail: impl Fn(usize) -> bool,
) {
    let path = Path::new(name);
    assert!(parse(path, bytes).is_ok(), "{name}: the whole file must read");
    for len in 0..bytes.len() {
        let result =
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| parse(path, &bytes[..len])));
        let result = result.unwrap_or_else(|_| panic!("{name}: panicked at length {len}"));
        if must_fail(len) {
            assert!(
                result.is_err(),
                "{name}: a prefix of {len} of {} bytes was accepted",
                bytes.len()
            );
        }
    }
}

#[test]
fn every_truncated_file_is_an_error_not_a_panic() {
    let m = tetrahedron();
    let ply_bin = encode(&m, |w, m| ply::write_ply(w, m, false));
    truncations("t.ply", &ply_bin, ply::parse_ply, |_| true);
    let stl_bin = encode(&m, stl::write_stl);
    truncations("t.stl", &stl_bin, stl::parse_stl, |_| true);
    // Ascii: a cut inside the last number leaves a shorter number, which no reader can tell;
    // every cut before the last line is an error.
    let ply_ascii = encode(&m, |w, m| ply::write_ply(w, m, true));
    let last_line = ply_ascii[..ply_ascii.len() - 1].iter().rposition(|&b| b == b'\n').unwrap();
    truncations("a.ply", &ply_ascii, ply::parse_ply, |len| len <= last_line);
    let stl_ascii = ascii_stl(&m);
    let end = stl_ascii.windows(8).position(|w| w == b"endsolid").unwrap() + 8;
    truncations("a.stl", &stl_ascii, stl::parse_stl, |len| len < end);
    // OBJ has no counts: a cut at a line end is a valid smaller file. It must never panic.
    let obj_text = encode(&m, obj::write_obj);
    truncations("t.obj", &obj_text, obj::parse_obj, |_| false);
}

fn ascii_stl(m: &TriangleMesh) -> Vec<u8> {
    let mut s = String::from("solid tetra\n");
    for t in m.triangles() {
        s.push_str("  facet normal 0 0 0\n    outer loop\n");
        for &i in t {
            let p = m.positions()[i as usize];
            s.push_str(&format!("      vertex {} {} {}\n", p[0], p[1], p[2]));
        }
        s.push_str("    endloop\n  endfacet\n");
    }
    s.push_str("endsolid tetra\n");
    s.into_bytes()
}

#[test]
fn ascii_stl_reads_and_welds() {
    let m = stl::parse_stl(Path::new("a.stl"), &ascii_stl(&tetrahedron())).unwrap();
    assert_eq!(m.positions().len(), 4);
    assert!(m.is_consistently_oriented());
}

#[test]
fn counts_the_file_cannot_hold_are_refused_before_allocating() {
    let huge = b"ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n\0\0\0\0";
    let err = ply::parse_ply(Path::new("h.ply"), huge).unwrap_err();
    assert!(matches!(err, IoError::Truncated { expected: 48_000_000_000, found: 4, .. }), "{err}");
    let mut stl_bytes = vec![0u8; 80];
    stl_bytes.extend(u32::MAX.to_le_bytes());
    let err = stl::parse_stl(Path::new("h.stl"), &stl_bytes).unwrap_err();
    assert!(matches!(err, IoError::Truncated { .. }), "{err}");
    let err = obj::parse_obj(Path::new("b.obj"), b"v 0 0 0\nv 1 0 0\nf 1 2 3\n").unwrap_err();
    assert!(err.to_string().contains("line 3"), "{err}");
    let bad = b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n0\n";
    assert!(ply::parse_ply(Path::new("x.ply"), bad).is_err());
}

#[test]
fn tooth_isosurfaces_are_closed() {
    let Some(data) = data_dir() else { return };
    let path = data.join("tooth/tooth_103x94x161_uint8.raw");
    let v = voxcast_io::open_volume(path.to_str().unwrap(), &RawOptions::default()).unwrap();
    assert_eq!(v.dims(), [103, 94, 161]);
    for iso in [40.0, 100.0, 150.5, 200.0] {
        let start = std::time::Instant::now();
        let m = marching_cubes(&v, iso, &IsoOptions { boundary: Boundary::Closed }).unwrap();
        let ms = start.elapsed().as_secs_f64() * 1e3;
        eprintln!(
            "tooth iso {iso}: {} vertices, {} triangles, {ms:.0} ms",
            m.positions().len(),
            m.triangles().len()
        );
        assert!(m.triangles().len() > 1000, "iso {iso}");
        let bad = m.edge_uses().values().filter(|&&n| n != 2).count();
        assert_eq!(bad, 0, "iso {iso}: {bad} edges not in exactly two triangles");
        assert!(m.is_consistently_oriented(), "iso {iso}");
        let smallest =
            (0..m.triangles().len()).map(|t| m.triangle_area(t)).fold(f64::INFINITY, f64::min);
        assert!(smallest > 1e-9, "iso {iso}: a triangle of area {smallest}");
    }
}
