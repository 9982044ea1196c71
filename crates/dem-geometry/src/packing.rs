//! Sphere packing (docs/model.md section 1): polydisperse spheres inserted one by one,
//! compacted by radius growth until the mean coordination counted as
//! overlapping pairs reaches the target, then relaxed until the mean relative
//! interpenetration over the contacts (the bond pairs that still overlap)
//! reaches its target.
//!
//! # Method
//!
//! Work is done in packing units: nominal radii `r0_i` uniform in
//! `[1 - s, 1 + s]` (mean 1), a box `[0, l]` of the specimen's aspect ratio
//! sized so that the nominal spheres fill [`PHI_REF`] of it, and actual radii
//! `scale * r0_i`. Contacts are linear repulsive springs (force `k delta`,
//! `k = 1`, unit masses), sphere-sphere and sphere-wall (the six faces of the box).
//!
//! 1. **Insertion.** Random sequential insertion, one sphere after the other
//!    in index order, at the packing fraction [`PHI_INSERT`] (up to
//!    [`INSERT_ATTEMPTS`] uniform tries for a free spot; the last try is kept
//!    if none is free). The spheres are then renumbered along a Morton curve
//!    (cache-friendly, deterministic).
//! 2. **Compaction.** The radii are grown (scale 1) and the contact energy is
//!    relaxed by damped dynamics (FIRE, Bitzek et al. 2006: molecular
//!    dynamics with velocity mixing and a velocity reset on uphill motion)
//!    until the largest residual force is below [`FTOL_REL`] of the mean
//!    contact force. The mean coordination `Z = 2 pairs / N` (overlapping
//!    sphere pairs, counted over **all** spheres, rattlers included; wall
//!    contacts not counted; or, with [`CoordinationOver::Bulk`], the mean
//!    number of overlapping neighbours of the spheres at least
//!    [`BULK_DEPTH`] mean diameters from every wall) is measured at each
//!    such equilibrium and the
//!    radius scale is searched (damped secant steps, then regula falsi in the
//!    bracket) until `|Z - target| <= max(`[`COORDINATION_TOL`]`, 1/N)`. The
//!    overlapping pairs of that state are the bonds (docs/model.md section 1). If the
//!    search ends without it, the closest state is taken when within 0.1 of
//!    the target; otherwise packing fails (too few spheres for the target).
//! 3. **Relaxation** ([`Relaxation`], the option `relaxation` of
//!    [`PackingSpec`]). The bond set stays the one frozen at compaction.
//!    The relative interpenetration of a bond pair is
//!    `x = (R_i + R_j - d_ij) / (R_i + R_j)`; the **contacts** are the bond
//!    pairs with `x > 0` (a pair with a gap is not interpenetrating).
//!
//!    * `dynamic` (default): a quasi-static decompression. The confinement is
//!      released in steps: the radii shrink by a factor `1 - dln` (by
//!      similarity, the walls move outward and carry the centres along
//!      affinely), then the repulsive contacts are re-equilibrated by FIRE
//!      to [`RELAX_FTOL_REL`] (the compaction's own equilibrium tolerance), so
//!      the contact force network unloads with the pressure, contacts open
//!      and the packing rearranges where it must. The step is
//!      `dln = min((m - 0.9 target) / slope, `[`RELAX_STEP`]` m)`, with `m`
//!      the mean of `x` over the contacts and `slope = -dm / dln` measured
//!      on the previous step (about 0.55; 1 for the first step): at most half
//!      of the current mean interpenetration is released per step, and the
//!      last steps aim 10 % below the target. **Stopping rule:** the
//!      relaxation is interrupted as soon as `m <= target` (it ends between
//!      about 0.85 and 1 times the target). A target of 0 stops when
//!      `m <=` [`ZERO_INTERPENETRATION`] (1e-7: a prestrain 1/700 of the
//!      elastic limit strain). `m` only vanishes below the jamming point,
//!      and the network unloads self-similarly at low pressure (`slope`
//!      stays at 0.52-0.58 from 1e-3 down to 1e-7), so for a target below
//!      1e-7 the step taken once `m <=` [`ZERO_FINAL_STEP`] (1e-4) shrinks
//!      the radii by 1.5 times the largest relative overlap of any sphere
//!      pair: just past jamming, where no pair overlaps any more. More than
//!      [`MAX_RELAX_STEPS`] steps is an error. On 5,000
//!      spheres: about 12 steps to 1.5e-4, 14 steps to 0, with 74-78 % of
//!      the bond pairs still in contact (60-70 % on 600-2,000 spheres) and
//!      the standard deviation of `x` over the contacts about 0.85 times its
//!      mean (the force network of a jammed packing).
//!
//!      A bond pair may open, but not beyond [`TETHER_GAP`] (0.1) of
//!      `R_i + R_j`: there a tension-only linear spring of the contacts'
//!      stiffness (a tether, relaxation only) holds it, so that every bond
//!      pair stays a neighbour pair with a shared radical facet (docs/model.md
//!      section 1). Without tethers, the frictionless packing rearranges while it
//!      unloads and a few bond pairs separate by up to 75 % of `R_i + R_j`;
//!      on 600 and 1,500 spheres one pair then lost its facet (for radii in
//!      [0.75, 1.25] x mean, a neighbour can cut the facet out beyond a gap
//!      of about 0.25). With tethers, the bond pairs that end at the tether
//!      length are 3.5 % on 600 spheres, 1.3-1.8 % on 1,500-2,000 and 0.2 %
//!      on 5,000.
//!
//!      Why the compaction's tolerance and not a tighter one: the compacted
//!      state is an equilibrium only to [`FTOL_REL`]; minimising it further
//!      at the same radii lets unfinished rearrangements run (with 1e-2,
//!      about 10 % of the bond pairs open at once, some by 40 % of
//!      `R_i + R_j`), and each step costs ten times more iterations.
//!    * `uniform_shrink`: the radii shrink uniformly without re-equilibration
//!      until `mean(x)` over **all** bond pairs (gaps counted negative) is
//!      `<= target`. The scale is solved in closed form, `scale =
//!      mean(d_ij / (r0_i + r0_j)) / (1 - target)`, and stepped down by
//!      rounding steps until the mean is at or below the target, so it lands
//!      on the target to rounding. It keeps the spread of the compacted
//!      overlaps: at target 1.5e-4 on 5,000 spheres only 44 % of the bond
//!      pairs overlap, their mean `x` is 3.5e-3 and its standard deviation
//!      3.1e-3.
//!
//!    No relaxation is needed when the compacted packing is already at or
//!    below the target.
//! 4. **Scaling.** A similarity transform maps the packing onto the specimen
//!    box: the bounding box of the sphere surfaces is centred in the box and
//!    scaled to fit it along its tightest axis (coordination and relative
//!    interpenetration are unchanged; every centre lies inside the box).
//!
//! Determinism: forces are gathered per sphere over a neighbour list sorted by
//! index; global sums are taken over fixed chunks of [`CHUNK`] spheres and
//! added in chunk order. The result is bit-identical for any rayon thread count.

