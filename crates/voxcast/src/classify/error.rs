//! What can be wrong with a transfer function, and the checks shared by every way of making one.

use std::fmt;
use thiserror::Error;

/// Which list of control points an error is about; shown as it is spelt in the files.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointList {
    /// The colour points (`"color"` in our JSON).
    Color,
    /// The opacity points (`"opacity"` in our JSON).
    Opacity,
    /// The gradient-opacity points (`"gradient_opacity"` in our JSON).
    GradientOpacity,
    /// ParaView's colour points (`"RGBPoints"`).
    ParaViewRgb,
    /// ParaView's opacity points (`"Points"`).
    ParaViewOpacity,
}

impl fmt::Display for PointList {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            PointList::Color => "color",
            PointList::Opacity => "opacity",
            PointList::GradientOpacity => "gradient_opacity",
            PointList::ParaViewRgb => "RGBPoints",
            PointList::ParaViewOpacity => "Points",
        })
    }
}

/// What can be wrong with a transfer function or its file. Points are numbered from 0, in the
/// order they were given (before sorting), as in the JSON array.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum TfError {
    /// A list of control points has no points.
    #[error("the {0} list has no points (at least one is needed)")]
    Empty(PointList),
    /// A number is NaN or infinite.
    #[error("{list} point {index}: {field} {value} is not finite")]
    NotFinite {
        /// The list.
        list: PointList,
        /// The point's index.
        index: usize,
        /// Which number of the point (`value`, `red`, `alpha`, …).
        field: &'static str,
        /// The number.
        value: f64,
    },
    /// A number is outside the range it must lie in.
    #[error("{list} point {index}: {field} {value} is outside {allowed}")]
    OutOfRange {
        /// The list.
        list: PointList,
        /// The point's index.
        index: usize,
        /// Which number of the point.
        field: &'static str,
        /// The number.
        value: f64,
        /// The allowed range, as text (`[0, 1]`).
        allowed: &'static str,
    },
    /// A point has the wrong count of numbers.
    #[error("{list} point {index} has {found} numbers; expected {expected}: {form}")]
    Arity {
        /// The list.
        list: PointList,
        /// The point's index.
        index: usize,
        /// Numbers given.
        found: usize,
        /// Numbers expected.
        expected: usize,
        /// The expected form (`[value, alpha]`).
        form: &'static str,
    },
    /// A flat ParaView list whose length is not a multiple of its tuple size.
    #[error("{list} has {found} numbers, which is not a multiple of {multiple} ({form})")]
    FlatLength {
        /// The list.
        list: PointList,
        /// Numbers given.
        found: usize,
        /// The tuple size.
        multiple: usize,
        /// The tuple's form.
        form: &'static str,
    },
    /// The unit distance is zero, negative or not finite.
    #[error("unit_distance {0} must be finite and positive")]
    InvalidUnitDistance(f64),
    /// A normalized transfer function was mapped onto a value range that is not finite.
    #[error("value range [{min}, {max}] must be finite with min <= max to map normalized values")]
    InvalidRange {
        /// The range's minimum.
        min: f64,
        /// The range's maximum.
        max: f64,
    },
    /// The JSON is malformed or does not have our format's shape (or a check made while
    /// reading failed); `line` and `column` are serde_json's, counted from 1.
    #[error("JSON line {line}, column {column}: {message}")]
    Json {
        /// Line of the error (1-based; 0 when unknown).
        line: usize,
        /// Column of the error (1-based; 0 when unknown).
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// A ParaView colour-map file that cannot be imported (no presets, no `RGBPoints`, …).
    #[error("ParaView preset: {0}")]
    ParaView(String),
    /// A ParaView `ColorSpace` that voxcast does not implement.
    #[error(
        "ParaView preset: ColorSpace {0:?} is not supported (supported: RGB, HSV, Lab, \
         Diverging, Step)"
    )]
    UnsupportedColorSpace(String),
    /// A 2D transfer function that is malformed or out of range.
    #[error("2D transfer function: {0}")]
    Invalid2d(String),
    /// No preset has this name.
    #[error("unknown preset {name:?}; known presets: {known}")]
    UnknownPreset {
        /// The name asked for.
        name: String,
        /// The known names, comma-separated.
        known: String,
    },
    /// A preset name with a suffix other than `:relative`.
    #[error(
        "preset {name:?}: unknown suffix \":{suffix}\"; the accepted form is NAME or NAME:relative"
    )]
    UnknownPresetSuffix {
        /// The name as given.
        name: String,
        /// The suffix after the colon.
        suffix: String,
    },
}

impl From<serde_json::Error> for TfError {
    fn from(e: serde_json::Error) -> TfError {
        let (line, column) = (e.line(), e.column());
        let mut message = e.to_string();
        // serde_json appends the position to its message; we keep it in fields instead.
        let suffix = format!(" at line {line} column {column}");
        if let Some(stripped) = message.strip_suffix(&suffix) {
            message = stripped.to_string();
        }
        TfError::Json { line, column, message }
    }
}

/// The f64 that prints like `x` does: `1.1f32` shows as 1.1, not 1.100000023841858.
pub(crate) fn shown(x: f32) -> f64 {
    x.to_string().parse().unwrap_or(f64::from(x))
}

/// Checks that `value` is finite.
pub(crate) fn check_finite(
    list: PointList,
    index: usize,
    field: &'static str,
    value: f64,
) -> Result<(), TfError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(TfError::NotFinite { list, index, field, value })
    }
}

/// Checks that `value` lies in [0, 1] (NaN and infinities do not).
pub(crate) fn check_unit(
    list: PointList,
    index: usize,
    field: &'static str,
    value: f64,
) -> Result<(), TfError> {
    check_finite(list, index, field, value)?;
    if (0.0..=1.0).contains(&value) {
        Ok(())
    } else {
        Err(TfError::OutOfRange { list, index, field, value, allowed: "[0, 1]" })
    }
}

/// Checks that `value` is finite and not negative.
pub(crate) fn check_non_negative(
    list: PointList,
    index: usize,
    field: &'static str,
    value: f64,
) -> Result<(), TfError> {
    check_finite(list, index, field, value)?;
    if value >= 0.0 {
        Ok(())
    } else {
        Err(TfError::OutOfRange { list, index, field, value, allowed: "[0, ∞)" })
    }
}

/// The names of the colour channels, for messages.
pub(crate) const RGB_FIELDS: [&str; 3] = ["red", "green", "blue"];
