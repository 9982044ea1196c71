//! The material file: what a user knows of their material (E, nu, f_t, G_f,
//! f_c, density), the element size the calibration is made at, and the
//! packing and model options that change the response (docs/model.md
//! section 9).

use dem_geometry::InputError;
use dem_geometry::spec::{CoordinationOver, PackingSpec, Relaxation};
use dem_solver::config::{
    AreaRatioSpec, ClosureSpec, DEFAULT_MAX_CAPPED_FRACTION, DamageSpec, Eq6MagnitudesSpec,
    ModeIIStiffnessSpec, ModelSpec, PrestressSpec, SnapBackSpec, SolverModeSpec,
};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::maps;

/// A material as its user knows it: the macroscopic properties the
/// calibration must reproduce, at one element size.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MaterialTargets {
    /// Young modulus `E` (Pa).
    pub youngs_modulus: f64,
    /// Poisson ratio `nu`.
    pub poisson_ratio: f64,
    /// Uniaxial tensile strength `f_t` (Pa).
    pub tensile_strength: f64,
    /// Fracture energy `G_f` (J/m^2).
    pub fracture_energy: f64,
    /// Uniaxial compressive strength `f_c` (Pa); absent: `alpha` keeps its
    /// default ([`DEFAULT_ALPHA`]) and `f_c` is not calibrated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compressive_strength: Option<f64>,
    /// Density (kg/m^3).
    #[serde(default = "default_density")]
    pub density: f64,
    /// The packing the calibration is made on.
    pub packing: PackingTargets,
    /// The model options that change the response (absent: the defaults).
    #[serde(default)]
    pub model: ResponseModel,
}

/// `alpha` when the material file gives no compressive strength: the
/// paper's value (Table 3).
pub const DEFAULT_ALPHA: f64 = 8.0;

fn default_density() -> f64 {
    2400.0
}

/// The packing of the calibration specimens: the element size, and the
/// statistics a case using the calibration must share.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PackingTargets {
    /// The cube root of the mean cell volume (m): lattice strength and
    /// fracture depend on the element size, so a calibration is made, and
    /// used, at one size.
    pub element_size: f64,
    /// Seed of the calibration specimens (the verification uses another).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Elements of the calibration cube (at least 1,000: ten element sizes
    /// a side); the notched specimen has 1.2 times as many.
    #[serde(default = "default_cube_elements")]
    pub cube_elements: usize,
    /// Packings of the fracture test, whose `G_f` is their mean (the
    /// dissipation of one notched specimen scatters by ~20 % between
    /// packings at 6,000 elements; docs/model.md section 9).
    #[serde(default = "default_fracture_seeds")]
    pub fracture_seeds: usize,
    /// `specimen.packing.radius_spread` of the cases.
    #[serde(default = "default_radius_spread")]
    pub radius_spread: f64,
    /// `specimen.packing.coordination` of the cases.
    #[serde(default = "default_coordination")]
    pub coordination: f64,
    /// `specimen.packing.coordination_over` of the cases.
    #[serde(default)]
    pub coordination_over: CoordinationOver,
    /// `specimen.packing.interpenetration` of the cases.
    #[serde(default)]
    pub interpenetration: f64,
    /// `specimen.packing.relaxation` of the cases.
    #[serde(default)]
    pub relaxation: Relaxation,
}

fn default_seed() -> u64 {
    1
}

/// Default `packing.cube_elements`.
pub const DEFAULT_CUBE_ELEMENTS: usize = 5000;
/// The smallest `packing.cube_elements`: ten element sizes a side.
pub const MIN_CUBE_ELEMENTS: usize = 1000;

fn default_cube_elements() -> usize {
    DEFAULT_CUBE_ELEMENTS
}

/// Default `packing.fracture_seeds`.
pub const DEFAULT_FRACTURE_SEEDS: usize = 4;

fn default_fracture_seeds() -> usize {
    DEFAULT_FRACTURE_SEEDS
}

fn default_radius_spread() -> f64 {
    PackingSpec::with_elements(1).radius_spread
}

fn default_coordination() -> f64 {
    PackingSpec::with_elements(1).coordination
}

impl PackingTargets {
    /// The case's packing of `elements` spheres with these statistics.
    pub fn spec(&self, elements: usize, seed: u64) -> PackingSpec {
        PackingSpec {
            elements,
            radius_spread: self.radius_spread,
            coordination: self.coordination,
            coordination_over: self.coordination_over,
            interpenetration: self.interpenetration,
            relaxation: self.relaxation,
            seed,
        }
    }

