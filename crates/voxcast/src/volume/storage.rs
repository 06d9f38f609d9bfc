//! Where a volume's voxels live: the storage seam.
//!
//! A [`Voxels<T>`] is a shared handle to a buffer of voxels of one native type that
//! something owns — a `Vec` (the readers' and phantoms' voxels), a memory map of a raw file,
//! an array another runtime holds (a numpy array). The buffer is kept alive as long as any
//! volume (or clone of one) refers to it, and it is never written. The renderers borrow the
//! plain slice once per frame ([`crate::with_voxels`]), so the samplers and the ray-packet
//! kernel read `&[T]` exactly as before: the seam costs nothing per sample. Cloning a volume
//! clones the handle, not the voxels.

use std::fmt;
use std::ops::Deref;
use std::sync::Arc;

use super::Voxel;

/// A buffer of voxels owned elsewhere, x fastest, then y, then z. The slice it gives must
/// not change while the buffer lives (the volume's value range and derived data are
/// computed from it once).
pub trait VoxelBuffer<T>: Send + Sync {
    /// The voxels.
    fn voxels(&self) -> &[T];
}

impl<T: Voxel> VoxelBuffer<T> for Vec<T> {
    fn voxels(&self) -> &[T] {
        self
    }
}

/// The voxels of one native type, in a buffer shared by every volume that holds them.
#[derive(Clone)]
pub struct Voxels<T: Voxel> {
    buffer: Arc<dyn VoxelBuffer<T>>,
}

impl<T: Voxel> Voxels<T> {
    /// Takes ownership of `buffer`.
    pub fn new(buffer: impl VoxelBuffer<T> + 'static) -> Self {
        Voxels { buffer: Arc::new(buffer) }
    }

    /// Shares a buffer that others hold too (it stays alive while any holder does).
    pub fn shared(buffer: Arc<dyn VoxelBuffer<T>>) -> Self {
        Voxels { buffer }
    }

    /// The voxels as a slice.
    #[inline]
    pub fn as_slice(&self) -> &[T] {
        self.buffer.voxels()
    }
}

impl<T: Voxel> Deref for Voxels<T> {
    type Target = [T];
    #[inline]
    fn deref(&self) -> &[T] {
        self.as_slice()
    }
}

impl<T: Voxel> AsRef<[T]> for Voxels<T> {
    fn as_ref(&self) -> &[T] {
        self.as_slice()
    }
}

impl<T: Voxel> From<Vec<T>> for Voxels<T> {
    fn from(voxels: Vec<T>) -> Self {
        Voxels::new(voxels)
    }
}

impl<T: Voxel> PartialEq for Voxels<T> {
    /// The same values in the same order (wherever they are kept).
    fn eq(&self, other: &Self) -> bool {
        self.as_slice() == other.as_slice()
    }
}

impl<T: Voxel> fmt::Debug for Voxels<T> {
    /// The type and the count, not the voxels (there may be billions).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Voxels<{}>({} voxels)", T::TYPE, self.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A buffer owned by someone else, which counts its holders.
    struct Foreign(Vec<u16>);

    impl VoxelBuffer<u16> for Foreign {
        fn voxels(&self) -> &[u16] {
            &self.0
        }
    }

    #[test]
    fn a_buffer_owned_elsewhere_is_read_in_place_and_kept_alive() {
        let owner: Arc<dyn VoxelBuffer<u16>> = Arc::new(Foreign(vec![1, 2, 3, 65535]));
        let voxels = Voxels::shared(owner.clone());
        assert_eq!(voxels.as_ptr(), owner.voxels().as_ptr(), "no copy");
        assert_eq!(Arc::strong_count(&owner), 2);
        let copy = voxels.clone();
        drop(voxels);
        assert_eq!(&copy[..], &[1, 2, 3, 65535]);
        assert_eq!(copy, Voxels::from(vec![1u16, 2, 3, 65535]));
        assert_eq!(format!("{copy:?}"), "Voxels<u16>(4 voxels)");
    }
}
