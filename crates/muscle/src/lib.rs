//! hilltop-muscle (placeholder; see its issue).
