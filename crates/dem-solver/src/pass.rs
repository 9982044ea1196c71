//! The two passes of a step, both parallel over fixed-size chunks.
//!
//! * [`bond_pass`]: per bond, kinematics, damage law, closure and the loads on
//!   both ends, written to the bond (no shared accumulation). The bonds of a
//!   chunk go through it in blocks of 16, stage by stage, with the
//!   kinematics, intact loads, onset check, damage law and the `(1 - D)`
//!   loads of four bonds at a time in SIMD lanes (each lane bit-identical
//!   to the scalar functions).
//! * [`element_pass`]: per element, gather of its bonds' loads in a fixed
//!   order, then velocity Verlet (MODEL.md section 5) with damping; the
//!   elements not held by a platen two or four at a time in SIMD lanes
//!   (`lanes`, bit-identical to the scalar update).
//!
//! Per-chunk statistics are collected in chunk order and summed sequentially,
//! so every result is bit-identical whatever the thread count.

use dem_beam::{
    BeamEnergy, BeamLoads, BeamLoadsX4, ElementLoads, ElementLoadsX4, KinematicsInput,
    KinematicsX4, SectionX4, elastic_energy_x4,
};
use dem_closure::closure::{ClosureModel, ClosureMoments, ClosureState};
use dem_damage::lanes::{LawInput, PastOnsetLaw, damage_trial_lanes, onset_x4};
use dem_damage::{BROKEN_DAMAGE, ModeIISplit, OnsetCriterion};
use glam::{DMat3, DQuat, DVec3};
use rayon::prelude::*;
use std::sync::{Mutex, PoisonError};

mod lanes;

use dem_beam::simd::Lanes;

use crate::scene::{
    Adjacency, BondConst, BondHistory, BondLaw, BondLoads, Bonds, Damping, Elements, FusedLayout,
    Platens, Scene, SceneParams, role,
};

/// Bonds per parallel chunk.
pub const BOND_CHUNK: usize = 512;
/// Elements per parallel chunk.
pub const ELEMENT_CHUNK: usize = 256;
/// Bonds per block of the bond pass: each stage runs over the whole block
/// before the next (see `Block`).
const STAGE: usize = 16;

/// What a chunk of the bond pass reports.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BondStats {
    /// Energy dissipated by damage in this pass (J): `sum psi0 dD`.
    pub w_damage: f64,
    /// Closure energy released by reopening lips (J).
    pub w_released: f64,
    /// Energy dissipated by crack-lip friction (J).
    pub w_friction: f64,
    /// Evaluations of the damage law (onset checks of the unbroken bonds).
    pub law_evaluations: u64,
    /// Bonds past onset (outside the eq. 3 ellipse), whose mixed law
    /// (eq. 2-8) was evaluated.
    pub past_onset: u64,
    /// Bonds that broke in this pass.
    pub newly_broken: u64,
    /// Largest bond criticality `kappa / max(1, kappa_max)`, `kappa = delta_m / delta_em`
    /// the normalised opening and `kappa_max` its largest value so far
    /// (>= 1: damage grows, at a fixed mixity). 0 without damage.
    pub criticality: f64,
    /// Bonds whose criticality is at or above the scene's critical level.
    pub critical_bonds: u64,
}

impl BondStats {
    fn add(mut self, o: &BondStats) -> Self {
        self.w_damage += o.w_damage;
        self.w_released += o.w_released;
        self.w_friction += o.w_friction;
        self.law_evaluations += o.law_evaluations;
        self.past_onset += o.past_onset;
        self.newly_broken += o.newly_broken;
        self.criticality = self.criticality.max(o.criticality);
        self.critical_bonds += o.critical_bonds;
        self
    }
}

/// Sums chunk statistics in chunk order (deterministic).
pub fn sum_bond_stats(chunks: &[BondStats]) -> BondStats {
    chunks.iter().fold(BondStats::default(), |a, c| a.add(c))
}

/// Evaluates every bond at the current element state and writes its loads.
/// Dispatches once to the pass monomorphised for the scene's components.
pub fn bond_pass(scene: &mut Scene, out: &mut Vec<BondStats>) {
    let c = scene.params.components;
    let opts = BondOptions::of(&scene.params);
    let (el, bonds) = (&scene.elements, &mut scene.bonds);
    let all = 0..bonds.len();
    match (c.damage, c.closure) {
        (false, _) => run_bonds::<false, false>(el, bonds, all, opts, out),
        (true, false) => run_bonds::<true, false>(el, bonds, all, opts, out),
        (true, true) => run_bonds::<true, true>(el, bonds, all, opts, out),
    }
}

/// Scene-wide switches of the bond pass.
#[derive(Clone, Copy)]
struct BondOptions {
    moments: ClosureMoments,
    friction: Option<f64>,
    eq6_norm: bool,
    critical: f64,
}

