//! The 3D DDA traversal (Amanatides and Woo 1987, "A fast voxel traversal algorithm for ray
//! tracing"): a ray visits, in order, every cell of the trilinear grid it crosses, and takes
//! one sample in each.
//!
//! Cell (i, j, k) is the box `[i, i+1] × [j, j+1] × [k, k+1]` between voxel centres, the
//! region over which trilinear interpolation uses the same eight voxels. [`CellWalk`] steps
//! from cell to face neighbour (6-connected), computing every crossing as
//! `t = (boundary − o)/d` from the ray itself (no accumulated increments), so the walk is
//! exactly the sequence of boxes the segment overlaps. At a simultaneous crossing (the ray
//! through an edge or a corner) the lowest axis steps first and the walk yields a span of zero
//! length, which [`Frame::trace_dda`] skips. A ray lying in a grid plane (a component of the
//! direction exactly zero, the coordinate an integer) belongs to the cell above the plane,
//! except on the top face, which belongs to the last cell.
//!
//! `trace_dda` samples each crossed cell once, at the midpoint of the ray's segment in it (or,
//! with jitter on, at the per-pixel jitter fraction of the segment), with the weight
//! `segment length / Δs` so that DVR's opacity is corrected for the length actually crossed:
//! `α = 1 − (1 − α')^(len/Δs)`. The samples are not equally spaced, so pre-integrated
//! classification (a table for one slab length) is refused.
//!
//! Against uniform stepping at step 0.1 (trilinear) on Marschner–Lobb 64³ with
//! `examples/tf/marschner-lobb.json`, oblique orthographic view, the DDA image is as close as
//! uniform steps of 0.5 while taking about as many samples (see `tests/traversal.rs` for the
//! measured errors and tolerances).

use glam::DVec3;

use super::integrate::{Integrator, RayContext};
use super::raycast::{Frame, Traced};

use crate::camera::Ray;
use crate::sample::Sampler;

/// Segments shorter than this many nominal steps are grazes of an edge or corner: no sample.
const GRAZE: f64 = 1e-6;

/// One cell a ray crosses: its index and the ray parameters where the ray is inside it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellSpan {
    /// The cell `(i, j, k)`: the box `[i, i+1] × [j, j+1] × [k, k+1]`.
    pub cell: [usize; 3],
    /// The smaller ray parameter of the segment inside the cell.
    pub t_enter: f64,
    /// The larger ray parameter of the segment inside the cell (`≥ t_enter`).
    pub t_exit: f64,
}

impl CellSpan {
    /// The length of the segment, in units of the ray parameter.
    pub fn length(&self) -> f64 {
        self.t_exit - self.t_enter
    }
}

/// The cells of a unit grid that the segment `o + t·d`, `t ∈ [t0, t1]`, passes through, in
/// order of t (or of decreasing t when reversed): Amanatides and Woo's 3D DDA.
///
/// The grid has `cells[a]` unit cells along axis a, covering `[0, cells[a]]`; a start point
/// outside by rounding is clamped into the nearest cell. Successive spans are face neighbours
/// and tile `[t0, t1]` without gap or overlap (the exit of one is the entry of the next, bit for
/// bit). Where the ray crosses two or three planes at once, the lowest axis steps first and the
/// cells in between get spans of zero length.
#[derive(Debug, Clone)]
pub struct CellWalk {
    origin: DVec3,
    inverse: [f64; 3],
    /// +1 or −1 along the direction of the walk, 0 for an axis the ray does not move along.
    step: [i64; 3],
    cell: [i64; 3],
    cells: [i64; 3],
    /// Walk direction: +1 for increasing t, −1 for decreasing.
    sense: f64,
    /// `sense · t` of the next plane crossing per axis (+∞ for a resting axis).
    next: [f64; 3],
    /// `sense · t` where the current cell was entered.
    current: f64,
    /// `sense · t` where the walk ends.
    end: f64,
    done: bool,
}

