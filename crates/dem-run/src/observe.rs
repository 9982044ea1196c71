//! What a run does between steps ([`RunObserver`], the solver's
//! `Observer`): a row of `series.csv` per sample, VTK frames, progress on
//! stderr, the caller's hook with the share of the path done
//! ([`PathShare`]), checkpoints, and the stop flag polled every step.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use dem_geometry::Specimen;
use dem_solver::config::SegmentSpec;
use dem_solver::{Observer, Sample, Simulation};

use crate::checkpoint::{Checkpoint, Every};
use crate::job::RunHook;
use crate::output::SeriesWriter;
use crate::vtk::VtkSeries;

/// What the checkpoints of a run need besides the simulation.
pub(crate) struct CheckpointPlan {
    pub(crate) every: Every,
    pub(crate) path: PathBuf,
    pub(crate) case_json: String,
    pub(crate) specimen: Vec<u8>,
    pub(crate) equilibration_steps: u64,
    pub(crate) specimen_s: f64,
    /// Step-loop seconds before this process took over (resumed runs).
    pub(crate) loop_before: f64,
    pub(crate) loop_start: Instant,
    pub(crate) last_step: u64,
    pub(crate) last_time: Instant,
}

pub(crate) struct RunObserver<'a> {
    /// The specimen of the run (the VTK crack surfaces read its facets).
    pub(crate) specimen: &'a Specimen,
    pub(crate) series: SeriesWriter,
    pub(crate) samples: Vec<Sample>,
    pub(crate) vtk: Option<(VtkSeries, u64)>,
    pub(crate) stop: Arc<AtomicBool>,
    pub(crate) progress: Progress,
    /// The caller's hook, told each row with the share of the path done.
    pub(crate) share: Option<PathShare>,
    pub(crate) checkpoint: Option<CheckpointPlan>,
}

/// What a segment's end is known by: the quantity it ends on and its
/// target, when the case gives one.
#[derive(Clone, Copy, Debug, PartialEq)]
enum SegmentEnd {
    /// The gauge strain reaches a target.
    Strain(f64),
    /// The net-section stress reaches a target (Pa).
    Stress(f64),
    /// The stress reaches this multiple of the running tensile peak.
    StressOverPeak(f64),
    /// A sensor (index) reaches a value (`until.above` or `below`).
    Sensor(usize, f64),
    /// Known only when reached (softening).
    Unknown,
}

impl SegmentEnd {
    fn of(segment: &SegmentSpec, sensors: &[String]) -> Self {
        match segment {
            SegmentSpec::Strain { target } => SegmentEnd::Strain(*target),
            SegmentSpec::Stress { target } => SegmentEnd::Stress(*target),
            SegmentSpec::StressOverPeak { target } => SegmentEnd::StressOverPeak(*target),
            SegmentSpec::Softening { .. } => SegmentEnd::Unknown,
            SegmentSpec::Drive { until, .. } => {
                let k = sensors.iter().position(|n| *n == until.sensor);
                match (k, until.above.or(until.below)) {
                    (Some(k), Some(v)) => SegmentEnd::Sensor(k, v),
                    _ => SegmentEnd::Unknown,
                }
            }
        }
    }

    /// The quantity the segment ends on, at a reading.
    fn value(&self, r: &Reading) -> Option<f64> {
        match *self {
            SegmentEnd::Strain(_) => Some(r.strain),
            SegmentEnd::Stress(_) | SegmentEnd::StressOverPeak(_) => Some(r.stress),
            SegmentEnd::Sensor(k, _) => r.sensors.get(k).copied(),
            SegmentEnd::Unknown => None,
        }
    }

    /// Its target, given the running tensile peak (Pa).
    fn target(&self, peak: f64) -> Option<f64> {
        match *self {
            SegmentEnd::Strain(t) | SegmentEnd::Stress(t) | SegmentEnd::Sensor(_, t) => Some(t),
            SegmentEnd::StressOverPeak(m) => Some(m * peak),
            SegmentEnd::Unknown => None,
        }
    }
}

