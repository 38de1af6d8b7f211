//! Named lower-limb muscle parameter sets, built from public data copied into
//! `problems/data/muscle_library/` (see its SOURCE.md for origins and licenses) and embedded at
//! compile time.
//!
//! Names are `<source>/<muscle>`: `gait10dof18musc/soleus_r`, `rajagopal2016/vaslat_r`,
//! `ward2009/soleus`, `gait2d/sole`. Each entry fills the chapter's five parameters (L_o, pennation,
//! PCSA or F_o, L_u, FT; "Hill Model Parameters" section); everything else stays at the
//! [`MuscleParams::DEFAULT`] values (the OpenSim models' own `v_max`, time constants and tendon
//! strain belong to other muscle formalisms and are not carried over).
//!
//! - `gait10dof18musc` (OpenSim, 9 right-leg muscles): F_o, L_o, L_u, pennation; FT from the
//!   Umberger probe of the same muscles in `subject01_metabolics` (`FT = 1 - slow-twitch ratio`).
//! - `rajagopal2016` (OpenSim, 40 right-leg muscles): F_o, L_o, L_u, pennation; FT not given (0.5).
//! - `ward2009` (13 muscles, Ward et al. 2009 via an unverified transcription): the fiber length
//!   column is Ward's fiber length *normalized to 2.7 um* (it equals Rajagopal2016's L_o for all 13
//!   muscles), so L_o is that value; the pennation at L_o follows from the measured sarcomere length
//!   by Eq. 42 (measured fiber = L_o L_Sm / 2.7 um) and constant thickness (Eq. 5); PCSA is
//!   `PCSA_1 = V / L_o` (Eq. 43) with `V` = mass / 1056 kg/m^3, and `F_o = PCSA_1 sigma` (Eq. 44)
//!   with `sigma` = [`DEFAULT_SPECIFIC_TENSION`]. Ward gives no tendon length: L_u is
//!   Rajagopal2016's value for the same muscle (that model is built on Ward 2009). FT not given.
//! - `gait2d` (Gerritsen et al. 1998 via csu-hmc/gait2d, 8 lumped muscles): F_o, L_o, L_u;
//!   no pennation; FT not given.

use std::sync::LazyLock;

use crate::{MuscleError, MuscleParams, convert};

/// Specific tension used for the Ward 2009 entries [Pa]: 32.5 N/cm^2, the middle of the
/// 25-40 N/cm^2 range the chapter says most studies report (Eq. 44).
pub const DEFAULT_SPECIFIC_TENSION: f64 = 0.325e6;

/// Muscle density [kg/m^3] used to turn Ward's masses into volumes (Eq. 43).
pub const MUSCLE_DENSITY: f64 = 1056.0;

const GAIT10: &str =
    include_str!("../../../problems/data/muscle_library/gait10dof18musc_muscles.csv");
const SUBJECT01: &str =
    include_str!("../../../problems/data/muscle_library/subject01_metabolics_muscles.csv");
const RAJAGOPAL: &str =
    include_str!("../../../problems/data/muscle_library/Rajagopal2016_muscles.csv");
const WARD: &str =
    include_str!("../../../problems/data/muscle_library/ward2009_architecture_13_muscles.csv");
const GAIT2D: &str = include_str!("../../../problems/data/muscle_library/gait2d_muscles_tidy.csv");

/// Where an entry's numbers come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum LibrarySource {
    /// OpenSim gait10dof18musc (with FT from subject01_metabolics).
    Gait10dof18musc,
    /// OpenSim Rajagopal2016 full-body model.
    Rajagopal2016,
    /// Ward et al. (2009) architecture (with L_u from Rajagopal2016).
    Ward2009,
    /// gait2d (Gerritsen et al. 1998).
    Gait2d,
}

