//! Ray packets: eight rays at a time in SIMD lanes, for the common case of ray casting —
//! post-classified DVR, front to back, uniform steps, trilinear reconstruction of u8 or u16
//! voxels, shaded or not, with empty-space skipping and early ray termination.
//!
//! The scalar path ([`super::raycast`]) is the reference: the kernel performs its
//! floating-point operations in its order, so every pixel is bitwise the same (the tests
//! compare the two). Rays are grouped eight by eight in a tile's pixel order; each lane keeps
//! its own clipped segment, jitter, light direction and termination. Empty-space skipping
//! comes in two forms. Where every lane's sample of an index lies within a margin of
//! [`FINE_MARGINS`] (at most [`crate::volume::FINE_CELL`] voxels) of a leading ray's —
//! the centre of the lanes' starts and steps; typical at a voxel per pixel or finer — the
//! packet looks up the leader's fine block sample by sample, its range widened by that
//! margin, so one decision covers all eight rays. Elsewhere each lane takes the scalar
//! path's macrocell decision, and the packet leaps when no running lane is in a visible
//! block. Either way every running lane is sampled otherwise — a lane in an invisible block
//! then adds exact zeros, so its pixel does not depend on its neighbours.
//!
//! The kernel needs AVX2 (x86-64, checked at run time); elsewhere, and for any other
//! configuration, the scalar path renders. `RenderSettings::ray_packets` turns it off.

use glam::{Mat3, Vec3, Vec4};

use super::raycast::{Frame, Rendered, Segment, Traced};
use super::{Classification, Mode, Order, Traversal};
use crate::classify::lut::TransferLut;
use crate::composite::{Compositor, Extreme, FrontToBack};
use crate::sample::{Filter, Sampler, Trilinear, VoxelGrid};
use crate::shade::BlinnPhong;
use crate::volume::{FineCells, Span, VoxelData, VoxelType, FINE_MARGINS};
use crate::RenderStats;
use rayon::prelude::*;

#[cfg(target_arch = "x86_64")]
mod avx2;
mod setup;

use setup::{ParallelSetup, RowSegments};

/// Rays per packet.
pub(crate) const LANES: usize = 8;
/// Pixel rows per packet (of `LANES / PACKET_ROWS` columns).
const PACKET_ROWS: usize = 2;

/// One ray of a packet: its clipped segment (voxel space) and its light direction.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct LaneIn {
    pub start: Vec3,
    pub step: Vec3,
    /// Samples on the segment; 0 for a padding lane.
    pub count: u32,
    /// A brick's lanes: the index of the first sample on the whole volume's lattice
    /// (positions `start + step·(first + s) − offset`, [`Kernel::offset`]); 0 otherwise.
    pub first: u32,
    /// Unit direction towards the light (the camera), world space.
    pub light: Vec3,
}

/// What one lane's ray gives.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct LaneOut {
    pub color: Vec3,
    pub alpha: f32,
    pub samples: u64,
    pub skipped: u64,
    pub terminated: bool,
}

