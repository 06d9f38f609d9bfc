//! The eight-lane kernel: post-classified front-to-back DVR with trilinear reconstruction,
//! optional Blinn–Phong shading and empty-space skipping, in AVX2.
//!
//! Every lane performs the scalar path's floating-point operations in the scalar path's
//! order — `a + (b − a)·t` as a subtraction, a multiplication and an addition, never a fused
//! multiply-add; positions as `start + step·i`; the same clamps, truncations and table
//! lookups — so each pixel is bitwise the one [`super::super::raycast`] computes. Gathers
//! replace the scalar loads: one 32-bit gather fetches the two voxels of a cell edge along x
//! (four bytes around the pair for u8, the pair itself for u16).
//!
//! # Safety
//! The functions here use AVX2 and must only run where the CPU has it: the two entry points
//! take a [`super::Kernel`] or [`super::RunExtremum`], which hold an [`Avx2`] that only
//! `Avx2::detect` makes. Every gather reads inside the voxel slice or the
//! table it is given: the indices come from coordinates clamped into the grid (or, for the
//! gradient, from lanes tested to lie at least one voxel inside it), as each gather's
//! comment says.
#![allow(unsafe_code)]

use std::arch::x86_64::*;

use glam::Vec3;

use super::{Avx2, GridLanes, Kernel, LaneIn, LaneOut, LANES};
use crate::composite::Extreme;
use crate::volume::{FINE_CELL, FINE_MARGINS, MACROCELL};

/// A vector of eight f32.
type F = __m256;
/// A vector of eight i32 (also used as an all-ones / all-zeros lane mask).
type I = __m256i;

#[target_feature(enable = "avx2")]
#[inline]
fn splat(x: f32) -> F {
    _mm256_set1_ps(x)
}

/// Loads eight lanes of f32 from an array.
#[target_feature(enable = "avx2")]
#[inline]
fn load(a: &[f32; LANES]) -> F {
    // SAFETY: the array holds exactly eight f32.
    unsafe { _mm256_loadu_ps(a.as_ptr()) }
}

/// Stores eight lanes of f32 to an array.
#[target_feature(enable = "avx2")]
#[inline]
fn store(v: F) -> [f32; LANES] {
    let mut a = [0.0f32; LANES];
    // SAFETY: the array holds exactly eight f32.
    unsafe { _mm256_storeu_ps(a.as_mut_ptr(), v) };
    a
}

/// Stores eight lanes of i32 to an array.
#[target_feature(enable = "avx2")]
#[inline]
fn store_i(v: I) -> [i32; LANES] {
    let mut a = [0i32; LANES];
    // SAFETY: the array holds exactly eight i32.
    unsafe { _mm256_storeu_si256(a.as_mut_ptr().cast(), v) };
    a
}

/// `a + (b − a)·t`, as the scalar lerps compute it.
#[target_feature(enable = "avx2")]
#[inline]
fn lerp(a: F, b: F, t: F) -> F {
    _mm256_add_ps(a, _mm256_mul_ps(_mm256_sub_ps(b, a), t))
}

/// The trilinear blend of eight corner values `c[dz][dy][dx]`, in the scalar order.
#[target_feature(enable = "avx2")]
#[inline]
fn blend(c: [[[F; 2]; 2]; 2], fx: F, fy: F, fz: F) -> F {
    let c00 = lerp(c[0][0][0], c[0][0][1], fx);
    let c10 = lerp(c[0][1][0], c[0][1][1], fx);
    let c01 = lerp(c[1][0][0], c[1][0][1], fx);
    let c11 = lerp(c[1][1][0], c[1][1][1], fx);
    lerp(lerp(c00, c10, fy), lerp(c01, c11, fy), fz)
}

/// How the kernel reads voxels of one type.
trait Lanes: Copy {
    /// Voxels `row` and `row + 1` of each lane, as f32. Every lane must satisfy
    /// `0 ≤ row` and `row + 1 < len`; `row ≥ 2` holds for every lane unless `low` is true.
    ///
    /// # Safety
    /// AVX2 present; `data` points to `len` voxels with the conditions above.
    unsafe fn pair(data: *const u8, row: I, low: bool) -> (F, F);
    /// Voxels `row − 1 … row + 2` of each lane, as f32. Every lane must satisfy `row ≥ 1`
    /// and `row + 2 < len`.
    ///
    /// # Safety
    /// AVX2 present; `data` points to `len` voxels with the conditions above.
    unsafe fn quad(data: *const u8, row: I) -> [F; 4];
}

#[derive(Clone, Copy)]
struct U8;
#[derive(Clone, Copy)]
struct U16;

impl Lanes for U8 {
    #[inline(always)]
    unsafe fn pair(data: *const u8, row: I, low: bool) -> (F, F) {
        // SAFETY (for the whole body): AVX2 per the contract. The four bytes read per lane
        // start at max(row − 2, 0) and end at row + 1 < len (or at 3 < len when row < 2:
        // the grid has at least 2×2×2 voxels).
        unsafe {
            let bytes = _mm256_set1_epi32(0xff);
            let g = if low {
                let start = _mm256_max_epi32(
                    _mm256_sub_epi32(row, _mm256_set1_epi32(2)),
                    _mm256_setzero_si256(),
                );
                let shift = _mm256_slli_epi32(_mm256_sub_epi32(row, start), 3);
                _mm256_srlv_epi32(_mm256_i32gather_epi32::<1>(data.cast(), start), shift)
            } else {
                let start = _mm256_sub_epi32(row, _mm256_set1_epi32(2));
                _mm256_srli_epi32(_mm256_i32gather_epi32::<1>(data.cast(), start), 16)
            };
            let a = _mm256_cvtepi32_ps(_mm256_and_si256(g, bytes));
            let b = _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32(g, 8), bytes));
            (a, b)
        }
    }

    #[inline(always)]
    unsafe fn quad(data: *const u8, row: I) -> [F; 4] {
        // SAFETY: AVX2 per the contract; bytes row − 1 … row + 2 are inside per the contract.
        unsafe {
            let bytes = _mm256_set1_epi32(0xff);
            let start = _mm256_sub_epi32(row, _mm256_set1_epi32(1));
            let g = _mm256_i32gather_epi32::<1>(data.cast(), start);
            let byte = |s: i32| match s {
                0 => _mm256_cvtepi32_ps(_mm256_and_si256(g, bytes)),
                1 => _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32(g, 8), bytes)),
                2 => _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32(g, 16), bytes)),
                _ => _mm256_cvtepi32_ps(_mm256_srli_epi32(g, 24)),
            };
            [byte(0), byte(1), byte(2), byte(3)]
        }
    }
}

