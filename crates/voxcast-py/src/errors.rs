//! The library's errors as Python exceptions: `OSError` for files, `ValueError` for options,
//! with the library's message and the scene's keys written as Python keywords.

use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::PyErr;

use voxcast::render::RenderError;
use voxcast_scene::SceneError;

/// A `ValueError` with `message`.
pub fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// An `OSError` with `message`.
pub fn io_error(message: impl Into<String>) -> PyErr {
    PyOSError::new_err(message.into())
}

/// A scene's error: files that cannot be read or decoded are `OSError`, the rest
/// `ValueError`, the keys named as keyword arguments (`lmip_threshold`, not `lmip-threshold`).
pub fn scene_error(e: SceneError) -> PyErr {
    let keyword = |key: &str| key.replace('-', "_");
    match &e {
        SceneError::Read { .. } | SceneError::Input(_) => io_error(e.to_string()),
        SceneError::ModeOnly { key, mode, given } => {
            value_error(format!("{} applies to mode='{mode}', not '{given}'", keyword(key)))
        }
        SceneError::NeedsShading => {
            value_error("ambient, diffuse, specular and shininess need shading=True")
        }
        SceneError::Needs { key, value, needs, needs_value } => {
            let given = value.map_or(keyword(key), |v| format!("{}='{v}'", keyword(key)));
            let needs_value =
                if *needs_value == "on" { "True".into() } else { format!("'{needs_value}'") };
            value_error(format!("{given} needs {}={needs_value}", keyword(needs)))
        }
        SceneError::RayCastOnly { key, strategy } => {
            value_error(format!("{} applies to strategy='raycast', not '{strategy}'", keyword(key)))
        }
        SceneError::AxisView { key } => value_error(format!(
            "view= is an orthographic axis view; it cannot be combined with {}",
            keyword(key)
        )),
        SceneError::PreIntegratedWith2d => {
            value_error("preintegrated applies to the 1D transfer function, not with tf2d")
        }
        // The keywords become the scene's JSON: serde's position in it means nothing here.
        SceneError::Malformed(json) => {
            let text = json.to_string();
            let at = text.rfind(" at line ").unwrap_or(text.len());
            value_error(&text[..at])
        }
        _ => value_error(e.to_string()),
    }
}

/// A render's error (cancellation is handled before this: it is the interrupt's exception).
pub fn render_error(e: RenderError) -> PyErr {
    scene_error(SceneError::Render(e))
}
