//! Bricks: a grid split into boxes of owned cells, each held with the ghost layers its
//! sampling needs (docs/conventions.md, "Grid": voxel centres at the integers, the domain
//! `[0, n − 1]` per axis).
//!
//! Along each axis the domain's `n − 1` cells are split into runs of `size` cells; brick `b`
//! owns the positions `b·size ≤ x < (b + 1)·size`, the last one also its upper face
//! `x = n − 1`, so that every point of the domain belongs to exactly one brick (an axis of
//! one voxel is one brick owning `x = 0`). The first brick also owns what lies below 0 and
//! the last what lies above `n − 1` (rounding), so the ownership of a point never fails.
//!
//! A brick holds the voxels of its cells' corners and `ghost` layers more on every side
//! where the grid goes on ([`Brick::held`]): a sampler then reads inside the brick exactly
//! the voxels it reads in the whole grid.

use std::ops::Range;

use super::{Geometry, Volume, VolumeError, VoxelData, MACROCELL};

/// The default brick side in cells: 256 voxels' worth, a multiple of the macrocell size so
/// that a brick's skip grid agrees with the whole volume's.
pub const DEFAULT_BRICK: usize = 256 - 256 % MACROCELL;

/// A grid's split into bricks of `size` cells per side.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BrickGrid {
    dims: [usize; 3],
    size: usize,
    counts: [usize; 3],
}

/// What is wrong with a brick request.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BrickError {
    /// A brick side of zero cells.
    #[error("a brick must be at least 1 cell wide (0 given)")]
    ZeroSize,
}

impl BrickGrid {
    /// Splits a grid of `dims` voxels into bricks of `size` cells per side.
    pub fn new(dims: [usize; 3], size: usize) -> Result<Self, BrickError> {
        if size == 0 {
            return Err(BrickError::ZeroSize);
        }
        let counts = dims.map(|n| n.saturating_sub(1).div_ceil(size).max(1));
        Ok(BrickGrid { dims, size, counts })
    }

    /// The grid's voxels per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// The brick side in cells.
    pub fn size(&self) -> usize {
        self.size
    }

    /// Bricks per axis.
    pub fn counts(&self) -> [usize; 3] {
        self.counts
    }

    /// How many bricks there are.
    pub fn len(&self) -> usize {
        self.counts.iter().product()
    }

    /// Never true: a grid has at least one brick.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The brick at `index` (per axis, below [`BrickGrid::counts`]).
    pub fn brick(&self, index: [usize; 3]) -> Brick {
        let owned = std::array::from_fn(|a| {
            let last = self.dims[a] - 1;
            let lo = (index[a] * self.size).min(last);
            let hi = if index[a] + 1 == self.counts[a] { last } else { lo + self.size };
            lo..hi
        });
        Brick { index, last: self.dims.map(|n| n - 1), owned }
    }

    /// Every brick, x fastest.
    pub fn bricks(&self) -> impl Iterator<Item = Brick> + '_ {
        let [nx, ny, nz] = self.counts;
        (0..nz).flat_map(move |k| {
            (0..ny).flat_map(move |j| (0..nx).map(move |i| self.brick([i, j, k])))
        })
    }

    /// The index along `axis` of the brick that owns position `x` there.
    pub fn owner_along(&self, axis: usize, x: f64) -> usize {
        if x.is_nan() || x < 0.0 {
            return 0;
        }
        ((x / self.size as f64).floor() as usize).min(self.counts[axis] - 1)
    }
}

/// One brick: its place in the grid and the positions it owns. A brick of a
/// [`BrickGrid`] has its index per axis; a box of another split (a kd-tree's leaf,
/// [`Brick::of_box`]) has `[its number, 0, 0]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Brick {
    /// Its index per axis (a box of a kd-tree: `[its number, 0, 0]`).
    pub index: [usize; 3],
    /// The grid's last voxel per axis (dims − 1).
    pub last: [usize; 3],
    /// Per axis, the cells `lo .. hi` it owns: positions `lo ≤ x < hi`, and `x = hi` too
    /// for the last brick of the axis.
    pub owned: [Range<usize>; 3],
}

impl Brick {
    /// The box `owned` (cells per axis, inside a grid of `dims` voxels) as brick number
    /// `number` of a split that is not a brick grid.
    pub fn of_box(number: usize, owned: [Range<usize>; 3], dims: [usize; 3]) -> Brick {
        Brick { index: [number, 0, 0], last: dims.map(|n| n.saturating_sub(1)), owned }
    }

    /// True when this is the first brick along `axis` (it owns what lies below 0).
    pub fn is_first(&self, axis: usize) -> bool {
        self.owned[axis].start == 0
    }

    /// True when this is the last brick along `axis` (it owns the grid's upper face and
    /// what lies beyond it).
    pub fn is_last(&self, axis: usize) -> bool {
        self.owned[axis].end >= self.last[axis]
    }

    /// True when the brick owns voxel-space position `p` (f32, as the samples are taken).
    #[inline]
    pub fn owns(&self, p: [f32; 3]) -> bool {
        (0..3).all(|a| self.owns_along(a, p[a]))
    }

    /// True when the brick owns coordinate `x` along `axis`.
    #[inline]
    pub fn owns_along(&self, axis: usize, x: f32) -> bool {
        let r = &self.owned[axis];
        let above = self.is_first(axis) || x >= r.start as f32;
        let below = self.is_last(axis) || x < r.end as f32;
        above && below
    }

