//! One step of a [`Simulation`] and what it books: the passes (fused where
//! nothing runs between them), the energies of the ledger, the gauge
//! measurements, the loading controller, the quasi-static platen speed, and
//! the energy-balance check; also the reference state and the prestress
//! equilibration, which step the same passes.

use glam::DVec3;

use super::state::{Ledger, Measure};
use super::{Diagnostic, Equilibrium, Sample, Simulation};
use crate::config::DamageReference;
use crate::contact::contact_pass;
use crate::loading::{Measures, Segment};
use crate::pass::{
    self, BondStats, Drive, ElementStats, bond_pass, element_pass, fused_step, sum_bond_stats,
    sum_element_stats,
};
use crate::scene::{Damping, role};
use crate::sensor::{self, Energies};

/// The kinetic-to-elastic ratio of the equilibration is checked every this
/// many steps (it needs an energy pass).
const EQUILIBRIUM_CHECK_EVERY: u64 = 100;

impl Simulation {
    /// Makes the current state the reference of the loading: displacements,
    /// strain and energies count from here.
    pub(super) fn set_reference(&mut self) {
        let el = &mut self.scene.elements;
        el.reference_position = el.position.clone();
        el.reference_orientation = el.orientation.clone();
        self.hold_damage_reference();
        self.run.gauge_gap0 = self.gauge_gap();
        // Forces and the initial elastic energy of this state.
        bond_pass(&mut self.scene, &mut self.bond_buf);
        let s = sum_bond_stats(&self.bond_buf);
        self.count_law(&s);
        self.run.broken += s.newly_broken;
        let e_contact =
            contact_pass(&mut self.scene, s.newly_broken > 0).map_or(0.0, |e| e.elastic());
        let e0 = pass::elastic_energy(&self.scene) + e_contact;
        self.run.ledger = Ledger {
            e_initial: e0,
            scale: e0,
            ..Ledger::default()
        };
        let stresses = pass::element_stresses(&self.scene, &self.volume);
        self.run.mean_prestress =
            dem_closure::prestress::mean_stress_magnitude(&stresses, &self.volume);
        self.run.fresh = true;
    }

    /// With `model.prestress.damage_from: equilibrium`, each bond's damage
    /// reference is its centroid distance in the reference state (the
    /// current one while the specimen equilibrates): computed as the
    /// kinematics compute the length, so the opening there is exactly 0.
    pub(super) fn hold_damage_reference(&mut self) {
        self.hold_damage_reference_at(false);
    }

    /// [`Self::hold_damage_reference`] at the current positions (`current`)
    /// or the reference ones.
    fn hold_damage_reference_at(&mut self, current: bool) {
        let equilibrium = self.settings.prestress.map(|p| p.damage_from);
        if equilibrium != Some(DamageReference::Equilibrium)
            || self.scene.bonds.damage_reference.is_empty()
        {
            return;
        }
        let el = &self.scene.elements;
        let p = if current {
            &el.position
        } else {
            &el.reference_position
        };
        let bonds = &mut self.scene.bonds;
        for (r, b) in bonds.damage_reference.iter_mut().zip(&bonds.constant) {
            *r = (p[b.j as usize] - p[b.i as usize]).length();
        }
    }

