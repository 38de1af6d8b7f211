//! [`Ipopt::solve`]: the NLP's patterns as IPOPT triplets, the callbacks, the options.

use std::any::Any;
use std::ffi::{CString, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Mutex;
use std::time::Instant;

use hilltop_sqp::{CscPattern, Nlp};

use crate::ffi::{self, Bool, FALSE, Index, Number, TRUE};
use crate::{
    CallStats, EvalStats, Ipopt, IpoptError, IpoptSettings, IpoptSolution, IpoptStatus,
    IterationInfo,
};

/// Serializes solves process-wide (every `Ipopt` of the same library shares IPOPT's and MUMPS's
/// static state).
static SOLVE_LOCK: Mutex<()> = Mutex::new(());

/// Hilltop bounds at or beyond this magnitude are infinite.
const HILLTOP_INFINITY: f64 = 1e20;
/// What an infinite bound becomes for IPOPT (beyond its `nlp_*_bound_inf` = 1e19).
const IPOPT_INFINITY: f64 = 2e19;

fn ipopt_bound(v: f64) -> f64 {
    if v >= HILLTOP_INFINITY {
        IPOPT_INFINITY
    } else if v <= -HILLTOP_INFINITY {
        -IPOPT_INFINITY
    } else {
        v
    }
}

fn to_index(v: usize, what: &str) -> Result<Index, IpoptError> {
    Index::try_from(v)
        .map_err(|_| IpoptError::Problem(format!("{what} = {v} does not fit IPOPT's int indices")))
}

fn check_pattern(p: &CscPattern, rows: usize, cols: usize, what: &str) -> Result<(), IpoptError> {
    p.check()
        .map_err(|e| IpoptError::Problem(format!("{what} pattern: {e}")))?;
    if p.nrows != rows || p.ncols != cols {
        return Err(IpoptError::Problem(format!(
            "{what} pattern is {} x {}, expected {rows} x {cols}",
            p.nrows, p.ncols
        )));
    }
    Ok(())
}

/// `(rows, cols)` triplets of a CSC pattern, in storage order.
fn triplets(p: &CscPattern) -> (Vec<Index>, Vec<Index>) {
    let mut rows = Vec::with_capacity(p.nnz());
    let mut cols = Vec::with_capacity(p.nnz());
    for j in 0..p.ncols {
        for &r in &p.rowval[p.colptr[j]..p.colptr[j + 1]] {
            // In range: checked by `to_index` on the dimensions before.
            rows.push(r as Index);
            cols.push(j as Index);
        }
    }
    (rows, cols)
}

#[derive(Clone, Copy)]
enum Callback {
    Objective,
    Gradient,
    Constraints,
    Jacobian,
    Hessian,
    Intermediate,
}

impl Callback {
    fn name(self) -> &'static str {
        match self {
            Callback::Objective => "objective",
            Callback::Gradient => "gradient",
            Callback::Constraints => "constraints",
            Callback::Jacobian => "jacobian",
            Callback::Hessian => "hessian",
            Callback::Intermediate => "intermediate",
        }
    }
}

/// Everything the callbacks see, behind IPOPT's `user_data` pointer.
struct State<'a, N: ?Sized> {
    nlp: &'a mut N,
    jac_rows: Vec<Index>,
    jac_cols: Vec<Index>,
    /// Lower triangle for IPOPT: Hilltop's upper-triangle `(i, j)` as `(j, i)`.
    hess_rows: Vec<Index>,
    hess_cols: Vec<Index>,
    stats: EvalStats,
    last: Option<IterationInfo>,
    restoration_iterations: usize,
    panic: Option<(&'static str, String)>,
}

fn panic_message(p: &(dyn Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "(non-string panic payload)".into()
    }
}

