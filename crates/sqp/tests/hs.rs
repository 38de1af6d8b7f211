//! Hock-Schittkowski test problems, written from their published definitions:
//!
//! - W. Hock and K. Schittkowski, *Test Examples for Nonlinear Programming Codes*, Lecture Notes
//!   in Economics and Mathematical Systems 187, Springer, 1981.
//! - K. Schittkowski, *More Test Examples for Nonlinear Programming Codes*, Lecture Notes in
//!   Economics and Mathematical Systems 282, Springer, 1987.
//!
//! Each problem uses the published starting point (projected onto the bounds by the solver where
//! the published point violates them, e.g. HS21, HS41, HS65) and is checked against the published
//! optimal objective: pass = status `Converged`, `|f - f*| <= 1e-6 * max(1, |f*|)`, and an
//! independent KKT check (stationarity, feasibility, complementarity and multiplier signs,
//! recomputed here with num-dual derivatives) below the solver tolerance 1e-6, default settings.
//! Variable numbering in the code is zero-based (`x[0]` is the book's x1).
//!
//! Problems solved to a documented *other* local optimum (value derived independently in the
//! test): HS2, HS16, HS20. Problems not solved to that standard, and why (none dropped
//! silently): see `UNSOLVED` at the bottom of this file (HS13, HS25); each has a test pinning
//! down what happens instead.
#![allow(clippy::needless_range_loop)]

mod common;

use common::{DenseNlp, INF, kkt_check};
use hilltop_sqp::{SqpSettings, SqpSolution, SqpSolver, SqpStatus};
use num_dual::DualNum;

struct Problem {
    nlp: DenseNlp,
    nlp_name: &'static str,
    x0: Vec<f64>,
    fstar: f64,
}

macro_rules! hs {
    ($name:ident, n = $n:expr, m = $m:expr, x0 = $x0:tt, xl = $xl:tt, xu = $xu:tt,
     cl = $cl:tt, cu = $cu:tt, fstar = $fs:expr,
     f = |$x:ident| $fb:expr, c = |$xc:ident, $c:ident| $cb:block) => {
        fn $name() -> Problem {
            let funcs = funcs!(f: |$x| $fb, c: |$xc, $c| $cb);
            let xl: Vec<f64> = vec! $xl;
            let xu: Vec<f64> = vec! $xu;
            let cl: Vec<f64> = vec! $cl;
            let cu: Vec<f64> = vec! $cu;
            Problem {
                nlp: DenseNlp::new(stringify!($name), $n, $m, xl, xu, cl, cu, funcs),
                nlp_name: stringify!($name),
                x0: vec! $x0,
                fstar: $fs,
            }
        }
    };
}

fn solve(p: &mut Problem, settings: SqpSettings) -> SqpSolution {
    p.nlp_name = p.nlp.name;
    let nlp = std::mem::replace(
        &mut p.nlp,
        DenseNlp::new(
            "",
            0,
            0,
            vec![],
            vec![],
            vec![],
            vec![],
            funcs!(f: |x| x[0], c: |x, c| {}),
        ),
    );
    let mut solver = SqpSolver::new(nlp, settings).expect("valid problem");
    // HS_TRACE=hs029 cargo test ... prints the iteration table of that problem.
    if std::env::var("HS_TRACE").is_ok_and(|v| v == p.nlp_name) {
        solver.set_observer(hilltop_sqp::IterationPrinter::stderr());
    }
    let sol = solver.solve(&p.x0, None).expect("valid input");
    p.nlp = solver.into_nlp();
    sol
}

/// Solves with default settings and asserts the pass criterion.
fn check(mut p: Problem) {
    // HS_SETTINGS='{"tol": 1e-8}' overrides settings for experiments (serde(default)).
    let settings = match std::env::var("HS_SETTINGS") {
        Ok(js) => serde_json::from_str(&js).expect("HS_SETTINGS is SqpSettings JSON"),
        Err(_) => SqpSettings::default(),
    };
    let sol = solve(&mut p, settings);
    let name = p.nlp.name;
    let tol = 1e-6;
    assert_eq!(
        sol.status,
        SqpStatus::Converged,
        "{name}: status {:?} ({}), f = {}, f* = {}, x = {:?}",
        sol.status,
        sol.diagnostics.message,
        sol.objective,
        p.fstar,
        sol.x
    );
    let err = (sol.objective - p.fstar).abs();
    assert!(
        err <= 1e-6 * p.fstar.abs().max(1.0),
        "{name}: f = {:.10} but published f* = {:.10} (x = {:?})",
        sol.objective,
        p.fstar,
        sol.x
    );
    let (pr, du, co, sg) = kkt_check(&mut p.nlp, &sol);
    assert!(
        pr <= tol && du <= tol && co <= tol && sg <= tol,
        "{name}: KKT check primal {pr:.2e} dual {du:.2e} compl {co:.2e} sign {sg:.2e}"
    );
}

const R2: f64 = std::f64::consts::SQRT_2;
const R3: f64 = 1.732_050_807_568_877_2;

// ------------------------------------------------------------------ bound constrained / unconstrained
hs!(
    hs001,
    n = 2,
    m = 0,
    x0 = [-2.0, 1.0],
    xl = [-INF, -1.5],
    xu = [INF, INF],
    cl = [],
    cu = [],
    fstar = 0.0,
    f = |x| (x[1] - x[0].powi(2)).powi(2) * 100.0 + (-x[0] + 1.0).powi(2),
    c = |x, c| {}
);
hs!(
    hs002,
    n = 2,
    m = 0,
    x0 = [-2.0, 1.0],
    xl = [-INF, 1.5],
    xu = [INF, INF],
    cl = [],
    cu = [],
    fstar = 0.050_426_187_9,
    f = |x| (x[1] - x[0].powi(2)).powi(2) * 100.0 + (-x[0] + 1.0).powi(2),
    c = |x, c| {}
);
hs!(
    hs003,
    n = 2,
    m = 0,
    x0 = [10.0, 1.0],
    xl = [-INF, 0.0],
    xu = [INF, INF],
    cl = [],
    cu = [],
    fstar = 0.0,
    f = |x| x[1] + (x[1] - x[0]).powi(2) * 1e-5,
    c = |x, c| {}
);
hs!(
    hs004,
    n = 2,
    m = 0,
    x0 = [1.125, 0.125],
    xl = [1.0, 0.0],
    xu = [INF, INF],
    cl = [],
    cu = [],
    fstar = 8.0 / 3.0,
    f = |x| (x[0] + 1.0).powi(3) / 3.0 + x[1],
    c = |x, c| {}
);
hs!(
    hs005,
    n = 2,
    m = 0,
    x0 = [0.0, 0.0],
    xl = [-1.5, -3.0],
    xu = [4.0, 3.0],
    cl = [],
    cu = [],
    fstar = -0.5 * R3 - std::f64::consts::PI / 3.0,
    f = |x| (x[0] + x[1]).sin() + (x[0] - x[1]).powi(2) - x[0] * 1.5 + x[1] * 2.5 + 1.0,
    c = |x, c| {}
);
hs!(
    hs025,
    n = 3,
    m = 0,
    x0 = [100.0, 12.5, 3.0],
    xl = [0.1, 0.0, 0.0],
    xu = [100.0, 25.6, 5.0],
    cl = [],
    cu = [],
    fstar = 0.0,
    f = |x| hs025_residuals(x).iter().map(|r| r.powi(2)).sum(),
    c = |x, c| {}
);
fn hs025_residuals<T: DualNum<Primitive = f64> + Copy>(x: &[T]) -> Vec<T> {
    (1..=99)
        .map(|i| {
            let ui = 25.0 + (-50.0 * (0.01 * i as f64).ln()).powf(2.0 / 3.0);
            ((-x[1] + ui).ln() * x[2]).exp() / x[0] * -1.0
        })
        .map(|e| e.exp())
        .zip(1..=99)
        .map(|(e, i)| e - 0.01 * i as f64)
        .collect()
}
hs!(
    hs038,
    n = 4,
    m = 0,
    x0 = [-3.0, -1.0, -3.0, -1.0],
    xl = [-10.0; 4],
    xu = [10.0; 4],
    cl = [],
    cu = [],
    fstar = 0.0,
    f = |x| (x[1] - x[0].powi(2)).powi(2) * 100.0
        + (-x[0] + 1.0).powi(2)
        + (x[3] - x[2].powi(2)).powi(2) * 90.0
        + (-x[2] + 1.0).powi(2)
        + ((x[1] - 1.0).powi(2) + (x[3] - 1.0).powi(2)) * 10.1
        + (x[1] - 1.0) * (x[3] - 1.0) * 19.8,
    c = |x, c| {}
);
hs!(
    hs045,
    n = 5,
    m = 0,
    x0 = [2.0; 5],
    xl = [0.0; 5],
    xu = [1.0, 2.0, 3.0, 4.0, 5.0],
    cl = [],
    cu = [],
    fstar = 1.0,
    f = |x| -(x[0] * x[1] * x[2] * x[3] * x[4]) / 120.0 + 2.0,
    c = |x, c| {}
);
hs!(
    hs110,
    n = 10,
    m = 0,
    x0 = [9.0; 10],
    xl = [2.001; 10],
    xu = [9.999; 10],
    cl = [],
    cu = [],
    fstar = -45.778_469_71,
    f = |x| {
        let mut s = x[0] * 0.0;
        let mut p = x[0] * 0.0 + 1.0;
        for xi in x {
            s += (*xi - 2.0).ln().powi(2) + (-*xi + 10.0).ln().powi(2);
            p *= *xi;
        }
        s - p.powf(0.2)
    },
    c = |x, c| {}
);

