//! The four calibration tests (docs/model.md section 9), sized in element
//! sizes and loaded at rates measured in wave transits, so that one
//! definition serves any material at any element size:
//!
//! * **elastic**: a cube of `cube_elements` elements, sliding platens,
//!   uniaxial tension to a strain of 5e-5, no damage: `E` from the slope,
//!   `nu` from the lateral strains;
//! * **tension**: the same cube with the damage law, past its peak: `f_t`;
//! * **fracture**: a prism notched from two opposite faces (ligament 0.8 of
//!   the cube side), glued platens, taken to 2 % of its peak: `G_f`, the
//!   damage dissipation over the ligament area;
//! * **compression**: the cube with sliding platens, past its peak (the run
//!   stops when the platen load falls to 85 % of its peak): `f_c`.

use dem_geometry::SpecimenSpec;
use dem_scene::SensorSpec;
use dem_solver::Sample;
use dem_solver::config::{
    DampingSpec, LoadingSpec, MaterialSpec, ModelSpec, PlatenSpec, SolverSpec,
};
use serde::{Deserialize, Serialize};
use serde_json::json;

use crate::Parameters;
use crate::targets::MaterialTargets;

/// One of the calibration tests.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Test {
    /// `E` and `nu`.
    Elastic,
    /// `f_t`.
    Tension,
    /// `G_f`.
    Fracture,
    /// `f_c`.
    Compression,
}

/// A calibration run: the pieces of its case.
#[derive(Clone, Debug, PartialEq)]
pub struct Setup {
    /// Which test.
    pub test: Test,
    /// A name for the run (test, seed and iteration).
    pub name: String,
    /// The specimen.
    pub specimen: SpecimenSpec,
    /// The lattice.
    pub material: MaterialSpec,
    /// The models (no damage in the elastic test).
    pub model: ModelSpec,
    /// Numerics.
    pub solver: SolverSpec,
    /// The loading path.
    pub loading: LoadingSpec,
    /// Sensors the loading's stop rules read.
    pub sensors: Vec<SensorSpec>,
    /// A row of the series each time the strain moves by this much.
    pub strain_increment: f64,
}

/// What a probe returns of a run.
#[derive(Clone, Debug, Default)]
pub struct Response {
    /// The rows of the series.
    pub samples: Vec<Sample>,
    /// The specimen's net section (m^2): the ligament of the notched one.
    pub net_section_area: f64,
    /// Its elements.
    pub elements: usize,
    /// Wall seconds of the run.
    pub runtime_s: f64,
}

/// Gauge strain of the elastic test.
pub const ELASTIC_STRAIN: f64 = 5e-5;
/// Wave transits of the cube over the elastic test's ramp.
const ELASTIC_TRANSITS: f64 = 30.0;
/// Wave transits over a strain of `f_t / E` (tension, fracture).
const TENSION_TRANSITS: f64 = 15.0;
/// Wave transits over a strain of `f_c / E` (compression).
const COMPRESSION_TRANSITS: f64 = 60.0;
/// The tension test ends once the stress is down to this fraction of its peak.
const TENSION_END: f64 = 0.5;
/// The fracture test ends here: "full separation".
pub const FRACTURE_END: f64 = 0.02;
/// The compression test ends once the platen load is down to this fraction
/// of its peak.
const COMPRESSION_END: f64 = 0.85;
/// The compression test's strain limit, in `f_c / E` (a run that reaches it
/// had no peak).
const COMPRESSION_LIMIT: f64 = 12.0;
/// Notch depth of the fracture prism (each side), in cube sides.
const NOTCH_DEPTH: f64 = 0.2;
/// Width of the fracture prism, in cube sides.
const PRISM_WIDTH: f64 = 1.2;
/// The strain scale `f_c / E` assumed when no `f_c` is given (compression
/// does not run then; the value only sizes a run that is never made).
const FC_OVER_FT_NOMINAL: f64 = 10.0;

impl Test {
    /// Every test, in the calibration's order.
    pub const ALL: [Test; 4] = [
        Test::Elastic,
        Test::Tension,
        Test::Fracture,
        Test::Compression,
    ];

