//! [`BeamKinematics`] and [`BeamLoads`] of four bonds at once, in SIMD
//! lanes (`wide::f64x4`): [`KinematicsX4`], [`BeamLoadsX4`].
//!
//! The kinematics and intact loads are most of a bond's arithmetic and the
//! same for every bond: evaluated four at a time they take far fewer
//! instructions (no register shuffles of the scalar `DVec3` code). Each lane
//! performs exactly the IEEE operations of the scalar code, in the same order
//! (no fused multiply-add, no reassociation), so every lane is bit-identical
//! to the scalar result; the two rare branches of the scalar code (a twist
//! near 180 deg, where the mean transverse axis vanishes; a twist past the
//! series range of `atan`) are taken by recomputing that lane with the
//! scalar code.

use std::ops::{Add, Neg, Sub};

use glam::{DMat3, DVec3};
use wide::f64x4;

use crate::simd::{V4, mat_vec};
use crate::{BeamKinematics, BeamLoads, BeamSection, BondAnchors};

/// One bond's inputs to [`BeamKinematics::new`].
#[derive(Clone, Copy, Debug)]
pub struct KinematicsInput<'a> {
    /// The bond's anchors.
    pub anchors: &'a BondAnchors,
    /// Position of element 1.
    pub p1: &'a DVec3,
    /// Rotation matrix of element 1 (body to world).
    pub r1: &'a DMat3,
    /// Position of element 2.
    pub p2: &'a DVec3,
    /// Rotation matrix of element 2 (body to world).
    pub r2: &'a DMat3,
}

impl KinematicsInput<'_> {
    /// The scalar kinematics of this bond.
    #[inline(always)]
    pub fn kinematics(&self) -> BeamKinematics {
        BeamKinematics::new(self.anchors, *self.p1, self.r1, *self.p2, self.r2)
    }
}

/// [`BeamKinematics`] of four bonds, in lanes: built by
/// [`KinematicsX4::new`], read by [`BeamLoadsX4::elastic`] and the opening
/// measures without leaving the lanes, or written out per bond.
#[derive(Clone, Copy, Default)]
pub struct KinematicsX4 {
    length: f64x4,
    /// `1 / length`, once for the chord axis and the shear forces.
    inv_length: f64x4,
    x: V4,
    y: V4,
    z: V4,
    theta_1y: f64x4,
    theta_1z: f64x4,
    theta_2y: f64x4,
    theta_2z: f64x4,
    theta_t: f64x4,
}

impl KinematicsX4 {
    /// [`BeamKinematics::new`] of four bonds, lane for lane bit-identical
    /// to it (see the module notes).
    #[inline(always)]
    #[must_use]
    pub fn new(b: &[KinematicsInput; 4]) -> Self {
        let v = |f: fn(&KinematicsInput) -> DVec3| V4::from_fn(|l| f(&b[l]));
        let (p1, p2) = (v(|k| *k.p1), v(|k| *k.p2));
        let r1 = [v(|k| k.r1.x_axis), v(|k| k.r1.y_axis), v(|k| k.r1.z_axis)];
        let r2 = [v(|k| k.r2.x_axis), v(|k| k.r2.y_axis), v(|k| k.r2.z_axis)];
        let (a1, b1) = (v(|k| k.anchors.a1), v(|k| k.anchors.b1));
        let (a2, b2) = (v(|k| k.anchors.a2), v(|k| k.anchors.b2));
        let one = f64x4::splat(1.0);
        let d = p2.sub(p1);
        let length = d.dot(d).sqrt();
        let inv_length = one / length;
        let x = d.scale(inv_length);
        let u1 = mat_vec(&r1, a1);
        let w1 = mat_vec(&r1, b1);
        let u2 = mat_vec(&r2, a2);
        let w2 = mat_vec(&r2, b2);
        let m = w1.add(w2);
        // `try_normalize`: reciprocal length finite and positive, else the
        // scalar fallback (twist of 180 deg) for that lane.
        let mp = m.sub(x.scale(m.dot(x)));
        let rcp = one / mp.dot(mp).sqrt();
        let y_ok = (rcp.is_finite() & rcp.simd_gt(f64x4::ZERO)).to_bitmask();
        let y = mp.scale(rcp);
        let z = x.cross(y);
        let sin_t = w1.cross(w2).dot(x);
        let cos_t = w1.dot(w2) - w1.dot(x) * w2.dot(x);
        // twist_angle's series branch: c > 0 and |s| <= 1e-2 c.
        let series = (cos_t.simd_gt(f64x4::ZERO) & sin_t.abs().simd_le(f64x4::splat(1e-2) * cos_t))
            .to_bitmask();
        let r = sin_t / cos_t;
        let rr = r * r;
        let theta_t = r
            * (one
                - rr * (f64x4::splat(1.0 / 3.0)
                    - rr * (f64x4::splat(1.0 / 5.0) - rr * f64x4::splat(1.0 / 7.0))));
        // `-a` is a sign flip, as `a * -1` (also for zeros).
        let neg = f64x4::splat(-1.0);
        let mut k = KinematicsX4 {
            length,
            inv_length,
            x,
            y,
            z,
            theta_1y: u1.dot(z) * neg,
            theta_1z: u1.dot(y),
            theta_2y: u2.dot(z) * neg,
            theta_2z: u2.dot(y),
            theta_t,
        };
        if y_ok & series != 0b1111 {
            // The rare lanes: the scalar code's branches.
            let mut all = [0, 1, 2, 3].map(|l| k.lane(l));
            let (sin_t, cos_t) = (sin_t.to_array(), cos_t.to_array());
            for (l, kin) in all.iter_mut().enumerate() {
                if y_ok & (1 << l) == 0 {
                    *kin = b[l].kinematics();
                } else if series & (1 << l) == 0 {
                    kin.theta_t = sin_t[l].atan2(cos_t[l]);
                }
            }
            k = KinematicsX4::from_lanes(&all);
        }
        k
    }

