//! Prepared specimens: notched tiling, bonds and facets, sets, specimen file
//! round trip and refusals, output files, VTK reader, byte-identical output
//! for 1 and 2 threads, input validation.

use crate::common;

use std::path::Path;
use std::sync::OnceLock;

use dem_geometry::shape::Shape;
use dem_geometry::specimen::Domain;
use dem_geometry::{
    DomainSpec, GeometryError, InputError, NOTCH_FACE, PackingSpec, Relaxation, SPECIMEN_FILE,
    SetsSpec, Specimen, SpecimenSpec, assemble, pack, prepare, radical_voronoi,
};

const N: usize = 2000;

fn prism_spec(n: usize) -> SpecimenSpec {
    SpecimenSpec::model_prism(n)
}

/// The 2,000-sphere prism, prepared once for the tests of this file.
fn prism() -> &'static Specimen {
    static S: OnceLock<Specimen> = OnceLock::new();
    S.get_or_init(|| prepare(&prism_spec(N)).expect("prepares"))
}

#[test]
fn notched_cells_tile_the_box_minus_the_removed_cells() {
    let spec = prism_spec(N);
    let shape = Shape::build(&spec.domain, Path::new("."), "specimen.domain").unwrap();
    let domain = Domain::from_spec(&spec, &shape);
    let p = pack(&spec.packing, domain.box_min, domain.box_max).unwrap();
    let t = radical_voronoi(&p.centre, &p.radius, domain.box_min, domain.box_max).unwrap();
    let s = assemble(&spec, domain.clone(), &shape, &p, &t).unwrap();
    let removed: f64 = (0..p.centre.len())
        .filter(|&k| domain.in_notch(p.centre[k]))
        .map(|k| t.volume[k])
        .sum();
    let kept: f64 = s.elements.volume.iter().sum();
    let vb = domain.box_volume();
    assert!(removed > 0.0 && s.packing.removed_in_notches > 0);
    assert!(
        ((kept + removed) / vb - 1.0).abs() < 1e-9,
        "kept {kept} removed {removed} box {vb}"
    );
    assert!((kept / (vb - removed) - 1.0).abs() < 1e-9);
    assert_eq!(s, *prism(), "assemble = prepare");
}

#[test]
fn prism_has_the_model_geometry() {
    let s = prism();
    let d = &s.domain;
    assert_eq!(d.box_max.to_array(), [0.060, 0.050, 0.050]);
    assert_eq!(d.notches.len(), 2);
    assert!((d.net_section_area - 0.050 * 0.050).abs() < 1e-15);
    assert!((d.gauge_length - 0.035).abs() < 1e-12);
    // No kept sphere centre in a notch; removed ones counted.
    for c in &s.elements.sphere_centre {
        assert!(!d.in_notch(*c));
    }
    assert_eq!(s.packing.elements + s.packing.removed_in_notches, N);
    assert!((s.packing.coordination - 6.2).abs() <= 0.1);
    s.check_consistency().unwrap();
}

#[test]
fn every_bond_has_a_facet_with_its_area() {
    let s = prism();
    let c = &s.cells;
    let b = &s.bonds;
    assert!(b.len() > 2 * s.elements.len());
    for k in 0..b.len() {
        let (i, j) = (b.i[k] as usize, b.j[k] as usize);
        let fi = c.faces(i).find(|&f| c.face_neighbour[f] == j as i64);
        let fj = c.faces(j).find(|&f| c.face_neighbour[f] == i as i64);
        let (fi, fj) = (fi.expect("facet from i"), fj.expect("facet from j"));
        let mean = 0.5 * (c.face_area[fi] + c.face_area[fj]);
        assert!((b.a_vorono[k] - mean).abs() <= 1e-12 * mean);
        assert!((c.face_area[fi] - c.face_area[fj]).abs() <= 1e-9 * mean);
        // L0 is the centroid distance; the free length carries the overlap.
        let l0 = (s.elements.centroid[j] - s.elements.centroid[i]).length();
        assert!((b.l0[k] - l0).abs() <= 1e-15 * l0);
        let d = (s.elements.sphere_centre[j] - s.elements.sphere_centre[i]).length();
        let rs = s.elements.radius[i] + s.elements.radius[j];
        let free = if d < rs { l0 * rs / d } else { l0 };
        assert!((b.l0_free[k] - free).abs() <= 1e-14 * l0);
        assert!((b.r_mean[k] - 0.5 * rs).abs() <= 1e-15 * rs);
    }
    assert!((b.r_beam(0, 0.6) - 0.6 * b.r_mean[0]).abs() < 1e-18);
    assert!((b.a_beam(0, 0.6) - std::f64::consts::PI * b.r_beam(0, 0.6).powi(2)).abs() < 1e-18);
    // Faces towards removed cells are marked, and count as free surface.
    let notch_faces = c
        .face_neighbour
        .iter()
        .filter(|&&nb| nb == NOTCH_FACE)
        .count();
    assert!(notch_faces > 0);
    for e in 0..s.elements.len() {
        let free: f64 = c
            .faces(e)
            .filter(|&f| c.face_neighbour[f] < 0)
            .map(|f| c.face_area[f])
            .sum();
        assert!((free - s.elements.boundary_area[e]).abs() <= 1e-15 + 1e-12 * free);
    }
}

