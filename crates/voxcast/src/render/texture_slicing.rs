//! Texture slicing: the CPU equivalent of the GPU's texture-mapping volume renderers.
//!
//! The volume is cut by a stack of planes; each plane is drawn as a textured polygon into the
//! image and blended with what is there (Cullip and Neumann 1993; Cabral, Cam and Foran 1994).
//! Drawing a plane means, for each pixel, finding where the pixel's ray meets it and
//! interpolating the volume there; the planes are the outer loop, the pixels the inner one.
//!
//! - **2D** ([`Strategy::Slice2d`](super::Strategy::Slice2d)): the planes are the voxel planes
//!   `k = 0 … n − 1` perpendicular to the stack axis ([`stack_axis`]: the principal axis of the
//!   view, so the stack switches as the view turns past 45°), each a 2D texture sampled
//!   **bilinearly** in its plane (no interpolation across slices). The world distance between
//!   slices along a ray is `Δ = 1 / |d_k|` with `d` the ray's direction in voxel space, that
//!   is `spacing_k / |cos θ|` for an axis-aligned grid, θ between the ray and the slice normal.
//!   It changes with the view and, for a perspective camera, from pixel to pixel.
//! - **3D** ([`Strategy::Slice3d`](super::Strategy::Slice3d)): the planes are perpendicular to
//!   the view direction ([`Camera::forward`]) at `c_i = c_0 + i·Δs` along it, with `Δs` the
//!   step (`settings.step` × the smallest spacing) and `c_0` the nearest corner of the bounds,
//!   so they cover the bounding box whatever the view; each is sampled **trilinearly**. For a
//!   perspective camera the planes stay planes and the opacity is corrected **per pixel**: a
//!   ray at angle φ to the view direction crosses them `Δs / cos φ` apart.
//!
//! The step sets the plane spacing of 3D slicing; 2D slicing always samples the voxel planes
//! (its plane distance is the voxel spacing along the stack axis).
//!
//! Each pixel's ray is clipped to the bounds, the crop box and the clip planes as the ray
//! caster clips it ([`RaySpace`]); a plane is drawn at a pixel only where it cuts the kept part
//! of the volume. Opacity is corrected for the plane distance along the ray
//! (`α' = 1 − (1 − α)^(Δ/unit)`, docs/conventions.md, "Transfer functions"): the table is
//! baked for the distance along the central ray and a pixel whose distance differs
//! (perspective) corrects its samples by the ratio. Classification, shading (the gradient of
//! the same filter at the sample, the light at the eye), gradient opacity and compositing are
//! the ray caster's own pieces ([`Emission`]), so only the sampling positions differ.
//!
//! **Order.** With [`Order::BackToFront`] the planes are blended farthest first over the
//! background, as the GPU blends them; with [`Order::FrontToBack`] (the default) nearest
//! first, and a pixel whose opacity reaches the early-ray-termination threshold takes no more
//! samples. Both give the same image within the 1 − threshold that termination leaves out.
//!
//! **Modes.** DVR (post-classified or pre-integrated 1D transfer functions), and the
//! projections MIP, MinIP, average and LMIP (planes visited front to back). Isosurface and
//! slice modes, 2D transfer functions, jitter and non-uniform traversals are refused with
//! [`RenderError::Unsupported`].
//!
//! **Against ray casting.** 3D slicing at the same step samples each ray at the same spacing as
//! the ray caster but from a fixed plane instead of the ray's own entry point, so the positions
//! agree only where that entry lies on a plane (axis views); 2D slicing samples only on voxel
//! planes. The images differ by the difference between two Riemann sums of the same
//! integral; `tests/strategy_slicing.rs` states the measured RMSE and the tolerances.
//!
//! Work is split into fixed image tiles rendered in parallel, each pixel by one tile, so any
//! thread count gives the same image.

use glam::{DVec3, Vec3, Vec4};
use rayon::prelude::*;
use std::marker::PhantomData;
use std::sync::atomic::{AtomicBool, Ordering};

