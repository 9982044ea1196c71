//! Contact forces: normal law, point of application, torques, action =
//! reaction, friction (sliding block, hysteresis, rotating contact).

use crate::common;

use common::{cuboid, truncated_octahedron};
use dem_contact::{
    CellShapes, Contact, ContactHistory, ContactLaw, ContactModel, ContactSpheres, ContactStep,
    coulomb, evaluate, evaluate_single_point, transport_spring,
};
use glam::{DMat3, DQuat, DVec3};

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(f64::MIN_POSITIVE)
}

fn vclose(a: DVec3, b: DVec3, tol: f64) -> bool {
    (a - b).length() <= tol
}

/// Resultant and moment about `o` of a contact's loads on both elements.
fn resultant(c: &Contact, x: &[DVec3], o: DVec3) -> (DVec3, DVec3) {
    let (i, j) = (c.i as usize, c.j as usize);
    let f = c.force_i() + c.force_j();
    let m = (x[i] - o).cross(c.force_i()) + c.torque_i + (x[j] - o).cross(c.force_j()) + c.torque_j;
    (f, m)
}

fn one(
    shapes: &CellShapes,
    law: &ContactLaw,
    x: &[DVec3],
    q: &[DQuat],
    h: &ContactHistory,
) -> (ContactStep, ContactHistory) {
    evaluate(shapes, law, &[[0, 1]], x, q, h)
}

