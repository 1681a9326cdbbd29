//! The few statistics ashade reports: medians and quartiles of timings, and the straight-line
//! fit the bench's convergence orders (and the lab's model fits) come from.

/// The `q`-quantile of `v` by nearest rank (`q` in [0, 1]); `None` for an empty `v`.
pub fn quantile(mut v: Vec<f64>, q: f64) -> Option<f64> {
    v.sort_by(f64::total_cmp);
    let i = ((v.len() as f64 * q) as usize).min(v.len().checked_sub(1)?);
    v.get(i).copied()
}

/// The median of `v` by nearest rank (the upper middle of an even count).
pub fn median(v: Vec<f64>) -> Option<f64> {
    quantile(v, 0.5)
}

/// (first quartile, median, third quartile) of `v`, interpolated between ranks; NaN for an
/// empty `v`.
pub fn quartiles(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    let at = |q: f64| {
        if v.is_empty() {
            return f64::NAN;
        }
        let x = q * (v.len() - 1) as f64;
        let (i, f) = (x.floor() as usize, x.fract());
        match v.get(i + 1) {
            Some(next) => v[i] * (1.0 - f) + next * f,
            None => v[i],
        }
    };
    (at(0.25), at(0.5), at(0.75))
}

/// The least-squares line y = a + b·x through `points`, as (a, b); `None` for fewer than two
/// points or all at one x.
pub fn line_fit(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    if points.len() < 2 {
        return None;
    }
    let n = points.len() as f64;
    let (sx, sy) = points.iter().fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1));
    let sxx: f64 = points.iter().map(|p| p.0 * p.0).sum();
    let sxy: f64 = points.iter().map(|p| p.0 * p.1).sum();
    let slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    slope.is_finite().then(|| ((sy - slope * sx) / n, slope))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_through_known_points_is_recovered() {
        let pts: Vec<(f64, f64)> = (0..10).map(|i| (i as f64, 2.5 - 0.75 * i as f64)).collect();
        let (a, b) = line_fit(&pts).unwrap();
        assert!((a - 2.5).abs() < 1e-12 && (b + 0.75).abs() < 1e-12, "{a} {b}");
        assert_eq!(line_fit(&[(1.0, 1.0), (1.0, 2.0)]), None);
        assert_eq!(line_fit(&[(1.0, 1.0)]), None);
    }

    #[test]
    fn quantiles_of_a_known_sample() {
        let v: Vec<f64> = (1..=9).map(f64::from).rev().collect();
        assert_eq!(median(v.clone()), Some(5.0));
        assert_eq!(quantile(v.clone(), 0.9), Some(9.0));
        assert_eq!(quartiles(v), (3.0, 5.0, 7.0));
        assert_eq!(median(Vec::new()), None);
        assert!(quartiles(Vec::new()).1.is_nan());
    }
}
