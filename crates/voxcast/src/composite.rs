//! Compositing: the emission–absorption "over" operator and the projections.
//!
//! Colours are associated (premultiplied): a sample of colour `C_s` and opacity `α'`
//! contributes `α'·C_s` (docs/conventions.md, "Compositing").
//! - Front to back: `C ← C + (1 − A)·α'·C_s`, `A ← A + (1 − A)·α'`, stopping once `A` reaches
//!   the early-ray-termination threshold; the background is then added behind.
//! - Back to front: starting from the background, `C ← α'·C_s + (1 − α')·C`.
//!
//! Both give the same result; a composite is already associated, so it is never multiplied
//! by its opacity again.

use glam::{Vec3, Vec4};
use std::ops::ControlFlow;

use crate::volume::Span;

/// What lies behind the volume.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Background {
    /// An opaque colour.
    Color(Vec3),
    /// Nothing: the image keeps the accumulated opacity as its alpha.
    Transparent,
}

impl std::str::FromStr for Background {
    type Err = String;
    /// A name (`black`, `white`, `grey`), `#rrggbb`, `r,g,b` in [0, 1], or `transparent`.
    fn from_str(s: &str) -> Result<Self, String> {
        let rgb = |r: f32, g: f32, b: f32| Background::Color(Vec3::new(r, g, b));
        let unknown = || {
            format!("unknown background '{s}' (expected black, white, grey, transparent, #rrggbb or r,g,b)")
        };
        Ok(match s.trim().to_ascii_lowercase().as_str() {
            "transparent" | "none" => Background::Transparent,
            "black" => rgb(0.0, 0.0, 0.0),
            "white" => rgb(1.0, 1.0, 1.0),
            "grey" | "gray" => rgb(0.5, 0.5, 0.5),
            hex if hex.starts_with('#') && hex.len() == 7 && hex.is_ascii() => {
                let c = |i: usize| u8::from_str_radix(&hex[i..i + 2], 16).map(|v| v as f32 / 255.0);
                match (c(1), c(3), c(5)) {
                    (Ok(r), Ok(g), Ok(b)) => rgb(r, g, b),
                    _ => return Err(format!("background '{s}' is not a #rrggbb colour")),
                }
            }
            other => {
                let v: Vec<f32> = other
                    .split(',')
                    .map(|x| x.trim().parse::<f32>())
                    .collect::<Result<_, _>>()
                    .map_err(|_| unknown())?;
                match v.as_slice() {
                    [r, g, b] if v.iter().all(|c| (0.0..=1.0).contains(c)) => rgb(*r, *g, *b),
                    [_, _, _] => {
                        return Err(format!("background '{s}': components must be in [0, 1]"))
                    }
                    _ => return Err(unknown()),
                }
            }
        })
    }
}

/// `#rrggbb` where each channel is an exact 8-bit level, else `r,g,b` (shortest round-trip
/// decimals): what [`Background`]'s and [`crate::render::IsoSurface`]'s `FromStr` read back
/// to the same colour.
pub(crate) fn color_text(rgb: Vec3) -> String {
    let levels = rgb.to_array().map(|c| c * 255.0);
    if levels.iter().all(|l| l.fract() == 0.0 && (0.0..=255.0).contains(l)) {
        let [r, g, b] = levels.map(|l| l as u8);
        format!("#{r:02x}{g:02x}{b:02x}")
    } else {
        format!("{},{},{}", rgb.x, rgb.y, rgb.z)
    }
}

impl std::fmt::Display for Background {
    /// `transparent`, or the colour as [`color_text`] writes it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Background::Transparent => f.write_str("transparent"),
            Background::Color(rgb) => f.write_str(&color_text(*rgb)),
        }
    }
}

impl serde::Serialize for Background {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for Background {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = <String as serde::Deserialize>::deserialize(d)?;
        text.parse().map_err(<D::Error as serde::de::Error>::custom)
    }
}

impl Background {
    /// The background as an associated RGBA sample.
    pub fn rgba(self) -> Vec4 {
        match self {
            Background::Color(c) => c.extend(1.0),
            Background::Transparent => Vec4::ZERO,
        }
    }
}

