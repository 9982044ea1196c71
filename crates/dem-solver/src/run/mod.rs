//! The step loop: a [`Simulation`] steps a [`Scene`] along the loading path,
//! books the energies, measures, and stops with a diagnostic when the state
//! goes non-finite or energy is created.
//!
//! The passes of a step are parallel over the current rayon pool. Step from
//! inside the pool (`pool.install(|| sim.run(..))`, as `dem-run` does): from
//! any other thread each pass is a hand-off to the pool's workers and back,
//! two thread wake-ups per pass, which made a 500-element run 2.2x slower
//! (docs/performance.md at e75f3b4, "Stepping from inside the pool").
//!
//! `step.rs` takes one step and books it; `state.rs` defines the state a
//! checkpoint holds; `report.rs` the diagnostics and the per-element fields.

mod report;
mod state;
mod step;

use dem_geometry::{InputError, Specimen};

pub use report::ElementFields;
pub use state::SimState;

use crate::config::{
    DamageReference, LoadingSpec, MaterialSpec, ModelSpec, PlatenSpec, SolverModeSpec, SolverSpec,
};
use crate::fixture::Fixtures;
use crate::loading::{Controller, LoadingPath, Until};
use crate::pass::{BondStats, ElementStats, FusedBuffers};
use crate::scene::{Scene, role};
use dem_scene::{Description, SceneInput, Sensor, SensorSpec};
use state::{RunCursor, RunState};

/// One row of the time series (docs/model.md section 6 sensors and energies).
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
    /// over the largest `W_ext + E_0` so far (docs/model.md section 6).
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
    /// And when this sensor (index) moved by this much since the last sample.
    pub sensor_increment: Option<(usize, f64)>,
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
    /// Bonds damaged (`D >` [`Equilibrium::DAMAGED`]) before any loading.
    pub damaged_bonds: u64,
}

impl Equilibrium {
    /// The damage above which a bond counts as damaged by the prestress.
    pub const DAMAGED: f64 = 1e-6;
}

/// How a run is driven: the case's `solver`, `loading` and
/// `model.prestress` options as plain values, taken once at assembly.
#[derive(Clone, Debug)]
struct Settings {
    path: LoadingPath,
    /// `loading.stop`.
    stop: Vec<Until>,
    max_steps: u64,
    energy_growth_tolerance: f64,
    /// The quasi-static mode's platen speed control; `None` in explicit mode.
    speed: Option<SpeedControl>,
    prestress: Option<Prestress>,
}

/// `solver.quasi_static`'s speed settings.
#[derive(Clone, Copy, Debug)]
struct SpeedControl {
    elastic_speedup: f64,
    critical_fraction: f64,
    speed_change_transits: f64,
}

/// `model.prestress`.
#[derive(Clone, Copy, Debug)]
struct Prestress {
    ramp_transits: f64,
    equilibration_steps: u64,
    kinetic_tolerance: f64,
    damage_from: DamageReference,
}

impl Settings {
    fn of(model: &ModelSpec, solver: &SolverSpec, (path, stop): (LoadingPath, Vec<Until>)) -> Self {
        let q = &solver.quasi_static;
        Settings {
            path,
            stop,
            max_steps: solver.max_steps,
            energy_growth_tolerance: solver.energy_growth_tolerance,
            speed: (solver.mode == SolverModeSpec::QuasiStatic).then_some(SpeedControl {
                elastic_speedup: q.elastic_speedup,
                critical_fraction: q.critical_fraction,
                speed_change_transits: q.speed_change_transits,
            }),
            prestress: model.prestress.as_ref().map(|p| Prestress {
                ramp_transits: p.ramp_transits,
                equilibration_steps: p.equilibration_steps,
                kinetic_tolerance: p.kinetic_tolerance,
                damage_from: p.damage_from,
            }),
        }
    }
}

/// A scene with its loading, energies and counters.
pub struct Simulation {
    /// The scene being stepped.
    pub scene: Scene,
    settings: Settings,
    /// Cell volumes (m^3), for the virial stresses.
    volume: Vec<f64>,
    /// Elements per gauge set, order of `role::GAUGES`.
    gauge_count: [f64; 6],
    /// Centroid distances of the packing, where a prestress ramp starts.
    l0_packing: Vec<f64>,
    /// The sensors (`output.sensors`), their names, and which are forces.
    sensors: Vec<Sensor>,
    sensor_names: Vec<String>,
    force_sensors: Vec<bool>,
    run: RunState,
    bond_buf: Vec<BondStats>,
    elem_buf: Vec<ElementStats>,
    fused: FusedBuffers,
}

