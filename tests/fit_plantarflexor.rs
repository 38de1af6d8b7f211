//! The real plantar-flexor fit (problems/fit_plantarflexor.toml: one participant's MVCs at 9
//! ankle angles, repetition 1 fitted, repetition 2 predicted) converges to plausible values.

use hilltop_fit as fit;

/// References: the library values the fit starts from (soleus + gastrocnemius, F_o = 7637 N,
/// L_o 0.05-0.06 m, L_u 0.25 m for the soleus; gait10dof18musc) for plausibility, and the
/// measured repetition-2 torques for the prediction error.
#[test]
fn plantarflexor_fit_converges_and_predicts_repetition_two() {
    let mut p = fit::load(std::path::Path::new("problems/fit_plantarflexor.toml")).unwrap();
    p.settings.multistart = 0; // the documented run uses 3 starts; they agree to 1e-9
    let r = fit::fit(&p).unwrap();
    assert!(r.success, "status {}", r.status);
    let v = |n: &str| r.params.iter().find(|q| q.name == n).unwrap();
    let (f, lo, ls) = (v("f_max"), v("l_opt"), v("l_slack"));
    assert!((4000.0..12000.0).contains(&f.value), "F_o {}", f.value);
    assert!((0.035..0.07).contains(&lo.value), "L_o {}", lo.value);
    assert!((0.22..0.29).contains(&ls.value), "L_u {}", ls.value);
    for q in [f, lo, ls] {
        let (a, b) = q.interval.expect("interval");
        assert!(a < q.value && q.value < b && !q.on_bound, "{}", q.name);
    }
    assert_eq!(r.trials.len(), 9);
    assert_eq!(r.predictions.len(), 9);
    let peak = r.predictions.iter().map(|t| t.peak).sum::<f64>() / 9.0;
    let pred = fit::report::pooled_rms(&r.predictions);
    let fitted = fit::report::pooled_rms(&r.trials);
    // numbers documented in docs/fit-format.md: fit 8.1 N m, prediction 12.0 N m
    assert!(fitted < 0.05 * peak, "fit RMS {fitted} vs mean peak {peak}");
    assert!(
        pred < 0.08 * peak,
        "prediction RMS {pred} vs mean peak {peak}"
    );
    // the torque-angle relation across trials is captured
    assert!(fit::report::pooled_r2(&r.predictions) > 0.9);
}
