//! The two passes of a step, both parallel over fixed-size chunks.
//!
//! * [`bond_pass`]: per bond, kinematics, damage law, closure and the loads on
//!   both ends, written to the bond (no shared accumulation). The bonds of a
//!   chunk go through it in blocks of 16, stage by stage, with the
//!   kinematics, intact loads, onset check, damage law and the `(1 - D)`
//!   loads of four bonds at a time in SIMD lanes (each lane bit-identical
//!   to the scalar functions).
//! * [`element_pass`]: per element, gather of its bonds' loads in a fixed
//!   order, then velocity Verlet (docs/model.md section 6) with damping; the
//!   elements not held by a platen two or four at a time in SIMD lanes
//!   (`lanes`, bit-identical to the scalar update).
//!
//! * [`fused_step`]: the two in one sweep over the elements, bit for bit.
//! * Measures of the current state at output steps (`measure`): bond force,
//!   elastic energy, element stresses.
//!
//! Per-chunk statistics are collected in chunk order and summed sequentially,
//! so every result is bit-identical whatever the thread count.

use dem_beam::{
    BeamEnergy, BeamLoads, BeamLoadsX4, ElementLoads, ElementLoadsX4, KinematicsInput,
    KinematicsX4, SectionX4, elastic_energy_x4,
};
use dem_closure::closure::{ClosureModel, ClosureMoments, ClosureState};
use dem_damage::lanes::{LawInput, PastOnsetLaw, damage_trial_lanes, onset_x4};
use dem_damage::{BROKEN_DAMAGE, ModeIISplit, OnsetCriterion};
use glam::{DMat3, DQuat, DVec3};
use rayon::prelude::*;
use std::sync::{Mutex, PoisonError};

mod block;
mod bonds;
mod elements;
mod fused;
mod lanes;
mod measure;

use block::*;
pub use bonds::*;
pub use elements::*;
pub use fused::*;
pub use measure::*;

use dem_beam::simd::Lanes;

use crate::fixture::Fixtures;
use crate::scene::{
    Adjacency, BondConst, BondHistory, BondLaw, BondLoads, Bonds, Damping, Elements, FusedLayout,
    Platens, Scene, SceneParams, role,
};

/// Bonds per parallel chunk.
pub const BOND_CHUNK: usize = 512;
/// Elements per parallel chunk.
pub const ELEMENT_CHUNK: usize = 256;
/// Bonds per block of the bond pass: each stage runs over the whole block
/// before the next (see `Block`).
const STAGE: usize = 16;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renormalized_is_unit_to_round_off() {
        for k in 0..200 {
            let a = k as f64 * 0.37;
            let q = DQuat::from_axis_angle(DVec3::new(a.sin(), a.cos(), 0.3).normalize(), a);
            // Off unit length by up to a few hundred ulps, as a product
            // of unit quaternions drifts.
            let off = q * (1.0 + (k as f64 - 100.0) * 1e-14);
            let r = renormalized(off);
            assert!(
                (r.length() - 1.0).abs() <= 4.0 * f64::EPSILON,
                "{k}: {}",
                r.length()
            );
            assert!((r - q).length() <= 8.0 * f64::EPSILON, "{k}");
        }
    }

    #[test]
    fn gather_sums_each_row_in_order_whatever_its_length() {
        // Element 0 bonded to 1..=10 (three groups), 2..=10 once (the
        // two groups of a short row), 11 to nothing.
        let q = DQuat::IDENTITY;
        let section = dem_beam::BeamSection::circular(30e9, 0.2, 1e-3, 1e-2);
        let anchors = dem_beam::BondAnchors::new(DVec3::ZERO, q, DVec3::X, q);
        let bond = |i, j| crate::scene::BondConst::new(i, j, anchors, &section, 1e-3, section.area);
        let mut constant: Vec<_> = (1..=10).map(|j| bond(0, j)).collect();
        constant.push(bond(1, 2));
        let adj = Adjacency::build(12, &constant);
        let v = |k: usize, c: f64| DVec3::new(k as f64 + c, 0.1 * c - k as f64, 1e-3 * c);
        let mut loads: Vec<_> = (0..constant.len())
            .map(|k| BondLoads::new(v(k, 0.3), v(k, 1.7), v(k, -2.9)))
            .collect();
        loads.push(BondLoads::default());
        let zero = (constant.len() as u32) << 1;
        for e in 0..12 {
            let row = adj.of(e);
            let mut ends: Vec<_> = (0..constant.len())
                .flat_map(|k| {
                    let b = &constant[k];
                    [(b.i, 0), (b.j, 1)].map(|(el, side)| (el, ((k as u32) << 1) | side))
                })
                .filter(|&(el, _)| el as usize == e)
                .map(|(_, entry)| entry)
                .collect();
            ends.sort();
            assert_eq!(row, &ends[..], "element {e}: its bonds, in bond order");
            let padded = adj.padded(e);
            let (g, min) = (Adjacency::GROUP, Adjacency::GROUP * Adjacency::MIN_GROUPS);
            assert_eq!(padded.len() % g, 0, "element {e}: whole groups");
            assert!(padded.len() >= min && padded.len() >= row.len(), "{e}");
            assert!(padded.len() == min || padded.len() - row.len() < g, "{e}");
            assert_eq!(&padded[..row.len()], row);
            assert!(padded[row.len()..].iter().all(|&p| p == zero), "{e}");
            let (mut f, mut t) = (DVec3::ZERO, DVec3::ZERO);
            for &entry in row {
                let b = &loads[(entry >> 1) as usize];
                let (force, torque) = if entry & 1 == 0 {
                    (b.f1, b.torque[0])
                } else {
                    (-b.f1, b.torque[1])
                };
                f += force;
                t += torque;
            }
            // The same bits as the plain sum over the bonds.
            let (fg, tg) = gather(&adj, &loads[..], e);
            assert_eq!(
                fg.to_array().map(f64::to_bits),
                f.to_array().map(f64::to_bits)
            );
            assert_eq!(
                tg.to_array().map(f64::to_bits),
                t.to_array().map(f64::to_bits)
            );
        }
        assert_eq!(adj.padded(0).len(), 12);
        assert_eq!(adj.padded(11), &[zero; 8]);
    }

    #[test]
    fn quat_exp_series_matches_the_exponential() {
        for k in 1..400 {
            let t = k as f64 * 5e-6; // across the 1e-3 switch
            let phi = DVec3::new(0.3, -0.8, 0.52).normalize() * t;
            let a = quat_exp(phi);
            let b = DQuat::from_scaled_axis(phi);
            assert!((a - b).length() < 4e-16, "{t}: {a:?} vs {b:?}");
        }
    }
}
