//! Voxelization: a triangle mesh sampled onto a grid, as a signed distance field or as
//! anti-aliased coverage.
//!
//! - **Grid.** The mesh's bounding box, with `padding` voxels on every side, gets `dims`
//!   voxels along its longest axis; the spacing is the same on all axes and the other axes
//!   get as many voxels as they need, centred on the box.
//! - **Inside/outside** by ray parity: for every row of voxel centres along x, the crossings
//!   of the line with the triangles are found and a point is inside when an odd number of
//!   them lie before it. Whether the line crosses a triangle is decided exactly on the
//!   triangle's yz projection (f32 coordinates, f64 arithmetic: the 2D orientation signs
//!   are exact), with a top-left rule for points on an edge, so a line through a shared
//!   edge or vertex is counted once — twice or not at all at a silhouette. The sign is
//!   meaningful for closed (watertight) meshes only; for an open mesh it is undefined.
//! - **Distance**: the exact Euclidean distance to the nearest triangle (Ericson, *Real-Time
//!   Collision Detection*, 5.1.5, closest point on a triangle), found through a bounding
//!   volume hierarchy over the triangles. [`VoxelizeMode::Sdf`] stores it in world units,
//!   negative inside.
//! - **Coverage**: the fraction of `supersample³` points per voxel (spread evenly over the
//!   voxel's cube) that are inside, by the same row parity on the finer grid.

use glam::{DVec2, DVec3, Vec3};

use super::{MeshError, TriangleMesh};
use crate::volume::{Geometry, VoxelData};
use crate::Volume;

/// The most voxels along the longest axis (1024³ f32 voxels take 4 GiB), as for phantoms.
pub const MAX_SIDE: usize = 1024;

/// What each voxel holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VoxelizeMode {
    /// Signed distance to the surface in world units, negative inside.
    #[default]
    Sdf,
    /// The fraction of the voxel's cube inside the mesh, in [0, 1].
    Coverage,
}

/// Options of [`voxelize`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VoxelizeOptions {
    /// Voxels along the longest axis of the padded bounds (at least `2·padding + 2`).
    pub dims: usize,
    /// Voxels of margin around the mesh's bounds.
    pub padding: usize,
    /// Distance or coverage.
    pub mode: VoxelizeMode,
    /// Points per voxel and axis for coverage (1 to 16).
    pub supersample: usize,
}

impl Default for VoxelizeOptions {
    fn default() -> Self {
        VoxelizeOptions { dims: 64, padding: 2, mode: VoxelizeMode::Sdf, supersample: 4 }
    }
}

/// Voxelizes `mesh` (see the module documentation). The result is f32.
pub fn voxelize(mesh: &TriangleMesh, options: &VoxelizeOptions) -> Result<Volume, MeshError> {
    let geometry = grid_for(mesh, options)?;
    let values = match options.mode {
        VoxelizeMode::Sdf => signed_distance(mesh, &geometry),
        VoxelizeMode::Coverage => {
            if !(1..=16).contains(&options.supersample) {
                return Err(MeshError::BadRequest(format!(
                    "supersample {} must be in 1..=16",
                    options.supersample
                )));
            }
            coverage(mesh, &geometry, options.supersample)
        }
    };
    Ok(Volume::new(geometry, VoxelData::F32(values.into())).expect("one value per voxel"))
}

/// The grid [`voxelize`] samples on.
pub fn grid_for(mesh: &TriangleMesh, o: &VoxelizeOptions) -> Result<Geometry, MeshError> {
    let (lo, hi) =
        mesh.bounds().filter(|_| !mesh.triangles().is_empty()).ok_or(MeshError::Empty)?;
    let (lo, hi) = (Vec3::from(lo).as_dvec3(), Vec3::from(hi).as_dvec3());
    let extent = hi - lo;
    let longest = extent.max_element();
    if longest <= 0.0 {
        return Err(MeshError::Empty);
    }
    if o.dims > MAX_SIDE {
        return Err(MeshError::BadRequest(format!(
            "{} voxels per axis asked: at most {MAX_SIDE}",
            o.dims
        )));
    }
    let inner = o.dims as i64 - 1 - 2 * o.padding as i64;
    if inner < 1 {
        return Err(MeshError::BadRequest(format!(
            "{} voxels per axis leave no room inside a padding of {} voxels",
            o.dims, o.padding
        )));
    }
    let h = longest / inner as f64;
    let dims: [usize; 3] = std::array::from_fn(|a| {
        ((extent[a] / h - 1e-9).ceil().max(0.0) as usize + 1 + 2 * o.padding).min(o.dims)
    });
    let centre = 0.5 * (lo + hi);
    let origin: [f64; 3] = std::array::from_fn(|a| centre[a] - 0.5 * (dims[a] - 1) as f64 * h);
    Geometry::with_spacing(dims, [h; 3])
        .and_then(|g| g.with_origin(origin))
        .map_err(|e| MeshError::BadRequest(e.to_string()))
}

