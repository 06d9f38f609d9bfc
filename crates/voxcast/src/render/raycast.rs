//! Ray casting with uniform steps, over image tiles in parallel.
//!
//! Each ray is clipped to the bounds (first voxel centre to last; or the crop box) and the
//! clip planes at `t0 … t1`; its samples lie at `t0 + i·Δs`, `i = 0 … n − 1`,
//! `n = ⌊(t1 − t0)/Δs⌋ + 1` (docs/conventions.md, "Sampling"), with Δs the step in voxels
//! times the smallest spacing. Back to front visits the same samples in reverse. Pixels depend
//! only on their own ray, so any thread count gives the same image.

use glam::{DMat3, DVec3, Vec3, Vec4};
use rayon::prelude::*;
use std::marker::PhantomData;
use std::sync::atomic::{AtomicBool, Ordering};

use super::bricks::Window;
use super::clip::{Clip, Plane};
use super::context::{FrameContext, FrameTables};
use super::integrate::{
    show_value, Classify, Classify2d, Emission, FirstHit, Integrator, PostClassify, PreIntegrate,
    Projection, RayContext, StartCompositor, WorldGradient,
};
use super::normals::PrecomputedShading;
use super::skip::{SkipGrid, Superblocks};
use super::Traversal;
use super::{Classification, Mode, Order, RayCasting, RenderError, RenderSettings, RenderStats};
use crate::camera::{Camera, Ray};
use crate::classify::lut::TransferLut;
use crate::composite::{
    BackToFront, Extreme, FrontToBack, LocalMaximum, LocalMaximumPart, Maximum, Mean, Minimum,
    Reducer,
};
use crate::image::Image;
use crate::sample::{Filter, Nearest, Sampler, Trilinear, VoxelGrid};
use crate::volume::{Geometry, Macrocells, Span, Volume, Voxel, MACROCELL};
use crate::with_voxels;
use std::sync::Arc;

/// Tile side in pixels: the unit of parallel work.
const TILE: usize = 16;

/// Renders the frame by ray casting (settings checked by the caller).
pub(super) fn render_frame(frame: &FrameContext<'_>) -> Result<(Image, RenderStats), RenderError> {
    let (pixels, stats) = render_lattice(frame, Lattice::ALL)?;
    let camera = frame.camera;
    Ok((Image::from_associated(camera.width(), camera.height(), pixels), stats))
}

/// The pixels of a progressive-refinement level: those on a lattice of `spacing` pixels and
/// not on the `coarser` lattice already rendered.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Lattice {
    pub spacing: usize,
    pub coarser: Option<usize>,
}

impl Lattice {
    /// Every pixel.
    pub const ALL: Lattice = Lattice { spacing: 1, coarser: None };

    #[inline]
    pub(super) fn selects(self, x: usize, y: usize) -> bool {
        let on = |s: usize| x.is_multiple_of(s) && y.is_multiple_of(s);
        on(self.spacing) && !self.coarser.is_some_and(on)
    }
}

/// Renders the pixels `lattice` selects (the others are left zero): associated RGBA.
pub(super) fn render_lattice(context: &FrameContext<'_>, lattice: Lattice) -> Rendered {
    let tables = context.tables(context.step);
    let part =
        Part { volume: context.volume, grid: context.geometry(), window: None, partial: false };
    render_part(context, context.settings, &tables, part, lattice)
}

/// One brick's partial image: the samples of the whole volume's rays that `window`'s brick
/// owns, taken from `brick` (its voxels with their ghosts), each pixel as the mode's partial
/// ([`super::bricks`]); without a window, `brick` is the whole volume (the one brick of its
/// grid) and every sample is taken as the whole-volume frame takes it. `context` gives the
/// whole volume's tables, value range and gradient threshold, `window` its grid; `settings`
/// are the frame's with a transparent background.
pub(super) fn render_window(
    context: &FrameContext<'_>,
    settings: &RenderSettings,
    tables: &FrameTables,
    brick: &Volume,
    window: Option<&Window<'_>>,
) -> Rendered {
    let grid = window.map_or(brick.geometry(), |w| w.grid);
    let part = Part { volume: brick, grid, window, partial: true };
    render_part(context, settings, tables, part, Lattice::ALL)
}

/// What a frame samples: the voxels held, the grid whose lattice the rays take, a brick's
/// window on it, and whether pixels are partials.
struct Part<'a> {
    volume: &'a Volume,
    grid: &'a Geometry,
    window: Option<&'a Window<'a>>,
    partial: bool,
}

