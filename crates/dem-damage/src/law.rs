//! The mixed-mode exponential law: paper eq. 2, 3, 7, 8 with docs/model.md section 3.
//!
//! # How the numbers are kept finite
//!
//! The mixed quantities of eq. 7 are written with `beta` multiplied through,
//! i.e. in terms of the unit direction `(w_I, w_II) = (dI, dII) / delta_m` of
//! the opening, so that `beta = 0`, `beta = inf` and `dI = dII = 0` never form
//! `0/0` or `inf/inf`:
//!
//! ```text
//! c2 = w_I^2 = dI^2/(dI^2+dII^2),  s2 = w_II^2 = 1 - c2,  eps = delta_eI/delta_eII
//! q        = c2 + eps^2 s2                    = (delta_eI / delta_em)^2
//! delta_em = delta_eI / sqrt(q)
//! G_m      = (c2 G_I + eps^2 s2 G_II) / q
//! K_m      = K_I sqrt(c2 + kappa^2 s2),       kappa = K_II / K_I
//! rho      = 2 G_m / (K_m delta_em^2) = (c2 g_I + s2 g_II) / sqrt(c2 + kappa^2 s2),
//!            g_I = 2 G_I / (K_I delta_eI^2),  g_II = 2 G_II / (K_I delta_eII^2)
//! a        = 2 K_m / (2 G_m / delta_em - K_m delta_em) = 2 / ((rho - 1) delta_em)
//! ```
//!
//! `c2, s2` are formed after scaling the opening by `max(dI, dII)`, so huge or
//! tiny openings neither overflow nor underflow into a wrong mixity. With
//! every parameter in [`MIN_PARAMETER`, `MAX_PARAMETER`] all the intermediates
//! above stay finite and normal (their ratios are at most 1e60, squares 1e120).

use crate::error::LawError;

/// Smallest accepted law parameter (any of `K`, `delta_e`, `G`, in SI units).
///
/// Together with [`MAX_PARAMETER`] it bounds every ratio of parameters by
/// 1e60, which keeps the squares inside the mixed law finite (no NaN for any
/// finite opening). Real bonds sit many decades inside (K ~ 1e13-1e17 Pa/m,
/// delta_e ~ 1e-9-1e-4 m, G ~ 1e-2-1e4 J/m^2).
pub const MIN_PARAMETER: f64 = 1e-30;

/// Largest accepted law parameter; see [`MIN_PARAMETER`].
pub const MAX_PARAMETER: f64 = 1e30;

/// Relative margin of the energy condition: `new` demands
/// `2 G > (1 + ENERGY_MARGIN) K delta_e^2` for each pure mode and each mixture.
///
/// Without it a parameter set valid only by a few ulps could, after the
/// rounding of the mixed quantities, give an infinite or negative softening
/// rate `a`. With it, `rho - 1 >= ~1e-9` at every mixity, so `a` is finite and
/// positive.
pub const ENERGY_MARGIN: f64 = 1e-9;

/// Squared onset ratio below which [`MixedModeLaw::damage`] skips the mixed
/// law: far enough inside the eq. 3 ellipse that rounding of `delta_m` and
/// `delta_em` cannot put the point outside, so the shortcut always agrees
/// with [`MixedMode::damage`].
const PRE_ONSET: f64 = 1.0 - 1e-12;

/// Parameters of one pure (pseudo-)mode: `K` [Pa/m], `delta_e` \[m\], `G` [J/m^2].
///
/// For mode I* these are eq. 4 (`K_I`, `delta_eI`, `G_I`), for mode II* eq. 5
/// (`K_II`, `delta_eII`, `G_II`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ModeParams {
    /// `K` [Pa/m]: traction per unit opening of the intact bond.
    pub stiffness: f64,
    /// `delta_e` \[m\]: opening at damage onset in this pure mode.
    pub delta_e: f64,
    /// `G` [J/m^2]: total area under the traction-opening curve of this pure mode.
    pub fracture_energy: f64,
}

impl ModeParams {
    /// `K delta_e^2 / 2` [J/m^2]: elastic energy stored at onset. Eq. 2 needs
    /// the fracture energy to exceed it.
    pub fn elastic_energy(&self) -> f64 {
        0.5 * self.stiffness * self.delta_e * self.delta_e
    }

    /// The mode with its onset opening lowered to `sqrt(G / K)` when it would
    /// snap back (`2 G <= K delta_e^2` with the [`ENERGY_MARGIN`]); `None`
    /// when the mode is valid as it is. See [`crate::SnapBack::CapStrength`].
    pub fn strength_capped(&self) -> Option<ModeParams> {
        if self.energy_ratio() > 1.0 + ENERGY_MARGIN {
            return None;
        }
        Some(ModeParams {
            delta_e: (self.fracture_energy / self.stiffness).sqrt(),
            ..*self
        })
    }

