//! The time step of a scene (docs/model.md section 6): the largest frequency of
//! its bonds (and contacts) in explicit mode; in quasi-static mode the masses
//! scaled to the median element frequency first, then a Gershgorin bound.

use dem_geometry::InputError;

use super::{BondConst, Elements};
use crate::config::{MassFactorExcessSpec, SolverModeSpec, SolverSpec};
use crate::contact::ContactScene;

/// The time step for `solver` (s) and the mass scaling it rests on (none in
/// explicit mode). Scales the masses of `elements` in quasi-static mode;
/// refuses a mass factor above `max_mass_factor` unless the case caps it.
pub(super) fn time_step(
    solver: &SolverSpec,
    elements: &mut Elements,
    constant: &[BondConst],
    closure: bool,
    contact: Option<&ContactScene>,
) -> Result<(f64, MassScaling), InputError> {
    match solver.mode {
        SolverModeSpec::Explicit => {
            let mut w = max_frequency(elements, constant, closure);
            if let Some(c) = contact {
                w = w.max(contact_max_frequency(c, elements));
            }
            Ok((solver.time_step_safety / w, MassScaling::NONE))
        }
        SolverModeSpec::QuasiStatic => {
            let q = &solver.quasi_static;
            let scaling = if q.mass_scaling {
                let m = scale_masses(elements, constant, closure, contact, q.max_mass_factor);
                if m.capped > 0 && q.mass_factor_excess == MassFactorExcessSpec::Refuse {
                    let (e, needed) = m.worst;
                    return Err(mass_factor_error(
                        e,
                        needed,
                        q.max_mass_factor,
                        constant,
                        closure,
                    ));
                }
                m
            } else {
                MassScaling::NONE
            };
            let w = element_frequencies(elements, constant, closure, contact)
                .iter()
                .fold(0.0f64, |w, (t, r)| w.max(*t).max(*r));
            Ok((q.time_step_fraction * 2.0 / (2.0 * w).sqrt(), scaling))
        }
    }
}

/// Largest `sqrt(k/m)` over bonds, axial and rotational (docs/model.md section 6):
/// axial and shear stiffness against the lighter element, bending and torsion
/// against the smaller principal inertia. With closure, the compressive axial
/// stiffness may reach `E A_vorono / L0`, so the larger area is used: the step
/// stays valid however the damage evolves (damage only lowers stiffness).
pub fn max_frequency(elements: &Elements, constant: &[BondConst], closure: bool) -> f64 {
    let mut w2 = 0.0f64;
    for b in constant {
        let (i, j) = (b.i as usize, b.j as usize);
        let m = elements.mass[i].min(elements.mass[j]);
        let ii = elements.inertia[i]
            .min_element()
            .min(elements.inertia[j].min_element());
        w2 = w2
            .max(translational_stiffness(b, closure) / m)
            .max(rotational_stiffness(b) / ii);
    }
    w2.sqrt()
}

/// The larger of a bond's axial and shear stiffness (`E A / L0`,
/// `12 E I / L0^3`), with the closure area when closure is on: what the
/// frequency bounds and the mass scaling count per bond.
fn translational_stiffness(b: &BondConst, closure: bool) -> f64 {
    let s = b.section();
    let area = if closure {
        s.area.max(b.a_closure)
    } else {
        s.area
    };
    (s.e * area / s.l0).max(12.0 * s.e * s.i / (s.l0 * s.l0 * s.l0))
}

/// The larger of a bond's bending and torsion stiffness (`4 E I / L0`,
/// `G J / L0`).
fn rotational_stiffness(b: &BondConst) -> f64 {
    let s = b.section();
    (4.0 * s.e * s.i / s.l0).max(s.g * s.j / s.l0)
}

/// Per element, the squared frequencies `sum_b k_b / m` (translation: axial
/// or shear stiffness over the mass) and `sum_b k_b / I_min` (rotation:
/// bending or torsion stiffness over the smallest principal inertia).
///
/// With contacts, each element also gets, per facet neighbour, the largest
/// contact stiffness it can see ([`ContactScene::element_frequencies`]): the
/// bound holds when every neighbour presses on it.
fn element_frequencies(
    elements: &Elements,
    constant: &[BondConst],
    closure: bool,
    contact: Option<&ContactScene>,
) -> Vec<(f64, f64)> {
    let mut k = vec![(0.0f64, 0.0f64); elements.len()];
    for b in constant {
        let k_t = translational_stiffness(b, closure);
        let k_r = rotational_stiffness(b);
        for e in [b.i as usize, b.j as usize] {
            k[e].0 += k_t;
            k[e].1 += k_r;
        }
    }
    let mut w: Vec<(f64, f64)> = k
        .iter()
        .enumerate()
        .map(|(e, (kt, kr))| {
            (
                kt / elements.mass[e],
                kr / elements.inertia[e].min_element(),
            )
        })
        .collect();
    if let Some(c) = contact {
        for (w, (t, r, n)) in w.iter_mut().zip(c.element_frequencies(elements)) {
            w.0 += f64::from(n) * t;
            w.1 += f64::from(n) * r;
        }
    }
    w
}

