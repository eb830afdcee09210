// The shadelab playground page: loads the wasm renderer (the same SceneRenderer and WGSL as the
// server), keeps the scene document, and wires the canvas, panels, JSON and WGSL editors,
// gallery, share links and validation around it.
//
// State flows one way: an edit changes `state.doc` → the wasm module parses it (errors come back
// with JSON paths) → on success the canonical form replaces the document and the frame is drawn.
//
// This file is the store and the loop (load, draw, the frame on screen), the panels and editors,
// the gallery, sharing and start-up. Beside it: state.js (the state, declared in one place),
// history.js (autosave, undo), orbit.js (the camera by pointer), assets.js (drop, pick, upload),
// validate.js (the comparison with the server), vec.js (the camera's vectors).

import { EXAMPLES, DEFAULT_EXAMPLE } from '/examples.js';
import { fragmentLink, decodeScene, payloadOf, bytesToBase64 } from '/share.js';
import { wasm, init, editorBundle, build } from '/renderer.js';
import { setupExplain } from '/explain.js';
import { viewText, withView, hasOverlay, applyView, OVERLAYS, TERMS } from '/view.js';
import { fitFrame, firstPicture } from '/first-picture.js';
import { $, params, frameMode, storedId, askedView, state, dirty } from '/state.js';
import { sub, dot } from '/vec.js';
import { setupOrbit } from '/orbit.js';
import { remember, historyStep, autosaved } from '/history.js';
import { fetchAssets, uploadAsset, view, setupDrop } from '/assets.js';
import { buildLegend, validate } from '/validate.js';

// ---------------------------------------------------------------- failure is visible
function showBanner(text, kind = 'error') {
  if (frameMode) {
    const m = $('frame-message');
    m.textContent = text;
    m.hidden = false;
    return;
  }
  const b = $('banner');
  b.textContent = text;
  b.className = kind === 'warn' ? 'warn' : '';
  b.hidden = false;
}
function crash(text) {
  state.crashed = true;
  document.body.dataset.state = 'error';
  showBanner(`${text}\nThe renderer has stopped; reload the page to start again.`);
}
let gpuErrors = 0;
function onWasmEvent(kind, message) {
  console.info('wasm event', kind, message, new Error().stack);
  if (kind === 'panic') crash(`The renderer crashed: ${message}`);
  else if (kind === 'device-lost') crash(`The GPU device was lost: ${message}`);
  else if (kind === 'gpu-error' && gpuErrors++ < 20) showBanner(`GPU error: ${message}`);
}
window.addEventListener('error', (e) => showBanner(`Error: ${e.message}`));
window.addEventListener('unhandledrejection', (e) => showBanner(`Error: ${e.reason?.message ?? e.reason}`));

// ---------------------------------------------------------------- loading scenes
/** Lists errors (or warnings): the field's label as the Scene tab words it, beside the JSON
 * path and the message; clicking one shows its field (in the panels, or in the JSON editor). */
function listErrors(ul, errors, { editor = null } = {}) {
  ul.replaceChildren(...errors.map((e) => {
    const li = document.createElement('li');
    const label = state.panels?.labelOf(e.path);
    if (label) {
      const words = document.createElement('span');
      words.className = 'label';
      words.textContent = `${label} · `;
      li.append(words);
    }
    const code = document.createElement('code');
    code.textContent = e.path;
    li.append(code, `: ${e.message}`);
    li.dataset.path = e.path;
    if (label) li.dataset.label = label;
    li.title = editor ? 'show in the editor' : 'show the field';
    li.addEventListener('click', () => {
      if (editor) {
        const at = editor.locate(parsePath(e.path), e.message);
        if (at) editor.goto(at.from);
      } else if (state.panels?.focus(e.path)) {
        selectTab('panels');
        state.panels.focus(e.path);
      } else if (state.json) {
        selectTab('json');
        const at = state.json.locate(parsePath(e.path), e.message);
        if (at) state.json.goto(at.from);
      }
    });
    return li;
  }));
}

/** ['lights', 0, 'attenuation'] from `lights[0].attenuation` (the parser's path syntax; `$` is
 * the document). */
function parsePath(text) {
  const out = [];
  const re = /(?:^|\.)([A-Za-z0-9_-]+)|\[(\d+)\]|\[("(?:[^"\\]|\\.)*")\]/g;
  if (text === '$') return out;
  for (const m of text.matchAll(re)) {
    if (m[1] != null) out.push(m[1]);
    else if (m[2] != null) out.push(Number(m[2]));
    else out.push(JSON.parse(m[3]));
  }
  return out;
}

/** Marks the JSON editor's text where each error's path points. */
function markJson(errors) {
  // Nothing to mark and nothing marked: no editor transaction (this runs on every load).
  if (!state.json || (!errors.length && !state.jsonMarks?.length)) return;
  state.jsonMarks = errors.map((e) => {
    const at = state.json.locate(parsePath(e.path), e.message);
    return at && { path: e.path, from: at.from, to: at.to, line: state.json.lineAt(at.from), message: `${e.path}: ${e.message}` };
  }).filter(Boolean);
  state.json.setDiagnostics(state.jsonMarks);
}

/**
 * Hands `doc` to the renderer. On success the document becomes the canonical form; on failure
 * the last good scene stays drawn and the errors are shown with their paths.
 */
