//! The element pass's velocity Verlet update of a few free elements at
//! once, in SIMD lanes ([`Lane`]: two with SSE2, four with AVX).
//!
//! Most of an element's arithmetic is its rotation (two world angular
//! velocities, two exponential maps, a quaternion product, the rotation
//! matrix), the same for every element not held by a platen. Each lane
//! performs exactly the IEEE operations of the scalar
//! [`update_element`](super::update_element), in the same order (no fused
//! multiply-add, no reassociation), so every element ends bit-identical to
//! the scalar result; the statistics are summed element by element, in
//! element order, as the scalar pass sums them. The rare branch of the
//! scalar code (a rotation per half step past the series range of
//! `quat_exp`) is left to it: [`update_free`] then writes nothing and
//! the caller updates these elements one by one.
//!
//! The width follows the registers: with SSE2 only (the default x86-64
//! target) `f64x4` is two registers, and the rotation's live values (the
//! matrix alone is nine) spill; two lanes measured faster (element pass at
//! 5k elements, 1 thread: 91 ns per element, against 100 with four lanes
//! and 128 one by one, `step_bench`, interleaved runs).

use std::ops::{Add, Mul};

use dem_beam::simd::{Lanes, V3, mat_vec, transpose_mat_vec};
use glam::{DMat3, DQuat, DVec3};

use super::{Ctx, ElementStats, LoadSource, add_gauges, check_finite, gather};
use crate::scene::Adjacency;
use crate::scene::Damping;

/// The lanes of the element pass: `f64x4` where AVX holds four `f64` in one
/// register, else `f64x2`.
#[cfg(target_feature = "avx")]
pub(super) type Lane = wide::f64x4;
/// The lanes of the element pass: `f64x4` where AVX holds four `f64` in one
/// register, else `f64x2`.
#[cfg(not(target_feature = "avx"))]
pub(super) type Lane = wide::f64x2;

type T = Lane;
type V = V3<Lane>;

/// Quaternions in lanes.
#[derive(Clone, Copy)]
struct Q {
    x: T,
    y: T,
    z: T,
    w: T,
}

impl Q {
    #[inline(always)]
    fn from_slice(q: &[DQuat]) -> Q {
        let q = &q[..T::N];
        Q {
            x: T::from_fn(|l| q[l].x),
            y: T::from_fn(|l| q[l].y),
            z: T::from_fn(|l| q[l].z),
            w: T::from_fn(|l| q[l].w),
        }
    }

    #[inline(always)]
    fn lane(&self, l: usize) -> DQuat {
        DQuat::from_xyzw(
            self.x.lane(l),
            self.y.lane(l),
            self.z.lane(l),
            self.w.lane(l),
        )
    }

    /// `DQuat::mul_quat`.
    #[inline(always)]
    fn mul(self, r: Q) -> Q {
        let (x0, y0, z0, w0) = (self.x, self.y, self.z, self.w);
        let (x1, y1, z1, w1) = (r.x, r.y, r.z, r.w);
        Q {
            x: w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1,
            y: w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1,
            z: w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1,
            w: w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1,
        }
    }

    /// `self.inverse() * v` (`DQuat::inverse`, the conjugate, then
    /// `DQuat::mul_vec3`).
    #[inline(always)]
    fn inverse_mul_vec(self, v: V) -> V {
        let b = V {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        };
        let w = self.w;
        let two = T::splat(2.0);
        let b2 = b.dot(b);
        v.scale(w * w - b2)
            .add(b.scale(v.dot(b) * two))
            .add(b.cross(v).scale(w * two))
    }

    /// `super::renormalized`: `q (3 - |q|^2) / 2` (`DVec4::length_squared`,
    /// summed left to right).
    #[inline(always)]
    fn renormalized(self) -> Q {
        let n2 = self.x * self.x + self.y * self.y + self.z * self.z + self.w * self.w;
        let s = T::splat(0.5) * (T::splat(3.0) - n2);
        Q {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
            w: self.w * s,
        }
    }

    /// `DMat3::from_quat`: the columns.
    #[inline(always)]
    fn rotation(self) -> [V; 3] {
        let one = T::splat(1.0);
        let (x2, y2, z2) = (self.x + self.x, self.y + self.y, self.z + self.z);
        let (xx, xy, xz) = (self.x * x2, self.x * y2, self.x * z2);
        let (yy, yz, zz) = (self.y * y2, self.y * z2, self.z * z2);
        let (wx, wy, wz) = (self.w * x2, self.w * y2, self.w * z2);
        [
            V {
                x: one - (yy + zz),
                y: xy + wz,
                z: xz - wy,
            },
            V {
                x: xy - wz,
                y: one - (xx + zz),
                z: yz + wx,
            },
            V {
                x: xz + wy,
                y: yz - wx,
                z: one - (xx + yy),
            },
        ]
    }
}

