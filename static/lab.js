// The Lab tab: (a) the latest `shadelab lab` report served by the server at /lab/ — its charts,
// with the row under the pointer (image, diff heatmap, numbers); (b) the method sweep of the
// current scene, drawn here by the wasm renderer on this browser's GPU, timed here, and measured
// by the server against its f64 ground truth (POST /api/compare with "against": "reference").
// The charts are drawn on the server by the lab's tiny-skia code (POST /api/lab/chart).
//
// Also the helpers the compare-methods view (compare.js) shares: variants of a scene, timing a
// variant's frames, and comparing its frame with the ground truth.

import { bytesToBase64 } from '/share.js';

const $ = (id) => document.getElementById(id);

export const METHODS = ['flat', 'gouraud', 'phong'];
/** Segments of the sweep; rings are half. Applied to every sphere and torus of the scene. */
export const TESSELLATIONS = [16, 32, 64, 128];
/** Frames timed per configuration (after one warm-up frame); the median is reported. */
export const FRAMES = 5;
/** Longest wait for one server answer before the step fails (never hang). */
export const TIMEOUT_MS = 60_000;

export const fmt = (v, digits = 4) => (typeof v === 'number' ? (Number.isInteger(v) ? String(v) : v === Infinity ? '∞' : Number.isFinite(v) ? v.toPrecision(digits) : '—') : v == null ? '—' : String(v));
const median = (xs) => {
  const s = xs.filter(Number.isFinite).sort((a, b) => a - b);
  if (!s.length) return NaN;
  const m = s.length >> 1;
  return s.length % 2 ? s[m] : (s[m - 1] + s[m]) / 2;
};
const clone = (v) => JSON.parse(JSON.stringify(v));
const sleep = (ms, signal) => new Promise((resolve, reject) => {
  const t = setTimeout(resolve, ms);
  signal?.addEventListener('abort', () => { clearTimeout(t); reject(new DOMException('cancelled', 'AbortError')); }, { once: true });
});
const asImageSrc = (b64) => (b64 ? `data:image/png;base64,${b64}` : null);

/** The scene with every object drawn by `method` (per-object overrides removed). */
export function withMethod(scene, method) {
  const s = clone(scene);
  s.render.shading = method;
  for (const o of s.objects) o.shading = null;
  return s;
}

/** Whether the scene has a sphere or torus, the meshes the project tessellates by segments. */
export const tessellated = (scene) => scene.objects.some((o) => o.mesh.sphere || o.mesh.torus);

/** The scene with every sphere and torus at `segments` × `segments / 2`; other meshes keep theirs. */
export function withTessellation(scene, segments) {
  const s = clone(scene);
  for (const o of s.objects) {
    const m = o.mesh.sphere || o.mesh.torus;
    if (m) {
      m.segments = segments;
      m.rings = Math.max(3, segments / 2);
    }
  }
  return s;
}

/** Every material of the scene (named and inline), to edit in place. */
function materials(scene) {
  return [...Object.values(scene.materials || {}), ...scene.objects.map((o) => o.material).filter((m) => m && typeof m === 'object')];
}

/**
 * The per-term views (docs/playground.md): ambient alone = every light's diffuse and specular
 * 0; diffuse alone = ambient 0 and every k_s 0; specular alone = ambient 0 and every k_d 0.
 * In all three the mirror reflection (reflectivity) is 0 too, so each shows one term.
 */
export function withTerm(scene, term) {
  const s = clone(scene);
  for (const m of materials(s)) m.reflectivity = [0, 0, 0];
  if (term === 'ambient') {
    for (const l of s.lights) {
      l.diffuse = [0, 0, 0];
      l.specular = [0, 0, 0];
    }
  } else {
    s.ambient = [0, 0, 0];
    for (const m of materials(s)) {
      if (term === 'diffuse') m.ks = [0, 0, 0];
      else m.kd = [0, 0, 0];
    }
  }
  return s;
}

async function fetchJson(url, init = {}, signal) {
  const ctl = new AbortController();
  const timer = setTimeout(() => ctl.abort(new DOMException(`no answer from ${url} within ${TIMEOUT_MS / 1000} s`, 'TimeoutError')), TIMEOUT_MS);
  const onAbort = () => ctl.abort(new DOMException('cancelled', 'AbortError'));
  signal?.addEventListener('abort', onAbort, { once: true });
  try {
    const r = await fetch(url, { ...init, signal: ctl.signal });
    const body = await r.json().catch(() => ({}));
    if (!r.ok) throw new Error(body.error ? `${url}: ${body.error}${(body.details || []).map((d) => `; ${d.path}: ${d.message}`).join('')}` : `${url}: HTTP ${r.status}`);
    return body;
  } catch (e) {
    throw ctl.signal.aborted && ctl.signal.reason ? ctl.signal.reason : e;
  } finally {
    clearTimeout(timer);
    signal?.removeEventListener('abort', onAbort);
  }
}

