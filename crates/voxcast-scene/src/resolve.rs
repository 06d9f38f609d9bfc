//! From a scene to what the library renders: the settings, the camera and the transfer
//! function, with the defaults filled in and every rule checked; and back, with every
//! default made explicit.

use std::sync::Arc;

use glam::DVec3;
use voxcast::camera::{AxisView, Camera, Orbit, Projection};
use voxcast::classify::{auto_transfer, preset, unit_mismatch, AUTO};
use voxcast::classify::{TransferFunction, TransferFunction2d};
use voxcast::render::{capability, Classification, Clip, Mode, ModeKind, Plane, RayCasting};
use voxcast::render::{Bricking, Gradients, RenderSettings, Strategy, StrategyKind};
use voxcast::render::{WorkEstimate, LONG_FRAME_SAMPLES};
use voxcast::shade::BlinnPhong;
use voxcast::volume::{Geometry, ValueRange, ValueSummary, DEFAULT_BRICK};
use voxcast::Volume;

use crate::{Scene, SceneError, Size, ViewName, SCENE_VERSION};
use voxcast_io::PatientSide;

/// The default orbit image size.
pub const DEFAULT_SIZE: (usize, usize) = (512, 512);

/// The slice normal when none is given (world).
const DEFAULT_SLICE_NORMAL: [f64; 3] = [0.0, 0.0, 1.0];

/// Where the camera looks from: an orbit or an axis view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum View {
    /// VTK's orbit camera.
    Orbit(Orbit),
    /// An orthographic view along a voxel axis.
    Axis(AxisView),
}

/// What the library renders: a scene resolved against its volume.
#[derive(Debug, Clone)]
pub struct Resolved {
    /// Everything about the frame but the volume, the camera and the TF.
    pub settings: RenderSettings,
    /// The view.
    pub camera: Camera,
    /// The 1D transfer function.
    pub transfer: TransferFunction,
}

impl Resolved {
    /// The frame's work on a volume of `geometry`: rays × the most samples a ray can take
    /// ([`voxcast::render::work`]), known before it starts.
    pub fn work(&self, geometry: &Geometry) -> WorkEstimate {
        self.settings.work(geometry, &self.camera)
    }

    /// A warning for a frame whose work is over [`LONG_FRAME_SAMPLES`] (a render of tens of
    /// seconds or more), saying what would make it smaller; `None` below it.
    pub fn work_warning(&self, geometry: &Geometry) -> Option<String> {
        let work = self.work(geometry);
        (work.samples() > LONG_FRAME_SAMPLES).then(|| {
            format!(
                "this frame may take a long time: up to {} (a larger step or a smaller \
                 size makes it shorter)",
                work.describe(&self.camera)
            )
        })
    }
}

impl Scene {
    /// Checks everything that does not need the volume: the keys against the mode and the
    /// strategy, the values' ranges, and the capability table (perspective aside).
    pub fn check(&self) -> Result<(), SceneError> {
        self.settings_around(DVec3::ZERO).map(drop)
    }

    /// The render settings for `volume`, checked against it (the slice plane goes through
    /// the world centre when no origin is given).
    pub fn settings_for(&self, volume: &Volume) -> Result<RenderSettings, SceneError> {
        let settings = self.settings_around(volume.geometry().world_center())?;
        settings.validate_for(volume)?;
        Ok(settings)
    }

    /// The render settings on `geometry`, checked except against the values (a volume not
    /// read yet).
    pub fn settings_on(&self, geometry: &Geometry) -> Result<RenderSettings, SceneError> {
        self.settings_around(geometry.world_center())
    }

    /// Settings and camera and TF for `volume`, every rule checked. `inline_tf` is a
    /// transfer function given as text (the viewer's), taken before the `tf` file.
    pub fn resolve(
        &self,
        volume: &Volume,
        inline_tf: Option<&str>,
    ) -> Result<Resolved, SceneError> {
        let summary = self.uses_auto(inline_tf.is_some()).then(|| volume.value_summary());
        self.resolve_parts(volume.geometry(), &volume.value_range(), summary.as_deref(), inline_tf)
    }

