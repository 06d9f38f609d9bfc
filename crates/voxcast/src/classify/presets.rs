//! Named transfer functions (docs/transfer-function.md lists each with its source).
//!
//! A preset is written in one [`Space`]: CT presets in Hounsfield units (they assume data
//! already rescaled to HU), the others normalized over the volume's value range. No preset
//! sets a unit distance (opacity is per voxel of the smallest spacing) or a gradient opacity.
//!
//! - `grey`: black at the minimum to white at the maximum; opacity 0 up to 10 % of the range,
//!   rising linearly to 0.05 at the maximum. Per voxel of path length, so a ray through 100
//!   voxels at the maximum accumulates 1 − 0.95¹⁰⁰ ≈ 0.994: enough to show a phantom's
//!   structure rather than an opaque block.
//! - `ct-bone`: 3D Slicer's `CT-Bone` (Modules/Loadable/VolumeRendering/Resources/presets.xml),
//!   in HU.
//! - `ct-skin`: 3D Slicer's soft-tissue preset `CT-Muscle` (same file), in HU: opacity rises
//!   from −155 HU, so the air–skin boundary is the first surface a ray meets. (Slicer ships
//!   no preset called CT-Skin.)
//! - `mri`: 3D Slicer's `MR-Default` (same file), its values 0…1024 taken as fractions of
//!   1024 of the range.
//! - `hot`: matplotlib's `hot` (`_hot_data` in lib/matplotlib/_cm.py, exact: it is piecewise
//!   linear), black–red–yellow–white, with `grey`'s opacity.
//! - `viridis`: matplotlib's `viridis` (`_viridis_data` in lib/matplotlib/_cm_listed.py),
//!   52 of its 256 entries (every 5th, 0…255) at their own positions i/255 — within 0.0025
//!   of the full table — with `grey`'s opacity.

use super::error::TfError;
use super::transfer::{ColorPoint, OpacityPoint, Space, TransferFunction, ValueMap};
use crate::volume::ValueRange;

/// The names [`preset`] knows.
pub const PRESET_NAMES: &[&str] = &["grey", "ct-bone", "ct-skin", "mri", "hot", "viridis"];

/// The suffix that places a data-unit preset over the data range: `ct-skin:relative`.
pub const RELATIVE_SUFFIX: &str = ":relative";

/// The preset `name` for a volume whose values span `range` (used by normalized presets,
/// and by a data-unit preset written `NAME:relative`). An unknown name or suffix is an error
/// that lists the accepted forms.
///
/// `NAME:relative` maps a data-unit preset's control points linearly from its own span (its
/// first to its last control point, −3024…3071 HU for the CT presets) onto `range.min…max`
/// (widened to [min, min + 1] when min = max): `v ↦ min + (v − first)/(last − first)·(max −
/// min)`. A normalized preset is already relative; the suffix leaves it unchanged.
pub fn preset(name: &str, range: &ValueRange) -> Result<TransferFunction, TfError> {
    let (name, relative) = split_suffix(name)?;
    let def = lookup(name)?;
    if relative && def.space == Space::Data {
        def.build_relative(range)
    } else {
        def.build(range)
    }
}

/// Why a data-unit preset cannot fit `range`, or `None` when it may (a normalized preset, one
/// written `NAME:relative`, or data that may be in its units). The rule, for a preset in
/// Hounsfield units: the data cannot be HU when no value is below 0 (a CT in HU that
/// holds any air reaches about −1000 HU; 0…255 images, 0…1 phantoms and unrescaled unsigned
/// CT all have min ≥ 0), or when the range misses the preset's visible span altogether (max
/// at or below the value where its opacity starts to rise, or min at or above its last
/// control point). Unknown names are `None` here; [`preset`] reports them.
pub fn unit_mismatch(name: &str, range: &ValueRange) -> Option<&'static str> {
    let (name, relative) = split_suffix(name).ok()?;
    let def = lookup(name).ok()?;
    if relative || def.space != Space::Data {
        return None;
    }
    let rise = def.opacity.windows(2).find(|w| w[1].1 > 0.0).map_or(f64::MAX, |w| w[0].0);
    let last = def.opacity.last().map_or(f64::MAX, |p| p.0);
    if range.max <= rise || range.min >= last {
        Some("it misses the preset's visible values altogether")
    } else if range.min >= 0.0 {
        Some("no value is below 0, where CT air lies at about −1000 HU")
    } else {
        None
    }
}

