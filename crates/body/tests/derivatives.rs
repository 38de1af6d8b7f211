//! Finite-difference checks of the residual pieces collocation differentiates, on arm26 and
//! gait2d: the skeleton residual, each muscle's generalized force (with L_m and its velocity),
//! and each contact's generalized force. First derivatives by `DualSVec64` against central
//! differences; second derivatives of a weighted sum by `Dual2SVec64` against central
//! differences of the AD gradient. Blocks are seeded on their declared dependencies only, as a
//! collocation block would be, and a full-width seeding checks that nothing else is read.
#![allow(clippy::needless_range_loop)]

use hilltop_body::{Model, Scalar};
use nalgebra::{Const, U1};
use num_dual::{Dual2SVec64, DualSVec64};

fn load(name: &str) -> Model {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../../problems/models/{name}.toml"));
    Model::from_toml_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// A residual piece with inputs x and outputs y, generic over the scalar.
trait Block {
    fn n_in(&self) -> usize;
    fn n_out(&self) -> usize;
    fn eval<T: Scalar>(&self, x: &[T], y: &mut [T]);
}

fn eval_f64<B: Block>(b: &B, x: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; b.n_out()];
    b.eval(x, &mut y);
    y
}

fn jacobian_ad<const N: usize, B: Block>(b: &B, x: &[f64]) -> Vec<Vec<f64>> {
    assert_eq!(b.n_in(), N);
    let xd: Vec<DualSVec64<N>> = x
        .iter()
        .enumerate()
        .map(|(i, &v)| DualSVec64::<N>::from_re(v).derivative(i))
        .collect();
    let mut y = vec![DualSVec64::<N>::from_re(0.0); b.n_out()];
    b.eval(&xd, &mut y);
    y.iter()
        .map(|d| {
            d.eps
                .unwrap_generic(Const::<N>, U1)
                .iter()
                .copied()
                .collect()
        })
        .collect()
}

/// Central differences with one Richardson step, `(4 D(h/2) - D(h)) / 3` (error O(h^4)), so
/// stiff pieces (contact, smoothed over 1 mm) are checked without truncation noise.
fn richardson(f: &dyn Fn(&[f64]) -> Vec<f64>, x: &[f64], i: usize, h: f64) -> Vec<f64> {
    let mut xp = x.to_vec();
    let mut central = |h: f64| -> Vec<f64> {
        xp[i] = x[i] + h;
        let yp = f(&xp);
        xp[i] = x[i] - h;
        let ym = f(&xp);
        xp[i] = x[i];
        yp.iter()
            .zip(&ym)
            .map(|(a, b)| (a - b) / (2.0 * h))
            .collect()
    };
    let d1 = central(h);
    let d2 = central(h / 2.0);
    d1.iter()
        .zip(&d2)
        .map(|(a, b)| (4.0 * b - a) / 3.0)
        .collect()
}

fn jacobian_fd<B: Block>(b: &B, x: &[f64]) -> Vec<Vec<f64>> {
    let mut jac = vec![vec![0.0; x.len()]; b.n_out()];
    for i in 0..x.len() {
        let h = 1e-5 * (1.0 + x[i].abs());
        let d = richardson(&|x| eval_f64(b, x), x, i, h);
        for r in 0..b.n_out() {
            jac[r][i] = d[r];
        }
    }
    jac
}

/// Worst entry error |ad - fd| / max(1, |ad|), with its (row, column).
fn worst(ad: &[Vec<f64>], fd: &[Vec<f64>]) -> (f64, usize, usize) {
    let mut w = (0.0, 0, 0);
    for (r, (a, f)) in ad.iter().zip(fd).enumerate() {
        for (c, (x, y)) in a.iter().zip(f).enumerate() {
            let e = (x - y).abs() / x.abs().max(1.0);
            if e > w.0 {
                w = (e, r, c);
            }
        }
    }
    w
}

