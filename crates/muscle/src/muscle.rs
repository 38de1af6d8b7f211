//! A muscle: parameters plus formalism, with the collocation residuals and forward helpers.

use serde::{Deserialize, Serialize};

use crate::{
    ActivationScaling, ForceLengthModel, ForceVelocityModel, MuscleError, MuscleModel,
    MuscleParams, PecModel, Scalar, SecModel, activation, c, energetics, force_length,
    force_velocity, pec, pennation, sec,
};

/// One Hill muscle: numbers ([`MuscleParams`]) and formalism choices ([`MuscleModel`]).
///
/// State convention: activation `a` [-], normalized CC length `l = L_CC / L_o` [-] and its rate
/// `l_dot` [1/s]; the muscle-tendon (origin-to-insertion) length `lm` = `L_m` [m] and its rate
/// `lm_dot` [m/s] come from the skeleton. `L_o` is always `params.l_opt`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(
    default,
    deny_unknown_fields,
    bound(
        serialize = "T: Serialize",
        deserialize = "T: Scalar + Deserialize<'de>"
    )
)]
pub struct Muscle<T = f64> {
    /// Numeric parameters.
    pub params: MuscleParams<T>,
    /// Formalism choices.
    pub model: MuscleModel,
}

impl<T: Scalar> Default for Muscle<T> {
    fn default() -> Self {
        Muscle {
            params: MuscleParams::default(),
            model: MuscleModel::default(),
        }
    }
}

impl Muscle<f64> {
    /// Lift the parameters to the scalar `U` (see [`MuscleParams::cast`]).
    pub fn cast<U: Scalar>(&self) -> Muscle<U> {
        Muscle {
            params: self.params.cast(),
            model: self.model,
        }
    }
}

impl<T: Scalar> Muscle<T> {
    /// A validated muscle.
    pub fn new(params: MuscleParams<T>, model: MuscleModel) -> Result<Self, MuscleError> {
        let m = Muscle { params, model };
        m.validate()?;
        Ok(m)
    }

    /// Validate parameters and model.
    pub fn validate(&self) -> Result<(), MuscleError> {
        self.params.validate()?;
        self.model.validate()
    }

    // ---------------------------------------------------------------- activation (Eqs. 11-15, 40)

    /// Eq. 11: `da/dt` [1/s] for activation `a` and excitation `u`.
    pub fn activation_derivative(&self, a: T, u: T) -> T {
        let (t1, t2) = self.params.time_constants();
        activation::derivative(a, u, t1, t2)
    }

    /// Eq. 40, the implicit activation residual: `a_dot - (u - a)(c_1 u + c_2)` [1/s].
    pub fn activation_residual(&self, a: T, a_dot: T, u: T) -> T {
        a_dot - self.activation_derivative(a, u)
    }

    // --------------------------------------------------------------------------- CC (Eqs. 16-30)

    /// Optimal-length ratio `L_o(a) / L_o` (Eq. 21 if enabled, else 1).
    pub fn optimal_length_factor(&self, a: T) -> T {
        if self.model.optimal_length_depends_on_activation {
            force_length::optimal_length_factor(a, self.params.gamma)
        } else {
            c(1.0)
        }
    }

    /// Force-length factor at normalized CC length `l` (Eqs. 18-21).
    pub fn force_length(&self, a: T, l: T) -> T {
        let p = &self.params;
        let x = l / self.optimal_length_factor(a);
        match self.model.force_length {
            ForceLengthModel::Parabolic => force_length::parabolic(x, p.w1),
            ForceLengthModel::Gaussian => force_length::gaussian(x, p.w2),
            ForceLengthModel::Hatze => force_length::hatze(x),
        }
    }

    /// Activation scaling `lambda(a)` of `b` in shortening (Eqs. 28-29; 1 if disabled).
    pub fn activation_scaling(&self, a: T) -> T {
        match self.model.activation_scaling {
            ActivationScaling::None => c(1.0),
            ActivationScaling::McLean => force_velocity::scaling_mclean(a),
            ActivationScaling::Umberger => force_velocity::scaling_umberger(a),
        }
    }

    /// Force-velocity factor at CC velocity `l_dot` [L_o/s] (Eqs. 22-30).
    pub fn force_velocity(&self, a: T, l_dot: T) -> T {
        let p = &self.params;
        match self.model.force_velocity {
            ForceVelocityModel::McLean => {
                let (ha, hb) = p.hill_constants();
                force_velocity::mclean(l_dot, ha, hb, p.cecc, p.delta, self.activation_scaling(a))
            }
            ForceVelocityModel::Hatze => force_velocity::hatze(l_dot, p.vmax, p.cecc, p.a_h, p.b_h),
        }
    }