/// `NAME` and whether it ends in [`RELATIVE_SUFFIX`]; another suffix is an error.
fn split_suffix(name: &str) -> Result<(&str, bool), TfError> {
    match name.split_once(':') {
        None => Ok((name, false)),
        Some((base, "relative")) => Ok((base, true)),
        Some((_, suffix)) => {
            Err(TfError::UnknownPresetSuffix { name: name.to_string(), suffix: suffix.to_string() })
        }
    }
}

/// The definition called `name`.
fn lookup(name: &str) -> Result<Def, TfError> {
    Ok(match name {
        "grey" => GREY,
        "ct-bone" => CT_BONE,
        "ct-skin" => CT_SKIN,
        "mri" => MRI,
        "hot" => HOT,
        "viridis" => VIRIDIS,
        _ => {
            return Err(TfError::UnknownPreset {
                name: name.to_string(),
                known: PRESET_NAMES.join(", "),
            })
        }
    })
}

/// A preset's control points, as its source writes them.
struct Def {
    space: Space,
    /// Divide the written values by this to get the values in `space` (1 for most).
    scale: f64,
    color: &'static [(f64, [f32; 3])],
    opacity: &'static [(f64, f32)],
}

impl Def {
    fn build(&self, range: &ValueRange) -> Result<TransferFunction, TfError> {
        let map = ValueMap::new(self.space, range)?;
        let value = |v: f64| map.value(v / self.scale);
        let color =
            self.color.iter().map(|&(v, rgb)| ColorPoint { value: value(v), rgb }).collect();
        let opacity =
            self.opacity.iter().map(|&(v, alpha)| OpacityPoint { value: value(v), alpha });
        TransferFunction::new(color, opacity.collect())
    }

    /// The points mapped from the preset's own span (first to last control point, colour
    /// and opacity together) onto `range` (see [`preset`]).
    fn build_relative(&self, range: &ValueRange) -> Result<TransferFunction, TfError> {
        let map = ValueMap::new(Space::Normalized, range)?;
        let written = self.color.iter().map(|p| p.0).chain(self.opacity.iter().map(|p| p.0));
        let (first, last) =
            written.fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
        let value = |v: f64| map.value((v - first) / (last - first));
        let color =
            self.color.iter().map(|&(v, rgb)| ColorPoint { value: value(v), rgb }).collect();
        let opacity =
            self.opacity.iter().map(|&(v, alpha)| OpacityPoint { value: value(v), alpha });
        TransferFunction::new(color, opacity.collect())
    }
}

/// Opacity of the normalized presets: 0 up to 10 % of the range, then up to 0.05.
const RAMP: &[(f64, f32)] = &[(0.0, 0.0), (0.1, 0.0), (1.0, 0.05)];

const GREY: Def = Def {
    space: Space::Normalized,
    scale: 1.0,
    color: &[(0.0, [0.0, 0.0, 0.0]), (1.0, [1.0, 1.0, 1.0])],
    opacity: RAMP,
};

// 3D Slicer, presets.xml, VolumeProperty "CT-Bone": colorTransfer and scalarOpacity.
const CT_BONE: Def = Def {
    space: Space::Data,
    scale: 1.0,
    color: &[
        (-3024.0, [0.0, 0.0, 0.0]),
        (-16.4458, [0.729412, 0.254902, 0.301961]),
        (641.385, [0.905882, 0.815686, 0.552941]),
        (3071.0, [1.0, 1.0, 1.0]),
    ],
    opacity: &[(-3024.0, 0.0), (-16.4458, 0.0), (641.385, 0.715686), (3071.0, 0.705882)],
};

// 3D Slicer, presets.xml, VolumeProperty "CT-Muscle".
const CT_SKIN: Def = Def {
    space: Space::Data,
    scale: 1.0,
    color: &[
        (-3024.0, [0.0, 0.0, 0.0]),
        (-155.407, [0.54902, 0.25098, 0.14902]),
        (217.641, [0.882353, 0.603922, 0.290196]),
        (419.736, [1.0, 0.937033, 0.954531]),
        (3071.0, [0.827451, 0.658824, 1.0]),
    ],
    opacity: &[
        (-3024.0, 0.0),
        (-155.407, 0.0),
        (217.641, 0.676471),
        (419.736, 0.833333),
        (3071.0, 0.803922),
    ],
};

