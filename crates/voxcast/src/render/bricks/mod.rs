//! The brick path: a frame rendered brick by brick, each brick's partial image composited
//! exactly in visibility order (sort-last, as distributed renderers do).
//!
//! - **One lattice.** Each brick takes exactly the samples of the whole volume's rays whose
//!   positions `t₀ + kΔs` (t₀ the entry into the whole kept box, jitter included) it owns
//!   ([`crate::volume::Brick`]: half-open cells), computed as the whole volume computes them
//!   ([`window::Window`]), so every sample of the whole-volume frame is taken once, by one
//!   brick, at the same position, from the same voxels (the brick's ghosts).
//! - **Partial images** per mode: associated RGBA over a transparent background (DVR,
//!   isosurfaces: a segment across a face belongs to the brick of its first sample, which
//!   takes the sample after), the extreme or "no sample" (MIP, MinIP), the sum and count
//!   (average), and for LMIP the first fall and the brick's own first local maximum, its
//!   largest and last values (with the sample just across the face in front).
//! - **Visibility order.** Bricks are composited nearest first by their split planes against
//!   the eye ([`visibility_order`]), exact for orthographic and perspective views, an eye
//!   inside the volume or on a split plane included; "over" in f32 for DVR and isosurfaces,
//!   the reductions for the projections; the background once, at the end.
//!
//! The tables, the value range and the gradient threshold are the whole volume's (the
//! [`FrameContext`]), so every brick classifies and shades the same values the same way.

mod window;

pub(crate) use window::Window;

use std::ops::Range;
use std::sync::atomic::AtomicBool;

use glam::{DVec3, Vec3, Vec4};

use super::context::FrameContext;
use super::integrate::show_value;
use super::Unsupported;
use super::{capability, raycast, Feature, Mode, RenderError, RenderSettings, RenderStats};
use crate::camera::Camera;
use crate::classify::TransferFunction;
use crate::composite::{Background, LocalMaximumParts, Mean};
use crate::image::Image;
use crate::volume::{Brick, BrickGrid, Geometry, Span, ValueRange, VoxelType};
use crate::Volume;

/// How the brick path splits and shows a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Bricking {
    /// The brick side in cells.
    pub size: usize,
    /// Colours each brick's part of the image by its index (a check of the visibility
    /// order, as ParaView colours by process).
    pub tint: bool,
}

/// Renders the frame brick by brick (ray casting, uniform steps; the capability table
/// refuses the rest), taking each brick's voxels from the frame's volume.
pub(crate) fn render(
    frame: &FrameContext<'_>,
    bricking: Bricking,
) -> Result<(Image, RenderStats), RenderError> {
    let volume = frame.volume;
    let grid = BrickGrid::new(volume.dims(), bricking.size)?;
    let ghost = ghost_layers(frame.settings, frame.transfer);
    let plan = Plan { context: frame, grid: volume.geometry(), bricks: &grid, tint: bricking.tint };
    plan.render(
        |_| true,
        |brick| {
            let held = brick.held(ghost, volume.dims());
            if (0..3).all(|a| held[a] == (0..volume.dims()[a])) {
                // A brick that holds the whole grid is the volume: its voxels and its
                // skipping data, built on the volume itself (kept for the next frame) and
                // shared by the clone.
                let _ = (volume.macrocells(), volume.fine_cells());
                return Ok(volume.clone());
            }
            volume
                .region(&held)
                .map_err(|e| RenderError::BrickVoxels { index: brick.index, why: e.to_string() })
        },
        &mut |_, _| {},
    )
}

/// Voxels held elsewhere (a file too large for memory), brick by brick.
pub trait BrickSource {
    /// The whole grid.
    fn geometry(&self) -> &Geometry;
    /// The voxels' type.
    fn voxel_type(&self) -> VoxelType;
    /// The whole volume's values (from a pass over all of them).
    fn range(&self) -> ValueRange;
    /// The values brick `i` (in [`BrickGrid::bricks`] order) holds, ghosts included; `None`
    /// where not known (the brick is then never skipped).
    fn span(&self, i: usize) -> Option<Span>;
    /// The voxels `held` (half-open per axis) of `brick`, placed where they lie; the error in
    /// the source's words.
    fn load(&self, brick: &Brick, held: &[Range<usize>; 3]) -> Result<Volume, String>;
}

