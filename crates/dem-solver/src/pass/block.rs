//! A block of [`STAGE`] bonds of the bond pass, stage by stage, four bonds
//! at a time in SIMD lanes (each lane bit-identical to the scalar
//! functions): kinematics, intact loads, onset check, damage law, the
//! `(1 - D)` loads.

use super::*;

/// Quads of lanes in a block.
pub(super) const QUADS: usize = STAGE / 4;

/// The bonds of a chunk are evaluated in blocks of [`STAGE`], each stage
/// over the whole block before the next: the kinematics, intact loads,
/// openings and eq. 3 measure four at a time (SIMD lanes; the eq. 6 forces
/// and stored energy too where a bond of the four is past onset), the onset
/// check per bond, the damage law of the bonds past onset four at a time,
/// each bond's damage update and closure, then the loads, `(1 - D)` times
/// the intact ones four at a time (plus the closure loads of the bonds that
/// have them).
/// Each bond sees the same operations whatever the blocking and the thread
/// count (the statistics are summed in bond order per quantity).
pub(super) struct Block {
    /// The intact beams' element loads, four bonds per entry.
    pub(super) intact: [ElementLoadsX4; QUADS],
    /// Openings `delta_I*` (eq. 4), `L_curve - L` and `R_beam |theta_t|` (eq. 5).
    pub(super) delta_i: [f64; STAGE],
    pub(super) delta_sb: [f64; STAGE],
    pub(super) delta_t: [f64; STAGE],
    /// The eq. 3 measure and `kappa`, its square root.
    pub(super) measure: [f64; STAGE],
    pub(super) kappa: [f64; STAGE],
    /// The eq. 6 shear and bending forces of the intact beams (set for the
    /// quads with a bond past onset).
    pub(super) shear_force: [f64; STAGE],
    pub(super) bending_force: [f64; STAGE],
    /// Stored energy `psi0` of the intact beams (as the eq. 6 forces).
    pub(super) psi0: [f64; STAGE],
    /// `kappa_max` of each bond before this step (eq. 3 units).
    pub(super) kappa_before: [f64; STAGE],
    /// The bonds past onset, in block order (their index in the block),
    /// and their trial damage: the first `n_pending`. Appended without a
    /// branch: whether a bond is past onset is as good as random along the
    /// bonds, a branch on it a misprediction every few bonds.
    pub(super) pending: [usize; STAGE],
    pub(super) d_trial: [f64; STAGE],
    pub(super) n_pending: usize,
    /// The closure loads of the bonds whose closure acts: the first `n_closure`.
    pub(super) closure: [(usize, ElementLoads); STAGE],
    pub(super) n_closure: usize,
}

impl Default for Block {
    fn default() -> Self {
        Block {
            intact: [ElementLoadsX4::default(); QUADS],
            delta_i: [0.0; STAGE],
            delta_sb: [0.0; STAGE],
            delta_t: [0.0; STAGE],
            measure: [0.0; STAGE],
            kappa: [0.0; STAGE],
            shear_force: [0.0; STAGE],
            bending_force: [0.0; STAGE],
            psi0: [0.0; STAGE],
            kappa_before: [0.0; STAGE],
            pending: [0; STAGE],
            d_trial: [0.0; STAGE],
            n_pending: 0,
            closure: [(0, ElementLoads::default()); STAGE],
            n_closure: 0,
        }
    }
}

impl Block {
    /// The loads of an elastic scene's block: kinematics, intact loads and
    /// element loads four bonds at a time, in lanes throughout.
    #[inline(always)]
    pub(super) fn elastic_loads(constant: &[BondConst], poses: Poses, loads: &mut [BondLoads]) {
        for (q, loads) in loads.chunks_mut(4).enumerate() {
            let b = quad(constant, q);
            let kin = KinematicsX4::new(&quad_input(b, poses));
            let section = quad_section(b);
            let element = BeamLoadsX4::elastic(&section, &kin).element_loads(&kin);
            write_quad(&element, loads);
        }
    }

