// The first-frame bench (an experiment tool, not a test): where a page's first frame goes, from
// navigation start, for shadelab's builds and V8 settings beside three.js in the same run.
//   scripts/build-web --bench && node web/bench/first-frame.mjs [--loads 5] [--backend webgl|webgpu]
//       [--lights 1] [--old DIR] [--js-flags 'FLAGS|FLAGS'] [--trace]
// Each load opens a fresh browser per variant and loads the bench page twice in it: the first
// page pays the browser's own start (its GPU process, SwiftShader), the second does not. Variants:
// this checkout's build (static/pkg/), the build in `--old DIR` (a static/pkg/ of another
// revision: shadelab_web*.js and *_bg.wasm), each V8 flag set of `--js-flags` (`|` between sets,
// e.g. `--no-wasm-lazy-compilation`), and three.js (MeshPhongMaterial, WebGLRenderer). With
// `--trace`, every shadelab page is traced (Chrome's `v8.wasm` category) for the time the main
// thread spent compiling wasm functions on their first call (`wasm.CompileLazy`); the tracing
// itself slows those pages, so their other columns are not to be compared with an untraced run.
//
// `--first-picture` measures the playground's first picture instead (docs/performance.md#the-first-picture):
//   scripts/build-web --bench && node web/bench/first-frame.mjs --first-picture [--loads 10]
//       [--backend webgl|webgpu] [--write-docs]
// It starts `shadelab serve` (the release build in $CARGO_TARGET_DIR, else the debug one) on the
// checkout's static/, stores the bench scene (1 light), and loads, interleaved, in a fresh
// browser each, twice in each: the playground at `/s/{id}` (the server's `render.png`) and at
// `/#scene=` (`GET /api/render.png?scene=`, asked for by the page's inline script), three.js's bench page, and that page again as the A/A
// control. The server's renders are cached from the first load on, as they are for every
// visitor after the first. The first picture is timed two ways: read back — the server's
// render decoded and its centre pixel read back to script (drawImage into a 2D canvas, then
// getImageData), three.js's rule for its first frame (drawn and read back), so the two compare
// alike — and painted: the Element Timing entry of `img#first-picture` (`elementtiming`), its
// `renderTime`, when a frame holding it was presented (a frame or so later). The live frame is
// when the page says `data-state=ready` (presented). Each is a median of the
// loads with its 95 % interval, and the ratio to three.js's first frame is the median of the
// per-load ratios (a load is every variant once), with its interval. `--write-docs` puts the
// table into docs/performance.md and README.md between <!-- first-picture:begin --> and
// <!-- first-picture:end -->.
import { fileURLToPath } from 'node:url';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { arg, browserVersion, chromium, common, executablePath, flags } from '../chromium.mjs';
import { median, medianInterval, utcMinute, writeSection } from './report.mjs';
import { serveStatic } from './serve.mjs';

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
const statics = path.join(root, 'static');
const loads = Number(arg('loads', 5));
const backend = arg('backend', 'webgl');
const lights = Number(arg('lights', 1));
const old = arg('old');
const jsFlags = arg('js-flags', '').split('|').filter(Boolean);
const trace = process.argv.includes('--trace');
const browserFlags = backend === 'webgl' ? common : flags.webgpu;
const pkgPrefix = backend === 'webgl' ? 'shadelab_web' : 'shadelab_webgpu';
if (old && !fs.existsSync(path.join(old, `${pkgPrefix}_bg.wasm`))) {
  console.error(`first-frame.mjs: ${old} has no ${pkgPrefix}_bg.wasm`);
  process.exit(2);
}

if (process.argv.includes('--first-picture')) {
  await firstPicture();
  process.exit(0);
}

const current = await serveStatic(statics);
const previous = old ? await serveStatic(statics, { '/pkg/': path.resolve(old) }) : null;
const variants = [
  { name: 'new', engine: 'shadelab', server: current, jsFlags: null },
  ...(previous ? [{ name: 'old', engine: 'shadelab', server: previous, jsFlags: null }] : []),
  ...jsFlags.map((f) => ({ name: `new ${f}`, engine: 'shadelab', server: current, jsFlags: f })),
  { name: 'three.js', engine: 'three', server: current, jsFlags: null },
];

const samples = {}; // `${variant}/${page}` → [{ result, lazy }]

/** The main thread's wasm.CompileLazy events of a trace: their count and wall ms. */
function lazyCompiles(events) {
  const main = new Set(events.filter((e) => e.ph === 'M' && e.name === 'thread_name' && e.args.name === 'CrRendererMain').map((e) => `${e.pid}:${e.tid}`));
  const lazy = events.filter((e) => e.name === 'wasm.CompileLazy' && main.has(`${e.pid}:${e.tid}`));
  return { count: lazy.length, wallMs: lazy.reduce((a, e) => a + e.dur, 0) / 1000 };
}