    /// Its name in the outputs.
    pub fn name(self) -> &'static str {
        match self {
            Test::Elastic => "elastic",
            Test::Tension => "tension",
            Test::Fracture => "fracture",
            Test::Compression => "compression",
        }
    }

    /// The run of this test at `p` on a packing of `seed`.
    pub fn setup(self, t: &MaterialTargets, p: &Parameters, seed: u64, name: String) -> Setup {
        let side = cube_side(t);
        let transit = side / (t.youngs_modulus / t.density).sqrt();
        let ft_strain = t.tensile_strength / t.youngs_modulus;
        let fc_strain = t
            .compressive_strength
            .map_or(FC_OVER_FT_NOMINAL * ft_strain, |fc| fc / t.youngs_modulus);
        let n = t.packing.cube_elements;
        let cube = json!({"kind": "box", "size": [side, side, side], "origin": [0.0, 0.0, 0.0]});
        let (domain, elements, platens, rate, path, scale) = match self {
            Test::Elastic => (
                cube,
                n,
                PlatenSpec::Sliding,
                ELASTIC_STRAIN / (ELASTIC_TRANSITS * transit),
                json!([{"kind": "strain", "target": ELASTIC_STRAIN}]),
                ELASTIC_STRAIN,
            ),
            Test::Tension => (
                cube,
                n,
                PlatenSpec::Sliding,
                ft_strain / (TENSION_TRANSITS * transit),
                json!([{"kind": "softening", "peak_fraction": TENSION_END}]),
                ft_strain,
            ),
            Test::Fracture => (
                json!({"kind": "double_notched_prism", "width": PRISM_WIDTH * side,
                       "height": side, "thickness": side,
                       "notch_depth": NOTCH_DEPTH * side,
                       "notch_width": t.packing.element_size}),
                (PRISM_WIDTH * n as f64).round() as usize,
                PlatenSpec::Glued,
                ft_strain / (TENSION_TRANSITS * transit),
                json!([{"kind": "softening", "peak_fraction": FRACTURE_END}]),
                ft_strain,
            ),
            Test::Compression => (
                cube,
                n,
                PlatenSpec::Sliding,
                fc_strain / (COMPRESSION_TRANSITS * transit),
                json!([{"kind": "strain", "target": -COMPRESSION_LIMIT * fc_strain}]),
                fc_strain,
            ),
        };
        let specimen = SpecimenSpec {
            packing: t.packing.spec(elements, seed),
            ..serde_json::from_value(json!({"domain": domain, "packing": {"elements": elements}}))
                .expect("a calibration specimen is a valid specimen object")
        };
        let mut loading: LoadingSpec =
            serde_json::from_value(json!({"strain_rate": rate, "path": path}))
                .expect("a calibration loading is a valid loading object");
        loading.platens = platens;
        let mut sensors = Vec::new();
        if self == Test::Compression {
            sensors.push(
                serde_json::from_value(json!({"kind": "force", "name": "platen_load",
                    "set": "top", "direction": [0.0, -1.0, 0.0]}))
                .expect("a force sensor"),
            );
            loading.stop = vec![
                serde_json::from_value(
                    json!({"sensor": "platen_load", "softening": COMPRESSION_END}),
                )
                .expect("a stop rule"),
            ];
        }
        Setup {
            test: self,
            name,
            specimen,
            material: p.material(t.density),
            model: match self {
                Test::Elastic => ModelSpec::default(),
                _ => t.model.model(p.g_fi, p.eps_ei, p.alpha),
            },
            solver: SolverSpec {
                mode: t.model.solver_mode,
                damping: DampingSpec::Local { coefficient: 0.7 },
                ..SolverSpec::default()
            },
            loading,
            sensors,
            strain_increment: scale / 200.0,
        }
    }
}

/// The side of the calibration cube (m): `cube_elements^(1/3)` element sizes.
pub fn cube_side(t: &MaterialTargets) -> f64 {
    (t.packing.cube_elements as f64).cbrt() * t.packing.element_size
}

