//! Template-based volume viewing (Yagel and Kaufman 1992), orthographic only.
//!
//! All rays of an orthographic view are parallel, so one digital ray — a [`RayTemplate`] of
//! voxel offsets, 26-, 18- or 6-connected (module [`digital`]) — serves every ray: it is
//! translated over the **base plane**, the face of the volume perpendicular to the principal
//! axis of the view direction (in voxel space), with one ray starting at each base-plane voxel
//! `(b, c)` of the first slice the rays meet. The base plane is extended sideways by the
//! template's lateral extent (plus one ray for the interpolation below), so that rays entering
//! through the side faces are cast too. Translated over the base plane the 26-connected
//! template visits every voxel of the volume exactly once; the 18- and 6-connected ones visit
//! every voxel at least once.
//!
//! Each template ray samples the voxels it visits at their centres (so the values are the
//! voxel values whichever filter is set; gradients are the central differences at the
//! centres) and composites them with the frame's integrator, each sample weighted by the
//! length of ray it stands for in nominal steps (`sample_weighted`; one slice is
//! `1/(|d_axis|·Δs)` steps for the voxel-space direction `d` per world unit). Voxels outside
//! the crop box or a clip plane are left out. That gives the **base-plane image**, one pixel per
//! ray; a camera pixel's ray meets the base plane at a continuous `(b, c)` and takes the
//! bilinear interpolation of the four template rays around that point — rays that are parallel
//! neighbours of it — renormalised over those that sampled at least one voxel: at the
//! silhouette a neighbour that misses the volume would otherwise blend the background into a
//! pixel whose ray does cross the volume (for MIP on Marschner–Lobb that darkened edge pixels by
//! up to 0.46). Pixels whose rays miss the kept volume get the background.
//!
//! Rays and samples in the frame's [`RenderStats`] count template rays (base-plane pixels) and
//! the voxels they composite. Jitter does not apply (the samples are the voxel centres). Each
//! template ray integrates the whole line through the volume, also where a camera ray would
//! start inside it. Rows of the base plane and of the image are computed in parallel, each
//! pixel from its own ray alone, so any thread count gives the same image.
//!
//! With nearest values and the resampling, images differ from ray casting more than DDA's:
//! see `tests/traversal.rs` for the measured errors. Along an axis view whose pixels sit on the
//! voxel columns, the 26-connected template is ray casting with `Filter::Nearest` at step 1.

mod digital;

use glam::{DVec3, Vec3, Vec4};
use rayon::prelude::*;
use std::ops::Range;
use std::sync::atomic::Ordering;

use super::integrate::{Integrator, RayContext};
use super::raycast::{Frame, Rendered, Traced};
use super::{
    Connectivity, Feature, RenderError, RenderStats, StrategyKind, Traversal, Unsupported,
};
use crate::camera::Ray;
use crate::sample::Sampler;
use digital::RayTemplate;

/// The voxels a template ray may sample: integer bounds per axis (the volume or the crop
/// box) and the clip planes in voxel space (`n·v ≥ d`).
struct Kept {
    lo: [i64; 3],
    hi: [i64; 3],
    planes: Vec<(DVec3, f64)>,
}

impl Kept {
    fn contains_box(&self, v: [i64; 3]) -> bool {
        (0..3).all(|a| self.lo[a] <= v[a] && v[a] <= self.hi[a])
    }

    fn contains_planes(&self, v: [i64; 3]) -> bool {
        let p = DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64);
        self.planes.iter().all(|(n, d)| n.dot(p) - d >= -1e-9)
    }
}

/// The extended base plane: template ray (col, row) starts at lateral coordinates
/// `(first[0] + col, first[1] + row)` in the first slice the rays meet.
struct BasePlane {
    first: [i64; 2],
    cols: usize,
    rows: usize,
    /// The start slice along the principal axis.
    slice: i64,
}

