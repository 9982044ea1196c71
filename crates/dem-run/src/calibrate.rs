//! Calibration as a feature of the tool (docs/model.md section 9): the
//! calibration tests of `dem_calibrate` run in this library
//! ([`LibraryProbe`]), the cache of calibrations, and the cases that use
//! one (`material.calibrated`).
//!
//! The cache is `.dem-cache/` beside the material file: one
//! `calibration-<crc32 of the key>.json` per key (model version, targets,
//! packing and model options), the key compared whole on reading.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use dem_calibrate::search::Found;
use dem_calibrate::specimens::{Response, Setup};
use dem_calibrate::{Calibration, Failure, MaterialTargets, Parameters, Probe};
use dem_geometry::{InputError, Specimen};
use rayon::prelude::*;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::case::{Case, OutputSpec};
use crate::job::{self, RunOptions};

/// Runs the calibration tests with [`job::run_case`], side by side on the
/// current thread pool, each specimen prepared once.
pub struct LibraryProbe {
    work: tempfile::TempDir,
    specimens: HashMap<String, (PathBuf, Specimen)>,
}

impl LibraryProbe {
    /// A probe working in a fresh temporary directory.
    pub fn new() -> std::io::Result<LibraryProbe> {
        Ok(LibraryProbe {
            work: tempfile::tempdir()?,
            specimens: HashMap::new(),
        })
    }

    /// The case of `setup`, its specimen prepared (once per description)
    /// and named as its `specimen_file`.
    fn case(&mut self, setup: &Setup) -> Result<(Case, &Specimen), String> {
        let mut case = Case {
            title: setup.name.clone(),
            specimen: setup.specimen.clone(),
            specimen_file: None,
            material: setup.material.clone(),
            model: setup.model.clone(),
            solver: setup.solver.clone(),
            loading: setup.loading.clone(),
            output: OutputSpec {
                strain_increment: setup.strain_increment,
                plot: false,
                sensors: setup.sensors.clone(),
                ..OutputSpec::default()
            },
            calibration: None,
        };
        let key = serde_json::to_string(&setup.specimen).map_err(|e| e.to_string())?;
        let n = self.specimens.len();
        if !self.specimens.contains_key(&key) {
            let file = self.work.path().join(format!("specimen-{n}.bin"));
            case.specimen_file = Some(file.clone());
            let s = job::specimen_for(&case, self.work.path()).map_err(|e| errors(&e))?;
            self.specimens.insert(key.clone(), (file, s));
        }
        let (file, s) = &self.specimens[&key];
        case.specimen_file = Some(file.clone());
        Ok((case, s))
    }
}

fn errors(e: &[InputError]) -> String {
    (e.iter().map(|e| e.to_string()))
        .collect::<Vec<_>>()
        .join("; ")
}

impl Probe for LibraryProbe {
    fn run(&mut self, setups: &[Setup]) -> Vec<Result<Response, String>> {
        let cases: Vec<Result<(Case, f64), String>> = (setups.iter())
            .map(|s| self.case(s).map(|(c, sp)| (c, sp.domain.net_section_area)))
            .collect();
        let work = self.work.path().to_path_buf();
        (cases.into_par_iter().enumerate())
            .map(|(k, c)| {
                let (case, area) = c?;
                let opts = RunOptions {
                    out: work.join(format!("run-{k}")),
                    quiet: true,
                    ..RunOptions::default()
                };
                let t = Instant::now();
                let report = job::run_case(&case, &work, &opts).map_err(|e| e.to_string())?;
                let _ = std::fs::remove_dir_all(&opts.out);
                if report.exit_code() != 0 {
                    return Err(format!("the run ended {:?}", report.outcome));
                }
                Ok(Response {
                    elements: report.summary.n_elements,
                    samples: report.samples,
                    net_section_area: area,
                    runtime_s: t.elapsed().as_secs_f64(),
                })
            })
            .collect()
    }

    fn law_refusal(&mut self, setup: &Setup) -> Result<Option<String>, String> {
        let (case, specimen) = self.case(setup)?;
        match job::simulation(&case, specimen) {
            Ok(_) => Ok(None),
            Err(e) => {
                let (law, other): (Vec<_>, Vec<_>) = e
                    .into_iter()
                    .partition(|e| e.path.starts_with("model.damage"));
                if !other.is_empty() {
                    return Err(errors(&other));
                }
                Ok(Some(errors(&law[..1])))
            }
        }
    }
}

/// The cache file of `targets`, beside the material file.
pub fn cache_path(material_file: &Path, targets: &MaterialTargets) -> PathBuf {
    let dir = material_file.parent().unwrap_or(Path::new("."));
    (dir.join(".dem-cache")).join(dem_calibrate::file::cache_file_name(targets))
}

