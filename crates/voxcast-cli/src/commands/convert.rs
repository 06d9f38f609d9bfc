//! `voxcast convert IN OUT`: read any volume voxcast reads, write it by OUT's extension.

use anyhow::{bail, Result};
use clap::Args;
use std::path::PathBuf;

use voxcast_io::bricks::Regions;
use voxcast_io::nrrd::{write_nrrd, NrrdEncoding, NrrdWriteOptions};
use voxcast_io::zarr::{Codec, LevelCount, Ngff, PyramidOptions};

use super::input::VolumeInput;

/// Arguments of `voxcast convert`.
#[derive(Debug, Args)]
pub struct ConvertCommand {
    #[command(flatten)]
    input: VolumeInput,
    /// Multiscale input (OME-Zarr): the level to read, 0 the finest [default: 0]
    #[arg(long, help_heading = "Input")]
    level: Option<usize>,
    /// Output: .nrrd (attached header), .nii or .nii.gz (NIfTI-1), .raw (little-endian voxels), or .ome.zarr (an OME-Zarr 0.5 pyramid)
    output: PathBuf,
    /// NRRD output: raw or gzip
    #[arg(long, default_value = "raw")]
    encoding: NrrdEncoding,
    /// Inputs whose voxels take more are converted in a stream (raw to .nrrd, .raw or .ome.zarr; OME-Zarr to .ome.zarr), never read whole [default: half of the available memory]
    #[arg(long, value_parser = crate::large::parse_size)]
    memory_limit: Option<u64>,
    #[command(flatten)]
    pyramid: PyramidArgs,
}

/// How an OME-Zarr pyramid is written.
#[derive(Debug, Args)]
#[command(next_help_heading = "OME-Zarr output")]
struct PyramidArgs {
    /// Chunk side, voxels (the inner chunk where sharded)
    #[arg(long, default_value_t = 128)]
    chunk: usize,
    /// Levels: auto (halve until the coarsest fits one chunk) or a count, level 0 included
    #[arg(long, default_value = "auto")]
    levels: LevelCount,
    /// Chunk compression: zstd, gzip, blosc or none
    #[arg(long, default_value = "zstd")]
    codec: Codec,
    /// Shard side, voxels (a multiple of --chunk): chunks grouped into one file per shard (NGFF 0.5)
    #[arg(long)]
    shard: Option<usize>,
    /// OME-Zarr version: 0.5 (Zarr v3) or 0.4 (Zarr v2)
    #[arg(long, default_value = "0.5")]
    ngff: Ngff,
}

impl ConvertCommand {
    /// Reads and writes.
    pub fn run(mut self) -> Result<()> {
        self.input.level = self.level;
        let name =
            self.output.file_name().and_then(|n| n.to_str()).unwrap_or("").to_ascii_lowercase();
        let (limit, _) = crate::large::memory_limit(self.memory_limit);
        if name.ends_with(".zarr") {
            return self.write_pyramid(limit);
        }
        // Reading and writing count no steps here: a spinner (after a second, on a terminal).
        let _spinner = crate::progress::Progress::spinner("converting");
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
            drop(_spinner);
            let [x, y, z] = volume.dims();
            eprintln!(
                "wrote {}: {x}x{y}x{z} {} little-endian (read it back with --dims {x},{y},{z} --type {})",
                self.output.display(),
                volume.voxel_type(),
                volume.voxel_type()
            );
        } else {
            bail!(
                "{}: unknown output type (write .nrrd, .nii, .nii.gz, .raw or .ome.zarr)",
                self.output.display()
            );
        }
        Ok(())
    }
}

impl ConvertCommand {
    /// Writes an OME-Zarr pyramid, streaming the input where it is above the memory limit
    /// (a raw file, or a level of a Zarr store) and from memory otherwise.
    fn write_pyramid(&self, limit: u64) -> Result<()> {
        let scene = self.input.scene();
        let p = &self.pyramid;
        let options = PyramidOptions {
            chunk: p.chunk,
            levels: p.levels,
            codec: p.codec,
            shard: p.shard,
            ngff: p.ngff,
        };
        let pyramid = crate::levels::open(&scene)?;
        let scene = crate::levels::resolve(&scene, pyramid.as_ref())?;
        let name = std::path::Path::new(&self.input.input)
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("volume")
            .to_owned();
        let write = |source: &dyn Regions| -> Result<()> {
            let bar = crate::progress::Progress::bar(0, "chunks");
            let progress = |done: u64, total: u64| crate::progress::set(&bar, done, total);
            let written =
                voxcast_io::zarr::write_pyramid(source, &self.output, &name, &options, &progress)?;
            drop(bar);
            for w in &written.warnings {
                eprintln!("warning: {}: {w}", self.output.display());
            }
            let dims: Vec<String> = written
                .levels
                .iter()
                .map(|l| format!("{}x{}x{}", l.dims[0], l.dims[1], l.dims[2]))
                .collect();
            eprintln!(
                "wrote {}: {} levels ({}), {} stored",
                self.output.display(),
                written.levels.len(),
                dims.join(", "),
                crate::large::show_size(written.stored_bytes)
            );
            Ok(())
        };
        if let Some(p) = &pyramid {
            return write(&crate::levels::selected(&scene, p)?);
        }
        if let Some(file) = crate::large::oversized(&scene, limit)? {
            return write(&file);
        }
        let opened = crate::large::open_in_memory(&scene, limit)?;
        write(&opened.volume)
    }
}
