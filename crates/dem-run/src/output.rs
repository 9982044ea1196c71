//! Output files of a run: `series.csv` (streamed, flushed row by row),
//! `summary.json`, `diagnostic.txt`, each other file written whole or not at
//! all ([`dem_io::write_atomic`]).

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

use dem_geometry::Specimen;
use dem_solver::config::SolverModeSpec;
use dem_solver::{Sample, Simulation};
use serde::{Deserialize, Serialize};

use crate::case::Case;

/// The built-in columns of `series.csv`, in order; the sensors'
/// (`output.sensors`) follow, by name.
pub const SERIES_COLUMNS: [&str; 19] = [
    "step",
    "time_s",
    "strain",
    "strain_x",
    "strain_z",
    "stress_pa",
    "damage_mean",
    "broken_bonds",
    "w_ext_j",
    "e_elastic_j",
    "e_kinetic_j",
    "w_damage_j",
    "w_closure_j",
    "w_friction_j",
    "w_damping_j",
    "balance_error",
    "segment",
    "criticality",
    "speed_factor",
];

/// `series.csv`, one row per sample. Each row is flushed as it is written,
/// so a killed run keeps every complete row.
pub struct SeriesWriter {
    out: BufWriter<File>,
    /// Where it is written.
    pub path: PathBuf,
    /// Rows written.
    pub rows: u64,
    /// Bytes written (header included).
    pub bytes: u64,
    /// Whether the scene has platens (else `stress_pa` is left empty).
    pub platens: bool,
}

/// The header line of a series with the sensors `sensors`.
pub fn series_header(sensors: &[String]) -> String {
    let mut h = SERIES_COLUMNS.join(",");
    for s in sensors {
        h.push(',');
        h.push_str(s);
    }
    h
}

impl SeriesWriter {
    /// Creates the file and writes the header (the built-in columns, then
    /// one per sensor).
    pub fn create(path: &Path, sensors: &[String], platens: bool) -> io::Result<Self> {
        let mut out = BufWriter::new(File::create(path)?);
        let header = format!("{}\n", series_header(sensors));
        out.write_all(header.as_bytes())?;
        out.flush()?;
        Ok(SeriesWriter {
            out,
            path: path.to_path_buf(),
            rows: 0,
            bytes: header.len() as u64,
            platens,
        })
    }

    /// Reopens a series at a checkpoint: cut to its first `bytes` (the rows
    /// written after the checkpoint are dropped, to be written again), then
    /// appended to.
    pub fn resume(path: &Path, rows: u64, bytes: u64, platens: bool) -> io::Result<Self> {
        let file = std::fs::OpenOptions::new().write(true).open(path)?;
        let len = file.metadata()?.len();
        if len < bytes {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                format!(
                    "{} has {len} bytes, fewer than the {bytes} of the checkpoint",
                    path.display()
                ),
            ));
        }
        file.set_len(bytes)?;
        drop(file);
        let file = std::fs::OpenOptions::new().append(true).open(path)?;
        Ok(SeriesWriter {
            out: BufWriter::new(file),
            path: path.to_path_buf(),
            rows,
            bytes,
            platens,
        })
    }

    /// Appends one row (full precision, shortest round-trip form), the
    /// sensors' values after the built-in columns, and flushes.
    pub fn write(&mut self, s: &Sample, sensors: &[f64]) -> io::Result<()> {
        let mut line = String::with_capacity(320 + 24 * sensors.len());
        use std::fmt::Write as _;
        let stress = if self.platens {
            format!("{:e}", s.stress_pa)
        } else {
            String::new()
        };
        write!(
            line,
            "{},{:e},{:e},{:e},{:e},{stress},{:e},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{},{:e},{:e}",
            s.step,
            s.time_s,
            s.strain,
            s.strain_x,
            s.strain_z,
            s.damage_mean,
            s.broken_bonds,
            s.w_ext_j,
            s.e_elastic_j,
            s.e_kinetic_j,
            s.w_damage_j,
            s.w_closure_j,
            s.w_friction_j,
            s.w_damping_j,
            s.balance_error,
            s.segment,
            s.criticality,
            s.speed_factor
        )
        .expect("formatting into a String");
        for v in sensors {
            write!(line, ",{v:e}").expect("formatting into a String");
        }
        line.push('\n');
        self.out.write_all(line.as_bytes())?;
        self.out.flush()?;
        self.rows += 1;
        self.bytes += line.len() as u64;
        Ok(())
    }
}