    /// [`Scene::resolve`] for a volume known by its grid, its values' range and, where it
    /// is known, the summary the default transfer function is derived from (a volume read
    /// brick by brick has none: its default is the `grey` preset).
    pub fn resolve_parts(
        &self,
        geometry: &Geometry,
        range: &ValueRange,
        summary: Option<&ValueSummary>,
        inline_tf: Option<&str>,
    ) -> Result<Resolved, SceneError> {
        let settings = self.settings_around(geometry.world_center())?;
        settings.validate_against(geometry, range)?;
        let camera = self.camera(geometry)?;
        capability::check(settings.strategy.kind(), &settings, Some(&camera))
            .map_err(voxcast::render::RenderError::from)?;
        let transfer = self.transfer_function(range, summary, inline_tf)?;
        Ok(Resolved { settings, camera, transfer })
    }

    /// Whether the transfer function is the `auto` one, derived from the volume's
    /// [`ValueSummary`]: asked for by name, or DVR's default (no `tf`, no preset, no inline
    /// text).
    pub fn uses_auto(&self, inline_tf: bool) -> bool {
        if inline_tf || self.tf.is_some() {
            return false;
        }
        match self.preset.as_deref() {
            Some(name) => name == AUTO,
            None => self.mode_kind() == ModeKind::Dvr,
        }
    }

    /// The settings, the slice plane (when no origin is given) through `centre`.
    fn settings_around(&self, centre: DVec3) -> Result<RenderSettings, SceneError> {
        let mode_kind = self.mode_kind();
        self.check_mode_keys(mode_kind)?;
        let d = RenderSettings::default();
        let settings = RenderSettings {
            mode: self.mode(mode_kind, centre)?,
            step: self.step.unwrap_or(d.step),
            order: self.order.unwrap_or(d.order),
            early_ray_termination: self.ert.unwrap_or(d.early_ray_termination),
            filter: self.filter.unwrap_or(d.filter),
            shading: self.shading()?,
            background: self.background.unwrap_or(d.background),
            clip: Clip::from_lists(self.crop, &self.clip_plane),
            jitter: self.jitter.unwrap_or_else(|| self.jitters_by_default(mode_kind)),
            strategy: self.strategy()?,
        };
        settings.validate()?;
        self.check_gradients(&settings)?;
        capability::check(settings.strategy.kind(), &settings, None)
            .map_err(voxcast::render::RenderError::from)?;
        Ok(settings)
    }

    /// Precomputed gradients need shading, and the budget is `auto`'s.
    fn check_gradients(&self, settings: &RenderSettings) -> Result<(), SceneError> {
        if self.gradients == Some(Gradients::Precomputed) && settings.shading.is_none() {
            return Err(SceneError::Needs {
                key: "gradients",
                value: Some("precomputed"),
                needs: "shading",
                needs_value: "on",
            });
        }
        if self.gradient_budget.is_some() && self.gradients != Some(Gradients::Auto) {
            return Err(SceneError::Needs {
                key: "gradient-budget",
                value: None,
                needs: "gradients",
                needs_value: "auto",
            });
        }
        Ok(())
    }

    /// Jitter's default: on for an orbit ray cast (its first samples offset per pixel, so
    /// that the sample lattice's wood-grain rings do not show), off for an axis view (exact
    /// sample positions, one pixel per voxel), a slice and the other strategies. A side of
    /// the patient is an orbit: jittered.
    fn jitters_by_default(&self, mode: ModeKind) -> bool {
        let ray_cast = self.strategy.is_none_or(|s| s == StrategyKind::RayCast);
        !matches!(self.view, Some(ViewName::Axis(_))) && ray_cast && mode != ModeKind::Slice
    }

