//! `voxcast slice`: one plane of a volume, trilinearly interpolated, to a PNG — an axis
//! slice (`--axis z --index K`) or an oblique plane (`--origin x,y,z --normal a,b,c`),
//! coloured by window/level (default: the full data range) or by a transfer function.

use anyhow::{bail, Result};
use clap::Args;
use std::path::PathBuf;

use glam::DVec3;
use voxcast::composite::Background;
use voxcast::reslice::{extract_slice, SliceAxis, SliceOptions, SlicePlane};
use voxcast_io::png::{write_png, BitDepth};

use voxcast_scene::{parse, Scene, Size};

use super::input::VolumeInput;
use crate::scene::cli;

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
            let summary = scene.uses_auto(false).then(|| volume.value_summary());
            let tf = scene
                .transfer_function(&volume.value_range(), summary.as_deref(), None)
                .map_err(cli)?;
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
