//! Numbers the element gradients are written over once: `f64` for values, and [`DualVec`]
//! (a value and its derivatives along 12 directions) so that the same code, run once with
//! every coordinate seeded, gives the element's Hessian exactly (forward-mode
//! differentiation of the analytic gradient, not finite differences).

use std::ops::{Add, Div, Mul, Neg, Sub};

/// What the element gradients need of a number.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// A constant.
    fn of(x: f64) -> Self;
    /// The value (the derivative dropped).
    fn value(self) -> f64;
    /// √x.
    fn sqrt(self) -> Self;
    /// atan2(self, x).
    fn atan2(self, x: Self) -> Self;
}

impl Real for f64 {
    fn of(x: f64) -> Self {
        x
    }
    fn value(self) -> f64 {
        self
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    fn atan2(self, x: Self) -> Self {
        f64::atan2(self, x)
    }
}

/// How many directions a [`DualVec`] carries: 12, the coordinates of a crease's four nodes.
pub const DUAL_LANES: usize = 12;

/// A value and its derivatives along [`DUAL_LANES`] directions at once: the gradient code run
/// once on dual vectors seeded with the unit directions gives every column of an element's Hessian in
/// one pass, each value (and each `sqrt`, `atan2`) computed once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DualVec {
    /// The value.
    pub v: f64,
    /// The derivatives (unused lanes stay zero).
    pub d: [f64; DUAL_LANES],
}

impl DualVec {
    /// A constant (all derivatives zero).
    pub fn constant(v: f64) -> DualVec {
        DualVec {
            v,
            d: [0.0; DUAL_LANES],
        }
    }
    /// A variable seeded along direction `lane`.
    pub fn variable(v: f64, lane: usize) -> DualVec {
        let mut j = DualVec::constant(v);
        j.d[lane] = 1.0;
        j
    }
    fn with(v: f64, d: [f64; DUAL_LANES]) -> DualVec {
        DualVec { v, d }
    }
}

impl Add for DualVec {
    type Output = DualVec;
    fn add(self, o: DualVec) -> DualVec {
        DualVec::with(self.v + o.v, std::array::from_fn(|k| self.d[k] + o.d[k]))
    }
}

impl Sub for DualVec {
    type Output = DualVec;
    fn sub(self, o: DualVec) -> DualVec {
        DualVec::with(self.v - o.v, std::array::from_fn(|k| self.d[k] - o.d[k]))
    }
}

// The product rule: other operators inside are the derivative's, not a slip.
#[allow(clippy::suspicious_arithmetic_impl)]
impl Mul for DualVec {
    type Output = DualVec;
    fn mul(self, o: DualVec) -> DualVec {
        DualVec::with(
            self.v * o.v,
            std::array::from_fn(|k| self.d[k] * o.v + self.v * o.d[k]),
        )
    }
}

// The quotient rule: other operators inside are the derivative's, not a slip.
#[allow(clippy::suspicious_arithmetic_impl)]
impl Div for DualVec {
    type Output = DualVec;
    fn div(self, o: DualVec) -> DualVec {
        let q = self.v / o.v;
        DualVec::with(q, std::array::from_fn(|k| (self.d[k] - q * o.d[k]) / o.v))
    }
}

impl Neg for DualVec {
    type Output = DualVec;
    fn neg(self) -> DualVec {
        DualVec::with(-self.v, self.d.map(|x| -x))
    }
}

impl Real for DualVec {
    fn of(x: f64) -> Self {
        DualVec::constant(x)
    }
    fn value(self) -> f64 {
        self.v
    }
    fn sqrt(self) -> Self {
        let r = self.v.sqrt();
        let s = if r > 0.0 { 0.5 / r } else { 0.0 };
        DualVec::with(r, self.d.map(|x| x * s))
    }
    fn atan2(self, x: Self) -> Self {
        let r2 = x.v * x.v + self.v * self.v;
        let s = if r2 > 0.0 { 1.0 / r2 } else { 0.0 };
        DualVec::with(
            self.v.atan2(x.v),
            std::array::from_fn(|k| (x.v * self.d[k] - self.v * x.d[k]) * s),
        )
    }
}

/// A 3-vector of [`Real`]s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct V3<T>(pub [T; 3]);

impl<T: Real> V3<T> {
    /// From `f64` coordinates.
    pub fn of(p: [f64; 3]) -> Self {
        V3(p.map(T::of))
    }
    /// The zero vector.
    pub fn zero() -> Self {
        V3([T::of(0.0); 3])
    }
    /// Dot product.
    pub fn dot(self, o: Self) -> T {
        self.0[0] * o.0[0] + self.0[1] * o.0[1] + self.0[2] * o.0[2]
    }
    /// Cross product.
    pub fn cross(self, o: Self) -> Self {
        let (a, b) = (self.0, o.0);
        V3([
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ])
    }
    /// Squared length.
    pub fn length_squared(self) -> T {
        self.dot(self)
    }
    /// Length.
    pub fn length(self) -> T {
        self.length_squared().sqrt()
    }
    /// `self · s`.
    pub fn scale(self, s: T) -> Self {
        V3(self.0.map(|x| x * s))
    }
    /// The values.
    pub fn value(self) -> [f64; 3] {
        self.0.map(Real::value)
    }
}

impl<T: Real> Add for V3<T> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        V3([self.0[0] + o.0[0], self.0[1] + o.0[1], self.0[2] + o.0[2]])
    }
}

impl<T: Real> Sub for V3<T> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        V3([self.0[0] - o.0[0], self.0[1] - o.0[1], self.0[2] - o.0[2]])
    }
}

impl<T: Real> Neg for V3<T> {
    type Output = Self;
    fn neg(self) -> Self {
        V3(self.0.map(|x| -x))
    }
}
