//! Out-of-core input: a file's voxels read brick by brick, never whole.
//!
//! [`RawBricks`] opens voxels that lie uncompressed and in order in a file — a raw file, or
//! what a raw-encoded NRRD, MetaImage or NIfTI header places ([`crate::open::placement`]),
//! the file's size checked against them — and reads any box of its voxels on its own, row by row
//! with positioned reads, so that only the box is ever in memory. [`RawBricks::summary`]
//! streams the file once, z slice by z slice, for the whole range of values and each brick's
//! range over the voxels it holds (ghosts included), which tells a renderer which bricks a
//! transfer function makes invisible; the summary is cached in a cache folder (never beside
//! or inside the input, which is never modified) under a name made of the file's path, size,
//! modification time and the brick layout, and is rebuilt when any of them changes.

use std::fs::File;
use std::io::Read;
use std::ops::Range;
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use voxcast::volume::{BrickGrid, Geometry, Histogram, Span, ValueRange, VoxelData, VoxelType};
use voxcast::{with_voxels, Volume};

use crate::raw::{decode, Endian, RawOptions};
use crate::IoError;

/// Voxels that can be read a box at a time: a raw file ([`RawBricks`]), a level of a Zarr
/// pyramid ([`crate::zarr::LevelRegions`]), a volume in memory.
pub trait Regions: Sync {
    /// The grid.
    fn geometry(&self) -> &Geometry;
    /// The voxel type.
    fn voxel_type(&self) -> VoxelType;
    /// The voxels of `region` (half-open per axis, inside the dims) as a volume placed where
    /// they lie in the grid.
    fn read_region(&self, region: &[Range<usize>; 3]) -> Result<Volume, IoError>;
    /// What a summary of these voxels depends on, as text (the file, its size and time, the
    /// layout), where it can be cached; `None` where it cannot.
    fn cache_key(&self) -> Option<String> {
        None
    }
    /// The patient space the grid is in, where the source names one.
    fn space(&self) -> Option<crate::AnatomicalSpace> {
        None
    }
    /// The side along y and z of the tiles a pass over every voxel should read
    /// ([`for_each_tile`]): a chunked source's chunk side, so that each chunk decodes once.
    fn tile_side(&self) -> usize {
        TILE
    }
}

/// The summary of `source` for `grid` with `ghost` layers per brick: from the cache folder
/// where a summary of the same voxels and layout is there, else streamed and cached (a cache
/// that cannot be written is skipped).
pub fn summary(
    source: &dyn Regions,
    grid: &BrickGrid,
    ghost: usize,
    cache: Option<&Path>,
) -> Result<Summary, IoError> {
    let key = source.cache_key().map(|k| format!("{k} {} {ghost}", grid.size()));
    let file = cache.zip(key.as_ref()).map(|(c, k)| c.join(format!("{:016x}.json", fnv(k))));
    if let (Some(f), Some(key)) = (&file, &key) {
        if let Ok(text) = std::fs::read_to_string(f) {
            if let Ok(c) = serde_json::from_str::<Cached>(&text) {
                if &c.key == key && c.summary.bricks.len() == grid.len() {
                    return Ok(c.summary);
                }
            }
        }
    }
    let summary = scan(source, grid, ghost)?;
    if let (Some(f), Some(key)) = (&file, key) {
        let cached = Cached { key, summary: summary.clone() };
        if let Ok(text) = serde_json::to_string(&cached) {
            let _ = f.parent().map(std::fs::create_dir_all);
            let _ = crate::atomic::write_bytes_atomically(f, text.as_bytes());
        }
    }
    Ok(summary)
}

/// The side of the tiles a pass over a source reads (whole rows along x, this many along y
/// and z): a 64 × 64 × nx tile of a 4096-wide u16 volume takes 32 MiB.
const TILE: usize = 64;

