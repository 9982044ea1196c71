//! Closure loads of a damaged bond in compression (paper eq. 9-10,
//! docs/model.md section 4).
//!
//! While `L < L0` the crack lips of a damaged bond are closed and transmit,
//! besides what the damaged beam `(1 - D)` still carries:
//!
//! * an axial force of stiffness `K_closure = D E0 A_vorono / L0` (eq. 10):
//!   the force goes through the Voronoi facet, not the beam section;
//! * bending, torsion and shear equal to `D` times the intact beam's response,
//!   so that beam + closure behaves as the intact beam (eq. 9).
//!
//! ## Why the closure locks a reference when the lips close
//!
//! Read literally (docs/model.md section 4), the bending closure is `D` times the
//! intact bending loads measured from the undeformed beam, switched on at
//! `L = L0`. Such a switched force field is not conservative: bend a damaged
//! beam by `theta` in tension (work `(1 - D) k theta^2 / 2`), cross into
//! compression at constant `theta` (the stored energy jumps to `k theta^2 / 2`
//! at no cost), unbend in compression (recover `k theta^2 / 2`) and reopen:
//! the cycle creates `D k theta^2 / 2`. The default,
//! [`ClosureMoments::LockedAtClosure`], avoids this: when the lips close, the
//! damage `D_c` and the end rotations `theta_c` of that moment are recorded;
//! while closed the closure acts as an elastic contact measured from that
//! state (`D_c` times the intact response to `theta - theta_c`, and the axial
//! closure with `D_c`); when the lips reopen the energy still stored in the
//! closure's bending/torsion springs is released (booked as dissipation, it
//! never reappears). Its energy is never negative and it never creates energy
//! over a closed cycle. The literal reading stays available as
//! [`ClosureMoments::Intact`] for comparison.

use dem_beam::{BeamEnergy, BeamKinematics, BeamLoads, BeamSection};

/// How the closure bending, torsion and shear are measured (module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ClosureMoments {
    /// Measured from the state the lips closed in, with the damage of that
    /// moment (energy-safe default).
    #[default]
    LockedAtClosure,
    /// `D` (current) times the intact beam's loads from the undeformed state,
    /// The first reading, literal (docs/model.md section 4); not conservative across `L = L0`.
    Intact,
}

/// Closure parameters of one bond.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosureModel {
    /// Area of the Voronoi facet shared by the two elements (m^2), eq. 10.
    pub a_vorono: f64,
    /// How bending/torsion/shear closure is measured.
    pub moments: ClosureMoments,
    /// Coulomb friction coefficient of the closed crack lips (the paper's
    /// proposed extension), or `None`: the closure shear is then elastic.
    /// Only with [`ClosureMoments::LockedAtClosure`] (slip moves the locked
    /// reference). See [`ClosureModel::loads`].
    pub friction: Option<f64>,
}

/// Closure history of one bond.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ClosureState {
    /// The crack lips are closed (the bond was in compression at the last evaluation).
    pub closed: bool,
    /// Damage when the lips closed (`D_c`).
    pub d_closure: f64,
    /// End rotations when the lips closed: `[theta_1y, theta_1z, theta_2y, theta_2z, theta_t]`.
    pub theta_closure: [f64; 5],
}

/// What one closure evaluation gives.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ClosureOutput {
    /// Closure loads, to add to the damaged beam's loads (eq. 9).
    pub loads: BeamLoads,
    /// Elastic energy stored in the closure now (J).
    pub energy: f64,
    /// Energy released because the lips reopened at this evaluation (J, >= 0).
    pub released: f64,
    /// Energy dissipated by friction of the closed lips at this evaluation (J, >= 0).
    pub friction_work: f64,
}

impl ClosureModel {
    /// Closure loads for the current kinematics and damage `d`, updating the
    /// bond's closure history (eq. 9-10).
    ///
    /// A bond in tension (`L >= L0`) gets no closure load. An undamaged bond
    /// (`d == 0`) gets none either, but its history is still tracked.
    #[inline]
    pub fn loads(
        &self,
        section: &BeamSection,
        kin: &BeamKinematics,
        d: f64,
        state: &mut ClosureState,
    ) -> ClosureOutput {
        let compressed = kin.length < section.l0;
        if !compressed {
            let released = if state.closed {
                self.stored_energy(section, kin, state).1
            } else {
                0.0
            };
            state.closed = false;
            return ClosureOutput {
                released,
                ..ClosureOutput::default()
            };
        }
        match self.moments {
            ClosureMoments::LockedAtClosure => {
                if !state.closed {
                    state.closed = true;
                    state.d_closure = d;
                    state.theta_closure = thetas(kin);
                }
            }
            ClosureMoments::Intact => {
                state.closed = true;
                state.d_closure = d;
                state.theta_closure = [0.0; 5];
            }
        }
        let d_c = state.d_closure;
        if d_c == 0.0 {
            return ClosureOutput::default();
        }
        let friction_work = match (self.moments, self.friction) {
            (ClosureMoments::LockedAtClosure, Some(mu)) => {
                self.slip(section, kin, d_c, mu, &mut state.theta_closure)
            }
            _ => 0.0,
        };
        let shifted = shifted_kinematics(kin, &state.theta_closure);
        let mut loads = BeamLoads::elastic(section, &shifted).scaled(d_c);
        // eq. 10: the axial closure goes through the Voronoi facet.
        loads.n = d_c * section.e * self.a_vorono * (kin.length - section.l0) / section.l0;
        let (axial, bending) = self.stored_energy(section, kin, state);
        ClosureOutput {
            loads,
            energy: axial + bending,
            released: 0.0,
            friction_work,
        }
    }

