//! Criterion benchmark of contact detection (broad + narrow phase) and force
//! evaluation on the docs/model.md section 8 prism (~5,000 Voronoi cells), all intact
//! bonds excluded.
//!
//! ```text
//! cargo bench -p dem-contact --bench contact
//! ```
//!
//! Before the criterion groups it prints the packing's figures: candidate
//! pairs, contacts in the undeformed packing (cells tile space and touch only
//! along facets: expected 0), the same under a uniform compression (every
//! unbonded facet neighbour then overlaps), how the narrow phase disposed of
//! the candidates, the contact stiffness against the bonds', and ns per
//! candidate pair and per element of each stage (median of repeated runs).

use criterion::{Criterion, criterion_group, criterion_main};
use dem_contact::{
    BroadPhase, CellShapes, ContactHistory, ContactLaw, evaluate, evaluate_single_point,
};
use dem_geometry::{SpecimenSpec, prepare};
use glam::{DQuat, DVec3};
use std::hint::black_box;
use std::time::{Duration, Instant};

struct Setup {
    shapes: CellShapes,
    exclusions: Vec<[u32; 2]>,
    position: Vec<DVec3>,
    orientation: Vec<DQuat>,
    compressed: Vec<DVec3>,
    law: ContactLaw,
    margin: f64,
}

const E_MU: f64 = 182.29e9;
const NU_MU: f64 = 0.3;
const R_MU: f64 = 0.6;
const FRICTION: f64 = 0.6;
/// Uniform compressive strain of the "compressed" state.
const STRAIN: f64 = 1e-3;

fn setup() -> Setup {
    let t = Instant::now();
    let sp = prepare(&SpecimenSpec::model_prism(5_000)).expect("prepares the prism");
    let el = &sp.elements;
    let shapes = CellShapes::from_world_vertices(
        &sp.cells.vertices,
        &sp.cells.vertex_start,
        &el.centroid,
        &el.orientation,
    )
    .expect("cells are convex");
    let exclusions: Vec<[u32; 2]> = sp
        .bonds
        .i
        .iter()
        .zip(&sp.bonds.j)
        .map(|(&i, &j)| [i, j])
        .collect();
    let n = el.len();
    let mean_r = (0..n).map(|k| shapes.equivalent_radius(k)).sum::<f64>() / n as f64;
    let centre = el.centroid.iter().copied().sum::<DVec3>() / n as f64;
    let compressed = el
        .centroid
        .iter()
        .map(|x| centre + (*x - centre) * (1.0 - STRAIN))
        .collect();
    println!(
        "prism: {n} elements, {} bonds, mean equivalent radius {:.3e} m (prepared in {:.1} s)",
        exclusions.len(),
        mean_r,
        t.elapsed().as_secs_f64()
    );

    // Facet neighbours, bonded or not: facet area against pi r_i r_j, and the
    // contact stiffness k_n against E A_facet / L (L the centroid distance;
    // for a broken bond it is the closure stiffness of eq. 10).
    let law = ContactLaw::new(E_MU, NU_MU, FRICTION).expect("valid law");
    let cells = &sp.cells;
    let (mut facets, mut unbonded) = (0usize, 0usize);
    let (mut area_all, mut area_unbonded, mut kf_all, mut kf_unbonded) = (0.0, 0.0, 0.0, 0.0);
    let (mut kn_all, mut kn_unbonded) = (0.0, 0.0);
    for c in 0..n {
        for f in cells.faces(c) {
            let o = cells.face_neighbour[f];
            if o > c as i64 {
                let (ri, rj) = (
                    shapes.equivalent_radius(c),
                    shapes.equivalent_radius(o as usize),
                );
                let a = cells.face_area[f] / (std::f64::consts::PI * ri * rj);
                let l = (el.centroid[c] - el.centroid[o as usize]).length();
                let kf = E_MU * cells.face_area[f] / l;
                facets += 1;
                area_all += a;
                kf_all += kf;
                kn_all += law.normal_stiffness(ri, rj);
                if exclusions.binary_search(&[c as u32, o as u32]).is_err() {
                    unbonded += 1;
                    area_unbonded += a;
                    kf_unbonded += kf;
                    kn_unbonded += law.normal_stiffness(ri, rj);
                }
            }
        }
    }
    println!(
        "facets between cells: {facets} ({:.2} per element), unbonded {unbonded} ({:.2} per element)",
        2.0 * facets as f64 / n as f64,
        2.0 * unbonded as f64 / n as f64,
    );
    println!(
        "mean facet area / (pi r_i r_j): all {:.3}, unbonded {:.3}; sum k_n / sum E A_facet / L: \
         all {:.2}, unbonded {:.2}",
        area_all / facets as f64,
        area_unbonded / unbonded as f64,
        kn_all / kf_all,
        kn_unbonded / kf_unbonded
    );
    // Contact stiffness against the bonds' axial stiffness E A_beam / L0.
    let (mut kb, mut kc) = (0.0, 0.0);
    for (b, &[i, j]) in exclusions.iter().enumerate() {
        let rb = R_MU * sp.bonds.r_mean[b];
        kb += E_MU * std::f64::consts::PI * rb * rb / sp.bonds.l0[b];
        kc += law.normal_stiffness(
            shapes.equivalent_radius(i as usize),
            shapes.equivalent_radius(j as usize),
        );
    }
    println!(
        "mean k_n (contact law on bonded pairs) / mean bond axial stiffness E A_beam / L0: {:.3}; \
         max k_n {:.3e} N/m",
        kc / kb,
        law.max_normal_stiffness(&shapes)
    );
    Setup {
        shapes,
        exclusions,
        position: el.centroid.clone(),
        orientation: el.orientation.clone(),
        compressed,
        law,
        margin: 0.05 * mean_r,
    }
}

