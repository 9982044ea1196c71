//! A scene: the element and bond arrays the step loop works on, assembled from
//! a prepared specimen and what the case asks for.
//!
//! Which models are present is decided here, once: [`Components`] selects the
//! monomorphised bond pass, so an elastic scene carries no damage or closure
//! code in its loop. The case's options become the scene's own plain values
//! ([`Damping`], [`Platens`], [`SceneParams`]) at assembly
//! ([`Scene::assemble`], `assemble.rs`); the time step and the quasi-static
//! mass scaling are computed in `time_step.rs`.

mod assemble;
mod time_step;

pub use assemble::estimate_modulus;
pub use time_step::{contact_max_frequency, frequency_bound, max_frequency};

use dem_beam::{BeamSection, BondAnchors, ElementLoads};
use dem_closure::closure::{ClosureMoments, ClosureState};
use dem_damage::lanes::PastOnsetLaw;
use dem_damage::{MixedModeLaw, ModeIIStiffness, OnsetCriterion};
use glam::{DMat3, DQuat, DVec3};

use crate::contact::ContactScene;
use crate::pass::ELEMENT_CHUNK;

/// The words of every refusal of a bond whose law would snap back
/// (`model.damage.snap_back: refuse`), so that a caller can tell such a
/// refusal from others at the same paths (and retry with `cap_strength`).
pub const INVALID_LAW: &str = "an invalid law";

/// The models present in a scene (only what the case asks).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Components {
    /// Damaging beams (eq. 1-8).
    pub damage: bool,
    /// Crack closure (eq. 9-10); implies damage.
    pub closure: bool,
    /// Initial prestress (rest lengths from the packing, equilibration).
    pub prestress: bool,
    /// Contacts between unbonded cells ([`Scene::contact`]).
    pub contact: bool,
}

/// Role of an element in the loading (bit flags). The first four are the
/// specimen's element sets, with the bits of `ElementSets::codes`.
pub mod role {
    /// Bottom platen layer (held fixed).
    pub const BOTTOM: u8 = dem_geometry::SET_BOTTOM;
    /// Top platen layer (driven along y).
    pub const TOP: u8 = dem_geometry::SET_TOP;
    /// Lower gauge plane.
    pub const GAUGE_LOW: u8 = dem_geometry::SET_GAUGE_LOW;
    /// Upper gauge plane.
    pub const GAUGE_HIGH: u8 = dem_geometry::SET_GAUGE_HIGH;
    /// Layer along the x = min face (lateral strain).
    pub const SIDE_X_LOW: u8 = 16;
    /// Layer along the x = max face.
    pub const SIDE_X_HIGH: u8 = 32;
    /// Layer along the z = min face.
    pub const SIDE_Z_LOW: u8 = 64;
    /// Layer along the z = max face.
    pub const SIDE_Z_HIGH: u8 = 128;
    /// Platen element (either layer).
    pub const PLATEN: u8 = BOTTOM | TOP;
    /// The gauge sets and the coordinate each one measures, in the order of
    /// the element pass's sums: (lower, upper) pairs along y, x, z.
    pub const GAUGES: [(u8, usize); 6] = [
        (GAUGE_LOW, 1),
        (GAUGE_HIGH, 1),
        (SIDE_X_LOW, 0),
        (SIDE_X_HIGH, 0),
        (SIDE_Z_LOW, 2),
        (SIDE_Z_HIGH, 2),
    ];
}

