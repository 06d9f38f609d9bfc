//! Which renderer draws the server's frames: the library's CPU renderer, or (cargo feature
//! `gpu`) the wgpu ray caster of `voxcast-gpu`.
//!
//! On the GPU each volume drawn (each level of detail a volume of its own) is uploaded once
//! and kept while the server keeps the volume: the cache holds a [`Weak`] of it, so a volume
//! the server lets go frees its device buffer at the next lookup, and its address cannot be
//! reused while the entry lives. The TF table is kept on the device by `voxcast-gpu` (a few
//! recent ones), so a frame whose only change is its transfer function uploads the table
//! and nothing else of the volume. A frame is converted to 8-bit RGBA straight from the
//! mapped read-back and encoded from that.
//!
//! A frame the GPU does not render (slice mode, a strategy other than ray casting, a
//! volume past the device's buffer limits, …) is drawn on the CPU, and the response says
//! so (`x-voxcast-backend: cpu` and `x-voxcast-backend-note: why`), as `voxcast compare
//! --backend gpu` draws such a panel on the CPU and labels it.

use std::sync::atomic::AtomicBool;
#[cfg(feature = "gpu")]
use std::sync::Arc;

use voxcast::render::{render_cancellable, RenderError};

use crate::queue::RenderJob;

/// Which renderer draws the frames (the CPU by default).
#[derive(Debug, Clone, Default)]
pub enum Backend {
    /// The library's renderers on the CPU cores.
    #[default]
    Cpu,
    /// The wgpu ray caster on this device (frames it does not render go to the CPU).
    #[cfg(feature = "gpu")]
    Gpu(Arc<voxcast_gpu::Gpu>),
}

impl Backend {
    /// `cpu` or `gpu`.
    pub fn name(&self) -> &'static str {
        match self {
            Backend::Cpu => "cpu",
            #[cfg(feature = "gpu")]
            Backend::Gpu(_) => "gpu",
        }
    }
}

/// A frame rendered, 8-bit straight RGBA, and who drew it.
#[derive(Debug)]
pub(crate) struct Drawn {
    pub(crate) rgba: Vec<u8>,
    pub(crate) width: usize,
    pub(crate) height: usize,
    /// `cpu` or `gpu`.
    pub(crate) backend: &'static str,
    /// Why a server on the GPU drew this frame on the CPU.
    pub(crate) note: Option<String>,
}

/// The renderer of a server's frames, with its device state.
#[derive(Debug)]
pub(crate) struct Frames {
    backend: Backend,
    #[cfg(feature = "gpu")]
    uploaded: std::sync::Mutex<Vec<(std::sync::Weak<voxcast::Volume>, voxcast_gpu::GpuVolume)>>,
}

impl Frames {
    pub(crate) fn new(backend: Backend) -> Frames {
        Frames {
            backend,
            #[cfg(feature = "gpu")]
            uploaded: std::sync::Mutex::new(Vec::new()),
        }
    }

    pub(crate) fn backend(&self) -> &Backend {
        &self.backend
    }

    /// Renders `job` on the current thread pool, stopping with [`RenderError::Cancelled`]
    /// once `cancel` is set (the CPU between tiles; the GPU before its dispatch and after
    /// its read-back).
    pub(crate) fn render(
        &self,
        job: &RenderJob,
        cancel: &AtomicBool,
    ) -> Result<Drawn, RenderError> {
        #[cfg(feature = "gpu")]
        let note = match &self.backend {
            Backend::Gpu(gpu) => match self.on_gpu(gpu, job, cancel) {
                Ok(drawn) => return Ok(drawn),
                Err(Refused::Render(e)) => return Err(e),
                Err(Refused::Fallback(why)) => Some(why),
            },
            Backend::Cpu => None,
        };
        #[cfg(not(feature = "gpu"))]
        let note = None;
        let (image, _) =
            render_cancellable(&job.volume, &job.camera, &job.tf, &job.settings, Some(cancel))?;
        let (width, height) = (image.width(), image.height());
        Ok(Drawn { rgba: image.to_rgba8(), width, height, backend: "cpu", note })
    }

