//! Bond-step cost of the step loop: elastic and full DBM scenes, 1 and 2
//! threads, on a prepared prism of N elements (prepared once, cached). The
//! DBM scene is timed twice: `dbm` from the unloaded state (below onset the
//! damage law is skipped) and `dbm_loaded` from a uniform stretch of
//! 2 eps_eI along y (about a fifth of the bonds past onset, where the law
//! runs on every step; `past_onset_fraction` says how many on the last bond
//! pass, `past_onset_steps_fraction` over the timed steps), `dbm_band` from
//! a crack band between the notches (about 5 % past onset, the paper's
//! cyclic case's mean share, lying together as its fracture zone's do).
//!
//! `cargo run --release -p dem-solver --example step_bench -- [N] [steps] [cache_dir]`
//! prints JSON lines (the types of `xtask/src/step_bench_lines.rs`, which
//! `cargo xtask bench` reads): one `{"config": ...}` per (scene, threads)
//! with ns per bond-step (median of
//! `STEP_BENCH_REPS` repetitions, default 5, each on a fresh simulation,
//! taken round robin over the configurations),
//! the bond pass, the gather of the bond loads onto the elements and the
//! element pass (which includes the gather) alone (medians too; bond pass +
//! gather also its smallest and largest repetition), and checks that 1
//! and 2 threads give bit-identical states (a `{"identical": ...}` line, then
//! a panic when they differ). Each line also has the CPU time of the same
//! three (`cpu_*`, all threads of the process): on a shared machine it does
//! not count the time other processes held the cores, so with 1 thread it
//! is the load-independent cost; with 2 it includes idle workers' spinning.
//!
//! Environment:
//! * `STEP_BENCH_ONLY=dbm:1` (or a comma list `elastic:2,dbm:2`) runs only
//!   these configurations (for callgrind; the identity check needs both
//!   thread counts of a scene).
//! * `STEP_BENCH_PREPARE_ONLY=1`: prepare (or load) the specimen and stop, so
//!   a later process's peak memory is that of the stepping alone.
//! * `STEP_BENCH_FRESH=1`: prepare again even when the cache holds the specimen.
//! * `STEP_BENCH_RELAXATION=uniform_shrink`: prepare with the closed-form
//!   relaxation of the packing instead of the default dynamic one (cached
//!   as `prism_N_uniform_shrink.dem`).
//!
//! A fresh preparation writes `prism_N.prep.json` next to the cached
//! specimen (its wall time and the preparing process's peak memory); every
//! run prints it back in its `{"specimen": ...}` line, and ends with a
//! `{"memory": ...}` line: peak resident memory (`VmHWM`) of this process,
//! and the resident memory the specimen added; each configuration's line
//! has the resident memory its first simulation added (`rss_scene_kib`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use dem_geometry::{Relaxation, Specimen, SpecimenSpec};
use dem_solver::Simulation;
use dem_solver::config::{
    ClosureSpec, DamageSpec, LoadingSpec, MaterialSpec, ModelSpec, SegmentSpec, SolverSpec,
};
use glam::DVec3;

/// The lines printed, shared with `cargo xtask bench`, which reads them.
#[path = "../../../xtask/src/step_bench_lines.rs"]
mod lines;
use lines::{ConfigLine, DigestLine, Line, MemoryLine, Preparation, SpecimenLine};

/// What the repetitions of one configuration measured (s), and its last
/// state.
#[derive(Default)]
struct Samples {
    times: Vec<f64>,
    cpu_steps: Vec<f64>,
    t_bonds: Vec<f64>,
    cpu_bonds: Vec<f64>,
    t_gathers: Vec<f64>,
    cpu_gathers: Vec<f64>,
    t_elems: Vec<f64>,
    cpu_elems: Vec<f64>,
    last: Option<Vec<DVec3>>,
    rss_scene: Option<u64>,
    past_onset: f64,
    past_onset_steps: f64,
}

/// A `kB` field of `/proc/self/status` (0 where there is none).
fn status_kib(field: &str) -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with(field))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse().ok())
        })
        .unwrap_or(0)
}

