//! Dual derivatives of every implicit piece against finite differences, at random states of all
//! four model files: first derivatives (`Dual64`, one direction per input) against central
//! differences, second derivatives (`HyperDual64`) against central differences of the
//! first-order duals.

mod support;

use hilltop_model::{MusculoskeletalModel, Scratch};
use num_dual::{Dual64, HyperDual64};
use support::{MODELS, Rng, model, random_state};

fn eval<T: hilltop_model::Scalar>(
    model: &MusculoskeletalModel,
    p: usize,
    input: &[T],
    s: &mut Scratch<T>,
) -> Vec<T> {
    let mut out = vec![T::zero(); model.pieces()[p].rows.len()];
    model.eval_piece(p, input, &mut out, s);
    out
}

/// Piece inputs at a random admissible state, with random state derivatives.
fn random_inputs(model: &MusculoskeletalModel, rng: &mut Rng) -> Vec<Vec<f64>> {
    let (x, u) = random_state(model, rng);
    let xdot: Vec<f64> = (0..model.n_states())
        .map(|_| rng.range(-2.0, 2.0))
        .collect();
    (0..model.pieces().len())
        .map(|p| {
            let mut input = vec![0.0; model.pieces()[p].inputs.len()];
            model.gather_inputs(p, &x, &xdot, &u, &mut input);
            input
        })
        .collect()
}

#[test]
fn first_derivatives_match_central_differences() {
    let mut rng = Rng::new(3);
    for name in MODELS {
        let model = model(name);
        let mut sf = model.scratch::<f64>();
        let mut sd = model.scratch::<Dual64>();
        let mut worst = (0.0f64, String::new());
        for _ in 0..5 {
            let inputs = random_inputs(&model, &mut rng);
            for (p, piece) in model.pieces().iter().enumerate() {
                let x = &inputs[p];
                for i in 0..x.len() {
                    let xd: Vec<Dual64> = x
                        .iter()
                        .enumerate()
                        .map(|(k, &v)| Dual64::new(v, if k == i { 1.0 } else { 0.0 }))
                        .collect();
                    let ad = eval(&model, p, &xd, &mut sd);
                    let h = 1e-6 * (1.0 + x[i].abs());
                    let (mut xp, mut xm) = (x.clone(), x.clone());
                    xp[i] += h;
                    xm[i] -= h;
                    let (fp, fm) = (eval(&model, p, &xp, &mut sf), eval(&model, p, &xm, &mut sf));
                    for r in 0..ad.len() {
                        let fd = (fp[r] - fm[r]) / (2.0 * h);
                        let e = (ad[r].eps - fd).abs() / (1.0 + ad[r].eps.abs());
                        assert!(
                            e < 1e-5,
                            "{name} {}: d out[{r}] / d {:?}: dual {} vs central difference {fd}",
                            piece.name,
                            piece.inputs[i],
                            ad[r].eps
                        );
                        if e > worst.0 {
                            worst = (e, format!("{} / {:?}", piece.name, piece.inputs[i]));
                        }
                    }
                }
            }
        }
        println!(
            "{name}: first derivatives, worst relative error {:.2e} ({})",
            worst.0, worst.1
        );
    }
}

#[test]
fn second_derivatives_match_differences_of_first_derivatives() {
    let mut rng = Rng::new(4);
    for name in MODELS {
        let model = model(name);
        let mut sd = model.scratch::<Dual64>();
        let mut sh = model.scratch::<HyperDual64>();
        let mut worst = (0.0f64, String::new());
        let inputs = random_inputs(&model, &mut rng);
        for (p, piece) in model.pieces().iter().enumerate() {
            if piece.linear {
                continue;
            }
            let x = &inputs[p];
            let n = x.len();
            // gradient of output r along direction j at a point, by Dual64
            let mut grad = |xv: &[f64], j: usize| -> Vec<f64> {
                let xd: Vec<Dual64> = xv
                    .iter()
                    .enumerate()
                    .map(|(k, &v)| Dual64::new(v, if k == j { 1.0 } else { 0.0 }))
                    .collect();
                eval(&model, p, &xd, &mut sd)
                    .iter()
                    .map(|d| d.eps)
                    .collect()
            };
            for i in 0..n {
                for j in i..n {
                    let xh: Vec<HyperDual64> = x
                        .iter()
                        .enumerate()
                        .map(|(k, &v)| {
                            HyperDual64::new(
                                v,
                                if k == i { 1.0 } else { 0.0 },
                                if k == j { 1.0 } else { 0.0 },
                                0.0,
                            )
                        })
                        .collect();
                    let hd = eval(&model, p, &xh, &mut sh);
                    let h = 1e-5 * (1.0 + x[i].abs());
                    let (mut xp, mut xm) = (x.clone(), x.clone());
                    xp[i] += h;
                    xm[i] -= h;
                    let (gp, gm) = (grad(&xp, j), grad(&xm, j));
                    for r in 0..hd.len() {
                        let fd = (gp[r] - gm[r]) / (2.0 * h);
                        let e = (hd[r].eps1eps2 - fd).abs() / (1.0 + hd[r].eps1eps2.abs());
                        assert!(
                            e < 1e-4,
                            "{name} {}: d2 out[{r}] / d {:?} d {:?}: hyper-dual {} vs difference {fd}",
                            piece.name,
                            piece.inputs[i],
                            piece.inputs[j],
                            hd[r].eps1eps2
                        );
                        if e > worst.0 {
                            worst = (e, piece.name.clone());
                        }
                    }
                }
            }
        }
        println!(
            "{name}: second derivatives, worst relative error {:.2e} ({})",
            worst.0, worst.1
        );
    }
}