#[test]
fn sets_are_selected_by_position() {
    let s = prism();
    let d = 2.0 * s.packing.mean_radius;
    let y = |k: u32| s.elements.centroid[k as usize].y;
    let sets = &s.sets;
    for (name, ids) in sets.builtin() {
        assert!(!ids.is_empty(), "{name} empty");
        assert!(ids.windows(2).all(|w| w[0] < w[1]), "{name} not sorted");
    }
    assert!(sets.bottom.iter().all(|&k| y(k) <= d));
    assert!(sets.top.iter().all(|&k| y(k) >= 0.050 - d));
    let (lo, hi) = (0.025 - 0.0175, 0.025 + 0.0175);
    assert!(sets.gauge_low.iter().all(|&k| (y(k) - lo).abs() <= 0.5 * d));
    assert!(
        sets.gauge_high
            .iter()
            .all(|&k| (y(k) - hi).abs() <= 0.5 * d)
    );
    // Complete: no element of the layer is missing from its set.
    let n_bottom = (0..s.elements.len() as u32).filter(|&k| y(k) <= d).count();
    assert_eq!(n_bottom, sets.bottom.len());
    // Labels.
    let labels = sets.labels(s.elements.len());
    assert_eq!(labels[sets.bottom[0] as usize], "bottom");
    assert_eq!(labels[sets.gauge_high[0] as usize], "gauge_high");
    assert_eq!(
        labels.iter().filter(|l| l.is_empty()).count()
            + sets.bottom.len()
            + sets.top.len()
            + sets.gauge_low.len()
            + sets.gauge_high.len(),
        s.elements.len()
    );
}

#[test]
fn elements_have_consistent_mass_properties() {
    let s = prism();
    let el = &s.elements;
    for k in 0..el.len() {
        assert!(el.volume[k] > 0.0);
        let m = el.inertia[k];
        assert!(m.x > 0.0 && m.x <= m.y && m.y <= m.z);
        assert!((el.orientation[k].length() - 1.0).abs() < 1e-12);
        // The centroid sits near the sphere centre (within a radius).
        assert!((el.centroid[k] - el.sphere_centre[k]).length() < el.radius[k]);
    }
}

#[test]
fn save_load_round_trip() {
    let s = prism();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.dem");
    s.save(&path).unwrap();
    let back = Specimen::load(&path).unwrap();
    assert_eq!(*s, back);
    // Saving again gives the same bytes.
    let path2 = dir.path().join("b.dem");
    back.save(&path2).unwrap();
    assert_eq!(
        std::fs::read(&path).unwrap(),
        std::fs::read(&path2).unwrap()
    );
}

fn load_err(bytes: &[u8]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("x.dem");
    std::fs::write(&path, bytes).unwrap();
    match Specimen::load(&path) {
        Err(e @ GeometryError::Format { .. }) => e.to_string(),
        other => panic!("expected a format error, got {other:?}"),
    }
}

/// Re-stamps the checksum of a modified file.
fn fix_crc(bytes: &mut [u8]) {
    let crc = crc32fast::hash(&bytes[32..]);
    bytes[24..28].copy_from_slice(&crc.to_le_bytes());
}

