//! The min/max macrocell grid: the range of values in blocks of cells, built once per volume
//! and knowing nothing of transfer functions (empty-space skipping decides per frame which
//! blocks a TF can see).
//!
//! Cells are the trilinear cells between voxel centres: cell (i, j, k) spans
//! `[i, i+1] × [j, j+1] × [k, k+1]` in voxel space. Macrocell (a, b, c) holds the cells
//! `a·B … a·B + B − 1` per axis (B = [`MACROCELL`]) and the range of the voxels at their
//! corners, `a·B … min((a+1)·B, n − 1)`; a trilinear value anywhere in its cells lies in that
//! range. Blocks holding a NaN voxel get the range (−∞, ∞) so they are never skipped.

use rayon::prelude::*;

use super::{Volume, Voxel};
use crate::with_voxels;

/// Cells per macrocell side.
pub const MACROCELL: usize = 8;

/// Value ranges per macrocell, plain and dilated by one block in every direction.
#[derive(Debug, Clone, PartialEq)]
pub struct Macrocells {
    dims: [usize; 3],
    ranges: Vec<[f32; 2]>,
    dilated: Vec<[f32; 2]>,
}

impl Macrocells {
    /// Scans `volume` once.
    pub fn build(volume: &Volume) -> Macrocells {
        let (dims, ranges) = scan(volume, MACROCELL);
        let dilated = dilate(&ranges, dims);
        Macrocells { dims, ranges, dilated }
    }

    /// Macrocells per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// The index of macrocell (a, b, c).
    #[inline(always)]
    pub fn index(&self, a: usize, b: usize, c: usize) -> usize {
        a + self.dims[0] * (b + self.dims[1] * c)
    }

    /// `[min, max]` of the values in each macrocell, x fastest.
    pub fn ranges(&self) -> &[[f32; 2]] {
        &self.ranges
    }

    /// `[min, max]` over each macrocell and its 26 neighbours: bounds the values on any
    /// segment that starts in the macrocell and is at most [`MACROCELL`] voxels long.
    pub fn dilated_ranges(&self) -> &[[f32; 2]] {
        &self.dilated
    }
}

/// Cells per side of a fine block ([`FineCells`]).
pub const FINE_CELL: usize = 4;

/// Value ranges per block of [`FINE_CELL`]³ cells, laid out as [`Macrocells`] are, dilated
/// by one block: a block's range bounds the trilinear values of every cell whose
/// coordinates differ from one of the block's cells by at most [`FINE_CELL`] per axis. Ray
/// packets whose rays stay that close decide on one ray's block for all of them.
#[derive(Debug, Clone, PartialEq)]
pub struct FineCells {
    dims: [usize; 3],
    dilated: Vec<[f32; 2]>,
}

impl FineCells {
    /// Scans `volume` once.
    pub fn build(volume: &Volume) -> FineCells {
        let (dims, ranges) = scan(volume, FINE_CELL);
        FineCells { dims, dilated: dilate(&ranges, dims) }
    }

    /// Blocks per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// `[min, max]` over each block and its 26 neighbours, x fastest.
    pub fn dilated_ranges(&self) -> &[[f32; 2]] {
        &self.dilated
    }
}

/// Blocks of `size`³ cells per axis, and the value range of each (x fastest).
fn scan(volume: &Volume, size: usize) -> ([usize; 3], Vec<[f32; 2]>) {
    let n = volume.dims();
    let dims = n.map(|n| n.saturating_sub(1).div_ceil(size).max(1));
    (dims, with_voxels!(volume.data(), v => block_ranges(v, n, dims, size)))
}

fn block_ranges<T: Voxel>(v: &[T], n: [usize; 3], dims: [usize; 3], size: usize) -> Vec<[f32; 2]> {
    let [mx, my, mz] = dims;
    let voxels = |m: usize, axis: usize| {
        let lo = m * size;
        lo..=((m + 1) * size).min(n[axis] - 1)
    };
    (0..mx * my * mz)
        .into_par_iter()
        .map(|m| {
            let (a, b, c) = (m % mx, (m / mx) % my, m / (mx * my));
            let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
            for k in voxels(c, 2) {
                for j in voxels(b, 1) {
                    let row = n[0] * (j + n[1] * k);
                    for x in &v[row + *voxels(a, 0).start()..=row + *voxels(a, 0).end()] {
                        let x = x.to_f32();
                        if x.is_nan() {
                            return [f32::NEG_INFINITY, f32::INFINITY];
                        }
                        lo = lo.min(x);
                        hi = hi.max(x);
                    }
                }
            }
            [lo, hi]
        })
        .collect()
}

fn dilate(ranges: &[[f32; 2]], [mx, my, mz]: [usize; 3]) -> Vec<[f32; 2]> {
    let around = |m: usize, n: usize| m.saturating_sub(1)..=(m + 1).min(n - 1);
    (0..mx * my * mz)
        .into_par_iter()
        .map(|m| {
            let (a, b, c) = (m % mx, (m / mx) % my, m / (mx * my));
            let mut out = [f32::INFINITY, f32::NEG_INFINITY];
            for z in around(c, mz) {
                for y in around(b, my) {
                    for x in around(a, mx) {
                        let r = ranges[x + mx * (y + my * z)];
                        out = [out[0].min(r[0]), out[1].max(r[1])];
                    }
                }
            }
            out
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::{Geometry, VoxelData, VoxelType};

    #[test]
    fn ranges_cover_the_corner_voxels_of_their_cells() {
        let g = Geometry::new([20, 9, 1]).unwrap();
        let v = Volume::from_fn(g, VoxelType::F32, |i, j, _| (i * 10 + j) as f32);
        let m = Macrocells::build(&v);
        // 19 cells along x → 3 blocks; 8 along y → 1; a single voxel along z → 1.
        assert_eq!(m.dims(), [3, 1, 1]);
        // Block 0 holds voxels 0…8 along x (the shared face included), all of y.
        assert_eq!(m.ranges()[0], [0.0, 88.0]);
        assert_eq!(m.ranges()[1], [80.0, 168.0]);
        assert_eq!(m.ranges()[2], [160.0, 198.0]);
        assert_eq!(m.dilated_ranges()[0], [0.0, 168.0]);
        assert_eq!(m.dilated_ranges()[1], [0.0, 198.0]);
    }

    #[test]
    fn fine_ranges_cover_the_neighbouring_blocks() {
        let g = Geometry::new([20, 9, 1]).unwrap();
        let v = Volume::from_fn(g, VoxelType::F32, |i, j, _| (i * 10 + j) as f32);
        let f = FineCells::build(&v);
        // 19 cells along x → 5 blocks of 4; 8 along y → 2; one voxel along z → 1.
        assert_eq!(f.dims(), [5, 2, 1]);
        // Block (1, 0) holds voxels 4…8 along x and 0…4 along y; with its neighbours,
        // 0…12 and 0…8.
        assert_eq!(f.dilated_ranges()[1], [0.0, 128.0]);
        // Block (4, 1): voxels 16…19 and 4…8; with its neighbours, 12…19 and 0…8.
        assert_eq!(f.dilated_ranges()[9], [120.0, 198.0]);
    }

    #[test]
    fn nan_blocks_are_never_empty() {
        let g = Geometry::new([3, 3, 3]).unwrap();
        let mut voxels = vec![1.0f32; 27];
        voxels[13] = f32::NAN;
        let v = Volume::new(g, VoxelData::F32(voxels)).unwrap();
        assert_eq!(Macrocells::build(&v).ranges()[0], [f32::NEG_INFINITY, f32::INFINITY]);
    }
}
