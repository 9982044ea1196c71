//! Time integration on small hand-built scenes: the oscillation period of a
//! bonded pair, energy conservation without damping (no drift, error ~ dt^2),
//! angular momentum of non-spherical cells, what an elastic scene skips, and
//! a lattice large enough for the passes to split across threads stepping
//! bit-identically on 1 and 2 of them.

use dem_beam::{BeamSection, BondAnchors};
use dem_damage::BondMaterial;
use dem_solver::pass::{self, Drive, bond_pass, element_pass, sum_bond_stats, sum_element_stats};
use dem_solver::scene::{
    BondConst, BondLaw, BondLoads, Components, Damping, Elements, Platens, Scene, SceneParams,
    max_frequency,
};
use glam::{DQuat, DVec3};

const E: f64 = 182.29e9;
const NU: f64 = 0.3;
const L0: f64 = 2.5e-3;
const R_BEAM: f64 = 0.75e-3;
const RHO: f64 = 2400.0;

/// Two cells of volume L0^3 (box inertia with the given aspect), bonded along `axis`.
fn pair(axis: DVec3, aspect: DVec3, damage: bool) -> Scene {
    let axis = axis.normalize();
    let m = RHO * L0 * L0 * L0;
    // Box of sides L0 * aspect (normalised to the same volume).
    let sides = aspect / aspect.element_product().cbrt() * L0;
    let inertia = DVec3::new(
        sides.y * sides.y + sides.z * sides.z,
        sides.x * sides.x + sides.z * sides.z,
        sides.x * sides.x + sides.y * sides.y,
    ) * (m / 12.0);
    let q1 = DQuat::from_rotation_x(0.3) * DQuat::from_rotation_y(-0.2);
    let q2 = DQuat::from_rotation_z(0.7);
    let p = vec![
        DVec3::new(0.01, 0.02, -0.01),
        DVec3::new(0.01, 0.02, -0.01) + axis * L0,
    ];
    let elements = Elements::at_rest(
        p.clone(),
        vec![q1, q2],
        vec![m; 2],
        vec![inertia; 2],
        vec![0; 2],
    );
    let section = BeamSection::circular(E, NU, R_BEAM, L0);
    let anchors = BondAnchors::new(p[0], q1, p[1], q2);
    let constant = vec![BondConst::new(
        0,
        1,
        anchors,
        &section,
        R_BEAM,
        1.5 * section.area,
    )];
    let law = if damage {
        let (law, mode_ii) = BondMaterial::paper_table3(E, NU)
            .bond_law(&dem_damage::BondGeometry {
                l0: L0,
                a_beam: section.area,
                a_vorono: 1.5 * section.area,
            })
            .unwrap();
        vec![BondLaw { law, mode_ii }]
    } else {
        vec![]
    };
    let w = max_frequency(&elements, &constant, false);
    let components = Components {
        damage,
        closure: false,
        prestress: false,
        contact: false,
    };
    Scene::from_parts(elements, constant, law, params(components, 0.3 / w))
}

fn params(components: Components, dt: f64) -> SceneParams {
    SceneParams {
        components,
        closure_moments: Default::default(),
        closure_friction: None,
        eq6_norm: true,
        capped_bonds: 0,
        damping: Damping::None,
        platens: Platens::Glued,
        net_section_area: 1.0,
        gauge_length: 1.0,
        height: 1.0,
        dt,
        transit_time: 1.0,
        mass_scaling: 1.0,
        max_mass_factor: 1.0,
        mass_capped_elements: 0,
        critical: 0.8,
    }
}

/// Free dynamics: returns, per step, (elastic + kinetic energy, x2 - x1).
fn run_free(scene: &mut Scene, steps: usize, energy: bool) -> Vec<(f64, DVec3)> {
    let (mut bs, mut es) = (Vec::new(), Vec::new());
    let mut out = Vec::with_capacity(steps);
    for k in 0..steps {
        bond_pass(scene, &mut bs);
        let e_el = if energy {
            pass::elastic_energy(scene)
        } else {
            0.0
        };
        let x2 = scene.elements.position[1] - scene.elements.position[0];
        let drive = Drive {
            platens_active: false,
            top_velocity: 0.0,
            complete_kick: k > 0,
        };
        element_pass(scene, drive, &mut es);
        out.push((e_el + sum_element_stats(&es).kinetic, x2));
    }
    out
}