use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::error::GeometryError;
use crate::grid::Grid;
use crate::spec::{CoordinationOver, PackingSpec, Relaxation};

/// Packing fraction of the nominal spheres in the packing box (sets the box size).
pub const PHI_REF: f64 = 0.66;
/// Packing fraction at which the spheres are inserted.
pub const PHI_INSERT: f64 = 0.30;
/// Tries per sphere in the random sequential insertion.
pub const INSERT_ATTEMPTS: usize = 60;
/// Spheres per chunk of the deterministic reductions.
pub const CHUNK: usize = 1024;

/// Depth of the packing box's surface layer left out of the coordination
/// with [`CoordinationOver::Bulk`], in mean sphere diameters: the layers
/// nearer the walls are measured below the bulk's (module documentation).
pub const BULK_DEPTH: f64 = 1.5;
/// Target tolerance of the compaction search on the mean coordination.
pub const COORDINATION_TOL: f64 = 0.02;
/// FIRE parameters (Bitzek et al. 2006), in packing units (k = 1, m = 1, mean radius 1).
const DT0: f64 = 0.05;
const DT_MAX: f64 = 0.5;
const ALPHA0: f64 = 0.1;
const F_ALPHA: f64 = 0.99;
const F_INC: f64 = 1.1;
const F_DEC: f64 = 0.5;
const N_MIN: usize = 5;
/// Equilibrium of the compaction: largest residual force below this fraction
/// of the mean contact force.
pub const FTOL_REL: f64 = 0.1;
/// Equilibrium below jamming: largest residual force below this (k = 1, R = 1).
const FTOL_ABS: f64 = 1e-11;
/// Iteration cap of one minimisation.
const MAX_ITER: usize = 200_000;
/// Cap on the number of equilibria evaluated by each search.
const MAX_EVAL: usize = 80;
/// Verlet skin (packing units).
const SKIN: f64 = 0.5;

/// A packing in specimen units (m), the input of the tessellation.
#[derive(Clone, Debug, PartialEq)]
pub struct Packing {
    /// Sphere centres (m), inside the box.
    pub centre: Vec<glam::DVec3>,
    /// Sphere radii (m).
    pub radius: Vec<f64>,
    /// Contact pairs at the end of compaction (the bonds, docs/model.md section 1), `i < j`, sorted.
    pub bonds: Vec<[u32; 2]>,
    /// Lower corner of the box (m).
    pub box_min: DVec3,
    /// Upper corner of the box (m).
    pub box_max: DVec3,
    /// Mean coordination `2 bonds / N` over all spheres at the end of compaction.
    pub coordination: f64,
    /// The relative interpenetrations `(R_i + R_j - d_ij) / (R_i + R_j)` of
    /// the bonds at the end of relaxation.
    pub interpenetration: InterpenetrationStats,
    /// Porosity of the final sphere packing in the box (see [`porosity`]).
    pub porosity: f64,
    /// Mean sphere radius (m).
    pub mean_radius: f64,
    /// Damped-dynamics iterations spent in compaction.
    pub compaction_steps: usize,
    /// Relaxation steps: decompression steps (`dynamic`) or rounding steps
    /// (`uniform_shrink`, 0 or a few); see the module documentation.
    pub relaxation_steps: usize,
    /// Damped-dynamics iterations spent in the relaxation (0 for `uniform_shrink`).
    pub relaxation_iterations: usize,
    /// The equilibria evaluated by the compaction search, then the
    /// relaxation: one entry per decompression step (`dynamic`) or one for
    /// its end (`uniform_shrink`) (diagnostics).
    pub log: Vec<PackingStep>,
}

/// Statistics of the relative interpenetrations `x = (R_i + R_j - d_ij) /
/// (R_i + R_j)` of the bond pairs. The **contacts** are the bond pairs with
/// `x > 0`; a pair with a gap (`x <= 0`) is not interpenetrating.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InterpenetrationStats {
    /// Bond pairs.
    pub bonds: usize,
    /// Bond pairs in contact (`x > 0`).
    pub contacts: usize,
    /// Mean of `x` over the contacts (0 when there is none): the relaxation
    /// metric of docs/model.md section 1 ("over contacts").
    pub mean: f64,
    /// Standard deviation of `x` over the contacts (population, 0 when none).
    pub std: f64,
    /// 1 % quantile of `x` over the contacts (0 when none).
    pub p01: f64,
    /// Median of `x` over the contacts (0 when none).
    pub p50: f64,
    /// 99 % quantile of `x` over the contacts (0 when none).
    pub p99: f64,
    /// Largest `x` over the bonds (0 when there is no bond).
    pub max: f64,
    /// Mean of `x` over **all** bond pairs, gaps counted negative (the
    /// metric of the `uniform_shrink` relaxation).
    pub mean_bonds: f64,
    /// Smallest `x` over the bonds: minus the widest gap (0 when there is no bond).
    pub min_bonds: f64,
}

impl InterpenetrationStats {
    /// The statistics of the relative interpenetrations `x` (one per bond
    /// pair). Sums in slice order (deterministic); quantiles interpolate
    /// linearly between order statistics.
    pub fn of(x: &[f64]) -> Self {
        let mut c: Vec<f64> = x.iter().copied().filter(|&v| v > 0.0).collect();
        c.sort_unstable_by(f64::total_cmp);
        let mean = if c.is_empty() {
            0.0
        } else {
            c.iter().sum::<f64>() / c.len() as f64
        };
        let std = if c.is_empty() {
            0.0
        } else {
            (c.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / c.len() as f64).sqrt()
        };
        let q = |p: f64| quantile_sorted(&c, p);
        let fold = |init: f64, f: fn(f64, f64) -> f64| {
            if x.is_empty() {
                0.0
            } else {
                x.iter().copied().fold(init, f)
            }
        };
        Self {
            bonds: x.len(),
            contacts: c.len(),
            mean,
            std,
            p01: q(0.01),
            p50: q(0.5),
            p99: q(0.99),
            max: fold(f64::NEG_INFINITY, f64::max),
            mean_bonds: if x.is_empty() {
                0.0
            } else {
                x.iter().sum::<f64>() / x.len() as f64
            },
            min_bonds: fold(f64::INFINITY, f64::min),
        }
    }

