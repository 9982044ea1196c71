//! Radical Voronoi tessellation (docs/model.md section 1): tiling, facet symmetry,
//! lattices with exact cells, mass properties against parry3d, and
//! cell-by-cell agreement with `voro++ -r`.

use crate::common;

use std::io::Write;

use dem_geometry::{PackingSpec, Tessellation, pack, principal_axes, radical_voronoi};
use glam::{DMat3, DVec3};

fn box_volume(lo: DVec3, hi: DVec3) -> f64 {
    let e = hi - lo;
    e.x * e.y * e.z
}

/// A packing of `n` spheres in a 3 x 2 x 2 box (the packer's output is the
/// realistic polydisperse input of the tessellation).
fn packing(n: usize, seed: u64) -> (Vec<DVec3>, Vec<f64>, Vec<[u32; 2]>, DVec3) {
    let hi = DVec3::new(3.0, 2.0, 2.0);
    let mut spec = PackingSpec::with_elements(n);
    spec.seed = seed;
    let p = pack(&spec, DVec3::ZERO, hi).expect("packs");
    (p.centre, p.radius, p.bonds, hi)
}

/// Checks the facets of `t` pairwise: the face of i made by j has the area of
/// the face of j made by i (to `tol` times the mean face area); a face present
/// on one side only must be smaller than that.
fn check_symmetric_facets(t: &Tessellation, tol: f64) {
    let mean_area = t.cells.face_area.iter().sum::<f64>() / t.cells.face_area.len() as f64;
    for i in 0..t.len() {
        for f in t.cells.faces(i) {
            let j = t.cells.face_neighbour[f];
            if j < 0 {
                continue;
            }
            let other = t.cells.facet_area(j as usize, i as i64).unwrap_or(0.0);
            let diff = (t.cells.face_area[f] - other).abs();
            assert!(
                diff <= tol * mean_area,
                "facet {i}-{j}: area {} from {i}, {other} from {j}",
                t.cells.face_area[f]
            );
        }
    }
}

#[test]
fn packed_cells_tile_the_box_with_symmetric_facets() {
    let (c, r, bonds, hi) = packing(1500, 1);
    let t = radical_voronoi(&c, &r, DVec3::ZERO, hi).unwrap();
    let total: f64 = t.volume.iter().sum();
    let vb = box_volume(DVec3::ZERO, hi);
    assert!((total / vb - 1.0).abs() < 1e-9, "sum {total} box {vb}");
    check_symmetric_facets(&t, 1e-9);
    // Every contact pair of the packing shares a facet (docs/model.md sections 1, 1.4).
    for &[i, j] in &bonds {
        assert!(
            t.cells.facet_area(i as usize, j as i64).is_some(),
            "no facet {i}-{j}"
        );
        assert!(
            t.cells.facet_area(j as usize, i as i64).is_some(),
            "no facet {j}-{i}"
        );
    }
    // About 14 facets per cell in a random packing, ~6 of them bonds.
    let faces = t.cells.face_area.len() as f64 / t.len() as f64;
    assert!((11.0..17.0).contains(&faces), "{faces} faces per cell");
    // Walls: each face of a cell on the box boundary lies in the box face.
    for i in 0..t.len() {
        for f in t.cells.faces(i) {
            let nb = t.cells.face_neighbour[f];
            if nb < 0 {
                let axis = ((-nb - 1) / 2) as usize;
                let at = if (-nb - 1) % 2 == 0 { 0.0 } else { hi[axis] };
                for &k in t.cells.face(f) {
                    assert!((t.cells.vertices[k as usize][axis] - at).abs() < 1e-12);
                }
            }
        }
    }
}

#[test]
fn simple_cubic_lattice_gives_unit_cubes() {
    let (n, a) = (5usize, 0.7);
    let mut c = Vec::new();
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                c.push(DVec3::new(x as f64 + 0.5, y as f64 + 0.5, z as f64 + 0.5) * a);
            }
        }
    }
    let r = vec![0.5 * a; c.len()];
    let hi = DVec3::splat(n as f64 * a);
    let t = radical_voronoi(&c, &r, DVec3::ZERO, hi).unwrap();
    for (i, ci) in c.iter().enumerate() {
        assert!(
            (t.volume[i] - a.powi(3)).abs() < 1e-13,
            "cell {i}: {}",
            t.volume[i]
        );
        assert_eq!(t.cells.faces(i).len(), 6, "cell {i}");
        for f in t.cells.faces(i) {
            assert!((t.cells.face_area[f] - a * a).abs() < 1e-13);
            assert_eq!(t.cells.face(f).len(), 4);
        }
        assert!((t.centroid[i] - *ci).length() < 1e-13);
        // Cube of edge a: I = V a^2 / 6 about every axis.
        let (m, _) = principal_axes(t.inertia[i]);
        let expect = a.powi(5) / 6.0;
        assert!((m - DVec3::splat(expect)).abs().max_element() < 1e-13);
    }
}

