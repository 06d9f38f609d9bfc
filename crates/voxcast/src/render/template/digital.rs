//! The digital ray of a view: one template of voxel offsets, built once per frame and
//! translated over the base plane.
//!
//! In template coordinates `(s, b, c)` — `s` the slice along the principal axis counted in the
//! direction of travel, `b` and `c` the two other voxel axes in increasing order — the
//! continuous ray from the centre of the start voxel is `(s, s·m_b, s·m_c)` with slopes
//! `|m_b|, |m_c| ≤ 1`. A voxel owns the cube `[v − ½, v + ½]³` about its centre (the region its
//! nearest-neighbour value stands for), so the voxels the continuous ray passes through for
//! `s ∈ [−½, n − ½]` are a 3D DDA over those cubes: the 6-connected digital line, each voxel
//! with the length of the ray inside its cube. From it:
//!
//! - **26-connected** (Bresenham in 3D): in each slice the voxel whose cube holds the ray at the
//!   slice's centre plane, `(s, round(s·m_b), round(s·m_c))`; one voxel per slice, each standing
//!   for one slice length.
//! - **18-connected**: the 26-connected voxels, plus, where a step would change all three
//!   coordinates, the 6-connected voxel the ray crosses in between (the later of the two, so
//!   that each step changes at most two coordinates). A slice's length is shared among its voxels
//!   in proportion to the ray's length inside their cubes.
//! - **6-connected**: every voxel the ray crosses; each step changes one coordinate. Where the ray
//!   crosses two planes at once (a 45° view) the voxel in between stands for zero length.
//!
//! The lengths sum to `n` slices for every connectivity, as the `n` samples of ray casting at a
//! step of one slice do (docs/conventions.md, "Sampling").

use glam::DVec3;

use crate::render::base_plane::principal_axis;
use crate::render::dda::CellWalk;
use crate::render::Connectivity;

/// One voxel of the digital line in template coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Step {
    /// `(s, b, c)` offset from the start voxel.
    at: [i32; 3],
    /// The ray's length inside the voxel's cube, in slices.
    length: f64,
    /// True for the voxel that holds the ray at the slice's centre plane.
    main: bool,
}

/// A digital ray for one view direction: the voxel offsets from a ray's start voxel in
/// visiting order (front to back), and what each stands for in nominal steps.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RayTemplate {
    /// The principal axis (voxel axis the rays run along fastest).
    pub axis: usize,
    /// True when the rays run towards increasing index along `axis`.
    pub forward: bool,
    /// The other two axes, increasing: the base plane's columns and rows.
    pub lateral: [usize; 2],
    /// Voxel offsets (x, y, z) from the start voxel, in visiting order.
    pub offsets: Vec<[i32; 3]>,
    /// The weight of each voxel: the length of ray it stands for, in nominal steps.
    pub weights: Vec<f32>,
}

impl RayTemplate {
    /// The template for voxel-space direction `dir` through `slices` slices along the principal
    /// axis, one slice standing for `steps_per_slice` nominal steps.
    pub(crate) fn new(
        dir: DVec3,
        slices: usize,
        connectivity: Connectivity,
        steps_per_slice: f64,
    ) -> RayTemplate {
        let (axis, forward) = principal_axis(dir);
        let lateral = match axis {
            0 => [1, 2],
            1 => [0, 2],
            _ => [0, 1],
        };
        let line = digital_line(
            [dir[lateral[0]] / dir[axis].abs(), dir[lateral[1]] / dir[axis].abs()],
            slices.max(1),
        );
        let steps = match connectivity {
            Connectivity::Six => line,
            Connectivity::Eighteen => share_slices(thin_to_18(&line)),
            Connectivity::TwentySix => {
                line.into_iter().filter(|s| s.main).map(|s| Step { length: 1.0, ..s }).collect()
            }
        };
        let sense = if forward { 1 } else { -1 };
        let offsets = steps
            .iter()
            .map(|s| {
                let mut o = [0; 3];
                o[axis] = sense * s.at[0];
                o[lateral[0]] = s.at[1];
                o[lateral[1]] = s.at[2];
                o
            })
            .collect();
        let weights = steps.iter().map(|s| (s.length * steps_per_slice) as f32).collect();
        RayTemplate { axis, forward, lateral, offsets, weights }
    }

