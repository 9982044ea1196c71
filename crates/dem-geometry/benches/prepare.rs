//! Criterion benchmark of `prepare` (packing + tessellation + bonds) and of
//! the tessellation alone, for the docs/model.md section 8 prism.
//!
//! ```text
//! cargo bench -p dem-geometry --bench prepare
//! DEM_BENCH_LARGE=1 cargo bench -p dem-geometry --bench prepare   # adds 50,000 spheres
//! ```
//!
//! For per-stage figures and the voro++ comparison use the example
//! `prepare_bench` instead.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use dem_geometry::{SpecimenSpec, pack, prepare, radical_voronoi};
use glam::DVec3;
use std::time::Duration;

fn sizes() -> Vec<usize> {
    let mut v = vec![5_000];
    if std::env::var_os("DEM_BENCH_LARGE").is_some() {
        v.push(50_000);
    }
    v
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("prepare");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(100))
        .measurement_time(Duration::from_secs(5));
    for n in sizes() {
        let spec = SpecimenSpec::model_prism(n);
        g.bench_with_input(BenchmarkId::new("prism", n), &spec, |b, s| {
            b.iter(|| prepare(s).expect("prepares"))
        });
    }
    g.finish();

    let mut g = c.benchmark_group("tessellation");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(100))
        .measurement_time(Duration::from_secs(3));
    for n in sizes() {
        let spec = SpecimenSpec::model_prism(n);
        let size = DVec3::from_array(spec.domain.size());
        let p = pack(&spec.packing, DVec3::ZERO, size).expect("packs");
        g.bench_with_input(BenchmarkId::new("radical_voronoi", n), &p, |b, p| {
            b.iter(|| {
                radical_voronoi(&p.centre, &p.radius, DVec3::ZERO, size).expect("tessellates")
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