/// Accumulates classified samples along one ray.
pub trait Compositor {
    /// Adds one sample of colour `rgb` and opacity `alpha`; `Break` when the ray may stop.
    fn add(&mut self, rgb: Vec3, alpha: f32) -> ControlFlow<()>;
    /// The composite over the background, associated RGBA.
    fn finish(self, background: Background) -> Vec4;
}

/// Front-to-back compositing with early ray termination.
#[derive(Debug, Clone, Copy)]
pub struct FrontToBack {
    color: Vec3,
    alpha: f32,
    threshold: f32,
}

impl FrontToBack {
    /// Stops once the accumulated opacity reaches `threshold`; a threshold of 1 or more never
    /// stops early.
    pub fn new(threshold: f32) -> Self {
        let threshold = if threshold >= 1.0 { f32::INFINITY } else { threshold };
        FrontToBack { color: Vec3::ZERO, alpha: 0.0, threshold }
    }

    /// The compositor after some samples: the accumulated (associated) colour and opacity,
    /// never stopping (ray packets keep these in SIMD lanes and finish here).
    pub(crate) fn from_parts(color: Vec3, alpha: f32) -> Self {
        FrontToBack { color, alpha, threshold: f32::INFINITY }
    }
}

impl Compositor for FrontToBack {
    #[inline(always)]
    fn add(&mut self, rgb: Vec3, alpha: f32) -> ControlFlow<()> {
        let w = (1.0 - self.alpha) * alpha;
        self.color += w * rgb;
        self.alpha += w;
        if self.alpha >= self.threshold {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }

    fn finish(self, background: Background) -> Vec4 {
        let bg = background.rgba();
        let rest = 1.0 - self.alpha;
        self.color.extend(self.alpha) + rest * bg
    }
}

/// Back-to-front compositing: samples must arrive farthest first. The background is set
/// when the ray starts, since it is the farthest sample.
#[derive(Debug, Clone, Copy)]
pub struct BackToFront {
    acc: Vec4,
}

impl BackToFront {
    /// Starts from the background.
    pub fn new(background: Background) -> Self {
        BackToFront { acc: background.rgba() }
    }
}

impl Compositor for BackToFront {
    #[inline(always)]
    fn add(&mut self, rgb: Vec3, alpha: f32) -> ControlFlow<()> {
        self.acc = (alpha * rgb).extend(alpha) + (1.0 - alpha) * self.acc;
        ControlFlow::Continue(())
    }

    fn finish(self, _background: Background) -> Vec4 {
        self.acc
    }
}

/// Reduces the values of a ray to one value (the projections).
pub trait Reducer {
    /// A reducer for one ray; `threshold` is the LMIP threshold (ignored by the others).
    fn start(threshold: f32) -> Self;
    /// Takes one sample value; `Break` when the value is known.
    fn add(&mut self, value: f32) -> ControlFlow<()>;
    /// The reduced value, `None` when the ray took no sample.
    fn value(&self) -> Option<f32>;
    /// True when no value in `[min, max]` can change the result from here on (empty-space
    /// skipping). The default never skips.
    #[inline(always)]
    fn can_skip(&self, range: Span) -> bool {
        let _ = range;
        false
    }
    /// `Some` for the reducers that keep an extreme of the values (MIP, MinIP): their result
    /// does not depend on the order of the samples, so a ray may visit its blocks in any
    /// order ([`Reducer::priority`]'s) and reduce a run of samples at once.
    const EXTREME: Option<Extreme> = None;
    /// For order-free reducers: blocks of a smaller key may change the result more and are
    /// visited first (MIP: the highest maximum first), so that the others can be skipped.
    #[inline(always)]
    fn priority(range: Span) -> f32 {
        let _ = range;
        0.0
    }
    /// The state as a brick's partial-image pixel, for the compositing of partial images
    /// ([`crate::render::bricks`]): the value in x (NaN for no sample) unless the reducer
    /// says otherwise.
    fn partial(&self) -> Vec4 {
        Vec4::new(self.value().unwrap_or(f32::NAN), 0.0, 0.0, 0.0)
    }
}

/// Which extreme of the values an order-free reducer keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Extreme {
    /// The largest (MIP).
    Max,
    /// The smallest (MinIP).
    Min,
}

