//! `specimen.edits.short_bonds` on a small box: the chosen bonds get
//! `length_factor x L0`, share no element and have none in a set; only the
//! moved elements (translated whole: centroid, sphere, polyhedron) and
//! their bonds change; too many bonds asked is refused with its path; a
//! specimen without edits is written as before edits existed.

use dem_geometry::{
    DomainSpec, EditsSpec, GeometryError, PackingSpec, SetsSpec, ShortBondsSpec, Specimen,
    SpecimenSpec, prepare,
};

fn spec(short_bonds: Option<ShortBondsSpec>) -> SpecimenSpec {
    SpecimenSpec {
        domain: DomainSpec::Box {
            size: [0.02, 0.03, 0.02],
            origin: [0.0; 3],
        },
        packing: PackingSpec {
            seed: 3,
            ..PackingSpec::with_elements(300)
        },
        sets: SetsSpec::default(),
        edits: EditsSpec { short_bonds },
        boundary: Default::default(),
        rotation: None,
    }
}

fn short(count: usize) -> Option<ShortBondsSpec> {
    Some(ShortBondsSpec {
        count,
        length_factor: 1e-4,
        seed: 7,
    })
}

#[test]
fn short_bonds_move_one_element_each_and_nothing_else() {
    let p: Specimen = prepare(&spec(None)).unwrap();
    let s: Specimen = prepare(&spec(short(6))).unwrap();
    assert_eq!(s, prepare(&spec(short(6))).unwrap(), "deterministic");
    let n = p.elements.len();
    let moved: Vec<usize> = (0..n)
        .filter(|&e| p.elements.centroid[e] != s.elements.centroid[e])
        .collect();
    assert_eq!(moved.len(), 6);
    let codes = p.sets.codes(n);
    let mut touched = vec![0u32; n];
    let mut shortened = 0;
    for k in 0..p.bonds.len() {
        let (i, j) = (p.bonds.i[k] as usize, p.bonds.j[k] as usize);
        let r = s.bonds.l0[k] / p.bonds.l0[k];
        if r < 0.5 {
            shortened += 1;
            assert!((r / 1e-4 - 1.0).abs() < 1e-8, "bond {k}: {r}");
            assert!(
                moved.contains(&j) && !moved.contains(&i),
                "bond {k}: j moves"
            );
            assert_eq!((codes[i], codes[j]), (0, 0), "bond {k} touches a set");
            touched[i] += 1;
            touched[j] += 1;
        } else if !moved.contains(&i) && !moved.contains(&j) {
            assert_eq!(s.bonds.l0[k], p.bonds.l0[k], "bond {k}");
            assert_eq!(s.bonds.l0_free[k], p.bonds.l0_free[k], "bond {k}");
        }
        assert_eq!(
            (s.bonds.r_mean[k], s.bonds.a_vorono[k]),
            (p.bonds.r_mean[k], p.bonds.a_vorono[k])
        );
    }
    assert_eq!(shortened, 6);
    assert!(
        touched.iter().all(|&t| t <= 1),
        "the chosen bonds share elements"
    );
    // A moved element is translated whole.
    for &e in &moved {
        let u = s.elements.centroid[e] - p.elements.centroid[e];
        let du = s.elements.sphere_centre[e] - p.elements.sphere_centre[e] - u;
        assert!(du.length() < 1e-15, "sphere of {e}");
        let (v0, v1) = (
            p.cells.vertex_start[e] as usize,
            p.cells.vertex_start[e + 1] as usize,
        );
        for v in v0..v1 {
            let dv = s.cells.vertices[v] - p.cells.vertices[v] - u;
            assert!(dv.length() < 1e-15, "vertex {v} of {e}");
        }
    }
    assert_eq!(s.elements.volume, p.elements.volume);
    assert_eq!(s.elements.inertia, p.elements.inertia);
    assert_eq!(s.elements.orientation, p.elements.orientation);
    assert_eq!(s.sets, p.sets);
    s.check_consistency().unwrap();
}

#[test]
fn more_short_bonds_than_the_specimen_has_is_refused_with_the_path() {
    let Err(GeometryError::Invalid(e)) = prepare(&spec(short(100_000))) else {
        panic!("accepted")
    };
    assert_eq!(e.len(), 1);
    assert_eq!(e[0].path, "specimen.edits.short_bonds.count");
    assert!(e[0].reason.contains("100000 asked"), "{}", e[0]);
}

#[test]
fn a_spec_without_edits_is_written_without_the_field() {
    let text = serde_json::to_string(&spec(None)).unwrap();
    assert!(!text.contains("edits"), "{text}");
    let back: SpecimenSpec = serde_json::from_str(&text).unwrap();
    assert_eq!(back, spec(None));
    let text = serde_json::to_string(&spec(short(2))).unwrap();
    assert!(text.contains("short_bonds"), "{text}");
    let r: Result<SpecimenSpec, _> =
        serde_json::from_str(&text.replace("short_bonds", "short_bond"));
    assert!(r.unwrap_err().to_string().contains("short_bond"));
}