/// Calls `each` with every tile of `source` in turn (x whole, [`Regions::tile_side`] along y
/// and z).
pub fn for_each_tile(
    source: &dyn Regions,
    mut each: impl FnMut(&[Range<usize>; 3], &Volume) -> Result<(), IoError>,
) -> Result<(), IoError> {
    let [nx, ny, nz] = source.geometry().dims();
    let side = source.tile_side().max(1);
    for z in (0..nz).step_by(side) {
        for y in (0..ny).step_by(side) {
            let tile = [0..nx, y..(y + side).min(ny), z..(z + side).min(nz)];
            let v = source.read_region(&tile)?;
            each(&tile, &v)?;
        }
    }
    Ok(())
}

/// The histogram of every voxel of `source` over `range` in `bins` bins, in one pass.
pub fn histogram(
    source: &dyn Regions,
    range: ValueRange,
    bins: usize,
) -> Result<Histogram, IoError> {
    let mut total: Option<Histogram> = None;
    for_each_tile(source, |_, v| {
        let h = with_voxels!(v.data(), v => Histogram::of(v, range, bins));
        match &mut total {
            None => total = Some(h),
            Some(t) => t.counts.iter_mut().zip(&h.counts).for_each(|(a, b)| *a += b),
        }
        Ok(())
    })?;
    Ok(total.unwrap_or(Histogram { min: range.min, max: range.max, counts: vec![0; bins.max(1)] }))
}

/// One pass over `source`, tile by tile: the whole range and each brick's.
fn scan(source: &dyn Regions, grid: &BrickGrid, ghost: usize) -> Result<Summary, IoError> {
    let dims = source.geometry().dims();
    let bricks: Vec<[Range<usize>; 3]> = grid.bricks().map(|b| b.held(ghost, dims)).collect();
    let mut spans = vec![Span::EMPTY; bricks.len()];
    let (mut lo, mut hi, mut sum, mut n) = (f32::INFINITY, f32::NEG_INFINITY, 0.0f64, 0u64);
    for_each_tile(source, |tile, v| {
        let data = v.data();
        let [tx, ty, _] = v.dims();
        let mut s = 0.0f64;
        for i in 0..v.geometry().voxel_count() {
            let x = data.value_f32(i);
            if !x.is_nan() {
                lo = lo.min(x);
                hi = hi.max(x);
                s += x as f64;
                n += 1;
            }
        }
        sum += s;
        // Each brick overlapping the tile takes the voxels they share.
        let meet = |a: &Range<usize>, b: &Range<usize>| a.start.max(b.start)..a.end.min(b.end);
        for (b, held) in bricks.iter().enumerate() {
            let m = [meet(&held[0], &tile[0]), meet(&held[1], &tile[1]), meet(&held[2], &tile[2])];
            if m.iter().any(|r| r.is_empty()) {
                continue;
            }
            let mut span = spans[b];
            for k in m[2].clone() {
                for j in m[1].clone() {
                    let row = tx * ((j - tile[1].start) + ty * (k - tile[2].start));
                    for i in m[0].clone() {
                        let x = data.value_f32(row + i - tile[0].start);
                        span = if x.is_nan() { Span::ALL } else { span.union(Span::new(x, x)) };
                    }
                }
            }
            spans[b] = span;
        }
        Ok(())
    })?;
    let (min, max, mean) =
        if n == 0 { (0.0, 0.0, 0.0) } else { (lo as f64, hi as f64, sum / n as f64) };
    Ok(Summary { min, max, mean, bricks: spans.iter().map(|s| [s.min, s.max]).collect() })
}

impl Regions for RawBricks {
    fn geometry(&self) -> &Geometry {
        RawBricks::geometry(self)
    }
    fn voxel_type(&self) -> VoxelType {
        RawBricks::voxel_type(self)
    }
    fn read_region(&self, region: &[Range<usize>; 3]) -> Result<Volume, IoError> {
        RawBricks::read_region(self, region)
    }
    fn cache_key(&self) -> Option<String> {
        self.cache_key().ok()
    }
    fn space(&self) -> Option<crate::AnatomicalSpace> {
        self.space
    }
}

