//! The commands of `dem-run`: `run`, `check`, `prepare`, `schema`.
//!
//! Exit codes: 0 done; 1 failure while running (I/O), or a CPU without the
//! instruction sets of the build ([`crate::cpu`]); 2 invalid case or
//! output directory (nothing written); 3 unstable run (diagnostic written);
//! 4 step limit reached; 130 interrupted (Ctrl-C). Outputs written before a
//! failure are kept.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use dem_geometry::{InputError, Specimen};
use dem_solver::{Observer, Outcome, Sample, SampleEvery, Simulation};

use crate::case::{Case, CaseError};
use crate::checkpoint::{CHECKPOINT_FILE, Checkpoint, Every};
use crate::output::{SeriesWriter, Summary, write_atomic};
use crate::plot;
use crate::vtk::VtkSeries;

/// Exit code of an invalid input.
pub const EXIT_INVALID: u8 = 2;

/// Prints input errors, one per line, to stderr.
fn report_errors(case: &Path, errors: &[InputError]) {
    eprintln!(
        "error: {} is invalid ({} problem(s)):",
        case.display(),
        errors.len()
    );
    for e in errors {
        eprintln!("  {e}");
    }
}

fn case_errors(case: &Path, e: CaseError) -> u8 {
    match e {
        CaseError::Io(..) => eprintln!("error: {e}"),
        CaseError::Parse(p) => report_errors(case, &[p]),
        CaseError::Invalid(v) => report_errors(case, &v),
    }
    EXIT_INVALID
}

/// `dem-run check`: parse and validate, run nothing. An existing
/// `specimen_file` is read and compared with `specimen` too (cheap); what
/// needs the specimen prepared (per-bond laws, empty element sets) is only
/// seen by `run`.
pub fn check(case_path: &Path) -> u8 {
    let case = match Case::load(case_path) {
        Ok(c) => c,
        Err(e) => return case_errors(case_path, e),
    };
    if let Err(e) = saved_specimen(&case, case_path) {
        report_errors(case_path, &[e]);
        return EXIT_INVALID;
    }
    println!("{}: ok", case_path.display());
    0
}

/// `dem-run schema`: the JSON Schema of the case format.
pub fn schema() -> u8 {
    println!(
        "{}",
        serde_json::to_string_pretty(&Case::schema()).expect("schema serialises")
    );
    0
}

/// Checks that `out` can be created and written, without writing anything.
fn check_output_dir(out: &Path) -> Result<(), InputError> {
    let bad = |reason: String| InputError {
        path: "--out".into(),
        reason,
    };
    let mut probe = out.to_path_buf();
    while !probe.exists() {
        match probe.parent() {
            Some(p) if !p.as_os_str().is_empty() => probe = p.to_path_buf(),
            _ => {
                probe = PathBuf::from(".");
                break;
            }
        }
    }
    if !probe.is_dir() {
        return Err(bad(format!("{} is not a directory", probe.display())));
    }
    // A temporary file (removed at once) is the only portable writability test.
    tempfile::NamedTempFile::new_in(&probe)
        .map(drop)
        .map_err(|e| bad(format!("{} is not writable: {e}", probe.display())))
}

/// The case's `specimen_file` resolved against the case's directory.
fn specimen_path(case: &Case, case_path: &Path) -> Option<PathBuf> {
    let base = case_path.parent().unwrap_or(Path::new("."));
    case.specimen_file.as_ref().map(|f| base.join(f))
}

/// The saved specimen of the case, if its `specimen_file` exists; refused
/// when unreadable or prepared from another `specimen` description.
fn saved_specimen(case: &Case, case_path: &Path) -> Result<Option<Specimen>, InputError> {
    let Some(file) = specimen_path(case, case_path).filter(|f| f.exists()) else {
        return Ok(None);
    };
    // The geometry error names the file already.
    let s = Specimen::load(&file).map_err(|e| InputError {
        path: "specimen_file".into(),
        reason: e.to_string(),
    })?;
    if s.spec != case.specimen {
        return Err(InputError {
            path: "specimen_file".into(),
            reason: format!(
                "{} was prepared from another `specimen` description; delete it to prepare again",
                file.display()
            ),
        });
    }
    Ok(Some(s))
}

