//! Reslicing: one plane through the volume, trilinearly interpolated onto a 2D grid of pixels
//! (what `voxcast slice` writes; VTK calls it reslicing). Not to be confused with `Mode::Slice`,
//! the plane shown in its 3D place in a rendered frame, nor with the texture-slicing
//! strategies (slice2d, slice3d).
//!
//! Two kinds of plane ([`SlicePlane`]):
//! - **Axis**: voxel plane `index` across `axis`, in array order as the axis views
//!   (docs/conventions.md, "Axis views") — across z the image is `[row j][column i]`, across y
//!   `[row k][column i]`, across x `[row k][column j]`, row 0 at the top. Without a size there
//!   is one pixel per voxel with pixel centres on voxel centres, so the slice *is* the voxel
//!   plane; a size stretches the same extent (voxel −½ to n − ½) over the pixels, as
//!   `Camera::axis_view` does.
//! - **Oblique**: the plane through `origin` with `normal`, both in world coordinates. The
//!   in-plane basis is chosen deterministically: with n̂ the unit normal, the world axis
//!   along which |n̂| is largest is dropped (the first of equals), and the two others, in
//!   the order x, y, z, are projected onto the plane and made orthonormal (Gram–Schmidt):
//!   `u` first, then `v`. Columns run along +u, rows (downwards) along +v; so a normal along
//!   +z gives columns x and rows y, +y gives (x, z) and +x gives (y, z) — the axis slices'
//!   layout. The image covers the bounding rectangle (in u, v) of the polygon where the
//!   plane cuts the bounds, centred on it; pixels are `spacing_px` world units apart
//!   (default: the smallest voxel spacing), or fit `size` when only a size is given.
//!
//! Values come from [`Trilinear`] (the renderer's interpolator); a pixel whose centre lies
//! outside the bounds (first voxel centre to last) has no value and shows the background.
//! Colouring: [`Slice::window_level`] (radiology's window/level, grey) or
//! [`Slice::classify`] (a transfer function's colour with its opacity over the background).

use glam::{DMat3, DVec3, Vec3, Vec4};
use thiserror::Error;

use crate::camera::MAX_IMAGE_SIDE;
use crate::classify::TransferFunction;
use crate::composite::Background;
use crate::sample::{Sampler, Trilinear, VoxelGrid};
use crate::volume::Geometry;
use crate::{with_voxels, Image, Volume};

/// Points this far (in voxels) outside the bounds still count as inside (rounding).
const BOUNDS_TOLERANCE: f64 = 1e-6;

/// A voxel axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SliceAxis {
    /// i.
    X,
    /// j.
    Y,
    /// k.
    Z,
}

impl SliceAxis {
    /// 0, 1 or 2.
    pub fn index(self) -> usize {
        self as usize
    }
    /// The voxel axes along the image's columns and rows: z → (i, j), y → (i, k), x → (j, k).
    pub fn image_axes(self) -> (usize, usize) {
        match self {
            SliceAxis::X => (1, 2),
            SliceAxis::Y => (0, 2),
            SliceAxis::Z => (0, 1),
        }
    }
}

crate::choice::choice!(SliceAxis, "axis", [
    SliceAxis::X => "x" | "i",
    SliceAxis::Y => "y" | "j",
    SliceAxis::Z => "z" | "k",
]);

/// A cutting plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SlicePlane {
    /// The voxel plane `index` across `axis`.
    Axis {
        /// The axis the plane is perpendicular to.
        axis: SliceAxis,
        /// The voxel index along it.
        index: usize,
    },
    /// The plane through `origin` perpendicular to `normal` (world coordinates).
    Oblique {
        /// A point of the plane.
        origin: DVec3,
        /// The plane's normal (need not be unit length; must not be zero).
        normal: DVec3,
    },
}

/// The pixel grid of a slice.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SliceOptions {
    /// Width and height in pixels.
    pub size: Option<(usize, usize)>,
    /// Distance between pixel centres in world units (oblique planes only).
    pub spacing_px: Option<f64>,
}