/// Element state, structure of arrays (index = element id).
#[derive(Clone, Debug, Default)]
pub struct Elements {
    /// Centre of mass (m).
    pub position: Vec<DVec3>,
    /// Velocity (m/s), at full steps.
    pub velocity: Vec<DVec3>,
    /// Orientation, body (principal axes) to world.
    pub orientation: Vec<DQuat>,
    /// Rotation matrix of `orientation`, cached once per step for the bond pass.
    pub rotation: Vec<DMat3>,
    /// Angular momentum in the world frame (kg m^2/s).
    pub angular_momentum: Vec<DVec3>,
    /// Mass (kg).
    pub mass: Vec<f64>,
    /// Principal moments of inertia (kg m^2).
    pub inertia: Vec<DVec3>,
    /// `1 / mass` and `1 / inertia`, derived by [`Scene::from_parts`] (the
    /// hot loop multiplies).
    pub inv_mass: Vec<f64>,
    /// `1 / inertia`, component-wise.
    pub inv_inertia: Vec<DVec3>,
    /// Internal force of the bonds at the last evaluation (N).
    pub force: Vec<DVec3>,
    /// Internal torque of the bonds at the last evaluation (N m).
    pub torque: Vec<DVec3>,
    /// [`role`] flags.
    pub role: Vec<u8>,
    /// Position at the start of loading (m), for displacements.
    pub reference_position: Vec<DVec3>,
    /// Orientation at the start of loading, for rotations.
    pub reference_orientation: Vec<DQuat>,
}

impl Elements {
    /// Elements at rest at the given places, with no load.
    pub fn at_rest(
        position: Vec<DVec3>,
        orientation: Vec<DQuat>,
        mass: Vec<f64>,
        inertia: Vec<DVec3>,
        role: Vec<u8>,
    ) -> Self {
        let n = position.len();
        assert!(
            orientation.len() == n && mass.len() == n && inertia.len() == n && role.len() == n,
            "one entry per element in every array"
        );
        Elements {
            rotation: orientation.iter().map(|q| DMat3::from_quat(*q)).collect(),
            velocity: vec![DVec3::ZERO; n],
            angular_momentum: vec![DVec3::ZERO; n],
            force: vec![DVec3::ZERO; n],
            torque: vec![DVec3::ZERO; n],
            reference_position: position.clone(),
            reference_orientation: orientation.clone(),
            inv_mass: mass.iter().map(|m| 1.0 / m).collect(),
            inv_inertia: inertia.iter().map(|i| DVec3::ONE / *i).collect(),
            position,
            orientation,
            mass,
            inertia,
            role,
        }
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// True when there is no element.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
}

/// Constant data of one bond, read by the bond pass.
#[derive(Clone, Copy, Debug)]
pub struct BondConst {
    /// First element.
    pub i: u32,
    /// Second element.
    pub j: u32,
    /// Each end's body-frame view of the initial axis.
    pub anchors: BondAnchors,
    /// Young modulus of the intact beam (Pa): `E_mu`, times the bond's
    /// `material.stiff_bonds` factor.
    pub e: f64,
    /// Shear modulus of the intact beam (Pa).
    pub g: f64,
    /// Rest length `L0` (m; the prestress ramp moves it).
    pub l0: f64,
    /// `R_beam` (m).
    pub r_beam: f64,
    /// Area the closure force acts on (m^2, eq. 10): the shared facet
    /// `A_vorono` by default, `A_beam` with `model.closure.area: beam`.
    pub a_closure: f64,
}

impl BondConst {
    /// The bond from its intact `section`, circular of radius `r_beam`
    /// ([`BeamSection::circular`]): only `E`, `G` and `L0` are kept, `A`,
    /// `I` and `J` are rebuilt from `R_beam` where read ([`Self::section`]).
    /// Why: 24 bytes less per bond in the bond pass's largest stream, for
    /// five multiplications per bond (docs/performance.md at e75f3b4, "Bond records in
    /// 144 + 72 bytes").
    pub fn new(
        i: u32,
        j: u32,
        anchors: BondAnchors,
        section: &BeamSection,
        r_beam: f64,
        a_closure: f64,
    ) -> Self {
        let b = BondConst {
            i,
            j,
            anchors,
            e: section.e,
            g: section.g,
            l0: section.l0,
            r_beam,
            a_closure,
        };
        debug_assert_eq!(b.section(), *section, "a circular section of radius r_beam");
        b
    }

