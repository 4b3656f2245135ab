//! Conversions between the protocol's messages and the engine's types. Incoming overrides are
//! checked here (`TryFrom`); whatever needs the network is checked by the episode.

use super::error::SessionError;
use super::pb;
use crate::dynamics::events::{Event, EventKind};
use crate::reward::{RewardKind, RewardOverride, RewardParams};
use crate::scenario::{
    BranchRef, BranchTrip, BusFault, Contingency, ControlledGenerator, Disturbance, GeneratorTrip, LoadChange, LoadStepRange,
    ScenarioOverride, ScenarioParams,
};

fn invalid(msg: impl Into<String>) -> SessionError {
    SessionError::InvalidArgument(msg.into())
}

impl TryFrom<pb::ControlledGenerator> for ControlledGenerator {
    type Error = SessionError;
    fn try_from(g: pb::ControlledGenerator) -> Result<Self, SessionError> {
        let id = if g.id.trim().is_empty() { "1".to_string() } else { g.id };
        let d = ControlledGenerator { bus: g.bus, id, vref_min: 0.9, vref_max: 1.3 };
        Ok(ControlledGenerator { vref_min: g.vref_min.unwrap_or(d.vref_min), vref_max: g.vref_max.unwrap_or(d.vref_max), ..d })
    }
}

impl TryFrom<pb::Disturbance> for Disturbance {
    type Error = SessionError;
    fn try_from(d: pb::Disturbance) -> Result<Self, SessionError> {
        use pb::disturbance::Kind;
        Ok(match d.kind {
            None => return Err(invalid("scenario.disturbance: set one of none, random_load_step, schedule, bus_fault, branch_trip, generator_trip, random_contingency")),
            Some(Kind::None(_)) => Disturbance::None,
            Some(Kind::RandomLoadStep(r)) => Disturbance::RandomLoadStep {
                buses: r.buses.into_iter().map(|b| LoadStepRange { bus: b.bus, min_mvar: b.min_mvar, max_mvar: b.max_mvar }).collect(),
                bus: r.bus,
                time_s: r.time_s,
            },
            Some(Kind::Schedule(s)) => Disturbance::Schedule { changes: s.changes.into_iter().map(LoadChange::from).collect() },
            Some(Kind::BusFault(f)) => Disturbance::BusFault(f.into()),
            Some(Kind::BranchTrip(b)) => Disturbance::BranchTrip(b.into()),
            Some(Kind::GeneratorTrip(g)) => Disturbance::GeneratorTrip(g.into()),
            Some(Kind::RandomContingency(r)) => {
                use pb::contingency::Kind as C;
                let mut contingencies = Vec::with_capacity(r.contingencies.len());
                for (k, c) in r.contingencies.into_iter().enumerate() {
                    contingencies.push(match c.kind {
                        Some(C::BusFault(f)) => Contingency::BusFault(f.into()),
                        Some(C::BranchTrip(b)) => Contingency::BranchTrip(b.into()),
                        Some(C::GeneratorTrip(g)) => Contingency::GeneratorTrip(g.into()),
                        None => return Err(invalid(format!("scenario.disturbance.random_contingency.contingencies[{k}]: set one of bus_fault, branch_trip, generator_trip"))),
                    });
                }
                Disturbance::RandomContingency { contingencies, weights: r.weights }
            }
        })
    }
}

/// Empty ids and circuits mean "1", as in ControlledGenerator.
fn id_or_1(id: String) -> String {
    if id.trim().is_empty() {
        "1".to_string()
    } else {
        id
    }
}

impl From<pb::BusFault> for BusFault {
    fn from(f: pb::BusFault) -> Self {
        BusFault {
            bus: f.bus,
            time_s: f.time_s,
            clearing_time_s: f.clearing_time_s,
            r_pu: f.r_pu,
            x_pu: f.x_pu,
            trip_branch: f.trip_branch.map(|b| BranchRef { from_bus: b.from_bus, to_bus: b.to_bus, circuit: id_or_1(b.circuit) }),
        }
    }
}

impl From<pb::BranchTrip> for BranchTrip {
    fn from(b: pb::BranchTrip) -> Self {
        BranchTrip { from_bus: b.from_bus, to_bus: b.to_bus, circuit: id_or_1(b.circuit), time_s: b.time_s }
    }
}

impl From<pb::GeneratorTrip> for GeneratorTrip {
    fn from(g: pb::GeneratorTrip) -> Self {
        GeneratorTrip { bus: g.bus, id: id_or_1(g.id), time_s: g.time_s }
    }
}

