//! Prints the import report of an .osim file: `cargo run -p hilltop-osim --example osim_report -- FILE [keep,coords] [lock=c:v,...]`.
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let text = std::fs::read_to_string(&args[1]).expect("read");
    let mut s = hilltop_osim::ImportSettings::default();
    for a in &args[2..] {
        if let Some(l) = a.strip_prefix("lock=") {
            for kv in l.split(',') {
                let (k, v) = kv.split_once(':').unwrap();
                s.lock.insert(k.into(), v.parse().unwrap());
            }
        } else if let Some(l) = a.strip_prefix("range=") {
            for kv in l.split(',') {
                let (k, v) = kv.split_once(':').unwrap();
                let (a, b) = v.split_once('/').unwrap();
                s.ranges
                    .insert(k.into(), [a.parse().unwrap(), b.parse().unwrap()]);
            }
        } else if a == "sagittal" {
            s.plane = Some(hilltop_osim::Plane::Sagittal);
        } else {
            s.keep = Some(a.split(',').map(String::from).collect());
        }
    }
    match hilltop_osim::import(&text, &args[1], &s) {
        Ok(i) => {
            for w in &i.report.warnings {
                println!("warning: {w}");
            }
            for a in &i.report.approximations {
                println!("approx: {a}");
            }
            for p in &i.report.paths {
                println!(
                    "path: {} {} deg {} len {:.3e} arm {:.3e} {}",
                    p.muscle,
                    p.kind,
                    p.degree,
                    p.max_length_error,
                    p.max_moment_arm_error,
                    p.reason
                );
            }
            if std::env::var("SHOW").is_ok() {
                println!("{}", i.to_toml().unwrap());
            }
        }
        Err(e) => println!("error: {e}"),
    }
}