    /// The block's kinematics, intact element loads, openings (eq. 4-5) and
    /// eq. 3 measure, four bonds at a time; for the quads with a bond past
    /// onset also the eq. 6 forces (`norm`: the rotation-invariant reading)
    /// and stored energies, which only the law and the dissipation read.
    #[inline(always)]
    pub(super) fn kinematics(
        &mut self,
        constant: &[BondConst],
        (onsets, reference): (&[OnsetCriterion], &[f64]),
        poses: Poses,
        norm: bool,
    ) {
        for q in 0..constant.len().div_ceil(4) {
            let b = quad(constant, q);
            let kin = KinematicsX4::new(&quad_input(b, poses));
            let section = quad_section(b);
            let intact = BeamLoadsX4::elastic(&section, &kin);
            let r_beam = [b[0].r_beam, b[1].r_beam, b[2].r_beam, b[3].r_beam];
            let delta_i = if reference.is_empty() {
                kin.elongation(&section)
            } else {
                // The opening from the damage reference (prestress read
                // with `damage_from: packing`), the short last quad as
                // `quad` pads it.
                let last = reference.len() - 1;
                kin.elongation_from([0, 1, 2, 3].map(|l| reference[(4 * q + l).min(last)]))
            };
            let delta_sb = kin.curve_excess();
            let delta_t = kin.torsion_displacement(r_beam);
            // The eq. 3 measure and kappa = delta_m / delta_em, the
            // normalised opening.
            let o = quad(onsets, q);
            let delta_ii = [0, 1, 2, 3].map(|l| delta_sb[l] + delta_t[l]);
            let (measure, kappa) = onset_x4(o, delta_i, delta_ii);
            let lanes = 4 * q..4 * q + 4;
            if (0..4).any(|l| !o[l].before_onset(measure[l])) {
                let (shear, bending) = if norm {
                    (intact.shear_force_norm(), intact.bending_force_norm(&kin))
                } else {
                    (intact.shear_force(), intact.bending_force(&kin))
                };
                self.shear_force[lanes.clone()].copy_from_slice(&shear);
                self.bending_force[lanes.clone()].copy_from_slice(&bending);
                self.psi0[lanes.clone()].copy_from_slice(&elastic_energy_x4(&section, &kin));
            }
            self.delta_i[lanes.clone()].copy_from_slice(&delta_i);
            self.delta_sb[lanes.clone()].copy_from_slice(&delta_sb);
            self.delta_t[lanes.clone()].copy_from_slice(&delta_t);
            self.measure[lanes.clone()].copy_from_slice(&measure);
            self.kappa[lanes].copy_from_slice(&kappa);
            self.intact[q] = intact.element_loads(&kin);
        }
    }

    /// The eq. 3 onset check of each bond (and its criticality and
    /// `kappa_max`); the bonds past onset are queued for the law.
    #[inline(always)]
    pub(super) fn onsets(
        &mut self,
        onsets: &[OnsetCriterion],
        histories: &mut [BondHistory],
        opts: BondOptions,
        st: &mut BondStats,
    ) {
        self.n_pending = 0;
        for (k, state) in histories.iter_mut().enumerate() {
            if state.damage >= 1.0 {
                continue;
            }
            let (measure, kappa) = (self.measure[k], self.kappa[k]);
            st.law_evaluations += 1;
            let criticality = kappa / state.kappa_max.max(1.0);
            self.kappa_before[k] = state.kappa_max;
            state.kappa_max = state.kappa_max.max(kappa);
            st.criticality = st.criticality.max(criticality);
            st.critical_bonds += u64::from(criticality >= opts.critical);
            // Inside the eq. 3 ellipse D_trial is exactly 0: the mixed law
            // is skipped (the entry written here is overwritten by the next).
            self.pending[self.n_pending] = k;
            self.n_pending += usize::from(!onsets[k].before_onset(measure));
        }
        st.past_onset += self.n_pending as u64;
    }

    /// `D_trial` (eq. 2-8) of the queued bonds, four at a time (a short
    /// last quad too).
    #[inline(always)]
    pub(super) fn damage_trials(&mut self, laws: &[BondLaw], packed: &[PastOnsetLaw]) {
        let input = |k: usize| {
            let law = &laws[k];
            LawInput {
                law: &law.law,
                mode_ii: &law.mode_ii,
                packed: &packed[k],
                delta_i: self.delta_i[k],
                split: ModeIISplit {
                    shear_force: self.shear_force[k],
                    bending_force: self.bending_force[k],
                    delta_shear_bending: self.delta_sb[k],
                    delta_torsion: self.delta_t[k],
                },
            }
        };
        let n = self.n_pending;
        for q in 0..n.div_ceil(4) {
            // A short last quad repeats its last bond in the missing lanes.
            let p = |l: usize| input(self.pending[(4 * q + l).min(n - 1)]);
            let lanes = (n - 4 * q).min(4);
            let d = damage_trial_lanes(&[p(0), p(1), p(2), p(3)], lanes);
            self.d_trial[4 * q..4 * q + lanes].copy_from_slice(&d[..lanes]);
        }
    }

