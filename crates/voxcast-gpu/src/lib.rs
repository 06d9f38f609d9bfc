//! voxcast on the GPU: a ray caster in a WGSL compute shader, on wgpu, that gives the CPU's
//! pictures under the same conventions (docs/conventions.md; docs/gpu.md says what is done).
//!
//! [`Gpu`] implements the library's [`Renderer`]. Its design, in three choices:
//!
//! - **The CPU's sample lattice, exactly.** The host sets every ray up as the CPU ray caster
//!   does — `Camera::ray`, then `RaySpace::clip_offset` in f64 (crop box, clip planes, the
//!   jitter fraction of the same per-pixel hash) — and hands the shader the first sample,
//!   the step and the count in voxel space as f32, so the shader's samples are the CPU's
//!   `start + step·i`. A frame's setup is a few operations per pixel; the marching is on the GPU.
//! - **Native voxels, trilinear in the shader.** The voxels are one storage buffer of their
//!   native values (u8 four to a u32 word, u16 and i16 two, f32 as they are), read back to
//!   f32 exactly and interpolated with the CPU's arithmetic in its order. No hardware
//!   filtering (its 8-bit fractions would miss the tolerance), no conversion to f32 on upload
//!   (u16 voxels stay 2 bytes). The upload is kept between frames of the same volume.
//! - **The library's tables.** The baked, step-corrected TF table ([`TransferLut::layout`])
//!   is uploaded as it is and looked up with its own rule (a few recent tables are kept on
//!   the device, so a frame whose table is one of them uploads none); gradient opacity and
//!   the isosurfaces go as small lists.
//!
//! For a server drawing many frames of several volumes (the viewer), [`Gpu::upload`] gives a
//! [`GpuVolume`] the caller keeps with its volume, and [`Gpu::render_rgba8`] draws a frame of
//! it straight into 8-bit RGBA from the read-back; [`Gpu::uploads`] counts what went to the
//! device.
//!
//! What it does not render yet it refuses before any work ([`Gpu::check`]): strategies other
//! than ray casting, traversals other than uniform steps, the adaptive step, bricks, precomputed
//! gradients (`auto` shades on the fly here),
//! pre-integrated and 2D classification, slice mode. Empty-space skipping (which never
//! changes an image) is done in post-classified DVR as the CPU does it: per frame, one bit
//! per macrocell of the volume's min/max grid says whether the TF can see any value of the
//! block, and a ray leaps over the invisible blocks to the first sample past them, on the
//! same lattice. MIP, MinIP and iso, which the CPU also skips in, take every sample on the
//! GPU; ray packets are the CPU's alone.
//!
//! [`TransferLut::layout`]: voxcast::classify::lut::TransferLut::layout

mod frame;

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use thiserror::Error;
use voxcast::camera::Camera;
use voxcast::render::{
    Classification, Feature, FrameContext, Limitation, Mode, RenderError, RenderSettings,
    RenderStats, Renderer, Strategy, StrategyKind, Traversal, Unsupported,
};
use voxcast::volume::Geometry;
use voxcast::{Image, Volume, VoxelData, VoxelType};

pub use frame::{GpuFrame, Rgba8Frame};

/// The TF tables kept on the device (the most recent ones).
const KEPT_TABLES: usize = 8;

