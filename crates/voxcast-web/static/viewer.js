// The viewer page: camera interaction, controls, progressive frames, URL state, export.
//
// Frames: while the user drags, frames are asked for at a reduced size (JPEG), marked
// `interacting` so that the server draws a coarse level of detail; 200 ms after the last
// change (or on release) the full-size frame follows, at the fine level. At most one reduced
// frame is in flight; a change while the full frame renders sends the new request at once,
// and the server (latest request per client wins) drops the stale full frame, or stops it at
// its next 16×16 tile if it is already rendering. Each frame says which level it drew; while
// the level a full frame wanted is still being read, the full frame is asked for again.

import { TfEditor } from './tf-editor.js';

const $ = id => document.getElementById(id);
const IDLE_MS = 200;
const REFINE_MS = 250; // asking again for a full frame whose level is being read
const ORBIT_DEG_PER_PX = 0.4;

const DEFAULTS = {
  volume: '', mode: 'dvr', step: 0.5, shading: false, gradients: 'on-the-fly', background: 'black',
  projection: 'orthographic', size: 512, reduce: 4, coarse: true, flatDrag: true, coarseLevel: true,
  format: 'jpeg', quality: 85,
  // An oblique first view, jittered (no wood-grain rings), as the CLI's orbits are.
  azimuth: 30, elevation: 20, roll: 0, zoom: 1, pan: [0, 0], jitter: true, modeOptions: {},
};
const MAX_PAN = 100;

const state = { ...DEFAULTS, pan: [0, 0], modeOptions: {} };
const client = Math.random().toString(36).slice(2, 12);
let info = null;
let seq = 0, drawnSeq = 0, inflight = null, pending = null, idleTimer = null, refineTimer = null;
let framesShown = 0, lastFrame = null, lastShownFull = false, loading = 0;
const frameLog = []; // the latest frames shown: { full, renderMs, roundTripMs, size, level, … }
const canvas = $('view');
const ctx = canvas.getContext('2d');

const editor = new TfEditor({
  curve: $('tf-curve'), colors: $('tf-colors'), log: $('tf-log'),
  opValue: $('tf-op-value'), opAlpha: $('tf-op-alpha'), opDelete: $('tf-op-delete'),
  colValue: $('tf-col-value'), colColor: $('tf-col-color'), colDelete: $('tf-col-delete'),
}, interactive => requestFrame(interactive));

// Every mode but dvr shows the TF's opacity as it is (the CLI's default TF there is an
// opaque grey ramp); shading applies to dvr and iso.
const rawOpacity = mode => (info ? info.raw_opacity.includes(mode) : mode !== 'dvr');
const hasShading = mode => (info ? info.shading_modes.includes(mode) : mode === 'dvr');

function showError(message) { $('error').textContent = message || ''; }

async function errorText(response) {
  try { return (await response.json()).error; } catch { return `HTTP ${response.status}`; }
}

async function getJson(url, options) {
  const r = await fetch(url, options);
  if (!r.ok) throw new Error(await errorText(r));
  return r.json();
}

const volumeQuery = () => (state.volume ? `volume=${encodeURIComponent(state.volume)}` : '');

// ---- requests ----

function modeOptionsNow() {
  return info ? info.mode_options.filter(o => o.mode === state.mode) : [];
}

// The value of one of the current mode's controls (its start value until it is moved).
function modeOption(field) {
  const o = modeOptionsNow().find(o => o.field === field);
  return state.modeOptions[field] ?? (o ? o.value : undefined);
}

