//! The small traits every dynamic model implements, one per family, and the signals that pass
//! between the components of a generator (docs/models.md#evaluation-order).
//!
//! A generator is a machine plus optional exciter, governor and stabilizer. Each model keeps its
//! states in a slice of the simulation's global state vector (`x`, with derivatives in `dx`, same
//! length, in the order of [`DynamicModel::state_names`]). Models are pure: the parameters are
//! the only thing they hold, so the same `Params` value can be shared by many simulations.
//!
//! Models whose equations divide by constants of their parameters (GENROU, GGOV1, IEEEST) also
//! have `consts()` and `*_with(consts, ..)` forms of their trait methods: the same equations with
//! the derived constants passed in, which the engine computes once per unit (the family enums'
//! `consts()`, e.g. [`crate::models::machine::MachineConsts`]); the trait methods compute them
//! on every call.
//!
//! Evaluation order in one step (the engine in [`crate::dynamics`]):
//! network solution → [`MachineModel::outputs`] → stabilizer output → exciter output (EFD) →
//! governor output (PMECH) → every model's `derivatives` → integrate → every model's
//! `enforce_limits` (non-windup limits clamp states after each stage). A converter-interfaced unit
//! (renewable families, [`crate::models::renewable`]) has no machine: network solution (its
//! [`ConverterModel::current`]) → plant control (Pref, Qext) → electrical control (Ipcmd, Iqcmd)
//! → converter derivatives.
//!
//! Units: machine-side quantities are per unit on the machine base MBASE, speed is the deviation
//! Δω from synchronous speed (pu), angles are radians, time constants seconds.

use faer::c64;

/// What a model can be asked about its states.
pub trait DynamicModel {
    /// PSS/E model name (e.g. "GENROU").
    fn model_name(&self) -> &'static str;
    /// Names of the states in this model's slice of the state vector.
    fn state_names(&self) -> &'static [&'static str];
    fn n_states(&self) -> usize {
        self.state_names().len()
    }
    /// Clamps states that sit behind non-windup limits (called after each integration stage).
    /// The default clamps those of [`Self::state_limits`] (none when it is None); models whose
    /// limits are more than constant bounds on single states override it.
    fn enforce_limits(&self, x: &mut [f64]) {
        if let Some(limits) = self.state_limits() {
            limits.apply(x);
        }
    }
    /// The model's non-windup limits as constant bounds on single states, where that is all they
    /// are: the engine then clamps every such unit's states in one pass over a flat list instead
    /// of a call per model per unit. None (the default): not declared, and the engine calls
    /// `enforce_limits`. A model that declares them does not override `enforce_limits` (a test
    /// checks, over every model, that the two agree).
    fn state_limits(&self) -> Option<StateLimits> {
        None
    }
}

/// A state held inside constant bounds by a non-windup limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateLimit {
    /// The state's index in the model's slice (in the engine's flat list: in the state vector).
    pub state: usize,
    pub lo: f64,
    pub hi: f64,
}

impl StateLimit {
    /// Clamps `x` into [lo, hi]; a NaN stays NaN (for the divergence check to find it).
    #[inline]
    pub fn clamp(&self, x: f64) -> f64 {
        crate::models::blocks::limit(x, self.lo, self.hi)
    }
}

/// Most limited states of one model ([`StateLimits`]).
const MAX_STATE_LIMITS: usize = 4;

/// The limited states of one model (a few, on the stack: models build it at every
/// `enforce_limits`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateLimits {
    limits: [StateLimit; MAX_STATE_LIMITS],
    len: usize,
}

impl StateLimits {
    /// No limited state.
    pub const NONE: Self = Self { limits: [StateLimit { state: 0, lo: 0.0, hi: 0.0 }; MAX_STATE_LIMITS], len: 0 };

    /// Adds the limit [min(a, b), max(a, b)] on `state` (data may give the bounds in either order).
    pub fn with(mut self, state: usize, a: f64, b: f64) -> Self {
        assert!(self.len < MAX_STATE_LIMITS, "more than {MAX_STATE_LIMITS} limited states");
        self.limits[self.len] = StateLimit { state, lo: a.min(b), hi: b.max(a) };
        self.len += 1;
        self
    }

