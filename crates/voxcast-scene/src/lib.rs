//! One scene model for every front end: the options of a frame as one typed [`Scene`].
//!
//! A scene is what a user asks for — the input, the mode and its parameters, the strategy,
//! the transfer function, shading, the camera, the background — every field optional. The
//! same type is a scene file (kebab-case JSON, versioned: [`Scene::from_json_str`]), the
//! command line's flags (with the `clap` feature; flags and keys have the same names), the
//! viewer's request body, and what a Python binding takes as keyword arguments.
//! [`Scene::resolve`] turns it into what the library renders: [`voxcast::RenderSettings`],
//! a [`voxcast::Camera`] and a [`voxcast::TransferFunction`], with defaults filled in and
//! every rule checked — a key that applies to another mode, a ray-casting option with
//! another strategy, an orbit key with an axis view, and the library's capability table.
//! [`Scene::explicit`] writes a scene back with every default made explicit (what
//! `--save-scene` and the viewer's export write), so that it reproduces the image even if
//! defaults change.
//!
//! Errors ([`SceneError`]) name the scene's keys; a front end words them its own way (the
//! CLI as `--flags`).

mod error;
pub mod parse;
mod resolve;
mod version;

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use voxcast::camera::Projection;
use voxcast::composite::Background;
use voxcast::render::{Gradients, IsoSurface, ModeKind, Order, StrategyKind, Traversal};
use voxcast::sample::Filter;
use voxcast::volume::VoxelType;
use voxcast_io::Endian;

pub use error::SceneError;
pub use parse::{LevelChoice, Size, Space, ViewName};
pub use resolve::{Resolved, View, DEFAULT_SIZE};
pub use version::SCENE_VERSION;

