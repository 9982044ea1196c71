//! The damage law of four bonds at once, in SIMD lanes (feature `lanes`):
//! [`damage_trial_x4`] past onset (and [`damage_trial_lanes`] for a short
//! quad), [`onset_x4`] the eq. 3 check. [`PastOnsetLaw`] packs the numbers
//! of a law that the lanes read.
//!
//! Past onset a bond's law is a chain of about a dozen divisions and square
//! roots (eq. 5-8, 2); in `wide::f64x4` lanes they
//! are done two or four at a time. Each lane performs exactly the IEEE
//! operations of the scalar [`ModeIIStiffness::weighted`],
//! [`MixedModeLaw::mix_with_k_ii`] and [`MixedMode::damage_trial`], in the
//! same order, so every lane is bit-identical to them. A lane whose inputs
//! are not finite, or that has no opening at all, is evaluated by the scalar
//! code instead (the special cases live there, once).
//!
//! [`MixedMode::damage_trial`]: crate::MixedMode::damage_trial

use wide::f64x4;

use crate::law::damage_trial;
use crate::{MIN_PARAMETER, MixedModeLaw, ModeIISplit, ModeIIStiffness, OnsetCriterion};

/// The numbers of one bond's law that [`damage_trial_x4`] reads, packed
/// together (72 bytes, from its [`MixedModeLaw`] and [`ModeIIStiffness`]):
/// `K_I^-1`, the law's `K_II`, `delta_eI`, `eps^2`, the two `g_hat` of
/// eq. 2 and the three mode II* stiffnesses of eq. 5-6.
///
/// Why apart: a solver reads a bond's law only past onset, a few bonds in
/// a block of neighbours. The 9 numbers lie over 120 of the 128 bytes of
/// a law with its stiffnesses (two or three cache lines per bond); packed,
/// neighbours past onset share lines too.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PastOnsetLaw {
    inv_k_i: f64,
    k_ii: f64,
    delta_ei: f64,
    eps2: f64,
    g_hat_i: f64,
    g_hat_ii: f64,
    k_shear: f64,
    k_bending: f64,
    k_torsion: f64,
}

impl PastOnsetLaw {
    /// The packed numbers of `law` with the mode II* stiffnesses `mode_ii`.
    pub fn new(law: &MixedModeLaw, mode_ii: &ModeIIStiffness) -> Self {
        PastOnsetLaw {
            inv_k_i: law.inv_k_i,
            k_ii: law.mode_ii.stiffness,
            delta_ei: law.mode_i.delta_e,
            eps2: law.eps2,
            g_hat_i: law.g_hat_i,
            g_hat_ii: law.g_hat_ii,
            k_shear: mode_ii.k_shear,
            k_bending: mode_ii.k_bending,
            k_torsion: mode_ii.k_torsion,
        }
    }
}

/// One bond's inputs to [`damage_trial_x4`].
#[derive(Clone, Copy, Debug)]
pub struct LawInput<'a> {
    /// The bond's law: read only by the lanes left to the scalar code.
    pub law: &'a MixedModeLaw,
    /// Its mode II* stiffnesses (as `law`).
    pub mode_ii: &'a ModeIIStiffness,
    /// `PastOnsetLaw::new(law, mode_ii)`, which the lanes read.
    pub packed: &'a PastOnsetLaw,
    /// Mode I* opening `delta_I*` (eq. 4) \[m\].
    pub delta_i: f64,
    /// What eq. 6 reads; the mode II* opening is
    /// `delta_shear_bending + delta_torsion` (eq. 5).
    pub split: ModeIISplit,
}

impl LawInput<'_> {
    /// The scalar evaluation that [`damage_trial_x4`] reproduces per lane:
    /// `law.mix_with_k_ii(delta_i, delta_II*, mode_ii.weighted(split)).damage_trial()`.
    #[inline]
    pub fn damage_trial(&self) -> f64 {
        let s = &self.split;
        self.law
            .mix_with_k_ii(
                self.delta_i,
                s.delta_shear_bending + s.delta_torsion,
                self.mode_ii.weighted(s),
            )
            .damage_trial()
    }
}

/// The four lanes of one input quantity, e.g. `lanes!(b, |k| k.delta_i)`.
macro_rules! lanes {
    ($b:expr, |$k:ident| $e:expr) => {{
        let f = |$k: &LawInput| $e;
        f64x4::from([f(&$b[0]), f(&$b[1]), f(&$b[2]), f(&$b[3])])
    }};
}

/// `share(x, y, both_zero)` of eq. 6 for finite `x, y >= 0`: `x / (x + y)`,
/// `both_zero` where the sum is 0.
#[inline(always)]
fn share(x: f64x4, y: f64x4, both_zero: f64x4) -> f64x4 {
    let sum = x + y;
    sum.simd_eq(f64x4::ZERO).select(both_zero, x / sum)
}

/// [`LawInput::damage_trial`] of four bonds, lane for lane bit-identical to it.
#[inline(always)]
pub fn damage_trial_x4(b: &[LawInput; 4]) -> [f64; 4] {
    damage_trial_lanes(b, 4)
}

