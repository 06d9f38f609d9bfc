//! `voxcast bench`: repeated frames, timed.

use anyhow::{bail, Result};
use clap::Args;
use serde_json::json;
use std::time::Instant;

use voxcast::camera::Camera;
use voxcast::render::fourier::{FourierOptions, FourierVolume};
use voxcast::render::shear_warp::{ClassifiedVolume, Factorization};
use voxcast::render::{RenderError, RenderSettings, RenderStats, Strategy};
use voxcast::{Image, TransferFunction, Volume};

use voxcast_scene::Scene;

use super::with_threads;
use crate::backend::{Backend, Chosen};
use crate::scene::{cli, load, open_volume};

/// Arguments of `voxcast bench`.
#[derive(Debug, Args)]
pub struct BenchCommand {
    #[command(flatten)]
    pub(crate) scene: Scene,
    /// Timed frames (after one warm-up frame)
    #[arg(long, default_value_t = 10)]
    pub(crate) frames: usize,
    /// Read options from a JSON scene file (flags win over it)
    #[arg(long)]
    pub(crate) scene_file: Option<std::path::PathBuf>,
    /// Worker threads (0: all cores)
    #[arg(long)]
    pub(crate) threads: Option<usize>,
    /// Print JSON (keys median_ms, min_ms, samples, samples_per_s, …)
    #[arg(long)]
    pub(crate) json: bool,
    #[command(flatten)]
    pub(crate) across: super::Across,
    /// Renderer: cpu, gpu (wgpu; an error without an adapter), auto (the GPU where found and supported, else the CPU)
    #[arg(long, value_enum, default_value_t = Backend::Cpu)]
    pub(crate) backend: Backend,
}

impl BenchCommand {
    /// Runs the frames and prints the figures.
    pub fn run(self) -> Result<()> {
        self.across.refuse_without_mpirun()?;
        if self.frames == 0 || self.frames > 100_000 {
            bail!("--frames must be between 1 and 100000");
        }
        let scene = load(&self.scene, self.scene_file.as_deref())?;
        let pyramid = crate::levels::open(&scene)?;
        let pin = crate::levels::pinned_to(&scene, pyramid.as_ref());
        let mut scene = crate::levels::resolve(&scene, pyramid.as_ref())?;
        let volume = open_volume(&mut scene)?;
        let mut frame = scene.resolve(&volume, None).map_err(cli)?;
        crate::scene::warn_preset(&scene, &volume.value_range());
        if let Some(finest) = &pin {
            frame.transfer = voxcast::render::lod::pinned_transfer(frame.transfer, finest);
        }
        let (settings, camera, tf) = (frame.settings, frame.camera, frame.transfer);
        let threads = self.threads;
        let frames = self.frames;
        let chosen = self.backend.choose(&settings, &camera)?;
        let backend = chosen.name();
        let (times, setup_ms, stats, pool_threads) = with_threads(threads, || {
            let (prepared, setup_ms) = Prepared::new(&volume, &camera, &tf, &settings, &chosen)?;
            let (_, stats) = prepared.frame(&volume, &camera, &tf, &settings)?;
            let mut times = Vec::with_capacity(frames);
            let bar = crate::progress::Progress::bar(frames as u64, "frames");
            for _ in 0..frames {
                let start = Instant::now();
                let frame = prepared.frame(&volume, &camera, &tf, &settings)?;
                times.push(start.elapsed().as_secs_f64() * 1e3);
                std::hint::black_box(frame);
                if let Some(b) = &bar {
                    b.inc();
                }
            }
            drop(bar);
            Ok::<_, RenderError>((times, setup_ms, stats, rayon::current_num_threads()))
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
                "setup_ms": setup_ms,
                "backend": backend,
                "strategy": settings.strategy.name(),
                "traversal": settings.strategy.ray_casting().map(|r| r.traversal.to_string()),
                "empty_space_skipping": settings.strategy.ray_casting().map(|r| r.empty_space_skipping),
                "frames": frames,
                "threads": pool_threads,
                "width": camera.width(),
                "height": camera.height(),
            });
            outln!("{}", serde_json::to_string_pretty(&out)?);
        } else {
            let on = if backend == "cpu" {
                format!("{pool_threads} thread(s)")
            } else {
                format!("the {backend}")
            };
            outln!(
                "{}x{} on {on}, {frames} frames: median {median:.2} ms, min {min:.2} ms, {} samples/frame, {:.1} Msamples/s, {:.1} % of rays terminated early, {:.1} % of sample positions skipped",
                camera.width(),
                camera.height(),
                stats.samples,
                samples_per_s / 1e6,
                100.0 * terminated,
                100.0 * skipped
            );
            if let Some(ms) = setup_ms {
                outln!(
                    "{}: {ms:.2} ms once per volume and transfer function, not in the frames",
                    Prepared::setup_name(settings.strategy)
                );
            }
        }
        Ok(())
    }
}