/// A `series.csv` read by its header: the column names and, per row, the
/// values (an empty field reads as NaN).
#[derive(Clone, Debug, PartialEq)]
pub struct SeriesTable {
    /// Column names, in order.
    pub columns: Vec<String>,
    /// Rows of values, one per column.
    pub rows: Vec<Vec<f64>>,
}

impl SeriesTable {
    /// Reads a `series.csv`.
    pub fn read(path: &Path) -> io::Result<Self> {
        let text = std::fs::read_to_string(path)?;
        let mut lines = text.lines();
        let columns: Vec<String> = (lines.next().unwrap_or_default().split(','))
            .map(str::to_string)
            .collect();
        let mut rows = Vec::new();
        for (k, line) in lines.enumerate() {
            let f: Vec<&str> = line.split(',').collect();
            let bad = || {
                io::Error::new(
                    io::ErrorKind::InvalidData,
                    format!("{}: malformed row {}", path.display(), k + 2),
                )
            };
            if f.len() != columns.len() {
                return Err(bad());
            }
            let row = (f.iter())
                .map(|v| {
                    if v.is_empty() {
                        Ok(f64::NAN)
                    } else {
                        v.parse::<f64>().map_err(|_| bad())
                    }
                })
                .collect::<io::Result<Vec<f64>>>()?;
            rows.push(row);
        }
        Ok(SeriesTable { columns, rows })
    }

    /// The values of column `name`, if there is one.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.columns.iter().position(|c| c == name)?;
        Some(self.rows.iter().map(|r| r[k]).collect())
    }
}

/// Reads the built-in columns of a `series.csv` back (for tests, the
/// xtask, plots and resume), each found by its name in the header; the
/// sensors' columns are in [`SeriesTable`]. An empty `stress_pa` (a scene
/// without platens) reads as 0.
pub fn read_series(path: &Path) -> io::Result<Vec<Sample>> {
    let t = SeriesTable::read(path)?;
    let mut idx = [0usize; SERIES_COLUMNS.len()];
    for (k, name) in SERIES_COLUMNS.iter().enumerate() {
        idx[k] = t.columns.iter().position(|c| c == name).ok_or_else(|| {
            io::Error::new(
                io::ErrorKind::InvalidData,
                format!("{}: no column {name:?} in the header", path.display()),
            )
        })?;
    }
    let rows = t.rows.iter().map(|r| {
        let v = |k: usize| r[idx[k]];
        Sample {
            step: v(0) as u64,
            time_s: v(1),
            strain: v(2),
            strain_x: v(3),
            strain_z: v(4),
            stress_pa: if v(5).is_nan() { 0.0 } else { v(5) },
            damage_mean: v(6),
            broken_bonds: v(7) as u64,
            w_ext_j: v(8),
            e_elastic_j: v(9),
            e_kinetic_j: v(10),
            w_damage_j: v(11),
            w_closure_j: v(12),
            w_friction_j: v(13),
            w_damping_j: v(14),
            balance_error: v(15),
            segment: v(16) as usize,
            criticality: v(17),
            speed_factor: v(18),
        }
    });
    Ok(rows.collect())
}

/// One row of `series.csv` in the energy-balance check.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BalanceRow {
    /// Row of `series.csv` (0: the first row after the header).
    pub row: usize,
    /// Loading step of the row.
    pub step: u64,
    /// Its `balance_error`.
    pub error: f64,
}

/// The energy-balance check of a run (`solver.balance_tolerance`): the rows
/// past the first 10 % whose balance error exceeds the tolerance. The first
/// rows are left out: there the energy put in is still small, so round-off
/// and the first waves weigh more in the relative error.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BalanceCheck {
    /// The tolerance (`solver.balance_tolerance`).
    pub tolerance: f64,
    /// First row checked: the rows before it, the first 10 % (rounded up),
    /// are not.
    pub from_row: usize,
    /// Rows checked.
    pub rows_checked: usize,
    /// Rows checked whose balance error exceeds the tolerance.
    pub rows_over: usize,
    /// The first of them.
    pub first_over: Option<BalanceRow>,
    /// The largest balance error of the rows checked.
    pub worst: Option<BalanceRow>,
}

