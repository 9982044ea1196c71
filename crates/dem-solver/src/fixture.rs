//! What holds and loads the specimen beyond the platens: the scene's
//! conditions per degree of freedom, its rigid bodies and gravity
//! ([`dem_scene::Description`]), as the step loop applies them.
//!
//! The elements a condition names, and those near a rigid body, are the
//! *held* elements: a bit set tells the element pass to take them one by one
//! (the others keep the SIMD lanes and the fused step), and their record
//! ([`Held`]) gives the pass their free degrees of freedom, their
//! prescribed velocity and their external load of the step. Before the
//! passes, [`Fixtures::before_passes`] computes those loads (conditions'
//! forces, ramped; each body's penalty contacts with Coulomb friction);
//! after them, [`Fixtures::after_passes`] books the external work and moves
//! the bodies. A body's contacts are searched among the elements within a
//! margin of it, re-listed every [`RELIST_EVERY`] steps or when the body
//! has moved by half the margin.

use dem_scene::{Body, Description, DriveTarget, FIXED, FREE};
use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

use crate::scene::Elements;

/// Steps between two listings of a body's candidate elements.
pub const RELIST_EVERY: u64 = 100;
/// The margin of a body's candidates, in contact radii.
const MARGIN: f64 = 0.5;
/// Tangential over normal contact stiffness of the bodies.
const TANGENTIAL_RATIO: f64 = 0.5;

/// A held element as the element pass reads it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Held {
    /// Element id.
    pub element: u32,
    /// 1 where the translation is free, 0 where prescribed.
    pub free_t: DVec3,
    /// Likewise for the rotations.
    pub free_r: DVec3,
    /// Prescribed velocity of the translations (0 where free), m/s.
    pub velocity: DVec3,
    /// External force and torque of this step (N, N m).
    pub force: DVec3,
    /// External torque (N m).
    pub torque: DVec3,
    /// Force of the conditions at full value (N).
    load: DVec3,
    /// Which driven condition moves each translation ([`FREE`], [`FIXED`] or an index).
    drive: [u16; 3],
    /// Force of the last step (for the work over the last drift), and the
    /// loads and velocity before this step's passes.
    force_prev: DVec3,
    total_prev: DVec3,
    velocity_prev: DVec3,
}

/// A rigid body's motion and contacts: plain state, all in a checkpoint.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BodyMotion {
    /// Displacement from the start (m).
    pub offset: DVec3,
    /// Velocity over the coming step (m/s).
    pub velocity: DVec3,
    /// Elements it may touch, sorted.
    pub candidates: Vec<u32>,
    /// Tangential spring of each candidate's contact (m).
    pub slip: Vec<DVec3>,
    /// Offset at the last listing, and the steps since.
    pub listed_at: DVec3,
    /// Steps since the last listing.
    pub since_listing: u64,
    /// Resultant of its contact forces on the specimen (N).
    pub force: DVec3,
    /// Their moment about its reference point (N m).
    pub moment: DVec3,
}

/// The mutable state of the fixtures (what a checkpoint holds).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FixtureState {
    /// Per body.
    pub bodies: Vec<BodyMotion>,
    /// Steps taken under the fixtures (the load ramp).
    pub steps: u64,
    /// Per held element (in their order), the external force of the last step.
    pub force_prev: Vec<DVec3>,
}

/// The scene's fixtures in the step loop.
#[derive(Clone, Debug)]
pub struct Fixtures {
    description: Description,
    /// One bit per element: held.
    bits: Vec<u64>,
    held: Vec<Held>,
    /// The held elements from conditions (the rest come from bodies).
    conditions: Vec<Held>,
    /// Current velocity of each driven condition (m/s).
    driven_velocity: Vec<DVec3>,
    state: FixtureState,
    ramp_steps: u64,
    /// Physical mass of each element and gravity, if any.
    gravity: Option<(DVec3, Vec<f64>)>,
    /// Gravity's work over the last drift, from before the passes to after.
    gravity_work: f64,
}