    /// The statistics in which `case` differs from these: (field, the
    /// calibration's value, the case's).
    pub fn differences(&self, case: &PackingSpec) -> Vec<(&'static str, String, String)> {
        let mine = self.spec(case.elements, case.seed);
        let mut d = Vec::new();
        let mut cmp = |f: &'static str, a: String, b: String| {
            if a != b {
                d.push((f, a, b));
            }
        };
        cmp(
            "radius_spread",
            fmt(mine.radius_spread),
            fmt(case.radius_spread),
        );
        cmp(
            "coordination",
            fmt(mine.coordination),
            fmt(case.coordination),
        );
        cmp(
            "coordination_over",
            format!("{:?}", mine.coordination_over),
            format!("{:?}", case.coordination_over),
        );
        cmp(
            "interpenetration",
            fmt(mine.interpenetration),
            fmt(case.interpenetration),
        );
        cmp(
            "relaxation",
            format!("{:?}", mine.relaxation),
            format!("{:?}", case.relaxation),
        );
        d
    }
}

fn fmt(v: f64) -> String {
    format!("{v}")
}

/// The model options that change the response, under which a calibration
/// is made and which a case using it must share. Absent fields take the
/// defaults of a case, except `closure` (on) and `solver_mode`
/// (quasi-static).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ResponseModel {
    /// `model.closure` (default on, `{}`; `null`: off).
    #[serde(default = "default_closure")]
    pub closure: Option<ClosureSpec>,
    /// `model.prestress` (default off).
    #[serde(default)]
    pub prestress: Option<PrestressSpec>,
    /// `model.damage.area_ratio`.
    #[serde(default)]
    pub area_ratio: AreaRatioSpec,
    /// `model.damage.mode_ii_stiffness`.
    #[serde(default)]
    pub mode_ii_stiffness: ModeIIStiffnessSpec,
    /// `model.damage.eq6_magnitudes`.
    #[serde(default)]
    pub eq6_magnitudes: Eq6MagnitudesSpec,
    /// `model.damage.snap_back`.
    #[serde(default)]
    pub snap_back: SnapBackSpec,
    /// `model.damage.max_capped_fraction`.
    #[serde(default = "default_max_capped")]
    pub max_capped_fraction: f64,
    /// `solver.mode` of the calibration runs (default quasi-static). A case
    /// may run in either mode: the two agree to well within the goals
    /// (docs/model.md section 9).
    #[serde(default = "default_solver_mode")]
    pub solver_mode: SolverModeSpec,
}

fn default_closure() -> Option<ClosureSpec> {
    Some(ClosureSpec::default())
}

fn default_max_capped() -> f64 {
    DEFAULT_MAX_CAPPED_FRACTION
}

fn default_solver_mode() -> SolverModeSpec {
    SolverModeSpec::QuasiStatic
}

impl Default for ResponseModel {
    fn default() -> Self {
        Self {
            closure: default_closure(),
            prestress: None,
            area_ratio: AreaRatioSpec::default(),
            mode_ii_stiffness: ModeIIStiffnessSpec::default(),
            eq6_magnitudes: Eq6MagnitudesSpec::default(),
            snap_back: SnapBackSpec::default(),
            max_capped_fraction: DEFAULT_MAX_CAPPED_FRACTION,
            solver_mode: default_solver_mode(),
        }
    }
}

impl ResponseModel {
    /// The damage law of `g_fi`, `eps_ei`, `alpha` with these options.
    pub fn damage(&self, g_fi: f64, eps_ei: f64, alpha: f64) -> DamageSpec {
        DamageSpec {
            area_ratio: self.area_ratio,
            mode_ii_stiffness: self.mode_ii_stiffness,
            eq6_magnitudes: self.eq6_magnitudes,
            snap_back: self.snap_back,
            max_capped_fraction: self.max_capped_fraction,
            ..DamageSpec::new(g_fi, eps_ei, alpha)
        }
    }

    /// The case's `model` with this damage law (no contacts).
    pub fn model(&self, g_fi: f64, eps_ei: f64, alpha: f64) -> ModelSpec {
        ModelSpec {
            damage: Some(self.damage(g_fi, eps_ei, alpha)),
            closure: self.closure.clone(),
            prestress: self.prestress.clone(),
            contact: None,
        }
    }