impl CellWalk {
    /// The walk of `origin + t·dir` over `t ∈ [t0, t1]` through a grid of `cells` unit cells
    /// per axis (each at least 1), front to back, or back to front (from `t1`) when
    /// `reverse`.
    pub fn new(
        origin: DVec3,
        dir: DVec3,
        t0: f64,
        t1: f64,
        cells: [usize; 3],
        reverse: bool,
    ) -> CellWalk {
        let sense = if reverse { -1.0 } else { 1.0 };
        let start = if reverse { t1 } else { t0 };
        let p = origin + start * dir;
        let cells = cells.map(|c| c.max(1) as i64);
        let mut walk = CellWalk {
            origin,
            inverse: [0.0; 3],
            step: [0; 3],
            cell: [0; 3],
            cells,
            sense,
            next: [f64::INFINITY; 3],
            current: sense * start,
            end: sense * if reverse { t0 } else { t1 },
            done: t1 < t0 || t1.is_nan() || t0.is_nan(),
        };
        for a in 0..3 {
            let e = sense * dir[a];
            // On a plane, the cell the walk moves into; at rest, the cell above the plane.
            let cell = if e < 0.0 { p[a].ceil() - 1.0 } else { p[a].floor() };
            let cell = if cell.is_finite() { cell.clamp(0.0, (cells[a] - 1) as f64) } else { 0.0 };
            walk.cell[a] = cell as i64;
            if dir[a] != 0.0 {
                walk.inverse[a] = 1.0 / dir[a];
                walk.step[a] = if e > 0.0 { 1 } else { -1 };
                walk.next[a] = walk.crossing(a);
            }
        }
        walk
    }

    /// `sense · t` where the ray leaves the current cell through its plane across axis `a`.
    #[inline(always)]
    fn crossing(&self, a: usize) -> f64 {
        let boundary = self.cell[a] + i64::from(self.step[a] > 0);
        self.sense * ((boundary as f64 - self.origin[a]) * self.inverse[a])
    }
}

impl Iterator for CellWalk {
    type Item = CellSpan;

    #[inline]
    fn next(&mut self) -> Option<CellSpan> {
        if self.done {
            return None;
        }
        // The nearest plane crossing; ties go to the lowest axis.
        let mut axis = 0;
        for a in 1..3 {
            if self.next[a] < self.next[axis] {
                axis = a;
            }
        }
        let leave = self.next[axis];
        let exit = leave.min(self.end).max(self.current);
        let (a, b) = (self.sense * self.current, self.sense * exit);
        let span =
            CellSpan { cell: self.cell.map(|c| c as usize), t_enter: a.min(b), t_exit: a.max(b) };
        if leave.is_nan() || leave >= self.end {
            self.done = true;
        } else {
            self.cell[axis] += self.step[axis];
            if self.cell[axis] < 0 || self.cell[axis] >= self.cells[axis] {
                self.done = true;
            } else {
                self.next[axis] = self.crossing(axis);
            }
            self.current = exit;
        }
        Some(span)
    }
}

/// The trilinear cells of a grid of `dims` voxels: `n − 1` per axis (one for an axis of a
/// single voxel, which then has zero thickness).
pub(crate) fn trilinear_cells(dims: [usize; 3]) -> [usize; 3] {
    dims.map(|n| n.saturating_sub(1).max(1))
}

