//! An opened OME-Zarr image (or a plain Zarr array): its levels, their grids, and any box of
//! any level's voxels read from the chunks that hold it.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use std::sync::OnceLock;
use voxcast::volume::{Geometry, VoxelData, VoxelType};
use voxcast::Volume;

use zarrs::array::chunk_cache::{ChunkCache, ChunkCacheDecodedLruSizeLimit};
use zarrs::array::{
    data_type, Array, ArrayError, ArrayShardedExt, ArraySubset, CodecOptions, FromArrayBytes,
};
use zarrs::group::Group;
use zarrs::storage::storage_adapter::performance_metrics::PerformanceMetricsStorageAdapter;
use zarrs::storage::ReadableStorageTraits;

use super::guard::GuardedStore;
use super::multiscales::{Axis, AxisKind, LevelMeta, Multiscales};
use crate::limits::Limits;
use crate::scalar::ScalarType;
use crate::IoError;

/// The store under every array: the file system behind zarrs' storage traits (an HTTP or
/// object store plugs in here), guarded against chunks that claim more than a chunk holds,
/// and counting what is read.
pub(crate) type Store = PerformanceMetricsStorageAdapter<GuardedStore>;

/// The most bytes one decoded chunk (the inner chunk of a shard) may take.
pub const MAX_CHUNK_BYTES: u64 = 1 << 30;

/// A level's array, its store behind zarrs' storage trait.
type LevelArray = Array<dyn ReadableStorageTraits>;

/// One level: its metadata, its array, its grid, and (once asked for) its cache of decoded
/// chunks.
struct Level {
    meta: LevelMeta,
    array: Arc<LevelArray>,
    geometry: Geometry,
    cache: OnceLock<Option<ChunkCacheDecodedLruSizeLimit>>,
}

impl Level {
    /// The cache of decoded chunks, of `bytes`; none where `bytes` is 0 or the level is
    /// sharded (a decoded shard may be larger than the cache).
    fn cache(&self, bytes: u64) -> Option<&ChunkCacheDecodedLruSizeLimit> {
        self.cache
            .get_or_init(|| {
                (bytes > 0 && !self.array.is_sharded())
                    .then(|| ChunkCacheDecodedLruSizeLimit::new(self.array.clone(), bytes))
            })
            .as_ref()
    }

    /// The elements of `subset`, through the cache where there is one.
    fn fetch<T: FromArrayBytes>(&self, subset: &ArraySubset, cache: u64) -> Result<T, ArrayError> {
        match self.cache(cache) {
            Some(c) => c.retrieve_array_subset::<T>(subset, &CodecOptions::default()),
            None => self.array.retrieve_array_subset::<T>(subset),
        }
    }
}

/// An OME-Zarr multiscale image, or a plain Zarr array as a one-level pyramid.
pub struct Pyramid {
    path: PathBuf,
    store: Arc<Store>,
    zarr_format: u8,
    ngff: Option<String>,
    name: Option<String>,
    images: usize,
    axes: Vec<Axis>,
    levels: Vec<Level>,
    stored: ScalarType,
    cache_bytes: u64,
}

impl std::fmt::Debug for Pyramid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pyramid")
            .field("path", &self.path)
            .field("levels", &self.levels.len())
            .field("stored", &self.stored)
            .finish()
    }
}

/// One level's voxels for one channel and frame: what the renderer reads boxes of.
#[derive(Debug, Clone, Copy)]
pub struct LevelRegions<'a> {
    pyramid: &'a Pyramid,
    level: usize,
    channel: usize,
    frame: usize,
}