use super::base_plane::principal_axis;
use super::integrate::{
    Classify, Emission, Integrator, PostClassify, PreIntegrate, Projection, RayContext,
    StartCompositor,
};
use super::raycast::RaySpace;
use super::{Classification, FrameContext, FrameTables, Mode, Order, RenderError};
use super::{RenderSettings, RenderStats};
use crate::camera::Camera;
use crate::composite::{BackToFront, FrontToBack, LocalMaximum, Maximum, Mean, Minimum, Reducer};
use crate::image::Image;
use crate::sample::{Filter, GridLayout, Nearest, Sampler, Trilinear, VoxelGrid};
use crate::volume::{Geometry, Voxel};
use crate::with_voxels;

/// Tile side in pixels: the unit of parallel work.
const TILE: usize = 16;

/// The axis of the slice stack for a view and whether the slices run front to back in
/// increasing index order.
///
/// Orthographic: the principal axis of the view direction in voxel space (ties to the lowest
/// axis). Perspective: the same, among the axes whose slab `[0, n − 1]` the eye lies outside,
/// so that every ray meets the slices in the same order (the eye of an orbit camera is outside
/// the bounding sphere, so there always is one); the sense follows from the eye's side.
pub fn stack_axis(geometry: &Geometry, camera: &Camera) -> (usize, bool) {
    let forward = geometry.voxel_from_world_linear() * camera.forward();
    let Some(eye) = camera.eye() else {
        return principal_axis(forward);
    };
    let eye = geometry.voxel_from_world(eye);
    let dims = geometry.dims();
    let mut best: Option<(usize, bool)> = None;
    for a in 0..3 {
        let hi = (dims[a] - 1) as f64;
        let outside = eye[a] < -1e-9 || eye[a] > hi + 1e-9;
        if outside && best.is_none_or(|(b, _)| forward[a].abs() > forward[b].abs()) {
            best = Some((a, eye[a] < 0.0));
        }
    }
    best.unwrap_or_else(|| principal_axis(forward))
}

/// Renders with axis-aligned slice stacks and bilinear slices (2D texture slicing).
pub(crate) fn render_2d(frame: &FrameContext<'_>) -> Result<(Image, RenderStats), RenderError> {
    let (geometry, camera) = (frame.geometry(), frame.camera);
    let (axis, increasing) = stack_axis(geometry, camera);
    let n = geometry.dims()[axis];
    let forward = geometry.voxel_from_world_linear() * camera.forward();
    let stack = Stack {
        kind: Planes::Axis(axis),
        front: if increasing { 0.0 } else { (n - 1) as f64 },
        spacing: if increasing { 1.0 } else { -1.0 },
        count: n,
        // World distance between slices along the central ray.
        reference: 1.0 / forward[axis].abs().max(1e-12),
    };
    run(frame, &stack)
}

/// Renders with view-aligned slices sampled trilinearly (3D texture slicing).
pub(crate) fn render_3d(frame: &FrameContext<'_>) -> Result<(Image, RenderStats), RenderError> {
    let geometry = frame.geometry();
    let normal = frame.camera.forward();
    let depths = geometry.world_corners().map(|c| normal.dot(c));
    let near = depths.iter().copied().fold(f64::INFINITY, f64::min);
    let far = depths.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let step = frame.step;
    // The small tolerance keeps a plane that lands on the far corner by rounding.
    let count = ((far - near) / step + 1e-6).floor() as usize + 1;
    let stack =
        Stack { kind: Planes::View(normal), front: near, spacing: step, count, reference: step };
    run(frame, &stack)
}

/// Which planes cut the volume.
#[derive(Debug, Clone, Copy)]
enum Planes {
    /// Voxel planes `p[axis] = c` (voxel space).
    Axis(usize),
    /// World planes `normal·x = c`.
    View(DVec3),
}

/// A stack of parallel planes, plane `i` (front to back) at coordinate `front + i·spacing`.
#[derive(Debug, Clone, Copy)]
struct Stack {
    kind: Planes,
    front: f64,
    /// Signed: the plane coordinate grows by it from one plane to the next one back.
    spacing: f64,
    count: usize,
    /// World distance between planes along the central ray: the table's opacity correction.
    reference: f64,
}

