//! The element pass ([`element_pass`]): per element, the gather of its
//! bonds' loads in a fixed order, then velocity Verlet (docs/model.md section 6)
//! with damping; its statistics per chunk ([`ElementStats`]).

use super::*;

/// What a chunk of the element pass reports.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ElementStats {
    /// Kinetic energy of the free degrees of freedom at the full step (J).
    pub kinetic: f64,
    /// Work of the damping forces in the half kick that completes this step (J, >= 0).
    pub w_damping_complete: f64,
    /// Work of the damping forces in the half kick that starts the next step (J, >= 0).
    pub w_damping_start: f64,
    /// External work of the platens over the last drift (J).
    pub w_ext: f64,
    /// Sum of the bonds' y-forces on the top platen elements (N).
    pub reaction_top: f64,
    /// Sum of the bonds' y-forces on the bottom platen elements (N).
    pub reaction_bottom: f64,
    /// Sums over the gauge sets (m): y of the lower and upper gauge planes,
    /// x of the two x-side layers, z of the two z-side layers
    /// (order of [`role::GAUGES`]).
    pub gauge: [f64; 6],
    /// First element (index) with a non-finite state, or `u32::MAX`.
    pub first_non_finite: u32,
}

impl ElementStats {
    pub(super) fn empty() -> Self {
        ElementStats {
            first_non_finite: u32::MAX,
            ..Default::default()
        }
    }

    pub(super) fn add(mut self, o: &ElementStats) -> Self {
        self.kinetic += o.kinetic;
        self.w_damping_complete += o.w_damping_complete;
        self.w_damping_start += o.w_damping_start;
        self.w_ext += o.w_ext;
        self.reaction_top += o.reaction_top;
        self.reaction_bottom += o.reaction_bottom;
        for (a, b) in self.gauge.iter_mut().zip(&o.gauge) {
            *a += b;
        }
        self.first_non_finite = self.first_non_finite.min(o.first_non_finite);
        self
    }
}

/// Sums chunk statistics in chunk order (deterministic).
pub fn sum_element_stats(chunks: &[ElementStats]) -> ElementStats {
    chunks.iter().fold(ElementStats::empty(), |a, c| a.add(c))
}

/// How the element pass moves the elements this step.
#[derive(Clone, Copy, Debug)]
pub struct Drive {
    /// Whether the platen layers are held (false: the whole specimen is free,
    /// as in the prestress equilibration).
    pub platens_active: bool,
    /// y-velocity of the top platen over the coming drift (m/s).
    pub top_velocity: f64,
    /// Whether to complete the previous step's second half kick (false only
    /// for the very first pass, whose velocities are the initial ones).
    pub complete_kick: bool,
}

/// Gathers the loads, finishes the velocity Verlet step (half kick), measures,
/// then starts the next one (half kick, drift). Positions and rotations are
/// left at the next step; measurements refer to the current one.
///
/// In a scene with contacts, each element's contact force and torque of the
/// last [`crate::contact::contact_pass`] are added after its bonds' loads;
/// without, the pass is the one monomorphised with no contact load (no
/// extra load, no branch).
pub fn element_pass(scene: &mut Scene, drive: Drive, out: &mut Vec<ElementStats>) {
    let Scene {
        elements,
        bonds,
        adjacency,
        params,
        contact,
        fixtures,
    } = scene;
    let ctx = Ctx::of(params, drive, fixtures.as_ref());
    match contact {
        None => run_elements::<false>(elements, bonds, adjacency, &ctx, &[], &[], out),
        Some(c) => run_elements::<true>(elements, bonds, adjacency, &ctx, &c.force, &c.torque, out),
    }
}