    /// The intact section with the current rest length
    /// ([`BeamSection::circular_with_g`]).
    #[inline(always)]
    pub fn section(&self) -> BeamSection {
        BeamSection::circular_with_g(self.e, self.g, self.r_beam, self.l0)
    }

    /// The section the closure acts with (eq. 9-10): [`Self::section`], its
    /// rest length replaced by the damage reference `l_ref` where there is
    /// one ([`Bonds::damage_reference`]), since the lips meet where the
    /// damage law's opening is 0.
    pub fn closure_section(&self, l_ref: Option<f64>) -> BeamSection {
        let mut section = self.section();
        section.l0 = l_ref.unwrap_or(self.l0);
        section
    }
}

/// Damage data of one bond (present only in damage scenes).
#[derive(Clone, Copy, Debug)]
pub struct BondLaw {
    /// The bond's mixed-mode law.
    pub law: MixedModeLaw,
    /// Its mode II* stiffnesses (eq. 5-6).
    pub mode_ii: ModeIIStiffness,
}

/// Mutable history of one bond, whole: what a checkpoint holds
/// ([`Bonds::states`]). The step loop keeps it in two parts, the
/// [`BondHistory`] it reads every step and the closure history it reads
/// only when the lips close, are closed or reopen.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BondState {
    /// Damage `D` in [0, 1].
    pub damage: f64,
    /// Largest normalised opening `delta_m / delta_em` reached so far (the
    /// history variable of the law; used to anticipate damage growth).
    pub kappa_max: f64,
    /// Crack-closure history.
    pub closure: ClosureState,
}

/// World-frame loads of one bond on its two elements, as the bond pass
/// stores them for the gather (72 bytes): the force `f1` on element 1
/// (`-f1` on element 2: action = reaction) and the torque on each,
/// indexed by the side of an adjacency entry (0: element 1, 1: element 2).
/// The gather applies the side's sign to `f1` (`f1 * -1.0` is `-f1` bit
/// for bit). 72 bytes, not the 96 of both sides stored whole: at 50k
/// elements this machine's bond pass is bound by memory traffic, and the
/// loads are most of what it writes (docs/performance.md at e75f3b4, "Bond records in
/// 144 + 72 bytes").
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BondLoads {
    /// Force on element 1 (N).
    pub f1: DVec3,
    /// Torque on element 1 and on element 2 about their centres (N m).
    pub torque: [DVec3; 2],
}

impl BondLoads {
    /// The loads of force `f1` on element 1 (`-f1` on element 2) and
    /// torques `t1`, `t2`.
    #[inline(always)]
    pub fn new(f1: DVec3, t1: DVec3, t2: DVec3) -> Self {
        BondLoads {
            f1,
            torque: [t1, t2],
        }
    }

    /// Force and torque on the element of `side` (0: element 1, 1: element 2).
    #[inline(always)]
    pub fn on_side(&self, side: usize) -> (DVec3, DVec3) {
        const SIGN: [f64; 2] = [1.0, -1.0];
        (self.f1 * SIGN[side], self.torque[side])
    }

    /// Adds `e` (e.g. a closure model's loads) to both sides.
    #[inline(always)]
    pub fn add(&mut self, e: &ElementLoads) {
        self.f1 += e.f1;
        self.torque[0] += e.t1;
        self.torque[1] += e.t2;
    }
}

/// The part of a bond's history the bond pass reads and writes every step
/// (24 bytes; the closure history, 56, stays in [`Bonds::closure`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BondHistory {
    /// Damage `D` in [0, 1].
    pub damage: f64,
    /// Largest normalised opening `delta_m / delta_em` reached so far.
    pub kappa_max: f64,
    /// Copy of the closure history's `closed` (the lips were closed at the
    /// last evaluation), so that a bond in tension with open lips, or an
    /// undamaged one whose lips stay as they were, is decided without
    /// reading its closure history.
    pub closed: bool,
}

