//! Sampled input signals (excitations, controls) evaluated at arbitrary times.

use serde::{Deserialize, Serialize};

use crate::SimError;

/// How values between samples are obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    /// Piecewise linear between samples (continuous; kinks at the samples).
    #[default]
    Linear,
    /// Zero-order hold: sample k's value on [t_k, t_(k+1)) (right-continuous steps, as a
    /// piecewise-constant excitation).
    ZeroOrderHold,
}

/// What happens outside [t_first, t_last].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Extrapolation {
    /// Hold the first value before the range and the last value after it.
    #[default]
    Clamp,
    /// Return [`SimError::OutOfRange`].
    Error,
}

/// A multi-channel signal sampled at increasing times, e.g. the excitations of several muscles
/// with a shared time column.
///
/// Lookup is a binary search, O(log samples), with no allocation. Integrate across its
/// [`Interpolated::breakpoints`] with `tstops` so no step straddles a jump or kink.
#[derive(Debug, Clone, PartialEq)]
pub struct Interpolated {
    times: Vec<f64>,
    /// Row-major: sample k, channel c at `values[k * channels + c]`.
    values: Vec<f64>,
    channels: usize,
    interpolation: Interpolation,
    extrapolation: Extrapolation,
}

impl Interpolated {
    /// A signal from sample times (strictly increasing, finite, at least one) and one row of
    /// channel values per time (all rows the same non-zero length, finite).
    pub fn new(
        times: Vec<f64>,
        rows: &[Vec<f64>],
        interpolation: Interpolation,
        extrapolation: Extrapolation,
    ) -> Result<Self, SimError> {
        let bad = |m: String| Err(SimError::InvalidSignal(m));
        if times.is_empty() {
            return bad("no samples (expected at least one time)".into());
        }
        if rows.len() != times.len() {
            return bad(format!(
                "{} times but {} rows of values (expected one row per time)",
                times.len(),
                rows.len()
            ));
        }
        let channels = rows[0].len();
        if channels == 0 {
            return bad("rows have no channels (expected at least one value per row)".into());
        }
        if let Some(k) = times.iter().position(|t| !t.is_finite()) {
            return bad(format!(
                "time of sample {k} is {} (expected finite)",
                times[k]
            ));
        }
        for (k, w) in times.windows(2).enumerate() {
            if w[1] <= w[0] {
                return bad(format!(
                    "times not strictly increasing at sample {}: {} then {} (expected t_k < t_(k+1))",
                    k + 1,
                    w[0],
                    w[1]
                ));
            }
        }
        let mut values = Vec::with_capacity(times.len() * channels);
        for (k, row) in rows.iter().enumerate() {
            if row.len() != channels {
                return bad(format!(
                    "row {k} has {} values, row 0 has {channels} (expected equal lengths)",
                    row.len()
                ));
            }
            if let Some(c) = row.iter().position(|v| !v.is_finite()) {
                return bad(format!(
                    "sample {k}, channel {c} is {} (expected finite)",
                    row[c]
                ));
            }
            values.extend_from_slice(row);
        }
        Ok(Self {
            times,
            values,
            channels,
            interpolation,
            extrapolation,
        })
    }

    /// A single-channel signal.
    pub fn scalar(
        times: Vec<f64>,
        values: &[f64],
        interpolation: Interpolation,
        extrapolation: Extrapolation,
    ) -> Result<Self, SimError> {
        let rows: Vec<Vec<f64>> = values.iter().map(|&v| vec![v]).collect();
        Self::new(times, &rows, interpolation, extrapolation)
    }

    /// Number of channels.
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Sample times (s).
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// First and last sample time (s).
    pub fn range(&self) -> (f64, f64) {
        (self.times[0], self.times[self.times.len() - 1])
    }

    /// The interpolation method.
    pub fn interpolation(&self) -> Interpolation {
        self.interpolation
    }

    fn row(&self, k: usize) -> &[f64] {
        &self.values[k * self.channels..(k + 1) * self.channels]
    }

    /// Segment index k with t_k <= t < t_(k+1), clamped to [0, len − 1].
    fn locate(&self, t: f64) -> Result<usize, SimError> {
        let (start, end) = self.range();
        if self.extrapolation == Extrapolation::Error && !(t >= start && t <= end) {
            return Err(SimError::OutOfRange { t, start, end });
        }
        // Number of samples with t_k <= t, minus one.
        Ok(self.times.partition_point(|&tk| tk <= t).saturating_sub(1))
    }

    /// All channels at time t, into `out` (length = channels).
    pub fn eval(&self, t: f64, out: &mut [f64]) -> Result<(), SimError> {
        if out.len() != self.channels {
            return Err(SimError::DimensionMismatch {
                what: "signal output",
                expected: self.channels,
                found: out.len(),
            });
        }
        let k = self.locate(t)?;
        let last = self.times.len() - 1;
        match self.interpolation {
            Interpolation::ZeroOrderHold => out.copy_from_slice(self.row(k)),
            Interpolation::Linear => {
                if k == last || t <= self.times[0] {
                    out.copy_from_slice(self.row(if k == last { last } else { 0 }));
                } else {
                    let (t0, t1) = (self.times[k], self.times[k + 1]);
                    let s = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
                    let (r0, r1) = (self.row(k), self.row(k + 1));
                    for c in 0..self.channels {
                        out[c] = r0[c] + s * (r1[c] - r0[c]);
                    }
                }
            }
        }
        Ok(())
    }

    /// One channel at time t.
    pub fn value(&self, t: f64, channel: usize) -> Result<f64, SimError> {
        if channel >= self.channels {
            return Err(SimError::InvalidInput {
                what: "signal channel",
                reason: format!("{channel} (expected < {})", self.channels),
            });
        }
        let k = self.locate(t)?;
        let last = self.times.len() - 1;
        let v = |k: usize| self.values[k * self.channels + channel];
        Ok(match self.interpolation {
            Interpolation::ZeroOrderHold => v(k),
            Interpolation::Linear if k == last => v(last),
            Interpolation::Linear if t <= self.times[0] => v(0),
            Interpolation::Linear => {
                let (t0, t1) = (self.times[k], self.times[k + 1]);
                v(k) + ((t - t0) / (t1 - t0)).clamp(0.0, 1.0) * (v(k + 1) - v(k))
            }
        })
    }

    /// Interior sample times where the signal is not smooth, for `tstops`: for zero-order hold
    /// the times where some channel jumps, for linear interpolation those where some channel's
    /// slope changes. The first and last sample times are included when the signal is not
    /// smooth there (always, unless it is constant on that side).
    pub fn breakpoints(&self) -> Vec<f64> {
        let m = self.times.len();
        let mut out = Vec::new();
        for k in 0..m {
            let kink = match self.interpolation {
                Interpolation::ZeroOrderHold => k > 0 && self.row(k) != self.row(k - 1),
                Interpolation::Linear => {
                    let slope = |j: usize, c: usize| {
                        if j == 0 || j >= m {
                            0.0 // clamped outside the range: flat
                        } else {
                            (self.values[j * self.channels + c]
                                - self.values[(j - 1) * self.channels + c])
                                / (self.times[j] - self.times[j - 1])
                        }
                    };
                    (0..self.channels).any(|c| slope(k, c) != slope(k + 1, c))
                }
            };
            if kink {
                out.push(self.times[k]);
            }
        }
        out
    }
}
