//! `voxcast convert IN OUT`: read any volume voxcast reads, write it by OUT's extension.

use anyhow::{bail, Result};
use clap::Args;
use std::path::PathBuf;

use voxcast_io::nrrd::{write_nrrd, NrrdEncoding, NrrdWriteOptions};

use super::input::VolumeInput;

/// Arguments of `voxcast convert`.
#[derive(Debug, Args)]
pub struct ConvertCommand {
    #[command(flatten)]
    input: VolumeInput,
    /// Output: .nrrd (attached header), .nii or .nii.gz (NIfTI-1), or .raw (little-endian voxels)
    output: PathBuf,
    /// NRRD output: raw or gzip
    #[arg(long, default_value = "raw")]
    encoding: NrrdEncoding,
    /// Inputs whose voxels take more are converted in a stream (raw to .nrrd or .raw), never read whole [default: half of the available memory]
    #[arg(long, value_parser = crate::large::parse_size)]
    memory_limit: Option<u64>,
}

impl ConvertCommand {
    /// Reads and writes.
    pub fn run(self) -> Result<()> {
        let name =
            self.output.file_name().and_then(|n| n.to_str()).unwrap_or("").to_ascii_lowercase();
        let (limit, _) = crate::large::memory_limit(self.memory_limit);
        if let Some(file) = crate::large::oversized(&self.input.scene(), limit)? {
            // The voxels in a stream, one z slice at a time.
            if name.ends_with(".nrrd") {
                let options = NrrdWriteOptions { encoding: self.encoding, space: file.space() };
                file.convert(&self.output, Some(&options))?;
            } else if name.ends_with(".raw") {
                file.convert(&self.output, None)?;
            } else {
                bail!(
                    "{}: an input above the memory limit ({}) converts to .nrrd or .raw only",
                    self.output.display(),
                    crate::large::show_size(limit)
                );
            }
            return Ok(());
        }
        let opened = crate::large::open_in_memory(&self.input.scene(), limit)?;
        let volume = &opened.volume;
        if name.ends_with(".nrrd") {
            let options = NrrdWriteOptions { encoding: self.encoding, space: opened.space };
            write_nrrd(&self.output, volume, &options)?;
        } else if name.ends_with(".nii") || name.ends_with(".nii.gz") {
            voxcast_io::write_nifti_in_space(
                volume,
                opened.space,
                &self.output,
                name.ends_with(".gz"),
            )?;
        } else if name.ends_with(".raw") {
            voxcast_io::raw::write_raw(&self.output, volume)?;
            let [x, y, z] = volume.dims();
            eprintln!(
                "wrote {}: {x}x{y}x{z} {} little-endian (read it back with --dims {x},{y},{z} --type {})",
                self.output.display(),
                volume.voxel_type(),
                volume.voxel_type()
            );
        } else {
            bail!(
                "{}: unknown output type (write .nrrd, .nii, .nii.gz or .raw)",
                self.output.display()
            );
        }
        Ok(())
    }
}