#[test]
fn load_refuses_corrupt_truncated_wrong_version_and_inconsistent_files() {
    let s = prism();
    let good = s.to_bytes();

    let mut flipped = good.clone();
    let k = flipped.len() / 2;
    flipped[k] ^= 0x40;
    assert!(load_err(&flipped).contains("corrupt"));

    let truncated = &good[..good.len() - 100];
    assert!(load_err(truncated).contains("truncated"));
    assert!(load_err(&good[..10]).contains("shorter than"));

    // A version this build does not write (the version before it: files of
    // format 2 have no named sets).
    let mut version = good.clone();
    version[8..12].copy_from_slice(&2u32.to_le_bytes());
    let e = load_err(&version);
    assert!(e.contains("version 2") && e.contains("version 3"), "{e}");
    version[8..12].copy_from_slice(&4u32.to_le_bytes());
    let e = load_err(&version);
    assert!(e.contains("version 4") && e.contains("version 3"), "{e}");

    let mut magic = good.clone();
    magic[0] = b'X';
    assert!(load_err(&magic).contains("magic"));

    let mut extra = good.clone();
    extra.extend_from_slice(b"junk");
    assert!(load_err(&extra).contains("after the payload"));

    // Inconsistent content with a valid checksum: a bond to a missing element.
    let mut bad = s.clone();
    bad.bonds.j[0] = s.elements.len() as u32 + 5;
    let mut bytes = bad.to_bytes();
    fix_crc(&mut bytes);
    let e = load_err(&bytes);
    assert!(e.contains("bond 0"), "{e}");

    // A tensile prestrain (l0_free < l0) is refused.
    let mut bad = s.clone();
    bad.bonds.l0_free[3] = 0.999 * bad.bonds.l0[3];
    let e = load_err(&bad.to_bytes());
    assert!(e.contains("bond 3") && e.contains("l0_free"), "{e}");

    let mut bad = s.clone();
    bad.elements.volume.pop();
    let e = load_err(&bad.to_bytes());
    assert!(e.contains("elements.volume"), "{e}");

    // A file that does not exist: an I/O error naming it.
    let e = Specimen::load(Path::new("/nonexistent/dir/x.dem")).unwrap_err();
    assert!(
        matches!(e, GeometryError::Io { .. }) && e.to_string().contains("/nonexistent/dir/x.dem")
    );
}

#[test]
fn output_files_have_headers_and_one_row_per_item() {
    let s = prism();
    let dir = tempfile::tempdir().unwrap();
    s.write_files(dir.path(), 2400.0, 0.6).unwrap();
    let elements = std::fs::read_to_string(dir.path().join("elements.csv")).unwrap();
    let mut lines = elements.lines();
    assert_eq!(
        lines.next(),
        Some("id,x,y,z,sphere_x,sphere_y,sphere_z,radius,volume,mass,set")
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), s.elements.len());
    let first: Vec<&str> = rows[0].split(',').collect();
    assert_eq!(first.len(), 11);
    assert_eq!(first[0], "0");
    let sphere_x: f64 = first[4].parse().unwrap();
    assert_eq!(sphere_x, s.elements.sphere_centre[0].x);
    let vol: f64 = first[8].parse().unwrap();
    let mass: f64 = first[9].parse().unwrap();
    assert_eq!(vol, s.elements.volume[0]);
    assert!((mass - 2400.0 * vol).abs() <= 1e-15 * mass);

    let bonds = std::fs::read_to_string(dir.path().join("bonds.csv")).unwrap();
    let mut lines = bonds.lines();
    assert_eq!(lines.next(), Some("i,j,l0,r_beam,a_beam,a_vorono"));
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), s.bonds.len());
    let first: Vec<f64> = rows[0].split(',').map(|x| x.parse().unwrap()).collect();
    assert_eq!(first[2], s.bonds.l0[0]);
    assert_eq!(first[3], s.bonds.r_beam(0, 0.6));
    assert_eq!(first[5], s.bonds.a_vorono[0]);

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("specimen.json")).unwrap())
            .unwrap();
    assert_eq!(json["box_min"], serde_json::json!([0.0, 0.0, 0.0]));
    assert_eq!(json["box_max"], serde_json::json!([0.06, 0.05, 0.05]));
    assert_eq!(json["notches"].as_array().unwrap().len(), 2);
    assert_eq!(json["counts"]["elements"], s.elements.len());
    assert_eq!(json["counts"]["bonds"], s.bonds.len());
    assert_eq!(json["counts"]["spheres"], N);
    assert!(json["packing"]["coordination"].as_f64().is_some());
    assert!(json["packing"]["porosity"].as_f64().is_some());
    for key in [
        "interpenetration_mean",
        "interpenetration_max",
        "interpenetration_std",
        "interpenetration_p01",
        "interpenetration_p50",
        "interpenetration_p99",
        "contact_fraction",
        "interpenetration_mean_bonds",
        "gap_max",
    ] {
        assert!(json["packing"][key].as_f64().is_some(), "{key}");
    }
    assert!(json["packing"]["relaxation_iterations"].as_u64().is_some());
    assert_eq!(json["spec"]["packing"]["relaxation"], "dynamic");
    assert_eq!(json["specimen_file"], SPECIMEN_FILE);

    // The reloadable file is next to them.
    let back = Specimen::load(&dir.path().join(SPECIMEN_FILE)).unwrap();
    assert_eq!(back, *s);
    // Atomic writes leave no temporary files behind.
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert_eq!(names.len(), 5, "{names:?}");
}