    /// Refuses the keys of another mode.
    fn check_mode_keys(&self, given: ModeKind) -> Result<(), SceneError> {
        let keys = [
            ("lmip-threshold", self.lmip_threshold.is_some(), ModeKind::Lmip),
            ("iso", !self.iso.is_empty(), ModeKind::Iso),
            ("slice-origin", self.slice_origin.is_some(), ModeKind::Slice),
            ("slice-normal", self.slice_normal.is_some(), ModeKind::Slice),
            ("tf2d", self.tf2d.is_some(), ModeKind::Dvr),
            ("preintegrated", self.preintegrated == Some(true), ModeKind::Dvr),
        ];
        match keys.into_iter().find(|&(_, set, mode)| set && mode != given) {
            Some((key, _, mode)) => Err(SceneError::ModeOnly { key, mode, given }),
            None => Ok(()),
        }
    }

    /// The mode with its data.
    fn mode(&self, kind: ModeKind, centre: DVec3) -> Result<Mode, SceneError> {
        Ok(match kind {
            ModeKind::Dvr => Mode::Dvr(self.classification()?),
            ModeKind::Mip => Mode::Mip,
            ModeKind::Minip => Mode::Minip,
            ModeKind::Average => Mode::Average,
            ModeKind::Lmip => Mode::Lmip { threshold: self.lmip_threshold.unwrap_or(0.0) },
            ModeKind::Iso => Mode::Iso(self.iso.clone()),
            ModeKind::Slice => Mode::Slice(Plane {
                point: self.slice_origin.map_or(centre, DVec3::from),
                normal: self.slice_normal.unwrap_or(DEFAULT_SLICE_NORMAL).into(),
            }),
        })
    }

