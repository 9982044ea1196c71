//! Vectors in SIMD lanes: [`V3`], `N` glam `DVec3` side by side (one
//! `wide` register per component), whose operations are glam's, lane for
//! lane bit-identical (the same IEEE operations in the same order: no fused
//! multiply-add, no reassociation). The bond kinematics use four lanes
//! ([`V4`]); the element pass of `dem-solver` picks its width with
//! [`Lanes`].

use std::ops::{Add, BitAnd, Mul, Neg, Sub};

use glam::DVec3;
use wide::{f64x2, f64x4};

/// What [`V3`] needs of a `wide` register of `f64` lanes (`f64x2`, `f64x4`).
pub trait Lanes:
    Copy
    + Default
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Neg<Output = Self>
    + BitAnd<Output = Self>
{
    /// Number of lanes.
    const N: usize;
    /// Bit mask with a bit set for every lane (`2^N - 1`).
    const ALL: u32;
    /// `v` in every lane.
    fn splat(v: f64) -> Self;
    /// Lane `l` is `f(l)`.
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
    /// Lane `l` (`0..N`).
    fn lane(&self, l: usize) -> f64;
    /// `f64::abs` per lane.
    fn abs(self) -> Self;
    /// All bits set in the lanes where `self < o`, else clear.
    fn lt(self, o: Self) -> Self;
    /// All bits set in the lanes where `self > o`, else clear.
    fn gt(self, o: Self) -> Self;
    /// Bit `l` set where lane `l` of a mask ([`Lanes::lt`], [`Lanes::gt`]) is.
    fn bitmask(self) -> u32;
}

macro_rules! impl_lanes {
    ($t:ident, $n:literal) => {
        impl Lanes for $t {
            const N: usize = $n;
            const ALL: u32 = (1 << $n) - 1;
            #[inline(always)]
            fn splat(v: f64) -> Self {
                $t::splat(v)
            }
            #[inline(always)]
            fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
                $t::from(std::array::from_fn::<f64, $n, _>(f))
            }
            #[inline(always)]
            fn lane(&self, l: usize) -> f64 {
                self.as_array()[l]
            }
            #[inline(always)]
            fn abs(self) -> Self {
                $t::abs(self)
            }
            #[inline(always)]
            fn lt(self, o: Self) -> Self {
                self.simd_lt(o)
            }
            #[inline(always)]
            fn gt(self, o: Self) -> Self {
                self.simd_gt(o)
            }
            #[inline(always)]
            fn bitmask(self) -> u32 {
                self.to_bitmask()
            }
        }
    };
}

impl_lanes!(f64x2, 2);
impl_lanes!(f64x4, 4);

/// Three components in `T`'s lanes: `T::N` vectors side by side.
#[derive(Clone, Copy, Debug, Default)]
pub struct V3<T> {
    /// The x components.
    pub x: T,
    /// The y components.
    pub y: T,
    /// The z components.
    pub z: T,
}

/// Four vectors in lanes (the bond kinematics' width).
pub type V4 = V3<f64x4>;

impl<T: Lanes> V3<T> {
    /// The first `T::N` vectors of `v` in lanes.
    #[inline(always)]
    #[must_use]
    pub fn from_slice(v: &[DVec3]) -> Self {
        let v = &v[..T::N];
        V3 {
            x: T::from_fn(|l| v[l].x),
            y: T::from_fn(|l| v[l].y),
            z: T::from_fn(|l| v[l].z),
        }
    }

    /// The vector `f(l)` in lane `l`.
    #[inline(always)]
    #[must_use]
    pub fn from_fn(f: impl Fn(usize) -> DVec3) -> Self {
        V3 {
            x: T::from_fn(|l| f(l).x),
            y: T::from_fn(|l| f(l).y),
            z: T::from_fn(|l| f(l).z),
        }
    }

    /// Lane `l` (`0..T::N`) as a vector.
    #[inline(always)]
    #[must_use]
    pub fn lane(&self, l: usize) -> DVec3 {
        DVec3::new(self.x.lane(l), self.y.lane(l), self.z.lane(l))
    }

