//! The reading helpers behind the parser: JSON paths built lazily (nothing is formatted unless
//! there is an error), error collection with a cap, and typed readers that say what they
//! expected and return `None` on a mistake so that parsing goes on and finds the next one.
//!
//! Long for one concern: the typed readers and their messages (with their tests), the
//! vocabulary every error of the parser is written in.

use super::error::SceneError;
use super::model::{MAX_COORDINATE, MAX_RADIANCE, MIN_DIRECTION_LENGTH};
use serde_json::{Map, Number, Value};

/// At most this many errors are kept; a scene with a million bad vertices reports the first ones.
pub(crate) const MAX_ERRORS: usize = 100;

/// A JSON path as a chain of borrowed segments, rendered only when an error needs it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Path<'a> {
    parent: Option<&'a Path<'a>>,
    seg: Seg<'a>,
}

#[derive(Clone, Copy, Debug)]
enum Seg<'a> {
    Root,
    Key(&'a str),
    Index(usize),
}

impl Path<'static> {
    /// The whole document, rendered `$`.
    pub(crate) const ROOT: Path<'static> = Path {
        parent: None,
        seg: Seg::Root,
    };
}

impl<'a> Path<'a> {
    pub(crate) fn key<'b>(&'b self, key: &'b str) -> Path<'b> {
        Path {
            parent: Some(self),
            seg: Seg::Key(key),
        }
    }

    pub(crate) fn index(&self, index: usize) -> Path<'_> {
        Path {
            parent: Some(self),
            seg: Seg::Index(index),
        }
    }

    /// `lights[2].attenuation.linear`; `$` for the document itself; keys that are not plain
    /// identifiers in brackets: `materials["my shiny"].ks`.
    pub(crate) fn render(&self) -> String {
        let mut segs = Vec::new();
        let mut at = Some(self);
        while let Some(p) = at {
            segs.push(p.seg);
            at = p.parent;
        }
        let mut out = String::new();
        for seg in segs.iter().rev() {
            match seg {
                Seg::Root => {}
                Seg::Key(k) if is_plain_key(k) => {
                    if !out.is_empty() {
                        out.push('.');
                    }
                    out.push_str(k);
                }
                Seg::Key(k) => {
                    out.push('[');
                    out.push_str(&json_string(k));
                    out.push(']');
                }
                Seg::Index(i) => {
                    out.push('[');
                    out.push_str(&i.to_string());
                    out.push(']');
                }
            }
        }
        if out.is_empty() {
            out.push('$');
        }
        out
    }
}