    /// Fraction of the bond pairs in contact (1 when there is no bond).
    pub fn contact_fraction(&self) -> f64 {
        if self.bonds == 0 {
            1.0
        } else {
            self.contacts as f64 / self.bonds as f64
        }
    }
}

/// The `p` quantile (`0 <= p <= 1`) of sorted values, interpolated linearly
/// between order statistics (0 for an empty slice).
pub fn quantile_sorted(sorted: &[f64], p: f64) -> f64 {
    match sorted.len() {
        0 => 0.0,
        1 => sorted[0],
        n => {
            let t = p.clamp(0.0, 1.0) * (n - 1) as f64;
            let k = (t.floor() as usize).min(n - 2);
            let f = t - k as f64;
            sorted[k] + f * (sorted[k + 1] - sorted[k])
        }
    }
}

/// Stage of a [`PackingStep`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// An equilibrium of the compaction search (`value`: mean coordination).
    Compaction,
    /// A relaxation step. `dynamic`: the equilibrium after one decompression
    /// step (`value`: mean relative interpenetration over the contacts;
    /// `iterations`: FIRE iterations). `uniform_shrink`: its end (`value`:
    /// the mean over all bond pairs; `iterations`: rounding steps).
    Relaxation,
}

/// One entry of [`Packing::log`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PackingStep {
    /// Which stage.
    pub stage: Stage,
    /// Radius scale (packing units: nominal radii have mean 1).
    pub scale: f64,
    /// Coordination (compaction) or mean relative interpenetration
    /// (relaxation, see [`Stage::Relaxation`]).
    pub value: f64,
    /// Damped-dynamics iterations spent.
    pub iterations: usize,
}

