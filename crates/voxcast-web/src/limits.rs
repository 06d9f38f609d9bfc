//! The caps on what a request may ask for, and the confinement of file names to the data
//! dir.
//!
//! Paths from the page are relative to `--data-dir`. A name is refused (403) before it
//! touches the file system when it is absolute, holds a `..` component, a backslash or a
//! NUL; what is left is joined to the data dir, canonicalized (so symbolic links are
//! resolved; 404 when nothing is there) and must still lie inside the canonical data dir
//! (403 otherwise). Percent-encoded forms (`%2e%2e%2f`) arrive decoded and meet the same
//! checks.

use std::path::{Component, Path, PathBuf};
use std::time::Duration;

use crate::ApiError;

/// The default [`Limits::max_samples_per_frame`]: the dearest frame it lets through (shaded
/// DVR of a 256³ Marschner–Lobb phantom, early ray termination off, 1063² at step 0.5)
/// renders in 5 to 7 s on two cores shared with other work; the page's default frame of a
/// 256³ volume (512², step 0.5: 512² × 884 samples) is a quarter of it, and 1024² at step
/// 0.5 still fits.
pub const DEFAULT_MAX_SAMPLES_PER_FRAME: u64 = 1_000_000_000;

/// The default [`Limits::render_timeout`].
pub const DEFAULT_RENDER_TIMEOUT: Duration = Duration::from_secs(30);

/// The default [`Limits::max_concurrent_renders`]: clients whose frames render at once.
pub const DEFAULT_CONCURRENT_RENDERS: usize = 4;

/// The caps on requests.
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    /// The largest image side in pixels.
    pub max_side: usize,
    /// The largest request body in bytes.
    pub max_body_bytes: usize,
    /// Renders that may run at once, each of another client ([`crate::queue`]: fair turns),
    /// each on its own pool of as many threads as cores, the cores time-shared between them.
    pub max_concurrent_renders: usize,
    /// Renders that may wait for a slot; past that a request gets 503.
    pub max_queued_renders: usize,
    /// The most work a frame may ask for: rays × the most samples a ray can take
    /// ([`voxcast::render::WorkEstimate`]); a frame over it is refused (413) before it
    /// starts.
    pub max_samples_per_frame: u64,
    /// How long a request may take from its arrival: a frame still waiting then is answered
    /// 503, and one still rendering is cancelled (at its next tile) and answered 503.
    pub render_timeout: Duration,
    /// The largest phantom side the page may ask for.
    pub max_phantom_side: usize,
    /// Volumes kept open at once (the server's own is always kept).
    pub max_cached_volumes: usize,
    /// The most bytes of voxels a volume from the data dir may take (checked by the readers
    /// before they allocate): a larger one answers 400. For a store from the data dir it
    /// caps each level: a level over it is never read, and the finest level under it is the
    /// finest drawn.
    pub max_volume_bytes: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_side: 4096,
            max_body_bytes: 1 << 20,
            max_concurrent_renders: DEFAULT_CONCURRENT_RENDERS,
            max_queued_renders: 16,
            max_samples_per_frame: DEFAULT_MAX_SAMPLES_PER_FRAME,
            render_timeout: DEFAULT_RENDER_TIMEOUT,
            max_phantom_side: 256,
            max_cached_volumes: 3,
            max_volume_bytes: 2 << 30,
        }
    }
}