impl BalanceCheck {
    /// The check of `samples` (the rows of `series.csv`) against `tolerance`.
    pub fn of(samples: &[Sample], tolerance: f64) -> Self {
        let from_row = samples.len().div_ceil(10);
        let rows = samples
            .iter()
            .enumerate()
            .skip(from_row)
            .map(|(row, s)| BalanceRow {
                row,
                step: s.step,
                error: s.balance_error,
            });
        let mut check = BalanceCheck {
            tolerance,
            from_row,
            rows_checked: samples.len() - from_row,
            rows_over: 0,
            first_over: None,
            worst: None,
        };
        for r in rows {
            // A NaN error is over any tolerance.
            if r.error.is_nan() || r.error > tolerance {
                check.rows_over += 1;
                check.first_over.get_or_insert(r);
            }
            // A NaN error is the worst, and stays it.
            if check
                .worst
                .is_none_or(|w| !w.error.is_nan() && (r.error.is_nan() || r.error > w.error))
            {
                check.worst = Some(r);
            }
        }
        check
    }

    /// No row checked exceeds the tolerance.
    pub fn ok(&self) -> bool {
        self.rows_over == 0
    }

    /// What a run whose check failed says (None when it passed).
    pub fn warning(&self) -> Option<String> {
        let (first, worst) = (self.first_over?, self.worst?);
        Some(format!(
            "the energy balance error exceeds solver.balance_tolerance = {} in {} of the {} rows \
             past the first 10 %: first at row {} (step {}, {:.3e}), largest {:.3e} at row {} \
             (step {}); the energies of this run do not add up (a smaller time step, or \
             solver.damping, usually closes the balance)",
            self.tolerance,
            self.rows_over,
            self.rows_checked,
            first.row,
            first.step,
            first.error,
            worst.error,
            worst.row,
            worst.step
        ))
    }
}

/// `summary.json` of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Version of dem-run that wrote it.
    pub version: String,
    /// Case title.
    pub title: String,
    /// How the run ended: completed, interrupted, step_limit, unstable, observer_failed.
    pub outcome: String,
    /// Elements of the specimen.
    pub n_elements: usize,
    /// Bonds.
    pub n_bonds: usize,
    /// Models in the scene.
    pub components: Vec<String>,
    /// Solver mode: explicit or quasi_static.
    pub solver_mode: String,
    /// Total mass after mass scaling over the true mass (1: none).
    pub mass_scaling: f64,
    /// Largest mass factor of one element (1: none).
    pub max_mass_factor: f64,
    /// Elements whose mass factor was capped (`mass_factor_excess: cap`).
    pub mass_capped_elements: usize,
    /// Time step (s).
    pub dt_s: f64,
    /// Loading steps.
    pub steps: u64,
    /// Steps of the prestress equilibration (0 without prestress).
    pub equilibration_steps: u64,
    /// Wall time of the whole command (s).
    pub runtime_s: f64,
    /// Wall time of the specimen preparation or loading (s).
    pub specimen_s: f64,
    /// Wall time in the step loop alone (s).
    pub step_loop_s: f64,
    /// Rayon threads.
    pub threads: usize,
    /// Highest tensile net-section stress (Pa).
    pub peak_stress_pa: f64,
    /// Gauge strain at that peak.
    pub strain_at_peak: f64,
    /// Lowest (most compressive) stress (Pa).
    pub min_stress_pa: f64,
    /// Initial slope of the stress-strain curve (Pa).
    pub e_initial_pa: Option<f64>,
    /// Mean internal stress at the start of loading (Pa).
    pub mean_prestress_pa: f64,
    /// Largest energy balance error over the samples.
    pub max_balance_error: f64,
    /// No row past the first 10 % has a balance error above
    /// `solver.balance_tolerance` (see `balance`).
    pub balance_ok: bool,
    /// The energy-balance check: where and how large.
    pub balance: BalanceCheck,
    /// Energy dissipated by damage at the end (J).
    pub w_damage_j: f64,
    /// Net section area (m^2).
    pub net_section_area_m2: f64,
    /// Damage-law evaluations (0 for an elastic scene).
    pub law_evaluations: u64,
    /// Bond-steps past onset, where the mixed law ran (0 for an elastic
    /// scene), over the loading's steps and the bond pass at its start
    /// (not the prestress equilibration): over `(steps + 1) x n_bonds`, the
    /// share of the bond updates that evaluated the law.
    pub past_onset_bond_steps: u64,
    /// The most bonds past onset in one step.
    pub max_past_onset_bonds: u64,
    /// Candidate pairs examined by the contact narrow phase (0 without
    /// `model.contact`: no contact work is done).
    pub contact_evaluations: u64,
    /// Active contacts at the last step (0 without `model.contact`).
    pub contacts_at_end: u64,
    /// Bonds whose onset opening was capped (`model.damage.snap_back`).
    pub capped_bonds: usize,
    /// Rows of series.csv.
    pub rows: u64,
    /// The highest value of each force sensor (`output.sensors` of kind
    /// `force`), by name (N).
    #[serde(default)]
    pub sensor_peaks: std::collections::BTreeMap<String, f64>,
    /// The stop rule (`loading.stop` index) that ended the run, if any.
    #[serde(default)]
    pub stopped_by: Option<usize>,
    /// What the run could not vouch for, one line each (also printed on
    /// stderr): capped bonds or masses, an equilibration that did not
    /// converge, an energy balance off. Empty: nothing.
    pub warnings: Vec<String>,
}