/// CPU time of all threads of this process so far (s), from
/// `/proc/self/task/*/schedstat`: unlike wall time, it does not count the
/// time other processes hold the cores (the machine is shared). It counts
/// the spinning of idle rayon workers, so it is a cost measure for one
/// thread only.
fn cpu_s() -> f64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
        return f64::NAN;
    };
    tasks
        .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .sum::<f64>()
        * 1e-9
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Prints one line of the output.
fn print(line: &Line) {
    println!(
        "{}",
        serde_json::to_string(line).expect("a line serialises")
    );
}

/// The specimen of `n` elements: from the cache, or prepared (and cached,
/// with its preparation record); its line.
fn specimen(n: usize, cache: &Path, fresh: bool) -> (Specimen, SpecimenLine) {
    let mut spec = SpecimenSpec::model_prism(n);
    // `STEP_BENCH_RELAXATION=uniform_shrink`: the closed-form relaxation
    // instead of the default dynamic one (much cheaper at large N).
    let tag = match std::env::var("STEP_BENCH_RELAXATION").as_deref() {
        Ok("uniform_shrink") => {
            spec.packing.relaxation = Relaxation::UniformShrink;
            "_uniform_shrink"
        }
        Ok("dynamic") | Err(_) => "",
        Ok(other) => panic!("STEP_BENCH_RELAXATION={other}: dynamic or uniform_shrink"),
    };
    let file = cache.join(format!("prism_{n}{tag}.dem"));
    let sidecar = cache.join(format!("prism_{n}{tag}.prep.json"));
    let t = Instant::now();
    let cached = if fresh {
        None
    } else {
        Specimen::load(&file).ok().filter(|s| s.spec == spec)
    };
    let (specimen, source) = match cached {
        Some(s) => (s, "cache"),
        None => {
            let (s, stages) =
                dem_geometry::prepare_timed(&spec, std::path::Path::new(".")).expect("prepare");
            let prep_s = t.elapsed().as_secs_f64();
            s.save(&file).expect("save");
            let now = SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .map_or(0, |d| d.as_secs());
            let record = Preparation {
                prep_s,
                packing_s: Some(stages.packing),
                tessellation_s: Some(stages.tessellation),
                bonds_s: Some(stages.bonds),
                relaxation: Some(format!("{:?}", spec.packing.relaxation)),
                prep_peak_kib: Some(status_kib("VmHWM:")),
                threads: Some(rayon::current_num_threads()),
                unix_time: Some(now),
            };
            let text = serde_json::to_string(&record).expect("a record serialises");
            std::fs::write(&sidecar, format!("{text}\n")).expect("write the preparation record");
            (s, "prepared")
        }
    };
    let load_s = t.elapsed().as_secs_f64();
    let preparation = std::fs::read_to_string(&sidecar)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let line = SpecimenLine {
        elements: specimen.elements.len(),
        bonds: specimen.bonds.len(),
        source: source.into(),
        load_s,
        preparation,
    };
    (specimen, line)
}

