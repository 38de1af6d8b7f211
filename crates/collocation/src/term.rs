//! Terms: the small differentiable pieces every residual, goal and constraint is made of.
//!
//! A [`Term`] maps a few inputs to a few outputs, generically over the scalar, so one piece of
//! code gives values (`f64`), Jacobians (first-order duals `DualSVec64<N>`) and Hessians
//! (second-order duals `Dual2SVec64<N>`). The transcription calls a term once per node; the
//! derivative directions are the term's *non-constant* inputs (plus the phase duration when it
//! is free), so the dual size stays small and static. The dual size is picked from a fixed set of
//! size classes ([`SIZE_CLASSES`], at most [`MAX_DIRECTIONS`]) when the NLP is built: a term with
//! 5 varying inputs is differentiated with `N = 5`, one with 7 with `N = 8`.
//!
//! Terms are type-erased behind [`TermSpec`], so models assembled at run time (muscles, bodies and
//! contact points read from a problem file) provide them as a plain list.

use std::fmt;
use std::sync::Arc;

use nalgebra::{Const, U1};
use num_dual::{Derivative, Dual2SVec64, DualNum, DualSVec64};

/// The scalar every term is generic over: `f64` or a static-size num-dual number over `f64`.
///
/// Blanket-implemented; write the bound as `T: Scalar` (equivalently
/// `T: DualNum<Primitive = f64> + Copy + 'static`; `'static` lets terms keep per-type scratch,
/// as hilltop-model's cached piece evaluation does).
pub trait Scalar: DualNum<Primitive = f64> + Copy + 'static {}
impl<T: DualNum<Primitive = f64> + Copy + 'static> Scalar for T {}

/// A small vector function `out = f(input; data)`, generic over the scalar.
///
/// `out` arrives zeroed (length [`Term::num_outputs`]); the term writes (or adds) its values.
/// `data` holds per-node constants supplied by the transcription (e.g. the tracked reference
/// value at that node); most terms ignore it. Keep [`Term::num_inputs`] small (at most
/// [`MAX_DIRECTIONS`] of them may vary): the cost of a Hessian grows with its square.
pub trait Term: Send + Sync + 'static {
    /// Number of inputs.
    fn num_inputs(&self) -> usize;
    /// Number of outputs.
    fn num_outputs(&self) -> usize;
    /// Evaluate. Must not allocate (it runs inside the solver's fill loop).
    fn eval<T: Scalar>(&self, input: &[T], data: &[f64], out: &mut [T]);
}

/// Largest number of derivative directions of one term evaluation (varying inputs, plus one
/// for a free duration).
pub const MAX_DIRECTIONS: usize = 32;

/// Static dual sizes a term evaluation is rounded up to.
pub const SIZE_CLASSES: [usize; 14] = [1, 2, 3, 4, 5, 6, 8, 10, 12, 16, 20, 24, 28, 32];

/// Smallest size class holding `ndir` directions.
pub fn size_class(ndir: usize) -> Option<usize> {
    SIZE_CLASSES.iter().copied().find(|&c| c >= ndir)
}

/// A term bound to the variables it reads and the rows it adds into (see [`crate::Var`]).
#[derive(Clone)]
pub struct TermSpec {
    /// Name used in diagnostics (derivative checker, evaluation errors).
    pub name: String,
    /// For dynamics terms: the residual row (model-local index) each output adds into.
    /// For goals and constraints: ignored (their outputs are their own rows or summed).
    pub rows: Vec<usize>,
    /// What each input reads.
    pub inputs: Vec<crate::Var>,
    /// Whether the outputs are affine in the inputs (zero Hessian; skipped in Hessian fills).
    pub linear: bool,
    pub(crate) term: Arc<dyn DynTerm>,
}

impl fmt::Debug for TermSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("TermSpec")
            .field("name", &self.name)
            .field("rows", &self.rows)
            .field("inputs", &self.inputs)
            .field("linear", &self.linear)
            .finish()
    }
}

impl TermSpec {
    /// Binds `term` to its inputs and (for dynamics) rows. Lengths are checked when the model
    /// or problem is validated.
    pub fn new(
        name: impl Into<String>,
        rows: Vec<usize>,
        inputs: Vec<crate::Var>,
        term: impl Term,
    ) -> Self {
        TermSpec {
            name: name.into(),
            rows,
            inputs,
            linear: false,
            term: Arc::new(term),
        }
    }

    /// Marks the term as affine in its inputs (its Hessian is skipped).
    pub fn linear(mut self) -> Self {
        self.linear = true;
        self
    }

    /// Number of inputs the term expects.
    pub fn num_inputs(&self) -> usize {
        self.term.num_inputs()
    }

    /// Number of outputs.
    pub fn num_outputs(&self) -> usize {
        self.term.num_outputs()
    }