fn is_plain_key(key: &str) -> bool {
    !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// A JSON string literal (quotes and escapes), the one escaping used by paths and canonical JSON.
pub(crate) fn json_string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            '\u{08}' => out.push_str("\\b"),
            '\u{0c}' => out.push_str("\\f"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// A number the way canonical JSON and messages print it: ECMAScript's `Number.prototype
/// .toString`, which is also what `JSON.stringify` writes, so a browser can reproduce canonical
/// text. That is: the shortest digits that read back exactly; `-0` as `0`; integral values
/// without a fraction (`1`, never `1.0`); positional notation for 1e-6 <= |x| < 1e21, else
/// `1.5e+300` / `1e-7`. Written out here rather than borrowed from a crate so that content ids
/// cannot change with a dependency's formatting.
pub(crate) fn format_f64(x: f64) -> String {
    if x == 0.0 {
        return "0".into(); // both zeros
    }
    if !x.is_finite() {
        return "null".into(); // unreachable from JSON; JSON.stringify agrees
    }
    // Rust's `{:e}` prints the shortest round-trip digits: "1.2345e-7", "5e0".
    let sci = format!("{:e}", x.abs());
    let (mantissa, exponent) = sci.split_once('e').unwrap_or((sci.as_str(), "0"));
    let digits: String = mantissa.chars().filter(char::is_ascii_digit).collect();
    let exponent: i32 = exponent.parse().unwrap_or(0);
    let k = digits.len() as i32; // number of significant digits
    let n = exponent + 1; // position of the decimal point relative to the digits
    let mut out = String::new();
    if x < 0.0 {
        out.push('-');
    }
    if k <= n && n <= 21 {
        out.push_str(&digits);
        out.extend(std::iter::repeat_n('0', (n - k) as usize));
    } else if 0 < n && n <= 21 {
        let (int, frac) = digits.split_at(n as usize);
        out.push_str(int);
        out.push('.');
        out.push_str(frac);
    } else if -6 < n && n <= 0 {
        out.push_str("0.");
        out.extend(std::iter::repeat_n('0', (-n) as usize));
        out.push_str(&digits);
    } else {
        let (first, rest) = digits.split_at(1);
        out.push_str(first);
        if !rest.is_empty() {
            out.push('.');
            out.push_str(rest);
        }
        out.push('e');
        out.push(if n > 0 { '+' } else { '-' });
        out.push_str(&(n - 1).abs().to_string());
    }
    out
}

pub(crate) fn format_number(n: &Number) -> String {
    if let Some(u) = n.as_u64() {
        u.to_string()
    } else if let Some(i) = n.as_i64() {
        i.to_string()
    } else {
        format_f64(n.as_f64().unwrap_or(f64::NAN))
    }
}

pub(crate) fn format_vec(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format_f64(*x)).collect();
    format!("[{}]", parts.join(", "))
}

/// What a value is, for "got …" in messages: short values verbatim, long ones summarised.
pub(crate) fn describe(v: &Value) -> String {
    const SHORT: usize = 48;
    match v {
        Value::Null => "null".into(),
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => format_number(n),
        Value::String(s) => format!("the string {}", json_string(&truncate(s, SHORT))),
        Value::Array(items) => {
            let compact = compact(v, 0);
            if compact.chars().count() <= SHORT {
                compact
            } else {
                format!("an array of {} items", items.len())
            }
        }
        Value::Object(_) => "an object".into(),
    }
}

/// Compact JSON with `, ` between array items, for messages only; nesting is cut short.
fn compact(v: &Value, depth: usize) -> String {
    match v {
        Value::Array(items) if depth >= 2 || items.len() > 16 => "[…]".into(),
        Value::Array(items) => {
            let parts: Vec<String> = items.iter().map(|item| compact(item, depth + 1)).collect();
            format!("[{}]", parts.join(", "))
        }
        Value::Object(_) => "{…}".into(),
        Value::String(s) => json_string(&truncate(s, 24)),
        other => describe(other),
    }
}

/// `s` cut to at most `max_chars` characters, with `…` where it was cut (error messages quote
/// what they refuse, never all of a megabyte).
pub fn truncate(s: &str, max_chars: usize) -> String {
    match s.char_indices().nth(max_chars) {
        Some((i, _)) => format!("{}…", &s[..i]),
        None => s.to_string(),
    }
}

/// The known name nearest to a misspelt one, if it is near enough to be a plausible typo.
pub(crate) fn nearest<'a>(word: &str, candidates: &[&'a str]) -> Option<&'a str> {
    // Edit distance is quadratic: a megabyte-long key must not cost minutes. No typo is that long.
    const LONGEST: usize = 64;
    if word.len() > LONGEST {
        return None;
    }
    let word = word.to_lowercase();
    let limit = (word.chars().count() / 3).max(1);
    let by_edits = candidates
        .iter()
        .filter(|c| c.len() <= LONGEST)
        .map(|c| (strsim::damerau_levenshtein(&word, c), *c))
        .min_by_key(|(d, _)| *d);
    if let Some((d, c)) = by_edits {
        // `d < len`: a one-letter name is not a typo of every other one-letter name.
        if d <= limit && d < word.chars().count() {
            return Some(c);
        }
    }
    // Abbreviations and truncations (`fov` for `fov_y_deg`) are far in edits but share a prefix.
    if word.chars().count() >= 3 {
        if let Some(c) = candidates.iter().find(|c| c.starts_with(word.as_str())) {
            return Some(c);
        }
    }
    candidates
        .iter()
        .filter(|c| c.len() <= LONGEST)
        .map(|c| (strsim::jaro_winkler(&word, c), *c))
        .filter(|(score, _)| *score >= 0.88)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, c)| c)
}

/// "; did you mean `x`?" or "; expected one of: a, b, c".
pub(crate) fn suggestion(word: &str, candidates: &[&str]) -> String {
    match nearest(word, candidates) {
        Some(c) => format!("; did you mean `{c}`?"),
        None if candidates.is_empty() => String::new(),
        None => format!("; expected one of: {}", list(candidates)),
    }
}

pub(crate) fn list(items: &[&str]) -> String {
    items.join(", ")
}