impl Fixtures {
    /// The fixtures of `d` on the elements at `position` (`mass`: their
    /// physical masses, for gravity), the conditions' loads ramped over
    /// `ramp_steps`.
    pub fn new(d: Description, position: &[DVec3], mass: Vec<f64>, ramp_steps: u64) -> Self {
        let n = position.len();
        let conditions = (d.holds.iter())
            .map(|h| {
                let mut x = Held {
                    element: h.element,
                    load: h.load,
                    free_t: DVec3::ONE,
                    free_r: DVec3::ONE,
                    drive: [FREE; 3],
                    ..Held::default()
                };
                for k in 0..6 {
                    let free = if h.dof[k] == FREE { 1.0 } else { 0.0 };
                    if k < 3 {
                        x.free_t[k] = free;
                        x.drive[k] = h.dof[k];
                    } else {
                        x.free_r[k - 3] = free;
                    }
                }
                x
            })
            .collect();
        let mut f = Fixtures {
            gravity: d.gravity.map(|g| (g, mass)),
            bits: vec![0; n.div_ceil(64)],
            held: Vec::new(),
            conditions,
            driven_velocity: vec![DVec3::ZERO; d.driven.len()],
            state: FixtureState {
                bodies: vec![BodyMotion::default(); d.bodies.len()],
                ..FixtureState::default()
            },
            ramp_steps,
            description: d,
            gravity_work: 0.0,
        };
        for (k, body) in f.description.bodies.iter().enumerate() {
            let r = &f.description.contact_radius;
            relist(body, &mut f.state.bodies[k], r, position);
        }
        f.rebuild_held();
        f
    }

    /// The scene it applies.
    pub fn description(&self) -> &Description {
        &self.description
    }

    /// Gravity and the physical masses it acts on.
    pub fn gravity(&self) -> Option<(DVec3, &[f64])> {
        self.gravity.as_ref().map(|(g, m)| (*g, &m[..]))
    }

    /// Whether any of the elements `e..e + n` is held.
    #[inline(always)]
    pub fn any_held(&self, e: usize, n: usize) -> bool {
        (e..e + n).any(|k| self.bits[k / 64] >> (k % 64) & 1 != 0)
    }

    /// The record of element `e`, if held.
    #[inline(always)]
    pub fn held(&self, e: usize) -> Option<&Held> {
        if self.bits[e / 64] >> (e % 64) & 1 == 0 {
            return None;
        }
        let k = self
            .held
            .binary_search_by_key(&(e as u32), |h| h.element)
            .ok()?;
        Some(&self.held[k])
    }

    /// The external force on element `e` in this step's loads (N): its
    /// conditions' and bodies' share, and gravity.
    pub fn external_force(&self, e: usize) -> DVec3 {
        let held = self.held(e).map_or(DVec3::ZERO, |h| h.force);
        let weight = self.gravity().map_or(DVec3::ZERO, |(g, m)| m[e] * g);
        held + weight
    }

    /// The bodies' motions.
    pub fn bodies(&self) -> &[BodyMotion] {
        &self.state.bodies
    }

    /// The mutable state (checkpoints).
    pub fn state(&self) -> FixtureState {
        let mut s = self.state.clone();
        s.force_prev = self.held.iter().map(|h| h.force_prev).collect();
        s
    }

    /// Puts a state back.
    pub fn restore(&mut self, s: FixtureState) -> Result<(), String> {
        if s.bodies.len() != self.state.bodies.len() {
            return Err(format!(
                "the checkpoint has {} rigid bodies, the scene {}",
                s.bodies.len(),
                self.state.bodies.len()
            ));
        }
        let prev = s.force_prev.clone();
        self.state = s;
        self.rebuild_held();
        if prev.len() != self.held.len() {
            return Err(format!(
                "the checkpoint holds {} elements, the scene {}",
                prev.len(),
                self.held.len()
            ));
        }
        self.held
            .iter_mut()
            .zip(prev)
            .for_each(|(h, p)| h.force_prev = p);
        Ok(())
    }

