//! A volume's levels of detail: a pyramid of in-memory volumes, finest first, each loaded
//! on demand.
//!
//! - An OME-Zarr or Zarr store keeps its own levels. Only the coarsest is read when the
//!   store is opened (so the page shows something at once); a finer one is read, in the
//!   background, the first time a frame wants it, and kept. A level whose voxels take more
//!   bytes than the limit is never read: it is [`LevelState::OverLimit`].
//! - Any other input (a phantom, a file) is read whole, and its coarser levels are built in
//!   memory at once (`voxcast_io::zarr::next_level`, the 2× block means of `voxcast
//!   convert`) until the largest side is at most [`COARSEST_SIDE`] voxels: about a seventh
//!   more memory, and cheap next to reading the file.
//!
//! A frame never waits for a level to be read: it draws the loaded level nearest to the one
//! it wants ([`Levels::candidates`]) and says that the wanted one is on its way.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};

use voxcast::volume::{Geometry, VoxelType};
use voxcast::Volume;
use voxcast_io::zarr::{next_level, Pyramid};

/// Coarser levels of an in-memory volume are built until its largest side is at most this.
pub const COARSEST_SIDE: usize = 64;

/// Where a level stands.
#[derive(Debug, Clone)]
pub enum LevelState {
    /// In memory.
    Loaded(Arc<Volume>),
    /// Being read in the background.
    Loading,
    /// Not read yet (read when a frame wants it).
    NotLoaded,
    /// Its voxels take more bytes than the limit: never read.
    OverLimit,
    /// Reading it failed (one line); it is not tried again.
    Failed(String),
}

impl LevelState {
    /// A short word for the page: `loaded`, `loading`, `not loaded`, `over the limit` or
    /// `failed`.
    pub fn label(&self) -> &'static str {
        match self {
            LevelState::Loaded(_) => "loaded",
            LevelState::Loading => "loading",
            LevelState::NotLoaded => "not loaded",
            LevelState::OverLimit => "over the limit",
            LevelState::Failed(_) => "failed",
        }
    }

    /// True when a frame may draw this level now or later.
    fn available(&self) -> bool {
        !matches!(self, LevelState::OverLimit | LevelState::Failed(_))
    }
}

/// The store a pyramid's levels are read from, and which channel and frame.
struct ZarrSource {
    pyramid: Pyramid,
    channel: Option<usize>,
    frame: Option<usize>,
}

/// A volume's levels, finest first.
pub struct Levels {
    geometries: Vec<Geometry>,
    voxel_type: VoxelType,
    states: Mutex<Vec<LevelState>>,
    zarr: Option<ZarrSource>,
    max_bytes: u64,
}

impl std::fmt::Debug for Levels {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let states: Vec<&str> = self.lock().iter().map(LevelState::label).collect();
        f.debug_struct("Levels")
            .field("dims", &self.geometries.iter().map(Geometry::dims).collect::<Vec<_>>())
            .field("states", &states)
            .field("zarr", &self.zarr.as_ref().map(|z| z.pyramid.path().to_path_buf()))
            .finish()
    }
}

/// The loaded levels a frame may draw, nearest to the wanted one first.
#[derive(Debug, Clone)]
pub struct Candidates {
    /// The level the frame wants; where that one is over the limit or failed, the next
    /// coarser level that is not (else the next finer).
    pub wanted: usize,
    /// True when the wanted level is being read (a later frame may draw it).
    pub loading: bool,
    /// Why the level first wanted cannot be drawn, where reading it failed.
    pub failed: Option<String>,
    /// `(level, volume)` of the loaded levels: nearest to `wanted` first, the coarser of two
    /// as near.
    pub order: Vec<(usize, Arc<Volume>)>,
}

impl Levels {
    /// The pyramid of an in-memory volume: it, then its 2× means down to [`COARSEST_SIDE`].
    pub fn in_memory(volume: Volume) -> Levels {
        let mut volumes = vec![volume];
        while let Some(last) = volumes.last() {
            if last.dims().into_iter().max().unwrap_or(0) <= COARSEST_SIDE {
                break;
            }
            match next_level(last) {
                Some(next) => volumes.push(next),
                None => break,
            }
        }
        let geometries = volumes.iter().map(|v| v.geometry().clone()).collect();
        let voxel_type = volumes[0].voxel_type();
        let states = volumes.into_iter().map(|v| LevelState::Loaded(Arc::new(v))).collect();
        Levels { geometries, voxel_type, states: Mutex::new(states), zarr: None, max_bytes: 0 }
    }

