//! Stage 4 of the step pipeline: the fixed-step integration method, a strategy
//! ([`Integration`]) that decides how often stages 2–3 (network solution, device derivatives)
//! run within a step and how the states advance from their derivatives.
//!
//! Each method is one function over the state buffers of the step ([`StepBuffers`], taken out of
//! the simulation for the step, so that the stages borrow them beside it), written as the list of
//! its stages; the arithmetic on whole state vectors (predictor, corrector, Adams–Bashforth
//! update) is in the small kernels at the end of this file.

use super::{substep, SimError, Simulation};
use crate::vector::multiversion;

/// The fixed-step integration method of a simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum Integration {
    /// PSS/E's scheme, as its traces show it (docs/models.md#integration): the second-order
    /// Adams–Bashforth formula `x(t+h) = x(t) + h·(1.5·f(t) − 0.5·f(t−h))`, one network
    /// solution per step; at a disturbance (switching, set-point change) the derivative at that
    /// instant is the mean of those before and after it; an exciter state whose own lag is fast
    /// (|∂f/∂x|·h ≥ [`FAST_LAG_Z`]) is advanced exactly over the step with the latest network
    /// solution held; controller outputs (EFD) are computed with the network solution of the
    /// previous step, as PSS/E's model calling order does.
    #[default]
    AdamsBashforth2,
    /// The explicit trapezoidal (Heun) predictor–corrector, two network solutions per step,
    /// outputs from the present network solution.
    Heun,
}

impl std::str::FromStr for Integration {
    type Err = String;
    /// `ab2` or `heun`.
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "ab2" | "adams-bashforth" | "psse" => Ok(Self::AdamsBashforth2),
            "heun" | "trapezoidal" => Ok(Self::Heun),
            other => Err(format!("integration method '{other}': expected ab2 or heun")),
        }
    }
}

/// An exciter state whose Jacobian diagonal λ has |λ|·h at least this is advanced exactly over
/// the step (exponential Euler with the inputs held) instead of by the Adams–Bashforth formula:
/// there the formula's second (parasitic) root exceeds 0.2 in magnitude and makes the state ring
/// (a 10 ms transducer lag at h = 5 ms: |λ|h = 0.5), which PSS/E's traces do not show.
pub const FAST_LAG_Z: f64 = 0.3;

/// The state vector and the work vectors of the integration, all of the simulation's length,
/// allocated once when it is built.
#[derive(Debug, Clone, Default)]
pub(super) struct StepBuffers {
    /// The states at the newest accepted step.
    pub x: Vec<f64>,
    /// The derivatives at `x` (valid while `Simulation::f0_valid`).
    pub f0: Vec<f64>,
    /// Heun: the predicted states, and the derivatives there.
    pub x_pred: Vec<f64>,
    pub f1: Vec<f64>,
    /// The sub-stepped exciters' states advanced over the step (only their ranges are used).
    pub x_sub: Vec<f64>,
    /// Adams–Bashforth: the derivatives at the previous step (valid from the second step on),
    /// and those before the disturbances at the present instant (`Simulation::disturbed`).
    pub f_hist: Vec<f64>,
    pub f_pre: Vec<f64>,
}

impl StepBuffers {
    pub fn new(n_states: usize) -> Self {
        let zeros = || vec![0.0; n_states];
        Self { x: zeros(), f0: zeros(), x_pred: zeros(), f1: zeros(), x_sub: zeros(), f_hist: zeros(), f_pre: zeros() }
    }

    pub fn heap_bytes(&self) -> usize {
        [&self.x, &self.f0, &self.x_pred, &self.f1, &self.x_sub, &self.f_hist, &self.f_pre].into_iter().map(crate::heap::vec_bytes).sum()
    }
}