#[test]
fn bcc_lattice_gives_truncated_octahedra() {
    // Two interpenetrating cubic sublattices of spacing a, shifted by a/2:
    // interior cells are truncated octahedra of volume a^3/2 with 6 squares
    // (edge s = a sqrt(2)/4, area s^2) and 8 regular hexagons (area 3 sqrt(3)/2 s^2).
    let (n, a) = (5usize, 1.3);
    let mut c = Vec::new();
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let p = DVec3::new(x as f64, y as f64, z as f64) * a;
                c.push(p + DVec3::splat(0.25 * a));
                c.push(p + DVec3::splat(0.75 * a));
            }
        }
    }
    // Equal radii (any: the power planes are the bisectors).
    let r = vec![0.3 * a; c.len()];
    let hi = DVec3::splat(n as f64 * a);
    let t = radical_voronoi(&c, &r, DVec3::ZERO, hi).unwrap();
    let total: f64 = t.volume.iter().sum();
    assert!((total / box_volume(DVec3::ZERO, hi) - 1.0).abs() < 1e-12);
    let s = a * 2f64.sqrt() / 4.0;
    let (square, hexagon) = (s * s, 1.5 * 3f64.sqrt() * s * s);
    let mut interior = 0;
    for (i, &p) in c.iter().enumerate() {
        if p.min_element() < a || (hi - p).min_element() < a {
            continue;
        }
        interior += 1;
        assert!(
            (t.volume[i] - 0.5 * a.powi(3)).abs() < 1e-12,
            "cell {i}: {}",
            t.volume[i]
        );
        let mut areas: Vec<(usize, f64)> = t
            .cells
            .faces(i)
            .map(|f| (t.cells.face(f).len(), t.cells.face_area[f]))
            .collect();
        areas.sort_by(|x, y| x.partial_cmp(y).unwrap());
        assert_eq!(areas.len(), 14, "cell {i}");
        for (k, (nv, area)) in areas.iter().enumerate() {
            let (want_nv, want) = if k < 6 { (4, square) } else { (6, hexagon) };
            assert_eq!(*nv, want_nv);
            assert!((area - want).abs() < 1e-12, "cell {i}: {area} vs {want}");
        }
        assert!((t.centroid[i] - p).length() < 1e-12);
        // Truncated octahedron of edge s: isotropic, I = 19/24 V s^2 per unit
        // density (checked by Monte Carlo: 0.79167).
        let (m, _) = principal_axes(t.inertia[i]);
        let expect = t.volume[i] * 19.0 * s * s / 24.0;
        assert!(
            (m - DVec3::splat(expect)).abs().max_element() < 1e-12 * expect,
            "{m} vs {expect}"
        );
    }
    assert_eq!(interior, 2 * 3 * 3 * 3);
}

#[test]
fn mass_properties_match_parry3d() {
    use parry3d_f64::shape::{ConvexPolyhedron, Shape};
    let (c, r, _, hi) = packing(400, 2);
    let t = radical_voronoi(&c, &r, DVec3::ZERO, hi).unwrap();
    for i in (0..t.len()).step_by(7) {
        let v0 = t.cells.vertex_start[i] as usize;
        let v1 = t.cells.vertex_start[i + 1] as usize;
        // Local coordinates about the centroid (the hull is computed afresh by parry).
        let pts: Vec<_> = t.cells.vertices[v0..v1]
            .iter()
            .map(|v| *v - t.centroid[i])
            .collect();
        let hull = ConvexPolyhedron::from_convex_hull(&pts).expect("convex hull");
        let mp = hull.mass_properties(1.0);
        let scale = t.volume[i];
        assert!(
            (mp.mass() - scale).abs() < 1e-9 * scale,
            "cell {i}: {} vs {scale}",
            mp.mass()
        );
        assert!(
            mp.local_com.length() < 1e-9 * scale.cbrt(),
            "cell {i}: com {:?}",
            mp.local_com
        );
        // Principal moments (parry's principal frame is less accurate than
        // its moments, so compare the moments and the trace).
        let pm = mp.principal_inertia();
        let mut theirs = [pm.x, pm.y, pm.z];
        theirs.sort_by(f64::total_cmp);
        let (ours, _) = principal_axes(t.inertia[i]);
        let tr = ours.x + ours.y + ours.z;
        for (k, th) in theirs.iter().enumerate() {
            assert!(
                (th - ours[k]).abs() < 1e-9 * tr,
                "cell {i}: parry {theirs:?}, ours {ours}"
            );
        }
    }
}

