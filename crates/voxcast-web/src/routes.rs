//! The HTTP API. Every handler answers with a frame or JSON; a bad parameter is a 400 with
//! a one-line message, never a panic.
//!
//! | route | what |
//! |---|---|
//! | `GET /` , `GET /static/{file}` | the page |
//! | `GET /api/info?volume=` | dims, value range, histogram, levels of detail, modes, presets, limits |
//! | `GET /api/volumes` | the files and Zarr stores under `--data-dir` |
//! | `GET /api/preset?name=&volume=` | a preset as voxcast TF JSON (data space) |
//! | `POST /api/tf?volume=` | any TF file the CLI reads → voxcast TF JSON, or 400 |
//! | `POST /api/render` | a [`FrameRequest`] → PNG/JPEG; headers `x-render-ms`, `x-image-size`, `x-seq`, and the level drawn (below) |
//! | `POST /api/scene` | a [`FrameRequest`] → `{scene, tf, tf_file}` for `voxcast render --scene-file` |
//! | `GET /api/stats` | the render queue's counters, and the backend (`backend`: its name; on the GPU the adapter and the upload counters) |
//!
//! A frame over the work budget is answered 413 before it starts, one past the render
//! timeout 503 ([`crate::queue`]); a frame rendered says its estimated work in
//! `x-voxcast-samples` (rays × the most samples per ray).
//!
//! A frame draws one level of the volume's pyramid ([`crate::lod`]: a coarse one when the
//! request says `interacting`) and says which: `x-voxcast-level: L/K` (level L of K, 0 the
//! finest), `x-voxcast-level-dims: XxYxZ`, `x-voxcast-level-wanted: W` (the level it wanted);
//! `x-voxcast-loading: W` while the wanted level is being read (a later frame draws it), and
//! `x-voxcast-level-error` when reading it failed.
//!
//! A frame says who drew it: `x-voxcast-backend: cpu|gpu`, and on a server on the GPU a
//! frame the GPU does not render is drawn on the CPU with `x-voxcast-backend-note: why`
//! ([`crate::backend`]). `/api/info` says the server's backend (`backend`).

use std::net::SocketAddr;
use std::sync::Arc;

use axum::extract::rejection::{JsonRejection, QueryRejection};
use axum::extract::{ConnectInfo, DefaultBodyLimit, Query, State};
use axum::http::{header, HeaderName, HeaderValue};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use serde::Deserialize;
use serde_json::{json, Value};

use voxcast::classify::{auto_transfer, preset, TransferFunction, AUTO, PRESET_NAMES};
use voxcast::render::ModeKind;
use voxcast_scene::{Resolved, Scene, DEFAULT_SIZE};

use crate::encode::{encode, Format, DEFAULT_JPEG_QUALITY};
use crate::levels::{LevelState, Levels};
use crate::queue::RenderJob;
use crate::scene::{bad, check_request, export, mode_options, SlicePlacement};
use crate::volumes::VolumeEntry;
use crate::{assets, lod, ApiError, AppState};

type Shared = State<Arc<AppState>>;

/// The longest client id accepted.
const MAX_CLIENT_ID: usize = 64;
/// The projections' default TF (`TransferFunction::grey_ramp`), offered as a preset.
const GREY_RAMP: &str = "grey-ramp";

pub(crate) fn router(state: Arc<AppState>) -> Router {
    let body_limit = state.limits.max_body_bytes;
    Router::new()
        .route("/", get(assets::index))
        .route("/static/{file}", get(assets::file))
        .route("/api/info", get(info))
        .route("/api/volumes", get(volumes))
        .route("/api/preset", get(preset_tf))
        .route("/api/tf", post(normalize_tf))
        .route("/api/render", post(render))
        .route("/api/scene", post(scene))
        .route("/api/stats", get(stats))
        .fallback(|| async { ApiError::not_found("no such page") })
        .layer(DefaultBodyLimit::max(body_limit))
        .with_state(state)
}