impl Simulation {
    /// Stages 2–4 of one step of length `h` with the simulation's integration method, from the
    /// accepted state in `buf` to the next one; at its end `buf.f0` holds the derivatives (and
    /// the units the signals) at the new state, which the caller samples.
    pub(super) fn integrate(&mut self, buf: &mut StepBuffers, h: f64) -> Result<(), SimError> {
        let f0_valid = std::mem::replace(&mut self.f0_valid, false);
        let result = match self.opts.integration {
            Integration::Heun => self.heun_step(buf, h, f0_valid),
            Integration::AdamsBashforth2 => {
                let result = self.adams_bashforth_step(buf, h, f0_valid);
                self.f_hist_valid = result.is_ok();
                result
            }
        };
        self.stage_offset = 0.0;
        if result.is_ok() {
            self.f0_valid = true;
        }
        result
    }

    /// Heun: the predictor with the derivatives at x, the corrector with the mean slope, then
    /// the derivatives at the accepted state (the next step's predictor slope, and the algebraic
    /// values the caller samples). Two network solutions per step.
    fn heun_step(&mut self, buf: &mut StepBuffers, h: f64, f0_valid: bool) -> Result<(), SimError> {
        let StepBuffers { x, f0, x_pred, f1, x_sub, .. } = buf;
        if !f0_valid {
            self.derivatives(x, f0)?;
        }
        // Predictor.
        heun_predict(x_pred, x, f0, h);
        self.substep_exciters_predictor(x, x_pred, h);
        self.enforce_limits(x_pred);
        self.stage_offset = h;
        self.extrapolate_voltages();
        self.derivatives(x_pred, f1)?;
        // Corrector.
        self.substep_exciters_corrector(x, x_sub, h);
        heun_correct(x, f0, f1, h);
        self.copy_substepped_exciters(x_sub, x);
        self.enforce_limits(x);
        // The accepted state.
        self.derivatives(x, f0)?;
        self.accept(x, f0, h)
    }

    /// PSS/E's scheme ([`Integration::AdamsBashforth2`]): the derivatives at the present state
    /// (their mean with those before a disturbance at this instant), the Adams–Bashforth update
    /// (fast exciter lags exactly, sub-stepped exciters by their Heun sub-steps with the inputs
    /// held), then the network solution and derivatives at the new state, which the caller
    /// samples and the next step uses. One network solution per step.
    fn adams_bashforth_step(&mut self, buf: &mut StepBuffers, h: f64, f0_valid: bool) -> Result<(), SimError> {
        let StepBuffers { x, f0, x_sub, f_hist, f_pre, .. } = buf;
        if !f0_valid {
            self.derivatives(x, f0)?;
        }
        if self.disturbed {
            disturbance_mean(f0, f_pre, &self.fast_lag_gain);
            self.disturbed = false;
        }
        if !self.f_hist_valid {
            // The first step (from rest, or after a restart): Euler.
            f_hist.copy_from_slice(f0);
        }
        for &k in &self.substepped {
            let r = self.units[k].exciter_states();
            x_sub[r.clone()].copy_from_slice(&x[r]);
        }
        // The formula for every state, then the fast lags again from where they started: exactly,
        // `x += gain·f` (a short list; one branch-free pass over the long vectors).
        for (start, &(k, _)) in self.fast_lag_start.iter_mut().zip(&self.fast_lags) {
            *start = x[k];
        }
        adams_bashforth_update(x, f0, f_hist, h);
        for (&start, &(k, gain)) in self.fast_lag_start.iter().zip(&self.fast_lags) {
            x[k] = start + gain * f0[k];
        }
        for &k in &self.substepped {
            let u = &self.units[k];
            if let (true, Some(e)) = (u.in_service, &u.exciter) {
                let r = u.exciter_states();
                substep::integrate_exciter(e, &u.exciter_consts, &mut x_sub[r.clone()], &u.ex_inputs, &u.ex_inputs, h, u.exciter_substeps);
                x[r.clone()].copy_from_slice(&x_sub[r]);
            }
        }
        self.enforce_limits(x);
        self.stage_offset = h;
        self.extrapolate_voltages();
        self.derivatives(x, f0)?;
        self.accept(x, f0, h)
    }

