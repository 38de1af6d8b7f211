//! IPOPT as a yardstick for Hilltop's SQP, on the identical NLP.
//!
//! Users of direct collocation ask first how a solver compares with IPOPT, the field's default
//! (Moco, PredSim, gait2dc and bioptim use it). This crate hands any [`hilltop_sqp::Nlp`] (for
//! Hilltop: a `CollocationNlp`, with its functions, exact derivatives, bounds and start point)
//! to IPOPT through its C interface (`coin/IpStdCInterface.h`), so that only the solver differs.
//!
//! # Dev-only, loaded at run time
//! The crate is a development tool: it is a dev-dependency of the root package (the bench
//! harness `benches/examples.rs` and `tests/ipopt_crosscheck.rs`) and must never become a
//! dependency of a library crate or of the `hilltop` binary. It does not link IPOPT: the shared
//! library `libipopt.so.1` (IPOPT 3.11 as packaged by Debian, with MUMPS) is opened with
//! `dlopen` on first use, so the crate and its tests build on machines without IPOPT. Where the
//! library is missing, [`library`] and [`solve`] return [`IpoptError::NotInstalled`], which names
//! the packages to install ([`INSTALL_HINT`]); tests use [`library_or_skip`].
//! Install `libopenblas0-serial` too: without it MUMPS runs on the reference BLAS and IPOPT is
//! 2-2.5x slower on gait2d, which would flatter Hilltop.
//!
//! # Conventions (checked with IPOPT's `derivative_test = second-order` in the tests)
//! - Problem: `min f(x)  s.t.  g_L <= g(x) <= g_U,  x_L <= x <= x_U` in both; Hilltop's infinite
//!   bounds (`|v| >= 1e20` or infinite) become `+-2e19`, beyond IPOPT's default
//!   `nlp_{lower,upper}_bound_inf = -+1e19`.
//! - Jacobian: Hilltop's CSC pattern (`m x n`) becomes IPOPT's triplets `(row, column)` in CSC
//!   order, so the values Hilltop fills are passed through unchanged.
//! - Hessian: Hilltop stores the **upper** triangle (`row <= col`) in CSC; IPOPT wants the
//!   **lower** triangle as triplets. The symmetric entry `(i, j)`, `i <= j`, is handed to IPOPT
//!   as `(j, i)`; values again unchanged.
//! - Lagrangian: Hilltop's `hessian_values(x, sigma, lambda)` is `sigma Hess f + sum_i lambda_i
//!   Hess c_i`, IPOPT's `eval_h` asks for `obj_factor Hess f + sum_i lambda_i Hess g_i`: the same
//!   sign, so `sigma = obj_factor` and IPOPT's `lambda` are passed as they are, and the
//!   multipliers IPOPT returns ([`IpoptSolution::lambda`]) are those of `L = f + lambda' g`.
//! - An [`hilltop_sqp::EvalError`] returns `false` to IPOPT (it then cuts the step, or stops
//!   with `Invalid_Number_Detected` at the start point). A panic in an NLP callback is caught
//!   (it never crosses the C boundary): IPOPT is told the evaluation failed and stopped at the
//!   next iteration, and the solve returns [`IpoptError::CallbackPanic`].
//!
//! Solves are serialized by a process-wide lock: IPOPT 3.11 and its sequential MUMPS are not
//! documented as safe to run from several threads at once (the test harness runs tests in
//! parallel).

mod ffi;
mod settings;
mod solve;

use std::sync::OnceLock;
use std::time::Duration;

pub use settings::{IpoptSettings, SettingsError};

/// The shared library opened by [`library`] (IPOPT 3.11's soname on Debian).
pub const LIBRARY: &str = "libipopt.so.1";

/// Environment variable: another library for [`library`] to open instead of [`LIBRARY`] (a
/// name or path; it must have the 3.11/3.12 C interface). A name that does not exist shows
/// what happens where IPOPT is missing.
pub const LIBRARY_ENV: &str = "HILLTOP_IPOPT_LIBRARY";

/// How to install IPOPT where it is missing (Debian / Ubuntu).
pub const INSTALL_HINT: &str = "apt-get install coinor-libipopt-dev libopenblas0-serial";

