//! Episodes of the co-simulation server: the scenario (agent step, warm-up, step limit, monitored
//! buses, controlled generators, disturbance, reward) and the [`Episode`] that runs one on a
//! [`Simulation`]. Synchronous and free of tokio/tonic; `rpc/` serves it.
//!
//! Timeline: t = 0 is the power-flow equilibrium. The warm-up runs undisturbed to `warmup_s`; the
//! disturbances due at its end are applied, and the first observation is taken. Each Step sets the
//! controlled generators' Vref (the action, clipped to its bounds), simulates `agent_step_s` and
//! observes. A disturbance event at time t (load change, fault, fault clearing, branch or
//! generator trip: the engine's [`EventKind`]s, as `gridsim simulate --events` applies them) is
//! applied when the simulation reaches t, before the observation taken at t; an action is a Vref
//! change at the instant the step starts, after the disturbances of that instant. Both go through
//! the simulation's one change queue ([`crate::dynamics::changes`]), as the CLI's events do. The
//! step that reaches `max_steps` is truncated; a step in which the simulation diverges is
//! terminated with the divergence penalty.
//!
//! A scenario file (`cases/<case>/scenario.toml`) holds every field of [`ScenarioOverride`] at the
//! top level (unset fields take [`ScenarioParams::default`]) and named presets under
//! `[presets.NAME]` that a Reset can select.

use std::collections::{BTreeMap, VecDeque};
use std::sync::atomic::{AtomicBool, Ordering};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::case::Case;
use crate::dynamics::changes::{Change, ChangeError, TIME_EPS_S};
use crate::dynamics::events::{Event, EventKind};
use crate::dynamics::{Integration, LoadModel, SimError, SimOptions, Simulation, UnitId};
use crate::network::Network;
use crate::reward::{self, RewardOverride, RewardParams, RewardTerms};
use crate::sync::lock;

/// The integration method of the server's episodes: PSS/E's (Adams–Bashforth 2, one network
/// solution per integration step; docs/models.md#integration), as the CLI's. The committed study
/// actors (results/) were trained with Heun before session 9 and are evaluated with this.
pub const STUDY_INTEGRATION: Integration = Integration::AdamsBashforth2;

/// Largest step limit and history a scenario may ask for (memory per session stays bounded).
const MAX_STEPS_LIMIT: u32 = 1_000_000;
const MAX_HISTORY_SAMPLES: usize = 10_000;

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
    /// A fault to ground at a bus, cleared after `clearing_time_s` (optionally by opening a
    /// branch at the clearing instant: the classic "fault, then clear by tripping the line").
    BusFault(BusFault),
    /// Opens a line or transformer.
    BranchTrip(BranchTrip),
    /// Takes a generator out of service.
    GeneratorTrip(GeneratorTrip),
    /// One of `contingencies` drawn with the Reset seed: uniformly, or in proportion to
    /// `weights` (one per contingency) when given.
    RandomContingency {
        contingencies: Vec<Contingency>,
        #[serde(default)]
        weights: Vec<f64>,
    },
}

/// A branch (line or two-winding transformer) named by its end buses (either order) and circuit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BranchRef {
    pub from_bus: u32,
    pub to_bus: u32,
    #[serde(default = "default_id")]
    pub circuit: String,
}

/// A fault of impedance r + jx (pu on the system base; 0 + j0 is a bolted fault) to ground at
/// `bus` from `time_s` (default: the end of the warm-up) for `clearing_time_s` seconds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BusFault {
    pub bus: u32,
    #[serde(default)]
    pub time_s: Option<f64>,
    pub clearing_time_s: f64,
    #[serde(default)]
    pub r_pu: f64,
    #[serde(default)]
    pub x_pu: f64,
    /// The branch opened when the fault is cleared (none: the fault clears by itself).
    #[serde(default)]
    pub trip_branch: Option<BranchRef>,
}

/// Opens a branch at `time_s` (default: the end of the warm-up).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BranchTrip {
    pub from_bus: u32,
    pub to_bus: u32,
    #[serde(default = "default_id")]
    pub circuit: String,
    #[serde(default)]
    pub time_s: Option<f64>,
}

/// Takes generator (bus, id) out of service at `time_s` (default: the end of the warm-up).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeneratorTrip {
    pub bus: u32,
    #[serde(default = "default_id")]
    pub id: String,
    #[serde(default)]
    pub time_s: Option<f64>,
}

/// One item of a random contingency list.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Contingency {
    BusFault(BusFault),
    BranchTrip(BranchTrip),
    GeneratorTrip(GeneratorTrip),
}

impl Contingency {
    fn name(&self) -> &'static str {
        match self {
            Contingency::BusFault(_) => "bus_fault",
            Contingency::BranchTrip(_) => "branch_trip",
            Contingency::GeneratorTrip(_) => "generator_trip",
        }
    }
}

/// Whether the network has an in-service-or-not line or two-winding transformer (the branches
/// `EventKind::TripBranch` opens) between the buses, with that circuit.
fn has_branch(net: &Network, from_bus: u32, to_bus: u32, circuit: &str) -> bool {
    let ckt = crate::network::normalize_id(circuit);
    let same = |a: u32, b: u32| (a == from_bus && b == to_bus) || (a == to_bus && b == from_bus);
    net.lines.iter().any(|l| same(l.from_bus, l.to_bus) && l.circuit == ckt)
        || net.transformers.iter().any(|t| same(t.w1.bus, t.w2.bus) && t.circuit == ckt)
}

