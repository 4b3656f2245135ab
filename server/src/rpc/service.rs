//! The `gridsim.v1.GridSim` service.

use std::sync::Arc;
use std::time::Instant;

use tonic::{Request, Response, Status};
use tracing::{field, instrument, Span};

use super::cases::{CaseSet, LoadedCase};
use super::convert;
use super::error::SessionError;
use super::pb;
use super::session::SessionSet;
use crate::scenario::{Episode, EpisodeStatus};

/// The service: the cases and the live sessions.
pub struct GridSimService {
    pub cases: Arc<CaseSet>,
    pub sessions: Arc<SessionSet>,
    pub metrics: Arc<super::metrics::Metrics>,
}

/// Runs blocking work (case loading, simulation) on the blocking pool.
async fn blocking<T: Send + 'static>(f: impl FnOnce() -> Result<T, SessionError> + Send + 'static) -> Result<T, SessionError> {
    tokio::task::spawn_blocking(f).await.map_err(|e| SessionError::Internal(format!("simulation task failed: {e}")))?
}

fn observation(ep: &Episode) -> pb::Observation {
    pb::Observation { values: ep.observation().to_vec(), time_s: ep.time(), step: ep.steps() }
}

fn ms_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

fn case_info(case: &LoadedCase) -> pb::CaseInfo {
    let s = &case.scenario;
    pb::CaseInfo {
        name: case.name.clone(),
        source: case.source.clone(),
        available: true,
        unavailable_reason: String::new(),
        n_buses: case.n_buses as u32,
        n_generators: case.n_generators as u32,
        n_actions: s.controlled_generators.len() as u32,
        observation_size: s.observation_size() as u32,
        observation_labels: s.observation_labels(),
        action_bounds: convert::action_bounds(s, |b, id| case.initial_vref(b, id)),
        default_scenario: Some(convert::scenario_to_pb(s, |b, id| case.initial_vref(b, id))),
        presets: case.scenarios.presets.keys().cloned().collect(),
    }
}

impl GridSimService {
    async fn load_case(&self, name: &str) -> Result<Arc<LoadedCase>, SessionError> {
        let cases = self.cases.clone();
        let name = name.to_string();
        blocking(move || cases.find(&name)?.load()).await
    }

    async fn reset_inner(&self, req: pb::ResetRequest) -> Result<pb::ResetResponse, SessionError> {
        let t0 = Instant::now();
        let existing = if req.session_id.trim().is_empty() { None } else { Some(self.sessions.get(&req.session_id)?) };
        let case = match (&existing, req.case.trim()) {
            (Some(s), "") => s.case.lock().unwrap().clone(),
            (None, "") => return Err(SessionError::InvalidArgument(format!("case is empty (cases: {})", self.cases.names()))),
            (_, name) => self.load_case(name).await?,
        };
        Span::current().record("case", case.name.as_str());
        let params = convert::scenario_for_reset(&case, &req)?;
        let seed = req.seed;
        let build = {
            let case = case.clone();
            move || Episode::new_cached(&case.net, &case.dyr, &case.pf, params, seed, Some(&case.warmup_cache)).map_err(SessionError::from)
        };
        let session = match existing {
            Some(s) => {
                let mut guard = s.episode.clone().lock_owned().await;
                let ep = blocking(build).await?;
                *guard = ep;
                *s.case.lock().unwrap() = case.clone();
                self.sessions.touch(&s);
                s
            }
            None => {
                self.sessions.check_capacity()?;
                let ep = blocking(build).await?;
                self.sessions.insert(case.clone(), ep)?
            }
        };
        Span::current().record("session", session.id.as_str());
        let ep = session.episode.lock().await;
        let aref = |b: u32, id: &str| {
            let id = crate::network::normalize_id(id);
            ep.params().controlled_generators.iter().position(|g| g.bus == b && crate::network::normalize_id(&g.id) == id).map(|k| ep.aref()[k]).unwrap_or(f64::NAN)
        };
        let (terminated, reason) = match ep.status() {
            EpisodeStatus::Terminated(r) => (true, r.clone()),
            _ => (false, String::new()),
        };
        self.metrics.reset_done(&session, &ep, t0.elapsed());
        let wall_ms = ms_since(t0);
        tracing::debug!(wall_ms, seed, "reset");
        Ok(pb::ResetResponse {
            session_id: session.id.clone(),
            observation: Some(observation(&ep)),
            scenario: Some(convert::scenario_to_pb(ep.params(), aref)),
            reward: Some(convert::reward_to_pb(&ep.params().reward)),
            disturbances: ep.disturbances().iter().map(pb::LoadChange::from).collect(),
            action_bounds: convert::action_bounds(ep.params(), aref),
            observation_labels: ep.params().observation_labels(),
            terminated,
            termination_reason: reason,
            wall_ms,
        })
    }
}

#[tonic::async_trait]
impl pb::grid_sim_server::GridSim for GridSimService {
    #[instrument(name = "ListCases", skip_all)]
    async fn list_cases(&self, _request: Request<pb::ListCasesRequest>) -> Result<Response<pb::ListCasesResponse>, Status> {
        let cases = self.cases.clone();
        let out = blocking(move || {
            Ok(cases
                .entries()
                .iter()
                .map(|e| match e.load() {
                    Ok(c) => case_info(&c),
                    Err(err) => pb::CaseInfo { name: e.name.clone(), available: false, unavailable_reason: err.to_string(), ..Default::default() },
                })
                .collect())
        })
        .await?;
        Ok(Response::new(pb::ListCasesResponse { cases: out, sessions: self.sessions.len() as u32, max_sessions: self.sessions.max_sessions() as u32, ..Default::default() }))
    }

