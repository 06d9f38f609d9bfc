//! Two-dimensional transfer functions over (value, gradient magnitude) (Kniss, Kindlmann and
//! Hansen, "Multidimensional Transfer Functions for Interactive Volume Rendering", 2002), built
//! from widgets, and their baked table.
//!
//! The gradient magnitude is the one the shader uses: central differences in world units
//! (data units per world unit). Widgets:
//! - `rectangle`: constant colour and opacity over `value: [lo, hi]` × `gradient: [lo, hi]`.
//! - `triangle`: Levoy's iso-contour ("Display of Surfaces from Volume Data", 1988): opacity
//!   `α·(1 − |f − v₀| / (r·|∇f|))` where `|f − v₀| ≤ r·|∇f|`, so a surface of thickness about
//!   2r (world units) around the iso-value v₀ independent of how steep the field is; `α` at
//!   `f = v₀` where `|∇f| = 0`. Optional `gradient: [lo, hi]` limits it.
//! - `profile`: a 1D transfer function (`color`, `opacity` point lists as in the 1D format),
//!   optionally limited to `gradient: [lo, hi]`. A single profile over all gradients renders
//!   exactly like the same 1D transfer function.
//!
//! Where widgets overlap, opacities add (clamped to 1) and colours mix weighted by opacity.
//! The file is JSON; see docs/transfer-function-2d.md.

use glam::Vec4;
use serde::Deserialize;

use super::lut::{corrected_opacity, TransferLut};
use super::{ColorPoint, OpacityPoint, TfError, TransferFunction};
use crate::volume::VoxelType;

