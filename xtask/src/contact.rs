//! Check 7: contacts and friction (issue 8). A sliding block on a plane and
//! the energy of the polyhedral contacts (in-process, `dem-contact` alone,
//! `crate::polyhedra`), the cyclic test without friction, with
//! crack-lip friction and with contacts and friction (Figure 5: inelastic
//! strain and energy per cycle against damage), and the compression test
//! with contacts on. The cyclic runs use the plan's size (`--quick`: the
//! ~500-element case of `cases/small`, a few minutes; `--full`: the paper's
//! `cases/cyclic_tc.json`, about 10 minutes); the compression is the small
//! case in both.

use std::fmt::Write as _;

use dem_contact::{ContactLaw, ContactModel, ContactSpheres};
use dem_run::batch::{Batch, Run};
use dem_run::case::VtkSpec;
use dem_solver::config::ContactSpec;
use glam::{DQuat, DVec3};

use crate::Plan;
use crate::cyclic::{cycles, truncate_cycles};
use crate::report::{BALANCE_TOL, Report, Verdict, percent, table};
use crate::runner::shipped;

/// Friction coefficient of the friction runs (concrete on concrete ~0.5-0.7).
const MU: f64 = 0.5;

/// Cycles of the cyclic runs (the small case has 7; the last ones carry D > 0.6).
const CYCLES: usize = 7;

/// Check 7a: the sliding block's three ratios are 1 within this.
const SLIDING_TOL: f64 = 1e-5;
/// Check 7g: the work of the contact loads over the closed cycle, over the
/// largest contact energy, is below this in magnitude.
const CYCLE_WORK_TOL: f64 = 1e-6;
/// Check 7g: the free vibration's largest relative energy error is below this.
const VIBRATION_TOL: f64 = 1e-2;
/// The failure pattern: elements of mean bond damage below this are intact.
const LOW: f64 = 0.05;
/// The failure pattern: elements of mean bond damage at least this are
/// counted as broken.
const BROKEN: f64 = 0.5;
/// Check 7e: the macroscopic damage above which the paper finds the
/// inelastic strain too small.
const HIGH_DAMAGE: f64 = 0.6;

/// The sliding block: a small sphere pressed on a large one (the plane) and
/// dragged tangentially. Returns (steady F_t / (mu N), W_friction / (mu N
/// slip), external work / (spring energy + friction work)), all 1 when exact.
fn sliding_block() -> Result<(f64, f64, f64), String> {
    // The plane is a sphere of radius 100 m: over the drive (~1e-4 m) the
    // normal tilts by 1e-6 and N changes by ~5e-6 (depth u^2/2r of 1e-5).
    let (r_plane, r_block, depth) = (100.0, 1e-2, 1e-5);
    let spheres = ContactSpheres::new(vec![DVec3::ZERO; 2], vec![r_plane, r_block])
        .map_err(|e| e.to_string())?;
    let mut law = ContactLaw::new(30e9, 0.2, MU).map_err(|e| e.to_string())?;
    law.depth_tolerance = 0.0;
    let mut model = ContactModel::new(law, 0.1).map_err(|e| e.to_string())?;
    let q = [DQuat::IDENTITY; 2];
    let base = DVec3::new(0.0, 0.0, r_plane + r_block - depth);
    // The tangential spring runs between the sphere surfaces; over a drive
    // small against the radii, the normal stays along z to O(u/r).
    let step0 = model.step_spheres(&spheres, &[DVec3::ZERO, base], &q);
    let c0 = step0
        .contacts
        .first()
        .ok_or("the block does not touch the plane")?;
    let n_force = c0.normal_force;
    let limit = MU * n_force;
    let k_t = law.tangential_stiffness(r_plane, r_block);
    let u_y = limit / k_t;
    let du = u_y / 32.0;
    let (mut w_fric, mut w_ext, mut f_prev, mut f_t, mut e_t) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let steps = 256;
    for k in 1..=steps {
        let x = base + DVec3::X * (k as f64 * du);
        let step = model.step_spheres(&spheres, &[DVec3::ZERO, x], &q);
        let c = step.contacts.first().ok_or("contact lost while sliding")?;
        f_t = -c.tangential_force.x;
        w_fric += c.friction_work;
        w_ext += 0.5 * (f_prev + f_t) * du;
        f_prev = f_t;
        e_t = c.tangential_energy;
    }
    let slip = steps as f64 * du - u_y;
    Ok((f_t / limit, w_fric / (limit * slip), w_ext / (e_t + w_fric)))
}

