// What every bench script prints its numbers with (node side; the pages keep their own).
import fs from 'node:fs';
import path from 'node:path';

/** The median of `xs`: the upper middle value when their count is even. */
export const median = (xs) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];

/** Now, as the benches stamp a run: `2026-12-18 13:47` (UTC, to the minute). */
export const utcMinute = () => new Date().toISOString().slice(0, 16).replace('T', ' ');

/**
 * The median of `xs` with its distribution-free 95 % interval (order statistics, as
 * `shadelab::timing` gives it): `[x(k), x(n+1-k)]` for the largest k whose two tails of
 * Binomial(n, ½) each hold at most 2.5 %; with too few values for that (n < 6), the whole range,
 * and `coverage` says how much it covers.
 */
export function medianInterval(xs) {
  const s = [...xs].sort((a, b) => a - b);
  const n = s.length;
  // P(X < k) for X ~ Binomial(n, 1/2).
  const below = (k) => { let p = 0; let c = 1; for (let i = 0; i < k; i++) { p += c; c = (c * (n - i)) / (i + 1); } return p / 2 ** n; };
  let k = 1;
  while (k + 1 <= n / 2 && below(k + 1) <= 0.025) k++;
  return { median: median(s), lo: s[k - 1], hi: s[n - k], coverage: 1 - 2 * below(k), n };
}

/** Writes `text` between `<!-- NAME:begin -->` and `<!-- NAME:end -->` in each of `files`
 * (paths below `root`); exits 1, naming the file, where a section is missing. */
export function writeSection(root, files, name, text) {
  for (const rel of files) {
    const file = path.join(root, rel);
    const doc = fs.readFileSync(file, 'utf8');
    const begin = `<!-- ${name}:begin -->`;
    const end = `<!-- ${name}:end -->`;
    const a = doc.indexOf(begin);
    const b = doc.indexOf(end);
    if (a < 0 || b < a) { console.error(`${rel} has no ${begin} … ${end} section`); process.exit(1); }
    fs.writeFileSync(file, `${doc.slice(0, a + begin.length)}\n${text}\n${doc.slice(b)}`);
    console.error(`wrote ${rel}`);
  }
}