/// A cube with a corner pressed into the flat top of a slab. Single point
/// (parry3d): force `k_n (d - d_0)` along the slab's normal at the corner
/// (midpoint of the witness points), torques `r x F`. Manifold: the
/// penetrated triangle of a face at the corner, `U = 0.15 k_n (d - d_0)^2`
/// and a force `0.3 k_n (d - d_0)` along the same normal, next to the
/// corner. Both: action = reaction, zero moment.
#[test]
fn pressed_corner_gives_normal_force_at_the_contact_point() {
    let slab = cuboid(DVec3::new(3.0, 3.0, 0.5));
    let cube = cuboid(DVec3::splat(0.5));
    let shapes = CellShapes::from_cells(&[&slab, &cube]).unwrap();
    let law = ContactLaw::new(2.0e9, 0.25, 0.3).unwrap();
    // The slab, tilted; the cube with a generic orientation, one corner down.
    let q_slab = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 0.5).normalize(), 0.4);
    let q_cube = q_slab * DQuat::from_euler(glam::EulerRot::XYZ, 0.5, 0.7, 0.2);
    let up = q_slab * DVec3::Z;
    let x_slab = DVec3::new(0.3, -0.2, 0.1);
    let top = x_slab + 0.5 * up;
    // Lowest corner of the cube along `up`, and the second lowest.
    let mut heights: Vec<(f64, DVec3)> = cube
        .iter()
        .map(|v| ((q_cube * *v).dot(up), q_cube * *v))
        .collect();
    heights.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert!(
        heights[1].0 - heights[0].0 > 0.1,
        "one corner clearly lowest"
    );
    let depth = 2e-3;
    // Place the cube so that the corner is `depth` below the slab's top,
    // laterally offset from the slab's centre.
    let lateral = q_slab * DVec3::new(0.8, -0.6, 0.0);
    let corner = top + lateral - depth * up;
    let x_cube = corner - heights[0].1;
    let x = [x_slab, x_cube];
    let q = [q_slab, q_cube];
    let (r0, r1) = (shapes.equivalent_radius(0), shapes.equivalent_radius(1));
    let k_n = law.normal_stiffness(r0, r1);
    let d0 = law.depth_tolerance * (r0 + r1);

    // The manifold.
    let (step, _) = one(&shapes, &law, &x, &q, &ContactHistory::new());
    assert_eq!(step.contacts.len(), 1);
    let c = &step.contacts[0];
    assert!(vclose(c.normal, up, 1e-12), "normal {:?}", c.normal);
    assert!(close(c.depth, depth, 1e-9), "depth {}", c.depth);
    assert_eq!(c.points, 3, "a triangle at the corner");
    let g = depth - d0;
    assert!(close(c.normal_energy, 0.15 * k_n * g * g, 1e-9));
    assert!(close(c.normal_force, 0.3 * k_n * g, 1e-9));
    let f = 0.3 * k_n * g * up;
    assert!(vclose(c.force_j(), f, 1e-9 * f.length()));
    // The friction point (centroid of the penetration) is next to the corner.
    assert!((c.point - corner).length() < 10.0 * depth);
    for o in [DVec3::ZERO, DVec3::new(10.0, -4.0, 7.0), x_cube] {
        let (fr, m) = resultant(c, &x, o);
        assert_eq!(fr, DVec3::ZERO);
        assert!(m.length() <= 1e-12 * f.length() * 10.0, "moment {m:?}");
    }
    // Its moment on the cube is that of the force near the corner.
    assert!(vclose(
        c.torque_j,
        (corner - x_cube).cross(f),
        10.0 * depth * f.length()
    ));

    // The single point.
    let (step, _) = evaluate_single_point(&shapes, &law, &[[0, 1]], &x, &q, &ContactHistory::new());
    assert_eq!(step.contacts.len(), 1);
    let c = &step.contacts[0];
    assert_eq!(c.points, 1);
    assert!(
        vclose(c.normal, up, 1e-9),
        "normal {:?} vs {up:?}",
        c.normal
    );
    assert!(close(c.depth, depth, 1e-9), "depth {}", c.depth);
    assert!(close(c.normal_force, k_n * (depth - d0), 1e-9));
    assert!(close(c.normal_stiffness, k_n, 1e-15));
    // New contact: no tangential spring yet.
    assert_eq!(c.tangential_force, DVec3::ZERO);
    let f = k_n * (depth - d0) * up;
    assert!(vclose(c.force_j(), f, 1e-9 * f.length()));
    assert!(vclose(c.force_i(), -f, 1e-9 * f.length()));
    // Midpoint of the corner and its projection on the slab's top.
    let p = corner + 0.5 * depth * up;
    assert!(vclose(c.point, p, 1e-9), "point {:?} vs {p:?}", c.point);
    let tol_m = 1e-9 * f.length();
    assert!(vclose(c.torque_j, (p - x_cube).cross(f), tol_m));
    assert!(vclose(c.torque_i, (p - x_slab).cross(-f), tol_m));
    assert!(c.torque_j.length() > 1e-3 * f.length(), "a lever arm");
    for o in [DVec3::ZERO, DVec3::new(10.0, -4.0, 7.0), x_cube] {
        let (fr, m) = resultant(c, &x, o);
        assert_eq!(fr, DVec3::ZERO);
        assert!(m.length() <= 1e-12 * f.length() * 10.0, "moment {m:?}");
    }
    assert!(close(
        c.normal_energy,
        0.5 * k_n * (depth - d0).powi(2),
        1e-9
    ));
    assert!(close(step.energy.normal, c.normal_energy, 0.0));
    // Per-element gather.
    let (mut force, mut torque) = ([DVec3::ZERO; 2], [DVec3::ZERO; 2]);
    step.accumulate(&mut force, &mut torque);
    assert_eq!(force[0], -c.force);
    assert_eq!(torque[1], c.torque_j);
}

