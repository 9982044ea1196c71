//! The polyhedral contact manifold: loads against the gradient of its
//! potential, the face-to-face law, energy over closed cycles and in free
//! vibration (against parry3d's single contact point).

use crate::common;

use common::{Rng, cuboid, truncated_octahedron};
use dem_contact::{
    CellShapes, Contact, ContactFaces, ContactHistory, ContactLaw, evaluate, evaluate_single_point,
    polyhedron_potential,
};
use glam::{DQuat, DVec3};

fn law(young: f64) -> ContactLaw {
    ContactLaw::new(young, 0.25, 0.0).unwrap()
}

fn contact(shapes: &CellShapes, law: &ContactLaw, x: [DVec3; 2], q: [DQuat; 2]) -> Option<Contact> {
    let (step, _) = evaluate(shapes, law, &[[0, 1]], &x, &q, &ContactHistory::new());
    step.contacts.first().copied()
}

/// Loads on both cells (force, torque about the centre) and the central
/// finite differences of the potential over the same rigid motions.
fn gradient_error(
    shapes: &CellShapes,
    law: &ContactLaw,
    x: [DVec3; 2],
    q: [DQuat; 2],
    h: f64,
) -> Option<(f64, Contact)> {
    let c = contact(shapes, law, x, q)?;
    let u = |x: [DVec3; 2], q: [DQuat; 2]| polyhedron_potential(shapes, law, [0, 1], x, q);
    assert!((u(x, q) - c.normal_energy).abs() <= 1e-12 * c.normal_energy);
    let loads = [(c.force_i(), c.torque_i), (c.force_j(), c.torque_j)];
    let lever = shapes.bounding_radius(0).max(shapes.bounding_radius(1));
    let scale = c.force.length() + (c.torque_i.length() + c.torque_j.length()) / lever;
    let mut worst: f64 = 0.0;
    for e in 0..2 {
        for a in 0..3 {
            let dir = DVec3::AXES[a];
            let (mut xp, mut xm) = (x, x);
            xp[e] += h * dir;
            xm[e] -= h * dir;
            let g = (u(xp, q) - u(xm, q)) / (2.0 * h);
            worst = worst.max((-g - loads[e].0[a]).abs() / scale);
            let (mut qp, mut qm) = (q, q);
            let t = h / lever;
            qp[e] = DQuat::from_scaled_axis(t * dir) * q[e];
            qm[e] = DQuat::from_scaled_axis(-t * dir) * q[e];
            let g = (u(x, qp) - u(x, qm)) / (2.0 * t);
            worst = worst.max((-g - loads[e].1[a]).abs() / (scale * lever));
        }
    }
    Some((worst, c))
}

/// Random convex cells pressed into each other at random orientations
/// (corners, edges, faces): force and torque on both cells are minus the
/// gradient of [`polyhedron_potential`].
#[test]
fn loads_are_minus_the_gradient_of_the_potential() {
    let mut rng = Rng(42);
    let law = law(1e6);
    let (mut checked, mut worst_all) = (0, 0.0f64);
    let mut errors = Vec::new();
    for _ in 0..400 {
        let (a, b) = (rng.cell(1.0, 14), rng.cell(0.8, 20));
        let shapes = CellShapes::from_cells(&[&a, &b]).unwrap();
        let q = [rng.rotation(), rng.rotation()];
        let dir = rng.direction();
        // Start apart along dir, then move in until in contact.
        let mut x = [DVec3::ZERO, 3.0 * dir];
        let mut c = None;
        for _ in 0..400 {
            x[1] -= 0.01 * dir;
            c = contact(&shapes, &law, x, q);
            if c.is_some() {
                break;
            }
        }
        let Some(_) = c else { continue };
        x[1] -= rng.range(0.0, 0.02) * dir;
        if let Some((err, _)) = gradient_error(&shapes, &law, x, q, 1e-7) {
            checked += 1;
            worst_all = worst_all.max(err);
            errors.push(err);
        }
    }
    errors.sort_by(f64::total_cmp);
    println!(
        "{checked} contacts, worst relative gradient error {worst_all:.2e}, median {:.2e}, 95% {:.2e}",
        errors[errors.len() / 2],
        errors[errors.len() * 95 / 100]
    );
    assert!(checked > 300);
    assert!(worst_all < 1e-5, "worst {worst_all}");
}

