//! Writing an OME-Zarr 0.5 pyramid (Zarr v3 arrays), streamed a chunk (or shard) at a time.
//!
//! Level 0 is the input's voxels; each next level is the 2× block mean of the one before
//! ([`super::downsample`]), read back from the store as it is written, so that no more than a
//! few chunks' voxels are in memory whatever the input's size. Level k's `scale` is its voxel
//! size and its `translation` the centre of its first voxel: the NGFF half-voxel rule
//! (`t_k = t_(k−1) + (f − 1)/2 · s_(k−1)` along an axis halved by f). The store is written into
//! a folder beside the output and renamed into place at the end: whole or not at all.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Arc;

use rayon::prelude::*;
use serde_json::json;
use voxcast::volume::{VoxelData, VoxelType};
use voxcast::Volume;
use zarrs::array::codec::{
    BloscCodec, BloscCompressionLevel, BloscCompressor, BloscShuffleMode, GzipCodec, ZstdCodec,
};
use zarrs::array::{data_type, Array, ArrayBuilder, ArraySubset, BytesToBytesCodecTraits};
use zarrs::filesystem::FilesystemStore;
use zarrs::group::GroupBuilder;

use super::downsample;
use crate::bricks::Regions;
use crate::IoError;

/// The compression of each chunk.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Codec {
    /// zstd, level 3.
    Zstd,
    /// gzip, level 5.
    Gzip,
    /// blosc with zstd inside, level 5, byte shuffle.
    Blosc,
    /// Uncompressed.
    None,
}

impl FromStr for Codec {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "zstd" => Ok(Codec::Zstd),
            "gzip" => Ok(Codec::Gzip),
            "blosc" => Ok(Codec::Blosc),
            "none" | "raw" => Ok(Codec::None),
            _ => Err(format!("codec '{s}' must be zstd, gzip, blosc or none")),
        }
    }
}

/// How many levels to write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LevelCount {
    /// Until the coarsest level fits in one chunk.
    Auto,
    /// This many (level 0 included).
    Exactly(usize),
}

impl FromStr for LevelCount {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s.eq_ignore_ascii_case("auto") {
            return Ok(LevelCount::Auto);
        }
        match s.parse::<usize>() {
            Ok(n) if (1..=MAX_LEVELS).contains(&n) => Ok(LevelCount::Exactly(n)),
            _ => Err(format!("levels '{s}' must be auto or a count from 1 to {MAX_LEVELS}")),
        }
    }
}

/// The most levels a pyramid may have.
pub const MAX_LEVELS: usize = 24;

/// The OME-Zarr version written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ngff {
    /// NGFF 0.4: Zarr v2 arrays (`.zarray`, `/` chunk keys), the metadata in `.zattrs`; no
    /// sharding (Zarr v2 has none).
    V0_4,
    /// OME-Zarr 0.5: Zarr v3 arrays, the metadata under `ome` in `zarr.json`.
    V0_5,
}

impl FromStr for Ngff {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "0.4" => Ok(Ngff::V0_4),
            "0.5" => Ok(Ngff::V0_5),
            _ => Err(format!("NGFF version '{s}' must be 0.4 (Zarr v2) or 0.5 (Zarr v3)")),
        }
    }
}

/// How to write a pyramid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PyramidOptions {
    /// The chunk side, voxels (the inner chunk where sharded).
    pub chunk: usize,
    /// The number of levels.
    pub levels: LevelCount,
    /// The compression of each chunk.
    pub codec: Codec,
    /// The shard side, voxels (a multiple of the chunk), where chunks are grouped into shards.
    pub shard: Option<usize>,
    /// The OME-Zarr version.
    pub ngff: Ngff,
}

impl Default for PyramidOptions {
    fn default() -> Self {
        PyramidOptions {
            chunk: 128,
            levels: LevelCount::Auto,
            codec: Codec::Zstd,
            shard: None,
            ngff: Ngff::V0_5,
        }
    }
}

