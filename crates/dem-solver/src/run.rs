//! The step loop: a [`Simulation`] steps a [`Scene`] along the loading path,
//! books the energies, measures, and stops with a diagnostic when the state
//! goes non-finite or energy is created.
//!
//! The passes of a step are parallel over the current rayon pool. Step from
//! inside the pool (`pool.install(|| sim.run(..))`, as `dem-run` does): from
//! any other thread each pass is a hand-off to the pool's workers and back,
//! two thread wake-ups per pass, which made a 500-element run 2.2x slower
//! (docs/performance.md, "Stepping from inside the pool").

use dem_geometry::{InputError, Specimen};
use glam::{DMat3, DVec3};

use crate::config::{
    DampingSpec, LoadingSpec, MaterialSpec, ModelSpec, PrestressSpec, SolverModeSpec, SolverSpec,
};
use crate::contact::contact_pass;
use crate::loading::Controller;
use crate::pass::{
    self, BondStats, Drive, ElementStats, FusedBuffers, bond_pass, element_pass, fused_step,
    sum_bond_stats, sum_element_stats,
};
use crate::scene::{Scene, role};

/// One row of the time series (MODEL.md section 5 sensors and energies).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sample {
    /// Step index of the loading (0 = start of loading).
    pub step: u64,
    /// Time since the start of loading (s).
    pub time_s: f64,
    /// Gauge strain (along y, the loading axis).
    pub strain: f64,
    /// Lateral strain along x: relative change of the distance between the
    /// layers along the two x faces.
    pub strain_x: f64,
    /// Lateral strain along z, likewise.
    pub strain_z: f64,
    /// Net-section stress (Pa), tension positive.
    pub stress_pa: f64,
    /// Mean damage over the bonds.
    pub damage_mean: f64,
    /// Bonds with `D = 1`.
    pub broken_bonds: u64,
    /// External work of the platens since the start of loading (J).
    pub w_ext_j: f64,
    /// Elastic energy of the bonds and of the contacts' normal and
    /// tangential springs (J), including the initial (prestress) part.
    pub e_elastic_j: f64,
    /// Kinetic energy (J).
    pub e_kinetic_j: f64,
    /// Energy dissipated by damage (J).
    pub w_damage_j: f64,
    /// Closure energy released when crack lips reopen (J).
    pub w_closure_j: f64,
    /// Energy dissipated by friction (J): crack-lip friction of closed
    /// bonds and Coulomb slip of contacts (with the tangential spring energy
    /// of contacts that ended).
    pub w_friction_j: f64,
    /// Energy dissipated by damping (J).
    pub w_damping_j: f64,
    /// `|W_ext + E_0 - (E_el + E_kin + W_damage + W_closure + W_friction + W_damping)|`
    /// over the largest `W_ext + E_0` so far (MODEL.md section 5).
    pub balance_error: f64,
    /// Index of the loading segment being followed.
    pub segment: usize,
    /// Largest bond criticality of the step (1: damage grows; 0 without damage).
    pub criticality: f64,
    /// Platen speed over the nominal one (quasi-static mode; 1 in explicit mode).
    pub speed_factor: f64,
}

/// Why a run stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// The loading path is complete.
    Completed,
    /// The observer asked to stop (e.g. Ctrl-C).
    Interrupted,
    /// `solver.max_steps` reached before the end of the path.
    StepLimit,
    /// The state went non-finite or energy was created.
    Unstable(Diagnostic),
    /// The observer failed (e.g. could not write its output).
    ObserverFailed(String),
}

/// What went wrong, where and when.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    /// Step of the loading at which it was detected.
    pub step: u64,
    /// Time (s).
    pub time_s: f64,
    /// One line: the kind of failure.
    pub summary: String,
    /// Details: worst element and bond, their state.
    pub details: Vec<String>,
}

/// When to take a sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleEvery {
    /// Sample when the gauge strain moved by this much since the last sample.
    pub strain_increment: f64,
    /// And at least every this many steps.
    pub max_steps: u64,
}

/// What a run reports to its caller.
pub trait Observer {
    /// A new sample; an error stops the run (what was written stays).
    fn sample(&mut self, sim: &Simulation, sample: &Sample) -> Result<(), String>;
    /// Polled every step: false stops the run at this step.
    fn keep_going(&mut self, _sim: &Simulation) -> bool {
        true
    }
    /// After every step, between steps: the state is complete here (a
    /// checkpoint taken now resumes exactly). An error stops the run.
    fn step_done(&mut self, _sim: &Simulation) -> Result<(), String> {
        Ok(())
    }
}

