//! Precomputed gradients for shaded DVR ([`Gradients::Precomputed`], and
//! [`Gradients::Auto`] where it chooses them): a sample is shaded with the normal of its
//! nearest voxel, read from the volume's [`EncodedNormals`], instead of the trilinearly
//! interpolated central differences at the sample. In an orthographic view the light is one
//! direction for every ray, so the frame bakes Blinn–Phong per normal index once
//! ([`ShadeTable`], packed to 32 bits per entry: [`PackedShadeTable`]) and a shaded
//! colour is `rgb·a + s`; in a perspective view each sample decodes its voxel's normal and
//! shades with its own ray's light.
//!
//! The nearest voxel of a sample at `p` (voxel coordinates) is `p` clamped into the grid
//! and rounded half to even on each axis: the rule the packet kernel's conversion follows,
//! so that both paths shade every sample alike. A voxel whose gradient vanished (at most the
//! frame's threshold) has no normal: the sample is shown unshaded, as on the fly.
//!
//! What this changes in the picture, against on-the-fly gradients: the normal is constant
//! over each voxel's cell around its centre rather than interpolated, and quantised to
//! within about 0.5° (docs/conventions.md, "Precomputed gradients", gives the measured
//! bound). Gradient magnitudes (2D transfer functions, gradient opacity) stay on the fly.

use std::sync::Arc;

use glam::Vec3;

use super::mode::Mode;
use super::strategy::{Gradients, RayCasting};
use super::{FrameContext, RenderSettings};
use crate::shade::normal::{decode, PackedShadeTable, ShadeTable, NO_NORMAL};
use crate::shade::BlinnPhong;
use crate::volume::{EncodedNormals, Volume};

/// Builds the precomputed normals a CPU ray-cast frame of `volume` through `camera` with
/// `settings` would use, and keeps them with the volume, ahead of the first frame (what an
/// interactive session or a benchmark does once); false when such a frame shades on the fly.
pub fn precompute_gradients(
    volume: &Volume,
    camera: &crate::camera::Camera,
    transfer: &crate::classify::TransferFunction,
    settings: &RenderSettings,
) -> bool {
    let Some(ray) = settings.strategy.ray_casting() else { return false };
    if ray.bricks.is_some() {
        return false;
    }
    let context = FrameContext::new(volume, camera, transfer, settings, None);
    PrecomputedShading::for_frame(&context, settings, &ray, volume, true).is_some()
}

/// A frame's precomputed shading: the volume's normals, and the frame's shading table where
/// the view is orthographic.
pub(crate) struct PrecomputedShading {
    normals: Arc<EncodedNormals>,
    /// `[a, s]` per normal index for the frame's one light direction (orthographic views),
    /// packed to 32 bits.
    table: Option<PackedShadeTable>,
    /// The largest voxel coordinate per axis.
    hi: [f32; 3],
    /// Voxels per row and per slice.
    rows: [usize; 2],
}

impl PrecomputedShading {
    /// The precomputed shading of a frame of `volume` (held whole: `whole` is false for a
    /// brick) when its settings ask for it, or `None` when it shades on the fly.
    pub(crate) fn for_frame(
        context: &FrameContext<'_>,
        settings: &RenderSettings,
        ray: &RayCasting,
        volume: &Volume,
        whole: bool,
    ) -> Option<PrecomputedShading> {
        let shading = settings.shading?;
        if !matches!(settings.mode, Mode::Dvr(_)) || !whole {
            return None;
        }
        let orthographic = context.camera.parallel_grid().is_some();
        let precomputed = match ray.gradients {
            Gradients::OnTheFly => false,
            Gradients::Precomputed => true,
            Gradients::Auto => {
                orthographic && EncodedNormals::bytes_for(volume.geometry()) <= ray.gradient_budget
            }
        };
        if !precomputed {
            return None;
        }
        let normals = volume.encoded_normals(context.gradient_matrix(), context.min_gradient);
        // The light of an orthographic view: every ray's, as the ray caster takes it.
        let table = orthographic.then(|| {
            let light = -context.camera.ray(0, 0).dir.as_vec3();
            PackedShadeTable::new(&ShadeTable::new(&shading, light))
        });
        let [nx, ny, nz] = volume.dims();
        Some(PrecomputedShading {
            normals,
            table,
            hi: [nx, ny, nz].map(|n| (n - 1) as f32),
            rows: [nx, nx * ny],
        })
    }

    /// The normal indices, one per voxel (x fastest) and one spare.
    pub(crate) fn indices(&self) -> &[u16] {
        self.normals.indices()
    }

    /// The frame's `[a, s]` per normal index; `None` in a perspective view.
    pub(crate) fn table(&self) -> Option<&PackedShadeTable> {
        self.table.as_ref()
    }

    /// The normal index of the voxel nearest to `p` (voxel coordinates).
    #[inline(always)]
    fn index_at(&self, p: Vec3) -> u16 {
        let near = |c: f32, hi: f32| c.max(0.0).min(hi).round_ties_even() as usize;
        let (i, j, k) = (near(p.x, self.hi[0]), near(p.y, self.hi[1]), near(p.z, self.hi[2]));
        self.normals.indices()[i + self.rows[0] * j + self.rows[1] * k]
    }

    /// `rgb` (straight colour) of the sample at `p` shaded by `shading` with the light along
    /// `light` (the ray's; the frame's table's in an orthographic view).
    #[inline(always)]
    pub(crate) fn shade(&self, shading: &BlinnPhong, rgb: Vec3, p: Vec3, light: Vec3) -> Vec3 {
        let index = self.index_at(p);
        match &self.table {
            Some(table) => {
                let [a, s] = table.get(index);
                rgb * a + Vec3::splat(s)
            }
            None if index == NO_NORMAL => rgb,
            None => decode(index).map_or(rgb, |n| shading.shade(rgb, n, light)),
        }
    }
}
