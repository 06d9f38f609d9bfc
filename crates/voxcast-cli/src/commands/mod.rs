//! One module per subcommand.

pub mod bench;
pub mod compare;
pub mod convert;
pub mod info;
pub mod input;
pub mod isosurface;
pub mod phantom;
pub mod render;
pub mod serve;
pub mod slice;
pub mod voxelize;

use anyhow::{bail, Result};

/// The largest thread count accepted.
const MAX_THREADS: usize = 1024;

/// Runs `f` on a rayon pool of `threads` threads (0 or `None`: all cores).
pub fn with_threads<R: Send>(threads: Option<usize>, f: impl FnOnce() -> R + Send) -> Result<R> {
    Ok(pool(threads)?.install(f))
}

/// The worker pool of `--threads` (0 or none: all cores).
pub fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let n = threads.unwrap_or(0);
    if n > MAX_THREADS {
        bail!("--threads {n} is more than {MAX_THREADS}");
    }
    Ok(rayon::ThreadPoolBuilder::new().num_threads(n).build()?)
}

/// The options of a render across processes (under mpirun, in a build with the `mpi`
/// feature).
#[derive(Debug, Clone, clap::Args)]
pub struct Across {
    /// Under mpirun: how the ranks' partial images are composited, tree or binary-swap [default: tree]
    #[arg(long, value_parser = parse_compositing, help_heading = "Across processes (mpirun)")]
    pub compositing: Option<voxcast::render::distributed::Compositing>,
    /// Under mpirun: write each rank's figures (bytes read and sent, peak memory, times) to this JSON file
    #[arg(long, help_heading = "Across processes (mpirun)")]
    pub rank_stats: Option<std::path::PathBuf>,
}

impl Across {
    /// Refuses these options in a render that is not across processes.
    pub fn refuse_without_mpirun(&self) -> Result<()> {
        let flag = match (&self.compositing, &self.rank_stats) {
            (Some(_), _) => "--compositing",
            (_, Some(_)) => "--rank-stats",
            _ => return Ok(()),
        };
        bail!(
            "{flag} applies to a render across processes: run under mpirun a voxcast built with the mpi feature (cargo build --release --features mpi)"
        )
    }
}

fn parse_compositing(s: &str) -> Result<voxcast::render::distributed::Compositing, String> {
    s.parse()
}