/// Prepares the case's specimen, or loads it from `specimen_file`.
fn specimen_for(case: &Case, case_path: &Path) -> Result<Specimen, Vec<InputError>> {
    if let Some(s) = saved_specimen(case, case_path).map_err(|e| vec![e])? {
        return Ok(s);
    }
    let s = dem_geometry::prepare(&case.specimen).map_err(|e| match e {
        // Problems with their own paths (e.g. an edit the specimen cannot take).
        dem_geometry::GeometryError::Invalid(v) => v,
        e => vec![InputError {
            path: "specimen".into(),
            reason: e.to_string(),
        }],
    })?;
    if let Some(file) = specimen_path(case, case_path)
        && let Err(e) = s.save(&file)
    {
        eprintln!(
            "warning: cannot save the specimen to {}: {e}",
            file.display()
        );
    }
    Ok(s)
}

/// `dem-run prepare`: the specimen files only.
pub fn prepare(case_path: &Path, out: &Path) -> u8 {
    let case = match Case::load(case_path) {
        Ok(c) => c,
        Err(e) => return case_errors(case_path, e),
    };
    if let Err(e) = check_output_dir(out) {
        report_errors(case_path, &[e]);
        return EXIT_INVALID;
    }
    let t = Instant::now();
    let specimen = match specimen_for(&case, case_path) {
        Ok(s) => s,
        Err(e) => {
            report_errors(case_path, &e);
            return EXIT_INVALID;
        }
    };
    let prep = t.elapsed().as_secs_f64();
    if let Err(e) = std::fs::create_dir_all(out)
        .map_err(|e| e.to_string())
        .and_then(|_| {
            specimen
                .write_files(out, case.material.density, case.material.r_mu)
                .map_err(|e| e.to_string())
        })
    {
        eprintln!("error: writing the specimen to {}: {e}", out.display());
        return 1;
    }
    let p = &specimen.packing;
    println!(
        "prepared {} elements, {} bonds in {prep:.2} s: coordination {:.3}, interpenetration {:.3e}, porosity {:.4} -> {}",
        p.elements,
        p.bonds,
        p.coordination,
        p.interpenetration_mean,
        p.porosity,
        out.display()
    );
    0
}

/// Options of `dem-run run`.
pub struct RunOptions {
    /// The case file.
    pub case: PathBuf,
    /// Output directory.
    pub out: PathBuf,
    /// No progress output.
    pub quiet: bool,
    /// Write `checkpoint.bin` this often.
    pub checkpoint_every: Option<Every>,
}

/// Options of `dem-run resume`.
pub struct ResumeOptions {
    /// Output directory of the run to continue (holds `checkpoint.bin`).
    pub dir: PathBuf,
    /// No progress output.
    pub quiet: bool,
    /// Keep writing checkpoints this often.
    pub checkpoint_every: Option<Every>,
}

/// What the checkpoints of a run need besides the simulation.
struct CheckpointPlan {
    every: Every,
    path: PathBuf,
    case_json: String,
    specimen: Vec<u8>,
    equilibration_steps: u64,
    specimen_s: f64,
    /// Step-loop seconds before this process took over (resumed runs).
    loop_before: f64,
    loop_start: Instant,
    last_step: u64,
    last_time: Instant,
}

struct RunObserver {
    series: SeriesWriter,
    samples: Vec<Sample>,
    vtk: Option<(VtkSeries, u64)>,
    stop: Arc<AtomicBool>,
    progress: Progress,
    checkpoint: Option<CheckpointPlan>,
}

enum Progress {
    Quiet,
    Bar(indicatif::ProgressBar),
    Lines { last: Instant, every: Duration },
}