/// Maximum intensity projection.
#[derive(Debug, Clone, Copy)]
pub struct Maximum(f32);
/// Minimum intensity projection.
#[derive(Debug, Clone, Copy)]
pub struct Minimum(f32);
/// The mean of the samples (a synthetic X-ray).
#[derive(Debug, Clone, Copy, Default)]
pub struct Mean {
    sum: f64,
    count: u32,
}

/// Local MIP (Sato et al., "LMIP: Local Maximum Intensity Projection", 1998): the first local
/// maximum along the ray among the samples above the threshold — the last sample of the first
/// run that rises above it before a decrease; where the ray never rises above the threshold,
/// the plain maximum. The ray stops at the local maximum.
#[derive(Debug, Clone, Copy)]
pub struct LocalMaximum {
    threshold: f32,
    max: f32,
    previous: f32,
    above: bool,
    found: Option<f32>,
}

impl Reducer for Maximum {
    fn start(_: f32) -> Self {
        Maximum(f32::NEG_INFINITY)
    }
    #[inline(always)]
    fn add(&mut self, value: f32) -> ControlFlow<()> {
        self.0 = self.0.max(value);
        ControlFlow::Continue(())
    }
    fn value(&self) -> Option<f32> {
        (self.0 != f32::NEG_INFINITY).then_some(self.0)
    }
    #[inline(always)]
    fn can_skip(&self, range: Span) -> bool {
        range.max <= self.0
    }
    const EXTREME: Option<Extreme> = Some(Extreme::Max);
    #[inline(always)]
    fn priority(range: Span) -> f32 {
        -range.max
    }
}

impl Reducer for Minimum {
    fn start(_: f32) -> Self {
        Minimum(f32::INFINITY)
    }
    #[inline(always)]
    fn add(&mut self, value: f32) -> ControlFlow<()> {
        self.0 = self.0.min(value);
        ControlFlow::Continue(())
    }
    fn value(&self) -> Option<f32> {
        (self.0 != f32::INFINITY).then_some(self.0)
    }
    #[inline(always)]
    fn can_skip(&self, range: Span) -> bool {
        range.min >= self.0
    }
    const EXTREME: Option<Extreme> = Some(Extreme::Min);
    #[inline(always)]
    fn priority(range: Span) -> f32 {
        range.min
    }
}

impl Reducer for Mean {
    fn start(_: f32) -> Self {
        Mean::default()
    }
    #[inline(always)]
    fn add(&mut self, value: f32) -> ControlFlow<()> {
        self.sum += value as f64;
        self.count += 1;
        ControlFlow::Continue(())
    }
    fn value(&self) -> Option<f32> {
        (self.count > 0).then(|| (self.sum / self.count as f64) as f32)
    }
    /// The sum split into two f32 (high, low: together within 2⁻⁴⁸ of the f64 sum) and the
    /// count.
    fn partial(&self) -> Vec4 {
        let high = self.sum as f32;
        let low = (self.sum - high as f64) as f32;
        Vec4::new(high, low, self.count as f32, 0.0)
    }
}

impl Mean {
    /// The mean of partial sums and counts, as [`Mean::partial`] writes them.
    pub(crate) fn of_parts(parts: impl Iterator<Item = Vec4>) -> Option<f32> {
        let (mut sum, mut count) = (0.0f64, 0.0f64);
        for p in parts {
            sum += p.x as f64 + p.y as f64;
            count += p.z as f64;
        }
        (count > 0.0).then(|| (sum / count) as f32)
    }
}

/// One brick's share of a local MIP ([`LocalMaximum`]), from its samples in ray order (the
/// sample just before its first, owned by the brick in front, included where there is
/// one): enough to find the first local maximum above the threshold across bricks exactly
/// ([`LocalMaximumPart::resolve`]).
#[derive(Debug, Clone, Copy)]
pub struct LocalMaximumPart {
    threshold: f32,
    /// The sample before the first fall (`v_k < v_{k−1}`): what the ray finds here when a
    /// brick in front already rose above the threshold.
    fall: f32,
    /// The first local maximum above the threshold of this brick's samples alone.
    found: f32,
    max: f32,
    previous: f32,
    above: bool,
}