    #[instrument(name = "Reset", skip_all, fields(case = field::Empty, session = field::Empty))]
    async fn reset(&self, request: Request<pb::ResetRequest>) -> Result<Response<pb::ResetResponse>, Status> {
        match self.reset_inner(request.into_inner()).await {
            Ok(r) => Ok(Response::new(r)),
            Err(e) => {
                tracing::info!(error = %e, "reset refused");
                Err(e.into())
            }
        }
    }

    #[instrument(name = "Step", skip_all, fields(session = %request.get_ref().session_id))]
    async fn step(&self, request: Request<pb::StepRequest>) -> Result<Response<pb::StepResponse>, Status> {
        let t0 = Instant::now();
        let req = request.into_inner();
        let session = self.sessions.get(&req.session_id)?;
        let guard = session.episode.clone().lock_owned().await;
        let out = blocking(move || {
            let mut ep = guard;
            let o = ep.step(&req.action)?;
            Ok((o, ep.time(), ep.steps()))
        })
        .await;
        self.sessions.touch(&session);
        let (o, time_s, step) = out.inspect_err(|e| tracing::debug!(error = %e, "step refused"))?;
        let wall_ms = ms_since(t0);
        tracing::debug!(wall_ms, step, reward = o.reward.total(), terminated = o.terminated, truncated = o.truncated, "step");
        if let Some(r) = &o.termination_reason {
            tracing::info!(reason = %r, "episode terminated");
        }
        let r = &o.reward;
        let response = pb::StepResponse {
            observation: Some(pb::Observation { values: o.observation, time_s, step }),
            reward: r.total(),
            terminated: o.terminated,
            truncated: o.truncated,
            info: Some(pb::StepInfo {
                time_s,
                step,
                reward_components: Some(pb::RewardComponents { voltage: r.voltage, action: r.action, window_voltage: r.window_voltage, window_rate: r.window_rate, divergence: r.divergence }),
                applied_action: o.applied_action,
                action_clipped: o.action_clipped,
                termination_reason: o.termination_reason.unwrap_or_default(),
                integration_steps: o.integration_steps,
                network_solutions: o.network_solutions,
                wall_ms,
            }),
        };
        self.metrics.step_done(&session, &response);
        Ok(Response::new(response))
    }

    #[instrument(name = "Observe", skip_all, fields(session = %request.get_ref().session_id))]
    async fn observe(&self, request: Request<pb::ObserveRequest>) -> Result<Response<pb::ObserveResponse>, Status> {
        let session = self.sessions.get(&request.get_ref().session_id)?;
        let case_name = session.case.lock().unwrap().name.clone();
        let ep = session.episode.lock().await;
        let sim = ep.simulation();
        let net = sim.network();
        let v = sim.bus_voltages();
        let bus_voltages = net
            .buses
            .iter()
            .zip(v)
            .filter(|(b, _)| !b.is_star_point)
            .map(|(b, v)| pb::BusVoltage { bus: b.number, vm_pu: v.norm(), va_deg: v.arg().to_degrees() })
            .collect();
        let machines = sim
            .units()
            .filter_map(|(bus, id)| {
                let s = sim.unit_signals(bus, id).ok()?;
                Some(pb::MachineState {
                    bus,
                    id: id.to_string(),
                    p_mw: s.p_mw,
                    q_mvar: s.q_mvar,
                    efd_pu: s.efd,
                    speed_dev_pu: s.speed_dev,
                    angle_deg: s.angle_rad.to_degrees(),
                    pmech_mw: s.pmech_mw,
                    vref_pu: s.vref,
                    pref_pu: s.pref,
                })
            })
            .collect();
        let status = ep.status();
        Ok(Response::new(pb::ObserveResponse {
            observation: Some(observation(&ep)),
            bus_voltages,
            machines,
            time_s: ep.time(),
            step: ep.steps(),
            done: *status != EpisodeStatus::Running,
            terminated: matches!(status, EpisodeStatus::Terminated(_)),
            case: case_name,
        }))
    }

    #[instrument(name = "CloseSession", skip_all, fields(session = %request.get_ref().session_id))]
    async fn close_session(&self, request: Request<pb::CloseSessionRequest>) -> Result<Response<pb::CloseSessionResponse>, Status> {
        self.sessions.remove(&request.get_ref().session_id)?;
        self.metrics.session_closed();
        tracing::debug!("session closed");
        Ok(Response::new(pb::CloseSessionResponse {}))
    }

    // Declared in the protocol; implemented by the batched-step / snapshot work (issue 12).
    async fn step_batch(&self, _request: Request<pb::StepBatchRequest>) -> Result<Response<pb::StepBatchResponse>, Status> {
        Err(Status::unimplemented("StepBatch is not implemented yet"))
    }

    async fn snapshot(&self, _request: Request<pb::SnapshotRequest>) -> Result<Response<pb::SnapshotResponse>, Status> {
        Err(Status::unimplemented("Snapshot is not implemented yet"))
    }

    async fn delete_snapshot(&self, _request: Request<pb::DeleteSnapshotRequest>) -> Result<Response<pb::DeleteSnapshotResponse>, Status> {
        Err(Status::unimplemented("DeleteSnapshot is not implemented yet"))
    }
}
