//! What a case asks of the solver: material, models, numerics, loading path.
//!
//! These are the `material`, `model`, `solver` and `loading` objects of a case
//! file (serde, unknown fields refused, JSON Schema by schemars). Each has a
//! `validate` that returns every physical problem with its JSON path; a
//! validated configuration never makes the solver panic.

use dem_geometry::InputError;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Lattice (beam) material, paper Table 2.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// Density of the material (kg/m^3); element mass = density x cell volume.
    #[serde(default = "default_density")]
    pub density: f64,
    /// Young modulus of the beams, `E_mu` (Pa). Paper: 182.29e9.
    pub e_mu: f64,
    /// Poisson ratio of the beams, `nu_mu` (shear modulus `G = E / (2 (1 + nu))`). Paper: 0.3.
    pub nu_mu: f64,
    /// Beam radius ratio, `r_mu`: `R_beam = r_mu (R_i + R_j) / 2`. Paper: 0.6.
    pub r_mu: f64,
    /// A subset of bonds with a larger Young modulus, for stability studies
    /// (absent: every bond has `e_mu`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiff_bonds: Option<StiffBondsSpec>,
}

fn default_density() -> f64 {
    2400.0
}

/// Some bonds much stiffer than their neighbours (issue 5, check 6e): the
/// Young modulus of `round(fraction x bonds)` bonds (at least one), chosen
/// from `seed`, is `factor x e_mu`.
///
/// The factor scales `E` only: the shear modulus follows through `nu_mu`
/// (`G = factor E / (2 (1 + nu_mu))`), the section (`R_beam`, hence `A`, `I`,
/// `J`) is unchanged, so all six stiffnesses of the beam grow by `factor`. The
/// damage law of such a bond sees the same `E0 = factor e_mu` (`K_I = E0/L0`,
/// `K_shear`, `K_bending`, `K_torsion` grow by `factor`) with `G_fI` and
/// `eps_eI` unchanged: its strength grows by `factor`, its fracture energy
/// does not, so it may snap back (`2 G <= K delta_e^2`), which
/// `model.damage.snap_back` decides (refuse, or cap its strength). Closure
/// (eq. 9-10) scales with the bond's `E0` too. The time step sees the
/// stiffer bonds (scene frequency bound). Contacts between unbonded cells
/// and the estimate of the macroscopic modulus (viscous damping, wave
/// transit time) keep `e_mu`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct StiffBondsSpec {
    /// Fraction of the bonds made stiffer, in (0, 1].
    pub fraction: f64,
    /// Factor on `e_mu` of those bonds (finite, > 0; < 1 makes them softer).
    pub factor: f64,
    /// Seed of the ChaCha8 stream that chooses them (default 0).
    #[serde(default)]
    pub seed: u64,
}

impl StiffBondsSpec {
    /// How many of `bonds` bonds are made stiffer: `round(fraction x bonds)`,
    /// at least one (and at most `bonds`).
    pub fn count(&self, bonds: usize) -> usize {
        ((self.fraction * bonds as f64).round() as usize)
            .max(1)
            .min(bonds)
    }

    /// Per bond, the factor on `e_mu` (1 or `factor`): the bonds are chosen
    /// by [`dem_geometry::edit::choose`], so deterministically from `seed`.
    pub fn factors(&self, bonds: usize) -> Vec<f64> {
        let mut f = vec![1.0; bonds];
        for k in dem_geometry::edit::choose(bonds, self.count(bonds), self.seed) {
            f[k] = self.factor;
        }
        f
    }
}

/// Which area ratio turns `G_fI` into the bond's `G_I` (paper eq. 4, docs/model.md section 3).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum AreaRatioSpec {
    /// `G_I = (A_vorono / A_beam) G_fI`: energy-consistent (default).
    #[default]
    VoronoiOverBeam,
    /// `G_I = (A_beam / A_vorono) G_fI`: as printed in the paper.
    BeamOverVoronoi,
}

/// Multipliers of the default mode II* stiffnesses (paper eq. 5-6):
/// `K_shear = shear E0/L0`, `K_bending = bending E0/L0`, `K_torsion = torsion G0/L0`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ModeIIStiffnessSpec {
    /// Factor on `E0 / L0` for shear.
    #[serde(default = "one")]
    pub shear: f64,
    /// Factor on `E0 / L0` for bending.
    #[serde(default = "one")]
    pub bending: f64,
    /// Factor on `G0 / L0` for torsion.
    #[serde(default = "one")]
    pub torsion: f64,
}

impl Default for ModeIIStiffnessSpec {
    fn default() -> Self {
        Self {
            shear: 1.0,
            bending: 1.0,
            torsion: 1.0,
        }
    }
}

fn one() -> f64 {
    1.0
}

/// How eq. 6 measures the shear and bending of a beam.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Eq6MagnitudesSpec {
    /// `sqrt(F_y^2 + F_z^2)` and the end-moment magnitudes: independent of
    /// the arbitrary orientation of the chord frame about the axis (default).
    #[default]
    Norm,
    /// `|F_y| + |F_z|`, `|T_y| + |T_z|` as printed: depends on that orientation.
    ComponentSum,
}

/// A bond whose pure mode would snap back (`2 G <= K delta_e^2`: fracture
/// energy not above the elastic energy at onset), e.g. a long bond with a
/// small Voronoi facet in a coarse packing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum SnapBackSpec {
    /// Refuse the case before the run, naming the bond (default).
    #[default]
    Refuse,
    /// Lower that bond's onset opening to `sqrt(G/K)`, keeping its fracture
    /// energy; the number of such bonds is reported.
    CapStrength,
}

