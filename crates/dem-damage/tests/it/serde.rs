//! Feature `serde`: round trips, and a deserialised law is re-validated.
#![cfg(feature = "serde")]

use crate::common;

use dem_damage::{BondMaterial, MixedModeLaw};

#[test]
fn law_round_trip_and_validation() {
    // Binary-exact numbers: serde_json's default float parsing is not
    // guaranteed to round-trip every f64 (no `float_roundtrip` feature).
    let k = 2f64.powi(40);
    let law = MixedModeLaw::new(
        common::mode(k, 2f64.powi(-20), 4.0),
        common::mode(k, 2f64.powi(-17), 256.0),
    )
    .unwrap();
    let json = serde_json::to_string(&law).unwrap();
    assert!(
        json.contains("mode_i") && json.contains("fracture_energy"),
        "{json}"
    );
    let back: MixedModeLaw = serde_json::from_str(&json).unwrap();
    assert_eq!(back, law);
    // An invalid law does not deserialise; the error carries the law's message.
    let bad = json.replacen("\"fracture_energy\":4.0", "\"fracture_energy\":0.25", 1);
    assert_ne!(bad, json);
    let err = serde_json::from_str::<MixedModeLaw>(&bad).unwrap_err();
    assert!(err.to_string().contains("mode I*"), "{err}");
}

#[test]
fn material_round_trip() {
    let mut material = BondMaterial::paper_table3(2f64.powi(37), 0.25);
    material.eps_ei = 2f64.powi(-14);
    material.g_fi = 100.0;
    material.alpha = 8.0;
    let json = serde_json::to_string(&material).unwrap();
    let back: BondMaterial = serde_json::from_str(&json).unwrap();
    assert_eq!(back, material);
    let state = dem_damage::MixedMode {
        beta: 2.0,
        delta_m: 0.5,
        delta_em: 0.25,
        k_m: 8.0,
        g_m: 3.0,
        softening_rate: 1.5,
    };
    let back: dem_damage::MixedMode =
        serde_json::from_str(&serde_json::to_string(&state).unwrap()).unwrap();
    assert_eq!(back, state);
}