/**
 * Draws `scene` in the page's renderer and measures it: `frames` timed frames (after one warm-up),
 * each drawn and synchronised by reading one pixel back (the bench page's rule), their median;
 * the GPU time from timestamps where the adapter has them (median); then one more frame read as
 * a PNG in the same task. The caller restores the page's own scene afterwards.
 */
export async function measure(ctx, scene, { frames = FRAMES, signal } = {}) {
  const pg = ctx.pg();
  const result = JSON.parse(pg.set_scene(JSON.stringify(scene)));
  if (!result.ok) throw new Error(result.errors.map((e) => `${e.path}: ${e.message}`).join('; '));
  const probe = ctx.probe();
  const sync = () => {
    probe.drawImage(ctx.canvas, 0, 0, 1, 1, 0, 0, 1, 1);
    return probe.getImageData(0, 0, 1, 1).data[0];
  };
  const times = [];
  const gpu = [];
  for (let i = 0; i <= frames; i++) {
    if (signal?.aborted) throw new DOMException('cancelled', 'AbortError');
    const t0 = performance.now();
    const cpu = pg.render();
    sync();
    const t = performance.now() - t0;
    if (i > 0 && Number.isFinite(cpu)) times.push(t);
    // Give the timestamp readback (asynchronous) a moment, and the page a chance to paint.
    await sleep(10, signal);
    if (i > 0 && pg.timestamps()) gpu.push(pg.gpu_ms());
  }
  pg.render();
  const blob = await ctx.png();
  return { frame_ms: median(times), gpu_ms: gpu.length ? median(gpu) : null, blob };
}

/** POST /api/compare against the f64 ground truth: metrics, diff heatmap, ground-truth image. */
export async function compareWithReference(scene, blob, signal) {
  const png = bytesToBase64(new Uint8Array(await blob.arrayBuffer()));
  return fetchJson('/api/compare', { method: 'POST', headers: { 'content-type': 'application/json' }, body: JSON.stringify({ scene, png, against: 'reference' }) }, signal);
}

/** POST /api/lab/chart: the lab's error-against-time chart of `rows`, drawn by tiny-skia. */
export async function serverChart(title, rows, signal) {
  return fetchJson('/api/lab/chart', {
    method: 'POST',
    headers: { 'content-type': 'application/json' },
    body: JSON.stringify({ title, rows: rows.map((r) => ({ method: r.method, frame_ms: r.frame_ms, flip_mean: r.flip_mean, label: r.label })) }),
  }, signal);
}

/** The marker of `sidecar` nearest the pointer on `img` (in the PNG's pixels), within 14 px. */
function markerAt(img, sidecar, event) {
  const r = img.getBoundingClientRect();
  if (!r.width || !sidecar?.markers?.length) return null;
  const sx = (sidecar.width || img.naturalWidth) / r.width;
  const sy = (sidecar.height || img.naturalHeight) / r.height;
  const x = (event.clientX - r.left) * sx;
  const y = (event.clientY - r.top) * sy;
  let best = null;
  let bestD = 14 * Math.max(sx, 1);
  for (const m of sidecar.markers) {
    const d = Math.hypot(m.x - x, m.y - y);
    if (d <= bestD) {
      best = m;
      bestD = d;
    }
  }
  return best;
}

/** Hover or tap on a chart picks a marker; `show(marker)` displays its row. */
function hitTest(img, sidecar, show) {
  let current = null;
  const pick = (e) => {
    const m = markerAt(img, sidecar, e);
    if (m && m !== current) {
      current = m;
      show(m);
    }
  };
  img.addEventListener('pointermove', pick);
  img.addEventListener('pointerdown', pick);
}

const ROW_NUMBERS = [
  ['method', 'method'],
  ['tessellation', 'tessellation (segments × rings)'],
  ['frame_ms', 'frame time (ms)'],
  ['gpu_ms', 'GPU time (ms, timestamps)'],
  ['flip_mean', 'FLIP mean'],
  ['psnr_db', 'PSNR (dB)'],
  ['max_abs', 'largest channel difference (8-bit)'],
  ['pct_over_1', 'pixels off by more than 1 (%)'],
];

function numbersTable(table, values) {
  table.replaceChildren(...ROW_NUMBERS.map(([k, label]) => {
    const tr = document.createElement('tr');
    const th = document.createElement('td');
    th.textContent = label;
    const td = document.createElement('td');
    td.dataset.field = k;
    td.textContent = fmt(values[k]);
    tr.append(th, td);
    return tr;
  }));
}

const tessellationOf = (row) => (row.segments == null ? 'the scene’s own' : `${row.segments} × ${row.rings}`);