impl Progress {
    fn new(quiet: bool, segments: usize) -> Self {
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

    fn finish(&self) {
        if let Progress::Bar(b) = self {
            b.finish_and_clear();
        }
    }
}

impl Observer for RunObserver {
    fn sample(&mut self, sim: &Simulation, s: &Sample) -> Result<(), String> {
        self.series
            .write(s)
            .map_err(|e| format!("series.csv: {e}"))?;
        self.samples.push(*s);
        if let Some((vtk, every)) = &mut self.vtk
            && (self.series.rows - 1).is_multiple_of(*every)
        {
            vtk.frame(sim, s.time_s).map_err(|e| format!("vtk: {e}"))?;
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

/// A simulation ready to follow its path, with its outputs open.
struct Ready {
    case: Case,
    specimen: Specimen,
    sim: Simulation,
    out: PathBuf,
    label: String,
    equilibration_steps: u64,
    specimen_s: f64,
    loop_before: f64,
    /// Wall seconds of the run before this process (resumed runs).
    runtime_before: f64,
    series: SeriesWriter,
    samples: Vec<Sample>,
    vtk: Option<VtkSeries>,
}

fn install_interrupt() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    // Only one handler per process; a second run in-process keeps the first.
    let _ = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed));
    stop
}

/// `dem-run run`.
pub fn run(opts: &RunOptions) -> u8 {
    let t0 = Instant::now();
    let case = match Case::load(&opts.case) {
        Ok(c) => c,
        Err(e) => return case_errors(&opts.case, e),
    };
    if let Err(e) = check_output_dir(&opts.out) {
        report_errors(&opts.case, &[e]);
        return EXIT_INVALID;
    }
    let specimen = match specimen_for(&case, &opts.case) {
        Ok(s) => s,
        Err(e) => {
            report_errors(&opts.case, &e);
            return EXIT_INVALID;
        }
    };
    let specimen_s = t0.elapsed().as_secs_f64();
    let mut sim = match Simulation::new(
        &specimen,
        &case.material,
        &case.model,
        &case.solver,
        &case.loading,
    ) {
        Ok(s) => s,
        Err(e) => {
            report_errors(&opts.case, &e);
            return EXIT_INVALID;
        }
    };
    // The case is valid: from here on, outputs are written.
    if let Err(e) = std::fs::create_dir_all(&opts.out) {
        eprintln!("error: cannot create {}: {e}", opts.out.display());
        return 1;
    }
    let label = if case.title.is_empty() {
        opts.case.display().to_string()
    } else {
        case.title.clone()
    };
    if !opts.quiet {
        eprintln!(
            "{label}: {} elements, {} bonds, dt {:.3e} s, specimen in {specimen_s:.2} s",
            specimen.packing.elements,
            specimen.packing.bonds,
            sim.dt()
        );
    }
    let loop_start = Instant::now();
    let equilibrium = sim.equilibrate();
    if let (Some(eq), false) = (&equilibrium, opts.quiet) {
        eprintln!(
            "prestress: equilibrated in {} steps (kinetic/elastic {:.2e}{}), mean internal stress {:.1} kPa",
            eq.steps,
            eq.kinetic_ratio,
            if eq.converged { "" } else { ", NOT converged" },
            sim.mean_prestress() * 1e-3
        );
    }
    let series = match SeriesWriter::create(&opts.out.join("series.csv")) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: series.csv: {e}");
            return 1;
        }
    };
    let vtk = case.output.vtk.as_ref().map(|_| VtkSeries::new(&opts.out));
    let ready = Ready {
        label,
        equilibration_steps: equilibrium.map_or(0, |e| e.steps),
        specimen_s,
        loop_before: loop_start.elapsed().as_secs_f64(),
        runtime_before: 0.0,
        out: opts.out.clone(),
        case,
        specimen,
        sim,
        series,
        samples: Vec::new(),
        vtk,
    };
    follow(ready, t0, opts.quiet, opts.checkpoint_every)
}

