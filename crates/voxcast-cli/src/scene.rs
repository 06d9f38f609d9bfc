//! The render options, as flags and as a JSON scene file (the same fields), and their
//! resolution into what the library needs.
//!
//! Every field is optional in both places; flags win over the scene file, and what is still
//! missing takes its default. `--save-scene` writes the resolved scene with every field set,
//! so that it reproduces the image even if defaults change.

use anyhow::{bail, Context, Result};
use clap::Args;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use voxcast::camera::{AxisView, Camera, Orbit, Projection};
use voxcast::classify::TransferFunction2d;
use voxcast::classify::{preset, TransferFunction};
use voxcast::composite::Background;
use voxcast::render::{
    Classification, Clip, IsoSurface, Mode, Order, Plane, RenderSettings, Strategy, Traversal,
};
use voxcast::sample::Filter;
use voxcast::shade::BlinnPhong;
use voxcast::volume::VoxelType;
use voxcast::Volume;
use voxcast_io::{Endian, RawOptions};

/// The default orbit image size.
pub const DEFAULT_SIZE: (usize, usize) = (512, 512);

/// Render options: flags of `render` and `bench`, and the fields of a scene file.
#[derive(Debug, Clone, Default, Args, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct SceneArgs {
    /// Volume file, or phantom:NAME[:N[:TYPE]] (shepp-logan, marschner-lobb, hydrogen, sphere, ramp)
    #[serde(skip_serializing_if = "Option::is_none")]
    pub input: Option<String>,

    /// Raw input: voxels along x, y, z
    #[arg(long, value_parser = parse_usize3, help_heading = "Raw input")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dims: Option<[usize; 3]>,
    /// Raw input: voxel type (u8, u16, i16, f32)
    #[arg(long = "type", help_heading = "Raw input")]
    #[serde(rename = "type", skip_serializing_if = "Option::is_none")]
    pub voxel_type: Option<VoxelType>,
    /// Voxel spacing along x, y, z (world units)
    #[arg(long, value_parser = parse_f64x3, help_heading = "Raw input")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spacing: Option<[f64; 3]>,
    /// Raw input: byte order (little, big)
    #[arg(long, value_parser = ["little", "big"], help_heading = "Raw input")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub endian: Option<String>,
    /// Raw input: bytes to skip before the voxels
    #[arg(long, help_heading = "Raw input")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub header_bytes: Option<u64>,
    /// 4D input (NIfTI): the 3D frame to read, from 0 [default: 0]
    #[arg(long, help_heading = "Input")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frame: Option<usize>,
    /// DICOM folder: the Series Instance UID to read (`voxcast info FOLDER` lists them)
    #[arg(long, help_heading = "Input")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub series: Option<String>,

    /// dvr, mip, minip or average
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mode: Option<Mode>,
    /// Distance between samples, in voxels of the smallest spacing [default: 0.5]
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub step: Option<f64>,
    /// front-to-back or back-to-front [default: front-to-back]
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub order: Option<Order>,
    /// Early ray termination at this accumulated opacity; 1 turns it off [default: 0.99]
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ert: Option<f32>,
    /// Offset each ray's first sample by a per-pixel fraction of the step (against wood-grain artefacts)
    #[arg(long, num_args = 0..=1, default_missing_value = "true", value_parser = parse_on_off)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jitter: Option<bool>,
    /// nearest or trilinear [default: trilinear]
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub filter: Option<Filter>,
    /// raycast, splat, slice2d, slice3d, shear-warp or fourier [default: raycast]
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub strategy: Option<Strategy>,
    /// Ray casting: uniform, dda, template (26-connected), template-18 or template-6 [default: uniform]
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub traversal: Option<Traversal>,
    /// Ray casting: leap over macrocells the transfer function makes invisible, on or off [default: on]
    #[arg(long, num_args = 0..=1, default_missing_value = "true", value_parser = parse_on_off)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub empty_space_skipping: Option<bool>,
    /// DVR ray casting: every 2nd or 4th sample in low-opacity macrocells, opacity corrected for the longer step [default: off]
    #[arg(long, num_args = 0..=1, default_missing_value = "true", value_parser = parse_on_off)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub adaptive_step: Option<bool>,
    /// Ray casting: eight rays at a time in SIMD lanes where the CPU has AVX2 (post-classified front-to-back DVR, uniform, trilinear, u8/u16; same pixels), on or off [default: on]
    #[arg(long, num_args = 0..=1, default_missing_value = "true", value_parser = parse_on_off)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ray_packets: Option<bool>,

    /// LMIP: the threshold a local maximum must rise above (data units) [default: 0]
    #[arg(long, allow_hyphen_values = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lmip_threshold: Option<f32>,
    /// Iso mode: a surface VALUE[:#rrggbb[:OPACITY]]; repeat for several [colour: light grey, opacity: 1]
    #[arg(long, allow_hyphen_values = true)]
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub iso: Vec<String>,
    /// Slice mode: a point on the plane, world coordinates [default: the centre]
    #[arg(long, value_parser = parse_f64x3, allow_hyphen_values = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slice_origin: Option<[f64; 3]>,
    /// Slice mode: the plane normal, world coordinates [default: 0,0,1]
    #[arg(long, value_parser = parse_f64x3, allow_hyphen_values = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slice_normal: Option<[f64; 3]>,
    /// Keep only the voxels x0..x1, y0..y1, z0..z1 (voxel coordinates, inclusive)
    #[arg(long, value_parser = parse_f64x6, help_heading = "Clipping")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crop: Option<[f64; 6]>,
    /// Keep the side of the plane through x,y,z that the normal a,b,c points into (world); up to 6
    #[arg(long, value_parser = parse_f64x6, allow_hyphen_values = true, help_heading = "Clipping")]
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub clip_plane: Vec<[f64; 6]>,

    /// Transfer function file (voxcast JSON or ParaView colour-map JSON)
    #[arg(long, help_heading = "Classification")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tf: Option<PathBuf>,
    /// Transfer-function preset (grey, ct-bone, ct-skin, mri, hot, viridis, …)
    #[arg(long, conflicts_with = "tf", help_heading = "Classification")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,

    /// 2D transfer function file over (value, gradient magnitude), replacing the 1D TF in dvr
    #[arg(long, help_heading = "Classification")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tf2d: Option<PathBuf>,
    /// Pre-integrated classification of the 1D TF (dvr)
    #[arg(long, num_args = 0..=1, default_missing_value = "true", value_parser = parse_on_off, help_heading = "Classification")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preintegrated: Option<bool>,

    /// Blinn–Phong shading with the gradient as normal: on or off [default: off]
    #[arg(long, value_parser = parse_on_off, help_heading = "Shading")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shading: Option<bool>,
    /// Ambient coefficient [default: 0.2]
    #[arg(long, help_heading = "Shading")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ambient: Option<f32>,
    /// Diffuse coefficient [default: 0.7]
    #[arg(long, help_heading = "Shading")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diffuse: Option<f32>,
    /// Specular coefficient [default: 0.2]
    #[arg(long, help_heading = "Shading")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub specular: Option<f32>,
    /// Specular exponent [default: 10]
    #[arg(long, help_heading = "Shading")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shininess: Option<f32>,

    /// Axis view x, y, z, -x, -y or -z (orthographic, array order, one pixel per voxel)
    #[arg(long, allow_hyphen_values = true, help_heading = "Camera")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub view: Option<AxisView>,
    /// Orbit: degrees about the view-up axis [default: 0]
    #[arg(long, allow_hyphen_values = true, help_heading = "Camera")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub azimuth: Option<f64>,
    /// Orbit: degrees about the camera's right axis [default: 0]
    #[arg(long, allow_hyphen_values = true, help_heading = "Camera")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub elevation: Option<f64>,
    /// Orbit: degrees about the direction of projection [default: 0]
    #[arg(long, allow_hyphen_values = true, help_heading = "Camera")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub roll: Option<f64>,
    /// Orbit: magnification [default: 1]
    #[arg(long, help_heading = "Camera")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub zoom: Option<f64>,
    /// Perspective vertical field of view, degrees [default: 30]
    #[arg(long, help_heading = "Camera")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fov: Option<f64>,
    /// Orbit: move the focal point along the camera's right and up axes, in bounding radii [default: 0,0]
    #[arg(long, value_parser = parse_f64x2, allow_hyphen_values = true, help_heading = "Camera")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pan: Option<[f64; 2]>,
    /// orthographic or perspective [default: orthographic]
    #[arg(long, help_heading = "Camera")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub projection: Option<Projection>,
    /// Image size WxH [default: 512x512, or one pixel per voxel for --view]
    #[arg(long, value_parser = parse_size, help_heading = "Camera")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub size: Option<Size>,

    /// Background: black, white, grey, transparent, #rrggbb or r,g,b in [0, 1] [default: black]
    #[arg(long, help_heading = "Output")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub background: Option<String>,
}