// ---------------------------------------------------------------- (a) the served report
async function showReport() {
  const status = $('lab-status');
  const charts = $('lab-charts');
  let index;
  try {
    index = await fetchJson('/api/lab');
    chartRoute = index.chart === true;
  } catch (e) {
    status.textContent = `Could not ask the server for a lab report: ${e.message}`;
    document.body.dataset.lab = 'error';
    return;
  }
  if (!index.served) {
    status.replaceChildren('No lab report is served. Make one with ', code('shadelab lab --suite quick'), ', then serve it with ', code('shadelab serve --lab lab-out'), '.');
    status.dataset.state = 'none';
    document.body.dataset.lab = 'none';
    return;
  }
  let results = null;
  try {
    if (index.results) results = await fetchJson(index.results);
  } catch (e) {
    status.textContent = `The served lab directory has no readable results.json (${e.message}).`;
  }
  const rows = results?.rows || [];
  if (results) {
    status.replaceChildren(`Suite “${results.suite}”, ${rows.length} configurations${results.complete ? '' : ' (interrupted: partial)'}, on ${results.adapter}. Hover or tap a marker for its frame, diff heatmap and numbers. `);
    const a = document.createElement('a');
    a.href = index.report;
    a.target = '_blank';
    a.textContent = 'full report';
    status.append(a);
  }
  status.dataset.state = 'served';
  // Overall first, then the per-scene charts, the feature costs last.
  const order = (n) => (/overall|all/.test(n) ? 0 : /feature/.test(n) ? 2 : 1);
  const list = [...index.charts].sort((a, b) => order(a.name) - order(b.name) || a.name.localeCompare(b.name));
  const figures = [];
  for (const c of list) {
    const fig = document.createElement('figure');
    fig.className = 'lab-chart';
    fig.dataset.chart = c.name;
    const img = document.createElement('img');
    img.src = c.png;
    img.alt = `chart ${c.name}`;
    const cap = document.createElement('figcaption');
    cap.textContent = c.name;
    fig.append(img, cap);
    figures.push(fig);
    if (c.sidecar) {
      fetchJson(c.sidecar).then((sidecar) => {
        fig.dataset.markers = sidecar.markers?.length ?? 0;
        // A configuration's marker (a shading method) indexes results.rows; the feature-cost
        // chart's markers (specialised / general) index results.features.
        hitTest(img, sidecar, (m) => (METHODS.includes(m.method) ? showLabRow(rows[m.row], m, c.name) : showFeature(results?.features?.[m.row], m, c.name)));
      }).catch((e) => { cap.textContent = `${c.name} (no markers: ${e.message})`; });
    }
  }
  charts.replaceChildren(...figures);
  document.body.dataset.lab = 'served';
}

const code = (text) => Object.assign(document.createElement('code'), { textContent: text });

function showFeature(feature, marker, chart) {
  const box = $('lab-point');
  if (!feature) return;
  box.hidden = false;
  box.dataset.row = marker.row;
  box.dataset.chart = chart;
  $('lab-point-title').textContent = marker.label;
  for (const id of ['lab-point-image', 'lab-point-diff']) $(id).removeAttribute('src');
  const table = $('lab-point-numbers');
  table.replaceChildren(...[['feature', feature.feature], ['count', feature.count], ['specialised_ms', feature.specialised_ms], ['general_ms', feature.general_ms]].map(([k, v]) => {
    const tr = document.createElement('tr');
    const th = document.createElement('td');
    th.textContent = k.replace('_ms', ' pipeline (ms)');
    const td = document.createElement('td');
    td.dataset.field = k;
    td.textContent = fmt(v);
    tr.append(th, td);
    return tr;
  }));
}

function showLabRow(row, marker, chart) {
  const box = $('lab-point');
  if (!row) return;
  box.hidden = false;
  box.dataset.row = marker.row;
  box.dataset.chart = chart;
  $('lab-point-title').textContent = `${row.scene} · ${marker.label || row.method}`;
  $('lab-point-image').src = `/lab/${row.image}`;
  $('lab-point-diff').src = `/lab/${row.diff}`;
  numbersTable($('lab-point-numbers'), { ...row, tessellation: tessellationOf(row) });
}

// ---------------------------------------------------------------- (b) the sweep in this browser
let sweep = null; // { ctl: AbortController }
let chartRoute = false; // whether the server draws charts (POST /api/lab/chart), from /api/lab

