//! Sums of f64 that do not depend on the order of their terms: the exact
//! sum, kept as non-overlapping partials (Shewchuk's expansions), rounded
//! once to the nearest double at the end (the method of Python's
//! `math.fsum`).
//!
//! Why: the whole-bed scalars of the log add tens of thousands of terms.
//! Added in index order, their last bits follow the particle layout, the
//! task split and, over MPI, the domain decomposition. The correctly rounded
//! exact sum is one number whichever order or grouping the terms came in,
//! and two partial sums merge without rounding.

/// Partials a sum of finite doubles can need: the exponent range (2098
/// bits) over the 53-bit mantissa, plus room for the one being added.
const MAX_PARTIALS: usize = 48;

/// An exact running sum of f64 (see the module notes).
#[derive(Debug, Clone, Copy)]
pub struct ExactSum {
    /// Non-overlapping, ascending in magnitude; `partials[..len]`.
    partials: [f64; MAX_PARTIALS],
    len: usize,
    /// Sum of the non-finite terms (infinities, NaN), which have no
    /// partials: it is the result whenever it is not zero.
    special: f64,
}

impl Default for ExactSum {
    fn default() -> Self {
        ExactSum {
            partials: [0.0; MAX_PARTIALS],
            len: 0,
            special: 0.0,
        }
    }
}

impl ExactSum {
    /// Add one term exactly.
    #[inline]
    pub fn add(&mut self, mut x: f64) {
        if !x.is_finite() {
            self.special += x;
            return;
        }
        let mut i = 0;
        for k in 0..self.len {
            let mut y = self.partials[k];
            if x.abs() < y.abs() {
                std::mem::swap(&mut x, &mut y);
            }
            let hi = x + y;
            let lo = y - (hi - x);
            if lo != 0.0 {
                self.partials[i] = lo;
                i += 1;
            }
            x = hi;
        }
        if !x.is_finite() {
            // A partial overflowed: the sum is taken as that infinity.
            self.special += x;
            self.len = 0;
            return;
        }
        if x != 0.0 {
            assert!(i < MAX_PARTIALS, "an exact sum of doubles has few partials");
            self.partials[i] = x;
            i += 1;
        }
        self.len = i;
    }

    /// Add every term of another sum (exact: the result is the sum of both
    /// term sets).
    pub fn merge(&mut self, other: &ExactSum) {
        for &x in &other.partials[..other.len] {
            self.add(x);
        }
        self.special += other.special;
    }

    /// The exact sum rounded to the nearest double (ties to even).
    pub fn value(&self) -> f64 {
        if self.special != 0.0 || self.special.is_nan() {
            return self.special;
        }
        let p = &self.partials[..self.len];
        let mut n = p.len();
        if n == 0 {
            return 0.0;
        }
        n -= 1;
        let mut hi = p[n];
        let mut lo = 0.0;
        while n > 0 {
            let x = hi;
            let y = p[n - 1];
            n -= 1;
            hi = x + y;
            let yr = hi - x;
            lo = y - yr;
            if lo != 0.0 {
                break;
            }
        }
        // Round half to even in the sense of the exact sum: when the
        // remainder is exactly half an ulp and the partials below push the
        // same way, the rounding goes up.
        if n > 0 && ((lo < 0.0 && p[n - 1] < 0.0) || (lo > 0.0 && p[n - 1] > 0.0)) {
            let y = lo * 2.0;
            let x = hi + y;
            let yr = x - hi;
            if y == yr {
                hi = x;
            }
        }
        hi
    }
}

impl ExactSum {
    /// Append as f64 words: the partial count, the non-finite sum, the
    /// partials (for a transport between processes).
    pub fn encode(&self, out: &mut Vec<f64>) {
        out.push(self.len as f64);
        out.push(self.special);
        out.extend_from_slice(&self.partials[..self.len]);
    }

    /// Read what `encode` wrote at the start of `words`; the rest after it.
    pub fn decode<'a>(&mut self, words: &'a [f64]) -> &'a [f64] {
        let len = (words[0] as usize).min(MAX_PARTIALS);
        self.len = len;
        self.special = words[1];
        self.partials[..len].copy_from_slice(&words[2..2 + len]);
        &words[2 + len..]
    }
}

impl std::iter::FromIterator<f64> for ExactSum {
    fn from_iter<I: IntoIterator<Item = f64>>(terms: I) -> Self {
        let mut s = ExactSum::default();
        for x in terms {
            s.add(x);
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64;

    #[test]
    fn sums_that_plain_addition_gets_wrong_are_exact() {
        let s: ExactSum = [1e100, 1.0, -1e100].into_iter().collect();
        assert_eq!(s.value(), 1.0);
        let s: ExactSum = [0.1; 10].into_iter().collect();
        assert_eq!(s.value(), 1.0);
        let s: ExactSum = [1.0, 1e-16, 1e-16].into_iter().collect();
        assert_eq!(s.value(), 1.0000000000000002);
        // Half an ulp of 1 exactly, then a little more below it: up.
        let s: ExactSum = [1.0, 2f64.powi(-53), 2f64.powi(-100)].into_iter().collect();
        assert_eq!(s.value(), 1.0 + f64::EPSILON);
        // Exactly half: to even.
        let s: ExactSum = [1.0, 2f64.powi(-53)].into_iter().collect();
        assert_eq!(s.value(), 1.0);
        assert_eq!(ExactSum::default().value(), 0.0);
    }

    #[test]
    fn the_order_and_the_grouping_of_the_terms_do_not_matter() {
        let mut rng = Pcg64::seed_from_u64(3);
        let terms: Vec<f64> = (0..5000)
            .map(|_| {
                let e: i32 = rng.random_range(-30..30);
                rng.random_range(-1.0..1.0) * 2f64.powi(e)
            })
            .collect();
        let whole: ExactSum = terms.iter().copied().collect();
        let mut reversed = terms.clone();
        reversed.reverse();
        let back: ExactSum = reversed.iter().copied().collect();
        assert_eq!(whole.value().to_bits(), back.value().to_bits());
        let mut merged = ExactSum::default();
        for part in terms.chunks(333) {
            merged.merge(&part.iter().copied().collect());
        }
        assert_eq!(whole.value().to_bits(), merged.value().to_bits());
        // And plain addition does depend on the order here.
        let plain: f64 = terms.iter().sum();
        let plain_back: f64 = reversed.iter().sum();
        assert_ne!(plain.to_bits(), plain_back.to_bits());
    }

    #[test]
    fn non_finite_terms_give_the_plain_answer() {
        let s: ExactSum = [1.0, f64::INFINITY, 2.0].into_iter().collect();
        assert_eq!(s.value(), f64::INFINITY);
        let s: ExactSum = [f64::INFINITY, f64::NEG_INFINITY].into_iter().collect();
        assert!(s.value().is_nan());
        let s: ExactSum = [1.0, f64::NAN].into_iter().collect();
        assert!(s.value().is_nan());
        let s: ExactSum = [f64::MAX, f64::MAX].into_iter().collect();
        assert_eq!(s.value(), f64::INFINITY);
    }
}
