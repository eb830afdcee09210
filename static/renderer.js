// The renderer's wasm-bindgen glue, one module instance for every script of the page: the
// content-hashed copy the server names in the page (a module preload, fetched with the wasm
// while the page loads; docs/server.md#caching), else the stable name (a tree built without
// the hashed copies). `wasm.default()` still has to be called once (app.js does).
export const wasm = await import(document.getElementById('renderer-glue')?.getAttribute('href') ?? '/pkg/shadelab_web.js');

/** The editor bundle (CodeMirror), by its hashed name when the server gave one. */
export const editorBundle = document.querySelector('meta[name="shadelab-editor"]')?.content ?? '/editor.bundle.js';