/// The damaging beam (paper eq. 1-8, Table 3). Absent: the beams stay elastic
/// and no damage law is evaluated.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DamageSpec {
    /// Mode I fracture energy `G_fI` (J/m^2). Paper: 101.
    pub g_fi: f64,
    /// Elastic limit strain in mode I*, `eps_eI`. Paper: 7.18e-5.
    pub eps_ei: f64,
    /// Mode II* factor `alpha`: `delta_eII = alpha delta_eI`, `G_II = alpha G_I`. Paper: 8.
    pub alpha: f64,
    /// Area ratio of eq. 4.
    #[serde(default)]
    pub area_ratio: AreaRatioSpec,
    /// Mode II* stiffness factors of eq. 5-6.
    #[serde(default)]
    pub mode_ii_stiffness: ModeIIStiffnessSpec,
    /// Shear and bending magnitudes of eq. 6.
    #[serde(default)]
    pub eq6_magnitudes: Eq6MagnitudesSpec,
    /// Bonds whose law would snap back.
    #[serde(default)]
    pub snap_back: SnapBackSpec,
    /// The largest share of the bonds whose strength `snap_back:
    /// cap_strength` may cap, in [0, 1]: beyond it the case is refused
    /// before the run (the lattice would not be the one the law describes).
    /// Known only once the specimen exists (`dem-run prepare` or `run`).
    #[serde(default = "default_max_capped_fraction")]
    pub max_capped_fraction: f64,
}

impl DamageSpec {
    /// The law of `g_fi`, `eps_ei` and `alpha` with every other option at
    /// its default.
    pub fn new(g_fi: f64, eps_ei: f64, alpha: f64) -> Self {
        DamageSpec {
            g_fi,
            eps_ei,
            alpha,
            area_ratio: AreaRatioSpec::default(),
            mode_ii_stiffness: ModeIIStiffnessSpec::default(),
            eq6_magnitudes: Eq6MagnitudesSpec::default(),
            snap_back: SnapBackSpec::default(),
            max_capped_fraction: DEFAULT_MAX_CAPPED_FRACTION,
        }
    }
}

/// Default `model.damage.max_capped_fraction`: 1 % of the bonds.
pub const DEFAULT_MAX_CAPPED_FRACTION: f64 = 0.01;

fn default_max_capped_fraction() -> f64 {
    DEFAULT_MAX_CAPPED_FRACTION
}

/// How the closure bending/torsion/shear are measured (`dem_closure::closure`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ClosureMomentsSpec {
    /// From the state the crack lips closed in (energy-safe default).
    #[default]
    LockedAtClosure,
    /// `D` times the intact loads from the undeformed state (the first reading, literal; not conservative).
    Intact,
}

/// The area the closure force of a closed bond acts on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ClosureAreaSpec {
    /// The shared Voronoi facet, eq. 10 as printed (`K_closure = D E0 A_vorono / L0`):
    /// a closed bond is stiffer than the intact beam along its axis by
    /// `A_vorono / A_beam` (1.57 on average), so the compressive slope after
    /// tensile damage exceeds the initial one (1.11-1.26 on the small prism).
    Vorono,
    /// Default. The beam section (`K_closure = D E0 A_beam / L0`): eq. 9 read
    /// alone and the paper's text ("the slope corresponds to the initial
    /// Young modulus"): the closed bond responds exactly as the intact beam.
    #[default]
    Beam,
}

/// Crack closure, the unilateral effect (paper eq. 9-10). Absent: no closure.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ClosureSpec {
    /// Measure of the closure moments.
    #[serde(default)]
    pub moments: ClosureMomentsSpec,
    /// The area of the closure force (eq. 10).
    #[serde(default)]
    pub area: ClosureAreaSpec,
    /// Coulomb friction coefficient of the closed crack lips (the paper's
    /// proposed extension); absent: no friction. Needs `locked_at_closure`.
    #[serde(default)]
    pub friction_coefficient: Option<f64>,
}

/// The contact body of each element (`model.contact.geometry`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ContactGeometrySpec {
    /// The element's packing sphere, fixed in the body (centre and radius
    /// from the specimen): depth `R_i + R_j - |s_j - s_i|`, normal force at
    /// the sphere centres, the exact gradient of the contact potential, so
    /// the contacts are energy-consistent (docs/model.md, "Contacts"). Cheap:
    /// no polyhedral query.
    #[default]
    Spheres,
    /// The convex Voronoi cells: a contact manifold per pair (the penetrated
    /// part of a face inside the other cell), normal loads at its points,
    /// the exact gradient of a contact potential while the faces in contact
    /// do not change (docs/model.md, "Contacts"). Far costlier than spheres,
    /// and the time step is shorter (the lever arms are the cells' bounding
    /// radii).
    Polyhedra,
}