function frameRequest(full, n) {
  const side = full ? state.size : Math.max(16, Math.round(state.size / state.reduce));
  const scene = {
    // While dragging, optionally twice the step: half the samples per ray.
    mode: state.mode, step: full || !state.coarse ? state.step : 2 * state.step, background: state.background,
    azimuth: state.azimuth, elevation: state.elevation, roll: state.roll, zoom: state.zoom, pan: state.pan,
    projection: state.projection, size: `${side}x${side}`, jitter: state.jitter,
  };
  // While dragging, optionally unshaded: no gradients, the cost that dominates shaded DVR.
  if (hasShading(state.mode)) scene.shading = full || !state.flatDrag ? state.shading : false;
  // Where shaded DVR takes its normals (ray casting's; refused without shading).
  if (scene.shading && state.mode === 'dvr' && state.gradients !== 'on-the-fly') scene.gradients = state.gradients;
  const req = { scene, tf: editor.tf, format: full ? state.format : 'jpeg', quality: state.quality, client, seq: n };
  // While dragging, optionally a coarse level of detail (the server picks it).
  if (!full && state.coarseLevel) req.interacting = true;
  // The mode's controls as scene fields (the server turns the slice placement into
  // slice-origin and slice-normal).
  if (state.mode === 'lmip') scene['lmip-threshold'] = modeOption('lmip-threshold');
  if (state.mode === 'iso') scene.iso = [`${modeOption('iso-value')}:${modeOption('iso-color')}`];
  if (state.mode === 'slice') req.slice = { normal: modeOption('slice-normal'), position: modeOption('slice-position') };
  if (state.volume) req.volume = state.volume;
  return req;
}

function requestFrame(interactive) {
  clearTimeout(idleTimer);
  clearTimeout(refineTimer);
  idleTimer = refineTimer = null;
  if (interactive) {
    pending = 'reduced';
    idleTimer = setTimeout(() => { idleTimer = null; requestFrame(false); }, IDLE_MS);
  } else {
    pending = 'full';
  }
  pump();
}

function pump() {
  if (!pending || !info) return;
  if (inflight && !inflight.full) return; // pace reduced frames: one at a time
  const full = pending === 'full';
  pending = null;
  send(full);
}

async function send(full) {
  const n = ++seq;
  inflight = { seq: n, full };
  const t0 = performance.now();
  try {
    const r = await fetch('/api/render', {
      method: 'POST', headers: { 'content-type': 'application/json' },
      body: JSON.stringify(frameRequest(full, n)),
    });
    if (r.status === 409) return; // superseded by a newer request
    if (!r.ok) { showError(await errorText(r)); return; }
    const bitmap = await createImageBitmap(await r.blob(), { colorSpaceConversion: 'none', premultiplyAlpha: 'none' });
    if (n < drawnSeq) return;
    drawnSeq = n;
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    ctx.drawImage(bitmap, 0, 0, canvas.width, canvas.height);
    showError('');
    frameShown(r, full, performance.now() - t0);
  } catch (e) {
    showError(String(e.message || e));
  } finally {
    if (inflight && inflight.seq === n) inflight = null;
    pump();
  }
}

function frameShown(response, full, roundTripMs) {
  framesShown++;
  lastShownFull = full;
  const ms = parseFloat(response.headers.get('x-render-ms'));
  const size = response.headers.get('x-image-size');
  const level = levelOf(response);
  lastFrame = { full, renderMs: ms, roundTripMs, size, ...level };
  frameLog.push(lastFrame);
  if (frameLog.length > 500) frameLog.splice(0, 100);
  // Who drew it: said when it was the GPU, or the CPU standing in for it (with why).
  const backend = response.headers.get('x-voxcast-backend');
  const note = response.headers.get('x-voxcast-backend-note');
  const on = backend === 'gpu' ? ' on the GPU' : note ? ' on the CPU' : '';
  const info = $('frame-info');
  info.textContent =
    `${size}${full ? '' : ' (reduced)'} · render ${ms.toFixed(0)} ms${on} · round trip ${roundTripMs.toFixed(0)} ms`;
  info.title = note || '';
  showLevel(level);
  if (level.error) showError(level.error);
  // The fine level is being read: ask again until it is drawn.
  if (full && level.loading !== null && !pending && !idleTimer) {
    refineTimer = setTimeout(() => { refineTimer = null; requestFrame(false); }, REFINE_MS);
  }
  if (full) saveUrlState();
}

// The level of detail a frame drew, from its headers.
function levelOf(response) {
  const [level, levels] = (response.headers.get('x-voxcast-level') || '0/1').split('/').map(Number);
  const loading = response.headers.get('x-voxcast-loading');
  return {
    level, levels, dims: (response.headers.get('x-voxcast-level-dims') || '').replaceAll('x', '×'),
    wanted: Number(response.headers.get('x-voxcast-level-wanted') || level),
    loading: loading === null ? null : Number(loading),
    error: response.headers.get('x-voxcast-level-error'),
  };
}

function showLevel({ level, levels, dims, loading }) {
  let text = `level ${level} of ${levels} (${dims})`;
  if (loading !== null) text += ` · reading level ${loading}…`;
  $('level-info').textContent = text;
}