/// Renders `part` with the packet kernel where it applies, else the scalar marcher.
fn render_part(
    context: &FrameContext<'_>,
    settings: &RenderSettings,
    tables: &FrameTables,
    part: Part<'_>,
    lattice: Lattice,
) -> Rendered {
    let ray = settings.strategy.ray_casting().unwrap_or_default();
    let space = RaySpace::new(part.grid, context.step, &settings.clip);
    let hits = hit_box(context.camera, &space);
    let volume = part.volume;
    let whole = part.window.is_none() && !part.partial;
    let normals = PrecomputedShading::for_frame(context, settings, &ray, volume, whole);
    let frame = Frame {
        context,
        camera: context.camera,
        space,
        hits,
        settings,
        ray,
        volume,
        tables,
        lut: &tables.lut,
        cancel: context.cancel,
        macrocells: (ray.empty_space_skipping || ray.adaptive_step).then(|| volume.macrocells()),
        lattice,
        window: part.window,
        partial: part.partial,
        normals: normals.as_ref(),
    };
    if let Some(rendered) = super::packet::try_render(&frame) {
        return rendered;
    }
    with_voxels!(volume.data(), v => frame.with_filter(VoxelGrid::new(v, volume.geometry())))
}

/// Orthographic views: the box of pixel coordinates outside which every ray misses the
/// kept box — the box of its corners' pixels, two pixels wider on every side.
fn hit_box(camera: &Camera, space: &RaySpace) -> Option<[f64; 4]> {
    camera
        .parallel_footprint(&space.kept_corners())
        .map(|[x0, y0, x1, y1]| [x0 - 2.0, y0 - 2.0, x1 + 2.0, y1 + 2.0])
}

/// One frame's fixed inputs, while the generic parts are chosen.
pub(super) struct Frame<'a> {
    pub context: &'a FrameContext<'a>,
    pub camera: &'a Camera,
    pub space: RaySpace,
    /// Orthographic views: the box of pixel coordinates outside which rays miss the kept box.
    hits: Option<[f64; 4]>,
    pub settings: &'a RenderSettings,
    /// Ray casting's options.
    pub ray: RayCasting,
    pub volume: &'a Volume,
    /// The tables baked for the step.
    pub tables: &'a FrameTables,
    pub lut: &'a TransferLut,
    pub cancel: Option<&'a AtomicBool>,
    /// The volume's macrocells when empty-space skipping is on.
    pub macrocells: Option<Arc<Macrocells>>,
    /// The pixels to render (progressive refinement); [`Lattice::ALL`] otherwise.
    pub lattice: Lattice,
    /// A brick's window on the whole volume's sample lattice: `None` for the whole volume.
    pub window: Option<&'a Window<'a>>,
    /// Pixels as partial images ([`super::bricks`]): projections keep their reducer's
    /// state rather than its value through the TF.
    pub partial: bool,
    /// Shaded DVR with precomputed normals ([`super::normals`]); `None` on the fly.
    pub(crate) normals: Option<&'a PrecomputedShading>,
}

/// Associated RGBA pixels (row 0 at the top) and the frame's counts.
pub(super) type Rendered = Result<(Vec<Vec4>, RenderStats), RenderError>;

/// What tracing one ray gives.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Traced {
    /// Associated RGBA.
    pub pixel: Vec4,
    /// Samples taken.
    pub samples: u64,
    /// Sample positions leapt over.
    pub skipped: u64,
    /// True when early ray termination stopped the ray.
    pub terminated: bool,
}