/// Hessian of sum_r lambda_r y_r by second-order duals, against central differences of the
/// first-order AD gradient.
fn hessian_check<const N: usize, B: Block>(
    b: &B,
    x: &[f64],
    lambda: &[f64],
) -> (f64, usize, usize) {
    let xd: Vec<Dual2SVec64<N>> = x
        .iter()
        .enumerate()
        .map(|(i, &v)| Dual2SVec64::<N>::from_re(v).derivative(i))
        .collect();
    let mut y = vec![Dual2SVec64::<N>::from_re(0.0); b.n_out()];
    b.eval(&xd, &mut y);
    let mut s = Dual2SVec64::<N>::from_re(0.0);
    for (yi, l) in y.iter().zip(lambda) {
        s += *yi * *l;
    }
    let h_ad = s.v2.unwrap_generic(Const::<N>, Const::<N>);
    let grad = |x: &[f64]| -> Vec<f64> {
        let j = jacobian_ad::<N, B>(b, x);
        (0..N)
            .map(|c| j.iter().zip(lambda).map(|(row, l)| row[c] * l).sum())
            .collect()
    };
    let mut fd = vec![vec![0.0; N]; N];
    for i in 0..N {
        let h = 1e-5 * (1.0 + x[i].abs());
        let d = richardson(&grad, x, i, h);
        for r in 0..N {
            fd[r][i] = d[r];
        }
    }
    let ad: Vec<Vec<f64>> = (0..N)
        .map(|r| (0..N).map(|c| h_ad[(r, c)]).collect())
        .collect();
    worst(&ad, &fd)
}

// ------------------------------------------------------------------------------------------
// The pieces.

/// Skeleton residual: x = [q, qd, qdd, u], y = RNEA - passive - actuators.
struct Skeleton<'a>(&'a Model);
impl Block for Skeleton<'_> {
    fn n_in(&self) -> usize {
        3 * self.0.nq() + self.0.actuators().len()
    }
    fn n_out(&self) -> usize {
        self.0.nq()
    }
    fn eval<T: Scalar>(&self, x: &[T], y: &mut [T]) {
        let n = self.0.nq();
        let mut ws = self.0.workspace::<T>();
        self.0.skeleton_residual(
            &mut ws,
            &x[..n],
            &x[n..2 * n],
            &x[2 * n..3 * n],
            &x[3 * n..],
            y,
        );
    }
}

/// One muscle: x = [q_deps, qd_deps, F], y = [r F on deps, L_m, L_m'].
struct MuscleBlock<'a> {
    model: &'a Model,
    m: usize,
    q0: Vec<f64>,
}
impl Block for MuscleBlock<'_> {
    fn n_in(&self) -> usize {
        2 * self.model.muscle_dependencies(self.m).len() + 1
    }
    fn n_out(&self) -> usize {
        self.model.muscle_dependencies(self.m).len() + 2
    }
    fn eval<T: Scalar>(&self, x: &[T], y: &mut [T]) {
        let deps = self.model.muscle_dependencies(self.m);
        let k = deps.len();
        let mut q: Vec<T> = self.q0.iter().map(|&v| T::from(v)).collect();
        let mut qd = vec![T::zero(); q.len()];
        for (i, &d) in deps.iter().enumerate() {
            q[d] = x[i];
            qd[d] = x[k + i];
        }
        let mut tau = vec![T::zero(); q.len()];
        self.model
            .muscle_generalized_force(self.m, &q, x[2 * k], &mut tau);
        for (i, &d) in deps.iter().enumerate() {
            y[i] = tau[d];
        }
        let (l, v) = self.model.muscle_length_velocity(self.m, &q, &qd);
        y[k] = l;
        y[k + 1] = v;
    }
}

