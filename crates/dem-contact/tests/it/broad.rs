//! Broad phase against brute force, rebuilds, exclusions; zero moment of
//! every contact; independence of the thread count.

use crate::common;

use common::Rng;
use dem_contact::{BroadPhase, CellShapes, ContactHistory, ContactLaw, ContactModel, evaluate};
use glam::{DQuat, DVec3};

struct Scene {
    shapes: CellShapes,
    x: Vec<DVec3>,
    q: Vec<DQuat>,
}

/// `n` random convex cells (radius 0.5-1) at random places and orientations
/// in a box sized for about `overlaps` overlapping neighbours per cell.
fn random_scene(n: usize, seed: u64) -> Scene {
    let mut rng = Rng(seed);
    let cells: Vec<Vec<DVec3>> = (0..n)
        .map(|_| {
            let r = rng.range(0.5, 1.0);
            let k = 8 + (rng.next_u64() % 17) as usize;
            rng.cell(r, k)
        })
        .collect();
    let refs: Vec<&[DVec3]> = cells.iter().map(|c| c.as_slice()).collect();
    let shapes = CellShapes::from_cells(&refs).unwrap();
    // Cell volume ~ 1 on average: a box of volume ~ n.
    let side = (n as f64).cbrt() * 1.1;
    let x = (0..n)
        .map(|_| {
            DVec3::new(
                rng.range(0.0, side),
                rng.range(0.0, side),
                rng.range(0.0, side),
            )
        })
        .collect();
    let q = (0..n).map(|_| rng.rotation()).collect();
    Scene { shapes, x, q }
}

fn brute_force_spheres(s: &Scene, margin: f64) -> Vec<[u32; 2]> {
    let n = s.x.len();
    let mut out = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            let r = s.shapes.bounding_radius(i) + s.shapes.bounding_radius(j) + margin;
            if (s.x[i] - s.x[j]).length() < r {
                out.push([i as u32, j as u32]);
            }
        }
    }
    out
}

/// Every pair in contact by the narrow phase run on all pairs (no broad
/// phase): what the broad phase must find.
fn brute_force_contacts(s: &Scene, law: &ContactLaw) -> Vec<[u32; 2]> {
    let n = s.x.len() as u32;
    let all: Vec<[u32; 2]> = (0..n)
        .flat_map(|i| (i + 1..n).map(move |j| [i, j]))
        .collect();
    contact_pairs(s, law, &all)
}

/// parry3d's minimum translational distance of every pair (negative:
/// interpenetration).
fn parry_distances(s: &Scene) -> Vec<([u32; 2], f64)> {
    let n = s.x.len();
    let mut out = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            let pi = parry3d_f64::math::Pose::from_parts(s.x[i], s.q[i]);
            let pj = parry3d_f64::math::Pose::from_parts(s.x[j], s.q[j]);
            let c =
                parry3d_f64::query::contact(&pi, s.shapes.shape(i), &pj, s.shapes.shape(j), 0.0)
                    .unwrap();
            if let Some(c) = c {
                out.push(([i as u32, j as u32], c.dist));
            }
        }
    }
    out
}

fn contact_pairs(s: &Scene, law: &ContactLaw, cands: &[[u32; 2]]) -> Vec<[u32; 2]> {
    let (step, _) = evaluate(&s.shapes, law, cands, &s.x, &s.q, &ContactHistory::new());
    step.contacts.iter().map(|c| [c.i, c.j]).collect()
}

#[test]
fn broad_phase_finds_every_overlapping_pair() {
    let s = random_scene(300, 7);
    let law = ContactLaw::new(1e6, 0.3, 0.5).unwrap();
    let margin = 0.1;
    let mut bp = BroadPhase::new(margin).unwrap();
    assert!(bp.update(&s.shapes, &s.x));
    assert_eq!(bp.rebuilds(), 1);
    // Exactly the pairs of inflated bounding spheres that overlap, sorted.
    assert_eq!(bp.candidates(), brute_force_spheres(&s, margin).as_slice());
    let truth = brute_force_contacts(&s, &law);
    assert!(truth.len() > 100, "a dense scene: {} contacts", truth.len());
    assert_eq!(contact_pairs(&s, &law, bp.candidates()), truth);
}