/// Render options: a scene file's fields, and (with the `clap` feature) the flags of
/// `voxcast render`, `bench`, `compare` and `serve`.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct Scene {
    /// The scene-file format version ([`SCENE_VERSION`]); absent in files of version 1.
    #[cfg_attr(feature = "clap", arg(skip))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub version: Option<u32>,

    /// Volume file, or phantom:NAME[:N[:TYPE]] (shepp-logan, marschner-lobb, hydrogen, sphere, ramp)
    #[serde(skip_serializing_if = "Option::is_none")]
    pub input: Option<String>,

    /// Raw input: voxels along x, y, z
    #[cfg_attr(feature = "clap", arg(long, value_parser = parse::usize3, help_heading = "Raw input"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dims: Option<[usize; 3]>,
    /// Raw input: voxel type (u8, u16, i16, f32)
    #[cfg_attr(feature = "clap", arg(long = "type", help_heading = "Raw input"))]
    #[serde(rename = "type", skip_serializing_if = "Option::is_none")]
    pub voxel_type: Option<VoxelType>,
    /// Voxel spacing along x, y, z (world units)
    #[cfg_attr(feature = "clap", arg(long, value_parser = parse::f64x3, help_heading = "Raw input"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spacing: Option<[f64; 3]>,
    /// Raw input: byte order (little, big)
    #[cfg_attr(feature = "clap", arg(long, help_heading = "Raw input"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub endian: Option<Endian>,
    /// Raw input: bytes to skip before the voxels
    #[cfg_attr(feature = "clap", arg(long, help_heading = "Raw input"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub header_bytes: Option<u64>,
    /// 4D input (NIfTI, OME-Zarr with a time axis): the 3D frame to read, from 0 [default: 0]
    #[cfg_attr(feature = "clap", arg(long, help_heading = "Input"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frame: Option<usize>,
    /// Multi-channel input (OME-Zarr): the channel to read, from 0 [default: 0]
    #[cfg_attr(feature = "clap", arg(long, help_heading = "Input"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub channel: Option<usize>,
    /// Multiscale input (OME-Zarr): the level to render, 0 the finest, or auto (the coarsest whose voxel projects to at most about a pixel) [default: 0]
    #[cfg_attr(feature = "clap", arg(long, value_parser = parse::level, help_heading = "Input"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub level: Option<LevelChoice>,
    /// DICOM folder: the Series Instance UID to read (`voxcast info FOLDER` lists them)
    #[cfg_attr(feature = "clap", arg(long, help_heading = "Input"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub series: Option<String>,

    /// dvr, mip, minip, average, lmip, iso or slice [default: dvr]
    #[cfg_attr(feature = "clap", arg(long))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mode: Option<ModeKind>,
    /// Distance between samples, in voxels of the smallest spacing [default: 0.5]
    #[cfg_attr(feature = "clap", arg(long))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step: Option<f64>,
    /// front-to-back or back-to-front [default: front-to-back]
    #[cfg_attr(feature = "clap", arg(long))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub order: Option<Order>,
    /// Early ray termination at this accumulated opacity; 1 turns it off [default: 0.99]
    #[cfg_attr(feature = "clap", arg(long))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ert: Option<f32>,
    /// Offset each ray's first sample by a per-pixel fraction of the step (against wood-grain artefacts) [default: on for an orbit ray cast, off for --view, slices and other strategies]
    #[cfg_attr(feature = "clap", arg(long, num_args = 0..=1, default_missing_value = "true", value_parser = parse::on_off))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jitter: Option<bool>,
    /// nearest or trilinear [default: trilinear]
    #[cfg_attr(feature = "clap", arg(long))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub filter: Option<Filter>,
    /// raycast, splat, slice2d, slice3d, shear-warp or fourier [default: raycast]
    #[cfg_attr(feature = "clap", arg(long))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub strategy: Option<StrategyKind>,
    /// Ray casting: uniform, dda, template (26-connected), template-18 or template-6 [default: uniform]
    #[cfg_attr(feature = "clap", arg(long))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub traversal: Option<Traversal>,
    /// Ray casting: leap over macrocells the transfer function makes invisible, on or off [default: on]
    #[cfg_attr(feature = "clap", arg(long, num_args = 0..=1, default_missing_value = "true", value_parser = parse::on_off))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub empty_space_skipping: Option<bool>,
    /// DVR ray casting: every 2nd or 4th sample in low-opacity macrocells, opacity corrected for the longer step [default: off]
    #[cfg_attr(feature = "clap", arg(long, num_args = 0..=1, default_missing_value = "true", value_parser = parse::on_off))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub adaptive_step: Option<bool>,
    /// Ray casting: eight rays at a time in SIMD lanes where the CPU has AVX2 (post-classified front-to-back DVR, uniform, trilinear, u8/u16; same pixels), on or off [default: on]
    #[cfg_attr(feature = "clap", arg(long, num_args = 0..=1, default_missing_value = "true", value_parser = parse::on_off))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ray_packets: Option<bool>,
    /// Shaded DVR ray casting: on-the-fly (central differences at every sample), precomputed (each voxel's normal, quantised to 16 bits, built once per volume; 2 bytes per voxel; a sample takes its nearest voxel's, as VTK does) or auto (precomputed for orthographic views within --gradient-budget) [default: on-the-fly]
    #[cfg_attr(feature = "clap", arg(long))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gradients: Option<Gradients>,
    /// The most bytes --gradients auto may give the precomputed normals [default: 1073741824]
    #[cfg_attr(feature = "clap", arg(long))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gradient_budget: Option<u64>,

    /// Ray casting brick by brick, the partial images composited in visibility order (the same image; for tests and volumes split into parts), on or off [default: off, on with --brick]
    #[cfg_attr(feature = "clap", arg(long, num_args = 0..=1, default_missing_value = "true", value_parser = parse::on_off, help_heading = "Large data"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bricks: Option<bool>,
    /// Brick side in cells, at least 1 [default: 256]
    #[cfg_attr(feature = "clap", arg(long, help_heading = "Large data"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub brick: Option<usize>,

    /// LMIP: the threshold a local maximum must rise above (data units) [default: 0]
    #[cfg_attr(feature = "clap", arg(long, allow_hyphen_values = true))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lmip_threshold: Option<f32>,
    /// Iso mode: a surface VALUE[:#rrggbb[:OPACITY]]; repeat for several [colour: light grey, opacity: 1]
    #[cfg_attr(feature = "clap", arg(long, allow_hyphen_values = true))]
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub iso: Vec<IsoSurface>,
    /// Slice mode: a point on the plane, world coordinates [default: the centre]
    #[cfg_attr(feature = "clap", arg(long, value_parser = parse::f64x3, allow_hyphen_values = true))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slice_origin: Option<[f64; 3]>,
    /// Slice mode: the plane normal, world coordinates [default: 0,0,1]
    #[cfg_attr(feature = "clap", arg(long, value_parser = parse::f64x3, allow_hyphen_values = true))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slice_normal: Option<[f64; 3]>,
    /// Keep only the voxels x0..x1, y0..y1, z0..z1 (voxel coordinates, inclusive)
    #[cfg_attr(feature = "clap", arg(long, value_parser = parse::f64x6, help_heading = "Clipping"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crop: Option<[f64; 6]>,
    /// Keep the side of the plane through x,y,z that the normal a,b,c points into (world); up to 6
    #[cfg_attr(feature = "clap", arg(long, value_parser = parse::f64x6, allow_hyphen_values = true, help_heading = "Clipping"))]
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub clip_plane: Vec<[f64; 6]>,

    /// Transfer function file (voxcast JSON or ParaView colour-map JSON)
    #[cfg_attr(feature = "clap", arg(long, help_heading = "Classification"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tf: Option<PathBuf>,
    /// Transfer-function preset (grey, ct-bone, ct-skin, mri, hot, viridis, …)
    #[cfg_attr(
        feature = "clap",
        arg(long, conflicts_with = "tf", help_heading = "Classification")
    )]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// 2D transfer function file over (value, gradient magnitude), replacing the 1D TF in dvr
    #[cfg_attr(feature = "clap", arg(long, help_heading = "Classification"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tf2d: Option<PathBuf>,
    /// Pre-integrated classification of the 1D TF (dvr)
    #[cfg_attr(feature = "clap", arg(long, num_args = 0..=1, default_missing_value = "true", value_parser = parse::on_off, help_heading = "Classification"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preintegrated: Option<bool>,

    /// Blinn–Phong shading with the gradient as normal: on or off [default: off]
    #[cfg_attr(feature = "clap", arg(long, value_parser = parse::on_off, help_heading = "Shading"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shading: Option<bool>,
    /// Ambient coefficient [default: 0.2]
    #[cfg_attr(feature = "clap", arg(long, help_heading = "Shading"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ambient: Option<f32>,
    /// Diffuse coefficient [default: 0.7]
    #[cfg_attr(feature = "clap", arg(long, help_heading = "Shading"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diffuse: Option<f32>,
    /// Specular coefficient [default: 0.2]
    #[cfg_attr(feature = "clap", arg(long, help_heading = "Shading"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub specular: Option<f32>,
    /// Specular exponent [default: 10]
    #[cfg_attr(feature = "clap", arg(long, help_heading = "Shading"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shininess: Option<f32>,

    /// Axis view x, y, z, -x, -y or -z (orthographic, array order, one pixel per voxel), or a side of the patient: anterior, posterior, left, right (superior up), superior, inferior (anterior up), an orbit that --azimuth/--elevation/--roll turn from [default: anterior where the patient space is known]
    #[cfg_attr(feature = "clap", arg(long, allow_hyphen_values = true, help_heading = "Camera"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub view: Option<ViewName>,
    /// The patient space the world coordinates are in: ras, las or lps [default: the file's, where its format defines one (NIfTI, DICOM, NRRD, MetaImage)]
    #[cfg_attr(feature = "clap", arg(long, help_heading = "Camera"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub space: Option<Space>,
    /// Orbit: degrees about the view-up axis [default: 0]
    #[cfg_attr(feature = "clap", arg(long, allow_hyphen_values = true, help_heading = "Camera"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub azimuth: Option<f64>,
    /// Orbit: degrees about the camera's right axis [default: 0]
    #[cfg_attr(feature = "clap", arg(long, allow_hyphen_values = true, help_heading = "Camera"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub elevation: Option<f64>,
    /// Orbit: degrees about the direction of projection [default: 0]
    #[cfg_attr(feature = "clap", arg(long, allow_hyphen_values = true, help_heading = "Camera"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub roll: Option<f64>,
    /// Orbit: magnification [default: 1]
    #[cfg_attr(feature = "clap", arg(long, help_heading = "Camera"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zoom: Option<f64>,
    /// Perspective vertical field of view, degrees [default: 30]
    #[cfg_attr(feature = "clap", arg(long, help_heading = "Camera"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fov: Option<f64>,
    /// Orbit: move the focal point along the camera's right and up axes, in bounding radii [default: 0,0]
    #[cfg_attr(feature = "clap", arg(long, value_parser = parse::f64x2, allow_hyphen_values = true, help_heading = "Camera"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pan: Option<[f64; 2]>,
    /// Orbit: move the camera to 1/F of its distance from the focal point, the view angle kept (VTK's Dolly; above about 3 a perspective eye is inside the volume) [default: 1]
    #[cfg_attr(feature = "clap", arg(long, help_heading = "Camera"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dolly: Option<f64>,
    /// orthographic or perspective [default: orthographic]
    #[cfg_attr(feature = "clap", arg(long, help_heading = "Camera"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub projection: Option<Projection>,
    /// Image size WxH [default: 512x512, or one pixel per voxel for --view]
    #[cfg_attr(feature = "clap", arg(long, help_heading = "Camera"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub size: Option<Size>,

    /// Background: black, white, grey, transparent, #rrggbb or r,g,b in [0, 1] [default: black]
    #[cfg_attr(feature = "clap", arg(long, help_heading = "Output"))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub background: Option<Background>,
}