    /// Adds the limit when `on` (a limit that the data switch off, e.g. with a zero time constant).
    pub fn with_if(self, on: bool, state: usize, a: f64, b: f64) -> Self {
        if on {
            self.with(state, a, b)
        } else {
            self
        }
    }

    pub fn iter(&self) -> impl Iterator<Item = &StateLimit> {
        self.limits[..self.len].iter()
    }

    /// Clamps the limited states of the model's slice `x`.
    #[inline]
    pub fn apply(&self, x: &mut [f64]) {
        for l in self.iter() {
            x[l.state] = l.clamp(x[l.state]);
        }
    }
}

/// A limit that the initial state violates (PSS/E's "initial condition suspect" list).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LimitViolation {
    /// Name of the limited quantity (e.g. "VR").
    pub quantity: &'static str,
    pub value: f64,
    pub low: f64,
    pub high: f64,
    /// The parameters the bounds come from, when they do, so that the engine can apply the
    /// "widen the violated limit to the initial value" policy generically.
    pub low_from: Option<LimitField>,
    pub high_from: Option<LimitField>,
}

/// How a bound depends on one DYR parameter: `bound = scale · params[field] + offset`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LimitField {
    /// The parameter's field name (as in the model's `FIELD_NAMES`, e.g. "vrmax").
    pub field: &'static str,
    pub scale: f64,
    pub offset: f64,
}

impl LimitField {
    /// A bound equal to the parameter itself.
    pub fn of(field: &'static str) -> Self {
        Self { field, scale: 1.0, offset: 0.0 }
    }
    /// A bound `scale · parameter + offset`.
    pub fn scaled(field: &'static str, scale: f64, offset: f64) -> Self {
        Self { field, scale, offset }
    }
}

/// Checks `value` against [low, high] and records a violation (bounds not tied to parameters).
pub fn check_limit(out: &mut Vec<LimitViolation>, quantity: &'static str, value: f64, low: f64, high: f64) {
    check_limit_fields(out, quantity, value, (low, None), (high, None));
}

/// Checks `value` against its bounds and records a violation, naming the parameter each bound
/// comes from so that the violated bound can be widened.
pub fn check_limit_fields(
    out: &mut Vec<LimitViolation>,
    quantity: &'static str,
    value: f64,
    low: (f64, Option<LimitField>),
    high: (f64, Option<LimitField>),
) {
    if value > high.0 + 1e-6 || value < low.0 - 1e-6 {
        out.push(LimitViolation { quantity, value, low: low.0, high: high.0, low_from: low.1, high_from: high.1 });
    }
}

/// The machine's terminal quantities at the present network solution.
#[derive(Debug, Clone, Copy, Default)]
pub struct MachineOutputs {
    /// Terminal voltage phasor, network frame, pu.
    pub v: c64,
    /// Its magnitude ETERM, pu (computed once for the exciter and the stabilizer).
    pub eterm: f64,
    /// Terminal current phasor leaving the machine, network frame, pu on MBASE.
    pub i: c64,
    /// Electrical power output (P + jQ = V I*), pu on MBASE.
    pub pelec: f64,
    pub qelec: f64,
    /// Air-gap torque, pu on MBASE.
    pub telec: f64,
    /// Field current in the Xad base (Lad·Ifd), pu.
    pub xadifd: f64,
    /// Rotor speed deviation, pu.
    pub speed_dev: f64,
    /// Rotor angle, rad (network frame).
    pub angle: f64,
    /// Terminal current in the rotor dq frame (id + j·iq), pu on MBASE, for the machine's own
    /// derivatives (so they need not rotate again); zero for GENCLS, which has no rotor frame.
    pub i_dq: c64,
    /// GENROU's (and GENROE's) q-axis counterpart of XADIFD (XaqI1q, pu), for its own
    /// derivatives; GENSAE's q-axis saturation term `Sat·γqd·E''d`; 0 for the other machines.
    pub xaqi1q: f64,
}

/// A machine's source voltage at one state ([`MachineModel::norton_source`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct NortonSource {
    /// The voltage behind the source impedance, network frame, pu.
    pub e: c64,
    /// The same in the rotor dq frame (Ed + jEq; GENCLS, without a rotor frame: `e`).
    pub e_dq: c64,
    /// `exp(j(δ − π/2))`, which takes dq phasors to the network frame (GENCLS: 1).
    pub rotor: c64,
}

