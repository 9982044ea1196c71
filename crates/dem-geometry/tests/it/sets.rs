//! Named element sets from selectors (`specimen.sets.named`): what each
//! selector holds, unions and differences, the refusals, and the sets in
//! the specimen file, `elements.csv` and `cells.vtu`.

use std::collections::BTreeMap;

use dem_geometry::voronoi::WALL_Y_MAX;
use dem_geometry::{DomainSpec, GeometryError, SelectorSpec, Specimen, SpecimenSpec, prepare};
use glam::DVec3;

fn boxed(named: BTreeMap<String, SelectorSpec>) -> SpecimenSpec {
    let mut spec = SpecimenSpec::model_prism(1000);
    spec.domain = DomainSpec::Box {
        size: [0.05, 0.05, 0.05],
        origin: [0.0; 3],
    };
    spec.sets.named = named;
    spec
}

fn set<'a>(s: &'a Specimen, name: &str) -> &'a [u32] {
    &s.sets
        .named
        .iter()
        .find(|n| n.name == name)
        .unwrap()
        .elements
}

#[test]
fn selectors_hold_the_elements_they_describe() {
    let near = SelectorSpec::NearPoint {
        point: [0.025, 0.025, 0.025],
        distance: 0.01,
    };
    let line = SelectorSpec::NearLine {
        point: [0.0, 0.05, 0.025],
        direction: [1.0, 0.0, 0.0],
        distance: 0.006,
    };
    let named: BTreeMap<String, SelectorSpec> = [
        (
            "top_face",
            SelectorSpec::Surface {
                direction: [0.0, 2.0, 0.0],
                angle: 10.0,
            },
        ),
        ("core", near.clone()),
        ("edge", line.clone()),
        (
            "core_or_edge",
            SelectorSpec::Union {
                of: vec![near.clone(), line.clone()],
            },
        ),
        (
            "edge_not_top",
            SelectorSpec::Difference {
                from: Box::new(line),
                minus: vec![SelectorSpec::Surface {
                    direction: [0.0, 1.0, 0.0],
                    angle: 10.0,
                }],
            },
        ),
        (
            "mid_layer",
            SelectorSpec::NearPlane {
                point: [0.0, 0.0, 0.025],
                normal: [0.0, 0.0, 3.0],
                distance: 0.004,
            },
        ),
        (
            "corner",
            SelectorSpec::Inside {
                shape: DomainSpec::Box {
                    size: [0.01; 3],
                    origin: [0.0; 3],
                },
            },
        ),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    let s = prepare(&boxed(named)).unwrap();
    let c = &s.elements.centroid;
    let n = c.len() as u32;
    let holds = |name: &str, f: &dyn Fn(DVec3) -> bool| {
        let ids = set(&s, name);
        let want: Vec<u32> = (0..n).filter(|&k| f(c[k as usize])).collect();
        assert_eq!(ids, &want[..], "{name}");
        assert!(!ids.is_empty(), "{name}");
    };
    let top_wall = |k: usize| {
        s.cells
            .faces(k)
            .any(|f| s.cells.face_neighbour[f] == WALL_Y_MAX)
    };
    let tops: Vec<u32> = (0..n).filter(|&k| top_wall(k as usize)).collect();
    assert_eq!(set(&s, "top_face"), &tops[..], "the faces on the top wall");
    let centre = DVec3::splat(0.025);
    holds("core", &|p| (p - centre).length() <= 0.01);
    let off_line = |p: DVec3| DVec3::new(0.0, p.y - 0.05, p.z - 0.025).length();
    holds("edge", &|p| off_line(p) <= 0.006);
    holds("core_or_edge", &|p| {
        (p - centre).length() <= 0.01 || off_line(p) <= 0.006
    });
    let edge_not_top: Vec<u32> = (set(&s, "edge").iter().copied())
        .filter(|k| !tops.contains(k))
        .collect();
    assert_eq!(set(&s, "edge_not_top"), &edge_not_top[..]);
    holds("corner", &|p| p.cmple(DVec3::splat(0.01)).all());
    holds("mid_layer", &|p| (p.z - 0.025).abs() <= 0.004);
    // The built-in layers are the same near_plane selection along y.
    let d = 2.0 * s.packing.mean_radius;
    let bottom: Vec<u32> = (0..n).filter(|&k| c[k as usize].y <= d).collect();
    assert_eq!(s.sets.bottom, bottom);

    // Names in elements.csv (`;`-separated), 0/1 arrays in cells.vtu, and
    // the sets back from the specimen file.
    let labels = s.sets.labels(c.len());
    let k = set(&s, "core")[0] as usize;
    assert!(labels[k].split(';').any(|l| l == "core"), "{}", labels[k]);
    let t = tops[0] as usize;
    assert!(labels[t].split(';').any(|l| l == "top") && labels[t].contains("top_face"));
    let mut vtu = Vec::new();
    s.write_vtu(&mut vtu).unwrap();
    let vtu = String::from_utf8(vtu).unwrap();
    assert!(vtu.contains("Name=\"set_edge_not_top\""));
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("s.specimen");
    s.save(&file).unwrap();
    assert_eq!(Specimen::load(&file).unwrap(), s);
}

#[test]
fn empty_sets_and_bad_names_are_refused_with_their_paths() {
    let far = SelectorSpec::NearPoint {
        point: [1.0, 1.0, 1.0],
        distance: 0.01,
    };
    let named = [("nowhere".to_string(), far)].into();
    match prepare(&boxed(named)) {
        Err(GeometryError::Invalid(e)) => {
            assert_eq!(e[0].path, "specimen.sets.named.nowhere");
            assert!(e[0].reason.contains("no element"));
        }
        other => panic!("{other:?}"),
    }
    let ok = SelectorSpec::NearPoint {
        point: [0.0; 3],
        distance: 0.01,
    };
    let named = [
        ("top".to_string(), ok.clone()),
        ("a;b".to_string(), ok),
        (
            "bad".to_string(),
            SelectorSpec::Surface {
                direction: [0.0; 3],
                angle: 200.0,
            },
        ),
    ]
    .into();
    let e = boxed(named).validate("specimen");
    let paths: Vec<&str> = e.iter().map(|e| e.path.as_str()).collect();
    assert_eq!(
        paths,
        [
            "specimen.sets.named.a;b",
            "specimen.sets.named.bad.direction",
            "specimen.sets.named.bad.angle",
            "specimen.sets.named.top",
        ]
    );
}