impl BusFault {
    fn validate(&self, net: &Network, field: &str) -> Result<(), ScenarioError> {
        if net.bus_index(self.bus).filter(|&i| !net.buses[i].is_star_point).is_none() {
            return Err(ScenarioError::new(
                format!("{field}.bus"),
                format!("{field}.bus = {}: bus {} is not in the case", self.bus, self.bus),
            ));
        }
        if let Some(t) = self.time_s {
            if !(t.is_finite() && t >= 0.0) {
                return Err(ScenarioError::new(format!("{field}.time_s"), format!("{field}.time_s = {t}: must be finite and >= 0")));
            }
        }
        if !(self.clearing_time_s.is_finite() && self.clearing_time_s > 0.0) {
            return Err(ScenarioError::new(
                format!("{field}.clearing_time_s"),
                format!("{field}.clearing_time_s = {}: must be finite and > 0", self.clearing_time_s),
            ));
        }
        for (name, v) in [("r_pu", self.r_pu), ("x_pu", self.x_pu)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ScenarioError::new(
                    format!("{field}.{name}"),
                    format!("{field}.{name} = {v}: the fault impedance must be finite and >= 0"),
                ));
            }
        }
        if let Some(b) = &self.trip_branch {
            if !has_branch(net, b.from_bus, b.to_bus, &b.circuit) {
                return Err(ScenarioError::new(
                    format!("{field}.trip_branch"),
                    format!("{field}.trip_branch: no branch {}-{} circuit {} in the case", b.from_bus, b.to_bus, b.circuit),
                ));
            }
        }
        Ok(())
    }

    fn events(&self, warmup_s: f64, out: &mut Vec<Event>) {
        let t0 = self.time_s.unwrap_or(warmup_s);
        let t1 = t0 + self.clearing_time_s;
        out.push(Event { time: t0, kind: EventKind::BusFault { bus: self.bus, r: self.r_pu, x: self.x_pu } });
        out.push(Event { time: t1, kind: EventKind::ClearFault { bus: self.bus } });
        if let Some(b) = &self.trip_branch {
            out.push(Event {
                time: t1,
                kind: EventKind::TripBranch { from_bus: b.from_bus, to_bus: b.to_bus, circuit: b.circuit.clone() },
            });
        }
    }
}

impl BranchTrip {
    fn validate(&self, net: &Network, field: &str) -> Result<(), ScenarioError> {
        if !has_branch(net, self.from_bus, self.to_bus, &self.circuit) {
            return Err(ScenarioError::new(
                field,
                format!("{field}: no branch {}-{} circuit {} in the case", self.from_bus, self.to_bus, self.circuit),
            ));
        }
        if let Some(t) = self.time_s {
            if !(t.is_finite() && t >= 0.0) {
                return Err(ScenarioError::new(format!("{field}.time_s"), format!("{field}.time_s = {t}: must be finite and >= 0")));
            }
        }
        Ok(())
    }

    fn events(&self, warmup_s: f64, out: &mut Vec<Event>) {
        let kind = EventKind::TripBranch { from_bus: self.from_bus, to_bus: self.to_bus, circuit: self.circuit.clone() };
        out.push(Event { time: self.time_s.unwrap_or(warmup_s), kind });
    }
}

impl GeneratorTrip {
    fn validate(&self, net: &Network, field: &str) -> Result<(), ScenarioError> {
        match net.generator_index(self.bus, &self.id) {
            Some(g) if net.generators[g].in_service => {}
            Some(_) => {
                return Err(ScenarioError::new(
                    field,
                    format!("{field}: generator at bus {} id {} is out of service in the case", self.bus, self.id),
                ))
            }
            None => return Err(ScenarioError::new(field, format!("{field}: no generator at bus {} id {} in the case", self.bus, self.id))),
        }
        if let Some(t) = self.time_s {
            if !(t.is_finite() && t >= 0.0) {
                return Err(ScenarioError::new(format!("{field}.time_s"), format!("{field}.time_s = {t}: must be finite and >= 0")));
            }
        }
        Ok(())
    }

    fn events(&self, warmup_s: f64, out: &mut Vec<Event>) {
        out.push(Event { time: self.time_s.unwrap_or(warmup_s), kind: EventKind::TripGenerator { bus: self.bus, id: self.id.clone() } });
    }
}

impl Contingency {
    fn validate(&self, net: &Network, field: &str) -> Result<(), ScenarioError> {
        let field = format!("{field}.{}", self.name());
        match self {
            Contingency::BusFault(f) => f.validate(net, &field),
            Contingency::BranchTrip(b) => b.validate(net, &field),
            Contingency::GeneratorTrip(g) => g.validate(net, &field),
        }
    }

    fn events(&self, warmup_s: f64, out: &mut Vec<Event>) {
        match self {
            Contingency::BusFault(f) => f.events(warmup_s, out),
            Contingency::BranchTrip(b) => b.events(warmup_s, out),
            Contingency::GeneratorTrip(g) => g.events(warmup_s, out),
        }
    }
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
    /// The case folder's DYR files, read in this order (a later file's records add to the earlier
    /// ones', as `gridsim simulate --dyr A --dyr B`); names relative to the case folder. Empty: the
    /// folder's DYR file (the one named after the folder first).
    #[serde(default)]
    pub dyr: Vec<String>,
    /// Variants of the case, each served as a further case `<case>-<name>` with the same RAW,
    /// scenario and presets and more DYR files read after the case's own (`[variants.NAME]`).
    #[serde(default)]
    pub variants: BTreeMap<String, CaseVariant>,
}

/// A variant of a case (`[variants.NAME]` of its scenario file): the DYR files it reads after the
/// case's own, relative to the case folder (or the project's file of that name for the case, e.g.
/// `renewables.dyr` for ACTIVSg2000).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseVariant {
    pub dyr: Vec<String>,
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
            let (_, p) = self.presets.iter().find(|(k, _)| k.eq_ignore_ascii_case(preset)).ok_or_else(|| {
                format!("preset '{preset}' is not defined (presets: {})", self.presets.keys().cloned().collect::<Vec<_>>().join(", "))
            })?;
            s.apply(p);
        }
        Ok(s)
    }
}