/// Runs `f` on the state behind `user`, timing it and catching panics; `Some(true)` from `f` is
/// success, `Some(false)` an evaluation error, `None` a structure query (not counted).
///
/// # Safety
/// `user` must be the `*mut State<N>` this module passed to `IpoptSolve`, which is alive and not
/// otherwise borrowed while IPOPT runs (IPOPT calls back on the solving thread, one callback at
/// a time).
unsafe fn callback<N: Nlp + ?Sized>(
    user: *mut c_void,
    which: Callback,
    f: impl FnOnce(&mut State<'_, N>) -> Option<bool>,
) -> Bool {
    // SAFETY: guaranteed by the caller (see above).
    let st = unsafe { &mut *user.cast::<State<'_, N>>() };
    if st.panic.is_some() {
        return FALSE;
    }
    let t0 = Instant::now();
    let r = catch_unwind(AssertUnwindSafe(|| f(&mut *st)));
    let dt = t0.elapsed();
    let stats: Option<&mut CallStats> = match which {
        Callback::Objective => Some(&mut st.stats.objective),
        Callback::Gradient => Some(&mut st.stats.gradient),
        Callback::Constraints => Some(&mut st.stats.constraints),
        Callback::Jacobian => Some(&mut st.stats.jacobian),
        Callback::Hessian => Some(&mut st.stats.hessian),
        Callback::Intermediate => None,
    };
    match r {
        Ok(None) => TRUE,
        Ok(Some(ok)) => {
            if let Some(s) = stats {
                s.calls += 1;
                s.time += dt;
                s.failures += usize::from(!ok);
            }
            if ok { TRUE } else { FALSE }
        }
        Err(p) => {
            st.panic = Some((which.name(), panic_message(p.as_ref())));
            FALSE
        }
    }
}

/// A slice from IPOPT's pointer and length (empty for length 0, where IPOPT may pass NULL).
///
/// # Safety
/// For `len > 0`, `p` must point to `len` initialized numbers valid for the returned lifetime.
unsafe fn slice<'a, T>(p: *const T, len: usize) -> &'a [T] {
    if len == 0 || p.is_null() {
        &[]
    } else {
        // SAFETY: guaranteed by the caller.
        unsafe { std::slice::from_raw_parts(p, len) }
    }
}

/// Mutable counterpart of [`slice`].
///
/// # Safety
/// For `len > 0`, `p` must point to `len` numbers, writable and not aliased for the lifetime.
unsafe fn slice_mut<'a, T>(p: *mut T, len: usize) -> &'a mut [T] {
    if len == 0 || p.is_null() {
        &mut []
    } else {
        // SAFETY: guaranteed by the caller.
        unsafe { std::slice::from_raw_parts_mut(p, len) }
    }
}

unsafe extern "C" fn eval_f<N: Nlp + ?Sized>(
    n: Index,
    x: *mut Number,
    _new_x: Bool,
    obj: *mut Number,
    user: *mut c_void,
) -> Bool {
    // SAFETY: `user` is our state (see `callback`); IPOPT passes x of length n and a writable
    // obj_value.
    unsafe {
        callback::<N>(user, Callback::Objective, |st| {
            let x = slice(x, n as usize);
            Some(match st.nlp.objective(x) {
                Ok(v) => {
                    *obj = v;
                    true
                }
                Err(_) => false,
            })
        })
    }
}

unsafe extern "C" fn eval_grad_f<N: Nlp + ?Sized>(
    n: Index,
    x: *mut Number,
    _new_x: Bool,
    grad: *mut Number,
    user: *mut c_void,
) -> Bool {
    // SAFETY: `user` is our state; x and grad_f have length n (IPOPT's contract).
    unsafe {
        callback::<N>(user, Callback::Gradient, |st| {
            let (x, g) = (slice(x, n as usize), slice_mut(grad, n as usize));
            Some(st.nlp.gradient(x, g).is_ok())
        })
    }
}

unsafe extern "C" fn eval_g<N: Nlp + ?Sized>(
    n: Index,
    x: *mut Number,
    _new_x: Bool,
    m: Index,
    g: *mut Number,
    user: *mut c_void,
) -> Bool {
    // SAFETY: `user` is our state; x has length n and g length m (IPOPT's contract).
    unsafe {
        callback::<N>(user, Callback::Constraints, |st| {
            let (x, g) = (slice(x, n as usize), slice_mut(g, m as usize));
            Some(st.nlp.constraints(x, g).is_ok())
        })
    }
}

#[allow(clippy::too_many_arguments)]
unsafe extern "C" fn eval_jac_g<N: Nlp + ?Sized>(
    n: Index,
    x: *mut Number,
    _new_x: Bool,
    _m: Index,
    nele: Index,
    i_row: *mut Index,
    j_col: *mut Index,
    values: *mut Number,
    user: *mut c_void,
) -> Bool {
    // SAFETY: `user` is our state. With values == NULL IPOPT asks for the structure and passes
    // iRow/jCol of length nele_jac (= the length we gave it); otherwise x has length n and
    // values length nele_jac.
    unsafe {
        callback::<N>(user, Callback::Jacobian, |st| {
            let k = nele as usize;
            if values.is_null() {
                slice_mut(i_row, k).copy_from_slice(&st.jac_rows);
                slice_mut(j_col, k).copy_from_slice(&st.jac_cols);
                None
            } else {
                let (x, v) = (slice(x, n as usize), slice_mut(values, k));
                Some(st.nlp.jacobian_values(x, v).is_ok())
            }
        })
    }
}

#[allow(clippy::too_many_arguments)]
unsafe extern "C" fn eval_h<N: Nlp + ?Sized>(
    n: Index,
    x: *mut Number,
    _new_x: Bool,
    obj_factor: Number,
    m: Index,
    lambda: *mut Number,
    _new_lambda: Bool,
    nele: Index,
    i_row: *mut Index,
    j_col: *mut Index,
    values: *mut Number,
    user: *mut c_void,
) -> Bool {
    // SAFETY: `user` is our state. With values == NULL IPOPT asks for the structure (iRow/jCol
    // of length nele_hess); otherwise x has length n, lambda length m, values length nele_hess.
    unsafe {
        callback::<N>(user, Callback::Hessian, |st| {
            let k = nele as usize;
            if values.is_null() {
                slice_mut(i_row, k).copy_from_slice(&st.hess_rows);
                slice_mut(j_col, k).copy_from_slice(&st.hess_cols);
                None
            } else {
                let x = slice(x, n as usize);
                let lambda = slice(lambda, m as usize);
                let v = slice_mut(values, k);
                // Same Lagrangian sign in both: sigma = obj_factor, lambda as given.
                Some(st.nlp.hessian_values(x, obj_factor, lambda, v).is_ok())
            }
        })
    }
}

#[allow(clippy::too_many_arguments)]
unsafe extern "C" fn intermediate<N: Nlp + ?Sized>(
    alg_mod: Index,
    iter_count: Index,
    obj_value: Number,
    inf_pr: Number,
    inf_du: Number,
    mu: Number,
    _d_norm: Number,
    _regularization_size: Number,
    _alpha_du: Number,
    alpha_pr: Number,
    ls_trials: Index,
    user: *mut c_void,
) -> Bool {
    // SAFETY: `user` is our state; no pointers besides it.
    unsafe {
        callback::<N>(user, Callback::Intermediate, |st| {
            let restoration = alg_mod == 1;
            if restoration && iter_count > 0 {
                st.restoration_iterations += 1;
            }
            st.last = Some(IterationInfo {
                iteration: iter_count.max(0) as usize,
                restoration,
                objective: obj_value,
                inf_pr,
                inf_du,
                mu,
                alpha_pr,
                ls_trials: ls_trials.max(0) as usize,
            });
            None
        })
    }
}

/// Frees the IPOPT problem on every exit path.
struct ProblemGuard<'a> {
    api: &'a ffi::Api,
    problem: ffi::Problem,
}

impl Drop for ProblemGuard<'_> {
    fn drop(&mut self) {
        // SAFETY: `problem` came from CreateIpoptProblem (non-NULL) and is freed once, here.
        unsafe { (self.api.free)(self.problem) }
    }
}