/// One planned level.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedLevel {
    /// Voxels along x, y, z.
    pub dims: [usize; 3],
    /// Voxel size along x, y, z.
    pub spacing: [f64; 3],
    /// The centre of voxel 0.
    pub origin: [f64; 3],
    /// The factor along x, y, z from the level before (1 for level 0).
    pub factors: [usize; 3],
}

/// What was written.
#[derive(Debug, Clone, PartialEq)]
pub struct Written {
    /// The levels.
    pub levels: Vec<PlannedLevel>,
    /// The bytes of the stored chunks.
    pub stored_bytes: u64,
    /// Things the user should know (one line each).
    pub warnings: Vec<String>,
}

/// The levels of a pyramid of a grid of `dims`, `spacing`, `origin`.
pub fn plan(
    dims: [usize; 3],
    spacing: [f64; 3],
    origin: [f64; 3],
    options: &PyramidOptions,
) -> Result<Vec<PlannedLevel>, String> {
    let mut levels = vec![PlannedLevel { dims, spacing, origin, factors: [1; 3] }];
    loop {
        let last = levels.last().cloned().unwrap_or_else(|| unreachable!());
        let done = match options.levels {
            LevelCount::Auto => {
                last.dims.iter().all(|&n| n <= options.chunk) || levels.len() == MAX_LEVELS
            }
            LevelCount::Exactly(n) => levels.len() >= n,
        };
        if done {
            return Ok(levels);
        }
        if last.dims.iter().all(|&n| n == 1) {
            return Err(format!(
                "{} levels asked for, but level {} is one voxel: at most {} levels",
                match options.levels {
                    LevelCount::Exactly(n) => n,
                    LevelCount::Auto => levels.len(),
                },
                levels.len() - 1,
                levels.len()
            ));
        }
        let f = downsample::factors(last.dims, last.spacing);
        levels.push(PlannedLevel {
            dims: downsample::next_dims(last.dims, f),
            spacing: std::array::from_fn(|a| last.spacing[a] * f[a] as f64),
            origin: std::array::from_fn(|a| {
                last.origin[a] + (f[a] as f64 - 1.0) / 2.0 * last.spacing[a]
            }),
            factors: f,
        });
    }
}

/// Writes `source` as an OME-Zarr 0.5 pyramid at `out`, calling `progress(done, total)` as
/// chunks are written.
pub fn write_pyramid(
    source: &dyn Regions,
    out: &Path,
    name: &str,
    options: &PyramidOptions,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Written, IoError> {
    let invalid = |option: &'static str, message: String| IoError::InvalidRequest {
        path: out.into(),
        option,
        message,
    };
    if options.chunk == 0 || options.chunk > 1024 {
        return Err(invalid(
            "--chunk",
            format!("the chunk side {} must be from 1 to 1024", options.chunk),
        ));
    }
    if options.shard.is_some() && options.ngff == Ngff::V0_4 {
        return Err(invalid("--shard", "sharding needs Zarr v3: write NGFF 0.5".into()));
    }
    if let Some(s) = options.shard {
        if s == 0 || s % options.chunk != 0 || s / options.chunk > 64 {
            return Err(invalid(
                "--shard",
                format!("the shard side {s} must be a multiple of the chunk side {} (at most 64 times it)", options.chunk),
            ));
        }
    }
    let g = source.geometry();
    let mut warnings = Vec::new();
    let identity = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    if g.direction() != identity {
        warnings.push(format!(
            "the grid's direction {:?} is not kept: OME-Zarr 0.5 has no rotation, so the pyramid's axes are the voxel axes",
            g.direction()
        ));
    }
    let levels =
        plan(g.dims(), g.spacing(), g.origin(), options).map_err(|m| invalid("--levels", m))?;
    let parent = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let file_name = out.file_name().and_then(|n| n.to_str()).unwrap_or("out.ome.zarr");
    let temp = parent.join(format!(".{file_name}.partial-{}", std::process::id()));
    let result = write_into(source, &temp, name, options, &levels, progress);
    let stored = match result {
        Ok(bytes) => bytes,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&temp);
            return Err(e);
        }
    };
    replace_dir(&temp, out)?;
    Ok(Written { levels, stored_bytes: stored, warnings })
}

