// The compare-methods view: flat | Gouraud | Phong of the current scene side by side, each drawn
// here, timed here and measured by the server against its f64 ground truth (heatmap, FLIP), and
// the per-term views — ambient alone, diffuse alone, specular alone — as the lecture teaches
// them (how each is made: lab.js's withTerm, stated in the tab and docs/playground.md).

import { METHODS, measure, compareWithReference, withMethod, withTerm, fmt } from '/lab.js';

const $ = (id) => document.getElementById(id);
const TERMS = ['all', 'ambient', 'diffuse', 'specular'];
const TITLES = { all: 'all terms', flat: 'flat', gouraud: 'Gouraud', phong: 'Phong', ambient: 'ambient alone', diffuse: 'diffuse alone', specular: 'specular alone' };

let running = null;

function panel(key, { heatmap }) {
  const fig = document.createElement('figure');
  fig.className = 'method-panel';
  fig.dataset.panel = key;
  const img = document.createElement('img');
  img.alt = `${TITLES[key]} frame`;
  img.className = 'frame';
  fig.append(img);
  if (heatmap) {
    const diff = document.createElement('img');
    diff.alt = `${TITLES[key]} error heatmap`;
    diff.className = 'heatmap';
    fig.append(diff);
  }
  const cap = document.createElement('figcaption');
  cap.textContent = TITLES[key];
  fig.append(cap);
  return fig;
}

async function compareMethods(ctx) {
  if (running) return;
  const base = ctx.scene();
  if (!base) return;
  running = new AbortController();
  const status = $('methods-status');
  const methods = $('methods-panels');
  const terms = $('terms-panels');
  methods.replaceChildren(...METHODS.map((m) => panel(m, { heatmap: true })));
  terms.replaceChildren(...TERMS.map((t) => panel(t, { heatmap: false })));
  $('methods-truth').removeAttribute('src');
  document.body.dataset.compare = 'running';
  $('methods-run').disabled = true;
  ctx.pause(true);
  try {
    const steps = METHODS.length + TERMS.length;
    let step = 0;
    for (const method of METHODS) {
      status.textContent = `${++step} of ${steps}: ${TITLES[method]}`;
      const scene = withMethod(base, method);
      const m = await measure(ctx, scene, { signal: running.signal });
      const cmp = await compareWithReference(scene, m.blob, running.signal);
      const fig = methods.querySelector(`[data-panel="${method}"]`);
      fig.querySelector('.frame').src = URL.createObjectURL(m.blob);
      fig.querySelector('.heatmap').src = `data:image/png;base64,${cmp.diff_png}`;
      if (cmp.reference_png && !$('methods-truth').src) $('methods-truth').src = `data:image/png;base64,${cmp.reference_png}`;
      fig.dataset.frameMs = m.frame_ms;
      fig.dataset.gpuMs = m.gpu_ms ?? '';
      fig.dataset.flip = cmp.metrics.flip_mean;
      fig.querySelector('figcaption').textContent = `${TITLES[method]} · ${fmt(m.frame_ms, 3)} ms${m.gpu_ms != null ? ` (GPU ${fmt(m.gpu_ms, 3)} ms)` : ''} · FLIP ${fmt(cmp.metrics.flip_mean, 3)}`;
    }
    // The terms with the scene's own shading methods.
    for (const term of TERMS) {
      status.textContent = `${++step} of ${steps}: ${TITLES[term]}`;
      const m = await measure(ctx, term === 'all' ? base : withTerm(base, term), { frames: 1, signal: running.signal });
      const fig = terms.querySelector(`[data-panel="${term}"]`);
      fig.querySelector('.frame').src = URL.createObjectURL(m.blob);
    }
    status.textContent = `done on ${ctx.backend()} (${ctx.timing()}); heatmaps against the f64 ground truth.`;
    document.body.dataset.compare = 'done';
  } catch (e) {
    const cancelled = e?.name === 'AbortError';
    status.textContent = cancelled ? 'cancelled.' : `The comparison stopped: ${e.message ?? e}`;
    document.body.dataset.compare = cancelled ? 'cancelled' : 'error';
  } finally {
    ctx.pause(false);
    ctx.restore();
    $('methods-run').disabled = false;
    running = null;
  }
}

export function setupCompare(ctx) {
  $('methods-run').addEventListener('click', () => compareMethods(ctx));
  $('methods-cancel').addEventListener('click', () => running?.abort());
  return { compareMethods: () => compareMethods(ctx) };
}
