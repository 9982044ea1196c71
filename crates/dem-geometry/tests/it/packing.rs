//! Packing (docs/model.md section 1): coordination and interpenetration targets,
//! determinism, thread independence.

use crate::common;

use dem_geometry::packing::{InterpenetrationStats, Stage, TETHER_GAP, ZERO_INTERPENETRATION};
use dem_geometry::{PackingSpec, Relaxation, pack};
use glam::DVec3;

fn spec(n: usize, interpenetration: f64, seed: u64) -> PackingSpec {
    let mut s = PackingSpec::with_elements(n);
    s.interpenetration = interpenetration;
    s.seed = seed;
    s
}

fn uniform(n: usize, interpenetration: f64, seed: u64) -> PackingSpec {
    let mut s = spec(n, interpenetration, seed);
    s.relaxation = Relaxation::UniformShrink;
    s
}

/// The relative interpenetrations of a packing's bond pairs.
fn overlaps(p: &dem_geometry::Packing) -> Vec<f64> {
    p.bonds
        .iter()
        .map(|&[i, j]| {
            let (i, j) = (i as usize, j as usize);
            let rs = p.radius[i] + p.radius[j];
            (rs - (p.centre[i] - p.centre[j]).length()) / rs
        })
        .collect()
}

const BOX: DVec3 = DVec3::new(0.06, 0.05, 0.05);

#[test]
fn reaches_coordination_and_no_prestress_target() {
    let p = pack(&uniform(2000, 0.0, 7), DVec3::ZERO, BOX).unwrap();
    assert!(
        (p.coordination - 6.2).abs() <= 0.1,
        "Z = {}",
        p.coordination
    );
    assert_eq!(p.coordination, 2.0 * p.bonds.len() as f64 / 2000.0);
    // Relaxation lands on the target (to rounding), never above it.
    let m = p.interpenetration.mean_bonds;
    assert!(m <= 0.0, "{m}");
    assert!(m > -1e-12, "{m}");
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
    let p = pack(&uniform(2000, target, 7), DVec3::ZERO, BOX).unwrap();
    assert!(
        (p.coordination - 6.2).abs() <= 0.1,
        "Z = {}",
        p.coordination
    );
    let m = p.interpenetration.mean_bonds;
    assert!(m <= target, "{m}");
    assert!(m >= target - 1e-12, "{m}");
    // The same compaction as without prestress: the same bonds.
    let q = pack(&uniform(2000, 0.0, 7), DVec3::ZERO, BOX).unwrap();
    assert_eq!(p.bonds, q.bonds);
}

#[test]
fn a_target_above_the_compacted_state_needs_no_relaxation() {
    let p = pack(&spec(500, 0.04, 1), DVec3::ZERO, BOX).unwrap();
    assert_eq!(p.relaxation_steps, 0);
    assert_eq!(p.relaxation_iterations, 0);
    let m = p.interpenetration.mean;
    assert!(m <= 0.04 && m > 0.0, "{m}");
    assert_eq!(p.interpenetration.contacts, p.bonds.len());
    let q = pack(&uniform(500, 0.04, 1), DVec3::ZERO, BOX).unwrap();
    assert_eq!(q.relaxation_steps, 0);
    assert_eq!(
        p, q,
        "no relaxation: both options give the compacted packing"
    );
}

#[test]
fn dynamic_relaxation_meets_the_target_over_contacts_with_a_narrow_spread() {
    let target = 1.5e-4;
    let p = pack(&spec(2000, target, 7), DVec3::ZERO, BOX).unwrap();
    let st = p.interpenetration;
    // Stopped as soon as the mean over the contacts is at or below the
    // target, by steps that aim 10 % below it.
    assert!(st.mean <= target && st.mean >= 0.75 * target, "{st:?}");
    assert!(p.relaxation_steps > 1 && p.relaxation_iterations > 0);
    let relax: Vec<_> = p
        .log
        .iter()
        .filter(|e| e.stage == Stage::Relaxation)
        .collect();
    assert_eq!(relax.len(), p.relaxation_steps);
    // The last step is the first at or below the target.
    assert!(relax[..relax.len() - 1].iter().all(|e| e.value > target));
    assert!(relax.windows(2).all(|w| w[1].scale < w[0].scale));
    // The statistics are those of the returned (scaled) packing.
    let again = InterpenetrationStats::of(&overlaps(&p));
    assert_eq!(again.contacts, st.contacts);
    assert!((again.mean / st.mean - 1.0).abs() < 1e-9);
    assert!((again.std / st.std - 1.0).abs() < 1e-6);
    // Sane statistics: some bond pairs opened, most are still in contact.
    let f = st.contact_fraction();
    assert!((0.6..0.97).contains(&f), "contact fraction {f}");
    assert_eq!(st.bonds, p.bonds.len());
    assert!(st.p01 > 0.0 && st.p01 <= st.p50 && st.p50 <= st.p99 && st.p99 <= st.max);
    assert!(st.mean_bonds < st.mean && st.min_bonds < 0.0);
    // Narrow: the spread of a jammed packing's force network (std about the
    // mean), not the compacted overlaps kept by a uniform shrink.
    assert!(st.std < 1.5 * st.mean, "{st:?}");
    assert!(st.p99 < 6.0 * target, "{st:?}");
    let u = pack(&uniform(2000, target, 7), DVec3::ZERO, BOX).unwrap();
    assert_eq!(u.bonds, p.bonds, "the bond set is the compaction's");
    assert!(
        u.interpenetration.std > 10.0 * st.std,
        "{:?}",
        u.interpenetration
    );
    // No bond pair opened much beyond the tether length.
    assert!(
        st.min_bonds > -(TETHER_GAP + 0.005),
        "widest gap {}",
        -st.min_bonds
    );
}

