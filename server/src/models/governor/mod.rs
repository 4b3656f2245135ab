//! Turbine-governor models (they write the machine's mechanical power PMECH).
//!
//! One file per PSS/E model; the family enum below has one variant per model.

pub mod degov;
pub mod gast;
pub mod ggov1;
pub mod hygov;
pub mod ieeeg1;
pub mod ieesgo;
pub mod tgov1;

pub use degov::{DegovParams, DegovPowerWorld, DegovReading};
pub use gast::GastParams;
pub use ggov1::Ggov1Params;
pub use hygov::HygovParams;
pub use ieeeg1::Ieeeg1Params;
pub use ieesgo::IeesgoParams;
pub use tgov1::Tgov1Params;

use crate::models::params::family_enum;

family_enum! {
    /// Parameters of one governor model, one variant per PSS/E model.
    pub enum GovernorParams => Governor {
        /// TGOV1: steam turbine-governor.
        Tgov1(Tgov1Params),
        /// IEEEG1: IEEE type 1 steam governor.
        Ieeeg1(Ieeeg1Params),
        /// IEESGO: IEEE standard turbine-governor.
        Ieesgo(IeesgoParams),
        /// HYGOV: hydro turbine-governor.
        Hygov(HygovParams),
        /// GGOV1: GE general governor/turbine.
        Ggov1(Ggov1Params),
        /// GAST: gas turbine-governor.
        Gast(GastParams),
        /// DEGOV: Woodward diesel governor.
        Degov(DegovParams),
        /// DEGOV as PowerWorld Simulator reads the record (K the reciprocal of droop); chosen by
        /// [`crate::io::dyr::DyrOptions::degov`], not by a model name of its own.
        DegovPowerWorld(DegovPowerWorld),
    }
}

use crate::models::blocks::{integrator_nonwindup, limit, BlockOut};
use crate::models::interface::{DynamicModel, GovernorInputs, GovernorModel};

/// `each_governor!(params, p => expr)`: `expr` for the model inside, by static dispatch.
macro_rules! each_governor {
    ($params:expr, $p:ident => $e:expr) => {
        match $params {
            GovernorParams::Tgov1($p) => $e,
            GovernorParams::Ieeeg1($p) => $e,
            GovernorParams::Ieesgo($p) => $e,
            GovernorParams::Hygov($p) => $e,
            GovernorParams::Ggov1($p) => $e,
            GovernorParams::Gast($p) => $e,
            GovernorParams::Degov($p) => $e,
            GovernorParams::DegovPowerWorld($p) => $e,
        }
    };
}

impl GovernorParams {
    /// The model's equations (every governor model is implemented in full, so this cannot
    /// fail; a model added to the enum must come with its equations).
    pub fn model(&self) -> &dyn GovernorModel {
        each_governor!(self, p => p as &dyn GovernorModel)
    }

    // The step loop's calls, by static dispatch (see `MachineParams::outputs_at`).

    /// The constants the model derives from its parameters, for
    /// [`Self::pmech_and_derivatives_with`] (GGOV1's, the most common governor of large cases).
    pub fn consts(&self) -> GovernorConsts {
        match self {
            Self::Ggov1(p) => GovernorConsts::Ggov1(p.consts()),
            Self::Ieesgo(p) => GovernorConsts::Ieesgo(p.consts()),
            _ => GovernorConsts::None,
        }
    }

    /// `c` is `self.consts()`, computed once per unit.
    #[inline]
    pub fn pmech_and_derivatives_with(&self, c: &GovernorConsts, x: &[f64], inputs: &GovernorInputs, dx: &mut [f64]) -> f64 {
        match (self, c) {
            (Self::Ggov1(p), GovernorConsts::Ggov1(c)) => p.pmech_and_derivatives_with(c, x, inputs, dx),
            (Self::Ieesgo(p), GovernorConsts::Ieesgo(c)) => p.pmech_and_derivatives_with(c, x, inputs, dx),
            _ => each_governor!(self, p => p.pmech_and_derivatives(x, inputs, dx)),
        }
    }
    #[inline]
    pub fn enforce_limits(&self, x: &mut [f64]) {
        each_governor!(self, p => p.enforce_limits(x))
    }
    /// [`GovernorModel::dead_time`] of the model inside.
    pub fn dead_time(&self) -> f64 {
        each_governor!(self, p => p.dead_time())
    }
    /// [`GovernorModel::delay_input`] of the model inside.
    #[inline]
    pub fn delay_input(&self, x: &[f64], inputs: &GovernorInputs) -> f64 {
        each_governor!(self, p => p.delay_input(x, inputs))
    }
}

/// Constants derived from a governor's parameters once ([`GovernorParams::consts`]).
#[derive(Debug, Clone, PartialEq)]
#[allow(clippy::large_enum_variant)] // one per unit, beside parameters of that size
pub enum GovernorConsts {
    None,
    Ggov1(ggov1::Ggov1Consts),
    Ieesgo(ieesgo::IeesgoConsts),
}

/// Rate- and position-limited integrator (docs/models.md#blocks-and-limiters "rate limit" on a NW integrator):
/// `dy/dt = clamp(rate, rmin, rmax)`, frozen at [lo, hi] when pushed outward; the output is the
/// state clamped to [lo, hi]. Used by HYGOV (VELM, GMAX/GMIN) and IEEEG1 (UO/UC, PMAX/PMIN).
/// Rate limits given in the wrong order are swapped.
pub(crate) fn rate_limited_integrator(x: f64, rate: f64, rmin: f64, rmax: f64, lo: f64, hi: f64) -> BlockOut {
    integrator_nonwindup(x, limit(rate, rmin, rmax), 1.0, lo, hi)
}

/// Clamps `x` into [lo, hi] (limits given in the wrong order are swapped); for `enforce_limits`.
pub(crate) fn clamp_state(x: &mut f64, lo: f64, hi: f64) {
    *x = limit(*x, lo, hi);
}

#[cfg(test)]
pub(crate) mod test_support {
    use crate::models::interface::{GovernorInputs, GovernorModel};

    /// Forward-Euler run of a governor with fixed inputs (derivatives, step, `enforce_limits`),
    /// calling `each` with the states and PMECH after every step.
    pub(crate) fn simulate(
        m: &dyn GovernorModel,
        x: &mut [f64],
        inputs: &GovernorInputs,
        dt: f64,
        t_end: f64,
        mut each: impl FnMut(&[f64], f64),
    ) {
        let mut dx = vec![0.0; x.len()];
        let steps = (t_end / dt).round() as usize;
        for _ in 0..steps {
            m.derivatives(x, inputs, &mut dx);
            for (xi, di) in x.iter_mut().zip(&dx) {
                *xi += dt * di;
            }
            m.enforce_limits(x);
            each(x, m.pmech(x, inputs));
        }
    }

    /// Largest |dx| at the given states.
    pub(crate) fn max_abs_derivative(m: &dyn GovernorModel, x: &[f64], inputs: &GovernorInputs) -> f64 {
        let mut dx = vec![f64::NAN; x.len()];
        m.derivatives(x, inputs, &mut dx);
        dx.iter().fold(0.0f64, |a, d| if d.is_nan() { f64::INFINITY } else { a.max(d.abs()) })
    }
}
