//! The frame context: what every strategy needs of a frame, worked out once before its
//! loops — the inputs, the value range the tables span, the TF's unit distance, the world
//! step, the gradient matrix and the smallest gradient that still has a direction — and the
//! tables baked from it at the strategy's own sample distance ([`FrameTables`]).
//!
//! The value range is the whole volume's by default; a renderer of one part of a volume (a
//! brick) gives the whole volume's range ([`FrameContext::with_value_range`]), so that every
//! part classifies the same values the same way.

use glam::{DMat3, Mat3};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};

use super::integrate::WorldGradient;
use super::mode::Classification;
use super::RenderSettings;
use crate::camera::Camera;
use crate::classify::lut::TransferLut;
use crate::classify::preintegrated::PreintegratedLut;
use crate::classify::tf2d::TransferLut2d;
use crate::classify::TransferFunction;
use crate::volume::{Geometry, ValueRange, Volume, Voxel};
use crate::with_voxels;

/// One frame's inputs and what follows from them before any strategy-specific work.
#[derive(Clone, Copy)]
pub struct FrameContext<'a> {
    /// The voxels to render.
    pub volume: &'a Volume,
    /// The view.
    pub camera: &'a Camera,
    /// The 1D transfer function (colours and opacities in data units).
    pub transfer: &'a TransferFunction,
    /// Everything else about the frame.
    pub settings: &'a RenderSettings,
    /// Set to stop the frame early ([`super::RenderError::Cancelled`]).
    pub cancel: Option<&'a AtomicBool>,
    /// The data range the tables span.
    pub range: ValueRange,
    /// The TF's unit distance (world): its opacity is that of a slab this thick
    /// (docs/conventions.md, "Transfer functions").
    pub unit: f64,
    /// The world distance between samples: the step (voxels) times the smallest spacing.
    pub step: f64,
    /// Voxel-axis gradient to world gradient, `D^{-T}`.
    pub(crate) world_gradient: WorldGradient,
    /// Gradients shorter than this count as vanished (no normal: no shading there).
    pub min_gradient: f32,
}

/// The tables of a frame baked for a sample distance: the 1D table (step-corrected for DVR,
/// the TF's own opacity for the other modes) and the classification's own table.
#[derive(Debug)]
pub struct FrameTables {
    /// The exponent the 1D table's opacity is corrected with: distance / unit for DVR, 1
    /// for the modes that show the TF's own opacity.
    pub exponent: f64,
    /// The baked 1D transfer function.
    pub lut: TransferLut,
    /// DVR with pre-integration: the slab table for the distance.
    pub preintegrated: Option<PreintegratedLut>,
    /// DVR with a 2D TF: its table, opacity corrected with the 2D TF's own unit distance.
    pub tf2d: Option<TransferLut2d>,
}

impl<'a> FrameContext<'a> {
    /// The context of a frame of `volume` seen by `camera` through `transfer`.
    pub fn new(
        volume: &'a Volume,
        camera: &'a Camera,
        transfer: &'a TransferFunction,
        settings: &'a RenderSettings,
        cancel: Option<&'a AtomicBool>,
    ) -> Self {
        let geometry = volume.geometry();
        let range = volume.value_range();
        FrameContext {
            volume,
            camera,
            transfer,
            settings,
            cancel,
            range,
            unit: transfer.unit_distance().unwrap_or_else(|| geometry.min_spacing()),
            step: settings.step * geometry.min_spacing(),
            world_gradient: WorldGradient(gradient_matrix(geometry)),
            min_gradient: min_gradient(&range, geometry),
        }
    }

    /// This context with the tables spanning `range` (a part of a larger volume takes the
    /// whole volume's).
    pub fn with_value_range(self, range: ValueRange) -> Self {
        let min_gradient = min_gradient(&range, self.volume.geometry());
        FrameContext { range, min_gradient, ..self }
    }

