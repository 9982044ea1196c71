//! Shapes and random numbers shared by the tests.
#![allow(dead_code)]

use glam::{DQuat, DVec3};

/// Vertices of a box with the given half extents, centred.
pub fn cuboid(half: DVec3) -> Vec<DVec3> {
    (0..8)
        .map(|k| {
            DVec3::new(
                if k & 1 == 0 { -half.x } else { half.x },
                if k & 2 == 0 { -half.y } else { half.y },
                if k & 4 == 0 { -half.z } else { half.z },
            )
        })
        .collect()
}

/// Vertices of the truncated octahedron: all permutations of `(0, +-1, +-2)`
/// times `scale`, centred. It is the Voronoi cell of the body-centred cubic
/// lattice `4 scale (a, b, c)` and `4 scale (a, b, c) + 2 scale (1, 1, 1)`:
/// hexagonal faces towards the 8 neighbours at `2 scale (+-1, +-1, +-1)`,
/// square faces towards the 6 at `4 scale e_k`.
pub fn truncated_octahedron(scale: f64) -> Vec<DVec3> {
    let mut v = Vec::new();
    let perms = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    for p in perms {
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

/// SplitMix64: a small deterministic generator for the tests.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [a, b).
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }

    /// Uniform in the unit ball's bounding cube, then normalised: a direction.
    pub fn direction(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            let l = v.length();
            if l > 0.1 && l <= 1.0 {
                return v / l;
            }
        }
    }

    /// A random rotation.
    pub fn rotation(&mut self) -> DQuat {
        let axis = self.direction();
        DQuat::from_axis_angle(axis, self.range(0.0, std::f64::consts::TAU))
    }

    /// A random convex cell: `n` points on an ellipsoid with semi-axes in
    /// `[0.6, 1] radius`, recentred on their mean.
    pub fn cell(&mut self, radius: f64, n: usize) -> Vec<DVec3> {
        let axes = DVec3::new(
            self.range(0.6, 1.0),
            self.range(0.6, 1.0),
            self.range(0.6, 1.0),
        ) * radius;
        let pts: Vec<DVec3> = (0..n).map(|_| self.direction() * axes).collect();
        let mean = pts.iter().copied().sum::<DVec3>() / n as f64;
        pts.into_iter().map(|p| p - mean).collect()
    }
}
