//! `hilltop curves` end to end: run the binary, then read its CSV tables back and check them against
//! the chapter's stated numbers and closed forms (cited per check).

use std::collections::HashMap;
use std::path::Path;
use std::process::{Command, Output};

fn hilltop(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hilltop"))
        .args(args)
        .output()
        .expect("run hilltop")
}

fn run_ok(args: &[&str]) {
    let out = hilltop(args);
    assert!(
        out.status.success(),
        "hilltop {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Columns of a CSV written by hilltop, by header name.
fn read_csv(path: &Path) -> HashMap<String, Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let names: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    for line in lines {
        for (c, cell) in line.split(',').enumerate() {
            cols[c].push(
                cell.parse()
                    .unwrap_or_else(|_| panic!("{}: bad number {cell}", path.display())),
            );
        }
    }
    names.into_iter().zip(cols).collect()
}

fn at(t: &HashMap<String, Vec<f64>>, xcol: &str, x: f64, ycol: &str) -> f64 {
    let xs = &t[xcol];
    let i = xs
        .iter()
        .position(|&v| (v - x).abs() < 1e-9)
        .unwrap_or_else(|| panic!("{xcol} = {x} not sampled"));
    t[ycol][i]
}

const FILES: [&str; 9] = [
    "fig2_sec.csv",
    "fig2_sec.svg",
    "fig3_activation.csv",
    "fig3_activation.svg",
    "fig4_force_length.csv",
    "fig4_force_length.svg",
    "fig5_force_velocity.csv",
    "fig5_force_velocity.svg",
    "params_used.toml",
];

#[test]
fn chapter_curves_are_written_and_sane() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("curves");
    run_ok(&["curves", "--out", out.to_str().unwrap()]);
    for f in FILES {
        let p = out.join(f);
        assert!(
            p.is_file() && std::fs::metadata(&p).unwrap().len() > 100,
            "{f} missing or empty"
        );
        if f.ends_with(".svg") {
            let svg = std::fs::read_to_string(&p).unwrap();
            assert!(
                svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
                "{f}"
            );
            assert!(
                svg.contains("<path") && svg.contains("[-]"),
                "{f}: no lines or unit labels"
            );
        }
    }
    // no temporary files left behind by the atomic writes
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), FILES.len());

    // Fig. 4, Eqs. 18-19: FL peaks at 1 at l = 1; Eq. 20 (Hatze) is 1.000 within 1e-3 there.
    let fl = read_csv(&out.join("fig4_force_length.csv"));
    assert!((at(&fl, "l_cc_over_l_o", 1.0, "fl_gaussian") - 1.0).abs() < 1e-12);
    assert!((at(&fl, "l_cc_over_l_o", 1.0, "fl_parabolic") - 1.0).abs() < 1e-12);
    assert!((at(&fl, "l_cc_over_l_o", 1.0, "fl_hatze") - 1.0).abs() < 1e-3);
    let max = fl["fl_gaussian"].iter().cloned().fold(f64::MIN, f64::max);
    assert!((max - 1.0).abs() < 1e-12);
    // parabola W_1 = 0.6: zero at l = 0.4 and beyond 1.6
    assert_eq!(at(&fl, "l_cc_over_l_o", 0.4, "fl_parabolic"), 0.0);
    // Eq. 21 (gamma = 0.15): at a = 0.05 the peak sits at l = 1 + 0.15 * 0.95
    let (l, f) = (&fl["l_cc_over_l_o"], &fl["fl_gaussian_a0.05"]);
    let ipk = (0..f.len()).max_by(|&i, &j| f[i].total_cmp(&f[j])).unwrap();
    assert!((l[ipk] - 1.1425).abs() <= 0.003, "peak at {}", l[ipk]);

    // Fig. 2, Eq. 9 text: the exponential SEC reaches F_o near 4 % extension (within 0.2 %);
    // Eq. 7: the quadratic SEC is at F_o at strain U_o = 0.04 exactly.
    let sec = read_csv(&out.join("fig2_sec.csv"));
    let (x, f9) = (&sec["l_sec_over_l_u"], &sec["f_eq9_over_f_o"]);
    let k = (1..x.len())
        .find(|&i| f9[i - 1] < 1.0 && f9[i] >= 1.0)
        .expect("Eq. 9 crosses F_o");
    let crossing = x[k - 1] + (1.0 - f9[k - 1]) * (x[k] - x[k - 1]) / (f9[k] - f9[k - 1]);
    assert!(
        (crossing - 1.04).abs() < 0.002,
        "Eq. 9 at F_o: strain {}",
        crossing - 1.0
    );
    assert!((at(&sec, "l_sec_over_l_u", 1.04, "f_eq6_over_f_o") - 1.0).abs() < 1e-9);
    assert_eq!(at(&sec, "l_sec_over_l_u", 1.0, "f_eq6_over_f_o"), 0.0);

    // Fig. 3: zero before the burst, rising toward 1 during it, faster for higher FT, falling after.
    let act = read_csv(&out.join("fig3_activation.csv"));
    let t = &act["t_s"];
    let fts = ["a_ft0.00", "a_ft0.25", "a_ft0.50", "a_ft0.75", "a_ft1.00"];
    for name in fts {
        let a = &act[name];
        for i in 1..t.len() {
            if t[i] <= 0.1 + 1e-9 {
                assert_eq!(a[i], 0.0, "{name} before the burst");
            } else if t[i] <= 0.5 + 1e-9 {
                assert!(
                    a[i] > a[i - 1] && a[i] < 1.0,
                    "{name} not rising at t = {}",
                    t[i]
                );
            } else {
                assert!(a[i] < a[i - 1], "{name} not falling at t = {}", t[i]);
            }
        }
        // Eq. 11 with u = 1 for 0.4 s: a = 1 - exp(-0.4 / tau_1) >= 1 - exp(-5) = 0.9933 (FT = 0)
        assert!(at(&act, "t_s", 0.5, name) > 0.993, "{name} at burst end");
    }
    for w in fts.windows(2) {
        assert!(
            at(&act, "t_s", 0.15, w[0]) < at(&act, "t_s", 0.15, w[1]),
            "{} vs {}",
            w[0],
            w[1]
        );
        assert!(
            at(&act, "t_s", 0.55, w[0]) > at(&act, "t_s", 0.55, w[1]),
            "decay {} vs {}",
            w[0],
            w[1]
        );
    }
    // FT = 1: tau_1 = 0.030 s (Eq. 14), so 50 ms into the burst a = 1 - exp(-0.05 / 0.03)
    assert!((at(&act, "t_s", 0.15, "a_ft1.00") - (1.0 - (-0.05f64 / 0.03).exp())).abs() < 1e-9);

    // Fig. 5 (caption values C_ecc = 1.45, FT = 0.5, v_max = 12, A_H = 2.64, B_H = -0.137):
    // McLean is 1 at v = 0 and 0 at v = -v_max (b / a = v_max, Eq. 27); Hatze at v = 0 is
    // 1.45 / 2 (1 + tanh(2.64 * 0.137)) by Eq. 30.
    let fv = read_csv(&out.join("fig5_force_velocity.csv"));
    assert!((at(&fv, "v_over_l_o_per_s", 0.0, "fv_mclean") - 1.0).abs() < 1e-12);
    assert!(at(&fv, "v_over_l_o_per_s", -12.0, "fv_mclean").abs() < 1e-12);
    let hatze0 = 1.45 / 2.0 * (1.0 + (2.64f64 * 0.137).tanh());
    assert!((at(&fv, "v_over_l_o_per_s", 0.0, "fv_hatze") - hatze0).abs() < 1e-12);
    // Eq. 29 as printed: lower activation -> larger b -> more force at a given shortening speed;
    // Eq. 28: the opposite.
    assert!(
        at(&fv, "v_over_l_o_per_s", -6.0, "fv_mclean_eq29_a0.05")
            > at(&fv, "v_over_l_o_per_s", -6.0, "fv_mclean_eq29_a1.00")
    );
    assert!(
        at(&fv, "v_over_l_o_per_s", -1.0, "fv_mclean_eq28_a0.05")
            < at(&fv, "v_over_l_o_per_s", -1.0, "fv_mclean_eq28_a1.00")
    );
    // Fig. 5c: higher FT, more force at a given shortening speed
    assert!(
        at(&fv, "v_over_l_o_per_s", -3.0, "fv_mclean_ft0.00")
            < at(&fv, "v_over_l_o_per_s", -3.0, "fv_mclean_ft1.00")
    );
    // lengthening: below C_ecc on the hyperbolic branch, all curves rising
    for v in &fv["fv_mclean"] {
        assert!(v.is_finite());
    }
    let m = &fv["fv_mclean"];
    assert!(
        m.windows(2).all(|w| w[1] > w[0]),
        "McLean FV must increase with velocity"
    );
}

