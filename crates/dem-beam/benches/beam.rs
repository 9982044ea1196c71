//! ns per beam evaluation (`BeamKinematics::new` + `BeamLoads::elastic` +
//! `element_loads`) over a lattice of a few thousand bonds with random small
//! deformations. Throughput is reported in bonds per second.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use dem_beam::{BeamKinematics, BeamLoads, BeamSection, BondAnchors, ElementLoads};
use glam::{DMat3, DQuat, DVec3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

struct Bond {
    i: usize,
    j: usize,
    anchors: BondAnchors,
    section: BeamSection,
}

struct Scene {
    p: Vec<DVec3>,
    r: Vec<DMat3>,
    bonds: Vec<Bond>,
}

fn random_quat(rng: &mut ChaCha8Rng) -> DQuat {
    // Uniform on SO(3): normalised 4D Gaussian-ish via rejection from the cube.
    loop {
        let v = glam::DVec4::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let n2 = v.length_squared();
        if n2 > 1e-4 && n2 <= 1.0 {
            return DQuat::from_vec4(v / n2.sqrt());
        }
    }
}

/// A jittered 12^3 cubic lattice (1,728 elements, ~4,750 bonds to +x, +y, +z
/// neighbours), bonded at rest, then every element moved by ~1e-4 of the
/// spacing and turned by ~1e-4 rad.
fn scene() -> Scene {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let n = 12usize;
    let h = 1e-3;
    let idx = |a: usize, b: usize, c: usize| (a * n + b) * n + c;
    let mut p = Vec::with_capacity(n * n * n);
    let mut q = Vec::with_capacity(n * n * n);
    for a in 0..n {
        for b in 0..n {
            for c in 0..n {
                let jitter = DVec3::new(
                    rng.random_range(-0.2..0.2),
                    rng.random_range(-0.2..0.2),
                    rng.random_range(-0.2..0.2),
                );
                p.push(h * (DVec3::new(a as f64, b as f64, c as f64) + jitter));
                q.push(random_quat(&mut rng));
            }
        }
    }
    let mut bonds = Vec::new();
    for a in 0..n {
        for b in 0..n {
            for c in 0..n {
                let i = idx(a, b, c);
                let mut neighbours = Vec::with_capacity(3);
                if a + 1 < n {
                    neighbours.push(idx(a + 1, b, c));
                }
                if b + 1 < n {
                    neighbours.push(idx(a, b + 1, c));
                }
                if c + 1 < n {
                    neighbours.push(idx(a, b, c + 1));
                }
                for j in neighbours {
                    let l0 = (p[j] - p[i]).length();
                    let r_beam = 0.6 * 0.5 * h * rng.random_range(0.75..1.25);
                    bonds.push(Bond {
                        i,
                        j,
                        anchors: BondAnchors::new(p[i], q[i], p[j], q[j]),
                        section: BeamSection::circular(182.29e9, 0.3, r_beam, l0),
                    });
                }
            }
        }
    }
    let mut small = |s: f64| {
        s * DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
    };
    for (pi, qi) in p.iter_mut().zip(q.iter_mut()) {
        *pi += small(1e-4 * h);
        *qi = (DQuat::from_scaled_axis(small(1e-4)) * *qi).normalize();
    }
    // The solver builds each element's matrix once per step, outside the bond loop.
    let r = q.iter().map(|&qi| DMat3::from_quat(qi)).collect();
    Scene { p, r, bonds }
}

#[inline]
fn evaluate(s: &Scene, b: &Bond) -> ElementLoads {
    let kin = BeamKinematics::new(&b.anchors, s.p[b.i], &s.r[b.i], s.p[b.j], &s.r[b.j]);
    BeamLoads::elastic(&b.section, &kin).element_loads(&kin)
}

fn bench(c: &mut Criterion) {
    let s = scene();
    let mut group = c.benchmark_group("beam");
    group.throughput(Throughput::Elements(s.bonds.len() as u64));
    // Evaluation alone: the results are folded into one sum so nothing is skipped.
    group.bench_function("evaluate", |bench| {
        bench.iter(|| {
            let s = black_box(&s);
            let mut acc = DVec3::ZERO;
            for b in &s.bonds {
                let e = evaluate(s, b);
                acc += e.f1 + e.t1 + e.t2;
            }
            acc
        })
    });
    // As the solver uses it: scatter into per-element force and torque arrays.
    let mut f = vec![DVec3::ZERO; s.p.len()];
    let mut t = vec![DVec3::ZERO; s.p.len()];
    group.bench_function("evaluate_and_scatter", |bench| {
        bench.iter(|| {
            let s = black_box(&s);
            f.fill(DVec3::ZERO);
            t.fill(DVec3::ZERO);
            for b in &s.bonds {
                let e = evaluate(s, b);
                f[b.i] += e.f1;
                t[b.i] += e.t1;
                f[b.j] += e.f2;
                t[b.j] += e.t2;
            }
            black_box((&f, &t));
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