// 3D Slicer, presets.xml, VolumeProperty "MR-Default" (values over 0…1024).
const MRI: Def = Def {
    space: Space::Normalized,
    scale: 1024.0,
    color: &[
        (0.0, [0.0, 0.0, 0.0]),
        (20.0, [0.168627, 0.0, 0.0]),
        (40.0, [0.403922, 0.145098, 0.0784314]),
        (120.0, [0.780392, 0.607843, 0.380392]),
        (220.0, [0.847059, 0.835294, 0.788235]),
        (1024.0, [1.0, 1.0, 1.0]),
    ],
    opacity: &[(0.0, 0.0), (20.0, 0.0), (40.0, 0.15), (120.0, 0.3), (220.0, 0.375), (1024.0, 0.5)],
};

// matplotlib _cm.py `_hot_data`: red 0.0416 → 1 over [0, 0.365079], green 0 → 1 over
// [0.365079, 0.746032], blue 0 → 1 over [0.746032, 1].
const HOT: Def = Def {
    space: Space::Normalized,
    scale: 1.0,
    color: &[
        (0.0, [0.0416, 0.0, 0.0]),
        (0.365079, [1.0, 0.0, 0.0]),
        (0.746032, [1.0, 1.0, 0.0]),
        (1.0, [1.0, 1.0, 1.0]),
    ],
    opacity: RAMP,
};

// matplotlib _cm_listed.py `_viridis_data`, entries 0, 5, 10, …, 255 at i/255.
const VIRIDIS: Def = Def {
    space: Space::Normalized,
    scale: 255.0,
    color: &[
        (0.0, [0.267004, 0.004874, 0.329415]),
        (5.0, [0.273809, 0.031497, 0.358853]),
        (10.0, [0.278791, 0.062145, 0.386592]),
        (15.0, [0.281924, 0.089666, 0.412415]),
        (20.0, [0.283197, 0.115680, 0.436115]),
        (25.0, [0.282623, 0.140926, 0.457517]),
        (30.0, [0.280255, 0.165693, 0.476498]),
        (35.0, [0.276194, 0.190074, 0.493001]),
        (40.0, [0.270595, 0.214069, 0.507052]),
        (45.0, [0.263663, 0.237631, 0.518762]),
        (50.0, [0.255645, 0.260703, 0.528312]),
        (55.0, [0.246811, 0.283237, 0.535941]),
        (60.0, [0.237441, 0.305202, 0.541921]),
        (65.0, [0.227802, 0.326594, 0.546532]),
        (70.0, [0.218130, 0.347432, 0.550038]),
        (75.0, [0.208623, 0.367752, 0.552675]),
        (80.0, [0.199430, 0.387607, 0.554642]),
        (85.0, [0.190631, 0.407061, 0.556089]),
        (90.0, [0.182256, 0.426184, 0.557120]),
        (95.0, [0.174274, 0.445044, 0.557792]),
        (100.0, [0.166617, 0.463708, 0.558119]),
        (105.0, [0.159194, 0.482237, 0.558073]),
        (110.0, [0.151918, 0.500685, 0.557587]),
        (115.0, [0.144759, 0.519093, 0.556572]),
        (120.0, [0.137770, 0.537492, 0.554906]),
        (125.0, [0.131172, 0.555899, 0.552459]),
        (130.0, [0.125394, 0.574318, 0.549086]),
        (135.0, [0.121148, 0.592739, 0.544641]),
        (140.0, [0.119423, 0.611141, 0.538982]),
        (145.0, [0.121380, 0.629492, 0.531973]),
        (150.0, [0.128087, 0.647749, 0.523491]),
        (155.0, [0.140210, 0.665859, 0.513427]),
        (160.0, [0.157851, 0.683765, 0.501686]),
        (165.0, [0.180653, 0.701402, 0.488189]),
        (170.0, [0.208030, 0.718701, 0.472873]),
        (175.0, [0.239374, 0.735588, 0.455688]),
        (180.0, [0.274149, 0.751988, 0.436601]),
        (185.0, [0.311925, 0.767822, 0.415586]),
        (190.0, [0.352360, 0.783011, 0.392636]),
        (195.0, [0.395174, 0.797475, 0.367757]),
        (200.0, [0.440137, 0.811138, 0.340967]),
        (205.0, [0.487026, 0.823929, 0.312321]),
        (210.0, [0.535621, 0.835785, 0.281908]),
        (215.0, [0.585678, 0.846661, 0.249897]),
        (220.0, [0.636902, 0.856542, 0.216620]),
        (225.0, [0.688944, 0.865448, 0.182725]),
        (230.0, [0.741388, 0.873449, 0.149561]),
        (235.0, [0.793760, 0.880678, 0.120005]),
        (240.0, [0.845561, 0.887322, 0.099702]),
        (245.0, [0.896320, 0.893616, 0.096335]),
        (250.0, [0.945636, 0.899815, 0.112838]),
        (255.0, [0.993248, 0.906157, 0.143936]),
    ],
    opacity: &[(0.0, 0.0), (25.5, 0.0), (255.0, 0.05)],
};

