//! Bond-step cost of the step loop with and without contacts: elastic and
//! full DBM scenes, 1 and 2 threads, on a prepared prism of N elements
//! (prepared once, cached). The loop of `step_bench` (as it was when
//! contacts came in), with the contact options below.
//!
//! `cargo run --release -p dem-solver --example contact_bench -- [N] [steps] [cache_dir]`
//! prints one JSON line per (scene, threads) with ns per bond-step (median of
//! `STEP_BENCH_REPS` repetitions, default 5), and checks that 1 and 2 threads
//! give bit-identical states. `STEP_BENCH_ONLY=dbm:1` runs one configuration
//! (for callgrind).
//!
//! `STEP_BENCH_CONTACT=1` adds `model.contact` (defaults, friction 0.5) to
//! both scenes (named `elastic+contact`, `dbm+contact`) and reports the time
//! step, the contact pass alone and the active contacts per element at the
//! end; `STEP_BENCH_STRAIN=s` first compresses the specimen uniformly by the
//! strain `s` (e.g. 3e-3, so that unbonded neighbours press on each other
//! past the depth tolerance). `STEP_BENCH_GEOMETRY=polyhedra` uses the
//! polyhedral contacts instead of the default spheres. Without
//! `STEP_BENCH_CONTACT` the scenes are those of `step_bench`: the cost with
//! contacts off.

use std::path::{Path, PathBuf};
use std::time::Instant;

use dem_geometry::{Specimen, SpecimenSpec};
use dem_solver::Simulation;
use dem_solver::config::{
    ClosureSpec, DamageSpec, LoadingSpec, MaterialSpec, ModelSpec, SegmentSpec, SolverSpec,
};

/// The prepared prism of `n` elements, from the cache or prepared (and cached).
fn specimen(n: usize, cache: &Path) -> Specimen {
    let file = cache.join(format!("prism_{n}.dem"));
    let spec = SpecimenSpec::model_prism(n);
    let t = Instant::now();
    let specimen = match Specimen::load(&file) {
        Ok(s) if s.spec == spec => s,
        _ => {
            let s = dem_geometry::prepare(&spec).expect("prepare");
            s.save(&file).expect("save");
            s
        }
    };
    eprintln!(
        "specimen of {} elements, {} bonds in {:.2} s",
        specimen.elements.len(),
        specimen.bonds.len(),
        t.elapsed().as_secs_f64()
    );
    specimen
}

/// The scenes: elastic and DBM, with `model.contact` when `STEP_BENCH_CONTACT=1`.
fn scenes() -> Vec<(String, ModelSpec)> {
    let dbm = ModelSpec {
        damage: Some(DamageSpec {
            snap_back: dem_solver::config::SnapBackSpec::CapStrength,
            // Timings only: whatever share of the bonds is capped.
            max_capped_fraction: 1.0,
            ..DamageSpec::new(101.0, 7.18e-5, 8.0)
        }),
        closure: Some(ClosureSpec::default()),
        prestress: None,
        contact: None,
    };
    let contact = std::env::var("STEP_BENCH_CONTACT").is_ok_and(|v| v == "1");
    let mut scenes = vec![
        ("elastic".to_string(), ModelSpec::default()),
        ("dbm".into(), dbm),
    ];
    let geometry = match std::env::var("STEP_BENCH_GEOMETRY").as_deref() {
        Ok("polyhedra") => dem_solver::config::ContactGeometrySpec::Polyhedra,
        Ok("spheres") | Err(_) => dem_solver::config::ContactGeometrySpec::Spheres,
        Ok(g) => panic!("STEP_BENCH_GEOMETRY={g}: spheres or polyhedra"),
    };
    if contact {
        for (name, model) in &mut scenes {
            name.push_str("+contact");
            model.contact = Some(dem_solver::config::ContactSpec {
                geometry,
                friction_coefficient: 0.5,
                ..Default::default()
            });
        }
    }
    scenes
}

/// What the configurations share.
struct Bench {
    specimen: Specimen,
    material: MaterialSpec,
    loading: LoadingSpec,
    steps: u64,
    reps: usize,
    /// The uniform compression applied before the steps (`STEP_BENCH_STRAIN`).
    strain: f64,
    centre: glam::DVec3,
}

impl Bench {
    /// A fresh simulation of a scene, compressed by `strain`.
    fn simulation(&self, model: &ModelSpec) -> Simulation {
        let mut sim = Simulation::new(
            &self.specimen,
            &self.material,
            model,
            &SolverSpec::default(),
            &self.loading,
            &[],
        )
        .unwrap();
        if self.strain != 0.0 {
            for x in &mut sim.scene.elements.position {
                *x = self.centre + (*x - self.centre) * (1.0 - self.strain);
            }
        }
        sim
    }