/// `super::quat_exp` on its series branch, and the lanes where that branch
/// is the scalar code's (`|phi|^2 < 1e-6`) as a bit mask.
#[inline(always)]
fn quat_exp_series(phi: V) -> (Q, u32) {
    let t2 = phi.dot(phi);
    let series = t2.lt(T::splat(1e-6)).bitmask();
    let w = T::splat(1.0) - t2 * (T::splat(1.0 / 8.0) - t2 * T::splat(1.0 / 384.0));
    let s = T::splat(0.5) - t2 * (T::splat(1.0 / 48.0) - t2 * T::splat(1.0 / 3840.0));
    let v = phi.scale(s);
    (
        Q {
            x: v.x,
            y: v.y,
            z: v.z,
            w,
        },
        series,
    )
}

/// `super::world_omega`.
#[inline(always)]
fn world_omega(r: &[V; 3], inv_inertia: V, l: V) -> V {
    mat_vec(r, transpose_mat_vec(r, l).mul(inv_inertia))
}

/// `super::signum0`: `1`, `-1`, or `+0` (zero and NaN).
#[inline(always)]
fn signum0(v: V) -> V {
    let (zero, one) = (T::default(), T::splat(1.0));
    let s = |a: T| (a.gt(zero) & one) - (a.lt(zero) & one);
    V {
        x: s(v.x),
        y: s(v.y),
        z: s(v.z),
    }
}

/// `super::kick` of free elements (`free = 1`, whose products the scalar
/// code's leave unchanged).
#[inline(always)]
fn kick(ctx: &Ctx, v: V, f: V, m: T, h_inv_m: T, h: T) -> (V, T) {
    let fd = match ctx.damping {
        Damping::None => V::default(),
        Damping::Local { coefficient } => f.abs().scale(T::splat(-coefficient)).mul(signum0(v)),
        Damping::Viscous { c } => v.scale(T::splat(-c) * m),
    };
    (v.add(f.add(fd).scale(h_inv_m)), -fd.dot(v) * h)
}

/// `super::kick_rot`.
#[inline(always)]
fn kick_rot(ctx: &Ctx, l: V, t: V, omega: V, h: T) -> (V, T) {
    let td = match ctx.damping {
        Damping::None => V::default(),
        Damping::Local { coefficient } => t.abs().scale(T::splat(-coefficient)).mul(signum0(omega)),
        Damping::Viscous { c } => l.scale(T::splat(-c)),
    };
    (l.add(t.add(td).scale(h)), -td.dot(omega) * h)
}

/// The chunk's state arrays, from the first of the lanes' elements on.
pub(super) struct FreeSlots<'a> {
    pub x: &'a mut [DVec3],
    pub v: &'a mut [DVec3],
    pub q: &'a mut [DQuat],
    pub r: &'a mut [DMat3],
    pub l: &'a mut [DVec3],
    pub f: &'a mut [DVec3],
    pub t: &'a mut [DVec3],
}

/// The elements' constants, whole arrays (indexed by element).
pub(super) struct ElementConsts<'a> {
    pub mass: &'a [f64],
    pub inv_mass: &'a [f64],
    pub inv_inertia: &'a [DVec3],
    pub role: &'a [u8],
}

