//! Edits of a prepared specimen (`specimen.edits`), applied by [`crate::prepare`]
//! after the bonds and sets are made, and a seeded choice of indices shared
//! with the solver ([`choose`]).
//!
//! The edits exist for stability studies (issue 5): they put into a specimen
//! what no packing makes, e.g. bonds far shorter than the radius spread
//! allows ([`ShortBondsSpec`]). A specimen file records the edits in its
//! `spec`, so a saved edited specimen is only reused by the same case.

use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::error::{GeometryError, InputError, join_path};
use crate::specimen::Specimen;

/// Smallest [`ShortBondsSpec::length_factor`]: below it a rest length nears
/// the round-off of the positions (about 1e-16 of the specimen size), and
/// the bond's strains are no longer resolved.
pub const MIN_LENGTH_FACTOR: f64 = 1e-6;

/// The edits of a prepared specimen (the `specimen.edits` object). Every
/// field is optional; absent: the specimen is used as prepared.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EditsSpec {
    /// Make a few bonds very short without prestraining them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub short_bonds: Option<ShortBondsSpec>,
}

impl EditsSpec {
    /// True when no edit is asked for (then the specimen file's `spec` is
    /// written exactly as before edits existed).
    pub fn is_empty(&self) -> bool {
        self.short_bonds.is_none()
    }
}

/// Very short bonds (`L0 -> 0`, far below the packing's shortest): for each
/// of `count` bonds chosen from `seed`, the bond's `j` element (the higher
/// id) is translated towards its `i` element until their centroid distance
/// is `length_factor` times the bond's `L0`. The moved element's cell keeps
/// its shape, volume, inertia, orientation and facet areas (its polyhedron,
/// packing sphere and centroid move together, so it overlaps its partner's:
/// a numerical test, not a tessellation); every bond of the moved element
/// gets the new centroid distance as its `L0` (its prestress rest length
/// `l0_free` keeps its ratio to `L0`), so nothing is prestrained and the
/// anchors, made from the positions when the scene is assembled, follow.
///
/// The chosen bonds share no element, and neither of their elements is in
/// an element set (platens, gauge planes), whose membership was decided by
/// the positions before the edit; a specimen with fewer such bonds than
/// `count` is refused.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ShortBondsSpec {
    /// Number of bonds to shorten (>= 1).
    pub count: usize,
    /// The new centroid distance over the bond's `L0`, in
    /// `[MIN_LENGTH_FACTOR, 1)` = `[1e-6, 1)`.
    pub length_factor: f64,
    /// Seed of the ChaCha8 stream that chooses the bonds (default 0).
    #[serde(default)]
    pub seed: u64,
}

impl EditsSpec {
    /// Every problem of the edits, each with its path (prefixed by `path`,
    /// e.g. `"specimen.edits"`). What needs the bonds (enough eligible
    /// bonds) is checked when the edit is applied.
    pub fn validate(&self, path: &str) -> Vec<InputError> {
        let mut e = Vec::new();
        if let Some(s) = &self.short_bonds {
            let p = join_path(path, "short_bonds");
            if s.count == 0 {
                e.push(InputError::new(
                    join_path(&p, "count"),
                    "must be >= 1 (absent `short_bonds`: no edit)",
                ));
            }
            let f = s.length_factor;
            if !(f.is_finite() && (MIN_LENGTH_FACTOR..1.0).contains(&f)) {
                e.push(InputError::new(
                    join_path(&p, "length_factor"),
                    format!(
                        "must be in [{MIN_LENGTH_FACTOR:e}, 1) (a shorter bond than 1e-6 L0 nears the round-off of the positions), got {f}"
                    ),
                ));
            }
        }
        e
    }
}

/// `count` distinct indices of `0..n`, chosen from `seed` (ChaCha8, partial
/// Fisher-Yates on the top bits of the stream): deterministic, independent
/// of the thread count, in the order drawn. `count` is clipped to `n`.
pub fn choose(n: usize, count: usize, seed: u64) -> Vec<usize> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut order: Vec<usize> = (0..n).collect();
    let count = count.min(n);
    for k in 0..count {
        let left = (n - k) as u64;
        // Multiply-shift: uniform enough for a choice of test bonds, and
        // independent of `rand`'s range code.
        let r = ((u128::from(rng.next_u64()) * u128::from(left)) >> 64) as usize;
        order.swap(k, k + r);
    }
    order.truncate(count);
    order
}

/// Applies the edits to a freshly prepared specimen (called by
/// [`crate::prepare`]; `path` is the JSON path of the edits).
pub(crate) fn apply(
    edits: &EditsSpec,
    specimen: &mut Specimen,
    path: &str,
) -> Result<(), GeometryError> {
    if let Some(s) = &edits.short_bonds {
        shorten_bonds(s, specimen, &join_path(path, "short_bonds"))?;
    }
    Ok(())
}

