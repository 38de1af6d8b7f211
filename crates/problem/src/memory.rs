//! A memory estimate before anything large is allocated: `check` and `solve` refuse a problem
//! whose NLP would not fit ([`check_limit`]), instead of swapping for minutes.
//!
//! The sizes of a stage's NLP are affine in the number of intervals N (every scheme adds the
//! same blocks per interval; endpoint, equilibrium, periodicity rows and priors are constant),
//! so they are extrapolated exactly from two tiny transcriptions (N = 2 and N = 4) without
//! building the real one. Peak memory is then [`BASE_BYTES`] plus [`BYTES_PER_NONZERO`] per
//! stored Jacobian and Hessian entry.
//!
//! Calibration (debug build, `/usr/bin/time -v`, maximum resident set size; the pendulum
//! example, backward Euler, 3 SQP iterations so that Clarabel's factorizations are included):
//! N = 2000 (44 006 Jacobian + 60 012 Hessian entries): 112 MB, estimate 116 MB;
//! N = 8000 (176 006 + 240 012): 411 MB, estimate 412 MB; `check` alone at N = 100 000
//! (5.2 10^6 entries) peaks at 1.27 GB, below the solve's estimate of 4.96 GB, as it should.
//! The slope, about 950 bytes per entry, covers the NLP's maps and values, the SQP's copies
//! and Clarabel's KKT matrix and factor.

use hilltop_collocation::{CollocationNlp, NlpSizes, Ocp, Transcription};

use crate::exit::Failure;
use crate::{Diagnostic, Problem};

/// Fixed part of the estimate [bytes]: the program, the model, the problem.
pub const BASE_BYTES: u64 = 16 << 20;

/// Peak bytes per stored Jacobian or Hessian (upper triangle) entry (see the module docs).
pub const BYTES_PER_NONZERO: u64 = 950;

/// The default limit as a fraction of physical memory.
pub const DEFAULT_FRACTION: f64 = 0.75;

/// The default limit when physical memory is unknown (no `/proc/meminfo`) [bytes]: 8 GiB.
pub const FALLBACK_LIMIT: u64 = 8 << 30;

/// One GiB [bytes].
pub const GIB: f64 = (1u64 << 30) as f64;

/// The estimate of one stage.
#[derive(Clone, Debug, PartialEq)]
pub struct StageEstimate {
    /// Scheme and mesh.
    pub transcription: Transcription,
    /// The NLP's sizes, extrapolated from N = 2 and N = 4 (exact for affine growth).
    pub sizes: NlpSizes,
    /// Estimated peak memory of the solve [bytes].
    pub bytes: u64,
}

/// A memory limit and where it came from.
#[derive(Clone, Debug, PartialEq)]
pub struct MemoryLimit {
    /// The limit [bytes].
    pub bytes: u64,
    /// Where it came from, for messages (e.g. "75% of 23.5 GiB physical memory").
    pub source: String,
}

impl MemoryLimit {
    /// A limit given in GiB (`--memory-limit`).
    pub fn gib(gib: f64) -> Self {
        MemoryLimit {
            bytes: (gib * GIB) as u64,
            source: "--memory-limit".into(),
        }
    }

    /// The default: [`DEFAULT_FRACTION`] of `MemTotal` in `/proc/meminfo`, else
    /// [`FALLBACK_LIMIT`].
    pub fn default_limit() -> Self {
        match physical_memory() {
            Some(total) => MemoryLimit {
                bytes: (total as f64 * DEFAULT_FRACTION) as u64,
                source: format!(
                    "{:.0}% of {:.1} GiB physical memory",
                    DEFAULT_FRACTION * 100.0,
                    total as f64 / GIB
                ),
            },
            None => MemoryLimit {
                bytes: FALLBACK_LIMIT,
                source: "the default, physical memory unknown".into(),
            },
        }
    }
}

/// Physical memory [bytes] from `/proc/meminfo` (`MemTotal: ... kB`).
pub fn physical_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The estimate for `sizes` [bytes].
pub fn bytes_for(sizes: &NlpSizes) -> u64 {
    BASE_BYTES + BYTES_PER_NONZERO * (sizes.jacobian_nnz + sizes.hessian_nnz) as u64
}

