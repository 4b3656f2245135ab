//! What the dashboard shows of one session: its progress through the current episode and the
//! latest steps (monitored voltages and Vref actions) in a bounded ring buffer.
//!
//! Kept beside the episode, behind its own short-held lock, so that reading it for the dashboard
//! never waits for a step in progress (nor delays one).

use std::collections::VecDeque;
use std::sync::Mutex;

use serde::Serialize;

use super::pb;
use crate::reward::RewardTerms;
use crate::scenario::{Episode, EpisodeStatus};
use crate::sync::lock;

/// Steps kept per session for the live chart (a 9-bus episode has 50; older points are dropped).
pub const RING_CAPACITY: usize = 600;

/// One agent step as the chart draws it.
#[derive(Debug, Clone, Serialize)]
pub struct Point {
    /// Agent steps since the reset (0: the observation of the reset).
    pub step: u32,
    pub time_s: f64,
    /// The monitored bus voltages, pu (the observation's current sample, without its history).
    pub vm_pu: Vec<f64>,
    /// The Vrefs in force after this step (at the reset: the initial ones), pu.
    pub vref_pu: Vec<f64>,
    /// The step's reward (0 for the reset point).
    pub reward: f64,
}

/// The session's current episode, for the dashboard.
#[derive(Debug, Default, Clone, Serialize)]
pub struct EpisodeView {
    /// Resets of this session so far (the episode number, from 1).
    pub episode: u64,
    pub step: u32,
    pub time_s: f64,
    /// The sum of the rewards of the episode's steps.
    pub return_so_far: f64,
    /// The reward terms of the latest step (none before the first step).
    pub last_reward: Option<RewardTerms>,
    pub done: bool,
    pub termination_reason: String,
    /// "vm_bus5", … (the buses of `Point::vm_pu`).
    pub voltage_labels: Vec<String>,
    /// "vref_bus2_1", … (the controlled generators of `Point::vref_pu`).
    pub action_labels: Vec<String>,
}

#[derive(Debug, Default)]
struct Inner {
    view: EpisodeView,
    points: VecDeque<Point>,
}

/// Per-session dashboard state (see the module comment).
#[derive(Debug, Default)]
pub struct LiveStats {
    inner: Mutex<Inner>,
}

impl LiveStats {
    /// A new episode began: forget the previous one's points. Returns whether this was the
    /// session's first reset (the one that created it).
    pub fn reset(&self, ep: &Episode) -> bool {
        let p = ep.params();
        let n_monitored = p.monitored_buses.len();
        let mut g = lock(&self.inner);
        let first = g.view.episode == 0;
        g.view = EpisodeView {
            episode: g.view.episode + 1,
            step: ep.steps(),
            time_s: ep.time(),
            return_so_far: 0.0,
            last_reward: None,
            done: !matches!(ep.status(), EpisodeStatus::Running),
            termination_reason: match ep.status() {
                EpisodeStatus::Terminated(r) => r.clone(),
                _ => String::new(),
            },
            voltage_labels: p.monitored_buses.iter().map(|b| format!("vm_bus{b}")).collect(),
            action_labels: p.controlled_generators.iter().map(|g| format!("vref_bus{}_{}", g.bus, g.id.trim())).collect(),
        };
        g.points.clear();
        let vm_pu = ep.observation().iter().take(n_monitored).copied().collect();
        g.points.push_back(Point { step: ep.steps(), time_s: ep.time(), vm_pu, vref_pu: ep.aref().to_vec(), reward: 0.0 });
        first
    }

    /// One step was made (as Step answered it). Returns the simulated time it advanced, s.
    pub fn step(&self, r: &pb::StepResponse) -> f64 {
        let mut g = lock(&self.inner);
        let n_monitored = g.view.voltage_labels.len();
        let info = r.info.clone().unwrap_or_default();
        let c = info.reward_components.unwrap_or_default();
        let advanced = info.time_s - g.view.time_s;
        g.view.step = info.step;
        g.view.time_s = info.time_s;
        g.view.return_so_far += r.reward;
        g.view.last_reward = Some(RewardTerms {
            voltage: c.voltage,
            action: c.action,
            window_voltage: c.window_voltage,
            window_rate: c.window_rate,
            divergence: c.divergence,
        });
        g.view.done = r.terminated || r.truncated;
        g.view.termination_reason = info.termination_reason;
        if g.points.len() == RING_CAPACITY {
            g.points.pop_front();
        }
        let vm_pu = r.observation.as_ref().map(|o| o.values.iter().take(n_monitored).copied().collect()).unwrap_or_default();
        g.points.push_back(Point { step: info.step, time_s: info.time_s, vm_pu, vref_pu: info.applied_action, reward: r.reward });
        advanced
    }

    pub fn view(&self) -> EpisodeView {
        lock(&self.inner).view.clone()
    }

    /// The episode and its kept points with `step > after` (all of them when `after` is None).
    pub fn points_after(&self, after: Option<u32>) -> (EpisodeView, Vec<Point>) {
        let g = lock(&self.inner);
        let points = g.points.iter().filter(|p| after.is_none_or(|a| p.step > a)).cloned().collect();
        (g.view.clone(), points)
    }
}
