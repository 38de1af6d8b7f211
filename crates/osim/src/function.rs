//! OpenSim one-variable functions (joint couplings, moving path points).

use roxmltree::{Document, Node};

use crate::error::OsimError;
use crate::xml::{self, location};

/// A function of one coordinate.
#[derive(Clone, Debug, PartialEq)]
pub enum Function {
    /// `Constant`: a value.
    Constant(f64),
    /// `LinearFunction`: `slope x + intercept`.
    Linear {
        /// Slope.
        slope: f64,
        /// Intercept.
        intercept: f64,
    },
    /// `PolynomialFunction`: coefficients from the highest order down (OpenSim's order).
    Polynomial(Vec<f64>),
    /// A cubic spline through knots (`SimmSpline`, `NaturalCubicSpline`, `GCVSpline` read as
    /// an interpolating cubic), or linear interpolation (`PiecewiseLinearFunction`).
    Spline(Spline),
    /// `MultiplierFunction`: `scale f(x)`.
    Scaled(Box<Function>, f64),
}

impl Function {
    /// The identity `x` (the function of an undecorated joint coordinate).
    pub fn identity() -> Self {
        Function::Linear {
            slope: 1.0,
            intercept: 0.0,
        }
    }

    /// Value at `x`.
    pub fn eval(&self, x: f64) -> f64 {
        match self {
            Function::Constant(c) => *c,
            Function::Linear { slope, intercept } => slope * x + intercept,
            Function::Polynomial(c) => c.iter().fold(0.0, |acc, &a| acc * x + a),
            Function::Spline(s) => s.eval(x),
            Function::Scaled(f, s) => s * f.eval(x),
        }
    }

    /// True for `x` exactly (slope 1, intercept 0).
    pub fn is_identity(&self) -> bool {
        match self {
            Function::Linear { slope, intercept } => *slope == 1.0 && *intercept == 0.0,
            Function::Scaled(f, s) => *s == 1.0 && f.is_identity(),
            _ => false,
        }
    }

    /// True if the value does not depend on `x`.
    pub fn is_constant(&self) -> bool {
        match self {
            Function::Constant(_) => true,
            Function::Linear { slope, .. } => *slope == 0.0,
            Function::Polynomial(c) => c.len() <= 1,
            Function::Spline(s) => s.y.windows(2).all(|w| w[0] == w[1]),
            Function::Scaled(f, s) => *s == 0.0 || f.is_constant(),
        }
    }
}

/// Knot-based interpolant.
#[derive(Clone, Debug, PartialEq)]
pub struct Spline {
    x: Vec<f64>,
    y: Vec<f64>,
    /// Cubic coefficients per knot interval: y + b dx + c dx^2 + d dx^3.
    b: Vec<f64>,
    c: Vec<f64>,
    d: Vec<f64>,
}

/// Spline end conditions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Ends {
    /// Forsythe-Malcolm-Moler: third derivative at each end matched to the cubic through the
    /// four end knots (OpenSim's SimmSpline).
    Fmm,
    /// Zero second derivative at both ends.
    Natural,
    /// Straight lines between knots.
    Linear,
}