impl ProblemGuard<'_> {
    fn c_string(s: &str, name: &str) -> Result<CString, IpoptError> {
        CString::new(s).map_err(|_| IpoptError::OptionRejected {
            name: name.into(),
            value: s.into(),
        })
    }

    fn str_option(&self, name: &str, value: &str) -> Result<(), IpoptError> {
        let (k, v) = (Self::c_string(name, name)?, Self::c_string(value, name)?);
        // SAFETY: live problem; NUL-terminated strings that IPOPT only reads (copies) during
        // the call, despite the non-const `char*` of the header.
        let ok = unsafe {
            (self.api.add_str)(self.problem, k.as_ptr().cast_mut(), v.as_ptr().cast_mut())
        };
        Self::accepted(ok, name, value)
    }

    fn num_option(&self, name: &str, value: f64) -> Result<(), IpoptError> {
        let k = Self::c_string(name, name)?;
        // SAFETY: live problem; NUL-terminated keyword only read during the call.
        let ok = unsafe { (self.api.add_num)(self.problem, k.as_ptr().cast_mut(), value) };
        Self::accepted(ok, name, &value.to_string())
    }

    fn int_option(&self, name: &str, value: i32) -> Result<(), IpoptError> {
        let k = Self::c_string(name, name)?;
        // SAFETY: live problem; NUL-terminated keyword only read during the call.
        let ok = unsafe { (self.api.add_int)(self.problem, k.as_ptr().cast_mut(), value as c_int) };
        Self::accepted(ok, name, &value.to_string())
    }

    fn accepted(ok: Bool, name: &str, value: &str) -> Result<(), IpoptError> {
        if ok == FALSE {
            Err(IpoptError::OptionRejected {
                name: name.into(),
                value: value.into(),
            })
        } else {
            Ok(())
        }
    }

    fn options(&self, s: &IpoptSettings) -> Result<(), IpoptError> {
        self.int_option("print_level", s.print_level)?;
        if s.print_level == 0 {
            // Suppresses the banner IPOPT prints to stdout on every solve.
            self.str_option("sb", "yes")?;
        }
        self.num_option("tol", s.tol)?;
        // Validated to fit an i32.
        self.int_option("max_iter", s.max_iter as i32)?;
        if let Some(t) = s.max_cpu_time {
            self.num_option("max_cpu_time", t)?;
        }
        self.str_option("mu_strategy", &s.mu_strategy)?;
        self.str_option("linear_solver", &s.linear_solver)?;
        if let Some(path) = &s.output_file {
            // Validated to be UTF-8.
            let text = path.to_string_lossy();
            let c = Self::c_string(&text, "output_file")?;
            // SAFETY: live problem; NUL-terminated file name only read during the call.
            let ok = unsafe {
                (self.api.open_output_file)(
                    self.problem,
                    c.as_ptr().cast_mut(),
                    s.output_file_print_level as c_int,
                )
            };
            if ok == FALSE {
                return Err(IpoptError::OutputFile(text.into_owned()));
            }
        }
        for (k, v) in &s.extra_str {
            self.str_option(k, v)?;
        }
        for (k, &v) in &s.extra_num {
            self.num_option(k, v)?;
        }
        for (k, &v) in &s.extra_int {
            self.int_option(k, v)?;
        }
        Ok(())
    }
}