/// An image size, written `WxH`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct Size(pub usize, pub usize);

impl TryFrom<String> for Size {
    type Error = String;
    fn try_from(s: String) -> Result<Self, String> {
        parse_size(&s)
    }
}
impl From<Size> for String {
    fn from(s: Size) -> String {
        format!("{}x{}", s.0, s.1)
    }
}

fn parse_size(s: &str) -> Result<Size, String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| format!("size '{s}' must be WxH"))?;
    let parse = |v: &str| v.trim().parse::<usize>().map_err(|_| format!("size '{s}' must be WxH"));
    Ok(Size(parse(w)?, parse(h)?))
}

fn parse_usize3(s: &str) -> Result<[usize; 3], String> {
    let v: Vec<usize> = s
        .split(',')
        .map(|x| x.trim().parse().map_err(|_| format!("'{s}' must be three whole numbers X,Y,Z")))
        .collect::<Result<_, _>>()?;
    v.try_into().map_err(|_| format!("'{s}' must be three whole numbers X,Y,Z"))
}

fn parse_f64x3(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse().map_err(|_| format!("'{s}' must be three numbers a,b,c")))
        .collect::<Result<_, _>>()?;
    v.try_into().map_err(|_| format!("'{s}' must be three numbers a,b,c"))
}