/// What is wrong with a slice request.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SliceError {
    /// The normal is zero or not finite.
    #[error("the plane's normal {0:?} must be finite and not zero")]
    BadNormal([f64; 3]),
    /// The origin is not finite.
    #[error("the plane's origin {0:?} must be finite")]
    BadOrigin([f64; 3]),
    /// An axis slice beyond the volume.
    #[error("slice index {index} is out of range: the volume has {len} voxels along {axis:?}")]
    IndexOutOfRange {
        /// The axis.
        axis: SliceAxis,
        /// The index asked for.
        index: usize,
        /// Voxels along the axis.
        len: usize,
    },
    /// The plane does not meet the volume's bounds.
    #[error("the plane misses the volume")]
    MissesVolume,
    /// An image side of zero or beyond the limit.
    #[error("slice size {0}x{1} must be between 1 and {MAX_IMAGE_SIDE} on each side")]
    BadSize(usize, usize),
    /// A pixel spacing that is not finite and positive.
    #[error("pixel spacing {0} must be finite and positive")]
    BadSpacing(f64),
    /// A pixel spacing for an axis slice.
    #[error("a pixel spacing applies to oblique planes only (axis slices take an image size)")]
    SpacingOnAxisSlice,
    /// A window that is not finite and positive, or a level that is not finite.
    #[error("window {window} must be finite and positive and level {level} finite")]
    BadWindow {
        /// The window width.
        window: f64,
        /// The level.
        level: f64,
    },
}

/// A slice: interpolated values on a grid of pixels, `None` outside the volume.
#[derive(Debug, Clone, PartialEq)]
pub struct Slice {
    width: usize,
    height: usize,
    values: Vec<Option<f32>>,
    corner_world: DVec3,
    du_world: DVec3,
    dv_world: DVec3,
}

impl Slice {
    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }
    /// The value at pixel (x, y), `None` outside the volume.
    pub fn value(&self, x: usize, y: usize) -> Option<f32> {
        self.values[y * self.width + x]
    }
    /// All values, row-major.
    pub fn values(&self) -> &[Option<f32>] {
        &self.values
    }
    /// World position of the centre of pixel (x, y).
    pub fn world_position(&self, x: usize, y: usize) -> DVec3 {
        self.corner_world + x as f64 * self.du_world + y as f64 * self.dv_world
    }

    /// Grey by window/level: `v ↦ clamp((v − (L − W/2))/W, 0, 1)`, opaque; outside pixels
    /// show the background.
    pub fn window_level(
        &self,
        window: f64,
        level: f64,
        background: Background,
    ) -> Result<Image, SliceError> {
        if !(window.is_finite() && window > 0.0 && level.is_finite()) {
            return Err(SliceError::BadWindow { window, level });
        }
        let lo = level - 0.5 * window;
        Ok(self.colour(background, |v| {
            let g = ((v as f64 - lo) / window).clamp(0.0, 1.0) as f32;
            Vec4::new(g, g, g, 1.0)
        }))
    }

    /// Colour `C(v)` with the TF's opacity `α(v)` (as is, no step correction) over the
    /// background; outside pixels show the background.
    pub fn classify(&self, tf: &TransferFunction, background: Background) -> Image {
        self.colour(background, |v| {
            Vec3::from(tf.color_at(v as f64)).extend(tf.opacity_at(v as f64))
        })
    }

    /// Straight colour per value, composited over the background.
    fn colour(&self, background: Background, rgba: impl Fn(f32) -> Vec4) -> Image {
        let bg = background.rgba();
        let pixels = self
            .values
            .iter()
            .map(|v| match v {
                None => bg,
                Some(v) => {
                    let c = rgba(*v);
                    (c.truncate() * c.w).extend(c.w) + (1.0 - c.w) * bg
                }
            })
            .collect();
        Image::from_associated(self.width, self.height, pixels)
    }
}

/// A pixel grid in voxel space: pixel (x, y) is at `corner + x·du + y·dv`.
struct Frame {
    width: usize,
    height: usize,
    corner: DVec3,
    du: DVec3,
    dv: DVec3,
}

