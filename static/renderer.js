// The renderer's wasm-bindgen glue, one module instance for every script of the page. There are
// two builds (docs/performance.md#two-builds): WebGPU alone, and the WebGL2 fallback; this
// module asks the browser for a WebGPU adapter first and fetches the build it can run — the
// content-hashed copy the server names in the page (docs/server.md#caching), else the stable
// name. The wasm is compiled (streaming) while the glue is imported; `init()` instantiates it,
// once. `?backend=webgl` takes the WebGL2 build.
//
// Where the browser has `navigator.gpu` but no adapter, each `requestAdapter()` makes the browser
// log a warning of its own ("No available adapters."), which no page can lower. So the page asks
// once (the renderer is told the answer and does not ask again), says once, as information,
// what that warning means, and remembers the answer for the tab (sessionStorage, for this
// browser version): a reload in the same tab does not ask again; a new tab does.
const wantWebGpu = new URLSearchParams(location.search).get('backend') !== 'webgl';
const NO_ADAPTER_KEY = 'shadelab.no-webgpu-adapter';
const storage = (() => { try { return window.sessionStorage; } catch { return null; } })();
const refusedBefore = storage?.getItem(NO_ADAPTER_KEY) === navigator.userAgent;
const asked = wantWebGpu && !!navigator.gpu && !refusedBefore;
const adapter = asked ? await navigator.gpu.requestAdapter().catch(() => null) : null;
if (wantWebGpu && navigator.gpu && !adapter) {
  if (asked) {
    storage?.setItem(NO_ADAPTER_KEY, navigator.userAgent);
    console.info('shadelab: this browser offers no WebGPU adapter (its warning "No available adapters." says so); drawing with WebGL2.');
  } else {
    console.info('shadelab: drawing with WebGL2 (this tab was offered no WebGPU adapter before; a new tab asks again).');
  }
}
/** Which build the page runs: 'webgpu' or 'webgl'. */
export const build = adapter ? 'webgpu' : 'webgl';
const named = document.querySelector(`meta[name="shadelab-renderer"][data-backend="${build}"]`)?.dataset;
const stable = build === 'webgpu' ? '/pkg/shadelab_webgpu' : '/pkg/shadelab_web';
const compiled = WebAssembly.compileStreaming(fetch(named?.wasm ?? `${stable}_bg.wasm`));

export const wasm = await import(named?.module ?? `${stable}.js`);

let instantiated = null;
/** Instantiates the compiled module (the glue's `default`), once. */
export const init = () => (instantiated ??= wasm.default({ module_or_path: compiled }));

/** The editor bundle (CodeMirror), by its hashed name when the server gave one. */
export const editorBundle = document.querySelector('meta[name="shadelab-editor"]')?.content ?? '/editor.bundle.js';
