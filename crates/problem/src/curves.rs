//! `hilltop curves`: CSV tables and SVG plots of the chapter's Figs. 2-5 for a chosen parameter set.
//!
//! Without `--muscle`/`--params` the curves use the chapter's values (Fig. 5 with the Fig. 5a
//! caption's C_ecc = 1.45, FT = 0.5, v_max = 12, A_H = 2.64, B_H = -0.137). With a muscle, its
//! shape parameters are used instead, and the SEC table also carries absolute units.

use std::fs;
use std::path::{Path, PathBuf};

use crate::error::{Context, OutputError, Result, bail};
use hilltop_muscle::{
    MuscleError, MuscleParams, activation, force_length, force_velocity, library, sec,
};

use crate::output::{Table, write_atomic};
use crate::plot::{Dash, Figure, Legend, Panel, Series, shade};

/// Parameters for the curves and where they came from.
#[derive(Clone, Debug, PartialEq)]
pub struct CurveInputs {
    /// The parameter set.
    pub params: MuscleParams,
    /// Human-readable origin (used in plot titles).
    pub label: String,
}

impl CurveInputs {
    /// The chapter's figure parameters: defaults, with the Fig. 5a force-velocity values.
    pub fn chapter() -> Self {
        let params = MuscleParams {
            cecc: 1.45,
            ft: 0.5,
            vmax: 12.0,
            a_h: 2.64,
            b_h: -0.137,
            ..MuscleParams::DEFAULT
        };
        CurveInputs {
            params,
            label: "chapter values".into(),
        }
    }

    /// Resolve the command-line choice: a library muscle, a TOML file, or the chapter's values.
    pub fn from_args(muscle: Option<&str>, params: Option<&Path>) -> Result<Self> {
        match (muscle, params) {
            (Some(_), Some(_)) => bail!("give either --muscle or --params, not both"),
            (Some(name), None) => {
                let e = find_muscle(name)?;
                Ok(CurveInputs {
                    params: e.params,
                    label: format!("muscle {}", e.name),
                })
            }
            (None, Some(file)) => {
                let params = load_params_file(file)?;
                Ok(CurveInputs {
                    params,
                    label: format!("parameters from {}", file.display()),
                })
            }
            (None, None) => Ok(CurveInputs::chapter()),
        }
    }
}

