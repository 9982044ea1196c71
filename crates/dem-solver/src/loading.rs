//! The loading path: what moves, and when a segment ends.
//!
//! A platen segment drives the top platen at the nominal speed
//! (`strain_rate x height`) towards its target on the gauge strain or the
//! net-section stress (docs/model.md, "Loading"). A drive segment moves the
//! scene's driven conditions and rigid bodies at their velocities until a
//! sensor test is met, optionally scaled by a servo that makes a sensor
//! follow a rate. Every segment start ramps the speed up along a smoothstep
//! (a reversal is a velocity jump; the ramp keeps the stress waves it sends
//! small). Stop rules end the whole path.

use dem_geometry::InputError;
use dem_scene::{Description, DriveTarget, ServoSpec, UntilSpec};
use glam::DVec3;

use crate::config::{LoadingSpec, SegmentSpec};

/// One segment of the loading path, as the controller follows it (the
/// case's [`SegmentSpec`], plain).
#[derive(Clone, Debug, PartialEq)]
pub enum Segment {
    /// Until the gauge strain reaches `target`.
    Strain {
        /// Gauge strain.
        target: f64,
    },
    /// Until the net-section stress reaches `target` (Pa).
    Stress {
        /// Stress (Pa).
        target: f64,
    },
    /// Until the stress reaches `target` times the tensile peak so far.
    StressOverPeak {
        /// Multiple of the peak.
        target: f64,
    },
    /// Past the peak, until the stress falls below `peak_fraction` of it.
    Softening {
        /// Fraction of the peak.
        peak_fraction: f64,
    },
    /// Driven conditions and bodies move until a sensor test is met.
    Drive(DriveSegment),
}

/// A drive segment, its names resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct DriveSegment {
    /// What moves and its nominal velocity (m/s).
    pub drive: Vec<(DriveTarget, DVec3)>,
    /// When it ends.
    pub until: Until,
    /// The servo scaling the drive.
    pub servo: Option<Servo>,
}

/// A test on a sensor (segment end, stop rule).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Until {
    /// Sensor index.
    pub sensor: usize,
    /// The test.
    pub test: Test,
}

/// What [`Until`] tests.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Test {
    /// The value is at or above.
    Above(f64),
    /// The value is at or below.
    Below(f64),
    /// Past the peak: once above this fraction of it, falls below it.
    Softening(f64),
}

/// A servo: the drive scaled so that a sensor follows a rate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Servo {
    /// Sensor index.
    pub sensor: usize,
    /// Rate (sensor units per second).
    pub rate: f64,
    /// Largest drive scale.
    pub max_factor: f64,
    /// Steps of lag corrected at full scale.
    pub response_steps: f64,
}

/// The segments of a loading path, in order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoadingPath(pub Vec<Segment>);

impl LoadingPath {
    /// The path of `spec` in a scene without sensors (platen segments only;
    /// a drive segment is refused by [`LoadingPath::resolve`]).
    pub fn of(spec: &LoadingSpec) -> Self {
        let (path, _) = Self::resolve(spec, &Description::default(), &|_, _| true)
            .expect("platen segments resolve without a scene");
        path
    }