/// All bonds: constants, laws, histories and the loads of the last pass.
/// What the bond pass reads for every bond and step (constants, onset
/// criteria, [`BondHistory`], loads) is kept apart from what it reads
/// only past onset or with closed lips (laws, closure histories): at 50k
/// elements the pass streams these arrays from memory.
#[derive(Clone, Debug, Default)]
pub struct Bonds {
    /// Constant data, one per bond.
    pub constant: Vec<BondConst>,
    /// Onset criteria (eq. 3) of the laws, one per bond in damage scenes,
    /// empty otherwise: `law[k].law.onset_criterion()`.
    pub onset: Vec<OnsetCriterion>,
    /// Laws, one per bond in damage scenes, empty otherwise. The bond
    /// pass reads their packed numbers ([`Bonds::packed_law`]) past onset,
    /// the laws themselves only for the rare inputs the lanes leave to the
    /// scalar law.
    pub law: Vec<BondLaw>,
    /// `PastOnsetLaw::new(&law[k].law, &law[k].mode_ii)`, one per bond in
    /// damage scenes: what the law reads past onset, packed.
    pub packed_law: Vec<PastOnsetLaw>,
    /// The length each bond's damage law measures `delta_I*` from, one per
    /// bond with `model.prestress.damage_from: packing`, empty otherwise
    /// (the beam's own rest length `BondConst::l0`).
    pub damage_reference: Vec<f64>,
    /// Damage and opening histories, one per bond.
    pub history: Vec<BondHistory>,
    /// Closure histories, one per bond (untouched without closure).
    pub closure: Vec<ClosureState>,
    /// Loads on both elements written by the last bond pass, one per bond,
    /// then one zero record: the padding entries of the [`Adjacency`]
    /// rows point at it. `pass::fused_step` writes only the cross bonds'
    /// ([`FusedLayout::cross`]); the others' stay in its per-thread buffers.
    pub loads: Vec<BondLoads>,
    /// The order of the bonds (see [`FusedLayout`]).
    pub layout: FusedLayout,
    /// The bond of the specimen each bond came from (`Specimen::bonds` index).
    pub source: Vec<u32>,
}

/// The bond order that lets `pass::fused_step` evaluate a chunk's bonds and
/// update its elements in one sweep, the bond loads never leaving the cache.
/// The elements are cut into fused chunks of [`chunk_elements`](Self::chunk_elements);
/// the bonds whose two elements lie in different chunks come first
/// (`0..cross`), then those within chunk 0, chunk 1, ... (`intra[c]..intra[c + 1]`),
/// each group in the specimen's order. At 50,000 elements about 16 % of the
/// bonds cross (1,024-element chunks).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct FusedLayout {
    /// Elements per fused chunk: a multiple of `pass::ELEMENT_CHUNK`.
    pub chunk_elements: usize,
    /// Bonds between two chunks: `0..cross`.
    pub cross: usize,
    /// Bonds within fused chunk `c`: `intra[c]..intra[c + 1]`; `intra[0] = cross`.
    pub intra: Vec<usize>,
}

impl FusedLayout {
    /// Fused chunks of at most 4 element chunks, and at least 16 fused
    /// chunks where the scene has that many element chunks, so that two
    /// threads share the work evenly.
    pub fn chunk_elements_for(n_elements: usize) -> usize {
        let element_chunks = n_elements.div_ceil(ELEMENT_CHUNK);
        (element_chunks / 16).clamp(1, 4) * ELEMENT_CHUNK
    }