// ------------------------------------------------------------------ equality constrained
hs!(
    hs006,
    n = 2,
    m = 1,
    x0 = [-1.2, 1.0],
    xl = [-INF; 2],
    xu = [INF; 2],
    cl = [0.0],
    cu = [0.0],
    fstar = 0.0,
    f = |x| (-x[0] + 1.0).powi(2),
    c = |x, c| {
        c[0] = (x[1] - x[0].powi(2)) * 10.0;
    }
);
hs!(
    hs007,
    n = 2,
    m = 1,
    x0 = [2.0, 2.0],
    xl = [-INF; 2],
    xu = [INF; 2],
    cl = [0.0],
    cu = [0.0],
    fstar = -R3,
    f = |x| (x[0].powi(2) + 1.0).ln() - x[1],
    c = |x, c| {
        c[0] = (x[0].powi(2) + 1.0).powi(2) + x[1].powi(2) - 4.0;
    }
);
hs!(
    hs008,
    n = 2,
    m = 2,
    x0 = [2.0, 1.0],
    xl = [-INF; 2],
    xu = [INF; 2],
    cl = [0.0, 0.0],
    cu = [0.0, 0.0],
    fstar = -1.0,
    f = |x| x[0] * 0.0 - 1.0,
    c = |x, c| {
        c[0] = x[0].powi(2) + x[1].powi(2) - 25.0;
        c[1] = x[0] * x[1] - 9.0;
    }
);
hs!(
    hs009,
    n = 2,
    m = 1,
    x0 = [0.0, 0.0],
    xl = [-INF; 2],
    xu = [INF; 2],
    cl = [0.0],
    cu = [0.0],
    fstar = -0.5,
    f = |x| (x[0] * (std::f64::consts::PI / 12.0)).sin()
        * (x[1] * (std::f64::consts::PI / 16.0)).cos(),
    c = |x, c| {
        c[0] = x[0] * 4.0 - x[1] * 3.0;
    }
);
hs!(
    hs026,
    n = 3,
    m = 1,
    x0 = [-2.6, 2.0, 2.0],
    xl = [-INF; 3],
    xu = [INF; 3],
    cl = [0.0],
    cu = [0.0],
    fstar = 0.0,
    f = |x| (x[0] - x[1]).powi(2) + (x[1] - x[2]).powi(4),
    c = |x, c| {
        c[0] = (x[1].powi(2) + 1.0) * x[0] + x[2].powi(4) - 3.0;
    }
);
hs!(
    hs027,
    n = 3,
    m = 1,
    x0 = [2.0, 2.0, 2.0],
    xl = [-INF; 3],
    xu = [INF; 3],
    cl = [0.0],
    cu = [0.0],
    fstar = 0.04,
    f = |x| (x[0] - 1.0).powi(2) * 0.01 + (x[1] - x[0].powi(2)).powi(2),
    c = |x, c| {
        c[0] = x[0] + x[2].powi(2) + 1.0;
    }
);
hs!(
    hs028,
    n = 3,
    m = 1,
    x0 = [-4.0, 1.0, 1.0],
    xl = [-INF; 3],
    xu = [INF; 3],
    cl = [0.0],
    cu = [0.0],
    fstar = 0.0,
    f = |x| (x[0] + x[1]).powi(2) + (x[1] + x[2]).powi(2),
    c = |x, c| {
        c[0] = x[0] + x[1] * 2.0 + x[2] * 3.0 - 1.0;
    }
);
hs!(
    hs039,
    n = 4,
    m = 2,
    x0 = [2.0; 4],
    xl = [-INF; 4],
    xu = [INF; 4],
    cl = [0.0; 2],
    cu = [0.0; 2],
    fstar = -1.0,
    f = |x| -x[0],
    c = |x, c| {
        c[0] = x[1] - x[0].powi(3) - x[2].powi(2);
        c[1] = x[0].powi(2) - x[1] - x[3].powi(2);
    }
);
hs!(
    hs040,
    n = 4,
    m = 3,
    x0 = [0.8; 4],
    xl = [-INF; 4],
    xu = [INF; 4],
    cl = [0.0; 3],
    cu = [0.0; 3],
    fstar = -0.25,
    f = |x| -(x[0] * x[1] * x[2] * x[3]),
    c = |x, c| {
        c[0] = x[0].powi(3) + x[1].powi(2) - 1.0;
        c[1] = x[0].powi(2) * x[3] - x[2];
        c[2] = x[3].powi(2) - x[1];
    }
);
hs!(
    hs042,
    n = 4,
    m = 2,
    x0 = [1.0; 4],
    xl = [-INF; 4],
    xu = [INF; 4],
    cl = [0.0; 2],
    cu = [0.0; 2],
    fstar = 28.0 - 10.0 * R2,
    f = |x| (x[0] - 1.0).powi(2)
        + (x[1] - 2.0).powi(2)
        + (x[2] - 3.0).powi(2)
        + (x[3] - 4.0).powi(2),
    c = |x, c| {
        c[0] = x[0] - 2.0;
        c[1] = x[2].powi(2) + x[3].powi(2) - 2.0;
    }
);
hs!(
    hs046,
    n = 5,
    m = 2,
    x0 = [0.5 * R2, 1.75, 0.5, 2.0, 2.0],
    xl = [-INF; 5],
    xu = [INF; 5],
    cl = [0.0; 2],
    cu = [0.0; 2],
    fstar = 0.0,
    f = |x| (x[0] - x[1]).powi(2)
        + (x[2] - 1.0).powi(2)
        + (x[3] - 1.0).powi(4)
        + (x[4] - 1.0).powi(6),
    c = |x, c| {
        c[0] = x[0].powi(2) * x[3] + (x[3] - x[4]).sin() - 1.0;
        c[1] = x[1] + x[2].powi(4) * x[3].powi(2) - 2.0;
    }
);
hs!(
    hs047,
    n = 5,
    m = 3,
    x0 = [2.0, R2, -1.0, 2.0 - R2, 0.5],
    xl = [-INF; 5],
    xu = [INF; 5],
    cl = [0.0; 3],
    cu = [0.0; 3],
    fstar = 0.0,
    f = |x| (x[0] - x[1]).powi(2)
        + (x[1] - x[2]).powi(3)
        + (x[2] - x[3]).powi(4)
        + (x[3] - x[4]).powi(4),
    c = |x, c| {
        c[0] = x[0] + x[1].powi(2) + x[2].powi(3) - 3.0;
        c[1] = x[1] - x[2].powi(2) + x[3] - 1.0;
        c[2] = x[0] * x[4] - 1.0;
    }
);
hs!(
    hs048,
    n = 5,
    m = 2,
    x0 = [3.0, 5.0, -3.0, 2.0, -2.0],
    xl = [-INF; 5],
    xu = [INF; 5],
    cl = [0.0; 2],
    cu = [0.0; 2],
    fstar = 0.0,
    f = |x| (x[0] - 1.0).powi(2) + (x[1] - x[2]).powi(2) + (x[3] - x[4]).powi(2),
    c = |x, c| {
        c[0] = x[0] + x[1] + x[2] + x[3] + x[4] - 5.0;
        c[1] = x[2] - (x[3] + x[4]) * 2.0 + 3.0;
    }
);
hs!(
    hs049,
    n = 5,
    m = 2,
    x0 = [10.0, 7.0, 2.0, -3.0, 0.8],
    xl = [-INF; 5],
    xu = [INF; 5],
    cl = [0.0; 2],
    cu = [0.0; 2],
    fstar = 0.0,
    f = |x| (x[0] - x[1]).powi(2)
        + (x[2] - 1.0).powi(2)
        + (x[3] - 1.0).powi(4)
        + (x[4] - 1.0).powi(6),
    c = |x, c| {
        c[0] = x[0] + x[1] + x[2] + x[3] * 4.0 - 7.0;
        c[1] = x[2] + x[4] * 5.0 - 6.0;
    }
);
hs!(
    hs050,
    n = 5,
    m = 3,
    x0 = [35.0, -31.0, 11.0, 5.0, -5.0],
    xl = [-INF; 5],
    xu = [INF; 5],
    cl = [0.0; 3],
    cu = [0.0; 3],
    fstar = 0.0,
    f = |x| (x[0] - x[1]).powi(2)
        + (x[1] - x[2]).powi(2)
        + (x[2] - x[3]).powi(4)
        + (x[3] - x[4]).powi(2),
    c = |x, c| {
        c[0] = x[0] + x[1] * 2.0 + x[2] * 3.0 - 6.0;
        c[1] = x[1] + x[2] * 2.0 + x[3] * 3.0 - 6.0;
        c[2] = x[2] + x[3] * 2.0 + x[4] * 3.0 - 6.0;
    }
);
hs!(
    hs051,
    n = 5,
    m = 3,
    x0 = [2.5, 0.5, 2.0, -1.0, 0.5],
    xl = [-INF; 5],
    xu = [INF; 5],
    cl = [0.0; 3],
    cu = [0.0; 3],
    fstar = 0.0,
    f = |x| (x[0] - x[1]).powi(2)
        + (x[1] + x[2] - 2.0).powi(2)
        + (x[3] - 1.0).powi(2)
        + (x[4] - 1.0).powi(2),
    c = |x, c| {
        c[0] = x[0] + x[1] * 3.0 - 4.0;
        c[1] = x[2] + x[3] - x[4] * 2.0;
        c[2] = x[1] - x[4];
    }
);
hs!(
    hs052,
    n = 5,
    m = 3,
    x0 = [2.0; 5],
    xl = [-INF; 5],
    xu = [INF; 5],
    cl = [0.0; 3],
    cu = [0.0; 3],
    fstar = 1859.0 / 349.0,
    f = |x| (x[0] * 4.0 - x[1]).powi(2)
        + (x[1] + x[2] - 2.0).powi(2)
        + (x[3] - 1.0).powi(2)
        + (x[4] - 1.0).powi(2),
    c = |x, c| {
        c[0] = x[0] + x[1] * 3.0;
        c[1] = x[2] + x[3] - x[4] * 2.0;
        c[2] = x[1] - x[4];
    }
);
hs!(
    hs053,
    n = 5,
    m = 3,
    x0 = [2.0; 5],
    xl = [-10.0; 5],
    xu = [10.0; 5],
    cl = [0.0; 3],
    cu = [0.0; 3],
    fstar = 176.0 / 43.0,
    f = |x| (x[0] - x[1]).powi(2)
        + (x[1] + x[2] - 2.0).powi(2)
        + (x[3] - 1.0).powi(2)
        + (x[4] - 1.0).powi(2),
    c = |x, c| {
        c[0] = x[0] + x[1] * 3.0;
        c[1] = x[2] + x[3] - x[4] * 2.0;
        c[2] = x[1] - x[4];
    }
);
hs!(
    hs056,
    n = 7,
    m = 4,
    x0 = [
        1.0,
        1.0,
        1.0,
        0.509_739_212_1,
        0.509_739_212_1,
        0.509_739_212_1,
        0.985_111_754_6
    ],
    xl = [-INF; 7],
    xu = [INF; 7],
    cl = [0.0; 4],
    cu = [0.0; 4],
    fstar = -3.456,
    f = |x| -(x[0] * x[1] * x[2]),
    c = |x, c| {
        c[0] = x[0] - x[3].sin().powi(2) * 4.2;
        c[1] = x[1] - x[4].sin().powi(2) * 4.2;
        c[2] = x[2] - x[5].sin().powi(2) * 4.2;
        c[3] = x[0] + x[1] * 2.0 + x[2] * 2.0 - x[6].sin().powi(2) * 7.2;
    }
);
hs!(
    hs060,
    n = 3,
    m = 1,
    x0 = [2.0; 3],
    xl = [-10.0; 3],
    xu = [10.0; 3],
    cl = [0.0],
    cu = [0.0],
    fstar = 0.032_568_200_25,
    f = |x| (x[0] - 1.0).powi(2) + (x[0] - x[1]).powi(2) + (x[1] - x[2]).powi(4),
    c = |x, c| {
        c[0] = x[0] * (x[1].powi(2) + 1.0) + x[2].powi(4) - 4.0 - 3.0 * R2;
    }
);
hs!(
    hs061,
    n = 3,
    m = 2,
    x0 = [0.0; 3],
    xl = [-INF; 3],
    xu = [INF; 3],
    cl = [0.0; 2],
    cu = [0.0; 2],
    fstar = -143.646_142_2,
    f = |x| x[0].powi(2) * 4.0 + x[1].powi(2) * 2.0 + x[2].powi(2) * 2.0 - x[0] * 33.0
        + x[1] * 16.0
        - x[2] * 24.0,
    c = |x, c| {
        c[0] = x[0] * 3.0 - x[1].powi(2) * 2.0 - 7.0;
        c[1] = x[0] * 4.0 - x[2].powi(2) - 11.0;
    }
);
hs!(
    hs062,
    n = 3,
    m = 1,
    x0 = [0.7, 0.2, 0.1],
    xl = [0.0; 3],
    xu = [1.0; 3],
    cl = [0.0],
    cu = [0.0],
    fstar = -26_272.514_48,
    f = |x| {
        let a = ((x[0] + x[1] + x[2] + 0.03) / (x[0] * 0.09 + x[1] + x[2] + 0.03)).ln() * 255.0;
        let b = ((x[1] + x[2] + 0.03) / (x[1] * 0.07 + x[2] + 0.03)).ln() * 280.0;
        let d = ((x[2] + 0.03) / (x[2] * 0.13 + 0.03)).ln() * 290.0;
        (a + b + d) * -32.174
    },
    c = |x, c| {
        c[0] = x[0] + x[1] + x[2] - 1.0;
    }
);
hs!(
    hs063,
    n = 3,
    m = 2,
    x0 = [2.0; 3],
    xl = [0.0; 3],
    xu = [INF; 3],
    cl = [0.0; 2],
    cu = [0.0; 2],
    fstar = 961.715_172_1,
    f = |x| -(x[0].powi(2)) - x[1].powi(2) * 2.0 - x[2].powi(2) - x[0] * x[1] - x[0] * x[2]
        + 1000.0,
    c = |x, c| {
        c[0] = x[0] * 8.0 + x[1] * 14.0 + x[2] * 7.0 - 56.0;
        c[1] = x[0].powi(2) + x[1].powi(2) + x[2].powi(2) - 25.0;
    }
);
hs!(
    hs077,
    n = 5,
    m = 2,
    x0 = [2.0; 5],
    xl = [-INF; 5],
    xu = [INF; 5],
    cl = [0.0; 2],
    cu = [0.0; 2],
    fstar = 0.241_505_128_5,
    f = |x| (x[0] - 1.0).powi(2)
        + (x[0] - x[1]).powi(2)
        + (x[2] - 1.0).powi(2)
        + (x[3] - 1.0).powi(4)
        + (x[4] - 1.0).powi(6),
    c = |x, c| {
        c[0] = x[0].powi(2) * x[3] + (x[3] - x[4]).sin() - 2.0 * R2;
        c[1] = x[1] + x[2].powi(4) * x[3].powi(2) - 8.0 - R2;
    }
);
hs!(
    hs078,
    n = 5,
    m = 3,
    x0 = [-2.0, 1.5, 2.0, -1.0, -1.0],
    xl = [-INF; 5],
    xu = [INF; 5],
    cl = [0.0; 3],
    cu = [0.0; 3],
    fstar = -2.919_700_41,
    f = |x| x[0] * x[1] * x[2] * x[3] * x[4],
    c = |x, c| {
        c[0] = x[0].powi(2) + x[1].powi(2) + x[2].powi(2) + x[3].powi(2) + x[4].powi(2) - 10.0;
        c[1] = x[1] * x[2] - x[3] * x[4] * 5.0;
        c[2] = x[0].powi(3) + x[1].powi(3) + 1.0;
    }
);
hs!(
    hs079,
    n = 5,
    m = 3,
    x0 = [2.0; 5],
    xl = [-INF; 5],
    xu = [INF; 5],
    cl = [0.0; 3],
    cu = [0.0; 3],
    fstar = 0.078_776_820_9,
    f = |x| (x[0] - 1.0).powi(2)
        + (x[0] - x[1]).powi(2)
        + (x[1] - x[2]).powi(2)
        + (x[2] - x[3]).powi(4)
        + (x[3] - x[4]).powi(4),
    c = |x, c| {
        c[0] = x[0] + x[1].powi(2) + x[2].powi(3) - 2.0 - 3.0 * R2;
        c[1] = x[1] - x[2].powi(2) + x[3] + 2.0 - 2.0 * R2;
        c[2] = x[0] * x[4] - 2.0;
    }
);
hs!(
    hs080,
    n = 5,
    m = 3,
    x0 = [-2.0, 2.0, 2.0, -1.0, -1.0],
    xl = [-2.3, -2.3, -3.2, -3.2, -3.2],
    xu = [2.3, 2.3, 3.2, 3.2, 3.2],
    cl = [0.0; 3],
    cu = [0.0; 3],
    fstar = 0.053_949_847_8,
    f = |x| (x[0] * x[1] * x[2] * x[3] * x[4]).exp(),
    c = |x, c| {
        c[0] = x[0].powi(2) + x[1].powi(2) + x[2].powi(2) + x[3].powi(2) + x[4].powi(2) - 10.0;
        c[1] = x[1] * x[2] - x[3] * x[4] * 5.0;
        c[2] = x[0].powi(3) + x[1].powi(3) + 1.0;
    }
);
hs!(
    hs081,
    n = 5,
    m = 3,
    x0 = [-2.0, 2.0, 2.0, -1.0, -1.0],
    xl = [-2.3, -2.3, -3.2, -3.2, -3.2],
    xu = [2.3, 2.3, 3.2, 3.2, 3.2],
    cl = [0.0; 3],
    cu = [0.0; 3],
    fstar = 0.053_949_847_8,
    f = |x| (x[0] * x[1] * x[2] * x[3] * x[4]).exp()
        - (x[0].powi(3) + x[1].powi(3) + 1.0).powi(2) * 0.5,
    c = |x, c| {
        c[0] = x[0].powi(2) + x[1].powi(2) + x[2].powi(2) + x[3].powi(2) + x[4].powi(2) - 10.0;
        c[1] = x[1] * x[2] - x[3] * x[4] * 5.0;
        c[2] = x[0].powi(3) + x[1].powi(3) + 1.0;
    }
);
const HS111_C: [f64; 10] = [
    -6.089, -17.164, -34.054, -5.914, -24.721, -14.986, -24.1, -10.708, -26.662, -22.179,
];
hs!(
    hs111,
    n = 10,
    m = 3,
    x0 = [-2.3; 10],
    xl = [-100.0; 10],
    xu = [100.0; 10],
    cl = [0.0; 3],
    cu = [0.0; 3],
    fstar = -47.761_090_26,
    f = |x| {
        let lse = x.iter().map(|v| v.exp()).sum::<T>().ln();
        let mut s = x[0] * 0.0;
        for (j, xj) in x.iter().enumerate() {
            s += xj.exp() * (*xj - lse + HS111_C[j]);
        }
        s
    },
    c = |x, c| {
        let e: Vec<T> = x.iter().map(|v| v.exp()).collect();
        c[0] = e[0] + e[1] * 2.0 + e[2] * 2.0 + e[5] + e[9] - 2.0;
        c[1] = e[3] + e[4] * 2.0 + e[5] + e[6] - 1.0;
        c[2] = e[2] + e[6] + e[7] + e[8] * 2.0 + e[9] - 1.0;
    }
);
hs!(
    hs112,
    n = 10,
    m = 3,
    x0 = [0.1; 10],
    xl = [1e-6; 10],
    xu = [INF; 10],
    cl = [0.0; 3],
    cu = [0.0; 3],
    fstar = -47.761_090_26,
    f = |x| {
        let sum: T = x.iter().copied().sum();
        let mut s = x[0] * 0.0;
        for (j, xj) in x.iter().enumerate() {
            s += *xj * ((*xj / sum).ln() + HS111_C[j]);
        }
        s
    },
    c = |x, c| {
        c[0] = x[0] + x[1] * 2.0 + x[2] * 2.0 + x[5] + x[9] - 2.0;
        c[1] = x[3] + x[4] * 2.0 + x[5] + x[6] - 1.0;
        c[2] = x[2] + x[6] + x[7] + x[8] * 2.0 + x[9] - 1.0;
    }
);