/// One pixel's ray against the stack: the planes it meets inside the kept volume.
#[derive(Debug, Clone, Copy)]
struct PixelRay {
    /// Origin and direction (per unit of world distance) in voxel space.
    origin: DVec3,
    dir: DVec3,
    /// Plane coordinate at the ray origin and its inverse rate along the ray: plane `c` is met
    /// at `t = (c − at_origin) · inv_rate`.
    at_origin: f64,
    inv_rate: f64,
    /// First and last plane index inside, inclusive.
    first: usize,
    last: usize,
    /// Opacity exponent relative to the table: this ray's plane distance over the reference.
    weight: f32,
    context: RayContext,
}

/// One frame's fixed inputs.
struct Frame<'a> {
    context: &'a FrameContext<'a>,
    camera: &'a Camera,
    space: RaySpace,
    stack: Stack,
    settings: &'a RenderSettings,
    cancel: Option<&'a AtomicBool>,
    perspective: bool,
    /// The tables, opacity corrected for the reference plane distance (DVR).
    tables: FrameTables,
}

type Rendered = Result<(Vec<Vec4>, RenderStats), RenderError>;

fn run(context: &FrameContext<'_>, stack: &Stack) -> Result<(Image, RenderStats), RenderError> {
    let (geometry, camera, settings) = (context.geometry(), context.camera, context.settings);
    let frame = Frame {
        context,
        camera,
        space: RaySpace::new(geometry, context.step, &settings.clip),
        stack: *stack,
        settings,
        cancel: context.cancel,
        perspective: camera.eye().is_some(),
        tables: context.tables(stack.reference),
    };
    let (pixels, stats) = with_voxels!(context.volume.data(), v => {
        match (settings.filter, stack.kind) {
            (Filter::Nearest, _) => frame.with_mode(&Nearest(VoxelGrid::new(v, geometry))),
            (Filter::Trilinear, Planes::Axis(axis)) => {
                frame.with_mode(&PlaneBilinear::new(v, geometry, axis))
            }
            (Filter::Trilinear, Planes::View(_)) => {
                frame.with_mode(&Trilinear(VoxelGrid::new(v, geometry)))
            }
        }
    })?;
    Ok((Image::from_associated(camera.width(), camera.height(), pixels), stats))
}