/// The line tests print when they skip because IPOPT is missing.
pub const SKIP_MESSAGE: &str =
    "skipped: IPOPT not installed (apt-get install coinor-libipopt-dev libopenblas0-serial)";

/// Environment variable: when set (to anything but empty or `0`), [`library_or_skip`] fails
/// instead of skipping (`.ci/run` sets it, so the cross-check cannot silently skip in CI).
pub const REQUIRE_ENV: &str = "HILLTOP_REQUIRE_IPOPT";

/// What can go wrong before or around an IPOPT solve (how a solve ended is
/// [`IpoptSolution::status`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum IpoptError {
    /// The IPOPT library could not be loaded.
    #[error(
        "IPOPT not installed: cannot load {library} ({detail}); install it with `apt-get install coinor-libipopt-dev libopenblas0-serial`"
    )]
    NotInstalled {
        /// The library asked for.
        library: String,
        /// The loader's message.
        detail: String,
    },
    /// Invalid settings.
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// The NLP or the start point cannot be passed to IPOPT (dimensions, patterns, NaN).
    #[error("the NLP cannot be handed to IPOPT: {0}")]
    Problem(String),
    /// IPOPT refused an option (unknown name or bad value; IPOPT prints why at print level > 0).
    #[error("IPOPT rejected the option {name} = {value}")]
    OptionRejected {
        /// Option name.
        name: String,
        /// The value, as text.
        value: String,
    },
    /// `OpenIpoptOutputFile` failed.
    #[error("IPOPT cannot open its output file {0}")]
    OutputFile(String),
    /// `CreateIpoptProblem` returned NULL.
    #[error("CreateIpoptProblem failed (IPOPT rejected the problem dimensions or bounds)")]
    Create,
    /// An NLP callback panicked; IPOPT was stopped.
    #[error("the NLP's {callback} callback panicked during the IPOPT solve: {message}")]
    CallbackPanic {
        /// Which callback.
        callback: &'static str,
        /// The panic message.
        message: String,
    },
}

/// How an IPOPT solve ended (`ApplicationReturnStatus` of `IpReturnCodes_inc.h`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum IpoptStatus {
    /// `Solve_Succeeded` (0).
    SolveSucceeded,
    /// `Solved_To_Acceptable_Level` (1).
    SolvedToAcceptableLevel,
    /// `Infeasible_Problem_Detected` (2).
    InfeasibleProblemDetected,
    /// `Search_Direction_Becomes_Too_Small` (3).
    SearchDirectionBecomesTooSmall,
    /// `Diverging_Iterates` (4).
    DivergingIterates,
    /// `User_Requested_Stop` (5).
    UserRequestedStop,
    /// `Feasible_Point_Found` (6).
    FeasiblePointFound,
    /// `Maximum_Iterations_Exceeded` (-1).
    MaximumIterationsExceeded,
    /// `Restoration_Failed` (-2).
    RestorationFailed,
    /// `Error_In_Step_Computation` (-3).
    ErrorInStepComputation,
    /// `Maximum_CpuTime_Exceeded` (-4).
    MaximumCpuTimeExceeded,
    /// `Not_Enough_Degrees_Of_Freedom` (-10).
    NotEnoughDegreesOfFreedom,
    /// `Invalid_Problem_Definition` (-11).
    InvalidProblemDefinition,
    /// `Invalid_Option` (-12).
    InvalidOption,
    /// `Invalid_Number_Detected` (-13).
    InvalidNumberDetected,
    /// `Unrecoverable_Exception` (-100).
    UnrecoverableException,
    /// `NonIpopt_Exception_Thrown` (-101).
    NonIpoptExceptionThrown,
    /// `Insufficient_Memory` (-102).
    InsufficientMemory,
    /// `Internal_Error` (-199).
    InternalError,
    /// A code this crate does not know.
    Unknown(i32),
}

