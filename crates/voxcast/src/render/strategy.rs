//! The strategy of a frame: which family of algorithms turns the volume into an image, and
//! for ray casting, how a ray visits the volume and which accelerations it uses.

use crate::choice::choice;

/// The order of the loops that make a frame. All reuse the same sampling, classification,
/// shading and compositing, and agree with ray casting within stated tolerances. Ray
/// casting carries its own options; the others have none.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strategy {
    /// Image order: one ray per pixel.
    RayCast(RayCasting),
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

impl Default for Strategy {
    /// Ray casting with its default options.
    fn default() -> Self {
        Strategy::RayCast(RayCasting::default())
    }
}

/// The options of ray casting: how a ray visits the volume, and the accelerations (which
/// never change an image, except the adaptive step, which takes fewer samples).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RayCasting {
    /// How a ray visits the volume.
    pub traversal: Traversal,
    /// Leap over macrocells the transfer function makes invisible.
    pub empty_space_skipping: bool,
    /// DVR: in macrocells whose largest step-corrected opacity is low, take every second or
    /// fourth sample, its opacity corrected for the longer step.
    pub adaptive_step: bool,
    /// Trace eight rays at a time in SIMD lanes where the configuration and the CPU allow
    /// (post-classified DVR, front to back, uniform steps, trilinear, u8 or u16 voxels;
    /// AVX2). The pixels are bitwise those of the one-ray-at-a-time path.
    pub ray_packets: bool,
    /// Render brick by brick and composite the partial images (the same image, up to
    /// rounding; [`super::bricks`]); `None` renders the whole volume at once.
    pub bricks: Option<super::bricks::Bricking>,
    /// Where shaded DVR takes its normals: computed at every sample, or precomputed once per
    /// volume ([`Gradients`]).
    pub gradients: Gradients,
    /// The most memory (bytes) [`Gradients::Auto`] may give the precomputed normals.
    pub gradient_budget: u64,
}

impl Default for RayCasting {
    fn default() -> Self {
        RayCasting {
            traversal: Traversal::Uniform,
            empty_space_skipping: true,
            adaptive_step: false,
            ray_packets: true,
            bricks: None,
            gradients: Gradients::OnTheFly,
            gradient_budget: DEFAULT_GRADIENT_BUDGET,
        }
    }
}

/// The default memory budget of [`Gradients::Auto`]: 1 GiB, the normals of 512 Mi voxels
/// (2 bytes each).
pub const DEFAULT_GRADIENT_BUDGET: u64 = 1 << 30;

/// Where shaded DVR takes the normal of a sample (docs/conventions.md, "Precomputed
/// gradients").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Gradients {
    /// Central differences trilinearly interpolated at every visible sample (the
    /// reference).
    #[default]
    OnTheFly,
    /// Each voxel's central-difference direction quantised to 16 bits, built once per volume
    /// and kept with it; a sample is shaded with its nearest voxel's normal, as VTK's
    /// fixed-point ray caster does.
    Precomputed,
    /// Precomputed for orthographic views of volumes held whole whose normals fit the
    /// budget; on the fly otherwise.
    Auto,
}

choice!(Gradients, "gradients", [
    Gradients::OnTheFly => "on-the-fly",
    Gradients::Precomputed => "precomputed",
    Gradients::Auto => "auto",
]);

/// A strategy without its options: what a request names and the capability table lists.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum StrategyKind {
    /// [`Strategy::RayCast`].
    #[default]
    RayCast,
    /// [`Strategy::Splat`].
    Splat,
    /// [`Strategy::Slice2d`].
    Slice2d,
    /// [`Strategy::Slice3d`].
    Slice3d,
    /// [`Strategy::ShearWarp`].
    ShearWarp,
    /// [`Strategy::Fourier`].
    Fourier,
}

choice!(StrategyKind, "strategy", [
    StrategyKind::RayCast => "raycast" | "ray-cast" | "raycasting",
    StrategyKind::Splat => "splat" | "splatting",
    StrategyKind::Slice2d => "slice2d",
    StrategyKind::Slice3d => "slice3d",
    StrategyKind::ShearWarp => "shear-warp" | "shearwarp",
    StrategyKind::Fourier => "fourier",
]);

