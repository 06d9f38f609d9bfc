//! The volume a command reads: the input options `render` takes, without its rendering
//! options (`slice`, `isosurface`, `convert`).

use anyhow::Result;
use clap::Args;

use voxcast::volume::VoxelType;
use voxcast::Volume;
use voxcast_io::Endian;
use voxcast_scene::{parse, Scene};

use crate::scene::open_volume;

/// The volume to read: the input options `render` takes, without its rendering options.
#[derive(Debug, Clone, Args)]
pub struct VolumeInput {
    /// Volume file, or phantom:NAME[:N[:TYPE]]
    pub input: String,
    /// Raw input: voxels along x, y, z
    #[arg(long, value_parser = parse::usize3, help_heading = "Raw input")]
    pub dims: Option<[usize; 3]>,
    /// Raw input: voxel type (u8, u16, i16, f32)
    #[arg(long = "type", help_heading = "Raw input")]
    pub voxel_type: Option<VoxelType>,
    /// Voxel spacing along x, y, z (raw input, TIFF stacks; world units)
    #[arg(long, value_parser = parse::f64x3, help_heading = "Raw input")]
    pub spacing: Option<[f64; 3]>,
    /// Raw input: byte order (little, big)
    #[arg(long, help_heading = "Raw input")]
    pub endian: Option<Endian>,
    /// Raw input: bytes to skip before the voxels
    #[arg(long, help_heading = "Raw input")]
    pub header_bytes: Option<u64>,
    /// 4D input (NIfTI): the 3D frame to read, from 0 [default: 0]
    #[arg(long, help_heading = "Input")]
    pub frame: Option<usize>,
    /// DICOM folder: the Series Instance UID to read
    #[arg(long, help_heading = "Input")]
    pub series: Option<String>,
    /// Multi-channel input (OME-Zarr): the channel to read, from 0 [default: 0]
    #[arg(long, help_heading = "Input")]
    pub channel: Option<usize>,
    /// Multiscale input (OME-Zarr): the level to read, 0 the finest (set from the commands'
    /// own `--level`: `slice` has a window level of that name)
    #[arg(skip)]
    pub level: Option<usize>,
}

impl VolumeInput {
    /// These options as a scene (every other field unset).
    pub fn scene(&self) -> Scene {
        Scene {
            input: Some(self.input.clone()),
            dims: self.dims,
            voxel_type: self.voxel_type,
            spacing: self.spacing,
            endian: self.endian,
            header_bytes: self.header_bytes,
            frame: self.frame,
            series: self.series.clone(),
            channel: self.channel,
            level: self.level.map(voxcast_scene::LevelChoice::Index),
            ..Default::default()
        }
    }

    /// Opens the volume, as `render` does.
    pub fn open(&self) -> Result<Volume> {
        open_volume(&mut self.scene())
    }
}