#[allow(clippy::too_many_arguments)]
pub(super) fn run_elements<const CONTACT: bool>(
    el: &mut Elements,
    bonds: &Bonds,
    adj: &Adjacency,
    ctx: &Ctx,
    contact_force: &[DVec3],
    contact_torque: &[DVec3],
    out: &mut Vec<ElementStats>,
) {
    let loads = &bonds.loads[..];
    let chunks = el.len().div_ceil(ELEMENT_CHUNK);
    (
        el.position.par_chunks_mut(ELEMENT_CHUNK),
        el.velocity.par_chunks_mut(ELEMENT_CHUNK),
        el.orientation.par_chunks_mut(ELEMENT_CHUNK),
        el.rotation.par_chunks_mut(ELEMENT_CHUNK),
        el.angular_momentum.par_chunks_mut(ELEMENT_CHUNK),
        el.force.par_chunks_mut(ELEMENT_CHUNK),
        el.torque.par_chunks_mut(ELEMENT_CHUNK),
    )
        .into_par_iter()
        .enumerate()
        .map(|(c, (x, v, q, r, l, f, t))| {
            let consts = lanes::ElementConsts {
                mass: &el.mass,
                inv_mass: &el.inv_mass,
                inv_inertia: &el.inv_inertia,
                role: &el.role,
            };
            let extra = CONTACT.then_some((contact_force, contact_torque));
            let chunk = ElementRun {
                x,
                v,
                q,
                r,
                l,
                f,
                t,
            };
            update_chunk(ctx, c * ELEMENT_CHUNK, &consts, adj, loads, extra, chunk)
        })
        .collect_into_vec(out);
    debug_assert_eq!(out.len(), chunks);
}

/// The element arrays of a run of elements (a chunk, or a fused chunk).
pub(super) struct ElementRun<'a> {
    pub(super) x: &'a mut [DVec3],
    pub(super) v: &'a mut [DVec3],
    pub(super) q: &'a mut [DQuat],
    pub(super) r: &'a mut [DMat3],
    pub(super) l: &'a mut [DVec3],
    pub(super) f: &'a mut [DVec3],
    pub(super) t: &'a mut [DVec3],
}

impl<'a> ElementRun<'a> {
    /// The first `at` elements and the rest.
    pub(super) fn split_at(self, at: usize) -> (ElementRun<'a>, ElementRun<'a>) {
        let (x0, x1) = self.x.split_at_mut(at);
        let (v0, v1) = self.v.split_at_mut(at);
        let (q0, q1) = self.q.split_at_mut(at);
        let (r0, r1) = self.r.split_at_mut(at);
        let (l0, l1) = self.l.split_at_mut(at);
        let (f0, f1) = self.f.split_at_mut(at);
        let (t0, t1) = self.t.split_at_mut(at);
        (
            ElementRun {
                x: x0,
                v: v0,
                q: q0,
                r: r0,
                l: l0,
                f: f0,
                t: t0,
            },
            ElementRun {
                x: x1,
                v: v1,
                q: q1,
                r: r1,
                l: l1,
                f: f1,
                t: t1,
            },
        )
    }
}

/// Gather and update of one element chunk (`base` its first element), the
/// free elements [`lanes::Lane`]`::N` at a time: its statistics.
#[inline(always)]
pub(super) fn update_chunk<L: LoadSource + ?Sized>(
    ctx: &Ctx,
    base: usize,
    consts: &lanes::ElementConsts,
    adj: &Adjacency,
    loads: &L,
    extra_lanes: Option<(&[DVec3], &[DVec3])>,
    chunk: ElementRun,
) -> ElementStats {
    let ElementRun {
        x,
        v,
        q,
        r,
        l,
        f,
        t,
    } = chunk;
    let mut st = ElementStats::empty();
    const N: usize = <lanes::Lane as Lanes>::N;
    let mut k = 0;
    while k < x.len() {
        let e = base + k;
        if k + N <= x.len()
            && !(ctx.platens_held && consts.role[e..e + N].iter().any(|r| r & role::PLATEN != 0))
            && !ctx.fixtures.is_some_and(|fx| fx.any_held(e, N))
            && lanes::update_free(
                ctx,
                e,
                consts,
                adj,
                loads,
                extra_lanes,
                lanes::FreeSlots {
                    x: &mut x[k..k + N],
                    v: &mut v[k..k + N],
                    q: &mut q[k..k + N],
                    r: &mut r[k..k + N],
                    l: &mut l[k..k + N],
                    f: &mut f[k..k + N],
                    t: &mut t[k..k + N],
                },
                &mut st,
            )
        {
            k += N;
            continue;
        }
        let mut s = ElementSlot {
            x: &mut x[k],
            v: &mut v[k],
            q: &mut q[k],
            r: &mut r[k],
            l: &mut l[k],
            f: &mut f[k],
            t: &mut t[k],
        };
        let mass = (consts.mass[e], consts.inv_mass[e]);
        let extra = extra_lanes.map(|(fc, tc)| (fc[e], tc[e]));
        update_element(
            ctx,
            e,
            mass,
            consts.inv_inertia[e],
            consts.role[e],
            adj,
            loads,
            extra,
            &mut s,
            &mut st,
        );
        k += 1;
    }
    st
}