    /// One (scene, threads) configuration: its line printed, its final
    /// positions returned.
    fn measure(&self, name: &str, model: &ModelSpec, threads: usize) -> Vec<glam::DVec3> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let steps = self.steps;
        let mut times = Vec::new();
        let mut last = None;
        let (mut contacts, mut dt) = (0, 0.0);
        for _ in 0..self.reps {
            let mut sim = self.simulation(model);
            // Strain the specimen first so the damage law works past onset.
            let t = pool.install(|| {
                let t = Instant::now();
                for _ in 0..steps {
                    sim.step(false).unwrap();
                }
                t.elapsed().as_secs_f64()
            });
            times.push(t);
            contacts = sim.active_contacts();
            dt = sim.dt();
            last = Some(sim.scene.elements.position.clone());
        }
        times.sort_by(f64::total_cmp);
        let median = times[self.reps / 2];
        // The passes alone, on the last state.
        let mut sim = self.simulation(model);
        let (t_bond, t_contact, t_elem) = pool.install(|| passes(&mut sim, steps));
        let (bonds, elements) = (self.specimen.bonds.len(), self.specimen.elements.len());
        let ns = median / steps as f64 / bonds as f64 * 1e9;
        println!(
            "{{\"scene\": \"{name}\", \"threads\": {threads}, \"elements\": {elements}, \"bonds\": {bonds}, \"ns_per_bond_step\": {ns:.2}, \"steps_per_s\": {:.1}, \"bond_pass_ns_per_bond\": {:.2}, \"element_pass_ns_per_element\": {:.2}, \"contact_pass_ns_per_element\": {:.2}, \"dt_s\": {dt:.4e}, \"contacts_per_element\": {:.3}}}",
            steps as f64 / median,
            t_bond / steps as f64 / bonds as f64 * 1e9,
            t_elem / steps as f64 / elements as f64 * 1e9,
            t_contact / steps as f64 / elements as f64 * 1e9,
            2.0 * contacts as f64 / elements as f64,
        );
        last.unwrap()
    }
}

/// The bond, contact and element passes alone, `steps` times each: their
/// wall times (s).
fn passes(sim: &mut Simulation, steps: u64) -> (f64, f64, f64) {
    let (mut bs, mut es) = (Vec::new(), Vec::new());
    let drive = dem_solver::pass::Drive {
        platens_active: true,
        top_velocity: 0.0,
        complete_kick: true,
    };
    let t = Instant::now();
    for _ in 0..steps {
        dem_solver::pass::bond_pass(&mut sim.scene, &mut bs);
    }
    let tb = t.elapsed().as_secs_f64();
    let t = Instant::now();
    for _ in 0..steps {
        dem_solver::contact::contact_pass(&mut sim.scene, false);
    }
    let tc = t.elapsed().as_secs_f64();
    let t = Instant::now();
    for _ in 0..steps {
        dem_solver::pass::element_pass(&mut sim.scene, drive, &mut es);
    }
    (tb, tc, t.elapsed().as_secs_f64())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).map_or(5000, |a| a.parse().expect("N"));
    let steps: u64 = args.get(2).map_or(200, |a| a.parse().expect("steps"));
    let cache = PathBuf::from(args.get(3).map_or("target/bench-specimens", |s| s.as_str()));
    std::fs::create_dir_all(&cache).unwrap();
    let specimen = specimen(n, &cache);
    let centre = specimen
        .elements
        .centroid
        .iter()
        .copied()
        .sum::<glam::DVec3>()
        / specimen.elements.len() as f64;
    let bench = Bench {
        specimen,
        material: MaterialSpec {
            density: 2400.0,
            e_mu: 182.29e9,
            nu_mu: 0.3,
            r_mu: 0.6,
            stiff_bonds: None,
        },
        loading: LoadingSpec {
            strain_rate: 0.5,
            ramp_steps: 0,
            platens: Default::default(),
            path: vec![SegmentSpec::Strain { target: 0.05 }],
            conditions: vec![],
            bodies: vec![],
            gravity: None,
            stop: vec![],
        },
        steps,
        reps: std::env::var("STEP_BENCH_REPS").map_or(5, |v| v.parse().expect("reps")),
        strain: std::env::var("STEP_BENCH_STRAIN").map_or(0.0, |v| v.parse().expect("strain")),
        centre,
    };
    let only = std::env::var("STEP_BENCH_ONLY").ok();
    let mut states = Vec::new();
    for (name, model) in scenes() {
        for threads in [1usize, 2] {
            if only
                .as_ref()
                .is_some_and(|o| *o != format!("{name}:{threads}"))
            {
                continue;
            }
            let last = bench.measure(&name, &model, threads);
            states.push((name.clone(), threads, last));
        }
    }
    if only.is_none() {
        for w in states.chunks(2) {
            assert_eq!(w[0].2, w[1].2, "{}: 1 and 2 threads differ", w[0].0);
        }
        eprintln!("1 and 2 threads: bit-identical positions");
    }
}
