//! One frame: a scene (the keyword arguments, as the scene file's JSON) resolved against a
//! volume and rendered by the library, exactly as `voxcast render` renders it.

use std::sync::{Arc, Mutex, OnceLock};

use numpy::{PyArray1, PyArrayMethods};
use std::ffi::CString;

use pyo3::exceptions::{PyKeyboardInterrupt, PyUserWarning};
use pyo3::prelude::*;

use voxcast::composite::Background;
use voxcast::render::RenderError;
use voxcast_scene::Scene;

use crate::detach::detached;
use crate::errors::{render_error, scene_error, value_error};
use crate::volume::NativeVolume;

/// The largest thread count accepted (as the CLI's `--threads`).
const MAX_THREADS: usize = 1024;

/// The work a frame of `volume` as `scene` asks for, known before it starts (the library's
/// `Resolved::work`): the rays, the most samples a ray can take, and their product.
#[pyfunction]
#[pyo3(signature = (volume, scene, tf=None))]
pub fn work(
    volume: &Bound<'_, NativeVolume>,
    scene: &str,
    tf: Option<&str>,
) -> PyResult<(u64, u64, u64)> {
    let scene = Scene::from_json_str(scene).map_err(scene_error)?;
    if scene.input.is_some() {
        return Err(value_error("a render of a volume takes no input"));
    }
    let volume = volume.get().volume.clone();
    let frame = scene.resolve(&volume, tf).map_err(scene_error)?;
    let work = frame.work(volume.geometry());
    Ok((work.rays, work.samples_per_ray, work.samples()))
}

/// Renders `volume` as `scene` (JSON, the scene file's keys) asks, the transfer function
/// given inline (`tf`: voxcast or ParaView JSON) or by the scene. Returns the image as an
/// (H, W, 4) array — uint8 (`round(clamp(x, 0, 1)·255)`, as the CLI's PNG) or float32
/// (straight RGBA) — and whether its alpha matters (a transparent background).
#[pyfunction]
#[pyo3(signature = (volume, scene, tf=None, threads=None, float=false))]
pub fn render<'py>(
    py: Python<'py>,
    volume: &Bound<'py, NativeVolume>,
    scene: &str,
    tf: Option<&str>,
    threads: Option<usize>,
    float: bool,
) -> PyResult<(Bound<'py, PyAny>, bool)> {
    let scene = Scene::from_json_str(scene).map_err(scene_error)?;
    if scene.input.is_some() {
        return Err(value_error("a render of a volume takes no input"));
    }
    let volume = volume.get().volume.clone();
    let frame = scene.resolve(&volume, tf).map_err(scene_error)?;
    if let Some(warning) = scene.preset_warning(&volume.value_range()) {
        // The CLI's warning line, in keywords, as a Python warning (an error where the
        // warnings filter says so).
        let text = CString::new(warning.replace("--preset ", "preset=")).unwrap_or_default();
        PyErr::warn(py, &py.get_type::<PyUserWarning>(), &text, 1)?;
    }
    if let Some(warning) = frame.work_warning(volume.geometry()) {
        // Above the library's LONG_FRAME_SAMPLES, before the render starts.
        let text = CString::new(warning).unwrap_or_default();
        PyErr::warn(py, &py.get_type::<PyUserWarning>(), &text, 1)?;
    }
    let pool = pool(threads)?;
    let rendered = detached(py, |cancel| {
        let run = || {
            voxcast::render::render_cancellable(
                &volume,
                &frame.camera,
                &frame.transfer,
                &frame.settings,
                Some(cancel),
            )
        };
        match &pool {
            Some(pool) => pool.install(run),
            None => run(),
        }
    })?;
    let image = match rendered {
        Ok((image, _stats)) => image,
        Err(RenderError::Cancelled) => {
            return Err(PyKeyboardInterrupt::new_err("render cancelled"))
        }
        Err(e) => return Err(render_error(e)),
    };
    let alpha = frame.settings.background == Background::Transparent;
    let shape = [image.height(), image.width(), 4];
    let array = if float {
        let values: Vec<f32> = image.pixels().iter().flat_map(|p| p.to_array()).collect();
        PyArray1::from_vec(py, values).reshape(shape)?.into_any()
    } else {
        PyArray1::from_vec(py, image.to_rgba8()).reshape(shape)?.into_any()
    };
    Ok((array, alpha))
}

/// A pool and its thread count.
type Kept = (usize, Arc<rayon::ThreadPool>);

/// The worker pool for `threads` (`None` or 0: rayon's global pool, all cores). The last
/// pool made is kept (one: its workers idle between frames), as the CLI keeps one for a
/// whole bench, so that frames with the same count do not pay for starting their workers.
fn pool(threads: Option<usize>) -> PyResult<Option<Arc<rayon::ThreadPool>>> {
    static LAST: OnceLock<Mutex<Option<Kept>>> = OnceLock::new();
    let n = match threads {
        None | Some(0) => return Ok(None),
        Some(n) if n > MAX_THREADS => {
            return Err(value_error(format!("threads={n} is more than {MAX_THREADS}")))
        }
        Some(n) => n,
    };
    let mut last = LAST.get_or_init(Default::default).lock().unwrap_or_else(|e| e.into_inner());
    if let Some((count, pool)) = last.as_ref() {
        if *count == n {
            return Ok(Some(pool.clone()));
        }
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .map_err(|e| value_error(e.to_string()))?;
    let pool = Arc::new(pool);
    *last = Some((n, pool.clone()));
    Ok(Some(pool))
}
