//! The loading path: which way the top platen moves, and when a segment ends.
//!
//! Each segment drives the top platen at the nominal speed (`strain_rate x
//! height`), towards its target, with a smoothstep ramp of the speed after
//! every segment start (a reversal is a velocity jump; the ramp keeps the
//! stress waves it sends small). Targets are checked on the measured gauge
//! strain and net-section stress (MODEL.md section 5).

use crate::config::{LoadingSpec, SegmentSpec};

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

/// Follows a [`LoadingSpec`] path.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Controller {
    // The path comes from the case, not from a checkpoint (and its tagged
    // segments are not self-describing in the checkpoint's compact format).
    #[serde(skip)]
    path: Vec<SegmentSpec>,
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
            path: spec.path.clone(),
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

    /// Takes over where `saved` stood (a controller restored from a
    /// checkpoint, whose path is not saved), keeping this one's path.
    pub fn resume_from(&mut self, saved: Controller) {
        let path = std::mem::take(&mut self.path);
        *self = Controller { path, ..saved };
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
    pub fn finished(&self) -> bool {
        self.index >= self.path.len()
    }

    /// y-velocity of the top platen for the next step (m/s), given the
    /// current measurements; starts a segment if needed.
    pub fn velocity(&mut self, strain: f64, stress: f64) -> f64 {
        if self.finished() {
            return 0.0;
        }
        if !self.segment_started {
            self.start_segment(strain, stress);
        }
        let ramp = if self.ramp_steps == 0 {
            1.0
        } else {
            let s = ((self.steps_in_segment + 1) as f64 / self.ramp_steps as f64).min(1.0);
            s * s * (3.0 - 2.0 * s)
        };
        self.direction * self.speed * ramp
    }

    fn start_segment(&mut self, strain: f64, stress: f64) {
        self.segment_started = true;
        self.steps_in_segment = 0;
        self.segment_max_stress = stress;
        self.direction = match self.path[self.index] {
            SegmentSpec::Strain { target } => sign(target - strain),
            SegmentSpec::Stress { target } => sign(target - stress),
            SegmentSpec::StressOverPeak { target } => sign(target * self.peak_stress - stress),
            SegmentSpec::Softening { .. } => 1.0,
        };
    }

    /// Records the measurements after a step and checks the target.
    pub fn update(&mut self, strain: f64, stress: f64) -> ControlEvent {
        if stress > self.peak_stress {
            self.peak_stress = stress;
            self.strain_at_peak = strain;
        }
        if self.finished() {
            return ControlEvent::Finished;
        }
        if !self.segment_started {
            self.start_segment(strain, stress);
        }
        self.steps_in_segment += 1;
        self.segment_max_stress = self.segment_max_stress.max(stress);
        let d = self.direction;
        let reached = match self.path[self.index] {
            SegmentSpec::Strain { target } => d == 0.0 || (strain - target) * d >= 0.0,
            SegmentSpec::Stress { target } => d == 0.0 || (stress - target) * d >= 0.0,
            SegmentSpec::StressOverPeak { target } => {
                let t = target * self.peak_stress;
                d == 0.0 || (stress - t) * d >= 0.0
            }
            SegmentSpec::Softening { peak_fraction } => {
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
        if self.finished() {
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
        let mut c = Controller::new(
            &spec(vec![
                SegmentSpec::Strain { target: 1e-3 },
                SegmentSpec::StressOverPeak { target: -1.0 },
            ]),
            2.0,
        );
        assert_eq!(c.velocity(0.0, 0.0), 2.0);
        assert_eq!(c.update(5e-4, 1e6), ControlEvent::Continue);
        assert_eq!(c.update(1e-3, 2e6), ControlEvent::SegmentDone(0));
        assert_eq!(c.velocity(1e-3, 2e6), -2.0);
        assert_eq!(c.update(0.0, -1.0e6), ControlEvent::Continue);
        assert_eq!(c.update(-1e-4, -2.0e6), ControlEvent::Finished);
        assert_eq!(c.peak(), (2e6, 1e-3));
        assert_eq!(c.velocity(0.0, 0.0), 0.0);
    }

    #[test]
    fn softening_needs_a_climb_first() {
        let mut c = Controller::new(
            &spec(vec![
                SegmentSpec::Strain { target: 1e-3 },
                SegmentSpec::Stress { target: -1e6 },
                SegmentSpec::Softening {
                    peak_fraction: 0.15,
                },
            ]),
            1.0,
        );
        c.velocity(0.0, 0.0);
        c.update(1e-3, 3e6);
        c.velocity(1e-3, 3e6);
        assert_eq!(c.update(0.0, -1e6), ControlEvent::SegmentDone(1));
        c.velocity(0.0, -1e6);
        // Starts below 15 % of the peak: not done.
        assert_eq!(c.update(1e-4, 0.0), ControlEvent::Continue);
        assert_eq!(c.update(1.1e-3, 2e6), ControlEvent::Continue);
        assert_eq!(c.update(2e-3, 0.4e6), ControlEvent::Finished);
    }

    #[test]
    fn ramp_is_smooth() {
        let mut s = spec(vec![SegmentSpec::Strain { target: 1.0 }]);
        s.ramp_steps = 4;
        let mut c = Controller::new(&s, 1.0);
        let v0 = c.velocity(0.0, 0.0);
        assert!(v0 > 0.0 && v0 < 1.0);
        for _ in 0..4 {
            c.update(0.0, 0.0);
        }
        assert_eq!(c.velocity(0.0, 0.0), 1.0);
    }
}
