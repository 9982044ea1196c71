//! The shipped maps of what the lattice reaches, and the starting points of
//! the search: measured once on the 5,000-element calibration cube (default
//! packing, seed 1, closure on, quasi-static; docs/model.md section 9). A
//! map is a table of measured points, interpolated piecewise linearly (in
//! logarithms where the quantity spans decades).

/// `nu_mu` of every calibration: the Poisson ratio of the lattice depends
/// on `r_mu` (the beams' bending against their stretching) and barely on
/// `nu_mu` (their torsion).
pub const NU_MU: f64 = 0.3;

/// The range of `r_mu` the search may use.
pub const R_MU_RANGE: [f64; 2] = [0.2, 1.0];

/// The range of `alpha` the search may use.
pub const ALPHA_RANGE: [f64; 2] = [0.25, 32.0];

/// `(r_mu, nu_M, E_M / E_mu)`: elastic cube with sliding platens, strain
/// 5e-5, `nu_mu` 0.3 (`E_M` 1.98 to 154 GPa at `E_mu` 182.29 GPa).
pub const POISSON_MAP: [(f64, f64, f64); 6] = [
    (0.2, 0.3039, 0.010867),
    (0.3, 0.2842, 0.031987),
    (0.45, 0.2378, 0.094465),
    (0.6, 0.1906, 0.206687),
    (0.8, 0.1323, 0.455461),
    (1.0, 0.0753, 0.844627),
];

/// `(alpha, f_c / f_t)`: the compression cube with sliding platens against
/// the tension cube (f_t = 4.89 MPa at `E_mu` 182.29 GPa, `r_mu` 0.6,
/// `eps_ei` 7.18e-5, `g_fi` 101 J/m^2).
pub const FC_OVER_FT_MAP: [(f64, f64); 8] = [
    (0.25, 2.01),
    (0.5, 3.54),
    (1.0, 5.64),
    (2.0, 8.37),
    (4.0, 11.41),
    (8.0, 14.76),
    (16.0, 18.39),
    (32.0, 22.10),
];

/// `f_t / (E_M eps_ei)` of the tension cube at the paper's values (4.89 MPa
/// at 37.7 GPa and 7.18e-5): the first guess of `eps_ei`.
pub const STRENGTH_FACTOR: f64 = 1.81;

/// `G_f / g_fi` of the notched specimen at the paper's values (209 J/m^2
/// at 101): the first guess of `g_fi`.
pub const ENERGY_FACTOR: f64 = 2.07;

/// The Poisson ratios the lattice reaches.
pub fn poisson_range() -> [f64; 2] {
    let n = POISSON_MAP.len();
    [POISSON_MAP[n - 1].1, POISSON_MAP[0].1]
}

/// The `f_c / f_t` the lattice reaches.
pub fn fc_over_ft_range() -> [f64; 2] {
    let n = FC_OVER_FT_MAP.len();
    [FC_OVER_FT_MAP[0].1, FC_OVER_FT_MAP[n - 1].1]
}

/// `r_mu` for a Poisson ratio, and `E_M / E_mu` there (the map inverted).
pub fn r_mu_for(nu: f64) -> (f64, f64) {
    let pts: Vec<(f64, f64)> = POISSON_MAP.iter().rev().map(|p| (p.1, p.0)).collect();
    let r = interpolate(&pts, nu);
    (r, stiffness_ratio(r))
}

/// `nu_M` at `r_mu` (the map read forwards).
pub fn poisson_at(r_mu: f64) -> f64 {
    let pts: Vec<(f64, f64)> = POISSON_MAP.iter().map(|p| (p.0, p.1)).collect();
    interpolate(&pts, r_mu)
}

/// `d nu_M / d r_mu` of the map at `r_mu` (negative).
pub fn poisson_slope(r_mu: f64) -> f64 {
    let h = 0.01;
    (poisson_at(r_mu + h) - poisson_at(r_mu - h)) / (2.0 * h)
}

/// `d ln(f_c/f_t) / d ln(alpha)` of the map at `alpha`.
pub fn fc_over_ft_slope(alpha: f64) -> f64 {
    let pts: Vec<(f64, f64)> = FC_OVER_FT_MAP
        .iter()
        .map(|p| (p.0.ln(), p.1.ln()))
        .collect();
    let (x, h) = (alpha.ln(), 0.05);
    (interpolate(&pts, x + h) - interpolate(&pts, x - h)) / (2.0 * h)
}

/// `E_M / E_mu` at `r_mu` (log-log interpolation: ~ r_mu^2.8).
pub fn stiffness_ratio(r_mu: f64) -> f64 {
    let pts: Vec<(f64, f64)> = POISSON_MAP.iter().map(|p| (p.0.ln(), p.2.ln())).collect();
    interpolate(&pts, r_mu.ln()).exp()
}

/// `alpha` for a ratio `f_c / f_t` (log-log interpolation).
pub fn alpha_for(fc_over_ft: f64) -> f64 {
    let pts: Vec<(f64, f64)> = FC_OVER_FT_MAP
        .iter()
        .map(|p| (p.1.ln(), p.0.ln()))
        .collect();
    interpolate(&pts, fc_over_ft.ln()).exp()
}

/// Piecewise linear through `pts` (increasing abscissae), extended by the
/// end segments.
fn interpolate(pts: &[(f64, f64)], x: f64) -> f64 {
    let k = pts
        .windows(2)
        .position(|w| x <= w[1].0)
        .unwrap_or(pts.len() - 2);
    let ((x0, y0), (x1, y1)) = (pts[k], pts[k + 1]);
    y0 + (y1 - y0) * (x - x0) / (x1 - x0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn maps_hit_their_points_and_invert() {
        for p in POISSON_MAP {
            let (r, k) = r_mu_for(p.1);
            assert_relative_eq!(r, p.0, max_relative = 1e-12);
            assert_relative_eq!(k, p.2, max_relative = 1e-12);
        }
        for p in FC_OVER_FT_MAP {
            assert_relative_eq!(alpha_for(p.1), p.0, max_relative = 1e-12);
        }
        assert_eq!(poisson_range(), [0.0753, 0.3039]);
        assert_eq!(fc_over_ft_range(), [2.01, 22.10]);
    }

    #[test]
    fn between_points_the_maps_are_monotone() {
        let mut last = f64::INFINITY;
        for k in 0..=100 {
            let nu = 0.08 + 0.22 * k as f64 / 100.0;
            let (r, _) = r_mu_for(nu);
            assert!(r < last, "r_mu must fall as nu grows");
            last = r;
        }
        assert!(alpha_for(10.0) > 2.0 && alpha_for(10.0) < 4.0);
    }
}