#[test]
fn dynamic_relaxation_to_zero_stops_at_the_tolerance() {
    let p = pack(&spec(1000, 0.0, 5), DVec3::ZERO, BOX).unwrap();
    let st = p.interpenetration;
    // No bond pair overlaps beyond the tolerance; none opened beyond a tether.
    assert!(st.mean <= ZERO_INTERPENETRATION, "{st:?}");
    assert!(st.max <= ZERO_INTERPENETRATION, "{st:?}");
    assert!(st.min_bonds > -(TETHER_GAP + 0.005), "{st:?}");
    assert!(p.relaxation_steps > 5);
    assert!((p.coordination - 6.2).abs() <= 0.1);
    assert!((0.3..0.45).contains(&p.porosity), "porosity {}", p.porosity);
    for (c, r) in p.centre.iter().zip(&p.radius) {
        assert!(c.cmpge(DVec3::ZERO).all() && c.cmple(BOX).all(), "{c}");
        assert!(*r >= 0.75 * p.mean_radius * 0.99 && *r <= 1.25 * p.mean_radius * 1.01);
    }
}

#[test]
fn interpenetration_statistics_of_known_values() {
    let st = InterpenetrationStats::of(&[-0.1, 0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
    assert_eq!(st.bonds, 7);
    assert_eq!(st.contacts, 5);
    assert_eq!(st.mean, 3.0);
    assert!((st.std - 2f64.sqrt()).abs() < 1e-15);
    assert_eq!(st.p50, 3.0);
    assert!((st.p01 - 1.04).abs() < 1e-12 && (st.p99 - 4.96).abs() < 1e-12);
    assert_eq!(st.max, 5.0);
    assert_eq!(st.min_bonds, -0.1);
    assert!((st.mean_bonds - 14.9 / 7.0).abs() < 1e-15);
    assert!((st.contact_fraction() - 5.0 / 7.0).abs() < 1e-15);
    let none = InterpenetrationStats::of(&[-0.2, -0.1]);
    assert_eq!(
        (none.contacts, none.mean, none.std, none.p99),
        (0, 0.0, 0.0, 0.0)
    );
    assert_eq!(none.contact_fraction(), 0.0);
    let empty = InterpenetrationStats::of(&[]);
    assert_eq!(empty, InterpenetrationStats::default());
    assert_eq!(empty.contact_fraction(), 1.0);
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
    assert_eq!(s.relaxation, Relaxation::Dynamic);
    let a = common::with_threads(1, || pack(&s, DVec3::ZERO, BOX).unwrap());
    let b = common::with_threads(2, || pack(&s, DVec3::ZERO, BOX).unwrap());
    let c = common::with_threads(3, || pack(&s, DVec3::ZERO, BOX).unwrap());
    assert!(a.relaxation_steps > 1);
    assert_eq!(a, b);
    assert_eq!(a, c);
    let s = uniform(1500, 1.5e-4, 42);
    let u1 = common::with_threads(1, || pack(&s, DVec3::ZERO, BOX).unwrap());
    let u2 = common::with_threads(2, || pack(&s, DVec3::ZERO, BOX).unwrap());
    assert_eq!(u1, u2);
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

/// `coordination_over: bulk`: the target holds for the spheres 1.5 mean
/// diameters or more from the walls, and the whole packing, its wall
/// layers included, sits below it; a box too thin for any such sphere is
/// refused with the reason.
#[test]
fn bulk_coordination_leaves_the_wall_layers_out() {
    use dem_geometry::packing::BULK_DEPTH;
    use dem_geometry::spec::CoordinationOver;
    let mut s = uniform(3000, 0.0, 3);
    s.coordination_over = CoordinationOver::Bulk;
    let p = pack(&s, DVec3::ZERO, BOX).unwrap();
    let depth = BULK_DEPTH * 2.0 * p.mean_radius;
    let bulk: Vec<bool> = (p.centre.iter())
        .map(|c| c.min(BOX - *c).min_element() >= depth)
        .collect();
    let pairs = (p.bonds.iter())
        .map(|&[i, j]| usize::from(bulk[i as usize]) + usize::from(bulk[j as usize]))
        .sum::<usize>();
    let z_bulk = pairs as f64 / bulk.iter().filter(|b| **b).count() as f64;
    assert!((z_bulk - 6.2).abs() <= 0.1, "bulk Z = {z_bulk}");
    assert!(p.coordination < 6.0, "Z over all = {}", p.coordination);

    let thin = DVec3::new(0.06, 0.05, 0.002);
    let e = pack(&s, DVec3::ZERO, thin).unwrap_err().to_string();
    assert!(e.contains("coordination over the bulk"), "{e}");
}
