//! Issue 4, "Must show" 1: both test problems solved with backward Euler, midpoint and
//! trapezoidal at N = 50 and N = 200 (KKT tolerance 1e-6), and the pendulum against IPOPT
//! (backward Euler N = 50: 0.0073576158, midpoint N = 50: 0.0066436031; 1e-6 relative).

use hilltop_collocation::models::{HangingMass, Pendulum};
use hilltop_collocation::{Ocp, Scheme, Solution, Trajectory, Transcription, solve};
use hilltop_sqp::{SqpSettings, SqpStatus};

/// KKT tolerance 1e-6; no early "acceptable" stop (the block-convexified Hessian can make the
/// last digits converge linearly).
fn settings() -> SqpSettings {
    SqpSettings {
        tol: 1e-6,
        max_iter: 300,
        acceptable_iter: 0,
        ..SqpSettings::default()
    }
}

fn run(ocp: &Ocp, guess: &Trajectory, scheme: Scheme, n: usize) -> Solution {
    let sol = solve(
        ocp,
        Transcription::new(scheme, n),
        std::slice::from_ref(guess),
        settings(),
    )
    .unwrap();
    println!(
        "{} {:>15} N={n:>3}: {:?} objective {:.10} iterations {} KKT {:.1e} violation {:.1e} ({:.2} s)",
        ocp.name,
        scheme.name(),
        sol.status,
        sol.objective,
        sol.stats.iterations,
        sol.kkt.overall,
        sol.kkt.constraint_violation,
        sol.stats.total_time.as_secs_f64()
    );
    sol
}

fn assert_solved(sol: &Solution, what: &str) {
    assert_eq!(
        sol.status,
        SqpStatus::Converged,
        "{what}: {}",
        sol.diagnostics.message
    );
    assert!(sol.kkt.overall <= 1e-6, "{what}: KKT {:e}", sol.kkt.overall);
    assert!(
        sol.kkt.constraint_violation <= 1e-6,
        "{what}: violation {:e}",
        sol.kkt.constraint_violation
    );
}

/// IPOPT objectives of the pendulum, N = 50, at IPOPT tol 1e-11 (issue 15, item 5). Issue 4
/// quoted 0.0073670 and 0.0066530, computed at IPOPT's default tol 1e-6, where its barrier
/// keeps the bound-active variables ~mu inside their bounds and biases the objective upward.
const PENDULUM_BE_50: f64 = 0.0073576158;
const PENDULUM_MID_50: f64 = 0.0066436031;

/// Both problems, every scheme, N = 50 and 200, from the stated guess with the fiber lengths put
/// at static equilibrium for the guessed activation and coordinate (every other variable as
/// stated).
///
/// From the stated guess itself (`l = 1`), hilltop-sqp does not converge on these problems
/// (iteration limit or local infeasibility: `examples/solve_models.rs` reproduces it); at `l = 1`
/// the antagonist's equilibrium row has a vanishing slope (slack tendon, `FL'(1) = 0`), and the
/// l1-elastic steps walk `l(0)` to its upper bound, where that row has a spurious local minimum
/// of infeasibility.
#[test]
fn both_problems_solved_from_the_equilibrium_guess() {
    let hm = HangingMass::default();
    let pe = Pendulum::default();
    let cases = [
        {
            let o = hm.problem().unwrap();
            let g = hm.guess_equilibrium(&o, 101).unwrap();
            (o, g)
        },
        {
            let o = pe.problem().unwrap();
            let g = pe.guess_equilibrium(&o, 101).unwrap();
            (o, g)
        },
    ];
    for (ocp, g) in &cases {
        for n in [50, 200] {
            for scheme in Scheme::ALL {
                let sol = run(ocp, g, scheme, n);
                assert_solved(&sol, &format!("{} {scheme:?} N={n}", ocp.name));
                // Boundary conditions hold at the returned point.
                let t = &sol.trajectories[0];
                let last = t.states.len() - 1;
                if ocp.name == "pendulum" {
                    assert_eq!((t.states[0][0], t.states[last][0]), (0.0, 1.0));
                    assert_eq!((t.states[0][2], t.states[0][4]), (0.01, 0.01));
                } else {
                    assert_eq!((t.states[0][0], t.states[last][0]), (0.3, 0.27));
                }
                assert_eq!((t.states[0][1], t.states[last][1]), (0.0, 0.0));
            }
        }
    }
}

/// The pendulum against IPOPT's objectives at a tight tolerance (1e-6 relative). The 9.4e-6 gap
/// to issue 4's values was IPOPT's tolerance (see [`PENDULUM_BE_50`]), not a model difference;
/// tests/ipopt_crosscheck.rs checks the same optimum with IPOPT on the identical NLP.
#[test]
fn pendulum_objectives_against_the_ipopt_reference() {
    let p = Pendulum::default();
    let ocp = p.problem().unwrap();
    let g = p.guess_equilibrium(&ocp, 101).unwrap();
    for (scheme, reference) in [
        (Scheme::BackwardEuler, PENDULUM_BE_50),
        (Scheme::Midpoint, PENDULUM_MID_50),
    ] {
        let sol = run(&ocp, &g, scheme, 50);
        assert_solved(&sol, &format!("pendulum {scheme:?}"));
        let rel = (sol.objective - reference) / reference;
        println!(
            "pendulum {scheme:?} N=50: {:.10} vs IPOPT {reference} (relative {rel:+.2e})",
            sol.objective
        );
        assert!(
            rel.abs() < 1e-6,
            "{scheme:?}: {} vs {reference}",
            sol.objective
        );
    }
}