/// Uniform `f64` in `[0, 1)` from the top 53 bits of the stream (independent
/// of `rand`'s distribution code, so a seed gives the same packing across
/// `rand` versions as long as ChaCha8 is unchanged).
#[inline]
fn unit(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

#[derive(Clone, Copy, Default)]
struct Partial {
    fv: f64,
    ff: f64,
    vv: f64,
    fmax2: f64,
    fsum: f64,
    contacts: u64,
    disp2: f64,
}

impl Partial {
    fn merge(self, o: Partial) -> Partial {
        Partial {
            fv: self.fv + o.fv,
            ff: self.ff + o.ff,
            vv: self.vv + o.vv,
            fmax2: self.fmax2.max(o.fmax2),
            fsum: self.fsum + o.fsum,
            contacts: self.contacts + o.contacts,
            disp2: self.disp2.max(o.disp2),
        }
    }
}

/// Result of one minimisation.
#[derive(Clone, Copy, Debug)]
struct MinResult {
    iterations: usize,
    /// Directed sphere-sphere contacts (twice the overlapping pairs).
    contacts: u64,
}

struct Sim {
    l: DVec3,
    r0: Vec<f64>,
    r0_max: f64,
    scale: f64,
    pos: Vec<DVec3>,
    vel: Vec<DVec3>,
    force: Vec<DVec3>,
    nl_start: Vec<u32>,
    nl: Vec<u32>,
    pos_build: Vec<DVec3>,
    scale_build: f64,
    /// Bond partners of each sphere (CSR, sorted), the tethers of the
    /// relaxation; empty (no tethers) in the compaction.
    tether_start: Vec<u32>,
    tether: Vec<u32>,
}

impl Sim {
    fn n(&self) -> usize {
        self.pos.len()
    }

    /// Rebuilds the Verlet list: for each sphere, the others within
    /// `scale (r0_i + r0_j) + SKIN`, sorted by index.
    fn rebuild(&mut self) {
        let h = 2.0 * self.scale * self.r0_max + SKIN;
        let (lo, hi) = self.pos.iter().fold((DVec3::ZERO, self.l), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
        let grid = Grid::build(&self.pos, lo, hi, h);
        let pos = &self.pos;
        let r0 = &self.r0;
        let scale = self.scale;
        // Per chunk of spheres: (row lengths, entries); concatenated in chunk order.
        let n = pos.len();
        let chunks: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let mut lens = Vec::with_capacity(CHUNK);
                let mut out = Vec::with_capacity(CHUNK * 16);
                for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    let pi = pos[i];
                    let r0i = r0[i];
                    let start = out.len();
                    grid.for_each_near(grid.cell(pi), 1, |items| {
                        for &j in items {
                            let ju = j as usize;
                            let cut = scale * (r0i + r0[ju]) + SKIN;
                            if ju != i && (pi - pos[ju]).length_squared() < cut * cut {
                                out.push(j);
                            }
                        }
                    });
                    out[start..].sort_unstable();
                    lens.push((out.len() - start) as u32);
                }
                (lens, out)
            })
            .collect();
        self.nl_start.clear();
        self.nl.clear();
        self.nl_start.push(0);
        let mut acc = 0u32;
        for (lens, out) in &chunks {
            self.nl.extend_from_slice(out);
            for l in lens {
                acc += l;
                self.nl_start.push(acc);
            }
        }
        self.pos_build.clone_from(&self.pos);
        self.scale_build = self.scale;
    }

    /// Contact forces (gathered per sphere) and the reductions FIRE needs.
    fn forces(&mut self) -> Partial {
        let (pos, vel, r0, nl, nl_start, pos_build) = (
            &self.pos,
            &self.vel,
            &self.r0,
            &self.nl,
            &self.nl_start,
            &self.pos_build,
        );
        let (scale, l) = (self.scale, self.l);
        let (tether_start, tether) = (&self.tether_start, &self.tether);
        let partials: Vec<Partial> = self
            .force
            .par_chunks_mut(CHUNK)
            .enumerate()
            .map(|(c, fch)| {
                let mut p = Partial::default();
                for (k, fout) in fch.iter_mut().enumerate() {
                    let i = c * CHUNK + k;
                    let pi = pos[i];
                    let ri = scale * r0[i];
                    let mut f = DVec3::ZERO;
                    let r0i = r0[i];
                    let mut fsum = 0.0;
                    let mut contacts = 0u64;
                    for &j in &nl[nl_start[i] as usize..nl_start[i + 1] as usize] {
                        let j = j as usize;
                        let d = pi - pos[j];
                        let sr = scale * (r0i + r0[j]);
                        let dist2 = d.length_squared();
                        if dist2 == 0.0 {
                            // Coincident centres (never in practice): push apart along x, by index.
                            f.x += if i < j { sr } else { -sr };
                            continue;
                        }
                        // Branch-free: non-overlapping neighbours contribute
                        // zero (a skip of them ran 1.6x slower at 5,000 spheres:
                        // branch mispredictions).
                        let dist = dist2.sqrt();
                        let delta = (sr - dist).max(0.0);
                        f += d * (delta / dist);
                        fsum += delta;
                        contacts += (delta > 0.0) as u64;
                    }
                    // Tethers (relaxation only): a bond pair opened wider
                    // than TETHER_GAP (R_i + R_j) is pulled back, linearly.
                    if !tether_start.is_empty() {
                        for &j in &tether[tether_start[i] as usize..tether_start[i + 1] as usize] {
                            let j = j as usize;
                            let d = pi - pos[j];
                            let reach = scale * (r0i + r0[j]) * (1.0 + TETHER_GAP);
                            let dist2 = d.length_squared();
                            if dist2 > reach * reach {
                                let dist = dist2.sqrt();
                                f -= d * ((dist - reach) / dist);
                            }
                        }
                    }
                    p.fsum += fsum;
                    p.contacts += contacts;
                    for a in 0..3 {
                        let lo = ri - pi[a];
                        if lo > 0.0 {
                            f[a] += lo;
                        }
                        let hi = ri - (l[a] - pi[a]);
                        if hi > 0.0 {
                            f[a] -= hi;
                        }
                    }
                    let v = vel[i];
                    p.fv += f.dot(v);
                    p.ff += f.length_squared();
                    p.vv += v.length_squared();
                    p.fmax2 = p.fmax2.max(f.length_squared());
                    p.disp2 = p.disp2.max((pi - pos_build[i]).length_squared());
                    *fout = f;
                }
                p
            })
            .collect();
        partials
            .into_iter()
            .fold(Partial::default(), Partial::merge)
    }

    fn list_stale(&self, disp2: f64) -> bool {
        2.0 * disp2.sqrt() + 2.0 * (self.scale - self.scale_build).max(0.0) * self.r0_max >= SKIN
    }

    /// Minimises the contact energy at the current scale (FIRE), from the
    /// current positions, to the compaction tolerance [`FTOL_REL`].
    fn minimise(&mut self) -> MinResult {
        self.minimise_to(FTOL_REL)
    }

    /// Minimises the contact energy at the current scale (FIRE), from the
    /// current positions, until the largest residual force is below
    /// `ftol_rel` x the mean contact force.
    fn minimise_to(&mut self, ftol_rel: f64) -> MinResult {
        self.vel.iter_mut().for_each(|v| *v = DVec3::ZERO);
        let mut p = self.forces();
        if self.list_stale(p.disp2) {
            self.rebuild();
            p = self.forces();
        }
        let mut dt = DT0;
        let mut alpha = ALPHA0;
        let mut npos = 0usize;
        let mut it = 0usize;
        loop {
            let fbar = if p.contacts > 0 {
                p.fsum / p.contacts as f64
            } else {
                0.0
            };
            let tol = (ftol_rel * fbar).max(FTOL_ABS);
            if p.fmax2 <= tol * tol || it >= MAX_ITER {
                break;
            }
            let (keep, mix) = if p.fv > 0.0 {
                let c = if p.ff > 0.0 {
                    alpha * (p.vv / p.ff).sqrt()
                } else {
                    0.0
                };
                let keep = 1.0 - alpha;
                if npos > N_MIN {
                    dt = (dt * F_INC).min(DT_MAX);
                    alpha *= F_ALPHA;
                }
                npos += 1;
                (keep, c)
            } else {
                dt *= F_DEC;
                alpha = ALPHA0;
                npos = 0;
                (0.0, 0.0)
            };
            let (vel, pos, force) = (&mut self.vel, &mut self.pos, &self.force);
            vel.par_chunks_mut(CHUNK)
                .zip(pos.par_chunks_mut(CHUNK))
                .zip(force.par_chunks(CHUNK))
                .for_each(|((vc, xc), fc)| {
                    for ((v, x), f) in vc.iter_mut().zip(xc.iter_mut()).zip(fc) {
                        let mut w = *v * keep + *f * mix;
                        w += *f * dt;
                        *v = w;
                        *x += w * dt;
                    }
                });
            it += 1;
            p = self.forces();
            if self.list_stale(p.disp2) {
                self.rebuild();
                p = self.forces();
            }
        }
        MinResult {
            iterations: it,
            contacts: p.contacts,
        }
    }

    fn coordination(&self, r: &MinResult) -> f64 {
        r.contacts as f64 / self.n() as f64
    }

    /// The bulk spheres ([`CoordinationOver::Bulk`]): those whose centre
    /// lies [`BULK_DEPTH`] mean diameters (`2 scale`, the nominal mean
    /// radius being 1) or more from every wall.
    fn bulk(&self) -> Vec<bool> {
        let depth = BULK_DEPTH * 2.0 * self.scale;
        let l = self.l;
        (self.pos.iter())
            .map(|p| p.min(l - *p).min_element() >= depth)
            .collect()
    }

    /// Mean number of overlapping neighbours of the `counted` spheres (any
    /// neighbour counts), or `None` when none is counted.
    fn coordination_of(&self, counted: &[bool]) -> Option<f64> {
        let (mut pairs, mut spheres) = (0usize, 0usize);
        for i in (0..self.n()).filter(|&i| counted[i]) {
            spheres += 1;
            let nl = &self.nl[self.nl_start[i] as usize..self.nl_start[i + 1] as usize];
            pairs += nl.iter().filter(|&&j| self.overlap(i, j as usize)).count();
        }
        (spheres > 0).then(|| pairs as f64 / spheres as f64)
    }

    fn overlap(&self, i: usize, j: usize) -> bool {
        let sr = self.scale * (self.r0[i] + self.r0[j]);
        (self.pos[i] - self.pos[j]).length_squared() < sr * sr
    }

    /// The overlapping pairs `i < j`, sorted.
    fn contact_pairs(&self) -> Vec<[u32; 2]> {
        let mut out = Vec::new();
        for i in 0..self.n() {
            for &j in &self.nl[self.nl_start[i] as usize..self.nl_start[i + 1] as usize] {
                let j = j as usize;
                if j > i && self.overlap(i, j) {
                    out.push([i as u32, j as u32]);
                }
            }
        }
        out
    }

    /// Mean and max of `(R_i + R_j - d_ij) / (R_i + R_j)` over `bonds` (fixed-chunk sums).
    fn interpenetration(&self, bonds: &[[u32; 2]]) -> (f64, f64) {
        if bonds.is_empty() {
            return (0.0, 0.0);
        }
        let parts: Vec<(f64, f64)> = bonds
            .par_chunks(CHUNK)
            .map(|ch| {
                let mut s = 0.0;
                let mut m = f64::NEG_INFINITY;
                for &[i, j] in ch {
                    let (i, j) = (i as usize, j as usize);
                    let sr = self.scale * (self.r0[i] + self.r0[j]);
                    let x = (sr - (self.pos[i] - self.pos[j]).length()) / sr;
                    s += x;
                    m = m.max(x);
                }
                (s, m)
            })
            .collect();
        let (s, m) = parts
            .into_iter()
            .fold((0.0, f64::NEG_INFINITY), |a, b| (a.0 + b.0, a.1.max(b.1)));
        (s / bonds.len() as f64, m)
    }

    /// `(R_i + R_j - d_ij) / (R_i + R_j)` of each bond, in bond order.
    fn bond_overlaps(&self, bonds: &[[u32; 2]]) -> Vec<f64> {
        let mut out = vec![0.0; bonds.len()];
        out.par_chunks_mut(CHUNK)
            .zip(bonds.par_chunks(CHUNK))
            .for_each(|(o, b)| {
                for (x, &[i, j]) in o.iter_mut().zip(b) {
                    let (i, j) = (i as usize, j as usize);
                    let sr = self.scale * (self.r0[i] + self.r0[j]);
                    *x = (sr - (self.pos[i] - self.pos[j]).length()) / sr;
                }
            });
        out
    }

    /// `mean(d_ij / (r0_i + r0_j))` over `bonds` (fixed-chunk sums).
    fn mean_distance_ratio(&self, bonds: &[[u32; 2]]) -> f64 {
        let parts: Vec<f64> = bonds
            .par_chunks(CHUNK)
            .map(|ch| {
                ch.iter()
                    .map(|&[i, j]| {
                        let (i, j) = (i as usize, j as usize);
                        (self.pos[i] - self.pos[j]).length() / (self.r0[i] + self.r0[j])
                    })
                    .sum::<f64>()
            })
            .collect();
        parts.iter().sum::<f64>() / bonds.len().max(1) as f64
    }

    /// Largest relative overlap `(R_i + R_j - d) / (R_i + R_j)` over all
    /// sphere pairs (0 when none overlaps), from the neighbour list.
    fn max_overlap(&self) -> f64 {
        (0..self.n().div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let mut m = 0.0f64;
                for i in c * CHUNK..((c + 1) * CHUNK).min(self.n()) {
                    for &j in &self.nl[self.nl_start[i] as usize..self.nl_start[i + 1] as usize] {
                        let j = j as usize;
                        let sr = self.scale * (self.r0[i] + self.r0[j]);
                        m = m.max((sr - (self.pos[i] - self.pos[j]).length()) / sr);
                    }
                }
                m
            })
            .reduce(|| 0.0, f64::max)
    }

    /// Makes the bond pairs tethers (see [`TETHER_GAP`]).
    fn set_tethers(&mut self, bonds: &[[u32; 2]]) {
        let n = self.n();
        let mut count = vec![0u32; n + 1];
        for &[i, j] in bonds {
            count[i as usize + 1] += 1;
            count[j as usize + 1] += 1;
        }
        for k in 0..n {
            count[k + 1] += count[k];
        }
        let mut fill = count.clone();
        let mut tether = vec![0u32; 2 * bonds.len()];
        // Bonds are sorted by (i, j), i < j: rows come out sorted when the
        // lower partners are written first.
        for &[i, j] in bonds {
            tether[fill[j as usize] as usize] = i;
            fill[j as usize] += 1;
        }
        for &[i, j] in bonds {
            tether[fill[i as usize] as usize] = j;
            fill[i as usize] += 1;
        }
        self.tether_start = count;
        self.tether = tether;
    }

    fn set_scale(&mut self, s: f64) {
        self.scale = s;
    }
}