    /// The damage update of the bonds past onset (with their trial
    /// damage), then each bond's closure (eq. 9-10): the closure loads of
    /// those whose closure acts.
    #[inline(always)]
    pub(super) fn update<const CLOSURE: bool>(
        &mut self,
        (constant, reference, poses): (&[BondConst], &[f64], Poses),
        histories: &mut [BondHistory],
        closures: &mut [ClosureState],
        opts: BondOptions,
        st: &mut BondStats,
    ) {
        let pending = self.pending[..self.n_pending].iter();
        for (&k, &d_trial) in pending.zip(&self.d_trial) {
            let kappa = (self.kappa_before[k], self.kappa[k]);
            update_damage(&mut histories[k], d_trial, kappa, self.psi0[k], st);
        }
        self.n_closure = 0;
        if !CLOSURE {
            return;
        }
        for (k, b) in constant.iter().enumerate() {
            let state = &mut histories[k];
            let d = state.damage;
            // The closure model has nothing to do for a bond in tension with
            // open lips, nor for an undamaged bond whose lips stay as they
            // were: its lips closed with D_c = 0 (D never decreases), so it
            // carries no closure load and releases nothing. Most bonds, most
            // steps: their closure history is not even read. Written
            // without branches (`&`, `|` on bools): `d > 0` and the sign
            // of the opening are as good as random along the bonds.
            let (compressed, closed) = (self.delta_i[k] < 0.0, state.closed);
            let closure_acts = (closed & ((d > 0.0) | !compressed)) | (!closed & compressed);
            if closure_acts {
                let model = opts.closure_model(b);
                // Its kinematics again, scalar (bit-identical to the lanes):
                // cheaper than keeping every bond's for the few that close.
                let kin = bond_input(b, poses).kinematics();
                let closure = &mut closures[k];
                let section = b.closure_section(reference.get(k).copied());
                let c = model.loads(&section, &kin, d, closure);
                state.closed = closure.closed;
                st.w_released += c.released;
                st.w_friction += c.friction_work;
                self.closure[self.n_closure] = (k, c.loads.element_loads(&kin));
                self.n_closure += 1;
            }
        }
    }

    /// The block's loads (eq. 1, 9): `(1 - D)` times the intact element
    /// loads, four bonds at a time, plus the closure loads.
    #[inline(always)]
    pub(super) fn write_loads(&self, histories: &[BondHistory], loads: &mut [BondLoads]) {
        let last = histories.len() - 1;
        for (q, loads) in loads.chunks_mut(4).enumerate() {
            // From the histories, each D alone: one vector load of four
            // values just stored one by one would stall (no store forwarding).
            let f = |l: usize| 1.0 - histories[(4 * q + l).min(last)].damage;
            let factor = [f(0), f(1), f(2), f(3)];
            write_quad(&self.intact[q].scaled(factor), loads);
        }
        for (k, c) in &self.closure[..self.n_closure] {
            loads[*k].add(c);
        }
    }
}

/// The `q`-th four entries of a block's slice; past its end, the last
/// again (the lanes of a short quad compute it and are not written back).
#[inline(always)]
pub(super) fn quad<T>(of: &[T], q: usize) -> [&T; 4] {
    let last = of.len() - 1;
    let at = |l: usize| &of[(4 * q + l).min(last)];
    [at(0), at(1), at(2), at(3)]
}

/// The first `loads.len()` (at most four) lanes of `element`, stored.
#[inline(always)]
pub(super) fn write_quad(element: &ElementLoadsX4, loads: &mut [BondLoads]) {
    for (load, (f1, t1, t2)) in loads.iter_mut().zip(element.lanes()) {
        *load = BondLoads::new(f1, t1, t2);
    }
}

/// The intact sections of four bonds in lanes, each rebuilt from its
/// `R_beam` ([`BondConst::section`]).
#[inline(always)]
pub(super) fn quad_section(b: [&BondConst; 4]) -> SectionX4 {
    let s = [
        b[0].section(),
        b[1].section(),
        b[2].section(),
        b[3].section(),
    ];
    SectionX4::new([&s[0], &s[1], &s[2], &s[3]])
}

/// The inputs of four bonds' kinematics (written out: `array::map` is not
/// always inlined here).
#[inline(always)]
pub(super) fn quad_input<'a>(b: [&'a BondConst; 4], poses: Poses<'a>) -> [KinematicsInput<'a>; 4] {
    [
        bond_input(b[0], poses),
        bond_input(b[1], poses),
        bond_input(b[2], poses),
        bond_input(b[3], poses),
    ]
}
