// The Lab tab: (a) the latest `shadelab lab` report served by the server at /lab/ — its charts,
// with the row under the pointer (image, diff heatmap, numbers); (b) the method sweep of the
// current scene, drawn here by the wasm renderer on this browser's GPU, timed here, and measured
// by the server against its f64 ground truth (POST /api/compare with "against": "reference").
// The charts are drawn on the server by the lab's tiny-skia code (POST /api/lab/chart).
//
// Also the helpers the compare-methods view (compare.js) shares: variants of a scene, timing
// variants interleaved (the project's one timing module, shadelab::timing, through the wasm
// `TimingSchedule`), and comparing a frame with the ground truth.

import { bytesToBase64 } from '/share.js';
import { wasm } from '/renderer.js';
import { fmt } from '/format.js';

const $ = (id) => document.getElementById(id);

export const METHODS = ['flat', 'gouraud', 'phong'];
/** Segments of the sweep; rings are half. Applied to every sphere and torus of the scene, and
 * as subdivisions n = rings to every plane (as many rows as the spheres' rings). */
export const TESSELLATIONS = [16, 32, 64, 128];
/** Frames `measure` times (after one warm-up frame); the median is reported. */
export const FRAMES = 5;
/** Longest wait for one server answer before the step fails (never hang). */
export const TIMEOUT_MS = 60_000;

export { fmt };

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

/** The rings of `segments` (half, at least 3): a sphere's, a torus's, and a plane's subdivisions. */
export const ringsOf = (segments) => Math.max(3, segments / 2);

/**
 * The scene with every sphere and torus at `segments` × rings (`ringsOf`) and — unless `planes`
 * is false — every plane at n = rings subdivisions (a plane of n × n quads against a sphere of
 * 2n × n: as many rows as the sphere's rings), so a floor is swept with the objects on it.
 * Cubes, glTF and inline triangles keep their own.
 */
export function withTessellation(scene, segments, { planes = true } = {}) {
  const s = clone(scene);
  for (const o of s.objects) {
    const m = o.mesh.sphere || o.mesh.torus;
    if (m) {
      m.segments = segments;
      m.rings = ringsOf(segments);
    } else if (o.mesh.plane && planes) {
      o.mesh.plane.subdivisions = ringsOf(segments);
    }
  }
  return s;
}

/** Every material of the scene (named and inline), to edit in place. */
function materials(scene) {
  return [...Object.values(scene.materials || {}), ...scene.objects.map((o) => o.material).filter((m) => m && typeof m === 'object')];
}

/**
 * The per-term views (docs/playground.md): each term alone, the others turned off where they
 * are lit (the renderer's `Terms`, which the frame's live toggles use too: ambient off = L_a 0,
 * diffuse off = every light's L_d 0, specular off = every light's L_s 0). The mirror
 * reflection (reflectivity) is 0 too, so each shows one term.
 */
