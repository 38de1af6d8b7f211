//! Fitting polynomial paths (Eq. 38) to any muscle-length geometry over a joint range, the
//! chapter's curve-fitting approach: least squares on a tensor grid, with the length and
//! moment-arm errors reported on a grid twice as fine (so interpolation error between the fit
//! samples is included).

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::desc::{FitInfo, PolynomialPathDesc, PolynomialTerm};
use crate::error::FitError;
use crate::path::moment_arms_fd;

/// Fit settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FitSettings {
    /// Total polynomial degree (all monomials with exponent sum <= degree). Default 4.
    pub degree: u32,
    /// Samples per coordinate of the fit grid (>= degree + 1). Default 21.
    pub samples: usize,
    /// Central finite-difference step for the reference moment arms [rad or m]. Default 1e-6.
    pub fd_step: f64,
}

impl Default for FitSettings {
    fn default() -> Self {
        Self {
            degree: 4,
            samples: 21,
            fd_step: 1e-6,
        }
    }
}

impl FitSettings {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), FitError> {
        if self.degree == 0 || self.degree > 12 {
            return Err(FitError::Invalid(format!(
                "degree {} out of range, expected 1..=12",
                self.degree
            )));
        }
        if self.samples < self.degree as usize + 1 {
            return Err(FitError::Invalid(format!(
                "{} samples per coordinate, expected at least degree + 1 = {}",
                self.samples,
                self.degree + 1
            )));
        }
        if !(self.fd_step > 0.0 && self.fd_step.is_finite()) {
            return Err(FitError::Invalid(format!(
                "fd_step {}, expected a finite value > 0",
                self.fd_step
            )));
        }
        Ok(())
    }
}

/// Errors of a fitted path against its reference geometry, on the evaluation grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// RMS length error \[m\].
    pub rms_length_error: f64,
    /// Maximum length error \[m\].
    pub max_length_error: f64,
    /// RMS moment-arm error over all coordinates \[m\].
    pub rms_moment_arm_error: f64,
    /// Maximum moment-arm error \[m\].
    pub max_moment_arm_error: f64,
    /// Number of fit samples.
    pub fit_samples: usize,
    /// Number of evaluation points.
    pub eval_points: usize,
}

/// A fitted polynomial path and its errors.
#[derive(Clone, Debug, PartialEq)]
pub struct PolynomialFit {
    /// The path, ready to go into a model description (with [`FitInfo`] filled in).
    pub path: PolynomialPathDesc,
    /// The errors.
    pub report: FitReport,
}

/// All exponent vectors of `dims` variables with total degree <= `degree`, in graded order.
pub fn monomials(dims: usize, degree: u32) -> Vec<Vec<u32>> {
    let mut out = Vec::new();
    for total in 0..=degree {
        let mut cur = vec![0u32; dims];
        fill(&mut out, &mut cur, 0, total);
    }
    out
}

fn fill(out: &mut Vec<Vec<u32>>, cur: &mut Vec<u32>, i: usize, left: u32) {
    if i + 1 == cur.len() {
        cur[i] = left;
        out.push(cur.clone());
        return;
    }
    for e in (0..=left).rev() {
        cur[i] = e;
        fill(out, cur, i + 1, left - e);
    }
    cur[i] = 0;
}

fn grid(ranges: &[[f64; 2]], n: usize) -> Vec<Vec<f64>> {
    let mut pts: Vec<Vec<f64>> = vec![Vec::new()];
    for r in ranges {
        let mut next = Vec::with_capacity(pts.len() * n);
        for p in &pts {
            for i in 0..n {
                let t = if n == 1 {
                    0.5
                } else {
                    i as f64 / (n - 1) as f64
                };
                let mut p2 = p.clone();
                p2.push(r[0] + t * (r[1] - r[0]));
                next.push(p2);
            }
        }
        pts = next;
    }
    pts
}

fn eval_poly(terms: &[(f64, Vec<u32>)], x: &[f64]) -> (f64, Vec<f64>) {
    let mut l = 0.0;
    let mut g = vec![0.0; x.len()];
    for (a, p) in terms {
        let mut prod = *a;
        for (xi, &e) in x.iter().zip(p) {
            prod *= xi.powi(e as i32);
        }
        l += prod;
        for j in 0..x.len() {
            if p[j] == 0 {
                continue;
            }
            let mut d = *a * p[j] as f64;
            for (i, (xi, &e)) in x.iter().zip(p).enumerate() {
                let e = if i == j { e - 1 } else { e };
                d *= xi.powi(e as i32);
            }
            g[j] += d;
        }
    }
    (l, g)
}