/// The voxels the kernel reads.
#[derive(Clone, Copy)]
pub(crate) enum Voxels<'a> {
    U8(&'a [u8]),
    U16(&'a [u16]),
}

/// The transfer table as RGBA entries with the last one repeated, so that the entry after
/// any index the lookup produces exists.
pub(crate) struct LutLanes {
    pub lo: f32,
    pub scale: f32,
    pub top: f32,
    pub rgba: Vec<[f32; 4]>,
    /// `[e0 − 1, e1 + 1]` for the first and last entries e0, e1 of non-zero opacity: a value
    /// whose table position lies outside looks up two zero entries (opacity exactly 0).
    pub visible_entries: [f32; 2],
}

impl LutLanes {
    fn new(lut: &TransferLut) -> Self {
        let (lo, scale, top, entries) = lut.layout();
        let mut rgba: Vec<[f32; 4]> = entries.iter().map(|e| e.to_array()).collect();
        rgba.push(entries[entries.len() - 1].to_array());
        let first = entries.iter().position(|e| e.w > 0.0);
        let last = entries.iter().rposition(|e| e.w > 0.0);
        let visible_entries = match (first, last) {
            (Some(a), Some(b)) => [a as f32 - 1.0, b as f32 + 1.0],
            // No visible entry: every position is outside.
            _ => [f32::INFINITY, f32::NEG_INFINITY],
        };
        LutLanes { lo, scale, top, rgba, visible_entries }
    }
}

/// The grid's bounds and strides as the trilinear sampler holds them.
pub(crate) struct GridLanes {
    pub hi: [f32; 3],
    pub cell_hi: [i32; 3],
    /// `1, nx, nx·ny`.
    pub rows: [i32; 3],
    pub inv_two_spacing: [f32; 3],
}

/// The skip grid's block decision in lane form ([`super::skip::SkipGrid::block`] and
/// `samples_inside`).
pub(crate) struct SkipLanes {
    /// Per block: −1 (all bits set) where visible, 0 where not.
    pub visible: Vec<i32>,
    pub dims: [i32; 3],
    pub hi: [f32; 3],
    pub cell_hi: [i32; 3],
    /// The packet level: per margin of [`FINE_MARGINS`] and block of
    /// [`crate::volume::FINE_CELL`]³ cells (x fastest), 1 where the classification can see
    /// some value of the block widened by the margin, 0 where not; three zeros follow the
    /// last block, so that a 32-bit gather at any block's byte stays inside.
    pub fine: [Vec<u8>; FINE_MARGINS.len()],
    pub fine_dims: [usize; 3],
}

impl SkipLanes {
    fn new(
        grid: &super::skip::SkipGrid<'_>,
        fine: &FineCells,
        visible: impl Fn(Span) -> bool + Sync,
    ) -> Self {
        let (blocks, dims, hi, cell_hi) = grid.lanes();
        let packet = std::array::from_fn(|level| {
            let ranges = fine.widened_ranges(level);
            let mut seen: Vec<u8> = ranges.par_iter().map(|&r| u8::from(visible(r))).collect();
            seen.extend([0; 3]);
            seen
        });
        SkipLanes {
            visible: blocks.iter().map(|&v| -i32::from(v)).collect(),
            dims: dims.map(|n| n as i32),
            hi,
            cell_hi: cell_hi.map(|n| n as i32),
            fine: packet,
            fine_dims: fine.dims(),
        }
    }
}

impl GridLanes {
    fn of<T: crate::volume::Voxel>(grid: &VoxelGrid<'_, T>) -> Self {
        GridLanes {
            hi: grid.hi,
            cell_hi: grid.cell_hi,
            rows: [1, grid.rows[1] as i32, grid.rows[2] as i32],
            inv_two_spacing: grid.inv_two_spacing,
        }
    }
}

/// The ordered MIP/MinIP walk's runs reduced eight samples at a time (trilinear u8 or u16
/// voxels, AVX2).
pub(crate) struct RunExtremum<'a> {
    pub voxels: Voxels<'a>,
    pub grid: GridLanes,
    pub avx2: Avx2,
}

impl<'a> RunExtremum<'a> {
    /// For `frame` when its settings, voxels and the CPU allow.
    pub(super) fn for_frame(frame: &Frame<'a>) -> Option<Self> {
        let v = frame.volume;
        let avx2 = Avx2::detect()?;
        let packets = frame.ray.ray_packets && frame.settings.filter == Filter::Trilinear;
        if !(packets && grid_fits(frame, 2)) {
            return None;
        }
        let geometry = v.geometry();
        let (voxels, grid) = match v.data() {
            VoxelData::U8(d) => (Voxels::U8(d), GridLanes::of(&VoxelGrid::new(d, geometry))),
            VoxelData::U16(d) => (Voxels::U16(d), GridLanes::of(&VoxelGrid::new(d, geometry))),
            _ => return None,
        };
        Some(RunExtremum { voxels, grid, avx2 })
    }