/// Which polyhedral contact a scenario drives.
#[derive(Clone, Copy, Debug)]
enum Kind {
    Manifold,
    SinglePoint,
}

/// Force and torque on cell 1 and the normal energy of the contact of the
/// pair (cell 0, cell 1), frictionless; `history` that of the previous
/// step (the kept pair of faces), replaced by the next one.
fn loads_on_1(
    kind: Kind,
    shapes: &CellShapes,
    law: &ContactLaw,
    x: [DVec3; 2],
    q: [DQuat; 2],
    history: &mut ContactHistory,
) -> (DVec3, DVec3, f64) {
    let h = &*history;
    let (step, next) = match kind {
        Kind::Manifold => evaluate(shapes, law, &[[0, 1]], &x, &q, h),
        Kind::SinglePoint => evaluate_single_point(shapes, law, &[[0, 1]], &x, &q, h),
    };
    *history = next;
    step.contacts
        .first()
        .map_or((DVec3::ZERO, DVec3::ZERO, 0.0), |c| {
            (c.force_j(), c.torque_j, c.normal_energy)
        })
}

/// Two cells pressed face to face: cell 0 fixed, cell 1 on it along `up`,
/// pressed by `depth` (its centre `x1`).
struct FacePair {
    shapes: CellShapes,
    law: ContactLaw,
    x0: DVec3,
    q: DQuat,
    x1: DVec3,
    up: DVec3,
    /// Size of the cells (m).
    size: f64,
}

/// Two unit cubes, one on the other, faces coincident, pressed by `depth`;
/// the pair turned to a generic orientation.
fn cubes(depth: f64) -> FacePair {
    let cube = cuboid(DVec3::splat(0.5));
    let shapes = CellShapes::from_cells(&[&cube, &cube]).unwrap();
    let q = DQuat::from_axis_angle(DVec3::new(0.3, -0.8, 0.5).normalize(), 0.9);
    let up = q * DVec3::Z;
    let x0 = DVec3::new(0.2, -0.1, 0.3);
    FacePair {
        shapes,
        law: law(1e6),
        x0,
        q,
        x1: x0 + (1.0 - depth) * up,
        up,
        size: 1.0,
    }
}

/// Two truncated octahedra (BCC Voronoi cells, size 1 m) sharing a
/// hexagonal facet, pressed by `depth` across it.
fn octahedra(depth: f64) -> FacePair {
    let s = 0.25;
    let cell = truncated_octahedron(s);
    let shapes = CellShapes::from_cells(&[&cell, &cell]).unwrap();
    let q = DQuat::from_axis_angle(DVec3::new(0.3, -1.0, 0.2).normalize(), 1.1);
    let up = q * DVec3::ONE.normalize();
    let x0 = DVec3::new(0.01, 0.02, -0.03);
    let l = (2.0 * s * DVec3::ONE).length();
    FacePair {
        shapes,
        law: law(1e6),
        x0,
        q,
        x1: x0 + (l - depth) * up,
        up,
        size: 4.0 * s,
    }
}

/// Work of the contact loads on cell 1 over a closed path of its pose (cell
/// 0 fixed): the pose at `t` in [0, 1] is `path(t)`, `n` steps, trapezoidal
/// rule on `F . dx + T . dtheta`, the history carried from step to step (as
/// the solver does). Returns (work, largest contact energy on the path).
fn cycle_work(
    kind: Kind,
    p: &FacePair,
    path: impl Fn(f64) -> (DVec3, DQuat),
    n: usize,
) -> (f64, f64) {
    let mut history = ContactHistory::new();
    let mut at = |t: f64| {
        let (x, q) = path(t);
        let l = loads_on_1(kind, &p.shapes, &p.law, [p.x0, x], [p.q, q], &mut history);
        (x, q, l)
    };
    let (mut prev, mut work, mut u_max) = (at(0.0), 0.0, 0.0f64);
    for k in 1..=n {
        let next = at(k as f64 / n as f64);
        let dx = next.0 - prev.0;
        let dtheta = (next.1 * prev.1.inverse()).to_scaled_axis();
        work += 0.5 * ((prev.2.0 + next.2.0).dot(dx) + (prev.2.1 + next.2.1).dot(dtheta));
        u_max = u_max.max(next.2.2);
        prev = next;
    }
    (work, u_max)
}

