//! The volumes the page may show: the server's own (the `voxcast serve` input), small
//! phantoms by name, and files and OME-Zarr/Zarr stores under `--data-dir` (raw files whose
//! layout is in the name, `name_XxYxZ_uint8.raw`, any format voxcast-io reads, and store
//! folders, listed as one volume each). Opened volumes are kept, a few at a time, each as a
//! pyramid of levels ([`crate::levels`]) with one histogram.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use voxcast::phantom::PhantomSpec;
use voxcast::volume::{Histogram, ValueRange, ValueSummary};
use voxcast_io::open::PHANTOM_PREFIX;
use voxcast_io::zarr::is_zarr;
use voxcast_io::{Endian, RawOptions};

use crate::levels::Levels;
use crate::limits::{canonical_data_dir, resolve_in};
use crate::{ApiError, Limits, WebError};
use voxcast_scene::Scene;

/// Bins of the histogram the page draws behind the opacity curve.
pub const HISTOGRAM_BINS: usize = 256;

/// The most files `/api/volumes` lists, and how deep it looks.
const MAX_LISTED: usize = 1000;
const MAX_DEPTH: usize = 3;

/// An opened volume.
#[derive(Debug)]
pub struct VolumeEntry {
    /// The name the page uses for it (empty for the server's own).
    pub name: String,
    /// What the page shows as its title.
    pub title: String,
    /// Its levels, finest first.
    pub levels: Arc<Levels>,
    /// The histogram ([`HISTOGRAM_BINS`] bins) of the level read first: level 0 of an
    /// in-memory volume, the coarsest level of a store.
    pub histogram: Histogram,
    /// That level.
    pub histogram_level: usize,
    /// That level's value range: the range the page's controls and the presets span (a
    /// coarser level's range lies inside a finer one's, since its voxels are block means).
    pub range: ValueRange,
    /// That level's [`ValueSummary`]: what DVR's default transfer function, `auto`, is
    /// derived from.
    pub summary: Arc<ValueSummary>,
    /// The `input` and raw-layout fields that make `voxcast render` open the same volume.
    pub scene_input: Scene,
}

/// The opened volumes and where others may come from.
#[derive(Debug)]
pub struct VolumeStore {
    own: Arc<VolumeEntry>,
    data_dir: Option<PathBuf>,
    cache: Mutex<Vec<Arc<VolumeEntry>>>,
    max_cached: usize,
    max_phantom_side: usize,
    max_volume_bytes: u64,
}

impl VolumeStore {
    /// Opens the server's own volume and checks the data dir.
    pub async fn open(
        input: String,
        raw: RawOptions,
        data_dir: Option<PathBuf>,
        limits: &Limits,
    ) -> Result<VolumeStore, WebError> {
        let data_dir =
            match data_dir {
                Some(d) => Some(canonical_data_dir(&d).map_err(|reason| WebError::DataDir {
                    path: d.display().to_string(),
                    reason,
                })?),
                None => None,
            };
        let own = tokio::task::spawn_blocking(move || {
            load(String::new(), &input, &raw, &voxcast_io::Limits::default())
        })
        .await
        .map_err(|e| WebError::Volume(e.to_string()))?
        .map_err(WebError::Volume)?;
        Ok(VolumeStore {
            own: Arc::new(own),
            data_dir,
            cache: Mutex::new(Vec::new()),
            max_cached: limits.max_cached_volumes,
            max_phantom_side: limits.max_phantom_side,
            max_volume_bytes: limits.max_volume_bytes,
        })
    }

    /// True when the page may open files (a data dir was given).
    pub fn has_data_dir(&self) -> bool {
        self.data_dir.is_some()
    }

    /// The volume named `name`: `None` or empty for the server's own, `phantom:…` for a
    /// phantom, else a path relative to the data dir.
    pub async fn get(&self, name: Option<&str>) -> Result<Arc<VolumeEntry>, ApiError> {
        let name = name.unwrap_or("");
        if name.is_empty() {
            return Ok(self.own.clone());
        }
        if let Some(hit) = self.cached(name) {
            return Ok(hit);
        }
        let (input, raw) = self.locate(name)?;
        let owned = name.to_string();
        let limits = voxcast_io::Limits::new(voxcast::volume::MAX_VOXELS, self.max_volume_bytes);
        // A panic while loading (contained by the readers; a JoinError otherwise) answers
        // this request only.
        let entry = tokio::task::spawn_blocking(move || load(owned, &input, &raw, &limits))
            .await
            .map_err(|e| ApiError::internal(e.to_string()))?
            .map_err(ApiError::bad_request)?;
        Ok(self.keep(entry))
    }

    fn cached(&self, name: &str) -> Option<Arc<VolumeEntry>> {
        let cache = self.cache.lock().ok()?;
        cache.iter().find(|e| e.name == name).cloned()
    }