impl Spline {
    fn new(x: Vec<f64>, y: Vec<f64>, ends: Ends) -> Self {
        let n = x.len();
        let mut s = Spline {
            b: vec![0.0; n],
            c: vec![0.0; n],
            d: vec![0.0; n],
            x,
            y,
        };
        if n < 3 || ends == Ends::Linear {
            for i in 0..n.saturating_sub(1) {
                s.b[i] = (s.y[i + 1] - s.y[i]) / (s.x[i + 1] - s.x[i]);
            }
            if n >= 2 {
                s.b[n - 1] = s.b[n - 2];
            }
            return s;
        }
        // Tridiagonal system for sigma_i = y''_i / 6 (Forsythe, Malcolm & Moler, "Computer
        // Methods for Mathematical Computations", SPLINE), with the chosen end conditions.
        let h: Vec<f64> = (0..n - 1).map(|i| s.x[i + 1] - s.x[i]).collect();
        let slope: Vec<f64> = (0..n - 1).map(|i| (s.y[i + 1] - s.y[i]) / h[i]).collect();
        let mut diag = vec![0.0; n];
        let mut rhs = vec![0.0; n];
        let mut upper = vec![0.0; n];
        let mut lower = vec![0.0; n];
        for i in 1..n - 1 {
            lower[i] = h[i - 1];
            diag[i] = 2.0 * (h[i - 1] + h[i]);
            upper[i] = h[i];
            rhs[i] = slope[i] - slope[i - 1];
        }
        match ends {
            Ends::Natural => {
                diag[0] = 1.0;
                diag[n - 1] = 1.0;
            }
            _ => {
                diag[0] = -h[0];
                upper[0] = h[0];
                diag[n - 1] = -h[n - 2];
                lower[n - 1] = h[n - 2];
                if n > 3 {
                    let d3 = |a: usize| {
                        // Third divided difference over knots a..a+3.
                        let f1 = |i: usize| slope[i];
                        let f2 = |i: usize| (f1(i + 1) - f1(i)) / (s.x[i + 2] - s.x[i]);
                        (f2(a + 1) - f2(a)) / (s.x[a + 3] - s.x[a])
                    };
                    rhs[0] = h[0] * h[0] * d3(0);
                    rhs[n - 1] = -h[n - 2] * h[n - 2] * d3(n - 4);
                }
            }
        }
        // Thomas algorithm.
        for i in 1..n {
            let m = lower[i] / diag[i - 1];
            diag[i] -= m * upper[i - 1];
            rhs[i] -= m * rhs[i - 1];
        }
        let mut sigma = vec![0.0; n];
        sigma[n - 1] = rhs[n - 1] / diag[n - 1];
        for i in (0..n - 1).rev() {
            sigma[i] = (rhs[i] - upper[i] * sigma[i + 1]) / diag[i];
        }
        for i in 0..n - 1 {
            s.b[i] = slope[i] - h[i] * (sigma[i + 1] + 2.0 * sigma[i]);
            s.c[i] = 3.0 * sigma[i];
            s.d[i] = (sigma[i + 1] - sigma[i]) / h[i];
        }
        s.b[n - 1] = slope[n - 2] + h[n - 2] * (2.0 * sigma[n - 1] + sigma[n - 2]);
        s.c[n - 1] = 3.0 * sigma[n - 1];
        s.d[n - 1] = s.d[n - 2];
        s
    }

    /// Value at `t`; beyond the knots the end cubic continues.
    pub fn eval(&self, t: f64) -> f64 {
        let n = self.x.len();
        if n == 1 {
            return self.y[0];
        }
        let i = if t <= self.x[0] {
            0
        } else if t >= self.x[n - 1] {
            n - 1
        } else {
            self.x.partition_point(|&xi| xi <= t) - 1
        };
        let dx = t - self.x[i];
        self.y[i] + dx * (self.b[i] + dx * (self.c[i] + dx * self.d[i]))
    }
}

/// Names of the function elements this reader understands.
pub const KNOWN: [&str; 8] = [
    "Constant",
    "LinearFunction",
    "PolynomialFunction",
    "SimmSpline",
    "NaturalCubicSpline",
    "GCVSpline",
    "PiecewiseLinearFunction",
    "MultiplierFunction",
];

/// Reads the function element inside `holder` (e.g. a `<TransformAxis>` or `<x_location>`);
/// `None` if it has none. `approx` collects notes on inexact readings (GCVSpline).
pub fn parse_in(
    doc: &Document,
    holder: Node,
    approx: &mut Vec<String>,
) -> Result<Option<Function>, OsimError> {
    // Either the function element directly, or wrapped in <function>.
    let mut node = holder;
    if let Some(f) = xml::child(holder, "function") {
        node = f;
    }
    for c in xml::elements(node) {
        let tag = c.tag_name().name();
        if KNOWN.contains(&tag) {
            return parse(doc, c, approx).map(Some);
        }
        if tag.ends_with("Function") || tag.ends_with("Spline") {
            return Err(OsimError::Unsupported {
                at: location(doc, c),
                message: format!(
                    "function type {tag} is not supported (supported: {})",
                    KNOWN.join(", ")
                ),
            });
        }
    }
    Ok(None)
}