impl Lanes for U16 {
    #[inline(always)]
    unsafe fn pair(data: *const u8, row: I, _low: bool) -> (F, F) {
        // SAFETY: AVX2 per the contract; the two u16 at row and row + 1 < len are inside.
        unsafe {
            let g = _mm256_i32gather_epi32::<2>(data.cast(), row);
            let a = _mm256_cvtepi32_ps(_mm256_and_si256(g, _mm256_set1_epi32(0xffff)));
            let b = _mm256_cvtepi32_ps(_mm256_srli_epi32(g, 16));
            (a, b)
        }
    }

    #[inline(always)]
    unsafe fn quad(data: *const u8, row: I) -> [F; 4] {
        // SAFETY: pairs at row − 1 (≥ 0) and row + 1 (row + 2 < len) per the contract.
        unsafe {
            let (a, b) = Self::pair(data, _mm256_sub_epi32(row, _mm256_set1_epi32(1)), true);
            let (c, d) = Self::pair(data, _mm256_add_epi32(row, _mm256_set1_epi32(1)), true);
            [a, b, c, d]
        }
    }
}

/// Traces up to eight rays; lanes with `count == 0` are padding.
pub(super) fn trace(kernel: &Kernel<'_>, lanes: &[LaneIn; LANES]) -> [LaneOut; LANES] {
    let _: Avx2 = kernel.avx2;
    // SAFETY: AVX2 is present (the kernel holds the proof); the voxel slice matches the
    // kernel's dims.
    unsafe {
        match kernel.voxels {
            super::Voxels::U8(d) => trace_lanes::<U8>(kernel, d.as_ptr(), lanes),
            super::Voxels::U16(d) => trace_lanes::<U16>(kernel, d.as_ptr().cast(), lanes),
        }
    }
}

/// Per-lane inputs as vectors.
struct Rays {
    start: [F; 3],
    step: [F; 3],
    light: [F; 3],
    /// `1 / |step|` per axis, for the block runs.
    inverse: [F; 3],
    count: I,
    /// A brick's lanes: each lane's first index on the whole lattice, and the offset of
    /// the brick's voxels ([`super::LaneIn::first`]).
    window: Option<(F, [F; 3])>,
}

/// # Safety
/// AVX2 present; `data` points to the kernel's voxels (`dims` of them, of type `L`).
#[target_feature(enable = "avx2")]
unsafe fn trace_lanes<L: Lanes>(
    kernel: &Kernel<'_>,
    data: *const u8,
    lanes: &[LaneIn; LANES],
) -> [LaneOut; LANES] {
    let column = |f: &dyn Fn(&LaneIn) -> f32| load(&std::array::from_fn(|l| f(&lanes[l])));
    let step = [column(&|l| l.step.x), column(&|l| l.step.y), column(&|l| l.step.z)];
    let rays = Rays {
        start: [column(&|l| l.start.x), column(&|l| l.start.y), column(&|l| l.start.z)],
        inverse: step.map(|d| _mm256_div_ps(splat(1.0), _mm256_andnot_ps(splat(-0.0), d))),
        step,
        light: [column(&|l| l.light.x), column(&|l| l.light.y), column(&|l| l.light.z)],
        window: kernel
            .offset
            .map(|o| (column(&|l| l.first as f32), [0, 1, 2].map(|a| splat(o[a])))),
        // SAFETY: the array holds exactly eight i32.
        count: unsafe {
            _mm256_loadu_si256(
                std::array::from_fn::<i32, LANES, _>(|l| lanes[l].count as i32).as_ptr().cast(),
            )
        },
    };
    let counts: [u32; LANES] = std::array::from_fn(|l| lanes[l].count);
    let max_count = counts.iter().copied().max().unwrap_or(0);

    // Lanes that stopped early (and padding, which never starts).
    let done = _mm256_cmpeq_epi32(rays.count, _mm256_setzero_si256());
    let zero = _mm256_setzero_si256();
    let mut st = Steps {
        color: [_mm256_setzero_ps(); 3],
        alpha: _mm256_setzero_ps(),
        taken: zero,
        skipped: zero,
        done,
    };
    // (A brick's lanes march together only where they start at one index of the lattice.)
    let first = lanes.iter().find(|l| l.count > 0).map_or(0, |l| l.first);
    let one_start = lanes.iter().all(|l| l.count == 0 || l.first == first);
    let together = kernel
        .skip
        .as_ref()
        .filter(|_| one_start)
        .and_then(|g| Some((g, together(lanes, max_count)?)));
    // SAFETY (both): AVX2 present and `data` as the contract says.
    match together {
        Some((grid, (lead, level))) => unsafe {
            let seen = &grid.fine[level];
            march_together::<L>(kernel, data, &rays, grid, seen, &lead, max_count, &mut st)
        },
        None => unsafe { march_apart::<L>(kernel, data, &rays, max_count, &mut st) },
    }
    let Steps { color, alpha, taken, skipped, done } = st;
    let (r, g, b, a) = (store(color[0]), store(color[1]), store(color[2]), store(alpha));
    let (taken, done, skipped) = (store_i(taken), store_i(done), store_i(skipped));
    std::array::from_fn(|l| LaneOut {
        color: Vec3::new(r[l], g[l], b[l]),
        alpha: a[l],
        samples: taken[l] as u64,
        skipped: skipped[l] as u64,
        terminated: lanes[l].count > 0 && done[l] != 0,
    })
}

