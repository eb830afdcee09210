// "Explain a pixel" (issue 13, item 10): a click (or tap) on the frame asks the server for the
// f64 ground truth's equation at that pixel (POST /api/explain, docs/server.md#explain) and
// shows it term by term beside what the GPU drew there (docs/playground.md#explain-a-pixel).
//
// A click is a pointer down and up less than 4 CSS pixels apart: a longer drag orbits (app.js's
// setupOrbit) and explains nothing. The panel's state is on #explain's data attributes for the
// tests: data-state (loading, done, error, closed), data-x, data-y, data-truth and data-gpu
// ("r,g,b"), and every number shown has a data-term naming it (`s0.lights[0].l`).
//
// The lights are a table, a row a light, where it fits the panel; where it does not (a narrow
// screen) each light is a block of label / value rows instead (data-layout "table" or
// "blocks"), so that no word is broken and nothing scrolls sideways (issue 24, item 5).

const CLICK_SLOP = 4;

const $el = (tag, { dataset, ...props } = {}, ...children) => {
  const e = Object.assign(document.createElement(tag), props);
  Object.assign(e.dataset, dataset);
  for (const c of children) e.append(c);
  return e;
};
const f3 = (x) => (x == null ? '—' : Number(x).toFixed(3));
const vec = (v) => (v == null ? '—' : `(${v.map(f3).join(', ')})`);

/** The scene's image pixel under client point (cx, cy): the canvas's CSS box scaled to the
 * scene's image size (the canvas itself may have the display's pixels, app.js's fitCanvas). */
export function pixelAt(canvas, cx, cy, { width, height }) {
  const r = canvas.getBoundingClientRect();
  if (r.width <= 0 || r.height <= 0) return null;
  const x = Math.floor(((cx - r.left) / r.width) * width);
  const y = Math.floor(((cy - r.top) / r.height) * height);
  if (x < 0 || y < 0 || x >= width || y >= height) return null;
  return { x, y };
}

/** A small filled square of an 8-bit colour (a canvas: the page's CSP allows no inline styles). */
function swatch(rgb) {
  const c = $el('canvas', { width: 1, height: 1, className: 'swatch' });
  const g = c.getContext('2d');
  g.fillStyle = `rgb(${rgb.join(',')})`;
  g.fillRect(0, 0, 1, 1);
  return c;
}

/**
 * ctx: { canvas, scene() → the drawn scene's JSON text, size() → its image's {width, height},
 * atSceneSize(fn) → fn run with the frame at the scene's size, draw() → draws a frame now,
 * flipped() → whether the canvas holds the frame bottom row first }.
 * Returns { explain(x, y) } (also what a click does).
 */
