//! `voxcast info`: what a volume is.

use anyhow::Result;
use clap::Args;
use serde_json::json;

use voxcast_scene::Scene;

use crate::scene::cli;

/// Histogram bins printed.
const BINS: usize = 16;

/// Arguments of `voxcast info`.
#[derive(Debug, Args)]
pub struct InfoCommand {
    #[command(flatten)]
    scene: Scene,
    /// Print JSON (keys dims, spacing, origin, direction, orientation, type, min, max, mean, histogram)
    #[arg(long)]
    json: bool,
}

impl InfoCommand {
    /// Prints the summary.
    pub fn run(self) -> Result<()> {
        if self.list_dicom_series()? {
            return Ok(());
        }
        // Opened (not just the volume): the format and its patient space give the orientation.
        let opened = self.scene.open_volume().map_err(cli)?;
        for warning in &opened.warnings {
            eprintln!("warning: {}: {warning}", self.scene.input.as_deref().unwrap_or_default());
        }
        let orientation = opened.orientation();
        let volume = opened.volume;
        let g = volume.geometry();
        let r = volume.value_range();
        let hist = volume.histogram(BINS);
        if self.json {
            let out = json!({
                "dims": g.dims(),
                "spacing": g.spacing(),
                "origin": g.origin(),
                "direction": g.direction(),
                "orientation": orientation,
                "type": volume.voxel_type().name(),
                "min": r.min,
                "max": r.max,
                "mean": r.mean,
                "histogram": { "min": hist.min, "max": hist.max, "counts": hist.counts },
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
        outln!("type      {}", volume.voxel_type());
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