/// The times and counts of a run that the simulation does not keep.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunTimes {
    /// Steps of the prestress equilibration.
    pub equilibration_steps: u64,
    /// Wall time of the whole run (s), resumed parts included.
    pub runtime_s: f64,
    /// Wall time of the specimen preparation or loading (s).
    pub specimen_s: f64,
    /// Wall time in the step loop (s).
    pub step_loop_s: f64,
}

impl Summary {
    /// The summary of a run of `case` on `specimen` that ended as
    /// `outcome` (its name), from the simulation's counters and the rows
    /// of `series.csv`; the energy-balance check against
    /// `solver.balance_tolerance` is made here, its warning (if any) is the
    /// last of `warnings`.
    pub fn of(
        case: &Case,
        (specimen, sim): (&Specimen, &Simulation),
        samples: &[Sample],
        (outcome, times): (&str, RunTimes),
        mut warnings: Vec<String>,
    ) -> Summary {
        let p = &sim.scene.params;
        let c = p.components;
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
        let balance = BalanceCheck::of(samples, case.solver.balance_tolerance);
        warnings.extend(balance.warning());
        let eps_ei = case.model.damage.as_ref().map_or(1e-4, |d| d.eps_ei);
        let (peak, strain_at_peak) = sim.peak();
        Summary {
            version: env!("CARGO_PKG_VERSION").into(),
            title: case.title.clone(),
            outcome: outcome.into(),
            n_elements: specimen.packing.elements,
            n_bonds: specimen.packing.bonds,
            components,
            solver_mode: match case.solver.mode {
                SolverModeSpec::Explicit => "explicit".into(),
                SolverModeSpec::QuasiStatic => "quasi_static".into(),
            },
            mass_scaling: p.mass_scaling,
            max_mass_factor: p.max_mass_factor,
            mass_capped_elements: p.mass_capped_elements,
            dt_s: sim.dt(),
            steps: sim.steps(),
            equilibration_steps: times.equilibration_steps,
            runtime_s: times.runtime_s,
            specimen_s: times.specimen_s,
            step_loop_s: times.step_loop_s,
            threads: rayon::current_num_threads(),
            peak_stress_pa: peak,
            strain_at_peak,
            min_stress_pa: samples.iter().map(|s| s.stress_pa).fold(0.0, f64::min),
            e_initial_pa: dem_solver::initial_slope(samples, 0.5 * eps_ei),
            mean_prestress_pa: sim.mean_prestress(),
            max_balance_error: samples.iter().map(|s| s.balance_error).fold(0.0, f64::max),
            balance_ok: balance.ok(),
            balance,
            w_damage_j: samples.last().map_or(0.0, |s| s.w_damage_j),
            net_section_area_m2: p.net_section_area,
            law_evaluations: sim.law_evaluations(),
            past_onset_bond_steps: sim.past_onset_bond_steps(),
            max_past_onset_bonds: sim.max_past_onset_bonds(),
            contact_evaluations: sim.contact_evaluations(),
            contacts_at_end: sim.active_contacts(),
            capped_bonds: p.capped_bonds,
            rows: samples.len() as u64,
            sensor_peaks: sim.force_peaks().into_iter().collect(),
            stopped_by: sim.stopped_by(),
            warnings,
        }
    }

    /// Reads a `summary.json`.
    pub fn read(path: &Path) -> io::Result<Summary> {
        let text = std::fs::read_to_string(path)?;
        serde_json::from_str(&text).map_err(|e| {
            io::Error::new(
                io::ErrorKind::InvalidData,
                format!("{}: {e}", path.display()),
            )
        })
    }

