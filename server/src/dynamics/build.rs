//! Building a simulation: one unit per in-service generator with its DYR models (checked
//! against each other, parameters with their derived constants), the state layout, then the
//! initialisation of every state at equilibrium from the solved power flow (limits violated
//! there widened or kept, [`InitialLimitPolicy`]), exciter sub-stepping decided, and the network
//! matrix factorised.

use super::*;

/// Machines at the same bus and id as a DYR record.
fn unit_key(bus: u32, id: &str) -> (u32, String) {
    (bus, crate::network::normalize_id(id))
}

impl Simulation {
    /// Builds the simulation from a case, its dynamic data and a solved power flow, and
    /// initialises every state at equilibrium.
    pub fn new(net: &Network, dyr: &DyrData, pf: &PowerFlowSolution, opts: SimOptions) -> Result<Self, SimError> {
        if !pf.converged {
            return Err(SimError::PowerFlow(pf.message.clone().unwrap_or_default()));
        }
        if !(opts.dt > 0.0 && opts.dt.is_finite()) {
            return Err(SimError::InvalidArgument(format!("time step {} must be positive", opts.dt)));
        }
        let net = net.clone();
        let n = net.buses.len();
        let sbase = net.sbase_mva;
        let zero = c64::new(0.0, 0.0);
        let v0: Vec<c64> = (0..n).map(|i| c64::from_polar(pf.vm[i], pf.va[i])).collect();

        // Collect the dynamic records per machine.
        let mut by_machine: std::collections::HashMap<(u32, String), Vec<&crate::io::dyr::DynamicRecord>> = Default::default();
        for r in &dyr.records {
            by_machine.entry(unit_key(r.bus, &r.machine_id)).or_default().push(r);
        }
        let mut report = InitReport::default();
        let mut units = Vec::new();
        let mut n_states = 0usize;
        // The units are laid out grouped by their combination of models (case order within a
        // group), so that the device pass calls the same models unit after unit (on ACTIVSg2000,
        // 13 combinations instead of 222 changes of combination: 2.5-3 % off the step's time);
        // `Simulation::case_order` gives them back in the case's order.
        let combination = |g: &crate::network::Generator| {
            let records = by_machine.get(&unit_key(g.bus, &g.id));
            let mut names: Vec<&'static str> = records.map_or(Vec::new(), |rs| rs.iter().map(|r| r.model.model_name()).collect());
            names.sort_unstable();
            names
        };
        let mut layout: Vec<usize> = (0..net.generators.len()).collect();
        layout.sort_by_cached_key(|&k| combination(&net.generators[k]));
        for (k, g) in layout.into_iter().map(|k| (k, &net.generators[k])) {
            let bus = net.bus_index(g.bus).unwrap();
            if !g.in_service || net.buses[bus].kind == crate::network::BusType::Isolated {
                continue;
            }
            let records = by_machine.remove(&unit_key(g.bus, &g.id)).unwrap_or_default();
            let (mut machine, mut exciter, mut governor, mut stabilizer) = (None, None, None, None);
            let (mut converter, mut electrical, mut plant) = (None, None, None);
            for r in &records {
                match &r.model {
                    ModelParams::Machine(m) => machine = Some(m.clone()),
                    ModelParams::Exciter(m) => exciter = Some((m.clone(), r.line)),
                    ModelParams::Governor(m) => governor = Some((m.clone(), r.line)),
                    ModelParams::Stabilizer(m) => stabilizer = Some((m.clone(), r.line)),
                    ModelParams::Renewable(m) => match m.clone().into_role() {
                        RenewableRole::Converter(c) => converter = Some((c, dyr.location(r))),
                        RenewableRole::ElectricalControl(e) => electrical = Some((e, dyr.location(r))),
                        RenewableRole::PlantControl(p) => plant = Some((p, dyr.location(r))),
                    },
                }
            }
            // A converter takes the machine's place; machine controls cannot act on it, and
            // renewable controls need a converter.
            let misplaced = if converter.is_some() {
                records.iter().find(|r| !matches!(r.model, ModelParams::Renewable(_)))
            } else {
                records.iter().find(|r| matches!(r.model, ModelParams::Renewable(_)))
            };
            if let (Some(r), true) = (misplaced, machine.is_some() || converter.is_some()) {
                let what = if converter.is_some() {
                    "a converter unit (REGCA1, DERA1) takes no machine, exciter, governor or stabilizer model"
                } else {
                    "renewable controls act on a converter model (REGCA1), not on a machine"
                };
                return Err(SimError::InvalidArgument(format!(
                    "{}: {} at bus {} id {}: {what}",
                    dyr.location(r),
                    r.model.model_name(),
                    g.bus,
                    g.id
                )));
            }
            if machine.is_none() && converter.is_none() {
                let controller = records.first();
                if let Some(r) = controller {
                    return Err(SimError::ControllerWithoutMachine {
                        dyr: dyr.file_of(r.file).to_string(),
                        line: r.line,
                        model: r.model.model_name(),
                        bus: g.bus,
                        id: g.id.clone(),
                    });
                }
            }
            if g.xt_pu != 0.0 || g.rt_pu != 0.0 || (g.gtap - 1.0).abs() > 1e-12 {
                return Err(SimError::StepUpTransformer { bus: g.bus, id: g.id.clone() });
            }
            let unsupported = |model: &'static str| SimError::UnsupportedModel {
                dyr: dyr.source.clone(),
                model,
                bus: g.bus,
                id: g.id.clone(),
                reason: String::new(),
            };
            let zsorce = c64::new(g.zr_pu, g.zx_pu);
            let mut unit = Unit {
                gen: k,
                bus,
                bus_number: g.bus,
                id: g.id.clone(),
                in_service: true,
                scale: g.mbase_mva / sbase,
                zsorce,
                z_source: zsorce,
                y_stator: crate::models::machine::stator_admittance(zsorce),
                y_source: zero,
                source: NortonSource::default(),
                machine: None,
                machine_consts: MachineConsts::None,
                exciter: None,
                exciter_consts: ExciterConsts::None,
                governor: None,
                governor_consts: GovernorConsts::None,
                dead_time: None,
                delay_now: 0.0,
                stabilizer: None,
                stabilizer_consts: StabilizerConsts::None,
                at_machine: n_states,
                at_exciter: 0,
                at_governor: 0,
                at_stabilizer: 0,
                n_machine: 0,
                n_exciter: 0,
                n_governor: 0,
                n_stabilizer: 0,
                frozen_voltage: zero,
                efd0: 0.0,
                pmech0: 0.0,
                vref: 0.0,
                pref: 0.0,
                mbase: g.mbase_mva,
                exciter_substeps: 1,
                ex_inputs: ExciterInputs::default(),
                ex_inputs0: ExciterInputs::default(),
                ex_prev: None,
                out: MachineOutputs::default(),
                efd: 0.0,
                pmech: 0.0,
                vothsg: 0.0,
                renewable: None,
            };
            if let Some((c, c_line)) = converter {
                // Each role's model: its name and what it does not support yet, with its DYR
                // location.
                let roles: Vec<(&'static str, Option<&'static str>, &String)> = [
                    Some((c.model().model_name(), c.unsupported(), &c_line)),
                    electrical.as_ref().map(|(e, line)| (e.model().model_name(), e.unsupported(), line)),
                    plant.as_ref().map(|(p, line)| (p.model().model_name(), p.unsupported(), line)),
                ]
                .into_iter()
                .flatten()
                .collect();
                let n_c = c.model().n_states();
                let n_e = electrical.as_ref().map_or(0, |(e, _)| e.model().n_states());
                let n_p = plant.as_ref().map_or(0, |(p, _)| p.model().n_states());
                let bad = |model: &str, at: &str, what: &str| {
                    SimError::InvalidArgument(format!("{at}: {model} at bus {} id {}: {what}", g.bus, g.id))
                };
                for &(model, unsupported, line) in &roles {
                    if let Some(why) = unsupported {
                        let (dyr, bus, id) = (line.clone(), g.bus, g.id.clone());
                        return Err(SimError::UnsupportedModel { dyr, model, bus, id, reason: format!(": {why}") });
                    }
                }
                // DERA1 is its own electrical control.
                if matches!(c, Converter::Dera1(_)) {
                    if let Some(&(model, _, line)) = roles.get(1) {
                        return Err(bad(model, line, "DERA1 has its own controls: it takes no REEC or REPC model"));
                    }
                }
                let mut vreg_bus = bus;
                if let Some((PlantControl::Repca1(p), line)) = &plant {
                    if p.ireg != 0 {
                        vreg_bus = u32::try_from(p.ireg)
                            .ok()
                            .and_then(|b| net.bus_index(b))
                            .ok_or_else(|| bad("REPCA1", line, &format!("regulated bus {} is not in the case", p.ireg)))?;
                    }
                }
                unit.renewable = Some(Box::new(RenewableUnit {
                    converter: c,
                    electrical: electrical.map(|(m, _)| m),
                    plant: plant.map(|(m, _)| m),
                    at_converter: n_states,
                    n_converter: n_c,
                    at_electrical: n_states + n_c,
                    n_electrical: n_e,
                    at_plant: n_states + n_c + n_e,
                    n_plant: n_p,
                    vreg_bus,
                    cmd0: CurrentCommands::default(),
                    refs0: PlantReferences::default(),
                    relaxation: 0.0,
                    v_eff: 0.0,
                }));
                n_states += n_c + n_e + n_p;
                // A current source: nothing in the network matrix.
                unit.y_source = zero;
                units.push(unit);
                continue;
            }
            if let Some(m) = machine {
                let model = m.model();
                unit.z_source = model.source_impedance(zsorce);
                if (unit.z_source.im - zsorce.im).abs() > 1e-6 {
                    report.zsorce_mismatches.push((g.bus, g.id.clone(), zsorce.im, unit.z_source.im));
                }
                unit.n_machine = model.n_states();
                n_states += unit.n_machine;
                unit.machine_consts = m.consts();
                unit.machine = Some(m);
            } else {
                report.unmodelled_generators.push((g.bus, g.id.clone()));
            }
            unit.y_source = unit.scale / unit.z_source;
            unit.y_stator = crate::models::machine::stator_admittance(unit.z_source);
            if let Some((e, _)) = exciter {
                let model = e.model();
                unit.at_exciter = n_states;
                unit.n_exciter = model.n_states();
                n_states += unit.n_exciter;
                unit.exciter = Some(e);
            }
            if let Some((gv, _)) = governor {
                let model = gv.model();
                unit.at_governor = n_states;
                unit.n_governor = model.n_states();
                n_states += unit.n_governor;
                unit.governor = Some(gv);
            }
            if let Some((s, _)) = stabilizer {
                if !s.input_supported() {
                    return Err(unsupported(s.model_name()));
                }
                let model = s.model();
                unit.at_stabilizer = n_states;
                unit.n_stabilizer = model.n_states();
                n_states += unit.n_stabilizer;
                unit.stabilizer_consts = s.consts();
                unit.stabilizer = Some(s);
            }
            units.push(unit);
        }
        // Records for generators that are out of service are parsed and skipped (PSS/E does the same).