/// [`ShortBondsSpec`]: moves one element of each chosen bond and resets the
/// rest lengths of the moved elements' bonds.
fn shorten_bonds(
    spec: &ShortBondsSpec,
    specimen: &mut Specimen,
    path: &str,
) -> Result<(), GeometryError> {
    let n = specimen.elements.len();
    let in_set = specimen.sets.codes(n);
    let b = &specimen.bonds;
    let eligible: Vec<usize> = (0..b.len())
        .filter(|&k| in_set[b.i[k] as usize] == 0 && in_set[b.j[k] as usize] == 0)
        .collect();
    // Every eligible bond in a seeded order; take those that touch no
    // element already taken, so that each partner stays where it is.
    let mut touched = vec![false; n];
    let mut chosen = Vec::with_capacity(spec.count);
    for k in choose(eligible.len(), eligible.len(), spec.seed) {
        if chosen.len() == spec.count {
            break;
        }
        let k = eligible[k];
        let (i, j) = (b.i[k] as usize, b.j[k] as usize);
        if !touched[i] && !touched[j] {
            touched[i] = true;
            touched[j] = true;
            chosen.push(k);
        }
    }
    if chosen.len() < spec.count {
        return Err(GeometryError::Invalid(vec![InputError::new(
            join_path(path, "count"),
            format!(
                "the seeded choice found only {} bonds that share no element with each other and have no element in a set (platens, gauge planes), {} asked",
                chosen.len(),
                spec.count
            ),
        )]));
    }
    let pairs: Vec<(usize, usize)> = chosen
        .iter()
        .map(|&k| (b.i[k] as usize, b.j[k] as usize))
        .collect();
    let mut moved = vec![false; n];
    for (i, j) in pairs {
        let el = &specimen.elements;
        let target = el.centroid[i] + spec.length_factor * (el.centroid[j] - el.centroid[i]);
        let u = target - el.centroid[j];
        translate(specimen, j, u);
        moved[j] = true;
    }
    let el = &specimen.elements;
    let b = &mut specimen.bonds;
    for k in 0..b.len() {
        let (i, j) = (b.i[k] as usize, b.j[k] as usize);
        if !(moved[i] || moved[j]) {
            continue;
        }
        let l0 = (el.centroid[j] - el.centroid[i]).length();
        if !(l0.is_finite() && l0 > 0.0) {
            return Err(GeometryError::Invalid(vec![InputError::new(
                join_path(path, "length_factor"),
                format!("bond {k} (elements {i}-{j}) gets the length {l0} after the edit"),
            )]));
        }
        b.l0_free[k] = l0 * (b.l0_free[k] / b.l0[k]);
        b.l0[k] = l0;
    }
    Ok(())
}

/// Translates element `e` rigidly by `u`: centroid, packing sphere and cell polyhedron.
fn translate(specimen: &mut Specimen, e: usize, u: DVec3) {
    let el = &mut specimen.elements;
    el.centroid[e] += u;
    el.sphere_centre[e] += u;
    let c = &mut specimen.cells;
    let (v0, v1) = (c.vertex_start[e] as usize, c.vertex_start[e + 1] as usize);
    for v in &mut c.vertices[v0..v1] {
        *v += u;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn choose_is_a_seeded_sample_without_repetition() {
        let a = choose(1000, 10, 1);
        assert_eq!(a, choose(1000, 10, 1));
        assert_ne!(a, choose(1000, 10, 2));
        let mut s = a.clone();
        s.sort_unstable();
        s.dedup();
        assert_eq!(s.len(), 10);
        assert!(a.iter().all(|&k| k < 1000));
        assert_eq!(choose(5, 9, 0).len(), 5);
        let mut all = choose(50, 50, 3);
        all.sort_unstable();
        assert_eq!(all, (0..50).collect::<Vec<_>>());
        assert!(choose(0, 3, 0).is_empty());
    }

    #[test]
    fn short_bond_fields_are_validated_with_their_paths() {
        let ok = EditsSpec {
            short_bonds: Some(ShortBondsSpec {
                count: 3,
                length_factor: 1e-3,
                seed: 1,
            }),
        };
        assert!(ok.validate("specimen.edits").is_empty());
        for (count, f, paths) in [
            (0, 1e-3, vec!["specimen.edits.short_bonds.count"]),
            (1, 1.0, vec!["specimen.edits.short_bonds.length_factor"]),
            (1, 0.0, vec!["specimen.edits.short_bonds.length_factor"]),
            (1, 1e-7, vec!["specimen.edits.short_bonds.length_factor"]),
            (
                1,
                f64::NAN,
                vec!["specimen.edits.short_bonds.length_factor"],
            ),
            (
                0,
                -1.0,
                vec![
                    "specimen.edits.short_bonds.count",
                    "specimen.edits.short_bonds.length_factor",
                ],
            ),
        ] {
            let e = EditsSpec {
                short_bonds: Some(ShortBondsSpec {
                    count,
                    length_factor: f,
                    seed: 0,
                }),
            };
            let got: Vec<String> = e
                .validate("specimen.edits")
                .into_iter()
                .map(|e| e.path)
                .collect();
            assert_eq!(got, paths, "count {count}, factor {f}");
        }
        let r: Result<ShortBondsSpec, _> =
            serde_json::from_str(r#"{"count": 1, "length_factor": 0.1, "lenght": 2}"#);
        assert!(r.unwrap_err().to_string().contains("lenght"));
    }
}
