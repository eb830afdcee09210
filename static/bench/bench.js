// The bench page: time to first frame and steady frame time of one engine on one scene.
//   /bench/?engine=shadelab|three|three-webgpu&lights=N[&backend=webgl][&frames=30]
//          [&floor=1][&empty=1][&wgsl=URL]
// Every engine draws the same scene at 512² (scene.js): a UV sphere (64 × 32 segments) lit by N point
// lights in a ring, Phong shading per fragment, no attenuation. `floor=1` draws it with a
// fragment shader that writes a constant (three.js: MeshBasicMaterial), `empty=1` draws no
// object, `wgsl=URL` draws shadelab with that custom shader. A frame counts as done when
// one of its pixels has been read back to script (drawImage of the canvas into a 1×1 2D
// canvas, then getImageData): the same synchronisation for every engine and backend.
// Results land in window.benchResult (and the page's text).

import { centreReader, configureThree, shadelabScene, threeRenderer, threeScene } from '/bench/scene.js';

const params = new URLSearchParams(location.search);
const engine = params.get('engine') || 'shadelab';
const lights = Number(params.get('lights') || 1);
const frames = Number(params.get('frames') || 30);
const warmup = 5;
const canvas = document.getElementById('view');
const readCentre = centreReader();
const sync = () => readCentre(canvas);

// Milestones of the first frame, ms from navigation start.
const marks = {};
const mark = (name) => { marks[name] = performance.now(); };

// Started before anything else, as the playground's page does (static/renderer.js): the wasm's
// download and streaming compile overlap the glue's import.
// The build the path runs (scripts/build-web): WebGPU alone, or the WebGL2 fallback.
const build = params.get('backend') === 'webgl' ? '/pkg/shadelab_web' : '/pkg/shadelab_webgpu';
const compiled = engine === 'shadelab' ? WebAssembly.compileStreaming(fetch(`${build}_bg.wasm`)) : null;

async function shadelab() {
  const wasm = await import(`${build}.js`);
  mark('script');
  await wasm.default({ module_or_path: compiled });
  mark('wasm');
  const pg = await wasm.Playground.create(canvas, params.get('backend') !== 'webgl');
  mark('device');
  canvas.classList.toggle('flipped', pg.flipped());
  const scene = shadelabScene(lights);
  // The floor: the same pass, sphere, vertex shader and readback with a fragment shader that
  // only writes a constant (fs_floor), so a frame's time can be read as a multiple of it.
  if (params.get('floor')) pg.set_floor(true);
  if (params.get('wgsl')) scene.shader = { wgsl: await (await fetch(params.get('wgsl'))).text() };
  if (params.get('empty')) scene.objects = [];
  const r = JSON.parse(pg.set_scene(JSON.stringify(scene)));
  if (!r.ok) throw new Error(JSON.stringify(r.errors));
  if (r.shader_errors.length) throw new Error(JSON.stringify(r.shader_errors));
  mark('scene');
  return { backend: pg.backend(), format: pg.format(), render: () => pg.render(), gpuMs: () => pg.gpu_ms() };
}

async function three(webgpu) {
  const T = await import(webgpu ? '/bench/three-webgpu.bundle.js' : '/bench/three.bundle.js');
  mark('script');
  const renderer = threeRenderer(T, canvas, { webgpu });
  if (webgpu) {
    await renderer.init();
    if (!renderer.backend.isWebGPUBackend) throw new Error('three.js fell back to WebGL: no WebGPU here');
  }
  mark('device');
  configureThree(T, renderer, { floor: Boolean(params.get('floor')) });
  const { scene, camera } = threeScene(T, lights, { floor: Boolean(params.get('floor')), empty: Boolean(params.get('empty')) });
  return { backend: `${webgpu ? 'WebGPU' : 'WebGL2'} (three r${T.REVISION})`, render: () => renderer.render(scene, camera), gpuMs: () => NaN };
}

const median = (xs) => { const s = [...xs].sort((a, b) => a - b); return s[Math.floor(s.length / 2)]; };

async function main() {
  const e = engine === 'three' ? await three(false) : engine === 'three-webgpu' ? await three(true) : await shadelab();
  e.render();
  mark('drawn');
  const pixel = sync();
  const firstFrameMs = performance.now(); // from navigation start (the time origin)
  const times = [];
  const renderTimes = [];
  const gpu = [];
  for (let i = 0; i < warmup + frames; i++) {
    const t0 = performance.now();
    e.render();
    const t1 = performance.now();
    sync();
    const dt = performance.now() - t0;
    if (i >= warmup) {
      times.push(dt);
      renderTimes.push(t1 - t0);
      if (Number.isFinite(e.gpuMs())) gpu.push(e.gpuMs());
    }
    // Let the browser present and resolve promises (timestamps) between frames.
    await new Promise((r) => setTimeout(r, 0));
  }
  window.benchResult = {
    engine, lights, backend: e.backend, format: e.format, preferred: navigator.gpu?.getPreferredCanvasFormat(), firstFrameMs, frameMs: median(times), frameMsMin: Math.min(...times),
    renderCallMs: median(renderTimes), syncMs: median(times.map((t, i) => t - renderTimes[i])),
    gpuMs: gpu.length ? median(gpu) : null, centrePixel: [...pixel], frames, marks,
  };
  document.getElementById('out').textContent = JSON.stringify(window.benchResult, null, 2);
}

main().catch((err) => {
  window.benchResult = { error: String(err.stack || err) };
  document.getElementById('out').textContent = window.benchResult.error;
});