/// Where [`Simulation::run`] stands between steps (part of the state, so a
/// resumed run samples exactly as an uninterrupted one).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct RunCursor {
    last_strain: f64,
    last_step: u64,
    force_sample: bool,
}

impl Default for RunCursor {
    fn default() -> Self {
        RunCursor {
            last_strain: f64::NEG_INFINITY,
            last_step: 0,
            force_sample: true,
        }
    }
}

/// The whole mutable state of a [`Simulation`]: what a checkpoint holds.
/// Together with the case and the specimen it was built from, restoring it
/// continues the run bit for bit.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SimState {
    step: u64,
    time: f64,
    ledger: Ledger,
    last: Measure,
    gauge_gap0: [f64; 3],
    law_evaluations: u64,
    // The past-onset counts are absent from checkpoints written before
    // they were counted: 0 then.
    #[serde(default)]
    past_onset: u64,
    #[serde(default)]
    max_past_onset: u64,
    broken: u64,
    fresh: bool,
    mean_prestress: f64,
    speed_factor: f64,
    criticality: f64,
    critical_bonds: u64,
    cursor: RunCursor,
    controller: Controller,
    position: Vec<DVec3>,
    velocity: Vec<DVec3>,
    orientation: Vec<glam::DQuat>,
    angular_momentum: Vec<DVec3>,
    force: Vec<DVec3>,
    torque: Vec<DVec3>,
    reference_position: Vec<DVec3>,
    reference_orientation: Vec<glam::DQuat>,
    rest_length: Vec<f64>,
    bonds: Vec<crate::scene::BondState>,
    /// Contacts: friction history and narrow-phase evaluations so far.
    contact: Option<(dem_contact::ContactHistory, u64)>,
}

/// Result of the prestress equilibration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Equilibrium {
    /// Steps taken.
    pub steps: u64,
    /// Kinetic over elastic energy at the end.
    pub kinetic_ratio: f64,
    /// Whether the tolerance was met.
    pub converged: bool,
    /// Elastic energy locked in the specimen (J).
    pub elastic_energy_j: f64,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
struct Ledger {
    w_ext: f64,
    w_damage: f64,
    w_released: f64,
    w_friction: f64,
    w_damping: f64,
    w_damping_pending: f64,
    e_initial: f64,
    scale: f64,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
struct Measure {
    strain: f64,
    stress: f64,
}

/// A scene with its loading, energies and counters.
pub struct Simulation {
    /// The scene being stepped.
    pub scene: Scene,
    controller: Controller,
    volume: Vec<f64>,
    solver: SolverSpec,
    prestress: Option<PrestressSpec>,
    step: u64,
    time: f64,
    ledger: Ledger,
    last: Measure,
    /// Gauge gaps (y, x, z) at the start of loading (m).
    gauge_gap0: [f64; 3],
    /// Elements per gauge set, order of `role::GAUGES`.
    gauge_count: [f64; 6],
    law_evaluations: u64,
    /// Bond-steps past onset so far, and the most bonds past onset in one pass.
    past_onset: u64,
    max_past_onset: u64,
    broken: u64,
    fresh: bool,
    mean_prestress: f64,
    /// Centroid distances of the packing, where a prestress ramp starts.
    l0_packing: Vec<f64>,
    /// Quasi-static mode: current platen speed factor and the largest bond
    /// criticality of the last pass.
    speed_factor: f64,
    criticality: f64,
    critical_bonds: u64,
    cursor: RunCursor,
    bond_buf: Vec<BondStats>,
    elem_buf: Vec<ElementStats>,
    fused: FusedBuffers,
}

impl Simulation {
    /// Assembles the scene of a case on a prepared specimen. Returns every
    /// input problem with its JSON path; nothing has run then.
    pub fn new(
        specimen: &Specimen,
        material: &MaterialSpec,
        model: &ModelSpec,
        solver: &SolverSpec,
        loading: &LoadingSpec,
    ) -> Result<Self, Vec<InputError>> {
        let mut errors = material.validate("material");
        errors.extend(model.validate("model"));
        errors.extend(solver.validate("solver"));
        errors.extend(loading.validate("loading"));
        if !errors.is_empty() {
            return Err(errors);
        }
        let scene = Scene::assemble(specimen, material, model, solver, loading.platens)?;
        let height = scene.params.height;
        let mut gauge_count = [0.0; 6];
        for r in &scene.elements.role {
            for (k, (flag, _)) in role::GAUGES.iter().enumerate() {
                if r & flag != 0 {
                    gauge_count[k] += 1.0;
                }
            }
        }
        // The packing's rest lengths in the scene's bond order.
        let scene_l0_packing = (scene.bonds.source.iter())
            .map(|&k| specimen.bonds.l0[k as usize])
            .collect();
        let mut sim = Simulation {
            scene,
            controller: Controller::new(loading, height),
            volume: specimen.elements.volume.clone(),
            solver: solver.clone(),
            prestress: model.prestress.clone(),
            step: 0,
            time: 0.0,
            ledger: Ledger::default(),
            last: Measure::default(),
            gauge_gap0: [0.0; 3],
            gauge_count,
            law_evaluations: 0,
            past_onset: 0,
            max_past_onset: 0,
            broken: 0,
            fresh: true,
            mean_prestress: 0.0,
            l0_packing: scene_l0_packing,
            speed_factor: 1.0,
            criticality: 0.0,
            critical_bonds: 0,
            cursor: RunCursor::default(),
            bond_buf: Vec::new(),
            elem_buf: Vec::new(),
            fused: FusedBuffers::default(),
        };
        sim.set_reference();
        Ok(sim)
    }