export function withTerm(scene, term) {
  const s = JSON.parse(wasm.with_terms(JSON.stringify(scene), term === 'ambient', term === 'diffuse', term === 'specular'));
  for (const m of materials(s)) m.reflectivity = [0, 0, 0];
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

/** Yields to the event loop (a message, not a timer: no 4 ms clamp), so that the page paints,
 * the cancel button is heard and the GPU timestamps' readback is delivered. */
const tick = () => new Promise((resolve) => {
  const c = new MessageChannel();
  c.port1.onmessage = () => resolve();
  c.port2.postMessage(0);
});
const aborted = () => new DOMException('cancelled', 'AbortError');

/**
 * Times `scenes` interleaved, by the project's one timing module (shadelab::timing's Schedule,
 * the wasm `TimingSchedule`, with the lab's plan: 2 warm-up rounds, then shuffled rounds until
 * every median's 95 % interval is within ±5 %, or 60 rounds, or 20 s of kept frames). Every
 * scene is prepared once (`Playground.timed_add`: meshes, pipelines, bind groups), so a timed
 * frame only draws (`timed_render`) — drawn and synchronised by reading one pixel back, as
 * `measure` does; the time of each frame goes to the schedule, which says what to draw next.
 *
 * Returns `{ results, orders, drawn, seed, rounds, aa }`: per scene `{ frame_ms (the median),
 * frame_ms_lo, frame_ms_hi (its 95 % interval), rounds, converged, gpu_ms (median of the GPU
 * timestamps attributable to its kept frames, or null), blob (one more frame read as PNG) }`;
 * every round's order (warm-up included) and the scenes in the order their times were recorded
 * (`drawn`); and, with `aa: { a, b, name }` (two entries of one
 * scene), the A/A control `{ configuration, a, b, ratio, agree }` (`agree`: the intervals
 * overlap). `onProgress({ round, max, warmup, kept })` is called as each round begins. The
 * caller restores the page's own scene afterwards.
 */
export async function measureInterleaved(ctx, scenes, { signal, onProgress, aa, seed = (Math.random() * 2 ** 32) >>> 0 } = {}) {
  const pg = ctx.pg();
  pg.timed_clear();
  let schedule = null;
  try {
    for (const [i, scene] of scenes.entries()) {
      if (signal?.aborted) throw aborted();
      const r = JSON.parse(pg.timed_add(JSON.stringify(scene)));
      if (!r.ok) throw new Error(`configuration ${i + 1}: ${r.errors.map((e) => `${e.path}: ${e.message}`).join('; ')}`);
      if (r.index !== i) throw new Error(`configuration ${i + 1} was prepared as ${r.index}`);
    }
    schedule = wasm.TimingSchedule.lab(scenes.length, seed);
    const probe = ctx.probe();
    const sync = () => {
      probe.drawImage(ctx.canvas, 0, 0, 1, 1, 0, 0, 1, 1);
      return probe.getImageData(0, 0, 1, 1).data[0];
    };
    const timestamps = pg.timestamps();
    const gpu = scenes.map(() => []);
    // Frame number → the scene it drew, for the frames whose GPU time may still arrive.
    const drawnIn = new Map();
    let gpuFrame = pg.gpu_frame();
    let round = 0;
    let skipped = 0;
    const drawn = [];
    for (let i = schedule.next(); i >= 0; i = schedule.next()) {
      if (signal?.aborted) throw aborted();
      if (schedule.round() !== round) {
        round = schedule.round();
        onProgress?.({ round, max: schedule.max_round(), warmup: schedule.warming_up(), kept: schedule.kept_rounds() });
      }
      const t0 = performance.now();
      const cpu = pg.timed_render(i);
      sync();
      const ms = performance.now() - t0;
      if (!Number.isFinite(cpu)) {
        // Skipped (the surface was busy): the same configuration again, after a moment.
        if (++skipped > 100) throw new Error('the canvas refused 100 frames in a row');
        await sleep(5, signal);
        continue;
      }
      skipped = 0;
      const kept = !schedule.warming_up();
      schedule.record(ms);
      drawn.push(i);
      if (timestamps) drawnIn.set(pg.frames_drawn(), kept ? i : -1);
      await tick();
      if (timestamps && pg.gpu_frame() !== gpuFrame) {
        gpuFrame = pg.gpu_frame();
        const s = drawnIn.get(gpuFrame);
        if (s >= 0 && Number.isFinite(pg.gpu_ms())) gpu[s].push(pg.gpu_ms());
        for (const f of drawnIn.keys()) {
          if (f > gpuFrame) break;
          drawnIn.delete(f);
        }
      }
    }
    // One more frame of each, read as PNG in the same task it is drawn in.
    const blobs = [];
    for (let i = 0; i < scenes.length; i++) {
      if (signal?.aborted) throw aborted();
      let tries = 0;
      while (!Number.isFinite(pg.timed_render(i))) {
        if (++tries > 100) throw new Error('the canvas refused 100 frames in a row');
        await sleep(5, signal);
      }
      blobs.push(await ctx.png());
    }
    const estimates = JSON.parse(schedule.estimates());
    return {
      results: estimates.map((e, i) => ({
        frame_ms: e.median,
        frame_ms_lo: e.lo,
        frame_ms_hi: e.hi,
        rounds: e.rounds,
        converged: e.converged,
        gpu_ms: gpu[i].length ? median(gpu[i]) : null,
        blob: blobs[i],
      })),
      orders: JSON.parse(schedule.orders()),
      drawn,
      seed,
      rounds: schedule.kept_rounds(),
      aa: aa ? JSON.parse(schedule.aa(aa.a, aa.b, aa.name ?? '')) : null,
    };
  } finally {
    schedule?.free();
    pg.timed_clear();
  }
}

/** `median [lo, hi] ms` of a timed result (its median alone when it has no interval). */
export function interval(r, digits = 3) {
  if (!Number.isFinite(r?.frame_ms)) return '—';
  if (!Number.isFinite(r.frame_ms_lo) || !Number.isFinite(r.frame_ms_hi)) return `${fmt(r.frame_ms, digits)} ms`;
  return `${fmt(r.frame_ms, digits)} [${fmt(r.frame_ms_lo, digits)}, ${fmt(r.frame_ms_hi, digits)}] ms`;
}

/** The A/A control in words: agree (the two intervals overlap) or too noisy to rank. */
export function aaText(aa) {
  if (!aa) return '';
  const a = { frame_ms: aa.a.median, frame_ms_lo: aa.a.lo, frame_ms_hi: aa.a.hi };
  const b = { frame_ms: aa.b.median, frame_ms_lo: aa.b.lo, frame_ms_hi: aa.b.hi };
  const both = `A/A control — ${aa.configuration} entered twice in the same run: ${interval(a)} and ${interval(b)}`;
  return aa.agree
    ? `${both}; the intervals overlap, so the run can rank what differs beyond its intervals.`
    : `${both}; the intervals do not overlap: too noisy to rank (run it again on a quieter machine).`;
}

/** POST /api/compare against the f64 ground truth: metrics, diff heatmap, ground-truth image. */
export async function compareWithReference(scene, blob, signal) {
  const png = bytesToBase64(new Uint8Array(await blob.arrayBuffer()));
  return fetchJson('/api/compare', { method: 'POST', headers: { 'content-type': 'application/json' }, body: JSON.stringify({ scene, png, against: 'reference' }) }, signal);
}

/**
 * POST /api/lab/chart: the lab's error-against-time chart of `rows`, drawn by tiny-skia, with each
 * row's 95 % interval (`frame_ms_lo`, `frame_ms_hi`: error bars) and the error `budget` line. A
 * server that does not know the interval fields yet (it refuses unknown fields) is asked again
 * without them. Answers the chart with `intervals`: whether the server took them; `request`: what
 * it took; `asked`: the first request (with the intervals).
 */
export async function serverChart(title, rows, { budget, width, scale, signal } = {}) {
  const row = (r, withIntervals) => ({
    method: r.method,
    frame_ms: r.frame_ms,
    ...(withIntervals && Number.isFinite(r.frame_ms_lo) && Number.isFinite(r.frame_ms_hi) ? { frame_ms_lo: r.frame_ms_lo, frame_ms_hi: r.frame_ms_hi } : {}),
    flip_mean: r.flip_mean,
    label: r.label,
  });
  let asked = null;
  const ask = (withIntervals) => {
    const request = {
      title,
      rows: rows.map((r) => row(r, withIntervals)),
      ...(Number.isFinite(budget) && budget > 0 ? { budget } : {}),
      ...(Number.isFinite(width) ? { width: Math.round(width) } : {}),
      ...(Number.isFinite(scale) && scale > 0 ? { scale } : {}),
    };
    asked ??= request;
    return fetchJson('/api/lab/chart', { method: 'POST', headers: { 'content-type': 'application/json' }, body: JSON.stringify(request) }, signal)
      .then((chart) => ({ ...chart, request, asked, intervals: withIntervals }));
  };
  try {
    return await ask(true);
  } catch (e) {
    if (!/unknown field `frame_ms_(lo|hi)`/.test(e.message ?? '')) throw e;
    return ask(false);
  }
}

/** The marker of `sidecar` nearest the pointer on `img` (in the PNG's pixels), within 14 px. */
function markerAt(img, sidecar, event) {
  // The image's content box (inside its border), where its pixels are shown.
  const b = img.getBoundingClientRect();
  const r = { left: b.left + img.clientLeft, top: b.top + img.clientTop, width: img.clientWidth, height: img.clientHeight };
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

/** The chart's tooltip (one for the page): the row under the pointer, shown beside the
 * pointer, in the window (issue 24, item 7: the detail under the chart was below the fold). */
function chartTip() {
  let tip = $('chart-tip');
  if (!tip) {
    tip = document.createElement('div');
    tip.id = 'chart-tip';
    tip.setAttribute('role', 'tooltip');
    tip.hidden = true;
    document.body.append(tip);
  }
  return tip;
}

/** Puts `tip` 14 px right of and below the pointer, or left of / above it where the window
 * ends there, and always inside the window. */
function placeTip(tip, e) {
  const gap = 14;
  const w = tip.offsetWidth;
  const h = tip.offsetHeight;
  const vw = document.documentElement.clientWidth;
  const vh = document.documentElement.clientHeight;
  let x = e.clientX + gap;
  let y = e.clientY + gap;
  if (x + w > vw - 4) x = e.clientX - gap - w;
  if (y + h > vh - 4) y = e.clientY - gap - h;
  tip.style.left = `${Math.max(4, Math.min(x, vw - w - 4))}px`;
  tip.style.top = `${Math.max(4, Math.min(y, vh - h - 4))}px`;
}

/**
 * Hover or tap on a chart picks a marker: `show(marker)` displays its row in the detail box,
 * and `tip(marker)` gives the tooltip's content ({ title, numbers: [[name, value]], image?,
 * diff? }), shown at the pointer. Off every marker (more than 14 px from any) the tooltip
 * hides; leaving the chart with a mouse hides it too.
 */
function hitTest(img, sidecar, show, tip) {
  let current = null;
  const box = chartTip();
  const pick = (e) => {
    const m = markerAt(img, sidecar, e);
    if (!m) {
      if (box.dataset.chart === img.id || box.dataset.chart === img.alt) box.hidden = true;
      return;
    }
    if (m !== current) {
      current = m;
      show(m);
    }
    const content = tip?.(m);
    if (content) {
      fillTip(box, content);
      box.dataset.row = m.row;
      box.dataset.label = m.label ?? '';
      box.dataset.chart = img.id || img.alt;
      box.hidden = false;
      placeTip(box, e);
    }
  };
  img.addEventListener('pointermove', pick);
  img.addEventListener('pointerdown', pick);
  img.addEventListener('pointerleave', (e) => {
    if (e.pointerType === 'mouse') box.hidden = true;
    current = null;
  });
}

function fillTip(box, { title, numbers, image, diff }) {
  const head = Object.assign(document.createElement('div'), { className: 'tip-title', textContent: title });
  const pics = document.createElement('div');
  pics.className = 'tip-images';
  for (const [src, alt] of [[image, 'frame'], [diff, 'diff heatmap']]) {
    if (!src) continue;
    const i = document.createElement('img');
    i.src = src;
    i.alt = alt;
    pics.append(i);
  }
  const table = document.createElement('table');
  table.className = 'numbers';
  table.replaceChildren(...numbers.map(([k, v]) => {
    const tr = document.createElement('tr');
    tr.append(Object.assign(document.createElement('td'), { textContent: k }), Object.assign(document.createElement('td'), { textContent: v }));
    return tr;
  }));
  box.replaceChildren(head, ...(pics.childElementCount ? [pics] : []), table);
}

/** The tooltip of a sweep or lab row: its name, frame and heatmap, and the numbers that rank it. */
const rowTip = (row, title, images = {}) => (row ? {
  title,
  ...images,
  numbers: [
    ['frame time', interval(row)],
    ['FLIP mean', fmt(row.flip_mean)],
    ['PSNR', `${fmt(row.psnr_db)} dB`],
    ['tessellation', row.tessellation ?? tessellationOf(row)],
  ],
} : null);

const ROW_NUMBERS = [
  ['method', 'method'],
  ['tessellation', 'tessellation (segments × rings)'],
  ['frame_ms', 'frame time (ms, median)'],
  ['frame_ms_ci', 'its 95 % interval (ms)'],
  ['rounds', 'timed rounds'],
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
    td.textContent = k === 'frame_ms_ci' ? ciOf(values) : fmt(values[k]);
    tr.append(th, td);
    return tr;
  }));
}