fn bus_fault_to_pb(f: &BusFault, warmup_s: f64) -> pb::BusFault {
    pb::BusFault {
        bus: f.bus,
        time_s: Some(f.time_s.unwrap_or(warmup_s)),
        clearing_time_s: f.clearing_time_s,
        r_pu: f.r_pu,
        x_pu: f.x_pu,
        trip_branch: f.trip_branch.as_ref().map(|b| pb::BranchRef { from_bus: b.from_bus, to_bus: b.to_bus, circuit: b.circuit.clone() }),
    }
}

fn branch_trip_to_pb(b: &BranchTrip, warmup_s: f64) -> pb::BranchTrip {
    pb::BranchTrip { from_bus: b.from_bus, to_bus: b.to_bus, circuit: b.circuit.clone(), time_s: Some(b.time_s.unwrap_or(warmup_s)) }
}

fn generator_trip_to_pb(g: &GeneratorTrip, warmup_s: f64) -> pb::GeneratorTrip {
    pb::GeneratorTrip { bus: g.bus, id: g.id.clone(), time_s: Some(g.time_s.unwrap_or(warmup_s)) }
}

/// An engine event of an episode's disturbance as the protocol reports it.
pub fn event_to_pb(e: &Event) -> pb::DisturbanceEvent {
    let mut out = pb::DisturbanceEvent { time_s: e.time, ..Default::default() };
    match &e.kind {
        EventKind::ChangeLoad { bus, delta_p_mw, delta_q_mvar, .. } => {
            out.kind = "change_load".into();
            out.bus = *bus;
            out.delta_p_mw = *delta_p_mw;
            out.delta_q_mvar = *delta_q_mvar;
        }
        EventKind::BusFault { bus, r, x } => {
            out.kind = "bus_fault".into();
            out.bus = *bus;
            out.r_pu = *r;
            out.x_pu = *x;
        }
        EventKind::ClearFault { bus } => {
            out.kind = "clear_fault".into();
            out.bus = *bus;
        }
        EventKind::TripBranch { from_bus, to_bus, circuit } => {
            out.kind = "trip_branch".into();
            out.from_bus = *from_bus;
            out.to_bus = *to_bus;
            out.circuit = circuit.clone();
        }
        EventKind::TripGenerator { bus, id } => {
            out.kind = "trip_generator".into();
            out.bus = *bus;
            out.id = id.clone();
        }
        EventKind::SetVref { bus, id, .. } | EventKind::SetPref { bus, id, .. } => {
            out.kind = if matches!(e.kind, EventKind::SetVref { .. }) { "set_vref" } else { "set_pref" }.into();
            out.bus = *bus;
            out.id = id.clone();
        }
    }
    out
}

impl From<pb::LoadChange> for LoadChange {
    fn from(c: pb::LoadChange) -> Self {
        LoadChange { time_s: c.time_s, bus: c.bus, delta_p_mw: c.delta_p_mw, delta_q_mvar: c.delta_q_mvar }
    }
}

impl From<&LoadChange> for pb::LoadChange {
    fn from(c: &LoadChange) -> Self {
        pb::LoadChange { time_s: c.time_s, bus: c.bus, delta_p_mw: c.delta_p_mw, delta_q_mvar: c.delta_q_mvar }
    }
}

impl TryFrom<pb::Scenario> for ScenarioOverride {
    type Error = SessionError;
    fn try_from(s: pb::Scenario) -> Result<Self, SessionError> {
        Ok(ScenarioOverride {
            agent_step_s: s.agent_step_s,
            warmup_s: s.warmup_s,
            max_steps: s.max_steps,
            integration_step_s: s.integration_step_s,
            load_model: s.load_model,
            monitored_buses: s.monitored_buses,
            controlled_generators: s.controlled_generators.into_iter().map(ControlledGenerator::try_from).collect::<Result<_, _>>()?,
            observation_history_s: s.observation_history_s,
            disturbance: s.disturbance.map(Disturbance::try_from).transpose()?,
            angle_limit_deg: s.angle_limit_deg,
            reward: RewardOverride::default(),
        })
    }
}

impl TryFrom<pb::RewardConfig> for RewardOverride {
    type Error = SessionError;
    fn try_from(r: pb::RewardConfig) -> Result<Self, SessionError> {
        let kind = match pb::RewardKind::try_from(r.kind) {
            Ok(pb::RewardKind::Unspecified) => None,
            Ok(pb::RewardKind::Eq9) => Some(RewardKind::Eq9),
            Ok(pb::RewardKind::Eq12) => Some(RewardKind::Eq12),
            Ok(pb::RewardKind::Eq14) => Some(RewardKind::Eq14),
            Err(_) => return Err(invalid(format!("reward.kind = {}: not a RewardKind", r.kind))),
        };
        Ok(RewardOverride {
            kind,
            vref_pu: r.vref_pu,
            c1: r.c1,
            c2: r.c2,
            c3: r.c3,
            c4: r.c4,
            window_s: r.window_s,
            divergence_penalty: r.divergence_penalty,
        })
    }
}

