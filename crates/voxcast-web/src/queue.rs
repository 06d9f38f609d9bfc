//! The render queue: a work budget checked before a frame starts, fair turns between
//! clients, a deadline per request, and the latest request of each client winning.
//!
//! - **Budget.** A frame's work is estimated before anything else
//!   ([`voxcast::render::WorkEstimate`]: rays × the most samples a ray can take through the
//!   kept box at the step); past [`Limits::max_samples_per_frame`] it is refused at once
//!   (413, the budget in the message).
//! - **Fair turns** ([`crate::turns`]). Each client — its client id, else its address — has
//!   its own queue and holds at most one of the `max_concurrent_renders` slots at a time;
//!   free slots go round-robin to the clients waiting. Each slot renders on its own pool
//!   of as many threads as cores, so frames of different clients render at once, the cores
//!   time-shared: one client's long frame never holds another's small one behind it.
//! - **Deadline.** A request has [`Limits::render_timeout`] from its arrival: one still
//!   waiting then is answered 503, and a render still running is cancelled through the
//!   library's flag (it stops at its next tile) and answered 503, whether or not the client
//!   is still there. A render whose client has gone is cancelled too.
//!
//! Each request may carry a client id and a sequence number, and gets a cancel flag. A
//! client's newer request makes its older ones stale and sets their flags: a stale request
//! still waiting for a slot is dropped before it starts (answered 409), and a stale one that
//! is running stops at its next 16×16 tile (`voxcast::render::render_cancellable` checks
//! the flag before each tile) and is answered 409 too. Every frame, orthographic or
//! perspective, is one call of the library, so the server's frame is the CLI's image.
//!
//! Requests past `max_concurrent_renders + max_queued_renders` are refused at once (503).
//!
//! On the GPU backend ([`crate::backend`]) the same budget, turns and deadline hold: a GPU
//! frame holds its client's slot like a CPU frame (its rays are set up on the slot's pool).
//! A dispatch cannot be stopped part-way, so the flag — a newer request, the deadline, the
//! client gone — is looked at before the dispatch and after the read-back: a frame
//! cancelled while on the GPU is answered (409 or 503) once its dispatch ends, never
//! encoded. The budget keeps a GPU dispatch as short as a CPU frame of the same work.

use serde::Serialize;
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicU8, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use tokio::sync::Notify;
use voxcast::camera::Camera;
use voxcast::classify::TransferFunction;
use voxcast::render::{RenderError, RenderSettings, WorkEstimate};
use voxcast::Volume;

use crate::backend::{Backend, Frames};
use crate::turns::{Turn, Turns};
use crate::{ApiError, Limits};

/// Client ids remembered before the idle ones are forgotten.
const MAX_CLIENTS: usize = 4096;

/// One frame to render.
#[derive(Debug, Clone)]
pub struct RenderJob {
    /// The volume sampled: the level of detail the frame draws.
    pub volume: Arc<Volume>,
    /// Mode, step, shading, background, … (checked against the volume).
    pub settings: RenderSettings,
    /// The transfer function.
    pub tf: TransferFunction,
    /// The camera (its size is the frame's).
    pub camera: Camera,
    /// Whose request this is (its newer requests supersede it).
    pub client: Option<String>,
    /// The request's number within its client.
    pub seq: u64,
    /// Whose turn the frame waits for: the client id where given, else the address the
    /// request came from.
    pub owner: String,
}

impl RenderJob {
    /// The frame's work ([`RenderSettings::work`] on the level drawn).
    pub fn work(&self) -> WorkEstimate {
        self.settings.work(self.volume.geometry(), &self.camera)
    }
}

/// A rendered frame, 8-bit straight RGBA.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Row-major RGBA bytes.
    pub rgba: Vec<u8>,
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Wall time of the render in milliseconds.
    pub render_ms: f64,
    /// Who drew it: `cpu` or `gpu`.
    pub backend: &'static str,
    /// Why a server on the GPU drew this frame on the CPU.
    pub backend_note: Option<String>,
}

