//! Built-in phantoms: synthetic volumes whose values are known in closed form.
//!
//! | name             | value                              | domain        | range             |
//! |------------------|------------------------------------|---------------|-------------------|
//! | `shepp-logan`    | [`shepp_logan()`], a 3D head       | [−1, 1]³      | [0, 1]            |
//! | `marschner-lobb` | [`marschner_lobb()`]               | [−1, 1]³      | [0, 1]            |
//! | `hydrogen`       | [`hydrogen_3dz2()`], 3d_z² density | [−20, 20]³ a₀ | [0, 1]            |
//! | `sphere`         | distance from the centre, voxels   | voxel indices | [0, (n − 1)/2·√3] |
//! | `ramp`           | i/(n − 1) along x                  | voxel indices | [0, 1]            |
//!
//! (a₀ is the Bohr radius.) Every phantom is an n × n × n volume with unit spacing, origin
//! zero and identity direction.
//!
//! **Domain.** For the phantoms defined on a cube [−h, h]³, voxel index i along an axis maps to
//! the coordinate x = −h + 2h·i/(n − 1) ([`domain_coordinate`]), so the first and last voxel
//! centres sit on the faces of the cube and, for odd n, the middle voxel sits on 0.
//!
//! **Voxel types.** `f32` stores the natural value. The integer types map the phantom's
//! natural range [lo, hi] ([`Phantom::natural_range`]) linearly onto the type's full
//! non-negative range, rounding to nearest (halves away from zero):
//! q = round((v − lo)/(hi − lo) · M), with M = 255 for `u8`, 65535 for `u16` and 32767 for
//! `i16` (i16 keeps no negative values). So a `u8` Marschner–Lobb voxel holds round(255·ρ).
//!
//! **Specs.** [`PhantomSpec::parse`] reads `NAME[:N[:TYPE]]` (what follows `phantom:` on the
//! command line), e.g. `marschner-lobb:256:u8`; N defaults to [`DEFAULT_SIZE`] and TYPE to
//! [`DEFAULT_TYPE`].
//!
//! Generation runs in parallel over z slices (rayon); one thread or many give identical
//! volumes, since every voxel is computed on its own.

mod hydrogen;
mod marschner_lobb;
mod ramp;
mod shepp_logan;
mod sphere;

pub use hydrogen::{hydrogen_3dz2, HYDROGEN_HALF_WIDTH};
pub use marschner_lobb::{marschner_lobb, ML_ALPHA, ML_FREQUENCY};
pub use shepp_logan::{shepp_logan, Ellipsoid, SHEPP_LOGAN_ELLIPSOIDS};
pub use sphere::{sphere_center, sphere_max_distance};

use std::fmt;
use std::str::FromStr;

use rayon::prelude::*;
use thiserror::Error;

use crate::volume::{Geometry, Volume, VolumeError, Voxel, VoxelData, VoxelType};

/// Voxels per axis when a spec gives no size.
pub const DEFAULT_SIZE: usize = 128;
/// The smallest size: two voxels per axis, so that the domain mapping is defined.
pub const MIN_SIZE: usize = 2;
/// The largest size (1024³ voxels, 4 GiB of `f32`).
pub const MAX_SIZE: usize = 1024;
/// The voxel type when a spec gives none: the natural values, unquantised.
pub const DEFAULT_TYPE: VoxelType = VoxelType::F32;