    /// The path of `spec` and its stop rules, the names of drives and
    /// sensors resolved on the scene `d`; `connected(drive, sensor)` tells
    /// whether a servo's drive reaches its sensor through the bonds.
    #[allow(clippy::type_complexity)]
    pub fn resolve(
        spec: &LoadingSpec,
        d: &Description,
        connected: &dyn Fn(DriveTarget, usize) -> bool,
    ) -> Result<(Self, Vec<Until>), Vec<InputError>> {
        let mut errors = Vec::new();
        let mut segments = Vec::new();
        for (k, s) in spec.path.iter().enumerate() {
            let p = format!("loading.path[{k}]");
            segments.push(match s {
                SegmentSpec::Strain { target } => Segment::Strain { target: *target },
                SegmentSpec::Stress { target } => Segment::Stress { target: *target },
                SegmentSpec::StressOverPeak { target } => {
                    Segment::StressOverPeak { target: *target }
                }
                SegmentSpec::Softening { peak_fraction } => Segment::Softening {
                    peak_fraction: *peak_fraction,
                },
                SegmentSpec::Drive {
                    drive,
                    until,
                    servo,
                } => {
                    let mut targets = Vec::new();
                    for (name, v) in drive {
                        match d.target(name) {
                            Some(t) => targets.push((t, DVec3::from_array(*v))),
                            None => errors.push(InputError::new(
                                format!("{p}.drive.{}", name.escape_debug()),
                                format!(
                                    "no driven condition or rigid body {name:?} (driven: {:?}, bodies: {:?})",
                                    d.driven,
                                    d.bodies.iter().map(|b| &b.name).collect::<Vec<_>>()
                                ),
                            )),
                        }
                    }
                    let until = resolve_until(until, d, &format!("{p}.until"), &mut errors);
                    let servo = servo.as_ref().and_then(|sv| {
                        resolve_servo(sv, d, &targets, connected, &format!("{p}.servo"), &mut errors)
                    });
                    match until {
                        Some(until) => Segment::Drive(DriveSegment {
                            drive: targets,
                            until,
                            servo,
                        }),
                        None => continue,
                    }
                }
            });
        }
        let stop = (spec.stop.iter().enumerate())
            .filter_map(|(k, u)| resolve_until(u, d, &format!("loading.stop[{k}]"), &mut errors))
            .collect();
        if errors.is_empty() {
            Ok((LoadingPath(segments), stop))
        } else {
            Err(errors)
        }
    }

    /// Number of segments.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// True for a path without segments.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

fn sensor_index(
    d: &Description,
    name: &str,
    path: &str,
    errors: &mut Vec<InputError>,
) -> Option<usize> {
    let k = d.sensor(name);
    if k.is_none() {
        errors.push(InputError::new(
            format!("{path}.sensor"),
            format!(
                "no sensor {name:?} in output.sensors (there are {:?})",
                d.sensor_names
            ),
        ));
    }
    k
}

fn resolve_until(
    u: &UntilSpec,
    d: &Description,
    path: &str,
    errors: &mut Vec<InputError>,
) -> Option<Until> {
    let sensor = sensor_index(d, &u.sensor, path, errors)?;
    let test = match (u.above, u.below, u.softening) {
        (Some(v), None, None) => Test::Above(v),
        (None, Some(v), None) => Test::Below(v),
        (None, None, Some(f)) => Test::Softening(f),
        _ => return None, // refused by UntilSpec::errors
    };
    Some(Until { sensor, test })
}

fn resolve_servo(
    s: &ServoSpec,
    d: &Description,
    targets: &[(DriveTarget, DVec3)],
    connected: &dyn Fn(DriveTarget, usize) -> bool,
    path: &str,
    errors: &mut Vec<InputError>,
) -> Option<Servo> {
    let sensor = sensor_index(d, &s.sensor, path, errors)?;
    if let Some((t, _)) = targets.iter().find(|(t, _)| !connected(*t, sensor)) {
        let name = match *t {
            DriveTarget::Condition(k) => &d.driven[k],
            DriveTarget::Body(k) => &d.bodies[k].name,
        };
        errors.push(InputError::new(
            format!("{path}.sensor"),
            format!(
                "the drive {name:?} and the sensor {:?} are not connected through bonds: the servo could not move the sensor",
                s.sensor
            ),
        ));
        return None;
    }
    Some(Servo {
        sensor,
        rate: s.rate,
        max_factor: s.max_factor,
        response_steps: s.response_steps,
    })
}

/// What happened at a control update.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControlEvent {
    /// Keep going in the current segment.
    Continue,
    /// Segment `k` reached its target; the next one starts.
    SegmentDone(usize),
    /// The last segment reached its target.
    Finished,
}