impl LibrarySource {
    /// The name prefix of this source's entries.
    pub fn prefix(self) -> &'static str {
        match self {
            LibrarySource::Gait10dof18musc => "gait10dof18musc",
            LibrarySource::Rajagopal2016 => "rajagopal2016",
            LibrarySource::Ward2009 => "ward2009",
            LibrarySource::Gait2d => "gait2d",
        }
    }

    /// Citation of the data.
    pub fn citation(self) -> &'static str {
        match self {
            LibrarySource::Gait10dof18musc => {
                "OpenSim gait10dof18musc and subject01_metabolics models (opensim-models 20a888b), after Delp et al. 1990"
            }
            LibrarySource::Rajagopal2016 => {
                "Rajagopal et al. 2016, Full-body musculoskeletal model (opensim-models 20a888b)"
            }
            LibrarySource::Ward2009 => {
                "Ward, Eng, Smallwood, Lieber 2009, Clin Orthop Relat Res 467:1074 (unverified transcription); L_u from Rajagopal et al. 2016"
            }
            LibrarySource::Gait2d => {
                "Gerritsen, van den Bogert, Hulliger, Zernicke 1998, Motor Control 2:206 (csu-hmc/gait2d 44bb269)"
            }
        }
    }
}

/// One named muscle of the library.
#[derive(Clone, Debug, PartialEq)]
pub struct LibraryEntry {
    /// Qualified name `<source>/<muscle>`.
    pub name: String,
    /// Muscle name in the source data.
    pub muscle: String,
    /// Data source.
    pub source: LibrarySource,
    /// Parameters (unlisted fields at their defaults).
    pub params: MuscleParams,
    /// `PCSA_1 = V / L_o` [m^2] (Eq. 43), where the source gives volume or mass.
    pub pcsa: Option<f64>,
    /// Specific tension [Pa] used for `F_o = PCSA sigma` (Eq. 44), where F_o was derived.
    pub specific_tension: Option<f64>,
    /// Whether `params.ft` comes from data (otherwise it is the default 0.5).
    pub ft_from_data: bool,
}

static LIBRARY: LazyLock<Result<Vec<LibraryEntry>, MuscleError>> = LazyLock::new(build);

/// All entries, or the error if the embedded data cannot be parsed (a bug; tested).
pub fn entries() -> Result<&'static [LibraryEntry], MuscleError> {
    LIBRARY.as_deref().map_err(Clone::clone)
}

/// Qualified names of all entries (empty if the data failed to parse).
pub fn names() -> Vec<&'static str> {
    entries()
        .map(|e| e.iter().map(|x| x.name.as_str()).collect())
        .unwrap_or_default()
}

/// The entry with this qualified name.
pub fn entry(name: &str) -> Option<&'static LibraryEntry> {
    entries().ok()?.iter().find(|e| e.name == name)
}

/// Parameters of the entry with this qualified name.
pub fn get(name: &str) -> Option<MuscleParams> {
    entry(name).map(|e| e.params)
}

/// A Ward 2009 entry recomputed with another specific tension `sigma` [Pa] (Eq. 44).
pub fn ward2009_with_specific_tension(muscle: &str, sigma: f64) -> Option<MuscleParams> {
    let e = entry(&format!("ward2009/{muscle}"))?;
    Some(MuscleParams {
        f_max: e.pcsa? * sigma,
        ..e.params
    })
}

/// A parsed CSV table with named columns.
struct Table<'a> {
    file: &'static str,
    header: Vec<&'a str>,
    rows: Vec<(usize, Vec<&'a str>)>,
}

impl<'a> Table<'a> {
    fn parse(file: &'static str, text: &'a str) -> Result<Self, MuscleError> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let (_, head) = lines
            .next()
            .ok_or_else(|| err(file, 1, "empty file".into()))?;
        let header: Vec<&str> = head.split(',').map(str::trim).collect();
        let mut rows = Vec::new();
        for (i, line) in lines {
            let cells: Vec<&str> = line.split(',').map(str::trim).collect();
            if cells.len() != header.len() {
                return Err(err(
                    file,
                    i + 1,
                    format!("{} cells, header has {}", cells.len(), header.len()),
                ));
            }
            rows.push((i + 1, cells));
        }
        Ok(Table { file, header, rows })
    }

    fn col(&self, name: &str) -> Result<usize, MuscleError> {
        self.header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| err(self.file, 1, format!("missing column `{name}`")))
    }

    fn num(&self, line: usize, row: &[&str], col: usize) -> Result<f64, MuscleError> {
        let cell = row[col];
        cell.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| {
                err(
                    self.file,
                    line,
                    format!("column `{}`: `{cell}` is not a number", self.header[col]),
                )
            })
    }
}