    /// Time step (s).
    pub fn dt(&self) -> f64 {
        self.scene.params.dt
    }

    /// Steps of loading taken.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Evaluations of the damage law so far (0 in a scene without damage).
    pub fn law_evaluations(&self) -> u64 {
        self.law_evaluations
    }

    /// Bond-steps past onset so far (`BondStats::past_onset` summed over
    /// the bond passes of the loading, the one at its start included; not
    /// the prestress equilibration's): where the mixed law (eq. 2-8) ran.
    /// 0 without damage.
    pub fn past_onset_bond_steps(&self) -> u64 {
        self.past_onset
    }

    /// The most bonds past onset in one bond pass so far.
    pub fn max_past_onset_bonds(&self) -> u64 {
        self.max_past_onset
    }

    /// Candidate pairs examined by the contact narrow phase so far (0 in a
    /// scene without contacts: no contact work is done).
    pub fn contact_evaluations(&self) -> u64 {
        self.scene.contact.as_ref().map_or(0, |c| c.evaluations)
    }

    /// Active contacts at the last evaluation (0 without contacts).
    pub fn active_contacts(&self) -> u64 {
        self.scene.contact.as_ref().map_or(0, |c| c.active)
    }

    /// Mean internal stress at the start of loading (Pa, volume-averaged
    /// virial stress magnitude).
    pub fn mean_prestress(&self) -> f64 {
        self.mean_prestress
    }

    /// Highest tensile stress so far and the strain at it.
    pub fn peak(&self) -> (f64, f64) {
        self.controller.peak()
    }

    /// Index of the loading segment being followed.
    pub fn segment(&self) -> usize {
        self.controller.segment()
    }

    /// Last measured gauge strain and stress (Pa).
    pub fn strain_stress(&self) -> (f64, f64) {
        (self.last.strain, self.last.stress)
    }

    /// Cell volumes (m^3).
    pub fn volumes(&self) -> &[f64] {
        &self.volume
    }

    /// Makes the current state the reference of the loading: displacements,
    /// strain and energies count from here.
    fn set_reference(&mut self) {
        let el = &mut self.scene.elements;
        el.reference_position = el.position.clone();
        el.reference_orientation = el.orientation.clone();
        self.gauge_gap0 = self.gauge_gap();
        // Forces and the initial elastic energy of this state.
        bond_pass(&mut self.scene, &mut self.bond_buf);
        let s = sum_bond_stats(&self.bond_buf);
        self.count_law(&s);
        self.broken += s.newly_broken;
        let e_contact =
            contact_pass(&mut self.scene, s.newly_broken > 0).map_or(0.0, |e| e.elastic());
        let e0 = pass::elastic_energy(&self.scene) + e_contact;
        self.ledger = Ledger {
            e_initial: e0,
            scale: e0,
            ..Ledger::default()
        };
        let stresses = pass::element_stresses(&self.scene, &self.volume);
        self.mean_prestress =
            dem_closure::prestress::mean_stress_magnitude(&stresses, &self.volume);
        self.fresh = true;
    }

