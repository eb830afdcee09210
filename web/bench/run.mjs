// The browser benchmark (not a test): time to first frame and steady frame time at 512² for
// 1, 4 and 16 point lights, shadelab on WebGPU and on WebGL2 beside three.js
// MeshPhongMaterial on the same two paths (WebGLRenderer and WebGPURenderer), all in the same
// headless Chromium, in one run; each path's floor (the same sphere and readback with a
// fragment shader that writes a constant); and the renderer's files as the browser receives
// them.
//   scripts/build-web --bench && node web/bench/run.mjs [--runs 3] [--write-docs]
// Serves static/ itself on 127.0.0.1 the way `shadelab serve` does (the precompressed .br or
// .gz copy when the browser accepts it) and prints Markdown tables; --write-docs also puts them
// into README.md and docs/performance.md between <!-- browser-bench:begin --> and
// <!-- browser-bench:end -->.
import { fileURLToPath } from 'node:url';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { arg, browserVersion, chromium, common, executablePath, flags } from '../chromium.mjs';
import { median, writeSection } from './report.mjs';
import { serveStatic } from './serve.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, '../..');
const statics = path.join(root, 'static');
const runs = Number(arg('runs', 3)) || 3;
const writeDocs = process.argv.includes('--write-docs');

for (const f of ['pkg/shadelab_webgpu_bg.wasm', 'pkg/shadelab_web_bg.wasm', 'bench/three.bundle.js', 'bench/three-webgpu.bundle.js']) {
  if (!fs.existsSync(path.join(statics, f))) {
    console.error(`static/${f} is missing: run scripts/build-web --bench first`);
    process.exit(1);
  }
}

const server = await serveStatic(statics);
const { base } = server;

const configs = [
  { id: 'shadelab-webgpu', label: 'shadelab · WebGPU', path: 'WebGPU', engine: 'shadelab', flags: flags.webgpu, query: '' },
  { id: 'shadelab-webgl', label: 'shadelab · WebGL2', path: 'WebGL2', engine: 'shadelab', flags: common, query: '&backend=webgl' },
  { id: 'three-webgl', label: 'three.js MeshPhongMaterial · WebGL2', path: 'WebGL2', engine: 'three', flags: common, query: '' },
  { id: 'three-webgpu', label: 'three.js MeshPhongMaterial · WebGPU (WebGPURenderer)', path: 'WebGPU', engine: 'three-webgpu', flags: flags.webgpu, query: '' },
];
// The floor: one light, a constant fragment shader (shadelab: a custom WGSL shader; three.js:
// MeshBasicMaterial), the same sphere, pass and readback.
const scenarios = [
  { key: '1', lights: 1, query: '' },
  { key: '4', lights: 4, query: '' },
  { key: '16', lights: 16, query: '' },
  { key: 'floor', lights: 1, query: '&floor=1' },
];
const samples = {}; // `${config}/${scenario}` → [result]
// Runs interleave the engines (a run is every config once), so that a slow spell of the
// machine lands on all of them rather than on one.
for (let run = 0; run < runs; run++) {
  for (const c of configs) {
    const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'shadelab-bench-'));
    const context = await chromium.launchPersistentContext(userDataDir, { executablePath, args: c.flags, viewport: { width: 900, height: 600 } });
    for (const s of scenarios) {
      const page = await context.newPage();
      // A fresh load each time; the browser's HTTP and code caches are bypassed (no-store).
      await page.goto(`${base}/bench/?engine=${c.engine}&lights=${s.lights}${c.query}${s.query}`);
      await page.waitForFunction(() => window.benchResult, null, { timeout: 120_000 });
      const r = await page.evaluate(() => window.benchResult);
      await page.close();
      if (r.error) throw new Error(`${c.label}, ${s.key}: ${r.error}`);
      (samples[`${c.id}/${s.key}`] ||= []).push(r);
      console.error(`run ${run + 1}/${runs} ${c.label}, ${s.key}: first ${r.firstFrameMs.toFixed(0)} ms, frame ${r.frameMs.toFixed(1)} ms`);
    }
    await context.close();
    fs.rmSync(userDataDir, { recursive: true, force: true });
  }
}

