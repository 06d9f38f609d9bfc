//! Large data: the memory limit, and rendering an input larger than it brick by brick.
//!
//! An input whose voxels take more than the memory limit (`--memory-limit`; by default half
//! of the memory the system reports available) is rendered out of core: a raw file is read
//! one brick at a time (with its ghosts) by positioned reads, rendered and dropped, nearest
//! first; a streaming pass gives the value range and each brick's range (cached in the cache
//! folder), so that bricks the transfer function makes invisible are never read. Other
//! formats above the limit are refused, naming the limit.

use std::ops::Range;
use std::path::PathBuf;

use anyhow::{bail, Result};

use voxcast::render::bricks::{ghost_layers, render_source, BrickSource};
use voxcast::volume::{Brick, BrickGrid, Geometry, Span, ValueRange, VoxelType, DEFAULT_BRICK};
use voxcast::{Image, RenderStats, Volume};
use voxcast_io::bricks::{RawBricks, Regions, Summary};
use voxcast_io::IoError;
use voxcast_scene::{Scene, SceneError};

use crate::scene::cli;

/// The memory limit: `given` (bytes), else half of the available memory.
pub fn memory_limit(given: Option<u64>) -> (u64, &'static str) {
    match given {
        Some(b) => (b, "--memory-limit"),
        None => match available_memory() {
            Some(b) => (b / 2, "half of the available memory"),
            None => (4 << 30, "4 GiB: the available memory is not known"),
        },
    }
}

/// `MemAvailable` of /proc/meminfo, bytes.
fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

/// Parses a size: bytes, or a number with K, M, G or T (powers of 1024; `KiB`, `MB`, … too).
pub fn parse_size(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let split = t.find(|c: char| c.is_ascii_alphabetic()).unwrap_or(t.len());
    let (number, unit) = t.split_at(split);
    let value: f64 = number
        .trim()
        .parse()
        .map_err(|_| format!("size '{s}' must be a number with K, M, G or T"))?;
    let scale = match unit.trim().to_ascii_uppercase().trim_end_matches("IB").trim_end_matches('B')
    {
        "" => 1u64,
        "K" => 1 << 10,
        "M" => 1 << 20,
        "G" => 1 << 30,
        "T" => 1 << 40,
        _ => return Err(format!("size '{s}': unknown unit '{unit}' (K, M, G or T)")),
    };
    let bytes = value * scale as f64;
    if !(bytes.is_finite() && bytes >= 1.0 && bytes < u64::MAX as f64) {
        return Err(format!("size '{s}' must be at least 1 byte"));
    }
    Ok(bytes as u64)
}

/// Writes a size for people: `512 MiB`, `1.5 GiB`.
pub fn show_size(bytes: u64) -> String {
    let units = [("TiB", 40), ("GiB", 30), ("MiB", 20), ("KiB", 10)];
    for (name, shift) in units {
        if bytes >= 1 << shift {
            let v = bytes as f64 / (1u64 << shift) as f64;
            return if v.fract() == 0.0 {
                format!("{v:.0} {name}")
            } else {
                format!("{v:.1} {name}")
            };
        }
    }
    format!("{bytes} B")
}

/// The input when it must be rendered out of core (its voxels above `limit`): its voxels,
/// open where they lie in the file. `None` where they fit, or cannot be read in place (those
/// are read whole, within the limit: [`open_in_memory`]).
pub fn oversized(scene: &Scene, limit: u64) -> Result<Option<RawBricks>> {
    let Some(input) = scene.input.as_deref() else { return Ok(None) };
    let Some(p) = voxcast_io::open::placement(input, &scene.raw_options())? else {
        return Ok(None);
    };
    let bytes = p.geometry.voxel_count() as u64 * p.voxel_type.size_bytes() as u64;
    Ok(if bytes > limit { Some(RawBricks::at(p)?) } else { None })
}

/// Opens the scene's input in memory, its voxels within `limit` (the memory limit), printing
/// the reader's warnings. An input whose voxels need more is refused, saying which inputs
/// render brick by brick instead.
pub fn open_in_memory(scene: &Scene, limit: u64) -> Result<voxcast_io::Opened> {
    let limits = voxcast_io::Limits::new(voxcast::volume::MAX_VOXELS, limit);
    let opened = scene.open_volume_within(&limits).map_err(|e| match e {
        SceneError::Input(IoError::LimitExceeded { .. }) => anyhow::anyhow!(
            "{e} (the memory limit, --memory-limit): only uncompressed voxels of u8, u16, i16 or f32 in one file (raw, NRRD, MetaImage, NIfTI) are read brick by brick"
        ),
        other => crate::scene::cli(other),
    })?;
    for warning in &opened.warnings {
        eprintln!("warning: {}: {warning}", scene.input.as_deref().unwrap_or_default());
    }
    Ok(opened)
}

