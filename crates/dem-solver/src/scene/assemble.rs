//! [`Scene::assemble`]: a prepared specimen and the case's options in, the
//! scene's arrays and plain parameters out, in named stages. Every problem
//! is returned with its JSON path before anything runs.

use dem_beam::{BeamSection, BondAnchors};
use dem_closure::closure::ClosureMoments;
use dem_closure::prestress::RestLength;
use dem_damage::{AreaRatio, BondGeometry, BondMaterial, ModeIIFactors, SnapBack};
use dem_geometry::{InputError, Specimen};

use super::time_step::{MassScaling, time_step};
use super::{
    BondConst, BondLaw, Components, Damping, Elements, INVALID_LAW, Platens, Scene, SceneParams,
    role,
};
use crate::config::{
    AreaRatioSpec, ClosureAreaSpec, ClosureMomentsSpec, DamageSpec, DampingSpec, Eq6MagnitudesSpec,
    MaterialSpec, ModelSpec, PlatenSpec, SnapBackSpec, SolverSpec,
};
use crate::contact::ContactScene;

/// Detailed messages of invalid bond laws before a summary line.
const LAW_ERRORS_LISTED: usize = 5;

impl Scene {
    /// Assembles the scene. Every problem is returned with its JSON path:
    /// a bond whose law is invalid (e.g. `2 G <= K delta_e^2` for a long
    /// bond), or too many bonds capped by `snap_back: cap_strength`, is
    /// refused here, before any step.
    pub fn assemble(
        specimen: &Specimen,
        material: &MaterialSpec,
        model: &ModelSpec,
        solver: &SolverSpec,
        platens: PlatenSpec,
    ) -> Result<Scene, Vec<InputError>> {
        let components = Components {
            damage: model.damage.is_some(),
            closure: model.closure.is_some(),
            prestress: model.prestress.is_some(),
            contact: model.contact.is_some(),
        };
        let mut errors = specimen_errors(specimen);
        let mut elements = element_state(specimen, material.density);
        let bonds = bond_records(specimen, material, model, components);
        errors.extend(bonds.errors);
        if !errors.is_empty() {
            return Err(errors);
        }
        let contact = match &model.contact {
            Some(spec) => Some(ContactScene::new(
                specimen,
                spec,
                material,
                &bonds.constant,
                components.closure,
            )?),
            None => None,
        };
        let (dt, mass_scaling) = time_step(
            solver,
            &mut elements,
            &bonds.constant,
            components.closure,
            contact.as_ref(),
        )
        .map_err(|e| vec![e])?;
        let params = scene_params(SceneInputs {
            specimen,
            material,
            model,
            solver,
            platens,
            components,
            elements: &elements,
            capped_bonds: bonds.capped,
            dt,
            mass_scaling,
        });
        let mut scene = Scene::from_parts(elements, bonds.constant, bonds.law, params);
        scene.contact = contact;
        Ok(scene)
    }
}

/// Stage 1: what makes a specimen unusable whatever the case: no element,
/// no bond, an empty element set.
fn specimen_errors(specimen: &Specimen) -> Vec<InputError> {
    let mut errors = Vec::new();
    if specimen.elements.is_empty() {
        errors.push(InputError {
            path: "specimen".into(),
            reason: "the specimen has no element".into(),
        });
    }
    if specimen.bonds.is_empty() {
        errors.push(InputError {
            path: "specimen".into(),
            reason: "the specimen has no bond".into(),
        });
    }
    for (name, list) in specimen.sets.builtin() {
        if list.is_empty() {
            errors.push(InputError {
                path: "specimen.sets".into(),
                reason: format!("the element set `{name}` is empty"),
            });
        }
    }
    errors
}

