//! `voxcast serve`: the interactive viewer in a browser (crate voxcast-web), with levels of
//! detail: a store's own, or 2× means built in memory for any other input.

use anyhow::{Context, Result};
use clap::Args;
use std::net::IpAddr;
use std::path::PathBuf;
use std::time::Duration;

use voxcast_web::limits::{
    DEFAULT_CONCURRENT_RENDERS, DEFAULT_MAX_SAMPLES_PER_FRAME, DEFAULT_RENDER_TIMEOUT,
};
use voxcast_web::{Limits, Server, ServerConfig};

use crate::backend::{Backend, Chosen};

/// Arguments of `voxcast serve`.
#[derive(Debug, Args)]
pub struct ServeCommand {
    /// Volume file, OME-Zarr/Zarr store (its levels read as you look), or phantom:NAME[:N[:TYPE]] [default: phantom:shepp-logan:128]
    input: Option<String>,
    /// Port to listen on (0: any free port)
    #[arg(long, default_value_t = 8080)]
    port: u16,
    /// Address to listen on; anything but loopback exposes the viewer to the network
    #[arg(long, default_value = "127.0.0.1")]
    bind: IpAddr,
    /// Folder whose volumes the page may open (nothing outside it)
    #[arg(long)]
    data_dir: Option<PathBuf>,
    /// Renders that may run at once, each of another client (round-robin turns between clients, each render on its own pool of threads)
    #[arg(long, default_value_t = DEFAULT_CONCURRENT_RENDERS)]
    max_renders: usize,
    /// The most work a frame may ask for, in samples: width × height × the most samples a ray can take (the kept box's diagonal over the step); larger frames are refused before they start
    #[arg(long, default_value_t = DEFAULT_MAX_SAMPLES_PER_FRAME)]
    max_samples_per_frame: u64,
    /// Seconds a request may take from its arrival; a render still running then is cancelled and answered 503
    #[arg(long, value_parser = parse_timeout, default_value_t = DEFAULT_RENDER_TIMEOUT.as_secs_f64())]
    render_timeout: f64,
    /// Renders that may wait; more get 503
    #[arg(long, default_value_t = 16)]
    max_queued: usize,
    /// Renderer of the frames: cpu, gpu (wgpu: each volume uploaded once, an error before serving without an adapter; a frame the GPU does not render, such as slice, is drawn on the CPU and its response says so), auto (the GPU where found, else the CPU)
    #[arg(long, value_enum, default_value_t = Backend::Cpu)]
    backend: Backend,
    /// Raw input: voxels along x, y, z
    #[arg(long, value_delimiter = ',', num_args = 3, help_heading = "Raw input")]
    dims: Option<Vec<usize>>,
    /// Raw input: voxel type (u8, u16, i16, f32)
    #[arg(long = "type", help_heading = "Raw input")]
    voxel_type: Option<voxcast::VoxelType>,
}

impl ServeCommand {
    /// Starts the server and serves until interrupted.
    pub fn run(self) -> Result<()> {
        if !self.bind.is_loopback() {
            eprintln!(
                "voxcast: warning: listening on {}: anyone who can reach this address can use the viewer",
                self.bind
            );
        }
        // Opened before anything is served: `gpu` without an adapter stops here.
        let backend = match self.backend.open()? {
            Chosen::Cpu => voxcast_web::Backend::Cpu,
            #[cfg(feature = "gpu")]
            Chosen::Gpu(gpu) => voxcast_web::Backend::Gpu(std::sync::Arc::from(gpu)),
        };
        let mut config = ServerConfig {
            bind: self.bind,
            port: self.port,
            input: self.input,
            data_dir: self.data_dir,
            limits: Limits {
                max_concurrent_renders: self.max_renders.max(1),
                max_queued_renders: self.max_queued,
                max_samples_per_frame: self.max_samples_per_frame,
                render_timeout: Duration::from_secs_f64(self.render_timeout),
                ..Limits::default()
            },
            backend,
            ..ServerConfig::default()
        };
        config.raw.dims = self.dims.and_then(|d| d.try_into().ok());
        config.raw.voxel_type = self.voxel_type;
        let runtime = tokio::runtime::Runtime::new().context("cannot start the async runtime")?;
        runtime.block_on(async {
            let server = Server::bind(config).await?;
            println!("voxcast viewer: open {}", server.url());
            server.run().await?;
            Ok(())
        })
    }
}

/// The longest `--render-timeout`, in seconds (a day).
const MAX_TIMEOUT_S: f64 = 86_400.0;

fn parse_timeout(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(t) if t > 0.0 && t <= MAX_TIMEOUT_S => Ok(t),
        _ => Err(format!("'{s}' must be a number of seconds above 0 and at most {MAX_TIMEOUT_S}")),
    }
}