/// Contacts between cells that are not (or no longer) bonded: a penalty
/// normal force and Coulomb friction with an elastic tangential spring
/// (`dem-contact`), between the elements' packing spheres (default) or their
/// convex cells (docs/model.md, "Contacts"). Absent: no contact detection at
/// all.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    /// Coulomb friction coefficient `mu` of the contacts (>= 0; 0:
    /// frictionless, no tangential spring).
    #[serde(default = "default_contact_friction")]
    pub friction_coefficient: f64,
    /// Factor on the normal stiffness `k_n = E0 pi r_i r_j / (r_i + r_j)`
    /// (`r` the sphere radii, or the cells' equivalent radii with
    /// `polyhedra`): `A_c = stiffness_factor pi r_i r_j` (> 0). The
    /// tangential stiffness is `k_n / (2 (1 + nu))`.
    #[serde(default = "one")]
    pub stiffness_factor: f64,
    /// Penetration a contact ignores, relative to `r_i + r_j` (>= 0, < 0.1):
    /// the force is `k_n (d - d_0)`, `d_0 = depth_tolerance (r_i + r_j)`.
    /// With `polyhedra`, cells that share a facet without a bond touch at
    /// round-off depth; below this compressive strain across the facet they
    /// exert nothing, so an intact lattice in compression is not stiffened by
    /// its unbonded neighbours.
    #[serde(default = "default_depth_tolerance")]
    pub depth_tolerance: f64,
    /// Broad-phase margin, relative to the mean contact radius (>= 0):
    /// candidate pairs are rebuilt when an element has moved more than half
    /// of it.
    #[serde(default = "default_contact_margin")]
    pub margin: f64,
    /// Whether the pair of a broken bond (`D = 1`) becomes a contact
    /// candidate; intact and damaged bonds never are. Absent: true without
    /// `model.closure`, false with it (the closure of eq. 10 already carries
    /// a broken bond in compression; both together would count it twice).
    #[serde(default)]
    pub broken_bonds: Option<bool>,
    /// The contact body of each element.
    #[serde(default)]
    pub geometry: ContactGeometrySpec,
}

impl ContactSpec {
    /// The effective `broken_bonds` in a scene with (`closure`) or without
    /// crack closure.
    pub fn broken_bonds(&self, closure: bool) -> bool {
        self.broken_bonds.unwrap_or(!closure)
    }
}

impl Default for ContactSpec {
    fn default() -> Self {
        Self {
            geometry: ContactGeometrySpec::default(),
            friction_coefficient: default_contact_friction(),
            stiffness_factor: 1.0,
            depth_tolerance: default_depth_tolerance(),
            margin: default_contact_margin(),
            broken_bonds: None,
        }
    }
}

fn default_contact_friction() -> f64 {
    0.0
}

/// Default `model.contact.depth_tolerance` (docs/model.md, "Contacts").
pub const DEFAULT_CONTACT_DEPTH_TOLERANCE: f64 = 2e-3;

fn default_depth_tolerance() -> f64 {
    DEFAULT_CONTACT_DEPTH_TOLERANCE
}

fn default_contact_margin() -> f64 {
    0.1
}

/// Initial internal prestress (paper section 3, docs/model.md section 5): beams get
/// the non-interpenetrating rest length and the free specimen is equilibrated
/// before loading. Absent: rest length = initial centroid distance, stress free.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PrestressSpec {
    /// The rest lengths grow from the packing's centroid distances to their
    /// prestressed values over this many wave transits of the specimen
    /// height (smoothstep), so that the release of the prestrain is
    /// quasi-static: a sudden release overshoots into tension and damages
    /// the lattice.
    #[serde(default = "default_ramp_transits")]
    pub ramp_transits: f64,
    /// Most steps of the damped equilibration (ramp included).
    #[serde(default = "default_equilibration_steps")]
    pub equilibration_steps: u64,
    /// Equilibrium when kinetic energy < this fraction of elastic energy.
    #[serde(default = "default_equilibrium_tolerance")]
    pub kinetic_tolerance: f64,
    /// The length the damage law measures a prestressed beam's opening
    /// `delta_I*` from (see [`DamageReference`]).
    #[serde(default)]
    pub damage_from: DamageReference,
}

/// The length a prestressed beam's pseudo-mode I* opening `delta_I* = L -
/// L_ref` (eq. 4) is measured from by the damage law (and the closure's
/// test of closed lips); the beam's force always acts from its prestressed
/// rest length `l0_free`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum DamageReference {
    /// `L_ref = l0_free`, the prestressed rest length (the first reading, docs/model.md section 5):
    /// the prestrain is an opening, so a prestrain beyond the elastic limit
    /// damages the virgin lattice (13 % of the bonds at the paper's 1.5e-4
    /// on the small prism, and a 33 % softer initial slope).
    RestLength,
    /// `L_ref` = the packing's centroid distance (the relaxed, stress-free
    /// lattice): the damage law sees the deformation from the prepared
    /// specimen, the force carries the prestrain on top of it. The
    /// equilibration's own movements then count as openings.
    Packing,
    /// Default. `L_ref` = the centroid distance in the equilibrated
    /// prestressed specimen (held at the current distance while it
    /// equilibrates): the damage law sees the deformation from the specimen
    /// as loading finds it, the force carries the prestrain. No bond is
    /// damaged before loading, the initial slope is the unprestressed one,
    /// and a damaged bond releases its prestress (docs/model.md section 5).
    #[default]
    Equilibrium,
}

impl Default for PrestressSpec {
    fn default() -> Self {
        Self {
            ramp_transits: default_ramp_transits(),
            equilibration_steps: default_equilibration_steps(),
            kinetic_tolerance: default_equilibrium_tolerance(),
            damage_from: DamageReference::default(),
        }
    }
}

fn default_ramp_transits() -> f64 {
    20.0
}

fn default_equilibration_steps() -> u64 {
    200_000
}

fn default_equilibrium_tolerance() -> f64 {
    1e-6
}

/// Which models a scene contains. Only those present are in the step loop.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    /// Damaging beams.
    #[serde(default)]
    pub damage: Option<DamageSpec>,
    /// Crack closure (needs damage).
    #[serde(default)]
    pub closure: Option<ClosureSpec>,
    /// Initial internal prestress.
    #[serde(default)]
    pub prestress: Option<PrestressSpec>,
    /// Contacts between unbonded cells (with or without damage).
    #[serde(default)]
    pub contact: Option<ContactSpec>,
}

