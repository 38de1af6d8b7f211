//! Transcription schemes and the variable layout of one phase.
//!
//! With `N` intervals, `h = T / N`, nodes `k = 0..N` at `t_k = k h`:
//!
//! | scheme | evaluation points `c` | dynamics rows | controls |
//! |---|---|---|---|
//! | [`Scheme::BackwardEuler`] | `c = 1..N` at `t_c` | `F(X_c, (X_c - X_{c-1})/h, U_c, p) = 0` | `U_1..U_N` |
//! | [`Scheme::Midpoint`] | `c = 1..N` at `t_c - h/2` | `F((X_c + X_{c-1})/2, (X_c - X_{c-1})/h, U_c, p) = 0` | `U_1..U_N` |
//! | [`Scheme::Trapezoidal`] | `c = 0..N` at `t_c` | `F(X_c, V_c, U_c, p) = 0` and `X_k - X_{k-1} = h/2 (V_k + V_{k-1})` | `U_0..U_N` |
//!
//! Integral goals use the matching quadrature: `sum_c h L_c` for backward Euler and midpoint
//! (`L_c` evaluated at the scheme's point, i.e. at `(X_c, U_c)` or `((X_c + X_{c-1})/2, U_c)`), and
//! the trapezoidal rule `sum_c w_c L_c` with `w_0 = w_N = h/2`, `w_c = h` otherwise.
//!
//! Variables of one phase, in this order (see [`PhaseLayout`]):
//! `[X_0 .. X_N, U (N or N+1 points), V_0 .. V_N (trapezoidal only), T (free duration only)]`,
//! each `X_k` being the `nx` states in model order and each `U_c` the `nu` controls. Phases are
//! stacked in problem order and the shared static parameters come last.

use serde::{Deserialize, Serialize};

/// How the dynamics are transcribed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Scheme {
    /// Backward (implicit) Euler, first order.
    BackwardEuler,
    /// Implicit midpoint, second order.
    Midpoint,
    /// Trapezoidal with derivative variables, second order.
    Trapezoidal,
}

impl Scheme {
    /// Every scheme, for loops in tests and studies.
    pub const ALL: [Scheme; 3] = [Scheme::BackwardEuler, Scheme::Midpoint, Scheme::Trapezoidal];

    /// Short name.
    pub fn name(&self) -> &'static str {
        match self {
            Scheme::BackwardEuler => "backward_euler",
            Scheme::Midpoint => "midpoint",
            Scheme::Trapezoidal => "trapezoidal",
        }
    }
}

/// Scheme and mesh (uniform, `intervals` per phase).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Transcription {
    /// The scheme.
    pub scheme: Scheme,
    /// Number of intervals `N` per phase.
    pub intervals: usize,
}

impl Transcription {
    /// `scheme` on `intervals` intervals.
    pub fn new(scheme: Scheme, intervals: usize) -> Self {
        Transcription { scheme, intervals }
    }
}

/// Where the variables of one phase live in the decision vector.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PhaseLayout {
    /// Scheme of the phase.
    pub scheme: Scheme,
    /// Number of intervals `N`.
    pub intervals: usize,
    /// Number of states.
    pub nx: usize,
    /// Number of controls.
    pub nu: usize,
    /// Index of `X_0[0]`; `X_k[i]` is at `states + k * nx + i`.
    pub states: usize,
    /// Index of the first control; see [`PhaseLayout::control`].
    pub controls: usize,
    /// Index of `V_0[0]` (trapezoidal only).
    pub derivatives: Option<usize>,
    /// Index of the duration variable (free duration only).
    pub duration: Option<usize>,
    /// One past the last variable of the phase.
    pub end: usize,
}

impl PhaseLayout {
    pub(crate) fn new(
        scheme: Scheme,
        intervals: usize,
        nx: usize,
        nu: usize,
        offset: usize,
        free_duration: bool,
    ) -> Self {
        let n = intervals;
        let states = offset;
        let controls = states + (n + 1) * nx;
        let npts = match scheme {
            Scheme::Trapezoidal => n + 1,
            _ => n,
        };
        let mut next = controls + npts * nu;
        let derivatives = match scheme {
            Scheme::Trapezoidal => {
                let d = next;
                next += (n + 1) * nx;
                Some(d)
            }
            _ => None,
        };
        let duration = free_duration.then(|| {
            next += 1;
            next - 1
        });
        PhaseLayout {
            scheme,
            intervals,
            nx,
            nu,
            states,
            controls,
            derivatives,
            duration,
            end: next,
        }
    }

    /// Number of nodes `N + 1`.
    pub fn num_nodes(&self) -> usize {
        self.intervals + 1
    }

    /// The evaluation points `c` of the scheme (see the module docs).
    pub fn points(&self) -> std::ops::Range<usize> {
        match self.scheme {
            Scheme::Trapezoidal => 0..self.intervals + 1,
            _ => 1..self.intervals + 1,
        }
    }

    /// Time of evaluation point `c` as a fraction of the duration.
    pub fn point_fraction(&self, c: usize) -> f64 {
        let n = self.intervals as f64;
        match self.scheme {
            Scheme::Midpoint => (c as f64 - 0.5) / n,
            _ => c as f64 / n,
        }
    }

    /// Index of `X_k[i]`.
    pub fn state(&self, k: usize, i: usize) -> usize {
        self.states + k * self.nx + i
    }

    /// Index of control `j` at evaluation point `c`.
    pub fn control(&self, c: usize, j: usize) -> usize {
        let first = self.points().start;
        self.controls + (c - first) * self.nu + j
    }

    /// Index of `V_k[i]` (trapezoidal only).
    pub fn derivative(&self, k: usize, i: usize) -> Option<usize> {
        self.derivatives.map(|d| d + k * self.nx + i)
    }

    /// Quadrature weight of evaluation point `c` in units of `h`.
    pub fn quadrature(&self, c: usize) -> f64 {
        match self.scheme {
            Scheme::Trapezoidal if c == 0 || c == self.intervals => 0.5,
            _ => 1.0,
        }
    }
}