    /// The layout of `constant` for `n_elements` elements and the order that
    /// makes it: `order[k]` is the bond now at `k`.
    fn of(n_elements: usize, constant: &[BondConst]) -> (Self, Vec<u32>) {
        let chunk_elements = Self::chunk_elements_for(n_elements);
        let chunks = n_elements.div_ceil(chunk_elements);
        // Group 0: the cross bonds; group c + 1: those within chunk c.
        let group = |b: &BondConst| {
            let (ci, cj) = (b.i as usize / chunk_elements, b.j as usize / chunk_elements);
            if ci == cj { ci + 1 } else { 0 }
        };
        let mut start = vec![0usize; chunks + 2];
        for b in constant {
            start[group(b) + 1] += 1;
        }
        for g in 0..=chunks {
            start[g + 1] += start[g];
        }
        let mut fill = start.clone();
        let mut order = vec![0u32; constant.len()];
        for (k, b) in constant.iter().enumerate() {
            let g = group(b);
            order[fill[g]] = k as u32;
            fill[g] += 1;
        }
        let layout = FusedLayout {
            chunk_elements,
            cross: start[1],
            intra: start[1..].to_vec(),
        };
        (layout, order)
    }

    /// Number of fused chunks.
    pub fn chunks(&self) -> usize {
        self.intra.len().saturating_sub(1)
    }
}

impl Bonds {
    /// The section the closure of bond `k` acts with (eq. 9-10): the
    /// beam's, its rest length replaced by the damage reference where there
    /// is one, since the lips meet where the damage law's opening is 0.
    pub fn closure_section(&self, k: usize) -> BeamSection {
        let l_ref = self.damage_reference.get(k).copied();
        self.constant[k].closure_section(l_ref)
    }

    /// The length bond `k`'s damage law measures its opening from: the
    /// damage reference where there is one, the rest length otherwise.
    pub fn reference_length(&self, k: usize) -> f64 {
        (self.damage_reference.get(k).copied()).unwrap_or(self.constant[k].l0)
    }

    /// The whole history of bond `k`.
    pub fn state(&self, k: usize) -> BondState {
        BondState {
            damage: self.history[k].damage,
            kappa_max: self.history[k].kappa_max,
            closure: self.closure[k],
        }
    }

    /// The whole histories of all bonds (a checkpoint's copy).
    pub fn states(&self) -> Vec<BondState> {
        (0..self.len()).map(|k| self.state(k)).collect()
    }

    /// Replaces every bond's history (one per bond).
    pub fn set_states(&mut self, states: &[BondState]) {
        assert_eq!(states.len(), self.len(), "one history per bond");
        self.history = states
            .iter()
            .map(|s| BondHistory {
                damage: s.damage,
                kappa_max: s.kappa_max,
                closed: s.closure.closed,
            })
            .collect();
        self.closure = states.iter().map(|s| s.closure).collect();
    }

    /// Number of bonds.
    pub fn len(&self) -> usize {
        self.constant.len()
    }

    /// True when there is no bond.
    pub fn is_empty(&self) -> bool {
        self.constant.is_empty()
    }
}

/// For each element, its bonds in a fixed order: `(bond << 1) | side`, side 0
/// = the bond's `i` end. Compressed rows: element `e` owns
/// `entries[start[e]..start[e + 1]]`, its `len[e]` bonds padded to a whole
/// number (at least [`Adjacency::MIN_GROUPS`]) of groups of
/// [`Adjacency::GROUP`] with entries of the zero record `loads[bonds]` of
/// [`Bonds::loads`] (see `pass::gather`). Gathering in this order makes the
/// summed loads independent of the thread count.
#[derive(Clone, Debug, Default)]
pub struct Adjacency {
    /// Row starts, `len = elements + 1`.
    pub start: Vec<u32>,
    /// Bonds per element (the row without its padding).
    pub len: Vec<u32>,
    /// Entries.
    pub entries: Vec<u32>,
}

impl Adjacency {
    /// Entries the gather sums per group.
    pub const GROUP: usize = 4;
    /// Groups per row at least: most elements have 5 to 8 bonds, so that
    /// most rows have the same two groups (the gather's loop count is then
    /// predictable).
    pub const MIN_GROUPS: usize = 2;

