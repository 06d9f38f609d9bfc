//! A linear ramp along x: v(i, j, k) = i/(n − 1), 0 at the first voxel and 1 at the last.
//!
//! Trilinear interpolation reproduces it exactly and its gradient is (1/(n − 1), 0, 0)
//! everywhere, which makes it the simplest check of sampling and of transfer functions. With
//! n = 256 and `u8`, voxel i holds i.

use super::{sample as sample_grid, Region};
use crate::volume::{VoxelData, VoxelType};

pub(super) fn sample(n: usize, ty: VoxelType, range: [f64; 2], region: &Region) -> VoxelData {
    let last = (n - 1) as f64;
    sample_grid(n, ty, range, region, |i, _, _| i as f64 / last)
}

#[cfg(test)]
mod tests {
    use super::super::Phantom;
    use super::*;

    #[test]
    fn ramp_is_exact() {
        let n = 16;
        let v = Phantom::Ramp.generate(n, VoxelType::F32).unwrap();
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    assert_eq!(v.value(i, j, k), (i as f64 / 15.0) as f32);
                }
            }
        }
        assert_eq!(v.value(0, 3, 9), 0.0);
        assert_eq!(v.value(15, 3, 9), 1.0);
        let r = v.value_range();
        assert_eq!((r.min, r.max), (0.0, 1.0));
        assert!((r.mean - 0.5).abs() < 1e-7);
    }

    #[test]
    fn u8_ramp_of_256_holds_the_index() {
        let v = Phantom::Ramp.generate(256, VoxelType::U8).unwrap();
        for i in 0..256 {
            assert_eq!(v.value(i, 7, 200), i as f32);
        }
        let v = Phantom::Ramp.generate(2, VoxelType::I16).unwrap();
        assert_eq!((v.value(0, 1, 1), v.value(1, 0, 0)), (0.0, 32767.0));
    }
}