/// One scene of the bench: its name, models, stretch along y before the
/// steps and, for a crack band, the band's share of the height.
type Scene = (&'static str, ModelSpec, f64, Option<f64>);

/// The four scenes.
fn scenes() -> [Scene; 4] {
    let dbm = ModelSpec {
        damage: Some(DamageSpec {
            snap_back: dem_solver::config::SnapBackSpec::CapStrength,
            // Timings only: whatever share of the bonds is capped.
            max_capped_fraction: 1.0,
            ..DamageSpec::new(101.0, 7.18e-5, 8.0)
        }),
        closure: Some(ClosureSpec::default()),
        ..ModelSpec::default()
    };
    // `dbm_loaded`: the DBM scene stretched along y by PRESTRETCH x eps_eI
    // before the steps, so that the bonds along y are past onset (about a
    // fifth of all: `past_onset_fraction`, counted on the last bond pass)
    // and every step evaluates the damage law for them (and the closure
    // where lips touch): every stage of the DBM pass runs. `dbm` steps the
    // unloaded specimen, where the law is skipped inside the eq. 3 ellipse.
    const PRESTRETCH: f64 = 2.0;
    // `dbm_band`: a crack band instead, the stretch BAND_STRAIN x eps_eI
    // over the middle BAND_WIDTH of the height only (between the notches,
    // where the paper's case cracks; the rest moves rigidly), so that about
    // 5 % of the bonds are past onset, the cyclic case's mean share
    // (`cargo xtask bench --cyclic`: 4.9-5.8 %), and they lie together, as
    // its fracture zone's do. The two numbers were tuned at 50k: 5.0 % on
    // the last pass, 6.1 % over 64 steps.
    const BAND_STRAIN: f64 = 3.5;
    const BAND_WIDTH: f64 = 0.2;
    [
        ("elastic", ModelSpec::default(), 0.0, None),
        ("dbm", dbm.clone(), 0.0, None),
        ("dbm_loaded", dbm.clone(), PRESTRETCH * 7.18e-5, None),
        ("dbm_band", dbm, BAND_STRAIN * 7.18e-5, Some(BAND_WIDTH)),
    ]
}

/// What the configurations share: the specimen, the material, the loading
/// and the steps per repetition.
struct Bench<'a> {
    specimen: &'a Specimen,
    material: MaterialSpec,
    loading: LoadingSpec,
    steps: u64,
}

/// One configuration: its scene, thread count, pool and what its
/// repetitions measured.
struct Config<'a> {
    scene: &'a Scene,
    threads: usize,
    pool: &'a rayon::ThreadPool,
    acc: Samples,
}

impl Bench<'_> {
    /// A fresh simulation of a scene, stretched as the scene says.
    fn simulation(&self, (_, model, stretch, band): &Scene) -> Simulation {
        let mut sim = Simulation::new(
            self.specimen,
            &self.material,
            model,
            &SolverSpec::default(),
            &self.loading,
            &[],
        )
        .unwrap();
        if *stretch > 0.0 {
            let p = &mut sim.scene.elements.position;
            let (lo, hi) = p
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
                    (l.min(x.y), h.max(x.y))
                });
            let mid = 0.5 * (lo + hi);
            // Half the band's width (a uniform stretch: no bound).
            let half = band.map_or(f64::INFINITY, |w| 0.5 * w * (hi - lo));
            for x in p.iter_mut() {
                x.y += *stretch * (x.y - mid).clamp(-half, half);
            }
        }
        sim
    }

    /// One repetition of a configuration: whole steps, then the passes
    /// alone on the state they reached.
    fn repetition(&self, c: &mut Config) {
        let before = status_kib("VmRSS:");
        let mut sim = self.simulation(c.scene);
        let acc = &mut c.acc;
        if acc.rss_scene.is_none() {
            acc.rss_scene = Some(status_kib("VmRSS:").saturating_sub(before));
        }
        // Warm-up: 20 ms of gathers (which change no state) wake the
        // pool's workers, asleep while the other pool ran; without it
        // the first configuration after a switch of pools ran up to
        // 1.4x slower.
        let n = sim.scene.elements.len();
        let (mut f, mut tq) = (vec![DVec3::ZERO; n], vec![DVec3::ZERO; n]);
        c.pool.install(|| {
            let t = Instant::now();
            while t.elapsed().as_secs_f64() < 0.02 {
                dem_solver::pass::gather_loads(&sim.scene, &mut f, &mut tq);
            }
        });
        let steps = self.steps;
        let cpu = cpu_s();
        let before_steps = sim.past_onset_bond_steps();
        let t = c.pool.install(|| {
            let t = Instant::now();
            for _ in 0..steps {
                sim.step(false).unwrap();
            }
            t.elapsed().as_secs_f64()
        });
        acc.past_onset_steps = (sim.past_onset_bond_steps() - before_steps) as f64
            / (steps as f64 * sim.scene.bonds.constant.len() as f64);
        acc.times.push(t);
        acc.cpu_steps.push(cpu_s() - cpu);
        acc.last = Some(sim.scene.elements.position.clone());
        c.pool
            .install(|| passes(&mut sim, steps, acc, (&mut f, &mut tq)));
    }

    /// The line of a measured configuration.
    fn line(&self, c: &Config) -> ConfigLine {
        let (steps, acc) = (self.steps, &c.acc);
        let bonds = self.specimen.bonds.len();
        let elements = self.specimen.elements.len();
        let ns_per_bond = |t: f64| t / steps as f64 / bonds as f64 * 1e9;
        let per_bond = |t: &[f64]| ns_per_bond(median(t.to_vec()));
        let per_element = |t: &[f64]| median(t.to_vec()) / steps as f64 / elements as f64 * 1e9;
        // The range over the repetitions of bond pass + gather (each
        // repetition's sum): how far one run's median can be trusted here.
        let sums: Vec<f64> = (acc.t_bonds.iter().zip(&acc.t_gathers))
            .map(|(b, g)| b + g)
            .collect();
        let (lo, hi) = sums
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
        ConfigLine {
            scene: c.scene.0.into(),
            threads: c.threads,
            elements,
            bonds,
            steps,
            reps: acc.times.len(),
            ns_per_bond_step: per_bond(&acc.times),
            steps_per_s: steps as f64 / median(acc.times.clone()),
            bond_pass_ns_per_bond: per_bond(&acc.t_bonds),
            element_pass_ns_per_element: per_element(&acc.t_elems),
            rss_scene_kib: acc.rss_scene.unwrap_or(0),
            cpu_ns_per_bond_step: per_bond(&acc.cpu_steps),
            cpu_bond_pass_ns_per_bond: per_bond(&acc.cpu_bonds),
            cpu_element_pass_ns_per_element: per_element(&acc.cpu_elems),
            gather_ns_per_bond: per_bond(&acc.t_gathers),
            cpu_gather_ns_per_bond: per_bond(&acc.cpu_gathers),
            past_onset_fraction: acc.past_onset,
            past_onset_steps_fraction: acc.past_onset_steps,
            bond_gather_ns_min: ns_per_bond(lo),
            bond_gather_ns_max: ns_per_bond(hi),
        }
    }
}

