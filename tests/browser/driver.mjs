// Drives Debian's Chromium (through playwright-core; no browser is downloaded) against a
// running shadelab server and records what it sees; tests/browser.rs runs this and judges.
//
//   node tests/browser/driver.mjs --base http://127.0.0.1:PORT --out DIR --path webgpu|webgl
//
// Writes DIR/report-PATH.json and the captured frames DIR/NAME-PATH.png. It asserts nothing
// itself: every observation goes into the report, so the Rust side can state each tolerance
// and compare images with the project's one metrics implementation.

import { fileURLToPath } from 'node:url';
import { deflateRawSync } from 'node:zlib';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

import { arg, chromium, executablePath, flags as pathFlags } from '../../web/chromium.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const base = arg('base');
const out = arg('out');
const which = arg('path', 'webgpu');
const only = arg('only', '');
if (!base || !out) {
  console.error('usage: driver.mjs --base URL --out DIR --path webgpu|webgl');
  process.exit(2);
}
fs.mkdirSync(out, { recursive: true });

// The path's flags (web/chromium.mjs): WebGPU on SwiftShader, or none, where the page falls
// back to WebGL2.
const flags = pathFlags[which];
if (!flags) {
  console.error(`--path must be webgpu or webgl, not ${which}`);
  process.exit(2);
}

const report = { path: which, flags, checks: {} };
const started = Date.now();
const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'shadelab-chromium-'));
const context = await chromium.launchPersistentContext(userDataDir, {
  executablePath,
  args: flags,
  headless: true,
  viewport: { width: 1280, height: 900 },
  deviceScaleFactor: 1,
});

/** A page that records its console errors and uncaught exceptions. The playground autosaves
 * to localStorage, which this persistent context keeps: every page starts with it cleared
 * (so `/` shows the default scene) unless `keepStorage`. */
async function open(url, { waitReady = true, keepStorage = false, before = null } = {}) {
  if (!keepStorage) {
    // On a page of its own: its navigation (and Chromium's favicon request for a JSON
    // document) is not the checked page's.
    const scratch = await context.newPage();
    await scratch.goto(`${base}/tolerance.json`);
    await scratch.evaluate(() => localStorage.clear());
    await scratch.close();
  }
  const page = await context.newPage();
  const errors = [];
  const warnings = [];
  // Every console message, of every type (the console check reads the information too).
  const messages = [];
  page.on('console', (m) => {
    messages.push({ type: m.type(), text: m.text() });
    if (m.type() === 'error') errors.push(m.text());
    if (m.type() === 'warning') warnings.push(m.text());
  });
  page.on('pageerror', (e) => errors.push(`uncaught: ${e.message}`));
  if (before) await before(page);
  await page.goto(url);
  if (waitReady) {
    await page.waitForFunction(() => document.body.dataset.state !== 'loading', null, { timeout: 60_000 });
  }
  const state = await page.evaluate(() => document.body.dataset.state);
  return { page, errors, warnings, messages, state };
}

const afterFrames = (page, n) => page.waitForFunction((k) => Number(document.body.dataset.frames || 0) >= k, n, { timeout: 30_000 });
// Two animation frames: the last drawn frame has been presented and composited.
const settle = (page) => page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));

/** The point-phong scene with its Shader tab open: the page, its errors, and the editor's text. */
async function openShaderTab() {
  const { page, errors } = await open(`${base}/?live=0#scene=${fragment(sceneText('point-phong'))}`);
  await settle(page);
  await page.click('#tabs [data-tab="shader"]');
  await page.waitForFunction(() => window.shadelab.shaderText(), null, { timeout: 10_000 });
  return { page, errors, original: await page.evaluate(() => window.shadelab.shaderText()) };
}
const frames = (page) => page.evaluate(() => Number(document.body.dataset.frames || 0));
const fragment = (json) => deflateRawSync(Buffer.from(json)).toString('base64url');
const banner = (page) => page.evaluate(() => { const b = document.getElementById('banner'); return b && !b.hidden ? b.textContent : ''; });

async function check(name, fn) {
  if (only && !only.split(',').includes(name)) return;
  const t0 = Date.now();
  try {
    report.checks[name] = { ok: true, ...(await fn()) };
  } catch (e) {
    report.checks[name] = { ok: false, error: String(e.stack || e) };
  }
  report.checks[name].ms = Date.now() - t0;
}

async function post(route, body) {
  const r = await fetch(new URL(route, base), { method: 'POST', headers: { 'content-type': 'application/json' }, body });
  const text = await r.text();
  if (!r.ok) throw new Error(`POST ${route}: HTTP ${r.status}: ${text.slice(0, 400)}`);
  return JSON.parse(text);
}

const scenesDir = arg('scenes', path.join(here, 'scenes'));
const sceneNames = fs.readdirSync(scenesDir).filter((f) => f.endsWith('.json')).map((f) => f.slice(0, -5)).sort();
const sceneText = (n) => fs.readFileSync(path.join(scenesDir, `${n}.json`), 'utf8');

// 1. The playground loads without console errors, on the expected backend.
await check('load', async () => {
  const { page, errors, warnings, state } = await open(`${base}/?live=0`);
  const info = await page.evaluate(() => ({
    backend: document.body.dataset.backend,
    build: document.body.dataset.build,
    // Which renderer builds the page fetched (docs/performance.md#two-builds).
    wasm: performance.getEntriesByType('resource').map((e) => new URL(e.name).pathname).filter((p) => p.endsWith('.wasm')),
    badge: document.getElementById('backend').textContent,
    stats: document.getElementById('stats').textContent,
    frames: Number(document.body.dataset.frames || 0),
    banner: document.getElementById('banner').hidden ? '' : document.getElementById('banner').textContent,
  }));
  await page.screenshot({ path: path.join(out, `page-${which}.png`) });
  await page.close();
  return { state, errors, warnings, ...info };
});

// 2. Each test scene's frame (/s/{id}?frame=1), captured for comparison with /api/render.
await check('frames', async () => {
  const result = {};
  for (const name of sceneNames) {
    const json = sceneText(name);
    const stored = await post('/api/scenes', json);
    const { page, errors, state } = await open(`${base}/s/${stored.id}?frame=1`);
    const info = await page.evaluate(() => {
      const c = document.getElementById('view');
      const r = c.getBoundingClientRect();
      const visible = [...document.body.querySelectorAll('*')].filter((e) => e !== c && e.offsetParent !== null && e.getClientRects().length > 0).map((e) => e.id || e.tagName);
      return { width: c.width, height: c.height, cssWidth: r.width, cssHeight: r.height, left: r.left, top: r.top, visible, message: document.getElementById('frame-message').hidden ? '' : document.getElementById('frame-message').textContent };
    });
    await settle(page);
    const file = path.join(out, `${name}-${which}.png`);
    await page.screenshot({ path: file, clip: { x: 0, y: 0, width: info.width, height: info.height } });
    // The canvas read as stored and as the page's readers read it (the WebGL2 path stores the
    // frame bottom row first), beside what the page shows (the screenshot).
    const reads = await page.evaluate(() => window.shadelab.canvasReads());
    const raw = path.join(out, `${name}-${which}-stored.png`);
    const upright = path.join(out, `${name}-${which}-upright.png`);
    fs.writeFileSync(raw, Buffer.from(reads.raw, 'base64'));
    fs.writeFileSync(upright, Buffer.from(reads.upright, 'base64'));
    result[name] = { id: stored.id, file, state, errors, ...info, canvas: { flipped: reads.flipped, shownFlipped: reads.shownFlipped, raw, upright } };
    await page.close();
  }
  return { scenes: result };
});

// 3. Changing a light in the panels changes the frame.
await check('ui-light', async () => {
  const json = sceneText('point-phong');
  const { page, errors } = await open(`${base}/?live=0#scene=${fragment(json)}`);
  await settle(page);
  const canvas = page.locator('#view');
  const before = path.join(out, `ui-before-${which}.png`);
  const after = path.join(out, `ui-after-${which}.png`);
  await canvas.screenshot({ path: before });
  const n = await frames(page);
  const input = page.locator('[data-path="lights[0].position[0]"]');
  await input.fill('-2.5');
  const colour = page.locator('[data-path="lights[0].diffuse[1]"]');
  await colour.fill('0.2');
  await afterFrames(page, n + 1);
  await page.waitForFunction(() => JSON.parse(window.shadelab.canonical()).lights[0].diffuse[1] === 0.2, null, { timeout: 10_000 });
  await afterFrames(page, (await frames(page)));
  await settle(page);
  await canvas.screenshot({ path: after });
  const scene = JSON.parse(await page.evaluate(() => window.shadelab.canonical()));
  // Orbit: a horizontal drag on the canvas turns the eye around the target; the wheel zooms.
  const box = await canvas.boundingBox();
  const eyeBefore = scene.camera.eye;
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2 + 80, box.y + box.height / 2, { steps: 4 });
  await page.mouse.up();
  await page.waitForFunction((e) => JSON.stringify(JSON.parse(window.shadelab.canonical()).camera.eye) !== JSON.stringify(e), eyeBefore, { timeout: 10_000 });
  const orbited = JSON.parse(await page.evaluate(() => window.shadelab.canonical())).camera;
  await page.mouse.wheel(0, 300);
  await page.waitForFunction((e) => JSON.stringify(JSON.parse(window.shadelab.canonical()).camera.eye) !== JSON.stringify(e), orbited.eye, { timeout: 10_000 });
  const zoomed = JSON.parse(await page.evaluate(() => window.shadelab.canonical())).camera;
  await page.close();
  return { before, after, errors, light: scene.lights[0], camera: { before: scene.camera, orbited, zoomed } };
});

// 4. Share: the stored link and the #scene= link both restore the identical scene.
await check('share', async () => {
  const json = sceneText('three-types-blinn');
  const { page, errors } = await open(`${base}/?live=0#scene=${fragment(json)}`);
  const original = await page.evaluate(() => window.shadelab.canonical());
  await page.click('#share-button');
  await page.waitForFunction(() => document.body.dataset.shared, null, { timeout: 20_000 });
  await page.waitForFunction(() => document.getElementById('share-fragment').value.includes('#scene='), null, { timeout: 10_000 });
  const storedUrl = await page.inputValue('#share-url');
  const fragmentUrl = await page.inputValue('#share-fragment');
  await page.close();
  const restore = async (url) => {
    const p = await open(url.replace(/^https?:\/\/[^/]+/, base) + (url.includes('#') ? '' : '?live=0'));
    const canonical = await p.page.evaluate(() => window.shadelab.canonical());
    await p.page.close();
    return { url, canonical, errors: p.errors, state: p.state };
  };
  return { original, stored: await restore(storedUrl), fragment: await restore(fragmentUrl), errors };
});

