//! Specimen domains of any shape (`specimen.domain`): the solids' inside
//! tests and bounds, meshes from STL and OBJ and their refusals, the
//! `remove` boundary treatment, and the paper's prism written in the
//! general form (a box minus two notch boxes) giving the same specimen.

use std::path::Path;

use dem_geometry::shape::Shape;
use dem_geometry::{DomainSpec, GeometryError, PackingSpec, SpecimenSpec, prepare, prepare_in};
use glam::DVec3;

fn shape(spec: &DomainSpec) -> Shape {
    Shape::build(spec, Path::new("."), "specimen.domain").unwrap()
}

fn cube(origin: [f64; 3], size: f64) -> DomainSpec {
    DomainSpec::Box {
        size: [size; 3],
        origin,
    }
}

#[test]
fn solids_contain_what_they_should_and_their_bounds_hold_them() {
    let cyl = DomainSpec::Cylinder {
        base: [0.0, 0.0, 0.0],
        top: [1.0, 1.0, 0.0],
        radius: 0.25,
    };
    let s = shape(&cyl);
    let mid = DVec3::new(0.5, 0.5, 0.0);
    assert!(s.contains(mid));
    assert!(s.contains(mid + DVec3::Z * 0.24));
    assert!(!s.contains(mid + DVec3::Z * 0.26));
    assert!(
        !s.contains(DVec3::new(1.2, 1.2, 0.0)),
        "beyond the top disc"
    );
    let b = s.bounds();
    let r = 0.25 / 2f64.sqrt();
    assert!(
        (b.min - DVec3::new(-r, -r, -0.25)).length() < 1e-12,
        "{b:?}"
    );
    assert!((b.max - DVec3::new(1.0 + r, 1.0 + r, 0.25)).length() < 1e-12);

    let sphere = shape(&DomainSpec::Sphere {
        centre: [1.0, 2.0, 3.0],
        radius: 0.5,
    });
    assert!(sphere.contains(DVec3::new(1.0, 2.4, 3.0)));
    assert!(!sphere.contains(DVec3::new(1.4, 2.4, 3.0)));

    // An L: the notch at the upper right is outside.
    let l = shape(&DomainSpec::Extrusion {
        outline: vec![
            [0.0, 0.0],
            [2.0, 0.0],
            [2.0, 1.0],
            [1.0, 1.0],
            [1.0, 2.0],
            [0.0, 2.0],
        ],
        z: [0.0, 0.1],
    });
    assert!(l.contains(DVec3::new(0.5, 1.5, 0.05)));
    assert!(l.contains(DVec3::new(1.5, 0.5, 0.05)));
    assert!(!l.contains(DVec3::new(1.5, 1.5, 0.05)));
    assert!(!l.contains(DVec3::new(0.5, 0.5, 0.2)));

    let holed = shape(&DomainSpec::Difference {
        from: Box::new(DomainSpec::Union {
            of: vec![cube([0.0; 3], 1.0), cube([1.0, 0.0, 0.0], 1.0)],
        }),
        minus: vec![DomainSpec::Cylinder {
            base: [1.0, 0.5, 0.0],
            top: [1.0, 0.5, 1.0],
            radius: 0.2,
        }],
    });
    assert!(holed.contains(DVec3::new(1.5, 0.9, 0.5)));
    assert!(!holed.contains(DVec3::new(1.0, 0.5, 0.5)), "in the hole");
    assert_eq!(holed.bounds().max.to_array(), [2.0, 1.0, 1.0]);
    // The sampled section of a disc: pi r^2 within the grid's resolution.
    let disc = shape(&DomainSpec::Cylinder {
        base: [0.0, 0.0, 0.0],
        top: [0.0, 1.0, 0.0],
        radius: 0.1,
    });
    let a = disc.section_area(0.5);
    let exact = std::f64::consts::PI * 0.01;
    assert!((a / exact - 1.0).abs() < 2e-3, "{a} vs {exact}");
}

#[test]
fn shapes_are_refused_with_their_paths() {
    let bad = |domain: DomainSpec| {
        let mut spec = SpecimenSpec::model_prism(500);
        spec.domain = domain;
        spec.validate("specimen")
    };
    let e = bad(DomainSpec::Difference {
        from: Box::new(cube([0.0; 3], 1.0)),
        minus: vec![cube([-1.0; 3], 3.0)],
    });
    assert_eq!(e.len(), 1, "{e:?}");
    assert_eq!(e[0].path, "specimen.domain.minus");
    assert!(e[0].reason.contains("leaves nothing"));
    let e = bad(DomainSpec::Union {
        of: vec![DomainSpec::Sphere {
            centre: [0.0; 3],
            radius: 0.0,
        }],
    });
    assert_eq!(e[0].path, "specimen.domain.of[0].radius");
    let e = bad(DomainSpec::Cylinder {
        base: [0.0; 3],
        top: [0.0; 3],
        radius: 1.0,
    });
    assert_eq!(e[0].path, "specimen.domain.top");
    let e = bad(DomainSpec::Extrusion {
        outline: vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]],
        z: [1.0, 0.0],
    });
    let paths: Vec<&str> = e.iter().map(|e| e.path.as_str()).collect();
    assert_eq!(paths, ["specimen.domain.outline", "specimen.domain.z"]);
}