/// Search of the radius scale for an equilibrium whose measured value (an
/// increasing function of the scale: coordination, interpenetration) equals
/// `goal`: bracketing with regula falsi (clamped to the inner 80 % of the
/// bracket); outside a bracket, damped secant steps (or `first_step` relative
/// steps) toward the goal.
struct ScaleSearch {
    goal: f64,
    first_step: f64,
    damping: f64,
    max_step: f64,
    lo: Option<(f64, f64)>,
    hi: Option<(f64, f64)>,
    prev: Option<(f64, f64)>,
}

impl ScaleSearch {
    fn new(goal: f64, first_step: f64, damping: f64, max_step: f64) -> Self {
        Self {
            goal,
            first_step,
            damping,
            max_step,
            lo: None,
            hi: None,
            prev: None,
        }
    }

    /// Records the value `v` measured at scale `s`; returns the next scale.
    fn next(&mut self, s: f64, v: f64) -> f64 {
        let last = self.prev.replace((s, v));
        if v < self.goal {
            self.lo = Some((s, v));
        } else {
            self.hi = Some((s, v));
        }
        if let (Some((sl, vl)), Some((sh, vh))) = (self.lo, self.hi) {
            let t = ((self.goal - vl) / (vh - vl)).clamp(0.1, 0.9);
            return sl + t * (sh - sl);
        }
        // One-sided: secant through the last two points when it slopes the
        // right way; on a plateau (or the wrong slope) the step doubles.
        let mut step = self.first_step;
        if let Some((sp, vp)) = last {
            let prev_step = ((s - sp) / s).abs();
            let slope = (v - vp) / (s - sp);
            step = if slope.is_finite() && slope > 0.0 && v != vp {
                (self.damping * (v - self.goal).abs() / slope / s).max(0.5 * prev_step)
            } else {
                2.0 * prev_step
            };
        }
        let step = step.clamp(1e-7, self.max_step);
        if v < self.goal {
            s * (1.0 + step)
        } else {
            s * (1.0 - step)
        }
    }
}

