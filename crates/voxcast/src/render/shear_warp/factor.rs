//! The shear-warp factorisation of an orthographic view (Lacroute and Levoy 1994, §3.1).
//!
//! In voxel space the view is a parallel projection along `d = L·dir` (L the geometry's
//! `voxel_from_world_linear`). Take the principal axis c, the voxel axis along which `d` runs
//! fastest, and call the other two a < b; write voxel points in the permuted order
//! `(p_a, p_b, p_c)`. Then:
//!
//! 1. **Shear.** Slice `p_c = k` is translated by `t(k) = (k·s_a, k·s_b) + o` in the
//!    intermediate image, with `s = (−d_a/d_c, −d_b/d_c)` (each `|s| ≤ 1`) and `o` the offset
//!    that makes every translation non-negative. A voxel point lands at
//!    `(u, v) = (p_a + s_a·p_c, p_b + s_b·p_c) + o`: every point of one ray lands on the same
//!    `(u, v)`, so rays run perpendicular to the intermediate image, one per pixel.
//! 2. **Warp.** The intermediate image is the base plane `p_c = 0` (shifted by `o`), and
//!    `(u, v) ↦ (x, y)` is affine: the point `(u − o_a, v − o_b, 0)` lies on the ray of the
//!    image position `(x, y)` with `[du_v dv_v d] · (x, y, t) = p − corner_v`.
//!
//! The composition of both is exactly the camera's projection (tested to 1e-9 pixels).
//! Consecutive slices are `1/|d_c|` world units apart along a ray (`dir` is a unit world
//! vector and the ray parameter is world distance).

use glam::{DMat3, DVec2, DVec3};

use super::super::base_plane::principal_axis;
use super::super::{Feature, RenderError, StrategyKind, Unsupported};
use crate::camera::Camera;
use crate::volume::Geometry;

/// The refusal for a perspective camera (the capability table's).
const PERSPECTIVE: Unsupported =
    Unsupported { strategy: StrategyKind::ShearWarp, option: Feature::Perspective, with: None };

/// An orthographic view factored into a permutation, a shear of the slices and a 2D affine
/// warp.
#[derive(Debug, Clone, PartialEq)]
pub struct Factorization {
    /// Voxel axes `[a, b, c]`: intermediate columns, intermediate rows, principal axis.
    axes: [usize; 3],
    /// Voxels along a, b and c.
    dims: [usize; 3],
    /// True when rays run towards increasing c (slice 0 is in front).
    increasing: bool,
    /// `(s_a, s_b)`: the intermediate-image shift of each slice per slice.
    shear: [f64; 2],
    /// Intermediate image width and height (pixels).
    size: [usize; 2],
    /// Image position from intermediate position: `(x, y) = m·(u, v) + t`, rows of m.
    warp: [[f64; 3]; 2],
    /// Intermediate position from image position: the inverse affine.
    unwarp: [[f64; 3]; 2],
    /// World distance between consecutive slice samples along a ray.
    sample_distance: f64,
    /// The rays' world direction.
    dir: DVec3,
}