impl Reducer for LocalMaximumPart {
    fn start(threshold: f32) -> Self {
        LocalMaximumPart {
            threshold,
            fall: f32::NAN,
            found: f32::NAN,
            max: f32::NEG_INFINITY,
            previous: f32::NEG_INFINITY,
            above: false,
        }
    }
    #[inline(always)]
    fn add(&mut self, value: f32) -> ControlFlow<()> {
        if value < self.previous {
            if self.fall.is_nan() {
                self.fall = self.previous;
            }
            if self.above {
                self.found = self.previous;
                return ControlFlow::Break(());
            }
        }
        self.above |= value > self.threshold;
        self.max = self.max.max(value);
        self.previous = value;
        ControlFlow::Continue(())
    }
    fn value(&self) -> Option<f32> {
        (self.max != f32::NEG_INFINITY).then_some(self.max)
    }
    /// (the first fall, the local maximum found, the largest value, the last value); NaN
    /// for none, the largest −∞ where no sample was taken.
    fn partial(&self) -> Vec4 {
        let last = if self.max == f32::NEG_INFINITY { f32::NAN } else { self.previous };
        Vec4::new(self.fall, self.found, self.max, last)
    }
}

/// The value of a ray from its bricks' [`LocalMaximumPart`]s taken in visibility order,
/// as [`LocalMaximum`] finds it from all the samples: the first brick's own local maximum
/// while no brick in front rose above the threshold, else the first fall after it.
#[derive(Debug, Clone, Copy)]
pub struct LocalMaximumParts {
    threshold: f32,
    above: bool,
    max: f32,
    last: f32,
    found: Option<f32>,
}

impl LocalMaximumParts {
    /// No brick yet.
    pub fn new(threshold: f32) -> Self {
        LocalMaximumParts {
            threshold,
            above: false,
            max: f32::NEG_INFINITY,
            last: f32::NAN,
            found: None,
        }
    }

    /// Takes the partial of the next brick along the ray ([`LocalMaximumPart::partial`]).
    pub fn add(&mut self, part: Vec4) {
        if self.found.is_some() {
            return;
        }
        let (fall, found, max, last) = (part.x, part.y, part.z, part.w);
        if self.above && !fall.is_nan() {
            self.found = Some(fall);
        } else if !self.above && !found.is_nan() {
            self.found = Some(found);
        } else {
            // A brick's largest value above the threshold means one of its samples is.
            self.above |= max > self.threshold;
            self.max = self.max.max(max);
            if !last.is_nan() {
                self.last = last;
            }
        }
    }

    /// The ray's value; `None` where no brick took a sample.
    pub fn value(&self) -> Option<f32> {
        self.found
            .or(self.above.then_some(self.last))
            .or((self.max != f32::NEG_INFINITY).then_some(self.max))
    }
}

