//! `voxcast info`: what a volume is.

use anyhow::Result;
use clap::Args;
use serde_json::json;

use voxcast_scene::Scene;

/// Histogram bins printed.
const BINS: usize = 16;

/// Arguments of `voxcast info`.
#[derive(Debug, Args)]
pub struct InfoCommand {
    #[command(flatten)]
    scene: Scene,
    /// Print JSON (keys dims, spacing, origin, direction, orientation, type, min, max, mean, histogram, memory)
    #[arg(long)]
    json: bool,
    /// Inputs whose voxels take more are read in a stream (raw), never whole [default: half of the available memory]
    #[arg(long, value_parser = crate::large::parse_size)]
    memory_limit: Option<u64>,
    /// List the renderers this machine has (the CPU, and each GPU adapter wgpu finds), then exit
    #[arg(long)]
    backends: bool,
}

impl InfoCommand {
    /// Prints the summary.
    pub fn run(mut self) -> Result<()> {
        if self.backends {
            for line in crate::backend::report() {
                outln!("{line}");
            }
            return Ok(());
        }
        if self.list_dicom_series()? {
            return Ok(());
        }
        // A pyramid's --level (auto chosen for the scene's camera and size) names the level
        // described; the store's levels are listed whichever it is.
        let pyramid = crate::levels::open(&self.scene)?;
        self.scene = crate::levels::resolve(&self.scene, pyramid.as_ref())?;
        let (limit, why) = crate::large::memory_limit(self.memory_limit);
        let streamed = crate::large::oversized(&self.scene, limit)?;
        let memory = json!({
            "limit": limit,
            "limit-from": why,
            "renders": if streamed.is_some() { "brick by brick" } else { "in memory" },
        });
        let (g, voxel_type, r, hist, orientation) = match &streamed {
            Some(file) => {
                // Streamed: the range from the cached summary pass, the histogram in a second.
                let grid = voxcast::volume::BrickGrid::new(
                    file.geometry().dims(),
                    voxcast::volume::DEFAULT_BRICK,
                )?;
                let summary = file.summary(&grid, 0, crate::large::cache_dir().as_deref())?;
                let hist = file.histogram(summary.range(), BINS)?;
                let orientation = file
                    .space()
                    .map(|s| voxcast_io::orientation_code(file.geometry().direction(), s));
                (file.geometry().clone(), file.voxel_type(), summary.range(), hist, orientation)
            }
            None => {
                // Opened (not just the volume): the format and its patient space give the
                // orientation.
                let opened = crate::large::open_in_memory(&self.scene, limit)?;
                let orientation = opened.orientation();
                let v = opened.volume;
                (
                    v.geometry().clone(),
                    v.voxel_type(),
                    v.value_range(),
                    v.histogram(BINS),
                    orientation,
                )
            }
        };
        let g = &g;
        let zarr = pyramid.as_ref().map(describe);
        if self.json {
            let out = json!({
                "dims": g.dims(),
                "spacing": g.spacing(),
                "origin": g.origin(),
                "direction": g.direction(),
                "orientation": orientation,
                "type": voxel_type.name(),
                "min": r.min,
                "max": r.max,
                "mean": r.mean,
                "histogram": { "min": hist.min, "max": hist.max, "counts": hist.counts },
                "memory": memory,
                "zarr": zarr,
            });
            outln!("{}", serde_json::to_string_pretty(&out)?);
            return Ok(());
        }
        let [nx, ny, nz] = g.dims();
        outln!("dims      {nx} x {ny} x {nz} ({} voxels)", g.voxel_count());
        outln!("spacing   {:?}", g.spacing());
        outln!("origin    {:?}", g.origin());
        outln!("direction {:?}", g.direction());
        if let Some(code) = &orientation {
            outln!("orientation {code}");
        }
        outln!("type      {voxel_type}");
        outln!("min       {}", r.min);
        outln!("max       {}", r.max);
        outln!("mean      {:.6}", r.mean);
        outln!("histogram ({BINS} bins)");
        let peak = hist.counts.iter().copied().max().unwrap_or(1).max(1);
        let width = (hist.max - hist.min) / BINS as f64;
        for (b, &count) in hist.counts.iter().enumerate() {
            let lo = hist.min + b as f64 * width;
            let bar = "#".repeat(((count as f64 / peak as f64) * 40.0).ceil() as usize);
            outln!("  {lo:>12.4} {count:>12} {bar}");
        }
        if let Some(z) = &zarr {
            print_zarr(z);
        }
        let renders = if streamed.is_some() { "brick by brick" } else { "in memory" };
        outln!("memory    limit {} ({why}): renders {renders}", crate::large::show_size(limit));
        Ok(())
    }
}