/// The manifold's contacts against parry3d's penetration depth on a dense
/// scene of random cells: every contact is a pair that interpenetrates
/// (the manifold lies inside both cells); the pairs that interpenetrate
/// without a manifold (crossing edges, no face penetrated) are few.
#[test]
fn manifold_contacts_are_interpenetrating_pairs() {
    let s = random_scene(300, 7);
    let law = ContactLaw::new(1e6, 0.3, 0.5).unwrap();
    let found = brute_force_contacts(&s, &law);
    let parry = parry_distances(&s);
    for p in &found {
        let d = parry.iter().find(|q| q.0 == *p).map(|q| q.1);
        assert!(
            d.is_some_and(|d| d < 0.0),
            "pair {p:?}: parry distance {d:?}"
        );
    }
    let tol = |p: [u32; 2]| {
        law.depth_tolerance
            * (s.shapes.equivalent_radius(p[0] as usize)
                + s.shapes.equivalent_radius(p[1] as usize))
    };
    let deep: Vec<[u32; 2]> = parry
        .iter()
        .filter(|(p, d)| -d > tol(*p))
        .map(|(p, _)| *p)
        .collect();
    let missed = deep
        .iter()
        .filter(|p| found.binary_search(p).is_err())
        .count();
    println!(
        "{} contacts, parry {} deeper than d_0, {missed} of them without a manifold",
        found.len(),
        deep.len()
    );
    assert!(deep.len() > 100);
    assert!(
        missed * 50 <= deep.len(),
        "{missed} of {} missed",
        deep.len()
    );
}

#[test]
fn rebuild_only_after_the_margin_is_exceeded() {
    let mut s = random_scene(200, 11);
    let law = ContactLaw::new(1e6, 0.3, 0.5).unwrap();
    let margin = 0.2;
    let mut bp = BroadPhase::new(margin).unwrap();
    bp.update(&s.shapes, &s.x);
    let mut rng = Rng(99);
    // Every centre moves by just under margin / 2 and the cells rotate by
    // large angles: no rebuild, and the old candidates still hold every
    // contact.
    for k in 0..s.x.len() {
        s.x[k] += rng.direction() * (0.499 * margin);
        s.q[k] = rng.rotation() * s.q[k];
    }
    assert!(!bp.update(&s.shapes, &s.x));
    assert_eq!(bp.rebuilds(), 1);
    let truth = brute_force_contacts(&s, &law);
    assert!(!truth.is_empty());
    assert_eq!(contact_pairs(&s, &law, bp.candidates()), truth);
    // One centre moves a little more than margin / 2: rebuild.
    s.x[17] += DVec3::X * (0.502 * margin);
    assert!(bp.needs_rebuild(&s.x));
    assert!(bp.update(&s.shapes, &s.x));
    assert_eq!(bp.rebuilds(), 2);
    assert!(!bp.update(&s.shapes, &s.x));
    assert_eq!(
        contact_pairs(&s, &law, bp.candidates()),
        brute_force_contacts(&s, &law)
    );
}