#[test]
fn library_muscle_and_params_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("soleus");
    run_ok(&[
        "curves",
        "--out",
        out.to_str().unwrap(),
        "--muscle",
        "gait10dof18musc/soleus_r",
    ]);
    // gait10dof18musc soleus_r: F_o = 5137 N, L_u = 0.25 m (source CSV); Eq. 8 at strain U_o
    // carries F_o + K_0 U_o L_u = 5137 + 10 * 0.04 * 0.25 N.
    let sec = read_csv(&out.join("fig2_sec.csv"));
    assert!((at(&sec, "l_sec_over_l_u", 1.04, "f_eq8_n") - (5137.0 + 0.1)).abs() < 1e-6);
    assert!((at(&sec, "l_sec_over_l_u", 1.04, "l_sec_m") - 0.26).abs() < 1e-12);
    let used = std::fs::read_to_string(out.join("params_used.toml")).unwrap();
    assert!(
        used.contains("f_max = 5137.0") && used.contains("gait10dof18musc/soleus_r"),
        "{used}"
    );
    // its FT = 0.2 (slow-twitch ratio 0.8) sets the muscle's own activation column: Eq. 14
    // tau_1 = 0.080 - 0.050 * 0.2 = 0.070 s
    let act = read_csv(&out.join("fig3_activation.csv"));
    assert!((at(&act, "t_s", 0.2, "a_muscle") - (1.0 - (-0.1f64 / 0.070).exp())).abs() < 1e-9);

    // a parameter file
    let file = dir.path().join("m.toml");
    std::fs::write(&file, "f_max = 800.0\nl_slack = 0.3\nu0 = 0.05\n").unwrap();
    let out2 = dir.path().join("file");
    run_ok(&[
        "curves",
        "--out",
        out2.to_str().unwrap(),
        "--params",
        file.to_str().unwrap(),
    ]);
    let sec = read_csv(&out2.join("fig2_sec.csv"));
    assert!(
        (at(&sec, "l_sec_over_l_u", 1.05, "f_eq6_over_f_o") - 1.0).abs() < 1e-9,
        "Eq. 7 at U_o = 0.05"
    );
}

