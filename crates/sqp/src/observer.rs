//! Per-iteration observation and early stopping.

use std::io::Write;
use std::ops::ControlFlow;

/// What the solver reports at the start of every iteration (iteration 0 is the starting point).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IterationInfo {
    /// Iteration number (0 = starting point; restoration iterations count).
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
    /// Interior-point iterations of the QP(s) of the step that led here (0: active-set solve).
    pub qp_iterations: usize,
    /// Hessian shift `delta` of that step's QP (restoration: its damping `zeta`, relative).
    pub regularization: f64,
    /// Augmentation weight `rho` of that step's QP (`P = H + rho J_E'J_E + delta I`).
    pub augmentation: f64,
    /// That step was a feasibility restoration step.
    pub restoration: bool,
    /// That step's QP was inconsistent: the step is the interior step, the feasibility QP's, or
    /// the relaxed QP's (targets moved to what the feasibility QP attains).
    pub relaxed: bool,
    /// That step's QP was solved on the predicted active set (no Clarabel call).
    pub active_set: bool,
    /// That step's QP Hessian was the block-clipped one (the exact Hessian is not positive
    /// definite on the null space of the constraints there).
    pub clipped: bool,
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
/// step max-norm, step length, QP (Clarabel) iterations, augmentation `rho`, shift `delta`, flags
/// (`r` restoration step, `x` inconsistent QP (interior, feasibility or relaxed step), `c` block-clipped Hessian, `a` active-set QP solve,
/// `s` second-order correction).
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
                "{:>5} {:>14} {:>9} {:>9} {:>9} {:>9} {:>9} {:>5} {:>8} {:>8} fl",
                "iter",
                "objective",
                "inf_pr",
                "inf_du",
                "compl",
                "||d||",
                "alpha",
                "qp_it",
                "rho",
                "delta",
            );
        }
        self.lines += 1;
        let flags = format!(
            "{}{}{}{}{}",
            if i.restoration { "r" } else { "" },
            if i.relaxed { "x" } else { "" },
            if i.clipped { "c" } else { "" },
            if i.active_set { "a" } else { "" },
            if i.second_order_correction { "s" } else { "" }
        );
        let _ = writeln!(
            self.out,
            "{:>5} {:>14.7e} {:>9.2e} {:>9.2e} {:>9.2e} {:>9.2e} {:>9.2e} {:>5} {:>8.1e} {:>8.1e} {}",
            i.iteration,
            i.objective,
            i.constraint_violation,
            i.stationarity,
            i.complementarity,
            i.step_norm,
            i.step_length,
            i.qp_iterations,
            i.augmentation,
            i.regularization,
            flags
        );
        ControlFlow::Continue(())
    }
}
