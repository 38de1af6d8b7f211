//! Hilltop problem files as a library: schema ([`schema`]), diagnostics with file, line and
//! column ([`diag`]), resolution into a checked [`Problem`] ([`load`], [`from_text`]), the
//! optimal-control problem and initial guess built from it ([`build_ocp`], [`build_guess`]),
//! the staged solve ([`solve::run_stages`]), forward simulation and the re-simulation check
//! ([`simulate`]), the muscle curves ([`curves`]), the geometry of a solution for drawing
//! ([`animate`]), and the writers ([`sto`] for OpenSim storage files, [`output`] for CSV and
//! atomic files, [`plot`] for SVG, [`animation`] for `animation.html` and `strobe.svg`).
//!
//! The format is documented key by key in `docs/problem-format.md`.
//!
//! # Example: load, solve, read the trajectory
//! ```
//! use hilltop_problem::solve::{RunOptions, run_stages};
//!
//! let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
//! let mut problem = hilltop_problem::load(&root.join("problems/hanging_mass.toml"))?;
//! problem.stages[0].transcription.intervals = 20; // a coarser mesh than the file's 50
//! let run = run_stages(&problem, None, &RunOptions::default())?;
//! assert!(run.success(&problem));
//! let tr = &run.last().trajectories[0]; // the first (only) phase
//! let y = tr.state_names.iter().position(|n| n == "y").unwrap(); // depth of the mass [m]
//! let (t_end, y_end) = (tr.time[tr.time.len() - 1], tr.states[tr.time.len() - 1][y]);
//! assert!((y_end - 0.27).abs() < 1e-6, "ends at {y_end} m at {t_end} s");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod animate;
pub mod animation;
pub mod build;
pub mod curves;
pub mod diag;
pub mod error;
pub mod exit;
pub mod grf;
pub mod memory;
pub mod model;
pub mod names;
pub mod output;
pub mod plot;
pub mod resolve;
pub mod schema;
pub mod simulate;
pub mod solve;
pub mod sto;
pub mod terms;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use hilltop_collocation::{Bounds, Duration, Periodic, Transcription};
use hilltop_sqp::SqpSettings;

pub use build::{
    GuessSources, build_guess, build_guess_sources, build_ocp, describe_guess, guess_from_table,
    guess_from_table_sources,
};
pub use diag::Diagnostic;
pub use error::OutputError;
pub use exit::Failure;
pub use model::ResolvedModel;
use schema::{GoalKind, GuessKind};
use terms::Reference;

use crate::sto::{DataTable, Labels};

/// A checked problem: every name resolved, every file read, every number checked.
#[derive(Clone, Debug)]
pub struct Problem {
    /// Problem name.
    pub name: String,
    /// Description (source data).
    pub description: String,
    /// The problem file as given on the command line.
    pub source: String,
    /// Directory relative paths are resolved against.
    pub dir: PathBuf,
    /// FNV-1a 64-bit hash of the problem file and every file it reads.
    pub hash: u64,
    /// Files read besides the problem file.
    pub files: Vec<PathBuf>,
    /// Skeleton and muscles.
    pub model: ResolvedModel,
    /// How the dynamics were built (for summaries).
    pub backend: String,
    /// The implicit dynamics (variable names of hilltop-model).
    pub dynamics: Arc<hilltop_collocation::Model>,
    /// OpenSim labels of the variables.
    pub labels: Labels,
    /// Phases.
    pub phases: Vec<PhaseSpec>,
    /// Goals.
    pub goals: Vec<GoalSpec>,
    /// Constraints.
    pub constraints: Vec<ConstraintSpec>,
    /// Initial guess.
    pub guess: GuessSpec,
    /// Continuation stages (at least one).
    pub stages: Vec<Stage>,
    /// Every `*` pattern (and `kind:` name) of the file with what it matched, in file order
    /// (`hilltop check` prints them).
    pub patterns: Vec<PatternUse>,
    /// The ground reactions the solution is compared with (`[output] grf_reference`, else the
    /// first `track_grf` goal's file).
    pub grf_reference: Option<grf::GrfReference>,
    /// Thresholds of the re-simulation check (`[resimulation]`).
    pub resimulation: simulate::ResimulationThresholds,
    /// What the loader changed and the user should know (coordinate bounds tightened to the
    /// ranges where fitted muscle paths are valid); `check`, `solve` and `simulate` print them.
    pub warnings: Vec<String>,
}

