//! Closure: the compressive stiffness of eq. 10, no load in tension, and no
//! energy created over closed cycles of motion.

use dem_beam::{BeamKinematics, BeamLoads, BeamSection, BondAnchors};
use dem_closure::closure::{ClosureModel, ClosureMoments, ClosureState};
use glam::{DQuat, DVec3};

const E0: f64 = 182.29e9;
const L0: f64 = 2.5e-3;

fn section() -> BeamSection {
    BeamSection::circular(E0, 0.3, 0.6 * 1.25e-3, L0)
}

fn model(moments: ClosureMoments) -> ClosureModel {
    ClosureModel {
        a_vorono: 1.57 * section().area,
        moments,
        friction: None,
    }
}

/// Element 1 at the origin with identity orientation; element 2 at `p2`, `q2`.
struct Pair {
    anchors: BondAnchors,
}

impl Pair {
    fn new() -> Self {
        Pair {
            anchors: BondAnchors::new(
                DVec3::ZERO,
                DQuat::IDENTITY,
                DVec3::new(L0, 0.0, 0.0),
                DQuat::IDENTITY,
            ),
        }
    }

    fn kin(&self, p2: DVec3, q2: DQuat) -> BeamKinematics {
        BeamKinematics::from_quats(&self.anchors, DVec3::ZERO, DQuat::IDENTITY, p2, q2)
    }
}

/// Total loads of a damaged beam with closure (eq. 9).
fn total(
    m: &ClosureModel,
    kin: &BeamKinematics,
    d: f64,
    state: &mut ClosureState,
) -> (BeamLoads, f64, f64) {
    let s = section();
    let out = m.loads(&s, kin, d, state);
    (
        BeamLoads::elastic(&s, kin).scaled(1.0 - d) + out.loads,
        out.energy,
        out.released,
    )
}

#[test]
fn compressed_axial_stiffness_is_eq_10() {
    let pair = Pair::new();
    let s = section();
    for d in [0.0, 0.2, 0.5, 0.9, 1.0] {
        for moments in [ClosureMoments::LockedAtClosure, ClosureMoments::Intact] {
            let m = model(moments);
            let mut state = ClosureState::default();
            let (u1, u2) = (1e-8, 2e-8);
            let n1 = total(
                &m,
                &pair.kin(DVec3::new(L0 - u1, 0.0, 0.0), DQuat::IDENTITY),
                d,
                &mut state,
            )
            .0
            .n;
            let n2 = total(
                &m,
                &pair.kin(DVec3::new(L0 - u2, 0.0, 0.0), DQuat::IDENTITY),
                d,
                &mut state,
            )
            .0
            .n;
            let k = (n1 - n2) / (u2 - u1);
            let expected = (1.0 - d) * E0 * s.area / L0 + d * E0 * m.a_vorono / L0;
            assert!(
                ((k - expected) / expected).abs() < 1e-9,
                "D {d}: {k} vs {expected}"
            );
            assert!((k - m.compressive_axial_stiffness(&s, d)).abs() < 1e-9 * expected);
        }
    }
}

#[test]
fn tension_gets_no_closure_load() {
    let pair = Pair::new();
    let s = section();
    let m = model(ClosureMoments::LockedAtClosure);
    let mut state = ClosureState::default();
    let q = DQuat::from_rotation_z(1e-3) * DQuat::from_rotation_x(2e-3);
    let out = m.loads(
        &s,
        &pair.kin(DVec3::new(L0 + 1e-7, 3e-8, 0.0), q),
        0.7,
        &mut state,
    );
    assert_eq!(out.loads, BeamLoads::default());
    assert_eq!(out.energy, 0.0);
    assert!(!state.closed);
}

#[test]
fn closure_restores_the_intact_bending_in_compression() {
    // Closed at zero bending, the damaged beam + closure bends like the intact one.
    let pair = Pair::new();
    let s = section();
    let m = model(ClosureMoments::LockedAtClosure);
    let mut state = ClosureState::default();
    let d = 0.6;
    total(
        &m,
        &pair.kin(DVec3::new(L0 - 1e-8, 0.0, 0.0), DQuat::IDENTITY),
        d,
        &mut state,
    );
    let kin = pair.kin(
        DVec3::new(L0 - 2e-8, 1e-7, 0.0),
        DQuat::from_rotation_z(2e-4),
    );
    let (t, _, _) = total(&m, &kin, d, &mut state);
    let intact = BeamLoads::elastic(&s, &kin);
    for (a, b) in [(t.m1z, intact.m1z), (t.m2z, intact.m2z), (t.vy, intact.vy)] {
        assert!((a - b).abs() <= 1e-9 * b.abs().max(1e-12), "{a} vs {b}");
    }
}