// ---- URL state ----

function saveUrlState() {
  const s = { ...state, tf: editor.tf };
  history.replaceState(null, '', '#' + encodeURIComponent(JSON.stringify(s)));
}

function loadUrlState() {
  if (location.hash.length < 2) return null;
  try {
    const s = JSON.parse(decodeURIComponent(location.hash.slice(1)));
    for (const k of Object.keys(DEFAULTS)) if (k in s) state[k] = s[k];
    return s.tf || null;
  } catch { return null; }
}

// ---- camera interaction ----

const pointers = new Map();

function bindCamera() {
  canvas.addEventListener('pointerdown', e => {
    canvas.setPointerCapture(e.pointerId);
    pointers.set(e.pointerId, { x: e.clientX, y: e.clientY });
    canvas.classList.add('dragging');
  });
  canvas.addEventListener('pointermove', e => {
    const prev = pointers.get(e.pointerId);
    if (!prev) return;
    if (pointers.size === 2) { pinch(e); return; }
    const [dx, dy] = [e.clientX - prev.x, e.clientY - prev.y];
    pointers.set(e.pointerId, { x: e.clientX, y: e.clientY });
    if (e.shiftKey) pan(dx, dy); else orbit(dx, dy);
    requestFrame(true);
  });
  const end = e => {
    if (!pointers.delete(e.pointerId)) return;
    canvas.classList.remove('dragging');
    requestFrame(false);
  };
  canvas.addEventListener('pointerup', end);
  canvas.addEventListener('pointercancel', end);
  canvas.addEventListener('wheel', e => {
    e.preventDefault();
    state.zoom = Math.min(100, Math.max(0.05, state.zoom * Math.exp(-e.deltaY * 0.0015)));
    requestFrame(true);
  }, { passive: false });
  canvas.addEventListener('dblclick', () => {
    const { azimuth, elevation, roll, zoom } = DEFAULTS;
    Object.assign(state, { azimuth, elevation, roll, zoom, pan: [0, 0] });
    requestFrame(false);
  });
}

function orbit(dx, dy) {
  state.azimuth = wrap(state.azimuth - dx * ORBIT_DEG_PER_PX);
  state.elevation = wrap(state.elevation + dy * ORBIT_DEG_PER_PX);
}

function wrap(deg) { return ((deg + 180) % 360 + 360) % 360 - 180; }

function pan(dx, dy) {
  // One canvas height is 2/zoom bounding radii (orthographic framing).
  const perPx = 2 / (state.zoom * canvas.getBoundingClientRect().height);
  const clamp = p => Math.min(MAX_PAN, Math.max(-MAX_PAN, p));
  state.pan = [clamp(state.pan[0] - dx * perPx), clamp(state.pan[1] + dy * perPx)];
}

function pinch(e) {
  const ids = [...pointers.keys()];
  const other = pointers.get(ids.find(id => id !== e.pointerId));
  const prev = pointers.get(e.pointerId);
  const before = Math.hypot(prev.x - other.x, prev.y - other.y);
  const after = Math.hypot(e.clientX - other.x, e.clientY - other.y);
  pointers.set(e.pointerId, { x: e.clientX, y: e.clientY });
  if (before > 0) state.zoom = Math.min(100, Math.max(0.05, state.zoom * after / before));
  requestFrame(true);
}

// ---- controls ----

function fillSelect(select, values, selected) {
  select.replaceChildren(...values.map(v => new Option(v, v, false, v === selected)));
}

