//! One frame on the GPU: the rays set up on the host (the CPU's lattice), the uniforms and
//! tables, the dispatch and the read-back.

use bytemuck::{Pod, Zeroable};
use glam::{DVec3, Vec3, Vec4};
use rayon::prelude::*;
use wgpu::util::DeviceExt;

use voxcast::render::raycast::RaySpace;
use voxcast::render::{Classification, FrameContext, Mode, Order, RenderError, RenderStats};
use voxcast::sample::Filter;
use voxcast::{Image, Volume, VoxelData};

use super::{Gpu, GpuError, Key};

/// The WGSL source, its `@NAME@` constants replaced per pipeline.
const SHADER: &str = include_str!("raycast.wgsl");

/// Workgroup side (8 × 8 invocations), as the shader declares it.
const GROUP: u32 = 8;

/// The shader's `Params` (14 vec4s; the WGSL struct says what each holds).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct Params {
    dims: [u32; 4],
    strides: [u32; 4],
    rows: [u32; 4],
    cell_hi: [i32; 4],
    hi: [f32; 4],
    spacing: [f32; 4],
    gradient: [[f32; 4]; 3],
    lut: [f32; 4],
    background: [f32; 4],
    shading: [f32; 4],
    counts: [u32; 4],
    blocks: [u32; 4],
}

/// The shader's `RayIn`: first sample and count, step, light.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct RayIn {
    start: [f32; 4],
    step: [f32; 4],
    light: [f32; 4],
}

/// A rendered frame and what the GPU found besides the image.
#[derive(Debug, Clone)]
pub struct GpuFrame {
    /// The image (straight alpha).
    pub image: Image,
    /// Rays, samples taken, samples leapt over by empty-space skipping (DVR) and rays
    /// stopped early.
    pub stats: RenderStats,
    /// Iso mode: each pixel's first isosurface hit in world space, row by row (`None`
    /// where the ray met none); empty for the other modes.
    pub first_hits: Vec<Option<DVec3>>,
}

/// A frame as 8-bit straight RGBA, converted from the read-back buffer
/// ([`Gpu::render_rgba8`](super::Gpu::render_rgba8)).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rgba8Frame {
    /// Row-major RGBA bytes: `round(clamp(x, 0, 1)·255)` of the straight colour and alpha,
    /// as `Image::to_rgba8` gives them.
    pub rgba: Vec<u8>,
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
}

/// The bind group layout: the uniforms, five storage buffers read, two written, and the
/// macrocell visibility read.
pub(super) fn bind_group_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    let storage = |binding: u32, read_only: bool| wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    };
    let uniform = wgpu::BindGroupLayoutEntry {
        binding: 0,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    };
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("voxcast raycast"),
        entries: &[
            uniform,
            storage(1, true),
            storage(2, true),
            storage(3, true),
            storage(4, true),
            storage(5, false),
            storage(6, false),
            storage(7, true),
        ],
    })
}

/// The pipeline of one configuration.
pub(super) fn pipeline(gpu: &Gpu, key: Key) -> Result<wgpu::ComputePipeline, GpuError> {
    let scope = gpu.device.push_error_scope(wgpu::ErrorFilter::Validation);
    let source = SHADER
        .replace("@VOXEL@", &key.voxel.to_string())
        .replace("@FILTER@", &key.filter.to_string())
        .replace("@MODE@", &key.mode.to_string())
        .replace("@SHADED@", &key.shaded.to_string())
        .replace("@GRADIENT_OPACITY@", &key.gradient_opacity.to_string())
        .replace("@BACK_TO_FRONT@", &key.back_to_front.to_string())
        .replace("@SKIP@", &key.skip.to_string());
    let module = gpu.device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("voxcast raycast"),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let layout = gpu.device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("voxcast raycast"),
        bind_group_layouts: &[Some(&gpu.layout)],
        immediate_size: 0,
    });
    let pipeline = gpu.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("voxcast raycast"),
        layout: Some(&layout),
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    });
    match pollster::block_on(scope.pop()) {
        Some(e) => Err(GpuError::Device(format!("the ray-casting shader: {e}"))),
        None => Ok(pipeline),
    }
}