/// Fits `L_m(q) = sum a_i prod q_j^p_ij` to `length(q)` over `ranges` (one `[min, max]` per
/// coordinate named in `coordinates`) by linear least squares (SVD), and reports the length and
/// moment-arm (`-dL/dq`, against central differences of `length`) errors on a grid with
/// `2 samples - 1` points per coordinate.
pub fn fit_polynomial_path(
    coordinates: &[String],
    ranges: &[[f64; 2]],
    settings: &FitSettings,
    length: impl Fn(&[f64]) -> f64,
) -> Result<PolynomialFit, FitError> {
    settings.validate()?;
    if coordinates.is_empty() || coordinates.len() != ranges.len() {
        return Err(FitError::Invalid(format!(
            "{} coordinates and {} ranges, expected one range per coordinate (at least one)",
            coordinates.len(),
            ranges.len()
        )));
    }
    for (c, r) in coordinates.iter().zip(ranges) {
        if !(r[0].is_finite() && r[1].is_finite() && r[0] < r[1]) {
            return Err(FitError::Invalid(format!(
                "range of `{c}` is [{}, {}], expected finite min < max",
                r[0], r[1]
            )));
        }
    }
    let exps = monomials(coordinates.len(), settings.degree);
    let pts = grid(ranges, settings.samples);
    let mut a = DMatrix::zeros(pts.len(), exps.len());
    let mut b = DVector::zeros(pts.len());
    for (i, x) in pts.iter().enumerate() {
        let l = length(x);
        if !l.is_finite() {
            return Err(FitError::NonFinite {
                value: l,
                at: x.clone(),
            });
        }
        b[i] = l;
        for (j, p) in exps.iter().enumerate() {
            a[(i, j)] = x.iter().zip(p).map(|(xi, &e)| xi.powi(e as i32)).product();
        }
    }
    // Column scaling for conditioning.
    let scale: Vec<f64> = (0..exps.len())
        .map(|j| {
            let n = a.column(j).norm();
            if n > 0.0 { n } else { 1.0 }
        })
        .collect();
    for (j, s) in scale.iter().enumerate() {
        a.column_mut(j).scale_mut(1.0 / s);
    }
    let svd = a.svd(true, true);
    let smax: f64 = svd.singular_values.max();
    let smin: f64 = svd.singular_values.min();
    if smin.is_nan() || smin <= 1e-12 * smax {
        return Err(FitError::RankDeficient {
            samples: pts.len(),
            terms: exps.len(),
        });
    }
    let sol = svd
        .solve(&b, 0.0)
        .map_err(|e| FitError::Invalid(format!("least squares failed: {e}")))?;
    let terms: Vec<(f64, Vec<u32>)> = exps
        .iter()
        .enumerate()
        .map(|(j, p)| (sol[j] / scale[j], p.clone()))
        .collect();

    // Errors on the fine grid.
    let fine = grid(ranges, 2 * settings.samples - 1);
    let (mut sl, mut ml, mut sr, mut mr) = (0.0, 0.0_f64, 0.0, 0.0_f64);
    let mut nr = 0usize;
    for x in &fine {
        let (lp, gp) = eval_poly(&terms, x);
        let e = (lp - length(x)).abs();
        sl += e * e;
        ml = ml.max(e);
        let r_ref = moment_arms_fd(&length, x, settings.fd_step);
        for (g, r) in gp.iter().zip(&r_ref) {
            let e = (-g - r).abs();
            sr += e * e;
            mr = mr.max(e);
            nr += 1;
        }
    }
    let report = FitReport {
        rms_length_error: (sl / fine.len() as f64).sqrt(),
        max_length_error: ml,
        rms_moment_arm_error: (sr / nr as f64).sqrt(),
        max_moment_arm_error: mr,
        fit_samples: pts.len(),
        eval_points: fine.len(),
    };
    let path = PolynomialPathDesc {
        coordinates: coordinates.to_vec(),
        terms: terms
            .into_iter()
            .map(|(coefficient, exponents)| PolynomialTerm {
                coefficient,
                exponents,
            })
            .collect(),
        fit: Some(FitInfo {
            ranges: ranges.to_vec(),
            rms_length_error: report.rms_length_error,
            max_length_error: report.max_length_error,
            rms_moment_arm_error: report.rms_moment_arm_error,
            max_moment_arm_error: report.max_moment_arm_error,
        }),
        // The caller knows the replaced geometry (if any) and adds its points for drawing.
        display: Vec::new(),
    };
    Ok(PolynomialFit { path, report })
}