export function setupExplain(ctx) {
  const { canvas } = ctx;
  const panel = document.getElementById('explain');
  const probe = $el('canvas', { width: 1, height: 1 }).getContext('2d', { willReadFrequently: true });
  let down = null;
  let ticket = 0;
  let shown = null; // { x, y, answer, gpu }: what the panel shows, to lay out again on a resize

  /** Fills the panel with `answer`: the lights as a table if it fits, else as blocks. */
  function lay({ x, y, answer, gpu }) {
    panel.replaceChildren(header(x, y), ...render(answer, gpu, 'table'));
    panel.dataset.layout = 'table';
    const wide = [...panel.querySelectorAll('.explain-lights')].some((t) => t.offsetWidth > t.parentElement.clientWidth + 0.5);
    if (wide) {
      panel.replaceChildren(header(x, y), ...render(answer, gpu, 'blocks'));
      panel.dataset.layout = 'blocks';
    }
  }
  let resizeTimer = 0;
  window.addEventListener('resize', () => {
    clearTimeout(resizeTimer);
    resizeTimer = setTimeout(() => { if (shown && panel.dataset.state === 'done') lay(shown); }, 100);
  });

  canvas.addEventListener('pointerdown', (e) => {
    down = e.button === 0 && !e.shiftKey ? { x: e.clientX, y: e.clientY, id: e.pointerId } : null;
  });
  canvas.addEventListener('pointercancel', () => { down = null; });
  canvas.addEventListener('pointerup', (e) => {
    const start = down;
    down = null;
    if (!start || start.id !== e.pointerId) return;
    if (Math.hypot(e.clientX - start.x, e.clientY - start.y) >= CLICK_SLOP) return;
    const at = pixelAt(canvas, e.clientX, e.clientY, ctx.size());
    if (at) explain(at.x, at.y);
  });

  /** What the GPU drew at (x, y): a frame drawn and read in the same task (as captureFrame). */
  function gpuPixel(x, y) {
    return ctx.atSceneSize(() => {
      ctx.draw();
      probe.clearRect(0, 0, 1, 1);
      // The WebGL2 path's canvas holds the frame bottom row first (shown flipped).
      probe.drawImage(canvas, x, ctx.flipped() ? canvas.height - 1 - y : y, 1, 1, 0, 0, 1, 1);
      return [...probe.getImageData(0, 0, 1, 1).data.slice(0, 3)];
    });
  }

  function close() {
    ticket++;
    shown = null;
    panel.hidden = true;
    panel.dataset.state = 'closed';
  }

  function header(x, y) {
    const button = $el('button', { type: 'button', className: 'small explain-close', textContent: 'close', title: 'close the explanation' });
    button.addEventListener('click', close);
    return $el('div', { className: 'explain-head' }, $el('strong', { textContent: `Pixel (${x}, ${y})` }), $el('span', { className: 'spacer' }), button);
  }

  async function explain(x, y) {
    const text = ctx.scene();
    if (!text) return;
    const mine = ++ticket;
    const gpu = gpuPixel(x, y);
    Object.assign(panel.dataset, { state: 'loading', x, y, gpu: gpu.join(','), truth: '' });
    panel.replaceChildren(header(x, y), $el('p', { className: 'hint', textContent: `Tracing pixel (${x}, ${y}) in the f64 ground truth…` }));
    panel.hidden = false;
    let answer;
    try {
      const r = await fetch('/api/explain', { method: 'POST', headers: { 'content-type': 'application/json' }, body: `{"scene":${text},"x":${x},"y":${y}}` });
      const body = await r.json().catch(() => null);
      if (!r.ok) {
        const details = body?.details?.map((d) => `${d.path}: ${d.message}`).join('; ');
        throw new Error(`${body?.error ?? `HTTP ${r.status}`}${details ? ` — ${details}` : ''}`);
      }
      answer = body;
    } catch (e) {
      if (mine !== ticket) return;
      panel.dataset.state = 'error';
      panel.replaceChildren(header(x, y), $el('p', { className: 'explain-error', textContent: `Could not explain this pixel: ${e.message ?? e}` }));
      return;
    }
    if (mine !== ticket) return;
    panel.dataset.truth = answer.encoded.join(',');
    shown = { x, y, answer, gpu };
    lay(shown);
    panel.dataset.state = 'done';
  }

  return { explain, close };
}

function cell(text, term) {
  const td = $el('td', { textContent: text });
  if (term) td.dataset.term = term;
  return td;
}

function table(rows, className = 'explain-table') {
  return $el('table', { className }, ...rows);
}

/** A row of a two-column table: the quantity's name and its value, marked with its term name. */
function pair(label, text, term) {
  return $el('tr', {}, $el('th', { textContent: label }), cell(text, term));
}

function render(a, gpu, layout) {
  const out = [];
  const truth = a.encoded;
  const diff = Math.max(...truth.map((c, i) => Math.abs(c - gpu[i])));
  out.push(table([
    $el('tr', {}, $el('th', { textContent: 'ground truth (f64)' }), $el('td', {}, swatch(truth), $el('span', { textContent: `rgb(${truth.join(', ')})`, dataset: { term: 'encoded' } }))),
    $el('tr', {}, $el('th', { textContent: 'the GPU drew' }), $el('td', {}, swatch(gpu), $el('span', { textContent: `rgb(${gpu.join(', ')})`, dataset: { term: 'gpu' } }))),
    pair('largest difference', `${diff} / 255`, 'diff'),
    pair('resolved linear', vec(a.linear), 'linear'),
  ], 'explain-table explain-result'));
  const several = a.samples.length > 1;
  out.push($el('p', { className: 'hint', textContent: several
    ? `4× MSAA: the reference traces the pixel's four sample positions and averages their clamped linear colours, then encodes (${a.encoding}). Each sample below.`
    : `One ray through the pixel's centre; the colour is clamped, then encoded (${a.encoding}). Specular: ${a.specular} (${a.specular_vector}).` }));
  a.samples.forEach((s, k) => out.push(...sample(s, `s${k}`, a, several ? `Sample ${k + 1} at (${f3(s.at[0])}, ${f3(s.at[1])})` : null, layout)));
  return out;
}