pub(super) struct Ctx<'a> {
    pub(super) dt: f64,
    pub(super) damping: Damping,
    pub(super) platens: Platens,
    pub(super) drive: Drive,
    /// Whether the platen layers are held this step.
    pub(super) platens_held: bool,
    /// The scene's fixtures while the loading holds the specimen (not in
    /// the free equilibration).
    pub(super) fixtures: Option<&'a Fixtures>,
    /// Gravity and the physical masses it acts on.
    pub(super) gravity: Option<(DVec3, &'a [f64])>,
}

impl<'a> Ctx<'a> {
    pub(super) fn of(p: &SceneParams, drive: Drive, fixtures: Option<&'a Fixtures>) -> Self {
        let fixtures = fixtures.filter(|_| drive.platens_active);
        Ctx {
            dt: p.dt,
            damping: p.damping,
            platens: p.platens,
            drive,
            platens_held: drive.platens_active && p.platens != Platens::None,
            fixtures,
            gravity: fixtures.and_then(Fixtures::gravity),
        }
    }
}

pub(super) struct ElementSlot<'a> {
    pub(super) x: &'a mut DVec3,
    pub(super) v: &'a mut DVec3,
    pub(super) q: &'a mut DQuat,
    pub(super) r: &'a mut DMat3,
    pub(super) l: &'a mut DVec3,
    pub(super) f: &'a mut DVec3,
    pub(super) t: &'a mut DVec3,
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn update_element(
    ctx: &Ctx,
    e: usize,
    (m, inv_m): (f64, f64),
    inv_inertia: DVec3,
    role: u8,
    adj: &Adjacency,
    loads: &(impl LoadSource + ?Sized),
    extra: Option<(DVec3, DVec3)>,
    s: &mut ElementSlot,
    st: &mut ElementStats,
) {
    let h = 0.5 * ctx.dt;
    let (mut f, mut t) = gather(adj, loads, e);
    if let Some((fc, tc)) = extra {
        f += fc;
        t += tc;
    }
    if let Some((g, mass)) = ctx.gravity {
        f += mass[e] * g;
    }
    let fixture = ctx.fixtures.and_then(|fx| fx.held(e));
    if let Some(x) = fixture {
        f += x.force;
        t += x.torque;
    }
    let f_old = *s.f;
    *s.f = f;
    *s.t = t;

    let held = ctx.platens_held && role & role::PLATEN != 0;
    let rotation_free = !held || ctx.platens == Platens::Sliding;
    let rotation_free = rotation_free && fixture.is_none_or(|x| x.free_r != DVec3::ZERO);
    if held {
        // External work over the last drift: the platen holds the element
        // against the bonds' force (trapezoid in time).
        st.w_ext -= 0.5 * (f_old.y + f.y) * s.v.y * ctx.dt;
        if role & role::TOP != 0 {
            st.reaction_top += f.y;
        } else {
            st.reaction_bottom += f.y;
        }
    }
    add_gauges(st, role, *s.x);

    // Translation: the free components get the two half kicks.
    let free = if let Some(x) = fixture {
        x.free_t
    } else if !held {
        DVec3::ONE
    } else if ctx.platens == Platens::Sliding {
        DVec3::new(1.0, 0.0, 1.0)
    } else {
        DVec3::ZERO
    };
    let mut v = *s.v;
    if ctx.drive.complete_kick {
        let (v1, w) = kick(ctx, v, f, (m, inv_m), h, free);
        v = v1;
        st.w_damping_complete += w;
    }
    st.kinetic += 0.5 * m * (v * free).length_squared();
    let (v1, w) = kick(ctx, v, f, (m, inv_m), h, free);
    v = v1;
    st.w_damping_start += w;
    if held {
        let vy = if role & role::TOP != 0 {
            ctx.drive.top_velocity
        } else {
            0.0
        };
        v = v * free + DVec3::new(0.0, vy, 0.0);
    } else if let Some(x) = fixture {
        v = v * free + x.velocity;
    }
    *s.v = v;
    *s.x += v * ctx.dt;

    // Rotation: world angular momentum L, dL/dt = torque (equivalent to
    // Euler's equations with the gyroscopic term in the principal frame).
    if rotation_free {
        let mut l = *s.l;
        let mut omega = world_omega(*s.r, inv_inertia, l);
        if ctx.drive.complete_kick {
            let (l1, w) = kick_rot(ctx, l, t, omega, h);
            l = l1;
            st.w_damping_complete += w;
            omega = world_omega(*s.r, inv_inertia, l);
        }
        st.kinetic += 0.5 * omega.dot(l);
        let (l1, w) = kick_rot(ctx, l, t, omega, h);
        l = l1;
        st.w_damping_start += w;
        if let Some(x) = fixture.filter(|x| x.free_r != DVec3::ONE) {
            // Some rotations held: their components of the angular
            // velocity are taken out, L rebuilt from what is left.
            let omega = world_omega(*s.r, inv_inertia, l) * x.free_r;
            l = *s.r * ((s.r.transpose() * omega) / inv_inertia);
        }
        *s.l = l;
        // Implicit-midpoint orientation update (one predictor), body frame:
        // q_mid = q exp(w_body h), and the body view of l at q_mid is
        // q_mid^-1 l = exp(w_body h)^-1 (R^T l), without forming q_mid.
        let q = *s.q;
        let l_body = s.r.transpose() * l;
        let half_turn = quat_exp((l_body * inv_inertia) * h);
        let w_mid = (half_turn.inverse() * l_body) * inv_inertia;
        let q_new = renormalized(q * quat_exp(w_mid * ctx.dt));
        *s.q = q_new;
        *s.r = DMat3::from_quat(q_new);
    } else {
        *s.l = DVec3::ZERO;
    }
    check_finite(st, e, *s.x, f, t, *s.l);
}