    /// `DVec3::dot`: `(x x' + y y') + z z'`.
    #[inline(always)]
    #[must_use]
    pub fn dot(self, o: Self) -> T {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    /// `DVec3::cross`.
    #[inline(always)]
    #[must_use]
    pub fn cross(self, o: Self) -> Self {
        V3 {
            x: self.y * o.z - o.y * self.z,
            y: self.z * o.x - o.z * self.x,
            z: self.x * o.y - o.x * self.y,
        }
    }

    /// `DVec3 * f64`, a scalar per lane.
    #[inline(always)]
    #[must_use]
    pub fn scale(self, s: T) -> Self {
        V3 {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }

    /// `DVec3::abs`.
    #[inline(always)]
    #[must_use]
    pub fn abs(self) -> Self {
        V3 {
            x: self.x.abs(),
            y: self.y.abs(),
            z: self.z.abs(),
        }
    }
}

/// `DVec3 + DVec3`.
impl<T: Lanes> Add for V3<T> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        V3 {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
}

/// `DVec3 - DVec3`.
impl<T: Lanes> Sub for V3<T> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        V3 {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
}

/// `DVec3 * DVec3`, component-wise.
impl<T: Lanes> Mul for V3<T> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        V3 {
            x: self.x * o.x,
            y: self.y * o.y,
            z: self.z * o.z,
        }
    }
}

/// `-DVec3` (a sign flip of each component).
impl<T: Lanes> Neg for V3<T> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        V3 {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }
}

/// `DMat3 * DVec3` for `T::N` matrices (columns `c0, c1, c2`) and vectors:
/// `(c0 v.x + c1 v.y) + c2 v.z`, as glam evaluates it.
#[inline(always)]
#[must_use]
pub fn mat_vec<T: Lanes>(c: &[V3<T>; 3], v: V3<T>) -> V3<T> {
    c[0].scale(v.x).add(c[1].scale(v.y)).add(c[2].scale(v.z))
}

/// `DMat3::transpose() * DVec3` (each column dotted with `v`, as glam's
/// product of the transposed matrix evaluates it).
#[inline(always)]
#[must_use]
pub fn transpose_mat_vec<T: Lanes>(c: &[V3<T>; 3], v: V3<T>) -> V3<T> {
    V3 {
        x: c[0].dot(v),
        y: c[1].dot(v),
        z: c[2].dot(v),
    }
}

#[cfg(test)]
mod tests {
    use glam::{DMat3, DQuat};

    use super::*;

    fn same(a: DVec3, b: DVec3) -> bool {
        a.to_array().map(f64::to_bits) == b.to_array().map(f64::to_bits)
    }

    #[test]
    fn lanes_match_glam_bit_for_bit() {
        let vs: Vec<DVec3> = (0..4)
            .map(|i| {
                DVec3::new(
                    0.3 + i as f64,
                    -1.7e-3 * i as f64,
                    2.0f64.sqrt() / (i + 1) as f64,
                )
            })
            .collect();
        let ws: Vec<DVec3> = vs
            .iter()
            .map(|v| DVec3::new(v.z, 1.0 / 3.0, -v.x))
            .collect();
        let ms: Vec<DMat3> = (0..4)
            .map(|i| {
                DMat3::from_quat(DQuat::from_euler(
                    glam::EulerRot::XYZ,
                    0.1 * i as f64,
                    0.7,
                    -0.3,
                ))
            })
            .collect();
        fn check<T: Lanes>(vs: &[DVec3], ws: &[DVec3], ms: &[DMat3]) {
            let (v, w) = (V3::<T>::from_slice(vs), V3::<T>::from_slice(ws));
            let cols = [
                V3::<T>::from_fn(|l| ms[l].x_axis),
                V3::<T>::from_fn(|l| ms[l].y_axis),
                V3::<T>::from_fn(|l| ms[l].z_axis),
            ];
            for l in 0..T::N {
                assert!(same(v.cross(w).lane(l), vs[l].cross(ws[l])));
                assert_eq!(v.dot(w).lane(l).to_bits(), vs[l].dot(ws[l]).to_bits());
                assert!(same(mat_vec(&cols, v).lane(l), ms[l] * vs[l]));
                assert!(same(
                    transpose_mat_vec(&cols, v).lane(l),
                    ms[l].transpose() * vs[l]
                ));
                assert!(same((-v).abs().lane(l), (-vs[l]).abs()));
            }
        }
        check::<f64x2>(&vs, &ws, &ms);
        check::<f64x4>(&vs, &ws, &ms);
    }
}