#[test]
fn vtu_loads_in_a_vtk_reader() {
    if !common::have_tool("python3 with meshio", "python3", &["-c", "import meshio"]) {
        return;
    }
    let s = prism();
    let dir = tempfile::tempdir().unwrap();
    s.write_files(dir.path(), 2400.0, 0.6).unwrap();
    let script = format!(
        "import meshio, numpy as np\n\
         m = meshio.read({:?})\n\
         n = sum(len(c.data) for c in m.cells)\n\
         ids = np.concatenate(m.cell_data['id'])\n\
         vol = np.concatenate(m.cell_data['volume'])\n\
         assert all(c.type.startswith('polyhedron') for c in m.cells)\n\
         print(n, len(m.points), int((np.sort(ids) == np.arange(n)).all()), repr(float(vol.sum())))\n",
        dir.path().join("cells.vtu")
    );
    let out = std::process::Command::new("python3")
        .args(["-c", &script])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let w: Vec<&str> = text.split_whitespace().collect();
    assert_eq!(w[0].parse::<usize>().unwrap(), s.elements.len());
    assert_eq!(w[1].parse::<usize>().unwrap(), s.cells.vertices.len());
    assert_eq!(w[2], "1");
    let vol: f64 = w[3].parse().unwrap();
    let ours: f64 = s.elements.volume.iter().sum();
    assert!((vol / ours - 1.0).abs() < 1e-12);
}

#[test]
fn same_seed_gives_byte_identical_files_with_1_and_2_threads() {
    let mut spec = prism_spec(1200);
    spec.packing.interpenetration = 1.5e-4;
    spec.packing.seed = 9;
    let dirs = [tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap()];
    for (threads, dir) in [1usize, 2].into_iter().zip(&dirs) {
        common::with_threads(threads, || {
            prepare(&spec)
                .unwrap()
                .write_files(dir.path(), 2400.0, 0.6)
                .unwrap();
        });
    }
    for name in [
        "elements.csv",
        "bonds.csv",
        "specimen.json",
        "cells.vtu",
        SPECIMEN_FILE,
    ] {
        let a = std::fs::read(dirs[0].path().join(name)).unwrap();
        let b = std::fs::read(dirs[1].path().join(name)).unwrap();
        assert!(a == b, "{name} differs between 1 and 2 threads");
    }
}

