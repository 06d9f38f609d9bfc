//! Progressive refinement for interaction: a frame in levels of decreasing pixel spacing.
//!
//! Level `s` ray-casts the pixels on the lattice of spacing `s` that no coarser level cast,
//! and shows every other pixel as the nearest lattice pixel above and to the left, so a
//! 4 → 2 → 1 refinement costs one frame in all (1/16, 3/16 and 12/16 of it) and its last
//! level is exactly the image [`super::render`] gives. Strategies other than ray casting with
//! uniform or DDA traversal have no lattice: they show one full level.

use glam::Vec4;
use std::sync::atomic::AtomicBool;

use super::raycast::{render_lattice, Lattice};
use super::renderer::{render_with, Cpu, Renderer};
use super::{FrameContext, RenderError, RenderSettings, RenderStats, Traversal};
use crate::camera::Camera;
use crate::classify::TransferFunction;
use crate::image::Image;
use crate::volume::Volume;

/// The levels the viewer uses: every 4th pixel, every 2nd, then all.
pub const DEFAULT_LEVELS: [usize; 3] = [4, 2, 1];

/// One shown level.
#[derive(Debug)]
pub struct Level<'a> {
    /// Pixel spacing of this level's lattice (1: the final image).
    pub spacing: usize,
    /// The picture so far, every pixel filled.
    pub image: &'a Image,
    /// Counts for this level's rays.
    pub stats: RenderStats,
}

/// Renders in `levels` (strictly decreasing, each a multiple of the next, ending at 1),
/// calling `shown` after each; returns the final image and the counts of all levels.
pub fn render_progressive(
    volume: &Volume,
    camera: &Camera,
    tf: &TransferFunction,
    settings: &RenderSettings,
    cancel: Option<&AtomicBool>,
    levels: &[usize],
    mut shown: impl FnMut(Level<'_>),
) -> Result<(Image, RenderStats), RenderError> {
    validate_levels(levels)?;
    let context = FrameContext::new(volume, camera, tf, settings, cancel);
    let lattice = settings.strategy.ray_casting().map(|r| r.traversal);
    if !matches!(lattice, Some(Traversal::Uniform | Traversal::Dda)) {
        let (image, stats) = render_with(&Cpu, &context)?;
        shown(Level { spacing: 1, image: &image, stats });
        return Ok((image, stats));
    }
    settings.validate_for(volume)?;
    Cpu.supports(settings, camera)?;
    let (width, height) = (camera.width(), camera.height());
    let mut done = vec![Vec4::ZERO; width * height];
    let mut total = RenderStats::default();
    let mut coarser = None;
    let mut last = None;
    for &spacing in levels {
        let lattice = Lattice { spacing, coarser };
        let (pixels, stats) = render_lattice(&context, lattice)?;
        for y in (0..height).step_by(spacing) {
            for x in (0..width).step_by(spacing) {
                let i = y * width + x;
                if coarser.is_none_or(|c| !x.is_multiple_of(c) || !y.is_multiple_of(c)) {
                    done[i] = pixels[i];
                }
            }
        }
        total.merge(&stats);
        let filled: Vec<Vec4> = (0..width * height)
            .map(|i| {
                let (x, y) = (i % width, i / width);
                done[(y - y % spacing) * width + (x - x % spacing)]
            })
            .collect();
        let image = Image::from_associated(width, height, filled);
        shown(Level { spacing, image: &image, stats });
        coarser = Some(spacing);
        last = Some(image);
    }
    Ok((last.expect("levels end at 1"), total))
}

fn validate_levels(levels: &[usize]) -> Result<(), RenderError> {
    let ok = levels.last() == Some(&1)
        && levels.len() <= 16
        && levels.windows(2).all(|w| w[0] > w[1] && w[0].is_multiple_of(w[1]));
    if ok {
        Ok(())
    } else {
        Err(RenderError::BadLevels(levels.to_vec()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Orbit;
    use crate::phantom::Phantom;
    use crate::volume::VoxelType;

    #[test]
    fn the_last_level_is_the_plain_render_and_each_pixel_is_cast_once() {
        let volume = Phantom::MarschnerLobb.generate(32, VoxelType::U8).unwrap();
        let tf = TransferFunction::grey_ramp(0.0, 255.0);
        let orbit = Orbit { azimuth: 30.0, elevation: 20.0, ..Orbit::default() };
        let camera = Camera::orbit(volume.geometry(), &orbit, 37, 29).unwrap();
        for traversal in [Traversal::Uniform, Traversal::Dda] {
            let ray = super::super::RayCasting { traversal, ..Default::default() };
            let strategy = super::super::Strategy::RayCast(ray);
            let settings = RenderSettings { strategy, jitter: true, ..RenderSettings::default() };
            let (direct, direct_stats) =
                super::super::render(&volume, &camera, &tf, &settings).unwrap();
            let mut seen = Vec::new();
            let (last, stats) =
                render_progressive(&volume, &camera, &tf, &settings, None, &DEFAULT_LEVELS, |l| {
                    seen.push((l.spacing, l.stats.rays, l.image.pixel(5, 3)));
                })
                .unwrap();
            assert_eq!(last.pixels(), direct.pixels());
            assert_eq!(stats.rays, direct_stats.rays);
            assert_eq!(stats.samples, direct_stats.samples);
            // 37 × 29: 10 × 8 pixels on the 4-lattice, 19 × 15 on the 2-lattice.
            let rays: Vec<u64> = seen.iter().map(|s| s.1).collect();
            assert_eq!(rays, vec![80, 19 * 15 - 80, 37 * 29 - 19 * 15]);
            // The coarse levels show pixel (4, 0)'s and (4, 2)'s values at (5, 3).
            assert_eq!(seen[0].2, direct.pixel(4, 0));
            assert_eq!(seen[1].2, direct.pixel(4, 2));
        }
    }

    #[test]
    fn bad_levels_are_refused() {
        for levels in [&[][..], &[2][..], &[4, 3, 1][..], &[1, 2, 1][..]] {
            assert!(validate_levels(levels).is_err(), "{levels:?}");
        }
        assert!(validate_levels(&[8, 4, 1]).is_ok());
    }
}
