//! The next level of a pyramid: which axes halve, and the mean of each block of voxels.
//!
//! An axis halves when it has more than one voxel and its spacing is less than 1.5 times the
//! smallest spacing of the axes that still have more than one voxel; so an anisotropic grid
//! (CT of 0.5 × 0.5 × 2 mm) halves its fine axes first until the voxels are about cubic, then
//! every axis. A coarse voxel is the mean of the fine voxels its block covers: 2 along a
//! halving axis (1 at an odd end), 1 along the others; integer means round half away from
//! zero.

use std::ops::Range;

use voxcast::volume::{VoxelData, VoxelType};
use voxcast::Volume;

/// The factor (1 or 2) per axis from a level of `dims` voxels of `spacing`.
pub fn factors(dims: [usize; 3], spacing: [f64; 3]) -> [usize; 3] {
    let finest = (0..3).filter(|&a| dims[a] > 1).map(|a| spacing[a]).fold(f64::INFINITY, f64::min);
    std::array::from_fn(|a| if dims[a] > 1 && spacing[a] < 1.5 * finest { 2 } else { 1 })
}

/// The dims of the next level.
pub fn next_dims(dims: [usize; 3], factors: [usize; 3]) -> [usize; 3] {
    std::array::from_fn(|a| dims[a].div_ceil(factors[a]))
}

/// The fine voxels of `out` (a box of the coarse level): `out` times the factors, clamped to
/// the fine level's `dims`.
pub fn source_box(
    out: &[Range<usize>; 3],
    factors: [usize; 3],
    dims: [usize; 3],
) -> [Range<usize>; 3] {
    std::array::from_fn(|a| out[a].start * factors[a]..(out[a].end * factors[a]).min(dims[a]))
}

/// The block means of `fine` (the voxels [`source_box`] gives for an output box of `dims`
/// voxels), in its type, x fastest.
pub fn mean(fine: &Volume, factors: [usize; 3], dims: [usize; 3]) -> VoxelData {
    let fd = fine.dims();
    let count = dims.iter().product::<usize>();
    // Sums row by row of the fine voxels, then each divided by its block's size.
    let mut sums = vec![0.0f64; count];
    voxcast::with_voxels!(fine.data(), v => {
        for z in 0..fd[2] {
            let k = z / factors[2];
            for y in 0..fd[1] {
                let out_row = dims[0] * (y / factors[1] + dims[1] * k);
                let row = &v[fd[0] * (y + fd[1] * z)..][..fd[0]];
                for (x, &value) in row.iter().enumerate() {
                    sums[out_row + x / factors[0]] += f64::from(value);
                }
            }
        }
    });
    let block = |c: usize, a: usize| ((c + 1) * factors[a]).min(fd[a]) - c * factors[a];
    let mut values = sums;
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            let base = dims[0] * (j + dims[1] * k);
            let yz = (block(j, 1) * block(k, 2)) as f64;
            for i in 0..dims[0] {
                values[base + i] /= yz * block(i, 0) as f64;
            }
        }
    }
    let round = |m: f64, lo: f64, hi: f64| m.round().clamp(lo, hi);
    match fine.voxel_type() {
        VoxelType::U8 => VoxelData::U8(
            values.iter().map(|&m| round(m, 0.0, 255.0) as u8).collect::<Vec<_>>().into(),
        ),
        VoxelType::U16 => VoxelData::U16(
            values.iter().map(|&m| round(m, 0.0, 65535.0) as u16).collect::<Vec<_>>().into(),
        ),
        VoxelType::I16 => VoxelData::I16(
            values.iter().map(|&m| round(m, -32768.0, 32767.0) as i16).collect::<Vec<_>>().into(),
        ),
        VoxelType::F32 => {
            VoxelData::F32(values.iter().map(|&m| m as f32).collect::<Vec<_>>().into())
        }
    }
}

/// The next level of `fine` in memory (the rule above, the NGFF half-voxel origin); `None`
/// once every axis has one voxel.
pub fn next_level(fine: &Volume) -> Option<Volume> {
    let g = fine.geometry();
    let dims = g.dims();
    if dims.iter().all(|&n| n == 1) {
        return None;
    }
    let f = factors(dims, g.spacing());
    let out = next_dims(dims, f);
    let data = mean(fine, f, out);
    let spacing: [f64; 3] = std::array::from_fn(|a| g.spacing()[a] * f[a] as f64);
    // The centre of the first block, in the fine grid's voxel coordinates.
    let corner = glam::DVec3::new(
        (f[0] as f64 - 1.0) / 2.0,
        (f[1] as f64 - 1.0) / 2.0,
        (f[2] as f64 - 1.0) / 2.0,
    );
    let geometry = voxcast::Geometry::with_spacing(out, spacing)
        .ok()?
        .with_direction(g.direction())
        .ok()?
        .with_origin(g.world_from_voxel(corner).to_array())
        .ok()?;
    Volume::new(geometry, data).ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use voxcast::Geometry;

    #[test]
    fn anisotropic_axes_wait_for_the_others() {
        assert_eq!(factors([64, 64, 64], [1.0; 3]), [2, 2, 2]);
        assert_eq!(factors([512, 512, 100], [0.5, 0.5, 2.0]), [2, 2, 1]);
        assert_eq!(factors([256, 256, 100], [1.0, 1.0, 2.0]), [2, 2, 1]);
        assert_eq!(factors([128, 128, 100], [2.0, 2.0, 2.0]), [2, 2, 2]);
        // An axis of one voxel stays, and does not hold the others back.
        assert_eq!(factors([64, 64, 1], [4.0, 4.0, 0.1]), [2, 2, 1]);
        assert_eq!(next_dims([5, 4, 3], [2, 2, 1]), [3, 2, 3]);
    }

    #[test]
    fn means_of_blocks_round_half_away_from_zero_and_cover_odd_ends() {
        let g = Geometry::with_spacing([3, 2, 1], [1.0; 3]).unwrap();
        let values = [1.0, 2.0, 10.0, 4.0, 4.0, 20.0];
        let v = Volume::from_fn(g, VoxelType::I16, |i, j, _| values[i + 3 * j]);
        let m = mean(&v, [2, 2, 1], [2, 1, 1]);
        // (1 + 2 + 4 + 4) / 4 = 2.75 → 3; (10 + 20) / 2 = 15.
        assert_eq!(m, VoxelData::I16(vec![3i16, 15].into()));
        let neg = Volume::from_fn(
            Geometry::with_spacing([2, 1, 1], [1.0; 3]).unwrap(),
            VoxelType::I16,
            |i, _, _| [-1.0, -2.0][i],
        );
        assert_eq!(mean(&neg, [2, 1, 1], [1, 1, 1]), VoxelData::I16(vec![-2i16].into()));
        let next = next_level(&v).unwrap();
        assert_eq!(next.dims(), [2, 1, 1]);
        assert_eq!(next.geometry().origin(), [0.5, 0.5, 0.0]);
        assert_eq!(next.geometry().spacing(), [2.0, 2.0, 1.0]);
        assert!(next_level(&next_level(&next).unwrap()).is_none());
        let out = [0..2, 0..1, 0..1];
        assert_eq!(source_box(&out, [2, 2, 1], [3, 2, 1]), [0..3, 0..2, 0..1]);
    }
}