/// `update_element` of elements `e..e + Lane::N`, none held by a platen
/// (the caller checks), lane for lane bit-identical to it. Returns `false`,
/// having written nothing, when a lane's rotation leaves the series range of
/// `quat_exp`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn update_free(
    ctx: &Ctx,
    e: usize,
    c: &ElementConsts,
    adj: &Adjacency,
    loads: &(impl LoadSource + ?Sized),
    extra: Option<(&[DVec3], &[DVec3])>,
    s: FreeSlots,
    st: &mut ElementStats,
) -> bool {
    let mut fs = [DVec3::ZERO; T::N];
    let mut ts = [DVec3::ZERO; T::N];
    for i in 0..T::N {
        let (mut f, mut t) = gather(adj, loads, e + i);
        if let Some((fc, tc)) = extra {
            f += fc[e + i];
            t += tc[e + i];
        }
        if let Some((g, mass)) = ctx.gravity {
            f += mass[e + i] * g;
        }
        (fs[i], ts[i]) = (f, t);
    }
    let (m, inv_m) = (
        T::from_fn(|l| c.mass[e + l]),
        T::from_fn(|l| c.inv_mass[e + l]),
    );
    let inv_inertia = V::from_slice(&c.inv_inertia[e..]);
    let h = 0.5 * ctx.dt;
    let (h4, dt4) = (T::splat(h), T::splat(ctx.dt));
    let half = T::splat(0.5);
    let (f, t) = (V::from_slice(&fs), V::from_slice(&ts));

    // Translation.
    let h_inv_m = h4 * inv_m;
    let mut v = V::from_slice(s.v);
    let mut w_complete_t = T::default();
    if ctx.drive.complete_kick {
        (v, w_complete_t) = kick(ctx, v, f, m, h_inv_m, h4);
    }
    let kinetic_t = half * m * v.dot(v);
    let (v, w_start_t) = kick(ctx, v, f, m, h_inv_m, h4);
    let x_old = V::from_slice(s.x);
    let x = x_old.add(v.scale(dt4));

    // Rotation.
    let r = [
        V::from_fn(|l| s.r[l].x_axis),
        V::from_fn(|l| s.r[l].y_axis),
        V::from_fn(|l| s.r[l].z_axis),
    ];
    let mut l = V::from_slice(s.l);
    let mut omega = world_omega(&r, inv_inertia, l);
    let mut w_complete_r = T::default();
    if ctx.drive.complete_kick {
        (l, w_complete_r) = kick_rot(ctx, l, t, omega, h4);
        omega = world_omega(&r, inv_inertia, l);
    }
    let kinetic_r = half * omega.dot(l);
    let (l, w_start_r) = kick_rot(ctx, l, t, omega, h4);
    let l_body = transpose_mat_vec(&r, l);
    let (half_turn, series_1) = quat_exp_series(l_body.mul(inv_inertia).scale(h4));
    let w_mid = half_turn.inverse_mul_vec(l_body).mul(inv_inertia);
    let (turn, series_2) = quat_exp_series(w_mid.scale(dt4));
    if series_1 & series_2 != T::ALL {
        return false;
    }
    let q = Q::from_slice(s.q).mul(turn).renormalized();
    let r_new = q.rotation();

    // Write out, then the statistics element by element, as the scalar
    // pass adds them.
    for i in 0..T::N {
        let (x_i, l_i) = (x.lane(i), l.lane(i));
        add_gauges(st, c.role[e + i], x_old.lane(i));
        s.f[i] = fs[i];
        s.t[i] = ts[i];
        s.v[i] = v.lane(i);
        s.x[i] = x_i;
        s.l[i] = l_i;
        s.q[i] = q.lane(i);
        s.r[i] = DMat3::from_cols(r_new[0].lane(i), r_new[1].lane(i), r_new[2].lane(i));
        if ctx.drive.complete_kick {
            st.w_damping_complete += w_complete_t.lane(i);
        }
        st.kinetic += kinetic_t.lane(i);
        st.w_damping_start += w_start_t.lane(i);
        if ctx.drive.complete_kick {
            st.w_damping_complete += w_complete_r.lane(i);
        }
        st.kinetic += kinetic_r.lane(i);
        st.w_damping_start += w_start_r.lane(i);
        check_finite(st, e + i, x_i, fs[i], ts[i], l_i);
    }
    true
}

#[cfg(test)]
mod tests {
    use glam::{DMat3, DQuat, DVec3};

    use super::super::{Ctx, Drive, ElementSlot, ElementStats, update_element};
    use super::*;
    use crate::scene::{BondConst, BondLoads};
    use crate::scene::{Damping, Platens};

