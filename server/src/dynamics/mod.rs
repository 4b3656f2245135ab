//! Time-domain (transient-stability) simulation.
//!
//! The step pipeline, top to bottom ([`Simulation::step`]):
//!
//! 1. **changes** due at this time are applied ([`changes`]: events, disturbances, actions —
//!    trips, faults, load changes, set points); an admittance change refactorises the network
//!    matrix, nothing else does;
//! 2. **network solution** against the factorised matrix, machines as Norton sources and
//!    converter-interfaced units (REGCA1, DERA1) as current sources ([`network`]), iterating for
//!    voltage-dependent load currents, and repeated while sources that depend on their terminal
//!    voltage (CSVGN1, the converters) move;
//! 3. **device derivatives**: machine outputs, then stabilizer, exciter and governor outputs, then
//!    every model's derivatives ([`crate::models::interface`]); for a converter unit its terminal
//!    P and Q, then plant control → electrical control → converter;
//! 4. **integrate** at a fixed step with the strategy of [`integrator`] ([`Integration`]), which
//!    also decides how often stages 2–3 run within the step: by default the second-order
//!    Adams–Bashforth formula with one network solution per step, the scheme PSS/E's traces show
//!    (fast exciter lags advanced exactly over the step; at a disturbance the derivative is the
//!    mean of those before and after it), or the explicit trapezoidal (Heun) predictor–corrector
//!    with two network solutions per step; non-windup states are clamped after each update; at
//!    the accepted state, dead times (DEGOV's TD, [`crate::models::blocks::DeadTime`]) store
//!    their input and discrete states (PSS2C's output switch, DERA1's trip timers) are updated;
//! 5. **measure**: divergence checks (non-finite values, |V| outside [0, 2] pu, rotor-angle
//!    separation), then the channels the caller asked for ([`channels`]).
//!
//! All buffers are allocated when the simulation is built (`build.rs`: units, state layout,
//! initialisation); the step loop does not allocate.

mod build;
pub mod changes;
pub mod channels;
pub mod events;
pub mod integrator;
pub mod network;
pub mod substep;

use faer::c64;

use crate::io::dyr::DyrData;
use crate::models::blocks::DeadTime;
use crate::models::exciter::ExciterConsts;
use crate::models::governor::GovernorConsts;
use crate::models::interface::{
    CurrentCommands, ElectricalControlInputs, ExciterInputs, GovernorInputs, LimitViolation, MachineOutputs, NortonSource,
    PlantControlInputs, PlantReferences, StabilizerInputs, StateLimit,
};
use crate::models::machine::MachineConsts;
use crate::models::renewable::{Converter, ElectricalControl, PlantControl, RenewableRole};
use crate::models::stabilizer::StabilizerConsts;
use crate::models::{ExciterParams, GovernorParams, MachineParams, ModelParams, StabilizerParams};
use crate::network::Network;
use crate::powerflow::{PowerFlowOptions, PowerFlowSolution};
use crate::vector::multiversion;
pub use build::build;
use changes::{Change, ChangeError, ChangeQueue};
use events::{Event, EventKind};
use integrator::StepBuffers;
pub use integrator::{Integration, FAST_LAG_Z};
use network::{BusLoadModel, NetworkError, NetworkSolver};

/// How a load component is represented in the dynamic simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum LoadComponent {
    /// Constant admittance (`z`).
    Impedance,
    /// Constant current magnitude and power-factor angle (`i`).
    Current,
    /// Constant power (`p`), converted to constant admittance below 0.7 pu.
    Power,
}

/// The conversion of the RAW's constant-power loads for dynamics (PSS/E's CONL), per component.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct LoadModel {
    pub p: LoadComponent,
    pub q: LoadComponent,
}

impl Default for LoadModel {
    /// The study's convention: P constant current, Q constant admittance.
    fn default() -> Self {
        Self { p: LoadComponent::Current, q: LoadComponent::Impedance }
    }
}

impl LoadModel {
    /// Adds `p + jq` (pu, drawn at voltage magnitude `vm`) to a bus load in this representation,
    /// so that it draws exactly that at `vm` (the CONL conversion, and load-change events).
    pub fn add_power(&self, b: &mut BusLoadModel, p: f64, q: f64, vm: f64) {
        match self.p {
            LoadComponent::Impedance => b.yp += p / (vm * vm),
            LoadComponent::Current => b.ip += p / vm,
            LoadComponent::Power => b.p += p,
        }
        match self.q {
            LoadComponent::Impedance => b.yq += q / (vm * vm),
            LoadComponent::Current => b.iq += q / vm,
            LoadComponent::Power => b.q += q,
        }
    }
}

impl std::str::FromStr for LoadModel {
    type Err = String;
    /// `P,Q` with each of `z`, `i`, `p` (e.g. `i,z`).
    fn from_str(s: &str) -> Result<Self, String> {
        let part = |t: &str| match t.trim().to_ascii_lowercase().as_str() {
            "z" => Ok(LoadComponent::Impedance),
            "i" => Ok(LoadComponent::Current),
            "p" => Ok(LoadComponent::Power),
            other => Err(format!("load model component '{other}': expected z, i or p")),
        };
        let (p, q) = s.split_once(',').ok_or_else(|| format!("load model '{s}': expected P,Q such as i,z"))?;
        Ok(Self { p: part(p)?, q: part(q)? })
    }
}

/// What to do with a controller whose equilibrium state lies outside one of its limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum InitialLimitPolicy {
    /// Move the violated bound out to the initial value (PowerWorld's policy): the case starts
    /// in equilibrium and a no-disturbance run stays flat. The default.
    Widen,
    /// Keep the bound (PSS/E's behaviour): the limiter acts at t = 0+ and the case drifts.
    Keep,
}

