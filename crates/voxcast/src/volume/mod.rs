//! The volume: a uniform grid of voxels kept in their native type.

mod bricks;
mod cells;
mod geometry;
mod macrocells;
mod normals;
mod stats;
mod storage;
mod summary;
mod voxel;

pub use bricks::{Brick, BrickError, BrickGrid, DEFAULT_BRICK};
pub use cells::{corner_nodes, dual_grid};
pub use geometry::{validate_dims, Geometry, MAX_VOXELS};
pub use macrocells::{FineCells, Macrocells, FINE_CELL, FINE_MARGINS, MACROCELL, SUPERBLOCK};
pub use normals::{EncodedNormals, NORMAL_BYTES_PER_VOXEL};
pub use stats::{Histogram, Span, ValueRange};
pub use storage::{VoxelBuffer, Voxels};
pub use summary::{ValueSummary, SUMMARY_BINS};
pub use voxel::{Voxel, VoxelType};

use std::sync::{Arc, OnceLock};
use thiserror::Error;

/// What can be wrong with a volume being built.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum VolumeError {
    /// A dimension is zero.
    #[error("dims {0:?} must all be at least 1")]
    ZeroDims([usize; 3]),
    /// More voxels than [`MAX_VOXELS`] (or the product overflows).
    #[error("dims {dims:?} exceed the limit of {max_voxels} voxels")]
    TooLarge {
        /// The dims asked for.
        dims: [usize; 3],
        /// The limit.
        max_voxels: u64,
    },
    /// A spacing is zero, negative or not finite.
    #[error("spacing {0:?} must be finite and positive")]
    InvalidSpacing([f64; 3]),
    /// An origin component is not finite.
    #[error("origin {0:?} must be finite")]
    InvalidOrigin([f64; 3]),
    /// The direction matrix cannot be inverted.
    #[error("the direction matrix is singular")]
    SingularDirection,
    /// The data length does not match the dims.
    #[error("{found} voxels given for dims {dims:?} ({expected} expected)")]
    LengthMismatch {
        /// The dims.
        dims: [usize; 3],
        /// Voxels the dims need.
        expected: usize,
        /// Voxels given.
        found: usize,
    },
}

/// The voxels of a volume in their native type, x fastest, then y, then z, wherever they
/// are kept ([`Voxels`]: a `Vec`, a memory map, a buffer owned by another runtime).
/// `VoxelData::U8(vec.into())` makes one from a `Vec`.
#[derive(Debug, Clone, PartialEq)]
pub enum VoxelData {
    /// Unsigned 8-bit voxels.
    U8(Voxels<u8>),
    /// Unsigned 16-bit voxels.
    U16(Voxels<u16>),
    /// Signed 16-bit voxels.
    I16(Voxels<i16>),
    /// 32-bit float voxels.
    F32(Voxels<f32>),
}

/// Calls `$body` with `$v` bound to the typed slice (`&[T]`) inside a [`VoxelData`]: the one
/// place where the voxel type is matched, so that the code inside is monomorphised per type
/// and reads a plain slice, wherever the voxels are kept.
#[macro_export]
macro_rules! with_voxels {
    ($data:expr, $v:ident => $body:expr) => {
        match $data {
            $crate::volume::VoxelData::U8(voxels) => {
                let $v: &[u8] = voxels.as_slice();
                $body
            }
            $crate::volume::VoxelData::U16(voxels) => {
                let $v: &[u16] = voxels.as_slice();
                $body
            }
            $crate::volume::VoxelData::I16(voxels) => {
                let $v: &[i16] = voxels.as_slice();
                $body
            }
            $crate::volume::VoxelData::F32(voxels) => {
                let $v: &[f32] = voxels.as_slice();
                $body
            }
        }
    };
}