#[test]
fn prestress_rest_lengths_give_no_tensile_prestrain_for_either_relaxation() {
    for relaxation in [Relaxation::Dynamic, Relaxation::UniformShrink] {
        let mut spec = prism_spec(1500);
        spec.packing.interpenetration = 1.5e-4;
        spec.packing.relaxation = relaxation;
        spec.packing.seed = 4;
        let s = prepare(&spec).unwrap();
        s.check_consistency().unwrap();
        let (b, el) = (&s.bonds, &s.elements);
        let mut gaps = 0usize;
        for k in 0..b.len() {
            let (i, j) = (b.i[k] as usize, b.j[k] as usize);
            assert!(b.l0_free[k] >= b.l0[k], "{relaxation:?} bond {k}");
            let d = (el.sphere_centre[j] - el.sphere_centre[i]).length();
            if d >= el.radius[i] + el.radius[j] {
                // A pair with a gap is not interpenetrating: no prestrain.
                assert_eq!(b.l0_free[k], b.l0[k]);
                gaps += 1;
            } else {
                assert!(b.l0_free[k] > b.l0[k]);
            }
        }
        let p = &s.packing;
        // The kept bonds open about as often as all of the packing's.
        let open = gaps as f64 / b.len() as f64;
        assert!(
            (open - (1.0 - p.contact_fraction)).abs() < 0.05,
            "{relaxation:?}: {open} vs {}",
            p.contact_fraction
        );
        assert!(p.interpenetration_p01 <= p.interpenetration_p50);
        assert!(p.interpenetration_p50 <= p.interpenetration_p99);
        assert!(p.interpenetration_p99 <= p.interpenetration_max);
        assert!(p.gap_max >= 0.0 && p.interpenetration_mean_bonds < p.interpenetration_mean);
        match relaxation {
            Relaxation::Dynamic => {
                assert!(p.interpenetration_mean <= 1.5e-4 && p.relaxation_steps > 1);
                assert!(p.contact_fraction > 0.6 && p.interpenetration_std < 1.5e-4);
            }
            Relaxation::UniformShrink => {
                assert!((p.interpenetration_mean_bonds - 1.5e-4).abs() < 1e-12);
                assert!(p.interpenetration_std > 1e-3 && p.relaxation_iterations == 0);
            }
        }
    }
}

/// The generators in `elements.csv` rebuild the cells: `voro++ -r` on its
/// `sphere_x`, `sphere_y`, `sphere_z` and `radius` columns, in the box of
/// a box specimen, gives its cell volumes (the `volume` column) to
/// voro++'s six printed digits.
#[test]
fn elements_csv_generators_rebuild_the_cells_with_voro_plus_plus() {
    if !common::have_tool("voro++", "voro++", &["-h"]) {
        return;
    }
    let (size, origin) = ([0.02, 0.03, 0.02], [0.01, -0.01, 0.0]);
    let spec = SpecimenSpec {
        domain: DomainSpec::Box { size, origin },
        packing: PackingSpec::with_elements(500),
        sets: SetsSpec::default(),
        edits: Default::default(),
        boundary: Default::default(),
        rotation: None,
    };
    let s = prepare(&spec).unwrap();
    let dir = tempfile::tempdir().unwrap();
    s.write_files(dir.path(), 2400.0, 0.6).unwrap();
    let text = std::fs::read_to_string(dir.path().join("elements.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (gx, gy, gz, r, v) = (
        col("sphere_x"),
        col("sphere_y"),
        col("sphere_z"),
        col("radius"),
        col("volume"),
    );
    let points = dir.path().join("generators.txt");
    let mut volume = Vec::new();
    let mut input = String::new();
    for line in lines {
        let w: Vec<&str> = line.split(',').collect();
        input += &format!("{} {} {} {} {}\n", w[0], w[gx], w[gy], w[gz], w[r]);
        volume.push(w[v].parse::<f64>().unwrap());
    }
    std::fs::write(&points, input).unwrap();
    let bound = |k: usize| {
        [
            format!("{:e}", origin[k]),
            format!("{:e}", origin[k] + size[k]),
        ]
    };
    let st = std::process::Command::new("voro++")
        .args(["-r", "-c", "%i %v"])
        .args(bound(0))
        .args(bound(1))
        .args(bound(2))
        .arg(&points)
        .status()
        .unwrap();
    assert!(st.success());
    let out = std::fs::read_to_string(dir.path().join("generators.txt.vol")).unwrap();
    let mut seen = 0;
    for line in out.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        let (i, theirs): (usize, f64) = (w[0].parse().unwrap(), w[1].parse().unwrap());
        assert!(
            (theirs - volume[i]).abs() <= 6e-6 * volume[i],
            "cell {i}: voro++ {theirs}, elements.csv {}",
            volume[i]
        );
        seen += 1;
    }
    assert_eq!(seen, volume.len());
}