/// The measurements a control update reads.
#[derive(Clone, Copy, Debug)]
pub struct Measures<'a> {
    /// Gauge strain.
    pub strain: f64,
    /// Net-section stress (Pa).
    pub stress: f64,
    /// The sensors' values, in `output.sensors` order.
    pub sensors: &'a [f64],
}

/// What the controller commands for the next step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// y-velocity of the top platen (m/s; 0 in a drive segment).
    pub top_velocity: f64,
    /// Scale of the drive segment's velocities (ramp x servo; 0 in a
    /// platen segment).
    pub drive_factor: f64,
}

/// Where the loading stands on its [`LoadingPath`]: plain state, all of it
/// in a checkpoint (the path comes from the case and is passed in).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Controller {
    speed: f64,
    ramp_steps: u64,
    index: usize,
    direction: f64,
    steps_in_segment: u64,
    segment_started: bool,
    segment_max_stress: f64,
    peak_stress: f64,
    strain_at_peak: f64,
    /// Highest value of each sensor so far.
    sensor_peak: Vec<f64>,
    /// Highest value of the segment's `until` sensor in the segment.
    segment_max_sensor: f64,
    /// Where the servo wants its sensor now.
    servo_target: f64,
    /// The stop rule that ended the path.
    stopped_by: Option<usize>,
}

impl Controller {
    /// A controller for `spec` on a specimen of height `height` (m) with
    /// `sensors` sensors.
    pub fn new(spec: &LoadingSpec, height: f64, sensors: usize) -> Self {
        Controller {
            speed: spec.strain_rate * height,
            ramp_steps: spec.ramp_steps,
            index: 0,
            direction: 0.0,
            steps_in_segment: 0,
            segment_started: false,
            segment_max_stress: f64::NEG_INFINITY,
            peak_stress: 0.0,
            strain_at_peak: 0.0,
            sensor_peak: vec![f64::NEG_INFINITY; sensors],
            segment_max_sensor: f64::NEG_INFINITY,
            servo_target: 0.0,
            stopped_by: None,
        }
    }

    /// Index of the current segment (== number of segments when finished).
    pub fn segment(&self) -> usize {
        self.index
    }

    /// Highest tensile stress so far (Pa) and the strain it was reached at.
    pub fn peak(&self) -> (f64, f64) {
        (self.peak_stress, self.strain_at_peak)
    }

    /// Highest value of each sensor so far (`-inf` before the first step).
    pub fn sensor_peaks(&self) -> &[f64] {
        &self.sensor_peak
    }

    /// The stop rule (index into `loading.stop`) that ended the path.
    pub fn stopped_by(&self) -> Option<usize> {
        self.stopped_by
    }

    /// Whether the whole path is done.
    pub fn finished(&self, path: &LoadingPath) -> bool {
        self.index >= path.len()
    }

    /// The smoothstep ramp of the speed after a segment start.
    fn ramp(&self) -> f64 {
        ramp(self.steps_in_segment, self.ramp_steps)
    }

    /// What moves over the next step, given the current measurements
    /// (`dt`: the step times the quasi-static speed factor, the time the
    /// drive's velocities act over); starts a segment if needed.
    pub fn command(&mut self, path: &LoadingPath, m: &Measures, dt: f64) -> Command {
        let idle = Command {
            top_velocity: 0.0,
            drive_factor: 0.0,
        };
        if self.finished(path) {
            return idle;
        }
        if !self.segment_started {
            self.start_segment(&path.0[self.index], m);
        }
        let ramp = self.ramp();
        match &path.0[self.index] {
            Segment::Drive(d) => Command {
                top_velocity: 0.0,
                drive_factor: ramp * d.servo.map_or(1.0, |s| self.servo_factor(&s, m, dt)),
            },
            _ => Command {
                top_velocity: self.direction * self.speed * ramp,
                ..idle
            },
        }
    }

