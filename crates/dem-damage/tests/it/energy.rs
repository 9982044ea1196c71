//! The exponential law's energy: quadrature of the traction (paper eq. 2 with
//! eq. 7; docs/model.md section 3, "total area = G_m") and `dissipated_energy`.

use crate::common;

use approx::assert_relative_eq;
use common::{area, brittle_law, paper_law, radial, traction};
use dem_damage::MixedModeLaw;

const BETAS: [f64; 5] = [0.0, 0.1, 1.0, 10.0, f64::INFINITY];

fn state_at(law: &MixedModeLaw, beta: f64, r: f64) -> dem_damage::MixedMode {
    let (di, dii) = radial(beta, r);
    law.mix(di, dii)
}

#[test]
fn full_area_under_the_traction_is_g_m() {
    for law in [paper_law(), brittle_law()] {
        for beta in BETAS {
            let s = state_at(&law, beta, 1.0);
            // Integrate 40 decay lengths past onset; the rest of the exponential
            // tail, K_m delta_em e^{-40} / a, is added analytically (~4e-18 G_m).
            let r_end = s.delta_em + 40.0 / s.softening_rate;
            let tail = traction(&law, beta, r_end) / s.softening_rate;
            let g = area(&law, beta, r_end) + tail;
            assert_relative_eq!(g, s.g_m, max_relative = 1e-6);
            // Much tighter in fact: the rule is exact to rounding here.
            assert_relative_eq!(g, s.g_m, max_relative = 1e-10);
        }
    }
}

#[test]
fn traction_past_onset_is_the_exponential() {
    let law = paper_law();
    for beta in BETAS {
        let s0 = state_at(&law, beta, 1.0);
        for k in [1.0, 1.5, 3.0, 30.0, 300.0] {
            let r = k * s0.delta_em;
            let expected = s0.k_m * s0.delta_em * (-s0.softening_rate * (r - s0.delta_em)).exp();
            // 1 - D loses ~log10(1/(1-D)) digits far in the tail, and is 0 once
            // D rounds to 1: compare relatively, or absolutely to the peak.
            let peak = s0.k_m * s0.delta_em;
            assert_relative_eq!(
                traction(&law, beta, r),
                expected,
                max_relative = 1e-9,
                epsilon = 1e-14 * peak
            );
        }
    }
}

#[test]
fn dissipated_energy_is_area_minus_stored_elastic() {
    for law in [paper_law(), brittle_law()] {
        for beta in BETAS {
            let s0 = state_at(&law, beta, 1.0);
            assert_eq!(
                state_at(&law, beta, 0.5 * s0.delta_em).dissipated_energy(),
                0.0
            );
            assert_eq!(state_at(&law, beta, s0.delta_em).dissipated_energy(), 0.0);
            for decay_lengths in [0.01, 0.3, 1.0, 5.0, 20.0] {
                let r = s0.delta_em + decay_lengths / s0.softening_rate;
                let stored = 0.5 * traction(&law, beta, r) * r;
                let expected = area(&law, beta, r) - stored;
                let got = state_at(&law, beta, r).dissipated_energy();
                assert_relative_eq!(got, expected, max_relative = 1e-9);
            }
        }
    }
}

#[test]
fn dissipated_energy_tends_to_g_m() {
    let law = paper_law();
    for beta in BETAS {
        let s0 = state_at(&law, beta, 1.0);
        let mut previous = 0.0;
        for decay_lengths in [1.0, 10.0, 50.0, 1e3, 1e6] {
            let s = state_at(&law, beta, s0.delta_em + decay_lengths / s0.softening_rate);
            let w = s.dissipated_energy();
            // Increasing, up to an ulp once saturated at G_m.
            assert!(
                w >= previous * (1.0 - 1e-15) && w <= s.g_m,
                "{w} {previous}"
            );
            previous = w;
        }
        assert_relative_eq!(previous, s0.g_m, max_relative = 1e-15);
        assert_eq!(state_at(&law, beta, f64::MAX).dissipated_energy(), s0.g_m);
    }
}