#[test]
fn box_domain_has_no_notches() {
    let spec = SpecimenSpec {
        domain: DomainSpec::Box {
            size: [0.02, 0.03, 0.02],
            origin: [0.0; 3],
        },
        packing: PackingSpec::with_elements(600),
        sets: SetsSpec::default(),
        edits: Default::default(),
        boundary: Default::default(),
        rotation: None,
    };
    let s = prepare(&spec).unwrap();
    assert!(s.domain.notches.is_empty());
    assert_eq!(s.elements.len(), 600);
    assert!((s.domain.net_section_area - 0.02 * 0.02).abs() < 1e-18);
    let v: f64 = s.elements.volume.iter().sum();
    assert!((v / (0.02 * 0.03 * 0.02) - 1.0).abs() < 1e-9);
    assert!(s.cells.face_neighbour.iter().all(|&nb| nb != NOTCH_FACE));
}

fn paths(errors: &[InputError]) -> Vec<&str> {
    errors.iter().map(|e| e.path.as_str()).collect()
}

#[test]
fn invalid_specs_report_every_problem_with_its_path() {
    let mut spec = prism_spec(5000);
    assert!(spec.validate("specimen").is_empty());
    spec.domain = DomainSpec::DoubleNotchedPrism {
        width: 0.06,
        height: -0.05,
        thickness: f64::NAN,
        notch_depth: 0.04,
        notch_width: 0.0,
    };
    spec.packing.elements = 3;
    spec.packing.radius_spread = 1.0;
    spec.packing.coordination = 9.0;
    spec.packing.interpenetration = -1e-4;
    spec.sets.platen_layer = 0.0;
    spec.sets.gauge_layer = f64::INFINITY;
    let e = spec.validate("specimen");
    let p = paths(&e);
    for want in [
        "specimen.domain.height",
        "specimen.domain.thickness",
        "specimen.domain.notch_depth",
        "specimen.domain.notch_width",
        "specimen.packing.elements",
        "specimen.packing.radius_spread",
        "specimen.packing.coordination",
        "specimen.packing.interpenetration",
        "specimen.sets.platen_layer",
        "specimen.sets.gauge_layer",
    ] {
        assert!(p.contains(&want), "{want} missing from {p:?}");
    }
    let nd = e
        .iter()
        .find(|x| x.path == "specimen.domain.notch_depth")
        .unwrap();
    assert!(
        nd.reason.contains("width/2") && nd.reason.contains("0.04"),
        "{}",
        nd.reason
    );
    assert_eq!(
        nd.to_string(),
        format!("specimen.domain.notch_depth: {}", nd.reason)
    );
    // prepare refuses it with all the errors.
    match prepare(&spec) {
        Err(GeometryError::Invalid(all)) => assert_eq!(all, spec.validate("specimen")),
        other => panic!("{other:?}"),
    }

    // Gauge length: longer than the notch width, shorter than the height.
    let mut spec = prism_spec(5000);
    spec.sets.gauge_length = Some(0.002);
    let e = spec.validate("");
    assert_eq!(paths(&e), ["sets.gauge_length"]);
    assert!(e[0].reason.contains("notch width"));
    spec.sets.gauge_length = Some(0.06);
    assert_eq!(paths(&spec.validate("")), ["sets.gauge_length"]);

    // Box sizes.
    let spec = SpecimenSpec {
        domain: DomainSpec::Box {
            size: [0.01, 0.0, -1.0],
            origin: [0.0; 3],
        },
        packing: PackingSpec::with_elements(100),
        sets: SetsSpec::default(),
        edits: Default::default(),
        boundary: Default::default(),
        rotation: None,
    };
    assert_eq!(
        paths(&spec.validate("s")),
        ["s.domain.size[1]", "s.domain.size[2]"]
    );

    // Platen layers thicker than half the specimen (few, large spheres).
    let mut spec = prism_spec(60);
    spec.sets.platen_layer = 3.0;
    let e = spec.validate("");
    assert_eq!(paths(&e), ["sets.platen_layer"], "{e:?}");
}