impl Frame<'_> {
    fn with_mode<S: Sampler>(&self, sampler: &S) -> Rendered {
        match (&self.settings.mode, &self.tables.preintegrated) {
            (Mode::Dvr(Classification::PreIntegrated), Some(table)) => {
                self.with_order(sampler, PreIntegrate(table))
            }
            (Mode::Dvr(_), _) => self.with_order(sampler, PostClassify(&self.tables.lut)),
            (Mode::Mip, _) => self.project::<S, Maximum>(sampler),
            (Mode::Minip, _) => self.project::<S, Minimum>(sampler),
            (Mode::Average, _) => self.project::<S, Mean>(sampler),
            (Mode::Lmip { .. }, _) => self.project::<S, LocalMaximum>(sampler),
            (Mode::Iso(_) | Mode::Slice(_), _) => unreachable!("refused before the frame"),
        }
    }

    fn project<S: Sampler, R: Reducer>(&self, sampler: &S) -> Rendered {
        let p = Projection::<R> {
            lut: &self.tables.lut,
            background: self.settings.background,
            threshold: self.settings.mode.lmip_threshold(),
            partial: false,
            reducer: PhantomData,
        };
        // Projections visit the planes front to back, as the ray caster visits its samples.
        self.tiles(sampler, &p, false)
    }

    fn with_order<S: Sampler, K: Classify>(&self, sampler: &S, classify: K) -> Rendered {
        match self.settings.order {
            Order::FrontToBack => {
                self.tiles(sampler, &self.emission::<FrontToBack, K>(classify), false)
            }
            Order::BackToFront => {
                self.tiles(sampler, &self.emission::<BackToFront, K>(classify), true)
            }
        }
    }

    fn emission<C: StartCompositor, K: Classify>(&self, classify: K) -> Emission<'_, C, K> {
        Emission {
            classify,
            shading: self.settings.shading,
            normals: None,
            gradient_opacity: self.context.transfer.gradient_opacity(),
            world_gradient: self.context.world_gradient,
            min_gradient: self.context.min_gradient,
            early_ray_termination: self.settings.early_ray_termination,
            background: self.settings.background,
            compositor: PhantomData,
        }
    }

    /// Renders every tile in parallel; `reverse` draws the planes back to front.
    fn tiles<S: Sampler, I: Integrator>(
        &self,
        sampler: &S,
        integrator: &I,
        reverse: bool,
    ) -> Rendered {
        let size = [self.camera.width(), self.camera.height()];
        render_tiles(size, TILE, self.cancel, |tile| self.tile(sampler, integrator, tile, reverse))
    }

    /// The planes of the stack over one tile: plane by plane, each drawn into every pixel it
    /// covers.
    fn tile<S: Sampler, I: Integrator>(
        &self,
        sampler: &S,
        integrator: &I,
        tile: TileRect,
        reverse: bool,
    ) -> Option<(Vec<Vec4>, RenderStats)> {
        let mut rays = Vec::with_capacity(tile.len());
        for y in tile.y0..tile.y1 {
            for x in tile.x0..tile.x1 {
                rays.push(self.pixel_ray(x, y));
            }
        }
        let idle = RayContext { light: Vec3::Z, step: Vec3::ZERO };
        let mut states: Vec<I::State> =
            rays.iter().map(|r| integrator.begin(r.map_or(idle, |r| r.context))).collect();
        let mut alive: Vec<bool> = rays.iter().map(Option::is_some).collect();
        let mut stats = RenderStats { rays: tile.len() as u64, ..RenderStats::default() };
        let first = rays.iter().flatten().map(|r| r.first).min();
        let last = rays.iter().flatten().map(|r| r.last).max();
        if let (Some(first), Some(last)) = (first, last) {
            let axis = match self.stack.kind {
                Planes::Axis(a) => Some(a),
                Planes::View(_) => None,
            };
            let mut cancelled = false;
            let mut draw = |i: usize| {
                if i.is_multiple_of(32) && self.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                    cancelled = true;
                }
                if cancelled {
                    return;
                }
                let c = self.stack.front + i as f64 * self.stack.spacing;
                for (p, ray) in rays.iter().enumerate() {
                    let Some(ray) = ray else { continue };
                    if !alive[p] || i < ray.first || i > ray.last {
                        continue;
                    }
                    let t = (c - ray.at_origin) * ray.inv_rate;
                    let mut q = ray.origin + t * ray.dir;
                    if let Some(a) = axis {
                        // On the slice by construction; remove the rounding.
                        q[a] = c;
                    }
                    stats.samples += 1;
                    let flow = integrator.sample_weighted(
                        &mut states[p],
                        sampler,
                        q.as_vec3(),
                        ray.weight,
                    );
                    if flow.is_break() {
                        alive[p] = false;
                        stats.terminated += 1;
                    }
                }
            };
            if reverse {
                (first..=last).rev().for_each(&mut draw);
            } else {
                (first..=last).for_each(&mut draw);
            }
            if cancelled {
                return None;
            }
        }
        Some((states.into_iter().map(|s| integrator.finish(s)).collect(), stats))
    }

    /// Pixel (x, y)'s ray against the stack; `None` where it meets no plane inside.
    fn pixel_ray(&self, x: usize, y: usize) -> Option<PixelRay> {
        let ray = self.camera.ray(x, y);
        let (origin, dir) = self.space.to_voxel(&ray);
        let (t0, t1) = self.space.interval(origin, dir)?;
        let (at_origin, rate) = match self.stack.kind {
            Planes::Axis(a) => (origin[a], dir[a]),
            Planes::View(n) => (n.dot(ray.origin), n.dot(ray.dir)),
        };
        let s = &self.stack;
        // Plane index as a function of t, increasing along the ray.
        let index_rate = rate / s.spacing;
        if index_rate.is_nan() || index_rate <= 1e-12 {
            return None;
        }
        let index_at = |t: f64| (at_origin + t * rate - s.front) / s.spacing;
        // The tolerance keeps a plane that lies on the entry or exit point by rounding.
        let first = (index_at(t0) - 1e-6).ceil().max(0.0);
        let last = (index_at(t1) + 1e-6).floor().min((s.count - 1) as f64);
        if first > last {
            return None;
        }
        let distance = 1.0 / index_rate;
        let weight = if self.perspective { (distance / s.reference) as f32 } else { 1.0 };
        Some(PixelRay {
            origin,
            dir,
            at_origin,
            inv_rate: 1.0 / rate,
            first: first as usize,
            last: last as usize,
            weight,
            context: RayContext { light: -ray.dir.as_vec3(), step: (dir * distance).as_vec3() },
        })
    }
}