/// What goes wrong on the GPU path, by fault.
#[derive(Debug, Error)]
pub enum GpuError {
    /// No adapter (GPU, or a software rasteriser such as lavapipe) was found.
    #[error("no GPU adapter found (backends {backends}): install a Vulkan driver (for a software one, Mesa's lavapipe: mesa-vulkan-drivers), or render on the CPU")]
    NoAdapter {
        /// The backends searched.
        backends: String,
    },
    /// The adapter would not give a device.
    #[error("the GPU adapter {adapter} gave no device: {why}")]
    NoDevice {
        /// The adapter's name.
        adapter: String,
        /// wgpu's words.
        why: String,
    },
    /// The request uses something the GPU backend does not render.
    #[error("the GPU backend does not render {what} yet")]
    Unsupported {
        /// What, in concepts.
        what: String,
        /// The library's feature, where there is one.
        feature: Option<Feature>,
    },
    /// A buffer would pass one of the device's limits.
    #[error("the {what} takes {bytes} bytes, more than the GPU's limit of {limit} bytes ({name}): render it on the CPU")]
    TooLarge {
        /// What the buffer holds.
        what: &'static str,
        /// Its size.
        bytes: u64,
        /// The limit.
        limit: u64,
        /// The limit's name in wgpu's `Limits`.
        name: &'static str,
    },
    /// The frame failed on the device (a lost device, a failed read-back).
    #[error("the GPU failed: {0}")]
    Device(String),
    /// The library refused the request.
    #[error(transparent)]
    Render(#[from] RenderError),
}

impl From<GpuError> for RenderError {
    fn from(e: GpuError) -> Self {
        match e {
            GpuError::Render(r) => r,
            GpuError::TooLarge { what, bytes, limit, .. } => RenderError::Limited {
                strategy: StrategyKind::RayCast,
                why: Limitation::TooMuchMemory {
                    what: format!("GPU buffer for the {what}"),
                    bytes: Some(bytes),
                    limit,
                },
            },
            GpuError::Unsupported { feature: Some(option), .. } => {
                RenderError::Unsupported(Unsupported {
                    strategy: StrategyKind::RayCast,
                    option,
                    with: None,
                })
            }
            other => RenderError::Backend { backend: "gpu", why: other.to_string() },
        }
    }
}

/// One adapter wgpu can see, for reports (`voxcast info --backends`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AdapterSummary {
    /// The device's name (`llvmpipe (LLVM 15.0.6, 256 bits)`, `NVIDIA H100`, …).
    pub name: String,
    /// The API (`vulkan`, `gl`, …).
    pub backend: String,
    /// Discrete, integrated, virtual, CPU or other.
    pub device_type: String,
    /// The driver and its version.
    pub driver: String,
}

impl std::fmt::Display for AdapterSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({}, {}", self.name, self.backend, self.device_type)?;
        if !self.driver.is_empty() {
            write!(f, ", {}", self.driver)?;
        }
        f.write_str(")")
    }
}

fn summary(info: &wgpu::AdapterInfo) -> AdapterSummary {
    let driver = [info.driver.as_str(), info.driver_info.as_str()]
        .iter()
        .filter(|s| !s.is_empty())
        .copied()
        .collect::<Vec<_>>()
        .join(" ");
    AdapterSummary {
        name: info.name.clone(),
        backend: info.backend.to_string(),
        device_type: format!("{:?}", info.device_type).to_lowercase(),
        driver,
    }
}

/// The instance of this process: backends from `WGPU_BACKEND` where it is set (wgpu's
/// variable), else every backend wgpu was built with.
fn instance() -> wgpu::Instance {
    wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env())
}

/// Every adapter wgpu finds, best first as wgpu lists them.
pub fn adapters() -> Vec<AdapterSummary> {
    let instance = instance();
    let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::all());
    pollster::block_on(instance.enumerate_adapters(backends))
        .iter()
        .map(|a| summary(&a.get_info()))
        .collect()
}

/// A pipeline per shader configuration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct Key {
    voxel: u32,
    filter: u32,
    mode: u32,
    shaded: bool,
    gradient_opacity: bool,
    back_to_front: bool,
    skip: bool,
}

/// The voxels of the last volume rendered, on the device.
struct Uploaded {
    /// A clone of the volume (it shares the voxels), so that its storage stays alive and
    /// the identity below cannot be reused by another volume.
    volume: Volume,
    buffer: Arc<wgpu::Buffer>,
}

/// Which voxels a buffer holds: type, grid, and where the volume's storage lies.
#[derive(Debug, Clone, PartialEq)]
struct Identity {
    voxel_type: VoxelType,
    geometry: Geometry,
    address: (usize, usize),
}

impl Identity {
    fn of(volume: &Volume) -> Identity {
        let address = match volume.data() {
            VoxelData::U8(d) => (d.as_ptr() as usize, d.len()),
            VoxelData::U16(d) => (d.as_ptr() as usize, d.len()),
            VoxelData::I16(d) => (d.as_ptr() as usize, d.len()),
            VoxelData::F32(d) => (d.as_ptr() as usize, d.len()),
        };
        Identity { voxel_type: volume.voxel_type(), geometry: volume.geometry().clone(), address }
    }
}

