//! Exciter sub-stepping: exciters whose own fast modes the fixed network step cannot integrate
//! stably are advanced with several smaller Heun steps inside each network step.
//!
//! Why: the explicit trapezoidal (Heun) method is stable for a mode λ only where
//! |1 + λh + (λh)²/2| ≤ 1. Some exciter data have an internal mode far outside that region at
//! h = 1/120 s: the ACTIVSg2000 EXAC2 records with KA = 1000, TA = 0.05, KF = 0.49, TE = 0.55
//! (PSS/E Model Library: EXAC2; docs/models.md#exciter-substepping) close a rate-feedback loop with a lightly damped mode near 21 Hz
//! (|λ|h ≈ 1.1, ζ ≈ 0.08): Heun amplifies it by about 5 % per step and a no-disturbance run
//! drifts until the amplifier limits hold it. The mode lives inside the exciter (regulator,
//! exciter integrator, rate feedback); the machine sees it only through EFD.
//!
//! What: at initialisation every exciter is linearised on its own (inputs frozen at their
//! initial values; finite-difference Jacobian) and N (a power of two, at most
//! [`super::SimOptions::max_exciter_substeps`]) is the smallest count such that every
//! eigenvalue with Re λ < 0 and |λ|h/N > 0.1 is integrated with at least half its true decay:
//! `|R(λh/N)| ≤ exp(Re(λ)h/(2N))`, R the Heun amplification. Exciters that pass with N = 1 (all
//! but a few) are integrated with the other states as before. A sub-stepped exciter is advanced
//! over [t, t + h] with N Heun sub-steps, its inputs (terminal voltage and current, field
//! current, stabilizer signal) interpolated linearly between the network solution at t and the
//! one at the predicted state (held at their t values for the predictor stage); its
//! non-windup limits are enforced after each sub-step. This changes no data: with
//! `max_exciter_substeps = 1` every state is integrated by the plain network-step Heun method
//! (PSS/E's method; the EXAC2 units above then oscillate).

use faer::c64;

use crate::models::exciter::{ExciterConsts, ExciterParams};
use crate::models::interface::{ExciterInputs, ExciterModel};

/// Largest number of states an exciter model has (EXPIC1: 7); sub-stepping works on the stack.
pub const MAX_EXCITER_STATES: usize = 12;

/// Eigenvalues with |λ|h below this are integrated accurately by Heun in any case.
const SLOW: f64 = 0.1;

/// The Heun (explicit trapezoid) amplification factor for z = λh.
fn heun_gain(z: c64) -> f64 {
    (c64::new(1.0, 0.0) + z + z * z * 0.5).norm()
}

/// True when Heun with step `h` integrates every fast decaying mode in `eigenvalues` with at
/// least half its true decay per step.
fn step_is_adequate(eigenvalues: &[c64], h: f64) -> bool {
    eigenvalues.iter().all(|l| {
        // Growing, neutral (and NaN) modes are the model's own behaviour; slow ones are accurate.
        if l.re >= 0.0 || l.re.is_nan() || l.norm() * h <= SLOW {
            return true;
        }
        heun_gain(*l * h) <= (0.5 * l.re * h).exp()
    })
}

/// The exciter's Jacobian at state `x` with the inputs frozen, by central differences (at
/// initialisation only: it allocates).
fn jacobian(model: &dyn ExciterModel, x: &[f64], inputs: &ExciterInputs) -> faer::Mat<f64> {
    let n = x.len();
    let mut jac = faer::Mat::<f64>::zeros(n, n);
    let (mut xp, mut fp, mut fm) = (x.to_vec(), vec![0.0; n], vec![0.0; n]);
    for k in 0..n {
        let eps = 1e-7 * x[k].abs().max(1.0);
        xp[k] = x[k] + eps;
        model.derivatives(&xp, inputs, &mut fp);
        xp[k] = x[k] - eps;
        model.derivatives(&xp, inputs, &mut fm);
        xp[k] = x[k];
        for i in 0..n {
            jac[(i, k)] = (fp[i] - fm[i]) / (2.0 * eps);
        }
    }
    jac
}

/// Eigenvalues of the exciter's Jacobian at state `x` with the inputs frozen.
fn eigenvalues(model: &dyn ExciterModel, x: &[f64], inputs: &ExciterInputs) -> Vec<c64> {
    let n = x.len();
    if n == 0 {
        return Vec::new();
    }
    let jac = jacobian(model, x, inputs);
    if jac.as_ref().is_all_finite() {
        jac.eigenvalues().map(|ev| ev.into_iter().map(|l| c64::new(l.re, l.im)).collect()).unwrap_or_default()
    } else {
        Vec::new()
    }
}