async function runSweep(ctx) {
  if (sweep) return;
  const base = ctx.scene();
  if (!base) return;
  const ctl = new AbortController();
  sweep = { ctl };
  const status = $('sweep-status');
  const progress = $('sweep-progress');
  const table = $('sweep-table');
  const run = $('sweep-run');
  const cancel = $('sweep-cancel');
  run.disabled = true;
  cancel.disabled = false;
  $('sweep-chart-box').hidden = true;
  $('sweep-point').hidden = true;
  document.body.dataset.sweep = 'running';
  const segments = tessellated(base) ? TESSELLATIONS : [null];
  const configs = METHODS.flatMap((method) => segments.map((s) => ({ method, segments: s })));
  const rows = [];
  progress.max = configs.length;
  progress.value = 0;
  header(table);
  ctx.pause(true);
  try {
    for (const [i, c] of configs.entries()) {
      status.textContent = `${i + 1} of ${configs.length}: ${c.method}${c.segments ? ` at ${c.segments} × ${c.segments / 2}` : ''}`;
      status.dataset.done = i;
      let scene = withMethod(base, c.method);
      if (c.segments) scene = withTessellation(scene, c.segments);
      const m = await measure(ctx, scene, { signal: ctl.signal });
      const cmp = await compareWithReference(scene, m.blob, ctl.signal);
      const row = {
        method: c.method,
        segments: c.segments,
        rings: c.segments ? c.segments / 2 : null,
        label: c.segments ? `${c.method} ${c.segments}` : c.method,
        frame_ms: m.frame_ms,
        gpu_ms: m.gpu_ms,
        ...cmp.metrics,
        image: URL.createObjectURL(m.blob),
        diff: asImageSrc(cmp.diff_png),
      };
      row.tessellation = tessellationOf(row);
      rows.push(row);
      appendRow(table, row, rows.length - 1);
      progress.value = i + 1;
    }
    status.textContent = `done: ${rows.length} configurations on ${ctx.backend()} (${ctx.timing()}).`;
    status.dataset.done = rows.length;
    document.body.dataset.sweep = 'done';
  } catch (e) {
    const cancelled = e?.name === 'AbortError';
    status.textContent = cancelled ? `cancelled after ${rows.length} of ${configs.length}.` : `The sweep stopped: ${e.message ?? e}`;
    document.body.dataset.sweep = cancelled ? 'cancelled' : 'error';
  } finally {
    ctx.pause(false);
    ctx.restore();
    run.disabled = false;
    cancel.disabled = true;
    sweep = null;
  }
  window.shadelabSweep = rows.map(({ image, diff, ...r }) => r);
  if (rows.length && document.body.dataset.sweep === 'done') await sweepChart(rows);
}

function header(table) {
  const tr = document.createElement('tr');
  for (const h of ['method', 'segments × rings', 'frame ms', 'GPU ms', 'FLIP', 'PSNR dB', 'max', '% > 1']) {
    const th = document.createElement('th');
    th.textContent = h;
    tr.append(th);
  }
  table.replaceChildren(tr);
}

function appendRow(table, row, i) {
  const tr = document.createElement('tr');
  tr.dataset.row = i;
  tr.dataset.method = row.method;
  tr.dataset.segments = row.segments ?? '';
  for (const [k, v] of [['method', row.method], ['tessellation', row.tessellation], ['frame_ms', row.frame_ms], ['gpu_ms', row.gpu_ms], ['flip_mean', row.flip_mean], ['psnr_db', row.psnr_db], ['max_abs', row.max_abs], ['pct_over_1', row.pct_over_1]]) {
    const td = document.createElement('td');
    td.dataset.field = k;
    td.textContent = fmt(v, 3);
    tr.append(td);
  }
  tr.addEventListener('click', () => showSweepRow(row, i));
  table.append(tr);
}

function showSweepRow(row, i) {
  const box = $('sweep-point');
  box.hidden = false;
  box.dataset.row = i;
  $('sweep-point-image').src = row.image;
  $('sweep-point-diff').src = row.diff;
  numbersTable($('sweep-point-numbers'), row);
}

async function sweepChart(rows) {
  const box = $('sweep-chart-box');
  const note = $('sweep-chart-note');
  if (!chartRoute) {
    note.textContent = 'This server draws no charts (no /api/lab/chart); the table has every number.';
    return;
  }
  try {
    const chart = await serverChart('this scene on this browser: error against time', rows);
    const img = $('sweep-chart');
    img.src = asImageSrc(chart.png);
    box.hidden = false;
    box.dataset.markers = chart.markers.length;
    note.textContent = '';
    hitTest(img, chart, (m) => showSweepRow(rows[m.row], m.row));
  } catch (e) {
    // A server without the chart route still gives the table.
    note.textContent = `No chart (${e.message}); the table has every number.`;
  }
}

export function setupLab(ctx) {
  showReport();
  $('sweep-run').addEventListener('click', () => runSweep(ctx));
  $('sweep-cancel').addEventListener('click', () => sweep?.ctl.abort());
  return {
    runSweep: () => runSweep(ctx),
    cancelSweep: () => sweep?.ctl.abort(),
    sweepRows: () => window.shadelabSweep || [],
  };
}