fn parse_f64x2(s: &str) -> Result<[f64; 2], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse().map_err(|_| format!("'{s}' must be two numbers a,b")))
        .collect::<Result<_, _>>()?;
    v.try_into().map_err(|_| format!("'{s}' must be two numbers a,b"))
}

fn parse_f64x6(s: &str) -> Result<[f64; 6], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse().map_err(|_| format!("'{s}' must be six numbers")))
        .collect::<Result<_, _>>()?;
    v.try_into().map_err(|_| format!("'{s}' must be six numbers"))
}

/// Parses `VALUE[:#rrggbb[:OPACITY]]`.
fn parse_iso(s: &str) -> Result<IsoSurface> {
    s.parse::<IsoSurface>().map_err(|e| anyhow::anyhow!("--{e}"))
}

fn parse_on_off(s: &str) -> Result<bool, String> {
    match s {
        "on" | "true" | "yes" | "1" => Ok(true),
        "off" | "false" | "no" | "0" => Ok(false),
        _ => Err(format!("'{s}' must be on or off")),
    }
}

/// The CLI name of a mode.
pub fn mode_name(mode: Mode) -> String {
    serde_json::to_value(mode).ok().and_then(|v| v.as_str().map(str::to_owned)).unwrap_or_default()
}

/// Parses a background: a name, `#rrggbb`, `r,g,b` in [0, 1], or `transparent`.
pub fn parse_background(s: &str) -> Result<Background> {
    s.parse::<Background>().map_err(anyhow::Error::msg)
}

