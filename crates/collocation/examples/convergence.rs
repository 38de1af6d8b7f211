//! Convergence in N: objective of each scheme as the mesh doubles (mesh continuation: each solve
//! starts from the previous solution interpolated to the new mesh), with the observed order
//! `p = log2((J_N - J_2N) / (J_2N - J_4N))`.
//! `cargo run -p hilltop-collocation --release --example convergence -- [N0] [levels]`

use hilltop_collocation::models::{HangingMass, Pendulum};
use hilltop_collocation::{Scheme, Transcription, solve};
use hilltop_sqp::SqpSettings;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let n0: usize = a.get(1).and_then(|s| s.parse().ok()).unwrap_or(25);
    let levels: usize = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(5);
    let hm = HangingMass::default();
    let pe = Pendulum::default();
    let cases = [
        {
            let o = hm.problem().unwrap();
            let g = hm.guess_equilibrium(&o, 101).unwrap();
            (o, g)
        },
        {
            let o = pe.problem().unwrap();
            let g = pe.guess_equilibrium(&o, 101).unwrap();
            (o, g)
        },
    ];
    for (ocp, g0) in &cases {
        for scheme in Scheme::ALL {
            let mut guess = g0.clone();
            let mut j = Vec::new();
            println!("{} / {}", ocp.name, scheme.name());
            for l in 0..levels {
                let n = n0 << l;
                let sol = solve(
                    ocp,
                    Transcription::new(scheme, n),
                    &[guess.clone()],
                    SqpSettings::default(),
                )
                .unwrap();
                j.push(sol.objective);
                let order = if j.len() >= 3 {
                    let k = j.len();
                    format!(
                        "{:.3}",
                        ((j[k - 3] - j[k - 2]) / (j[k - 2] - j[k - 1])).abs().log2()
                    )
                } else {
                    "-".into()
                };
                println!(
                    "  N={n:>4} J={:.10} {:?} it={:>3} diff={:>10.3e} order={order}",
                    sol.objective,
                    sol.status,
                    sol.stats.iterations,
                    if j.len() > 1 {
                        j[j.len() - 2] - j[j.len() - 1]
                    } else {
                        f64::NAN
                    }
                );
                guess = sol.trajectories[0].clone();
            }
        }
    }
}