    /// Sets the velocities of the drive's targets for the next step:
    /// `factor` times each nominal velocity; every other target held.
    fn set_drive(&mut self, drive: &[(DriveTarget, DVec3)], factor: f64) {
        self.driven_velocity
            .iter_mut()
            .for_each(|v| *v = DVec3::ZERO);
        self.state
            .bodies
            .iter_mut()
            .for_each(|b| b.velocity = DVec3::ZERO);
        for (t, v) in drive {
            match *t {
                DriveTarget::Condition(k) => self.driven_velocity[k] = factor * *v,
                DriveTarget::Body(k) => self.state.bodies[k].velocity = factor * *v,
            }
        }
        for h in &mut self.held {
            for k in 0..3 {
                h.velocity[k] = match h.drive[k] {
                    FREE | FIXED => 0.0,
                    c => self.driven_velocity[c as usize][k],
                };
            }
        }
    }

    /// Before the passes of a step: lists the bodies' candidates when due,
    /// sets the velocities of the drive (`factor` times each nominal one;
    /// every target not in `drive` is held), then this step's external
    /// loads of the held elements (the conditions' forces, ramped, and the
    /// bodies' contacts), and notes their loads and velocities for the work.
    pub fn before_passes(
        &mut self,
        el: &Elements,
        dt: f64,
        (drive, factor): (&[(DriveTarget, DVec3)], f64),
    ) {
        self.relist_due(el);
        self.set_drive(drive, factor);
        let ramp = crate::loading::ramp(self.state.steps, self.ramp_steps);
        if let Some((g, mass)) = &self.gravity {
            // Gravity's work over the last drift, m g . v dt with the drift's
            // velocity (as the other external work, booked after the passes).
            let p: DVec3 = (mass.iter().zip(&el.velocity)).map(|(m, v)| *m * *v).sum();
            self.gravity_work = g.dot(p) * dt;
        }
        for h in &mut self.held {
            let e = h.element as usize;
            h.force = ramp * h.load;
            h.torque = DVec3::ZERO;
            h.total_prev = el.force[e];
            h.velocity_prev = el.velocity[e];
        }
        for (k, body) in self.description.bodies.iter().enumerate() {
            let m = &mut self.state.bodies[k];
            contacts(
                body,
                m,
                &self.description.contact_radius,
                el,
                &mut self.held,
                dt,
            );
        }
    }

    /// After the passes: the external work of the step over the last drift
    /// (J; the held translations against the bonds, the external loads on
    /// the free ones, both trapezoidal in time), and the bodies moved.
    pub fn after_passes(&mut self, el: &Elements, dt: f64) -> f64 {
        let mut w = 0.0;
        for h in &mut self.held {
            let e = h.element as usize;
            let held = DVec3::ONE - h.free_t;
            let bonds = (h.total_prev - h.force_prev) + (el.force[e] - h.force);
            w -= 0.5 * (bonds * held).dot(h.velocity_prev) * dt;
            w += 0.5 * ((h.force_prev + h.force) * h.free_t).dot(h.velocity_prev) * dt;
            h.force_prev = h.force;
        }
        w += std::mem::take(&mut self.gravity_work);
        for b in &mut self.state.bodies {
            b.offset += b.velocity * dt;
            b.since_listing += 1;
        }
        self.state.steps += 1;
        w
    }

    /// Lists the candidates of every body that is due and rebuilds the
    /// held records if any list changed.
    fn relist_due(&mut self, el: &Elements) {
        let mut changed = false;
        let r = &self.description.contact_radius;
        let margin = 0.5 * MARGIN * mean(r);
        for (k, body) in self.description.bodies.iter().enumerate() {
            let m = &mut self.state.bodies[k];
            if m.since_listing >= RELIST_EVERY || (m.offset - m.listed_at).length() > margin {
                changed |= relist(body, m, r, &el.position);
            }
        }
        if changed {
            self.rebuild_held();
        }
    }

    /// The held records: the conditions' elements and the bodies'
    /// candidates, sorted, their bits set.
    fn rebuild_held(&mut self) {
        let old: Vec<Held> = std::mem::take(&mut self.held);
        let mut held = self.conditions.clone();
        for b in &self.state.bodies {
            for &e in &b.candidates {
                held.push(Held {
                    element: e,
                    free_t: DVec3::ONE,
                    free_r: DVec3::ONE,
                    drive: [FREE; 3],
                    ..Held::default()
                });
            }
        }
        held.sort_by_key(|h| h.element);
        held.dedup_by_key(|h| h.element);
        // Keep the last force of elements that stay held (the velocities
        // are set by the next step's drive).
        for h in &mut held {
            if let Ok(k) = old.binary_search_by_key(&h.element, |o| o.element) {
                h.force_prev = old[k].force_prev;
            }
        }
        self.bits.iter_mut().for_each(|b| *b = 0);
        for h in &held {
            let e = h.element as usize;
            self.bits[e / 64] |= 1 << (e % 64);
        }
        self.held = held;
    }
}

