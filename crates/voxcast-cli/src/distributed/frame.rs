//! One distributed frame: every rank opens the input's header, splits the grid into the
//! same kd-tree, reads only its box with its ghosts, and the ranks agree on the whole
//! volume's value range (min, max, and the mean from each rank's own voxels); then each
//! renders its partial image and the partials are composited onto rank 0.

use std::ops::Range;
use std::time::Instant;

use mpi::collective::{CommunicatorCollectives, SystemOperation};
use mpi::topology::{Communicator, SimpleCommunicator};
use rayon::ThreadPool;

use voxcast::render::bricks::ghost_layers;
use voxcast::render::distributed::{composite, Compositing, KdTree, SortLast, Viewpoint};
use voxcast::volume::{Brick, Geometry, ValueRange};
use voxcast::{Image, RenderStats, Volume};
use voxcast_scene::{Resolved, Scene};

use super::link::{agree, Failure, MpiLink};
use super::part::{counted, Input};
use crate::scene::cli;

/// A rank's share of a scene, read and agreed on: what every frame of it needs.
pub struct Prepared {
    /// The whole grid.
    pub geometry: Geometry,
    /// The input, for its voxel type.
    pub input: Input,
    /// The split.
    pub tree: KdTree,
    /// This rank's box.
    pub part: Brick,
    /// Its voxels with their ghosts.
    pub voxels: Volume,
    /// Bytes read from the file for them.
    pub bytes_read: u64,
    /// The whole volume's values.
    pub range: ValueRange,
    /// The view, TF and settings (the brick path on).
    pub resolved: Resolved,
    /// The scene, the brick path on.
    pub scene: Scene,
}

/// What one frame took on this rank.
#[derive(Debug, Clone, Copy, Default)]
pub struct Timing {
    /// Rendering its partial, ms.
    pub render_ms: f64,
    /// Its part of the compositing, from when every rank has its partial, ms.
    pub composite_ms: f64,
    /// Bytes it sent while compositing.
    pub bytes_sent: u64,
}

/// A test hook: `VOXCAST_TEST_FAIL=RANK:read` makes that rank fail to read its box, and
/// `RANK:render` makes it panic while rendering (the faults every rank must survive).
fn injected(rank: usize, step: &str) -> bool {
    std::env::var("VOXCAST_TEST_FAIL").is_ok_and(|v| v == format!("{rank}:{step}"))
}

/// Opens, splits, reads and agrees: the same on every rank of `world`, or the first
/// failure on every rank.
pub fn prepare(
    world: &SimpleCommunicator,
    scene: &Scene,
    pool: &ThreadPool,
) -> Result<Prepared, Failure> {
    let (rank, size) = (world.rank() as usize, world.size() as usize);
    // MPI is called from this thread only; the reading and rendering run in `pool`.
    let local = pool.install(|| -> anyhow::Result<_> {
        let input = Input::open(scene)?;
        let geometry = input.geometry().clone();
        let mut scene = scene.clone();
        scene.bricks = Some(true);
        let settings = scene.settings_on(&geometry).map_err(cli)?;
        let any = ValueRange { min: 0.0, max: 1.0, mean: 0.5 };
        let ghost =
            ghost_layers(&settings, &scene.transfer_function(&any, None, None).map_err(cli)?);
        let tree = KdTree::new(geometry.dims(), size)?;
        let part = tree.part(rank);
        let held = part.held(ghost, geometry.dims());
        if injected(rank, "read") {
            anyhow::bail!("cannot read its box {held:?} (injected by VOXCAST_TEST_FAIL)");
        }
        let (voxels, bytes_read) = input.load(&held)?;
        let sums = own_values(&voxels, &counted(&part, &held));
        Ok((input, geometry, scene, tree, part, voxels, bytes_read, sums))
    });
    let (input, geometry, scene, tree, part, voxels, bytes_read, sums) =
        agree(world, local.map_err(|e| format!("{e:#}")))?;
    let mut low = 0f64;
    let mut high = 0f64;
    let mut total = [0f64; 2];
    world.all_reduce_into(&sums[0], &mut low, SystemOperation::min());
    world.all_reduce_into(&sums[1], &mut high, SystemOperation::max());
    world.all_reduce_into(&sums[2..4], &mut total[..], SystemOperation::sum());
    let range = if total[1] > 0.0 {
        ValueRange { min: low, max: high, mean: total[0] / total[1] }
    } else {
        ValueRange { min: 0.0, max: 0.0, mean: 0.0 }
    };
    let resolved =
        scene.resolve_parts(&geometry, &range, None, None).map_err(|e| cli(e).to_string());
    let resolved = agree(world, resolved)?;
    Ok(Prepared { geometry, input, tree, part, voxels, bytes_read, range, resolved, scene })
}