/// One contact: x = [q_deps, qd_deps], y = [J^T f on deps, F_n, F_t].
struct ContactBlock<'a> {
    model: &'a Model,
    c: usize,
    q0: Vec<f64>,
}
impl Block for ContactBlock<'_> {
    fn n_in(&self) -> usize {
        2 * self.model.contact_dependencies(self.c).len()
    }
    fn n_out(&self) -> usize {
        self.model.contact_dependencies(self.c).len() + 2
    }
    fn eval<T: Scalar>(&self, x: &[T], y: &mut [T]) {
        let deps = self.model.contact_dependencies(self.c);
        let k = deps.len();
        let mut q: Vec<T> = self.q0.iter().map(|&v| T::from(v)).collect();
        let mut qd = vec![T::zero(); q.len()];
        for (i, &d) in deps.iter().enumerate() {
            q[d] = x[i];
            qd[d] = x[k + i];
        }
        let mut tau = vec![T::zero(); q.len()];
        self.model
            .contact_generalized_force(self.c, &q, &qd, &mut tau);
        for (i, &d) in deps.iter().enumerate() {
            y[i] = tau[d];
        }
        let f = self.model.contact_force(self.c, &q, &qd);
        y[k] = f.normal;
        y[k + 1] = f.friction;
    }
}

fn random_q(model: &Model, rng: &mut Rng) -> Vec<f64> {
    model
        .coordinates()
        .iter()
        .map(|c| rng.range(c.range[0].max(-1.0), c.range[1].min(1.0)))
        .collect()
}

const TOL: f64 = 1e-6;
const TOL_HESS: f64 = 1e-5;

macro_rules! dispatch {
    ($n:expr, $f:ident, $($args:expr),*) => {
        match $n {
            3 => $f::<3, _>($($args),*),
            5 => $f::<5, _>($($args),*),
            7 => $f::<7, _>($($args),*),
            12 => $f::<12, _>($($args),*),
            n => panic!("no dispatch for block size {n}"),
        }
    };
}

fn check_block<const N: usize, B: Block>(
    b: &B,
    x: &[f64],
    lambda: &[f64],
    what: &str,
) -> (f64, f64) {
    let (e1, r1, c1) = worst(&jacobian_ad::<N, B>(b, x), &jacobian_fd(b, x));
    assert!(e1 < TOL, "{what}: Jacobian entry ({r1}, {c1}) error {e1:e}");
    let (e2, r2, c2) = hessian_check::<N, B>(b, x, lambda);
    assert!(
        e2 < TOL_HESS,
        "{what}: Hessian entry ({r2}, {c2}) error {e2:e}"
    );
    (e1, e2)
}

#[test]
fn arm26_residual_pieces_pass_fd_checks() {
    let model = load("arm26");
    let mut rng = Rng(11);
    let mut worst_j: f64 = 0.0;
    let mut worst_h: f64 = 0.0;
    for _ in 0..10 {
        let q = random_q(&model, &mut rng);
        let mut x = q.clone();
        x.extend((0..2).map(|_| rng.range(-3.0, 3.0)).collect::<Vec<_>>());
        x.extend((0..2).map(|_| rng.range(-20.0, 20.0)).collect::<Vec<_>>());
        let lambda = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
        let (e1, e2) = check_block::<6, _>(&Skeleton(&model), &x, &lambda, "arm26 skeleton");
        worst_j = worst_j.max(e1);
        worst_h = worst_h.max(e2);
        for m in 0..model.muscles().len() {
            let b = MuscleBlock {
                model: &model,
                m,
                q0: q.clone(),
            };
            let deps = model.muscle_dependencies(m);
            let mut x: Vec<f64> = deps.iter().map(|&d| q[d]).collect();
            x.extend(deps.iter().map(|_| rng.range(-3.0, 3.0)));
            x.push(rng.range(0.0, 800.0));
            let lambda: Vec<f64> = (0..b.n_out()).map(|_| rng.range(-1.0, 1.0)).collect();
            let (e1, e2) = dispatch!(b.n_in(), check_block, &b, &x, &lambda, "arm26 muscle");
            worst_j = worst_j.max(e1);
            worst_h = worst_h.max(e2);
        }
    }
    eprintln!("arm26: worst Jacobian error {worst_j:e}, Hessian {worst_h:e}");
}