async function load(context, variant) {
  const page = await context.newPage();
  const traced = trace && variant.engine === 'shadelab';
  const cdp = traced ? await context.newCDPSession(page) : null;
  const events = [];
  let complete = null;
  if (cdp) {
    cdp.on('Tracing.dataCollected', (e) => events.push(...e.value));
    complete = new Promise((r) => cdp.once('Tracing.tracingComplete', r));
    await cdp.send('Tracing.start', { traceConfig: { includedCategories: ['v8.wasm', '__metadata'] }, transferMode: 'ReportEvents' });
  }
  const query = `engine=${variant.engine}&lights=${lights}&frames=1${backend === 'webgl' && variant.engine === 'shadelab' ? '&backend=webgl' : ''}`;
  await page.goto(`${variant.server.base}/bench/?${query}`);
  await page.waitForFunction(() => window.benchResult, null, { timeout: 120_000 });
  const result = await page.evaluate(() => window.benchResult);
  if (cdp) {
    await cdp.send('Tracing.end');
    await complete;
  }
  await page.close();
  return { result, lazy: traced ? lazyCompiles(events) : null };
}

// Loads interleave the variants, so that a slow spell of the machine lands on all of them.
for (let i = 0; i < loads; i++) {
  for (const v of variants) {
    const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'shadelab-first-'));
    const args = [...browserFlags, ...(v.jsFlags ? [`--js-flags=${v.jsFlags}`] : [])];
    const context = await chromium.launchPersistentContext(userDataDir, { executablePath, args, viewport: { width: 900, height: 600 } });
    for (const page of ['first', 'second']) {
      const s = await load(context, v);
      (samples[`${v.name}/${page}`] ||= []).push(s);
      console.error(`load ${i + 1}/${loads} ${v.name}, ${page} page: first frame ${s.result.firstFrameMs.toFixed(0)} ms${s.lazy ? `, lazy compiles ${s.lazy.count} (${s.lazy.wallMs.toFixed(0)} ms)` : ''}`);
    }
    await context.close();
    fs.rmSync(userDataDir, { recursive: true, force: true });
  }
}
current.close();
previous?.close();

const stat = (key, f) => median(samples[key].map(f));
const ms = (x) => (x == null || !Number.isFinite(x) ? '—' : `${Math.round(x)}`);
const chromiumVersion = await browserVersion();
const stamp = utcMinute();
const command = `node web/bench/first-frame.mjs --loads ${loads} --backend ${backend} --lights ${lights}${old ? ' --old DIR' : ''}${jsFlags.length ? ` --js-flags '${jsFlags.join('|')}'` : ''}${trace ? ' --trace' : ''}`;
console.log(`\`${command}\`, ${stamp} UTC, ${os.cpus().length} cores, headless Chromium ${chromiumVersion}, the ${backend === 'webgl' ? 'WebGL2' : 'WebGPU'} path, ${lights} light${lights === 1 ? '' : 's'}, medians of ${loads} fresh browsers. Milestones in ms from navigation start; the phases are the steps between them (device: the wasm compiled → the device open; scene: → the scene loaded with its pipelines; drawn: → the first frame submitted; read back: → its pixel in script).${trace ? " Lazy compiles: the main thread's first-call compiles of wasm functions (V8's `wasm.CompileLazy`), count and wall time, from a trace that slows the page it records." : ''}\n`);
console.log(`| variant | page | first frame | vs three.js | script | wasm | device | scene | drawn | read back |${trace ? ' lazy compiles |' : ''}`);
console.log(`|---|---|---:|---:|---:|---:|---:|---:|---:|---:|${trace ? '---:|' : ''}`);
for (const page of ['first', 'second']) {
  const three = stat(`three.js/${page}`, (s) => s.result.firstFrameMs);
  for (const v of variants) {
    const key = `${v.name}/${page}`;
    const first = stat(key, (s) => s.result.firstFrameMs);
    const mark = (m) => (samples[key][0].result.marks[m] == null ? null : stat(key, (s) => s.result.marks[m]));
    const phase = (a, b) => (mark(a) == null || mark(b) == null ? null : stat(key, (s) => s.result.marks[b] - s.result.marks[a]));
    const lazy = !trace ? '' : samples[key][0].lazy ? ` ${stat(key, (s) => s.lazy.count)} (${ms(stat(key, (s) => s.lazy.wallMs))} ms) |` : ' — |';
    console.log(`| ${v.name} | ${page} in its browser | ${ms(first)} | ${(first / three).toFixed(2)}× | ${ms(mark('script'))} | ${ms(phase('script', 'wasm'))} | ${ms(phase(v.engine === 'three' ? 'script' : 'wasm', 'device'))} | ${ms(phase('device', 'scene'))} | ${ms(phase(mark('scene') == null ? 'device' : 'scene', 'drawn'))} | ${ms(stat(key, (s) => s.result.firstFrameMs - s.result.marks.drawn))} |${lazy}`);
  }
}

