//! The scene's sensors evaluated at a step ([`dem_scene::Sensor`]): forces
//! of supports and bodies on the specimen, relative displacements and
//! strains between gauge points, the mean stress over a plane section,
//! bodies' displacements, energy terms. One
//! function per kind of reading, all pure over the element arrays.

use dem_scene::{EnergyTerm, Sensor};
use glam::DVec3;

use crate::fixture::Fixtures;
use crate::scene::Elements;

/// The ledger terms and kinetic energy a sensor may read (J).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energies {
    /// External work.
    pub w_ext: f64,
    /// Kinetic energy.
    pub e_kinetic: f64,
    /// Damage dissipation.
    pub w_damage: f64,
    /// Closure release.
    pub w_closure: f64,
    /// Friction.
    pub w_friction: f64,
    /// Damping.
    pub w_damping: f64,
}

/// Mean of `x` over `elements` along `u` (0 for no elements).
fn mean_along(x: &[DVec3], elements: &[u32], u: DVec3) -> f64 {
    if elements.is_empty() {
        return 0.0;
    }
    elements.iter().map(|&e| x[e as usize].dot(u)).sum::<f64>() / elements.len() as f64
}

/// Whether sensor `s` reads positions (evaluated before the step's drift,
/// with the positions the step's loads are computed at).
pub fn reads_positions(s: &Sensor) -> bool {
    matches!(s, Sensor::Relative { .. } | Sensor::BodyDisplacement { .. })
}

/// The value of sensor `s` at the current state (`fixtures`: the scene's
/// bodies and external loads; `energies`: the ledger after the step).
pub fn value(s: &Sensor, el: &Elements, fixtures: Option<&Fixtures>, energies: &Energies) -> f64 {
    let bodies = fixtures.map_or(&[][..], Fixtures::bodies);
    match s {
        Sensor::SetForce {
            elements,
            direction,
        } => -elements
            .iter()
            .map(|&e| el.force[e as usize].dot(*direction))
            .sum::<f64>(),
        Sensor::BodyForce { body, direction } => bodies[*body].force.dot(*direction),
        Sensor::BodyMoment { body, direction } => bodies[*body].moment.dot(*direction),
        Sensor::Relative {
            from,
            to,
            direction,
            strain,
        } => {
            let (x, x0, u) = (&el.position, &el.reference_position, *direction);
            let gap = mean_along(x, to, u) - mean_along(x, from, u);
            let gap0 = mean_along(x0, to, u) - mean_along(x0, from, u);
            if *strain {
                if gap0 != 0.0 {
                    (gap - gap0) / gap0
                } else {
                    0.0
                }
            } else {
                gap - gap0
            }
        }
        Sensor::SectionStress {
            side,
            direction,
            area,
        } => {
            // The loads of the side's own bonds and contacts cancel; what
            // is left, less the external loads, comes across the section.
            let external = |e: usize| fixtures.map_or(DVec3::ZERO, |f| f.external_force(e));
            let across: DVec3 = (side.iter())
                .map(|&e| el.force[e as usize] - external(e as usize))
                .sum();
            -across.dot(*direction) / area
        }
        Sensor::BodyDisplacement { body, direction } => bodies[*body].offset.dot(*direction),
        Sensor::Energy(term) => match term {
            EnergyTerm::WExt => energies.w_ext,
            EnergyTerm::EKinetic => energies.e_kinetic,
            EnergyTerm::WDamage => energies.w_damage,
            EnergyTerm::WClosure => energies.w_closure,
            EnergyTerm::WFriction => energies.w_friction,
            EnergyTerm::WDamping => energies.w_damping,
        },
    }
}
