// Writes brotli (quality 11) and gzip (level 9) copies beside each built file the server
// sends precompressed (`<file>.br`, `<file>.gz`), when the copy is missing or older than the
// file, and prints each file's raw, gzip and brotli sizes. Files are compressed at once on
// libuv's thread pool (both cores), and a file with the same bytes as another (a content-hashed
// copy and its original) is compressed once.
//   node web/js/compress.mjs static/pkg/shadelab_web_bg.wasm static/pkg/shadelab_web.js …
import crypto from 'node:crypto';
import fs from 'node:fs';
import { promisify } from 'node:util';
import zlib from 'node:zlib';

const brotli = promisify(zlib.brotliCompress);
const gzip = promisify(zlib.gzip);
const stale = (file, copy) => !fs.existsSync(copy) || fs.statSync(copy).mtimeMs < fs.statSync(file).mtimeMs;
const once = new Map(); // `${kind} ${sha256}` → the compressed bytes' promise
const compressed = (kind, bytes, make) => {
  const key = `${kind} ${crypto.createHash('sha256').update(bytes).digest('hex')}`;
  if (!once.has(key)) once.set(key, make());
  return once.get(key);
};
const files = process.argv.slice(2).filter((file) => fs.existsSync(file));
await Promise.all(files.map(async (file) => {
  const bytes = fs.readFileSync(file);
  const writes = [];
  if (stale(file, `${file}.br`)) {
    writes.push(compressed('br', bytes, () => brotli(bytes, {
      params: {
        [zlib.constants.BROTLI_PARAM_QUALITY]: 11,
        [zlib.constants.BROTLI_PARAM_SIZE_HINT]: bytes.length,
      },
    })).then((out) => fs.writeFileSync(`${file}.br`, out)));
  }
  if (stale(file, `${file}.gz`)) {
    writes.push(compressed('gz', bytes, () => gzip(bytes, { level: 9 })).then((out) => fs.writeFileSync(`${file}.gz`, out)));
  }
  await Promise.all(writes);
}));
for (const file of files) {
  const size = (f) => fs.statSync(f).size;
  console.log(`${String(size(file)).padStart(9)} raw ${String(size(`${file}.gz`)).padStart(9)} gzip ${String(size(`${file}.br`)).padStart(9)} br  ${file}`);
}