/// Counters since start (what `/api/stats` reports).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct QueueStats {
    /// Frame requests received.
    pub requested: u64,
    /// Renders started.
    pub started: u64,
    /// Renders finished.
    pub completed: u64,
    /// Stale requests dropped before they started.
    pub dropped: u64,
    /// Stale renders stopped part-way.
    pub cancelled: u64,
    /// Requests refused with 503 because the queue was full.
    pub refused: u64,
    /// Requests refused (413) because their work was over the budget.
    pub over_budget: u64,
    /// Requests answered 503 at the render timeout: still waiting, or cancelled while
    /// rendering.
    pub timed_out: u64,
    /// Requests running or waiting now.
    pub in_progress: u64,
    /// Wall time of the finished renders, in microseconds.
    pub completed_us: u64,
    /// Wall time of the cancelled renders, start to stop, in microseconds.
    pub cancelled_us: u64,
    /// The longest time from a running render's flag being set to its stop, in microseconds.
    pub cancel_latency_us_max: u64,
    /// The same for the latest cancelled render.
    pub cancel_latency_us_last: u64,
    /// Frames drawn on the GPU.
    pub gpu_frames: u64,
    /// Frames a server on the GPU drew on the CPU (what the GPU does not render).
    pub cpu_fallbacks: u64,
}

#[derive(Debug, Default)]
struct Counters {
    requested: AtomicU64,
    started: AtomicU64,
    completed: AtomicU64,
    dropped: AtomicU64,
    cancelled: AtomicU64,
    refused: AtomicU64,
    over_budget: AtomicU64,
    timed_out: AtomicU64,
    completed_us: AtomicU64,
    cancelled_us: AtomicU64,
    cancel_latency_us_max: AtomicU64,
    cancel_latency_us_last: AtomicU64,
    gpu_frames: AtomicU64,
    cpu_fallbacks: AtomicU64,
}

fn bump(c: &AtomicU64, n: u64) {
    c.fetch_add(n, Ordering::Relaxed);
}

fn micros(d: std::time::Duration) -> u64 {
    u64::try_from(d.as_micros()).unwrap_or(u64::MAX)
}

/// Why a request's flag was set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
enum Why {
    /// A newer request of the same client came.
    Superseded = 1,
    /// The render timeout passed.
    Deadline = 2,
    /// Nobody waits for the answer any more.
    Gone = 3,
}

/// A request's cancel flag, why and when it was set, and a wake-up for its wait.
#[derive(Debug, Default)]
struct Cancel {
    flag: AtomicBool,
    why: AtomicU8,
    at: Mutex<Option<Instant>>,
    wake: Notify,
}

impl Cancel {
    fn set(&self) {
        self.set_for(Why::Superseded);
    }
    /// Sets the flag for `why` (the first reason stays). The reason and the time are
    /// stored before the flag, so whoever sees the flag set sees why.
    fn set_for(&self, why: Why) {
        let first = self.why.compare_exchange(0, why as u8, Ordering::AcqRel, Ordering::Acquire);
        if first.is_ok() {
            if let Ok(mut at) = self.at.lock() {
                *at = Some(Instant::now());
            }
            self.flag.store(true, Ordering::Release);
            self.wake.notify_one();
        }
    }
    /// Why the flag is set; `None` while it is not.
    fn why(&self) -> Option<Why> {
        if !self.is_set() {
            return None;
        }
        match self.why.load(Ordering::Acquire) {
            1 => Some(Why::Superseded),
            2 => Some(Why::Deadline),
            3 => Some(Why::Gone),
            _ => None,
        }
    }
    fn is_set(&self) -> bool {
        self.flag.load(Ordering::Acquire)
    }
    fn set_at(&self) -> Option<Instant> {
        self.at.lock().ok().and_then(|at| *at)
    }
}

/// A client's newest sequence number and the flags of its requests not yet answered.
#[derive(Debug, Default)]
struct ClientState {
    newest: u64,
    live: Vec<(u64, Arc<Cancel>)>,
}

#[derive(Debug)]
struct Inner {
    turns: Arc<Turns>,
    capacity: usize,
    limits: Limits,
    in_progress: AtomicUsize,
    clients: Mutex<HashMap<String, ClientState>>,
    counters: Counters,
    frames: Frames,
}

/// The render queue (cheap to clone; clones share it).
#[derive(Debug, Clone)]
pub struct RenderQueue {
    inner: Arc<Inner>,
}

/// A place in the queue, given back when dropped.
struct Place(Arc<Inner>);

impl Drop for Place {
    fn drop(&mut self) {
        self.0.in_progress.fetch_sub(1, Ordering::AcqRel);
    }
}

/// A request's registration with its client, removed when dropped.
struct Ticket {
    inner: Arc<Inner>,
    client: Option<String>,
    cancel: Arc<Cancel>,
}

impl Drop for Ticket {
    fn drop(&mut self) {
        let (Some(c), Ok(mut clients)) = (&self.client, self.inner.clients.lock()) else { return };
        if let Some(state) = clients.get_mut(c) {
            state.live.retain(|(_, f)| !Arc::ptr_eq(f, &self.cancel));
        }
    }
}

