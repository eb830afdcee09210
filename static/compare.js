// The compare-methods view: flat | Gouraud | Phong of the current scene side by side, each drawn
// here, the three timed here interleaved in one run (lab.js's measureInterleaved, with Phong
// entered twice as the A/A control: each caption gives the median and its 95 % interval), and
// measured by the server against its f64 ground truth (heatmap, FLIP), and the per-term views —
// ambient alone, diffuse alone, specular alone — as the lecture teaches them (how each is made:
// lab.js's withTerm, stated in the tab and docs/playground.md).

import { METHODS, measure, measureInterleaved, compareWithReference, withMethod, withTerm, fmt, interval, aaText } from '/lab.js';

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
  const aaBox = $('methods-aa');
  aaBox.textContent = '';
  delete aaBox.dataset.agree;
  document.body.dataset.compare = 'running';
  $('methods-run').disabled = true;
  ctx.pause(true);
  try {
    const steps = METHODS.length + TERMS.length;
    let step = 0;
    // The three methods interleaved in one run, Phong twice (the A/A control).
    const scenes = METHODS.map((method) => withMethod(base, method));
    const phong = METHODS.indexOf('phong');
    status.textContent = 'preparing the three methods…';
    const timing = await measureInterleaved(ctx, [...scenes, scenes[phong]], {
      signal: running.signal,
      aa: { a: phong, b: METHODS.length, name: 'Phong' },
      onProgress: ({ round, max, warmup }) => {
        status.textContent = `timing flat, Gouraud and Phong interleaved (Phong twice, the A/A control): round ${round} of at most ${max}${warmup ? ' (warm-up)' : ''}`;
      },
    });
    aaBox.textContent = aaText(timing.aa);
    aaBox.dataset.agree = timing.aa.agree;
    for (const [k, method] of METHODS.entries()) {
      status.textContent = `${++step} of ${steps}: ${TITLES[method]} against the ground truth`;
      const scene = scenes[k];
      const m = timing.results[k];
      const cmp = await compareWithReference(scene, m.blob, running.signal);
      const fig = methods.querySelector(`[data-panel="${method}"]`);
      fig.querySelector('.frame').src = URL.createObjectURL(m.blob);
      fig.querySelector('.heatmap').src = `data:image/png;base64,${cmp.diff_png}`;
      if (cmp.reference_png && !$('methods-truth').src) $('methods-truth').src = `data:image/png;base64,${cmp.reference_png}`;
      fig.dataset.frameMs = m.frame_ms;
      fig.dataset.frameMsLo = m.frame_ms_lo;
      fig.dataset.frameMsHi = m.frame_ms_hi;
      fig.dataset.rounds = m.rounds;
      fig.dataset.converged = m.converged;
      fig.dataset.gpuMs = m.gpu_ms ?? '';
      fig.dataset.flip = cmp.metrics.flip_mean;
      fig.querySelector('figcaption').textContent = `${TITLES[method]} · ${interval(m)}${m.gpu_ms != null ? ` (GPU ${fmt(m.gpu_ms, 3)} ms)` : ''} · FLIP ${fmt(cmp.metrics.flip_mean, 3)}`;
    }
    // The terms with the scene's own shading methods.
    for (const term of TERMS) {
      status.textContent = `${++step} of ${steps}: ${TITLES[term]}`;
      const m = await measure(ctx, term === 'all' ? base : withTerm(base, term), { frames: 1, signal: running.signal });
      const fig = terms.querySelector(`[data-panel="${term}"]`);
      fig.querySelector('.frame').src = URL.createObjectURL(m.blob);
    }
    status.textContent = `done on ${ctx.backend()} (${ctx.timing()}; ${timing.rounds} interleaved rounds; median [95 % interval]); heatmaps against the f64 ground truth.${timing.aa.agree ? '' : ' Too noisy to rank: the A/A control disagrees.'}`;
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