impl SceneArgs {
    /// Reads a scene file.
    pub fn from_file(path: &Path) -> Result<SceneArgs> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read scene file {}", path.display()))?;
        serde_json::from_str(&text)
            .with_context(|| format!("scene file {} is malformed", path.display()))
    }

    /// These options over `base`: every field set here wins.
    pub fn over(&self, base: &SceneArgs) -> Result<SceneArgs> {
        let mut merged = serde_json::to_value(base)?;
        let flags = serde_json::to_value(self)?;
        if let (Some(m), Some(f)) = (merged.as_object_mut(), flags.as_object()) {
            for (k, v) in f {
                m.insert(k.clone(), v.clone());
            }
        }
        Ok(serde_json::from_value(merged)?)
    }

    /// The raw-layout options.
    pub fn raw_options(&self) -> Result<RawOptions> {
        Ok(RawOptions {
            dims: self.dims,
            voxel_type: self.voxel_type,
            spacing: self.spacing,
            endian: match self.endian.as_deref() {
                None => Endian::Little,
                Some(e) => e.parse().map_err(anyhow::Error::msg)?,
            },
            header_bytes: self.header_bytes.unwrap_or(0),
            frame: self.frame,
            series: self.series.clone(),
        })
    }

    /// The input to open.
    pub fn input(&self) -> Result<&str> {
        self.input.as_deref().context("no input given: name a volume file or phantom:NAME")
    }

    /// Opens the input volume.
    pub fn open_volume(&self) -> Result<Volume> {
        let input = self.input()?;
        let opened = voxcast_io::open(input, &self.raw_options()?, &voxcast_io::Limits::default())?;
        for warning in &opened.warnings {
            eprintln!("warning: {input}: {warning}");
        }
        Ok(opened.volume)
    }

    fn mode(&self) -> Mode {
        self.mode.unwrap_or_default()
    }

    /// The render settings, validated.
    pub fn settings(&self) -> Result<RenderSettings> {
        let d = RenderSettings::default();
        let shading = self.shading.unwrap_or(false).then(|| {
            let s = BlinnPhong::default();
            BlinnPhong {
                ambient: self.ambient.unwrap_or(s.ambient),
                diffuse: self.diffuse.unwrap_or(s.diffuse),
                specular: self.specular.unwrap_or(s.specular),
                shininess: self.shininess.unwrap_or(s.shininess),
            }
        });
        if shading.is_none()
            && (self.ambient.is_some()
                || self.diffuse.is_some()
                || self.specular.is_some()
                || self.shininess.is_some())
        {
            bail!("--ambient, --diffuse, --specular and --shininess need --shading on");
        }
        let settings = RenderSettings {
            mode: self.mode(),
            step: self.step.unwrap_or(d.step),
            order: self.order.unwrap_or(d.order),
            early_ray_termination: self.ert.unwrap_or(d.early_ray_termination),
            filter: self.filter.unwrap_or(d.filter),
            shading,
            background: match &self.background {
                Some(b) => parse_background(b)?,
                None => d.background,
            },
            classification: self.classification()?,
            jitter: self.jitter.unwrap_or(false),
            lmip_threshold: self.lmip_threshold.unwrap_or(0.0),
            isosurfaces: self.iso.iter().map(|s| parse_iso(s)).collect::<Result<_>>()?,
            slice_plane: self.slice_origin.map(|o| Plane {
                point: o.into(),
                normal: self.slice_normal.unwrap_or([0.0, 0.0, 1.0]).into(),
            }),
            clip: Clip::from_lists(self.crop, &self.clip_plane),
            strategy: self.strategy.unwrap_or(d.strategy),
            traversal: self.traversal.unwrap_or(d.traversal),
            empty_space_skipping: self.empty_space_skipping.unwrap_or(d.empty_space_skipping),
            adaptive_step: self.adaptive_step.unwrap_or(d.adaptive_step),
            ray_packets: self.ray_packets.unwrap_or(d.ray_packets),
        };
        if settings.strategy != Strategy::RayCast
            && (self.traversal.is_some()
                || self.empty_space_skipping.is_some()
                || self.adaptive_step.is_some()
                || self.ray_packets.is_some())
        {
            bail!(
                "--traversal, --empty-space-skipping, --adaptive-step and --ray-packets apply to --strategy raycast, not {}",
                settings.strategy
            );
        }
        if settings.adaptive_step
            && (settings.mode != Mode::Dvr
                || settings.traversal != Traversal::Uniform
                || settings.classification == Classification::PreIntegrated)
        {
            bail!("--adaptive-step applies to dvr with uniform traversal and a post-classified or 2D transfer function");
        }
        let mode_only = [
            ("--lmip-threshold", self.lmip_threshold.is_some(), Mode::Lmip),
            ("--iso", !self.iso.is_empty(), Mode::Iso),
            ("--slice-origin", self.slice_origin.is_some(), Mode::Slice),
            ("--slice-normal", self.slice_normal.is_some(), Mode::Slice),
            ("--tf2d", self.tf2d.is_some(), Mode::Dvr),
            ("--preintegrated", self.preintegrated == Some(true), Mode::Dvr),
        ];
        for (flag, given, mode) in mode_only {
            if given && settings.mode != mode {
                bail!(
                    "{flag} applies to --mode {}, not {}",
                    mode_name(mode),
                    mode_name(settings.mode)
                );
            }
        }
        if (settings.mode.is_projection() || settings.mode == Mode::Slice)
            && settings.shading.is_some()
        {
            bail!("--shading applies to dvr and iso, not to {}", mode_name(settings.mode));
        }
        if settings.mode != Mode::Slice || settings.slice_plane.is_some() {
            settings.validate()?;
        }
        Ok(settings)
    }

    /// The render settings for `volume`: [`SceneArgs::settings`] with the defaults that
    /// depend on the volume filled in (the slice plane through the centre), checked against it.
    pub fn settings_for(&self, volume: &Volume) -> Result<RenderSettings> {
        let mut settings = self.settings()?;
        if settings.mode == Mode::Slice && settings.slice_plane.is_none() {
            settings.slice_plane = Some(Plane {
                point: volume.geometry().world_center(),
                normal: self.slice_normal.unwrap_or([0.0, 0.0, 1.0]).into(),
            });
        }
        settings.validate_for(volume)?;
        Ok(settings)
    }

    fn classification(&self) -> Result<Classification> {
        if let Some(path) = &self.tf2d {
            if self.preintegrated == Some(true) {
                bail!("--preintegrated applies to the 1D transfer function, not with --tf2d");
            }
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read 2D transfer function {}", path.display()))?;
            let tf = TransferFunction2d::from_json_str(&text)
                .with_context(|| format!("2D transfer function {}", path.display()))?;
            return Ok(Classification::TwoD(std::sync::Arc::new(tf)));
        }
        Ok(if self.preintegrated == Some(true) {
            Classification::PreIntegrated
        } else {
            Classification::PostClassified
        })
    }

    /// The transfer function: a file, a preset, or the default for the mode.
    pub fn transfer_function(&self, volume: &Volume) -> Result<TransferFunction> {
        let range = volume.value_range();
        if let Some(path) = &self.tf {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read transfer function {}", path.display()))?;
            return TransferFunction::from_json_str(&text, &range)
                .with_context(|| format!("transfer function {}", path.display()));
        }
        if let Some(name) = &self.preset {
            return Ok(preset(name, &range)?);
        }
        Ok(if self.mode().uses_raw_opacity() {
            TransferFunction::grey_ramp(range.min, range.max)
        } else {
            preset("grey", &range)?
        })
    }

    /// The camera for `volume`.
    pub fn camera(&self, volume: &Volume) -> Result<Camera> {
        let geometry = volume.geometry();
        let size = self.size.map(|s| (s.0, s.1));
        if let Some(view) = self.view {
            let orbit_flags = [
                ("--azimuth", self.azimuth.is_some()),
                ("--elevation", self.elevation.is_some()),
                ("--roll", self.roll.is_some()),
                ("--zoom", self.zoom.is_some()),
                ("--fov", self.fov.is_some()),
                ("--pan", self.pan.is_some()),
                ("--projection perspective", self.projection == Some(Projection::Perspective)),
            ];
            if let Some((flag, _)) = orbit_flags.iter().find(|(_, set)| *set) {
                bail!("--view is an orthographic axis view; it cannot be combined with {flag}");
            }
            return Ok(Camera::axis_view(geometry, view, size)?);
        }
        let d = Orbit::default();
        let orbit = Orbit {
            azimuth: self.azimuth.unwrap_or(d.azimuth),
            elevation: self.elevation.unwrap_or(d.elevation),
            roll: self.roll.unwrap_or(d.roll),
            zoom: self.zoom.unwrap_or(d.zoom),
            fov: self.fov.unwrap_or(d.fov),
            projection: self.projection.unwrap_or(d.projection),
            pan: self.pan.unwrap_or(d.pan),
        };
        let (w, h) = size.unwrap_or(DEFAULT_SIZE);
        Ok(Camera::orbit(geometry, &orbit, w, h)?)
    }

    /// The scene with every default made explicit (what `--save-scene` writes).
    pub fn resolved(&self, camera: &Camera) -> Result<SceneArgs> {
        let s = self.settings()?;
        let mut out = self.clone();
        out.mode = Some(s.mode);
        out.step = Some(s.step);
        out.order = Some(s.order);
        out.ert = Some(s.early_ray_termination);
        out.filter = Some(s.filter);
        out.strategy = Some(s.strategy);
        if s.strategy == Strategy::RayCast {
            out.traversal = Some(s.traversal);
            out.empty_space_skipping = Some(s.empty_space_skipping);
            out.adaptive_step = Some(s.adaptive_step);
            out.ray_packets = Some(s.ray_packets);
        }
        out.shading = Some(s.shading.is_some());
        if let Some(sh) = s.shading {
            out.ambient = Some(sh.ambient);
            out.diffuse = Some(sh.diffuse);
            out.specular = Some(sh.specular);
            out.shininess = Some(sh.shininess);
        }
        out.size = Some(Size(camera.width(), camera.height()));
        if self.view.is_none() {
            let d = Orbit::default();
            out.azimuth = Some(self.azimuth.unwrap_or(d.azimuth));
            out.elevation = Some(self.elevation.unwrap_or(d.elevation));
            out.roll = Some(self.roll.unwrap_or(d.roll));
            out.zoom = Some(self.zoom.unwrap_or(d.zoom));
            out.fov = Some(self.fov.unwrap_or(d.fov));
            out.projection = Some(self.projection.unwrap_or(d.projection));
            out.pan = Some(self.pan.unwrap_or(d.pan));
        }
        out.background = Some(self.background.clone().unwrap_or_else(|| "black".into()));
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_win_over_the_scene_file() {
        let file = SceneArgs { step: Some(2.0), mode: Some(Mode::Mip), ..Default::default() };
        let flags = SceneArgs { step: Some(0.25), ..Default::default() };
        let merged = flags.over(&file).unwrap();
        assert_eq!(merged.step, Some(0.25));
        assert_eq!(merged.mode, Some(Mode::Mip));
    }

    #[test]
    fn scene_json_round_trips_and_rejects_unknown_keys() {
        let s = SceneArgs {
            input: Some("phantom:sphere:32".into()),
            size: Some(Size(64, 48)),
            view: Some(AxisView::NegZ),
            dims: Some([1, 2, 3]),
            ..Default::default()
        };
        let text = serde_json::to_string(&s).unwrap();
        assert_eq!(serde_json::from_str::<SceneArgs>(&text).unwrap(), s);
        assert!(serde_json::from_str::<SceneArgs>(r#"{"stepp": 1}"#).is_err());
    }

    #[test]
    fn backgrounds_parse() {
        assert_eq!(parse_background("transparent").unwrap(), Background::Transparent);
        assert_eq!(
            parse_background("#ff0000").unwrap(),
            Background::Color(glam::Vec3::new(1.0, 0.0, 0.0))
        );
        assert!(parse_background("1.5,0,0").is_err());
        assert!(parse_background("mauve").is_err());
    }
}
