// The A/B bench page: several renderers in one page, their frames interleaved, so that the
// machine's drift (on a shared 2-core machine, ±20 % between page loads) lands on all of them.
//   /bench/ab.html?variants=new,old,new:no-face+srgb-sqrt&lights=N&rounds=R[&three=0][&floor=1]
// A variant is a build (`new`: the WebGL2 renderer in /pkg/; `old`: one in /bench/old/, which
// web/bench/ab.mjs serves from --old DIR) and optional GLSL rewrites or context wrappers
// (static/bench/ab-rewrite.js).
// Each gets its own canvas and WebGL2 context and draws the bench page's scene (bench.js);
// three.js MeshPhongMaterial draws it too unless three=0. A frame is timed as on the bench page:
// render, then read one pixel back to script. `floor=1` draws every renderer's floor instead
// (the same sphere and pass with a constant fragment shader: shadelab's fs_floor, three.js's
// MeshBasicMaterial with no output encoding, scene.js's configureThree). Round r draws every
// renderer once, starting at renderer r mod n. Results land in window.abResult.
import { centreReader, configureThree, shadelabScene, threeRenderer, threeScene } from '/bench/scene.js';

const params = new URLSearchParams(location.search);
const variants = (params.get('variants') || 'new').split(',');
const lights = Number(params.get('lights') || 1);
const rounds = Number(params.get('rounds') || 100);
const floor = params.get('floor') === '1';
const warmup = 5;
const readCentre = centreReader();
const sync = (canvas) => [...readCentre(canvas)];
const newCanvas = () => {
  const canvas = Object.assign(document.createElement('canvas'), { width: 512, height: 512 });
  document.getElementById('canvases').append(canvas);
  return canvas;
};
const builds = {};
async function build(name) {
  if (!builds[name]) {
    const dir = name === 'old' ? '/bench/old' : '/pkg';
    builds[name] = (async () => {
      const glue = await import(`${dir}/shadelab_web.js`);
      await glue.default({ module_or_path: `${dir}/shadelab_web_bg.wasm` });
      return glue;
    })();
  }
  return builds[name];
}

async function shadelab(variant) {
  const [buildName, rewrites] = variant.split(':');
  if (buildName !== 'new' && buildName !== 'old') throw new Error(`variant ${variant}: the build is new or old`);
  const glue = await build(buildName);
  const canvas = newCanvas();
  const all = rewrites ? rewrites.split('+') : [];
  const wrappers = all.filter((n) => window.abContextWrappers.includes(n));
  const names = all.filter((n) => !wrappers.includes(n));
  const before = (window.abRewritten || []).length;
  window.abRewrites = names;
  const pg = await glue.Playground.create(canvas, false);
  if (floor) pg.set_floor(true);
  const r = JSON.parse(pg.set_scene(JSON.stringify(shadelabScene(lights))));
  window.abRewrites = [];
  if (!r.ok) throw new Error(JSON.stringify(r.errors));
  if (names.length && (window.abRewritten || []).length === before) throw new Error(`variant ${variant}: no fragment shader was rewritten`);
  // Context wrappers go on after the first frame (ab-rewrite.js).
  const afterFirst = () => wrappers.forEach((n) => window.abWrapContext(n, canvas.getContext('webgl2')));
  return { name: variant, canvas, render: () => pg.render(), afterFirst };
}

async function three() {
  const T = await import('/bench/three.bundle.js');
  const canvas = newCanvas();
  const renderer = threeRenderer(T, canvas);
  configureThree(T, renderer, { floor });
  const { scene, camera } = threeScene(T, lights, { floor });
  return { name: 'three', canvas, render: () => renderer.render(scene, camera) };
}

async function main() {
  const engines = [];
  for (const v of variants) engines.push(await shadelab(v));
  if (params.get('three') !== '0') engines.push(await three());
  for (const e of engines) { e.render(); sync(e.canvas); e.afterFirst?.(); }
  const times = engines.map(() => []);
  const pixels = engines.map(() => null);
  for (let round = 0; round < warmup + rounds; round++) {
    for (let k = 0; k < engines.length; k++) {
      const i = (k + round) % engines.length;
      const t0 = performance.now();
      engines[i].render();
      pixels[i] = sync(engines[i].canvas);
      if (round >= warmup) times[i].push(performance.now() - t0);
      await new Promise((r) => setTimeout(r, 0));
    }
  }
  const at = (xs, q) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length * q)];
  window.abResult = Object.fromEntries(engines.map((e, i) => [e.name, { median: at(times[i], 0.5), p25: at(times[i], 0.25), centrePixel: pixels[i] }]));
  document.getElementById('out').textContent = JSON.stringify(window.abResult, null, 1);
}

main().catch((err) => {
  window.abResult = { error: String(err.stack || err) };
  document.getElementById('out').textContent = window.abResult.error;
});