/// Voxel-centre coordinate `index` along `axis` (f32-rounded, as the exact tests need).
fn centre(g: &Geometry, axis: usize, index: f64) -> f64 {
    (g.origin()[axis] + index * g.spacing()[axis]) as f32 as f64
}

fn signed_distance(mesh: &TriangleMesh, g: &Geometry) -> Vec<f32> {
    let [nx, ny, nz] = g.dims();
    let bvh = Bvh::new(mesh);
    let inside = parity_grid(mesh, [nx, ny, nz], |a, i| centre(g, a, i as f64));
    let mut out = Vec::with_capacity(g.voxel_count());
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let p = DVec3::new(
                    centre(g, 0, i as f64),
                    centre(g, 1, j as f64),
                    centre(g, 2, k as f64),
                );
                let d = bvh.distance(p);
                out.push(if inside[g.index(i, j, k)] { -d } else { d } as f32);
            }
        }
    }
    out
}

fn coverage(mesh: &TriangleMesh, g: &Geometry, s: usize) -> Vec<f32> {
    let [nx, ny, nz] = g.dims();
    let fine = [nx * s, ny * s, nz * s];
    // Sub-sample m of a voxel sits at (m + ½)/s − ½ voxels from its centre.
    let at = |a: usize, m: usize| centre(g, a, (m as f64 + 0.5) / s as f64 - 0.5);
    let inside = parity_grid(mesh, fine, at);
    let mut out = vec![0.0f32; g.voxel_count()];
    let weight = 1.0 / (s * s * s) as f32;
    for k in 0..fine[2] {
        for j in 0..fine[1] {
            let row = &inside[(k * fine[1] + j) * fine[0]..][..fine[0]];
            for (i, _) in row.iter().enumerate().filter(|(_, &b)| b) {
                out[g.index(i / s, j / s, k / s)] += weight;
            }
        }
    }
    out
}

/// Inside flags on an `n[0] × n[1] × n[2]` lattice (x fastest) whose coordinate along axis
/// a at index i is `coord(a, i)`, by parity along x rows.
fn parity_grid(
    mesh: &TriangleMesh,
    n: [usize; 3],
    coord: impl Fn(usize, usize) -> f64,
) -> Vec<bool> {
    let ys: Vec<f64> = (0..n[1]).map(|j| coord(1, j)).collect();
    let zs: Vec<f64> = (0..n[2]).map(|k| coord(2, k)).collect();
    let xs: Vec<f64> = (0..n[0]).map(|i| coord(0, i)).collect();
    let mut crossings: Vec<Vec<f64>> = vec![Vec::new(); n[1] * n[2]];
    for t in 0..mesh.triangles().len() {
        let [a, b, c] = mesh.corners(t);
        let (ylo, yhi) = (a.y.min(b.y).min(c.y), a.y.max(b.y).max(c.y));
        let (zlo, zhi) = (a.z.min(b.z).min(c.z), a.z.max(b.z).max(c.z));
        let (j0, j1) = (ys.partition_point(|&y| y < ylo), ys.partition_point(|&y| y <= yhi));
        let (k0, k1) = (zs.partition_point(|&z| z < zlo), zs.partition_point(|&z| z <= zhi));
        for k in k0..k1 {
            for j in j0..j1 {
                if let Some(x) = crossing(a, b, c, DVec2::new(ys[j], zs[k])) {
                    crossings[k * n[1] + j].push(x);
                }
            }
        }
    }
    let mut inside = vec![false; n[0] * n[1] * n[2]];
    for (row, xs_cross) in crossings.iter_mut().enumerate() {
        xs_cross.sort_by(f64::total_cmp);
        let mut before = 0;
        for (i, &x) in xs.iter().enumerate() {
            while before < xs_cross.len() && xs_cross[before] < x {
                before += 1;
            }
            inside[row * n[0] + i] = before % 2 == 1;
        }
    }
    inside
}

