//! ns per `MixedModeLaw::damage` (mixed openings, pre- and post-onset) and per
//! `mix_with_k_ii`, on the paper's bond.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use dem_damage::{BondGeometry, BondMaterial, ModeIISplit};

/// Deterministic spread of openings: radius 0-20 x the onset ellipse (about a
/// third before onset), mixity angle over the quarter plane, some compression.
fn openings(n: usize, de_i: f64, de_ii: f64) -> Vec<(f64, f64)> {
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let r = if next() < 0.35 {
                next()
            } else {
                1.0 + 19.0 * next()
            };
            let phi = next() * std::f64::consts::FRAC_PI_2;
            let sign = if next() < 0.1 { -1.0 } else { 1.0 };
            (sign * r * de_i * phi.cos(), r * de_ii * phi.sin())
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let material = BondMaterial::paper_table3(182.29e9, 0.3);
    let a_beam = std::f64::consts::PI * (0.6 * 1.25e-3_f64).powi(2);
    let geometry = BondGeometry {
        l0: 2.5e-3,
        a_beam,
        a_vorono: 1.57 * a_beam,
    };
    let (law, k2) = material.bond_law(&geometry).unwrap();
    const N: usize = 1024;
    let inputs = openings(N, law.mode_i().delta_e, law.mode_ii().delta_e);
    let k_ii: Vec<f64> = (0..N)
        .map(|i| {
            let x = i as f64 / N as f64;
            k2.weighted(&ModeIISplit {
                shear_force: x,
                bending_force: 1.0 - x,
                delta_shear_bending: 1.0 - x,
                delta_torsion: x * x,
            })
        })
        .collect();
    let pre_onset = inputs
        .iter()
        .filter(|&&(di, dii)| !law.mix(di, dii).onset())
        .count();
    eprintln!("openings: {N}, pre-onset: {pre_onset}");

    let mut i = 0;
    c.bench_function("damage (mixed, 1 call)", |b| {
        b.iter(|| {
            i = (i + 1) % N;
            let (di, dii) = inputs[i];
            law.damage(black_box(di), black_box(dii), black_box(0.1))
        })
    });
    let mut i = 0;
    c.bench_function("mix_with_k_ii (1 call)", |b| {
        b.iter(|| {
            i = (i + 1) % N;
            let (di, dii) = inputs[i];
            law.mix_with_k_ii(black_box(di), black_box(dii), black_box(k_ii[i]))
        })
    });
    let mut i = 0;
    c.bench_function("mix_with_k_ii + damage (1 call)", |b| {
        b.iter(|| {
            i = (i + 1) % N;
            let (di, dii) = inputs[i];
            law.mix_with_k_ii(black_box(di), black_box(dii), black_box(k_ii[i]))
                .damage(black_box(0.1))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