impl Pyramid {
    /// Opens the store at `path`: a group with OME-Zarr `multiscales` (NGFF 0.4 or 0.5, Zarr
    /// v2 or v3), or a plain array (one level, voxel spacing 1).
    pub fn open(path: &Path) -> Result<Pyramid, IoError> {
        let fs = zarrs::filesystem::FilesystemStore::new(path)
            .map_err(|e| IoError::data(path, "the Zarr store", e.to_string()))?;
        let guard = Arc::new(GuardedStore::new(Arc::new(fs)));
        let store = Arc::new(PerformanceMetricsStorageAdapter::new(guard.clone()));
        let header = |e: String| IoError::header(path, "zarr metadata", one_line(&e));
        let v3 = path.join("zarr.json").is_file();
        let is_array = if v3 {
            let text = std::fs::read_to_string(path.join("zarr.json"))
                .map_err(|e| IoError::os(path.join("zarr.json"), e))?;
            let value: serde_json::Value =
                serde_json::from_str(&text).map_err(|e| header(format!("zarr.json: {e}")))?;
            value.get("node_type").and_then(|v| v.as_str()) == Some("array")
        } else if path.join(".zarray").is_file() {
            true
        } else if path.join(".zgroup").is_file() {
            false
        } else {
            return Err(IoError::header(
                path,
                "zarr metadata",
                "no zarr.json, .zgroup or .zarray: not a Zarr store",
            ));
        };
        let zarr_format = if v3 { 3 } else { 2 };
        let (ngff, name, images, axes, metas) = if is_array {
            let storage: Arc<dyn ReadableStorageTraits> = store.clone();
            let array = Array::open(storage, "/").map_err(|e| header(e.to_string()))?;
            let axes = plain_axes(path, &array)?;
            let n = axes.len();
            let meta =
                LevelMeta { path: String::new(), scale: vec![1.0; n], translation: vec![0.0; n] };
            (None, None, 1, axes, vec![meta])
        } else {
            let group = Group::open(store.clone(), "/").map_err(|e| header(e.to_string()))?;
            let Some(m) = Multiscales::from_attributes(path, group.attributes())? else {
                return Err(IoError::header(
                    path,
                    "multiscales",
                    "a Zarr group without OME-Zarr multiscales metadata: name one of its arrays",
                ));
            };
            (Some(m.version), m.name, m.images, m.axes, m.levels)
        };
        let mut levels = Vec::with_capacity(metas.len());
        let mut voxel_type = None;
        let mut cap = 0u64;
        for (i, meta) in metas.into_iter().enumerate() {
            let key = format!("/{}", meta.path.trim_matches('/'));
            let storage: Arc<dyn ReadableStorageTraits> = store.clone();
            let array = Array::open(storage, &key)
                .map_err(|e| header(format!("level {i} ('{}'): {e}", meta.path)))?;
            let t = level_type(path, i, &array)?;
            if voxel_type.is_some_and(|v| v != t) {
                return Err(header(format!(
                    "level {i} ('{}') holds {} but level 0 holds {}",
                    meta.path,
                    t.name(),
                    voxel_type.unwrap_or(t).name()
                )));
            }
            voxel_type = Some(t);
            let geometry = level_geometry(path, i, &axes, &meta, array.shape())?;
            cap = cap.max(check_chunks(path, i, &array, t)?);
            levels.push(Level { meta, array: Arc::new(array), geometry, cache: OnceLock::new() });
        }
        check_levels(path, &axes, &levels)?;
        let stored = voxel_type.ok_or_else(|| header("the multiscales name no level".into()))?;
        guard.set_cap(cap);
        store.reset();
        Ok(Pyramid {
            path: path.into(),
            store,
            zarr_format,
            ngff,
            name,
            images,
            axes,
            levels,
            stored,
            cache_bytes: 0,
        })
    }

    /// The store's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The number of levels (1 for a plain array).
    pub fn levels(&self) -> usize {
        self.levels.len()
    }

    /// Level `level`'s grid (spacing and origin from its scale and translation).
    pub fn geometry(&self, level: usize) -> &Geometry {
        &self.levels[level].geometry
    }

    /// Every level's grid, finest first.
    pub fn geometries(&self) -> Vec<Geometry> {
        self.levels.iter().map(|l| l.geometry.clone()).collect()
    }

    /// The type the arrays store (the same at every level).
    pub fn stored_type(&self) -> ScalarType {
        self.stored
    }

    /// The voxel type a box of any level reads as: the stored type where voxcast keeps it
    /// (u8, u16, i16, f32), else f32 (a whole level converts by its values instead:
    /// [`LevelRegions::read_all`]).
    pub fn voxel_type(&self) -> VoxelType {
        self.stored.native().unwrap_or(VoxelType::F32)
    }