/// A frame (or a scene export) as the page asks for it.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct FrameRequest {
    /// The volume: absent for the server's own, `phantom:…`, or a path under the data dir.
    pub volume: Option<String>,
    /// The scene: the type of `voxcast render --scene-file`, with its names.
    #[serde(default)]
    pub scene: Scene,
    /// The transfer function, inline, in any format the CLI reads.
    pub tf: Option<Value>,
    /// The slice plane placed by the page's controls (slice mode), instead of
    /// `slice-origin` and `slice-normal`; the export writes the plane it gives.
    pub slice: Option<SlicePlacement>,
    /// `png` or `jpeg` (default png).
    pub format: Option<String>,
    /// JPEG quality 1–100.
    pub quality: Option<u8>,
    /// Whose request (newer requests of the same client supersede older ones).
    pub client: Option<String>,
    /// The request's number within its client.
    pub seq: Option<u64>,
    /// The file name the exported scene gives its transfer function.
    pub tf_file: Option<String>,
    /// True while the user moves the view (drags): the frame draws a coarse level of
    /// detail; false or absent, the fine one ([`crate::lod`]).
    #[serde(default)]
    pub interacting: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct VolumeQuery {
    volume: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PresetQuery {
    name: String,
    volume: Option<String>,
}

/// A body that is not the JSON asked for is a bad parameter (400, where axum says 422);
/// too large stays 413 and a wrong content type 415.
fn json_rejection(r: JsonRejection) -> ApiError {
    match r.status().as_u16() {
        413 | 415 => ApiError { status: r.status(), message: r.body_text() },
        _ => ApiError::bad_request(r.body_text()),
    }
}

fn query_rejection(r: QueryRejection) -> ApiError {
    ApiError::bad_request(r.body_text())
}

async fn info(
    State(s): Shared,
    q: Result<Query<VolumeQuery>, QueryRejection>,
) -> Result<Json<Value>, ApiError> {
    let Query(q) = q.map_err(query_rejection)?;
    let entry = s.volumes.get(q.volume.as_deref()).await?;
    let levels = &entry.levels;
    let range = entry.range;
    let modes = ModeKind::ALL;
    let having = |f: fn(ModeKind) -> bool| -> Vec<ModeKind> {
        modes.iter().copied().filter(|&m| f(m)).collect()
    };
    let g = levels.finest();
    let corners = g.world_corners();
    let lo = corners.iter().fold(corners[0], |a, c| a.min(*c));
    let hi = corners.iter().fold(corners[0], |a, c| a.max(*c));
    Ok(Json(json!({
        "title": entry.title,
        "volume": entry.name,
        "dims": g.dims(),
        "spacing": g.spacing(),
        "type": levels.voxel_type(),
        "range": range,
        "histogram": entry.histogram,
        "histogram_level": entry.histogram_level,
        "levels": level_list(levels),
        "finest_level": levels.finest_available(),
        "max_level_bytes": levels.max_bytes(),
        "bytes_read": levels.bytes_read(),
        "modes": modes,
        "projections": having(ModeKind::is_projection),
        "raw_opacity": having(ModeKind::uses_raw_opacity),
        "shading_modes": having(ModeKind::is_shaded),
        "world_bounds": { "lo": lo.to_array(), "hi": hi.to_array() },
        "world_center": g.world_center().to_array(),
        "mode_options": mode_options(&range),
        "presets": preset_names(),
        "formats": ["jpeg", "png"],
        "max_side": s.limits.max_side,
        "max_samples_per_frame": s.queue.max_samples_per_frame(),
        "render_timeout_s": s.queue.render_timeout().as_secs_f64(),
        "max_concurrent_renders": s.limits.max_concurrent_renders,
        "data_dir": s.volumes.has_data_dir(),
        "default_size": [DEFAULT_SIZE.0, DEFAULT_SIZE.1],
        "backend": s.queue.backend_report(),
    })))
}

/// Each level's grid, size and state, finest first.
fn level_list(levels: &Levels) -> Vec<Value> {
    let states = levels.states();
    levels
        .geometries()
        .iter()
        .zip(&states)
        .enumerate()
        .map(|(l, (g, state))| {
            let mut entry = json!({
                "level": l,
                "dims": g.dims(),
                "spacing": g.spacing(),
                "bytes": levels.bytes(l),
                "state": state.label(),
            });
            if let LevelState::Failed(why) = state {
                entry["error"] = json!(why);
            }
            entry
        })
        .collect()
}

async fn volumes(State(s): Shared) -> Json<Value> {
    Json(json!({ "data_dir": s.volumes.has_data_dir(), "entries": s.volumes.list() }))
}

async fn preset_tf(
    State(s): Shared,
    q: Result<Query<PresetQuery>, QueryRejection>,
) -> Result<Response, ApiError> {
    let Query(q) = q.map_err(query_rejection)?;
    let entry = s.volumes.get(q.volume.as_deref()).await?;
    let range = entry.range;
    let tf = if q.name == GREY_RAMP {
        TransferFunction::grey_ramp(range.min, range.max)
    } else if q.name == AUTO {
        auto_transfer(&entry.summary)
    } else {
        preset(&q.name, &range).map_err(|e| ApiError::bad_request(e.to_string()))?
    };
    Ok(json_text(tf.to_json_string()))
}

async fn normalize_tf(
    State(s): Shared,
    q: Result<Query<VolumeQuery>, QueryRejection>,
    body: String,
) -> Result<Response, ApiError> {
    let Query(q) = q.map_err(query_rejection)?;
    let entry = s.volumes.get(q.volume.as_deref()).await?;
    let range = entry.range;
    let tf = Scene::default().transfer_function(&range, None, Some(&body)).map_err(bad)?;
    Ok(json_text(tf.to_json_string()))
}

/// The names `/api/preset` takes: `auto` (DVR's default), the library's presets, and the
/// other modes' grey ramp.
fn preset_names() -> Vec<&'static str> {
    [AUTO].into_iter().chain(PRESET_NAMES.iter().copied()).chain([GREY_RAMP]).collect()
}

