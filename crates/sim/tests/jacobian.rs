//! Jacobians: forward-mode AD (num-dual) against analytic formulas and finite differences.

mod common;

use common::{Pendulum, Robertson, VanDerPol};
use hilltop_sim::{AutoDiff, GenericOdeSystem, OdeSystem, RhsError, fd_jacobian};
use nalgebra::DMatrix;
use proptest::prelude::*;

fn ad_jacobian<S: GenericOdeSystem>(sys: S, y: &[f64]) -> DMatrix<f64> {
    let n = y.len();
    let mut ad = AutoDiff::new(sys);
    let mut jac = DMatrix::zeros(n, n);
    assert!(ad.has_jacobian());
    ad.jacobian(0.0, y, &mut jac).unwrap();
    jac
}

fn fd<S: OdeSystem>(sys: &mut S, y: &[f64]) -> DMatrix<f64> {
    let n = y.len();
    let mut f0 = vec![0.0; n];
    sys.rhs(0.0, y, &mut f0).unwrap();
    let mut jac = DMatrix::zeros(n, n);
    let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
    fd_jacobian(sys, 0.0, y, &f0, &mut jac, &mut a, &mut b).unwrap();
    jac
}

proptest! {
    /// Van der Pol: AD equals the hand-derived Jacobian to rounding.
    #[test]
    fn van_der_pol_ad_matches_analytic(y1 in -3.0..3.0f64, y2 in -3.0..3.0f64, mu in 0.1..1e3f64) {
        let vdp = VanDerPol { mu };
        let j = ad_jacobian(vdp, &[y1, y2]);
        let exact = vdp.jacobian(&[y1, y2]);
        for i in 0..2 {
            for k in 0..2 {
                prop_assert!((j[(i, k)] - exact[i][k]).abs() <= 1e-12 * (1.0 + exact[i][k].abs()));
            }
        }
    }

    /// Robertson and the pendulum: AD agrees with forward differences to their accuracy,
    /// O(delta |f''|) with delta ~ sqrt(eps max(1e-5, |y|)): about 5e-3 absolute on Robertson's
    /// 3e7 y2^2 term (kept below 1e-5 relative by y3 >= 0.1), 1e-7 for the pendulum.
    #[test]
    fn ad_matches_finite_differences(a in 0.0..1.0f64, b in 0.0..1e-4f64, c in 0.1..1.0f64, th in -3.0..3.0f64, om in -5.0..5.0f64) {
        let pend = Pendulum { g: 9.81, length: 1.3 };
        for (j_ad, j_fd, rel) in [
            (ad_jacobian(Robertson, &[a, b, c]), fd(&mut AutoDiff::new(Robertson), &[a, b, c]), 1e-5),
            (ad_jacobian(pend, &[th, om]), fd(&mut AutoDiff::new(pend), &[th, om]), 1e-6),
        ] {
            let scale = j_ad.amax().max(1.0);
            prop_assert!((&j_ad - &j_fd).amax() < rel * scale, "AD {} vs FD {}", j_ad, j_fd);
        }
    }
}

/// An rhs error raised while differentiating is passed through.
#[test]
fn ad_propagates_rhs_errors() {
    struct Fails;
    impl GenericOdeSystem for Fails {
        fn dim(&self) -> usize {
            1
        }
        fn rhs<T: num_dual::DualNum<Primitive = f64> + Copy>(
            &self,
            _t: f64,
            _y: &[T],
            _dy: &mut [T],
        ) -> Result<(), RhsError> {
            Err(RhsError::new("no equilibrium"))
        }
    }
    let mut ad = AutoDiff::new(Fails);
    let mut jac = DMatrix::zeros(1, 1);
    assert_eq!(
        ad.jacobian(0.0, &[1.0], &mut jac),
        Err(RhsError::new("no equilibrium"))
    );
}