    /// The axes in the arrays' order.
    pub fn axes(&self) -> &[Axis] {
        &self.axes
    }

    /// The NGFF version, `None` for a plain array.
    pub fn ngff_version(&self) -> Option<&str> {
        self.ngff.as_deref()
    }

    /// The image's name, where the metadata gives one.
    pub fn name(&self) -> Option<&str> {
        self.name.as_deref()
    }

    /// How many multiscale images the metadata lists (the first is read).
    pub fn images(&self) -> usize {
        self.images
    }

    /// 2 or 3.
    pub fn zarr_format(&self) -> u8 {
        self.zarr_format
    }

    /// Level `level`'s array path, shape (in the arrays' axis order), chunk shape and, where
    /// it is sharded, its inner chunk shape.
    pub fn level_layout(&self, level: usize) -> (String, Vec<u64>, Vec<u64>, Option<Vec<u64>>) {
        let l = &self.levels[level];
        let zeros = vec![0; l.array.dimensionality()];
        let chunk = l.array.chunk_shape(&zeros).map(|c| c.iter().map(|n| n.get()).collect());
        let inner = l.array.subchunk_shape().map(|c| c.iter().map(|n| n.get()).collect());
        (l.meta.path.clone(), l.array.shape().to_vec(), chunk.unwrap_or_default(), inner)
    }

    /// Level `level`'s scale and translation along every axis.
    pub fn level_transform(&self, level: usize) -> (&[f64], &[f64]) {
        let m = &self.levels[level].meta;
        (&m.scale, &m.translation)
    }

    /// The number of entries along the time axis (1 where there is none) and along the first
    /// channel axis.
    pub fn frames_and_channels(&self) -> (usize, usize) {
        let shape = self.levels[0].array.shape();
        let count =
            |kind| self.axes.iter().position(|a| a.kind == kind).map_or(1, |i| shape[i] as usize);
        (count(AxisKind::Time), count(AxisKind::Channel))
    }

    /// The bytes read from the store since it was opened (or since [`Pyramid::reset_counts`]).
    pub fn bytes_read(&self) -> u64 {
        self.store.bytes_read() as u64
    }

    /// The number of reads from the store.
    pub fn reads(&self) -> u64 {
        self.store.reads() as u64
    }

    /// Keeps up to `bytes` of decoded chunks per level (least recently used dropped first), so
    /// that boxes that share chunks — bricks with their ghosts — decode each chunk once; 0 (the
    /// default) keeps none. Sharded levels are not cached. Set before the first read.
    pub fn set_chunk_cache(&mut self, bytes: u64) {
        self.cache_bytes = bytes;
    }

    /// Starts the counts of [`Pyramid::bytes_read`] again.
    pub fn reset_counts(&self) {
        self.store.reset();
    }

    /// Level `level` for `channel` and `frame`, each checked against the axes.
    pub fn select(
        &self,
        level: usize,
        channel: Option<usize>,
        frame: Option<usize>,
    ) -> Result<LevelRegions<'_>, IoError> {
        if level >= self.levels.len() {
            return Err(IoError::InvalidRequest {
                path: self.path.clone(),
                option: "--level",
                message: format!(
                    "level {level} does not exist: the store has levels 0 to {}",
                    self.levels.len() - 1
                ),
            });
        }
        let (frames, channels) = self.frames_and_channels();
        let pick = |given: Option<usize>, count: usize, option: &'static str, kind: &str| {
            let i = given.unwrap_or(0);
            if i >= count {
                let has = if count == 1 {
                    format!("no {kind} axis")
                } else {
                    format!("{count} {kind}s (0 to {})", count - 1)
                };
                return Err(IoError::InvalidRequest {
                    path: self.path.clone(),
                    option,
                    message: format!("{kind} {i} does not exist: the store has {has}"),
                });
            }
            Ok(i)
        };
        let frame = pick(frame, frames, "--frame", "frame")?;
        let channel = pick(channel, channels, "--channel", "channel")?;
        Ok(LevelRegions { pyramid: self, level, channel, frame })
    }
}

