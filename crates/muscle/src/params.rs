//! Numeric muscle parameters.

use serde::{Deserialize, Serialize};

use crate::{MuscleError, Scalar};

/// Every numeric parameter of one muscle, generic over the scalar so that a fitter can make any of
/// them a decision variable (see [`MuscleParams::cast`]). SI units unless stated; serde reads and
/// writes the `f64` version, with every field optional (missing fields take the [`Default`]).
///
/// Defaults are the chapter's typical values where it gives one; the geometric defaults
/// (`f_max`, `l_opt`, `l_slack`) are OpenSim's base-muscle defaults (1000 N, 0.1 m, 0.2 m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(
    default,
    deny_unknown_fields,
    bound(
        serialize = "T: Serialize",
        deserialize = "T: Scalar + Deserialize<'de>"
    )
)]
pub struct MuscleParams<T = f64> {
    /// Maximum isometric force `F_o` [N] (Eq. 17).
    pub f_max: T,
    /// Optimal CC length `L_o` [m] (Eq. 5, 18-20). With the activation-dependent optimum (Eq. 21)
    /// this is `L_alpha`, the optimum at full activation; it always normalizes the state `l`.
    pub l_opt: T,
    /// SEC unloaded (slack) length `L_u` [m] (Eqs. 6-9).
    pub l_slack: T,
    /// Pennation angle `theta_o` at `L_CC = L_o` [rad] (Eq. 5).
    pub pennation_opt: T,
    /// Fraction of fast-twitch fibers `FT` [-] in [0, 1] (Eqs. 14-15, 26).
    pub ft: T,
    /// Maximum shortening velocity `v_max` [L_o/s] (Eqs. 27, 30, 33-34). Default 12.
    pub vmax: T,
    /// SEC strain at `F_o` for the quadratic SEC, `U_o` [-] (Eq. 7). Default 0.04.
    pub u0: T,
    /// Linear SEC stiffness `K_0` [N/m] of the regularized quadratic SEC (Eq. 8). Default 10 N/m.
    pub k0: T,
    /// Exponential SEC scale `C_o` [-] (Eq. 9). Default 0.0258.
    pub c0: T,
    /// Exponential SEC rate `K_2` [-] (Eq. 9). Default 92.08.
    pub k2: T,
    /// SEC parallel damping `D_SEC` [N s/m] (Eq. 10); 0 (default) means no damper.
    pub d_sec: T,
    /// Parabolic FL width `W_1` [L_o] (Eq. 18). Default 0.60.
    pub w1: T,
    /// Gaussian FL width parameter `W_2` [-] (Eq. 19). Default 0.30.
    pub w2: T,
    /// Activation-dependent optimal length slope `gamma` [-] (Eq. 21). Default 0.15.
    pub gamma: T,
    /// Eccentric force asymptote `C_ecc` [-] (Eqs. 22-25, 30). Default 1.5.
    pub cecc: T,
    /// Hatze FV steepness `A_H` [-] (Eq. 30). Default 3.0.
    pub a_h: T,
    /// Hatze FV offset `B_H` [-] (Eq. 30). Default -0.10.
    pub b_h: T,
    /// McLean slow/fast lengthening threshold `delta` [-] (Eqs. 22-25). Default 5.67.
    pub delta: T,
    /// Hill constant `a` [-] of the McLean FV (Eq. 22); `None` (default) uses Umberger's
    /// `a = 0.1 + 0.4 FT` (Eq. 26). `b = v_max a` always (Eq. 27).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hill_a: Option<T>,
    /// Rising activation time constant `tau_1` [s] (Eqs. 11-13); `None` (default) uses
    /// `0.080 - 0.050 FT` (Eq. 14).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tau_act: Option<T>,
    /// Falling activation time constant `tau_2` [s]; `None` (default) uses `0.095 - 0.060 FT`
    /// (Eq. 15).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tau_deact: Option<T>,
    /// PEC slack length [L_o] (see [`crate::pec`]). Default 1.0.
    pub pec_slack: T,
    /// PEC extension beyond slack at which `F_PEC = F_o` [L_o]. Default 0.56.
    pub pec_strain: T,
}

impl MuscleParams<f64> {
    /// The defaults as plain numbers.
    pub const DEFAULT: MuscleParams<f64> = MuscleParams {
        f_max: 1000.0,
        l_opt: 0.10,
        l_slack: 0.20,
        pennation_opt: 0.0,
        ft: 0.5,
        vmax: 12.0,
        u0: 0.04,
        k0: 10.0,
        c0: 0.0258,
        k2: 92.08,
        d_sec: 0.0,
        w1: 0.60,
        w2: 0.30,
        gamma: 0.15,
        cecc: 1.5,
        a_h: 3.0,
        b_h: -0.10,
        delta: 5.67,
        hill_a: None,
        tau_act: None,
        tau_deact: None,
        pec_slack: 1.0,
        pec_strain: 0.56,
    };