// ------------------------------------------------------------------ inequality constrained
hs!(
    hs010,
    n = 2,
    m = 1,
    x0 = [-10.0, 10.0],
    xl = [-INF; 2],
    xu = [INF; 2],
    cl = [0.0],
    cu = [INF],
    fstar = -1.0,
    f = |x| x[0] - x[1],
    c = |x, c| {
        c[0] = x[0].powi(2) * -3.0 + x[0] * x[1] * 2.0 - x[1].powi(2) + 1.0;
    }
);
hs!(
    hs011,
    n = 2,
    m = 1,
    x0 = [4.9, 0.1],
    xl = [-INF; 2],
    xu = [INF; 2],
    cl = [0.0],
    cu = [INF],
    fstar = -8.498_464_223,
    f = |x| (x[0] - 5.0).powi(2) + x[1].powi(2) - 25.0,
    c = |x, c| {
        c[0] = -x[0].powi(2) + x[1];
    }
);
hs!(
    hs012,
    n = 2,
    m = 1,
    x0 = [0.0, 0.0],
    xl = [-INF; 2],
    xu = [INF; 2],
    cl = [0.0],
    cu = [INF],
    fstar = -30.0,
    f = |x| x[0].powi(2) * 0.5 + x[1].powi(2) - x[0] * x[1] - x[0] * 7.0 - x[1] * 7.0,
    c = |x, c| {
        c[0] = -x[0].powi(2) * 4.0 - x[1].powi(2) + 25.0;
    }
);
hs!(
    hs013,
    n = 2,
    m = 1,
    x0 = [-2.0, -2.0],
    xl = [0.0; 2],
    xu = [INF; 2],
    cl = [0.0],
    cu = [INF],
    fstar = 1.0,
    f = |x| (x[0] - 2.0).powi(2) + x[1].powi(2),
    c = |x, c| {
        c[0] = (-x[0] + 1.0).powi(3) - x[1];
    }
);
hs!(
    hs014,
    n = 2,
    m = 2,
    x0 = [2.0, 2.0],
    xl = [-INF; 2],
    xu = [INF; 2],
    cl = [0.0, 0.0],
    cu = [0.0, INF],
    fstar = 9.0 - 2.875 * 7.0_f64.sqrt(),
    f = |x| (x[0] - 2.0).powi(2) + (x[1] - 1.0).powi(2),
    c = |x, c| {
        c[0] = x[0] - x[1] * 2.0 + 1.0;
        c[1] = -x[0].powi(2) / 4.0 - x[1].powi(2) + 1.0;
    }
);
hs!(
    hs015,
    n = 2,
    m = 2,
    x0 = [-2.0, 1.0],
    xl = [-INF; 2],
    xu = [0.5, INF],
    cl = [0.0; 2],
    cu = [INF; 2],
    fstar = 306.5,
    f = |x| (x[1] - x[0].powi(2)).powi(2) * 100.0 + (-x[0] + 1.0).powi(2),
    c = |x, c| {
        c[0] = x[0] * x[1] - 1.0;
        c[1] = x[0] + x[1].powi(2);
    }
);
hs!(
    hs016,
    n = 2,
    m = 2,
    x0 = [-2.0, 1.0],
    xl = [-0.5, -INF],
    xu = [0.5, 1.0],
    cl = [0.0; 2],
    cu = [INF; 2],
    fstar = 0.25,
    f = |x| (x[1] - x[0].powi(2)).powi(2) * 100.0 + (-x[0] + 1.0).powi(2),
    c = |x, c| {
        c[0] = x[0] + x[1].powi(2);
        c[1] = x[0].powi(2) + x[1];
    }
);
hs!(
    hs017,
    n = 2,
    m = 2,
    x0 = [-2.0, 1.0],
    xl = [-0.5, -INF],
    xu = [0.5, 1.0],
    cl = [0.0; 2],
    cu = [INF; 2],
    fstar = 1.0,
    f = |x| (x[1] - x[0].powi(2)).powi(2) * 100.0 + (-x[0] + 1.0).powi(2),
    c = |x, c| {
        c[0] = x[1].powi(2) - x[0];
        c[1] = x[0].powi(2) - x[1];
    }
);
hs!(
    hs018,
    n = 2,
    m = 2,
    x0 = [2.0, 2.0],
    xl = [2.0, 0.0],
    xu = [50.0, 50.0],
    cl = [0.0; 2],
    cu = [INF; 2],
    fstar = 5.0,
    f = |x| x[0].powi(2) * 0.01 + x[1].powi(2),
    c = |x, c| {
        c[0] = x[0] * x[1] - 25.0;
        c[1] = x[0].powi(2) + x[1].powi(2) - 25.0;
    }
);
hs!(
    hs019,
    n = 2,
    m = 2,
    x0 = [20.1, 5.84],
    xl = [13.0, 0.0],
    xu = [100.0, 100.0],
    cl = [0.0; 2],
    cu = [INF; 2],
    fstar = -6_961.813_81,
    f = |x| (x[0] - 10.0).powi(3) + (x[1] - 20.0).powi(3),
    c = |x, c| {
        c[0] = (x[0] - 5.0).powi(2) + (x[1] - 5.0).powi(2) - 100.0;
        c[1] = -(x[1] - 5.0).powi(2) - (x[0] - 6.0).powi(2) + 82.81;
    }
);
hs!(
    hs020,
    n = 2,
    m = 3,
    x0 = [-2.0, 1.0],
    xl = [-0.5, -INF],
    xu = [0.5, INF],
    cl = [0.0; 3],
    cu = [INF; 3],
    fstar = 81.5 - 25.0 * R3,
    f = |x| (x[1] - x[0].powi(2)).powi(2) * 100.0 + (-x[0] + 1.0).powi(2),
    c = |x, c| {
        c[0] = x[0] + x[1].powi(2);
        c[1] = x[0].powi(2) + x[1];
        c[2] = x[0].powi(2) + x[1].powi(2) - 1.0;
    }
);
hs!(
    hs021,
    n = 2,
    m = 1,
    x0 = [-1.0, -1.0],
    xl = [2.0, -50.0],
    xu = [50.0, 50.0],
    cl = [0.0],
    cu = [INF],
    fstar = -99.96,
    f = |x| x[0].powi(2) * 0.01 + x[1].powi(2) - 100.0,
    c = |x, c| {
        c[0] = x[0] * 10.0 - x[1] - 10.0;
    }
);
hs!(
    hs022,
    n = 2,
    m = 2,
    x0 = [2.0, 2.0],
    xl = [-INF; 2],
    xu = [INF; 2],
    cl = [0.0; 2],
    cu = [INF; 2],
    fstar = 1.0,
    f = |x| (x[0] - 2.0).powi(2) + (x[1] - 1.0).powi(2),
    c = |x, c| {
        c[0] = -x[0] - x[1] + 2.0;
        c[1] = -x[0].powi(2) + x[1];
    }
);
hs!(
    hs023,
    n = 2,
    m = 5,
    x0 = [3.0, 1.0],
    xl = [-50.0; 2],
    xu = [50.0; 2],
    cl = [0.0; 5],
    cu = [INF; 5],
    fstar = 2.0,
    f = |x| x[0].powi(2) + x[1].powi(2),
    c = |x, c| {
        c[0] = x[0] + x[1] - 1.0;
        c[1] = x[0].powi(2) + x[1].powi(2) - 1.0;
        c[2] = x[0].powi(2) * 9.0 + x[1].powi(2) - 9.0;
        c[3] = x[0].powi(2) - x[1];
        c[4] = x[1].powi(2) - x[0];
    }
);
hs!(
    hs024,
    n = 2,
    m = 3,
    x0 = [1.0, 0.5],
    xl = [0.0; 2],
    xu = [INF; 2],
    cl = [0.0; 3],
    cu = [INF; 3],
    fstar = -1.0,
    f = |x| ((x[0] - 3.0).powi(2) - 9.0) * x[1].powi(3) / (27.0 * R3),
    c = |x, c| {
        c[0] = x[0] / R3 - x[1];
        c[1] = x[0] + x[1] * R3;
        c[2] = -x[0] - x[1] * R3 + 6.0;
    }
);
hs!(
    hs029,
    n = 3,
    m = 1,
    x0 = [1.0; 3],
    xl = [-INF; 3],
    xu = [INF; 3],
    cl = [0.0],
    cu = [INF],
    fstar = -16.0 * R2,
    f = |x| -(x[0] * x[1] * x[2]),
    c = |x, c| {
        c[0] = -x[0].powi(2) - x[1].powi(2) * 2.0 - x[2].powi(2) * 4.0 + 48.0;
    }
);
hs!(
    hs030,
    n = 3,
    m = 1,
    x0 = [1.0; 3],
    xl = [1.0, -10.0, -10.0],
    xu = [10.0; 3],
    cl = [0.0],
    cu = [INF],
    fstar = 1.0,
    f = |x| x[0].powi(2) + x[1].powi(2) + x[2].powi(2),
    c = |x, c| {
        c[0] = x[0].powi(2) + x[1].powi(2) - 1.0;
    }
);
hs!(
    hs031,
    n = 3,
    m = 1,
    x0 = [1.0; 3],
    xl = [-10.0, 1.0, -10.0],
    xu = [10.0, 10.0, 1.0],
    cl = [0.0],
    cu = [INF],
    fstar = 6.0,
    f = |x| x[0].powi(2) * 9.0 + x[1].powi(2) + x[2].powi(2) * 9.0,
    c = |x, c| {
        c[0] = x[0] * x[1] - 1.0;
    }
);
hs!(
    hs032,
    n = 3,
    m = 2,
    x0 = [0.1, 0.7, 0.2],
    xl = [0.0; 3],
    xu = [INF; 3],
    cl = [0.0, 0.0],
    cu = [INF, 0.0],
    fstar = 1.0,
    f = |x| (x[0] + x[1] * 3.0 + x[2]).powi(2) + (x[0] - x[1]).powi(2) * 4.0,
    c = |x, c| {
        c[0] = x[1] * 6.0 + x[2] * 4.0 - x[0].powi(3) - 3.0;
        c[1] = -x[0] - x[1] - x[2] + 1.0;
    }
);
hs!(
    hs033,
    n = 3,
    m = 2,
    x0 = [0.0, 0.0, 3.0],
    xl = [0.0; 3],
    xu = [INF, INF, 5.0],
    cl = [0.0; 2],
    cu = [INF; 2],
    fstar = R2 - 6.0,
    f = |x| (x[0] - 1.0) * (x[0] - 2.0) * (x[0] - 3.0) + x[2],
    c = |x, c| {
        c[0] = x[2].powi(2) - x[0].powi(2) - x[1].powi(2);
        c[1] = x[0].powi(2) + x[1].powi(2) + x[2].powi(2) - 4.0;
    }
);
hs!(
    hs034,
    n = 3,
    m = 2,
    x0 = [0.0, 1.05, 2.9],
    xl = [0.0; 3],
    xu = [100.0, 100.0, 10.0],
    cl = [0.0; 2],
    cu = [INF; 2],
    fstar = -0.834_032_445,
    f = |x| -x[0],
    c = |x, c| {
        c[0] = x[1] - x[0].exp();
        c[1] = x[2] - x[1].exp();
    }
);
hs!(
    hs035,
    n = 3,
    m = 1,
    x0 = [0.5; 3],
    xl = [0.0; 3],
    xu = [INF; 3],
    cl = [0.0],
    cu = [INF],
    fstar = 1.0 / 9.0,
    f = |x| -x[0] * 8.0 - x[1] * 6.0 - x[2] * 4.0
        + 9.0
        + x[0].powi(2) * 2.0
        + x[1].powi(2) * 2.0
        + x[2].powi(2)
        + x[0] * x[1] * 2.0
        + x[0] * x[2] * 2.0,
    c = |x, c| {
        c[0] = -x[0] - x[1] - x[2] * 2.0 + 3.0;
    }
);
hs!(
    hs036,
    n = 3,
    m = 1,
    x0 = [10.0; 3],
    xl = [0.0; 3],
    xu = [20.0, 11.0, 42.0],
    cl = [0.0],
    cu = [INF],
    fstar = -3300.0,
    f = |x| -(x[0] * x[1] * x[2]),
    c = |x, c| {
        c[0] = -x[0] - x[1] * 2.0 - x[2] * 2.0 + 72.0;
    }
);
hs!(
    hs037,
    n = 3,
    m = 2,
    x0 = [10.0; 3],
    xl = [0.0; 3],
    xu = [42.0; 3],
    cl = [0.0; 2],
    cu = [INF; 2],
    fstar = -3456.0,
    f = |x| -(x[0] * x[1] * x[2]),
    c = |x, c| {
        c[0] = -x[0] - x[1] * 2.0 - x[2] * 2.0 + 72.0;
        c[1] = x[0] + x[1] * 2.0 + x[2] * 2.0;
    }
);
hs!(
    hs041,
    n = 4,
    m = 1,
    x0 = [2.0; 4],
    xl = [0.0; 4],
    xu = [1.0, 1.0, 1.0, 2.0],
    cl = [0.0],
    cu = [0.0],
    fstar = 52.0 / 27.0,
    f = |x| -(x[0] * x[1] * x[2]) + 2.0,
    c = |x, c| {
        c[0] = x[0] + x[1] * 2.0 + x[2] * 2.0 - x[3];
    }
);
hs!(
    hs043,
    n = 4,
    m = 3,
    x0 = [0.0; 4],
    xl = [-INF; 4],
    xu = [INF; 4],
    cl = [0.0; 3],
    cu = [INF; 3],
    fstar = -44.0,
    f = |x| x[0].powi(2) + x[1].powi(2) + x[2].powi(2) * 2.0 + x[3].powi(2)
        - x[0] * 5.0
        - x[1] * 5.0
        - x[2] * 21.0
        + x[3] * 7.0,
    c = |x, c| {
        c[0] = -x[0].powi(2) - x[1].powi(2) - x[2].powi(2) - x[3].powi(2) - x[0] + x[1] - x[2]
            + x[3]
            + 8.0;
        c[1] = -x[0].powi(2) - x[1].powi(2) * 2.0 - x[2].powi(2) - x[3].powi(2) * 2.0
            + x[0]
            + x[3]
            + 10.0;
        c[2] = -x[0].powi(2) * 2.0 - x[1].powi(2) - x[2].powi(2) - x[0] * 2.0 + x[1] + x[3] + 5.0;
    }
);
hs!(
    hs044,
    n = 4,
    m = 6,
    x0 = [0.0; 4],
    xl = [0.0; 4],
    xu = [INF; 4],
    cl = [0.0; 6],
    cu = [INF; 6],
    fstar = -15.0,
    f = |x| x[0] - x[1] - x[2] - x[0] * x[2] + x[0] * x[3] + x[1] * x[2] - x[1] * x[3],
    c = |x, c| {
        c[0] = -x[0] - x[1] * 2.0 + 8.0;
        c[1] = -x[0] * 4.0 - x[1] + 12.0;
        c[2] = -x[0] * 3.0 - x[1] * 4.0 + 12.0;
        c[3] = -x[2] * 2.0 - x[3] + 8.0;
        c[4] = -x[2] - x[3] * 2.0 + 8.0;
        c[5] = -x[2] - x[3] + 5.0;
    }
);
hs!(
    hs064,
    n = 3,
    m = 1,
    x0 = [1.0; 3],
    xl = [1e-5; 3],
    xu = [INF; 3],
    cl = [0.0],
    cu = [INF],
    fstar = 6_299.842_428,
    f = |x| x[0] * 5.0
        + x[0].recip() * 50_000.0
        + x[1] * 20.0
        + x[1].recip() * 72_000.0
        + x[2] * 10.0
        + x[2].recip() * 144_000.0,
    c = |x, c| {
        c[0] = -x[0].recip() * 4.0 - x[1].recip() * 32.0 - x[2].recip() * 120.0 + 1.0;
    }
);
hs!(
    hs065,
    n = 3,
    m = 1,
    x0 = [-5.0, 5.0, 0.0],
    xl = [-4.5, -4.5, -5.0],
    xu = [4.5, 4.5, 5.0],
    cl = [0.0],
    cu = [INF],
    fstar = 0.953_528_856_7,
    f = |x| (x[0] - x[1]).powi(2) + (x[0] + x[1] - 10.0).powi(2) / 9.0 + (x[2] - 5.0).powi(2),
    c = |x, c| {
        c[0] = -x[0].powi(2) - x[1].powi(2) - x[2].powi(2) + 48.0;
    }
);
hs!(
    hs066,
    n = 3,
    m = 2,
    x0 = [0.0, 1.05, 2.9],
    xl = [0.0; 3],
    xu = [100.0, 100.0, 10.0],
    cl = [0.0; 2],
    cu = [INF; 2],
    fstar = 0.518_163_274_1,
    f = |x| x[2] * 0.2 - x[0] * 0.8,
    c = |x, c| {
        c[0] = x[1] - x[0].exp();
        c[1] = x[2] - x[1].exp();
    }
);
hs!(
    hs071,
    n = 4,
    m = 2,
    x0 = [1.0, 5.0, 5.0, 1.0],
    xl = [1.0; 4],
    xu = [5.0; 4],
    cl = [25.0, 40.0],
    cu = [INF, 40.0],
    fstar = 17.014_017_3,
    f = |x| x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2],
    c = |x, c| {
        c[0] = x[0] * x[1] * x[2] * x[3];
        c[1] = x[0].powi(2) + x[1].powi(2) + x[2].powi(2) + x[3].powi(2);
    }
);
hs!(
    hs072,
    n = 4,
    m = 2,
    x0 = [1.0; 4],
    xl = [0.001; 4],
    xu = [4e5, 3e5, 2e5, 1e5],
    cl = [0.0; 2],
    cu = [INF; 2],
    fstar = 727.679_37,
    f = |x| x[0] + x[1] + x[2] + x[3] + 1.0,
    c = |x, c| {
        c[0] =
            -x[0].recip() * 4.0 - x[1].recip() * 2.25 - x[2].recip() - x[3].recip() * 0.25 + 0.0401;
        c[1] =
            -x[0].recip() * 0.16 - x[1].recip() * 0.36 - x[2].recip() * 0.64 - x[3].recip() * 0.64
                + 0.010085;
    }
);
hs!(
    hs073,
    n = 4,
    m = 3,
    x0 = [1.0; 4],
    xl = [0.0; 4],
    xu = [INF; 4],
    cl = [0.0, 0.0, 0.0],
    cu = [INF, INF, 0.0],
    fstar = 29.894_378,
    f = |x| x[0] * 24.55 + x[1] * 26.75 + x[2] * 39.0 + x[3] * 40.5,
    c = |x, c| {
        c[0] = x[0] * 2.3 + x[1] * 5.6 + x[2] * 11.1 + x[3] * 1.3 - 5.0;
        c[1] = x[0] * 12.0 + x[1] * 11.9 + x[2] * 41.8 + x[3] * 52.1
            - 21.0
            - (x[0].powi(2) * 0.28
                + x[1].powi(2) * 0.19
                + x[2].powi(2) * 20.5
                + x[3].powi(2) * 0.62)
                .sqrt()
                * 1.645;
        c[2] = x[0] + x[1] + x[2] + x[3] - 1.0;
    }
);
hs!(
    hs074,
    n = 4,
    m = 5,
    x0 = [0.0; 4],
    xl = [0.0, 0.0, -0.55, -0.55],
    xu = [1200.0, 1200.0, 0.55, 0.55],
    cl = [0.0; 5],
    cu = [INF, INF, 0.0, 0.0, 0.0],
    fstar = 5126.4981,
    f = |x| x[0] * 3.0 + x[0].powi(3) * 1e-6 + x[1] * 2.0 + x[1].powi(3) * (2e-6 / 3.0),
    c = |x, c| {
        c[0] = x[3] - x[2] + 0.55;
        c[1] = x[2] - x[3] + 0.55;
        c[2] = (-x[2] - 0.25).sin() * 1000.0 + (-x[3] - 0.25).sin() * 1000.0 + 894.8 - x[0];
        c[3] = (x[2] - 0.25).sin() * 1000.0 + (x[2] - x[3] - 0.25).sin() * 1000.0 + 894.8 - x[1];
        c[4] = (x[3] - 0.25).sin() * 1000.0 + (x[3] - x[2] - 0.25).sin() * 1000.0 + 1294.8;
    }
);
hs!(
    hs076,
    n = 4,
    m = 3,
    x0 = [0.5; 4],
    xl = [0.0; 4],
    xu = [INF; 4],
    cl = [0.0; 3],
    cu = [INF; 3],
    fstar = -4.681_818_181,
    f = |x| x[0].powi(2) + x[1].powi(2) * 0.5 + x[2].powi(2) + x[3].powi(2) * 0.5 - x[0] * x[2]
        + x[2] * x[3]
        - x[0]
        - x[1] * 3.0
        + x[2]
        - x[3],
    c = |x, c| {
        c[0] = -x[0] - x[1] * 2.0 - x[2] - x[3] + 5.0;
        c[1] = -x[0] * 3.0 - x[1] - x[2] * 2.0 + x[3] + 4.0;
        c[2] = x[1] + x[2] * 4.0 - 1.5;
    }
);
hs!(
    hs083,
    n = 5,
    m = 3,
    x0 = [78.0, 33.0, 27.0, 27.0, 27.0],
    xl = [78.0, 33.0, 27.0, 27.0, 27.0],
    xu = [102.0, 45.0, 45.0, 45.0, 45.0],
    cl = [0.0, 90.0, 20.0],
    cu = [92.0, 110.0, 25.0],
    fstar = -30_665.538_67,
    f = |x| x[2].powi(2) * 5.357_854_7 + x[0] * x[4] * 0.835_689_1 + x[0] * 37.293_239 - 40_792.141,
    c = |x, c| {
        c[0] = x[1] * x[4] * 0.005_685_8 + x[0] * x[3] * 0.000_626_2 - x[2] * x[4] * 0.002_205_3
            + 85.334_407;
        c[1] = x[1] * x[4] * 0.007_131_7
            + x[0] * x[1] * 0.002_995_5
            + x[2].powi(2) * 0.002_181_3
            + 80.512_49;
        c[2] = x[2] * x[4] * 0.004_702_6
            + x[0] * x[2] * 0.001_254_7
            + x[2] * x[3] * 0.001_908_5
            + 9.300_961;
    }
);
hs!(
    hs100,
    n = 7,
    m = 4,
    x0 = [1.0, 2.0, 0.0, 4.0, 0.0, 1.0, 1.0],
    xl = [-INF; 7],
    xu = [INF; 7],
    cl = [0.0; 4],
    cu = [INF; 4],
    fstar = 680.630_057_3,
    f = |x| (x[0] - 10.0).powi(2)
        + (x[1] - 12.0).powi(2) * 5.0
        + x[2].powi(4)
        + (x[3] - 11.0).powi(2) * 3.0
        + x[4].powi(6) * 10.0
        + x[5].powi(2) * 7.0
        + x[6].powi(4)
        - x[5] * x[6] * 4.0
        - x[5] * 10.0
        - x[6] * 8.0,
    c = |x, c| {
        c[0] = -x[0].powi(2) * 2.0 - x[1].powi(4) * 3.0 - x[2] - x[3].powi(2) * 4.0 - x[4] * 5.0
            + 127.0;
        c[1] = -x[0] * 7.0 - x[1] * 3.0 - x[2].powi(2) * 10.0 - x[3] + x[4] + 282.0;
        c[2] = -x[0] * 23.0 - x[1].powi(2) - x[5].powi(2) * 6.0 + x[6] * 8.0 + 196.0;
        c[3] = -x[0].powi(2) * 4.0 - x[1].powi(2) + x[0] * x[1] * 3.0
            - x[2].powi(2) * 2.0
            - x[5] * 5.0
            + x[6] * 11.0;
    }
);
hs!(
    hs104,
    n = 8,
    m = 5,
    x0 = [6.0, 3.0, 0.4, 0.2, 6.0, 6.0, 1.0, 0.5],
    xl = [0.1; 8],
    xu = [10.0; 8],
    cl = [0.0, 0.0, 0.0, 0.0, 0.1],
    cu = [INF, INF, INF, INF, 4.2],
    fstar = 3.951_163_439_6,
    f = |x| hs104_f(x),
    c = |x, c| {
        c[0] = -x[4] * x[6] * 0.0588 - x[0] * 0.1 + 1.0;
        c[1] = -x[5] * x[7] * 0.0588 - x[0] * 0.1 - x[1] * 0.1 + 1.0;
        c[2] = -x[2] / x[4] * 4.0 - x[2].powf(-0.71) / x[4] * 2.0 - x[2].powf(-1.3) * x[6] * 0.0588
            + 1.0;
        c[3] = -x[3] / x[5] * 4.0 - x[3].powf(-0.71) / x[5] * 2.0 - x[3].powf(-1.3) * x[7] * 0.0588
            + 1.0;
        c[4] = hs104_f(x);
    }
);
fn hs104_f<T: DualNum<Primitive = f64> + Copy>(x: &[T]) -> T {
    x[0].powf(0.67) * x[6].powf(-0.67) * 0.4 + x[1].powf(0.67) * x[7].powf(-0.67) * 0.4 + 10.0
        - x[0]
        - x[1]
}
hs!(
    hs108,
    n = 9,
    m = 13,
    x0 = [1.0; 9],
    xl = [-INF, -INF, -INF, -INF, -INF, -INF, -INF, -INF, 0.0],
    xu = [INF; 9],
    cl = [0.0; 13],
    cu = [INF; 13],
    fstar = -0.866_025_403_8,
    f = |x| (x[0] * x[3] - x[1] * x[2] + x[2] * x[8] - x[4] * x[8] + x[4] * x[7] - x[5] * x[6])
        * -0.5,
    c = |x, c| {
        c[0] = -x[2].powi(2) - x[3].powi(2) + 1.0;
        c[1] = -x[8].powi(2) + 1.0;
        c[2] = -x[4].powi(2) - x[5].powi(2) + 1.0;
        c[3] = -x[0].powi(2) - (x[1] - x[8]).powi(2) + 1.0;
        c[4] = -(x[0] - x[4]).powi(2) - (x[1] - x[5]).powi(2) + 1.0;
        c[5] = -(x[0] - x[6]).powi(2) - (x[1] - x[7]).powi(2) + 1.0;
        c[6] = -(x[2] - x[4]).powi(2) - (x[3] - x[5]).powi(2) + 1.0;
        c[7] = -(x[2] - x[6]).powi(2) - (x[3] - x[7]).powi(2) + 1.0;
        c[8] = -x[6].powi(2) - (x[7] - x[8]).powi(2) + 1.0;
        c[9] = x[0] * x[3] - x[1] * x[2];
        c[10] = x[2] * x[8];
        c[11] = -x[4] * x[8];
        c[12] = x[4] * x[7] - x[5] * x[6];
    }
);
hs!(
    hs113,
    n = 10,
    m = 8,
    x0 = [2.0, 3.0, 5.0, 5.0, 1.0, 2.0, 7.0, 3.0, 6.0, 10.0],
    xl = [-INF; 10],
    xu = [INF; 10],
    cl = [0.0; 8],
    cu = [INF; 8],
    fstar = 24.306_209_1,
    f = |x| x[0].powi(2) + x[1].powi(2) + x[0] * x[1] - x[0] * 14.0 - x[1] * 16.0
        + (x[2] - 10.0).powi(2)
        + (x[3] - 5.0).powi(2) * 4.0
        + (x[4] - 3.0).powi(2)
        + (x[5] - 1.0).powi(2) * 2.0
        + x[6].powi(2) * 5.0
        + (x[7] - 11.0).powi(2) * 7.0
        + (x[8] - 10.0).powi(2) * 2.0
        + (x[9] - 7.0).powi(2)
        + 45.0,
    c = |x, c| {
        c[0] = -x[0] * 4.0 - x[1] * 5.0 + x[6] * 3.0 - x[7] * 9.0 + 105.0;
        c[1] = -x[0] * 10.0 + x[1] * 8.0 + x[6] * 17.0 - x[7] * 2.0;
        c[2] = x[0] * 8.0 - x[1] * 2.0 - x[8] * 5.0 + x[9] * 2.0 + 12.0;
        c[3] = -(x[0] - 2.0).powi(2) * 3.0 - (x[1] - 3.0).powi(2) * 4.0 - x[2].powi(2) * 2.0
            + x[3] * 7.0
            + 120.0;
        c[4] = -x[0].powi(2) * 5.0 - x[1] * 8.0 - (x[2] - 6.0).powi(2) + x[3] * 2.0 + 40.0;
        c[5] = -(x[0] - 8.0).powi(2) * 0.5 - (x[1] - 4.0).powi(2) * 2.0 - x[4].powi(2) * 3.0
            + x[5]
            + 30.0;
        c[6] = -x[0].powi(2) - (x[1] - 2.0).powi(2) * 2.0 + x[0] * x[1] * 2.0 - x[4] * 14.0
            + x[5] * 6.0;
        c[7] = x[0] * 3.0 - x[1] * 6.0 - (x[8] - 8.0).powi(2) * 12.0 + x[9] * 7.0;
    }
);

