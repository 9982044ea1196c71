//! `cargo xtask soak`: memory of a long run (issue 7).
//!
//! Builds a variant of the cyclic case at 50,000 elements (quasi-static
//! solver mode by default), prepares its specimen (`dem-run prepare`, its
//! own process), then runs `dem-run run` as a child and samples the child's
//! `VmRSS`/`VmHWM` from `/proc/<pid>/status` every second until the run ends,
//! reaches `--steps` (`solver.max_steps`) or has stepped for `--max-seconds`
//! (then it is killed; `series.csv` is flushed row by row). The stepping
//! phase starts with the first row of `series.csv`. It prints the resident
//! memory at the start of stepping, its maximum, the growth and the slope
//! (least squares, MiB per hour) over the stepping phase, and PASS when the
//! growth stays within the tolerance. The samples go to `rss.csv` in the
//! work directory.

use std::fmt::Write as _;
use std::io::{Read, Seek, SeekFrom};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::json;

use crate::analysis::linfit;
use crate::bench::{provenance, update_section};
use crate::report::{Verdict, table};
use crate::runner::{Env, Runner, set};

/// `cargo xtask soak`.
#[derive(clap::Args)]
pub struct SoakArgs {
    /// Packing elements of the specimen.
    #[arg(long, default_value_t = 50_000)]
    elements: usize,
    /// The case to scale (its `specimen.packing.elements` is replaced).
    #[arg(long, default_value = "cases/cyclic_tc.json")]
    case: String,
    /// Solver mode: quasi_static (default: reaches far along the path) or explicit.
    #[arg(long, default_value = "quasi_static")]
    mode: String,
    /// Stop after this many steps (`solver.max_steps`; the run ends with exit 4).
    #[arg(long)]
    steps: Option<u64>,
    /// Kill the run after this many seconds of stepping.
    #[arg(long, default_value_t = 900.0)]
    max_seconds: f64,
    /// Sampling interval (s).
    #[arg(long, default_value_t = 1.0)]
    interval: f64,
    /// PASS when the growth over the stepping phase (max - start) is within
    /// this many MiB, or within 1 % of the start, whichever is larger.
    #[arg(long, default_value_t = 4.0)]
    tolerance_mib: f64,
    /// Write or update the "Soak" section of a Markdown report (e.g. docs/performance.md).
    #[arg(long)]
    report: Option<PathBuf>,
    /// Do not build dem-run first.
    #[arg(long)]
    no_build: bool,
}

/// One `/proc/<pid>/status` sample.
struct Sample {
    t_s: f64,
    stepping: bool,
    rss_kib: f64,
    hwm_kib: f64,
    rows: usize,
    step: u64,
}

fn status(pid: u32) -> Option<(f64, f64)> {
    let t = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let field = |name: &str| {
        t.lines()
            .find(|l| l.starts_with(name))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|v| v.parse::<f64>().ok())
    };
    Some((field("VmRSS:")?, field("VmHWM:")?))
}

/// Data rows of `series.csv` so far (newlines after the header) and the
/// step of the last complete row.
struct SeriesTail {
    path: PathBuf,
    offset: u64,
    newlines: usize,
    last: String,
    partial: String,
}

impl SeriesTail {
    fn poll(&mut self) -> (usize, u64) {
        if let Ok(mut f) = std::fs::File::open(&self.path)
            && f.seek(SeekFrom::Start(self.offset)).is_ok()
        {
            let mut buf = String::new();
            if let Ok(n) = f.read_to_string(&mut buf) {
                self.offset += n as u64;
                self.partial.push_str(&buf);
                while let Some(k) = self.partial.find('\n') {
                    let line: String = self.partial.drain(..=k).collect();
                    self.newlines += 1;
                    self.last = line.trim().to_string();
                }
            }
        }
        let step = self
            .last
            .split(',')
            .next()
            .and_then(|s| s.parse().ok())
            .unwrap_or(0);
        (self.newlines.saturating_sub(1), step)
    }
}

fn mib(kib: f64) -> f64 {
    kib / 1024.0
}

