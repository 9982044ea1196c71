//! Shared helpers of the integration tests: a bonded pair, its 12 dofs, finite
//! differences of the loads and energy, a small dense solver.
#![allow(dead_code)] // each test binary uses a subset

use dem_beam::{BeamEnergy, BeamKinematics, BeamLoads, BeamSection, BondAnchors};
use glam::{DQuat, DVec3, DVec4};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Seeded generator (ChaCha8: stable across rand versions).
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// Uniformly random unit vector.
pub fn random_unit(rng: &mut ChaCha8Rng) -> DVec3 {
    loop {
        let v = DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let n2 = v.length_squared();
        if n2 > 1e-3 && n2 <= 1.0 {
            return v / n2.sqrt();
        }
    }
}

/// Uniformly random rotation.
pub fn random_quat(rng: &mut ChaCha8Rng) -> DQuat {
    loop {
        let v = DVec4::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let n2 = v.length_squared();
        if n2 > 1e-3 && n2 <= 1.0 {
            return DQuat::from_vec4(v / n2.sqrt());
        }
    }
}

/// Random vector with components uniform in `[-s, s]`.
pub fn random_small(rng: &mut ChaCha8Rng, s: f64) -> DVec3 {
    s * DVec3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    )
}

/// The 12 dofs of a pair, world frame: translation of 1, rotation vector of 1,
/// translation of 2, rotation vector of 2 (rotations applied on the left,
/// `q -> exp(w) q`, so the conjugate generalised forces are the torques).
pub type Dofs = [f64; 12];

/// Whether dof `k` of a [`Dofs`] is a translation (else a rotation).
pub fn is_translation(k: usize) -> bool {
    (k / 3).is_multiple_of(2)
}

/// One bond and the current state of its two elements.
#[derive(Clone, Copy, Debug)]
pub struct Pair {
    pub section: BeamSection,
    pub r_beam: f64,
    pub anchors: BondAnchors,
    pub p1: DVec3,
    pub q1: DQuat,
    pub p2: DVec3,
    pub q2: DQuat,
}

impl Pair {
    /// A pair bonded at rest: element 2 at `p1 + l0 x0`.
    pub fn at_rest(p1: DVec3, x0: DVec3, l0: f64, r_beam: f64, q1: DQuat, q2: DQuat) -> Self {
        let p2 = p1 + l0 * x0;
        Self {
            section: BeamSection::circular(30e9, 0.25, r_beam, l0),
            r_beam,
            anchors: BondAnchors::new(p1, q1, p2, q2),
            p1,
            q1,
            p2,
            q2,
        }
    }

    /// Random orientation, length, radius and element orientations, at rest.
    pub fn random(rng: &mut ChaCha8Rng) -> Self {
        let l0 = rng.random_range(0.5..2.0);
        let r_beam = l0 * rng.random_range(0.1..0.4);
        let p1 = random_small(rng, 3.0);
        let x0 = random_unit(rng);
        Self::at_rest(p1, x0, l0, r_beam, random_quat(rng), random_quat(rng))
    }

    /// Unit chord direction at creation.
    pub fn x0(&self) -> DVec3 {
        (self.p2 - self.p1).normalize()
    }

    /// The state moved by `dofs` (translations added, rotations `exp(w) q`).
    pub fn moved(&self, dofs: &Dofs) -> Self {
        let v = |k: usize| DVec3::new(dofs[k], dofs[k + 1], dofs[k + 2]);
        Self {
            p1: self.p1 + v(0),
            q1: (DQuat::from_scaled_axis(v(3)) * self.q1).normalize(),
            p2: self.p2 + v(6),
            q2: (DQuat::from_scaled_axis(v(9)) * self.q2).normalize(),
            ..*self
        }
    }

    /// A random small deformation of amplitude `amp` (strains and rotations ~ amp).
    pub fn deformed(&self, rng: &mut ChaCha8Rng, amp: f64) -> Self {
        let l0 = self.section.l0;
        let mut d = [0.0; 12];
        for (k, dk) in d.iter_mut().enumerate() {
            let scale = if is_translation(k) { amp * l0 } else { amp };
            *dk = rng.random_range(-scale..scale);
        }
        self.moved(&d)
    }

