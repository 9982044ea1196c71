//! Measures of the current state outside the step, at output steps or
//! for diagnostics: a bond's force, the stored elastic energy, the element
//! virial stresses, the gather of the last pass's loads. Each is evaluated
//! from the elements' positions and orientations and the bonds' history,
//! never from loads a pass left behind (after a fused step
//! `Bonds::loads` holds the cross bonds' only, after a restore nothing).

use super::*;

/// The force of bond `k` on its first element at the elements' current
/// state (N): `(1 - D)` times the intact beam's (eq. 1, 6), plus the
/// closure's (eq. 9-10) where the lips are closed, its history left as it
/// is.
pub fn bond_force(scene: &Scene, k: usize) -> DVec3 {
    let opts = BondOptions::of(&scene.params);
    force_now(scene, opts, Poses::all(&scene.elements), k)
}

/// [`bond_force`] of every bond, in bond order.
pub fn bond_forces(scene: &Scene) -> Vec<DVec3> {
    let opts = BondOptions::of(&scene.params);
    let poses = Poses::all(&scene.elements);
    (0..scene.bonds.len())
        .into_par_iter()
        .map(|k| force_now(scene, opts, poses, k))
        .collect()
}

#[inline]
fn force_now(scene: &Scene, opts: BondOptions, poses: Poses<'_>, k: usize) -> DVec3 {
    let bonds = &scene.bonds;
    let b = &bonds.constant[k];
    let kin = bond_input(b, poses).kinematics();
    let section = b.section();
    let d = bonds.history[k].damage;
    let mut f = BeamLoads::elastic(&section, &kin).element_loads(&kin).f1 * (1.0 - d);
    if scene.params.components.closure {
        let mut state = bonds.closure[k];
        f += (opts.closure_model(b))
            .loads(&bonds.closure_section(k), &kin, d, &mut state)
            .loads
            .element_loads(&kin)
            .f1;
    }
    f
}

/// The openings of bonds `which` at the elements' current state (m): the
/// pseudo-mode I* opening `L - L_ref` (eq. 4; `L_ref` the damage law's
/// reference, section 5 of docs/model.md) and the pseudo-mode II* one
/// `(L_curve - L) + R_beam |theta_t|` (eq. 5), as the damage law sees them.
pub fn bond_openings(scene: &Scene, which: &[usize]) -> Vec<[f64; 2]> {
    let poses = Poses::all(&scene.elements);
    let bonds = &scene.bonds;
    (which.iter())
        .map(|&k| {
            let b = &bonds.constant[k];
            let kin = bond_input(b, poses).kinematics();
            [
                kin.length - bonds.reference_length(k),
                kin.delta_ii(b.r_beam),
            ]
        })
        .collect()
}

/// Elastic energy stored in all bonds now (J): `(1 - D) psi0` plus closure.
/// A separate pass, run at output steps only.
pub fn elastic_energy(scene: &Scene) -> f64 {
    let el = &scene.elements;
    let bonds = &scene.bonds;
    let opts = BondOptions::of(&scene.params);
    let closure = scene.params.components.closure;
    let poses = Poses::all(el);
    let partial: Vec<f64> = bonds
        .constant
        .par_chunks(BOND_CHUNK)
        .zip(bonds.history.par_chunks(BOND_CHUNK))
        .zip(bonds.closure.par_chunks(BOND_CHUNK))
        .enumerate()
        .map(|(c, ((cs, ss), cl))| {
            let mut e = 0.0;
            for (k, ((b, s), cl)) in cs.iter().zip(ss).zip(cl).enumerate() {
                let kin = bond_input(b, poses).kinematics();
                let section = b.section();
                e += (1.0 - s.damage) * BeamEnergy::elastic(&section, &kin).total();
                // Open lips store nothing.
                if closure && s.closed {
                    let section = bonds.closure_section(c * BOND_CHUNK + k);
                    e += opts.closure_model(b).energy(&section, &kin, cl);
                }
            }
            e
        })
        .collect();
    partial.iter().sum()
}

/// The gather of the element pass alone: each element's force and torque
/// from its bonds' loads of the last bond pass (no contact loads), written
/// to `force` and `torque`. The step does not call it (the element pass
/// gathers as it updates); `step_bench` times it, the "load gather" of
/// the bond-pass cost.
pub fn gather_loads(scene: &Scene, force: &mut [DVec3], torque: &mut [DVec3]) {
    let (adj, loads) = (&scene.adjacency, &scene.bonds.loads[..]);
    force
        .par_chunks_mut(ELEMENT_CHUNK)
        .zip(torque.par_chunks_mut(ELEMENT_CHUNK))
        .enumerate()
        .for_each(|(c, (f, t))| {
            for (k, (f, t)) in f.iter_mut().zip(t).enumerate() {
                (*f, *t) = gather(adj, loads, c * ELEMENT_CHUNK + k);
            }
        });
}

/// Per-element virial stress (Pa) at the current state, the internal-stress
/// measure of docs/model.md section 5: `sigma_e = sym(sum_b 1/2 d_b (x) F_b) / V_e` over the
/// element's bonds, `d_b` the bond's branch vector and `F_b` its force
/// ([`bond_forces`], evaluated now: valid after any step or a restore).
pub fn element_stresses(scene: &Scene, volume: &[f64]) -> Vec<DMat3> {
    let el = &scene.elements;
    let bonds = &scene.bonds;
    let adj = &scene.adjacency;
    let force = bond_forces(scene);
    (0..el.len())
        .into_par_iter()
        .map(|e| {
            let mut w = DMat3::ZERO;
            for &entry in adj.of(e) {
                let k = (entry >> 1) as usize;
                let b = &bonds.constant[k];
                let d = el.position[b.j as usize] - el.position[b.i as usize];
                w += dem_closure::prestress::bond_virial(d, -force[k]) * 0.5;
            }
            dem_closure::prestress::symmetric(w) * (1.0 / volume[e])
        })
        .collect()
}