/// How a packet can march together: a leading ray — the centre of the running lanes'
/// bounds on their starts and on their steps — and the narrowest level of
/// [`FINE_MARGINS`] that holds, per axis and with room for rounding, every lane's sample
/// of any index within the margin of the leader's: `|Δstart| + n·|Δstep|` over the
/// packet's `n` samples. `None` when no margin is wide enough (or no lane runs).
fn together(lanes: &[LaneIn; LANES], max_count: u32) -> Option<(LaneIn, usize)> {
    if max_count == 0 {
        return None;
    }
    let live = || lanes.iter().filter(|l| l.count > 0);
    let bounds = |f: fn(&LaneIn) -> Vec3| {
        live()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), l| (lo.min(f(l)), hi.max(f(l))))
    };
    let ((s0, s1), (d0, d1)) = (bounds(|l| l.start), bounds(|l| l.step));
    let lead = LaneIn {
        start: (s0 + s1) * 0.5,
        step: (d0 + d1) * 0.5,
        count: max_count,
        first: live().next().map_or(0, |l| l.first),
        light: Vec3::ZERO,
    };
    // (A brick's lanes share their first index: their positions reach index first + n.)
    let n = (lead.first + max_count) as f32;
    let reach = live()
        .map(|l| ((l.start - lead.start).abs() + (l.step - lead.step).abs() * n).max_element())
        .fold(0.0f32, f32::max);
    // Below the margin m: the cells' lower corners then differ by at most m per axis, so
    // each lane's cell reads voxels within m of the leader's block. (The leader's samples
    // may leave the grid: clamped, as the lanes' are, they stay as close.)
    let level = FINE_MARGINS.iter().position(|&m| reach <= m as f32 - 1e-2)?;
    Some((lead, level))
}

/// The leading ray of a packet marched together, in AVX2 lanes, with the fine grid's bounds.
struct Lead<'a> {
    start: [F; 3],
    step: [F; 3],
    /// A brick's packet: the lanes' common first index (in every vector lane: they are the
    /// leader's consecutive samples) and the brick's offset.
    window: Option<(F, [F; 3])>,
    hi: [F; 3],
    cell_hi: [I; 3],
    last_block: [I; 3],
    /// Blocks per row and per slice of the fine grid.
    rows: [I; 2],
    /// Per fine block, non-zero where the packet can see it (padded, see `SkipLanes::fine`).
    seen: &'a [u8],
}

impl<'a> Lead<'a> {
    #[target_feature(enable = "avx2")]
    fn new(
        grid: &super::SkipLanes,
        seen: &'a [u8],
        lane: &LaneIn,
        window: Option<(F, [F; 3])>,
    ) -> Self {
        let [dx, dy, _] = grid.fine_dims.map(|n| n as i32);
        Lead {
            start: [0, 1, 2].map(|a| splat(lane.start[a])),
            step: [0, 1, 2].map(|a| splat(lane.step[a])),
            window,
            hi: grid.hi.map(|h| splat(h)),
            cell_hi: grid.cell_hi.map(|c| _mm256_set1_epi32(c)),
            last_block: grid.fine_dims.map(|n| _mm256_set1_epi32(n as i32 - 1)),
            rows: [_mm256_set1_epi32(dx), _mm256_set1_epi32(dx * dy)],
            seen,
        }
    }

    /// Bit k set where the fine block of the leader's sample `s + k` (`k < 8`, its
    /// position computed as the lanes compute theirs, clamped as they are) is one the
    /// packet can see.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn seen8(&self, s: u32) -> u32 {
        const SHIFT: i32 = FINE_CELL.trailing_zeros() as i32;
        const _: () = assert!(FINE_CELL.is_power_of_two());
        let zero = _mm256_setzero_ps();
        let index = _mm256_add_epi32(
            _mm256_set1_epi32(s as i32),
            _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
        );
        let t = _mm256_cvtepi32_ps(index);
        let t = match &self.window {
            Some((first, _)) => _mm256_add_ps(t, *first),
            None => t,
        };
        let b = [0, 1, 2].map(|a| {
            let p = _mm256_add_ps(self.start[a], _mm256_mul_ps(self.step[a], t));
            let p = match &self.window {
                Some((_, offset)) => _mm256_sub_ps(p, offset[a]),
                None => p,
            };
            let x = _mm256_min_ps(_mm256_max_ps(p, zero), self.hi[a]);
            let cell = _mm256_min_epi32(_mm256_cvttps_epi32(x), self.cell_hi[a]);
            _mm256_min_epi32(_mm256_srli_epi32::<SHIFT>(cell), self.last_block[a])
        });
        let block = _mm256_add_epi32(
            b[0],
            _mm256_add_epi32(
                _mm256_mullo_epi32(b[1], self.rows[0]),
                _mm256_mullo_epi32(b[2], self.rows[1]),
            ),
        );
        // SAFETY: every block coordinate is clamped to the grid, so each lane reads bytes
        // block … block + 3 of a table that holds one byte per block and three more.
        let g = unsafe { _mm256_i32gather_epi32::<1>(self.seen.as_ptr().cast(), block) };
        let seen = _mm256_and_si256(g, _mm256_set1_epi32(0xff));
        let unseen = _mm256_cmpeq_epi32(seen, _mm256_setzero_si256());
        !(_mm256_movemask_ps(_mm256_castsi256_ps(unseen)) as u32) & 0xff
    }
}

/// The lanes' samples, skipping by the leader's fine blocks ([`together`]; `seen`, their
/// visibility at the packet's margin), sample by sample in windows of 32: where the
/// leader's sample lies in a block the packet cannot see, widened by the margin, every
/// lane's sample of the same index would add an exact zero.
///
/// # Safety
/// AVX2 present; `data` as for [`trace_lanes`].
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn march_together<L: Lanes>(
    kernel: &Kernel<'_>,
    data: *const u8,
    rays: &Rays,
    grid: &super::SkipLanes,
    seen: &[u8],
    lead: &LaneIn,
    max_count: u32,
    st: &mut Steps,
) {
    const WINDOW: u32 = 32;
    let window = rays.window.as_ref().map(|(_, offset)| (splat(lead.first as f32), *offset));
    let lead = Lead::new(grid, seen, lead, window);
    let mut s = 0u32;
    while s < max_count {
        let window = (max_count - s).min(WINDOW);
        let seen = (0..WINDOW / 8).fold(0u32, |m, w| m | (lead.seen8(s + 8 * w) << (8 * w)));
        let seen = if window < WINDOW { seen & ((1 << window) - 1) } else { seen };
        let (base, end) = (s, s + window);
        while s < end {
            let here = _mm256_set1_epi32(s as i32);
            let mut running = _mm256_andnot_si256(st.done, _mm256_cmpgt_epi32(rays.count, here));
            if _mm256_testz_si256(running, running) == 1 {
                return;
            }
            let bits = seen >> (s - base);
            let unseen = bits.trailing_zeros().min(end - s);
            if unseen > 0 {
                // Each running lane skips to the end of its segment at most.
                let left = _mm256_sub_epi32(rays.count, here);
                let leap = _mm256_min_epi32(_mm256_set1_epi32(unseen as i32), left);
                st.skipped = _mm256_add_epi32(st.skipped, _mm256_and_si256(running, leap));
                s += unseen;
                continue;
            }
            let run_end = s + (!bits).trailing_zeros().min(end - s);
            while s < run_end {
                // SAFETY (each): AVX2 present and `data` as the contract says.
                s += if s + 4 <= run_end {
                    unsafe { steps::<L, 4>(kernel, data, rays, s, running, st) }
                } else if s + 2 <= run_end {
                    unsafe { steps::<L, 2>(kernel, data, rays, s, running, st) }
                } else {
                    unsafe { steps::<L, 1>(kernel, data, rays, s, running, st) }
                };
                let here = _mm256_set1_epi32(s as i32);
                running = _mm256_andnot_si256(st.done, _mm256_cmpgt_epi32(rays.count, here));
                if _mm256_testz_si256(running, running) == 1 {
                    return;
                }
            }
        }
    }
}

