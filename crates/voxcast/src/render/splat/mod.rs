//! Splatting (Westover 1990) with the sheet buffer of Westover 1991.
//!
//! Object order: every voxel is classified through the TF (colour and opacity of its own
//! value, pre-classification) and, when shading is on, shaded with Blinn–Phong under the
//! headlight using the central-difference gradient at its centre. Voxels the TF makes fully
//! transparent are skipped ([`RenderStats::skipped`] counts them). Each remaining voxel is
//! projected ([`Camera::projector`]'s map) and its reconstruction kernel's footprint — the
//! Gaussian of [`footprint`] (σ = 0.6 voxels, radius 2 voxels) integrated along the ray — is
//! read from the [`FootprintTable`] over the footprint's ellipse in the image: one ellipse for
//! every voxel of an orthographic view, scaled with the depth (and turned with the voxel's own
//! ray) for a perspective one.
//!
//! **Sheets.** The voxels are visited in sheets, the slices perpendicular to the stack axis
//! ([`super::texture_slicing::stack_axis`], the principal axis of the view), front to back. Within a
//! sheet the footprints add into a sheet buffer (associated colour `Σ w·α'·C` and opacity
//! `Σ w·α'`, w the footprint weight); each finished sheet is composited over the image
//! ("over", front to back, [`FrontToBack`]), so the kernels of different sheets never mix
//! colours. The opacity is corrected for the sheets' distance along the ray,
//! `Δ = 1/|d_k|` world units for the voxel-space ray direction `d` (docs/conventions.md,
//! "Transfer functions": `α' = 1 − (1 − α)^(Δ/unit)`); in perspective each voxel uses its own
//! ray's Δ. The kernel sums to 1 over a sheet within 0.25 %, so a homogeneous interior gets the
//! ray caster's opacity per unit length. With [`Order::BackToFront`] the sheets go farthest
//! first over the background.
//!
//! **Bounds.** As for every strategy, the volume ends at the first and last voxel centres
//! (docs/conventions.md, "Grid"): a pixel takes a sheet only where its ray crosses the sheet
//! inside them, and each sheet is padded with copies of its border voxels (the samplers'
//! clamping) so that its footprints still sum to 1 up to the border. Along the stack axis the
//! sheets themselves end at the first and last voxel.
//!
//! **Early termination.** Pixels whose opacity has reached the threshold take no more
//! footprints; a tile whose pixels all have stops, and a voxel is shaded only when one of
//! its footprint's pixels still takes light.
//!
//! **Counts.** `rays` is the pixel count, `samples` the visible voxels splatted (into at least
//! one pixel still taking light), `skipped` the transparent ones, `terminated` the pixels that
//! reached the threshold. A voxel is counted once, by the tile under its projected centre
//! (clamped into the image).
//!
//! **Supported.** DVR with a post-classified 1D TF (here applied per voxel), gradient opacity,
//! shading, both orders, orthographic and perspective cameras. The step does not apply (the
//! sheets are one voxel apart). Refused ([`RenderError::Unsupported`]): the other modes,
//! pre-integrated and 2D TFs, clipping and cropping, the nearest filter (the kernel is the
//! filter), jitter and ray traversals.
//!
//! **Against ray casting.** Splatting reconstructs with a Gaussian wider than trilinear
//! interpolation and classifies before reconstructing, so thin features of a sharp TF differ;
//! `tests/strategy_splat.rs` states the measured RMSE and the tolerances.
//!
//! The image is split into fixed tiles rendered in parallel; each tile walks every sheet
//! over the voxels whose footprints can reach it, in a fixed order, so any thread count gives
//! the same image.

pub mod footprint;

use glam::{DMat3, DVec3, Vec3, Vec4};
use std::sync::atomic::{AtomicBool, Ordering};

pub use footprint::{FootprintTable, KERNEL_RADIUS, KERNEL_SIGMA};

