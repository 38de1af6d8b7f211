//! The two forms of the model agree: the pieces sum to the full implicit residual, the implicit
//! residual vanishes on derivatives from the explicit right-hand side, and the explicit form's
//! exact Jacobian matches finite differences. Random states of all four model files.

mod support;

use hilltop_model::MusculoskeletalModel;
use num_dual::Dual64;
use support::{MODELS, Rng, model, random_state};

/// Scale of each residual row: the largest magnitude of the terms it sums (so the tolerance is
/// relative to the forces that cancel).
fn row_scales(model: &MusculoskeletalModel, x: &[f64], xdot: &[f64], u: &[f64]) -> Vec<f64> {
    let mut scale = vec![1.0; model.n_states()];
    let mut s = model.scratch::<f64>();
    for (p, piece) in model.pieces().iter().enumerate() {
        let mut input = vec![0.0; piece.inputs.len()];
        let mut out = vec![0.0; piece.rows.len()];
        model.gather_inputs(p, x, xdot, u, &mut input);
        model.eval_piece(p, &input, &mut out, &mut s);
        for (&r, v) in piece.rows.iter().zip(&out) {
            scale[r] = f64::max(scale[r], v.abs());
        }
    }
    scale
}

#[test]
fn pieces_sum_to_the_implicit_residual() {
    // Reference: MusculoskeletalModel::implicit_residual, computed from hilltop-body's full
    // residual and hilltop-muscle's residuals without the piece plumbing. Checked in f64 and
    // along a random dual direction (so the derivatives of the assembly agree as well).
    let mut rng = Rng::new(7);
    for name in MODELS {
        let model = model(name);
        let n = model.n_states();
        let mut worst = 0.0f64;
        for _ in 0..20 {
            let (x, u) = random_state(&model, &mut rng);
            let xdot: Vec<f64> = (0..n).map(|_| rng.range(-2.0, 2.0)).collect();
            let mut full = vec![0.0; n];
            let mut summed = vec![0.0; n];
            model.implicit_residual(&x, &xdot, &u, &mut full).unwrap();
            model
                .residual_from_pieces(&x, &xdot, &u, &mut summed)
                .unwrap();
            let dual = |v: &[f64], rng: &mut Rng| -> Vec<Dual64> {
                v.iter()
                    .map(|&a| Dual64::new(a, rng.range(-1.0, 1.0)))
                    .collect()
            };
            let (xd, xdotd, ud) = (
                dual(&x, &mut rng),
                dual(&xdot, &mut rng),
                dual(&u, &mut rng),
            );
            let mut full_d = vec![Dual64::from_re(0.0); n];
            let mut summed_d = vec![Dual64::from_re(0.0); n];
            model
                .implicit_residual(&xd, &xdotd, &ud, &mut full_d)
                .unwrap();
            model
                .residual_from_pieces(&xd, &xdotd, &ud, &mut summed_d)
                .unwrap();
            let scale = row_scales(&model, &x, &xdot, &u);
            for r in 0..n {
                let e = (full[r] - summed[r]).abs() / scale[r];
                let de = (full_d[r].eps - summed_d[r].eps).abs() / (1.0 + full_d[r].eps.abs());
                assert!(
                    e < 1e-12 && de < 1e-10,
                    "{name}, row {}: full {} vs pieces {} (derivative {} vs {})",
                    model.residual_names()[r],
                    full[r],
                    summed[r],
                    full_d[r].eps,
                    summed_d[r].eps
                );
                worst = worst.max(e).max(de);
            }
        }
        println!("{name}: pieces vs full residual, worst relative difference {worst:.2e}");
    }
}

#[test]
fn implicit_residual_vanishes_on_explicit_derivatives() {
    // xdot = f(x, u) from the explicit form (FV inversion, forward dynamics) must satisfy the
    // implicit form F(x, xdot, u) = 0 to rounding (relative to the forces in each row).
    let mut rng = Rng::new(11);
    for name in MODELS {
        let model = model(name);
        let n = model.n_states();
        let mut s = model.explicit_scratch();
        let mut worst = 0.0f64;
        for _ in 0..20 {
            let (x, u) = random_state(&model, &mut rng);
            let mut xdot = vec![0.0; n];
            model.explicit_rhs(&x, &u, &mut xdot, &mut s).unwrap();
            let mut res = vec![0.0; n];
            model.implicit_residual(&x, &xdot, &u, &mut res).unwrap();
            let scale = row_scales(&model, &x, &xdot, &u);
            for r in 0..n {
                let e = res[r].abs() / scale[r];
                assert!(
                    e < 1e-9,
                    "{name}, row {}: residual {} (scale {})",
                    model.residual_names()[r],
                    res[r],
                    scale[r]
                );
                worst = worst.max(e);
            }
        }
        println!("{name}: implicit residual at explicit derivatives, worst relative {worst:.2e}");
    }
}

#[test]
fn explicit_jacobian_matches_central_differences() {
    // Reference: Richardson-extrapolated central differences of explicit_rhs; the Jacobian
    // is the implicit-function-theorem one (FV inverse and M^-1), so this checks it end to end.
    let mut rng = Rng::new(5);
    for name in MODELS {
        let model = model(name);
        let n = model.n_states();
        let mut s = model.explicit_scratch();
        let mut worst = 0.0f64;
        for _ in 0..4 {
            let (x, u) = random_state(&model, &mut rng);
            let mut jac = nalgebra::DMatrix::zeros(n, n);
            model.explicit_jacobian(&x, &u, &mut jac, &mut s).unwrap();
            let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
            let mut central = |j: usize, h: f64, s: &mut hilltop_model::ExplicitScratch| {
                let mut xp = x.clone();
                xp[j] += h;
                let mut xm = x.clone();
                xm[j] -= h;
                model.explicit_rhs(&xp, &u, &mut fp, s).unwrap();
                model.explicit_rhs(&xm, &u, &mut fm, s).unwrap();
                (0..n)
                    .map(|i| (fp[i] - fm[i]) / (2.0 * h))
                    .collect::<Vec<f64>>()
            };
            for j in 0..n {
                // Richardson extrapolation of central differences (error O(h^4)): fast
                // lengthening on the McLean hyperbola is curved enough to need it
                let h = 2e-6 * (1.0 + x[j].abs());
                let (d1, d2) = (central(j, h, &mut s), central(j, h / 2.0, &mut s));
                for i in 0..n {
                    let fd = (4.0 * d2[i] - d1[i]) / 3.0;
                    // scale: the row's largest entry, so tiny entries are compared absolutely
                    let row_max = (0..n).map(|k| jac[(i, k)].abs()).fold(1.0, f64::max);
                    let e = (jac[(i, j)] - fd).abs() / row_max;
                    assert!(
                        e < 1e-7,
                        "{name}: d f[{}] / d x[{}]: exact {} vs extrapolated difference {fd}",
                        model.state_names()[i],
                        model.state_names()[j],
                        jac[(i, j)]
                    );
                    worst = worst.max(e);
                }
            }
        }
        println!(
            "{name}: explicit Jacobian vs extrapolated differences, worst relative {worst:.2e}"
        );
    }
}
