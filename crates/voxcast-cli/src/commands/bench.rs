//! `voxcast bench`: repeated frames, timed.

use anyhow::{bail, Result};
use clap::Args;
use serde_json::json;
use std::time::Instant;

use super::with_threads;
use crate::commands::render::load_scene;
use crate::scene::SceneArgs;

/// Arguments of `voxcast bench`.
#[derive(Debug, Args)]
pub struct BenchCommand {
    #[command(flatten)]
    scene: SceneArgs,
    /// Timed frames (after one warm-up frame)
    #[arg(long, default_value_t = 10)]
    frames: usize,
    /// Read options from a JSON scene file (flags win over it)
    #[arg(long)]
    scene_file: Option<std::path::PathBuf>,
    /// Worker threads (0: all cores)
    #[arg(long)]
    threads: Option<usize>,
    /// Print JSON (keys median_ms, min_ms, samples, samples_per_s, …)
    #[arg(long)]
    json: bool,
}

impl BenchCommand {
    /// Runs the frames and prints the figures.
    pub fn run(self) -> Result<()> {
        if self.frames == 0 || self.frames > 100_000 {
            bail!("--frames must be between 1 and 100000");
        }
        let scene = load_scene(&self.scene, self.scene_file.as_deref())?;
        let volume = scene.open_volume()?;
        let settings = scene.settings_for(&volume)?;
        let tf = scene.transfer_function(&volume)?;
        let camera = scene.camera(&volume)?;
        let threads = self.threads;
        let frames = self.frames;
        let (times, stats, pool_threads) = with_threads(threads, || {
            let (_, stats) = voxcast::render(&volume, &camera, &tf, &settings)?;
            let mut times = Vec::with_capacity(frames);
            for _ in 0..frames {
                let start = Instant::now();
                let frame = voxcast::render(&volume, &camera, &tf, &settings)?;
                times.push(start.elapsed().as_secs_f64() * 1e3);
                std::hint::black_box(frame);
            }
            Ok::<_, voxcast::render::RenderError>((times, stats, rayon::current_num_threads()))
        })??;
        let mut sorted = times.clone();
        sorted.sort_by(f64::total_cmp);
        let median = if frames % 2 == 1 {
            sorted[frames / 2]
        } else {
            0.5 * (sorted[frames / 2 - 1] + sorted[frames / 2])
        };
        let min = sorted[0];
        let samples_per_s = stats.samples as f64 / (median / 1e3);
        let share = |n: u64, of: u64| if of == 0 { 0.0 } else { n as f64 / of as f64 };
        // Rays that met the volume are the ones that could terminate; skipped positions are a
        // share of all the positions the rays would have sampled.
        let terminated = share(stats.terminated, stats.rays);
        let skipped = share(stats.skipped, stats.samples + stats.skipped);
        if self.json {
            let out = json!({
                "median_ms": median,
                "min_ms": min,
                "samples": stats.samples,
                "samples_per_s": samples_per_s,
                "rays": stats.rays,
                "rays_terminated_early": stats.terminated,
                "terminated_share": terminated,
                "samples_skipped": stats.skipped,
                "skipped_share": skipped,
                "strategy": settings.strategy.name(),
                "traversal": settings.traversal.to_string(),
                "empty_space_skipping": settings.empty_space_skipping,
                "frames": frames,
                "threads": pool_threads,
                "width": camera.width(),
                "height": camera.height(),
            });
            outln!("{}", serde_json::to_string_pretty(&out)?);
        } else {
            outln!(
                "{}x{} on {pool_threads} thread(s), {frames} frames: median {median:.2} ms, min {min:.2} ms, {} samples/frame, {:.1} Msamples/s, {:.1} % of rays terminated early, {:.1} % of sample positions skipped",
                camera.width(),
                camera.height(),
                stats.samples,
                samples_per_s / 1e6,
                100.0 * terminated,
                100.0 * skipped
            );
        }
        Ok(())
    }
}
