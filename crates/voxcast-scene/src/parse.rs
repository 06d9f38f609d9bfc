//! The value forms of scene fields that are not a library type: image sizes, coordinate
//! lists, on/off. The same parsers serve the scene file's strings and the command line.

use serde::{Deserialize, Serialize};

/// An image size, written `WxH`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct Size(pub usize, pub usize);

impl TryFrom<String> for Size {
    type Error = String;
    fn try_from(s: String) -> Result<Self, String> {
        s.parse()
    }
}

impl From<Size> for String {
    fn from(s: Size) -> String {
        s.to_string()
    }
}

impl std::fmt::Display for Size {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}x{}", self.0, self.1)
    }
}

impl std::str::FromStr for Size {
    type Err = String;
    /// `WxH` (or `WXH`), whole numbers.
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("size '{s}' must be WxH");
        let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
        let side = |v: &str| v.trim().parse::<usize>().map_err(|_| bad());
        Ok(Size(side(w)?, side(h)?))
    }
}

/// The level of a multiscale input to render: `auto` or a level number (0 the finest).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "serde_json::Value", into = "serde_json::Value")]
pub enum LevelChoice {
    /// The coarsest level whose voxel projects to at most about one pixel.
    Auto,
    /// This level.
    Index(usize),
}

impl TryFrom<serde_json::Value> for LevelChoice {
    type Error = String;
    fn try_from(v: serde_json::Value) -> Result<Self, String> {
        match &v {
            serde_json::Value::String(s) => s.parse(),
            serde_json::Value::Number(n) => n
                .as_u64()
                .map(|n| LevelChoice::Index(n as usize))
                .ok_or_else(|| format!("level {n} must be auto or a whole number")),
            _ => Err(format!("level {v} must be auto or a whole number")),
        }
    }
}

impl From<LevelChoice> for serde_json::Value {
    fn from(l: LevelChoice) -> serde_json::Value {
        match l {
            LevelChoice::Auto => "auto".into(),
            LevelChoice::Index(n) => n.into(),
        }
    }
}

impl std::str::FromStr for LevelChoice {
    type Err = String;
    /// `auto` or a whole number.
    fn from_str(s: &str) -> Result<Self, String> {
        if s.trim().eq_ignore_ascii_case("auto") {
            return Ok(LevelChoice::Auto);
        }
        s.trim()
            .parse()
            .map(LevelChoice::Index)
            .map_err(|_| format!("level '{s}' must be auto or a whole number (0 the finest)"))
    }
}

/// `N` values of `T` separated by any of `separators`; `what` words the error.
fn list<T: std::str::FromStr, const N: usize>(
    s: &str,
    separators: &[char],
    what: &str,
) -> Result<[T; N], String> {
    let bad = || format!("'{s}' must be {what}");
    let values: Vec<T> = s
        .split(separators)
        .map(|x| x.trim().parse().map_err(|_| bad()))
        .collect::<Result<_, _>>()?;
    values.try_into().map_err(|_| bad())
}

/// A level: `auto` or a whole number.
pub fn level(s: &str) -> Result<LevelChoice, String> {
    s.parse()
}

/// `X,Y,Z` (or `XxYxZ`), whole numbers.
pub fn usize3(s: &str) -> Result<[usize; 3], String> {
    list(s, &[',', 'x'], "three whole numbers X,Y,Z")
}

/// `a,b,c`.
pub fn f64x3(s: &str) -> Result<[f64; 3], String> {
    list(s, &[','], "three numbers a,b,c")
}

/// `a,b`.
pub fn f64x2(s: &str) -> Result<[f64; 2], String> {
    list(s, &[','], "two numbers a,b")
}

/// Six numbers.
pub fn f64x6(s: &str) -> Result<[f64; 6], String> {
    list(s, &[','], "six numbers")
}

/// `on|true|yes|1` or `off|false|no|0`.
pub fn on_off(s: &str) -> Result<bool, String> {
    match s {
        "on" | "true" | "yes" | "1" => Ok(true),
        "off" | "false" | "no" | "0" => Ok(false),
        _ => Err(format!("'{s}' must be on or off")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_parse_and_bad_ones_say_what_they_must_be() {
        assert_eq!("640x480".parse(), Ok(Size(640, 480)));
        assert_eq!(Size(3, 4).to_string(), "3x4");
        assert!("12".parse::<Size>().unwrap_err().contains("WxH"));
        assert_eq!(usize3("1, 2,3"), Ok([1, 2, 3]));
        assert_eq!(usize3("64x64x32"), Ok([64, 64, 32]));
        assert!(usize3("1,2").unwrap_err().contains("three whole numbers"));
        assert_eq!(f64x2("-0.5,1"), Ok([-0.5, 1.0]));
        assert!(f64x6("1,2,3").is_err());
        assert_eq!((on_off("on"), on_off("0")), (Ok(true), Ok(false)));
        assert!(on_off("maybe").is_err());
    }
}

/// What `view` names: an axis of the voxel grid (`x`, `-z`, …: orthographic, one pixel per
/// voxel) or a side of the patient (`anterior`, …: an orbit in the patient space).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum ViewName {
    /// Along a voxel axis.
    Axis(voxcast::camera::AxisView),
    /// From a side of the patient.
    Side(voxcast_io::PatientSide),
}

impl TryFrom<String> for ViewName {
    type Error = String;
    fn try_from(s: String) -> Result<Self, String> {
        s.parse()
    }
}

impl From<ViewName> for String {
    fn from(v: ViewName) -> String {
        v.to_string()
    }
}

impl std::fmt::Display for ViewName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ViewName::Axis(a) => write!(f, "{a}"),
            ViewName::Side(s) => f.write_str(s.name()),
        }
    }
}

impl std::str::FromStr for ViewName {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if let Some(side) = voxcast_io::PatientSide::from_name(s) {
            return Ok(ViewName::Side(side));
        }
        s.parse().map(ViewName::Axis).map_err(|_| {
            let axes = voxcast::camera::AxisView::NAMES.join(", ");
            let sides = voxcast_io::PatientSide::NAMES.join(", ");
            format!("unknown view '{s}' (expected an axis, {axes}, or a side, {sides})")
        })
    }
}

/// The patient space a volume's world coordinates are in, written `ras`, `las` or `lps`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct Space(pub voxcast_io::AnatomicalSpace);

impl TryFrom<String> for Space {
    type Error = String;
    fn try_from(s: String) -> Result<Self, String> {
        s.parse()
    }
}

impl From<Space> for String {
    fn from(s: Space) -> String {
        s.to_string()
    }
}

impl std::fmt::Display for Space {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0.name().to_ascii_lowercase())
    }
}

impl std::str::FromStr for Space {
    type Err = String;
    /// `ras`, `las` or `lps` (any case), or NRRD's long names.
    fn from_str(s: &str) -> Result<Self, String> {
        voxcast_io::AnatomicalSpace::from_nrrd(s)
            .map(Space)
            .ok_or_else(|| format!("unknown space '{s}' (expected ras, las or lps)"))
    }
}