impl InfoCommand {
    /// For a DICOM folder: prints the series it holds. Returns true when there are several
    /// and none was chosen with `--series` (then the list is all that is printed).
    fn list_dicom_series(&self) -> Result<bool> {
        let Some(input) = self.scene.input.as_deref() else { return Ok(false) };
        let path = std::path::Path::new(input);
        if !path.is_dir() {
            return Ok(false);
        }
        let Ok(series) = voxcast_io::dicom::list_series(&[path.to_path_buf()]) else {
            return Ok(false);
        };
        let stop = series.len() > 1 && self.scene.series.is_none();
        if self.json {
            if stop {
                let list: Vec<_> = series
                    .iter()
                    .map(|s| json!({ "uid": s.uid, "modality": s.modality, "description": s.description,
                                     "files": s.files, "slices": s.slices, "rows": s.size.0, "columns": s.size.1 }))
                    .collect();
                outln!("{}", serde_json::to_string_pretty(&json!({ "series": list }))?);
            }
            return Ok(stop);
        }
        outln!("series    {} in {input}", series.len());
        for s in &series {
            let uid = if s.uid.is_empty() { "(empty UID)" } else { &s.uid };
            outln!(
                "  {uid}  {} {:?}  {} files, {} slices of {}x{}",
                s.modality,
                s.description,
                s.files,
                s.slices,
                s.size.1,
                s.size.0
            );
        }
        if stop {
            outln!("choose one with --series UID");
        }
        Ok(stop)
    }
}

/// A Zarr store's axes and levels, as `info --json` gives them under `zarr`.
fn describe(p: &voxcast_io::zarr::Pyramid) -> serde_json::Value {
    let axes: Vec<_> = p
        .axes()
        .iter()
        .map(|a| {
            let kind = match a.kind {
                voxcast_io::zarr::AxisKind::Space => "space",
                voxcast_io::zarr::AxisKind::Time => "time",
                voxcast_io::zarr::AxisKind::Channel => "channel",
            };
            json!({ "name": a.name, "type": kind, "unit": a.unit })
        })
        .collect();
    let levels: Vec<_> = (0..p.levels())
        .map(|i| {
            let (path, shape, chunks, shard_chunks) = p.level_layout(i);
            let (scale, translation) = p.level_transform(i);
            let g = p.geometry(i);
            json!({ "path": path, "shape": shape, "chunks": chunks, "inner-chunks": shard_chunks,
                    "scale": scale, "translation": translation,
                    "dims": g.dims(), "spacing": g.spacing(), "origin": g.origin() })
        })
        .collect();
    let (frames, channels) = p.frames_and_channels();
    json!({
        "zarr-format": p.zarr_format(),
        "ngff": p.ngff_version(),
        "name": p.name(),
        "images": p.images(),
        "axes": axes,
        "levels": levels,
        "frames": frames,
        "channels": channels,
        "spacing-from": if p.ngff_version().is_some() { "the multiscales' scale and translation" } else { "none: a plain Zarr array, voxel spacing 1" },
    })
}

/// The text form of [`describe`].
fn print_zarr(z: &serde_json::Value) {
    let ngff = z["ngff"]
        .as_str()
        .map_or("no OME metadata (voxel spacing 1)".to_owned(), |v| format!("OME-Zarr {v}"));
    outln!("zarr      v{} store, {ngff}", z["zarr-format"]);
    let axes: Vec<String> = z["axes"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|a| match a["unit"].as_str() {
            Some(u) => format!(
                "{} ({}, {u})",
                a["name"].as_str().unwrap_or("?"),
                a["type"].as_str().unwrap_or("?")
            ),
            None => format!(
                "{} ({})",
                a["name"].as_str().unwrap_or("?"),
                a["type"].as_str().unwrap_or("?")
            ),
        })
        .collect();
    outln!("axes      {}", axes.join(", "));
    if z["channels"].as_u64().unwrap_or(1) > 1 || z["frames"].as_u64().unwrap_or(1) > 1 {
        outln!("channels  {} (--channel), frames {} (--frame)", z["channels"], z["frames"]);
    }
    for (i, l) in z["levels"].as_array().into_iter().flatten().enumerate() {
        outln!(
            "level {i}   '{}' dims {} spacing {} origin {} chunks {}",
            l["path"].as_str().unwrap_or(""),
            l["dims"],
            l["spacing"],
            l["origin"],
            l["chunks"]
        );
    }
}