    /// CC force `F_CC = F_o a FL FV` [N] (Eq. 17).
    pub fn cc_force(&self, a: T, l: T, l_dot: T) -> T {
        self.params.f_max * a * self.force_length(a, l) * self.force_velocity(a, l_dot)
    }

    // ---------------------------------------------------------------- geometry (Eqs. 1, 3-5)

    /// `cos(theta)` at normalized CC length `l` (Eq. 5; 1 when pennation is off).
    pub fn cos_pennation(&self, l: T) -> T {
        if self.model.pennation {
            let p = &self.params;
            pennation::cos_angle(l * p.l_opt, p.l_opt, p.pennation_opt)
        } else {
            c(1.0)
        }
    }

    /// Smallest admissible normalized CC length (fibers at 90 degrees): `sin(theta_o)`, or 0
    /// without pennation. Collocation bounds on `l` must stay above it.
    pub fn min_normalized_length(&self) -> T {
        if self.model.pennation {
            self.params.pennation_opt.sin()
        } else {
            c(0.0)
        }
    }

    /// SEC length `L_SEC = L_m - L_CC cos(theta)` [m] (Eq. 3).
    pub fn sec_length(&self, l: T, lm: T) -> T {
        lm - l * self.params.l_opt * self.cos_pennation(l)
    }

    /// SEC velocity `dL_SEC/dt = dL_m/dt - (dL_CC/dt) / cos(theta)` [m/s] (Eqs. 3, 5).
    pub fn sec_velocity(&self, l: T, l_dot: T, lm_dot: T) -> T {
        lm_dot - l_dot * self.params.l_opt / self.cos_pennation(l)
    }

    // ------------------------------------------------------------------ forces (Eqs. 6-10, 31-32)

    /// SEC force [N] at SEC length `l_sec` [m] and rate `l_sec_dot` [m/s]: the chosen elastic curve
    /// (Eqs. 6-9) plus the damper of Eq. 10 (zero unless `d_sec > 0`).
    pub fn sec_force(&self, l_sec: T, l_sec_dot: T) -> T {
        let p = &self.params;
        let elastic = match self.model.sec {
            SecModel::Quadratic => sec::force_quadratic(l_sec, p.l_slack, p.f_max, p.u0),
            SecModel::QuadraticRegularized => {
                sec::force_quadratic_regularized(l_sec, p.l_slack, p.f_max, p.u0, p.k0)
            }
            SecModel::Exponential => sec::force_exponential(l_sec, p.l_slack, p.f_max, p.c0, p.k2),
        };
        // always added (even at d_sec = 0) so a fitter gets the derivative w.r.t. d_sec
        elastic + sec::damper_force(p.d_sec, l_sec_dot)
    }

    /// Tendon (SEC) force [N] in state `(l, l_dot)` at muscle length `lm` [m] and rate `lm_dot`
    /// [m/s] (`l_dot`, `lm_dot` matter only with the damper).
    pub fn tendon_force(&self, l: T, l_dot: T, lm: T, lm_dot: T) -> T {
        self.sec_force(self.sec_length(l, lm), self.sec_velocity(l, l_dot, lm_dot))
    }

    /// Passive force [N] of the CC-parallel PEC at normalized length `l` (Eq. 31; 0 unless
    /// `model.pec` is `ParallelToCc`).
    pub fn pec_force_cc(&self, l: T) -> T {
        let p = &self.params;
        match self.model.pec {
            PecModel::ParallelToCc => pec::force_cc(l, p.f_max, p.pec_slack, p.pec_strain),
            _ => c(0.0),
        }
    }

    /// Passive force [N] of the whole-muscle PEC at muscle length `lm` (Eq. 32; 0 unless
    /// `model.pec` is `ParallelToMuscle`).
    pub fn pec_force_muscle(&self, lm: T) -> T {
        let p = &self.params;
        match self.model.pec {
            PecModel::ParallelToMuscle => {
                let theta = if self.model.pennation {
                    p.pennation_opt
                } else {
                    c(0.0)
                };
                pec::force_muscle(
                    lm,
                    p.f_max,
                    p.l_opt,
                    p.l_slack,
                    theta,
                    p.pec_slack,
                    p.pec_strain,
                )
            }
            _ => c(0.0),
        }
    }