/// The numeric constraint on one value (or on each channel of a triple).
#[derive(Clone, Copy, Debug)]
pub(crate) enum Bounds {
    /// Any number that f32 holds (every bound implies this: the GPU computes in f32).
    Finite,
    /// |x| ≤ [`MAX_COORDINATE`]: a position, a translation, a scale factor, a vertex.
    Coordinate,
    /// 0 ≤ x ≤ [`MAX_RADIANCE`]: a light's or the ambient colour, the environment's intensity.
    Radiance,
    /// x ≥ min.
    AtLeast(f64),
    /// x > min.
    Above(f64),
    /// min ≤ x ≤ max.
    Within(f64, f64),
    /// min < x < max.
    Between(f64, f64),
    /// min < x ≤ max.
    AboveAtMost(f64, f64),
}

impl Bounds {
    pub(crate) const UNIT: Bounds = Bounds::Within(0.0, 1.0);
    pub(crate) const NON_NEGATIVE: Bounds = Bounds::AtLeast(0.0);
    pub(crate) const POSITIVE: Bounds = Bounds::Above(0.0);

    fn contains(self, x: f64) -> bool {
        fits_f32(x)
            && match self {
                Bounds::Finite => true,
                Bounds::Coordinate => x.abs() <= MAX_COORDINATE,
                Bounds::Radiance => (0.0..=MAX_RADIANCE).contains(&x),
                Bounds::AtLeast(min) => x >= min,
                Bounds::Above(min) => x > min,
                Bounds::Within(min, max) => (min..=max).contains(&x),
                Bounds::Between(min, max) => x > min && x < max,
                Bounds::AboveAtMost(min, max) => x > min && x <= max,
            }
    }

    /// " in 0..=1", " >= 0", "" for any finite number.
    fn constraint(self) -> String {
        match self {
            Bounds::Finite => String::new(),
            Bounds::Coordinate => {
                format!(" within ±{MAX_COORDINATE:e} (farther, a squared distance overflows f32)")
            }
            Bounds::Radiance => {
                format!(" in 0..={MAX_RADIANCE:e} (brighter, the lighting sum overflows f32)")
            }
            Bounds::AtLeast(min) => format!(" >= {}", readable(min)),
            Bounds::Above(min) => format!(" > {}", readable(min)),
            Bounds::Within(min, max) => format!(" in {}..={}", readable(min), readable(max)),
            Bounds::Between(min, max) => {
                format!(" strictly between {} and {}", readable(min), readable(max))
            }
            Bounds::AboveAtMost(min, max) => {
                format!(" > {} and <= {}", readable(min), readable(max))
            }
        }
    }
}

/// A bound as a person writes it: `1e18`, not JSON's eighteen zeros (`format_f64` elsewhere).
fn readable(x: f64) -> String {
    if x != 0.0 && !(1e-4..1e6).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format_f64(x)
    }
}

/// Whether `x` is a number f32 holds: finite, |x| ≤ 3.4028235e38.
pub(crate) fn fits_f32(x: f64) -> bool {
    x.is_finite() && x.abs() <= f32::MAX as f64
}

/// " (it overflows f32, whose largest value is 3.4028235e38)" when a finite `x` does, else "".
fn overflow_note(x: Option<f64>) -> &'static str {
    match x {
        Some(x) if x.is_finite() && !fits_f32(x) => {
            " (it overflows f32, the GPU's number type, whose largest value is 3.4028235e38)"
        }
        _ => "",
    }
}

/// Collects errors; every reader reports through it and returns `None` on a mistake.
#[derive(Debug, Default)]
pub(crate) struct Reader {
    errors: Vec<SceneError>,
    dropped: usize,
}

impl Reader {
    pub(crate) fn error(&mut self, path: &Path, message: impl Into<String>) {
        if self.errors.len() < MAX_ERRORS {
            self.errors.push(SceneError {
                path: path.render(),
                message: message.into(),
            });
        } else {
            self.dropped += 1;
        }
    }

    /// How many errors so far, to tell whether a group of fields read cleanly.
    pub(crate) fn error_count(&self) -> usize {
        self.errors.len() + self.dropped
    }

    pub(crate) fn finish(mut self) -> Vec<SceneError> {
        if self.dropped > 0 {
            self.errors.push(SceneError {
                path: "$".into(),
                message: format!(
                    "{} more errors not shown (the first {MAX_ERRORS} are reported)",
                    self.dropped
                ),
            });
        }
        self.errors
    }

