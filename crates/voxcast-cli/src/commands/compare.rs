//! `voxcast compare`: one view rendered as slice, isosurface, MIP, LMIP, average and DVR, side
//! by side on one sheet, each panel labelled with its mode and render time; with
//! `--strategies`, one scene rendered by every strategy, each panel labelled with its time
//! and its difference to ray casting.

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use std::time::Instant;

use voxcast::camera::Orbit;
use voxcast::render::{IsoSurface, ModeKind, StrategyKind};
use voxcast::Image;
use voxcast_io::png::{write_png, BitDepth};
use voxcast_scene::{Scene, Size, View};

use super::with_threads;
use crate::backend::{Backend, Chosen};
use crate::label::{draw_label, LABEL_HEIGHT};
use crate::scene::{cli, load, open_volume};

/// The panels, in order.
const PANELS: [ModeKind; 6] = [
    ModeKind::Slice,
    ModeKind::Iso,
    ModeKind::Mip,
    ModeKind::Lmip,
    ModeKind::Average,
    ModeKind::Dvr,
];
/// Panels per row.
const COLUMNS: usize = 3;

/// Arguments of `voxcast compare`.
#[derive(Debug, Args)]
pub struct CompareCommand {
    #[command(flatten)]
    scene: Scene,
    /// Output PNG
    #[arg(short, long, default_value = "compare.png")]
    output: PathBuf,
    /// Read options from a JSON scene file (flags win over it)
    #[arg(long)]
    scene_file: Option<PathBuf>,
    /// Worker threads (0: all cores)
    #[arg(long)]
    threads: Option<usize>,
    /// One panel per strategy (raycast, splat, slice2d, slice3d, shear-warp, fourier) for the
    /// scene's mode, labelled with the RMS difference to ray casting and the PSNR; fourier
    /// makes X-ray projections, so its panel renders (and compares) the average mode
    #[arg(long)]
    strategies: bool,
    /// Renderer of the panels: cpu, gpu (wgpu; an error without an adapter; a panel the GPU does not render, such as slice, is drawn on the CPU and labelled so), auto (the GPU where found, else the CPU)
    #[arg(long, value_enum, default_value_t = Backend::Cpu)]
    backend: Backend,
}

impl CompareCommand {
    /// Renders the panels and writes the sheet.
    pub fn run(self) -> Result<()> {
        if self.strategies {
            return self.run_strategies();
        }
        let mut base = load(&self.scene, self.scene_file.as_deref())?;
        base.mode = None;
        let volume = open_volume(&mut base)?;
        let range = volume.value_range();
        crate::scene::warn_preset(&base, &range);
        let middle = (range.min + 0.5 * range.width()) as f32;
        if base.size.is_none() && base.view.is_none() {
            base.size = Some(Size(256, 256));
        }
        let (renderer, cpu) = (self.backend.open()?, Chosen::Cpu);
        let mut panels = Vec::with_capacity(PANELS.len());
        for mode in PANELS {
            let scene = panel_scene(&base, mode, middle);
            let frame = scene
                .resolve(&volume, None)
                .map_err(cli)
                .with_context(|| format!("{mode} panel"))?;
            let (settings, camera, tf) = (&frame.settings, &frame.camera, &frame.transfer);
            // A panel the GPU does not render is drawn on the CPU, and its label says so.
            let on = match renderer.supports(settings, camera) {
                Ok(()) => &renderer,
                Err(why) => {
                    eprintln!("voxcast: the {mode} panel on the CPU: {why}");
                    &cpu
                }
            };
            let start = Instant::now();
            let (image, _) = on.render(&volume, camera, tf, settings, self.threads)?;
            let ms = start.elapsed().as_secs_f64() * 1e3;
            let label = match (self.backend, on.name()) {
                (Backend::Cpu, _) => format!("{mode}  {ms:.1} ms"),
                (_, name) => format!("{mode}  {ms:.1} ms ({name})"),
            };
            panels.push((image, label));
        }
        let sheet = assemble(&panels);
        write_png(&sheet, &self.output, BitDepth::Eight, false)?;
        Ok(())
    }
}