impl Frame<'_> {
    fn with_filter<T: Voxel>(&self, grid: VoxelGrid<'_, T>) -> Rendered {
        match self.settings.filter {
            Filter::Nearest => self.with_mode(&Nearest(grid)),
            Filter::Trilinear => self.with_mode(&Trilinear(grid)),
        }
    }

    fn geometry(&self) -> &Geometry {
        self.volume.geometry()
    }

    pub(super) fn world_gradient(&self) -> WorldGradient {
        self.context.world_gradient
    }

    /// Gradients shorter than this count as vanished.
    pub(super) fn min_gradient(&self) -> f32 {
        self.context.min_gradient
    }

    fn with_mode<S: Sampler>(&self, sampler: &S) -> Rendered {
        let s = self.settings;
        match &s.mode {
            Mode::Dvr(classification) => self.with_classification(sampler, classification),
            Mode::Mip => self.project::<S, Maximum>(sampler),
            Mode::Minip => self.project::<S, Minimum>(sampler),
            Mode::Average => self.project::<S, Mean>(sampler),
            Mode::Lmip { .. } if self.partial => self.project::<S, LocalMaximumPart>(sampler),
            Mode::Lmip { .. } => self.project::<S, LocalMaximum>(sampler),
            Mode::Iso(surfaces) => {
                let mut surfaces = surfaces.clone();
                surfaces.sort_by(|a, b| a.value.total_cmp(&b.value));
                let hit = FirstHit {
                    surfaces: &surfaces,
                    shading: s.shading.unwrap_or_default(),
                    world_gradient: self.world_gradient(),
                    min_gradient: self.min_gradient(),
                    early_ray_termination: s.early_ray_termination,
                    background: s.background,
                };
                let skip = self.pair_skip_grid(|r| {
                    surfaces.iter().any(|s| r.min <= s.value && s.value <= r.max)
                });
                self.run(sampler, &hit, false, skip.as_ref())
            }
            Mode::Slice(plane) => self.march(|ray, _| Traced {
                pixel: self.slice(sampler, plane, &ray),
                samples: 1,
                ..Traced::default()
            }),
        }
    }

    fn project<S: Sampler, R: Reducer>(&self, sampler: &S) -> Rendered {
        let p = Projection::<R> {
            lut: self.lut,
            background: self.settings.background,
            threshold: self.settings.mode.lmip_threshold(),
            partial: self.partial,
            reducer: PhantomData,
        };
        // The reducers that can skip judge blocks by their range alone.
        let skips = matches!(self.settings.mode, Mode::Mip | Mode::Minip);
        let skip = if skips { self.skip_grid(false, |_| true) } else { None };
        if let (Some(extreme), Traversal::Uniform, Some(grid)) =
            (R::EXTREME, self.ray.traversal, skip.as_ref())
        {
            // The eight-lane runs take the whole volume's positions only.
            let lanes = self
                .window
                .is_none()
                .then(|| super::packet::RunExtremum::for_frame(self))
                .flatten();
            let superblocks = grid.superblocks();
            let ordered =
                Ordered { grid, superblocks: &superblocks, lanes: lanes.as_ref(), extreme };
            return self.march_with(|runs, ray, jitter| {
                self.trace_ordered(sampler, &p, ray, jitter, &ordered, runs)
            });
        }
        self.run(sampler, &p, false, skip.as_ref())
    }

    /// One ray of an order-free reduction (MIP, MinIP): the ray's samples grouped by
    /// superblock, the groups visited most promising first ([`Reducer::priority`]), and
    /// within each the samples grouped by block as [`Frame::trace_skipping`] groups them,
    /// visited in the same way; every group that can no longer change the result is
    /// skipped. The samples taken are a subset of the uniform ones at the same positions,
    /// and those left out cannot change the value: the pixel is the same.
    fn trace_ordered<S: Sampler, R: Reducer>(
        &self,
        sampler: &S,
        integrator: &Projection<'_, R>,
        ray: Ray,
        jitter: f64,
        ordered: &Ordered<'_>,
        scratch: &mut OrderedRuns,
    ) -> Traced {
        let (step, segment) = self.samples(&ray, jitter);
        let mut state = integrator.begin(RayContext { light: -ray.dir.as_vec3(), step });
        let Some(segment) = segment else {
            return Traced { pixel: integrator.finish(state), ..Traced::default() };
        };
        let at = |s: u32| segment.at(s);
        let inverse = segment.step.abs().recip();
        // The runs of samples `from .. to` that certainly stay in one block of a grid:
        // (key, first, length, range).
        let list =
            |runs: &mut Vec<Run>, from: u32, to: u32, block: &dyn Fn(Vec3) -> (Span, u32)| {
                let mut s = from;
                while s < to {
                    let (range, inside) = block(at(s));
                    let run = inside.min(to - 1 - s) + 1;
                    runs.push((R::priority(range), s, run, range));
                    s += run;
                }
            };
        let coarse = |p: Vec3| {
            let (range, c) = ordered.superblocks.range(p);
            (range, ordered.superblocks.samples_inside_fast(p, segment.step, inverse, c))
        };
        let fine = |p: Vec3| {
            let (range, c) = ordered.grid.range(p);
            (range, ordered.grid.samples_inside_fast(p, segment.step, inverse, c))
        };
        let mut traced = Traced::default();
        // Drops the runs that can no longer change the result and takes the best of the rest.
        let best = |runs: &mut Vec<Run>, state: &R, traced: &mut Traced| {
            let mut best: Option<usize> = None;
            let mut i = 0;
            while i < runs.len() {
                if state.can_skip(runs[i].3) {
                    traced.skipped += u64::from(runs[i].2);
                    runs.swap_remove(i);
                    continue;
                }
                if best.is_none_or(|b| runs[i].0 < runs[b].0) {
                    best = Some(i);
                }
                i += 1;
            }
            best.map(|b| runs.swap_remove(b))
        };
        let OrderedRuns { groups, runs } = scratch;
        groups.clear();
        list(groups, 0, segment.count, &coarse);
        while let Some((_, from, length, _)) = best(groups, &state, &mut traced) {
            runs.clear();
            list(runs, from, from + length, &fine);
            while let Some((_, first, length, _)) = best(runs, &state, &mut traced) {
                traced.samples += u64::from(length);
                // Order-free reducers never stop a ray early.
                if let Some(lanes) = ordered.lanes {
                    let run =
                        lanes.extremum(segment.start, segment.step, first, length, ordered.extreme);
                    let _ = state.add(run);
                } else {
                    for s in first..first + length {
                        let _ = integrator.sample(&mut state, sampler, at(s));
                    }
                }
            }
        }
        traced.pixel = integrator.finish(state);
        traced
    }

    /// The frame's skip grid when empty-space skipping or the adaptive step is on, blocks
    /// visible where `visible(range)` (all of them when skipping is off).
    pub(super) fn skip_grid(
        &self,
        dilated: bool,
        visible: impl Fn(Span) -> bool,
    ) -> Option<SkipGrid<'_>> {
        let cells = self.macrocells.as_deref()?;
        let dims = self.volume.dims();
        Some(if self.ray.empty_space_skipping {
            SkipGrid::new(cells, dims, dilated, visible)
        } else {
            SkipGrid::new(cells, dims, dilated, |_| true)
        })
    }

    /// Adds the adaptive step's strides to a DVR skip grid when the settings ask for it.
    fn adaptive<'g>(
        &self,
        grid: Option<SkipGrid<'g>>,
        max_opacity: impl Fn(Span) -> f32,
    ) -> Option<SkipGrid<'g>> {
        match grid {
            Some(g) if self.ray.adaptive_step => Some(g.with_strides(max_opacity)),
            other => other,
        }
    }

    /// [`Frame::skip_grid`] for integrators of sample pairs: dilated ranges, and none when a
    /// step is longer than a block.
    fn pair_skip_grid(&self, visible: impl Fn(Span) -> bool) -> Option<SkipGrid<'_>> {
        if self.settings.step > MACROCELL as f64 {
            return None;
        }
        self.skip_grid(true, visible)
    }

    fn with_classification<S: Sampler>(
        &self,
        sampler: &S,
        classification: &Classification,
    ) -> Rendered {
        let lut = self.lut;
        match (classification, &self.tables.preintegrated, &self.tables.tf2d) {
            (Classification::PreIntegrated, Some(table), _) => {
                // The slab table sees the TF between entries: widen the test by one entry.
                let skip = self.pair_skip_grid(|r| lut.any_visible(r.min, r.max, 1));
                self.with_order(sampler, PreIntegrate(table), skip)
            }
            (Classification::TwoD(_), _, Some(table)) => {
                let skip = self.skip_grid(false, |r| table.any_visible(r.min, r.max, 0));
                let skip = self.adaptive(skip, |r| table.max_opacity(r.min, r.max));
                self.with_order(sampler, Classify2d(table), skip)
            }
            _ => {
                let skip = self.skip_grid(false, |r| lut.any_visible(r.min, r.max, 0));
                let skip = self.adaptive(skip, |r| lut.max_opacity(r.min, r.max));
                self.with_order(sampler, PostClassify(self.lut), skip)
            }
        }
    }

    fn with_order<S: Sampler, K: Classify>(
        &self,
        sampler: &S,
        classify: K,
        skip: Option<SkipGrid<'_>>,
    ) -> Rendered {
        match self.settings.order {
            Order::FrontToBack => {
                let e = self.emission::<FrontToBack, K>(classify);
                self.run(sampler, &e, false, skip.as_ref())
            }
            Order::BackToFront => {
                let e = self.emission::<BackToFront, K>(classify);
                self.run(sampler, &e, true, skip.as_ref())
            }
        }
    }

    fn emission<C: StartCompositor, K: Classify>(&self, classify: K) -> Emission<'_, C, K> {
        Emission {
            classify,
            shading: self.settings.shading,
            normals: self.normals,
            gradient_opacity: self.context.transfer.gradient_opacity(),
            world_gradient: self.world_gradient(),
            min_gradient: self.min_gradient(),
            early_ray_termination: self.settings.early_ray_termination,
            background: self.settings.background,
            compositor: PhantomData,
        }
    }

    /// Renders every ray with the settings' traversal; `reverse` visits samples farthest
    /// first.
    fn run<S: Sampler, I: Integrator>(
        &self,
        sampler: &S,
        integrator: &I,
        reverse: bool,
        skip: Option<&SkipGrid<'_>>,
    ) -> Rendered {
        match self.ray.traversal {
            Traversal::Uniform => self.march(|ray, jitter| {
                self.trace_skipping(sampler, integrator, ray, jitter, reverse, skip)
            }),
            Traversal::Dda => {
                self.march(|ray, jitter| self.trace_dda(sampler, integrator, ray, jitter, reverse))
            }
            Traversal::Template(connectivity) => {
                self.march_template(sampler, integrator, connectivity, reverse)
            }
        }
    }

    /// Traces every pixel's ray with `trace` (given the ray and its jitter fraction), tile by
    /// tile in parallel.
    pub(super) fn march(&self, trace: impl Fn(Ray, f64) -> Traced + Sync) -> Rendered {
        self.march_with(|_: &mut (), ray, jitter| trace(ray, jitter))
    }

    /// [`Frame::march`] with scratch space of type `W` made once per tile and lent to each
    /// ray of it (no allocation per ray).
    fn march_with<W: Default>(
        &self,
        trace: impl Fn(&mut W, Ray, f64) -> Traced + Sync,
    ) -> Rendered {
        self.march_tiles(|x0, y0, x1, y1| {
            let mut out = Vec::with_capacity((x1 - x0) * (y1 - y0));
            let mut stats = RenderStats::default();
            let mut scratch = W::default();
            for y in y0..y1 {
                for x in x0..x1 {
                    let outside = self.window.is_some_and(|w| !w.covers(x, y));
                    if outside || !self.lattice.selects(x, y) {
                        out.push(Vec4::ZERO);
                        continue;
                    }
                    let traced = trace(&mut scratch, self.camera.ray(x, y), self.jitter_at(x, y));
                    stats.add(&traced);
                    out.push(traced.pixel);
                }
            }
            (out, stats)
        })
    }

    /// True when the ray of pixel (x, y) certainly misses the kept box: orthographic views,
    /// two pixels or more outside the box of its corners' pixels (ray packets skip their
    /// ray setup).
    pub(super) fn misses(&self, x: usize, y: usize) -> bool {
        let (x, y) = (x as f64, y as f64);
        self.hits.is_some_and(|[a, b, c, d]| x < a || x > c || y < b || y > d)
    }

    /// The jitter fraction of pixel (x, y): zero unless jitter is on.
    pub(super) fn jitter_at(&self, x: usize, y: usize) -> f64 {
        if self.settings.jitter {
            jitter_fraction(x, y)
        } else {
            0.0
        }
    }

    /// Renders tile by tile in parallel: `tile(x0, y0, x1, y1)` gives the pixels of
    /// `x0..x1 × y0..y1` row by row (zero where the lattice does not select them) and their
    /// counts; the tiles are assembled in a fixed order.
    pub(super) fn march_tiles(
        &self,
        tile: impl Fn(usize, usize, usize, usize) -> (Vec<Vec4>, RenderStats) + Sync,
    ) -> Rendered {
        let (width, height) = (self.camera.width(), self.camera.height());
        let tiles_x = width.div_ceil(TILE);
        let tiles = tiles_x * height.div_ceil(TILE);
        let rendered: Vec<Option<(Vec<Vec4>, RenderStats)>> = (0..tiles)
            .into_par_iter()
            .map(|t| {
                if self.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                    return None;
                }
                let (x0, y0) = ((t % tiles_x) * TILE, (t / tiles_x) * TILE);
                let (x1, y1) = ((x0 + TILE).min(width), (y0 + TILE).min(height));
                Some(tile(x0, y0, x1, y1))
            })
            .collect();
        // Assemble the tiles in a fixed order.
        let mut pixels = vec![Vec4::ZERO; width * height];
        let mut stats = RenderStats::default();
        for (t, tile) in rendered.into_iter().enumerate() {
            let (tile, n) = tile.ok_or(RenderError::Cancelled)?;
            stats.merge(&n);
            let (x0, y0) = ((t % tiles_x) * TILE, (t / tiles_x) * TILE);
            let w = (x0 + TILE).min(width) - x0;
            for (row, chunk) in tile.chunks(w).enumerate() {
                let start = (y0 + row) * width + x0;
                pixels[start..start + w].copy_from_slice(chunk);
            }
        }
        Ok((pixels, stats))
    }

    /// One ray: clip, sample in order, finish, leaping over the blocks of `skip` that the integrator finds it can
    /// skip. The samples taken are a subset of the unskipped ones, at the same positions.
    #[inline]
    fn trace_skipping<S: Sampler, I: Integrator>(
        &self,
        sampler: &S,
        integrator: &I,
        ray: Ray,
        jitter: f64,
        reverse: bool,
        skip: Option<&SkipGrid<'_>>,
    ) -> Traced {
        let (step, segment) = self.samples(&ray, jitter);
        let mut state = integrator.begin(RayContext { light: -ray.dir.as_vec3(), step });
        let Some(segment) = segment else {
            return Traced { pixel: integrator.finish(state), ..Traced::default() };
        };
        let mut traced = Traced::default();
        let count = segment.count;
        let direction = if reverse { -segment.step } else { segment.step };
        let at = |s: u32| segment.at(if reverse { count - 1 - s } else { s });
        let Some(grid) = skip else {
            for s in 0..count {
                traced.samples += 1;
                if integrator.sample(&mut state, sampler, at(s)).is_break() {
                    traced.terminated = true;
                    break;
                }
            }
            traced.pixel = integrator.finish(state);
            return traced;
        };
        // Block by block: the decision is taken where the ray enters a block, for the run of
        // samples that certainly stay in it.
        let mut s = 0;
        'ray: while s < count {
            let p = at(s);
            let (block, c) = grid.block(p);
            let run = grid.samples_inside(p, direction, c).min(count - 1 - s) + 1;
            if integrator.skippable(&state, block) {
                traced.skipped += u64::from(run);
                s += run;
                if s < count {
                    traced.samples += integrator.after_skip(&mut state, sampler, at(s - 1));
                }
                continue;
            }
            let end = s + run;
            // Adaptive step: one sample for up to `stride` steps inside the block.
            let stride = block.stride;
            if stride == 1 {
                // Every sample: the common case, kept tight.
                traced.samples += u64::from(end - s);
                while s < end {
                    if integrator.sample(&mut state, sampler, at(s)).is_break() {
                        traced.terminated = true;
                        // The samples not taken after the break.
                        traced.samples -= u64::from(end - s - 1);
                        break 'ray;
                    }
                    s += 1;
                }
                continue;
            }
            while s < end {
                let w = stride.min(end - s);
                traced.samples += 1;
                traced.skipped += u64::from(w - 1);
                let flow = if stride > 1 {
                    integrator.sample_weighted(&mut state, sampler, at(s), w as f32)
                } else {
                    integrator.sample(&mut state, sampler, at(s))
                };
                if flow.is_break() {
                    traced.terminated = true;
                    break 'ray;
                }
                s += w;
            }
        }
        traced.pixel = integrator.finish(state);
        traced
    }

    /// The ray's step (voxel space; zero where it misses) and the samples this frame takes of
    /// it: the whole clipped segment, or a brick's share of it.
    #[inline]
    fn samples(&self, ray: &Ray, jitter: f64) -> (Vec3, Option<Samples>) {
        let segment = self.space.clip_offset(ray, jitter);
        let step = segment.map_or(Vec3::ZERO, |s| s.step);
        let samples = match (self.window, segment) {
            (_, None) => None,
            (None, Some(s)) => Some(Samples::whole(&s)),
            (Some(w), Some(s)) => w.restrict(&s),
        };
        (step, samples)
    }

    /// Slice mode: the value where the ray meets the plane, inside the kept part of the
    /// volume, through the TF over the background.
    fn slice<S: Sampler>(&self, sampler: &S, plane: &Plane, ray: &Ray) -> Vec4 {
        let background = self.settings.background;
        let (n, d) = plane.in_voxel_space(self.geometry());
        let (o, dir) = self.space.to_voxel(ray);
        let hit = self.space.interval(o, dir).and_then(|(t0, t1)| {
            let facing = n.dot(dir);
            let t = (d - n.dot(o)) / facing;
            let tolerance = 1e-9 * (1.0 + t.abs());
            (facing.abs() > 1e-12 && t >= t0 - tolerance && t <= t1 + tolerance).then_some(t)
        });
        let value = hit.map(|t| sampler.value((o + t * dir).as_vec3()));
        show_value(self.lut, value, background)
    }
}