/// The lanes' samples, each lane skipping by its own blocks ([`block_runs`]): the packet
/// leaps when no running lane is in a block it can see.
///
/// # Safety
/// AVX2 present; `data` as for [`trace_lanes`].
#[target_feature(enable = "avx2")]
unsafe fn march_apart<L: Lanes>(
    kernel: &Kernel<'_>,
    data: *const u8,
    rays: &Rays,
    max_count: u32,
    st: &mut Steps,
) {
    // Skipping: the sample index at which each lane must look up its block again, and
    // whether its current block is visible (a mask).
    let mut next = _mm256_setzero_si256();
    let mut visible = _mm256_setzero_si256();
    let mut s = 0u32;
    while s < max_count {
        let here = _mm256_set1_epi32(s as i32);
        let running = _mm256_andnot_si256(st.done, _mm256_cmpgt_epi32(rays.count, here));
        if _mm256_testz_si256(running, running) == 1 {
            break;
        }
        if let Some(grid) = &kernel.skip {
            // Lanes that reached the end of their block's run look up the next block.
            let stale = _mm256_and_si256(
                running,
                _mm256_cmpgt_epi32(_mm256_add_epi32(here, _mm256_set1_epi32(1)), next),
            );
            if _mm256_testz_si256(stale, stale) == 0 {
                let (run, seen) = block_runs(grid, rays, s);
                next = _mm256_blendv_epi8(next, _mm256_add_epi32(here, run), stale);
                visible = _mm256_blendv_epi8(visible, seen, stale);
            }
            let seen = _mm256_and_si256(visible, running);
            if _mm256_testz_si256(seen, seen) == 1 {
                // Every running lane is in a block it cannot see: leap together to where
                // the first of them leaves its block.
                let ends = store_i(_mm256_blendv_epi8(_mm256_set1_epi32(i32::MAX), next, running));
                let end = ends.iter().copied().min().unwrap_or(i32::MAX) as u32;
                let leap = _mm256_and_si256(running, _mm256_set1_epi32((end - s) as i32));
                st.skipped = _mm256_add_epi32(st.skipped, leap);
                s = end;
                continue;
            }
        }
        // Several samples at once where the later ones need no block decision: all the
        // values are read before any is composited, so their gathers overlap. (Each later
        // sample runs with the lanes still running after the one before, as one step at a
        // time would.)
        let fits = |n: u32| {
            s + n <= max_count
                && match &kernel.skip {
                    None => true,
                    Some(_) => {
                        let last = _mm256_set1_epi32((s + n) as i32);
                        let stale = _mm256_and_si256(running, _mm256_cmpgt_epi32(last, next));
                        _mm256_testz_si256(stale, stale) == 1
                    }
                }
        };
        // SAFETY (each): AVX2 present and `data` as the contract says.
        let n = if fits(4) {
            unsafe { steps::<L, 4>(kernel, data, rays, s, running, st) }
        } else if fits(2) {
            unsafe { steps::<L, 2>(kernel, data, rays, s, running, st) }
        } else {
            unsafe { steps::<L, 1>(kernel, data, rays, s, running, st) }
        };
        s += n;
    }
}

/// [`super::super::skip::SkipGrid::block`] and `samples_inside` for every lane at sample `s`:
/// how many samples from `s` on stay in the lane's block (at least 1, at most to the end of
/// its segment), and whether the block is visible (a mask).
#[target_feature(enable = "avx2")]
#[inline]
fn block_runs(grid: &super::SkipLanes, rays: &Rays, s: u32) -> (I, I) {
    const SHIFT: u32 = MACROCELL.trailing_zeros();
    const _: () = assert!(MACROCELL.is_power_of_two());
    let zero = _mm256_setzero_ps();
    let p = position(rays, s);
    let c = [0, 1, 2].map(|a| {
        let x = _mm256_min_ps(_mm256_max_ps(p[a], zero), splat(grid.hi[a]));
        let cell = _mm256_min_epi32(_mm256_cvttps_epi32(x), _mm256_set1_epi32(grid.cell_hi[a]));
        _mm256_min_epi32(
            _mm256_srli_epi32::<{ SHIFT as i32 }>(cell),
            _mm256_set1_epi32(grid.dims[a] - 1),
        )
    });
    let index = _mm256_add_epi32(
        c[0],
        _mm256_mullo_epi32(
            _mm256_set1_epi32(grid.dims[0]),
            _mm256_add_epi32(c[1], _mm256_mullo_epi32(_mm256_set1_epi32(grid.dims[1]), c[2])),
        ),
    );
    // SAFETY: each block coordinate is clamped to 0 ..= dims − 1, so the index is inside the
    // table of dims[0]·dims[1]·dims[2] entries.
    let seen = unsafe { _mm256_i32gather_epi32::<4>(grid.visible.as_ptr(), index) };
    // The samples that stay a thousandth of a voxel inside the exit face, per axis. (Times
    // the reciprocal rather than over |d|: the two differ by a rounding, some 10⁻⁶ voxel at
    // most over a block, far inside the thousandth kept from the face.)
    let mut k = splat(f32::INFINITY);
    for a in 0..3 {
        let d = rays.step[a];
        let ad = _mm256_andnot_ps(splat(-0.0), d);
        let lo = _mm256_cvtepi32_ps(_mm256_mullo_epi32(c[a], _mm256_set1_epi32(MACROCELL as i32)));
        let ahead = _mm256_sub_ps(_mm256_add_ps(lo, splat(MACROCELL as f32)), p[a]);
        let behind = _mm256_sub_ps(p[a], lo);
        let dist = _mm256_blendv_ps(behind, ahead, _mm256_cmp_ps::<_CMP_GT_OQ>(d, zero));
        let ka = _mm256_mul_ps(_mm256_sub_ps(dist, splat(1e-3)), rays.inverse[a]);
        let moving = _mm256_cmp_ps::<_CMP_GE_OQ>(ad, splat(1e-12));
        k = _mm256_min_ps(k, _mm256_blendv_ps(splat(f32::INFINITY), ka, moving));
    }
    let k = _mm256_min_ps(_mm256_max_ps(k, zero), splat((1u32 << 30) as f32));
    let left = _mm256_sub_epi32(rays.count, _mm256_set1_epi32(s as i32 + 1));
    let run =
        _mm256_add_epi32(_mm256_min_epi32(_mm256_cvttps_epi32(k), left), _mm256_set1_epi32(1));
    (run, seen)
}