    /// Coulomb friction of the closed lips: the closure's shear force
    /// `|V| = D_c (6 E I / (L0 L)) |s|`, with `s` the shear (symmetric) mode
    /// of the end rotations measured from the locked state
    /// (`s = (theta_1 - theta_1c) + (theta_2 - theta_2c)` per plane), may not
    /// exceed `mu N`, `N` the compressive closure force through the facet.
    /// Beyond it the lips slip: the locked reference moves so that `|V| = mu N`
    /// (the bending, antisymmetric mode is untouched). The friction work of
    /// the step is the limit force times the slip, `K_s f (1 - f) |s|^2` with
    /// `K_s = 3 D_c E I / L0` the stiffness of that mode and `f` the
    /// scale-down of `s`: exact for steady sliding (the return mapping's
    /// dissipation), within `K_s ((1 - f) |s|)^2 / 2` when slip starts.
    fn slip(
        &self,
        section: &BeamSection,
        kin: &BeamKinematics,
        d_c: f64,
        mu: f64,
        theta_c: &mut [f64; 5],
    ) -> f64 {
        let (e, i, l0) = (section.e, section.i, section.l0);
        let n = d_c * e * self.a_vorono * (l0 - kin.length) / l0;
        let s_y = (kin.theta_1y - theta_c[0]) + (kin.theta_2y - theta_c[2]);
        let s_z = (kin.theta_1z - theta_c[1]) + (kin.theta_2z - theta_c[3]);
        let s2 = s_y * s_y + s_z * s_z;
        let v = d_c * 6.0 * e * i / (l0 * kin.length) * s2.sqrt();
        let limit = mu * n.max(0.0);
        if v <= limit || v == 0.0 {
            return 0.0;
        }
        let f = limit / v;
        let (dy, dz) = (0.5 * (1.0 - f) * s_y, 0.5 * (1.0 - f) * s_z);
        theta_c[0] += dy;
        theta_c[2] += dy;
        theta_c[1] += dz;
        theta_c[3] += dz;
        3.0 * d_c * e * i / l0 * s2 * f * (1.0 - f)
    }

    /// Elastic energy stored in the closure of a bond with history `state`
    /// at `kin` (J); 0 when the lips are open. Does not change the history.
    pub fn energy(&self, section: &BeamSection, kin: &BeamKinematics, state: &ClosureState) -> f64 {
        if state.closed && kin.length < section.l0 {
            let (axial, bending) = self.stored_energy(section, kin, state);
            axial + bending
        } else {
            0.0
        }
    }

    /// Closure energy split as (axial, bending + torsion) for a closed state.
    fn stored_energy(
        &self,
        section: &BeamSection,
        kin: &BeamKinematics,
        state: &ClosureState,
    ) -> (f64, f64) {
        let d_c = state.d_closure;
        let stretch = kin.length - section.l0;
        let axial = 0.5 * d_c * section.e * self.a_vorono * stretch * stretch / section.l0;
        let e = BeamEnergy::elastic(section, &shifted_kinematics(kin, &state.theta_closure));
        (axial, d_c * (e.bending + e.torsion))
    }

    /// Axial stiffness (N/m) of a compressed bond at damage `d` with the lips
    /// closed at that damage: damaged beam plus closure,
    /// `(1 - D) E0 A_beam / L0 + D E0 A_vorono / L0` (eq. 10).
    pub fn compressive_axial_stiffness(&self, section: &BeamSection, d: f64) -> f64 {
        ((1.0 - d) * section.area + d * self.a_vorono) * section.e / section.l0
    }
}

fn thetas(kin: &BeamKinematics) -> [f64; 5] {
    [
        kin.theta_1y,
        kin.theta_1z,
        kin.theta_2y,
        kin.theta_2z,
        kin.theta_t,
    ]
}

/// The kinematics with the end rotations measured from `theta_c`.
fn shifted_kinematics(kin: &BeamKinematics, theta_c: &[f64; 5]) -> BeamKinematics {
    BeamKinematics {
        theta_1y: kin.theta_1y - theta_c[0],
        theta_1z: kin.theta_1z - theta_c[1],
        theta_2y: kin.theta_2y - theta_c[2],
        theta_2z: kin.theta_2z - theta_c[3],
        theta_t: kin.theta_t - theta_c[4],
        ..*kin
    }
}