/// Rows of the baked table along gradient magnitude.
pub const GRADIENT_ROWS: usize = 128;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileFormat {
    widgets: Vec<WidgetFormat>,
    #[serde(default)]
    unit_distance: Option<f64>,
    #[serde(default)]
    gradient_max: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
enum WidgetFormat {
    Rectangle { value: [f64; 2], gradient: Option<[f64; 2]>, color: [f32; 3], opacity: f32 },
    Triangle { value: f64, radius: f64, gradient: Option<[f64; 2]>, color: [f32; 3], opacity: f32 },
    Profile { color: Vec<[f64; 4]>, opacity: Vec<[f64; 2]>, gradient: Option<[f64; 2]> },
}

/// One widget of a 2D transfer function.
#[derive(Debug, Clone, PartialEq)]
pub enum Widget {
    /// Constant colour and opacity over a value range × gradient range.
    Rectangle {
        /// Value range.
        value: [f64; 2],
        /// Gradient-magnitude range.
        gradient: [f64; 2],
        /// Colour.
        rgb: [f32; 3],
        /// Opacity.
        alpha: f32,
    },
    /// Levoy's iso-contour triangle.
    Triangle {
        /// Iso-value v₀.
        value: f64,
        /// Half thickness r in world units.
        radius: f64,
        /// Gradient-magnitude range.
        gradient: [f64; 2],
        /// Colour.
        rgb: [f32; 3],
        /// Peak opacity.
        alpha: f32,
    },
    /// A 1D transfer function over a gradient range.
    Profile {
        /// The 1D function.
        tf: TransferFunction,
        /// Gradient-magnitude range.
        gradient: [f64; 2],
    },
}

const ALL_GRADIENTS: [f64; 2] = [0.0, f64::INFINITY];

fn in_range(g: f64, r: [f64; 2]) -> bool {
    g >= r[0] && g <= r[1]
}

impl Widget {
    /// Colour and opacity at (value, gradient magnitude).
    pub fn at(&self, value: f64, gradient: f64) -> ([f32; 3], f32) {
        match self {
            Widget::Rectangle { value: v, gradient: g, rgb, alpha } => {
                let inside = value >= v[0] && value <= v[1] && in_range(gradient, *g);
                (*rgb, if inside { *alpha } else { 0.0 })
            }
            Widget::Triangle { value: v0, radius, gradient: g, rgb, alpha } => {
                if !in_range(gradient, *g) {
                    return (*rgb, 0.0);
                }
                let d = (value - v0).abs();
                let reach = radius * gradient;
                let a = if reach > 0.0 {
                    (*alpha as f64 * (1.0 - d / reach)).max(0.0) as f32
                } else if d == 0.0 {
                    *alpha
                } else {
                    0.0
                };
                (*rgb, a)
            }
            Widget::Profile { tf, gradient: g } => {
                let a = if in_range(gradient, *g) { tf.opacity_at(value) } else { 0.0 };
                (tf.color_at(value), a)
            }
        }
    }

    /// The largest finite gradient magnitude the widget names.
    fn gradient_extent(&self) -> Option<f64> {
        let g = match self {
            Widget::Rectangle { gradient, .. }
            | Widget::Triangle { gradient, .. }
            | Widget::Profile { gradient, .. } => gradient,
        };
        g[1].is_finite().then_some(g[1])
    }
}

/// A 2D transfer function: widgets over (value, gradient magnitude).
#[derive(Debug, Clone, PartialEq)]
pub struct TransferFunction2d {
    widgets: Vec<Widget>,
    unit_distance: Option<f64>,
    gradient_max: Option<f64>,
}

fn check_gradient(g: Option<[f64; 2]>, which: usize) -> Result<[f64; 2], TfError> {
    let g = g.unwrap_or(ALL_GRADIENTS);
    if g[0].is_nan() || g[1].is_nan() || g[0] < 0.0 || g[0] > g[1] {
        return Err(TfError::Invalid2d(format!(
            "widget {which}: gradient range {g:?} must be 0 ≤ lo ≤ hi"
        )));
    }
    Ok(g)
}

fn check_paint(rgb: [f32; 3], alpha: f32, which: usize) -> Result<(), TfError> {
    if !rgb.iter().all(|c| (0.0..=1.0).contains(c)) || !(0.0..=1.0).contains(&alpha) {
        return Err(TfError::Invalid2d(format!(
            "widget {which}: colour and opacity must be in [0, 1]"
        )));
    }
    Ok(())
}

impl TransferFunction2d {
    /// A 2D TF from widgets (at least one).
    pub fn new(widgets: Vec<Widget>) -> Result<Self, TfError> {
        if widgets.is_empty() {
            return Err(TfError::Invalid2d("at least one widget is needed".into()));
        }
        Ok(TransferFunction2d { widgets, unit_distance: None, gradient_max: None })
    }

    /// Reads the JSON format (module docs).
    pub fn from_json_str(s: &str) -> Result<Self, TfError> {
        let file: FileFormat = serde_json::from_str(s).map_err(|e| {
            TfError::Invalid2d(format!("JSON line {}, column {}: {e}", e.line(), e.column()))
        })?;
        let mut widgets = Vec::with_capacity(file.widgets.len());
        for (i, w) in file.widgets.into_iter().enumerate() {
            widgets.push(match w {
                WidgetFormat::Rectangle { value, gradient, color, opacity } => {
                    check_paint(color, opacity, i)?;
                    if value[0].is_nan() || value[1].is_nan() || value[0] > value[1] {
                        return Err(TfError::Invalid2d(format!(
                            "widget {i}: value range {value:?} is inverted"
                        )));
                    }
                    Widget::Rectangle {
                        value,
                        gradient: check_gradient(gradient, i)?,
                        rgb: color,
                        alpha: opacity,
                    }
                }
                WidgetFormat::Triangle { value, radius, gradient, color, opacity } => {
                    check_paint(color, opacity, i)?;
                    if !(radius.is_finite() && radius > 0.0 && value.is_finite()) {
                        return Err(TfError::Invalid2d(format!(
                            "widget {i}: radius {radius} must be positive"
                        )));
                    }
                    Widget::Triangle {
                        value,
                        radius,
                        gradient: check_gradient(gradient, i)?,
                        rgb: color,
                        alpha: opacity,
                    }
                }
                WidgetFormat::Profile { color, opacity, gradient } => {
                    let color = color
                        .iter()
                        .map(|c| ColorPoint {
                            value: c[0],
                            rgb: [c[1] as f32, c[2] as f32, c[3] as f32],
                        })
                        .collect();
                    let opacity = opacity
                        .iter()
                        .map(|o| OpacityPoint { value: o[0], alpha: o[1] as f32 })
                        .collect();
                    let tf = TransferFunction::new(color, opacity)
                        .map_err(|e| TfError::Invalid2d(format!("widget {i}: {e}")))?;
                    Widget::Profile { tf, gradient: check_gradient(gradient, i)? }
                }
            });
        }
        let mut tf = TransferFunction2d::new(widgets)?;
        if let Some(d) = file.unit_distance {
            if !(d.is_finite() && d > 0.0) {
                return Err(TfError::Invalid2d(format!("unit_distance {d} must be positive")));
            }
            tf.unit_distance = Some(d);
        }
        if let Some(g) = file.gradient_max {
            if !(g.is_finite() && g > 0.0) {
                return Err(TfError::Invalid2d(format!("gradient_max {g} must be positive")));
            }
            tf.gradient_max = Some(g);
        }
        Ok(tf)
    }

    /// The widgets.
    pub fn widgets(&self) -> &[Widget] {
        &self.widgets
    }
    /// Opacity unit distance; `None` is one voxel of the smallest spacing.
    pub fn unit_distance(&self) -> Option<f64> {
        self.unit_distance
    }

    /// Colour and opacity at (value, gradient magnitude): opacities add (clamped), colours mix
    /// by opacity; a single visible widget gives its own colour exactly.
    pub fn at(&self, value: f64, gradient: f64) -> ([f32; 3], f32) {
        let mut visible =
            self.widgets.iter().map(|w| w.at(value, gradient)).filter(|(_, a)| *a > 0.0);
        let Some(first) = visible.next() else {
            // Keep the first widget's colour where nothing is visible, so that colours do not
            // darken towards invisible table entries (and a lone profile matches its 1D TF).
            return (self.widgets[0].at(value, gradient).0, 0.0);
        };
        let rest: Vec<_> = visible.collect();
        if rest.is_empty() {
            return first;
        }
        let (mut sum, mut alpha) = ([0.0f32; 3], 0.0f32);
        for (rgb, a) in std::iter::once(first).chain(rest) {
            for c in 0..3 {
                sum[c] += a * rgb[c];
            }
            alpha += a;
        }
        (sum.map(|s| s / alpha), alpha.min(1.0))
    }

    /// The gradient magnitude the table spans: `gradient_max` if given, else the largest
    /// finite widget bound, else `fallback` (the volume's largest gradient magnitude).
    pub fn gradient_span(&self, fallback: f64) -> f64 {
        let widest = self.widgets.iter().filter_map(Widget::gradient_extent).fold(0.0, f64::max);
        let span = self.gradient_max.unwrap_or(if widest > 0.0 { widest } else { fallback });
        if span > 0.0 {
            span
        } else {
            1.0
        }
    }
}

/// A 2D TF baked over (value, gradient magnitude) with step-corrected opacity. Rows span
/// gradient magnitudes `[0, span]` at equal steps, plus one row for magnitudes above the span
/// (where only widgets without an upper gradient bound remain). The value axis uses the same
/// entries as [`TransferLut::for_range`], so a profile widget matches the 1D table exactly.
#[derive(Debug, Clone)]
pub struct TransferLut2d {
    rows: Vec<TransferLut>,
    span: f32,
    g_scale: f32,
}

impl TransferLut2d {
    /// Bakes `tf` over values `[min, max]` and gradient magnitudes `[0, gradient_span]`.
    pub fn bake(
        tf: &TransferFunction2d,
        min: f64,
        max: f64,
        voxel_type: VoxelType,
        gradient_span: f64,
        opacity_exponent: f64,
    ) -> TransferLut2d {
        let row = |g: f64| {
            TransferLut::from_fn(min, max, voxel_type, |v| {
                let (rgb, a) = tf.at(v, g);
                Vec4::new(rgb[0], rgb[1], rgb[2], corrected_opacity(a, opacity_exponent))
            })
        };
        let mut rows: Vec<TransferLut> = (0..GRADIENT_ROWS)
            .map(|r| row(gradient_span * r as f64 / (GRADIENT_ROWS - 1) as f64))
            .collect();
        rows.push(row(f64::INFINITY));
        TransferLut2d {
            rows,
            span: gradient_span as f32,
            g_scale: ((GRADIENT_ROWS - 1) as f64 / gradient_span) as f32,
        }
    }

    /// True when some value in `[lo, hi]` is visible at some gradient magnitude (see
    /// [`TransferLut::any_visible`]).
    pub fn any_visible(&self, lo: f32, hi: f32, margin: usize) -> bool {
        self.rows.iter().any(|r| r.any_visible(lo, hi, margin))
    }

    /// The largest opacity a value in `[lo, hi]` can have at any gradient magnitude.
    pub fn max_opacity(&self, lo: f32, hi: f32) -> f32 {
        self.rows.iter().map(|r| r.max_opacity(lo, hi)).fold(0.0, f32::max)
    }

    /// Colour and corrected opacity at (value, gradient magnitude).
    #[inline(always)]
    pub fn lookup(&self, value: f32, gradient: f32) -> Vec4 {
        if gradient > self.span {
            return self.rows[GRADIENT_ROWS].lookup(value);
        }
        let y = (gradient * self.g_scale).max(0.0).min((GRADIENT_ROWS - 1) as f32);
        let r = (y as usize).min(GRADIENT_ROWS - 2);
        let f = y - r as f32;
        let a = self.rows[r].lookup(value);
        let b = self.rows[r + 1].lookup(value);
        a + (b - a) * f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_widgets_and_rejects_bad_ones() {
        let tf = TransferFunction2d::from_json_str(
            r#"{"widgets": [
                {"type": "rectangle", "value": [10, 20], "gradient": [0, 5], "color": [1, 0, 0], "opacity": 0.5},
                {"type": "triangle", "value": 100, "radius": 1.5, "color": [1, 1, 1], "opacity": 0.8},
                {"type": "profile", "color": [[0, 0, 0, 1]], "opacity": [[0, 0], [255, 0.1]]}
            ]}"#,
        )
        .unwrap();
        assert_eq!(tf.widgets().len(), 3);
        assert_eq!(tf.widgets()[0].at(15.0, 2.0), ([1.0, 0.0, 0.0], 0.5));
        assert_eq!(tf.widgets()[0].at(15.0, 6.0).1, 0.0);
        // Triangle: at |∇f| = 10 the half-width is 15.
        assert!((tf.widgets()[1].at(107.5, 10.0).1 - 0.4).abs() < 1e-6);
        assert_eq!(tf.widgets()[1].at(116.0, 10.0).1, 0.0);
        for bad in [
            r#"{"widgets": []}"#,
            r#"{"widgets": [{"type": "circle"}]}"#,
            r#"{"widgets": [{"type": "rectangle", "value": [20, 10], "color": [1,0,0], "opacity": 0.5}]}"#,
            r#"{"widgets": [{"type": "triangle", "value": 1, "radius": 0, "color": [1,0,0], "opacity": 0.5}]}"#,
            r#"{"widgets": [{"type": "rectangle", "value": [0, 1], "color": [2,0,0], "opacity": 0.5}]}"#,
            r#"{"widgets": [], "extra": 1}"#,
            "not json",
        ] {
            assert!(TransferFunction2d::from_json_str(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn overlapping_widgets_add_opacity_and_mix_colour() {
        let w = |rgb: [f32; 3], alpha| Widget::Rectangle {
            value: [0.0, 1.0],
            gradient: ALL_GRADIENTS,
            rgb,
            alpha,
        };
        let tf = TransferFunction2d::new(vec![w([1.0, 0.0, 0.0], 0.25), w([0.0, 0.0, 1.0], 0.75)])
            .unwrap();
        let (rgb, a) = tf.at(0.5, 0.0);
        assert_eq!(a, 1.0);
        assert!((rgb[0] - 0.25).abs() < 1e-6 && (rgb[2] - 0.75).abs() < 1e-6);
    }
}
