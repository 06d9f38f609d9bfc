//! `voxcast isosurface`: the surface at one iso value, by marching cubes, to a PLY, OBJ or
//! STL mesh in world coordinates.

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

use voxcast::mesh::{marching_cubes, Boundary, IsoOptions};
use voxcast_io::mesh::{write_mesh, MeshFormat};

use super::input::VolumeInput;

/// Arguments of `voxcast isosurface`.
#[derive(Debug, Args)]
pub struct IsosurfaceCommand {
    #[command(flatten)]
    input: VolumeInput,
    /// Multiscale input (OME-Zarr): the level to read, 0 the finest [default: 0]
    #[arg(long, help_heading = "Input")]
    level: Option<usize>,
    /// The iso value (data units); must lie within the data range
    #[arg(long, allow_hyphen_values = true)]
    iso: f64,
    /// Treat outside the volume as below the iso value, closing the surface at the border
    #[arg(long)]
    cap: bool,
    /// PLY output: ascii instead of binary little endian
    #[arg(long)]
    ascii: bool,
    /// Output mesh: .ply, .obj or .stl
    #[arg(short, long)]
    output: PathBuf,
}

impl IsosurfaceCommand {
    /// Extracts and writes the mesh; prints its size and the time taken to stderr.
    pub fn run(mut self) -> Result<()> {
        self.input.level = self.level;
        let format = match MeshFormat::from_path(&self.output) {
            Some(MeshFormat::PlyBinary) if self.ascii => MeshFormat::PlyAscii,
            Some(f) => f,
            None => anyhow::bail!(
                "{}: the mesh output must end in .ply, .obj or .stl",
                self.output.display()
            ),
        };
        let volume = self.input.open()?;
        let boundary = if self.cap { Boundary::Closed } else { Boundary::Open };
        let start = std::time::Instant::now();
        let mesh = marching_cubes(&volume, self.iso, &IsoOptions { boundary })?;
        let elapsed = start.elapsed();
        write_mesh(&self.output, &mesh, format)
            .with_context(|| format!("cannot write {}", self.output.display()))?;
        eprintln!(
            "{} vertices, {} triangles, area {:.6}, marching cubes {:.1} ms",
            mesh.positions().len(),
            mesh.triangles().len(),
            mesh.area(),
            elapsed.as_secs_f64() * 1e3
        );
        Ok(())
    }
}