const ciOf = (r) => (Number.isFinite(r.frame_ms_lo) && Number.isFinite(r.frame_ms_hi) ? `[${fmt(r.frame_ms_lo)}, ${fmt(r.frame_ms_hi)}]` : '—');

const tessellationOf = (row) => (row.segments == null ? 'the scene’s own' : `${row.segments} × ${row.rings}${row.plane_subdivisions != null ? `, planes ${row.plane_subdivisions}` : ''}`);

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
        const isRow = (m) => METHODS.includes(m.method);
        hitTest(img, sidecar, (m) => (isRow(m) ? showLabRow(rows[m.row], m, c.name) : showFeature(results?.features?.[m.row], m, c.name)), (m) => {
          if (!isRow(m)) return { title: m.label, numbers: [] };
          const row = rows[m.row];
          return rowTip(row, `${row?.scene} · ${m.label || row?.method}`, row ? { image: `/lab/${row.image}`, diff: `/lab/${row.diff}` } : {});
        });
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
let lastChart = null; // the last sweep chart's request and whether the server took the intervals
let lastSweep = null; // { rows, budget }: the last finished sweep, to draw its chart again on a resize

/** The sweep's configurations of `base`: every method × tessellation (the methods alone for a
 * scene with no sphere or torus), each applied to every object. `planes`: planes follow the
 * tessellation (n = rings); false holds them at their own subdivisions (the negative control). */