/// `dem-run resume`: continues the run of `dir` from its checkpoint.
pub fn resume(opts: &ResumeOptions) -> u8 {
    let t0 = Instant::now();
    let path = opts.dir.join(CHECKPOINT_FILE);
    let refuse = |reason: String| {
        eprintln!("error: cannot resume {}: {reason}", opts.dir.display());
        EXIT_INVALID
    };
    let ck = match Checkpoint::read(&path) {
        Ok(c) => c,
        Err(e) => return refuse(e),
    };
    let case = match Case::parse(&ck.case_json) {
        Ok(c) => c,
        Err(e) => return refuse(format!("the checkpoint's case does not parse: {e}")),
    };
    let errors = case.validate();
    if !errors.is_empty() {
        return refuse(format!("the checkpoint's case is invalid: {}", errors[0]));
    }
    let specimen = match Specimen::from_bytes(&ck.specimen) {
        Ok(s) if s.spec == case.specimen => s,
        Ok(_) => return refuse("the checkpoint's specimen does not match its case".into()),
        Err(e) => return refuse(format!("the checkpoint's specimen: {e}")),
    };
    let mut sim = match Simulation::new(
        &specimen,
        &case.material,
        &case.model,
        &case.solver,
        &case.loading,
    ) {
        Ok(s) => s,
        Err(e) => return refuse(format!("the checkpoint's case: {}", e[0])),
    };
    if let Err(e) = sim.restore(ck.state) {
        return refuse(format!("the checkpoint does not match its specimen: {e}"));
    }
    let series_path = opts.dir.join("series.csv");
    let series = match SeriesWriter::resume(&series_path, ck.series_rows, ck.series_bytes) {
        Ok(s) => s,
        Err(e) => return refuse(e.to_string()),
    };
    let samples = match crate::output::read_series(&series_path) {
        Ok(rows) if rows.len() as u64 == ck.series_rows => rows,
        Ok(rows) => {
            return refuse(format!(
                "series.csv has {} rows at the checkpoint's length, the checkpoint says {}",
                rows.len(),
                ck.series_rows
            ));
        }
        Err(e) => return refuse(e.to_string()),
    };
    let vtk = case
        .output
        .vtk
        .as_ref()
        .map(|_| VtkSeries::resume(&opts.dir, ck.vtk_frames.clone()));
    if !opts.quiet {
        eprintln!(
            "resuming {} at step {} ({} rows)",
            opts.dir.display(),
            sim.steps(),
            ck.series_rows
        );
    }
    let label = if case.title.is_empty() {
        opts.dir.display().to_string()
    } else {
        case.title.clone()
    };
    let ready = Ready {
        label,
        equilibration_steps: ck.equilibration_steps,
        specimen_s: ck.specimen_s,
        loop_before: ck.step_loop_s,
        runtime_before: ck.specimen_s + ck.step_loop_s,
        out: opts.dir.clone(),
        case,
        specimen,
        sim,
        series,
        samples,
        vtk,
    };
    follow(ready, t0, opts.quiet, opts.checkpoint_every)
}

