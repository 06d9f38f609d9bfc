//! `--backend cpu|gpu|auto`: which renderer draws a frame read whole into memory.
//!
//! `gpu` needs an adapter (a GPU, or a software one such as Mesa's lavapipe) and a request
//! the GPU backend renders; without either it is an error (one line, exit 2). `auto` takes
//! the GPU when both hold and says on stderr when it falls back to the CPU. The GPU backend
//! is the `gpu` cargo feature (on by default: wgpu loads the drivers at run time, so a
//! machine without them only loses the GPU).

use anyhow::{bail, Result};
use clap::ValueEnum;

use voxcast::camera::Camera;
use voxcast::classify::TransferFunction;
use voxcast::{Image, RenderSettings, RenderStats, Volume};

/// Which renderer draws the frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ValueEnum)]
pub enum Backend {
    /// The library's ray caster (and every other strategy) on the CPU cores.
    #[default]
    Cpu,
    /// The wgpu ray caster: an error when no adapter is found or the request needs what it
    /// does not render.
    Gpu,
    /// The GPU when an adapter is found and the request is supported, else the CPU (said on
    /// stderr).
    Auto,
}

/// A renderer chosen for a request.
pub enum Chosen {
    /// The CPU.
    Cpu,
    /// The GPU, opened.
    #[cfg(feature = "gpu")]
    Gpu(Box<voxcast_gpu::Gpu>),
}

impl Backend {
    /// Chooses for `settings` seen by `camera`: opens the GPU where asked for and possible.
    pub fn choose(self, settings: &RenderSettings, camera: &Camera) -> Result<Chosen> {
        match self {
            Backend::Cpu => Ok(Chosen::Cpu),
            Backend::Gpu => open(settings, camera).map_err(anyhow::Error::msg),
            Backend::Auto => Ok(open(settings, camera).unwrap_or_else(|why| {
                eprintln!("voxcast: rendering on the CPU: {why}");
                Chosen::Cpu
            })),
        }
    }

    /// Opens the renderer of several frames with settings of their own (`compare`'s
    /// panels): the GPU where asked for and found (`gpu` without an adapter is an error,
    /// `auto` says it renders on the CPU); [`Chosen::supports`] then says which frames it
    /// takes.
    pub fn open(self) -> Result<Chosen> {
        match self {
            Backend::Cpu => Ok(Chosen::Cpu),
            Backend::Gpu => open_device().map_err(anyhow::Error::msg),
            Backend::Auto => Ok(open_device().unwrap_or_else(|why| {
                eprintln!("voxcast: rendering on the CPU: {why}");
                Chosen::Cpu
            })),
        }
    }

    /// Refuses `gpu` and `auto` in a render across processes (under mpirun): the ranks
    /// render on their CPUs.
    #[cfg_attr(not(feature = "mpi"), allow(dead_code))]
    pub fn on_the_cpu_across_processes(self) -> Result<(), String> {
        match self {
            Backend::Cpu => Ok(()),
            other => Err(format!(
                "--backend {}: a render across processes (mpirun) is on the CPU; leave out --backend",
                if other == Backend::Gpu { "gpu" } else { "auto" }
            )),
        }
    }

    /// Refuses `gpu` where the frame takes a path the GPU backend does not have (a volume
    /// rendered brick by brick from its file); `auto` says it uses the CPU.
    pub fn in_memory_only(self, why: &str) -> Result<()> {
        match self {
            Backend::Cpu => Ok(()),
            Backend::Gpu => bail!("the GPU backend renders volumes held in memory only, and {why}"),
            Backend::Auto => {
                eprintln!("voxcast: rendering on the CPU: {why}");
                Ok(())
            }
        }
    }
}

/// The GPU for `settings`: refused before the device is opened when it does not render them.
fn open(settings: &RenderSettings, camera: &Camera) -> Result<Chosen, String> {
    #[cfg(feature = "gpu")]
    voxcast_gpu::Gpu::check(settings, camera).map_err(|e| e.to_string())?;
    let _ = (settings, camera);
    open_device()
}

#[cfg(feature = "gpu")]
fn open_device() -> Result<Chosen, String> {
    let gpu = voxcast_gpu::Gpu::new().map_err(|e| e.to_string())?;
    Ok(Chosen::Gpu(Box::new(gpu)))
}

#[cfg(not(feature = "gpu"))]
fn open_device() -> Result<Chosen, String> {
    Err("this voxcast was built without the GPU backend (cargo feature gpu)".to_string())
}

impl Chosen {
    /// The renderer's name (`cpu`, `gpu`).
    pub fn name(&self) -> &'static str {
        match self {
            Chosen::Cpu => "cpu",
            #[cfg(feature = "gpu")]
            Chosen::Gpu(_) => "gpu",
        }
    }

    /// Whether this renderer draws `settings` seen by `camera` (the CPU draws everything),
    /// else why not.
    pub fn supports(&self, settings: &RenderSettings, camera: &Camera) -> Result<(), String> {
        #[cfg(feature = "gpu")]
        if let Chosen::Gpu(_) = self {
            return voxcast_gpu::Gpu::check(settings, camera).map_err(|e| e.to_string());
        }
        let _ = (settings, camera);
        Ok(())
    }

    /// One frame on the current thread pool, the library's error as it is.
    pub fn frame(
        &self,
        volume: &Volume,
        camera: &Camera,
        tf: &TransferFunction,
        settings: &RenderSettings,
    ) -> Result<(Image, RenderStats), voxcast::render::RenderError> {
        match self {
            Chosen::Cpu => voxcast::render(volume, camera, tf, settings),
            #[cfg(feature = "gpu")]
            Chosen::Gpu(gpu) => {
                let frame = voxcast::render::FrameContext::new(volume, camera, tf, settings, None);
                voxcast::render::render_with(gpu.as_ref(), &frame)
            }
        }
    }

    /// Renders one frame (settings already resolved and checked by the scene).
    pub fn render(
        &self,
        volume: &Volume,
        camera: &Camera,
        tf: &TransferFunction,
        settings: &RenderSettings,
        threads: Option<usize>,
    ) -> Result<(Image, RenderStats)> {
        match self {
            Chosen::Cpu => Ok(super::commands::with_threads(threads, || {
                voxcast::render(volume, camera, tf, settings)
            })??),
            #[cfg(feature = "gpu")]
            Chosen::Gpu(gpu) => {
                let frame = voxcast::render::FrameContext::new(volume, camera, tf, settings, None);
                Ok(voxcast::render::render_with(gpu.as_ref(), &frame)?)
            }
        }
    }
}

/// The lines of `voxcast info --backends`: the CPU, then every adapter wgpu finds.
pub fn report() -> Vec<String> {
    let mut lines = vec![format!(
        "cpu: {} threads (ray packets: {})",
        rayon::current_num_threads(),
        if voxcast::render::ray_packets_available() { "avx2" } else { "scalar" }
    )];
    lines.extend(gpu_lines());
    lines
}

#[cfg(feature = "gpu")]
fn gpu_lines() -> Vec<String> {
    let adapters = voxcast_gpu::adapters();
    if adapters.is_empty() {
        return vec!["gpu: no adapter found (auto renders on the CPU)".to_string()];
    }
    adapters.iter().map(|a| format!("gpu: {a}")).collect()
}

#[cfg(not(feature = "gpu"))]
fn gpu_lines() -> Vec<String> {
    vec!["gpu: not built (cargo feature gpu)".to_string()]
}