// 5. Invalid WGSL: a diagnostic at the right line (and column, through a non-ASCII character),
// and the last good frame stays.
await check('wgsl', async () => {
  const { page, errors, original } = await openShaderTab();
  const lines = original.split('\n');
  // A constant with no value, before `fn fs_main(`, after a comment holding non-ASCII
  // characters: naga points at the `;`, where UTF-8 byte and UTF-16 columns differ.
  const at = lines.findIndex((l) => l.includes('fn fs_main('));
  const brokenLine = '/* é→ */ const broken: f32 = ;';
  lines.splice(at, 0, brokenLine);
  const broken = lines.join('\n');
  const expectedLine = at + 1;
  // The column of `;` after `= `, in UTF-8 bytes and in UTF-16 code units.
  const cut = brokenLine.indexOf('= ;') + 2;
  const expectedByteColumn = Buffer.byteLength(brokenLine.slice(0, cut)) + 1;
  const expectedUtf16Column = cut + 1;
  const canvas = page.locator('#view');
  const before = path.join(out, `wgsl-before-${which}.png`);
  const after = path.join(out, `wgsl-after-${which}.png`);
  await canvas.screenshot({ path: before });
  await page.evaluate((text) => window.shadelab.setShaderText(text), broken);
  await page.waitForSelector('#shader-errors li', { timeout: 20_000 });
  const diagnostics = await page.evaluate(() => window.shadelab.shaderDiagnostics());
  const listed = await page.$$eval('#shader-errors li', (lis) => lis.map((li) => ({ line: Number(li.dataset.line), column: Number(li.dataset.column), text: li.textContent })));
  const lintMarks = await page.evaluate(() => window.shadelab.shaderLintCount());
  // Issue 24, item 6: the first error is in view, marked in the gutter beside its line (the
  // editor's first line, far above it, is out of view: the page scrolled to it).
  await settle(page);
  const inView = await page.evaluate(() => {
    const root = document.getElementById('wgsl-editor').shadowRoot || document.getElementById('wgsl-editor');
    const visible = (el) => { if (!el) return false; const r = el.getBoundingClientRect(); return r.height > 0 && r.bottom > 0 && r.top < window.innerHeight; };
    const lines = [...root.querySelectorAll('.cm-line')];
    return {
      range: visible(root.querySelector('.cm-lintRange-error')),
      marker: visible(root.querySelector('.cm-lint-marker-error')),
      firstLine: visible(lines.find((l) => l.textContent.startsWith("// shadelab's lighting shader"))),
    };
  });
  await page.evaluate(() => window.shadelab.renderNow());
  await settle(page);
  await canvas.screenshot({ path: after });
  const status = await page.textContent('#shader-status');
  await page.close();
  return { expectedLine, expectedByteColumn, expectedUtf16Column, diagnostics, listed, lintMarks, inView, status, before, after, errors };
});

// Real key presses in both editors type what was pressed, every shortcut key included, and
// fire no shortcut; the same keys on the frame do (the control).
await check('typing', async () => {
  const { page, errors } = await open(`${base}/?live=0#scene=${fragment(sceneText('point-phong'))}`);
  await settle(page);
  // → on the frame replaces the edited scene with an example: it asks first; yes.
  page.on('dialog', (d) => d.accept());
  const shortcuts = () => page.evaluate(() => Number(document.body.dataset.shortcuts || 0));
  const name = () => page.evaluate(() => JSON.parse(window.shadelab.canonical()).name);
  const nameBefore = await name();
  const typeInto = async (selector, text) => {
    await page.click(`${selector} .cm-content`);
    await page.keyboard.press('Control+End');
    await page.keyboard.type(text);
    // The arrows move the caret (there and back) rather than switching the example.
    await page.keyboard.press('ArrowLeft');
    await page.keyboard.press('ArrowRight');
    await page.keyboard.type(' r');
  };
  const wgslTyped = '\n// fn f32 for return false: vec3<f32>(1.0, 0.0, 0.0)); color fr';
  await page.click('#tabs [data-tab="shader"]');
  await page.waitForSelector('#wgsl-editor .cm-content');
  const shortcutsBefore = await shortcuts();
  await typeInto('#wgsl-editor', wgslTyped);
  const wgsl = await page.evaluate(() => window.shadelab.shaderText());
  const jsonTyped = ' fr false';
  await page.click('#tabs [data-tab="json"]');
  await page.waitForSelector('#json-editor .cm-content');
  await typeInto('#json-editor', jsonTyped);
  const json = await page.evaluate(() => window.shadelab.jsonMarks().text);
  const fullscreenInEditors = await page.evaluate(() => document.fullscreenElement?.id || '');
  const shortcutsInEditors = (await shortcuts()) - shortcutsBefore;
  const nameAfterEditors = await name();
  // The control: the same keys with the frame focused are the page's shortcuts.
  await page.click('#view');
  const controlBefore = await shortcuts();
  await page.keyboard.press('r');
  await page.keyboard.press('ArrowRight');
  const nameAfterControl = await name();
  await page.keyboard.press('ArrowLeft');
  const shortcutsOnFrame = (await shortcuts()) - controlBefore;
  await page.close();
  return {
    wgslTyped: `${wgslTyped} r`, wgslEnd: wgsl.slice(-(wgslTyped.length + 2)),
    jsonTyped: `${jsonTyped} r`, jsonEnd: json.slice(-(jsonTyped.length + 2)),
    shortcutsInEditors, fullscreenInEditors, nameBefore, nameAfterEditors, nameAfterControl, shortcutsOnFrame, errors,
  };
});

// Issue 24, item 9: what the frame shows besides the scene, toggled by clicks on its
// checkboxes — the lights' markers, the wireframe, the normals (on the frame, not in what
// Validate reads), and the Phong terms (in both: Validate compares like with like) — and kept
// in the address and the share link, which reopens the same view.
const VIEW_SCENE = {
  name: 'view check',
  // Large enough that the two rasterisers' silhouette pixels weigh in the mean as they do in
  // the other test scenes (at 160 × 120 they alone took the mean to 0.040).
  image: { width: 320, height: 240, background: [0.55, 0.6, 0.65] },
  camera: { eye: [1.3, 0.9, 3.1], target: [0, 0, 0] },
  ambient: [0.2, 0.2, 0.2],
  lights: [{ type: 'point', position: [1.05, 0.75, 1.55], diffuse: [1, 1, 1], specular: [1, 1, 1] }],
  objects: [{ mesh: { sphere: { segments: 24, rings: 12 } }, shading: 'phong', material: { kd: [0.8, 0.5, 0.3], ks: [0.8, 0.8, 0.8], shininess: 40 } }],
};
await check('view', async () => {
  const json = JSON.stringify(VIEW_SCENE);
  const { page, errors } = await open(`${base}/?live=0#scene=${fragment(json)}`);
  await settle(page);
  const files = {};
  const save = async (name, base64) => {
    const file = path.join(out, `view-${name}-${which}.png`);
    fs.writeFileSync(file, Buffer.from(base64, 'base64'));
    files[name] = file;
  };
  const canvas = async (name) => {
    await settle(page);
    await save(`canvas-${name}`, (await page.evaluate(() => window.shadelab.canvasReads())).upright);
  };
  const captured = async (name) => save(`captured-${name}`, await page.evaluate(() => window.shadelab.capturedPng()));
  const toggle = async (name) => { await page.click(`#view-toggles input[data-view="${name}"]`); await settle(page); };
  const inView = await page.$eval('#view-toggles', (el) => { const r = el.getBoundingClientRect(); return r.height > 0 && r.top >= 0 && r.bottom <= window.innerHeight; });
  await canvas('plain');
  await captured('plain');
  await toggle('lights');
  await canvas('lights');
  await toggle('wireframe');
  await canvas('lights-wireframe');
  await captured('lights-wireframe');
  await toggle('lights');
  await toggle('wireframe');
  await toggle('normals');
  await canvas('normals');
  await toggle('normals');
  await canvas('plain-again');
  await toggle('specular');
  await canvas('no-specular');
  await captured('no-specular');
  // The server's render of the scene with every light's L_s at 0: what the frame should be.
  const dark = structuredClone(VIEW_SCENE);
  for (const l of dark.lights) l.specular = [0, 0, 0];
  const r = await fetch(new URL('/api/render', base), { method: 'POST', headers: { 'content-type': 'application/json' }, body: JSON.stringify(dark) });
  if (!r.ok) throw new Error(`POST /api/render: HTTP ${r.status}`);
  files['server-no-specular'] = path.join(out, `view-server-no-specular-${which}.png`);
  fs.writeFileSync(files['server-no-specular'], Buffer.from(await r.arrayBuffer()));
  await toggle('lights');
  const address = await page.evaluate(() => location.href);
  const dataView = await page.evaluate(() => document.body.dataset.view);
  await page.waitForFunction(() => document.getElementById('share-fragment').value.includes('view='), null, { timeout: 10_000 });
  const shareLink = await page.$eval('#share-fragment', (el) => el.value);
  await canvas('lights-no-specular');
  const size = await page.evaluate(() => window.shadelab.canvasSize());
  await page.close();
  // The share link reopens the same view, its boxes ticked as they were.
  const again = await open(shareLink.replace(/^https?:\/\/[^/]+/, base));
  await settle(again.page);
  const reopened = await again.page.evaluate(() => ({
    view: document.body.dataset.view,
    boxes: Object.fromEntries([...document.querySelectorAll('#view-toggles input[data-view]')].map((b) => [b.dataset.view, b.checked])),
  }));
  await save('canvas-reopened', (await again.page.evaluate(() => window.shadelab.canvasReads())).upright);
  errors.push(...again.errors);
  await again.page.close();
  // A view word that names nothing is said, not ignored silently.
  const bad = await open(`${base}/?live=0&view=lights,sparkles#scene=${fragment(json)}`);
  const badBanner = await banner(bad.page);
  const badView = await bad.page.evaluate(() => document.body.dataset.view);
  await bad.page.close();
  return { files, inView, address, dataView, shareLink, reopened, size, badBanner, badView, scene: VIEW_SCENE, errors };
});

// Issue 24, item 8: a newcomer is told once what to try, in view under the frame; "got it"
// hides it for good (a reload keeps it hidden; a browser with nothing stored shows it, the
// control). The Validate tab leads with one plain sentence, the measurement's details folded.
await check('first-screen', async () => {
  const inViewport = (page, sel) => page.$eval(sel, (el) => { const r = el.getBoundingClientRect(); return !el.hidden && r.height > 0 && r.top >= 0 && r.bottom <= window.innerHeight; });
  const first = await open(`${base}/?live=0`);
  const shown = await inViewport(first.page, '#first-hint');
  const text = await first.page.textContent('#first-hint');
  await first.page.click('#first-hint-close');
  const afterClose = await first.page.isVisible('#first-hint');
  await first.page.click('#tabs [data-tab="validate"]');
  const validate = await first.page.evaluate(() => ({
    lead: document.getElementById('validate-lead').textContent,
    leadFirst: document.querySelector('#tab-validate > *:not([hidden])')?.id === 'validate-lead',
    detailsOpen: document.getElementById('validate-how').open,
    toleranceShown: document.getElementById('tolerance').checkVisibility(),
  }));
  await first.page.close();
  const again = await open(`${base}/?live=0`, { keepStorage: true });
  const afterReload = await again.page.isVisible('#first-hint');
  await again.page.close();
  const fresh = await open(`${base}/?live=0`);
  const control = await fresh.page.isVisible('#first-hint');
  await fresh.page.close();
  return { shown, text, afterClose, afterReload, control, validate, errors: [...first.errors, ...again.errors, ...fresh.errors] };
});

// 6. The JSON view round-trips: an edit there changes the scene and the panels; malformed JSON
// and invalid values show the parser's path.
await check('json', async () => {
  const { page, errors } = await open(`${base}/?live=0#scene=${fragment(sceneText('point-phong'))}`);
  await page.click('#tabs [data-tab="json"]');
  const doc = JSON.parse(await page.evaluate(() => window.shadelab.canonical()));
  // Issue 24, item 11: short arrays on one line, not one number a line; the control is the
  // same scene as `JSON.stringify(…, null, 2)` writes it.
  const numberLines = (text) => text.split('\n').filter((l) => /^\s*-?\d[\d.e+-]*,?\s*$/.test(l)).length;
  const shownText = await page.evaluate(() => window.shadelab.jsonMarks().text);
  const layout = { lines: shownText.split('\n').length, numberLines: numberLines(shownText), controlNumberLines: numberLines(JSON.stringify(doc, null, 2)), sameScene: JSON.stringify(JSON.parse(shownText)) === JSON.stringify(doc) };
  doc.name = 'edited in the JSON view';
  doc.lights[0].position = [-1, 3, 2];
  const n = await frames(page);
  await page.evaluate((t) => window.shadelab.setJsonText(t), JSON.stringify(doc, null, 2));
  await page.waitForFunction(() => JSON.parse(window.shadelab.canonical()).name === 'edited in the JSON view', null, { timeout: 10_000 });
  await afterFrames(page, n + 1);
  const scene = JSON.parse(await page.evaluate(() => window.shadelab.canonical()));
  const panelName = await page.inputValue('[data-path="name"]');
  const errorsOf = async (text, expected) => {
    await page.evaluate((t) => window.shadelab.setJsonText(t), text);
    await page.waitForSelector(`#json-errors li[data-path=${JSON.stringify(expected)}]`, { timeout: 10_000 }).catch(() => {});
    const list = await page.$$eval('#json-errors li', (lis) => lis.map((li) => li.dataset.path));
    const still = JSON.parse(await page.evaluate(() => window.shadelab.canonical())).name;
    return { list, still };
  };
  const malformed = await errorsOf('{"lights": [', '$');
  const invalid = await errorsOf(JSON.stringify({ ...doc, lights: [{ type: 'point', position: [0, 0, 0], attenuation: { linear: -1 } }] }), 'lights[0].attenuation.linear');
  await page.close();
  return { name: scene.name, position: scene.lights[0].position, panelName, malformed, invalid, layout, errors };
});