impl IpoptStatus {
    const TABLE: [(i32, IpoptStatus, &'static str); 19] = [
        (0, Self::SolveSucceeded, "Solve_Succeeded"),
        (
            1,
            Self::SolvedToAcceptableLevel,
            "Solved_To_Acceptable_Level",
        ),
        (
            2,
            Self::InfeasibleProblemDetected,
            "Infeasible_Problem_Detected",
        ),
        (
            3,
            Self::SearchDirectionBecomesTooSmall,
            "Search_Direction_Becomes_Too_Small",
        ),
        (4, Self::DivergingIterates, "Diverging_Iterates"),
        (5, Self::UserRequestedStop, "User_Requested_Stop"),
        (6, Self::FeasiblePointFound, "Feasible_Point_Found"),
        (
            -1,
            Self::MaximumIterationsExceeded,
            "Maximum_Iterations_Exceeded",
        ),
        (-2, Self::RestorationFailed, "Restoration_Failed"),
        (
            -3,
            Self::ErrorInStepComputation,
            "Error_In_Step_Computation",
        ),
        (-4, Self::MaximumCpuTimeExceeded, "Maximum_CpuTime_Exceeded"),
        (
            -10,
            Self::NotEnoughDegreesOfFreedom,
            "Not_Enough_Degrees_Of_Freedom",
        ),
        (
            -11,
            Self::InvalidProblemDefinition,
            "Invalid_Problem_Definition",
        ),
        (-12, Self::InvalidOption, "Invalid_Option"),
        (-13, Self::InvalidNumberDetected, "Invalid_Number_Detected"),
        (
            -100,
            Self::UnrecoverableException,
            "Unrecoverable_Exception",
        ),
        (
            -101,
            Self::NonIpoptExceptionThrown,
            "NonIpopt_Exception_Thrown",
        ),
        (-102, Self::InsufficientMemory, "Insufficient_Memory"),
        (-199, Self::InternalError, "Internal_Error"),
    ];

    /// The status of an `ApplicationReturnStatus` code.
    pub fn from_code(code: i32) -> Self {
        Self::TABLE
            .iter()
            .find(|(c, _, _)| *c == code)
            .map_or(Self::Unknown(code), |(_, s, _)| *s)
    }

    /// The `ApplicationReturnStatus` code.
    pub fn code(&self) -> i32 {
        match self {
            Self::Unknown(c) => *c,
            s => Self::TABLE
                .iter()
                .find(|(_, t, _)| t == s)
                .map_or(i32::MIN, |(c, _, _)| *c),
        }
    }

    /// IPOPT's name of the status (`Solve_Succeeded`, ...).
    pub fn name(&self) -> String {
        match self {
            Self::Unknown(c) => format!("Unknown_Status_{c}"),
            s => Self::TABLE
                .iter()
                .find(|(_, t, _)| t == s)
                .map_or_else(String::new, |(_, _, n)| (*n).to_string()),
        }
    }

    /// `Solve_Succeeded` or `Solved_To_Acceptable_Level`.
    pub fn is_success(&self) -> bool {
        matches!(self, Self::SolveSucceeded | Self::SolvedToAcceptableLevel)
    }
}

impl std::fmt::Display for IpoptStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.name())
    }
}

/// Calls and time of one kind of NLP callback.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CallStats {
    /// Value calls (structure queries not counted).
    pub calls: usize,
    /// Calls that returned an [`hilltop_sqp::EvalError`].
    pub failures: usize,
    /// Time spent in the NLP.
    pub time: Duration,
}

/// Evaluation counts and times per callback.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EvalStats {
    /// `eval_f`.
    pub objective: CallStats,
    /// `eval_grad_f`.
    pub gradient: CallStats,
    /// `eval_g`.
    pub constraints: CallStats,
    /// `eval_jac_g`.
    pub jacobian: CallStats,
    /// `eval_h`.
    pub hessian: CallStats,
}

impl EvalStats {
    /// Total time in NLP callbacks.
    pub fn total_time(&self) -> Duration {
        self.objective.time
            + self.gradient.time
            + self.constraints.time
            + self.jacobian.time
            + self.hessian.time
    }
}