/// Relaxation stop of a zero target (`dynamic`): the mean relative
/// interpenetration over the contacts at or below this (1/700 of the paper's
/// elastic limit strain 7.18e-5: a negligible prestrain).
pub const ZERO_INTERPENETRATION: f64 = 1e-7;
/// Widest gap a bond pair may open to in the `dynamic` relaxation, relative
/// to `R_i + R_j`: beyond it a tension-only linear spring (the contacts'
/// stiffness) pulls the pair back, so that every bond pair stays a
/// neighbour pair and keeps its radical facet (for spheres of radii in
/// [0.75, 1.25] x mean a facet can be cut out beyond a gap of about 0.25).
pub const TETHER_GAP: f64 = 0.1;
/// A zero target (`dynamic`): once the mean relative interpenetration over
/// the contacts is at or below this, the last step shrinks the radii by 1.5
/// times the largest relative overlap of any sphere pair, just past the
/// jamming point (the force network has unloaded self-similarly by then).
pub const ZERO_FINAL_STEP: f64 = 1e-4;
/// Equilibrium of each relaxation step: largest residual force below this
/// fraction of the mean contact force.
pub const RELAX_FTOL_REL: f64 = FTOL_REL;
/// A decompression step aims at this fraction of a non-zero target.
const RELAX_AIM: f64 = 0.9;
/// Largest decompression step: the radii shrink by at most this fraction of
/// the current mean interpenetration over the contacts.
pub const RELAX_STEP: f64 = 0.5;
/// Cap on the decompression steps of the `dynamic` relaxation.
pub const MAX_RELAX_STEPS: usize = 200;

/// The `dynamic` relaxation (module documentation, step 3): returns
/// (decompression steps, FIRE iterations).
fn relax_dynamic(
    sim: &mut Sim,
    bonds: &[[u32; 2]],
    target: f64,
    log: &mut Vec<PackingStep>,
) -> Result<(usize, usize), GeometryError> {
    let stop_at = if target > 0.0 {
        target
    } else {
        ZERO_INTERPENETRATION
    };
    let aim = RELAX_AIM * target;
    sim.set_tethers(bonds);
    let mut m = InterpenetrationStats::of(&sim.bond_overlaps(bonds)).mean;
    // d m / d(-ln scale), from the last step (about 0.55 in practice).
    let mut slope = 1.0;
    let mut steps = 0usize;
    let mut iterations = 0usize;
    while m > stop_at {
        if steps == MAX_RELAX_STEPS {
            return Err(GeometryError::Packing(format!(
                "relaxation did not reach the interpenetration target {target:e} in {MAX_RELAX_STEPS} steps (mean over contacts {m:.3e})"
            )));
        }
        let dln = if target < ZERO_INTERPENETRATION && m <= ZERO_FINAL_STEP {
            // Last step of a zero target: just past the jamming point.
            1.5 * sim.max_overlap()
        } else {
            ((m - aim) / slope).min(RELAX_STEP * m)
        }
        .clamp(1e-12, 0.02);
        sim.set_scale(sim.scale * (1.0 - dln));
        let r = sim.minimise_to(RELAX_FTOL_REL);
        iterations += r.iterations;
        steps += 1;
        let next = InterpenetrationStats::of(&sim.bond_overlaps(bonds)).mean;
        slope = ((m - next) / dln).clamp(0.25, 4.0);
        m = next;
        log.push(PackingStep {
            stage: Stage::Relaxation,
            scale: sim.scale,
            value: m,
            iterations: r.iterations,
        });
    }
    sim.tether_start.clear();
    sim.tether.clear();
    Ok((steps, iterations))
}

/// Random sequential insertion of spheres of radii `scale * r0` in `[0, l]`.
fn insert(r0: &[f64], scale: f64, l: DVec3, rng: &mut ChaCha8Rng) -> Vec<DVec3> {
    let r_max = r0.iter().cloned().fold(0.0, f64::max) * scale;
    let h = (2.0 * r_max).max(1e-9);
    let dims = [
        ((l.x / h).floor() as usize).max(1),
        ((l.y / h).floor() as usize).max(1),
        ((l.z / h).floor() as usize).max(1),
    ];
    let hv = DVec3::new(
        l.x / dims[0] as f64,
        l.y / dims[1] as f64,
        l.z / dims[2] as f64,
    );
    let mut cells: Vec<Vec<u32>> = vec![Vec::new(); dims[0] * dims[1] * dims[2]];
    let cell_of = |p: DVec3| {
        let q = p / hv;
        [
            (q.x.max(0.0) as usize).min(dims[0] - 1),
            (q.y.max(0.0) as usize).min(dims[1] - 1),
            (q.z.max(0.0) as usize).min(dims[2] - 1),
        ]
    };
    let idx = |c: [usize; 3]| (c[2] * dims[1] + c[1]) * dims[0] + c[0];
    let mut pos: Vec<DVec3> = Vec::with_capacity(r0.len());
    for (i, &ri0) in r0.iter().enumerate() {
        let ri = ri0 * scale;
        let mut chosen = DVec3::ZERO;
        for _ in 0..INSERT_ATTEMPTS {
            let mut p = DVec3::ZERO;
            for a in 0..3 {
                let span = (l[a] - 2.0 * ri).max(0.0);
                p[a] = (l[a] - span) * 0.5 + span * unit(rng);
            }
            chosen = p;
            let c = cell_of(p);
            let mut free = true;
            'outer: for z in c[2].saturating_sub(1)..=(c[2] + 1).min(dims[2] - 1) {
                for y in c[1].saturating_sub(1)..=(c[1] + 1).min(dims[1] - 1) {
                    for x in c[0].saturating_sub(1)..=(c[0] + 1).min(dims[0] - 1) {
                        for &j in &cells[idx([x, y, z])] {
                            let j = j as usize;
                            let sr = ri + r0[j] * scale;
                            if (p - pos[j]).length_squared() < sr * sr {
                                free = false;
                                break 'outer;
                            }
                        }
                    }
                }
            }
            if free {
                break;
            }
        }
        cells[idx(cell_of(chosen))].push(i as u32);
        pos.push(chosen);
    }
    pos
}

/// Interleaves the low 21 bits of x, y, z (Morton code).
pub(crate) fn morton(x: u32, y: u32, z: u32) -> u64 {
    fn spread(v: u32) -> u64 {
        let mut x = (v as u64) & 0x1f_ffff;
        x = (x | (x << 32)) & 0x1f00000000ffff;
        x = (x | (x << 16)) & 0x1f0000ff0000ff;
        x = (x | (x << 8)) & 0x100f00f00f00f00f;
        x = (x | (x << 4)) & 0x10c30c30c30c30c3;
        x = (x | (x << 2)) & 0x1249249249249249;
        x
    }
    spread(x) | (spread(y) << 1) | (spread(z) << 2)
}

