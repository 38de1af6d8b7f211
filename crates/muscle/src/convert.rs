//! Parameter conversions of the chapter's "Hill Model Parameters" section (Eqs. 42-45).
//! Plain `f64`: these prepare data, they are not differentiated.

/// Optimal sarcomere length [um] used to normalize fiber lengths in the chapter's tables (2.7 um).
pub const OPTIMAL_SARCOMERE_LENGTH_UM: f64 = 2.7;

/// Eq. 42: normalized fiber length `L_Fn = L_Fm L_So / L_Sm` (any length unit for the fiber,
/// sarcomere lengths in the same unit as each other).
pub fn normalized_fiber_length(
    measured_fiber: f64,
    optimal_sarcomere: f64,
    measured_sarcomere: f64,
) -> f64 {
    measured_fiber * optimal_sarcomere / measured_sarcomere
}

/// Eq. 42 at the chapter's 2.7 um optimum (`measured_sarcomere_um` in um).
pub fn normalized_fiber_length_2p7(measured_fiber: f64, measured_sarcomere_um: f64) -> f64 {
    normalized_fiber_length(
        measured_fiber,
        OPTIMAL_SARCOMERE_LENGTH_UM,
        measured_sarcomere_um,
    )
}

/// Pennation angle [rad] at the normalized fiber length by constant thickness (Eq. 5):
/// `asin(L_Fm sin(theta_m) / L_Fn)`. Returns NaN if the fiber would stand beyond 90 degrees.
pub fn pennation_at_length(
    measured_fiber: f64,
    measured_pennation: f64,
    normalized_fiber: f64,
) -> f64 {
    (measured_fiber * measured_pennation.sin() / normalized_fiber).asin()
}

/// Eq. 43 (Alexander and Vernon): `PCSA_1 = V / L_o` (volume [m^3], length [m] -> area [m^2]).
pub fn pcsa1(volume: f64, l_opt: f64) -> f64 {
    volume / l_opt
}

/// Eq. 45 (Sacks and Roy): `PCSA_2 = (V / L_o) cos(theta)` [m^2].
pub fn pcsa2(volume: f64, l_opt: f64, pennation: f64) -> f64 {
    volume / l_opt * pennation.cos()
}

/// Eq. 44: `F_o = PCSA_1 sigma` [N], with PCSA [m^2] and specific tension `sigma` [Pa]
/// (10-100 N/cm^2 in the literature, mostly 25-40 N/cm^2 = 0.25-0.40 MPa).
pub fn max_isometric_force(pcsa1: f64, specific_tension: f64) -> f64 {
    pcsa1 * specific_tension
}

/// Muscle fiber volume [m^3] from mass [kg] and density [kg/m^3] (1056 kg/m^3 is the usual
/// mammalian muscle density), for Eq. 43 when only mass is reported.
pub fn volume_from_mass(mass: f64, density: f64) -> f64 {
    mass / density
}
