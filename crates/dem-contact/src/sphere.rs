//! Contacts between the elements' packing spheres: the conservative contact
//! geometry (the default of the solver, `model.contact.geometry = spheres`).

use glam::{DMat3, DQuat, DVec3};
use rayon::prelude::*;

use crate::error::ContactError;
use crate::law::ContactLaw;
use crate::manifold::NormalLoads;
use crate::narrow::{
    ContactHistory, ContactStep, NarrowStats, PairOut, Workspace, evaluate_pairs_into, finish,
};

/// Elements per parallel chunk of [`ContactSpheres::centres`].
const CENTRE_CHUNK: usize = 1024;

/// Each element's contact body as a sphere fixed in the element: centre at
/// `offset` from the element's centre of mass, in its body frame, and radius
/// `radius` (e.g. the packing sphere of a Voronoi cell: `offset = R^T (s -
/// x)` at assembly, `s` the sphere centre, `x` the centroid, `R` the body ->
/// world rotation). In the world, the centre is `s = x + R offset` at every
/// step.
///
/// Why spheres (see [`evaluate_spheres`]): the normal force between two
/// spheres is the exact gradient of a potential of the two rigid motions, so
/// the contacts neither create nor destroy energy, whatever the rotations;
/// the polyhedral contact's manifold ([`crate::evaluate`]) is too, but only
/// while the pair of faces in contact does not change, and it costs a
/// separating-axis test and a clipping per pair.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ContactSpheres {
    offset: Vec<DVec3>,
    radius: Vec<f64>,
}

impl ContactSpheres {
    /// From body-frame offsets and radii, one per element. Errors: lengths
    /// that differ, a non-finite offset, a radius that is not finite and > 0.
    pub fn new(offset: Vec<DVec3>, radius: Vec<f64>) -> Result<Self, ContactError> {
        if offset.len() != radius.len() {
            return Err(ContactError::Input(format!(
                "{} sphere offsets but {} radii",
                offset.len(),
                radius.len()
            )));
        }
        if let Some(c) = offset.iter().position(|o| !o.is_finite()) {
            return Err(ContactError::Shape {
                cell: c,
                reason: "non-finite sphere centre".into(),
            });
        }
        if let Some(c) = radius.iter().position(|r| !(r.is_finite() && *r > 0.0)) {
            return Err(ContactError::Shape {
                cell: c,
                reason: format!("sphere radius {} is not finite and > 0", radius[c]),
            });
        }
        Ok(ContactSpheres { offset, radius })
    }

    /// From world-frame sphere centres at the elements' current pose
    /// (`centroid`, body -> world `orientation`): `offset = orientation^-1
    /// (sphere_centre - centroid)`. Errors as [`ContactSpheres::new`], and
    /// arrays of different lengths.
    pub fn from_world(
        sphere_centre: &[DVec3],
        radius: &[f64],
        centroid: &[DVec3],
        orientation: &[DQuat],
    ) -> Result<Self, ContactError> {
        let n = sphere_centre.len();
        if radius.len() != n || centroid.len() != n || orientation.len() != n {
            return Err(ContactError::Input(format!(
                "{n} sphere centres but {} radii, {} centroids and {} orientations",
                radius.len(),
                centroid.len(),
                orientation.len()
            )));
        }
        let offset = (0..n)
            .map(|c| orientation[c].inverse() * (sphere_centre[c] - centroid[c]))
            .collect();
        Self::new(offset, radius.to_vec())
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.radius.len()
    }

    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.radius.is_empty()
    }

    /// Radius of element `c`'s sphere (m); also its stiffness radius.
    pub fn radius(&self, c: usize) -> f64 {
        self.radius[c]
    }

    /// All radii.
    pub fn radii(&self) -> &[f64] {
        &self.radius
    }

    /// Body-frame offset of element `c`'s sphere centre from its centre of mass (m).
    pub fn offset(&self, c: usize) -> DVec3 {
        self.offset[c]
    }

    /// The largest lever arm of a contact force on element `c` about its
    /// centre of mass: `|offset| + radius` (the contact point is on the
    /// sphere's surface; the normal force acts at the sphere centre, lever
    /// `|offset|`).
    pub fn lever_arm(&self, c: usize) -> f64 {
        self.offset[c].length() + self.radius[c]
    }

    /// World sphere centres `s = x + R offset` at the pose (`position`,
    /// `orientation`), written to `out` (resized). Parallel over fixed
    /// chunks; every entry is a function of its element only.
    ///
    /// Panics if the arrays do not have one entry per element.
    pub fn centres(&self, position: &[DVec3], orientation: &[DQuat], out: &mut Vec<DVec3>) {
        let n = self.len();
        assert!(
            position.len() == n && orientation.len() == n,
            "one position and one orientation per sphere"
        );
        out.resize(n, DVec3::ZERO);
        out.par_chunks_mut(CENTRE_CHUNK)
            .enumerate()
            .for_each(|(ch, o)| {
                for (k, s) in o.iter_mut().enumerate() {
                    let e = ch * CENTRE_CHUNK + k;
                    *s = position[e] + orientation[e] * self.offset[e];
                }
            });
    }
}