    /// The options in which a case's `model` differs from these, as JSON
    /// paths of the case (its damage law's numbers aside).
    pub fn differences(&self, case: &ModelSpec) -> Vec<String> {
        let mut d = Vec::new();
        if case.closure != self.closure {
            d.push("model.closure".to_string());
        }
        if case.prestress != self.prestress {
            d.push("model.prestress".to_string());
        }
        if let Some(c) = &case.damage {
            let mine = self.damage(c.g_fi, c.eps_ei, c.alpha);
            let fields: [(&str, bool); 5] = [
                ("area_ratio", c.area_ratio != mine.area_ratio),
                (
                    "mode_ii_stiffness",
                    c.mode_ii_stiffness != mine.mode_ii_stiffness,
                ),
                ("eq6_magnitudes", c.eq6_magnitudes != mine.eq6_magnitudes),
                ("snap_back", c.snap_back != mine.snap_back),
                (
                    "max_capped_fraction",
                    c.max_capped_fraction != mine.max_capped_fraction,
                ),
            ];
            d.extend((fields.iter().filter(|f| f.1)).map(|f| format!("model.damage.{}", f.0)));
        }
        d
    }
}

/// The five macroscopic properties: the targets, or what a calibration
/// measured.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Properties {
    /// Young modulus (Pa).
    pub youngs_modulus: f64,
    /// Poisson ratio.
    pub poisson_ratio: f64,
    /// Tensile strength (Pa).
    pub tensile_strength: f64,
    /// Fracture energy (J/m^2).
    pub fracture_energy: f64,
    /// Compressive strength (Pa), when calibrated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compressive_strength: Option<f64>,
}

/// The error of each property against its target: relative for all but the
/// Poisson ratio (absolute).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PropertyErrors {
    /// Relative error of E.
    pub youngs_modulus: f64,
    /// Absolute error of nu.
    pub poisson_ratio: f64,
    /// Relative error of f_t.
    pub tensile_strength: f64,
    /// Relative error of G_f.
    pub fracture_energy: f64,
    /// Relative error of f_c.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compressive_strength: Option<f64>,
}

/// The calibration goals (issue 33): `achieved` within these, `verified`
/// (another seed) within twice these. E, f_t, G_f, f_c relative; nu absolute.
pub const GOALS: PropertyErrors = PropertyErrors {
    youngs_modulus: 0.01,
    poisson_ratio: 0.01,
    tensile_strength: 0.02,
    fracture_energy: 0.05,
    compressive_strength: Some(0.05),
};

impl PropertyErrors {
    /// The names of the properties whose error exceeds `factor` x [`GOALS`].
    pub fn beyond(&self, factor: f64) -> Vec<&'static str> {
        let g = GOALS;
        // NaN (a failed run) is within no goal.
        let within = |e: f64, tol: f64| e.abs() <= factor * tol;
        let mut out = Vec::new();
        let pairs = [
            ("youngs_modulus", self.youngs_modulus, g.youngs_modulus),
            ("poisson_ratio", self.poisson_ratio, g.poisson_ratio),
            (
                "tensile_strength",
                self.tensile_strength,
                g.tensile_strength,
            ),
            ("fracture_energy", self.fracture_energy, g.fracture_energy),
        ];
        for (name, e, tol) in pairs {
            if !within(e, tol) {
                out.push(name);
            }
        }
        if let (Some(e), Some(tol)) = (self.compressive_strength, g.compressive_strength)
            && !within(e, tol)
        {
            out.push("compressive_strength");
        }
        out
    }
}

impl Properties {
    /// Each property's error against `target`.
    pub fn errors(&self, target: &Properties) -> PropertyErrors {
        let rel = |a: f64, b: f64| a / b - 1.0;
        PropertyErrors {
            youngs_modulus: rel(self.youngs_modulus, target.youngs_modulus),
            poisson_ratio: self.poisson_ratio - target.poisson_ratio,
            tensile_strength: rel(self.tensile_strength, target.tensile_strength),
            fracture_energy: rel(self.fracture_energy, target.fracture_energy),
            compressive_strength: target
                .compressive_strength
                .map(|t| rel(self.compressive_strength.unwrap_or(f64::NAN), t)),
        }
    }
}

impl MaterialTargets {
    /// The five targets.
    pub fn properties(&self) -> Properties {
        Properties {
            youngs_modulus: self.youngs_modulus,
            poisson_ratio: self.poisson_ratio,
            tensile_strength: self.tensile_strength,
            fracture_energy: self.fracture_energy,
            compressive_strength: self.compressive_strength,
        }
    }