/// The permutation sorting `points` (in `[lo, hi]`) along a Morton curve
/// (ties by index): `perm[new] = old`.
pub(crate) fn morton_order(points: &[DVec3], lo: DVec3, hi: DVec3) -> Vec<usize> {
    let ext = (hi - lo).max(DVec3::splat(1e-300));
    let q = |v: f64| ((v.clamp(0.0, 1.0) * 2_097_151.0) as u32).min(2_097_151);
    let mut keys: Vec<(u64, usize)> = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let u = (*p - lo) / ext;
            (morton(q(u.x), q(u.y), q(u.z)), i)
        })
        .collect();
    keys.sort_unstable();
    keys.into_iter().map(|(_, i)| i).collect()
}

/// Volume of the lens shared by two spheres of radii `a`, `b` at distance `d`.
pub(crate) fn lens_volume(a: f64, b: f64, d: f64) -> f64 {
    if d >= a + b {
        return 0.0;
    }
    let (small, large) = if a < b { (a, b) } else { (b, a) };
    if d <= large - small {
        return 4.0 / 3.0 * std::f64::consts::PI * small.powi(3);
    }
    std::f64::consts::PI * (a + b - d).powi(2) * (d * d + 2.0 * d * (a + b) - 3.0 * (a - b).powi(2))
        / (12.0 * d)
}

/// Porosity of a sphere packing in the box `[lo, hi]`: `1 - V_solid / V_box`
/// with `V_solid` = the sphere volumes inside the box (caps beyond the walls
/// cut off) minus one lens per overlapping pair in `pairs` (overlaps counted
/// once; triple overlaps, of order interpenetration^2, neglected).
pub fn porosity(centre: &[DVec3], radius: &[f64], pairs: &[[u32; 2]], lo: DVec3, hi: DVec3) -> f64 {
    use std::f64::consts::PI;
    let cap = |r: f64, t: f64| {
        // Volume of the part of a sphere of radius r beyond a plane at distance t from its centre.
        if t >= r {
            0.0
        } else {
            let h = r - t;
            PI * h * h * (3.0 * r - h) / 3.0
        }
    };
    let mut solid = 0.0;
    for (c, &r) in centre.iter().zip(radius) {
        let mut v = 4.0 / 3.0 * PI * r.powi(3);
        for a in 0..3 {
            v -= cap(r, c[a] - lo[a]);
            v -= cap(r, hi[a] - c[a]);
        }
        solid += v;
    }
    for &[i, j] in pairs {
        let (i, j) = (i as usize, j as usize);
        solid -= lens_volume(radius[i], radius[j], (centre[i] - centre[j]).length());
    }
    let vb = (hi - lo).x * (hi - lo).y * (hi - lo).z;
    1.0 - solid / vb
}

/// Packs `spec.elements` spheres in the box `[box_min, box_max]` (docs/model.md
/// section 1; method in the module documentation): insertion, compaction to the
/// target coordination, relaxation to the target interpenetration, then
/// the similarity transform onto the box. Deterministic for `spec.seed`,
/// independent of the rayon thread count.
pub fn pack(spec: &PackingSpec, box_min: DVec3, box_max: DVec3) -> Result<Packing, GeometryError> {
    let n = spec.elements;
    if n < 2 {
        return Err(GeometryError::Packing(format!(
            "need at least 2 spheres (got {n})"
        )));
    }
    let (mut sim, unit_scale) = inserted(spec, box_max - box_min);
    let mut log = Vec::new();
    let compaction_steps = compact(&mut sim, spec, &mut log)?;
    // Bonds: the overlapping pairs of the accepted state.
    let disp2 = sim.forces().disp2;
    if sim.list_stale(disp2) {
        sim.rebuild();
    }
    let bonds = sim.contact_pairs();
    let coordination = 2.0 * bonds.len() as f64 / n as f64;
    let (relaxation_steps, relaxation_iterations) = relax(&mut sim, spec, &bonds, &mut log)?;
    let stats = InterpenetrationStats::of(&sim.bond_overlaps(&bonds));
    let (centre, radius) = onto_box(&sim, unit_scale, box_min, box_max);
    let mean_radius = radius.iter().sum::<f64>() / n as f64;
    let contacts_now = sim_contact_pairs_scaled(&centre, &radius, &sim);
    let porosity = porosity(&centre, &radius, &contacts_now, box_min, box_max);
    Ok(Packing {
        centre,
        radius,
        bonds,
        box_min,
        box_max,
        coordination,
        interpenetration: stats,
        porosity,
        mean_radius,
        compaction_steps,
        relaxation_steps,
        relaxation_iterations,
        log,
    })
}

/// The spheres inserted at random (seeded) in a box of the specimen's
/// aspect ratio that holds the nominal spheres at `PHI_REF`, in Morton
/// order, and the scale of that box over the specimen's.
fn inserted(spec: &PackingSpec, size: DVec3) -> (Sim, f64) {
    let n = spec.elements;
    let s = spec.radius_spread;
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let r0_raw: Vec<f64> = (0..n).map(|_| 1.0 - s + 2.0 * s * unit(&mut rng)).collect();
    let mean_r3 = 1.0 + s * s;
    let v_box = n as f64 * 4.0 / 3.0 * std::f64::consts::PI * mean_r3 / PHI_REF;
    let unit_scale = (v_box / (size.x * size.y * size.z)).cbrt();
    let l = size * unit_scale;
    let ins_scale = (PHI_INSERT / PHI_REF).cbrt();
    let pos_raw = insert(&r0_raw, ins_scale, l, &mut rng);
    let perm = morton_order(&pos_raw, DVec3::ZERO, l);
    let pos: Vec<DVec3> = perm.iter().map(|&k| pos_raw[k]).collect();
    let r0: Vec<f64> = perm.iter().map(|&k| r0_raw[k]).collect();
    let r0_max = r0.iter().cloned().fold(0.0, f64::max);
    let mut sim = Sim {
        l,
        r0,
        r0_max,
        scale: 1.0,
        vel: vec![DVec3::ZERO; n],
        force: vec![DVec3::ZERO; n],
        pos,
        nl_start: Vec::new(),
        nl: Vec::new(),
        pos_build: Vec::new(),
        scale_build: 0.0,
        tether_start: Vec::new(),
        tether: Vec::new(),
    };
    sim.rebuild();
    (sim, unit_scale)
}

