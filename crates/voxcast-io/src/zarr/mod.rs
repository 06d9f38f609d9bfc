//! OME-Zarr (NGFF 0.4 and 0.5) and plain Zarr arrays (v2 and v3), through `zarrs` and
//! `ome_zarr_metadata`: reading any level, any box of it (only the chunks that hold it), and
//! writing pyramids.
//!
//! The store is zarrs' file-system store behind its storage traits ([`pyramid::Store`]), so
//! an HTTP or object store can be put in its place; none is built in (this tool reads local
//! files).

mod downsample;
mod guard;
mod multiscales;
mod pyramid;
mod write;

use std::path::Path;

pub use downsample::{factors as downsample_factors, next_level};
pub use multiscales::{Axis, AxisKind};
pub use pyramid::{LevelRegions, Pyramid, MAX_CHUNK_BYTES};
pub use write::{
    plan, write_pyramid, Codec, LevelCount, Ngff, PlannedLevel, PyramidOptions, Written,
};

use crate::bricks::Regions;
use crate::limits::Limits;
use crate::opened::Opened;
use crate::IoError;

/// True when `path` is a folder holding Zarr metadata (v3 `zarr.json`, v2 `.zgroup` or
/// `.zarray`).
pub fn is_zarr(path: &Path) -> bool {
    path.is_dir() && ["zarr.json", ".zgroup", ".zarray"].iter().any(|f| path.join(f).is_file())
}

/// What to read of a store.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Selection {
    /// The level (0, the finest, by default).
    pub level: Option<usize>,
    /// The channel (0 by default).
    pub channel: Option<usize>,
    /// The time point (0 by default).
    pub frame: Option<usize>,
}

/// Reads one level of the store at `path` whole, within `limits`.
pub fn read_zarr(path: &Path, selection: &Selection, limits: &Limits) -> Result<Opened, IoError> {
    let pyramid = Pyramid::open(path)?;
    let level = pyramid.select(selection.level.unwrap_or(0), selection.channel, selection.frame)?;
    let volume = level.read_all(limits)?;
    let mut warnings = Vec::new();
    let (frames, channels) = pyramid.frames_and_channels();
    if channels > 1 && selection.channel.is_none() {
        warnings.push(format!("{channels} channels: reading channel 0 (choose with --channel)"));
    }
    if frames > 1 && selection.frame.is_none() {
        warnings.push(format!("{frames} time points: reading frame 0 (choose with --frame)"));
    }
    let format = if pyramid.ngff_version().is_some() { "OME-Zarr" } else { "Zarr" };
    Ok(Opened { volume, format, space: None, warnings })
}

impl Regions for LevelRegions<'_> {
    fn geometry(&self) -> &voxcast::Geometry {
        LevelRegions::geometry(self)
    }
    fn voxel_type(&self) -> voxcast::volume::VoxelType {
        LevelRegions::voxel_type(self)
    }
    fn read_region(
        &self,
        region: &[std::ops::Range<usize>; 3],
    ) -> Result<voxcast::Volume, IoError> {
        LevelRegions::read_region(self, region)
    }
}
