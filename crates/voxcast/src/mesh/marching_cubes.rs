//! Marching cubes: the isosurface `f = iso` of a volume as an indexed triangle mesh.
//!
//! Lorensen & Cline, "Marching cubes: a high resolution 3D surface construction algorithm"
//! (SIGGRAPH 1987), with the face ambiguity resolved by the asymptotic decider (Nielson &
//! Hamann 1991); the case table and its source are described in the `table` module. Cells
//! are the cubes between eight voxel centres (node data, docs/conventions.md, "Grid").
//!
//! - A corner is *above* when its value is greater than the iso value, *below* otherwise.
//! - Each cut edge gets exactly one vertex, shared by the four cells around the edge, at the
//!   linear zero crossing `t = (iso − f_a)/(f_b − f_a)`, kept within `[δ, 1 − δ]` of the
//!   edge (δ = [`EDGE_MARGIN`]): so a corner equal to the iso value never collapses several
//!   vertices onto one point, and since vertices lie strictly inside distinct cube edges no
//!   three vertices of a cell are collinear — no triangle has zero area.
//! - Positions are in world space (`Geometry::world_from_voxel`: spacing, origin and
//!   direction applied); normals are `−∇f` (world space: `D^{-T}` times
//!   [`Sampler::axis_gradient`] of the trilinear field), so they point from the above side
//!   to the below side, and triangles are wound counter-clockwise around their normal.
//!   Where the gradient vanishes the normal is the area-weighted mean of the faces around
//!   the vertex.
//! - [`Boundary::Closed`] treats everything outside the bounds as below the iso value, which
//!   caps the surface where the volume's border cuts it (the caps lie δ voxel outside the
//!   bounds); [`Boundary::Open`] leaves it open there.
//!
//! Cells are visited slab by slab (z), with the vertex ids of two z layers of edges kept, so
//! memory beyond the mesh is O(nx·ny).

use glam::{DMat3, DVec3, Vec3};

use super::table::{case, corner_offset, edge_corners, face_corners, face_is_ambiguous, CENTRE};
use super::{MeshError, TriangleMesh};
use crate::sample::{Sampler, Trilinear, VoxelGrid};
use crate::volume::{Geometry, Voxel};
use crate::{with_voxels, Volume};

/// How far (in edge lengths) a vertex is kept from the ends of its edge.
pub const EDGE_MARGIN: f64 = 1e-3;

/// Value (relative to the iso value) given to corners outside the bounds under
/// [`Boundary::Closed`]: far below.
const OUTSIDE: f64 = -1e30;

const NONE: u32 = u32::MAX;

/// What happens where the surface meets the border of the volume.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Boundary {
    /// The surface ends at the bounds (open there).
    #[default]
    Open,
    /// Outside the bounds counts as below the iso value: the surface is capped there.
    Closed,
}

/// Options of [`marching_cubes`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IsoOptions {
    /// Open or capped at the border.
    pub boundary: Boundary,
}

/// The isosurface at `iso` of `volume`. `iso` must lie within the data range.
pub fn marching_cubes(
    volume: &Volume,
    iso: f64,
    options: &IsoOptions,
) -> Result<TriangleMesh, MeshError> {
    let r = volume.value_range();
    if !(iso.is_finite() && iso >= r.min && iso <= r.max) {
        return Err(MeshError::IsoOutsideRange { iso, min: r.min, max: r.max });
    }
    let g = volume.geometry();
    let mesh =
        with_voxels!(volume.data(), v => Marcher::new(VoxelGrid::new(v, g), g, iso, options).run());
    Ok(mesh)
}

/// The state of one extraction.
struct Marcher<'a, T> {
    grid: VoxelGrid<'a, T>,
    geometry: &'a Geometry,
    normal_from_axis: DMat3,
    iso: f64,
    /// 1 when the border is capped (cells reach one voxel outside), else 0.
    pad: isize,
    /// Edge layers: x and y edges at z = k and k + 1, z edges from k to k + 1.
    x_edges: [Vec<u32>; 2],
    y_edges: [Vec<u32>; 2],
    z_edges: Vec<u32>,
    /// Padded row length of the layers.
    row: usize,
    positions: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
    /// Vertices whose normal comes from the faces (capped or zero gradient).
    from_faces: Vec<u32>,
    triangles: Vec<[u32; 3]>,
}

