//! Clipping: an axis-aligned crop box in voxels and arbitrary planes in world space. Rays
//! integrate only the part of the volume that is kept.

use glam::{DMat3, DVec3};
use thiserror::Error;

use crate::volume::Geometry;

/// The most clip planes a frame may have.
pub const MAX_CLIP_PLANES: usize = 6;

/// A plane through `point` with normal `normal`, both in world space. As a clip plane it
/// keeps the half-space the normal points into: `(p − point)·normal ≥ 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// A point on the plane (world).
    pub point: DVec3,
    /// The normal (world); need not be unit length, must not be zero.
    pub normal: DVec3,
}

/// A crop box in voxel coordinates: `[x0, x1] × [y0, y1] × [z0, z1]`, inclusive, within the
/// bounds `[0, n − 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CropBox {
    /// Lower corner (voxels).
    pub lo: [f64; 3],
    /// Upper corner (voxels).
    pub hi: [f64; 3],
}

/// What is wrong with a clipping request.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ClipError {
    /// A plane normal of zero length (or not finite).
    #[error("plane normal {0:?} must be a non-zero vector")]
    ZeroNormal([f64; 3]),
    /// Too many clip planes.
    #[error("at most {MAX_CLIP_PLANES} clip planes are allowed, {0} given")]
    TooManyPlanes(usize),
    /// The crop box leaves the volume or is inverted.
    #[error("crop box {lo:?}..{hi:?} is outside the volume's voxels 0..{max:?} or inverted")]
    CropOutside {
        /// Lower corner asked for.
        lo: [f64; 3],
        /// Upper corner asked for.
        hi: [f64; 3],
        /// The largest voxel index per axis.
        max: [usize; 3],
    },
}

impl Plane {
    /// Checks the normal.
    pub fn validate(&self) -> Result<(), ClipError> {
        let n = self.normal;
        if !(n.is_finite() && self.point.is_finite() && n.length_squared() > 0.0) {
            return Err(ClipError::ZeroNormal(n.to_array()));
        }
        Ok(())
    }

    /// The plane in voxel space as `(n_v, d)` with the kept side `n_v·v ≥ d`.
    pub fn in_voxel_space(&self, geometry: &Geometry) -> (DVec3, f64) {
        // p = W v + o, so n·(W v + o − q) ≥ 0 ⇔ (Wᵀn)·v ≥ n·(q − o).
        let w: DMat3 = geometry.world_from_voxel_linear();
        let n = self.normal.normalize();
        (w.transpose() * n, n.dot(self.point - DVec3::from(geometry.origin())))
    }
}

/// The kept part of the volume: an optional crop box and up to six planes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Clip {
    /// Crop box (voxels); `None` keeps the whole bounds.
    pub crop: Option<CropBox>,
    /// Clip planes (world).
    pub planes: Vec<Plane>,
}

impl Clip {
    /// From the flat forms of the CLI and scene files: a crop box `x0,x1,y0,y1,z0,z1` (voxels)
    /// and planes `x,y,z,a,b,c` (a point and a normal, world).
    pub fn from_lists(crop: Option<[f64; 6]>, planes: &[[f64; 6]]) -> Clip {
        Clip {
            crop: crop.map(|c| CropBox { lo: [c[0], c[2], c[4]], hi: [c[1], c[3], c[5]] }),
            planes: planes
                .iter()
                .map(|p| Plane {
                    point: DVec3::new(p[0], p[1], p[2]),
                    normal: DVec3::new(p[3], p[4], p[5]),
                })
                .collect(),
        }
    }

    /// True when nothing is cut away: no crop box and no planes.
    pub fn is_empty(&self) -> bool {
        self.crop.is_none() && self.planes.is_empty()
    }

    /// Checks the box against the volume and the planes' normals.
    pub fn validate(&self, geometry: &Geometry) -> Result<(), ClipError> {
        if self.planes.len() > MAX_CLIP_PLANES {
            return Err(ClipError::TooManyPlanes(self.planes.len()));
        }
        for p in &self.planes {
            p.validate()?;
        }
        if let Some(c) = &self.crop {
            let max = geometry.dims().map(|n| n - 1);
            let inside = (0..3).all(|a| {
                c.lo[a].is_finite()
                    && c.hi[a].is_finite()
                    && c.lo[a] >= 0.0
                    && c.hi[a] <= max[a] as f64
                    && c.lo[a] <= c.hi[a]
            });
            if !inside {
                return Err(ClipError::CropOutside { lo: c.lo, hi: c.hi, max });
            }
        }
        Ok(())
    }
}