export function sweepConfigs(base, { planes = true } = {}) {
  const segments = tessellated(base) ? TESSELLATIONS : [null];
  const hasPlane = base.objects.some((o) => o.mesh.plane);
  return METHODS.flatMap((method) => segments.map((s) => {
    let scene = withMethod(base, method);
    if (s) scene = withTessellation(scene, s, { planes });
    const plane = scene.objects.find((o) => o.mesh.plane)?.mesh.plane;
    return {
      method,
      segments: s,
      rings: s ? ringsOf(s) : null,
      plane_subdivisions: hasPlane && s ? plane.subdivisions : null,
      label: s ? `${method} ${s}` : method,
      scene,
    };
  }));
}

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
  const aaBox = $('sweep-aa');
  run.disabled = true;
  cancel.disabled = false;
  $('sweep-chart-box').hidden = true;
  $('sweep-point').hidden = true;
  chartTip().hidden = true;
  lastSweep = null;
  aaBox.textContent = '';
  delete aaBox.dataset.agree;
  document.body.dataset.sweep = 'running';
  const planes = $('sweep-planes')?.checked !== false;
  const configs = sweepConfigs(base, { planes });
  // The A/A control: one configuration entered twice (the middle Phong one).
  const phong = configs.filter((c) => c.method === 'phong');
  const twin = configs.indexOf(phong[Math.min(2, phong.length - 1)]);
  const rows = [];
  let timing = null;
  progress.max = configs.length;
  progress.value = 0;
  header(table);
  ctx.pause(true);
  try {
    status.textContent = `preparing ${configs.length} configurations and the A/A copy…`;
    timing = await measureInterleaved(ctx, [...configs.map((c) => c.scene), configs[twin].scene], {
      signal: ctl.signal,
      aa: { a: twin, b: configs.length, name: configs[twin].label },
      onProgress: ({ round, max, warmup }) => {
        status.textContent = `timing ${configs.length + 1} configurations interleaved (one twice, the A/A control): round ${round} of at most ${max}${warmup ? ' (warm-up)' : ''}`;
        progress.max = max;
        progress.value = round;
      },
    });
    aaBox.textContent = aaText(timing.aa);
    aaBox.dataset.agree = timing.aa.agree;
    progress.max = configs.length;
    for (const [i, c] of configs.entries()) {
      status.textContent = `${i + 1} of ${configs.length}: ${c.method}${c.segments ? ` at ${c.segments} × ${c.rings}` : ''} against the ground truth`;
      status.dataset.done = i;
      const m = timing.results[i];
      const cmp = await compareWithReference(c.scene, m.blob, ctl.signal);
      const { scene, ...config } = c;
      const row = {
        ...config,
        frame_ms: m.frame_ms,
        frame_ms_lo: m.frame_ms_lo,
        frame_ms_hi: m.frame_ms_hi,
        rounds: m.rounds,
        converged: m.converged,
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
    status.textContent = `done: ${rows.length} configurations timed interleaved over ${timing.rounds} rounds on ${ctx.backend()} (${ctx.timing()}).${timing.aa.agree ? '' : ' Too noisy to rank: the A/A control disagrees.'}`;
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
  window.shadelabSweepTiming = timing && { orders: timing.orders, drawn: timing.drawn, seed: timing.seed, rounds: timing.rounds, aa: timing.aa, configurations: configs.length + 1, planes };
  if (rows.length && document.body.dataset.sweep === 'done') {
    const budget = base.render?.error_budget ?? wasm.default_error_budget();
    await sweepChart(rows, budget);
  }
}

function header(table) {
  const tr = document.createElement('tr');
  for (const h of ['method', 'segments × rings', 'frame ms [95 %]', 'GPU ms', 'FLIP', 'PSNR dB', 'max', '% > 1']) {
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
  tr.dataset.frameMs = row.frame_ms;
  tr.dataset.frameMsLo = row.frame_ms_lo;
  tr.dataset.frameMsHi = row.frame_ms_hi;
  for (const [k, v] of [['method', row.method], ['tessellation', row.tessellation], ['frame_ms', row.frame_ms], ['gpu_ms', row.gpu_ms], ['flip_mean', row.flip_mean], ['psnr_db', row.psnr_db], ['max_abs', row.max_abs], ['pct_over_1', row.pct_over_1]]) {
    const td = document.createElement('td');
    td.dataset.field = k;
    td.textContent = k === 'frame_ms' ? interval(row).replace(/ ms$/, '') : fmt(v, 3);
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

/** The CSS width the sweep chart has to be shown at: its box's (the Lab column's) content width,
 * less the image's border. */
function chartWidth(box) {
  const hidden = box.hidden;
  box.hidden = false;
  const w = box.clientWidth - 2;
  box.hidden = hidden;
  return w;
}

let chartTicket = 0;
async function sweepChart(rows, budget) {
  const box = $('sweep-chart-box');
  const note = $('sweep-chart-note');
  if (!chartRoute) {
    note.textContent = 'This server draws no charts (no /api/lab/chart); the table has every number.';
    return;
  }
  lastSweep = { rows, budget };
  const mine = ++chartTicket;
  try {
    // Drawn at the width it is shown and at the screen's pixels (issue 24, item 7: an 860 px
    // chart shrunk to 594 px had tiny text).
    const width = chartWidth(box);
    const scale = window.devicePixelRatio || 1;
    const chart = await serverChart('this scene on this browser: error against time', rows, { budget, width, scale });
    if (mine !== chartTicket) return;
    lastChart = { request: chart.request, asked: chart.asked, intervals: chart.intervals, width: chart.width, height: chart.height, scale: chart.scale, markers: chart.markers, labels: chart.labels };
    // A new image each time, so that the previous chart's hit test goes with it.
    const old = $('sweep-chart');
    const img = old.cloneNode(false);
    await new Promise((resolve) => {
      img.onload = resolve;
      img.onerror = resolve;
      img.src = asImageSrc(chart.png);
    });
    if (mine !== chartTicket) return;
    // Shown at its own pixels: its PNG's width over the pixels a CSS pixel has.
    img.style.width = `${chart.width / (chart.scale || 1)}px`;
    old.replaceWith(img);
    box.hidden = false;
    box.dataset.markers = chart.markers.length;
    box.dataset.intervals = chart.intervals;
    box.dataset.width = chart.width;
    box.dataset.scale = chart.scale;
    note.textContent = chart.intervals ? '' : 'This server draws no error bars yet (it does not take frame_ms_lo / frame_ms_hi); the table has every interval.';
    hitTest(img, chart, (m) => showSweepRow(rows[m.row], m.row), (m) => rowTip(rows[m.row], m.label || rows[m.row]?.label, { image: rows[m.row]?.image, diff: rows[m.row]?.diff }));
  } catch (e) {
    // A server without the chart route still gives the table.
    note.textContent = `No chart (${e.message}); the table has every number.`;
  }
}

/** Draws the last sweep's chart again when its box changes width (a resize, a zoom, another
 * screen), 250 ms after the last change. */
function redrawOnResize() {
  let timer = 0;
  const again = () => {
    const box = $('sweep-chart-box');
    if (!lastSweep || box.hidden || sweep) return;
    const want = chartWidth(box);
    const scale = window.devicePixelRatio || 1;
    if (Math.abs(want - Number(lastChart?.width) / (lastChart?.scale || 1)) < 1 && scale === lastChart?.scale) return;
    sweepChart(lastSweep.rows, lastSweep.budget);
  };
  window.addEventListener('resize', () => {
    clearTimeout(timer);
    timer = setTimeout(again, 250);
  });
}

export function setupLab(ctx) {
  showReport();
  redrawOnResize();
  $('sweep-run').addEventListener('click', () => runSweep(ctx));
  $('sweep-cancel').addEventListener('click', () => sweep?.ctl.abort());
  return {
    runSweep: () => runSweep(ctx),
    cancelSweep: () => sweep?.ctl.abort(),
    sweepRows: () => window.shadelabSweep || [],
    sweepTiming: () => window.shadelabSweepTiming || null,
    sweepChart: () => lastChart,
  };
}