#[cfg(test)]
mod tests {
    use super::*;

    const U8: ValueRange = ValueRange { min: 0.0, max: 255.0, mean: 80.0 };
    const CT: ValueRange = ValueRange { min: -1024.0, max: 3071.0, mean: -400.0 };

    #[test]
    fn every_name_builds_for_u8_ct_and_flat_ranges() {
        let flat = ValueRange { min: 3.0, max: 3.0, mean: 3.0 };
        for name in PRESET_NAMES {
            for range in [U8, CT, flat] {
                let tf = preset(name, &range).unwrap_or_else(|e| panic!("{name}: {e}"));
                let (lo, hi) = tf.value_span();
                assert!(lo < hi, "{name} over {range:?}");
                // Nothing fully opaque at the bottom of the range: the background shows.
                assert_eq!(tf.opacity_at(lo), 0.0, "{name}");
            }
        }
    }

    #[test]
    fn normalized_presets_follow_the_range() {
        let tf = preset("grey", &U8).unwrap();
        assert_eq!(tf.color_at(0.0), [0.0; 3]);
        assert_eq!(tf.color_at(255.0), [1.0; 3]);
        assert_eq!(tf.color_at(127.5), [0.5; 3]);
        assert_eq!(tf.opacity_at(25.5), 0.0);
        assert_eq!(tf.opacity_at(255.0), 0.05);
        let ct = preset("grey", &CT).unwrap();
        assert_eq!(ct.color_at(-1024.0), [0.0; 3]);
        assert_eq!(ct.color_at(3071.0), [1.0; 3]);
        let flat = preset("viridis", &ValueRange { min: 9.0, max: 9.0, mean: 9.0 }).unwrap();
        assert_eq!(flat.value_span(), (9.0, 10.0));
        assert_eq!(flat.color_at(10.0), [0.993248, 0.906157, 0.143936]);
        let mri = preset("mri", &ValueRange { min: 0.0, max: 2048.0, mean: 0.0 }).unwrap();
        assert_eq!(mri.opacity_at(80.0), 0.15); // Slicer's 40 of 1024
    }

    #[test]
    fn ct_presets_are_in_hounsfield_units_whatever_the_range() {
        for range in [U8, CT] {
            let bone = preset("ct-bone", &range).unwrap();
            assert_eq!(bone.opacity_at(-16.4458), 0.0);
            assert_eq!(bone.opacity_at(641.385), 0.715686);
            assert_eq!(bone.color_at(3071.0), [1.0; 3]);
            let skin = preset("ct-skin", &range).unwrap();
            assert_eq!(skin.opacity_at(-155.407), 0.0);
            assert!(skin.opacity_at(40.0) > 0.3); // soft tissue shows
            assert!(bone.opacity_at(40.0) < 0.07); // and is faint under ct-bone
        }
    }