impl BasePlane {
    fn new(template: &RayTemplate, dims: [usize; 3]) -> BasePlane {
        let side = |l: usize| {
            let (lo, hi) = template.lateral_extent(l);
            // Rays from −hi to n − 1 − lo reach the volume; one more each side for the
            // bilinear interpolation at the silhouette.
            let first = -(hi as i64) - 1;
            let last = dims[template.lateral[l]] as i64 - 1 - lo as i64 + 1;
            (first, (last - first + 1) as usize)
        };
        let ((c0, cols), (r0, rows)) = (side(0), side(1));
        let slice = if template.forward { 0 } else { dims[template.axis] as i64 - 1 };
        BasePlane { first: [c0, r0], cols, rows, slice }
    }

    /// The start voxel of template ray (col, row).
    fn start(&self, template: &RayTemplate, col: usize, row: usize) -> [i64; 3] {
        let mut v = [0; 3];
        v[template.axis] = self.slice;
        v[template.lateral[0]] = self.first[0] + col as i64;
        v[template.lateral[1]] = self.first[1] + row as i64;
        v
    }
}

impl RayTemplate {
    /// The template entries inside the box of `kept` for the ray from `start`: an interval,
    /// since every coordinate is monotone along the template.
    fn inside(&self, start: [i64; 3], kept: &Kept) -> Range<usize> {
        let at = |k: usize| {
            let o = self.offsets[k];
            [start[0] + o[0] as i64, start[1] + o[1] as i64, start[2] + o[2] as i64]
        };
        let n = self.offsets.len();
        let Some(first) = (0..n).find(|&k| kept.contains_box(at(k))) else {
            return 0..0;
        };
        let last = (first..n).rev().find(|&k| kept.contains_box(at(k))).unwrap_or(first);
        first..last + 1
    }
}

