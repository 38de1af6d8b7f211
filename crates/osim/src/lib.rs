//! hilltop-osim: imports OpenSim 4.x `.osim` models as Hilltop planar model descriptions
//! ([`hilltop_body::ModelDescription`]).
//!
//! [`import`] reads the XML ([`read`]: bodies, joints with their spatial transforms,
//! coordinates and couplers, muscles with fixed, conditional and moving path points, wrap
//! objects, contact spheres, coordinate actuators), then builds the planar model ([`planar`]):
//! the kept coordinates become revolute, prismatic or planar joints; bodies joined by locked or
//! welded joints are merged; each muscle path is kept as via points where that reproduces the
//! source's 3D geometry, else fitted by a polynomial over the model's coordinate ranges. Every
//! element not imported is a [`Warning`]; every approximation is reported with its size
//! ([`Approximation`]). Nothing is dropped silently, nothing panics on user data.

pub mod error;
pub mod function;
pub mod kin;
pub mod planar;
pub mod read;
mod xml;

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

pub use error::{Location, OsimError};
use hilltop_body::ModelDescription;

/// Which plane a 3D model is reduced to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Plane {
    /// The x-y plane (OpenSim's sagittal plane: x forward, y up, rotations about z).
    Sagittal,
}

/// Import settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ImportSettings {
    /// Coordinates to keep (the others are locked at their defaults or `lock` values). `None`:
    /// all unlocked coordinates (planar models), or the in-plane ones with `plane`.
    pub keep: Option<Vec<String>>,
    /// Keep the coordinates whose motion lies in this plane (3D models).
    pub plane: Option<Plane>,
    /// Values for locked coordinates [rad or m], overriding the source defaults.
    pub lock: BTreeMap<String, f64>,
    /// Coordinate ranges overriding the source's [rad or m]; fitted paths are fitted over the
    /// model's ranges, so this is also the fit range.
    pub ranges: BTreeMap<String, [f64; 2]>,
    /// Default values of kept coordinates [rad or m] overriding the source's (e.g. a floating
    /// base's height, so the model's default pose stands on the ground). Only the written
    /// defaults change: body merging and path fits use the source's pose.
    pub defaults: BTreeMap<String, f64>,
    /// Warnings become an error ([`OsimError::Strict`]).
    pub strict: bool,
    /// Largest length error \[m\] of a via-point path against the source geometry (axis tilts,
    /// out-of-plane offsets, frozen couplings); above it the path is fitted. Default 3e-3.
    pub via_tolerance: f64,
    /// Target largest length error \[m\] of a fitted polynomial path: the lowest degree meeting
    /// it is used (else the most accurate one tried). Default 1e-4.
    pub fit_tolerance: f64,
    /// Largest angle [deg] between an axis and the plane (rotation axes: from the plane normal)
    /// for `plane = sagittal` to keep its coordinate. Default 20.
    pub plane_tolerance_deg: f64,
    /// Model name (default: the source's).
    pub name: Option<String>,
}

impl Default for ImportSettings {
    fn default() -> Self {
        Self {
            keep: None,
            plane: None,
            lock: BTreeMap::new(),
            ranges: BTreeMap::new(),
            defaults: BTreeMap::new(),
            strict: false,
            via_tolerance: 3e-3,
            fit_tolerance: 1e-4,
            plane_tolerance_deg: 20.0,
            name: None,
        }
    }
}

impl ImportSettings {
    /// Checks the numbers.
    pub fn validate(&self) -> Result<(), OsimError> {
        let bad = |m: String| Err(OsimError::Settings(m));
        if !(self.via_tolerance >= 0.0 && self.via_tolerance.is_finite()) {
            return bad(format!(
                "via_tolerance = {}, expected >= 0",
                self.via_tolerance
            ));
        }
        if !(self.fit_tolerance > 0.0 && self.fit_tolerance.is_finite()) {
            return bad(format!(
                "fit_tolerance = {}, expected > 0",
                self.fit_tolerance
            ));
        }
        if !(self.plane_tolerance_deg >= 0.0 && self.plane_tolerance_deg < 90.0) {
            return bad(format!(
                "plane_tolerance_deg = {}, expected in [0, 90)",
                self.plane_tolerance_deg
            ));
        }
        for (c, r) in &self.ranges {
            if !(r[0].is_finite() && r[1].is_finite() && r[0] < r[1]) {
                return bad(format!(
                    "range of `{c}` is [{}, {}], expected min < max",
                    r[0], r[1]
                ));
            }
        }
        for (c, v) in &self.lock {
            if !v.is_finite() {
                return bad(format!("lock value of `{c}` is {v}"));
            }
        }
        for (c, v) in &self.defaults {
            if !v.is_finite() {
                return bad(format!("default value of `{c}` is {v}"));
            }
        }
        Ok(())
    }
}

