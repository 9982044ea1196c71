//! Shared fixtures of the integration tests.
#![allow(dead_code)]

use dem_damage::{BondGeometry, BondMaterial, MixedModeLaw, ModeParams};
use proptest::prelude::*;

/// Paper's beam: E_mu 182.29 GPa, L0 2.5 mm, R_beam = 0.6 * 1.25 mm, A_vorono = 1.57 A_beam.
pub fn paper_geometry() -> BondGeometry {
    let a_beam = std::f64::consts::PI * (0.6 * 1.25e-3_f64).powi(2);
    BondGeometry {
        l0: 2.5e-3,
        a_beam,
        a_vorono: 1.57 * a_beam,
    }
}

pub fn paper_law() -> MixedModeLaw {
    BondMaterial::paper_table3(182.29e9, 0.3)
        .bond_law(&paper_geometry())
        .unwrap()
        .0
}

pub fn mode(stiffness: f64, delta_e: f64, fracture_energy: f64) -> ModeParams {
    ModeParams {
        stiffness,
        delta_e,
        fracture_energy,
    }
}

/// A brittle law, far from the paper's (G only 1.5x / 1.2x the elastic energy,
/// K_II = 0.3 K_I, delta_eII = 2 delta_eI): steep softening, different mixing.
pub fn brittle_law() -> MixedModeLaw {
    let (k, de) = (1e13, 1e-7);
    let (k2, de2) = (0.3 * k, 2.0 * de);
    MixedModeLaw::new(
        mode(k, de, 1.5 * 0.5 * k * de * de),
        mode(k2, de2, 1.2 * 0.5 * k2 * de2 * de2),
    )
    .unwrap()
}

/// Opening `r` along the radial path of mixity `beta` (`dII / dI`), `beta = inf` pure II*.
pub fn radial(beta: f64, r: f64) -> (f64, f64) {
    if beta.is_infinite() {
        (0.0, r)
    } else {
        let c = 1.0 / (1.0 + beta * beta).sqrt();
        (r * c, r * (beta * c))
    }
}

/// Traction along a monotonic radial path (D = D_trial there).
pub fn traction(law: &MixedModeLaw, beta: f64, r: f64) -> f64 {
    let (di, dii) = radial(beta, r);
    let s = law.mix(di, dii);
    s.traction(s.damage_trial())
}

/// Composite 5-point Gauss-Legendre rule of `f` on `[a, b]` with `n` panels.
pub fn gauss(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    const X: [f64; 5] = [
        0.0,
        -0.538_469_310_105_683_1,
        0.538_469_310_105_683_1,
        -0.906_179_845_938_664,
        0.906_179_845_938_664,
    ];
    const W: [f64; 5] = [
        0.568_888_888_888_888_9,
        0.478_628_670_499_366_5,
        0.478_628_670_499_366_5,
        0.236_926_885_056_189_1,
        0.236_926_885_056_189_1,
    ];
    let h = (b - a) / n as f64;
    (0..n)
        .map(|i| {
            let mid = a + (i as f64 + 0.5) * h;
            X.iter()
                .zip(W)
                .map(|(x, w)| w * f(mid + 0.5 * h * x))
                .sum::<f64>()
                * 0.5
                * h
        })
        .sum()
}

/// Area under the traction from 0 to `r_end` along `beta`, split at onset
/// (the kink) and in panels of a tenth of the decay length past it.
pub fn area(law: &MixedModeLaw, beta: f64, r_end: f64) -> f64 {
    let (di, dii) = radial(beta, 1.0);
    let s = law.mix(di, dii);
    let (d_em, a) = (s.delta_em, s.softening_rate);
    let t = |r| traction(law, beta, r);
    if r_end <= d_em {
        return gauss(t, 0.0, r_end, 64);
    }
    let panels = (((r_end - d_em) * a * 10.0).ceil() as usize).max(16);
    gauss(t, 0.0, d_em, 16) + gauss(t, d_em, r_end, panels)
}

/// Any finite f64 of any magnitude and sign (normal, subnormal, zero).
pub fn finite() -> impl Strategy<Value = f64> {
    use proptest::num::f64::{NEGATIVE, NORMAL, POSITIVE, SUBNORMAL, ZERO};
    NORMAL | SUBNORMAL | ZERO | POSITIVE | NEGATIVE
}

/// Openings of a loading history: mostly around the onset scale (`scale`),
/// with compression, exact zeros, tiny and huge values.
pub fn opening(scale: f64) -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => (-3.0..300.0_f64).prop_map(move |x| x * scale),
        1 => Just(0.0),
        1 => prop_oneof![Just(1e300), Just(-1e300), Just(f64::MAX), Just(-f64::MAX), Just(1e-300), Just(5e-324)],
        1 => finite(),
    ]
}

pub fn log_uniform(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (lo.ln()..hi.ln()).prop_map(f64::exp)
}

/// Random valid laws, many of them close to the validity limit.
pub fn law() -> impl Strategy<Value = MixedModeLaw> {
    (
        log_uniform(1e10, 1e16),
        log_uniform(1e-3, 1e1),
        log_uniform(1e-9, 1e-5),
        log_uniform(1e-1, 1e2),
        log_uniform(1.0 + 1e-6, 1e3),
        log_uniform(1.0 + 1e-6, 1e3),
    )
        .prop_filter_map("mixture invalid", |(k, kappa, de, alpha, ri, rii)| {
            let k2 = kappa * k;
            let de2 = alpha * de;
            MixedModeLaw::new(
                ModeParams {
                    stiffness: k,
                    delta_e: de,
                    fracture_energy: ri * 0.5 * k * de * de,
                },
                ModeParams {
                    stiffness: k2,
                    delta_e: de2,
                    fracture_energy: rii * 0.5 * k2 * de2 * de2,
                },
            )
            .ok()
        })
}
