//! A second-order jet over the twelve coordinates of a contact pair: a value, its gradient
//! and its Hessian, carried through `+ − × ÷ √` exactly (forward-mode differentiation to
//! second order), so that the squared distances of [`super::distance`] written once give
//! the barrier's gradient and Hessian with no hand-derived formula and no finite difference.

use crate::implicit::real::Real;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// Variables: the 4 nodes × 3 axes of a pair, `3 node + axis`.
pub const VARS: usize = 12;

/// `f(x)` with `∇f` and `∇²f` (row-major, symmetric) over the [`VARS`] coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jet {
    /// The value.
    pub v: f64,
    /// The gradient.
    pub g: [f64; VARS],
    /// The Hessian.
    pub h: [f64; VARS * VARS],
}

impl Jet {
    /// A constant.
    pub fn constant(v: f64) -> Jet {
        Jet {
            v,
            g: [0.0; VARS],
            h: [0.0; VARS * VARS],
        }
    }

    /// Coordinate `k` as a variable at value `v`.
    pub fn variable(v: f64, k: usize) -> Jet {
        let mut j = Jet::constant(v);
        j.g[k] = 1.0;
        j
    }

    /// `φ(self)` from `φ`, `φ'` and `φ''` at the value (the chain rule to second order).
    pub fn map(self, f0: f64, f1: f64, f2: f64) -> Jet {
        let mut out = Jet::constant(f0);
        for i in 0..VARS {
            out.g[i] = f1 * self.g[i];
        }
        for i in 0..VARS {
            for k in 0..VARS {
                out.h[i * VARS + k] = f1 * self.h[i * VARS + k] + f2 * self.g[i] * self.g[k];
            }
        }
        out
    }

    /// `1 / self`.
    pub fn recip(self) -> Jet {
        let v = self.v;
        self.map(1.0 / v, -1.0 / (v * v), 2.0 / (v * v * v))
    }
}

impl Add for Jet {
    type Output = Jet;
    fn add(mut self, o: Jet) -> Jet {
        self.v += o.v;
        for (a, b) in self.g.iter_mut().zip(&o.g) {
            *a += b;
        }
        for (a, b) in self.h.iter_mut().zip(&o.h) {
            *a += b;
        }
        self
    }
}

impl Neg for Jet {
    type Output = Jet;
    fn neg(mut self) -> Jet {
        self.v = -self.v;
        self.g.iter_mut().for_each(|x| *x = -*x);
        self.h.iter_mut().for_each(|x| *x = -*x);
        self
    }
}

impl Sub for Jet {
    type Output = Jet;
    fn sub(self, o: Jet) -> Jet {
        self + (-o)
    }
}

impl Mul for Jet {
    type Output = Jet;
    fn mul(self, o: Jet) -> Jet {
        let mut out = Jet::constant(self.v * o.v);
        for i in 0..VARS {
            out.g[i] = self.v * o.g[i] + o.v * self.g[i];
        }
        for i in 0..VARS {
            for k in 0..VARS {
                let at = i * VARS + k;
                out.h[at] =
                    self.v * o.h[at] + o.v * self.h[at] + self.g[i] * o.g[k] + o.g[i] * self.g[k];
            }
        }
        out
    }
}

impl Div for Jet {
    type Output = Jet;
    // a / b is a · (1 / b): the reciprocal's jet carries the quotient rule.
    #[allow(clippy::suspicious_arithmetic_impl)]
    fn div(self, o: Jet) -> Jet {
        self * o.recip()
    }
}

impl Real for Jet {
    fn of(x: f64) -> Self {
        Jet::constant(x)
    }
    fn value(self) -> f64 {
        self.v
    }
    fn sqrt(self) -> Self {
        let r = self.v.sqrt();
        if r == 0.0 {
            return Jet::constant(0.0);
        }
        self.map(r, 0.5 / r, -0.25 / (r * self.v))
    }
    fn atan2(self, x: Self) -> Self {
        // The derivatives of atan(y/x) (or of −atan(x/y) where |y| > |x|), which equal
        // atan2's, with atan2's value.
        let mut out = if x.v.abs() >= self.v.abs() && x.v != 0.0 {
            let t = self / x;
            let q = 1.0 + t.v * t.v;
            t.map(0.0, 1.0 / q, -2.0 * t.v / (q * q))
        } else if self.v != 0.0 {
            let t = x / self;
            let q = 1.0 + t.v * t.v;
            t.map(0.0, -1.0 / q, 2.0 * t.v / (q * q))
        } else {
            Jet::constant(0.0)
        };
        out.v = self.v.atan2(x.v);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `f` at `x` on jets against central differences of its value (f64): gradient and
    /// Hessian to 1e-6 relative (step 1e-4 on a smooth function of order-one values: the
    /// truncation error is about 1e-8, rounding about 1e-12 / 1e-8).
    fn check(x: [f64; VARS], f: impl Fn(&[Jet; VARS]) -> Jet) {
        let jets: [Jet; VARS] = std::array::from_fn(|k| Jet::variable(x[k], k));
        let j = f(&jets);
        let value = |y: [f64; VARS]| f(&y.map(Jet::constant)).v;
        let eps = 1e-4;
        for i in 0..VARS {
            let (mut p, mut m) = (x, x);
            p[i] += eps;
            m[i] -= eps;
            let fd = (value(p) - value(m)) / (2.0 * eps);
            assert!(
                (fd - j.g[i]).abs() <= 1e-6 * (1.0 + fd.abs()),
                "g[{i}] {fd} {}",
                j.g[i]
            );
            for k in 0..VARS {
                let at = |di: f64, dk: f64| {
                    let mut y = x;
                    y[i] += di;
                    y[k] += dk;
                    value(y)
                };
                let fd = (at(eps, eps) - at(eps, -eps) - at(-eps, eps) + at(-eps, -eps))
                    / (4.0 * eps * eps);
                let h = j.h[i * VARS + k];
                assert!(
                    (fd - h).abs() <= 1e-5 * (1.0 + fd.abs()),
                    "h[{i},{k}] {fd} {h}"
                );
            }
        }
    }

    #[test]
    fn products_quotients_and_roots_differentiate_to_second_order() {
        let x: [f64; VARS] = std::array::from_fn(|k| 0.3 + 0.17 * k as f64);
        check(x, |v| {
            (v[0] * v[1] + v[2] * v[3] * v[4]) / (v[5] * v[5] + v[6]) + (v[7] * v[8] + v[9]).sqrt()
                - v[10] / v[11]
        });
        check(x, |v| v[3].atan2(v[1] - v[7]) + v[2].atan2(v[0]));
    }
}
