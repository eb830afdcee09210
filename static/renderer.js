// The renderer's wasm-bindgen glue, one module instance for every script of the page. There are
// two builds (docs/performance.md#two-builds): WebGPU alone, and the WebGL2 fallback; this
// module asks the browser for a WebGPU adapter first and fetches the build it can run — the
// content-hashed copy the server names in the page (docs/server.md#caching), else the stable
// name. The wasm is compiled (streaming) while the glue is imported; `init()` instantiates it,
// once. `?backend=webgl` takes the WebGL2 build.
const wantWebGpu = new URLSearchParams(location.search).get('backend') !== 'webgl';
const adapter = wantWebGpu && navigator.gpu ? await navigator.gpu.requestAdapter().catch(() => null) : null;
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