fn json_text(text: String) -> Response {
    ([(header::CONTENT_TYPE, "application/json")], text).into_response()
}

async fn stats(State(s): Shared) -> Json<Value> {
    let mut stats = json!(s.queue.stats());
    stats["backend"] = s.queue.backend_report();
    Json(stats)
}

/// A request made ready: the volume, the scene it renders (the slice placement resolved),
/// and the settings, camera and TF on level 0.
struct Prepared {
    entry: Arc<VolumeEntry>,
    scene: Scene,
    frame: Resolved,
}

/// Checks a request and resolves its scene on the volume's level 0: validated settings,
/// the camera (framed on level 0, whatever level is drawn), size and TF.
async fn prepare(s: &AppState, req: &FrameRequest) -> Result<Prepared, ApiError> {
    check_request(&req.scene)?;
    req.scene.check().map_err(bad)?;
    let view = req.scene.view().map_err(bad)?;
    if req.client.as_ref().is_some_and(|c| c.len() > MAX_CLIENT_ID) {
        return Err(ApiError::bad_request(format!("client id longer than {MAX_CLIENT_ID}")));
    }
    let entry = s.volumes.get(req.volume.as_deref()).await?;
    let finest = entry.levels.finest();
    let space = entry.scene_input.space.map(|s| s.0);
    let mut scene = req.scene.clone().with_file_space(space);
    if let Some(placement) = &req.slice {
        if scene.mode_kind() != ModeKind::Slice {
            return Err(ApiError::bad_request("slice applies to mode slice"));
        }
        if scene.slice_origin.is_some() || scene.slice_normal.is_some() {
            return Err(ApiError::bad_request(
                "give slice, or slice-origin and slice-normal, not both",
            ));
        }
        let (origin, normal) = placement.resolve(finest, &view)?;
        (scene.slice_origin, scene.slice_normal) = (Some(origin), Some(normal));
    }
    let size = scene.image_size(finest).map_err(bad)?;
    s.limits.check_size(size.0, size.1)?;
    let tf_text = req.tf.as_ref().map(Value::to_string);
    let mut frame = scene
        .resolve_parts(finest, &entry.range, Some(&entry.summary), tf_text.as_deref())
        .map_err(bad)?;
    s.limits.cap_gradients(&mut frame.settings, finest)?;
    Ok(Prepared { entry, scene, frame })
}

/// The level a frame draws, and what its response says about it.
struct Drawn {
    job: RenderJob,
    level: usize,
    count: usize,
    dims: [usize; 3],
    wanted: usize,
    loading: bool,
    failed: Option<String>,
}

/// Picks the level a prepared frame draws: the one it wants where it is loaded, else the
/// nearest loaded one (the wanted one then being read), skipping levels the settings do
/// not fit (an isovalue outside a coarse level's range).
fn pick_level(p: Prepared, req: &FrameRequest, peer: SocketAddr) -> Result<Drawn, ApiError> {
    let levels = &p.entry.levels;
    let finest = levels.finest();
    let wanted = lod::wanted_level(levels.geometries(), &p.scene, &p.frame.camera, req.interacting)
        .map_err(bad)?;
    let candidates = levels.candidates(wanted);
    let mut refusal = None;
    for (level, volume) in candidates.order {
        let settings = match lod::settings_on_level(&p.frame.settings, finest, &volume) {
            Ok(settings) => settings,
            Err(e) => {
                refusal.get_or_insert(e);
                continue;
            }
        };
        let dims = volume.dims();
        let tf = lod::pinned_transfer(p.frame.transfer.clone(), finest);
        let (client, seq) = (req.client.clone(), req.seq.unwrap_or(0));
        let camera = p.frame.camera.clone();
        let owner = match &client {
            Some(c) => format!("client {c}"),
            None => format!("address {}", peer.ip()),
        };
        return Ok(Drawn {
            job: RenderJob { volume, settings, tf, camera, client, seq, owner },
            level,
            count: levels.count(),
            dims,
            wanted: candidates.wanted,
            loading: candidates.loading,
            failed: candidates.failed,
        });
    }
    Err(ApiError::bad_request(match refusal {
        Some(e) => e.to_string(),
        None => "no level of the volume is in memory".to_string(),
    }))
}