    /// Adds a bond pass's law counts to the run's.
    fn count_law(&mut self, s: &BondStats) {
        self.run.law_evaluations += s.law_evaluations;
        self.run.past_onset += s.past_onset;
        self.run.max_past_onset = self.run.max_past_onset.max(s.past_onset);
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
    /// (docs/model.md section 5). Without damping in the case, local damping 0.7
    /// is used for this phase only. Does nothing without prestress.
    pub fn equilibrate(&mut self) -> Option<Equilibrium> {
        let spec = self.settings.prestress?;
        // `damage_from: equilibrium`: no opening while it equilibrates.
        let hold = spec.damage_from == DamageReference::Equilibrium;
        let damping = self.scene.params.damping;
        if damping == Damping::None {
            self.scene.params.damping = Damping::Local { coefficient: 0.7 };
        }
        let mut steps = 0u64;
        let mut ratio = f64::INFINITY;
        let mut elastic = 0.0;
        let l0_target: Vec<f64> = self.scene.bonds.constant.iter().map(|b| b.l0).collect();
        let ramp = ((spec.ramp_transits * self.scene.params.transit_time / self.dt()).ceil()
            as u64)
            .clamp(1, spec.equilibration_steps);
        while steps < spec.equilibration_steps {
            if steps < ramp {
                self.ramp_rest_lengths((steps + 1) as f64 / ramp as f64, &l0_target);
            }
            if hold {
                self.hold_damage_reference_at(true);
            }
            let drive = Drive {
                platens_active: false,
                top_velocity: 0.0,
                complete_kick: !self.run.fresh,
            };
            self.run.fresh = false;
            let e_contact = self.free_step(drive);
            steps += 1;
            if steps >= ramp && steps.is_multiple_of(EQUILIBRIUM_CHECK_EVERY) {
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
            damaged_bonds: (self.scene.bonds.history.iter())
                .filter(|h| h.damage > Equilibrium::DAMAGED)
                .count() as u64,
        })
    }

    /// The rest lengths at fraction `s` of the prestress ramp: from the
    /// packing's centroid distances to `target` along a smoothstep.
    fn ramp_rest_lengths(&mut self, s: f64, target: &[f64]) {
        let f = s * s * (3.0 - 2.0 * s);
        let bonds = self.scene.bonds.constant.iter_mut();
        for ((b, l_start), l_end) in bonds.zip(&self.l0_packing).zip(target) {
            b.l0 = l_start + f * (l_end - l_start);
        }
    }

    /// A step of the free specimen (equilibration): the fused sweep without
    /// contacts; with them, the three passes. Returns the contacts' elastic
    /// energy (0 without).
    fn free_step(&mut self, drive: Drive) -> f64 {
        if self.scene.contact.is_none() {
            self.fused_step(drive);
            return 0.0;
        }
        bond_pass(&mut self.scene, &mut self.bond_buf);
        let broke = sum_bond_stats(&self.bond_buf).newly_broken > 0;
        let e_contact = contact_pass(&mut self.scene, broke).map_or(0.0, |e| e.elastic());
        element_pass(&mut self.scene, drive, &mut self.elem_buf);
        e_contact
    }

    /// Quasi-static mode: the platen speed factor for the next step. It moves
    /// towards `elastic_speedup` while every bond is below the critical
    /// level, towards 1 otherwise, at a rate that takes
    /// `speed_change_transits` wave transits for the full change.
    fn update_speed_factor(&mut self) -> f64 {
        let Some(q) = self.settings.speed else {
            return 1.0;
        };
        if q.elastic_speedup <= 1.0 || !self.scene.params.components.damage {
            self.run.speed_factor = q.elastic_speedup;
            return self.run.speed_factor;
        }
        let allowed = q.critical_fraction * self.scene.bonds.len() as f64;
        let target = if self.run.critical_bonds as f64 > allowed {
            1.0
        } else {
            q.elastic_speedup
        };
        let change_steps =
            (q.speed_change_transits * self.scene.params.transit_time / self.dt()).max(1.0);
        let rate = (q.elastic_speedup - 1.0) / change_steps;
        self.run.speed_factor += (target - self.run.speed_factor).clamp(-rate, rate);
        self.run.speed_factor
    }

    /// Current platen speed factor (1 in explicit mode).
    pub fn speed_factor(&self) -> f64 {
        self.run.speed_factor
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
        let speed = self.update_speed_factor();
        let m = Measures {
            strain: self.run.last.strain,
            stress: self.run.last.stress,
            sensors: &self.run.sensors,
        };
        let command = self
            .run
            .controller
            .command(&self.settings.path, &m, self.dt() * speed);
        let drive = Drive {
            platens_active: true,
            top_velocity: command.top_velocity * speed,
            complete_kick: !self.run.fresh,
        };
        self.run.fresh = false;
        self.before_passes(command.drive_factor * speed);
        let e_elastic = self.passes(drive, sample);
        let s = sum_element_stats(&self.elem_buf);
        self.book_element_stats(&s);
        self.after_passes(&s);
        let (strain, lateral) = self.measure(&s);
        let (step, time) = (self.run.step, self.run.time);
        self.run.step += 1;
        self.run.time += self.dt();
        if s.first_non_finite != u32::MAX {
            return Err(self.non_finite_diagnostic(step, time, s.first_non_finite as usize));
        }
        let stress = self.run.last.stress;
        if !(strain.is_finite() && stress.is_finite()) {
            return Err(Diagnostic {
                step,
                time_s: time,
                summary: format!("non-finite measurement: strain {strain}, stress {stress} Pa"),
                details: vec![],
            });
        }
        if let Some(k) = self.run.sensors.iter().position(|v| !v.is_finite()) {
            return Err(Diagnostic {
                step,
                time_s: time,
                summary: format!(
                    "non-finite sensor {}: {}",
                    self.sensor_names[k], self.run.sensors[k]
                ),
                details: vec![],
            });
        }
        let m = Measures {
            strain,
            stress,
            sensors: &self.run.sensors,
        };
        (self.run.controller).update(&self.settings.path, &self.settings.stop, &m);
        let Some(e_el) = e_elastic else {
            return Ok(None);
        };
        self.sample_of(step, time, (strain, lateral), e_el, s.kinetic)
            .map(Some)
    }

    /// Before the passes: the sensors that read positions (at this step's
    /// positions, those the loads are computed at), then the fixtures'
    /// drive (`factor`: ramp, servo and speed factor on the segment's
    /// velocities) and external loads.
    fn before_passes(&mut self, factor: f64) {
        let (el, dt) = (&self.scene.elements, self.scene.params.dt);
        let fixtures = self.scene.fixtures.as_ref();
        for (k, s) in self.sensors.iter().enumerate() {
            if sensor::reads_positions(s) {
                self.run.sensors[k] = sensor::value(s, el, fixtures, &Energies::default());
            }
        }
        if let Some(fx) = self.scene.fixtures.as_mut() {
            let drive = match self.settings.path.0.get(self.run.controller.segment()) {
                Some(Segment::Drive(d)) => &d.drive[..],
                _ => &[],
            };
            fx.before_passes(el, dt, (drive, factor));
        }
    }

    /// After the passes: the fixtures' external work and the bodies' moves,
    /// then the sensors that read loads and energies.
    fn after_passes(&mut self, s: &ElementStats) {
        let (el, dt) = (&self.scene.elements, self.scene.params.dt);
        if let Some(fx) = self.scene.fixtures.as_mut() {
            self.run.ledger.w_ext += fx.after_passes(el, dt);
        }
        let l = &self.run.ledger;
        let energies = Energies {
            w_ext: l.w_ext,
            e_kinetic: s.kinetic,
            w_damage: l.w_damage,
            w_closure: l.w_released,
            w_friction: l.w_friction,
            w_damping: l.w_damping,
        };
        let fixtures = self.scene.fixtures.as_ref();
        for (k, sen) in self.sensors.iter().enumerate() {
            if !sensor::reads_positions(sen) {
                self.run.sensors[k] = sensor::value(sen, el, fixtures, &energies);
            }
        }
    }

    /// The passes of a step: the fused sweep where nothing runs between the
    /// bond and element passes (no contacts, no elastic energy to take at
    /// the bond pass's state), else the bond pass, the contacts and the
    /// element pass. Books the bond statistics; returns the elastic energy
    /// of the bond pass's state when `sample`.
    fn passes(&mut self, drive: Drive, sample: bool) -> Option<f64> {
        let fused = !sample && self.scene.contact.is_none();
        if fused {
            self.fused_step(drive);
        } else {
            bond_pass(&mut self.scene, &mut self.bond_buf);
        }
        let b = sum_bond_stats(&self.bond_buf);
        self.book_bond_stats(&b);
        if fused {
            return None;
        }
        // Contacts at the state the bond pass saw (nothing without contacts).
        let mut e_contact = 0.0;
        if let Some(c) = contact_pass(&mut self.scene, b.newly_broken > 0) {
            self.run.ledger.w_friction += c.friction_work + c.released;
            e_contact = c.elastic();
        }
        let e_elastic = sample.then(|| pass::elastic_energy(&self.scene) + e_contact);
        element_pass(&mut self.scene, drive, &mut self.elem_buf);
        e_elastic
    }

    /// The bond pass's criticality, law counts, broken bonds and energies.
    fn book_bond_stats(&mut self, b: &BondStats) {
        self.run.criticality = b.criticality;
        self.run.critical_bonds = b.critical_bonds;
        self.count_law(b);
        self.run.broken += b.newly_broken;
        let l = &mut self.run.ledger;
        l.w_damage += b.w_damage;
        l.w_released += b.w_released;
        l.w_friction += b.w_friction;
    }

    /// The element pass's external and damping work: damping up to this
    /// full step is the pending second half kick of the previous step plus
    /// this step's first.
    fn book_element_stats(&mut self, s: &ElementStats) {
        let l = &mut self.run.ledger;
        l.w_ext += s.w_ext;
        l.w_damping += l.w_damping_pending + s.w_damping_complete;
        l.w_damping_pending = s.w_damping_start;
    }

    /// The gauge strain and net-section stress of the element pass's sums
    /// (kept as the last measure), and the lateral strains along x and z.
    fn measure(&mut self, s: &ElementStats) -> (f64, (f64, f64)) {
        let area = self.scene.params.net_section_area;
        let stress = 0.5 * (s.reaction_bottom - s.reaction_top) / area;
        let gaps = self.gaps(&s.gauge);
        let gap0 = self.run.gauge_gap0;
        let strain = (gaps[0] - gap0[0]) / self.scene.params.gauge_length;
        let lateral = |k: usize| {
            if gap0[k] > 0.0 {
                (gaps[k] - gap0[k]) / gap0[k]
            } else {
                0.0
            }
        };
        self.run.last = Measure { strain, stress };
        (strain, (lateral(1), lateral(2)))
    }

    /// The sample of step `step` at `time` with the bonds' (and contacts')
    /// elastic energy `e_el`, and its energy balance (docs/model.md section 6):
    /// energy held beyond the energy put in by more than
    /// `solver.energy_growth_tolerance` stops the run.
    fn sample_of(
        &mut self,
        step: u64,
        time: f64,
        (strain, (strain_x, strain_z)): (f64, (f64, f64)),
        e_el: f64,
        kinetic: f64,
    ) -> Result<Sample, Diagnostic> {
        let l = self.run.ledger;
        let input = l.w_ext + l.e_initial;
        let held = e_el + kinetic + l.w_damage + l.w_released + l.w_friction + l.w_damping;
        self.run.ledger.scale = self.run.ledger.scale.max(input.abs()).max(e_el);
        let scale = self.run.ledger.scale;
        let residual = held - input;
        let balance_error = if scale > 0.0 {
            residual.abs() / scale
        } else {
            0.0
        };
        let bonds = &self.scene.bonds;
        let damage_mean = if bonds.is_empty() {
            0.0
        } else {
            bonds.history.iter().map(|s| s.damage).sum::<f64>() / bonds.len() as f64
        };
        let out = Sample {
            step,
            time_s: time,
            strain,
            strain_x,
            strain_z,
            stress_pa: self.run.last.stress,
            damage_mean,
            broken_bonds: self.run.broken,
            w_ext_j: l.w_ext,
            e_elastic_j: e_el,
            e_kinetic_j: kinetic,
            w_damage_j: l.w_damage,
            w_closure_j: l.w_released,
            w_friction_j: l.w_friction,
            w_damping_j: l.w_damping,
            balance_error,
            segment: self.run.controller.segment(),
            criticality: self.run.criticality,
            speed_factor: self.run.speed_factor,
        };
        if scale > 0.0 && residual > self.settings.energy_growth_tolerance * scale {
            return Err(self.energy_diagnostic(&out, residual));
        }
        Ok(out)
    }
}