/// What can be wrong with a phantom request. Every variant is the caller's mistake.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PhantomError {
    /// The name is not one of the built-in phantoms.
    #[error("unknown phantom '{name}' (known: {known})")]
    UnknownPhantom {
        /// The name given.
        name: String,
        /// The known names, comma-separated.
        known: String,
    },
    /// The size is not a whole number.
    #[error("phantom size '{value}' is not a whole number")]
    BadSize {
        /// The text given.
        value: String,
    },
    /// The size is outside [`MIN_SIZE`]..=[`MAX_SIZE`].
    #[error("phantom size {n} is out of range (must be {min}..={max})")]
    SizeOutOfRange {
        /// The size given.
        n: usize,
        /// The smallest size allowed.
        min: usize,
        /// The largest size allowed.
        max: usize,
    },
    /// The voxel type is not one of u8, u16, i16, f32.
    #[error("unknown voxel type '{name}' for a phantom (expected u8, u16, i16 or f32)")]
    BadType {
        /// The text given.
        name: String,
    },
    /// The spec has more than three `:`-separated parts.
    #[error("phantom spec '{spec}' has too many parts (expected NAME[:N[:TYPE]])")]
    BadSpec {
        /// The spec given.
        spec: String,
    },
    /// The volume could not be built (not expected within [`MAX_SIZE`]).
    #[error(transparent)]
    Volume(#[from] VolumeError),
}

/// A built-in phantom.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Phantom {
    /// The 3D Shepp–Logan head phantom (Kak & Slaney's ellipsoids, high-contrast densities).
    SheppLogan,
    /// The Marschner–Lobb test signal for reconstruction filters.
    MarschnerLobb,
    /// The probability density of the hydrogen 3d_z² orbital.
    Hydrogen,
    /// The distance from the grid centre, in voxels.
    Sphere,
    /// A linear ramp from 0 to 1 along x.
    Ramp,
}

impl Phantom {
    /// Every phantom, in the order of the module's table.
    pub const ALL: [Phantom; 5] = [
        Phantom::SheppLogan,
        Phantom::MarschnerLobb,
        Phantom::Hydrogen,
        Phantom::Sphere,
        Phantom::Ramp,
    ];

    /// The name used in specs and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Phantom::SheppLogan => "shepp-logan",
            Phantom::MarschnerLobb => "marschner-lobb",
            Phantom::Hydrogen => "hydrogen",
            Phantom::Sphere => "sphere",
            Phantom::Ramp => "ramp",
        }
    }

    /// The smallest and largest natural value at size `n`: the range that integer voxel types
    /// map onto their full range.
    pub fn natural_range(self, n: usize) -> [f64; 2] {
        match self {
            Phantom::SheppLogan => shepp_logan::RANGE,
            Phantom::MarschnerLobb | Phantom::Hydrogen | Phantom::Ramp => [0.0, 1.0],
            Phantom::Sphere => [0.0, sphere_max_distance(n)],
        }
    }

    /// The phantom as an n³ volume of `ty` (unit spacing, origin zero). `n` must be in
    /// [`MIN_SIZE`]..=[`MAX_SIZE`].
    pub fn generate(self, n: usize, ty: VoxelType) -> Result<Volume, PhantomError> {
        self.generate_region(n, ty, &[0..n, 0..n, 0..n])
    }

    /// The voxels `region` (half-open per axis, inside n³) of the n³ phantom, placed where
    /// they lie (origin at the region's first voxel): the same values as those voxels of
    /// [`Phantom::generate`], computed without the rest (a process of a distributed render
    /// evaluates its own box).
    pub fn generate_region(
        self,
        n: usize,
        ty: VoxelType,
        region: &Region,
    ) -> Result<Volume, PhantomError> {
        check_size(n)?;
        let size: [usize; 3] = std::array::from_fn(|a| region[a].len());
        if (0..3).any(|a| region[a].end > n || region[a].is_empty()) {
            return Err(PhantomError::Volume(VolumeError::ZeroDims(size)));
        }
        let origin = region.clone().map(|r| r.start as f64);
        let geometry = Geometry::new(size)?.with_origin(origin)?;
        let range = self.natural_range(n);
        let data = match self {
            Phantom::SheppLogan => shepp_logan::sample(n, ty, range, region),
            Phantom::MarschnerLobb => marschner_lobb::sample(n, ty, range, region),
            Phantom::Hydrogen => hydrogen::sample(n, ty, range, region),
            Phantom::Sphere => sphere::sample(n, ty, range, region),
            Phantom::Ramp => ramp::sample(n, ty, range, region),
        };
        Ok(Volume::new(geometry, data)?)
    }

    fn known_names() -> String {
        Phantom::ALL.map(Phantom::name).join(", ")
    }
}