impl StrategyKind {
    /// The strategy with its default options.
    pub fn with_defaults(self) -> Strategy {
        match self {
            StrategyKind::RayCast => Strategy::default(),
            StrategyKind::Splat => Strategy::Splat,
            StrategyKind::Slice2d => Strategy::Slice2d,
            StrategyKind::Slice3d => Strategy::Slice3d,
            StrategyKind::ShearWarp => Strategy::ShearWarp,
            StrategyKind::Fourier => Strategy::Fourier,
        }
    }

    /// What the algorithm is called in prose (messages).
    pub fn description(self) -> &'static str {
        match self {
            StrategyKind::RayCast => "ray casting",
            StrategyKind::Splat => "splatting",
            StrategyKind::Slice2d => "2D texture slicing",
            StrategyKind::Slice3d => "3D texture slicing",
            StrategyKind::ShearWarp => "shear-warp",
            StrategyKind::Fourier => "Fourier volume rendering",
        }
    }
}

impl Strategy {
    /// The strategy without its options.
    pub fn kind(self) -> StrategyKind {
        match self {
            Strategy::RayCast(_) => StrategyKind::RayCast,
            Strategy::Splat => StrategyKind::Splat,
            Strategy::Slice2d => StrategyKind::Slice2d,
            Strategy::Slice3d => StrategyKind::Slice3d,
            Strategy::ShearWarp => StrategyKind::ShearWarp,
            Strategy::Fourier => StrategyKind::Fourier,
        }
    }

    /// The strategy's name (as [`StrategyKind`] writes it).
    pub fn name(self) -> &'static str {
        self.kind().name()
    }

    /// Ray casting's options; `None` for the other strategies.
    pub fn ray_casting(self) -> Option<RayCasting> {
        match self {
            Strategy::RayCast(options) => Some(options),
            _ => None,
        }
    }
}

impl std::fmt::Display for Strategy {
    /// The name; ray casting's options are not part of it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Strategy {
    type Err = String;
    /// A strategy's name, with its default options.
    fn from_str(s: &str) -> Result<Self, String> {
        s.parse::<StrategyKind>().map(StrategyKind::with_defaults)
    }
}

/// Neighbourhood of the voxels a digital ray steps through.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Connectivity {
    /// Face neighbours only: a step changes one coordinate.
    Six,
    /// Face and edge neighbours: a step changes at most two coordinates.
    Eighteen,
    /// Face, edge and corner neighbours: one voxel per slice (Bresenham in 3D).
    #[default]
    TwentySix,
}

choice!(Connectivity, "connectivity", [
    Connectivity::Six => "6",
    Connectivity::Eighteen => "18",
    Connectivity::TwentySix => "26",
]);

/// How a ray cast visits the volume.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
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

choice!(Traversal, "traversal", [
    Traversal::Uniform => "uniform",
    Traversal::Dda => "dda",
    Traversal::Template(Connectivity::TwentySix) => "template-26" | "template",
    Traversal::Template(Connectivity::Eighteen) => "template-18",
    Traversal::Template(Connectivity::Six) => "template-6",
]);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for &s in StrategyKind::ALL {
            assert_eq!(s.name().parse::<StrategyKind>(), Ok(s));
            assert_eq!(s.with_defaults().kind(), s);
            assert_eq!(s.with_defaults().to_string().parse::<Strategy>(), Ok(s.with_defaults()));
        }
        for &t in Traversal::ALL {
            assert_eq!(t.to_string().parse::<Traversal>(), Ok(t));
        }
        assert_eq!(
            "template".parse::<Traversal>(),
            Ok(Traversal::Template(Connectivity::TwentySix))
        );
        assert!("warp".parse::<StrategyKind>().unwrap_err().contains("shear-warp"));
        assert!("bresenham".parse::<Traversal>().unwrap_err().contains("template-18"));
        assert_eq!(serde_json::to_string(&StrategyKind::ShearWarp).unwrap(), "\"shear-warp\"");
        assert_eq!(
            serde_json::to_string(&Traversal::Template(Connectivity::Six)).unwrap(),
            "\"template-6\""
        );
    }
}
