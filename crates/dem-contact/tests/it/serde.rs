//! The contact history (friction, pair of faces) survives a checkpoint
//! (feature `serde`).
#![cfg(feature = "serde")]

use crate::common;

use dem_contact::{CellShapes, ContactHistory, ContactLaw, evaluate};
use glam::{DQuat, DVec3};

#[test]
fn history_round_trips_through_json() {
    let slab = common::cuboid(DVec3::new(5.0, 5.0, 0.5));
    let cube = common::cuboid(DVec3::splat(0.5));
    let shapes = CellShapes::from_cells(&[&slab, &cube]).unwrap();
    let law = ContactLaw::new(1e7, 0.25, 0.5).unwrap();
    let q = [DQuat::IDENTITY; 2];
    let x0 = [DVec3::new(0.0, 0.0, -0.5), DVec3::new(0.1, 0.2, 0.49)];
    let (_, h) = evaluate(&shapes, &law, &[[0, 1]], &x0, &q, &ContactHistory::new());
    let x1 = [x0[0], x0[1] + DVec3::new(1e-6, -2e-6, 0.0)];
    let (_, h) = evaluate(&shapes, &law, &[[0, 1]], &x1, &q, &h);
    assert_ne!(h.states()[0].spring_i, DVec3::ZERO);
    // The manifold's pair of faces is part of the history.
    assert!(h.faces()[0].is_some());
    let text = serde_json::to_string(&h).unwrap();
    let back: ContactHistory = serde_json::from_str(&text).unwrap();
    assert_eq!(back, h);
    let law_back: ContactLaw = serde_json::from_str(&serde_json::to_string(&law).unwrap()).unwrap();
    assert_eq!(law_back, law);
    // The next step from the restored history is bit-identical.
    let x2 = [x0[0], x1[1] + DVec3::new(1e-6, 0.0, 0.0)];
    let a = evaluate(&shapes, &law, &[[0, 1]], &x2, &q, &h);
    let b = evaluate(&shapes, &law, &[[0, 1]], &x2, &q, &back);
    assert_eq!(a, b);
}