/// `cargo xtask soak`.
pub fn run(args: SoakArgs) -> Result<(), String> {
    let env = Env::locate();
    if !args.no_build {
        env.build()?;
    }
    let root = env.root.clone();
    let bin = env.bin.clone();
    let work = env
        .target
        .join("soak")
        .join(format!("{}_{}", args.elements, args.mode));
    let mut runner = Runner::new(env, work.clone())?;
    let mut case = runner.case(&args.case)?;
    set(&mut case, "specimen.packing.elements", json!(args.elements));
    set(&mut case, "solver.mode", json!(args.mode));
    set(&mut case, "output.plot", json!(false));
    if let Some(n) = args.steps {
        set(&mut case, "solver.max_steps", json!(n));
    }
    eprintln!(
        "== soak: preparing {} elements (dem-run prepare)",
        args.elements
    );
    let t = Instant::now();
    runner.prepare("run", &case)?;
    let prep_s = t.elapsed().as_secs_f64();
    let dir = work.join("run");
    let out = dir.join("out");
    let stderr = std::fs::File::create(dir.join("stderr.txt")).map_err(|e| e.to_string())?;
    eprintln!(
        "== soak: dem-run run ({} mode), sampling every {} s, at most {} s of stepping",
        args.mode, args.interval, args.max_seconds
    );
    let t0 = Instant::now();
    let mut child = Command::new(&bin)
        .arg("run")
        .arg(dir.join("case.json"))
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .stdout(Stdio::null())
        .stderr(stderr)
        .spawn()
        .map_err(|e| format!("cannot run {}: {e}", bin.display()))?;
    let pid = child.id();
    let mut tail = SeriesTail {
        path: out.join("series.csv"),
        offset: 0,
        newlines: 0,
        last: String::new(),
        partial: String::new(),
    };
    let mut samples: Vec<Sample> = Vec::new();
    let mut stepping_since: Option<f64> = None;
    let mut killed = false;
    let mut csv = String::from("t_s,phase,rss_kib,hwm_kib,series_rows,step\n");
    let status_code = loop {
        if let Some(st) = child.try_wait().map_err(|e| e.to_string())? {
            break st.code();
        }
        let t = t0.elapsed().as_secs_f64();
        let (rows, step) = tail.poll();
        if let Some((rss, hwm)) = status(pid) {
            let stepping = rows > 0;
            if stepping && stepping_since.is_none() {
                stepping_since = Some(t);
            }
            let _ = writeln!(
                csv,
                "{t:.2},{},{rss},{hwm},{rows},{step}",
                if stepping { "stepping" } else { "setup" }
            );
            if samples.len().is_multiple_of(60) {
                eprintln!(
                    "   t {t:.0} s: RSS {:.1} MiB, {rows} rows, step {step}",
                    mib(rss)
                );
            }
            samples.push(Sample {
                t_s: t,
                stepping,
                rss_kib: rss,
                hwm_kib: hwm,
                rows,
                step,
            });
        }
        if stepping_since.is_some_and(|s| t - s >= args.max_seconds) {
            let _ = child.kill();
            killed = true;
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_secs_f64(args.interval));
    };
    let csv_path = work.join("rss.csv");
    std::fs::write(&csv_path, csv).map_err(|e| format!("{}: {e}", csv_path.display()))?;
    let wall = t0.elapsed().as_secs_f64();
    let step: Vec<&Sample> = samples.iter().filter(|s| s.stepping).collect();
    let (Some(first), Some(last)) = (step.first(), step.last()) else {
        return Err(format!(
            "no stepping phase sampled (dem-run exit {status_code:?}; see {})",
            dir.join("stderr.txt").display()
        ));
    };
    let start = first.rss_kib;
    let max = step.iter().map(|s| s.rss_kib).fold(0.0, f64::max);
    let setup_max = samples
        .iter()
        .filter(|s| !s.stepping)
        .map(|s| s.rss_kib)
        .fold(0.0, f64::max);
    let pts: Vec<(f64, f64)> = step
        .iter()
        .map(|s| (s.t_s / 3600.0, mib(s.rss_kib)))
        .collect();
    let slope = linfit(&pts).map_or(f64::NAN, |f| f.0);
    // The second half alone: the steady state, past any start-up allocation.
    let half = first.t_s + 0.5 * (last.t_s - first.t_s);
    let late: Vec<(f64, f64)> = pts
        .iter()
        .copied()
        .filter(|p| p.0 * 3600.0 >= half)
        .collect();
    let slope_late = linfit(&late).map_or(f64::NAN, |f| f.0);
    let growth = max - start;
    let tol_kib = (args.tolerance_mib * 1024.0).max(0.01 * start);
    let pass = growth <= tol_kib;
    let stepped = last.t_s - first.t_s;
    let outcome = if killed {
        format!("killed after {stepped:.0} s of stepping")
    } else {
        match status_code {
            Some(0) => "completed the path".into(),
            Some(4) => "reached --steps (exit 4)".into(),
            c => format!("exit {c:?}"),
        }
    };
    // Where along the path the run got: the last row of series.csv.
    let reached = dem_run::output::read_series(&out.join("series.csv"))
        .ok()
        .and_then(|v| v.last().cloned())
        .map_or_else(
            || "?".into(),
            |r| {
                format!(
                    "segment {} of {} (0-based), gauge strain {:.3e}, stress {:.2} MPa, mean bond damage {:.3}",
                    r.segment,
                    crate::runner::get(&case, "loading.path")
                        .and_then(|p| p.as_array())
                        .map_or(0, Vec::len),
                    r.strain,
                    r.stress_pa * 1e-6,
                    r.damage_mean
                )
            },
        );
    let rows = vec![
        vec!["elements (packing)".into(), args.elements.to_string()],
        vec!["solver mode".into(), args.mode.clone()],
        vec![
            "preparation (dem-run prepare)".into(),
            format!("{prep_s:.1} s"),
        ],
        vec![
            "run".into(),
            format!(
                "{outcome}; {wall:.0} s in all, {stepped:.0} s stepping, {} steps, {} series rows",
                last.step, last.rows
            ),
        ],
        vec!["last row of series.csv".into(), reached],
        vec![
            "RSS peak before stepping (loading, scene)".into(),
            format!("{:.1} MiB", mib(setup_max)),
        ],
        vec![
            "RSS at the start of stepping".into(),
            format!("{:.1} MiB", mib(start)),
        ],
        vec![
            "RSS max over stepping".into(),
            format!("{:.1} MiB", mib(max)),
        ],
        vec![
            "RSS at the last sample".into(),
            format!("{:.1} MiB", mib(last.rss_kib)),
        ],
        vec![
            "VmHWM at the last sample".into(),
            format!("{:.1} MiB", mib(last.hwm_kib)),
        ],
        vec![
            "growth over stepping (max - start)".into(),
            format!("{:.2} MiB ({:.2} %)", mib(growth), 100.0 * growth / start),
        ],
        vec![
            "slope over stepping (least squares)".into(),
            format!("{slope:.2} MiB / h"),
        ],
        vec![
            "slope over the second half".into(),
            format!("{slope_late:.2} MiB / h"),
        ],
        vec![
            "samples".into(),
            format!("{} ({} stepping)", samples.len(), step.len()),
        ],
    ];
    let verdict = Verdict::of(pass);
    let check = format!(
        "memory flat over stepping: growth {:.2} MiB | <= {:.1} MiB (max of {} MiB and 1 % of the start) | {}",
        mib(growth),
        mib(tol_kib),
        args.tolerance_mib,
        verdict.label()
    );
    let mut command = format!(
        "cargo xtask soak --elements {} --mode {}",
        args.elements, args.mode
    );
    if let Some(n) = args.steps {
        let _ = write!(command, " --steps {n}");
    }
    let _ = write!(command, " --max-seconds {}", args.max_seconds);
    let body = format!(
        "## Soak\n\n{}\n`{}` scaled to {} elements. The specimen is prepared first (`dem-run prepare`, \
         its own process); then `dem-run run` runs as a child and `cargo xtask soak` samples its \
         `VmRSS` from `/proc/<pid>/status` every {} s. The stepping phase starts with the first row of \
         `series.csv`; the run is killed after `--max-seconds` of stepping (`series.csv` is flushed row \
         by row), or stops at `--steps` (`solver.max_steps`). Samples: `{}`.\n\n{}\n{check}\n",
        provenance(&root, &command),
        args.case,
        args.elements,
        args.interval,
        csv_path.strip_prefix(&root).unwrap_or(&csv_path).display(),
        table(&["", "measured"], &rows)
    );
    println!("\n{body}");
    if let Some(p) = &args.report {
        update_section(p, "Performance", "soak", &body)?;
        eprintln!("== report: {}", p.display());
    }
    Ok(())
}