    /// The pyramid of the store at `path` (`channel` and `frame` of it), its coarsest level
    /// read now; levels over `max_bytes` are never read. Fails when the store cannot be
    /// opened, when every level is over the limit, or when the coarsest cannot be read.
    pub fn zarr(
        path: &Path,
        channel: Option<usize>,
        frame: Option<usize>,
        max_bytes: u64,
    ) -> Result<Levels, String> {
        let pyramid = Pyramid::open(path).map_err(|e| e.to_string())?;
        pyramid.select(0, channel, frame).map_err(|e| e.to_string())?;
        let geometries = pyramid.geometries();
        let voxel_type = pyramid.voxel_type();
        let bytes = |g: &Geometry| g.voxel_count() as u64 * voxel_type.size_bytes() as u64;
        let states: Vec<LevelState> =
            geometries
                .iter()
                .map(|g| {
                    if bytes(g) > max_bytes {
                        LevelState::OverLimit
                    } else {
                        LevelState::NotLoaded
                    }
                })
                .collect();
        let coarsest = geometries.len() - 1;
        if !states[coarsest].available() {
            let [x, y, z] = geometries[coarsest].dims();
            return Err(format!(
                "{}: even the coarsest level ({x}x{y}x{z}, {} bytes) is over the limit of {max_bytes} bytes",
                path.display(),
                bytes(&geometries[coarsest])
            ));
        }
        let source = ZarrSource { pyramid, channel, frame };
        let levels = Levels {
            geometries,
            voxel_type,
            states: Mutex::new(states),
            zarr: Some(source),
            max_bytes,
        };
        levels.load(coarsest);
        if let LevelState::Failed(why) = &levels.lock()[coarsest] {
            return Err(why.clone());
        }
        Ok(levels)
    }

    fn lock(&self) -> MutexGuard<'_, Vec<LevelState>> {
        // A panic while a lock was held leaves states that are still whole.
        self.states.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// The number of levels.
    pub fn count(&self) -> usize {
        self.geometries.len()
    }

    /// Every level's grid, finest first.
    pub fn geometries(&self) -> &[Geometry] {
        &self.geometries
    }

    /// The finest level's grid: the one every frame's camera is framed on.
    pub fn finest(&self) -> &Geometry {
        &self.geometries[0]
    }

    /// The voxel type (the same at every level).
    pub fn voxel_type(&self) -> VoxelType {
        self.voxel_type
    }

    /// The bytes of level `level`'s voxels.
    pub fn bytes(&self, level: usize) -> u64 {
        self.geometries[level].voxel_count() as u64 * self.voxel_type.size_bytes() as u64
    }

    /// Every level's state, finest first.
    pub fn states(&self) -> Vec<LevelState> {
        self.lock().clone()
    }

    /// Level `level` where it is in memory.
    pub fn loaded(&self, level: usize) -> Option<Arc<Volume>> {
        match self.lock().get(level) {
            Some(LevelState::Loaded(v)) => Some(v.clone()),
            _ => None,
        }
    }

    /// The finest level that is loaded, or could be.
    pub fn finest_available(&self) -> Option<usize> {
        self.lock().iter().position(LevelState::available)
    }

    /// The store, where the levels come from one.
    pub fn store_path(&self) -> Option<PathBuf> {
        self.zarr.as_ref().map(|z| z.pyramid.path().to_path_buf())
    }

    /// The bytes read from the store since it was opened (`None` for an in-memory pyramid).
    pub fn bytes_read(&self) -> Option<u64> {
        self.zarr.as_ref().map(|z| z.pyramid.bytes_read())
    }

    /// The largest level the store may read, in bytes (`None` for an in-memory pyramid).
    pub fn max_bytes(&self) -> Option<u64> {
        self.zarr.as_ref().map(|_| self.max_bytes)
    }

    /// The loaded levels a frame that wants level `wanted` may draw; starts reading the
    /// wanted one in the background when it is not loaded yet.
    pub fn candidates(self: &Arc<Self>, wanted: usize) -> Candidates {
        let last = self.count() - 1;
        let mut wanted = wanted.min(last);
        let mut failed = None;
        let start = {
            let mut states = self.lock();
            if let LevelState::Failed(why) = &states[wanted] {
                failed = Some(why.clone());
            }
            // A wanted level that can never be drawn: the next coarser available one (levels
            // over the limit are the finest ones), else the next finer.
            if !states[wanted].available() {
                let finer = (0..wanted).rev().find(|&l| states[l].available());
                let coarser = (wanted..=last).find(|&l| states[l].available());
                wanted = coarser.or(finer).unwrap_or(wanted);
            }
            let start = matches!(states[wanted], LevelState::NotLoaded);
            if start {
                states[wanted] = LevelState::Loading;
            }
            start
        };
        if start {
            self.spawn_load(wanted);
        }
        let states = self.lock();
        let mut order: Vec<(usize, Arc<Volume>)> = states
            .iter()
            .enumerate()
            .filter_map(|(l, s)| match s {
                LevelState::Loaded(v) => Some((l, v.clone())),
                _ => None,
            })
            .collect();
        // Nearest first; of two as near, the coarser (the cheaper).
        order.sort_by_key(|(l, _)| (l.abs_diff(wanted), std::cmp::Reverse(*l)));
        let loading = matches!(states[wanted], LevelState::Loading);
        Candidates { wanted, loading, failed, order }
    }