#[test]
fn specimen_json_parses_with_defaults_and_refuses_unknown_fields() {
    let spec: SpecimenSpec = serde_json::from_str(
        r#"{"domain": {"kind": "double_notched_prism"}, "packing": {"elements": 5000}}"#,
    )
    .unwrap();
    assert_eq!(spec, SpecimenSpec::model_prism(5000));
    let spec: SpecimenSpec = serde_json::from_str(
        r#"{"domain": {"kind": "box", "size": [0.1, 0.2, 0.1]},
            "packing": {"elements": 100, "radius_spread": 0.2, "coordination": 6.0,
                        "interpenetration": 1.5e-4, "seed": 3},
            "sets": {"platen_layer": 2.0, "gauge_length": 0.1, "gauge_layer": 0.5}}"#,
    )
    .unwrap();
    assert_eq!(spec.packing.seed, 3);
    assert_eq!(spec.packing.relaxation, Relaxation::Dynamic);
    assert_eq!(spec.sets.gauge_length, Some(0.1));
    for (text, want) in [
        ("dynamic", Relaxation::Dynamic),
        ("uniform_shrink", Relaxation::UniformShrink),
    ] {
        let spec: SpecimenSpec = serde_json::from_str(&format!(
            r#"{{"domain": {{"kind": "double_notched_prism"}},
                "packing": {{"elements": 100, "relaxation": "{text}"}}}}"#
        ))
        .unwrap();
        assert_eq!(spec.packing.relaxation, want);
        let back = serde_json::to_value(&spec).unwrap();
        assert_eq!(back["packing"]["relaxation"], text);
    }
    for bad in [
        r#"{"domain": {"kind": "box", "size": [1, 1, 1], "extra": 1}, "packing": {"elements": 100}}"#,
        r#"{"domain": {"kind": "sphere"}, "packing": {"elements": 100}}"#,
        r#"{"domain": {"kind": "box", "size": [1, 1, 1]}, "packing": {"elements": 100, "seeds": 1}}"#,
        r#"{"domain": {"kind": "box", "size": [1, 1, 1]}, "packing": {"elements": 100}, "other": 1}"#,
        r#"{"domain": {"kind": "box", "size": [1, 1, 1]}, "packing": {"elements": 100, "relaxation": "shrink"}}"#,
    ] {
        assert!(serde_json::from_str::<SpecimenSpec>(bad).is_err(), "{bad}");
    }
    // A JSON Schema exists for the case schema.
    let schema = schemars::schema_for!(SpecimenSpec);
    let text = serde_json::to_string(&schema).unwrap();
    assert!(text.contains("double_notched_prism") && text.contains("interpenetration"));
    assert!(text.contains("uniform_shrink") && text.contains("dynamic"));
}

/// The paper-size specimen (docs/model.md section 8), both relaxation targets. Slow in
/// debug builds; run with
/// `cargo test --release -p dem-geometry --test it specimen:: -- --ignored`.
#[test]
#[ignore]
fn paper_size_prism_5000() {
    for (target, relaxation) in [
        (0.0, Relaxation::Dynamic),
        (1.5e-4, Relaxation::Dynamic),
        (0.0, Relaxation::UniformShrink),
        (1.5e-4, Relaxation::UniformShrink),
    ] {
        let mut spec = prism_spec(5000);
        spec.packing.interpenetration = target;
        spec.packing.relaxation = relaxation;
        let (s, t) = dem_geometry::prepare_timed(&spec, std::path::Path::new(".")).unwrap();
        assert!((s.packing.coordination - 6.2).abs() <= 0.1);
        match relaxation {
            Relaxation::Dynamic => {
                let stop = target.max(dem_geometry::packing::ZERO_INTERPENETRATION);
                assert!(s.packing.interpenetration_mean <= stop);
                assert!(s.packing.interpenetration_mean >= 0.75 * target);
            }
            Relaxation::UniformShrink => {
                assert!(s.packing.interpenetration_mean_bonds <= target);
                assert!(s.packing.interpenetration_mean_bonds >= target - 1e-12);
            }
        }
        println!(
            "{relaxation:?}: prepared in {:.3} s (packing {:.3} s)",
            t.total, t.packing
        );
        let v: f64 = s.elements.volume.iter().sum();
        assert!(v < s.domain.box_volume());
        s.check_consistency().unwrap();
        println!(
            "target {target}: elements {}, bonds {}, Z {:.4}, bond Z {:.4}, interpenetration {:.3e}, porosity {:.4}",
            s.elements.len(),
            s.bonds.len(),
            s.packing.coordination,
            s.packing.bond_coordination,
            s.packing.interpenetration_mean,
            s.packing.porosity
        );
    }
}