    /// The lanes of four scalar kinematics.
    #[inline(always)]
    fn from_lanes(k: &[BeamKinematics; 4]) -> Self {
        let f =
            |g: fn(&BeamKinematics) -> f64| f64x4::from([g(&k[0]), g(&k[1]), g(&k[2]), g(&k[3])]);
        let v = |g: fn(&BeamKinematics) -> DVec3| V4::from_fn(|l| g(&k[l]));
        let length = f(|k| k.length);
        KinematicsX4 {
            length,
            inv_length: f64x4::splat(1.0) / length,
            x: v(|k| k.x),
            y: v(|k| k.y),
            z: v(|k| k.z),
            theta_1y: f(|k| k.theta_1y),
            theta_1z: f(|k| k.theta_1z),
            theta_2y: f(|k| k.theta_2y),
            theta_2z: f(|k| k.theta_2z),
            theta_t: f(|k| k.theta_t),
        }
    }

    /// Lane `l` (`0..4`): that bond's [`BeamKinematics`].
    #[inline(always)]
    #[must_use]
    pub fn lane(&self, l: usize) -> BeamKinematics {
        let f = |v: &f64x4| v.as_array()[l];
        let v = |v: &V4| DVec3::new(f(&v.x), f(&v.y), f(&v.z));
        BeamKinematics {
            length: f(&self.length),
            x: v(&self.x),
            y: v(&self.y),
            z: v(&self.z),
            theta_1y: f(&self.theta_1y),
            theta_1z: f(&self.theta_1z),
            theta_2y: f(&self.theta_2y),
            theta_2z: f(&self.theta_2z),
            theta_t: f(&self.theta_t),
        }
    }

    /// [`BeamKinematics::elongation`] of the four bonds (rest lengths those
    /// of `section`).
    #[inline(always)]
    #[must_use]
    pub fn elongation(&self, section: &SectionX4) -> [f64; 4] {
        (self.length - section.l0).to_array()
    }

    /// The four bonds' `L - l_ref`, an opening measured from other lengths
    /// than the sections' rest lengths.
    #[inline(always)]
    #[must_use]
    pub fn elongation_from(&self, l_ref: [f64; 4]) -> [f64; 4] {
        (self.length - f64x4::from(l_ref)).to_array()
    }

    /// [`BeamKinematics::curve_excess`] of the four bonds.
    #[inline(always)]
    #[must_use]
    pub fn curve_excess(&self) -> [f64; 4] {
        let (a, b) = (self.theta_1z, self.theta_2z);
        let (c, e) = (self.theta_1y, self.theta_2y);
        let two = f64x4::splat(2.0);
        (self.length / f64x4::splat(30.0)
            * (two * (a * a + b * b) - a * b + two * (c * c + e * e) - c * e))
            .to_array()
    }