/// The bond pass, the gather and the element pass alone, `steps` times
/// each, on the state the steps reached.
fn passes(
    sim: &mut Simulation,
    steps: u64,
    acc: &mut Samples,
    (f, tq): (&mut [DVec3], &mut [DVec3]),
) {
    let (mut bs, mut es) = (Vec::new(), Vec::new());
    let drive = dem_solver::pass::Drive {
        platens_active: true,
        top_velocity: 0.0,
        complete_kick: true,
    };
    let (t, c) = (Instant::now(), cpu_s());
    for _ in 0..steps {
        dem_solver::pass::bond_pass(&mut sim.scene, &mut bs);
    }
    acc.t_bonds.push(t.elapsed().as_secs_f64());
    acc.cpu_bonds.push(cpu_s() - c);
    acc.past_onset = dem_solver::pass::sum_bond_stats(&bs).past_onset as f64
        / sim.scene.bonds.constant.len() as f64;
    let (t, c) = (Instant::now(), cpu_s());
    for _ in 0..steps {
        dem_solver::pass::gather_loads(&sim.scene, f, tq);
    }
    acc.t_gathers.push(t.elapsed().as_secs_f64());
    acc.cpu_gathers.push(cpu_s() - c);
    std::hint::black_box((&f, &tq));
    let (t, c) = (Instant::now(), cpu_s());
    for _ in 0..steps {
        dem_solver::pass::element_pass(&mut sim.scene, drive, &mut es);
    }
    acc.t_elems.push(t.elapsed().as_secs_f64());
    acc.cpu_elems.push(cpu_s() - c);
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).map_or(5000, |a| a.parse().expect("N"));
    let steps: u64 = args.get(2).map_or(200, |a| a.parse().expect("steps"));
    let cache = PathBuf::from(args.get(3).map_or("target/bench-specimens", |s| s.as_str()));
    std::fs::create_dir_all(&cache).unwrap();
    let fresh = std::env::var_os("STEP_BENCH_FRESH").is_some_and(|v| v == "1");
    let rss_start = status_kib("VmRSS:");
    let (specimen, line) = specimen(n, &cache, fresh);
    let rss_specimen = status_kib("VmRSS:");
    eprintln!(
        "specimen of {} elements, {} bonds in {:.2} s ({})",
        line.elements, line.bonds, line.load_s, line.source
    );
    print(&Line::Specimen(line));
    if std::env::var_os("STEP_BENCH_PREPARE_ONLY").is_some_and(|v| v == "1") {
        return;
    }
    let bench = Bench {
        specimen: &specimen,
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
    };
    let reps: usize = std::env::var("STEP_BENCH_REPS").map_or(5, |v| v.parse().expect("reps"));
    let only: Option<Vec<String>> = std::env::var("STEP_BENCH_ONLY")
        .ok()
        .map(|o| o.split(',').map(|s| s.trim().to_string()).collect());
    let scenes = scenes();
    // One pool per thread count, shared by the scenes: with a pool per
    // configuration, each 2-thread configuration of the round robin ran
    // up to 1.5x slower (5k, whole step), a cost of switching pools that
    // this and the warm-up remove.
    let pools = [1usize, 2].map(|n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
    });
    // The configurations, thread count first.
    let mut configs = Vec::new();
    for (pool, threads) in pools.iter().zip([1usize, 2]) {
        for scene in &scenes {
            if only
                .as_ref()
                .is_some_and(|o| !o.contains(&format!("{}:{threads}", scene.0)))
            {
                continue;
            }
            configs.push(Config {
                scene,
                threads,
                pool,
                acc: Samples::default(),
            });
        }
    }
    // Round robin: repetition r of every configuration before repetition
    // r + 1 of any, so that a burst of load on the shared machine falls on
    // all configurations alike rather than on one (the ratios between
    // them, speed-ups and DBM / elastic, are taken from the same minutes).
    for _ in 0..reps {
        for c in configs.iter_mut() {
            bench.repetition(c);
        }
    }
    let identical = report(&bench, &scenes, configs);
    print(&Line::Memory(MemoryLine {
        vmhwm_kib: status_kib("VmHWM:"),
        rss_start_kib: rss_start,
        rss_specimen_kib: rss_specimen.saturating_sub(rss_start),
    }));
    for (name, same) in &identical {
        assert!(same, "{name}: 1 and 2 threads differ");
    }
    if !identical.is_empty() {
        eprintln!("1 and 2 threads: bit-identical positions");
    }
}