    /// `2 G / (K delta_e^2)`, computed as successive divisions so that the
    /// result over- or underflows only where the true value is absurd.
    fn energy_ratio(&self) -> f64 {
        2.0 * self.fracture_energy / self.stiffness / self.delta_e / self.delta_e
    }
}

/// The mixed-mode law of one bond (mode I* and mode II*). Cheap to copy.
///
/// Built only through [`MixedModeLaw::new`], which proves that eq. 2 is
/// well defined at every mixity, so the evaluation functions never fail.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(try_from = "repr::LawRepr", into = "repr::LawRepr")
)]
pub struct MixedModeLaw {
    pub(crate) mode_i: ModeParams,
    pub(crate) mode_ii: ModeParams,
    /// `1 / K_I`, to form `kappa = k_ii / K_I` with a product.
    pub(crate) inv_k_i: f64,
    /// `K_II / K_I` of `mode_ii`: the largest `kappa` `mix_with_k_ii` accepts.
    kappa_max: f64,
    /// `(delta_eI / delta_eII)^2`.
    pub(crate) eps2: f64,
    /// `2 G_I / (K_I delta_eI^2)`.
    pub(crate) g_hat_i: f64,
    /// `2 G_II / (K_I delta_eII^2)`.
    pub(crate) g_hat_ii: f64,
    /// `1 / delta_eI`, `1 / delta_eII`: the eq. 3 shortcut of `damage`.
    onset: OnsetCriterion,
}

/// The onset criterion of one law (eq. 3) on its own: the two numbers a
/// solver reads for every bond and step, where the whole
/// [`MixedModeLaw`] (128 bytes with the mode II* stiffnesses) is needed only
/// past onset. Obtained from [`MixedModeLaw::onset_criterion`]; its
/// [`measure`](Self::measure) is bit for bit [`MixedModeLaw::onset_measure`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OnsetCriterion {
    pub(crate) inv_delta_ei: f64,
    pub(crate) inv_delta_eii: f64,
}

impl OnsetCriterion {
    /// Left side of eq. 3, `(dI/delta_eI)^2 + (dII/delta_eII)^2` (see
    /// [`MixedModeLaw::onset_measure`]).
    #[inline(always)]
    pub fn measure(&self, delta_i: f64, delta_ii: f64) -> f64 {
        let x_i = (if delta_i > 0.0 { delta_i } else { 0.0 }) * self.inv_delta_ei;
        let x_ii = delta_ii.abs() * self.inv_delta_eii;
        x_i * x_i + x_ii * x_ii
    }

    /// True when a [`measure`](Self::measure) is far enough inside the
    /// ellipse that `D_trial` is exactly 0 (see [`MixedModeLaw::before_onset`]).
    #[inline(always)]
    pub fn before_onset(&self, measure: f64) -> bool {
        measure < PRE_ONSET
    }
}

/// Everything the mixed law gives at one opening (eq. 7-8 with the first reading's
/// `delta_m`, eq. 2's softening rate).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MixedMode {
    /// Mixity `beta = dII / dI` (eq. 8): `0` when both are zero,
    /// `f64::INFINITY` when `dI = 0 < dII`, `1` when both are infinite, NaN
    /// when an opening is NaN.
    pub beta: f64,
    /// Mixed opening `delta_m = sqrt(dI^2 + dII^2)` \[m\] (docs/model.md section 3,
    /// replacing the first line of eq. 7).
    pub delta_m: f64,
    /// Mixed onset opening `delta_em` \[m\] (eq. 7, third line).
    pub delta_em: f64,
    /// Mixed stiffness `K_m` [Pa/m] (eq. 7, second line).
    pub k_m: f64,
    /// Mixed fracture energy `G_m` [J/m^2] (eq. 7, fourth line).
    pub g_m: f64,
    /// `a = 2 K_m / (2 G_m / delta_em - K_m delta_em)` [1/m], the exponent
    /// factor of eq. 2; finite and positive for every law `new` accepts.
    pub softening_rate: f64,
}

/// [`MixedMode::damage_trial`] from the three numbers it reads.
#[inline]
pub(crate) fn damage_trial(delta_m: f64, delta_em: f64, softening_rate: f64) -> f64 {
    // Onset (eq. 3) as in `MixedMode::onset`; false for NaN.
    let onset = delta_m >= delta_em;
    if !onset {
        return 0.0;
    }
    if delta_m == f64::INFINITY {
        return 1.0;
    }
    let excess = delta_m - delta_em;
    let d = (excess - delta_em * (-softening_rate * excess).exp_m1()) / delta_m;
    d.clamp(0.0, 1.0)
}

