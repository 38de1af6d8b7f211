//! Pieces shared by the integrators: input checks, segments between stops, error norms and the
//! output recorder.

use crate::settings::Common;
use crate::{Output, SimError, Solution, Stats, Status};

/// Checked problem data for one call.
pub(crate) struct Setup {
    pub n: usize,
    pub rtol: Vec<f64>,
    pub atol: Vec<f64>,
    /// Segment boundaries [t0, stops inside (t0, t_end)..., t_end].
    pub bounds: Vec<f64>,
}

pub(crate) fn setup(
    common: Common<'_>,
    n: usize,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    output: Output<'_>,
    tstops: &[f64],
) -> Result<Setup, SimError> {
    if y0.len() != n {
        return Err(SimError::DimensionMismatch {
            what: "y0",
            expected: n,
            found: y0.len(),
        });
    }
    if let Some(i) = y0.iter().position(|v| !v.is_finite()) {
        return Err(SimError::InvalidInput {
            what: "y0",
            reason: format!("component {i} is {} (expected a finite value)", y0[i]),
        });
    }
    if !t0.is_finite() || !t_end.is_finite() || t_end < t0 {
        return Err(SimError::InvalidInput {
            what: "time span",
            reason: format!(
                "[{t0}, {t_end}] (expected finite t0 <= t_end; only forward integration)"
            ),
        });
    }
    if let Output::Times(times) = output {
        let mut prev = t0;
        for (k, &t) in times.iter().enumerate() {
            if !(t.is_finite() && t >= prev && t <= t_end) {
                return Err(SimError::InvalidInput {
                    what: "output times",
                    reason: format!(
                        "entry {k} = {t} (expected non-decreasing finite times within [{t0}, {t_end}])"
                    ),
                });
            }
            prev = t;
        }
    }
    if let Some(k) = tstops.iter().position(|t| !t.is_finite()) {
        return Err(SimError::InvalidInput {
            what: "tstops",
            reason: format!("entry {k} is {} (expected finite times)", tstops[k]),
        });
    }
    let mut bounds: Vec<f64> = Vec::with_capacity(tstops.len() + 2);
    bounds.push(t0);
    let mut inner: Vec<f64> = tstops
        .iter()
        .copied()
        .filter(|&s| s > t0 && s < t_end)
        .collect();
    inner.sort_by(f64::total_cmp);
    inner.dedup();
    bounds.extend(inner);
    if t_end > t0 {
        bounds.push(t_end);
    }
    let rtol = common.rtol.expand(n, "rtol")?;
    let atol = common.atol.expand(n, "atol")?;
    Ok(Setup {
        n,
        rtol,
        atol,
        bounds,
    })
}

/// One segment between stops, with the range of times where f may be evaluated.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Segment {
    pub hi: f64,
    pub eval_lo: f64,
    pub eval_hi: f64,
}

impl Segment {
    pub fn new(bounds: &[f64], k: usize) -> Self {
        let lo = bounds[k];
        let hi = bounds[k + 1];
        let eval_lo = if k > 0 { lo.next_up() } else { lo };
        let eval_hi = if k + 2 < bounds.len() {
            hi.next_down()
        } else {
            hi
        };
        // A segment one ulp wide still evaluates somewhere inside [lo, hi].
        let eval_hi = eval_hi.max(eval_lo);
        Self {
            hi,
            eval_lo,
            eval_hi,
        }
    }

    /// Stage time clamped into the segment's evaluation range.
    #[inline]
    pub fn time(&self, t: f64) -> f64 {
        t.clamp(self.eval_lo, self.eval_hi)
    }
}

/// Weighted RMS norm sqrt(mean((v_i / sc_i)^2)).
#[inline]
pub(crate) fn rms(v: &[f64], sc: &[f64]) -> f64 {
    let s: f64 = v.iter().zip(sc).map(|(a, b)| (a / b) * (a / b)).sum();
    (s / v.len().max(1) as f64).sqrt()
}

/// Index of the first non-finite entry.
#[inline]
pub(crate) fn first_nonfinite(v: &[f64]) -> Option<usize> {
    v.iter().position(|x| !x.is_finite())
}

/// Smallest step the error control may ask for at time t.
#[inline]
pub(crate) fn h_floor(h_min: f64, t: f64) -> f64 {
    h_min.max(10.0 * f64::EPSILON * t.abs())
}

/// Collects the requested output while the solver advances.
pub(crate) struct Recorder<'a> {
    output: Output<'a>,
    next: usize,
    pub t: Vec<f64>,
    pub y: Vec<Vec<f64>>,
}

impl<'a> Recorder<'a> {
    pub fn new(output: Output<'a>, t0: f64, y0: &[f64]) -> Self {
        let mut r = Self {
            output,
            next: 0,
            t: Vec::new(),
            y: Vec::new(),
        };
        match output {
            Output::Steps => r.push(t0, y0.to_vec()),
            Output::Times(times) => {
                while r.next < times.len() && times[r.next] <= t0 {
                    r.push(times[r.next], y0.to_vec());
                    r.next += 1;
                }
            }
            Output::Final => {}
        }
        r
    }

    fn push(&mut self, t: f64, y: Vec<f64>) {
        self.t.push(t);
        self.y.push(y);
    }

    /// Whether any requested time lies in (t_old, t_new] (dense output needed).
    pub fn wants(&self, t_new: f64) -> bool {
        match self.output {
            Output::Times(times) => self.next < times.len() && times[self.next] <= t_new,
            _ => false,
        }
    }

    /// Records an accepted step ending at (t_new, y_new); `dense(t, out)` interpolates inside it.
    pub fn step(&mut self, t_new: f64, y_new: &[f64], mut dense: impl FnMut(f64, &mut [f64])) {
        match self.output {
            Output::Steps => self.push(t_new, y_new.to_vec()),
            Output::Times(times) => {
                while self.next < times.len() && times[self.next] <= t_new {
                    let t = times[self.next];
                    let mut y = y_new.to_vec();
                    if t < t_new {
                        dense(t, &mut y);
                    }
                    self.push(t, y);
                    self.next += 1;
                }
            }
            Output::Final => {}
        }
    }

    pub fn finish(
        self,
        status: Status,
        stats: Stats,
        t: f64,
        y: Vec<f64>,
        h_next: f64,
    ) -> Solution {
        Solution {
            status,
            stats,
            t: self.t,
            y: self.y,
            t_final: t,
            y_final: y,
            h_next,
        }
    }
}
