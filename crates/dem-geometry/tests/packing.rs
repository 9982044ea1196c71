//! Packing (MODEL.md 1.1): coordination and interpenetration targets,
//! determinism, thread independence.

mod common;

use dem_geometry::{PackingSpec, pack};
use glam::DVec3;

fn spec(n: usize, interpenetration: f64, seed: u64) -> PackingSpec {
    let mut s = PackingSpec::with_elements(n);
    s.interpenetration = interpenetration;
    s.seed = seed;
    s
}

const BOX: DVec3 = DVec3::new(0.06, 0.05, 0.05);

#[test]
fn reaches_coordination_and_no_prestress_target() {
    let p = pack(&spec(2000, 0.0, 7), DVec3::ZERO, BOX).unwrap();
    assert!(
        (p.coordination - 6.2).abs() <= 0.1,
        "Z = {}",
        p.coordination
    );
    assert_eq!(p.coordination, 2.0 * p.bonds.len() as f64 / 2000.0);
    // Relaxation lands on the target (to rounding), never above it.
    assert!(
        p.interpenetration_mean <= 0.0,
        "{}",
        p.interpenetration_mean
    );
    assert!(
        p.interpenetration_mean > -1e-12,
        "{}",
        p.interpenetration_mean
    );
    // No bond pair ends far from contact.
    for &[i, j] in &p.bonds {
        let (i, j) = (i as usize, j as usize);
        let rs = p.radius[i] + p.radius[j];
        let rel = (rs - (p.centre[i] - p.centre[j]).length()) / rs;
        assert!(rel > -0.02, "bond {i}-{j}: {rel}");
    }
    assert!((0.3..0.45).contains(&p.porosity), "porosity {}", p.porosity);
    // Every centre inside the box; radii within the spread of the mean.
    for (c, r) in p.centre.iter().zip(&p.radius) {
        assert!(c.cmpge(DVec3::ZERO).all() && c.cmple(BOX).all(), "{c}");
        assert!(*r >= 0.75 * p.mean_radius * 0.99 && *r <= 1.25 * p.mean_radius * 1.01);
    }
    // Bonds sorted, i < j, unique.
    assert!(p.bonds.windows(2).all(|w| w[0] < w[1]));
    assert!(p.bonds.iter().all(|b| b[0] < b[1]));
}

#[test]
fn prestress_target_is_met_to_rounding() {
    let target = 1.5e-4;
    let p = pack(&spec(2000, target, 7), DVec3::ZERO, BOX).unwrap();
    assert!(
        (p.coordination - 6.2).abs() <= 0.1,
        "Z = {}",
        p.coordination
    );
    assert!(
        p.interpenetration_mean <= target,
        "{}",
        p.interpenetration_mean
    );
    assert!(
        p.interpenetration_mean >= target - 1e-12,
        "{}",
        p.interpenetration_mean
    );
    // The same compaction as without prestress: the same bonds.
    let q = pack(&spec(2000, 0.0, 7), DVec3::ZERO, BOX).unwrap();
    assert_eq!(p.bonds, q.bonds);
}

#[test]
fn a_target_above_the_compacted_state_needs_no_relaxation() {
    let p = pack(&spec(500, 0.04, 1), DVec3::ZERO, BOX).unwrap();
    assert_eq!(p.relaxation_steps, 0);
    assert!(p.interpenetration_mean <= 0.04 && p.interpenetration_mean > 0.0);
}

#[test]
fn other_coordinations_and_spreads() {
    for (z, s) in [(5.8, 0.25), (7.0, 0.0), (6.2, 0.6)] {
        let mut sp = spec(1000, 0.0, 3);
        sp.coordination = z;
        sp.radius_spread = s;
        let p = pack(&sp, DVec3::ZERO, BOX).unwrap();
        assert!(
            (p.coordination - z).abs() <= 0.1,
            "target {z}: Z = {}",
            p.coordination
        );
    }
}

#[test]
fn deterministic_for_a_seed_and_thread_independent() {
    let s = spec(1500, 1.5e-4, 42);
    let a = common::with_threads(1, || pack(&s, DVec3::ZERO, BOX).unwrap());
    let b = common::with_threads(2, || pack(&s, DVec3::ZERO, BOX).unwrap());
    let c = common::with_threads(3, || pack(&s, DVec3::ZERO, BOX).unwrap());
    assert_eq!(a, b);
    assert_eq!(a, c);
    let other = pack(&spec(1500, 1.5e-4, 43), DVec3::ZERO, BOX).unwrap();
    assert_ne!(a.centre, other.centre);
}

#[test]
fn too_few_spheres_for_the_target_fail_with_a_message() {
    let mut s = spec(8, 0.0, 0);
    s.coordination = 7.9;
    match pack(&s, DVec3::ZERO, BOX) {
        Ok(p) => assert!((p.coordination - 7.9).abs() <= 0.1),
        Err(e) => assert!(e.to_string().contains("not reached"), "{e}"),
    }
}