    /// Adds a bond pass's law counts to the run's.
    fn count_law(&mut self, s: &BondStats) {
        self.law_evaluations += s.law_evaluations;
        self.past_onset += s.past_onset;
        self.max_past_onset = self.max_past_onset.max(s.past_onset);
    }

    fn gauge_gap(&self) -> [f64; 3] {
        let el = &self.scene.elements;
        let mut sums = [0.0; 6];
        for (x, r) in el.position.iter().zip(&el.role) {
            for (k, (flag, axis)) in role::GAUGES.iter().enumerate() {
                if r & flag != 0 {
                    sums[k] += x[*axis];
                }
            }
        }
        self.gaps(&sums)
    }

    /// Mean upper minus mean lower coordinate of each gauge pair (y, x, z).
    fn gaps(&self, sums: &[f64; 6]) -> [f64; 3] {
        let n = &self.gauge_count;
        let gap = |k: usize| {
            if n[k] > 0.0 && n[k + 1] > 0.0 {
                sums[k + 1] / n[k + 1] - sums[k] / n[k]
            } else {
                0.0
            }
        };
        [gap(0), gap(2), gap(4)]
    }

    /// Damped equilibration of the free prestressed specimen before loading
    /// (MODEL.md section 4). Without damping in the case, local damping 0.7
    /// is used for this phase only. Does nothing without prestress.
    pub fn equilibrate(&mut self) -> Option<Equilibrium> {
        let spec = self.prestress.clone()?;
        let damping = self.scene.params.damping;
        if damping == DampingSpec::None {
            self.scene.params.damping = DampingSpec::Local { coefficient: 0.7 };
        }
        let mut steps = 0u64;
        let mut ratio = f64::INFINITY;
        let mut elastic = 0.0;
        let check_every = 100;
        let l0_target: Vec<f64> = self.scene.bonds.constant.iter().map(|b| b.l0).collect();
        let ramp = ((spec.ramp_transits * self.scene.params.transit_time / self.dt()).ceil()
            as u64)
            .clamp(1, spec.equilibration_steps);
        while steps < spec.equilibration_steps {
            if steps < ramp {
                let s = (steps + 1) as f64 / ramp as f64;
                let f = s * s * (3.0 - 2.0 * s);
                for ((b, l_start), l_end) in self
                    .scene
                    .bonds
                    .constant
                    .iter_mut()
                    .zip(&self.l0_packing)
                    .zip(&l0_target)
                {
                    b.l0 = l_start + f * (l_end - l_start);
                }
            }
            let drive = Drive {
                platens_active: false,
                top_velocity: 0.0,
                complete_kick: !self.fresh,
            };
            self.fresh = false;
            let mut e_contact = 0.0;
            if self.scene.contact.is_none() {
                self.fused_step(drive);
            } else {
                bond_pass(&mut self.scene, &mut self.bond_buf);
                let broke = sum_bond_stats(&self.bond_buf).newly_broken > 0;
                e_contact = contact_pass(&mut self.scene, broke).map_or(0.0, |e| e.elastic());
                element_pass(&mut self.scene, drive, &mut self.elem_buf);
            }
            steps += 1;
            if steps >= ramp && steps.is_multiple_of(check_every) {
                let kinetic = sum_element_stats(&self.elem_buf).kinetic;
                elastic = pass::elastic_energy(&self.scene) + e_contact;
                ratio = if elastic > 0.0 {
                    kinetic / elastic
                } else {
                    0.0
                };
                if ratio < spec.kinetic_tolerance {
                    break;
                }
            }
        }
        self.scene.params.damping = damping;
        let el = &mut self.scene.elements;
        el.velocity.iter_mut().for_each(|v| *v = DVec3::ZERO);
        el.angular_momentum
            .iter_mut()
            .for_each(|l| *l = DVec3::ZERO);
        self.set_reference();
        Some(Equilibrium {
            steps,
            kinetic_ratio: ratio,
            converged: ratio < spec.kinetic_tolerance,
            elastic_energy_j: elastic,
        })
    }