impl Frame<'_> {
    /// Every pixel from digital rays translated over the base plane, then resampled onto the
    /// camera's pixels.
    pub(super) fn march_template<S: Sampler, I: Integrator>(
        &self,
        sampler: &S,
        integrator: &I,
        connectivity: Connectivity,
        reverse: bool,
    ) -> Rendered {
        let Some(grid) = self.camera.parallel_grid() else {
            // The capability table refuses this before the frame.
            return Err(RenderError::Unsupported(Unsupported {
                strategy: StrategyKind::RayCast,
                option: Feature::Perspective,
                with: Some(Feature::Traversal(Traversal::Template(connectivity))),
            }));
        };
        let geometry = self.volume.geometry();
        let dims = geometry.dims();
        let step = self.settings.step * geometry.min_spacing();
        let (_, dir) = self.space.to_voxel(&Ray { origin: grid.corner, dir: grid.dir });
        let axis = principal(dir);
        let template =
            RayTemplate::new(dir, dims[axis], connectivity, 1.0 / (dir[axis].abs() * step));
        let plane = BasePlane::new(&template, dims);
        let context = RayContext { light: -grid.dir.as_vec3(), step: (dir * step).as_vec3() };
        let kept = self.kept();

        // The base-plane image, row by row: each template ray's pixel, and whether it
        // sampled any voxel.
        let rows: Vec<Option<BaseRow>> = (0..plane.rows)
            .into_par_iter()
            .map(|row| {
                if self.cancelled() {
                    return None;
                }
                let mut stats = RenderStats::default();
                let (mut pixels, mut hit) = (Vec::with_capacity(plane.cols), Vec::new());
                for col in 0..plane.cols {
                    let start = plane.start(&template, col, row);
                    let traced = trace_template(
                        sampler, integrator, &template, start, &kept, context, reverse,
                    );
                    stats.add(&traced);
                    pixels.push(traced.pixel);
                    hit.push(traced.samples > 0);
                }
                Some((pixels, hit, stats))
            })
            .collect();
        let mut base = BaseImage {
            pixels: Vec::with_capacity(plane.rows * plane.cols),
            hit: Vec::with_capacity(plane.rows * plane.cols),
        };
        let mut stats = RenderStats::default();
        for row in rows {
            let (pixels, hit, n) = row.ok_or(RenderError::Cancelled)?;
            stats.merge(&n);
            base.pixels.extend(pixels);
            base.hit.extend(hit);
        }

        // The camera's pixels from the base-plane image.
        let background = integrator.finish(integrator.begin(context));
        let (width, height) = (self.camera.width(), self.camera.height());
        let lines: Vec<Option<Vec<Vec4>>> = (0..height)
            .into_par_iter()
            .map(|y| {
                if self.cancelled() {
                    return None;
                }
                let line = (0..width)
                    .map(|x| {
                        if self.selects(x, y) {
                            self.resample(&template, &plane, &base, background, x, y)
                        } else {
                            Vec4::ZERO
                        }
                    })
                    .collect();
                Some(line)
            })
            .collect();
        let mut pixels = Vec::with_capacity(width * height);
        for line in lines {
            pixels.extend(line.ok_or(RenderError::Cancelled)?);
        }
        Ok((pixels, stats))
    }

    /// True for the pixels of the frame's progressive-refinement level (the others stay
    /// zero), as `march` selects them.
    fn selects(&self, x: usize, y: usize) -> bool {
        let on = |s: usize| x.is_multiple_of(s) && y.is_multiple_of(s);
        on(self.lattice.spacing) && !self.lattice.coarser.is_some_and(on)
    }

    fn cancelled(&self) -> bool {
        self.cancel.is_some_and(|c| c.load(Ordering::Relaxed))
    }

    /// The voxel bounds and clip planes of the frame's clip settings.
    fn kept(&self) -> Kept {
        let geometry = self.volume.geometry();
        let dims = geometry.dims();
        let clip = &self.settings.clip;
        let (lo, hi) = match &clip.crop {
            Some(c) => {
                (c.lo.map(|x| (x - 1e-9).ceil() as i64), c.hi.map(|x| (x + 1e-9).floor() as i64))
            }
            None => ([0; 3], dims.map(|n| n as i64 - 1)),
        };
        let planes = clip.planes.iter().map(|p| p.in_voxel_space(geometry)).collect();
        Kept { lo, hi, planes }
    }

    /// Pixel (x, y): bilinear in the base-plane image where its ray meets the base plane, or
    /// the background where the ray misses the kept volume.
    fn resample(
        &self,
        template: &RayTemplate,
        plane: &BasePlane,
        base: &BaseImage,
        background: Vec4,
        x: usize,
        y: usize,
    ) -> Vec4 {
        let (o, d) = self.space.to_voxel(&self.camera.ray(x, y));
        if self.space.interval(o, d).is_none() {
            return background;
        }
        let a = template.axis;
        let q = o + ((plane.slice as f64 - o[a]) / d[a]) * d;
        let u = q[template.lateral[0]] - plane.first[0] as f64;
        let v = q[template.lateral[1]] - plane.first[1] as f64;
        let (u0, v0) = (u.floor(), v.floor());
        let (fu, fv) = ((u - u0) as f32, (v - v0) as f32);
        let corners = [
            (u0, v0, (1.0 - fu) * (1.0 - fv)),
            (u0 + 1.0, v0, fu * (1.0 - fv)),
            (u0, v0 + 1.0, (1.0 - fu) * fv),
            (u0 + 1.0, v0 + 1.0, fu * fv),
        ];
        let (mut sum, mut total) = (Vec4::ZERO, 0.0f32);
        for (col, row, w) in corners {
            let inside = col >= 0.0 && row >= 0.0;
            let (col, row) = (col as usize, row as usize);
            if w > 0.0 && inside && col < plane.cols && row < plane.rows {
                let i = row * plane.cols + col;
                if base.hit[i] {
                    sum += base.pixels[i] * w;
                    total += w;
                }
            }
        }
        if total > 0.0 {
            sum / total
        } else {
            background
        }
    }
}

/// One row of the base-plane image as it is traced: pixels, hits and counts.
type BaseRow = (Vec<Vec4>, Vec<bool>, RenderStats);

/// The base-plane image: one pixel per template ray, and whether the ray sampled a voxel.
struct BaseImage {
    pixels: Vec<Vec4>,
    hit: Vec<bool>,
}