    /// The servo's drive scale: the target moves at the rate, never more
    /// than a full-scale correction ahead of the sensor (no wind-up); the
    /// scale is the lag over `response_steps` steps of rate, in
    /// `[0, max_factor]`.
    fn servo_factor(&mut self, s: &Servo, m: &Measures, dt: f64) -> f64 {
        let value = m.sensors[s.sensor];
        let step = s.rate * dt;
        let full = step * s.response_steps;
        self.servo_target = (self.servo_target + step).min(value + full * s.max_factor);
        ((self.servo_target - value) / full).clamp(0.0, s.max_factor)
    }

    fn start_segment(&mut self, segment: &Segment, m: &Measures) {
        self.segment_started = true;
        self.steps_in_segment = 0;
        self.segment_max_stress = m.stress;
        let (strain, stress) = (m.strain, m.stress);
        self.direction = match segment {
            Segment::Strain { target } => sign(target - strain),
            Segment::Stress { target } => sign(target - stress),
            Segment::StressOverPeak { target } => sign(target * self.peak_stress - stress),
            Segment::Softening { .. } | Segment::Drive(_) => 1.0,
        };
        if let Segment::Drive(d) = segment {
            self.segment_max_sensor = m.sensors[d.until.sensor];
            if let Some(s) = d.servo {
                self.servo_target = m.sensors[s.sensor];
            }
        }
    }

    /// Whether `u` is met by the measurements (`segment_max`: the highest
    /// value of its sensor over the span it looks at).
    fn met(&self, u: &Until, m: &Measures, segment_max: f64) -> bool {
        let v = m.sensors[u.sensor];
        match u.test {
            Test::Above(x) => v >= x,
            Test::Below(x) => v <= x,
            Test::Softening(f) => {
                let peak = self.sensor_peak[u.sensor];
                peak > 0.0 && segment_max > f * peak && v < f * peak
            }
        }
    }

    /// Records the measurements after a step and checks the segment's end
    /// and the stop rules.
    pub fn update(&mut self, path: &LoadingPath, stop: &[Until], m: &Measures) -> ControlEvent {
        let (strain, stress) = (m.strain, m.stress);
        if stress > self.peak_stress {
            self.peak_stress = stress;
            self.strain_at_peak = strain;
        }
        for (p, v) in self.sensor_peak.iter_mut().zip(m.sensors) {
            *p = p.max(*v);
        }
        if self.finished(path) {
            return ControlEvent::Finished;
        }
        let segment = &path.0[self.index];
        if !self.segment_started {
            self.start_segment(segment, m);
        }
        self.steps_in_segment += 1;
        self.segment_max_stress = self.segment_max_stress.max(stress);
        let d = self.direction;
        let reached = match segment {
            Segment::Strain { target } => d == 0.0 || (strain - target) * d >= 0.0,
            Segment::Stress { target } => d == 0.0 || (stress - target) * d >= 0.0,
            Segment::StressOverPeak { target } => {
                let t = target * self.peak_stress;
                d == 0.0 || (stress - t) * d >= 0.0
            }
            Segment::Softening { peak_fraction } => {
                let limit = peak_fraction * self.peak_stress;
                // The stress must first climb above the limit in this
                // segment, then fall below it (past the peak).
                self.peak_stress > 0.0
                    && self.segment_max_stress > limit
                    && stress < limit
                    && strain > self.strain_at_peak
            }
            Segment::Drive(dr) => {
                let v = m.sensors[dr.until.sensor];
                self.segment_max_sensor = self.segment_max_sensor.max(v);
                self.met(&dr.until, m, self.segment_max_sensor)
            }
        };
        let stopped = (stop.iter()).position(|u| self.met(u, m, self.sensor_peak[u.sensor]));
        if stopped.is_some() {
            self.stopped_by = stopped;
            self.index = path.len();
            self.segment_started = false;
            return ControlEvent::Finished;
        }
        if !reached {
            return ControlEvent::Continue;
        }
        let done = self.index;
        self.index += 1;
        self.segment_started = false;
        if self.finished(path) {
            ControlEvent::Finished
        } else {
            ControlEvent::SegmentDone(done)
        }
    }
}