/// Stage 2: the elements at rest where the specimen put them, with their
/// masses for `density` and their roles: the specimen's sets, and the
/// lateral strain layers (within one mean sphere diameter of the x and z
/// faces of the box).
fn element_state(specimen: &Specimen, density: f64) -> Elements {
    let el = &specimen.elements;
    let mut roles = specimen.sets.codes(el.len());
    let layer = 2.0 * specimen.packing.mean_radius;
    let (lo, hi) = (specimen.domain.box_min, specimen.domain.box_max);
    // The layers of the specimen as prepared (the domain's box), before a
    // `specimen.rotation`.
    let back = specimen
        .spec
        .rotation
        .map_or(glam::DQuat::IDENTITY, |r| r.quat().inverse());
    for (r, x) in roles.iter_mut().zip(&el.centroid) {
        let x = back * *x;
        for (axis, low, high) in [
            (0, role::SIDE_X_LOW, role::SIDE_X_HIGH),
            (2, role::SIDE_Z_LOW, role::SIDE_Z_HIGH),
        ] {
            if x[axis] - lo[axis] < layer {
                *r |= low;
            }
            if hi[axis] - x[axis] < layer {
                *r |= high;
            }
        }
    }
    Elements::at_rest(
        el.centroid.clone(),
        el.orientation.clone(),
        el.volume.iter().map(|v| v * density).collect(),
        el.inertia.iter().map(|i| *i * density).collect(),
        roles,
    )
}

/// What stage 3 makes of the specimen's bonds.
struct BondRecords {
    constant: Vec<BondConst>,
    /// One law per bond in damage scenes, empty otherwise.
    law: Vec<BondLaw>,
    /// Bonds whose onset opening `snap_back: cap_strength` lowered.
    capped: usize,
    errors: Vec<InputError>,
}

/// Stage 3: each bond's constants (section, anchors, rest length, closure
/// area) and, in damage scenes, its law (eq. 1-8), with the
/// `material.stiff_bonds` factor on `E0` folded in so the step loop is the
/// same with or without it. Invalid laws and a capped share above
/// `model.damage.max_capped_fraction` are errors.
fn bond_records(
    specimen: &Specimen,
    material: &MaterialSpec,
    model: &ModelSpec,
    components: Components,
) -> BondRecords {
    let (el, b) = (&specimen.elements, &specimen.bonds);
    let nb = b.len();
    let rest = if components.prestress {
        RestLength::Prestressed
    } else {
        RestLength::Initial
    };
    let closure_area = model
        .closure
        .as_ref()
        .map_or(ClosureAreaSpec::Vorono, |c| c.area);
    let e_factor = material.stiff_bonds.as_ref().map(|s| s.factors(nb));
    let material_law = model.damage.as_ref().map(|d| bond_material(material, d));
    let snap_back = match model.damage.as_ref().map(|d| d.snap_back) {
        Some(SnapBackSpec::CapStrength) => SnapBack::CapStrength,
        _ => SnapBack::Refuse,
    };
    let mut out = BondRecords {
        constant: Vec::with_capacity(nb),
        law: Vec::with_capacity(if components.damage { nb } else { 0 }),
        capped: 0,
        errors: Vec::new(),
    };
    let mut law_errors = LawErrors::default();
    for k in 0..nb {
        let (i, j) = (b.i[k] as usize, b.j[k] as usize);
        let l0 = rest.of(b.l0[k], b.l0_free[k]);
        let r_beam = b.r_beam(k, material.r_mu);
        let factor = e_factor.as_ref().map_or(1.0, |f| f[k]);
        let e0 = factor * material.e_mu;
        let section = BeamSection::circular(e0, material.nu_mu, r_beam, l0);
        let anchors = BondAnchors::new(
            el.centroid[i],
            el.orientation[i],
            el.centroid[j],
            el.orientation[j],
        );
        let a_closure = match closure_area {
            ClosureAreaSpec::Vorono => b.a_vorono[k],
            ClosureAreaSpec::Beam => section.area,
        };
        out.constant.push(BondConst::new(
            i as u32, j as u32, anchors, &section, r_beam, a_closure,
        ));
        let Some(m) = &material_law else { continue };
        let geometry = BondGeometry {
            l0,
            a_beam: section.area,
            a_vorono: b.a_vorono[k],
        };
        match (BondMaterial { e0, ..*m }).bond_law_with(&geometry, snap_back) {
            Ok((law, mode_ii, capped)) => {
                out.capped += usize::from(capped);
                out.law.push(BondLaw { law, mode_ii });
            }
            Err(e) => law_errors.add(k, (i, j), &geometry, factor, &e.to_string()),
        }
    }
    out.errors = law_errors.finish();
    if let Some(d) = &model.damage {
        out.errors.extend(capped_share_error(out.capped, nb, d));
    }
    out
}

