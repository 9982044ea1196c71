//! Outputs evaluated at the state they describe, never from what a pass
//! cached: the element stresses of the last VTK frame after a run that
//! ended between samples (step limit, interrupted, unstable) and after a
//! restore, the contacts after a restore, compared with a fresh evaluation.

use dem_run::case::Case;
use dem_run::job::{simulation, specimen_for};
use dem_solver::config::DampingSpec;
use dem_solver::{Observer, Outcome, Sample, SampleEvery, Simulation, pass};
use glam::{DMat3, DVec3};

use crate::common;

/// Stops the run after `steps` loading steps (Ctrl-C at that step).
struct StopAfter(u64);

impl Observer for StopAfter {
    fn sample(&mut self, _: &Simulation, _: &Sample) -> Result<(), String> {
        Ok(())
    }
    fn keep_going(&mut self, sim: &Simulation) -> bool {
        sim.steps() < self.0
    }
}

/// Stops the run at the first step with an active contact.
struct UntilContact;

impl Observer for UntilContact {
    fn sample(&mut self, _: &Simulation, _: &Sample) -> Result<(), String> {
        Ok(())
    }
    fn keep_going(&mut self, sim: &Simulation) -> bool {
        sim.active_contacts() == 0
    }
}

fn small(name: &str) -> Case {
    Case::load(&common::root().join("cases/small").join(name)).unwrap()
}

fn sim_of(case: &Case) -> Simulation {
    let specimen = specimen_for(case, &common::root()).unwrap();
    simulation(case, &specimen).unwrap()
}

/// Rows rarely (every 400 steps; the elastic case takes ~500), so that most steps are fused and a run
/// that stops does so between samples.
fn sparse() -> SampleEvery {
    SampleEvery {
        strain_increment: 1.0,
        max_steps: 400,
        sensor_increment: None,
    }
}

/// The element virial stresses from the loads of an unfused bond pass run
/// now on a copy of the scene (`Bonds::loads` then holds every bond's
/// loads at this state): `sym(sum 1/2 d (x) F) / V`, written out here. On a
/// scene without damage only: with it, that pass would be the next step's
/// and grow the damage of the bonds still opening.
fn stresses_of_a_fresh_pass(sim: &Simulation) -> Vec<DMat3> {
    let mut scene = sim.scene.clone();
    pass::bond_pass(&mut scene, &mut Vec::new());
    let (el, bonds) = (&scene.elements, &scene.bonds);
    (0..el.len())
        .map(|e| {
            let mut w = DMat3::ZERO;
            for &entry in scene.adjacency.of(e) {
                let k = (entry >> 1) as usize;
                let b = &bonds.constant[k];
                let d = el.position[b.j as usize] - el.position[b.i as usize];
                let f2 = -bonds.loads[k].f1;
                // -d f2^T / 2, column k is -d f2[k] / 2.
                w += DMat3::from_cols(-d * f2.x, -d * f2.y, -d * f2.z) * 0.5;
            }
            (w + w.transpose()) * (0.5 / sim.volumes()[e])
        })
        .collect()
}

/// Largest entry difference over the largest entry.
fn relative_difference(a: &[DMat3], b: &[DMat3]) -> f64 {
    let abs = |m: &DMat3| m.to_cols_array().map(f64::abs);
    let scale = a.iter().flat_map(abs).fold(0.0, f64::max);
    let diff = (a.iter().zip(b))
        .flat_map(|(x, y)| abs(&(*x - *y)))
        .fold(0.0, f64::max);
    assert!(scale > 0.0, "a loaded specimen has stresses");
    diff / scale
}

fn assert_fresh(sim: &Simulation, what: &str) {
    let stress = sim.element_fields().stress;
    let fresh = stresses_of_a_fresh_pass(sim);
    let r = relative_difference(&stress, &fresh);
    assert!(r < 1e-12, "{what}: element stresses off by {r:.3e}");
}