/// Two truncated octahedra (BCC Voronoi cells) sharing a hexagonal facet
/// exert nothing; pushed together by `delta` along the facet normal they
/// are in contact with depth `delta` along that normal.
#[test]
fn cells_sharing_a_facet_touch_without_force_and_press_with_it() {
    let cell = truncated_octahedron(1e-3);
    let shapes = CellShapes::from_cells(&[&cell, &cell]).unwrap();
    let law = ContactLaw::new(180e9, 0.3, 0.6).unwrap();
    let n = DVec3::ONE.normalize();
    let rot = DQuat::from_axis_angle(DVec3::new(0.3, -1.0, 0.2).normalize(), 1.1);
    let base = DVec3::new(0.01, 0.02, -0.03);
    let q = [rot, rot];
    let touching = [base, base + rot * DVec3::splat(2e-3)];
    let (step, h) = one(&shapes, &law, &touching, &q, &ContactHistory::new());
    assert!(step.contacts.is_empty());
    assert!(h.is_empty());
    assert_eq!(
        step.stats.plane_rejected, 1,
        "the shared facet separates them"
    );
    assert_eq!(step.stats.queried, 0);
    let delta = 1e-6;
    let pressed = [base, touching[1] - delta * (rot * n)];
    let (step, _) = one(&shapes, &law, &pressed, &q, &ContactHistory::new());
    assert_eq!(step.contacts.len(), 1);
    let c = &step.contacts[0];
    assert!(close(c.depth, delta, 1e-6), "depth {} vs {delta}", c.depth);
    assert!(vclose(c.normal, rot * n, 1e-9));
    let r = shapes.equivalent_radius(0);
    let k_n = law.normal_stiffness(r, r);
    assert!(close(
        c.normal_force,
        k_n * (c.depth - law.depth_tolerance * 2.0 * r),
        1e-12
    ));
    // Force on the second cell pushes it away from the first.
    assert!(c.force.dot(pressed[1] - pressed[0]) > 0.0);
}

/// A block of truncated octahedra tiling space, arbitrarily placed and
/// rotated: every neighbour pair touches along a facet, none is in contact.
#[test]
fn a_tiling_of_cells_has_no_contact() {
    let s = 1.7e-3;
    let cell = truncated_octahedron(s);
    let mut centres = Vec::new();
    for a in 0..3 {
        for b in 0..3 {
            for c in 0..3 {
                let p = 4.0 * s * DVec3::new(a as f64, b as f64, c as f64);
                centres.push(p);
                centres.push(p + 2.0 * s * DVec3::ONE);
            }
        }
    }
    let n = centres.len();
    let cells: Vec<&[DVec3]> = vec![&cell; n];
    let shapes = CellShapes::from_cells(&cells).unwrap();
    let law = ContactLaw::new(182.29e9, 0.3, 0.6).unwrap();
    let rot = DQuat::from_axis_angle(DVec3::new(0.7, 0.1, -0.4).normalize(), 2.3);
    let shift = DVec3::new(0.0123, -0.0456, 0.0789);
    let x: Vec<DVec3> = centres.iter().map(|p| shift + rot * *p).collect();
    let q = vec![rot; n];
    let mut model = ContactModel::new(law, 0.05 * s).unwrap();
    let step = model.step(&shapes, &x, &q);
    assert!(
        step.stats.candidates > n as u64 * 4,
        "neighbours are candidates"
    );
    assert_eq!(step.stats.contacts, 0);
    assert_eq!(step.energy.normal, 0.0);
}

/// Sliding block on a plane: stick with `F_t = k_t u` while `k_t u < mu N`,
/// then slip at `|F_t| = mu N`; the dissipated work is `mu N` times the slip
/// distance, the elastic energy `(mu N)^2 / (2 k_t)`, and their sum the work
/// of the imposed displacement.
#[test]
fn sliding_block_gives_the_coulomb_force_and_the_dissipated_work() {
    let (shapes, law, x0, q) = block_on_plane(0.4);
    let k_t = law.tangential_stiffness(shapes.equivalent_radius(0), shapes.equivalent_radius(1));
    let mut h = ContactHistory::new();
    let (step, h1) = one(&shapes, &law, &x0, &q, &h);
    h = h1;
    let n_force = step.contacts[0].normal_force;
    let limit = law.friction * n_force;
    let u_y = limit / k_t;
    let du = u_y / 16.0;
    let (mut work_friction, mut work_ext, mut f_prev) = (0.0, 0.0, 0.0);
    let mut slip_total = 0.0;
    for k in 1..=64 {
        let u = k as f64 * du;
        let x = [x0[0], x0[1] + u * DVec3::X];
        let (step, h1) = one(&shapes, &law, &x, &q, &h);
        h = h1;
        let c = &step.contacts[0];
        assert!(close(c.normal_force, n_force, 1e-12), "N constant");
        assert!(c.tangential_force.y.abs() + c.tangential_force.z.abs() <= 1e-12 * limit);
        let f_t = -c.tangential_force.x; // force the drive exerts
        work_friction += c.friction_work;
        slip_total += c.slip;
        work_ext += 0.5 * (f_prev + f_t) * du;
        f_prev = f_t;
        if k < 16 {
            assert!(!c.slipping, "stick at step {k}");
            assert!(
                close(f_t, k_t * u, 1e-12),
                "F_t = k_t u at step {k}: {f_t} vs {}",
                k_t * u
            );
            assert_eq!(c.friction_work, 0.0);
        } else if k > 16 {
            assert!(c.slipping, "slip at step {k}");
            assert!(close(f_t, limit, 1e-12), "|F_t| = mu N at step {k}");
            assert!(close(c.slip, du, 1e-9));
            let slip = u - u_y;
            assert!(close(work_friction, limit * slip, 1e-12), "W = mu N slip");
            assert!(close(slip_total, slip, 1e-12));
            assert!(close(c.tangential_energy, 0.5 * k_t * u_y * u_y, 1e-12));
            assert!(close(work_ext, c.tangential_energy + work_friction, 1e-12));
        }
        assert!(c.friction_work >= 0.0);
    }
}