/// What a run dissipated by friction and its balance.
fn friction_and_balance(r: &Run) -> (f64, f64) {
    let s = r.samples();
    (
        s.last().map_or(f64::NAN, |x| x.w_friction_j),
        s.iter().map(|x| x.balance_error.abs()).fold(0.0, f64::max),
    )
}

/// Check 7. The cyclic runs use the plan's size (`cases/small` with
/// `--quick`, the paper's `cases` with `--full`); the compression with
/// contacts is the small case in both.
pub fn run(batch: &mut Batch, report: &mut Report, plan: &Plan) {
    let mut body = String::new();
    sliding_block_check(report, &mut body);
    polyhedra_check(report, &mut body);
    if cyclic_friction(batch, report, plan, &mut body).is_err() {
        report.section("7. Contacts and friction", body);
        return;
    }
    compression_contacts(batch, report, &mut body);
    let _ = writeln!(
        body,
        "`{}` reproduces this section.\n",
        report.command_for("contact")
    );
    report.section("7. Contacts and friction", body);
}

/// Check 7a.
fn sliding_block_check(report: &mut Report, body: &mut String) {
    match sliding_block() {
        Ok((force, work, balance)) => {
            let _ = writeln!(
                body,
                "**Sliding block.** A sphere of radius 10 mm pressed 10 um into one of 100 m (the plane: \
                 `dem-contact`, sphere geometry, E 30 GPa, nu 0.2, mu {MU}) and dragged 8 x its stick \
                 displacement in 256 steps: steady tangential force / (mu N) = {force:.12}, friction work / \
                 (mu N x slip) = {work:.12}, external work / (tangential spring energy + friction work) = \
                 {balance:.12}.\n"
            );
            let ok = [force, work, balance]
                .iter()
                .all(|v| (v - 1.0).abs() < SLIDING_TOL);
            report.check(
                "7a",
                "sliding block: F_t/(mu N), W_friction/(mu N slip), W_ext/(E_spring + W_friction)",
                format!("{force:.10}, {work:.10}, {balance:.10}"),
                format!(
                    "1, 1, 1 (Coulomb law with an elastic spring), PASS within {SLIDING_TOL:e} (the curvature \
                     of the 100 m plane moves N by ~5e-6)"
                ),
                Verdict::of(ok),
            );
        }
        Err(e) => report.check("7a", "sliding block", e, String::new(), Verdict::Fail),
    }
}