/** `shadelab serve` on the checkout's static/ with a fresh store: its base URL and a stop. */
async function shadelabServe() {
  const target = process.env.CARGO_TARGET_DIR || path.join(root, 'target');
  const exe = ['release', 'debug'].map((p) => path.join(target, p, 'shadelab')).find((f) => fs.existsSync(f));
  if (!exe) throw new Error(`no shadelab binary in ${target}/{release,debug}: cargo build --release`);
  const data = fs.mkdtempSync(path.join(os.tmpdir(), 'shadelab-first-picture-'));
  const child = spawn(exe, ['serve', '--addr', '127.0.0.1:0', '--data', data, '--static', statics, '--no-lab'], { stdio: ['ignore', 'pipe', 'ignore'] });
  const url = await new Promise((resolve) => {
    let text = '';
    child.stdout.on('data', (chunk) => {
      text += chunk;
      const m = /shadelab: listening on (\S+)/.exec(text);
      if (m) resolve(m[1]);
    });
    child.on('exit', () => resolve(null));
    setTimeout(() => resolve(null), 60_000);
  });
  if (!url) { child.kill(); throw new Error(`${exe} serve did not start`); }
  return { url, build: path.basename(path.dirname(exe)), stop: () => { child.kill(); fs.rmSync(data, { recursive: true, force: true }); } };
}

/** In the playground page, from its first moment, when the server's picture was (1) decoded
 * and its centre pixel read back to script — three.js's rule for its first frame (drawn and
 * read back), so the two compare alike — and (2) painted: its Element Timing entry's
 * `renderTime` (`img#first-picture` carries `elementtiming`), a frame or so later; and when
 * the live frame is ready (ms from navigation start). */
function watchFirstPicture() {
  window.__bench = {};
  new PerformanceObserver((list) => {
    for (const e of list.getEntries()) {
      if (e.identifier === 'first-picture' && !window.__bench.painted) window.__bench.painted = e.renderTime || e.loadTime;
    }
  }).observe({ type: 'element', buffered: true });
  new MutationObserver((records) => {
    for (const rec of records) {
      for (const n of rec.addedNodes) {
        if (n.id !== 'first-picture' || window.__bench.seen) continue;
        window.__bench.seen = true;
        n.decode().then(() => {
          const c = document.createElement('canvas');
          c.width = c.height = 1;
          const g = c.getContext('2d', { willReadFrequently: true });
          g.drawImage(n, n.naturalWidth / 2, n.naturalHeight / 2, 1, 1, 0, 0, 1, 1);
          g.getImageData(0, 0, 1, 1);
          window.__bench.picture = performance.now();
        }, () => {});
      }
    }
    if (document.body?.dataset.state === 'ready' && !window.__bench.live) window.__bench.live = performance.now();
  }).observe(document, { subtree: true, childList: true, attributes: true, attributeFilter: ['data-state'] });
}