impl Regions for Volume {
    fn geometry(&self) -> &Geometry {
        Volume::geometry(self)
    }
    fn voxel_type(&self) -> VoxelType {
        Volume::voxel_type(self)
    }
    fn read_region(&self, region: &[Range<usize>; 3]) -> Result<Volume, IoError> {
        Ok(self.region(region)?)
    }
}

/// A raw file whose voxels are read a box at a time.
#[derive(Debug)]
pub struct RawBricks {
    path: PathBuf,
    file: File,
    geometry: Geometry,
    voxel_type: VoxelType,
    header: u64,
    endian: Endian,
    space: Option<crate::AnatomicalSpace>,
}

/// What one streaming pass over the voxels finds: the whole range and each brick's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Smallest and largest value and the mean (NaN voxels ignored).
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Mean of the values.
    pub mean: f64,
    /// Per brick (in [`BrickGrid::bricks`] order), the `[min, max]` of the voxels it holds;
    /// `[−∞, +∞]` where one is NaN (never skipped).
    pub bricks: Vec<[f32; 2]>,
}

impl Summary {
    /// The whole range as the renderer takes it.
    pub fn range(&self) -> ValueRange {
        ValueRange { min: self.min, max: self.max, mean: self.mean }
    }

    /// Brick `i`'s span.
    pub fn span(&self, i: usize) -> Span {
        Span::new(self.bricks[i][0], self.bricks[i][1])
    }
}

/// The cache file's contents: the summary and what it was made from.
#[derive(Serialize, Deserialize)]
struct Cached {
    key: String,
    summary: Summary,
}

/// Where a file's voxels lie, uncompressed and in order (x fastest): what a header-and-raw
/// format's header says ([`crate::nrrd::placement`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Placement {
    /// The file that holds the voxels.
    pub file: PathBuf,
    /// Where they begin.
    pub offset: u64,
    /// The grid.
    pub geometry: Geometry,
    /// Their type.
    pub voxel_type: VoxelType,
    /// Their byte order.
    pub endian: Endian,
    /// The patient space the grid is in, where the header names one.
    pub space: Option<crate::AnatomicalSpace>,
}

/// Where `bytes` of voxels start in `file` when they end at its end (NRRD's `byte skip: -1`,
/// MetaImage's `HeaderSize = -1`); a file shorter than them is a size mismatch.
pub(crate) fn end_aligned(file: &Path, bytes: u64) -> Result<u64, IoError> {
    let len = std::fs::metadata(file).map_err(|e| IoError::os(file, e))?.len();
    len.checked_sub(bytes).ok_or_else(|| IoError::SizeMismatch {
        path: file.into(),
        expected: bytes,
        found: len,
        what: "the voxels the header names".into(),
    })
}

impl RawBricks {
    /// The voxels `placement` describes, the file's size checked against them.
    pub fn at(placement: Placement) -> Result<Self, IoError> {
        let Placement { file: path, offset, geometry, voxel_type, endian, space } = placement;
        let file = File::open(&path).map_err(|e| IoError::os(&path, e))?;
        let found = file.metadata().map_err(|e| IoError::os(&path, e))?.len();
        let need = (geometry.voxel_count() as u64)
            .checked_mul(voxel_type.size_bytes() as u64)
            .and_then(|b| b.checked_add(offset));
        if need.is_none_or(|n| found < n) {
            return Err(IoError::SizeMismatch {
                path,
                expected: need.unwrap_or(u64::MAX),
                found,
                what: format!("{:?} {voxel_type} voxels from byte {offset}", geometry.dims()),
            });
        }
        Ok(RawBricks { path, file, geometry, voxel_type, header: offset, endian, space })
    }

    /// Opens `path` with the layout `options` gives (or its name), checking its size.
    pub fn open(path: &Path, options: &RawOptions) -> Result<Self, IoError> {
        Self::at(crate::raw::placement(path, options)?)
    }

    /// The grid.
    pub fn geometry(&self) -> &Geometry {
        &self.geometry
    }