/// Prints the configurations' lines scene by scene, their digests and the
/// 1-vs-2-thread identity, which it returns.
fn report(bench: &Bench, scenes: &[Scene], mut configs: Vec<Config>) -> BTreeMap<String, bool> {
    // Printed scene by scene, as before the round robin.
    let scene_index = |name: &str| scenes.iter().position(|s| s.0 == name);
    configs.sort_by_key(|c| (scene_index(c.scene.0), c.threads));
    let mut states = Vec::new();
    for c in &configs {
        print(&Line::Config(bench.line(c)));
        let last = c.acc.last.clone().unwrap();
        // Digest of the final positions (FNV-1a over their bits): compares
        // builds, where the identity check below compares thread counts.
        let digest = last
            .iter()
            .flat_map(|p| p.to_array())
            .fold(0xcbf2_9ce4_8422_2325u64, |h, x| {
                (h ^ x.to_bits()).wrapping_mul(0x0100_0000_01b3)
            });
        print(&Line::Digest(DigestLine {
            scene: c.scene.0.into(),
            threads: c.threads,
            positions: format!("{digest:016x}"),
        }));
        states.push((c.scene.0, c.threads, last));
    }
    let mut identical = BTreeMap::new();
    for (name, ..) in scenes {
        let s: Vec<_> = states.iter().filter(|s| s.0 == *name).collect();
        if let [a, b] = s[..] {
            identical.insert(name.to_string(), a.2 == b.2);
        }
    }
    print(&Line::Identical(identical.clone()));
    identical
}