    /// [`BeamKinematics::torsion_displacement`] of the four bonds.
    #[inline(always)]
    #[must_use]
    pub fn torsion_displacement(&self, r_beam: [f64; 4]) -> [f64; 4] {
        (f64x4::from(r_beam) * self.theta_t.abs()).to_array()
    }
}

impl V4 {
    /// The four lanes as vectors.
    #[inline(always)]
    #[must_use]
    fn lanes(&self) -> [DVec3; 4] {
        let (x, y, z) = (self.x.to_array(), self.y.to_array(), self.z.to_array());
        [0, 1, 2, 3].map(|l| DVec3::new(x[l], y[l], z[l]))
    }
}

/// [`BeamLoads`] of four bonds, in lanes.
#[derive(Clone, Copy)]
pub struct BeamLoadsX4 {
    n: f64x4,
    mt: f64x4,
    m1y: f64x4,
    m1z: f64x4,
    m2y: f64x4,
    m2z: f64x4,
    vy: f64x4,
    vz: f64x4,
}

impl BeamLoadsX4 {
    /// [`BeamLoads::elastic`] of four bonds, lane for lane bit-identical to it.
    #[inline(always)]
    #[must_use]
    pub fn elastic(section: &SectionX4, kin: &KinematicsX4) -> Self {
        let (l0, e) = (section.l0, section.e);
        let two = f64x4::splat(2.0);
        let inv_l0 = section.inv_l0;
        let kb = two * e * section.i * inv_l0;
        let m1z = kb * (two * kin.theta_1z + kin.theta_2z);
        let m2z = kb * (kin.theta_1z + two * kin.theta_2z);
        let m1y = kb * (two * kin.theta_1y + kin.theta_2y);
        let m2y = kb * (kin.theta_1y + two * kin.theta_2y);
        let inv_l = kin.inv_length;
        BeamLoadsX4 {
            n: e * section.area * (kin.length - l0) * inv_l0,
            mt: section.g * section.j * kin.theta_t * inv_l0,
            m1y,
            m1z,
            m2y,
            m2z,
            vy: (m1z + m2z) * inv_l,
            vz: (m1y + m2y) * inv_l,
        }
    }

    /// Lane `l` (`0..4`): that bond's [`BeamLoads`].
    #[inline(always)]
    #[must_use]
    pub fn lane(&self, l: usize) -> BeamLoads {
        let f = |v: &f64x4| v.as_array()[l];
        BeamLoads {
            n: f(&self.n),
            mt: f(&self.mt),
            m1y: f(&self.m1y),
            m1z: f(&self.m1z),
            m2y: f(&self.m2y),
            m2z: f(&self.m2z),
            vy: f(&self.vy),
            vz: f(&self.vz),
        }
    }

    /// [`BeamLoads::shear_force`] of the four bonds (eq. 6).
    #[inline(always)]
    #[must_use]
    pub fn shear_force(&self) -> [f64; 4] {
        (self.vy.abs() + self.vz.abs()).to_array()
    }

    /// [`BeamLoads::bending_force`] of the four bonds over their current
    /// lengths (eq. 6).
    #[inline(always)]
    #[must_use]
    pub fn bending_force(&self, kin: &KinematicsX4) -> [f64; 4] {
        let half = f64x4::splat(0.5);
        let t_y = half * (self.m1y.abs() + self.m2y.abs());
        let t_z = half * (self.m1z.abs() + self.m2z.abs());
        ((t_y + t_z) / kin.length).to_array()
    }

    /// [`BeamLoads::shear_force_norm`] of the four bonds.
    #[inline(always)]
    #[must_use]
    pub fn shear_force_norm(&self) -> [f64; 4] {
        (self.vy * self.vy + self.vz * self.vz).sqrt().to_array()
    }

    /// [`BeamLoads::bending_force_norm`] of the four bonds over their current
    /// lengths.
    #[inline(always)]
    #[must_use]
    pub fn bending_force_norm(&self, kin: &KinematicsX4) -> [f64; 4] {
        let m1 = (self.m1y * self.m1y + self.m1z * self.m1z).sqrt();
        let m2 = (self.m2y * self.m2y + self.m2z * self.m2z).sqrt();
        (f64x4::splat(0.5) * (m1 + m2) / kin.length).to_array()
    }