    /// The `extreme` of the samples `start + step·s`, `s ∈ first .. first + count`:
    /// bitwise the extreme of the scalar samples.
    pub(super) fn extremum(
        &self,
        start: Vec3,
        step: Vec3,
        first: u32,
        count: u32,
        extreme: Extreme,
    ) -> f32 {
        #[cfg(target_arch = "x86_64")]
        {
            avx2::run_extremum(self, start, step, first, count, extreme)
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            // No `Avx2` can be made here, so no `RunExtremum` either.
            let _ = (start, step, first, count, extreme);
            unreachable!("only built where the CPU has AVX2")
        }
    }
}

/// Shading inputs.
pub(crate) struct Shading {
    pub phong: BlinnPhong,
    /// `D^{-T}`, voxel-axis gradient to world gradient.
    pub world: Mat3,
    pub min_gradient: f32,
}

/// Precomputed shading for an orthographic frame: each voxel's quantised normal index
/// ([`crate::volume::EncodedNormals`]) and the frame's `[a, s]` per index
/// ([`crate::shade::normal::PackedShadeTable`]), so that a sample's shaded colour is
/// `rgb·a + s` of its nearest voxel.
pub(crate) struct NormalLanes<'a> {
    /// One index per voxel of the grid, and one spare.
    pub indices: &'a [u16],
    /// `[a, s]` per index (2¹⁶ entries), packed as [`crate::shade::normal::PackedShadeTable`]
    /// packs them.
    pub table: &'a [u32],
    /// What one step of `a` and of `s` is worth.
    pub scale: [f32; 2],
}

/// One frame's inputs to the kernel.
pub(crate) struct Kernel<'a> {
    pub avx2: Avx2,
    pub voxels: Voxels<'a>,
    pub grid: GridLanes,
    pub lut: LutLanes,
    pub skip: Option<SkipLanes>,
    pub shading: Option<Shading>,
    /// Shaded samples take their nearest voxel's precomputed normal instead of the
    /// gradient on the fly.
    pub normals: Option<NormalLanes<'a>>,
    /// Early ray termination: the opacity at which a lane stops (infinite: never).
    pub threshold: f32,
    /// The scalar sampler's axis gradient, for lanes at the border.
    pub border_gradient: &'a (dyn Fn(Vec3) -> Vec3 + Sync),
    /// The ray setup four pixels at a time, where the camera is orthographic.
    pub setup: Option<ParallelSetup>,
    /// A brick's frame: where its voxels begin on the whole grid (positions are taken on
    /// the whole volume's lattice, then moved by it, as the scalar path does).
    pub offset: Option<Vec3>,
}

/// Proof that this CPU has AVX2: only [`Avx2::detect`] makes one, so the kernels that are
/// handed one need no check of their own.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Avx2(());

impl Avx2 {
    /// `Some` when the CPU has AVX2.
    pub(crate) fn detect() -> Option<Avx2> {
        #[cfg(target_arch = "x86_64")]
        {
            std::arch::is_x86_feature_detected!("avx2").then_some(Avx2(()))
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            None
        }
    }
}

/// True when this CPU can run ray packets.
pub fn available() -> bool {
    Avx2::detect().is_some()
}

/// The grid conditions of every kernel here: at least `least` voxels per axis, voxel
/// indices that fit an i32 lane, and segments whose sample counts do too.
fn grid_fits(frame: &Frame<'_>, least: usize) -> bool {
    frame.volume.dims().iter().all(|&n| n >= least)
        && frame.volume.geometry().voxel_count() <= i32::MAX as usize
        && segments_fit(frame)
}

/// Renders `frame` with ray packets when its settings, its voxels and the CPU allow;
/// `None` leaves it to the scalar path.
pub(super) fn try_render(frame: &Frame<'_>) -> Option<Rendered> {
    let (s, ray) = (frame.settings, frame.ray);
    let avx2 = Avx2::detect()?;
    let least = if s.shading.is_some() { 4 } else { 2 };
    let eligible = ray.ray_packets
        && s.mode == Mode::Dvr(Classification::PostClassified)
        && s.order == Order::FrontToBack
        && ray.traversal == Traversal::Uniform
        && s.filter == Filter::Trilinear
        && !ray.adaptive_step
        && frame.context.transfer.gradient_opacity().is_none()
        && matches!(frame.volume.voxel_type(), VoxelType::U8 | VoxelType::U16)
        // (Precomputed normals in a perspective view: each sample's own light, scalar.)
        && frame.normals.is_none_or(|n| n.table().is_some())
        && grid_fits(frame, least);
    if !eligible {
        return None;
    }
    Some(match frame.volume.data() {
        VoxelData::U8(d) => render_typed(frame, d, Voxels::U8(d), avx2),
        VoxelData::U16(d) => render_typed(frame, d, Voxels::U16(d), avx2),
        _ => return None,
    })
}

