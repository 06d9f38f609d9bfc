//! voxcast-web: the interactive viewer — an HTTP server (axum on tokio) that renders frames
//! of a volume on request, and the page that drives it (plain HTML, CSS and JavaScript,
//! embedded in the binary).
//!
//! The page asks for frames with `POST /api/render`, a JSON body holding the scene options
//! in the scene-file format of `voxcast render --scene-file` plus an inline transfer
//! function; the answer is a PNG or JPEG. The pieces, one module each:
//!
//! - [`limits`]: the caps (image size, body size, concurrent renders) and the `--data-dir`
//!   confinement;
//! - [`scene`]: the scene options as the page sends them and as `voxcast render` reads them;
//! - [`volumes`]: the opened volumes (the server's own, phantoms, files and Zarr stores
//!   under the data dir);
//! - [`levels`]: each volume's levels of detail, finest first, read on demand;
//! - [`lod`]: which level a frame draws (coarse while the user drags), and its settings there;
//! - [`queue`]: the render queue — a work budget checked before a frame starts, fair turns
//!   between clients (round-robin, one slot each, each slot its own thread pool), a deadline
//!   per request; latest request wins per client, stale frames are dropped before they start
//!   and cancelled between tiles while they run;
//! - [`backend`]: which renderer draws the frames — the CPU, or (cargo feature `gpu`) the
//!   wgpu ray caster, each volume uploaded once and kept, frames it does not render drawn
//!   on the CPU;
//! - [`encode`]: PNG and JPEG;
//! - `routes` and `assets`: the HTTP API and the page.
//!
//! ```no_run
//! # async fn demo() -> Result<(), voxcast_web::WebError> {
//! let server = voxcast_web::Server::bind(voxcast_web::ServerConfig::default()).await?;
//! println!("{}", server.url());
//! server.run().await?;
//! # Ok(()) }
//! ```

mod assets;
pub mod backend;
pub mod encode;
mod error;
pub mod levels;
pub mod limits;
pub mod lod;
pub mod queue;
mod routes;
pub mod scene;
mod turns;
pub mod volumes;

use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::PathBuf;
use std::sync::Arc;

use voxcast_io::RawOptions;

pub use backend::Backend;
pub use error::{ApiError, WebError};
pub use limits::Limits;
pub use queue::{QueueStats, RenderQueue};
pub use volumes::VolumeStore;

/// The volume opened when `voxcast serve` is given no input.
pub const DEFAULT_INPUT: &str = "phantom:shepp-logan:128";

/// How to start a server.
#[derive(Debug, Clone)]
pub struct ServerConfig {
    /// The address to listen on (127.0.0.1 by default).
    pub bind: IpAddr,
    /// The port; 0 picks a free one.
    pub port: u16,
    /// The volume shown first: a file or `phantom:NAME[:N[:TYPE]]` ([`DEFAULT_INPUT`] if none).
    pub input: Option<String>,
    /// How to read `input` when it is a raw file.
    pub raw: RawOptions,
    /// The folder whose volumes the page may open; `None`: only `input`.
    pub data_dir: Option<PathBuf>,
    /// The caps on requests.
    pub limits: Limits,
    /// Which renderer draws the frames (the CPU by default).
    pub backend: Backend,
}

impl Default for ServerConfig {
    fn default() -> Self {
        ServerConfig {
            bind: IpAddr::V4(Ipv4Addr::LOCALHOST),
            port: 8080,
            input: None,
            raw: RawOptions::default(),
            data_dir: None,
            limits: Limits::default(),
            backend: Backend::default(),
        }
    }
}

/// What every request handler shares.
#[derive(Debug)]
pub(crate) struct AppState {
    pub(crate) volumes: VolumeStore,
    pub(crate) queue: RenderQueue,
    pub(crate) limits: Limits,
}

/// A bound server, ready to [`run`](Server::run).
#[derive(Debug)]
pub struct Server {
    listener: tokio::net::TcpListener,
    state: Arc<AppState>,
}

impl Server {
    /// Opens the first volume, checks the data dir and binds the listening socket.
    pub async fn bind(config: ServerConfig) -> Result<Server, WebError> {
        let input = config.input.clone().unwrap_or_else(|| DEFAULT_INPUT.to_string());
        let volumes =
            VolumeStore::open(input, config.raw.clone(), config.data_dir.clone(), &config.limits)
                .await?;
        let addr = SocketAddr::new(config.bind, config.port);
        let listener = tokio::net::TcpListener::bind(addr)
            .await
            .map_err(|source| WebError::Bind { addr, source })?;
        let queue = RenderQueue::with_backend(&config.limits, config.backend);
        let state = Arc::new(AppState { volumes, queue, limits: config.limits });
        Ok(Server { listener, state })
    }

    /// The address actually bound (with the port chosen when 0 was asked for).
    pub fn local_addr(&self) -> Result<SocketAddr, WebError> {
        self.listener.local_addr().map_err(WebError::Io)
    }

    /// The URL to open in a browser.
    pub fn url(&self) -> String {
        match self.local_addr() {
            Ok(SocketAddr::V6(a)) => format!("http://[{}]:{}/", a.ip(), a.port()),
            Ok(a) => format!("http://{}:{}/", a.ip(), a.port()),
            Err(_) => "http://127.0.0.1/".to_string(),
        }
    }

    /// The render counters (for tests and `/api/stats`).
    pub fn stats(&self) -> QueueStats {
        self.state.queue.stats()
    }

    /// The backend the frames go to.
    pub fn backend(&self) -> &Backend {
        self.state.queue.backend()
    }

    /// Serves requests until the process ends.
    pub async fn run(self) -> Result<(), WebError> {
        let app = routes::router(self.state);
        // The peer's address names the fair-turn queue of a request without a client id.
        let app = app.into_make_service_with_connect_info::<SocketAddr>();
        axum::serve(self.listener, app).await.map_err(WebError::Io)
    }
}