/// A rectangle of pixels `[x0, x1) × [y0, y1)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct TileRect {
    pub x0: usize,
    pub y0: usize,
    pub x1: usize,
    pub y1: usize,
}

impl TileRect {
    /// Pixels in the tile.
    pub fn len(&self) -> usize {
        (self.x1 - self.x0) * (self.y1 - self.y0)
    }
    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.x1 - self.x0
    }
}

/// Renders a `width × height` image in fixed `tile × tile` tiles in parallel with `render`
/// (the tile's associated pixels row by row and its counts, or `None` when it saw `cancel`
/// set) and assembles them in a fixed order, so the result does not depend on the thread
/// count. Checks `cancel` before each tile too.
pub(super) fn render_tiles(
    [width, height]: [usize; 2],
    tile: usize,
    cancel: Option<&AtomicBool>,
    render: impl Fn(TileRect) -> Option<(Vec<Vec4>, RenderStats)> + Sync,
) -> Rendered {
    let tiles_x = width.div_ceil(tile);
    let tiles = tiles_x * height.div_ceil(tile);
    let rect = |t: usize| {
        let (x0, y0) = ((t % tiles_x) * tile, (t / tiles_x) * tile);
        TileRect { x0, y0, x1: (x0 + tile).min(width), y1: (y0 + tile).min(height) }
    };
    let rendered: Vec<Option<(Vec<Vec4>, RenderStats)>> = (0..tiles)
        .into_par_iter()
        .map(|t| {
            if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                return None;
            }
            render(rect(t))
        })
        .collect();
    let mut pixels = vec![Vec4::ZERO; width * height];
    let mut stats = RenderStats::default();
    for (t, part) in rendered.into_iter().enumerate() {
        let (part, counts) = part.ok_or(RenderError::Cancelled)?;
        stats.merge(&counts);
        let r = rect(t);
        for (row, chunk) in part.chunks(r.width()).enumerate() {
            let start = (r.y0 + row) * width + r.x0;
            pixels[start..start + r.width()].copy_from_slice(chunk);
        }
    }
    Ok((pixels, stats))
}

/// Bilinear interpolation within the voxel plane nearest to the point along `axis`: a slice
/// of a 2D texture stack. On a voxel plane it equals [`Trilinear`]; its gradient (the default
/// central differences) reads the neighbouring slices, as the ray caster's does.
#[derive(Debug, Clone, Copy)]
pub(super) struct PlaneBilinear<'a, T> {
    data: &'a [T],
    layout: GridLayout,
    /// The slice axis and the two in-plane axes (in increasing order).
    axes: [usize; 3],
    dims: [usize; 3],
    /// Index offset of one voxel along each axis.
    offsets: [usize; 3],
    /// Index offset to the next voxel along each axis (0 along an axis of one voxel).
    strides: [usize; 3],
}

