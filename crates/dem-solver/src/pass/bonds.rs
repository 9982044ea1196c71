//! The bond pass ([`bond_pass`]): per bond, kinematics, damage law (eq. 2-8),
//! closure (eq. 9-10) and the loads on both ends, written to the bond; no
//! shared accumulation. Its statistics per chunk ([`BondStats`]).

use super::*;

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
    pub(super) fn add(mut self, o: &BondStats) -> Self {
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
pub(super) struct BondOptions {
    pub(super) moments: ClosureMoments,
    pub(super) friction: Option<f64>,
    pub(super) eq6_norm: bool,
    pub(super) critical: f64,
}

impl BondOptions {
    pub(super) fn of(p: &SceneParams) -> Self {
        BondOptions {
            moments: p.closure_moments,
            friction: p.closure_friction,
            eq6_norm: p.eq6_norm,
            critical: p.critical,
        }
    }

    /// Bond `b`'s closure model (eq. 9-10) with the scene's options.
    #[inline(always)]
    pub(super) fn closure_model(&self, b: &BondConst) -> ClosureModel {
        ClosureModel {
            a_vorono: b.a_closure,
            moments: self.moments,
            friction: self.friction,
        }
    }
}

/// The bonds `range` (`0..bonds` or the fused step's cross bonds) in
/// parallel chunks of [`BOND_CHUNK`], their loads written to `Bonds::loads`.
pub(super) fn run_bonds<const DAMAGE: bool, const CLOSURE: bool>(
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
        reference: &bonds.damage_reference,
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
pub(super) struct Poses<'a> {
    pub(super) position: &'a [DVec3],
    pub(super) rotation: &'a [DMat3],
    pub(super) first: usize,
}

impl<'a> Poses<'a> {
    /// Every element's pose (`first` = 0).
    pub(super) fn all(el: &'a Elements) -> Self {
        Poses {
            position: &el.position,
            rotation: &el.rotation,
            first: 0,
        }
    }
}

/// What the law stages read of a run of bonds (empty in elastic scenes).
#[derive(Clone, Copy)]
pub(super) struct BondLaws<'a> {
    pub(super) onset: &'a [OnsetCriterion],
    pub(super) law: &'a [BondLaw],
    pub(super) packed: &'a [PastOnsetLaw],
    /// `Bonds::damage_reference` (empty: each beam's rest length).
    pub(super) reference: &'a [f64],
}

impl BondLaws<'_> {
    /// From bond `at` on (nothing without damage).
    #[inline(always)]
    pub(super) fn from<const DAMAGE: bool>(self, at: usize) -> Self {
        if !DAMAGE {
            return self;
        }
        BondLaws {
            onset: &self.onset[at..],
            law: &self.law[at..],
            packed: &self.packed[at..],
            reference: self.reference.get(at..).unwrap_or_default(),
        }
    }
}

/// A contiguous run of bonds: constants, laws (from the run's first bond
/// on), and the histories the pass writes.
pub(super) struct BondRun<'a> {
    pub(super) constant: &'a [BondConst],
    pub(super) laws: BondLaws<'a>,
    pub(super) history: &'a mut [BondHistory],
    pub(super) closure: &'a mut [ClosureState],
}

/// The bonds of `run` through the blocks, stage by stage (see [`Block`]);
/// their loads written to `loads` (one per bond of the run).
#[inline(always)]
pub(super) fn eval_bonds<const DAMAGE: bool, const CLOSURE: bool>(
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
        let reference = run.laws.reference.get(start..end).unwrap_or_default();
        block.kinematics(constant, (onsets, reference), poses, opts.eq6_norm);
        block.onsets(onsets, histories, opts, &mut st);
        block.damage_trials(&run.laws.law[start..], &run.laws.packed[start..]);
        let closures = &mut run.closure[start..end];
        block.update::<CLOSURE>(
            (constant, reference, poses),
            histories,
            closures,
            opts,
            &mut st,
        );
        block.write_loads(histories, loads);
    }
    st
}

/// How far ahead of the block being evaluated the packed laws are
/// prefetched (bonds): the block after next.
pub(super) const LAW_LOOKAHEAD: usize = 2 * STAGE;

/// `kappa_max` from which a bond is expected past onset (again) at this
/// step: its packed law is prefetched.
pub(super) const NEAR_ONSET: f64 = 0.9;

/// Prefetches the packed laws of the block of bonds that starts at `from`
/// for the unbroken bonds near or past onset at their last evaluation
/// (a broken bond skips the law). Why: a
/// bond's packed law is read only past onset, a few bonds in a block, as
/// good as random along the bonds: not a stream the hardware prefetcher
/// follows, and at 50k elements the laws do not stay cached from one step
/// to the next (docs/performance.md at e75f3b4, "Prefetches"). A bond not
/// expected past onset prefetches the block's first law again (in cache
/// after the first), without a branch. The second prefetch is the next
/// record's start: with the first, it covers both lines of a 72-byte
/// record for 7 records in 8.
#[inline(always)]
pub(super) fn prefetch_laws(history: &[BondHistory], packed: &[PastOnsetLaw], from: usize) {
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
pub(super) fn prefetch<T>(x: &T) {
    #[cfg(target_arch = "x86_64")]
    safe_arch::prefetch_t0(x);
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

/// The inputs of one bond's kinematics.
#[inline(always)]
pub(super) fn bond_input<'a>(b: &'a BondConst, poses: Poses<'a>) -> KinematicsInput<'a> {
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
pub(super) fn update_damage(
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