/// Renders `source` seen by `camera` through `transfer`, one brick at a time nearest first:
/// each brick's voxels (with the ghosts [`ghost_layers`] asks for) are loaded, rendered and
/// dropped; bricks the transfer function makes invisible (by `source`'s spans) are not
/// loaded; rays already opaque are not traced further. `progress(done, total)` follows the
/// bricks. The settings must ask for bricks.
pub fn render_source(
    source: &dyn BrickSource,
    camera: &Camera,
    transfer: &TransferFunction,
    settings: &RenderSettings,
    cancel: Option<&AtomicBool>,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<(Image, RenderStats), RenderError> {
    let geometry = source.geometry();
    let range = source.range();
    settings.validate_against(geometry, &range)?;
    capability::check(settings.strategy.kind(), settings, Some(camera))?;
    let Some(bricking) = settings.strategy.ray_casting().and_then(|r| r.bricks) else {
        return Err(Unsupported {
            strategy: settings.strategy.kind(),
            option: Feature::Bricks,
            with: None,
        }
        .into());
    };
    if matches!(settings.mode, Mode::Dvr(super::Classification::TwoD(_))) {
        // The 2D table's gradient axis spans the whole volume's gradients, not known here.
        return Err(RenderError::Limited {
            strategy: settings.strategy.kind(),
            why: super::Limitation::TwoDOutOfCore,
        });
    }
    let grid = BrickGrid::new(geometry.dims(), bricking.size)?;
    let stand_in = stand_in(geometry, source.voxel_type(), &range)?;
    let context =
        FrameContext::new(&stand_in, camera, transfer, settings, cancel).with_value_range(range);
    let plan = Plan { context: &context, grid: geometry, bricks: &grid, tint: bricking.tint };
    let ghost = ghost_layers(settings, transfer);
    let index_of = |b: &Brick| {
        let [cx, cy, _] = grid.counts();
        b.index[0] + cx * (b.index[1] + cy * b.index[2])
    };
    plan.render(
        |b| source.span(index_of(b)).is_none_or(|span| plan.may_show(span)),
        |brick| {
            source
                .load(brick, &brick.held(ghost, geometry.dims()))
                .map_err(|why| RenderError::BrickVoxels { index: brick.index, why })
        },
        progress,
    )
}

/// The tables' context of a frame whose voxels are elsewhere: one voxel of the data's type
/// on the grid's spacing and direction (the frame context is then given the whole volume's
/// value range).
pub(crate) fn stand_in(
    geometry: &Geometry,
    voxel_type: VoxelType,
    range: &ValueRange,
) -> Result<Volume, RenderError> {
    Geometry::with_spacing([1, 1, 1], geometry.spacing())
        .and_then(|g| g.with_direction(geometry.direction()))
        .map(|g| Volume::from_fn(g, voxel_type, |_, _, _| range.min as f32))
        .map_err(|e| RenderError::BrickVoxels { index: [0; 3], why: e.to_string() })
}

/// One brick-by-brick frame: the tables' context, the whole grid, its bricks.
struct Plan<'a> {
    context: &'a FrameContext<'a>,
    grid: &'a Geometry,
    bricks: &'a BrickGrid,
    tint: bool,
}

impl Plan<'_> {
    /// False when no value of `span` can show: a brick holding only such values adds
    /// nothing to DVR or isosurfaces (the projections always take every brick).
    fn may_show(&self, span: Span) -> bool {
        let s = self.context.settings;
        match &s.mode {
            Mode::Dvr(super::Classification::TwoD(_)) => true,
            Mode::Dvr(c) => {
                let widen = usize::from(*c == super::Classification::PreIntegrated);
                let lut = self.context.lut(self.context.step);
                lut.any_visible(span.min, span.max, widen)
            }
            Mode::Iso(surfaces) => {
                surfaces.iter().any(|i| span.min <= i.value && i.value <= span.max)
            }
            _ => true,
        }
    }

    /// Renders the bricks `wanted` keeps, each loaded by `load`, nearest first.
    fn render(
        &self,
        wanted: impl Fn(&Brick) -> bool,
        mut load: impl FnMut(&Brick) -> Result<Volume, RenderError>,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<(Image, RenderStats), RenderError> {
        let frame = self.context;
        let camera = frame.camera;
        let (width, height) = (camera.width(), camera.height());
        let settings = transparent(frame.settings);
        let tables = frame.tables(frame.step);
        let threshold = frame.settings.early_ray_termination;
        let mut image = Accumulator::new(&frame.settings.mode, width * height);
        let mut stats = RenderStats::default();
        let order = visibility_order(self.bricks, camera, self.grid);
        let total = order.len();
        for (done, brick) in order.into_iter().enumerate() {
            progress(done, total);
            if frame.cancelled() {
                return Err(RenderError::Cancelled);
            }
            let pixels = footprint(&brick, camera, self.grid);
            if pixels[0] >= pixels[2] || pixels[1] >= pixels[3] || !wanted(&brick) {
                continue;
            }
            let opaque = image.opaque(threshold);
            if !opaque.is_empty() && opaque.iter().all(|&o| o) {
                break;
            }
            let voxels = load(&brick)?;
            let tint_rgb = self.tint.then(|| brick_colour(&brick));
            let one = self.bricks.len() == 1;
            let shot = Shot { grid: self.grid, brick, pixels, opaque, one };
            let (parts, n) = render_brick(frame, &settings, &tables, &voxels, shot)?;
            stats.merge(&n);
            image.add(&parts, width, pixels, tint_rgb);
        }
        progress(total, total);
        let pixels = image.finish(frame, &tables.lut);
        Ok((Image::from_associated(width, height, pixels), stats))
    }
}