/// Damping of the quasi-static explicit runs (docs/model.md section 6).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum DampingSpec {
    /// No damping: dynamics.
    None,
    /// Local (Cundall) non-viscous damping: each force component is reduced
    /// by `coefficient |F|` against the velocity.
    Local {
        /// In [0, 1). Typical quasi-static value 0.7.
        coefficient: f64,
    },
    /// Viscous damping `F = -c m v` (and `-c I omega`), `c = 2 ratio omega_ref`
    /// with `omega_ref` the lowest axial mode estimate of the specimen.
    Viscous {
        /// Fraction of critical damping of that mode, > 0.
        ratio: f64,
    },
}

impl Default for DampingSpec {
    fn default() -> Self {
        DampingSpec::Local { coefficient: 0.7 }
    }
}

/// How the loading path is followed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum SolverModeSpec {
    /// Explicit dynamics at the density of the material and the given
    /// platen speed: the reference, and the mode for dynamic scenes.
    #[default]
    Explicit,
    /// Quasi-static path (damped explicit dynamics used as a relaxation):
    /// element masses scaled to a common frequency, the time step from a
    /// bound on the highest lattice frequency, and a platen speed raised
    /// while no bond is close to damage growth. See `quasi_static`.
    QuasiStatic,
}

/// Settings of the quasi-static mode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct QuasiStaticSpec {
    /// Raise the mass (and inertia) of the elements stiffer than the median
    /// one, relative to their mass, to the median frequency: the few stiff
    /// light elements no longer set the time step. Statics are unchanged.
    #[serde(default = "yes")]
    pub mass_scaling: bool,
    /// Largest factor by which mass scaling may raise one element's mass.
    /// An element far stiffer than the median (a very short bond) would
    /// otherwise become so heavy that it lags the loading: with 5 bonds of
    /// L0 x 1e-3 (factors ~4e7) the tensile peak came out 18 % low.
    #[serde(default = "default_max_mass_factor")]
    pub max_mass_factor: f64,
    /// What to do with an element that needs a larger factor.
    #[serde(default)]
    pub mass_factor_excess: MassFactorExcessSpec,
    /// Time step as a fraction of `2 / omega_bound`, `omega_bound` a
    /// Gershgorin bound on the highest frequency of the lattice.
    #[serde(default = "default_qs_fraction")]
    pub time_step_fraction: f64,
    /// Platen speed factor while no bond is close to damage growth (elastic
    /// unloading, reloading below the previous maximum, closure).
    #[serde(default = "default_speedup")]
    pub elastic_speedup: f64,
    /// Bond criticality (`kappa / max(1, kappa_max)`, `kappa = delta_m / delta_em`;
    /// 1 = damage grows) at which a bond counts as critical.
    #[serde(default = "default_critical")]
    pub critical: f64,
    /// The speed rises only while at most this fraction of the bonds is
    /// critical: a few bonds of a crack damaging under any load must not hold
    /// the whole path at the base rate.
    #[serde(default = "default_critical_fraction")]
    pub critical_fraction: f64,
    /// Wave transits of the specimen height over which the speed factor
    /// changes fully (speed changes send stress waves: keep them smooth).
    #[serde(default = "default_speed_change")]
    pub speed_change_transits: f64,
}

impl Default for QuasiStaticSpec {
    fn default() -> Self {
        Self {
            mass_scaling: true,
            max_mass_factor: default_max_mass_factor(),
            mass_factor_excess: MassFactorExcessSpec::default(),
            time_step_fraction: default_qs_fraction(),
            elastic_speedup: default_speedup(),
            critical: default_critical(),
            critical_fraction: default_critical_fraction(),
            speed_change_transits: default_speed_change(),
        }
    }
}

fn yes() -> bool {
    true
}

/// What quasi-static mass scaling does with an element that would need a
/// factor above `quasi_static.max_mass_factor`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum MassFactorExcessSpec {
    /// Refuse the case before the run, naming the element and its stiffest
    /// bond (default).
    #[default]
    Refuse,
    /// Scale it by `max_mass_factor` only: it keeps a frequency above the
    /// median, so the time step is smaller (the result stays quasi-static).
    Cap,
}

/// Default 100: the paper-size cases need at most 2.34 (cases/*.json,
/// 4,947 elements), the small ones 2.25. Measured on the small tension
/// prism with 5 short bonds (`specimen.edits.short_bonds`), quasi-static
/// peak stress uncapped against capped: L0 x 0.1 (factor 37) 5.3495 against
/// 5.3510 MPa (cap 10); L0 x 0.03 (factor 1,354) 5.3909 against 5.3480
/// (cap 100, +0.8 %); L0 x 0.01 (factor 3.65e4) 4.5971 against 5.3490
/// (cap 100, -14 %).
fn default_max_mass_factor() -> f64 {
    100.0
}

fn default_qs_fraction() -> f64 {
    0.8
}

/// 2, not 4: on the paper's cyclic case (5,000 elements) the relative L2 of
/// the stress path against the converged explicit reference is 0.77 % at 1
/// (74,913 steps), 1.71 % at 2 (47,876 steps) and 4.89 % at 4 (33,280
/// steps): the unloading and reloading at 4 x the rate lag dynamically.
fn default_speedup() -> f64 {
    2.0
}

fn default_critical() -> f64 {
    0.8
}

fn default_critical_fraction() -> f64 {
    1e-3
}

