//! Drives the `dem-run` binary: writes case variants (edits of the shipped
//! cases as JSON values) under a work directory, runs them (one at a time, or
//! independent ones side by side with [`Runner::run_side_by_side`]) and reads
//! `summary.json` and `series.csv` back.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use dem_solver::Sample;
use serde_json::Value;

/// Where things are.
pub struct Env {
    /// The workspace root.
    pub root: PathBuf,
    /// Cargo's target directory (honours `CARGO_TARGET_DIR`).
    pub target: PathBuf,
    /// The `dem-run` binary.
    pub bin: PathBuf,
}

impl Env {
    /// Locates the workspace and the target directory.
    pub fn locate() -> Env {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"))
            .parent()
            .expect("xtask/ sits in the workspace root")
            .to_path_buf();
        let target = match std::env::var_os("CARGO_TARGET_DIR") {
            Some(t) if !t.is_empty() => {
                let t = PathBuf::from(t);
                if t.is_absolute() { t } else { root.join(t) }
            }
            _ => root.join("target"),
        };
        let bin = target
            .join("release")
            .join(format!("dem-run{}", std::env::consts::EXE_SUFFIX));
        Env { root, target, bin }
    }

    /// `cargo build --release -p dem-run -p xtask --bin dem-run`: with
    /// xtask in the selection, features unify as for `cargo xtask` itself
    /// (its feature pins, xtask/Cargo.toml), so the libraries built for
    /// xtask serve `dem-run` too.
    pub fn build(&self) -> Result<(), String> {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let args = [
            "build",
            "--release",
            "-p",
            "dem-run",
            "-p",
            "xtask",
            "--bin",
            "dem-run",
        ];
        eprintln!("== building dem-run (cargo {})", args.join(" "));
        let status = Command::new(cargo)
            .args(args)
            .current_dir(&self.root)
            .status()
            .map_err(|e| format!("cannot run cargo: {e}"))?;
        if !status.success() {
            return Err(format!("cargo {} failed: {status}", args.join(" ")));
        }
        if !self.bin.exists() {
            return Err(format!("{} not found after the build", self.bin.display()));
        }
        Ok(())
    }
}

/// Reads a field by dotted path (`"solver.time_step_safety"`).
pub fn get<'a>(v: &'a Value, path: &str) -> Option<&'a Value> {
    path.split('.')
        .try_fold(v, |v, k| match (v, k.parse::<usize>()) {
            (Value::Array(a), Ok(i)) => a.get(i),
            _ => v.get(k),
        })
}

/// Sets a field by dotted path, creating the objects on the way.
pub fn set(v: &mut Value, path: &str, value: Value) {
    let mut cur = v;
    let keys: Vec<&str> = path.split('.').collect();
    for k in &keys[..keys.len() - 1] {
        if !cur.get(*k).is_some_and(Value::is_object) {
            cur[*k] = Value::Object(Default::default());
        }
        cur = &mut cur[*k];
    }
    cur[keys[keys.len() - 1]] = value;
}

/// Removes a field by dotted path (no-op when absent).
pub fn remove(v: &mut Value, path: &str) {
    let (parent, key) = match path.rsplit_once('.') {
        Some((p, k)) => (get_mut(v, p), k),
        None => (Some(v), path),
    };
    if let Some(Value::Object(m)) = parent {
        m.remove(key);
    }
}

fn get_mut<'a>(v: &'a mut Value, path: &str) -> Option<&'a mut Value> {
    path.split('.').try_fold(v, |v, k| v.get_mut(k))
}

/// A number by dotted path (NaN when absent or not a number).
pub fn num(v: &Value, path: &str) -> f64 {
    get(v, path).and_then(Value::as_f64).unwrap_or(f64::NAN)
}

