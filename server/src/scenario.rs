//! Episodes of the co-simulation server: the scenario (agent step, warm-up, step limit, monitored
//! buses, controlled generators, disturbance, reward) and the [`Episode`] that runs one on a
//! [`Simulation`]. Synchronous and free of tokio/tonic; `rpc/` serves it.
//!
//! Timeline: t = 0 is the power-flow equilibrium. The warm-up runs undisturbed to `warmup_s`; the
//! disturbances due at its end are applied, and the first observation is taken. Each Step sets the
//! controlled generators' Vref (the action, clipped to its bounds), simulates `agent_step_s` and
//! observes. A load change at time t is applied when the simulation reaches t, before the
//! observation taken at t. The step that reaches `max_steps` is truncated; a step in which the
//! simulation diverges is terminated with the divergence penalty.
//!
//! A scenario file (`cases/<case>/scenario.toml`) holds every field of [`ScenarioOverride`] at the
//! top level (unset fields take [`ScenarioParams::default`]) and named presets under
//! `[presets.NAME]` that a Reset can select.

use std::collections::{BTreeMap, VecDeque};
use std::sync::atomic::{AtomicBool, Ordering};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::dynamics::events::EventKind;
use crate::dynamics::{LoadModel, SimError, SimOptions, Simulation};
use crate::io::dyr::DyrData;
use crate::network::Network;
use crate::powerflow::PowerFlowSolution;
use crate::reward::{self, RewardOverride, RewardParams, RewardTerms};
use crate::sync::lock;

/// Largest step limit and history a scenario may ask for (memory per session stays bounded).
const MAX_STEPS_LIMIT: u32 = 1_000_000;
const MAX_HISTORY_SAMPLES: usize = 10_000;
/// Events within this of the simulation time are due.
const EVENT_EPS_S: f64 = 1e-9;

/// A stop flag that is never set (for [`Episode::new`] and [`Episode::step`]).
static NEVER: AtomicBool = AtomicBool::new(false);

/// Why a simulation loop stopped before its end time.
enum RunStop {
    /// The simulation diverged or failed (the episode terminates with this reason).
    Diverged(String),
    /// The caller's stop flag was set (checked between integration steps).
    Interrupted,
}

/// A generator whose exciter Vref the agent sets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlledGenerator {
    pub bus: u32,
    #[serde(default = "default_id")]
    pub id: String,
    /// Action bounds, pu.
    #[serde(default = "default_vref_min")]
    pub vref_min: f64,
    #[serde(default = "default_vref_max")]
    pub vref_max: f64,
}

fn default_id() -> String {
    "1".into()
}
/// The lowest normal operating voltage: a Vref below it only depresses the grid.
fn default_vref_min() -> f64 {
    0.9
}
/// The study's maximum.
fn default_vref_max() -> f64 {
    1.3
}

/// A reactive-load step range at one bus, Mvar.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadStepRange {
    pub bus: u32,
    pub min_mvar: f64,
    pub max_mvar: f64,
}

/// A load change at a time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadChange {
    pub time_s: f64,
    pub bus: u32,
    #[serde(default)]
    pub delta_p_mw: f64,
    #[serde(default)]
    pub delta_q_mvar: f64,
}

/// The episode's disturbance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Disturbance {
    #[default]
    None,
    /// One reactive-load increase of uniform random size at a uniformly drawn bus (or `bus`),
    /// at `time_s` (default: the end of the warm-up).
    RandomLoadStep {
        buses: Vec<LoadStepRange>,
        #[serde(default)]
        bus: Option<u32>,
        #[serde(default)]
        time_s: Option<f64>,
    },
    /// Fixed load changes.
    Schedule { changes: Vec<LoadChange> },
}

/// Everything that defines an episode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScenarioParams {
    /// Simulated time per agent step, s.
    pub agent_step_s: f64,
    /// Undisturbed simulation before the first observation, s.
    pub warmup_s: f64,
    pub max_steps: u32,
    /// Integration step, s.
    pub integration_step_s: f64,
    /// "P,Q" load conversion (see [`LoadModel`]).
    pub load_model: String,
    pub monitored_buses: Vec<u32>,
    pub controlled_generators: Vec<ControlledGenerator>,
    /// History window of the observation, s (0: current values only).
    pub observation_history_s: f64,
    pub disturbance: Disturbance,
    pub angle_limit_deg: f64,
    pub reward: RewardParams,
}

impl Default for ScenarioParams {
    fn default() -> Self {
        let sim = SimOptions::default();
        Self {
            agent_step_s: 1.0,
            warmup_s: 5.0,
            max_steps: 50,
            integration_step_s: sim.dt,
            load_model: "i,z".into(),
            monitored_buses: Vec::new(),
            controlled_generators: Vec::new(),
            observation_history_s: 0.0,
            disturbance: Disturbance::None,
            angle_limit_deg: sim.angle_limit_deg,
            reward: RewardParams::default(),
        }
    }
}

/// Overrides of a scenario: set fields (and non-empty lists) replace.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioOverride {
    pub agent_step_s: Option<f64>,
    pub warmup_s: Option<f64>,
    pub max_steps: Option<u32>,
    pub integration_step_s: Option<f64>,
    pub load_model: Option<String>,
    #[serde(default)]
    pub monitored_buses: Vec<u32>,
    #[serde(default)]
    pub controlled_generators: Vec<ControlledGenerator>,
    pub observation_history_s: Option<f64>,
    pub disturbance: Option<Disturbance>,
    pub angle_limit_deg: Option<f64>,
    #[serde(default)]
    pub reward: RewardOverride,
}

