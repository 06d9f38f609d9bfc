//! `NativeVolume`: a library volume held for Python, made from a numpy array (in place, or
//! converted by the readers' scalar rule) or read from a file.

use std::sync::Arc;

use numpy::{
    PyArray3, PyArrayDescrMethods, PyReadonlyArray1, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::prelude::*;

use voxcast::volume::{VoxelData, Voxels};
use voxcast::{Geometry, Volume};
use voxcast_io::scalar::{decode_scalars, ScalarType};
use voxcast_io::{orientation_code, AnatomicalSpace, Endian, Limits};
use voxcast_scene::Scene;

use crate::errors::{scene_error, value_error};
use crate::shared::{borrowed_array, ArrayVoxels};

/// A volume: its grid, its voxels (in their native type, wherever they are kept), and what
/// its file said about it.
#[pyclass(frozen, module = "voxcast._voxcast")]
pub struct NativeVolume {
    /// The volume (shared with the renders running on it, which keep its derived data).
    pub volume: Arc<Volume>,
    /// The numpy array whose buffer the voxels are, where they are one.
    array: Option<Py<PyAny>>,
    format: Option<&'static str>,
    space: Option<String>,
    orientation: Option<String>,
    warnings: Vec<String>,
}

impl NativeVolume {
    fn made(
        volume: Volume,
        array: Option<Py<PyAny>>,
        space: Option<&str>,
    ) -> PyResult<NativeVolume> {
        refuse_without_finite_values(&volume)?;
        let space = space
            .map(|name| {
                AnatomicalSpace::from_nrrd(name)
                    .ok_or_else(|| value_error(format!("space '{name}' must be RAS, LAS or LPS")))
            })
            .transpose()?;
        Ok(NativeVolume {
            orientation: space.map(|s| orientation_code(volume.geometry().direction(), s)),
            space: space.map(|s| s.name().to_string()),
            volume: Arc::new(volume),
            array,
            format: None,
            warnings: Vec::new(),
        })
    }
}

#[pymethods]
impl NativeVolume {
    /// A volume reading `array` in place: a C-contiguous, aligned 3D array of uint8, uint16,
    /// int16 or float32 in native byte order, shape (z, y, x). Geometry in voxcast's x, y, z.
    /// `space` (RAS, LAS, LPS) names the patient space the geometry is in, where known.
    #[staticmethod]
    #[pyo3(signature = (array, spacing, origin, direction, space=None))]
    fn from_array(
        array: &Bound<'_, PyAny>,
        spacing: [f64; 3],
        origin: [f64; 3],
        direction: [[f64; 3]; 3],
        space: Option<&str>,
    ) -> PyResult<NativeVolume> {
        let untyped = array
            .cast::<PyUntypedArray>()
            .map_err(|_| value_error("a volume is made from a numpy array"))?;
        let dims = dims_of(untyped.shape())?;
        let geometry = geometry(dims, spacing, origin, direction)?;
        let py = array.py();
        let dtype = untyped.dtype();
        let not_in_place = || {
            value_error("the array must be C-contiguous, aligned and in native byte order to be read in place")
        };
        macro_rules! in_place {
            ($t:ty, $variant:ident) => {{
                let typed = array.cast::<PyArray3<$t>>().map_err(|_| not_in_place())?;
                let voxels = ArrayVoxels::new(typed).ok_or_else(not_in_place)?;
                VoxelData::$variant(Voxels::new(voxels))
            }};
        }
        let data = if dtype.is_equiv_to(&numpy::dtype::<u8>(py)) {
            in_place!(u8, U8)
        } else if dtype.is_equiv_to(&numpy::dtype::<u16>(py)) {
            in_place!(u16, U16)
        } else if dtype.is_equiv_to(&numpy::dtype::<i16>(py)) {
            in_place!(i16, I16)
        } else if dtype.is_equiv_to(&numpy::dtype::<f32>(py)) {
            in_place!(f32, F32)
        } else {
            return Err(value_error(format!(
                "dtype {} is not read in place (uint8, uint16, int16 and float32 are)",
                dtype.str()?
            )));
        };
        // The value range is one pass over the voxels: the interpreter runs on meanwhile.
        let volume = py.detach(|| Volume::new(geometry, data));
        let volume = volume.map_err(|e| value_error(e.to_string()))?;
        NativeVolume::made(volume, Some(array.clone().unbind()), space)
    }

    /// A volume converted from `bytes` (C order, native byte order) of scalar type `scalar`
    /// (int8, int32, uint32, int64, uint64, float64, or a native type), by the readers'
    /// rule: the smallest native type that holds every value exactly.
    #[staticmethod]
    #[pyo3(signature = (bytes, scalar, dims, spacing, origin, direction, space=None))]
    #[allow(clippy::too_many_arguments)]
    fn from_scalars(
        py: Python<'_>,
        bytes: PyReadonlyArray1<'_, u8>,
        scalar: &str,
        dims: [usize; 3],
        spacing: [f64; 3],
        origin: [f64; 3],
        direction: [[f64; 3]; 3],
        space: Option<&str>,
    ) -> PyResult<NativeVolume> {
        let ty = scalar_type(scalar)?;
        let geometry = geometry(dims, spacing, origin, direction)?;
        let bytes = bytes.as_slice().map_err(|e| value_error(e.to_string()))?;
        let expected = geometry.voxel_count().checked_mul(ty.size_bytes());
        if expected != Some(bytes.len()) {
            return Err(value_error(format!(
                "{} bytes given for dims {dims:?} of {scalar}",
                bytes.len()
            )));
        }
        let endian = if cfg!(target_endian = "big") { Endian::Big } else { Endian::Little };
        let volume = py.detach(|| Volume::new(geometry, decode_scalars(bytes, ty, endian)));
        let volume = volume.map_err(|e| value_error(e.to_string()))?;
        NativeVolume::made(volume, None, space)
    }

    /// Reads a file as `voxcast render` does: `options` is a scene (JSON) with the input and
    /// the reader's options (raw layout, frame, channel, level, series).
    #[staticmethod]
    fn open(py: Python<'_>, options: &str) -> PyResult<NativeVolume> {
        let scene = Scene::from_json_str(options).map_err(scene_error)?;
        let opened =
            py.detach(|| scene.open_volume_within(&Limits::default())).map_err(scene_error)?;
        let space = opened.space.map(|s| s.name());
        let mut made = NativeVolume::made(opened.volume, None, space)?;
        made.format = Some(opened.format);
        made.warnings = opened.warnings;
        Ok(made)
    }

    /// Voxels along x, y, z.
    #[getter]
    fn dims(&self) -> [usize; 3] {
        self.volume.dims()
    }
    /// Spacing along x, y, z (world units).
    #[getter]
    fn spacing(&self) -> [f64; 3] {
        self.volume.geometry().spacing()
    }
    /// World position of voxel (0, 0, 0).
    #[getter]
    fn origin(&self) -> [f64; 3] {
        self.volume.geometry().origin()
    }
    /// Direction cosines: column j is the world direction of voxel axis j (x, y, z).
    #[getter]
    fn direction(&self) -> [[f64; 3]; 3] {
        self.volume.geometry().direction()
    }
    /// The voxel type: u8, u16, i16 or f32.
    #[getter]
    fn voxel_type(&self) -> String {
        self.volume.voxel_type().to_string()
    }
    /// (min, max, mean) of the values, NaN ignored.
    #[getter]
    fn value_range(&self) -> (f64, f64, f64) {
        let r = self.volume.value_range();
        (r.min, r.max, r.mean)
    }
    /// The file's format, for a volume read from one.
    #[getter]
    fn format(&self) -> Option<&'static str> {
        self.format
    }
    /// The patient space the geometry is in, where the file defines one.
    #[getter]
    fn space(&self) -> Option<String> {
        self.space.clone()
    }
    /// The anatomical orientation code (e.g. LPS), where the file defines a space.
    #[getter]
    fn orientation(&self) -> Option<String> {
        self.orientation.clone()
    }
    /// What the reader warned about.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.warnings.clone()
    }
    /// True when the voxels are a numpy array's buffer, read in place.
    #[getter]
    fn shares_array(&self) -> bool {
        self.array.is_some()
    }

    /// The voxels as a numpy array of shape (z, y, x), without a copy: the array the volume
    /// was made from, or a read-only view of the voxels a file gave.
    fn array<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let me = slf.get();
        if let Some(array) = &me.array {
            return Ok(array.bind(slf.py()).clone());
        }
        let dims = me.volume.dims();
        let owner = slf.clone().into_any();
        Ok(voxcast::with_voxels!(me.volume.data(), v => borrowed_array(v, dims, owner)?.into_any()))
    }

    /// Counts of values in `bins` equal bins over the value range.
    fn histogram(&self, py: Python<'_>, bins: usize) -> PyResult<Vec<u64>> {
        if bins == 0 || bins > 1 << 20 {
            return Err(value_error(format!("bins {bins} must be between 1 and 1048576")));
        }
        let volume = self.volume.clone();
        Ok(py.detach(move || volume.histogram(bins).counts))
    }
}

