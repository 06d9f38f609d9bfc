//! `voxcast render`: one frame to a PNG.

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;

use voxcast::composite::Background;
use voxcast_io::atomic::write_bytes_atomically;
use voxcast_io::png::{write_png, BitDepth};
use voxcast_scene::Scene;

use super::with_threads;
use crate::backend::Backend;
use crate::scene::{cli, load};

/// Arguments of `voxcast render`.
#[derive(Debug, Args)]
pub struct RenderCommand {
    #[command(flatten)]
    pub(crate) scene: Scene,
    /// Output PNG
    #[arg(short, long, default_value = "voxcast.png")]
    pub(crate) output: PathBuf,
    /// Bits per channel in the PNG: 8 or 16
    #[arg(long, default_value_t = 8, value_parser = parse_depth)]
    pub(crate) depth: u8,
    /// Read options from a JSON scene file (flags win over it)
    #[arg(long)]
    pub(crate) scene_file: Option<PathBuf>,
    /// Write the options used, every default explicit, to a JSON scene file
    #[arg(long)]
    pub(crate) save_scene: Option<PathBuf>,
    /// Worker threads (0: all cores)
    #[arg(long)]
    pub(crate) threads: Option<usize>,
    /// Inputs whose voxels take more render brick by brick, read from the file (raw) [default: half of the available memory]
    #[arg(long, value_parser = crate::large::parse_size, help_heading = "Large data")]
    memory_limit: Option<u64>,
    #[command(flatten)]
    pub(crate) across: super::Across,
    /// Renderer: cpu, gpu (wgpu; an error without an adapter), auto (the GPU where found and supported, else the CPU)
    #[arg(long, value_enum, default_value_t = Backend::Cpu)]
    pub(crate) backend: Backend,
}

impl RenderCommand {
    /// Renders and writes the image.
    pub fn run(self) -> Result<()> {
        self.across.refuse_without_mpirun()?;
        let scene = load(&self.scene, self.scene_file.as_deref())?;
        let (limit, _) = crate::large::memory_limit(self.memory_limit);
        let mut pyramid = crate::levels::open(&scene)?;
        let pin = crate::levels::pinned_to(&scene, pyramid.as_ref());
        let scene = crate::levels::resolve(&scene, pyramid.as_ref())?;
        if let Some(p) = pyramid.as_mut() {
            let volume = if crate::levels::oversized(&scene, p, limit)? {
                self.backend.in_memory_only("this level is rendered brick by brick")?;
                // Bricks and their ghosts share chunks: a quarter of the limit keeps them,
                // where it holds the 27 chunks a brick's read may hold at once.
                let chunk = crate::levels::selected(&scene, p)?.chunk_bytes();
                if limit / 4 >= 27 * chunk {
                    p.set_chunk_cache(limit / 4);
                }
                let p = &*p;
                let level = crate::levels::selected(&scene, p)?;
                let (image, _stats, explicit) = with_threads(self.threads, || {
                    crate::large::render(&scene, &level, limit, pin.as_ref())
                })??;
                crate::levels::report(&scene, p);
                let alpha = scene.background == Some(Background::Transparent);
                return self.write(&image, alpha, &explicit);
            } else {
                crate::levels::read(&scene, p, limit)?
            };
            crate::levels::report(&scene, p);
            return self.render_in_memory(scene, &volume, pin.as_ref());
        }
        if let Some(file) = crate::large::oversized(&scene, limit)? {
            self.backend.in_memory_only("this volume is rendered brick by brick")?;
            let (image, _stats, explicit) =
                with_threads(self.threads, || crate::large::render(&scene, &file, limit, None))??;
            let alpha = scene.background == Some(Background::Transparent);
            return self.write(&image, alpha, &explicit);
        }
        let opened = crate::large::open_in_memory(&scene, limit)?;
        self.render_in_memory(scene.with_file_space(opened.space), &opened.volume, None)
    }

    /// Renders `volume`, read whole, as `scene` asks (the unit distance pinned to `pin`'s voxel
    /// where given), and writes the image.
    fn render_in_memory(
        &self,
        scene: Scene,
        volume: &voxcast::Volume,
        pin: Option<&voxcast::Geometry>,
    ) -> Result<()> {
        let mut frame = scene.resolve(volume, None).map_err(cli)?;
        crate::scene::warn_preset(&scene, &volume.value_range());
        if let Some(warning) = frame.work_warning(volume.geometry()) {
            eprintln!("warning: {warning}");
        }
        if let Some(finest) = pin {
            frame.transfer = voxcast::render::lod::pinned_transfer(frame.transfer, finest);
        }
        let (settings, camera, tf) = (&frame.settings, &frame.camera, &frame.transfer);
        let renderer = self.backend.choose(settings, camera)?;
        // The library counts no pixels for us: a spinner (after a second, on a terminal).
        let spinner = crate::progress::Progress::spinner("rendering");
        let (image, _stats) = renderer.render(volume, camera, tf, settings, self.threads)?;
        drop(spinner);
        let alpha = settings.background == Background::Transparent;
        let explicit = match &self.save_scene {
            Some(_) => scene.explicit(volume, camera).map_err(cli)?,
            None => scene,
        };
        self.write(&image, alpha, &explicit)
    }

    /// Writes the PNG, and the explicit scene where `--save-scene` asks for it.
    fn write(&self, image: &voxcast::Image, alpha: bool, explicit: &Scene) -> Result<()> {
        let depth = if self.depth == 16 { BitDepth::Sixteen } else { BitDepth::Eight };
        write_png(image, &self.output, depth, alpha)?;
        if let Some(path) = &self.save_scene {
            let text = explicit.to_json_string();
            write_bytes_atomically(path, text.as_bytes())
                .with_context(|| format!("cannot write scene file {}", path.display()))?;
        }
        Ok(())
    }
}

fn parse_depth(s: &str) -> Result<u8, String> {
    match s {
        "8" => Ok(8),
        "16" => Ok(16),
        _ => Err(format!("depth '{s}' must be 8 or 16")),
    }
}