        // Loads: convert the constant-power part at the power-flow voltage (CONL).
        let mut loads = vec![BusLoadModel::default(); n];
        for l in net.loads.iter().filter(|l| l.in_service) {
            let i = net.bus_index(l.bus).unwrap();
            let vm = pf.vm[i].max(1e-3);
            let b = &mut loads[i];
            b.ip += l.ip_mw / sbase;
            b.iq += l.iq_mvar / sbase;
            b.yp += l.yp_mw / sbase;
            b.yq += l.yq_mvar / sbase;
            opts.load_model.add_power(b, l.pl_mw / sbase, l.ql_mvar / sbase, vm);
        }
        // DC line converters (two-terminal and VSC) are held at their power-flow P and Q: constant
        // power loads (the inverter's negative), not converted by the load model (below PQBRAK they
        // turn into admittances like every constant-power load).
        for c in &pf.dc.loads {
            let b = &mut loads[net.bus_index(c.bus).unwrap()];
            b.p += c.p_mw / sbase;
            b.q += c.q_mvar / sbase;
        }

        let mut case_order: Vec<usize> = (0..units.len()).collect();
        case_order.sort_by_key(|&u| units[u].gen);
        let mut source_buses: Vec<usize> = units.iter().map(|u| u.bus).collect();
        source_buses.sort_unstable();
        source_buses.dedup();
        let solver = NetworkSolver::new(&net)?;
        let mut sim = Self {
            omega0: 2.0 * std::f64::consts::PI * net.frequency_hz,
            net,
            opts,
            units,
            loads,
            source_shunt: vec![zero; n],
            fault_shunt: vec![zero; n],
            shunt_total: vec![zero; n],
            solver,
            time: 0.0,
            step_count: 0,
            changes: ChangeQueue::default(),
            buf: StepBuffers::new(n_states),
            substepped: Vec::new(),
            discrete: Vec::new(),
            discrete_converters: Vec::new(),
            v: v0.clone(),
            norton: vec![zero; n],
            source_buses,
            case_order,
            init_report: report,
            diverged: None,
            f0_valid: false,
            v_previous: vec![zero; n],
            v_previous_valid: false,
            voltage_dependent_sources: false,
            v_iterate: vec![zero; n],
            stage_offset: 0.0,
            f_hist_valid: false,
            disturbed: false,
            fast_lag_gain: vec![0.0; n_states],
            fast_lags: Vec::new(),
            fast_lag_start: Vec::new(),
            state_limits: Vec::new(),
            limits_by_model: Vec::new(),
        };
        sim.voltage_dependent_sources =
            sim.units.iter().any(|u| u.renewable.is_some() || u.machine.as_ref().is_some_and(|m| m.model().source_depends_on_voltage()));
        sim.initialise(pf, &v0)?;
        Ok(sim)
    }

    /// Sets every state at equilibrium with the power-flow solution (docs/models.md#initialisation).
    fn initialise(&mut self, pf: &PowerFlowSolution, v0: &[c64]) -> Result<(), SimError> {
        for u in &mut self.units {
            let v = v0[u.bus];
            let s = c64::new(pf.gen_p_mw[u.gen], pf.gen_q_mvar[u.gen]) / u.mbase;
            let i = (s / v).conj();
            if let Some(r) = u.renewable.as_deref_mut() {
                let policy = self.opts.initial_limits;
                let report = &mut self.init_report;
                report.initial_limit_policy = Some(policy);
                let mut record = |name: &'static str, violations: Vec<LimitViolation>| {
                    if !violations.is_empty() {
                        // Renewable limits are not widened: they stay as the data give them.
                        if policy == InitialLimitPolicy::Widen {
                            report.unresolved_violations.push((u.bus_number, u.id.clone(), name, violations.clone()));
                        }
                        report.limit_violations.push((u.bus_number, u.id.clone(), name, violations));
                    }
                };
                let mut violations = Vec::new();
                let conv = r.converter.model();
                r.cmd0 = conv.init(v, s, &mut self.buf.x[r.converter_states()], &mut violations);
                r.relaxation = conv.injection_relaxation().unwrap_or(0.0);
                r.v_eff = v.norm();
                record(conv.model_name(), std::mem::take(&mut violations));
                let vm = v.norm();
                r.refs0 = match &r.electrical {
                    Some(e) => {
                        let inputs = ElectricalControlInputs { vt: vm, pelec: s.re, qelec: s.im, pref: 0.0, qext: 0.0 };
                        let refs = e.model().init(&inputs, &r.cmd0, &mut self.buf.x[r.electrical_states()], &mut violations);
                        record(e.model().model_name(), std::mem::take(&mut violations));
                        refs
                    }
                    None => PlantReferences { pref: r.cmd0.ipcmd * vm, qext: r.cmd0.iqcmd * vm },
                };
                if let Some(p) = &r.plant {
                    let inputs = PlantControlInputs { vreg: v0[r.vreg_bus], i, p: s.re, q: s.im, omega0: self.omega0 };
                    p.model().init(&inputs, &r.refs0, &mut self.buf.x[r.plant_states()], &mut violations);
                    record(p.model().model_name(), violations);
                }
                u.out = MachineOutputs { v, eterm: vm, i, pelec: s.re, qelec: s.im, angle: v.arg(), ..Default::default() };
                continue;
            }
            let Some(machine) = &u.machine else {
                u.frozen_voltage = v + u.zsorce * i;
                continue;
            };
            let m = machine.model();
            let xm = &mut self.buf.x[u.at_machine..u.at_machine + m.n_states()];
            let init = m.init_on_base(u.zsorce, v, i, u.mbase, xm);
            u.efd0 = init.efd0;
            u.pmech0 = init.pmech0;
            u.efd = init.efd0;
            u.pmech = init.pmech0;
            u.out = m.outputs(u.zsorce, xm, v);
            if let Some(s) = &u.stabilizer {
                let model = s.model();
                let inputs = stabilizer_inputs(&u.out, u.pmech);
                model.init(&inputs, &mut self.buf.x[u.at_stabilizer..u.at_stabilizer + model.n_states()]);
            }
            let policy = self.opts.initial_limits;
            let report = &mut self.init_report;
            report.initial_limit_policy = Some(policy);
            if let Some(e) = u.exciter.clone() {
                let inputs = exciter_inputs(&u.out, 0.0, 0.0);
                let xs = &mut self.buf.x[u.at_exciter..];
                let init_with = |p: &ExciterParams, v: &mut Vec<LimitViolation>| {
                    let model = p.model();
                    model.init(init.efd0, &inputs, &mut xs[..model.n_states()], v)
                };
                let widen = |p: ExciterParams, v: &[LimitViolation]| match ModelParams::Exciter(p).with_limits_widened(v) {
                    ModelParams::Exciter(widened) => widened,
                    _ => unreachable!("widening keeps the model"),
                };
                let unit = (u.bus_number, u.id.as_str(), e.model_name());
                let (e, vref) = init_controller(e, init_with, widen, policy, unit, report);
                u.vref = vref;
                u.exciter = Some(e);
                // Fast internal modes the network step cannot integrate: sub-step this exciter.
                let e = u.exciter.as_ref().expect("set above");
                let model = e.model();
                let inputs = exciter_inputs(&u.out, 0.0, u.vref);
                let xe = &self.buf.x[u.at_exciter..u.at_exciter + model.n_states()];
                u.exciter_substeps = substep::exciter_substeps(model, xe, &inputs, self.opts.dt, self.opts.max_exciter_substeps);
                if self.opts.integration == Integration::AdamsBashforth2 {
                    let fast = substep::fast_lags(model, xe, &inputs, self.opts.dt, FAST_LAG_Z);
                    if u.exciter_substeps == 1 && !substep::adams_bashforth_is_adequate(model, xe, &inputs, self.opts.dt, &fast) {
                        u.exciter_substeps = substep::exciter_substeps(model, xe, &inputs, self.opts.dt, self.opts.max_exciter_substeps)
                            .max(2)
                            .min(self.opts.max_exciter_substeps.max(1));
                    }
                    if u.exciter_substeps == 1 {
                        let h = self.opts.dt;
                        for (g, &l) in self.fast_lag_gain[u.at_exciter..u.at_exciter + fast.len()].iter_mut().zip(&fast) {
                            // Exact for a lag with its input held: x += h·(e^{λh} − 1)/(λh)·f.
                            let z = l * h;
                            *g = if l == 0.0 { 0.0 } else { h * (z.exp_m1() / z) };
                        }
                    }
                }
                if u.exciter_substeps > 1 {
                    report.substepped_exciters.push((u.bus_number, u.id.clone(), e.model_name(), u.exciter_substeps));
                }
            }
            if let Some(g) = u.governor.clone() {
                let inputs = GovernorInputs { speed_dev: 0.0, pelec: u.out.pelec, mbase_mva: u.mbase, pref: 0.0, delayed: 0.0 };
                let xs = &mut self.buf.x[u.at_governor..];
                let init_with = |p: &GovernorParams, v: &mut Vec<LimitViolation>| {
                    let model = p.model();
                    model.init(init.pmech0, &inputs, &mut xs[..model.n_states()], v)
                };
                let widen = |p: GovernorParams, v: &[LimitViolation]| match ModelParams::Governor(p).with_limits_widened(v) {
                    ModelParams::Governor(widened) => widened,
                    _ => unreachable!("widening keeps the model"),
                };
                let unit = (u.bus_number, u.id.as_str(), g.model_name());
                let (g, pref) = init_controller(g, init_with, widen, policy, unit, report);
                u.pref = pref;
                u.governor = Some(g);
                // A dead time: its history, filled with the steady value of its input.
                let g = u.governor.as_ref().expect("set above");
                if g.dead_time() > 0.0 {
                    let xg = &self.buf.x[u.at_governor..u.at_governor + u.n_governor];
                    let now = g.delay_input(xg, &GovernorInputs { pref: u.pref, ..inputs });
                    u.delay_now = now;
                    u.dead_time = Some(DeadTime::new(g.dead_time(), self.opts.dt, now));
                }
            }
            // The constants the step derives from the controllers' parameters, from their final
            // values, so that a bound widened above is in them too (IEEET1's regulator limits are).
            u.exciter_consts = u.exciter.as_ref().map_or(ExciterConsts::None, ExciterParams::consts);
            u.governor_consts = u.governor.as_ref().map_or(GovernorConsts::None, GovernorParams::consts);
        }
        self.substepped = (0..self.units.len()).filter(|&k| self.units[k].exciter_substeps > 1).collect();
        self.collect_state_limits();
        self.fast_lags = self.fast_lag_gain.iter().enumerate().filter(|&(_, &g)| g != 0.0).map(|(k, &g)| (k, g)).collect();
        self.fast_lag_start = vec![0.0; self.fast_lags.len()];
        let discrete = |u: &Unit| u.stabilizer.as_ref().is_some_and(|s| s.model().has_discrete_states());
        self.discrete = (0..self.units.len()).filter(|&k| discrete(&self.units[k])).collect();
        let discrete_converter = |u: &Unit| u.renewable.as_ref().is_some_and(|r| r.converter.model().has_discrete_states());
        self.discrete_converters = (0..self.units.len()).filter(|&k| discrete_converter(&self.units[k])).collect();
        self.solver.set_source_buses(&self.source_buses);
        self.rebuild_network()?;
        // The t = 0 network solution must reproduce the power flow.
        let mut v = v0.to_vec();
        let x = std::mem::take(&mut self.buf.x);
        self.compute_norton(&x);
        self.buf.x = x;
        self.solver.solve(&self.norton, &mut v)?;
        // Over the buses in the solution (isolated buses and buses merged by zero-impedance lines
        // have no voltage of their own in it).
        let net = &self.net;
        self.init_report.network_mismatch_pu =
            (0..v.len()).filter(|&i| crate::network::ybus::bus_active(net, i)).map(|i| (v[i] - v0[i]).norm()).fold(0.0, f64::max);
        self.v = v;
        Ok(())
    }
}