    /// Quasi-static mode: the platen speed factor for the next step. It moves
    /// towards `elastic_speedup` while every bond is below the critical
    /// level, towards 1 otherwise, at a rate that takes
    /// `speed_change_transits` wave transits for the full change.
    fn update_speed_factor(&mut self) -> f64 {
        if self.solver.mode != SolverModeSpec::QuasiStatic {
            return 1.0;
        }
        let q = &self.solver.quasi_static;
        if q.elastic_speedup <= 1.0 || !self.scene.params.components.damage {
            self.speed_factor = q.elastic_speedup;
            return self.speed_factor;
        }
        let allowed = q.critical_fraction * self.scene.bonds.len() as f64;
        let target = if self.critical_bonds as f64 > allowed {
            1.0
        } else {
            q.elastic_speedup
        };
        let change_steps =
            (q.speed_change_transits * self.scene.params.transit_time / self.dt()).max(1.0);
        let rate = (q.elastic_speedup - 1.0) / change_steps;
        self.speed_factor += (target - self.speed_factor).clamp(-rate, rate);
        self.speed_factor
    }

    /// Current platen speed factor (1 in explicit mode).
    pub fn speed_factor(&self) -> f64 {
        self.speed_factor
    }

    /// Both passes of a step in one sweep ([`pass::fused_step`]), their statistics
    /// in the buffers the two passes fill.
    fn fused_step(&mut self, drive: Drive) {
        let (bonds, elements) = (&mut self.bond_buf, &mut self.elem_buf);
        fused_step(&mut self.scene, drive, &mut self.fused, bonds, elements);
    }

    /// One step of the loading. With `sample`, the elastic energy is computed
    /// too and a full [`Sample`] of this step is returned.
    pub fn step(&mut self, sample: bool) -> Result<Option<Sample>, Diagnostic> {
        let top_velocity = self.controller.velocity(self.last.strain, self.last.stress)
            * self.update_speed_factor();
        let drive = Drive {
            platens_active: true,
            top_velocity,
            complete_kick: !self.fresh,
        };
        self.fresh = false;
        // The fused sweep where nothing runs between the two passes: no
        // contacts, and no elastic energy to take at the bond pass's state.
        let fused = !sample && self.scene.contact.is_none();
        if fused {
            self.fused_step(drive);
        } else {
            bond_pass(&mut self.scene, &mut self.bond_buf);
        }
        let b = sum_bond_stats(&self.bond_buf);
        self.criticality = b.criticality;
        self.critical_bonds = b.critical_bonds;
        self.count_law(&b);
        self.broken += b.newly_broken;
        self.ledger.w_damage += b.w_damage;
        self.ledger.w_released += b.w_released;
        self.ledger.w_friction += b.w_friction;
        let mut e_elastic = None;
        if !fused {
            // Contacts at the state the bond pass saw (nothing without contacts).
            let mut e_contact = 0.0;
            if let Some(c) = contact_pass(&mut self.scene, b.newly_broken > 0) {
                self.ledger.w_friction += c.friction_work + c.released;
                e_contact = c.elastic();
            }
            if sample {
                e_elastic = Some(pass::elastic_energy(&self.scene) + e_contact);
            }
            element_pass(&mut self.scene, drive, &mut self.elem_buf);
        }
        let s = sum_element_stats(&self.elem_buf);
        self.ledger.w_ext += s.w_ext;
        // Damping work up to this full step: the pending second half kick of
        // the previous step plus this step's first.
        self.ledger.w_damping += self.ledger.w_damping_pending + s.w_damping_complete;
        self.ledger.w_damping_pending = s.w_damping_start;
        let area = self.scene.params.net_section_area;
        let stress = 0.5 * (s.reaction_bottom - s.reaction_top) / area;
        let gaps = self.gaps(&s.gauge);
        let strain = (gaps[0] - self.gauge_gap0[0]) / self.scene.params.gauge_length;
        let lateral = |k: usize| {
            if self.gauge_gap0[k] > 0.0 {
                (gaps[k] - self.gauge_gap0[k]) / self.gauge_gap0[k]
            } else {
                0.0
            }
        };
        let (strain_x, strain_z) = (lateral(1), lateral(2));
        self.last = Measure { strain, stress };
        let step = self.step;
        let time = self.time;
        self.step += 1;
        self.time += self.dt();
        if s.first_non_finite != u32::MAX {
            return Err(self.non_finite_diagnostic(step, time, s.first_non_finite as usize));
        }
        if !(strain.is_finite() && stress.is_finite()) {
            return Err(Diagnostic {
                step,
                time_s: time,
                summary: format!("non-finite measurement: strain {strain}, stress {stress} Pa"),
                details: vec![],
            });
        }
        self.controller.update(strain, stress);
        let Some(e_el) = e_elastic else {
            return Ok(None);
        };
        let l = self.ledger;
        let input = l.w_ext + l.e_initial;
        let held = e_el + s.kinetic + l.w_damage + l.w_released + l.w_friction + l.w_damping;
        self.ledger.scale = self.ledger.scale.max(input.abs()).max(e_el);
        let scale = self.ledger.scale;
        let residual = held - input;
        let balance_error = if scale > 0.0 {
            residual.abs() / scale
        } else {
            0.0
        };
        let damage_mean = if self.scene.bonds.is_empty() {
            0.0
        } else {
            self.scene
                .bonds
                .history
                .iter()
                .map(|s| s.damage)
                .sum::<f64>()
                / self.scene.bonds.len() as f64
        };
        let out = Sample {
            step,
            time_s: time,
            strain,
            strain_x,
            strain_z,
            stress_pa: stress,
            damage_mean,
            broken_bonds: self.broken,
            w_ext_j: l.w_ext,
            e_elastic_j: e_el,
            e_kinetic_j: s.kinetic,
            w_damage_j: l.w_damage,
            w_closure_j: l.w_released,
            w_friction_j: l.w_friction,
            w_damping_j: l.w_damping,
            balance_error,
            segment: self.controller.segment(),
            criticality: self.criticality,
            speed_factor: self.speed_factor,
        };
        if scale > 0.0 && residual > self.solver.energy_growth_tolerance * scale {
            return Err(self.energy_diagnostic(&out, residual));
        }
        Ok(Some(out))
    }