/// Reversing the motion gives the spring-slider's hysteresis loop: the work
/// per cycle is `4 mu N (u_amp - mu N / k_t)`, all of it friction work.
#[test]
fn cyclic_sliding_gives_the_spring_slider_loop() {
    let (shapes, law, x0, q) = block_on_plane(0.6);
    let k_t = law.tangential_stiffness(shapes.equivalent_radius(0), shapes.equivalent_radius(1));
    let (step, mut h) = one(&shapes, &law, &x0, &q, &ContactHistory::new());
    let n_force = step.contacts[0].normal_force;
    let limit = law.friction * n_force;
    let u_y = limit / k_t;
    let du = u_y / 8.0;
    let amp_steps = 24; // u_amp = 3 u_y
    let u_amp = amp_steps as f64 * du;
    // 0 -> +A, then two full cycles +A -> -A -> +A.
    let mut path: Vec<i64> = (1..=amp_steps).collect();
    let mut cycle_end = Vec::new();
    for _ in 0..2 {
        path.extend((-amp_steps..amp_steps).rev());
        path.extend(-amp_steps + 1..=amp_steps);
        cycle_end.push(path.len() - 1);
    }
    let (mut u_prev, mut f_prev) = (0.0, 0.0);
    let (mut wf, mut we) = (0.0, 0.0);
    // (friction work, external work, tangential energy) at +A.
    let mut marks = Vec::new();
    for (s, &k) in path.iter().enumerate() {
        let u = k as f64 * du;
        let x = [x0[0], x0[1] + u * DVec3::X];
        let (step, h1) = one(&shapes, &law, &x, &q, &h);
        h = h1;
        let c = &step.contacts[0];
        let f_t = -c.tangential_force.x;
        assert!(f_t.abs() <= limit * (1.0 + 1e-12));
        wf += c.friction_work;
        we += 0.5 * (f_prev + f_t) * (u - u_prev);
        (f_prev, u_prev) = (f_t, u);
        if s + 1 == amp_steps as usize || cycle_end.contains(&s) {
            marks.push((wf, we, c.tangential_energy));
        }
    }
    let expected = 4.0 * limit * (u_amp - u_y);
    assert_eq!(marks.len(), 3);
    for k in 1..3 {
        let (w_f, w_e) = (marks[k].0 - marks[k - 1].0, marks[k].1 - marks[k - 1].1);
        assert!(
            close(w_f, expected, 1e-12),
            "cycle {k}: friction {w_f} vs {expected}"
        );
        assert!(
            close(w_e, expected, 1e-12),
            "cycle {k}: external {w_e} vs {expected}"
        );
        assert!(
            close(marks[k].2, marks[0].2, 1e-12),
            "same stored energy at +A"
        );
    }
}