/// `d` clamped to `[0, 1]`, NaN counting as 0 (an unknown previous state adds
/// no damage; the current opening still does).
#[inline]
fn clamp_damage(d: f64) -> f64 {
    if d > 0.0 { d.min(1.0) } else { 0.0 }
}

fn check_parameter(param: &'static str, value: f64) -> Result<(), LawError> {
    if !value.is_finite() {
        Err(LawError::NonFinite { param, value })
    } else if value <= 0.0 {
        Err(LawError::NotPositive { param, value })
    } else if !(MIN_PARAMETER..=MAX_PARAMETER).contains(&value) {
        Err(LawError::OutOfRange { param, value })
    } else {
        Ok(())
    }
}

impl MixedModeLaw {
    /// Builds the law from its two pure modes, or says why it cannot.
    ///
    /// Checks, in order: all six numbers finite, `> 0` and within
    /// [`MIN_PARAMETER`], [`MAX_PARAMETER`]; each pure mode `2 G > K delta_e^2`
    /// (eq. 2; [`LawError::EnergyBelowElastic`]); and every mixture
    /// `2 G_m > K_m delta_em^2` (eq. 2 with eq. 7;
    /// [`LawError::MixtureBelowElastic`]), all with the relative margin
    /// [`ENERGY_MARGIN`].
    ///
    /// The mixture condition does not follow from the pure modes. Writing
    /// `t = beta^2 / (1 + beta^2)` in `[0, 1]` and dividing by positive
    /// factors, it reads `psi(t) > 0` with
    ///
    /// ```text
    /// psi(t) = (1 - t) g_I + t g_II - (1 + margin) sqrt((1 - t) + t kappa^2),
    /// g_I = 2 G_I / (K_I delta_eI^2),  g_II = 2 G_II / (K_I delta_eII^2),  kappa = K_II / K_I
    /// ```
    ///
    /// (this is the brief's `f(s) = 2 (a + s b) - c sqrt((K_I^2 + s K_II^2)(1 + s))`
    /// times `(1 - t) / (c K_I)`). `psi` is linear minus the square root of a
    /// positive affine function, hence convex: its minimum on `[0, 1]` is at an
    /// end (the pure modes) or at the single stationary point, which has a
    /// closed form. `psi` also decreases as `kappa` grows, so validity at
    /// `K_II = mode_ii.stiffness` implies validity at every smaller `K_II`:
    /// that is why [`mix_with_k_ii`](Self::mix_with_k_ii) clamps its `k_ii`
    /// to at most `mode_ii.stiffness`.
    pub fn new(mode_i: ModeParams, mode_ii: ModeParams) -> Result<Self, LawError> {
        for (param, value) in [
            ("K_I", mode_i.stiffness),
            ("delta_eI", mode_i.delta_e),
            ("G_I", mode_i.fracture_energy),
            ("K_II", mode_ii.stiffness),
            ("delta_eII", mode_ii.delta_e),
            ("G_II", mode_ii.fracture_energy),
        ] {
            check_parameter(param, value)?;
        }
        for (mode, params) in [("I*", mode_i), ("II*", mode_ii)] {
            // Finite: every parameter was range-checked above.
            if params.energy_ratio() <= 1.0 + ENERGY_MARGIN {
                return Err(LawError::EnergyBelowElastic {
                    mode,
                    fracture_energy: params.fracture_energy,
                    elastic_energy: params.elastic_energy(),
                });
            }
        }
        let eps = mode_i.delta_e / mode_ii.delta_e;
        let law = Self {
            mode_i,
            mode_ii,
            inv_k_i: 1.0 / mode_i.stiffness,
            kappa_max: mode_ii.stiffness / mode_i.stiffness,
            eps2: eps * eps,
            g_hat_i: mode_i.energy_ratio(),
            g_hat_ii: 2.0 * mode_ii.fracture_energy
                / mode_i.stiffness
                / mode_ii.delta_e
                / mode_ii.delta_e,
            onset: OnsetCriterion {
                inv_delta_ei: 1.0 / mode_i.delta_e,
                inv_delta_eii: 1.0 / mode_ii.delta_e,
            },
        };
        if let Some((t, psi)) = law.worst_mixture()
            && psi <= 0.0
        {
            let state = law.state(1.0 - t, t, law.kappa_max, f64::NAN, 0.0);
            return Err(LawError::MixtureBelowElastic {
                beta: (t / (1.0 - t)).sqrt(),
                g_m: state.g_m,
                elastic_energy: 0.5 * state.k_m * state.delta_em * state.delta_em,
            });
        }
        Ok(law)
    }

