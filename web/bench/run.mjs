// The browser benchmark (not a test): time to first frame and steady frame time at 512² for
// 1, 4 and 16 point lights, shadelab (WebGPU and WebGL2) beside three.js MeshPhongMaterial
// (WebGL2), all in the same headless Chromium, and the bundle sizes.
//   scripts/build-web --bench && node web/bench/run.mjs [--runs 3]
// Serves static/ itself on 127.0.0.1 (no shadelab server needed) and prints a Markdown table.
import { fileURLToPath } from 'node:url';
import http from 'node:http';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import zlib from 'node:zlib';
import { chromium, common, executablePath, flags } from '../chromium.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, '../..');
const statics = path.join(root, 'static');
const runs = Number(process.argv[process.argv.indexOf('--runs') + 1] || 3) || 3;

for (const f of ['pkg/shadelab_web_bg.wasm', 'bench/three.bundle.js']) {
  if (!fs.existsSync(path.join(statics, f))) {
    console.error(`static/${f} is missing: run scripts/build-web --bench first`);
    process.exit(1);
  }
}

const types = { '.html': 'text/html', '.js': 'text/javascript', '.wasm': 'application/wasm', '.json': 'application/json', '.css': 'text/css' };
const server = http.createServer((req, res) => {
  let p = decodeURIComponent(new URL(req.url, 'http://x').pathname);
  if (p.endsWith('/')) p += 'index.html';
  const file = path.join(statics, path.normalize(p));
  if (!file.startsWith(statics) || !fs.existsSync(file)) { res.writeHead(404); res.end(); return; }
  res.writeHead(200, { 'content-type': types[path.extname(file)] || 'application/octet-stream', 'cache-control': 'no-store' });
  fs.createReadStream(file).pipe(res);
});
await new Promise((r) => server.listen(0, '127.0.0.1', r));
const base = `http://127.0.0.1:${server.address().port}`;

const configs = [
  { label: 'shadelab · WebGPU', engine: 'shadelab', flags: flags.webgpu, query: '' },
  { label: 'shadelab · WebGL2', engine: 'shadelab', flags: common, query: '&backend=webgl' },
  { label: 'three.js MeshPhongMaterial · WebGL2', engine: 'three', flags: common, query: '' },
];
const median = (xs) => { const s = [...xs].sort((a, b) => a - b); return s[Math.floor(s.length / 2)]; };
const rows = [];
for (const c of configs) {
  const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'shadelab-bench-'));
  const context = await chromium.launchPersistentContext(userDataDir, { executablePath, args: c.flags, viewport: { width: 900, height: 600 } });
  for (const lights of [1, 4, 16]) {
    const results = [];
    for (let run = 0; run < runs; run++) {
      const page = await context.newPage();
      // A fresh load each run; the browser's HTTP and code caches are bypassed (no-store).
      await page.goto(`${base}/bench/?engine=${c.engine}&lights=${lights}${c.query}`);
      await page.waitForFunction(() => window.benchResult, null, { timeout: 120_000 });
      const r = await page.evaluate(() => window.benchResult);
      await page.close();
      if (r.error) throw new Error(`${c.label}, ${lights} lights: ${r.error}`);
      results.push(r);
    }
    const gpu = results.map((r) => r.gpuMs).filter((v) => v != null);
    rows.push({
      config: c.label, lights, backend: results[0].backend,
      firstFrameMs: median(results.map((r) => r.firstFrameMs)),
      frameMs: median(results.map((r) => r.frameMs)),
      gpuMs: gpu.length ? median(gpu) : null,
    });
    console.error(`${c.label}, ${lights} lights: ${JSON.stringify(rows[rows.length - 1])}`);
  }
  await context.close();
  fs.rmSync(userDataDir, { recursive: true, force: true });
}
server.close();

const size = (rel) => {
  const b = fs.readFileSync(path.join(root, rel));
  return { raw: b.length, gzip: zlib.gzipSync(b, { level: 9 }).length };
};
const kb = (n) => `${(n / 1024).toFixed(0)} KiB`;
const wasm = size('static/pkg/shadelab_web_bg.wasm');
const glue = size('static/pkg/shadelab_web.js');
const threeBundle = size('static/bench/three.bundle.js');
const threeFull = size('web/node_modules/three/build/three.module.js');
const threeCore = size('web/node_modules/three/build/three.core.js');

console.log(`Headless Chromium ${await (async () => { const b = await chromium.launch({ executablePath, args: common }); const v = b.version(); await b.close(); return v; })()}, SwiftShader (CPU), 512×512, median of ${runs} loads × 30 frames.\n`);
console.log('| renderer | lights | time to first frame | steady frame time | GPU time (timestamps) |');
console.log('|---|---:|---:|---:|---:|');
for (const r of rows) console.log(`| ${r.config} | ${r.lights} | ${r.firstFrameMs.toFixed(0)} ms | ${r.frameMs.toFixed(1)} ms | ${r.gpuMs == null ? '—' : `${r.gpuMs.toFixed(1)} ms`} |`);
console.log('\n| bundle | raw | gzip |');
console.log('|---|---:|---:|');
console.log(`| shadelab renderer (wasm + wasm-bindgen glue) | ${kb(wasm.raw + glue.raw)} | ${kb(wasm.gzip + glue.gzip)} |`);
console.log(`| three.js, what the bench page uses (esbuild, tree-shaken, minified) | ${kb(threeBundle.raw)} | ${kb(threeBundle.gzip)} |`);
console.log(`| three.js, whole library (three.module.js + three.core.js, unminified) | ${kb(threeFull.raw + threeCore.raw)} | ${kb(threeFull.gzip + threeCore.gzip)} |`);