    /// Runs the loading path to its end (or until stopped), sampling as
    /// asked. Every sample taken reaches the observer before the run returns.
    pub fn run(&mut self, every: SampleEvery, observer: &mut dyn Observer) -> Outcome {
        loop {
            if !observer.keep_going(self) {
                return Outcome::Interrupted;
            }
            if self.step >= self.solver.max_steps {
                return Outcome::StepLimit;
            }
            let segment = self.controller.segment();
            let c = self.cursor;
            let want = c.force_sample
                || (self.last.strain - c.last_strain).abs() >= every.strain_increment
                || self.step - c.last_step >= every.max_steps;
            match self.step(want) {
                Err(d) => return Outcome::Unstable(d),
                Ok(Some(s)) => {
                    self.cursor = RunCursor {
                        last_strain: s.strain,
                        last_step: s.step,
                        force_sample: false,
                    };
                    if let Err(e) = observer.sample(self, &s) {
                        return Outcome::ObserverFailed(e);
                    }
                }
                Ok(None) => {}
            }
            if self.controller.finished() {
                // One closing sample at the final state.
                return match self.step(true) {
                    Err(d) => Outcome::Unstable(d),
                    Ok(Some(s)) => match observer.sample(self, &s) {
                        Ok(()) => Outcome::Completed,
                        Err(e) => Outcome::ObserverFailed(e),
                    },
                    Ok(None) => Outcome::Completed,
                };
            }
            if self.controller.segment() != segment {
                self.cursor.force_sample = true;
            }
            if let Err(e) = observer.step_done(self) {
                return Outcome::ObserverFailed(e);
            }
        }
    }

    /// The whole mutable state, for a checkpoint.
    pub fn state(&self) -> SimState {
        let el = &self.scene.elements;
        SimState {
            step: self.step,
            time: self.time,
            ledger: self.ledger,
            last: self.last,
            gauge_gap0: self.gauge_gap0,
            law_evaluations: self.law_evaluations,
            past_onset: self.past_onset,
            max_past_onset: self.max_past_onset,
            broken: self.broken,
            fresh: self.fresh,
            mean_prestress: self.mean_prestress,
            speed_factor: self.speed_factor,
            criticality: self.criticality,
            critical_bonds: self.critical_bonds,
            cursor: self.cursor,
            controller: self.controller.clone(),
            position: el.position.clone(),
            velocity: el.velocity.clone(),
            orientation: el.orientation.clone(),
            angular_momentum: el.angular_momentum.clone(),
            force: el.force.clone(),
            torque: el.torque.clone(),
            reference_position: el.reference_position.clone(),
            reference_orientation: el.reference_orientation.clone(),
            rest_length: self.scene.bonds.constant.iter().map(|b| b.l0).collect(),
            bonds: self.scene.bonds.states(),
            contact: self
                .scene
                .contact
                .as_ref()
                .map(|c| (c.history().clone(), c.evaluations)),
        }
    }

