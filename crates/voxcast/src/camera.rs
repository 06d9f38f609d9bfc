//! Cameras: orthographic and perspective rays per pixel, in world space.
//!
//! Two ways to build one (docs/conventions.md, "Axis views" and "Orbit views"):
//! - [`Camera::axis_view`]: an orthographic projection along a voxel axis in array order,
//!   one pixel per voxel by default, pixel centres on voxel centres.
//! - [`Camera::orbit`]: VTK's camera — focal point at the centre of the bounds, starting on
//!   the +z side looking down −z with +y up, then azimuth about view-up and elevation about
//!   the camera's right axis; the default framing fits the bounding sphere.

use crate::choice::choice;
use glam::{DMat4, DVec3, DVec4};
use thiserror::Error;

use crate::volume::Geometry;

/// The largest image side a camera may have.
pub const MAX_IMAGE_SIDE: usize = 16384;

/// A ray in world space: `origin + t·dir`, `dir` of unit length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// Start point; t is measured from here.
    pub origin: DVec3,
    /// Unit direction.
    pub dir: DVec3,
}

/// What is wrong with a camera request.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CameraError {
    /// Width or height is zero or above [`MAX_IMAGE_SIDE`].
    #[error("image size {0}x{1} must be between 1x1 and {MAX_IMAGE_SIDE}x{MAX_IMAGE_SIDE}")]
    BadSize(usize, usize),
    /// Dolly is not a positive finite number up to [`MAX_DOLLY`].
    #[error("dolly {0} must be positive and at most {MAX_DOLLY}")]
    BadDolly(f64),
    /// Zoom is not a positive finite number.
    #[error("zoom {0} must be positive")]
    BadZoom(f64),
    /// Field of view outside (0, 180) degrees.
    #[error("field of view {0} must be between 0 and 180 degrees")]
    BadFov(f64),
    /// A non-finite angle.
    #[error("camera angles must be finite")]
    BadAngle,
    /// A pan that is not finite or moves the focal point absurdly far.
    #[error("pan {0:?} must be finite and within ±{MAX_PAN} radii")]
    BadPan([f64; 2]),
}

/// The largest dolly: the eye no nearer the focal point than a thousandth of its distance.
pub const MAX_DOLLY: f64 = 1000.0;

/// The largest pan, in bounding radii.
pub const MAX_PAN: f64 = 100.0;

/// Orthographic or perspective.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Projection {
    /// Parallel rays.
    #[default]
    Orthographic,
    /// Rays from the eye.
    Perspective,
}

choice!(Projection, "projection", [
    Projection::Orthographic => "orthographic" | "ortho" | "parallel",
    Projection::Perspective => "perspective",
]);

/// An axis view: along a voxel axis, `+` in increasing index order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AxisView {
    /// Along +i.
    X,
    /// Along +j.
    Y,
    /// Along +k.
    Z,
    /// Along −i.
    NegX,
    /// Along −j.
    NegY,
    /// Along −k.
    NegZ,
}

choice!(AxisView, "view", [
    AxisView::X => "x" | "+x",
    AxisView::Y => "y" | "+y",
    AxisView::Z => "z" | "+z",
    AxisView::NegX => "-x",
    AxisView::NegY => "-y",
    AxisView::NegZ => "-z",
]);

impl AxisView {
    /// The axis rays run along (0, 1, 2) and whether they run towards decreasing index.
    pub fn axis(self) -> (usize, bool) {
        match self {
            AxisView::X => (0, false),
            AxisView::Y => (1, false),
            AxisView::Z => (2, false),
            AxisView::NegX => (0, true),
            AxisView::NegY => (1, true),
            AxisView::NegZ => (2, true),
        }
    }

    /// The voxel axes along the image's columns and rows: z → (i, j), y → (i, k), x → (j, k).
    pub fn image_axes(self) -> (usize, usize) {
        match self.axis().0 {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        }
    }
}

