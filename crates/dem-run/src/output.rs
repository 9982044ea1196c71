//! Output files of a run: `series.csv` (streamed, flushed row by row),
//! `summary.json`, `diagnostic.txt`, each other file written whole or not at
//! all (temporary name in the same directory, then rename).

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

use dem_solver::Sample;
use serde::Serialize;

/// Writes `bytes` to `path` atomically: a killed process leaves either the old
/// file or the whole new one, never a part.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty());
    let mut tmp = tempfile::NamedTempFile::new_in(dir.unwrap_or(Path::new(".")))?;
    tmp.write_all(bytes)?;
    tmp.as_file().sync_data()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// Columns of `series.csv`, in order.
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
}

impl SeriesWriter {
    /// Creates the file and writes the header.
    pub fn create(path: &Path) -> io::Result<Self> {
        let mut out = BufWriter::new(File::create(path)?);
        let header = format!("{}\n", SERIES_COLUMNS.join(","));
        out.write_all(header.as_bytes())?;
        out.flush()?;
        Ok(SeriesWriter {
            out,
            path: path.to_path_buf(),
            rows: 0,
            bytes: header.len() as u64,
        })
    }

    /// Reopens a series at a checkpoint: cut to its first `bytes` (the rows
    /// written after the checkpoint are dropped, to be written again), then
    /// appended to.
    pub fn resume(path: &Path, rows: u64, bytes: u64) -> io::Result<Self> {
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
        })
    }

    /// Appends one row (full precision, shortest round-trip form) and flushes.
    pub fn write(&mut self, s: &Sample) -> io::Result<()> {
        let mut line = String::with_capacity(320);
        use std::fmt::Write as _;
        writeln!(
            line,
            "{},{:e},{:e},{:e},{:e},{:e},{:e},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{},{:e},{:e}",
            s.step,
            s.time_s,
            s.strain,
            s.strain_x,
            s.strain_z,
            s.stress_pa,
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
        self.out.write_all(line.as_bytes())?;
        self.out.flush()?;
        self.rows += 1;
        self.bytes += line.len() as u64;
        Ok(())
    }
}

/// Reads a `series.csv` back (for tests, the xtask and plots).
pub fn read_series(path: &Path) -> io::Result<Vec<Sample>> {
    let text = std::fs::read_to_string(path)?;
    let mut lines = text.lines();
    let header = lines.next().unwrap_or_default();
    if header != SERIES_COLUMNS.join(",") {
        return Err(io::Error::new(
            io::ErrorKind::InvalidData,
            format!("{}: unexpected header {header:?}", path.display()),
        ));
    }
    let bad = |line: usize| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!("{}: malformed row {line}", path.display()),
        )
    };
    let mut rows = Vec::new();
    for (k, line) in lines.enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != SERIES_COLUMNS.len() {
            return Err(bad(k + 2));
        }
        let num = |i: usize| f[i].parse::<f64>().map_err(|_| bad(k + 2));
        let int = |i: usize| f[i].parse::<u64>().map_err(|_| bad(k + 2));
        rows.push(Sample {
            step: int(0)?,
            time_s: num(1)?,
            strain: num(2)?,
            strain_x: num(3)?,
            strain_z: num(4)?,
            stress_pa: num(5)?,
            damage_mean: num(6)?,
            broken_bonds: int(7)?,
            w_ext_j: num(8)?,
            e_elastic_j: num(9)?,
            e_kinetic_j: num(10)?,
            w_damage_j: num(11)?,
            w_closure_j: num(12)?,
            w_friction_j: num(13)?,
            w_damping_j: num(14)?,
            balance_error: num(15)?,
            segment: int(16)? as usize,
            criticality: num(17)?,
            speed_factor: num(18)?,
        });
    }
    Ok(rows)
}

/// `summary.json` of a run.
#[derive(Clone, Debug, Serialize)]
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
}

impl Summary {
    /// Writes it atomically as pretty JSON.
    pub fn write(&self, path: &Path) -> io::Result<()> {
        let text = serde_json::to_string_pretty(self).map_err(io::Error::other)?;
        write_atomic(path, format!("{text}\n").as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("series.csv");
        let mut w = SeriesWriter::create(&path).unwrap();
        let s = Sample {
            step: 3,
            time_s: 1.25e-7,
            strain: 1.0 / 3.0,
            stress_pa: -2.5e6,
            broken_bonds: 7,
            segment: 2,
            ..Default::default()
        };
        w.write(&s).unwrap();
        w.write(&s).unwrap();
        let back = read_series(&path).unwrap();
        assert_eq!(back, vec![s, s]);
    }

    #[test]
    fn atomic_write_replaces_whole() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.json");
        write_atomic(&path, b"one").unwrap();
        write_atomic(&path, b"two").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"two");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