/// The case's law parameters as `dem-damage` takes them (eq. 1-8), for a
/// bond of `E0 = e_mu` (a stiff bond's `E0` is set per bond).
fn bond_material(material: &MaterialSpec, d: &DamageSpec) -> BondMaterial {
    BondMaterial {
        e0: material.e_mu,
        nu: material.nu_mu,
        eps_ei: d.eps_ei,
        g_fi: d.g_fi,
        alpha: d.alpha,
        area_ratio: match d.area_ratio {
            AreaRatioSpec::VoronoiOverBeam => AreaRatio::VoronoiOverBeam,
            AreaRatioSpec::BeamOverVoronoi => AreaRatio::BeamOverVoronoi,
        },
        mode_ii_stiffness: ModeIIFactors {
            shear: d.mode_ii_stiffness.shear,
            bending: d.mode_ii_stiffness.bending,
            torsion: d.mode_ii_stiffness.torsion,
        },
    }
}

/// The refusal of more capped bonds than `model.damage.max_capped_fraction`
/// allows: a capped bond is weaker than the case's law (its onset opening
/// lowered to `sqrt(G/K)`), so beyond a few the lattice is not the material
/// the case describes.
fn capped_share_error(capped: usize, bonds: usize, d: &DamageSpec) -> Option<InputError> {
    let allowed = d.max_capped_fraction * bonds as f64;
    (capped as f64 > allowed).then(|| InputError {
        path: "model.damage.max_capped_fraction".into(),
        reason: format!(
            "{capped} of {bonds} bonds ({:.2} %) would have their strength capped by \
             `snap_back: cap_strength` (their law snaps back: 2 G <= K delta_e^2), more than \
             max_capped_fraction = {} allows: the lattice would be weaker than the law of \
             `model.damage`. A finer packing shortens the bonds and a larger g_fi or smaller \
             eps_ei lets them soften; set max_capped_fraction (up to 1) to run it anyway",
            100.0 * capped as f64 / bonds as f64,
            d.max_capped_fraction
        ),
    })
}

/// Invalid bond laws: the first [`LAW_ERRORS_LISTED`] in detail, then a
/// count. A stiff bond's law fails because of its factor, so its error
/// names `material.stiff_bonds.factor`.
#[derive(Default)]
struct LawErrors {
    errors: Vec<InputError>,
    count: usize,
    stiff: usize,
}

impl LawErrors {
    fn add(&mut self, k: usize, (i, j): (usize, usize), g: &BondGeometry, factor: f64, e: &str) {
        self.count += 1;
        self.stiff += usize::from(factor != 1.0);
        if self.count > LAW_ERRORS_LISTED {
            return;
        }
        let (l0, ratio) = (g.l0, g.a_vorono / g.a_beam);
        self.errors.push(if factor == 1.0 {
            InputError {
                path: "model.damage.g_fi".into(),
                reason: format!(
                    "bond {k} (elements {i}-{j}, L0 = {l0:.4e} m, A_vorono/A_beam = {ratio:.3}) has {INVALID_LAW}: {e} (a finer packing shortens the bonds; `snap_back: cap_strength` lowers the strength of such bonds instead)"
                ),
            }
        } else {
            InputError {
                path: "material.stiff_bonds.factor".into(),
                reason: format!(
                    "stiff bond {k} (elements {i}-{j}, E0 = {factor} x e_mu, L0 = {l0:.4e} m, A_vorono/A_beam = {ratio:.3}) has {INVALID_LAW}: {e} (its K = E0/L0 grew with the factor, its fracture energy did not; `model.damage.snap_back: cap_strength` lowers the strength of such bonds instead)"
                ),
            }
        });
    }