/// The orbit parameters of a VTK-style camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Orbit {
    /// Degrees about the view-up axis.
    pub azimuth: f64,
    /// Degrees about the camera's right axis.
    pub elevation: f64,
    /// Degrees about the direction of projection.
    pub roll: f64,
    /// Magnification: orthographic half-height R/zoom; perspective view angle fov/zoom.
    pub zoom: f64,
    /// Vertical field of view in degrees (perspective).
    pub fov: f64,
    /// Orthographic or perspective.
    pub projection: Projection,
    /// Pan: the focal point moved along the camera's right and up axes, in bounding-sphere
    /// radii (so `[0.5, 0]` moves the view half a radius to the right).
    pub pan: [f64; 2],
    /// Dolly (VTK's `Dolly`): the camera moves towards the focal point to 1/dolly of its
    /// distance, the view angle kept, so a dolly above about 3 puts a perspective eye inside
    /// the volume (fly-throughs); an orthographic image keeps its extent, its rays starting
    /// nearer (what lies behind their start is not seen).
    pub dolly: f64,
}

impl Default for Orbit {
    fn default() -> Self {
        Orbit {
            azimuth: 0.0,
            elevation: 0.0,
            roll: 0.0,
            zoom: 1.0,
            fov: 30.0,
            projection: Projection::Orthographic,
            pan: [0.0, 0.0],
            dolly: 1.0,
        }
    }
}

/// A camera: an image size and a map from pixel to ray.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    width: usize,
    height: usize,
    kind: Kind,
}

/// An orthographic camera's pixel grid (see [`Camera::parallel_grid`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParallelGrid {
    /// Where pixel (0, 0)'s ray starts (behind the volume).
    pub corner: DVec3,
    /// From one pixel to the next along a row, world units.
    pub du: DVec3,
    /// From one row to the next (downwards in the image), world units.
    pub dv: DVec3,
    /// The rays' unit direction.
    pub dir: DVec3,
}

/// World point → image position, precomputed from a camera ([`Camera::projector`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projector {
    inverse: glam::DMat3,
    base: DVec3,
    perspective: bool,
}

