//! Scene options: the fields of `voxcast render`'s scene file (`SceneArgs` in
//! `crates/voxcast-cli/src/scene.rs`, kebab-case JSON), as the page sends them and as
//! [`SceneOptions::export`] writes them back for `voxcast render --scene-file`.
//!
//! The page sends every option as a scene field, so a new library option is a new field
//! here, one line in [`SceneOptions::settings`] and one control on the page. The field
//! names, defaults and checks must stay those of the CLI (`SceneArgs::settings`,
//! `settings_for`, `parse_iso`, `camera`); `crates/voxcast-cli/tests/serve.rs` checks
//! exports against `voxcast render`, pixel for pixel.

use glam::DVec3;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::str::FromStr;

use voxcast::camera::{AxisView, Camera, Orbit, Projection};
use voxcast::classify::{preset, TransferFunction};
use voxcast::composite::Background;
use voxcast::render::{Clip, IsoSurface, Mode, Order, Plane, RenderSettings};
use voxcast::sample::Filter;
use voxcast::shade::BlinnPhong;
use voxcast::volume::{Geometry, ValueRange, VoxelType};
use voxcast::Volume;

use crate::ApiError;

/// The mode names the viewer offers when the library's [`Mode`] parses them (the list in
/// docs/conventions.md, "Names"), so a mode the library gains appears on the page by itself.
pub const MODE_NAMES: &[&str] = &["dvr", "mip", "minip", "lmip", "average", "iso", "slice"];

/// The default image size (the CLI's).
pub const DEFAULT_SIZE: (usize, usize) = (512, 512);

/// The modes where shading applies (the CLI's rule); iso is always lit, shading only sets
/// the coefficients.
pub const SHADING_MODES: &[&str] = &["dvr", "iso"];

/// The modes this build of the library renders.
pub fn available_modes() -> Vec<&'static str> {
    MODE_NAMES.iter().copied().filter(|m| Mode::from_str(m).is_ok()).collect()
}

/// Render options with the CLI's scene-file names; every field optional.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
#[allow(missing_docs)] // the fields are documented by the CLI's `voxcast render --help`
pub struct SceneOptions {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub input: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dims: Option<[usize; 3]>,
    #[serde(rename = "type", skip_serializing_if = "Option::is_none")]
    pub voxel_type: Option<VoxelType>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spacing: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub endian: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub header_bytes: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mode: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub order: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ert: Option<f32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jitter: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub filter: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lmip_threshold: Option<f32>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub iso: Vec<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slice_origin: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slice_normal: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crop: Option<[f64; 6]>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub clip_plane: Vec<[f64; 6]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tf: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shading: Option<bool>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ambient: Option<f32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diffuse: Option<f32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub specular: Option<f32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shininess: Option<f32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub view: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub azimuth: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub elevation: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub roll: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zoom: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fov: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pan: Option<[f64; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub projection: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub size: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub background: Option<String>,
}

/// A control the page shows for one mode. The page turns the controls' values into scene
/// fields: `lmip-threshold` directly, `iso-value` and `iso-color` into one `iso` entry
/// `VALUE:#rrggbb`, `slice-normal` and `slice-position` into a [`SlicePlacement`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModeOption {
    /// The mode it belongs to.
    pub mode: &'static str,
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
    vec![
        option(
            "lmip",
            "lmip-threshold",
            "threshold",
            "range",
            range.min,
            range.max,
            json!(threshold),
        ),
        option("iso", "iso-value", "isovalue", "range", lo, hi, json!(mid)),
        option("iso", "iso-color", "surface colour", "color", 0.0, 0.0, json!("#e6e6e6")),
        ModeOption {
            choices: SLICE_NORMALS,
            ..option("slice", "slice-normal", "normal", "choice", 0.0, 0.0, json!("z"))
        },
        option("slice", "slice-position", "position", "range", 0.0, 1.0, json!(0.5)),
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

/// Where the camera looks from: an orbit or an axis view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum View {
    /// VTK's orbit camera.
    Orbit(Orbit),
    /// An orthographic view along a voxel axis.
    Axis(AxisView),
}

fn parse<T: FromStr<Err = String>>(value: &Option<String>) -> Result<Option<T>, ApiError> {
    value.as_deref().map(T::from_str).transpose().map_err(ApiError::bad_request)
}

impl SceneOptions {
    /// The mode (dvr when absent).
    pub fn mode(&self) -> Result<Mode, ApiError> {
        Ok(parse::<Mode>(&self.mode)?.unwrap_or_default())
    }