    /// [`BeamLoads::element_loads`] of the four bonds, lane for lane
    /// bit-identical to it.
    #[inline(always)]
    #[must_use]
    pub fn element_loads(&self, kin: &KinematicsX4) -> ElementLoadsX4 {
        let f1 = kin
            .x
            .scale(self.n)
            .sub(kin.y.scale(self.vy))
            .add(kin.z.scale(self.vz));
        let twist = kin.x.scale(self.mt);
        let t1 = twist.sub(kin.z.scale(self.m1z)).sub(kin.y.scale(self.m1y));
        let t2 = twist
            .neg()
            .sub(kin.z.scale(self.m2z))
            .sub(kin.y.scale(self.m2y));
        ElementLoadsX4 { f1, t1, t2 }
    }
}

/// The [`BeamSection`]s of four bonds, in lanes.
#[derive(Clone, Copy)]
pub struct SectionX4 {
    e: f64x4,
    g: f64x4,
    area: f64x4,
    i: f64x4,
    j: f64x4,
    l0: f64x4,
    /// `1 / l0`, once for the loads and the energy.
    inv_l0: f64x4,
}

impl SectionX4 {
    /// Gathers four sections into lanes.
    #[inline(always)]
    #[must_use]
    pub fn new(sections: [&BeamSection; 4]) -> Self {
        let s = |g: fn(&BeamSection) -> f64| {
            f64x4::from([
                g(sections[0]),
                g(sections[1]),
                g(sections[2]),
                g(sections[3]),
            ])
        };
        let l0 = s(|s| s.l0);
        SectionX4 {
            e: s(|s| s.e),
            g: s(|s| s.g),
            area: s(|s| s.area),
            i: s(|s| s.i),
            j: s(|s| s.j),
            l0,
            inv_l0: f64x4::splat(1.0) / l0,
        }
    }
}

/// [`crate::ElementLoads`] of four bonds in lanes: `(f1, t1, t2)` per bond,
/// `f2 = -f1`.
#[derive(Clone, Copy, Default)]
pub struct ElementLoadsX4 {
    f1: V4,
    t1: V4,
    t2: V4,
}

impl ElementLoadsX4 {
    /// Every component of lane `l` times `factor[l]` (the solver passes
    /// `1 - D`, paper eq. 1).
    #[inline(always)]
    #[must_use]
    pub fn scaled(&self, factor: [f64; 4]) -> Self {
        let s = f64x4::from(factor);
        ElementLoadsX4 {
            f1: self.f1.scale(s),
            t1: self.t1.scale(s),
            t2: self.t2.scale(s),
        }
    }

    /// `(f1, t1, t2)` of each lane.
    #[inline(always)]
    #[must_use]
    pub fn lanes(&self) -> [(DVec3, DVec3, DVec3); 4] {
        let (f1, t1, t2) = (self.f1.lanes(), self.t1.lanes(), self.t2.lanes());
        [0, 1, 2, 3].map(|l| (f1[l], t1[l], t2[l]))
    }
}

/// [`crate::BeamEnergy::elastic`]`(..).total()` of four bonds, lane for lane
/// bit-identical to it: the `psi0` of the dissipation (docs/model.md section 3).
#[inline(always)]
#[must_use]
pub fn elastic_energy_x4(section: &SectionX4, kin: &KinematicsX4) -> [f64; 4] {
    let (half, two) = (f64x4::splat(0.5), f64x4::splat(2.0));
    let inv_l0 = section.inv_l0;
    let dl = kin.length - section.l0;
    let plane = |a: f64x4, b: f64x4| a * a + a * b + b * b;
    let axial = half * section.e * section.area * dl * dl * inv_l0;
    let torsion = half * section.g * section.j * kin.theta_t * kin.theta_t * inv_l0;
    let bending = two
        * section.e
        * section.i
        * inv_l0
        * (plane(kin.theta_1z, kin.theta_2z) + plane(kin.theta_1y, kin.theta_2y));
    // As BeamEnergy::total: (axial + torsion) + bending.
    (axial + torsion + bending).to_array()
}