impl Limits {
    /// Checks an image size against [`Limits::max_side`].
    pub fn check_size(&self, width: usize, height: usize) -> Result<(), ApiError> {
        let max = self.max_side;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(ApiError::bad_request(format!(
                "image size {width}x{height} must be between 1x1 and {max}x{max}"
            )));
        }
        Ok(())
    }

    /// Caps a frame's precomputed gradients (2 bytes per voxel of a volume on `grid`, kept
    /// with it) at [`Limits::max_volume_bytes`]: `precomputed` for a volume whose normals
    /// would take more is refused (400), and an `auto` budget above it is lowered to it.
    pub fn cap_gradients(
        &self,
        settings: &mut voxcast::render::RenderSettings,
        grid: &voxcast::volume::Geometry,
    ) -> Result<(), ApiError> {
        use voxcast::render::{Gradients, Strategy};
        let Strategy::RayCast(ray) = &mut settings.strategy else { return Ok(()) };
        let cap = self.max_volume_bytes;
        let need = voxcast::volume::EncodedNormals::bytes_for(grid);
        match ray.gradients {
            Gradients::Precomputed if need > cap => Err(ApiError::bad_request(format!(
                "precomputed gradients of this volume take {need} bytes, over the server's \
                 limit of {cap} (max-volume-bytes): use gradients on-the-fly or auto"
            ))),
            Gradients::Auto => {
                ray.gradient_budget = ray.gradient_budget.min(cap);
                Ok(())
            }
            _ => Ok(()),
        }
    }

    /// Checks a frame's work against [`Limits::max_samples_per_frame`] (413 past it, saying
    /// the budget).
    pub fn check_work(
        &self,
        work: &voxcast::render::WorkEstimate,
        camera: &voxcast::camera::Camera,
    ) -> Result<(), ApiError> {
        let budget = self.max_samples_per_frame;
        if work.samples() <= budget {
            return Ok(());
        }
        Err(ApiError::too_much_work(format!(
            "this frame asks for up to {}, over the server's budget of {budget} samples per \
             frame (max-samples-per-frame): use a larger step or a smaller size",
            work.describe(camera)
        )))
    }
}

/// The canonical form of a data dir given on the command line.
pub fn canonical_data_dir(dir: &Path) -> Result<PathBuf, String> {
    let canonical = dir.canonicalize().map_err(|e| e.to_string())?;
    if !canonical.is_dir() {
        return Err("not a folder".into());
    }
    Ok(canonical)
}

/// Resolves `name`, relative to the canonical `data_dir`, to a file or a Zarr store (a
/// folder) inside it.
pub fn resolve_in(data_dir: &Path, name: &str) -> Result<PathBuf, ApiError> {
    let relative = check_relative(name)?;
    let joined = data_dir.join(relative);
    let canonical =
        joined.canonicalize().map_err(|_| ApiError::not_found(format!("no volume '{name}'")))?;
    if !canonical.starts_with(data_dir) {
        return Err(ApiError::forbidden(format!("'{name}' lies outside the data dir")));
    }
    if !canonical.is_file() && !voxcast_io::zarr::is_zarr(&canonical) {
        return Err(ApiError::not_found(format!("'{name}' is not a file or a Zarr store")));
    }
    Ok(canonical)
}

/// Refuses names that could leave the data dir, before any file-system access.
fn check_relative(name: &str) -> Result<&Path, ApiError> {
    let refuse = || ApiError::forbidden(format!("'{name}' is not a path inside the data dir"));
    if name.is_empty() || name.contains(['\\', '\0']) || name.len() > 4096 {
        return Err(refuse());
    }
    let path = Path::new(name);
    let clean = path.components().all(|c| matches!(c, Component::Normal(_) | Component::CurDir));
    if !clean || path.is_absolute() {
        return Err(refuse());
    }
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_that_leave_the_folder_are_refused_before_any_lookup() {
        for name in ["../x", "a/../../x", "/etc/passwd", "a\\..\\b", "", "a\0b", "./../x"] {
            assert_eq!(check_relative(name).unwrap_err().status.as_u16(), 403, "{name:?}");
        }
        assert!(check_relative("a/b.raw").is_ok());
        assert!(check_relative("./b.raw").is_ok());
    }

    #[test]
    fn sizes_are_capped() {
        let l = Limits::default();
        assert!(l.check_size(4096, 4096).is_ok());
        assert!(l.check_size(4097, 1).is_err());
        assert!(l.check_size(0, 10).is_err());
    }
}