/// A run of samples that certainly stays in one block: (priority key, first sample,
/// length, the block's value range).
type Run = (f32, u32, u32, Span);

/// The ordered walk's lists of runs, kept per tile and reused ray after ray.
#[derive(Default)]
struct OrderedRuns {
    /// Runs over superblocks.
    groups: Vec<Run>,
    /// Runs over the macrocells of one superblock.
    runs: Vec<Run>,
}

/// What the ordered walk of MIP and MinIP needs besides the ray.
struct Ordered<'a> {
    grid: &'a SkipGrid<'a>,
    superblocks: &'a Superblocks<'a>,
    /// Runs reduced eight samples at a time, where the CPU and the voxels allow.
    lanes: Option<&'a super::packet::RunExtremum<'a>>,
    extreme: Extreme,
}

/// A per-pixel fraction in [0, 1) from a hash of the pixel (SplitMix64), so jittered images
/// do not depend on the thread count. Public so that other renderers (the GPU's) jitter
/// the same lattice bit for bit.
pub fn jitter_fraction(x: usize, y: usize) -> f64 {
    let mut z = ((x as u64) << 32 ^ y as u64).wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// The part of a ray inside the kept volume, in voxel space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// First sample (voxel space).
    pub start: Vec3,
    /// Offset between samples (voxel space).
    pub step: Vec3,
    /// Number of samples.
    pub count: u32,
}