    // ---- Containers -------------------------------------------------------------------------

    /// `what` names the object in the message: "expected a light (a JSON object), got 3".
    pub(crate) fn object<'v>(
        &mut self,
        v: &'v Value,
        path: &Path,
        what: &str,
    ) -> Option<&'v Map<String, Value>> {
        match v {
            Value::Object(m) => Some(m),
            other => {
                self.error(
                    path,
                    format!("expected {what} (a JSON object), got {}", describe(other)),
                );
                None
            }
        }
    }

    pub(crate) fn array<'v>(
        &mut self,
        v: &'v Value,
        path: &Path,
        what: &str,
    ) -> Option<&'v [Value]> {
        match v {
            Value::Array(items) => Some(items),
            other => {
                self.error(path, format!("expected {what}, got {}", describe(other)));
                None
            }
        }
    }

    /// Reports every key of `map` outside `allowed`, suggesting the nearest allowed one.
    pub(crate) fn check_keys(
        &mut self,
        map: &Map<String, Value>,
        path: &Path,
        allowed: &[&str],
        what: &str,
    ) {
        for key in map.keys() {
            if !allowed.contains(&key.as_str()) {
                let message = format!(
                    "unknown field `{key}` in {what}{}",
                    suggestion(key, allowed)
                );
                self.error(&path.key(key), message);
            }
        }
    }

    // ---- Fields -----------------------------------------------------------------------------

    /// A field with a default: `Some(default)` when absent, `None` when present but wrong.
    pub(crate) fn field_or<T>(
        &mut self,
        map: &Map<String, Value>,
        path: &Path,
        key: &str,
        default: T,
        read: impl FnOnce(&mut Self, &Value, &Path) -> Option<T>,
    ) -> Option<T> {
        match map.get(key) {
            None => Some(default),
            Some(v) => read(self, v, &path.key(key)),
        }
    }

    /// A field with a default that stands in for a wrong value too, so parsing goes on.
    pub(crate) fn field<T: Clone>(
        &mut self,
        map: &Map<String, Value>,
        path: &Path,
        key: &str,
        default: T,
        read: impl FnOnce(&mut Self, &Value, &Path) -> Option<T>,
    ) -> T {
        self.field_or(map, path, key, default.clone(), read)
            .unwrap_or(default)
    }

    /// An optional field: absent and `null` both mean none.
    pub(crate) fn optional<T>(
        &mut self,
        map: &Map<String, Value>,
        path: &Path,
        key: &str,
        read: impl FnOnce(&mut Self, &Value, &Path) -> Option<T>,
    ) -> Option<T> {
        match map.get(key) {
            None | Some(Value::Null) => None,
            Some(v) => read(self, v, &path.key(key)),
        }
    }

    /// A field that must be present; `expected` says what it should hold.
    pub(crate) fn required<T>(
        &mut self,
        map: &Map<String, Value>,
        path: &Path,
        key: &str,
        expected: &str,
        read: impl FnOnce(&mut Self, &Value, &Path) -> Option<T>,
    ) -> Option<T> {
        let at = path.key(key);
        match map.get(key) {
            Some(v) => read(self, v, &at),
            None => {
                self.error(
                    &at,
                    format!("missing required field `{key}` (expected {expected})"),
                );
                None
            }
        }
    }

    // ---- Scalars ----------------------------------------------------------------------------

    pub(crate) fn number(&mut self, v: &Value, path: &Path, bounds: Bounds) -> Option<f64> {
        let expected = format!("a number{}", bounds.constraint());
        match v.as_f64() {
            Some(x) if bounds.contains(x) => Some(x + 0.0), // -0 → 0
            x => {
                let note = overflow_note(x);
                self.error(
                    path,
                    format!("expected {expected}, got {}{note}", describe(v)),
                );
                None
            }
        }
    }

    /// An integer in `min..=max`; integral floats (`64.0`) count, `64.5` does not. `why` is
    /// appended to the message when out of range ("segment and ring counts are bounded").
    pub(crate) fn integer(
        &mut self,
        v: &Value,
        path: &Path,
        min: u32,
        max: u32,
        why: &str,
    ) -> Option<u32> {
        let value = match v {
            Value::Number(n) => n.as_u64().map(|u| u as f64).or_else(|| n.as_f64()),
            _ => None,
        };
        match value {
            Some(x) if x.fract() == 0.0 && x >= f64::from(min) && x <= f64::from(max) => {
                Some(x as u32)
            }
            _ => {
                let why = if why.is_empty() {
                    String::new()
                } else {
                    format!(" ({why})")
                };
                self.error(
                    path,
                    format!(
                        "expected an integer in {min}..={max}{why}, got {}",
                        describe(v)
                    ),
                );
                None
            }
        }
    }

    pub(crate) fn boolean(&mut self, v: &Value, path: &Path) -> Option<bool> {
        match v {
            Value::Bool(b) => Some(*b),
            other => {
                self.error(
                    path,
                    format!("expected true or false, got {}", describe(other)),
                );
                None
            }
        }
    }

    pub(crate) fn string<'v>(&mut self, v: &'v Value, path: &Path, what: &str) -> Option<&'v str> {
        match v {
            Value::String(s) => Some(s),
            other => {
                self.error(
                    path,
                    format!("expected {what} (a string), got {}", describe(other)),
                );
                None
            }
        }
    }

    /// One of a fixed set of names; a near miss gets a suggestion.
    pub(crate) fn choice<T: Copy>(
        &mut self,
        v: &Value,
        path: &Path,
        what: &str,
        options: &[(&str, T)],
    ) -> Option<T> {
        let names: Vec<&str> = options.iter().map(|(n, _)| *n).collect();
        match v {
            Value::String(s) => match options.iter().find(|(n, _)| n == s) {
                Some((_, t)) => Some(*t),
                None => {
                    let hint = match nearest(s, &names) {
                        Some(c) => format!("; did you mean `{c}`?"),
                        None => String::new(),
                    };
                    self.error(
                        path,
                        format!(
                            "unknown {what} `{}`; expected one of: {}{hint}",
                            truncate(s, 48),
                            list(&names)
                        ),
                    );
                    None
                }
            },
            other => {
                self.error(
                    path,
                    format!(
                        "expected {what}, one of: {}; got {}",
                        list(&names),
                        describe(other)
                    ),
                );
                None
            }
        }
    }

    // ---- Tuples -----------------------------------------------------------------------------

    /// `N` numbers in an array, each within `bounds`. `what` is e.g. "an RGB triple [r, g, b]".
    pub(crate) fn numbers<const N: usize>(
        &mut self,
        v: &Value,
        path: &Path,
        what: &str,
        bounds: Bounds,
    ) -> Option<[f64; N]> {
        let parsed = match v {
            Value::Array(items) if items.len() == N => {
                let mut out = [0.0; N];
                let mut ok = true;
                for (slot, item) in out.iter_mut().zip(items) {
                    match item.as_f64() {
                        Some(x) if bounds.contains(x) => *slot = x + 0.0,
                        _ => ok = false,
                    }
                }
                ok.then_some(out)
            }
            _ => None,
        };
        if parsed.is_none() {
            let each = match bounds {
                Bounds::Finite => String::new(),
                b => format!(" with each value{}", b.constraint()),
            };
            let overflow = match v {
                Value::Array(items) => items
                    .iter()
                    .map(|i| overflow_note(i.as_f64()))
                    .find(|n| !n.is_empty())
                    .unwrap_or(""),
                _ => "",
            };
            self.error(
                path,
                format!("expected {what}{each}, got {}{overflow}", describe(v)),
            );
        }
        parsed
    }

    pub(crate) fn rgb(&mut self, v: &Value, path: &Path, bounds: Bounds) -> Option<[f64; 3]> {
        self.numbers(v, path, "an RGB triple [r, g, b]", bounds)
    }

    /// A point: three coordinates (each within ±[`MAX_COORDINATE`]).
    pub(crate) fn vec3(&mut self, v: &Value, path: &Path) -> Option<[f64; 3]> {
        self.numbers(
            v,
            path,
            "[x, y, z] (three finite numbers)",
            Bounds::Coordinate,
        )
    }

    /// A direction: three coordinates, at least [`MIN_DIRECTION_LENGTH`] long (normalisable
    /// in f32 by the same guard on every renderer).
    pub(crate) fn direction(&mut self, v: &Value, path: &Path) -> Option<[f64; 3]> {
        let d = self.vec3(v, path)?;
        if d == [0.0; 3] {
            self.error(path, "expected a non-zero direction, got [0, 0, 0]");
            return None;
        }
        let length = d.iter().map(|c| c * c).sum::<f64>().sqrt();
        if length < MIN_DIRECTION_LENGTH {
            self.error(
                path,
                format!(
                    "expected a direction at least {} long, got {} (length {}): too short to \
                     normalise in f32",
                    format_f64(MIN_DIRECTION_LENGTH),
                    describe(v),
                    format_f64(length)
                ),
            );
            return None;
        }
        Some(d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn paths_render_like_json_paths() {
        let root = Path::ROOT;
        assert_eq!(root.render(), "$");
        let lights = root.key("lights");
        let l2 = lights.index(2);
        let att = l2.key("attenuation");
        assert_eq!(att.key("linear").render(), "lights[2].attenuation.linear");
        let mats = root.key("materials");
        assert_eq!(
            mats.key("my shiny").key("ks").render(),
            "materials[\"my shiny\"].ks"
        );
    }

    /// Issue 24, item 11: a bound in a message reads as a person writes it.
    #[test]
    fn bounds_in_messages_are_written_as_people_write_them() {
        assert_eq!(
            Bounds::AboveAtMost(0.0, crate::scene::MAX_COORDINATE).constraint(),
            " > 0 and <= 1e18"
        );
        assert_eq!(Bounds::Within(0.5, 1000.0).constraint(), " in 0.5..=1000");
        assert_eq!(Bounds::AtLeast(1e-6).constraint(), " >= 1e-6");
        // Control: canonical JSON keeps JSON.stringify's form.
        assert_eq!(format_f64(1e18), "1000000000000000000");
    }

    #[test]
    fn numbers_print_canonically() {
        assert_eq!(format_f64(-0.0), "0");
        assert_eq!(format_f64(1.0), "1");
        assert_eq!(format_f64(0.1), "0.1");
        assert_eq!(format_f64(-2.5), "-2.5");
        assert_eq!(format_f64(1e300), "1e+300");
        assert_eq!(format_f64(-1.5e-7), "-1.5e-7");
        assert_eq!(format_f64(1e-6), "0.000001");
        assert_eq!(format_f64(123.456), "123.456");
        assert_eq!(format_f64(1e20), "100000000000000000000");
        assert_eq!(format_f64(1e21), "1e+21");
        assert_eq!(format_f64(2.5e21), "2.5e+21");
        assert_eq!(format_f64(f64::MIN_POSITIVE), "2.2250738585072014e-308");
        // Every form reads back to the same f64.
        for x in [
            1e300,
            -1.5e-7,
            1e-6,
            0.1 + 0.2,
            1e21,
            5e-324,
            f64::MAX,
            4096.0,
            1.0 / 3.0,
        ] {
            assert_eq!(format_f64(x).parse::<f64>().ok(), Some(x), "{x:e}");
        }
    }

    #[test]
    fn suggestions_find_typos_and_abbreviations() {
        let keys = ["diffuse", "specular", "color", "position"];
        assert_eq!(nearest("difuse", &keys), Some("diffuse"));
        assert_eq!(nearest("Colour", &keys), Some("color"));
        assert_eq!(nearest("zzz", &keys), None);
        assert_eq!(nearest("b", &["a", "c"]), None);
        assert_eq!(nearest("kx", &["ka", "kd"]), Some("ka"));
        assert_eq!(
            nearest("fov", &["eye", "fov_y_deg", "near"]),
            Some("fov_y_deg")
        );
    }

    #[test]
    fn integers_accept_integral_floats_only() {
        let mut r = Reader::default();
        let p = Path::ROOT;
        assert_eq!(r.integer(&json!(64.0), &p, 3, 2048, ""), Some(64));
        assert_eq!(r.integer(&json!(64.5), &p, 3, 2048, ""), None);
        assert_eq!(r.integer(&json!(-1), &p, 0, 10, ""), None);
        assert_eq!(r.error_count(), 2);
        let errors = r.finish();
        assert_eq!(
            errors[0].message,
            "expected an integer in 3..=2048, got 64.5"
        );
    }

    #[test]
    fn errors_are_capped() {
        let mut r = Reader::default();
        for _ in 0..MAX_ERRORS + 5 {
            r.error(&Path::ROOT, "x");
        }
        let errors = r.finish();
        assert_eq!(errors.len(), MAX_ERRORS + 1);
        assert!(errors[MAX_ERRORS].message.starts_with("5 more errors"));
    }
}