    /// Parameters of pure mode I* (eq. 4).
    pub fn mode_i(&self) -> ModeParams {
        self.mode_i
    }

    /// Parameters of pure mode II* (eq. 5); `stiffness` is the largest `K_II`
    /// the law accepts.
    pub fn mode_ii(&self) -> ModeParams {
        self.mode_ii
    }

    /// `psi(t)` of [`new`](Self::new)'s validity proof, for a given `kappa`.
    fn psi(&self, t: f64, kappa: f64) -> f64 {
        (1.0 - t) * self.g_hat_i + t * self.g_hat_ii
            - (1.0 + ENERGY_MARGIN) * ((1.0 - t) + t * kappa * kappa).sqrt()
    }

    /// Interior stationary point `t*` of the convex `psi` (at `kappa_max`) and
    /// `psi(t*)`, if `t*` lies in `(0, 1)`; otherwise the minimum is at a pure
    /// mode, which `new` checks on its own.
    ///
    /// `psi'(t) = (g_II - g_I) - (1 + margin)(kappa^2 - 1) / (2 sqrt(lambda))`,
    /// `lambda = 1 + t (kappa^2 - 1)`: zero at
    /// `sqrt(lambda*) = (1 + margin)(kappa^2 - 1) / (2 (g_II - g_I))`. Rounding
    /// of `t*` only costs second order in `psi`, which is flat there.
    fn worst_mixture(&self) -> Option<(f64, f64)> {
        let dk = self.kappa_max * self.kappa_max - 1.0;
        let dg = self.g_hat_ii - self.g_hat_i;
        if dk == 0.0 || dg == 0.0 || (dk > 0.0) != (dg > 0.0) {
            // psi' has one sign on [0, 1] (psi linear or monotone): pure modes decide.
            return None;
        }
        let root_lambda = (1.0 + ENERGY_MARGIN) * dk / (2.0 * dg);
        let t = (root_lambda * root_lambda - 1.0) / dk;
        (t > 0.0 && t < 1.0).then(|| (t, self.psi(t, self.kappa_max)))
    }

    /// Minimum over `t` in `[0, 1]` of the validity function `psi(t)` at
    /// `K_II = k_ii` (clamped as in [`mix_with_k_ii`](Self::mix_with_k_ii)):
    /// the law is valid at that `K_II` iff this is `> 0`. For tests and
    /// diagnostics; `new` has already proven it positive for every `k_ii`.
    pub fn validity_margin(&self, k_ii: f64) -> f64 {
        let kappa = self.kappa(k_ii);
        // psi is convex: golden-section search plus both ends.
        let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
        let ratio = 0.5 * (5.0_f64.sqrt() - 1.0);
        for _ in 0..200 {
            let a = hi - ratio * (hi - lo);
            let b = lo + ratio * (hi - lo);
            if self.psi(a, kappa) < self.psi(b, kappa) {
                hi = b;
            } else {
                lo = a;
            }
        }
        self.psi(0.0, kappa)
            .min(self.psi(1.0, kappa))
            .min(self.psi(0.5 * (lo + hi), kappa))
    }

    /// `k_ii / K_I` after clamping `k_ii` to `[MIN_PARAMETER, mode_ii.stiffness]`
    /// (NaN: `mode_ii.stiffness`).
    #[inline]
    fn kappa(&self, k_ii: f64) -> f64 {
        if k_ii.is_nan() {
            self.kappa_max
        } else {
            k_ii.clamp(MIN_PARAMETER, self.mode_ii.stiffness) * self.inv_k_i
        }
    }

    /// Irreversible damage `max(d_previous, D_trial)` in `[0, 1]` (eq. 2, 3, 7
    /// with `K_II = mode_ii.stiffness`).
    ///
    /// `delta_i` is `L - L0`: only its positive part opens the bond
    /// (compression does not damage). `delta_ii` should be `>= 0`; its
    /// magnitude is used. Non-finite inputs: a NaN opening gives
    /// `clamp(d_previous)` (no information, no change), an infinite opening
    /// (`delta_i = +inf` or `delta_ii = +-inf`; `delta_i = -inf` is compression)
    /// gives 1; `d_previous` is clamped to `[0, 1]`, NaN counting as 0. The
    /// result is never NaN and never outside `[0, 1]`.
    #[inline]
    pub fn damage(&self, delta_i: f64, delta_ii: f64, d_previous: f64) -> f64 {
        // Shortcut inside the eq. 3 ellipse, the common case in a solver.
        if self.before_onset(self.onset_measure(delta_i, delta_ii)) {
            return clamp_damage(d_previous);
        }
        self.mix(delta_i, delta_ii).damage(d_previous)
    }