#[test]
fn axial_oscillation_period_matches_closed_form() {
    let axis = DVec3::new(0.2, 1.0, -0.4).normalize();
    let mut scene = pair(axis, DVec3::ONE, false);
    let w = max_frequency(&scene.elements, &scene.bonds.constant, false);
    scene.params.dt = 0.02 / w;
    let u0 = 1e-7;
    scene.elements.position[1] += axis * u0;
    let steps = 20_000;
    let hist = run_free(&mut scene, steps, false);
    // Axial coordinate relative to rest; upward zero crossings (interpolated).
    let rest = scene.elements.reference_position[1] - scene.elements.reference_position[0];
    let s: Vec<f64> = hist.iter().map(|(_, d)| (*d - rest).dot(axis)).collect();
    let mut crossings = Vec::new();
    for k in 1..s.len() {
        if s[k - 1] < 0.0 && s[k] >= 0.0 {
            crossings.push((k - 1) as f64 + s[k - 1] / (s[k - 1] - s[k]));
        }
    }
    assert!(crossings.len() > 10);
    let period_steps =
        (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    let period = period_steps * scene.params.dt;
    let k = E * std::f64::consts::PI * R_BEAM * R_BEAM / L0;
    let m = RHO * L0 * L0 * L0;
    let expected = 2.0 * std::f64::consts::PI * (m / (2.0 * k)).sqrt();
    // Verlet's phase error at omega dt ~ 0.03 is ~ 4e-5.
    let rel = (period - expected).abs() / expected;
    assert!(rel < 5e-4, "period {period:e} vs {expected:e} ({rel:e})");
}

fn kick_pair(scene: &mut Scene) {
    // A mixed deformation: stretch, shear, bending and twist; spin and velocity.
    scene.elements.position[1] += DVec3::new(3e-8, -5e-8, 4e-8);
    scene.elements.velocity[0] = DVec3::new(0.01, -0.02, 0.005);
    scene.elements.angular_momentum[1] = DVec3::new(1.0, -2.0, 0.5) * 1e-9;
}

fn energy_error(safety: f64, steps: usize) -> (f64, f64) {
    let mut scene = pair(DVec3::new(1.0, 0.3, 0.1), DVec3::new(1.0, 1.3, 0.8), false);
    scene.params.dt *= safety / 0.3;
    kick_pair(&mut scene);
    let h = run_free(&mut scene, steps, true);
    let e0 = h[0].0;
    let max_err = h.iter().map(|(e, _)| (e - e0).abs()).fold(0.0, f64::max) / e0;
    // Secular drift: mean energy over the last tenth against the first tenth.
    let n = steps / 10;
    let first: f64 = h[..n].iter().map(|p| p.0).sum::<f64>() / n as f64;
    let last: f64 = h[steps - n..].iter().map(|p| p.0).sum::<f64>() / n as f64;
    (max_err, (last - first).abs() / e0)
}

#[test]
fn no_energy_drift_and_error_shrinks_as_dt_squared() {
    let (err1, drift1) = energy_error(0.2, 10_000);
    let (err2, drift2) = energy_error(0.1, 20_000);
    assert!(err1 < 1e-2, "energy error {err1:e}");
    assert!(
        drift1 < 0.05 * err1.max(1e-12) + 1e-6,
        "drift {drift1:e} vs error {err1:e}"
    );
    assert!(
        drift2 < 0.05 * err2.max(1e-12) + 1e-6,
        "drift {drift2:e} vs error {err2:e}"
    );
    let ratio = err1 / err2;
    assert!(
        (3.0..5.0).contains(&ratio),
        "halving dt divided the error by {ratio}"
    );
}

#[test]
fn bonded_non_spherical_cells_conserve_angular_momentum() {
    let mut scene = pair(DVec3::new(0.3, -1.0, 0.2), DVec3::new(1.0, 1.6, 0.7), false);
    kick_pair(&mut scene);
    scene.elements.angular_momentum[0] = DVec3::new(-3.0, 0.2, 1.0) * 1e-9;
    let momentum = |s: &Scene| {
        let el = &s.elements;
        (0..2)
            .map(|e| el.position[e].cross(el.velocity[e] * el.mass[e]) + el.angular_momentum[e])
            .fold(DVec3::ZERO, |a, b| a + b)
    };
    let (mut bs, mut es) = (Vec::new(), Vec::new());
    let mut j0 = None;
    for k in 0..10_000 {
        bond_pass(&mut scene, &mut bs);
        element_pass(
            &mut scene,
            Drive {
                platens_active: false,
                top_velocity: 0.0,
                complete_kick: k > 0,
            },
            &mut es,
        );
        // Full-step velocities are those between the two half kicks; after the
        // pass they are half a step ahead, as the angular momenta: compare
        // the same phase every step.
        let j = momentum(&scene);
        let j0 = *j0.get_or_insert(j);
        assert!(
            (j - j0).length() <= 1e-9 * j0.length(),
            "step {k}: {j:?} vs {j0:?}"
        );
    }
}

/// Torque-free asymmetric top: body angular velocity against an RK4
/// integration of Euler's equations with the gyroscopic term.
#[test]
fn free_asymmetric_top_follows_eulers_equations() {
    let inertia = DVec3::new(1.0, 2.0, 3.5) * 1e-10;
    let w0 = DVec3::new(40.0, 3.0, 25.0);
    let q0 = DQuat::from_rotation_y(0.4);
    let mut elements = Elements::at_rest(
        vec![DVec3::ZERO],
        vec![q0],
        vec![1e-4],
        vec![inertia],
        vec![0],
    );
    elements.angular_momentum[0] = q0 * (inertia * w0);
    let dt = 1e-4;
    let mut scene = Scene::from_parts(
        elements,
        vec![],
        vec![],
        params(
            Components {
                damage: false,
                closure: false,
                prestress: false,
                contact: false,
            },
            dt,
        ),
    );
    let euler = |w: DVec3| {
        DVec3::new(
            (inertia.y - inertia.z) * w.y * w.z / inertia.x,
            (inertia.z - inertia.x) * w.z * w.x / inertia.y,
            (inertia.x - inertia.y) * w.x * w.y / inertia.z,
        )
    };
    let (mut bs, mut es) = (Vec::new(), Vec::new());
    let mut w_ref = w0;
    let steps = 2000;
    for k in 0..steps {
        bond_pass(&mut scene, &mut bs);
        element_pass(
            &mut scene,
            Drive {
                platens_active: false,
                top_velocity: 0.0,
                complete_kick: k > 0,
            },
            &mut es,
        );
        // RK4 reference with 10 substeps.
        let h = dt / 10.0;
        for _ in 0..10 {
            let k1 = euler(w_ref);
            let k2 = euler(w_ref + k1 * (h / 2.0));
            let k3 = euler(w_ref + k2 * (h / 2.0));
            let k4 = euler(w_ref + k3 * h);
            w_ref += (k1 + 2.0 * k2 + 2.0 * k3 + k4) * (h / 6.0);
        }
    }
    let el = &scene.elements;
    let w_body = (el.rotation[0].transpose() * el.angular_momentum[0]) / inertia;
    let err = (w_body - w_ref).length() / w0.length();
    // Total rotation ~ 10 rad; second-order scheme: error ~ (omega dt)^2 * omega t.
    assert!(
        err < 2e-2,
        "body angular velocity {w_body:?} vs {w_ref:?} ({err:e})"
    );
    // Angular momentum magnitude in the body frame and energy are conserved.
    let e0 = 0.5 * (inertia * w0).dot(w0);
    let e = 0.5 * (inertia * w_body).dot(w_body);
    assert!(((e - e0) / e0).abs() < 1e-3, "energy {e} vs {e0}");
}

#[test]
fn an_elastic_scene_evaluates_no_damage_law() {
    let mut bs = Vec::new();
    for damage in [false, true] {
        let mut scene = pair(DVec3::X, DVec3::ONE, damage);
        scene.elements.position[1] += DVec3::new(1e-6, 0.0, 0.0);
        bond_pass(&mut scene, &mut bs);
        let stats = sum_bond_stats(&bs);
        assert_eq!(stats.law_evaluations, u64::from(damage));
        assert_eq!(stats.past_onset, u64::from(damage));
        if damage {
            // A strain of 4e-4 is past the onset 7.18e-5: the law damaged the bond.
            assert!(scene.bonds.history[0].damage > 0.0);
            // From rest in one step the trapezoid books the whole work as
            // elastic energy; a further opening dissipates.
            scene.elements.position[1] += DVec3::new(1e-8, 0.0, 0.0);
            bond_pass(&mut scene, &mut bs);
            assert!(sum_bond_stats(&bs).w_damage > 0.0);
        } else {
            assert_eq!(scene.bonds.history[0].damage, 0.0);
        }
        // One load record per bond, then the zero record the adjacency's
        // padding points at, which no bond pass writes.
        assert_ne!(scene.bonds.loads[0], BondLoads::default());
        assert_eq!(scene.bonds.loads[1..], [BondLoads::default()]);
    }
}

/// A damaging pair torn apart by an initial velocity, no damping: the
/// largest relative drift of `E_el + E_kin + W_damage` over the run.
fn tearing_drift(safety: f64) -> (f64, f64) {
    let axis = DVec3::new(0.3, 1.0, 0.2).normalize();
    let mut scene = pair(axis, DVec3::new(1.0, 1.3, 0.8), true);
    let w = max_frequency(&scene.elements, &scene.bonds.constant, false);
    scene.params.dt = safety / w;
    // Relative speed whose kinetic energy, if all stored axially, would open
    // the intact beam to 30 x its onset: the bond tears well into softening.
    let s = scene.bonds.constant[0].section();
    let k = s.e * s.area / s.l0;
    let m = scene.elements.mass[0] / 2.0;
    let v = 30.0 * 7.18e-5 * L0 * (k / m).sqrt();
    scene.elements.velocity[0] = -axis * v / 2.0;
    scene.elements.velocity[1] = axis * v / 2.0;
    let (mut bs, mut es) = (Vec::new(), Vec::new());
    let mut w_damage = 0.0;
    let mut start = None;
    let mut drift = 0.0f64;
    let steps = (200.0 / safety) as usize;
    for k in 0..steps {
        bond_pass(&mut scene, &mut bs);
        w_damage += sum_bond_stats(&bs).w_damage;
        let e_el = pass::elastic_energy(&scene);
        let drive = Drive {
            platens_active: false,
            top_velocity: 0.0,
            complete_kick: k > 0,
        };
        element_pass(&mut scene, drive, &mut es);
        if k == 0 {
            continue;
        }
        // Kinetic energy at the full step (after the complete kick of step k).
        let total = e_el + sum_element_stats(&es).kinetic + w_damage;
        let t0 = *start.get_or_insert(total);
        drift = drift.max((total - t0).abs() / t0);
    }
    (drift, scene.bonds.history[0].damage)
}

#[test]
fn damage_dissipation_balances_the_work_of_a_fast_tearing() {
    let (coarse, d) = tearing_drift(0.3);
    let (fine, _) = tearing_drift(0.075);
    eprintln!("drift {coarse:.3e} (safety 0.3), {fine:.3e} (0.075), final damage {d:.3}");
    assert!(d > 0.5, "the bond must be well into softening, D = {d}");
    assert!(coarse < 1e-3, "energy drift {coarse:.3e}");
    assert!(
        fine < coarse,
        "drift must shrink with dt: {fine:.3e} vs {coarse:.3e}"
    );
}

/// A cubic lattice of `nx x ny x nz` cells of side L0, slightly rotated,
/// bonded to their face neighbours, with damage and closure, every cell
/// moving (a deterministic pseudo-random velocity and spin of amplitude
/// `v` m/s).
fn lattice(nx: usize, ny: usize, nz: usize, v: f64) -> Scene {
    let m = RHO * L0 * L0 * L0;
    let inertia = DVec3::splat(m * L0 * L0 / 6.0);
    let id = |x: usize, y: usize, z: usize| (x * ny + y) * nz + z;
    let n = nx * ny * nz;
    // Hash of (cell, component) into [-1, 1).
    let noise = |k: usize, c: u64| {
        let h = (k as u64 ^ (c << 32)).wrapping_mul(0x9e37_79b9_7f4a_7c15);
        (h >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    };
    let mut p = vec![DVec3::ZERO; n];
    let mut q = vec![DQuat::IDENTITY; n];
    for (x, y, z) in
        (0..nx).flat_map(|x| (0..ny).flat_map(move |y| (0..nz).map(move |z| (x, y, z))))
    {
        let k = id(x, y, z);
        p[k] = DVec3::new(x as f64, y as f64, z as f64) * L0;
        q[k] = DQuat::from_scaled_axis(DVec3::new(noise(k, 1), noise(k, 2), noise(k, 3)) * 0.1);
    }
    let mut elements = Elements::at_rest(
        p.clone(),
        q.clone(),
        vec![m; n],
        vec![inertia; n],
        vec![0; n],
    );
    for k in 0..n {
        elements.velocity[k] = DVec3::new(noise(k, 4), noise(k, 5), noise(k, 6)) * v;
        elements.angular_momentum[k] =
            DVec3::new(noise(k, 7), noise(k, 8), noise(k, 9)) * (v / L0) * inertia;
    }
    let section = BeamSection::circular(E, NU, R_BEAM, L0);
    let material = BondMaterial::paper_table3(E, NU);
    let geometry = dem_damage::BondGeometry {
        l0: L0,
        a_beam: section.area,
        a_vorono: L0 * L0,
    };
    let (law, mode_ii) = material.bond_law(&geometry).unwrap();
    let mut constant = Vec::new();
    for (x, y, z) in
        (0..nx).flat_map(|x| (0..ny).flat_map(move |y| (0..nz).map(move |z| (x, y, z))))
    {
        let i = id(x, y, z);
        for (dx, dy, dz) in [(1, 0, 0), (0, 1, 0), (0, 0, 1)] {
            if x + dx < nx && y + dy < ny && z + dz < nz {
                let j = id(x + dx, y + dy, z + dz);
                let anchors = BondAnchors::new(p[i], q[i], p[j], q[j]);
                constant.push(BondConst::new(
                    i as u32,
                    j as u32,
                    anchors,
                    &section,
                    R_BEAM,
                    geometry.a_vorono,
                ));
            }
        }
    }
    let laws = vec![BondLaw { law, mode_ii }; constant.len()];
    let w = max_frequency(&elements, &constant, false);
    let components = Components {
        damage: true,
        closure: true,
        prestress: false,
        contact: false,
    };
    Scene::from_parts(elements, constant, laws, params(components, 0.3 / w))
}

/// Every number of the state a step changes, as bits.
fn state_bits(scene: &Scene) -> Vec<u64> {
    let el = &scene.elements;
    let vectors = el
        .position
        .iter()
        .chain(&el.velocity)
        .chain(&el.angular_momentum);
    let quats = el.orientation.iter().flat_map(|q| q.to_array());
    let histories = scene
        .bonds
        .history
        .iter()
        .flat_map(|h| [h.damage, h.kappa_max]);
    vectors
        .flat_map(|v| v.to_array())
        .chain(quats)
        .chain(histories)
        .map(f64::to_bits)
        .collect()
}

/// A lattice of several bond and element chunks (the units of the passes'
/// parallel jobs), damage and closure active: 1 and 2 threads give the same
/// state bit for bit. (The end-to-end thread tests of `tests/` run the
/// ~500-element specimens: 2-3 bond chunks.)
#[test]
fn a_lattice_split_across_threads_steps_bit_identically() {
    let steps = 60;
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut scene = lattice(16, 16, 14, 0.5);
            run_free(&mut scene, steps, false);
            scene
        })
    };
    let (one, two) = (run(1), run(2));
    let bonds = one.bonds.constant.len();
    assert!(
        bonds >= 16 * pass::BOND_CHUNK && one.elements.len() >= 8 * pass::ELEMENT_CHUNK,
        "the lattice ({bonds} bonds, {} elements) must span many chunks of each pass",
        one.elements.len()
    );
    let damaged = one.bonds.history.iter().filter(|h| h.damage > 0.0).count();
    let closed = one.bonds.history.iter().filter(|h| h.closed).count();
    eprintln!("{bonds} bonds: {damaged} damaged, {closed} closed");
    assert!(
        damaged > bonds / 10 && closed > 0,
        "the motion must damage bonds and close some: {damaged} damaged, {closed} closed of {bonds}"
    );
    assert!(
        state_bits(&one) == state_bits(&two),
        "1 and 2 threads differ after {steps} steps"
    );
}