use super::integrate::{StartCompositor, WorldGradient};
use super::texture_slicing::{render_tiles, stack_axis, TileRect};
use super::StrategyKind;
use super::{FrameContext, Limitation, Order, RenderError, RenderSettings, RenderStats};
use crate::classify::lut::{corrected_opacity, TransferLut};
use crate::classify::TransferFunction;
use crate::composite::{BackToFront, FrontToBack};
use crate::image::Image;
use crate::volume::{Geometry, Voxel};
use crate::with_voxels;
use footprint::Ellipse;

/// Tile side in pixels: the unit of parallel work.
const TILE: usize = 32;

/// Voxels of padding around each sheet: copies of the border voxels (the samplers' clamping),
/// so that a sheet's footprints sum to 1 right up to the bounds. A kernel of radius R reaches
/// a ray crossing the sheet up to R·|e| ≤ R·√3 voxels away in the plane.
const PAD: usize = 4;

/// Renders the frame by splatting (settings checked by the caller).
pub(crate) fn render(frame: &FrameContext<'_>) -> Result<(Image, RenderStats), RenderError> {
    let splatter = Splatter::new(frame)?;
    let (pixels, stats) = with_voxels!(frame.volume.data(), v => match frame.settings.order {
        Order::FrontToBack => splatter.run::<_, FrontToBack>(v, false),
        Order::BackToFront => splatter.run::<_, BackToFront>(v, true),
    })?;
    let camera = frame.camera;
    Ok((Image::from_associated(camera.width(), camera.height(), pixels), stats))
}

/// Perspective-only inputs.
#[derive(Debug, Clone, Copy)]
struct Eye {
    /// The eye in voxel space.
    voxel: DVec3,
    /// One pixel along the image's rows and columns at depth 1, voxel space.
    du: DVec3,
    dv: DVec3,
    /// `world_from_voxel` (linear part).
    world_from_voxel: DMat3,
}

/// One frame's fixed inputs.
struct Splatter<'a> {
    settings: &'a RenderSettings,
    tf: &'a TransferFunction,
    cancel: Option<&'a AtomicBool>,
    geometry: &'a Geometry,
    /// Opacity corrected for the reference sheet distance.
    lut: TransferLut,
    table: FootprintTable,
    /// The image size.
    size: [usize; 2],
    /// Stack axis, the two in-plane axes (increasing), and the front-to-back sense.
    axes: [usize; 3],
    increasing: bool,
    /// Homogeneous image position of a voxel-space point: `h = image_from_voxel·p + offset`;
    /// the pixel is `(h.x, h.y)` orthographic, `(h.x/h.z, h.y/h.z)` perspective.
    image_from_voxel: DMat3,
    offset: DVec3,
    voxel_from_image: DMat3,
    /// The footprint of an orthographic view, or of the view direction at depth 1.
    ellipse: Ellipse,
    eye: Option<Eye>,
    /// World distance between sheets along the central ray.
    reference: f64,
    /// Towards the light (the camera), world space; orthographic.
    light: Vec3,
    world_gradient: WorldGradient,
    min_gradient: f32,
}

type Rendered = Result<(Vec<Vec4>, RenderStats), RenderError>;