    /// The render settings, validated as the CLI's `SceneArgs::settings` validates them
    /// (before the volume is known: slice mode may still lack its plane).
    pub fn settings(&self) -> Result<RenderSettings, ApiError> {
        let d = RenderSettings::default();
        let bad = |e: String| ApiError::bad_request(e);
        let shading = self.shading()?;
        // `..d` keeps the fields the library adds at their defaults until they get a line here.
        #[allow(clippy::needless_update)]
        let settings = RenderSettings {
            mode: self.mode()?,
            step: self.step.unwrap_or(d.step),
            order: parse::<Order>(&self.order)?.unwrap_or(d.order),
            early_ray_termination: self.ert.unwrap_or(d.early_ray_termination),
            filter: parse::<Filter>(&self.filter)?.unwrap_or(d.filter),
            shading,
            background: match &self.background {
                Some(b) => parse_background(b)?,
                None => d.background,
            },
            jitter: self.jitter.unwrap_or(false),
            lmip_threshold: self.lmip_threshold.unwrap_or(0.0),
            isosurfaces: self.iso.iter().map(|s| parse_iso(s)).collect::<Result<_, _>>()?,
            slice_plane: self.slice_origin.map(|o| Plane {
                point: o.into(),
                normal: self.slice_normal.unwrap_or([0.0, 0.0, 1.0]).into(),
            }),
            clip: Clip::from_lists(self.crop, &self.clip_plane),
            ..d
        };
        let mode_only = [
            ("lmip-threshold", self.lmip_threshold.is_some(), Mode::Lmip),
            ("iso", !self.iso.is_empty(), Mode::Iso),
            ("slice-origin", self.slice_origin.is_some(), Mode::Slice),
            ("slice-normal", self.slice_normal.is_some(), Mode::Slice),
        ];
        for (field, given, mode) in mode_only {
            if given && settings.mode != mode {
                return Err(bad(format!(
                    "{field} applies to mode {}, not {}",
                    mode_name(mode),
                    mode_name(settings.mode)
                )));
            }
        }
        if (settings.mode.is_projection() || settings.mode == Mode::Slice)
            && settings.shading.is_some()
        {
            return Err(bad(format!(
                "shading applies to dvr and iso, not to {}",
                mode_name(settings.mode)
            )));
        }
        if settings.mode != Mode::Slice || settings.slice_plane.is_some() {
            settings.validate().map_err(|e| bad(e.to_string()))?;
        }
        Ok(settings)
    }

    /// The render settings for `volume` (the CLI's `SceneArgs::settings_for`): the slice
    /// plane through the world centre when none is given, checked against the volume.
    pub fn settings_for(&self, volume: &Volume) -> Result<RenderSettings, ApiError> {
        let mut settings = self.settings()?;
        if settings.mode == Mode::Slice && settings.slice_plane.is_none() {
            settings.slice_plane = Some(Plane {
                point: volume.geometry().world_center(),
                normal: self.slice_normal.unwrap_or([0.0, 0.0, 1.0]).into(),
            });
        }
        settings.validate_for(volume).map_err(|e| ApiError::bad_request(e.to_string()))?;
        Ok(settings)
    }

    fn shading(&self) -> Result<Option<BlinnPhong>, ApiError> {
        let coefficients = [self.ambient, self.diffuse, self.specular, self.shininess];
        if !self.shading.unwrap_or(false) {
            if coefficients.iter().any(Option::is_some) {
                return Err(ApiError::bad_request(
                    "ambient, diffuse, specular and shininess need shading on",
                ));
            }
            return Ok(None);
        }
        let s = BlinnPhong::default();
        Ok(Some(BlinnPhong {
            ambient: self.ambient.unwrap_or(s.ambient),
            diffuse: self.diffuse.unwrap_or(s.diffuse),
            specular: self.specular.unwrap_or(s.specular),
            shininess: self.shininess.unwrap_or(s.shininess),
        }))
    }

    /// The image size, `None` for an axis view's one pixel per voxel.
    pub fn size(&self) -> Result<Option<(usize, usize)>, ApiError> {
        let Some(s) = &self.size else { return Ok(None) };
        let bad = || ApiError::bad_request(format!("size '{s}' must be WxH"));
        let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
        let w = w.trim().parse::<usize>().map_err(|_| bad())?;
        let h = h.trim().parse::<usize>().map_err(|_| bad())?;
        Ok(Some((w, h)))
    }