/// What IPOPT's intermediate callback reported at one iteration.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IterationInfo {
    /// Iteration number (IPOPT's `iter_count`).
    pub iteration: usize,
    /// In the restoration phase.
    pub restoration: bool,
    /// Objective (of the original problem).
    pub objective: f64,
    /// Primal infeasibility (max norm).
    pub inf_pr: f64,
    /// Dual infeasibility (max norm, scaled).
    pub inf_du: f64,
    /// Barrier parameter.
    pub mu: f64,
    /// Step size of the primal variables.
    pub alpha_pr: f64,
    /// Line-search trials.
    pub ls_trials: usize,
}

/// The outcome of [`Ipopt::solve`].
#[derive(Clone, Debug, PartialEq)]
pub struct IpoptSolution {
    /// How it ended.
    pub status: IpoptStatus,
    /// IPOPT iterations (the last `iter_count` its intermediate callback saw).
    pub iterations: usize,
    /// Iterations spent in the restoration phase.
    pub restoration_iterations: usize,
    /// Final objective.
    pub objective: f64,
    /// Final point.
    pub x: Vec<f64>,
    /// Constraint values at `x`.
    pub constraints: Vec<f64>,
    /// Constraint multipliers, for `L = f + lambda' g` (Hilltop's sign).
    pub lambda: Vec<f64>,
    /// Multipliers of the lower variable bounds (>= 0).
    pub bound_lower: Vec<f64>,
    /// Multipliers of the upper variable bounds (>= 0).
    pub bound_upper: Vec<f64>,
    /// The last iteration's report.
    pub last_iteration: Option<IterationInfo>,
    /// Wall time of `IpoptSolve` (options and problem creation excluded).
    pub wall_time: Duration,
    /// NLP callbacks: counts and time.
    pub eval: EvalStats,
}

impl IpoptSolution {
    /// Wall time outside the NLP callbacks (IPOPT's linear algebra, MUMPS).
    pub fn solver_time(&self) -> Duration {
        self.wall_time.saturating_sub(self.eval.total_time())
    }
}

/// A loaded IPOPT library.
pub struct Ipopt {
    api: ffi::Api,
    library: String,
}

impl std::fmt::Debug for Ipopt {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ipopt")
            .field("library", &self.library)
            .finish_non_exhaustive()
    }
}

impl Ipopt {
    /// Opens an IPOPT shared library with the 3.11 C interface (`int` booleans), by file name
    /// (searched as `dlopen` does) or path. The library stays loaded for the process.
    pub fn load(library: &str) -> Result<Ipopt, IpoptError> {
        Ok(Ipopt {
            api: ffi::Api::load(library)?,
            library: library.to_string(),
        })
    }

    /// The library this was loaded from.
    pub fn library_name(&self) -> &str {
        &self.library
    }
}

static DEFAULT: OnceLock<Result<Ipopt, IpoptError>> = OnceLock::new();

/// The system's IPOPT ([`LIBRARY`], or [`LIBRARY_ENV`] when set), loaded on the first call.
pub fn library() -> Result<&'static Ipopt, IpoptError> {
    DEFAULT
        .get_or_init(|| {
            let name = std::env::var(LIBRARY_ENV)
                .ok()
                .filter(|v| !v.is_empty())
                .unwrap_or_else(|| LIBRARY.to_string());
            Ipopt::load(&name)
        })
        .as_ref()
        .map_err(Clone::clone)
}

/// Whether [`library`] loads.
pub fn is_available() -> bool {
    library().is_ok()
}

/// Solves `nlp` from `x0` with the system's IPOPT ([`library`], then [`Ipopt::solve`]).
pub fn solve<N: hilltop_sqp::Nlp + ?Sized>(
    nlp: &mut N,
    x0: &[f64],
    settings: &IpoptSettings,
) -> Result<IpoptSolution, IpoptError> {
    library()?.solve(nlp, x0, settings)
}

/// For tests: the system's IPOPT, or `None` after printing [`SKIP_MESSAGE`] when it is missing.
///
/// # Panics
/// When IPOPT is missing and [`REQUIRE_ENV`] is set (not empty, not `0`): there the comparison
/// must run, so a missing library is a failure.
pub fn library_or_skip() -> Option<&'static Ipopt> {
    match library() {
        Ok(l) => Some(l),
        Err(e) => {
            let required = std::env::var(REQUIRE_ENV).is_ok_and(|v| !v.is_empty() && v != "0");
            if required {
                panic!("{REQUIRE_ENV} is set, so IPOPT must be installed: {e}");
            }
            println!("{SKIP_MESSAGE}");
            None
        }
    }
}

