//! A distance field: each voxel holds its Euclidean distance, in voxels, from the grid centre.
//!
//! v(i, j, k) = √((i − c)² + (j − c)² + (k − c)²), c = (n − 1)/2 ([`sphere_center`]), so the
//! isosurface at value r is a sphere of radius r voxels about the centre of the bounds. The
//! natural range is [0, (n − 1)/2·√3] ([`sphere_max_distance`]): 0 at the centre (a voxel only
//! for odd n), the maximum at the eight corners.

use super::{sample as sample_grid, Region};
use crate::volume::{VoxelData, VoxelType};

/// The centre of an n³ grid in voxel coordinates: ((n − 1)/2, (n − 1)/2, (n − 1)/2).
pub fn sphere_center(n: usize) -> [f64; 3] {
    [(n as f64 - 1.0) / 2.0; 3]
}

/// The largest distance from the centre, at the corners: (n − 1)/2·√3.
pub fn sphere_max_distance(n: usize) -> f64 {
    (n as f64 - 1.0) / 2.0 * 3f64.sqrt()
}

pub(super) fn sample(n: usize, ty: VoxelType, range: [f64; 2], region: &Region) -> VoxelData {
    let c = sphere_center(n)[0];
    let d: Vec<f64> = (0..n).map(|i| i as f64 - c).collect();
    sample_grid(n, ty, range, region, |i, j, k| (d[i] * d[i] + d[j] * d[j] + d[k] * d[k]).sqrt())
}

#[cfg(test)]
mod tests {
    use super::super::Phantom;
    use super::*;

    #[test]
    fn voxels_hold_their_distance_from_the_centre() {
        for n in [16, 17] {
            let v = Phantom::Sphere.generate(n, VoxelType::F32).unwrap();
            let [cx, cy, cz] = sphere_center(n);
            for k in 0..n {
                for j in 0..n {
                    for i in 0..n {
                        let d = ((i as f64 - cx).powi(2)
                            + (j as f64 - cy).powi(2)
                            + (k as f64 - cz).powi(2))
                        .sqrt();
                        assert_eq!(v.value(i, j, k), d as f32, "n {n} ({i}, {j}, {k})");
                    }
                }
            }
        }
        let v = Phantom::Sphere.generate(17, VoxelType::F32).unwrap();
        assert_eq!(v.value(8, 8, 8), 0.0);
        assert_eq!(v.value(8, 8, 13), 5.0);
        assert_eq!(v.value(8, 0, 8), 8.0);
        assert!((v.value_range().max - sphere_max_distance(17)).abs() < 1e-5);
    }

    #[test]
    fn integer_types_span_zero_to_the_corner_distance() {
        let n = 16;
        assert_eq!(sphere_center(n), [7.5; 3]);
        assert!((sphere_max_distance(n) - 7.5 * 3f64.sqrt()).abs() < 1e-12);
        let v = Phantom::Sphere.generate(n, VoxelType::U8).unwrap();
        assert_eq!(v.value(0, 0, 0), 255.0);
        assert_eq!(v.value(15, 15, 0), 255.0);
        // (0.5, 0.5, 0.5) from the centre: √0.75 of 7.5√3, i.e. 1/15 of the range.
        assert_eq!(v.value(7, 8, 7), (255.0f64 / 15.0).round() as f32);
        let v = Phantom::Sphere.generate(n, VoxelType::U16).unwrap();
        assert_eq!(v.value(0, 15, 0), 65535.0);
    }
}
