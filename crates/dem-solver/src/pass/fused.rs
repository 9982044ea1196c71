//! One step as the bond pass then the element pass in one sweep over the
//! elements ([`fused_step`]), bit for bit: the loads of most bonds never go
//! to memory.

use super::*;

/// Per-thread buffers of [`fused_step`]: the loads of one fused chunk's own
/// bonds (~300 kB at 1,024 elements, so they stay in the core's cache),
/// kept from step to step: no allocation in the step loop once grown.
#[derive(Debug, Default)]
pub struct FusedBuffers {
    pub(super) per_thread: Vec<Mutex<Vec<BondLoads>>>,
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
pub(super) struct Fused<'a> {
    pub(super) ctx: Ctx<'a>,
    pub(super) opts: BondOptions,
    pub(super) consts: lanes::ElementConsts<'a>,
    pub(super) adj: &'a Adjacency,
    pub(super) layout: &'a FusedLayout,
    pub(super) constant: &'a [BondConst],
    pub(super) laws: BondLaws<'a>,
    /// The cross bonds' loads (`Bonds::loads[..cross]`).
    pub(super) cross_loads: &'a [BondLoads],
    pub(super) buffers: &'a FusedBuffers,
}

pub(super) fn fused<const DAMAGE: bool, const CLOSURE: bool>(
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
        fixtures,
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
        damage_reference,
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
        ctx: Ctx::of(params, drive, fixtures.as_ref()),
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
            reference: damage_reference,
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
pub(super) fn fused_chunks<const DAMAGE: bool, const CLOSURE: bool>(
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
pub(super) fn fused_bonds<const DAMAGE: bool, const CLOSURE: bool>(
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
pub(super) fn fused_elements(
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
