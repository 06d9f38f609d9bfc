//! Sort-last rendering across processes: the grid split into a kd-tree of boxes
//! ([`KdTree`]), each process rendering its box's partial image from only the voxels it
//! holds (the brick path's partials, on the whole volume's sample lattice), and the
//! partials composited in the tree's visibility order ([`composite`]), as ParaView does
//! with IceT. The image equals the one-process frame (early ray termination aside: a
//! process cannot see the opacity in front of its box, so each stops its own rays only).
//!
//! The processes themselves (MPI) are the caller's: this module knows them only as a
//! [`Link`] that moves pixels.

pub mod compositing;
pub mod kdtree;

pub use compositing::{composite, Compositing, Link};
pub use kdtree::{KdTree, SplitError, Viewpoint};

use glam::Vec4;
use std::sync::atomic::AtomicBool;

use super::bricks::{
    finish_composite, footprint, ghost_layers, render_brick, stand_in, transparent, Partial, Shot,
};
use super::context::FrameContext;
use super::{capability, Classification, Feature, Limitation, Mode, RenderError, RenderSettings};
use super::{RenderStats, Unsupported};
use crate::camera::Camera;
use crate::classify::TransferFunction;
use crate::image::Image;
use crate::volume::{Brick, Geometry, ValueRange, VoxelType};
use crate::Volume;

/// One sort-last frame of a grid whose voxels are spread over processes: the whole grid,
/// the view, the classification and the whole volume's value range (every process gives
/// the same).
pub struct SortLast<'a> {
    geometry: &'a Geometry,
    camera: &'a Camera,
    transfer: &'a TransferFunction,
    settings: &'a RenderSettings,
    range: ValueRange,
    stand_in: Volume,
    kind: Partial,
}

impl<'a> SortLast<'a> {
    /// The frame, or why it cannot be rendered in parts: the settings must ask for ray
    /// casting brick by brick (uniform steps) in a mode whose partials combine pairwise.
    pub fn new(
        geometry: &'a Geometry,
        voxel_type: VoxelType,
        camera: &'a Camera,
        transfer: &'a TransferFunction,
        settings: &'a RenderSettings,
        range: ValueRange,
    ) -> Result<Self, RenderError> {
        settings.validate_against(geometry, &range)?;
        capability::check(settings.strategy.kind(), settings, Some(camera))?;
        if settings.strategy.ray_casting().and_then(|r| r.bricks).is_none() {
            return Err(Unsupported {
                strategy: settings.strategy.kind(),
                option: Feature::Bricks,
                with: None,
            }
            .into());
        }
        let limited = |why| RenderError::Limited { strategy: settings.strategy.kind(), why };
        if matches!(settings.mode, Mode::Dvr(Classification::TwoD(_))) {
            return Err(limited(Limitation::TwoDOutOfCore));
        }
        let kind = match Partial::of(&settings.mode) {
            Some(kind) => kind,
            None => return Err(limited(Limitation::NotComposited(settings.mode.kind().name()))),
        };
        let stand_in = stand_in(geometry, voxel_type, &range)?;
        Ok(SortLast { geometry, camera, transfer, settings, range, stand_in, kind })
    }

    /// The ghost layers a part's voxels need around its cells.
    pub fn ghost(&self) -> usize {
        ghost_layers(self.settings, self.transfer)
    }

    /// How the partials combine.
    pub fn partial(&self) -> Partial {
        self.kind
    }

    fn context(&self, cancel: Option<&'a AtomicBool>) -> FrameContext<'_> {
        FrameContext::new(&self.stand_in, self.camera, self.transfer, self.settings, cancel)
            .with_value_range(self.range)
    }

    /// The partial image of `part` (every pixel of the frame, row by row; those its rays do
    /// not meet empty) from `voxels`: the voxels it holds with [`SortLast::ghost`] layers,
    /// placed where they lie.
    pub fn render(
        &self,
        part: &Brick,
        voxels: &Volume,
        cancel: Option<&'a AtomicBool>,
    ) -> Result<(Vec<Vec4>, RenderStats), RenderError> {
        let frame = self.context(cancel);
        let dims = self.geometry.dims();
        let pixels = footprint(part, self.camera, self.geometry);
        let size = self.camera.width() * self.camera.height();
        if pixels[0] >= pixels[2] || pixels[1] >= pixels[3] {
            return Ok((vec![self.kind.empty(); size], RenderStats::default()));
        }
        let settings = transparent(self.settings);
        let tables = frame.tables(frame.step);
        let one = (0..3).all(|a| part.owned[a] == (0..dims[a].saturating_sub(1)));
        let shot =
            Shot { grid: self.geometry, brick: part.clone(), pixels, opaque: Vec::new(), one };
        let (parts, stats) = render_brick(&frame, &settings, &tables, voxels, shot)?;
        // Pixels the brick path leaves untouched hold zeros; a projection's "no sample" is NaN.
        let [x0, y0, x1, y1] = pixels;
        let width = self.camera.width();
        let parts = match self.kind {
            Partial::Over | Partial::Mean => parts,
            Partial::Max | Partial::Min => parts
                .into_iter()
                .enumerate()
                .map(|(i, p)| {
                    let (x, y) = (i % width, i / width);
                    let inside = x >= x0 && x < x1 && y >= y0 && y < y1;
                    if inside {
                        p
                    } else {
                        self.kind.empty()
                    }
                })
                .collect(),
        };
        Ok((parts, stats))
    }

    /// The composite of every part's partial over the background: the frame.
    pub fn finish(&self, pixels: Vec<Vec4>) -> Image {
        let frame = self.context(None);
        let (w, h) = (self.camera.width(), self.camera.height());
        Image::from_associated(w, h, finish_composite(&frame, self.kind, pixels))
    }
}
