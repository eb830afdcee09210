// The benches' static server: static/ on 127.0.0.1 the way `shadelab serve` sends it (the
// precompressed .br or .gz copy when the browser accepts it), never cached, plus optional
// mounts (a URL prefix → a directory).
import http from 'node:http';
import fs from 'node:fs';
import path from 'node:path';

const types = { '.html': 'text/html', '.js': 'text/javascript', '.mjs': 'text/javascript', '.wasm': 'application/wasm', '.json': 'application/json', '.css': 'text/css', '.wgsl': 'text/plain' };

/** Serves `statics` (and `mounts`, `{ '/bench/old/': dir }`); resolves to `{ base, close }`. */
export async function serveStatic(statics, mounts = {}) {
  const server = http.createServer((req, res) => {
    let p = decodeURIComponent(new URL(req.url, 'http://x').pathname);
    if (p.endsWith('/')) p += 'index.html';
    const mount = Object.keys(mounts).find((prefix) => p.startsWith(prefix));
    const dir = mount ? mounts[mount] : statics;
    const file = path.join(dir, path.normalize(mount ? p.slice(mount.length) : p));
    if (!file.startsWith(dir) || !fs.existsSync(file) || fs.statSync(file).isDirectory()) { res.writeHead(404); res.end(); return; }
    const accepts = String(req.headers['accept-encoding'] || '');
    const headers = { 'content-type': types[path.extname(file)] || 'application/octet-stream', 'cache-control': 'no-store', vary: 'accept-encoding' };
    let body = file;
    for (const [token, ext] of [['br', '.br'], ['gzip', '.gz']]) {
      if (accepts.split(',').some((e) => e.trim().split(';')[0] === token) && fs.existsSync(file + ext)) {
        body = file + ext;
        headers['content-encoding'] = token;
        break;
      }
    }
    res.writeHead(200, headers);
    fs.createReadStream(body).pipe(res);
  });
  await new Promise((r) => server.listen(0, '127.0.0.1', r));
  return { base: `http://127.0.0.1:${server.address().port}`, close: () => server.close() };
}
