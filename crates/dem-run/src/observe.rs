//! What a run does between steps ([`RunObserver`], the solver's
//! `Observer`): a row of `series.csv` per sample, VTK frames, progress on
//! stderr, checkpoints, and the stop flag polled every step.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use dem_geometry::Specimen;
use dem_solver::{Observer, Sample, Simulation};

use crate::checkpoint::{Checkpoint, Every};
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
    pub(crate) checkpoint: Option<CheckpointPlan>,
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
