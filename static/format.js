// How the page writes a number: an integer as it is, infinity as ∞, NaN and nothing as —,
// anything else to `digits` significant digits. One statement for every tab.
export const fmt = (v, digits = 4) => (typeof v === 'number' ? (Number.isInteger(v) ? String(v) : v === Infinity ? '∞' : Number.isFinite(v) ? v.toPrecision(digits) : '—') : v == null ? '—' : String(v));
