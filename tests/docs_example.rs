//! The complete example of docs/problem-format.md, solved as printed (its model path is relative
//! to `problems/`, where the example says it lives). Reference: the backward-Euler N = 50
//! pendulum optimum 0.0073576158, IPOPT at tol 1e-11 on the same transcription (issue 15, item
//! 5; also what `problems/pendulum.toml` reaches).

use hilltop_problem::solve::{RunOptions, run_stages};
use std::path::Path;

const REFERENCE: f64 = 0.007_357_615_8;

/// The first ```toml block after "A complete example" in the problem-format docs.
fn docs_example(root: &Path) -> String {
    let docs = std::fs::read_to_string(root.join("docs/problem-format.md")).unwrap();
    let from = docs
        .find("A complete example")
        .expect("the docs have a complete example");
    let rest = &docs[from..];
    let start = rest.find("```toml\n").expect("a toml block") + "```toml\n".len();
    let len = rest[start..].find("```").expect("the block ends");
    rest[start..start + len].to_string()
}

#[test]
fn complete_example_in_the_docs_converges_as_printed() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = docs_example(root);
    assert!(
        !text.lines().any(|l| l.starts_with("fibers = \"")),
        "the example relies on the default fiber guess"
    );
    let p = hilltop_problem::from_text(&text, "docs example", &root.join("problems"))
        .unwrap_or_else(|e| panic!("the docs example does not load: {e}"));
    let run = run_stages(&p, None, &RunOptions::default()).unwrap();
    assert!(run.success(&p), "the docs example does not converge");
    let f = run.last().objective;
    assert!(
        ((f - REFERENCE) / REFERENCE).abs() < 1e-6,
        "objective {f} vs the reference {REFERENCE}"
    );
}