impl Frame<'_> {
    /// One ray, one sample per cell crossed: at the midpoint of the ray's segment in the cell
    /// (at the fraction `jitter` of it when jitter is on), weighted by the segment's length in
    /// nominal steps. Grazes of edges and corners (segments shorter than 10⁻⁶ steps) take no
    /// sample.
    pub(super) fn trace_dda<S: Sampler, I: Integrator>(
        &self,
        sampler: &S,
        integrator: &I,
        ray: Ray,
        jitter: f64,
        reverse: bool,
    ) -> Traced {
        let geometry = self.volume.geometry();
        let step = self.settings.step * geometry.min_spacing();
        let (o, d) = self.space.to_voxel(&ray);
        let context = RayContext { light: -ray.dir.as_vec3(), step: (d * step).as_vec3() };
        let mut state = integrator.begin(context);
        let Some((t0, t1)) = self.space.interval(o, d) else {
            return Traced { pixel: integrator.finish(state), ..Traced::default() };
        };
        let fraction = if self.settings.jitter { jitter } else { 0.5 };
        let inverse_step = 1.0 / step;
        let mut traced = Traced::default();
        for span in CellWalk::new(o, d, t0, t1, trilinear_cells(geometry.dims()), reverse) {
            let weight = span.length() * inverse_step;
            if weight <= GRAZE {
                continue;
            }
            let p = o + (span.t_enter + fraction * span.length()) * d;
            traced.samples += 1;
            if integrator
                .sample_weighted(&mut state, sampler, p.as_vec3(), weight as f32)
                .is_break()
            {
                traced.terminated = true;
                break;
            }
        }
        traced.pixel = integrator.finish(state);
        traced
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (PCG-style LCG) for the random rays.
    struct Lcg(u64);

    impl Lcg {
        fn unit(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.unit()
        }
    }

    /// Where `o + t·d`, `t ∈ [t0, t1]`, is inside the box `[lo, hi]` (per axis), by slabs.
    fn clip(o: DVec3, d: DVec3, t0: f64, t1: f64, lo: DVec3, hi: DVec3) -> Option<(f64, f64)> {
        let (mut a, mut b) = (t0, t1);
        for k in 0..3 {
            if d[k] == 0.0 {
                if o[k] < lo[k] || o[k] > hi[k] {
                    return None;
                }
            } else {
                let (u, v) = ((lo[k] - o[k]) / d[k], (hi[k] - o[k]) / d[k]);
                a = a.max(u.min(v));
                b = b.min(u.max(v));
            }
        }
        (b >= a).then_some((a, b))
    }

    /// Every cell of the grid whose box the segment overlaps with positive length, ordered by
    /// entry. A ray resting in a grid plane is assigned to the cell above it (the last cell
    /// for the top face), as the walk does.
    fn brute_force(o: DVec3, d: DVec3, t0: f64, t1: f64, cells: [usize; 3]) -> Vec<[usize; 3]> {
        let mut hits = Vec::new();
        for k in 0..cells[2] {
            for j in 0..cells[1] {
                for i in 0..cells[0] {
                    let c = [i, j, k];
                    let lo = DVec3::new(i as f64, j as f64, k as f64);
                    let resting_elsewhere = (0..3).any(|a| {
                        d[a] == 0.0 && {
                            let top = c[a] + 1 == cells[a];
                            o[a] < lo[a] || o[a] > lo[a] + 1.0 || (o[a] == lo[a] + 1.0 && !top)
                        }
                    });
                    if resting_elsewhere {
                        continue;
                    }
                    if let Some((a, b)) = clip(o, d, t0, t1, lo, lo + DVec3::ONE) {
                        if b - a > 1e-9 {
                            hits.push((a, c));
                        }
                    }
                }
            }
        }
        hits.sort_by(|x, y| x.0.total_cmp(&y.0));
        hits.into_iter().map(|(_, c)| c).collect()
    }

    fn walked(o: DVec3, d: DVec3, t0: f64, t1: f64, cells: [usize; 3], rev: bool) -> Vec<CellSpan> {
        CellWalk::new(o, d, t0, t1, cells, rev).collect()
    }

    fn positive(spans: &[CellSpan]) -> Vec<[usize; 3]> {
        spans.iter().filter(|s| s.length() > 1e-9).map(|s| s.cell).collect()
    }

    /// Checks one segment against the brute force, both ways, and the walk's own laws.
    fn check(o: DVec3, d: DVec3, t0: f64, t1: f64, cells: [usize; 3]) {
        let expect = brute_force(o, d, t0, t1, cells);
        let forward = walked(o, d, t0, t1, cells, false);
        assert_eq!(positive(&forward), expect, "o {o} d {d} t {t0}..{t1}");
        let backward = walked(o, d, t0, t1, cells, true);
        let mut reversed = positive(&backward);
        reversed.reverse();
        assert_eq!(reversed, expect, "reversed: o {o} d {d} t {t0}..{t1}");
        // Face neighbours, tiling [t0, t1] without gaps.
        for spans in [&forward, &backward] {
            for w in spans.windows(2) {
                let changed: i64 =
                    (0..3).map(|a| (w[0].cell[a] as i64 - w[1].cell[a] as i64).abs()).sum();
                assert_eq!(changed, 1, "{w:?}");
            }
        }
        // The ends: exact at the start; at the far end the last crossing, computed as
        // (plane − o)·(1/d), may differ from the clip's (plane − o)/d in the last bits.
        let tolerance = 1e-12 * (1.0 + t1.abs());
        assert_eq!(forward.first().unwrap().t_enter, t0);
        assert!((forward.last().unwrap().t_exit - t1).abs() <= tolerance);
        assert_eq!(backward.first().unwrap().t_exit, t1);
        assert!((backward.last().unwrap().t_enter - t0).abs() <= tolerance);
        for w in forward.windows(2) {
            assert_eq!(w[0].t_exit, w[1].t_enter);
        }
        for w in backward.windows(2) {
            assert_eq!(w[0].t_enter, w[1].t_exit);
        }
        let total: f64 = forward.iter().map(CellSpan::length).sum();
        assert!((total - (t1 - t0)).abs() < 1e-9);
    }

    const CELLS: [usize; 3] = [5, 4, 6];

    fn box_hi() -> DVec3 {
        DVec3::new(CELLS[0] as f64, CELLS[1] as f64, CELLS[2] as f64)
    }

    fn check_ray(o: DVec3, d: DVec3) {
        if let Some((t0, t1)) = clip(o, d, 0.0, f64::INFINITY, DVec3::ZERO, box_hi()) {
            check(o, d, t0, t1, CELLS);
        }
    }

    #[test]
    fn walk_visits_the_cells_a_brute_force_finds_for_random_rays() {
        let mut rng = Lcg(7);
        let mut checked = 0;
        for n in 0..600 {
            // Half start outside the grid, half inside it.
            let o = if n % 2 == 0 {
                DVec3::new(rng.range(-3.0, 8.0), rng.range(-3.0, 7.0), rng.range(-3.0, 9.0))
            } else {
                DVec3::new(rng.range(0.0, 5.0), rng.range(0.0, 4.0), rng.range(0.0, 6.0))
            };
            let target = DVec3::new(rng.range(0.0, 5.0), rng.range(0.0, 4.0), rng.range(0.0, 6.0));
            let d = (target - o).normalize();
            if clip(o, d, 0.0, f64::INFINITY, DVec3::ZERO, box_hi()).is_some() {
                checked += 1;
            }
            check_ray(o, d);
        }
        assert!(checked > 500, "{checked}");
    }

    #[test]
    fn walk_handles_axis_parallel_rays_and_rays_in_grid_planes() {
        let axes = [DVec3::X, DVec3::Y, DVec3::Z, DVec3::NEG_X, DVec3::NEG_Y, DVec3::NEG_Z];
        for d in axes {
            for o in [
                DVec3::new(2.3, 1.7, 3.1),
                // In grid planes, on edges, on the faces of the bounds.
                DVec3::new(2.0, 1.7, 3.1),
                DVec3::new(2.0, 1.0, 3.0),
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(5.0, 4.0, 6.0),
                DVec3::new(5.0, 2.5, 0.0),
            ] {
                // From outside along the axis, and from inside.
                check_ray(o - 10.0 * d, d);
                check_ray(o, d);
            }
        }
        // Diagonal in a plane, and a ray in a face plane moving across the grid.
        check_ray(DVec3::new(-1.0, -1.0, 2.0), DVec3::new(1.0, 1.0, 0.0).normalize());
        check_ray(DVec3::new(-1.0, 2.0, 3.0), DVec3::new(1.0, 0.0, 0.4).normalize());
    }

    #[test]
    fn walk_skips_nothing_and_grazes_only_at_edges_and_corners() {
        // Through the grid's lattice points (corners of cells) and along cell edges.
        for (o, d) in [
            (DVec3::new(-1.0, -1.0, -1.0), DVec3::ONE),
            (DVec3::new(0.0, 0.0, 0.0), DVec3::new(1.0, 1.0, 1.0)),
            (DVec3::new(-0.5, 0.5, 1.0), DVec3::new(1.0, 1.0, 1.0)),
            (DVec3::new(5.0, 4.0, 6.0), DVec3::new(-1.0, -1.0, -1.0)),
            (DVec3::new(0.0, 0.0, 0.0), DVec3::new(1.0, 2.0, 0.0)),
            (DVec3::new(0.0, 1.0, 0.0), DVec3::new(2.0, -1.0, 3.0)),
        ] {
            check_ray(o, d.normalize());
            check_ray(o, d);
        }
        // A corner-to-corner diagonal: three steps at each lattice point, two of zero length.
        let spans = walked(DVec3::ZERO, DVec3::ONE, 0.0, 4.0, [4, 4, 4], false);
        assert_eq!(positive(&spans), vec![[0, 0, 0], [1, 1, 1], [2, 2, 2], [3, 3, 3]]);
        assert_eq!(spans.len(), 4 + 3 * 2);
    }

    #[test]
    fn walk_covers_a_segment_inside_one_cell_and_a_point() {
        let o = DVec3::new(1.2, 1.3, 1.4);
        let spans = walked(o, DVec3::X, 0.0, 0.5, [3, 3, 3], false);
        assert_eq!(spans, vec![CellSpan { cell: [1, 1, 1], t_enter: 0.0, t_exit: 0.5 }]);
        let spans = walked(o, DVec3::X, 0.25, 0.25, [3, 3, 3], true);
        assert_eq!(spans, vec![CellSpan { cell: [1, 1, 1], t_enter: 0.25, t_exit: 0.25 }]);
        assert_eq!(walked(o, DVec3::X, 1.0, 0.0, [3, 3, 3], false), vec![]);
    }

    #[test]
    fn walk_counts_trilinear_cells_of_thin_grids() {
        assert_eq!(trilinear_cells([5, 1, 2]), [4, 1, 1]);
    }
}