fn default_speed_change() -> f64 {
    3.0
}

/// Numerical settings of the solver.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SolverSpec {
    /// Explicit (reference) or quasi-static.
    #[serde(default)]
    pub mode: SolverModeSpec,
    /// Settings of the quasi-static mode (ignored in explicit mode).
    #[serde(default)]
    pub quasi_static: QuasiStaticSpec,
    /// Explicit mode: time step = safety / (largest sqrt(k/m) over bonds and elements), docs/model.md section 6.
    #[serde(default = "default_safety")]
    pub time_step_safety: f64,
    /// Damping.
    #[serde(default)]
    pub damping: DampingSpec,
    /// Hard limit on the number of steps of the loading (the run stops with a diagnostic).
    #[serde(default = "default_max_steps")]
    pub max_steps: u64,
    /// The run stops as unstable when `E_el + E_kin` exceeds the energy put in
    /// (external work + initial elastic energy) by more than this fraction.
    #[serde(default = "default_energy_growth")]
    pub energy_growth_tolerance: f64,
    /// The energy balance error (either sign) a run may reach past the
    /// first 10 % of its rows without a warning: beyond it the run says so
    /// on stderr and `summary.json` has `balance_ok: false` (the run goes
    /// on; the exit code is unchanged).
    #[serde(default = "default_balance_tolerance")]
    pub balance_tolerance: f64,
}

impl Default for SolverSpec {
    fn default() -> Self {
        Self {
            mode: SolverModeSpec::default(),
            quasi_static: QuasiStaticSpec::default(),
            time_step_safety: default_safety(),
            damping: DampingSpec::default(),
            max_steps: default_max_steps(),
            energy_growth_tolerance: default_energy_growth(),
            balance_tolerance: default_balance_tolerance(),
        }
    }
}

fn default_safety() -> f64 {
    0.3
}

fn default_max_steps() -> u64 {
    20_000_000
}

/// Default `solver.balance_tolerance`: 1 % of the energy put in.
pub const DEFAULT_BALANCE_TOLERANCE: f64 = 0.01;

fn default_balance_tolerance() -> f64 {
    DEFAULT_BALANCE_TOLERANCE
}

fn default_energy_growth() -> f64 {
    0.05
}

/// Lateral (x, z) and rotational freedom of the platen elements.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PlatenSpec {
    /// Platen elements glued: lateral translation and rotation fixed (default).
    #[default]
    Glued,
    /// Platen elements free to slide laterally and rotate; only y is imposed.
    Sliding,
    /// No platens: the specimen is held and loaded by `loading.conditions`
    /// and `loading.bodies` only (the `stress_pa` column is left empty).
    None,
}

/// One segment of the loading path: the top platen moves along y (tension
/// positive) until the target is reached.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SegmentSpec {
    /// Until the gauge strain reaches `target`.
    Strain {
        /// Gauge strain.
        target: f64,
    },
    /// Until the net-section stress reaches `target` (Pa).
    Stress {
        /// Pa, tension positive.
        target: f64,
    },
    /// Until the stress reaches `target` x the highest tensile stress so far
    /// (e.g. -1.0: compression down to about -f_t).
    StressOverPeak {
        /// Multiple of the running tensile peak.
        target: f64,
    },
    /// Extension past the peak until the stress falls below `peak_fraction` x peak.
    Softening {
        /// In (0, 1).
        peak_fraction: f64,
    },
    /// Driven conditions and rigid bodies move at the velocities of
    /// `drive` (m/s; ramped over `ramp_steps`, scaled by the quasi-static
    /// speed factor and by the servo), every other one is held, until the
    /// sensor test `until` is met (several conditions at once give
    /// non-proportional paths).
    Drive {
        /// Velocity (m/s) of each driven condition or body, by name.
        drive: dem_scene::DriveSpec,
        /// When the segment ends.
        until: dem_scene::UntilSpec,
        /// A servo scaling the drive so that a sensor follows a rate.
        #[serde(default)]
        servo: Option<dem_scene::ServoSpec>,
    },
}

/// The loading: two platen layers, the bottom fixed, the top following a path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LoadingSpec {
    /// Nominal strain rate of the specimen (1/s): platen speed = rate x
    /// height. Needed by the platen segments only (default 0).
    #[serde(default)]
    pub strain_rate: f64,
    /// Steps over which the platen speed ramps up (smoothstep) after each
    /// reversal, to limit stress waves.
    #[serde(default = "default_ramp_steps")]
    pub ramp_steps: u64,
    /// Platen freedom.
    #[serde(default)]
    pub platens: PlatenSpec,
    /// The segments, in order.
    pub path: Vec<SegmentSpec>,
    /// Boundary conditions on element sets, per degree of freedom.
    #[serde(default)]
    pub conditions: Vec<dem_scene::ConditionSpec>,
    /// Rigid bodies touching the specimen through contacts.
    #[serde(default)]
    pub bodies: Vec<dem_scene::RigidBodySpec>,
    /// Gravity as a body force (m/s^2); absent: none.
    #[serde(default)]
    pub gravity: Option<[f64; 3]>,
    /// Stop rules: the run ends (completed) when any of them is met.
    #[serde(default)]
    pub stop: Vec<dem_scene::UntilSpec>,
}

fn default_ramp_steps() -> u64 {
    200
}

fn finite_positive(errors: &mut Vec<InputError>, path: &str, name: &str, v: f64) {
    if !(v.is_finite() && v > 0.0) {
        errors.push(InputError {
            path: format!("{path}.{name}"),
            reason: format!("must be a finite number > 0, got {v}"),
        });
    }
}

