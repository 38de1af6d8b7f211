//! hilltop-collocation (placeholder; see its issue).
