// Writes brotli (quality 11) and gzip (level 9) copies beside each built file the server
// sends precompressed (`<file>.br`, `<file>.gz`), when the copy is missing or older than the
// file, and prints each file's raw, gzip and brotli sizes.
//   node web/js/compress.mjs static/pkg/shadelab_web_bg.wasm static/pkg/shadelab_web.js …
import fs from 'node:fs';
import zlib from 'node:zlib';

const stale = (file, copy) => !fs.existsSync(copy) || fs.statSync(copy).mtimeMs < fs.statSync(file).mtimeMs;
for (const file of process.argv.slice(2)) {
  if (!fs.existsSync(file)) continue;
  const bytes = fs.readFileSync(file);
  if (stale(file, `${file}.br`)) {
    fs.writeFileSync(`${file}.br`, zlib.brotliCompressSync(bytes, {
      params: {
        [zlib.constants.BROTLI_PARAM_QUALITY]: 11,
        [zlib.constants.BROTLI_PARAM_SIZE_HINT]: bytes.length,
      },
    }));
  }
  if (stale(file, `${file}.gz`)) {
    fs.writeFileSync(`${file}.gz`, zlib.gzipSync(bytes, { level: 9 }));
  }
  const size = (f) => fs.statSync(f).size;
  console.log(`${String(size(file)).padStart(9)} raw ${String(size(`${file}.gz`)).padStart(9)} gzip ${String(size(`${file}.br`)).padStart(9)} br  ${file}`);
}