fn format_of(req: &FrameRequest) -> Result<Format, ApiError> {
    let format: Format =
        req.format.as_deref().unwrap_or("png").parse().map_err(ApiError::bad_request)?;
    match (format, req.quality) {
        (_, Some(q)) if !(1..=100).contains(&q) => {
            Err(ApiError::bad_request(format!("quality {q} must be between 1 and 100")))
        }
        (Format::Jpeg(_), q) => Ok(Format::Jpeg(q.unwrap_or(DEFAULT_JPEG_QUALITY))),
        (Format::Png, _) => Ok(Format::Png),
    }
}

async fn render(
    State(s): Shared,
    ConnectInfo(peer): ConnectInfo<SocketAddr>,
    body: Result<Json<FrameRequest>, JsonRejection>,
) -> Result<Response, ApiError> {
    let Json(req) = body.map_err(json_rejection)?;
    let format = format_of(&req)?;
    let drawn = pick_level(prepare(&s, &req).await?, &req, peer)?;
    let seq = drawn.job.seq;
    let samples = drawn.job.work().samples();
    let frame = s.queue.run(drawn.job).await?;
    let (w, h, ms) = (frame.width, frame.height, frame.render_ms);
    let (backend, note) = (frame.backend, frame.backend_note);
    let rgba = frame.rgba;
    let bytes = tokio::task::spawn_blocking(move || encode(&rgba, w, h, format))
        .await
        .map_err(|e| ApiError::internal(e.to_string()))?
        .map_err(ApiError::internal)?;
    let mut response = bytes.into_response();
    let headers = response.headers_mut();
    let mut set = |name: &'static str, value: String| {
        if let Ok(v) = HeaderValue::from_str(&value) {
            headers.insert(HeaderName::from_static(name), v);
        }
    };
    set("content-type", format.content_type().to_string());
    set("cache-control", "no-store".to_string());
    set("x-render-ms", format!("{ms:.1}"));
    set("x-image-size", format!("{w}x{h}"));
    set("x-seq", seq.to_string());
    set("x-voxcast-samples", samples.to_string());
    set("x-voxcast-level", format!("{}/{}", drawn.level, drawn.count));
    let [x, y, z] = drawn.dims;
    set("x-voxcast-level-dims", format!("{x}x{y}x{z}"));
    set("x-voxcast-level-wanted", drawn.wanted.to_string());
    if drawn.loading {
        set("x-voxcast-loading", drawn.wanted.to_string());
    }
    if let Some(why) = drawn.failed {
        set("x-voxcast-level-error", why);
    }
    set("x-voxcast-backend", backend.to_string());
    if let Some(why) = note {
        // A header value is visible ASCII.
        let why = why.chars().map(|c| if c.is_ascii_graphic() { c } else { ' ' }).collect();
        set("x-voxcast-backend-note", why);
    }
    Ok(response)
}

async fn scene(
    State(s): Shared,
    body: Result<Json<FrameRequest>, JsonRejection>,
) -> Result<Json<Value>, ApiError> {
    let Json(req) = body.map_err(json_rejection)?;
    let Prepared { entry, scene, frame } = prepare(&s, &req).await?;
    let tf_file = req.tf_file.clone().unwrap_or_else(|| "voxcast-scene.tf.json".into());
    let plain = !tf_file.is_empty()
        && tf_file.len() <= 128
        && tf_file.chars().all(|c| c.is_ascii_alphanumeric() || "._-".contains(c))
        && !tf_file.starts_with('.');
    if !plain {
        return Err(ApiError::bad_request("tf-file must be a plain file name"));
    }
    let finest = entry.levels.finest();
    let scene = export(&scene, &entry.scene_input, finest, &entry.range, &frame.camera, &tf_file)?;
    Ok(Json(json!({
        "scene": scene,
        "tf": frame.transfer.to_json_string(),
        "tf_file": tf_file,
    })))
}
