//! `voxcast render` and `voxcast bench` across processes under mpirun (the `mpi` feature):
//! sort-last rendering, each rank reading only its own box of the input
//! ([`voxcast::render::distributed`] for the split, the partials and the compositing).
//!
//! Rank 0's command line is broadcast and every rank parses it, so the ranks cannot run with
//! different options. Every step that can fail on one rank (opening, reading its box,
//! resolving the scene, rendering — a panic included) ends in an agreement ([`agree`]):
//! where any rank failed, every rank stops with exit code 2, and rank 0 prints one line
//! naming the first rank that failed and its cause. Rank 0 writes the image.

mod frame;
mod link;
mod part;

use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context;
use clap::Parser;
use mpi::collective::CommunicatorCollectives;
use mpi::topology::{Communicator, SimpleCommunicator};
use mpi::Threading;
use serde_json::json;

use voxcast::composite::Background;
use voxcast::render::distributed::Compositing;
use voxcast_io::atomic::write_bytes_atomically;
use voxcast_io::png::{write_png, BitDepth};

use crate::commands::bench::BenchCommand;
use crate::commands::pool;
use crate::commands::render::RenderCommand;
use crate::scene::load;
use frame::{frame, gather, peak_resident_bytes, prepare, Prepared};
use link::{agree, broadcast_args, Failure};
use rayon::ThreadPool;

/// True when mpirun (Open MPI, MPICH or a PMI launcher) started this process.
pub fn launched_by_mpirun() -> bool {
    ["OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"]
        .iter()
        .any(|v| std::env::var_os(v).is_some())
}

/// Set while a rank renders: a panic there is caught and reported through the agreement,
/// so the default message is not printed.
static RENDERING: AtomicBool = AtomicBool::new(false);

/// The command under mpirun: exit code 0, or 2 with one line on rank 0's stderr.
pub fn main() -> ExitCode {
    let Some((universe, _)) = mpi::initialize_with_threading(Threading::Funneled) else {
        eprintln!("voxcast: error: MPI could not be initialised");
        return ExitCode::from(2);
    };
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !RENDERING.load(Ordering::Relaxed) {
            previous(info);
        }
    }));
    let world = universe.world();
    let code = run(&world);
    drop(universe);
    code
}

fn run(world: &SimpleCommunicator) -> ExitCode {
    let args = broadcast_args(world);
    let rank = world.rank();
    let cli = match crate::Cli::try_parse_from(&args) {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            if rank == 0 {
                let _ = e.print();
            }
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            if rank == 0 {
                let text = e.render().to_string();
                eprintln!("voxcast: {}", text.lines().next().unwrap_or("invalid arguments").trim());
            }
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        crate::Command::Render(c) => render(world, c),
        crate::Command::Bench(c) => bench(world, c),
        _ => agree(
            world,
            Err::<(), _>(
                "under mpirun only `render` and `bench` run across processes: run the other commands without mpirun".into(),
            ),
        ),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            if failure.reported_here {
                eprintln!("voxcast: error: {failure}");
            }
            ExitCode::from(2)
        }
    }
}

/// Loads the scene (flags over the scene file), makes the worker pool and prepares this
/// rank's share.
fn prepared(
    world: &SimpleCommunicator,
    scene: &voxcast_scene::Scene,
    file: Option<&std::path::Path>,
    threads: Option<usize>,
) -> Result<(Prepared, ThreadPool), Failure> {
    let scene = agree(world, load(scene, file).map_err(|e| format!("{e:#}")))?;
    let pool = agree(world, pool(threads).map_err(|e| format!("{e:#}")))?;
    Ok((prepare(world, &scene, &pool)?, pool))
}

/// One frame rendered across the ranks.
fn timed_frame(
    world: &SimpleCommunicator,
    p: &Prepared,
    algorithm: Compositing,
    pool: &ThreadPool,
) -> Result<(Option<voxcast::Image>, frame::Timing, voxcast::RenderStats), Failure> {
    RENDERING.store(true, Ordering::Relaxed);
    let out = frame(world, p, algorithm, pool);
    RENDERING.store(false, Ordering::Relaxed);
    out
}

