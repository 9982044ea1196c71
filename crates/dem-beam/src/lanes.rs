//! [`BeamKinematics`] of four bonds at once, in SIMD lanes (`wide::f64x4`).
//!
//! The kinematics are most of a bond's arithmetic and the same for every
//! bond: evaluated four at a time they take about half the instructions
//! (no register shuffles of the scalar `DVec3` code). Each lane performs
//! exactly the IEEE operations of [`BeamKinematics::new`], in the same order
//! (no fused multiply-add, no reassociation), so every lane is bit-identical
//! to the scalar result; the two rare branches of the scalar code (a twist
//! near 180 deg, where the mean transverse axis vanishes; a twist past the
//! series range of `atan`) are taken by recomputing that lane with the
//! scalar code.

use glam::{DMat3, DVec3};
use wide::f64x4;

use crate::{BeamKinematics, BondAnchors};

/// One bond's inputs to [`BeamKinematics::new`].
#[derive(Clone, Copy, Debug)]
pub struct KinematicsInput<'a> {
    /// The bond's anchors.
    pub anchors: &'a BondAnchors,
    /// Position of element 1.
    pub p1: DVec3,
    /// Rotation matrix of element 1 (body to world).
    pub r1: &'a DMat3,
    /// Position of element 2.
    pub p2: DVec3,
    /// Rotation matrix of element 2 (body to world).
    pub r2: &'a DMat3,
}

impl KinematicsInput<'_> {
    /// The scalar kinematics of this bond.
    #[inline(always)]
    pub fn kinematics(&self) -> BeamKinematics {
        BeamKinematics::new(self.anchors, self.p1, self.r1, self.p2, self.r2)
    }
}

/// The four lanes of one input component, e.g. `lanes!(b, |k| k.p1.x)`.
macro_rules! lanes {
    ($b:expr, |$k:ident| $e:expr) => {{
        let f = |$k: &KinematicsInput| $e;
        f64x4::from([f(&$b[0]), f(&$b[1]), f(&$b[2]), f(&$b[3])])
    }};
}

/// Three components, four lanes.
#[derive(Clone, Copy)]
struct V4 {
    x: f64x4,
    y: f64x4,
    z: f64x4,
}

impl V4 {
    /// `DVec3::dot`: `(x x' + y y') + z z'`.
    #[inline(always)]
    fn dot(self, o: V4) -> f64x4 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    /// `DVec3::cross`.
    #[inline(always)]
    fn cross(self, o: V4) -> V4 {
        V4 {
            x: self.y * o.z - o.y * self.z,
            y: self.z * o.x - o.z * self.x,
            z: self.x * o.y - o.x * self.y,
        }
    }