    /// The voxel type.
    pub fn voxel_type(&self) -> VoxelType {
        self.voxel_type
    }

    /// The patient space the grid is in, where the header names one.
    pub fn space(&self) -> Option<crate::AnatomicalSpace> {
        self.space
    }

    /// The bytes of the voxels `region` (half-open per axis) take in memory.
    pub fn region_bytes(&self, region: &[Range<usize>; 3]) -> u64 {
        region.iter().map(|r| r.len() as u64).product::<u64>() * self.voxel_type.size_bytes() as u64
    }

    /// The voxels `region` (half-open per axis, inside the dims) as a volume placed where
    /// they lie in the file's grid; read a row at a time into their typed buffer, so that
    /// reading takes the region's voxels and one row.
    pub fn read_region(&self, region: &[Range<usize>; 3]) -> Result<Volume, IoError> {
        let little = self.endian == Endian::Little;
        // One arm per type: the row's bytes turned into values of the file's byte order.
        macro_rules! typed {
            ($t:ty) => {
                self.read_typed(region, |b| {
                    if little {
                        <$t>::from_le_bytes(b)
                    } else {
                        <$t>::from_be_bytes(b)
                    }
                })?
                .into()
            };
        }
        let data = match self.voxel_type {
            VoxelType::U8 => VoxelData::U8(typed!(u8)),
            VoxelType::U16 => VoxelData::U16(typed!(u16)),
            VoxelType::I16 => VoxelData::I16(typed!(i16)),
            VoxelType::F32 => VoxelData::F32(typed!(f32)),
        };
        let dims = region.clone().map(|r| r.len());
        let corner = glam::DVec3::new(
            region[0].start as f64,
            region[1].start as f64,
            region[2].start as f64,
        );
        let geometry = Geometry::with_spacing(dims, self.geometry.spacing())?
            .with_direction(self.geometry.direction())?
            .with_origin(self.geometry.world_from_voxel(corner).to_array())?;
        Ok(Volume::new(geometry, data)?)
    }

    /// The voxels of `region` in order, each of `N` bytes turned into a `T` by `value`.
    fn read_typed<T, const N: usize>(
        &self,
        region: &[Range<usize>; 3],
        value: impl Fn([u8; N]) -> T,
    ) -> Result<Vec<T>, IoError> {
        let [nx, ny, _] = self.geometry.dims();
        let row = region[0].len();
        let mut out = Vec::with_capacity(region.iter().map(|r| r.len()).product());
        let mut bytes = vec![0u8; row * N];
        for k in region[2].clone() {
            for j in region[1].clone() {
                let voxel = (k as u64 * ny as u64 + j as u64) * nx as u64 + region[0].start as u64;
                self.file
                    .read_exact_at(&mut bytes, self.header + voxel * N as u64)
                    .map_err(|e| IoError::os(&self.path, e))?;
                out.extend(bytes.chunks_exact(N).map(|c| value(c.try_into().expect("N bytes"))));
            }
        }
        Ok(out)
    }

    /// The summary for `grid` with `ghost` layers per brick ([`summary`]).
    pub fn summary(
        &self,
        grid: &BrickGrid,
        ghost: usize,
        cache: Option<&Path>,
    ) -> Result<Summary, IoError> {
        summary(self, grid, ghost, cache)
    }

    /// What the summary depends on, as text.
    fn cache_key(&self) -> Result<String, IoError> {
        let meta = self.file.metadata().map_err(|e| IoError::os(&self.path, e))?;
        let modified = meta
            .modified()
            .ok()
            .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
            .map_or(0, |d| d.as_nanos());
        let path = std::fs::canonicalize(&self.path).unwrap_or_else(|_| self.path.clone());
        Ok(format!(
            "v2 {} {} {modified} {:?} {} {} {:?}",
            path.display(),
            meta.len(),
            self.geometry.dims(),
            self.voxel_type,
            self.header,
            self.endian,
        ))
    }