/// Check 7g.
fn polyhedra_check(report: &mut Report, body: &mut String) {
    match crate::polyhedra::measure() {
        Ok([cycle_new, cycle_old, vib_new, vib_old]) => {
            let _ = writeln!(
                body,
                "**Polyhedral contacts: energy.** Two truncated octahedra (Voronoi cells of the BCC lattice, \
                 1 m across) pressed 1 mm into each other across a hexagonal facet (`dem-contact`, frictionless). \
                 The upper one driven around a closed cycle of small rotations (rocking by up to 2e-3 rad, so \
                 that a side of the facet lifts off; twisting; pressing; sliding): work of the contact loads / \
                 largest contact energy = {cycle_new:.2e} with the contact manifold (`geometry: polyhedra`, the history \
                 carried from step to step as in the solver: the contact keeps its pair of faces), \
                 {cycle_old:.2e} with parry3d's single contact point (the previous polyhedral contact). Left \
                 to vibrate from random velocities and spins (pressed by a constant force, held laterally by \
                 a soft spring, undamped, velocity Verlet, 40 steps per period): largest |E - E0| / E over \
                 200 periods {vib_new:.2e} with the manifold, {vib_old:.2e} with the single point.\n"
            );
            report.check(
                "7g",
                "polyhedral contact (manifold): closed-cycle work / max energy; free vibration, max |E - E0| / E over 200 periods",
                format!(
                    "{cycle_new:.2e}; {vib_new:.2e} (single point: {cycle_old:.2e}; {vib_old:.2e})"
                ),
                format!("|cycle work| < {CYCLE_WORK_TOL:e} max energy, vibration < {VIBRATION_TOL:e}"),
                Verdict::of(cycle_new.abs() < CYCLE_WORK_TOL && vib_new < VIBRATION_TOL),
            );
        }
        Err(e) => report.check(
            "7g",
            "polyhedral contact energy",
            e,
            String::new(),
            Verdict::Fail,
        ),
    }
}

/// Checks 7b-7e: the cyclic test without friction, with crack-lip
/// friction, and with contacts too. `Err` when its case cannot be read
/// (reported as a failed check).
fn cyclic_friction(
    batch: &mut Batch,
    report: &mut Report,
    plan: &Plan,
    body: &mut String,
) -> Result<(), ()> {
    let cyclic_case = plan.case("cyclic_tc");
    let size = if plan.quick { "small" } else { "paper size" };
    let mut base = match shipped(&cyclic_case) {
        Ok(c) => c,
        Err(e) => {
            let f = Verdict::Fail;
            report.check("7b", "cyclic with friction", e, String::new(), f);
            return Err(());
        }
    };
    truncate_cycles(&mut base, CYCLES);
    let mut lips = base.clone();
    lips.model
        .closure
        .get_or_insert_with(Default::default)
        .friction_coefficient = Some(MU);
    let mut contacts = lips.clone();
    contacts.model.contact = Some(ContactSpec {
        friction_coefficient: MU,
        ..Default::default()
    });
    let variants = [
        ("no friction", "contact/cyclic_plain", base),
        ("crack-lip friction", "contact/cyclic_lip_friction", lips),
        (
            "crack-lip friction + contacts",
            "contact/cyclic_contacts",
            contacts,
        ),
    ];
    batch.run_side_by_side(&variants.clone().map(|(_, name, c)| (name.to_string(), c)));
    let mut rows = Vec::new();
    let mut high_damage = Vec::new();
    // Per variant, per cycle: (D, eps0, energy of the cycle) for Figure 5.
    let mut fig5: Vec<(String, Vec<CyclePoint>)> = Vec::new();
    for (id, (label, name, case)) in ["7b", "7c", "7d"].into_iter().zip(variants) {
        let r = batch.run_or_cap(name, &case);
        if !r.ok() {
            rows.push(vec![label.to_string(), r.outcome()]);
            continue;
        }
        let (row, points, worst_high) = friction_row(label, &r);
        rows.push(row);
        high_damage.push((label.to_string(), worst_high));
        fig5.push((label.to_string(), points));
        let (w_f, bal) = friction_and_balance(&r);
        let plain = label == "no friction";
        report.check(
            id,
            &format!("cyclic ({size}), {label}: completed, balance error, friction work booked"),
            format!(
                "{}, max balance error {bal:.2e}, W_friction {w_f:.3e} J",
                r.outcome()
            ),
            format!(
                "completes, balance < {} %, W_friction {}",
                percent(BALANCE_TOL),
                if plain { "= 0" } else { "> 0" }
            ),
            Verdict::of(bal < BALANCE_TOL && if plain { w_f == 0.0 } else { w_f > 0.0 }),
        );
    }
    let _ = writeln!(
        body,
        "**Cyclic test with friction** (`{cyclic_case}`, {CYCLES} cycles, mu = {MU}): as shipped; with \
         the crack-lip friction of closed bonds (`model.closure.friction_coefficient`); with that and contacts \
         between unbonded cells (`model.contact`, spheres, same mu). Per cycle: the macroscopic damage \
         D = 1 - k_unload/k0, the strain at zero stress on unloading (eps0, the inelastic strain) and the \
         energy dissipated in the cycle (damage + friction). The paper (Figure 5) finds the inelastic strain \
         too small at D > {HIGH_DAMAGE} without friction.\n\n{}",
        table(
            &[
                "variant",
                "run time (s)",
                "W_damage (J)",
                "W_friction (J)",
                "max balance error",
                &format!("largest eps0 at D > {HIGH_DAMAGE}"),
                "per cycle",
            ],
            &rows
        )
    );
    let (png, link) = report.figure("cyclic_friction_fig5.png");
    match friction_figure(&png, &fig5) {
        Ok(()) => {
            let _ = writeln!(
                body,
                "![Figure 5 with friction]({link})\n\nThe table's cycles as the paper's Figure 5: inelastic \
                 strain at zero stress (left) and energy dissipated per cycle (right, damage + friction) \
                 against the macroscopic damage of the cycle, per variant.\n"
            );
        }
        Err(e) => {
            let _ = writeln!(body, "(Figure 5 with friction not written: {e})\n");
        }
    }
    if let (Some(plain), Some(best)) = (
        high_damage.first().map(|h| h.1),
        high_damage.iter().skip(1).map(|h| h.1).reduce(f64::max),
    ) {
        report.check(
            "7e",
            &format!("inelastic strain at D > {HIGH_DAMAGE}: with friction / without"),
            format!("{:.2e} / {:.2e}", best, plain),
            format!("report-only: does friction close the paper's gap at D > {HIGH_DAMAGE}?"),
            Verdict::Info,
        );
    }
    Ok(())
}

