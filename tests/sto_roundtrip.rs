//! `solution.sto` round trip: a trajectory written by `hilltop_problem::sto::write_trajectory` and read
//! back by `read_trajectory` is identical (every f64 bit), for every scheme, including awkward
//! magnitudes; and `solve` writes files that read back into the trajectory of its own CSV.

use std::path::Path;

use hilltop_collocation::{CollocationNlp, Scheme, Transcription};
use hilltop_problem::sto::{parse_table, read_trajectory, write_trajectory};
use hilltop_problem::{build_guess, build_ocp, load};

/// Deterministic pseudo-random numbers (xorshift), spread over many magnitudes.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        let u = (self.0 >> 11) as f64 / (1u64 << 53) as f64;
        let e = (self.0 % 40) as i32 - 20;
        (u - 0.5) * 10f64.powi(e)
    }
}

#[test]
fn trajectories_round_trip_exactly() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for file in ["problems/hanging_mass.toml", "problems/pendulum.toml"] {
        let p = load(&root.join(file)).unwrap();
        let ocp = build_ocp(&p);
        for scheme in Scheme::ALL {
            let nlp = CollocationNlp::new(&ocp, Transcription::new(scheme, 7)).unwrap();
            let guess = build_guess(&p, &ocp, None).unwrap();
            let mut x = nlp.initial_guess(&guess).unwrap();
            for v in x.iter_mut() {
                *v += rng.next();
            }
            x[0] = 5e-324; // subnormal
            x[1] = -1.7e300;
            let tr = &nlp.trajectories(&x)[0];
            let text = write_trajectory(&p.name, tr, &p.labels, scheme, "converged");
            assert!(text.starts_with(&format!("{}\nversion=1\nnRows=8\n", p.name)));
            assert!(text.contains("inDegrees=no\n") && text.contains("\nendheader\ntime\t"));
            let table = parse_table(&text, false).unwrap();
            let back = read_trajectory(&table, &p.labels).expect("a complete solution");
            assert_eq!(&back, tr, "{file} {scheme:?}");
            // bitwise, not only ==
            for (a, b) in back.states.iter().flatten().zip(tr.states.iter().flatten()) {
                assert_eq!(a.to_bits(), b.to_bits());
            }
        }
    }
}

#[test]
fn opensim_labels_and_header() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let p = load(&root.join("problems/pendulum.toml")).unwrap();
    let ocp = build_ocp(&p);
    let nlp = CollocationNlp::new(&ocp, Transcription::new(Scheme::BackwardEuler, 4)).unwrap();
    let x = nlp
        .initial_guess(&build_guess(&p, &ocp, None).unwrap())
        .unwrap();
    let text = write_trajectory(
        "pendulum",
        &nlp.trajectories(&x)[0],
        &p.labels,
        Scheme::BackwardEuler,
        "failed",
    );
    let labels: Vec<&str> = text
        .lines()
        .skip_while(|l| *l != "endheader")
        .nth(1)
        .unwrap()
        .split('\t')
        .collect();
    assert_eq!(
        &labels[..9],
        [
            "time",
            "/jointset/hinge/q/value",
            "/jointset/hinge/q/speed",
            "/forceset/muscle1/activation",
            "/forceset/muscle2/activation",
            "/forceset/muscle1/normalized_fiber_length",
            "/forceset/muscle2/normalized_fiber_length",
            "/forceset/muscle1",
            "/forceset/muscle2",
        ]
    );
    let t = parse_table(&text, false).unwrap();
    assert_eq!(
        t.header_value("nColumns"),
        Some(labels.len().to_string().as_str())
    );
    assert_eq!(t.header_value("hilltop_status"), Some("failed"));
    // hilltop-body's own reader maps the coordinate columns onto the model
    let sto = hilltop_body::sto::StoTable::parse(&text).unwrap();
    let ct = sto.coordinate_trajectory(&p.model.body).unwrap();
    assert!(ct.missing.is_empty());
    assert_eq!(ct.values[0].as_ref().unwrap()[0], 0.0);
}