/// A volume's voxels on the device, from [`Gpu::upload`]: uploaded once, drawn by any number
/// of frames ([`Gpu::render_rgba8`]). Cheap to clone (clones share the buffer); the device
/// memory is freed when the last clone goes.
///
/// It knows its volume by type, grid and the address of its voxels, without holding them:
/// keep it no longer than the volume (a cache keyed by a `Weak` of the volume does so), or
/// another volume could come to lie at the same address.
#[derive(Clone)]
pub struct GpuVolume {
    buffer: Arc<wgpu::Buffer>,
    identity: Identity,
}

impl std::fmt::Debug for GpuVolume {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuVolume")
            .field("voxel_type", &self.identity.voxel_type)
            .field("dims", &self.identity.geometry.dims())
            .field("bytes", &self.buffer.size())
            .finish()
    }
}

impl GpuVolume {
    /// True when this holds `volume`'s voxels (the volume it was uploaded from, or a clone).
    pub fn holds(&self, volume: &Volume) -> bool {
        self.identity == Identity::of(volume)
    }

    /// The bytes it takes on the device.
    pub fn bytes(&self) -> u64 {
        self.buffer.size()
    }
}

/// What a [`Gpu`] has uploaded since it was opened: volumes (voxel buffers) and TF tables,
/// each as a count and bytes. A frame uploads its rays and uniforms besides; those are not
/// counted.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Uploads {
    /// Voxel buffers uploaded.
    pub volumes: u64,
    /// Their bytes.
    pub volume_bytes: u64,
    /// TF tables uploaded (a frame whose table is one of the last few kept uploads none).
    pub tables: u64,
    /// Their bytes.
    pub table_bytes: u64,
}

#[derive(Debug, Default)]
struct UploadCounters {
    volumes: AtomicU64,
    volume_bytes: AtomicU64,
    tables: AtomicU64,
    table_bytes: AtomicU64,
}

/// A TF table on the device, with its entries to recognise it by.
struct KeptTable {
    entries: Vec<[f32; 4]>,
    buffer: Arc<wgpu::Buffer>,
}

/// The GPU renderer: a device, its pipelines, the voxels of the last volume rendered through
/// [`Renderer`], the last few TF tables, and the upload counters.
pub struct Gpu {
    adapter: AdapterSummary,
    device: wgpu::Device,
    queue: wgpu::Queue,
    limits: wgpu::Limits,
    layout: wgpu::BindGroupLayout,
    pipelines: Mutex<HashMap<Key, Arc<wgpu::ComputePipeline>>>,
    uploaded: Mutex<Option<Uploaded>>,
    tables: Mutex<Vec<KeptTable>>,
    counters: UploadCounters,
}

impl std::fmt::Debug for Gpu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Gpu").field("adapter", &self.adapter).finish_non_exhaustive()
    }
}

impl Gpu {
    /// Opens the best adapter wgpu finds (high performance first) and a device on it with
    /// the adapter's own limits.
    pub fn new() -> Result<Gpu, GpuError> {
        pollster::block_on(Gpu::open())
    }