    pub(crate) fn build(n_elements: usize, constant: &[BondConst]) -> Self {
        let mut len = vec![0u32; n_elements];
        for b in constant {
            len[b.i as usize] += 1;
            len[b.j as usize] += 1;
        }
        let padded =
            |n: u32| (n as usize).div_ceil(Self::GROUP).max(Self::MIN_GROUPS) * Self::GROUP;
        let mut start = vec![0u32; n_elements + 1];
        for e in 0..n_elements {
            start[e + 1] = start[e] + padded(len[e]) as u32;
        }
        // Every entry the zero record's until a bond fills it.
        let zero = (constant.len() as u32) << 1;
        let mut entries = vec![zero; start[n_elements] as usize];
        let mut fill = start.clone();
        for (k, b) in constant.iter().enumerate() {
            for (side, e) in [(0u32, b.i), (1, b.j)] {
                entries[fill[e as usize] as usize] = ((k as u32) << 1) | side;
                fill[e as usize] += 1;
            }
        }
        Adjacency {
            start,
            len,
            entries,
        }
    }

    /// Bonds of element `e`.
    #[inline]
    pub fn of(&self, e: usize) -> &[u32] {
        let start = self.start[e] as usize;
        &self.entries[start..start + self.len[e] as usize]
    }

    /// The row of element `e` with its padding: whole groups of
    /// [`GROUP`](Self::GROUP) entries.
    #[inline]
    pub fn padded(&self, e: usize) -> &[u32] {
        &self.entries[self.start[e] as usize..self.start[e + 1] as usize]
    }
}

/// Damping of the element pass (docs/model.md section 6), from `solver.damping`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Damping {
    /// No damping: dynamics.
    None,
    /// Local (Cundall) damping: each force and torque component reduced by
    /// `coefficient |F|` against the velocity.
    Local {
        /// In [0, 1).
        coefficient: f64,
    },
    /// Viscous damping `F = -c m v`, `T = -c L` (`c` in 1/s: twice the
    /// case's `ratio` times the lowest axial mode's angular frequency).
    Viscous {
        /// Damping constant `c` (1/s).
        c: f64,
    },
}

/// Lateral and rotational freedom of the platen elements (`loading.platens`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Platens {
    /// Lateral translation and rotation held.
    Glued,
    /// Free to slide laterally and rotate; only y is imposed.
    Sliding,
    /// No platens: the platen layers are free elements.
    None,
}

/// Global parameters of the scene.
#[derive(Clone, Debug)]
pub struct SceneParams {
    /// Models present.
    pub components: Components,
    /// Closure measure.
    pub closure_moments: ClosureMoments,
    /// Crack-lip friction coefficient of the closure, if any.
    pub closure_friction: Option<f64>,
    /// Eq. 6 with the rotation-invariant norms (true) or the printed component sums.
    pub eq6_norm: bool,
    /// Bonds whose onset opening was capped (`SnapBack::CapStrength`).
    pub capped_bonds: usize,
    /// Damping.
    pub damping: Damping,
    /// Platen freedom.
    pub platens: Platens,
    /// Net section area (m^2) for the stress.
    pub net_section_area: f64,
    /// Gauge length (m) for the strain.
    pub gauge_length: f64,
    /// Specimen height along y (m).
    pub height: f64,
    /// Time step (s).
    pub dt: f64,
    /// Time for a wave to cross the specimen height (s), from the estimated
    /// macroscopic modulus.
    pub transit_time: f64,
    /// Total mass after mass scaling over the true mass (1: none).
    pub mass_scaling: f64,
    /// Largest mass factor of one element (1: none).
    pub max_mass_factor: f64,
    /// Elements whose mass factor was capped at `quasi_static.max_mass_factor`.
    pub mass_capped_elements: usize,
    /// Criticality at which a bond counts as critical (`BondStats::critical_bonds`).
    pub critical: f64,
}