    /// xorshift64*, in [-1, 1).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            let u = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
            2.0 * (u as f64 / (1u64 << 53) as f64) - 1.0
        }
        fn vec(&mut self, scale: f64) -> DVec3 {
            DVec3::new(self.next(), self.next(), self.next()) * scale
        }
    }

    #[derive(Clone)]
    struct State {
        x: Vec<DVec3>,
        v: Vec<DVec3>,
        q: Vec<DQuat>,
        r: Vec<DMat3>,
        l: Vec<DVec3>,
        f: Vec<DVec3>,
        t: Vec<DVec3>,
    }

    fn bits(v: &[DVec3]) -> Vec<[u64; 3]> {
        v.iter().map(|a| a.to_array().map(f64::to_bits)).collect()
    }

    fn stat_bits(s: &ElementStats) -> Vec<u64> {
        let mut b = vec![
            s.kinetic.to_bits(),
            s.w_damping_complete.to_bits(),
            s.w_damping_start.to_bits(),
            s.w_ext.to_bits(),
            s.reaction_top.to_bits(),
            s.reaction_bottom.to_bits(),
            u64::from(s.first_non_finite),
        ];
        b.extend(s.gauge.map(f64::to_bits));
        b
    }

    const N_EL: usize = 16;

    /// A ring of elements with two bonds each, random loads, masses,
    /// inertias, gauge roles and contact loads.
    struct Fixture {
        adj: Adjacency,
        loads: Vec<BondLoads>,
        mass: Vec<f64>,
        inv_mass: Vec<f64>,
        inv_inertia: Vec<DVec3>,
        role: Vec<u8>,
        contact_f: Vec<DVec3>,
        contact_t: Vec<DVec3>,
    }

    impl Fixture {
        fn new(rng: &mut Rng) -> Self {
            let q0 = DQuat::IDENTITY;
            let section = dem_beam::BeamSection::circular(30e9, 0.2, 1e-3, 1e-2);
            let bonds: Vec<BondConst> = (0..N_EL as u32)
                .flat_map(|i| [(i, (i + 1) % N_EL as u32), (i, (i + 5) % N_EL as u32)])
                .map(|(i, j)| {
                    let anchors = dem_beam::BondAnchors::new(DVec3::ZERO, q0, DVec3::X, q0);
                    BondConst::new(i, j, anchors, &section, 1e-3, section.area)
                })
                .collect();
            let adj = Adjacency::build(N_EL, &bonds);
            let mut loads: Vec<_> = bonds
                .iter()
                .map(|_| BondLoads::new(rng.vec(3.0), rng.vec(1e-3), rng.vec(1e-3)))
                .collect();
            loads.push(BondLoads::default());
            let mass: Vec<f64> = (0..N_EL).map(|_| 1e-3 * (1.5 + rng.next())).collect();
            let inv_mass: Vec<f64> = mass.iter().map(|m| 1.0 / m).collect();
            let inv_inertia: Vec<DVec3> = (0..N_EL)
                .map(|_| DVec3::splat(1e8) + rng.vec(5e7))
                .collect();
            // Every gauge flag somewhere, no platen.
            let role: Vec<u8> = (0..N_EL).map(|e| (4u8 << (e % 6)) & !0b11).collect();
            let contact_f: Vec<DVec3> = (0..N_EL).map(|_| rng.vec(0.5)).collect();
            let contact_t: Vec<DVec3> = (0..N_EL).map(|_| rng.vec(1e-4)).collect();
            Fixture {
                adj,
                loads,
                mass,
                inv_mass,
                inv_inertia,
                role,
                contact_f,
                contact_t,
            }
        }

        fn consts(&self) -> ElementConsts<'_> {
            ElementConsts {
                mass: &self.mass,
                inv_mass: &self.inv_mass,
                inv_inertia: &self.inv_inertia,
                role: &self.role,
            }
        }

        /// The scalar update of element `e` of `s`.
        fn scalar_update(
            &self,
            ctx: &Ctx,
            contact: bool,
            s: &mut State,
            e: usize,
            st: &mut ElementStats,
        ) {
            let mut slot = ElementSlot {
                x: &mut s.x[e],
                v: &mut s.v[e],
                q: &mut s.q[e],
                r: &mut s.r[e],
                l: &mut s.l[e],
                f: &mut s.f[e],
                t: &mut s.t[e],
            };
            update_element(
                ctx,
                e,
                (self.mass[e], self.inv_mass[e]),
                self.inv_inertia[e],
                self.role[e],
                &self.adj,
                &self.loads[..],
                contact.then(|| (self.contact_f[e], self.contact_t[e])),
                &mut slot,
                st,
            );
        }

        /// The lanes' update of every group of `s` (the scalar code for a
        /// group the lanes leave, which only the spun group 2 may).
        fn lane_update(&self, ctx: &Ctx, contact: bool, spin: bool, s: &mut State) -> ElementStats {
            let init = s.clone();
            let extra = contact.then_some((&self.contact_f[..], &self.contact_t[..]));
            let mut st = ElementStats::empty();
            for g in 0..N_EL / T::N {
                let e = g * T::N;
                let n = e..e + T::N;
                let done = update_free(
                    ctx,
                    e,
                    &self.consts(),
                    &self.adj,
                    &self.loads[..],
                    extra,
                    FreeSlots {
                        x: &mut s.x[n.clone()],
                        v: &mut s.v[n.clone()],
                        q: &mut s.q[n.clone()],
                        r: &mut s.r[n.clone()],
                        l: &mut s.l[n.clone()],
                        f: &mut s.f[n.clone()],
                        t: &mut s.t[n.clone()],
                    },
                    &mut st,
                );
                let spun = spin && g == 2;
                assert_eq!(done, !spun, "group {g}: lanes unless spun");
                if spun {
                    // Nothing written: the scalar code's turn.
                    assert_eq!(bits(&s.x[n.clone()]), bits(&init.x[n.clone()]));
                    assert_eq!(bits(&s.f[n.clone()]), bits(&init.f[n.clone()]));
                    for k in n {
                        self.scalar_update(ctx, contact, s, k, &mut st);
                    }
                }
            }
            st
        }
    }

    /// A random state of the ring, some velocity components exactly zero
    /// (the damping's sign).
    fn random_state(rng: &mut Rng) -> State {
        let q: Vec<DQuat> = (0..N_EL)
            .map(|_| DQuat::from_scaled_axis(rng.vec(2.0)))
            .collect();
        State {
            x: (0..N_EL).map(|_| rng.vec(0.05)).collect(),
            v: (0..N_EL)
                .map(|e| rng.vec(1e-3) * DVec3::new(1.0, (e % 3) as f64, 1.0))
                .collect(),
            r: q.iter().map(|q| DMat3::from_quat(*q)).collect(),
            q,
            l: (0..N_EL).map(|_| rng.vec(3e-5)).collect(),
            f: (0..N_EL).map(|_| rng.vec(1.0)).collect(),
            t: (0..N_EL).map(|_| rng.vec(1e-3)).collect(),
        }
    }

    fn quat_bits(s: &State) -> Vec<[u64; 4]> {
        s.q.iter().map(|q| q.to_array().map(f64::to_bits)).collect()
    }

    /// The same state bit for bit, moved from `init` (the comparison is
    /// not of two untouched copies).
    fn assert_same_moved_state(lanes: &State, scalar: &State, init: &State, case: &str) {
        assert_eq!(bits(&lanes.x), bits(&scalar.x), "x, {case}");
        assert_eq!(bits(&lanes.v), bits(&scalar.v), "v, {case}");
        assert_eq!(bits(&lanes.l), bits(&scalar.l), "l, {case}");
        assert_eq!(bits(&lanes.f), bits(&scalar.f), "f, {case}");
        assert_eq!(bits(&lanes.t), bits(&scalar.t), "t, {case}");
        assert_eq!(quat_bits(lanes), quat_bits(scalar), "q, {case}");
        let rb = |s: &State| {
            s.r.iter()
                .map(|r| r.to_cols_array().map(f64::to_bits))
                .collect::<Vec<_>>()
        };
        assert_eq!(rb(lanes), rb(scalar), "r, {case}");
        assert_ne!(bits(&lanes.x), bits(&init.x), "{case}");
        assert_ne!(quat_bits(lanes), quat_bits(init), "{case}");
    }

    /// Every lane of [`update_free`] against the scalar `update_element`,
    /// bit for bit (state and statistics), for each damping, with and
    /// without the completing half kick and contact loads; and a lane
    /// spun past the series range of `quat_exp` leaves all to the scalar
    /// code.
    #[test]
    fn lanes_are_the_scalar_update_bit_for_bit() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let fx = Fixture::new(&mut rng);
        let dampings = [
            Damping::None,
            Damping::Local { coefficient: 0.7 },
            Damping::Viscous { c: 3e4 },
        ];
        let mut checked = 0;
        for damping in dampings {
            for complete_kick in [true, false] {
                for contact in [false, true] {
                    for spin in [false, true] {
                        let ctx = Ctx {
                            dt: 1e-7,
                            damping,
                            platens: Platens::Glued,
                            drive: Drive {
                                platens_active: true,
                                top_velocity: 0.1,
                                complete_kick,
                            },
                            platens_held: true,
                            fixtures: None,
                            gravity: None,
                        };
                        let mut init = random_state(&mut rng);
                        if spin {
                            // |l / I dt / 2| ~ 1e-2 * 1e8 * 5e-8: past the series (1e-3).
                            init.l[2 * T::N + 1] = DVec3::new(0.0, 1e-2, 0.0);
                        }
                        let mut scalar = init.clone();
                        let mut st_scalar = ElementStats::empty();
                        for e in 0..N_EL {
                            fx.scalar_update(&ctx, contact, &mut scalar, e, &mut st_scalar);
                        }
                        let mut lanes = init.clone();
                        let st_lanes = fx.lane_update(&ctx, contact, spin, &mut lanes);
                        let case =
                            format!("{damping:?} complete {complete_kick} contact {contact}");
                        assert_same_moved_state(&lanes, &scalar, &init, &case);
                        assert_eq!(stat_bits(&st_lanes), stat_bits(&st_scalar), "stats, {case}");
                        checked += 1;
                    }
                }
            }
        }
        assert_eq!(checked, 24);
    }
}