// 7. Validate: the page's own comparison against the server.
await check('validate', async () => {
  const { page, errors } = await open(`${base}/?live=0#scene=${fragment(sceneText('point-phong'))}`);
  await settle(page);
  await page.click('#validate-button');
  await page.waitForFunction(() => document.getElementById('verdict').dataset.verdict, null, { timeout: 60_000 });
  const verdict = await page.evaluate(() => ({ verdict: document.getElementById('verdict').dataset.verdict, text: document.getElementById('verdict').textContent, metrics: Object.fromEntries([...document.querySelectorAll('#metrics [data-metric]')].map((td) => [td.dataset.metric, td.textContent])), images: ['img-browser', 'img-server', 'img-diff'].map((id) => { const i = document.getElementById(id); return { id, loaded: i.complete && i.naturalWidth > 0, width: i.naturalWidth }; }) }));
  await page.screenshot({ path: path.join(out, `validate-${which}.png`) });
  await page.close();
  return { ...verdict, errors };
});

// 8. Failure is visible: invalid JSON names its path; a panic and a lost device show a message.
await check('failures', async () => {
  const { page } = await open(`${base}/?live=0`);
  const bad = await page.evaluate(() => {
    const ok = window.shadelab.load('{"lights": [{"type": "point", "position": [0, 0, 0], "attenuation": {"linear": -1}}]}');
    return { ok, errors: [...document.querySelectorAll('#scene-errors li')].map((li) => li.dataset.path) };
  });
  const malformed = await page.evaluate(() => {
    const ok = window.shadelab.load('{"lights": [');
    return { ok, errors: [...document.querySelectorAll('#scene-errors li')].map((li) => li.textContent) };
  });
  await page.evaluate(() => { try { window.shadelab.debugPanic(); } catch { /* the panic surfaces as a RuntimeError */ } });
  await page.waitForFunction(() => !document.getElementById('banner').hidden, null, { timeout: 10_000 });
  const panic = await banner(page);
  const stateAfterPanic = await page.evaluate(() => document.body.dataset.state);
  await page.close();
  const second = await open(`${base}/?live=0`);
  await second.page.evaluate(() => window.shadelab.debugLoseDevice());
  await second.page.waitForFunction(() => !document.getElementById('banner').hidden, null, { timeout: 10_000 }).catch(() => {});
  const lost = await banner(second.page);
  await second.page.close();
  return { bad, malformed, panic, stateAfterPanic, lost };
});

// 9. The Lab tab with a served report: every chart shown; hovering each marker of the first
// chart with markers shows its row (the Rust side checks them against results.json).
await check('lab', async () => {
  const { page, errors } = await open(`${base}/?live=0`);
  await page.click('#tabs [data-tab="lab"]');
  await page.waitForFunction(() => document.body.dataset.lab, null, { timeout: 30_000 });
  const lab = await page.evaluate(() => document.body.dataset.lab);
  await page.waitForFunction(() => [...document.querySelectorAll('.lab-chart')].every((f) => f.querySelector('img').complete), null, { timeout: 30_000 });
  const charts = await page.$$eval('.lab-chart', (figs) => figs.map((f) => ({ name: f.dataset.chart, markers: f.dataset.markers == null ? null : Number(f.dataset.markers), loaded: f.querySelector('img').naturalWidth > 0 })));
  // The sidecar of the first chart with markers: hover each of its markers (at most 6).
  const withMarkers = charts.find((c) => c.markers > 0);
  const hovers = [];
  if (withMarkers) {
    const sidecar = await (await fetch(`${base}/lab/charts/${withMarkers.name}.json`)).json();
    const img = page.locator(`.lab-chart[data-chart="${withMarkers.name}"] img`);
    await img.scrollIntoViewIfNeeded();
    // A marker another lies on (two configurations with the same time and error: seen 0.3 px
    // apart) is ambiguous under the pointer: only markers with none within 3 px are hovered.
    const alone = sidecar.markers.filter((m) => !sidecar.markers.some((o) => o !== m && Math.hypot(o.x - m.x, o.y - m.y) < 3));
    const step = Math.max(1, Math.floor(alone.length / 6));
    for (let i = 0; i < alone.length; i += step) {
      const m = alone[i];
      const box = await img.boundingBox();
      await page.mouse.move(box.x + (m.x * box.width) / sidecar.width, box.y + (m.y * box.height) / sidecar.height);
      await page.waitForFunction((row) => document.getElementById('lab-point').dataset.row === String(row), m.row, { timeout: 5_000 }).catch(() => {});
      await page.waitForFunction(() => ['lab-point-image', 'lab-point-diff'].every((id) => document.getElementById(id).complete), null, { timeout: 10_000 });
      hovers.push(await page.evaluate((marker) => ({
        marker,
        shown: Number(document.getElementById('lab-point').dataset.row),
        image: new URL(document.getElementById('lab-point-image').src).pathname,
        diff: new URL(document.getElementById('lab-point-diff').src).pathname,
        imagesLoaded: ['lab-point-image', 'lab-point-diff'].every((id) => document.getElementById(id).naturalWidth > 0),
        numbers: Object.fromEntries([...document.querySelectorAll('#lab-point-numbers [data-field]')].map((td) => [td.dataset.field, td.textContent])),
      }), m));
    }
  }
  await page.screenshot({ path: path.join(out, `lab-${which}.png`), fullPage: true });
  await page.close();
  return { lab, charts, hovers, errors };
});

// 10. The Lab tab on a server with no report: the message saying how to make one.
const bare = arg('bare-base', '');
if (bare) {
  await check('lab-none', async () => {
    const { page, errors } = await open(`${bare}/?live=0`);
    await page.click('#tabs [data-tab="lab"]');
    await page.waitForFunction(() => document.body.dataset.lab, null, { timeout: 30_000 });
    const r = await page.evaluate(() => ({ lab: document.body.dataset.lab, text: document.getElementById('lab-status').textContent, charts: document.querySelectorAll('.lab-chart').length }));
    await page.close();
    return { ...r, errors };
  });
}

/** Records every text the element `id` shows from now on (a MutationObserver in the page: a
 * step shorter than any polling interval is still seen); `take()` returns them. */
async function recordTexts(page, id) {
  await page.evaluate((id) => {
    const el = document.getElementById(id);
    window.__texts?.observer.disconnect();
    const texts = [];
    const observer = new MutationObserver(() => { if (texts[texts.length - 1] !== el.textContent) texts.push(el.textContent); });
    observer.observe(el, { childList: true, characterData: true, subtree: true });
    window.__texts = { observer, texts };
  }, id);
  return { take: () => page.evaluate(() => { window.__texts.observer.disconnect(); return window.__texts.texts; }) };
}

/** Clicks `#sweep-run` and records the status until the sweep stops: its progress texts. */
async function sweepToEnd(page, t0 = Date.now()) {
  const recorder = await recordTexts(page, 'sweep-status');
  await page.click('#sweep-run');
  await page.waitForFunction(() => document.body.dataset.sweep === 'running', null, { timeout: 10_000 });
  while (true) {
    const state = await page.evaluate(() => document.body.dataset.sweep);
    if (state !== 'running') break;
    if (Date.now() - t0 > 240_000) throw new Error('the sweep did not finish in 240 s');
    await new Promise((r) => setTimeout(r, 100));
  }
  return recorder.take();
}

// 11. The sweep of the default scene (a sphere over a floor) in this browser; the same sweep with
// the floor held at its own subdivision (the negative control: "subdivide planes too" unticked
// by a click); then a cancelled one.
await check('sweep', async () => {
  const { page, errors } = await open(`${base}/?live=0`);
  const scene = await page.evaluate(() => window.shadelab.canonical());
  await settle(page);
  const frameBefore = path.join(out, `sweep-before-${which}.png`);
  const frameAfter = path.join(out, `sweep-after-${which}.png`);
  await page.locator('#view').screenshot({ path: frameBefore });
  await page.click('#tabs [data-tab="lab"]');
  const t0 = Date.now();
  const progress = await sweepToEnd(page, t0);
  const state = await page.evaluate(() => document.body.dataset.sweep);
  const ms = Date.now() - t0;
  await page.waitForFunction(() => !document.getElementById('sweep-chart-box').hidden || document.getElementById('sweep-chart-note').textContent, null, { timeout: 30_000 }).catch(() => {});
  const rows = await page.evaluate(() => window.shadelab.sweepRows());
  const timing = await page.evaluate(() => window.shadelab.sweepTiming());
  const sent = await page.evaluate(() => window.shadelab.sweepChart());
  const aa = await page.evaluate(() => { const b = document.getElementById('sweep-aa'); return { text: b.textContent, agree: b.dataset.agree }; });
  const table = await page.$$eval('#sweep-table tr[data-row]', (trs) => trs.map((tr) => ({ method: tr.dataset.method, segments: tr.dataset.segments, frameMs: Number(tr.dataset.frameMs), frameMsLo: Number(tr.dataset.frameMsLo), frameMsHi: Number(tr.dataset.frameMsHi), shown: tr.querySelector('[data-field="frame_ms"]').textContent })));
  const chart = await page.evaluate(() => ({ shown: !document.getElementById('sweep-chart-box').hidden, markers: Number(document.getElementById('sweep-chart-box').dataset.markers || 0), intervals: document.getElementById('sweep-chart-box').dataset.intervals, note: document.getElementById('sweep-chart-note').textContent, loaded: document.getElementById('sweep-chart').naturalWidth > 0 }));
  const after = await page.evaluate(() => window.shadelab.canonical());
  await settle(page);
  await page.locator('#view').screenshot({ path: frameAfter });
  await page.screenshot({ path: path.join(out, `sweep-${which}.png`), fullPage: true });
  // Issue 24, item 7, at the issue's 1280 × 800: the chart is drawn at the width it is shown
  // (its natural width over devicePixelRatio is its shown width), and a real mouse over a
  // marker shows that row beside the pointer, in the window.
  await page.setViewportSize({ width: 1280, height: 800 });
  await page.waitForTimeout(600); // a resize redraws the chart 250 ms after it, if its width changed
  await page.waitForFunction(() => { const i = document.getElementById('sweep-chart'); return i.complete && i.naturalWidth > 0; }, null, { timeout: 30_000 });
  const sized = await page.evaluate(() => {
    const img = document.getElementById('sweep-chart');
    const report = document.querySelector('.lab-chart img');
    return {
      shown: img.getBoundingClientRect().width - 2 * img.clientLeft, natural: img.naturalWidth, dpr: devicePixelRatio, box: document.getElementById('sweep-chart-box').clientWidth,
      // The control: the served report's charts are the lab's 860 px files, shrunk to fit.
      report: report && { shown: report.getBoundingClientRect().width - 2 * report.clientLeft, natural: report.naturalWidth },
    };
  });
  await page.locator('#sweep-chart').scrollIntoViewIfNeeded();
  const drawn = await page.evaluate(() => window.shadelab.sweepChart());
  const hover = { targets: [], blank: null, detailBelow: null };
  {
    const geo = () => page.evaluate(() => { const i = document.getElementById('sweep-chart'); const r = i.getBoundingClientRect(); return { left: r.left + i.clientLeft, top: r.top + i.clientTop, k: i.clientWidth / i.naturalWidth }; });
    const g = await geo();
    const at = (m) => ({ x: g.left + m.x * g.k, y: g.top + m.y * g.k });
    // Markers at least 4 CSS px from every other (so the one under the pointer is that one):
    // gouraud 32 (the issue's label) when it is, and the most isolated other.
    const isolation = (m) => Math.min(...drawn.markers.filter((o) => o !== m).map((o) => Math.hypot(o.x - m.x, o.y - m.y) * g.k));
    const byIsolation = [...drawn.markers].sort((a, b) => isolation(b) - isolation(a));
    const g32 = drawn.markers.find((m) => m.label === 'gouraud 32');
    const picks = [...(g32 && isolation(g32) >= 4 ? [g32] : []), ...byIsolation.filter((m) => m !== g32)].slice(0, 2);
    for (const m of picks) {
      const p = at(m);
      await page.mouse.move(p.x, p.y, { steps: 5 });
      await page.waitForFunction((label) => { const t = document.getElementById('chart-tip'); return t && !t.hidden && t.dataset.label === label; }, m.label, { timeout: 5_000 }).catch(() => {});
      hover.targets.push({
        marker: m, pointer: p, isolation: isolation(m),
        ...(await page.evaluate(() => {
          const t = document.getElementById('chart-tip');
          if (!t) return { shown: false };
          const r = t.getBoundingClientRect();
          return { shown: !t.hidden, row: t.dataset.row, label: t.dataset.label, text: t.textContent, rect: { left: r.left, top: r.top, right: r.right, bottom: r.bottom }, inView: !t.hidden && r.top >= 0 && r.left >= 0 && r.bottom <= innerHeight && r.right <= innerWidth };
        })),
      });
    }
    // The old place of the detail, under the chart: out of the window here (the control of
    // the in-view check).
    hover.detailBelow = await page.evaluate(() => { const r = document.getElementById('sweep-point').getBoundingClientRect(); return { hidden: document.getElementById('sweep-point').hidden, top: r.top, bottom: r.bottom, innerHeight, inView: r.top >= 0 && r.bottom <= innerHeight }; });
    await page.screenshot({ path: path.join(out, `sweep-hover-${which}.png`) });
    // Off every marker (the chart's title, top left): the tooltip goes.
    await page.mouse.move(g.left + 8, g.top + 8, { steps: 3 });
    hover.blank = await page.evaluate(() => ({ shown: !document.getElementById('chart-tip').hidden }));
    await page.mouse.move(2, 2);
  }
  await page.setViewportSize({ width: 1280, height: 900 });
  // The negative control: the floor held at its own subdivision (one), by unticking the box.
  await page.click('#sweep-planes');
  const heldProgress = await sweepToEnd(page);
  const held = {
    state: await page.evaluate(() => document.body.dataset.sweep),
    planesTicked: await page.isChecked('#sweep-planes'),
    progress: heldProgress,
    rows: await page.evaluate(() => window.shadelab.sweepRows()),
  };
  await page.click('#sweep-planes');
  // Cancel: start again and cancel after the first configuration.
  await page.click('#sweep-run');
  await page.waitForFunction(() => document.getElementById('sweep-status').textContent.startsWith('2 of'), null, { timeout: 60_000 });
  await page.click('#sweep-cancel');
  await page.waitForFunction(() => document.body.dataset.sweep !== 'running', null, { timeout: 60_000 });
  const cancelled = await page.evaluate(() => ({ state: document.body.dataset.sweep, text: document.getElementById('sweep-status').textContent, rows: document.querySelectorAll('#sweep-table tr[data-row]').length, runEnabled: !document.getElementById('sweep-run').disabled }));
  const banner = await page.evaluate(() => (document.getElementById('banner').hidden ? '' : document.getElementById('banner').textContent));
  await page.close();
  return { state, ms, progress, rows, timing, sent, aa, table, chart, sized, drawn: { width: drawn.width, height: drawn.height, scale: drawn.scale, labels: drawn.labels, markers: drawn.markers }, hover, held, sceneRestored: after === scene, frameBefore, frameAfter, cancelled, banner, errors };
});