/// The table row of a completed friction variant, its cycles for Figure 5
/// and its largest inelastic strain at high damage.
fn friction_row(label: &str, r: &Run) -> (Vec<String>, Vec<CyclePoint>, f64) {
    let (_, cs) = cycles(r);
    let (w_f, bal) = friction_and_balance(r);
    let s = r.samples();
    // Energy dissipated per cycle (damage + friction), from the series.
    let seg_end = |seg: usize| {
        s.iter()
            .rev()
            .find(|x| x.segment == seg)
            .map_or(f64::NAN, |x| x.w_damage_j + x.w_friction_j)
    };
    let mut prev = 0.0;
    let mut points = Vec::new();
    let per_cycle: Vec<String> = cs
        .iter()
        .map(|c| {
            let e = seg_end(2 * c.index - 1);
            let d = e - prev;
            prev = e;
            points.push((1.0 - c.unload_ratio, c.eps0, d));
            format!(
                "{}: D {:.2}, eps0 {:.2e}, {:.1} mJ",
                c.index,
                1.0 - c.unload_ratio,
                c.eps0,
                d * 1e3
            )
        })
        .collect();
    let worst_high = cs
        .iter()
        .filter(|c| 1.0 - c.unload_ratio > HIGH_DAMAGE)
        .map(|c| c.eps0)
        .fold(0.0, f64::max);
    let row = vec![
        label.to_string(),
        format!("{:.1}", r.runtime()),
        format!("{:.3e}", s.last().map_or(f64::NAN, |x| x.w_damage_j)),
        format!("{w_f:.3e}"),
        format!("{bal:.2e}"),
        format!("{worst_high:.2e}"),
        per_cycle.join("; "),
    ];
    (row, points, worst_high)
}