impl BondOptions {
    fn of(p: &SceneParams) -> Self {
        BondOptions {
            moments: p.closure_moments,
            friction: p.closure_friction,
            eq6_norm: p.eq6_norm,
            critical: p.critical,
        }
    }

    /// Bond `b`'s closure model (eq. 9-10) with the scene's options.
    #[inline(always)]
    fn closure_model(&self, b: &BondConst) -> ClosureModel {
        ClosureModel {
            a_vorono: b.a_closure,
            moments: self.moments,
            friction: self.friction,
        }
    }
}

/// The bonds `range` (`0..bonds` or the fused step's cross bonds) in
/// parallel chunks of [`BOND_CHUNK`], their loads written to `Bonds::loads`.
fn run_bonds<const DAMAGE: bool, const CLOSURE: bool>(
    el: &Elements,
    bonds: &mut Bonds,
    range: std::ops::Range<usize>,
    opts: BondOptions,
    out: &mut Vec<BondStats>,
) {
    let poses = Poses::all(el);
    let first = range.start;
    let constant = &bonds.constant[..];
    let laws = BondLaws {
        onset: &bonds.onset,
        law: &bonds.law,
        packed: &bonds.packed_law,
    };
    bonds.loads[range.clone()]
        .par_chunks_mut(BOND_CHUNK)
        .zip(bonds.history[range.clone()].par_chunks_mut(BOND_CHUNK))
        .zip(bonds.closure[range].par_chunks_mut(BOND_CHUNK))
        .enumerate()
        // One block per worker job, not per chunk: it is a few kB to zero.
        .map_init(Block::default, |block, (c, ((loads, history), closure))| {
            let at = first + c * BOND_CHUNK;
            let run = BondRun {
                constant: &constant[at..at + loads.len()],
                laws: laws.from::<DAMAGE>(at),
                history,
                closure,
            };
            eval_bonds::<DAMAGE, CLOSURE>(block, run, poses, loads, opts)
        })
        .collect_into_vec(out);
}

/// The poses of a run of elements: `first` is the index of the first
/// (0 for all elements, a fused chunk's first element in `fused_step`).
#[derive(Clone, Copy)]
struct Poses<'a> {
    position: &'a [DVec3],
    rotation: &'a [DMat3],
    first: usize,
}

impl<'a> Poses<'a> {
    /// Every element's pose (`first` = 0).
    fn all(el: &'a Elements) -> Self {
        Poses {
            position: &el.position,
            rotation: &el.rotation,
            first: 0,
        }
    }
}

/// What the law stages read of a run of bonds (empty in elastic scenes).
#[derive(Clone, Copy)]
struct BondLaws<'a> {
    onset: &'a [OnsetCriterion],
    law: &'a [BondLaw],
    packed: &'a [PastOnsetLaw],
}

impl BondLaws<'_> {
    /// From bond `at` on (nothing without damage).
    #[inline(always)]
    fn from<const DAMAGE: bool>(self, at: usize) -> Self {
        if !DAMAGE {
            return self;
        }
        BondLaws {
            onset: &self.onset[at..],
            law: &self.law[at..],
            packed: &self.packed[at..],
        }
    }
}

/// A contiguous run of bonds: constants, laws (from the run's first bond
/// on), and the histories the pass writes.
struct BondRun<'a> {
    constant: &'a [BondConst],
    laws: BondLaws<'a>,
    history: &'a mut [BondHistory],
    closure: &'a mut [ClosureState],
}

/// The bonds of `run` through the blocks, stage by stage (see [`Block`]);
/// their loads written to `loads` (one per bond of the run).
#[inline(always)]
fn eval_bonds<const DAMAGE: bool, const CLOSURE: bool>(
    block: &mut Block,
    run: BondRun,
    poses: Poses,
    loads: &mut [BondLoads],
    opts: BondOptions,
) -> BondStats {
    let mut st = BondStats::default();
    for start in (0..loads.len()).step_by(STAGE) {
        let end = (start + STAGE).min(loads.len());
        let constant = &run.constant[start..end];
        let loads = &mut loads[start..end];
        if !DAMAGE {
            Block::elastic_loads(constant, poses, loads);
            continue;
        }
        prefetch_laws(run.history, run.laws.packed, start + LAW_LOOKAHEAD);
        let histories = &mut run.history[start..end];
        let onsets = &run.laws.onset[start..end];
        block.kinematics(constant, onsets, poses, opts.eq6_norm);
        block.onsets(onsets, histories, opts, &mut st);
        block.damage_trials(&run.laws.law[start..], &run.laws.packed[start..]);
        let closures = &mut run.closure[start..end];
        block.update::<CLOSURE>((constant, poses), histories, closures, opts, &mut st);
        block.write_loads(histories, loads);
    }
    st
}

/// How far ahead of the block being evaluated the packed laws are
/// prefetched (bonds): the block after next.
const LAW_LOOKAHEAD: usize = 2 * STAGE;

