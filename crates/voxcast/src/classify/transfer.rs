//! The transfer-function model: colour and opacity control points, piecewise linear between
//! them and clamped outside (docs/conventions.md, "Transfer functions").

use super::error::{check_finite, check_unit, shown, PointList, TfError, RGB_FIELDS};
use super::gradient_opacity::GradientOpacity;
use crate::volume::ValueRange;

/// A colour control point: at data value `value` the colour is `rgb` (display values in
/// [0, 1], no gamma).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColorPoint {
    /// The data value, in the data's own units.
    pub value: f64,
    /// Red, green and blue in [0, 1].
    pub rgb: [f32; 3],
}

/// An opacity control point: at data value `value` the opacity is `alpha`, the opacity of a
/// slab of thickness [`TransferFunction::unit_distance`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OpacityPoint {
    /// The data value, in the data's own units.
    pub value: f64,
    /// Opacity per unit distance, in [0, 1].
    pub alpha: f32,
}

/// Maps data values to colour and opacity, piecewise linearly in RGB between control points
/// and clamped to the end points outside them.
///
/// Where several points of a list share a value the function jumps there: below it follows
/// the first of them, above it the last, and at the value itself it takes the first. This is
/// how piecewise-constant maps (ParaView's `Step`) are written.
#[derive(Debug, Clone, PartialEq)]
pub struct TransferFunction {
    color: Vec<ColorPoint>,
    opacity: Vec<OpacityPoint>,
    unit_distance: Option<f64>,
    gradient_opacity: Option<GradientOpacity>,
}

impl TransferFunction {
    /// A transfer function from its colour and opacity points. Each list needs at least one
    /// point; values must be finite, colours and opacities in [0, 1]. The points are sorted
    /// by value (stably, so points sharing a value keep their order).
    pub fn new(
        mut color: Vec<ColorPoint>,
        mut opacity: Vec<OpacityPoint>,
    ) -> Result<TransferFunction, TfError> {
        if color.is_empty() {
            return Err(TfError::Empty(PointList::Color));
        }
        if opacity.is_empty() {
            return Err(TfError::Empty(PointList::Opacity));
        }
        for (i, p) in color.iter().enumerate() {
            check_finite(PointList::Color, i, "value", p.value)?;
            for (c, field) in p.rgb.iter().zip(RGB_FIELDS) {
                check_unit(PointList::Color, i, field, shown(*c))?;
            }
        }
        for (i, p) in opacity.iter().enumerate() {
            check_finite(PointList::Opacity, i, "value", p.value)?;
            check_unit(PointList::Opacity, i, "alpha", shown(p.alpha))?;
        }
        color.sort_by(|a, b| a.value.total_cmp(&b.value));
        opacity.sort_by(|a, b| a.value.total_cmp(&b.value));
        Ok(TransferFunction { color, opacity, unit_distance: None, gradient_opacity: None })
    }

    /// Sets the unit distance (world units) that the opacities refer to; it must be finite
    /// and positive.
    pub fn with_unit_distance(mut self, d: f64) -> Result<TransferFunction, TfError> {
        if !(d.is_finite() && d > 0.0) {
            return Err(TfError::InvalidUnitDistance(d));
        }
        self.unit_distance = Some(d);
        Ok(self)
    }

    /// The thickness (world units) of the slab whose opacity the opacity points give. `None`
    /// means one voxel of the volume's smallest spacing; the renderer resolves it.
    pub fn unit_distance(&self) -> Option<f64> {
        self.unit_distance
    }

    /// Adds Levoy's surface emphasis: opacity multiplied by a function of gradient magnitude.
    pub fn with_gradient_opacity(mut self, g: GradientOpacity) -> TransferFunction {
        self.gradient_opacity = Some(g);
        self
    }

    /// The gradient-opacity function, if there is one.
    pub fn gradient_opacity(&self) -> Option<&GradientOpacity> {
        self.gradient_opacity.as_ref()
    }

    /// The colour at `value`: linear in RGB between the points around it, the end point's
    /// colour outside them. NaN gives the first point's colour.
    pub fn color_at(&self, value: f64) -> [f32; 3] {
        let (i, j, t) = locate(&self.color, |p| p.value, value);
        let (a, b) = (self.color[i].rgb, self.color[j].rgb);
        [lerp(a[0], b[0], t), lerp(a[1], b[1], t), lerp(a[2], b[2], t)]
    }