    /// Force the muscle applies to the skeleton [N]: the SEC force, plus the whole-muscle PEC
    /// (Eq. 32) when placed there.
    pub fn muscle_force(&self, l: T, l_dot: T, lm: T, lm_dot: T) -> T {
        self.tendon_force(l, l_dot, lm, lm_dot) + self.pec_force_muscle(lm)
    }

    /// Eq. 41 with pennation and PEC, divided by `F_o` (dimensionless):
    /// `(F_SEC - (F_CC + F_PEC,cc) cos(theta)) / F_o` (Eqs. 4, 17, 31).
    pub fn contraction_residual(&self, a: T, l: T, l_dot: T, lm: T, lm_dot: T) -> T {
        let f_sec = self.tendon_force(l, l_dot, lm, lm_dot);
        let f_fiber = self.cc_force(a, l, l_dot) + self.pec_force_cc(l);
        (f_sec - f_fiber * self.cos_pennation(l)) / self.params.f_max
    }

    // ----------------------------------------------------------------------- energetics (Eq. 33)

    /// Minetti-Alexander metabolic rate [W] (Eqs. 33-34, coefficient 0.506): shortening speed
    /// `-l_dot` normalized by `v_max`. `l` is accepted for interface stability (this model does not
    /// depend on length).
    pub fn metabolic_rate(&self, a: T, _l: T, l_dot: T) -> T {
        let p = &self.params;
        energetics::minetti_alexander(a, l_dot, p.f_max, p.l_opt, p.vmax)
    }
}

/// Forward-simulation helpers (plain `f64`).
impl Muscle<f64> {
    /// Exact activation after `dt` [s] at constant excitation `u` (Eq. 11; see
    /// [`activation::step_exact`]).
    pub fn activation_step(&self, a: f64, u: f64, dt: f64) -> f64 {
        let (t1, t2) = self.params.time_constants();
        activation::step_exact(a, u, t1, t2, dt)
    }

    /// The CC velocity `l_dot` [L_o/s] that satisfies the contraction equation (Eq. 41 = 0) at
    /// activation `a`, normalized CC length `l`, muscle length `lm` [m] and rate `lm_dot` [m/s]:
    /// step 6 of the chapter's forward algorithm.
    ///
    /// Without SEC damping this inverts FV in closed form (Hatze via atanh, McLean per branch);
    /// with damping the (monotone) equation is solved by bracketing and bisection. Errors when
    /// no velocity exists, e.g. the SEC demands more than `C_ecc F_o a FL` from a Hatze CC, or the
    /// CC cannot produce force (`a FL = 0`) while the SEC force is not balanced by the PEC.
    pub fn fiber_velocity(&self, a: f64, l: f64, lm: f64, lm_dot: f64) -> Result<f64, MuscleError> {
        check_state(
            "a",
            a,
            a.is_finite() && (0.0..=1.0).contains(&a),
            "an activation in [0, 1]",
        )?;
        let lmin = self.min_normalized_length();
        check_state(
            "l",
            l,
            l.is_finite() && l > lmin,
            "a normalized CC length above sin(theta_o)",
        )?;
        check_state("lm", lm, lm.is_finite(), "a finite muscle length [m]")?;
        check_state(
            "lm_dot",
            lm_dot,
            lm_dot.is_finite(),
            "a finite muscle velocity [m/s]",
        )?;
        if self.params.d_sec != 0.0 {
            return self.fiber_velocity_damped(a, l, lm, lm_dot);
        }
        let p = &self.params;
        let cos = self.cos_pennation(l);
        let f_sec = self.tendon_force(l, 0.0, lm, lm_dot);
        let f_cc = f_sec / cos - self.pec_force_cc(l);
        let scale = p.f_max * a * self.force_length(a, l);
        let (fv_min, fv_max) = match self.model.force_velocity {
            ForceVelocityModel::McLean => (-p.hill_constants().0, f64::INFINITY),
            ForceVelocityModel::Hatze => (0.0, p.cecc),
        };
        if scale <= 0.0 || !scale.is_finite() {
            return Err(MuscleError::NoEquilibriumVelocity {
                reason: "the CC produces no force (activation or force-length factor is zero)",
                required_fv: if f_cc == 0.0 {
                    0.0
                } else {
                    f_cc.signum() * f64::INFINITY
                },
                fv_min,
                fv_max,
            });
        }
        let fv = f_cc / scale;
        let v = match self.model.force_velocity {
            ForceVelocityModel::McLean => {
                let (ha, hb) = p.hill_constants();
                let lambda = self.activation_scaling(a);
                force_velocity::mclean_inverse(fv, ha, hb, p.cecc, p.delta, lambda)
            }
            ForceVelocityModel::Hatze => {
                force_velocity::hatze_inverse(fv, p.vmax, p.cecc, p.a_h, p.b_h)
            }
        };
        v.ok_or(MuscleError::NoEquilibriumVelocity {
            reason: if fv >= fv_max {
                "the SEC force exceeds the eccentric limit C_ecc F_o a FL"
            } else {
                "the SEC force is below the CC's minimum (slack tendon needs infinitely fast shortening)"
            },
            required_fv: fv,
            fv_min,
            fv_max,
        })
    }