impl Simulation {
    /// Assembles the scene of a case on a prepared specimen, with the
    /// sensors `sensors` (`output.sensors`). Returns every input problem
    /// with its JSON path; nothing has run then.
    pub fn new(
        specimen: &Specimen,
        material: &MaterialSpec,
        model: &ModelSpec,
        solver: &SolverSpec,
        loading: &LoadingSpec,
        sensors: &[SensorSpec],
    ) -> Result<Self, Vec<InputError>> {
        let mut errors = material.validate("material");
        errors.extend(model.validate("model"));
        errors.extend(solver.validate("solver"));
        errors.extend(loading.validate("loading"));
        if !errors.is_empty() {
            return Err(errors);
        }
        let description = describe(specimen, material, loading, sensors)?;
        let path = resolve_path(specimen, loading, &description)?;
        let mut scene = Scene::assemble(specimen, material, model, solver, loading.platens)?;
        let mut gauge_count = [0.0; 6];
        for r in &scene.elements.role {
            for (k, (flag, _)) in role::GAUGES.iter().enumerate() {
                if r & flag != 0 {
                    gauge_count[k] += 1.0;
                }
            }
        }
        // The packing's rest lengths in the scene's bond order.
        let l0_packing: Vec<f64> = (scene.bonds.source.iter())
            .map(|&k| specimen.bonds.l0[k as usize])
            .collect();
        let reference =
            |p: &crate::config::PrestressSpec| p.damage_from != DamageReference::RestLength;
        if model.damage.is_some() && model.prestress.as_ref().is_some_and(reference) {
            // The packing's distances: where `equilibrium` starts too.
            scene.bonds.damage_reference = l0_packing.clone();
        }
        let n_sensors = description.sensors.len();
        let controller = Controller::new(loading, scene.params.height, n_sensors);
        let (sensors, sensor_names, force_sensors) = (
            description.sensors.clone(),
            description.sensor_names.clone(),
            description.force_sensors.clone(),
        );
        if !description.is_empty() {
            let mass = (0..specimen.elements.len())
                .map(|k| specimen.elements.mass(k, material.density))
                .collect();
            scene.fixtures = Some(Fixtures::new(
                description,
                &scene.elements.position,
                mass,
                loading.ramp_steps,
            ));
        }
        let mut sim = Simulation {
            scene,
            settings: Settings::of(model, solver, path),
            volume: specimen.elements.volume.clone(),
            gauge_count,
            l0_packing,
            sensors,
            sensor_names,
            force_sensors,
            run: RunState::start(controller, vec![0.0; n_sensors]),
            bond_buf: Vec::new(),
            elem_buf: Vec::new(),
            fused: FusedBuffers::default(),
        };
        sim.set_reference();
        Ok(sim)
    }

    /// The sensors' names (`output.sensors` order).
    pub fn sensor_names(&self) -> &[String] {
        &self.sensor_names
    }

    /// The sensors' values at the last step.
    pub fn sensor_values(&self) -> &[f64] {
        &self.run.sensors
    }

    /// The highest value of each force sensor so far, by name.
    pub fn force_peaks(&self) -> Vec<(String, f64)> {
        (self.sensor_names.iter())
            .zip(self.run.controller.sensor_peaks())
            .zip(&self.force_sensors)
            .filter(|(_, f)| **f)
            .map(|((n, p), _)| (n.clone(), *p))
            .collect()
    }

    /// The stop rule (index into `loading.stop`) that ended the path, if any.
    pub fn stopped_by(&self) -> Option<usize> {
        self.run.controller.stopped_by()
    }

    /// Whether the platen layers hold the specimen (`loading.platens` not
    /// `none`): the net-section stress means something.
    pub fn has_platens(&self) -> bool {
        self.scene.params.platens != crate::scene::Platens::None
    }

    /// Time step (s).
    pub fn dt(&self) -> f64 {
        self.scene.params.dt
    }

    /// Steps of loading taken.
    pub fn steps(&self) -> u64 {
        self.run.step
    }