/// A closed cycle of small rotations of the upper cell about axes in the
/// face and about the normal, with a pressing in and out: rocking by up to
/// `2 depth / size` (the rising side lifts off), twisting, and sliding a
/// little. Returns the path.
fn rocking_path(p: &FacePair, depth: f64) -> impl Fn(f64) -> (DVec3, DQuat) + '_ {
    let a = 2.0 * depth / p.size;
    let (e1, e2) = p.up.any_orthonormal_pair();
    move |t: f64| {
        let w = std::f64::consts::TAU * t;
        let rot = DQuat::from_scaled_axis(
            a * (w.cos() - 1.0) * e1 + a * w.sin() * e2 + 0.5 * a * (2.0 * w).sin() * p.up,
        );
        let shift = 0.3 * depth * ((2.0 * w).sin() * p.up + (3.0 * w).sin() * e1);
        (p.x1 + shift, rot * p.q)
    }
}

/// The closed cycle does no work with the manifold (to the quadrature's
/// accuracy); with the single point it does (measured and printed for
/// docs/validation-contacts.md). With the kept pair of faces the manifold's
/// cycle work is -2.7e-10 (cubes) and -1.1e-9 (octahedra) of the largest
/// energy, falling with the step (-8.7e-11, -2.8e-10 at twice the steps);
/// with the best pair at each step it was -2.8e-7 and 2.0e-7, the same at
/// twice the steps: the reference face took turns between the two
/// coincident faces.
#[test]
fn a_closed_rocking_cycle_does_no_work() {
    let depth = 1e-3;
    for (name, p) in [
        ("cubes", cubes(depth)),
        ("truncated octahedra", octahedra(depth)),
    ] {
        let path = rocking_path(&p, depth);
        let (w_new, u_new) = cycle_work(Kind::Manifold, &p, &path, 20_000);
        let (w_new2, _) = cycle_work(Kind::Manifold, &p, &path, 40_000);
        let (w_old, u_old) = cycle_work(Kind::SinglePoint, &p, &path, 20_000);
        println!(
            "{name}: cycle work / max contact energy: manifold {:.3e} ({:.3e} with 2x the steps), \
             single point {:.3e}",
            w_new / u_new,
            w_new2 / u_new,
            w_old / u_old
        );
        assert!(u_new > 0.0 && u_old > 0.0);
        assert!(
            (w_new / u_new).abs() < 1e-8,
            "{name}: manifold {}",
            w_new / u_new
        );
    }
}