    fn fiber_velocity_damped(
        &self,
        a: f64,
        l: f64,
        lm: f64,
        lm_dot: f64,
    ) -> Result<f64, MuscleError> {
        // g(v) = contraction residual; strictly decreasing in v (damper and FV both monotone).
        let g = |v: f64| self.contraction_residual(a, l, v, lm, lm_dot);
        let mut lo = -self.params.vmax;
        let mut hi = self.params.vmax;
        let mut expansions = 0;
        while g(lo) < 0.0 || g(hi) > 0.0 {
            if expansions > 200 {
                return Err(MuscleError::NoEquilibriumVelocity {
                    reason: "no sign change of the damped contraction residual was found",
                    required_fv: f64::NAN,
                    fv_min: f64::NAN,
                    fv_max: f64::NAN,
                });
            }
            if g(lo) < 0.0 {
                lo *= 2.0;
            }
            if g(hi) > 0.0 {
                hi *= 2.0;
            }
            expansions += 1;
        }
        Ok(bisect(g, lo, hi))
    }

    /// Normalized CC length `l` at static equilibrium (`l_dot = 0`, `lm_dot = 0`, Eq. 41 = 0) for
    /// activation `a` and muscle length `lm` [m]: the initial state of a forward simulation or an
    /// equilibrium boundary condition.
    ///
    /// Scans `l` upward from the shortest admissible length and refines the first crossing by
    /// bisection, so when the force-length curve allows several equilibria the shortest-fiber one
    /// is returned. Errors when the tendon is slack at every admissible fiber length (the muscle is
    /// too short) or no crossing exists.
    pub fn equilibrium_fiber_length(&self, a: f64, lm: f64) -> Result<f64, MuscleError> {
        check_state(
            "a",
            a,
            a.is_finite() && (0.0..=1.0).contains(&a),
            "an activation in [0, 1]",
        )?;
        check_state(
            "lm",
            lm,
            lm.is_finite() && lm > 0.0,
            "a positive muscle length [m]",
        )?;
        let p = &self.params;
        let r = |l: f64| self.contraction_residual(a, l, 0.0, lm, 0.0);
        let lmin = self.min_normalized_length();
        // l at which the CC projection alone spans the whole muscle (SEC length 0).
        let theta = if self.model.pennation {
            p.pennation_opt
        } else {
            0.0
        };
        let lmax = pennation::cc_length_from_projection(lm, p.l_opt, theta) / p.l_opt;
        let step = 0.005;
        let mut l0 = lmin + 1e-6;
        let r0 = r(l0);
        if r0.is_nan() || r0 <= 0.0 {
            return Err(MuscleError::NoEquilibriumLength(format!(
                "the tendon carries no more than the CC even at the shortest fiber length \
                 (L_m = {lm} m, tendon slack length {} m): the muscle is too short",
                p.l_slack
            )));
        }
        while l0 < lmax {
            let l1 = (l0 + step).min(lmax);
            let r1 = r(l1);
            if r1.is_nan() {
                return Err(MuscleError::NoEquilibriumLength(format!(
                    "contraction residual is not a number at l = {l1}"
                )));
            }
            if r1 <= 0.0 {
                return Ok(bisect(r, l0, l1));
            }
            l0 = l1;
        }
        Err(MuscleError::NoEquilibriumLength(format!(
            "tendon force exceeds CC force at every fiber length up to l = {lmax} (L_m = {lm} m)"
        )))
    }
}

fn check_state(
    name: &'static str,
    value: f64,
    ok: bool,
    expected: &'static str,
) -> Result<(), MuscleError> {
    if ok {
        Ok(())
    } else {
        Err(MuscleError::InvalidState {
            name,
            value,
            expected,
        })
    }
}

/// Bisection for a function with `f(lo) > 0 >= f(hi)` (decreasing through the root), to 1e-13
/// relative width.
fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
        if (hi - lo).abs() <= 1e-13 * (1.0 + mid.abs()) {
            break;
        }
    }
    0.5 * (lo + hi)
}