/// Look a muscle up by qualified name (`gait10dof18musc/soleus_r`) or by an unambiguous muscle
/// name (`soleus`).
pub fn find_muscle(name: &str) -> Result<&'static library::LibraryEntry> {
    let entries = library::entries().context("the built-in muscle library is unreadable")?;
    if let Some(e) = entries.iter().find(|e| e.name == name) {
        return Ok(e);
    }
    let matches: Vec<&library::LibraryEntry> =
        entries.iter().filter(|e| e.muscle == name).collect();
    match matches.as_slice() {
        [one] => Ok(one),
        [] => {
            let near: Vec<&str> = entries
                .iter()
                .filter(|e| e.muscle.contains(name) || name.contains(e.muscle.as_str()))
                .map(|e| e.name.as_str())
                .collect();
            let hint = if near.is_empty() {
                format!(
                    "available: {}",
                    entries
                        .iter()
                        .map(|e| e.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            } else {
                format!("did you mean one of: {}", near.join(", "))
            };
            bail!("unknown muscle `{name}`; {hint}")
        }
        many => bail!(
            "muscle name `{name}` is ambiguous; use one of: {}",
            many.iter()
                .map(|e| e.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// Read a TOML file of [`MuscleParams`] fields (all optional) and validate it. Errors name the
/// file, the line and the field.
pub fn load_params_file(file: &Path) -> Result<MuscleParams> {
    let text = fs::read_to_string(file)
        .with_context(|| format!("cannot read parameter file {}", file.display()))?;
    parse_params(&text, &file.display().to_string())
}

/// Parse and validate [`MuscleParams`] TOML text; `origin` names the file in errors.
pub fn parse_params(text: &str, origin: &str) -> Result<MuscleParams> {
    let params: MuscleParams = toml::from_str(text).map_err(|e| {
        let msg = e.message().trim_end().to_string();
        match e.span() {
            Some(span) => {
                let (line, col) = line_col(text, span.start);
                let line_text = text.lines().nth(line - 1).unwrap_or("");
                let key = line_text
                    .split('=')
                    .next()
                    .map(str::trim)
                    .filter(|k| !k.is_empty() && line_text.contains('='));
                match key {
                    Some(k) => {
                        OutputError::Message(format!("{origin}:{line}:{col}: field `{k}`: {msg}"))
                    }
                    None => OutputError::Message(format!("{origin}:{line}:{col}: {msg}")),
                }
            }
            None => OutputError::Message(format!("{origin}: {msg}")),
        }
    })?;
    params.validate().map_err(|e| match &e {
        MuscleError::InvalidParameter { field, .. } => match key_line(text, field) {
            Some(line) => OutputError::Message(format!("{origin}:{line}: field `{field}`: {e}")),
            None => OutputError::Message(format!("{origin}: field `{field}` (default value): {e}")),
        },
        _ => OutputError::Message(format!("{origin}: {e}")),
    })?;
    Ok(params)
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// 1-based line on which `key = ...` is set.
fn key_line(text: &str, key: &str) -> Option<usize> {
    text.lines()
        .position(|l| {
            let l = l.trim_start();
            l.strip_prefix(key)
                .is_some_and(|rest| rest.trim_start().starts_with('='))
        })
        .map(|i| i + 1)
}

/// Evenly spaced samples `lo + i (hi - lo) / n`, `i = 0..=n` (integer-indexed: no drift).
fn grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..=n)
        .map(|i| lo + (hi - lo) * i as f64 / n as f64)
        .collect()
}

/// Activation levels of Figs. 4b and 5b ("from 0.05 to 1.00").
pub const ACTIVATIONS: [f64; 6] = [0.05, 0.2, 0.4, 0.6, 0.8, 1.0];
/// Fast-twitch fractions of Figs. 3 and 5c ("from 0.0 to 1.0").
pub const FT_VALUES: [f64; 5] = [0.0, 0.25, 0.5, 0.75, 1.0];
/// Fig. 3 excitation: zero, then a 400 ms maximal burst from 0.1 s to 0.5 s, then zero; 0.7 s long.
pub const BURST: (f64, f64, f64) = (0.1, 0.5, 0.7);

/// Fig. 2: SEC force-extension, Eq. 6, Eq. 8 and Eq. 9 (normalized and absolute).
pub fn sec_table(p: &MuscleParams) -> Result<Table> {
    let ratio = grid(0.99, 1.06, 140);
    let l: Vec<f64> = ratio.iter().map(|r| r * p.l_slack).collect();
    let f6: Vec<f64> = l
        .iter()
        .map(|&x| sec::force_quadratic(x, p.l_slack, p.f_max, p.u0))
        .collect();
    let f8: Vec<f64> = l
        .iter()
        .map(|&x| sec::force_quadratic_regularized(x, p.l_slack, p.f_max, p.u0, p.k0))
        .collect();
    let f9: Vec<f64> = l
        .iter()
        .map(|&x| sec::force_exponential(x, p.l_slack, p.f_max, p.c0, p.k2))
        .collect();
    let mut t = Table::new();
    t.push("l_sec_over_l_u", ratio)?;
    t.push("l_sec_m", l)?;
    t.push("f_eq6_over_f_o", f6.iter().map(|f| f / p.f_max).collect())?;
    t.push("f_eq8_over_f_o", f8.iter().map(|f| f / p.f_max).collect())?;
    t.push("f_eq9_over_f_o", f9.iter().map(|f| f / p.f_max).collect())?;
    t.push("f_eq8_n", f8)?;
    t.push("f_eq9_n", f9)?;
    Ok(t)
}

/// Fig. 3: activation (Eq. 11, integrated exactly per 1 ms step of constant excitation) for each
/// FT (time constants from Eqs. 14-15), plus the muscle's own time constants.
pub fn activation_table(p: &MuscleParams) -> Result<Table> {
    let (on, off, end) = BURST;
    let n = (end * 1000.0).round() as usize;
    let t: Vec<f64> = (0..=n).map(|i| i as f64 / 1000.0).collect();
    let u: Vec<f64> = t
        .iter()
        .map(|&ti| {
            if ti >= on - 1e-12 && ti < off - 1e-12 {
                1.0
            } else {
                0.0
            }
        })
        .collect();
    let run = |tau1: f64, tau2: f64| {
        let mut a = vec![0.0; t.len()];
        for i in 1..t.len() {
            a[i] = activation::step_exact(a[i - 1], u[i - 1], tau1, tau2, t[i] - t[i - 1]);
        }
        a
    };
    let mut table = Table::new();
    table.push("t_s", t.clone())?;
    table.push("excitation", u.clone())?;
    for ft in FT_VALUES {
        let (t1, t2) = activation::time_constants_from_ft(ft);
        table.push(format!("a_ft{ft:.2}"), run(t1, t2))?;
    }
    let (t1, t2) = p.time_constants();
    table.push("a_muscle", run(t1, t2))?;
    Ok(table)
}

/// Fig. 4: FL parabolic (Eq. 18), Gaussian (Eq. 19), Hatze (Eq. 20), and Gaussian with the
/// activation-dependent optimum (Eq. 21) for each activation in [`ACTIVATIONS`].
pub fn force_length_table(p: &MuscleParams) -> Result<Table> {
    let l = grid(0.3, 1.8, 300);
    let mut t = Table::new();
    t.push(
        "fl_parabolic",
        l.iter()
            .map(|&x| force_length::parabolic(x, p.w1))
            .collect(),
    )?;
    t.push(
        "fl_gaussian",
        l.iter().map(|&x| force_length::gaussian(x, p.w2)).collect(),
    )?;
    t.push(
        "fl_hatze",
        l.iter().map(|&x| force_length::hatze(x)).collect(),
    )?;
    for a in ACTIVATIONS {
        let k = force_length::optimal_length_factor(a, p.gamma);
        t.push(
            format!("fl_gaussian_a{a:.2}"),
            l.iter()
                .map(|&x| force_length::gaussian(x / k, p.w2))
                .collect(),
        )?;
    }
    t.names.insert(0, "l_cc_over_l_o".into());
    t.columns.insert(0, l);
    Ok(t)
}

/// Fig. 5: FV McLean (Eqs. 22-27) vs Hatze (Eq. 30); McLean for each activation with Eq. 29
/// (as in Fig. 5b) and Eq. 28 scaling; McLean for each FT (Eq. 26).
pub fn force_velocity_table(p: &MuscleParams) -> Result<Table> {
    let v = grid(-p.vmax, p.vmax, 480);
    let (a, b) = p.hill_constants();
    let mclean = |a: f64, b: f64, lambda: f64| -> Vec<f64> {
        v.iter()
            .map(|&x| force_velocity::mclean(x, a, b, p.cecc, p.delta, lambda))
            .collect()
    };
    let mut t = Table::new();
    t.push("v_over_l_o_per_s", v.clone())?;
    t.push("fv_mclean", mclean(a, b, 1.0))?;
    t.push(
        "fv_hatze",
        v.iter()
            .map(|&x| force_velocity::hatze(x, p.vmax, p.cecc, p.a_h, p.b_h))
            .collect(),
    )?;
    for act in ACTIVATIONS {
        t.push(
            format!("fv_mclean_eq29_a{act:.2}"),
            mclean(a, b, force_velocity::scaling_umberger(act)),
        )?;
    }
    for act in ACTIVATIONS {
        t.push(
            format!("fv_mclean_eq28_a{act:.2}"),
            mclean(a, b, force_velocity::scaling_mclean(act)),
        )?;
    }
    for ft in FT_VALUES {
        let a = force_velocity::hill_a_from_ft(ft);
        t.push(format!("fv_mclean_ft{ft:.2}"), mclean(a, p.vmax * a, 1.0))?;
    }
    Ok(t)
}

fn col(t: &Table, name: &str) -> Vec<f64> {
    t.column(name).map(<[f64]>::to_vec).unwrap_or_default()
}

fn sweep(
    t: &Table,
    x: &[f64],
    prefix: &str,
    values: &[f64],
    label: impl Fn(f64) -> String,
) -> Vec<Series> {
    values
        .iter()
        .enumerate()
        .map(|(i, &val)| {
            Series::new(label(val), x.to_vec(), col(t, &format!("{prefix}{val:.2}")))
                .color(shade(i, values.len()))
        })
        .collect()
}

/// Write every table and figure into `out` (created if missing); returns the files written.
pub fn write_curves(out: &Path, inputs: &CurveInputs) -> Result<Vec<PathBuf>> {
    fs::create_dir_all(out)
        .with_context(|| format!("cannot create output directory {}", out.display()))?;
    let p = &inputs.params;
    let who = &inputs.label;
    let mut written = Vec::new();
    let mut save = |name: &str, bytes: String| -> Result<()> {
        let path = out.join(name);
        write_atomic(&path, bytes.as_bytes())?;
        written.push(path);
        Ok(())
    };

    // Fig. 2
    let t = sec_table(p)?;
    save("fig2_sec.csv", t.to_csv())?;
    let x = col(&t, "l_sec_over_l_u");
    let panel = Panel::new(
        format!(
            "SEC force-extension (U_o = {}, C_o = {}, K_2 = {})",
            p.u0, p.c0, p.k2
        ),
        "SEC length / unloaded length L_u [-]",
        "SEC force / F_o [-]",
    )
    .with(Series::new(
        "quadratic + K_0 (Eq. 8)",
        x.clone(),
        col(&t, "f_eq8_over_f_o"),
    ))
    .with(Series::new("exponential (Eq. 9)", x, col(&t, "f_eq9_over_f_o")).dash(Dash::Dashed))
    .legend(Legend::TopLeft)
    .y_range(-0.1, 1.6);
    save(
        "fig2_sec.svg",
        Figure::new(vec![panel])
            .title(format!("Fig. 2: series elastic component ({who})"))
            .to_svg(),
    )?;

    // Fig. 3
    let t = activation_table(p)?;
    save("fig3_activation.csv", t.to_csv())?;
    let x = col(&t, "t_s");
    let mut panel = Panel::new(
        "He et al. activation, 400 ms maximal burst (Eqs. 11-15)",
        "time [s]",
        "excitation u, activation a [-]",
    )
    .with(
        Series::new("excitation", x.clone(), col(&t, "excitation"))
            .color("#555555")
            .dash(Dash::Dashed),
    )
    .legend(Legend::At(0.435, 0.3))
    .y_range(0.0, 1.1);
    panel.series.extend(sweep(&t, &x, "a_ft", &FT_VALUES, |ft| {
        format!("FT = {ft:.2}")
    }));
    save(
        "fig3_activation.svg",
        Figure::new(vec![panel])
            .title(format!("Fig. 3: activation dynamics ({who})"))
            .to_svg(),
    )?;

    // Fig. 4
    let t = force_length_table(p)?;
    save("fig4_force_length.csv", t.to_csv())?;
    let x = col(&t, "l_cc_over_l_o");
    let a = Panel::new(
        format!("(a) parabolic W_1 = {} vs Gaussian W_2 = {}", p.w1, p.w2),
        "CC length / optimal length L_o [-]",
        "FL [-]",
    )
    .with(Series::new(
        "parabolic (Eq. 18)",
        x.clone(),
        col(&t, "fl_parabolic"),
    ))
    .with(Series::new(
        "Gaussian (Eq. 19)",
        x.clone(),
        col(&t, "fl_gaussian"),
    ))
    .with(Series::new("Hatze (Eq. 20)", x.clone(), col(&t, "fl_hatze")).dash(Dash::Dotted))
    .y_range(0.0, 1.1);
    let mut b = Panel::new(
        format!(
            "(b) Gaussian, L_o depends on activation (Eq. 21, gamma = {})",
            p.gamma
        ),
        "CC length / optimal length at full activation [-]",
        "FL [-]",
    )
    .y_range(0.0, 1.1);
    b.series = sweep(&t, &x, "fl_gaussian_a", &ACTIVATIONS, |a| {
        format!("a = {a:.2}")
    });
    save(
        "fig4_force_length.svg",
        Figure::new(vec![a, b])
            .title(format!("Fig. 4: force-length ({who})"))
            .to_svg(),
    )?;

    // Fig. 5
    let t = force_velocity_table(p)?;
    save("fig5_force_velocity.csv", t.to_csv())?;
    let x = col(&t, "v_over_l_o_per_s");
    let xl = "CC velocity [L_o/s] (shortening < 0)";
    let a = Panel::new(
        format!(
            "(a) McLean vs Hatze (C_ecc = {}, FT = {}, v_max = {})",
            p.cecc, p.ft, p.vmax
        ),
        xl,
        "FV [-]",
    )
    .with(Series::new(
        "McLean (Eqs. 22-27)",
        x.clone(),
        col(&t, "fv_mclean"),
    ))
    .with(
        Series::new(
            format!("Hatze (Eq. 30, A_H = {}, B_H = {})", p.a_h, p.b_h),
            x.clone(),
            col(&t, "fv_hatze"),
        )
        .dash(Dash::Dashed),
    )
    .legend(Legend::TopLeft)
    .y_range(0.0, 1.6);
    let mut b = Panel::new(
        "(b) McLean, activation scaling Eq. 29 (as printed)",
        xl,
        "FV [-]",
    )
    .legend(Legend::BottomRight)
    .y_range(0.0, 1.6);
    b.series = sweep(&t, &x, "fv_mclean_eq29_a", &ACTIVATIONS, |a| {
        format!("a = {a:.2}")
    });
    let mut c = Panel::new("(c) McLean, fiber type (Eqs. 26-27)", xl, "FV [-]")
        .legend(Legend::BottomRight)
        .y_range(0.0, 1.6);
    c.series = sweep(&t, &x, "fv_mclean_ft", &FT_VALUES, |ft| {
        format!("FT = {ft:.2}")
    });
    let mut d = Panel::new(
        "(d) McLean, activation scaling Eq. 28 (default)",
        xl,
        "FV [-]",
    )
    .legend(Legend::BottomRight)
    .y_range(0.0, 1.6);
    d.series = sweep(&t, &x, "fv_mclean_eq28_a", &ACTIVATIONS, |a| {
        format!("a = {a:.2}")
    });
    save(
        "fig5_force_velocity.svg",
        Figure::new(vec![a, b, c, d])
            .columns(2)
            .title(format!("Fig. 5: force-velocity ({who})"))
            .to_svg(),
    )?;

    // the parameters used, for reproducibility
    let toml = toml::to_string(p).context("cannot serialize the parameters")?;
    save("params_used.toml", format!("# {who}\n{toml}"))?;
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_errors_name_line_and_field() {
        let err = parse_params("f_max = 500.0\nl_opt = \"long\"\n", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("p.toml:2:") && err.contains("`l_opt`"),
            "{err}"
        );
        let err = parse_params("f_max = 500.0\n\nlopt = 0.1\n", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("p.toml:3:") && err.contains("lopt"),
            "{err}"
        );
        let err = parse_params("f_max = 500.0\nl_opt = -0.1\n", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("p.toml:2:") && err.contains("`l_opt`") && err.contains("> 0"),
            "{err}"
        );
        let err = parse_params("ft = 1.5 # too fast\n", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("p.toml:1:") && err.contains("`ft`"),
            "{err}"
        );
        let ok = parse_params("# a comment\nf_max = 500.0\n", "p.toml").unwrap();
        assert_eq!(ok.f_max, 500.0);
    }

    #[test]
    fn muscle_lookup() {
        assert_eq!(
            find_muscle("gait10dof18musc/soleus_r")
                .unwrap()
                .params
                .f_max,
            5137.0
        );
        assert_eq!(find_muscle("soleus").unwrap().name, "ward2009/soleus");
        let err = find_muscle("soleus_r").unwrap_err().to_string();
        assert!(
            err.contains("ambiguous") && err.contains("rajagopal2016/soleus_r"),
            "{err}"
        );
        let err = find_muscle("solus").unwrap_err().to_string();
        assert!(err.contains("unknown muscle `solus`"), "{err}");
    }

    #[test]
    fn activation_is_exact_at_burst_end() {
        // constant u = 1 from a = 0 for 0.4 s: a = 1 - exp(-0.4 / tau_1) (Eq. 11 with u = 1)
        let t = activation_table(&MuscleParams::DEFAULT).unwrap();
        let i = t
            .column("t_s")
            .unwrap()
            .iter()
            .position(|&x| (x - 0.5).abs() < 1e-12)
            .unwrap();
        let a = t.column("a_ft0.00").unwrap()[i];
        assert!((a - (1.0 - (-0.4f64 / 0.080).exp())).abs() < 1e-12, "{a}");
    }
}
