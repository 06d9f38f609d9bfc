//! Orthographic ray setup for a packet's row of four pixels at once: [`Camera::ray`] and
//! [`RaySpace::clip_offset`] in four f64 lanes (AVX2), performing the scalar operations in
//! the scalar order — the ray's origin `corner + x·du + y·dv`, its voxel-space form
//! `M·(origin − o)` column by column, the slab interval, the jitter offset, the sample count
//! and the first sample — so each segment is bitwise the scalar one. The rays of an
//! orthographic camera share their direction, so whether the ray runs parallel to a slab is
//! decided once per frame; clip planes are left to the scalar setup.
//!
//! # Safety
//! [`ParallelSetup::segments`] uses AVX2 and takes an [`Avx2`], which only `Avx2::detect`
//! makes; it reads and writes only local arrays.
#![allow(unsafe_code)]

use glam::{DVec3, Vec3};

use super::Avx2;
use crate::camera::Camera;
use crate::render::raycast::RaySpace;
#[cfg(test)]
use crate::render::raycast::Segment;

/// Columns of a packet, the pixels set up at once.
pub(super) const ROW: usize = 4;

/// The segments of a row of [`ROW`] pixels, lane by lane (in arrays, so that the packet
/// reads each value as it was stored).
pub(crate) struct RowSegments {
    /// The first samples' coordinates, per axis.
    pub start: [[f32; ROW]; 3],
    pub count: [u32; ROW],
    /// Bit i set where pixel i's ray meets the kept part (its entries are unspecified
    /// otherwise).
    pub kept: u32,
}

impl RowSegments {
    /// A row whose rays all miss.
    pub const MISSED: RowSegments =
        RowSegments { start: [[0.0; ROW]; 3], count: [0; ROW], kept: 0 };

    /// Pixel `i`'s segment, `step` being the rays' shared one.
    #[cfg(test)]
    fn segment(&self, i: usize, step: Vec3) -> Option<Segment> {
        (self.kept >> i & 1 == 1).then(|| Segment {
            start: Vec3::new(self.start[0][i], self.start[1][i], self.start[2][i]),
            step,
            count: self.count[i],
        })
    }
}

/// One frame's constants of the orthographic setup.
pub(crate) struct ParallelSetup {
    corner: DVec3,
    du: DVec3,
    dv: DVec3,
    /// The volume's origin (world).
    origin: DVec3,
    /// Columns of voxel-from-world.
    columns: [DVec3; 3],
    /// The rays' direction in voxel space.
    d: DVec3,
    lo: DVec3,
    hi: DVec3,
    step: f64,
    /// The segments' step (voxel space) and the lanes' light direction, shared by all rays.
    pub segment_step: Vec3,
    pub light: Vec3,
}

impl ParallelSetup {
    /// For an orthographic `camera` and a `space` without clip planes; `None` otherwise.
    pub(super) fn new(camera: &Camera, space: &RaySpace) -> Option<ParallelSetup> {
        let grid = camera.parallel_grid()?;
        if !space.planes.is_empty() {
            return None;
        }
        let ray = camera.ray(0, 0);
        let (_, d) = space.to_voxel(&ray);
        let m = space.voxel_from_world;
        Some(ParallelSetup {
            corner: grid.corner,
            du: grid.du,
            dv: grid.dv,
            origin: space.origin,
            columns: [m.x_axis, m.y_axis, m.z_axis],
            d,
            lo: space.lo,
            hi: space.hi,
            step: space.step,
            segment_step: (d * space.step).as_vec3(),
            light: -ray.dir.as_vec3(),
        })
    }