    fn finish(mut self) -> Vec<InputError> {
        let (count, stiff) = (self.count, self.stiff);
        if count > LAW_ERRORS_LISTED {
            self.errors.push(InputError {
                path: if stiff == count {
                    "material.stiff_bonds.factor".into()
                } else {
                    "model.damage.g_fi".into()
                },
                reason: if stiff > 0 {
                    format!("{count} bonds in all have {INVALID_LAW} ({stiff} of them stiff bonds)")
                } else {
                    format!("{count} bonds in all have {INVALID_LAW}")
                },
            });
        }
        self.errors
    }
}

/// What the last stage reads.
struct SceneInputs<'a> {
    specimen: &'a Specimen,
    material: &'a MaterialSpec,
    model: &'a ModelSpec,
    solver: &'a SolverSpec,
    platens: PlatenSpec,
    components: Components,
    elements: &'a Elements,
    capped_bonds: usize,
    dt: f64,
    mass_scaling: MassScaling,
}

/// Stage 5: the case's options as the scene's plain values, with the
/// specimen's measures and the time step. Viscous damping is tuned on the
/// lowest axial mode of the specimen (fixed-free bar estimate,
/// `omega = pi c / (2 H)`, `c` the wave speed of the estimated modulus).
fn scene_params(s: SceneInputs) -> SceneParams {
    let domain = &s.specimen.domain;
    let height = domain.box_max.y - domain.box_min.y;
    let total_mass: f64 = s.elements.mass.iter().sum();
    let volume = (domain.box_max - domain.box_min).element_product();
    let wave_speed = (estimate_modulus(s.material) / (total_mass / volume)).sqrt();
    let omega_ref = std::f64::consts::PI * wave_speed / (2.0 * height);
    let damage = s.model.damage.as_ref();
    let closure = s.model.closure.as_ref();
    SceneParams {
        components: s.components,
        closure_moments: match closure.map(|c| c.moments) {
            Some(ClosureMomentsSpec::Intact) => ClosureMoments::Intact,
            _ => ClosureMoments::LockedAtClosure,
        },
        closure_friction: closure.and_then(|c| c.friction_coefficient),
        eq6_norm: damage.map(|d| d.eq6_magnitudes) != Some(Eq6MagnitudesSpec::ComponentSum),
        capped_bonds: s.capped_bonds,
        damping: match s.solver.damping {
            DampingSpec::None => Damping::None,
            DampingSpec::Local { coefficient } => Damping::Local { coefficient },
            DampingSpec::Viscous { ratio } => Damping::Viscous {
                c: 2.0 * ratio * omega_ref,
            },
        },
        platens: match s.platens {
            PlatenSpec::Glued => Platens::Glued,
            PlatenSpec::Sliding => Platens::Sliding,
            PlatenSpec::None => Platens::None,
        },
        net_section_area: domain.net_section_area,
        gauge_length: domain.gauge_length,
        height,
        dt: s.dt,
        transit_time: height / wave_speed,
        mass_scaling: s.mass_scaling.total_ratio,
        max_mass_factor: s.mass_scaling.max_factor,
        mass_capped_elements: s.mass_scaling.capped,
        critical: s.solver.quasi_static.critical,
    }
}

/// Macroscopic modulus estimate from the lattice values (docs/model.md section 2:
/// `E_M / E_mu` about 0.21 at `r_mu = 0.6`, scaling about as `r_mu^2`);
/// only used to size viscous damping and report expectations.
pub fn estimate_modulus(material: &MaterialSpec) -> f64 {
    material.e_mu * 0.208 * (material.r_mu / 0.6).powi(2)
}