    /// Reads level `level` on a blocking thread of the runtime (here, without one).
    fn spawn_load(self: &Arc<Self>, level: usize) {
        let me = self.clone();
        match tokio::runtime::Handle::try_current() {
            Ok(runtime) => drop(runtime.spawn_blocking(move || me.load(level))),
            Err(_) => me.load(level),
        }
    }

    /// Reads level `level` from the store and records what came of it.
    fn load(&self, level: usize) {
        let Some(z) = &self.zarr else { return };
        let limits = voxcast_io::Limits::new(voxcast::volume::MAX_VOXELS, self.max_bytes);
        let read = || {
            z.pyramid
                .select(level, z.channel, z.frame)
                .and_then(|regions| regions.read_all(&limits))
                .map_err(|e| format!("level {level}: {e}"))
        };
        // A panic inside the reader is a failure of this level only (not a level left
        // loading for ever).
        let read = std::panic::catch_unwind(std::panic::AssertUnwindSafe(read))
            .unwrap_or_else(|_| Err(format!("level {level}: the reader failed (a panic)")));
        self.lock()[level] = match read {
            Ok(volume) => LevelState::Loaded(Arc::new(volume)),
            Err(why) => LevelState::Failed(why.replace('\n', " ")),
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use voxcast::phantom::Phantom;

    #[test]
    fn an_in_memory_pyramid_halves_down_to_the_coarsest_side() {
        let volume = Phantom::MarschnerLobb.generate(130, VoxelType::U8).unwrap();
        let levels = Levels::in_memory(volume);
        let dims: Vec<_> = levels.geometries().iter().map(Geometry::dims).collect();
        assert_eq!(dims, [[130; 3], [65; 3], [33; 3]]);
        assert!((0..3).all(|l| levels.loaded(l).is_some()));
        assert_eq!(levels.bytes(1), 65 * 65 * 65);
        assert_eq!(levels.bytes_read(), None);
    }

    #[test]
    fn candidates_are_the_loaded_levels_nearest_first_the_coarser_of_two() {
        let volume = Phantom::Sphere.generate(160, VoxelType::U8).unwrap();
        let levels = Arc::new(Levels::in_memory(volume));
        let order = |wanted| -> Vec<usize> {
            levels.candidates(wanted).order.iter().map(|(l, _)| *l).collect()
        };
        assert_eq!(order(0), [0, 1, 2]);
        assert_eq!(order(1), [1, 2, 0]);
        assert_eq!(order(9), [2, 1, 0], "past the last level: the last");
    }

    #[test]
    fn a_store_reads_its_coarsest_level_first_and_a_damaged_level_fails_alone() {
        let dir = voxcast_testkit::scratch("web-levels-damaged");
        let volume = Phantom::MarschnerLobb.generate(64, VoxelType::U8).unwrap();
        let store = dir.join("ml.ome.zarr");
        let options = voxcast_io::zarr::PyramidOptions { chunk: 16, ..Default::default() };
        voxcast_io::zarr::write_pyramid(&volume, &store, "ml", &options, &|_, _| {}).unwrap();
        std::fs::write(store.join("0/c/0/0/0"), b"not a zstd frame").unwrap();
        let levels = Arc::new(Levels::zarr(&store, None, None, u64::MAX).unwrap());
        let labels = |l: &Levels| l.states().iter().map(LevelState::label).collect::<Vec<_>>();
        assert_eq!(labels(&levels), ["not loaded", "not loaded", "loaded"]);
        // No runtime here: the wanted level is read at once.
        let first = levels.candidates(0);
        assert_eq!((first.wanted, first.loading), (0, false));
        assert_eq!(first.order.iter().map(|(l, _)| *l).collect::<Vec<_>>(), [2]);
        assert_eq!(labels(&levels), ["failed", "not loaded", "loaded"]);
        // Asked again: the next coarser level instead, and why.
        let again = levels.candidates(0);
        assert_eq!(again.wanted, 1);
        assert!(
            again.failed.as_deref().is_some_and(|w| w.starts_with("level 0:")),
            "{:?}",
            again.failed
        );
        assert_eq!(again.order.iter().map(|(l, _)| *l).collect::<Vec<_>>(), [1, 2]);
        assert_eq!(levels.finest_available(), Some(1));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