/// Follows the loading path of a ready simulation and writes the results.
fn follow(ready: Ready, t0: Instant, quiet: bool, checkpoint_every: Option<Every>) -> u8 {
    let Ready {
        case,
        specimen,
        mut sim,
        out,
        label,
        equilibration_steps,
        specimen_s,
        loop_before,
        runtime_before,
        series,
        samples,
        vtk,
    } = ready;
    let loop_start = Instant::now();
    let checkpoint = checkpoint_every.map(|every| CheckpointPlan {
        every,
        path: out.join(CHECKPOINT_FILE),
        case_json: serde_json::to_string(&case).expect("a case serialises"),
        specimen: specimen.to_bytes(),
        equilibration_steps,
        specimen_s,
        loop_before,
        loop_start,
        last_step: sim.steps(),
        last_time: Instant::now(),
    });
    let mut obs = RunObserver {
        series,
        samples,
        vtk: vtk.zip(case.output.vtk.as_ref().map(|v| v.every_rows)),
        stop: install_interrupt(),
        progress: Progress::new(quiet, case.loading.path.len()),
        checkpoint,
    };
    let every = SampleEvery {
        strain_increment: case.output.strain_increment,
        max_steps: case.output.max_steps_between_rows,
    };
    let outcome = sim.run(every, &mut obs);
    let step_loop_s = loop_before + loop_start.elapsed().as_secs_f64();
    obs.progress.finish();
    // The last state as a VTK frame too.
    if let Some((vtk, _)) = &mut obs.vtk
        && let Err(e) = vtk.frame(&sim, obs.samples.last().map_or(0.0, |s| s.time_s))
    {
        eprintln!("warning: vtk: {e}");
    }
    let (code, outcome_name) = match &outcome {
        Outcome::Completed => (0, "completed"),
        Outcome::Interrupted => (130, "interrupted"),
        Outcome::StepLimit => (4, "step_limit"),
        Outcome::Unstable(_) => (3, "unstable"),
        Outcome::ObserverFailed(_) => (1, "observer_failed"),
    };
    match &outcome {
        Outcome::Unstable(d) => {
            let mut text = format!(
                "unstable at step {} (t = {:.6e} s): {}\n",
                d.step, d.time_s, d.summary
            );
            for l in &d.details {
                text.push_str(&format!("  {l}\n"));
            }
            eprint!("error: {text}");
            if let Err(e) = write_atomic(&out.join("diagnostic.txt"), text.as_bytes()) {
                eprintln!("error: diagnostic.txt: {e}");
            }
        }
        Outcome::ObserverFailed(e) => eprintln!("error: {e}"),
        Outcome::Interrupted => eprintln!("interrupted: the outputs so far are kept"),
        Outcome::StepLimit => eprintln!(
            "error: solver.max_steps ({}) reached before the end of the loading path",
            case.solver.max_steps
        ),
        Outcome::Completed => {}
    }
    let samples = &obs.samples;
    let (peak, strain_at_peak) = sim.peak();
    let c = sim.scene.params.components;
    let mut components = vec!["elastic".to_string()];
    for (on, name) in [
        (c.damage, "damage"),
        (c.closure, "closure"),
        (c.prestress, "prestress"),
        (c.contact, "contact"),
    ] {
        if on {
            components.push(name.into());
        }
    }
    let eps_ei = case.model.damage.as_ref().map_or(1e-4, |d| d.eps_ei);
    let summary = Summary {
        version: env!("CARGO_PKG_VERSION").into(),
        title: case.title.clone(),
        outcome: outcome_name.into(),
        n_elements: specimen.packing.elements,
        n_bonds: specimen.packing.bonds,
        components,
        solver_mode: match case.solver.mode {
            dem_solver::config::SolverModeSpec::Explicit => "explicit".into(),
            dem_solver::config::SolverModeSpec::QuasiStatic => "quasi_static".into(),
        },
        mass_scaling: sim.scene.params.mass_scaling,
        max_mass_factor: sim.scene.params.max_mass_factor,
        mass_capped_elements: sim.scene.params.mass_capped_elements,
        dt_s: sim.dt(),
        steps: sim.steps(),
        equilibration_steps,
        runtime_s: runtime_before + t0.elapsed().as_secs_f64(),
        specimen_s,
        step_loop_s,
        threads: rayon::current_num_threads(),
        peak_stress_pa: peak,
        strain_at_peak,
        min_stress_pa: samples.iter().map(|s| s.stress_pa).fold(0.0, f64::min),
        e_initial_pa: dem_solver::initial_slope(samples, 0.5 * eps_ei),
        mean_prestress_pa: sim.mean_prestress(),
        max_balance_error: samples.iter().map(|s| s.balance_error).fold(0.0, f64::max),
        w_damage_j: samples.last().map_or(0.0, |s| s.w_damage_j),
        net_section_area_m2: sim.scene.params.net_section_area,
        law_evaluations: sim.law_evaluations(),
        past_onset_bond_steps: sim.past_onset_bond_steps(),
        max_past_onset_bonds: sim.max_past_onset_bonds(),
        contact_evaluations: sim.contact_evaluations(),
        contacts_at_end: sim.active_contacts(),
        capped_bonds: sim.scene.params.capped_bonds,
        rows: obs.series.rows,
    };
    if case.output.plot && !samples.is_empty() {
        let pts: Vec<(f64, f64)> = samples.iter().map(|s| (s.strain, s.stress_pa)).collect();
        let title = if case.title.is_empty() {
            "stress-strain".to_string()
        } else {
            case.title.clone()
        };
        if let Err(e) = plot::stress_strain(
            &out.join("stress_strain"),
            &title,
            &[plot::Curve {
                label: "DBM",
                points: &pts,
            }],
        ) {
            eprintln!("warning: plot: {e}");
        }
    }
    if let Err(e) = summary.write(&out.join("summary.json")) {
        eprintln!("error: summary.json: {e}");
        return 1;
    }
    if !quiet {
        eprintln!(
            "{label}: {outcome_name}: {} steps in {step_loop_s:.1} s, peak {:.3} MPa at strain {:.3e} -> {}",
            sim.steps(),
            peak * 1e-6,
            strain_at_peak,
            out.display()
        );
    }
    code
}
