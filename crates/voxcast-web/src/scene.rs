//! The page's scene: a [`voxcast_scene::Scene`] — the type `voxcast render --scene-file`
//! reads — plus what only the page has: the per-mode controls it draws, and the slice plane
//! placed by a normal and a position. A request may not name files ([`check_request`]);
//! the export ([`export`]) is the scene with every default made explicit.

use glam::DVec3;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use voxcast::camera::{Camera, Orbit, Projection};
use voxcast::render::ModeKind;
use voxcast::volume::{Geometry, ValueRange};
use voxcast_scene::{Scene, SceneError, View};

use crate::ApiError;

/// A scene error as a 400 with the scene's own words.
pub fn bad(e: SceneError) -> ApiError {
    ApiError::bad_request(e.to_string())
}

/// A control the page shows for one mode. The page turns the controls' values into scene
/// fields: `lmip-threshold` directly, `iso-value` and `iso-color` into one `iso` entry
/// `VALUE:#rrggbb`, `slice-normal` and `slice-position` into a [`SlicePlacement`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModeOption {
    /// The mode it belongs to.
    pub mode: ModeKind,
    /// The control's key in the page's state.
    pub field: &'static str,
    /// What the page labels it.
    pub label: &'static str,
    /// `range` (a slider from `min` to `max`), `choice` (one of `choices`) or `color`.
    pub kind: &'static str,
    /// Slider bounds.
    pub min: f64,
    /// Slider bounds.
    pub max: f64,
    /// The start value: a number, a choice or a `#rrggbb` colour.
    pub value: Value,
    /// The choices of a `choice`.
    pub choices: &'static [&'static str],
}

/// The slice normals the page offers: world axes, or the direction of projection.
pub const SLICE_NORMALS: &[&str] = &["z", "y", "x", "view"];

/// The per-mode controls for a volume with values in `range`: the LMIP threshold and the
/// isovalue over the data range (the isovalue's ends are f32 values inside it, since the
/// library checks the f32 iso value against the range), the iso colour, and the slice
/// plane's normal and position.
pub fn mode_options(range: &ValueRange) -> Vec<ModeOption> {
    let (lo, hi) = f32_inside(range.min, range.max);
    let mid = f64::from(((lo + hi) * 0.5).clamp(lo, hi));
    let (lo, hi) = (f64::from(lo), f64::from(hi));
    let option = |mode, field, label, kind, min, max, value| ModeOption {
        mode,
        field,
        label,
        kind,
        min,
        max,
        value,
        choices: &[],
    };
    let threshold = range.min + 0.3 * (range.max - range.min);
    let (lmip, iso, slice) = (ModeKind::Lmip, ModeKind::Iso, ModeKind::Slice);
    vec![
        option(
            lmip,
            "lmip-threshold",
            "threshold",
            "range",
            range.min,
            range.max,
            json!(threshold),
        ),
        option(iso, "iso-value", "isovalue", "range", lo, hi, json!(mid)),
        option(iso, "iso-color", "surface colour", "color", 0.0, 0.0, json!("#e6e6e6")),
        ModeOption {
            choices: SLICE_NORMALS,
            ..option(slice, "slice-normal", "normal", "choice", 0.0, 0.0, json!("z"))
        },
        option(slice, "slice-position", "position", "range", 0.0, 1.0, json!(0.5)),
    ]
}

/// The f32 values nearest to `[min, max]` from inside (`min` and `max` themselves when the
/// range is one value).
fn f32_inside(min: f64, max: f64) -> (f32, f32) {
    let (mut lo, mut hi) = (min as f32, max as f32);
    if f64::from(lo) < min {
        lo = next_f32(lo, true);
    }
    if f64::from(hi) > max {
        hi = next_f32(hi, false);
    }
    if lo > hi {
        (hi, hi)
    } else {
        (lo, hi)
    }
}

/// The f32 next to finite `x`, up or down (`f32::next_up` is newer than the MSRV).
fn next_f32(x: f32, up: bool) -> f32 {
    if !x.is_finite() {
        return x;
    }
    if x == 0.0 {
        let tiny = f32::from_bits(1);
        return if up { tiny } else { -tiny };
    }
    let bits = x.to_bits();
    f32::from_bits(if (x > 0.0) == up { bits + 1 } else { bits - 1 })
}

/// Where the page puts the slice plane: a normal (`x`, `y`, `z`: world axes; `view`: the
/// direction of projection) and a position along it, 0 to 1 across the volume's world
/// bounds. The server turns it into `slice-origin` and `slice-normal`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlicePlacement {
    /// `x`, `y`, `z` or `view`.
    pub normal: String,
    /// 0 to 1 along the normal across the bounds.
    pub position: f64,
}