impl Factorization {
    /// Factors the view of `camera` on the grid `geometry`. A perspective camera is refused.
    pub fn new(geometry: &Geometry, camera: &Camera) -> Result<Factorization, RenderError> {
        let grid = camera.parallel_grid().ok_or(RenderError::Unsupported(PERSPECTIVE))?;
        let l = geometry.voxel_from_world_linear();
        let corner = geometry.voxel_from_world(grid.corner);
        let (du, dv, d) = (l * grid.du, l * grid.dv, l * grid.dir);
        let (c, increasing) = principal_axis(d);
        let (a, b) = match c {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        let axes = [a, b, c];
        let all = geometry.dims();
        let dims = [all[a], all[b], all[c]];
        let shear = [-d[a] / d[c], -d[b] / d[c]];
        let span = (dims[2] - 1) as f64;
        let size = [
            dims[0] + (shear[0].abs() * span).ceil() as usize,
            dims[1] + (shear[1].abs() * span).ceil() as usize,
        ];
        let mut f = Factorization {
            axes,
            dims,
            increasing,
            shear,
            size,
            warp: [[0.0; 3]; 2],
            unwarp: [[0.0; 3]; 2],
            sample_distance: 1.0 / d[c].abs(),
            dir: grid.dir,
        };
        // Warp: (x, y, t) = A⁻¹·(p − corner) for p = unpermute(u − o_a, v − o_b, 0).
        let inverse = DMat3::from_cols(du, dv, d).inverse();
        let unit = |axis: usize| {
            let mut e = DVec3::ZERO;
            e[axis] = 1.0;
            e
        };
        let [oa, ob] = f.offset();
        let base = inverse * (-oa * unit(a) - ob * unit(b) - corner);
        let (ca, cb) = (inverse * unit(a), inverse * unit(b));
        f.warp = [[ca.x, cb.x, base.x], [ca.y, cb.y, base.y]];
        let m = glam::DMat2::from_cols(DVec2::new(ca.x, ca.y), DVec2::new(cb.x, cb.y));
        let mi = m.inverse();
        let t = -(mi * DVec2::new(base.x, base.y));
        f.unwarp = [[mi.x_axis.x, mi.y_axis.x, t.x], [mi.x_axis.y, mi.y_axis.y, t.y]];
        Ok(f)
    }

    /// The voxel axes `[a, b, c]`: along the intermediate image's columns, along its rows,
    /// and the principal axis (the one most parallel to the rays).
    pub fn axes(&self) -> [usize; 3] {
        self.axes
    }

    /// The principal axis c.
    pub fn principal_axis(&self) -> usize {
        self.axes[2]
    }

    /// Voxels along a, b and c.
    pub fn permuted_dims(&self) -> [usize; 3] {
        self.dims
    }

    /// The shear `(s_a, s_b)`: how far the intermediate image moves slice `k + 1` against
    /// slice `k`, in pixels.
    pub fn shear(&self) -> [f64; 2] {
        self.shear
    }

    /// The intermediate image's width and height (one pixel per voxel of the base plane,
    /// plus the room the shear needs).
    pub fn intermediate_size(&self) -> [usize; 2] {
        self.size
    }

    /// The world distance between the samples of consecutive slices along a ray.
    pub fn sample_distance(&self) -> f64 {
        self.sample_distance
    }

    /// The rays' unit direction (world).
    pub fn direction(&self) -> DVec3 {
        self.dir
    }

    /// The slice indices along c, nearest first.
    pub fn slices_front_to_back(&self) -> impl DoubleEndedIterator<Item = usize> + Clone {
        let (n, increasing) = (self.dims[2], self.increasing);
        (0..n).map(move |s| if increasing { s } else { n - 1 - s })
    }

    /// The offset `o` that makes every slice's translation non-negative.
    fn offset(&self) -> [f64; 2] {
        let span = (self.dims[2] - 1) as f64;
        self.shear.map(|s| if s < 0.0 { -s * span } else { 0.0 })
    }

    /// The translation of slice `k` in the intermediate image: voxel `(i, j)` of the slice
    /// lands at `(i, j) + translation(k)`. Never negative: computed as `|s|·m` with m the
    /// slice's distance from the slice whose translation is zero.
    pub fn translation(&self, k: usize) -> [f64; 2] {
        let last = self.dims[2] - 1;
        self.shear.map(|s| if s < 0.0 { -s * (last - k) as f64 } else { s * k as f64 })
    }

    /// The intermediate-image position of a voxel-space point (the shear).
    pub fn intermediate_from_voxel(&self, p_voxel: DVec3) -> DVec2 {
        let [a, b, c] = self.axes;
        let [oa, ob] = self.offset();
        DVec2::new(
            p_voxel[a] + self.shear[0] * p_voxel[c] + oa,
            p_voxel[b] + self.shear[1] * p_voxel[c] + ob,
        )
    }

    /// The image position (pixel centres at the integers) of an intermediate position (the
    /// warp).
    #[inline]
    pub fn image_from_intermediate(&self, uv: DVec2) -> DVec2 {
        let [r0, r1] = &self.warp;
        DVec2::new(r0[0] * uv.x + r0[1] * uv.y + r0[2], r1[0] * uv.x + r1[1] * uv.y + r1[2])
    }

    /// The intermediate position of an image position (the inverse warp).
    #[inline]
    pub fn intermediate_from_image(&self, xy: DVec2) -> DVec2 {
        let [r0, r1] = &self.unwarp;
        DVec2::new(r0[0] * xy.x + r0[1] * xy.y + r0[2], r1[0] * xy.x + r1[1] * xy.y + r1[2])
    }
}