/// Compaction: searches the scale at which the coordination of the
/// equilibrium is the target; the closest state if none is within the
/// tolerance (refused beyond 0.1). Returns the minimiser's iterations.
fn compact(
    sim: &mut Sim,
    spec: &PackingSpec,
    log: &mut Vec<PackingStep>,
) -> Result<usize, GeometryError> {
    let n = spec.elements;
    let target_z = spec.coordination;
    let tol_z = COORDINATION_TOL.max(1.0 / n as f64);
    let mut compaction_steps = 0usize;
    let mut search = ScaleSearch::new(target_z, 0.004, 0.7, 0.008);
    let mut best: Option<(f64, f64, Vec<DVec3>)> = None;
    for _ in 0..MAX_EVAL {
        let r = sim.minimise();
        compaction_steps += r.iterations;
        let z = match spec.coordination_over {
            CoordinationOver::All => sim.coordination(&r),
            CoordinationOver::Bulk => bulk_coordination(sim, n)?,
        };
        log.push(PackingStep {
            stage: Stage::Compaction,
            scale: sim.scale,
            value: z,
            iterations: r.iterations,
        });
        let err = (z - target_z).abs();
        if best.as_ref().is_none_or(|b| err < (b.1 - target_z).abs()) {
            best = Some((sim.scale, z, sim.pos.clone()));
        }
        if err <= tol_z {
            return Ok(compaction_steps);
        }
        let next = search.next(sim.scale, z);
        sim.set_scale(next);
    }
    let (bs, bz, bpos) = best.expect("at least one evaluation");
    if (bz - target_z).abs() > 0.1 {
        return Err(GeometryError::Packing(format!(
            "mean coordination {target_z} not reached with {n} spheres: closest equilibrium has {bz:.4}"
        )));
    }
    sim.set_scale(bs);
    sim.pos = bpos;
    let r = sim.minimise();
    Ok(compaction_steps + r.iterations)
}

/// The mean coordination of the bulk spheres ([`CoordinationOver::Bulk`]);
/// refused when the box is too thin to hold any.
fn bulk_coordination(sim: &Sim, n: usize) -> Result<f64, GeometryError> {
    sim.coordination_of(&sim.bulk()).ok_or_else(|| {
        GeometryError::Packing(format!(
            "coordination over the bulk: no sphere of {n} lies {BULK_DEPTH} mean diameters \
                 from every wall of the packing box (too thin a box for so few spheres; use \
                 more spheres or coordination_over \"all\")"
        ))
    })
}

/// Relaxation to the target interpenetration (module documentation):
/// returns its steps and its damped-dynamics iterations.
fn relax(
    sim: &mut Sim,
    spec: &PackingSpec,
    bonds: &[[u32; 2]],
    log: &mut Vec<PackingStep>,
) -> Result<(usize, usize), GeometryError> {
    let target_m = spec.interpenetration;
    match spec.relaxation {
        Relaxation::UniformShrink => {
            // The radii shrink uniformly (by similarity, the walls move
            // outward and carry the centres along) until the mean relative
            // interpenetration of the bonds is <= target.
            let mut relaxation_steps = 0usize;
            let (m0, _) = sim.interpenetration(bonds);
            if m0 > target_m {
                // mean(1 - d / (s S0)) = target  <=>  s = mean(d / S0) / (1 - target).
                let mean_ratio = sim.mean_distance_ratio(bonds);
                let mut s_new = mean_ratio / (1.0 - target_m);
                sim.set_scale(s_new);
                // Rounding: step down until the mean is at or below the target.
                while sim.interpenetration(bonds).0 > target_m {
                    s_new *= 1.0 - 1e-15;
                    sim.set_scale(s_new);
                    relaxation_steps += 1;
                }
                log.push(PackingStep {
                    stage: Stage::Relaxation,
                    scale: sim.scale,
                    value: sim.interpenetration(bonds).0,
                    iterations: relaxation_steps,
                });
            }
            Ok((relaxation_steps, 0))
        }
        Relaxation::Dynamic => relax_dynamic(sim, bonds, target_m, log),
    }
}

/// Similarity transform onto the specimen box: the bounding box of the
/// sphere surfaces is centred in the box and scaled to fit it exactly
/// along its tightest axis (so every centre is inside the box). The
/// centres and radii there.
fn onto_box(sim: &Sim, unit_scale: f64, box_min: DVec3, box_max: DVec3) -> (Vec<DVec3>, Vec<f64>) {
    let (blo, bhi) = sim.pos.iter().zip(&sim.r0).fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), (p, r0)| {
            let r = DVec3::splat(r0 * sim.scale);
            (lo.min(*p - r), hi.max(*p + r))
        },
    );
    let lambda = (sim.l / (bhi - blo)).min_element();
    let c_bbox = (blo + bhi) * 0.5;
    let c_box = sim.l * 0.5;
    let f = 1.0 / unit_scale;
    let centre: Vec<DVec3> = sim
        .pos
        .iter()
        .map(|p| {
            let q = box_min + (c_box + (*p - c_bbox) * lambda) * f;
            q.clamp(box_min, box_max)
        })
        .collect();
    let radius: Vec<f64> = sim.r0.iter().map(|r| r * sim.scale * lambda * f).collect();
    (centre, radius)
}

/// Overlapping pairs of the final packing (for the porosity), from the neighbour list.
fn sim_contact_pairs_scaled(centre: &[DVec3], radius: &[f64], sim: &Sim) -> Vec<[u32; 2]> {
    let mut out = Vec::new();
    for i in 0..centre.len() {
        for &j in &sim.nl[sim.nl_start[i] as usize..sim.nl_start[i + 1] as usize] {
            let j = j as usize;
            if j > i {
                let sr = radius[i] + radius[j];
                if (centre[i] - centre[j]).length_squared() < sr * sr {
                    out.push([i as u32, j as u32]);
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morton_interleaves() {
        assert_eq!(morton(1, 0, 0), 1);
        assert_eq!(morton(0, 1, 0), 2);
        assert_eq!(morton(0, 0, 1), 4);
        assert_eq!(morton(3, 0, 0), 9);
    }

    #[test]
    fn lens_volume_limits() {
        assert_eq!(lens_volume(1.0, 1.0, 2.0), 0.0);
        let full = lens_volume(1.0, 2.0, 0.5);
        assert!((full - 4.0 / 3.0 * std::f64::consts::PI).abs() < 1e-12);
        // Equal spheres at d: V = pi (4r + d)(2r - d)^2 / 12.
        let d = 1.5;
        let v = lens_volume(1.0, 1.0, d);
        let expect = std::f64::consts::PI * (4.0 + d) * (2.0 - d) * (2.0 - d) / 12.0;
        assert!((v - expect).abs() < 1e-12);
    }
}