/// A gait2d state with contact c touching the ground at a penetration in [-2, 10] mm.
fn touching_state(model: &Model, c: usize, rng: &mut Rng) -> (Vec<f64>, Vec<f64>) {
    let mut q = random_q(model, rng);
    let ty = model.coordinate_index("pelvis_ty").unwrap();
    let tilt = model.coordinate_index("pelvis_tilt").unwrap();
    q[tilt] = rng.range(-0.3, 0.3);
    q[ty] = 0.9;
    let f = model.contact_force(c, &q, &vec![0.0; q.len()]);
    q[ty] += f.penetration - rng.range(-2e-3, 10e-3);
    let qd: Vec<f64> = (0..q.len()).map(|_| rng.range(-1.0, 1.0)).collect();
    (q, qd)
}

#[test]
fn gait2d_residual_pieces_pass_fd_checks() {
    let model = load("gait2d");
    let n = model.nq();
    let mut rng = Rng(23);
    let mut worst_j: f64 = 0.0;
    let mut worst_h: f64 = 0.0;
    for _ in 0..4 {
        let q = random_q(&model, &mut rng);
        let mut x = q.clone();
        x.extend((0..n).map(|_| rng.range(-3.0, 3.0)).collect::<Vec<_>>());
        x.extend((0..n).map(|_| rng.range(-20.0, 20.0)).collect::<Vec<_>>());
        let lambda: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
        let (e1, e2) = check_block::<27, _>(&Skeleton(&model), &x, &lambda, "gait2d skeleton");
        worst_j = worst_j.max(e1);
        worst_h = worst_h.max(e2);
        for m in 0..model.muscles().len() {
            let b = MuscleBlock {
                model: &model,
                m,
                q0: q.clone(),
            };
            let deps = model.muscle_dependencies(m);
            let mut x: Vec<f64> = deps.iter().map(|&d| q[d]).collect();
            x.extend(deps.iter().map(|_| rng.range(-3.0, 3.0)));
            x.push(rng.range(0.0, 3000.0));
            let lambda: Vec<f64> = (0..b.n_out()).map(|_| rng.range(-1.0, 1.0)).collect();
            let what = format!("gait2d muscle {}", model.muscles()[m].name);
            let (e1, e2) = dispatch!(b.n_in(), check_block, &b, &x, &lambda, &what);
            worst_j = worst_j.max(e1);
            worst_h = worst_h.max(e2);
        }
    }
    for c in 0..model.contacts().len() {
        for _ in 0..4 {
            let (q, qd) = touching_state(&model, c, &mut rng);
            let b = ContactBlock {
                model: &model,
                c,
                q0: q.clone(),
            };
            let deps = model.contact_dependencies(c);
            let x: Vec<f64> = deps
                .iter()
                .map(|&d| q[d])
                .chain(deps.iter().map(|&d| qd[d]))
                .collect();
            let lambda: Vec<f64> = (0..b.n_out()).map(|_| rng.range(-1e-3, 1e-3)).collect();
            let what = format!("gait2d contact {}", model.contacts()[c].name);
            let (e1, e2) = dispatch!(b.n_in(), check_block, &b, &x, &lambda, &what);
            worst_j = worst_j.max(e1);
            worst_h = worst_h.max(e2);
        }
    }
    eprintln!("gait2d: worst Jacobian error {worst_j:e}, Hessian {worst_h:e}");
}