/// A cached calibration that answers `targets`, if there is one.
pub fn cached(material_file: &Path, targets: &MaterialTargets) -> Option<(PathBuf, Calibration)> {
    let path = cache_path(material_file, targets);
    let text = std::fs::read_to_string(&path).ok()?;
    let c = Calibration::parse(&text).ok()?;
    c.answers(targets).then_some((path, c))
}

/// How a calibration ended.
pub enum CalibrateOutcome {
    /// Made now, written to the cache.
    Made(Calibration),
    /// Reused from the cache.
    Cached(PathBuf, Calibration),
}

/// Why `dem-run calibrate` made no calibration.
pub enum CalibrateError {
    /// The material file could not be read or parsed, or its targets are
    /// refused (each with its JSON path).
    Invalid(Vec<InputError>),
    /// The search did not converge.
    NotConverged(Failure),
    /// A file could not be written.
    Io(String),
}

/// Reads a material file: parsed and validated, errors with their paths.
pub fn read_material(path: &Path) -> Result<MaterialTargets, Vec<InputError>> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        vec![InputError::new(
            "(material)",
            format!("cannot read {}: {e}", path.display()),
        )]
    })?;
    let t = MaterialTargets::parse(&text).map_err(|e| vec![e])?;
    let errors = t.validate();
    if errors.is_empty() {
        Ok(t)
    } else {
        Err(errors)
    }
}

/// The calibration of the material file at `path`: the cached one, or a
/// new one (written to the cache), `log` told each run.
pub fn calibrate_file(
    path: &Path,
    use_cache: bool,
    log: &mut dyn FnMut(&str),
) -> Result<CalibrateOutcome, CalibrateError> {
    let targets = read_material(path).map_err(CalibrateError::Invalid)?;
    if use_cache && let Some((p, c)) = cached(path, &targets) {
        return Ok(CalibrateOutcome::Cached(p, c));
    }
    let t0 = Instant::now();
    let mut probe = LibraryProbe::new().map_err(|e| CalibrateError::Io(e.to_string()))?;
    let found: Found =
        dem_calibrate::calibrate(&targets, &mut probe, log).map_err(|f| match f {
            Failure::Invalid(e) => CalibrateError::Invalid(e),
            f => CalibrateError::NotConverged(f),
        })?;
    let c = Calibration::new(&targets, found, t0.elapsed().as_secs_f64());
    write_calibration(&cache_path(path, &targets), &c)?;
    Ok(CalibrateOutcome::Made(c))
}

/// Writes a calibration file whole or not at all.
pub fn write_calibration(path: &Path, c: &Calibration) -> Result<(), CalibrateError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| CalibrateError::Io(format!("{}: {e}", dir.display())))?;
    }
    let text = serde_json::to_string_pretty(c).map_err(|e| CalibrateError::Io(e.to_string()))?;
    dem_io::write_atomic(path, |w| w.write_all(text.as_bytes()))
        .map_err(|e| CalibrateError::Io(format!("{}: {e}", path.display())))
}

/// Where a case's material came from: written into the case by
/// `material.calibrated` when it is read, so that the run's own `case.json`
/// and its checkpoint carry it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CalibrationUse {
    /// The calibration file, as the case named it.
    pub file: PathBuf,
    /// The material file it was made from.
    pub targets: MaterialTargets,
    /// What it found.
    pub parameters: Parameters,
}

/// The fields of `material` that a calibration gives.
const CALIBRATED_MATERIAL: [&str; 4] = ["e_mu", "nu_mu", "r_mu", "stiff_bonds"];
/// The fields of `model.damage` that a calibration gives.
const CALIBRATED_DAMAGE: [&str; 3] = ["g_fi", "eps_ei", "alpha"];

/// Whether a case's JSON names a calibration (`material.calibrated`).
pub fn names_calibration(case: &Value) -> bool {
    case.get("material")
        .is_some_and(|m| m.get("calibrated").is_some())
}