/// Where the line {(x, q.x, q.y)} crosses triangle abc, if it does (x of the crossing).
fn crossing(a: DVec3, b: DVec3, c: DVec3, q: DVec2) -> Option<f64> {
    let (pa, pb, pc) = (DVec2::new(a.y, a.z), DVec2::new(b.y, b.z), DVec2::new(c.y, c.z));
    let area = orient(pa, pb, pc);
    if area == 0.0 {
        return None; // seen edge-on: the neighbours decide
    }
    // Make the projection counter-clockwise, then test the three edges.
    let (pb, pc, b, c) = if area > 0.0 { (pb, pc, b, c) } else { (pc, pb, c, b) };
    let w = [edge_test(pb, pc, q)?, edge_test(pc, pa, q)?, edge_test(pa, pb, q)?];
    let sum = w[0] + w[1] + w[2];
    Some((w[0] * a.x + w[1] * b.x + w[2] * c.x) / sum)
}

/// Twice the signed area of pqr (positive counter-clockwise).
fn orient(p: DVec2, q: DVec2, r: DVec2) -> f64 {
    (q.x - p.x) * (r.y - p.y) - (q.y - p.y) * (r.x - p.x)
}

/// The edge function of p→q at r when r is on the inner side, or on the edge and the edge
/// is a top-left edge (of a counter-clockwise triangle); `None` otherwise.
fn edge_test(p: DVec2, q: DVec2, r: DVec2) -> Option<f64> {
    let e = orient(p, q, r);
    if e > 0.0 {
        return Some(e);
    }
    let d = q - p;
    let top_left = d.y < 0.0 || (d.y == 0.0 && d.x > 0.0);
    (e == 0.0 && top_left).then_some(0.0)
}

/// A bounding volume hierarchy over triangles for nearest-distance queries.
struct Bvh<'a> {
    mesh: &'a TriangleMesh,
    nodes: Vec<Node>,
    order: Vec<u32>,
}

struct Node {
    lo: DVec3,
    hi: DVec3,
    /// Leaf: first triangle in `order` and count; inner: `count == 0`, children at
    /// `start` and `start + 1`.
    start: u32,
    count: u32,
}

const LEAF_SIZE: usize = 4;

impl<'a> Bvh<'a> {
    fn new(mesh: &'a TriangleMesh) -> Self {
        let n = mesh.triangles().len();
        let centroids: Vec<DVec3> =
            (0..n).map(|t| mesh.corners(t).iter().sum::<DVec3>() / 3.0).collect();
        let mut bvh = Bvh { mesh, nodes: Vec::new(), order: (0..n as u32).collect() };
        bvh.nodes.push(Node { lo: DVec3::ZERO, hi: DVec3::ZERO, start: 0, count: 0 });
        let mut stack = vec![(0usize, 0usize, n)];
        while let Some((node, start, end)) = stack.pop() {
            let (lo, hi) = bvh.bounds(start, end);
            let slice = &mut bvh.order[start..end];
            if end - start <= LEAF_SIZE {
                bvh.nodes[node] = Node { lo, hi, start: start as u32, count: (end - start) as u32 };
                continue;
            }
            // Split at the median centroid along the longest axis.
            let e = hi - lo;
            let axis = if e.x >= e.y && e.x >= e.z {
                0
            } else if e.y >= e.z {
                1
            } else {
                2
            };
            let mid = (end - start) / 2;
            slice.select_nth_unstable_by(mid, |&p, &q| {
                centroids[p as usize][axis].total_cmp(&centroids[q as usize][axis])
            });
            let left = bvh.nodes.len();
            bvh.nodes.push(Node { lo, hi, start: 0, count: 0 });
            bvh.nodes.push(Node { lo, hi, start: 0, count: 0 });
            bvh.nodes[node] = Node { lo, hi, start: left as u32, count: 0 };
            stack.push((left, start, start + mid));
            stack.push((left + 1, start + mid, end));
        }
        bvh
    }