    fn keep(&self, entry: VolumeEntry) -> Arc<VolumeEntry> {
        let entry = Arc::new(entry);
        if let Ok(mut cache) = self.cache.lock() {
            cache.retain(|e| e.name != entry.name);
            cache.push(entry.clone());
            let excess = cache.len().saturating_sub(self.max_cached);
            cache.drain(..excess);
        }
        entry
    }

    /// What to open for `name`, after the checks.
    fn locate(&self, name: &str) -> Result<(String, RawOptions), ApiError> {
        if let Some(spec) = name.strip_prefix(PHANTOM_PREFIX) {
            let parsed =
                PhantomSpec::parse(spec).map_err(|e| ApiError::bad_request(e.to_string()))?;
            if parsed.n > self.max_phantom_side {
                return Err(ApiError::bad_request(format!(
                    "phantom size {} is above the viewer's limit of {}",
                    parsed.n, self.max_phantom_side
                )));
            }
            return Ok((name.to_string(), RawOptions::default()));
        }
        let dir = self
            .data_dir
            .as_deref()
            .ok_or_else(|| ApiError::not_found("this server was started without --data-dir"))?;
        let path = resolve_in(dir, name)?;
        Ok((path.to_string_lossy().into_owned(), RawOptions::default()))
    }

    /// The files and stores under the data dir, relative, sorted (empty without a data
    /// dir). A store folder (one holding `zarr.json`, `.zgroup` or `.zarray`) is listed as
    /// one volume, and not looked into.
    pub fn list(&self) -> Vec<String> {
        let mut out = Vec::new();
        if let Some(dir) = &self.data_dir {
            walk(dir, dir, 0, &mut out);
        }
        out.sort();
        out
    }

    /// The server's own volume.
    pub fn own(&self) -> &Arc<VolumeEntry> {
        &self.own
    }
}

fn walk(root: &Path, dir: &Path, depth: usize, out: &mut Vec<String>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        if out.len() >= MAX_LISTED {
            return;
        }
        let name = entry.file_name().to_string_lossy().into_owned();
        let Ok(kind) = entry.file_type() else { continue };
        if name.starts_with('.') || kind.is_symlink() {
            continue;
        }
        let path = entry.path();
        let store = kind.is_dir() && is_zarr(&path);
        if kind.is_dir() && !store {
            if depth + 1 < MAX_DEPTH {
                walk(root, &path, depth + 1, out);
            }
        } else if kind.is_file() || store {
            if let Ok(rel) = path.strip_prefix(root) {
                let parts: Vec<_> = rel.iter().map(|p| p.to_string_lossy()).collect();
                out.push(parts.join("/"));
            }
        }
    }
}

/// Opens a volume as a pyramid and computes what the page needs of it: a store's levels
/// (its coarsest read now, each within `limits.max_bytes`), or the volume read whole and its
/// coarser levels built in memory.
fn load(
    name: String,
    input: &str,
    raw: &RawOptions,
    limits: &voxcast_io::Limits,
) -> Result<VolumeEntry, String> {
    let store = !input.starts_with(PHANTOM_PREFIX) && is_zarr(Path::new(input));
    let (levels, space) = if store {
        (Levels::zarr(Path::new(input), raw.channel, raw.frame, limits.max_bytes)?, None)
    } else {
        let opened = voxcast_io::open::open(input, raw, limits).map_err(|e| e.to_string())?;
        (Levels::in_memory(opened.volume), opened.space)
    };
    let histogram_level = if store { levels.count() - 1 } else { 0 };
    let first = levels
        .loaded(histogram_level)
        .ok_or_else(|| format!("{input}: level {histogram_level} was not read"))?;
    let histogram = first.histogram(HISTOGRAM_BINS);
    let range = first.value_range();
    let summary = first.value_summary();
    let title = if name.is_empty() { input.to_string() } else { name.clone() };
    let scene_input = scene_input(input, raw).with_file_space(space);
    Ok(VolumeEntry {
        name,
        title,
        levels: Arc::new(levels),
        histogram,
        histogram_level,
        range,
        summary,
        scene_input,
    })
}

/// The scene-file fields that open `input` as `voxcast render` does: files by absolute
/// path, so the scene works from any folder.
fn scene_input(input: &str, raw: &RawOptions) -> Scene {
    let input = if input.starts_with(PHANTOM_PREFIX) {
        input.to_string()
    } else {
        Path::new(input)
            .canonicalize()
            .map(|p| p.to_string_lossy().into_owned())
            .unwrap_or_else(|_| input.to_string())
    };
    Scene {
        input: Some(input),
        dims: raw.dims,
        voxel_type: raw.voxel_type,
        spacing: raw.spacing,
        endian: (raw.endian == Endian::Big).then_some(Endian::Big),
        header_bytes: (raw.header_bytes > 0).then_some(raw.header_bytes),
        frame: raw.frame,
        series: raw.series.clone(),
        channel: raw.channel,
        ..Scene::default()
    }
}