/// Adds the element at `x` (before its drift) to the gauge sums of its
/// `role`. Every element adds to every sum, `+0.0` where it is not in the
/// set (which leaves the sum's bits as they are): the side layers are
/// scattered along the element order, and a branch on them mispredicted for
/// about one element in four.
#[inline(always)]
pub(super) fn add_gauges(st: &mut ElementStats, role: u8, x: DVec3) {
    for (k, (flag, axis)) in role::GAUGES.iter().enumerate() {
        let member = 0u64.wrapping_sub(u64::from(role & flag != 0));
        st.gauge[k] += f64::from_bits(x[*axis].to_bits() & member);
    }
}

/// Records element `e` as non-finite when its new position or angular
/// momentum, or its loads, are.
#[inline(always)]
pub(super) fn check_finite(
    st: &mut ElementStats,
    e: usize,
    x: DVec3,
    f: DVec3,
    t: DVec3,
    l: DVec3,
) {
    if !(x.is_finite() && f.is_finite() && t.is_finite() && l.is_finite()) {
        st.first_non_finite = st.first_non_finite.min(e as u32);
    }
}

/// Where the gather finds the loads of an adjacency entry.
pub(super) trait LoadSource: Sync {
    /// Force and torque of `entry` (`(bond << 1) | side`) on its element.
    fn side(&self, entry: u32) -> (DVec3, DVec3);
}

/// `Bonds::loads`, as the bond pass wrote it.
impl LoadSource for [BondLoads] {
    #[inline(always)]
    fn side(&self, entry: u32) -> (DVec3, DVec3) {
        self[(entry >> 1) as usize].on_side((entry & 1) as usize)
    }
}

/// The loads a fused chunk's elements see: the cross bonds' in
/// `Bonds::loads`, those of the chunk's own bonds (`start..end`) in
/// `intra`, whose record `end - start` is zero (the padding entries, bond
/// `bonds`, land there).
pub(super) struct SplitLoads<'a> {
    pub(super) cross: &'a [BondLoads],
    pub(super) intra: &'a [BondLoads],
    pub(super) start: usize,
    pub(super) end: usize,
}

impl LoadSource for SplitLoads<'_> {
    #[inline(always)]
    fn side(&self, entry: u32) -> (DVec3, DVec3) {
        let b = (entry >> 1) as usize;
        let record = if b < self.cross.len() {
            &self.cross[b]
        } else {
            &self.intra[b.min(self.end) - self.start]
        };
        record.on_side((entry & 1) as usize)
    }
}

