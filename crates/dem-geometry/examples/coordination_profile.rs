//! Prints the mean coordination of a packing of N spheres in a unit cube
//! (target 6.2 over all spheres) by the distance of the sphere centre from
//! the nearest wall, in half mean diameters: the wall layers' deficit that
//! `coordination_over: bulk` leaves out (docs/model.md, section 1).
//!
//! ```text
//! cargo run --release -p dem-geometry --example coordination_profile -- 20000
//! ```

use dem_geometry::{PackingSpec, pack};
use glam::DVec3;

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(20_000);
    let (lo, hi) = (DVec3::ZERO, DVec3::ONE);
    let p = pack(&PackingSpec::with_elements(n), lo, hi).expect("packing");
    let mut z = vec![0u32; n];
    for [a, b] in &p.bonds {
        z[*a as usize] += 1;
        z[*b as usize] += 1;
    }
    let half_diameter = p.mean_radius;
    let mut bins = [(0u64, 0u64); 8];
    for (c, zi) in p.centre.iter().zip(&z) {
        let wall = (*c - lo).min(hi - *c).min_element();
        let k = ((wall / half_diameter).floor() as usize).min(7);
        bins[k].0 += u64::from(*zi);
        bins[k].1 += 1;
    }
    println!("{n} spheres, coordination over all {:.3}", p.coordination);
    for (k, (bonds, spheres)) in bins.iter().enumerate() {
        let upper = if k == 7 {
            "..".to_string()
        } else {
            format!("{:.1}", 0.5 * (k + 1) as f64)
        };
        println!(
            "centre {:.1}-{upper} mean diameters from a wall: {spheres} spheres, coordination {:.3}",
            0.5 * k as f64,
            *bonds as f64 / *spheres as f64
        );
    }
}
