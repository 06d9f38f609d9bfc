//! Which level of a volume's pyramid a frame draws, and the frame's settings on that level.
//!
//! - Not interacting: [`choose_level`] for the frame's camera — the coarsest level whose
//!   voxel projects to at most about a pixel, which is level 0 at the usual sizes.
//! - Interacting (the user is dragging): [`choose_level`] for the image shrunk
//!   [`INTERACTING_DIVISOR`] times on each side (about 16× fewer samples), and at least one
//!   level coarser than the fine choice where there is one.
//!
//! Every level is seen through one camera, framed on level 0's grid, so the picture does not
//! move between levels. The settings are the frame's: the step counts voxels of the volume
//! sampled, so it is in the drawn level's voxels; the crop box, given in level 0's voxels,
//! is carried to the level's through the world. The transfer function's unit distance (the
//! slab thickness its opacities are for; one voxel of the volume sampled when the TF gives
//! none) is pinned to level 0's voxel ([`pinned_transfer`]): opacity correction,
//! `α' = 1 − (1 − α)^(Δs/unit)`, then gives the same opacity per world length at every
//! level, and a coarse frame keeps the fine one's brightness. Left to the level's own
//! voxel, a level 2× coarser would put half as many samples of the same opacity along
//! each ray: half the optical depth.

use glam::DVec3;

use voxcast::camera::Camera;
use voxcast::render::lod::choose_level;
use voxcast::render::{CropBox, RenderError, RenderSettings};
use voxcast::volume::Geometry;
use voxcast::Volume;
use voxcast_scene::{Scene, SceneError, Size};

/// An interacting frame's level is chosen for its image this many times smaller on each
/// side.
pub const INTERACTING_DIVISOR: usize = 4;

/// The level of `levels` (finest first) a frame of `scene` seen by `camera` (framed on
/// level 0) wants.
pub fn wanted_level(
    levels: &[Geometry],
    scene: &Scene,
    camera: &Camera,
    interacting: bool,
) -> Result<usize, SceneError> {
    let fine = choose_level(levels, camera);
    if !interacting || levels.len() < 2 {
        return Ok(fine);
    }
    let mut small = scene.clone();
    let d = INTERACTING_DIVISOR;
    small.size = Some(Size((camera.width() / d).max(1), (camera.height() / d).max(1)));
    let coarse = choose_level(levels, &small.camera(&levels[0])?);
    Ok(coarse.max(fine + 1).min(levels.len() - 1))
}

/// The frame's `settings` (made for level 0, `finest`) on `level`, checked against its
/// voxels (an isovalue outside a coarse level's range is an error here: the caller takes a
/// finer level).
pub fn settings_on_level(
    settings: &RenderSettings,
    finest: &Geometry,
    level: &Volume,
) -> Result<RenderSettings, RenderError> {
    let mut out = settings.clone();
    if level.geometry() != finest {
        if let Some(crop) = &mut out.clip.crop {
            *crop = carry_crop(crop, finest, level.geometry());
        }
    }
    out.validate_for(level)?;
    Ok(out)
}

/// A crop box in `from`'s voxels as a box in `to`'s, through the world, kept inside `to`.
fn carry_crop(crop: &CropBox, from: &Geometry, to: &Geometry) -> CropBox {
    let to_voxel = |p: [f64; 3]| to.voxel_from_world(from.world_from_voxel(DVec3::from(p)));
    let (a, b) = (to_voxel(crop.lo), to_voxel(crop.hi));
    let (lo, hi) = (a.min(b), a.max(b));
    let top = to.dims().map(|n| (n - 1) as f64);
    CropBox {
        lo: std::array::from_fn(|i| lo[i].clamp(0.0, top[i])),
        hi: std::array::from_fn(|i| hi[i].clamp(0.0, top[i])),
    }
}

pub use voxcast::render::lod::pinned_transfer;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::levels::Levels;
    use voxcast::classify::TransferFunction;
    use voxcast::phantom::Phantom;
    use voxcast::VoxelType;

    #[test]
    fn interacting_frames_take_a_coarser_level_at_the_same_size() {
        let levels = Levels::in_memory(Phantom::Sphere.generate(128, VoxelType::U8).unwrap());
        let levels = levels.geometries();
        assert_eq!(levels.len(), 2);
        let scene = Scene::from_json_str(r#"{"size": "512x512"}"#).unwrap();
        let camera = scene.camera(&levels[0]).unwrap();
        assert_eq!(wanted_level(levels, &scene, &camera, false).unwrap(), 0);
        assert_eq!(wanted_level(levels, &scene, &camera, true).unwrap(), 1);
        // At 16 pixels even the fine frame is coarse, and there is nothing coarser.
        let tiny = Scene::from_json_str(r#"{"size": "16x16"}"#).unwrap();
        let camera = tiny.camera(&levels[0]).unwrap();
        assert_eq!(wanted_level(levels, &tiny, &camera, false).unwrap(), 1);
        assert_eq!(wanted_level(levels, &tiny, &camera, true).unwrap(), 1);
    }

    #[test]
    fn a_crop_box_covers_the_same_world_box_on_a_coarser_level() {
        let fine = Geometry::with_spacing([64, 64, 64], [0.5; 3]).unwrap();
        // The next level: twice the spacing, the first voxel at the centre of the first 2³.
        let coarse =
            Geometry::with_spacing([32, 32, 32], [1.0; 3]).unwrap().with_origin([0.25; 3]).unwrap();
        let whole = CropBox { lo: [0.0; 3], hi: [63.0; 3] };
        assert_eq!(carry_crop(&whole, &fine, &coarse), CropBox { lo: [0.0; 3], hi: [31.0; 3] });
        let part = CropBox { lo: [8.5, 0.0, 20.5], hi: [40.5, 63.0, 30.5] };
        let carried = carry_crop(&part, &fine, &coarse);
        assert_eq!(carried.lo, [4.0, 0.0, 10.0]);
        assert_eq!(carried.hi, [20.0, 31.0, 15.0]);
    }

    #[test]
    fn the_unit_distance_is_pinned_to_level_zero_unless_given() {
        let finest = Geometry::with_spacing([8, 8, 8], [0.5, 0.25, 1.0]).unwrap();
        let tf = TransferFunction::grey_ramp(0.0, 1.0);
        assert_eq!(pinned_transfer(tf.clone(), &finest).unit_distance(), Some(0.25));
        let given = tf.with_unit_distance(3.0).unwrap();
        assert_eq!(pinned_transfer(given, &finest).unit_distance(), Some(3.0));
    }
}
