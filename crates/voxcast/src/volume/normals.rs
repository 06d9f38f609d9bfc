//! Precomputed gradient normals: per voxel, the direction of its central-difference
//! gradient in world space, quantised to a 16-bit index ([`crate::shade::normal`]), built
//! once per volume in parallel and kept with it (`--gradients precomputed`). A shaded
//! sample then reads its nearest voxel's index and one entry of the frame's shading table
//! instead of computing the gradient from the 32 voxels around its cell.
//!
//! A voxel's gradient is the one [`crate::sample::Sampler::axis_gradient`] gives at its
//! centre (central differences, one-sided at the border), mapped to world space by the
//! frame's gradient matrix; where its length is at most the frame's vanishing threshold the
//! index is [`crate::shade::normal::NO_NORMAL`] (the sample is shown unshaded, as on the
//! fly).

use std::sync::{Arc, Mutex};

use glam::{Mat3, Vec3};
use rayon::prelude::*;

use super::{Geometry, Volume, Voxel};
use crate::shade::normal::{self, NO_NORMAL};

/// Bytes per voxel of the precomputed normals.
pub const NORMAL_BYTES_PER_VOXEL: u64 = 2;

/// One quantised normal index per voxel, x fastest, and one spare entry after the last
/// (so that a 32-bit read at any voxel's index stays inside).
#[derive(Debug)]
pub struct EncodedNormals {
    indices: Vec<u16>,
    /// What they were built for: the gradient matrix and the vanishing threshold.
    key: Key,
}

/// The inputs a volume's normals depend on besides its voxels, bit for bit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Key([u32; 10]);

impl Key {
    fn new(world: Mat3, min_gradient: f32) -> Key {
        let m = world.to_cols_array();
        Key(std::array::from_fn(|i| if i < 9 { m[i] } else { min_gradient }.to_bits()))
    }
}

/// A volume's precomputed normals, kept for the last gradient matrix and threshold asked
/// for (a different one replaces them).
#[derive(Debug, Default)]
pub(super) struct NormalsCache(Mutex<Option<Arc<EncodedNormals>>>);

impl Clone for NormalsCache {
    fn clone(&self) -> Self {
        NormalsCache(Mutex::new(self.get_any()))
    }
}

impl NormalsCache {
    fn get_any(&self) -> Option<Arc<EncodedNormals>> {
        self.0.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// The normals of `volume` for `world` and `min_gradient`, built unless kept.
    pub(super) fn get(
        &self,
        volume: &Volume,
        world: Mat3,
        min_gradient: f32,
    ) -> Arc<EncodedNormals> {
        let key = Key::new(world, min_gradient);
        let mut kept = self.0.lock().unwrap_or_else(|e| e.into_inner());
        match &*kept {
            Some(n) if n.key == key => n.clone(),
            _ => {
                // (Built under the lock: two frames asking at once build them once.)
                let built = Arc::new(EncodedNormals::build(volume, world, min_gradient));
                *kept = Some(built.clone());
                built
            }
        }
    }

    /// True when normals are kept.
    pub(super) fn is_some(&self) -> bool {
        self.get_any().is_some()
    }
}

impl EncodedNormals {
    /// The bytes the normals of a volume on `grid` take: what a memory budget is compared
    /// with.
    pub fn bytes_for(grid: &Geometry) -> u64 {
        (grid.voxel_count() as u64 + 1) * NORMAL_BYTES_PER_VOXEL
    }

    /// The normals of `volume`: `world` maps a per-axis gradient to world space, and
    /// gradients of length `min_gradient` or less have none.
    pub fn build(volume: &Volume, world: Mat3, min_gradient: f32) -> EncodedNormals {
        let indices = crate::with_voxels!(volume.data(), v => {
            Self::of(v, volume.dims(), volume.geometry().spacing(), world, min_gradient)
        });
        EncodedNormals { indices, key: Key::new(world, min_gradient) }
    }

    fn of<T: Voxel>(
        data: &[T],
        dims: [usize; 3],
        spacing: [f64; 3],
        world: Mat3,
        min_gradient: f32,
    ) -> Vec<u16> {
        let [nx, ny, nz] = dims;
        let (sy, sz) = (nx, nx * ny);
        // Central differences, one-sided at the border, zero along an axis of one voxel
        // (Sampler::axis_gradient at a voxel centre): the difference of the neighbours
        // `lo`, `hi` times 1 / ((hi − lo)·spacing).
        let neighbours = |p: usize, n: usize, spacing: f64| {
            let (lo, hi) = (p.saturating_sub(1), (p + 1).min(n - 1));
            let factor = if hi > lo { (1.0 / ((hi - lo) as f64 * spacing)) as f32 } else { 0.0 };
            (lo, hi, factor)
        };
        let x: Vec<(usize, usize, f32)> = (0..nx).map(|i| neighbours(i, nx, spacing[0])).collect();
        let mut indices = vec![NO_NORMAL; data.len() + 1];
        indices[..data.len()].par_chunks_mut(sz).enumerate().for_each(|(k, slice)| {
            let (klo, khi, fz) = neighbours(k, nz, spacing[2]);
            for (j, out) in slice.chunks_exact_mut(sy).enumerate() {
                let (jlo, jhi, fy) = neighbours(j, ny, spacing[1]);
                let row = |j: usize, k: usize| &data[j * sy + k * sz..][..nx];
                let (here, down, up) = (row(j, k), row(jlo, k), row(jhi, k));
                let (back, front) = (row(j, klo), row(j, khi));
                for (i, (out, &(ilo, ihi, fx))) in out.iter_mut().zip(&x).enumerate() {
                    let d =
                        |a: &[T], b: &[T], ia: usize, ib: usize| b[ib].to_f32() - a[ia].to_f32();
                    let axis = Vec3::new(
                        d(here, here, ilo, ihi) * fx,
                        d(down, up, i, i) * fy,
                        d(back, front, i, i) * fz,
                    );
                    let g = world * axis;
                    // (The encoder divides by the L1 norm: no need to normalise first.)
                    *out = if g.length() > min_gradient { normal::encode(g) } else { NO_NORMAL };
                }
            }
        });
        indices
    }

    /// The indices, one per voxel and one spare.
    pub fn indices(&self) -> &[u16] {
        &self.indices
    }

    /// Bytes held.
    pub fn bytes(&self) -> u64 {
        self.indices.len() as u64 * NORMAL_BYTES_PER_VOXEL
    }
}
