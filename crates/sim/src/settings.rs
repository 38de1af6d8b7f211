//! Settings for the integrators: `Default`, `#[serde(default)]` (a settings file lists only what
//! it changes) and `validate()`.

use serde::{Deserialize, Serialize};

use crate::SimError;

/// A tolerance: one value for all components or one per component.
///
/// In a settings file: `atol = 1e-8` or `atol = [1e-8, 1e-6]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Tolerance {
    /// The same tolerance for every component.
    Scalar(f64),
    /// One tolerance per component (length must equal the system dimension).
    PerComponent(Vec<f64>),
}

impl Tolerance {
    /// The tolerance expanded to `n` components.
    pub fn expand(&self, n: usize, field: &'static str) -> Result<Vec<f64>, SimError> {
        match self {
            Tolerance::Scalar(v) => Ok(vec![*v; n]),
            Tolerance::PerComponent(v) if v.len() == n => Ok(v.clone()),
            Tolerance::PerComponent(v) => Err(SimError::DimensionMismatch {
                what: field,
                expected: n,
                found: v.len(),
            }),
        }
    }

    fn values(&self) -> &[f64] {
        match self {
            Tolerance::Scalar(v) => std::slice::from_ref(v),
            Tolerance::PerComponent(v) => v,
        }
    }

    fn check(
        &self,
        field: &'static str,
        lo: f64,
        hi: f64,
        expected: &'static str,
    ) -> Result<(), SimError> {
        if let Tolerance::PerComponent(v) = self
            && v.is_empty()
        {
            return Err(SimError::InvalidSetting {
                field,
                expected,
                found: "[]".into(),
            });
        }
        for &v in self.values() {
            if !(v.is_finite() && v >= lo && v <= hi) {
                return Err(SimError::InvalidSetting {
                    field,
                    expected,
                    found: format!("{v}"),
                });
            }
        }
        Ok(())
    }
}

impl From<f64> for Tolerance {
    fn from(v: f64) -> Self {
        Tolerance::Scalar(v)
    }
}

impl From<Vec<f64>> for Tolerance {
    fn from(v: Vec<f64>) -> Self {
        Tolerance::PerComponent(v)
    }
}

/// Borrowed view of the fields both integrators share.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Common<'a> {
    pub rtol: &'a Tolerance,
    pub atol: &'a Tolerance,
    pub max_steps: usize,
    pub h_max: Option<f64>,
    pub h_min: f64,
    pub h_init: Option<f64>,
}

impl Common<'_> {
    fn validate(&self) -> Result<(), SimError> {
        self.rtol
            .check("rtol", 1e-14, 1.0, "finite values in [1e-14, 1]")?;
        self.atol
            .check("atol", 0.0, f64::MAX, "finite values >= 0")?;
        if self.max_steps == 0 {
            return Err(invalid("max_steps", "at least 1", self.max_steps));
        }
        if let Some(h) = self.h_max
            && !(h.is_finite() && h > 0.0)
        {
            return Err(invalid("h_max", "a finite value > 0 (s), or absent", h));
        }
        if !(self.h_min.is_finite() && self.h_min >= 0.0) {
            return Err(invalid("h_min", "a finite value >= 0 (s)", self.h_min));
        }
        if let Some(hmax) = self.h_max
            && self.h_min > hmax
        {
            return Err(invalid("h_min", "at most h_max", self.h_min));
        }
        if let Some(h) = self.h_init
            && !(h.is_finite() && h > 0.0)
        {
            return Err(invalid("h_init", "a finite value > 0 (s), or absent", h));
        }
        Ok(())
    }
}

pub(crate) fn invalid(
    field: &'static str,
    expected: &'static str,
    found: impl std::fmt::Display,
) -> SimError {
    SimError::InvalidSetting {
        field,
        expected,
        found: found.to_string(),
    }
}

pub(crate) fn check_range(
    field: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    expected: &'static str,
) -> Result<(), SimError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(invalid(field, expected, value))
    }
}