/// What a strategy builds once and keeps across frames: shear-warp's classified, run-length
/// encoded volume (rebuilt when the transfer function changes), Fourier's 3D spectrum
/// (once per volume) and ray casting's precomputed gradients (once per volume). The frames are timed without it, as an interactive session would run
/// them; its time is reported apart.
enum Prepared<'a> {
    Each,
    /// Frames on another backend (the GPU: it keeps the voxels it uploaded on the warm-up
    /// frame).
    Backend(&'a Chosen),
    ShearWarp(Box<ClassifiedVolume<'a>>),
    Fourier(Box<FourierVolume>),
}

impl<'a> Prepared<'a> {
    /// Builds what the strategy keeps, timed (None when it keeps nothing).
    fn new(
        volume: &'a Volume,
        camera: &Camera,
        tf: &TransferFunction,
        settings: &RenderSettings,
        chosen: &'a Chosen,
    ) -> Result<(Prepared<'a>, Option<f64>), RenderError> {
        if !matches!(chosen, Chosen::Cpu) {
            return Ok((Prepared::Backend(chosen), None));
        }
        let start = Instant::now();
        let prepared = match settings.strategy {
            Strategy::ShearWarp => {
                let classified = ClassifiedVolume::classify(volume, tf, settings)?;
                // The encoding along this view's principal axis is built on first use.
                let axis = Factorization::new(volume.geometry(), camera)?.principal_axis();
                classified.encoding(axis);
                Prepared::ShearWarp(Box::new(classified))
            }
            Strategy::Fourier => {
                let options = FourierOptions::default();
                Prepared::Fourier(Box::new(FourierVolume::build(volume, &options, None)?))
            }
            Strategy::RayCast(_) => {
                if !voxcast::render::precompute_gradients(volume, camera, tf, settings) {
                    return Ok((Prepared::Each, None));
                }
                Prepared::Each
            }
            _ => return Ok((Prepared::Each, None)),
        };
        Ok((prepared, Some(start.elapsed().as_secs_f64() * 1e3)))
    }

    /// What the one-off work is called in the report.
    fn setup_name(strategy: Strategy) -> &'static str {
        match strategy {
            Strategy::ShearWarp => "classification and run-length encoding",
            Strategy::Fourier => "3D FFT of the padded volume",
            Strategy::RayCast(_) => "precomputed gradients (normals per voxel)",
            _ => "setup",
        }
    }

    /// One frame.
    fn frame(
        &self,
        volume: &Volume,
        camera: &Camera,
        tf: &TransferFunction,
        settings: &RenderSettings,
    ) -> Result<(Image, RenderStats), RenderError> {
        match self {
            Prepared::Each => voxcast::render(volume, camera, tf, settings),
            Prepared::Backend(chosen) => chosen.frame(volume, camera, tf, settings),
            Prepared::ShearWarp(classified) => classified.render(camera, settings),
            Prepared::Fourier(fourier) => fourier.project(camera, tf, settings),
        }
    }
}