/// The line (1-based) of scenario file `text` where the disturbance of `preset` (`None`: the
/// case's own) is written, for the errors of the checks that need the network: the line of the
/// key `field` names ([`ScenarioError::field`]; `disturbance.bus_fault.bus` → the `bus` line of
/// that table) when it can be found, else the disturbance's table header, else the preset's.
pub fn disturbance_line(text: &str, preset: Option<&str>, field: &str) -> Option<usize> {
    let prefix = match preset {
        Some(p) => format!("presets.{p}.disturbance"),
        None => "disturbance".to_string(),
    };
    let header = |line: &str| -> Option<String> {
        let t = line.trim();
        let inner = t.strip_prefix("[[").or_else(|| t.strip_prefix('['))?;
        let end = inner.find(']')?;
        Some(inner[..end].split('.').map(|seg| seg.trim().trim_matches('"')).collect::<Vec<_>>().join("."))
    };
    let lines: Vec<&str> = text.lines().collect();
    let is_ours =
        |h: &str| h.eq_ignore_ascii_case(&prefix) || h.to_ascii_lowercase().starts_with(&format!("{}.", prefix.to_ascii_lowercase()));
    let start = lines.iter().position(|l| header(l).is_some_and(|h| is_ours(&h)));
    let Some(start) = start else {
        // `disturbance = { … }` inline in the preset's table, or the preset's header.
        let p = preset?;
        let table = lines.iter().position(|l| header(l).is_some_and(|h| h.eq_ignore_ascii_case(&format!("presets.{p}"))))?;
        let inline = lines[table + 1..].iter().take_while(|l| header(l).is_none()).position(|l| l.trim_start().starts_with("disturbance"));
        return Some(table + 1 + inline.map_or(0, |k| k + 1));
    };
    // The field's last segment, inside the disturbance's tables.
    if !field.contains('[') {
        if let Some(key) = field.rsplit('.').next().filter(|k| !k.is_empty() && field.starts_with("disturbance.")) {
            for (k, l) in lines.iter().enumerate().skip(start + 1) {
                if let Some(h) = header(l) {
                    if !is_ours(&h) {
                        break;
                    }
                    continue;
                }
                let t = l.trim_start();
                if t.strip_prefix(key).is_some_and(|rest| rest.trim_start().starts_with('=')) {
                    return Some(k + 1);
                }
            }
        }
    }
    Some(start + 1)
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
    pub fn validate(&self, net: &Network) -> Result<(), ScenarioError> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ScenarioError::new(name, format!("{name} = {v}: must be finite and > 0")))
            }
        };
        let nonneg = |name: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(ScenarioError::new(name, format!("{name} = {v}: must be finite and >= 0")))
            }
        };
        pos("agent_step_s", self.agent_step_s)?;
        pos("integration_step_s", self.integration_step_s)?;
        pos("angle_limit_deg", self.angle_limit_deg)?;
        nonneg("warmup_s", self.warmup_s)?;
        nonneg("observation_history_s", self.observation_history_s)?;
        if self.integration_step_s > self.agent_step_s {
            return Err(ScenarioError::new(
                "integration_step_s",
                format!("integration_step_s = {} is longer than agent_step_s = {}", self.integration_step_s, self.agent_step_s),
            ));
        }
        // The engine's own bound, the same for an agent step and a warm-up (the server's
        // `--max-integration-steps` is the tighter bound per request).
        if self.agent_step_s / self.integration_step_s > 1e7 || self.warmup_s / self.integration_step_s > 1e7 {
            return Err(ScenarioError::new(
                "integration_step_s",
                "integration_step_s is too small for the agent step or warm-up (more than 1e7 integration steps)",
            ));
        }
        if self.max_steps == 0 || self.max_steps > MAX_STEPS_LIMIT {
            return Err(ScenarioError::new("max_steps", format!("max_steps = {}: must be in 1..={MAX_STEPS_LIMIT}", self.max_steps)));
        }
        self.load_model.parse::<LoadModel>().map_err(|e| ScenarioError::new("load_model", format!("load_model: {e}")))?;
        if self.observation_samples() > MAX_HISTORY_SAMPLES || self.reward.window_samples(self.agent_step_s) > MAX_HISTORY_SAMPLES {
            let field = if self.observation_samples() > MAX_HISTORY_SAMPLES { "observation_history_s" } else { "reward.window_s" };
            return Err(ScenarioError::new(field, format!("history window longer than {MAX_HISTORY_SAMPLES} agent steps")));
        }
        self.reward.validate()?;
        let bus = |what: &str, b: u32| {
            net.bus_index(b)
                .filter(|&i| !net.buses[i].is_star_point)
                .map(|_| ())
                .ok_or_else(|| ScenarioError::new(what, format!("{what}: bus {b} is not in the case")))
        };
        if self.monitored_buses.is_empty() {
            return Err(ScenarioError::new("monitored_buses", "monitored_buses is empty"));
        }
        for &b in &self.monitored_buses {
            bus("monitored_buses", b)?;
        }
        for g in &self.controlled_generators {
            bus("controlled_generators", g.bus)?;
            if net.generator_index(g.bus, &g.id).is_none() {
                return Err(ScenarioError::new(
                    "controlled_generators",
                    format!("controlled_generators: no generator at bus {} id {}", g.bus, g.id),
                ));
            }
            if !(g.vref_min.is_finite() && g.vref_max.is_finite() && g.vref_min <= g.vref_max) {
                return Err(ScenarioError::new(
                    "controlled_generators",
                    format!(
                        "controlled_generators: bus {} id {}: bounds [{}, {}] must be finite with min <= max",
                        g.bus, g.id, g.vref_min, g.vref_max
                    ),
                ));
            }
        }
        match &self.disturbance {
            Disturbance::None => {}
            Disturbance::RandomLoadStep { buses, bus: given, time_s } => {
                if buses.is_empty() {
                    return Err(ScenarioError::new("disturbance.random_load_step.buses", "disturbance.random_load_step: buses is empty"));
                }
                for r in buses {
                    bus("disturbance.random_load_step.buses", r.bus)?;
                    if !(r.min_mvar.is_finite() && r.max_mvar.is_finite() && r.min_mvar <= r.max_mvar) {
                        return Err(ScenarioError::new(
                            "disturbance.random_load_step.buses",
                            format!(
                                "disturbance.random_load_step: bus {}: range [{}, {}] must be finite with min <= max",
                                r.bus, r.min_mvar, r.max_mvar
                            ),
                        ));
                    }
                }
                if let Some(g) = given {
                    if !buses.iter().any(|r| r.bus == *g) {
                        return Err(ScenarioError::new(
                            "disturbance.random_load_step.bus",
                            format!("disturbance.random_load_step.bus = {g} is not one of its buses"),
                        ));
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
                        return Err(ScenarioError::new(
                            "disturbance.schedule",
                            format!("disturbance.schedule: bus {}: the change must be finite", c.bus),
                        ));
                    }
                }
            }
            Disturbance::BusFault(f) => f.validate(net, "disturbance.bus_fault")?,
            Disturbance::BranchTrip(b) => b.validate(net, "disturbance.branch_trip")?,
            Disturbance::GeneratorTrip(g) => g.validate(net, "disturbance.generator_trip")?,
            Disturbance::RandomContingency { contingencies, weights } => {
                if contingencies.is_empty() {
                    return Err(ScenarioError::new(
                        "disturbance.random_contingency.contingencies",
                        "disturbance.random_contingency.contingencies is empty",
                    ));
                }
                for (k, c) in contingencies.iter().enumerate() {
                    c.validate(net, &format!("disturbance.random_contingency.contingencies[{k}]"))?;
                }
                if !weights.is_empty() {
                    if weights.len() != contingencies.len() {
                        return Err(ScenarioError::new(
                            "disturbance.random_contingency.weights",
                            format!(
                                "disturbance.random_contingency.weights has {} values for {} contingencies (one each, or none for a uniform draw)",
                                weights.len(),
                                contingencies.len()
                            ),
                        ));
                    }
                    if let Some(k) = weights.iter().position(|w| !(w.is_finite() && *w >= 0.0)) {
                        return Err(ScenarioError::new(
                            format!("disturbance.random_contingency.weights[{k}]"),
                            format!("disturbance.random_contingency.weights[{k}] = {}: must be finite and >= 0", weights[k]),
                        ));
                    }
                    if !(weights.iter().sum::<f64>() > 0.0) {
                        return Err(ScenarioError::new(
                            "disturbance.random_contingency.weights",
                            "disturbance.random_contingency.weights: at least one must be > 0",
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// The load changes of an episode, drawn with `seed`, in time order.
    pub fn draw_disturbances(&self, seed: u64) -> Vec<LoadChange> {
        load_changes(&self.draw_events(seed))
    }

    /// The engine events of an episode's disturbance (load changes, faults and their clearing,
    /// trips), drawn with `seed`, in time order (events at the same time in the order they apply;
    /// an events TOML of them gives `gridsim simulate` the same disturbance).
    pub fn draw_events(&self, seed: u64) -> Vec<Event> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let change = |c: &LoadChange| Event {
            time: c.time_s,
            kind: EventKind::ChangeLoad { bus: c.bus, id: None, delta_p_mw: c.delta_p_mw, delta_q_mvar: c.delta_q_mvar },
        };
        let mut out = Vec::new();
        match &self.disturbance {
            Disturbance::None => {}
            Disturbance::RandomLoadStep { buses, bus, time_s } => {
                let pick = rng.random_range(0..buses.len());
                let r = bus.and_then(|b| buses.iter().find(|r| r.bus == b)).unwrap_or(&buses[pick]);
                let q = if r.max_mvar > r.min_mvar { rng.random_range(r.min_mvar..=r.max_mvar) } else { r.min_mvar };
                out.push(change(&LoadChange { time_s: time_s.unwrap_or(self.warmup_s), bus: r.bus, delta_p_mw: 0.0, delta_q_mvar: q }));
            }
            Disturbance::Schedule { changes } => out.extend(changes.iter().map(change)),
            Disturbance::BusFault(f) => f.events(self.warmup_s, &mut out),
            Disturbance::BranchTrip(b) => b.events(self.warmup_s, &mut out),
            Disturbance::GeneratorTrip(g) => g.events(self.warmup_s, &mut out),
            Disturbance::RandomContingency { contingencies, weights } => {
                let k = draw_index(&mut rng, contingencies.len(), weights);
                contingencies[k].events(self.warmup_s, &mut out);
            }
        }
        // Stable: events at the same time keep their order (a fault's clearing, then its trip).
        out.sort_by(|a, b| a.time.total_cmp(&b.time));
        out
    }
}

/// An index in `0..n`: uniform when `weights` is empty, else in proportion to the weights
/// (validated: n finite values >= 0, sum > 0).
fn draw_index(rng: &mut ChaCha8Rng, n: usize, weights: &[f64]) -> usize {
    if weights.is_empty() {
        return rng.random_range(0..n);
    }
    let total: f64 = weights.iter().sum();
    let u = rng.random::<f64>() * total;
    let mut acc = 0.0;
    for (k, w) in weights.iter().enumerate() {
        acc += w;
        if u < acc && *w > 0.0 {
            return k;
        }
    }
    weights.iter().rposition(|w| *w > 0.0).unwrap_or(n - 1)
}

/// The load changes among events.
fn load_changes(events: &[Event]) -> Vec<LoadChange> {
    events
        .iter()
        .filter_map(|e| match &e.kind {
            EventKind::ChangeLoad { bus, delta_p_mw, delta_q_mvar, .. } => {
                Some(LoadChange { time_s: e.time, bus: *bus, delta_p_mw: *delta_p_mw, delta_q_mvar: *delta_q_mvar })
            }
            _ => None,
        })
        .collect()
}

/// "the load change at bus 5", "the fault at bus 7", … (for messages).
fn describe_event(kind: &EventKind) -> String {
    match kind {
        EventKind::ChangeLoad { bus, .. } => format!("the load change at bus {bus}"),
        EventKind::BusFault { bus, .. } => format!("the fault at bus {bus}"),
        EventKind::ClearFault { bus } => format!("the clearing of the fault at bus {bus}"),
        EventKind::TripBranch { from_bus, to_bus, circuit } => format!("the trip of branch {from_bus}-{to_bus} circuit {circuit}"),
        EventKind::TripGenerator { bus, id } => format!("the trip of generator {bus} id {id}"),
        EventKind::SetVref { bus, .. } | EventKind::SetPref { bus, .. } => format!("the set-point change at bus {bus}"),
    }
}

/// A scenario the engine cannot run: the field it is about, as a dotted path of the scenario
/// file and of the `Scenario` message (`disturbance.bus_fault.bus`, `reward.c4`,
/// `disturbance.random_contingency.weights[2]`), and the whole message, which names it too.
/// The server sends the field in the status's `gridsim-error-field` metadata, and finds the
/// line of a scenario file's disturbance by it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct ScenarioError {
    pub field: String,
    pub message: String,
}

impl ScenarioError {
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self { field: field.into(), message: message.into() }
    }
}

/// Errors of an episode.
#[derive(Debug, thiserror::Error)]
pub enum EpisodeError {
    #[error("invalid scenario: {0}")]
    InvalidScenario(#[from] ScenarioError),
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
    /// The controlled generators, in action order, resolved once (actions index them).
    controlled: Vec<UnitId>,
    /// Initial Vref of each controlled generator (aref).
    aref: Vec<f64>,
    /// The disturbance's engine events, in time order (queued in the simulation at the start).
    disturbances: Vec<Event>,
    /// Monitored voltages sampled once per agent step, oldest first.
    history: VecDeque<Vec<f64>>,
    history_capacity: usize,
    step: u32,
    status: EpisodeStatus,
    observation: Vec<f64>,
}

impl Episode {
    /// Takes the case's simulation at equilibrium ([`Case::simulation`]: a copy of its template
    /// when the scenario's options are the case's), runs the warm-up and takes the first
    /// observation. A divergence during the warm-up is not an error: the episode starts terminated.
    pub fn new(case: &Case, params: ScenarioParams, seed: u64) -> Result<Self, EpisodeError> {
        Self::new_cached(case, params, seed, None)
    }

    /// As [`Episode::new`], forking the undisturbed prefix of the warm-up from `cache` when it
    /// holds this scenario (and adding it when not). The trajectory is the same either way.
    pub fn new_cached(case: &Case, params: ScenarioParams, seed: u64, cache: Option<&WarmupCache>) -> Result<Self, EpisodeError> {
        Self::new_interruptible(case, params, seed, cache, &NEVER)
    }

    /// As [`Episode::new_cached`], stopping the warm-up between two integration steps once `stop`
    /// is set ([`EpisodeError::Interrupted`]; nothing is added to the cache then). `stop` is read
    /// once per integration step (a relaxed atomic load).
    pub fn new_interruptible(
        case: &Case,
        params: ScenarioParams,
        seed: u64,
        cache: Option<&WarmupCache>,
        stop: &AtomicBool,
    ) -> Result<Self, EpisodeError> {
        params.validate(case.network())?;
        let opts = SimOptions {
            dt: params.integration_step_s,
            load_model: params.load_model.parse().map_err(|e| ScenarioError::new("load_model", format!("load_model: {e}")))?,
            angle_limit_deg: params.angle_limit_deg,
            integration: STUDY_INTEGRATION,
            ..SimOptions::default()
        };
        let mut sim = case.simulation(&opts).map_err(EpisodeError::Build)?;
        let mut aref = Vec::with_capacity(params.controlled_generators.len());
        let mut controlled = Vec::with_capacity(params.controlled_generators.len());
        for g in &params.controlled_generators {
            let unit = sim
                .unit_id(g.bus, &g.id)
                .map_err(|e| ScenarioError::new("controlled_generators", format!("controlled_generators: {e}")))?;
            let s = sim.signals(unit);
            controlled.push(unit);
            if !s.has_machine {
                return Err(ScenarioError::new(
                    "controlled_generators",
                    format!("controlled_generators: bus {} id {} has no machine model", g.bus, g.id),
                )
                .into());
            }
            // An action sets its Vref: the generator must have an exciter.
            sim.check_exciter(unit).map_err(|e| ScenarioError::new("controlled_generators", format!("controlled_generators: {e}")))?;
            aref.push(s.vref);
        }
        let disturbances = params.draw_events(seed);
        sim.schedule(&disturbances);
        let history_capacity = params.observation_samples().max(params.reward.window_samples(params.agent_step_s) + 1);
        let mut ep = Self {
            sim,
            controlled,
            aref,
            disturbances,
            history: VecDeque::with_capacity(history_capacity),
            history_capacity,
            step: 0,
            status: EpisodeStatus::Running,
            observation: Vec::new(),
            params,
        };
        // Warm-up, sampled at the agent-step instants that lead up to its end.
        let dt_a = ep.params.agent_step_s;
        let warmup = ep.params.warmup_s;
        let mut times: Vec<f64> = (0..history_capacity).map(|m| warmup - m as f64 * dt_a).filter(|&t| t >= -TIME_EPS_S).collect();
        times.reverse();
        // The samples before the first disturbance do not depend on the seed: fork them from the
        // cache, or simulate them and offer them to it.
        let first_disturbance = ep.disturbances.first().map_or(f64::INFINITY, |d| d.time);
        let prefix = times.iter().take_while(|&&t| t < first_disturbance - TIME_EPS_S).count();
        let key = cache.map(|_| {
            let mut undisturbed = ep.params.clone();
            undisturbed.disturbance = Disturbance::None;
            format!("{prefix}|{}", serde_json::to_string(&undisturbed).unwrap_or_default())
        });
        let mut start = 0;
        if let (Some(cache), Some(key)) = (cache, &key) {
            if let Some(warm) = cache.get(key) {
                // The cached simulation has no change queued (none had applied at the fork
                // point): this episode's disturbances are queued in the copy.
                ep.sim = warm.sim.clone();
                ep.sim.schedule(&ep.disturbances);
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
                        // Kept without this seed's disturbances (still queued: none is due
                        // before the fork point).
                        let mut sim = ep.sim.clone();
                        sim.clear_pending_changes();
                        cache.put(key, WarmStart { sim, history: ep.history.clone() });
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

    /// Simulates to `t_end`, before the first disturbance (the warm-up's fork point: no change
    /// falls due on the way).
    fn advance_undisturbed(&mut self, t_end: f64, stop: &AtomicBool) -> Result<(), RunStop> {
        let dt = self.params.integration_step_s;
        while self.sim.time() < t_end - 0.5 * dt {
            self.integrate(stop)?;
        }
        Ok(())
    }

    /// Simulates to `t_end`, applying the queued changes (disturbances, actions) as they fall
    /// due, those due at `t_end` included (the observation at `t_end` sees them).
    fn run_to(&mut self, t_end: f64, stop: &AtomicBool) -> Result<(), RunStop> {
        let dt = self.params.integration_step_s;
        loop {
            // What the step does first, here too at `t_end`.
            self.sim.apply_due_changes().map_err(|e| RunStop::Diverged(self.change_failure(&e)))?;
            if self.sim.time() >= t_end - 0.5 * dt {
                return Ok(());
            }
            self.integrate(stop)?;
        }
    }

    /// The termination reason of a change that could not be applied.
    fn change_failure(&self, e: &ChangeError) -> String {
        match &e.change {
            Change::Event(kind) => {
                format!("simulation diverged at t = {:.4} s applying {}: {}", e.time, describe_event(kind), e.source)
            }
            Change::SetVref { unit, .. } => {
                let bus = self.sim.unit_ids().find(|(u, _, _)| u == unit).map_or(0, |(_, bus, _)| bus);
                format!("setting Vref at bus {bus}: {}", e.source)
            }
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
        // The action: Vref changes at the present instant, queued after the disturbances of this
        // instant (those applied at the end of the previous step) and applied as the run starts.
        let now = self.sim.time();
        for ((g, &unit), &a) in self.params.controlled_generators.iter().zip(&self.controlled).zip(action) {
            let v = a.clamp(g.vref_min, g.vref_max);
            clipped |= v != a;
            applied.push(v);
            self.sim.queue_change(now, Change::SetVref { unit, value: v });
        }
        let before = self.sim.counters();
        let t_end = now + self.params.agent_step_s;
        let result = match self.run_to(t_end, stop) {
            Ok(()) => Ok(()),
            Err(RunStop::Diverged(reason)) => Err(reason),
            Err(RunStop::Interrupted) => {
                let msg = format!(
                    "step {} was stopped at t = {:.4} s, before its end at t = {t_end:.4} s: the episode is over",
                    self.step + 1,
                    self.sim.time()
                );
                self.status = EpisodeStatus::Terminated(msg.clone());
                return Err(EpisodeError::Interrupted(msg));
            }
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
                let window: Vec<&[f64]> =
                    self.history.iter().skip(self.history.len().saturating_sub(k + 1)).map(|s| s.as_slice()).collect();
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
            Disturbance::BusFault(_) | Disturbance::BranchTrip(_) | Disturbance::GeneratorTrip(_) => 0,
            Disturbance::RandomContingency { contingencies, weights } => vec_bytes(contingencies) + vec_bytes(weights),
        };
        let params = p.load_model.capacity()
            + vec_bytes(&p.monitored_buses)
            + vec_bytes_with(&p.controlled_generators, |g| g.id.capacity())
            + disturbance;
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
    pub fn disturbances(&self) -> Vec<LoadChange> {
        load_changes(&self.disturbances)
    }
    /// The engine events of this episode's disturbance (load changes, faults, clearings, trips),
    /// in the order they apply.
    pub fn events(&self) -> &[Event] {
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

    fn ieee9() -> Case {
        use crate::case::Input;
        Case::load(
            Input::Text { name: "ieee9.raw", text: include_str!("../../cases/ieee9/ieee9.raw") },
            &[Input::Text { name: "ieee9.dyr", text: include_str!("../../cases/ieee9/ieee9.dyr") }],
            &Default::default(),
            &Default::default(),
            SimOptions::default(),
        )
        .unwrap()
    }

    /// Forking the warm-up from the cache gives the same trajectory as simulating it.
    #[test]
    fn warmup_cache_forks_give_the_same_trajectory() {
        let case = ieee9();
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
            let plain = run(&mut Episode::new(&case, p.clone(), seed).unwrap());
            let first = run(&mut Episode::new_cached(&case, p.clone(), seed, Some(&cache)).unwrap());
            let forked = run(&mut Episode::new_cached(&case, p.clone(), seed, Some(&cache)).unwrap());
            assert_eq!(plain, first, "seed {seed}: a cache miss must not change the episode");
            assert_eq!(plain, forked, "seed {seed}: a fork must reproduce the episode exactly");
        }
        assert_eq!(cache.len(), 1, "one undisturbed prefix serves every seed of the scenario");
    }

    /// The ends of each bus's range give a 3 % and a 5 % dip 10 s after the step (no action).
    #[test]
    fn random_load_step_ranges_give_3_to_5_percent_dips() {
        let case = ieee9();
        let base = ScenarioFile::parse(IEEE9_SCENARIO, "s").unwrap().scenario();
        let Disturbance::RandomLoadStep { buses, .. } = base.disturbance.clone() else { unreachable!() };
        for r in &buses {
            for (q, lo, hi) in [(r.min_mvar, 2.8, 3.3), (r.max_mvar, 4.7, 5.2)] {
                let mut p = base.clone();
                p.monitored_buses = vec![r.bus];
                p.disturbance =
                    Disturbance::Schedule { changes: vec![LoadChange { time_s: 5.0, bus: r.bus, delta_p_mw: 0.0, delta_q_mvar: q }] };
                p.warmup_s = 4.0;
                let mut ep = Episode::new(&case, p, 0).unwrap();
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
        let case = ieee9();
        let mut p = ScenarioFile::parse(IEEE9_SCENARIO, "s").unwrap().scenario();
        p.max_steps = 8;
        p.observation_history_s = 3.0;
        p.reward.kind = crate::reward::RewardKind::Eq14;
        let run = |seed: u64| {
            let mut ep = Episode::new(&case, p.clone(), seed).unwrap();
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
        let mut ep = Episode::new(&case, p.clone(), 1).unwrap();
        assert!(matches!(ep.step(&[1.0]), Err(EpisodeError::InvalidAction(_))));
        assert!(matches!(ep.step(&[1.0, f64::NAN]), Err(EpisodeError::InvalidAction(_))));
        let mut bad = p.clone();
        bad.monitored_buses = vec![99];
        assert!(
            matches!(Episode::new(&case, bad, 1), Err(EpisodeError::InvalidScenario(e)) if e.field == "monitored_buses" && e.message.contains("99"))
        );
    }

    /// The stop flag: set before, nothing is simulated and the episode is unchanged; set during a
    /// long agent step (from another thread), the step stops between integration steps and the
    /// episode is over; an interrupted warm-up builds nothing and caches nothing.
    #[test]
    fn a_stop_flag_stops_warm_ups_and_steps_between_integration_steps() {
        let case = ieee9();
        let p = ScenarioFile::parse(IEEE9_SCENARIO, "s").unwrap().scenario();
        let set = AtomicBool::new(true);
        let cache = WarmupCache::default();
        let r = Episode::new_interruptible(&case, p.clone(), 1, Some(&cache), &set);
        assert!(matches!(&r, Err(EpisodeError::Interrupted(m)) if m.contains("warm-up")), "{:?}", r.err());
        assert!(cache.is_empty());
        let mut ep = Episode::new(&case, p.clone(), 1).unwrap();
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
        let mut ep = Episode::new(&case, long, 1).unwrap();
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
    fn the_fault_and_n1_presets_parse_validate_and_draw() {
        let case = ieee9();
        let net = case.network();
        let f = ScenarioFile::parse(IEEE9_SCENARIO, "s").unwrap();
        for p in f.presets.keys() {
            f.with_preset(p).unwrap().validate(net).unwrap_or_else(|e| panic!("preset {p}: {e}"));
        }
        let fault = f.with_preset("fault7").unwrap();
        let ev = fault.draw_events(3);
        assert_eq!(ev, fault.draw_events(4), "a fixed fault does not depend on the seed");
        let t1 = 5.0 + 0.08333333333333333;
        assert_eq!(
            ev,
            vec![
                Event { time: 5.0, kind: EventKind::BusFault { bus: 7, r: 0.0, x: 0.0 } },
                Event { time: t1, kind: EventKind::ClearFault { bus: 7 } },
                Event { time: t1, kind: EventKind::TripBranch { from_bus: 5, to_bus: 7, circuit: "1".into() } },
            ]
        );
        assert!(fault.draw_disturbances(0).is_empty(), "no load change");
        let n1 = f.with_preset("n1_lines").unwrap();
        let Disturbance::RandomContingency { contingencies, weights } = &n1.disturbance else { panic!("n1_lines is a contingency list") };
        assert_eq!((contingencies.len(), weights.len()), (6, 0));
        let mut counts = [0usize; 6];
        for seed in 0..600 {
            let e = n1.draw_events(seed);
            assert_eq!(e, n1.draw_events(seed));
            assert_eq!(e.len(), 1);
            let EventKind::TripBranch { from_bus, to_bus, .. } = &e[0].kind else { panic!("{e:?}") };
            let k = contingencies
                .iter()
                .position(|c| matches!(c, Contingency::BranchTrip(b) if (b.from_bus, b.to_bus) == (*from_bus, *to_bus)))
                .unwrap();
            counts[k] += 1;
        }
        assert!(counts.iter().all(|&n| n > 70 && n < 130), "uniform: {counts:?}");
        // Weighted: in proportion, and a zero weight is never drawn.
        let mut w = n1.clone();
        w.disturbance =
            Disturbance::RandomContingency { contingencies: contingencies.clone(), weights: vec![3.0, 1.0, 0.0, 0.0, 0.0, 0.0] };
        w.validate(net).unwrap();
        let first = (0..800).filter(|&s| matches!(&w.draw_events(s)[0].kind, EventKind::TripBranch { from_bus: 4, to_bus: 5, .. })).count();
        let second =
            (0..800).filter(|&s| matches!(&w.draw_events(s)[0].kind, EventKind::TripBranch { from_bus: 4, to_bus: 6, .. })).count();
        assert_eq!(first + second, 800);
        assert!(first > 540 && first < 660, "3:1 -> {first} of 800");
    }

    #[test]
    fn bad_disturbances_name_the_field() {
        let case = ieee9();
        let net = case.network();
        let base = ScenarioFile::parse(IEEE9_SCENARIO, "s").unwrap().scenario();
        let fault = |f: &dyn Fn(&mut BusFault)| {
            let mut b = BusFault { bus: 7, time_s: None, clearing_time_s: 0.1, r_pu: 0.0, x_pu: 0.0, trip_branch: None };
            f(&mut b);
            Disturbance::BusFault(b)
        };
        let trip =
            |f: u32, t: u32, c: &str| Contingency::BranchTrip(BranchTrip { from_bus: f, to_bus: t, circuit: c.into(), time_s: None });
        for (d, msg) in [
            (fault(&|b| b.bus = 10), "disturbance.bus_fault.bus = 10"),
            (fault(&|b| b.clearing_time_s = -1.0), "disturbance.bus_fault.clearing_time_s = -1"),
            (fault(&|b| b.x_pu = f64::NAN), "disturbance.bus_fault.x_pu = NaN"),
            (fault(&|b| b.r_pu = -0.1), "disturbance.bus_fault.r_pu = -0.1"),
            (
                fault(&|b| b.trip_branch = Some(BranchRef { from_bus: 7, to_bus: 9, circuit: "1".into() })),
                "disturbance.bus_fault.trip_branch: no branch 7-9 circuit 1",
            ),
            (
                Disturbance::BranchTrip(BranchTrip { from_bus: 1, to_bus: 4, circuit: "2".into(), time_s: None }),
                "disturbance.branch_trip: no branch 1-4 circuit 2",
            ),
            (
                Disturbance::BranchTrip(BranchTrip { from_bus: 1, to_bus: 4, circuit: "1".into(), time_s: Some(f64::INFINITY) }),
                "disturbance.branch_trip.time_s = inf",
            ),
            (
                Disturbance::GeneratorTrip(GeneratorTrip { bus: 4, id: "1".into(), time_s: None }),
                "disturbance.generator_trip: no generator at bus 4 id 1",
            ),
            (
                Disturbance::RandomContingency { contingencies: vec![], weights: vec![] },
                "disturbance.random_contingency.contingencies is empty",
            ),
            (
                Disturbance::RandomContingency { contingencies: vec![trip(4, 5, "1"), trip(4, 7, "1")], weights: vec![] },
                "disturbance.random_contingency.contingencies[1].branch_trip: no branch 4-7",
            ),
            (
                Disturbance::RandomContingency { contingencies: vec![trip(4, 5, "1")], weights: vec![f64::NAN] },
                "disturbance.random_contingency.weights[0] = NaN",
            ),
        ] {
            let mut p = base.clone();
            p.disturbance = d.clone();
            let e = p.validate(net).expect_err("refused");
            assert!(e.message.starts_with(msg), "{d:?}: '{e}' does not start with '{msg}'");
            // The typed field is the path the message starts with.
            assert!(e.field.starts_with("disturbance.") && msg.starts_with(&e.field), "{d:?}: field '{}' for '{msg}'", e.field);
        }
        // A transformer is a branch (either end order), and circuit ids compare as in the RAW.
        let mut p = base.clone();
        p.disturbance = Disturbance::BranchTrip(BranchTrip { from_bus: 7, to_bus: 2, circuit: " '1' ".into(), time_s: None });
        p.validate(net).unwrap();
    }

    #[test]
    fn disturbance_errors_find_their_line() {
        let text = "monitored_buses = [5]\n[disturbance]\nkind = \"bus_fault\"\nbus = 99\nclearing_time_s = 0.1\n\n[presets.a]\nmax_steps = 3\n[presets.a.disturbance]\nkind = \"random_contingency\"\ncontingencies = [\n  { kind = \"branch_trip\", from_bus = 4, to_bus = 9 },\n]\n[presets.b]\ndisturbance = { kind = \"generator_trip\", bus = 9 }\n[presets.c]\nmax_steps = 4\n";
        assert_eq!(disturbance_line(text, None, "disturbance.bus_fault.bus"), Some(4));
        assert_eq!(disturbance_line(text, None, "disturbance.bus_fault.x_pu"), Some(2), "a key not written: the table's header");
        assert_eq!(disturbance_line(text, Some("a"), "disturbance.random_contingency.contingencies[0].branch_trip"), Some(9));
        assert_eq!(disturbance_line(text, Some("a"), "disturbance.random_contingency.contingencies"), Some(11));
        assert_eq!(disturbance_line(text, Some("b"), "disturbance.generator_trip"), Some(15), "inline table");
        assert_eq!(disturbance_line(text, Some("c"), "disturbance.bus_fault.bus"), Some(16), "the preset's header");
        assert_eq!(disturbance_line(text, Some("zz"), "x"), None);
    }

    /// A fault episode: the faulted bus collapses during the fault and recovers after the
    /// clearing by the line trip; a fault held long enough diverges and terminates the episode.
    #[test]
    fn a_fault_dips_and_recovers_and_a_long_one_diverges() {
        let case = ieee9();
        let mut p = ScenarioFile::parse(IEEE9_SCENARIO, "s").unwrap().with_preset("fault7").unwrap();
        p.monitored_buses = vec![7, 5];
        p.agent_step_s = 1.0 / 30.0;
        p.max_steps = 60;
        let mut ep = Episode::new(&case, p.clone(), 0).unwrap();
        assert!(ep.observation()[0] < 0.01, "V7 during the bolted fault: {}", ep.observation()[0]);
        assert_eq!(ep.events().len(), 3);
        let a = ep.aref().to_vec();
        let v7: Vec<f64> = (0..60).map(|_| ep.step(&a).unwrap().observation[0]).collect();
        assert!(v7[0] < 0.01 && v7[1] < 0.01 && v7[2] > 0.7, "{:?}", &v7[..4]);
        assert!(v7[59] > 0.95, "{}", v7[59]);
        let mut long = p.clone();
        long.disturbance =
            Disturbance::BusFault(BusFault { bus: 7, time_s: None, clearing_time_s: 2.0, r_pu: 0.0, x_pu: 0.0, trip_branch: None });
        long.agent_step_s = 1.0;
        long.max_steps = 50;
        let mut ep = Episode::new(&case, long, 0).unwrap();
        let o = (0..50).map(|_| ep.step(&a).unwrap()).find(|o| o.terminated).expect("a 2 s fault diverges");
        assert_eq!(o.reward.total(), -1000.0);
        assert!(matches!(ep.step(&a), Err(EpisodeError::Ended(_))));
    }

    #[test]
    fn divergence_terminates_with_the_penalty() {
        let case = ieee9();
        let mut p = ScenarioFile::parse(IEEE9_SCENARIO, "s").unwrap().scenario();
        // A huge load step collapses the case (a long fault: a_fault_dips_and_recovers_and_a_long_one_diverges).
        p.disturbance =
            Disturbance::Schedule { changes: vec![LoadChange { time_s: 6.0, bus: 5, delta_p_mw: 5000.0, delta_q_mvar: 5000.0 }] };
        let mut ep = Episode::new(&case, p, 0).unwrap();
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