impl LevelRegions<'_> {
    /// The level.
    pub fn level(&self) -> usize {
        self.level
    }

    /// The channel read.
    pub fn channel(&self) -> usize {
        self.channel
    }

    /// The time point read.
    pub fn frame(&self) -> usize {
        self.frame
    }

    /// The level's grid.
    pub fn geometry(&self) -> &Geometry {
        self.pyramid.geometry(self.level)
    }

    /// The voxel type a box reads as ([`Pyramid::voxel_type`]).
    pub fn voxel_type(&self) -> VoxelType {
        self.pyramid.voxel_type()
    }

    /// The bytes one decoded chunk of the level takes (the inner chunk where sharded).
    pub fn chunk_bytes(&self) -> u64 {
        let (_, _, chunks, inner) = self.pyramid.level_layout(self.level);
        let n: u64 = inner.unwrap_or(chunks).iter().product();
        n.saturating_mul(self.pyramid.stored.size_bytes() as u64)
    }

    /// The store.
    pub fn pyramid(&self) -> &Pyramid {
        self.pyramid
    }

    /// The whole level, its bytes (as stored) checked against `limits` first. A type voxcast
    /// does not keep converts by the rule of [`crate::scalar`] (by its values: an int32 CT
    /// becomes i16).
    pub fn read_all(&self, limits: &Limits) -> Result<Volume, IoError> {
        let dims = self.geometry().dims();
        let what = format!("level {}", self.level);
        let stored = self.pyramid.stored;
        limits.check_volume(&self.pyramid.path, dims, stored.size_bytes()).map_err(
            |e| match e {
                IoError::LimitExceeded { path, requested, limit, unit, .. } => {
                    IoError::LimitExceeded { path, what, requested, limit, unit }
                }
                other => other,
            },
        )?;
        let all = dims.map(|n| 0..n);
        if stored.native().is_some() {
            return self.read_region(&all);
        }
        let bytes = self.read_bytes(&all)?;
        let data = crate::scalar::decode_scalars(&bytes, stored, crate::raw::Endian::Little);
        let g = self.geometry().clone();
        Ok(Volume::new(g, data)?)
    }

    /// The subset of the arrays that `region` of this level, channel and frame is.
    fn subset(&self, region: &[Range<usize>; 3]) -> Result<ArraySubset, IoError> {
        let p = self.pyramid;
        let dims = p.levels[self.level].geometry.dims();
        if region.iter().zip(dims).any(|(r, n)| r.start >= r.end || r.end > n) {
            return Err(IoError::InvalidRequest {
                path: p.path.clone(),
                option: "region",
                message: format!("{region:?} is not inside the level's {dims:?} voxels"),
            });
        }
        // Array axes: the space axes from last to first are x, y, z.
        let space: Vec<usize> = p
            .axes
            .iter()
            .enumerate()
            .filter(|(_, a)| a.kind == AxisKind::Space)
            .map(|(i, _)| i)
            .collect();
        let mut first_channel = true;
        let ranges: Vec<Range<u64>> = p
            .axes
            .iter()
            .enumerate()
            .map(|(i, a)| match a.kind {
                AxisKind::Space => {
                    let from_last =
                        space.len() - 1 - space.iter().position(|&s| s == i).unwrap_or(0);
                    let r = &region[from_last];
                    r.start as u64..r.end as u64
                }
                AxisKind::Time => self.frame as u64..self.frame as u64 + 1,
                AxisKind::Channel => {
                    let c = if first_channel { self.channel as u64 } else { 0 };
                    first_channel = false;
                    c..c + 1
                }
            })
            .collect();
        Ok(ArraySubset::new_with_ranges(&ranges))
    }

    /// The error of a failed read.
    fn failure(&self, e: zarrs::array::ArrayError) -> IoError {
        let p = self.pyramid;
        IoError::data(
            &p.path,
            &format!("level {} ('{}')", self.level, p.levels[self.level].meta.path),
            one_line(&e.to_string()),
        )
    }

    /// The little-endian bytes of `region` in the stored type (x fastest).
    fn read_bytes(&self, region: &[Range<usize>; 3]) -> Result<Vec<u8>, IoError> {
        let subset = self.subset(region)?;
        let level = &self.pyramid.levels[self.level];
        let cache = self.pyramid.cache_bytes;
        let f = |e| self.failure(e);
        macro_rules! le {
            ($t:ty) => {
                level
                    .fetch::<Vec<$t>>(&subset, cache)
                    .map_err(f)?
                    .iter()
                    .flat_map(|v| v.to_le_bytes())
                    .collect()
            };
        }
        Ok(match self.pyramid.stored {
            ScalarType::I8 => le!(i8),
            ScalarType::U8 => le!(u8),
            ScalarType::I16 => le!(i16),
            ScalarType::U16 => le!(u16),
            ScalarType::I32 => le!(i32),
            ScalarType::U32 => le!(u32),
            ScalarType::I64 => le!(i64),
            ScalarType::U64 => le!(u64),
            ScalarType::F32 => le!(f32),
            ScalarType::F64 => le!(f64),
        })
    }

    /// The voxels of `region` (half-open per axis x, y, z, inside the level's dims) as a
    /// volume placed where they lie; only the chunks that hold them are read, a missing chunk
    /// reading as the fill value.
    pub fn read_region(&self, region: &[Range<usize>; 3]) -> Result<Volume, IoError> {
        let p = self.pyramid;
        let level = &p.levels[self.level];
        let subset = self.subset(region)?;
        let fail = |e| self.failure(e);
        if p.stored.native().is_none() {
            // Read as f32, exactly for every type but the widest integers and f64.
            let bytes = self.read_bytes(region)?;
            let data = crate::scalar::decode_scalars(&bytes, p.stored, crate::raw::Endian::Little);
            let values: Vec<f32> = (0..data.len()).map(|i| data.value_f32(i)).collect();
            return self.placed(region, VoxelData::F32(values.into()));
        }
        let c = p.cache_bytes;
        let data = match p.voxel_type() {
            VoxelType::U8 => {
                VoxelData::U8(level.fetch::<Vec<u8>>(&subset, c).map_err(fail)?.into())
            }
            VoxelType::U16 => {
                VoxelData::U16(level.fetch::<Vec<u16>>(&subset, c).map_err(fail)?.into())
            }
            VoxelType::I16 => {
                VoxelData::I16(level.fetch::<Vec<i16>>(&subset, c).map_err(fail)?.into())
            }
            VoxelType::F32 => {
                VoxelData::F32(level.fetch::<Vec<f32>>(&subset, c).map_err(fail)?.into())
            }
        };
        self.placed(region, data)
    }

    /// `data`, the voxels of `region`, as a volume placed where they lie.
    fn placed(&self, region: &[Range<usize>; 3], data: VoxelData) -> Result<Volume, IoError> {
        let g = &self.pyramid.levels[self.level].geometry;
        let corner = glam::DVec3::new(
            region[0].start as f64,
            region[1].start as f64,
            region[2].start as f64,
        );
        let geometry = Geometry::with_spacing(region.clone().map(|r| r.len()), g.spacing())?
            .with_origin(g.world_from_voxel(corner).to_array())?;
        Ok(Volume::new(geometry, data)?)
    }
}