/// What the samples of a packet accumulate.
struct Steps {
    color: [F; 3],
    alpha: F,
    taken: I,
    skipped: I,
    done: I,
}

/// `N` consecutive samples from index `s` of the `running` lanes: the values first, then
/// each composited in order. Returns `N`.
///
/// # Safety
/// AVX2 present; `data` as for [`trace_lanes`].
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn steps<L: Lanes, const N: usize>(
    kernel: &Kernel<'_>,
    data: *const u8,
    rays: &Rays,
    s: u32,
    running: I,
    st: &mut Steps,
) -> u32 {
    let p: [[F; 3]; N] = std::array::from_fn(|k| position(rays, s + k as u32));
    // SAFETY: AVX2 present; `data` as the contract says.
    let v: [F; N] = std::array::from_fn(|k| unsafe { trilinear::<L>(&kernel.grid, data, &p[k]) });
    let threshold = splat(kernel.threshold);
    let mut running = running;
    for k in 0..N {
        if k > 0 {
            let here = _mm256_set1_epi32((s + k as u32) as i32);
            running = _mm256_andnot_si256(st.done, _mm256_cmpgt_epi32(rays.count, here));
        }
        // SAFETY: as above.
        unsafe {
            composite::<L>(kernel, data, rays, &p[k], v[k], running, &mut st.color, &mut st.alpha)
        };
        st.taken = _mm256_sub_epi32(st.taken, running);
        let full = _mm256_cmp_ps::<_CMP_GE_OQ>(st.alpha, threshold);
        st.done = _mm256_or_si256(st.done, _mm256_castps_si256(full));
    }
    N as u32
}

/// The lanes' sample positions at index `s`: `start + step·s`, or a brick's
/// `start + step·(first + s) − offset` (the index sum exact below 2²⁴, as the scalar
/// path's).
#[target_feature(enable = "avx2")]
#[inline]
fn position(rays: &Rays, s: u32) -> [F; 3] {
    let t = splat(s as f32);
    match &rays.window {
        None => [0, 1, 2].map(|a| _mm256_add_ps(rays.start[a], _mm256_mul_ps(rays.step[a], t))),
        Some((first, offset)) => {
            let t = _mm256_add_ps(t, *first);
            [0, 1, 2].map(|a| {
                let p = _mm256_add_ps(rays.start[a], _mm256_mul_ps(rays.step[a], t));
                _mm256_sub_ps(p, offset[a])
            })
        }
    }
}

/// The sample of `value` at `p` for every `active` lane: classify, shade, composite.
///
/// # Safety
/// AVX2 present; `data` as for [`trace_lanes`].
#[target_feature(enable = "avx2")]
#[inline]
#[allow(clippy::too_many_arguments)]
unsafe fn composite<L: Lanes>(
    kernel: &Kernel<'_>,
    data: *const u8,
    rays: &Rays,
    p: &[F; 3],
    value: F,
    active: I,
    color: &mut [F; 3],
    alpha: &mut F,
) {
    let zero = _mm256_setzero_ps();

    // Classification: TransferLut::lookup.
    let lut = &kernel.lut;
    let xl = _mm256_min_ps(
        _mm256_max_ps(_mm256_mul_ps(_mm256_sub_ps(value, splat(lut.lo)), splat(lut.scale)), zero),
        splat(lut.top),
    );
    // Lanes whose two table entries are both outside the visible ones have opacity exactly
    // 0; when no lane is left, the table is not read.
    let outside = _mm256_or_ps(
        _mm256_cmp_ps::<_CMP_LT_OQ>(xl, splat(lut.visible_entries[0])),
        _mm256_cmp_ps::<_CMP_GE_OQ>(xl, splat(lut.visible_entries[1])),
    );
    let candidates = _mm256_andnot_si256(_mm256_castps_si256(outside), active);
    if _mm256_testz_si256(candidates, candidates) == 1 {
        return;
    }
    // The precomputed normal's factors, read before the table so that the two dependent
    // gathers (index, then factors) overlap with the classification's.
    // SAFETY: AVX2 present; the indices and table as NormalLanes says.
    let factors = kernel.normals.as_ref().map(|n| unsafe { nearest_shading(&kernel.grid, n, p) });
    let entry = _mm256_cvttps_epi32(xl);
    let frac = _mm256_sub_ps(xl, _mm256_cvtepi32_ps(entry));
    // SAFETY: entry is in 0 ..= top, as `rgba_pairs` needs.
    let [r, g, b, opacity] = unsafe { rgba_pairs(lut, entry) }.map(|[a, b]| lerp(a, b, frac));
    let visible =
        _mm256_and_si256(active, _mm256_castps_si256(_mm256_cmp_ps::<_CMP_GT_OQ>(opacity, zero)));
    if _mm256_testz_si256(visible, visible) == 1 {
        return;
    }
    let mut rgb = [r, g, b];

    if let Some([a, s]) = factors {
        for c in &mut rgb {
            *c = _mm256_add_ps(_mm256_mul_ps(*c, a), s);
        }
    } else if let Some(shading) = &kernel.shading {
        // SAFETY: AVX2 present; `data` as for trace_lanes.
        let axis = unsafe { axis_gradient::<L>(kernel, data, p, visible) };
        // WorldGradient::at: the matrix's columns times the components, in glam's order.
        let m = &shading.world;
        let world = [0, 1, 2].map(|r| {
            let col = |c: usize| splat(m.col(c)[r]);
            _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(col(0), axis[0]), _mm256_mul_ps(col(1), axis[1])),
                _mm256_mul_ps(col(2), axis[2]),
            )
        });
        let dot3 = |a: &[F; 3], b: &[F; 3]| {
            _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(a[0], b[0]), _mm256_mul_ps(a[1], b[1])),
                _mm256_mul_ps(a[2], b[2]),
            )
        };
        let magnitude = _mm256_sqrt_ps(dot3(&world, &world));
        let lit = _mm256_cmp_ps::<_CMP_GT_OQ>(magnitude, splat(shading.min_gradient));
        if _mm256_movemask_ps(_mm256_and_ps(lit, _mm256_castsi256_ps(visible))) != 0 {
            let normal = world.map(|c| _mm256_div_ps(c, magnitude));
            // BlinnPhong::shade: |N·L|, the specular power, then rgb·(ka + kd·|N·L|) + ks·spec.
            let sign = splat(-0.0);
            let n_dot_l = _mm256_andnot_ps(sign, dot3(&normal, &rays.light));
            let phong = &shading.phong;
            let specular =
                if phong.specular > 0.0 { power(n_dot_l, phong.shininess) } else { zero };
            let factor =
                _mm256_add_ps(splat(phong.ambient), _mm256_mul_ps(splat(phong.diffuse), n_dot_l));
            let highlight = _mm256_mul_ps(splat(phong.specular), specular);
            for c in &mut rgb {
                let shaded = _mm256_add_ps(_mm256_mul_ps(*c, factor), highlight);
                *c = _mm256_blendv_ps(*c, shaded, lit);
            }
        }
    }

    // FrontToBack::add, for the visible lanes only.
    let w = _mm256_and_ps(
        _mm256_mul_ps(_mm256_sub_ps(splat(1.0), *alpha), opacity),
        _mm256_castsi256_ps(visible),
    );
    for (acc, c) in color.iter_mut().zip(rgb) {
        *acc = _mm256_add_ps(*acc, _mm256_mul_ps(w, c));
    }
    *alpha = _mm256_add_ps(*alpha, w);
}