/// A slab (element 0, fixed) and a unit cube (element 1) pressed into it so
/// that the normal force is 100 kN.
fn block_on_plane(friction: f64) -> (CellShapes, ContactLaw, [DVec3; 2], [DQuat; 2]) {
    let slab = cuboid(DVec3::new(20.0, 20.0, 0.5));
    let cube = cuboid(DVec3::splat(0.5));
    let shapes = CellShapes::from_cells(&[&slab, &cube]).unwrap();
    let law = ContactLaw::new(1e7, 0.2, friction).unwrap();
    let k_n = law.normal_stiffness(shapes.equivalent_radius(0), shapes.equivalent_radius(1));
    let depth = 1e5 / k_n;
    let x0 = [
        DVec3::new(0.0, 0.0, -0.5),
        DVec3::new(0.25, -0.5, 0.5 - depth),
    ];
    (shapes, law, x0, [DQuat::IDENTITY; 2])
}

/// A contact in stick, rotated rigidly (about an axis in the tangent plane,
/// then about the normal): the tangential spring stays in the tangent plane,
/// keeps its length and turns with the pair.
#[test]
fn history_follows_a_rotating_contact() {
    let (shapes, law, x0, q0) = block_on_plane(0.5);
    let k_t = law.tangential_stiffness(shapes.equivalent_radius(0), shapes.equivalent_radius(1));
    let (step, h) = one(&shapes, &law, &x0, &q0, &ContactHistory::new());
    let limit = law.friction * step.contacts[0].normal_force;
    // Stick: u = 0.5 u_y along x + y.
    let u = 0.5 * limit / k_t * DVec3::new(1.0, 1.0, 0.0).normalize();
    let x1 = [x0[0], x0[1] + u];
    let (step, mut h) = one(&shapes, &law, &x1, &q0, &h);
    let f_t0 = step.contacts[0].tangential_force;
    assert!(vclose(f_t0, -k_t * u, 1e-12 * limit));
    let pivot = DVec3::new(1.0, -2.0, 0.3);
    for (axis, steps) in [(DVec3::new(0.0, 1.0, 0.0), 90), (DVec3::Z, 60)] {
        let mut total = DQuat::IDENTITY;
        let mut x = x1;
        let mut q = q0;
        for _ in 0..steps {
            let r = DQuat::from_axis_angle(axis, 1f64.to_radians());
            total = r * total;
            x = [pivot + r * (x[0] - pivot), pivot + r * (x[1] - pivot)];
            q = [r * q[0], r * q[1]];
            let (step, h1) = one(&shapes, &law, &x, &q, &h);
            h = h1;
            let c = &step.contacts[0];
            assert!(!c.slipping);
            assert_eq!(c.friction_work, 0.0);
            assert!(c.tangential_force.dot(c.normal).abs() <= 1e-12 * limit);
            assert!(vclose(c.normal, total * DVec3::Z, 1e-12));
            assert!(
                vclose(c.tangential_force, total * f_t0, 1e-9 * limit),
                "F_t {:?} vs {:?}",
                c.tangential_force,
                total * f_t0
            );
        }
        // Back to the unrotated pair for the next axis.
        let (step, h1) = one(&shapes, &law, &x1, &q0, &h);
        h = h1;
        assert!(vclose(
            step.contacts[0].tangential_force,
            f_t0,
            1e-9 * limit
        ));
    }
}

/// When the normal force drops, the spring slips back to the new Coulomb
/// limit (work >= 0); when the contact ends, the spring's energy is reported
/// as released and the history dropped; a new contact starts from zero.
#[test]
fn unloading_and_separation_release_the_spring() {
    let (shapes, law, x0, q) = block_on_plane(0.5);
    let k_t = law.tangential_stiffness(shapes.equivalent_radius(0), shapes.equivalent_radius(1));
    let (step, h) = one(&shapes, &law, &x0, &q, &ContactHistory::new());
    let c0 = step.contacts[0];
    let u_y = law.friction * c0.normal_force / k_t;
    let x1 = [x0[0], x0[1] + 0.9 * u_y * DVec3::X];
    let (step, h) = one(&shapes, &law, &x1, &q, &h);
    assert!(!step.contacts[0].slipping);
    // Lift the block to half the depth: the limit halves, the spring slips.
    let x2 = [x0[0], x1[1] + 0.5 * c0.depth * DVec3::Z];
    let (step, h) = one(&shapes, &law, &x2, &q, &h);
    let c = step.contacts[0];
    assert!(c.slipping);
    assert!(close(
        c.tangential_force.length(),
        law.friction * c.normal_force,
        1e-12
    ));
    let e_before = 0.5 * k_t * (0.9 * u_y).powi(2);
    assert!(close(
        c.friction_work,
        c.slip * law.friction * c.normal_force,
        1e-12
    ));
    assert!(c.friction_work > 0.0 && c.tangential_energy < e_before);
    // Lift it off: no contact, the spring's energy is released.
    let x3 = [x0[0], x2[1] + c0.depth * DVec3::Z];
    let (step, h) = one(&shapes, &law, &x3, &q, &h);
    assert!(step.contacts.is_empty() && h.is_empty());
    assert!(close(step.energy.released, c.tangential_energy, 1e-12));
    // Back down: a fresh contact, zero spring.
    let (step, _) = one(&shapes, &law, &x1, &q, &h);
    assert_eq!(step.contacts[0].tangential_force, DVec3::ZERO);
}