function bindControls() {
  const on = (id, event, f) => $(id).addEventListener(event, f);
  on('mode', 'change', () => switchMode($('mode').value));
  on('step', 'change', () => { const v = parseFloat($('step').value); if (v > 0) state.step = v; requestFrame(false); });
  on('shading', 'change', () => { state.shading = $('shading').checked; requestFrame(false); });
  on('gradients', 'change', () => { state.gradients = $('gradients').value; requestFrame(false); });
  on('jitter', 'change', () => { state.jitter = $('jitter').checked; requestFrame(false); });
  on('background', 'change', () => { state.background = $('background').value; requestFrame(false); });
  on('projection', 'change', () => { state.projection = $('projection').value; requestFrame(false); });
  on('size', 'change', () => { setSize(parseInt($('size').value, 10)); requestFrame(false); });
  on('reduce', 'change', () => { state.reduce = parseInt($('reduce').value, 10); });
  on('coarse', 'change', () => { state.coarse = $('coarse').checked; });
  on('flat-drag', 'change', () => { state.flatDrag = $('flat-drag').checked; });
  on('coarse-level', 'change', () => { state.coarseLevel = $('coarse-level').checked; });
  on('format', 'change', () => { state.format = $('format').value; requestFrame(false); });
  on('quality', 'change', () => { state.quality = parseInt($('quality').value, 10); requestFrame(false); });
  on('tf-preset', 'change', () => loadPreset($('tf-preset').value));
  on('tf-save', 'click', saveTf);
  on('tf-load', 'change', loadTfFile);
  on('scene-export', 'click', exportScene);
  on('copy-link', 'click', () => navigator.clipboard && navigator.clipboard.writeText(location.href));
  on('volume', 'change', () => openVolume($('volume').value));
}

function syncControls() {
  $('mode').value = state.mode;
  $('step').value = state.step;
  $('shading').checked = state.shading;
  $('shading').disabled = !hasShading(state.mode);
  $('gradients').value = state.gradients;
  $('gradients').disabled = state.mode !== 'dvr';
  $('jitter').checked = state.jitter;
  $('background').value = state.background;
  $('projection').value = state.projection;
  $('size').value = String(state.size);
  $('reduce').value = String(state.reduce);
  $('coarse').checked = state.coarse;
  $('flat-drag').checked = state.flatDrag;
  $('coarse-level').checked = state.coarseLevel;
  $('format').value = state.format;
  $('quality').value = state.quality;
  buildModeOptions();
}

function setSize(side) {
  state.size = side;
  canvas.width = canvas.height = side;
}

function buildModeOptions() {
  const box = $('mode-options');
  box.replaceChildren(...modeOptionsNow().map(o => {
    const label = document.createElement('label');
    label.textContent = o.label + ' ';
    const input = o.kind === 'choice' ? document.createElement('select') : document.createElement('input');
    const value = state.modeOptions[o.field] ?? o.value;
    if (o.kind === 'choice') fillSelect(input, o.choices, value);
    else if (o.kind === 'color') Object.assign(input, { type: 'color', value });
    else Object.assign(input, { type: 'range', min: o.min, max: o.max, step: (o.max - o.min) / 200 || 0.01, value });
    input.id = 'opt-' + o.field;
    input.addEventListener('input', () => {
      state.modeOptions[o.field] = o.kind === 'range' ? parseFloat(input.value) : input.value;
      requestFrame(true);
    });
    input.addEventListener('change', () => requestFrame(false));
    label.append(input);
    return label;
  }));
}

// Dvr and the other modes keep their own transfer functions: by default, as in the CLI,
// dvr's `auto` (derived from the volume's histogram) and an opaque grey ramp for the others
// (iso colours its surfaces itself).
const tfByKind = { dvr: null, raw: null };
const tfKind = mode => (rawOpacity(mode) ? 'raw' : 'dvr');
const defaultPreset = mode => (rawOpacity(mode) ? 'grey-ramp' : 'auto');

async function switchMode(mode) {
  const before = tfKind(state.mode);
  tfByKind[before] = editor.tf;
  state.mode = mode;
  const after = tfKind(mode);
  syncControls();
  if (after !== before) {
    if (tfByKind[after]) editor.setTf(tfByKind[after]);
    else await loadPreset(defaultPreset(mode), false);
  }
  requestFrame(false);
}

async function loadPreset(name, render = true) {
  loading++;
  try {
    const q = volumeQuery();
    editor.setTf(await getJson(`/api/preset?name=${encodeURIComponent(name)}${q ? '&' + q : ''}`));
    if (render) requestFrame(false);
  } catch (e) { showError(e.message); } finally { loading--; }
}

function download(name, text) {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(new Blob([text], { type: 'application/json' }));
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10000);
}

async function normalizedTf(text) {
  const q = volumeQuery();
  const r = await fetch('/api/tf' + (q ? '?' + q : ''), { method: 'POST', body: text });
  if (!r.ok) throw new Error(await errorText(r));
  return r.text();
}