fn err(file: &str, line: usize, message: String) -> MuscleError {
    MuscleError::LibraryData {
        line,
        message: format!("{file}: {message}"),
    }
}

/// The OpenSim CSV layout shared by gait10dof18musc, subject01 and Rajagopal2016.
struct OpenSimRow {
    line: usize,
    muscle: String,
    f_max: f64,
    l_opt: f64,
    l_slack: f64,
    pennation: f64,
}

fn opensim_rows(t: &Table) -> Result<Vec<OpenSimRow>, MuscleError> {
    let (m, f, lo, ls, pa) = (
        t.col("muscle")?,
        t.col("max_isometric_force_N")?,
        t.col("optimal_fiber_length_m")?,
        t.col("tendon_slack_length_m")?,
        t.col("pennation_angle_rad")?,
    );
    t.rows
        .iter()
        .filter(|(_, r)| r[m].ends_with("_r"))
        .map(|(line, r)| {
            Ok(OpenSimRow {
                line: *line,
                muscle: r[m].to_string(),
                f_max: t.num(*line, r, f)?,
                l_opt: t.num(*line, r, lo)?,
                l_slack: t.num(*line, r, ls)?,
                pennation: t.num(*line, r, pa)?,
            })
        })
        .collect()
}

fn checked(mut e: LibraryEntry, file: &str, line: usize) -> Result<LibraryEntry, MuscleError> {
    e.params
        .validate()
        .map_err(|v| err(file, line, format!("{}: {v}", e.name)))?;
    e.name = format!("{}/{}", e.source.prefix(), e.muscle);
    Ok(e)
}

