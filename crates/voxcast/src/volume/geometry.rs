//! The grid: dims, spacing, origin and direction, and the maps between voxel and world space.

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

use super::VolumeError;

/// The largest grid (2⁴⁰ voxels: 8192³ and more). A grid that large is rendered out of core,
/// brick by brick; what fits in memory is bounded by the readers' limits.
pub const MAX_VOXELS: u64 = 1 << 40;

/// Where the voxels of a volume sit in the world.
///
/// Voxel (i, j, k) lies at `origin + D·(i·sx, j·sy, k·sz)`, D the direction matrix whose
/// columns are the world directions of the i, j and k axes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Geometry {
    dims: [usize; 3],
    spacing: [f64; 3],
    origin: [f64; 3],
    /// Row-major; column c is the world direction of voxel axis c.
    direction: [[f64; 3]; 3],
}

impl Geometry {
    /// A grid of `dims` voxels with unit spacing, the origin at zero and identity direction.
    pub fn new(dims: [usize; 3]) -> Result<Self, VolumeError> {
        Self::with_spacing(dims, [1.0; 3])
    }

    /// A grid with the given spacing (origin zero, identity direction).
    pub fn with_spacing(dims: [usize; 3], spacing: [f64; 3]) -> Result<Self, VolumeError> {
        validate_dims(dims)?;
        if spacing.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(VolumeError::InvalidSpacing(spacing));
        }
        Ok(Geometry {
            dims,
            spacing,
            origin: [0.0; 3],
            direction: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        })
    }

    /// Sets the world position of voxel (0, 0, 0).
    pub fn with_origin(mut self, origin: [f64; 3]) -> Result<Self, VolumeError> {
        if origin.iter().any(|o| !o.is_finite()) {
            return Err(VolumeError::InvalidOrigin(origin));
        }
        self.origin = origin;
        Ok(self)
    }

    /// Sets the direction matrix (row-major; columns are the axis directions). It must be
    /// invertible; it is not required to be orthonormal.
    pub fn with_direction(mut self, direction: [[f64; 3]; 3]) -> Result<Self, VolumeError> {
        let m = DMat3::from_cols_array_2d(&direction).transpose();
        let det = m.determinant();
        if !det.is_finite() || det.abs() < 1e-9 {
            return Err(VolumeError::SingularDirection);
        }
        self.direction = direction;
        Ok(self)
    }

    /// Voxels along x, y and z.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }
    /// Distance between voxel centres along each axis, in world units.
    pub fn spacing(&self) -> [f64; 3] {
        self.spacing
    }
    /// World position of voxel (0, 0, 0).
    pub fn origin(&self) -> [f64; 3] {
        self.origin
    }
    /// Direction matrix, row-major.
    pub fn direction(&self) -> [[f64; 3]; 3] {
        self.direction
    }
    /// The smallest spacing: the length of one "voxel" for steps and the TF's unit distance.
    pub fn min_spacing(&self) -> f64 {
        self.spacing.iter().copied().fold(f64::INFINITY, f64::min)
    }
    /// Number of voxels.
    pub fn voxel_count(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }
    /// Linear index of voxel (i, j, k): x fastest, then y, then z.
    #[inline(always)]
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.dims[0] * (j + self.dims[1] * k)
    }

    /// The linear part of `world_from_voxel`: D · diag(spacing).
    pub fn world_from_voxel_linear(&self) -> DMat3 {
        let d = DMat3::from_cols_array_2d(&self.direction).transpose();
        d * DMat3::from_diagonal(DVec3::from(self.spacing))
    }

    /// Maps a voxel-space point (i, j, k as reals) to world space.
    pub fn world_from_voxel(&self, p_voxel: DVec3) -> DVec3 {
        DVec3::from(self.origin) + self.world_from_voxel_linear() * p_voxel
    }

    /// Maps a world-space point to voxel space.
    pub fn voxel_from_world(&self, p_world: DVec3) -> DVec3 {
        self.voxel_from_world_linear() * (p_world - DVec3::from(self.origin))
    }

    /// The linear part of `voxel_from_world` (maps world directions to voxel directions).
    pub fn voxel_from_world_linear(&self) -> DMat3 {
        self.world_from_voxel_linear().inverse()
    }

    /// The whole map from voxel to world as an affine transform (`origin + D·diag(s)·p`).
    pub fn world_from_voxel_affine(&self) -> glam::DAffine3 {
        glam::DAffine3::from_mat3_translation(
            self.world_from_voxel_linear(),
            DVec3::from(self.origin()),
        )
    }

    /// The inverse of [`Geometry::world_from_voxel_affine`].
    pub fn voxel_from_world_affine(&self) -> glam::DAffine3 {
        self.world_from_voxel_affine().inverse()
    }

    /// The eight world-space corners of the bounds (first voxel centre to last).
    pub fn world_corners(&self) -> [DVec3; 8] {
        let hi = self.dims.map(|n| (n - 1) as f64);
        std::array::from_fn(|c| {
            let p = DVec3::new(
                if c & 1 == 0 { 0.0 } else { hi[0] },
                if c & 2 == 0 { 0.0 } else { hi[1] },
                if c & 4 == 0 { 0.0 } else { hi[2] },
            );
            self.world_from_voxel(p)
        })
    }

    /// World-space centre of the bounds.
    pub fn world_center(&self) -> DVec3 {
        let c = DVec3::new(
            (self.dims[0] - 1) as f64,
            (self.dims[1] - 1) as f64,
            (self.dims[2] - 1) as f64,
        ) * 0.5;
        self.world_from_voxel(c)
    }

    /// Half the diagonal of the world bounds (the bounding-sphere radius). At least half the
    /// smallest spacing, so that a single voxel still has a frame.
    pub fn bounding_radius(&self) -> f64 {
        let corners = self.world_corners();
        let (mut lo, mut hi) = (corners[0], corners[0]);
        for c in &corners[1..] {
            lo = lo.min(*c);
            hi = hi.max(*c);
        }
        (0.5 * (hi - lo).length()).max(0.5 * self.min_spacing())
    }
}

/// Checks that every dimension is at least one and that the voxel count is within
/// [`MAX_VOXELS`], with checked arithmetic.
pub fn validate_dims(dims: [usize; 3]) -> Result<u64, VolumeError> {
    if dims.contains(&0) {
        return Err(VolumeError::ZeroDims(dims));
    }
    let count = (dims[0] as u64)
        .checked_mul(dims[1] as u64)
        .and_then(|n| n.checked_mul(dims[2] as u64))
        .filter(|n| *n <= MAX_VOXELS)
        .ok_or(VolumeError::TooLarge { dims, max_voxels: MAX_VOXELS })?;
    Ok(count)
}