/// What a row measured that a segment may end on.
#[derive(Clone, Debug, Default)]
struct Reading {
    strain: f64,
    stress: f64,
    sensors: Vec<f64>,
}

/// The share of the loading path done at each row, for the caller's hook
/// ([`RunHook::row`]): `(segment + within) / segments`, where `within` is
/// how far the segment's quantity has moved from its value at the segment's
/// start (the row before its first) towards its target, in [0, 1] (0 where
/// the end is not known); never below the share told before. A resumed run
/// starts from the rows it writes itself.
pub(crate) struct PathShare {
    hook: Arc<dyn RunHook>,
    ends: Vec<SegmentEnd>,
    /// The segment of the last row and its quantity at its start.
    start: Option<(usize, Option<f64>)>,
    previous: Option<Reading>,
    told: f64,
}

impl PathShare {
    pub(crate) fn new(hook: Arc<dyn RunHook>, path: &[SegmentSpec], sensors: &[String]) -> Self {
        PathShare {
            hook,
            ends: path.iter().map(|s| SegmentEnd::of(s, sensors)).collect(),
            start: None,
            previous: None,
            told: 0.0,
        }
    }

    /// The share at a row of segment `segment` (the path's length once it
    /// is done), measured `now`, with the running tensile peak `peak`.
    fn at(&mut self, segment: usize, now: Reading, peak: f64) -> f64 {
        let end = self
            .ends
            .get(segment)
            .copied()
            .unwrap_or(SegmentEnd::Unknown);
        if self.start.is_none_or(|(k, _)| k != segment) {
            let from = self.previous.as_ref().unwrap_or(&now);
            self.start = Some((segment, end.value(from)));
        }
        let start = self.start.and_then(|(_, v)| v);
        let within = match (start, end.value(&now), end.target(peak)) {
            (Some(a), Some(x), Some(t)) if t != a => (x - a) / (t - a),
            _ => 0.0,
        };
        let within = if within.is_finite() {
            within.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let n = self.ends.len();
        let share = if n == 0 {
            1.0
        } else {
            ((segment.min(n) as f64 + within) / n as f64).clamp(0.0, 1.0)
        };
        self.previous = Some(now);
        self.told = self.told.max(share);
        self.told
    }

    fn row(&mut self, sim: &Simulation, s: &Sample) {
        let now = Reading {
            strain: s.strain,
            stress: s.stress_pa,
            sensors: sim.sensor_values().to_vec(),
        };
        let share = self.at(s.segment, now, sim.peak().0);
        self.hook.row(share, sim, s);
    }
}

pub(crate) enum Progress {
    Quiet,
    Bar(indicatif::ProgressBar),
    Lines { last: Instant, every: Duration },
}

impl Progress {
    pub(crate) fn new(quiet: bool, segments: usize) -> Self {
        if quiet {
            Progress::Quiet
        } else if std::io::stderr().is_terminal() {
            let bar = indicatif::ProgressBar::new(segments as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:30}] segment {pos}/{len} ETA {eta} {msg}",
                )
                .expect("valid template")
                .progress_chars("=> "),
            );
            Progress::Bar(bar)
        } else {
            Progress::Lines {
                last: Instant::now(),
                every: Duration::from_secs(10),
            }
        }
    }

    fn update(&mut self, sim: &Simulation, s: &Sample) {
        let msg = format!(
            "step {} strain {:.4e} stress {:.3} MPa damage {:.4}",
            s.step,
            s.strain,
            s.stress_pa * 1e-6,
            s.damage_mean
        );
        match self {
            Progress::Quiet => {}
            Progress::Bar(b) => {
                b.set_position(sim.segment() as u64);
                b.set_message(msg);
            }
            Progress::Lines { last, every } => {
                if last.elapsed() >= *every {
                    *last = Instant::now();
                    eprintln!("segment {}: {msg}", sim.segment());
                }
            }
        }
    }

    pub(crate) fn finish(&self) {
        if let Progress::Bar(b) = self {
            b.finish_and_clear();
        }
    }
}