/// The frame's settings with a transparent background: how bricks render their partials.
pub(crate) fn transparent(settings: &RenderSettings) -> RenderSettings {
    let mut s = settings.clone();
    s.background = Background::Transparent;
    s
}

/// One brick of a frame to render: the whole grid, the brick, the pixels its rays may
/// meet, the pixels already opaque in front, and whether it is the only brick of its split.
pub(crate) struct Shot<'a> {
    pub grid: &'a Geometry,
    pub brick: Brick,
    pub pixels: [usize; 4],
    pub opaque: Vec<bool>,
    pub one: bool,
}

/// Renders one brick's partial image (every pixel of the frame; those outside
/// `shot.pixels` or opaque untouched) from `voxels`, the voxels it holds with its ghosts.
pub(crate) fn render_brick(
    frame: &FrameContext<'_>,
    settings: &RenderSettings,
    tables: &super::FrameTables,
    voxels: &Volume,
    shot: Shot<'_>,
) -> Result<(Vec<Vec4>, RenderStats), RenderError> {
    let ghost = ghost_layers(frame.settings, frame.transfer);
    let (before, after) = match &settings.mode {
        Mode::Lmip { .. } => (1, 0),
        Mode::Iso(_) => (0, 1),
        _ => (0, 0),
    };
    let held = shot.brick.held(ghost, shot.grid.dims());
    let offset = Vec3::new(held[0].start as f32, held[1].start as f32, held[2].start as f32);
    // The one brick of a split that holds all of the grid is the whole volume: its frame,
    // partial, with every fast path of the whole volume.
    let whole = shot.one && voxels.dims() == shot.grid.dims();
    let window = Window {
        grid: shot.grid,
        brick: shot.brick,
        offset,
        before,
        after,
        pixels: shot.pixels,
        width: frame.camera.width(),
        opaque: shot.opaque,
    };
    let window = (!whole).then_some(window);
    raycast::render_window(frame, settings, tables, voxels, window.as_ref())
}

/// The ghost layers a brick needs around its cells: one for the filter (the corners of its
/// cells and the next), one more where gradients are taken (central differences), and the
/// step's reach more where a sample pairs with its neighbour across the face (isosurface
/// refinement, pre-integration, LMIP's fall).
pub fn ghost_layers(s: &RenderSettings, transfer: &TransferFunction) -> usize {
    let gradients = s.shading.is_some()
        || matches!(s.mode, Mode::Iso(_))
        || matches!(s.mode, Mode::Dvr(super::Classification::TwoD(_)))
        || transfer.gradient_opacity().is_some();
    let pairs = matches!(
        s.mode,
        Mode::Iso(_) | Mode::Lmip { .. } | Mode::Dvr(super::Classification::PreIntegrated)
    );
    let reach = if pairs { s.step.ceil() as usize } else { 0 };
    1 + usize::from(gradients) + reach
}