    /// Left side of the onset criterion (eq. 3), `(dI/delta_eI)^2 + (dII/delta_eII)^2`,
    /// which is also `(delta_m / delta_em)^2` at any mixity: the squared
    /// normalised opening. Cheap: no mixed quantity is formed.
    #[inline]
    pub fn onset_measure(&self, delta_i: f64, delta_ii: f64) -> f64 {
        self.onset.measure(delta_i, delta_ii)
    }

    /// The onset criterion alone (eq. 3): what a solver needs per bond and
    /// step while the bond is inside the ellipse.
    #[inline]
    pub fn onset_criterion(&self) -> OnsetCriterion {
        self.onset
    }

    /// True when an [`onset_measure`](Self::onset_measure) is far enough
    /// inside the ellipse that `D_trial` is exactly 0 (rounding included):
    /// a solver may then skip the mixed law.
    #[inline]
    pub fn before_onset(&self, onset_measure: f64) -> bool {
        onset_measure < PRE_ONSET
    }

    /// Mixed-mode state (eq. 7-8) at the opening `(delta_i, delta_ii)` with
    /// `K_II = mode_ii.stiffness`. Input conventions as in [`damage`](Self::damage);
    /// a NaN opening gives `delta_m = beta = NaN` (then `onset()` is false).
    #[inline]
    pub fn mix(&self, delta_i: f64, delta_ii: f64) -> MixedMode {
        self.mix_kappa(delta_i, delta_ii, self.kappa_max)
    }

    /// Mixed-mode state with the current `K_II = k_ii` of eq. 5-6 (e.g. from
    /// [`ModeIIStiffness::weighted`](crate::ModeIIStiffness::weighted)).
    ///
    /// `k_ii` is clamped to `[MIN_PARAMETER, mode_ii().stiffness]` (NaN:
    /// `mode_ii().stiffness`), so the validity proven in [`new`](Self::new)
    /// still holds: `psi` decreases with `K_II`. Only `k_m` and
    /// `softening_rate` depend on `k_ii`.
    #[inline]
    pub fn mix_with_k_ii(&self, delta_i: f64, delta_ii: f64, k_ii: f64) -> MixedMode {
        self.mix_kappa(delta_i, delta_ii, self.kappa(k_ii))
    }

    #[inline]
    fn mix_kappa(&self, delta_i: f64, delta_ii: f64, kappa: f64) -> MixedMode {
        if delta_i.is_nan() || delta_ii.is_nan() {
            return self.state(1.0, 0.0, kappa, f64::NAN, f64::NAN);
        }
        let d_i = if delta_i > 0.0 { delta_i } else { 0.0 };
        let d_ii = delta_ii.abs();
        // Direction (u, v) scaled by the larger component: one of them is 1,
        // so u^2 + v^2 in [1, 2] whatever the magnitudes.
        let (m, u, v, beta) = if d_i == f64::INFINITY && d_ii == f64::INFINITY {
            // inf/inf: take the diagonal, the limit of equal growth.
            (f64::INFINITY, 1.0, 1.0, 1.0)
        } else if d_i >= d_ii {
            if d_i == 0.0 {
                // No opening at all: pure mode I values, no damage anyway.
                return self.state(1.0, 0.0, kappa, 0.0, 0.0);
            }
            let v = d_ii / d_i;
            (d_i, 1.0, v, v)
        } else {
            // d_ii > d_i >= 0; beta = d_ii / 0 = inf as specified.
            (d_ii, d_i / d_ii, 1.0, d_ii / d_i)
        };
        let n2 = u * u + v * v;
        let inv_n2 = 1.0 / n2;
        self.state(u * u * inv_n2, v * v * inv_n2, kappa, m * n2.sqrt(), beta)
    }

    /// Eq. 7 and eq. 2's rate at the direction `c2 = w_I^2`, `s2 = w_II^2`
    /// (`c2 + s2 = 1`), stiffness ratio `kappa`; see the module notes.
    #[inline]
    fn state(&self, c2: f64, s2: f64, kappa: f64, delta_m: f64, beta: f64) -> MixedMode {
        let eps2_s2 = self.eps2 * s2;
        let q = c2 + eps2_s2;
        let delta_em = self.mode_i.delta_e / q.sqrt();
        let inv_q = 1.0 / q;
        // Convex combination of G_I and G_II: stays in [min, max] (no underflow to 0).
        let g_m = c2 * inv_q * self.mode_i.fracture_energy
            + eps2_s2 * inv_q * self.mode_ii.fracture_energy;
        let k_hat = (c2 + kappa * kappa * s2).sqrt();
        let rho = (c2 * self.g_hat_i + s2 * self.g_hat_ii) / k_hat;
        MixedMode {
            beta,
            delta_m,
            delta_em,
            k_m: self.mode_i.stiffness * k_hat,
            g_m,
            softening_rate: 2.0 / ((rho - 1.0) * delta_em),
        }
    }
}

