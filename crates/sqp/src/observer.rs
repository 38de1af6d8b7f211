//! Per-iteration observation and early stopping.

use std::io::Write;
use std::ops::ControlFlow;

/// What the solver reports at the start of every iteration (iteration 0 is the starting point).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IterationInfo {
    /// Iteration number (0 = starting point).
    pub iteration: usize,
    /// Unscaled objective f(x).
    pub objective: f64,
    /// Unscaled max constraint violation.
    pub constraint_violation: f64,
    /// Scaled stationarity residual.
    pub stationarity: f64,
    /// Scaled complementarity residual.
    pub complementarity: f64,
    /// Scaled overall KKT error.
    pub kkt_error: f64,
    /// Step length of the step that led here (0 at iteration 0).
    pub step_length: f64,
    /// Max-norm of that step.
    pub step_norm: f64,
    /// l1 penalty parameter of the merit function (scaled problem).
    pub penalty: f64,
    /// Interior-point iterations of the QP(s) of the step that led here.
    pub qp_iterations: usize,
    /// Hessian regularization `delta` plus the step damping (weight `D <= 1` per variable, see
    /// `SqpSettings::step_damping`) used for that step.
    pub regularization: f64,
    /// That step came from the elastic QP.
    pub elastic: bool,
    /// That step was a second-order correction.
    pub second_order_correction: bool,
    /// Seconds since the solve started.
    pub elapsed: f64,
}

/// Receives [`IterationInfo`] every iteration; return `ControlFlow::Break(())` to stop the solve
/// (status `UserStop`). Closures `FnMut(&IterationInfo) -> ControlFlow<()>` implement it.
pub trait SqpObserver {
    /// Called once per iteration, before the convergence decision is acted on.
    fn observe(&mut self, info: &IterationInfo) -> ControlFlow<()>;
}

impl<F: FnMut(&IterationInfo) -> ControlFlow<()>> SqpObserver for F {
    fn observe(&mut self, info: &IterationInfo) -> ControlFlow<()> {
        self(info)
    }
}

/// Prints the iteration table (one line per iteration, header every 20 lines).
///
/// Columns: iteration, objective, constraint violation (unscaled), stationarity, complementarity,
/// step max-norm, step length, penalty, QP iterations, regularization, flags (`e` elastic QP, `s` second-order
/// correction).
pub struct IterationPrinter<W: Write> {
    out: W,
    lines: usize,
}

impl IterationPrinter<std::io::Stderr> {
    /// A printer writing to standard error.
    pub fn stderr() -> Self {
        Self::new(std::io::stderr())
    }
}

impl<W: Write> IterationPrinter<W> {
    /// A printer writing to `out`.
    pub fn new(out: W) -> Self {
        Self { out, lines: 0 }
    }

    /// The writer back (e.g. a `Vec<u8>` in tests).
    pub fn into_inner(self) -> W {
        self.out
    }
}

impl<W: Write> SqpObserver for IterationPrinter<W> {
    fn observe(&mut self, i: &IterationInfo) -> ControlFlow<()> {
        // Printing is best effort: a closed pipe must not abort the solve.
        if self.lines.is_multiple_of(20) {
            let _ = writeln!(
                self.out,
                "{:>5} {:>14} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>5} {:>8} fl",
                "iter",
                "objective",
                "inf_pr",
                "inf_du",
                "compl",
                "||d||",
                "alpha",
                "penalty",
                "qp_it",
                "reg",
            );
        }
        self.lines += 1;
        let flags = format!(
            "{}{}",
            if i.elastic { "e" } else { "" },
            if i.second_order_correction { "s" } else { "" }
        );
        let _ = writeln!(
            self.out,
            "{:>5} {:>14.7e} {:>9.2e} {:>9.2e} {:>9.2e} {:>9.2e} {:>9.2e} {:>9.2e} {:>5} {:>8.1e} {}",
            i.iteration,
            i.objective,
            i.constraint_violation,
            i.stationarity,
            i.complementarity,
            i.step_norm,
            i.step_length,
            i.penalty,
            i.qp_iterations,
            i.regularization,
            flags
        );
        ControlFlow::Continue(())
    }
}