    /// The opacity (per unit distance) at `value`, interpolated and clamped like the colour.
    pub fn opacity_at(&self, value: f64) -> f32 {
        let (i, j, t) = locate(&self.opacity, |p| p.value, value);
        lerp(self.opacity[i].alpha, self.opacity[j].alpha, t)
    }

    /// The colour points, sorted by value.
    pub fn color_points(&self) -> &[ColorPoint] {
        &self.color
    }

    /// The opacity points, sorted by value.
    pub fn opacity_points(&self) -> &[OpacityPoint] {
        &self.opacity
    }

    /// The lowest and highest control-point value over both lists.
    pub fn value_span(&self) -> (f64, f64) {
        let lo = self.color[0].value.min(self.opacity[0].value);
        let hi =
            self.color[self.color.len() - 1].value.max(self.opacity[self.opacity.len() - 1].value);
        (lo, hi)
    }

    /// Black at `min` to white at `max`, opaque everywhere: the default for the projections
    /// (mip, minip, lmip, average), so that an 8-bit image of u8 data holds the value itself.
    /// When `max <= min` the ramp runs over `[min, min + 1]`; a bound that is not finite is
    /// replaced by 0 (for `min`) or `min + 1` (for `max`).
    pub fn grey_ramp(min: f64, max: f64) -> TransferFunction {
        let (lo, hi) = widen(min, max);
        TransferFunction {
            color: vec![
                ColorPoint { value: lo, rgb: [0.0; 3] },
                ColorPoint { value: hi, rgb: [1.0; 3] },
            ],
            opacity: vec![OpacityPoint { value: lo, alpha: 1.0 }],
            unit_distance: None,
            gradient_opacity: None,
        }
    }
}

/// `[min, max]` made usable: finite, and `max > min` (or `max = min + 1`, which may equal
/// `min` for huge values; a zero-width span is still a valid, if abrupt, ramp).
pub(crate) fn widen(min: f64, max: f64) -> (f64, f64) {
    let lo = if min.is_finite() { min } else { 0.0 };
    let hi = if max.is_finite() && max > lo { max } else { lo + 1.0 };
    (lo, hi)
}

/// How the values of a file or preset are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) enum Space {
    /// In the data's own units (Hounsfield units for CT).
    #[default]
    Data,
    /// 0 to 1 over the volume's value range `[min, max]`.
    Normalized,
}

/// Maps values written in a [`Space`] to data values over a volume's range.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ValueMap {
    lo: f64,
    hi: f64,
    normalized: bool,
}

impl ValueMap {
    /// The map for `space` over `range`; a normalized map needs a finite range, and a range
    /// of zero width is widened to `[min, min + 1]`.
    pub(crate) fn new(space: Space, range: &ValueRange) -> Result<ValueMap, TfError> {
        if space == Space::Data {
            return Ok(ValueMap { lo: 0.0, hi: 1.0, normalized: false });
        }
        if !(range.min.is_finite() && range.max.is_finite() && range.min <= range.max) {
            return Err(TfError::InvalidRange { min: range.min, max: range.max });
        }
        let (lo, hi) = widen(range.min, range.max);
        Ok(ValueMap { lo, hi, normalized: true })
    }

    /// The data value of `v`: `v` itself, or `(1 − v)·min + v·max` (exact at 0 and 1).
    pub(crate) fn value(&self, v: f64) -> f64 {
        if self.normalized {
            (1.0 - v) * self.lo + v * self.hi
        } else {
            v
        }
    }

    /// The data-unit size of a difference `d` (a gradient magnitude per world unit).
    pub(crate) fn difference(&self, d: f64) -> f64 {
        if self.normalized {
            d * (self.hi - self.lo)
        } else {
            d
        }
    }
}