    /// DVR's classification: the 2D TF file, pre-integration, or post-classification.
    fn classification(&self) -> Result<Classification, SceneError> {
        let Some(path) = &self.tf2d else {
            return Ok(if self.preintegrated == Some(true) {
                Classification::PreIntegrated
            } else {
                Classification::PostClassified
            });
        };
        if self.preintegrated == Some(true) {
            return Err(SceneError::PreIntegratedWith2d);
        }
        let what = "2D transfer function";
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Read {
            what,
            path: path.clone(),
            source,
        })?;
        let tf = TransferFunction2d::from_json_str(&text)
            .map_err(|source| SceneError::TransferFunction { path: Some(path.clone()), source })?;
        Ok(Classification::TwoD(Arc::new(tf)))
    }

    /// The strategy with ray casting's options; those options with another strategy are
    /// refused.
    fn strategy(&self) -> Result<Strategy, SceneError> {
        let kind = self.strategy_kind();
        let ray_keys = [
            ("traversal", self.traversal.is_some()),
            ("empty-space-skipping", self.empty_space_skipping.is_some()),
            ("adaptive-step", self.adaptive_step.is_some()),
            ("ray-packets", self.ray_packets.is_some()),
            ("gradients", self.gradients.is_some()),
            ("gradient-budget", self.gradient_budget.is_some()),
            ("bricks", self.bricks.is_some()),
            ("brick", self.brick.is_some()),
        ];
        if kind != StrategyKind::RayCast {
            if let Some((key, _)) = ray_keys.into_iter().find(|(_, set)| *set) {
                return Err(SceneError::RayCastOnly { key, strategy: kind });
            }
            return Ok(kind.with_defaults());
        }
        let d = RayCasting::default();
        Ok(Strategy::RayCast(RayCasting {
            traversal: self.traversal.unwrap_or(d.traversal),
            empty_space_skipping: self.empty_space_skipping.unwrap_or(d.empty_space_skipping),
            adaptive_step: self.adaptive_step.unwrap_or(d.adaptive_step),
            ray_packets: self.ray_packets.unwrap_or(d.ray_packets),
            bricks: self.bricking(),
            gradients: self.gradients.unwrap_or(d.gradients),
            gradient_budget: self.gradient_budget.unwrap_or(d.gradient_budget),
        }))
    }

    /// The brick path: on with `bricks`, or with a `brick` size unless `bricks` is off.
    fn bricking(&self) -> Option<Bricking> {
        let on = self.bricks.unwrap_or(self.brick.is_some());
        on.then(|| Bricking { size: self.brick.unwrap_or(DEFAULT_BRICK), tint: false })
    }

    /// Blinn–Phong from the coefficients (their defaults where absent); coefficients
    /// without shading are refused.
    fn shading(&self) -> Result<Option<BlinnPhong>, SceneError> {
        let coefficients = [self.ambient, self.diffuse, self.specular, self.shininess];
        if !self.shading.unwrap_or(false) {
            if coefficients.iter().any(Option::is_some) {
                return Err(SceneError::NeedsShading);
            }
            return Ok(None);
        }
        let d = BlinnPhong::default();
        Ok(Some(BlinnPhong {
            ambient: self.ambient.unwrap_or(d.ambient),
            diffuse: self.diffuse.unwrap_or(d.diffuse),
            specular: self.specular.unwrap_or(d.specular),
            shininess: self.shininess.unwrap_or(d.shininess),
        }))
    }

    /// The transfer function: `inline` text, else the `tf` file, else the preset, else the
    /// mode's default: an opaque grey ramp over the data range for every mode but DVR, and
    /// for DVR the `auto` one derived from `summary` ([`voxcast::classify::auto`]), or the
    /// `grey` preset where the summary is not known. `--preset auto` without a summary is an
    /// error.
    pub fn transfer_function(
        &self,
        range: &ValueRange,
        summary: Option<&ValueSummary>,
        inline: Option<&str>,
    ) -> Result<TransferFunction, SceneError> {
        let parse = |text: &str, path: Option<&std::path::Path>| {
            TransferFunction::from_json_str(text, range).map_err(|source| {
                SceneError::TransferFunction { path: path.map(|p| p.to_path_buf()), source }
            })
        };
        if let Some(text) = inline {
            return parse(text, None);
        }
        if let Some(path) = &self.tf {
            let what = "transfer function";
            let text = std::fs::read_to_string(path).map_err(|source| SceneError::Read {
                what,
                path: path.clone(),
                source,
            })?;
            return parse(&text, Some(path));
        }
        let preset = |name: &str| {
            preset(name, range)
                .map_err(|source| SceneError::TransferFunction { path: None, source })
        };
        match (self.preset.as_deref(), summary) {
            (Some(AUTO), Some(summary)) => Ok(auto_transfer(summary)),
            (Some(AUTO), None) => Err(SceneError::AutoNeedsValues),
            (Some(name), _) => preset(name),
            (None, _) if self.mode_kind().uses_raw_opacity() => {
                Ok(TransferFunction::grey_ramp(range.min, range.max))
            }
            (None, Some(summary)) => Ok(auto_transfer(summary)),
            (None, None) => preset("grey"),
        }
    }

    /// A warning when the scene's preset is in data units (Hounsfield units) that data over
    /// `range` cannot be in (the rule is [`voxcast::classify::unit_mismatch`]'s), worded
    /// with the flag for the command line and the viewer alike; `None` when it may fit, or
    /// when a `tf` file or no preset is given.
    pub fn preset_warning(&self, range: &ValueRange) -> Option<String> {
        let name = self.preset.as_deref().filter(|_| self.tf.is_none())?;
        let why = unit_mismatch(name, range)?;
        Some(format!(
            "--preset {name} is in Hounsfield units, but the data range is {}..{}: {why} \
             (use --preset {name}:relative to spread it over the data range)",
            range.min, range.max
        ))
    }

    /// The camera placement: an axis view takes none of the orbit keys; a side of the
    /// patient (`anterior`, …, the default where the scene's `space` is known) is the orbit
    /// whose azimuth, elevation and roll turn the camera from that side, superior up (anterior
    /// up from above and below), as 3D Slicer's views stand; otherwise the angles turn it
    /// from VTK's start (on +z looking down −z, +y up).
    pub fn view(&self) -> Result<View, SceneError> {
        let side = match self.view {
            Some(ViewName::Axis(axis)) => {
                let orbit_keys = [
                    ("azimuth", self.azimuth.is_some()),
                    ("elevation", self.elevation.is_some()),
                    ("roll", self.roll.is_some()),
                    ("zoom", self.zoom.is_some()),
                    ("fov", self.fov.is_some()),
                    ("pan", self.pan.is_some()),
                    ("dolly", self.dolly.is_some()),
                    ("projection perspective", self.projection == Some(Projection::Perspective)),
                ];
                if let Some((key, _)) = orbit_keys.into_iter().find(|(_, set)| *set) {
                    return Err(SceneError::AxisView { key });
                }
                return Ok(View::Axis(axis));
            }
            Some(ViewName::Side(side)) => Some(side),
            None => self.space.map(|_| PatientSide::Anterior),
        };
        let orbit = self.orbit_keys();
        Ok(View::Orbit(match side {
            None => orbit,
            Some(side) => {
                let space = self.space.ok_or(SceneError::SideNeedsSpace { side })?;
                let (forward, up) = side.camera(space.0);
                orbit.from_start(DVec3::from_array(forward), DVec3::from_array(up))
            }
        }))
    }

    /// The orbit keys with their defaults, the angles as given (relative to the side of
    /// the patient, if any).
    fn orbit_keys(&self) -> Orbit {
        let d = Orbit::default();
        Orbit {
            azimuth: self.azimuth.unwrap_or(d.azimuth),
            elevation: self.elevation.unwrap_or(d.elevation),
            roll: self.roll.unwrap_or(d.roll),
            zoom: self.zoom.unwrap_or(d.zoom),
            fov: self.fov.unwrap_or(d.fov),
            projection: self.projection.unwrap_or(d.projection),
            pan: self.pan.unwrap_or(d.pan),
            dolly: self.dolly.unwrap_or(d.dolly),
        }
    }

    /// The image size on `geometry`: the given one, else an axis view's one pixel per voxel,
    /// else [`DEFAULT_SIZE`].
    pub fn image_size(&self, geometry: &Geometry) -> Result<(usize, usize), SceneError> {
        Ok(match (self.size, self.view()?) {
            (Some(Size(w, h)), _) => (w, h),
            (None, View::Orbit(_)) => DEFAULT_SIZE,
            (None, View::Axis(axis)) => {
                let (c, r) = axis.image_axes();
                (geometry.dims()[c], geometry.dims()[r])
            }
        })
    }

    /// The camera for `geometry`.
    pub fn camera(&self, geometry: &Geometry) -> Result<Camera, SceneError> {
        let size = self.image_size(geometry)?;
        Ok(match self.view()? {
            View::Axis(axis) => Camera::axis_view(geometry, axis, Some(size))?,
            View::Orbit(orbit) => Camera::orbit(geometry, &orbit, size.0, size.1)?,
        })
    }

    /// The scene with every default made explicit for `volume` seen by `camera` (what
    /// `--save-scene` and the viewer's export write): the same image whatever the defaults
    /// become. The input keys and `tf` are kept as given.
    /// The default transfer function is written as its name, `auto` (derived from the
    /// volume's values) for DVR.
    pub fn explicit(&self, volume: &Volume, camera: &Camera) -> Result<Scene, SceneError> {
        let mut out = self.explicit_parts(volume.geometry(), &volume.value_range(), camera)?;
        if self.uses_auto(false) {
            out.preset = Some(AUTO.into());
        }
        Ok(out)
    }

    /// [`Scene::explicit`] for a volume known by its grid and its values only (one read
    /// brick by brick): DVR's default transfer function is then `grey`, and written so.
    pub fn explicit_parts(
        &self,
        geometry: &Geometry,
        range: &ValueRange,
        camera: &Camera,
    ) -> Result<Scene, SceneError> {
        let s = self.settings_on(geometry)?;
        s.validate_against(geometry, range)?;
        let mut out = self.clone();
        if self.uses_auto(false) && self.preset.is_none() {
            out.preset = Some("grey".into());
        }
        out.version = Some(SCENE_VERSION);
        out.mode = Some(s.mode.kind());
        match &s.mode {
            Mode::Lmip { threshold } => out.lmip_threshold = Some(*threshold),
            Mode::Slice(plane) => {
                out.slice_origin = Some(plane.point.to_array());
                out.slice_normal = Some(plane.normal.to_array());
            }
            _ => {}
        }
        (out.step, out.order, out.ert) =
            (Some(s.step), Some(s.order), Some(s.early_ray_termination));
        (out.filter, out.jitter) = (Some(s.filter), Some(s.jitter));
        out.strategy = Some(s.strategy.kind());
        if let Some(r) = s.strategy.ray_casting() {
            out.traversal = Some(r.traversal);
            out.empty_space_skipping = Some(r.empty_space_skipping);
            out.adaptive_step = Some(r.adaptive_step);
            out.ray_packets = Some(r.ray_packets);
            out.gradients = Some(r.gradients);
            out.gradient_budget = (r.gradients == Gradients::Auto).then_some(r.gradient_budget);
            out.bricks = Some(r.bricks.is_some());
            out.brick = r.bricks.map(|b| b.size);
        }
        out.shading = Some(s.shading.is_some());
        if let Some(sh) = s.shading {
            (out.ambient, out.diffuse) = (Some(sh.ambient), Some(sh.diffuse));
            (out.specular, out.shininess) = (Some(sh.specular), Some(sh.shininess));
        }
        out.size = Some(Size(camera.width(), camera.height()));
        if let View::Orbit(_) = self.view()? {
            if self.view.is_none() && self.space.is_some() {
                out.view = Some(ViewName::Side(PatientSide::Anterior));
            }
            let o = self.orbit_keys();
            (out.azimuth, out.elevation, out.roll) =
                (Some(o.azimuth), Some(o.elevation), Some(o.roll));
            (out.zoom, out.fov, out.pan) = (Some(o.zoom), Some(o.fov), Some(o.pan));
            out.dolly = Some(o.dolly);
            out.projection = Some(o.projection);
        }
        out.background = Some(s.background);
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use voxcast::phantom::Phantom;
    use voxcast::VoxelType;

    fn scene(json: &str) -> Scene {
        Scene::from_json_str(json).unwrap()
    }

    #[test]
    fn the_work_of_a_frame_is_known_before_it_starts_and_a_long_one_warns() {
        let volume = Phantom::MarschnerLobb.generate(64, VoxelType::U8).unwrap();
        let g = volume.geometry();
        let small = scene(r#"{"size": "128x128"}"#).resolve(&volume, None).unwrap();
        // 63·√3 = 109.1 voxels at step 0.5: 218 steps and the first sample.
        assert_eq!(small.work(g).samples_per_ray, 219);
        assert_eq!(small.work(g).samples(), 128 * 128 * 219);
        assert_eq!(small.work_warning(g), None);
        let huge = scene(r#"{"size": "4096x4096", "step": 0.01}"#).resolve(&volume, None).unwrap();
        let w = huge.work_warning(g).expect("a warning");
        assert!(w.contains("4096x4096 rays × 10912 samples per ray"), "{w}");
    }

    #[test]
    fn mode_keys_need_their_mode() {
        for (json, key) in [
            (r#"{"iso": ["1"]}"#, "iso"),
            (r#"{"mode": "mip", "lmip-threshold": 1}"#, "lmip-threshold"),
            (r#"{"slice-normal": [1, 0, 0]}"#, "slice-normal"),
            (r#"{"mode": "mip", "preintegrated": true}"#, "preintegrated"),
        ] {
            match scene(json).check() {
                Err(SceneError::ModeOnly { key: k, .. }) => assert_eq!(k, key, "{json}"),
                other => panic!("{json}: {other:?}"),
            }
        }
        assert!(matches!(
            scene(r#"{"strategy": "splat", "traversal": "dda"}"#).check(),
            Err(SceneError::RayCastOnly { key: "traversal", strategy: StrategyKind::Splat })
        ));
        assert!(matches!(scene(r#"{"ambient": 0.3}"#).check(), Err(SceneError::NeedsShading)));
        assert!(matches!(
            scene(r#"{"view": "x", "pan": [0, 0]}"#).view(),
            Err(SceneError::AxisView { key: "pan" })
        ));
        assert!(scene(r#"{"mode": "slice"}"#).check().is_ok(), "the plane comes with the volume");
        // The capability table, through the scene.
        assert!(matches!(
            scene(r#"{"mode": "mip", "shading": true}"#).check(),
            Err(SceneError::Render(voxcast::render::RenderError::Unsupported(_)))
        ));
    }

    #[test]
    fn a_hu_preset_on_unit_data_warns_and_relative_does_not() {
        let unit = ValueRange { min: 0.0, max: 1.0, mean: 0.5 };
        let w = scene(r#"{"preset": "ct-skin"}"#).preset_warning(&unit).unwrap();
        assert!(
            w.starts_with("--preset ct-skin is in Hounsfield units, but the data range is 0..1: "),
            "{w}"
        );
        assert!(w.ends_with("(use --preset ct-skin:relative to spread it over the data range)"));
        for json in [
            r#"{"preset": "ct-skin:relative"}"#,
            r#"{"preset": "mri"}"#,
            r#"{}"#,
            r#"{"preset": "ct-skin", "tf": "x.json"}"#,
        ] {
            assert_eq!(scene(json).preset_warning(&unit), None, "{json}");
        }
        let ct = ValueRange { min: -1024.0, max: 2000.0, mean: -500.0 };
        assert_eq!(scene(r#"{"preset": "ct-bone"}"#).preset_warning(&ct), None);
        // The relative form resolves: its span is the data range.
        let tf = scene(r#"{"preset": "ct-skin:relative"}"#).transfer_function(&unit, None, None);
        assert_eq!(tf.unwrap().value_span(), (0.0, 1.0));
    }

    #[test]
    fn the_explicit_scene_resolves_to_the_same_frame() {
        let volume = Phantom::MarschnerLobb.generate(24, VoxelType::U8).unwrap();
        for json in [
            r#"{"mode": "slice", "azimuth": 40, "size": "20x10"}"#,
            r#"{"mode": "lmip", "shading": false, "view": "-y"}"#,
            r#"{"mode": "iso", "iso": ["100:#ff8040:0.5"], "shading": true, "specular": 0.5}"#,
            r#"{"traversal": "dda", "jitter": true, "projection": "perspective", "pan": [0.1, 0]}"#,
            r#"{"strategy": "shear-warp", "background": "0.5,0.25,1"}"#,
        ] {
            let s = scene(json);
            let a = s.resolve(&volume, None).unwrap();
            let explicit = s.explicit(&volume, &a.camera).unwrap();
            let again = Scene::from_json_str(&explicit.to_json_string()).unwrap();
            assert_eq!(again, explicit, "{json}");
            let b = again.resolve(&volume, None).unwrap();
            assert_eq!((a.settings, a.camera), (b.settings, b.camera), "{json}");
            assert_eq!(a.transfer, b.transfer, "{json}");
        }
    }
}