/// The bricks nearest first for `camera`: per axis, ranked by how many split planes lie
/// between a brick and the eye (orthographic: the side the rays come from). Along every ray
/// each rank only grows, so a brick always comes before the bricks behind it.
pub fn visibility_order(grid: &BrickGrid, camera: &Camera, geometry: &Geometry) -> Vec<Brick> {
    let counts = grid.counts();
    let voxel = geometry.voxel_from_world_affine();
    let rank: Box<dyn Fn(usize, usize) -> usize> = match camera.eye() {
        Some(eye) => {
            let e = voxel.transform_point3(eye);
            let home: [usize; 3] = std::array::from_fn(|a| grid.owner_along(a, e[a]));
            Box::new(move |a, i| i.abs_diff(home[a]))
        }
        None => {
            let d = voxel.transform_vector3(camera.forward());
            Box::new(move |a, i| if d[a] >= 0.0 { i } else { counts[a] - 1 - i })
        }
    };
    let mut bricks: Vec<Brick> = grid.bricks().collect();
    bricks.sort_by_key(|b| (0..3).map(|a| rank(a, b.index[a])).collect::<Vec<_>>());
    bricks
}

/// The composite `pixels` of `kind` over the frame's background, as the brick path ends a
/// frame: associated RGBA.
pub(crate) fn finish_composite(
    frame: &FrameContext<'_>,
    kind: Partial,
    pixels: Vec<Vec4>,
) -> Vec<Vec4> {
    let tables = frame.tables(frame.step);
    Accumulator::of_pixels(kind, pixels).finish(frame, &tables.lut)
}

/// The pixels whose rays may meet `brick`'s owned box: the box of its corners' images, two
/// pixels wider, or the whole image where a corner is at or behind a perspective eye.
pub(crate) fn footprint(brick: &Brick, camera: &Camera, geometry: &Geometry) -> [usize; 4] {
    let (w, h) = (camera.width(), camera.height());
    let projector = camera.projector();
    let mut b = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
    for c in 0..8 {
        let corner: [f64; 3] = std::array::from_fn(|a| {
            let r = &brick.owned[a];
            let x = if c >> a & 1 == 0 { r.start } else { r.end };
            // The first and last bricks own what lies beyond the grid (rounding).
            x as f64 + if c >> a & 1 == 0 { -0.5 } else { 0.5 }
        });
        let Some(p) = projector.project(geometry.world_from_voxel(DVec3::from(corner))) else {
            return [0, 0, w, h];
        };
        b = [b[0].min(p.x), b[1].min(p.y), b[2].max(p.x), b[3].max(p.y)];
    }
    let clamp = |v: f64, n: usize| v.clamp(0.0, n as f64) as usize;
    [
        clamp((b[0] - 2.0).floor(), w),
        clamp((b[1] - 2.0).floor(), h),
        clamp((b[2] + 3.0).ceil(), w),
        clamp((b[3] + 3.0).ceil(), h),
    ]
}

/// A colour per brick for [`Bricking::tint`]: neighbours differ.
pub fn brick_colour(brick: &Brick) -> Vec3 {
    let [i, j, k] = brick.index;
    let level = |n: usize| [0.15, 0.55, 0.95][n % 3];
    Vec3::new(level(i + 2 * j), level(j + 2 * k), level(k + 2 * i))
}

/// What a pixel of a partial image holds, and how two of them (nearer and farther along the
/// ray) combine into the pixel of both: associatively, so that partials can be combined in
/// any grouping that keeps their visibility order (sort-last compositing).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Partial {
    /// Associated RGBA, "over" (DVR and isosurfaces).
    Over,
    /// The largest value in `x`, NaN for none (MIP).
    Max,
    /// The smallest value in `x`, NaN for none (MinIP).
    Min,
    /// The sum in `x` + `y` (high and low parts) and the count in `z` (average).
    Mean,
}

impl Partial {
    /// The partial of `mode`; `None` for the modes whose partials do not combine pairwise
    /// (LMIP, whose bricks fold in order from the front; slices).
    pub fn of(mode: &Mode) -> Option<Partial> {
        match mode {
            Mode::Mip => Some(Partial::Max),
            Mode::Minip => Some(Partial::Min),
            Mode::Average => Some(Partial::Mean),
            Mode::Dvr(_) | Mode::Iso(_) => Some(Partial::Over),
            _ => None,
        }
    }

    /// A pixel no sample reached.
    pub fn empty(self) -> Vec4 {
        match self {
            Partial::Max | Partial::Min => Vec4::splat(f32::NAN),
            Partial::Over | Partial::Mean => Vec4::ZERO,
        }
    }