/// One pattern of the problem file and the names it matched.
#[derive(Clone, Debug, PartialEq)]
pub struct PatternUse {
    /// `file:line:column` of the pattern.
    pub at: String,
    /// Its 1-based line and column (the order of `Problem::patterns`).
    pub position: (usize, usize),
    /// Key path of the table or list holding it (`phase[0].bounds`).
    pub field: String,
    /// The pattern as written (`"fiber:*_l"`).
    pub pattern: String,
    /// Matched names, in model order.
    pub matched: Vec<String>,
    /// The matches grouped by kind (`fiber lengths m1_l, m2_l`).
    pub summary: String,
}

impl Problem {
    /// The problem hash as 16 hex digits.
    pub fn hash_hex(&self) -> String {
        format!("{:016x}", self.hash)
    }
}

/// One phase, resolved.
#[derive(Clone, Debug)]
pub struct PhaseSpec {
    /// Name.
    pub name: String,
    /// Duration.
    pub duration: Duration,
    /// Path bounds per state.
    pub state_bounds: Vec<Bounds>,
    /// Bounds per control.
    pub control_bounds: Vec<Bounds>,
    /// Start bounds per state.
    pub initial_bounds: Vec<Bounds>,
    /// End bounds per state.
    pub final_bounds: Vec<Bounds>,
    /// Residual rows at equilibrium at the start.
    pub equilibrium: Vec<usize>,
    /// Periodicity / symmetry rows.
    pub periodicity: Vec<Periodic>,
    /// Link rows to the previous phase (`None`: unlinked, the first phase or `link = "none"`;
    /// a linked phase's time also starts where the previous phase ends).
    pub link: Option<Vec<hilltop_collocation::Link>>,
}

/// One goal, resolved.
#[derive(Clone, Debug)]
pub struct GoalSpec {
    /// Unique name (the objective breakdown's label).
    pub name: String,
    /// Type.
    pub kind: GoalKind,
    /// Weight.
    pub weight: f64,
    /// Phases it applies to.
    pub phases: Vec<usize>,
    /// Type-specific data.
    pub detail: GoalDetail,
}

/// One tracked state.
#[derive(Clone, Debug)]
pub struct TrackItem {
    /// State index.
    pub state: usize,
    /// Weight factor.
    pub factor: f64,
    /// Reference (SI units).
    pub reference: Reference,
}

/// One tracked ground-reaction force component.
#[derive(Clone, Debug)]
pub struct GrfTrackItem {
    /// The column label (e.g. `ground_force_r_vy`).
    pub label: String,
    /// Contact group index ([`hilltop_body::Model::contact_groups`]).
    pub group: usize,
    /// `Vx` or `Vy`.
    pub component: grf::Component,
    /// Weight factor.
    pub factor: f64,
    /// Measured force \[N\].
    pub reference: Reference,
}

/// Type-specific goal data.
#[derive(Clone, Debug)]
pub enum GoalDetail {
    /// `(control, weight factor)`.
    Effort {
        /// Controls and factors.
        controls: Vec<(usize, f64)>,
    },
    /// Tracked states.
    TrackStates {
        /// Items.
        items: Vec<TrackItem>,
    },
    /// Torque tracking.
    TrackTorque {
        /// Coordinate index.
        coordinate: usize,
        /// Body muscle indices crossing it.
        muscles: Vec<usize>,
        /// Measured torque.
        reference: Reference,
    },
    /// Ground-reaction force tracking.
    TrackGrf {
        /// Tracked components.
        items: Vec<GrfTrackItem>,
    },
    /// Metabolic energy.
    Metabolic {
        /// Muscle indices.
        muscles: Vec<usize>,
        /// Divisor (1 or the model mass).
        scale: f64,
    },
    /// Final time.
    FinalTime,
}

