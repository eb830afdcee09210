//! Real roots of a polynomial inside an interval, by derivative recursion: the roots of p′ split
//! the interval into pieces on which p is monotone, so each piece holds at most one root, which a
//! sign change brackets and safeguarded Newton refines. Unlike sampling the function along the
//! ray, this cannot step over two close roots (a grazing hit on the torus), however close.

/// Highest degree handled (the torus quartic).
pub const MAX_DEGREE: usize = 4;

/// `coefficients[i]` multiplies tᶦ.
#[derive(Clone, Copy, Debug)]
pub struct Polynomial {
    coefficients: [f64; MAX_DEGREE + 1],
    degree: usize,
}

impl Polynomial {
    /// From coefficients in ascending order (c₀ + c₁t + …); at most `MAX_DEGREE + 1` of them.
    pub fn new(ascending: &[f64]) -> Self {
        debug_assert!(!ascending.is_empty() && ascending.len() <= MAX_DEGREE + 1);
        let mut coefficients = [0.0; MAX_DEGREE + 1];
        let n = ascending.len().min(MAX_DEGREE + 1);
        coefficients[..n].copy_from_slice(&ascending[..n]);
        let mut degree = n.saturating_sub(1);
        while degree > 0 && coefficients[degree] == 0.0 {
            degree -= 1;
        }
        Self {
            coefficients,
            degree,
        }
    }

    pub fn eval(&self, t: f64) -> f64 {
        self.coefficients[..=self.degree]
            .iter()
            .rev()
            .fold(0.0, |acc, &c| acc * t + c)
    }

    /// p(t) and p′(t) together (Horner).
    fn eval_with_derivative(&self, t: f64) -> (f64, f64) {
        let mut p = 0.0;
        let mut dp = 0.0;
        for &c in self.coefficients[..=self.degree].iter().rev() {
            dp = dp * t + p;
            p = p * t + c;
        }
        (p, dp)
    }

    fn derivative(&self) -> Self {
        let mut coefficients = [0.0; MAX_DEGREE + 1];
        for i in 1..=self.degree {
            coefficients[i - 1] = self.coefficients[i] * i as f64;
        }
        Self {
            coefficients,
            degree: self.degree.saturating_sub(1),
        }
    }

    /// The real roots in `[lo, hi]`, ascending, written to `out`; returns how many.
    /// Roots of even multiplicity (no sign change) are found only where p is exactly 0.
    pub fn roots_in(&self, lo: f64, hi: f64, out: &mut [f64; MAX_DEGREE]) -> usize {
        let ordered = lo <= hi; // false for NaN too
        if !ordered || !lo.is_finite() || !hi.is_finite() {
            return 0;
        }
        if self.degree == 0 {
            return 0; // a constant: no isolated roots (an identically zero one has no surface)
        }
        if self.degree == 1 {
            let t = -self.coefficients[0] / self.coefficients[1];
            if t >= lo && t <= hi {
                out[0] = t;
                return 1;
            }
            return 0;
        }
        // Break points: lo, the critical points inside, hi.
        let mut critical = [0.0; MAX_DEGREE];
        let n_critical = self.derivative().roots_in(lo, hi, &mut critical);
        let mut breaks = [0.0; MAX_DEGREE + 2];
        breaks[0] = lo;
        breaks[1..=n_critical].copy_from_slice(&critical[..n_critical]);
        breaks[n_critical + 1] = hi;

        let mut found = 0;
        let mut previous = f64::NEG_INFINITY;
        for w in breaks[..n_critical + 2].windows(2) {
            if let Some(t) = self.monotone_root(w[0], w[1]) {
                // A root at a shared break point would be reported by both neighbours.
                if t > previous && found < MAX_DEGREE {
                    out[found] = t;
                    found += 1;
                    previous = t;
                }
            }
        }
        found
    }

