//! Multiscale inputs (OME-Zarr, plain Zarr arrays): the level a frame renders (`--level N`, or
//! `auto`: [`voxcast::render::lod`]), the channel and frame, and what reading them cost.
//!
//! A level renders as the volume it holds: its own grid (spacing and origin from its scale
//! and translation), the camera framed on it, the step in its voxels.

use anyhow::{bail, Result};

use voxcast::Volume;
use voxcast_io::zarr::{LevelRegions, Pyramid};
use voxcast_scene::{LevelChoice, Scene};

use crate::scene::cli;

/// The input's pyramid, where it is a Zarr store.
pub fn open(scene: &Scene) -> Result<Option<Pyramid>> {
    let Some(input) = scene.input.as_deref() else { return Ok(None) };
    let path = std::path::Path::new(input);
    if !voxcast_io::zarr::is_zarr(path) {
        return Ok(None);
    }
    Ok(Some(Pyramid::open(path)?))
}

/// The scene with its level made a number: `auto` chosen for the scene's camera and image
/// size, an absent level 0. `--level` on an input of one level takes only `0` or `auto`.
pub fn resolve(scene: &Scene, pyramid: Option<&Pyramid>) -> Result<Scene> {
    let Some(p) = pyramid else {
        if let Some(LevelChoice::Index(n)) = scene.level.filter(|l| *l != LevelChoice::Index(0)) {
            bail!(
                "--level {n}: {} has one level (levels come from an OME-Zarr pyramid: voxcast convert IN out.ome.zarr writes one)",
                scene.input.as_deref().unwrap_or("the input")
            );
        }
        let mut s = scene.clone();
        s.level = None;
        return Ok(s);
    };
    let level = match scene.level {
        None => 0,
        Some(LevelChoice::Index(n)) => n,
        Some(LevelChoice::Auto) => {
            let levels = p.geometries();
            let camera = scene.camera(&levels[0]).map_err(cli)?;
            voxcast::render::lod::choose_level(&levels, &camera)
        }
    };
    // Checked here, so that a wrong level, channel or frame is one line before any work.
    p.select(level, scene.channel, scene.frame)?;
    let mut s = scene.clone();
    s.level = Some(LevelChoice::Index(level));
    Ok(s)
}

/// Where `scene` (before [`resolve`]) lets the level change on its own (`--level auto`), level
/// 0's grid: the transfer function's unit distance is pinned to its voxel
/// ([`voxcast::render::lod::pinned_transfer`]) so the picture keeps its brightness whichever
/// level is drawn. `None` for an explicit level, which renders as the volume it holds.
pub fn pinned_to(scene: &Scene, pyramid: Option<&Pyramid>) -> Option<voxcast::Geometry> {
    (scene.level == Some(LevelChoice::Auto)).then_some(())?;
    pyramid.map(|p| p.geometry(0).clone())
}

/// The level, channel and frame a resolved scene names.
pub fn selected<'a>(scene: &Scene, pyramid: &'a Pyramid) -> Result<LevelRegions<'a>> {
    let level = match scene.level {
        Some(LevelChoice::Index(n)) => n,
        _ => 0,
    };
    Ok(pyramid.select(level, scene.channel, scene.frame)?)
}

/// The level a resolved scene names, read whole within `limit` bytes.
pub fn read(scene: &Scene, pyramid: &Pyramid, limit: u64) -> Result<Volume> {
    let limits = voxcast_io::Limits::new(voxcast::volume::MAX_VOXELS, limit);
    let level = selected(scene, pyramid)?;
    Ok(level.read_all(&limits)?)
}

/// True when the level a resolved scene names takes more than `limit` bytes.
pub fn oversized(scene: &Scene, pyramid: &Pyramid, limit: u64) -> Result<bool> {
    let level = selected(scene, pyramid)?;
    let bytes = level.geometry().voxel_count() as u64 * level.voxel_type().size_bytes() as u64;
    Ok(bytes > limit)
}

/// One line on stderr: the level drawn and the bytes read from the store.
pub fn report(scene: &Scene, pyramid: &Pyramid) {
    let Ok(level) = selected(scene, pyramid) else { return };
    let [x, y, z] = level.geometry().dims();
    eprintln!(
        "{}: level {} of {} ({x}x{y}x{z} voxels): read {} bytes in {} reads",
        pyramid.path().display(),
        level.level(),
        pyramid.levels(),
        pyramid.bytes_read(),
        pyramid.reads()
    );
}