/// Work done by the bond on element 2 along a path of (p2, q2) states,
/// trapezoid rule, with `d` fixed. Element 1 is held: it receives no work.
fn cycle_work(m: &ClosureModel, d: f64, path: &[(DVec3, DQuat)]) -> (f64, f64) {
    let pair = Pair::new();
    let mut state = ClosureState::default();
    let mut released = 0.0;
    let loads = |state: &mut ClosureState, released: &mut f64, p: DVec3, q: DQuat| {
        let kin = pair.kin(p, q);
        let (l, _, r) = total(m, &kin, d, state);
        *released += r;
        l.element_loads(&kin)
    };
    let mut work = 0.0;
    let mut prev = loads(&mut state, &mut released, path[0].0, path[0].1);
    for w in path.windows(2) {
        let next = loads(&mut state, &mut released, w[1].0, w[1].1);
        let dx = w[1].0 - w[0].0;
        let dphi = (w[1].1 * w[0].1.inverse()).to_scaled_axis();
        work += 0.5 * (prev.f2 + next.f2).dot(dx) + 0.5 * (prev.t2 + next.t2).dot(dphi);
        prev = next;
    }
    (work, released)
}

/// A closed path: from the rest state, along piecewise-linear legs through
/// the given corner states, back to rest, `n` substeps per leg.
fn closed_path(corners: &[(DVec3, DVec3)], n: usize) -> Vec<(DVec3, DQuat)> {
    let rest = (DVec3::new(L0, 0.0, 0.0), DVec3::ZERO);
    let mut pts = vec![rest];
    pts.extend_from_slice(corners);
    pts.push(rest);
    let mut path = Vec::new();
    for w in pts.windows(2) {
        for k in 0..n {
            let s = k as f64 / n as f64;
            let p = w[0].0.lerp(w[1].0, s);
            let r = w[0].1.lerp(w[1].1, s);
            path.push((p, DQuat::from_scaled_axis(r)));
        }
    }
    path.push((rest.0, DQuat::IDENTITY));
    path
}

#[test]
fn closure_never_creates_energy_over_a_closed_cycle() {
    // The cycle of the module docs: bend in tension, close at that bending,
    // unbend in compression, reopen. Plus random cycles through tension and
    // compression with bending and torsion.
    let bend = 3e-4;
    let documented = [
        (DVec3::new(L0 + 1e-8, 0.0, 0.0), DVec3::new(0.0, 0.0, bend)),
        (DVec3::new(L0 - 1e-8, 0.0, 0.0), DVec3::new(0.0, 0.0, bend)),
        (DVec3::new(L0 - 1e-8, 0.0, 0.0), DVec3::ZERO),
    ];
    let m = model(ClosureMoments::LockedAtClosure);
    let scale = 0.5 * E0 * section().i / L0 * bend * bend;
    // The chord-frame beam is conservative to leading order only: over a
    // closed loop its own loads leave ~ (rotation amplitude) x (stored
    // energy), ~1e-4 x scale here (dem-beam's consistency tests). Energy
    // created by a closure (the Intact reading) is of order D x scale.
    let geometric = 1e-3 * scale;
    for d in [0.3, 0.8, 1.0] {
        let (w, released) = cycle_work(&m, d, &closed_path(&documented, 400));
        assert!(
            w <= geometric,
            "D {d}: the bond gave {w:e} J over the cycle"
        );
        // What it dissipated is what the locked closure released on reopening.
        assert!(
            (w + released).abs() <= 1e-3 * scale,
            "{w:e} vs released {released:e}"
        );
    }
    // The literal reading creates D k theta^2 / 2 on this very cycle.
    let literal = model(ClosureMoments::Intact);
    let (w, _) = cycle_work(&literal, 0.8, &closed_path(&documented, 400));
    assert!(
        w > 0.1 * scale,
        "the Intact reading was expected to create energy: {w:e}"
    );

    let mut seed = 0x9E3779B97F4A7C15u64;
    let mut rnd = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for _ in 0..20 {
        let corners: Vec<(DVec3, DVec3)> = (0..4)
            .map(|_| {
                (
                    DVec3::new(L0 + 2e-8 * rnd(), 1e-7 * rnd(), 1e-7 * rnd()),
                    DVec3::new(4e-4 * rnd(), 4e-4 * rnd(), 4e-4 * rnd()),
                )
            })
            .collect();
        let (w, _) = cycle_work(&m, 0.5 + 0.5 * rnd().abs(), &closed_path(&corners, 300));
        assert!(w <= geometric, "random cycle created {w:e} J");
    }
}