async function firstPicture() {
  const n = Number(arg('loads', 10));
  const server = await shadelabServe();
  const { shadelabScene } = await import(new URL('../../static/bench/scene.js', import.meta.url));
  const sceneText = JSON.stringify(shadelabScene(lights));
  const post = async (route, body) => {
    const r = await fetch(new URL(route, server.url), { method: 'POST', headers: { 'content-type': 'application/json' }, body });
    if (!r.ok) throw new Error(`POST ${route}: HTTP ${r.status}`);
    return r;
  };
  const { id } = await (await post('/api/scenes', sceneText)).json();
  const { deflateRawSync } = await import('node:zlib');
  const hash = deflateRawSync(Buffer.from(sceneText)).toString('base64url');
  const webgl = backend === 'webgl' ? '?backend=webgl' : '';
  const pages = [
    { name: 'playground, /s/{id} (render.png)', engine: 'shadelab', url: `${server.url}/s/${id}${webgl}` },
    { name: 'playground, #scene= (GET /api/render.png?scene=)', engine: 'shadelab', url: `${server.url}/${webgl}#scene=${hash}` },
    { name: 'three.js', engine: 'three', url: `${server.url}/bench/index.html?engine=three&lights=${lights}&frames=1` },
    // The A/A control: the same page again, as a variant of its own: its ratio says how far the
    // method's noise alone moves a ratio from 1.
    { name: 'three.js again (A/A control)', engine: 'three', control: true, url: `${server.url}/bench/index.html?engine=three&lights=${lights}&frames=1` },
  ];
  const got = {}; // `${variant}/${page}` → [{ picture, live }]
  for (let i = 0; i < n; i++) {
    for (const v of pages) {
      const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'shadelab-first-'));
      const context = await chromium.launchPersistentContext(userDataDir, { executablePath, args: browserFlags, viewport: { width: 1280, height: 800 } });
      for (const which of ['first', 'second']) {
        const page = await context.newPage();
        let s;
        if (v.engine === 'three') {
          await page.goto(v.url);
          await page.waitForFunction(() => window.benchResult, null, { timeout: 120_000 });
          const r = await page.evaluate(() => window.benchResult);
          if (r.error) throw new Error(`three.js: ${r.error}`);
          s = { picture: r.firstFrameMs, painted: null, live: r.firstFrameMs };
        } else {
          await page.addInitScript(watchFirstPicture);
          await page.goto(v.url);
          await page.waitForFunction(() => window.__bench?.live, null, { timeout: 120_000 });
          s = await page.evaluate(() => window.__bench);
          // No picture came before the live frame: the live frame is the first picture.
          if (!s.picture) s.picture = s.live;
          if (!s.painted) s.painted = s.live;
        }
        await page.close();
        (got[`${v.name}/${which}`] ||= []).push(s);
        console.error(`load ${i + 1}/${n} ${v.name}, ${which} page: first picture ${s.picture.toFixed(0)} ms${s.painted ? ` (painted ${s.painted.toFixed(0)})` : ''}, live ${s.live.toFixed(0)} ms`);
      }
      await context.close();
      fs.rmSync(userDataDir, { recursive: true, force: true });
    }
  }
  server.stop();
  const chromiumVersion = await browserVersion();
  const fmt = (x) => `${Math.round(x.median)} [${Math.round(x.lo)}, ${Math.round(x.hi)}]`;
  const ratio = (x) => `${x.median.toFixed(2)}× [${x.lo.toFixed(2)}, ${x.hi.toFixed(2)}]`;
  const coverage = medianInterval(Array.from({ length: n }, (_, i) => i)).coverage;
  const lines = [];
  lines.push(`\`node web/bench/first-frame.mjs --first-picture --loads ${n} --backend ${backend} --lights ${lights}\`, ${utcMinute()} UTC, ${os.cpus().length} cores, headless Chromium ${chromiumVersion}, the ${backend === 'webgl' ? 'WebGL2' : 'WebGPU'} path, the bench scene (${lights} light, 512²), \`shadelab serve\` (${server.build} build), its renders cached after the first load. The first picture read back: the server's render decoded and its centre pixel read back to script (three.js's rule for its first frame); painted: its Element Timing \`renderTime\`; the live frame: \`data-state=ready\`. ms from navigation start: median [95 % interval] of ${n} fresh browsers (the interval covers ${(coverage * 100).toFixed(1)} %), each variant once per load, interleaved; the ratio is the median of the per-load ratios to three.js's first frame on the same page of its browser.`);
  lines.push('');
  lines.push('| page | variant | first picture: read back | × three.js\'s first frame | painted | × three.js\'s first frame | live frame ready | × three.js\'s first frame |');
  lines.push('|---|---|---:|---:|---:|---:|---:|---:|');
  for (const which of ['first', 'second']) {
    const three = got[`three.js/${which}`].map((s) => s.picture);
    for (const v of pages) {
      const xs = got[`${v.name}/${which}`];
      const pic = medianInterval(xs.map((s) => s.picture));
      const of = (f) => ratio(medianInterval(xs.map((s, i) => f(s) / three[i])));
      if (v.engine === 'three' && !v.control) {
        lines.push(`| ${which} in its browser | three.js (its first frame, drawn and read back) | ${fmt(pic)} | 1.00× | — | — | — | — |`);
        continue;
      }
      if (v.control) {
        lines.push(`| ${which} in its browser | ${v.name} | ${fmt(pic)} | ${of((s) => s.picture)} | — | — | — | — |`);
        continue;
      }
      const painted = medianInterval(xs.map((s) => s.painted));
      const live = medianInterval(xs.map((s) => s.live));
      lines.push(`| ${which} in its browser | ${v.name} | ${fmt(pic)} | ${of((s) => s.picture)} | ${fmt(painted)} | ${of((s) => s.painted)} | ${fmt(live)} | ${of((s) => s.live)} |`);
    }
  }
  const text = lines.join('\n');
  console.log(text);
  if (process.argv.includes('--write-docs')) {
    writeSection(root, ['docs/performance.md', 'README.md'], 'first-picture', text);
  }
}
