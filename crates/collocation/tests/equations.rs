//! The transcription implements issue 4's equations: the two test problems are re-implemented
//! here in plain f64 straight from the issue text (Miller's Eqs. 8, 11, 14-15, 19, 30, 41; no
//! hilltop-muscle, no terms), transcribed by hand with each scheme's formulas, and compared with
//! the NLP's constraint rows and objective at random points.

use hilltop_collocation::models::{HangingMass, Pendulum};
use hilltop_collocation::{CollocationNlp, Scheme, Transcription, random_point};
use hilltop_sqp::Nlp;

const G: f64 = 9.81;

struct M {
    f_max: f64,
    l_opt: f64,
    l_slack: f64,
    ft: f64,
}

/// K0-regularized quadratic SEC (Eq. 8 with Eq. 7), U0 = 0.04, K0 = 10 N/m.
fn f_sec(m: &M, l_sec: f64) -> f64 {
    let k1 = m.f_max / (0.04 * m.l_slack).powi(2);
    let x = l_sec - m.l_slack;
    10.0 * x + if x > 0.0 { k1 * x * x } else { 0.0 }
}

/// Eq. 41 / F_o with Gaussian FL (W2 = 0.3) and Hatze FV (Cecc 1.5, A_H 3, B_H -0.1, vmax 12).
fn contraction(m: &M, a: f64, l: f64, ldot: f64, lm: f64) -> f64 {
    let fl = (-(l - 1.0).powi(2) / 0.3).exp();
    let fv = 0.75 * (1.0 + (3.0 * (ldot / 12.0 + 0.1)).tanh());
    (f_sec(m, lm - l * m.l_opt) - m.f_max * a * fl * fv) / m.f_max
}

/// Eq. 40 with Eqs. 11-15.
fn activation(m: &M, a: f64, adot: f64, e: f64) -> f64 {
    let (t1, t2) = (0.080 - 0.050 * m.ft, 0.095 - 0.060 * m.ft);
    let c2 = 1.0 / t2;
    let c1 = 1.0 / t1 - c2;
    adot - (e - a) * (c1 * e + c2)
}

/// Hanging mass residual rows [kinematics, mass, activation, contraction].
fn mass_rows(x: &[f64], xd: &[f64], u: &[f64]) -> Vec<f64> {
    let m = M {
        f_max: 400.0,
        l_opt: 0.1,
        l_slack: 0.2,
        ft: 0.5,
    };
    let (y, v, a, l) = (x[0], x[1], x[2], x[3]);
    vec![
        xd[0] - v,
        5.0 * xd[1] - 5.0 * G + f_sec(&m, y - l * m.l_opt),
        activation(&m, a, xd[2], u[0]),
        contraction(&m, a, l, xd[3], y),
    ]
}

/// Pendulum rows [kinematics, joint, act 1, contr 1, act 2, contr 2].
fn pendulum_rows(x: &[f64], xd: &[f64], u: &[f64]) -> Vec<f64> {
    let ms = [
        (
            0.04,
            0.3525,
            M {
                f_max: 1500.0,
                l_opt: 0.08,
                l_slack: 0.25,
                ft: 0.5,
            },
        ),
        (
            -0.03,
            0.287,
            M {
                f_max: 1000.0,
                l_opt: 0.10,
                l_slack: 0.20,
                ft: 0.3,
            },
        ),
    ];
    let q = x[0];
    let mut torque = 0.0;
    let mut rows = vec![xd[0] - x[1], 0.0];
    for (i, (r, l0, m)) in ms.iter().enumerate() {
        let (a, l) = (x[2 + 2 * i], x[3 + 2 * i]);
        let lm = l0 - r * q;
        torque += r * f_sec(m, lm - l * m.l_opt);
        rows.push(activation(m, a, xd[2 + 2 * i], u[i]));
        rows.push(contraction(m, a, l, xd[3 + 2 * i], lm));
    }
    let inertia = 0.05 + 4.0 * 0.25 * 0.25;
    rows[1] = inertia * xd[1] + 4.0 * G * 0.25 * q.sin() - torque;
    rows
}