/// Moves the finished store `temp` to `out`, replacing what was there.
fn replace_dir(temp: &Path, out: &Path) -> Result<(), IoError> {
    let old = out.with_extension(format!("old-{}", std::process::id()));
    let had = out.exists();
    if had {
        std::fs::rename(out, &old).map_err(|e| IoError::os(out, e))?;
    }
    if let Err(e) = std::fs::rename(temp, out) {
        if had {
            let _ = std::fs::rename(&old, out);
        }
        let _ = std::fs::remove_dir_all(temp);
        return Err(IoError::os(out, e));
    }
    if had {
        let _ =
            if old.is_dir() { std::fs::remove_dir_all(&old) } else { std::fs::remove_file(&old) };
    }
    Ok(())
}

/// Writes every level into the folder `dir`; returns the bytes stored.
fn write_into(
    source: &dyn Regions,
    dir: &Path,
    name: &str,
    options: &PyramidOptions,
    levels: &[PlannedLevel],
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<u64, IoError> {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).map_err(|e| IoError::os(dir, e))?;
    let fs = FilesystemStore::new(dir)
        .map_err(|e| IoError::data(dir, "the Zarr store", e.to_string()))?;
    let store = Arc::new(fs);
    let fail = |what: &str, e: String| IoError::data(dir, what, e);
    let voxel_type = source.voxel_type();
    let outer = options.shard.unwrap_or(options.chunk);
    let arrays: Vec<Array<FilesystemStore>> = levels
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let [nx, ny, nz] = l.dims;
            let side = |n: usize| outer.min(n.next_multiple_of(options.chunk)) as u64;
            let chunk = [side(nz), side(ny), side(nx)];
            let shape = vec![nz as u64, ny as u64, nx as u64];
            let path = format!("/{i}");
            let array = match options.ngff {
                Ngff::V0_4 => {
                    let meta = v2_metadata(&shape, &chunk, voxel_type, options.codec)?;
                    Array::new_with_metadata(store.clone(), &path, meta)
                        .map_err(|e| fail("a level", e.to_string()))?
                }
                Ngff::V0_5 => {
                    let mut b = ArrayBuilder::new(
                        shape,
                        chunk.to_vec(),
                        zarr_type(voxel_type),
                        fill_zero(voxel_type),
                    );
                    b.bytes_to_bytes_codecs(codecs(options.codec, voxel_type)?);
                    if options.shard.is_some() {
                        let inner = |n: u64| n.min(options.chunk as u64);
                        b.subchunk_shape(chunk.map(inner).to_vec());
                    }
                    b.dimension_names(Some(["z", "y", "x"]));
                    b.build(store.clone(), &path).map_err(|e| fail("a level", e.to_string()))?
                }
            };
            array.store_metadata().map_err(|e| fail("a level's metadata", e.to_string()))?;
            Ok(array)
        })
        .collect::<Result<_, IoError>>()?;
    let tiles: Vec<Vec<[Range<usize>; 3]>> =
        levels.iter().map(|l| tiles_of(l.dims, outer)).collect();
    let total: u64 = tiles.iter().map(|t| t.len() as u64).sum();
    let done = std::sync::atomic::AtomicU64::new(0);
    for (i, level) in levels.iter().enumerate() {
        let write_tile = |tile: &[Range<usize>; 3]| -> Result<(), IoError> {
            let data = if i == 0 {
                source.read_region(tile)?.data().clone()
            } else {
                let before = &levels[i - 1];
                let src = downsample::source_box(tile, level.factors, before.dims);
                let fine = read_box(&arrays[i - 1], voxel_type, &src)
                    .map_err(|e| fail("reading a level back", e))?;
                let g =
                    voxcast::Geometry::with_spacing(src.clone().map(|r| r.len()), before.spacing)?;
                let fine = Volume::new(g, fine)?;
                downsample::mean(&fine, level.factors, tile.clone().map(|r| r.len()))
            };
            store_box(&arrays[i], tile, data).map_err(|e| fail("writing a chunk", e))?;
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(n, total);
            Ok(())
        };
        tiles[i].par_iter().try_for_each(write_tile)?;
    }
    let datasets: Vec<serde_json::Value> = levels
        .iter()
        .enumerate()
        .map(|(i, l)| {
            json!({
                "path": i.to_string(),
                "coordinateTransformations": [
                    {"type": "scale", "scale": [l.spacing[2], l.spacing[1], l.spacing[0]]},
                    {"type": "translation", "translation": [l.origin[2], l.origin[1], l.origin[0]]},
                ],
            })
        })
        .collect();
    let axes: Vec<serde_json::Value> =
        ["z", "y", "x"].iter().map(|a| json!({"name": a, "type": "space"})).collect();
    let image = json!({
        "name": name,
        "axes": axes,
        "datasets": datasets,
        "type": "mean (2x2x2 blocks; an axis whose spacing is 1.5x the finest waits)",
        "metadata": {"method": "voxcast convert", "version": env!("CARGO_PKG_VERSION")},
    });
    let group = match options.ngff {
        Ngff::V0_5 => {
            let attributes = json!({ "ome": { "version": "0.5", "multiscales": [image] } });
            let serde_json::Value::Object(map) = attributes else { unreachable!() };
            GroupBuilder::new()
                .attributes(map)
                .build(store.clone(), "/")
                .map_err(|e| fail("the group", e.to_string()))?
        }
        Ngff::V0_4 => {
            let mut image = image;
            image["version"] = json!("0.4");
            let attributes = json!({ "multiscales": [image] });
            let serde_json::Value::Object(map) = attributes else { unreachable!() };
            let meta = zarrs::metadata::v2::GroupMetadataV2::new().with_attributes(map);
            zarrs::group::Group::new_with_metadata(store.clone(), "/", meta.into())
                .map_err(|e| fail("the group", e.to_string()))?
        }
    };
    group.store_metadata().map_err(|e| fail("the group's metadata", e.to_string()))?;
    Ok(dir_bytes(dir))
}