/// A scene, ready to step.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Element state.
    pub elements: Elements,
    /// Bonds.
    pub bonds: Bonds,
    /// Element -> bonds.
    pub adjacency: Adjacency,
    /// Global parameters.
    pub params: SceneParams,
    /// Contacts (`model.contact`); `None`: no contact work in the step loop.
    pub contact: Option<ContactScene>,
    /// Conditions, rigid bodies and gravity of the scene
    /// (`loading.conditions`, `loading.bodies`, `loading.gravity`); `None`:
    /// the platens only.
    pub fixtures: Option<crate::fixture::Fixtures>,
}

impl Scene {
    /// A scene from its parts (tests build small scenes this way): the
    /// adjacency, fresh bond histories and zero loads are made here, and the
    /// bonds put in the order of the [`FusedLayout`] (`Bonds::source` says
    /// where each came from; a scene of at most `pass::ELEMENT_CHUNK`
    /// elements keeps the given order).
    pub fn from_parts(
        mut elements: Elements,
        constant: Vec<BondConst>,
        law: Vec<BondLaw>,
        params: SceneParams,
    ) -> Scene {
        elements.inv_mass = elements.mass.iter().map(|m| 1.0 / m).collect();
        elements.inv_inertia = elements.inertia.iter().map(|i| DVec3::ONE / *i).collect();
        let nb = constant.len();
        let laws = if params.components.damage { nb } else { 0 };
        assert_eq!(law.len(), laws, "damage scenes carry one law per bond");
        let (layout, source) = FusedLayout::of(elements.len(), &constant);
        // In place: a reordered copy would hold the two largest arrays
        // twice for a moment (+36 MiB on the stepping peak at 50,000
        // elements).
        let (mut constant, mut law) = (constant, law);
        permute(&mut constant, &source);
        if !law.is_empty() {
            permute(&mut law, &source);
        }
        let adjacency = Adjacency::build(elements.len(), &constant);
        Scene {
            bonds: Bonds {
                history: vec![BondHistory::default(); nb],
                closure: vec![ClosureState::default(); nb],
                loads: vec![BondLoads::default(); nb + 1],
                onset: law.iter().map(|l| l.law.onset_criterion()).collect(),
                packed_law: law
                    .iter()
                    .map(|l| PastOnsetLaw::new(&l.law, &l.mode_ii))
                    .collect(),
                constant,
                law,
                damage_reference: Vec::new(),
                layout,
                source,
            },
            elements,
            adjacency,
            params,
            contact: None,
            fixtures: None,
        }
    }
}

