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

use super::{Span, Volume, Voxel};
use crate::with_voxels;

/// Cells per macrocell side.
pub const MACROCELL: usize = 8;

/// Macrocells per superblock side ([`Macrocells::superblock_ranges`]).
pub const SUPERBLOCK: usize = 4;

/// Value ranges per macrocell, plain and dilated by one block in every direction, and per
/// superblock of [`SUPERBLOCK`]³ macrocells.
#[derive(Debug, Clone, PartialEq)]
pub struct Macrocells {
    dims: [usize; 3],
    ranges: Vec<Span>,
    dilated: Vec<Span>,
    superblock_dims: [usize; 3],
    superblocks: Vec<Span>,
}

impl Macrocells {
    /// Scans `volume` once.
    pub fn build(volume: &Volume) -> Macrocells {
        let (dims, ranges) = scan(volume, MACROCELL);
        let dilated = dilate(&ranges, dims);
        let (superblock_dims, superblocks) = unite(&ranges, dims, SUPERBLOCK);
        Macrocells { dims, ranges, dilated, superblock_dims, superblocks }
    }

    /// Superblocks per axis.
    pub fn superblock_dims(&self) -> [usize; 3] {
        self.superblock_dims
    }

    /// `[min, max]` over each superblock: macrocells `SUPERBLOCK·s … SUPERBLOCK·s +
    /// SUPERBLOCK − 1` per axis (within the grid), x fastest.
    pub fn superblock_ranges(&self) -> &[Span] {
        &self.superblocks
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
    pub fn ranges(&self) -> &[Span] {
        &self.ranges
    }

    /// `[min, max]` over each macrocell and its 26 neighbours: bounds the values on any
    /// segment that starts in the macrocell and is at most [`MACROCELL`] voxels long.
    pub fn dilated_ranges(&self) -> &[Span] {
        &self.dilated
    }
}

/// Cells per side of a fine block ([`FineCells`]).
pub const FINE_CELL: usize = 4;

/// The margins, in voxels, that [`FineCells`] widens its blocks by, narrowest first (the
/// widest is a whole block).
pub const FINE_MARGINS: [usize; 3] = [1, 2, FINE_CELL];

/// Value ranges per block of [`FINE_CELL`]³ cells, laid out as [`Macrocells`] are, each
/// widened by every margin m of [`FINE_MARGINS`]: block b's range at margin m holds the
/// voxels `FINE_CELL·b − m … FINE_CELL·(b + 1) + m` per axis (within the grid), so it bounds
/// the trilinear values of every cell whose coordinates differ from one of the block's
/// cells by at most m per axis. Ray packets whose rays stay that close decide on one ray's
/// block for all of them.
#[derive(Debug, Clone, PartialEq)]
pub struct FineCells {
    dims: [usize; 3],
    widened: [Vec<Span>; FINE_MARGINS.len()],
}

impl FineCells {
    /// Scans `volume` once per margin.
    pub fn build(volume: &Volume) -> FineCells {
        let n = volume.dims();
        let dims = block_dims(n, FINE_CELL);
        // Widened by a whole block: the union of the neighbours' plain ranges, cheaper. It is
        // made first, so that the plain ranges are dropped before the other margins are
        // scanned (the peak memory is the three kept tables, not four).
        let whole = {
            let plain = with_voxels!(volume.data(), v => widened_ranges(v, n, dims, FINE_CELL, 0));
            dilate(&plain, dims)
        };
        let mut whole = Some(whole);
        let widened = FINE_MARGINS.map(|m| match m {
            FINE_CELL => whole.take().expect("one margin is a whole block"),
            m => with_voxels!(volume.data(), v => widened_ranges(v, n, dims, FINE_CELL, m)),
        });
        FineCells { dims, widened }
    }