#[test]
fn principal_axes_are_a_proper_rotation_of_the_inertia() {
    let (c, r, _, hi) = packing(300, 5);
    let t = radical_voronoi(&c, &r, DVec3::ZERO, hi).unwrap();
    for i in 0..t.len() {
        let (m, axes) = principal_axes(t.inertia[i]);
        assert!((axes.determinant() - 1.0).abs() < 1e-12);
        assert!(m.x <= m.y && m.y <= m.z && m.x > 0.0);
        let back = axes * DMat3::from_diagonal(m) * axes.transpose();
        let norm = m.z;
        for k in 0..3 {
            assert!((back.col(k) - t.inertia[i].col(k)).length() < 1e-12 * norm);
        }
    }
}

/// One cell of voro++ output: id, volume, (neighbour, area) per face.
type VoroCell = (usize, f64, Vec<(i64, f64)>);

/// Parses voro++ output lines `%i %v %s %n %f`.
fn parse_voro(out: &str) -> Vec<VoroCell> {
    out.lines()
        .map(|line| {
            let w: Vec<&str> = line.split_whitespace().collect();
            let nf: usize = w[2].parse().unwrap();
            let faces = (0..nf)
                .map(|k| (w[3 + k].parse().unwrap(), w[3 + nf + k].parse().unwrap()))
                .collect();
            (w[0].parse().unwrap(), w[1].parse().unwrap(), faces)
        })
        .collect()
}

#[test]
fn agrees_with_voro_plus_plus_cell_by_cell() {
    if !common::have_tool("voro++", "voro++", &["-h"]) {
        return;
    }
    for seed in [3u64, 4] {
        let (c, r, _, hi) = packing(400, seed);
        let t = radical_voronoi(&c, &r, DVec3::ZERO, hi).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("points.txt");
        let mut f = std::fs::File::create(&file).unwrap();
        for (i, (p, rad)) in c.iter().zip(&r).enumerate() {
            writeln!(f, "{i} {:e} {:e} {:e} {:e}", p.x, p.y, p.z, rad).unwrap();
        }
        drop(f);
        let st = std::process::Command::new("voro++")
            .args(["-r", "-c", "%i %v %s %n %f", "0"])
            .arg(format!("{:e}", hi.x))
            .arg("0")
            .arg(format!("{:e}", hi.y))
            .arg("0")
            .arg(format!("{:e}", hi.z))
            .arg(&file)
            .status()
            .unwrap();
        assert!(st.success());
        let out = std::fs::read_to_string(dir.path().join("points.txt.vol")).unwrap();
        let cells = parse_voro(&out);
        assert_eq!(cells.len(), c.len());
        let mean_area = t.cells.face_area.iter().sum::<f64>() / t.cells.face_area.len() as f64;
        for (i, vol, faces) in cells {
            // voro++ prints 6 significant digits (%g): agree to its last digit.
            assert!(
                (vol - t.volume[i]).abs() <= 6e-6 * t.volume[i],
                "cell {i}: voro++ {vol}, ours {}",
                t.volume[i]
            );
            // Neighbour sets, leaving out facets below what voro++ resolves.
            let tiny = 1e-5 * mean_area;
            let mut theirs: Vec<i64> = faces.iter().filter(|f| f.1 > tiny).map(|f| f.0).collect();
            let mut ours: Vec<i64> = t
                .cells
                .faces(i)
                .filter(|&f| t.cells.face_area[f] > tiny)
                .map(|f| t.cells.face_neighbour[f])
                .collect();
            theirs.sort_unstable();
            ours.sort_unstable();
            assert_eq!(theirs, ours, "cell {i}");
            for (nb, area) in faces.iter().filter(|f| f.1 > tiny) {
                let a = t.cells.facet_area(i, *nb).unwrap();
                assert!(
                    (a - area).abs() <= 6e-6 * a + 1e-12 * mean_area,
                    "cell {i} face {nb}: {a} vs {area}"
                );
            }
        }
    }
}

#[test]
fn tessellation_is_thread_independent() {
    let (c, r, _, hi) = packing(1000, 6);
    let t1 = common::with_threads(1, || radical_voronoi(&c, &r, DVec3::ZERO, hi).unwrap());
    let t2 = common::with_threads(2, || radical_voronoi(&c, &r, DVec3::ZERO, hi).unwrap());
    assert_eq!(t1, t2);
}

#[test]
fn centre_outside_the_box_is_an_error() {
    let c = vec![DVec3::splat(0.5), DVec3::new(1.5, 0.5, 0.5)];
    let r = vec![0.5, 0.5];
    let e = radical_voronoi(&c, &r, DVec3::ZERO, DVec3::ONE).unwrap_err();
    assert!(e.to_string().contains("outside the box"), "{e}");
}
