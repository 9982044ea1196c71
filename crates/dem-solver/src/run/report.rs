//! What a [`Simulation`] reports beyond its samples: the diagnostics of an
//! unstable run, and the per-element fields of the VTK frames. Both are
//! evaluated at the current state, never read from what a pass cached.

use glam::{DMat3, DVec3};

use super::{Diagnostic, Sample, Simulation};
use crate::pass;

impl Simulation {
    pub(super) fn non_finite_diagnostic(&self, step: u64, time: f64, e: usize) -> Diagnostic {
        let el = &self.scene.elements;
        let mut details = vec![format!(
            "element {e}: position {:?}, velocity {:?}, force {:?}, torque {:?}, mass {:.4e} kg, inertia {:?}",
            el.position[e], el.velocity[e], el.force[e], el.torque[e], el.mass[e], el.inertia[e]
        )];
        details.extend(self.worst_bonds_of(e));
        Diagnostic {
            step,
            time_s: time,
            summary: format!("non-finite state at element {e}"),
            details,
        }
    }

    pub(super) fn energy_diagnostic(&self, s: &Sample, residual: f64) -> Diagnostic {
        let el = &self.scene.elements;
        let (e, ke) = (0..el.len())
            .map(|e| (e, 0.5 * el.mass[e] * el.velocity[e].length_squared()))
            .fold((0, -1.0), |a, b| if b.1 > a.1 { b } else { a });
        let mut details = vec![
            format!(
                "energy held {:.6e} J exceeds energy put in {:.6e} J by {:.3e} J ({:.2} %)",
                s.e_elastic_j
                    + s.e_kinetic_j
                    + s.w_damage_j
                    + s.w_closure_j
                    + s.w_friction_j
                    + s.w_damping_j,
                s.w_ext_j + self.run.ledger.e_initial,
                residual,
                100.0 * s.balance_error
            ),
            format!(
                "fastest element {e}: kinetic energy {ke:.4e} J, velocity {:?}, position {:?}",
                el.velocity[e], el.position[e]
            ),
        ];
        details.extend(self.worst_bonds_of(e));
        Diagnostic {
            step: s.step,
            time_s: s.time_s,
            summary: "energy growth: the run is unstable (time step too large for the stiffness?)"
                .into(),
            details,
        }
    }

    fn worst_bonds_of(&self, e: usize) -> Vec<String> {
        let bonds = &self.scene.bonds;
        let mut rows: Vec<(f64, String)> = self
            .scene
            .adjacency
            .of(e)
            .iter()
            .map(|&entry| {
                let k = (entry >> 1) as usize;
                let b = &bonds.constant[k];
                let f = pass::bond_force(&self.scene, k).length();
                let st = bonds.state(k);
                (
                    if f.is_finite() { f } else { f64::INFINITY },
                    format!(
                        "bond {} ({}-{}): |F| {f:.4e} N, D {:.6}, L0 {:.4e} m, R_beam {:.4e} m, closed {}",
                        bonds.source[k], b.i, b.j, st.damage, b.l0, b.r_beam, st.closure.closed
                    ),
                )
            })
            .collect();
        rows.sort_by(|a, b| b.0.total_cmp(&a.0));
        rows.into_iter().take(3).map(|r| r.1).collect()
    }

    /// Per-element fields for visualisation: displacement (m), rotation
    /// vector from the reference orientation (rad), mean damage of its bonds,
    /// and virial stress (Pa).
    pub fn element_fields(&self) -> ElementFields {
        let el = &self.scene.elements;
        let n = el.len();
        let mut damage = vec![0.0; n];
        for (e, d) in damage.iter_mut().enumerate() {
            let row = self.scene.adjacency.of(e);
            if !row.is_empty() {
                *d = row
                    .iter()
                    .map(|&en| self.scene.bonds.history[(en >> 1) as usize].damage)
                    .sum::<f64>()
                    / row.len() as f64;
            }
        }
        ElementFields {
            position: el.position.clone(),
            displacement: el
                .position
                .iter()
                .zip(&el.reference_position)
                .map(|(x, x0)| *x - *x0)
                .collect(),
            rotation: el
                .orientation
                .iter()
                .zip(&el.reference_orientation)
                .map(|(q, q0)| (*q * q0.inverse()).to_scaled_axis())
                .collect(),
            damage,
            stress: pass::element_stresses(&self.scene, &self.volume),
        }
    }
}

/// Per-element fields (see [`Simulation::element_fields`]).
#[derive(Clone, Debug, Default)]
pub struct ElementFields {
    /// Current positions (m).
    pub position: Vec<DVec3>,
    /// Displacement from the start of loading (m).
    pub displacement: Vec<DVec3>,
    /// Rotation vector from the start of loading (rad).
    pub rotation: Vec<DVec3>,
    /// Mean damage of the element's bonds.
    pub damage: Vec<f64>,
    /// Virial stress (Pa).
    pub stress: Vec<DMat3>,
}
