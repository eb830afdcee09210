// Validate: the browser's frame compared with the server's render of the same scene (or with the
// f64 ground truth) through `POST /api/compare`, judged by the tolerance the server measured.
import { $, state } from '/state.js';
import { bytesToBase64 } from '/share.js';
import { wasm } from '/renderer.js';
import { fmt } from '/format.js';

const METRICS = [
  ['max_abs', 'largest channel difference (8-bit units)'],
  ['mean_abs', 'mean absolute difference'],
  ['rmse', 'RMSE'],
  ['psnr_db', 'PSNR (dB)'],
  ['pct_over_1', 'pixels off by more than 1 (%)'],
  ['pct_over_2', 'pixels off by more than 2 (%)'],
  ['flip_mean', 'FLIP mean (how different the two pictures look to a person: 0 the same, 1 wholly different; docs/metrics.md)'],
];

const asImageSrc = (v) => (v == null ? null : v.startsWith('data:') ? v : `data:image/png;base64,${v}`);

/** The heatmaps' legends (Validate's and the Methods tab's), from the renderer's colours. */
export function buildLegend() {
  const stops = JSON.parse(wasm.heatmap_legend());
  for (const root of document.querySelectorAll('.heatmap-legend')) root.replaceChildren(...stops.map(([d, r, g, b], i) => {
    const item = document.createElement('span');
    item.className = 'swatch';
    item.dataset.d = d;
    item.dataset.rgb = `${r},${g},${b}`;
    const chip = document.createElement('i');
    chip.style.background = `rgb(${r}, ${g}, ${b})`;
    item.append(chip, i === stops.length - 1 ? `≥ ${d}` : `${d}`);
    return item;
  }), ' difference (8-bit units)');
}

/** A validation describes the scene it checked: any change after it marks it out of date. */
export function markValidation() {
  const verdict = $('verdict');
  if (!state.validated || !verdict.dataset.verdict) return;
  const stale = state.canonical !== state.validated;
  verdict.dataset.stale = stale ? '1' : '';
  verdict.classList.toggle('stale', stale);
  $('verdict-stale').hidden = !stale;
}

/** The Validate button: the frame (`capture`, a PNG blob of it at the scene's size) against
 * the server's render or the ground truth, with the metrics, the images and a verdict. */
export async function validate({ capture, selectTab }) {
  selectTab('validate');
  const verdict = $('verdict');
  const against = $('validate-against').value;
  verdict.className = '';
  verdict.dataset.stale = '';
  verdict.dataset.against = against;
  verdict.textContent = 'rendering and comparing…';
  state.validated = state.canonical;
  try {
    for (const id of ['img-browser', 'img-server', 'img-diff']) $(id).removeAttribute('src');
    $('metrics').replaceChildren();
    const blob = await capture();
    const bytes = new Uint8Array(await blob.arrayBuffer());
    $('img-browser').src = URL.createObjectURL(blob);
    // The scene as drawn (a custom shader that did not validate is not what is on screen).
    const scene = JSON.parse(state.drawn);
    const r = await fetch('/api/compare', { method: 'POST', headers: { 'content-type': 'application/json' }, body: JSON.stringify({ scene, png: bytesToBase64(bytes), against }) });
    const body = await r.json().catch(() => ({}));
    if (!r.ok) throw new Error(body.error ? `${body.error}${(body.details || []).map((d) => `; ${d.path}: ${d.message}`).join('')}` : `HTTP ${r.status}`);
    const m = body.metrics || body;
    const diff = asImageSrc(body.diff_png ?? body.diff ?? body.heatmap_png ?? body.heatmap);
    const reference = asImageSrc(body.reference_png ?? body.server_png ?? body.render_png ?? body.reference);
    if (diff) $('img-diff').src = diff;
    $('img-server').closest('figure').querySelector('figcaption').textContent = against === 'reference' ? 'exact ground truth' : 'server reference';
    if (reference) $('img-server').src = reference;
    else {
      const ref = await fetch('/api/render', { method: 'POST', headers: { 'content-type': 'application/json' }, body: state.drawn });
      if (ref.ok) $('img-server').src = URL.createObjectURL(await ref.blob());
    }
    const textured = scene.environment != null || scene.objects.some((o) => {
      const mat = typeof o.material === 'string' ? scene.materials[o.material] : o.material;
      return mat && (mat.diffuse_map || mat.bump_map || mat.normal_map || mat.emission_map);
    });
    const tol = (textured ? state.tolerance?.textured : state.tolerance?.tolerance) || {};
    const failures = [];
    const rows = METRICS.map(([k, label]) => {
      const v = m[k];
      const bound = tol[k];
      const bad = bound != null && !(v <= bound);
      if (bad) failures.push(`${k} ${fmt(v)} > ${bound}`);
      return `<tr><td>${label}</td><td class="${bad ? 'bad' : ''}" data-metric="${k}">${fmt(v)}</td><td>${bound != null ? `≤ ${bound}` : ''}</td></tr>`;
    });
    $('metrics').innerHTML = rows.join('');
    if (against === 'reference') {
      // Against the truth there is no pass or fail: flat and Gouraud shading and a coarse
      // tessellation differ from it by design. The numbers say by how much.
      $('metrics').innerHTML = METRICS.map(([k, label]) => `<tr><td>${label}</td><td data-metric="${k}">${fmt(m[k])}</td><td></td></tr>`).join('');
      verdict.className = 'measured';
      verdict.dataset.verdict = 'measured';
      verdict.textContent = `Against the exact ground truth (the f64 reference: exact geometry, the equation per pixel): largest difference ${fmt(m.max_abs)}, mean ${fmt(m.mean_abs)}, FLIP mean ${fmt(m.flip_mean)}. How close a method should be is what the Lab measures; flat and Gouraud shading and coarse meshes differ by design.`;
    } else {
      verdict.className = failures.length ? 'fail' : 'pass';
      verdict.dataset.verdict = failures.length ? 'fail' : 'pass';
      verdict.textContent = failures.length
        ? `FAIL: ${failures.join('; ')} — the browser's frame differs from the server's beyond the tolerance.`
        : `PASS: within the ${textured ? 'textured-scene ' : ''}tolerance (FLIP mean ≤ ${tol.flip_mean}, mean difference ≤ ${tol.mean_abs}, ≤ ${tol.pct_over_2}% of pixels off by more than 2/255).`;
    }
    const stale = document.createElement('strong');
    stale.id = 'verdict-stale';
    stale.hidden = true;
    stale.textContent = ' Out of date: the scene has changed since this check; validate again.';
    verdict.append(stale);
  } catch (e) {
    verdict.className = 'fail';
    verdict.dataset.verdict = 'error';
    verdict.textContent = `Could not validate: ${e.message}`;
  }
}
