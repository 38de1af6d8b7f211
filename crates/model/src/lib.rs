//! hilltop-model: musculoskeletal models (skeleton + Hill muscles), implicit and explicit forms.