/// Checks a buffer's size against the device's limits.
fn fits(gpu: &Gpu, what: &'static str, bytes: u64) -> Result<(), GpuError> {
    let binding = gpu.limits.max_storage_buffer_binding_size;
    if bytes > binding {
        return Err(GpuError::TooLarge {
            what,
            bytes,
            limit: binding,
            name: "max_storage_buffer_binding_size",
        });
    }
    let buffer = gpu.limits.max_buffer_size;
    if bytes > buffer {
        return Err(GpuError::TooLarge { what, bytes, limit: buffer, name: "max_buffer_size" });
    }
    Ok(())
}

/// The voxels as the shader reads them: native values packed in u32 words (little endian),
/// the last word padded with zeros.
pub(super) fn upload_voxels(gpu: &Gpu, volume: &Volume) -> Result<wgpu::Buffer, GpuError> {
    let bytes: &[u8] = match volume.data() {
        VoxelData::U8(d) => d,
        VoxelData::U16(d) => bytemuck::cast_slice(d),
        VoxelData::I16(d) => bytemuck::cast_slice(d),
        VoxelData::F32(d) => bytemuck::cast_slice(d),
    };
    if volume.geometry().voxel_count() > u32::MAX as usize {
        return Err(GpuError::TooLarge {
            what: "voxels",
            bytes: bytes.len() as u64,
            limit: u64::from(u32::MAX),
            name: "voxel index (u32)",
        });
    }
    let size = (bytes.len() as u64).div_ceil(4).max(1) * 4;
    fits(gpu, "voxels", size)?;
    let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("voxcast voxels"),
        size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    // The whole words straight from the volume's storage, then the padded tail.
    let whole = bytes.len() / 4 * 4;
    // Chunks of 64 MiB keep the staging memory small.
    for (c, chunk) in bytes[..whole].chunks(64 << 20).enumerate() {
        gpu.queue.write_buffer(&buffer, (c as u64) << 26, chunk);
    }
    if whole < bytes.len() || bytes.is_empty() {
        let mut tail = [0u8; 4];
        tail[..bytes.len() - whole].copy_from_slice(&bytes[whole..]);
        gpu.queue.write_buffer(&buffer, whole as u64, &tail);
    }
    gpu.counters.volumes.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    gpu.counters.volume_bytes.fetch_add(size, std::sync::atomic::Ordering::Relaxed);
    Ok(buffer)
}

/// Every pixel's ray on the CPU's lattice.
fn rays(frame: &FrameContext<'_>) -> Vec<RayIn> {
    let camera = frame.camera;
    let (width, height) = (camera.width(), camera.height());
    let space = RaySpace::new(frame.geometry(), frame.step, &frame.settings.clip);
    let jitter = frame.settings.jitter;
    let mut rays = vec![RayIn::zeroed(); width * height];
    rays.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
        for (x, out) in row.iter_mut().enumerate() {
            let ray = camera.ray(x, y);
            let offset = if jitter { voxcast::render::raycast::jitter_fraction(x, y) } else { 0.0 };
            let light = (-ray.dir.as_vec3()).extend(0.0).to_array();
            *out = match space.clip_offset(&ray, offset) {
                Some(s) => RayIn {
                    start: s.start.extend(f32::from_bits(s.count)).to_array(),
                    step: s.step.extend(0.0).to_array(),
                    light: [light[0], light[1], light[2], 1.0],
                },
                None => RayIn { start: [0.0, 0.0, 0.0, f32::from_bits(0)], step: [0.0; 4], light },
            };
        }
    });
    rays
}

/// The shader's configuration for this frame.
fn key(frame: &FrameContext<'_>) -> Key {
    let s = frame.settings;
    let mode = match &s.mode {
        Mode::Dvr(_) => 0,
        Mode::Mip => 1,
        Mode::Minip => 2,
        Mode::Average => 3,
        Mode::Lmip { .. } => 4,
        Mode::Iso(_) => 5,
        Mode::Slice(_) => unreachable_mode(),
    };
    let dvr = matches!(s.mode, Mode::Dvr(Classification::PostClassified));
    // The CPU skips in post-classified DVR where the setting asks for it (the other modes it
    // skips in — MIP, MinIP, iso — the GPU does not skip yet).
    let skip = dvr
        && matches!(s.strategy, voxcast::render::Strategy::RayCast(r) if r.empty_space_skipping);
    Key {
        voxel: match frame.volume.data() {
            VoxelData::U8(_) => 0,
            VoxelData::U16(_) => 1,
            VoxelData::I16(_) => 2,
            VoxelData::F32(_) => 3,
        },
        filter: match s.filter {
            Filter::Nearest => 0,
            Filter::Trilinear => 1,
        },
        mode,
        shaded: dvr && s.shading.is_some(),
        gradient_opacity: dvr && frame.transfer.gradient_opacity().is_some(),
        back_to_front: dvr && s.order == Order::BackToFront,
        skip,
    }
}