function sample(s, id, a, title, layout) {
  const out = [];
  if (title) out.push($el('h3', { textContent: title }));
  if (s.seen !== 'object') {
    out.push(table([
      pair('seen', s.seen === 'environment' ? 'the environment (background)' : 'the background colour', null),
      s.seen === 'environment' ? pair('direction', vec(s.direction), `${id}.direction`) : pair('image.background', vec(s.background), `${id}.background`),
      pair('linear', vec(s.linear), `${id}.linear`),
    ]));
    return out;
  }
  const terms = s.ambient !== undefined;
  const c = s.coefficients;
  out.push(table([
    pair('object', s.object.path, `${id}.object`),
    ...(terms ? [
      pair('position p', vec(s.p), `${id}.p`),
      pair('n (geometric)', vec(s.n_geometric), `${id}.n_geometric`),
      pair('n (shading)', vec(s.n), `${id}.n`),
      ...(s.n.some((x, i) => x !== s.n_interpolated[i]) ? [pair('n before the maps', vec(s.n_interpolated), `${id}.n_interpolated`)] : []),
      pair('v', vec(s.v), `${id}.v`),
      pair('k_a · k_d · k_s · α', `${vec(c.ka)} · ${vec(c.kd)} · ${vec(c.ks)} · ${c.shininess}`, `${id}.coefficients`),
    ] : []),
  ]));
  if (!terms) return out;
  const v = a.specular_vector;
  // Each light's quantities: [heading, text, term].
  const columns = (l, j) => {
    const t = `${id}.lights[${j}]`;
    return [
      ['light', l.path, `${t}.path`], ['type', l.type, null], ['l', vec(l.l), `${t}.l`], ['distance', l.distance == null ? '∞' : f3(l.distance), `${t}.distance`],
      ['f_att', f3(l.attenuation), `${t}.attenuation`], ['f_spot', f3(l.spot), `${t}.spot`], ['n·l', f3(l.n_dot_l), `${t}.n_dot_l`],
      [v, vec(l[v]), `${t}.${v}`], ['max(0, n·l)', f3(l.diffuse_factor), `${t}.diffuse_factor`], ['specular factor', f3(l.specular_factor), `${t}.specular_factor`],
      ['diffuse k_d⊙L_d·…', vec(l.diffuse), `${t}.diffuse`], ['specular k_s⊙L_s·…', vec(l.specular), `${t}.specular`],
    ];
  };
  if (layout === 'blocks') {
    // One block a light: its quantities as label / value rows, headed by the light's path.
    s.lights.forEach((l, j) => {
      const [[, path, pathTerm], [, type], ...rest] = columns(l, j);
      out.push($el('h3', { className: 'explain-light' }, $el('span', { textContent: path, dataset: { term: pathTerm } }), ` · ${type}`));
      out.push(table(rest.map(([name, text, term]) => pair(name, text, term)), 'explain-table explain-light-block'));
    });
  } else {
    const head = $el('tr', {}, ...columns(s.lights[0] ?? {}, 0).map(([name]) => $el('th', { textContent: name })));
    const rows = s.lights.map((l, j) => $el('tr', {}, ...columns(l, j).map(([, text, term]) => cell(text, term))));
    out.push($el('div', { className: 'explain-scroll' }, table([head, ...rows], 'explain-table explain-lights')));
  }
  const sum = [
    pair('ambient k_a⊙L_a', vec(s.ambient), `${id}.ambient`),
    pair('diffuse k_d⊙Σ', vec(s.diffuse), `${id}.diffuse`),
    pair('specular Σ', vec(s.specular), `${id}.specular`),
    pair('emission k_e⊙M_e', vec(s.emission), `${id}.emission`),
  ];
  if (s.reflection) sum.push(pair('reflection k_r⊙E(R)', vec(s.reflection.term), `${id}.reflection`));
  sum.push(pair('linear sum', vec(s.linear), `${id}.linear`));
  sum.push(pair('clamped', vec(s.clamped), `${id}.clamped`));
  out.push(table(sum));
  return out;
}
