//! The 2D warp: the intermediate image resampled bilinearly onto the final image, then
//! composited over the background (Lacroute and Levoy 1994, §3.1, the "warp" of the
//! factorisation).

use glam::{DVec2, Vec4};
use rayon::prelude::*;

use super::Factorization;
use crate::composite::Background;

/// The final image (associated RGBA, row-major, `width × height`): each pixel centre mapped
/// into the intermediate image by the inverse warp, read bilinearly (transparent outside),
/// over the background.
pub(crate) fn warp(
    factorization: &Factorization,
    intermediate: &[Vec4],
    width: usize,
    height: usize,
    background: Background,
) -> Vec<Vec4> {
    let [iw, ih] = factorization.intermediate_size();
    let bg = background.rgba();
    let at = |x: i64, y: i64| -> Vec4 {
        if (0..iw as i64).contains(&x) && (0..ih as i64).contains(&y) {
            intermediate[y as usize * iw + x as usize]
        } else {
            Vec4::ZERO
        }
    };
    let mut out = vec![Vec4::ZERO; width * height];
    out.par_chunks_mut(width.max(1)).enumerate().for_each(|(y, row)| {
        for (x, pixel) in row.iter_mut().enumerate() {
            let uv = factorization.intermediate_from_image(DVec2::new(x as f64, y as f64));
            let (u0, v0) = (uv.x.floor(), uv.y.floor());
            let (fu, fv) = ((uv.x - u0) as f32, (uv.y - v0) as f32);
            let (u0, v0) = (u0 as i64, v0 as i64);
            let top = at(u0, v0) * (1.0 - fu) + at(u0 + 1, v0) * fu;
            let bottom = at(u0, v0 + 1) * (1.0 - fu) + at(u0 + 1, v0 + 1) * fu;
            let s = top * (1.0 - fv) + bottom * fv;
            *pixel = s + (1.0 - s.w) * bg;
        }
    });
    out
}