/// `voxcast render` across the ranks: rank 0 writes the PNG (and the rank statistics
/// where `--rank-stats` asks for them).
fn render(world: &SimpleCommunicator, c: RenderCommand) -> Result<(), Failure> {
    agree(world, c.backend.on_the_cpu_across_processes())?;
    let algorithm = c.across.compositing.unwrap_or_default();
    let (p, pool) = prepared(world, &c.scene, c.scene_file.as_deref(), c.threads)?;
    let (image, timing, stats) = timed_frame(world, &p, algorithm, &pool)?;
    let per_rank = gather(
        world,
        &[
            timing.render_ms,
            timing.composite_ms,
            timing.bytes_sent as f64,
            p.bytes_read as f64,
            peak_resident_bytes() as f64,
            p.voxels.geometry().voxel_count() as f64,
            stats.samples as f64,
        ],
    );
    let Some(image) = image else { return Ok(()) };
    let local = |e: anyhow::Error| Failure::local(world, format!("{e:#}"));
    let depth = if c.depth == 16 { BitDepth::Sixteen } else { BitDepth::Eight };
    let alpha = p.resolved.settings.background == Background::Transparent;
    write_png(&image, &c.output, depth, alpha).map_err(|e| local(e.into()))?;
    if let Some(path) = &c.save_scene {
        let explicit = p
            .scene
            .explicit_parts(&p.geometry, &p.range, &p.resolved.camera)
            .map_err(|e| local(crate::scene::cli(e)))?;
        write_bytes_atomically(path, explicit.to_json_string().as_bytes())
            .with_context(|| format!("cannot write scene file {}", path.display()))
            .map_err(local)?;
    }
    if let Some(path) = &c.across.rank_stats {
        let ranks: Vec<_> = per_rank
            .iter()
            .enumerate()
            .map(|(r, v)| {
                json!({
                    "rank": r,
                    "render_ms": v[0],
                    "composite_ms": v[1],
                    "bytes_sent": v[2] as u64,
                    "bytes_read": v[3] as u64,
                    "peak_resident_bytes": v[4] as u64,
                    "voxels_held": v[5] as u64,
                    "samples": v[6] as u64,
                })
            })
            .collect();
        let out = json!({
            "ranks": ranks,
            "compositing": algorithm.name(),
            "dims": p.geometry.dims(),
            "voxel_bytes": p.input.voxel_type().size_bytes(),
            "width": p.resolved.camera.width(),
            "height": p.resolved.camera.height(),
        });
        let text = serde_json::to_string_pretty(&out).map_err(|e| local(e.into()))?;
        write_bytes_atomically(path, text.as_bytes())
            .with_context(|| format!("cannot write {}", path.display()))
            .map_err(local)?;
    }
    Ok(())
}

/// `voxcast bench` across the ranks: per frame the slowest rank's render time, the
/// slowest rank's compositing time, and the bytes each rank sent; rank 0 prints.
fn bench(world: &SimpleCommunicator, c: BenchCommand) -> Result<(), Failure> {
    agree(world, c.backend.on_the_cpu_across_processes())?;
    let frames = c.frames;
    agree(
        world,
        if (1..=100_000).contains(&frames) {
            Ok(())
        } else {
            Err("--frames must be between 1 and 100000".to_string())
        },
    )?;
    let algorithm = c.across.compositing.unwrap_or_default();
    let (p, pool) = prepared(world, &c.scene, c.scene_file.as_deref(), c.threads)?;
    let setup = gather(world, &[p.bytes_read as f64, peak_resident_bytes() as f64]);
    // One warm-up frame, then the timed ones.
    timed_frame(world, &p, algorithm, &pool)?;
    let mut rows = Vec::with_capacity(frames);
    let mut samples = 0u64;
    for _ in 0..frames {
        world.barrier();
        let start = std::time::Instant::now();
        let (_, t, stats) = timed_frame(world, &p, algorithm, &pool)?;
        let total = start.elapsed().as_secs_f64() * 1e3;
        samples = stats.samples;
        rows.push(gather(world, &[t.render_ms, t.composite_ms, t.bytes_sent as f64, total]));
    }
    let all_samples: f64 = gather(world, &[samples as f64]).iter().map(|v| v[0]).sum();
    if world.rank() != 0 {
        return Ok(());
    }
    let max = |row: &Vec<Vec<f64>>, i: usize| row.iter().map(|v| v[i]).fold(0.0, f64::max);
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let n = v.len();
        if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        }
    };
    let render_ms = median(rows.iter().map(|r| max(r, 0)).collect());
    let composite_ms = median(rows.iter().map(|r| max(r, 1)).collect());
    let total_ms = median(rows.iter().map(|r| max(r, 3)).collect());
    let sent: Vec<u64> = rows[0].iter().map(|v| v[2] as u64).collect();
    let size = world.size();
    let (w, h) = (p.resolved.camera.width(), p.resolved.camera.height());
    let most_read = setup.iter().map(|v| v[0] as u64).max().unwrap_or(0);
    let peak = setup.iter().map(|v| v[1] as u64).max().unwrap_or(0);
    let sent_max = sent.iter().copied().max().unwrap_or(0);
    let sent_total: u64 = sent.iter().sum();
    let samples_per_s = all_samples / (total_ms / 1e3);
    if c.json {
        let out = json!({
            "ranks": size,
            "compositing": algorithm.name(),
            "width": w,
            "height": h,
            "frames": frames,
            "render_ms": render_ms,
            "composite_ms": composite_ms,
            "total_ms": total_ms,
            "bytes_sent_per_rank": sent,
            "bytes_sent_max": sent_max,
            "bytes_sent_total": sent_total,
            "bytes_read_max": most_read,
            "peak_resident_bytes_max": peak,
            "samples": all_samples as u64,
            "samples_per_s": samples_per_s,
        });
        outln!("{}", serde_json::to_string_pretty(&out).unwrap_or_default());
    } else {
        outln!(
            "{size} ranks, {w}x{h}, {} compositing, {frames} frames: median render {render_ms:.2} ms (slowest rank), compositing {composite_ms:.2} ms, total {total_ms:.2} ms/frame; sent per rank at most {} bytes ({} in all); {:.1} Msamples/s; read at most {} bytes per rank",
            algorithm.name(),
            sent_max,
            sent_total,
            samples_per_s / 1e6,
            most_read
        );
    }
    Ok(())
}