/// Force and torque of element `e`'s bonds, summed in the adjacency's fixed
/// order. Branch free: which end an entry is follows no pattern the
/// predictor learns, and neither does the number of bonds of the next
/// element: the padded row is summed in whole groups of four, most rows
/// two (adding the zero record's `+0.0` leaves the sum's bits as they are).
#[inline(always)]
pub(super) fn gather(
    adj: &Adjacency,
    loads: &(impl LoadSource + ?Sized),
    e: usize,
) -> (DVec3, DVec3) {
    let mut f = DVec3::ZERO;
    let mut t = DVec3::ZERO;
    for group in adj.padded(e).chunks_exact(Adjacency::GROUP) {
        for &entry in group {
            let (force, torque) = loads.side(entry);
            f += force;
            t += torque;
        }
    }
    (f, t)
}

/// Unit quaternion of the rotation vector `phi` (the exponential map). Per
/// step `|phi|` is tiny: below 1e-3 the series `cos(t/2) = 1 - t^2/8 + t^4/384`,
/// `sin(t/2)/t = 1/2 - t^2/48 + t^4/3840` is exact to round-off (next terms
/// ~ t^6/46080) without the libm sin/cos.
#[inline(always)]
pub(super) fn quat_exp(phi: DVec3) -> DQuat {
    let t2 = phi.length_squared();
    if t2 < 1e-6 {
        let w = 1.0 - t2 * (1.0 / 8.0 - t2 * (1.0 / 384.0));
        let s = 0.5 - t2 * (1.0 / 48.0 - t2 * (1.0 / 3840.0));
        DQuat::from_xyzw(phi.x * s, phi.y * s, phi.z * s, w)
    } else {
        DQuat::from_scaled_axis(phi)
    }
}

/// `q / |q|` for a `q` within round-off of unit length (a product of unit
/// quaternions): one Newton step on `1 / |q|`, `q (3 - |q|^2) / 2`, whose
/// error is the square of `|q|^2 - 1`, without the square root and the
/// division.
#[inline(always)]
pub(super) fn renormalized(q: DQuat) -> DQuat {
    q * (0.5 * (3.0 - q.length_squared()))
}

#[inline(always)]
pub(super) fn world_omega(r: DMat3, inv_inertia: DVec3, l: DVec3) -> DVec3 {
    r * ((r.transpose() * l) * inv_inertia)
}

/// Half kick of the free translational components with damping; returns the
/// new velocity and the damping work.
#[inline(always)]
pub(super) fn kick(
    ctx: &Ctx,
    v: DVec3,
    f: DVec3,
    (m, inv_m): (f64, f64),
    h: f64,
    free: DVec3,
) -> (DVec3, f64) {
    let fd = match ctx.damping {
        Damping::None => DVec3::ZERO,
        Damping::Local { coefficient } => -coefficient * f.abs() * signum0(v),
        Damping::Viscous { c } => -c * m * v,
    };
    let fd = fd * free;
    (v + (f * free + fd) * (h * inv_m), -fd.dot(v) * h)
}

/// Half kick of the angular momentum with damping (`omega` the world angular
/// velocity of `l`); returns the new angular momentum and the damping work.
#[inline(always)]
pub(super) fn kick_rot(ctx: &Ctx, l: DVec3, t: DVec3, omega: DVec3, h: f64) -> (DVec3, f64) {
    let td = match ctx.damping {
        Damping::None => DVec3::ZERO,
        Damping::Local { coefficient } => -coefficient * t.abs() * signum0(omega),
        // c I omega = c L.
        Damping::Viscous { c } => -c * l,
    };
    (l + (t + td) * h, -td.dot(omega) * h)
}

/// Component-wise sign with sign(0) = 0 (no damping force on a resting
/// component), without branches: the hot loop evaluates it four times per
/// element.
#[inline(always)]
pub(super) fn signum0(v: DVec3) -> DVec3 {
    DVec3::new(sgn(v.x), sgn(v.y), sgn(v.z))
}

#[inline(always)]
pub(super) fn sgn(a: f64) -> f64 {
    f64::from(u8::from(a > 0.0)) - f64::from(u8::from(a < 0.0))
}
