// Drives the viewer in headless Chromium (playwright-core, Debian's /usr/bin/chromium).
// Usage: node viewer.mjs URL OUTDIR [CHROMIUM] [STORE_URL]. Writes OUTDIR/results.json, the
// saved TF, the exported scene, the full-resolution canvas as raw RGBA, and screenshots.
// STORE_URL: a server whose data dir holds ml.ome.zarr (64³, 32³, 16³) and whose memory
// limit leaves level 0 out. Exits 1 with a message on the first failed check.

import { chromium } from 'playwright-core';
import { writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { fileURLToPath } from 'node:url';

// The TF of the README's Marschner–Lobb picture, for the README's screenshot.
const readmeTf = fileURLToPath(new URL('../../../../examples/tf/marschner-lobb.json', import.meta.url));

const [url, out, executablePath = '/usr/bin/chromium', storeUrl] = process.argv.slice(2);
const results = { checks: [] };

function check(name, ok, detail) {
  results.checks.push({ name, ok, detail });
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${name}: ${JSON.stringify(detail)}`);
  if (!ok) throw new Error(`${name} failed: ${JSON.stringify(detail)}`);
}

const idle = page => page.waitForFunction(() => window.voxcast && window.voxcast.idle, null, { timeout: 120000 });

// Copies the canvas pixels into window.__snaps[name]; returns the count of distinct colours.
const snap = (page, name) => page.evaluate(n => {
  const c = document.getElementById('view');
  const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
  (window.__snaps ||= {})[n] = d;
  const colours = new Set();
  for (let i = 0; i < d.length; i += 4 * 97) colours.add((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]);
  return colours.size;
}, name);

// The fraction of a snapshot's pixels that are not the black background.
const coverage = (page, name) => page.evaluate(n => {
  const d = window.__snaps[n];
  let k = 0;
  for (let i = 0; i < d.length; i += 4) if (d[i] || d[i + 1] || d[i + 2]) k++;
  return k / (d.length / 4);
}, name);

// Sets a control's value as a user would (input while moving, change on release).
const setControl = (page, selector, value) => page.evaluate(([sel, v]) => {
  const el = document.querySelector(sel);
  el.value = v;
  el.dispatchEvent(new Event('input'));
  el.dispatchEvent(new Event('change'));
  return el.value;
}, [selector, String(value)]);

// The full-size canvas pixels as raw RGBA, written to OUTDIR/name.
async function saveCanvas(page, name) {
  const canvas = await page.evaluate(() => {
    const c = document.getElementById('view');
    return { width: c.width, height: c.height, data: Array.from(c.getContext('2d').getImageData(0, 0, c.width, c.height).data) };
  });
  writeFileSync(join(out, name), Buffer.from(canvas.data));
  return { width: canvas.width, height: canvas.height };
}

// The fraction of pixels that differ between two snapshots.
const diff = (page, a, b) => page.evaluate(([a, b]) => {
  const [x, y] = [window.__snaps[a], window.__snaps[b]];
  let n = 0;
  for (let i = 0; i < x.length; i += 4) if (x[i] !== y[i] || x[i + 1] !== y[i + 1] || x[i + 2] !== y[i + 2]) n++;
  return n / (x.length / 4);
}, [a, b]);

async function download(page, click, count, names) {
  const got = [];
  const all = new Promise(resolve => page.on('download', d => { got.push(d); if (got.length === count) resolve(); }));
  await page.click(click);
  await all;
  page.removeAllListeners('download');
  for (const [i, d] of got.entries()) await d.saveAs(join(out, names[i] || d.suggestedFilename()));
  return got.map(d => d.suggestedFilename());
}

// Drags across the canvas (with shift: a pan) for about `steps` × 33 ms; reports the
// reduced frames shown meanwhile, their rate, their server render times, the levels of
// detail they drew and the level texts the status line showed during the drag.
async function dragCamera(page, { steps = 30, shift = false, dx = 4, dy = 1.5 } = {}) {
  const box = await page.locator('#view').boundingBox();
  const [x, y] = [box.x + box.width / 2 - (steps * dx) / 2, box.y + box.height / 2 - (steps * dy) / 2];
  const before = await page.evaluate(() => window.voxcast.framesShown);
  const logBefore = await page.evaluate(() => window.voxcast.frameLog.length);
  if (shift) await page.keyboard.down('Shift');
  await page.mouse.move(x, y);
  await page.mouse.down();
  const t0 = Date.now();
  const levelTexts = new Set();
  for (let i = 1; i <= steps; i++) {
    await page.mouse.move(x + dx * i, y + dy * i);
    await page.waitForTimeout(30);
    levelTexts.add(await page.textContent('#level-info'));
  }
  const seconds = (Date.now() - t0) / 1000;
  const shown = (await page.evaluate(() => window.voxcast.framesShown)) - before;
  const reduced = (await page.evaluate(n => window.voxcast.frameLog.slice(n), logBefore)).filter(f => !f.full);
  await page.mouse.up();
  if (shift) await page.keyboard.up('Shift');
  const median = xs => (xs.length ? [...xs].sort((a, b) => a - b)[xs.length >> 1] : null);
  return {
    seconds, framesDuringDrag: shown, fps: shown / seconds, reducedSize: reduced.length ? reduced[0].size : null,
    medianRenderMs: median(reduced.map(f => f.renderMs)), medianRoundTripMs: median(reduced.map(f => f.roundTripMs)),
    reducedLevels: [...new Set(reduced.map(f => f.level))], levelTexts: [...levelTexts],
  };
}

async function dragTfPoint(page) {
  // The opacity point with the largest alpha, dragged up by 60 px.
  const p = await page.evaluate(() => {
    const ops = window.voxcast.editor.tf.opacity;
    let best = 0;
    ops.forEach((q, i) => { if (q[1] >= ops[best][1]) best = i; });
    return window.voxcast.editor.pointPixel(best);
  });
  const box = await page.locator('#tf-curve').boundingBox();
  const scale = box.width / 320;
  const [x, y] = [box.x + Math.min(p.x, 316) * scale, box.y + p.y * scale];
  await page.mouse.move(x, y);
  await page.mouse.down();
  for (let i = 1; i <= 6; i++) await page.mouse.move(x, y - 10 * i);
  await page.mouse.up();
  return page.evaluate(() => window.voxcast.editor.tf.opacity);
}

async function main() {
  const browser = await chromium.launch({
    executablePath,
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--disable-dev-shm-usage'],
  });
  try {
    const page = await browser.newPage({ viewport: { width: 960, height: 780 }, acceptDownloads: true });
    page.on('pageerror', e => console.log('page error:', e.message));
    // The URL carries the state: open a shaded, turned view from it.
    const opened = { shading: true, azimuth: 30, elevation: 20 };
    await page.goto(url + '#' + encodeURIComponent(JSON.stringify(opened)));
    await idle(page);
    const state = await page.evaluate(() => window.voxcast.state);
    check('the URL state is applied', state.shading === true && state.azimuth === 30, { azimuth: state.azimuth });
    check('first frame appears', (await snap(page, 'first')) > 4, await page.evaluate(() => window.voxcast.lastFrame));

    results.drag = await dragCamera(page);
    await idle(page);
    await snap(page, 'dragged');
    const dragged = await diff(page, 'first', 'dragged');
    check('a drag changes the view', dragged > 0.01, { changed: dragged, ...results.drag });
    check('reduced frames while dragging', results.drag.framesDuringDrag >= 2, results.drag);
    // Levels of detail: 256³, 128³, 64³; the drag's frames draw a coarse one, the release level 0.
    const coarseText = results.drag.levelTexts.find(t => /^level [1-9]\d* of 3 /.test(t));
    check('a drag shows a coarser level in the status text', coarseText !== undefined &&
      results.drag.reducedLevels.length > 0 && results.drag.reducedLevels.every(l => l > 0),
      { levelTexts: results.drag.levelTexts, reducedLevels: results.drag.reducedLevels });
    const released = await page.textContent('#level-info');
    check('the release shows level 0', released === 'level 0 of 3 (256×256×256)', { released });

    await page.selectOption('#format', 'png');
    await idle(page);
    await snap(page, 'png');
    results.tfAfterDrag = await dragTfPoint(page);
    await idle(page);
    await snap(page, 'tf');
    const tfChanged = await diff(page, 'png', 'tf');
    check('moving a TF control point changes the image', tfChanged > 0.01, { changed: tfChanged });

    results.pan = await dragCamera(page, { steps: 10, shift: true, dx: -4, dy: 3 });
    await idle(page);
    await snap(page, 'panned');
    const panned = await diff(page, 'tf', 'panned');
    const pan = await page.evaluate(() => window.voxcast.state.pan);
    check('shift-drag pans', panned > 0.01 && pan[0] > 0 && pan[1] > 0, { changed: panned, pan });

    // Precomputed normals: a frame is drawn, not the on-the-fly one; then back.
    await page.selectOption('#gradients', 'precomputed');
    await idle(page);
    await snap(page, 'precomputed');
    const normals = { changed: await diff(page, 'panned', 'precomputed'), frame: await page.evaluate(() => window.voxcast.lastFrame) };
    check('precomputed normals draw a different frame', normals.changed > 0.001, normals);
    await page.selectOption('#gradients', 'on-the-fly');
    await idle(page);
    await snap(page, 'panned');

    await download(page, '#tf-save', 1, ['saved-tf.json']);
    await download(page, '#scene-export', 2, ['voxcast-scene.json', 'voxcast-scene.tf.json']);
    results.canvas = await saveCanvas(page, 'canvas.rgba');
    results.state = await page.evaluate(() => ({ ...window.voxcast.state, frame: window.voxcast.lastFrame }));
    await page.screenshot({ path: join(out, 'viewer-dvr.png') });

    await page.selectOption('#mode', 'mip');
    await idle(page);
    await snap(page, 'mip');
    const mip = await diff(page, 'tf', 'mip');
    check('switching to MIP changes the image', mip > 0.01, { changed: mip });
    await page.screenshot({ path: join(out, 'viewer-mip.png') });
    results.dragMip = await dragCamera(page);
    await idle(page);
    console.log(`reduced frames while dragging: shaded dvr ${JSON.stringify(results.drag)}; mip ${JSON.stringify(results.dragMip)}`);
    await snap(page, 'mip');

    await page.selectOption('#mode', 'iso');
    await idle(page);
    await snap(page, 'iso');
    const iso = { changed: await diff(page, 'mip', 'iso'), surface: await coverage(page, 'iso') };
    check('switching to iso shows a surface', iso.changed > 0.01 && iso.surface > 0.02, iso);
    const range = await page.evaluate(() => window.voxcast.info.range);
    const isovalue = await setControl(page, '#opt-iso-value', range.min + 0.25 * (range.max - range.min));
    await idle(page);
    await snap(page, 'iso2');
    const moved = { changed: await diff(page, 'iso', 'iso2'), isovalue, surface: await coverage(page, 'iso2') };
    check('moving the isovalue slider changes the image', moved.changed > 0.005 && moved.surface > 0.02, moved);
    await page.screenshot({ path: join(out, 'viewer-iso.png') });

    await page.selectOption('#mode', 'slice');
    await idle(page);
    const sliceColours = await snap(page, 'slice');
    const slice = { colours: sliceColours, changed: await diff(page, 'iso2', 'slice'), covered: await coverage(page, 'slice') };
    check('a slice view renders', slice.colours > 4 && slice.changed > 0.01 && slice.covered > 0.02, slice);
    await page.selectOption('#opt-slice-normal', 'view');
    await setControl(page, '#opt-slice-position', 0.4);
    await idle(page);
    await snap(page, 'slice-view');
    const along = { changed: await diff(page, 'slice', 'slice-view'), covered: await coverage(page, 'slice-view') };
    check('a view-aligned slice renders', along.changed > 0.01 && along.covered > 0.02, along);
    await download(page, '#scene-export', 2, ['slice-scene.json', 'slice-scene.tf.json']);
    results.sliceCanvas = await saveCanvas(page, 'slice-canvas.rgba');
    await page.screenshot({ path: join(out, 'viewer-slice.png') });

    // The panel may be taller than the window, and selecting a control scrolls it into view:
    // back to the top, where the canvas is, before pointing at the canvas.
    await page.evaluate(() => window.scrollTo(0, 0));
    const box = await page.locator('#view').boundingBox();
    await page.mouse.move(box.x + 100, box.y + 100);
    await page.mouse.wheel(0, -400);
    await idle(page);
    const zoom = await page.evaluate(() => window.voxcast.state.zoom);
    await page.mouse.dblclick(box.x + 100, box.y + 100);
    await idle(page);
    const reset = await page.evaluate(() => ({ zoom: window.voxcast.state.zoom, azimuth: window.voxcast.state.azimuth }));
    check('wheel zooms and double-click resets to the opening orbit (azimuth 30)', zoom > 1 && reset.zoom === 1 && reset.azimuth === 30, { zoom, reset });
    results.pageHeight = await page.evaluate(() => document.body.scrollHeight);
    const hash = await page.evaluate(() => location.hash.length);
    check('the URL carries the state', hash > 20, { hashLength: hash });

    // The README's screenshot: a fresh page opened from a link, then the example TF loaded.
    const shot = await browser.newPage({ viewport: { width: 960, height: 780 } });
    shot.on('pageerror', e => console.log('page error:', e.message));
    await shot.goto(url + '#' + encodeURIComponent(JSON.stringify({ shading: true, azimuth: 30, elevation: 20 })));
    await idle(shot);
    await snap(shot, 'opened');
    const shown = await shot.evaluate(() => window.voxcast.framesShown);
    await shot.setInputFiles('#tf-load', readmeTf);
    await shot.waitForFunction(n => window.voxcast.framesShown > n && window.voxcast.idle, shown, { timeout: 120000 });
    await snap(shot, 'loaded');
    const loaded = await diff(shot, 'opened', 'loaded');
    check('loading a TF file changes the image', loaded > 0.01, { changed: loaded });
    await shot.screenshot({ path: join(out, 'viewer.png') });

    // A store opens at its coarsest level, and the page asks again until the finest level
    // under the memory limit is drawn; it says which levels are over the limit.
    if (storeUrl) {
      const z = await browser.newPage({ viewport: { width: 960, height: 780 } });
      z.on('pageerror', e => console.log('page error:', e.message));
      await z.goto(storeUrl + '#' + encodeURIComponent(JSON.stringify({ volume: 'ml.ome.zarr' })));
      await idle(z);
      const log = await z.evaluate(() => window.voxcast.frameLog.map(f => ({ full: f.full, level: f.level, loading: f.loading })));
      const shown = await z.textContent('#level-info');
      const facts = await z.textContent('#level-facts');
      check('a store shows its coarsest level at once, then the finest under the limit', log[0].level === 2 &&
        log[0].loading === 1 && log.at(-1).level === 1 && shown === 'level 1 of 3 (32×32×32)', { log, shown });
      check('the page says which levels are over the memory limit',
        facts.includes('level 0 (256 KiB) is over this server\'s memory limit of 98 KiB') &&
        facts.includes('the finest shown is level 1 (32×32×32)'), { facts });
      await z.screenshot({ path: join(out, 'viewer-store.png') });
    }
  } finally {
    writeFileSync(join(out, 'results.json'), JSON.stringify(results, null, 2));
    await browser.close();
  }
}

main().catch(e => { console.error(e.message); process.exit(1); });