/// Where `x` falls among `points` (sorted by `key`): indices of the points below and above,
/// and the weight of the upper one. Outside, both indices are the end point's.
pub(crate) fn locate<P>(points: &[P], key: impl Fn(&P) -> f64, x: f64) -> (usize, usize, f64) {
    // The first point at or above x; NaN compares false everywhere, so it lands on 0.
    let i = points.partition_point(|p| key(p) < x);
    if i == 0 {
        return (0, 0, 0.0);
    }
    if i == points.len() {
        return (i - 1, i - 1, 0.0);
    }
    // key(points[i - 1]) < x <= key(points[i]), so the width is positive.
    let (x0, x1) = (key(&points[i - 1]), key(&points[i]));
    (i - 1, i, (x - x0) / (x1 - x0))
}

/// `(1 − t)·a + t·b`, exact at both ends.
#[inline]
pub(crate) fn lerp(a: f32, b: f32, t: f64) -> f32 {
    ((1.0 - t) * f64::from(a) + t * f64::from(b)) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cp(value: f64, rgb: [f32; 3]) -> ColorPoint {
        ColorPoint { value, rgb }
    }

    fn op(value: f64, alpha: f32) -> OpacityPoint {
        OpacityPoint { value, alpha }
    }

    fn two_segments() -> TransferFunction {
        TransferFunction::new(
            vec![cp(0.0, [0.0, 0.0, 0.0]), cp(10.0, [1.0, 0.5, 0.25]), cp(20.0, [0.0, 1.0, 1.0])],
            vec![op(100.0, 0.0), op(0.0, 0.5), op(50.0, 1.0)], // unsorted on purpose
        )
        .unwrap()
    }

    #[test]
    fn interpolates_exactly_at_and_between_points() {
        let tf = two_segments();
        assert_eq!(tf.color_at(0.0), [0.0, 0.0, 0.0]);
        assert_eq!(tf.color_at(10.0), [1.0, 0.5, 0.25]);
        assert_eq!(tf.color_at(20.0), [0.0, 1.0, 1.0]);
        assert_eq!(tf.color_at(5.0), [0.5, 0.25, 0.125]);
        assert_eq!(tf.color_at(15.0), [0.5, 0.75, 0.625]);
        assert_eq!(tf.color_at(12.5), [0.75, 0.625, 0.4375]);
        // Sorted: 0 → 0.5, 50 → 1, 100 → 0.
        assert_eq!(tf.opacity_points()[0], op(0.0, 0.5));
        assert_eq!(tf.opacity_at(0.0), 0.5);
        assert_eq!(tf.opacity_at(25.0), 0.75);
        assert_eq!(tf.opacity_at(50.0), 1.0);
        assert_eq!(tf.opacity_at(75.0), 0.5);
        assert_eq!(tf.opacity_at(100.0), 0.0);
        assert_eq!(tf.value_span(), (0.0, 100.0));
    }

    #[test]
    fn clamps_outside_the_points() {
        let tf = two_segments();
        assert_eq!(tf.color_at(-1e9), [0.0, 0.0, 0.0]);
        assert_eq!(tf.color_at(20.000001), [0.0, 1.0, 1.0]);
        assert_eq!(tf.color_at(f64::INFINITY), [0.0, 1.0, 1.0]);
        assert_eq!(tf.opacity_at(-5.0), 0.5);
        assert_eq!(tf.opacity_at(1e300), 0.0);
        assert_eq!(tf.color_at(f64::NAN), [0.0, 0.0, 0.0]);
    }

    #[test]
    fn a_single_point_is_constant() {
        let tf =
            TransferFunction::new(vec![cp(3.0, [0.2, 0.4, 0.6])], vec![op(-1.0, 0.25)]).unwrap();
        for v in [-100.0, 3.0, 7.0] {
            assert_eq!(tf.color_at(v), [0.2, 0.4, 0.6]);
            assert_eq!(tf.opacity_at(v), 0.25);
        }
        assert_eq!(tf.value_span(), (-1.0, 3.0));
    }

    #[test]
    fn shared_values_make_a_jump() {
        let tf = TransferFunction::new(
            vec![cp(0.0, [1.0, 0.0, 0.0]), cp(5.0, [1.0, 0.0, 0.0]), cp(5.0, [0.0, 0.0, 1.0])],
            vec![op(0.0, 1.0)],
        )
        .unwrap();
        assert_eq!(tf.color_at(4.999), [1.0, 0.0, 0.0]);
        assert_eq!(tf.color_at(5.0), [1.0, 0.0, 0.0]);
        assert_eq!(tf.color_at(5.001), [0.0, 0.0, 1.0]);
    }

    #[test]
    fn validation_names_the_problem() {
        let err = |c: Vec<ColorPoint>, o: Vec<OpacityPoint>| {
            TransferFunction::new(c, o).unwrap_err().to_string()
        };
        let c = || vec![cp(0.0, [0.0; 3])];
        let o = || vec![op(0.0, 0.0)];
        assert_eq!(err(vec![], o()), "the color list has no points (at least one is needed)");
        assert_eq!(err(c(), vec![]), "the opacity list has no points (at least one is needed)");
        assert_eq!(
            err(c(), vec![op(0.0, 0.0), op(1.0, 0.5), op(2.0, 0.5), op(3.0, 1.5)]),
            "opacity point 3: alpha 1.5 is outside [0, 1]"
        );
        assert_eq!(
            err(vec![cp(0.0, [0.0; 3]), cp(f64::NAN, [0.0; 3])], o()),
            "color point 1: value NaN is not finite"
        );
        assert_eq!(
            err(vec![cp(0.0, [0.0, 1.1, 0.0])], o()),
            "color point 0: green 1.1 is outside [0, 1]"
        );
        assert_eq!(
            err(vec![cp(0.0, [0.0, 0.0, f32::NAN])], o()),
            "color point 0: blue NaN is not finite"
        );
        assert_eq!(
            err(c(), vec![op(f64::INFINITY, 0.0)]),
            "opacity point 0: value inf is not finite"
        );
        assert_eq!(
            err(c(), vec![op(0.0, -0.25)]),
            "opacity point 0: alpha -0.25 is outside [0, 1]"
        );
    }

    #[test]
    fn unit_distance_must_be_positive() {
        let tf = two_segments();
        assert_eq!(tf.unit_distance(), None);
        assert_eq!(tf.clone().with_unit_distance(0.5).unwrap().unit_distance(), Some(0.5));
        for d in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = tf.clone().with_unit_distance(d).unwrap_err();
            assert!(matches!(e, TfError::InvalidUnitDistance(_)), "{e}");
        }
        assert_eq!(
            tf.with_unit_distance(-2.0).unwrap_err().to_string(),
            "unit_distance -2 must be finite and positive"
        );
    }

    #[test]
    fn grey_ramp_is_opaque_black_to_white() {
        let tf = TransferFunction::grey_ramp(0.0, 255.0);
        assert_eq!(tf.color_at(0.0), [0.0; 3]);
        assert_eq!(tf.color_at(255.0), [1.0; 3]);
        assert_eq!(tf.color_at(51.0), [0.2; 3]);
        assert_eq!(tf.opacity_at(-10.0), 1.0);
        assert_eq!(tf.opacity_at(1e6), 1.0);
        // Degenerate ranges still give a valid function.
        let flat = TransferFunction::grey_ramp(7.0, 7.0);
        assert_eq!(flat.value_span(), (7.0, 8.0));
        let bad = TransferFunction::grey_ramp(f64::NAN, f64::INFINITY);
        assert_eq!(bad.value_span(), (0.0, 1.0));
    }

    #[test]
    fn normalized_map_is_exact_at_the_ends() {
        let r = ValueRange { min: -1024.0, max: 3071.0, mean: 0.0 };
        let m = ValueMap::new(Space::Normalized, &r).unwrap();
        assert_eq!(m.value(0.0), -1024.0);
        assert_eq!(m.value(1.0), 3071.0);
        assert_eq!(m.value(0.5), 1023.5);
        assert_eq!(m.difference(0.5), 2047.5);
        let flat = ValueRange { min: 5.0, max: 5.0, mean: 5.0 };
        let m = ValueMap::new(Space::Normalized, &flat).unwrap();
        assert_eq!((m.value(0.0), m.value(1.0)), (5.0, 6.0));
        let bad = ValueRange { min: f64::NAN, max: 1.0, mean: 0.0 };
        assert!(matches!(
            ValueMap::new(Space::Normalized, &bad),
            Err(TfError::InvalidRange { .. })
        ));
        assert!(ValueMap::new(Space::Data, &bad).is_ok());
    }
}