const stat = (config, scenario, field) => {
  const xs = (samples[`${config}/${scenario}`] || []).map((r) => r[field]).filter((v) => v != null && Number.isFinite(v));
  return xs.length ? median(xs) : null;
};

// The real server for the transfer sizes: `shadelab serve` from the release build when there
// is one (its compression, content-hashed names and page as users get them), else this
// script's own server (precompressed copies only; the table says which).
async function shadelabServer() {
  const exe = path.join(process.env.CARGO_TARGET_DIR || path.join(root, 'target'), 'release', 'shadelab');
  if (!fs.existsSync(exe)) return null;
  const data = fs.mkdtempSync(path.join(os.tmpdir(), 'shadelab-bench-data-'));
  const child = spawn(exe, ['serve', '--addr', '127.0.0.1:0', '--data', data, '--static', statics], { stdio: ['ignore', 'pipe', 'ignore'] });
  const url = await new Promise((resolve) => {
    let text = '';
    child.stdout.on('data', (chunk) => {
      text += chunk;
      const m = /shadelab: listening on (\S+)/.exec(text);
      if (m) resolve(m[1]);
    });
    child.on('exit', () => resolve(null));
    setTimeout(() => resolve(null), 30_000);
  });
  if (!url) { child.kill(); return null; }
  return { url, stop: () => { child.kill(); fs.rmSync(data, { recursive: true, force: true }); } };
}

// What the browser receives for the playground's renderer and page scripts: the page is
// loaded once and every response's body size as sent is read from the network layer.
async function transfers(from) {
  const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'shadelab-bench-'));
  const context = await chromium.launchPersistentContext(userDataDir, { executablePath, args: flags.webgpu, viewport: { width: 1280, height: 900 } });
  const page = await context.newPage();
  const seen = [];
  page.on('requestfinished', async (request) => {
    const response = await request.response();
    if (!response) return;
    const sizes = await request.sizes();
    seen.push({ url: new URL(request.url()).pathname, encoding: response.headers()['content-encoding'] || 'identity', sent: sizes.responseBodySize, accept: (await request.allHeaders())['accept-encoding'] || '' });
  });
  await page.goto(`${from}/`);
  // The page reaches a state (ready, or an error when the server has no API) once the wasm is in.
  await page.waitForFunction(() => document.body.dataset.state !== 'loading', null, { timeout: 120_000 });
  await page.waitForTimeout(500);
  await context.close();
  fs.rmSync(userDataDir, { recursive: true, force: true });
  return seen.filter((s) => /\.(wasm|js|css|html)$|\/$/.test(s.url));
}
const real = await shadelabServer();
const received = await transfers(real ? real.url : base);
if (real) real.stop();
server.close();

