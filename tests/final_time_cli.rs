//! Issue 13, item 9: a free final time is shown on the console and in summary.json
//! (`phases[].final_time`), per phase.

mod common;
use common::{hilltop, root};

/// The pendulum with a free duration in [0.4, 1.2] s and a final-time goal next to the effort:
/// summary.json's `final_time` equals the last time of solution.csv (an independent reading of
/// the written trajectory), lies inside the bounds, and the console prints it; a fixed duration
/// prints no such line and reports `free_duration = false`.
#[test]
fn free_final_time_is_reported_per_phase() {
    let dir = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(root().join("problems/pendulum.toml"))
        .unwrap()
        .replace(
            "file = \"models/",
            &format!("file = \"{}/problems/models/", root().display()),
        );
    assert!(base.contains("duration = 0.6"));
    let free = base.replace(
        "duration = 0.6",
        "duration = { min = 0.4, max = 1.2, guess = 0.6 }",
    ) + "\n[[goal]]\ntype = \"final_time\"\nweight = 0.01\n";
    for (text, is_free) in [(free, true), (base, false)] {
        std::fs::write(dir.path().join("p.toml"), &text).unwrap();
        let (code, out, err) = hilltop(&["solve", "p.toml", "-q", "-o", "out"], dir.path());
        assert_eq!(code, 0, "{out}{err}");
        let s: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.path().join("out/summary.json")).unwrap(),
        )
        .unwrap();
        let ph = &s["phases"][0];
        assert_eq!(ph["name"], "pendulum");
        assert_eq!(ph["free_duration"], is_free);
        let t = ph["final_time"].as_f64().unwrap();
        let csv = std::fs::read_to_string(dir.path().join("out/solution.csv")).unwrap();
        let last: f64 = csv
            .lines()
            .last()
            .unwrap()
            .split(',')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!((t - last).abs() <= 1e-12 * last, "{t} vs {last}");
        assert_eq!(ph["duration"].as_f64().unwrap(), t);
        if is_free {
            assert!(t > 0.4 && t < 1.2, "{t}");
            assert!(
                (t - 0.6).abs() > 1e-3,
                "the duration moved from its guess: {t}"
            );
            let line =
                format!("  phase pendulum: final time {t:.6} s (free duration in [0.4, 1.2] s)\n");
            assert!(out.contains(&line), "{out}");
        } else {
            assert_eq!(t, 0.6);
            assert!(!out.contains("final time"), "{out}");
        }
    }
}