/// `[min, max, sum, count]` of the finite values of `voxels` inside `own`.
fn own_values(voxels: &Volume, own: &[Range<usize>; 3]) -> [f64; 4] {
    let (mut lo, mut hi, mut sum, mut n) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0.0);
    for k in own[2].clone() {
        for j in own[1].clone() {
            for i in own[0].clone() {
                let v = voxels.value(i, j, k) as f64;
                if v.is_finite() {
                    lo = lo.min(v);
                    hi = hi.max(v);
                    sum += v;
                    n += 1.0;
                }
            }
        }
    }
    [lo, hi, sum, n]
}

/// Renders one frame across the ranks: the image on rank 0 (`None` elsewhere), this rank's
/// timing and the frame's statistics (this rank's samples).
pub fn frame(
    world: &SimpleCommunicator,
    prepared: &Prepared,
    algorithm: Compositing,
    pool: &ThreadPool,
) -> Result<(Option<Image>, Timing, RenderStats), Failure> {
    let rank = world.rank() as usize;
    let r = &prepared.resolved;
    let voxel_type = prepared.input.voxel_type();
    let g = &prepared.geometry;
    let sort_last =
        SortLast::new(g, voxel_type, &r.camera, &r.transfer, &r.settings, prepared.range)
            .map_err(|e| e.to_string());
    let sort_last = agree(world, sort_last)?;
    let start = Instant::now();
    let rendered = pool.install(|| {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            if injected(rank, "render") {
                panic!("injected by VOXCAST_TEST_FAIL");
            }
            sort_last.render(&prepared.part, &prepared.voxels, None)
        }))
    });
    let rendered = match rendered {
        Ok(result) => result.map_err(|e| e.to_string()),
        Err(panic) => Err(format!("the renderer failed: {}", panic_text(&*panic))),
    };
    let (partial, stats) = agree(world, rendered)?;
    let render_ms = start.elapsed().as_secs_f64() * 1e3;
    // The compositing timed from when every rank has its partial: its own cost, not the
    // wait for the slowest renderer.
    world.barrier();
    let start = Instant::now();
    let mut link = MpiLink::new(world);
    let view = Viewpoint::of(&r.camera, g);
    let kind = sort_last.partial();
    let composited = composite(&mut link, &prepared.tree, &view, kind, partial, algorithm);
    let composite_ms = start.elapsed().as_secs_f64() * 1e3;
    let image = composited.map(|pixels| sort_last.finish(pixels));
    Ok((image, Timing { render_ms, composite_ms, bytes_sent: link.sent }, stats))
}

/// A panic's message.
fn panic_text(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic".into())
}

/// Every rank's figures, on every rank: `per_rank[r]` is rank r's `values`.
pub fn gather(world: &SimpleCommunicator, values: &[f64]) -> Vec<Vec<f64>> {
    let size = world.size() as usize;
    let mut all = vec![0f64; values.len() * size];
    world.all_gather_into(values, &mut all[..]);
    all.chunks_exact(values.len()).map(<[f64]>::to_vec).collect()
}

/// This process's peak resident memory, bytes, as the OS measured it (`VmHWM`).
pub fn peak_resident_bytes() -> u64 {
    let text = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    text.lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.split_whitespace().next()?.parse::<u64>().ok())
        .map_or(0, |kib| kib * 1024)
}