/// Check 7f: the small compression case with contacts, against the plain
/// one, and their failure patterns.
fn compression_contacts(batch: &mut Batch, report: &mut Report, body: &mut String) {
    let (mut with, mut without) = match (
        shipped("cases/small/compression_contact.json"),
        shipped("cases/small/compression_monotonic.json"),
    ) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(e), _) | (_, Err(e)) => {
            let what = "compression with contacts";
            report.check("7f", what, e, String::new(), Verdict::Fail);
            return;
        }
    };
    // The last state as VTK, for the failure pattern.
    for c in [&mut with, &mut without] {
        c.output.vtk = Some(VtkSpec {
            every_rows: 100_000_000,
        });
    }
    batch.run_side_by_side(&[
        ("contact/compression_contacts".into(), with.clone()),
        ("contact/compression_plain".into(), without.clone()),
    ]);
    let rw = batch.run_or_cap("contact/compression_contacts", &with);
    let ro = batch.run_or_cap("contact/compression_plain", &without);
    let fc = |r: &Run| -r.stat(|s| s.min_stress_pa);
    let (_, bal) = friction_and_balance(&rw);
    let _ = writeln!(
        body,
        "**Compression with contacts** (`cases/small/compression_contact.json` against \
         `cases/small/compression_monotonic.json`, glued platens, to strain -4e-3): min stress {:.1} MPa \
         with contacts ({} contacts at the end, {} broken bonds, {:.1} s), {:.1} MPa without ({:.1} s); \
         max balance error with contacts {bal:.2e}.\n",
        fc(&rw) * 1e-6,
        rw.stat(|s| s.contacts_at_end as f64),
        rw.samples().last().map_or(0, |x| x.broken_bonds),
        rw.runtime(),
        fc(&ro) * 1e-6,
        ro.runtime(),
    );
    let (png, link) = report.figure("compression_failure_pattern.png");
    match failure_pattern(&png, &[("without contacts", &ro), ("with contacts", &rw)]) {
        Ok(shares) => {
            let _ = writeln!(
                body,
                "![Failure pattern in compression]({link})\n\nFailure pattern at the end of both \
                 compression runs: every element at its final position seen along z (the whole \
                 thickness), marked by its mean bond damage. Elements with mean damage >= {BROKEN}: {}.\n",
                shares.join(", ")
            );
        }
        Err(e) => {
            let _ = writeln!(body, "(failure-pattern figure not written: {e})\n");
        }
    }
    report.check(
        "7f",
        "compression (small) with contacts: completed, balance error",
        format!(
            "{}, max balance error {bal:.2e}, fc {:.1} MPa (without contacts {:.1})",
            rw.outcome(),
            fc(&rw) * 1e-6,
            fc(&ro) * 1e-6
        ),
        format!("completes, balance < {} %", percent(BALANCE_TOL)),
        Verdict::of(rw.ok() && bal < BALANCE_TOL),
    );
}

/// Positions and mean damage of the elements in the last VTK frame of a run
/// (`elements_NNNNNN.vtu`, ASCII, as `dem-run` writes it).
fn last_frame(out: &std::path::Path) -> Result<(Vec<[f64; 3]>, Vec<f64>), String> {
    let last = std::fs::read_dir(out)
        .map_err(|e| format!("{}: {e}", out.display()))?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("elements_") && n.ends_with(".vtu"))
        .max()
        .ok_or_else(|| format!("no elements_*.vtu in {}", out.display()))?;
    let text = std::fs::read_to_string(out.join(&last)).map_err(|e| format!("{last}: {e}"))?;
    // The values of the first DataArray after `marker`.
    let array = |marker: &str| -> Result<Vec<f64>, String> {
        let start = text
            .find(marker)
            .ok_or_else(|| format!("{last}: no {marker}"))?;
        // The rest of the DataArray tag follows the marker.
        let body = &text[start + marker.len()..];
        let open = body.find('>').ok_or_else(|| format!("{last}: bad XML"))? + 1;
        let close = body
            .find("</DataArray>")
            .ok_or_else(|| format!("{last}: bad XML"))?;
        body[open..close]
            .split_whitespace()
            .map(|v| v.parse::<f64>().map_err(|e| format!("{last}: {v}: {e}")))
            .collect()
    };
    let points = array("<Points>\n<DataArray")?;
    let damage = array("Name=\"damage\"")?;
    if points.len() != 3 * damage.len() {
        return Err(format!(
            "{last}: {} coordinates for {} elements",
            points.len(),
            damage.len()
        ));
    }
    let points = points.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
    Ok((points, damage))
}