/// [`damage_trial_x4`] of the first `n` lanes (`n <= 4`; the others are
/// 0): a short last quad, its missing lanes filled with copies of a used
/// one, costs the vector part of the law once and no scalar evaluation.
#[inline(always)]
pub fn damage_trial_lanes(b: &[LawInput; 4], n: usize) -> [f64; 4] {
    debug_assert!(
        b.iter()
            .all(|k| *k.packed == PastOnsetLaw::new(k.law, k.mode_ii)),
        "packed law of another law"
    );
    let zero = f64x4::ZERO;
    let one = f64x4::splat(1.0);
    let delta_i = lanes!(b, |k| k.delta_i);
    let shear = lanes!(b, |k| k.split.shear_force);
    let bending = lanes!(b, |k| k.split.bending_force);
    let d_sb = lanes!(b, |k| k.split.delta_shear_bending);
    let d_t = lanes!(b, |k| k.split.delta_torsion);
    let delta_ii = d_sb + d_t;
    let (d_i, d_ii) = (delta_i.simd_gt(zero).select(delta_i, zero), delta_ii.abs());
    // Lanes for the scalar code: a non-finite input (NaN magnitudes,
    // infinite limits), an overflowing sum or no opening at all.
    let finite = delta_i.is_finite()
        & shear.is_finite()
        & bending.is_finite()
        & d_sb.is_finite()
        & d_t.is_finite()
        & delta_ii.is_finite();
    // The eq. 6 sums overflow only for absurd forces (the scalar `share`
    // halves first there).
    let (shear, bending, d_sb_abs, d_t_abs) = (shear.abs(), bending.abs(), d_sb.abs(), d_t.abs());
    let sums_finite = (shear + bending).is_finite() & (d_t_abs + d_sb_abs).is_finite();
    let regular = finite & sums_finite & (d_i.simd_gt(zero) | d_ii.simd_gt(zero));

    // Eq. 5-6: K_II = (1 - f_t) K_sb + f_t K_torsion, K_sb = w K_shear + (1 - w) K_bending.
    let w_shear = share(shear, bending, f64x4::splat(0.5));
    let k_sb = w_shear * lanes!(b, |k| k.packed.k_shear)
        + (one - w_shear) * lanes!(b, |k| k.packed.k_bending);
    let f_torsion = share(d_t_abs, d_sb_abs, zero);
    let k_ii = (one - f_torsion) * k_sb + f_torsion * lanes!(b, |k| k.packed.k_torsion);
    // kappa = clamp(k_ii, MIN_PARAMETER, K_II of the law) / K_I.
    let kappa = k_ii
        .max(f64x4::splat(MIN_PARAMETER))
        .min(lanes!(b, |k| k.packed.k_ii))
        * lanes!(b, |k| k.packed.inv_k_i);

    // Eq. 7-8 (mix_kappa): the direction scaled by the larger component.
    let mode_i_first = d_i.simd_ge(d_ii);
    let big = mode_i_first.select(d_i, d_ii);
    let ratio = mode_i_first.select(d_ii, d_i) / big;
    let rr = ratio * ratio;
    let n2 = one + rr;
    let inv_n2 = one / n2;
    // u u / n2 and v v / n2 with (u, v) = (1, ratio) or (ratio, 1).
    let c2 = mode_i_first.select(inv_n2, rr * inv_n2);
    let s2 = mode_i_first.select(rr * inv_n2, inv_n2);
    let delta_m = big * n2.sqrt();

    // state(): delta_em, K_m, G_m and the softening rate of eq. 2.
    let eps2_s2 = lanes!(b, |k| k.packed.eps2) * s2;
    let q = c2 + eps2_s2;
    let delta_em = lanes!(b, |k| k.packed.delta_ei) / q.sqrt();
    let k_hat = (c2 + kappa * kappa * s2).sqrt();
    let rho =
        (c2 * lanes!(b, |k| k.packed.g_hat_i) + s2 * lanes!(b, |k| k.packed.g_hat_ii)) / k_hat;
    let softening_rate = f64x4::splat(2.0) / ((rho - one) * delta_em);

    let regular = regular.to_bitmask();
    let (delta_m, delta_em) = (delta_m.to_array(), delta_em.to_array());
    let softening_rate = softening_rate.to_array();
    let mut d = [0.0; 4];
    for (l, d) in d.iter_mut().enumerate().take(n) {
        *d = if regular & (1 << l) == 0 {
            b[l].damage_trial()
        } else {
            damage_trial(delta_m[l], delta_em[l], softening_rate[l])
        };
    }
    d
}

/// [`OnsetCriterion::measure`] of four bonds at the openings `delta_i`,
/// `delta_ii`, and its square root, the normalised opening
/// `kappa = delta_m / delta_em` of eq. 3: lane for lane bit-identical to
/// `measure` and `measure.sqrt()`.
#[inline(always)]
pub fn onset_x4(
    onsets: [&OnsetCriterion; 4],
    delta_i: [f64; 4],
    delta_ii: [f64; 4],
) -> ([f64; 4], [f64; 4]) {
    let f = |g: fn(&OnsetCriterion) -> f64| {
        f64x4::from([g(onsets[0]), g(onsets[1]), g(onsets[2]), g(onsets[3])])
    };
    let (delta_i, delta_ii) = (f64x4::from(delta_i), f64x4::from(delta_ii));
    let x_i = delta_i.simd_gt(f64x4::ZERO).select(delta_i, f64x4::ZERO) * f(|o| o.inv_delta_ei);
    let x_ii = delta_ii.abs() * f(|o| o.inv_delta_eii);
    let measure = x_i * x_i + x_ii * x_ii;
    (measure.to_array(), measure.sqrt().to_array())
}