// 12. The compare-methods view and the per-term views.
await check('compare', async () => {
  const { page, errors } = await open(`${base}/?live=0`);
  await page.click('#tabs [data-tab="methods"]');
  // By the keyboard, as a person who tabs to the button does.
  await page.focus('#methods-run');
  const recorder = await recordTexts(page, 'methods-status');
  await page.keyboard.press('Enter');
  const t0 = Date.now();
  while (true) {
    const state = await page.evaluate(() => document.body.dataset.compare);
    if (state && state !== 'running') break;
    if (Date.now() - t0 > 240_000) throw new Error('the comparison did not finish in 240 s');
    await new Promise((r) => setTimeout(r, 100));
  }
  const progress = await recorder.take();
  const state = await page.evaluate(() => document.body.dataset.compare);
  const status = await page.textContent('#methods-status');
  const aa = await page.evaluate(() => { const b = document.getElementById('methods-aa'); return { text: b.textContent, agree: b.dataset.agree }; });
  const panels = await page.$$eval('#methods-panels .method-panel', (figs) => figs.map((f) => ({
    method: f.dataset.panel,
    frameMs: Number(f.dataset.frameMs),
    frameMsLo: Number(f.dataset.frameMsLo),
    frameMsHi: Number(f.dataset.frameMsHi),
    rounds: Number(f.dataset.rounds),
    flip: Number(f.dataset.flip),
    caption: f.querySelector('figcaption').textContent,
    frameLoaded: f.querySelector('.frame').naturalWidth > 0,
    heatmapLoaded: f.querySelector('.heatmap').naturalWidth > 0,
  })));
  // The term views' frames, saved as PNGs for the Rust side to measure.
  const terms = {};
  for (const term of ['all', 'ambient', 'diffuse', 'specular']) {
    // Through a 2D canvas (the page's CSP lets it fetch only its own origin, not blob: URLs).
    const b64 = await page.evaluate(async (sel) => {
      const img = document.querySelector(sel);
      if (!img?.src) return null;
      await img.decode();
      const c = Object.assign(document.createElement('canvas'), { width: img.naturalWidth, height: img.naturalHeight });
      c.getContext('2d').drawImage(img, 0, 0);
      return c.toDataURL('image/png').split(',')[1];
    }, `#terms-panels [data-panel="${term}"] .frame`);
    if (!b64) continue;
    const file = path.join(out, `term-${term}-${which}.png`);
    fs.writeFileSync(file, Buffer.from(b64, 'base64'));
    terms[term] = file;
  }
  // Issue 24, item 7: the heatmaps' legend beside them, shown.
  const legend = await page.$$eval('#methods-legend .swatch', (s) => s.filter((e) => e.checkVisibility()).map((e) => ({ d: Number(e.dataset.d), rgb: e.dataset.rgb.split(',').map(Number) })));
  await page.screenshot({ path: path.join(out, `compare-${which}.png`), fullPage: true });
  await page.close();
  return { state, status, progress, aa, panels, terms, legend, errors };
});

// 13. Friendly failures: an unknown stored id (page and frame), a damaged link, an unknown
// example: the default scene with a one-line warning, never raw JSON or a stopped page.
await check('friendly', async () => {
  const result = {};
  const defaultScene = await (async () => {
    const { page } = await open(`${base}/?live=0`);
    const c = await page.evaluate(() => window.shadelab.canonical());
    await page.close();
    return c;
  })();
  for (const [name, url] of [
    ['unknown-id', `${base}/s/AAAAAAAAAAAAAAAA`],
    ['damaged-fragment', `${base}/?live=0#scene=%%%not-deflate`],
    ['invalid-scene', `${base}/?live=0#scene=${fragment('{"lights": 3}')}`],
    ['unknown-example', `${base}/?live=0&example=no-such-example`],
  ]) {
    const response = await fetch(url.split('#')[0]);
    const { page, errors, state } = await open(url);
    result[name] = {
      status: response.status,
      type: response.headers.get('content-type'),
      state,
      banner: await banner(page),
      fallback: await page.evaluate(() => document.body.dataset.fallback || ''),
      isDefault: (await page.evaluate(() => window.shadelab.canonical())) === defaultScene,
      errors,
    };
    await page.close();
  }
  const { page, state } = await open(`${base}/s/AAAAAAAAAAAAAAAA?frame=1`);
  result['unknown-id-frame'] = {
    state,
    message: await page.evaluate(() => { const m = document.getElementById('frame-message'); return m.hidden ? '' : m.textContent; }),
    canvasShown: await page.evaluate(() => !document.getElementById('view').hidden),
  };
  await page.close();
  return result;
});

// 14. Work is never lost: autosave and restore after a reload, undo / redo, the confirmation
// before an example replaces edits (dismissed: nothing replaced; accepted: the example).
await check('never-lost', async () => {
  const { page, errors } = await open(`${base}/?live=0&example=point`);
  const original = await page.evaluate(() => window.shadelab.canonical());
  const edit = async (f) => page.evaluate((k) => {
    const doc = JSON.parse(window.shadelab.canonical());
    doc.ambient = [k, k, k];
    return window.shadelab.load(JSON.stringify(doc));
  }, f);
  await edit(0.31);
  const edited = await page.evaluate(() => window.shadelab.canonical());
  await edit(0.47);
  const edited2 = await page.evaluate(() => window.shadelab.canonical());
  await page.keyboard.press('Control+z');
  const afterUndo = await page.evaluate(() => window.shadelab.canonical());
  await page.keyboard.press('Control+Shift+z');
  const afterRedo = await page.evaluate(() => window.shadelab.canonical());
  const undoTwice = await page.evaluate(() => { window.shadelab.undo(); window.shadelab.undo(); return window.shadelab.canonical(); });
  await page.evaluate(() => { window.shadelab.redo(); window.shadelab.redo(); });
  // The confirmation: dismissed first, then accepted.
  const dialogs = [];
  let answer = false;
  page.on('dialog', (d) => { dialogs.push(d.message()); (answer ? d.accept() : d.dismiss()); });
  await page.click('#tabs [data-tab="examples"]');
  await page.click('.example[data-example="spot"]');
  const afterDismiss = await page.evaluate(() => window.shadelab.canonical());
  answer = true;
  await page.click('.example[data-example="spot"]');
  const afterAccept = await page.evaluate(() => window.shadelab.canonical());
  const undoExample = await page.evaluate(() => { window.shadelab.undo(); return window.shadelab.canonical(); });
  // Coming back to the playground: the autosaved scene (the edited one, after the undo).
  await page.goto(`${base}/?live=0`);
  await page.waitForFunction(() => document.body.dataset.state !== 'loading', null, { timeout: 60_000 });
  const restored = await page.evaluate(() => window.shadelab.canonical());
  const restoredBanner = await banner(page);
  // A link to an example opens it, with the autosaved scene one undo behind.
  await page.goto(`${base}/?live=0&example=spot`);
  await page.waitForFunction(() => document.body.dataset.state !== 'loading', null, { timeout: 60_000 });
  const linked = await page.evaluate(() => window.shadelab.canonical());
  const behindLink = await page.evaluate(() => { window.shadelab.undo(); return window.shadelab.canonical(); });
  await page.close();
  return { original, edited, edited2, afterUndo, afterRedo, undoTwice, dialogs, afterDismiss, afterAccept, undoExample, restored, restoredBanner, linked, behindLink, errors };
});