type Rows = fn(&[f64], &[f64], &[f64]) -> Vec<f64>;

/// A problem as the issue states it.
struct Case {
    rows: Rows,
    nx: usize,
    nu: usize,
    duration: f64,
    /// Residual rows imposed at X_0 with zero derivatives.
    equilibrium: &'static [usize],
}

/// Hand transcription: dynamics rows per scheme, equilibrium rows, objective sum h sum e^2.
fn by_hand(scheme: Scheme, case: &Case, n: usize, z: &[f64]) -> (Vec<f64>, f64) {
    let Case {
        rows,
        nx,
        nu,
        duration: t,
        equilibrium,
    } = *case;
    let h = t / n as f64;
    let x = |k: usize| &z[k * nx..(k + 1) * nx];
    let uoff = (n + 1) * nx;
    let mut c = Vec::new();
    let mut f = 0.0;
    match scheme {
        Scheme::BackwardEuler | Scheme::Midpoint => {
            for k in 1..=n {
                let u = &z[uoff + (k - 1) * nu..uoff + k * nu];
                let xd: Vec<f64> = (0..nx).map(|i| (x(k)[i] - x(k - 1)[i]) / h).collect();
                let xs: Vec<f64> = match scheme {
                    Scheme::Midpoint => (0..nx).map(|i| 0.5 * (x(k)[i] + x(k - 1)[i])).collect(),
                    _ => x(k).to_vec(),
                };
                c.extend(rows(&xs, &xd, u));
                f += h * u.iter().map(|e| e * e).sum::<f64>();
            }
        }
        _ => {
            let voff = uoff + (n + 1) * nu;
            let v = |k: usize| &z[voff + k * nx..voff + (k + 1) * nx];
            for k in 0..=n {
                if k >= 1 {
                    for i in 0..nx {
                        c.push(x(k)[i] - x(k - 1)[i] - 0.5 * h * (v(k)[i] + v(k - 1)[i]));
                    }
                }
                let u = &z[uoff + k * nu..uoff + (k + 1) * nu];
                c.extend(rows(x(k), v(k), u));
                let w = if k == 0 || k == n { 0.5 * h } else { h };
                f += w * u.iter().map(|e| e * e).sum::<f64>();
            }
        }
    }
    // Equilibrium rows at X_0 with zero derivatives (controls of the first point).
    let first_u = &z[uoff..uoff + nu];
    let r0 = rows(x(0), &vec![0.0; nx], first_u);
    c.extend(equilibrium.iter().map(|&r| r0[r]));
    (c, f)
}

fn compare(nlp: &mut CollocationNlp, scheme: Scheme, case: &Case) {
    for seed in [1, 2, 3] {
        let (z, _) = random_point(nlp, seed);
        let mut c = vec![0.0; nlp.num_constraints()];
        nlp.constraints(&z, &mut c).unwrap();
        let f = nlp.objective(&z).unwrap();
        let n = nlp.layout(0).intervals;
        let (ch, fh) = by_hand(scheme, case, n, &z);
        assert_eq!(c.len(), ch.len(), "{scheme:?}: row count");
        for (i, (a, b)) in c.iter().zip(&ch).enumerate() {
            assert!(
                (a - b).abs() <= 1e-11 * (1.0 + b.abs()),
                "{scheme:?} row {i} ({}): NLP {a} vs by hand {b}",
                nlp.constraint_name(i)
            );
        }
        assert!(
            (f - fh).abs() <= 1e-14 * (1.0 + fh),
            "{scheme:?}: objective {f} vs {fh}"
        );
    }
}