fn build() -> Result<Vec<LibraryEntry>, MuscleError> {
    let mut out = Vec::new();
    let d = MuscleParams::DEFAULT;

    // gait10dof18musc with FT from subject01_metabolics
    let sub = Table::parse("subject01_metabolics_muscles.csv", SUBJECT01)?;
    let (sm, sst) = (sub.col("muscle")?, sub.col("ratio_slow_twitch_fibers")?);
    let g10 = Table::parse("gait10dof18musc_muscles.csv", GAIT10)?;
    for r in opensim_rows(&g10)? {
        let ft = match sub.rows.iter().find(|(_, row)| row[sm] == r.muscle) {
            Some((line, row)) => Some(1.0 - sub.num(*line, row, sst)?),
            None => None,
        };
        let params = MuscleParams {
            f_max: r.f_max,
            l_opt: r.l_opt,
            l_slack: r.l_slack,
            pennation_opt: r.pennation,
            ft: ft.unwrap_or(d.ft),
            ..d
        };
        let e = LibraryEntry {
            name: String::new(),
            muscle: r.muscle,
            source: LibrarySource::Gait10dof18musc,
            params,
            pcsa: None,
            specific_tension: None,
            ft_from_data: ft.is_some(),
        };
        out.push(checked(e, g10.file, r.line)?);
    }

    // Rajagopal2016
    let raj = Table::parse("Rajagopal2016_muscles.csv", RAJAGOPAL)?;
    let raj_rows = opensim_rows(&raj)?;
    for r in &raj_rows {
        let params = MuscleParams {
            f_max: r.f_max,
            l_opt: r.l_opt,
            l_slack: r.l_slack,
            pennation_opt: r.pennation,
            ..d
        };
        let e = LibraryEntry {
            name: String::new(),
            muscle: r.muscle.clone(),
            source: LibrarySource::Rajagopal2016,
            params,
            pcsa: None,
            specific_tension: None,
            ft_from_data: false,
        };
        out.push(checked(e, raj.file, r.line)?);
    }

    // Ward 2009 (+ L_u from Rajagopal2016)
    let ward = Table::parse("ward2009_architecture_13_muscles.csv", WARD)?;
    let (wm, wmass, wlf, wls, wpa) = (
        ward.col("muscle")?,
        ward.col("mass_g")?,
        ward.col("fiber_length_cm")?,
        ward.col("sarcomere_length_um")?,
        ward.col("pennation_angle_deg")?,
    );
    for (line, row) in &ward.rows {
        let muscle = row[wm];
        let raj_name = ward_to_rajagopal(muscle).ok_or_else(|| {
            err(
                ward.file,
                *line,
                format!("no Rajagopal2016 match for `{muscle}`"),
            )
        })?;
        let l_slack = raj_rows
            .iter()
            .find(|r| r.muscle == raj_name)
            .ok_or_else(|| {
                err(
                    ward.file,
                    *line,
                    format!("`{raj_name}` missing from Rajagopal2016"),
                )
            })?
            .l_slack;
        let l_opt = ward.num(*line, row, wlf)? / 100.0;
        let sarcomere = ward.num(*line, row, wls)?;
        let measured_fiber = l_opt * sarcomere / convert::OPTIMAL_SARCOMERE_LENGTH_UM;
        let pennation = convert::pennation_at_length(
            measured_fiber,
            ward.num(*line, row, wpa)?.to_radians(),
            l_opt,
        );
        let volume =
            convert::volume_from_mass(ward.num(*line, row, wmass)? / 1000.0, MUSCLE_DENSITY);
        let pcsa = convert::pcsa1(volume, l_opt);
        let params = MuscleParams {
            f_max: convert::max_isometric_force(pcsa, DEFAULT_SPECIFIC_TENSION),
            l_opt,
            l_slack,
            pennation_opt: pennation,
            ..d
        };
        let e = LibraryEntry {
            name: String::new(),
            muscle: muscle.to_string(),
            source: LibrarySource::Ward2009,
            params,
            pcsa: Some(pcsa),
            specific_tension: Some(DEFAULT_SPECIFIC_TENSION),
            ft_from_data: false,
        };
        out.push(checked(e, ward.file, *line)?);
    }

    // gait2d (Gerritsen 1998)
    let g2 = Table::parse("gait2d_muscles_tidy.csv", GAIT2D)?;
    let (gm, gf, glo, gls) = (
        g2.col("muscle")?,
        g2.col("max_isometric_force_N")?,
        g2.col("optimal_fiber_length_m")?,
        g2.col("tendon_slack_length_m")?,
    );
    for (line, row) in &g2.rows {
        let params = MuscleParams {
            f_max: g2.num(*line, row, gf)?,
            l_opt: g2.num(*line, row, glo)?,
            l_slack: g2.num(*line, row, gls)?,
            pennation_opt: 0.0,
            ..d
        };
        let e = LibraryEntry {
            name: String::new(),
            muscle: row[gm].to_string(),
            source: LibrarySource::Gait2d,
            params,
            pcsa: None,
            specific_tension: None,
            ft_from_data: false,
        };
        out.push(checked(e, g2.file, *line)?);
    }
    Ok(out)
}

/// Ward 2009 muscle names to their Rajagopal2016 counterparts (right side).
fn ward_to_rajagopal(ward: &str) -> Option<&'static str> {
    Some(match ward {
        "vastus_lateralis" => "vaslat_r",
        "vastus_medialis" => "vasmed_r",
        "vastus_intermedius" => "vasint_r",
        "rectus_femoris" => "recfem_r",
        "biceps_femoris_long_head" => "bflh_r",
        "biceps_femoris_short_head" => "bfsh_r",
        "semimembranosus" => "semimem_r",
        "semitendinosus" => "semiten_r",
        "medial_gastrocnemius" => "gasmed_r",
        "lateral_gastrocnemius" => "gaslat_r",
        "soleus" => "soleus_r",
        "peroneus_longus" => "perlong_r",
        "tibialis_anterior" => "tibant_r",
        _ => return None,
    })
}