/// The boxes of a level of `dims` in tiles of `side`, z slowest.
fn tiles_of(dims: [usize; 3], side: usize) -> Vec<[Range<usize>; 3]> {
    let cuts = |n: usize| (0..n.div_ceil(side)).map(move |c| c * side..((c + 1) * side).min(n));
    let mut out = Vec::new();
    for z in cuts(dims[2]) {
        for y in cuts(dims[1]) {
            for x in cuts(dims[0]) {
                out.push([x.clone(), y.clone(), z.clone()]);
            }
        }
    }
    out
}

/// The subset of `region` (x, y, z) in the arrays' (z, y, x) order.
fn subset(region: &[Range<usize>; 3]) -> ArraySubset {
    ArraySubset::new_with_ranges(&[
        region[2].start as u64..region[2].end as u64,
        region[1].start as u64..region[1].end as u64,
        region[0].start as u64..region[0].end as u64,
    ])
}

/// Reads `region` of a level being written.
fn read_box(
    array: &Array<FilesystemStore>,
    t: VoxelType,
    region: &[Range<usize>; 3],
) -> Result<VoxelData, String> {
    let s = subset(region);
    let e = |e: zarrs::array::ArrayError| e.to_string();
    Ok(match t {
        VoxelType::U8 => {
            VoxelData::U8(array.retrieve_array_subset::<Vec<u8>>(&s).map_err(e)?.into())
        }
        VoxelType::U16 => {
            VoxelData::U16(array.retrieve_array_subset::<Vec<u16>>(&s).map_err(e)?.into())
        }
        VoxelType::I16 => {
            VoxelData::I16(array.retrieve_array_subset::<Vec<i16>>(&s).map_err(e)?.into())
        }
        VoxelType::F32 => {
            VoxelData::F32(array.retrieve_array_subset::<Vec<f32>>(&s).map_err(e)?.into())
        }
    })
}