fn median_ns<F: FnMut()>(mut f: F, reps: usize) -> f64 {
    let mut v: Vec<f64> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_nanos() as f64
        })
        .collect();
    v.sort_by(f64::total_cmp);
    v[reps / 2]
}

fn report(s: &Setup) {
    let n = s.position.len() as f64;
    let mut broad = BroadPhase::new(s.margin).expect("margin");
    broad.set_exclusions(s.exclusions.clone());
    broad.rebuild(&s.shapes, &s.position);
    let near = broad.near_pairs().len();
    let cand = broad.candidates().len() as f64;
    println!(
        "broad phase (margin {:.2e} m): {near} near pairs ({:.2} per element), {cand} candidates \
         after excluding the bonds ({:.2} per element)",
        s.margin,
        2.0 * near as f64 / n,
        2.0 * cand / n
    );
    let t_broad = median_ns(
        || {
            let mut b = broad.clone();
            b.rebuild(&s.shapes, &s.position);
            black_box(b.candidates().len());
        },
        11,
    );
    let t_check = median_ns(|| assert!(!broad.needs_rebuild(black_box(&s.position))), 21);
    println!(
        "broad rebuild: {:.2} ms ({:.0} ns per element); rebuild check {:.1} us",
        t_broad * 1e-6,
        t_broad / n,
        t_check * 1e-3
    );

    let mut activated = s.law;
    activated.depth_tolerance = 2.0 * STRAIN;
    for (name, pos, law) in [
        ("undeformed", &s.position, &s.law),
        ("compressed 1e-3", &s.compressed, &s.law),
        (
            "compressed 1e-3, depth_tolerance 2e-3",
            &s.compressed,
            &activated,
        ),
    ] {
        // Candidates of this state (the compressed state moved by more than the margin).
        let mut b = broad.clone();
        b.update(&s.shapes, pos);
        let cands = b.candidates().to_vec();
        let (step0, h) = evaluate(
            &s.shapes,
            law,
            &cands,
            pos,
            &s.orientation,
            &ContactHistory::new(),
        );
        let st = step0.stats;
        let (step1, h1) = evaluate_single_point(
            &s.shapes,
            law,
            &cands,
            pos,
            &s.orientation,
            &ContactHistory::new(),
        );
        println!(
            "{name}: {} candidates: {} rejected by spheres, {} by a face plane, {} manifolds \
             ({} parry queries with the single point), {} contacts ({:.3} per element; {} with the \
             single point), normal energy {:.3e} J ({:.3e} J)",
            st.candidates,
            st.sphere_rejected,
            st.plane_rejected,
            st.queried,
            step1.stats.queried,
            st.contacts,
            2.0 * st.contacts as f64 / n,
            step1.stats.contacts,
            step0.energy.normal,
            step1.energy.normal
        );
        if st.contacts > 0 {
            let dmax = step0.contacts.iter().map(|c| c.depth).fold(0.0, f64::max);
            let points: u32 = step0.contacts.iter().map(|c| c.points).sum();
            println!(
                "  deepest contact {dmax:.3e} m, {:.2} manifold points per contact",
                points as f64 / st.contacts as f64
            );
        }
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .expect("pool");
        for (label, single) in [("manifold", false), ("single point", true)] {
            let (hist, contacts) = if single {
                (&h1, step1.stats.contacts)
            } else {
                (&h, st.contacts)
            };
            let run = || {
                median_ns(
                    || {
                        if single {
                            black_box(evaluate_single_point(
                                &s.shapes,
                                law,
                                &cands,
                                pos,
                                &s.orientation,
                                hist,
                            ));
                        } else {
                            black_box(evaluate(&s.shapes, law, &cands, pos, &s.orientation, hist));
                        }
                    },
                    11,
                )
            };
            for (threads, t) in [(1, one.install(run)), (rayon::current_num_threads(), run())] {
                println!(
                    "  narrow phase + forces ({label}), {threads} thread(s): {:.2} ms, {:.0} ns per \
                     candidate pair, {:.0} ns per element{}",
                    t * 1e-6,
                    t / cands.len() as f64,
                    t / n,
                    if contacts > 0 {
                        format!(", {:.0} ns per contact", t / contacts as f64)
                    } else {
                        String::new()
                    }
                );
            }
        }
    }
    println!("rayon threads: {}", rayon::current_num_threads());
}

fn bench(c: &mut Criterion) {
    let s = setup();
    report(&s);
    let mut broad = BroadPhase::new(s.margin).expect("margin");
    broad.set_exclusions(s.exclusions.clone());
    broad.rebuild(&s.shapes, &s.position);
    let mut g = c.benchmark_group("contact_prism_5000");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(200))
        .measurement_time(Duration::from_secs(3));
    g.bench_function("broad_rebuild", |b| {
        b.iter(|| {
            let mut bp = broad.clone();
            bp.rebuild(&s.shapes, &s.position);
            black_box(bp.candidates().len())
        })
    });
    g.bench_function("narrow_undeformed", |b| {
        b.iter(|| {
            evaluate(
                &s.shapes,
                &s.law,
                broad.candidates(),
                &s.position,
                &s.orientation,
                &ContactHistory::new(),
            )
        })
    });
    let mut bc = broad.clone();
    bc.update(&s.shapes, &s.compressed);
    let (_, h) = evaluate(
        &s.shapes,
        &s.law,
        bc.candidates(),
        &s.compressed,
        &s.orientation,
        &ContactHistory::new(),
    );
    g.bench_function("narrow_compressed", |b| {
        b.iter(|| {
            evaluate(
                &s.shapes,
                &s.law,
                bc.candidates(),
                &s.compressed,
                &s.orientation,
                &h,
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