/// Initialises a controller (an exciter or a governor) of `unit` (bus, id, model) under the
/// initial-limit policy. `init` runs the model's initialisation with the given parameters,
/// collecting the initial states that lie outside their limits, and returns the controller's
/// reference (Vref, Pref). The violations are reported; under [`InitialLimitPolicy::Widen`] the
/// violated bounds are widened (`widen`, [`ModelParams::with_limits_widened`]) and the controller
/// is initialised again with them, and what still violates is reported as unresolved. Returns
/// the parameters the run uses and the reference.
fn init_controller<P>(
    params: P,
    mut init: impl FnMut(&P, &mut Vec<LimitViolation>) -> f64,
    widen: impl FnOnce(P, &[LimitViolation]) -> P,
    policy: InitialLimitPolicy,
    (bus, id, model): (u32, &str, &'static str),
    report: &mut InitReport,
) -> (P, f64) {
    let mut violations = Vec::new();
    let reference = init(&params, &mut violations);
    if violations.is_empty() {
        return (params, reference);
    }
    let (params, reference) = if policy == InitialLimitPolicy::Widen {
        let widened = widen(params, &violations);
        let mut left = Vec::new();
        let reference = init(&widened, &mut left);
        if !left.is_empty() {
            report.unresolved_violations.push((bus, id.to_string(), model, left));
        }
        (widened, reference)
    } else {
        (params, reference)
    };
    report.limit_violations.push((bus, id.to_string(), model, violations));
    (params, reference)
}

/// Builds a simulation from parsed data: power flow (warm start) then initialisation, without the
/// DYR's cross-check against the RAW (tests and benchmarks of the engine). The CLI and the server
/// load cases through [`crate::case::Case`], which checks and keeps the t = 0 simulation.
pub fn build(net: &Network, dyr: &DyrData, opts: SimOptions) -> Result<Simulation, SimError> {
    let pf = crate::powerflow::solve(net, &PowerFlowOptions::default()).map_err(|e| SimError::PowerFlow(e.to_string()))?;
    Simulation::new(net, dyr, &pf, opts)
}