    /// Parses a material file; errors carry the JSON path.
    pub fn parse(text: &str) -> Result<MaterialTargets, InputError> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let m: MaterialTargets = serde_path_to_error::deserialize(&mut *de).map_err(|e| {
            let path = e.path().to_string();
            let path = if path.is_empty() || path == "." {
                "(material)".to_string()
            } else {
                path
            };
            InputError::new(path, e.into_inner().to_string())
        })?;
        de.end()
            .map_err(|e| InputError::new("(material)", e.to_string()))?;
        Ok(m)
    }

    /// Every problem of the targets, each with its JSON path, before any
    /// run: numbers out of range and targets outside what the lattice can
    /// reach (the shipped maps of [`crate::maps`]).
    pub fn validate(&self) -> Vec<InputError> {
        let mut e = Vec::new();
        let mut positive = |path: &str, v: f64| {
            if !(v.is_finite() && v > 0.0) {
                e.push(InputError::new(
                    path,
                    format!("must be a finite number > 0, got {v}"),
                ));
            }
        };
        positive("youngs_modulus", self.youngs_modulus);
        positive("tensile_strength", self.tensile_strength);
        positive("fracture_energy", self.fracture_energy);
        positive("density", self.density);
        positive("packing.element_size", self.packing.element_size);
        if let Some(fc) = self.compressive_strength {
            positive("compressive_strength", fc);
        }
        if self.packing.cube_elements < MIN_CUBE_ELEMENTS {
            e.push(InputError::new(
                "packing.cube_elements",
                format!(
                    "at least {MIN_CUBE_ELEMENTS} (ten element sizes a side), got {}",
                    self.packing.cube_elements
                ),
            ));
        }
        if self.packing.fracture_seeds == 0 {
            e.push(InputError::new("packing.fracture_seeds", "at least 1"));
        }
        e.extend(self.reach_errors());
        e.extend(self.option_errors());
        e
    }

    /// The targets outside the shipped maps of what the lattice reaches.
    fn reach_errors(&self) -> Vec<InputError> {
        let mut e = Vec::new();
        let [lo, hi] = maps::poisson_range();
        let nu = self.poisson_ratio;
        if !(nu >= lo && nu <= hi) {
            e.push(InputError::new(
                "poisson_ratio",
                format!(
                    "{nu} is outside what the lattice reaches: {lo:.3} to {hi:.3} (r_mu from {} to {} \
                     with nu_mu {}; docs/model.md section 9)",
                    maps::R_MU_RANGE[0],
                    maps::R_MU_RANGE[1],
                    maps::NU_MU
                ),
            ));
        }
        if let Some(fc) = self.compressive_strength {
            let ratio = fc / self.tensile_strength;
            let [lo, hi] = maps::fc_over_ft_range();
            if ratio.is_finite() && !(ratio >= lo && ratio <= hi) {
                e.push(InputError::new(
                    "compressive_strength",
                    format!(
                        "f_c/f_t = {ratio:.2} is outside what the lattice reaches: {lo:.1} to {hi:.1} \
                         (alpha from {} to {}, sliding platens; docs/model.md section 9)",
                        maps::ALPHA_RANGE[0],
                        maps::ALPHA_RANGE[1]
                    ),
                ));
            }
        }
        e
    }

    /// The model options' own checks, at their paths in the material file.
    fn option_errors(&self) -> Vec<InputError> {
        let m = self.model.model(1.0, 1e-4, 1.0);
        let mut e: Vec<InputError> = m
            .validate("model")
            .into_iter()
            .map(|mut x| {
                x.path = x.path.replacen("model.damage.", "model.", 1);
                x
            })
            .collect();
        // The packing's own checks, on the calibration cube.
        let cube = crate::specimens::Test::Elastic.setup(
            self,
            &crate::Parameters {
                e_mu: 1.0,
                nu_mu: 0.3,
                r_mu: 0.5,
                eps_ei: 1e-4,
                g_fi: 1.0,
                alpha: 1.0,
            },
            self.packing.seed,
            String::new(),
        );
        e.extend(
            (cube.specimen.validate("cube").into_iter())
                .filter(|x| {
                    x.path.starts_with("cube.packing.") && x.path != "cube.packing.elements"
                })
                .map(|mut x| {
                    x.path = x.path.replacen("cube.packing.", "packing.", 1);
                    x
                }),
        );
        if self.model.prestress.is_some() && self.packing.interpenetration <= 0.0 {
            e.push(InputError::new(
                "model.prestress",
                "needs packing.interpenetration > 0 (the prestrain comes from the packing's overlaps)",
            ));
        }
        e
    }
}
