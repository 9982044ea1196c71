//! Prints the damage law of one paper bond (Table 2-3, L0 = 2.5 mm): opening,
//! damage and traction along monotonic paths of pure mode I*, pure mode II*
//! and beta = 1, as CSV with a header, plus each path's onset and G_m.
//!
//! `cargo run -p dem-damage --example law_curve`

use dem_damage::{BondGeometry, BondMaterial, LawError};

fn main() -> Result<(), LawError> {
    let material = BondMaterial::paper_table3(182.29e9, 0.3);
    let a_beam = std::f64::consts::PI * (0.6 * 1.25e-3_f64).powi(2);
    let geometry = BondGeometry {
        l0: 2.5e-3,
        a_beam,
        a_vorono: 1.57 * a_beam,
    };
    let (law, _) = material.bond_law(&geometry)?;
    let (mi, mii) = (law.mode_i(), law.mode_ii());
    println!(
        "# bond: L0 = {} m, K_I = {:.6e} Pa/m, delta_eI = {:.6e} m, G_I = {:.6} J/m^2; \
         K_II = {:.6e} Pa/m, delta_eII = {:.6e} m, G_II = {:.6} J/m^2",
        geometry.l0,
        mi.stiffness,
        mi.delta_e,
        mi.fracture_energy,
        mii.stiffness,
        mii.delta_e,
        mii.fracture_energy
    );
    // Unit direction (dI, dII) of each path.
    let half = std::f64::consts::FRAC_1_SQRT_2;
    let paths = [
        ("mode_I*", 1.0, 0.0),
        ("mode_II*", 0.0, 1.0),
        ("beta=1", half, half),
    ];
    for (name, c, s) in paths {
        let state = law.mix(c, s);
        let decay = 1.0 / state.softening_rate;
        println!(
            "# path {name}: onset delta_em = {:.6e} m, K_m = {:.6e} Pa/m, G_m = {:.6} J/m^2, \
             decay length 1/a = {:.6e} m ({:.1} delta_em), peak traction {:.6e} Pa",
            state.delta_em,
            state.k_m,
            state.g_m,
            decay,
            decay / state.delta_em,
            state.k_m * state.delta_em
        );
    }
    println!("path,opening_m,damage,traction_pa,dissipated_j_per_m2");
    for (name, c, s) in paths {
        let onset = law.mix(c, s).delta_em;
        let decay = 1.0 / law.mix(c, s).softening_rate;
        // Ten points up to onset, then up to ten decay lengths past it.
        let openings = (0..=10)
            .map(|k| onset * f64::from(k) / 10.0)
            .chain((1..=40).map(|k| onset + decay * 10.0 * f64::from(k) / 40.0));
        for r in openings {
            let state = law.mix(r * c, r * s);
            let d = state.damage_trial();
            println!(
                "{name},{r:.6e},{d:.6},{:.6e},{:.6e}",
                state.traction(d),
                state.dissipated_energy()
            );
        }
    }
    Ok(())
}
