//! The rewards of the voltage-control study, computed by the co-simulation server.
//!
//! With `v` the monitored voltage magnitudes now, `a` the applied (clipped) action, `aref` the
//! initial Vref of each controlled generator and the window `s_1 … s_k` the monitored voltages
//! sampled once per agent step over the last `window_s` seconds (`k = round(window_s /
//! agent_step_s)`, `s_k` = now, `s_0` the sample one agent step before the window):
//!
//! * (9)  `r = −c1 Σ_i |v_i − Vref| − c2 Σ_j |a_j − aref_j|`
//! * (12) `r = (9) − c3 Σ_{h=1..k} Σ_i |s_h,i − Vref|`
//! * (14) `r = (12) − c4 Σ_{h=1..k} Σ_i |s_h,i − s_{h−1},i| / agent_step_s`
//!
//! The window is sampled per agent step (the observation's history uses the same samples), so the
//! terms do not depend on the integration step. The step in which the simulation diverges gets
//! `−divergence_penalty` alone.

use serde::{Deserialize, Serialize};

/// Which of the study's rewards.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum RewardKind {
    /// Eq. (9): voltage deviation and action deviation.
    #[default]
    Eq9,
    /// Eq. (12): (9) plus the voltage deviation over the window.
    Eq12,
    /// Eq. (14): (12) plus the voltage rate of change over the window.
    Eq14,
}

/// Weights and settings of the reward (`[reward]` in a scenario file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardParams {
    pub kind: RewardKind,
    /// Target voltage, pu.
    pub vref_pu: f64,
    pub c1: f64,
    pub c2: f64,
    pub c3: f64,
    pub c4: f64,
    /// Window ct of (12) and (14), s.
    pub window_s: f64,
    /// Subtracted in the step where the simulation diverges.
    pub divergence_penalty: f64,
}

impl Default for RewardParams {
    fn default() -> Self {
        Self { kind: RewardKind::Eq9, vref_pu: 1.0, c1: 1.0, c2: 1.0, c3: 0.1, c4: 0.1, window_s: 5.0, divergence_penalty: 1000.0 }
    }
}

/// Overrides of [`RewardParams`]: only the fields that are set replace.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RewardOverride {
    pub kind: Option<RewardKind>,
    pub vref_pu: Option<f64>,
    pub c1: Option<f64>,
    pub c2: Option<f64>,
    pub c3: Option<f64>,
    pub c4: Option<f64>,
    pub window_s: Option<f64>,
    pub divergence_penalty: Option<f64>,
}

impl RewardParams {
    pub fn apply(&mut self, o: &RewardOverride) {
        macro_rules! set {
            ($($f:ident),*) => { $( if let Some(v) = o.$f { self.$f = v; } )* };
        }
        set!(kind, vref_pu, c1, c2, c3, c4, window_s, divergence_penalty);
    }

    /// Checks every number; the message names the field.
    pub fn validate(&self) -> Result<(), crate::scenario::ScenarioError> {
        use crate::scenario::ScenarioError;
        let nonneg = [
            ("c1", self.c1),
            ("c2", self.c2),
            ("c3", self.c3),
            ("c4", self.c4),
            ("window_s", self.window_s),
            ("divergence_penalty", self.divergence_penalty),
        ];
        for (name, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ScenarioError::new(format!("reward.{name}"), format!("reward.{name} = {v}: must be finite and >= 0")));
            }
        }
        if !(self.vref_pu.is_finite() && self.vref_pu > 0.0) {
            return Err(ScenarioError::new("reward.vref_pu", format!("reward.vref_pu = {}: must be finite and > 0", self.vref_pu)));
        }
        Ok(())
    }

    /// Window samples `k` for an agent step (at least 1).
    pub fn window_samples(&self, agent_step_s: f64) -> usize {
        ((self.window_s / agent_step_s).round() as usize).max(1)
    }
}

/// The weighted, signed terms of one reward; they add up to [`RewardTerms::total`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct RewardTerms {
    pub voltage: f64,
    pub action: f64,
    pub window_voltage: f64,
    pub window_rate: f64,
    pub divergence: f64,
}

impl RewardTerms {
    pub fn total(&self) -> f64 {
        self.voltage + self.action + self.window_voltage + self.window_rate + self.divergence
    }

    /// The step that diverged.
    pub fn diverged(p: &RewardParams) -> Self {
        Self { divergence: -p.divergence_penalty, ..Self::default() }
    }
}

/// Computes the reward. `window` holds the samples oldest first, the current one last: `k + 1`
/// of them (fewer are allowed; the terms then cover what there is).
pub fn compute(p: &RewardParams, v_now: &[f64], action: &[f64], aref: &[f64], window: &[&[f64]], agent_step_s: f64) -> RewardTerms {
    let dev = |v: &[f64]| v.iter().map(|x| (x - p.vref_pu).abs()).sum::<f64>();
    let mut t = RewardTerms {
        voltage: -p.c1 * dev(v_now),
        action: -p.c2 * action.iter().zip(aref).map(|(a, r)| (a - r).abs()).sum::<f64>(),
        ..RewardTerms::default()
    };
    if matches!(p.kind, RewardKind::Eq12 | RewardKind::Eq14) {
        let k = window.len().saturating_sub(1).max(1).min(window.len());
        let recent = &window[window.len() - k..];
        t.window_voltage = -p.c3 * recent.iter().map(|s| dev(s)).sum::<f64>();
    }
    if p.kind == RewardKind::Eq14 {
        let rate: f64 = window.windows(2).map(|w| w[1].iter().zip(w[0]).map(|(a, b)| (a - b).abs()).sum::<f64>() / agent_step_s).sum();
        t.window_rate = -p.c4 * rate;
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terms_follow_the_equations() {
        let mut p = RewardParams { c1: 2.0, c2: 0.5, c3: 0.1, c4: 0.01, ..RewardParams::default() };
        let s0 = [1.0, 1.0];
        let s1 = [0.98, 1.01];
        let s2 = [0.95, 1.02];
        let w: Vec<&[f64]> = vec![&s0, &s1, &s2];
        let t = compute(&p, &s2, &[1.1, 1.0], &[1.0, 1.05], &w, 1.0);
        assert!((t.voltage - -2.0 * 0.07).abs() < 1e-12);
        assert!((t.action - -0.5 * 0.15).abs() < 1e-12);
        assert_eq!((t.window_voltage, t.window_rate), (0.0, 0.0));
        p.kind = RewardKind::Eq14;
        let t = compute(&p, &s2, &[1.1, 1.0], &[1.0, 1.05], &w, 0.5);
        // Window: s1 and s2 (k = 2 of 3 samples).
        assert!((t.window_voltage - -0.1 * (0.03 + 0.07)).abs() < 1e-12);
        assert!((t.window_rate - -0.01 * ((0.02 + 0.01) + (0.03 + 0.01)) / 0.5).abs() < 1e-12);
        assert!((t.total() - (t.voltage + t.action + t.window_voltage + t.window_rate)).abs() < 1e-15);
    }

    #[test]
    fn overrides_and_validation() {
        let mut p = RewardParams::default();
        p.apply(&RewardOverride { c3: Some(2.0), kind: Some(RewardKind::Eq12), ..Default::default() });
        assert_eq!((p.c3, p.kind, p.c1), (2.0, RewardKind::Eq12, 1.0));
        assert!(p.validate().is_ok());
        p.c4 = f64::NAN;
        let e = p.validate().unwrap_err();
        assert_eq!(e.field, "reward.c4");
        assert!(e.message.contains("c4"), "{e}");
        assert_eq!(RewardParams::default().window_samples(1.0), 5);
    }
}