    /// The camera placement. An axis view takes none of the orbit fields (the CLI's rule).
    pub fn view(&self) -> Result<View, ApiError> {
        if let Some(axis) = parse::<AxisView>(&self.view)? {
            let orbit_fields = [
                ("azimuth", self.azimuth.is_some()),
                ("elevation", self.elevation.is_some()),
                ("roll", self.roll.is_some()),
                ("zoom", self.zoom.is_some()),
                ("fov", self.fov.is_some()),
                ("pan", self.pan.is_some()),
                ("projection perspective", self.projection.as_deref() == Some("perspective")),
            ];
            if let Some((field, _)) = orbit_fields.iter().find(|(_, set)| *set) {
                return Err(ApiError::bad_request(format!(
                    "view is an orthographic axis view; it cannot be combined with {field}"
                )));
            }
            return Ok(View::Axis(axis));
        }
        let d = Orbit::default();
        // `..d` keeps the fields the library adds at their defaults until they get a line here.
        #[allow(clippy::needless_update)]
        Ok(View::Orbit(Orbit {
            azimuth: self.azimuth.unwrap_or(d.azimuth),
            elevation: self.elevation.unwrap_or(d.elevation),
            roll: self.roll.unwrap_or(d.roll),
            zoom: self.zoom.unwrap_or(d.zoom),
            fov: self.fov.unwrap_or(d.fov),
            projection: parse::<Projection>(&self.projection)?.unwrap_or(d.projection),
            pan: self.pan.unwrap_or(d.pan),
            ..d
        }))
    }

    /// The camera for `view` at `size` (`None`: the axis view's one pixel per voxel, the
    /// orbit's [`DEFAULT_SIZE`]), as the CLI's `SceneArgs::camera` makes it.
    pub fn camera(
        &self,
        geometry: &Geometry,
        view: &View,
        size: Option<(usize, usize)>,
    ) -> Result<Camera, ApiError> {
        let camera = match view {
            View::Axis(axis) => Camera::axis_view(geometry, *axis, size),
            View::Orbit(orbit) => {
                let (w, h) = size.unwrap_or(DEFAULT_SIZE);
                Camera::orbit(geometry, orbit, w, h)
            }
        };
        camera.map_err(|e| ApiError::bad_request(e.to_string()))
    }

    /// The transfer function: inline JSON (`tf_json`), else the preset, else the mode's
    /// default (the CLI's rule: an opaque grey ramp for every mode but dvr, `grey` for dvr).
    pub fn transfer_function(
        &self,
        tf_json: Option<&str>,
        range: &ValueRange,
    ) -> Result<TransferFunction, ApiError> {
        if let Some(text) = tf_json {
            return TransferFunction::from_json_str(text, range)
                .map_err(|e| ApiError::bad_request(format!("transfer function: {e}")));
        }
        let bad = |e: voxcast::classify::TfError| ApiError::bad_request(e.to_string());
        if let Some(name) = &self.preset {
            return preset(name, range).map_err(bad);
        }
        if self.mode()?.uses_raw_opacity() {
            return Ok(TransferFunction::grey_ramp(range.min, range.max));
        }
        preset("grey", range).map_err(bad)
    }

    /// Refuses the fields a request may not carry: files are named by the server, not the
    /// page (the volume by `volume`, the transfer function inline).
    pub fn check_request(&self) -> Result<(), ApiError> {
        let file_fields = [
            ("input", self.input.is_some()),
            ("tf", self.tf.is_some()),
            ("dims", self.dims.is_some()),
            ("type", self.voxel_type.is_some()),
            ("spacing", self.spacing.is_some()),
            ("endian", self.endian.is_some()),
            ("header-bytes", self.header_bytes.is_some()),
        ];
        match file_fields.iter().find(|(_, set)| *set) {
            Some((name, _)) => Err(ApiError::bad_request(format!(
                "'{name}' is set by the server; name the volume with 'volume' and send the \
                 transfer function inline"
            ))),
            None => Ok(()),
        }
    }

    /// The scene file for `voxcast render --scene-file`: these options with every default
    /// explicit (the slice plane too), the volume's `input` (and raw layout), and `tf`
    /// naming the transfer-function file saved beside it.
    pub fn export(
        &self,
        input: &SceneOptions,
        volume: &Volume,
        size: (usize, usize),
        tf_file: &str,
    ) -> Result<SceneOptions, ApiError> {
        let s = self.settings_for(volume)?;
        let mut out = SceneOptions {
            input: input.input.clone(),
            dims: input.dims,
            voxel_type: input.voxel_type,
            spacing: input.spacing,
            endian: input.endian.clone(),
            header_bytes: input.header_bytes,
            mode: Some(mode_name(s.mode)),
            step: Some(s.step),
            order: Some(order_name(s.order).into()),
            ert: Some(s.early_ray_termination),
            jitter: Some(s.jitter),
            filter: Some(filter_name(s.filter).into()),
            lmip_threshold: (s.mode == Mode::Lmip).then_some(s.lmip_threshold),
            iso: self.iso.clone(),
            crop: self.crop,
            clip_plane: self.clip_plane.clone(),
            tf: Some(tf_file.to_string()),
            shading: Some(s.shading.is_some()),
            size: Some(format!("{}x{}", size.0, size.1)),
            background: Some(self.background.clone().unwrap_or_else(|| "black".into())),
            view: self.view.clone(),
            ..SceneOptions::default()
        };
        if let (Mode::Slice, Some(plane)) = (s.mode, s.slice_plane) {
            out.slice_origin = Some(plane.point.to_array());
            out.slice_normal = Some(plane.normal.to_array());
        }
        if let Some(sh) = s.shading {
            (out.ambient, out.diffuse, out.specular) =
                (Some(sh.ambient), Some(sh.diffuse), Some(sh.specular));
            out.shininess = Some(sh.shininess);
        }
        if let View::Orbit(o) = self.view()? {
            (out.azimuth, out.elevation, out.roll) =
                (Some(o.azimuth), Some(o.elevation), Some(o.roll));
            (out.zoom, out.fov, out.pan) = (Some(o.zoom), Some(o.fov), Some(o.pan));
            out.projection = Some(projection_name(o.projection).into());
        }
        Ok(out)
    }
}

/// The scene-file name of a mode (its serde name, as the CLI writes it).
pub fn mode_name(mode: Mode) -> String {
    serde_json::to_value(mode).ok().and_then(|v| v.as_str().map(str::to_owned)).unwrap_or_default()
}

/// Parses an isosurface `VALUE[:#rrggbb[:OPACITY]]` as the CLI's `parse_iso` does (colour
/// light grey and opacity 1 when left out).
pub fn parse_iso(s: &str) -> Result<IsoSurface, ApiError> {
    s.parse::<IsoSurface>().map_err(ApiError::bad_request)
}

fn order_name(o: Order) -> &'static str {
    match o {
        Order::FrontToBack => "front-to-back",
        Order::BackToFront => "back-to-front",
    }
}

