//! Memory shared with numpy, both ways: the one place in this crate with `unsafe` code.
//!
//! - [`ArrayVoxels`]: a numpy array's buffer read in place as a volume's voxels
//!   ([`voxcast::volume::VoxelBuffer`]), so that `voxcast.Volume(array)` copies nothing. The
//!   array object is held (a strong reference) for as long as any volume holds the voxels,
//!   so the buffer is neither freed nor reallocated (numpy does not resize an array that
//!   others reference).
//! - [`borrowed_array`]: a volume's voxels shown to numpy as a read-only array whose base is
//!   the Python object that holds the volume, so that `Volume.array` copies nothing either.
//!
//! What the interpreter does with an array's memory while voxcast reads it is the caller's
//! business, as with every extension that releases the GIL: writing to an array while a
//! render of it runs gives an undefined mix of old and new values (never a crash: the
//! buffer stays allocated). `docs/python.md` says so.

#![allow(unsafe_code)]

use numpy::ndarray::ArrayView3;
use numpy::{Element, PyArray3, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::IntoPyDict;

use voxcast::volume::{Voxel, VoxelBuffer};

/// A numpy array's voxels, read in place.
pub struct ArrayVoxels<T> {
    /// Keeps the array, and so its buffer, alive.
    _array: Py<PyArray3<T>>,
    /// The first voxel; `len` voxels follow, C order (x fastest in voxcast's terms).
    data: *const T,
    len: usize,
}

// SAFETY: the buffer is only ever read through `voxels` (shared references to plain
// numbers), and the `Py` handle is Send + Sync; the raw pointer is what stops the compiler
// from seeing that.
unsafe impl<T: Sync> Send for ArrayVoxels<T> {}
// SAFETY: as above: shared reads of plain numbers.
unsafe impl<T: Sync> Sync for ArrayVoxels<T> {}

impl<T: Element + Voxel> ArrayVoxels<T> {
    /// The voxels of `array`, which must be C-contiguous and aligned (the caller checks;
    /// `None` otherwise, and the caller copies).
    pub fn new(array: &Bound<'_, PyArray3<T>>) -> Option<Self> {
        let data = array.data() as *const T;
        let aligned = (data as usize).is_multiple_of(std::mem::align_of::<T>());
        if !(array.is_c_contiguous() && array.is_aligned() && aligned) {
            return None;
        }
        Some(ArrayVoxels { _array: array.clone().unbind(), data, len: array.len() })
    }
}

impl<T: Voxel> VoxelBuffer<T> for ArrayVoxels<T> {
    fn voxels(&self) -> &[T] {
        if self.len == 0 {
            return &[];
        }
        // SAFETY: `data` points at `len` initialised, aligned `T`s (checked in `new`), in a
        // buffer that `_array` keeps alive and in place for as long as `self` lives.
        unsafe { std::slice::from_raw_parts(self.data, self.len) }
    }
}

/// `voxels` (dims x, y, z) as a read-only numpy array of shape (z, y, x), whose base is
/// `owner`: the Python object that holds the volume these voxels belong to.
pub fn borrowed_array<'py, T: Element>(
    voxels: &[T],
    dims: [usize; 3],
    owner: Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray3<T>>> {
    let [nx, ny, nz] = dims;
    let view = ArrayView3::from_shape((nz, ny, nx), voxels)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
    // SAFETY: `owner` holds (through an `Arc`) the buffer `voxels` lies in, and that buffer is
    // never written or reallocated; numpy keeps `owner` alive as the array's base for as long
    // as the array (or any view of it) lives.
    let array = unsafe { PyArray3::borrow_from_array(&view, owner) };
    array.call_method("setflags", (), Some(&[("write", false)].into_py_dict(array.py())?))?;
    Ok(array)
}