    /// The backend for `/api/info` and `/api/stats`: its name, and on the GPU the adapter
    /// and what has been uploaded to it (volumes and TF tables, counts and bytes).
    pub(crate) fn report(&self) -> serde_json::Value {
        match &self.backend {
            Backend::Cpu => serde_json::json!({ "name": "cpu" }),
            #[cfg(feature = "gpu")]
            Backend::Gpu(gpu) => {
                let u = gpu.uploads();
                let kept = self.uploaded.lock().map(|u| u.len()).unwrap_or(0);
                serde_json::json!({
                    "name": "gpu",
                    "adapter": gpu.adapter().to_string(),
                    "volume_uploads": u.volumes,
                    "volume_bytes": u.volume_bytes,
                    "table_uploads": u.tables,
                    "table_bytes": u.table_bytes,
                    "volumes_on_device": kept,
                })
            }
        }
    }

    #[cfg(feature = "gpu")]
    fn on_gpu(
        &self,
        gpu: &voxcast_gpu::Gpu,
        job: &RenderJob,
        cancel: &AtomicBool,
    ) -> Result<Drawn, Refused> {
        use voxcast_gpu::GpuError;
        // What the GPU does not render goes to the CPU before anything is uploaded.
        voxcast_gpu::Gpu::check(&job.settings, &job.camera)
            .map_err(|e| Refused::Fallback(e.to_string()))?;
        let voxels = self.voxels(gpu, &job.volume)?;
        let frame = voxcast::render::FrameContext::new(
            &job.volume,
            &job.camera,
            &job.tf,
            &job.settings,
            Some(cancel),
        );
        match gpu.render_rgba8(&voxels, &frame) {
            Ok(f) => Ok(Drawn {
                rgba: f.rgba,
                width: f.width,
                height: f.height,
                backend: "gpu",
                note: None,
            }),
            Err(GpuError::Render(e)) => Err(Refused::Render(e)),
            Err(e @ (GpuError::Unsupported { .. } | GpuError::TooLarge { .. })) => {
                Err(Refused::Fallback(e.to_string()))
            }
            Err(e) => Err(Refused::Render(e.into())),
        }
    }

    /// `volume`'s voxels on the device: uploaded at its first frame, then kept while the
    /// server keeps the volume.
    #[cfg(feature = "gpu")]
    fn voxels(
        &self,
        gpu: &voxcast_gpu::Gpu,
        volume: &Arc<voxcast::Volume>,
    ) -> Result<voxcast_gpu::GpuVolume, Refused> {
        let mut uploaded = self
            .uploaded
            .lock()
            .map_err(|_| Refused::Render(backend_error("a GPU frame panicked")))?;
        // Volumes the server has let go free their buffers.
        uploaded.retain(|(v, _)| v.strong_count() > 0);
        let weak = Arc::downgrade(volume);
        if let Some((_, kept)) = uploaded.iter().find(|(v, _)| v.ptr_eq(&weak)) {
            return Ok(kept.clone());
        }
        // Held under the lock, so that clients asking for the same new volume at once
        // upload it once.
        match gpu.upload(volume) {
            Ok(kept) => {
                uploaded.push((weak, kept.clone()));
                Ok(kept)
            }
            Err(e @ voxcast_gpu::GpuError::TooLarge { .. }) => {
                Err(Refused::Fallback(e.to_string()))
            }
            Err(e) => Err(Refused::Render(e.into())),
        }
    }
}

/// Why a frame was not drawn on the GPU.
#[cfg(feature = "gpu")]
enum Refused {
    /// The GPU does not render it: the CPU draws it, for this reason.
    Fallback(String),
    /// The frame failed (cancelled, refused by the library, the device failed).
    Render(RenderError),
}

#[cfg(feature = "gpu")]
fn backend_error(why: &str) -> RenderError {
    RenderError::Backend { backend: "gpu", why: why.to_string() }
}
