//! Cell-centred data turned into node data.
//!
//! A cell volume here is a [`Volume`] whose geometry describes the cell *corners*: its origin
//! is the first corner and its dims count the cells. Two conversions give node data:
//! - [`dual_grid`]: n cells → n nodes at the cell centres (the dual grid). The values are
//!   unchanged; the bounds shrink by half a cell on every side.
//! - [`corner_nodes`]: n cells → n + 1 nodes at the cell corners, each the mean of the cells
//!   that share the corner (8 inside, fewer on faces, edges and corners). The bounds are the
//!   cells' own. Integer types round to the nearest value.

use glam::DVec3;

use super::{Geometry, Volume, VolumeError, Voxel, VoxelData};
use crate::with_voxels;

/// Node data at the cell centres: same voxels, origin moved by half a cell along each axis.
pub fn dual_grid(cells: &Volume) -> Volume {
    let g = cells.geometry();
    let half = g.world_from_voxel_linear() * DVec3::splat(0.5);
    let origin = DVec3::from(g.origin()) + half;
    let geometry = g.clone().with_origin(origin.to_array()).expect("finite origin");
    Volume::new(geometry, cells.data().clone()).expect("same dims")
}

/// Node data at the cell corners: (n + 1) nodes per axis, each the mean of its adjacent cells.
pub fn corner_nodes(cells: &Volume) -> Result<Volume, VolumeError> {
    let g = cells.geometry();
    let [cx, cy, cz] = g.dims();
    let dims = [cx + 1, cy + 1, cz + 1];
    let geometry = Geometry::with_spacing(dims, g.spacing())?
        .with_origin(g.origin())?
        .with_direction(g.direction())?;
    let data = with_voxels!(cells.data(), v => average_corners(v, [cx, cy, cz]));
    Volume::new(geometry, data)
}

fn average_corners<T: Voxel>(cells: &[T], [cx, cy, cz]: [usize; 3]) -> VoxelData {
    let at = |i: usize, j: usize, k: usize| cells[i + cx * (j + cy * k)].to_f32() as f64;
    // Cells adjacent to corner n along one axis: n − 1 and n, where they exist.
    let adjacent = |n: usize, count: usize| n.saturating_sub(1)..n.min(count - 1) + 1;
    let mut out = Vec::with_capacity((cx + 1) * (cy + 1) * (cz + 1));
    for k in 0..=cz {
        for j in 0..=cy {
            for i in 0..=cx {
                let (mut sum, mut n) = (0.0, 0u32);
                for kk in adjacent(k, cz) {
                    for jj in adjacent(j, cy) {
                        for ii in adjacent(i, cx) {
                            sum += at(ii, jj, kk);
                            n += 1;
                        }
                    }
                }
                out.push((sum / n as f64) as f32);
            }
        }
    }
    VoxelData::from_f32(T::TYPE, out.into_iter())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::VoxelType;

    fn cells() -> Volume {
        let g = Geometry::with_spacing([2, 2, 1], [2.0, 1.0, 1.0]).unwrap();
        Volume::new(g, VoxelData::F32(vec![0.0, 4.0, 8.0, 12.0].into())).unwrap()
    }

    #[test]
    fn dual_grid_moves_origin_half_a_cell() {
        let d = dual_grid(&cells());
        assert_eq!(d.dims(), [2, 2, 1]);
        assert_eq!(d.geometry().origin(), [1.0, 0.5, 0.5]);
        assert_eq!(d.value(1, 1, 0), 12.0);
    }

    #[test]
    fn corner_nodes_average_adjacent_cells() {
        let c = corner_nodes(&cells()).unwrap();
        assert_eq!(c.dims(), [3, 3, 2]);
        assert_eq!(c.geometry().origin(), [0.0, 0.0, 0.0]);
        assert_eq!(c.value(0, 0, 0), 0.0);
        assert_eq!(c.value(1, 1, 0), 6.0);
        assert_eq!(c.value(1, 0, 1), 2.0);
        assert_eq!(c.value(2, 2, 1), 12.0);
        assert_eq!(c.voxel_type(), VoxelType::F32);
    }
}