/// Estimates every stage of `p` with its `ocp` ([`crate::build_ocp`]; two tiny transcriptions per
/// stage; milliseconds).
pub fn estimate(p: &Problem, ocp: &Ocp) -> Result<Vec<StageEstimate>, Failure> {
    let small = |t: Transcription, n: usize| -> Result<NlpSizes, Failure> {
        let t = Transcription { intervals: n, ..t };
        CollocationNlp::new(ocp, t)
            .map(|nlp| nlp.sizes())
            .map_err(|e| {
                Failure::from(Diagnostic::file(
                    &p.source,
                    format!("the problem cannot be transcribed: {e}"),
                ))
            })
    };
    p.stages
        .iter()
        .map(|st| {
            let t = st.transcription;
            let (a, b) = (small(t, 2)?, small(t, 4)?);
            // s(N) = s(2) + (N - 2) (s(4) - s(2)) / 2, saturating for absurd N.
            let ext = |f: fn(&NlpSizes) -> usize| -> usize {
                let per = f(&b).saturating_sub(f(&a)) / 2;
                f(&a).saturating_add(per.saturating_mul(t.intervals.saturating_sub(2)))
            };
            let sizes = NlpSizes {
                variables: ext(|s| s.variables),
                constraints: ext(|s| s.constraints),
                jacobian_nnz: ext(|s| s.jacobian_nnz),
                hessian_nnz: ext(|s| s.hessian_nnz),
                instances: ext(|s| s.instances),
                hessian_blocks: ext(|s| s.hessian_blocks),
            };
            Ok(StageEstimate {
                transcription: t,
                bytes: bytes_for(&sizes),
                sizes,
            })
        })
        .collect()
}

/// Estimates every stage and refuses (bad input, exit 3) the first whose estimate exceeds
/// `limit`, naming the stage, its size, the estimate and the limit.
pub fn check_limit(
    p: &Problem,
    ocp: &Ocp,
    limit: &MemoryLimit,
) -> Result<Vec<StageEstimate>, Failure> {
    let est = estimate(p, ocp)?;
    for (k, e) in est.iter().enumerate() {
        if e.bytes > limit.bytes {
            return Err(Failure::from(Diagnostic::file(
                &p.source,
                format!(
                    "stage {}/{} ({} N = {}: {} variables, {} Jacobian and {} Hessian nonzeros) \
                     needs an estimated {:.1} GiB of memory, more than the limit of {:.1} GiB \
                     ({}); use fewer intervals or raise the limit with --memory-limit GIB",
                    k + 1,
                    est.len(),
                    e.transcription.scheme.name(),
                    e.transcription.intervals,
                    e.sizes.variables,
                    e.sizes.jacobian_nnz,
                    e.sizes.hessian_nnz,
                    e.bytes as f64 / GIB,
                    limit.bytes as f64 / GIB,
                    limit.source
                ),
            )));
        }
    }
    Ok(est)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build_ocp;

    /// The extrapolated sizes equal the real transcription's at N = 50 for every scheme
    /// (reference: `CollocationNlp::new` at N = 50).
    #[test]
    fn extrapolated_sizes_are_exact() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../problems");
        for f in ["pendulum.toml", "hanging_mass.toml"] {
            let mut p = crate::load(&root.join(f)).unwrap();
            for scheme in [
                hilltop_collocation::Scheme::BackwardEuler,
                hilltop_collocation::Scheme::Trapezoidal,
                hilltop_collocation::Scheme::Midpoint,
            ] {
                for st in &mut p.stages {
                    st.transcription = Transcription {
                        scheme,
                        intervals: 50,
                    };
                }
                let ocp = build_ocp(&p);
                let e = estimate(&p, &ocp).unwrap();
                let real = CollocationNlp::new(&ocp, p.stages[0].transcription)
                    .unwrap()
                    .sizes();
                assert_eq!(e[0].sizes, real, "{f} {scheme:?}");
                assert_eq!(e[0].bytes, bytes_for(&real));
            }
        }
    }

    #[test]
    fn limits() {
        assert_eq!(MemoryLimit::gib(2.0).bytes, 2 << 30);
        let d = MemoryLimit::default_limit();
        assert!(d.bytes > 0);
        if let Some(total) = physical_memory() {
            assert_eq!(d.bytes, (total as f64 * 0.75) as u64);
        }
    }
}