    /// Restores a state taken by [`Simulation::state`] on a simulation built
    /// from the same case and specimen. Refuses a state of another size.
    pub fn restore(&mut self, s: SimState) -> Result<(), String> {
        let n = self.scene.elements.len();
        let nb = self.scene.bonds.len();
        let sizes = [
            s.position.len(),
            s.velocity.len(),
            s.orientation.len(),
            s.angular_momentum.len(),
            s.force.len(),
            s.torque.len(),
            s.reference_position.len(),
            s.reference_orientation.len(),
        ];
        if sizes.iter().any(|&k| k != n) || s.bonds.len() != nb || s.rest_length.len() != nb {
            return Err(format!(
                "the state has {} elements and {} bonds, the scene {n} and {nb}",
                s.position.len(),
                s.bonds.len()
            ));
        }
        if s.contact.is_some() != self.scene.contact.is_some() {
            return Err(format!(
                "the state {} contacts, the scene {}",
                if s.contact.is_some() { "has" } else { "has no" },
                if self.scene.contact.is_some() {
                    "has"
                } else {
                    "has none"
                }
            ));
        }
        if let Some((h, _)) = &s.contact
            && h.pairs().iter().any(|p| p[1] as usize >= n)
        {
            return Err("the state's contact history names elements the scene lacks".into());
        }
        self.step = s.step;
        self.time = s.time;
        self.ledger = s.ledger;
        self.last = s.last;
        self.gauge_gap0 = s.gauge_gap0;
        self.law_evaluations = s.law_evaluations;
        self.past_onset = s.past_onset;
        self.max_past_onset = s.max_past_onset;
        self.broken = s.broken;
        self.fresh = s.fresh;
        self.mean_prestress = s.mean_prestress;
        self.speed_factor = s.speed_factor;
        self.criticality = s.criticality;
        self.critical_bonds = s.critical_bonds;
        self.cursor = s.cursor;
        self.controller.resume_from(s.controller);
        let el = &mut self.scene.elements;
        el.rotation = s.orientation.iter().map(|q| DMat3::from_quat(*q)).collect();
        el.position = s.position;
        el.velocity = s.velocity;
        el.orientation = s.orientation;
        el.angular_momentum = s.angular_momentum;
        el.force = s.force;
        el.torque = s.torque;
        el.reference_position = s.reference_position;
        el.reference_orientation = s.reference_orientation;
        for (b, l0) in self.scene.bonds.constant.iter_mut().zip(s.rest_length) {
            b.l0 = l0;
        }
        self.scene.bonds.set_states(&s.bonds);
        if let (Some(c), Some((history, evaluations))) = (self.scene.contact.as_mut(), s.contact) {
            c.restore(
                history,
                evaluations,
                &self.scene.bonds.constant,
                &self.scene.bonds.history,
            );
        }
        Ok(())
    }

    fn non_finite_diagnostic(&self, step: u64, time: f64, e: usize) -> Diagnostic {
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

    fn energy_diagnostic(&self, s: &Sample, residual: f64) -> Diagnostic {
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
                s.w_ext_j + self.ledger.e_initial,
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

/// Initial slope of a stress-strain series (Pa): least-squares line through
/// the origin over the samples of the first segment with strain up to
/// `strain_limit` (e.g. half the elastic limit). `None` without such samples.
pub fn initial_slope(samples: &[Sample], strain_limit: f64) -> Option<f64> {
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for s in samples.iter().filter(|s| s.segment == 0) {
        if s.strain > 0.0 && s.strain <= strain_limit {
            sxy += s.strain * s.stress_pa;
            sxx += s.strain * s.strain;
        }
    }
    (sxx > 0.0).then(|| sxy / sxx)
}
