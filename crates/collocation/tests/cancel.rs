//! The cancel flag during transcription and derivative evaluation (issue 13): a set flag ends
//! `CollocationNlp::new_cancellable` with `Cancelled`, makes every evaluation fail with
//! `CANCELLED_EVALUATION`, and hilltop-sqp turns that into `UserStop` (not a numerical error),
//! keeping the accepted iterate.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use hilltop_collocation::models::Pendulum;
use hilltop_collocation::{
    CANCELLED_EVALUATION, CollocationError, CollocationNlp, Scheme, Transcription,
};
use hilltop_sqp::{Nlp, SqpSettings, SqpSolver, SqpStatus};

fn transcription() -> Transcription {
    Transcription {
        scheme: Scheme::Trapezoidal,
        intervals: 600,
    }
}

#[test]
fn a_set_flag_stops_the_transcription() {
    let ocp = Pendulum::default().problem().unwrap();
    let flag = Arc::new(AtomicBool::new(true));
    let r = CollocationNlp::new_cancellable(&ocp, transcription(), Some(flag.clone()));
    assert!(matches!(r, Err(CollocationError::Cancelled)), "{r:?}");
    // unset, it is the plain transcription (same sizes as `new`)
    flag.store(false, Ordering::SeqCst);
    let a = CollocationNlp::new_cancellable(&ocp, transcription(), Some(flag)).unwrap();
    let b = CollocationNlp::new(&ocp, transcription()).unwrap();
    assert_eq!(a.sizes(), b.sizes());
}

#[test]
fn every_evaluation_checks_the_flag() {
    let p = Pendulum::default();
    let ocp = p.problem().unwrap();
    let flag = Arc::new(AtomicBool::new(false));
    let mut nlp =
        CollocationNlp::new_cancellable(&ocp, transcription(), Some(flag.clone())).unwrap();
    let x = nlp.initial_guess(&[p.guess(&ocp).unwrap()]).unwrap();
    let (n, m) = (nlp.num_variables(), nlp.num_constraints());
    let jnz = nlp.jacobian_pattern().nnz();
    let hnz = nlp.hessian_pattern().nnz();
    let (mut g, mut c, mut j, mut h) = (vec![0.0; n], vec![0.0; m], vec![0.0; jnz], vec![0.0; hnz]);
    let lam = vec![0.0; m];
    assert!(nlp.objective(&x).is_ok());
    assert!(nlp.jacobian_values(&x, &mut j).is_ok());
    flag.store(true, Ordering::SeqCst);
    let msg = |e: hilltop_sqp::EvalError| e.0;
    assert_eq!(msg(nlp.objective(&x).unwrap_err()), CANCELLED_EVALUATION);
    assert_eq!(
        msg(nlp.gradient(&x, &mut g).unwrap_err()),
        CANCELLED_EVALUATION
    );
    assert_eq!(
        msg(nlp.constraints(&x, &mut c).unwrap_err()),
        CANCELLED_EVALUATION
    );
    assert_eq!(
        msg(nlp.jacobian_values(&x, &mut j).unwrap_err()),
        CANCELLED_EVALUATION
    );
    assert_eq!(
        msg(nlp.hessian_values(&x, 1.0, &lam, &mut h).unwrap_err()),
        CANCELLED_EVALUATION
    );
}

/// The SQP solver handed an NLP whose evaluations abort on the flag: a flag set before the
/// solve ends it at the start point with `UserStop` (without the flag it would be
/// `NumericalError`: "evaluation at the starting point failed").
#[test]
fn the_solver_reports_an_aborted_evaluation_as_a_stop() {
    let p = Pendulum::default();
    let ocp = p.problem().unwrap();
    let flag = Arc::new(AtomicBool::new(false));
    let nlp = CollocationNlp::new_cancellable(&ocp, transcription(), Some(flag.clone())).unwrap();
    let x0 = nlp.initial_guess(&[p.guess(&ocp).unwrap()]).unwrap();
    let mut solver = SqpSolver::new(nlp, SqpSettings::default()).unwrap();
    solver.set_cancel_flag(flag.clone());
    flag.store(true, Ordering::SeqCst);
    let sol = solver.solve(&x0, None).unwrap();
    assert_eq!(
        sol.status,
        SqpStatus::UserStop,
        "{}",
        sol.diagnostics.message
    );
    assert!(
        sol.diagnostics.message.contains(CANCELLED_EVALUATION),
        "{}",
        sol.diagnostics.message
    );
    assert_eq!(sol.stats.iterations, 0);
    // the start point, projected onto the bounds
    let (lo, hi) = solver.nlp().bounds();
    for (k, &v) in sol.x.iter().enumerate() {
        assert_eq!(v, x0[k].clamp(lo[k], hi[k]));
    }
}