/// Slice mode is refused by `Gpu::check` before a frame; a value that cannot be reached.
fn unreachable_mode() -> u32 {
    u32::MAX
}

/// Renders a checked frame, with the device's errors (out of memory, validation) as
/// [`GpuError::Device`] rather than wgpu's panic.
pub(super) fn render(gpu: &Gpu, frame: &FrameContext<'_>) -> Result<GpuFrame, GpuError> {
    scoped(gpu, || {
        let (width, height) = (frame.camera.width(), frame.camera.height());
        let pixels = width * height;
        let geometry = frame.geometry();
        let (key, associated, aux) = dispatch(gpu, frame, None, |key, words| {
            let associated: Vec<Vec4> = words[..pixels].iter().map(|&p| Vec4::from(p)).collect();
            let aux: Vec<[u32; 4]> = bytemuck::cast_slice(&words[pixels..]).to_vec();
            (key, associated, aux)
        })?;
        let mut stats = RenderStats { rays: pixels as u64, ..RenderStats::default() };
        for a in &aux {
            stats.samples += u64::from(a[3] & 0x3fff_ffff);
            if key.mode == 0 {
                stats.skipped += u64::from(a[0]);
            }
            stats.terminated += u64::from(a[3] >> 31);
        }
        let first_hits = if key.mode == 5 {
            aux.iter()
                .map(|a| {
                    (a[3] >> 30 & 1 == 1).then(|| {
                        let p = Vec3::new(
                            f32::from_bits(a[0]),
                            f32::from_bits(a[1]),
                            f32::from_bits(a[2]),
                        );
                        geometry.world_from_voxel(p.as_dvec3())
                    })
                })
                .collect()
        } else {
            Vec::new()
        };
        Ok(GpuFrame { image: Image::from_associated(width, height, associated), stats, first_hits })
    })
}

/// Renders a checked frame of `voxels` into 8-bit straight RGBA, converted from the mapped
/// read-back (the pixels only: no per-ray counts come back).
pub(super) fn render_rgba8(
    gpu: &Gpu,
    frame: &FrameContext<'_>,
    voxels: std::sync::Arc<wgpu::Buffer>,
) -> Result<Rgba8Frame, GpuError> {
    scoped(gpu, || {
        let (width, height) = (frame.camera.width(), frame.camera.height());
        let rgba = dispatch(gpu, frame, Some(voxels), |_, words| straight_rgba8(words))?;
        Ok(Rgba8Frame { rgba, width, height })
    })
}

/// `Image::from_associated(…).to_rgba8()` in one pass over the associated pixels: the
/// same arithmetic (straight colour `rgb / a`, zero where `a` is not above 0, then
/// `round(clamp(x, 0, 1)·255)`).
fn straight_rgba8(associated: &[[f32; 4]]) -> Vec<u8> {
    const ROWS: usize = 4096;
    let mut out = vec![0u8; associated.len() * 4];
    out.par_chunks_mut(4 * ROWS).zip(associated.par_chunks(ROWS)).for_each(|(out, pixels)| {
        for (o, &p) in out.chunks_exact_mut(4).zip(pixels) {
            let p = Vec4::from(p);
            let s = if p.w > 0.0 { (p.truncate() / p.w).extend(p.w) } else { Vec4::ZERO };
            for (o, c) in o.iter_mut().zip(s.to_array()) {
                *o = (c.clamp(0.0, 1.0) * 255.0).round() as u8;
            }
        }
    });
    out
}

