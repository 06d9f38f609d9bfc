//! Empty-space skipping over the volume's min/max macrocells ([`Macrocells`]).
//!
//! Per frame, the integrator's test marks which macrocells cannot change the pixel — for DVR
//! those whose value range the TF makes fully transparent, for MIP those whose maximum is
//! not above the ray's maximum so far — and a ray that finds its sample in such a block
//! leaps to the first sample past the block's exit face (a DDA step over macrocells). The
//! samples that remain are the same samples at the same positions as without skipping, so
//! the image is unchanged: skipped samples would have contributed nothing.
//!
//! A sample's block is the block of the trilinear cell it is interpolated in (the cell the
//! [`crate::sample::Trilinear`] sampler picks, clamped the same way), so its value lies in
//! the block's range by construction; a nearest-neighbour sample reads a corner of that cell.
//! Integrators that look at pairs of samples (pre-integration, isosurfaces) use the ranges
//! dilated by one block, which bound the values on the whole segment to the next sample when
//! the step is at most one block; for longer steps skipping is off.

use glam::Vec3;

use crate::volume::{Macrocells, Span, MACROCELL, SUPERBLOCK};

/// What an integrator may know about a block when it decides whether to skip it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Block {
    /// False when this frame's classification makes every value of the block invisible
    /// (over the dilated range for pair integrators).
    pub visible: bool,
    /// `[min, max]` of the values in the block.
    pub range: Span,
    /// Adaptive sampling: take every `stride`-th sample in the block, each standing for
    /// `stride` steps (1: every sample).
    pub stride: u32,
}

/// Adaptive step: blocks whose largest step-corrected opacity is at most this take every
/// second sample…
pub const ADAPTIVE_HALF: f32 = 0.02;
/// …and at most this, every fourth.
pub const ADAPTIVE_QUARTER: f32 = 0.005;

/// One frame's view of the macrocells: which blocks the classification can see.
#[derive(Debug, Clone)]
pub(crate) struct SkipGrid<'a> {
    cells: &'a Macrocells,
    dims: [usize; 3],
    hi: [f32; 3],
    cell_hi: [usize; 3],
    visible: Vec<bool>,
    strides: Option<Vec<u8>>,
}

impl<'a> SkipGrid<'a> {
    /// Marks each block visible where `visible(range)` holds, over the plain ranges or the
    /// dilated ones. `dims` are the volume's.
    pub fn new(
        cells: &'a Macrocells,
        dims: [usize; 3],
        dilated: bool,
        visible: impl Fn(Span) -> bool,
    ) -> Self {
        let ranges = if dilated { cells.dilated_ranges() } else { cells.ranges() };
        SkipGrid {
            cells,
            dims: cells.dims(),
            hi: dims.map(|n| (n - 1) as f32),
            cell_hi: dims.map(|n| n.saturating_sub(2)),
            visible: ranges.iter().map(|&r| visible(r)).collect(),
            strides: None,
        }
    }

    /// Adaptive sampling: each block's stride from the largest opacity its values can have
    /// (2 at most [`ADAPTIVE_HALF`], 4 at most [`ADAPTIVE_QUARTER`]).
    pub fn with_strides(mut self, max_opacity: impl Fn(Span) -> f32) -> Self {
        let strides = self.cells.ranges().iter().map(|&r| {
            let a = max_opacity(r);
            if a <= ADAPTIVE_QUARTER {
                4
            } else if a <= ADAPTIVE_HALF {
                2
            } else {
                1
            }
        });
        self.strides = Some(strides.collect());
        self
    }

    /// What ray packets need to take [`SkipGrid::block`]'s decision in SIMD lanes: the
    /// block visibility (x fastest), the block dims, and the bounds `hi` and `cell_hi` that
    /// `block` clamps a point with.
    pub(crate) fn lanes(&self) -> (&[bool], [usize; 3], [f32; 3], [usize; 3]) {
        (&self.visible, self.dims, self.hi, self.cell_hi)
    }

    /// The share of blocks marked visible.
    #[cfg(test)]
    pub fn visible_share(&self) -> f64 {
        self.visible.iter().filter(|&&v| v).count() as f64 / self.visible.len() as f64
    }