    /// The voxels the brick holds with `ghost` layers around its cells, per axis (inclusive
    /// ranges as half-open ones), clamped to the grid of `dims`.
    pub fn held(&self, ghost: usize, dims: [usize; 3]) -> [Range<usize>; 3] {
        std::array::from_fn(|a| {
            let r = &self.owned[a];
            r.start.saturating_sub(ghost)..(r.end + 1 + ghost).min(dims[a])
        })
    }
}

impl Volume {
    /// The voxels `region` (half-open per axis, inside the dims) as a volume of their own,
    /// placed where they lie in this one (same spacing and direction, the origin moved to
    /// the region's first voxel).
    pub fn region(&self, region: &[Range<usize>; 3]) -> Result<Volume, VolumeError> {
        let g = self.geometry();
        let dims = g.dims();
        let size: [usize; 3] = std::array::from_fn(|a| region[a].len());
        if (0..3).any(|a| region[a].end > dims[a] || region[a].is_empty()) {
            return Err(VolumeError::ZeroDims(size));
        }
        let lo = glam::DVec3::new(
            region[0].start as f64,
            region[1].start as f64,
            region[2].start as f64,
        );
        let geometry = Geometry::with_spacing(size, g.spacing())?
            .with_direction(g.direction())?
            .with_origin(g.world_from_voxel(lo).to_array())?;
        let rows = rows_of(g, region);
        let data = match self.data() {
            VoxelData::U8(v) => VoxelData::U8(copy_rows(v, &rows).into()),
            VoxelData::U16(v) => VoxelData::U16(copy_rows(v, &rows).into()),
            VoxelData::I16(v) => VoxelData::I16(copy_rows(v, &rows).into()),
            VoxelData::F32(v) => VoxelData::F32(copy_rows(v, &rows).into()),
        };
        Volume::new(geometry, data)
    }
}

/// The rows of `region` in `g`'s voxel order: (first index, length), z then y.
fn rows_of(g: &Geometry, region: &[Range<usize>; 3]) -> Vec<(usize, usize)> {
    let mut rows = Vec::with_capacity(region[1].len() * region[2].len());
    for k in region[2].clone() {
        for j in region[1].clone() {
            rows.push((g.index(region[0].start, j, k), region[0].len()));
        }
    }
    rows
}

/// The voxels of `rows`, one after another.
fn copy_rows<T: Copy>(voxels: &[T], rows: &[(usize, usize)]) -> Vec<T> {
    let mut out = Vec::with_capacity(rows.iter().map(|r| r.1).sum());
    for &(start, len) in rows {
        out.extend_from_slice(&voxels[start..start + len]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::VoxelType;

    #[test]
    fn bricks_partition_the_domain() {
        for (dims, size) in [([17, 9, 1], 4), ([16, 16, 16], 5), ([2, 3, 40], 1), ([9, 9, 9], 8)] {
            let grid = BrickGrid::new(dims, size).unwrap();
            let bricks: Vec<Brick> = grid.bricks().collect();
            assert_eq!(bricks.len(), grid.len());
            // Every point, on the faces included, belongs to exactly one brick.
            for a in 0..3 {
                let mut x = -0.25f32;
                while x <= dims[a] as f32 - 0.75 {
                    let owners = bricks
                        .iter()
                        .filter(|b| b.index.iter().enumerate().all(|(c, &i)| c == a || i == 0))
                        .filter(|b| b.owns_along(a, x))
                        .count();
                    assert_eq!(owners, 1, "dims {dims:?} size {size} axis {a} x {x}");
                    let owner = grid.owner_along(a, x as f64);
                    let b = grid.brick(std::array::from_fn(|c| if c == a { owner } else { 0 }));
                    assert!(b.owns_along(a, x), "owner_along {owner} axis {a} x {x}");
                    x += 0.25;
                }
            }
        }
        assert_eq!(BrickGrid::new([4, 4, 4], 0), Err(BrickError::ZeroSize));
        assert_eq!(DEFAULT_BRICK % MACROCELL, 0);
    }

    #[test]
    fn a_region_holds_the_same_voxels_where_they_were() {
        let g = Geometry::with_spacing([7, 5, 4], [0.5, 1.0, 2.0]).unwrap();
        let v = Volume::from_fn(g, VoxelType::U16, |i, j, k| (i + 10 * j + 100 * k) as f32);
        let brick = BrickGrid::new([7, 5, 4], 3).unwrap().brick([1, 1, 0]);
        assert_eq!(brick.owned, [3..6, 3..4, 0..3]);
        let held = brick.held(1, v.dims());
        assert_eq!(held, [2..7, 2..5, 0..4]);
        let r = v.region(&held).unwrap();
        assert_eq!(r.dims(), [5, 3, 4]);
        assert_eq!(r.value(0, 0, 0), v.value(2, 2, 0));
        assert_eq!(r.value(4, 2, 3), v.value(6, 4, 3));
        let corner = r.geometry().world_from_voxel(glam::DVec3::ZERO);
        let expect = v.geometry().world_from_voxel(glam::DVec3::new(2.0, 2.0, 0.0));
        assert!((corner - expect).length() < 1e-12);
    }
}