/// The normal contact potential of two spheres, `U = k_n (d - d_0)_+^2 / 2`
/// with `d = r_i + r_j - |s_j - s_i|`, `k_n = law.normal_stiffness(r_i,
/// r_j)`, `d_0 = law.depth_tolerance (r_i + r_j)` (J). The normal loads of
/// [`evaluate_spheres`] are minus its gradient.
pub fn sphere_potential(law: &ContactLaw, r_i: f64, r_j: f64, s_i: DVec3, s_j: DVec3) -> f64 {
    let d = r_i + r_j - (s_j - s_i).length();
    let g = d - law.depth_tolerance * (r_i + r_j);
    if g > 0.0 {
        0.5 * law.normal_stiffness(r_i, r_j) * g * g
    } else {
        0.0
    }
}

/// Detects and evaluates the contacts between the spheres of `spheres` among
/// `candidates`.
///
/// * `law`: the contact law (assumed valid); its stiffness radii are the
///   sphere radii: `k_n = E A_c / L_c`, `A_c = area_factor pi R_i R_j`,
///   `L_c = R_i + R_j`, `d_0 = depth_tolerance (R_i + R_j)`;
/// * `candidates`: pairs `[i, j]`, `i < j`, strictly increasing (e.g. a
///   [`crate::BroadPhase`] updated with [`crate::BroadPhase::update_spheres`]
///   on `centres` and [`ContactSpheres::radii`]);
/// * `position`, `orientation`: centres of mass and body -> world rotations;
/// * `centres`: the sphere centres at that pose ([`ContactSpheres::centres`]);
/// * `history`: the friction history of the previous call.
///
/// Per pair, with `s_i`, `s_j` the sphere centres: depth `d = R_i + R_j -
/// |s_j - s_i|`, unit normal `n = (s_j - s_i) / |s_j - s_i|` (from `i` to
/// `j`); a contact when `d > d_0`.
///
/// **Normal force** `f = k_n (d - d_0)`, applied **at the sphere centres**:
/// `+f n` on `j` at `s_j`, `-f n` on `i` at `s_i`, so the torques about the
/// centres of mass are `(s_j - x_j) x f n` and `(s_i - x_i) x (-f n)`. This
/// is exactly minus the gradient of `U = k_n (d - d_0)^2 / 2`
/// ([`sphere_potential`]) with respect to the two rigid motions: a
/// translation `dx_j` moves `s_j` by `dx_j`, a rotation `dtheta_j` moves it
/// by `dtheta_j x (s_j - x_j)` (the centre is a point fixed in the body), and
/// `dd = -n . ds_j`, so `dU = -f n . dx_j - ((s_j - x_j) x f n) . dtheta_j`
/// (and the same for `i` with `-n`). The normal loads are therefore a
/// conservative force field on the rigid motions: the work they do along any
/// path is `-dU`, whatever the rotations (no kink: `d` is smooth in the
/// poses wherever `s_i != s_j`), and a symplectic integrator conserves
/// `E_kin + U` to `O(dt^2)` (tested). Their resultant is zero and so is their
/// moment about any point (`(s_j - s_i) x n = 0`).
///
/// **Tangential force** (friction, only with [`ContactLaw::has_friction`]):
/// the elastic-slip spring of [`crate::evaluate`] (transported previous
/// spring plus the tangential relative displacement of the material points
/// at the previous contact point, capped by [`crate::coulomb`] at `mu f`),
/// applied at the **contact point** `p = (s_i + R_i n + s_j - R_j n) / 2`
/// (midway between the two sphere surfaces along `n`): `F_t` on `j`, `-F_t`
/// on `i`, torques `(p - x) x F`. Its elastic energy and slip work are booked
/// in [`crate::ContactEnergy`] as for the polyhedra; the pair's resultant and
/// moment are zero too.
///
/// [`Contact::point`] is `p`, [`Contact::force`] the total force on `j`
/// (`f n + F_t`); [`Contact::torque_i`], [`Contact::torque_j`] include both
/// parts. No parry3d query is made ([`NarrowStats::queried`] stays 0;
/// pairs apart count in [`NarrowStats::sphere_rejected`]). Parallel over
/// fixed chunks: the result does not depend on the thread count.
///
/// Panics if the arrays do not have one entry per element, or if the
/// candidates are not strictly increasing pairs `i < j` of valid indices.
///
/// [`Contact::point`]: crate::Contact::point
/// [`Contact::force`]: crate::Contact::force
/// [`Contact::torque_i`]: crate::Contact::torque_i
/// [`Contact::torque_j`]: crate::Contact::torque_j
pub fn evaluate_spheres(
    spheres: &ContactSpheres,
    law: &ContactLaw,
    candidates: &[[u32; 2]],
    position: &[DVec3],
    orientation: &[DQuat],
    centres: &[DVec3],
    history: &ContactHistory,
) -> (ContactStep, ContactHistory) {
    let mut out = (ContactStep::default(), ContactHistory::new());
    evaluate_spheres_into(
        spheres,
        law,
        (candidates, position, orientation, centres, history),
        &mut Workspace::default(),
        (&mut out.0, &mut out.1),
    );
    out
}