impl<'a, T: Voxel> Marcher<'a, T> {
    fn new(grid: VoxelGrid<'a, T>, geometry: &'a Geometry, iso: f64, o: &IsoOptions) -> Self {
        let pad = isize::from(o.boundary == Boundary::Closed);
        let [nx, ny, _] = grid.dims();
        let row = nx + 2 * pad as usize;
        let layer = row * (ny + 2 * pad as usize);
        let d = geometry.world_from_voxel_linear()
            * DMat3::from_diagonal(1.0 / DVec3::from(geometry.spacing()));
        Marcher {
            grid,
            geometry,
            normal_from_axis: d.inverse().transpose(),
            iso,
            pad,
            x_edges: [vec![NONE; layer], vec![NONE; layer]],
            y_edges: [vec![NONE; layer], vec![NONE; layer]],
            z_edges: vec![NONE; layer],
            row,
            positions: Vec::new(),
            normals: Vec::new(),
            from_faces: Vec::new(),
            triangles: Vec::new(),
        }
    }

    /// Voxel value minus the iso value; [`OUTSIDE`] beyond the bounds.
    #[inline]
    fn relative(&self, p: [isize; 3]) -> f64 {
        let d = self.grid.dims();
        if (0..3).any(|a| p[a] < 0 || p[a] >= d[a] as isize) {
            return OUTSIDE;
        }
        self.grid.at(p[0] as usize, p[1] as usize, p[2] as usize) as f64 - self.iso
    }

    fn run(mut self) -> TriangleMesh {
        let d = self.grid.dims().map(|n| n as isize);
        let (lo, hi) = (-self.pad, d.map(|n| n - 2 + self.pad));
        for k in lo..=hi[2] {
            for j in lo..=hi[1] {
                for i in lo..=hi[0] {
                    self.cell([i, j, k]);
                }
            }
            self.advance_layer();
        }
        self.finish()
    }

    fn advance_layer(&mut self) {
        self.x_edges.swap(0, 1);
        self.y_edges.swap(0, 1);
        self.x_edges[1].fill(NONE);
        self.y_edges[1].fill(NONE);
        self.z_edges.fill(NONE);
    }

    /// Meshes the cell whose lower corner is voxel `p`.
    fn cell(&mut self, p: [isize; 3]) {
        let values: [f64; 8] = std::array::from_fn(|c| {
            let o = corner_offset(c);
            self.relative([p[0] + o[0] as isize, p[1] + o[1] as isize, p[2] + o[2] as isize])
        });
        let config = (0..8).fold(0u8, |m, c| m | (u8::from(values[c] > 0.0) << c));
        if config == 0 || config == 255 {
            return;
        }
        let face_bits = (0..6)
            .filter(|&f| face_is_ambiguous(config, f) && above_joined(&values, f))
            .fold(0u8, |m, f| m | 1 << f);
        let case = case(config as usize | (face_bits as usize) << 8);
        let centres: Vec<u32> =
            case.centres.iter().map(|ring| self.centre_vertex(p, ring, &values)).collect();
        for tri in &case.triangles {
            let v = tri.map(|e| match e.checked_sub(CENTRE) {
                Some(c) => centres[c as usize],
                None => self.edge_vertex(p, e as usize, &values),
            });
            self.triangles.push(v);
        }
    }

    /// A vertex at the mean of the vertices on the edges of `ring` (a loop that needs one).
    fn centre_vertex(&mut self, p: [isize; 3], ring: &[u8], values: &[f64; 8]) -> u32 {
        let ids: Vec<u32> = ring.iter().map(|&e| self.edge_vertex(p, e as usize, values)).collect();
        let sum: DVec3 =
            ids.iter().map(|&i| Vec3::from(self.positions[i as usize]).as_dvec3()).sum();
        let p_world = sum / ids.len() as f64;
        let p_voxel = self.geometry.voxel_from_world(p_world);
        let id = self.positions.len() as u32;
        self.positions.push(p_world.as_vec3().to_array());
        self.push_normal(id, p_voxel, false);
        id
    }