const version = await browserVersion();
const ms = (v, digits = 1) => (v == null ? '—' : `${v.toFixed(digits)} ms`);
const ratio = (a, b) => (a == null || b == null ? '—' : `${(a / b).toFixed(2)}×`);
const lines = [];
const out = (s = '') => lines.push(s);
out(`\`node web/bench/run.mjs --runs ${runs}\`, ${new Date().toISOString().slice(0, 10)}, ${os.cpus().length} cores (${os.cpus()[0].model.trim()}), headless Chromium ${version} on SwiftShader (no GPU), 512², median of ${runs} loads × 30 frames. A frame is done when its centre pixel has been read back to script (drawImage into a 2D canvas, then getImageData): the same for every engine and path.`);
out();
out('| renderer | lights | first frame | steady frame | × its floor | GPU (timestamps) | script + wasm |');
out('|---|---:|---:|---:|---:|---:|---:|');
for (const c of configs) {
  const floor = stat(c.id, 'floor', 'frameMs');
  for (const s of scenarios) {
    const frame = stat(c.id, s.key, 'frameMs');
    out(`| ${c.label} | ${s.key === 'floor' ? 'floor' : s.lights} | ${ms(stat(c.id, s.key, 'firstFrameMs'), 0)} | ${ms(frame)} | ${s.key === 'floor' ? '1.00×' : ratio(frame, floor)} | ${ms(stat(c.id, s.key, 'gpuMs'))} | ${ms(stat(c.id, s.key, 'renderCallMs'))} |`);
  }
}
out();
out('Each ratio is shadelab\'s median over three.js\'s, same run (under 1.00× means shadelab is faster):');
out();
out('| path | lights | steady frame vs three.js WebGL2 | vs three.js on the same path | first frame vs three.js WebGL2 | vs the same path |');
out('|---|---:|---:|---:|---:|---:|');
for (const c of configs.filter((c) => c.engine === 'shadelab')) {
  const peer = configs.find((p) => p.engine !== 'shadelab' && p.path === c.path);
  for (const s of scenarios.filter((s) => s.key !== 'floor')) {
    const f = (id, field) => stat(id, s.key, field);
    out(`| ${c.path} | ${s.lights} | ${ratio(f(c.id, 'frameMs'), f('three-webgl', 'frameMs'))} | ${ratio(f(c.id, 'frameMs'), f(peer.id, 'frameMs'))} | ${ratio(f(c.id, 'firstFrameMs'), f('three-webgl', 'firstFrameMs'))} | ${ratio(f(c.id, 'firstFrameMs'), f(peer.id, 'firstFrameMs'))} |`);
  }
}
out();
out('Where the first frame goes (1 light; ms from navigation start, medians: the glue or bundle imported, the wasm compiled, the device open, the scene loaded with its pipelines, the first frame drawn, and its pixel read back):');
out();
out('| renderer | script | wasm | device | scene | drawn | read back |');
out('|---|---:|---:|---:|---:|---:|---:|');
for (const c of configs) {
  const results = samples[`${c.id}/1`] || [];
  const mark = (name) => {
    const xs = results.map((r) => r.marks?.[name]).filter((v) => Number.isFinite(v));
    return xs.length ? `${median(xs).toFixed(0)}` : '—';
  };
  out(`| ${c.label} | ${mark('script')} | ${mark('wasm')} | ${mark('device')} | ${mark('scene')} | ${mark('drawn')} | ${ms(stat(c.id, '1', 'firstFrameMs'), 0).replace(' ms', '')} |`);
}
out();
const raw = (p) => { try { return fs.statSync(path.join(statics, p)).size; } catch { return null; } };
out(`The playground's files as this browser received them from ${real ? '`shadelab serve` (the release build)' : 'the bench\'s own server (no release build of shadelab found: precompressed copies only, the rest as is)'}, loading \`/\`; it sent \`Accept-Encoding: ${received.find((r) => r.url.endsWith('.wasm'))?.accept || '?'}\`:`);
out();
out('| file | raw | as sent | encoding |');
out('|---|---:|---:|---|');
let rendererSent = 0; let rendererRaw = 0;
for (const r of received) {
  const rel = r.url === '/' ? 'index.html' : r.url.replace(/^\//, '');
  const size = raw(rel);
  if (/^\/pkg\/.*\.(js|wasm)$/.test(r.url)) { rendererSent += r.sent; rendererRaw += size || 0; }
  out(`| ${r.url} | ${size == null ? '—' : size.toLocaleString('en')} B | ${r.sent.toLocaleString('en')} B | ${r.encoding} |`);
}
out(`| **renderer (wasm + glue)** | ${rendererRaw.toLocaleString('en')} B | **${rendererSent.toLocaleString('en')} B** | |`);
const threeRaw = raw('bench/three.bundle.js');
out();
out(`For scale: three.js as the bench page uses it (esbuild, tree-shaken, minified): ${threeRaw.toLocaleString('en')} B raw (WebGLRenderer), ${raw('bench/three-webgpu.bundle.js').toLocaleString('en')} B (WebGPURenderer).`);

const text = lines.join('\n');
console.log(text);
if (writeDocs) {
  writeSection(root, ['README.md', 'docs/performance.md'], 'browser-bench', text);
}