macro_rules! pass {
    ($($name:ident),* $(,)?) => {
        mod pass {
            $(#[test] fn $name() { super::check(super::$name()); })*
        }
    };
}

// 77 of the 79 problems above are solved: 74 to the published optimum, 3 to another local
// optimum (below). The 2 others are listed in `UNSOLVED`.
pass!(
    hs001, hs003, hs004, hs005, hs006, hs007, hs008, hs009, hs010, hs011, hs012, hs014, hs015,
    hs017, hs018, hs019, hs021, hs022, hs023, hs024, hs026, hs027, hs028, hs029, hs030, hs031,
    hs032, hs033, hs034, hs035, hs036, hs038, hs039, hs040, hs042, hs043, hs044, hs045, hs046,
    hs047, hs048, hs049, hs050, hs051, hs052, hs053, hs056, hs060, hs061, hs062, hs063, hs064,
    hs065, hs066, hs071, hs072, hs073, hs074, hs076, hs077, hs079, hs080, hs081, hs083, hs100,
    hs104, hs110, hs111, hs112, hs113, hs037, hs041, hs078, hs108,
);

/// Solves and requires convergence to the local optimum `f_local` (computed independently in
/// the caller) instead of the published global one, plus the KKT check.
fn check_other_local(mut p: Problem, f_local: f64) {
    let sol = solve(&mut p, SqpSettings::default());
    let name = p.nlp.name;
    assert_eq!(
        sol.status,
        SqpStatus::Converged,
        "{name}: {}",
        sol.diagnostics.message
    );
    assert!(
        (sol.objective - f_local).abs() <= 1e-6 * f_local.abs().max(1.0),
        "{name}: f = {} but the documented local optimum is {f_local}",
        sol.objective
    );
    assert!(
        sol.objective > p.fstar,
        "{name}: below the published optimum?"
    );
    let (pr, du, co, sg) = kkt_check(&mut p.nlp, &sol);
    assert!(
        pr <= 1e-6 && du <= 1e-6 && co <= 1e-6 && sg <= 1e-6,
        "{name}: KKT {pr:e} {du:e} {co:e} {sg:e}"
    );
}

/// HS2: the published start (-2, 1) is projected to (-2, 1.5) and the solver finds the local
/// minimizer on the other side of the valley, x = (a, 1.5) with a < 0 solving
/// d/dx1 f(x1, 1.5) = -400 x1 (1.5 - x1^2) - 2 (1 - x1) = 0 (computed here by Newton's method);
/// f = 4.9412293 is the value commonly reported for HS2 from this start.
#[test]
fn hs002_other_local_optimum() {
    let mut a: f64 = -1.2;
    for _ in 0..50 {
        let g = -400.0 * a * (1.5 - a * a) - 2.0 * (1.0 - a);
        let dg = -400.0 * (1.5 - 3.0 * a * a) + 2.0;
        a -= g / dg;
    }
    let f_local = 100.0 * (1.5 - a * a).powi(2) + (1.0 - a).powi(2);
    assert!((f_local - 4.941_229_3).abs() < 1e-6);
    check_other_local(hs002(), f_local);
}

/// HS16: local minimizer at the corner x1 = -0.5 (bound), x1 + x2^2 = 0 (c1 active):
/// x = (-0.5, sqrt(0.5)), f = 100 (sqrt(0.5) - 0.25)^2 + 1.5^2 = 23.1446609.
#[test]
fn hs016_other_local_optimum() {
    let x2 = 0.5f64.sqrt();
    check_other_local(hs016(), 100.0 * (x2 - 0.25).powi(2) + 2.25);
}

/// HS20: local minimizer at x1 = -0.5 (bound) on x1^2 + x2^2 = 1 (c3 active):
/// x = (-0.5, sqrt(3)/2), f = 100 (sqrt(3)/2 - 1/4)^2 + 9/4 = 40.1987300.
#[test]
fn hs020_other_local_optimum() {
    check_other_local(hs020(), 100.0 * (0.5 * R3 - 0.25).powi(2) + 2.25);
}

/// Problems not solved to the pass criterion, and why. Each has a test below that pins down
/// what happens instead (so a change in behaviour is noticed).
pub const UNSOLVED: &[(&str, &str)] = &[
    (
        "hs013",
        "x* = (1, 0) satisfies no constraint qualification (cusp of (1 - x1)^3 >= x2 with x2 >= 0): \
         no KKT multipliers exist there. The solver stops near x* with huge multipliers \
         (f within 2e-3 of f* = 1).",
    ),
    (
        "hs025",
        "the published start (100, 12.5, 3) lies on a plateau: ||grad f(x0)||_inf ~ 1e-8 < tol, \
         so x0 already passes the KKT test and the solver stops at iteration 0 (f = 32.835).",
    ),
];

mod unsolved {
    use super::*;

    fn rel(f: f64, fstar: f64) -> f64 {
        (f - fstar).abs() / fstar.abs().max(1.0)
    }

    #[test]
    fn hs013_no_constraint_qualification() {
        let mut p = hs013();
        let sol = solve(&mut p, SqpSettings::default());
        assert!(sol.status.is_success(), "{:?}", sol.status);
        assert!(rel(sol.objective, p.fstar) < 2e-3, "f = {}", sol.objective);
    }

    #[test]
    fn hs025_plateau_at_start() {
        let mut p = hs025();
        let mut g = vec![0.0; 3];
        hilltop_sqp::Nlp::gradient(&mut p.nlp, &p.x0, &mut g).unwrap();
        assert!(g.iter().all(|v| v.abs() < 1e-6), "gradient at x0: {g:?}");
        let sol = solve(&mut p, SqpSettings::default());
        assert_eq!(sol.stats.iterations, 0);
        assert_eq!(sol.x, p.x0);
    }
}