/// `kappa_max` from which a bond is expected past onset (again) at this
/// step: its packed law is prefetched.
const NEAR_ONSET: f64 = 0.9;

/// Prefetches the packed laws of the block of bonds that starts at `from`
/// for the unbroken bonds near or past onset at their last evaluation
/// (a broken bond skips the law). Why: a
/// bond's packed law is read only past onset, a few bonds in a block, as
/// good as random along the bonds: not a stream the hardware prefetcher
/// follows, and at 50k elements the laws do not stay cached from one step
/// to the next (docs/performance.md, "Prefetches"). A bond not
/// expected past onset prefetches the block's first law again (in cache
/// after the first), without a branch. The second prefetch is the next
/// record's start: with the first, it covers both lines of a 72-byte
/// record for 7 records in 8.
#[inline(always)]
fn prefetch_laws(history: &[BondHistory], packed: &[PastOnsetLaw], from: usize) {
    let Some(block) = history.get(from..(from + STAGE).min(history.len())) else {
        return;
    };
    for (k, h) in (from..).zip(block) {
        let j = if (h.kappa_max >= NEAR_ONSET) & (h.damage < 1.0) {
            k
        } else {
            from
        };
        prefetch(&packed[j]);
        prefetch(&packed[(j + 1).min(packed.len() - 1)]);
    }
}