/// True when no segment can hold more samples than a lane counts (i32): the longest
/// chord over the step, with room to spare.
fn segments_fit(frame: &Frame<'_>) -> bool {
    let g = frame.volume.geometry();
    let chord: f64 =
        (0..3).map(|a| ((g.dims()[a] - 1) as f64 * g.spacing()[a]).powi(2)).sum::<f64>().sqrt();
    chord / (frame.settings.step * g.min_spacing()) < (1u64 << 30) as f64
}

fn render_typed<T: crate::volume::Voxel>(
    frame: &Frame<'_>,
    data: &[T],
    voxels: Voxels<'_>,
    avx2: Avx2,
) -> Rendered {
    let grid = VoxelGrid::new(data, frame.volume.geometry());
    let sampler = Trilinear(grid);
    let border = |p: Vec3| sampler.axis_gradient(p);
    let lut = frame.lut;
    let settings = frame.settings;
    let visible = |r: Span| lut.any_visible(r.min, r.max, 0);
    let setup = ParallelSetup::new(frame.camera, &frame.space);
    let kernel = Kernel {
        normals: frame.normals.and_then(|n| {
            let table = n.table()?;
            Some(NormalLanes { indices: n.indices(), table: table.entries(), scale: table.scale() })
        }),
        avx2,
        voxels,
        grid: GridLanes::of(&grid),
        lut: LutLanes::new(lut),
        skip: frame
            .skip_grid(false, visible)
            // (The grid exists only with skipping on: the adaptive step takes the scalar path.)
            .map(|g| SkipLanes::new(&g, &frame.volume.fine_cells(), visible)),
        shading: settings.shading.map(|phong| Shading {
            phong,
            world: frame.world_gradient().0,
            min_gradient: frame.min_gradient(),
        }),
        threshold: if settings.early_ray_termination >= 1.0 {
            f32::INFINITY
        } else {
            settings.early_ray_termination
        },
        border_gradient: &border,
        setup,
        offset: frame.window.map(|w| w.offset),
    };
    frame.march_tiles(|x0, y0, x1, y1| trace_tile(frame, &kernel, [x0, y0, x1, y1]))
}