#[test]
fn hanging_mass_rows_match_the_issue_equations() {
    let ocp = HangingMass::default().problem().unwrap();
    for scheme in Scheme::ALL {
        let mut nlp = CollocationNlp::new(&ocp, Transcription::new(scheme, 7)).unwrap();
        // Equilibrium rows: mass (1) and contraction (3).
        let case = Case {
            rows: mass_rows,
            nx: 4,
            nu: 1,
            duration: 0.5,
            equilibrium: &[1, 3],
        };
        compare(&mut nlp, scheme, &case);
    }
}

#[test]
fn pendulum_rows_match_the_issue_equations() {
    let ocp = Pendulum::default().problem().unwrap();
    for scheme in Scheme::ALL {
        let mut nlp = CollocationNlp::new(&ocp, Transcription::new(scheme, 7)).unwrap();
        // Equilibrium rows: contraction 1 (3) and contraction 2 (5).
        let case = Case {
            rows: pendulum_rows,
            nx: 6,
            nu: 2,
            duration: 0.6,
            equilibrium: &[3, 5],
        };
        compare(&mut nlp, scheme, &case);
    }
}

#[test]
fn bounds_match_the_issue() {
    let ocp = Pendulum::default().problem().unwrap();
    let nlp = CollocationNlp::new(&ocp, Transcription::new(Scheme::BackwardEuler, 4)).unwrap();
    let (lo, hi) = nlp.bounds();
    let lay = nlp.layout(0);
    // Node 2: q in [-0.5, 1.5], qdot in [-20, 20], a in [0.01, 1], l in [0.3, 1.7].
    let want = [
        (-0.5, 1.5),
        (-20.0, 20.0),
        (0.01, 1.0),
        (0.3, 1.7),
        (0.01, 1.0),
        (0.3, 1.7),
    ];
    for (i, w) in want.iter().enumerate() {
        let z = lay.state(2, i);
        assert_eq!((lo[z], hi[z]), *w, "state {i}");
    }
    // Start: q = qdot = 0, a = 0.01; end: q = 1, qdot = 0; excitations in [0.01, 1].
    for (i, v) in [(0, 0.0), (1, 0.0), (2, 0.01), (4, 0.01)] {
        assert_eq!((lo[lay.state(0, i)], hi[lay.state(0, i)]), (v, v));
    }
    for (i, v) in [(0, 1.0), (1, 0.0)] {
        assert_eq!((lo[lay.state(4, i)], hi[lay.state(4, i)]), (v, v));
    }
    assert_eq!((lo[lay.control(1, 1)], hi[lay.control(1, 1)]), (0.01, 1.0));
    let ocp = HangingMass::default().problem().unwrap();
    let nlp = CollocationNlp::new(&ocp, Transcription::new(Scheme::Trapezoidal, 4)).unwrap();
    let (lo, hi) = nlp.bounds();
    let lay = nlp.layout(0);
    assert_eq!((lo[lay.state(2, 0)], hi[lay.state(2, 0)]), (0.2, 0.4));
    assert_eq!((lo[lay.state(2, 1)], hi[lay.state(2, 1)]), (-2.0, 2.0));
    assert_eq!((lo[lay.state(0, 0)], hi[lay.state(0, 0)]), (0.3, 0.3));
    assert_eq!((lo[lay.state(4, 0)], hi[lay.state(4, 0)]), (0.27, 0.27));
    // The stated guess: y linear, ydot the average speed, a = 0.1, l = 1, e = 0.1.
    let g = HangingMass::default().guess(&ocp).unwrap();
    let z = nlp.initial_guess(&[g]).unwrap();
    assert!((z[lay.state(2, 0)] - 0.285).abs() < 1e-15);
    assert!((z[lay.state(2, 1)] + 0.06).abs() < 1e-15);
    assert_eq!(
        (z[lay.state(2, 2)], z[lay.state(2, 3)], z[lay.control(3, 0)]),
        (0.1, 1.0, 0.1)
    );
    assert!((z[lay.derivative(2, 0).unwrap()] + 0.06).abs() < 1e-15);
}