/// The brick side for `limit`: the one asked for, else the default halved until a brick
/// with its ghosts, and the frame's images, take at most half the limit.
pub fn brick_side(
    asked: Option<usize>,
    ghost: usize,
    voxel_type: VoxelType,
    pixels: usize,
    limit: u64,
) -> Result<usize> {
    // The partial image, the composite and the opaque mask: 16 + 16 + 1 bytes per pixel,
    // and the output image (16 more).
    let images = pixels as u64 * 49;
    let brick = |n: usize| ((n + 1 + 2 * ghost) as u64).pow(3) * voxel_type.size_bytes() as u64;
    let fits = |n: usize| brick(n) + images <= limit / 2;
    if let Some(n) = asked {
        if !fits(n) {
            bail!(
                "the memory limit of {} is below one brick of {n} cells ({} with its ghosts and the images): lower --brick or raise --memory-limit",
                show_size(limit),
                show_size((brick(n) + images) * 2)
            );
        }
        return Ok(n);
    }
    let mut n = DEFAULT_BRICK;
    while !fits(n) {
        if n == 1 {
            bail!(
                "the memory limit of {} is below one brick with the frame's images ({}): raise --memory-limit",
                show_size(limit),
                show_size((brick(1) + images) * 2)
            );
        }
        n /= 2;
    }
    Ok(n)
}

/// Voxels read a box at a time as the renderer's brick source, with their summary (each
/// brick's range over its cells' corners: ghosts taken from the neighbours' ranges).
struct Source<'a> {
    file: &'a dyn Regions,
    summary: Summary,
    grid: BrickGrid,
    ghost: usize,
}

impl BrickSource for Source<'_> {
    fn geometry(&self) -> &Geometry {
        self.file.geometry()
    }
    fn voxel_type(&self) -> VoxelType {
        self.file.voxel_type()
    }
    fn range(&self) -> ValueRange {
        self.summary.range()
    }
    fn span(&self, i: usize) -> Option<Span> {
        // The bricks whose corners the ghosts reach: `ring` around brick i.
        let counts = self.grid.counts();
        let ring = self.ghost.div_ceil(self.grid.size());
        let at = [i % counts[0], i / counts[0] % counts[1], i / (counts[0] * counts[1])];
        let near = |a: usize| at[a].saturating_sub(ring)..(at[a] + ring + 1).min(counts[a]);
        let mut span = Span::EMPTY;
        for k in near(2) {
            for j in near(1) {
                for b in near(0) {
                    span = span.union(self.summary.span(b + counts[0] * (j + counts[1] * k)));
                }
            }
        }
        Some(span)
    }
    fn load(&self, _: &Brick, held: &[Range<usize>; 3]) -> Result<Volume, String> {
        self.file.read_region(held).map_err(|e| e.to_string())
    }
}

/// The cache folder: `VOXCAST_CACHE`, else `$XDG_CACHE_HOME/voxcast`, else
/// `~/.cache/voxcast`.
pub fn cache_dir() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("VOXCAST_CACHE") {
        return Some(p.into());
    }
    if let Some(p) = std::env::var_os("XDG_CACHE_HOME") {
        return Some(PathBuf::from(p).join("voxcast"));
    }
    std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache").join("voxcast"))
}

/// Renders `file` (a raw file, a level of a Zarr store) out of core as `scene` asks, within
/// `limit` (the unit distance pinned to `pin`'s voxel where given:
/// [`voxcast::render::lod::pinned_transfer`]); with the image, the scene with every default
/// made explicit (what `--save-scene` writes; the brick path on).
pub fn render(
    scene: &Scene,
    file: &dyn Regions,
    limit: u64,
    pin: Option<&Geometry>,
) -> Result<(Image, RenderStats, Scene)> {
    let geometry = file.geometry().clone();
    let mut bricked = scene.clone().with_file_space(file.space());
    bricked.bricks = Some(true);
    // The ghosts follow from the settings and whether the TF has a gradient opacity, neither
    // of which depends on the values.
    let settings = bricked.settings_on(&geometry).map_err(cli)?;
    let any = ValueRange { min: 0.0, max: 1.0, mean: 0.5 };
    let ghost = ghost_layers(&settings, &bricked.transfer_function(&any, None, None).map_err(cli)?);
    let (width, height) = bricked.image_size(&geometry).map_err(cli)?;
    let side = brick_side(scene.brick, ghost, file.voxel_type(), width * height, limit)?;
    bricked.brick = Some(side);
    let grid = BrickGrid::new(geometry.dims(), side)?;
    let summary = voxcast_io::bricks::summary(file, &grid, 0, cache_dir().as_deref())?;
    let mut resolved =
        bricked.resolve_parts(&geometry, &summary.range(), None, None).map_err(cli)?;
    crate::scene::warn_preset(scene, &summary.range());
    if let Some(finest) = pin {
        resolved.transfer = voxcast::render::lod::pinned_transfer(resolved.transfer, finest);
    }
    let source = Source { file, summary, grid, ghost };
    let bar = crate::progress::Progress::bar(grid.len() as u64, "bricks");
    let mut progress = |done: usize, total: usize| {
        crate::progress::set(&bar, done as u64, total as u64);
    };
    let out = render_source(
        &source,
        &resolved.camera,
        &resolved.transfer,
        &resolved.settings,
        None,
        &mut progress,
    )?;
    drop(bar);
    let explicit = bricked
        .explicit_parts(&geometry, &source.summary.range(), &resolved.camera)
        .map_err(cli)?;
    Ok((out.0, out.1, explicit))
}