/// Crack-lip friction: a closed, fully damaged bond (only the closure acts)
/// under a fixed compression, sheared back and forth by a transverse
/// displacement of element 2 (rotations held). The closure shear saturates at
/// mu N, the loop dissipates what the work of the shear force says, and the
/// energy is balanced: work in = stored + friction work.
#[test]
fn crack_lip_friction_is_a_coulomb_slider() {
    let pair = Pair::new();
    let s = section();
    let mu = 0.6;
    let m = ClosureModel {
        friction: Some(mu),
        ..model(ClosureMoments::LockedAtClosure)
    };
    let d = 1.0;
    let squeeze = 2e-8;
    let mut state = ClosureState::default();
    let n = d * E0 * m.a_vorono * squeeze / L0;
    // Transverse amplitude well past the stick limit: V = 12 E I u / L^3 at stick.
    let u_stick = mu * n * L0 * L0 * L0 / (12.0 * E0 * s.i);
    let amp = 5.0 * u_stick;
    let steps = 2000;
    let path: Vec<f64> = (0..=steps)
        .map(|k| {
            let t = k as f64 / steps as f64;
            amp * (2.0 * std::f64::consts::PI * t).sin()
        })
        .collect();
    let (mut work, mut friction, mut vmax) = (0.0, 0.0, 0.0f64);
    let eval = |state: &mut ClosureState, u: f64| {
        let p2 = DVec3::new(L0 - squeeze, u, 0.0);
        let kin = pair.kin(p2, DQuat::IDENTITY);
        let out = m.loads(&s, &kin, d, state);
        // D = 1: the damaged beam carries nothing, only the closure.
        (out.loads.element_loads(&kin).f2, out)
    };
    let (mut f_prev, first) = eval(&mut state, path[0]);
    let mut energy = first.energy;
    let e_start = energy;
    for w in path.windows(2) {
        let (f, out) = eval(&mut state, w[1]);
        work += 0.5 * (f_prev.y + f.y) * (w[1] - w[0]);
        friction += out.friction_work;
        vmax = vmax.max(out.loads.vy.abs());
        energy = out.energy;
        f_prev = f;
    }
    // Saturation at the Coulomb limit (the shear of the chord frame).
    assert!(
        vmax <= mu * n * (1.0 + 1e-6),
        "shear {vmax} above mu N {}",
        mu * n
    );
    assert!(
        vmax >= mu * n * (1.0 - 1e-3),
        "shear {vmax} never reached mu N {}",
        mu * n
    );
    // The element moved by the bond: work done BY the bond is -(work done on it).
    let work_in = -work;
    assert!(friction > 0.0);
    let balance = (work_in - (energy - e_start) - friction).abs();
    assert!(
        balance <= 2e-3 * friction,
        "in {work_in:e}, stored {:e}, friction {friction:e}",
        energy - e_start
    );
    // A spring-slider (stick stiffness k, limit F) driven 0 -> a -> -a -> 0
    // slips (a - F/k) + 2 (a - F/k) + (a - 2 F/k) and dissipates F times that.
    let slider = mu * n * (4.0 * amp - 5.0 * u_stick);
    assert!(
        ((friction - slider) / slider).abs() < 0.02,
        "friction {friction:e} vs slider {slider:e}"
    );
    // Without friction the same loop dissipates nothing.
    let mut elastic = ClosureState::default();
    let plain = model(ClosureMoments::LockedAtClosure);
    let mut total = 0.0;
    for u in &path {
        let kin = pair.kin(DVec3::new(L0 - squeeze, *u, 0.0), DQuat::IDENTITY);
        total += plain.loads(&s, &kin, d, &mut elastic).friction_work;
    }
    assert_eq!(total, 0.0);
}
