//! Small numerics on the series: fits, interpolation, curve errors.

use dem_solver::Sample;

/// Least-squares line `y = a x + b`; `None` with fewer than two distinct x.
pub fn linfit(pts: &[(f64, f64)]) -> Option<(f64, f64)> {
    let n = pts.len() as f64;
    if pts.len() < 2 {
        return None;
    }
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| {
        let a = sxy / sxx;
        (a, my - a * mx)
    })
}

/// Linear interpolation of `y(x)` on points sorted by x (clamped at the ends).
pub fn interp(pts: &[(f64, f64)], x: f64) -> f64 {
    if pts.is_empty() {
        return f64::NAN;
    }
    if x <= pts[0].0 {
        return pts[0].1;
    }
    let k = pts.partition_point(|p| p.0 < x);
    if k >= pts.len() {
        return pts[pts.len() - 1].1;
    }
    let (a, b) = (pts[k - 1], pts[k]);
    if b.0 > a.0 {
        a.1 + (b.1 - a.1) * (x - a.0) / (b.0 - a.0)
    } else {
        b.1
    }
}

/// Relative L2 distance of two curves given on the same grid.
pub fn rel_l2(a: &[f64], reference: &[f64]) -> f64 {
    let num: f64 = a.iter().zip(reference).map(|(x, y)| (x - y).powi(2)).sum();
    let den: f64 = reference.iter().map(|y| y * y).sum();
    if den > 0.0 {
        (num / den).sqrt()
    } else {
        f64::NAN
    }
}

/// Relative difference `|a - b| / |b|`.
pub fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

/// Monotone tension curve: relative L2 of stress(strain) on a common grid of
/// 400 strains over `[0, min(last strain of each run)]`. Each curve is made
/// a function of strain by the running maximum of the strain (a dynamic
/// run can move back a little; the later samples replace the earlier ones).
pub fn monotone_l2(run: &[Sample], reference: &[Sample]) -> f64 {
    let c = monotone(run);
    let r = monotone(reference);
    let (Some(ce), Some(re)) = (c.last(), r.last()) else {
        return f64::NAN;
    };
    let end = ce.0.min(re.0);
    if end <= 0.0 {
        return f64::NAN;
    }
    let n = 400;
    let grid: Vec<f64> = (1..=n).map(|k| end * k as f64 / n as f64).collect();
    let a: Vec<f64> = grid.iter().map(|&x| interp(&c, x)).collect();
    let b: Vec<f64> = grid.iter().map(|&x| interp(&r, x)).collect();
    rel_l2(&a, &b)
}

fn monotone(s: &[Sample]) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(s.len());
    for x in s {
        if !(x.strain.is_finite() && x.stress_pa.is_finite()) {
            continue;
        }
        while out.last().is_some_and(|p| p.0 >= x.strain) {
            out.pop();
        }
        out.push((x.strain, x.stress_pa));
    }
    out
}

/// A segment's curve as stress against the normalised strain travelled in
/// the segment (cumulative |d strain| / its total, in [0, 1]), and that total.
fn segment_curve(s: &[Sample], seg: usize) -> (Vec<(f64, f64)>, f64) {
    let pts: Vec<&Sample> = s.iter().filter(|x| x.segment == seg).collect();
    let mut out = Vec::with_capacity(pts.len());
    let mut arc = 0.0;
    for (k, p) in pts.iter().enumerate() {
        if k > 0 {
            arc += (p.strain - pts[k - 1].strain).abs();
        }
        out.push((arc, p.stress_pa));
    }
    if arc > 0.0 {
        for p in &mut out {
            p.0 /= arc;
        }
    }
    // Equal abscissae (a sample without strain motion) keep the last one.
    out.dedup_by(|b, a| {
        if b.0 <= a.0 {
            a.1 = b.1;
            true
        } else {
            false
        }
    });
    (out, arc)
}

/// Path curve (cyclic): relative L2 of the stress, segment by segment. In
/// each loading segment both curves are parameterised by the normalised
/// strain travelled in that segment, sampled on 100 points; segments are
/// weighted by the reference's strain travel in them. Segments the run did
/// not reach count with a zero stress (a run that stops early has a large
/// error).
pub fn path_l2(run: &[Sample], reference: &[Sample]) -> f64 {
    let nseg = reference.iter().map(|s| s.segment).max().unwrap_or(0);
    let (mut num, mut den) = (0.0, 0.0);
    let n = 100;
    for seg in 0..=nseg {
        let (r, w) = segment_curve(reference, seg);
        if r.len() < 2 || w <= 0.0 {
            continue;
        }
        let (c, _) = segment_curve(run, seg);
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let y = interp(&r, t);
            let x = if c.is_empty() { 0.0 } else { interp(&c, t) };
            num += w * (x - y).powi(2);
            den += w * y * y;
        }
    }
    if den > 0.0 {
        (num / den).sqrt()
    } else {
        f64::NAN
    }
}

/// Every value of a sample is finite.
pub fn finite(s: &Sample) -> bool {
    [
        s.time_s,
        s.strain,
        s.strain_x,
        s.strain_z,
        s.stress_pa,
        s.damage_mean,
        s.w_ext_j,
        s.e_elastic_j,
        s.e_kinetic_j,
        s.w_damage_j,
        s.w_closure_j,
        s.w_damping_j,
        s.balance_error,
    ]
    .iter()
    .all(|v| v.is_finite())
}

/// Formats with a given number of significant digits.
pub fn sig(v: f64, digits: usize) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".into();
    }
    if v.fract() == 0.0 && v.abs() < 1e15 {
        return format!("{v:.0}");
    }
    let mag = v.abs().log10().floor() as i32;
    if (-3..5).contains(&mag) {
        let dec = (digits as i32 - 1 - mag).max(0) as usize;
        format!("{v:.dec$}")
    } else {
        format!("{v:.prec$e}", prec = digits.saturating_sub(1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(strain: f64, stress: f64, segment: usize) -> Sample {
        Sample {
            strain,
            stress_pa: stress,
            segment,
            ..Default::default()
        }
    }

    #[test]
    fn fit_and_interp() {
        let pts = [(0.0, 1.0), (1.0, 3.0), (2.0, 5.0)];
        let (a, b) = linfit(&pts).unwrap();
        assert!((a - 2.0).abs() < 1e-12 && (b - 1.0).abs() < 1e-12);
        assert_eq!(interp(&pts, 0.5), 2.0);
        assert_eq!(interp(&pts, 9.0), 5.0);
    }

    #[test]
    fn curve_errors() {
        let a: Vec<Sample> = (0..50).map(|k| s(k as f64 * 1e-5, k as f64, 0)).collect();
        let b: Vec<Sample> = (0..50)
            .map(|k| s(k as f64 * 1e-5, 1.1 * k as f64, 0))
            .collect();
        assert!(monotone_l2(&a, &a) < 1e-12);
        assert!((monotone_l2(&b, &a) - 0.1).abs() < 1e-9);
        assert!((path_l2(&b, &a) - 0.1).abs() < 1e-9);
        // A run that misses a segment: error of that segment's share.
        let mut c = a.clone();
        c.extend((0..10).map(|k| s(5e-4 - k as f64 * 1e-5, 10.0, 1)));
        let err = path_l2(&a, &c);
        assert!(err > 0.1 && err.is_finite(), "{err}");
    }

    #[test]
    fn significant_digits() {
        assert_eq!(sig(37.912, 3), "37.9");
        assert_eq!(sig(0.2034, 3), "0.203");
        assert_eq!(sig(7.18e-5, 3), "7.18e-5");
    }
}