/// The samples a frame takes of one ray: indices `first .. first + count` of its clipped
/// segment's lattice, at `start + step·i` (the whole volume's voxel space, computed as
/// there) less `offset` (where the voxels held begin: zero for the whole volume).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Samples {
    pub start: Vec3,
    pub step: Vec3,
    pub first: u32,
    pub count: u32,
    pub offset: Vec3,
}

impl Samples {
    /// Every sample of the segment.
    pub fn whole(segment: &Segment) -> Self {
        Samples {
            start: segment.start,
            step: segment.step,
            first: 0,
            count: segment.count,
            offset: Vec3::ZERO,
        }
    }

    /// Sample `s` (of `0 .. count`) in the voxels held. The subtraction is exact (an integer
    /// offset below the position), so a brick samples exactly where the whole volume does.
    #[inline(always)]
    pub fn at(&self, s: u32) -> Vec3 {
        (self.start + self.step * (self.first + s) as f32) - self.offset
    }
}

/// Maps world rays into voxel space and clips them to the kept part of the volume.
#[derive(Debug, Clone)]
pub struct RaySpace {
    pub(super) voxel_from_world: DMat3,
    pub(super) origin: DVec3,
    pub(super) lo: DVec3,
    pub(super) hi: DVec3,
    /// Clip planes in voxel space: keep `n·v ≥ d`.
    pub(super) planes: Vec<(DVec3, f64)>,
    pub(super) step: f64,
}

