//! The lines the `step_bench` example of dem-solver prints on stdout, one
//! JSON object a line, and the preparation record it keeps next to a cached
//! specimen. One definition for both sides: the example includes this file
//! (`#[path]`) and serialises these types, `cargo xtask bench` deserialises
//! them, so a renamed or retyped field breaks both builds instead of
//! reading as NaN. Plain serde, nothing of either crate.

use std::collections::BTreeMap;

use serde::{Deserialize, Deserializer, Serialize};

/// One line of `step_bench`'s output: `{"specimen": {...}}`, `{"config":
/// {...}}`, and so on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Line {
    /// The specimen stepped (first line).
    Specimen(SpecimenLine),
    /// One (scene, threads) configuration.
    Config(ConfigLine),
    /// Digest of one configuration's final positions.
    Digest(DigestLine),
    /// Per scene, whether 1 and 2 threads gave bit-identical positions.
    Identical(BTreeMap<String, bool>),
    /// Memory of the stepping process (last line).
    Memory(MemoryLine),
}

/// A number that the other side may have written as `null` (serde_json
/// writes a NaN or an infinity so): NaN then.
fn nan_if_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// The specimen of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpecimenLine {
    /// Elements.
    pub elements: usize,
    /// Bonds.
    pub bonds: usize,
    /// `"cache"` (loaded) or `"prepared"` (by this process).
    pub source: String,
    /// Wall time to load or prepare it (s).
    #[serde(deserialize_with = "nan_if_null")]
    pub load_s: f64,
    /// The record of its fresh preparation, when kept.
    pub preparation: Option<Preparation>,
}

/// The record of a fresh preparation (`prism_N.prep.json`). Records written
/// before a field existed lack it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Preparation {
    /// Wall time of the preparation (s).
    #[serde(deserialize_with = "nan_if_null")]
    pub prep_s: f64,
    /// Its packing stage (s).
    pub packing_s: Option<f64>,
    /// Its Voronoi tessellation (s).
    pub tessellation_s: Option<f64>,
    /// Its bonds (s).
    pub bonds_s: Option<f64>,
    /// The packing relaxation, as `Debug` prints it (`Dynamic`, `UniformShrink`).
    pub relaxation: Option<String>,
    /// Peak resident memory of the preparing process (KiB).
    pub prep_peak_kib: Option<u64>,
    /// Rayon threads of the preparation.
    pub threads: Option<usize>,
    /// When it was prepared (s since the Unix epoch).
    pub unix_time: Option<u64>,
}

/// What one (scene, threads) configuration measured: medians over the
/// repetitions, ns per bond-step or per element.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ConfigLine {
    /// `elastic`, `dbm`, `dbm_loaded` or `dbm_band`.
    pub scene: String,
    /// Threads of its pool.
    pub threads: usize,
    /// Elements.
    pub elements: usize,
    /// Bonds.
    pub bonds: usize,
    /// Steps per repetition.
    pub steps: u64,
    /// Repetitions.
    pub reps: usize,
    /// Whole steps, wall time per bond-step.
    #[serde(deserialize_with = "nan_if_null")]
    pub ns_per_bond_step: f64,
    /// Steps per second.
    #[serde(deserialize_with = "nan_if_null")]
    pub steps_per_s: f64,
    /// The bond pass alone, per bond.
    #[serde(deserialize_with = "nan_if_null")]
    pub bond_pass_ns_per_bond: f64,
    /// The element pass alone, per element.
    #[serde(deserialize_with = "nan_if_null")]
    pub element_pass_ns_per_element: f64,
    /// Resident memory the first simulation added (KiB).
    pub rss_scene_kib: u64,
    /// CPU time (all threads) of the whole steps, per bond-step.
    #[serde(deserialize_with = "nan_if_null")]
    pub cpu_ns_per_bond_step: f64,
    /// CPU time of the bond pass, per bond.
    #[serde(deserialize_with = "nan_if_null")]
    pub cpu_bond_pass_ns_per_bond: f64,
    /// CPU time of the element pass, per element.
    #[serde(deserialize_with = "nan_if_null")]
    pub cpu_element_pass_ns_per_element: f64,
    /// The gather of the bond loads onto the elements alone, per bond.
    #[serde(deserialize_with = "nan_if_null")]
    pub gather_ns_per_bond: f64,
    /// Its CPU time, per bond.
    #[serde(deserialize_with = "nan_if_null")]
    pub cpu_gather_ns_per_bond: f64,
    /// Share of the bonds past onset on the last bond pass.
    #[serde(deserialize_with = "nan_if_null")]
    pub past_onset_fraction: f64,
    /// Share of the bond updates past onset over the timed steps.
    #[serde(deserialize_with = "nan_if_null")]
    pub past_onset_steps_fraction: f64,
    /// Bond pass + gather, the fastest repetition, per bond.
    #[serde(deserialize_with = "nan_if_null")]
    pub bond_gather_ns_min: f64,
    /// Bond pass + gather, the slowest repetition, per bond.
    #[serde(deserialize_with = "nan_if_null")]
    pub bond_gather_ns_max: f64,
}

/// FNV-1a digest of a configuration's final positions (compares builds).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DigestLine {
    /// The scene.
    pub scene: String,
    /// Threads.
    pub threads: usize,
    /// 16 hex digits.
    pub positions: String,
}

/// Memory of the stepping process.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MemoryLine {
    /// Peak resident memory (`VmHWM`, KiB).
    pub vmhwm_kib: u64,
    /// Resident memory at the start (KiB).
    pub rss_start_kib: u64,
    /// Resident memory the specimen added (KiB).
    pub rss_specimen_kib: u64,
}