impl Inner {
    /// Registers request `seq` of `client`: flags its older live requests, and flags this
    /// one at once if a newer one came first.
    fn register(self: &Arc<Self>, client: &Option<String>, seq: u64) -> Ticket {
        let cancel = Arc::new(Cancel::default());
        let ticket = Ticket { inner: self.clone(), client: client.clone(), cancel: cancel.clone() };
        let (Some(c), Ok(mut clients)) = (client, self.clients.lock()) else { return ticket };
        if clients.len() >= MAX_CLIENTS && !clients.contains_key(c) {
            clients.retain(|_, s| !s.live.is_empty());
        }
        let state = clients.entry(c.clone()).or_default();
        if seq < state.newest {
            cancel.set();
        } else {
            state.newest = seq;
            for (_, older) in state.live.iter().filter(|(s, _)| *s < seq) {
                older.set();
            }
        }
        state.live.push((seq, cancel));
        ticket
    }

    fn enter(self: &Arc<Self>) -> Option<Place> {
        let now = self.in_progress.fetch_add(1, Ordering::AcqRel);
        let place = Place(self.clone());
        (now < self.capacity).then_some(place)
    }
}

impl RenderQueue {
    /// A queue with the limits' concurrency and queue length, rendering on the CPU.
    pub fn new(limits: &Limits) -> RenderQueue {
        RenderQueue::with_backend(limits, Backend::Cpu)
    }

    /// A queue with the limits' concurrency and queue length, rendering on `backend`.
    pub fn with_backend(limits: &Limits, backend: Backend) -> RenderQueue {
        let running = limits.max_concurrent_renders.max(1);
        RenderQueue {
            inner: Arc::new(Inner {
                turns: Arc::new(Turns::new(running)),
                capacity: running + limits.max_queued_renders,
                limits: limits.clone(),
                in_progress: AtomicUsize::new(0),
                clients: Mutex::new(HashMap::new()),
                counters: Counters::default(),
                frames: Frames::new(backend),
            }),
        }
    }

    /// The counters.
    pub fn stats(&self) -> QueueStats {
        let c = &self.inner.counters;
        let get = |a: &AtomicU64| a.load(Ordering::Relaxed);
        QueueStats {
            requested: get(&c.requested),
            started: get(&c.started),
            completed: get(&c.completed),
            dropped: get(&c.dropped),
            cancelled: get(&c.cancelled),
            refused: get(&c.refused),
            over_budget: get(&c.over_budget),
            timed_out: get(&c.timed_out),
            in_progress: self.inner.in_progress.load(Ordering::Relaxed) as u64,
            completed_us: get(&c.completed_us),
            cancelled_us: get(&c.cancelled_us),
            cancel_latency_us_max: get(&c.cancel_latency_us_max),
            cancel_latency_us_last: get(&c.cancel_latency_us_last),
            gpu_frames: get(&c.gpu_frames),
            cpu_fallbacks: get(&c.cpu_fallbacks),
        }
    }

    /// The backend frames go to.
    pub fn backend(&self) -> &Backend {
        self.inner.frames.backend()
    }

    /// The backend as `/api/info` and `/api/stats` report it: `{"name": "cpu"}`, or on the
    /// GPU the adapter and what has been uploaded to it.
    pub fn backend_report(&self) -> serde_json::Value {
        self.inner.frames.report()
    }

    /// The work budget per frame, in samples.
    pub fn max_samples_per_frame(&self) -> u64 {
        self.inner.limits.max_samples_per_frame
    }

    /// The render timeout.
    pub fn render_timeout(&self) -> Duration {
        self.inner.limits.render_timeout
    }