    /// The vertex on local edge `e` of the cell at `p`, made on first use.
    fn edge_vertex(&mut self, p: [isize; 3], e: usize, values: &[f64; 8]) -> u32 {
        let (a, b) = edge_corners(e);
        let axis = e / 4;
        let o = corner_offset(a);
        let q = [p[0] + o[0] as isize, p[1] + o[1] as isize, p[2] + o[2] as isize];
        let slot = (q[1] + self.pad) as usize * self.row + (q[0] + self.pad) as usize;
        let id = match axis {
            0 => self.x_edges[o[2]][slot],
            1 => self.y_edges[o[2]][slot],
            _ => self.z_edges[slot],
        };
        if id != NONE {
            return id;
        }
        let id = self.make_vertex(q, axis, values[a], values[b]);
        match axis {
            0 => self.x_edges[o[2]][slot] = id,
            1 => self.y_edges[o[2]][slot] = id,
            _ => self.z_edges[slot] = id,
        }
        id
    }

    /// A vertex on the edge from voxel `q` along `axis`, whose ends hold `fa`, `fb`
    /// (relative to the iso value, opposite signs).
    fn make_vertex(&mut self, q: [isize; 3], axis: usize, fa: f64, fb: f64) -> u32 {
        let t = (fa / (fa - fb)).clamp(EDGE_MARGIN, 1.0 - EDGE_MARGIN);
        let mut p_voxel = DVec3::new(q[0] as f64, q[1] as f64, q[2] as f64);
        p_voxel[axis] += t;
        let id = self.positions.len() as u32;
        self.positions.push(self.geometry.world_from_voxel(p_voxel).as_vec3().to_array());
        self.push_normal(id, p_voxel, fa <= OUTSIDE || fb <= OUTSIDE);
        id
    }

    /// The normal of vertex `id` at `p_voxel`: `−∇f`, or from the faces (`capped`, or no
    /// gradient).
    fn push_normal(&mut self, id: u32, p_voxel: DVec3, capped: bool) {
        let normal = if capped {
            None
        } else {
            let g = Trilinear(self.grid).axis_gradient(p_voxel.as_vec3());
            (-(self.normal_from_axis * g.as_dvec3())).try_normalize()
        };
        match normal {
            Some(n) => self.normals.push(n.as_vec3().to_array()),
            None => {
                self.normals.push([0.0; 3]);
                self.from_faces.push(id);
            }
        }
    }

    fn finish(mut self) -> TriangleMesh {
        if !self.from_faces.is_empty() {
            let mut sum = vec![DVec3::ZERO; self.positions.len()];
            for tri in &self.triangles {
                let [a, b, c] = tri.map(|i| Vec3::from(self.positions[i as usize]).as_dvec3());
                let n = (b - a).cross(c - a);
                for &i in tri {
                    sum[i as usize] += n;
                }
            }
            for &v in &self.from_faces {
                let n = sum[v as usize].try_normalize().unwrap_or(DVec3::Z);
                self.normals[v as usize] = n.as_vec3().to_array();
            }
        }
        TriangleMesh::new(self.positions, self.triangles)
            .and_then(|m| m.with_normals(self.normals))
            .expect("marching cubes makes valid indices and finite vertices")
    }
}