    fn bounds(&self, start: usize, end: usize) -> (DVec3, DVec3) {
        self.order[start..end].iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), &t| {
                let [a, b, c] = self.mesh.corners(t as usize);
                (lo.min(a).min(b).min(c), hi.max(a).max(b).max(c))
            },
        )
    }

    /// Distance from `p` to the nearest triangle.
    fn distance(&self, p: DVec3) -> f64 {
        let mut best = f64::INFINITY;
        let mut stack = vec![0usize];
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n];
            let gap = (node.lo - p).max(p - node.hi).max(DVec3::ZERO);
            if gap.length_squared() >= best {
                continue;
            }
            if node.count > 0 {
                for &t in &self.order[node.start as usize..][..node.count as usize] {
                    let [a, b, c] = self.mesh.corners(t as usize);
                    best = best.min((closest_point_on_triangle(p, a, b, c) - p).length_squared());
                }
            } else {
                stack.push(node.start as usize);
                stack.push(node.start as usize + 1);
            }
        }
        best.sqrt()
    }
}

/// The point of triangle abc closest to p, by its Voronoi regions (Ericson 2005, §5.1.5).
pub fn closest_point_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = va + vb + vc;
    if denom <= 0.0 {
        // Degenerate (zero-area) triangle: the nearest of its three edges.
        return [(a, b), (b, c), (c, a)]
            .map(|(s, e)| closest_on_segment(p, s, e))
            .into_iter()
            .min_by(|x, y| (*x - p).length_squared().total_cmp(&(*y - p).length_squared()))
            .unwrap_or(a);
    }
    a + ab * (vb / denom) + ac * (vc / denom)
}

fn closest_on_segment(p: DVec3, s: DVec3, e: DVec3) -> DVec3 {
    let d = e - s;
    let len2 = d.length_squared();
    if len2 == 0.0 {
        return s;
    }
    s + d * ((p - s).dot(d) / len2).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_cube() -> TriangleMesh {
        let p: Vec<[f32; 3]> =
            (0..8).map(|c| [(c & 1) as f32, (c >> 1 & 1) as f32, (c >> 2 & 1) as f32]).collect();
        // Outward-wound quads, split in two.
        let quads =
            [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
        let tris = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
        TriangleMesh::new(p, tris).unwrap()
    }

    #[test]
    fn cube_sdf_and_coverage() {
        let cube = unit_cube();
        assert!(cube.is_consistently_oriented() && cube.signed_volume() > 0.0);
        let o = VoxelizeOptions { dims: 11, padding: 0, ..Default::default() };
        let v = voxelize(&cube, &o).unwrap();
        assert_eq!(v.dims(), [11, 11, 11]);
        // Voxel (5, 5, 5) is the centre: 0.5 inside. Voxels on the faces lie on the surface.
        assert!((v.value(5, 5, 5) + 0.5).abs() < 1e-6);
        assert!((v.value(5, 5, 2) + 0.2).abs() < 1e-6);
        assert!(v.value(0, 5, 5).abs() < 1e-6);
        let o =
            VoxelizeOptions { dims: 13, padding: 1, mode: VoxelizeMode::Coverage, supersample: 4 };
        let v = voxelize(&cube, &o).unwrap();
        let total: f64 = (0..13)
            .flat_map(|k| (0..13).flat_map(move |j| (0..13).map(move |i| (i, j, k))))
            .map(|(i, j, k)| v.value(i, j, k) as f64)
            .sum();
        // 10 voxels span the cube: 1000 voxels of volume; faces through voxel centres.
        assert!((total - 1000.0).abs() < 1e-3, "{total}");
        assert_eq!(v.value(6, 6, 6), 1.0);
        assert_eq!(v.value(1, 6, 6), 0.5);
    }

    #[test]
    fn closest_points() {
        let (a, b, c) = (DVec3::ZERO, DVec3::X, DVec3::Y);
        let q = closest_point_on_triangle(DVec3::new(0.2, 0.2, 3.0), a, b, c);
        assert!((q - DVec3::new(0.2, 0.2, 0.0)).length() < 1e-12);
        assert_eq!(closest_point_on_triangle(DVec3::new(-1.0, -1.0, 0.0), a, b, c), a);
        assert_eq!(
            closest_point_on_triangle(DVec3::new(2.0, 0.5, 0.0), a, b, c),
            DVec3::new(1.0, 0.0, 0.0)
        );
        let q = closest_point_on_triangle(DVec3::new(1.0, 1.0, 0.0), a, b, c);
        assert!((q - DVec3::new(0.5, 0.5, 0.0)).length() < 1e-12);
    }
}