    async fn open() -> Result<Gpu, GpuError> {
        let instance = instance();
        let options = wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            ..Default::default()
        };
        let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::all());
        let adapter = instance
            .request_adapter(&options)
            .await
            .map_err(|_| GpuError::NoAdapter { backends: format!("{backends:?}") })?;
        let info = summary(&adapter.get_info());
        let limits = adapter.limits();
        let descriptor = wgpu::DeviceDescriptor {
            label: Some("voxcast"),
            required_limits: limits.clone(),
            ..Default::default()
        };
        let (device, queue) = adapter
            .request_device(&descriptor)
            .await
            .map_err(|e| GpuError::NoDevice { adapter: info.name.clone(), why: e.to_string() })?;
        let layout = frame::bind_group_layout(&device);
        Ok(Gpu {
            adapter: info,
            device,
            queue,
            limits,
            layout,
            pipelines: Mutex::new(HashMap::new()),
            uploaded: Mutex::new(None),
            tables: Mutex::new(Vec::new()),
            counters: UploadCounters::default(),
        })
    }

    /// The adapter in use.
    pub fn adapter(&self) -> &AdapterSummary {
        &self.adapter
    }

    /// Refuses, before any work, what the GPU backend does not render (in concepts).
    pub fn check(settings: &RenderSettings, camera: &Camera) -> Result<(), GpuError> {
        let _ = camera;
        let refuse = |what: &str, feature: Option<Feature>| {
            Err(GpuError::Unsupported { what: what.to_string(), feature })
        };
        let ray = match settings.strategy {
            Strategy::RayCast(r) => r,
            other => {
                return refuse(&format!("the {} strategy (ray casting only)", other.name()), None)
            }
        };
        if ray.traversal != Traversal::Uniform {
            let what = format!("the {} traversal (uniform steps only)", ray.traversal);
            return refuse(&what, Some(Feature::Traversal(ray.traversal)));
        }
        if ray.adaptive_step {
            return refuse("the adaptive step", Some(Feature::AdaptiveStep));
        }
        if ray.bricks.is_some() {
            return refuse("rendering by bricks", Some(Feature::Bricks));
        }
        if ray.gradients == voxcast::render::Gradients::Precomputed {
            let what = "precomputed gradients (gradients on the fly only)";
            return refuse(what, Some(Feature::PrecomputedGradients));
        }
        match &settings.mode {
            Mode::Dvr(Classification::PreIntegrated) => {
                refuse("pre-integrated classification", Some(Feature::PreIntegration))
            }
            Mode::Dvr(Classification::TwoD(_)) => {
                refuse("2D transfer functions", Some(Feature::TransferFunction2d))
            }
            Mode::Slice(_) => {
                refuse("slice mode", Some(Feature::Mode(voxcast::render::ModeKind::Slice)))
            }
            _ => Ok(()),
        }
    }

    /// Renders the frame, with what the GPU found besides the image (the first isosurface
    /// hit of each pixel).
    /// The settings are validated against the volume first, as [`render_with`] does; a
    /// frame cancelled before its dispatch stops with [`RenderError::Cancelled`] (once
    /// dispatched, it runs to its end).
    ///
    /// [`render_with`]: voxcast::render::render_with
    pub fn render_frame(&self, frame: &FrameContext<'_>) -> Result<GpuFrame, GpuError> {
        frame.settings.validate_for(frame.volume)?;
        Gpu::check(frame.settings, frame.camera)?;
        if frame.cancelled() {
            return Err(RenderError::Cancelled.into());
        }
        frame::render(self, frame)
    }

    /// Uploads `volume`'s voxels to the device, for [`Gpu::render_rgba8`]: refused with the
    /// limit named where they pass one of the device's buffer limits.
    /// The device's errors (out of memory) come back as [`GpuError::Device`].
    pub fn upload(&self, volume: &Volume) -> Result<GpuVolume, GpuError> {
        let buffer = Arc::new(frame::scoped(self, || frame::upload_voxels(self, volume))?);
        Ok(GpuVolume { buffer, identity: Identity::of(volume) })
    }

    /// Renders the frame of `voxels` (uploaded from `frame.volume`, see [`Gpu::upload`]) as
    /// 8-bit straight RGBA, converted straight from the read-back buffer (the same bytes as
    /// [`Image::to_rgba8`] of [`Gpu::render_frame`]'s image, without the image between).
    /// Checked as [`Gpu::render_frame`] checks; the cancel flag is looked at before the
    /// dispatch and after the read-back (a dispatch, once submitted, runs to its end).
    pub fn render_rgba8(
        &self,
        voxels: &GpuVolume,
        frame: &FrameContext<'_>,
    ) -> Result<Rgba8Frame, GpuError> {
        frame.settings.validate_for(frame.volume)?;
        self.supports(frame.settings, frame.camera).map_err(RenderError::Unsupported)?;
        Gpu::check(frame.settings, frame.camera)?;
        if !voxels.holds(frame.volume) {
            return Err(GpuError::Device(
                "the uploaded voxels are not the frame's volume (upload it first)".into(),
            ));
        }
        if frame.cancelled() {
            return Err(RenderError::Cancelled.into());
        }
        frame::render_rgba8(self, frame, voxels.buffer.clone())
    }

    /// What has been uploaded since the device was opened.
    pub fn uploads(&self) -> Uploads {
        let c = &self.counters;
        let get = |a: &AtomicU64| a.load(Ordering::Relaxed);
        Uploads {
            volumes: get(&c.volumes),
            volume_bytes: get(&c.volume_bytes),
            tables: get(&c.tables),
            table_bytes: get(&c.table_bytes),
        }
    }

    /// The volume's voxels on the device: uploaded once, kept while the same volume (or a
    /// clone of it, which shares its voxels) is rendered.
    fn voxels(&self, volume: &Volume) -> Result<Arc<wgpu::Buffer>, GpuError> {
        let mut uploaded =
            self.uploaded.lock().map_err(|_| GpuError::Device("a frame panicked".into()))?;
        if let Some(u) = uploaded.as_ref() {
            if same_voxels(&u.volume, volume) {
                return Ok(u.buffer.clone());
            }
        }
        *uploaded = None;
        let buffer = Arc::new(frame::upload_voxels(self, volume)?);
        *uploaded = Some(Uploaded { volume: volume.clone(), buffer: buffer.clone() });
        Ok(buffer)
    }

    /// The TF table `entries` on the device: one of the last [`KEPT_TABLES`] uploaded when
    /// its entries are the same, else uploaded now.
    fn table(&self, entries: &[[f32; 4]]) -> Result<Arc<wgpu::Buffer>, GpuError> {
        use wgpu::util::DeviceExt;
        let mut kept =
            self.tables.lock().map_err(|_| GpuError::Device("a frame panicked".into()))?;
        if let Some(i) = kept.iter().position(|t| t.entries == entries) {
            // The most recent last.
            let hit = kept.remove(i);
            let buffer = hit.buffer.clone();
            kept.push(hit);
            return Ok(buffer);
        }
        let bytes: &[u8] = bytemuck::cast_slice(entries);
        let buffer = Arc::new(self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("voxcast lut"),
            contents: bytes,
            usage: wgpu::BufferUsages::STORAGE,
        }));
        self.counters.tables.fetch_add(1, Ordering::Relaxed);
        self.counters.table_bytes.fetch_add(bytes.len() as u64, Ordering::Relaxed);
        if kept.len() >= KEPT_TABLES {
            kept.remove(0);
        }
        kept.push(KeptTable { entries: entries.to_vec(), buffer: buffer.clone() });
        Ok(buffer)
    }

    fn pipeline(&self, key: Key) -> Result<Arc<wgpu::ComputePipeline>, GpuError> {
        let mut pipelines =
            self.pipelines.lock().map_err(|_| GpuError::Device("a frame panicked".into()))?;
        if let Some(p) = pipelines.get(&key) {
            return Ok(p.clone());
        }
        let p = Arc::new(frame::pipeline(self, key)?);
        pipelines.insert(key, p.clone());
        Ok(p)
    }
}

/// True when `a` and `b` hold the same voxels on the same grid.
fn same_voxels(a: &Volume, b: &Volume) -> bool {
    Identity::of(a) == Identity::of(b)
}

impl Renderer for Gpu {
    fn name(&self) -> &str {
        "gpu"
    }

    fn supports(&self, settings: &RenderSettings, camera: &Camera) -> Result<(), Unsupported> {
        voxcast::render::capability::check(settings.strategy.kind(), settings, Some(camera))?;
        // A refusal without a feature of its own (another strategy) comes from `render`, in
        // the GPU backend's words.
        match Gpu::check(settings, camera) {
            Err(GpuError::Unsupported { feature: Some(option), .. }) => {
                Err(Unsupported { strategy: settings.strategy.kind(), option, with: None })
            }
            _ => Ok(()),
        }
    }

    fn render(&self, frame: &FrameContext<'_>) -> Result<(Image, RenderStats), RenderError> {
        let f = self.render_frame(frame)?;
        Ok((f.image, f.stats))
    }
}