/// A scenario file: the case's scenario and its named presets.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    #[serde(flatten)]
    pub base: ScenarioOverride,
    #[serde(default)]
    pub presets: BTreeMap<String, ScenarioOverride>,
}

impl ScenarioFile {
    /// Parses a scenario file; `source` names it in messages.
    pub fn parse(text: &str, source: &str) -> Result<Self, String> {
        toml::from_str(text).map_err(|e| format!("{source}: {e}"))
    }

    /// The case's scenario.
    pub fn scenario(&self) -> ScenarioParams {
        let mut s = ScenarioParams::default();
        s.apply(&self.base);
        s
    }

    /// The case's scenario with a preset applied (`""`: none); presets match case-insensitively.
    pub fn with_preset(&self, preset: &str) -> Result<ScenarioParams, String> {
        let mut s = self.scenario();
        if !preset.is_empty() {
            let (_, p) = self
                .presets
                .iter()
                .find(|(k, _)| k.eq_ignore_ascii_case(preset))
                .ok_or_else(|| format!("preset '{preset}' is not defined (presets: {})", self.presets.keys().cloned().collect::<Vec<_>>().join(", ")))?;
            s.apply(p);
        }
        Ok(s)
    }
}

impl ScenarioParams {
    pub fn apply(&mut self, o: &ScenarioOverride) {
        macro_rules! set {
            ($($f:ident),*) => { $( if let Some(v) = &o.$f { self.$f = v.clone(); } )* };
        }
        set!(agent_step_s, warmup_s, max_steps, integration_step_s, load_model, observation_history_s, disturbance, angle_limit_deg);
        if !o.monitored_buses.is_empty() {
            self.monitored_buses = o.monitored_buses.clone();
        }
        if !o.controlled_generators.is_empty() {
            self.controlled_generators = o.controlled_generators.clone();
        }
        self.reward.apply(&o.reward);
    }

    /// Samples per bus in the observation.
    pub fn observation_samples(&self) -> usize {
        ((self.observation_history_s / self.agent_step_s).round() as usize).max(1)
    }

    pub fn observation_size(&self) -> usize {
        self.monitored_buses.len() * self.observation_samples()
    }

    /// "vm_bus5", then "vm_bus5_lag1", … for the history.
    pub fn observation_labels(&self) -> Vec<String> {
        let mut out = Vec::with_capacity(self.observation_size());
        for lag in 0..self.observation_samples() {
            for b in &self.monitored_buses {
                out.push(if lag == 0 { format!("vm_bus{b}") } else { format!("vm_bus{b}_lag{lag}") });
            }
        }
        out
    }

    /// Checks the numbers and the references into the network; the message names the field.
    pub fn validate(&self, net: &Network) -> Result<(), String> {
        let pos = |name: &str, v: f64| if v.is_finite() && v > 0.0 { Ok(()) } else { Err(format!("{name} = {v}: must be finite and > 0")) };
        let nonneg = |name: &str, v: f64| if v.is_finite() && v >= 0.0 { Ok(()) } else { Err(format!("{name} = {v}: must be finite and >= 0")) };
        pos("agent_step_s", self.agent_step_s)?;
        pos("integration_step_s", self.integration_step_s)?;
        pos("angle_limit_deg", self.angle_limit_deg)?;
        nonneg("warmup_s", self.warmup_s)?;
        nonneg("observation_history_s", self.observation_history_s)?;
        if self.integration_step_s > self.agent_step_s {
            return Err(format!("integration_step_s = {} is longer than agent_step_s = {}", self.integration_step_s, self.agent_step_s));
        }
        if self.agent_step_s / self.integration_step_s > 1e6 || self.warmup_s / self.integration_step_s > 1e7 {
            return Err("integration_step_s is too small for the agent step or warm-up (more than 1e6 steps per agent step)".into());
        }
        if self.max_steps == 0 || self.max_steps > MAX_STEPS_LIMIT {
            return Err(format!("max_steps = {}: must be in 1..={MAX_STEPS_LIMIT}", self.max_steps));
        }
        self.load_model.parse::<LoadModel>().map_err(|e| format!("load_model: {e}"))?;
        if self.observation_samples() > MAX_HISTORY_SAMPLES || self.reward.window_samples(self.agent_step_s) > MAX_HISTORY_SAMPLES {
            return Err(format!("history window longer than {MAX_HISTORY_SAMPLES} agent steps"));
        }
        self.reward.validate()?;
        let bus = |what: &str, b: u32| net.bus_index(b).filter(|&i| !net.buses[i].is_star_point).map(|_| ()).ok_or_else(|| format!("{what}: bus {b} is not in the case"));
        if self.monitored_buses.is_empty() {
            return Err("monitored_buses is empty".into());
        }
        for &b in &self.monitored_buses {
            bus("monitored_buses", b)?;
        }
        for g in &self.controlled_generators {
            bus("controlled_generators", g.bus)?;
            if net.generator_index(g.bus, &g.id).is_none() {
                return Err(format!("controlled_generators: no generator at bus {} id {}", g.bus, g.id));
            }
            if !(g.vref_min.is_finite() && g.vref_max.is_finite() && g.vref_min <= g.vref_max) {
                return Err(format!("controlled_generators: bus {} id {}: bounds [{}, {}] must be finite with min <= max", g.bus, g.id, g.vref_min, g.vref_max));
            }
        }
        match &self.disturbance {
            Disturbance::None => {}
            Disturbance::RandomLoadStep { buses, bus: given, time_s } => {
                if buses.is_empty() {
                    return Err("disturbance.random_load_step: buses is empty".into());
                }
                for r in buses {
                    bus("disturbance.random_load_step.buses", r.bus)?;
                    if !(r.min_mvar.is_finite() && r.max_mvar.is_finite() && r.min_mvar <= r.max_mvar) {
                        return Err(format!("disturbance.random_load_step: bus {}: range [{}, {}] must be finite with min <= max", r.bus, r.min_mvar, r.max_mvar));
                    }
                }
                if let Some(g) = given {
                    if !buses.iter().any(|r| r.bus == *g) {
                        return Err(format!("disturbance.random_load_step.bus = {g} is not one of its buses"));
                    }
                }
                if let Some(t) = time_s {
                    nonneg("disturbance.random_load_step.time_s", *t)?;
                }
            }
            Disturbance::Schedule { changes } => {
                for c in changes {
                    nonneg("disturbance.schedule.time_s", c.time_s)?;
                    bus("disturbance.schedule", c.bus)?;
                    if !(c.delta_p_mw.is_finite() && c.delta_q_mvar.is_finite()) {
                        return Err(format!("disturbance.schedule: bus {}: the change must be finite", c.bus));
                    }
                }
            }
        }
        Ok(())
    }