#[test]
fn bad_input_gives_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x");
    let o = out.to_str().unwrap();

    let file = dir.path().join("bad.toml");
    std::fs::write(&file, "f_max = 800.0\n# comment\nl_opt = -0.1\n").unwrap();
    let r = hilltop(&["curves", "--out", o, "--params", file.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success());
    assert!(
        err.contains("bad.toml:3") && err.contains("`l_opt`") && err.contains("> 0"),
        "{err}"
    );

    std::fs::write(&file, "f_max = 800.0\nlopt = 0.1\n").unwrap();
    let r = hilltop(&["curves", "--out", o, "--params", file.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("bad.toml:2") && err.contains("lopt"),
        "{err}"
    );

    let r = hilltop(&[
        "curves",
        "--out",
        o,
        "--params",
        dir.path().join("missing.toml").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success() && err.contains("missing.toml"), "{err}");

    // Bad input exits 3 like every other command (issue 13, item 9: it was 1), named by its
    // argument; `-o` is the short form of `--out` as in solve/simulate/fit.
    let r = hilltop(&["curves", "-o", o, "--muscle", "solues"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("error: --muscle: unknown muscle `solues`"),
        "{err}"
    );
    assert_eq!(r.status.code(), Some(3), "{err}");
    std::fs::write(&file, "f_max = 800.0\nlopt = 0.1\n").unwrap();
    let r = hilltop(&["curves", "-o", o, "--params", file.to_str().unwrap()]);
    assert_eq!(
        r.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );

    let r = hilltop(&[
        "curves", "--out", o, "--muscle", "soleus", "--params", "x.toml",
    ]);
    assert_eq!(r.status.code(), Some(2), "clap usage error");
    // nothing was written by the failed runs
    assert!(!out.exists());
}

#[test]
fn list_muscles_prints_the_library() {
    let r = hilltop(&["curves", "--list-muscles"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let names: Vec<String> = String::from_utf8_lossy(&r.stdout)
        .lines()
        .map(str::to_string)
        .collect();
    // 9 gait10dof18musc + 40 Rajagopal2016 + 13 Ward 2009 + 8 gait2d right-leg muscles
    assert_eq!(names.len(), 70);
    assert!(
        names.iter().any(|n| n == "gait10dof18musc/soleus_r")
            && names.iter().any(|n| n == "gait2d/vast")
    );
    // without --out or --list-muscles it is a usage error
    assert_eq!(hilltop(&["curves"]).status.code(), Some(2));
}

#[test]
fn closed_stdout_is_not_a_panic() {
    // `hilltop curves --list-muscles | head -0`: the reader is gone before the first line is
    // written (closed right after spawning, long before the process gets to print).
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_hilltop"))
        .args(["curves", "--list-muscles"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_ne!(out.status.code(), Some(101), "{err}");
}