/// Free vibration of the upper cell of `p` (mass `m`, isotropic inertia
/// `m size^2 / 6`), pressed on the fixed lower one by a constant force
/// `k_n depth` along `-up` and held laterally by a weak spring, from random
/// velocities and spins: frictionless, undamped, velocity Verlet with exact
/// rotation drifts (what the solver does), `periods` periods of the normal
/// oscillation with `per_period` steps each. Returns the largest and the
/// final `|E - E_0|` over the energy of the vibration, and the fraction of
/// the steps in contact.
fn vibrate(
    kind: Kind,
    p: &FacePair,
    depth: f64,
    periods: usize,
    per_period: usize,
    seed: u64,
) -> (f64, f64, f64) {
    let r = p.shapes.equivalent_radius(0);
    let k_n = p.law.normal_stiffness(r, r);
    let (m, inertia) = (1.0, p.size * p.size / 6.0);
    let press = k_n * depth;
    // Lateral spring: a hundredth of the contact's normal stiffness.
    let k_s = 0.01 * k_n;
    let x_eq = p.x1;
    let external = |x: DVec3| {
        let d = x - x_eq;
        let lateral = d - d.dot(p.up) * p.up;
        (
            -press * p.up - k_s * lateral,
            press * d.dot(p.up) + 0.5 * k_s * lateral.length_squared(),
        )
    };
    let mut rng = Rng(seed);
    // About the energy of the static contact in each of the motions.
    let e_ref = press * depth;
    let mut v = rng.direction() * (e_ref / m).sqrt();
    let mut w = rng.direction() * (e_ref / inertia).sqrt();
    let (mut x, mut q) = (
        p.x1,
        p.q * DQuat::from_scaled_axis(rng.direction() * 0.2 * depth / p.size),
    );
    let mut history = ContactHistory::new();
    let mut loads = |x: DVec3, q: DQuat| {
        let (f, t, u) = loads_on_1(kind, &p.shapes, &p.law, [p.x0, x], [p.q, q], &mut history);
        let (fe, ue) = external(x);
        (f + fe, t, u + ue, u > 0.0)
    };
    let energy = |v: DVec3, w: DVec3, u: f64| {
        0.5 * m * v.length_squared() + 0.5 * inertia * w.length_squared() + u
    };
    let dt = std::f64::consts::TAU * (m / k_n).sqrt() / per_period as f64;
    let (mut f, mut t, u, _) = loads(x, q);
    let e0 = energy(v, w, u);
    let scale = e0.abs().max(e_ref);
    let (mut worst, mut last, mut touching) = (0.0f64, 0.0, 0usize);
    let steps = periods * per_period;
    for _ in 0..steps {
        v += 0.5 * dt * f / m;
        w += 0.5 * dt * t / inertia;
        x += dt * v;
        q = (DQuat::from_scaled_axis(dt * w) * q).normalize();
        let (f1, t1, u, c) = loads(x, q);
        (f, t) = (f1, t1);
        v += 0.5 * dt * f / m;
        w += 0.5 * dt * t / inertia;
        last = (energy(v, w, u) - e0) / scale;
        worst = worst.max(last.abs());
        touching += c as usize;
    }
    (worst, last.abs(), touching as f64 / steps as f64)
}

/// Undamped free vibration of two cells pressed face to face, from random
/// velocities and spins: with the manifold the energy error is bounded and
/// second order in the time step; with the single point it drifts (measured
/// and printed for docs/validation-contacts.md).
#[test]
fn free_vibration_conserves_energy() {
    let depth = 1e-3;
    for (name, p) in [
        ("cubes", cubes(depth)),
        ("truncated octahedra", octahedra(depth)),
    ] {
        for seed in [1, 2] {
            let (w1, e1, c1) = vibrate(Kind::Manifold, &p, depth, 200, 40, seed);
            let (w2, e2, _) = vibrate(Kind::Manifold, &p, depth, 200, 80, seed);
            let (wo, eo, co) = vibrate(Kind::SinglePoint, &p, depth, 200, 40, seed);
            println!(
                "{name}, seed {seed}: |E - E0| / E over 200 periods (largest, at the end): manifold \
                 {w1:.2e}, {e1:.2e} (dt / 2: {w2:.2e}, {e2:.2e}; in contact {:.0} %), single point \
                 {wo:.2e}, {eo:.2e} (in contact {:.0} %)",
                100.0 * c1,
                100.0 * co
            );
            assert!(c1 > 0.5, "mostly in contact");
            assert!(w1 < 1e-2, "{name}: {w1}");
            // Second order: halving dt divides the error by about 4.
            assert!(w2 < 0.5 * w1, "{name}: {w1} then {w2}");
            assert!(wo > 10.0 * w1, "{name}: the single point drifts");
        }
    }
}

/// A prepared packing (radical Voronoi cells) and its unbonded facet
/// neighbours.
struct Packing {
    shapes: CellShapes,
    x: Vec<DVec3>,
    q: Vec<DQuat>,
    /// Each pair with its facet's unit normal, from the first cell.
    pairs: Vec<([usize; 2], DVec3)>,
}