    /// The load changes of an episode, drawn with `seed`, in time order.
    pub fn draw_disturbances(&self, seed: u64) -> Vec<LoadChange> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut out = match &self.disturbance {
            Disturbance::None => Vec::new(),
            Disturbance::RandomLoadStep { buses, bus, time_s } => {
                let pick = rng.random_range(0..buses.len());
                let r = bus.and_then(|b| buses.iter().find(|r| r.bus == b)).unwrap_or(&buses[pick]);
                let q = if r.max_mvar > r.min_mvar { rng.random_range(r.min_mvar..=r.max_mvar) } else { r.min_mvar };
                vec![LoadChange { time_s: time_s.unwrap_or(self.warmup_s), bus: r.bus, delta_p_mw: 0.0, delta_q_mvar: q }]
            }
            Disturbance::Schedule { changes } => changes.clone(),
        };
        out.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
        out
    }
}

/// Errors of an episode.
#[derive(Debug, thiserror::Error)]
pub enum EpisodeError {
    #[error("invalid scenario: {0}")]
    InvalidScenario(String),
    #[error("invalid action: {0}")]
    InvalidAction(String),
    #[error("the episode is over ({0}): call Reset")]
    Ended(String),
    #[error("cannot build the simulation: {0}")]
    Build(#[source] SimError),
    /// The caller's stop flag was set: a Reset's warm-up or a Step stopped between two
    /// integration steps. An interrupted Step leaves its episode terminated (the simulation is
    /// in the middle of an agent step); an interrupted build leaves nothing behind.
    #[error("{0}")]
    Interrupted(String),
}

/// How the episode stands.
#[derive(Debug, Clone, PartialEq)]
pub enum EpisodeStatus {
    Running,
    Terminated(String),
    Truncated,
}

/// The result of one step.
#[derive(Debug, Clone)]
pub struct StepOutcome {
    pub observation: Vec<f64>,
    pub reward: RewardTerms,
    pub terminated: bool,
    pub truncated: bool,
    pub termination_reason: Option<String>,
    pub applied_action: Vec<f64>,
    pub action_clipped: bool,
    pub integration_steps: u32,
    pub network_solutions: u64,
}

/// Warmed-up simulations to fork on Reset. The part of the warm-up before the first disturbance
/// is the same for every seed of a scenario, so it is simulated once and cloned afterwards
/// (a Reset of the 2000-bus case then costs a clone instead of 600 integration steps).
#[derive(Default)]
pub struct WarmupCache {
    entries: std::sync::Mutex<Vec<(String, std::sync::Arc<WarmStart>)>>,
}

/// A simulation after the undisturbed prefix of its warm-up, with the samples taken so far.
struct WarmStart {
    sim: Simulation,
    history: VecDeque<Vec<f64>>,
}

impl WarmupCache {
    /// Scenarios kept at once (oldest dropped first).
    const CAPACITY: usize = 8;

    fn get(&self, key: &str) -> Option<std::sync::Arc<WarmStart>> {
        let entries = lock(&self.entries);
        entries.iter().find(|(k, _)| k == key).map(|(_, w)| w.clone())
    }

    fn put(&self, key: String, warm: WarmStart) {
        let mut entries = lock(&self.entries);
        if entries.iter().any(|(k, _)| *k == key) {
            return;
        }
        if entries.len() >= Self::CAPACITY {
            entries.remove(0);
        }
        entries.push((key, std::sync::Arc::new(warm)));
    }