#[test]
fn exclusions_are_honoured() {
    let s = random_scene(200, 5);
    let law = ContactLaw::new(1e6, 0.3, 0.5).unwrap();
    let mut model = ContactModel::new(law, 0.1).unwrap();
    let truth = brute_force_contacts(&s, &law);
    // Exclude every third contact pair (given in either order, with a duplicate).
    let excluded: Vec<[u32; 2]> = truth.iter().step_by(3).copied().collect();
    let mut given: Vec<[u32; 2]> = excluded.iter().map(|p| [p[1], p[0]]).collect();
    given.push(excluded[0]);
    model.broad.set_exclusions(given);
    assert_eq!(model.broad.exclusions(), excluded.as_slice());
    let step = model.step(&s.shapes, &s.x, &s.q).clone();
    let found: Vec<[u32; 2]> = step.contacts.iter().map(|c| [c.i, c.j]).collect();
    let expected: Vec<[u32; 2]> = truth
        .iter()
        .filter(|p| excluded.binary_search(p).is_err())
        .copied()
        .collect();
    assert_eq!(found, expected);
    for p in &excluded {
        assert!(model.broad.candidates().binary_search(p).is_err());
        assert!(model.broad.near_pairs().binary_search(p).is_ok());
    }
    // A bond breaks: its pair takes part again, without a rebuild.
    let rebuilds = model.broad.rebuilds();
    model
        .broad
        .include_pairs(&[[excluded[1][1], excluded[1][0]]]);
    assert!(model.broad.candidates().binary_search(&excluded[1]).is_ok());
    let step = model.step(&s.shapes, &s.x, &s.q).clone();
    assert_eq!(model.broad.rebuilds(), rebuilds);
    assert!(step.contacts.iter().any(|c| [c.i, c.j] == excluded[1]));
    assert_eq!(step.contacts.len(), expected.len() + 1);
}

/// Action = reaction and zero moment about any point for every contact of
/// a random scene with friction active; friction bounded by mu F_n.
#[test]
fn every_contact_has_zero_resultant_and_moment() {
    let mut s = random_scene(300, 3);
    let law = ContactLaw::new(1e6, 0.3, 0.4).unwrap();
    let mut model = ContactModel::new(law, 0.1).unwrap();
    let mut rng = Rng(1);
    let mut checked = 0;
    for _ in 0..4 {
        let step = model.step(&s.shapes, &s.x, &s.q).clone();
        for c in &step.contacts {
            let (i, j) = (c.i as usize, c.j as usize);
            let scale = c.force.length() * 10.0;
            for o in [DVec3::ZERO, DVec3::new(-30.0, 12.0, 5.0)] {
                let m = (s.x[i] - o).cross(c.force_i())
                    + c.torque_i
                    + (s.x[j] - o).cross(c.force_j())
                    + c.torque_j;
                assert!(
                    m.length() <= 1e-13 * scale * (1.0 + o.length()),
                    "moment {m:?}"
                );
            }
            assert_eq!(c.force_i() + c.force_j(), DVec3::ZERO);
            assert!(c.tangential_force.length() <= law.friction * c.normal_force * (1.0 + 1e-12));
            // The manifold's net normal force is compressive, but for cells
            // half inside each other (this scene has a few) it may vanish.
            assert!(c.friction_work >= 0.0 && c.normal_force >= 0.0);
            checked += 1;
        }
        // Small random motions so that the friction springs load.
        for k in 0..s.x.len() {
            s.x[k] += rng.direction() * 1e-3;
            s.q[k] = DQuat::from_axis_angle(rng.direction(), 1e-3) * s.q[k];
        }
    }
    assert!(checked > 400);
}