impl<'a> Splatter<'a> {
    fn new(frame: &FrameContext<'a>) -> Result<Splatter<'a>, RenderError> {
        let (camera, geometry) = (frame.camera, frame.geometry());
        let degenerate = || RenderError::Limited {
            strategy: StrategyKind::Splat,
            why: Limitation::DegenerateView,
        };
        let (axis, increasing) = stack_axis(geometry, camera);
        let (u, v) = match axis {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        // The projection is affine in homogeneous image coordinates; probe it around the
        // centre of the volume (in front of any orbit camera's eye).
        let projector = camera.projector();
        let perspective = camera.eye().is_some();
        let centre = geometry.voxel_from_world(geometry.world_center());
        let h = |p: DVec3| -> Result<DVec3, RenderError> {
            let q = projector.project(geometry.world_from_voxel(p)).ok_or_else(degenerate)?;
            Ok(if perspective { DVec3::new(q.x * q.z, q.y * q.z, q.z) } else { q })
        };
        let h0: DVec3 = h(centre)?;
        let cols: [DVec3; 3] =
            [h(centre + DVec3::X)? - h0, h(centre + DVec3::Y)? - h0, h(centre + DVec3::Z)? - h0];
        let image_from_voxel = DMat3::from_cols(cols[0], cols[1], cols[2]);
        let offset = h0 - image_from_voxel * centre;
        let voxel_from_image = image_from_voxel.inverse();
        if !voxel_from_image.is_finite() {
            return Err(degenerate());
        }
        // Pixel steps and the view direction in voxel space.
        let du = voxel_from_image * DVec3::X;
        let dv = voxel_from_image * DVec3::Y;
        let forward = geometry.voxel_from_world_linear() * camera.forward();
        let ellipse = Ellipse::new(du, dv, forward, axis).ok_or_else(degenerate)?;
        let eye = camera.eye().map(|e| Eye {
            voxel: geometry.voxel_from_world(e),
            du,
            dv,
            world_from_voxel: geometry.world_from_voxel_linear(),
        });
        let reference = 1.0 / forward[axis].abs();
        Ok(Splatter {
            settings: frame.settings,
            tf: frame.transfer,
            cancel: frame.cancel,
            geometry,
            lut: frame.lut(reference),
            table: FootprintTable::new(),
            size: [camera.width(), camera.height()],
            axes: [axis, u, v],
            increasing,
            image_from_voxel,
            offset,
            voxel_from_image,
            ellipse,
            eye,
            reference,
            light: (-camera.forward()).as_vec3(),
            world_gradient: frame.world_gradient,
            min_gradient: frame.min_gradient,
        })
    }

    fn run<T: Voxel, C: StartCompositor>(&self, data: &[T], reverse: bool) -> Rendered {
        render_tiles(self.size, TILE, self.cancel, |tile| self.tile::<T, C>(data, tile, reverse))
    }

    /// The voxel-space point of sheet `sheet` (voxel index along the stack axis) at in-plane
    /// indices `(u, v)` (outside the grid for the padding).
    #[inline(always)]
    fn point(&self, sheet: usize, u: isize, v: isize) -> DVec3 {
        let mut p = DVec3::ZERO;
        p[self.axes[0]] = sheet as f64;
        p[self.axes[1]] = u as f64;
        p[self.axes[2]] = v as f64;
        p
    }

    /// Sheet `s` of the stack in front-to-back order, as a voxel index.
    fn sheet(&self, s: usize) -> usize {
        let n = self.geometry.dims()[self.axes[0]];
        if self.increasing {
            s
        } else {
            n - 1 - s
        }
    }

    /// The in-plane index range of a sheet's voxels, padding included.
    fn extent(&self) -> [(isize, isize); 2] {
        let dims = self.geometry.dims();
        let pad = PAD as isize;
        [1, 2].map(|a| (-pad, dims[self.axes[a]] as isize - 1 + pad))
    }

    /// The largest footprint half extents (pixels) of the voxels of a sheet.
    fn margins(&self, sheet: usize) -> [f64; 2] {
        let Some(eye) = &self.eye else { return self.ellipse.half };
        // Depth and obliquity are largest at the sheet's corners (1/depth is convex, the
        // angle to the view quasi-convex over the sheet): bound each separately.
        let [(u0, u1), (v0, v1)] = self.extent();
        let (mut inv_depth, mut half) = (0.0f64, [0.0f64; 2]);
        for (u, v) in [(u0, v0), (u1, v0), (u0, v1), (u1, v1)] {
            let p = self.point(sheet, u, v);
            let depth = (self.image_from_voxel * p + self.offset).z;
            if depth <= 1e-12 {
                return [f64::INFINITY; 2];
            }
            inv_depth = inv_depth.max(1.0 / depth);
            if let Some(e) = Ellipse::new(eye.du, eye.dv, p - eye.voxel, self.axes[0]) {
                half = [half[0].max(e.half[0]), half[1].max(e.half[1])];
            }
        }
        half.map(|h| h * inv_depth * 1.001 + 1e-6)
    }

    /// Where the rays of the image cross `sheet`, in the sheet's in-plane voxel coordinates.
    fn sheet_map(&self, sheet: usize) -> SheetMap {
        let [a, u, v] = self.axes;
        let m = &self.voxel_from_image;
        let (ax, ay, d) = (m.x_axis, m.y_axis, m.z_axis);
        let k = sheet as f64;
        match &self.eye {
            // p = p0 + x·ax + y·ay + t·d, t where p[a] = k: affine in (x, y).
            None => {
                let p0 = -(*m * self.offset);
                let row = |c: usize| {
                    let r = d[c] / d[a];
                    DVec3::new(ax[c] - ax[a] * r, ay[c] - ay[a] * r, p0[c] + (k - p0[a]) * r)
                };
                SheetMap { u: row(u), v: row(v), w: DVec3::Z }
            }
            // p = eye + z·(x·ax + y·ay + d), z where p[a] = k: projective in (x, y), valid
            // where z > 0.
            Some(eye) => {
                let e = eye.voxel;
                let sign = if k - e[a] >= 0.0 { 1.0 } else { -1.0 };
                let den = DVec3::new(ax[a], ay[a], d[a]);
                let row =
                    |c: usize| sign * (e[c] * den + (k - e[a]) * DVec3::new(ax[c], ay[c], d[c]));
                SheetMap { u: row(u), v: row(v), w: sign * den }
            }
        }
    }

    /// The in-plane voxels of `sheet` whose centres project within `margin` of the tile.
    fn region(&self, tile: &TileRect, margin: [f64; 2], map: &SheetMap) -> Region {
        let extent = self.extent();
        let full = Region { corners: None, extent };
        if !(margin[0].is_finite() && margin[1].is_finite()) {
            return full;
        }
        let (x0, x1) = (tile.x0 as f64 - margin[0], (tile.x1 - 1) as f64 + margin[0]);
        let (y0, y1) = (tile.y0 as f64 - margin[1], (tile.y1 - 1) as f64 + margin[1]);
        let mut corners = [(0.0, 0.0); 4];
        for (corner, (x, y)) in corners.iter_mut().zip([(x0, y0), (x1, y0), (x1, y1), (x0, y1)]) {
            match map.at(x, y) {
                Some(c) => *corner = c,
                None => return full,
            }
        }
        Region { corners: Some(corners), extent }
    }

    /// One tile: every sheet front to back (or back to front), splatted and composited.
    fn tile<T: Voxel, C: StartCompositor>(
        &self,
        data: &[T],
        tile: TileRect,
        reverse: bool,
    ) -> Option<(Vec<Vec4>, RenderStats)> {
        let n = tile.len();
        let s = self.settings;
        let mut acc: Vec<C> =
            (0..n).map(|_| C::start(s.early_ray_termination, s.background)).collect();
        let mut buffer = SheetBuffer::new(n);
        let mut done = vec![false; n];
        let mut remaining = n;
        let mut stats = RenderStats { rays: n as u64, ..RenderStats::default() };
        let sheets = self.geometry.dims()[self.axes[0]];
        let [(u_lo, u_hi), (v_lo, v_hi)] = self.extent();
        let pad = PAD as f64;
        let bounds =
            [(u_lo as f64 + pad, u_hi as f64 - pad), (v_lo as f64 + pad, v_hi as f64 - pad)];
        for step in 0..sheets {
            if self.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                return None;
            }
            if remaining == 0 {
                break;
            }
            let sheet = self.sheet(if reverse { sheets - 1 - step } else { step });
            let map = self.sheet_map(sheet);
            let margin = self.margins(sheet);
            let region = self.region(&tile, margin, &map);
            let mut splat =
                Splat { data, tile, done: &done, buffer: &mut buffer, stats: &mut stats };
            for v in region.rows() {
                let Some((u0, u1)) = region.row(v) else { continue };
                for u in u0..=u1 {
                    self.splat_voxel(&mut splat, sheet, u, v, margin);
                }
            }
            let Some([bx0, by0, bx1, by1]) = buffer.touched.take() else { continue };
            // The volume ends at the first and last voxel centres (docs/conventions.md,
            // "Grid"): a pixel takes the sheet only where its ray crosses the sheet inside
            // them. Skip the test where the whole box is inside (the map is projective, so its
            // corners decide).
            let inside = |x: usize, y: usize| {
                map.at((tile.x0 + x) as f64, (tile.y0 + y) as f64).is_some_and(|(u, v)| {
                    let eps = 1e-6;
                    u >= bounds[0].0 - eps
                        && u <= bounds[0].1 + eps
                        && v >= bounds[1].0 - eps
                        && v <= bounds[1].1 + eps
                })
            };
            let all_inside =
                inside(bx0, by0) && inside(bx1, by0) && inside(bx0, by1) && inside(bx1, by1);
            // Composite the finished sheet over the image, nearest sheet first.
            let w = tile.width();
            for y in by0..=by1 {
                for x in bx0..=bx1 {
                    let p = y * w + x;
                    let a = buffer.alpha[p];
                    if a <= 0.0 {
                        continue;
                    }
                    let rgb = buffer.color[p] / a;
                    buffer.alpha[p] = 0.0;
                    buffer.color[p] = Vec3::ZERO;
                    if !all_inside && !inside(x, y) {
                        continue;
                    }
                    if acc[p].add(rgb, a.min(1.0)).is_break() && !done[p] {
                        done[p] = true;
                        remaining -= 1;
                        stats.terminated += 1;
                    }
                }
            }
        }
        Some((acc.into_iter().map(|c| c.finish(s.background)).collect(), stats))
    }

    /// Classifies voxel `(u, v)` of `sheet` and adds its footprint to the sheet buffer over
    /// the tile's pixels that still take light. Voxels of the padding take the value of the
    /// nearest voxel of the grid (the samplers' clamping) and are not counted.
    #[inline(always)]
    fn splat_voxel<T: Voxel>(
        &self,
        splat: &mut Splat<'_, T>,
        sheet: usize,
        u: isize,
        v: isize,
        margin: [f64; 2],
    ) {
        let tile = splat.tile;
        let p = self.point(sheet, u, v);
        let h = self.image_from_voxel * p + self.offset;
        let (xc, yc) = match self.eye {
            None => (h.x, h.y),
            Some(_) if h.z > 1e-12 => (h.x / h.z, h.y / h.z),
            Some(_) => return,
        };
        let (x0, x1) = (tile.x0 as f64, (tile.x1 - 1) as f64);
        let (y0, y1) = (tile.y0 as f64, (tile.y1 - 1) as f64);
        if xc < x0 - margin[0] || xc > x1 + margin[0] || yc < y0 - margin[1] || yc > y1 + margin[1]
        {
            return;
        }
        let dims = self.geometry.dims();
        let [a, ua, va] = self.axes;
        let real = u >= 0 && v >= 0 && (u as usize) < dims[ua] && (v as usize) < dims[va];
        // The tile under the projected centre counts the voxel.
        let clamp = |c: f64, n: usize| c.round().clamp(0.0, (n - 1) as f64);
        let (ox, oy) = (clamp(xc, self.size[0]), clamp(yc, self.size[1]));
        let owner = real && ox >= x0 && ox <= x1 && oy >= y0 && oy <= y1;
        let mut c = [0usize; 3];
        c[a] = sheet;
        c[ua] = u.clamp(0, dims[ua] as isize - 1) as usize;
        c[va] = v.clamp(0, dims[va] as isize - 1) as usize;
        let [i, j, k] = c;
        let value = splat.data[i + dims[0] * (j + dims[1] * k)].to_f32();
        let classified = self.lut.lookup(value);
        if classified.w <= 0.0 {
            splat.stats.skipped += u64::from(owner);
            return;
        }
        // The footprint, the opacity for this voxel's sheet distance and the light.
        let (ellipse, mut alpha, light) = match &self.eye {
            None => (self.ellipse, classified.w, self.light),
            Some(eye) => {
                let d = p - eye.voxel;
                let Some(e) = Ellipse::new(eye.du, eye.dv, d, a) else { return };
                let world = eye.world_from_voxel * d;
                let distance = world.length() / d[a].abs();
                let alpha = corrected_opacity(classified.w, distance / self.reference);
                (e.scaled(h.z), alpha, (-world.normalize()).as_vec3())
            }
        };
        let xa = (xc - ellipse.half[0]).ceil().max(x0);
        let xb = (xc + ellipse.half[0]).floor().min(x1);
        let ya = (yc - ellipse.half[1]).ceil().max(y0);
        let yb = (yc + ellipse.half[1]).floor().min(y1);
        if xa > xb || ya > yb {
            return;
        }
        let mut gradient = None;
        if let Some(g) = self.tf.gradient_opacity() {
            let grad = self.gradient(splat.data, i, j, k);
            alpha *= g.factor_at(grad.length() as f64);
            if alpha <= 0.0 {
                return;
            }
            gradient = Some(grad);
        }
        // Shaded once, on the first pixel that takes this voxel's light.
        let mut rgb: Option<Vec3> = None;
        let r2_max = (KERNEL_RADIUS * KERNEL_RADIUS) as f32;
        let weight = alpha * ellipse.scale;
        let w = tile.width();
        let (xa, xb, ya, yb) = (xa as usize, xb as usize, ya as usize, yb as usize);
        for y in ya..=yb {
            let dy = (y as f64 - yc) as f32;
            let row = (y - tile.y0) * w;
            for x in xa..=xb {
                let q = row + x - tile.x0;
                if splat.done[q] {
                    continue;
                }
                let r2 = ellipse.distance2((x as f64 - xc) as f32, dy);
                if r2 >= r2_max {
                    continue;
                }
                let f = self.table.at(r2) * weight;
                let c = *rgb.get_or_insert_with(|| {
                    self.shade(splat.data, [i, j, k], classified.truncate(), gradient, light)
                });
                splat.buffer.add(q, x - tile.x0, y - tile.y0, c * f, f);
            }
        }
        splat.stats.samples += u64::from(owner && rgb.is_some());
    }

    /// The voxel's colour under the headlight (unchanged without shading or where the
    /// gradient vanishes).
    fn shade<T: Voxel>(
        &self,
        data: &[T],
        [i, j, k]: [usize; 3],
        rgb: Vec3,
        gradient: Option<Vec3>,
        light: Vec3,
    ) -> Vec3 {
        let Some(shading) = &self.settings.shading else { return rgb };
        let g = gradient.unwrap_or_else(|| self.gradient(data, i, j, k));
        let m = g.length();
        if m > self.min_gradient {
            shading.shade(rgb, g / m, light)
        } else {
            rgb
        }
    }

    /// The world gradient at voxel (i, j, k): central differences of the voxel values with
    /// the spacing, one-sided at the border, zero along an axis of one voxel (the samplers'
    /// rule, `crate::sample`).
    fn gradient<T: Voxel>(&self, data: &[T], i: usize, j: usize, k: usize) -> Vec3 {
        let dims = self.geometry.dims();
        let spacing = self.geometry.spacing();
        let at = |p: [usize; 3]| data[p[0] + dims[0] * (p[1] + dims[1] * p[2])].to_f32();
        let c = [i, j, k];
        let mut g = [0.0f32; 3];
        for (axis, out) in g.iter_mut().enumerate() {
            let n = dims[axis];
            if n == 1 {
                continue;
            }
            let (lo, hi) = (c[axis].saturating_sub(1), (c[axis] + 1).min(n - 1));
            let (mut a, mut b) = (c, c);
            a[axis] = lo;
            b[axis] = hi;
            *out = (at(b) - at(a)) / ((hi - lo) as f64 * spacing[axis]) as f32;
        }
        self.world_gradient.0 * Vec3::from(g)
    }
}

/// Where the rays of the image cross one sheet: `(u, v) = (U·h, V·h) / (W·h)` for
/// `h = (x, y, 1)`, defined where `W·h > 0` (in front of a perspective eye).
#[derive(Debug, Clone, Copy)]
struct SheetMap {
    u: DVec3,
    v: DVec3,
    w: DVec3,
}

impl SheetMap {
    #[inline(always)]
    fn at(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        let h = DVec3::new(x, y, 1.0);
        let w = self.w.dot(h);
        (w > 1e-12).then(|| (self.u.dot(h) / w, self.v.dot(h) / w))
    }
}

/// What one voxel's splat needs from its tile.
struct Splat<'s, T> {
    data: &'s [T],
    tile: TileRect,
    done: &'s [bool],
    buffer: &'s mut SheetBuffer,
    stats: &'s mut RenderStats,
}