impl MaterialSpec {
    /// Physical validation: positive moduli and density, `0 < nu < 0.5`,
    /// `0 < r_mu <= 1`; stiff bonds: fraction in (0, 1], factor finite and > 0.
    pub fn validate(&self, path: &str) -> Vec<InputError> {
        let mut e = Vec::new();
        finite_positive(&mut e, path, "density", self.density);
        finite_positive(&mut e, path, "e_mu", self.e_mu);
        if !(self.nu_mu > 0.0 && self.nu_mu < 0.5) {
            e.push(InputError {
                path: format!("{path}.nu_mu"),
                reason: format!("Poisson ratio must be in (0, 0.5), got {}", self.nu_mu),
            });
        }
        if !(self.r_mu > 0.0 && self.r_mu <= 1.0) {
            e.push(InputError {
                path: format!("{path}.r_mu"),
                reason: format!(
                    "beam radius ratio must be in (0, 1] (beam inside the element), got {}",
                    self.r_mu
                ),
            });
        }
        if let Some(s) = &self.stiff_bonds {
            let p = format!("{path}.stiff_bonds");
            if !(s.fraction > 0.0 && s.fraction <= 1.0) {
                e.push(InputError {
                    path: format!("{p}.fraction"),
                    reason: format!(
                        "must be in (0, 1] (a fraction of the bonds), got {}",
                        s.fraction
                    ),
                });
            }
            finite_positive(&mut e, &p, "factor", s.factor);
            if s.factor.is_finite() && s.factor > 0.0 && !(s.factor * self.e_mu).is_finite() {
                e.push(InputError {
                    path: format!("{p}.factor"),
                    reason: format!(
                        "factor x e_mu = {:e} x {:e} is not a finite modulus",
                        s.factor, self.e_mu
                    ),
                });
            }
        }
        e
    }
}

impl ModelSpec {
    /// Validation of the model parameters (the per-bond energy condition
    /// `2 G > K delta_e^2` needs the bonds and is checked when the scene is
    /// assembled, before the run).
    pub fn validate(&self, path: &str) -> Vec<InputError> {
        let mut e = Vec::new();
        if let Some(d) = &self.damage {
            let p = format!("{path}.damage");
            finite_positive(&mut e, &p, "g_fi", d.g_fi);
            finite_positive(&mut e, &p, "eps_ei", d.eps_ei);
            finite_positive(&mut e, &p, "alpha", d.alpha);
            if d.eps_ei.is_finite() && d.eps_ei >= 0.1 {
                e.push(InputError {
                    path: format!("{p}.eps_ei"),
                    reason: format!(
                        "elastic limit strain {} is outside the small-strain beam theory (< 0.1)",
                        d.eps_ei
                    ),
                });
            }
            let f = d.max_capped_fraction;
            if !(0.0..=1.0).contains(&f) {
                e.push(InputError {
                    path: format!("{p}.max_capped_fraction"),
                    reason: format!("must be in [0, 1] (a fraction of the bonds), got {f}"),
                });
            }
            let m = &d.mode_ii_stiffness;
            let pm = format!("{p}.mode_ii_stiffness");
            finite_positive(&mut e, &pm, "shear", m.shear);
            finite_positive(&mut e, &pm, "bending", m.bending);
            finite_positive(&mut e, &pm, "torsion", m.torsion);
        }
        if let Some(c) = &self.closure
            && let Some(mu) = c.friction_coefficient
        {
            if !(mu.is_finite() && mu >= 0.0) {
                e.push(InputError {
                    path: format!("{path}.closure.friction_coefficient"),
                    reason: format!("must be a finite number >= 0, got {mu}"),
                });
            }
            if c.moments != ClosureMomentsSpec::LockedAtClosure {
                e.push(InputError {
                    path: format!("{path}.closure.friction_coefficient"),
                    reason: "crack-lip friction slips the locked closure reference: it needs moments `locked_at_closure`".into(),
                });
            }
        }
        if self.closure.is_some() && self.damage.is_none() {
            e.push(InputError {
                path: format!("{path}.closure"),
                reason: "closure acts on damaged bonds only: it needs model.damage".into(),
            });
        }
        if let Some(c) = &self.contact {
            let pc = format!("{path}.contact");
            let mu = c.friction_coefficient;
            if !(mu.is_finite() && mu >= 0.0) {
                e.push(InputError {
                    path: format!("{pc}.friction_coefficient"),
                    reason: format!("must be a finite number >= 0, got {mu}"),
                });
            }
            finite_positive(&mut e, &pc, "stiffness_factor", c.stiffness_factor);
            let d = c.depth_tolerance;
            if !(d.is_finite() && (0.0..0.1).contains(&d)) {
                e.push(InputError {
                    path: format!("{pc}.depth_tolerance"),
                    reason: format!(
                        "must be in [0, 0.1) (a penetration relative to r_i + r_j), got {d}"
                    ),
                });
            }
            if !(c.margin.is_finite() && c.margin >= 0.0) {
                e.push(InputError {
                    path: format!("{pc}.margin"),
                    reason: format!("must be a finite number >= 0, got {}", c.margin),
                });
            }
        }
        if let Some(p) = &self.prestress {
            let pp = format!("{path}.prestress");
            if p.equilibration_steps == 0 {
                e.push(InputError {
                    path: format!("{pp}.equilibration_steps"),
                    reason: "must be > 0".into(),
                });
            }
            finite_positive(&mut e, &pp, "kinetic_tolerance", p.kinetic_tolerance);
            finite_positive(&mut e, &pp, "ramp_transits", p.ramp_transits);
        }
        e
    }
}