    /// The segments of pixels `(x + i, y)`, `i < ROW`, their first samples moved by
    /// `offsets[i]` steps (jitter): `space.clip_offset(&camera.ray(x + i, y), offsets[i])`.
    pub(super) fn segments(
        &self,
        avx2: Avx2,
        x: usize,
        y: usize,
        offsets: [f64; ROW],
    ) -> RowSegments {
        #[cfg(target_arch = "x86_64")]
        {
            let _: Avx2 = avx2;
            // SAFETY: AVX2 is present (the caller holds the proof).
            unsafe { self.segments_avx2(x, y, offsets) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let _ = (avx2, x, y, offsets);
            unreachable!("no Avx2 can be made here")
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn segments_avx2(&self, x: usize, y: usize, offsets: [f64; ROW]) -> RowSegments {
        use std::arch::x86_64::*;
        let set = _mm256_set1_pd;
        let (add, sub, mul, div) = (_mm256_add_pd, _mm256_sub_pd, _mm256_mul_pd, _mm256_div_pd);
        let x0 = x as f64;
        let xs = _mm256_setr_pd(x0, (x + 1) as f64, (x + 2) as f64, (x + 3) as f64);
        let ys = set(y as f64);
        // Camera::ray, then RaySpace::to_voxel: corner + x·du + y·dv − origin, times the
        // matrix column by column.
        let v: [__m256d; 3] = std::array::from_fn(|a| {
            let world =
                add(add(set(self.corner[a]), mul(xs, set(self.du[a]))), mul(ys, set(self.dv[a])));
            sub(world, set(self.origin[a]))
        });
        let c = &self.columns;
        let o: [__m256d; 3] = std::array::from_fn(|a| {
            add(add(mul(set(c[0][a]), v[0]), mul(set(c[1][a]), v[1])), mul(set(c[2][a]), v[2]))
        });
        // RaySpace::interval.
        let (mut t0, mut t1) = (_mm256_setzero_pd(), set(f64::INFINITY));
        let mut miss = _mm256_setzero_pd();
        for (a, &o) in o.iter().enumerate() {
            let (d, lo, hi) = (self.d[a], self.lo[a], self.hi[a]);
            if d.abs() < 1e-12 {
                let below = _mm256_cmp_pd::<_CMP_LT_OQ>(o, set(lo - 1e-9));
                let above = _mm256_cmp_pd::<_CMP_GT_OQ>(o, set(hi + 1e-9));
                miss = _mm256_or_pd(miss, _mm256_or_pd(below, above));
            } else {
                let (ta, tb) = (div(sub(set(lo), o), set(d)), div(sub(set(hi), o), set(d)));
                t0 = _mm256_max_pd(t0, _mm256_min_pd(ta, tb));
                t1 = _mm256_min_pd(t1, _mm256_max_pd(ta, tb));
            }
        }
        let finite =
            _mm256_cmp_pd::<_CMP_LT_OQ>(_mm256_andnot_pd(set(-0.0), t1), set(f64::INFINITY));
        let inside = _mm256_and_pd(_mm256_cmp_pd::<_CMP_GE_OQ>(t1, t0), finite);
        // RaySpace::clip_offset.
        let offset = _mm256_setr_pd(offsets[0], offsets[1], offsets[2], offsets[3]);
        let t0 = add(t0, mul(offset, set(self.step)));
        let kept =
            _mm256_andnot_pd(_mm256_or_pd(miss, _mm256_cmp_pd::<_CMP_GT_OQ>(t0, t1)), inside);
        let count =
            add(_mm256_floor_pd(add(div(sub(t1, t0), set(self.step)), set(1e-6))), set(1.0));
        let start: [__m128; 3] =
            std::array::from_fn(|a| _mm256_cvtpd_ps(add(o[a], mul(t0, set(self.d[a])))));
        let lanes = |v: __m128| {
            let mut out = [0.0f32; ROW];
            // SAFETY: the array holds exactly four f32.
            unsafe { _mm_storeu_ps(out.as_mut_ptr(), v) };
            out
        };
        let mut counts = [0.0f64; ROW];
        // SAFETY: the array holds exactly four f64.
        unsafe { _mm256_storeu_pd(counts.as_mut_ptr(), count) };
        RowSegments {
            start: start.map(lanes),
            count: counts.map(|c| c.min(u32::MAX as f64) as u32),
            kept: _mm256_movemask_pd(kept) as u32,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{Orbit, Projection};
    use crate::render::clip::Clip;
    use crate::render::raycast::tests::setup_grids;
    use crate::volume::Geometry;

    #[test]
    fn four_pixel_segments_are_bitwise_the_scalar_ones() {
        let Some(avx2) = Avx2::detect() else {
            eprintln!("skipped: this CPU has no AVX2, so the packet setup never runs here");
            return;
        };
        let mut compared = 0;
        for ((geometry, clip), step) in setup_grids().into_iter().zip([0.5, 0.37, 1.9]) {
            let space = RaySpace::new(&geometry, step, &clip);
            // Azimuth 0 and elevation 0 look along a voxel axis: rays parallel to two slabs.
            for (azimuth, elevation) in [(0.0, 0.0), (30.0, 20.0), (137.0, -40.0), (250.0, 75.0)] {
                let orbit = Orbit { azimuth, elevation, ..Orbit::default() };
                let camera = Camera::orbit(&geometry, &orbit, 61, 47).unwrap();
                let setup = ParallelSetup::new(&camera, &space).expect("orthographic, no planes");
                for y in 0..47 {
                    for x in (0..61).step_by(ROW) {
                        let offsets =
                            std::array::from_fn(|i| ((x + i) * 7 + y * 3) as f64 % 10.0 / 10.0);
                        let row = setup.segments(avx2, x, y, offsets);
                        for (i, &offset) in offsets.iter().enumerate() {
                            let got = &row.segment(i, setup.segment_step);
                            let ray = camera.ray(x + i, y);
                            let want = space.clip_offset(&ray, offset);
                            let bits = |s: &Option<Segment>| {
                                s.map(|s| {
                                    (
                                        s.start.to_array().map(f32::to_bits),
                                        s.step.to_array().map(f32::to_bits),
                                        s.count,
                                    )
                                })
                            };
                            assert_eq!(
                                bits(got),
                                bits(&want),
                                "pixel ({}, {y}), azimuth {azimuth}",
                                x + i
                            );
                            assert_eq!(setup.light, -ray.dir.as_vec3());
                            compared += usize::from(want.is_some());
                        }
                    }
                }
            }
        }
        assert!(compared > 1000, "{compared} segments compared");
    }

    #[test]
    fn perspective_views_and_clip_planes_take_the_scalar_setup() {
        let geometry = Geometry::new([20, 20, 20]).unwrap();
        let space = RaySpace::new(&geometry, 0.5, &Clip::default());
        let orbit = Orbit { projection: Projection::Perspective, ..Orbit::default() };
        let camera = Camera::orbit(&geometry, &orbit, 32, 32).unwrap();
        assert!(ParallelSetup::new(&camera, &space).is_none());
        let camera = Camera::orbit(&geometry, &Orbit::default(), 32, 32).unwrap();
        assert!(ParallelSetup::new(&camera, &space).is_some());
        let mut space = space;
        space.planes.push((DVec3::X, 3.0));
        assert!(ParallelSetup::new(&camera, &space).is_none());
    }
}