/// A hint to bring the cache line of `x` into the cache (`prefetcht0`,
/// through `safe_arch`'s safe wrapper; nothing on other targets).
#[inline(always)]
fn prefetch<T>(x: &T) {
    #[cfg(target_arch = "x86_64")]
    safe_arch::prefetch_t0(x);
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

/// Quads of lanes in a block.
const QUADS: usize = STAGE / 4;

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
struct Block {
    /// The intact beams' element loads, four bonds per entry.
    intact: [ElementLoadsX4; QUADS],
    /// Openings `delta_I*` (eq. 4), `L_curve - L` and `R_beam |theta_t|` (eq. 5).
    delta_i: [f64; STAGE],
    delta_sb: [f64; STAGE],
    delta_t: [f64; STAGE],
    /// The eq. 3 measure and `kappa`, its square root.
    measure: [f64; STAGE],
    kappa: [f64; STAGE],
    /// The eq. 6 shear and bending forces of the intact beams (set for the
    /// quads with a bond past onset).
    shear_force: [f64; STAGE],
    bending_force: [f64; STAGE],
    /// Stored energy `psi0` of the intact beams (as the eq. 6 forces).
    psi0: [f64; STAGE],
    /// `kappa_max` of each bond before this step (eq. 3 units).
    kappa_before: [f64; STAGE],
    /// The bonds past onset, in block order (their index in the block),
    /// and their trial damage: the first `n_pending`. Appended without a
    /// branch: whether a bond is past onset is as good as random along the
    /// bonds, a branch on it a misprediction every few bonds.
    pending: [usize; STAGE],
    d_trial: [f64; STAGE],
    n_pending: usize,
    /// The closure loads of the bonds whose closure acts: the first `n_closure`.
    closure: [(usize, ElementLoads); STAGE],
    n_closure: usize,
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
    fn elastic_loads(constant: &[BondConst], poses: Poses, loads: &mut [BondLoads]) {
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
    fn kinematics(
        &mut self,
        constant: &[BondConst],
        onsets: &[OnsetCriterion],
        poses: Poses,
        norm: bool,
    ) {
        for q in 0..constant.len().div_ceil(4) {
            let b = quad(constant, q);
            let kin = KinematicsX4::new(&quad_input(b, poses));
            let section = quad_section(b);
            let intact = BeamLoadsX4::elastic(&section, &kin);
            let r_beam = [b[0].r_beam, b[1].r_beam, b[2].r_beam, b[3].r_beam];
            let (delta_i, delta_sb) = (kin.elongation(&section), kin.curve_excess());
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
    fn onsets(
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
    fn damage_trials(&mut self, laws: &[BondLaw], packed: &[PastOnsetLaw]) {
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
    fn update<const CLOSURE: bool>(
        &mut self,
        (constant, poses): (&[BondConst], Poses),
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
                let c = model.loads(&b.section(), &kin, d, closure);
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
    fn write_loads(&self, histories: &[BondHistory], loads: &mut [BondLoads]) {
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
fn quad<T>(of: &[T], q: usize) -> [&T; 4] {
    let last = of.len() - 1;
    let at = |l: usize| &of[(4 * q + l).min(last)];
    [at(0), at(1), at(2), at(3)]
}

/// The first `loads.len()` (at most four) lanes of `element`, stored.
#[inline(always)]
fn write_quad(element: &ElementLoadsX4, loads: &mut [BondLoads]) {
    for (load, (f1, t1, t2)) in loads.iter_mut().zip(element.lanes()) {
        *load = BondLoads::new(f1, t1, t2);
    }
}

/// The intact sections of four bonds in lanes, each rebuilt from its
/// `R_beam` ([`BondConst::section`]).
#[inline(always)]
fn quad_section(b: [&BondConst; 4]) -> SectionX4 {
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
fn quad_input<'a>(b: [&'a BondConst; 4], poses: Poses<'a>) -> [KinematicsInput<'a>; 4] {
    [
        bond_input(b[0], poses),
        bond_input(b[1], poses),
        bond_input(b[2], poses),
        bond_input(b[3], poses),
    ]
}

/// The inputs of one bond's kinematics.
#[inline(always)]
fn bond_input<'a>(b: &'a BondConst, poses: Poses<'a>) -> KinematicsInput<'a> {
    let (i, j) = (b.i as usize - poses.first, b.j as usize - poses.first);
    KinematicsInput {
        anchors: &b.anchors,
        p1: &poses.position[i],
        r1: &poses.rotation[i],
        p2: &poses.position[j],
        r2: &poses.rotation[j],
    }
}

/// A bond's damage update with its trial damage (past onset; eq. 2-8) and
/// the dissipation it books: `kappa` its `kappa_max` before this step and
/// its normalised opening now, `psi0` the intact beam's stored energy.
#[inline(always)]
fn update_damage(
    state: &mut BondHistory,
    d_trial: f64,
    (kappa_before, kappa): (f64, f64),
    psi0: f64,
    st: &mut BondStats,
) {
    let d_prev = state.damage;
    let mut d = d_prev.max(d_trial);
    if d >= BROKEN_DAMAGE {
        d = 1.0;
        st.newly_broken += 1;
    }
    if d > d_prev {
        // Dissipation = -dpsi/dD dD with psi = (1 - D) psi0 (+ closure,
        // independent of the current D when locked at closure), with
        // psi0 taken between the last step and this one: for a beam
        // of stiffness k, the work the Verlet step books (trapezoid)
        // minus the change of (1 - D) k u^2/2 is k u_n u_(n+1) dD/2,
        // not k u_(n+1)^2 dD/2. A bond whose damage grows was at its
        // largest opening so far last step, so u_n/u_(n+1) is
        // kappa_before/kappa. Without this the balance drifts by the
        // opening increment per step (1.6 % at 100 x the paper's rate).
        let previous = (kappa_before / kappa).clamp(0.0, 1.0);
        st.w_damage += psi0 * previous * (d - d_prev);
        state.damage = d;
    }
}

/// The force of bond `k` on its first element at the elements' current
/// state (N): `(1 - D)` times the intact beam's, plus the closure's where
/// the lips are closed (its history left as it is). For diagnostics:
/// `Bonds::loads` holds the last pass's loads of the cross bonds only after
/// a [`fused_step`].
pub fn bond_force(scene: &Scene, k: usize) -> DVec3 {
    let (el, bonds) = (&scene.elements, &scene.bonds);
    let b = &bonds.constant[k];
    let poses = Poses::all(el);
    let kin = bond_input(b, poses).kinematics();
    let section = b.section();
    let d = bonds.history[k].damage;
    let mut f = BeamLoads::elastic(&section, &kin).element_loads(&kin).f1 * (1.0 - d);
    if scene.params.components.closure {
        let model = BondOptions::of(&scene.params).closure_model(b);
        let mut state = bonds.closure[k];
        f += model
            .loads(&section, &kin, d, &mut state)
            .loads
            .element_loads(&kin)
            .f1;
    }
    f
}

/// Elastic energy stored in all bonds now (J): `(1 - D) psi0` plus closure.
/// A separate pass, run at output steps only.
pub fn elastic_energy(scene: &Scene) -> f64 {
    let el = &scene.elements;
    let bonds = &scene.bonds;
    let opts = BondOptions::of(&scene.params);
    let closure = scene.params.components.closure;
    let poses = Poses::all(el);
    let partial: Vec<f64> = bonds
        .constant
        .par_chunks(BOND_CHUNK)
        .zip(bonds.history.par_chunks(BOND_CHUNK))
        .zip(bonds.closure.par_chunks(BOND_CHUNK))
        .map(|((cs, ss), cl)| {
            let mut e = 0.0;
            for ((b, s), cl) in cs.iter().zip(ss).zip(cl) {
                let kin = bond_input(b, poses).kinematics();
                let section = b.section();
                e += (1.0 - s.damage) * BeamEnergy::elastic(&section, &kin).total();
                // Open lips store nothing.
                if closure && s.closed {
                    e += opts.closure_model(b).energy(&section, &kin, cl);
                }
            }
            e
        })
        .collect();
    partial.iter().sum()
}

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
    fn empty() -> Self {
        ElementStats {
            first_non_finite: u32::MAX,
            ..Default::default()
        }
    }

    fn add(mut self, o: &ElementStats) -> Self {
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
    } = scene;
    match contact {
        None => run_elements::<false>(elements, bonds, adjacency, params, drive, &[], &[], out),
        Some(c) => run_elements::<true>(
            elements, bonds, adjacency, params, drive, &c.force, &c.torque, out,
        ),
    }
}

/// Per-thread buffers of [`fused_step`]: the loads of one fused chunk's own
/// bonds (~300 kB at 1,024 elements, so they stay in the core's cache),
/// kept from step to step: no allocation in the step loop once grown.
#[derive(Debug, Default)]
pub struct FusedBuffers {
    per_thread: Vec<Mutex<Vec<BondLoads>>>,
}

/// One step as [`bond_pass`] then [`element_pass`], bit for bit (every
/// bond's loads and every element's update are the same operations, the
/// gather sums in the same order, the element statistics come per element
/// chunk as there), in one sweep over the elements instead of two: the loads
/// of most bonds never go to memory. For scenes without contacts (whose pass
/// runs between the two), in the order of the scene's [`FusedLayout`]:
///
/// 1. the bonds between two fused chunks, in parallel chunks of
///    [`BOND_CHUNK`], their loads written to `Bonds::loads` (their
///    statistics first in `bond_out`);
/// 2. each fused chunk in parallel: its own bonds, their loads kept in this
///    thread's buffer of `buffers` (one entry of `bond_out` per chunk), then
///    its elements' gather and update (one entry of `element_out` per
///    element chunk, as `element_pass`).
///
/// Only the sums of the bond statistics' energies (`w_damage`,
/// `w_released`, `w_friction`) may differ from `bond_pass`'s in the last
/// bits: they are summed in other groups. `Bonds::loads` holds afterwards
/// only the cross bonds' loads.
///
/// # Panics
/// On a scene with contacts.
pub fn fused_step(
    scene: &mut Scene,
    drive: Drive,
    buffers: &mut FusedBuffers,
    bond_out: &mut Vec<BondStats>,
    element_out: &mut Vec<ElementStats>,
) {
    assert!(
        scene.contact.is_none(),
        "the fused step has no contact pass"
    );
    let threads = rayon::current_num_threads();
    if buffers.per_thread.len() < threads {
        buffers.per_thread.resize_with(threads, Default::default);
    }
    let c = scene.params.components;
    let buffers = &*buffers;
    match (c.damage, c.closure) {
        (false, _) => fused::<false, false>(scene, drive, buffers, bond_out, element_out),
        (true, false) => fused::<true, false>(scene, drive, buffers, bond_out, element_out),
        (true, true) => fused::<true, true>(scene, drive, buffers, bond_out, element_out),
    }
}

/// What every fused chunk reads.
struct Fused<'a> {
    ctx: Ctx,
    opts: BondOptions,
    consts: lanes::ElementConsts<'a>,
    adj: &'a Adjacency,
    layout: &'a FusedLayout,
    constant: &'a [BondConst],
    laws: BondLaws<'a>,
    /// The cross bonds' loads (`Bonds::loads[..cross]`).
    cross_loads: &'a [BondLoads],
    buffers: &'a FusedBuffers,
}

fn fused<const DAMAGE: bool, const CLOSURE: bool>(
    scene: &mut Scene,
    drive: Drive,
    buffers: &FusedBuffers,
    bond_out: &mut Vec<BondStats>,
    element_out: &mut Vec<ElementStats>,
) {
    let opts = BondOptions::of(&scene.params);
    let Scene {
        elements: el,
        bonds,
        adjacency,
        params,
        ..
    } = scene;
    let cross = bonds.layout.cross;
    run_bonds::<DAMAGE, CLOSURE>(el, bonds, 0..cross, opts, bond_out);
    let cross_chunks = bond_out.len();
    let chunks = bonds.layout.chunks();
    bond_out.resize(cross_chunks + chunks, BondStats::default());
    element_out.clear();
    element_out.resize(el.len().div_ceil(ELEMENT_CHUNK), ElementStats::empty());
    let Bonds {
        constant,
        onset,
        law,
        packed_law,
        history,
        closure,
        loads,
        layout,
        ..
    } = bonds;
    let Elements {
        position,
        velocity,
        orientation,
        rotation,
        angular_momentum,
        mass,
        inv_mass,
        inv_inertia,
        force,
        torque,
        role,
        ..
    } = el;
    let shared = Fused {
        ctx: Ctx::of(params, drive),
        opts,
        consts: lanes::ElementConsts {
            mass,
            inv_mass,
            inv_inertia,
            role,
        },
        adj: adjacency,
        layout,
        constant,
        laws: BondLaws {
            onset,
            law,
            packed: packed_law,
        },
        cross_loads: &loads[..cross],
        buffers,
    };
    let elements = ElementRun {
        x: position,
        v: velocity,
        q: orientation,
        r: rotation,
        l: angular_momentum,
        f: force,
        t: torque,
    };
    fused_chunks::<DAMAGE, CLOSURE>(
        &shared,
        0..chunks,
        elements,
        (&mut history[cross..], &mut closure[cross..]),
        &mut bond_out[cross_chunks..],
        element_out,
    );
}

/// The fused chunks `chunks`, halved until one is left (`rayon::join`):
/// their elements, their own bonds' histories, and their statistics.
fn fused_chunks<const DAMAGE: bool, const CLOSURE: bool>(
    f: &Fused,
    chunks: std::ops::Range<usize>,
    elements: ElementRun,
    (history, closure): (&mut [BondHistory], &mut [ClosureState]),
    bond_stats: &mut [BondStats],
    element_stats: &mut [ElementStats],
) {
    let layout = f.layout;
    if chunks.len() > 1 {
        let (first, mid) = (chunks.start, chunks.start + chunks.len() / 2);
        let (e0, e1) = elements.split_at((mid - first) * layout.chunk_elements);
        let at = layout.intra[mid] - layout.intra[first];
        let (h0, h1) = history.split_at_mut(at);
        let (c0, c1) = closure.split_at_mut(at);
        let (b0, b1) = bond_stats.split_at_mut(mid - first);
        let per = layout.chunk_elements / ELEMENT_CHUNK;
        let (s0, s1) = element_stats.split_at_mut((mid - first) * per);
        rayon::join(
            || fused_chunks::<DAMAGE, CLOSURE>(f, first..mid, e0, (h0, c0), b0, s0),
            || fused_chunks::<DAMAGE, CLOSURE>(f, mid..chunks.end, e1, (h1, c1), b1, s1),
        );
        return;
    }
    let Some(c) = chunks.clone().next() else {
        return;
    };
    let (start, end) = (layout.intra[c], layout.intra[c + 1]);
    let first = c * layout.chunk_elements;
    let thread = rayon::current_thread_index().unwrap_or(0);
    let mut buffer = f.buffers.per_thread[thread]
        .lock()
        .unwrap_or_else(PoisonError::into_inner);
    let n = end - start;
    if buffer.len() <= n {
        buffer.resize(n + 1, BondLoads::default());
    }
    buffer[n] = BondLoads::default();
    let poses = Poses {
        position: elements.x,
        rotation: elements.r,
        first,
    };
    let run = BondRun {
        constant: &f.constant[start..end],
        laws: f.laws.from::<DAMAGE>(start),
        history,
        closure,
    };
    bond_stats[0] = fused_bonds::<DAMAGE, CLOSURE>(run, poses, &mut buffer[..n], f.opts);
    let loads = SplitLoads {
        cross: f.cross_loads,
        intra: &buffer[..=n],
        start,
        end,
    };
    fused_elements(f, first, &loads, elements, element_stats);
}

/// A fused chunk's own bonds (kept out of line: inlined with the element
/// update into one function, the bond stages compiled slower).
#[inline(never)]
fn fused_bonds<const DAMAGE: bool, const CLOSURE: bool>(
    run: BondRun,
    poses: Poses,
    loads: &mut [BondLoads],
    opts: BondOptions,
) -> BondStats {
    let mut block = Block::default();
    eval_bonds::<DAMAGE, CLOSURE>(&mut block, run, poses, loads, opts)
}

/// A fused chunk's elements, element chunk by element chunk.
#[inline(never)]
fn fused_elements(
    f: &Fused,
    first: usize,
    loads: &SplitLoads,
    elements: ElementRun,
    element_stats: &mut [ElementStats],
) {
    let mut rest = elements;
    for (k, st) in element_stats.iter_mut().enumerate() {
        let len = ELEMENT_CHUNK.min(rest.x.len());
        let (chunk, tail) = rest.split_at(len);
        *st = update_chunk(
            &f.ctx,
            first + k * ELEMENT_CHUNK,
            &f.consts,
            f.adj,
            loads,
            None,
            chunk,
        );
        rest = tail;
    }
}

#[allow(clippy::too_many_arguments)]
fn run_elements<const CONTACT: bool>(
    el: &mut Elements,
    bonds: &Bonds,
    adj: &Adjacency,
    p: &SceneParams,
    drive: Drive,
    contact_force: &[DVec3],
    contact_torque: &[DVec3],
    out: &mut Vec<ElementStats>,
) {
    let loads = &bonds.loads[..];
    let chunks = el.len().div_ceil(ELEMENT_CHUNK);
    let ctx = Ctx::of(p, drive);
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
            update_chunk(&ctx, c * ELEMENT_CHUNK, &consts, adj, loads, extra, chunk)
        })
        .collect_into_vec(out);
    debug_assert_eq!(out.len(), chunks);
}

/// The element arrays of a run of elements (a chunk, or a fused chunk).
struct ElementRun<'a> {
    x: &'a mut [DVec3],
    v: &'a mut [DVec3],
    q: &'a mut [DQuat],
    r: &'a mut [DMat3],
    l: &'a mut [DVec3],
    f: &'a mut [DVec3],
    t: &'a mut [DVec3],
}

impl<'a> ElementRun<'a> {
    /// The first `at` elements and the rest.
    fn split_at(self, at: usize) -> (ElementRun<'a>, ElementRun<'a>) {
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
fn update_chunk<L: LoadSource + ?Sized>(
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
            && !(ctx.drive.platens_active
                && consts.role[e..e + N].iter().any(|r| r & role::PLATEN != 0))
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

struct Ctx {
    dt: f64,
    damping: Damping,
    platens: Platens,
    drive: Drive,
}

impl Ctx {
    fn of(p: &SceneParams, drive: Drive) -> Self {
        Ctx {
            dt: p.dt,
            damping: p.damping,
            platens: p.platens,
            drive,
        }
    }
}

struct ElementSlot<'a> {
    x: &'a mut DVec3,
    v: &'a mut DVec3,
    q: &'a mut DQuat,
    r: &'a mut DMat3,
    l: &'a mut DVec3,
    f: &'a mut DVec3,
    t: &'a mut DVec3,
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn update_element(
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
    let f_old = *s.f;
    *s.f = f;
    *s.t = t;

    let held = ctx.drive.platens_active && role & role::PLATEN != 0;
    let rotation_free = !held || ctx.platens == Platens::Sliding;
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
    let free = if !held {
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
fn add_gauges(st: &mut ElementStats, role: u8, x: DVec3) {
    for (k, (flag, axis)) in role::GAUGES.iter().enumerate() {
        let member = 0u64.wrapping_sub(u64::from(role & flag != 0));
        st.gauge[k] += f64::from_bits(x[*axis].to_bits() & member);
    }
}

/// Records element `e` as non-finite when its new position or angular
/// momentum, or its loads, are.
#[inline(always)]
fn check_finite(st: &mut ElementStats, e: usize, x: DVec3, f: DVec3, t: DVec3, l: DVec3) {
    if !(x.is_finite() && f.is_finite() && t.is_finite() && l.is_finite()) {
        st.first_non_finite = st.first_non_finite.min(e as u32);
    }
}

/// Where the gather finds the loads of an adjacency entry.
trait LoadSource: Sync {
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
struct SplitLoads<'a> {
    cross: &'a [BondLoads],
    intra: &'a [BondLoads],
    start: usize,
    end: usize,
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
fn gather(adj: &Adjacency, loads: &(impl LoadSource + ?Sized), e: usize) -> (DVec3, DVec3) {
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

/// The gather of the element pass alone: each element's force and torque
/// from its bonds' loads of the last bond pass (no contact loads), written
/// to `force` and `torque`. The step does not call it (the element pass
/// gathers as it updates); `step_bench` times it, the "load gather" of
/// the bond-pass cost.
pub fn gather_loads(scene: &Scene, force: &mut [DVec3], torque: &mut [DVec3]) {
    let (adj, loads) = (&scene.adjacency, &scene.bonds.loads[..]);
    force
        .par_chunks_mut(ELEMENT_CHUNK)
        .zip(torque.par_chunks_mut(ELEMENT_CHUNK))
        .enumerate()
        .for_each(|(c, (f, t))| {
            for (k, (f, t)) in f.iter_mut().zip(t).enumerate() {
                (*f, *t) = gather(adj, loads, c * ELEMENT_CHUNK + k);
            }
        });
}

/// Unit quaternion of the rotation vector `phi` (the exponential map). Per
/// step `|phi|` is tiny: below 1e-3 the series `cos(t/2) = 1 - t^2/8 + t^4/384`,
/// `sin(t/2)/t = 1/2 - t^2/48 + t^4/3840` is exact to round-off (next terms
/// ~ t^6/46080) without the libm sin/cos.
#[inline(always)]
fn quat_exp(phi: DVec3) -> DQuat {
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
fn renormalized(q: DQuat) -> DQuat {
    q * (0.5 * (3.0 - q.length_squared()))
}

#[inline(always)]
fn world_omega(r: DMat3, inv_inertia: DVec3, l: DVec3) -> DVec3 {
    r * ((r.transpose() * l) * inv_inertia)
}

/// Half kick of the free translational components with damping; returns the
/// new velocity and the damping work.
#[inline(always)]
fn kick(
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
fn kick_rot(ctx: &Ctx, l: DVec3, t: DVec3, omega: DVec3, h: f64) -> (DVec3, f64) {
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
fn signum0(v: DVec3) -> DVec3 {
    DVec3::new(sgn(v.x), sgn(v.y), sgn(v.z))
}

#[inline(always)]
fn sgn(a: f64) -> f64 {
    f64::from(u8::from(a > 0.0)) - f64::from(u8::from(a < 0.0))
}

/// Per-element virial stress (Pa) from the loads of the last bond pass.
pub fn element_stresses(scene: &Scene, volume: &[f64]) -> Vec<DMat3> {
    let el = &scene.elements;
    let bonds = &scene.bonds;
    let adj = &scene.adjacency;
    (0..el.len())
        .into_par_iter()
        .map(|e| {
            let mut w = DMat3::ZERO;
            for &entry in adj.of(e) {
                let k = (entry >> 1) as usize;
                let b = &bonds.constant[k];
                let d = el.position[b.j as usize] - el.position[b.i as usize];
                w += dem_closure::prestress::bond_virial(d, -bonds.loads[k].f1) * 0.5;
            }
            dem_closure::prestress::symmetric(w) * (1.0 / volume[e])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renormalized_is_unit_to_round_off() {
        for k in 0..200 {
            let a = k as f64 * 0.37;
            let q = DQuat::from_axis_angle(DVec3::new(a.sin(), a.cos(), 0.3).normalize(), a);
            // Off unit length by up to a few hundred ulps, as a product
            // of unit quaternions drifts.
            let off = q * (1.0 + (k as f64 - 100.0) * 1e-14);
            let r = renormalized(off);
            assert!(
                (r.length() - 1.0).abs() <= 4.0 * f64::EPSILON,
                "{k}: {}",
                r.length()
            );
            assert!((r - q).length() <= 8.0 * f64::EPSILON, "{k}");
        }
    }

    #[test]
    fn gather_sums_each_row_in_order_whatever_its_length() {
        // Element 0 bonded to 1..=10 (three groups), 2..=10 once (the
        // two groups of a short row), 11 to nothing.
        let q = DQuat::IDENTITY;
        let section = dem_beam::BeamSection::circular(30e9, 0.2, 1e-3, 1e-2);
        let anchors = dem_beam::BondAnchors::new(DVec3::ZERO, q, DVec3::X, q);
        let bond = |i, j| crate::scene::BondConst::new(i, j, anchors, &section, 1e-3, section.area);
        let mut constant: Vec<_> = (1..=10).map(|j| bond(0, j)).collect();
        constant.push(bond(1, 2));
        let adj = Adjacency::build(12, &constant);
        let v = |k: usize, c: f64| DVec3::new(k as f64 + c, 0.1 * c - k as f64, 1e-3 * c);
        let mut loads: Vec<_> = (0..constant.len())
            .map(|k| BondLoads::new(v(k, 0.3), v(k, 1.7), v(k, -2.9)))
            .collect();
        loads.push(BondLoads::default());
        let zero = (constant.len() as u32) << 1;
        for e in 0..12 {
            let row = adj.of(e);
            let mut ends: Vec<_> = (0..constant.len())
                .flat_map(|k| {
                    let b = &constant[k];
                    [(b.i, 0), (b.j, 1)].map(|(el, side)| (el, ((k as u32) << 1) | side))
                })
                .filter(|&(el, _)| el as usize == e)
                .map(|(_, entry)| entry)
                .collect();
            ends.sort();
            assert_eq!(row, &ends[..], "element {e}: its bonds, in bond order");
            let padded = adj.padded(e);
            let (g, min) = (Adjacency::GROUP, Adjacency::GROUP * Adjacency::MIN_GROUPS);
            assert_eq!(padded.len() % g, 0, "element {e}: whole groups");
            assert!(padded.len() >= min && padded.len() >= row.len(), "{e}");
            assert!(padded.len() == min || padded.len() - row.len() < g, "{e}");
            assert_eq!(&padded[..row.len()], row);
            assert!(padded[row.len()..].iter().all(|&p| p == zero), "{e}");
            let (mut f, mut t) = (DVec3::ZERO, DVec3::ZERO);
            for &entry in row {
                let b = &loads[(entry >> 1) as usize];
                let (force, torque) = if entry & 1 == 0 {
                    (b.f1, b.torque[0])
                } else {
                    (-b.f1, b.torque[1])
                };
                f += force;
                t += torque;
            }
            // The same bits as the plain sum over the bonds.
            let (fg, tg) = gather(&adj, &loads[..], e);
            assert_eq!(
                fg.to_array().map(f64::to_bits),
                f.to_array().map(f64::to_bits)
            );
            assert_eq!(
                tg.to_array().map(f64::to_bits),
                t.to_array().map(f64::to_bits)
            );
        }
        assert_eq!(adj.padded(0).len(), 12);
        assert_eq!(adj.padded(11), &[zero; 8]);
    }

    #[test]
    fn quat_exp_series_matches_the_exponential() {
        for k in 1..400 {
            let t = k as f64 * 5e-6; // across the 1e-3 switch
            let phi = DVec3::new(0.3, -0.8, 0.52).normalize() * t;
            let a = quat_exp(phi);
            let b = DQuat::from_scaled_axis(phi);
            assert!((a - b).length() < 4e-16, "{t}: {a:?} vs {b:?}");
        }
    }
}
