//! The strategy of a frame: which family of algorithms turns the volume into an image, and
//! for ray casting, how a ray visits the volume.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;
use std::sync::atomic::AtomicBool;

use super::{
    fourier, raycast, shear_warp, slicing, splat, RenderError, RenderSettings, RenderStats,
};
use crate::camera::Camera;
use crate::classify::TransferFunction;
use crate::image::Image;
use crate::volume::Volume;

/// The order of the loops that make a frame. All reuse the same sampling, classification,
/// shading and compositing, and agree with ray casting within stated tolerances.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Strategy {
    /// Image order: one ray per pixel ([`Traversal`] says how it visits the volume).
    #[default]
    #[serde(rename = "raycast")]
    RayCast,
    /// Object order: Westover's splatting with a sheet buffer.
    Splat,
    /// Object order: axis-aligned slice stacks, bilinear (2D texture mapping).
    Slice2d,
    /// Object order: view-aligned slices, trilinear (3D texture mapping).
    Slice3d,
    /// Hybrid: Lacroute and Levoy's shear-warp factorisation.
    ShearWarp,
    /// Hybrid: Fourier projection-slice volume rendering (X-ray projections only).
    Fourier,
}

/// The strategy names [`Strategy::from_str`] accepts.
pub const STRATEGY_NAMES: &[&str] =
    &["raycast", "splat", "slice2d", "slice3d", "shear-warp", "fourier"];

impl Strategy {
    /// Every strategy, in the order of [`STRATEGY_NAMES`].
    pub const ALL: [Strategy; 6] = [
        Strategy::RayCast,
        Strategy::Splat,
        Strategy::Slice2d,
        Strategy::Slice3d,
        Strategy::ShearWarp,
        Strategy::Fourier,
    ];

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        STRATEGY_NAMES[Strategy::ALL.iter().position(|&s| s == self).unwrap_or(0)]
    }
}

impl fmt::Display for Strategy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Strategy {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "raycast" | "ray-cast" | "raycasting" => Ok(Strategy::RayCast),
            "splat" | "splatting" => Ok(Strategy::Splat),
            "slice2d" => Ok(Strategy::Slice2d),
            "slice3d" => Ok(Strategy::Slice3d),
            "shear-warp" | "shearwarp" => Ok(Strategy::ShearWarp),
            "fourier" => Ok(Strategy::Fourier),
            other => {
                Err(format!("unknown strategy '{other}' (expected {})", STRATEGY_NAMES.join(", ")))
            }
        }
    }
}

/// Neighbourhood of the voxels a digital ray steps through.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Connectivity {
    /// Face neighbours only: a step changes one coordinate.
    #[serde(rename = "6")]
    Six,
    /// Face and edge neighbours: a step changes at most two coordinates.
    #[serde(rename = "18")]
    Eighteen,
    /// Face, edge and corner neighbours: one voxel per slice (Bresenham in 3D).
    #[default]
    #[serde(rename = "26")]
    TwentySix,
}

/// How a ray cast visits the volume.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum Traversal {
    /// Samples at equal steps along the ray (the reference).
    #[default]
    Uniform,
    /// Amanatides–Woo 3D DDA: one sample in every cell the ray crosses, weighted by the
    /// length of the crossing.
    Dda,
    /// Digital rays from a template translated over the base plane (Yagel and Kaufman);
    /// orthographic only.
    Template(Connectivity),
}

/// The traversal names [`Traversal::from_str`] accepts.
pub const TRAVERSAL_NAMES: &[&str] =
    &["uniform", "dda", "template", "template-26", "template-18", "template-6"];

impl fmt::Display for Traversal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Traversal::Uniform => "uniform",
            Traversal::Dda => "dda",
            Traversal::Template(Connectivity::TwentySix) => "template-26",
            Traversal::Template(Connectivity::Eighteen) => "template-18",
            Traversal::Template(Connectivity::Six) => "template-6",
        })
    }
}

impl TryFrom<String> for Traversal {
    type Error = String;
    fn try_from(s: String) -> Result<Self, String> {
        s.parse()
    }
}

impl From<Traversal> for String {
    fn from(t: Traversal) -> String {
        t.to_string()
    }
}

impl FromStr for Traversal {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "uniform" => Ok(Traversal::Uniform),
            "dda" => Ok(Traversal::Dda),
            "template" | "template-26" => Ok(Traversal::Template(Connectivity::TwentySix)),
            "template-18" => Ok(Traversal::Template(Connectivity::Eighteen)),
            "template-6" => Ok(Traversal::Template(Connectivity::Six)),
            other => Err(format!(
                "unknown traversal '{other}' (expected {})",
                TRAVERSAL_NAMES.join(", ")
            )),
        }
    }
}

/// Renders `volume` as seen by `camera` through `tf` with the settings' strategy.
pub fn render(
    volume: &Volume,
    camera: &Camera,
    tf: &TransferFunction,
    settings: &RenderSettings,
) -> Result<(Image, RenderStats), RenderError> {
    render_cancellable(volume, camera, tf, settings, None)
}

/// [`render`], stopping with [`RenderError::Cancelled`] soon after `cancel` is set.
pub fn render_cancellable(
    volume: &Volume,
    camera: &Camera,
    tf: &TransferFunction,
    settings: &RenderSettings,
    cancel: Option<&AtomicBool>,
) -> Result<(Image, RenderStats), RenderError> {
    settings.validate_for(volume)?;
    match settings.strategy {
        Strategy::RayCast => raycast::render_cancellable(volume, camera, tf, settings, cancel),
        Strategy::Splat => splat::render(volume, camera, tf, settings, cancel),
        Strategy::Slice2d => slicing::render_2d(volume, camera, tf, settings, cancel),
        Strategy::Slice3d => slicing::render_3d(volume, camera, tf, settings, cancel),
        Strategy::ShearWarp => shear_warp::render(volume, camera, tf, settings, cancel),
        Strategy::Fourier => fourier::render(volume, camera, tf, settings, cancel),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for s in Strategy::ALL {
            assert_eq!(s.name().parse::<Strategy>(), Ok(s));
        }
        for name in TRAVERSAL_NAMES {
            let t: Traversal = name.parse().unwrap();
            assert_eq!(t.to_string().parse::<Traversal>(), Ok(t));
        }
        assert!("warp".parse::<Strategy>().unwrap_err().contains("shear-warp"));
        assert!("bresenham".parse::<Traversal>().unwrap_err().contains("template-18"));
    }
}