    /// Evaluations of the damage law so far (0 in a scene without damage).
    pub fn law_evaluations(&self) -> u64 {
        self.run.law_evaluations
    }

    /// Bond-steps past onset so far (`BondStats::past_onset` summed over
    /// the bond passes of the loading, the one at its start included; not
    /// the prestress equilibration's): where the mixed law (eq. 2-8) ran.
    /// 0 without damage.
    pub fn past_onset_bond_steps(&self) -> u64 {
        self.run.past_onset
    }

    /// The most bonds past onset in one bond pass so far.
    pub fn max_past_onset_bonds(&self) -> u64 {
        self.run.max_past_onset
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
        self.run.mean_prestress
    }

    /// Highest tensile stress so far and the strain at it.
    pub fn peak(&self) -> (f64, f64) {
        self.run.controller.peak()
    }

    /// Index of the loading segment being followed.
    pub fn segment(&self) -> usize {
        self.run.controller.segment()
    }

    /// Last measured gauge strain and stress (Pa).
    pub fn strain_stress(&self) -> (f64, f64) {
        (self.run.last.strain, self.run.last.stress)
    }

    /// Cell volumes (m^3).
    pub fn volumes(&self) -> &[f64] {
        &self.volume
    }

    /// Runs the loading path to its end (or until stopped), sampling as
    /// asked. Every sample taken reaches the observer before the run returns.
    pub fn run(&mut self, every: SampleEvery, observer: &mut dyn Observer) -> Outcome {
        loop {
            if !observer.keep_going(self) {
                return Outcome::Interrupted;
            }
            if self.run.step >= self.settings.max_steps {
                return Outcome::StepLimit;
            }
            let segment = self.run.controller.segment();
            let c = self.run.cursor;
            let sensor_moved = every
                .sensor_increment
                .is_some_and(|(k, inc)| (self.run.sensors[k] - c.last_sensor).abs() >= inc);
            let want = c.force_sample
                || sensor_moved
                || (self.run.last.strain - c.last_strain).abs() >= every.strain_increment
                || self.run.step - c.last_step >= every.max_steps;
            match self.step(want) {
                Err(d) => return Outcome::Unstable(d),
                Ok(Some(s)) => {
                    self.run.cursor = RunCursor {
                        last_strain: s.strain,
                        last_step: s.step,
                        force_sample: false,
                        last_sensor: every
                            .sensor_increment
                            .map_or(f64::NEG_INFINITY, |(k, _)| self.run.sensors[k]),
                    };
                    if let Err(e) = observer.sample(self, &s) {
                        return Outcome::ObserverFailed(e);
                    }
                }
                Ok(None) => {}
            }
            if self.run.controller.finished(&self.settings.path) {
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
            if self.run.controller.segment() != segment {
                self.run.cursor.force_sample = true;
            }
            if let Err(e) = observer.step_done(self) {
                return Outcome::ObserverFailed(e);
            }
        }
    }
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

/// The scene of `loading` and `sensors` resolved on `specimen`.
fn describe(
    specimen: &Specimen,
    material: &MaterialSpec,
    loading: &LoadingSpec,
    sensors: &[SensorSpec],
) -> Result<Description, Vec<InputError>> {
    let platen_held: Vec<u32> = if loading.platens == PlatenSpec::None {
        Vec::new()
    } else {
        [&specimen.sets.bottom[..], &specimen.sets.top[..]].concat()
    };
    let input = SceneInput {
        conditions: &loading.conditions,
        bodies: &loading.bodies,
        gravity: loading.gravity,
        sensors,
        platen_held: &platen_held,
        e_mu: material.e_mu,
    };
    Description::resolve(&input, specimen)
}

/// The loading path on the scene `d`, a servo's drive checked to reach its
/// sensor through the bonds.
fn resolve_path(
    specimen: &Specimen,
    loading: &LoadingSpec,
    d: &Description,
) -> Result<(LoadingPath, Vec<Until>), Vec<InputError>> {
    let centroid = &specimen.elements.centroid;
    let bonds = (&specimen.bonds.i[..], &specimen.bonds.j[..]);
    let connected = |t, sensor| match d.sensor_elements(sensor, centroid) {
        None => true,
        Some(to) => {
            dem_scene::connected(centroid.len(), bonds, &d.target_elements(t, centroid), &to)
        }
    };
    LoadingPath::resolve(loading, d, &connected)
}
