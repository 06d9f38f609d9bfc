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

use glam::{DVec3, Vec3, Vec4};

use super::context::FrameContext;
use super::integrate::show_value;
use super::{raycast, Mode, RenderError, RenderStats};
use crate::camera::Camera;
use crate::composite::{Background, LocalMaximumParts, Mean};
use crate::image::Image;
use crate::volume::{Brick, BrickGrid, Geometry};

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
    let ghost = ghost_layers(frame);
    render_from(frame, &grid, bricking.tint, |brick| {
        volume
            .region(&brick.held(ghost, volume.dims()))
            .map_err(|e| RenderError::BrickVoxels { index: brick.index, why: e.to_string() })
    })
}

/// Renders the frame from the bricks `load` gives (its voxels with [`ghost_layers`]
/// ghosts, held as [`Brick::held`] says), one at a time in visibility order.
pub(crate) fn render_from(
    frame: &FrameContext<'_>,
    grid: &BrickGrid,
    tint: bool,
    mut load: impl FnMut(&Brick) -> Result<crate::Volume, RenderError>,
) -> Result<(Image, RenderStats), RenderError> {
    let camera = frame.camera;
    let geometry = frame.geometry();
    let ghost = ghost_layers(frame);
    let settings = {
        let mut s = frame.settings.clone();
        s.background = Background::Transparent;
        s.with_ray_casting(|r| r.ray_packets = false)
    };
    let tables = frame.tables(frame.step);
    let (before, after) = match &settings.mode {
        Mode::Lmip { .. } => (1, 0),
        Mode::Iso(_) => (0, 1),
        _ => (0, 0),
    };
    let mut image = Accumulator::new(&frame.settings.mode, camera.width() * camera.height());
    let mut stats = RenderStats::default();
    for brick in visibility_order(grid, camera, geometry) {
        let pixels = footprint(&brick, camera, geometry);
        if pixels[0] >= pixels[2] || pixels[1] >= pixels[3] {
            continue;
        }
        let voxels = load(&brick)?;
        let held = brick.held(ghost, grid.dims());
        let offset = Vec3::new(held[0].start as f32, held[1].start as f32, held[2].start as f32);
        let tint_rgb = tint.then(|| brick_colour(&brick));
        let window = Window { brick, offset, before, after, pixels };
        let (parts, n) = raycast::render_window(frame, &settings, &tables, &voxels, &window)?;
        stats.merge(&n);
        image.add(&parts, camera.width(), &window, tint_rgb);
    }
    let pixels = image.finish(frame, &tables.lut);
    Ok((Image::from_associated(camera.width(), camera.height(), pixels), stats))
}

/// The ghost layers a brick needs around its cells: one for the filter (the corners of its
/// cells and the next), one more where gradients are taken (central differences), and the
/// step's reach more where a sample pairs with its neighbour across the face (isosurface
/// refinement, pre-integration, LMIP's fall).
pub(crate) fn ghost_layers(frame: &FrameContext<'_>) -> usize {
    let s = frame.settings;
    let gradients = s.shading.is_some()
        || matches!(s.mode, Mode::Iso(_))
        || matches!(s.mode, Mode::Dvr(super::Classification::TwoD(_)))
        || frame.transfer.gradient_opacity().is_some();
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

/// The pixels whose rays may meet `brick`'s owned box: the box of its corners' images, two
/// pixels wider, or the whole image where a corner is at or behind a perspective eye.
fn footprint(brick: &Brick, camera: &Camera, geometry: &Geometry) -> [usize; 4] {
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

    /// Adds the partial image of the next brick (behind those before), its pixels inside
    /// `window.pixels`; `tint` recolours it.
    fn add(&mut self, parts: &[Vec4], width: usize, window: &Window, tint: Option<Vec3>) {
        let [x0, y0, x1, y1] = window.pixels;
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
                        let a = acc[i];
                        acc[i] = a + (1.0 - a.w) * p;
                    }
                    Accumulator::Extreme(acc, max) => {
                        let (a, v) = (acc[i], p.x);
                        acc[i] = if a.is_nan() {
                            v
                        } else if v.is_nan() {
                            a
                        } else if *max {
                            a.max(v)
                        } else {
                            a.min(v)
                        };
                    }
                    Accumulator::Mean(acc) => {
                        // Kept as two f32 sums per pixel would lose digits: add in f64.
                        let parts = [acc[i], p];
                        let sum: f64 = parts.iter().map(|q| q.x as f64 + q.y as f64).sum();
                        let high = sum as f32;
                        acc[i] = Vec4::new(high, (sum - high as f64) as f32, acc[i].z + p.z, 0.0);
                    }
                    Accumulator::Local(acc) => acc[i].add(p),
                }
            }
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
