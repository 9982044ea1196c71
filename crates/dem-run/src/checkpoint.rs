//! Checkpoints: the full state of a run, so `dem-run resume <dir>` continues
//! it and writes the same `series.csv`, bit for bit, as an uninterrupted run.
//!
//! File format (`checkpoint.bin`, written atomically): the 8-byte magic
//! `DEMCKPT\0`, the format version (u32 LE), the payload length (u64 LE), the
//! CRC-32 of the payload (u32 LE), then the payload: a postcard encoding of
//! [`Checkpoint`] (the case as JSON text, the specimen in its own versioned
//! format, the simulation state, and where the outputs stood).

use std::path::Path;

use serde::{Deserialize, Serialize};

use dem_io::write_atomic;

/// Name of the checkpoint file in the output directory.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";
/// Format version this build writes and reads (2: the state carries the
/// contact history; 3: the contact history carries each polyhedral
/// contact's pair of faces, `dem_contact::ContactFaces`; 4: the bond
/// histories in the scene's bond order, `dem_solver::scene::FusedLayout`;
/// 5: the run state as one record, `dem_solver::SimState`, with the active
/// contacts of the last evaluation; 6: the scene's fixtures (rigid bodies'
/// motions and contacts, held elements' last loads), the sensors' values
/// and peaks, the servo's target and the stop rule).
pub const CHECKPOINT_VERSION: u32 = 6;
const MAGIC: &[u8; 8] = b"DEMCKPT\0";
const HEADER: usize = 8 + 4 + 8 + 4;

/// Everything a resumed run needs.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Version of dem-run that wrote it.
    pub dem_run_version: String,
    /// The case, as JSON text.
    pub case_json: String,
    /// The specimen (dem-geometry's versioned, checksummed bytes).
    pub specimen: Vec<u8>,
    /// The simulation state between two steps.
    pub state: dem_solver::run::SimState,
    /// Length of `series.csv` (bytes) and its rows at the checkpoint.
    pub series_bytes: u64,
    /// Rows of `series.csv` at the checkpoint.
    pub series_rows: u64,
    /// VTK frames written so far: (time, elements file, bonds file).
    pub vtk_frames: Vec<(f64, String, String)>,
    /// Steps of the prestress equilibration (reported in the summary).
    pub equilibration_steps: u64,
    /// Seconds spent on the specimen and in the step loop before the checkpoint.
    pub specimen_s: f64,
    /// Seconds in the step loop before the checkpoint.
    pub step_loop_s: f64,
}

/// When to write a checkpoint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Every {
    /// Every this many loading steps.
    Steps(u64),
    /// Every this many seconds of wall time.
    Seconds(f64),
}

impl std::str::FromStr for Every {
    type Err = String;
    /// `1000` (steps) or `30s` (seconds).
    fn from_str(s: &str) -> Result<Self, String> {
        let bad =
            || format!("expected a number of steps (e.g. 10000) or seconds (e.g. 60s), got {s:?}");
        if let Some(secs) = s.strip_suffix('s') {
            let v: f64 = secs.parse().map_err(|_| bad())?;
            if v.is_finite() && v > 0.0 {
                Ok(Every::Seconds(v))
            } else {
                Err(bad())
            }
        } else {
            match s.parse::<u64>() {
                Ok(n) if n > 0 => Ok(Every::Steps(n)),
                _ => Err(bad()),
            }
        }
    }
}

impl Checkpoint {
    /// Writes the checkpoint atomically.
    pub fn write(&self, path: &Path) -> Result<(), String> {
        let payload = postcard::to_stdvec(self).map_err(|e| format!("checkpoint: {e}"))?;
        let mut bytes = Vec::with_capacity(HEADER + payload.len());
        bytes.extend_from_slice(MAGIC);
        bytes.extend_from_slice(&CHECKPOINT_VERSION.to_le_bytes());
        bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        bytes.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
        bytes.extend_from_slice(&payload);
        write_atomic(path, |w| w.write_all(&bytes)).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Reads and checks a checkpoint: magic, version, length and checksum.
    pub fn read(path: &Path) -> Result<Checkpoint, String> {
        let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let what = |reason: String| format!("{}: {reason}", path.display());
        if bytes.len() < HEADER || &bytes[..8] != MAGIC {
            return Err(what("not a dem-run checkpoint".into()));
        }
        let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
        if version < CHECKPOINT_VERSION {
            return Err(what(format!(
                "checkpoint format version {version}, written by an older dem-run; this build reads \
                 version {CHECKPOINT_VERSION} only (its bond histories or contact history have another \
                 order or layout): rerun \
                 the case from the start"
            )));
        }
        if version != CHECKPOINT_VERSION {
            return Err(what(format!(
                "checkpoint format version {version}; this build reads version {CHECKPOINT_VERSION} only"
            )));
        }
        let len = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
        let crc = u32::from_le_bytes(bytes[20..24].try_into().expect("4 bytes"));
        let payload = &bytes[HEADER..];
        if payload.len() as u64 != len {
            return Err(what(format!(
                "truncated or padded: {} payload bytes, the header says {len}",
                payload.len()
            )));
        }
        if crc32fast::hash(payload) != crc {
            return Err(what("checksum mismatch: the checkpoint is corrupt".into()));
        }
        postcard::from_bytes(payload).map_err(|e| what(format!("cannot decode: {e}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_parses_steps_and_seconds() {
        assert_eq!("500".parse::<Every>(), Ok(Every::Steps(500)));
        assert_eq!("2.5s".parse::<Every>(), Ok(Every::Seconds(2.5)));
        for bad in ["0", "-3", "x", "0s", "s", ""] {
            assert!(bad.parse::<Every>().is_err(), "{bad}");
        }
    }
}