impl Ipopt {
    /// Solves `nlp` from `x0` (length `n`, finite) with IPOPT. `Err` only for inputs IPOPT cannot
    /// be given (settings, dimensions, patterns, a rejected option) or a panicking callback; how
    /// the solve ended is the solution's `status`. Concurrent calls wait for each other.
    pub fn solve<N: Nlp + ?Sized>(
        &self,
        nlp: &mut N,
        x0: &[f64],
        settings: &IpoptSettings,
    ) -> Result<IpoptSolution, IpoptError> {
        settings.validate()?;
        let (n, m) = (nlp.num_variables(), nlp.num_constraints());
        if x0.len() != n {
            return Err(IpoptError::Problem(format!(
                "start point has length {}, the NLP has {n} variables",
                x0.len()
            )));
        }
        if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
            return Err(IpoptError::Problem(format!(
                "start point entry {} ({}) is not finite",
                nlp.variable_name(i),
                x0[i]
            )));
        }
        let jac = nlp.jacobian_pattern();
        check_pattern(&jac, m, n, "Jacobian")?;
        let hess = nlp.hessian_pattern();
        check_pattern(&hess, n, n, "Hessian")?;
        for j in 0..n {
            if let Some(&r) = hess.rowval[hess.colptr[j]..hess.colptr[j + 1]]
                .iter()
                .find(|&&r| r > j)
            {
                return Err(IpoptError::Problem(format!(
                    "Hessian pattern entry ({r}, {j}) is below the diagonal; expected the upper triangle"
                )));
            }
        }
        let (n_i, m_i) = (to_index(n, "n")?, to_index(m, "m")?);
        let nnz_jac = to_index(jac.nnz(), "Jacobian nonzeros")?;
        let nnz_hess = to_index(hess.nnz(), "Hessian nonzeros")?;
        let (mut xl, mut xu) = (vec![0.0; n], vec![0.0; n]);
        nlp.variable_bounds(&mut xl, &mut xu);
        let (mut gl, mut gu) = (vec![0.0; m], vec![0.0; m]);
        nlp.constraint_bounds(&mut gl, &mut gu);
        for (what, lo, hi, name) in [
            ("variable", &xl, &xu, true),
            ("constraint", &gl, &gu, false),
        ] {
            if let Some(i) = (0..lo.len()).find(|&i| lo[i].is_nan() || hi[i].is_nan()) {
                let label = if name {
                    nlp.variable_name(i)
                } else {
                    nlp.constraint_name(i)
                };
                return Err(IpoptError::Problem(format!(
                    "{what} {label} has a NaN bound"
                )));
            }
        }
        for v in xl
            .iter_mut()
            .chain(xu.iter_mut())
            .chain(gl.iter_mut())
            .chain(gu.iter_mut())
        {
            *v = ipopt_bound(*v);
        }
        let (jac_rows, jac_cols) = triplets(&jac);
        // Upper (i <= j) CSC -> IPOPT's lower triangle: swap row and column.
        let (hess_cols, hess_rows) = triplets(&hess);