/// The principal axis of a voxel-space direction.
fn principal(dir: DVec3) -> usize {
    super::base_plane::principal_axis(dir).0
}

/// One template ray from voxel `start`: the kept voxels of the template, in order (farthest
/// first when `reverse`), composited with their weights.
fn trace_template<S: Sampler, I: Integrator>(
    sampler: &S,
    integrator: &I,
    template: &RayTemplate,
    start: [i64; 3],
    kept: &Kept,
    context: RayContext,
    reverse: bool,
) -> Traced {
    let mut state = integrator.begin(context);
    let range = template.inside(start, kept);
    let mut traced = Traced::default();
    let count = range.len();
    for s in 0..count {
        let k = if reverse { range.end - 1 - s } else { range.start + s };
        let o = template.offsets[k];
        let v = [start[0] + o[0] as i64, start[1] + o[1] as i64, start[2] + o[2] as i64];
        if !kept.planes.is_empty() && !kept.contains_planes(v) {
            continue;
        }
        let p = Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32);
        traced.samples += 1;
        if integrator.sample_weighted(&mut state, sampler, p, template.weights[k]).is_break() {
            traced.terminated = true;
            break;
        }
    }
    traced.pixel = integrator.finish(state);
    traced
}

#[cfg(test)]
mod tests {
    use super::*;

    fn coverage(dir: DVec3, dims: [usize; 3], connectivity: Connectivity) -> Vec<u32> {
        let template = RayTemplate::new(dir, dims[principal(dir)], connectivity, 1.0);
        let plane = BasePlane::new(&template, dims);
        let kept = Kept { lo: [0; 3], hi: dims.map(|n| n as i64 - 1), planes: Vec::new() };
        let mut visits = vec![0u32; dims[0] * dims[1] * dims[2]];
        for row in 0..plane.rows {
            for col in 0..plane.cols {
                let start = plane.start(&template, col, row);
                for k in template.inside(start, &kept) {
                    let o = template.offsets[k];
                    let v = [0, 1, 2].map(|a| start[a] + o[a] as i64);
                    assert!(kept.contains_box(v));
                    let index = v[0] as usize + dims[0] * (v[1] as usize + dims[1] * v[2] as usize);
                    visits[index] += 1;
                }
                // Nothing outside the interval is inside the volume.
                let inside = template.inside(start, &kept);
                for (k, o) in template.offsets.iter().enumerate() {
                    let v = [0, 1, 2].map(|a| start[a] + o[a] as i64);
                    assert_eq!(kept.contains_box(v), inside.contains(&k));
                }
            }
        }
        visits
    }

    #[test]
    fn translated_26_templates_visit_every_voxel_exactly_once() {
        let dims = [9, 7, 11];
        for dir in [
            DVec3::Z,
            DVec3::NEG_X,
            DVec3::new(0.3, -0.8, 0.5),
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::new(-0.7, 0.2, -0.65),
            DVec3::new(0.1, 0.05, -1.0),
        ] {
            let visits = coverage(dir, dims, Connectivity::TwentySix);
            assert!(visits.iter().all(|&v| v == 1), "{dir}: {:?}", visits);
            for c in [Connectivity::Eighteen, Connectivity::Six] {
                assert!(coverage(dir, dims, c).iter().all(|&v| v >= 1), "{dir} {c:?}");
            }
        }
    }

    #[test]
    fn the_base_plane_is_the_face_the_rays_meet_first() {
        let dims = [9, 7, 11];
        let t =
            RayTemplate::new(DVec3::new(0.2, -0.3, -0.9), dims[2], Connectivity::TwentySix, 1.0);
        let plane = BasePlane::new(&t, dims);
        assert_eq!((t.axis, t.forward, plane.slice), (2, false, 10));
        // Rays start beyond the volume on the sides the template drifts away from.
        let (lo, hi) = t.lateral_extent(1);
        assert!(lo < 0 && hi == 0);
        assert_eq!(plane.first[1], -1);
        assert_eq!(plane.rows as i64, 7 - lo as i64 + 2);
    }
}