// 15. Everyday features: Save PNG, copy buttons, shortcuts (← / →, R, F), the custom-shader mark.
await check('everyday', async () => {
  const { page, errors } = await open(`${base}/?live=0&example=point`);
  await context.grantPermissions(['clipboard-read', 'clipboard-write'], { origin: base });
  const [download] = await Promise.all([page.waitForEvent('download'), page.click('#save-png')]);
  const saved = path.join(out, `saved-${which}.png`);
  await download.saveAs(saved);
  const image = await page.evaluate(() => JSON.parse(window.shadelab.canonical()).image);
  const examples = [];
  await page.click('#view');
  await page.keyboard.press('ArrowRight');
  examples.push(await page.evaluate(() => JSON.parse(window.shadelab.canonical()).name));
  await page.keyboard.press('ArrowLeft');
  examples.push(await page.evaluate(() => JSON.parse(window.shadelab.canonical()).name));
  const camera = await page.evaluate(() => JSON.stringify(JSON.parse(window.shadelab.canonical()).camera));
  const box = await page.locator('#view').boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2 + 80, box.y + box.height / 2 + 20, { steps: 5 });
  await page.mouse.up();
  // The drag's loads are scheduled: wait for the camera to have moved.
  await page.waitForFunction((c) => JSON.stringify(JSON.parse(window.shadelab.canonical()).camera) !== c, camera, { timeout: 10_000 });
  const orbited = await page.evaluate(() => JSON.stringify(JSON.parse(window.shadelab.canonical()).camera));
  await page.keyboard.press('r');
  const reset = await page.evaluate(() => JSON.stringify(JSON.parse(window.shadelab.canonical()).camera));
  await page.keyboard.press('f');
  await page.waitForTimeout(300);
  const fullscreen = await page.evaluate(() => document.fullscreenElement?.id || '');
  if (fullscreen) await page.keyboard.press('f');
  // Copy: the self-contained link, read back from the clipboard.
  await page.click('#tabs [data-tab="share"]');
  await page.waitForFunction(() => document.getElementById('share-fragment').value.length > 0);
  await page.click('button.copy[data-copy="share-fragment"]');
  const link = await page.inputValue('#share-fragment');
  const clipboard = await page.evaluate(() => navigator.clipboard.readText()).catch((e) => `unreadable: ${e}`);
  // The mark: hidden for the built-in shader, shown with a custom one.
  const markBefore = await page.isVisible('#custom-mark');
  await page.evaluate(() => {
    const doc = JSON.parse(window.shadelab.canonical());
    doc.shader = { wgsl: window.shadelab.shaderText() };
    return window.shadelab.load(JSON.stringify(doc));
  });
  const markAfter = await page.isVisible('#custom-mark');
  await page.close();
  return { saved, image, examples, camera, orbited, reset, fullscreen, link, clipboard, markBefore, markAfter, errors };
});

// 16. Layout: at 420 px nothing of the header is outside the viewport, long errors wrap
// (screenshots kept as artefacts).
await check('layout', async () => {
  const { page, errors } = await open(`${base}/?live=0`);
  const result = {};
  for (const width of [420, 1920]) {
    await page.setViewportSize({ width, height: 900 });
    await page.evaluate(() => window.shadelab.load('{"lights": [{"type": "point", "position": [1, 2, 3], "attenuation": {"constant": 0, "linear": 0, "quadratic": 0}}], "objects": [{"mesh": {"gltf": "data:model/gltf+json;base64,bm90LWEtZ2x0Zi1hdC1hbGwtYnV0LWEtdmVyeS1sb25nLXN0cmluZy10aGF0LWRvZXMtbm90LWJyZWFr"}}]}'));
    await settle(page);
    result[width] = await page.evaluate((w) => {
      const outside = [...document.querySelectorAll('header *, #tabs button, #scene-errors li')]
        .filter((e) => e.offsetParent !== null)
        .filter((e) => { const r = e.getBoundingClientRect(); return r.right > w + 0.5 || r.left < -0.5; })
        .map((e) => e.id || e.textContent.slice(0, 30));
      return { outside, scrollWidth: document.documentElement.scrollWidth, errors: document.querySelectorAll('#scene-errors li').length };
    }, width);
    await page.screenshot({ path: path.join(out, `layout-${width}-${which}.png`), fullPage: true });
  }
  await page.close();
  return { ...result, errors };
});

// 17. Validate tells the truth: any change marks a result out of date; a second mode compares
// with the exact f64 ground truth; the heatmap has a legend.
await check('validate-modes', async () => {
  const { page, errors } = await open(`${base}/?live=0`);
  const verdict = () => page.evaluate(() => {
    const v = document.getElementById('verdict');
    const stale = document.getElementById('verdict-stale');
    return { verdict: v.dataset.verdict || '', stale: v.dataset.stale || '', against: v.dataset.against || '', staleShown: !!stale && !stale.hidden, text: v.textContent };
  });
  const done = () => page.waitForFunction(() => ['pass', 'fail', 'error', 'measured'].includes(document.getElementById('verdict').dataset.verdict), null, { timeout: 120_000 });
  await page.click('#validate-button');
  await done();
  const first = await verdict();
  await page.evaluate(() => {
    const d = JSON.parse(window.shadelab.canonical());
    d.ambient = [0.3, 0.3, 0.3];
    window.shadelab.load(JSON.stringify(d));
  });
  const changed = await verdict();
  await page.selectOption('#validate-against', 'reference');
  await page.evaluate(() => { document.getElementById('verdict').dataset.verdict = ''; });
  await page.click('#validate-run');
  await done();
  const truth = await verdict();
  truth.maxAbs = Number(await page.textContent('#metrics [data-metric="max_abs"]'));
  truth.flip = Number(await page.textContent('#metrics [data-metric="flip_mean"]'));
  truth.caption = await page.evaluate(() => document.getElementById('img-server').closest('figure').querySelector('figcaption').textContent);
  truth.images = await page.evaluate(async () => Promise.all(['img-server', 'img-diff'].map(async (id) => {
    const img = document.getElementById(id);
    try { await img.decode(); } catch { /* not loaded */ }
    return img.naturalWidth;
  })));
  const legend = await page.$$eval('#heatmap-legend .swatch', (s) => s.map((e) => ({ d: Number(e.dataset.d), rgb: e.dataset.rgb.split(',').map(Number) })));
  await page.screenshot({ path: path.join(out, `validate-truth-${which}.png`), fullPage: true });
  await page.close();
  return { first, changed, truth, legend, errors };
});

// 18. The glTF importer's warnings reach the playground's warnings list (issue 12).
await check('gltf-warnings', async () => {
  const { page, errors } = await open(`${base}/?live=0`);
  const listed = async () => page.$$eval('#scene-warnings li', (lis) => lis.map((li) => ({ path: li.dataset.path, text: li.textContent })));
  const result = {};
  for (const name of ['gltf-ignored-extension', 'gltf-jpeg-baseline']) {
    const ok = await page.evaluate((json) => window.shadelab.load(json), sceneText(name));
    result[name] = { ok, warnings: await listed() };
  }
  await page.close();
  return { ...result, errors };
});

// 19. Models and textures by drag and drop (and the file picker): a model becomes a new
// object framed by the camera, one undo step; a texture lands on the object under the pointer.
await check('drop', async () => {
  const { page, errors } = await open(`${base}/?live=0&example=point`);
  // Opening an example over edits asks first: yes.
  page.on('dialog', (d) => d.accept());
  await settle(page);
  const gltfSrc = JSON.parse(sceneText('gltf-jpeg-baseline')).objects[0].mesh.gltf;
  const gltf = Buffer.from(gltfSrc.slice(gltfSrc.indexOf(',') + 1), 'base64');
  const canonical = () => page.evaluate(() => JSON.parse(window.shadelab.canonical()));
  // A drop of `bytes` named `name` at (fx, fy) of the canvas's box.
  const drop = async (name, bytes, fx, fy) => {
    const box = await page.locator('#view').boundingBox();
    const n = await page.evaluate(() => Number(document.body.dataset.frames || 0));
    await page.evaluate(async ({ name, data, x, y }) => {
      const dt = new DataTransfer();
      dt.items.add(new File([Uint8Array.from(atob(data), (c) => c.charCodeAt(0))], name));
      const slot = document.getElementById('canvas-slot');
      delete document.body.dataset.drop;
      for (const type of ['dragenter', 'dragover', 'drop']) slot.dispatchEvent(new DragEvent(type, { dataTransfer: dt, clientX: x, clientY: y, bubbles: true, cancelable: true }));
    }, { name, data: bytes.toString('base64'), x: box.x + box.width * fx, y: box.y + box.height * fy });
    await page.waitForFunction(() => ['done', 'error'].includes(document.body.dataset.drop), null, { timeout: 30_000 });
    if (await page.evaluate(() => document.body.dataset.drop === 'done')) await afterFrames(page, n + 1);
    return page.evaluate(() => ({ drop: document.body.dataset.drop, note: document.getElementById('drop-note').textContent, path: document.getElementById('drop-note').dataset.path || '' }));
  };
  const before = await canonical();
  const frameBefore = path.join(out, `drop-before-${which}.png`);
  await page.locator('#view').screenshot({ path: frameBefore });
  const model = await drop('quad.gltf', gltf, 0.5, 0.5);
  const withModel = await canonical();
  const bounds = await page.evaluate(() => window.shadelab.bounds());
  await settle(page);
  const frameModel = path.join(out, `drop-model-${which}.png`);
  await page.locator('#view').screenshot({ path: frameModel });
  const undone = await page.evaluate(() => { window.shadelab.undo(); return JSON.parse(window.shadelab.canonical()); });
  await page.evaluate(() => window.shadelab.redo());
  // A texture: a 4×4 two-colour PNG made by the page, dropped on the sphere (the centre) and
  // on the floor (near the bottom-left corner) of the default scene.
  await page.evaluate(() => window.shadelab.example('point'));
  const png = Buffer.from(await page.evaluate(async () => {
    const c = new OffscreenCanvas(4, 4);
    const g = c.getContext('2d');
    g.fillStyle = '#ff0000'; g.fillRect(0, 0, 4, 4);
    g.fillStyle = '#0000ff'; g.fillRect(0, 0, 2, 2); g.fillRect(2, 2, 2, 2);
    const bytes = new Uint8Array(await (await c.convertToBlob({ type: 'image/png' })).arrayBuffer());
    return btoa(String.fromCharCode(...bytes));
  }), 'base64');
  const onSphere = await drop('checker.png', png, 0.5, 0.5);
  const onFloor = await drop('checker.png', png, 0.05, 0.95);
  const textured = await canonical();
  const notAFile = await drop('notes.txt', Buffer.from('hello'), 0.5, 0.5);
  // The file picker under the frame, with the same model.
  await page.evaluate(() => window.shadelab.example('point'));
  const objectsBefore = (await canonical()).objects.length;
  await page.setInputFiles('#add-model', { name: 'quad.gltf', mimeType: 'model/gltf+json', buffer: gltf });
  await page.waitForFunction((n) => JSON.parse(window.shadelab.canonical()).objects.length === n + 1, objectsBefore, { timeout: 30_000 });
  const picked = await canonical();
  await page.close();
  return {
    before: { objects: before.objects.length, camera: before.camera }, model, withModel: { objects: withModel.objects.length, last: withModel.objects[withModel.objects.length - 1], camera: withModel.camera, image: withModel.image }, bounds,
    undone: { objects: undone.objects.length, camera: undone.camera }, frameBefore, frameModel,
    onSphere, onFloor, maps: textured.objects.map((o) => o.material.diffuse_map?.src ?? null), notAFile,
    picked: { objects: picked.objects.length, last: picked.objects[picked.objects.length - 1].mesh }, errors,
  };
});