    pub fn kinematics(&self) -> BeamKinematics {
        BeamKinematics::from_quats(&self.anchors, self.p1, self.q1, self.p2, self.q2)
    }

    pub fn loads(&self) -> BeamLoads {
        BeamLoads::elastic(&self.section, &self.kinematics())
    }

    /// Forces and torques on the elements as a 12-vector `(f1, t1, f2, t2)`.
    pub fn load_vector(&self) -> Dofs {
        let kin = self.kinematics();
        let e = BeamLoads::elastic(&self.section, &kin).element_loads(&kin);
        let mut out = [0.0; 12];
        for (k, v) in [e.f1, e.t1, e.f2, e.t2].iter().enumerate() {
            out[3 * k..3 * k + 3].copy_from_slice(&v.to_array());
        }
        out
    }

    pub fn energy(&self) -> f64 {
        BeamEnergy::elastic(&self.section, &self.kinematics()).total()
    }

    /// Finite-difference step of dof `k`: `h` times `L0` for translations, `h` for rotations.
    pub fn step(&self, k: usize, h: f64) -> f64 {
        if is_translation(k) {
            h * self.section.l0
        } else {
            h
        }
    }

    /// Tangent stiffness `K[k][l] = -d load_k / d dof_l` by central differences.
    pub fn stiffness(&self, h: f64) -> [[f64; 12]; 12] {
        let mut k_mat = [[0.0; 12]; 12];
        for l in 0..12 {
            let s = self.step(l, h);
            let mut d = [0.0; 12];
            d[l] = s;
            let plus = self.moved(&d).load_vector();
            d[l] = -s;
            let minus = self.moved(&d).load_vector();
            for (k, row) in k_mat.iter_mut().enumerate() {
                row[l] = -(plus[k] - minus[k]) / (2.0 * s);
            }
        }
        k_mat
    }

    /// Gradient of the stored energy with respect to the 12 dofs, by central differences.
    pub fn energy_gradient(&self, h: f64) -> Dofs {
        let mut g = [0.0; 12];
        for (l, gl) in g.iter_mut().enumerate() {
            let s = self.step(l, h);
            let mut d = [0.0; 12];
            d[l] = s;
            let plus = self.moved(&d).energy();
            d[l] = -s;
            let minus = self.moved(&d).energy();
            *gl = (plus - minus) / (2.0 * s);
        }
        g
    }

    /// Loads of a unit deformation, per kind of component: axial force `E S`,
    /// shear `E I / L0^2`, torsion `G J / L0`, bending `E I / L0`.
    pub fn unit_scales(&self) -> (f64, f64, f64, f64) {
        let s = &self.section;
        (
            s.e * s.area,
            s.e * s.i / (s.l0 * s.l0),
            s.g * s.j / s.l0,
            s.e * s.i / s.l0,
        )
    }
}

/// Solves the dense system `a x = b` by Gaussian elimination with partial pivoting.
pub fn solve<const N: usize>(mut a: [[f64; N]; N], mut b: [f64; N]) -> [f64; N] {
    for col in 0..N {
        let piv = (col..N)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .unwrap();
        a.swap(col, piv);
        b.swap(col, piv);
        let (top, rest) = a.split_at_mut(col + 1);
        let pivot_row = &top[col];
        for (offset, row) in rest.iter_mut().enumerate() {
            let f = row[col] / pivot_row[col];
            for (x, p) in row[col..].iter_mut().zip(&pivot_row[col..]) {
                *x -= f * p;
            }
            b[col + 1 + offset] -= f * b[col];
        }
    }
    let mut x = [0.0; N];
    for row in (0..N).rev() {
        let s: f64 = (row + 1..N).map(|c| a[row][c] * x[c]).sum();
        x[row] = (b[row] - s) / a[row][row];
    }
    x
}

/// The 3-vector at `k..k+3` of a 12-vector.
pub fn block(v: &Dofs, k: usize) -> DVec3 {
    DVec3::new(v[k], v[k + 1], v[k + 2])
}