/// Each lane's table entries `entry` and `entry + 1`, channel by channel: one 32-byte row
/// read per lane (the two RGBA entries side by side) and an 8×8 transpose, in place of two
/// gathers per channel.
///
/// # Safety
/// AVX2 present; every lane's entry in `0 ..= top` (the table holds `top + 2` entries).
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn rgba_pairs(lut: &super::LutLanes, entry: I) -> [[F; 2]; 4] {
    let at = store_i(entry);
    let table = lut.rgba.as_ptr();
    // SAFETY: entry + 1 ≤ top + 1, the table's last entry, so the 8 floats are inside.
    let rows: [F; LANES] =
        std::array::from_fn(|l| unsafe { _mm256_loadu_ps(table.add(at[l] as usize).cast()) });
    // rows[l] = [r g b a | r′ g′ b′ a′] of lane l; transposed, channel c of the first entry
    // is element c of every lane, and of the second element c + 4.
    let lo = |a: F, b: F| _mm256_unpacklo_ps(a, b);
    let hi = |a: F, b: F| _mm256_unpackhi_ps(a, b);
    let t = [
        lo(rows[0], rows[1]),
        hi(rows[0], rows[1]),
        lo(rows[2], rows[3]),
        hi(rows[2], rows[3]),
        lo(rows[4], rows[5]),
        hi(rows[4], rows[5]),
        lo(rows[6], rows[7]),
        hi(rows[6], rows[7]),
    ];
    // u[q][c]: element c (and c + 4 in the high half) of lanes 0–3 (q = 0) or 4–7 (q = 1).
    let u = |q: usize| {
        let (a, b, c, d) = (t[4 * q], t[4 * q + 1], t[4 * q + 2], t[4 * q + 3]);
        [
            _mm256_shuffle_ps::<0b01_00_01_00>(a, c),
            _mm256_shuffle_ps::<0b11_10_11_10>(a, c),
            _mm256_shuffle_ps::<0b01_00_01_00>(b, d),
            _mm256_shuffle_ps::<0b11_10_11_10>(b, d),
        ]
    };
    let (u0, u1) = (u(0), u(1));
    std::array::from_fn(|c| {
        [_mm256_permute2f128_ps::<0x20>(u0[c], u1[c]), _mm256_permute2f128_ps::<0x31>(u0[c], u1[c])]
    })
}

/// The shading factors `[a, s]` of each lane's nearest voxel to `p` (clamped into the
/// grid) from the precomputed normals.
///
/// # Safety
/// AVX2 present; `normals.indices` holds one index per voxel of `g` and one spare, and the
/// table 2¹⁶ entries.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn nearest_shading(g: &GridLanes, normals: &super::NormalLanes<'_>, p: &[F; 3]) -> [F; 2] {
    let zero = _mm256_setzero_ps();
    // Rounded to the nearest voxel (ties to even) within the grid.
    let v = [0, 1, 2]
        .map(|a| _mm256_cvtps_epi32(_mm256_min_ps(_mm256_max_ps(p[a], zero), splat(g.hi[a]))));
    let index = _mm256_add_epi32(
        _mm256_add_epi32(v[0], _mm256_mullo_epi32(_mm256_set1_epi32(g.rows[1]), v[1])),
        _mm256_mullo_epi32(_mm256_set1_epi32(g.rows[2]), v[2]),
    );
    // SAFETY: the voxel is inside the grid, and the spare index after the last keeps the
    // 32-bit read inside; every u16 indexes the 2¹⁶-entry table.
    unsafe {
        let n = _mm256_and_si256(
            _mm256_i32gather_epi32::<2>(normals.indices.as_ptr().cast(), index),
            _mm256_set1_epi32(0xffff),
        );
        let e = _mm256_i32gather_epi32::<4>(normals.table.as_ptr().cast(), n);
        // PackedShadeTable::get: each 16-bit half as f32 (exact) times its step.
        let a = _mm256_cvtepi32_ps(_mm256_and_si256(e, _mm256_set1_epi32(0xffff)));
        let s = _mm256_cvtepi32_ps(_mm256_srli_epi32::<16>(e));
        [_mm256_mul_ps(a, splat(normals.scale[0])), _mm256_mul_ps(s, splat(normals.scale[1]))]
    }
}