impl Observer for RunObserver<'_> {
    fn sample(&mut self, sim: &Simulation, s: &Sample) -> Result<(), String> {
        self.series
            .write(s, sim.sensor_values())
            .map_err(|e| format!("series.csv: {e}"))?;
        self.samples.push(*s);
        if let Some((vtk, every)) = &mut self.vtk
            && (self.series.rows - 1).is_multiple_of(*every)
        {
            (vtk.frame(sim, self.specimen, s.time_s)).map_err(|e| format!("vtk: {e}"))?;
        }
        self.progress.update(sim, s);
        if let Some(share) = &mut self.share {
            share.row(sim, s);
        }
        Ok(())
    }

    fn keep_going(&mut self, _sim: &Simulation) -> bool {
        !self.stop.load(Ordering::Relaxed)
    }

    fn step_done(&mut self, sim: &Simulation) -> Result<(), String> {
        let Some(plan) = &mut self.checkpoint else {
            return Ok(());
        };
        let due = match plan.every {
            Every::Steps(n) => sim.steps() >= plan.last_step + n,
            Every::Seconds(t) => plan.last_time.elapsed().as_secs_f64() >= t,
        };
        if !due {
            return Ok(());
        }
        Checkpoint {
            dem_run_version: env!("CARGO_PKG_VERSION").into(),
            case_json: plan.case_json.clone(),
            specimen: plan.specimen.clone(),
            state: sim.state(),
            series_bytes: self.series.bytes,
            series_rows: self.series.rows,
            vtk_frames: self
                .vtk
                .as_ref()
                .map_or_else(Vec::new, |(v, _)| v.frames().to_vec()),
            equilibration_steps: plan.equilibration_steps,
            specimen_s: plan.specimen_s,
            step_loop_s: plan.loop_before + plan.loop_start.elapsed().as_secs_f64(),
        }
        .write(&plan.path)?;
        plan.last_step = sim.steps();
        plan.last_time = Instant::now();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug)]
    struct Silent;

    impl RunHook for Silent {
        fn row(&self, _: f64, _: &Simulation, _: &Sample) {}
    }

    fn reading(strain: f64, stress: f64) -> Reading {
        Reading {
            strain,
            stress,
            sensors: Vec::new(),
        }
    }

    /// A strain segment, then a softening one (end unknown), then a stress
    /// segment back down: refined inside the known ends, monotone, 1 at
    /// the closing row.
    #[test]
    fn the_share_of_the_path_is_refined_by_known_ends_and_never_falls() {
        let path = [
            SegmentSpec::Strain { target: 1e-4 },
            SegmentSpec::Softening { peak_fraction: 0.5 },
            SegmentSpec::Stress { target: -2e6 },
        ];
        let mut p = PathShare::new(Arc::new(Silent), &path, &[]);
        let rows = [
            (0, reading(0.0, 0.0), 0.0),
            (0, reading(5e-5, 1e6), 0.5 / 3.0),
            (0, reading(1e-4, 2e6), 1.0 / 3.0),
            (1, reading(1.2e-4, 1e6), 1.0 / 3.0),
            (1, reading(1.3e-4, 0.0), 1.0 / 3.0),
            // The stress segment starts from the softening's last row (0 Pa).
            (2, reading(1.3e-4, 0.0), 2.0 / 3.0),
            (2, reading(1.1e-4, -1e6), 2.5 / 3.0),
            // A rebound does not take the share back.
            (2, reading(1.15e-4, -0.5e6), 2.5 / 3.0),
            (3, reading(1.0e-4, -2e6), 1.0),
        ];
        for (k, (segment, r, want)) in rows.into_iter().enumerate() {
            let got = p.at(segment, r, 2e6);
            assert!((got - want).abs() < 1e-12, "row {k}: {got} != {want}");
        }
    }
}