/// Kind of a warning.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum WarningKind {
    /// An element type the importer does not support; not imported.
    Unsupported,
    /// An element deliberately not imported (disabled, markers, probes, or acting only on
    /// locked coordinates).
    NotImported,
    /// Imported with an approximation stated in the message.
    Approximated,
}

/// Something of the source that is not in the model, or not as written.
#[derive(Clone, Debug, PartialEq)]
pub struct Warning {
    /// Kind.
    pub kind: WarningKind,
    /// The element.
    pub at: Location,
    /// What and why.
    pub message: String,
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} (line {}): {}",
            self.at.path, self.at.line, self.message
        )
    }
}

/// An approximation made by the importer, with its size.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Approximation {
    /// What it concerns (a joint, body or muscle name).
    pub subject: String,
    /// What was approximated and how large the effect is.
    pub message: String,
    /// The size in SI units (m or rad) for sorting and tests.
    pub size: f64,
}

impl std::fmt::Display for Approximation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.subject, self.message)
    }
}

/// How one muscle's path was imported.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PathReport {
    /// Muscle name.
    pub muscle: String,
    /// `via_points` or `polynomial`.
    pub kind: &'static str,
    /// The coordinates the path depends on.
    pub coordinates: Vec<String>,
    /// Ranges checked (via points) or fitted (polynomial).
    pub ranges: Vec<[f64; 2]>,
    /// Polynomial degree (0 for via points).
    pub degree: u32,
    /// Largest length error against the source geometry over the ranges \[m\].
    pub max_length_error: f64,
    /// Largest moment-arm error against the source geometry \[m\].
    pub max_moment_arm_error: f64,
    /// Why a polynomial was fitted (empty for via points).
    pub reason: String,
}

/// Everything the import found.
#[derive(Clone, Debug, Default)]
pub struct ImportReport {
    /// Elements not imported or imported inexactly.
    pub warnings: Vec<Warning>,
    /// Approximations with their sizes.
    pub approximations: Vec<Approximation>,
    /// Per-muscle path choice and error.
    pub paths: Vec<PathReport>,
}

/// Result of an import.
#[derive(Clone, Debug)]
pub struct Import {
    /// The planar model (validated).
    pub description: ModelDescription,
    /// What was dropped and approximated.
    pub report: ImportReport,
    /// The settings used (written into the model file's header).
    pub settings: ImportSettings,
}

impl Import {
    /// The model file text: a comment header, then the description as TOML (path points and
    /// polynomial terms one per line).
    pub fn to_toml(&self) -> Result<String, OsimError> {
        let body = self
            .description
            .to_toml_readable()
            .map_err(|e| OsimError::Planar(e.to_string()))?;
        let src = self.description.source.as_ref();
        let st = &self.settings;
        let mut opts = Vec::new();
        if let Some(k) = &st.keep {
            opts.push(format!("--keep {}", k.join(",")));
        }
        if st.plane.is_some() {
            opts.push("--plane sagittal".into());
        }
        for (c, v) in &st.lock {
            opts.push(format!("--lock {c}={v}"));
        }
        for (c, r) in &st.ranges {
            opts.push(format!("--range {c}={},{}", r[0], r[1]));
        }
        for (c, v) in &st.defaults {
            opts.push(format!("--default {c}={v}"));
        }
        if let Some(n) = &st.name {
            opts.push(format!("--name {n}"));
        }
        let header = format!(
            "# {}: imported by `hilltop import {}{}` (sha256 {}).\n# Approximations and \
             warnings are listed in [source]. Regenerate rather than edit by hand.\n",
            self.description.name,
            src.map_or("?", |s| s.file.as_str()),
            opts.iter().map(|o| format!(" {o}")).collect::<String>(),
            src.map_or("?", |s| s.sha256.as_str()),
        );
        Ok(format!("{header}{body}"))
    }
}

/// Imports an OpenSim model from its text; `file` is recorded as the source name.
pub fn import(text: &str, file: &str, settings: &ImportSettings) -> Result<Import, OsimError> {
    settings.validate()?;
    let source = read::parse(text)?;
    let hash = Sha256::digest(text.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect::<String>();
    let mut out = planar::build(&source, settings, file, &hash)?;
    out.settings = settings.clone();
    if settings.strict && !out.report.warnings.is_empty() {
        return Err(OsimError::Strict(out.report.warnings));
    }
    Ok(out)
}
