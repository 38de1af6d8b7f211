//! hilltop-sqp: sparse SQP with Clarabel QP subproblems (see issue 3).
pub mod nlp;
pub use nlp::{CscPattern, EvalError, HessianBlock, Nlp};
