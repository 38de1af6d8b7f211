//! hilltop-body (placeholder; see its issue).
