//! Hilltop: direct-collocation trajectory optimization for Hill-muscle-driven planar models.
//! This library is the facade behind the `hilltop` command line.