/// The sheet buffer of one tile: the sum of the current sheet's footprints.
struct SheetBuffer {
    /// Associated colour `Σ w·α'·C`.
    color: Vec<Vec3>,
    /// Opacity `Σ w·α'`.
    alpha: Vec<f32>,
    /// Tile-relative box `[x0, y0, x1, y1]` (inclusive) of the pixels written.
    touched: Option<[usize; 4]>,
}

impl SheetBuffer {
    fn new(n: usize) -> SheetBuffer {
        SheetBuffer { color: vec![Vec3::ZERO; n], alpha: vec![0.0; n], touched: None }
    }

    #[inline(always)]
    fn add(&mut self, p: usize, x: usize, y: usize, color: Vec3, alpha: f32) {
        self.color[p] += color;
        self.alpha[p] += alpha;
        self.touched = Some(match self.touched {
            None => [x, y, x, y],
            Some([x0, y0, x1, y1]) => [x0.min(x), y0.min(y), x1.max(x), y1.max(y)],
        });
    }
}

/// The in-plane voxels of a sheet to visit for a tile: those inside the preimage of the tile
/// (widened by the footprint), a convex quadrilateral in the sheet's `(u, v)` plane, within
/// the sheet's extent (padding included).
struct Region {
    /// `None`: the whole sheet.
    corners: Option<[(f64, f64); 4]>,
    /// Inclusive index ranges of u and v.
    extent: [(isize, isize); 2],
}

