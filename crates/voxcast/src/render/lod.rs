//! Levels of detail: which level of a pyramid a frame renders.
//!
//! The coarsest level whose voxel (its largest spacing) still projects to at most about one
//! pixel — [`PIXELS_PER_VOXEL`] — where the volume comes nearest the camera: one level for the
//! whole frame, chosen at the nearest corner of the finest level's bounds, so that no part of
//! the volume is drawn coarser than its pixels (parts further away could take a coarser
//! level; per-brick levels are not done yet).
//!
//! The sampling step is in voxels of the level drawn and opacity is corrected for it. The
//! transfer function's opacity is that of a slab of its unit distance, by default one voxel
//! of the volume sampled — so a level 2× coarser, sampled half as often per world length,
//! would be more transparent. Where levels change on their own (`--level auto`, the viewer)
//! the unit distance is pinned to level 0's voxel ([`pinned_transfer`]), so the picture keeps
//! its brightness across levels; `--level N` renders the volume the level holds, as a file of
//! it renders.

use crate::camera::Camera;
use crate::classify::TransferFunction;
use crate::volume::Geometry;

/// `tf` with its unit distance pinned to one voxel of `finest` (its smallest spacing) where
/// it gives none: the same frame at level 0, the same opacity per world length at others.
pub fn pinned_transfer(tf: TransferFunction, finest: &Geometry) -> TransferFunction {
    if tf.unit_distance().is_some() {
        return tf;
    }
    tf.clone().with_unit_distance(finest.min_spacing()).unwrap_or(tf)
}

/// How many pixels a voxel of the chosen level may cover: about one.
pub const PIXELS_PER_VOXEL: f64 = 1.0;

/// The level of `levels` (finest first) that `camera` should draw.
pub fn choose_level(levels: &[Geometry], camera: &Camera) -> usize {
    let Some(finest) = levels.first() else { return 0 };
    let pixel = finest
        .world_corners()
        .iter()
        .map(|&c| camera.pixel_size_at(c))
        .try_fold(f64::INFINITY, |m, s| s.map(|s| m.min(s)));
    // A corner at or behind the eye: the camera is in the volume, every level is too coarse.
    let Some(pixel) = pixel.filter(|p| p.is_finite() && *p > 0.0) else { return 0 };
    let voxel = |g: &Geometry| g.spacing().into_iter().fold(0.0, f64::max);
    (0..levels.len())
        .rev()
        .find(|&i| voxel(&levels[i]) <= PIXELS_PER_VOXEL * pixel * (1.0 + 1e-9))
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Orbit;

    fn pyramid(n: usize, levels: usize) -> Vec<Geometry> {
        (0..levels)
            .map(|k| {
                let f = (1usize << k) as f64;
                Geometry::with_spacing([n >> k; 3], [f; 3])
                    .unwrap()
                    .with_origin([(f - 1.0) / 2.0; 3])
                    .unwrap()
            })
            .collect()
    }

    #[test]
    fn smaller_images_take_coarser_levels() {
        let levels = pyramid(256, 5);
        let pick = |size: usize| {
            let camera = Camera::orbit(&levels[0], &Orbit::default(), size, size).unwrap();
            choose_level(&levels, &camera)
        };
        // At 512 pixels a voxel of level 0 is under a pixel; at 64 about 5 voxels are one.
        assert_eq!(pick(1024), 0);
        assert!(pick(64) >= 2, "{}", pick(64));
        assert!(pick(16) > pick(64));
        // Never beyond the last level.
        assert_eq!(pick(1), 4);
    }
}