impl SolverSpec {
    /// Validation of the numerical settings.
    pub fn validate(&self, path: &str) -> Vec<InputError> {
        let mut e = Vec::new();
        if !(self.time_step_safety > 0.0 && self.time_step_safety <= 2.0) {
            e.push(InputError {
                path: format!("{path}.time_step_safety"),
                reason: format!(
                    "must be in (0, 2] (of 1 / max sqrt(k/m); above about 1 the explicit scheme is unstable, allowed for stability studies), got {}",
                    self.time_step_safety
                ),
            });
        }
        match self.damping {
            DampingSpec::None => {}
            DampingSpec::Local { coefficient } => {
                if !(0.0..1.0).contains(&coefficient) {
                    e.push(InputError {
                        path: format!("{path}.damping.coefficient"),
                        reason: format!("local damping must be in [0, 1), got {coefficient}"),
                    });
                }
            }
            DampingSpec::Viscous { ratio } => {
                finite_positive(&mut e, &format!("{path}.damping"), "ratio", ratio)
            }
        }
        if self.max_steps == 0 {
            e.push(InputError {
                path: format!("{path}.max_steps"),
                reason: "must be > 0".into(),
            });
        }
        finite_positive(
            &mut e,
            path,
            "energy_growth_tolerance",
            self.energy_growth_tolerance,
        );
        finite_positive(&mut e, path, "balance_tolerance", self.balance_tolerance);
        let q = &self.quasi_static;
        let pq = format!("{path}.quasi_static");
        if !(q.time_step_fraction > 0.0 && q.time_step_fraction < 1.0) {
            e.push(InputError {
                path: format!("{pq}.time_step_fraction"),
                reason: format!(
                    "must be in (0, 1) (1 is the stability limit), got {}",
                    q.time_step_fraction
                ),
            });
        }
        if !(q.max_mass_factor.is_finite() && q.max_mass_factor >= 1.0) {
            e.push(InputError {
                path: format!("{pq}.max_mass_factor"),
                reason: format!("must be a finite number >= 1, got {}", q.max_mass_factor),
            });
        }
        if !(q.elastic_speedup.is_finite() && q.elastic_speedup >= 1.0) {
            e.push(InputError {
                path: format!("{pq}.elastic_speedup"),
                reason: format!("must be a finite number >= 1, got {}", q.elastic_speedup),
            });
        }
        if !(q.critical > 0.0 && q.critical <= 1.0) {
            e.push(InputError {
                path: format!("{pq}.critical"),
                reason: format!("must be in (0, 1], got {}", q.critical),
            });
        }
        finite_positive(
            &mut e,
            &pq,
            "speed_change_transits",
            q.speed_change_transits,
        );
        e
    }
}

impl LoadingSpec {
    /// Validation of the loading path: a rate, at least one segment, each
    /// target finite and reachable from where the previous segment ends.
    pub fn validate(&self, path: &str) -> Vec<InputError> {
        let mut e = Vec::new();
        let platens = self.platens != PlatenSpec::None;
        if platens
            || self
                .path
                .iter()
                .any(|s| !matches!(s, SegmentSpec::Drive { .. }))
        {
            finite_positive(&mut e, path, "strain_rate", self.strain_rate);
        }
        if let Some(g) = self.gravity
            && !g.iter().all(|x| x.is_finite())
        {
            e.push(InputError::new(
                format!("{path}.gravity"),
                format!("must be finite (got {g:?})"),
            ));
        }
        for (k, u) in self.stop.iter().enumerate() {
            u.errors(&format!("{path}.stop[{k}]"), &mut e);
        }
        if self.path.is_empty() {
            e.push(InputError {
                path: format!("{path}.path"),
                reason: "the loading path has no segment".into(),
            });
        }
        let mut last_strain: Option<f64> = Some(0.0);
        let mut last_stress: Option<f64> = Some(0.0);
        for (k, s) in self.path.iter().enumerate() {
            let p = format!("{path}.path[{k}]");
            if !platens && !matches!(s, SegmentSpec::Drive { .. }) {
                e.push(InputError::new(
                    format!("{p}.kind"),
                    "without platens (loading.platens: none) a segment drives conditions or bodies: kind `drive`",
                ));
            }
            match *s {
                SegmentSpec::Strain { target } => {
                    if !target.is_finite() || target.abs() >= 0.1 {
                        e.push(InputError {
                            path: format!("{p}.target"),
                            reason: format!(
                                "strain target must be finite and |eps| < 0.1, got {target}"
                            ),
                        });
                    } else if last_strain == Some(target) {
                        e.push(InputError {
                            path: format!("{p}.target"),
                            reason: format!(
                                "the path is already at strain {target}: the segment would do nothing"
                            ),
                        });
                    }
                    last_strain = Some(target);
                    last_stress = None;
                }
                SegmentSpec::Stress { target } => {
                    if !target.is_finite() {
                        e.push(InputError {
                            path: format!("{p}.target"),
                            reason: format!("stress target must be finite, got {target}"),
                        });
                    } else if last_stress == Some(target) {
                        e.push(InputError {
                            path: format!("{p}.target"),
                            reason: format!(
                                "the path is already at stress {target} Pa: the segment would do nothing"
                            ),
                        });
                    }
                    last_stress = Some(target);
                    last_strain = None;
                }
                SegmentSpec::StressOverPeak { target } => {
                    if !target.is_finite() || target >= 1.0 {
                        e.push(InputError {
                            path: format!("{p}.target"),
                            reason: format!(
                                "multiple of the tensile peak must be finite and < 1 (the peak cannot be exceeded), got {target}"
                            ),
                        });
                    }
                    last_strain = None;
                    last_stress = None;
                }
                SegmentSpec::Softening { peak_fraction } => {
                    if !(peak_fraction > 0.0 && peak_fraction < 1.0) {
                        e.push(InputError {
                            path: format!("{p}.peak_fraction"),
                            reason: format!("must be in (0, 1), got {peak_fraction}"),
                        });
                    }
                    last_strain = None;
                    last_stress = None;
                }
                SegmentSpec::Drive {
                    ref drive,
                    ref until,
                    ref servo,
                } => {
                    drive_errors((drive, until, servo.as_ref()), &p, &mut e);
                    last_strain = None;
                    last_stress = None;
                }
            }
        }
        e
    }
}

