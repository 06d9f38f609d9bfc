//! A brick's window on the whole volume's sample lattice: which of a ray's samples the brick
//! takes, and where its voxels begin.

use glam::Vec3;

use crate::render::raycast::{Samples, Segment};
use crate::volume::{Brick, Geometry};

/// What a brick's frame takes of each ray.
#[derive(Debug, Clone)]
pub(crate) struct Window<'a> {
    /// The whole volume's grid: the rays' lattice.
    pub grid: &'a Geometry,
    /// The brick: the samples whose positions it owns.
    pub brick: Brick,
    /// The first voxel it holds (its ghosts included), per axis.
    pub offset: Vec3,
    /// Samples taken before the first owned one (LMIP: the sample across the face).
    pub before: u32,
    /// Samples taken after the last owned one (isosurfaces: the segment across the face).
    pub after: u32,
    /// The pixels `[x0, y0, x1, y1)` whose rays may meet the brick; the rest are not traced.
    pub pixels: [usize; 4],
    /// The image width (the rows of `opaque`).
    pub width: usize,
    /// Per pixel of the image (row by row), true where the bricks in front already made the
    /// ray opaque (early ray termination across bricks); empty for none.
    pub opaque: Vec<bool>,
}

impl Window<'_> {
    /// True when pixel (x, y) is traced.
    #[inline]
    pub fn covers(&self, x: usize, y: usize) -> bool {
        let [x0, y0, x1, y1] = self.pixels;
        let inside = x >= x0 && x < x1 && y >= y0 && y < y1;
        inside && !self.opaque.get(y * self.width + x).is_some_and(|&o| o)
    }

    /// The brick's share of `segment`: the samples whose positions (computed as the whole
    /// volume computes them) it owns, widened by `before` and `after` within the segment;
    /// `None` when it owns none.
    pub fn restrict(&self, segment: &Segment) -> Option<Samples> {
        let (mut lo, mut hi) = (0u32, segment.count);
        for axis in 0..3 {
            let (a, b) = self.along(axis, segment);
            lo = lo.max(a);
            hi = hi.min(b);
            if lo >= hi {
                return None;
            }
        }
        let first = lo.saturating_sub(self.before);
        let end = hi.saturating_add(self.after).min(segment.count);
        Some(Samples {
            start: segment.start,
            step: segment.step,
            first,
            count: end - first,
            offset: self.offset,
        })
    }

    /// The indices `a .. b` of the samples the brick owns along `axis` (positions are
    /// monotone in the index, so they form one run).
    fn along(&self, axis: usize, segment: &Segment) -> (u32, u32) {
        let (start, step, count) = (segment.start, segment.step, segment.count);
        let x = |k: u32| (start + step * k as f32)[axis];
        let d = step[axis];
        let range = &self.brick.owned[axis];
        let (mut a, mut b) = (0, count);
        // Position `x ≥ lo` unless the brick is the first along the axis.
        if !self.brick.is_first(axis) {
            let lo = range.start as f32;
            let guess = (lo - start[axis]) / d;
            if d > 0.0 {
                a = a.max(first_where(count, guess, |k| x(k) >= lo));
            } else if d < 0.0 {
                b = b.min(first_where(count, guess, |k| x(k) < lo));
            } else if x(0) < lo {
                return (0, 0);
            }
        }
        // Position `x < hi` unless it is the last.
        if !self.brick.is_last(axis) {
            let hi = range.end as f32;
            let guess = (hi - start[axis]) / d;
            if d > 0.0 {
                b = b.min(first_where(count, guess, |k| x(k) >= hi));
            } else if d < 0.0 {
                a = a.max(first_where(count, guess, |k| x(k) < hi));
            } else if x(0) >= hi {
                return (0, 0);
            }
        }
        (a, b)
    }
}

/// The first index in `0 ..= count` where `holds` (false, then true, as the index grows)
/// is true, from a guess of it: exact whatever the guess.
fn first_where(count: u32, guess: f32, holds: impl Fn(u32) -> bool) -> u32 {
    let mut k = if guess.is_finite() { guess.ceil().clamp(0.0, count as f32) as u32 } else { 0 };
    while k > 0 && holds(k - 1) {
        k -= 1;
    }
    while k < count && !holds(k) {
        k += 1;
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::BrickGrid;

    /// Every sample of a segment is owned by exactly one brick, whatever the direction.
    #[test]
    fn bricks_share_out_every_sample_once() {
        let grid = BrickGrid::new([33, 20, 9], 7).unwrap();
        let steps = [
            Vec3::new(0.37, 0.11, -0.05),
            Vec3::new(-0.5, 0.0, 0.0),
            Vec3::new(0.0, -0.21, 0.33),
            Vec3::new(0.5, 0.5, 0.0),
        ];
        for step in steps {
            let segment = Segment { start: Vec3::new(3.3, 19.0, 8.0) * 0.5, step, count: 120 };
            let mut seen = vec![0u32; 120];
            let geometry = Geometry::new([33, 20, 9]).unwrap();
            for brick in grid.bricks() {
                let window = Window {
                    grid: &geometry,
                    brick,
                    offset: Vec3::ZERO,
                    before: 0,
                    after: 0,
                    pixels: [0, 0, 1, 1],
                    width: 1,
                    opaque: Vec::new(),
                };
                if let Some(s) = window.restrict(&segment) {
                    for i in 0..s.count {
                        let p = s.at(i);
                        assert!(window.brick.owns(p.to_array()), "{p} outside {:?}", window.brick);
                        seen[(s.first + i) as usize] += 1;
                    }
                }
            }
            assert!(seen.iter().all(|&n| n == 1), "step {step}: {seen:?}");
        }
    }
}