#[test]
fn dependency_lists_are_exact() {
    // Each piece reads only its inputs: perturbing any entry of x, xdot, u outside a piece's
    // input list leaves its outputs unchanged bit for bit, and every listed input of a muscle,
    // activation or kinematic piece matters (no padding that would waste dual directions).
    // The skeleton piece lists every q, qd, qdd and a contact every coordinate from the root
    // (hilltop-body's dependencies); some have zero derivatives by physics (a sliding point
    // mass does not depend on y, flat ground not on pelvis_tx).
    let mut rng = Rng::new(9);
    for name in MODELS {
        let model = model(name);
        let mut s = model.scratch::<f64>();
        let (x, u) = random_state(&model, &mut rng);
        let n = model.n_states();
        let xdot: Vec<f64> = (0..n).map(|_| rng.range(-2.0, 2.0)).collect();
        for (p, piece) in model.pieces().iter().enumerate() {
            let mut base_in = vec![0.0; piece.inputs.len()];
            model.gather_inputs(p, &x, &xdot, &u, &mut base_in);
            let base = eval(&model, p, &base_in, &mut s);
            // full-vector perturbation of everything not listed
            let listed = |v: hilltop_model::Input| piece.inputs.contains(&v);
            let (mut x2, mut xdot2, mut u2) = (x.clone(), xdot.clone(), u.clone());
            for i in 0..n {
                if !listed(hilltop_model::Input::State(i)) {
                    x2[i] += 0.01;
                }
                if !listed(hilltop_model::Input::StateDot(i)) {
                    xdot2[i] += 0.5;
                }
            }
            for (i, v) in u2.iter_mut().enumerate() {
                if !listed(hilltop_model::Input::Control(i)) {
                    *v += 0.1;
                }
            }
            let mut in2 = vec![0.0; piece.inputs.len()];
            model.gather_inputs(p, &x2, &xdot2, &u2, &mut in2);
            assert_eq!(
                base_in, in2,
                "{name} {}: gathered inputs changed",
                piece.name
            );
            assert_eq!(base, eval(&model, p, &in2, &mut s), "{name} {}", piece.name);
            if matches!(
                piece.kind,
                hilltop_model::PieceKind::Skeleton | hilltop_model::PieceKind::Contact { .. }
            ) {
                continue;
            }
            // every listed input has a nonzero derivative on some output
            let mut sd = model.scratch::<Dual64>();
            for i in 0..base_in.len() {
                let xd: Vec<Dual64> = base_in
                    .iter()
                    .enumerate()
                    .map(|(k, &v)| Dual64::new(v, if k == i { 1.0 } else { 0.0 }))
                    .collect();
                let d = eval(&model, p, &xd, &mut sd);
                assert!(
                    d.iter().any(|v| v.eps != 0.0),
                    "{name} {}: input {:?} has no effect",
                    piece.name,
                    piece.inputs[i]
                );
            }
        }
    }
}

#[test]
fn static_size_second_order_duals_match_scalar_duals() {
    // The collocation builder differentiates pieces with static-size duals (Dual2SVec64<N>,
    // N up to 32). One Dual2SVec64<28> evaluation per piece (28 covers gait2d's 27-input
    // skeleton piece) must give the gradient of Dual64 sweeps and the Hessian of HyperDual64
    // sweeps.
    use nalgebra::{Const, U1};
    use num_dual::Dual2SVec64;
    const N: usize = 28;
    let mut rng = Rng::new(12);
    for name in MODELS {
        let model = model(name);
        let inputs = random_inputs(&model, &mut rng);
        let mut s2 = model.scratch::<Dual2SVec64<N>>();
        let mut sd = model.scratch::<Dual64>();
        let mut sh = model.scratch::<HyperDual64>();
        for (p, piece) in model.pieces().iter().enumerate() {
            let x = &inputs[p];
            let n = x.len();
            assert!(n <= N, "{name} {}: {n} inputs", piece.name);
            let x2: Vec<Dual2SVec64<N>> = x
                .iter()
                .enumerate()
                .map(|(k, &v)| Dual2SVec64::from_re(v).derivative(k))
                .collect();
            let out2 = eval(&model, p, &x2, &mut s2);
            for i in 0..n {
                let xd: Vec<Dual64> = x
                    .iter()
                    .enumerate()
                    .map(|(k, &v)| Dual64::new(v, if k == i { 1.0 } else { 0.0 }))
                    .collect();
                let od = eval(&model, p, &xd, &mut sd);
                for (r, o2) in out2.iter().enumerate() {
                    let g = o2.v1.unwrap_generic(U1, Const::<N>)[i];
                    assert!((g - od[r].eps).abs() <= 1e-12 * (1.0 + g.abs()));
                }
                for j in 0..n {
                    let xh: Vec<HyperDual64> = x
                        .iter()
                        .enumerate()
                        .map(|(k, &v)| {
                            let (a, b) = (k == i, k == j);
                            HyperDual64::new(v, a as u8 as f64, b as u8 as f64, 0.0)
                        })
                        .collect();
                    let oh = eval(&model, p, &xh, &mut sh);
                    for (r, o2) in out2.iter().enumerate() {
                        let h = o2.v2.unwrap_generic(Const::<N>, Const::<N>)[(i, j)];
                        assert!(
                            (h - oh[r].eps1eps2).abs() <= 1e-10 * (1.0 + h.abs()),
                            "{name} {}: H[{i},{j}] {h} vs {}",
                            piece.name,
                            oh[r].eps1eps2
                        );
                    }
                }
            }
        }
    }
}
