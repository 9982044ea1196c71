//! Rigid body shapes: the signed distance of a point to the surface and the
//! outward normal there, for the penalty contact of a body with the
//! specimen's elements.

use glam::DVec3;

use crate::spec::RigidShapeSpec;

/// A rigid body's shape at its start position (plain).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BodyShape {
    /// The half space behind a plane through `point`, `normal` (unit)
    /// pointing out of the body.
    Plane {
        /// A point of the plane.
        point: DVec3,
        /// Unit outward normal.
        normal: DVec3,
    },
    /// An axis-aligned box.
    Box {
        /// Lower corner.
        min: DVec3,
        /// Upper corner.
        max: DVec3,
    },
    /// A finite cylinder.
    Cylinder {
        /// Centre of one end face.
        base: DVec3,
        /// Unit axis from `base` to the other end.
        axis: DVec3,
        /// Length along the axis.
        length: f64,
        /// Radius.
        radius: f64,
    },
}

impl BodyShape {
    /// The shape of a case's `shape`.
    pub fn of(spec: &RigidShapeSpec) -> Self {
        let v = |a: &[f64; 3]| DVec3::from_array(*a);
        match spec {
            RigidShapeSpec::Plane { point, normal } => BodyShape::Plane {
                point: v(point),
                normal: v(normal).normalize(),
            },
            RigidShapeSpec::Box { min, max } => BodyShape::Box {
                min: v(min),
                max: v(max),
            },
            RigidShapeSpec::Cylinder { base, top, radius } => {
                let d = v(top) - v(base);
                BodyShape::Cylinder {
                    base: v(base),
                    axis: d.normalize(),
                    length: d.length(),
                    radius: *radius,
                }
            }
        }
    }

    /// The shape moved by `by`.
    pub fn moved(&self, by: DVec3) -> Self {
        match *self {
            BodyShape::Plane { point, normal } => BodyShape::Plane {
                point: point + by,
                normal,
            },
            BodyShape::Box { min, max } => BodyShape::Box {
                min: min + by,
                max: max + by,
            },
            BodyShape::Cylinder {
                base,
                axis,
                length,
                radius,
            } => BodyShape::Cylinder {
                base: base + by,
                axis,
                length,
                radius,
            },
        }
    }

    /// Signed distance of `x` to the surface of the shape moved by
    /// `offset` (m; < 0 inside) and the unit outward normal of the nearest
    /// surface point (from the body towards `x`).
    pub fn distance(&self, x: DVec3, offset: DVec3) -> (f64, DVec3) {
        match *self {
            BodyShape::Plane { point, normal } => ((x - point - offset).dot(normal), normal),
            BodyShape::Box { min, max } => box_distance(x - offset, min, max),
            BodyShape::Cylinder {
                base,
                axis,
                length,
                radius,
            } => cylinder_distance(x - offset - base, axis, length, radius),
        }
    }
}

fn box_distance(x: DVec3, min: DVec3, max: DVec3) -> (f64, DVec3) {
    let q = x.clamp(min, max);
    let out = x - q;
    let d = out.length();
    if d > 0.0 {
        return (d, out / d);
    }
    // Inside: the nearest face.
    let mut best = (f64::INFINITY, DVec3::ZERO);
    for k in 0..3 {
        let mut n = DVec3::ZERO;
        for (gap, sign) in [(x[k] - min[k], -1.0), (max[k] - x[k], 1.0)] {
            if gap < best.0 {
                n[k] = sign;
                best = (gap, n);
                n = DVec3::ZERO;
            }
        }
    }
    (-best.0, best.1)
}

fn cylinder_distance(x: DVec3, axis: DVec3, length: f64, radius: f64) -> (f64, DVec3) {
    let t = x.dot(axis);
    let radial = x - t * axis;
    let rho = radial.length();
    let r_hat = if rho > 0.0 {
        radial / rho
    } else {
        axis.any_orthonormal_vector()
    };
    let dr = rho - radius;
    let (dt, a_hat) = if t < 0.5 * length {
        (-t, -axis)
    } else {
        (t - length, axis)
    };
    if dr > 0.0 && dt > 0.0 {
        let d = (dr * dr + dt * dt).sqrt();
        return (d, (dr * r_hat + dt * a_hat) / d);
    }
    if dr >= dt { (dr, r_hat) } else { (dt, a_hat) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_box_and_cylinder_distances() {
        let plane = BodyShape::Plane {
            point: DVec3::ZERO,
            normal: DVec3::Y,
        };
        assert_eq!(
            plane.distance(DVec3::new(3.0, 2.0, 1.0), DVec3::ZERO),
            (2.0, DVec3::Y)
        );
        assert_eq!(plane.distance(DVec3::new(3.0, 2.0, 1.0), DVec3::Y).0, 1.0);
        let b = BodyShape::Box {
            min: DVec3::ZERO,
            max: DVec3::ONE,
        };
        assert_eq!(
            b.distance(DVec3::new(0.5, 3.0, 0.5), DVec3::ZERO),
            (2.0, DVec3::Y)
        );
        let (d, n) = b.distance(DVec3::new(0.5, 0.9, 0.5), DVec3::ZERO);
        assert!((d + 0.1).abs() < 1e-12 && n == DVec3::Y, "{d} {n}");
        let c = BodyShape::of(&RigidShapeSpec::Cylinder {
            base: [0.0, 0.0, 0.0],
            top: [0.0, 0.0, 2.0],
            radius: 0.5,
        });
        let (d, n) = c.distance(DVec3::new(0.0, 1.5, 1.0), DVec3::ZERO);
        assert!((d - 1.0).abs() < 1e-12 && (n - DVec3::Y).length() < 1e-12);
        let (d, n) = c.distance(DVec3::new(0.0, 0.0, 3.0), DVec3::ZERO);
        assert!((d - 1.0).abs() < 1e-12 && (n - DVec3::Z).length() < 1e-12);
        let (d, _) = c.distance(DVec3::new(0.0, 0.25, 1.0), DVec3::ZERO);
        assert!((d + 0.25).abs() < 1e-12);
        let (d, _) = c.distance(DVec3::new(0.0, 3.5, 5.0), DVec3::ZERO);
        assert!((d - (9.0f64 + 9.0).sqrt()).abs() < 1e-12);
    }
}
