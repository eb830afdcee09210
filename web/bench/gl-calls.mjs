// The GL calls of a steady WebGL2 frame (an experiment tool, not a test): shadelab's (wgpu's GL
// backend) beside three.js's, on the bench page's scene, counted per frame.
//   scripts/build-web --bench && node web/bench/gl-calls.mjs [--lights 1]
// Every WebGL2 method is wrapped before the page loads and counted; the page is loaded twice,
// drawing 10 and 50 frames, and the difference over 40 is a frame's calls (so the first
// frame's set-up and the page's own start drop out). Calls that take a target or a capability
// are counted per argument (`enable(2929)`, `bindTexture(3553)`).
import { arg, chromium, common, executablePath } from '../chromium.mjs';
import { serveStatic } from './serve.mjs';
import { fileURLToPath } from 'node:url';
import path from 'node:path';

const statics = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../../static');
const lights = Number(arg('lights', 1));
const server = await serveStatic(statics);
const browser = await chromium.launch({ executablePath, args: common });
const byArgument = new Set(['getParameter', 'enable', 'disable', 'bindTexture', 'activeTexture', 'bindBuffer', 'bindBufferRange', 'bindSampler', 'bindFramebuffer', 'texParameteri']);

async function count(engine, frames) {
  const page = await browser.newPage();
  await page.addInitScript((names) => {
    const split = new Set(names);
    window.glCalls = {};
    const proto = WebGL2RenderingContext.prototype;
    for (const name of Object.getOwnPropertyNames(proto)) {
      const { value } = Object.getOwnPropertyDescriptor(proto, name);
      if (typeof value !== 'function') continue;
      proto[name] = function (...args) {
        const key = split.has(name) ? `${name}(${args[0]})` : name;
        window.glCalls[key] = (window.glCalls[key] || 0) + 1;
        return value.apply(this, args);
      };
    }
  }, [...byArgument]);
  // The bench page draws 5 warm-up frames, then `frames`.
  await page.goto(`${server.base}/bench/?engine=${engine}&lights=${lights}&frames=${frames - 5}${engine === 'shadelab' ? '&backend=webgl' : ''}`);
  await page.waitForFunction(() => window.benchResult, null, { timeout: 120_000 });
  const calls = await page.evaluate(() => window.glCalls);
  await page.close();
  return calls;
}

console.log(`\`node web/bench/gl-calls.mjs --lights ${lights}\`, ${new Date().toISOString().slice(0, 16).replace('T', ' ')} UTC: WebGL2 calls in one steady frame of the bench scene (${lights} light${lights === 1 ? '' : 's'}); the pixel readback is a 2D canvas's and makes none.\n`);
console.log('| renderer | calls a frame | which |');
console.log('|---|---:|---|');
for (const [engine, label] of [['shadelab', 'shadelab · WebGL2 (wgpu 30)'], ['three', 'three.js WebGLRenderer']]) {
  const [few, many] = [await count(engine, 10), await count(engine, 50)];
  const perFrame = Object.keys(many).map((k) => [k, ((many[k] || 0) - (few[k] || 0)) / 40]).filter(([, n]) => n > 0).sort((a, b) => b[1] - a[1] || a[0].localeCompare(b[0]));
  const total = perFrame.reduce((sum, [, n]) => sum + n, 0);
  console.log(`| ${label} | ${total} | ${perFrame.map(([k, n]) => `${k} ×${n}`).join(', ')} |`);
}
await browser.close();
server.close();
