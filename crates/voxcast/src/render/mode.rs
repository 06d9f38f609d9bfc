//! The mode of a frame — how the samples of a ray become a pixel — with the data each mode
//! needs: DVR its classification, LMIP its threshold, iso its surfaces, slice its plane.

use std::sync::Arc;

use super::clip::Plane;
use super::iso::IsoSurface;
use super::RenderError;
use crate::choice::choice;
use crate::classify::TransferFunction2d;

/// The most isosurfaces one frame may show (a segment between two samples can cross each).
pub const MAX_ISOSURFACES: usize = 16;

/// How the samples of a ray become a pixel, with what the mode needs.
#[derive(Debug, Clone, PartialEq)]
pub enum Mode {
    /// Emission–absorption compositing through the transfer function, classified as given.
    Dvr(Classification),
    /// Maximum intensity projection.
    Mip,
    /// Minimum intensity projection.
    Minip,
    /// Mean of the samples (synthetic X-ray).
    Average,
    /// Local maximum intensity projection: the first local maximum above `threshold` (data
    /// units; Sato et al. 1998), or the plain maximum where the ray never exceeds it.
    Lmip {
        /// The value a local maximum must rise above.
        threshold: f32,
    },
    /// First-hit isosurfaces (any order, at most [`MAX_ISOSURFACES`]), shaded with the
    /// gradient normal; outer ones may be translucent.
    Iso(Vec<IsoSurface>),
    /// A cutting plane (world) shown in its 3D position.
    Slice(Plane),
}

impl Default for Mode {
    /// Post-classified DVR.
    fn default() -> Self {
        Mode::Dvr(Classification::PostClassified)
    }
}

/// How samples are classified in DVR.
#[derive(Debug, Clone, Default, PartialEq)]
pub enum Classification {
    /// Post-classification: the 1D TF at each sample, opacity corrected for the step.
    #[default]
    PostClassified,
    /// Pre-integrated slabs between samples (Engel et al. 2001) of the 1D TF.
    PreIntegrated,
    /// A 2D TF over (value, gradient magnitude), replacing the 1D TF.
    TwoD(Arc<TransferFunction2d>),
}

/// A mode without its data: what a request names and a strategy supports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum ModeKind {
    /// [`Mode::Dvr`].
    #[default]
    Dvr,
    /// [`Mode::Mip`].
    Mip,
    /// [`Mode::Minip`].
    Minip,
    /// [`Mode::Average`].
    Average,
    /// [`Mode::Lmip`].
    Lmip,
    /// [`Mode::Iso`].
    Iso,
    /// [`Mode::Slice`].
    Slice,
}

choice!(ModeKind, "mode", [
    ModeKind::Dvr => "dvr",
    ModeKind::Mip => "mip",
    ModeKind::Minip => "minip",
    ModeKind::Average => "average" | "mean",
    ModeKind::Lmip => "lmip",
    ModeKind::Iso => "iso",
    ModeKind::Slice => "slice",
]);

impl ModeKind {
    /// True for the projections (one value per ray shown through the TF).
    pub fn is_projection(self) -> bool {
        matches!(self, ModeKind::Mip | ModeKind::Minip | ModeKind::Average | ModeKind::Lmip)
    }

    /// True where the TF's opacity is used as it is, not corrected for the step (everything
    /// but DVR).
    pub fn uses_raw_opacity(self) -> bool {
        self != ModeKind::Dvr
    }

    /// True for the modes that light their samples (DVR and isosurfaces).
    pub fn is_shaded(self) -> bool {
        matches!(self, ModeKind::Dvr | ModeKind::Iso)
    }
}

impl Mode {
    /// The mode without its data.
    pub fn kind(&self) -> ModeKind {
        match self {
            Mode::Dvr(_) => ModeKind::Dvr,
            Mode::Mip => ModeKind::Mip,
            Mode::Minip => ModeKind::Minip,
            Mode::Average => ModeKind::Average,
            Mode::Lmip { .. } => ModeKind::Lmip,
            Mode::Iso(_) => ModeKind::Iso,
            Mode::Slice(_) => ModeKind::Slice,
        }
    }

    /// The mode's name (as [`ModeKind`] writes it).
    pub fn name(&self) -> &'static str {
        self.kind().name()
    }

    /// True for the projections.
    pub fn is_projection(&self) -> bool {
        self.kind().is_projection()
    }

    /// True where the TF's opacity is used as it is (everything but DVR).
    pub fn uses_raw_opacity(&self) -> bool {
        self.kind().uses_raw_opacity()
    }

    /// DVR's classification; `None` for the other modes.
    pub fn classification(&self) -> Option<&Classification> {
        match self {
            Mode::Dvr(c) => Some(c),
            _ => None,
        }
    }

    /// The LMIP threshold (ignored by the other reducers, so 0 for them).
    pub fn lmip_threshold(&self) -> f32 {
        match self {
            Mode::Lmip { threshold } => *threshold,
            _ => 0.0,
        }
    }

    /// Checks the mode's data on its own (iso values against the data range are checked
    /// with the volume, [`super::RenderSettings::validate_for`]).
    pub fn validate(&self) -> Result<(), RenderError> {
        match self {
            Mode::Lmip { threshold } if !threshold.is_finite() => {
                Err(RenderError::BadThreshold(*threshold))
            }
            Mode::Iso(surfaces) if surfaces.is_empty() => Err(RenderError::NoIsosurfaces),
            Mode::Iso(surfaces) if surfaces.len() > MAX_ISOSURFACES => {
                Err(RenderError::TooManyIsosurfaces(surfaces.len()))
            }
            Mode::Iso(surfaces) => surfaces.iter().try_for_each(|s| s.validate()),
            Mode::Slice(plane) => plane.validate().map_err(RenderError::BadSlicePlane),
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_aliases_parse() {
        for &m in ModeKind::ALL {
            assert_eq!(m.name().parse::<ModeKind>(), Ok(m));
            assert_eq!(m.to_string(), m.name());
        }
        assert_eq!("mean".parse::<ModeKind>(), Ok(ModeKind::Average));
        let err = "nope".parse::<ModeKind>().unwrap_err();
        assert!(err.contains("unknown mode 'nope'") && err.contains("lmip"), "{err}");
        let json = serde_json::to_string(&ModeKind::Minip).unwrap();
        assert_eq!(json, "\"minip\"");
        assert_eq!(serde_json::from_str::<ModeKind>(&json).unwrap(), ModeKind::Minip);
    }

    #[test]
    fn mode_data_is_checked() {
        assert!(Mode::Lmip { threshold: f32::NAN }.validate().is_err());
        assert_eq!(Mode::Iso(vec![]).validate(), Err(RenderError::NoIsosurfaces));
        let surface = IsoSurface { value: 1.0, rgb: glam::Vec3::ONE, alpha: 1.0 };
        let many = Mode::Iso(vec![surface; MAX_ISOSURFACES + 1]);
        assert_eq!(many.validate(), Err(RenderError::TooManyIsosurfaces(MAX_ISOSURFACES + 1)));
        assert!(Mode::Iso(vec![surface; MAX_ISOSURFACES]).validate().is_ok());
        let flat = Plane { point: glam::DVec3::ZERO, normal: glam::DVec3::ZERO };
        assert!(matches!(Mode::Slice(flat).validate(), Err(RenderError::BadSlicePlane(_))));
    }
}