fn parse(doc: &Document, f: Node, approx: &mut Vec<String>) -> Result<Function, OsimError> {
    let tag = f.tag_name().name();
    let bad = |what: &str| OsimError::BadValue {
        at: location(doc, f),
        found: tag.to_string(),
        expected: what.to_string(),
    };
    Ok(match tag {
        "Constant" => Function::Constant(xml::number(doc, f, "value", Some(0.0))?),
        "LinearFunction" => {
            let c = xml::numbers_opt(doc, f, "coefficients")?.unwrap_or(vec![1.0, 0.0]);
            if c.len() != 2 {
                return Err(bad(
                    "a LinearFunction with 2 coefficients (slope, intercept)",
                ));
            }
            Function::Linear {
                slope: c[0],
                intercept: c[1],
            }
        }
        "PolynomialFunction" => {
            let c = xml::numbers_opt(doc, f, "coefficients")?.unwrap_or_default();
            if c.is_empty() {
                return Err(bad("a PolynomialFunction with coefficients"));
            }
            Function::Polynomial(c)
        }
        "SimmSpline" | "NaturalCubicSpline" | "GCVSpline" | "PiecewiseLinearFunction" => {
            let x = xml::numbers_opt(doc, f, "x")?.unwrap_or_default();
            let y = xml::numbers_opt(doc, f, "y")?.unwrap_or_default();
            if x.is_empty() || x.len() != y.len() || x.windows(2).any(|w| w[1] <= w[0]) {
                return Err(bad(
                    "a spline with as many y as x knots, x strictly increasing",
                ));
            }
            let ends = match tag {
                "SimmSpline" => Ends::Fmm,
                "PiecewiseLinearFunction" => Ends::Linear,
                "GCVSpline" => {
                    approx.push(format!(
                        "{}: GCVSpline read as an interpolating natural cubic spline through its knots",
                        location(doc, f)
                    ));
                    Ends::Natural
                }
                _ => Ends::Natural,
            };
            Function::Spline(Spline::new(x, y, ends))
        }
        "MultiplierFunction" => {
            let scale = xml::number(doc, f, "scale", Some(1.0))?;
            let inner = parse_in(doc, f, approx)?.ok_or_else(|| OsimError::Missing {
                at: location(doc, f),
                what: "the multiplied <function>".into(),
            })?;
            Function::Scaled(Box::new(inner), scale)
        }
        _ => return Err(bad("a supported function")),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splines_interpolate_and_reproduce_cubics() {
        let x: Vec<f64> = (0..6).map(|i| i as f64 * 0.5).collect();
        let cubic = |t: f64| 1.0 - 2.0 * t + 0.5 * t * t + 0.3 * t * t * t;
        let y: Vec<f64> = x.iter().map(|&t| cubic(t)).collect();
        let s = Spline::new(x.clone(), y.clone(), Ends::Fmm);
        // FMM end conditions reproduce a cubic exactly.
        for i in 0..=50 {
            let t = -0.2 + 2.9 * i as f64 / 50.0;
            assert!((s.eval(t) - cubic(t)).abs() < 1e-12, "{t}");
        }
        let n = Spline::new(x.clone(), y.clone(), Ends::Natural);
        for (a, b) in x.iter().zip(&y) {
            assert!((n.eval(*a) - b).abs() < 1e-12);
        }
        let l = Spline::new(vec![0.0, 1.0], vec![1.0, 3.0], Ends::Linear);
        assert_eq!(l.eval(0.25), 1.5);
    }

    #[test]
    fn polynomial_is_highest_order_first() {
        let p = Function::Polynomial(vec![2.0, 0.0, 1.0]);
        assert_eq!(p.eval(3.0), 19.0);
        assert!(Function::identity().is_identity());
        assert!(Function::Constant(2.0).is_constant());
    }
}