/// The triangles of the unit cube `[0, 1]^3`, outward.
fn cube_triangles() -> Vec<[[f32; 3]; 3]> {
    let v = |i: usize| [(i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32];
    let quads = [
        [0, 2, 3, 1], // z = 0
        [4, 5, 7, 6], // z = 1
        [0, 1, 5, 4], // y = 0
        [2, 6, 7, 3], // y = 1
        [0, 4, 6, 2], // x = 0
        [1, 3, 7, 5], // x = 1
    ];
    quads
        .iter()
        .flat_map(|q| [[v(q[0]), v(q[1]), v(q[2])], [v(q[0]), v(q[2]), v(q[3])]])
        .collect()
}

fn write_stl_ascii(path: &Path, tris: &[[[f32; 3]; 3]]) {
    let mut s = String::from("solid cube\n");
    for t in tris {
        s.push_str("facet normal 0 0 0\nouter loop\n");
        for p in t {
            s.push_str(&format!("vertex {} {} {}\n", p[0], p[1], p[2]));
        }
        s.push_str("endloop\nendfacet\n");
    }
    s.push_str("endsolid cube\n");
    std::fs::write(path, s).unwrap();
}

fn write_stl_binary(path: &Path, tris: &[[[f32; 3]; 3]]) {
    let mut b = vec![0u8; 80];
    b.extend((tris.len() as u32).to_le_bytes());
    for t in tris {
        b.extend([0f32; 3].iter().flat_map(|x| x.to_le_bytes()));
        for p in t {
            b.extend(p.iter().flat_map(|x| x.to_le_bytes()));
        }
        b.extend([0u8; 2]);
    }
    std::fs::write(path, b).unwrap();
}

fn write_obj(path: &Path, tris: &[[[f32; 3]; 3]], scale: f32) {
    let mut s = String::new();
    for t in tris {
        for p in t {
            s.push_str(&format!(
                "v {} {} {}\n",
                p[0] * scale,
                p[1] * scale,
                p[2] * scale
            ));
        }
    }
    for k in 0..tris.len() {
        s.push_str(&format!("f {} {} {}\n", 3 * k + 1, 3 * k + 2, 3 * k + 3));
    }
    std::fs::write(path, s).unwrap();
}

fn mesh(file: &str, scale: f64) -> DomainSpec {
    DomainSpec::Mesh {
        file: file.into(),
        scale,
    }
}

#[test]
fn meshes_from_stl_and_obj_are_solids_in_metres() {
    let dir = tempfile::tempdir().unwrap();
    let tris = cube_triangles();
    write_stl_ascii(&dir.path().join("a.stl"), &tris);
    write_stl_binary(&dir.path().join("b.STL"), &tris);
    // Inward triangles (reversed) and in millimetres: oriented and scaled.
    let inward: Vec<_> = tris.iter().map(|t| [t[0], t[2], t[1]]).collect();
    write_obj(&dir.path().join("c.obj"), &inward, 1000.0);
    for (file, scale) in [("a.stl", 0.1), ("b.STL", 0.1), ("c.obj", 1e-4)] {
        let s = Shape::build(&mesh(file, scale), dir.path(), "d").unwrap();
        assert!(s.contains(DVec3::splat(0.05)), "{file}");
        assert!(s.contains(DVec3::new(0.099, 0.001, 0.05)), "{file}");
        assert!(!s.contains(DVec3::new(0.101, 0.05, 0.05)), "{file}");
        assert!(!s.contains(DVec3::splat(-0.01)), "{file}");
        let b = s.bounds();
        assert!((b.max - DVec3::splat(0.1)).length() < 1e-7, "{file}: {b:?}");
    }
}

#[test]
fn bad_meshes_are_refused_naming_the_file_and_the_fault() {
    let dir = tempfile::tempdir().unwrap();
    let err = |spec: &DomainSpec| match Shape::build(spec, dir.path(), "specimen.domain") {
        Ok(_) => panic!("accepted"),
        Err(e) => {
            assert_eq!(e.len(), 1);
            assert_eq!(e[0].path, "specimen.domain.file");
            e[0].reason.clone()
        }
    };
    let missing = err(&mesh("none.stl", 1.0));
    assert!(missing.contains("none.stl"), "{missing}");
    std::fs::write(dir.path().join("junk.obj"), "this is not an obj\nf 1 2 9\n").unwrap();
    let junk = err(&mesh("junk.obj", 1.0));
    assert!(junk.contains("junk.obj"), "{junk}");
    // A cube with one triangle missing: open.
    let mut tris = cube_triangles();
    tris.pop();
    write_stl_ascii(&dir.path().join("open.stl"), &tris);
    let open = err(&mesh("open.stl", 1.0));
    assert!(
        open.contains("not closed") && open.contains("edge from"),
        "{open}"
    );
    // Two cubes crossing each other: closed, but self-intersecting.
    let mut two = cube_triangles();
    two.extend(
        cube_triangles()
            .iter()
            .map(|t| t.map(|p| p.map(|x| x + 0.5))),
    );
    write_stl_ascii(&dir.path().join("two.stl"), &two);
    let crossing = err(&mesh("two.stl", 1.0));
    assert!(
        crossing.contains("self-intersecting") && crossing.contains("triangles"),
        "{crossing}"
    );
    // Wrapped with its path in a union.
    let e = Shape::build(
        &DomainSpec::Union {
            of: vec![cube([0.0; 3], 1.0), mesh("none.stl", 1.0)],
        },
        dir.path(),
        "specimen.domain",
    )
    .unwrap_err();
    assert_eq!(e[0].path, "specimen.domain.of[1].file");
}

#[test]
fn the_prism_as_a_box_minus_two_notch_boxes_is_the_same_specimen() {
    let prism = SpecimenSpec::model_prism(800);
    let notches = |x0: f64, x1: f64| DomainSpec::Box {
        origin: [x0, 0.5 * 0.05 - 0.5 * 0.003, 0.0],
        size: [
            x1 - x0,
            (0.5 * 0.05 + 0.5 * 0.003) - (0.5 * 0.05 - 0.5 * 0.003),
            0.05,
        ],
    };
    let mut general = prism.clone();
    general.domain = DomainSpec::Difference {
        from: Box::new(DomainSpec::Box {
            size: [0.06, 0.05, 0.05],
            origin: [0.0; 3],
        }),
        minus: vec![notches(0.0, 0.005), notches(0.06 - 0.005, 0.06)],
    };
    let (a, b) = (prepare(&prism).unwrap(), prepare(&general).unwrap());
    assert!(a.packing.removed_in_notches > 0);
    assert_eq!(a.elements, b.elements);
    assert_eq!(a.bonds, b.bonds);
    assert_eq!(a.cells, b.cells);
    assert_eq!(a.sets, b.sets);
    assert_eq!(a.packing, b.packing);
    assert_eq!(a.domain.box_max, b.domain.box_max);
    // The net section of a general shape is sampled at mid-height.
    let r = b.domain.net_section_area / a.domain.net_section_area;
    assert!((r - 1.0).abs() < 2e-3, "{r}");
}

#[test]
fn a_cylinder_keeps_the_elements_inside_it() {
    let mut spec = SpecimenSpec::model_prism(1500);
    spec.domain = DomainSpec::Cylinder {
        base: [0.0, 0.0, 0.0],
        top: [0.0, 0.06, 0.0],
        radius: 0.02,
    };
    spec.packing = PackingSpec::with_elements(1500);
    let s = prepare_in(&spec, Path::new(".")).unwrap();
    let sh = shape(&spec.domain);
    assert!(s.elements.sphere_centre.iter().all(|c| sh.contains(*c)));
    assert!(s.packing.removed_in_notches > 0, "the box's corners go");
    let kept: f64 = s.elements.volume.iter().sum();
    let v = std::f64::consts::PI * 0.02 * 0.02 * 0.06;
    // Whole cells of the box: the surface is as rough as one cell.
    assert!((kept / v - 1.0).abs() < 0.1, "{kept} vs {v}");
    assert!(!s.sets.bottom.is_empty() && !s.sets.top.is_empty());
    assert_eq!(s.domain.box_min.to_array(), [-0.02, 0.0, -0.02]);
    s.check_consistency().unwrap();
    // A slab too thin for the packing (1e-5 m, about the grid point
    // 16.5 / 32 of the emptiness check) keeps nothing: refused, not empty.
    spec.domain = DomainSpec::Difference {
        from: Box::new(cube([0.0; 3], 0.05)),
        minus: vec![
            DomainSpec::Box {
                size: [0.02578, 0.05, 0.05],
                origin: [0.0; 3],
            },
            DomainSpec::Box {
                size: [0.03, 0.05, 0.05],
                origin: [0.02579, 0.0, 0.0],
            },
        ],
    };
    spec.packing = PackingSpec::with_elements(200);
    match prepare(&spec) {
        Err(GeometryError::Invalid(e)) => assert_eq!(e[0].path, "specimen.domain"),
        other => panic!("{other:?}"),
    }
}
