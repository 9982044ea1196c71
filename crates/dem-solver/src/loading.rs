//! The loading path: which way the top platen moves, and when a segment ends.
//!
//! Each segment drives the top platen at the nominal speed (`strain_rate x
//! height`), towards its target, with a smoothstep ramp of the speed after
//! every segment start (a reversal is a velocity jump; the ramp keeps the
//! stress waves it sends small). Targets are checked on the measured gauge
//! strain and net-section stress (MODEL.md section 5).

use crate::config::{LoadingSpec, SegmentSpec};

/// One segment of the loading path, as the controller follows it (the
/// case's [`SegmentSpec`], plain).
#[derive(Clone, Copy, Debug, PartialEq)]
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
}

/// The segments of a loading path, in order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoadingPath(pub Vec<Segment>);

impl LoadingPath {
    /// The path of `spec.path`.
    pub fn of(spec: &LoadingSpec) -> Self {
        LoadingPath(
            spec.path
                .iter()
                .map(|s| match *s {
                    SegmentSpec::Strain { target } => Segment::Strain { target },
                    SegmentSpec::Stress { target } => Segment::Stress { target },
                    SegmentSpec::StressOverPeak { target } => Segment::StressOverPeak { target },
                    SegmentSpec::Softening { peak_fraction } => {
                        Segment::Softening { peak_fraction }
                    }
                })
                .collect(),
        )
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
}

impl Controller {
    /// A controller for `spec` on a specimen of height `height` (m).
    pub fn new(spec: &LoadingSpec, height: f64) -> Self {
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

    /// Whether the whole path is done.
    pub fn finished(&self, path: &LoadingPath) -> bool {
        self.index >= path.len()
    }

    /// y-velocity of the top platen for the next step (m/s), given the
    /// current measurements; starts a segment if needed.
    pub fn velocity(&mut self, path: &LoadingPath, strain: f64, stress: f64) -> f64 {
        if self.finished(path) {
            return 0.0;
        }
        if !self.segment_started {
            self.start_segment(path.0[self.index], strain, stress);
        }
        let ramp = if self.ramp_steps == 0 {
            1.0
        } else {
            let s = ((self.steps_in_segment + 1) as f64 / self.ramp_steps as f64).min(1.0);
            s * s * (3.0 - 2.0 * s)
        };
        self.direction * self.speed * ramp
    }

    fn start_segment(&mut self, segment: Segment, strain: f64, stress: f64) {
        self.segment_started = true;
        self.steps_in_segment = 0;
        self.segment_max_stress = stress;
        self.direction = match segment {
            Segment::Strain { target } => sign(target - strain),
            Segment::Stress { target } => sign(target - stress),
            Segment::StressOverPeak { target } => sign(target * self.peak_stress - stress),
            Segment::Softening { .. } => 1.0,
        };
    }

    /// Records the measurements after a step and checks the target.
    pub fn update(&mut self, path: &LoadingPath, strain: f64, stress: f64) -> ControlEvent {
        if stress > self.peak_stress {
            self.peak_stress = stress;
            self.strain_at_peak = strain;
        }
        if self.finished(path) {
            return ControlEvent::Finished;
        }
        let segment = path.0[self.index];
        if !self.segment_started {
            self.start_segment(segment, strain, stress);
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
        };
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
        }
    }

    #[test]
    fn strain_then_stress_over_peak() {
        let s = spec(vec![
            SegmentSpec::Strain { target: 1e-3 },
            SegmentSpec::StressOverPeak { target: -1.0 },
        ]);
        let (mut c, p) = (Controller::new(&s, 2.0), LoadingPath::of(&s));
        assert_eq!(c.velocity(&p, 0.0, 0.0), 2.0);
        assert_eq!(c.update(&p, 5e-4, 1e6), ControlEvent::Continue);
        assert_eq!(c.update(&p, 1e-3, 2e6), ControlEvent::SegmentDone(0));
        assert_eq!(c.velocity(&p, 1e-3, 2e6), -2.0);
        assert_eq!(c.update(&p, 0.0, -1.0e6), ControlEvent::Continue);
        assert_eq!(c.update(&p, -1e-4, -2.0e6), ControlEvent::Finished);
        assert_eq!(c.peak(), (2e6, 1e-3));
        assert_eq!(c.velocity(&p, 0.0, 0.0), 0.0);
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
        let (mut c, p) = (Controller::new(&s, 1.0), LoadingPath::of(&s));
        c.velocity(&p, 0.0, 0.0);
        c.update(&p, 1e-3, 3e6);
        c.velocity(&p, 1e-3, 3e6);
        assert_eq!(c.update(&p, 0.0, -1e6), ControlEvent::SegmentDone(1));
        c.velocity(&p, 0.0, -1e6);
        // Starts below 15 % of the peak: not done.
        assert_eq!(c.update(&p, 1e-4, 0.0), ControlEvent::Continue);
        assert_eq!(c.update(&p, 1.1e-3, 2e6), ControlEvent::Continue);
        assert_eq!(c.update(&p, 2e-3, 0.4e6), ControlEvent::Finished);
    }

    #[test]
    fn ramp_is_smooth() {
        let mut s = spec(vec![SegmentSpec::Strain { target: 1.0 }]);
        s.ramp_steps = 4;
        let (mut c, p) = (Controller::new(&s, 1.0), LoadingPath::of(&s));
        let v0 = c.velocity(&p, 0.0, 0.0);
        assert!(v0 > 0.0 && v0 < 1.0);
        for _ in 0..4 {
            c.update(&p, 0.0, 0.0);
        }
        assert_eq!(c.velocity(&p, 0.0, 0.0), 1.0);
    }
}