    /// Calls `each` with the voxels of every z slice in turn, decoded (one slice in memory).
    pub fn for_each_slice(
        &self,
        mut each: impl FnMut(&VoxelData) -> std::io::Result<()>,
    ) -> Result<(), IoError> {
        let [nx, ny, nz] = self.geometry.dims();
        let mut file = &self.file;
        std::io::Seek::seek(&mut file, std::io::SeekFrom::Start(self.header))
            .map_err(|e| IoError::os(&self.path, e))?;
        let mut bytes = vec![0u8; nx * ny * self.voxel_type.size_bytes()];
        for _ in 0..nz {
            file.read_exact(&mut bytes).map_err(|e| IoError::os(&self.path, e))?;
            each(&decode(&bytes, self.voxel_type, self.endian))
                .map_err(|e| IoError::os(&self.path, e))?;
        }
        Ok(())
    }

    /// Writes the file to `out` as an attached-header NRRD (`nrrd`) or a little-endian raw
    /// file, slice by slice, whole or not at all.
    pub fn convert(
        &self,
        out: &Path,
        nrrd: Option<&crate::nrrd::NrrdWriteOptions>,
    ) -> Result<(), IoError> {
        use std::io::Write;
        let mut failure = None;
        crate::atomic::write_atomically(out, |w| {
            let gzip = nrrd.is_some_and(|o| o.encoding == crate::nrrd::NrrdEncoding::Gzip);
            if let Some(options) = nrrd {
                let header = crate::nrrd::nrrd_header_for(&self.geometry, self.voxel_type, options);
                w.write_all(header.as_bytes())?;
            }
            let result = if gzip {
                let mut gz = flate2::write::GzEncoder::new(w, flate2::Compression::default());
                let r = self.for_each_slice(|d| crate::nrrd::write_voxels(&mut gz, d));
                gz.finish()?;
                r
            } else {
                self.for_each_slice(|d| crate::nrrd::write_voxels(w, d))
            };
            result.map_err(|e| {
                failure = Some(e);
                std::io::Error::other("reading the input failed")
            })
        })
        .map_err(|e| failure.take().unwrap_or(e))
    }

    /// The histogram of every voxel over `range` in `bins` bins, in one pass ([`histogram`]).
    pub fn histogram(&self, range: ValueRange, bins: usize) -> Result<Histogram, IoError> {
        histogram(self, range, bins)
    }
}

/// FNV-1a of `text`: a stable name for a cache file.
fn fnv(text: &str) -> u64 {
    text.bytes()
        .fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regions_and_summaries_match_the_whole_file() {
        let dir = std::env::temp_dir().join(format!("voxcast-rawbricks-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("v_9x7x5_u16.raw");
        let g = Geometry::with_spacing([9, 7, 5], [0.5, 1.0, 2.0]).unwrap();
        let whole = Volume::from_fn(g, VoxelType::U16, |i, j, k| (i * 3 + j * 50 + k * 700) as f32);
        crate::raw::write_raw(&path, &whole).unwrap();
        let options = RawOptions { spacing: Some([0.5, 1.0, 2.0]), ..RawOptions::default() };
        let file = RawBricks::open(&path, &options).unwrap();
        let grid = BrickGrid::new([9, 7, 5], 3).unwrap();
        let cache = dir.join("cache");
        let summary = file.summary(&grid, 1, Some(&cache)).unwrap();
        assert_eq!(summary.range(), whole.value_range());
        assert_eq!(file.histogram(whole.value_range(), 7).unwrap(), whole.histogram(7));
        for (i, brick) in grid.bricks().enumerate() {
            let held = brick.held(1, whole.dims());
            let read = file.read_region(&held).unwrap();
            assert_eq!(read, whole.region(&held).unwrap(), "brick {:?}", brick.index);
            let r = read.value_range();
            assert_eq!(summary.span(i), Span::new(r.min as f32, r.max as f32));
        }
        // The second time from the cache.
        assert_eq!(std::fs::read_dir(&cache).unwrap().count(), 1);
        assert_eq!(file.summary(&grid, 1, Some(&cache)).unwrap(), summary);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