/// Extracts the slice of `volume` on `plane`.
pub fn extract_slice(
    volume: &Volume,
    plane: &SlicePlane,
    options: &SliceOptions,
) -> Result<Slice, SliceError> {
    let g = volume.geometry();
    let frame = match *plane {
        SlicePlane::Axis { axis, index } => axis_frame(g, axis, index, options)?,
        SlicePlane::Oblique { origin, normal } => oblique_frame(g, origin, normal, options)?,
    };
    let values =
        with_voxels!(volume.data(), v => sample(&Trilinear(VoxelGrid::new(v, g)), g, &frame));
    let m = g.world_from_voxel_linear();
    Ok(Slice {
        width: frame.width,
        height: frame.height,
        values,
        corner_world: g.world_from_voxel(frame.corner),
        du_world: m * frame.du,
        dv_world: m * frame.dv,
    })
}

fn sample<S: Sampler>(sampler: &S, g: &Geometry, f: &Frame) -> Vec<Option<f32>> {
    let hi = g.dims().map(|n| (n - 1) as f64 + BOUNDS_TOLERANCE);
    let inside = |p: DVec3| (0..3).all(|a| p[a] >= -BOUNDS_TOLERANCE && p[a] <= hi[a]);
    let mut out = Vec::with_capacity(f.width * f.height);
    for y in 0..f.height {
        for x in 0..f.width {
            let p = f.corner + x as f64 * f.du + y as f64 * f.dv;
            out.push(inside(p).then(|| sampler.value(p.as_vec3())));
        }
    }
    out
}

fn check_size(w: usize, h: usize) -> Result<(), SliceError> {
    if w == 0 || h == 0 || w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE {
        return Err(SliceError::BadSize(w, h));
    }
    Ok(())
}

fn axis_frame(
    g: &Geometry,
    axis: SliceAxis,
    index: usize,
    o: &SliceOptions,
) -> Result<Frame, SliceError> {
    let dims = g.dims();
    if index >= dims[axis.index()] {
        return Err(SliceError::IndexOutOfRange { axis, index, len: dims[axis.index()] });
    }
    if o.spacing_px.is_some() {
        return Err(SliceError::SpacingOnAxisSlice);
    }
    let (col, row) = axis.image_axes();
    let (width, height) = o.size.unwrap_or((dims[col], dims[row]));
    check_size(width, height)?;
    let unit = |a: usize| DVec3::AXES[a];
    // Pixel centre x ↦ (x + ½)·n/W − ½ along the column axis (exactly x when W = n).
    let (su, sv) = (dims[col] as f64 / width as f64, dims[row] as f64 / height as f64);
    let mut corner = (0.5 * su - 0.5) * unit(col) + (0.5 * sv - 0.5) * unit(row);
    corner[axis.index()] = index as f64;
    Ok(Frame { width, height, corner, du: su * unit(col), dv: sv * unit(row) })
}

/// The orthonormal in-plane basis (u, v) of a unit normal (see the module documentation).
pub fn plane_basis(normal: DVec3) -> (DVec3, DVec3) {
    let a = normal.abs();
    let drop = if a.x >= a.y && a.x >= a.z {
        0
    } else if a.y >= a.z {
        1
    } else {
        2
    };
    let mut kept = (0..3).filter(|&i| i != drop).map(|i| DVec3::AXES[i]);
    let (e1, e2) = (kept.next().unwrap(), kept.next().unwrap());
    let u = (e1 - e1.dot(normal) * normal).normalize();
    let v = (e2 - e2.dot(normal) * normal - e2.dot(u) * u).normalize();
    (u, v)
}

/// The points where the plane cuts the edges of the bounds (and corners on it), world space.
fn section(g: &Geometry, origin: DVec3, n: DVec3) -> Vec<DVec3> {
    let corners = g.world_corners();
    let scale = g.bounding_radius().max(1.0);
    let d: Vec<f64> = corners.iter().map(|c| (*c - origin).dot(n)).collect();
    let on = |x: f64| x.abs() <= 1e-12 * scale;
    let mut points: Vec<DVec3> = (0..8).filter(|&c| on(d[c])).map(|c| corners[c]).collect();
    for a in 0..8 {
        for axis in 0..3 {
            let b = a | 1 << axis;
            if b == a || on(d[a]) || on(d[b]) || (d[a] > 0.0) == (d[b] > 0.0) {
                continue;
            }
            let t = d[a] / (d[a] - d[b]);
            points.push(corners[a] + t * (corners[b] - corners[a]));
        }
    }
    points
}