/// The same steps with 1 and 2 threads give bit-identical contacts,
/// energies, counters and histories.
#[test]
fn results_do_not_depend_on_the_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut s = random_scene(1200, 21);
            let law = ContactLaw::new(1e6, 0.3, 0.4).unwrap();
            let mut model = ContactModel::new(law, 0.05).unwrap();
            let mut rng = Rng(8);
            let mut out = Vec::new();
            for _ in 0..5 {
                let step = model.step(&s.shapes, &s.x, &s.q).clone();
                out.push((
                    step,
                    model.history.clone(),
                    model.broad.candidates().to_vec(),
                ));
                for k in 0..s.x.len() {
                    s.x[k] += rng.direction() * 0.02;
                    s.q[k] = DQuat::from_axis_angle(rng.direction(), 0.01) * s.q[k];
                }
            }
            out
        })
    };
    let (a, b) = (run(1), run(2));
    assert!(a[0].0.contacts.len() > 2 * dem_contact::CONTACT_CHUNK / 8);
    assert!(
        a[0].2.len() > 2 * dem_contact::CONTACT_CHUNK,
        "several chunks"
    );
    for (k, (x, y)) in a.iter().zip(&b).enumerate() {
        assert_eq!(x.2, y.2, "candidates of step {k}");
        assert_eq!(x.0, y.0, "contacts of step {k}");
        assert_eq!(x.1, y.1, "history of step {k}");
        assert!(x.0.energy.friction_work.to_bits() == y.0.energy.friction_work.to_bits());
    }
}

#[test]
fn shapes_and_parameters_are_checked() {
    let flat = [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::X + DVec3::Y];
    assert!(CellShapes::from_cells(&[&flat]).is_err());
    assert!(CellShapes::from_cells(&[&flat[..3]]).is_err());
    let bad = [
        DVec3::ZERO,
        DVec3::X,
        DVec3::Y,
        DVec3::new(0.0, 0.0, f64::NAN),
    ];
    assert!(CellShapes::from_cells(&[&bad]).is_err());
    assert!(CellShapes::from_body_vertices(&flat, &[0, 5]).is_err());
    assert!(ContactLaw::new(-1.0, 0.3, 0.5).is_err());
    assert!(ContactLaw::new(1.0, 0.5, 0.5).is_err());
    assert!(ContactLaw::new(1.0, 0.3, -0.1).is_err());
    assert!(BroadPhase::new(f64::NAN).is_err());
    // World-frame vertices with a pose give the body-frame cell back.
    let cube = common::cuboid(DVec3::new(0.5, 1.0, 1.5));
    let q = DQuat::from_axis_angle(DVec3::new(1.0, 1.0, 0.0).normalize(), 0.3);
    let c = DVec3::new(4.0, 5.0, 6.0);
    let world: Vec<DVec3> = cube.iter().map(|v| c + q * *v).collect();
    let a = CellShapes::from_world_vertices(&world, &[0, 8], &[c], &[q]).unwrap();
    let b = CellShapes::from_cells(&[&cube]).unwrap();
    assert!((a.volume(0) - 6.0).abs() < 1e-12 && (b.volume(0) - 6.0).abs() < 1e-12);
    assert!((a.bounding_radius(0) - b.bounding_radius(0)).abs() < 1e-12);
    let r = (3.0 * 6.0 / (4.0 * std::f64::consts::PI)).cbrt();
    assert!((a.equivalent_radius(0) - r).abs() < 1e-12);
}

/// [`ContactModel::step`] writes into buffers the model keeps: once they have
/// grown, the same contacts come back in the same contact list and the
/// histories alternate between two buffers (no allocation in a step loop).
#[test]
fn a_step_reuses_the_model_buffers() {
    let s = random_scene(300, 3);
    let law = ContactLaw::new(1e6, 0.3, 0.4).unwrap();
    let mut model = ContactModel::new(law, 0.1).unwrap();
    let first = model.step(&s.shapes, &s.x, &s.q).clone();
    assert!(first.contacts.len() > 100);
    let list = model.step(&s.shapes, &s.x, &s.q).contacts.as_ptr();
    let mut histories = vec![model.history.pairs().as_ptr()];
    for _ in 0..6 {
        let step = model.step(&s.shapes, &s.x, &s.q);
        assert_eq!(step.contacts.as_ptr(), list);
        assert_eq!(step.contacts.len(), first.contacts.len());
        let h = model.history.pairs().as_ptr();
        if !histories.contains(&h) {
            histories.push(h);
        }
    }
    assert!(histories.len() <= 2, "{} history buffers", histories.len());
}