/// The array's shape (z, y, x) as voxcast's dims (x, y, z).
fn dims_of(shape: &[usize]) -> PyResult<[usize; 3]> {
    match shape {
        [z, y, x] => Ok([*x, *y, *z]),
        _ => Err(value_error(format!(
            "a volume is a 3D array; this one has {} dimensions (shape {shape:?})",
            shape.len()
        ))),
    }
}

fn geometry(
    dims: [usize; 3],
    spacing: [f64; 3],
    origin: [f64; 3],
    direction: [[f64; 3]; 3],
) -> PyResult<Geometry> {
    let bad = |e: voxcast::volume::VolumeError| value_error(e.to_string());
    Geometry::with_spacing(dims, spacing)
        .map_err(bad)?
        .with_direction(direction)
        .map_err(bad)?
        .with_origin(origin)
        .map_err(bad)
}

fn scalar_type(name: &str) -> PyResult<ScalarType> {
    Ok(match name {
        "int8" => ScalarType::I8,
        "uint8" => ScalarType::U8,
        "int16" => ScalarType::I16,
        "uint16" => ScalarType::U16,
        "int32" => ScalarType::I32,
        "uint32" => ScalarType::U32,
        "int64" => ScalarType::I64,
        "uint64" => ScalarType::U64,
        "float32" => ScalarType::F32,
        "float64" => ScalarType::F64,
        other => return Err(value_error(format!("scalar type {other} is not converted"))),
    })
}

/// Refuses a float volume without a single finite value (all NaN or infinite): it has no
/// value range to classify.
fn refuse_without_finite_values(volume: &Volume) -> PyResult<()> {
    if let VoxelData::F32(v) = volume.data() {
        if !v.iter().any(|x| x.is_finite()) {
            return Err(value_error(
                "the volume has no finite value (every voxel is NaN or infinite): there is nothing to classify",
            ));
        }
    }
    Ok(())
}