    /// The pixel of `near` and then `far` along the ray.
    #[inline]
    pub fn combine(self, near: Vec4, far: Vec4) -> Vec4 {
        match self {
            Partial::Over => near + (1.0 - near.w) * far,
            Partial::Max | Partial::Min => {
                let (a, v) = (near.x, far.x);
                let x = if a.is_nan() {
                    v
                } else if v.is_nan() {
                    a
                } else if self == Partial::Max {
                    a.max(v)
                } else {
                    a.min(v)
                };
                Vec4::splat(x)
            }
            Partial::Mean => {
                // Kept as two f32 sums per pixel would lose digits: add in f64.
                let sum: f64 = [near, far].iter().map(|q| q.x as f64 + q.y as f64).sum();
                let high = sum as f32;
                Vec4::new(high, (sum - high as f64) as f32, near.z + far.z, 0.0)
            }
        }
    }
}

/// The composite of the partial images so far, per pixel.
enum Accumulator {
    /// DVR and isosurfaces: associated RGBA, "over" front to back.
    Over(Vec<Vec4>),
    /// MIP (true) or MinIP (false): the extreme so far, NaN for none.
    Extreme(Vec<f32>, bool),
    /// Average: the partial sums and counts.
    Mean(Vec<Vec4>),
    /// LMIP: the fold of the bricks' partials so far.
    Local(Vec<LocalMaximumParts>),
}

impl Accumulator {
    fn new(mode: &Mode, pixels: usize) -> Self {
        match mode {
            Mode::Mip => Accumulator::Extreme(vec![f32::NAN; pixels], true),
            Mode::Minip => Accumulator::Extreme(vec![f32::NAN; pixels], false),
            Mode::Average => Accumulator::Mean(vec![Vec4::ZERO; pixels]),
            Mode::Lmip { threshold } => {
                Accumulator::Local(vec![LocalMaximumParts::new(*threshold); pixels])
            }
            _ => Accumulator::Over(vec![Vec4::ZERO; pixels]),
        }
    }

    /// The composite `pixels` of `kind` (a sort-last frame's, combined elsewhere).
    fn of_pixels(kind: Partial, pixels: Vec<Vec4>) -> Self {
        match kind {
            Partial::Over => Accumulator::Over(pixels),
            Partial::Max | Partial::Min => {
                Accumulator::Extreme(pixels.iter().map(|p| p.x).collect(), kind == Partial::Max)
            }
            Partial::Mean => Accumulator::Mean(pixels),
        }
    }

    /// Adds the partial image of the next brick (behind those before), its pixels inside
    /// `pixels` (`[x0, y0, x1, y1)`); `tint` recolours it.
    fn add(&mut self, parts: &[Vec4], width: usize, pixels: [usize; 4], tint: Option<Vec3>) {
        let [x0, y0, x1, y1] = pixels;
        for y in y0..y1 {
            for x in x0..x1 {
                let i = y * width + x;
                let p = parts[i];
                match self {
                    Accumulator::Over(acc) => {
                        let p = match tint {
                            Some(rgb) => (rgb * p.w).extend(p.w),
                            None => p,
                        };
                        acc[i] = Partial::Over.combine(acc[i], p);
                    }
                    Accumulator::Extreme(acc, max) => {
                        let kind = if *max { Partial::Max } else { Partial::Min };
                        acc[i] = kind.combine(Vec4::splat(acc[i]), p).x;
                    }
                    Accumulator::Mean(acc) => acc[i] = Partial::Mean.combine(acc[i], p),
                    Accumulator::Local(acc) => acc[i].add(p),
                }
            }
        }
    }

    /// Per pixel, true where the composite is opaque enough for early ray termination at
    /// `threshold` (DVR and isosurfaces; below 1); empty where nothing stops.
    fn opaque(&self, threshold: f32) -> Vec<bool> {
        match self {
            Accumulator::Over(acc) if threshold < 1.0 => {
                acc.iter().map(|p| p.w >= threshold).collect()
            }
            _ => Vec::new(),
        }
    }

    /// The image over the background: associated RGBA.
    fn finish(
        self,
        frame: &FrameContext<'_>,
        lut: &crate::classify::lut::TransferLut,
    ) -> Vec<Vec4> {
        let background = frame.settings.background;
        let bg = background.rgba();
        match self {
            Accumulator::Over(acc) => acc.into_iter().map(|p| p + (1.0 - p.w) * bg).collect(),
            Accumulator::Extreme(acc, _) => acc
                .into_iter()
                .map(|v| show_value(lut, (!v.is_nan()).then_some(v), background))
                .collect(),
            Accumulator::Mean(acc) => acc
                .into_iter()
                .map(|p| show_value(lut, Mean::of_parts(std::iter::once(p)), background))
                .collect(),
            Accumulator::Local(acc) => {
                acc.into_iter().map(|p| show_value(lut, p.value(), background)).collect()
            }
        }
    }
}
