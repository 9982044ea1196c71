//! Times the stages of `prepare` (packing, tessellation, bonds) for the
//! double-notched prism of docs/model.md section 8 with N spheres, and `voro++ -r` on the
//! same points when it is on the PATH.
//!
//! ```text
//! cargo run --release -p dem-geometry --example prepare_bench -- 5000 [interpenetration] [seed] [out_dir]
//! ```
//!
//! Prints one line per stage and a JSON line (`bench: {...}`) for scripts.
//! With `out_dir`, also writes the specimen files there (density 2400, r_mu 0.6).

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use dem_geometry::{SpecimenSpec, prepare_timed};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(5000);
    let interpenetration: f64 = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(0.0);
    let seed: u64 = args.get(3).map(|s| s.parse()).transpose()?.unwrap_or(0);
    let out: Option<PathBuf> = args.get(4).map(PathBuf::from);
    let mut spec = SpecimenSpec::model_prism(n);
    spec.packing.interpenetration = interpenetration;
    spec.packing.seed = seed;
    let (s, t) = prepare_timed(&spec, std::path::Path::new("."))?;
    let threads = rayon::current_num_threads();
    println!(
        "spheres {n}, elements {}, bonds {}, threads {threads}",
        s.elements.len(),
        s.bonds.len()
    );
    println!(
        "packing      {:9.3} s  (compaction {} + relaxation {} iterations)",
        t.packing, s.packing.compaction_steps, s.packing.relaxation_steps
    );
    println!("tessellation {:9.3} s", t.tessellation);
    println!("bonds        {:9.3} s", t.bonds);
    println!("total        {:9.3} s", t.total);
    println!(
        "coordination {:.4}, interpenetration mean {:.3e} (max {:.3e}), porosity {:.4}, mean radius {:.4e} m",
        s.packing.coordination,
        s.packing.interpenetration_mean,
        s.packing.interpenetration_max,
        s.packing.porosity,
        s.packing.mean_radius
    );
    // voro++ -r on the same points: all spheres of the packing (the notch
    // ones are not in the specimen, so the packing is made again: same seed,
    // same points).
    let voro = voro_time(&spec)?;
    match voro {
        Some((tv, ours, ours_1)) => println!(
            "voro++ -r    {tv:9.3} s  (process on the point file); ours on the same points {ours:.3} s ({threads} threads, ratio {:.2}), {ours_1:.3} s (1 thread, ratio {:.2})",
            ours / tv,
            ours_1 / tv
        ),
        None => println!("voro++ -r    not on PATH"),
    }
    println!(
        "bench: {{\"n\":{n},\"threads\":{threads},\"packing\":{},\"tessellation\":{},\"bonds\":{},\"total\":{},\"voro\":{},\"tessellation_1_thread\":{}}}",
        t.packing,
        t.tessellation,
        t.bonds,
        t.total,
        voro.map(|v| v.0.to_string()).unwrap_or("null".into()),
        voro.map(|v| v.2.to_string()).unwrap_or("null".into())
    );
    if let Some(dir) = out {
        s.write_files(&dir, 2400.0, 0.6)?;
        println!("files written to {}", dir.display());
    }
    Ok(())
}

/// (voro++ seconds, ours with the current pool, ours with 1 thread).
type VoroTimes = (f64, f64, f64);

/// Packs again (deterministic: the same points), tessellates them and times
/// `voro++ -r` on them (same outputs: volume, neighbours, facet areas).
/// Returns (voro++ seconds, ours with the current pool, ours with 1 thread).
fn voro_time(spec: &SpecimenSpec) -> Result<Option<VoroTimes>, Box<dyn std::error::Error>> {
    if std::process::Command::new("voro++")
        .arg("-h")
        .output()
        .is_err()
    {
        return Ok(None);
    }
    let size = glam::DVec3::from_array(spec.domain.size());
    let p = dem_geometry::pack(&spec.packing, glam::DVec3::ZERO, size)?;
    let t0 = Instant::now();
    let _t = dem_geometry::radical_voronoi(&p.centre, &p.radius, glam::DVec3::ZERO, size)?;
    let ours = t0.elapsed().as_secs_f64();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let t0 = Instant::now();
    pool.install(|| dem_geometry::radical_voronoi(&p.centre, &p.radius, glam::DVec3::ZERO, size))?;
    let ours_1 = t0.elapsed().as_secs_f64();
    let dir = tempfile::tempdir()?;
    let file = dir.path().join("points.txt");
    let mut f = std::io::BufWriter::new(std::fs::File::create(&file)?);
    for (i, (c, r)) in p.centre.iter().zip(&p.radius).enumerate() {
        writeln!(f, "{i} {:e} {:e} {:e} {:e}", c.x, c.y, c.z, r)?;
    }
    drop(f);
    let t1 = Instant::now();
    let st = std::process::Command::new("voro++")
        .args(["-r", "-c", "%i %v %s %n %f"])
        .args([
            "0",
            &format!("{:e}", size.x),
            "0",
            &format!("{:e}", size.y),
            "0",
            &format!("{:e}", size.z),
        ])
        .arg(&file)
        .status()?;
    let tv = t1.elapsed().as_secs_f64();
    if !st.success() {
        return Err(format!("voro++ failed: {st}").into());
    }
    Ok(Some((tv, ours, ours_1)))
}
