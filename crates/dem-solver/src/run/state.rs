//! The mutable state of a [`Simulation`], defined once: [`RunState`] is
//! held as it is by the simulation, and [`SimState`] (what a checkpoint
//! holds) is that record plus copies of the scene's mutable arrays, taken
//! and put back by one pair of functions the compiler checks field by
//! field (exhaustive struct literals and destructuring).

use glam::{DMat3, DQuat, DVec3};

use super::Simulation;
use crate::loading::Controller;
use crate::scene::{BondState, Elements};

/// Where [`Simulation::run`] stands between steps (part of the state, so a
/// resumed run samples exactly as an uninterrupted one).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub(super) struct RunCursor {
    pub(super) last_strain: f64,
    pub(super) last_step: u64,
    pub(super) force_sample: bool,
    /// The sampled sensor's value at the last sample (`output.sample_on`).
    pub(super) last_sensor: f64,
}

impl Default for RunCursor {
    fn default() -> Self {
        RunCursor {
            last_strain: f64::NEG_INFINITY,
            last_step: 0,
            force_sample: true,
            last_sensor: f64::NEG_INFINITY,
        }
    }
}

/// The energies booked since the start of loading (J), and the scale of
/// the balance error.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub(super) struct Ledger {
    pub(super) w_ext: f64,
    pub(super) w_damage: f64,
    pub(super) w_released: f64,
    pub(super) w_friction: f64,
    pub(super) w_damping: f64,
    /// The damping work of the second half kick of the last step, booked
    /// with the next full step.
    pub(super) w_damping_pending: f64,
    pub(super) e_initial: f64,
    pub(super) scale: f64,
}

/// The last measured gauge strain and net-section stress (Pa).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub(super) struct Measure {
    pub(super) strain: f64,
    pub(super) stress: f64,
}

/// The simulation's own mutable state (the scene's arrays apart): held by
/// [`Simulation`] as this one record, saved and restored whole.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub(super) struct RunState {
    /// Steps of loading taken.
    pub(super) step: u64,
    /// Time since the start of loading (s).
    pub(super) time: f64,
    pub(super) ledger: Ledger,
    pub(super) last: Measure,
    /// Gauge gaps (y, x, z) at the start of loading (m).
    pub(super) gauge_gap0: [f64; 3],
    pub(super) law_evaluations: u64,
    /// Bond-steps past onset so far, and the most bonds past onset in one pass.
    pub(super) past_onset: u64,
    pub(super) max_past_onset: u64,
    /// Bonds broken so far.
    pub(super) broken: u64,
    /// No half kick has been taken since the reference state (the next
    /// step's first half kick has nothing to complete).
    pub(super) fresh: bool,
    /// Mean internal stress at the start of loading (Pa).
    pub(super) mean_prestress: f64,
    /// Quasi-static mode: current platen speed factor, and the largest bond
    /// criticality and the critical bonds of the last pass.
    pub(super) speed_factor: f64,
    pub(super) criticality: f64,
    pub(super) critical_bonds: u64,
    pub(super) cursor: RunCursor,
    pub(super) controller: Controller,
    /// The sensors' values at the last step (`output.sensors` order).
    pub(super) sensors: Vec<f64>,
}

impl RunState {
    /// The state before the reference is set: nothing taken, nothing booked.
    pub(super) fn start(controller: Controller, sensors: Vec<f64>) -> Self {
        RunState {
            step: 0,
            time: 0.0,
            ledger: Ledger::default(),
            last: Measure::default(),
            gauge_gap0: [0.0; 3],
            law_evaluations: 0,
            past_onset: 0,
            max_past_onset: 0,
            broken: 0,
            fresh: true,
            mean_prestress: 0.0,
            speed_factor: 1.0,
            criticality: 0.0,
            critical_bonds: 0,
            cursor: RunCursor::default(),
            controller,
            sensors,
        }
    }
}

/// The mutable per-element arrays of the scene (the rotation matrices are
/// rebuilt from the orientations).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct ElementState {
    position: Vec<DVec3>,
    velocity: Vec<DVec3>,
    orientation: Vec<DQuat>,
    angular_momentum: Vec<DVec3>,
    force: Vec<DVec3>,
    torque: Vec<DVec3>,
    reference_position: Vec<DVec3>,
    reference_orientation: Vec<DQuat>,
}

impl ElementState {
    fn of(el: &Elements) -> Self {
        ElementState {
            position: el.position.clone(),
            velocity: el.velocity.clone(),
            orientation: el.orientation.clone(),
            angular_momentum: el.angular_momentum.clone(),
            force: el.force.clone(),
            torque: el.torque.clone(),
            reference_position: el.reference_position.clone(),
            reference_orientation: el.reference_orientation.clone(),
        }
    }