/// Puts `v[order[k]]` at `k` for every `k`, in place (`order` a
/// permutation), following each cycle of the permutation once.
fn permute<T>(v: &mut [T], order: &[u32]) {
    let mut done = vec![false; v.len()];
    for start in 0..v.len() {
        let mut k = start;
        while !done[k] {
            done[k] = true;
            let from = order[k] as usize;
            if from == start {
                break;
            }
            v.swap(k, from);
            k = from;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bond_records_keep_their_sizes() {
        // The bond pass streams these at every step: a field added here
        // costs every bond-step (`git show e75f3b4:docs/performance.md`, "Bond
        // records in 144 + 72 bytes").
        assert_eq!(std::mem::size_of::<BondConst>(), 144);
        assert_eq!(std::mem::size_of::<BondLoads>(), 72);
        assert_eq!(std::mem::size_of::<BondHistory>(), 24);
    }

    #[test]
    fn side_loads_are_action_and_reaction_bit_for_bit() {
        let (f1, t1, t2) = (DVec3::new(1.5, -0.0, 0.0), DVec3::X, DVec3::NEG_Y);
        let mut b = BondLoads::new(f1, t1, t2);
        let bits = |v: DVec3| v.to_array().map(f64::to_bits);
        assert_eq!(b.on_side(0), (f1, t1));
        // -f1 exactly, the signs of the zeros included.
        assert_eq!(bits(b.on_side(1).0), bits(-f1));
        assert_eq!(b.on_side(1).1, t2);
        let e = ElementLoads {
            f1: DVec3::new(0.25, 1e-300, -0.0),
            t1: DVec3::Z,
            f2: DVec3::new(-0.25, -1e-300, 0.0),
            t2: DVec3::Y,
        };
        b.add(&e);
        // The reaction is -f1 after a closure load too, bit for bit, the
        // sign of a zero sum included (0.0 + -0.0 = 0.0 here, so -0.0 on
        // side 1; storing -f1 and adding -e.f1 would give +0.0).
        assert_eq!(bits(b.on_side(1).0), bits(-(f1 + e.f1)));
        assert_eq!(b.on_side(1).0.z.to_bits(), (-0.0f64).to_bits());
        assert_eq!(b.on_side(1).1, t2 + e.t2);
    }

    /// Bonds between pseudo-random pairs of `n` elements, some within a
    /// fused chunk, most across.
    fn bonds(n: usize, count: usize) -> Vec<BondConst> {
        let section = BeamSection::circular(1e9, 0.2, 1e-3, 1e-2);
        let anchors = BondAnchors::new(DVec3::ZERO, DQuat::IDENTITY, DVec3::X, DQuat::IDENTITY);
        let mut h = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            h ^= h << 13;
            h ^= h >> 7;
            h ^= h << 17;
            (h % n as u64) as u32
        };
        (0..count)
            .map(|_| {
                let (a, b) = (next(), next());
                // Every fourth bond a near neighbour (the same chunk, mostly).
                let b = if a % 4 == 0 {
                    (a + 1).min(n as u32 - 1)
                } else {
                    b
                };
                BondConst::new(a.min(b), a.max(b), anchors, &section, 1e-3, 1e-6)
            })
            .collect()
    }

    #[test]
    fn the_fused_layout_groups_every_bond_once_in_the_given_order() {
        for n in [100, 3000, 20_000] {
            let constant = bonds(n, 3 * n);
            let (layout, order) = FusedLayout::of(n, &constant);
            let size = layout.chunk_elements;
            assert_eq!(size, FusedLayout::chunk_elements_for(n));
            assert_eq!(layout.chunks(), n.div_ceil(size));
            let mut seen = vec![false; constant.len()];
            for &k in &order {
                assert!(!seen[k as usize], "bond {k} twice");
                seen[k as usize] = true;
            }
            assert!(seen.iter().all(|&s| s));
            assert_eq!(layout.intra[0], layout.cross);
            assert_eq!(*layout.intra.last().unwrap(), constant.len());
            let chunk = |e: u32| e as usize / size;
            let cross = &order[..layout.cross];
            assert!(cross.iter().all(|&k| {
                let b = &constant[k as usize];
                chunk(b.i) != chunk(b.j)
            }));
            assert!(cross.is_sorted(), "cross bonds in the given order");
            for c in 0..layout.chunks() {
                let own = &order[layout.intra[c]..layout.intra[c + 1]];
                assert!(own.iter().all(|&k| {
                    let b = &constant[k as usize];
                    chunk(b.i) == c && chunk(b.j) == c
                }));
                assert!(own.is_sorted(), "chunk {c}'s bonds in the given order");
            }
            if n > ELEMENT_CHUNK {
                assert!(layout.cross > 0 && layout.cross < constant.len());
            } else {
                assert_eq!(layout.cross, 0, "one chunk: nothing crosses");
            }
        }
    }

    #[test]
    fn permute_in_place_is_the_reordered_copy() {
        let n = 1000u32;
        // A permutation of several cycles and fixed points.
        let order: Vec<u32> = (0..n).map(|k| (k * 7 + 3) % n).collect();
        let mut v: Vec<u64> = (0..n as u64).map(|x| x * x + 1).collect();
        let copy: Vec<u64> = order.iter().map(|&k| v[k as usize]).collect();
        permute(&mut v, &order);
        assert_eq!(v, copy);
        let identity: Vec<u32> = (0..n).collect();
        permute(&mut v, &identity);
        assert_eq!(v, copy);
    }
}
