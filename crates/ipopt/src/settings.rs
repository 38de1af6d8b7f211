//! IPOPT options as a settings struct.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// What a solve passes to IPOPT. Every field is an IPOPT option of the same name unless said
/// otherwise; [`IpoptSettings::extra_str`], [`IpoptSettings::extra_num`] and
/// [`IpoptSettings::extra_int`] pass any other option (set after the named fields, so they
/// win on a clash).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IpoptSettings {
    /// `tol`: desired convergence tolerance (relative, on IPOPT's scaled NLP error).
    pub tol: f64,
    /// `max_iter`.
    pub max_iter: usize,
    /// `max_cpu_time` [s], when set (IPOPT 3.11 has no wall-clock limit; with the serial BLAS
    /// CPU time is close to wall time).
    pub max_cpu_time: Option<f64>,
    /// `mu_strategy`: `"adaptive"` (the default here; IPOPT's own default is `"monotone"`) or
    /// `"monotone"`.
    pub mu_strategy: String,
    /// `print_level` of the console output, 0 (silent) ..= 12. The IPOPT banner is suppressed
    /// (option `sb`) when this is 0.
    pub print_level: i32,
    /// IPOPT's output file (`OpenIpoptOutputFile`), when set.
    pub output_file: Option<PathBuf>,
    /// Print level of [`IpoptSettings::output_file`], 0 ..= 12 (5 is IPOPT's usual log).
    pub output_file_print_level: i32,
    /// `linear_solver` (`"mumps"`: the one the Debian package has).
    pub linear_solver: String,
    /// Further string options, e.g. `derivative_test = "second-order"`.
    pub extra_str: BTreeMap<String, String>,
    /// Further numeric options, e.g. `acceptable_tol = 1e-6`.
    pub extra_num: BTreeMap<String, f64>,
    /// Further integer options, e.g. `acceptable_iter = 15`.
    pub extra_int: BTreeMap<String, i32>,
}

impl Default for IpoptSettings {
    fn default() -> Self {
        Self {
            tol: 1e-8,
            max_iter: 3000,
            max_cpu_time: None,
            mu_strategy: "adaptive".into(),
            print_level: 0,
            output_file: None,
            output_file_print_level: 5,
            linear_solver: "mumps".into(),
            extra_str: BTreeMap::new(),
            extra_num: BTreeMap::new(),
            extra_int: BTreeMap::new(),
        }
    }
}

/// An invalid [`IpoptSettings`] field.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("IPOPT setting `{field}`: {message}")]
pub struct SettingsError {
    /// The field (or extra option name).
    pub field: String,
    /// What is wrong and what is expected.
    pub message: String,
}

fn err(field: &str, message: impl Into<String>) -> SettingsError {
    SettingsError {
        field: field.into(),
        message: message.into(),
    }
}

fn check_name(field: &str, name: &str) -> Result<(), SettingsError> {
    if name.is_empty() || name.contains('\0') || name.contains(char::is_whitespace) {
        return Err(err(
            field,
            format!("option name {name:?}: expected a non-empty IPOPT option name without spaces"),
        ));
    }
    Ok(())
}

impl IpoptSettings {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), SettingsError> {
        if !(self.tol.is_finite() && self.tol > 0.0) {
            return Err(err(
                "tol",
                format!("{}: expected a finite number > 0", self.tol),
            ));
        }
        if self.max_iter > i32::MAX as usize {
            return Err(err(
                "max_iter",
                format!("{}: expected at most {}", self.max_iter, i32::MAX),
            ));
        }
        if let Some(t) = self.max_cpu_time
            && !(t.is_finite() && t > 0.0)
        {
            return Err(err(
                "max_cpu_time",
                format!("{t}: expected a finite number > 0"),
            ));
        }
        if !matches!(self.mu_strategy.as_str(), "adaptive" | "monotone") {
            return Err(err(
                "mu_strategy",
                format!(
                    "{:?}: expected \"adaptive\" or \"monotone\"",
                    self.mu_strategy
                ),
            ));
        }
        for (field, v) in [
            ("print_level", self.print_level),
            ("output_file_print_level", self.output_file_print_level),
        ] {
            if !(0..=12).contains(&v) {
                return Err(err(field, format!("{v}: expected 0 ..= 12")));
            }
        }
        if let Some(p) = &self.output_file
            && (p.as_os_str().is_empty() || p.to_str().is_none_or(|s| s.contains('\0')))
        {
            return Err(err(
                "output_file",
                format!("{}: expected a non-empty UTF-8 path", p.display()),
            ));
        }
        if self.linear_solver.is_empty() || self.linear_solver.contains('\0') {
            return Err(err(
                "linear_solver",
                format!(
                    "{:?}: expected a solver name such as \"mumps\"",
                    self.linear_solver
                ),
            ));
        }
        for (k, v) in &self.extra_str {
            check_name("extra_str", k)?;
            if v.contains('\0') {
                return Err(err(
                    "extra_str",
                    format!("{k}: the value contains a NUL byte"),
                ));
            }
        }
        for (k, v) in &self.extra_num {
            check_name("extra_num", k)?;
            if v.is_nan() {
                return Err(err("extra_num", format!("{k}: NaN is not a value")));
            }
        }
        for k in self.extra_int.keys() {
            check_name("extra_int", k)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_missing_fields_take_defaults() {
        IpoptSettings::default().validate().unwrap();
        let s: IpoptSettings = toml::from_str(
            "tol = 1e-10\n[extra_str]\nderivative_test = \"second-order\"\n[extra_int]\nacceptable_iter = 5\n",
        )
        .unwrap();
        assert_eq!(s.tol, 1e-10);
        assert_eq!(s.mu_strategy, "adaptive");
        assert_eq!(s.linear_solver, "mumps");
        assert_eq!(s.extra_str["derivative_test"], "second-order");
        assert_eq!(s.extra_int["acceptable_iter"], 5);
        s.validate().unwrap();
        assert!(toml::from_str::<IpoptSettings>("tolerance = 1.0").is_err());
    }

    #[test]
    fn validate_names_the_bad_field() {
        let bad = |f: fn(&mut IpoptSettings)| {
            let mut s = IpoptSettings::default();
            f(&mut s);
            s.validate().unwrap_err().field
        };
        assert_eq!(bad(|s| s.tol = 0.0), "tol");
        assert_eq!(bad(|s| s.tol = f64::NAN), "tol");
        assert_eq!(bad(|s| s.max_iter = usize::MAX), "max_iter");
        assert_eq!(bad(|s| s.max_cpu_time = Some(-1.0)), "max_cpu_time");
        assert_eq!(bad(|s| s.mu_strategy = "fast".into()), "mu_strategy");
        assert_eq!(bad(|s| s.print_level = 13), "print_level");
        assert_eq!(
            bad(|s| s.output_file_print_level = -1),
            "output_file_print_level"
        );
        assert_eq!(bad(|s| s.output_file = Some(PathBuf::new())), "output_file");
        assert_eq!(bad(|s| s.linear_solver.clear()), "linear_solver");
        assert_eq!(
            bad(|s| {
                s.extra_str.insert("bad name".into(), "x".into());
            }),
            "extra_str"
        );
        assert_eq!(
            bad(|s| {
                s.extra_num.insert("acceptable_tol".into(), f64::NAN);
            }),
            "extra_num"
        );
        let e = IpoptSettings {
            tol: -2.0,
            ..IpoptSettings::default()
        }
        .validate()
        .unwrap_err();
        assert!(
            e.to_string().contains("`tol`") && e.to_string().contains("-2"),
            "{e}"
        );
    }
}