/// Frictionless law: no tangential force, no history energy.
#[test]
fn frictionless_contact_has_no_tangential_force() {
    let (shapes, mut law, x0, q) = block_on_plane(0.0);
    let (_, h) = one(&shapes, &law, &x0, &q, &ContactHistory::new());
    let x1 = [x0[0], x0[1] + 0.1 * DVec3::X];
    let (step, _) = one(&shapes, &law, &x1, &q, &h);
    assert_eq!(step.contacts[0].tangential_force, DVec3::ZERO);
    assert_eq!(step.energy.friction_work, 0.0);
    law.friction = 0.5;
    law.tangential_ratio = 0.0;
    let (step, _) = one(&shapes, &law, &x1, &q, &h);
    assert_eq!(step.contacts[0].tangential_force, DVec3::ZERO);
}

#[test]
fn coulomb_update_is_the_spring_slider() {
    let k = 2.0;
    let s = coulomb(DVec3::new(0.3, 0.4, 0.0), k, 1.0);
    assert!(!s.slipping && s.work == 0.0 && s.spring == DVec3::new(0.3, 0.4, 0.0));
    let s = coulomb(DVec3::new(3.0, 4.0, 0.0), k, 1.0);
    assert!(s.slipping);
    assert!(close(s.spring.length(), 0.5, 1e-15));
    assert!(close(s.slip, 4.5, 1e-15));
    assert!(close(s.work, 4.5, 1e-15));
    assert!(vclose(
        s.spring.normalize(),
        DVec3::new(0.6, 0.8, 0.0),
        1e-15
    ));
    // Zero limit: no spring, slip = |trial|, no work.
    let s = coulomb(DVec3::X, k, 0.0);
    assert_eq!((s.spring, s.slip, s.work), (DVec3::ZERO, 1.0, 0.0));
}

#[test]
fn spring_transport_follows_rigid_rotations() {
    let s = DVec3::new(0.2, -0.1, 0.0);
    let n = DVec3::Z;
    let r = DMat3::from_quat(DQuat::from_axis_angle(
        DVec3::new(1.0, 2.0, 3.0).normalize(),
        0.7,
    ));
    // Both bodies rotated by r: the spring is rotated by r.
    let t = transport_spring(s, s, &r, &r, r * n);
    assert!(vclose(t, r * s, 1e-15));
    // Bodies rotated differently: mean image, in the tangent plane, same length.
    let r2 = DMat3::from_quat(DQuat::from_axis_angle(DVec3::X, 0.2));
    let t = transport_spring(s, s, &DMat3::IDENTITY, &r2, n);
    assert!(t.dot(n).abs() < 1e-15);
    assert!(close(t.length(), s.length(), 1e-14));
}

