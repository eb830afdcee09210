// Content-hashed copies of the built files, which the server sends as immutable (cached for a
// year, never revalidated), and static/pkg/manifest.json, from which the server writes the
// page's import map and preload links (the page itself is sent `no-cache`, so a new build is
// picked up on the next load, and an unchanged file is never fetched twice).
//   node web/js/hash.mjs          (run by scripts/build-web, after the build)
// The glue's copy names the wasm's copy; stale copies of older builds are removed. Prints the
// manifest.
import crypto from 'node:crypto';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const statics = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../../static');
const digest = (bytes) => crypto.createHash('sha256').update(bytes).digest('hex').slice(0, 16);
/** `dir/name.ext` → `dir/name-HASH.ext`, written if missing; returns the copy's URL path. */
function hashed(rel, bytes) {
  const { dir, name, ext } = path.parse(rel);
  const copy = path.join(dir, `${name}-${digest(bytes)}${ext}`);
  const file = path.join(statics, copy);
  if (!fs.existsSync(file)) fs.writeFileSync(file, bytes);
  return { url: `/${copy}`, file, pattern: new RegExp(`^${name.replace(/\./g, '\\.')}-[0-9a-f]{16}\\${ext}(\\.br|\\.gz)?$`), dir: path.join(statics, dir) };
}

/** The hashed copies of one renderer build: its wasm, and its glue rewritten to name that copy. */
function renderer(name) {
  const wasmName = `${name}_bg.wasm`;
  const wasm = hashed(`pkg/${wasmName}`, fs.readFileSync(path.join(statics, 'pkg', wasmName)));
  const glueText = fs.readFileSync(path.join(statics, `pkg/${name}.js`), 'utf8');
  const reference = `new URL('${wasmName}', import.meta.url)`;
  if (!glueText.includes(reference)) {
    console.error(`hash.mjs: the wasm-bindgen glue ${name}.js no longer contains ${reference}; update web/js/hash.mjs`);
    process.exit(1);
  }
  const glue = hashed(`pkg/${name}.js`, Buffer.from(glueText.replace(reference, `new URL('${path.basename(wasm.file)}', import.meta.url)`)));
  return { wasm, glue };
}
// The two builds (scripts/build-web): WebGPU alone, and the WebGL2 fallback.
const builds = { webgpu: renderer('shadelab_webgpu'), webgl: renderer('shadelab_web') };
const editor = hashed('editor.bundle.js', fs.readFileSync(path.join(statics, 'editor.bundle.js')));

const copies = [...Object.values(builds).flatMap((b) => [b.wasm, b.glue]), editor];
for (const copy of copies) {
  for (const f of fs.readdirSync(copy.dir)) {
    const full = path.join(copy.dir, f);
    if (copy.pattern.test(f) && !full.startsWith(copy.file)) fs.rmSync(full);
  }
}
const manifest = {
  // The stable names to the hashed copies (the server names the editor bundle's in the page).
  imports: {
    '/pkg/shadelab_webgpu.js': builds.webgpu.glue.url,
    '/pkg/shadelab_web.js': builds.webgl.glue.url,
    '/editor.bundle.js': editor.url,
  },
  // Each build's glue and wasm: the page (static/renderer.js) fetches the one it can run.
  renderers: Object.fromEntries(Object.entries(builds).map(([k, b]) => [k, { module: b.glue.url, wasm: b.wasm.url }])),
  files: copies.map((c) => path.relative(statics, c.file)),
};
fs.writeFileSync(path.join(statics, 'pkg/manifest.json'), `${JSON.stringify(manifest, null, 2)}\n`);
console.log(JSON.stringify(manifest));