impl Scene {
    /// These options over `base`: every field set here wins (the command line over a scene
    /// file).
    pub fn over(&self, base: &Scene) -> Scene {
        let mut merged = serde_json::to_value(base).expect("a scene serializes");
        let mine = serde_json::to_value(self).expect("a scene serializes");
        if let (Some(m), Some(f)) = (merged.as_object_mut(), mine.as_object()) {
            for (k, v) in f {
                m.insert(k.clone(), v.clone());
            }
        }
        serde_json::from_value(merged).expect("two scenes merge into a scene")
    }

    /// The scene with `space` (the patient space its file defines, if any) where it gives
    /// none: what `view`'s sides and the anterior default orbit turn on.
    pub fn with_file_space(mut self, space: Option<voxcast_io::AnatomicalSpace>) -> Scene {
        if self.space.is_none() {
            self.space = space.map(Space);
        }
        self
    }

    /// The raw-layout options (and the input-selection ones: the 4D frame, the DICOM series).
    pub fn raw_options(&self) -> voxcast_io::RawOptions {
        voxcast_io::RawOptions {
            dims: self.dims,
            voxel_type: self.voxel_type,
            spacing: self.spacing,
            endian: self.endian.unwrap_or_default(),
            header_bytes: self.header_bytes.unwrap_or(0),
            frame: self.frame,
            series: self.series.clone(),
            channel: self.channel,
            level: match self.level {
                Some(LevelChoice::Index(n)) => Some(n),
                _ => None,
            },
        }
    }