// 20. Forms and JSON: an emptied field is marked and reverts; errors carry the label's words
// and focus their field; sliders; the gltf source field; JSON errors marked in the editor and
// gone once the editor goes back to the scene.
await check('forms', async () => {
  const { page, errors } = await open(`${base}/?live=0&example=point`);
  page.on('dialog', (d) => d.accept());
  await settle(page);
  const canonical = () => page.evaluate(() => window.shadelab.canonical());
  const original = await canonical();
  const field = page.locator('input.num[data-path="lights[0].attenuation.constant"]');
  await field.fill('');
  const emptied = await field.evaluate((el) => ({ invalid: el.classList.contains('invalid'), title: el.title, value: el.value }));
  const unchanged = (await canonical()) === original;
  await field.press('Tab');
  const left = await field.evaluate((el) => ({ invalid: el.classList.contains('invalid'), reverted: el.classList.contains('reverted'), value: el.value }));
  // An out-of-range value: the parser's error, with the label's words; clicking it focuses the field.
  await field.fill('-1');
  await page.waitForSelector('#scene-errors li', { timeout: 10_000 });
  const listed = await page.$$eval('#scene-errors li', (lis) => lis.map((li) => ({ path: li.dataset.path, label: li.dataset.label || '', text: li.textContent })));
  await page.click('#tabs [data-tab="json"]');
  await page.click('#scene-errors li');
  const focused = await page.evaluate(() => ({ path: document.activeElement?.dataset?.path || '', tab: document.querySelector('#tabs [aria-selected="true"]').dataset.tab }));
  await field.fill('1');
  await page.waitForFunction(() => document.querySelectorAll('#scene-errors li').length === 0, null, { timeout: 10_000 });
  // Sliders: the shininess slider is logarithmic; the k_s strength scales the three channels.
  const sliders = await page.evaluate(() => [...document.querySelectorAll('[data-slider]')].map((e) => e.dataset.slider));
  const setSlider = (p, v) => page.evaluate(({ p, v }) => {
    const el = document.querySelector(`[data-slider="${p}"]`);
    el.value = String(v);
    el.dispatchEvent(new Event('input', { bubbles: true }));
  }, { p, v });
  await setSlider('objects[0].material.shininess', 2);
  await setSlider('objects[0].material.ks', 0.25);
  // Both edits loaded (a frame can load the first before the second is made): a timeout leaves
  // the scene as it is, and the assertions name what is missing.
  await page.waitForFunction(() => {
    const m = JSON.parse(window.shadelab.canonical()).objects[0].material;
    return m.shininess === 100 && m.ks.every((v) => v === 0.25);
  }, null, { timeout: 10_000 }).catch(() => {});
  const slid = JSON.parse(await canonical()).objects[0].material;
  const shownShininess = await page.inputValue('input.num[data-path="objects[0].material.shininess"]');
  // Choosing mesh "gltf" shows its source field and a model at once (the built-in UV sphere),
  // not an error for a source not yet given (issue 24, item 11).
  await page.click('#tabs [data-tab="panels"]');
  await page.selectOption('[data-object="0"] .card-head select', 'gltf');
  // The field itself (the error list's item carries the same data-path, and comes first).
  await page.waitForSelector('input.text[data-path="objects[0].mesh.gltf"]', { timeout: 10_000 });
  const gltfRow = await page.evaluate(() => ({
    source: !!document.querySelector('input.text[data-path="objects[0].mesh.gltf"]'),
    file: !!document.querySelector('input[type="file"][data-upload="objects[0].mesh.gltf"]'),
    errors: [...document.querySelectorAll('#scene-errors li')].map((li) => li.dataset.path),
    mesh: JSON.parse(window.shadelab.canonical()).objects[0].mesh,
  }));
  await page.evaluate(() => window.shadelab.example('point'));
  // JSON: a wrong value, marked at its line in the editor; malformed JSON at its line; after
  // the editor loses focus (and goes back to the scene) no error is left.
  await page.click('#tabs [data-tab="json"]');
  const good = JSON.stringify(JSON.parse(await canonical()), null, 2);
  const wrongValue = good.replace('"shininess": 40', '"shininess": "shiny"');
  await page.evaluate((t) => window.shadelab.setJsonText(t), wrongValue);
  await page.waitForFunction(() => window.shadelab.jsonMarks().marks.length > 0, null, { timeout: 10_000 });
  const valueMarks = await page.evaluate(() => window.shadelab.jsonMarks());
  const expectedValueLine = wrongValue.split('\n').findIndex((l) => l.includes('"shiny"')) + 1;
  const malformed = good.replace('"lights": [', '"lights": [,');
  await page.evaluate((t) => window.shadelab.setJsonText(t), malformed);
  await page.waitForFunction(() => window.shadelab.jsonMarks().marks.some((m) => m.path === '$'), null, { timeout: 10_000 });
  const syntaxMarks = await page.evaluate(() => window.shadelab.jsonMarks());
  const expectedSyntaxLine = malformed.split('\n').findIndex((l) => l.includes('[,')) + 1;
  const jsonListed = await page.$$eval('#json-errors li', (lis) => lis.length);
  // Focus in the editor, then a click elsewhere (as a person leaves it).
  await page.evaluate(() => window.shadelab.focusJson());
  await page.click('#scene-title');
  await page.waitForTimeout(300);
  const afterRevert = await page.evaluate(() => ({ ...window.shadelab.jsonMarks(), json: document.querySelectorAll('#json-errors li').length, scene: document.querySelectorAll('#scene-errors li').length }));
  // Issue 24, item 11: a path that holds fields is labelled as what holds them: `lights` as the
  // Lights section (it was "light 0 · type"), the auto warning on `objects[0].mesh.sphere` as
  // the object's sphere (it was "object 0 · radius"); the control, a field's own path, keeps
  // its field's words.
  const labelOf = async (list, p) => page.$eval(`${list} li[data-path=${JSON.stringify(p)}]`, (li) => li.dataset.label || '').catch((e) => `missing: ${e.message.split('\n')[0]}`);
  const doc = JSON.parse(good);
  await page.evaluate((t) => window.shadelab.setJsonText(t), JSON.stringify({ ...doc, lights: 5 }));
  await page.waitForSelector('#json-errors li[data-path="lights"]', { timeout: 10_000 }).catch(() => {});
  const containerLabel = await labelOf('#json-errors', 'lights');
  await page.evaluate((t) => window.shadelab.setJsonText(t), JSON.stringify({ ...doc, lights: [{ ...doc.lights[0], position: 5 }] }));
  await page.waitForSelector('#json-errors li[data-path="lights[0].position"]', { timeout: 10_000 }).catch(() => {});
  const fieldLabel = await labelOf('#json-errors', 'lights[0].position');
  const withAuto = { ...doc, render: { ...(doc.render || {}), shading: 'auto' }, objects: doc.objects.map((o, i) => (i === 0 ? { ...o, mesh: { sphere: { segments: 12, rings: 6 } } } : o)) };
  await page.evaluate((t) => window.shadelab.load(t), JSON.stringify(withAuto));
  await page.waitForSelector('#scene-warnings li[data-path="objects[0].mesh.sphere"]', { timeout: 10_000 }).catch(() => {});
  const autoLabel = await labelOf('#scene-warnings', 'objects[0].mesh.sphere');
  // The per-object "scene (…)" option follows the scene's shading.
  await page.evaluate(() => window.shadelab.example('point'));
  await page.click('#tabs [data-tab="panels"]');
  await page.selectOption('select[data-path="render.shading"]', JSON.stringify('gouraud'));
  await page.waitForFunction(() => JSON.parse(window.shadelab.canonical()).render.shading === 'gouraud', null, { timeout: 10_000 });
  const sceneOption = await page.$eval('select[data-path="objects[0].shading"] option', (o) => o.textContent);
  await page.close();
  return { containerLabel, fieldLabel, autoLabel, sceneOption, emptied, unchanged, left, listed, focused, sliders, slid, shownShininess, gltfRow, valueMarks: valueMarks.marks, valueShown: valueMarks.shown, expectedValueLine, syntaxMarks: syntaxMarks.marks, expectedSyntaxLine, jsonListed, afterRevert: { marks: afterRevert.marks.length, shown: afterRevert.shown, json: afterRevert.json, scene: afterRevert.scene, same: JSON.stringify(JSON.parse(afterRevert.text)) === JSON.stringify(JSON.parse(good)) }, errors };
});

// 21. Every screen: 420 px, 1920 px and a 2× display. The canvas fits its column and the
// window, has a pixel per device pixel (sharp), and what Validate and Save PNG read stays the
// scene's size (screenshots kept as artefacts).
await check('screens', async () => {
  const { page, errors } = await open(`${base}/?live=0&example=point`);
  const cdp = await context.newCDPSession(page);
  const result = {};
  for (const [name, width, height, dpr] of [['narrow', 420, 860, 1], ['wide', 1920, 1080, 1], ['retina', 1280, 900, 2]]) {
    await page.setViewportSize({ width, height });
    await cdp.send('Emulation.setDeviceMetricsOverride', { width, height, deviceScaleFactor: dpr, mobile: false });
    if (dpr !== 1) {
      // An emulated pixel ratio change fires nothing in the page here (no resize, no
      // matchMedia change, no device-pixel ResizeObserver entry: tried), so when the page's
      // refit for the viewport's change ran before the ratio's, the 2× display kept 1× pixels
      // (a clean run of 2026-12-24). A resize at the new ratio, as a window moved to another
      // display gets, refits it whatever the order.
      await page.waitForFunction((d) => window.devicePixelRatio === d, dpr, { timeout: 10_000 });
      await cdp.send('Emulation.setDeviceMetricsOverride', { width: width - 1, height, deviceScaleFactor: dpr, mobile: false });
      await settle(page);
      await cdp.send('Emulation.setDeviceMetricsOverride', { width, height, deviceScaleFactor: dpr, mobile: false });
    }
    await page.waitForFunction((d) => window.devicePixelRatio === d, dpr, { timeout: 10_000 });
    // The refit runs on a resize (a ResizeObserver, then a frame): wait until the canvas has
    // the window's size and the display's pixels (a timeout leaves it, and the test says
    // which), not for a fixed time that a busy machine can outlast.
    await page.waitForFunction(({ w, d }) => {
      const z = window.shadelab.canvasSize();
      return z.right <= w && Math.abs(z.width - z.cssWidth * d) <= 1 && Math.abs(z.height - z.cssHeight * d) <= 1;
    }, { w: width, d: dpr }, { timeout: 10_000 }).catch(() => {});
    const n = await frames(page);
    await page.evaluate(() => window.shadelab.renderNow());
    await afterFrames(page, n + 1);
    await settle(page);
    const size = await page.evaluate(() => window.shadelab.canvasSize());
    const outside = await page.evaluate((w) => [...document.querySelectorAll('header *, #tabs button, #canvas-slot, #view')]
      .filter((e) => e.offsetParent !== null || e.id === 'view')
      .filter((e) => { const r = e.getBoundingClientRect(); return r.right > w + 0.5 || r.left < -0.5; })
      .map((e) => e.id || e.textContent.slice(0, 30)), width);
    const captured = await page.evaluate(() => window.shadelab.capturedSize());
    const image = await page.evaluate(() => JSON.parse(window.shadelab.canonical()).image);
    await page.screenshot({ path: path.join(out, `screen-${name}-${which}.png`) });
    result[name] = { width, height, dpr, size, outside, captured, image };
  }
  await cdp.send('Emulation.clearDeviceMetricsOverride');
  await page.close();
  return { ...result, errors };
});