impl MixedMode {
    /// Damage onset (eq. 3): `delta_m >= delta_em`, which is exactly the
    /// ellipse `(dI/delta_eI)^2 + (dII/delta_eII)^2 >= 1`. False for NaN.
    #[inline]
    pub fn onset(&self) -> bool {
        self.delta_m >= self.delta_em
    }

    /// Eq. 2: `D_trial = 1 - (delta_em/delta_m) exp(a (delta_em - delta_m))`
    /// past onset, 0 before (and for NaN), 1 at an infinite opening.
    ///
    /// Evaluated as `((delta_m - delta_em) - delta_em expm1(-a (delta_m - delta_em))) / delta_m`,
    /// the same value without the cancellation of `1 - ~1` just past onset:
    /// it is exactly 0 on the ellipse and `> 0` as soon as `delta_m > delta_em`.
    #[inline]
    pub fn damage_trial(&self) -> f64 {
        damage_trial(self.delta_m, self.delta_em, self.softening_rate)
    }

    /// Irreversible damage `max(d_previous, D_trial)` in `[0, 1]`
    /// (docs/model.md section 3); `d_previous` is clamped to `[0, 1]`, NaN counting as 0.
    #[inline]
    pub fn damage(&self, d_previous: f64) -> f64 {
        clamp_damage(d_previous).max(self.damage_trial())
    }

    /// Traction `K_m (1 - D) delta_m` \[Pa\] of the damaged bond (eq. 1 applied
    /// to the mixed law); `d` is clamped to `[0, 1]`. Past onset with
    /// `d = damage_trial()` this is `K_m delta_em exp(-a (delta_m - delta_em))`.
    /// A broken bond (`d = 1`) carries 0 even at an infinite opening.
    #[inline]
    pub fn traction(&self, d: f64) -> f64 {
        let intact = 1.0 - d.clamp(0.0, 1.0);
        if intact == 0.0 {
            0.0
        } else {
            self.k_m * intact * self.delta_m
        }
    }

    /// Energy per unit area [J/m^2] dissipated along a monotonic path of this
    /// mixity up to `delta_m`: the area under the traction curve minus the
    /// elastic part still stored (`T delta_m / 2`, unloading to the origin).
    ///
    /// Closed form of that difference (integrating eq. 2's exponential
    /// traction; `x = a (delta_m - delta_em)`):
    /// `G_m (1 - e^-x) - K_m delta_em (delta_m - delta_em) e^-x / 2`.
    /// 0 before onset, increasing, and `-> g_m` as `delta_m -> inf`.
    pub fn dissipated_energy(&self) -> f64 {
        if !self.onset() {
            return 0.0;
        }
        let excess = self.delta_m - self.delta_em;
        let x = self.softening_rate * excess;
        let decay = (-x).exp();
        // decay == 0 covers excess = inf (avoids 0 * inf).
        let still_released = if decay == 0.0 {
            0.0
        } else {
            0.5 * self.k_m * self.delta_em * excess * decay
        };
        (self.g_m * -(-x).exp_m1() - still_released).max(0.0)
    }
}

#[cfg(feature = "serde")]
mod repr {
    //! Serialised form of a law: its two pure modes, re-validated on the way in.

    use super::{MixedModeLaw, ModeParams};
    use crate::error::LawError;

    #[derive(serde::Serialize, serde::Deserialize)]
    pub struct LawRepr {
        mode_i: ModeParams,
        mode_ii: ModeParams,
    }

    impl From<MixedModeLaw> for LawRepr {
        fn from(law: MixedModeLaw) -> Self {
            Self {
                mode_i: law.mode_i,
                mode_ii: law.mode_ii,
            }
        }
    }