async function saveTf() {
  try { download('voxcast-tf.json', await normalizedTf(JSON.stringify(editor.tf))); } catch (e) { showError(e.message); }
}

async function loadTfFile() {
  const file = $('tf-load').files[0];
  if (!file) return;
  try {
    editor.setTf(JSON.parse(await normalizedTf(await file.text())));
    requestFrame(false);
  } catch (e) { showError(e.message); }
  $('tf-load').value = '';
}

async function exportScene() {
  try {
    const req = frameRequest(true, 0);
    delete req.client;
    req['tf-file'] = 'voxcast-scene.tf.json';
    const out = await getJson('/api/scene', {
      method: 'POST', headers: { 'content-type': 'application/json' }, body: JSON.stringify(req),
    });
    download('voxcast-scene.json', JSON.stringify(out.scene, null, 2) + '\n');
    download(out.tf_file, out.tf);
    showError('');
  } catch (e) { showError(e.message); }
}

// ---- volumes ----

async function loadInfo() {
  const q = volumeQuery();
  info = await getJson('/api/info' + (q ? '?' + q : ''));
  $('title').textContent = info.title;
  const [x, y, z] = info.dims;
  $('volume-facts').textContent =
    `${x}×${y}×${z} ${info.type}, values ${info.range.min.toPrecision(4)} … ${info.range.max.toPrecision(4)}`;
  $('level-facts').textContent = levelFacts(info);
  fillSelect($('mode'), info.modes, state.mode);
  fillSelect($('tf-preset'), info.presets, null);
  $('tf-preset').prepend(new Option('—', '', true, true));
  editor.setVolume(info);
}

// A byte count for people.
function bytes(n) {
  const [unit, size] = n >= 2 ** 30 ? ['GiB', 2 ** 30] : n >= 2 ** 20 ? ['MiB', 2 ** 20] : ['KiB', 2 ** 10];
  return `${(n / size).toFixed(n >= 10 * size ? 0 : 1)} ${unit}`;
}

// The levels of detail in a line, and the levels over the server's memory limit.
function levelFacts(info) {
  const dims = l => l.dims.join('×');
  const levels = info.levels;
  let text = levels.length > 1
    ? `${levels.length} levels of detail, ${dims(levels[0])} to ${dims(levels[levels.length - 1])}`
    : 'one level of detail';
  // Levels over the limit are the finest ones: 0 to n − 1.
  const n = levels.filter(l => l.state === 'over the limit').length;
  if (n > 0 && n < levels.length) {
    const over = n > 1 ? `levels 0 to ${n - 1} are` : `level 0 (${bytes(levels[0].bytes)}) is`;
    text += `; ${over} over this server's memory limit of ${bytes(info.max_level_bytes)}:` +
      ` the finest shown is level ${n} (${dims(levels[n])})`;
  }
  return text;
}

async function loadVolumeList() {
  if (!info.data_dir) return;
  const list = await getJson('/api/volumes');
  fillSelect($('volume'), ['', ...list.entries], state.volume);
  $('volume').options[0].textContent = '(server volume)';
  $('volume-row').hidden = false;
}

async function openVolume(name) {
  state.volume = name;
  // The controls over the data range start again for the new range.
  delete state.modeOptions['iso-value'];
  delete state.modeOptions['lmip-threshold'];
  try {
    await loadInfo();
    tfByKind.dvr = tfByKind.raw = null;
    syncControls();
    await loadPreset(defaultPreset(state.mode), false);
    requestFrame(false);
  } catch (e) { showError(e.message); }
}

async function start() {
  const tfFromUrl = loadUrlState();
  setSize(state.size);
  bindCamera();
  bindControls();
  try {
    await loadInfo();
    if (!info.modes.includes(state.mode)) state.mode = 'dvr';
    syncControls();
    await loadVolumeList();
    if (tfFromUrl) editor.setTf(tfFromUrl);
    else await loadPreset(defaultPreset(state.mode), false);
    requestFrame(false);
  } catch (e) { showError(e.message); }
}

// For tests and the console.
window.voxcast = {
  state, editor, client, frameLog,
  get info() { return info; },
  get framesShown() { return framesShown; },
  get lastFrame() { return lastFrame; },
  get idle() {
    return !loading && !inflight && !pending && !idleTimer && !refineTimer && lastShownFull && framesShown > 0;
  },
};

start();