function load(doc, { from = 'code' } = {}) {
  const text = typeof doc === 'string' ? doc : JSON.stringify(doc);
  if (fetchAssets(text, () => load(doc, { from }))) return false;
  const result = JSON.parse(state.pg ? state.pg.set_scene(text) : wasm.load_scene(text));
  state.sent = text;
  const errors = result.ok ? [] : result.errors;
  state.errors = errors;
  if (!frameMode) {
    listErrors($('scene-errors'), errors);
    listErrors($('json-errors'), from === 'json' ? errors : [], { editor: state.json });
    if (from === 'json' || result.ok) markJson(from === 'json' ? errors : []);
    state.panels?.markErrors(errors);
  } else if (!result.ok) {
    showBanner(errors.map((e) => `${e.path}: ${e.message}`).join('\n'));
  }
  if (!result.ok) return false;
  state.loaded = text;
  if (from === 'link' || from === 'restore' || from === 'code') forgetExample();
  const structuralChange = !state.doc || (from !== 'panel' && from !== 'shader');
  state.doc = JSON.parse(result.canonical);
  state.canonical = result.canonical;
  state.drawn = result.drawn || result.canonical;
  state.needsRender = true;
  document.body.dataset.scene = state.canonical.length;
  if (frameMode) return true;
  remember(from);
  listErrors($('scene-warnings'), result.warnings);
  showShaderErrors(result.shader_errors || []);
  $('scene-title').textContent = state.doc.name ? `“${state.doc.name}” · ${state.doc.image.width}×${state.doc.image.height}` : `${state.doc.image.width}×${state.doc.image.height}`;
  if (from !== 'json' && state.json && !state.json.hasFocus()) state.json.setText(jsonText(state.doc));
  if (from !== 'shader' && state.wgsl) syncShaderEditor();
  if (structuralChange) rebuildPanels();
  else state.panels?.refresh();
  updateShareLinks();
  // A new image size needs a new fit; a resize, a zoom or fullscreen refits by themselves.
  if (state.fittedFor !== `${state.doc.image.width}×${state.doc.image.height}`) fitCanvas();
  showLabels();
  if (state.variants) showVariants();
  return true;
}

function undo(step) {
  const text = historyStep(step);
  return text != null && load(text, { from: 'history' });
}

function scheduleLoad() {
  state.needsLoad = true;
}

// ---------------------------------------------------------------- the render loop
function frame() {
  requestAnimationFrame(frame);
  if (state.crashed || !state.pg || state.paused) return;
  if (state.needsLoad) {
    state.needsLoad = false;
    load(state.doc, { from: 'panel' });
  }
  if (!state.needsRender && !state.live) return;
  drawNow();
}

function drawNow() {
  try {
    const cpu = state.pg.render();
    if (Number.isFinite(cpu)) {
      state.needsRender = false;
      state.frames++;
      state.stats.count++;
      state.stats.cpu = cpu;
      document.body.dataset.frames = state.frames;
    }
  } catch (e) {
    if (wasm.has_panicked()) crash(`The renderer crashed: ${e.message ?? e}`);
    else showBanner(`Render failed: ${e.message ?? e}`);
    state.needsRender = false;
  }
}

function updateStats() {
  if (!state.pg || frameMode) return;
  const now = performance.now();
  const dt = (now - state.stats.since) / 1000;
  const fps = state.stats.count / dt;
  state.stats.count = 0;
  state.stats.since = now;
  const gpu = state.pg.gpu_ms();
  const done = state.pg.work_done_ms();
  // Short words (the header is one row at 1280 px); the title says how each is measured.
  let frameTime;
  let source;
  if (Number.isFinite(gpu)) [frameTime, source] = [`${gpu.toFixed(2)} ms GPU`, 'GPU timestamps'];
  else if (Number.isFinite(done)) [frameTime, source] = [`${done.toFixed(1)} ms to done`, 'submit → work done, on the CPU clock'];
  else if (Number.isFinite(state.stats.cpu)) [frameTime, source] = [`${state.stats.cpu.toFixed(1)} ms CPU`, 'encode + submit on the CPU (WebGL work is queued: a lower bound)'];
  else [frameTime, source] = ['—', 'no frame timed yet'];
  $('stats').textContent = `${frameTime} · ${state.live ? `${fps.toFixed(0)} fps` : 'on change'} · ${plural(state.pg.pipelines(), 'pipeline')}`;
  $('stats').title = `frame time: ${source}; frames per second in live mode; render pipelines of the scene`;
  $('stats').dataset.fps = fps.toFixed(1);
  $('stats').dataset.gpuMs = Number.isFinite(gpu) ? gpu : '';
}

// ---------------------------------------------------------------- the frame on screen
// The canvas fills its column (and at most the window's height) and has a pixel for every
// device pixel there: the renderer draws the scene's view at `displayScale` canvas pixels per
// scene pixel (docs/playground.md#the-frame-on-screen). What is read from the frame — Validate,
// Save PNG, the Lab — is drawn at the scene's own size (`atSceneSize`).
function fitCanvas() {
  if (frameMode || !state.pg || !state.doc || state.paused) return;
  const { width, height } = state.doc.image;
  // The geometry is first-picture.js's, so the server's picture shown before the live frame
  // has the frame's place and size.
  const fit = fitFrame(width, height);
  if (!fit) return;
  const { scale, dpr } = fit;
  const canvas = $('view');
  canvas.style.width = `${fit.cssWidth}px`;
  canvas.style.height = `${fit.cssHeight}px`;
  canvas.dataset.dpr = dpr;
  state.fittedFor = `${width}×${height}`;
  if (Math.abs(scale - state.displayScale) < 1e-9) return;
  state.displayScale = scale;
  state.pg.set_display_scale(scale);
  if (state.loaded) state.pg.set_scene(state.loaded);
  state.needsRender = true;
}

/** Runs `fn` with the renderer holding `text` (the page's scene by default) at its own size —
 * one canvas pixel per scene pixel — and `set_scene`'s answer (a JSON string) as its argument;
 * then goes back to the page's scene at the display's scale. */