    impl TryFrom<LawRepr> for MixedModeLaw {
        type Error = LawError;
        fn try_from(repr: LawRepr) -> Result<Self, LawError> {
            Self::new(repr.mode_i, repr.mode_ii)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mode(k: f64, de: f64, g: f64) -> ModeParams {
        ModeParams {
            stiffness: k,
            delta_e: de,
            fracture_energy: g,
        }
    }

    /// Paper-like bond: K_I = 7.29e13 Pa/m, delta_eI = 1.795e-7 m, G_I = 158.6 J/m^2, alpha 8.
    fn paper_law() -> MixedModeLaw {
        let k = 182.29e9 / 2.5e-3;
        let de = 7.18e-5 * 2.5e-3;
        let g = 1.57 * 101.0;
        MixedModeLaw::new(mode(k, de, g), mode(k, 8.0 * de, 8.0 * g)).unwrap()
    }

    #[test]
    fn pure_mode_values_at_the_limits() {
        let law = paper_law();
        let (mi, mii) = (law.mode_i(), law.mode_ii());
        for (di, dii) in [(1e-7, 0.0), (1.0, 1e-300), (1e300, 1.0), (5e-324, 0.0)] {
            let s = law.mix(di, dii);
            assert_eq!(s.k_m, mi.stiffness);
            assert_eq!(s.delta_em, mi.delta_e);
            assert_eq!(s.g_m, mi.fracture_energy);
        }
        for (di, dii) in [
            (0.0, 1e-7),
            (0.0, 1e-300),
            (-1.0, 1.0),
            (1e-300, 1.0),
            (0.0, 5e-324),
        ] {
            let s = law.mix(di, dii);
            approx::assert_relative_eq!(s.k_m, mii.stiffness, max_relative = 1e-15);
            approx::assert_relative_eq!(s.delta_em, mii.delta_e, max_relative = 1e-15);
            approx::assert_relative_eq!(s.g_m, mii.fracture_energy, max_relative = 1e-15);
        }
    }

    #[test]
    fn beta_conventions() {
        let law = paper_law();
        assert_eq!(law.mix(0.0, 0.0).beta, 0.0);
        assert_eq!(law.mix(-1.0, 0.0).beta, 0.0);
        assert_eq!(law.mix(0.0, 1e-9).beta, f64::INFINITY);
        assert_eq!(law.mix(2.0, 1.0).beta, 0.5);
        assert_eq!(law.mix(1.0, 2.0).beta, 2.0);
        assert_eq!(law.mix(f64::INFINITY, f64::INFINITY).beta, 1.0);
        assert!(law.mix(f64::NAN, 1.0).beta.is_nan());
        assert_eq!(law.mix(0.0, 0.0).delta_m, 0.0);
    }

    #[test]
    fn mixed_formulas_match_eq_7_with_beta() {
        // Away from the limits, the beta-free forms equal eq. 7 written with beta.
        let law = paper_law();
        let (mi, mii) = (law.mode_i(), law.mode_ii());
        for beta in [0.01_f64, 0.3, 1.0, 3.0, 100.0] {
            let s = law.mix(1e-6, beta * 1e-6);
            let b2 = beta * beta;
            let (ei, eii) = (mi.delta_e, mii.delta_e);
            let k_m = ((mi.stiffness.powi(2) + b2 * mii.stiffness.powi(2)) / (1.0 + b2)).sqrt();
            let d_em = ei * eii * ((1.0 + b2) / (eii * eii + b2 * ei * ei)).sqrt();
            let g_m = (eii * eii * mi.fracture_energy + b2 * ei * ei * mii.fracture_energy)
                / (eii * eii + b2 * ei * ei);
            let a = 2.0 * k_m / (2.0 * g_m / d_em - k_m * d_em);
            approx::assert_relative_eq!(s.k_m, k_m, max_relative = 1e-13);
            approx::assert_relative_eq!(s.delta_em, d_em, max_relative = 1e-13);
            approx::assert_relative_eq!(s.g_m, g_m, max_relative = 1e-13);
            approx::assert_relative_eq!(s.softening_rate, a, max_relative = 1e-11);
            approx::assert_relative_eq!(s.delta_m, 1e-6 * (1.0 + b2).sqrt(), max_relative = 1e-15);
        }
    }

    #[test]
    fn closed_form_minimum_matches_golden_section() {
        // Random-ish parameter sets around the validity boundary.
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut valid, mut mixture_only) = (0, 0);
        for _ in 0..2000 {
            let k_i = 10f64.powf(-3.0 + 6.0 * next());
            let k_ii = 10f64.powf(-3.0 + 6.0 * next());
            let e_i = 10f64.powf(-2.0 + 4.0 * next());
            let e_ii = 10f64.powf(-2.0 + 4.0 * next());
            let g_i = 0.5 * k_i * e_i * e_i * (1.0 + 3.0 * next());
            let g_ii = 0.5 * k_ii * e_ii * e_ii * (1.0 + 3.0 * next());
            let law = MixedModeLaw {
                mode_i: mode(k_i, e_i, g_i),
                mode_ii: mode(k_ii, e_ii, g_ii),
                inv_k_i: 1.0 / k_i,
                kappa_max: k_ii / k_i,
                eps2: (e_i / e_ii).powi(2),
                g_hat_i: 2.0 * g_i / k_i / e_i / e_i,
                g_hat_ii: 2.0 * g_ii / k_i / e_ii / e_ii,
                onset: OnsetCriterion {
                    inv_delta_ei: 1.0 / e_i,
                    inv_delta_eii: 1.0 / e_ii,
                },
            };
            let dense = (0..=20_000)
                .map(|i| law.psi(f64::from(i) / 20_000.0, law.kappa_max))
                .fold(f64::INFINITY, f64::min);
            let golden = law.validity_margin(k_ii);
            let closed = law
                .worst_mixture()
                .map_or(f64::INFINITY, |(_, p)| p)
                .min(law.psi(0.0, law.kappa_max))
                .min(law.psi(1.0, law.kappa_max));
            let scale = 1.0 + law.g_hat_i.abs() + law.g_hat_ii.abs() + law.kappa_max;
            // The closed form is a true minimum: below every sample, equal to golden section.
            assert!(closed <= dense + 1e-12 * scale, "{closed} > {dense}");
            assert!(
                (golden - closed).abs() < 1e-9 * scale,
                "{golden} vs {closed}"
            );
            assert_eq!(
                MixedModeLaw::new(law.mode_i, law.mode_ii).is_ok(),
                closed > 0.0,
                "{:?} {closed}",
                (law.mode_i, law.mode_ii)
            );
            valid += usize::from(closed > 0.0);
            mixture_only += usize::from(
                closed <= 0.0
                    && law.psi(0.0, law.kappa_max) > 0.0
                    && law.psi(1.0, law.kappa_max) > 0.0,
            );
        }
        // The sample exercises all three outcomes.
        assert!(valid > 100 && valid < 1900, "{valid}");
        assert!(mixture_only > 10, "{mixture_only}");
    }