    /// Number of warmed-up scenarios held.
    pub fn len(&self) -> usize {
        lock(&self.entries).len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// One episode on its own simulation. Cloning copies its whole state (simulation, history,
/// disturbances still to come, step count and status): the copy continues exactly as the
/// original would for the same actions (the server's snapshots).
#[derive(Clone)]
pub struct Episode {
    sim: Simulation,
    params: ScenarioParams,
    /// Initial Vref of each controlled generator (aref).
    aref: Vec<f64>,
    disturbances: Vec<LoadChange>,
    next_disturbance: usize,
    /// Monitored voltages sampled once per agent step, oldest first.
    history: VecDeque<Vec<f64>>,
    history_capacity: usize,
    step: u32,
    status: EpisodeStatus,
    observation: Vec<f64>,
}

impl Episode {
    /// Builds the simulation at equilibrium, runs the warm-up and takes the first observation.
    /// A divergence during the warm-up is not an error: the episode starts terminated.
    pub fn new(net: &Network, dyr: &DyrData, pf: &PowerFlowSolution, params: ScenarioParams, seed: u64) -> Result<Self, EpisodeError> {
        Self::new_cached(net, dyr, pf, params, seed, None)
    }

    /// As [`Episode::new`], forking the undisturbed prefix of the warm-up from `cache` when it
    /// holds this scenario (and adding it when not). The trajectory is the same either way.
    pub fn new_cached(
        net: &Network,
        dyr: &DyrData,
        pf: &PowerFlowSolution,
        params: ScenarioParams,
        seed: u64,
        cache: Option<&WarmupCache>,
    ) -> Result<Self, EpisodeError> {
        Self::new_interruptible(net, dyr, pf, params, seed, cache, &NEVER)
    }

    /// As [`Episode::new_cached`], stopping the warm-up between two integration steps once `stop`
    /// is set ([`EpisodeError::Interrupted`]; nothing is added to the cache then). `stop` is read
    /// once per integration step (a relaxed atomic load).
    pub fn new_interruptible(
        net: &Network,
        dyr: &DyrData,
        pf: &PowerFlowSolution,
        params: ScenarioParams,
        seed: u64,
        cache: Option<&WarmupCache>,
        stop: &AtomicBool,
    ) -> Result<Self, EpisodeError> {
        params.validate(net).map_err(EpisodeError::InvalidScenario)?;
        let opts = SimOptions {
            dt: params.integration_step_s,
            load_model: params.load_model.parse().map_err(EpisodeError::InvalidScenario)?,
            angle_limit_deg: params.angle_limit_deg,
            ..SimOptions::default()
        };
        let sim = Simulation::new(net, dyr, pf, opts).map_err(EpisodeError::Build)?;
        let mut aref = Vec::with_capacity(params.controlled_generators.len());
        for g in &params.controlled_generators {
            let s = sim.unit_signals(g.bus, &g.id).map_err(|e| EpisodeError::InvalidScenario(format!("controlled_generators: {e}")))?;
            if !s.has_machine {
                return Err(EpisodeError::InvalidScenario(format!("controlled_generators: bus {} id {} has no machine model", g.bus, g.id)));
            }
            aref.push(s.vref);
        }
        let disturbances = params.draw_disturbances(seed);
        let history_capacity = params.observation_samples().max(params.reward.window_samples(params.agent_step_s) + 1);
        let mut ep = Self {
            sim,
            aref,
            disturbances,
            next_disturbance: 0,
            history: VecDeque::with_capacity(history_capacity),
            history_capacity,
            step: 0,
            status: EpisodeStatus::Running,
            observation: Vec::new(),
            params,
        };
        for g in ep.params.controlled_generators.clone() {
            // Setting the initial value back checks that the generator has an exciter.
            let value = ep.sim.unit_signals(g.bus, &g.id).map(|s| s.vref).unwrap_or(0.0);
            ep.sim
                .apply(&EventKind::SetVref { bus: g.bus, id: g.id.clone(), value })
                .map_err(|e| EpisodeError::InvalidScenario(format!("controlled_generators: {e}")))?;
        }
        // Warm-up, sampled at the agent-step instants that lead up to its end.
        let dt_a = ep.params.agent_step_s;
        let warmup = ep.params.warmup_s;
        let mut times: Vec<f64> = (0..history_capacity).map(|m| warmup - m as f64 * dt_a).filter(|&t| t >= -EVENT_EPS_S).collect();
        times.reverse();
        // The samples before the first disturbance do not depend on the seed: fork them from the
        // cache, or simulate them and offer them to it.
        let first_disturbance = ep.disturbances.first().map_or(f64::INFINITY, |d| d.time_s);
        let prefix = times.iter().take_while(|&&t| t < first_disturbance - EVENT_EPS_S).count();
        let key = cache.map(|_| {
            let mut undisturbed = ep.params.clone();
            undisturbed.disturbance = Disturbance::None;
            format!("{prefix}|{}", serde_json::to_string(&undisturbed).unwrap_or_default())
        });
        let mut start = 0;
        if let (Some(cache), Some(key)) = (cache, &key) {
            if let Some(warm) = cache.get(key) {
                ep.sim = warm.sim.clone();
                ep.history = warm.history.clone();
                start = prefix;
            }
        }
        // The fork point: as late as possible before the first disturbance (it is applied by the
        // first `run_to` after the fork).
        let fork_at = times.get(prefix).map_or(f64::INFINITY, |&t| t.max(0.0)).min(first_disturbance);
        for (k, &t) in times.iter().enumerate().skip(start) {
            if k == prefix && start == 0 {
                if let (Some(cache), Some(key)) = (cache, key.clone()) {
                    if fork_at.is_finite() {
                        match ep.advance_undisturbed(fork_at, stop) {
                            Ok(()) => {}
                            Err(RunStop::Diverged(reason)) => {
                                ep.status = EpisodeStatus::Terminated(reason);
                                break;
                            }
                            Err(RunStop::Interrupted) => return Err(ep.interrupted_warmup()),
                        }
                        cache.put(key, WarmStart { sim: ep.sim.clone(), history: ep.history.clone() });
                    }
                }
            }
            match ep.run_to(t.max(0.0), stop) {
                Ok(()) => {}
                Err(RunStop::Diverged(reason)) => {
                    ep.status = EpisodeStatus::Terminated(reason);
                    break;
                }
                Err(RunStop::Interrupted) => return Err(ep.interrupted_warmup()),
            }
            ep.record_sample();
        }
        if ep.history.is_empty() {
            ep.record_sample();
        }
        while ep.history.len() < history_capacity {
            let first = ep.history.front().unwrap().clone();
            ep.history.push_front(first);
        }
        ep.observation = ep.build_observation();
        Ok(ep)
    }

    fn interrupted_warmup(&self) -> EpisodeError {
        EpisodeError::Interrupted(format!("the warm-up was stopped at t = {:.4} s of {} s", self.sim.time(), self.params.warmup_s))
    }

    /// One integration step, unless `stop` is set.
    fn integrate(&mut self, stop: &AtomicBool) -> Result<(), RunStop> {
        if stop.load(Ordering::Relaxed) {
            return Err(RunStop::Interrupted);
        }
        match self.sim.step() {
            Ok(()) => Ok(()),
            Err(SimError::Diverged { reason, time }) => Err(RunStop::Diverged(format!("simulation diverged at t = {time:.4} s: {reason}"))),
            Err(e) => Err(RunStop::Diverged(format!("simulation failed at t = {:.4} s: {e}", self.sim.time()))),
        }
    }

    /// Simulates to `t_end` without applying any load change (the warm-up's fork point).
    fn advance_undisturbed(&mut self, t_end: f64, stop: &AtomicBool) -> Result<(), RunStop> {
        let dt = self.params.integration_step_s;
        while self.sim.time() < t_end - 0.5 * dt {
            self.integrate(stop)?;
        }
        Ok(())
    }

    /// Simulates to `t_end`, applying the load changes that fall due.
    fn run_to(&mut self, t_end: f64, stop: &AtomicBool) -> Result<(), RunStop> {
        let dt = self.params.integration_step_s;
        loop {
            while let Some(d) = self.disturbances.get(self.next_disturbance) {
                if d.time_s > self.sim.time() + EVENT_EPS_S {
                    break;
                }
                let kind = EventKind::ChangeLoad { bus: d.bus, id: None, delta_p_mw: d.delta_p_mw, delta_q_mvar: d.delta_q_mvar };
                self.next_disturbance += 1;
                self.sim
                    .apply(&kind)
                    .map_err(|e| RunStop::Diverged(format!("simulation diverged at t = {:.4} s applying the load change at bus {}: {e}", self.sim.time(), d.bus)))?;
            }
            if self.sim.time() >= t_end - 0.5 * dt {
                return Ok(());
            }
            self.integrate(stop)?;
        }
    }

    fn monitored_voltages(&self) -> Vec<f64> {
        let v = self.sim.bus_voltages();
        let net = self.sim.network();
        self.params.monitored_buses.iter().map(|&b| v[net.bus_index(b).expect("validated")].norm()).collect()
    }

    fn record_sample(&mut self) {
        let mut s = self.monitored_voltages();
        if let Some(prev) = self.history.back() {
            for (x, p) in s.iter_mut().zip(prev) {
                if !x.is_finite() {
                    *x = *p;
                }
            }
        }
        if self.history.len() == self.history_capacity {
            self.history.pop_front();
        }
        self.history.push_back(s);
    }

    fn build_observation(&self) -> Vec<f64> {
        let k = self.params.observation_samples();
        let mut out = Vec::with_capacity(self.params.observation_size());
        for lag in 0..k {
            out.extend_from_slice(&self.history[self.history.len() - 1 - lag]);
        }
        out
    }

    /// Applies an action (absolute Vref per controlled generator, clipped) and simulates one
    /// agent step.
    pub fn step(&mut self, action: &[f64]) -> Result<StepOutcome, EpisodeError> {
        self.step_interruptible(action, &NEVER)
    }

    /// As [`Episode::step`], stopping between two integration steps once `stop` is set (read
    /// once per integration step, a relaxed atomic load). A step stopped that way returns
    /// [`EpisodeError::Interrupted`] and ends the episode: its simulation is in the middle of an
    /// agent step, so it cannot go on as if the step had been made or not made. A flag set before
    /// the call leaves the episode untouched (the same error, nothing simulated).
    pub fn step_interruptible(&mut self, action: &[f64], stop: &AtomicBool) -> Result<StepOutcome, EpisodeError> {
        match &self.status {
            EpisodeStatus::Running => {}
            EpisodeStatus::Terminated(reason) => return Err(EpisodeError::Ended(format!("terminated: {reason}"))),
            EpisodeStatus::Truncated => return Err(EpisodeError::Ended("truncated: the step limit was reached".into())),
        }
        let n = self.params.controlled_generators.len();
        if action.len() != n {
            return Err(EpisodeError::InvalidAction(format!("expected {n} values (one per controlled generator), got {}", action.len())));
        }
        if let Some(k) = action.iter().position(|a| !a.is_finite()) {
            return Err(EpisodeError::InvalidAction(format!("action[{k}] = {} is not finite", action[k])));
        }
        if stop.load(Ordering::Relaxed) {
            return Err(EpisodeError::Interrupted(format!("step {} was not started (the episode is unchanged)", self.step + 1)));
        }
        let mut applied = Vec::with_capacity(n);
        let mut clipped = false;
        let mut failure = None;
        for (g, &a) in self.params.controlled_generators.iter().zip(action) {
            let v = a.clamp(g.vref_min, g.vref_max);
            clipped |= v != a;
            applied.push(v);
            if let Err(e) = self.sim.apply(&EventKind::SetVref { bus: g.bus, id: g.id.clone(), value: v }) {
                failure.get_or_insert(format!("setting Vref at bus {}: {e}", g.bus));
            }
        }
        let before = self.sim.counters();
        let t_end = self.sim.time() + self.params.agent_step_s;
        let result = match failure {
            Some(f) => Err(f),
            None => match self.run_to(t_end, stop) {
                Ok(()) => Ok(()),
                Err(RunStop::Diverged(reason)) => Err(reason),
                Err(RunStop::Interrupted) => {
                    let msg = format!("step {} was stopped at t = {:.4} s, before its end at t = {t_end:.4} s: the episode is over", self.step + 1, self.sim.time());
                    self.status = EpisodeStatus::Terminated(msg.clone());
                    return Err(EpisodeError::Interrupted(msg));
                }
            },
        };
        let after = self.sim.counters();
        self.step += 1;
        self.record_sample();
        self.observation = self.build_observation();
        let (reward, terminated, truncated, reason) = match result {
            Err(reason) => {
                self.status = EpisodeStatus::Terminated(reason.clone());
                (RewardTerms::diverged(&self.params.reward), true, false, Some(reason))
            }
            Ok(()) => {
                let k = self.params.reward.window_samples(self.params.agent_step_s);
                let window: Vec<&[f64]> = self.history.iter().skip(self.history.len().saturating_sub(k + 1)).map(|s| s.as_slice()).collect();
                let now = self.history.back().unwrap();
                let r = reward::compute(&self.params.reward, now, &applied, &self.aref, &window, self.params.agent_step_s);
                let truncated = self.step >= self.params.max_steps;
                if truncated {
                    self.status = EpisodeStatus::Truncated;
                }
                (r, false, truncated, None)
            }
        };
        Ok(StepOutcome {
            observation: self.observation.clone(),
            reward,
            terminated,
            truncated,
            termination_reason: reason,
            applied_action: applied,
            action_clipped: clipped,
            integration_steps: (after.steps - before.steps) as u32,
            network_solutions: (after.network_solutions - before.network_solutions) as u64,
        })
    }

    pub fn observation(&self) -> &[f64] {
        &self.observation
    }
    pub fn params(&self) -> &ScenarioParams {
        &self.params
    }
    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }
    pub fn time(&self) -> f64 {
        self.sim.time()
    }
    pub fn steps(&self) -> u32 {
        self.step
    }
    pub fn status(&self) -> &EpisodeStatus {
        &self.status
    }
    /// Bytes this episode holds on the heap (an estimate: the simulation's vectors and strings,
    /// its factors, the history window, the scenario and the drawn disturbances), plus its own size.
    pub fn memory_bytes(&self) -> usize {
        use crate::heap::{deque_bytes, vec_bytes, vec_bytes_with};
        let p = &self.params;
        let disturbance = match &p.disturbance {
            Disturbance::None => 0,
            Disturbance::RandomLoadStep { buses, .. } => vec_bytes(buses),
            Disturbance::Schedule { changes } => vec_bytes(changes),
        };
        let params = p.load_model.capacity() + vec_bytes(&p.monitored_buses) + vec_bytes_with(&p.controlled_generators, |g| g.id.capacity()) + disturbance;
        std::mem::size_of::<Self>()
            + self.sim.heap_bytes()
            + params
            + vec_bytes(&self.aref)
            + vec_bytes(&self.disturbances)
            + deque_bytes(&self.history)
            + self.history.iter().map(vec_bytes).sum::<usize>()
            + vec_bytes(&self.observation)
            + match &self.status {
                EpisodeStatus::Terminated(reason) => reason.capacity(),
                _ => 0,
            }
    }

    /// Ends the episode for a reason outside the simulation (the server's step failed inside):
    /// its state cannot be trusted any more, so later steps are refused until a Reset.
    pub fn abandon(&mut self, reason: String) {
        self.status = EpisodeStatus::Terminated(reason);
    }
    /// Initial Vref of each controlled generator.
    pub fn aref(&self) -> &[f64] {
        &self.aref
    }
    /// The load changes drawn for this episode.
    pub fn disturbances(&self) -> &[LoadChange] {
        &self.disturbances
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const IEEE9_SCENARIO: &str = include_str!("../../cases/ieee9/scenario.toml");

    #[test]
    fn the_ieee9_scenario_file_parses_with_its_presets() {
        let f = ScenarioFile::parse(IEEE9_SCENARIO, "scenario.toml").unwrap();
        let s = f.scenario();
        assert_eq!((s.agent_step_s, s.warmup_s, s.max_steps), (1.0, 5.0, 50));
        assert_eq!(s.controlled_generators.len(), 2);
        assert!(matches!(s.disturbance, Disturbance::RandomLoadStep { .. }));
        let c4 = f.with_preset("CASE4").unwrap();
        let Disturbance::Schedule { changes } = &c4.disturbance else { panic!("case4 is a schedule") };
        assert_eq!(changes.iter().map(|c| c.delta_q_mvar).collect::<Vec<_>>(), vec![50.0, 30.0, 20.0]);
        assert!(f.with_preset("nope").unwrap_err().contains("case4"));
        assert!(ScenarioFile::parse("bogus = 1", "x").is_err());
    }

    #[test]
    fn draws_are_seeded_and_inside_the_ranges() {
        let s = ScenarioFile::parse(IEEE9_SCENARIO, "s").unwrap().scenario();
        let Disturbance::RandomLoadStep { buses, .. } = &s.disturbance else { unreachable!() };
        for seed in 0..50 {
            let a = s.draw_disturbances(seed);
            assert_eq!(a, s.draw_disturbances(seed));
            let r = buses.iter().find(|r| r.bus == a[0].bus).unwrap();
            assert!(a[0].delta_q_mvar >= r.min_mvar && a[0].delta_q_mvar <= r.max_mvar);
            assert_eq!(a[0].time_s, 5.0);
        }
        assert_ne!(s.draw_disturbances(1), s.draw_disturbances(2));
    }

    fn ieee9() -> (Network, DyrData, PowerFlowSolution) {
        let net = crate::io::raw::parse_raw(include_str!("../../cases/ieee9/ieee9.raw"), "ieee9.raw").unwrap();
        let dyr = crate::io::dyr::parse_dyr(include_str!("../../cases/ieee9/ieee9.dyr"), "ieee9.dyr", &Default::default()).unwrap();
        let pf = crate::powerflow::solve(&net, &Default::default()).unwrap();
        (net, dyr, pf)
    }

    /// Forking the warm-up from the cache gives the same trajectory as simulating it.
    #[test]
    fn warmup_cache_forks_give_the_same_trajectory() {
        let (net, dyr, pf) = ieee9();
        let mut p = ScenarioFile::parse(IEEE9_SCENARIO, "s").unwrap().scenario();
        p.observation_history_s = 3.0;
        let cache = WarmupCache::default();
        let run = |ep: &mut Episode| -> Vec<f64> {
            let mut out = ep.observation().to_vec();
            for k in 0..5 {
                let o = ep.step(&[1.0 + 0.01 * k as f64, 1.02]).unwrap();
                out.push(o.reward.voltage + o.reward.action);
                out.extend_from_slice(ep.observation());
            }
            out
        };
        for seed in [3, 4] {
            let plain = run(&mut Episode::new(&net, &dyr, &pf, p.clone(), seed).unwrap());
            let first = run(&mut Episode::new_cached(&net, &dyr, &pf, p.clone(), seed, Some(&cache)).unwrap());
            let forked = run(&mut Episode::new_cached(&net, &dyr, &pf, p.clone(), seed, Some(&cache)).unwrap());
            assert_eq!(plain, first, "seed {seed}: a cache miss must not change the episode");
            assert_eq!(plain, forked, "seed {seed}: a fork must reproduce the episode exactly");
        }
        assert_eq!(cache.len(), 1, "one undisturbed prefix serves every seed of the scenario");
    }

    /// The ends of each bus's range give a 3 % and a 5 % dip 10 s after the step (no action).
    #[test]
    fn random_load_step_ranges_give_3_to_5_percent_dips() {
        let (net, dyr, pf) = ieee9();
        let base = ScenarioFile::parse(IEEE9_SCENARIO, "s").unwrap().scenario();
        let Disturbance::RandomLoadStep { buses, .. } = base.disturbance.clone() else { unreachable!() };
        for r in &buses {
            for (q, lo, hi) in [(r.min_mvar, 2.8, 3.3), (r.max_mvar, 4.7, 5.2)] {
                let mut p = base.clone();
                p.monitored_buses = vec![r.bus];
                p.disturbance = Disturbance::Schedule { changes: vec![LoadChange { time_s: 5.0, bus: r.bus, delta_p_mw: 0.0, delta_q_mvar: q }] };
                p.warmup_s = 4.0;
                let mut ep = Episode::new(&net, &dyr, &pf, p, 0).unwrap();
                let v0 = ep.observation()[0];
                let a = ep.aref().to_vec();
                for _ in 0..11 {
                    ep.step(&a).unwrap();
                }
                let dip = 100.0 * (1.0 - ep.observation()[0] / v0);
                assert!(dip > lo && dip < hi, "bus {} +{q} Mvar: dip {dip:.2} %", r.bus);
            }
        }
    }

    #[test]
    fn same_seed_and_actions_same_trajectory_and_the_episode_ends() {
        let (net, dyr, pf) = ieee9();
        let mut p = ScenarioFile::parse(IEEE9_SCENARIO, "s").unwrap().scenario();
        p.max_steps = 8;
        p.observation_history_s = 3.0;
        p.reward.kind = crate::reward::RewardKind::Eq14;
        let run = |seed: u64| {
            let mut ep = Episode::new(&net, &dyr, &pf, p.clone(), seed).unwrap();
            let mut out = vec![ep.observation().to_vec()];
            assert_eq!(ep.observation().len(), 9);
            for k in 0..8 {
                let o = ep.step(&[1.0 + 0.01 * k as f64, 1.4]).unwrap();
                assert!(o.action_clipped);
                assert_eq!(o.applied_action[1], 1.3);
                assert_eq!(o.truncated, k == 7);
                out.push(o.observation);
                out.push(vec![o.reward.total(), o.reward.window_rate]);
            }
            assert!(matches!(ep.step(&[1.0, 1.0]), Err(EpisodeError::Ended(_))));
            out
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
        let mut ep = Episode::new(&net, &dyr, &pf, p.clone(), 1).unwrap();
        assert!(matches!(ep.step(&[1.0]), Err(EpisodeError::InvalidAction(_))));
        assert!(matches!(ep.step(&[1.0, f64::NAN]), Err(EpisodeError::InvalidAction(_))));
        let mut bad = p.clone();
        bad.monitored_buses = vec![99];
        assert!(matches!(Episode::new(&net, &dyr, &pf, bad, 1), Err(EpisodeError::InvalidScenario(m)) if m.contains("99")));
    }

    /// The stop flag: set before, nothing is simulated and the episode is unchanged; set during a
    /// long agent step (from another thread), the step stops between integration steps and the
    /// episode is over; an interrupted warm-up builds nothing and caches nothing.
    #[test]
    fn a_stop_flag_stops_warm_ups_and_steps_between_integration_steps() {
        let (net, dyr, pf) = ieee9();
        let p = ScenarioFile::parse(IEEE9_SCENARIO, "s").unwrap().scenario();
        let set = AtomicBool::new(true);
        let cache = WarmupCache::default();
        let r = Episode::new_interruptible(&net, &dyr, &pf, p.clone(), 1, Some(&cache), &set);
        assert!(matches!(&r, Err(EpisodeError::Interrupted(m)) if m.contains("warm-up")), "{:?}", r.err());
        assert!(cache.is_empty());
        let mut ep = Episode::new(&net, &dyr, &pf, p.clone(), 1).unwrap();
        let a = ep.aref().to_vec();
        let (before, t_before) = (ep.observation().to_vec(), ep.time());
        let r = ep.step_interruptible(&a, &set);
        assert!(matches!(&r, Err(EpisodeError::Interrupted(m)) if m.contains("not started")), "{:?}", r.err());
        assert_eq!((ep.steps(), ep.observation(), ep.time()), (0, &before[..], t_before));
        assert_eq!(*ep.status(), EpisodeStatus::Running);
        ep.step(&a).unwrap();

        let mut long = p.clone();
        long.agent_step_s = 5000.0;
        long.disturbance = Disturbance::None;
        let mut ep = Episode::new(&net, &dyr, &pf, long, 1).unwrap();
        let flag = AtomicBool::new(false);
        std::thread::scope(|scope| {
            scope.spawn(|| {
                std::thread::sleep(std::time::Duration::from_millis(30));
                flag.store(true, Ordering::Relaxed);
            });
            let r = ep.step_interruptible(&a, &flag);
            assert!(matches!(&r, Err(EpisodeError::Interrupted(m)) if m.contains("was stopped at")), "{:?}", r.err());
        });
        assert!(ep.time() > 5.0 && ep.time() < 5005.0, "{}", ep.time());
        assert_eq!(ep.steps(), 0);
        assert!(matches!(ep.status(), EpisodeStatus::Terminated(m) if m.contains("stopped")));
        assert!(matches!(ep.step(&a), Err(EpisodeError::Ended(_))));
    }

    #[test]
    fn divergence_terminates_with_the_penalty() {
        let (net, dyr, pf) = ieee9();
        let mut p = ScenarioFile::parse(IEEE9_SCENARIO, "s").unwrap().scenario();
        // A bolted fault is not in the protocol; a huge load step collapses the case instead.
        p.disturbance = Disturbance::Schedule { changes: vec![LoadChange { time_s: 6.0, bus: 5, delta_p_mw: 5000.0, delta_q_mvar: 5000.0 }] };
        let mut ep = Episode::new(&net, &dyr, &pf, p, 0).unwrap();
        let a = ep.aref().to_vec();
        let mut last = None;
        for _ in 0..50 {
            let o = ep.step(&a).unwrap();
            if o.terminated {
                last = Some(o);
                break;
            }
        }
        let o = last.expect("the collapse diverges");
        assert_eq!(o.reward.total(), -1000.0);
        let reason = o.termination_reason.unwrap();
        assert!(reason.contains("diverged") || reason.contains("failed"), "{reason}");
        assert!(o.observation.iter().all(|v| v.is_finite()));
        assert!(matches!(ep.step(&a), Err(EpisodeError::Ended(_))));
    }
}