/// Adams–Bashforth integration ([`super::Integration::AdamsBashforth2`]): the Jacobian diagonal
/// λ of each exciter state whose own lag is fast, |λ|·h ≥ `z_min` (a transducer TR of a few
/// steps), 0 for the others. Those states are advanced exactly over the step (exponential Euler,
/// inputs held), the others by the Adams–Bashforth formula.
pub fn fast_lags(model: &dyn ExciterModel, x: &[f64], inputs: &ExciterInputs, h: f64, z_min: f64) -> Vec<f64> {
    let jac = jacobian(model, x, inputs);
    (0..x.len())
        .map(|k| {
            let l = jac[(k, k)];
            if l.is_finite() && -l * h >= z_min {
                l
            } else {
                0.0
            }
        })
        .collect()
}

/// Whether the Adams–Bashforth step, with the states of `fast` (nonzero entries) advanced
/// exactly, integrates the exciter's linearisation (inputs frozen) stably: the spectral radius of
/// the step's linear map on (x(t), f(t − h)) must not exceed the largest true amplification
/// max|e^{λh}| over the Jacobian's eigenvalues (1 for a stable exciter), within 1e-4. An exciter
/// that fails is sub-stepped like one the Heun rule finds too fast.
pub fn adams_bashforth_is_adequate(model: &dyn ExciterModel, x: &[f64], inputs: &ExciterInputs, h: f64, fast: &[f64]) -> bool {
    let n = x.len();
    if n == 0 || n > MAX_EXCITER_STATES {
        return true;
    }
    let jac = jacobian(model, x, inputs);
    if !jac.as_ref().is_all_finite() {
        return true;
    }
    // x(t+h) = x + h·(a ∘ J·x − b ∘ f(t−h)), f(t) = J·x; a = 1.5, b = 0.5 (Adams–Bashforth) or
    // a = (e^{λh} − 1)/(λh), b = 0 (a fast lag).
    let mut m = faer::Mat::<f64>::zeros(2 * n, 2 * n);
    for i in 0..n {
        let (a, b) = if fast[i] != 0.0 {
            let z = fast[i] * h;
            (z.exp_m1() / z, 0.0)
        } else {
            (1.5, 0.5)
        };
        for k in 0..n {
            m[(i, k)] = h * a * jac[(i, k)] + if i == k { 1.0 } else { 0.0 };
            m[(n + i, k)] = jac[(i, k)];
        }
        m[(i, n + i)] = -h * b;
    }
    let radius = |ev: Result<Vec<faer::c64>, _>| ev.map(|v| v.iter().map(|l| l.norm()).fold(0.0, f64::max));
    let true_growth = match jac.eigenvalues() {
        Ok(ev) => ev.iter().map(|l| (l.re * h).exp()).fold(1.0, f64::max),
        Err(_) => return true,
    };
    match radius(m.eigenvalues()) {
        Ok(r) => r <= true_growth * (1.0 + 1e-4),
        Err(_) => true,
    }
}

/// The number of sub-steps (a power of two, 1 to `max`) the exciter needs at step `h`.
pub fn exciter_substeps(model: &dyn ExciterModel, x: &[f64], inputs: &ExciterInputs, h: f64, max: usize) -> usize {
    if max <= 1 || x.len() > MAX_EXCITER_STATES {
        return 1;
    }
    let ev = eigenvalues(model, x, inputs);
    let mut n = 1;
    while n < max && !step_is_adequate(&ev, h / n as f64) {
        n *= 2;
    }
    n.min(max)
}

/// Inputs a fraction `s` of the way from `a` to `b` (limiter signals and VREF from `b`).
fn interpolate(a: &ExciterInputs, b: &ExciterInputs, s: f64) -> ExciterInputs {
    let mix = |p: f64, q: f64| p + s * (q - p);
    ExciterInputs {
        ecomp: mix(a.ecomp, b.ecomp),
        eterm: mix(a.eterm, b.eterm),
        v: a.v + (b.v - a.v) * s,
        i: a.i + (b.i - a.i) * s,
        xadifd: mix(a.xadifd, b.xadifd),
        vothsg: mix(a.vothsg, b.vothsg),
        vuel: b.vuel,
        voel: b.voel,
        vref: b.vref,
    }
}