fn voronoi_pairs(elements: usize) -> Packing {
    let sp = dem_geometry::prepare(&dem_geometry::SpecimenSpec::model_prism(elements)).unwrap();
    let el = &sp.elements;
    let cells = &sp.cells;
    let shapes = CellShapes::from_world_vertices(
        &cells.vertices,
        &cells.vertex_start,
        &el.centroid,
        &el.orientation,
    )
    .unwrap();
    let mut bonded: Vec<[usize; 2]> = sp
        .bonds
        .i
        .iter()
        .zip(&sp.bonds.j)
        .map(|(&i, &j)| [i.min(j) as usize, i.max(j) as usize])
        .collect();
    bonded.sort_unstable();
    let mut pairs = Vec::new();
    for c in 0..cells.len() {
        for f in cells.faces(c) {
            let o = cells.face_neighbour[f];
            if o <= c as i64 || bonded.binary_search(&[c, o as usize]).is_ok() {
                continue;
            }
            pairs.push(([c, o as usize], cells.face_area_vector(f).normalize()));
        }
    }
    Packing {
        shapes,
        x: el.centroid.clone(),
        q: el.orientation.clone(),
        pairs,
    }
}

/// Closed rocking cycles (as [`a_closed_rocking_cycle_does_no_work`]) on
/// unbonded Voronoi neighbours of a packing, pressed by `1e-4 (r_i + r_j)`
/// across their shared facet: cycle work over the largest contact energy,
/// manifold against single point (printed for docs/validation-contacts.md).
/// With the kept pair of faces the largest is 5.9e-7 (median 2.0e-8, 90 %
/// 1.6e-7); with the best pair at each step it was 2.1e-6 (2.1e-8, 2.5e-7),
/// and 4.2e-6 with a margin of 1e-3 instead of 1e-2 (the reference face
/// of some pairs changed there and back).
#[test]
fn closed_cycles_on_voronoi_neighbours() {
    let Packing {
        shapes,
        x,
        q,
        pairs,
    } = voronoi_pairs(500);
    let law = law(1e6);
    let mut ratios = [Vec::new(), Vec::new()];
    for &([a, b], n) in pairs.iter().step_by(pairs.len().div_ceil(60)) {
        let sub = CellShapes::from_cells(&[shapes.vertices(a), shapes.vertices(b)]).unwrap();
        let size = shapes.equivalent_radius(a) + shapes.equivalent_radius(b);
        let depth = 1e-4 * size;
        let p = FacePair {
            shapes: sub,
            law,
            x0: x[a],
            q: q[a],
            x1: x[b] - depth * n,
            up: n,
            size,
        };
        let (e1, e2) = n.any_orthonormal_pair();
        let amp = 2.0 * depth / size;
        let q1 = q[b];
        let path = |t: f64| {
            let w = std::f64::consts::TAU * t;
            let rot = DQuat::from_scaled_axis(
                amp * (w.cos() - 1.0) * e1 + amp * w.sin() * e2 + 0.5 * amp * (2.0 * w).sin() * n,
            );
            let shift = 0.3 * depth * ((2.0 * w).sin() * n + (3.0 * w).sin() * e1);
            (p.x1 + shift, rot * q1)
        };
        for (k, kind) in [Kind::Manifold, Kind::SinglePoint].into_iter().enumerate() {
            let (w, u) = cycle_work(kind, &p, path, 3000);
            if u > 0.0 {
                ratios[k].push(((w / u).abs(), [a, b]));
            }
        }
    }
    for (k, name) in ["manifold", "single point"].iter().enumerate() {
        let r = &mut ratios[k];
        r.sort_by(|x, y| x.0.total_cmp(&y.0));
        println!(
            "{name}: {} pairs, |cycle work| / max energy: median {:.2e}, 90 % {:.2e}, largest {:.2e} {:?}",
            r.len(),
            r[r.len() / 2].0,
            r[r.len() * 9 / 10].0,
            r[r.len() - 1].0,
            r[r.len() - 1].1
        );
    }
    assert!(ratios[0].len() > 50);
    assert!(ratios[0].last().unwrap().0 < 1e-6);
}