/// Stores `data` (x fastest) at `region`.
fn store_box(
    array: &Array<FilesystemStore>,
    region: &[Range<usize>; 3],
    data: VoxelData,
) -> Result<(), String> {
    let s = subset(region);
    let r = match &data {
        VoxelData::U8(v) => array.store_array_subset(&s, v.as_slice()),
        VoxelData::U16(v) => array.store_array_subset(&s, v.as_slice()),
        VoxelData::I16(v) => array.store_array_subset(&s, v.as_slice()),
        VoxelData::F32(v) => array.store_array_subset(&s, v.as_slice()),
    };
    r.map_err(|e| e.to_string())
}

/// A level's Zarr v2 metadata (NGFF 0.4): C order, `/` chunk keys, fill 0, the codec as a
/// numcodecs compressor.
fn v2_metadata(
    shape: &[u64],
    chunk: &[u64; 3],
    t: VoxelType,
    codec: Codec,
) -> Result<zarrs::array::ArrayMetadata, IoError> {
    let dtype = match t {
        VoxelType::U8 => "|u1",
        VoxelType::U16 => "<u2",
        VoxelType::I16 => "<i2",
        VoxelType::F32 => "<f4",
    };
    let compressor = match codec {
        Codec::Zstd => json!({"id": "zstd", "level": 3}),
        Codec::Gzip => json!({"id": "gzip", "level": 5}),
        Codec::Blosc => {
            json!({"id": "blosc", "cname": "zstd", "clevel": 5, "shuffle": 1, "blocksize": 0})
        }
        Codec::None => serde_json::Value::Null,
    };
    let text = json!({
        "zarr_format": 2, "shape": shape, "chunks": chunk, "dtype": dtype,
        "compressor": compressor, "fill_value": 0, "order": "C", "filters": null,
        "dimension_separator": "/",
    });
    let meta: zarrs::array::ArrayMetadataV2 = serde_json::from_value(text)
        .map_err(|e| IoError::data(Path::new("."), "Zarr v2 metadata", e.to_string()))?;
    Ok(zarrs::array::ArrayMetadata::V2(meta))
}

/// The zarr data type of `t`.
fn zarr_type(t: VoxelType) -> zarrs::array::DataType {
    match t {
        VoxelType::U8 => data_type::uint8(),
        VoxelType::U16 => data_type::uint16(),
        VoxelType::I16 => data_type::int16(),
        VoxelType::F32 => data_type::float32(),
    }
}

/// A fill value of zero in `t`.
fn fill_zero(t: VoxelType) -> zarrs::array::FillValue {
    match t {
        VoxelType::U8 => 0u8.into(),
        VoxelType::U16 => 0u16.into(),
        VoxelType::I16 => 0i16.into(),
        VoxelType::F32 => 0f32.into(),
    }
}

/// The bytes-to-bytes codecs of `codec`.
fn codecs(codec: Codec, t: VoxelType) -> Result<Vec<Arc<dyn BytesToBytesCodecTraits>>, IoError> {
    let bad = |e: String| IoError::data(Path::new("."), "the codec", e);
    Ok(match codec {
        Codec::Zstd => vec![Arc::new(ZstdCodec::new(3, false))],
        Codec::Gzip => vec![Arc::new(GzipCodec::new(5).map_err(|e| bad(e.to_string()))?)],
        Codec::Blosc => {
            let level = BloscCompressionLevel::try_from(5u8).map_err(|e| bad(e.to_string()))?;
            let b = BloscCodec::new(
                BloscCompressor::Zstd,
                level,
                None,
                BloscShuffleMode::Shuffle,
                Some(t.size_bytes()),
            )
            .map_err(|e| bad(e.to_string()))?;
            vec![Arc::new(b)]
        }
        Codec::None => vec![],
    })
}