    #[test]
    fn hot_and_viridis_are_matplotlibs() {
        let hot = preset("hot", &U8).unwrap();
        assert_eq!(hot.color_at(0.0), [0.0416, 0.0, 0.0]);
        assert_eq!(hot.color_at(255.0), [1.0; 3]);
        let yellow = hot.color_at(0.746032 * 255.0);
        assert!((yellow[0] - 1.0).abs() < 1e-6 && (yellow[1] - 1.0).abs() < 1e-5);
        let v = preset("viridis", &U8).unwrap();
        assert_eq!(v.color_points().len(), 52);
        assert_eq!(v.color_at(0.0), [0.267004, 0.004874, 0.329415]);
        assert_eq!(v.color_at(120.0), [0.137770, 0.537492, 0.554906]);
        // Between stops, close to the full table (entries 2, 128 and 253).
        for (i, want) in [
            (2.0, [0.269944, 0.014625, 0.341379]),
            (128.0, [0.127568, 0.566949, 0.550556]),
            (253.0, [0.974417, 0.903590, 0.130215]),
        ] {
            let got = v.color_at(i);
            assert!((0..3).all(|k| (got[k] - want[k]).abs() < 0.0025), "{i}: {got:?}");
        }
    }

    #[test]
    fn relative_ct_presets_span_the_data_range() {
        let unit = ValueRange { min: 0.0, max: 1.0, mean: 0.5 };
        for range in [U8, CT, unit] {
            let skin = preset("ct-skin:relative", &range).unwrap();
            assert_eq!(skin.value_span(), (range.min, range.max));
            // −155.407 HU sits at (−155.407 + 3024)/6095 of the way up.
            let rise = range.min + (-155.407 + 3024.0) / 6095.0 * (range.max - range.min);
            assert!(skin.opacity_at(rise - 1e-9 * range.max.abs().max(1.0)) == 0.0);
            assert!(skin.opacity_at(range.max) > 0.8);
        }
        // On the data range the presets were written for, relative is the identity.
        let hu = ValueRange { min: -3024.0, max: 3071.0, mean: 0.0 };
        for name in ["ct-bone", "ct-skin"] {
            let a = preset(name, &hu).unwrap();
            let b = preset(&format!("{name}:relative"), &hu).unwrap();
            assert_eq!(a.color_points().len(), b.color_points().len(), "{name}");
            for (p, q) in a.color_points().iter().zip(b.color_points()) {
                assert!((p.value - q.value).abs() < 1e-9, "{name}: {p:?} vs {q:?}");
                assert_eq!(p.rgb, q.rgb, "{name}");
            }
        }
        // Normalized presets are already relative.
        assert_eq!(preset("mri:relative", &U8).unwrap(), preset("mri", &U8).unwrap());
    }

    #[test]
    fn a_hu_preset_on_data_that_cannot_be_hu_is_named() {
        let unit = ValueRange { min: 0.0, max: 1.0, mean: 0.5 };
        assert!(unit_mismatch("ct-skin", &unit).is_some());
        assert!(unit_mismatch("ct-bone", &U8).is_some());
        assert!(
            unit_mismatch("ct-skin", &ValueRange { min: 0.0, max: 4095.0, mean: 1.0 }).is_some()
        );
        // Entirely below where the opacity rises, or above the last point.
        let below = ValueRange { min: -2000.0, max: -500.0, mean: -1000.0 };
        assert!(unit_mismatch("ct-skin", &below).is_some());
        let above = ValueRange { min: -10.0, max: 9000.0, mean: 0.0 };
        assert!(unit_mismatch("ct-skin", &above).is_none());
        let beyond = ValueRange { min: 4000.0, max: 9000.0, mean: 5000.0 };
        assert!(unit_mismatch("ct-bone", &beyond).is_some());
        // A CT in HU, a relative preset, a normalized preset, an unknown name: nothing.
        assert_eq!(unit_mismatch("ct-skin", &CT), None);
        assert_eq!(unit_mismatch("ct-skin:relative", &unit), None);
        assert_eq!(unit_mismatch("mri", &unit), None);
        assert_eq!(unit_mismatch("bone", &unit), None);
    }

    #[test]
    fn an_unknown_suffix_names_the_accepted_form() {
        let e = preset("ct-skin:absolute", &U8).unwrap_err().to_string();
        assert_eq!(
            e,
            "preset \"ct-skin:absolute\": unknown suffix \":absolute\"; the accepted form is \
             NAME or NAME:relative"
        );
        let e = preset("skin:relative", &U8).unwrap_err().to_string();
        assert!(e.starts_with("unknown preset \"skin\""), "{e}");
    }

    #[test]
    fn unknown_name_lists_the_known_ones() {
        let e = preset("bone", &U8).unwrap_err().to_string();
        assert_eq!(
            e,
            "unknown preset \"bone\"; known presets: grey, ct-bone, ct-skin, mri, hot, viridis"
        );
    }
}