impl VoxelData {
    /// The storage type.
    pub fn voxel_type(&self) -> VoxelType {
        match self {
            VoxelData::U8(_) => VoxelType::U8,
            VoxelData::U16(_) => VoxelType::U16,
            VoxelData::I16(_) => VoxelType::I16,
            VoxelData::F32(_) => VoxelType::F32,
        }
    }
    /// Number of voxels.
    pub fn len(&self) -> usize {
        with_voxels!(self, v => v.len())
    }
    /// True when there are no voxels.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Voxel `index` as `f32`.
    pub fn value_f32(&self, index: usize) -> f32 {
        with_voxels!(self, v => v[index].to_f32())
    }
    /// Builds typed data of `ty` from `f32` values, rounding and saturating for integer types.
    pub fn from_f32(ty: VoxelType, values: impl Iterator<Item = f32>) -> VoxelData {
        match ty {
            VoxelType::U8 => VoxelData::U8(values.map(u8::from_f32).collect::<Vec<_>>().into()),
            VoxelType::U16 => VoxelData::U16(values.map(u16::from_f32).collect::<Vec<_>>().into()),
            VoxelType::I16 => VoxelData::I16(values.map(i16::from_f32).collect::<Vec<_>>().into()),
            VoxelType::F32 => VoxelData::F32(values.collect::<Vec<_>>().into()),
        }
    }
}

/// A volume: its grid and its voxels. Immutable after construction.
#[derive(Debug, Clone, PartialEq)]
pub struct Volume {
    geometry: Geometry,
    data: VoxelData,
    range: ValueRange,
    derived: Derived,
}

/// What is computed from the voxels on first use and kept with them.
#[derive(Debug, Clone, Default)]
struct Derived {
    macrocells: OnceLock<Arc<Macrocells>>,
    fine_cells: OnceLock<Arc<FineCells>>,
    max_gradient: OnceLock<f64>,
    summary: OnceLock<Arc<ValueSummary>>,
    normals: normals::NormalsCache,
}

impl PartialEq for Derived {
    /// Derived data follows from the voxels: it never makes two volumes differ.
    fn eq(&self, _: &Derived) -> bool {
        true
    }
}

impl Volume {
    /// A volume from a grid and voxels; the voxel count must match the dims.
    pub fn new(geometry: Geometry, data: VoxelData) -> Result<Self, VolumeError> {
        let expected = geometry.voxel_count();
        if data.len() != expected {
            return Err(VolumeError::LengthMismatch {
                dims: geometry.dims(),
                expected,
                found: data.len(),
            });
        }
        let range = with_voxels!(&data, v => ValueRange::of(v));
        Ok(Volume { geometry, data, range, derived: Derived::default() })
    }

    /// A volume whose voxel (i, j, k) is `f(i, j, k)`, stored as `ty`.
    pub fn from_fn(
        geometry: Geometry,
        ty: VoxelType,
        f: impl Fn(usize, usize, usize) -> f32,
    ) -> Volume {
        let [nx, ny, nz] = geometry.dims();
        let values =
            (0..nz).flat_map(move |k| (0..ny).flat_map(move |j| (0..nx).map(move |i| (i, j, k))));
        let data = VoxelData::from_f32(ty, values.map(|(i, j, k)| f(i, j, k)));
        Volume::new(geometry, data).expect("from_fn builds exactly dims voxels")
    }

    /// The grid.
    pub fn geometry(&self) -> &Geometry {
        &self.geometry
    }
    /// The voxels.
    pub fn data(&self) -> &VoxelData {
        &self.data
    }
    /// Voxels along x, y, z.
    pub fn dims(&self) -> [usize; 3] {
        self.geometry.dims()
    }
    /// The storage type.
    pub fn voxel_type(&self) -> VoxelType {
        self.data.voxel_type()
    }
    /// Smallest and largest value (NaN voxels ignored) and the mean.
    pub fn value_range(&self) -> ValueRange {
        self.range
    }
    /// A histogram of the values over `bins` equal bins spanning the value range.
    pub fn histogram(&self, bins: usize) -> Histogram {
        with_voxels!(&self.data, v => Histogram::of(v, self.range, bins))
    }
    /// Voxel (i, j, k) as `f32`.
    pub fn value(&self, i: usize, j: usize, k: usize) -> f32 {
        self.data.value_f32(self.geometry.index(i, j, k))
    }

    /// The histograms of all values and of the border voxels ([`ValueSummary`]), built on
    /// first use and kept: what the default transfer function is derived from.
    pub fn value_summary(&self) -> Arc<ValueSummary> {
        self.derived
            .summary
            .get_or_init(|| {
                let dims = self.geometry.dims();
                Arc::new(with_voxels!(&self.data, v => ValueSummary::of(v, dims, self.range)))
            })
            .clone()
    }

