//! Specimens of other shapes through the whole pipeline: a cylinder read
//! from the repository's STL (relative to the case file) runs; the same
//! case without its mesh file is refused with the field's path.

use crate::common;

use common::{case, dem_run, root, write_case};
use dem_run::case::Case;
use dem_run::job::{RunOptions, prepare_case, run_case};
use dem_solver::Outcome;

#[test]
fn a_cylinder_from_an_stl_mesh_is_prepared_and_compressed() {
    let dir = root().join("cases/small");
    let mut c = Case::load(&dir.join("compression_mesh_cylinder.json")).unwrap();
    assert!(c.validate().is_empty());
    let s = prepare_case(&c, &dir).unwrap();
    let (lo, hi) = (s.domain.box_min, s.domain.box_max);
    assert!(
        (lo.x + 0.02).abs() < 1e-6 && (hi.y - 0.06).abs() < 1e-6,
        "{lo} {hi}"
    );
    for p in &s.elements.sphere_centre {
        assert!(
            p.x * p.x + p.z * p.z <= 0.02 * 0.02,
            "{p} outside the cylinder"
        );
    }
    // The 48-gon's section: 24 r^2 sin(2 pi / 48), sampled.
    let a = 24.0 * 0.02f64.powi(2) * (2.0 * std::f64::consts::PI / 48.0).sin();
    assert!((s.domain.net_section_area / a - 1.0).abs() < 2e-3);
    // The start of the compression, in the library.
    c.loading.path = vec![dem_solver::config::SegmentSpec::Strain { target: -3e-4 }];
    let out = tempfile::tempdir().unwrap();
    let opts = RunOptions {
        out: out.path().join("run"),
        quiet: true,
        ..Default::default()
    };
    let r = run_case(&c, &dir, &opts).unwrap();
    assert_eq!(r.outcome, Outcome::Completed);
    let last = r.samples.last().unwrap();
    assert!(last.strain < -2.9e-4 && last.stress_pa < -1e6, "{last:?}");
    assert!(r.summary.balance_ok, "{:?}", r.summary.balance);
}

#[test]
fn a_case_whose_mesh_is_missing_is_refused_with_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let p = write_case(
        dir.path(),
        "c.json",
        &case("small/compression_mesh_cylinder.json"),
    );
    let out = dir.path().join("out");
    let o = dem_run(&[
        "prepare",
        p.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("specimen.domain.file") && err.contains("cylinder_48.stl"),
        "{err}"
    );
    assert!(!out.exists());
}

/// Stops nowhere: the run goes to the end of its path.
struct ToTheEnd;

impl dem_solver::Observer for ToTheEnd {
    fn sample(&mut self, _: &dem_solver::Simulation, _: &dem_solver::Sample) -> Result<(), String> {
        Ok(())
    }
}

/// The plate with a hole cracks at the hole: the most damaged elements at
/// the end of the softening lie in the band of the hole's mid-height.
#[test]
fn a_plate_with_a_hole_cracks_through_the_hole() {
    let dir = root().join("cases/small");
    let c = Case::load(&dir.join("plate_with_hole.json")).unwrap();
    let specimen = dem_run::job::specimen_for(&c, &dir).unwrap();
    let mut sim = dem_run::job::simulation(&c, &specimen).unwrap();
    let every = dem_solver::SampleEvery {
        strain_increment: 1e-5,
        max_steps: 5000,
        sensor_increment: None,
    };
    assert_eq!(sim.run(every, &mut ToTheEnd), Outcome::Completed);
    let f = sim.element_fields();
    let mut order: Vec<usize> = (0..f.damage.len()).collect();
    order.sort_by(|&a, &b| f.damage[b].total_cmp(&f.damage[a]));
    let top = &order[..20];
    assert!(f.damage[top[19]] > 0.1, "{}", f.damage[top[19]]);
    for &e in top {
        let p = specimen.elements.centroid[e];
        assert!(
            (p.y - 0.05).abs() < 0.015,
            "element {e} at {p} is off the hole's band"
        );
        let r = ((p.x - 0.025).powi(2) + (p.y - 0.05).powi(2)).sqrt();
        assert!(r > 0.008, "element {e} at {p} inside the hole");
    }
}