/// The episode parameters of a Reset: the case's scenario, the preset, then the overrides.
pub fn scenario_for_reset(case: &super::cases::LoadedCase, req: &pb::ResetRequest) -> Result<ScenarioParams, SessionError> {
    let mut s = case.scenarios.with_preset(req.preset.trim()).map_err(|e| invalid(format!("preset: {e}")))?;
    if let Some(o) = req.scenario.clone() {
        s.apply(&ScenarioOverride::try_from(o)?);
    }
    if let Some(r) = req.reward {
        s.reward.apply(&RewardOverride::try_from(r)?);
    }
    Ok(s)
}

pub fn reward_to_pb(r: &RewardParams) -> pb::RewardConfig {
    pb::RewardConfig {
        kind: match r.kind {
            RewardKind::Eq9 => pb::RewardKind::Eq9,
            RewardKind::Eq12 => pb::RewardKind::Eq12,
            RewardKind::Eq14 => pb::RewardKind::Eq14,
        } as i32,
        vref_pu: Some(r.vref_pu),
        c1: Some(r.c1),
        c2: Some(r.c2),
        c3: Some(r.c3),
        c4: Some(r.c4),
        window_s: Some(r.window_s),
        divergence_penalty: Some(r.divergence_penalty),
    }
}

pub fn action_bounds(s: &ScenarioParams, aref: impl Fn(u32, &str) -> f64) -> Vec<pb::ControlledGenerator> {
    s.controlled_generators
        .iter()
        .map(|g| pb::ControlledGenerator {
            bus: g.bus,
            id: g.id.clone(),
            vref_min: Some(g.vref_min),
            vref_max: Some(g.vref_max),
            initial_vref: aref(g.bus, &g.id),
        })
        .collect()
}

pub fn scenario_to_pb(s: &ScenarioParams, aref: impl Fn(u32, &str) -> f64) -> pb::Scenario {
    use pb::disturbance::Kind;
    let disturbance = match &s.disturbance {
        Disturbance::None => Kind::None(pb::NoDisturbance {}),
        Disturbance::RandomLoadStep { buses, bus, time_s } => Kind::RandomLoadStep(pb::RandomLoadStep {
            buses: buses.iter().map(|r| pb::LoadStepRange { bus: r.bus, min_mvar: r.min_mvar, max_mvar: r.max_mvar }).collect(),
            bus: *bus,
            time_s: Some(time_s.unwrap_or(s.warmup_s)),
        }),
        Disturbance::Schedule { changes } => {
            Kind::Schedule(pb::LoadSchedule { changes: changes.iter().map(pb::LoadChange::from).collect() })
        }
        Disturbance::BusFault(f) => Kind::BusFault(bus_fault_to_pb(f, s.warmup_s)),
        Disturbance::BranchTrip(b) => Kind::BranchTrip(branch_trip_to_pb(b, s.warmup_s)),
        Disturbance::GeneratorTrip(g) => Kind::GeneratorTrip(generator_trip_to_pb(g, s.warmup_s)),
        Disturbance::RandomContingency { contingencies, weights } => {
            use pb::contingency::Kind as C;
            Kind::RandomContingency(pb::RandomContingency {
                contingencies: contingencies
                    .iter()
                    .map(|c| pb::Contingency {
                        kind: Some(match c {
                            Contingency::BusFault(f) => C::BusFault(bus_fault_to_pb(f, s.warmup_s)),
                            Contingency::BranchTrip(b) => C::BranchTrip(branch_trip_to_pb(b, s.warmup_s)),
                            Contingency::GeneratorTrip(g) => C::GeneratorTrip(generator_trip_to_pb(g, s.warmup_s)),
                        }),
                    })
                    .collect(),
                weights: weights.clone(),
            })
        }
    };
    pb::Scenario {
        agent_step_s: Some(s.agent_step_s),
        warmup_s: Some(s.warmup_s),
        max_steps: Some(s.max_steps),
        integration_step_s: Some(s.integration_step_s),
        load_model: Some(s.load_model.clone()),
        monitored_buses: s.monitored_buses.clone(),
        controlled_generators: action_bounds(s, aref),
        observation_history_s: Some(s.observation_history_s),
        disturbance: Some(pb::Disturbance { kind: Some(disturbance) }),
        angle_limit_deg: Some(s.angle_limit_deg),
    }
}