/// A block `A` whose top is a facet `F` (`z = 0` for `x <= 0.5`) and, next
/// to it, a bevel `G` sloping down at `alpha` (`x` from 0.5 to 1), and a
/// block `B` on it whose bottom face is `F` (a shared facet, as two Voronoi
/// cells), pressed by `depth`: `G` is nearly coplanar with the facet, and
/// when `B` rocks so that its side over the edge between `F` and `G` goes
/// down by more than `alpha` its overlap along `G`'s normal is the smaller
/// one by about `alpha^2 / 2` of the penetration (the case traced in the
/// prism run, docs/model.md 7). The pair turned to a generic orientation;
/// `x1` the centre of `B`'s box.
fn bevelled(alpha: f64, depth: f64) -> FacePair {
    let e = 0.5;
    let mut a = Vec::new();
    for y in [-1.0, 1.0] {
        a.push(DVec3::new(-1.0, y, -1.0));
        a.push(DVec3::new(1.0, y, -1.0));
        a.push(DVec3::new(-1.0, y, 0.0));
        a.push(DVec3::new(e, y, 0.0));
        a.push(DVec3::new(1.0, y, -(1.0 - e) * alpha.tan()));
    }
    let centre = DVec3::new(0.5 * (e - 1.0), 0.0, 0.75);
    let b = cuboid(DVec3::new(0.5 * (e + 1.0), 1.0, 0.75));
    let shapes = CellShapes::from_cells(&[&a, &b]).unwrap();
    let q = DQuat::from_axis_angle(DVec3::new(0.3, -0.8, 0.5).normalize(), 0.9);
    let x0 = DVec3::new(0.2, -0.1, 0.3);
    FacePair {
        shapes,
        law: law(1e6),
        x0,
        q,
        x1: x0 + q * (centre - depth * DVec3::Z),
        up: q * DVec3::Z,
        size: 1.5,
    }
}

/// The contact energy of `p` along the closed path `path` (cell 0 fixed),
/// `n` steps, and the pair of faces of each step: with the history carried
/// from step to step (`carry`, as the solver does) or a new one at each
/// step (the best pair of faces at each step: the choice before the pair
/// was kept).
fn energies_along(
    p: &FacePair,
    path: impl Fn(f64) -> (DVec3, DQuat),
    n: usize,
    carry: bool,
) -> (Vec<f64>, Vec<Option<ContactFaces>>) {
    let mut history = ContactHistory::new();
    (0..=n)
        .map(|k| {
            let (x, q) = path(k as f64 / n as f64);
            let (step, next) = evaluate(
                &p.shapes,
                &p.law,
                &[[0, 1]],
                &[p.x0, x],
                &[p.q, q],
                &history,
            );
            let faces = next.get_faces(0, 1);
            if carry {
                history = next;
            }
            (step.energy.normal, faces)
        })
        .unzip()
}

/// The largest step-to-step change of `u` over its largest value.
fn largest_jump(u: &[f64]) -> f64 {
    let max = u.iter().copied().fold(0.0, f64::max);
    u.windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(0.0, f64::max)
        / max
}

/// How many times the pair of faces changes along a path.
fn changes(faces: &[Option<ContactFaces>]) -> usize {
    faces.windows(2).filter(|w| w[0] != w[1]).count()
}

