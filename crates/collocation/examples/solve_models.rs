//! Solves the two test problems with every scheme and prints the iteration tables.
//! `cargo run -p hilltop-collocation --release --example solve_models -- [N] [problem]`

use hilltop_collocation::models::{HangingMass, Pendulum};
use hilltop_collocation::{Scheme, Transcription, solve_observed};
use hilltop_sqp::{HessianStrategy, IterationPrinter, ScalingMethod, SqpSettings};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(50);
    let which = args.get(2).cloned().unwrap_or_else(|| "both".into());
    let verbose = args.iter().any(|a| a == "-v");
    let mut settings: SqpSettings = match std::env::var("SETTINGS") {
        Ok(j) => serde_json::from_str(&j).expect("SETTINGS must be SqpSettings JSON"),
        Err(_) => SqpSettings::default(),
    };
    if let Ok(h) = std::env::var("HESSIAN") {
        settings.hessian = match h.as_str() {
            "exact" => HessianStrategy::ExactRegularized,
            "block" => HessianStrategy::BlockConvexified,
            "gn" => HessianStrategy::GaussNewton,
            "bfgs" => HessianStrategy::DampedBfgs,
            _ => HessianStrategy::Auto,
        };
    }
    if std::env::var("NOSCALE").is_ok() {
        settings.scaling = ScalingMethod::None;
    }
    if let Ok(f) = std::env::var("FLOOR") {
        settings.eigenvalue_floor = f.parse().unwrap();
    }
    if let Ok(m) = std::env::var("MAXIT") {
        settings.max_iter = m.parse().unwrap();
    }
    let schemes: Vec<Scheme> = match std::env::var("SCHEME").as_deref() {
        Ok("be") => vec![Scheme::BackwardEuler],
        Ok("mid") => vec![Scheme::Midpoint],
        Ok("trap") => vec![Scheme::Trapezoidal],
        _ => Scheme::ALL.to_vec(),
    };
    let mut problems = Vec::new();
    if which != "pendulum" {
        let hm = HangingMass::default();
        let ocp = hm.problem().unwrap();
        let g = if std::env::var("EQ").is_ok() {
            hm.guess_equilibrium(&ocp, 101).unwrap()
        } else {
            hm.guess(&ocp).unwrap()
        };
        problems.push((ocp, g));
    }
    if which != "mass" {
        let p = Pendulum::default();
        let ocp = p.problem().unwrap();
        let g = if std::env::var("EQ").is_ok() {
            p.guess_equilibrium(&ocp, 101).unwrap()
        } else {
            p.guess(&ocp).unwrap()
        };
        problems.push((ocp, g));
    }
    for (ocp, g) in &problems {
        for &scheme in &schemes {
            let obs = verbose.then(IterationPrinter::stderr);
            let sol = solve_observed(
                ocp,
                Transcription::new(scheme, n),
                std::slice::from_ref(g),
                settings.clone(),
                obs,
            )
            .unwrap();
            println!(
                "{:>13} {:>15} N={n}: {:?} objective {:.10} iters {} kkt {:.1e} viol {:.1e} time {:.3}s ({})",
                ocp.name,
                scheme.name(),
                sol.status,
                sol.objective,
                sol.stats.iterations,
                sol.kkt.overall,
                sol.kkt.constraint_violation,
                sol.stats.total_time.as_secs_f64(),
                sol.diagnostics.message
            );
            if verbose {
                for v in sol.diagnostics.most_violated.iter().take(5) {
                    println!(
                        "    violated: {} value {:.3e} [{}, {}]",
                        v.name, v.value, v.lower, v.upper
                    );
                }
            }
        }
    }
}