    /// The grid.
    pub fn geometry(&self) -> &'a Geometry {
        self.volume.geometry()
    }

    /// Voxel-axis gradient to world gradient, `D^{-T}`.
    pub fn gradient_matrix(&self) -> Mat3 {
        self.world_gradient.0
    }

    /// True once the frame has been cancelled.
    pub fn cancelled(&self) -> bool {
        self.cancel.is_some_and(|c| c.load(Ordering::Relaxed))
    }

    /// The exponent a table's opacity is corrected with for samples `distance` apart
    /// (world): `distance / unit` for DVR, 1 for the modes that show the TF's own opacity.
    pub fn opacity_exponent(&self, distance: f64) -> f64 {
        if self.settings.mode.uses_raw_opacity() {
            1.0
        } else {
            distance / self.unit
        }
    }

    /// The 1D table for samples `distance` apart (world), laid out for the volume's type.
    pub fn lut(&self, distance: f64) -> TransferLut {
        let exponent = self.opacity_exponent(distance);
        let (min, max) = (self.range.min, self.range.max);
        TransferLut::for_range(self.transfer, min, max, self.volume.voxel_type(), exponent)
    }

    /// Every table the frame's classification needs, for samples `distance` apart.
    pub fn tables(&self, distance: f64) -> FrameTables {
        let (min, max) = (self.range.min, self.range.max);
        let (mut preintegrated, mut tf2d) = (None, None);
        match self.settings.mode.classification() {
            Some(Classification::PreIntegrated) => {
                let thickness = distance / self.unit;
                preintegrated = Some(PreintegratedLut::bake(self.transfer, min, max, thickness));
            }
            Some(Classification::TwoD(tf)) => {
                let unit = tf.unit_distance().unwrap_or_else(|| self.geometry().min_spacing());
                let span = tf.gradient_span(self.volume.max_gradient_with(max_gradient_estimate));
                let voxel_type = self.volume.voxel_type();
                tf2d = Some(TransferLut2d::bake(tf, min, max, voxel_type, span, distance / unit));
            }
            _ => {}
        }
        FrameTables {
            exponent: self.opacity_exponent(distance),
            lut: self.lut(distance),
            preintegrated,
            tf2d,
        }
    }
}

/// `D^{-T}` of a grid: maps the per-axis gradient to world space.
pub(crate) fn gradient_matrix(geometry: &Geometry) -> Mat3 {
    let d = DMat3::from_cols_array_2d(&geometry.direction()).transpose();
    d.inverse().transpose().as_mat3()
}

/// Gradients shorter than a millionth of the value range per smallest spacing count as
/// vanished.
pub(crate) fn min_gradient(range: &ValueRange, geometry: &Geometry) -> f32 {
    (((range.width() * 1e-6) / geometry.min_spacing()) as f32).max(f32::MIN_POSITIVE)
}

/// The largest central-difference gradient magnitude over the voxel centres (world units),
/// for the gradient axis of a 2D TF that does not bound it.
fn max_gradient_estimate(volume: &Volume) -> f64 {
    with_voxels!(volume.data(), v => max_gradient_of(v, volume.geometry()))
}

fn max_gradient_of<T: Voxel>(voxels: &[T], g: &Geometry) -> f64 {
    let [nx, ny, nz] = g.dims();
    let s = g.spacing();
    let at = |i: usize, j: usize, k: usize| voxels[g.index(i, j, k)].to_f32() as f64;
    let diff = |lo: f64, hi: f64, h: f64| (hi - lo) / h;
    (0..nz)
        .into_par_iter()
        .map(|k| {
            let mut best = 0.0f64;
            for j in 0..ny {
                for i in 0..nx {
                    let gx = diff(
                        at(i.saturating_sub(1), j, k),
                        at((i + 1).min(nx - 1), j, k),
                        2.0 * s[0],
                    );
                    let gy = diff(
                        at(i, j.saturating_sub(1), k),
                        at(i, (j + 1).min(ny - 1), k),
                        2.0 * s[1],
                    );
                    let gz = diff(
                        at(i, j, k.saturating_sub(1)),
                        at(i, j, (k + 1).min(nz - 1)),
                        2.0 * s[2],
                    );
                    best = best.max((gx * gx + gy * gy + gz * gz).sqrt());
                }
            }
            best
        })
        .reduce(|| 0.0, f64::max)
}
