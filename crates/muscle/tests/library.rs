//! The parameter library against the source data. Reference numbers are retyped from the source
//! CSVs (opensim-models, Ward et al. 2009 transcription, csu-hmc/gait2d; see
//! problems/data/muscle_library/SOURCE.md), so a parsing or unit mistake shows up here.

use hilltop_muscle::library::{self, LibrarySource};
use hilltop_muscle::{Muscle, MuscleModel, convert};

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-12)
}

#[test]
fn library_parses_and_every_entry_is_valid() {
    let entries = library::entries().expect("embedded data parses");
    // 9 gait10dof18musc + 40 Rajagopal2016 + 13 Ward 2009 + 8 gait2d (right side only)
    assert_eq!(entries.len(), 70);
    for e in entries {
        e.params.validate().unwrap();
        assert!(e.name.starts_with(e.source.prefix()));
        // and every entry makes a usable muscle: static equilibrium exists at a stretched length
        let m = Muscle::new(e.params, MuscleModel::default()).unwrap();
        let lm = e.params.l_slack * 1.01 + e.params.l_opt * e.params.pennation_opt.cos();
        let l = m.equilibrium_fiber_length(0.5, lm).unwrap();
        assert!(l > 0.3 && l < 2.0, "{}: l = {l}", e.name);
    }
    assert_eq!(library::names().len(), 70);
    assert!(library::get("no/such").is_none());
}

#[test]
fn gait10dof18musc_soleus_and_vasti() {
    // gait10dof18musc_muscles.csv: soleus_r 5137 N, 0.05 m, 0.25 m, 0.43633231 rad;
    // subject01_metabolics_muscles.csv: ratio_slow_twitch_fibers 0.8 -> FT = 0.2
    let p = library::get("gait10dof18musc/soleus_r").unwrap();
    assert_eq!((p.f_max, p.l_opt, p.l_slack), (5137.0, 0.05, 0.25));
    assert!(close(p.pennation_opt, 0.43633231, 1e-12));
    assert!(close(p.ft, 0.2, 1e-12));
    let e = library::entry("gait10dof18musc/soleus_r").unwrap();
    assert!(e.ft_from_data && e.source == LibrarySource::Gait10dof18musc);
    // vasti_r 5000 N, 0.087 m, 0.136 m, 0.05235988 rad, slow-twitch 0.5
    let p = library::get("gait10dof18musc/vasti_r").unwrap();
    assert_eq!((p.f_max, p.l_opt, p.l_slack), (5000.0, 0.087, 0.136));
    assert!(close(p.pennation_opt, 0.05235988, 1e-12) && close(p.ft, 0.5, 1e-12));
    // tib_ant_r slow-twitch 0.7 -> FT 0.3
    assert!(close(
        library::get("gait10dof18musc/tib_ant_r").unwrap().ft,
        0.3,
        1e-12
    ));
}

#[test]
fn rajagopal2016_entries() {
    // Rajagopal2016_muscles.csv: vaslat_r 5148.7672131147601 N, 0.0994 m, 0.22060128483460301 m, 0.25286729 rad
    let p = library::get("rajagopal2016/vaslat_r").unwrap();
    assert!(close(p.f_max, 5_148.767_213_114_76, 1e-12));
    assert!(close(p.l_opt, 0.0994, 1e-12) && close(p.l_slack, 0.220601284834603, 1e-12));
    assert!(close(p.pennation_opt, 0.25286729, 1e-12));
    // glmin2_r has zero pennation; left-side muscles are not listed
    assert_eq!(
        library::get("rajagopal2016/glmin2_r")
            .unwrap()
            .pennation_opt,
        0.0
    );
    assert!(library::get("rajagopal2016/vaslat_l").is_none());
}