function atSceneSize(fn, text = state.loaded) {
  const lines = hasOverlay(state.view);
  if (!text || (state.displayScale === 1 && text === state.loaded && !lines)) return fn('{"ok":true}');
  state.pg.set_display_scale(1);
  // The scene's pixels, with the view's terms and without its lines.
  if (lines) applyView(state.pg, state.view, { overlay: false });
  const answer = state.pg.set_scene(text);
  try {
    return fn(answer);
  } finally {
    state.pg.set_display_scale(state.displayScale);
    if (lines) applyView(state.pg, state.view);
    state.pg.set_scene(state.loaded);
    state.needsRender = true;
  }
}

/**
 * The canvas's pixels top row first: the canvas itself, or — where the renderer draws it upside
 * down (the WebGL2 path, `Playground.flipped`) — a 2D copy flipped back. Either is read now,
 * before the next draw.
 */
function upright(canvas = $('view')) {
  return state.pg?.flipped() ? copyOf(canvas, { flip: true }) : canvas;
}

/** A 2D copy of `canvas` as it is now, turned upside down when `flip` is set. */
function copyOf(canvas, { flip = false } = {}) {
  const copy = Object.assign(document.createElement('canvas'), { width: canvas.width, height: canvas.height });
  const g = copy.getContext('2d');
  if (flip) g.setTransform(1, 0, 0, -1, 0, canvas.height);
  g.drawImage(canvas, 0, 0);
  return copy;
}

/** `canvas` as PNG; its pixels are copied when called (toBlob's own rule), before the next draw. */
const pngOf = (canvas) => new Promise((resolve, reject) => canvas.toBlob((b) => (b ? resolve(b) : reject(new Error('the canvas could not be read'))), 'image/png'));

/** The frame as PNG, top row first. */
const canvasPng = () => pngOf(upright());

// ---------------------------------------------------------------- orbit, pan, zoom