    /// The input to open.
    pub fn input(&self) -> Result<&str, SceneError> {
        self.input.as_deref().ok_or(SceneError::NoInput)
    }

    /// Opens the input volume within the default limits, with the reader's warnings.
    pub fn open_volume(&self) -> Result<voxcast_io::Opened, SceneError> {
        self.open_volume_within(&voxcast_io::Limits::default())
    }

    /// Opens the input volume within `limits`, with the reader's warnings.
    pub fn open_volume_within(
        &self,
        limits: &voxcast_io::Limits,
    ) -> Result<voxcast_io::Opened, SceneError> {
        Ok(voxcast_io::open(self.input()?, &self.raw_options(), limits)?)
    }

    /// The mode asked for (dvr when absent).
    pub fn mode_kind(&self) -> ModeKind {
        self.mode.unwrap_or_default()
    }

    /// The strategy asked for (ray casting when absent).
    pub fn strategy_kind(&self) -> StrategyKind {
        self.strategy.unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use voxcast::camera::AxisView;

    #[test]
    fn flags_win_over_the_scene_file() {
        let file = Scene { step: Some(2.0), mode: Some(ModeKind::Mip), ..Default::default() };
        let flags = Scene { step: Some(0.25), ..Default::default() };
        let merged = flags.over(&file);
        assert_eq!(merged.step, Some(0.25));
        assert_eq!(merged.mode, Some(ModeKind::Mip));
    }

    #[test]
    fn scene_json_round_trips_and_rejects_unknown_keys() {
        let s = Scene {
            input: Some("phantom:sphere:32".into()),
            size: Some(Size(64, 48)),
            view: Some(ViewName::Axis(AxisView::NegZ)),
            dims: Some([1, 2, 3]),
            iso: vec!["3:#ff0000:0.5".parse().unwrap()],
            background: Some("#203040".parse().unwrap()),
            endian: Some(Endian::Big),
            ..Default::default()
        };
        let text = serde_json::to_string(&s).unwrap();
        let read = Scene::from_json_str(&text).unwrap();
        assert_eq!(read, Scene { version: Some(SCENE_VERSION), ..s });
        assert!(Scene::from_json_str(r#"{"stepp": 1}"#).is_err());
        assert!(Scene::from_json_str(r#"{"mode": "nope"}"#).is_err());
    }
}
