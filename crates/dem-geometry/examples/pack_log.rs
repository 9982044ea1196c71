//! Prints the packing log (each compaction equilibrium and relaxation step
//! with its FIRE iterations) of the model prism with N spheres.
//!
//! ```text
//! cargo run --release -p dem-geometry --example pack_log -- 50000 [interpenetration] [seed]
//! ```
use std::time::Instant;

use dem_geometry::{SpecimenSpec, pack};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(5000);
    let interpenetration: f64 = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(0.0);
    let seed: u64 = args.get(3).map(|s| s.parse()).transpose()?.unwrap_or(0);
    let mut spec = SpecimenSpec::model_prism(n);
    spec.packing.interpenetration = interpenetration;
    spec.packing.seed = seed;
    let size = spec.domain.size();
    let t = Instant::now();
    let p = pack(&spec.packing, glam::DVec3::ZERO, glam::DVec3::from(size))?;
    let secs = t.elapsed().as_secs_f64();
    for s in &p.log {
        println!(
            "{:?} scale {:.6} value {:.5e} iterations {}",
            s.stage, s.scale, s.value, s.iterations
        );
    }
    // FNV-1a over the bits of the centres, radii and bonds: identity check.
    let mut h: u64 = 0xcbf29ce484222325;
    let mut eat = |v: u64| {
        h ^= v;
        h = h.wrapping_mul(0x100000001b3);
    };
    for (c, r) in p.centre.iter().zip(&p.radius) {
        eat(c.x.to_bits());
        eat(c.y.to_bits());
        eat(c.z.to_bits());
        eat(r.to_bits());
    }
    for b in &p.bonds {
        eat(((b[0] as u64) << 32) | b[1] as u64);
    }
    println!("hash {h:016x}");
    println!(
        "n {n}: {secs:.2} s, compaction {} iterations, relaxation {} steps / {} iterations, Z {:.4}, mean x {:.3e}",
        p.compaction_steps,
        p.relaxation_steps,
        p.relaxation_iterations,
        p.coordination,
        p.interpenetration.mean
    );
    Ok(())
}
