//! The native module of the `voxcast` Python package (`voxcast._voxcast`): the library's
//! volumes, renderer and encoders for the Python layer in `python/voxcast/`, which gives
//! them their Python manners (keyword arguments, numpy images, transfer functions). No
//! rendering logic lives here: a frame is a [`voxcast_scene::Scene`] resolved and rendered
//! by the library, as the CLI does it.

mod detach;
mod encode;
mod errors;
mod render;
mod shared;
mod volume;

use pyo3::prelude::*;

/// The module.
#[pymodule]
fn _voxcast(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<volume::NativeVolume>()?;
    m.add_function(wrap_pyfunction!(render::render, m)?)?;
    m.add_function(wrap_pyfunction!(render::work, m)?)?;
    m.add_function(wrap_pyfunction!(encode::encode_image, m)?)?;
    m.add_function(wrap_pyfunction!(encode::save_image, m)?)?;
    m.add_function(wrap_pyfunction!(encode::encode_frames, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("PRESETS", voxcast::classify::PRESET_NAMES.to_vec())?;
    let limits = voxcast_io::Limits::default();
    m.add("MAX_COPY_VOXELS", limits.max_voxels)?;
    m.add("MAX_COPY_BYTES", limits.max_bytes)?;
    m.add("MAX_VOXELS", voxcast::volume::MAX_VOXELS)?;
    Ok(())
}