/// The problems of a drive segment's numbers at `p`.
fn drive_errors(
    (drive, until, servo): (
        &dem_scene::DriveSpec,
        &dem_scene::UntilSpec,
        Option<&dem_scene::ServoSpec>,
    ),
    p: &str,
    e: &mut Vec<InputError>,
) {
    if drive.is_empty() {
        e.push(InputError::new(
            format!("{p}.drive"),
            "drives nothing: name a driven condition or a body",
        ));
    }
    for (name, v) in drive {
        if !v.iter().all(|x| x.is_finite()) {
            e.push(InputError::new(
                format!("{p}.drive.{}", name.escape_debug()),
                format!("velocity must be finite (got {v:?})"),
            ));
        }
    }
    until.errors(&format!("{p}.until"), e);
    if let Some(s) = servo {
        s.errors(&format!("{p}.servo"), e);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_fields_are_refused() {
        let r: Result<MaterialSpec, _> =
            serde_json::from_str(r#"{"e_mu": 1e9, "nu_mu": 0.3, "r_mu": 0.6, "young": 3}"#);
        assert!(r.unwrap_err().to_string().contains("young"));
    }

    #[test]
    fn material_errors_name_the_field() {
        let m = MaterialSpec {
            density: 2400.0,
            e_mu: -1.0,
            nu_mu: 0.5,
            r_mu: 0.6,
            stiff_bonds: None,
        };
        let e = m.validate("material");
        assert_eq!(e.len(), 2);
        assert_eq!(e[0].path, "material.e_mu");
        assert_eq!(e[1].path, "material.nu_mu");
    }

    #[test]
    fn empty_and_unreachable_paths_are_refused() {
        let mut l = LoadingSpec {
            strain_rate: 1.0,
            ramp_steps: 10,
            platens: PlatenSpec::Glued,
            path: vec![],
            conditions: vec![],
            bodies: vec![],
            gravity: None,
            stop: vec![],
        };
        assert_eq!(l.validate("loading")[0].path, "loading.path");
        l.path = vec![
            SegmentSpec::Strain { target: 1e-4 },
            SegmentSpec::Strain { target: 1e-4 },
            SegmentSpec::StressOverPeak { target: 1.5 },
        ];
        let e = l.validate("loading");
        assert_eq!(e.len(), 2);
        assert_eq!(e[0].path, "loading.path[1].target");
        assert_eq!(e[1].path, "loading.path[2].target");
    }

    #[test]
    fn closure_needs_damage() {
        let m = ModelSpec {
            closure: Some(ClosureSpec::default()),
            ..Default::default()
        };
        assert_eq!(m.validate("model")[0].path, "model.closure");
    }

    #[test]
    fn contact_parameters_are_checked_with_their_paths() {
        let ok = ModelSpec {
            contact: Some(ContactSpec::default()),
            ..Default::default()
        };
        assert!(ok.validate("model").is_empty());
        let c: ContactSpec = serde_json::from_str("{}").unwrap();
        assert_eq!(c, ContactSpec::default());
        let bad = ModelSpec {
            contact: Some(ContactSpec {
                friction_coefficient: -0.1,
                stiffness_factor: 0.0,
                depth_tolerance: 0.5,
                margin: f64::NAN,
                ..Default::default()
            }),
            ..Default::default()
        };
        let paths: Vec<String> = bad.validate("model").into_iter().map(|e| e.path).collect();
        assert_eq!(
            paths,
            [
                "model.contact.friction_coefficient",
                "model.contact.stiffness_factor",
                "model.contact.depth_tolerance",
                "model.contact.margin"
            ]
        );
        let r: Result<ContactSpec, _> = serde_json::from_str(r#"{"mu": 0.5}"#);
        assert!(r.unwrap_err().to_string().contains("mu"));
        // Geometry: spheres by default, polyhedra on request.
        assert_eq!(c.geometry, ContactGeometrySpec::Spheres);
        let p: ContactSpec = serde_json::from_str(r#"{"geometry": "polyhedra"}"#).unwrap();
        assert_eq!(p.geometry, ContactGeometrySpec::Polyhedra);
        let r: Result<ContactSpec, _> = serde_json::from_str(r#"{"geometry": "boxes"}"#);
        assert!(r.unwrap_err().to_string().contains("spheres"));
        // broken_bonds: off with closure, on without, unless given.
        assert!(c.broken_bonds(false) && !c.broken_bonds(true));
        let on: ContactSpec = serde_json::from_str(r#"{"broken_bonds": true}"#).unwrap();
        assert!(on.broken_bonds(true));
        let off: ContactSpec = serde_json::from_str(r#"{"broken_bonds": false}"#).unwrap();
        assert!(!off.broken_bonds(false));
    }
}