    /// Heun's predictor for the sub-stepped exciters: their sub-steps from `x` into `x_pred`,
    /// with their inputs held at the values at t.
    fn substep_exciters_predictor(&mut self, x: &[f64], x_pred: &mut [f64], h: f64) {
        for &k in &self.substepped {
            let u = &mut self.units[k];
            u.ex_inputs0 = u.ex_inputs;
            if let (true, Some(e)) = (u.in_service, &u.exciter) {
                let r = u.exciter_states();
                x_pred[r.clone()].copy_from_slice(&x[r.clone()]);
                substep::integrate_exciter(e, &u.exciter_consts, &mut x_pred[r], &u.ex_inputs0, &u.ex_inputs0, h, u.exciter_substeps);
            }
        }
    }

    /// Heun's corrector for the sub-stepped exciters: their sub-steps from `x` into `x_sub`,
    /// with their inputs moving from the values at t to those at the predicted state.
    fn substep_exciters_corrector(&self, x: &[f64], x_sub: &mut [f64], h: f64) {
        for &k in &self.substepped {
            let u = &self.units[k];
            if let (true, Some(e)) = (u.in_service, &u.exciter) {
                let r = u.exciter_states();
                x_sub[r.clone()].copy_from_slice(&x[r.clone()]);
                substep::integrate_exciter(e, &u.exciter_consts, &mut x_sub[r], &u.ex_inputs0, &u.ex_inputs, h, u.exciter_substeps);
            }
        }
    }

    /// The sub-stepped exciters' states from `x_sub` into `x` (in place of the network-step
    /// update).
    fn copy_substepped_exciters(&self, x_sub: &[f64], x: &mut [f64]) {
        for &k in &self.substepped {
            let u = &self.units[k];
            if let (true, Some(_)) = (u.in_service, &u.exciter) {
                let r = u.exciter_states();
                x[r.clone()].copy_from_slice(&x_sub[r]);
            }
        }
    }
}

multiversion! {
    /// Heun's predictor, `x_pred = x + h·f0`.
    fn heun_predict(x_pred: &mut [f64], x: &[f64], f0: &[f64], h: f64) {
        for ((p, &s), &d) in x_pred.iter_mut().zip(x).zip(f0) {
            *p = s + h * d;
        }
    }
}

multiversion! {
    /// Heun's corrector, `x += h/2·(f0 + f1)`.
    fn heun_correct(x: &mut [f64], f0: &[f64], f1: &[f64], h: f64) {
        for ((s, &d0), &d1) in x.iter_mut().zip(f0).zip(f1) {
            *s += 0.5 * h * (d0 + d1);
        }
    }
}

multiversion! {
    /// The derivative at a discontinuity: the mean of the two sides, `f0` after and `f_pre` before
    /// it (a fast lag, which the exact update advances with the new inputs, takes the side after it).
    fn disturbance_mean(f0: &mut [f64], f_pre: &[f64], fast_lag_gain: &[f64]) {
        for ((d, &p), &l) in f0.iter_mut().zip(f_pre).zip(fast_lag_gain) {
            if l == 0.0 {
                *d = 0.5 * (*d + p);
            }
        }
    }
}

multiversion! {
    /// The Adams–Bashforth update `x += h·(1.5·f0 − 0.5·f_hist)`; `f_hist` becomes `f0`, the
    /// next step's history.
    fn adams_bashforth_update(x: &mut [f64], f0: &[f64], f_hist: &mut [f64], h: f64) {
        for ((s, &d), dh) in x.iter_mut().zip(f0).zip(f_hist.iter_mut()) {
            *s += h * (1.5 * d - 0.5 * *dh);
            *dh = d;
        }
    }
}
