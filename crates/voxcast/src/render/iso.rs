//! First-hit isosurfaces: a crossing of an iso value between two samples, refined by
//! bisection to sub-voxel accuracy, then shaded with the gradient normal.
//!
//! Several iso values may be given, each with its own colour and opacity, so outer surfaces
//! can be translucent: the hits along a ray are composited front to back in the order they
//! are met, and the ray stops at the early-ray-termination threshold.

use glam::{DVec3, Vec3};

use crate::camera::Ray;
use crate::sample::{Filter, Nearest, Sampler, Trilinear, VoxelGrid};
use crate::volume::Volume;
use crate::with_voxels;

use super::raycast::RaySpace;
use super::RenderError;

/// Bisection steps: the crossing is bracketed to Δs / 2²⁴ before a final linear estimate.
const BISECTION_STEPS: u32 = 24;

/// One isosurface: a value with its colour and opacity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IsoSurface {
    /// The iso value (data units).
    pub value: f32,
    /// Colour.
    pub rgb: Vec3,
    /// Opacity of the surface (1 opaque).
    pub alpha: f32,
}

impl Default for IsoSurface {
    /// Value 0, light grey (0.9), opaque: the colour and opacity `FromStr` gives when they
    /// are left out.
    fn default() -> Self {
        IsoSurface { value: 0.0, rgb: Vec3::splat(0.9), alpha: 1.0 }
    }
}

impl std::str::FromStr for IsoSurface {
    type Err = String;
    /// `VALUE[:#rrggbb[:OPACITY]]` (colour as a [`crate::composite::Background`] colour;
    /// default light grey 0.9, opaque).
    fn from_str(s: &str) -> Result<Self, String> {
        let form = || format!("iso '{s}': expected VALUE[:#rrggbb[:OPACITY]]");
        let mut parts = s.split(':');
        let value: f32 = parts.next().and_then(|v| v.trim().parse().ok()).ok_or_else(form)?;
        let rgb = match parts.next() {
            None => IsoSurface::default().rgb,
            Some(c) => match c.parse::<crate::composite::Background>()? {
                crate::composite::Background::Color(rgb) => rgb,
                crate::composite::Background::Transparent => {
                    return Err(format!("iso '{s}': the colour cannot be transparent"))
                }
            },
        };
        let alpha = match parts.next() {
            None => IsoSurface::default().alpha,
            Some(a) => a.trim().parse().map_err(|_| format!("iso '{s}': bad opacity '{a}'"))?,
        };
        if parts.next().is_some() {
            return Err(form());
        }
        Ok(IsoSurface { value, rgb, alpha })
    }
}

impl std::fmt::Display for IsoSurface {
    /// `VALUE:COLOUR:OPACITY`, which `FromStr` reads back to the same surface.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let color = crate::composite::color_text(self.rgb);
        write!(f, "{}:{color}:{}", self.value, self.alpha)
    }
}

impl serde::Serialize for IsoSurface {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for IsoSurface {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = <String as serde::Deserialize>::deserialize(d)?;
        text.parse().map_err(<D::Error as serde::de::Error>::custom)
    }
}

impl IsoSurface {
    /// Checks value, colour and opacity.
    pub fn validate(&self) -> Result<(), RenderError> {
        let unit = |c: f32| (0.0..=1.0).contains(&c);
        if self.value.is_finite() && self.rgb.to_array().into_iter().all(unit) && unit(self.alpha) {
            Ok(())
        } else {
            Err(RenderError::BadIsosurface(*self))
        }
    }
}

/// Where `f − iso` changes sign between `a` (value `fa`) and `b` (value `fb`): bisection,
/// then the linear root of the last bracket. Returns the fraction along a → b.
#[inline]
pub(crate) fn refine<S: Sampler>(sampler: &S, a: Vec3, b: Vec3, fa: f32, fb: f32, iso: f32) -> f32 {
    let (mut lo, mut hi) = (0.0f32, 1.0f32);
    let (mut flo, mut fhi) = (fa - iso, fb - iso);
    if flo == 0.0 {
        return 0.0;
    }
    for _ in 0..BISECTION_STEPS {
        let mid = 0.5 * (lo + hi);
        let fm = sampler.value(a + (b - a) * mid) - iso;
        if fm == 0.0 {
            return mid;
        }
        if (fm < 0.0) == (flo < 0.0) {
            lo = mid;
            flo = fm;
        } else {
            hi = mid;
            fhi = fm;
        }
    }
    let denom = flo - fhi;
    if denom != 0.0 {
        lo + (hi - lo) * (flo / denom)
    } else {
        0.5 * (lo + hi)
    }
}

/// True when the field crosses `iso` between consecutive values `fa` and `fb` (a sample that
/// lands exactly on it counts once, where the field arrives at it).
#[inline(always)]
pub(crate) fn crosses(fa: f32, fb: f32, iso: f32) -> bool {
    (fa < iso && fb >= iso) || (fa > iso && fb <= iso)
}

/// The first point (world) where `ray` meets the isosurface `iso` of `volume`, sampling every
/// `step` voxels with `filter` — the search the renderer's iso mode makes.
pub fn first_hit(volume: &Volume, ray: &Ray, iso: f32, step: f64, filter: Filter) -> Option<DVec3> {
    let geometry = volume.geometry();
    let space = RaySpace::new(geometry, step * geometry.min_spacing(), &Default::default());
    let segment = space.clip(ray)?;
    let search = |s: &dyn Fn(Vec3) -> f32| -> Option<Vec3> {
        let mut prev = s(segment.start);
        for i in 1..segment.count {
            let p = segment.start + segment.step * i as f32;
            let v = s(p);
            if crosses(prev, v, iso) {
                return Some(p - segment.step);
            }
            prev = v;
        }
        None
    };
    with_voxels!(volume.data(), data => {
        let grid = VoxelGrid::new(data, geometry);
        let hit = |sampler: &dyn SamplerRef| {
            let a = search(&|p| sampler.at(p))?;
            let b = a + segment.step;
            let t = sampler.refine(a, b, iso);
            Some(a + (b - a) * t)
        };
        let p = match filter {
            Filter::Nearest => hit(&Nearest(grid)),
            Filter::Trilinear => hit(&Trilinear(grid)),
        }?;
        Some(geometry.world_from_voxel(p.as_dvec3()))
    })
}

/// Object-safe access for [`first_hit`] (not used in the inner loop).
trait SamplerRef {
    fn at(&self, p: Vec3) -> f32;
    fn refine(&self, a: Vec3, b: Vec3, iso: f32) -> f32;
}

impl<S: Sampler> SamplerRef for S {
    fn at(&self, p: Vec3) -> f32 {
        self.value(p)
    }
    fn refine(&self, a: Vec3, b: Vec3, iso: f32) -> f32 {
        refine(self, a, b, self.value(a), self.value(b), iso)
    }
}