/// `steps` of free dynamics through [`pass::fused_step`]: the state, and
/// per step the element statistics and the bond statistics' counts.
fn run_fused(scene: &mut Scene, steps: usize) -> Vec<(Vec<u64>, [u64; 4])> {
    let (mut bs, mut es) = (Vec::new(), Vec::new());
    let mut buffers = pass::FusedBuffers::default();
    (0..steps)
        .map(|k| {
            let drive = Drive {
                platens_active: false,
                top_velocity: 0.0,
                complete_kick: k > 0,
            };
            pass::fused_step(scene, drive, &mut buffers, &mut bs, &mut es);
            (element_stat_bits(&es), bond_counts(&bs))
        })
        .collect()
}

/// The same through `bond_pass` then `element_pass`.
fn run_two_passes(scene: &mut Scene, steps: usize) -> Vec<(Vec<u64>, [u64; 4])> {
    let (mut bs, mut es) = (Vec::new(), Vec::new());
    (0..steps)
        .map(|k| {
            bond_pass(scene, &mut bs);
            let drive = Drive {
                platens_active: false,
                top_velocity: 0.0,
                complete_kick: k > 0,
            };
            element_pass(scene, drive, &mut es);
            (element_stat_bits(&es), bond_counts(&bs))
        })
        .collect()
}