    /// Lift every parameter to the scalar `U` (derivative parts zero). A fitter then overwrites the
    /// fitted fields with its decision variables.
    pub fn cast<U: Scalar>(&self) -> MuscleParams<U> {
        self.map(U::from)
    }
}

impl<T: Scalar> Default for MuscleParams<T> {
    fn default() -> Self {
        MuscleParams::DEFAULT.cast()
    }
}

impl<T: Scalar> MuscleParams<T> {
    /// Apply `f` to every field (the general form of [`MuscleParams::cast`]).
    pub fn map<U>(&self, f: impl Fn(T) -> U) -> MuscleParams<U> {
        MuscleParams {
            f_max: f(self.f_max),
            l_opt: f(self.l_opt),
            l_slack: f(self.l_slack),
            pennation_opt: f(self.pennation_opt),
            ft: f(self.ft),
            vmax: f(self.vmax),
            u0: f(self.u0),
            k0: f(self.k0),
            c0: f(self.c0),
            k2: f(self.k2),
            d_sec: f(self.d_sec),
            w1: f(self.w1),
            w2: f(self.w2),
            gamma: f(self.gamma),
            cecc: f(self.cecc),
            a_h: f(self.a_h),
            b_h: f(self.b_h),
            delta: f(self.delta),
            hill_a: self.hill_a.map(&f),
            tau_act: self.tau_act.map(&f),
            tau_deact: self.tau_deact.map(&f),
            pec_slack: f(self.pec_slack),
            pec_strain: f(self.pec_strain),
        }
    }

    /// The real (`f64`) parts of every parameter.
    pub fn re(&self) -> MuscleParams<f64> {
        self.map(|x| x.re())
    }

    /// Activation time constants `(tau_1, tau_2)` [s]: the overrides if given, else Eqs. 14-15.
    pub fn time_constants(&self) -> (T, T) {
        let (t1, t2) = crate::activation::time_constants_from_ft(self.ft);
        (self.tau_act.unwrap_or(t1), self.tau_deact.unwrap_or(t2))
    }

    /// Hill constants `(a, b)` of the McLean FV: `a` from `hill_a` or Eq. 26, `b = v_max a`
    /// [L_o/s] (Eq. 27).
    pub fn hill_constants(&self) -> (T, T) {
        let a = self
            .hill_a
            .unwrap_or_else(|| crate::force_velocity::hill_a_from_ft(self.ft));
        (a, self.vmax * a)
    }

    /// Check every field (on the real parts); the error names the first bad field.
    pub fn validate(&self) -> Result<(), MuscleError> {
        let p = self.re();
        let bad = |field: &'static str, value: f64, expected: &'static str| {
            Err(MuscleError::InvalidParameter {
                field,
                value,
                expected,
            })
        };
        let positive: [(&'static str, f64); 15] = [
            ("f_max", p.f_max),
            ("l_opt", p.l_opt),
            ("l_slack", p.l_slack),
            ("vmax", p.vmax),
            ("u0", p.u0),
            ("c0", p.c0),
            ("k2", p.k2),
            ("w1", p.w1),
            ("w2", p.w2),
            ("a_h", p.a_h),
            ("delta", p.delta),
            ("pec_slack", p.pec_slack),
            ("pec_strain", p.pec_strain),
            ("tau_act", p.tau_act.unwrap_or(1.0)),
            ("tau_deact", p.tau_deact.unwrap_or(1.0)),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return bad(field, value, "a finite number > 0");
            }
        }
        let non_negative: [(&'static str, f64); 3] =
            [("k0", p.k0), ("d_sec", p.d_sec), ("gamma", p.gamma)];
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return bad(field, value, "a finite number >= 0");
            }
        }
        if !(p.pennation_opt.is_finite()
            && p.pennation_opt >= 0.0
            && p.pennation_opt < std::f64::consts::FRAC_PI_2)
        {
            return bad(
                "pennation_opt",
                p.pennation_opt,
                "an angle in [0, pi/2) rad",
            );
        }
        if !(p.ft.is_finite() && (0.0..=1.0).contains(&p.ft)) {
            return bad("ft", p.ft, "a fraction in [0, 1]");
        }
        if !(p.cecc.is_finite() && p.cecc > 1.0) {
            return bad(
                "cecc",
                p.cecc,
                "a finite number > 1 (eccentric force above isometric)",
            );
        }
        if !p.b_h.is_finite() {
            return bad("b_h", p.b_h, "a finite number");
        }
        if let Some(a) = p.hill_a
            && !(a.is_finite() && a > 0.0)
        {
            return bad("hill_a", a, "a finite number > 0");
        }
        if p.pec_slack <= p.pennation_opt.sin() {
            return bad(
                "pec_slack",
                p.pec_slack,
                "a length [L_o] above sin(pennation_opt) (fibers cannot stand at 90 degrees)",
            );
        }
        Ok(())
    }
}