/// The pixels of one tile, row by row, and its counts.
fn trace_tile(
    frame: &Frame<'_>,
    kernel: &Kernel<'_>,
    [x0, y0, x1, y1]: [usize; 4],
) -> (Vec<Vec4>, RenderStats) {
    let background = frame.settings.background;
    let width = x1 - x0;
    let mut out = vec![Vec4::ZERO; width * (y1 - y0)];
    let mut stats = RenderStats::default();
    let mut lanes = [LaneIn::default(); LANES];
    let mut slots = [0usize; LANES];
    let mut pending = 0;
    let flush = |lanes: &mut [LaneIn; LANES],
                 slots: &[usize; LANES],
                 n: usize,
                 out: &mut [Vec4],
                 stats: &mut RenderStats| {
        let traced = trace_packet(kernel, lanes);
        for l in 0..n {
            let r = traced[l];
            let pixel = FrontToBack::from_parts(r.color, r.alpha).finish(background);
            out[slots[l]] = pixel;
            stats.add(&Traced {
                pixel,
                samples: r.samples,
                skipped: r.skipped,
                terminated: r.terminated,
            });
        }
        *lanes = [LaneIn::default(); LANES];
    };
    // Packets of 4×2 pixels: neighbouring rays, so that they tend to share blocks. (Plain
    // loops: a chain of flat_maps costs a few per cent of a frame here.)
    const COLUMNS: usize = LANES / PACKET_ROWS;
    const _: () = assert!(COLUMNS == setup::ROW);
    for ya in (y0..y1).step_by(PACKET_ROWS) {
        for xa in (x0..x1).step_by(COLUMNS) {
            for y in ya..(ya + PACKET_ROWS).min(y1) {
                let xs = xa..(xa + COLUMNS).min(x1);
                // (Pixels the view certainly misses skip the ray setup.)
                let row = kernel.setup.as_ref().map(|setup| {
                    // (Pixels the view certainly misses skip the ray setup.)
                    let segments = if xs.clone().all(|x| frame.misses(x, y)) {
                        RowSegments::MISSED
                    } else {
                        let jitter = std::array::from_fn(|i| frame.jitter_at(xa + i, y));
                        setup.segments(kernel.avx2, xa, y, jitter)
                    };
                    (setup, segments)
                });
                for x in xs {
                    let outside = frame.window.is_some_and(|w| !w.covers(x, y));
                    if outside || !frame.lattice.selects(x, y) {
                        continue;
                    }
                    let slot = (y - y0) * width + (x - x0);
                    let traced = match &row {
                        Some((setup, segments)) => setup_lane(setup, segments, x - xa),
                        None => scalar_lane(frame, x, y),
                    };
                    let traced = match frame.window {
                        Some(w) => traced.and_then(|lane| windowed(w, lane)),
                        None => traced,
                    };
                    match traced {
                        None => {
                            let pixel = FrontToBack::new(kernel.threshold).finish(background);
                            out[slot] = pixel;
                            stats.add(&Traced { pixel, ..Traced::default() });
                        }
                        Some(lane) => {
                            lanes[pending] = lane;
                            slots[pending] = slot;
                            pending += 1;
                            if pending == LANES {
                                flush(&mut lanes, &slots, pending, &mut out, &mut stats);
                                pending = 0;
                            }
                        }
                    }
                }
            }
        }
    }
    if pending > 0 {
        flush(&mut lanes, &slots, pending, &mut out, &mut stats);
    }
    (out, stats)
}

/// Lane `i` of a row set up four pixels at a time; `None` where its ray misses.
fn setup_lane(setup: &ParallelSetup, row: &RowSegments, i: usize) -> Option<LaneIn> {
    (row.kept >> i & 1 == 1).then(|| LaneIn {
        start: Vec3::new(row.start[0][i], row.start[1][i], row.start[2][i]),
        step: setup.segment_step,
        count: row.count[i],
        first: 0,
        light: setup.light,
    })
}

/// A brick's share of a lane's samples ([`super::bricks::Window::restrict`]); `None` where
/// it owns none.
fn windowed(window: &super::bricks::Window<'_>, lane: LaneIn) -> Option<LaneIn> {
    let segment = Segment { start: lane.start, step: lane.step, count: lane.count };
    let samples = window.restrict(&segment)?;
    Some(LaneIn { count: samples.count, first: samples.first, ..lane })
}

/// The lane of pixel (x, y) from the scalar setup; `None` where its ray misses.
fn scalar_lane(frame: &Frame<'_>, x: usize, y: usize) -> Option<LaneIn> {
    if frame.misses(x, y) {
        return None;
    }
    let ray = frame.camera.ray(x, y);
    let segment = frame.space.clip_offset(&ray, frame.jitter_at(x, y))?;
    Some(LaneIn {
        start: segment.start,
        step: segment.step,
        count: segment.count,
        first: 0,
        light: -ray.dir.as_vec3(),
    })
}

#[cfg(target_arch = "x86_64")]
fn trace_packet(kernel: &Kernel<'_>, lanes: &[LaneIn; LANES]) -> [LaneOut; LANES] {
    avx2::trace(kernel, lanes)
}

#[cfg(not(target_arch = "x86_64"))]
fn trace_packet(_: &Kernel<'_>, _: &[LaneIn; LANES]) -> [LaneOut; LANES] {
    unreachable!("ray packets are only chosen where the CPU has them")
}
