// What the renderer's wasm holds, by crate: `twiggy top` over the module as rustc wrote it (before
// wasm-bindgen and wasm-opt, so that its function names are still there), each function's
// bytes added to the crate its name starts with. Prints a Markdown table, largest first.
//   node web/bench/wasm-size.mjs [WASM …]     (twiggy: `cargo install twiggy`)
// With two modules (say an opt-level "s" and a "z" build) the table has a column each.
import { execFileSync } from 'node:child_process';
import path from 'node:path';

const target = process.env.CARGO_TARGET_DIR || path.resolve(path.dirname(new URL(import.meta.url).pathname), '../../target');
const modules = process.argv.slice(2);
if (!modules.length) modules.push(path.join(target, 'wasm32-unknown-unknown/release/shadelab_web.wasm'));

function byCrate(wasm) {
  let csv;
  try {
    csv = execFileSync('twiggy', ['top', '-n', '1000000', '-f', 'csv', wasm], { maxBuffer: 1 << 30, encoding: 'utf8' });
  } catch (e) {
    console.error(`wasm-size: twiggy failed on ${wasm} (install it with \`cargo install twiggy\`): ${e.message}`);
    process.exit(1);
  }
  const sizes = new Map();
  const add = (k, n) => sizes.set(k, (sizes.get(k) || 0) + n);
  for (const line of csv.split('\n').slice(1)) {
    if (!line.trim()) continue;
    // Name,ShallowSize,ShallowSizePercent,RetainedSize,RetainedSizePercent (the name may be quoted).
    const m = /^("(?:[^"]|"")*"|[^,]*),(\d+),/.exec(line);
    if (!m) continue;
    const name = m[1].replace(/^"|"$/g, '').replace(/""/g, '"');
    const bytes = Number(m[2]);
    if (name.startsWith('"function names"') || name.startsWith('custom section')) continue;
    if (name.startsWith('data segment')) { add('data (strings, tables)', bytes); continue; }
    if (/^(export|import|elem|type\[|table\[|global\[|memory\[)/.test(name)) { add('(exports, imports, tables)', bytes); continue; }
    const crate = /^([A-Za-z0-9_]+)/.exec(name.replace(/^[<&*( ]+|impl |mut |dyn /g, ''))?.[1] || 'other';
    add(/^([A-Z]|str$|u8$|f32$|f64$|usize$|bool$|i32$|u32$)/.test(crate) ? '(generic instances)' : crate, bytes);
  }
  return sizes;
}

const tables = modules.map(byCrate);
const keys = [...tables[0].keys()].sort((a, b) => tables[0].get(b) - tables[0].get(a)).slice(0, 16);
const n = (v) => (v || 0).toLocaleString('en');
console.log(`| crate | ${modules.map((m) => `\`${path.relative(process.cwd(), m)}\``).join(' | ')} |`);
console.log(`|---|${modules.map(() => '---:').join('|')}|`);
for (const k of keys) console.log(`| ${k} | ${tables.map((t) => n(t.get(k))).join(' | ')} |`);
console.log(`| **all** | ${tables.map((t) => n([...t.values()].reduce((a, b) => a + b, 0))).join(' | ')} |`);