impl SlicePlacement {
    /// The plane's point and normal (world) for `geometry` seen from `view`.
    pub fn resolve(
        &self,
        geometry: &Geometry,
        view: &View,
    ) -> Result<([f64; 3], [f64; 3]), ApiError> {
        if !(0.0..=1.0).contains(&self.position) {
            return Err(ApiError::bad_request(format!(
                "slice position {} must be between 0 and 1",
                self.position
            )));
        }
        let n = match self.normal.as_str() {
            "x" => DVec3::X,
            "y" => DVec3::Y,
            "z" => DVec3::Z,
            "view" => {
                let probe = match view {
                    View::Orbit(o) => {
                        let ortho = Orbit { projection: Projection::Orthographic, ..*o };
                        Camera::orbit(geometry, &ortho, 1, 1)
                    }
                    View::Axis(axis) => Camera::axis_view(geometry, *axis, Some((1, 1))),
                };
                probe.map_err(|e| ApiError::bad_request(e.to_string()))?.ray(0, 0).dir.normalize()
            }
            other => {
                return Err(ApiError::bad_request(format!(
                    "slice normal '{other}' (expected {})",
                    SLICE_NORMALS.join(", ")
                )))
            }
        };
        let along: Vec<f64> = geometry.world_corners().iter().map(|c| c.dot(n)).collect();
        let lo = along.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = along.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let centre = geometry.world_center();
        let t = lo + self.position * (hi - lo);
        let origin = centre + (t - centre.dot(n)) * n;
        Ok((origin.to_array(), n.to_array()))
    }
}

/// Refuses the keys a request may not carry: files are named by the server, not the page
/// (the volume by `volume`, the transfer function inline), and the level of detail is the
/// server's choice for each frame (`interacting` says which kind of frame it is).
pub fn check_request(scene: &Scene) -> Result<(), ApiError> {
    let file_keys = [
        ("input", scene.input.is_some()),
        ("tf", scene.tf.is_some()),
        ("tf2d", scene.tf2d.is_some()),
        ("dims", scene.dims.is_some()),
        ("type", scene.voxel_type.is_some()),
        ("spacing", scene.spacing.is_some()),
        ("endian", scene.endian.is_some()),
        ("header-bytes", scene.header_bytes.is_some()),
        ("frame", scene.frame.is_some()),
        ("series", scene.series.is_some()),
        ("channel", scene.channel.is_some()),
        ("level", scene.level.is_some()),
    ];
    match file_keys.iter().find(|(_, set)| *set) {
        Some(("level", _)) => Err(ApiError::bad_request(
            "'level' is chosen by the server for each frame ('interacting': true asks for a \
             coarse one)",
        )),
        Some((name, _)) => Err(ApiError::bad_request(format!(
            "'{name}' is set by the server; name the volume with 'volume' and send the \
             transfer function inline"
        ))),
        None => Ok(()),
    }
}

/// The scene file for `voxcast render --scene-file`: `scene` with every default explicit
/// (the slice plane too) on level 0's grid `finest` with values in `range`, the volume's
/// `input` (and raw layout) from `input`, and `tf` naming the transfer-function file saved
/// beside it.
pub fn export(
    scene: &Scene,
    input: &Scene,
    finest: &Geometry,
    range: &ValueRange,
    camera: &Camera,
    tf_file: &str,
) -> Result<Scene, ApiError> {
    let mut out = scene.explicit_parts(finest, range, camera).map_err(bad)?;
    out.input = input.input.clone();
    (out.dims, out.voxel_type, out.spacing) = (input.dims, input.voxel_type, input.spacing);
    (out.endian, out.header_bytes) = (input.endian, input.header_bytes);
    (out.frame, out.series) = (input.frame, input.series.clone());
    out.channel = input.channel;
    (out.tf, out.preset) = (Some(tf_file.into()), None);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_may_not_name_files() {
        for body in [
            r#"{"input": "a.raw"}"#,
            r#"{"tf2d": "t.json"}"#,
            r#"{"frame": 1}"#,
            r#"{"level": 1}"#,
            r#"{"channel": 0}"#,
        ] {
            let scene = Scene::from_json_str(body).unwrap();
            assert!(check_request(&scene).is_err(), "{body}");
        }
        assert!(check_request(&Scene::default()).is_ok());
    }

    #[test]
    fn isovalue_slider_ends_are_f32_values_inside_the_range() {
        let (lo, hi) = f32_inside(0.1, 0.7);
        assert!(f64::from(lo) >= 0.1 && f64::from(hi) <= 0.7);
        assert!(f64::from(next_f32(lo, false)) < 0.1 && f64::from(next_f32(hi, true)) > 0.7);
        assert_eq!(f32_inside(0.0, 255.0), (0.0, 255.0));
    }
}