// 22. Examples: every example comparing objects labels them on the frame; Phong vs Blinn–Phong
// shows the scene under both models, labelled; the spot examples say there are no shadows.
await check('examples', async () => {
  const { page, errors } = await open(`${base}/?live=0`);
  const list = await page.evaluate(async () => (await import('/examples.js')).EXAMPLES.map((e) => ({ id: e.id, objects: e.scene.objects.map((o) => Object.keys(o.mesh)[0]), labels: e.labels || null, note: e.note || '', variants: (e.variants || []).map((v) => v.label) })));
  const result = {};
  for (const ex of list) {
    await page.evaluate((id) => window.shadelab.example(id), ex.id);
    await settle(page);
    const shown = await page.evaluate(() => {
      const view = document.getElementById('view');
      const c = view.getBoundingClientRect();
      // Whether the label is what is painted on top at its centre: hit-tested with pointer
      // events let through for the probe (the labels take none, so a drag on them orbits).
      const topmost = (l) => {
        const layer = l.parentElement;
        const r = l.getBoundingClientRect();
        layer.style.pointerEvents = 'auto';
        l.style.pointerEvents = 'auto';
        const hit = document.elementFromPoint((r.left + r.right) / 2, (r.top + r.bottom) / 2);
        layer.style.pointerEvents = '';
        l.style.pointerEvents = '';
        return hit === l || l.contains(hit);
      };
      const labels = [...document.querySelectorAll('.frame-label')];
      // The control: the label layer without its own stacking order is painted over by a
      // flipped (transformed) canvas, as it was.
      let control = null;
      if (labels.length && view.classList.contains('flipped')) {
        const layer = labels[0].parentElement;
        layer.style.zIndex = 'auto';
        control = topmost(labels[0]);
        layer.style.zIndex = '';
      }
      return {
        flipped: view.classList.contains('flipped'),
        control,
        labels: labels.map((l) => {
          const r = l.getBoundingClientRect();
          return { object: Number(l.dataset.object), text: l.textContent, inside: r.left >= c.left - 1 && r.right <= c.right + 1 && r.top >= c.top - 1 && r.bottom <= c.bottom + 1, topmost: topmost(l) };
        }),
        note: document.getElementById('example-note').hidden ? '' : document.getElementById('example-note').textContent,
      };
    });
    result[ex.id] = { ...ex, shown };
  }
  // The variants of Phong vs Blinn–Phong: each drawn here, saved, and rendered by the server.
  await page.evaluate(() => window.shadelab.example('blinn'));
  await page.waitForFunction(() => document.getElementById('variants').dataset.state === 'done', null, { timeout: 60_000 });
  const variants = await page.$$eval('#variants figure', (figs) => figs.map((f) => ({ id: f.dataset.variant, caption: f.querySelector('figcaption').textContent, src: f.querySelector('img').src, scene: f.dataset.scene })));
  const pngs = await page.evaluate(() => window.shadelab.variantPngs());
  for (const [k, v] of variants.entries()) {
    const bytes = pngs[k];
    v.file = path.join(out, `variant-${v.id}-${which}.png`);
    fs.writeFileSync(v.file, Buffer.from(bytes, 'base64'));
    const r = await fetch(new URL('/api/render', base), { method: 'POST', headers: { 'content-type': 'application/json' }, body: v.scene });
    v.server = path.join(out, `variant-${v.id}-server-${which}.png`);
    fs.writeFileSync(v.server, Buffer.from(await r.arrayBuffer()));
    v.scene = JSON.parse(v.scene);
    v.specular = v.scene.render.specular;
    delete v.src;
  }
  // After an edit in the panels the variants are drawn again, with the edit; another scene
  // opened (here by code) takes them and the labels away.
  const firstSrc = await page.$eval('#variants figure img', (img) => img.src);
  await page.evaluate(() => { delete document.getElementById('variants').dataset.state; });
  await page.locator('input.num[data-path="objects[0].material.kd[1]"]').fill('0.6');
  await page.waitForFunction(() => document.getElementById('variants').dataset.state === 'done', null, { timeout: 60_000 });
  const redrawn = await page.evaluate((src) => ({ changed: document.querySelector('#variants figure img').src !== src, kd: JSON.parse(document.querySelector('#variants figure').dataset.scene).objects[0].material.kd }), firstSrc);
  await page.evaluate(() => window.shadelab.load(window.shadelab.canonical()));
  const afterCode = await page.evaluate(() => ({ hidden: document.getElementById('variants').hidden, labels: document.querySelectorAll('.frame-label').length }));
  await page.screenshot({ path: path.join(out, `examples-blinn-${which}.png`), fullPage: true });
  await page.close();
  return { examples: result, variants, redrawn, afterCode, errors };
});

// 23. Readable shader errors (issue 13): naga's validation messages name expressions and types,
// not arena handles, and a missing `;` is placed at the end of the line lacking it. Each edit
// of the built-in source (from the Shader tab's editor), with the line it is on.
await check('readable-errors', async () => {
  const { page, errors, original } = await openShaderTab();
  const edits = {
    // A `return` of the wrong type (a validation error: naga names both by handle).
    returnType: ['return 1.0 / max(denominator, MIN_ATTENUATION_DENOMINATOR);', 'return vec2<f32>(denominator);'],
    // A binary operator on vectors of different sizes.
    binary: ['let to_light = light.position.xyz - p;', 'let to_light = vec3<f32>(1.0) + vec2<f32>(1.0);'],
    // The `;` missing: naga points at the next line's first token.
    semicolon: ['let len_sq = dot(v, v);', 'let len_sq = dot(v, v)'],
  };
  const result = {};
  for (const [name, [from, to]] of Object.entries(edits)) {
    const lines = original.split('\n');
    const at = lines.findIndex((l) => l.includes(from));
    if (at < 0) { result[name] = { found: false }; continue; }
    lines[at] = lines[at].replace(from, to);
    await page.evaluate((text) => window.shadelab.setShaderText(text), lines.join('\n'));
    await page.waitForSelector('#shader-errors li', { timeout: 20_000 });
    const diagnostics = await page.evaluate(() => window.shadelab.shaderDiagnostics());
    const listed = await page.$$eval('#shader-errors li', (lis) => lis.map((li) => ({ line: Number(li.dataset.line), column: Number(li.dataset.column), text: li.textContent })));
    result[name] = {
      found: true,
      // 1-based, and the column just after the edited line's last character.
      expectedLine: at + 1,
      endColumn: lines[at].trimEnd().length + 1,
      nextLine: at + 2,
      diagnostics,
      listed,
    };
    // Back to the built-in source, and no errors listed, before the next edit.
    await page.evaluate((text) => window.shadelab.setShaderText(text), original);
    await page.waitForFunction(() => !document.querySelector('#shader-errors li'), null, { timeout: 20_000 });
  }
  await page.close();
  return { ...result, errors };
});

// 19. Explain a pixel (issue 13, item 10): a click on the sphere and one on the background
// open the f64 ground truth's equation at that pixel beside what the GPU drew; a drag does not
// (it orbits); the panel closes. The server's render of the same scene is saved for the GPU value.
await check('explain', async () => {
  const { page, errors } = await open(`${base}/?live=0`);
  await settle(page);
  const canonical = await page.evaluate(() => window.shadelab.canonical());
  const geometry = () => page.evaluate(() => {
    // The scene's image size: the canvas itself has the display's pixels (fitCanvas).
    const { width: w, height: h } = JSON.parse(window.shadelab.canonical()).image;
    const r = document.getElementById('view').getBoundingClientRect();
    return { left: r.left, top: r.top, width: r.width, height: r.height, w, h };
  });
  const panel = () => page.evaluate(() => {
    const p = document.getElementById('explain');
    return {
      hidden: p.hidden, state: p.dataset.state || '', x: p.dataset.x, y: p.dataset.y, truth: p.dataset.truth || '', gpu: p.dataset.gpu || '',
      terms: Object.fromEntries([...p.querySelectorAll('[data-term]')].map((e) => [e.dataset.term, e.textContent])),
      text: p.textContent.slice(0, 300),
      // Issue 24, item 5: where the eye is (in the window) and readable without scrolling
      // sideways.
      inView: (() => { const r = p.getBoundingClientRect(); return !p.hidden && r.top >= 0 && r.left >= 0 && r.bottom <= window.innerHeight && r.right <= window.innerWidth; })(),
      sideways: [p, ...p.querySelectorAll('.explain-scroll')].some((e) => e.scrollWidth > e.clientWidth + 1),
      canvasTitle: document.getElementById('view').title,
      layout: p.dataset.layout || '',
      width: p.getBoundingClientRect().width,
      ...wordsIn(p),
    };
    // Issue 24, item 5 (the rest): no word of the panel is broken across lines, and no cell's
    // text overflows it. A word is each run of non-space characters of a text node; it is
    // broken when its range's boxes sit on more than one line (distinct tops).
    function wordsIn(root) {
      const broken = [];
      let words = 0;
      const walker = document.createTreeWalker(root, NodeFilter.SHOW_TEXT);
      for (let node = walker.nextNode(); node; node = walker.nextNode()) {
        for (const m of node.data.matchAll(/\S+/g)) {
          const range = document.createRange();
          range.setStart(node, m.index);
          range.setEnd(node, m.index + m[0].length);
          const tops = new Set([...range.getClientRects()].filter((r) => r.width > 0).map((r) => Math.round(r.top)));
          words++;
          if (tops.size > 1) broken.push(m[0]);
        }
      }
      const cells = [...root.querySelectorAll('td, th')];
      const overflowing = cells.filter((c) => c.scrollWidth > c.clientWidth + 1).map((c) => c.textContent);
      const anywhere = cells.filter((c) => ['anywhere', 'break-word'].includes(getComputedStyle(c).overflowWrap) || getComputedStyle(c).wordBreak === 'break-all').length;
      return { words, broken, overflowing, cells: cells.length, anywhere };
    }
  });
  const box = await geometry();
  // Image pixels to click: near the default sphere's highlight, near a corner, and the first
  // again on a narrow screen, where the canvas is shown smaller than its pixel size.
  const sphere = [Math.floor(box.w * 0.58), Math.floor(box.h * 0.42)];
  const targets = [['sphere', sphere, null], ['background', [Math.floor(box.w * 0.06), Math.floor(box.h * 0.08)], null], ['scaled', sphere, 420]];
  const result = { canonical, box };
  // The issue's screen, 1280 × 800, for the first click.
  await page.setViewportSize({ width: 1280, height: 800 });
  await settle(page);
  for (const [name, [x, y], width] of targets) {
    if (width) {
      await page.setViewportSize({ width, height: 900 });
      await settle(page);
    }
    const b = await geometry();
    const cx = b.left + ((x + 0.5) / b.w) * b.width;
    const cy = b.top + ((y + 0.5) / b.h) * b.height;
    await page.evaluate(() => { document.getElementById('explain').dataset.state = ''; });
    await page.mouse.click(cx, cy);
    await page.waitForFunction(() => ['done', 'error'].includes(document.getElementById('explain').dataset.state), null, { timeout: 60_000 });
    result[name] = { target: [x, y], box: b, ...(await panel()), scrollWidth: await page.evaluate(() => document.documentElement.scrollWidth), viewport: width ?? 1280 };
  }
  await page.screenshot({ path: path.join(out, `explain-${which}.png`), fullPage: true });
  // For a person to look at: the panel alone at 420 px.
  await page.locator('#explain').screenshot({ path: path.join(out, `explain-420-${which}.png`) });
  // Negative control of the broken-word check: the old rule (overflow-wrap: anywhere) on a
  // panel held narrower than its words breaks them, and the check says so.
  // (Set through the CSSOM: the page's CSP refuses a style element.)
  const restyle = (on) => page.evaluate((on) => {
    const p = document.getElementById('explain');
    p.style.width = on ? '150px' : '';
    for (const c of p.querySelectorAll('td, th')) c.style.overflowWrap = on ? 'anywhere' : '';
  }, on);
  await restyle(true);
  result.control = await panel();
  await restyle(false);
  await page.click('#explain .explain-close');
  result.closed = await panel();
  await page.setViewportSize({ width: 1280, height: 900 });
  await settle(page);
  // A drag (40 px) orbits and explains nothing.
  const cx = box.left + box.width / 2;
  const cy = box.top + box.height / 2;
  await page.mouse.move(cx, cy);
  await page.mouse.down();
  await page.mouse.move(cx + 20, cy, { steps: 4 });
  await page.mouse.move(cx + 40, cy, { steps: 4 });
  await page.mouse.up();
  await settle(page);
  result.dragged = { ...(await panel()), moved: (await page.evaluate(() => window.shadelab.canonical())) !== canonical };
  await page.close();
  const r = await fetch(new URL('/api/render', base), { method: 'POST', headers: { 'content-type': 'application/json' }, body: canonical });
  if (!r.ok) throw new Error(`POST /api/render: HTTP ${r.status}`);
  result.serverPng = path.join(out, `explain-server-${which}.png`);
  fs.writeFileSync(result.serverPng, Buffer.from(await r.arrayBuffer()));
  return { ...result, errors };
});

// 24. The first picture (issue 24, item 10): the server's render of the opening scene is shown
// at once, labelled as the server's, and replaced by the live frame. On `?frame=1` pages, for
// a stored scene (`render.png`) and a `#scene=` link (`POST /api/render`), with the renderer's
// download held back (a slow network, as a person on one has it) until the picture has been
// captured; then released, and the live frame captured where the picture was. Control: the
// live frame of the same scene with its lights 3 % brighter (judged on the Rust side). On the
// full page, nothing held: the order the page showed them in, their places and sizes; control:
// with the server's render refused, no picture appears and the live frame still comes.
const FIRST_PICTURE_SCENES = ['point-phong', 'diffuse-map'];
/** Records, from the page's first moment, when the picture appears and when the live frame is
 * ready (milliseconds from navigation start), with their places. */