    /// The block of the cell that holds `p`, as (block coordinates, index).
    #[inline(always)]
    fn block_of(&self, p: Vec3) -> ([usize; 3], usize) {
        // Unrolled, with i32 conversions (cheap; x ≥ 0, so they truncate as usize would).
        let axis = |a: usize| {
            let x = p[a].max(0.0).min(self.hi[a]);
            ((x as i32 as usize).min(self.cell_hi[a]) / MACROCELL).min(self.dims[a] - 1)
        };
        let c = [axis(0), axis(1), axis(2)];
        (c, self.cells.index(c[0], c[1], c[2]))
    }

    /// The block the sample at `p` reads.
    #[inline(always)]
    pub fn block(&self, p: Vec3) -> (Block, [usize; 3]) {
        let (c, m) = self.block_of(p);
        let stride = self.strides.as_ref().map_or(1, |s| u32::from(s[m]));
        (Block { visible: self.visible[m], range: self.cells.ranges()[m], stride }, c)
    }

    /// The range of the block the sample at `p` reads, and the block's coordinates.
    #[inline(always)]
    pub fn range(&self, p: Vec3) -> (Span, [usize; 3]) {
        let (c, m) = self.block_of(p);
        (self.cells.ranges()[m], c)
    }

    /// [`SkipGrid::samples_inside`] for a ray that crosses many blocks, with `1 / |step|` per
    /// axis given (not read where the step is below 10⁻¹²). The product may differ from the quotient
    /// by a rounding, far below the thousandth of a voxel kept from the face, so the samples
    /// counted still stay inside.
    #[inline(always)]
    pub fn samples_inside_fast(&self, p: Vec3, step: Vec3, inverse: Vec3, c: [usize; 3]) -> u32 {
        samples_before_exit(p, step, c, MACROCELL, |margin, a| margin * inverse[a])
    }

    /// How many further samples `p + j·step` (j = 1, 2, …) certainly stay in block `c`: those
    /// at least a thousandth of a voxel inside its exit face.
    #[inline]
    pub fn samples_inside(&self, p: Vec3, step: Vec3, c: [usize; 3]) -> u32 {
        samples_before_exit(p, step, c, MACROCELL, |margin, a| margin / step[a].abs())
    }

    /// The grid of superblocks of [`SUPERBLOCK`]³ macrocells over the same volume.
    pub fn superblocks(&self) -> Superblocks<'a> {
        Superblocks {
            dims: self.cells.superblock_dims(),
            hi: self.hi,
            cell_hi: self.cell_hi,
            ranges: self.cells.superblock_ranges(),
        }
    }
}

/// The value ranges of blocks of [`SUPERBLOCK`]³ macrocells, for walks that judge long
/// stretches of a ray first (the ordered MIP walk): a superblock holds exactly the
/// macrocells `SUPERBLOCK·s … SUPERBLOCK·s + SUPERBLOCK − 1` per axis, and its range is the
/// union of theirs ([`Macrocells::superblock_ranges`]).
#[derive(Debug, Clone)]
pub(crate) struct Superblocks<'a> {
    dims: [usize; 3],
    hi: [f32; 3],
    cell_hi: [usize; 3],
    ranges: &'a [Span],
}

impl Superblocks<'_> {
    const CELLS: usize = SUPERBLOCK * MACROCELL;

    /// The range of the superblock whose cells hold the sample at `p`, and its coordinates.
    #[inline(always)]
    pub fn range(&self, p: Vec3) -> (Span, [usize; 3]) {
        let axis = |a: usize| {
            let x = p[a].max(0.0).min(self.hi[a]);
            ((x as i32 as usize).min(self.cell_hi[a]) / Self::CELLS).min(self.dims[a] - 1)
        };
        let c = [axis(0), axis(1), axis(2)];
        (self.ranges[c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])], c)
    }

    /// [`SkipGrid::samples_inside_fast`] for superblock `c`.
    #[inline(always)]
    pub fn samples_inside_fast(&self, p: Vec3, step: Vec3, inverse: Vec3, c: [usize; 3]) -> u32 {
        samples_before_exit(p, step, c, Self::CELLS, |margin, a| margin * inverse[a])
    }
}