    /// Puts the arrays into `el`; refuses (and leaves `el` as it is) when
    /// any has another length than `el`'s elements.
    fn put(self, el: &mut Elements) -> Result<(), String> {
        let ElementState {
            position,
            velocity,
            orientation,
            angular_momentum,
            force,
            torque,
            reference_position,
            reference_orientation,
        } = self;
        let lengths = [
            position.len(),
            velocity.len(),
            orientation.len(),
            angular_momentum.len(),
            force.len(),
            torque.len(),
            reference_position.len(),
            reference_orientation.len(),
        ];
        let n = el.len();
        if let Some(bad) = lengths.iter().find(|&&k| k != n) {
            return Err(format!("the state has {bad} elements, the scene {n}"));
        }
        el.rotation = orientation.iter().map(|q| DMat3::from_quat(*q)).collect();
        el.position = position;
        el.velocity = velocity;
        el.orientation = orientation;
        el.angular_momentum = angular_momentum;
        el.force = force;
        el.torque = torque;
        el.reference_position = reference_position;
        el.reference_orientation = reference_orientation;
        Ok(())
    }
}

/// The contacts' part of the state: the friction history, the narrow-phase
/// evaluations so far and the active contacts of the last evaluation.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct ContactState {
    history: dem_contact::ContactHistory,
    evaluations: u64,
    active: u64,
}

/// The whole mutable state of a [`Simulation`]: what a checkpoint holds.
/// Together with the case and the specimen it was built from, restoring it
/// continues the run bit for bit.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SimState {
    run: RunState,
    elements: ElementState,
    rest_length: Vec<f64>,
    bonds: Vec<BondState>,
    contact: Option<ContactState>,
    fixtures: Option<crate::fixture::FixtureState>,
}

impl Simulation {
    /// The whole mutable state, for a checkpoint.
    pub fn state(&self) -> SimState {
        SimState {
            run: self.run.clone(),
            elements: ElementState::of(&self.scene.elements),
            rest_length: self.scene.bonds.constant.iter().map(|b| b.l0).collect(),
            bonds: self.scene.bonds.states(),
            contact: self.scene.contact.as_ref().map(|c| ContactState {
                history: c.history().clone(),
                evaluations: c.evaluations,
                active: c.active,
            }),
            fixtures: self.scene.fixtures.as_ref().map(|f| f.state()),
        }
    }

    /// Restores a state taken by [`Simulation::state`] on a simulation built
    /// from the same case and specimen. Refuses a state of another size
    /// (leaving the simulation as it was).
    pub fn restore(&mut self, s: SimState) -> Result<(), String> {
        let SimState {
            run,
            elements,
            rest_length,
            bonds,
            contact,
            fixtures,
        } = s;
        let (n, nb) = (self.scene.elements.len(), self.scene.bonds.len());
        if bonds.len() != nb || rest_length.len() != nb {
            return Err(format!(
                "the state has {} bonds, the scene {nb}",
                bonds.len()
            ));
        }
        if contact.is_some() != self.scene.contact.is_some() {
            return Err(format!(
                "the state {} contacts, the scene {}",
                if contact.is_some() { "has" } else { "has no" },
                if self.scene.contact.is_some() {
                    "has"
                } else {
                    "has none"
                }
            ));
        }
        if let Some(c) = &contact
            && c.history.pairs().iter().any(|p| p[1] as usize >= n)
        {
            return Err("the state's contact history names elements the scene lacks".into());
        }
        if fixtures.is_some() != self.scene.fixtures.is_some() {
            return Err(
                "the state and the scene differ in having fixtures (conditions, bodies, gravity)"
                    .into(),
            );
        }
        if run.sensors.len() != self.run.sensors.len() {
            return Err(format!(
                "the state has {} sensors, the scene {}",
                run.sensors.len(),
                self.run.sensors.len()
            ));
        }
        // Restored on a copy: a refusal leaves the simulation as it was.
        let restored = match (self.scene.fixtures.as_ref(), fixtures) {
            (Some(f), Some(saved)) => {
                let mut f = f.clone();
                f.restore(saved)?;
                Some(f)
            }
            _ => None,
        };
        elements.put(&mut self.scene.elements)?;
        self.hold_damage_reference();
        if restored.is_some() {
            self.scene.fixtures = restored;
        }
        self.run = run;
        for (b, l0) in self.scene.bonds.constant.iter_mut().zip(rest_length) {
            b.l0 = l0;
        }
        self.scene.bonds.set_states(&bonds);
        if let (Some(c), Some(saved)) = (self.scene.contact.as_mut(), contact) {
            c.restore(
                saved.history,
                saved.evaluations,
                &self.scene.bonds.constant,
                &self.scene.bonds.history,
            );
            c.active = saved.active;
        }
        Ok(())
    }
}