fn filter_name(f: Filter) -> &'static str {
    match f {
        Filter::Nearest => "nearest",
        Filter::Trilinear => "trilinear",
    }
}

fn projection_name(p: Projection) -> &'static str {
    match p {
        Projection::Orthographic => "orthographic",
        Projection::Perspective => "perspective",
    }
}

/// Parses a background as the CLI does: a name, `#rrggbb`, `r,g,b` in [0, 1], or
/// `transparent`.
pub fn parse_background(s: &str) -> Result<Background, ApiError> {
    s.parse::<Background>().map_err(ApiError::bad_request)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_fields_and_bad_values_are_errors() {
        assert!(serde_json::from_str::<SceneOptions>(r#"{"stepp": 1}"#).is_err());
        let s: SceneOptions = serde_json::from_str(r#"{"mode": "nope"}"#).unwrap();
        assert!(s.settings().is_err());
        let s: SceneOptions = serde_json::from_str(r#"{"size": "12"}"#).unwrap();
        assert!(s.size().is_err());
    }

    #[test]
    fn backgrounds_parse_as_the_cli_does() {
        assert_eq!(parse_background("transparent").unwrap(), Background::Transparent);
        assert_eq!(
            parse_background("#ff0000").unwrap(),
            Background::Color(glam::Vec3::new(1.0, 0.0, 0.0))
        );
        assert!(parse_background("1.5,0,0").is_err());
        assert!(parse_background("#ffé000").is_err());
    }

    #[test]
    fn every_mode_is_offered() {
        assert_eq!(available_modes(), MODE_NAMES);
    }

    #[test]
    fn iso_strings_parse_as_the_cli_does() {
        let iso = parse_iso("0.5:#ff0000:0.25").unwrap();
        assert_eq!((iso.value, iso.rgb, iso.alpha), (0.5, glam::Vec3::new(1.0, 0.0, 0.0), 0.25));
        assert_eq!(parse_iso("3").unwrap().rgb, glam::Vec3::splat(0.9));
        for bad in ["", "x", "1:transparent", "1:#ff0000:x", "1:#ff0000:1:2"] {
            assert!(parse_iso(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn mode_only_fields_need_their_mode() {
        for body in [
            r#"{"iso": ["1"]}"#,
            r#"{"mode": "mip", "lmip-threshold": 1}"#,
            r#"{"slice-normal": [1, 0, 0]}"#,
            r#"{"mode": "slice", "shading": true}"#,
            r#"{"view": "x", "pan": [0, 0]}"#,
        ] {
            let s: SceneOptions = serde_json::from_str(body).unwrap();
            assert!(s.settings().is_err() || s.view().is_err(), "{body}");
        }
        let s: SceneOptions = serde_json::from_str(r#"{"mode": "slice"}"#).unwrap();
        assert!(s.settings().is_ok(), "the plane comes with the volume");
    }

    #[test]
    fn isovalue_slider_ends_are_f32_values_inside_the_range() {
        let (lo, hi) = f32_inside(0.1, 0.7);
        assert!(f64::from(lo) >= 0.1 && f64::from(hi) <= 0.7);
        assert!(f64::from(next_f32(lo, false)) < 0.1 && f64::from(next_f32(hi, true)) > 0.7);
        assert_eq!(f32_inside(0.0, 255.0), (0.0, 255.0));
    }
}