        let _serial = SOLVE_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        // SAFETY: the bound arrays have lengths n and m as declared (IPOPT copies them); the
        // callbacks are the functions of this module for this `N`, matching the header's types.
        let problem = unsafe {
            (self.api.create)(
                n_i,
                xl.as_mut_ptr(),
                xu.as_mut_ptr(),
                m_i,
                gl.as_mut_ptr(),
                gu.as_mut_ptr(),
                nnz_jac,
                nnz_hess,
                0,
                eval_f::<N>,
                eval_g::<N>,
                eval_grad_f::<N>,
                eval_jac_g::<N>,
                eval_h::<N>,
            )
        };
        if problem.is_null() {
            return Err(IpoptError::Create);
        }
        let guard = ProblemGuard {
            api: &self.api,
            problem,
        };
        guard.options(settings)?;
        // SAFETY: live problem; `intermediate::<N>` has the header's Intermediate_CB type.
        unsafe { (self.api.set_intermediate)(problem, Some(intermediate::<N>)) };

        let mut state = State {
            nlp,
            jac_rows,
            jac_cols,
            hess_rows,
            hess_cols,
            stats: EvalStats::default(),
            last: None,
            restoration_iterations: 0,
            panic: None,
        };
        let mut x = x0.to_vec();
        let mut g = vec![0.0; m];
        let mut lambda = vec![0.0; m];
        let mut zl = vec![0.0; n];
        let mut zu = vec![0.0; n];
        let mut obj = f64::NAN;
        let t0 = Instant::now();
        // SAFETY: live problem; x, g, mult_g, mult_x_L, mult_x_U have lengths n, m, m, n, n;
        // `state` outlives the call and is only reached through `user_data` meanwhile.
        let code = unsafe {
            (self.api.solve)(
                problem,
                x.as_mut_ptr(),
                g.as_mut_ptr(),
                &mut obj,
                lambda.as_mut_ptr(),
                zl.as_mut_ptr(),
                zu.as_mut_ptr(),
                (&raw mut state).cast::<c_void>(),
            )
        };
        let wall_time = t0.elapsed();
        drop(guard);
        if let Some((callback, message)) = state.panic {
            return Err(IpoptError::CallbackPanic { callback, message });
        }
        Ok(IpoptSolution {
            status: IpoptStatus::from_code(code),
            iterations: state.last.map_or(0, |l| l.iteration),
            restoration_iterations: state.restoration_iterations,
            objective: obj,
            x,
            constraints: g,
            lambda,
            bound_lower: zl,
            bound_upper: zu,
            last_iteration: state.last,
            wall_time,
            eval: state.stats,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn infinite_bounds_map_beyond_ipopts_infinity() {
        assert_eq!(ipopt_bound(f64::INFINITY), 2e19);
        assert_eq!(ipopt_bound(f64::NEG_INFINITY), -2e19);
        assert_eq!(ipopt_bound(1e20), 2e19);
        assert_eq!(ipopt_bound(-3e25), -2e19);
        assert_eq!(ipopt_bound(9.9e19), 9.9e19);
        assert_eq!(ipopt_bound(-0.5), -0.5);
    }

    #[test]
    fn upper_triangle_becomes_lower_triplets() {
        // Upper triangle of a 3 x 3 pattern: (0,0), (0,1), (1,1), (0,2), (2,2).
        let p = CscPattern::from_entries(3, 3, &[(0, 0), (0, 1), (1, 1), (0, 2), (2, 2)]);
        let (cols, rows) = triplets(&p);
        let pairs: Vec<(Index, Index)> = rows.iter().copied().zip(cols.iter().copied()).collect();
        assert_eq!(pairs, vec![(0, 0), (1, 0), (1, 1), (2, 0), (2, 2)]);
        assert!(pairs.iter().all(|&(r, c)| r >= c));
    }
}