    /// Checks `job`'s work against the budget, waits for its client's turn and renders it:
    /// 413 over the budget, 503 when the queue is full or at the render timeout, 409 when a
    /// newer request of the same client came first (before or during the render).
    pub async fn run(&self, job: RenderJob) -> Result<Frame, ApiError> {
        let inner = &self.inner;
        bump(&inner.counters.requested, 1);
        if let Err(e) = inner.limits.check_work(&job.work(), &job.camera) {
            bump(&inner.counters.over_budget, 1);
            return Err(e);
        }
        let now = tokio::time::Instant::now();
        let deadline = now
            .checked_add(inner.limits.render_timeout)
            .unwrap_or_else(|| now + Duration::from_secs(365 * 86_400));
        let ticket = inner.register(&job.client, job.seq);
        let Some(place) = inner.enter() else {
            bump(&inner.counters.refused, 1);
            return Err(ApiError::busy());
        };
        let mut wait = inner.turns.wait(job.owner.clone());
        let turn = tokio::select! {
            turn = wait.turn() => turn,
            () = ticket.cancel.wake.notified() => {
                bump(&inner.counters.dropped, 1);
                return Err(ApiError::superseded());
            }
            () = tokio::time::sleep_until(deadline) => {
                bump(&inner.counters.timed_out, 1);
                return Err(ApiError::timed_out(format!(
                    "no render slot came free within the server's render timeout of {}",
                    seconds(inner.limits.render_timeout)
                )));
            }
        };
        drop(wait);
        if ticket.cancel.is_set() {
            bump(&inner.counters.dropped, 1);
            return Err(ApiError::superseded());
        }
        bump(&inner.counters.started, 1);
        // The deadline holds whether or not the request is still there to see it.
        let cancel = ticket.cancel.clone();
        let watchdog = tokio::spawn(async move {
            tokio::time::sleep_until(deadline).await;
            cancel.set_for(Why::Deadline);
        });
        let gone = SetOnDrop(Some(ticket.cancel.clone()));
        let inner = inner.clone();
        let task = tokio::task::spawn_blocking(move || {
            let out = run_blocking(&inner, &job, &ticket.cancel, place, turn);
            watchdog.abort();
            out
        });
        let out = task.await.map_err(|e| ApiError::internal(format!("render failed: {e}")));
        gone.disarm();
        out?
    }
}

/// Sets a flag for [`Why::Gone`] when dropped: the request's future was dropped while
/// its frame rendered (the client went away).
struct SetOnDrop(Option<Arc<Cancel>>);

impl SetOnDrop {
    /// The render has answered: nothing to set.
    fn disarm(mut self) {
        self.0 = None;
    }
}

impl Drop for SetOnDrop {
    fn drop(&mut self) {
        if let Some(cancel) = self.0.take() {
            cancel.set_for(Why::Gone);
        }
    }
}

/// `d` in seconds for a message: `30 s`, `0.25 s`.
pub(crate) fn seconds(d: Duration) -> String {
    format!("{} s", d.as_secs_f64())
}

/// Renders on a blocking thread, on the turn's pool, holding the place and the turn until
/// done.
fn run_blocking(
    inner: &Inner,
    job: &RenderJob,
    cancel: &Cancel,
    _place: Place,
    turn: Turn,
) -> Result<Frame, ApiError> {
    let c = &inner.counters;
    let start = Instant::now();
    let outcome = turn.install(|| inner.frames.render(job, &cancel.flag));
    drop(turn);
    let elapsed = start.elapsed();
    match outcome {
        Ok(drawn) => {
            bump(&c.completed, 1);
            bump(&c.completed_us, micros(elapsed));
            match (drawn.backend, &inner.frames.backend()) {
                ("gpu", _) => bump(&c.gpu_frames, 1),
                (_, Backend::Cpu) => {}
                #[cfg(feature = "gpu")]
                (_, Backend::Gpu(_)) => bump(&c.cpu_fallbacks, 1),
            }
            let render_ms = elapsed.as_secs_f64() * 1e3;
            Ok(Frame {
                rgba: drawn.rgba,
                width: drawn.width,
                height: drawn.height,
                render_ms,
                backend: drawn.backend,
                backend_note: drawn.note,
            })
        }
        Err(RenderError::Cancelled) => {
            bump(&c.cancelled, 1);
            bump(&c.cancelled_us, micros(elapsed));
            let latency = cancel.set_at().map(|at| micros(at.elapsed())).unwrap_or(0);
            c.cancel_latency_us_last.store(latency, Ordering::Relaxed);
            c.cancel_latency_us_max.fetch_max(latency, Ordering::Relaxed);
            if cancel.why() == Some(Why::Deadline) {
                bump(&c.timed_out, 1);
                return Err(ApiError::timed_out(format!(
                    "render cancelled after {:.1} s: past the server's render timeout of {}",
                    elapsed.as_secs_f64(),
                    seconds(inner.limits.render_timeout)
                )));
            }
            Err(ApiError::superseded())
        }
        // The device failed: our fault, not the request's.
        Err(e @ RenderError::Backend { .. }) => Err(ApiError::internal(e.to_string())),
        Err(e) => Err(ApiError::bad_request(e.to_string())),
    }
}