/// Resolves `material.calibrated` in a case's JSON (relative to `base`):
/// `material` and `model.damage.{g_fi, eps_ei, alpha}` filled from the
/// calibration, every field given too refused with its path (one source of
/// truth), and the use recorded as the case's `calibration`.
pub fn resolve_calibrated(case: &mut Value, base: &Path) -> Result<(), Vec<InputError>> {
    let Some(material) = case.get_mut("material").and_then(Value::as_object_mut) else {
        return Ok(());
    };
    let Some(given) = material.remove("calibrated") else {
        return Ok(());
    };
    let file = given.as_str().map(PathBuf::from).ok_or_else(|| {
        vec![InputError::new(
            "material.calibrated",
            "a path (string) to a calibration file",
        )]
    })?;
    let cal = read_calibration(&base.join(&file))
        .map_err(|r| vec![InputError::new("material.calibrated", r)])?;
    let mut errors: Vec<InputError> = (CALIBRATED_MATERIAL.iter())
        .filter(|f| material.contains_key(**f))
        .map(|f| given_twice(&format!("material.{f}"), &file))
        .collect();
    let p = cal.parameters;
    let density = material
        .get("density")
        .cloned()
        .unwrap_or(cal.targets.density.into());
    *material =
        serde_json::json!({"density": density, "e_mu": p.e_mu, "nu_mu": p.nu_mu, "r_mu": p.r_mu})
            .as_object()
            .cloned()
            .expect("an object");
    let model = case
        .as_object_mut()
        .expect("material was found in an object")
        .entry("model")
        .or_insert_with(|| Value::Object(Default::default()));
    let Some(model) = model.as_object_mut() else {
        return Err(vec![InputError::new("model", "must be an object")]);
    };
    // Absent, the damage law is the calibration's, options and all.
    let damage = model
        .entry("damage")
        .or_insert_with(|| Value::Object(Default::default()));
    if damage.as_object().is_some_and(|d| d.is_empty()) {
        *damage = serde_json::to_value(cal.targets.model.damage(p.g_fi, p.eps_ei, p.alpha))
            .expect("serialises");
    } else {
        errors.extend(
            (CALIBRATED_DAMAGE.iter())
                .filter(|f| damage.get(**f).is_some())
                .map(|f| given_twice(&format!("model.damage.{f}"), &file)),
        );
    }
    let Some(damage) = damage.as_object_mut() else {
        return Err(vec![InputError::new("model.damage", "must be an object")]);
    };
    for f in CALIBRATED_DAMAGE {
        damage.insert(f.into(), Value::from(value_of(&p, f)));
    }
    if !errors.is_empty() {
        return Err(errors);
    }
    let record = CalibrationUse {
        file,
        targets: cal.targets,
        parameters: p,
    };
    case.as_object_mut().expect("an object").insert(
        "calibration".into(),
        serde_json::to_value(record).expect("serialises"),
    );
    Ok(())
}

fn value_of(p: &Parameters, field: &str) -> f64 {
    match field {
        "g_fi" => p.g_fi,
        "eps_ei" => p.eps_ei,
        _ => p.alpha,
    }
}

fn given_twice(path: &str, file: &Path) -> InputError {
    InputError::new(
        path,
        format!(
            "given by the calibration {} (material.calibrated): give it in one place only",
            file.display()
        ),
    )
}

/// Reads a calibration file made by this model version.
fn read_calibration(path: &Path) -> Result<Calibration, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let c = Calibration::parse(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    if c.model_version != dem_calibrate::MODEL_VERSION {
        return Err(format!(
            "{} was made with model version {}, this dem-run is {}: calibrate again (dem-run calibrate)",
            path.display(),
            c.model_version,
            dem_calibrate::MODEL_VERSION
        ));
    }
    Ok(c)
}

impl CalibrationUse {
    /// The case's problems with its calibration: model options and packing
    /// statistics other than the calibration's, and numbers edited since.
    pub fn errors(&self, case: &Case) -> Vec<InputError> {
        let file = self.file.display();
        let t = &self.targets;
        let mut e: Vec<InputError> = (t.model.differences(&case.model).into_iter())
            .map(|path| {
                InputError::new(
                    path,
                    format!("differs from the options the calibration {file} was made with (its material file's `model`): the calibration holds for those only"),
                )
            })
            .collect();
        for (f, mine, theirs) in t.packing.differences(&case.specimen.packing) {
            e.push(InputError::new(
                format!("specimen.packing.{f}"),
                format!("{theirs}, but the calibration {file} was made at {mine}"),
            ));
        }
        // Numbers edited since the calibration filled them (a resolved
        // case's record no longer matches it), each at its path.
        let p = &self.parameters;
        let m = &case.material;
        let stale = |path: &str| {
            InputError::new(
                path,
                format!(
                    "differs from the calibration {file} it came from (the case's `calibration` record)"
                ),
            )
        };
        for (f, a, b) in [
            ("e_mu", m.e_mu, p.e_mu),
            ("nu_mu", m.nu_mu, p.nu_mu),
            ("r_mu", m.r_mu, p.r_mu),
        ] {
            if a != b {
                e.push(stale(&format!("material.{f}")));
            }
        }
        match &case.model.damage {
            Some(d) => {
                for (f, a, b) in [
                    ("g_fi", d.g_fi, p.g_fi),
                    ("eps_ei", d.eps_ei, p.eps_ei),
                    ("alpha", d.alpha, p.alpha),
                ] {
                    if a != b {
                        e.push(stale(&format!("model.damage.{f}")));
                    }
                }
            }
            None => e.push(stale("model.damage")),
        }
        e
    }