/// The sphere geometry: a sphere spun in place on another (its centre fixed,
/// so the normal and the depth, hence `N`, are exactly constant) slides at
/// its contact point by `rho dtheta` per step; the friction force reaches
/// `mu N` and the dissipated work is `mu N` times the slip, through
/// [`ContactModel::step_spheres`] (broad phase included).
#[test]
fn sliding_spheres_give_the_coulomb_force_and_the_dissipated_work() {
    let (r0, r1, depth) = (1.0, 0.5, 1e-3);
    let spheres = ContactSpheres::new(
        vec![DVec3::new(0.1, 0.0, -0.05), DVec3::new(0.05, -0.02, 0.1)],
        vec![r0, r1],
    )
    .unwrap();
    let mut law = ContactLaw::new(1e9, 0.25, 0.4).unwrap();
    law.depth_tolerance = 1e-4;
    let mut model = ContactModel::new(law, 0.05).unwrap();
    let q0 = [
        DQuat::from_axis_angle(DVec3::X, 0.3),
        DQuat::from_axis_angle(DVec3::new(1.0, 1.0, 0.0).normalize(), -0.4),
    ];
    let s0 = DVec3::ZERO;
    let s1 = DVec3::new(0.0, 0.0, r0 + r1 - depth);
    let pose = |theta: f64| {
        let q1 = DQuat::from_axis_angle(DVec3::Y, theta) * q0[1];
        (
            [s0 - q0[0] * spheres.offset(0), s1 - q1 * spheres.offset(1)],
            [q0[0], q1],
        )
    };
    let (x, q) = pose(0.0);
    let step = model.step_spheres(&spheres, &x, &q);
    let c = step.contacts[0];
    let (k_n, d_0) = (
        law.normal_stiffness(r0, r1),
        law.depth_tolerance * (r0 + r1),
    );
    let n_force = k_n * (depth - d_0);
    assert!(close(c.normal_force, n_force, 1e-9));
    assert!(vclose(c.normal, DVec3::Z, 1e-15));
    assert_eq!(
        step.stats.queried, 0,
        "no polyhedral query on the sphere path"
    );
    let k_t = law.tangential_stiffness(r0, r1);
    let limit = law.friction * n_force;
    let u_y = limit / k_t;
    // The contact point is at rho = r1 - depth / 2 from the spinning centre.
    let rho = r1 - 0.5 * depth;
    let dtheta = ((u_y / 16.0) / rho).asin();
    let du = rho * dtheta.sin();
    let (mut work_friction, mut slip_total, mut work_ext, mut f_prev) = (0.0, 0.0, 0.0, 0.0);
    for k in 1..=64 {
        let (x, q) = pose(k as f64 * dtheta);
        let step = model.step_spheres(&spheres, &x, &q);
        let c = step.contacts[0];
        assert!(close(c.normal_force, n_force, 1e-9), "N constant");
        assert!(vclose(c.normal, DVec3::Z, 1e-12));
        // The surface of sphere 1 moves along -x at the contact point: the
        // friction force on it is along +x.
        let f_t = c.tangential_force.x;
        assert!(c.tangential_force.y.abs() + c.tangential_force.z.abs() <= 1e-9 * limit);
        work_friction += c.friction_work;
        slip_total += c.slip;
        work_ext += 0.5 * (f_prev + f_t) * du;
        f_prev = f_t;
        let u = k as f64 * du;
        if k < 16 {
            assert!(!c.slipping, "stick at step {k}");
            assert!(close(f_t, k_t * u, 1e-9), "F_t = k_t u at step {k}");
        } else if k > 16 {
            assert!(c.slipping, "slip at step {k}");
            assert!(close(f_t, limit, 1e-12), "|F_t| = mu N at step {k}");
            let slip = u - u_y;
            assert!(close(slip_total, slip, 1e-9), "slip {slip_total} vs {slip}");
            assert!(close(work_friction, limit * slip, 1e-9), "W = mu N slip");
            assert!(close(c.tangential_energy, 0.5 * k_t * u_y * u_y, 1e-9));
            assert!(close(work_ext, c.tangential_energy + work_friction, 1e-9));
        }
        // The friction torque on the spinning body about its sphere centre
        // opposes the spin (about +y): (p - s1) x F_t = -rho z x f_t x.
        let t_about_centre = c.torque_j - (s1 - x[1]).cross(c.force);
        assert!(vclose(t_about_centre, -rho * f_t * DVec3::Y, 1e-9 * limit));
    }
}