    /// Plain evaluation (for tests and diagnostics).
    pub fn eval_f64(&self, input: &[f64], data: &[f64], out: &mut [f64]) {
        out.iter_mut().for_each(|o| *o = 0.0);
        self.term.eval_f64(input, data, out);
    }
}

/// Object-safe face of a [`Term`].
pub(crate) trait DynTerm: Send + Sync {
    fn num_inputs(&self) -> usize;
    fn num_outputs(&self) -> usize;
    fn eval_f64(&self, input: &[f64], data: &[f64], out: &mut [f64]);
    /// An evaluator for up to `ndir` directions (None if `ndir > MAX_DIRECTIONS`).
    fn evaluator(self: Arc<Self>, ndir: usize) -> Option<Box<dyn TermEvaluator>>;
}

impl<X: Term> DynTerm for X {
    fn num_inputs(&self) -> usize {
        Term::num_inputs(self)
    }
    fn num_outputs(&self) -> usize {
        Term::num_outputs(self)
    }
    fn eval_f64(&self, input: &[f64], data: &[f64], out: &mut [f64]) {
        self.eval(input, data, out)
    }
    fn evaluator(self: Arc<Self>, ndir: usize) -> Option<Box<dyn TermEvaluator>> {
        macro_rules! pick {
            ($($n:literal),*) => {
                match size_class(ndir)? {
                    $($n => Some(Box::new(SizedEvaluator::<X, $n>::new(self)) as Box<dyn TermEvaluator>),)*
                    _ => None,
                }
            };
        }
        pick!(1, 2, 3, 4, 5, 6, 8, 10, 12, 16, 20, 24, 28, 32)
    }
}

/// Where one term input comes from at one evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Src {
    /// A constant (not differentiated).
    Const(f64),
    /// Derivative direction `d` (its value is `dirs[d]`).
    Dir(u32),
    /// `dirs[d] * factor / dirs[t]`: a rate with a free duration `T = dirs[t]`.
    DirOverT { d: u32, t: u32, factor: f64 },
}

/// The inputs of one evaluation.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Plan<'a> {
    pub src: &'a [Src],
    pub dirs: &'a [f64],
    pub data: &'a [f64],
}

/// How outputs are reduced to the scalar whose derivatives are wanted:
/// `S = tau * sum_r weights[r] * g(out_r)`, `g(y) = y` or `y^2`, `tau = dirs[t]` or 1.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Combine<'a> {
    pub weights: &'a [f64],
    pub square: bool,
    pub duration_dir: Option<u32>,
}