fn oblique_frame(
    g: &Geometry,
    origin: DVec3,
    normal: DVec3,
    o: &SliceOptions,
) -> Result<Frame, SliceError> {
    if !origin.is_finite() {
        return Err(SliceError::BadOrigin(origin.to_array()));
    }
    let n = normal.try_normalize().ok_or(SliceError::BadNormal(normal.to_array()))?;
    if let Some(s) = o.spacing_px.filter(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(SliceError::BadSpacing(s));
    }
    let points = section(g, origin, n);
    if points.is_empty() {
        return Err(SliceError::MissesVolume);
    }
    let (u, v) = plane_basis(n);
    let uv: Vec<(f64, f64)> =
        points.iter().map(|p| ((*p - origin).dot(u), (*p - origin).dot(v))).collect();
    let (u0, u1) =
        uv.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.0), b.max(p.0)));
    let (v0, v1) =
        uv.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
    let (ext_u, ext_v) = (u1 - u0, v1 - v0);
    let count = |ext: f64, s: f64| (ext / s + 1e-9).floor() as usize + 1;
    let (s, (width, height)) = match (o.size, o.spacing_px) {
        (Some(size), Some(s)) => (s, size),
        (Some((w, h)), None) => {
            let s = (ext_u / w as f64).max(ext_v / h as f64);
            (if s > 0.0 { s } else { g.min_spacing() }, (w, h))
        }
        (None, s) => {
            let s = s.unwrap_or_else(|| g.min_spacing());
            let (w, h) = (count(ext_u, s), count(ext_v, s));
            if w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE {
                return Err(SliceError::BadSize(w, h));
            }
            (s, (w, h))
        }
    };
    check_size(width, height)?;
    let centre = origin + 0.5 * (u0 + u1) * u + 0.5 * (v0 + v1) * v;
    let corner_world =
        centre + (0.5 - 0.5 * width as f64) * s * u + (0.5 - 0.5 * height as f64) * s * v;
    let to_voxel: DMat3 = g.voxel_from_world_linear();
    Ok(Frame {
        width,
        height,
        corner: g.voxel_from_world(corner_world),
        du: to_voxel * (s * u),
        dv: to_voxel * (s * v),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_follows_the_axis_views() {
        assert_eq!(plane_basis(DVec3::Z), (DVec3::X, DVec3::Y));
        assert_eq!(plane_basis(DVec3::Y), (DVec3::X, DVec3::Z));
        assert_eq!(plane_basis(DVec3::NEG_X), (DVec3::Y, DVec3::Z));
        let n = DVec3::new(1.0, 2.0, 3.0).normalize();
        let (u, v) = plane_basis(n);
        assert!(u.dot(n).abs() < 1e-12 && v.dot(n).abs() < 1e-12 && u.dot(v).abs() < 1e-12);
        assert!((u.length() - 1.0).abs() < 1e-12 && (v.length() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn window_level_is_the_radiology_ramp() {
        let g = Geometry::new([3, 1, 1]).unwrap();
        let v = Volume::new(g, crate::VoxelData::F32(vec![0.0, 50.0, 100.0].into())).unwrap();
        let plane = SlicePlane::Axis { axis: SliceAxis::Z, index: 0 };
        let s = extract_slice(&v, &plane, &SliceOptions::default()).unwrap();
        let img = s.window_level(40.0, 40.0, Background::Transparent).unwrap();
        // L − W/2 = 20: 0 ↦ 0, 50 ↦ 0.75, 100 ↦ 1.
        let grey: Vec<f32> = (0..3).map(|x| img.pixel(x, 0).x).collect();
        assert_eq!(grey, vec![0.0, 0.75, 1.0]);
        assert!(s.window_level(0.0, 1.0, Background::Transparent).is_err());
    }
}