/// Result of a machine's initialisation.
#[derive(Debug, Clone, Copy)]
pub struct MachineInit {
    /// Field voltage at equilibrium (what the exciter must supply), pu.
    pub efd0: f64,
    /// Mechanical power at equilibrium (what the governor must supply), pu on MBASE.
    pub pmech0: f64,
}

/// Synchronous machine models (GENCLS, GENROU, GENROE, GENSAL, GENSAE).
///
/// In the network the machine is a Norton source: the voltage behind the source impedance
/// (`norton_voltage`) divided by `source_impedance`, in parallel with the source admittance.
pub trait MachineModel: DynamicModel {
    /// Ra + jX'' (X'd for GENCLS), pu on MBASE. `zsorce` is the RAW ZR + jZX.
    fn source_impedance(&self, zsorce: c64) -> c64;
    /// True when the machine is an infinite bus (GENCLS with H = 0): its states never move.
    fn is_infinite_bus(&self) -> bool {
        false
    }
    /// Sets the states at equilibrium for terminal voltage `v` (network frame) and terminal current
    /// `i` (leaving the machine, pu on MBASE).
    fn init(&self, zsorce: c64, v: c64, i: c64, x: &mut [f64]) -> MachineInit;
    /// [`init`](Self::init) for models whose data are partly in MVA and need the unit's MBASE
    /// (CSVGN1); what the engine calls. The default ignores MBASE.
    fn init_on_base(&self, zsorce: c64, v: c64, i: c64, _mbase_mva: f64, x: &mut [f64]) -> MachineInit {
        self.init(zsorce, v, i, x)
    }
    /// True when the source voltage depends on the terminal voltage (CSVGN1's shunt
    /// susceptance): the engine then evaluates [`norton_source_at`](Self::norton_source_at) with
    /// its latest voltage estimate and repeats the network solution until the two agree.
    fn source_depends_on_voltage(&self) -> bool {
        false
    }
    /// [`norton_source`](Self::norton_source) given an estimate `v` of the terminal voltage (only
    /// models with [`source_depends_on_voltage`](Self::source_depends_on_voltage) use it).
    fn norton_source_at(&self, zsorce: c64, x: &[f64], _v: c64) -> NortonSource {
        self.norton_source(zsorce, x)
    }
    /// The voltage behind the source impedance at state `x`, with the rotor-frame rotation it was
    /// computed with. The network stage computes it and the device stage hands it back to
    /// [`outputs_at`](Self::outputs_at) for the same `x`: one sin/cos per machine per evaluation.
    fn norton_source(&self, zsorce: c64, x: &[f64]) -> NortonSource;
    /// Terminal quantities at the terminal voltage `v` of the present network solution, from the
    /// source `norton_source` gave for the same `x`.
    fn outputs_at(&self, zsorce: c64, source: &NortonSource, x: &[f64], v: c64) -> MachineOutputs;
    /// The voltage behind the source impedance, network frame, pu (E'' for GENROU/GENSAL).
    fn norton_voltage(&self, zsorce: c64, x: &[f64]) -> c64 {
        self.norton_source(zsorce, x).e
    }
    /// Terminal quantities given the terminal voltage of the present network solution.
    fn outputs(&self, zsorce: c64, x: &[f64], v: c64) -> MachineOutputs {
        self.outputs_at(zsorce, &self.norton_source(zsorce, x), x, v)
    }
    /// State derivatives with field voltage `efd` (pu) and mechanical power `pmech` (pu on MBASE);
    /// `omega0` is the synchronous speed in rad/s.
    fn derivatives(&self, x: &[f64], out: &MachineOutputs, efd: f64, pmech: f64, omega0: f64, dx: &mut [f64]);
}

