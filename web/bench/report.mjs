// What every bench script prints its numbers with (node side; the pages keep their own).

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