/// One constraint, resolved.
#[derive(Clone, Debug)]
pub struct ConstraintSpec {
    /// Name.
    pub name: String,
    /// Phases.
    pub phases: Vec<usize>,
    /// The coordinate's state index.
    pub state: usize,
    /// Lower bound of the average speed.
    pub min: f64,
    /// Upper bound.
    pub max: f64,
}

/// A guess file, read and parsed.
#[derive(Clone, Debug)]
pub struct GuessFile {
    /// Where it was read from.
    pub path: PathBuf,
    /// Its table.
    pub table: DataTable,
    /// The exact trajectory when it is a complete Hilltop solution of this model.
    pub exact: Option<hilltop_collocation::Trajectory>,
}

/// The initial guess, resolved.
#[derive(Clone, Debug)]
pub struct GuessSpec {
    /// Type.
    pub kind: GuessKind,
    /// Constant values per variable (states, then controls).
    pub values: Vec<Option<f64>>,
    /// Start values per state.
    pub start: Vec<Option<f64>>,
    /// End values per state.
    pub end: Vec<Option<f64>>,
    /// Coordinate speeds take the coordinate's average rate.
    pub average_speeds: bool,
    /// Every fiber length at static equilibrium (`fibers = "equilibrium"`; of a file guess,
    /// every one the file has no column for).
    pub fiber_equilibrium: bool,
    /// The fiber states the guess gives no value, put at static equilibrium by the default
    /// rule (`fibers = "auto"`; empty otherwise). A file guess equilibrates those of them the
    /// file has no column for.
    pub default_fibers: Vec<String>,
    /// The file of a `file` guess.
    pub file: Option<GuessFile>,
}

/// A continuation stage.
#[derive(Clone, Debug, PartialEq)]
pub struct Stage {
    /// Scheme and mesh.
    pub transcription: Transcription,
    /// Solver settings.
    pub settings: SqpSettings,
}

/// Reads and checks a problem file.
pub fn load(path: &Path) -> Result<Problem, Diagnostic> {
    let name = path.display().to_string();
    let text = Diagnostic::read_text(path, "the problem file")?;
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    from_text(&text, &name, dir)
}

/// Runs the loader and everything `check` does after it on arbitrary bytes, for fuzzing
/// (`fuzz/` and `tests/fuzz_loader.rs`): any input must give `Ok` or a diagnostic, never a
/// panic. Meshes above 200 intervals are not transcribed (to keep runs short). Returns whether
/// the input loaded.
pub fn fuzz_one(data: &[u8], dir: &Path) -> bool {
    let Ok(text) = std::str::from_utf8(data) else {
        return false;
    };
    match from_text(text, "fuzz.toml", dir) {
        Ok(p) => {
            let ocp = build_ocp(&p);
            let guess = build_guess(&p, &ocp, None);
            for st in &p.stages {
                if st.transcription.intervals <= 200
                    && let Ok(nlp) =
                        hilltop_collocation::CollocationNlp::new(&ocp, st.transcription)
                    && let Ok(g) = &guess
                {
                    let _ = nlp.initial_guess(g);
                }
            }
            true
        }
        Err(d) => {
            let _ = d.to_string();
            false
        }
    }
}

/// Checks problem-file `text`; `name` appears in messages, `dir` resolves relative paths.
pub fn from_text(text: &str, name: &str, dir: &Path) -> Result<Problem, Diagnostic> {
    resolve::resolve(text, name, dir)
}