/// What IPOPT's derivative checker (`derivative_test`) wrote into a log (console or
/// [`IpoptSettings::output_file`]).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct DerivativeCheck {
    /// "Starting derivative checker for first derivatives." was found.
    pub first_order: bool,
    /// "Starting derivative checker for second derivatives." was found.
    pub second_order: bool,
    /// "No errors detected by derivative checker." was found.
    pub clean: bool,
    /// The count of "Derivative checker detected N error(s)." (0 when absent).
    pub errors: usize,
    /// The flagged entries (`* name[i] = exact ~ estimate [error]`: IPOPT marks errors with `*`).
    pub flagged: Vec<String>,
}

impl DerivativeCheck {
    /// Reads the checker's messages out of an IPOPT log.
    pub fn parse(log: &str) -> Self {
        let mut d = DerivativeCheck::default();
        for line in log.lines() {
            let t = line.trim();
            if t.starts_with("Starting derivative checker for first derivatives") {
                d.first_order = true;
            } else if t.starts_with("Starting derivative checker for second derivatives") {
                d.second_order = true;
            } else if t.starts_with("No errors detected by derivative checker") {
                d.clean = true;
            } else if let Some(rest) = t.strip_prefix("Derivative checker detected ") {
                let count = rest.split_whitespace().next().and_then(|w| w.parse().ok());
                d.errors += count.unwrap_or(1);
            } else if t.starts_with("* ") && t.contains('~') {
                d.flagged.push(t.to_string());
            }
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_codes_round_trip() {
        for (c, s, n) in IpoptStatus::TABLE {
            assert_eq!(IpoptStatus::from_code(c), s);
            assert_eq!(s.code(), c);
            assert_eq!(s.name(), n);
        }
        assert_eq!(IpoptStatus::from_code(42), IpoptStatus::Unknown(42));
        assert_eq!(IpoptStatus::Unknown(42).code(), 42);
        assert!(IpoptStatus::SolvedToAcceptableLevel.is_success());
        assert!(!IpoptStatus::MaximumIterationsExceeded.is_success());
    }

    #[test]
    fn derivative_check_log_is_parsed() {
        let clean = "Starting derivative checker for first derivatives.\n\n\
                     Starting derivative checker for second derivatives.\n\n\
                     No errors detected by derivative checker.\n";
        let d = DerivativeCheck::parse(clean);
        assert!(d.first_order && d.second_order && d.clean);
        assert_eq!(d.errors, 0);
        let bad = "Starting derivative checker for first derivatives.\n\
                   * grad_f[          1] = 1.0e+00    ~  2.0e+00  [ 5.0e-01]\n\
                   Derivative checker detected 1 error(s).\n";
        let d = DerivativeCheck::parse(bad);
        assert!(d.first_order && !d.second_order && !d.clean);
        assert_eq!(d.errors, 1);
        assert_eq!(d.flagged.len(), 1);
        assert!(d.flagged[0].contains("grad_f"));
    }

    #[test]
    fn a_missing_library_says_what_to_install() {
        let e = Ipopt::load("libhilltop-no-such-ipopt.so.1").unwrap_err();
        assert!(matches!(e, IpoptError::NotInstalled { .. }), "{e:?}");
        let msg = e.to_string();
        assert!(msg.contains("IPOPT not installed"), "{msg}");
        assert!(msg.contains(INSTALL_HINT), "{msg}");
        assert!(msg.contains("libhilltop-no-such-ipopt.so.1"), "{msg}");
    }

    #[test]
    fn a_library_without_ipopt_symbols_is_not_ipopt() {
        // libc is loaded in every process and has no IPOPT entry points.
        let e = Ipopt::load("libc.so.6").unwrap_err();
        let IpoptError::NotInstalled { detail, .. } = &e else {
            panic!("{e:?}")
        };
        assert!(detail.contains("CreateIpoptProblem"), "{detail}");
    }
}