fn mean(r: &[f64]) -> f64 {
    if r.is_empty() {
        0.0
    } else {
        r.iter().sum::<f64>() / r.len() as f64
    }
}

/// Lists the elements within their contact radius plus the margin of the
/// body; keeps the slip of those that stay. Returns whether the list changed.
fn relist(body: &Body, m: &mut BodyMotion, radius: &[f64], x: &[DVec3]) -> bool {
    let list: Vec<u32> = (0..x.len())
        .filter(|&e| body.shape.distance(x[e], m.offset).0 < (1.0 + MARGIN) * radius[e])
        .map(|e| e as u32)
        .collect();
    let slip = (list.iter())
        .map(|e| {
            m.candidates
                .binary_search(e)
                .map_or(DVec3::ZERO, |k| m.slip[k])
        })
        .collect();
    let changed = list != m.candidates;
    m.candidates = list;
    m.slip = slip;
    m.listed_at = m.offset;
    m.since_listing = 0;
    changed
}

/// The body's reference point (moment of its forces): the plane's point,
/// the box's centre, the cylinder's mid-axis.
fn reference_point(body: &Body, offset: DVec3) -> DVec3 {
    offset
        + match body.shape {
            dem_scene::BodyShape::Plane { point, .. } => point,
            dem_scene::BodyShape::Box { min, max } => 0.5 * (min + max),
            dem_scene::BodyShape::Cylinder {
                base, axis, length, ..
            } => base + 0.5 * length * axis,
        }
}

/// The penalty contacts of one body with its candidates: normal force
/// `k_n delta` (`k_n = stiffness_per_radius x r`, `delta` the overlap of
/// the element's contact sphere), Coulomb friction with an elastic slip
/// spring (`k_t = 0.5 k_n`), added to the held records; the body's
/// resultant and moment.
fn contacts(
    body: &Body,
    m: &mut BodyMotion,
    radius: &[f64],
    el: &Elements,
    held: &mut [Held],
    dt: f64,
) {
    let (mut force, mut moment) = (DVec3::ZERO, DVec3::ZERO);
    let origin = reference_point(body, m.offset);
    for (c, &e) in m.candidates.iter().enumerate() {
        let e = e as usize;
        let x = el.position[e];
        let (d, n) = body.shape.distance(x, m.offset);
        let r = radius[e];
        let delta = r - d;
        if delta <= 0.0 {
            m.slip[c] = DVec3::ZERO;
            continue;
        }
        let k_n = body.stiffness_per_radius * r;
        let f_n = k_n * delta;
        let arm = -(r - 0.5 * delta) * n;
        let mut f = f_n * n;
        let mut t = DVec3::ZERO;
        if body.friction > 0.0 {
            let rot: DMat3 = el.rotation[e];
            let omega = rot * ((rot.transpose() * el.angular_momentum[e]) * el.inv_inertia[e]);
            let v_rel = el.velocity[e] + omega.cross(arm) - m.velocity;
            let v_t = v_rel - v_rel.dot(n) * n;
            let s = m.slip[c];
            let mut slip = s - s.dot(n) * n + v_t * dt;
            let k_t = TANGENTIAL_RATIO * k_n;
            let mut f_t = -k_t * slip;
            let cap = body.friction * f_n;
            if f_t.length() > cap {
                f_t *= cap / f_t.length();
                slip = -f_t / k_t;
            }
            m.slip[c] = slip;
            f += f_t;
            t = arm.cross(f_t);
        }
        let k = held
            .binary_search_by_key(&(e as u32), |h| h.element)
            .expect("a body's candidates are held");
        held[k].force += f;
        held[k].torque += t;
        force += f;
        moment += (x + arm - origin).cross(f);
    }
    m.force = force;
    m.moment = moment;
}