#[test]
fn ward2009_conversions_reproduce_rajagopal_pennation() {
    // Independent check of Eqs. 42 and 5: renormalizing Ward's pennation from the measured
    // sarcomere length to L_o reproduces the Rajagopal2016 model's pennation (built on Ward 2009)
    // for all 13 muscles, and L_o equals the model's optimal fiber length.
    let mut n = 0;
    for e in library::entries()
        .unwrap()
        .iter()
        .filter(|e| e.source == LibrarySource::Ward2009)
    {
        let raj = library::entries()
            .unwrap()
            .iter()
            .find(|r| {
                r.source == LibrarySource::Rajagopal2016 && r.params.l_slack == e.params.l_slack
            })
            .expect("L_u taken from the matching Rajagopal2016 muscle");
        assert!(
            close(e.params.l_opt, raj.params.l_opt, 1e-9),
            "{}: L_o",
            e.name
        );
        assert!(
            (e.params.pennation_opt - raj.params.pennation_opt).abs() < 2e-5,
            "{}: pennation {} vs Rajagopal {}",
            e.name,
            e.params.pennation_opt,
            raj.params.pennation_opt
        );
        n += 1;
    }
    assert_eq!(n, 13);
}

#[test]
fn ward2009_pcsa_and_force() {
    // ward2009_architecture_13_muscles.csv, soleus: PCSA 51.8 cm^2, mass 275.8 g, Lf 4.40 cm,
    // sarcomere 2.12 um, pennation 28.3 deg.
    let e = library::entry("ward2009/soleus").unwrap();
    let pcsa1 = 275.8e-3 / 1056.0 / 0.044; // Eq. 43 with V = m / rho
    assert!(close(e.pcsa.unwrap(), pcsa1, 1e-12));
    assert!(close(
        e.params.f_max,
        pcsa1 * library::DEFAULT_SPECIFIC_TENSION,
        1e-12
    )); // Eq. 44
    // Ward reports PCSA as V cos(theta) / L_f, i.e. Eq. 45: our PCSA_2 from mass, L_o and the
    // measured angle agrees with their column within 5 % for every muscle (table means of
    // per-specimen ratios, so not exactly).
    let rows = [
        ("vastus_lateralis", 35.1, 18.4),
        ("vastus_medialis", 20.6, 29.6),
        ("soleus", 51.8, 28.3),
        ("tibialis_anterior", 10.9, 9.6),
        ("medial_gastrocnemius", 21.1, 9.9),
    ];
    for (muscle, pcsa_cm2, deg) in rows {
        let e = library::entry(&format!("ward2009/{muscle}")).unwrap();
        let volume = e.pcsa.unwrap() * e.params.l_opt;
        let pcsa2 = convert::pcsa2(volume, e.params.l_opt, f64::to_radians(deg));
        assert!(
            close(pcsa2 * 1e4, pcsa_cm2, 0.05),
            "{muscle}: {} cm^2 vs {pcsa_cm2}",
            pcsa2 * 1e4
        );
    }
    // another specific tension scales F_o linearly
    let p = library::ward2009_with_specific_tension("soleus", 0.6e6).unwrap();
    assert!(close(p.f_max, pcsa1 * 0.6e6, 1e-12));
}

#[test]
fn gait2d_entries() {
    // gait2d_muscles_tidy.csv: sole 3883 N, 0.055 m, 0.245 m; vast 7403 N, 0.093 m, 0.223 m
    let p = library::get("gait2d/sole").unwrap();
    assert_eq!(
        (p.f_max, p.l_opt, p.l_slack, p.pennation_opt),
        (3883.0, 0.055, 0.245, 0.0)
    );
    let p = library::get("gait2d/vast").unwrap();
    assert_eq!((p.f_max, p.l_opt, p.l_slack), (7403.0, 0.093, 0.223));
}

#[test]
fn eq42_normalization() {
    // Eq. 42: a fiber of 5.0 cm measured at 2.25 um sarcomeres is 6.0 cm at 2.7 um.
    assert!(close(
        convert::normalized_fiber_length_2p7(5.0, 2.25),
        6.0,
        1e-12
    ));
    assert!(close(
        convert::normalized_fiber_length(5.0, 2.6, 2.6),
        5.0,
        1e-12
    ));
    // Eq. 43-45: identical at zero pennation
    assert_eq!(convert::pcsa1(2e-4, 0.1), convert::pcsa2(2e-4, 0.1, 0.0));
    assert!(close(
        convert::max_isometric_force(20e-4, 0.3e6),
        600.0,
        1e-12
    ));
}