    /// The min/max macrocell grid, built on first use and kept.
    pub fn macrocells(&self) -> Arc<Macrocells> {
        self.derived.macrocells.get_or_init(|| Arc::new(Macrocells::build(self))).clone()
    }

    /// The value ranges of blocks of [`FINE_CELL`]³ cells, built on first use and kept.
    pub fn fine_cells(&self) -> Arc<FineCells> {
        self.derived.fine_cells.get_or_init(|| Arc::new(FineCells::build(self))).clone()
    }

    /// The precomputed gradient normals ([`EncodedNormals`]) for the gradient matrix `world`
    /// and the vanishing threshold `min_gradient`: built on first use and kept with the
    /// volume (one set: other inputs replace them).
    pub fn encoded_normals(&self, world: glam::Mat3, min_gradient: f32) -> Arc<EncodedNormals> {
        self.derived.normals.get(self, world, min_gradient)
    }

    /// True once precomputed normals are held with the volume.
    pub fn has_encoded_normals(&self) -> bool {
        self.derived.normals.is_some()
    }

    /// `f(self)`, computed on first use and kept: the largest central-difference gradient
    /// magnitude, given how to compute it.
    pub fn max_gradient_with(&self, f: impl FnOnce(&Volume) -> f64) -> f64 {
        *self.derived.max_gradient.get_or_init(|| f(self))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_zero_and_absurd_dims() {
        assert!(matches!(Geometry::new([0, 4, 4]), Err(VolumeError::ZeroDims(_))));
        assert!(matches!(
            Geometry::new([100_000, 100_000, 100_000]),
            Err(VolumeError::TooLarge { .. })
        ));
        assert!(matches!(
            Geometry::new([usize::MAX, usize::MAX, 2]),
            Err(VolumeError::TooLarge { .. })
        ));
    }

    /// The grids of the largest data (8192³, out of core) are grids; one past 2⁴⁰ is not.
    #[test]
    fn grids_up_to_2_40_voxels() {
        let g = Geometry::new([8192, 8192, 8192]).unwrap();
        assert_eq!(g.voxel_count() as u64, 1 << 39);
        let bricks = BrickGrid::new(g.dims(), DEFAULT_BRICK).unwrap();
        assert_eq!(bricks.len(), 32 * 32 * 32);
        assert!(Geometry::new([1 << 14, 1 << 14, 1 << 12]).is_ok());
        assert!(matches!(
            Geometry::new([1 << 14, 1 << 14, (1 << 12) + 1]),
            Err(VolumeError::TooLarge { .. })
        ));
    }

    #[test]
    fn length_must_match_dims() {
        let g = Geometry::new([2, 2, 2]).unwrap();
        let err = Volume::new(g, VoxelData::U8(vec![0; 7].into())).unwrap_err();
        assert_eq!(err, VolumeError::LengthMismatch { dims: [2, 2, 2], expected: 8, found: 7 });
    }

    #[test]
    fn native_type_is_kept() {
        let g = Geometry::new([2, 1, 1]).unwrap();
        let v = Volume::new(g, VoxelData::I16(vec![-1000, 3000].into())).unwrap();
        assert_eq!(v.voxel_type(), VoxelType::I16);
        assert_eq!(v.value_range().min, -1000.0);
        assert_eq!(v.value_range().max, 3000.0);
        assert_eq!(v.value_range().mean, 1000.0);
    }

    #[test]
    fn world_and_voxel_maps_are_inverse() {
        let g = Geometry::with_spacing([4, 5, 6], [0.5, 2.0, 1.5])
            .unwrap()
            .with_origin([1.0, -2.0, 3.0])
            .unwrap()
            .with_direction([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
            .unwrap();
        let p = glam::DVec3::new(1.5, 2.25, 4.0);
        let w = g.world_from_voxel(p);
        // Column 0 of D is (0, 1, 0): i moves along +y by 0.5 per voxel.
        assert!((w - glam::DVec3::new(1.0 - 2.25 * 2.0, -2.0 + 0.75, 3.0 + 6.0)).length() < 1e-12);
        assert!((g.voxel_from_world(w) - p).length() < 1e-12);
    }
}