/// Settings of the explicit Dormand–Prince 5(4) integrator ([`crate::Dopri5`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Dopri5Settings {
    /// Relative tolerance, in [1e-14, 1]; default 1e-6.
    pub rtol: Tolerance,
    /// Absolute tolerance (units of each state), >= 0; default 1e-8.
    pub atol: Tolerance,
    /// Maximum number of attempted steps per call; default 100000.
    pub max_steps: usize,
    /// Largest step (s); `None` (default): no limit other than the distance to the next stop.
    pub h_max: Option<f64>,
    /// Smallest step (s) the error control may ask for before giving up with
    /// `StepSizeTooSmall`; default 0 (the solvers always stop below 10·eps·|t|).
    pub h_min: f64,
    /// First step (s); `None` (default): chosen automatically.
    pub h_init: Option<f64>,
    /// Consecutive step rejections caused by non-finite values or rhs errors before giving up;
    /// default 20 (each retry divides the step by 4).
    pub max_retries: usize,
    /// Safety factor on the step-size proposal, in (0, 1); Hairer's default 0.9.
    pub safety: f64,
    /// Smallest step ratio h_new/h per step, in (0, 1]; default 0.2.
    pub fac_min: f64,
    /// Largest step ratio h_new/h per step, >= 1; default 10.
    pub fac_max: f64,
    /// PI-controller weight of the previous error, in [0, 0.2]; default 0.04 (Hairer's DOPRI5).
    /// 0 gives the classical I-controller.
    pub beta: f64,
}

impl Default for Dopri5Settings {
    fn default() -> Self {
        Self {
            rtol: Tolerance::Scalar(1e-6),
            atol: Tolerance::Scalar(1e-8),
            max_steps: 100_000,
            h_max: None,
            h_min: 0.0,
            h_init: None,
            max_retries: 20,
            safety: 0.9,
            fac_min: 0.2,
            fac_max: 10.0,
            beta: 0.04,
        }
    }
}

impl Dopri5Settings {
    pub(crate) fn common(&self) -> Common<'_> {
        Common {
            rtol: &self.rtol,
            atol: &self.atol,
            max_steps: self.max_steps,
            h_max: self.h_max,
            h_min: self.h_min,
            h_init: self.h_init,
        }
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), SimError> {
        self.common().validate()?;
        check_range(
            "safety",
            self.safety,
            1e-4,
            1.0 - 1e-12,
            "a value in (0, 1)",
        )?;
        check_range("fac_min", self.fac_min, 1e-4, 1.0, "a value in (0, 1]")?;
        check_range("fac_max", self.fac_max, 1.0, 1e4, "a value in [1, 1e4]")?;
        check_range("beta", self.beta, 0.0, 0.2, "a value in [0, 0.2]")?;
        Ok(())
    }
}

/// Settings of the implicit Radau IIA order-5 integrator ([`crate::Radau5`]).
///
/// As in Hairer & Wanner's RADAU5, the user tolerances are mapped to the embedded estimator's
/// order: rtol' = 0.1·rtol^(2/3), atol' = rtol'·atol/rtol, so that a given rtol gives an accuracy
/// comparable to the explicit method's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Radau5Settings {
    /// Relative tolerance, in [1e-14, 1]; default 1e-6.
    pub rtol: Tolerance,
    /// Absolute tolerance (units of each state), >= 0; default 1e-8.
    pub atol: Tolerance,
    /// Maximum number of attempted steps per call; default 100000.
    pub max_steps: usize,
    /// Largest step (s); `None` (default): no limit other than the distance to the next stop.
    pub h_max: Option<f64>,
    /// Smallest step (s) the error control may ask for before giving up with
    /// `StepSizeTooSmall`; default 0 (the solvers always stop below 10·eps·|t|).
    pub h_min: f64,
    /// First step (s); `None` (default): chosen automatically.
    pub h_init: Option<f64>,
    /// Consecutive step rejections caused by non-finite values or rhs errors before giving up;
    /// default 20 (each retry divides the step by 4).
    pub max_retries: usize,
    /// Safety factor on the step-size proposal, in (0, 1); default 0.9.
    pub safety: f64,
    /// Smallest step ratio h_new/h per step, in (0, 1]; default 0.2.
    pub fac_min: f64,
    /// Largest step ratio h_new/h per step, >= 1; default 8.
    pub fac_max: f64,
    /// Maximum simplified-Newton iterations per step, in [1, 50]; default 7.
    pub max_newton_iter: usize,
    /// Newton stopping tolerance (in the weighted norm); `None`: max(10·eps/rtol', min(0.03,
    /// sqrt(rtol'))).
    pub newton_tol: Option<f64>,
    /// Keep the Jacobian for the next step when the Newton contraction rate was below this,
    /// in (0, 1); default 0.001. Raise it (e.g. 0.1) when Jacobians are expensive.
    pub jacobian_reuse: f64,
    /// Keep the step (and the LU factors) when h_new/h falls in [keep_step_low, keep_step_high]
    /// and the Jacobian is reused; defaults 1.0 and 1.2.
    pub keep_step_low: f64,
    /// See `keep_step_low`.
    pub keep_step_high: f64,
    /// Use Gustafsson's predictive step-size controller (recommended for stiff problems).
    pub predictive: bool,
}