impl CompareCommand {
    /// `--strategies`: the scene by every strategy, against ray casting.
    fn run_strategies(&self) -> Result<()> {
        let mut base = load(&self.scene, self.scene_file.as_deref())?;
        if base.strategy.is_some() {
            anyhow::bail!("--strategies renders every strategy; leave out --strategy");
        }
        if self.backend != Backend::Cpu {
            anyhow::bail!("--strategies compares the CPU's strategies; leave out --backend");
        }
        let volume = open_volume(&mut base)?;
        crate::scene::warn_preset(&base, &volume.value_range());
        if base.size.is_none() && base.view.is_none() {
            base.size = Some(Size(256, 256));
        }
        let render = |scene: &Scene| -> Result<(Image, f64)> {
            let frame = scene.resolve(&volume, None).map_err(cli)?;
            let (settings, camera, tf) = (&frame.settings, &frame.camera, &frame.transfer);
            let start = Instant::now();
            let (image, _) =
                with_threads(self.threads, || voxcast::render(&volume, camera, tf, settings))??;
            Ok((image, start.elapsed().as_secs_f64() * 1e3))
        };
        let mode = base.mode_kind();
        let mut references: Vec<(ModeKind, Image)> = Vec::new();
        let mut panels = Vec::with_capacity(StrategyKind::ALL.len());
        for &strategy in StrategyKind::ALL {
            let mut scene = base.clone();
            scene.strategy = Some(strategy);
            // Fourier rendering makes X-ray projections only.
            let panel_mode =
                if strategy == StrategyKind::Fourier { ModeKind::Average } else { mode };
            if panel_mode != mode {
                scene = panel_scene(&scene, panel_mode, 0.0);
                scene.strategy = Some(strategy);
                scene.shading = None;
            }
            let reference = match references.iter().find(|(m, _)| *m == panel_mode) {
                Some((_, image)) => image.clone(),
                None => {
                    let mut r = scene.clone();
                    r.strategy = Some(StrategyKind::RayCast);
                    let (image, _) = render(&r).context("ray-cast reference")?;
                    references.push((panel_mode, image.clone()));
                    image
                }
            };
            let name = strategy.name();
            let (image, label) = match render(&scene) {
                Ok((image, ms)) => {
                    let (rms, psnr) = difference(&image, &reference);
                    let label = if strategy == StrategyKind::RayCast {
                        format!("{name}  {ms:.0} ms")
                    } else if psnr.is_finite() {
                        format!("{name}  {ms:.0} ms\nrms {rms:.1} levels  {psnr:.1} dB")
                    } else {
                        format!("{name}  {ms:.0} ms\nidentical")
                    };
                    (image, label)
                }
                Err(e) => {
                    let (w, h) = (reference.width(), reference.height());
                    let grey = vec![glam::Vec4::new(0.2, 0.2, 0.2, 1.0); w * h];
                    eprintln!("note: {name}: {e:#}");
                    (Image::from_associated(w, h, grey), format!("{name}\nnot for this scene"))
                }
            };
            let label = if panel_mode != mode {
                let (first, rest) = label.split_once('\n').unwrap_or((&label, ""));
                format!("{first} ({panel_mode})\n{rest}")
            } else {
                label
            };
            panels.push((image, label));
        }
        write_png(&assemble(&panels), &self.output, BitDepth::Eight, false)?;
        Ok(())
    }
}

/// RMS difference in 8-bit levels over the colour channels of two same-sized images (as
/// displayed over their background), and the PSNR in dB (infinite when equal).
pub fn difference(a: &Image, b: &Image) -> (f64, f64) {
    let sum: f64 = a
        .pixels()
        .iter()
        .zip(b.pixels())
        .map(|(p, q)| ((p.truncate() * p.w) - (q.truncate() * q.w)).length_squared() as f64)
        .sum();
    let mse = sum / (3 * a.pixels().len().max(1)) as f64;
    let rms = 255.0 * mse.sqrt();
    let psnr = if mse > 0.0 { 10.0 * (1.0 / mse).log10() } else { f64::INFINITY };
    (rms, psnr)
}

/// The scene of one panel: the shared view with the mode's own options.
fn panel_scene(base: &Scene, mode: ModeKind, middle: f32) -> Scene {
    let mut s = base.clone();
    s.mode = Some(mode);
    let keep_tf = mode == ModeKind::Dvr;
    if !keep_tf {
        s.tf = None;
        s.preset = None;
        s.tf2d = None;
        s.preintegrated = None;
    }
    if mode != ModeKind::Iso {
        s.iso.clear();
    } else if s.iso.is_empty() {
        s.iso.push(IsoSurface { value: middle, ..IsoSurface::default() });
    }
    if mode != ModeKind::Lmip {
        s.lmip_threshold = None;
    } else if s.lmip_threshold.is_none() {
        s.lmip_threshold = Some(middle);
    }
    if mode != ModeKind::Slice {
        s.slice_origin = None;
        s.slice_normal = None;
    } else if s.slice_normal.is_none() {
        // Facing the camera: the plane through the centre perpendicular to the view.
        s.slice_normal = Some(view_direction(base));
    }
    let shaded = mode.is_shaded();
    s.shading = Some(shaded && base.shading.unwrap_or(true));
    if !shaded {
        s.ambient = None;
        s.diffuse = None;
        s.specular = None;
        s.shininess = None;
    }
    s
}

/// The direction the camera looks along (world): an axis view's axis, or the orbit's
/// direction of projection (from a side of the patient where the scene names one).
fn view_direction(s: &Scene) -> [f64; 3] {
    match s.view() {
        Ok(View::Axis(view)) => {
            let (axis, reverse) = view.axis();
            let mut d = [0.0; 3];
            d[axis] = if reverse { -1.0 } else { 1.0 };
            d
        }
        Ok(View::Orbit(orbit)) => orbit.basis().0.to_array(),
        Err(_) => Orbit::default().basis().0.to_array(),
    }
}

/// Lays the labelled panels out in rows of [`COLUMNS`].
fn assemble(panels: &[(Image, String)]) -> Image {
    let (w, h) = (panels[0].0.width(), panels[0].0.height());
    let rows = panels.len().div_ceil(COLUMNS);
    let lines = panels.iter().map(|(_, label)| label.lines().count()).max().unwrap_or(1);
    let label_h = LABEL_HEIGHT * lines.max(1);
    let cell_h = h + label_h;
    let (sheet_w, sheet_h) = (w * COLUMNS, cell_h * rows);
    let mut pixels = vec![glam::Vec4::new(0.0, 0.0, 0.0, 1.0); sheet_w * sheet_h];
    for (n, (image, label)) in panels.iter().enumerate() {
        let (x0, y0) = ((n % COLUMNS) * w, (n / COLUMNS) * cell_h);
        for y in 0..h {
            for x in 0..w {
                let p = image.pixel(x, y);
                pixels[(y0 + label_h + y) * sheet_w + x0 + x] = p.truncate().extend(1.0);
            }
        }
        draw_label(&mut pixels, sheet_w, x0 + 6, y0, label);
    }
    Image::from_associated(sheet_w, sheet_h, pixels)
}
