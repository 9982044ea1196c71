//! Mixed-mode exponential cohesive damage law of the Damaging Beam Model (DBM).
//!
//! Each bond (Euler-Bernoulli beam) of the DBM carries a damage variable `D`
//! that scales its Young modulus, `E_beam = (1 - D) E0` (paper eq. 1). `D`
//! follows an exponential cohesive law (eq. 2) driven by a mixed opening of
//! two pseudo-modes: mode I* (tension, `delta_I = L - L0`, eq. 4) and mode II*
//! (shear, bending and torsion, eq. 5-6), mixed by eq. 7-8, with onset on the
//! ellipse of eq. 3. The formulas are those of `docs/model.md` section 3, which
//! replaces the paper's mixed opening by `delta_m = sqrt(dI^2 + dII^2)` and
//! its eq. 4 area ratio by the energy-consistent one (see [`AreaRatio`]).
//!
//! The crate is pure functions on plain numbers (no geometry, no other
//! workspace crate), so it can be used and tested alone:
//!
//! * [`MixedModeLaw`]: the validated law of one bond; [`MixedModeLaw::damage`]
//!   is the one call a solver needs per bond and step;
//! * [`MixedMode`]: every mixed quantity at one opening (`delta_em`, `k_m`,
//!   `g_m`, the softening rate), the traction and the dissipated energy;
//! * [`BondMaterial`], [`BondGeometry`]: the paper's material data (Table 3)
//!   turned into the two modes of one bond; [`ModeIIStiffness::weighted`] is
//!   the current `K_II` of eq. 5-6.
//!
//! ```
//! use dem_damage::{BondGeometry, BondMaterial, ModeIISplit, BROKEN_DAMAGE};
//!
//! // Paper's lattice (Table 2-3) and a typical bond.
//! let material = BondMaterial::paper_table3(182.29e9, 0.3);
//! let a_beam = std::f64::consts::PI * (0.6 * 1.25e-3_f64).powi(2);
//! let geometry = BondGeometry { l0: 2.5e-3, a_beam, a_vorono: 1.57 * a_beam };
//! let (law, k_ii) = material.bond_law(&geometry)?;
//!
//! // Pure tension: no damage up to the onset strain eps_eI = 7.18e-5...
//! let l0 = geometry.l0;
//! assert_eq!(law.damage(7.17e-5 * l0, 0.0, 0.0), 0.0);
//! // ...then irreversible damage, growing with the opening.
//! let d1 = law.damage(2e-4 * l0, 0.0, 0.0);
//! assert!(d1 > 0.0 && d1 < BROKEN_DAMAGE);
//! assert_eq!(law.damage(0.0, 0.0, d1), d1); // unloading keeps it
//!
//! // A mixed opening with the current mode II* stiffness of eq. 5-6.
//! let split = ModeIISplit {
//!     shear_force: 2.0,
//!     bending_force: 1.0,
//!     delta_shear_bending: 3e-7,
//!     delta_torsion: 1e-7,
//! };
//! let state = law.mix_with_k_ii(2e-7, 4e-7, k_ii.weighted(&split));
//! assert!(state.onset());
//! let d2 = state.damage(d1);
//! let traction = state.traction(d2); // K_m (1 - D) delta_m, Pa
//! assert!(d2 >= d1 && traction > 0.0);
//! assert!(state.dissipated_energy() < state.g_m);
//! # Ok::<(), dem_damage::LawError>(())
//! ```
//!
//! Features: `serde` derives `Serialize`/`Deserialize` for the data types; a
//! deserialised [`MixedModeLaw`] is re-validated by [`MixedModeLaw::new`].
//! `lanes` adds [`lanes::damage_trial_x4`], the law of four bonds at once in
//! SIMD lanes (bit-identical to the scalar law), with the `wide` dependency.
#![deny(missing_docs)]

mod error;
#[cfg(feature = "lanes")]
pub mod lanes;
mod law;
mod material;

pub use error::LawError;
pub use law::{
    ENERGY_MARGIN, MAX_PARAMETER, MIN_PARAMETER, MixedMode, MixedModeLaw, ModeParams,
    OnsetCriterion,
};
pub use material::{
    AreaRatio, BondGeometry, BondMaterial, ModeIIFactors, ModeIISplit, ModeIIStiffness, SnapBack,
};

/// Damage at or above which a bond counts as broken: its beam carries nothing
/// (it keeps its record for closure, docs/model.md section 3-4).
pub const BROKEN_DAMAGE: f64 = 1.0 - 1e-9;