impl Default for Radau5Settings {
    fn default() -> Self {
        Self {
            rtol: Tolerance::Scalar(1e-6),
            atol: Tolerance::Scalar(1e-8),
            max_steps: 100_000,
            h_max: None,
            h_min: 0.0,
            h_init: None,
            max_retries: 20,
            safety: 0.9,
            fac_min: 0.2,
            fac_max: 8.0,
            max_newton_iter: 7,
            newton_tol: None,
            jacobian_reuse: 1e-3,
            keep_step_low: 1.0,
            keep_step_high: 1.2,
            predictive: true,
        }
    }
}

impl Radau5Settings {
    pub(crate) fn common(&self) -> Common<'_> {
        Common {
            rtol: &self.rtol,
            atol: &self.atol,
            max_steps: self.max_steps,
            h_max: self.h_max,
            h_min: self.h_min,
            h_init: self.h_init,
        }
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), SimError> {
        self.common().validate()?;
        check_range(
            "safety",
            self.safety,
            1e-4,
            1.0 - 1e-12,
            "a value in (0, 1)",
        )?;
        check_range("fac_min", self.fac_min, 1e-4, 1.0, "a value in (0, 1]")?;
        check_range("fac_max", self.fac_max, 1.0, 1e4, "a value in [1, 1e4]")?;
        if !(1..=50).contains(&self.max_newton_iter) {
            return Err(invalid(
                "max_newton_iter",
                "an integer in [1, 50]",
                self.max_newton_iter,
            ));
        }
        if let Some(tol) = self.newton_tol {
            check_range(
                "newton_tol",
                tol,
                f64::EPSILON,
                1.0,
                "a value in (0, 1], or absent",
            )?;
        }
        check_range(
            "jacobian_reuse",
            self.jacobian_reuse,
            1e-12,
            1.0 - 1e-12,
            "a value in (0, 1)",
        )?;
        check_range(
            "keep_step_low",
            self.keep_step_low,
            0.1,
            1.0,
            "a value in [0.1, 1]",
        )?;
        check_range(
            "keep_step_high",
            self.keep_step_high,
            1.0,
            10.0,
            "a value in [1, 10]",
        )?;
        Ok(())
    }
}

/// Choice of integrator with its settings, e.g. `[integrator] method = "radau5"` in a problem file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "snake_case")]
#[non_exhaustive]
pub enum IntegratorSettings {
    /// Explicit Dormand–Prince 5(4): non-stiff problems.
    Dopri5(Dopri5Settings),
    /// Implicit Radau IIA order 5: stiff problems (stiff tendons).
    Radau5(Radau5Settings),
}

impl Default for IntegratorSettings {
    /// Radau5: muscle contraction dynamics with stiff tendons are stiff.
    fn default() -> Self {
        IntegratorSettings::Radau5(Radau5Settings::default())
    }
}

impl IntegratorSettings {
    /// Checks the chosen method's settings.
    pub fn validate(&self) -> Result<(), SimError> {
        match self {
            IntegratorSettings::Dopri5(s) => s.validate(),
            IntegratorSettings::Radau5(s) => s.validate(),
        }
    }

    /// Sets the tolerances of whichever method is chosen.
    pub fn set_tolerances(&mut self, rtol: impl Into<Tolerance>, atol: impl Into<Tolerance>) {
        let (r, a) = match self {
            IntegratorSettings::Dopri5(s) => (&mut s.rtol, &mut s.atol),
            IntegratorSettings::Radau5(s) => (&mut s.rtol, &mut s.atol),
        };
        *r = rtol.into();
        *a = atol.into();
    }
}