const firstPictureWatch = () => {
  window.__firstPicture = [];
  const note = (what, el) => {
    const r = el?.getBoundingClientRect();
    window.__firstPicture.push({ what, t: performance.now(), rect: r ? [r.left, r.top, r.width, r.height] : null, placeholder: document.body?.dataset.placeholder ?? null, state: document.body?.dataset.state ?? null });
  };
  new MutationObserver((records) => {
    for (const rec of records) {
      for (const n of rec.addedNodes) if (n.id === 'first-picture') note('picture', n);
      for (const n of rec.removedNodes) if (n.id === 'first-picture') note('picture gone', null);
      if (rec.type === 'attributes' && rec.target === document.body && rec.attributeName === 'data-state') note(`state ${document.body.dataset.state}`, document.getElementById('view'));
    }
  }).observe(document, { subtree: true, childList: true, attributes: true, attributeFilter: ['data-state'] });
};
await check('first-picture', async () => {
  const result = { held: {}, page: {}, refused: {} };
  for (const name of FIRST_PICTURE_SCENES) {
    const json = sceneText(name);
    const stored = await post('/api/scenes', json);
    const brighter = JSON.parse(json);
    for (const l of brighter.lights) {
      for (const term of ['diffuse', 'specular']) l[term] = (l[term] ?? l.color ?? [1, 1, 1]).map((c) => c * 1.03);
      delete l.color;
    }
    const links = { stored: `${base}/s/${stored.id}?frame=1`, fragment: `${base}/?frame=1#scene=${fragment(json)}` };
    for (const [link, url] of Object.entries(links)) {
      let release;
      const released = new Promise((r) => { release = r; });
      const { page, errors } = await open(url, {
        waitReady: false,
        before: async (p) => {
          await p.addInitScript(firstPictureWatch);
          await p.route(/\.wasm$/, async (route) => { await released; await route.continue(); });
        },
      });
      await page.waitForFunction(() => { const i = document.getElementById('first-picture'); return i && i.complete && i.naturalWidth > 0; }, null, { timeout: 30_000 });
      await settle(page);
      const shown = await page.evaluate(async () => {
        const img = document.getElementById('first-picture');
        const label = document.getElementById('first-picture-label');
        const r = img.getBoundingClientRect();
        const l = label.getBoundingClientRect();
        // The picture's pixels as decoded (the page's CSP lets no script fetch a blob: URL).
        const c = Object.assign(document.createElement('canvas'), { width: img.naturalWidth, height: img.naturalHeight });
        c.getContext('2d').drawImage(img, 0, 0);
        const bytes = new Uint8Array(await (await new Promise((r) => c.toBlob(r, 'image/png'))).arrayBuffer());
        let bin = '';
        for (let i = 0; i < bytes.length; i += 0x8000) bin += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
        return {
          state: document.body.dataset.state, placeholder: document.body.dataset.placeholder ?? null, source: img.dataset.source, alt: img.alt, src: img.src,
          label: label.textContent, labelVisible: l.width > 0 && l.height > 0 && document.elementFromPoint(l.left + l.width / 2, l.top + l.height / 2) === label,
          rect: [r.left, r.top, r.width, r.height], labelRect: [l.left - r.left, l.top - r.top, l.width, l.height], natural: [img.naturalWidth, img.naturalHeight],
          png: btoa(bin),
        };
      });
      const picture = path.join(out, `first-picture-${name}-${link}-${which}.png`);
      await page.screenshot({ path: picture, clip: { x: 0, y: 0, width: shown.natural[0], height: shown.natural[1] } });
      const fetched = path.join(out, `first-picture-${name}-${link}-${which}-fetched.png`);
      fs.writeFileSync(fetched, Buffer.from(shown.png, 'base64'));
      delete shown.png;
      release();
      await page.waitForFunction(() => document.body.dataset.state !== 'loading', null, { timeout: 60_000 });
      await settle(page);
      const after = await page.evaluate(() => ({
        state: document.body.dataset.state, placeholder: document.body.dataset.placeholder ?? null,
        picture: !!document.getElementById('first-picture'), label: !!document.getElementById('first-picture-label'),
        log: window.__firstPicture,
      }));
      const liveFile = path.join(out, `first-picture-${name}-${link}-${which}-live.png`);
      await page.screenshot({ path: liveFile, clip: { x: 0, y: 0, width: shown.natural[0], height: shown.natural[1] } });
      await page.close();
      result.held[`${name}/${link}`] = { scene: name, shown, after, picture, fetched, live: liveFile, errors };
    }
    // The control: the live frame of the scene with its lights 3 % brighter.
    const { page } = await open(`${base}/?frame=1#scene=${fragment(JSON.stringify(brighter))}`);
    await settle(page);
    const size = await page.evaluate(() => [document.getElementById('view').width, document.getElementById('view').height]);
    const file = path.join(out, `first-picture-${name}-brighter-${which}.png`);
    await page.screenshot({ path: file, clip: { x: 0, y: 0, width: size[0], height: size[1] } });
    await page.close();
    result.held[`${name}/brighter`] = { scene: name, live: file };
  }
  // A link too long for a request line (over the page's 6000 characters: the custom shader's
  // scene, its WGSL with a comment of random digits) has its picture posted (a blob: URL).
  {
    const scene = JSON.parse(sceneText('custom-wgsl'));
    let digits = '';
    while (digits.length < 4000) digits += Math.random().toString(16).slice(2);
    scene.shader.wgsl += `\n// ${digits}\n`;
    const payload = fragment(JSON.stringify(scene));
    const { page, errors } = await open(`${base}/?frame=1#scene=${payload}`, {
      waitReady: false,
      before: async (p) => { await p.route(/\.wasm$/, () => {}); },
    });
    await page.waitForFunction(() => { const i = document.getElementById('first-picture'); return i && i.complete && i.naturalWidth > 0; }, null, { timeout: 30_000 });
    result.long = { length: payload.length, errors, ...(await page.evaluate(() => ({ src: document.getElementById('first-picture').src, placeholder: document.body.dataset.placeholder ?? null }))) };
    await page.close();
  }
  // The full page at 1280 × 900, nothing held; and the control, the server's render refused.
  for (const [key, refuse] of [['page', false], ['refused', true]]) {
    const { page, errors, state } = await open(`${base}/?live=0`, {
      before: async (p) => {
        await p.addInitScript(firstPictureWatch);
        if (refuse) await p.route('**/api/render', (route) => route.fulfill({ status: 503, body: 'refused by the test' }));
      },
    });
    await settle(page);
    result[key] = { state, errors, ...(await page.evaluate(() => ({ log: window.__firstPicture, placeholder: document.body.dataset.placeholder ?? null, picture: !!document.getElementById('first-picture') }))) };
    await page.close();
  }
  return result;
});

// 25. Layout at the sizes of issue 24, item 11: the header's rows (children grouped by their
// vertical extent) at 1280 and 420 px, the gap between the frame and the panel at 1920 px,
// each colour triplet's (and vector's) number fields on one row at 420 px; each measure also
// taken on a deliberately broken page (a header narrowed to 700 px, the old two columns, a
// triplet let wrap in 120 px) as its control.
const layoutMeasures = () => {
  const rows = (el) => {
    const kids = [...el.children].filter((e) => { const r = e.getBoundingClientRect(); return r.width > 0 && r.height > 0; }).map((e) => e.getBoundingClientRect()).sort((a, b) => a.top - b.top);
    let count = 0;
    let bottom = -Infinity;
    for (const r of kids) {
      if (r.top >= bottom - 0.5) { count++; bottom = r.bottom; } else bottom = Math.max(bottom, r.bottom);
    }
    return count;
  };
  const header = document.querySelector('header');
  const canvas = document.getElementById('view').getBoundingClientRect();
  const side = document.getElementById('side').getBoundingClientRect();
  const triplets = [...document.querySelectorAll('#panels .rgb, #panels .vec')].filter((e) => e.offsetParent !== null).map((e) => ({
    path: e.querySelector('input.num')?.dataset.path ?? '',
    tops: [...new Set([...e.querySelectorAll('input.num')].map((i) => i.offsetTop))],
  }));
  return {
    headerRows: rows(header), headerHeight: header.getBoundingClientRect().height,
    gap: side.left - canvas.right, canvas: [canvas.left, canvas.width], side: [side.left, side.width],
    triplets, split: triplets.filter((t) => t.tops.length !== 1).map((t) => t.path),
    scrollWidth: document.documentElement.scrollWidth,
  };
};
await check('layout-fit', async () => {
  const { page, errors } = await open(`${base}/?live=0`);
  // Every section of the Scene tab open, as a person opens them (a click on each closed one).
  for (const summary of await page.$$('#panels details.panel:not([open]) > summary')) await summary.click();
  const result = {};
  for (const [width, height] of [[1280, 800], [1920, 1080], [420, 900]]) {
    await page.setViewportSize({ width, height });
    await settle(page);
    await settle(page);
    result[width] = await page.evaluate(layoutMeasures);
    await page.screenshot({ path: path.join(out, `layout-fit-${width}-${which}.png`) });
  }
  // The controls, each on a page broken on purpose (and put back).
  await page.setViewportSize({ width: 1280, height: 800 });
  await settle(page);
  result.controls = {};
  await page.evaluate(() => { document.querySelector('header').style.width = '700px'; });
  result.controls.narrowHeader = (await page.evaluate(layoutMeasures)).headerRows;
  await page.evaluate(() => { document.querySelector('header').style.width = ''; });
  await page.setViewportSize({ width: 1920, height: 1080 });
  await settle(page);
  const columns = await page.evaluate(() => { const m = document.querySelector('main'); const was = m.style.gridTemplateColumns; m.style.gridTemplateColumns = 'minmax(0, 1fr) minmax(380px, 620px)'; return was; });
  result.controls.oldColumns = (await page.evaluate(layoutMeasures)).gap;
  await page.evaluate((was) => { document.querySelector('main').style.gridTemplateColumns = was; }, columns);
  await page.setViewportSize({ width: 420, height: 900 });
  await settle(page);
  // A triplet allowed to wrap again, as before the fix, in 120 px.
  await page.evaluate(() => { const t = document.querySelector('#panels .rgb .triplet'); t.style.flexWrap = 'wrap'; t.style.width = '120px'; });
  result.controls.squeezed = (await page.evaluate(layoutMeasures)).split.length;
  await page.evaluate(() => { const t = document.querySelector('#panels .rgb .triplet'); t.style.flexWrap = ''; t.style.width = ''; });
  await page.close();
  return { ...result, errors };
});

// 26. The console (issue 24, item 11): what a load says, every message of every type, with the
// editors shown (the Shader and JSON tabs clicked); then the same tab reloaded.
await check('console', async () => {
  const { page, messages, state } = await open(`${base}/?live=0`);
  const loads = [];
  for (const load of ['first', 'reload']) {
    if (load === 'reload') {
      messages.length = 0;
      await page.reload();
      await page.waitForFunction(() => document.body.dataset.state !== 'loading', null, { timeout: 60_000 });
    }
    await page.click('#tabs [data-tab="shader"]');
    await page.waitForFunction(() => window.shadelab.shaderText()?.length > 0, null, { timeout: 10_000 });
    await page.click('#tabs [data-tab="json"]');
    await settle(page);
    await page.waitForTimeout(300);
    loads.push({ load, state: await page.evaluate(() => document.body.dataset.state), messages: [...messages] });
  }
  await page.close();
  return { state, loads };
});

report.ms = Date.now() - started;
await context.close();
fs.rmSync(userDataDir, { recursive: true, force: true });
fs.writeFileSync(path.join(out, `report-${which}.json`), JSON.stringify(report, null, 2));
console.log(`driver ${which}: ${Object.entries(report.checks).map(([k, v]) => `${k} ${v.ok ? 'ran' : 'FAILED TO RUN'} (${v.ms} ms)`).join(', ')}; ${report.ms} ms`);