    /// The root on `[a, b]`, where p is monotone, if p changes sign (or vanishes) there.
    fn monotone_root(&self, a: f64, b: f64) -> Option<f64> {
        let fa = self.eval(a);
        let fb = self.eval(b);
        if fa == 0.0 {
            return Some(a);
        }
        if fb == 0.0 {
            return Some(b);
        }
        if (fa < 0.0) == (fb < 0.0) {
            return None;
        }
        // Safeguarded Newton: keep a bracket [lo, hi] with p(lo) < 0 < p(hi) in sign terms,
        // bisect whenever the Newton step leaves it or does not shrink it fast enough.
        let (mut lo, mut hi) = if fa < 0.0 { (a, b) } else { (b, a) };
        let mut t = 0.5 * (a + b);
        let mut last_step = (b - a).abs();
        for _ in 0..200 {
            let (f, df) = self.eval_with_derivative(t);
            if f == 0.0 {
                return Some(t);
            }
            if f < 0.0 {
                lo = t;
            } else {
                hi = t;
            }
            let newton = t - f / df;
            let inside = df != 0.0 && newton.is_finite() && (newton - lo) * (newton - hi) < 0.0;
            let step = (newton - t).abs();
            let next = if inside && step < 0.5 * last_step {
                newton
            } else {
                0.5 * (lo + hi)
            };
            last_step = (next - t).abs();
            if next == t || last_step <= f64::EPSILON * t.abs().max(f64::MIN_POSITIVE) {
                return Some(next);
            }
            t = next;
            if lo == hi || 0.5 * (lo + hi) == lo || 0.5 * (lo + hi) == hi {
                return Some(t);
            }
        }
        Some(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn from_roots(roots: &[f64]) -> Polynomial {
        // ∏ (t − rᵢ), ascending coefficients
        let mut c = vec![1.0];
        for &r in roots {
            let mut next = vec![0.0; c.len() + 1];
            for (i, &ci) in c.iter().enumerate() {
                next[i + 1] += ci;
                next[i] -= r * ci;
            }
            c = next;
        }
        Polynomial::new(&c)
    }

    #[test]
    fn finds_every_simple_root_in_order() {
        let p = from_roots(&[-1.5, 0.25, 0.5, 3.0]);
        let mut out = [0.0; MAX_DEGREE];
        let n = p.roots_in(-10.0, 10.0, &mut out);
        assert_eq!(n, 4);
        for (got, want) in out.iter().zip([-1.5, 0.25, 0.5, 3.0]) {
            assert!((got - want).abs() < 1e-13, "{got} vs {want}");
        }
        assert_eq!(p.roots_in(0.3, 2.0, &mut out), 1);
        assert!((out[0] - 0.5).abs() < 1e-14);
    }

    #[test]
    fn separates_nearly_double_roots() {
        // Two roots 2e-7 apart: a grazing ray through a torus. Sampling would step over them.
        let p = from_roots(&[-2.0, 1.0, 1.0 + 2e-7, 4.0]);
        let mut out = [0.0; MAX_DEGREE];
        assert_eq!(p.roots_in(-5.0, 5.0, &mut out), 4);
        assert!(
            (out[1] - 1.0).abs() < 1e-9 && (out[2] - 1.0 - 2e-7).abs() < 1e-9,
            "{out:?}"
        );
    }

    #[test]
    fn degenerate_inputs_give_no_roots() {
        let mut out = [0.0; MAX_DEGREE];
        assert_eq!(
            Polynomial::new(&[1.0, 0.0, 1.0]).roots_in(-5.0, 5.0, &mut out),
            0
        );
        assert_eq!(Polynomial::new(&[0.0]).roots_in(-5.0, 5.0, &mut out), 0);
        assert_eq!(from_roots(&[1.0]).roots_in(f64::NAN, 5.0, &mut out), 0);
        assert_eq!(from_roots(&[1.0, 2.0]).roots_in(3.0, 2.0, &mut out), 0);
    }
}
