//! `MixedModeLaw::new` refuses every invalid parameter set with its numbers.

use crate::common;

use common::mode;
use dem_damage::{LawError, MAX_PARAMETER, MIN_PARAMETER, MixedModeLaw, ModeParams};

const NAMES: [&str; 6] = ["K_I", "delta_eI", "G_I", "K_II", "delta_eII", "G_II"];

fn valid() -> (ModeParams, ModeParams) {
    (mode(7.3e13, 1.8e-7, 158.0), mode(7.3e13, 1.44e-6, 1264.0))
}

fn with(index: usize, value: f64) -> Result<MixedModeLaw, LawError> {
    let (mut a, mut b) = valid();
    let slot = match index {
        0 => &mut a.stiffness,
        1 => &mut a.delta_e,
        2 => &mut a.fracture_energy,
        3 => &mut b.stiffness,
        4 => &mut b.delta_e,
        _ => &mut b.fracture_energy,
    };
    *slot = value;
    MixedModeLaw::new(a, b)
}

#[test]
fn valid_set_is_accepted() {
    let (a, b) = valid();
    let law = MixedModeLaw::new(a, b).unwrap();
    assert_eq!((law.mode_i(), law.mode_ii()), (a, b));
}

#[test]
fn each_bad_number_is_named_with_its_value() {
    for (i, name) in NAMES.iter().enumerate() {
        for value in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let err = with(i, value).unwrap_err();
            assert!(matches!(err, LawError::NonFinite { param, .. } if param == *name));
            let msg = err.to_string();
            assert!(
                msg.contains(name) && msg.contains(&value.to_string()),
                "{msg}"
            );
        }
        for value in [0.0, -0.0, -1.0, -1e300] {
            let err = with(i, value).unwrap_err();
            assert!(matches!(err, LawError::NotPositive { param, .. } if param == *name));
            let msg = err.to_string();
            assert!(
                msg.contains(name) && msg.contains(&value.to_string()),
                "{msg}"
            );
        }
        for value in [MAX_PARAMETER * 1.01, MIN_PARAMETER * 0.99, f64::MAX, 5e-324] {
            let err = with(i, value).unwrap_err();
            assert!(matches!(err, LawError::OutOfRange { param, .. } if param == *name));
            let msg = err.to_string();
            assert!(
                msg.contains(name) && msg.contains(&value.to_string()),
                "{msg}"
            );
        }
    }
}

#[test]
fn pure_mode_below_elastic_energy() {
    let (a, b) = valid();
    // Mode I*: elastic energy K delta_e^2 / 2 = 1.1826 J/m^2.
    let bad = mode(a.stiffness, a.delta_e, 1.0);
    let err = MixedModeLaw::new(bad, b).unwrap_err();
    let elastic = bad.elastic_energy();
    assert_eq!(
        err,
        LawError::EnergyBelowElastic {
            mode: "I*",
            fracture_energy: 1.0,
            elastic_energy: elastic
        }
    );
    let msg = err.to_string();
    assert!(
        msg.contains("I*") && msg.contains(&elastic.to_string()) && msg.contains("G = 1 "),
        "{msg}"
    );

    // Mode II*, exactly at the limit 2 G = K delta_e^2: refused too (strict).
    let bad = mode(b.stiffness, b.delta_e, b.elastic_energy());
    let err = MixedModeLaw::new(a, bad).unwrap_err();
    assert!(matches!(
        err,
        LawError::EnergyBelowElastic { mode: "II*", .. }
    ));
    let msg = err.to_string();
    assert!(
        msg.contains("II*") && msg.contains(&bad.fracture_energy.to_string()),
        "{msg}"
    );
}

#[test]
fn mixture_only_failure() {
    // Both modes valid by 1 %, K_II = K_I / 100: near beta = 1, G_m is about
    // half its pure values while K_m only drops by 1/sqrt(2).
    let (k, de) = (1e13, 1e-7);
    let a = mode(k, de, 1.01 * 0.5 * k * de * de);
    let b = mode(0.01 * k, de, 1.01 * 0.5 * 0.01 * k * de * de);
    assert!(a.fracture_energy > a.elastic_energy() && b.fracture_energy > b.elastic_energy());
    let err = MixedModeLaw::new(a, b).unwrap_err();
    let LawError::MixtureBelowElastic {
        beta,
        g_m,
        elastic_energy,
    } = err
    else {
        panic!("{err:?}");
    };
    assert!(beta > 0.1 && beta < 10.0, "{beta}");
    assert!(g_m < elastic_energy);
    let msg = err.to_string();
    assert!(
        msg.contains(&beta.to_string()) && msg.contains(&g_m.to_string()),
        "{msg}"
    );
    assert!(msg.contains(&elastic_energy.to_string()), "{msg}");
    // It is the mixture: the same modes with K_II = K_I are fine.
    assert!(MixedModeLaw::new(a, mode(k, de, a.fracture_energy)).is_ok());
}

#[test]
fn errors_are_std_errors() {
    let err: Box<dyn std::error::Error> = Box::new(with(0, -1.0).unwrap_err());
    assert!(err.to_string().contains("K_I"));
}