/// Options of a dynamic simulation.
#[derive(Debug, Clone)]
pub struct SimOptions {
    /// Integration step, s (default half a cycle at 60 Hz).
    pub dt: f64,
    pub load_model: LoadModel,
    /// Rotor-angle separation between in-service machines beyond which the run has diverged, deg.
    pub angle_limit_deg: f64,
    pub initial_limits: InitialLimitPolicy,
    /// Most sub-steps per network step for an exciter whose own fast modes the step cannot
    /// integrate stably ([`substep`]; default 16). 1 integrates every state with the plain
    /// network-step Heun method.
    pub max_exciter_substeps: usize,
    /// The integration method (default: [`Integration::AdamsBashforth2`], PSS/E's).
    pub integration: Integration,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            dt: 1.0 / 120.0,
            load_model: LoadModel::default(),
            angle_limit_deg: 360.0,
            initial_limits: InitialLimitPolicy::Widen,
            max_exciter_substeps: 16,
            integration: Integration::default(),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("power flow did not converge: {0}")]
    PowerFlow(String),
    /// `reason`: empty when the model is not implemented at all, else ": " and the data it does
    /// not support yet.
    #[error("{dyr}: {model} at bus {bus} id {id}: {model} cannot be simulated yet{reason}")]
    UnsupportedModel { dyr: String, model: &'static str, bus: u32, id: String, reason: String },
    #[error("{dyr}:{line}: {model} at bus {bus} id {id} has no machine model for it to act on")]
    ControllerWithoutMachine { dyr: String, line: usize, model: &'static str, bus: u32, id: String },
    #[error("generator at bus {bus} id {id}: a step-up transformer in the generator record (RT, XT, GTAP) is not supported yet")]
    StepUpTransformer { bus: u32, id: String },
    #[error("unknown {what}: {name}")]
    NotFound { what: &'static str, name: String },
    #[error("network: {0}")]
    Network(#[from] NetworkError),
    #[error("simulation diverged at t = {time:.4} s: {reason}")]
    Diverged { time: f64, reason: String },
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
}

/// One generator in the dynamic simulation: its machine and controls, and their state offsets.
#[derive(Debug, Clone)]
struct Unit {
    gen: usize,
    bus: usize,
    bus_number: u32,
    id: String,
    in_service: bool,
    /// MBASE / SBASE, to take machine currents to the system base.
    scale: f64,
    zsorce: c64,
    /// Source impedance (MBASE) of the Norton equivalent.
    z_source: c64,
    /// Its admittance on MBASE, 1/z_source (what the machine's stator current is computed with).
    y_stator: c64,
    /// Its admittance on the system base, MBASE/SBASE / z_source (the Norton current is E·y).
    y_source: c64,
    /// The machine's source voltage at the state of the last network solution, which the device
    /// pass at the same state reuses.
    source: NortonSource,
    /// None: a generator without a dynamic model, held as a constant voltage behind ZSORCE.
    machine: Option<MachineParams>,
    /// Constants the machine model derives from its parameters, computed once.
    machine_consts: MachineConsts,
    exciter: Option<ExciterParams>,
    /// Constants the exciter model derives from its parameters, computed once.
    exciter_consts: ExciterConsts,
    governor: Option<GovernorParams>,
    /// Constants the governor model derives from its parameters, computed once.
    governor_consts: GovernorConsts,
    /// The history of a governor's dead-time input (DEGOV's TD), sized at build time; None
    /// without a dead time.
    dead_time: Option<DeadTime>,
    /// The dead-time input at the last evaluation (stored into `dead_time` at an accepted step).
    delay_now: f64,
    stabilizer: Option<StabilizerParams>,
    /// Constants the stabilizer model derives from its parameters, computed once.
    stabilizer_consts: StabilizerConsts,
    /// State offsets of each component in the global state vector, and their state counts
    /// (kept here so the step loop need not ask each model).
    at_machine: usize,
    at_exciter: usize,
    at_governor: usize,
    at_stabilizer: usize,
    n_machine: usize,
    n_exciter: usize,
    n_governor: usize,
    n_stabilizer: usize,
    frozen_voltage: c64,
    efd0: f64,
    pmech0: f64,
    vref: f64,
    pref: f64,
    mbase: f64,
    /// Exciter sub-steps per network step (1: integrated with the other states; [`substep`]).
    exciter_substeps: usize,
    /// Exciter inputs of the last evaluation, and those at the start of the present step (sub-
    /// stepped exciters only).
    ex_inputs: ExciterInputs,
    ex_inputs0: ExciterInputs,
    /// Adams–Bashforth: the exciter inputs of the previous network solution, with which the EFD
    /// handed to the machine is computed (PSS/E's calling order); None before the first.
    ex_prev: Option<ExciterInputs>,
    /// Signals of the last evaluation.
    out: MachineOutputs,
    efd: f64,
    pmech: f64,
    vothsg: f64,
    /// A converter-interfaced unit's models (REGCA1 and its controllers), in place of a machine.
    renewable: Option<Box<RenewableUnit>>,
}

/// The models of a converter-interfaced unit ([`crate::models::renewable`]) and their state
/// offsets. In the network the unit is a current source: no source admittance, and the
/// converter's current, which depends on the terminal voltage, is re-evaluated with the network
/// solution until the two agree (as for CSVGN1, [`Simulation::solve_network_at`]).
#[derive(Debug, Clone)]
struct RenewableUnit {
    converter: Converter,
    electrical: Option<ElectricalControl>,
    plant: Option<PlantControl>,
    at_converter: usize,
    n_converter: usize,
    at_electrical: usize,
    n_electrical: usize,
    at_plant: usize,
    n_plant: usize,
    /// Index of the bus the plant controller regulates (REPCA1 IREG; the terminal when 0).
    vreg_bus: usize,
    /// The commands and references of initialisation: what the converter and the electrical
    /// controller receive when the unit has no electrical or no plant controller.
    cmd0: CurrentCommands,
    refs0: PlantReferences,
    /// The converter's injection relaxation ([`ConverterModel::injection_relaxation`]; 0: none)
    /// and the voltage magnitude its current is scaled with at the last network solution.
    relaxation: f64,
    v_eff: f64,
}

impl RenewableUnit {
    fn converter_states(&self) -> std::ops::Range<usize> {
        self.at_converter..self.at_converter + self.n_converter
    }
    fn electrical_states(&self) -> std::ops::Range<usize> {
        self.at_electrical..self.at_electrical + self.n_electrical
    }
    fn plant_states(&self) -> std::ops::Range<usize> {
        self.at_plant..self.at_plant + self.n_plant
    }

    /// The converter's current at state `x` and terminal voltage `v`, pu on MBASE.
    fn current(&self, x: &[f64], v: c64) -> c64 {
        self.converter.model().current(&x[self.converter_states()], v)
    }

    /// The voltage magnitude the injected current is scaled with at terminal voltage `v` (|v|
    /// without relaxation).
    fn effective_voltage(&self, v: c64) -> f64 {
        let vm = v.norm();
        if self.relaxation == 0.0 {
            vm
        } else {
            self.v_eff + self.relaxation * (vm - self.v_eff)
        }
    }

    /// The current injected into the network at state `x` and terminal voltage `v`, pu on MBASE:
    /// the converter's current, scaled by V_eff/|V| where the injection relaxes.
    fn injected(&self, x: &[f64], v: c64) -> c64 {
        let i = self.current(x, v);
        let vm = v.norm();
        if self.relaxation == 0.0 || vm < 1e-9 {
            i
        } else {
            i * (self.effective_voltage(v) / vm)
        }
    }

    /// Terminal quantities at voltage `v`, then plant control → electrical control → converter
    /// derivatives into `dx`.
    fn evaluate(&self, x: &[f64], v: c64, vreg: c64, omega0: f64, dx: &mut [f64]) -> MachineOutputs {
        let i = self.injected(x, v);
        let s = v * i.conj();
        let out = MachineOutputs { v, eterm: v.norm(), i, pelec: s.re, qelec: s.im, angle: v.arg(), ..Default::default() };
        let refs = match &self.plant {
            Some(p) => {
                let r = self.plant_states();
                let inputs = PlantControlInputs { vreg, i, p: s.re, q: s.im, omega0 };
                p.model().references_and_derivatives(&x[r.clone()], &inputs, &mut dx[r])
            }
            None => self.refs0,
        };
        let cmd = match &self.electrical {
            Some(e) => {
                let r = self.electrical_states();
                let inputs = ElectricalControlInputs { vt: out.eterm, pelec: s.re, qelec: s.im, pref: refs.pref, qext: refs.qext };
                e.model().commands_and_derivatives(&x[r.clone()], &inputs, &mut dx[r])
            }
            None => self.cmd0,
        };
        let r = self.converter_states();
        self.converter.model().derivatives(&x[r.clone()], v, &cmd, omega0, &mut dx[r]);
        out
    }

    fn enforce_limits(&self, x: &mut [f64]) {
        self.converter.model().enforce_limits(&mut x[self.converter_states()]);
        if let Some(e) = &self.electrical {
            e.model().enforce_limits(&mut x[self.electrical_states()]);
        }
        if let Some(p) = &self.plant {
            p.model().enforce_limits(&mut x[self.plant_states()]);
        }
    }
}

/// What debug builds put in the derivative vector before a device pass, to catch a model that
/// leaves a derivative unwritten (a NaN with a payload no arithmetic produces).
#[cfg(debug_assertions)]
const UNWRITTEN_DERIVATIVE: f64 = f64::from_bits(0x7ff8_dead_beef_0001);

impl Unit {
    /// Zeroes the derivatives of every state of this unit (one that is not evaluated).
    fn zero_derivatives(&self, dx: &mut [f64]) {
        for r in [self.machine_states(), self.exciter_states(), self.governor_states(), self.stabilizer_states()] {
            dx[r].iter_mut().for_each(|d| *d = 0.0);
        }
        if let Some(r) = &self.renewable {
            for range in [r.converter_states(), r.electrical_states(), r.plant_states()] {
                dx[range].iter_mut().for_each(|d| *d = 0.0);
            }
        }
    }

    /// Asks for the cache lines the device pass reads of this unit, a unit ahead of it: a unit
    /// is a couple of kilobytes, of which the pass reads a few hundred bytes spread over it (the
    /// models' parameters and constants, the source, the signals), too sparse for the
    /// hardware's stream prefetchers, and the network solution between two passes has evicted
    /// them.
    #[inline]
    fn prefetch_for_devices(&self) {
        prefetch_lines([
            std::ptr::from_ref(&self.source).cast(),
            std::ptr::from_ref(&self.out).cast(),
            std::ptr::from_ref(&self.machine).cast(),
            std::ptr::from_ref(&self.machine_consts).cast(),
            std::ptr::from_ref(&self.exciter).cast(),
            std::ptr::from_ref(&self.exciter_consts).cast(),
            std::ptr::from_ref(&self.governor).cast(),
            std::ptr::from_ref(&self.governor_consts).cast(),
            std::ptr::from_ref(&self.stabilizer).cast(),
            std::ptr::from_ref(&self.stabilizer_consts).cast(),
        ]);
    }

    /// The same for the Norton-source pass (the machine and the source it writes).
    #[inline]
    fn prefetch_for_norton(&self) {
        prefetch_lines([
            std::ptr::from_ref(&self.machine).cast(),
            std::ptr::from_ref(&self.machine_consts).cast(),
            std::ptr::from_ref(&self.source).cast(),
        ]);
    }

    fn machine_states(&self) -> std::ops::Range<usize> {
        self.at_machine..self.at_machine + self.n_machine
    }
    fn exciter_states(&self) -> std::ops::Range<usize> {
        self.at_exciter..self.at_exciter + self.n_exciter
    }
    fn governor_states(&self) -> std::ops::Range<usize> {
        self.at_governor..self.at_governor + self.n_governor
    }
    fn stabilizer_states(&self) -> std::ops::Range<usize> {
        self.at_stabilizer..self.at_stabilizer + self.n_stabilizer
    }
}

/// What initialisation found (PSS/E's "initial condition suspect" report and more).
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct InitReport {
    /// Largest |ΔV| between the t = 0 network solution and the power flow, pu.
    pub network_mismatch_pu: f64,
    /// (bus, id, model, violations): initial states outside their limits, with the policy of
    /// [`SimOptions::initial_limits`] applied to each.
    pub limit_violations: Vec<(u32, String, &'static str, Vec<LimitViolation>)>,
    /// The policy that was applied, and the violations it could not remove (bounds that do not
    /// come from a parameter); those units may drift.
    pub initial_limit_policy: Option<InitialLimitPolicy>,
    pub unresolved_violations: Vec<(u32, String, &'static str, Vec<LimitViolation>)>,
    /// In-service generators without a machine model, held as constant sources behind ZSORCE.
    pub unmodelled_generators: Vec<(u32, String)>,
    /// Machines whose ZSORCE reactance differs from the model's X'' (the model's value is used).
    pub zsorce_mismatches: Vec<(u32, String, f64, f64)>,
    /// (bus, id, model, sub-steps): exciters integrated with several sub-steps per network step
    /// because of fast internal modes ([`substep`], [`SimOptions::max_exciter_substeps`]).
    pub substepped_exciters: Vec<(u32, String, &'static str, usize)>,
}

/// A running simulation. Cloning forks it: the copy continues independently from the same
/// state (the server keeps warmed-up simulations to fork on Reset).
#[derive(Clone)]
pub struct Simulation {
    net: Network,
    opts: SimOptions,
    units: Vec<Unit>,
    loads: Vec<BusLoadModel>,
    /// Extra bus shunts: machine source admittances and faults, pu.
    source_shunt: Vec<c64>,
    fault_shunt: Vec<c64>,
    shunt_total: Vec<c64>,
    solver: NetworkSolver,
    omega0: f64,
    time: f64,
    step_count: u64,
    /// Events, disturbances and actions still to apply.
    changes: ChangeQueue,
    /// The states and the integration's work vectors ([`integrator`]).
    buf: StepBuffers,
    /// Units whose exciter is sub-stepped.
    substepped: Vec<usize>,
    /// Units whose stabilizer has discrete states (PSS2C's output switch), updated at each
    /// accepted step.
    discrete: Vec<usize>,
    /// Converter units whose converter model has discrete states (DERA1's trip timers and
    /// latches), updated at each accepted step.
    discrete_converters: Vec<usize>,
    v: Vec<c64>,
    norton: Vec<c64>,
    /// The buses with a unit's source on them: the entries of `norton` that are ever written
    /// (the others stay zero).
    source_buses: Vec<usize>,
    /// The units in the case's order of generators (`units` is grouped by model combination,
    /// [`Self::new`]): what lists them to callers follows it.
    case_order: Vec<usize>,
    pub init_report: InitReport,
    diverged: Option<(f64, String)>,
    /// `buf.f0` holds the derivatives (and the unit signals the algebraic values) at `buf.x`.
    f0_valid: bool,
    /// Voltages at the previous accepted step, for extrapolating the next network solution's
    /// starting point; invalid after an event (voltages jump there).
    v_previous: Vec<c64>,
    v_previous_valid: bool,
    /// A unit's source depends on its terminal voltage (CSVGN1): the network solution is
    /// repeated with the sources re-evaluated ([`Self::solve_network_at`]).
    voltage_dependent_sources: bool,
    /// The voltages of the previous repetition (only with `voltage_dependent_sources`).
    v_iterate: Vec<c64>,
    /// Time of the evaluation in progress after the newest accepted step, s: 0 at `time`, the
    /// step h at the predicted and the corrected state. Dead times read their history with it.
    stage_offset: f64,
    /// Adams–Bashforth: `buf.f_hist` holds the derivatives at the previous step.
    f_hist_valid: bool,
    /// Adams–Bashforth: `buf.f_pre` holds the derivatives before the disturbances at the
    /// present instant (their mean with those after is the derivative of the step).
    disturbed: bool,
    /// Adams–Bashforth: for each exciter state advanced exactly (a fast lag, [`FAST_LAG_Z`]) its
    /// gain over the step with the input held, h·(e^{λh} − 1)/(λh) for its Jacobian diagonal λ,
    /// computed once here (the step is fixed); 0 for every other state.
    fast_lag_gain: Vec<f64>,
    /// The states with a nonzero `fast_lag_gain`, with it (the update advances them apart), and
    /// their values at the start of the step.
    fast_lags: Vec<(usize, f64)>,
    fast_lag_start: Vec<f64>,
    /// The non-windup limits of the in-service units' models that declare them as bounds on
    /// single states ([`crate::models::interface::DynamicModel::state_limits`]), with the states' indices in the state
    /// vector: one pass clamps them all ([`Self::enforce_limits`]).
    state_limits: Vec<StateLimit>,
    /// The in-service units with a model that does not declare them (or a converter): their
    /// models' `enforce_limits` are called.
    limits_by_model: Vec<usize>,
}

/// Asks the processor to bring the cache lines at `lines` in (a hint: no effect elsewhere).
#[inline]
fn prefetch_lines<const N: usize>(lines: [*const u8; N]) {
    #[cfg(target_arch = "x86_64")]
    for p in lines {
        // SAFETY: a prefetch never faults, whatever the address; it reads nothing.
        unsafe { std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(p.cast()) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = lines;
}

/// Most repetitions of the network solution for voltage-dependent sources, and the largest
/// voltage change (pu) at which they stop.
const VOLTAGE_SOURCE_ITERATIONS: usize = 20;
const VOLTAGE_SOURCE_TOLERANCE_PU: f64 = 1e-11;

impl Simulation {
    /// Refactorises the network matrix after an admittance change.
    fn rebuild_network(&mut self) -> Result<(), SimError> {
        let zero = c64::new(0.0, 0.0);
        for u in self.units.iter_mut() {
            if let Some(r) = &u.renewable {
                // A converter's current as a Norton equivalent, I/V at the present state and
                // voltage (its magnitude follows the converter's states, its angle the terminal
                // voltage, like a constant-current load's): in the matrix, and the same admittance
                // times the voltage estimate added back to its injection (`compute_norton`), so
                // the solution is unchanged and the voltage-source iterations only correct what
                // the admittance misses.
                let v = self.v[u.bus];
                u.y_source = if v.norm_sqr() > 1e-6 { -(r.current(&self.buf.x, v) * u.scale) / v } else { zero };
            }
        }
        self.source_shunt.iter_mut().for_each(|y| *y = zero);
        for u in self.units.iter().filter(|u| u.in_service) {
            self.source_shunt[u.bus] += u.y_source;
        }
        for i in 0..self.shunt_total.len() {
            self.shunt_total[i] = self.source_shunt[i] + self.fault_shunt[i];
        }
        self.solver.refactor(&self.net, &self.shunt_total, &self.loads, &self.v)?;
        Ok(())
    }

    fn compute_norton(&mut self, x: &[f64]) {
        let zero = c64::new(0.0, 0.0);
        // Only the buses with a source on them (the generator buses): every
        // other entry is zero from the start and never written.
        for &b in &self.source_buses {
            self.norton[b] = zero;
        }
        for k in 0..self.units.len() {
            if let Some(next) = self.units.get(k + 1) {
                next.prefetch_for_norton();
            }
            let u = &mut self.units[k];
            if !u.in_service {
                continue;
            }
            if let Some(r) = &u.renewable {
                // A current source (REGCA1), at the latest voltage estimate, less its Norton
                // admittance's share (`rebuild_network`).
                let v = self.v[u.bus];
                self.norton[u.bus] += r.injected(x, v) * u.scale + u.y_source * v;
                continue;
            }
            let e = match &u.machine {
                Some(m) => {
                    u.source = m.norton_source_with(&u.machine_consts, u.zsorce, &x[u.machine_states()], self.v[u.bus]);
                    u.source.e
                }
                None => u.frozen_voltage,
            };
            self.norton[u.bus] += e * u.y_source;
        }
    }

    /// Evaluates the derivatives at state `x` into `dx`: network solution, then the devices.
    fn derivatives(&mut self, x: &[f64], dx: &mut [f64]) -> Result<(), SimError> {
        self.solve_network_at(x)?;
        self.device_pass(x, dx);
        Ok(())
    }

    /// Stage 2 of the pipeline: the network solution for the machine states in `x`.
    fn solve_network_at(&mut self, x: &[f64]) -> Result<(), SimError> {
        self.compute_norton(x);
        self.solver.solve(&self.norton, &mut self.v)?;
        if self.voltage_dependent_sources {
            // Sources that depend on their terminal voltage (CSVGN1) were evaluated at the
            // estimate the solution started from: repeat with the new voltages until they agree.
            for _ in 0..VOLTAGE_SOURCE_ITERATIONS {
                self.v_iterate.copy_from_slice(&self.v);
                self.compute_norton(x);
                self.solver.solve(&self.norton, &mut self.v)?;
                let change = self.v.iter().zip(&self.v_iterate).map(|(a, b)| (a - b).norm_sqr()).fold(0.0, f64::max);
                if change < VOLTAGE_SOURCE_TOLERANCE_PU * VOLTAGE_SOURCE_TOLERANCE_PU {
                    break;
                }
            }
        }
        Ok(())
    }

    /// Starts the next network solution from the voltages extrapolated one step ahead of the
    /// last two accepted steps (the load-current iterations then start much closer to the
    /// solution); after a change (voltages jump there) from the present ones.
    fn extrapolate_voltages(&mut self) {
        if self.v_previous_valid {
            extrapolate(&mut self.v, &mut self.v_previous);
        } else {
            self.v_previous.copy_from_slice(&self.v);
            self.v_previous_valid = true;
        }
    }

    /// Re-solves the network at the present state (what each integration stage starts with);
    /// exposed for the per-stage benchmarks. At an accepted state the voltages do not change.
    pub fn solve_network(&mut self) -> Result<(), SimError> {
        let x = std::mem::take(&mut self.buf.x);
        let r = self.solve_network_at(&x);
        self.buf.x = x;
        r
    }

    /// Evaluates every device at the present state and network solution, into the derivative
    /// buffer (the second half of each integration stage); exposed for the per-stage benchmarks.
    pub fn evaluate_devices(&mut self) {
        let x = std::mem::take(&mut self.buf.x);
        let mut f = std::mem::take(&mut self.buf.f1);
        self.device_pass(&x, &mut f);
        self.buf.x = x;
        self.buf.f1 = f;
    }

    /// Stage 3 of the pipeline: machine outputs at the network solution, then stabilizer,
    /// exciter and governor outputs, then every model's derivatives into `dx`.
    fn device_pass(&mut self, x: &[f64], dx: &mut [f64]) {
        // Every model writes each of its states' derivatives (the models' contract; debug builds
        // check it with a sentinel), so only the states of units that are not evaluated are
        // zeroed here, not the whole vector.
        #[cfg(debug_assertions)]
        dx.fill(UNWRITTEN_DERIVATIVE);
        // The family enums' methods dispatch statically (the models were checked at build).
        let stage_offset = self.stage_offset;
        let lagged_outputs = self.opts.integration == Integration::AdamsBashforth2;
        for k in 0..self.units.len() {
            if let Some(next) = self.units.get(k + 1) {
                next.prefetch_for_devices();
            }
            let u = &mut self.units[k];
            if let Some(r) = u.renewable.as_deref_mut() {
                if u.in_service {
                    let v = self.v[u.bus];
                    u.out = r.evaluate(x, v, self.v[r.vreg_bus], self.omega0, dx);
                    // A relaxing injection moves on at each network solution.
                    r.v_eff = r.effective_voltage(v);
                } else {
                    u.zero_derivatives(dx);
                }
                continue;
            }
            let Some(machine) = &u.machine else {
                u.zero_derivatives(dx);
                continue;
            };
            if !u.in_service {
                u.zero_derivatives(dx);
                continue;
            }
            let rm = u.machine_states();
            // `u.source` is from the network solution at this same `x` (see `derivatives`).
            u.out = machine.outputs_at_with(&u.machine_consts, u.zsorce, u.y_stator, &u.source, &x[rm.clone()], self.v[u.bus]);
            // Stabilizer, then exciter, then governor (docs/models.md#evaluation-order).
            u.vothsg = 0.0;
            if let Some(s) = &u.stabilizer {
                let r = u.stabilizer_states();
                let inputs = stabilizer_inputs(&u.out, u.pmech);
                u.vothsg = s.output_and_derivatives_with(&u.stabilizer_consts, &x[r.clone()], &inputs, &mut dx[r]);
            }
            u.efd = u.efd0;
            if let Some(e) = &u.exciter {
                let r = u.exciter_states();
                let inputs = exciter_inputs(&u.out, u.vothsg, u.vref);
                if u.exciter_substeps > 1 {
                    // Kept only where the sub-stepping reads them (a store into every unit
                    // costs a cache line each).
                    u.ex_inputs = inputs;
                }
                // PSS/E computes a controller's output from its states before the network
                // solution of the step: under Adams–Bashforth EFD sees the terminal quantities of
                // the previous one (an EFD ceiling proportional to ETERM, SEXS's TE = 0
                // feed-through), the derivatives the present ones.
                u.efd = match u.ex_prev.filter(|_| lagged_outputs) {
                    Some(prev) => {
                        let lagged = ExciterInputs { vref: inputs.vref, vothsg: inputs.vothsg, ..prev };
                        e.efd_lagged_and_derivatives_with(&u.exciter_consts, &x[r.clone()], &inputs, &lagged, &mut dx[r])
                    }
                    None => e.efd_and_derivatives_with(&u.exciter_consts, &x[r.clone()], &inputs, &mut dx[r]),
                };
                if lagged_outputs {
                    u.ex_prev = Some(inputs);
                }
            }
            u.pmech = u.pmech0;
            if let Some(g) = &u.governor {
                let r = u.governor_states();
                let mut inputs =
                    GovernorInputs { speed_dev: u.out.speed_dev, pelec: u.out.pelec, mbase_mva: u.mbase, pref: u.pref, delayed: 0.0 };
                if let Some(d) = &u.dead_time {
                    u.delay_now = g.delay_input(&x[r.clone()], &inputs);
                    inputs.delayed = d.read(stage_offset, u.delay_now);
                }
                u.pmech = g.pmech_and_derivatives_with(&u.governor_consts, &x[r.clone()], &inputs, &mut dx[r]);
            }
            machine.derivatives_with(&u.machine_consts, &x[rm.clone()], &u.out, u.efd, u.pmech, self.omega0, &mut dx[rm]);
        }
        #[cfg(debug_assertions)]
        if let Some(k) = dx.iter().position(|d| d.to_bits() == UNWRITTEN_DERIVATIVE.to_bits()) {
            let u = self.units.iter().find(|u| {
                [u.machine_states(), u.exciter_states(), u.governor_states(), u.stabilizer_states()].iter().any(|r| r.contains(&k))
            });
            panic!("a model left the derivative of state {k} unwritten (unit {:?})", u.map(|u| (u.bus_number, &u.id)));
        }
    }

    /// Clamps the states behind non-windup limits (after each integration stage): the declared
    /// bounds in one pass, then the units whose models clamp in their own way.
    fn enforce_limits(&self, x: &mut [f64]) {
        for l in &self.state_limits {
            x[l.state] = l.clamp(x[l.state]);
        }
        for u in self.limits_by_model.iter().map(|&k| &self.units[k]) {
            if let Some(r) = &u.renewable {
                r.enforce_limits(x);
            }
            if let Some(m) = &u.machine {
                m.enforce_limits(&mut x[u.machine_states()]);
            }
            if let Some(e) = &u.exciter {
                e.enforce_limits(&mut x[u.exciter_states()]);
            }
            if let Some(g) = &u.governor {
                g.enforce_limits(&mut x[u.governor_states()]);
            }
            if let Some(s) = &u.stabilizer {
                s.enforce_limits(&mut x[u.stabilizer_states()]);
            }
        }
    }

    /// Sorts the in-service units' limits into [`Self::state_limits`] and
    /// [`Self::limits_by_model`] (at build, and when a unit leaves service).
    fn collect_state_limits(&mut self) {
        self.state_limits.clear();
        self.limits_by_model.clear();
        for (k, u) in self.units.iter().enumerate().filter(|(_, u)| u.in_service) {
            let parts = [
                u.machine.as_ref().map(|m| (m.model().state_limits(), u.at_machine)),
                u.exciter.as_ref().map(|e| (e.model().state_limits(), u.at_exciter)),
                u.governor.as_ref().map(|g| (g.model().state_limits(), u.at_governor)),
                u.stabilizer.as_ref().map(|s| (s.model().state_limits(), u.at_stabilizer)),
            ];
            if u.renewable.is_some() || parts.iter().flatten().any(|(limits, _)| limits.is_none()) {
                self.limits_by_model.push(k);
                continue;
            }
            for (limits, at) in parts.iter().flatten() {
                let limits = limits.as_ref().expect("checked above");
                self.state_limits.extend(limits.iter().map(|l| StateLimit { state: at + l.state, ..*l }));
            }
        }
    }

    /// Queues events ([`changes`]: kept in time order, events of one time in the order given);
    /// past events apply at the next step.
    pub fn schedule(&mut self, events: &[Event]) {
        self.changes.schedule(events);
    }

    /// Queues a change at `time` (s), after the changes already queued for that time; one at
    /// [`Self::time`] (an agent's action) applies at the start of the next step, or at the next
    /// [`Self::apply_due_changes`].
    pub fn queue_change(&mut self, time: f64, change: Change) {
        self.changes.push(time, change);
    }

    /// The changes not applied yet, in the order they will apply.
    pub fn pending_changes(&self) -> &[changes::TimedChange] {
        self.changes.pending()
    }

    /// Drops every change not applied yet.
    pub fn clear_pending_changes(&mut self) {
        self.changes.clear();
    }

    /// Stage 1 of the pipeline: applies the queued changes due at the present time, in order
    /// (what [`Self::step`] does first). A change that fails is dropped from the queue and
    /// returned with its error; the changes after it stay queued.
    pub fn apply_due_changes(&mut self) -> Result<(), ChangeError> {
        if !self.changes.has_due(self.time) {
            return Ok(());
        }
        // The queue is taken out while its changes apply to the simulation (no copy of a change).
        let mut queue = std::mem::take(&mut self.changes);
        let mut result = Ok(());
        while let Some(c) = queue.pop_due(self.time) {
            if let Err(source) = self.apply_change(&c.change) {
                result = Err(ChangeError { time: self.time, change: c.change.clone(), source });
                break;
            }
        }
        self.changes = queue;
        result
    }

    /// Applies one change now.
    pub fn apply_change(&mut self, change: &Change) -> Result<(), SimError> {
        match change {
            Change::Event(kind) => self.apply(kind),
            Change::SetVref { unit, value } => self.set_vref(*unit, *value),
        }
    }

    /// Applies one event now.
    pub fn apply(&mut self, kind: &EventKind) -> Result<(), SimError> {
        self.mark_disturbance();
        let sbase = self.net.sbase_mva;
        let mut refactor = false;
        match kind {
            EventKind::TripBranch { from_bus, to_bus, circuit } => {
                let ckt = crate::network::normalize_id(circuit);
                let same = |a: u32, b: u32| (a == *from_bus && b == *to_bus) || (a == *to_bus && b == *from_bus);
                let mut found = false;
                for l in self.net.lines.iter_mut().filter(|l| same(l.from_bus, l.to_bus) && l.circuit == ckt) {
                    l.in_service = false;
                    found = true;
                }
                for t in self.net.transformers.iter_mut().filter(|t| same(t.w1.bus, t.w2.bus) && t.circuit == ckt) {
                    t.in_service = false;
                    found = true;
                }
                if !found {
                    return Err(SimError::NotFound { what: "branch", name: format!("{from_bus}-{to_bus} circuit {circuit}") });
                }
                refactor = true;
            }
            EventKind::TripGenerator { bus, id } => {
                let u = self.unit_index(*bus, id)?;
                self.units[u].in_service = false;
                self.collect_state_limits();
                refactor = true;
            }
            EventKind::BusFault { bus, r, x } => {
                let i = self.bus_index(*bus)?;
                let z = c64::new(*r, x.max(1e-6).max(if *r == 0.0 { 1e-6 } else { 0.0 }));
                self.fault_shunt[i] = c64::new(1.0, 0.0) / z;
                refactor = true;
            }
            EventKind::ClearFault { bus } => {
                let i = self.bus_index(*bus)?;
                self.fault_shunt[i] = c64::new(0.0, 0.0);
                refactor = true;
            }
            EventKind::ChangeLoad { bus, id, delta_p_mw, delta_q_mvar } => {
                let i = self.bus_index(*bus)?;
                if let Some(id) = id {
                    let id = crate::network::normalize_id(id);
                    if !self.net.loads.iter().any(|l| l.bus == *bus && l.id == id) {
                        return Err(SimError::NotFound { what: "load", name: format!("bus {bus} id {id}") });
                    }
                }
                let vm = self.v[i].norm().max(1e-3);
                let (dp, dq) = (delta_p_mw / sbase, delta_q_mvar / sbase);
                self.opts.load_model.add_power(&mut self.loads[i], dp, dq, vm);
                refactor = true;
            }
            EventKind::SetVref { bus, id, value } => {
                let unit = self.unit_id(*bus, id)?;
                self.set_vref(unit, *value)?;
            }
            EventKind::SetPref { bus, id, value } => {
                let u = self.unit_index(*bus, id)?;
                if self.units[u].governor.is_none() {
                    return Err(SimError::NotFound { what: "governor", name: format!("bus {bus} id {id}") });
                }
                self.units[u].pref = *value;
            }
        }
        self.v_previous_valid = false;
        if refactor {
            self.rebuild_network()?;
            // Algebraic variables jump at the event; states do not.
            let x = std::mem::take(&mut self.buf.x);
            let mut f = std::mem::take(&mut self.buf.f0);
            let r = self.derivatives(&x, &mut f);
            self.buf.x = x;
            self.buf.f0 = f;
            r?;
            self.f0_valid = true;
        } else {
            self.f0_valid = false;
        }
        Ok(())
    }

    fn bus_index(&self, bus: u32) -> Result<usize, SimError> {
        self.net.bus_index(bus).ok_or_else(|| SimError::NotFound { what: "bus", name: bus.to_string() })
    }

    /// The handle of the generator at (bus, id), resolved once (a search over the units) so that
    /// what reads or sets a generator every step (channels, observations, actions) indexes it.
    pub fn unit_id(&self, bus: u32, id: &str) -> Result<UnitId, SimError> {
        self.unit_index(bus, id).map(UnitId)
    }

    /// Every generator's handle with its (bus, id), in the case's order.
    pub fn unit_ids(&self) -> impl Iterator<Item = (UnitId, u32, &str)> {
        self.case_order.iter().map(|&k| (UnitId(k), self.units[k].bus_number, self.units[k].id.as_str()))
    }

    /// Sets the exciter voltage reference of a generator now, absolute pu: what a queued
    /// [`Change::SetVref`] (an agent's action) or [`EventKind::SetVref`] does when it applies.
    pub fn set_vref(&mut self, unit: UnitId, value: f64) -> Result<(), SimError> {
        self.check_exciter(unit)?;
        self.units[unit.0].vref = value;
        self.mark_disturbance();
        // As after any change: the step starts from a fresh network solution and derivatives.
        self.v_previous_valid = false;
        self.f0_valid = false;
        Ok(())
    }

    /// Whether a generator has an exciter (a Vref to set): the error [`Self::set_vref`] gives if not.
    pub fn check_exciter(&self, unit: UnitId) -> Result<(), SimError> {
        let u = &self.units[unit.0];
        if u.exciter.is_none() {
            return Err(SimError::NotFound { what: "exciter", name: format!("bus {} id {}", u.bus_number, u.id) });
        }
        Ok(())
    }

    /// Sets the rotor-angle separation at which the run has diverged, deg (a copy of a template
    /// for options that differ only in it: the limit is read by the divergence check only).
    pub(crate) fn set_angle_limit_deg(&mut self, limit: f64) {
        self.opts.angle_limit_deg = limit;
    }

    /// The options the simulation was built with.
    pub fn options(&self) -> &SimOptions {
        &self.opts
    }

    fn unit_index(&self, bus: u32, id: &str) -> Result<usize, SimError> {
        let id = crate::network::normalize_id(id);
        self.units
            .iter()
            .position(|u| u.bus_number == bus && u.id == id)
            .ok_or_else(|| SimError::NotFound { what: "generator", name: format!("bus {bus} id {id}") })
    }

    /// Advances one integration step: the pipeline of the module documentation, stage by stage.
    pub fn step(&mut self) -> Result<(), SimError> {
        if let Some((time, reason)) = &self.diverged {
            return Err(SimError::Diverged { time: *time, reason: reason.clone() });
        }
        let h = self.opts.dt;
        // 1. Changes due now (events, disturbances, actions).
        self.apply_due_changes().map_err(|e| e.source)?;
        // 2–4. Network solution → device derivatives → integration, as often and in the order
        // the integration method needs them ([`integrator`]), over the state buffers, which are
        // taken out of the simulation for the step so that the stages borrow them beside it.
        let mut buf = std::mem::take(&mut self.buf);
        let result = self.integrate(&mut buf, h);
        self.buf = buf;
        // 5. The clock; a failed stage or a divergence check ends the run.
        self.finish_step(h, result)
    }

    /// Before a disturbance at the present instant (an event, a set-point change): keeps the
    /// derivatives before it, whose mean with those after it the next Adams–Bashforth step uses.
    fn mark_disturbance(&mut self) {
        if self.opts.integration == Integration::AdamsBashforth2 && !self.disturbed && self.f0_valid {
            self.buf.f_pre.copy_from_slice(&self.buf.f0);
            self.disturbed = true;
        }
    }

    /// The end of every integration step, whatever the scheme: the clock advances, and a failed
    /// stage or a divergence check ends the simulation (the error is kept for later calls).
    fn finish_step(&mut self, h: f64, result: Result<(), SimError>) -> Result<(), SimError> {
        self.time += h;
        self.step_count += 1;
        if let Err(e) = result {
            let reason = e.to_string();
            self.diverged = Some((self.time, reason.clone()));
            return Err(SimError::Diverged { time: self.time, reason });
        }
        // Divergence checks.
        if let Some(reason) = self.check_divergence() {
            self.diverged = Some((self.time, reason.clone()));
            return Err(SimError::Diverged { time: self.time, reason });
        }
        Ok(())
    }

    /// At an accepted state `x` with its derivatives `f0` just evaluated: dead times store their
    /// input, discrete states (PSS2C's output switch, DERA1's trip timers) follow the state, and
    /// when one switches the outputs jump and `f0` is evaluated again.
    fn accept(&mut self, x: &mut [f64], f0: &mut [f64], h: f64) -> Result<(), SimError> {
        // Dead times store their input at the accepted state (no allocation: fixed buffers).
        for u in self.units.iter_mut() {
            if let Some(d) = &mut u.dead_time {
                d.push(u.delay_now);
            }
        }
        self.stage_offset = 0.0; // the newest history sample is now at the accepted state
        let mut switched = false;
        for &k in &self.discrete {
            let u = &self.units[k];
            if let (true, Some(s)) = (u.in_service, &u.stabilizer) {
                let model = s.model();
                switched |= model.update_discrete(&mut x[u.stabilizer_states()], &stabilizer_inputs(&u.out, u.pmech));
            }
        }
        // Discrete converter states (DERA1's trip timers) likewise, at the terminal voltage of
        // the evaluation just made.
        for &k in &self.discrete_converters {
            let u = &self.units[k];
            if let (true, Some(r)) = (u.in_service, &u.renewable) {
                let model = r.converter.model();
                switched |= model.update_discrete(&mut x[r.converter_states()], u.out.v, self.omega0, h);
            }
        }
        if switched {
            self.derivatives(x, f0)?;
        }
        Ok(())
    }

    fn check_divergence(&self) -> Option<String> {
        // Branch-free scans first (they run every step); the offending entry is looked for only
        // when a scan fails.
        if any_non_finite(&self.buf.x) {
            let k = self.buf.x.iter().position(|v| !v.is_finite()).unwrap_or(0);
            return Some(format!("state {k} is not finite"));
        }
        if any_magnitude_above(&self.v, 2.0) {
            for (i, v) in self.v.iter().enumerate() {
                let vm2 = v.norm_sqr();
                if !vm2.is_finite() || vm2 > 4.0 {
                    return Some(format!("voltage at bus {} is {:.3} pu (outside [0, 2])", self.net.buses[i].number, vm2.sqrt()));
                }
            }
        }
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for u in self.units.iter().filter(|u| u.in_service && u.machine.is_some()) {
            lo = lo.min(u.out.angle);
            hi = hi.max(u.out.angle);
        }
        if hi - lo > self.opts.angle_limit_deg.to_radians() {
            return Some(format!("rotor-angle separation {:.0}° exceeds {:.0}°", (hi - lo).to_degrees(), self.opts.angle_limit_deg));
        }
        None
    }

    /// Simulates until `t_end` (s).
    pub fn run_until(&mut self, t_end: f64, mut on_step: impl FnMut(&Simulation)) -> Result<(), SimError> {
        while self.time < t_end - 0.5 * self.opts.dt {
            self.step()?;
            on_step(self);
        }
        Ok(())
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn network(&self) -> &Network {
        &self.net
    }

    /// Bus voltage phasors (pu) in `Network::buses` order.
    pub fn bus_voltages(&self) -> &[c64] {
        &self.v
    }

    /// Bytes this simulation holds on the heap (an estimate: the capacities of its vectors and
    /// strings — network copy, units, state and work vectors, admittance matrix and its factors,
    /// queued changes, initialisation report).
    pub fn heap_bytes(&self) -> usize {
        use crate::heap::{vec_bytes, vec_bytes_with};
        let r = &self.init_report;
        let violations =
            |v: &Vec<(u32, String, &'static str, Vec<LimitViolation>)>| vec_bytes_with(v, |(_, id, _, l)| id.capacity() + vec_bytes(l));
        let report = violations(&r.limit_violations)
            + violations(&r.unresolved_violations)
            + vec_bytes_with(&r.unmodelled_generators, |(_, id)| id.capacity())
            + vec_bytes_with(&r.zsorce_mismatches, |(_, id, _, _)| id.capacity())
            + vec_bytes_with(&r.substepped_exciters, |(_, id, _, _)| id.capacity());
        self.net.heap_bytes()
            + vec_bytes_with(&self.units, |u| u.id.capacity() + u.dead_time.as_ref().map_or(0, DeadTime::heap_bytes))
            + vec_bytes(&self.loads)
            + vec_bytes(&self.source_shunt)
            + vec_bytes(&self.fault_shunt)
            + vec_bytes(&self.shunt_total)
            + self.solver.heap_bytes()
            + self.changes.heap_bytes()
            + self.buf.heap_bytes()
            + vec_bytes(&self.fast_lag_gain)
            + vec_bytes(&self.fast_lags)
            + vec_bytes(&self.fast_lag_start)
            + vec_bytes(&self.source_buses)
            + vec_bytes(&self.case_order)
            + vec_bytes(&self.substepped)
            + vec_bytes(&self.discrete)
            + vec_bytes(&self.discrete_converters)
            + [&self.v, &self.norton, &self.v_previous].into_iter().map(vec_bytes).sum::<usize>()
            + report
            + self.diverged.as_ref().map_or(0, |(_, m)| m.capacity())
    }

    /// Counters so far: network solutions, their fixed-point iterations, factorisations, steps.
    pub fn counters(&self) -> Counters {
        Counters {
            network_solutions: self.solver.solves,
            network_iterations: self.solver.iterations,
            factorisations: self.solver.factorisations,
            steps: self.step_count,
        }
    }

    /// Signals of the generator at (bus, id): angle (rad), speed deviation (pu), P (MW), Q (Mvar),
    /// PMECH (MW), EFD (pu), VREF, PREF.
    pub fn unit_signals(&self, bus: u32, id: &str) -> Result<UnitSignals, SimError> {
        Ok(self.signals(self.unit_id(bus, id)?))
    }

    /// [`Self::unit_signals`] of a resolved generator.
    pub fn signals(&self, unit: UnitId) -> UnitSignals {
        let u = &self.units[unit.0];
        let on = u.in_service;
        UnitSignals {
            angle_rad: u.out.angle,
            speed_dev: if on { u.out.speed_dev } else { 0.0 },
            p_mw: if on { u.out.pelec * u.mbase } else { 0.0 },
            q_mvar: if on { u.out.qelec * u.mbase } else { 0.0 },
            pmech_mw: if on { u.pmech * u.mbase } else { 0.0 },
            efd: u.efd,
            vref: u.vref,
            pref: u.pref,
            has_machine: u.machine.is_some(),
        }
    }

    /// Current (bus, id) of every generator in the simulation.
    pub fn units(&self) -> impl Iterator<Item = (u32, &str)> {
        self.case_order.iter().map(|&k| (self.units[k].bus_number, self.units[k].id.as_str()))
    }

    /// Load components at a bus (after conversion and any changes).
    pub fn bus_load(&self, bus: u32) -> Result<BusLoadModel, SimError> {
        Ok(self.loads[self.bus_index(bus)?])
    }

    /// A copy of one generator's models (after the initial-limit policy), its states, references
    /// and last terminal quantities: for diagnostics such as linearising one unit.
    pub fn unit_snapshot(&self, bus: u32, id: &str) -> Result<UnitSnapshot, SimError> {
        let u = &self.units[self.unit_index(bus, id)?];
        let slice = |at: usize, n: usize| self.buf.x[at..at + n].to_vec();
        Ok(UnitSnapshot {
            zsorce: u.zsorce,
            machine: u.machine.clone(),
            exciter: u.exciter.clone(),
            governor: u.governor.clone(),
            stabilizer: u.stabilizer.clone(),
            x_machine: u.machine.as_ref().map_or(vec![], |m| slice(u.at_machine, m.model().n_states())),
            x_exciter: u.exciter.as_ref().map_or(vec![], |m| slice(u.at_exciter, m.model().n_states())),
            x_governor: u.governor.as_ref().map_or(vec![], |m| slice(u.at_governor, m.model().n_states())),
            x_stabilizer: u.stabilizer.as_ref().map_or(vec![], |m| slice(u.at_stabilizer, m.model().n_states())),
            out: u.out,
            efd: u.efd,
            pmech: u.pmech,
            vref: u.vref,
            pref: u.pref,
            mbase_mva: u.mbase,
            omega0: self.omega0,
        })
    }

    /// The state derivatives at the present state, one entry per state of every in-service
    /// generator: (bus, id, model, state name, dx/dt). At t = 0 every entry should be ~0 (the
    /// initialisation is an equilibrium); a diagnostic, not used by the step loop (it allocates).
    pub fn state_derivatives(&mut self) -> Result<Vec<StateDerivative>, SimError> {
        let x = self.buf.x.clone();
        let mut dx = vec![0.0; x.len()];
        self.derivatives(&x, &mut dx)?;
        self.f0_valid = false;
        let mut out = Vec::new();
        for u in self.case_order.iter().map(|&k| &self.units[k]).filter(|u| u.in_service) {
            let mut push = |at: usize, model: &'static str, names: &'static [&'static str]| {
                for (k, name) in names.iter().enumerate() {
                    out.push(StateDerivative { bus: u.bus_number, id: u.id.clone(), model, state: name, dxdt: dx[at + k] });
                }
            };
            if let Some(m) = &u.machine {
                let model = m.model();
                push(u.at_machine, model.model_name(), model.state_names());
            }
            if let Some(r) = &u.renewable {
                let c = r.converter.model();
                push(r.at_converter, c.model_name(), c.state_names());
                if let Some(e) = &r.electrical {
                    push(r.at_electrical, e.model().model_name(), e.model().state_names());
                }
                if let Some(p) = &r.plant {
                    push(r.at_plant, p.model().model_name(), p.model().state_names());
                }
            }
            if let Some(e) = &u.exciter {
                let model = e.model();
                push(u.at_exciter, model.model_name(), model.state_names());
            }
            if let Some(g) = &u.governor {
                let model = g.model();
                push(u.at_governor, model.model_name(), model.state_names());
            }
            if let Some(s) = &u.stabilizer {
                let model = s.model();
                push(u.at_stabilizer, model.model_name(), model.state_names());
            }
        }
        Ok(out)
    }
}

multiversion! {
    /// `v ← v + (v − previous)` and `previous ← v`: the voltages one step ahead of the last two
    /// accepted steps ([`Simulation::extrapolate_voltages`]).
    fn extrapolate(v: &mut [c64], previous: &mut [c64]) {
        for (v, p) in v.iter_mut().zip(previous.iter_mut()) {
            let now = *v;
            *v = now + (now - *p);
            *p = now;
        }
    }
}

multiversion! {
    /// Whether an entry of `x` is not finite: `s − s` is 0 for a finite value and NaN otherwise,
    /// so their sum is 0 while every entry is finite and NaN otherwise (NaN spreads; `NaN != 0`
    /// holds). Eight independent sums, so the loop vectorises.
    #[allow(clippy::eq_op)] // `s − s` is the finite test, on purpose
    fn any_non_finite(x: &[f64]) -> bool {
        let mut sums = [0.0f64; 8];
        let mut chunks = x.chunks_exact(8);
        for c in &mut chunks {
            for k in 0..8 {
                sums[k] += c[k] - c[k];
            }
        }
        let total = chunks.remainder().iter().fold(sums.iter().sum::<f64>(), |t, &s| t + (s - s));
        total != 0.0
    }
}

multiversion! {
    /// Whether a voltage of `v` is above `limit` in magnitude or not finite: every squared
    /// magnitude (no square root per bus) is compared with the squared limit, and a NaN fails `<=`.
    fn any_magnitude_above(v: &[c64], limit: f64) -> bool {
        let limit_sq = limit * limit;
        v.iter().fold(false, |bad, v| bad | !(v.norm_sqr() <= limit_sq))
    }
}

/// Work counters of a simulation.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Counters {
    pub network_solutions: usize,
    pub network_iterations: usize,
    pub factorisations: usize,
    pub steps: u64,
}

/// One generator's models and states ([`Simulation::unit_snapshot`]).
#[derive(Debug, Clone)]
pub struct UnitSnapshot {
    pub zsorce: c64,
    pub machine: Option<MachineParams>,
    pub exciter: Option<ExciterParams>,
    pub governor: Option<GovernorParams>,
    pub stabilizer: Option<StabilizerParams>,
    pub x_machine: Vec<f64>,
    pub x_exciter: Vec<f64>,
    pub x_governor: Vec<f64>,
    pub x_stabilizer: Vec<f64>,
    pub out: MachineOutputs,
    pub efd: f64,
    pub pmech: f64,
    pub vref: f64,
    pub pref: f64,
    pub mbase_mva: f64,
    pub omega0: f64,
}

/// One state's derivative ([`Simulation::state_derivatives`]).
#[derive(Debug, Clone, serde::Serialize)]
pub struct StateDerivative {
    pub bus: u32,
    pub id: String,
    pub model: &'static str,
    pub state: &'static str,
    pub dxdt: f64,
}

/// A generator of one simulation, resolved from its (bus, id) by [`Simulation::unit_id`]: its
/// index among the simulation's units, valid for that simulation and its copies (units are never
/// removed; a tripped one stays, out of service).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct UnitId(usize);

/// Signals of one generator.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct UnitSignals {
    pub angle_rad: f64,
    pub speed_dev: f64,
    pub p_mw: f64,
    pub q_mvar: f64,
    pub pmech_mw: f64,
    pub efd: f64,
    pub vref: f64,
    pub pref: f64,
    pub has_machine: bool,
}

/// The exciter inputs the engine builds from a machine's terminal quantities.
pub fn exciter_inputs(out: &MachineOutputs, vothsg: f64, vref: f64) -> ExciterInputs {
    let eterm = out.eterm;
    ExciterInputs {
        ecomp: eterm,
        eterm,
        v: out.v,
        i: out.i,
        xadifd: out.xadifd,
        vothsg,
        vuel: f64::NEG_INFINITY,
        voel: f64::INFINITY,
        vref,
    }
}

/// The stabilizer inputs the engine builds from a machine's terminal quantities.
pub fn stabilizer_inputs(out: &MachineOutputs, pmech: f64) -> StabilizerInputs {
    let eterm = out.eterm;
    StabilizerInputs { speed_dev: out.speed_dev, pelec: out.pelec, pmech, eterm, ecomp: eterm, bus_freq_dev: out.speed_dev }
}

#[cfg(test)]
mod tests {
    /// The co-simulation server moves simulations between worker threads.
    #[test]
    fn simulation_is_send() {
        fn assert_send<T: Send>() {}
        assert_send::<super::Simulation>();
    }

    #[test]
    fn the_divergence_scans_find_every_bad_entry() {
        use super::{any_magnitude_above, any_non_finite, c64};
        for n in [0, 1, 7, 8, 9, 100, 1003] {
            let x = vec![1.5e300; n];
            assert!(!any_non_finite(&x), "{n} finite states");
            for k in 0..n {
                for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let mut y = x.clone();
                    y[k] = bad;
                    assert!(any_non_finite(&y), "{bad} at {k} of {n}");
                }
            }
            let v = vec![c64::new(1.2, -1.4); n];
            assert!(!any_magnitude_above(&v, 2.0));
            for k in 0..n {
                for bad in [c64::new(1.5, 1.5), c64::new(f64::NAN, 0.0), c64::new(0.0, f64::INFINITY)] {
                    let mut w = v.clone();
                    w[k] = bad;
                    assert!(any_magnitude_above(&w, 2.0), "{bad} at {k} of {n}");
                }
            }
        }
    }
}
