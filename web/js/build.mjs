// Bundles the playground's editor (CodeMirror 6) into static/editor.bundle.js, and with
// --bench three.js into static/bench/three.bundle.js. Everything comes from node_modules:
// the page loads nothing from any other host.
import { build } from 'esbuild';
import { fileURLToPath } from 'node:url';
import path from 'node:path';

const here = path.dirname(fileURLToPath(import.meta.url));
const stat = path.resolve(here, '../../static');
const common = { bundle: true, format: 'esm', minify: true, target: 'es2022', legalComments: 'none', logLevel: 'warning' };

await build({ ...common, entryPoints: [path.join(here, 'editor.js')], outfile: path.join(stat, 'editor.bundle.js') });
if (process.argv.includes('--bench')) {
  await build({ ...common, entryPoints: [path.join(here, 'three-entry.js')], outfile: path.join(stat, 'bench/three.bundle.js') });
  await build({ ...common, entryPoints: [path.join(here, 'three-webgpu-entry.js')], outfile: path.join(stat, 'bench/three-webgpu.bundle.js') });
}