/// The asymptotic decider on face `f` (an ambiguous one): true when the bilinear saddle
/// lies above the iso value, so the two above corners are joined across the face.
///
/// With values relative to the iso value, the saddle is `(a·c − b·d)/(a + c − b − d)` for
/// diagonals (a, c) above and (b, d) below; the denominator is positive, so the test is
/// `a·c > b·d`. It depends only on the face's values, so both cells sharing the face agree.
pub fn above_joined(values: &[f64; 8], f: usize) -> bool {
    let [c0, c1, c2, c3] = face_corners(f).map(|c| values[c]);
    let (diag_above, diag_below) = if c0 > 0.0 { (c0 * c2, c1 * c3) } else { (c1 * c3, c0 * c2) };
    diag_above > diag_below
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::{VoxelData, VoxelType};

    fn cube(values: [f32; 8]) -> Volume {
        // Corner c of the table is voxel (c & 1, c >> 1 & 1, c >> 2 & 1): the storage order.
        Volume::new(Geometry::new([2, 2, 2]).unwrap(), VoxelData::F32(values.to_vec().into()))
            .unwrap()
    }

    #[test]
    fn one_corner_gives_one_triangle_at_the_crossings() {
        let v = cube([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let m = marching_cubes(&v, 0.25, &IsoOptions::default()).unwrap();
        assert_eq!(m.triangles().len(), 1);
        for p in m.positions() {
            let s: f32 = p.iter().sum();
            assert!((s - 0.75).abs() < 1e-6, "{p:?}");
        }
        // Normals point from above (corner 0) to below, as the winding does.
        let n = m.face_normal(0);
        assert!(n.x > 0.0 && n.y > 0.0 && n.z > 0.0, "{n}");
        assert!(m.normals().unwrap().iter().all(|n| n.iter().all(|c| *c > 0.0)));
    }

    #[test]
    fn the_closed_boundary_caps_a_single_cell() {
        let v = cube([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let closed = IsoOptions { boundary: Boundary::Closed };
        let m = marching_cubes(&v, 0.25, &closed).unwrap();
        assert!(m.is_closed());
        assert!(m.is_consistently_oriented());
        // The above region (around voxel 0) is enclosed with normals pointing out of it.
        assert!(m.signed_volume() > 0.0);
    }

    #[test]
    fn the_decider_follows_the_saddle() {
        // Face z = 0: corners 0 and 3 at 1, corners 1 and 2 at −0.2 (relative values).
        let mut values = [-1.0; 8];
        values[0] = 1.0;
        values[3] = 1.0;
        values[1] = -0.2;
        values[2] = -0.2;
        assert!(above_joined(&values, 4));
        values[1] = -2.0;
        values[2] = -2.0;
        assert!(!above_joined(&values, 4));
    }

    #[test]
    fn noise_hits_both_decisions_and_the_centred_loops() {
        // Values in ±1 at random: many faces are ambiguous, decided both ways, and some
        // cells need the centre vertex; the mesh is closed regardless.
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f32 / (1u64 << 53) as f32 * 2.0 - 1.0
        };
        let noise: Vec<f32> = (0..12 * 12 * 12).map(|_| next()).collect();
        let v = Volume::new(Geometry::new([12, 12, 12]).unwrap(), VoxelData::F32(noise.into()))
            .unwrap();
        let data = match v.data() {
            VoxelData::F32(d) => d,
            _ => unreachable!(),
        };
        let grid = VoxelGrid::new(data, v.geometry());
        let (mut joined, mut apart, mut centred) = (0, 0, 0);
        for k in 0..11 {
            for j in 0..11 {
                for i in 0..11 {
                    let values: [f64; 8] = std::array::from_fn(|c| {
                        let o = corner_offset(c);
                        grid.at(i + o[0], j + o[1], k + o[2]) as f64
                    });
                    let config = (0..8).fold(0u8, |m, c| m | (u8::from(values[c] > 0.0) << c));
                    let mut bits = 0u8;
                    for f in (0..6).filter(|&f| face_is_ambiguous(config, f)) {
                        if above_joined(&values, f) {
                            joined += 1;
                            bits |= 1 << f;
                        } else {
                            apart += 1;
                        }
                    }
                    centred += case(config as usize | (bits as usize) << 8).centres.len();
                }
            }
        }
        assert!(joined > 20 && apart > 20 && centred > 0, "{joined} {apart} {centred}");
        let closed = IsoOptions { boundary: Boundary::Closed };
        let m = marching_cubes(&v, 0.0, &closed).unwrap();
        assert!(m.is_closed() && m.is_consistently_oriented());
    }

    #[test]
    fn iso_outside_the_range_is_refused() {
        let v =
            Volume::from_fn(Geometry::new([3, 3, 3]).unwrap(), VoxelType::U8, |i, _, _| i as f32);
        let err = marching_cubes(&v, 5.0, &IsoOptions::default()).unwrap_err();
        assert_eq!(err, MeshError::IsoOutsideRange { iso: 5.0, min: 0.0, max: 2.0 });
        assert!(marching_cubes(&v, f64::NAN, &IsoOptions::default()).is_err());
    }
}