/// The samples from `p` by `step` that stay a thousandth of a voxel inside the exit faces
/// of block `c` (of `size`³ cells), `per_step(distance − 10⁻³, axis)` turning each axis's
/// distance into steps (axes whose step is below 10⁻¹² do not bound it; `u32::MAX` for a
/// zero step).
#[inline(always)]
fn samples_before_exit(
    p: Vec3,
    step: Vec3,
    c: [usize; 3],
    size: usize,
    per_step: impl Fn(f32, usize) -> f32,
) -> u32 {
    let mut k = f32::INFINITY;
    for a in 0..3 {
        let d = step[a];
        if d.abs() < 1e-12 {
            continue;
        }
        let lo = (c[a] * size) as f32;
        let dist = if d > 0.0 { lo + size as f32 - p[a] } else { p[a] - lo };
        k = k.min(per_step(dist - 1e-3, a));
    }
    if k.is_finite() {
        k.max(0.0) as u32
    } else {
        // A zero step: every sample is at p.
        u32::MAX
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::{Geometry, Volume, VoxelType};

    #[test]
    fn samples_inside_stop_before_the_exit_face() {
        let g = Geometry::new([33, 33, 33]).unwrap();
        let v = Volume::from_fn(g, VoxelType::U8, |i, _, _| i as f32);
        let cells = v.macrocells();
        let grid = SkipGrid::new(&cells, v.dims(), false, |r| r.max > 20.0);
        assert!(grid.visible_share() > 0.0 && grid.visible_share() < 1.0);
        let p = Vec3::new(1.0, 3.0, 3.0);
        let (b, c) = grid.block(p);
        assert_eq!((b.visible, b.range, c), (false, Span::new(0.0, 8.0), [0, 0, 0]));
        // Steps of 0.5 along x from 1: 13 more samples reach x = 7.5, still in block 0; the
        // next would be on the face x = 8, which belongs to block 1.
        assert_eq!(grid.samples_inside(p, Vec3::new(0.5, 0.0, 0.0), c), 13);
        assert_eq!(grid.samples_inside(p, Vec3::new(-0.5, 0.0, 0.0), c), 1);
        let (b, c) = grid.block(Vec3::new(8.0, 3.0, 3.0));
        assert_eq!((b.range, c), (Span::new(8.0, 16.0), [1, 0, 0]));
    }

    #[test]
    fn superblocks_hold_their_macrocells_and_runs_stay_inside() {
        let g = Geometry::new([70, 41, 33]).unwrap();
        let value =
            |i: usize, j: usize, k: usize| ((i * 7919 + j * 104_729 + k * 1_299_709) % 251) as f32;
        let v = Volume::from_fn(g, VoxelType::U8, value);
        let cells = v.macrocells();
        let grid = SkipGrid::new(&cells, v.dims(), false, |_| true);
        let blocks = grid.superblocks();
        // 69 cells along x → 9 macrocells → 3 superblocks; 40 → 5 → 2; 32 → 4 → 1.
        assert_eq!(blocks.dims, [3, 2, 1]);
        let mut steps = 0;
        for n in 0..2000u32 {
            // Points over the grid and a little beyond it (clamped as the samples are).
            let f =
                |m: u32, len: f32| ((n.wrapping_mul(m) % 1000) as f32 / 1000.0) * (len + 4.0) - 2.0;
            let p = Vec3::new(f(7919, 69.0), f(104_729, 40.0), f(15_485_863, 32.0));
            let (range, c) = blocks.range(p);
            let (fine, m) = grid.range(p);
            assert_eq!(m.map(|m| m / SUPERBLOCK), c, "at {p}");
            assert!(range.min <= fine.min && fine.max <= range.max, "at {p}");
            let step = Vec3::new(0.37, -0.21, 0.13) * if n % 2 == 0 { 1.0 } else { -1.0 };
            let inside = blocks.samples_inside_fast(p, step, step.abs().recip(), c);
            for j in 1..=inside.min(200) {
                assert_eq!(blocks.range(p + step * j as f32).1, c, "sample {j} from {p}");
                steps += 1;
            }
        }
        assert!(steps > 10_000, "{steps} samples checked");
        // Each superblock's range is the union of its macrocells'.
        let [mx, my, mz] = cells.dims();
        for (s, range) in blocks.ranges.iter().enumerate() {
            let (a, b) = (s % 3, s / 3);
            let mut union = Span::EMPTY;
            for z in 0..mz {
                for y in (b * SUPERBLOCK..(b + 1) * SUPERBLOCK).filter(|&y| y < my) {
                    for x in (a * SUPERBLOCK..(a + 1) * SUPERBLOCK).filter(|&x| x < mx) {
                        let r = cells.ranges()[cells.index(x, y, z)];
                        union = union.union(r);
                    }
                }
            }
            assert_eq!(*range, union, "superblock {s}");
        }
    }
}