impl Projector {
    /// `(x, y, depth)`: the continuous pixel position of `p` (pixel centres at the integers,
    /// so pixel (x, y)'s ray passes exactly through it) and its depth — the ray parameter t
    /// (world distance from the ray origin) for an orthographic camera, and the distance
    /// along the view relative to the image plane (1 on it) for a perspective one. `None`
    /// for a point at or behind a perspective eye.
    #[inline]
    pub fn project(&self, p: DVec3) -> Option<DVec3> {
        let q = self.inverse * (p - self.base);
        if !self.perspective {
            return Some(q);
        }
        (q.z > 1e-12).then(|| DVec3::new(q.x / q.z, q.y / q.z, q.z))
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Kind {
    /// Ray of pixel (x, y): origin `corner + x·du + y·dv`, direction `dir`.
    Parallel { corner: DVec3, du: DVec3, dv: DVec3, dir: DVec3 },
    /// Ray of pixel (x, y): from `eye` through `center + (x+½)·du + (y+½)·dv`.
    Pinhole { eye: DVec3, corner: DVec3, du: DVec3, dv: DVec3 },
}

fn check_size(width: usize, height: usize) -> Result<(), CameraError> {
    if width == 0 || height == 0 || width > MAX_IMAGE_SIDE || height > MAX_IMAGE_SIDE {
        return Err(CameraError::BadSize(width, height));
    }
    Ok(())
}

impl Camera {
    /// Image width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Image height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The projection this camera makes.
    pub fn projection(&self) -> Projection {
        match self.kind {
            Kind::Parallel { .. } => Projection::Orthographic,
            Kind::Pinhole { .. } => Projection::Perspective,
        }
    }

    /// For an orthographic camera, its pixel grid: pixel (x, y)'s ray starts at
    /// `corner + x·du + y·dv` and runs along `dir`. `None` for a perspective camera.
    pub fn parallel_grid(&self) -> Option<ParallelGrid> {
        match self.kind {
            Kind::Parallel { corner, du, dv, dir } => Some(ParallelGrid { corner, du, dv, dir }),
            Kind::Pinhole { .. } => None,
        }
    }

    /// The eye of a perspective camera; `None` for an orthographic one.
    pub fn eye(&self) -> Option<DVec3> {
        match self.kind {
            Kind::Pinhole { eye, .. } => Some(eye),
            Kind::Parallel { .. } => None,
        }
    }

    /// The unit direction of projection: the rays' direction (orthographic) or the direction
    /// from the eye through the image centre (perspective).
    pub fn forward(&self) -> DVec3 {
        match self.kind {
            Kind::Parallel { dir, .. } => dir,
            Kind::Pinhole { eye, corner, du, dv } => {
                let (w, h) = ((self.width - 1) as f64, (self.height - 1) as f64);
                (corner + 0.5 * w * du + 0.5 * h * dv - eye).normalize()
            }
        }
    }

    /// The world size of one pixel at the world point `p`: the pixel step (orthographic), or
    /// the pixel step on the image plane scaled by `p`'s depth (perspective); `None` for a
    /// point at or behind a perspective eye.
    pub fn pixel_size_at(&self, p: DVec3) -> Option<f64> {
        match self.kind {
            Kind::Parallel { du, .. } => Some(du.length()),
            Kind::Pinhole { du, .. } => self.projector().project(p).map(|q| du.length() * q.z),
        }
    }

    /// Maps world points to the image: the inverse of [`Camera::ray`].
    pub fn projector(&self) -> Projector {
        use glam::DMat3;
        match self.kind {
            Kind::Parallel { corner, du, dv, dir } => Projector {
                inverse: DMat3::from_cols(du, dv, dir).inverse(),
                base: corner,
                perspective: false,
            },
            Kind::Pinhole { eye, corner, du, dv } => Projector {
                inverse: DMat3::from_cols(du, dv, corner - eye).inverse(),
                base: eye,
                perspective: true,
            },
        }
    }

    /// For a parallel camera, the box `[x_min, y_min, x_max, y_max]` of the pixel
    /// coordinates (as [`Camera::ray`] takes them) of the rays through `points` (world
    /// space); `None` for a pinhole camera, or a parallel one whose image axes and direction
    /// are not orthogonal. A ray whose pixel lies outside the box of a convex solid's
    /// corners misses the solid.
    pub fn parallel_footprint(&self, points: &[DVec3]) -> Option<[f64; 4]> {
        let Kind::Parallel { corner, du, dv, dir } = &self.kind else {
            return None;
        };
        let square = |v: &DVec3, w: &DVec3| v.dot(*w).abs() <= 1e-9 * v.length() * w.length();
        if !(square(du, dv) && square(du, dir) && square(dv, dir)) {
            return None;
        }
        let (u2, v2) = (du.length_squared(), dv.length_squared());
        let mut out = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
        for p in points {
            let r = *p - *corner;
            let (x, y) = (r.dot(*du) / u2, r.dot(*dv) / v2);
            out = [out[0].min(x), out[1].min(y), out[2].max(x), out[3].max(y)];
        }
        Some(out)
    }

    /// The camera's frame (world): unit `right` (along the image rows), unit `up` (towards
    /// row 0) and unit `forward` (the direction of projection), right-handed with
    /// `right × up = −forward`.
    pub fn basis(&self) -> (DVec3, DVec3, DVec3) {
        let (du, dv) = match &self.kind {
            Kind::Parallel { du, dv, .. } | Kind::Pinhole { du, dv, .. } => (*du, *dv),
        };
        (du.normalize(), -dv.normalize(), self.forward())
    }

    /// Where the view matrix puts the camera: the eye of a perspective camera; for an
    /// orthographic one, the start of the central ray (behind the volume).
    pub fn position(&self) -> DVec3 {
        match &self.kind {
            Kind::Pinhole { eye, .. } => *eye,
            Kind::Parallel { corner, du, dv, .. } => {
                let (w, h) = ((self.width - 1) as f64, (self.height - 1) as f64);
                *corner + 0.5 * w * *du + 0.5 * h * *dv
            }
        }
    }

    /// The view matrix: world to camera space (right-handed: x right, y up, looking down
    /// −z from [`Camera::position`]).
    pub fn view_matrix(&self) -> DMat4 {
        let (right, up, forward) = self.basis();
        // Rows: the camera axes x = right, y = up, z = −forward; then the translation.
        let (x, y, z) = (right, up, -forward);
        let eye = self.position();
        DMat4::from_cols(
            DVec4::new(x.x, y.x, z.x, 0.0),
            DVec4::new(x.y, y.y, z.y, 0.0),
            DVec4::new(x.z, y.z, z.z, 0.0),
            DVec4::new(-x.dot(eye), -y.dot(eye), -z.dot(eye), 1.0),
        )
    }

    /// The projection matrix from camera space to clip space, depth 0 at `near` and 1 at
    /// `far` (wgpu's and Direct3D's convention): the camera's pixels tile normalised device
    /// x and y in [−1, 1], pixel (x, y)'s centre at `x_ndc = (2x + 1)/W − 1` and
    /// `y_ndc = 1 − (2y + 1)/H`, so that it agrees with [`Camera::ray`] and
    /// [`Camera::projector`].
    pub fn projection_matrix(&self, near: f64, far: f64) -> DMat4 {
        let (du, dv) = match &self.kind {
            Kind::Parallel { du, dv, .. } | Kind::Pinhole { du, dv, .. } => (*du, *dv),
        };
        let half_w = 0.5 * self.width as f64 * du.length();
        let half_h = 0.5 * self.height as f64 * dv.length();
        // Camera space looks down −z; clip depth z_c/w_c runs from 0 at near to 1 at far.
        let depth = far / (near - far);
        match &self.kind {
            Kind::Parallel { .. } => DMat4::from_cols(
                DVec4::new(1.0 / half_w, 0.0, 0.0, 0.0),
                DVec4::new(0.0, 1.0 / half_h, 0.0, 0.0),
                DVec4::new(0.0, 0.0, 1.0 / (near - far), 0.0),
                DVec4::new(0.0, 0.0, near / (near - far), 1.0),
            ),
            Kind::Pinhole { eye, corner, .. } => {
                // The image plane through the pixel centres lies `distance` ahead of the eye.
                let centre = *corner
                    + 0.5 * (self.width - 1) as f64 * du
                    + 0.5 * (self.height - 1) as f64 * dv;
                let distance = (centre - *eye).length();
                DMat4::from_cols(
                    DVec4::new(distance / half_w, 0.0, 0.0, 0.0),
                    DVec4::new(0.0, distance / half_h, 0.0, 0.0),
                    DVec4::new(0.0, 0.0, depth, -1.0),
                    DVec4::new(0.0, 0.0, near * depth, 0.0),
                )
            }
        }
    }

    /// The ray through the centre of pixel (x, y); row 0 is the top of the image.
    #[inline]
    pub fn ray(&self, x: usize, y: usize) -> Ray {
        let (x, y) = (x as f64, y as f64);
        match &self.kind {
            Kind::Parallel { corner, du, dv, dir } => {
                Ray { origin: *corner + x * *du + y * *dv, dir: *dir }
            }
            Kind::Pinhole { eye, corner, du, dv } => {
                let target = *corner + x * *du + y * *dv;
                Ray { origin: *eye, dir: (target - *eye).normalize() }
            }
        }
    }

    /// The orthographic view along a voxel axis (docs/conventions.md, "Axis views"). `size`
    /// `None` gives one pixel per voxel with pixel centres on voxel centres; a size stretches
    /// the same extent (voxel −½ to n − ½) over the given pixels.
    pub fn axis_view(
        geometry: &Geometry,
        view: AxisView,
        size: Option<(usize, usize)>,
    ) -> Result<Camera, CameraError> {
        let dims = geometry.dims();
        let (axis, reverse) = view.axis();
        let (col_axis, row_axis) = view.image_axes();
        let (width, height) = size.unwrap_or((dims[col_axis], dims[row_axis]));
        check_size(width, height)?;
        let m = geometry.world_from_voxel_linear();
        let unit = |a: usize| {
            let mut e = DVec3::ZERO;
            e[a] = 1.0;
            e
        };
        // Voxel-space pixel grid: pixel centre x ↦ (x + ½)·n/W − ½ along the column axis.
        let du_v = unit(col_axis) * (dims[col_axis] as f64 / width as f64);
        let dv_v = unit(row_axis) * (dims[row_axis] as f64 / height as f64);
        let mut corner_v = 0.5 * du_v + 0.5 * dv_v - 0.5 * (unit(col_axis) + unit(row_axis));
        // Start one voxel outside the bounds, on the side the rays come from.
        corner_v[axis] = if reverse { dims[axis] as f64 } else { -1.0 };
        let dir_v = if reverse { -unit(axis) } else { unit(axis) };
        Ok(Camera {
            width,
            height,
            kind: Kind::Parallel {
                corner: geometry.world_from_voxel(corner_v),
                du: m * du_v,
                dv: m * dv_v,
                dir: (m * dir_v).normalize(),
            },
        })
    }

    /// A VTK-style orbit camera around the bounds of `geometry`.
    pub fn orbit(
        geometry: &Geometry,
        orbit: &Orbit,
        width: usize,
        height: usize,
    ) -> Result<Camera, CameraError> {
        check_size(width, height)?;
        if !(orbit.zoom.is_finite() && orbit.zoom > 0.0) {
            return Err(CameraError::BadZoom(orbit.zoom));
        }
        if !(orbit.dolly.is_finite() && orbit.dolly > 0.0 && orbit.dolly <= MAX_DOLLY) {
            return Err(CameraError::BadDolly(orbit.dolly));
        }
        if !(orbit.fov > 0.0 && orbit.fov < 180.0) {
            return Err(CameraError::BadFov(orbit.fov));
        }
        if ![orbit.azimuth, orbit.elevation, orbit.roll].iter().all(|a| a.is_finite()) {
            return Err(CameraError::BadAngle);
        }
        if !orbit.pan.iter().all(|p| p.is_finite() && p.abs() <= MAX_PAN) {
            return Err(CameraError::BadPan(orbit.pan));
        }
        let radius = geometry.bounding_radius();
        let (forward, up) = orbit_basis(orbit);
        let right = forward.cross(up);
        let focal = geometry.world_center() + radius * (orbit.pan[0] * right + orbit.pan[1] * up);
        let aspect = width as f64 / height as f64;
        let kind = match orbit.projection {
            Projection::Orthographic => {
                let half_h = radius / orbit.zoom;
                let half_w = half_h * aspect;
                let du = right * (2.0 * half_w / width as f64);
                let dv = -up * (2.0 * half_h / height as f64);
                // Rays start well behind the volume so that t ≥ 0 covers it.
                let start = focal - forward * (3.0 * radius / orbit.dolly);
                let corner = start - right * half_w + up * half_h + 0.5 * du + 0.5 * dv;
                Kind::Parallel { corner, du, dv, dir: forward }
            }
            Projection::Perspective => {
                let half_angle = (orbit.fov * 0.5).to_radians();
                let distance = radius / half_angle.sin() / orbit.dolly;
                let eye = focal - forward * distance;
                // The image plane through the focal point, narrowed by the zoom.
                let half_h = distance * (half_angle.tan() / orbit.zoom);
                let half_w = half_h * aspect;
                let du = right * (2.0 * half_w / width as f64);
                let dv = -up * (2.0 * half_h / height as f64);
                let corner = focal - right * half_w + up * half_h + 0.5 * du + 0.5 * dv;
                Kind::Pinhole { eye, corner, du, dv }
            }
        };
        Ok(Camera { width, height, kind })
    }
}

impl Orbit {
    /// The direction of projection and the view-up (world, unit) of this orbit.
    pub fn basis(&self) -> (DVec3, DVec3) {
        orbit_basis(self)
    }

    /// This orbit's azimuth, elevation and roll turning the camera from the start frame
    /// `forward`, `up` (unit, perpendicular) instead of VTK's (−z, +y), given back as the
    /// orbit with world angles that gives that camera (the other fields unchanged): how an
    /// anatomical view (camera in front of the patient, superior up) is orbited from.
    pub fn from_start(self, forward: DVec3, up: DVec3) -> Orbit {
        use glam::DMat3;
        let start = DMat3::from_cols(forward.cross(up), up, -forward);
        let (f, u) = orbit_basis(&self);
        let (f, u) = ((start * f).normalize(), (start * u).normalize());
        let elevation = (-f.y).clamp(-1.0, 1.0).asin();
        let horizontal = DVec3::new(f.x, 0.0, f.z);
        let azimuth = if horizontal.length() > 1e-9 { (-f.x).atan2(-f.z) } else { 0.0 };
        let level = DVec3::new(-azimuth.sin(), 0.0, -azimuth.cos());
        let carried = elevation.cos() * DVec3::Y + elevation.sin() * level;
        let roll = carried.cross(u).dot(f).atan2(carried.dot(u));
        let degrees = |a: f64| {
            let d = a.to_degrees();
            if d.abs() < 1e-9 {
                0.0
            } else {
                d
            }
        };
        Orbit {
            azimuth: degrees(azimuth),
            elevation: degrees(elevation),
            roll: degrees(roll),
            ..self
        }
    }
}

/// Direction of projection and view-up after azimuth, elevation and roll (VTK's order:
/// `Azimuth`, then `Elevation` with the view-up carried along, then `Roll`).
fn orbit_basis(orbit: &Orbit) -> (DVec3, DVec3) {
    use glam::DQuat;
    // Start: camera on +z looking down −z, +y up. Rotating the position about view-up by
    // the azimuth and about the right axis by −elevation is rotating the frame.
    let azimuth = DQuat::from_axis_angle(DVec3::Y, orbit.azimuth.to_radians());
    let forward = azimuth * DVec3::NEG_Z;
    let up = DVec3::Y;
    let right = forward.cross(up).normalize();
    let elevation = DQuat::from_axis_angle(right, -orbit.elevation.to_radians());
    let (forward, up) = (elevation * forward, elevation * up);
    let roll = DQuat::from_axis_angle(forward, orbit.roll.to_radians());
    (forward.normalize(), (roll * up).normalize())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_orbit_from_a_start_frame_turns_the_camera_from_there() {
        let close = |a: DVec3, b: DVec3| (a - b).length() < 1e-9;
        // From VTK's own start, nothing changes.
        for (az, el, roll) in [(0.0, 0.0, 0.0), (30.0, 20.0, 0.0), (-120.0, 75.0, 40.0)] {
            let o = Orbit { azimuth: az, elevation: el, roll, ..Orbit::default() };
            let back = o.from_start(DVec3::NEG_Z, DVec3::Y);
            let (f, u) = o.basis();
            let (g, v) = back.basis();
            assert!(close(f, g) && close(u, v), "{o:?} → {back:?}");
        }
        // Every axis-aligned start, orbited or not: the camera is the start frame turned by
        // the orbit's angles in the camera's own axes.
        let axes = [DVec3::X, DVec3::NEG_X, DVec3::Y, DVec3::NEG_Y, DVec3::Z, DVec3::NEG_Z];
        for forward in axes {
            for up in axes.iter().copied().filter(|u| u.dot(forward) == 0.0) {
                let start = glam::DMat3::from_cols(forward.cross(up), up, -forward);
                for (az, el, roll) in [(0.0, 0.0, 0.0), (30.0, 20.0, 10.0), (0.0, 90.0, 0.0)] {
                    let o = Orbit { azimuth: az, elevation: el, roll, ..Orbit::default() };
                    let (f, u) = o.basis();
                    let (g, v) = o.from_start(forward, up).basis();
                    assert!(
                        close(start * f, g) && close(start * u, v),
                        "start {forward} {up}, {o:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn parallel_footprint_gives_back_the_pixels_of_points_on_their_rays() {
        let g = Geometry::with_spacing([30, 20, 10], [1.0, 0.5, 2.0]).unwrap();
        let orbit = Orbit { azimuth: 30.0, elevation: 20.0, ..Orbit::default() };
        let cam = Camera::orbit(&g, &orbit, 64, 48).unwrap();
        let points: Vec<DVec3> = [(3, 40), (60, 7), (17, 17)]
            .iter()
            .enumerate()
            .map(|(i, &(x, y))| {
                let r = cam.ray(x, y);
                r.origin + (i as f64 * 7.5) * r.dir
            })
            .collect();
        let [x0, y0, x1, y1] = cam.parallel_footprint(&points).unwrap();
        for (got, want) in [(x0, 3.0), (y0, 7.0), (x1, 60.0), (y1, 40.0)] {
            assert!((got - want).abs() < 1e-9, "{got} vs {want}");
        }
        let pinhole = Orbit { projection: Projection::Perspective, ..orbit };
        assert!(Camera::orbit(&g, &pinhole, 64, 48).unwrap().parallel_footprint(&points).is_none());
    }

    #[test]
    fn axis_view_z_puts_pixel_centres_on_voxel_centres() {
        let g = Geometry::with_spacing([4, 3, 5], [1.0, 2.0, 0.5]).unwrap();
        let cam = Camera::axis_view(&g, AxisView::Z, None).unwrap();
        assert_eq!((cam.width(), cam.height()), (4, 3));
        let r = cam.ray(2, 1);
        let p = g.voxel_from_world(r.origin);
        assert!((p - DVec3::new(2.0, 1.0, -1.0)).length() < 1e-12);
        assert!((r.dir - DVec3::Z).length() < 1e-12);
        let back = Camera::axis_view(&g, AxisView::NegZ, None).unwrap().ray(2, 1);
        assert!((g.voxel_from_world(back.origin) - DVec3::new(2.0, 1.0, 5.0)).length() < 1e-12);
    }

    #[test]
    fn axis_view_x_rows_are_k_columns_are_j() {
        let g = Geometry::new([4, 3, 5]).unwrap();
        let cam = Camera::axis_view(&g, AxisView::X, None).unwrap();
        assert_eq!((cam.width(), cam.height()), (3, 5));
        let p = g.voxel_from_world(cam.ray(1, 4).origin);
        assert!((p - DVec3::new(-1.0, 1.0, 4.0)).length() < 1e-12);
    }

    #[test]
    fn orbit_follows_vtk_azimuth_and_elevation() {
        let g = Geometry::new([11, 11, 11]).unwrap();
        let o = Orbit { azimuth: 90.0, ..Orbit::default() };
        let cam = Camera::orbit(&g, &o, 3, 3).unwrap();
        // Azimuth 90 moves the camera to +x, looking down −x.
        assert!((cam.ray(1, 1).dir - DVec3::NEG_X).length() < 1e-12);
        let o = Orbit { elevation: 90.0, ..Orbit::default() };
        let cam = Camera::orbit(&g, &o, 3, 3).unwrap();
        // Elevation 90 moves it to +y, looking down −y.
        assert!((cam.ray(1, 1).dir - DVec3::NEG_Y).length() < 1e-12);
    }

    #[test]
    fn orthographic_framing_fits_the_bounding_sphere() {
        let g = Geometry::new([11, 11, 11]).unwrap();
        let cam = Camera::orbit(&g, &Orbit::default(), 2, 2).unwrap();
        let r = 0.5 * (300.0f64).sqrt();
        // Pixel centres at ±R/2 from the focal point horizontally.
        let a = cam.ray(0, 0).origin;
        let b = cam.ray(1, 0).origin;
        assert!(((b - a).length() - r).abs() < 1e-9);
    }

    #[test]
    fn pan_moves_the_focal_point_along_right_and_up() {
        let g = Geometry::new([11, 11, 11]).unwrap();
        let r = g.bounding_radius();
        let centre = Camera::orbit(&g, &Orbit::default(), 1, 1).unwrap().ray(0, 0).origin;
        let o = Orbit { pan: [0.5, -0.25], ..Orbit::default() };
        let panned = Camera::orbit(&g, &o, 1, 1).unwrap().ray(0, 0).origin;
        assert!((panned - centre - DVec3::new(0.5 * r, -0.25 * r, 0.0)).length() < 1e-9);
        assert!(
            Camera::orbit(&g, &Orbit { pan: [f64::NAN, 0.0], ..Orbit::default() }, 4, 4).is_err()
        );
    }

    #[test]
    fn projector_inverts_the_rays() {
        let g = Geometry::with_spacing([9, 7, 5], [1.0, 0.5, 2.0]).unwrap();
        for projection in [Projection::Orthographic, Projection::Perspective] {
            let o = Orbit { azimuth: 30.0, elevation: 20.0, projection, ..Orbit::default() };
            let cam = Camera::orbit(&g, &o, 40, 30).unwrap();
            let proj = cam.projector();
            for (x, y, t) in [(3usize, 4usize, 5.0), (20, 15, 12.5), (39, 0, 30.0)] {
                let r = cam.ray(x, y);
                let q = proj.project(r.origin + t * r.dir).unwrap();
                assert!((q.x - x as f64).abs() < 1e-9 && (q.y - y as f64).abs() < 1e-9, "{q}");
                if projection == Projection::Orthographic {
                    assert!((q.z - t).abs() < 1e-9);
                }
            }
            assert_eq!(cam.projection(), projection);
            assert_eq!(cam.parallel_grid().is_some(), projection == Projection::Orthographic);
        }
    }

    #[test]
    fn view_and_projection_matrices_agree_with_the_rays() {
        let g = Geometry::with_spacing([9, 7, 5], [1.0, 0.5, 2.0]).unwrap();
        for projection in [Projection::Orthographic, Projection::Perspective] {
            let o = Orbit { azimuth: 30.0, elevation: 20.0, projection, ..Orbit::default() };
            let (w, h) = (40usize, 30usize);
            let cam = Camera::orbit(&g, &o, w, h).unwrap();
            let clip_from_world = cam.projection_matrix(0.1, 100.0) * cam.view_matrix();
            for (x, y, t) in [(3usize, 4usize, 5.0), (20, 15, 12.5), (39, 0, 30.0)] {
                let r = cam.ray(x, y);
                let c = clip_from_world * (r.origin + t * r.dir).extend(1.0);
                let (nx, ny) = (c.x / c.w, c.y / c.w);
                let want_x = (2.0 * x as f64 + 1.0) / w as f64 - 1.0;
                let want_y = 1.0 - (2.0 * y as f64 + 1.0) / h as f64;
                assert!((nx - want_x).abs() < 1e-9 && (ny - want_y).abs() < 1e-9, "{nx} {ny}");
                let z = c.z / c.w;
                assert!((0.0..=1.0).contains(&z), "depth {z}");
            }
            let (right, up, forward) = cam.basis();
            assert!((right.cross(up) + forward).length() < 1e-12);
        }
        let affine = g.world_from_voxel_affine();
        let p = DVec3::new(1.5, 2.0, 3.25);
        assert!((affine.transform_point3(p) - g.world_from_voxel(p)).length() < 1e-12);
        let back = g.voxel_from_world_affine().transform_point3(affine.transform_point3(p));
        assert!((back - p).length() < 1e-12);
    }

    #[test]
    fn bad_requests_are_errors() {
        let g = Geometry::new([4, 4, 4]).unwrap();
        assert!(Camera::orbit(&g, &Orbit::default(), 0, 10).is_err());
        assert!(Camera::orbit(&g, &Orbit { zoom: 0.0, ..Orbit::default() }, 8, 8).is_err());
        assert!(Camera::orbit(&g, &Orbit { fov: 180.0, ..Orbit::default() }, 8, 8).is_err());
        assert!(Camera::axis_view(&g, AxisView::X, Some((100_000, 4))).is_err());
    }
}