impl Region {
    /// The rows `v` to visit.
    fn rows(&self) -> std::ops::RangeInclusive<isize> {
        let (v0, v1) = self.extent[1];
        let Some(c) = &self.corners else { return v0..=v1 };
        let lo = c.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        let hi = c.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
        let lo = ((lo - 1e-6).ceil().max(v0 as f64)) as isize;
        let hi = ((hi + 1e-6).floor().min(v1 as f64)) as isize;
        lo..=hi
    }

    /// The inclusive range of `u` on row `v`, `None` when it is empty.
    fn row(&self, v: isize) -> Option<(isize, isize)> {
        let (u0, u1) = self.extent[0];
        let Some(c) = &self.corners else { return Some((u0, u1)) };
        let v = v as f64;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for e in 0..4 {
            let (a, b) = (c[e], c[(e + 1) % 4]);
            let (va, vb) = (a.1.min(b.1), a.1.max(b.1));
            if v < va - 1e-6 || v > vb + 1e-6 {
                continue;
            }
            if vb - va < 1e-12 {
                lo = lo.min(a.0.min(b.0));
                hi = hi.max(a.0.max(b.0));
            } else {
                let t = ((v - a.1) / (b.1 - a.1)).clamp(0.0, 1.0);
                let u = a.0 + t * (b.0 - a.0);
                lo = lo.min(u);
                hi = hi.max(u);
            }
        }
        let lo = (lo - 1e-6).ceil().max(u0 as f64);
        let hi = (hi + 1e-6).floor().min(u1 as f64);
        (lo <= hi).then_some((lo as isize, hi as isize))
    }
}