/// FNV-1a 64: a stable key for a specimen description.
fn fnv(text: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// One finished `dem-run run`.
#[derive(Clone)]
pub struct Run {
    /// Exit code (-1: killed by a signal).
    pub code: i32,
    /// What it printed on stderr.
    pub stderr: String,
    /// `summary.json`, when written.
    pub summary: Option<Value>,
    /// `series.csv`, when written.
    pub series: Vec<Sample>,
    /// Wall time of the process seen from here (s).
    pub wall_s: f64,
    /// Notes on what the runner changed (e.g. a snap-back fallback).
    pub notes: Vec<String>,
    /// The case as run.
    pub case: Value,
    /// The output directory of the run.
    pub out: PathBuf,
}

impl Run {
    /// Exit 0 with a summary.
    pub fn ok(&self) -> bool {
        self.code == 0 && self.summary.is_some() && !self.series.is_empty()
    }

    /// A summary number (NaN when absent).
    pub fn s(&self, key: &str) -> f64 {
        self.summary.as_ref().map_or(f64::NAN, |v| num(v, key))
    }

    /// `runtime_s` of the summary, else the process wall time.
    pub fn runtime(&self) -> f64 {
        let r = self.s("runtime_s");
        if r.is_finite() { r } else { self.wall_s }
    }

    /// The first problem dem-run reported (for refusals and failures).
    pub fn first_error(&self) -> String {
        let lines: Vec<&str> = self
            .stderr
            .lines()
            .filter(|l| !l.trim().is_empty())
            .collect();
        if let Some(p) = lines.iter().find(|l| l.starts_with("  ")) {
            return p.trim().to_string();
        }
        lines
            .iter()
            .find(|l| l.starts_with("error"))
            .or(lines.first())
            .map_or_else(|| "(nothing on stderr)".into(), |l| l.trim().to_string())
    }

    /// Short description of the outcome.
    pub fn outcome(&self) -> String {
        match self.code {
            0 => "completed".into(),
            2 => format!("refused: {}", self.first_error()),
            3 => format!("unstable: {}", self.first_error()),
            4 => "step limit".into(),
            c => format!("exit {c}: {}", self.first_error()),
        }
    }
}

/// A record of every run, for the report's appendix.
pub struct RunRecord {
    /// Work sub-directory.
    pub name: String,
    /// Exit code.
    pub code: i32,
    /// Elements.
    pub elements: f64,
    /// Steps (loading).
    pub steps: f64,
    /// Whole command (s).
    pub runtime_s: f64,
    /// Step loop (s).
    pub step_loop_s: f64,
    /// Threads of the run's pool.
    pub threads: f64,
}

/// Runs cases under `work`: one at a time, or side by side.
pub struct Runner {
    /// The binary and the workspace.
    pub env: Env,
    /// Work directory of this validation.
    pub work: PathBuf,
    /// Prepared specimens, shared by the runs.
    pub specimens: PathBuf,
    /// Every run so far.
    pub records: Vec<RunRecord>,
    /// Cache of runs by name (a check may reuse another's run).
    cache: BTreeMap<String, Run>,
}

impl Runner {
    /// A fresh work directory (removed and recreated).
    pub fn new(env: Env, work: PathBuf) -> Result<Runner, String> {
        if work.exists() {
            std::fs::remove_dir_all(&work)
                .map_err(|e| format!("cannot clear {}: {e}", work.display()))?;
        }
        let specimens = work.join("specimens");
        std::fs::create_dir_all(&specimens)
            .map_err(|e| format!("cannot create {}: {e}", specimens.display()))?;
        Ok(Runner {
            env,
            work,
            specimens,
            records: Vec::new(),
            cache: BTreeMap::new(),
        })
    }

    /// A shipped case (`cases/...`) as a JSON value.
    pub fn case(&self, rel: &str) -> Result<Value, String> {
        let p = self.env.root.join(rel);
        let text =
            std::fs::read_to_string(&p).map_err(|e| format!("cannot read {}: {e}", p.display()))?;
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))
    }

    fn specimen_path(&self, case: &Value) -> PathBuf {
        let spec = case
            .get("specimen")
            .map(Value::to_string)
            .unwrap_or_default();
        self.specimens.join(format!("{:016x}.specimen", fnv(&spec)))
    }

    fn write_case(&self, name: &str, case: &Value) -> Result<(PathBuf, Value), String> {
        let dir = self.work.join(name);
        if dir.exists() {
            std::fs::remove_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        }
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let mut case = case.clone();
        // Absolute: Path::join keeps it as is, so every variant shares one file.
        let file = self.specimen_path(&case).display().to_string();
        set(&mut case, "specimen_file", Value::String(file));
        let path = dir.join("case.json");
        let text = serde_json::to_string_pretty(&case).expect("a JSON value serialises");
        std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))?;
        Ok((dir, case))
    }

    /// `dem-run prepare`: the specimen files (bonds.csv, specimen.json) of a
    /// case, written into `<work>/<name>/prep`; also stores the shared
    /// specimen file. Returns that directory.
    pub fn prepare(&mut self, name: &str, case: &Value) -> Result<PathBuf, String> {
        let (dir, _) = self.write_case(name, case)?;
        let out = dir.join("prep");
        let o = Command::new(&self.env.bin)
            .arg("prepare")
            .arg(dir.join("case.json"))
            .arg("--out")
            .arg(&out)
            .output()
            .map_err(|e| format!("cannot run {}: {e}", self.env.bin.display()))?;
        if !o.status.success() {
            return Err(format!(
                "dem-run prepare {name}: {}",
                String::from_utf8_lossy(&o.stderr).trim()
            ));
        }
        Ok(out)
    }

    /// Runs a case (cached by name: a second call with the same name and
    /// case returns the first result).
    pub fn run(&mut self, name: &str, case: &Value) -> Run {
        if let Some(r) = self.cached(name, case) {
            return r.clone();
        }
        let mut r = self.run_once(name, case);
        if r.code == 2 && r.stderr.contains("specimen_file") {
            // A stale specimen file (another format or description): prepare again.
            let _ = std::fs::remove_file(self.specimen_path(case));
            r = self.run_once(name, case);
        }
        self.cache.insert(name.to_string(), r.clone());
        r
    }

    /// Like [`Runner::run`]; when the case is refused because some bond's law
    /// would snap back, runs it again with `snap_back: cap_strength` and says so.
    pub fn run_or_cap(&mut self, name: &str, case: &Value) -> Run {
        let r = self.run(name, case);
        if r.code == 2 && r.stderr.contains("invalid law") {
            let mut c = case.clone();
            set(
                &mut c,
                "model.damage.snap_back",
                Value::String("cap_strength".into()),
            );
            // Capping on purpose: as many bonds as the law needs.
            set(&mut c, "model.damage.max_capped_fraction", Value::from(1.0));
            let mut r2 = self.run(&format!("{name}_cap"), &c);
            r2.notes.push(format!(
                "refused with `snap_back: refuse` ({}); run with `cap_strength` ({} bonds capped)",
                r.first_error(),
                r2.s("capped_bonds")
            ));
            return r2;
        }
        r
    }

    /// Runs independent cases at once, as many side by side as there are
    /// cores, each `dem-run` on one thread (`--threads 1`: results do not
    /// depend on it), and caches them for the checks' [`Runner::run`] and
    /// [`Runner::run_or_cap`] calls. A 500-element run gains at most ~1.3x
    /// from a second thread of its own (none when the machine is loaded,
    /// docs/performance.md); two runs side by side gain ~2x. Their run times
    /// are then those of a 1-thread run beside another: the sweep, whose
    /// tables are about run time, runs its cases one at a time.
    pub fn run_side_by_side(&mut self, jobs: &[(String, Value)]) {
        let todo: Vec<&(String, Value)> = jobs
            .iter()
            .filter(|(name, case)| self.cached(name, case).is_none())
            .collect();
        let slots = std::thread::available_parallelism().map_or(1, |n| n.get());
        if todo.len() < 2 || slots < 2 {
            return; // The checks' own calls run them.
        }
        // One specimen file per description: prepare each missing one first,
        // so that runs side by side do not all pack the same specimen.
        let mut seen = Vec::new();
        for (name, case) in &todo {
            let path = self.specimen_path(case);
            if !path.exists() && !seen.contains(&path) {
                // A failure shows again in the run itself, with its message.
                let _ = self.prepare(name, case);
                seen.push(path);
            }
        }
        let next = AtomicUsize::new(0);
        let done: Mutex<Vec<(usize, Run)>> = Mutex::new(Vec::new());
        let this = &*self;
        std::thread::scope(|scope| {
            for _ in 0..slots.min(todo.len()) {
                scope.spawn(|| {
                    loop {
                        let k = next.fetch_add(1, Ordering::Relaxed);
                        let Some((name, case)) = todo.get(k) else {
                            break;
                        };
                        let r = this.launch(name, case, Some(1));
                        done.lock().expect("no panic while held").push((k, r));
                    }
                });
            }
        });
        let mut done = done.into_inner().expect("no panic while held");
        done.sort_by_key(|(k, _)| *k);
        for (k, r) in done {
            let name = &todo[k].0;
            self.record(name, &r);
            // A stale specimen file: left to the checks' own call, which
            // prepares again.
            if !(r.code == 2 && r.stderr.contains("specimen_file")) {
                self.cache.insert(name.clone(), r);
            }
        }
    }

    fn cached(&self, name: &str, case: &Value) -> Option<&Run> {
        self.cache.get(name).filter(|r| {
            r.case.get("specimen") == case.get("specimen")
                && strip_file(&r.case) == strip_file(case)
        })
    }

    fn run_once(&mut self, name: &str, case: &Value) -> Run {
        let r = self.launch(name, case, None);
        self.record(name, &r);
        r
    }

    /// One `dem-run run` (with `--threads` when given); touches only the
    /// run's own directory and the shared specimen file.
    fn launch(&self, name: &str, case: &Value, threads: Option<usize>) -> Run {
        let (dir, case) = match self.write_case(name, case) {
            Ok(x) => x,
            Err(e) => {
                return Run {
                    code: 1,
                    stderr: e,
                    summary: None,
                    series: Vec::new(),
                    wall_s: 0.0,
                    notes: Vec::new(),
                    case: case.clone(),
                    out: PathBuf::new(),
                };
            }
        };
        let out = dir.join("out");
        let t = Instant::now();
        let mut cmd = Command::new(&self.env.bin);
        cmd.arg("run")
            .arg(dir.join("case.json"))
            .arg("--out")
            .arg(&out)
            .arg("--quiet");
        if let Some(n) = threads {
            cmd.arg("--threads").arg(n.to_string());
        }
        let o = cmd.output();
        let wall_s = t.elapsed().as_secs_f64();
        let (code, stderr) = match o {
            Ok(o) => (
                o.status.code().unwrap_or(-1),
                String::from_utf8_lossy(&o.stderr).into_owned(),
            ),
            Err(e) => (1, format!("cannot run {}: {e}", self.env.bin.display())),
        };
        let summary = std::fs::read_to_string(out.join("summary.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<Value>(&t).ok());
        let (series, series_error) = match dem_run::output::read_series(&out.join("series.csv")) {
            Ok(s) => (s, None),
            Err(e) => (
                Vec::new(),
                out.join("series.csv").exists().then(|| e.to_string()),
            ),
        };
        Run {
            code,
            stderr,
            summary,
            series,
            wall_s,
            notes: series_error.into_iter().collect(),
            case,
            out,
        }
    }

    /// Prints a finished run's line and keeps its record.
    fn record(&mut self, name: &str, r: &Run) {
        let code = r.code;
        let wall_s = r.wall_s;
        if let Some(n) = r.notes.first() {
            eprintln!("   warning: {n}");
        }
        eprintln!(
            "   run {name}: {} in {:.1} s{}",
            if code == 0 {
                "completed".to_string()
            } else {
                r.outcome()
            },
            wall_s,
            if r.ok() {
                format!(
                    " ({} elements, {} steps, peak {:.3} MPa, {} thread{})",
                    r.s("n_elements"),
                    r.s("steps"),
                    r.s("peak_stress_pa") * 1e-6,
                    r.s("threads"),
                    if r.s("threads") == 1.0 { "" } else { "s" }
                )
            } else {
                String::new()
            }
        );
        self.records.push(RunRecord {
            name: name.into(),
            code,
            elements: r.s("n_elements"),
            steps: r.s("steps"),
            runtime_s: r.runtime(),
            step_loop_s: r.s("step_loop_s"),
            threads: r.s("threads"),
        });
    }
}

fn strip_file(v: &Value) -> Value {
    let mut v = v.clone();
    remove(&mut v, "specimen_file");
    v
}

/// A bond of `bonds.csv` (dem-run prepare).
pub struct Bond {
    /// Rest length (m).
    pub l0: f64,
    /// Beam section (m^2).
    pub a_beam: f64,
    /// Shared facet (m^2).
    pub a_vorono: f64,
}

/// Reads `bonds.csv` of a prepared specimen.
pub fn read_bonds(dir: &Path) -> Result<Vec<Bond>, String> {
    let p = dir.join("bonds.csv");
    let text = std::fs::read_to_string(&p).map_err(|e| format!("{}: {e}", p.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| format!("{}: no column {name}", p.display()))
    };
    let (cl, cb, cv) = (col("l0")?, col("a_beam")?, col("a_vorono")?);
    let mut out = Vec::new();
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let n = |i: usize| {
            f.get(i)
                .and_then(|s| s.parse::<f64>().ok())
                .unwrap_or(f64::NAN)
        };
        out.push(Bond {
            l0: n(cl),
            a_beam: n(cb),
            a_vorono: n(cv),
        });
    }
    Ok(out)
}
