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
    let n = threads.unwrap_or(0);
    if n > MAX_THREADS {
        bail!("--threads {n} is more than {MAX_THREADS}");
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build()?;
    Ok(pool.install(f))
}