impl RaySpace {
    /// For `geometry`, sampling every `step` world units, inside `clip`.
    pub fn new(geometry: &Geometry, step: f64, clip: &Clip) -> Self {
        let dims = geometry.dims();
        let (lo, hi) = match &clip.crop {
            Some(c) => (DVec3::from(c.lo), DVec3::from(c.hi)),
            None => (
                DVec3::ZERO,
                DVec3::new((dims[0] - 1) as f64, (dims[1] - 1) as f64, (dims[2] - 1) as f64),
            ),
        };
        RaySpace {
            voxel_from_world: geometry.voxel_from_world_linear(),
            origin: DVec3::from(geometry.origin()),
            lo,
            hi,
            planes: clip.planes.iter().map(|p| p.in_voxel_space(geometry)).collect(),
            step,
        }
    }

    /// The corners of the kept box (the crop box, or the whole grid) in world space; clip
    /// planes only cut it further.
    pub fn kept_corners(&self) -> [DVec3; 8] {
        let world_from_voxel = self.voxel_from_world.inverse();
        std::array::from_fn(|c| {
            let pick = |a: usize| if c >> a & 1 == 0 { self.lo[a] } else { self.hi[a] };
            world_from_voxel * DVec3::new(pick(0), pick(1), pick(2)) + self.origin
        })
    }

