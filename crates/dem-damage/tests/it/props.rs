//! Property tests: irreversibility and bounds of D over random loading
//! histories, no NaN for any finite opening, and validity of every K_II <= max.

use crate::common;

use common::{finite, law, log_uniform, opening};
use dem_damage::MixedModeLaw;
use proptest::prelude::*;

fn law_and_history() -> impl Strategy<Value = (MixedModeLaw, Vec<(f64, f64)>)> {
    prop_oneof![law(), Just(common::paper_law())].prop_flat_map(|law| {
        let (ei, eii) = (law.mode_i().delta_e, law.mode_ii().delta_e);
        (
            Just(law),
            prop::collection::vec((opening(ei), opening(eii)), 1..60),
        )
    })
}

fn check_state(law: &MixedModeLaw, s: &dem_damage::MixedMode) -> Result<(), TestCaseError> {
    prop_assert!(!s.beta.is_nan() && s.beta >= 0.0);
    prop_assert!(!s.delta_m.is_nan() && s.delta_m >= 0.0);
    for x in [s.delta_em, s.k_m, s.g_m, s.softening_rate] {
        prop_assert!(x.is_finite() && x > 0.0, "{s:?}");
    }
    // Validity of the mixture used (2 G_m > K_m delta_em^2).
    prop_assert!(2.0 * s.g_m > s.k_m * s.delta_em * s.delta_em, "{s:?}");
    let d = s.damage_trial();
    prop_assert!((0.0..=1.0).contains(&d));
    prop_assert!(!s.traction(d).is_nan());
    let w = s.dissipated_energy();
    prop_assert!(w >= 0.0 && w <= s.g_m * (1.0 + 1e-12), "{w} {s:?}");
    prop_assert!(s.k_m <= law.mode_i().stiffness.max(law.mode_ii().stiffness) * (1.0 + 1e-15));
    Ok(())
}

proptest! {
    #[test]
    fn damage_is_irreversible_and_bounded((law, history) in law_and_history()) {
        let mut d = 0.0;
        for (di, dii) in history {
            let next = law.damage(di, dii, d);
            prop_assert!((0.0..=1.0).contains(&next), "{next}");
            prop_assert!(next >= d, "{next} < {d} at ({di}, {dii})");
            let s = law.mix(di, dii);
            prop_assert_eq!(next, s.damage(d));
            prop_assert!(next >= s.damage_trial());
            d = next;
        }
    }

    #[test]
    fn no_nan_for_finite_openings(law in law(), di in finite(), dii in finite(), d0 in finite()) {
        check_state(&law, &law.mix(di, dii))?;
        let d = law.damage(di, dii, d0);
        prop_assert!((0.0..=1.0).contains(&d));
    }

    #[test]
    fn every_k_ii_up_to_max_stays_valid(
        law in law(),
        fraction in log_uniform(1e-12, 1.0),
        phi in 0.0..std::f64::consts::FRAC_PI_2,
        r in log_uniform(1e-3, 1e4),
    ) {
        let k_ii = fraction * law.mode_ii().stiffness;
        prop_assert!(law.validity_margin(k_ii) > 0.0);
        let (ei, eii) = (law.mode_i().delta_e, law.mode_ii().delta_e);
        let s = law.mix_with_k_ii(r * ei * phi.cos(), r * eii * phi.sin(), k_ii);
        check_state(&law, &s)?;
        // Only K_m and the softening rate depend on K_II.
        let full = law.mix(r * ei * phi.cos(), r * eii * phi.sin());
        prop_assert_eq!((s.delta_m, s.delta_em, s.g_m), (full.delta_m, full.delta_em, full.g_m));
        prop_assert!(s.k_m <= full.k_m);
    }
}