/// Trilinear::value lane by lane at `p`.
///
/// # Safety
/// AVX2 present; `data` points to the grid's voxels, of type `L`.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn trilinear<L: Lanes>(g: &GridLanes, data: *const u8, p: &[F; 3]) -> F {
    let zero = _mm256_setzero_ps();
    let x = [0, 1, 2].map(|a| _mm256_min_ps(_mm256_max_ps(p[a], zero), splat(g.hi[a])));
    let cell = [0, 1, 2]
        .map(|a| _mm256_min_epi32(_mm256_cvttps_epi32(x[a]), _mm256_set1_epi32(g.cell_hi[a])));
    let f = [0, 1, 2].map(|a| _mm256_sub_ps(x[a], _mm256_cvtepi32_ps(cell[a])));
    let (sy, sz) = (_mm256_set1_epi32(g.rows[1]), _mm256_set1_epi32(g.rows[2]));
    let base = _mm256_add_epi32(
        _mm256_add_epi32(cell[0], _mm256_mullo_epi32(sy, cell[1])),
        _mm256_mullo_epi32(sz, cell[2]),
    );
    // SAFETY: the cell's lower corner is clamped to the grid with one voxel to spare on
    // every axis, so rows base … base + sy + sz and their x-neighbour are inside; only the
    // first row can start below 2.
    let (c000, c001) = unsafe { L::pair(data, base, true) };
    let (c010, c011) = unsafe { L::pair(data, _mm256_add_epi32(base, sy), false) };
    let (c100, c101) = unsafe { L::pair(data, _mm256_add_epi32(base, sz), false) };
    let (c110, c111) =
        unsafe { L::pair(data, _mm256_add_epi32(_mm256_add_epi32(base, sz), sy), false) };
    blend([[[c000, c001], [c010, c011]], [[c100, c101], [c110, c111]]], f[0], f[1], f[2])
}

/// The `extreme` of the trilinear samples `start + step·s` for `s` in
/// `first .. first + count` (`count ≥ 1`), eight at a time; each sample is bitwise the
/// scalar path's, and the extreme of a set does not depend on the order.
pub(super) fn run_extremum(
    runs: &super::RunExtremum<'_>,
    start: Vec3,
    step: Vec3,
    first: u32,
    count: u32,
    extreme: Extreme,
) -> f32 {
    assert!(count >= 1, "a run has at least one sample");
    let max = extreme == Extreme::Max;
    let _: Avx2 = runs.avx2;
    // SAFETY: AVX2 is present (`runs` holds the proof); the voxel slice matches the grid.
    unsafe {
        match runs.voxels {
            super::Voxels::U8(d) => {
                extremum::<U8>(&runs.grid, d.as_ptr(), start, step, first, count, max)
            }
            super::Voxels::U16(d) => {
                extremum::<U16>(&runs.grid, d.as_ptr().cast(), start, step, first, count, max)
            }
        }
    }
}

/// # Safety
/// AVX2 present; `data` points to the grid's voxels, of type `L`.
#[target_feature(enable = "avx2")]
unsafe fn extremum<L: Lanes>(
    g: &GridLanes,
    data: *const u8,
    start: Vec3,
    step: Vec3,
    first: u32,
    count: u32,
    max: bool,
) -> f32 {
    let last = first + count - 1;
    let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let mut best = splat(if max { f32::NEG_INFINITY } else { f32::INFINITY });
    let mut s = first;
    while s <= last {
        // Lanes past the run repeat its last sample (the extreme is unchanged).
        let index = _mm256_min_epi32(
            _mm256_add_epi32(_mm256_set1_epi32(s as i32), lanes),
            _mm256_set1_epi32(last as i32),
        );
        let t = _mm256_cvtepi32_ps(index);
        let p = [0, 1, 2].map(|a| _mm256_add_ps(splat(start[a]), _mm256_mul_ps(splat(step[a]), t)));
        // SAFETY: as the contract says.
        let v = unsafe { trilinear::<L>(g, data, &p) };
        best = if max { _mm256_max_ps(best, v) } else { _mm256_min_ps(best, v) };
        s += LANES as u32;
    }
    let values = store(best);
    if max {
        values.iter().copied().fold(f32::NEG_INFINITY, f32::max)
    } else {
        values.iter().copied().fold(f32::INFINITY, f32::min)
    }
}

/// `x^n` lane by lane as `shade`'s `power` computes it: repeated squaring for a whole `n`
/// up to 64, `powf` otherwise.
#[target_feature(enable = "avx2")]
#[inline]
fn power(x: F, n: f32) -> F {
    let whole = n as i32;
    if whole as f32 == n && (0..=64).contains(&whole) {
        let (mut base, mut e, mut acc) = (x, whole, splat(1.0));
        while e > 0 {
            if e & 1 == 1 {
                acc = _mm256_mul_ps(acc, base);
            }
            base = _mm256_mul_ps(base, base);
            e >>= 1;
        }
        acc
    } else {
        let v = store(x);
        load(&v.map(|x| x.powf(n)))
    }
}

