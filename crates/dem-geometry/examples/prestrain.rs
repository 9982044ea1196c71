//! Prepares the specimen of a case file (its `specimen` object) and prints
//! the preparation times, the packing statistics and the distribution of the
//! bond prestrain `(l0_free - l0) / l0` (docs/model.md section 5).
//!
//! ```text
//! cargo run --release -p dem-geometry --example prestrain -- case.json \
//!     [interpenetration] [dynamic|uniform_shrink] [elements] [seed]
//! ```
//!
//! The optional arguments override the case's packing. Prints a JSON line
//! (`prestrain: {...}`) for scripts.

use dem_geometry::{Relaxation, SpecimenSpec, prepare_timed};

fn quantile(sorted: &[f64], p: f64) -> f64 {
    dem_geometry::packing::quantile_sorted(sorted, p)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let path = args
        .get(1)
        .ok_or("usage: prestrain case.json [interpenetration] [relaxation] [elements] [seed]")?;
    let case: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path)?)?;
    let mut spec: SpecimenSpec = serde_json::from_value(case["specimen"].clone())?;
    if let Some(t) = args.get(2) {
        spec.packing.interpenetration = t.parse()?;
    }
    if let Some(r) = args.get(3) {
        spec.packing.relaxation = serde_json::from_value::<Relaxation>(r.as_str().into())?;
    }
    if let Some(n) = args.get(4) {
        spec.packing.elements = n.parse()?;
    }
    if let Some(s) = args.get(5) {
        spec.packing.seed = s.parse()?;
    }
    let (s, t) = prepare_timed(&spec, std::path::Path::new("."))?;
    let p = &s.packing;
    println!(
        "{} spheres, {} elements, {} bonds, relaxation {:?}, target {:e}, threads {}",
        p.spheres,
        p.elements,
        p.bonds,
        spec.packing.relaxation,
        spec.packing.interpenetration,
        rayon::current_num_threads()
    );
    println!(
        "times: packing {:.3} s, tessellation {:.3} s, bonds {:.3} s, total {:.3} s",
        t.packing, t.tessellation, t.bonds, t.total
    );
    println!(
        "packing: Z {:.4}, compaction {} it, relaxation {} steps / {} it, porosity {:.4}",
        p.coordination, p.compaction_steps, p.relaxation_steps, p.relaxation_iterations, p.porosity
    );
    println!(
        "interpenetration over contacts: mean {:.4e}, std {:.4e}, p01 {:.4e}, p50 {:.4e}, p99 {:.4e}, max {:.4e}; contact fraction {:.4}; mean over bonds {:.4e}; widest gap {:.4e}",
        p.interpenetration_mean,
        p.interpenetration_std,
        p.interpenetration_p01,
        p.interpenetration_p50,
        p.interpenetration_p99,
        p.interpenetration_max,
        p.contact_fraction,
        p.interpenetration_mean_bonds,
        p.gap_max
    );
    let b = &s.bonds;
    let el = &s.elements;
    // The formula c (R_i + R_j) / d for every bond, gaps included (the rest
    // length before gaps were given no prestrain).
    let mut all: Vec<f64> = (0..b.len())
        .map(|k| {
            let (i, j) = (b.i[k] as usize, b.j[k] as usize);
            let d = (el.sphere_centre[i] - el.sphere_centre[j]).length();
            (el.radius[i] + el.radius[j]) / d - 1.0
        })
        .collect();
    all.sort_unstable_by(f64::total_cmp);
    let na = all.len().max(1) as f64;
    let am = all.iter().sum::<f64>() / na;
    let asd = (all.iter().map(|x| (x - am) * (x - am)).sum::<f64>() / na).sqrt();
    println!(
        "c (R_i + R_j)/d - 1 for every kept bond (gaps included): mean {am:.4e}, std {asd:.4e}, q01 {:.4e}, q50 {:.4e}, q99 {:.4e}, tensile {:.4}",
        quantile(&all, 0.01),
        quantile(&all, 0.5),
        quantile(&all, 0.99),
        all.iter().filter(|&&x| x < 0.0).count() as f64 / na
    );
    let mut e: Vec<f64> = (0..b.len())
        .map(|k| (b.l0_free[k] - b.l0[k]) / b.l0[k])
        .collect();
    e.sort_unstable_by(f64::total_cmp);
    let n = e.len().max(1) as f64;
    let mean = e.iter().sum::<f64>() / n;
    let std = (e.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n).sqrt();
    let tensile = e.iter().filter(|&&x| x < 0.0).count() as f64 / n;
    let zero = e.iter().filter(|&&x| x == 0.0).count() as f64 / n;
    let (q01, q50, q99) = (quantile(&e, 0.01), quantile(&e, 0.5), quantile(&e, 0.99));
    println!(
        "prestrain (l0_free - l0)/l0 over {} kept bonds: mean {mean:.4e}, std {std:.4e}, q01 {q01:.4e}, q50 {q50:.4e}, q99 {q99:.4e}, min {:.4e}, max {:.4e}, tensile {tensile:.4}, zero {zero:.4}",
        e.len(),
        e.first().copied().unwrap_or(0.0),
        e.last().copied().unwrap_or(0.0)
    );
    println!(
        "prestrain: {{\"mean\":{mean:e},\"std\":{std:e},\"q01\":{q01:e},\"q50\":{q50:e},\"q99\":{q99:e},\"tensile\":{tensile},\"zero\":{zero},\"contact_fraction\":{},\"total_s\":{}}}",
        p.contact_fraction, t.total
    );
    Ok(())
}
