// The renderer's wasm-bindgen glue, one module instance for every script of the page: the
// content-hashed copy the server names in the page (a module preload; docs/server.md#caching),
// else the stable name (a tree built without the hashed copies). The wasm the page preloads is
// compiled (streaming) while the glue is imported; `init()` instantiates it, once.
const preloaded = document.querySelector('link[rel="preload"][as="fetch"][type="application/wasm"]')?.getAttribute('href');
const compiled = WebAssembly.compileStreaming(fetch(preloaded ?? '/pkg/shadelab_web_bg.wasm'));

export const wasm = await import(document.getElementById('renderer-glue')?.getAttribute('href') ?? '/pkg/shadelab_web.js');

let instantiated = null;
/** Instantiates the compiled module (the glue's `default`), once. */
export const init = () => (instantiated ??= wasm.default({ module_or_path: compiled }));

/** The editor bundle (CodeMirror), by its hashed name when the server gave one. */
export const editorBundle = document.querySelector('meta[name="shadelab-editor"]')?.content ?? '/editor.bundle.js';