/// Advances the exciter states `x` over one network step `h` with `n` Heun sub-steps, inputs
/// moving linearly from `u0` (at t) to `u1` (at t + h). `x` is updated in place.
/// `c` is `model.consts()` (the derived constants, not recomputed at each of the sub-steps'
/// evaluations).
pub fn integrate_exciter(
    model: &ExciterParams,
    c: &ExciterConsts,
    x: &mut [f64],
    u0: &ExciterInputs,
    u1: &ExciterInputs,
    h: f64,
    n: usize,
) {
    let m = x.len();
    assert!(m <= MAX_EXCITER_STATES);
    let hs = h / n as f64;
    let (mut k1, mut k2, mut xt) = ([0.0; MAX_EXCITER_STATES], [0.0; MAX_EXCITER_STATES], [0.0; MAX_EXCITER_STATES]);
    for j in 0..n {
        let ua = interpolate(u0, u1, j as f64 / n as f64);
        let ub = interpolate(u0, u1, (j + 1) as f64 / n as f64);
        model.derivatives_with(c, x, &ua, &mut k1[..m]);
        for k in 0..m {
            xt[k] = x[k] + hs * k1[k];
        }
        model.enforce_limits(&mut xt[..m]);
        model.derivatives_with(c, &xt[..m], &ub, &mut k2[..m]);
        for k in 0..m {
            x[k] += 0.5 * hs * (k1[k] + k2[k]);
        }
        model.enforce_limits(x);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heun_region() {
        // A real mode inside (−2, 0) is stable, the lightly damped 21 Hz EXAC2 mode at 1/120 s
        // is not.
        assert!(heun_gain(c64::new(-1.0, 0.0)) < 1.0);
        let l = c64::new(-0.08 * 134.0, 134.0 * (1.0f64 - 0.0064).sqrt());
        assert!(heun_gain(l / 120.0) > 1.0);
        assert!(!step_is_adequate(&[l], 1.0 / 120.0));
        assert!(step_is_adequate(&[l], 1.0 / 960.0));
        // Slow and growing modes never ask for sub-steps.
        assert!(step_is_adequate(&[c64::new(-1.0, 5.0), c64::new(0.5, 100.0)], 1.0 / 120.0));
    }

    /// EXST1 at rest: the exciter of the EXST1 validation case with its transducer lag TR.
    fn exst1(tr: f64) -> (crate::models::exciter::exst1::Exst1Params, Vec<f64>, ExciterInputs) {
        let p = crate::models::exciter::exst1::Exst1Params {
            tr,
            vimax: 5.0,
            vimin: -5.0,
            tc: 10.0,
            tb: 20.0,
            ka: 200.0,
            ta: 0.1,
            vrmax: 6.0,
            vrmin: 0.0,
            kc: 0.0,
            kf: 0.0,
            tf: 0.1,
        };
        let mut inputs = ExciterInputs { ecomp: 1.01, eterm: 1.01, xadifd: 2.0, ..Default::default() };
        let mut x = vec![0.0; 4];
        inputs.vref = p.init(2.196, &inputs, &mut x, &mut Vec::new());
        (p, x, inputs)
    }

    #[test]
    fn fast_lags_are_found_by_their_own_time_constant() {
        // TR = 10 ms at h = 5 ms: |λ|h = 0.5 (λ = −1/TR); the 0.1 s regulator (0.05) and the 20 s
        // lead-lag are left to the Adams–Bashforth formula.
        let (p, x, inputs) = exst1(0.01);
        let fast = fast_lags(&p, &x, &inputs, 0.005, 0.3);
        assert!((fast[0] + 100.0).abs() < 1e-4, "{fast:?}");
        assert_eq!(&fast[1..], &[0.0, 0.0, 0.0]);
    }

    #[test]
    fn adams_bashforth_adequacy() {
        // The Adams–Bashforth formula is stable for a real mode only inside (−1, 0) in λh: a 1 ms
        // transducer at h = 5 ms (λh = −5) is not, unless it is advanced exactly.
        let (p, x, inputs) = exst1(0.001);
        let none = vec![0.0; 4];
        assert!(!adams_bashforth_is_adequate(&p, &x, &inputs, 0.005, &none));
        let fast = fast_lags(&p, &x, &inputs, 0.005, 0.3);
        assert!(adams_bashforth_is_adequate(&p, &x, &inputs, 0.005, &fast));
        // At 10 ms the formula alone is stable (λh = −0.5).
        let (p, x, inputs) = exst1(0.01);
        assert!(adams_bashforth_is_adequate(&p, &x, &inputs, 0.005, &none));
    }
}