#[test]
fn element_stresses_are_those_of_the_state_whatever_ended_the_run() {
    let case = small("elastic_tension.json");
    assert!(case.model.damage.is_none());
    // Interrupted between samples, deep in fused steps.
    let mut sim = sim_of(&case);
    assert!(matches!(
        sim.run(sparse(), &mut StopAfter(300)),
        Outcome::Interrupted
    ));
    assert_eq!(sim.steps(), 300);
    assert_fresh(&sim, "interrupted");

    // The step limit, between samples.
    let mut c = case.clone();
    c.solver.max_steps = 277;
    let mut sim = sim_of(&c);
    assert!(matches!(
        sim.run(sparse(), &mut StopAfter(u64::MAX)),
        Outcome::StepLimit
    ));
    assert_fresh(&sim, "step limit");

    // Unstable: the last state is finite but growing.
    let mut c = small("elastic_tension.json");
    c.solver.time_step_safety = 1.3;
    c.solver.damping = DampingSpec::None;
    let mut sim = sim_of(&c);
    let outcome = sim.run(sparse(), &mut StopAfter(u64::MAX));
    assert!(matches!(outcome, Outcome::Unstable(_)), "{outcome:?}");
    let stress = sim.element_fields().stress;
    let finite = stress
        .iter()
        .all(|m| m.to_cols_array().iter().all(|v| v.is_finite()));
    if finite {
        assert_fresh(&sim, "unstable");
    }
}

#[test]
fn a_restored_simulation_reports_the_state_it_restored() {
    let case = small("tension_monotonic.json");
    let mut sim = sim_of(&case);
    sim.run(sparse(), &mut StopAfter(2_500));
    let mut back = sim_of(&case);
    back.restore(sim.state()).unwrap();
    let (a, b) = (sim.element_fields(), back.element_fields());
    assert!(a.damage.iter().any(|&d| d > 0.0), "past onset");
    assert_eq!(a.stress, b.stress, "the stresses of the same state");
    assert_eq!(a.damage, b.damage);
    assert_eq!(a.displacement, b.displacement);
    assert_eq!(
        pass::elastic_energy(&sim.scene),
        pass::elastic_energy(&back.scene)
    );
    let forces = |s: &Simulation| -> Vec<DVec3> { pass::bond_forces(&s.scene) };
    assert_eq!(forces(&sim), forces(&back));
    assert_eq!(sim.strain_stress(), back.strain_stress());
    assert_eq!(sim.peak(), back.peak());
    assert_eq!(sim.mean_prestress(), back.mean_prestress());
    let elastic = small("elastic_tension.json");
    let mut sim = sim_of(&elastic);
    sim.run(sparse(), &mut StopAfter(300));
    let mut back = sim_of(&elastic);
    back.restore(sim.state()).unwrap();
    assert_fresh(&back, "restored");

    // Contacts: the active count and the evaluations come back too.
    let case = small("compression_contact.json");
    let mut sim = sim_of(&case);
    sim.run(sparse(), &mut UntilContact);
    assert!(
        sim.active_contacts() > 0,
        "the compressed prism has contacts"
    );
    let mut back = sim_of(&case);
    back.restore(sim.state()).unwrap();
    assert_eq!(back.active_contacts(), sim.active_contacts());
    assert_eq!(back.contact_evaluations(), sim.contact_evaluations());
    assert_eq!(back.element_fields().stress, sim.element_fields().stress);
}

/// The fresh evaluation is the pass's own: after an unfused bond pass, the
/// stresses from `Bonds::loads` and from the bond forces evaluated now agree.
#[test]
fn fresh_bond_forces_are_the_bond_pass_loads() {
    let mut sim = sim_of(&small("cyclic_tc.json"));
    sim.run(sparse(), &mut StopAfter(3_000));
    let mut scene = sim.scene.clone();
    pass::bond_pass(&mut scene, &mut Vec::new());
    let fresh = pass::bond_forces(&scene);
    let damaged = (scene.bonds.history.iter())
        .filter(|h| h.damage > 0.0)
        .count();
    assert!(damaged > 0, "some bonds are past onset");
    for (k, f) in fresh.iter().enumerate() {
        let l = scene.bonds.loads[k].f1;
        assert!(
            (*f - l).length() <= 1e-12 * l.length().max(1e-9),
            "bond {k}: {f:?} now, {l:?} from the pass"
        );
    }
}