/// A term specialized to one static dual size, with its own scratch (no allocation per call).
pub(crate) trait TermEvaluator: Send {
    /// Outputs at the plan's point.
    fn values(&mut self, plan: Plan<'_>, out: &mut [f64]);
    /// Outputs and their Jacobian w.r.t. the directions, row-major `m x ndir`.
    fn jacobian(&mut self, plan: Plan<'_>, out: &mut [f64], jac: &mut [f64]);
    /// The combined scalar and its gradient (length `ndir`).
    fn gradient(&mut self, plan: Plan<'_>, comb: Combine<'_>, grad: &mut [f64]) -> f64;
    /// The combined scalar, its gradient and full Hessian (`ndir x ndir`, row-major).
    fn hessian(
        &mut self,
        plan: Plan<'_>,
        comb: Combine<'_>,
        grad: &mut [f64],
        hess: &mut [f64],
    ) -> f64;
}

struct SizedEvaluator<X: Term, const N: usize> {
    term: Arc<X>,
    wf: Vec<f64>,
    w1: Vec<DualSVec64<N>>,
    o1: Vec<DualSVec64<N>>,
    w2: Vec<Dual2SVec64<N>>,
    o2: Vec<Dual2SVec64<N>>,
}

impl<X: Term, const N: usize> SizedEvaluator<X, N> {
    fn new(term: Arc<X>) -> Self {
        let (n, m) = (Term::num_inputs(&*term), Term::num_outputs(&*term));
        SizedEvaluator {
            term,
            wf: vec![0.0; n],
            w1: vec![DualSVec64::from_re(0.0); n],
            o1: vec![DualSVec64::from_re(0.0); m],
            w2: vec![Dual2SVec64::from_re(0.0); n],
            o2: vec![Dual2SVec64::from_re(0.0); m],
        }
    }
}

#[inline]
fn fill_inputs<T: Scalar>(plan: &Plan<'_>, seed: impl Fn(usize) -> T, w: &mut [T]) {
    for (wi, s) in w.iter_mut().zip(plan.src) {
        *wi = match *s {
            Src::Const(v) => T::from(v),
            Src::Dir(d) => seed(d as usize),
            Src::DirOverT { d, t, factor } => seed(d as usize) * factor / seed(t as usize),
        };
    }
}

#[inline]
fn combine<T: Scalar>(out: &[T], comb: &Combine<'_>, seed: impl Fn(usize) -> T) -> T {
    let mut s = T::zero();
    for (o, &w) in out.iter().zip(comb.weights) {
        if w != 0.0 {
            s += if comb.square { *o * *o * w } else { *o * w };
        }
    }
    match comb.duration_dir {
        Some(t) => s * seed(t as usize),
        None => s,
    }
}

impl<X: Term, const N: usize> TermEvaluator for SizedEvaluator<X, N> {
    fn values(&mut self, plan: Plan<'_>, out: &mut [f64]) {
        fill_inputs(&plan, |d| plan.dirs[d], &mut self.wf);
        out.iter_mut().for_each(|o| *o = 0.0);
        self.term.eval(&self.wf, plan.data, out);
    }

    fn jacobian(&mut self, plan: Plan<'_>, out: &mut [f64], jac: &mut [f64]) {
        let nd = plan.dirs.len();
        let seed = |d: usize| {
            DualSVec64::<N>::new(
                plan.dirs[d],
                Derivative::derivative_generic(Const::<N>, U1, d),
            )
        };
        fill_inputs(&plan, seed, &mut self.w1);
        self.o1
            .iter_mut()
            .for_each(|o| *o = DualSVec64::from_re(0.0));
        self.term.eval(&self.w1, plan.data, &mut self.o1);
        for (r, o) in self.o1.iter().enumerate() {
            out[r] = o.re;
            let row = &mut jac[r * nd..(r + 1) * nd];
            match &o.eps.0 {
                Some(e) => row.copy_from_slice(&e.as_slice()[..nd]),
                None => row.iter_mut().for_each(|v| *v = 0.0),
            }
        }
    }

    fn gradient(&mut self, plan: Plan<'_>, comb: Combine<'_>, grad: &mut [f64]) -> f64 {
        let nd = plan.dirs.len();
        let seed = |d: usize| {
            DualSVec64::<N>::new(
                plan.dirs[d],
                Derivative::derivative_generic(Const::<N>, U1, d),
            )
        };
        fill_inputs(&plan, seed, &mut self.w1);
        self.o1
            .iter_mut()
            .for_each(|o| *o = DualSVec64::from_re(0.0));
        self.term.eval(&self.w1, plan.data, &mut self.o1);
        let s = combine(&self.o1, &comb, seed);
        match &s.eps.0 {
            Some(e) => grad[..nd].copy_from_slice(&e.as_slice()[..nd]),
            None => grad[..nd].iter_mut().for_each(|v| *v = 0.0),
        }
        s.re
    }

    fn hessian(
        &mut self,
        plan: Plan<'_>,
        comb: Combine<'_>,
        grad: &mut [f64],
        hess: &mut [f64],
    ) -> f64 {
        let nd = plan.dirs.len();
        let seed = |d: usize| {
            Dual2SVec64::<N>::new(
                plan.dirs[d],
                Derivative::derivative_generic(U1, Const::<N>, d),
                Derivative::none(),
            )
        };
        fill_inputs(&plan, seed, &mut self.w2);
        self.o2
            .iter_mut()
            .for_each(|o| *o = Dual2SVec64::from_re(0.0));
        self.term.eval(&self.w2, plan.data, &mut self.o2);
        let s = combine(&self.o2, &comb, seed);
        match &s.v1.0 {
            Some(g) => {
                for d in 0..nd {
                    grad[d] = g[d];
                }
            }
            None => grad[..nd].iter_mut().for_each(|v| *v = 0.0),
        }
        match &s.v2.0 {
            Some(h) => {
                for i in 0..nd {
                    for j in 0..nd {
                        hess[i * nd + j] = h[(i, j)];
                    }
                }
            }
            None => hess[..nd * nd].iter_mut().for_each(|v| *v = 0.0),
        }
        s.re
    }
}

/// Affine term `out_r = sum_i a[r][i] * input_i + b[r]` (dense `a`, row-major).
#[derive(Clone, Debug, PartialEq)]
pub struct LinearTerm {
    n: usize,
    a: Vec<f64>,
    b: Vec<f64>,
}

impl LinearTerm {
    /// `a` is row-major `m x n` with `m = b.len()`.
    pub fn new(n: usize, a: Vec<f64>, b: Vec<f64>) -> Self {
        assert_eq!(a.len(), n * b.len(), "LinearTerm: a must be m x n");
        LinearTerm { n, a, b }
    }
}

impl Term for LinearTerm {
    fn num_inputs(&self) -> usize {
        self.n
    }
    fn num_outputs(&self) -> usize {
        self.b.len()
    }
    fn eval<T: Scalar>(&self, input: &[T], _data: &[f64], out: &mut [T]) {
        for (r, o) in out.iter_mut().enumerate() {
            let mut s = T::from(self.b[r]);
            for (i, x) in input.iter().enumerate() {
                let c = self.a[r * self.n + i];
                if c != 0.0 {
                    s += *x * c;
                }
            }
            *o = s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Cubic;
    impl Term for Cubic {
        fn num_inputs(&self) -> usize {
            3
        }
        fn num_outputs(&self) -> usize {
            2
        }
        fn eval<T: Scalar>(&self, x: &[T], data: &[f64], out: &mut [T]) {
            out[0] = x[0] * x[1] * x[2] + data[0];
            out[1] = x[0].sin() * x[2] * x[2];
        }
    }

    #[test]
    fn evaluators_match_closed_form() {
        let t: Arc<dyn DynTerm> = Arc::new(Cubic);
        // x0 = 0.3 (dir 0), x1 = 2.0 constant, x2 = 0.7 (dir 1).
        let src = [Src::Dir(0), Src::Const(2.0), Src::Dir(1)];
        let dirs = [0.3, 0.7];
        let data = [1.5];
        let plan = Plan {
            src: &src,
            dirs: &dirs,
            data: &data,
        };
        for nd in [2usize, 5, 32] {
            let mut ev = t.clone().evaluator(nd).unwrap();
            let (mut out, mut jac) = ([0.0; 2], [0.0; 4]);
            ev.jacobian(plan, &mut out, &mut jac);
            let (x0, x1, x2) = (0.3f64, 2.0, 0.7);
            assert!((out[0] - (x0 * x1 * x2 + 1.5)).abs() < 1e-15);
            // d out0 / d(x0, x2) = (x1 x2, x0 x1); d out1 = (cos x0 x2^2, 2 sin x0 x2).
            let want = [x1 * x2, x0 * x1, x0.cos() * x2 * x2, 2.0 * x0.sin() * x2];
            for (a, b) in jac.iter().zip(want) {
                assert!((a - b).abs() < 1e-14, "{a} vs {b}");
            }
            // S = 2 out0 + 3 out1; Hessian in (x0, x2).
            let w = [2.0, 3.0];
            let comb = Combine {
                weights: &w,
                square: false,
                duration_dir: None,
            };
            let (mut g, mut h) = ([0.0; 2], [0.0; 4]);
            let s = ev.hessian(plan, comb, &mut g, &mut h);
            assert!((s - (2.0 * out[0] + 3.0 * out[1])).abs() < 1e-14);
            let hw = [
                -3.0 * x0.sin() * x2 * x2,
                2.0 * x1 + 6.0 * x0.cos() * x2,
                2.0 * x1 + 6.0 * x0.cos() * x2,
                6.0 * x0.sin(),
            ];
            for (a, b) in h.iter().zip(hw) {
                assert!((a - b).abs() < 1e-13, "{a} vs {b}");
            }
            let mut g1 = [0.0; 2];
            let s1 = ev.gradient(plan, comb, &mut g1);
            assert!((s1 - s).abs() < 1e-15);
            assert!((g1[0] - g[0]).abs() < 1e-14 && (g1[1] - g[1]).abs() < 1e-14);
        }
        assert!(t.evaluator(33).is_none());
    }

    #[test]
    fn duration_scaling_and_squares() {
        // out = x / T with x = dirs[0] * 1 / dirs[1]; S = T * out^2 = x^2 / T.
        struct Id;
        impl Term for Id {
            fn num_inputs(&self) -> usize {
                1
            }
            fn num_outputs(&self) -> usize {
                1
            }
            fn eval<T: Scalar>(&self, x: &[T], _: &[f64], out: &mut [T]) {
                out[0] = x[0];
            }
        }
        let t: Arc<dyn DynTerm> = Arc::new(Id);
        let mut ev = t.evaluator(2).unwrap();
        let src = [Src::DirOverT {
            d: 0,
            t: 1,
            factor: 1.0,
        }];
        let (x, tt) = (0.4, 2.0);
        let dirs = [x, tt];
        let plan = Plan {
            src: &src,
            dirs: &dirs,
            data: &[],
        };
        let comb = Combine {
            weights: &[1.0],
            square: true,
            duration_dir: Some(1),
        };
        let (mut g, mut h) = ([0.0; 2], [0.0; 4]);
        let s = ev.hessian(plan, comb, &mut g, &mut h);
        assert!((s - x * x / tt).abs() < 1e-15);
        let want_g = [2.0 * x / tt, -x * x / (tt * tt)];
        let want_h = [
            2.0 / tt,
            -2.0 * x / (tt * tt),
            -2.0 * x / (tt * tt),
            2.0 * x * x / tt.powi(3),
        ];
        for (a, b) in g.iter().zip(want_g) {
            assert!((a - b).abs() < 1e-14);
        }
        for (a, b) in h.iter().zip(want_h) {
            assert!((a - b).abs() < 1e-14);
        }
    }
}