/// Signals an exciter reads.
#[derive(Debug, Clone, Copy, Default)]
pub struct ExciterInputs {
    /// Compensated voltage (= ETERM without a compensator model), pu.
    pub ecomp: f64,
    /// Terminal voltage magnitude, pu.
    pub eterm: f64,
    /// Terminal voltage and current phasors (current on MBASE), for potential/compound sources.
    pub v: c64,
    pub i: c64,
    /// Field current, Xad base, pu.
    pub xadifd: f64,
    /// Stabilizer output, pu.
    pub vothsg: f64,
    /// Under- and over-excitation limiter signals. Without limiter models VUEL = −∞ and VOEL = +∞
    /// for gate inputs; summing-point models treat non-finite values as 0.
    pub vuel: f64,
    pub voel: f64,
    /// Voltage reference, pu (set by initialisation, moved by `set_vref`).
    pub vref: f64,
}

/// Excitation systems.
pub trait ExciterModel: DynamicModel {
    /// Sets the states at equilibrium for field voltage `efd0` and returns VREF. `inputs.vref` is
    /// ignored. Initial limit violations are appended to `violations` (the states are not moved).
    fn init(&self, efd0: f64, inputs: &ExciterInputs, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> f64;
    /// Field voltage EFD from the states and the present inputs, pu.
    fn efd(&self, x: &[f64], inputs: &ExciterInputs) -> f64;
    fn derivatives(&self, x: &[f64], inputs: &ExciterInputs, dx: &mut [f64]);
    /// EFD and the derivatives in one evaluation (what the step loop calls). Models whose EFD and
    /// derivatives share costly signals (rectifier loading, internal loops) override it so those
    /// are computed once; the result must equal `efd` and `derivatives` called apart.
    fn efd_and_derivatives(&self, x: &[f64], inputs: &ExciterInputs, dx: &mut [f64]) -> f64 {
        self.derivatives(x, inputs, dx);
        self.efd(x, inputs)
    }
    /// The Adams–Bashforth step's evaluation (docs/models.md#integration): the derivatives with
    /// the present inputs `now`, and EFD with `lagged`, the terminal quantities of the previous
    /// network solution (with the present VREF and VOTHSG). Models whose regulator sees the
    /// terminal quantities only through a transducer state override it, so that their signals
    /// are computed once instead of twice; the result must equal `derivatives(x, now)` and
    /// `efd(x, lagged)` called apart, to the bit.
    fn efd_lagged_and_derivatives(&self, x: &[f64], now: &ExciterInputs, lagged: &ExciterInputs, dx: &mut [f64]) -> f64 {
        self.efd_and_derivatives(x, now, dx);
        self.efd(x, lagged)
    }
}

impl ExciterInputs {
    /// Whether `self` and `other` hold the same controller-side signals (VREF, VOTHSG, VUEL,
    /// VOEL), bit for bit: what a model that shares one evaluation between the present and the
    /// lagged inputs ([`ExciterModel::efd_lagged_and_derivatives`]) needs besides its own
    /// conditions.
    pub fn same_controls(&self, other: &Self) -> bool {
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
        same(self.vref, other.vref) && same(self.vothsg, other.vothsg) && same(self.vuel, other.vuel) && same(self.voel, other.voel)
    }
}

/// Signals a turbine-governor reads.
#[derive(Debug, Clone, Copy, Default)]
pub struct GovernorInputs {
    /// Rotor speed deviation, pu.
    pub speed_dev: f64,
    /// Electrical power, pu on MBASE.
    pub pelec: f64,
    /// MBASE, MVA (GGOV1 works on its own rating base Trate).
    pub mbase_mva: f64,
    /// Load (power) reference, pu: set by initialisation, moved by `set_pref`.
    pub pref: f64,
    /// For a model with a dead time ([`GovernorModel::dead_time`] > 0): its
    /// [`delay_input`](GovernorModel::delay_input) that many seconds before this evaluation,
    /// which the engine reads from the unit's history buffer ([`crate::models::blocks::DeadTime`]).
    /// Unused (0) otherwise.
    pub delayed: f64,
}

/// Turbine-governors.
pub trait GovernorModel: DynamicModel {
    /// Sets the states at equilibrium for mechanical power `pmech0` (pu on MBASE) and returns the
    /// load reference. Initial limit violations are appended to `violations`.
    fn init(&self, pmech0: f64, inputs: &GovernorInputs, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> f64;
    /// Mechanical power, pu on MBASE.
    fn pmech(&self, x: &[f64], inputs: &GovernorInputs) -> f64;
    fn derivatives(&self, x: &[f64], inputs: &GovernorInputs, dx: &mut [f64]);
    /// The dead time of a pure delay inside the model, s (DEGOV's TD); 0 (the default): none.
    /// When it is positive the engine keeps the history of [`delay_input`](Self::delay_input)
    /// and passes its delayed value in [`GovernorInputs::delayed`].
    fn dead_time(&self) -> f64 {
        0.0
    }
    /// The signal that enters the dead time, at state `x` (DEGOV: the actuator output). It may
    /// depend on the states only, not on `inputs.delayed`.
    fn delay_input(&self, _x: &[f64], _inputs: &GovernorInputs) -> f64 {
        0.0
    }
    /// PMECH and the derivatives in one evaluation (what the step loop calls); see
    /// [`ExciterModel::efd_and_derivatives`].
    fn pmech_and_derivatives(&self, x: &[f64], inputs: &GovernorInputs, dx: &mut [f64]) -> f64 {
        self.derivatives(x, inputs, dx);
        self.pmech(x, inputs)
    }
}

/// Signals a stabilizer reads.
#[derive(Debug, Clone, Copy, Default)]
pub struct StabilizerInputs {
    pub speed_dev: f64,
    /// Electrical and mechanical power, pu on MBASE.
    pub pelec: f64,
    pub pmech: f64,
    /// Terminal voltage magnitude and compensated voltage, pu.
    pub eterm: f64,
    pub ecomp: f64,
    /// Bus frequency deviation, pu.
    pub bus_freq_dev: f64,
}

/// Power-system stabilizers.
pub trait StabilizerModel: DynamicModel {
    /// Sets the states at steady state for the given inputs (output 0).
    fn init(&self, inputs: &StabilizerInputs, x: &mut [f64]);
    /// Stabilizer output VOTHSG, pu.
    fn output(&self, x: &[f64], inputs: &StabilizerInputs) -> f64;
    fn derivatives(&self, x: &[f64], inputs: &StabilizerInputs, dx: &mut [f64]);
    /// VOTHSG and the derivatives in one evaluation (what the step loop calls); see
    /// [`ExciterModel::efd_and_derivatives`].
    fn output_and_derivatives(&self, x: &[f64], inputs: &StabilizerInputs, dx: &mut [f64]) -> f64 {
        self.derivatives(x, inputs, dx);
        self.output(x, inputs)
    }
    /// True when the model has discrete states (PSS2C's output switch): states with zero
    /// derivative that [`update_discrete`](Self::update_discrete) moves. The default has none.
    fn has_discrete_states(&self) -> bool {
        false
    }
    /// Updates the discrete states from the inputs at an accepted step (the engine calls it once
    /// per step, after the step's last evaluation); true when one changed, so that the outputs
    /// jump and the engine re-evaluates.
    fn update_discrete(&self, _x: &mut [f64], _inputs: &StabilizerInputs) -> bool {
        false
    }
}

/// The current commands an electrical controller (REECA1, REECB1) hands the converter model
/// (REGCA1), pu on MBASE, in the terminal-voltage frame of docs/models.md#converter-current-convention: Ip in phase
/// with V, Iq injection-positive (the unit delivers vars when Iq > 0).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CurrentCommands {
    pub ipcmd: f64,
    pub iqcmd: f64,
}

/// Converter-interfaced source models (REGCA1): in the network a **current source**, with no
/// internal voltage and no source admittance. The engine injects [`ConverterModel::current`]
/// (re-evaluated with the network solution until voltage and current agree, as for
/// [`MachineModel::source_depends_on_voltage`]).
pub trait ConverterModel: DynamicModel {
    /// Sets the states at equilibrium for terminal voltage `v` (network frame) and complex power
    /// `s` (pu on MBASE, generator convention) and returns the current commands that hold it.
    /// Initial limit violations are appended to `violations`.
    fn init(&self, v: c64, s: c64, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> CurrentCommands;
    /// The current the unit injects at state `x` and terminal voltage `v`, network frame, pu on
    /// MBASE (generator convention).
    fn current(&self, x: &[f64], v: c64) -> c64;
    /// State derivatives at terminal voltage `v` with the commands `cmd`; `omega0` is the
    /// synchronous speed in rad/s (a model that estimates its bus frequency from the angle of
    /// `v`, which turns at ω0·Δf in the network frame, needs it; DERA1).
    fn derivatives(&self, x: &[f64], v: c64, cmd: &CurrentCommands, omega0: f64, dx: &mut [f64]);
    /// True when the model has discrete states (DERA1's trip timers and latches): states with
    /// zero derivative that [`update_discrete`](Self::update_discrete) moves. The default has none.
    fn has_discrete_states(&self) -> bool {
        false
    }
    /// Updates the discrete states at an accepted step of `h` s (the engine calls it once per
    /// step, after the step's last evaluation, with the terminal voltage `v` of that evaluation);
    /// true when one changed in a way that moves the outputs, so that the engine re-evaluates.
    fn update_discrete(&self, _x: &mut [f64], _v: c64, _omega0: f64, _h: f64) -> bool {
        false
    }
    /// How the injected current follows a change of the terminal voltage magnitude from one
    /// network solution to the next: None, at once (a current source, the default); Some(a), the
    /// magnitude the current is scaled with closes the fraction `a` of its gap to |V| at each
    /// network solution (the engine keeps that magnitude: I = current(x, V)·V_eff/|V|).
    fn injection_relaxation(&self) -> Option<f64> {
        None
    }
}

/// Signals a renewable electrical controller reads.
#[derive(Debug, Clone, Copy, Default)]
pub struct ElectricalControlInputs {
    /// Terminal (or regulated-bus) voltage magnitude, pu.
    pub vt: f64,
    /// The unit's electrical power, pu on MBASE.
    pub pelec: f64,
    pub qelec: f64,
    /// Active-power reference (REPCA1's Pref, or the constant from initialisation), pu on MBASE.
    pub pref: f64,
    /// Reactive-power reference (REPCA1's Qext, or the constant from initialisation), pu on
    /// MBASE; a voltage, pu, with QFLAG = 1 and VFLAG = 0.
    pub qext: f64,
}

/// What an electrical controller needs from the plant controller at equilibrium.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PlantReferences {
    pub pref: f64,
    pub qext: f64,
}

/// Renewable electrical controllers (REECA1, REECB1): Pref/Qext in, current commands out.
pub trait ElectricalControlModel: DynamicModel {
    /// Sets the states at equilibrium for the converter's initial commands `cmd0` and returns
    /// the references that hold them. `inputs.pref` and `inputs.qext` are ignored.
    fn init(
        &self,
        inputs: &ElectricalControlInputs,
        cmd0: &CurrentCommands,
        x: &mut [f64],
        violations: &mut Vec<LimitViolation>,
    ) -> PlantReferences;
    /// The current commands and the derivatives in one evaluation.
    fn commands_and_derivatives(&self, x: &[f64], inputs: &ElectricalControlInputs, dx: &mut [f64]) -> CurrentCommands;
}

/// Signals a renewable plant controller reads (the unit's own output: branch measurement is not
/// supported).
#[derive(Debug, Clone, Copy, Default)]
pub struct PlantControlInputs {
    /// Regulated-bus voltage phasor, network frame, pu.
    pub vreg: c64,
    /// Measured current (network frame, pu on MBASE) and power (pu on MBASE).
    pub i: c64,
    pub p: f64,
    pub q: f64,
    /// Synchronous speed, rad/s (the plant controller estimates the regulated bus's frequency
    /// from the angle of `vreg`, which turns at ω0·Δf in the network frame).
    pub omega0: f64,
}

/// Renewable plant controllers (REPCA1).
pub trait PlantControlModel: DynamicModel {
    /// Sets the states at equilibrium for the references `refs0` the electrical controller needs.
    fn init(&self, inputs: &PlantControlInputs, refs0: &PlantReferences, x: &mut [f64], violations: &mut Vec<LimitViolation>);
    /// Pref and Qext for the electrical controller, and the derivatives, in one evaluation.
    fn references_and_derivatives(&self, x: &[f64], inputs: &PlantControlInputs, dx: &mut [f64]) -> PlantReferences;
}
