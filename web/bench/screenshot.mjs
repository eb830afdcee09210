// Server-side renders the way they are usually made today: a headless Chromium opening the
// scene's frame page (/s/{id}?frame=1) and taking a screenshot. Run by `cargo bench --bench
// server` (benches/server.rs), which sets the scene, compares each capture with the server's
// /api/render PNG using the project's metrics, and prints the side-by-side table.
//
//   node web/bench/screenshot.mjs --base URL --id ID --width W --height H --out DIR \
//        [--cold-runs 5] [--warm-runs 15]
//
// Writes DIR/screenshot-W.json: per configuration its timings (ms, one a render) and the file of
// every capture. Asserts nothing about the pictures: the Rust side judges each of them.
//
// Configurations:
// - `cli-*`: `chromium --headless --screenshot=FILE --virtual-time-budget=10000 URL`, a fresh
//   process a render (the one-line way). The page draws asynchronously, so without the
//   virtual-time budget the capture is taken before the first frame.
// - `cold-*`: playwright-core launches Chromium, opens the page, waits until the page says its
//   frame is presented (`body[data-state=ready]`), screenshots the canvas, quits.
// - `warm-*`: one Chromium kept running (a render service); each render a new page in it.
// - `page-*`: one frame page kept open; each render hands it the scene JSON
//   (`window.shadelab.load`), waits for the next drawn frame and screenshots it — the fastest a
//   browser-based render service can be, paying neither page load nor wasm compile.
// Each on the WebGPU path (SwiftShader) and the WebGL2 path (no WebGPU flags).

import { spawnSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

import { arg, chromium, common, executablePath, flags as paths } from '../chromium.mjs';

const base = arg('base');
const id = arg('id');
const width = Number(arg('width'));
const height = Number(arg('height'));
const out = arg('out');
const coldRuns = Number(arg('cold-runs', 5));
const warmRuns = Number(arg('warm-runs', 15));
if (!base || !id || !width || !height || !out) {
  console.error('usage: screenshot.mjs --base URL --id ID --width W --height H --out DIR [--cold-runs N] [--warm-runs N]');
  process.exit(2);
}
fs.mkdirSync(out, { recursive: true });
const url = `${base}/s/${id}?frame=1`;

const tempDir = () => fs.mkdtempSync(path.join(os.tmpdir(), 'shadelab-shot-'));

/** One `chromium --screenshot` process; its wall time. */
function cli(flags, file) {
  const userDataDir = tempDir();
  const t0 = performance.now();
  const r = spawnSync(executablePath, [...flags, `--user-data-dir=${userDataDir}`, `--window-size=${width},${height}`, '--virtual-time-budget=10000', `--screenshot=${file}`, url], { stdio: ['ignore', 'ignore', 'pipe'], timeout: 120_000 });
  const ms = performance.now() - t0;
  fs.rmSync(userDataDir, { recursive: true, force: true });
  if (r.status !== 0 || !fs.existsSync(file)) throw new Error(`chromium --screenshot exited ${r.status}: ${String(r.stderr).slice(-400)}`);
  return ms;
}

/** Opens the frame page in `browser`, waits for its frame and captures the canvas. */
async function capture(browser, file) {
  const page = await browser.newPage({ viewport: { width, height }, deviceScaleFactor: 1 });
  try {
    await page.goto(url);
    await page.waitForFunction(() => document.body.dataset.state !== 'loading', null, { timeout: 60_000 });
    const state = await page.evaluate(() => document.body.dataset.state);
    if (state !== 'ready') {
      const why = await page.evaluate(() => document.getElementById('frame-message')?.textContent || '');
      throw new Error(`the frame page says ${state}: ${why}`);
    }
    // Two animation frames: the drawn frame has been presented and composited.
    await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
    await page.screenshot({ path: file, clip: { x: 0, y: 0, width, height } });
    backends.add(await page.evaluate(() => document.body.dataset.backend));
  } finally {
    await page.close();
  }
}

async function cold(flags, file) {
  const t0 = performance.now();
  const browser = await chromium.launch({ executablePath, args: flags, headless: true });
  try {
    await capture(browser, file);
  } finally {
    await browser.close();
  }
  return performance.now() - t0;
}

/** The frame page kept open: renders `scene` anew in it and captures the canvas; its time. */
async function again(page, scene, file) {
  const t0 = performance.now();
  const before = await page.evaluate(() => window.shadelab.frames());
  const ok = await page.evaluate((json) => window.shadelab.load(json), scene);
  if (!ok) throw new Error('the page refused the scene');
  await page.waitForFunction((n) => window.shadelab.frames() > n, before, { timeout: 60_000, polling: 'raf' });
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  await page.screenshot({ path: file, clip: { x: 0, y: 0, width, height } });
  const ms = performance.now() - t0;
  backends.add(await page.evaluate(() => document.body.dataset.backend));
  return ms;
}

const sceneResponse = await fetch(`${base}/api/scenes/${id}`);
if (!sceneResponse.ok) throw new Error(`GET /api/scenes/${id}: HTTP ${sceneResponse.status}`);
const scene = await sceneResponse.text();

const results = [];
// The backends the pages reported (`body[data-backend]`) during the current configuration;
// the CLI's pages cannot be asked.
let backends = new Set();
async function measure(key, mode, which, runs, once) {
  const entry = { key, mode, path: which, files: [], ms: [] };
  backends = new Set();
  try {
    for (let i = 0; i < runs; i++) {
      const file = path.join(out, `chromium-${key}-${width}-${i}.png`);
      entry.ms.push(await once(file));
      entry.files.push(file);
    }
  } catch (e) {
    entry.error = String(e.message || e);
  }
  entry.backends = [...backends];
  results.push(entry);
  console.error(`chromium ${key} ${width}×${height}: ${entry.error ? `failed: ${entry.error}` : entry.ms.map((m) => m.toFixed(0)).join(' ') + ' ms'}`);
}

for (const [which, flags] of Object.entries(paths)) {
  await measure(`cli-${which}`, 'cli', which, coldRuns, async (file) => cli(flags, file));
  await measure(`cold-${which}`, 'cold', which, coldRuns, (file) => cold(flags, file));
  const browser = await chromium.launch({ executablePath, args: flags, headless: true });
  try {
    const warmFile = path.join(out, `chromium-warm-${which}-${width}-warmup.png`);
    // One render not counted: the browser's first page pays for the wasm compile. (Should it
    // fail, the measured renders fail the same way and report why.)
    await capture(browser, warmFile).catch(() => {});
    await measure(`warm-${which}`, 'warm', which, warmRuns, async (file) => {
      const t0 = performance.now();
      await capture(browser, file);
      return performance.now() - t0;
    });
    const page = await browser.newPage({ viewport: { width, height }, deviceScaleFactor: 1 });
    await page.goto(url);
    await page.waitForFunction(() => document.body.dataset.state !== 'loading', null, { timeout: 60_000 });
    await measure(`page-${which}`, 'page', which, warmRuns, (file) => again(page, scene, file));
  } finally {
    await browser.close();
  }
}

const version = await (async () => {
  const b = await chromium.launch({ executablePath, args: common });
  const v = b.version();
  await b.close();
  return v;
})();
fs.writeFileSync(path.join(out, `screenshot-${width}.json`), JSON.stringify({ chromium: version, url, width, height, results }, null, 2));