/// Largest `sqrt(k/m)` of one contact (the explicit-mode counterpart of
/// [`max_frequency`]): the largest contact stiffness each element can see,
/// against its mass and, with the lever arm of its bounding radius, against
/// its smallest principal inertia.
pub fn contact_max_frequency(contact: &ContactScene, elements: &Elements) -> f64 {
    contact
        .element_frequencies(elements)
        .iter()
        .fold(0.0f64, |w, (t, r, _)| w.max(*t).max(*r))
        .sqrt()
}

/// Gershgorin-type bound on the highest angular frequency of the lattice:
/// `omega^2 <= 2 max_e sum_b k_b / m_e` (each bond puts `k` on the diagonal
/// and `-k` off it), over translation and rotation.
pub fn frequency_bound(elements: &Elements, constant: &[BondConst], closure: bool) -> f64 {
    (element_frequencies(elements, constant, closure, None)
        .iter()
        .fold(0.0f64, |w, (t, r)| w.max(*t).max(*r))
        * 2.0)
        .sqrt()
}

/// Mass scaling of the quasi-static mode: the mass and inertia of every
/// element whose frequency exceeds the median are raised to bring it to the
/// median, by at most `max_factor`.
pub(super) struct MassScaling {
    /// Total mass over the true one.
    pub(super) total_ratio: f64,
    /// Largest factor applied to one element.
    pub(super) max_factor: f64,
    /// Elements that needed more than `max_factor` (they got `max_factor`).
    pub(super) capped: usize,
    /// The element needing the largest factor, and that factor.
    worst: (usize, f64),
}

impl MassScaling {
    const NONE: MassScaling = MassScaling {
        total_ratio: 1.0,
        max_factor: 1.0,
        capped: 0,
        worst: (0, 1.0),
    };
}

fn scale_masses(
    elements: &mut Elements,
    constant: &[BondConst],
    closure: bool,
    contact: Option<&ContactScene>,
    max_factor: f64,
) -> MassScaling {
    let w = element_frequencies(elements, constant, closure, contact);
    let mut out = MassScaling::NONE;
    if w.is_empty() {
        return out;
    }
    let mut peak: Vec<f64> = w.iter().map(|(t, r)| t.max(*r)).collect();
    peak.sort_by(f64::total_cmp);
    let median = peak[peak.len() / 2];
    let before: f64 = elements.mass.iter().sum();
    for (e, (t, r)) in w.iter().enumerate() {
        let needed = t.max(*r) / median;
        if needed > out.worst.1 {
            out.worst = (e, needed);
        }
        if needed > 1.0 {
            let f = needed.min(max_factor);
            out.capped += usize::from(needed > max_factor);
            out.max_factor = out.max_factor.max(f);
            elements.mass[e] *= f;
            elements.inertia[e] *= f;
        }
    }
    out.total_ratio = elements.mass.iter().sum::<f64>() / before;
    out
}

/// The refusal of a mass factor above `max_mass_factor`, naming the element
/// and its stiffest bond (by [`translational_stiffness`], as the mass
/// scaling counts it).
fn mass_factor_error(
    e: usize,
    needed: f64,
    max: f64,
    constant: &[BondConst],
    closure: bool,
) -> InputError {
    let stiffness = |b: &BondConst| translational_stiffness(b, closure);
    let mut l0: Vec<f64> = constant.iter().map(|b| b.l0).collect();
    l0.sort_by(f64::total_cmp);
    let median_l0 = l0.get(l0.len() / 2).copied().unwrap_or(f64::NAN);
    let stiffest = constant
        .iter()
        .enumerate()
        .filter(|(_, b)| b.i as usize == e || b.j as usize == e)
        .max_by(|a, b| stiffness(a.1).total_cmp(&stiffness(b.1)));
    let bond = match stiffest {
        Some((k, b)) => format!(
            "; its stiffest bond is bond {k} (elements {}-{}, L0 = {:.4e} m = {:.3e} x the median L0)",
            b.i,
            b.j,
            b.l0,
            b.l0 / median_l0
        ),
        None => String::new(),
    };
    InputError {
        path: "solver.quasi_static.max_mass_factor".into(),
        reason: format!(
            "element {e} would need its mass scaled by {needed:.3e} to come down to the median \
             frequency, above max_mass_factor = {max}{bond}. So heavy an element lags the loading \
             (the result is no longer quasi-static). Use `solver.mode: explicit`, \
             `mass_factor_excess: cap` (that element keeps a higher frequency: a smaller time \
             step), or a larger max_mass_factor"
        ),
    }
}