    /// The smallest and largest offset along lateral axis `l` (0 or 1).
    pub(crate) fn lateral_extent(&self, l: usize) -> (i32, i32) {
        let a = self.lateral[l];
        let lo = self.offsets.iter().map(|o| o[a]).min().unwrap_or(0);
        let hi = self.offsets.iter().map(|o| o[a]).max().unwrap_or(0);
        (lo, hi)
    }
}

/// The 6-connected digital line of slopes `slope` through `n` slices: a DDA over the voxels'
/// cubes (template coordinates shifted by ½, and by a margin that keeps them non-negative,
/// so that voxel `v`'s cube is the unit cell `v + margin`).
fn digital_line(slope: [f64; 2], n: usize) -> Vec<Step> {
    let margin = n + 1;
    let m = margin as f64;
    // The parameter is u = s + ½: the walk starts at the near face of slice 0 (s = −½), where
    // the line is at (−½, −½·m_b, −½·m_c), and ends at the far face of slice n − 1.
    let origin = DVec3::new(0.0, m + 0.5 - 0.5 * slope[0], m + 0.5 - 0.5 * slope[1]);
    let dir = DVec3::new(1.0, slope[0], slope[1]);
    let side = 2 * margin + 1;
    CellWalk::new(origin, dir, 0.0, n as f64, [n, side, side], false)
        .map(|span| {
            let [s, b, c] = span.cell;
            let centre = s as f64 + 0.5;
            Step {
                at: [s as i32, b as i32 - margin as i32, c as i32 - margin as i32],
                length: span.length(),
                main: span.t_enter <= centre && centre < span.t_exit,
            }
        })
        .collect()
}

/// How many coordinates differ between two offsets, or 4 when one differs by more than 1.
fn changes(a: [i32; 3], b: [i32; 3]) -> usize {
    let d = [0, 1, 2].map(|k| (a[k] - b[k]).abs());
    if d.iter().any(|&x| x > 1) {
        4
    } else {
        d.iter().filter(|&&x| x == 1).count()
    }
}

/// The 6-connected line thinned to 18-connectivity: a voxel that is not a slice's main voxel is
/// dropped where the voxels before and after it are 18-neighbours.
fn thin_to_18(line: &[Step]) -> Vec<Step> {
    let mut kept: Vec<Step> = Vec::with_capacity(line.len());
    for (i, step) in line.iter().enumerate() {
        if let (Some(last), Some(next), false) = (kept.last(), line.get(i + 1), step.main) {
            if changes(last.at, next.at) <= 2 {
                continue;
            }
        }
        kept.push(*step);
    }
    kept
}

/// Gives each slice's length (one) to its voxels in proportion to their own lengths.
fn share_slices(mut steps: Vec<Step>) -> Vec<Step> {
    let mut start = 0;
    while start < steps.len() {
        let slice = steps[start].at[0];
        let end = start + steps[start..].iter().take_while(|s| s.at[0] == slice).count();
        let total: f64 = steps[start..end].iter().map(|s| s.length).sum();
        for s in &mut steps[start..end] {
            s.length /= total;
        }
        start = end;
    }
    steps
}

#[cfg(test)]
mod tests {
    use super::*;

    fn directions() -> Vec<DVec3> {
        let mut out = vec![
            DVec3::X,
            DVec3::NEG_Z,
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::new(-1.0, 0.5, 0.25),
            DVec3::new(0.3, -0.9, 0.45),
            DVec3::new(0.2, 0.1, -0.7),
        ];
        let mut state = 11u64;
        let mut unit = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for _ in 0..40 {
            out.push(DVec3::new(unit(), unit(), unit()));
        }
        out
    }