/// The axis gradient (Trilinear::axis_gradient) of the `wanted` lanes at `p`: the fused
/// central differences one voxel or more inside the grid, the scalar one-sided rule
/// elsewhere. Other lanes get an unspecified finite value.
///
/// # Safety
/// AVX2 present; `data` as for [`trace_lanes`].
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn axis_gradient<L: Lanes>(
    kernel: &Kernel<'_>,
    data: *const u8,
    p: &[F; 3],
    wanted: I,
) -> [F; 3] {
    let g = &kernel.grid;
    // p ± 1 inside on every axis and the cell's neighbours exist (false for NaN).
    let inside = [0, 1, 2].map(|a| {
        _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_GE_OQ>(p[a], splat(1.0)),
            _mm256_cmp_ps::<_CMP_LT_OQ>(p[a], splat(g.hi[a] - 1.0)),
        )
    });
    let interior =
        _mm256_castps_si256(_mm256_and_ps(_mm256_and_ps(inside[0], inside[1]), inside[2]));
    // Lanes outside read a safe cell (1, 1, 1) and are replaced below.
    let one = _mm256_set1_epi32(1);
    let cell = [0, 1, 2].map(|a| _mm256_blendv_epi8(one, _mm256_cvttps_epi32(p[a]), interior));
    let f = [0, 1, 2].map(|a| _mm256_sub_ps(p[a], _mm256_cvtepi32_ps(cell[a])));
    let (sy, sz) = (_mm256_set1_epi32(g.rows[1]), _mm256_set1_epi32(g.rows[2]));
    let base = _mm256_add_epi32(
        _mm256_add_epi32(cell[0], _mm256_mullo_epi32(sy, cell[1])),
        _mm256_mullo_epi32(sz, cell[2]),
    );
    let row = |dy: i32, dz: i32| {
        _mm256_add_epi32(
            base,
            _mm256_add_epi32(
                _mm256_mullo_epi32(sy, _mm256_set1_epi32(dy)),
                _mm256_mullo_epi32(sz, _mm256_set1_epi32(dz)),
            ),
        )
    };
    // SAFETY (every gather below): the lanes read cells at least one voxel inside the grid
    // (interior, or the cell (1, 1, 1) of a grid of at least 4 voxels per axis, which the
    // kernel requires for shading), so rows j − 1 … j + 2 and k − 1 … k + 2 exist and
    // x runs over i − 1 … i + 2 inside the row.
    // x: voxels i − 1 … i + 2 of the cell's four rows, [dz][dy].
    let q = [0, 1].map(|dz| [0, 1].map(|dy| unsafe { L::quad(data, row(dy, dz)) }));
    // y: rows j − 1 and j + 2 at k and k + 1, voxels i and i + 1, [dz].
    let y_lo = [0, 1].map(|dz| unsafe { L::quad(data, row(-1, dz)) });
    let y_hi = [0, 1].map(|dz| unsafe { L::quad(data, row(2, dz)) });
    // z: rows k − 1 and k + 2 at j and j + 1, [dy].
    let z_lo = [0, 1].map(|dy| unsafe { L::quad(data, row(dy, -1)) });
    let z_hi = [0, 1].map(|dy| unsafe { L::quad(data, row(dy, 2)) });
    // Corner (dx, dy, dz) is voxel i + dx of q[dz][dy], i.e. entry 1 + dx of the quad.
    let v = |dz: usize, dy: usize, dx: usize| q[dz][dy][1 + dx];
    let corners = |d: &dyn Fn(usize, usize, usize) -> F| {
        [0, 1].map(|dz| [0, 1].map(|dy| [0, 1].map(|dx| d(dz, dy, dx))))
    };
    let dx = corners(&|dz, dy, dx| _mm256_sub_ps(q[dz][dy][2 + dx], q[dz][dy][dx]));
    let dy = corners(&|dz, dy, dx| {
        if dy == 0 {
            _mm256_sub_ps(v(dz, 1, dx), y_lo[dz][1 + dx])
        } else {
            _mm256_sub_ps(y_hi[dz][1 + dx], v(dz, 0, dx))
        }
    });
    let dz = corners(&|dz, dy, dx| {
        if dz == 0 {
            _mm256_sub_ps(v(1, dy, dx), z_lo[dy][1 + dx])
        } else {
            _mm256_sub_ps(z_hi[dy][1 + dx], v(0, dy, dx))
        }
    });
    let h = &kernel.grid.inv_two_spacing;
    let mut out = [
        _mm256_mul_ps(blend(dx, f[0], f[1], f[2]), splat(h[0])),
        _mm256_mul_ps(blend(dy, f[0], f[1], f[2]), splat(h[1])),
        _mm256_mul_ps(blend(dz, f[0], f[1], f[2]), splat(h[2])),
    ];
    // The wanted lanes outside: the scalar rule.
    let border = _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_andnot_si256(interior, wanted)));
    if border != 0 {
        let (px, py, pz) = (store(p[0]), store(p[1]), store(p[2]));
        let mut lanes = out.map(|v| store(v));
        for l in 0..LANES {
            if border >> l & 1 == 1 {
                let a = (kernel.border_gradient)(Vec3::new(px[l], py[l], pz[l]));
                for (axis, lane) in lanes.iter_mut().enumerate() {
                    lane[l] = a[axis];
                }
            }
        }
        out = lanes.map(|a| load(&a));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lane(start: [f32; 3], step: [f32; 3], count: u32) -> LaneIn {
        LaneIn { start: start.into(), step: step.into(), count, first: 0, light: Vec3::Z }
    }

    #[test]
    fn packets_march_together_at_the_narrowest_margin_that_holds_their_rays() {
        let step = [0.3, 0.2, 0.1];
        let mut lanes = [LaneIn::default(); LANES];
        let spread = |lanes: &mut [LaneIn; LANES], xs: [f32; 4]| {
            for (l, x) in lanes.iter_mut().zip(xs) {
                *l = lane([10.0 + x, 10.0, 10.0], step, 40);
            }
        };
        let level = |lanes: &[LaneIn; LANES], n| together(lanes, n).map(|(_, level)| level);
        // The leader is the centre of the live lanes' bounds: its start and its step.
        spread(&mut lanes, [0.0, 1.0, 2.0, 3.0]);
        lanes[2].count = 50;
        let (lead, _) = together(&lanes, 50).unwrap();
        assert_eq!(
            (lead.start, lead.step, lead.count),
            (Vec3::new(11.5, 10.0, 10.0), step.into(), 50)
        );
        // 1.5 voxels from the leader: the margin of 2 (level 1); padding lanes do not count.
        lanes[6].start = Vec3::splat(1000.0);
        assert_eq!(level(&lanes, 50), Some(1));
        // Within a voxel: level 0.
        spread(&mut lanes, [0.0, 0.5, 1.0, 1.9]);
        assert_eq!(level(&lanes, 40), Some(0));
        // A margin is kept with room for rounding: 0.995 is not within 1 …
        spread(&mut lanes, [0.0, 0.5, 1.0, 1.99]);
        assert_eq!(level(&lanes, 40), Some(1));
        // … up to a whole block (level 2), and no further.
        spread(&mut lanes, [0.0, 0.5, 1.0, 7.9]);
        assert_eq!(level(&lanes, 40), Some(2));
        spread(&mut lanes, [0.0, 0.5, 1.0, 8.0]);
        assert_eq!(level(&lanes, 40), None);
        // Diverging steps (perspective) count over all the packet's samples, per axis.
        spread(&mut lanes, [0.0; 4]);
        lanes[1].step = Vec3::new(0.3 + 0.07, 0.2, 0.1);
        assert_eq!(level(&lanes, 40), Some(1), "0.035 × 40 on x");
        lanes[1].step = Vec3::new(0.3, 0.2 + 0.2, 0.1);
        assert_eq!(level(&lanes, 40), None, "0.1 × 40 on y");
        // No live lane: nothing to march.
        assert_eq!(level(&[LaneIn::default(); LANES], 0), None);
    }
}