/// Seeding every coordinate: muscle and contact pieces have exactly zero derivatives with
/// respect to, and write exactly zero into, coordinates outside their declared dependencies.
#[test]
fn pieces_read_and_write_only_their_dependencies() {
    let model = load("gait2d");
    let n = model.nq();
    let mut rng = Rng(5);
    let q = random_q(&model, &mut rng);
    let qd: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
    let seed = |v: &[f64], off: usize| -> Vec<DualSVec64<18>> {
        v.iter()
            .enumerate()
            .map(|(i, &x)| DualSVec64::<18>::from_re(x).derivative(off + i))
            .collect()
    };
    let (qs, qds) = (seed(&q, 0), seed(&qd, n));
    let grad = |d: &DualSVec64<18>| -> Vec<f64> {
        d.eps
            .unwrap_generic(Const::<18>, U1)
            .iter()
            .copied()
            .collect()
    };
    let mut tau = vec![DualSVec64::<18>::from_re(0.0); n];
    for m in 0..model.muscles().len() {
        let deps = model.muscle_dependencies(m);
        model.muscle_generalized_force(m, &qs, DualSVec64::from_re(500.0), &mut tau);
        let (l, v) = model.muscle_length_velocity(m, &qs, &qds);
        for k in 0..n {
            if !deps.contains(&k) {
                assert_eq!(tau[k].re, 0.0);
                assert!(grad(&tau[k]).iter().all(|&g| g == 0.0));
            }
        }
        for (k, (gl, gv)) in grad(&l).iter().zip(grad(&v)).enumerate() {
            let on = deps.contains(&(k % n));
            if !on {
                assert_eq!(
                    *gl,
                    0.0,
                    "{} L depends on input {k}",
                    model.muscles()[m].name
                );
                assert_eq!(
                    gv,
                    0.0,
                    "{} L' depends on input {k}",
                    model.muscles()[m].name
                );
            }
        }
    }
    for c in 0..model.contacts().len() {
        let deps = model.contact_dependencies(c);
        model.contact_generalized_force(c, &qs, &qds, &mut tau);
        for k in 0..n {
            for (i, g) in grad(&tau[k]).iter().enumerate() {
                if !deps.contains(&k) || !deps.contains(&(i % n)) {
                    assert_eq!(*g, 0.0, "contact {c}: d tau_{k} / d x_{i}");
                }
            }
        }
    }
    // Skeleton rows depend on their branch only.
    let mut ws = model.workspace::<DualSVec64<18>>();
    let zero = vec![DualSVec64::<18>::from_re(0.0); n];
    let mut out = vec![DualSVec64::<18>::from_re(0.0); n];
    model.skeleton_residual(&mut ws, &qs, &qds, &zero, &[], &mut out);
    for k in 0..n {
        let branch = model.skeleton_row_dependencies(k);
        for (i, g) in grad(&out[k]).iter().enumerate() {
            if !branch.contains(&(i % n)) {
                assert!(g.abs() < 1e-12, "skeleton row {k} reads input {i}: {g}");
            }
        }
    }
}

/// Through the model, the heel contact's generalized force and its Jacobian are continuous as
/// the foot is lowered through touchdown: the largest jump between neighbouring samples halves
/// when the sampling is refined twice.
#[test]
fn gait2d_contact_jacobian_is_continuous_across_touchdown() {
    let model = load("gait2d");
    let c = model
        .contacts()
        .iter()
        .position(|c| c.name == "heel_r")
        .unwrap();
    let mut rng = Rng(3);
    let (mut q, qd) = touching_state(&model, c, &mut rng);
    let ty = model.coordinate_index("pelvis_ty").unwrap();
    let f0 = model.contact_force(c, &q, &qd);
    q[ty] += f0.penetration; // touchdown at the grid centre
    let b = ContactBlock {
        model: &model,
        c,
        q0: q.clone(),
    };
    let deps = model.contact_dependencies(c).to_vec();
    let ity = deps.iter().position(|&d| d == ty).unwrap();
    let jumps = |n: usize| -> f64 {
        let mut prev: Option<Vec<Vec<f64>>> = None;
        let mut w: f64 = 0.0;
        for i in 0..=n {
            let mut x: Vec<f64> = deps
                .iter()
                .map(|&d| q[d])
                .chain(deps.iter().map(|&d| qd[d]))
                .collect();
            x[ity] += 5e-3 - 1e-2 * i as f64 / n as f64;
            let j = jacobian_ad::<12, _>(&b, &x);
            if let Some(p) = &prev {
                for (a, bb) in j.iter().zip(p) {
                    for (u, v) in a.iter().zip(bb) {
                        w = w.max((u - v).abs());
                    }
                }
            }
            prev = Some(j);
        }
        w
    };
    let (coarse, fine) = (jumps(1000), jumps(2000));
    assert!(coarse > 0.0);
    assert!(
        fine / coarse < 0.55,
        "Jacobian jump ratio {}",
        fine / coarse
    );
}
