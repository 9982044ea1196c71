//! `specimen.boundary: clip` on the shapes of the shipped cases: the
//! total cell volume against the domain's (closed form), and the mean
//! coordination of the elements that do not touch the surface (the
//! packing's target counted over its bulk, `coordination_over: bulk`).

use std::path::{Path, PathBuf};

use dem_geometry::spec::CoordinationOver;
use dem_geometry::{Boundary, Specimen, SpecimenSpec, prepare_in};

fn cases() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cases/small")
}

/// The specimen of a shipped small case with `elements` spheres and the
/// boundary treatment `boundary`, its coordination target (6.2) counted
/// over the bulk of the packing.
fn prepared(case: &str, elements: usize, boundary: Boundary) -> Specimen {
    let text = std::fs::read_to_string(cases().join(case)).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut spec: SpecimenSpec = serde_json::from_value(json["specimen"].clone()).unwrap();
    spec.packing.elements = elements;
    spec.boundary = boundary;
    spec.packing.coordination_over = CoordinationOver::Bulk;
    prepare_in(&spec, &cases()).unwrap()
}

/// Clipped at `elements`: the volume within `tolerance` of the domain's,
/// the mean coordination of the elements that touch no surface 6.2 +- 0.2,
/// and the interior lattice as `remove` leaves it (its mean coordination
/// within 0.1). Prints both treatments' figures.
fn check(elements: usize, tolerance: f64) {
    for (case, exact) in shapes() {
        let s = prepared(case, elements, Boundary::Clip);
        let back = Specimen::from_bytes(&s.to_bytes()).unwrap();
        assert_eq!(back.cells.face_neighbour, s.cells.face_neighbour, "{case}");
        let r = prepared(case, elements, Boundary::Remove);
        let ((volume, z), (volume_r, z_r)) = (figures(&s), figures(&r));
        let (error, error_r) = (volume / exact - 1.0, volume_r / exact - 1.0);
        println!(
            "{case}: clip {} elements, volume {:+.3} %, interior coordination {z:.3}; \
             remove {} elements, volume {:+.3} %, interior coordination {z_r:.3}; \
             packing {:.3} over all spheres",
            s.elements.len(),
            100.0 * error,
            r.elements.len(),
            100.0 * error_r,
            s.packing.coordination
        );
        assert!(
            error.abs() < tolerance,
            "{case}: cell volume off by {:.3} %",
            100.0 * error
        );
        assert!(
            (z - 6.2).abs() <= 0.2,
            "{case}: interior coordination {z}, not 6.2 +- 0.2"
        );
        assert!(
            (z - z_r).abs() <= 0.1,
            "{case}: interior coordination {z} against {z_r}"
        );
    }
}

/// The shipped shapes and their volumes (m^3, closed form).
pub fn shapes() -> Vec<(&'static str, f64)> {
    let pi = std::f64::consts::PI;
    // The dog-bone's outline (cases/dog_bone.stl): a 0.04 x 0.12 rectangle
    // less two trapezoid-and-rectangle bites of 0.01 at the neck.
    let bite = 0.5 * (0.01 * 0.01) * 2.0 + 0.01 * 0.03;
    vec![
        (
            "plate_with_hole.json",
            0.05 * 0.1 * 0.01 - pi * 0.01f64.powi(2) * 0.01,
        ),
        ("compression_cylinder.json", pi * 0.025f64.powi(2) * 0.1),
        ("brazilian.json", pi * 0.025f64.powi(2) * 0.02),
        (
            "three_point_bending.json",
            0.18 * 0.04 * 0.02 - 0.005 * 0.0133 * 0.02,
        ),
        ("mesh_part.json", (0.04 * 0.12 - 2.0 * bite) * 0.01),
    ]
}

/// Total cell volume over the domain's, and the interior elements' mean
/// coordination.
pub fn figures(s: &Specimen) -> (f64, f64) {
    let volume: f64 = s.elements.volume.iter().sum();
    let n = s.elements.len();
    let mut bonds = vec![0u32; n];
    for (i, j) in s.bonds.i.iter().zip(&s.bonds.j) {
        bonds[*i as usize] += 1;
        bonds[*j as usize] += 1;
    }
    let interior: Vec<usize> = (0..n)
        .filter(|&e| s.cells.faces(e).all(|f| !s.cells.on_surface(f)))
        .collect();
    let z = interior.iter().map(|&e| bonds[e] as f64).sum::<f64>() / interior.len() as f64;
    (volume, z)
}

#[test]
fn clipped_cells_fill_every_shipped_shape_within_2_percent_at_5000_elements() {
    check(5000, 0.02);
}

/// The 50,000-element figures (the 0.5 % goal); run once for the report:
/// `cargo test --release -p dem-geometry --test it clip:: -- --ignored --nocapture`.
#[test]
#[ignore = "a minute or more per shape"]
fn clipped_cells_fill_every_shipped_shape_within_half_a_percent_at_50000_elements() {
    check(50_000, 0.005);
}
