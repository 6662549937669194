//! The statistics `curio report` states: per-group summaries of samples-to-goal and Welch's
//! t-test on log samples, with the Student-t distribution computed here (through the
//! regularised incomplete beta function) so the report needs no numerics dependency.

use crate::sweep::{Trial, quantile};

/// A trial's samples-to-goal as the report counts it: the samples spent when solved, and the
/// sample budget (its cap) when not, so an unsolved trial is a lower bound, never dropped. Zero is
/// raised to one so that logarithms exist.
pub fn samples_at_cap(t: &Trial) -> f64 {
    let v = if t.solved { t.samples } else { t.max_samples };
    v.max(1) as f64
}

/// One task × configuration (× budget) of the report.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupStats {
    /// Trials in the group.
    pub n: usize,
    /// Trials that found a plan.
    pub solved: usize,
    /// Median samples (unsolved at the cap).
    pub median: f64,
    /// Mean samples (unsolved at the cap).
    pub mean: f64,
    /// Standard error of that mean (sample standard deviation / √n; 0 for one trial).
    pub sem: f64,
    /// Geometric mean samples: exp of the mean of ln samples. The bars of the figure.
    pub geo_mean: f64,
    /// Standard error of the mean of ln samples: the error bars are geo_mean ×/÷ exp(this).
    pub ln_sem: f64,
    /// Mean planning wall time (s).
    pub mean_wall_s: f64,
}

/// Mean and standard error (sample standard deviation / √n) of `v`; the SEM of one value is 0.
pub fn mean_sem(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    if v.len() < 2 {
        return (m, 0.0);
    }
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

/// The summary of a non-empty group of trials.
pub fn group_stats(trials: &[&Trial]) -> GroupStats {
    let mut v: Vec<f64> = trials.iter().map(|t| samples_at_cap(t)).collect();
    v.sort_by(f64::total_cmp);
    let (mean, sem) = mean_sem(&v);
    let logs: Vec<f64> = v.iter().map(|x| x.ln()).collect();
    let (ln_mean, ln_sem) = mean_sem(&logs);
    let wall: Vec<f64> = trials.iter().map(|t| t.wall_s).collect();
    GroupStats {
        n: v.len(),
        solved: trials.iter().filter(|t| t.solved).count(),
        median: quantile(&v, 0.5),
        mean,
        sem,
        geo_mean: ln_mean.exp(),
        ln_sem,
        mean_wall_s: mean_sem(&wall).0,
    }
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7, nine terms: about 15 significant digits).
pub fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection keeps the series in its accurate range.
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut sum = C[0];
    for (i, c) in C.iter().enumerate().skip(1) {
        sum += c / (x + i as f64);
    }
    let t = x + G + 0.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
}

/// The continued fraction of the incomplete beta function (modified Lentz), accurate where
/// x < (a + 1) / (a + b + 2).
fn beta_fraction(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    const EPS: f64 = 1e-15;
    let guard = |v: f64| if v.abs() < TINY { TINY } else { v };
    let mut c = 1.0;
    let mut d = 1.0 / guard(1.0 - (a + b) * x / (a + 1.0));
    let mut h = d;
    for m in 1..=500 {
        let m = m as f64;
        let even = m * (b - m) * x / ((a + 2.0 * m - 1.0) * (a + 2.0 * m));
        d = 1.0 / guard(1.0 + even * d);
        c = guard(1.0 + even / c);
        h *= d * c;
        let odd = -(a + m) * (a + b + m) * x / ((a + 2.0 * m) * (a + 2.0 * m + 1.0));
        d = 1.0 / guard(1.0 + odd * d);
        c = guard(1.0 + odd / c);
        let step = d * c;
        h *= step;
        if (step - 1.0).abs() < EPS {
            break;
        }
    }
    h
}

/// The regularised incomplete beta function I_x(a, b), for a, b > 0 and x in [0, 1].
pub fn inc_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let front = (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln()).exp();
    // The fraction converges fast on one side of the mean; the symmetry I_x(a,b) = 1 − I_{1−x}(b,a)
    // moves the other side there.
    if x < (a + 1.0) / (a + b + 2.0) { front * beta_fraction(a, b, x) / a } else { 1.0 - front * beta_fraction(b, a, 1.0 - x) / b }
}

/// Two-sided p-value of Student's t with `df` degrees of freedom: P(|T| ≥ |t|).
pub fn t_two_sided_p(t: f64, df: f64) -> f64 {
    if t.is_infinite() {
        return 0.0;
    }
    inc_beta(df / 2.0, 0.5, df / (df + t * t))
}

/// Welch's unequal-variance t-test of two samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Welch {
    /// The t statistic (mean of `a` minus mean of `b`, over the combined standard error).
    pub t: f64,
    /// Welch–Satterthwaite degrees of freedom.
    pub df: f64,
    /// Two-sided p-value.
    pub p: f64,
}

