//! Check 7g: energy consistency of the polyhedral contacts (`dem-contact`
//! in-process, a second or so): two truncated octahedra (the Voronoi cells
//! of the body-centred cubic lattice) pressed together across a hexagonal
//! facet, the upper one driven around a closed cycle of small rotations
//! and, separately, left to vibrate freely (undamped, frictionless, velocity
//! Verlet as the solver steps), with the contact manifold
//! (`dem_contact::evaluate`, what `geometry: polyhedra` uses) and with
//! parry3d's single contact point (`evaluate_single_point`, the previous
//! polyhedral contact).

use dem_contact::{CellShapes, ContactHistory, ContactLaw, evaluate, evaluate_single_point};
use glam::{DQuat, DVec3};

/// Penetration of the pressed facet (m; the cells are 1 m across).
const DEPTH: f64 = 1e-3;

/// The two cells and the pose of the pressed pair.
struct Pair {
    shapes: CellShapes,
    law: ContactLaw,
    x0: DVec3,
    q: DQuat,
    x1: DVec3,
    up: DVec3,
    size: f64,
}

/// The truncated octahedron: the permutations of `(0, +-1, +-2) scale`.
fn truncated_octahedron(scale: f64) -> Vec<DVec3> {
    let mut v = Vec::new();
    for p in [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ] {
        for s1 in [-1.0, 1.0] {
            for s2 in [-1.0, 1.0] {
                let vals = [0.0, s1, 2.0 * s2];
                let mut a = [0.0; 3];
                for k in 0..3 {
                    a[p[k]] = vals[k];
                }
                v.push(DVec3::from_array(a) * scale);
            }
        }
    }
    v
}

fn pair() -> Result<Pair, String> {
    let s = 0.25;
    let cell = truncated_octahedron(s);
    let shapes = CellShapes::from_cells(&[&cell, &cell]).map_err(|e| e.to_string())?;
    let law = ContactLaw::new(1e6, 0.25, 0.0).map_err(|e| e.to_string())?;
    let q = DQuat::from_axis_angle(DVec3::new(0.3, -1.0, 0.2).normalize(), 1.1);
    let up = q * DVec3::ONE.normalize();
    let x0 = DVec3::new(0.01, 0.02, -0.03);
    let l = (2.0 * s * DVec3::ONE).length();
    Ok(Pair {
        shapes,
        law,
        x0,
        q,
        x1: x0 + (l - DEPTH) * up,
        up,
        size: 4.0 * s,
    })
}

/// Force and torque on the upper cell and the contact's normal energy; the
/// history carries from call to call, as the solver's does (with it the
/// manifold keeps its pair of faces).
fn loads(
    p: &Pair,
    manifold: bool,
    x: DVec3,
    q: DQuat,
    h: &mut ContactHistory,
) -> (DVec3, DVec3, f64) {
    let (xs, qs) = ([p.x0, x], [p.q, q]);
    let (step, next) = if manifold {
        evaluate(&p.shapes, &p.law, &[[0, 1]], &xs, &qs, h)
    } else {
        evaluate_single_point(&p.shapes, &p.law, &[[0, 1]], &xs, &qs, h)
    };
    *h = next;
    step.contacts
        .first()
        .map_or((DVec3::ZERO, DVec3::ZERO, 0.0), |c| {
            (c.force_j(), c.torque_j, c.normal_energy)
        })
}

/// Work of the contact loads over the closed cycle (rocking by up to
/// `2 DEPTH / size` about two axes in the facet, so that its rising side
/// lifts off, twisting about the normal, pressing in and out and sliding a
/// little; 20,000 steps, trapezoidal rule) over the largest contact energy
/// on it.
fn cycle(p: &Pair, manifold: bool) -> f64 {
    let a = 2.0 * DEPTH / p.size;
    let (e1, e2) = p.up.any_orthonormal_pair();
    let pose = |t: f64| {
        let w = std::f64::consts::TAU * t;
        let rot = DQuat::from_scaled_axis(
            a * (w.cos() - 1.0) * e1 + a * w.sin() * e2 + 0.5 * a * (2.0 * w).sin() * p.up,
        );
        let shift = 0.3 * DEPTH * ((2.0 * w).sin() * p.up + (3.0 * w).sin() * e1);
        (p.x1 + shift, rot * p.q)
    };
    let n = 20_000;
    let mut h = ContactHistory::new();
    let mut at = |t: f64| {
        let (x, q) = pose(t);
        (x, q, loads(p, manifold, x, q, &mut h))
    };
    let (mut prev, mut work, mut u_max) = (at(0.0), 0.0, 0.0f64);
    for k in 1..=n {
        let next = at(k as f64 / n as f64);
        let dtheta = (next.1 * prev.1.inverse()).to_scaled_axis();
        work +=
            0.5 * ((prev.2.0 + next.2.0).dot(next.0 - prev.0) + (prev.2.1 + next.2.1).dot(dtheta));
        u_max = u_max.max(next.2.2);
        prev = next;
    }
    work / u_max
}

/// Largest `|E - E_0| / E` of the upper cell (1 kg, isotropic inertia),
/// pressed by a constant force `k_n DEPTH` and held laterally by a spring of
/// `k_n / 100`, from a fixed set of velocities and spins (each about the
/// static contact energy), over 200 periods of the normal vibration at 40
/// steps per period.
fn vibration(p: &Pair, manifold: bool) -> f64 {
    let r = p.shapes.equivalent_radius(0);
    let k_n = p.law.normal_stiffness(r, r);
    let (m, inertia) = (1.0, p.size * p.size / 6.0);
    let (press, k_s) = (k_n * DEPTH, 0.01 * k_n);
    let mut h = ContactHistory::new();
    let mut all = |x: DVec3, q: DQuat| {
        let (f, t, u) = loads(p, manifold, x, q, &mut h);
        let d = x - p.x1;
        let lateral = d - d.dot(p.up) * p.up;
        (
            f - press * p.up - k_s * lateral,
            t,
            u + press * d.dot(p.up) + 0.5 * k_s * lateral.length_squared(),
        )
    };
    let e_ref = press * DEPTH;
    let mut v = DVec3::new(0.6, -0.3, 0.74).normalize() * (e_ref / m).sqrt();
    let mut w = DVec3::new(-0.2, 0.9, 0.4).normalize() * (e_ref / inertia).sqrt();
    let (mut x, mut q) = (p.x1, p.q);
    let energy = |v: DVec3, w: DVec3, u: f64| {
        0.5 * m * v.length_squared() + 0.5 * inertia * w.length_squared() + u
    };
    let dt = std::f64::consts::TAU * (m / k_n).sqrt() / 40.0;
    let (mut f, mut t, u) = all(x, q);
    let e0 = energy(v, w, u);
    let mut worst = 0.0f64;
    for _ in 0..200 * 40 {
        v += 0.5 * dt * f / m;
        w += 0.5 * dt * t / inertia;
        x += dt * v;
        q = (DQuat::from_scaled_axis(dt * w) * q).normalize();
        let (f1, t1, u) = all(x, q);
        (f, t) = (f1, t1);
        v += 0.5 * dt * f / m;
        w += 0.5 * dt * t / inertia;
        worst = worst.max((energy(v, w, u) - e0).abs() / e0);
    }
    worst
}

/// The four figures: cycle work / max energy (manifold, single point) and
/// the free vibration's largest energy error (manifold, single point).
pub fn measure() -> Result<[f64; 4], String> {
    let p = pair()?;
    Ok([
        cycle(&p, true),
        cycle(&p, false),
        vibration(&p, true),
        vibration(&p, false),
    ])
}