    #[inline(always)]
    fn scale(self, s: f64x4) -> V4 {
        V4 {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }

    #[inline(always)]
    fn sub(self, o: V4) -> V4 {
        V4 {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }

    #[inline(always)]
    fn add(self, o: V4) -> V4 {
        V4 {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
}

/// `DMat3 * DVec3` for four matrices (columns `c0, c1, c2`) and vectors:
/// `(c0 v.x + c1 v.y) + c2 v.z`, as glam evaluates it.
#[inline(always)]
fn mat_vec(c: [V4; 3], v: V4) -> V4 {
    c[0].scale(v.x).add(c[1].scale(v.y)).add(c[2].scale(v.z))
}

impl BeamKinematics {
    /// [`BeamKinematics::new`] of four bonds, written to `out[0..4]`, lane
    /// for lane bit-identical to it (see the module notes): the solver's bond
    /// pass evaluates the kinematics of its bonds four at a time.
    #[inline(always)]
    pub fn new_x4(b: &[KinematicsInput; 4], out: &mut [BeamKinematics]) {
        let v = |x: f64x4, y: f64x4, z: f64x4| V4 { x, y, z };
        let p1 = v(
            lanes!(b, |k| k.p1.x),
            lanes!(b, |k| k.p1.y),
            lanes!(b, |k| k.p1.z),
        );
        let p2 = v(
            lanes!(b, |k| k.p2.x),
            lanes!(b, |k| k.p2.y),
            lanes!(b, |k| k.p2.z),
        );
        let r1 = [
            v(
                lanes!(b, |k| k.r1.x_axis.x),
                lanes!(b, |k| k.r1.x_axis.y),
                lanes!(b, |k| k.r1.x_axis.z),
            ),
            v(
                lanes!(b, |k| k.r1.y_axis.x),
                lanes!(b, |k| k.r1.y_axis.y),
                lanes!(b, |k| k.r1.y_axis.z),
            ),
            v(
                lanes!(b, |k| k.r1.z_axis.x),
                lanes!(b, |k| k.r1.z_axis.y),
                lanes!(b, |k| k.r1.z_axis.z),
            ),
        ];
        let r2 = [
            v(
                lanes!(b, |k| k.r2.x_axis.x),
                lanes!(b, |k| k.r2.x_axis.y),
                lanes!(b, |k| k.r2.x_axis.z),
            ),
            v(
                lanes!(b, |k| k.r2.y_axis.x),
                lanes!(b, |k| k.r2.y_axis.y),
                lanes!(b, |k| k.r2.y_axis.z),
            ),
            v(
                lanes!(b, |k| k.r2.z_axis.x),
                lanes!(b, |k| k.r2.z_axis.y),
                lanes!(b, |k| k.r2.z_axis.z),
            ),
        ];
        let a1 = v(
            lanes!(b, |k| k.anchors.a1.x),
            lanes!(b, |k| k.anchors.a1.y),
            lanes!(b, |k| k.anchors.a1.z),
        );
        let b1 = v(
            lanes!(b, |k| k.anchors.b1.x),
            lanes!(b, |k| k.anchors.b1.y),
            lanes!(b, |k| k.anchors.b1.z),
        );
        let a2 = v(
            lanes!(b, |k| k.anchors.a2.x),
            lanes!(b, |k| k.anchors.a2.y),
            lanes!(b, |k| k.anchors.a2.z),
        );
        let b2 = v(
            lanes!(b, |k| k.anchors.b2.x),
            lanes!(b, |k| k.anchors.b2.y),
            lanes!(b, |k| k.anchors.b2.z),
        );
        let one = f64x4::splat(1.0);
        let d = p2.sub(p1);
        let length = d.dot(d).sqrt();
        let x = d.scale(one / length);
        let u1 = mat_vec(r1, a1);
        let w1 = mat_vec(r1, b1);
        let u2 = mat_vec(r2, a2);
        let w2 = mat_vec(r2, b2);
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
        let (theta_1y, theta_1z) = ((u1.dot(z) * neg).to_array(), u1.dot(y).to_array());
        let (theta_2y, theta_2z) = ((u2.dot(z) * neg).to_array(), u2.dot(y).to_array());
        let (length, theta_t) = (length.to_array(), theta_t.to_array());
        let (sin_t, cos_t) = (sin_t.to_array(), cos_t.to_array());
        let (xx, xy, xz) = (x.x.to_array(), x.y.to_array(), x.z.to_array());
        let (yx, yy, yz) = (y.x.to_array(), y.y.to_array(), y.z.to_array());
        let (zx, zy, zz) = (z.x.to_array(), z.y.to_array(), z.z.to_array());
        for l in 0..4 {
            out[l] = if y_ok & (1 << l) == 0 {
                b[l].kinematics()
            } else {
                BeamKinematics {
                    length: length[l],
                    x: DVec3::new(xx[l], xy[l], xz[l]),
                    y: DVec3::new(yx[l], yy[l], yz[l]),
                    z: DVec3::new(zx[l], zy[l], zz[l]),
                    theta_1y: theta_1y[l],
                    theta_1z: theta_1z[l],
                    theta_2y: theta_2y[l],
                    theta_2z: theta_2z[l],
                    theta_t: if series & (1 << l) != 0 {
                        theta_t[l]
                    } else {
                        sin_t[l].atan2(cos_t[l])
                    },
                }
            };
        }
    }
}