impl fmt::Display for Phantom {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Phantom {
    type Err = PhantomError;
    /// Accepts the names case-insensitively, with `-`, `_` or spaces anywhere or nowhere
    /// (`shepp-logan`, `SheppLogan`, `shepp_logan`), and `ml` for Marschner–Lobb.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let key: String = s
            .chars()
            .filter(|c| !matches!(c, '-' | '_' | ' '))
            .map(|c| c.to_ascii_lowercase())
            .collect();
        match key.as_str() {
            "shepplogan" => Ok(Phantom::SheppLogan),
            "marschnerlobb" | "ml" => Ok(Phantom::MarschnerLobb),
            "hydrogen" => Ok(Phantom::Hydrogen),
            "sphere" => Ok(Phantom::Sphere),
            "ramp" => Ok(Phantom::Ramp),
            _ => Err(PhantomError::UnknownPhantom {
                name: s.to_string(),
                known: Phantom::known_names(),
            }),
        }
    }
}

/// A phantom request: which phantom, how many voxels per axis, which voxel type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct PhantomSpec {
    /// Which phantom.
    pub phantom: Phantom,
    /// Voxels per axis.
    pub n: usize,
    /// The storage type.
    pub voxel_type: VoxelType,
}

impl PhantomSpec {
    /// Parses `NAME[:N[:TYPE]]`, e.g. `marschner-lobb:256:u8`. A leading `phantom:` is
    /// ignored. N defaults to [`DEFAULT_SIZE`] and TYPE to [`DEFAULT_TYPE`]; N must be in
    /// [`MIN_SIZE`]..=[`MAX_SIZE`].
    pub fn parse(s: &str) -> Result<PhantomSpec, PhantomError> {
        let body = s.strip_prefix("phantom:").unwrap_or(s);
        let parts: Vec<&str> = body.split(':').map(str::trim).collect();
        if parts.len() > 3 {
            return Err(PhantomError::BadSpec { spec: s.to_string() });
        }
        let phantom: Phantom = parts[0].parse()?;
        let n = match parts.get(1) {
            None => DEFAULT_SIZE,
            Some(text) => {
                text.parse().map_err(|_| PhantomError::BadSize { value: text.to_string() })?
            }
        };
        check_size(n)?;
        let voxel_type = match parts.get(2) {
            None => DEFAULT_TYPE,
            Some(text) => {
                text.parse().map_err(|_| PhantomError::BadType { name: text.to_string() })?
            }
        };
        Ok(PhantomSpec { phantom, n, voxel_type })
    }

    /// The volume this spec asks for.
    pub fn generate(&self) -> Result<Volume, PhantomError> {
        self.phantom.generate(self.n, self.voxel_type)
    }
}

impl fmt::Display for PhantomSpec {
    /// Writes `NAME:N:TYPE`, which [`PhantomSpec::parse`] reads back.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.phantom, self.n, self.voxel_type)
    }
}

impl FromStr for PhantomSpec {
    type Err = PhantomError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        PhantomSpec::parse(s)
    }
}

/// The coordinate of voxel index `i` of `n` on the domain [−h, h]: −h + 2h·i/(n − 1). The
/// first and last voxels give −h and h exactly, and for odd n the middle one gives 0.
pub fn domain_coordinate(i: usize, n: usize, half_width: f64) -> f64 {
    debug_assert!(n >= 2);
    // i/(n − 1) first: it is exactly 0, 1/2 or 1 at the ends and the middle.
    -half_width + 2.0 * half_width * (i as f64 / (n - 1) as f64)
}