/// [`evaluate_spheres`] into `out` (step, next history), with the buffers of
/// `workspace`.
#[allow(clippy::type_complexity)]
pub(crate) fn evaluate_spheres_into(
    spheres: &ContactSpheres,
    law: &ContactLaw,
    (candidates, position, orientation, centres, history): (
        &[[u32; 2]],
        &[DVec3],
        &[DQuat],
        &[DVec3],
        &ContactHistory,
    ),
    workspace: &mut Workspace,
    out: (&mut ContactStep, &mut ContactHistory),
) {
    let n = spheres.len();
    assert!(
        position.len() == n && orientation.len() == n && centres.len() == n,
        "one position, orientation and sphere centre per element"
    );
    evaluate_pairs_into(
        n,
        law,
        candidates,
        history,
        |c| spheres.radius[c],
        |i, j, stats, _| {
            sphere_pair(
                spheres,
                law,
                i,
                j,
                (position, orientation, centres),
                history,
                stats,
            )
        },
        workspace,
        out,
    );
}

#[inline]
fn sphere_pair(
    spheres: &ContactSpheres,
    law: &ContactLaw,
    i: u32,
    j: u32,
    (position, orientation, centres): (&[DVec3], &[DQuat], &[DVec3]),
    history: &ContactHistory,
    stats: &mut NarrowStats,
) -> Option<PairOut> {
    let (iu, ju) = (i as usize, j as usize);
    let (ri, rj) = (spheres.radius[iu], spheres.radius[ju]);
    let (si, sj) = (centres[iu], centres[ju]);
    let delta = sj - si;
    let dist2 = delta.length_squared();
    let tol = law.depth_tolerance * (ri + rj);
    let reach = ri + rj - tol;
    if dist2 >= reach * reach || dist2.is_nan() {
        stats.sphere_rejected += 1;
        return None;
    }
    let dist = dist2.sqrt();
    if dist == 0.0 {
        // Coincident centres: no normal (never happens between cells).
        stats.sphere_rejected += 1;
        return None;
    }
    let normal = delta / dist;
    let depth = ri + rj - dist;
    let k_n = law.normal_stiffness(ri, rj);
    let f_n = k_n * (depth - tol);
    let point = 0.5 * ((si + ri * normal) + (sj - rj * normal));
    let (xi, xj) = (position[iu], position[ju]);
    let (rot_i, rot_j) = if law.has_friction() {
        (
            DMat3::from_quat(orientation[iu]),
            DMat3::from_quat(orientation[ju]),
        )
    } else {
        // Only the anchors use them (unused without friction).
        (DMat3::IDENTITY, DMat3::IDENTITY)
    };
    // The normal force acts at the sphere centres.
    let f_normal = f_n * normal;
    let loads = NormalLoads {
        point,
        normal,
        depth,
        normal_force: f_n,
        force_j: f_normal,
        torque_i: (si - xi).cross(-f_normal),
        torque_j: (sj - xj).cross(f_normal),
        energy: 0.5 * f_n * (depth - tol),
        points: 1,
    };
    let (contact, state) = finish(
        law,
        (i, j),
        (xi, xj),
        (&rot_i, &rot_j),
        k_n,
        &loads,
        history.get(i, j),
        stats,
    );
    Some((contact, state, None))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::BroadPhase;

    fn law(friction: f64) -> ContactLaw {
        stiff_law(1e9, friction)
    }

    fn stiff_law(young: f64, friction: f64) -> ContactLaw {
        let mut l = ContactLaw::new(young, 0.25, friction).unwrap();
        l.depth_tolerance = 1e-3;
        l
    }

    /// Two elements whose spheres are off their centres of mass.
    fn pair_bodies() -> ContactSpheres {
        ContactSpheres::new(
            vec![DVec3::new(0.1, -0.05, 0.2), DVec3::new(-0.15, 0.1, 0.05)],
            vec![0.5, 0.4],
        )
        .unwrap()
    }

    fn eval(
        s: &ContactSpheres,
        law: &ContactLaw,
        x: &[DVec3],
        q: &[DQuat],
        h: &ContactHistory,
    ) -> (ContactStep, ContactHistory) {
        let mut c = Vec::new();
        s.centres(x, q, &mut c);
        evaluate_spheres(s, law, &[[0, 1]], x, q, &c, h)
    }

    fn potential(s: &ContactSpheres, law: &ContactLaw, x: &[DVec3], q: &[DQuat]) -> f64 {
        let mut c = Vec::new();
        s.centres(x, q, &mut c);
        sphere_potential(law, s.radius(0), s.radius(1), c[0], c[1])
    }

    fn pose() -> ([DVec3; 2], [DQuat; 2]) {
        let q0 = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 0.7);
        let q1 = DQuat::from_axis_angle(DVec3::new(-2.0, 0.5, 1.0).normalize(), 1.9);
        let x0 = DVec3::new(0.3, -0.2, 0.1);
        let mut c = [DVec3::ZERO; 2];
        c[0] = x0 + q0 * pair_bodies().offset(0);
        // Sphere 1 at 0.85 from sphere 0 (depth 0.05), along a skew direction.
        let s1 = c[0] + 0.85 * DVec3::new(0.6, 0.64, 0.48);
        let x1 = s1 - q1 * pair_bodies().offset(1);
        ([x0, x1], [q0, q1])
    }

    #[test]
    fn a_pair_has_zero_resultant_and_zero_moment_about_any_point() {
        let s = pair_bodies();
        let law = law(0.3);
        let (mut x, q) = pose();
        let (_, h) = eval(&s, &law, &x, &q, &ContactHistory::new());
        // Shear a little: a tangential spring develops.
        x[1] += DVec3::new(1e-4, -2e-4, 0.5e-4);
        let (step, _) = eval(&s, &law, &x, &q, &h);
        let c = step.contacts[0];
        assert!(c.tangential_force.length() > 0.0 && c.normal_force > 0.0);
        let (mut f, mut t) = ([DVec3::ZERO; 2], [DVec3::ZERO; 2]);
        step.accumulate(&mut f, &mut t);
        let scale = c.force.length();
        assert!((f[0] + f[1]).length() <= 1e-12 * scale);
        for o in [DVec3::ZERO, DVec3::new(3.0, -7.0, 2.0), x[0], x[1]] {
            let m = t[0] + t[1] + (x[0] - o).cross(f[0]) + (x[1] - o).cross(f[1]);
            assert!(
                m.length() <= 1e-12 * scale * (1.0 + o.length()),
                "moment {m} about {o}"
            );
        }
    }

    #[test]
    fn force_and_torque_are_minus_the_gradient_of_the_potential() {
        let s = pair_bodies();
        let law = law(0.0);
        let (x, q) = pose();
        let (step, _) = eval(&s, &law, &x, &q, &ContactHistory::new());
        let c = step.contacts[0];
        let (mut f, mut t) = ([DVec3::ZERO; 2], [DVec3::ZERO; 2]);
        step.accumulate(&mut f, &mut t);
        assert!((c.normal_energy - potential(&s, &law, &x, &q)).abs() <= 1e-15 * c.normal_energy);
        let h = 1e-6;
        for e in 0..2 {
            for a in 0..3 {
                let dir = DVec3::AXES[a];
                // Translation.
                let (mut xp, mut xm) = (x, x);
                xp[e] += h * dir;
                xm[e] -= h * dir;
                let g = (potential(&s, &law, &xp, &q) - potential(&s, &law, &xm, &q)) / (2.0 * h);
                assert!(
                    (-g - f[e][a]).abs() <= 1e-6 * f[e].length(),
                    "force {e} {a}: {} vs {}",
                    -g,
                    f[e][a]
                );
                // Rotation about the centre of mass (world axis).
                let (mut qp, mut qm) = (q, q);
                qp[e] = DQuat::from_scaled_axis(h * dir) * q[e];
                qm[e] = DQuat::from_scaled_axis(-h * dir) * q[e];
                let g = (potential(&s, &law, &x, &qp) - potential(&s, &law, &x, &qm)) / (2.0 * h);
                assert!(
                    (-g - t[e][a]).abs() <= 1e-6 * f[e].length() * 0.5,
                    "torque {e} {a}: {} vs {}",
                    -g,
                    t[e][a]
                );
            }
        }
        assert!(
            t[0].length() > 1e-3 * f[0].length(),
            "the test needs torques"
        );
    }

    /// Frictionless collision of two rotating bodies (isotropic inertia),
    /// velocity Verlet with exact rotation drifts; returns the largest
    /// relative error of `E_kin + U` over the run and the final one.
    fn collide(dt: f64) -> (f64, f64, f64) {
        let s = pair_bodies();
        // k_n ~ 7e6 N/m: a contact lasts ~ 2e-3 s.
        let law = stiff_law(1e7, 0.0);
        let (m, inertia) = ([2.0, 1.5], [0.3, 0.2]);
        let mut x = [DVec3::ZERO, DVec3::new(1.2, 0.3, -0.1)];
        let mut q = [
            DQuat::from_axis_angle(DVec3::Y, 0.4),
            DQuat::from_axis_angle(DVec3::X, -0.8),
        ];
        let mut v = [DVec3::new(1.0, 0.1, 0.0), DVec3::new(-1.0, 0.0, 0.05)];
        let mut w = [DVec3::new(0.0, 0.0, 3.0), DVec3::new(2.0, -1.0, 0.0)];
        let energy = |x: &[DVec3; 2], q: &[DQuat; 2], v: &[DVec3; 2], w: &[DVec3; 2]| {
            let k: f64 = (0..2)
                .map(|e| {
                    0.5 * m[e] * v[e].length_squared() + 0.5 * inertia[e] * w[e].length_squared()
                })
                .sum();
            k + potential(&s, &law, x, q)
        };
        let loads = |x: &[DVec3; 2], q: &[DQuat; 2]| {
            let (st, _) = eval(&s, &law, x, q, &ContactHistory::new());
            let (mut f, mut t) = ([DVec3::ZERO; 2], [DVec3::ZERO; 2]);
            st.accumulate(&mut f, &mut t);
            (f, t, st.contacts.len())
        };
        let e0 = energy(&x, &q, &v, &w);
        let (mut f, mut t, _) = loads(&x, &q);
        let (mut worst, mut touched, mut peak_u) = (0.0f64, false, 0.0f64);
        let steps = (1.0 / dt) as usize;
        for _ in 0..steps {
            for e in 0..2 {
                v[e] += 0.5 * dt * f[e] / m[e];
                w[e] += 0.5 * dt * t[e] / inertia[e];
                x[e] += dt * v[e];
                q[e] = (DQuat::from_scaled_axis(dt * w[e]) * q[e]).normalize();
            }
            let l = loads(&x, &q);
            (f, t) = (l.0, l.1);
            touched |= l.2 > 0;
            for e in 0..2 {
                v[e] += 0.5 * dt * f[e] / m[e];
                w[e] += 0.5 * dt * t[e] / inertia[e];
            }
            peak_u = peak_u.max(potential(&s, &law, &x, &q));
            worst = worst.max((energy(&x, &q, &v, &w) - e0).abs() / e0);
        }
        assert!(touched, "the bodies must collide");
        assert_eq!(loads(&x, &q).2, 0, "the bodies must have separated");
        (worst, (energy(&x, &q, &v, &w) - e0).abs() / e0, peak_u / e0)
    }

    #[test]
    fn a_frictionless_collision_with_rotation_conserves_energy_to_dt_squared() {
        // Contact duration ~ pi sqrt(m / k_n) ~ 1e-3 s: 1e-5 and 5e-6 resolve it.
        let (w1, end1, peak) = collide(1e-5);
        let (w2, end2, _) = collide(5e-6);
        assert!(peak > 0.1, "a real collision: peak U / E = {peak}");
        assert!(w1 < 1e-3 && end1 < 1e-4, "worst {w1}, end {end1}");
        // Second order: halving dt divides the error by about 4.
        assert!(w1 / w2 > 3.0 && w1 / w2 < 6.0, "worst {w1} then {w2}");
        // After the collision the energy is back to round-off / O(dt^2).
        assert!(end2 <= end1.max(1e-12), "end {end1} then {end2}");
    }

    #[test]
    fn the_broad_phase_on_spheres_finds_every_touching_pair() {
        let n = 60;
        let offset: Vec<DVec3> = (0..n)
            .map(|k| 0.1 * DVec3::new((k % 3) as f64 - 1.0, (k % 5) as f64 * 0.2, 0.1))
            .collect();
        let radius: Vec<f64> = (0..n).map(|k| 0.4 + 0.01 * (k % 7) as f64).collect();
        let s = ContactSpheres::new(offset, radius).unwrap();
        let x: Vec<DVec3> = (0..n)
            .map(|k| DVec3::new((k % 4) as f64, ((k / 4) % 4) as f64, (k / 16) as f64) * 0.78)
            .collect();
        let q: Vec<DQuat> = (0..n)
            .map(|k| {
                DQuat::from_axis_angle(DVec3::new(1.0, k as f64, 2.0).normalize(), 0.1 * k as f64)
            })
            .collect();
        let mut c = Vec::new();
        s.centres(&x, &q, &mut c);
        let mut b = BroadPhase::new(0.05).unwrap();
        assert!(b.update_spheres(s.radii(), &c));
        let law = law(0.0);
        let (step, _) =
            evaluate_spheres(&s, &law, b.candidates(), &x, &q, &c, &ContactHistory::new());
        let mut brute = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                if sphere_potential(&law, s.radius(i), s.radius(j), c[i], c[j]) > 0.0 {
                    brute.push([i as u32, j as u32]);
                }
            }
        }
        let found: Vec<[u32; 2]> = step.contacts.iter().map(|c| [c.i, c.j]).collect();
        assert!(!brute.is_empty());
        assert_eq!(found, brute);
        assert_eq!(step.stats.queried, 0);
    }
}