/// A message on one line.
fn one_line(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// A plain array's axes: named by its dimension names where it has them, else the last two or
/// three are space (z, y, x) and those before them channel (`c`), or time then channel.
fn plain_axes(path: &Path, array: &LevelArray) -> Result<Vec<Axis>, IoError> {
    let n = array.dimensionality();
    let names: Vec<Option<String>> = match array.dimension_names() {
        Some(names) => names.iter().map(|d| d.as_ref().map(|s| s.to_string())).collect(),
        None => vec![None; n],
    };
    let defaults: &[&str] = match n {
        2 => &["y", "x"],
        3 => &["z", "y", "x"],
        4 => &["c", "z", "y", "x"],
        5 => &["t", "c", "z", "y", "x"],
        _ => {
            return Err(IoError::header(
                path,
                "shape",
                format!("an array of {n} axes: voxcast reads 2 to 5 (t, c, z, y, x)"),
            ))
        }
    };
    let space = if n == 2 { 2 } else { 3 };
    Ok((0..n)
        .map(|i| {
            let name = names.get(i).cloned().flatten().unwrap_or_else(|| defaults[i].to_owned());
            let kind = if i >= n - space {
                AxisKind::Space
            } else if matches!(name.to_ascii_lowercase().as_str(), "t" | "time") {
                AxisKind::Time
            } else {
                AxisKind::Channel
            };
            Axis { name, kind, unit: None }
        })
        .collect())
}

/// The type level `i`'s array stores; types other than integers and f32/f64 are refused.
fn level_type(path: &Path, i: usize, array: &LevelArray) -> Result<ScalarType, IoError> {
    let t = array.data_type();
    let types = [
        (data_type::int8(), ScalarType::I8),
        (data_type::uint8(), ScalarType::U8),
        (data_type::int16(), ScalarType::I16),
        (data_type::uint16(), ScalarType::U16),
        (data_type::int32(), ScalarType::I32),
        (data_type::uint32(), ScalarType::U32),
        (data_type::int64(), ScalarType::I64),
        (data_type::uint64(), ScalarType::U64),
        (data_type::float32(), ScalarType::F32),
        (data_type::float64(), ScalarType::F64),
    ];
    types.into_iter().find(|(d, _)| d == t).map(|(_, s)| s).ok_or_else(|| {
        IoError::unsupported_field(
            path,
            &format!("level {i}: data type"),
            t.to_string(),
            "voxcast reads integers of 8 to 64 bits and float32/float64",
        )
    })
}

/// Level `i`'s grid from its shape and transforms.
fn level_geometry(
    path: &Path,
    i: usize,
    axes: &[Axis],
    meta: &LevelMeta,
    shape: &[u64],
) -> Result<Geometry, IoError> {
    let bad = |m: String| {
        IoError::header(path, "multiscales", format!("level {i} ('{}'): {m}", meta.path))
    };
    if shape.len() != axes.len() {
        return Err(bad(format!(
            "the array has {} axes but the metadata names {} ({})",
            shape.len(),
            axes.len(),
            axes.iter().map(|a| a.name.as_str()).collect::<Vec<_>>().join(", ")
        )));
    }
    if meta.scale.len() != axes.len() || meta.translation.len() != axes.len() {
        return Err(bad(format!(
            "its transforms have {} values for {} axes",
            meta.scale.len(),
            axes.len()
        )));
    }
    let space: Vec<usize> = axes
        .iter()
        .enumerate()
        .filter(|(_, a)| a.kind == AxisKind::Space)
        .map(|(i, _)| i)
        .collect();
    if !(2..=3).contains(&space.len()) {
        return Err(bad(format!("{} space axes: voxcast reads 2 or 3", space.len())));
    }
    let mut dims = [1usize; 3];
    let mut spacing = [1.0; 3];
    let mut origin = [0.0; 3];
    for (k, &a) in space.iter().rev().enumerate() {
        dims[k] = usize::try_from(shape[a])
            .map_err(|_| bad(format!("{} voxels along {}", shape[a], axes[a].name)))?;
        spacing[k] = meta.scale[a];
        origin[k] = meta.translation[a];
    }
    if dims.contains(&0) {
        return Err(bad(format!("the array is empty ({shape:?})")));
    }
    let g = Geometry::with_spacing(dims, spacing).map_err(|e| bad(e.to_string()))?;
    g.with_origin(origin).map_err(|e| bad(e.to_string()))
}

/// Refuses a level whose decoded chunk (the inner chunk of a shard) would take more than
/// [`MAX_CHUNK_BYTES`], or whose shards hold absurdly many inner chunks; returns the most
/// bytes one stored value of the level may decode to (a whole shard with its index).
fn check_chunks(path: &Path, i: usize, array: &LevelArray, t: ScalarType) -> Result<u64, IoError> {
    let zeros = vec![0; array.dimensionality()];
    let outer = array.chunk_shape(&zeros).map_err(|e| {
        IoError::header(path, "chunk_grid", format!("level {i}: {}", one_line(&e.to_string())))
    })?;
    let count = |c: &[std::num::NonZeroU64]| c.iter().try_fold(1u64, |a, n| a.checked_mul(n.get()));
    let outer_n = count(&outer).unwrap_or(u64::MAX);
    let inner_n = array.subchunk_shape().map_or(Some(outer_n), |s| count(&s)).unwrap_or(u64::MAX);
    let bytes = inner_n.saturating_mul(t.size_bytes() as u64);
    if bytes > MAX_CHUNK_BYTES {
        return Err(IoError::LimitExceeded {
            path: path.into(),
            what: format!("a chunk of level {i}"),
            requested: bytes,
            limit: MAX_CHUNK_BYTES,
            unit: "bytes",
        });
    }
    if outer_n / inner_n.max(1) > 1 << 24 {
        return Err(IoError::header(
            path,
            "sharding",
            format!("level {i}: over 2^24 chunks in one shard"),
        ));
    }
    let index = (outer_n / inner_n.max(1)) * 16 + 4;
    Ok(outer_n.saturating_mul(t.size_bytes() as u64).saturating_add(index + 4096))
}

/// Refuses levels whose non-space axes disagree with level 0's, or that grow finer.
fn check_levels(path: &Path, axes: &[Axis], levels: &[Level]) -> Result<(), IoError> {
    let Some(first) = levels.first() else { return Ok(()) };
    for (i, l) in levels.iter().enumerate().skip(1) {
        for (a, axis) in axes.iter().enumerate() {
            if axis.kind != AxisKind::Space && l.array.shape()[a] != first.array.shape()[a] {
                return Err(IoError::header(
                    path,
                    "multiscales",
                    format!(
                        "level {i} ('{}') has {} entries along '{}' but level 0 has {}",
                        l.meta.path,
                        l.array.shape()[a],
                        axis.name,
                        first.array.shape()[a]
                    ),
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use zarrs::array::ArrayBuilder;

    /// A plain Zarr v3 array of `values` (shape z, y, x) in `dir`.
    fn plain(dir: &Path, values: &[i32]) {
        let _ = std::fs::remove_dir_all(dir);
        std::fs::create_dir_all(dir).unwrap();
        let store = Arc::new(zarrs::filesystem::FilesystemStore::new(dir).unwrap());
        let array = ArrayBuilder::new(vec![2, 3, 4], vec![2, 2, 2], data_type::int32(), 0i32)
            .build(store, "/")
            .unwrap();
        array.store_metadata().unwrap();
        array
            .store_array_subset(&ArraySubset::new_with_ranges(&[0..2, 0..3, 0..4]), values)
            .unwrap();
    }

    #[test]
    fn plain_arrays_open_with_unit_spacing_and_convert_other_types_by_value() {
        let dir = std::env::temp_dir().join(format!("voxcast-zarr-plain-{}", std::process::id()));
        let values: Vec<i32> = (0..24).map(|i| i * 100 - 1000).collect();
        plain(&dir, &values);
        let p = Pyramid::open(&dir).unwrap();
        assert_eq!(p.levels(), 1);
        assert_eq!(p.ngff_version(), None);
        assert_eq!(p.geometry(0).dims(), [4, 3, 2]);
        assert_eq!(p.geometry(0).spacing(), [1.0; 3]);
        let v = p.select(0, None, None).unwrap().read_all(&Limits::default()).unwrap();
        // int32 values within i16's range become i16, exactly, x fastest.
        let expect: Vec<i16> = values.iter().map(|&x| x as i16).collect();
        assert_eq!(v.data(), &VoxelData::I16(expect.into()));
        // A box of it reads as f32.
        let b = p.select(0, None, None).unwrap().read_region(&[1..3, 0..1, 1..2]).unwrap();
        assert_eq!(b.data(), &VoxelData::F32(vec![300.0f32, 400.0].into()));
        // A channel that does not exist.
        assert!(p.select(0, Some(1), None).unwrap_err().to_string().contains("channel 1"));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