impl<'a, T: Voxel> PlaneBilinear<'a, T> {
    /// Slices perpendicular to `axis` of `data` laid out by `geometry`.
    pub fn new(data: &'a [T], geometry: &Geometry, axis: usize) -> Self {
        let dims = geometry.dims();
        assert_eq!(data.len(), geometry.voxel_count(), "voxel count must match the dims");
        let (u, v) = match axis {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        let offsets = [1, dims[0], dims[0] * dims[1]];
        PlaneBilinear {
            data,
            layout: GridLayout {
                hi: dims.map(|n| (n - 1) as f32),
                spacing: geometry.spacing().map(|s| s as f32),
            },
            axes: [axis, u, v],
            dims,
            offsets,
            strides: [0, 1, 2].map(|a| if dims[a] > 1 { offsets[a] } else { 0 }),
        }
    }
}

impl<T: Voxel> Sampler for PlaneBilinear<'_, T> {
    #[inline(always)]
    fn value(&self, p: Vec3) -> f32 {
        let [a, u, v] = self.axes;
        let hi = self.layout.hi;
        let k = ((p[a].clamp(0.0, hi[a]) + 0.5) as usize).min(self.dims[a] - 1);
        let x = p[u].clamp(0.0, hi[u]);
        let y = p[v].clamp(0.0, hi[v]);
        let i = (x as usize).min(self.dims[u].saturating_sub(2));
        let j = (y as usize).min(self.dims[v].saturating_sub(2));
        let (fx, fy) = (x - i as f32, y - j as f32);
        let (su, sv) = (self.strides[u], self.strides[v]);
        let base = k * self.offsets[a] + i * self.offsets[u] + j * self.offsets[v];
        let texel = |o: usize| self.data[base + o].to_f32();
        let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
        lerp(lerp(texel(0), texel(su), fx), lerp(texel(sv), texel(sv + su), fx), fy)
    }

    fn layout(&self) -> GridLayout {
        self.layout
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{Orbit, Projection};
    use crate::volume::{Volume, VoxelType};

    #[test]
    fn plane_bilinear_equals_trilinear_on_voxel_planes() {
        let g = Geometry::with_spacing([5, 4, 6], [1.0, 0.5, 2.0]).unwrap();
        let volume = Volume::from_fn(g.clone(), VoxelType::F32, |i, j, k| {
            ((i * 7 + j * 13 + k * 5) % 11) as f32
        });
        let data = match volume.data() {
            crate::VoxelData::F32(d) => d.as_slice(),
            _ => unreachable!(),
        };
        let tri = Trilinear(VoxelGrid::new(data, &g));
        for axis in 0..3 {
            let plane = PlaneBilinear::new(data, &g, axis);
            for (x, y) in [(0.0f32, 0.0f32), (1.25, 2.5), (3.9, 0.1), (0.5, 2.99)] {
                let mut p = Vec3::new(x, y, 1.0);
                p[axis] = 2.0;
                let (a, b) = (plane.value(p), tri.value(p));
                assert!((a - b).abs() < 1e-5, "axis {axis} at {p}: {a} vs {b}");
                let (ga, gb) = (plane.axis_gradient(p), tri.axis_gradient(p));
                assert!((ga - gb).abs().max_element() < 1e-4, "axis {axis} at {p}: {ga} vs {gb}");
            }
        }
    }

    #[test]
    fn the_stack_follows_the_view() {
        let g = Geometry::new([20, 30, 40]).unwrap();
        for (azimuth, elevation, want) in [
            (0.0, 0.0, (2, false)),
            (30.0, 0.0, (2, false)),
            (60.0, 0.0, (0, false)),
            (0.0, 70.0, (1, false)),
            (180.0, 10.0, (2, true)),
        ] {
            for projection in [Projection::Orthographic, Projection::Perspective] {
                let o = Orbit { azimuth, elevation, projection, ..Orbit::default() };
                let camera = Camera::orbit(&g, &o, 8, 8).unwrap();
                assert_eq!(
                    stack_axis(&g, &camera),
                    want,
                    "az {azimuth} el {elevation} {projection:?}"
                );
            }
        }
    }
}