/// Every element chunk's statistics, as bits.
fn element_stat_bits(es: &[pass::ElementStats]) -> Vec<u64> {
    es.iter()
        .flat_map(|s| {
            let sums = [s.kinetic, s.w_damping_complete, s.w_damping_start, s.w_ext];
            sums.into_iter()
                .chain(s.gauge)
                .map(f64::to_bits)
                .chain([u64::from(s.first_non_finite)])
        })
        .collect()
}

/// What of the bond statistics does not depend on how they are grouped.
fn bond_counts(bs: &[pass::BondStats]) -> [u64; 4] {
    let s = sum_bond_stats(bs);
    [
        s.law_evaluations,
        s.past_onset,
        s.newly_broken,
        s.criticality.to_bits(),
    ]
}

/// The fused sweep (a chunk's own bonds and its elements in one pass, the
/// bonds between chunks first) is the two passes bit for bit, on 1 and 2
/// threads: on a lattice of 256-element fused chunks and on one of
/// 1,024-element ones, damage and closure active, with every fused chunk
/// holding bonds of its own and bonds crossing to others.
#[test]
fn the_fused_step_is_the_two_passes_bit_for_bit() {
    let steps = 40;
    for (size, chunk_elements) in [((16, 16, 14), 256), ((26, 26, 26), 1024)] {
        let build = || lattice(size.0, size.1, size.2, 0.5);
        let in_pool = |threads: usize, f: &(dyn Fn(&mut Scene) -> _ + Sync)| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut scene = build();
                let stats = f(&mut scene);
                (state_bits(&scene), stats, scene)
            })
        };
        let (two_passes, stats, scene) = in_pool(2, &|s| run_two_passes(s, steps));
        let layout = &scene.bonds.layout;
        assert_eq!(layout.chunk_elements, chunk_elements);
        let chunks = layout.chunks();
        let own = |c: usize| layout.intra[c + 1] - layout.intra[c];
        assert!(
            chunks >= 8 && layout.cross > 0 && (0..chunks).all(|c| own(c) > 0),
            "{chunks} fused chunks, {} cross bonds",
            layout.cross
        );
        let damaged = scene.bonds.history.iter().filter(|h| h.damage > 0.0);
        assert!(damaged.count() > scene.bonds.len() / 10);
        assert!(scene.bonds.history.iter().any(|h| h.closed));
        for threads in [1, 2] {
            let (fused, fused_stats, _) = in_pool(threads, &|s| run_fused(s, steps));
            assert!(
                fused == two_passes,
                "{size:?}, {threads} threads: the fused step's state differs from the two passes'"
            );
            assert!(
                fused_stats == stats,
                "{size:?}, {threads} threads: the statistics differ"
            );
        }
    }
}