// ---------------------------------------------------------------- panels and editors
async function rebuildPanels() {
  const { buildPanels } = await import('/panels.js');
  const root = $('panels');
  const open = new Map([...root.querySelectorAll('details.panel')].map((d) => [d.dataset.section?.replace(/ \(.*/, ''), d.open]));
  state.panels = buildPanels(root, {
    get scene() { return state.doc; },
    edit(path, value, { structural = false } = {}) {
      if (path.length === 0) state.doc = value;
      else {
        let o = state.doc;
        for (let i = 0; i < path.length - 1; i++) o = o[path[i]];
        o[path[path.length - 1]] = value;
      }
      if (!structural) return scheduleLoad();
      // A new mesh kind or texture must show its fields even while the scene does not load
      // yet (a glTF object before its source is set): the panels follow the edited document.
      if (!load(state.doc, { from: 'structure' })) rebuildPanels().then(() => state.panels?.markErrors(state.errors || []));
    },
    rebuild: () => rebuildPanels(),
    upload: uploadAsset,
  });
  for (const d of root.querySelectorAll('details.panel')) {
    const key = d.dataset.section?.replace(/ \(.*/, '');
    if (open.has(key)) d.open = open.get(key);
  }
}

function showShaderErrors(errors) {
  if (!state.wgsl) return;
  const usingCustom = state.doc?.shader != null;
  const list = usingCustom ? errors : [];
  state.shaderErrors = list;
  state.wgsl.setDiagnostics(list.map((d) => ({ from: d.from, to: d.to, message: d.message })));
  if (list.length) state.wgsl.reveal(list[0].from);
  const ul = $('shader-errors');
  ul.replaceChildren(...list.map((d) => {
    const li = document.createElement('li');
    li.dataset.line = d.line;
    li.dataset.column = d.column;
    li.textContent = d.line ? `line ${d.line}, column ${d.column}: ${d.message}` : d.message;
    li.title = 'show in the editor';
    li.addEventListener('click', () => state.wgsl.goto(d.from));
    return li;
  }));
  const status = $('shader-status');
  status.textContent = !usingCustom ? 'built-in shader (shaders/phong.wgsl)' : list.length ? `custom shader: ${list.length} error${list.length > 1 ? 's' : ''} — drawing the last good shader` : 'custom shader: valid, drawn';
  status.className = list.length ? 'bad' : '';
}

function syncShaderEditor() {
  const text = state.doc.shader?.wgsl ?? state.shaderText ?? wasm.phong_wgsl();
  if (state.wgsl.text() !== text && !state.wgsl.hasFocus()) state.wgsl.setText(text);
}

async function setupEditors() {
  const { createWgslEditor, createJsonEditor } = await import(editorBundle);
  let jsonTimer = 0;
  state.json = createJsonEditor($('json-editor'), jsonText(state.doc), (text) => {
    clearTimeout(jsonTimer);
    jsonTimer = setTimeout(() => {
      // JSON syntax errors come from the Rust parser too (path `$`, with line and column).
      load(text, { from: 'json' });
    }, 250);
  });
  state.json.view.contentDOM.addEventListener('blur', () => {
    if (!state.doc) return;
    // The editor goes back to the scene drawn: its errors described text that is gone.
    clearTimeout(jsonTimer);
    state.json.setText(jsonText(state.doc));
    if (state.sent !== state.loaded) {
      listErrors($('json-errors'), []);
      listErrors($('scene-errors'), []);
      state.panels?.markErrors([]);
      state.sent = state.loaded;
    }
    markJson([]);
  });
  let shaderTimer = 0;
  state.shaderText = wasm.phong_wgsl();
  state.wgsl = createWgslEditor($('wgsl-editor'), state.doc.shader?.wgsl ?? state.shaderText, (text) => {
    state.shaderText = text;
    clearTimeout(shaderTimer);
    shaderTimer = setTimeout(() => {
      state.doc.shader = { wgsl: text };
      load(state.doc, { from: 'shader' });
    }, 250);
  });
  $('shader-use').addEventListener('click', () => {
    state.doc.shader = { wgsl: state.wgsl.text() };
    load(state.doc, { from: 'shader' });
  });
  $('shader-reset').addEventListener('click', () => {
    state.doc.shader = null;
    state.shaderText = wasm.phong_wgsl();
    state.wgsl.setText(state.shaderText);
    load(state.doc, { from: 'shader' });
  });
  showShaderErrors([]);
}

// ---------------------------------------------------------------- models and textures in

// ---------------------------------------------------------------- labels and variants
/** Forgets the example's labels and variants (another scene was opened). */
function forgetExample() {
  state.labels = null;
  state.variants = null;
  showLabels();
  showVariants();
  if (!frameMode) $('example-note').hidden = true;
}

/** The example's labels, each under its object (the bottom of its bounds, projected with the
 * scene's camera), while the scene still has the example's objects. */
function showLabels() {
  if (frameMode) return;
  const root = $('frame-labels');
  const labels = state.labels;
  if (!labels || !state.doc || labels.length !== state.doc.objects.length) {
    root.replaceChildren();
    return;
  }
  const { cam, f, r, u, t, w, h } = view();
  const bounds = JSON.parse(state.pg.bounds());
  root.replaceChildren(...labels.map((text, i) => {
    const b = bounds[i];
    if (!text || !b) return null;
    const d = sub([(b[0][0] + b[1][0]) / 2, b[0][1], (b[0][2] + b[1][2]) / 2], cam.eye);
    const z = dot(d, f);
    if (z <= cam.near) return null;
    const x = (dot(d, r) / (z * t * (w / h)) + 1) / 2;
    const y = (1 - dot(d, u) / (z * t)) / 2;
    if (x < 0 || x > 1 || y < 0 || y > 1) return null;
    const el = document.createElement('span');
    el.className = 'frame-label';
    el.textContent = text;
    el.dataset.object = i;
    el.style.left = `${x * w}px`;
    el.style.top = `${Math.min(y * h, h - 18)}px`;
    return el;
  }).filter(Boolean));
}

let variantsTimer = 0;
/** An example that compares scene-wide settings (Phong against Blinn–Phong) shows the scene
 * under each, labelled, below the frame: each drawn here at the scene's size, again after
 * every change. */
function showVariants() {
  if (frameMode) return;
  const root = $('variants');
  const variants = state.variants;
  clearTimeout(variantsTimer);
  if (!variants) {
    root.replaceChildren();
    root.hidden = true;
    delete root.dataset.state;
    return;
  }
  root.hidden = false;
  if (root.children.length !== variants.length) {
    root.replaceChildren(...variants.map((v) => {
      const fig = document.createElement('figure');
      fig.dataset.variant = v.id;
      const img = document.createElement('img');
      img.alt = v.label;
      const cap = document.createElement('figcaption');
      cap.textContent = v.label;
      fig.append(img, cap);
      return fig;
    }));
  }
  root.dataset.state = 'drawing';
  variantsTimer = setTimeout(async () => {
    // The Lab and the compare view have the renderer: after them.
    if (state.paused) return showVariants();
    const base = state.loaded;
    for (const [k, v] of variants.entries()) {
      const scene = JSON.parse(base);
      for (const [path, value] of v.set) {
        let o = scene;
        for (const key of path.slice(0, -1)) o = o[key] ??= {};
        o[path[path.length - 1]] = value;
      }
      const blob = await drawVariant(JSON.stringify(scene));
      const img = root.children[k]?.querySelector('img');
      if (!img || state.loaded !== base) return;
      if (img.src) URL.revokeObjectURL(img.src);
      img.src = URL.createObjectURL(blob);
      (state.variantBlobs ??= [])[k] = blob;
      root.children[k].dataset.scene = JSON.stringify(scene);
    }
    root.dataset.state = 'done';
  }, 250);
}

/** One frame of another scene, at its own size, read as PNG; the page's scene is drawn again
 * after. */
function drawVariant(text) {
  return atSceneSize((answer) => {
    const result = JSON.parse(answer);
    if (!result.ok) return Promise.reject(new Error(result.errors.map((e) => `${e.path}: ${e.message}`).join('; ')));
    drawNow();
    return canvasPng();
  }, text);
}

// ---------------------------------------------------------------- examples
function buildGallery() {
  const root = $('examples');
  let topic = null;
  const nodes = [];
  EXAMPLES.forEach((ex, i) => {
    if (ex.topic !== topic) {
      topic = ex.topic;
      const t = document.createElement('div');
      t.className = 'topic';
      t.textContent = topic;
      nodes.push(t);
    }
    const b = document.createElement('button');
    b.type = 'button';
    b.className = 'example';
    b.dataset.example = ex.id;
    b.append(`${i + 1}. ${ex.title}`);
    const small = document.createElement('small');
    small.textContent = ex.text;
    b.append(small);
    if (ex.note) {
      const note = document.createElement('small');
      note.className = 'note';
      note.textContent = ex.note;
      b.append(note);
    }
    b.addEventListener('click', () => openExample(ex.id));
    nodes.push(b);
  });
  root.replaceChildren(...nodes);
  const step = (d) => {
    const i = EXAMPLES.findIndex((e) => e.id === state.example);
    openExample(EXAMPLES[(i + d + EXAMPLES.length) % EXAMPLES.length].id);
  };
  $('example-prev').addEventListener('click', () => step(-1));
  $('example-next').addEventListener('click', () => step(1));
}

function openExample(id, { ask = true } = {}) {
  const ex = EXAMPLES.find((e) => e.id === id) || EXAMPLES[0];
  // An example replaces the scene: ask first when the scene holds edits (undo brings them back
  // too, and the autosave is the scene drawn).
  if (ask && dirty() && !window.confirm(`Replace your edited scene with the example “${ex.title}”? (Undo, Ctrl+Z, brings your scene back.)`)) return false;
  state.example = ex.id;
  state.labels = ex.labels || null;
  state.variants = ex.variants || null;
  if (!state.variants) showVariants();
  if (!frameMode) {
    $('example-note').textContent = ex.note || '';
    $('example-note').hidden = !ex.note;
  }
  if (load(ex.scene, { from: 'example' }) && location.hash) history.replaceState(null, '', location.pathname + location.search);
  for (const b of document.querySelectorAll('.example')) b.classList.toggle('current', b.dataset.example === ex.id);
  const i = EXAMPLES.indexOf(ex);
  const where = $('example-where');
  if (where) where.textContent = `${i + 1} / ${EXAMPLES.length}: ${ex.topic}`;
  if (!frameMode) $('view').scrollIntoView({ block: 'nearest' });
  return true;
}

// ---------------------------------------------------------------- share
async function updateShareLinks() {
  if (frameMode || !state.canonical) return;
  const canonical = state.canonical;
  const link = withView(await fragmentLink(canonical), state.view);
  if (canonical === state.canonical) $('share-fragment').value = link;
}

async function share() {
  selectTab('share');
  const status = $('share-status');
  status.textContent = 'storing…';
  try {
    const r = await fetch('/api/scenes', { method: 'POST', headers: { 'content-type': 'application/json' }, body: state.canonical });
    const body = await r.json().catch(() => ({}));
    if (!r.ok) throw new Error(body.error ? `${body.error}${(body.details || []).map((d) => `; ${d.path}: ${d.message}`).join('')}` : `HTTP ${r.status}`);
    const stored = new URL(body.url || `/s/${body.id}`, location.origin).href;
    const url = withView(stored, state.view);
    $('share-url').value = url;
    const frame = new URL(url);
    frame.searchParams.set('frame', '1');
    $('share-frame-url').value = withView(frame.href, state.view);
    const open = $('share-open');
    open.href = url;
    open.hidden = false;
    document.body.dataset.shared = body.id;
    status.textContent = `stored as ${body.id}`;
  } catch (e) {
    status.textContent = `Could not store the scene (${e.message}); the self-contained link below still works.`;
  }
  await updateShareLinks();
}

// ---------------------------------------------------------------- everyday
/** Downloads the frame as drawn, as a PNG named after the scene. */
async function savePng() {
  const blob = await captureFrame();
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  const name = (state.doc?.name || state.example || 'shadelab').replace(/[^A-Za-z0-9._-]+/g, '-').replace(/^-+|-+$/g, '') || 'shadelab';
  a.download = `${name}.png`;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10_000);
}

function toggleFullscreen() {
  if (document.fullscreenElement) return document.exitFullscreen();
  return $('canvas-slot').requestFullscreen?.().catch((e) => showBanner(`Fullscreen was refused: ${e.message}`, 'warn'));
}

async function copyLink(button) {
  const input = $(button.dataset.copy);
  if (!input.value) return;
  try {
    await navigator.clipboard.writeText(input.value);
  } catch {
    input.select();
    document.execCommand('copy');
  }
  button.textContent = 'copied';
  setTimeout(() => { button.textContent = 'copy'; }, 1500);
}

function resetCamera() {
  if (!state.doc || !state.initialCamera) return;
  state.doc.camera = JSON.parse(state.initialCamera);
  load(state.doc, { from: 'orbit' });
}

/** ← / → examples, F fullscreen, R reset the camera, Ctrl+Z / Ctrl+Shift+Z (Ctrl+Y) undo / redo —
 * not while typing in a field or an editor, whose own keys win. */
/**
 * The scene as the JSON view shows it: two-space indents, but an array of numbers, strings or
 * booleans on one line (`"position": [2, 2, 3]`, not one number a line) where it fits in 80
 * columns.
 */
function jsonText(doc) {
  const flat = (v) => Array.isArray(v) && v.every((x) => x === null || typeof x !== 'object');
  const write = (v, indent) => {
    if (flat(v)) {
      const line = `[${v.map((x) => JSON.stringify(x)).join(', ')}]`;
      if (indent.length + line.length <= 80) return line;
    }
    if (v === null || typeof v !== 'object') return JSON.stringify(v);
    const inner = `${indent}  `;
    if (Array.isArray(v)) {
      if (!v.length) return '[]';
      return `[\n${v.map((x) => inner + write(x, inner)).join(',\n')}\n${indent}]`;
    }
    const keys = Object.keys(v).filter((k) => v[k] !== undefined);
    if (!keys.length) return '{}';
    return `{\n${keys.map((k) => `${inner}${JSON.stringify(k)}: ${write(v[k], inner)}`).join(',\n')}\n${indent}}`;
  };
  return write(doc, '');
}

const HINTED_KEY = 'shadelab.hinted';
/** What to try, shown under the frame until the person says "got it" (once a browser). */
function setupFirstHint() {
  const hint = $('first-hint');
  if (!hint) return;
  let seen = false;
  try { seen = localStorage.getItem(HINTED_KEY) === '1'; } catch { /* storage off: show it */ }
  hint.hidden = seen;
  $('first-hint-close').addEventListener('click', () => {
    hint.hidden = true;
    try { localStorage.setItem(HINTED_KEY, '1'); } catch { /* the hint comes back next time */ }
  });
}

/** `1 pipeline`, `3 pipelines`. */
const plural = (n, word) => `${n} ${word}${n === 1 ? '' : 's'}`;
/** The sentence's first letter in capitals. */
const capitalised = (text) => text.charAt(0).toUpperCase() + text.slice(1);

/**
 * Whether a key event is typing: its path (through the editors' shadow roots, which retarget
 * `e.target` to the host element) passes a text field or an editor.
 */
function typing(e) {
  return e.composedPath().some((t) => t instanceof HTMLElement
    && (t.isContentEditable || /^(INPUT|TEXTAREA|SELECT)$/.test(t.tagName) || t.classList.contains('cm-editor')));
}

function shortcut(e) {
  if (typing(e)) return;
  const ctrl = e.ctrlKey || e.metaKey;
  const key = e.key.toLowerCase();
  let done = true;
  if (ctrl && key === 'z') undo(e.shiftKey ? 1 : -1);
  else if (ctrl && key === 'y') undo(1);
  else if (ctrl || e.altKey) done = false;
  else if (e.key === 'ArrowRight' || e.key === 'ArrowLeft') {
    const i = EXAMPLES.findIndex((x) => x.id === state.example);
    const d = e.key === 'ArrowRight' ? 1 : -1;
    openExample(EXAMPLES[(i + d + EXAMPLES.length) % EXAMPLES.length].id);
  } else if (key === 'f') toggleFullscreen();
  else if (key === 'r') resetCamera();
  else done = false;
  if (done) {
    e.preventDefault();
    // How many shortcuts the page has taken (the browser tests press keys in the editors and
    // check that none was).
    document.body.dataset.shortcuts = String(Number(document.body.dataset.shortcuts || 0) + 1);
  }
}

// ---------------------------------------------------------------- validate
/** Draws a frame and reads the canvas as PNG in the same task (before it is composited). */
function captureFrame() {
  return atSceneSize(() => {
    drawNow();
    return canvasPng();
  });
}

// ---------------------------------------------------------------- tabs
function selectTab(name) {
  for (const b of document.querySelectorAll('#tabs button')) b.setAttribute('aria-selected', String(b.dataset.tab === name));
  for (const t of document.querySelectorAll('.tab')) t.hidden = t.id !== `tab-${name}`;
  if (name === 'json' && state.json && state.doc) state.json.setText(jsonText(state.doc));
}

// ---------------------------------------------------------------- start
/** wgpu reports WebGPU adapters by their (often empty) description: ask the browser too. */
async function describeWebGpuAdapter(fallback) {
  try {
    const info = (await navigator.gpu.requestAdapter())?.info;
    const parts = [info?.vendor, info?.architecture, info?.device, info?.description].filter(Boolean);
    const kind = /\((\w+)\)$/.exec(fallback)?.[1];
    return parts.length ? `${parts.join(' ')}${kind ? ` (${kind})` : ''}` : fallback;
  } catch {
    return fallback;
  }
}

/**
 * The first scene: a stored one (`/s/{id}`), a link's (`#scene=`), `?example=`, the autosaved
 * scene, else the default example. A link that cannot be opened — an unknown id, a damaged
 * fragment, an unknown example — opens the default scene with a warning saying why.
 */
async function initialScene() {
  const fallback = (warning) => ({ example: DEFAULT_EXAMPLE, warning });
  if (storedId) {
    const r = await fetch(`/api/scenes/${encodeURIComponent(storedId)}`).catch(() => null);
    if (r?.ok) return { text: await r.text(), from: 'link' };
    return fallback(r?.status === 404 || r?.status === 400
      ? `No stored scene has the id “${storedId}”; the default scene is shown instead.`
      : `The stored scene “${storedId}” could not be fetched (${r ? `HTTP ${r.status}` : 'no answer'}); the default scene is shown instead.`);
  }
  const payload = payloadOf(location.hash);
  if (payload) {
    try {
      return { text: await decodeScene(payload), from: 'link', damaged: 'The scene in the link is not a valid scene' };
    } catch (e) {
      return fallback(`${capitalised(e.message ?? String(e))}; the default scene is shown instead.`);
    }
  }
  const asked = params.get('example');
  if (asked && !EXAMPLES.some((e) => e.id === asked)) return fallback(`There is no example “${asked}”; the default scene is shown instead.`);
  if (asked) return { example: asked };
  const saved = autosaved();
  if (saved) return { text: saved, from: 'restore', restored: true };
  return { example: DEFAULT_EXAMPLE };
}

/** The autosaved scene, if any: when a link or an example opens instead of it, it is put one
 * undo behind the scene opened, so that following a link never loses the work. */

// ---------------------------------------------------------------- what the frame shows
/** The frame's toggles (view.js): each draws the scene again with the view changed; the
 * address keeps `?view=` so that a reload or a copied address shows the same. */
function setupViewToggles() {
  if (askedView.unknown.length) showBanner(`The link's view=${params.get('view')} names ${askedView.unknown.map((w) => `“${w}”`).join(', ')}, which is not one of ${[...OVERLAYS, ...TERMS.map((t) => `-${t}`)].join(', ')}; ignored.`, 'warn');
  for (const box of document.querySelectorAll('#view-toggles input[data-view]')) {
    box.checked = state.view[box.dataset.view];
    box.addEventListener('change', () => {
      state.view[box.dataset.view] = box.checked;
      applyView(state.pg, state.view);
      document.body.dataset.view = viewText(state.view);
      history.replaceState(null, '', withView(location.href, state.view));
      if (state.loaded) {
        const result = JSON.parse(state.pg.set_scene(state.loaded));
        if (result.ok) state.drawn = result.drawn || result.canonical;
      }
      state.needsRender = true;
      updateShareLinks();
    });
  }
}

async function main() {
  const canvas = $('view');
  if (frameMode) document.body.classList.add('frame');
  else $('canvas-slot').append(canvas);
  await init();
  wasm.set_event_handler(onWasmEvent);
  // WebGL reports a lost context on the canvas, not through wgpu's device-lost callback.
  canvas.addEventListener('webglcontextlost', (e) => { e.preventDefault(); crash('The WebGL context was lost (the GPU was reset or the tab used too much GPU memory).'); });
  // Only the build renderer.js chose may open WebGPU: where the browser offered no adapter, wgpu
  // is not sent to ask again (each refused request is a console warning of the browser's).
  const allowWebGpu = build === 'webgpu';
  // The server's picture first (static/first-picture.js): the device's set-up blocks the page.
  await Promise.race([firstPicture, new Promise((resolve) => setTimeout(resolve, 1000))]);
  try {
    state.pg = await wasm.Playground.create(canvas, allowWebGpu);
  } catch (e) {
    // The browser offered a WebGPU adapter but no device: the WebGL2 build instead (one reload).
    if (build === 'webgpu' && !params.has('backend')) {
      console.warn('WebGPU failed; reloading with the WebGL2 build:', e);
      const url = new URL(location.href);
      url.searchParams.set('backend', 'webgl');
      location.replace(url);
      return;
    }
    throw e;
  }
  // The WebGL2 path draws into the canvas's own framebuffer, bottom row first: shown flipped.
  canvas.classList.toggle('flipped', state.pg.flipped());
  const backend = state.pg.backend();
  document.body.dataset.backend = backend;
  applyView(state.pg, state.view);
  document.body.dataset.view = viewText(state.view);
  window.shadelab = api;
  if (!frameMode) {
    const badge = $('backend');
    const adapter = backend === 'WebGPU' ? await describeWebGpuAdapter(state.pg.adapter()) : state.pg.adapter();
    badge.textContent = `${backend} · ${adapter}`;
    badge.title = `${backend}; adapter: ${adapter}; canvas format ${state.pg.format()}; ${state.pg.timestamps() ? 'GPU timestamps' : 'no GPU timestamps (CPU-side timing)'}; the ${build === 'webgpu' ? 'WebGPU' : 'WebGL2'} build of the renderer`;
    document.body.dataset.build = build;
    badge.classList.toggle('webgl', backend !== 'WebGPU');
    $('version').textContent = `shadelab ${wasm.version()}`;
    $('live').checked = state.live;
    $('live').addEventListener('change', () => { state.live = $('live').checked; state.needsRender = true; });
    for (const b of document.querySelectorAll('#tabs button')) b.addEventListener('click', () => selectTab(b.dataset.tab));
    $('share-button').addEventListener('click', share);
    $('share-store').addEventListener('click', share);
    $('validate-button').addEventListener('click', () => validate({ capture: captureFrame, selectTab }));
    setupFirstHint();
    setupViewToggles();
    $('undo').addEventListener('click', () => undo(-1));
    $('redo').addEventListener('click', () => undo(1));
    $('save-png').addEventListener('click', savePng);
    $('fullscreen').addEventListener('click', toggleFullscreen);
    for (const b of document.querySelectorAll('button.copy')) b.addEventListener('click', () => copyLink(b));
    document.addEventListener('keydown', shortcut);
    $('validate-run').addEventListener('click', () => validate({ capture: captureFrame, selectTab }));
    setupOrbit(canvas, scheduleLoad);
    setupDrop(load);
    // The canvas has the display's pixels, not the scene's (fitCanvas): the explanation maps a
    // click to the scene's pixel and reads the GPU's value from a frame at the scene's size.
    setupExplain({ canvas, scene: () => state.drawn || state.canonical, size: () => state.doc.image, atSceneSize: (fn) => atSceneSize(fn), draw: drawNow, flipped: () => state.pg.flipped() });
    let fitting = 0;
    const refit = () => { cancelAnimationFrame(fitting); fitting = requestAnimationFrame(() => { fitCanvas(); showLabels(); }); };
    new ResizeObserver(refit).observe($('canvas-slot'));
    window.addEventListener('resize', refit);
    document.addEventListener('fullscreenchange', refit);
    buildGallery();
    buildLegend();
    fetch('/tolerance.json').then((r) => r.json()).then((t) => {
      state.tolerance = t;
      $('tolerance').textContent = `Tolerance: FLIP mean ≤ ${t.tolerance.flip_mean}, mean difference ≤ ${t.tolerance.mean_abs} and at most ${t.tolerance.pct_over_2}% of pixels off by more than 2/255 — ${t.why}. With maps or an environment: FLIP mean ≤ ${t.textured.flip_mean}, mean difference ≤ ${t.textured.mean_abs}, at most ${t.textured.pct_over_2}% — ${t.textured_why}.`;
    }).catch(() => {});
    window.addEventListener('hashchange', async () => {
      const payload = payloadOf(location.hash);
      if (payload) load(await decodeScene(payload), { from: 'link' });
    });
    setInterval(updateStats, 500);
  }
  const first = await initialScene();
  const saved = first.restored ? null : autosaved();
  if (saved) {
    state.history = [saved];
    state.historyAt = 0;
  }
  let ok = first.example ? (openExample(first.example, { ask: false }), state.doc != null) : load(first.text, { from: first.from });
  if (!ok && first.text) {
    // A link that decodes but does not parse, or an autosave from another version: the
    // errors are listed; the default scene is drawn.
    first.warning = first.restored
      ? 'The autosaved scene could not be opened (see the errors); the default scene is shown instead.'
      : `${first.damaged} (see the errors); the default scene is shown instead.`;
    openExample(DEFAULT_EXAMPLE, { ask: false });
    ok = state.doc != null;
  }
  if (!ok) throw new Error('the default scene did not load');
  if (first.warning) {
    // An embed shows no frame in its place, so it does not say the default scene is shown.
    showBanner(frameMode ? first.warning.replace(/[;,]? ?(\(see the errors\); )?the default scene is shown instead\.$/, '.') : first.warning, 'warn');
    document.body.dataset.fallback = 'default';
    if (frameMode) {
      // Nothing of the asked scene to embed: the one line, no frame.
      $('view').hidden = true;
      document.body.dataset.state = 'error';
      return;
    }
  }
  if (first.restored) showBanner('Your last scene was restored (autosaved in this browser). Pick an example or press Ctrl+Z to go back from later edits.', 'warn');
  if (frameMode) {
    canvas.style.width = `${state.doc.image.width}px`;
    canvas.style.height = `${state.doc.image.height}px`;
  } else {
    await setupEditors();
    await setupLabTabs();
  }
  drawNow();
  requestAnimationFrame(frame);
  // Ready once the first frame has been presented: two animation frames after drawing it.
  requestAnimationFrame(() => requestAnimationFrame(() => {
    if (!state.crashed) document.body.dataset.state = 'ready';
  }));
}

// ---------------------------------------------------------------- lab tab, compare view
/** How the frame times are taken on this page, in words. */
function timingSource() {
  if (state.pg.timestamps()) return 'GPU timestamps, and frames synchronised by a one-pixel readback';
  return 'frames synchronised by a one-pixel readback; this adapter has no GPU timestamps';
}

async function setupLabTabs() {
  const [{ setupLab }, { setupCompare }] = await Promise.all([import('/lab.js'), import('/compare.js')]);
  const probe = Object.assign(document.createElement('canvas'), { width: 1, height: 1 }).getContext('2d', { willReadFrequently: true });
  const ctx = {
    canvas: $('view'),
    /** The frame as PNG, top row first (`canvasPng`), read now. */
    png: () => canvasPng(),
    pg: () => state.pg,
    probe: () => probe,
    /** The scene as drawn (a custom shader that did not validate is not what is on screen). */
    scene: () => (state.drawn ? JSON.parse(state.drawn) : null),
    backend: () => state.pg.backend(),
    timing: timingSource,
    /** The Lab and the compare view draw their variants at the scene's size. */
    pause(on) {
      state.paused = on;
      state.pg.set_display_scale(on ? 1 : state.displayScale);
      // Their frames are measured: without the view's lines (its terms are in the scene drawn).
      applyView(state.pg, state.view, { overlay: !on });
    },
    /** Hands the page's own scene back to the renderer and draws it. */
    restore() {
      state.pg.set_display_scale(state.paused ? 1 : state.displayScale);
      applyView(state.pg, state.view, { overlay: !state.paused });
      if (state.drawn) state.pg.set_scene(state.drawn);
      state.needsRender = true;
      drawNow();
    },
  };
  state.lab = setupLab(ctx);
  state.compare = setupCompare(ctx);
}

// What the browser tests (and a curious person at the console) can use.
const api = {
  get backend() { return state.pg?.backend(); },
  get adapter() { return state.pg?.adapter(); },
  canonical: () => state.canonical,
  frames: () => state.frames,
  load: (json) => load(json, { from: 'code' }),
  example: (id) => openExample(id),
  undo: () => undo(-1),
  redo: () => undo(1),
  dirty: () => dirty(),
  setLive(on) { state.live = on; if (!frameMode) $('live').checked = on; },
  renderNow: () => drawNow(),
  /** The canvas as drawn now, read as stored (`raw`) and top row first (`upright`), as PNG
   * base64 (the browser tests compare both with what the page shows). */
  async canvasReads() {
    drawNow();
    const canvas = $('view');
    const [raw, up] = [pngOf(copyOf(canvas)), pngOf(upright(canvas))];
    const base64 = async (blob) => bytesToBase64(new Uint8Array(await (await blob).arrayBuffer()));
    return { flipped: state.pg.flipped(), shownFlipped: canvas.classList.contains('flipped'), raw: await base64(raw), upright: await base64(up) };
  },
  shaderText: () => state.wgsl?.text() ?? wasm.phong_wgsl(),
  setShaderText: (text) => state.wgsl.replaceAsUser(text),
  setJsonText: (text) => state.json.replaceAsUser(text),
  shaderLintCount: () => state.wgsl.diagnosticCount(),
  /** The JSON editor's marks (path, line) and how many the editor shows. */
  jsonMarks: () => ({ marks: state.jsonMarks || [], shown: state.json.diagnosticCount(), text: state.json.text() }),
  /** The canvas's size, its CSS size and the device pixel ratio. */
  canvasSize() {
    const c = $('view');
    const r = c.getBoundingClientRect();
    return { width: c.width, height: c.height, cssWidth: r.width, cssHeight: r.height, left: r.left, top: r.top, right: r.right, bottom: r.bottom, dpr: window.devicePixelRatio, viewport: [window.innerWidth, window.innerHeight], scale: state.displayScale };
  },
  /** The frame as Validate and Save PNG read it, as PNG base64. */
  capturedPng: async () => bytesToBase64(new Uint8Array(await (await captureFrame()).arrayBuffer())),
  /** The frame as Validate and Save PNG read it: its PNG's width and height. */
  async capturedSize() {
    const bitmap = await createImageBitmap(await captureFrame());
    return [bitmap.width, bitmap.height];
  },
  bounds: () => JSON.parse(state.pg.bounds()),
  focusJson: () => state.json.view.focus(),
  /** The variants' frames as drawn below the frame, as base64 PNG. */
  variantPngs: () => Promise.all((state.variantBlobs || []).map(async (b) => bytesToBase64(new Uint8Array(await b.arrayBuffer())))),
  /** The shader diagnostics, with where the editor puts them (line, UTF-16 column). */
  shaderDiagnostics: () => (state.shaderErrors || []).map((d) => ({
    ...d,
    editorLine: state.wgsl.lineAt(d.from),
    editorColumn: d.from - state.wgsl.lineStart(d.from) + 1,
  })),
  runSweep: () => state.lab.runSweep(),
  cancelSweep: () => state.lab.cancelSweep(),
  sweepRows: () => state.lab.sweepRows(),
  /** The last sweep's timing: every round's order, the seed, the kept rounds, the A/A control. */
  sweepTiming: () => state.lab.sweepTiming(),
  /** The last sweep chart's request (rows with intervals, budget) and whether the server took the intervals. */
  sweepChart: () => state.lab.sweepChart(),
  compareMethods: () => state.compare.compareMethods(),
  debugPanic: () => wasm.debug_panic(),
  debugLoseDevice: () => state.pg.debug_lose_device(),
};

main().catch((e) => {
  console.warn('shadelab failed to start:', e);
  document.body.dataset.state = 'error';
  showBanner(`The playground could not start: ${e.message ?? e}`);
});