/// The smoothstep ramp `s^2 (3 - 2 s)`, `s = min(1, (steps + 1) /
/// ramp_steps)`, of a step `steps` after its start (1 for `ramp_steps` 0):
/// the drive's speed after a segment start, the conditions' loads after the
/// start of loading.
pub fn ramp(steps: u64, ramp_steps: u64) -> f64 {
    if ramp_steps == 0 {
        1.0
    } else {
        let s = ((steps + 1) as f64 / ramp_steps as f64).min(1.0);
        s * s * (3.0 - 2.0 * s)
    }
}

fn sign(a: f64) -> f64 {
    if a > 0.0 {
        1.0
    } else if a < 0.0 {
        -1.0
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::PlatenSpec;

    fn spec(path: Vec<SegmentSpec>) -> LoadingSpec {
        LoadingSpec {
            strain_rate: 1.0,
            ramp_steps: 0,
            platens: PlatenSpec::Glued,
            path,
            conditions: vec![],
            bodies: vec![],
            gravity: None,
            stop: vec![],
        }
    }

    fn m(strain: f64, stress: f64) -> Measures<'static> {
        Measures {
            strain,
            stress,
            sensors: &[],
        }
    }

    #[test]
    fn strain_then_stress_over_peak() {
        let s = spec(vec![
            SegmentSpec::Strain { target: 1e-3 },
            SegmentSpec::StressOverPeak { target: -1.0 },
        ]);
        let (mut c, p) = (Controller::new(&s, 2.0, 0), LoadingPath::of(&s));
        assert_eq!(c.command(&p, &m(0.0, 0.0), 1.0).top_velocity, 2.0);
        assert_eq!(c.update(&p, &[], &m(5e-4, 1e6)), ControlEvent::Continue);
        assert_eq!(
            c.update(&p, &[], &m(1e-3, 2e6)),
            ControlEvent::SegmentDone(0)
        );
        assert_eq!(c.command(&p, &m(1e-3, 2e6), 1.0).top_velocity, -2.0);
        assert_eq!(c.update(&p, &[], &m(0.0, -1.0e6)), ControlEvent::Continue);
        assert_eq!(c.update(&p, &[], &m(-1e-4, -2.0e6)), ControlEvent::Finished);
        assert_eq!(c.peak(), (2e6, 1e-3));
        assert_eq!(c.command(&p, &m(0.0, 0.0), 1.0).top_velocity, 0.0);
    }

    #[test]
    fn softening_needs_a_climb_first() {
        let s = spec(vec![
            SegmentSpec::Strain { target: 1e-3 },
            SegmentSpec::Stress { target: -1e6 },
            SegmentSpec::Softening {
                peak_fraction: 0.15,
            },
        ]);
        let (mut c, p) = (Controller::new(&s, 1.0, 0), LoadingPath::of(&s));
        c.command(&p, &m(0.0, 0.0), 1.0);
        c.update(&p, &[], &m(1e-3, 3e6));
        c.command(&p, &m(1e-3, 3e6), 1.0);
        assert_eq!(
            c.update(&p, &[], &m(0.0, -1e6)),
            ControlEvent::SegmentDone(1)
        );
        c.command(&p, &m(0.0, -1e6), 1.0);
        // Starts below 15 % of the peak: not done.
        assert_eq!(c.update(&p, &[], &m(1e-4, 0.0)), ControlEvent::Continue);
        assert_eq!(c.update(&p, &[], &m(1.1e-3, 2e6)), ControlEvent::Continue);
        assert_eq!(c.update(&p, &[], &m(2e-3, 0.4e6)), ControlEvent::Finished);
    }

    #[test]
    fn ramp_is_smooth() {
        let mut s = spec(vec![SegmentSpec::Strain { target: 1.0 }]);
        s.ramp_steps = 4;
        let (mut c, p) = (Controller::new(&s, 1.0, 0), LoadingPath::of(&s));
        let v0 = c.command(&p, &m(0.0, 0.0), 1.0).top_velocity;
        assert!(v0 > 0.0 && v0 < 1.0);
        for _ in 0..4 {
            c.update(&p, &[], &m(0.0, 0.0));
        }
        assert_eq!(c.command(&p, &m(0.0, 0.0), 1.0).top_velocity, 1.0);
    }

    fn drive_path(until: Until, servo: Option<Servo>) -> LoadingPath {
        LoadingPath(vec![Segment::Drive(DriveSegment {
            drive: vec![(DriveTarget::Body(0), DVec3::new(0.0, -1.0, 0.0))],
            until,
            servo,
        })])
    }

    fn sensors(v: &[f64]) -> Measures<'_> {
        Measures {
            strain: 0.0,
            stress: 0.0,
            sensors: v,
        }
    }

    #[test]
    fn a_drive_segment_ends_on_softening_of_its_sensor() {
        let s = spec(vec![]);
        let until = Until {
            sensor: 0,
            test: Test::Softening(0.3),
        };
        let (mut c, p) = (Controller::new(&s, 1.0, 1), drive_path(until, None));
        assert_eq!(c.command(&p, &sensors(&[0.0]), 1.0).drive_factor, 1.0);
        for v in [1.0, 5.0, 10.0, 4.0] {
            assert_eq!(c.update(&p, &[], &sensors(&[v])), ControlEvent::Continue);
        }
        assert_eq!(c.sensor_peaks(), &[10.0]);
        assert_eq!(c.update(&p, &[], &sensors(&[2.9])), ControlEvent::Finished);
        assert_eq!(c.command(&p, &sensors(&[2.9]), 1.0).drive_factor, 0.0);
    }

    #[test]
    fn a_stop_rule_ends_the_path() {
        let s = spec(vec![]);
        let until = Until {
            sensor: 0,
            test: Test::Above(100.0),
        };
        let stop = [Until {
            sensor: 1,
            test: Test::Below(-1.0),
        }];
        let (mut c, p) = (Controller::new(&s, 1.0, 2), drive_path(until, None));
        c.command(&p, &sensors(&[0.0, 0.0]), 1.0);
        assert_eq!(
            c.update(&p, &stop, &sensors(&[1.0, 0.0])),
            ControlEvent::Continue
        );
        assert_eq!(
            c.update(&p, &stop, &sensors(&[2.0, -1.0])),
            ControlEvent::Finished
        );
        assert_eq!(c.stopped_by(), Some(0));
        assert!(c.finished(&p));
    }

    #[test]
    fn the_servo_scales_the_drive_by_the_lag_and_never_reverses_it() {
        let s = spec(vec![]);
        let until = Until {
            sensor: 0,
            test: Test::Above(1.0),
        };
        let servo = Servo {
            sensor: 0,
            rate: 1.0,
            max_factor: 4.0,
            response_steps: 10.0,
        };
        let (mut c, p) = (Controller::new(&s, 1.0, 1), drive_path(until, Some(servo)));
        // dt 0.01: the target moves 0.01 per step; full scale at 0.1 behind.
        let f = c.command(&p, &sensors(&[0.0]), 0.01).drive_factor;
        assert!((f - 0.1).abs() < 1e-12, "{f}");
        c.update(&p, &[], &sensors(&[0.0]));
        // The sensor stalls: the lag grows, and with it the scale.
        let f = c.command(&p, &sensors(&[0.0]), 0.01).drive_factor;
        assert!((f - 0.2).abs() < 1e-12, "{f}");
        c.update(&p, &[], &sensors(&[0.5]));
        // Ahead of its target: the drive stops, it does not go back.
        assert_eq!(c.command(&p, &sensors(&[0.5]), 0.01).drive_factor, 0.0);
        c.update(&p, &[], &sensors(&[0.5]));
        // Far behind (no wind-up): at most max_factor.
        for _ in 0..1000 {
            c.command(&p, &sensors(&[0.5]), 0.01);
            c.update(&p, &[], &sensors(&[0.5]));
        }
        assert_eq!(c.command(&p, &sensors(&[0.5]), 0.01).drive_factor, 4.0);
    }
}