    /// The ray's origin and direction in voxel space (t stays world distance).
    pub fn to_voxel(&self, ray: &Ray) -> (DVec3, DVec3) {
        (self.voxel_from_world * (ray.origin - self.origin), self.voxel_from_world * ray.dir)
    }

    /// The parameter interval `[t0, t1]` (t ≥ 0) of `o + t·d` inside the kept part.
    pub fn interval(&self, o: DVec3, d: DVec3) -> Option<(f64, f64)> {
        let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
        for a in 0..3 {
            if d[a].abs() < 1e-12 {
                // Parallel to this slab: inside it or not at all.
                if o[a] < self.lo[a] - 1e-9 || o[a] > self.hi[a] + 1e-9 {
                    return None;
                }
            } else {
                let (ta, tb) = ((self.lo[a] - o[a]) / d[a], (self.hi[a] - o[a]) / d[a]);
                t0 = t0.max(ta.min(tb));
                t1 = t1.min(ta.max(tb));
            }
        }
        for (n, dist) in &self.planes {
            let (facing, inside) = (n.dot(d), n.dot(o) - dist);
            if facing.abs() < 1e-12 {
                if inside < 0.0 {
                    return None;
                }
            } else if facing > 0.0 {
                t0 = t0.max(-inside / facing);
            } else {
                t1 = t1.min(-inside / facing);
            }
        }
        (t1 >= t0 && t1.is_finite()).then_some((t0, t1))
    }