    #[test]
    fn fast_path_agrees_with_mixed_state() {
        let law = paper_law();
        let (ei, eii) = (law.mode_i().delta_e, law.mode_ii().delta_e);
        for k in 0..360 {
            let phi = f64::from(k).to_radians();
            for r in [0.5, 0.999_999, 1.0, 1.000_001, 2.0] {
                let (di, dii) = (r * ei * phi.cos(), r * eii * phi.sin());
                assert_eq!(law.damage(di, dii, 0.0), law.mix(di, dii).damage(0.0));
            }
        }
    }

    #[test]
    fn infinite_and_nan_openings() {
        let law = paper_law();
        assert_eq!(law.damage(f64::INFINITY, 0.0, 0.0), 1.0);
        assert_eq!(law.damage(0.0, f64::INFINITY, 0.0), 1.0);
        assert_eq!(law.damage(f64::INFINITY, f64::NEG_INFINITY, 0.2), 1.0);
        assert_eq!(law.damage(f64::NEG_INFINITY, 0.0, 0.3), 0.3);
        assert_eq!(law.damage(f64::NAN, 0.0, 0.3), 0.3);
        assert_eq!(law.damage(1.0, f64::NAN, 0.3), 0.3);
        assert_eq!(law.damage(f64::NAN, 1.0, 0.3), 0.3);
        assert_eq!(law.damage(f64::NAN, f64::NAN, f64::NAN), 0.0);
        assert_eq!(law.damage(0.0, 0.0, 7.0), 1.0);
        assert_eq!(law.damage(0.0, 0.0, -7.0), 0.0);
        let s = law.mix(f64::INFINITY, 0.0);
        assert_eq!(s.traction(s.damage_trial()), 0.0);
        assert_eq!(s.dissipated_energy(), s.g_m);
        let s = law.mix(f64::NAN, 0.0);
        assert!(!s.onset());
        assert_eq!(s.dissipated_energy(), 0.0);
    }

    #[test]
    fn k_ii_clamp() {
        let law = paper_law();
        let full = law.mix(1e-7, 1e-6);
        assert_eq!(law.mix_with_k_ii(1e-7, 1e-6, 1e30), full);
        assert_eq!(law.mix_with_k_ii(1e-7, 1e-6, f64::NAN), full);
        for k in [0.0, -1.0, f64::NEG_INFINITY, 1e-300] {
            let s = law.mix_with_k_ii(1e-7, 1e-6, k);
            assert_eq!(s, law.mix_with_k_ii(1e-7, 1e-6, MIN_PARAMETER));
            assert!(s.softening_rate.is_finite() && s.softening_rate > 0.0);
        }
    }
}
