//! `voxcast phantom`: write a built-in phantom as a raw file.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

use voxcast::phantom::PhantomSpec;
use voxcast_io::raw::write_raw;

/// Arguments of `voxcast phantom`.
#[derive(Debug, Args)]
pub struct PhantomCommand {
    /// NAME[:N[:TYPE]], e.g. marschner-lobb:256:u8
    spec: String,
    /// Output raw file (little-endian). Name it NAME_XxYxZ_TYPE.raw to read it back without --dims.
    #[arg(short, long)]
    output: PathBuf,
}

impl PhantomCommand {
    /// Generates and writes.
    pub fn run(self) -> Result<()> {
        let spec = self.spec.strip_prefix(voxcast_io::open::PHANTOM_PREFIX).unwrap_or(&self.spec);
        let volume = PhantomSpec::parse(spec)?.generate()?;
        write_raw(&self.output, &volume)?;
        Ok(())
    }
}