/// What one run measured.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Measure {
    /// Young modulus (Pa) and Poisson ratio.
    Elastic {
        /// Pa.
        youngs_modulus: f64,
        /// Mean of the two lateral ratios.
        poisson_ratio: f64,
    },
    /// Tensile strength (Pa).
    Tension {
        /// Pa.
        tensile_strength: f64,
    },
    /// Fracture energy (J/m^2).
    Fracture {
        /// J/m^2.
        fracture_energy: f64,
    },
    /// Compressive strength (Pa).
    Compression {
        /// Pa.
        compressive_strength: f64,
    },
}

impl Test {
    /// The test's measure from its run, or why there is none.
    pub fn measure(self, r: &Response) -> Result<Measure, String> {
        let s = &r.samples;
        if s.len() < 3 {
            return Err(format!("{} test: only {} rows", self.name(), s.len()));
        }
        match self {
            Test::Elastic => elastic(s),
            Test::Tension => {
                let (k, peak) = extreme(s, 1.0);
                if k + 1 == s.len() {
                    return Err("tension test: no peak (the stress still rose at the end)".into());
                }
                Ok(Measure::Tension {
                    tensile_strength: peak,
                })
            }
            Test::Fracture => {
                let last = s[s.len() - 1];
                let (_, peak) = extreme(s, 1.0);
                if last.stress_pa > 1.5 * FRACTURE_END * peak {
                    return Err(format!(
                        "fracture test: not separated (stress {:.3e} Pa at the end, peak {peak:.3e} Pa)",
                        last.stress_pa
                    ));
                }
                Ok(Measure::Fracture {
                    fracture_energy: last.w_damage_j / r.net_section_area,
                })
            }
            Test::Compression => {
                let (k, peak) = extreme(s, -1.0);
                let end = -s[s.len() - 1].stress_pa;
                if k + 1 == s.len() || end > 0.95 * peak {
                    return Err(format!(
                        "compression test: no peak by strain {:.3e} (stress {:.3e} Pa)",
                        s[s.len() - 1].strain,
                        -end
                    ));
                }
                Ok(Measure::Compression {
                    compressive_strength: peak,
                })
            }
        }
    }
}

/// The row and value of the largest `sign x stress`.
fn extreme(s: &[Sample], sign: f64) -> (usize, f64) {
    s.iter()
        .enumerate()
        .map(|(k, x)| (k, sign * x.stress_pa))
        .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a })
}

/// `E` and `nu` by least squares over the last 70 % of the ramp (the first
/// samples carry the start-up transient), intercepts free.
pub fn elastic(s: &[Sample]) -> Result<Measure, String> {
    let (e, nx, nz) = elastic_slopes(s)
        .ok_or_else(|| "elastic test: too few rows on the ramp, no fit".to_string())?;
    Ok(Measure::Elastic {
        youngs_modulus: e,
        poisson_ratio: 0.5 * (nx + nz),
    })
}

/// `(E, -strain_x / strain, -strain_z / strain)` of an elastic ramp to
/// [`ELASTIC_STRAIN`]: least-squares slopes over its last 70 %, intercepts
/// free (the validation's check 1 reads them too).
pub fn elastic_slopes(s: &[Sample]) -> Option<(f64, f64, f64)> {
    let pts: Vec<&Sample> = s
        .iter()
        .filter(|x| x.segment == 0 && x.strain >= 0.3 * ELASTIC_STRAIN)
        .collect();
    let slope_of =
        |f: fn(&Sample) -> f64| slope(&pts.iter().map(|x| (x.strain, f(x))).collect::<Vec<_>>());
    Some((
        slope_of(|x| x.stress_pa)?,
        -slope_of(|x| x.strain_x)?,
        -slope_of(|x| x.strain_z)?,
    ))
}

/// Least-squares slope of `y` on `x`, intercept free.
pub fn slope(pts: &[(f64, f64)]) -> Option<f64> {
    let n = pts.len() as f64;
    if pts.len() < 2 {
        return None;
    }
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
    let (sxy, sxx) = pts.iter().fold((0.0, 0.0), |a, p| {
        (a.0 + (p.0 - mx) * (p.1 - my), a.1 + (p.0 - mx) * (p.0 - mx))
    });
    (sxx > 0.0).then(|| sxy / sxx)
}