    /// The samples of `ray` (for t ≥ 0) inside the kept part, or `None` when it misses it.
    pub fn clip(&self, ray: &Ray) -> Option<Segment> {
        self.clip_offset(ray, 0.0)
    }

    /// [`RaySpace::clip`] with the first sample moved `offset` steps (in [0, 1)) into the
    /// volume: jitter.
    pub fn clip_offset(&self, ray: &Ray, offset: f64) -> Option<Segment> {
        let (o, d) = self.to_voxel(ray);
        let (t0, t1) = self.interval(o, d)?;
        let t0 = t0 + offset * self.step;
        if t0 > t1 {
            return None;
        }
        // The small tolerance keeps a sample that lands on the exit face by rounding.
        let count = ((t1 - t0) / self.step + 1e-6).floor() + 1.0;
        Some(Segment {
            start: (o + t0 * d).as_vec3(),
            step: (d * self.step).as_vec3(),
            count: count.min(u32::MAX as f64) as u32,
        })
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::camera::Orbit;
    use crate::render::CropBox;

    /// Grids to set rays up on: plain, rotated with unequal spacing, and that one cropped.
    pub(crate) fn setup_grids() -> [(Geometry, Clip); 3] {
        let rotated = Geometry::with_spacing([23, 17, 9], [1.0, 0.5, 2.0])
            .unwrap()
            .with_direction([[0.6, -0.8, 0.0], [0.64, 0.48, 0.6], [-0.48, -0.36, 0.8]])
            .unwrap();
        let crop = Clip {
            crop: Some(CropBox { lo: [3.0, 2.5, 1.0], hi: [12.0, 16.0, 6.5] }),
            planes: vec![],
        };
        [
            (Geometry::new([40, 30, 20]).unwrap(), Clip::default()),
            (rotated.clone(), Clip::default()),
            (rotated, crop),
        ]
    }

    #[test]
    fn rays_outside_the_hit_box_miss_the_kept_box() {
        for (geometry, clip) in setup_grids() {
            let space = RaySpace::new(&geometry, 0.5, &clip);
            for azimuth in [0.0, 30.0, 137.0, 250.0] {
                let orbit = Orbit { azimuth, elevation: 20.0, ..Orbit::default() };
                let camera = Camera::orbit(&geometry, &orbit, 96, 80).unwrap();
                let hits = hit_box(&camera, &space).expect("orthographic");
                let (mut outside, mut hit) = (0, 0);
                for y in 0..80 {
                    for x in 0..96 {
                        let (fx, fy) = (x as f64, y as f64);
                        let clipped = space.clip(&camera.ray(x, y));
                        hit += usize::from(clipped.is_some());
                        if fx < hits[0] || fx > hits[2] || fy < hits[1] || fy > hits[3] {
                            outside += 1;
                            assert!(clipped.is_none(), "pixel ({x}, {y}) hits, azimuth {azimuth}");
                        }
                    }
                }
                assert!(outside > 0 && hit > 0, "azimuth {azimuth}: {outside} outside, {hit} hit");
            }
            let orbit =
                Orbit { projection: crate::camera::Projection::Perspective, ..Orbit::default() };
            assert!(hit_box(&Camera::orbit(&geometry, &orbit, 96, 80).unwrap(), &space).is_none());
        }
    }
}