/// `B` of [`bevelled`] rocked about the edge of its bottom face over the
/// edge between `F` and `G`, from flat to 1.5 times the bevel's angle and
/// back, three times, sliding a little across the edge and rocking a little
/// the other way. With the best pair of faces at each step (the code before
/// the pair was kept) the reference face takes turns between `F`, `G` and
/// `B`'s bottom: `G`'s polygon is a sliver of `B`'s bottom or nothing, and
/// the energy jumps by half of its largest value (measured: 0.480 of it at
/// 4,000 steps, 0.490 at 8,000: a jump, not a steep slope). With the kept
/// pair, `F` stays the reference face and the energy is smooth (3.5e-3 at
/// 4,000 steps, 1.8e-3 at 8,000: halving with the step).
#[test]
fn a_nearly_coplanar_face_does_not_take_over_the_contact() {
    let (alpha, depth) = (2e-3, 1e-3);
    let p = bevelled(alpha, depth);
    let (ex, ey) = (p.q * DVec3::X, p.q * DVec3::Y);
    let pivot = p.x1 + p.q * DVec3::new(0.75, 0.0, -0.75);
    let path = |t: f64| {
        let w = std::f64::consts::TAU * t;
        let beta = 0.75 * alpha * (1.0 - (3.0 * w).cos());
        let rot = DQuat::from_scaled_axis(beta * ey + 0.2 * alpha * w.sin() * ex);
        let x = pivot + rot * (p.x1 - pivot) + 0.3 * depth * (2.0 * w).sin() * ex;
        (x, rot * p.q)
    };
    let n = 4000;
    let (u_best, f_best) = energies_along(&p, path, n, false);
    let (u_best2, _) = energies_along(&p, path, 2 * n, false);
    let (u, f) = energies_along(&p, path, n, true);
    let (u2, _) = energies_along(&p, path, 2 * n, true);
    let (jump_best, jump) = (largest_jump(&u_best), largest_jump(&u));
    println!(
        "bevel: largest step-to-step jump of the contact energy / max energy: best pair at each \
         step {jump_best:.3e} ({:.3e} with 2x the steps, {} changes of faces), kept pair \
         {jump:.3e} ({:.3e} with 2x the steps, {} changes)",
        largest_jump(&u_best2),
        changes(&f_best),
        largest_jump(&u2),
        changes(&f),
    );
    assert!(f.iter().all(|f| f.is_some()), "in contact all along");
    assert!(
        changes(&f_best) >= 6 && jump_best > 0.2,
        "the scenario flips"
    );
    assert_eq!(changes(&f), 0);
    assert!(jump < 1e-2, "{jump}");
    assert!(
        largest_jump(&u2) < 0.6 * jump,
        "smooth: halves with the step"
    );
    // Deterministic: the same path gives the same bits.
    let (u_again, f_again) = energies_along(&p, path, n, true);
    assert_eq!(f_again, f);
    assert!(
        u_again
            .iter()
            .zip(&u)
            .all(|(a, b)| a.to_bits() == b.to_bits())
    );
}

/// A kept pair of faces that has become clearly worse than the best one is
/// dropped (the contact then is the one a new contact would get), and a
/// pair of faces that names no face is ignored.
#[test]
fn a_kept_pair_of_faces_gives_way_when_clearly_worse() {
    let p = cubes(1e-3);
    let x = [p.x0, p.x1];
    let q = [p.q, p.q];
    let h0 = ContactHistory::new();
    let (first, h1) = evaluate(&p.shapes, &p.law, &[[0, 1]], &x, &q, &h0);
    assert_eq!(first.contacts.len(), 1);
    let kept = h1.get_faces(0, 1).unwrap();
    // Ties between the two coincident faces go to i.
    assert!(!kept.reference_is_j);
    // Cell 0 turned by 0.3 rad about a horizontal axis: its edge cuts into
    // cell 1's bottom face, along whose normal the overlap is now least by
    // far.
    let (e1, _) = p.up.any_orthonormal_pair();
    let q_turned = [DQuat::from_axis_angle(e1, 0.3) * p.q, p.q];
    let x_turned = [p.x0, p.x0 + 0.75 * p.up];
    let fresh = evaluate(&p.shapes, &p.law, &[[0, 1]], &x_turned, &q_turned, &h0);
    let carried = evaluate(&p.shapes, &p.law, &[[0, 1]], &x_turned, &q_turned, &h1);
    assert_eq!(fresh.0.contacts.len(), 1);
    assert!(fresh.1.get_faces(0, 1).unwrap().reference_is_j);
    assert_eq!(carried, fresh);
    // A kept pair naming faces the cells do not have: as a new contact.
    let bogus = ContactFaces {
        reference_is_j: false,
        reference_face: 99,
        incident_face: 99,
    };
    let h = ContactHistory::from_parts_with_faces(
        h1.pairs().to_vec(),
        h1.states().to_vec(),
        vec![Some(bogus)],
    )
    .unwrap();
    assert_eq!(
        evaluate(&p.shapes, &p.law, &[[0, 1]], &x, &q, &h),
        (first.clone(), h1.clone())
    );
    // The incident face out of range alone: the kept reference face with
    // the rule's incident face.
    let h = ContactHistory::from_parts_with_faces(
        h1.pairs().to_vec(),
        h1.states().to_vec(),
        vec![Some(ContactFaces {
            incident_face: 99,
            ..kept
        })],
    )
    .unwrap();
    assert_eq!(
        evaluate(&p.shapes, &p.law, &[[0, 1]], &x, &q, &h),
        (first.clone(), h1.clone())
    );
}