    /// The specimen's problem with the calibration's element size: a mean
    /// element size (the cube root of the packing box's volume per sphere)
    /// more than 10 % away from it.
    pub fn element_size_error(&self, specimen: &Specimen) -> Option<InputError> {
        let h = element_size(specimen);
        let hc = self.targets.packing.element_size;
        (((h / hc) - 1.0).abs() > ELEMENT_SIZE_TOLERANCE).then(|| {
            InputError::new(
                "specimen.packing.elements",
                format!(
                    "the specimen's mean element size is {h:.4e} m, the calibration {} was made at {hc:.4e} m \
                     ({:+.1} %, more than {} %): strength and fracture depend on the element size \
                     (about {} elements give {hc:.4e} m here)",
                    self.file.display(),
                    100.0 * (h / hc - 1.0),
                    100.0 * ELEMENT_SIZE_TOLERANCE,
                    (specimen.packing.spheres as f64 * (h / hc).powi(3)).round()
                ),
            )
        })
    }
}

/// The largest relative difference of a case's element size from its
/// calibration's.
pub const ELEMENT_SIZE_TOLERANCE: f64 = 0.10;

/// The mean element size of a specimen: the cube root of its packing box's
/// volume per sphere (the calibration's definition, exact on a box).
pub fn element_size(s: &Specimen) -> f64 {
    let d = s.domain.box_max - s.domain.box_min;
    (d.x * d.y * d.z / s.packing.spheres as f64).cbrt()
}

/// The calibration in words: parameters, then each property's target,
/// achieved and verified values with their errors.
pub fn summary_table(c: &Calibration) -> String {
    let p = &c.parameters;
    let mut s = format!(
        "parameters: e_mu {:.5e} Pa, nu_mu {}, r_mu {:.4}, eps_ei {:.5e}, g_fi {:.4} J/m^2, alpha {:.4}\n",
        p.e_mu, p.nu_mu, p.r_mu, p.eps_ei, p.g_fi, p.alpha
    );
    let (t, a, v) = (c.targets.properties(), c.achieved, c.verified);
    let (ea, ev) = (c.achieved_error, c.verified_error);
    let row = |name: &str,
               unit: &str,
               k: f64,
               t: f64,
               a: f64,
               v: f64,
               ea: f64,
               ev: f64,
               rel: bool| {
        let e = |x: f64| {
            if rel {
                format!("{:+.2} %", 100.0 * x)
            } else {
                format!("{x:+.4}")
            }
        };
        format!(
            "  {name:<22} {:>12.5} {:>12.5} {:>12.5} {unit:<6} achieved {:>9}, verified {:>9}\n",
            t * k,
            a * k,
            v * k,
            e(ea),
            e(ev)
        )
    };
    s += &format!(
        "  {:<22} {:>12} {:>12} {:>12}\n",
        "property", "target", "achieved", "verified"
    );
    s += &row(
        "Young modulus",
        "GPa",
        1e-9,
        t.youngs_modulus,
        a.youngs_modulus,
        v.youngs_modulus,
        ea.youngs_modulus,
        ev.youngs_modulus,
        true,
    );
    s += &row(
        "Poisson ratio",
        "",
        1.0,
        t.poisson_ratio,
        a.poisson_ratio,
        v.poisson_ratio,
        ea.poisson_ratio,
        ev.poisson_ratio,
        false,
    );
    s += &row(
        "tensile strength",
        "MPa",
        1e-6,
        t.tensile_strength,
        a.tensile_strength,
        v.tensile_strength,
        ea.tensile_strength,
        ev.tensile_strength,
        true,
    );
    s += &row(
        "fracture energy",
        "J/m^2",
        1.0,
        t.fracture_energy,
        a.fracture_energy,
        v.fracture_energy,
        ea.fracture_energy,
        ev.fracture_energy,
        true,
    );
    if let (Some(tc), Some(ec)) = (t.compressive_strength, ea.compressive_strength) {
        s += &row(
            "compressive strength",
            "MPa",
            1e-6,
            tc,
            a.compressive_strength.unwrap_or(f64::NAN),
            v.compressive_strength.unwrap_or(f64::NAN),
            ec,
            ev.compressive_strength.unwrap_or(f64::NAN),
            true,
        );
    }
    s += &format!(
        "{} runs in {:.1} s; goals ({}): {}\n",
        c.runs.len(),
        c.runtime_s,
        dem_calibrate::file::goals_in_words(),
        if c.within_goals {
            "met (verified within twice)"
        } else {
            "NOT met, see the warnings"
        }
    );
    s
}