impl Reducer for LocalMaximum {
    fn start(threshold: f32) -> Self {
        LocalMaximum {
            threshold,
            max: f32::NEG_INFINITY,
            previous: f32::NEG_INFINITY,
            above: false,
            found: None,
        }
    }
    #[inline(always)]
    fn add(&mut self, value: f32) -> ControlFlow<()> {
        if self.above && value < self.previous {
            self.found = Some(self.previous);
            return ControlFlow::Break(());
        }
        self.above |= value > self.threshold;
        self.max = self.max.max(value);
        self.previous = value;
        ControlFlow::Continue(())
    }
    fn value(&self) -> Option<f32> {
        // Still rising at the end of the ray: its last sample is the local maximum.
        self.found
            .or(self.above.then_some(self.previous))
            .or((self.max != f32::NEG_INFINITY).then_some(self.max))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_round_trip_through_their_text() {
        for text in ["#203040", "transparent", "0.5,0.25,1", "black", "grey"] {
            let b: Background = text.parse().unwrap();
            assert_eq!(b.to_string().parse::<Background>().unwrap(), b, "{text}");
        }
        assert_eq!(Background::Color(Vec3::new(1.0, 0.0, 0.0)).to_string(), "#ff0000");
        assert_eq!(Background::Color(Vec3::splat(0.5)).to_string(), "0.5,0.5,0.5");
        for text in ["150:#e8dcc8", "0.1:0.3,0.2,0.7:0.25", "-3"] {
            let iso: crate::render::IsoSurface = text.parse().unwrap();
            assert_eq!(iso.to_string().parse::<crate::render::IsoSurface>(), Ok(iso), "{text}");
        }
    }

    fn front_to_back(samples: &[(Vec3, f32)]) -> Vec4 {
        let mut c = FrontToBack::new(1.0);
        for (rgb, a) in samples {
            let _ = c.add(*rgb, *a);
        }
        c.finish(Background::Transparent)
    }

    fn back_to_front(samples: &[(Vec3, f32)]) -> Vec4 {
        let mut c = BackToFront::new(Background::Transparent);
        for (rgb, a) in samples.iter().rev() {
            let _ = c.add(*rgb, *a);
        }
        c.finish(Background::Transparent)
    }

    fn close(a: Vec4, b: Vec4) -> bool {
        (a - b).abs().max_element() < 1e-6
    }

    const R: Vec3 = Vec3::new(1.0, 0.0, 0.0);
    const G: Vec3 = Vec3::new(0.0, 1.0, 0.0);
    const C: Vec3 = Vec3::new(0.0, 1.0, 1.0);

    /// The three worked examples of docs/conventions.md, "Compositing", both orders.
    #[test]
    fn design_worked_examples() {
        let cases: [(&[(Vec3, f32)], Vec4); 3] = [
            (&[(G, 0.4), (R, 0.9)], Vec4::new(0.54, 0.40, 0.00, 0.94)),
            (&[(C, 0.4), (G, 0.4), (R, 0.9)], Vec4::new(0.324, 0.64, 0.40, 0.964)),
            (&[(G, 0.4), (C, 0.4), (R, 0.9)], Vec4::new(0.324, 0.64, 0.24, 0.964)),
        ];
        for (samples, expect) in cases {
            let f = front_to_back(samples);
            let b = back_to_front(samples);
            assert!(close(f, expect), "front to back {f} != {expect}");
            assert!(close(b, expect), "back to front {b} != {expect}");
        }
    }

    #[test]
    fn early_ray_termination_stops_at_the_threshold() {
        let mut c = FrontToBack::new(0.99);
        assert!(c.add(R, 0.9).is_continue());
        assert!(c.add(R, 0.95).is_break());
        let mut off = FrontToBack::new(1.0);
        assert!(off.add(R, 1.0).is_continue());
    }

    #[test]
    fn background_fills_what_is_left() {
        let mut c = FrontToBack::new(1.0);
        let _ = c.add(G, 0.5);
        let out = c.finish(Background::Color(Vec3::new(1.0, 0.0, 0.0)));
        assert!(close(out, Vec4::new(0.5, 0.5, 0.0, 1.0)));
        let mut b = BackToFront::new(Background::Color(Vec3::new(1.0, 0.0, 0.0)));
        let _ = b.add(G, 0.5);
        assert!(close(b.finish(Background::Transparent), out));
    }

    #[test]
    fn reducers() {
        let mut mx = Maximum::start(0.0);
        let mut mn = Minimum::start(0.0);
        let mut me = Mean::start(0.0);
        assert_eq!(mx.value(), None);
        for v in [3.0, -1.0, 4.0] {
            let _ = mx.add(v);
            let _ = mn.add(v);
            let _ = me.add(v);
        }
        assert_eq!((mx.value(), mn.value(), me.value()), (Some(4.0), Some(-1.0), Some(2.0)));
    }

    fn lmip(values: &[f32], threshold: f32) -> Option<f32> {
        let mut r = LocalMaximum::start(threshold);
        for v in values {
            if r.add(*v).is_break() {
                break;
            }
        }
        r.value()
    }

    /// The profile: 0, 5, 3, 9 gives 5 above 4 and 9 above 6; MIP where nothing
    /// rises above the threshold.
    #[test]
    fn local_maximum_is_the_first_peak_above_the_threshold() {
        let profile = [0.0, 5.0, 3.0, 9.0];
        assert_eq!(lmip(&profile, 4.0), Some(5.0));
        assert_eq!(lmip(&profile, 6.0), Some(9.0));
        assert_eq!(lmip(&profile, 10.0), Some(9.0));
        assert_eq!(lmip(&[1.0, 7.0, 7.0, 2.0, 8.0], 4.0), Some(7.0));
        assert_eq!(lmip(&[], 4.0), None);
    }
}