/// Welch's t-test of `a` against `b`; `None` when it is undefined: fewer than two values on a
/// side, or no variance on either (all trials alike, e.g. all unsolved at the same cap).
pub fn welch(a: &[f64], b: &[f64]) -> Option<Welch> {
    if a.len() < 2 || b.len() < 2 {
        return None;
    }
    // All values alike on both sides (e.g. every trial unsolved at the same cap): there is no
    // spread to test against. Checked on the inputs, since rounding in the means can leave a
    // variance of 1e-30 where the exact one is 0.
    let constant = |v: &[f64]| v.iter().all(|x| *x == v[0]);
    if constant(a) && constant(b) {
        return None;
    }
    let var = |v: &[f64], m: f64| v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64;
    let (ma, mb) = (mean_sem(a).0, mean_sem(b).0);
    let sa = var(a, ma) / a.len() as f64;
    let sb = var(b, mb) / b.len() as f64;
    if sa + sb <= 0.0 {
        return None;
    }
    let t = (ma - mb) / (sa + sb).sqrt();
    let df = (sa + sb).powi(2) / (sa * sa / (a.len() - 1) as f64 + sb * sb / (b.len() - 1) as f64);
    Some(Welch { t, df, p: t_two_sided_p(t, df) })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn ln_gamma_matches_factorials_and_half_integers() {
        assert!(close(ln_gamma(1.0), 0.0, 1e-14));
        assert!(close(ln_gamma(2.0), 0.0, 1e-14));
        assert!(close(ln_gamma(10.0), 362_880f64.ln(), 1e-12));
        assert!(close(ln_gamma(0.5), std::f64::consts::PI.sqrt().ln(), 1e-13));
        assert!(close(ln_gamma(0.1), 9.513_507_698_668_732f64.ln(), 1e-12));
    }

    #[test]
    fn incomplete_beta_matches_closed_forms() {
        for x in [0.01, 0.3, 0.5, 0.77, 0.99] {
            assert!(close(inc_beta(1.0, 1.0, x), x, 1e-13));
            assert!(close(inc_beta(3.0, 1.0, x), x.powi(3), 1e-13));
            assert!(close(inc_beta(1.0, 4.0, x), 1.0 - (1.0 - x).powi(4), 1e-13));
            // I_x(2, 3) = Σ_{j=2..4} C(4, j) x^j (1 − x)^(4 − j).
            let y = 1.0 - x;
            assert!(close(inc_beta(2.0, 3.0, x), 6.0 * x * x * y * y + 4.0 * x.powi(3) * y + x.powi(4), 1e-13));
        }
        assert!(close(inc_beta(7.5, 7.5, 0.5), 0.5, 1e-13), "symmetry");
        assert_eq!((inc_beta(2.0, 2.0, 0.0), inc_beta(2.0, 2.0, 1.0)), (0.0, 1.0));
    }

    #[test]
    fn student_t_matches_closed_forms_and_tables() {
        for t in [0.0f64, 0.5, 1.0, 3.0, 20.0] {
            // df = 1 is Cauchy; df = 2 has F(t) = 1/2 + t / (2 √(2 + t²)).
            let cauchy = 1.0 - 2.0 / std::f64::consts::PI * t.atan();
            assert!(close(t_two_sided_p(t, 1.0), cauchy, 1e-12), "df 1, t {t}");
            assert!(close(t_two_sided_p(t, 2.0), 1.0 - t / (2.0 + t * t).sqrt(), 1e-12), "df 2, t {t}");
        }
        // Critical values of the two-sided 5% and 1% tests from the standard tables.
        assert!(close(t_two_sided_p(12.706_204_736, 1.0), 0.05, 1e-9));
        assert!(close(t_two_sided_p(2.228_138_852, 10.0), 0.05, 1e-9));
        assert!(close(t_two_sided_p(2.042_272_456, 30.0), 0.05, 1e-9));
        assert!(close(t_two_sided_p(3.169_272_673, 10.0), 0.01, 1e-9));
        assert!(close(t_two_sided_p(1.959_963_985, 1e6), 0.05, 1e-6), "large df is the normal");
        assert_eq!(t_two_sided_p(f64::INFINITY, 3.0), 0.0);
    }

    #[test]
    fn welch_matches_a_hand_computation() {
        // Means 2 and 5, variances 1 and 0: t = −3 / √(1/3), df = n_a − 1 = 2.
        let w = welch(&[1.0, 2.0, 3.0], &[5.0, 5.0, 5.0]).unwrap();
        let t = -3.0 / (1.0f64 / 3.0).sqrt();
        assert!(close(w.t, t, 1e-12) && close(w.df, 2.0, 1e-12), "{w:?}");
        assert!(close(w.p, 1.0 - t.abs() / (2.0 + t * t).sqrt(), 1e-12), "{w:?}");
        // Equal sizes and variances: df = 2(n − 1) = 4, t = −3 / √(2/3).
        let w = welch(&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0]).unwrap();
        assert!(close(w.t, -3.0 / (2.0f64 / 3.0).sqrt(), 1e-12) && close(w.df, 4.0, 1e-12), "{w:?}");
        // df = 4 has F(t) = 1/2 + x (3 − x²) / 4 with x = t / √(4 + t²), so p = 1 − x (3 − x²) / 2.
        let x = w.t.abs() / (4.0 + w.t * w.t).sqrt();
        assert!(close(w.p, 1.0 - x * (3.0 - x * x) / 2.0, 1e-12), "{w:?}");
        assert_eq!(welch(&[1.0], &[2.0, 3.0]), None);
        assert_eq!(welch(&[4.0, 4.0], &[4.0, 4.0]), None);
        let cap = 4000f64.ln();
        assert_eq!(welch(&[cap; 6], &[cap; 6]), None, "all unsolved at one cap on both sides");
        assert!(welch(&[cap; 6], &[cap, cap, cap, cap, cap, 7.0]).is_some());
    }
}
