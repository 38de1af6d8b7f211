//! hilltop-sim: ODE integrators for forward simulation (see issue 7).