/// The bytes of every file under `dir`.
fn dir_bytes(dir: &Path) -> u64 {
    let mut total = 0;
    let mut stack = vec![PathBuf::from(dir)];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            match e.file_type() {
                Ok(t) if t.is_dir() => stack.push(e.path()),
                Ok(_) => total += e.metadata().map_or(0, |m| m.len()),
                Err(_) => {}
            }
        }
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_halve_until_one_chunk_with_half_voxel_translations() {
        let o = PyramidOptions { chunk: 16, ..PyramidOptions::default() };
        let p = plan([64, 64, 20], [1.0, 1.0, 2.0], [0.0; 3], &o).unwrap();
        let dims: Vec<_> = p.iter().map(|l| l.dims).collect();
        assert_eq!(dims, vec![[64, 64, 20], [32, 32, 20], [16, 16, 10]]);
        assert_eq!(p[1].spacing, [2.0, 2.0, 2.0]);
        assert_eq!(p[1].origin, [0.5, 0.5, 0.0]);
        assert_eq!(p[2].origin, [1.5, 1.5, 1.0]);
        let three = PyramidOptions { levels: LevelCount::Exactly(3), ..o };
        assert_eq!(plan([4, 4, 4], [1.0; 3], [0.0; 3], &three).unwrap().len(), 3);
        let many = PyramidOptions { levels: LevelCount::Exactly(5), ..o };
        assert!(plan([4, 4, 4], [1.0; 3], [0.0; 3], &many)
            .unwrap_err()
            .contains("at most 3 levels"));
    }

    #[test]
    fn a_written_pyramid_reads_back_level_by_level() {
        let dir = std::env::temp_dir().join(format!("voxcast-zarr-write-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let g = voxcast::Geometry::with_spacing([21, 17, 9], [0.5, 0.5, 1.0])
            .unwrap()
            .with_origin([1.0, 2.0, 3.0])
            .unwrap();
        let v = Volume::from_fn(g, VoxelType::U16, |i, j, k| (i * 7 + j * 300 + k * 5000) as f32);
        let cases = [
            (Codec::Zstd, None, Ngff::V0_5),
            (Codec::Gzip, Some(16), Ngff::V0_5),
            (Codec::Blosc, None, Ngff::V0_5),
            (Codec::None, Some(8), Ngff::V0_5),
            (Codec::Zstd, None, Ngff::V0_4),
            (Codec::Blosc, None, Ngff::V0_4),
            (Codec::Gzip, None, Ngff::V0_4),
        ];
        for (codec, shard, ngff) in cases {
            let out = dir.join(format!("{codec:?}-{ngff:?}.ome.zarr"));
            let o = PyramidOptions { chunk: 8, levels: LevelCount::Auto, codec, shard, ngff };
            let w = write_pyramid(&v, &out, "test", &o, &|_, _| {}).unwrap();
            let p = super::super::Pyramid::open(&out).unwrap();
            assert_eq!(p.levels(), w.levels.len());
            let (version, format) = if ngff == Ngff::V0_4 { ("0.4", 2) } else { ("0.5", 3) };
            assert_eq!((p.ngff_version(), p.zarr_format()), (Some(version), format));
            let l0 = p.select(0, None, None).unwrap().read_all(&crate::Limits::default()).unwrap();
            assert_eq!(l0, v, "{codec:?}");
            for (i, l) in w.levels.iter().enumerate() {
                assert_eq!(p.geometry(i).dims(), l.dims);
                assert_eq!(p.geometry(i).spacing(), l.spacing);
                assert_eq!(p.geometry(i).origin(), l.origin);
            }
            // Level 1 is the block mean of level 0.
            let l1 = p.select(1, None, None).unwrap().read_all(&crate::Limits::default()).unwrap();
            let f = w.levels[1].factors;
            let expect = downsample::mean(&v, f, w.levels[1].dims);
            assert_eq!(l1.data(), &expect);
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