    fn all(dir: DVec3, n: usize) -> [RayTemplate; 3] {
        [Connectivity::TwentySix, Connectivity::Eighteen, Connectivity::Six]
            .map(|c| RayTemplate::new(dir, n, c, 1.0))
    }

    #[test]
    fn twenty_six_has_one_voxel_per_slice_on_the_nearest_centres() {
        for dir in directions() {
            let n = 23;
            let [t, _, _] = all(dir, n);
            assert_eq!(t.offsets.len(), n, "{dir}");
            let sense = if t.forward { 1 } else { -1 };
            let run = dir / dir[t.axis].abs();
            for (s, o) in t.offsets.iter().enumerate() {
                assert_eq!(o[t.axis], sense * s as i32);
                // The nearest voxel to the continuous ray in the slice (ties either way).
                for l in t.lateral {
                    let exact = s as f64 * run[l];
                    assert!((o[l] as f64 - exact).abs() <= 0.5 + 1e-12, "{dir} slice {s}");
                }
            }
            assert!(t.weights.iter().all(|&w| w == 1.0));
        }
    }

    #[test]
    fn connectivity_of_the_three_templates() {
        for dir in directions() {
            for (t, most) in all(dir, 31).iter().zip([3, 2, 1]) {
                for w in t.offsets.windows(2) {
                    let c = changes(w[0], w[1]);
                    // Successive voxels are neighbours under the connectivity.
                    assert!((1..=most).contains(&c), "{dir}: {:?} → {:?} ({most})", w[0], w[1]);
                    if most == 1 {
                        assert_eq!(c, 1);
                    }
                }
                // Every slice is visited, in order, and no voxel twice.
                let mut seen = std::collections::HashSet::new();
                assert!(t.offsets.iter().all(|o| seen.insert(*o)));
                let slices: Vec<i32> = t.offsets.iter().map(|o| o[t.axis].abs()).collect();
                assert!(slices.windows(2).all(|w| w[1] == w[0] || w[1] == w[0] + 1));
                assert_eq!(*slices.last().unwrap(), 30);
                // The lengths sum to one slice per slice.
                let total: f64 = t.weights.iter().map(|&w| w as f64).sum();
                assert!((total - 31.0).abs() < 1e-4, "{dir}: {total}");
            }
        }
    }

    #[test]
    fn finer_templates_contain_the_coarser_ones() {
        for dir in directions() {
            let [t26, t18, t6] = all(dir, 19);
            let contains = |big: &RayTemplate, small: &RayTemplate| {
                small.offsets.iter().all(|o| big.offsets.contains(o))
            };
            assert!(contains(&t18, &t26) && contains(&t6, &t18), "{dir}");
        }
    }

    #[test]
    fn a_diagonal_view_inserts_voxels() {
        // (1, 1, 1): every 26-step changes all three coordinates.
        let [t26, t18, t6] = all(DVec3::ONE, 4);
        assert_eq!(t26.offsets, vec![[0, 0, 0], [1, 1, 1], [2, 2, 2], [3, 3, 3]]);
        assert_eq!(t18.offsets.len(), 4 + 3);
        assert_eq!(t6.offsets.len(), 4 + 3 * 2);
        // The crossings are simultaneous: the voxels in between stand for no length.
        assert_eq!(t6.weights.iter().filter(|&&w| w == 0.0).count(), 6);
    }

    #[test]
    fn scale_of_the_weights_is_the_slice_length_in_steps() {
        let t = RayTemplate::new(DVec3::new(0.3, 1.0, 0.2), 5, Connectivity::TwentySix, 2.5);
        assert_eq!((t.axis, t.forward, t.lateral), (1, true, [0, 2]));
        assert!(t.weights.iter().all(|&w| w == 2.5));
    }
}
