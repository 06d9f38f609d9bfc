//! The `voxcast` command: parse, call the library, report. Every error is one line on
//! stderr and exit code 2.

/// `println!` that ignores a closed stdout (`voxcast info … | head` must not panic).
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

mod allocator;
mod backend;
mod commands;
#[cfg(feature = "mpi")]
mod distributed;
mod label;
mod large;
mod levels;
mod progress;
mod scene;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// voxcast — direct volume rendering of uniform grids.
#[derive(Debug, Parser)]
#[command(name = "voxcast", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Render a volume to a PNG image.
    Render(commands::render::RenderCommand),
    /// Print a volume's dims, spacing, origin, type, value range and histogram.
    Info(commands::info::InfoCommand),
    /// Render one view as slice, isosurface, MIP, LMIP, average and DVR side by side.
    Compare(commands::compare::CompareCommand),
    /// Time repeated renders: median and minimum ms per frame, samples per second.
    Bench(commands::bench::BenchCommand),
    /// Convert a volume to .nrrd, .nii, .nii.gz or .raw (by the output's extension).
    Convert(commands::convert::ConvertCommand),
    /// Write a built-in phantom to a raw file.
    Phantom(commands::phantom::PhantomCommand),
    /// Open the interactive viewer in a browser: an HTTP server on 127.0.0.1.
    Serve(commands::serve::ServeCommand),
    /// Write one plane of a volume (axis or oblique) to a PNG, by window/level or a TF.
    Slice(commands::slice::SliceCommand),
    /// Extract an isosurface by marching cubes to a PLY, OBJ or STL mesh.
    Isosurface(commands::isosurface::IsosurfaceCommand),
    /// Turn a triangle mesh (OBJ, STL, PLY) into a signed distance field or coverage volume.
    Voxelize(commands::voxelize::VoxelizeCommand),
}

fn main() -> ExitCode {
    allocator::keep_frame_buffers();
    #[cfg(feature = "mpi")]
    if distributed::launched_by_mpirun() {
        return distributed::main();
    }
    if ranks_without_mpi() {
        eprintln!(
            "voxcast: error: started by mpirun with several ranks, but this voxcast was built without MPI: build it with --features mpi (each rank would render the whole volume alone)"
        );
        return ExitCode::from(2);
    }
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            // --help and --version.
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            // One line: clap's first line, without its usage block.
            let text = e.render().to_string();
            let first = text.lines().next().unwrap_or("invalid arguments");
            eprintln!("voxcast: {}", first.trim());
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Command::Render(c) => c.run(),
        Command::Info(c) => c.run(),
        Command::Bench(c) => c.run(),
        Command::Convert(c) => c.run(),
        Command::Compare(c) => c.run(),
        Command::Phantom(c) => c.run(),
        Command::Serve(c) => c.run(),
        Command::Slice(c) => c.run(),
        Command::Isosurface(c) => c.run(),
        Command::Voxelize(c) => c.run(),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("voxcast: error: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// True when mpirun started this process as one of several ranks while the `mpi` feature is
/// off.
fn ranks_without_mpi() -> bool {
    !cfg!(feature = "mpi")
        && ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE"].iter().any(|v| {
            std::env::var(v).ok().and_then(|n| n.parse::<usize>().ok()).is_some_and(|n| n > 1)
        })
}
