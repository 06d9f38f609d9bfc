//! `voxcast slice`: one plane of a volume, trilinearly interpolated, to a PNG — an axis
//! slice (`--axis z --index K`) or an oblique plane (`--origin x,y,z --normal a,b,c`),
//! coloured by window/level (default: the full data range) or by a transfer function.

use anyhow::{bail, Result};
use clap::Args;
use std::path::PathBuf;

use glam::DVec3;
use voxcast::composite::Background;
use voxcast::slice::{extract_slice, SliceAxis, SliceOptions, SlicePlane};
use voxcast::volume::VoxelType;
use voxcast::Volume;
use voxcast_io::png::{write_png, BitDepth};

use voxcast_io::Endian;
use voxcast_scene::{parse, Scene, Size};

use crate::scene::{cli, open_volume};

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
    /// Voxel spacing along x, y, z (world units)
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
            ..Default::default()
        }
    }

    /// Opens the volume, as `render` does.
    pub fn open(&self) -> Result<Volume> {
        open_volume(&self.scene())
    }
}

/// Arguments of `voxcast slice`.
#[derive(Debug, Args)]
pub struct SliceCommand {
    #[command(flatten)]
    input: VolumeInput,
    /// Axis slice: the axis the plane is perpendicular to (x, y or z)
    #[arg(long, requires = "index", conflicts_with_all = ["origin", "normal"], help_heading = "Plane")]
    axis: Option<SliceAxis>,
    /// Axis slice: the voxel index along the axis
    #[arg(long, requires = "axis", help_heading = "Plane")]
    index: Option<usize>,
    /// Oblique plane: a point on it, world coordinates
    #[arg(long, value_parser = parse::f64x3, allow_hyphen_values = true, requires = "normal", help_heading = "Plane")]
    origin: Option<[f64; 3]>,
    /// Oblique plane: its normal, world coordinates
    #[arg(long, value_parser = parse::f64x3, allow_hyphen_values = true, requires = "origin", help_heading = "Plane")]
    normal: Option<[f64; 3]>,
    /// Window width W (grey ramp from L − W/2 to L + W/2) [default: the data range]
    #[arg(long, allow_hyphen_values = true, help_heading = "Colour")]
    window: Option<f64>,
    /// Window level (centre) L [default: the middle of the data range]
    #[arg(long, allow_hyphen_values = true, help_heading = "Colour")]
    level: Option<f64>,
    /// Colour by a transfer function file instead (its opacity over the background)
    #[arg(long, conflicts_with_all = ["window", "level", "preset"], help_heading = "Colour")]
    tf: Option<PathBuf>,
    /// Colour by a transfer-function preset instead
    #[arg(long, conflicts_with_all = ["window", "level"], help_heading = "Colour")]
    preset: Option<String>,
    /// Background behind and around the slice: transparent, black, white, #rrggbb, r,g,b
    #[arg(long, default_value = "transparent", help_heading = "Colour")]
    background: Background,
    /// Image size WxH [default: one pixel per voxel (axis), or the plane's extent at --spacing-px]
    #[arg(long, help_heading = "Image")]
    size: Option<Size>,
    /// Oblique plane: world distance between pixel centres [default: the smallest voxel spacing]
    #[arg(long, help_heading = "Image")]
    spacing_px: Option<f64>,
    /// Output PNG
    #[arg(short, long, default_value = "slice.png")]
    output: PathBuf,
}

impl SliceCommand {
    /// Extracts, colours and writes the slice.
    pub fn run(self) -> Result<()> {
        let plane = match (self.axis, self.index, self.origin, self.normal) {
            (Some(axis), Some(index), None, None) => SlicePlane::Axis { axis, index },
            (None, None, Some(o), Some(n)) => {
                SlicePlane::Oblique { origin: DVec3::from(o), normal: DVec3::from(n) }
            }
            _ => bail!("give a plane: --axis x|y|z --index K, or --origin x,y,z --normal a,b,c"),
        };
        let background = self.background;
        let volume = self.input.open()?;
        let options =
            SliceOptions { size: self.size.map(|s| (s.0, s.1)), spacing_px: self.spacing_px };
        let slice = extract_slice(&volume, &plane, &options)?;
        let image = if self.tf.is_some() || self.preset.is_some() {
            let scene =
                Scene { tf: self.tf.clone(), preset: self.preset.clone(), ..Scene::default() };
            let tf = scene.transfer_function(&volume.value_range(), None).map_err(cli)?;
            slice.classify(&tf, background)
        } else {
            let r = volume.value_range();
            let window = self.window.unwrap_or(if r.width() > 0.0 { r.width() } else { 1.0 });
            let level = self.level.unwrap_or(0.5 * (r.min + r.max));
            slice.window_level(window, level, background)?
        };
        let alpha = background == Background::Transparent;
        write_png(&image, &self.output, BitDepth::Eight, alpha)?;
        Ok(())
    }
}