    /// Writes it atomically as pretty JSON.
    pub fn write(&self, path: &Path) -> io::Result<()> {
        let text = serde_json::to_string_pretty(self).map_err(io::Error::other)?;
        dem_io::write_atomic(path, |w| writeln!(w, "{text}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("series.csv");
        let names = ["load_n".to_string(), "cmod_m".to_string()];
        let mut w = SeriesWriter::create(&path, &names, true).unwrap();
        let s = Sample {
            step: 3,
            time_s: 1.25e-7,
            strain: 1.0 / 3.0,
            stress_pa: -2.5e6,
            broken_bonds: 7,
            segment: 2,
            ..Default::default()
        };
        w.write(&s, &[1.5, -1.0 / 3.0]).unwrap();
        w.write(&s, &[2.5, 0.0]).unwrap();
        let back = read_series(&path).unwrap();
        assert_eq!(back, vec![s, s]);
        let t = SeriesTable::read(&path).unwrap();
        assert_eq!(t.column("cmod_m"), Some(vec![-1.0 / 3.0, 0.0]));
        assert_eq!(t.column("load_n"), Some(vec![1.5, 2.5]));
        assert_eq!(t.column("nothing"), None);
    }

    #[test]
    fn a_scene_without_platens_leaves_the_stress_empty() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("series.csv");
        let mut w = SeriesWriter::create(&path, &[], false).unwrap();
        w.write(&Sample::default(), &[]).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let row: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
        assert_eq!(row[5], "");
        assert!(
            SeriesTable::read(&path)
                .unwrap()
                .column("stress_pa")
                .unwrap()[0]
                .is_nan()
        );
        assert_eq!(read_series(&path).unwrap()[0].stress_pa, 0.0);
    }

    /// Rows with these balance errors, steps 10, 20, ...
    fn rows(errors: &[f64]) -> Vec<Sample> {
        (errors.iter().enumerate())
            .map(|(k, &e)| Sample {
                step: 10 * k as u64,
                balance_error: e,
                ..Default::default()
            })
            .collect()
    }

    #[test]
    fn the_first_tenth_of_the_rows_is_not_checked() {
        // 20 rows: rows 0 and 1 are the first 10 %.
        let mut e = vec![0.001; 20];
        e[0] = 0.5;
        e[1] = 0.5;
        let c = BalanceCheck::of(&rows(&e), 0.01);
        assert_eq!((c.from_row, c.rows_checked), (2, 18));
        assert!(c.ok() && c.warning().is_none());
        assert_eq!(c.worst.unwrap().error, 0.001);
    }

    #[test]
    fn rows_over_the_tolerance_are_counted_with_the_first_and_the_worst() {
        // 11 rows: the first 10 % rounds up to 2 rows.
        let mut e = vec![0.001; 11];
        e[1] = 0.9; // not checked
        e[4] = 0.02;
        e[7] = 0.05;
        e[9] = 0.03;
        let c = BalanceCheck::of(&rows(&e), 0.01);
        assert_eq!(c.from_row, 2);
        assert_eq!(c.rows_over, 3);
        assert_eq!(
            c.first_over.unwrap(),
            BalanceRow {
                row: 4,
                step: 40,
                error: 0.02
            }
        );
        assert_eq!(
            c.worst.unwrap(),
            BalanceRow {
                row: 7,
                step: 70,
                error: 0.05
            }
        );
        assert!(!c.ok());
        let w = c.warning().unwrap();
        assert!(
            w.contains("3 of the 9 rows") && w.contains("row 4 (step 40"),
            "{w}"
        );
        // A tolerance above the worst passes the same rows.
        assert!(BalanceCheck::of(&rows(&e), 0.05).ok());
    }

    #[test]
    fn a_nan_balance_error_fails_the_check() {
        let mut e = vec![0.0; 10];
        e[5] = f64::NAN;
        let c = BalanceCheck::of(&rows(&e), 0.01);
        assert_eq!(c.rows_over, 1);
        assert_eq!(c.first_over.unwrap().row, 5);
        assert!(c.worst.unwrap().error.is_nan());
    }

    #[test]
    fn no_rows_pass_with_nothing_checked() {
        let c = BalanceCheck::of(&[], 0.01);
        assert_eq!((c.rows_checked, c.rows_over), (0, 0));
        assert!(c.ok() && c.worst.is_none());
    }
}