fn check_size(n: usize) -> Result<(), PhantomError> {
    if (MIN_SIZE..=MAX_SIZE).contains(&n) {
        Ok(())
    } else {
        Err(PhantomError::SizeOutOfRange { n, min: MIN_SIZE, max: MAX_SIZE })
    }
}

/// The coordinates of the n voxel centres along one axis on [−h, h].
fn axis(n: usize, half_width: f64) -> Vec<f64> {
    (0..n).map(|i| domain_coordinate(i, n, half_width)).collect()
}

/// A box of voxels per axis (half-open).
pub type Region = [std::ops::Range<usize>; 3];

/// Samples `value(i, j, k)` (a natural value) on the voxels `region` of the n³ grid as
/// `ty`: natural values for `f32`, the natural `range` mapped onto the type's full range for
/// the integer types.
fn sample(
    n: usize,
    ty: VoxelType,
    range: [f64; 2],
    region: &Region,
    value: impl Fn(usize, usize, usize) -> f64 + Sync,
) -> VoxelData {
    sample_rows(n, ty, range, region, |j, k, row| {
        for (i, v) in row.iter_mut().enumerate() {
            *v = value(i, j, k);
        }
    })
}

/// Like [`sample`], for phantoms that are cheaper a row at a time: `row(j, k, values)` must
/// write the natural values of voxels (0..n, j, k) into all of `values` (which holds the
/// previous row's values on entry).
fn sample_rows(
    n: usize,
    ty: VoxelType,
    range: [f64; 2],
    region: &Region,
    row: impl Fn(usize, usize, &mut [f64]) + Sync,
) -> VoxelData {
    let r = region;
    match ty {
        VoxelType::F32 => VoxelData::F32(fill(n, r, &row, |v| v as f32).into()),
        VoxelType::U8 => VoxelData::U8(fill(n, r, &row, quantiser(range, u8::MAX.into())).into()),
        VoxelType::U16 => {
            VoxelData::U16(fill(n, r, &row, quantiser(range, u16::MAX.into())).into())
        }
        VoxelType::I16 => {
            VoxelData::I16(fill(n, r, &row, quantiser(range, i16::MAX.into())).into())
        }
    }
}

/// q = round((v − lo)/(hi − lo) · max), clamped to [0, max], as a `T`.
fn quantiser<T: Voxel>([lo, hi]: [f64; 2], max: f64) -> impl Fn(f64) -> T + Sync {
    let scale = if hi > lo { max / (hi - lo) } else { 0.0 };
    // q is a whole number of at most 65535, exact in f32, so from_f32 only changes its type.
    move |v| T::from_f32(((v - lo) * scale).round().clamp(0.0, max) as f32)
}