/// One panel per run: the elements at their final positions, seen along z,
/// in three classes of mean damage. Returns, per run, the share of elements
/// with mean damage >= [`BROKEN`].
fn failure_pattern(path: &std::path::Path, runs: &[(&str, &Run)]) -> Result<Vec<String>, String> {
    use crate::figures::{Panel, Series, Style};
    use plotters::prelude::SeriesLabelPosition;
    let classes = [
        (0.0, LOW, format!("D < {LOW}")),
        (LOW, BROKEN, format!("{LOW} <= D < {BROKEN}")),
        (BROKEN, f64::INFINITY, format!("D >= {BROKEN}")),
    ];
    let mut panels = Vec::new();
    let mut shares = Vec::new();
    for (label, run) in runs {
        if !run.ok() {
            return Err(format!("the run {label} did not complete"));
        }
        let (points, damage) = last_frame(&run.out)?;
        let series = classes
            .iter()
            .map(|(lo, hi, name)| Series {
                label: name.clone(),
                points: points
                    .iter()
                    .zip(&damage)
                    .filter(|(_, d)| (*lo..*hi).contains(*d))
                    .map(|(p, _)| (p[0] * 1e3, p[1] * 1e3))
                    .collect(),
                style: Style::Points,
            })
            .collect();
        let broken = damage.iter().filter(|&&d| d >= BROKEN).count();
        shares.push(format!(
            "{} of {} ({:.1} %) {label}",
            broken,
            damage.len(),
            100.0 * broken as f64 / damage.len().max(1) as f64
        ));
        panels.push(Panel {
            title: format!("compression, {label}: final state"),
            x_desc: "x (mm)".into(),
            y_desc: "y (mm)".into(),
            log_x: false,
            log_y: false,
            series,
            legend: SeriesLabelPosition::UpperRight,
        });
    }
    crate::figures::plot(path, &panels, 560, 520)?;
    Ok(shares)
}

/// One cycle of a cyclic run: macroscopic damage, inelastic strain at zero
/// stress, energy dissipated in the cycle (J).
type CyclePoint = (f64, f64, f64);

/// Figure 5 of the friction variants: per cycle, the inelastic strain and
/// the energy dissipated, against the macroscopic damage.
fn friction_figure(
    path: &std::path::Path,
    variants: &[(String, Vec<CyclePoint>)],
) -> Result<(), String> {
    use crate::figures::{Panel, Series, Style};
    use plotters::prelude::SeriesLabelPosition;
    if variants.iter().all(|(_, p)| p.is_empty()) {
        return Err("no completed cyclic run".into());
    }
    let panel = |title: &str, y_desc: &str, pick: fn(&CyclePoint) -> f64| Panel {
        title: title.into(),
        x_desc: "macroscopic damage D = 1 - k_unload / k0".into(),
        y_desc: y_desc.into(),
        log_x: false,
        log_y: false,
        series: variants
            .iter()
            .map(|(label, points)| Series {
                label: label.clone(),
                points: points.iter().map(|p| (p.0, pick(p))).collect(),
                style: Style::LinePoints,
            })
            .collect(),
        legend: SeriesLabelPosition::UpperLeft,
    };
    crate::figures::plot(
        path,
        &[
            panel(
                "inelastic strain per cycle",
                "strain at zero stress (1e-6)",
                |p| p.1 * 1e6,
            ),
            panel("energy dissipated per cycle", "energy (mJ)", |p| p.2 * 1e3),
        ],
        620,
        480,
    )
}