    /// Blocks per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// `[min, max]` over each block widened by `FINE_MARGINS[level]` voxels, x fastest.
    pub fn widened_ranges(&self, level: usize) -> &[Span] {
        &self.widened[level]
    }
}

/// Blocks of `size`³ cells per axis of a grid of `n` voxels.
fn block_dims(n: [usize; 3], size: usize) -> [usize; 3] {
    n.map(|n| n.saturating_sub(1).div_ceil(size).max(1))
}

/// The range of the voxels `size·b − margin … size·(b + 1) + margin` (within the grid) of
/// every block b, x fastest: per slab of blocks along z, the rows' ranges over each block's
/// x span first, then those over each block's y span.
fn widened_ranges<T: Voxel>(
    v: &[T],
    n: [usize; 3],
    [mx, my, mz]: [usize; 3],
    size: usize,
    margin: usize,
) -> Vec<Span> {
    const EMPTY: Span = Span::EMPTY;
    let span = |b: usize, axis: usize| {
        (b * size).saturating_sub(margin)..=((b + 1) * size + margin).min(n[axis] - 1)
    };
    let union = Span::union;
    // Each slab of blocks along z fills its own part of the output (no per-slab vectors to
    // concatenate: the peak is the output and one row table per worker).
    let mut out = vec![EMPTY; mx * my * mz];
    out.par_chunks_mut(mx * my).enumerate().for_each(|(c, slab)| {
        // rows[a + mx·j]: voxel row j over block a's x span, through the slab's slices.
        let mut rows = vec![EMPTY; mx * n[1]];
        for k in span(c, 2) {
            for j in 0..n[1] {
                let row = &v[n[0] * (j + n[1] * k)..][..n[0]];
                for a in 0..mx {
                    let r = &mut rows[a + mx * j];
                    for x in &row[span(a, 0)] {
                        let x = x.to_f32();
                        // A NaN voxel: the block is never empty.
                        *r = if x.is_nan() { Span::ALL } else { union(*r, Span::new(x, x)) };
                    }
                }
            }
        }
        for b in 0..my {
            for a in 0..mx {
                slab[a + mx * b] = span(b, 1).fold(EMPTY, |r, j| union(r, rows[a + mx * j]));
            }
        }
    });
    out
}

/// Blocks of `size`³ cells per axis, and the value range of each (x fastest).
fn scan(volume: &Volume, size: usize) -> ([usize; 3], Vec<Span>) {
    let n = volume.dims();
    let dims = block_dims(n, size);
    (dims, with_voxels!(volume.data(), v => widened_ranges(v, n, dims, size, 0)))
}

/// The union of the ranges of each block of `size`³ blocks of a grid of `dims` blocks,
/// and the coarse grid's dims.
fn unite(ranges: &[Span], dims: [usize; 3], size: usize) -> ([usize; 3], Vec<Span>) {
    let coarse = dims.map(|n| n.div_ceil(size));
    let mut out = vec![Span::EMPTY; coarse.iter().product()];
    for (m, r) in ranges.iter().enumerate() {
        let (a, b, c) = (m % dims[0], (m / dims[0]) % dims[1], m / (dims[0] * dims[1]));
        let s = &mut out[a / size + coarse[0] * (b / size + coarse[1] * (c / size))];
        *s = s.union(*r);
    }
    (coarse, out)
}

fn dilate(ranges: &[Span], [mx, my, mz]: [usize; 3]) -> Vec<Span> {
    let around = |m: usize, n: usize| m.saturating_sub(1)..=(m + 1).min(n - 1);
    (0..mx * my * mz)
        .into_par_iter()
        .map(|m| {
            let (a, b, c) = (m % mx, (m / mx) % my, m / (mx * my));
            let mut out = Span::EMPTY;
            for z in around(c, mz) {
                for y in around(b, my) {
                    for x in around(a, mx) {
                        let r = ranges[x + mx * (y + my * z)];
                        out = out.union(r);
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
        assert_eq!(m.ranges()[0], Span::new(0.0, 88.0));
        assert_eq!(m.ranges()[1], Span::new(80.0, 168.0));
        assert_eq!(m.ranges()[2], Span::new(160.0, 198.0));
        assert_eq!(m.dilated_ranges()[0], Span::new(0.0, 168.0));
        assert_eq!(m.dilated_ranges()[1], Span::new(0.0, 198.0));
    }

    #[test]
    fn fine_ranges_cover_their_blocks_widened_by_each_margin() {
        let g = Geometry::new([20, 9, 1]).unwrap();
        let v = Volume::from_fn(g, VoxelType::F32, |i, j, _| (i * 10 + j) as f32);
        let f = FineCells::build(&v);
        // 19 cells along x → 5 blocks of 4; 8 along y → 2; one voxel along z → 1.
        assert_eq!(f.dims(), [5, 2, 1]);
        assert_eq!(FINE_MARGINS, [1, 2, 4]);
        // Block (1, 0) holds voxels 4…8 along x and 0…4 along y; widened by 1: 3…9, 0…5.
        assert_eq!(f.widened_ranges(0)[1], Span::new(30.0, 95.0));
        // By 2: 2…10 and 0…6; by a block: 0…12 and 0…8.
        assert_eq!(f.widened_ranges(1)[1], Span::new(20.0, 106.0));
        assert_eq!(f.widened_ranges(2)[1], Span::new(0.0, 128.0));
        // Block (4, 1): voxels 16…19 and 4…8; widened by 1, 15…19 and 3…8; by a block,
        // 12…19 and 0…8.
        assert_eq!(f.widened_ranges(0)[9], Span::new(153.0, 198.0));
        assert_eq!(f.widened_ranges(2)[9], Span::new(120.0, 198.0));
    }

    #[test]
    fn fine_ranges_equal_a_brute_force_scan() {
        let n = [11, 14, 9];
        let value =
            |i: usize, j: usize, k: usize| ((i * 7919 + j * 104_729 + k * 1_299_709) % 251) as f32;
        let v = Volume::from_fn(Geometry::new(n).unwrap(), VoxelType::F32, value);
        let f = FineCells::build(&v);
        let [mx, my, mz] = f.dims();
        assert_eq!(f.dims(), [3, 4, 2]);
        for (level, &m) in FINE_MARGINS.iter().enumerate() {
            for c in 0..mz {
                for b in 0..my {
                    for a in 0..mx {
                        let span = |b: usize, axis: usize| {
                            (b * FINE_CELL).saturating_sub(m)
                                ..=((b + 1) * FINE_CELL + m).min(n[axis] - 1)
                        };
                        let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
                        for k in span(c, 2) {
                            for j in span(b, 1) {
                                for i in span(a, 0) {
                                    lo = lo.min(value(i, j, k));
                                    hi = hi.max(value(i, j, k));
                                }
                            }
                        }
                        let got = f.widened_ranges(level)[a + mx * (b + my * c)];
                        assert_eq!(got, Span::new(lo, hi), "margin {m}, block ({a}, {b}, {c})");
                    }
                }
            }
        }
    }

    #[test]
    fn nan_blocks_are_never_empty() {
        let g = Geometry::new([3, 3, 3]).unwrap();
        let mut voxels = vec![1.0f32; 27];
        voxels[13] = f32::NAN;
        let v = Volume::new(g, VoxelData::F32(voxels.into())).unwrap();
        assert_eq!(Macrocells::build(&v).ranges()[0], Span::new(f32::NEG_INFINITY, f32::INFINITY));
        let fine = FineCells::build(&v);
        for level in 0..FINE_MARGINS.len() {
            assert_eq!(fine.widened_ranges(level)[0], Span::new(f32::NEG_INFINITY, f32::INFINITY));
        }
    }
}