/// Fills the voxels `region` of an n³ array (x fastest) row by row with `convert` of the
/// natural values that `row` writes (whole rows of n), one z slice per rayon task.
fn fill<T: Voxel>(
    n: usize,
    region: &Region,
    row: &(impl Fn(usize, usize, &mut [f64]) + Sync),
    convert: impl Fn(f64) -> T + Sync,
) -> Vec<T> {
    let [xs, ys, zs] = region.clone();
    let slice = xs.len() * ys.len();
    let mut out = vec![T::default(); slice * zs.len()];
    out.par_chunks_mut(slice).zip(zs).for_each(|(slice, k)| {
        let mut values = vec![0.0; n];
        for (voxels, j) in slice.chunks_exact_mut(xs.len()).zip(ys.clone()) {
            row(j, k, &mut values);
            for (voxel, &v) in voxels.iter_mut().zip(&values[xs.clone()]) {
                *voxel = convert(v);
            }
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const TYPES: [VoxelType; 4] = [VoxelType::U8, VoxelType::U16, VoxelType::I16, VoxelType::F32];

    /// A region of a phantom holds exactly those voxels of the whole one, placed there.
    #[test]
    fn a_region_is_the_same_voxels_of_the_whole_phantom() {
        for phantom in Phantom::ALL {
            for ty in [VoxelType::U8, VoxelType::F32] {
                let whole = phantom.generate(17, ty).unwrap();
                let region = [3..11, 0..17, 9..10];
                let part = phantom.generate_region(17, ty, &region).unwrap();
                assert_eq!(part, whole.region(&region).unwrap(), "{phantom} {ty}");
            }
        }
        let err = Phantom::Ramp.generate_region(8, VoxelType::U8, &[0..9, 0..8, 0..8]);
        assert!(err.is_err());
    }

    #[test]
    fn every_phantom_generates_every_type() {
        for phantom in Phantom::ALL {
            for ty in TYPES {
                let v = phantom.generate(16, ty).unwrap();
                assert_eq!(v.dims(), [16, 16, 16], "{phantom} {ty}");
                assert_eq!(v.voxel_type(), ty, "{phantom} {ty}");
                assert_eq!(v.geometry().spacing(), [1.0; 3]);
                assert_eq!(v.geometry().origin(), [0.0; 3]);
                let r = v.value_range();
                assert!(r.max > r.min, "{phantom} {ty} is constant");
                if ty != VoxelType::F32 {
                    let max = match ty {
                        VoxelType::U8 => 255.0,
                        VoxelType::U16 => 65535.0,
                        _ => 32767.0,
                    };
                    assert!(r.min >= 0.0 && r.max <= max, "{phantom} {ty}: {r:?}");
                }
            }
        }
    }

    #[test]
    fn f32_values_lie_in_the_natural_range() {
        for phantom in Phantom::ALL {
            let n = 33;
            let [lo, hi] = phantom.natural_range(n);
            let r = phantom.generate(n, VoxelType::F32).unwrap().value_range();
            let eps = 1e-6 * (hi - lo);
            assert!(r.min >= lo - eps && r.max <= hi + eps, "{phantom}: {r:?} not in [{lo}, {hi}]");
        }
    }

    #[test]
    fn domain_coordinate_hits_the_ends_and_the_middle() {
        assert_eq!(domain_coordinate(0, 17, 1.0), -1.0);
        assert_eq!(domain_coordinate(16, 17, 1.0), 1.0);
        assert_eq!(domain_coordinate(8, 17, 1.0), 0.0);
        assert_eq!(domain_coordinate(8, 17, 20.0), 0.0);
        assert_eq!(domain_coordinate(16, 17, 20.0), 20.0);
        assert_eq!(domain_coordinate(0, 1000, 0.3), -0.3);
        assert_eq!(domain_coordinate(999, 1000, 0.3), 0.3);
        assert_eq!(domain_coordinate(500, 1001, 0.3), 0.0);
    }

    #[test]
    fn names_round_trip_and_aliases_parse() {
        for phantom in Phantom::ALL {
            assert_eq!(phantom.name().parse::<Phantom>().unwrap(), phantom);
            assert_eq!(phantom.name().to_uppercase().parse::<Phantom>().unwrap(), phantom);
        }
        assert_eq!("ML".parse::<Phantom>().unwrap(), Phantom::MarschnerLobb);
        assert_eq!("SheppLogan".parse::<Phantom>().unwrap(), Phantom::SheppLogan);
        assert_eq!("shepp_logan".parse::<Phantom>().unwrap(), Phantom::SheppLogan);
    }

    #[test]
    fn unknown_name_lists_the_known_ones() {
        let err = "teapot".parse::<Phantom>().unwrap_err();
        assert!(matches!(&err, PhantomError::UnknownPhantom { name, .. } if name == "teapot"));
        let msg = err.to_string();
        assert!(msg.contains("'teapot'"), "{msg}");
        for phantom in Phantom::ALL {
            assert!(msg.contains(phantom.name()), "{msg}");
        }
        assert!(matches!(
            PhantomSpec::parse("teapot:64"),
            Err(PhantomError::UnknownPhantom { .. })
        ));
    }

    #[test]
    fn spec_parses_with_defaults() {
        let s = PhantomSpec::parse("marschner-lobb:256:u8").unwrap();
        assert_eq!(
            s,
            PhantomSpec { phantom: Phantom::MarschnerLobb, n: 256, voxel_type: VoxelType::U8 }
        );
        let s = PhantomSpec::parse("ramp").unwrap();
        assert_eq!((s.n, s.voxel_type), (DEFAULT_SIZE, DEFAULT_TYPE));
        let s = PhantomSpec::parse("phantom:Hydrogen:64").unwrap();
        assert_eq!((s.phantom, s.n, s.voxel_type), (Phantom::Hydrogen, 64, DEFAULT_TYPE));
        let s = PhantomSpec::parse("sphere:2:i16").unwrap();
        assert_eq!(s.to_string(), "sphere:2:i16");
        assert_eq!(s.to_string().parse::<PhantomSpec>().unwrap(), s);
    }

    #[test]
    fn spec_rejects_bad_sizes() {
        for (text, n) in
            [("ramp:0", 0), ("ramp:1", 1), ("ramp:100000", 100_000), ("ramp:1025", 1025)]
        {
            let err = PhantomSpec::parse(text).unwrap_err();
            assert_eq!(err, PhantomError::SizeOutOfRange { n, min: 2, max: MAX_SIZE }, "{text}");
            assert!(err.to_string().contains(&n.to_string()), "{err}");
        }
        for text in ["ramp:abc", "ramp:-4", "ramp:", "ramp:1e3"] {
            let err = PhantomSpec::parse(text).unwrap_err();
            assert!(matches!(err, PhantomError::BadSize { .. }), "{text}: {err:?}");
        }
        assert!(PhantomSpec::parse("ramp:1024").is_ok());
        assert!(matches!(
            Phantom::Ramp.generate(1, VoxelType::U8),
            Err(PhantomError::SizeOutOfRange { n: 1, .. })
        ));
        assert!(matches!(
            Phantom::Ramp.generate(0, VoxelType::U8),
            Err(PhantomError::SizeOutOfRange { n: 0, .. })
        ));
    }

    #[test]
    fn spec_rejects_bad_types_and_extra_parts() {
        let err = PhantomSpec::parse("ramp:16:u9").unwrap_err();
        assert_eq!(err, PhantomError::BadType { name: "u9".into() });
        assert!(err.to_string().contains("'u9'"), "{err}");
        assert!(matches!(PhantomSpec::parse("ramp:16:"), Err(PhantomError::BadType { .. })));
        assert!(matches!(PhantomSpec::parse("ramp:16:u8:x"), Err(PhantomError::BadSpec { .. })));
    }

    #[test]
    fn quantiser_rounds_to_nearest_and_clamps() {
        let q = quantiser::<u8>([0.0, 1.0], 255.0);
        assert_eq!(q(0.0), 0);
        assert_eq!(q(1.0), 255);
        assert_eq!(q(0.5), 128); // 127.5 rounds away from zero
        assert_eq!(q(0.499 / 255.0), 0);
        assert_eq!(q(1.5), 255);
        assert_eq!(q(-0.5), 0);
        let q = quantiser::<i16>([-2.0, 2.0], 32767.0);
        assert_eq!((q(-2.0), q(0.0), q(2.0)), (0, 16384, 32767));
    }

    #[test]
    fn parallel_fill_is_in_array_order() {
        let n = 5;
        let all = [0..n, 0..n, 0..n];
        let data =
            sample(n, VoxelType::F32, [0.0, 1.0], &all, |i, j, k| (i + 10 * j + 100 * k) as f64);
        let VoxelData::F32(v) = data else { panic!("f32 asked for") };
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    assert_eq!(v[i + n * (j + n * k)], (i + 10 * j + 100 * k) as f32);
                }
            }
        }
    }
}