/// Runs `body` inside error scopes: the device's errors (out of memory, validation) come
/// back as [`GpuError::Device`] rather than wgpu's panic.
pub(super) fn scoped<R>(
    gpu: &Gpu,
    body: impl FnOnce() -> Result<R, GpuError>,
) -> Result<R, GpuError> {
    let memory = gpu.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let validation = gpu.device.push_error_scope(wgpu::ErrorFilter::Validation);
    let result = body();
    let invalid = pollster::block_on(validation.pop());
    let out_of_memory = pollster::block_on(memory.pop());
    match (invalid.or(out_of_memory), result) {
        (Some(e), _) => Err(GpuError::Device(e.to_string())),
        (None, r) => r,
    }
}

/// Sets the frame up, dispatches it and hands the mapped read-back to `read`: the pixels
/// (associated RGBA, f32), then, where `voxels` is `None` (the [`Renderer`] path, its
/// voxels the last volume's), each ray's aux words. The cancel flag is looked at before
/// the dispatch and after the read-back.
///
/// [`Renderer`]: voxcast::render::Renderer
fn dispatch<R>(
    gpu: &Gpu,
    frame: &FrameContext<'_>,
    voxels: Option<std::sync::Arc<wgpu::Buffer>>,
    read: impl FnOnce(Key, &[[f32; 4]]) -> R,
) -> Result<R, GpuError> {
    let with_aux = voxels.is_none();
    let settings = frame.settings;
    let camera = frame.camera;
    let (width, height) = (camera.width(), camera.height());
    let pixels = width * height;
    let key = key(frame);
    if key.mode == u32::MAX {
        return Err(GpuError::Unsupported { what: "slice mode".into(), feature: None });
    }
    fits(gpu, "rays", (pixels * std::mem::size_of::<RayIn>()) as u64)?;
    fits(gpu, "image", (pixels * 16) as u64)?;
    let voxels = match voxels {
        Some(v) => v,
        None => gpu.voxels(frame.volume)?,
    };
    let pipeline = gpu.pipeline(key)?;

    // The tables, as the CPU bakes them for its step.
    let tables = frame.tables(frame.step);
    let (lo, scale, top, entries) = tables.lut.layout();
    // The macrocells' visibility under this frame's table, one bit per block, as the CPU's
    // skip grid marks it (`any_visible` over each block's range); one zero word when the
    // frame does not skip. The macrocells are built once per volume and kept with it.
    let (blocks, visibility) = if key.skip {
        let cells = frame.volume.macrocells();
        let ranges = cells.ranges();
        let mut bits = vec![0u32; ranges.len().div_ceil(32).max(1)];
        for (m, r) in ranges.iter().enumerate() {
            if tables.lut.any_visible(r.min, r.max, 0) {
                bits[m / 32] |= 1 << (m % 32);
            }
        }
        let d = cells.dims();
        ([d[0] as u32, d[1] as u32, d[2] as u32, 0], bits)
    } else {
        ([0; 4], vec![0u32])
    };
    let mut extras: Vec<[f32; 4]> = Vec::new();
    let mut surfaces = 0u32;
    if let Mode::Iso(list) = &settings.mode {
        let mut list = list.clone();
        list.sort_by(|a, b| a.value.total_cmp(&b.value));
        for s in &list {
            extras.push([s.value, s.alpha, 0.0, 0.0]);
            extras.push([s.rgb.x, s.rgb.y, s.rgb.z, 0.0]);
        }
        surfaces = list.len() as u32;
    }
    let go_offset = extras.len() as u32;
    let mut go_count = 0u32;
    if key.gradient_opacity {
        if let Some(g) = frame.transfer.gradient_opacity() {
            for &(m, f) in g.points() {
                extras.push([m as f32, f, 0.0, 0.0]);
            }
            go_count = g.points().len() as u32;
        }
    }
    if extras.is_empty() {
        extras.push([0.0; 4]);
    }

    let geometry = frame.geometry();
    let dims = geometry.dims();
    let spacing = geometry.spacing();
    let g = frame.gradient_matrix();
    let shading = settings.shading.unwrap_or_default();
    let threshold = settings.early_ray_termination;
    let threshold = if threshold >= 1.0 { 2.0 } else { threshold };
    let axis = |n: usize| u32::from(n > 1);
    let params = Params {
        dims: [dims[0] as u32, dims[1] as u32, dims[2] as u32, width as u32],
        strides: [
            axis(dims[0]),
            (dims[0] as u32) * axis(dims[1]),
            (dims[0] * dims[1]) as u32 * axis(dims[2]),
            height as u32,
        ],
        rows: [1, dims[0] as u32, (dims[0] * dims[1]) as u32, surfaces],
        cell_hi: [
            dims[0].saturating_sub(2) as i32,
            dims[1].saturating_sub(2) as i32,
            dims[2].saturating_sub(2) as i32,
            0,
        ],
        hi: [(dims[0] - 1) as f32, (dims[1] - 1) as f32, (dims[2] - 1) as f32, frame.min_gradient],
        spacing: [spacing[0] as f32, spacing[1] as f32, spacing[2] as f32, threshold],
        gradient: [
            g.x_axis.extend(0.0).to_array(),
            g.y_axis.extend(0.0).to_array(),
            g.z_axis.extend(0.0).to_array(),
        ],
        lut: [lo, scale, top, settings.mode.lmip_threshold()],
        background: settings.background.rgba().to_array(),
        shading: [shading.ambient, shading.diffuse, shading.specular, shading.shininess],
        counts: [(entries.len() - 1) as u32, go_count, go_offset, 0],
        blocks,
    };

    let device = &gpu.device;
    let init = |label: &str, contents: &[u8], usage: wgpu::BufferUsages| {
        device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents,
            usage,
        })
    };
    let rays = rays(frame);
    let uniform = init("voxcast params", bytemuck::bytes_of(&params), wgpu::BufferUsages::UNIFORM);
    let ray_buffer = init("voxcast rays", bytemuck::cast_slice(&rays), wgpu::BufferUsages::STORAGE);
    let lut: Vec<[f32; 4]> = entries.iter().map(|e| e.to_array()).collect();
    let lut_buffer = gpu.table(&lut)?;
    let extra_buffer =
        init("voxcast extras", bytemuck::cast_slice(&extras), wgpu::BufferUsages::STORAGE);
    let visible_buffer =
        init("voxcast visible", bytemuck::cast_slice(&visibility), wgpu::BufferUsages::STORAGE);
    let out_size = (pixels * 16) as u64;
    let output = |label: &str| {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: out_size,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        })
    };
    let pixel_buffer = output("voxcast pixels");
    let aux_buffer = output("voxcast aux");
    let readback = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("voxcast readback"),
        size: if with_aux { 2 * out_size } else { out_size },
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    fn entry(binding: u32, buffer: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
        wgpu::BindGroupEntry { binding, resource: buffer.as_entire_binding() }
    }
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("voxcast raycast"),
        layout: &gpu.layout,
        entries: &[
            entry(0, &uniform),
            entry(1, &voxels),
            entry(2, &ray_buffer),
            entry(3, &lut_buffer),
            entry(4, &extra_buffer),
            entry(5, &pixel_buffer),
            entry(6, &aux_buffer),
            entry(7, &visible_buffer),
        ],
    });
    let mut encoder =
        device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("voxcast") });
    {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("voxcast raycast"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.dispatch_workgroups(
            (width as u32).div_ceil(GROUP),
            (height as u32).div_ceil(GROUP),
            1,
        );
    }
    encoder.copy_buffer_to_buffer(&pixel_buffer, 0, &readback, 0, out_size);
    if with_aux {
        encoder.copy_buffer_to_buffer(&aux_buffer, 0, &readback, out_size, out_size);
    }
    // The last look at the flag before the GPU starts: once submitted, the dispatch runs to
    // its end (wgpu cannot stop it part-way).
    if frame.cancelled() {
        return Err(RenderError::Cancelled.into());
    }
    gpu.queue.submit([encoder.finish()]);

    let slice = readback.slice(..);
    let (sender, receiver) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = sender.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| GpuError::Device(e.to_string()))?;
    receiver
        .recv()
        .map_err(|e| GpuError::Device(e.to_string()))?
        .map_err(|e| GpuError::Device(e.to_string()))?;
    let out = {
        let view = slice.get_mapped_range().map_err(|e| GpuError::Device(e.to_string()))?;
        read(key, bytemuck::cast_slice(&view))
    };
    readback.unmap();
    if frame.cancelled() {
        return Err(RenderError::Cancelled.into());
    }
    Ok(out)
}
