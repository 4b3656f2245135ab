//! Power system stabilizer models (they write the exciter's auxiliary input VOTHSG).
//!
//! One file per PSS/E model; the family enum below has one variant per model. PSS2A, PSS2B and
//! PSS2C share their signal chain ([`dual_input`]).

pub(crate) mod dual_input;
pub mod ieeest;
pub mod pss2a;
pub mod pss2b;
pub mod pss2c;
pub mod stab1;

pub use ieeest::IeeestParams;
pub use pss2a::Pss2aParams;
pub use pss2b::Pss2bParams;
pub use pss2c::Pss2cParams;
pub use stab1::Stab1Params;

use crate::models::params::family_enum;

family_enum! {
    /// Parameters of one stabilizer model, one variant per PSS/E model.
    pub enum StabilizerParams => Stabilizer {
        /// IEEEST: IEEE standard stabilizer.
        Ieeest(IeeestParams),
        /// PSS2A: IEEE dual-input stabilizer.
        Pss2a(Pss2aParams),
        /// PSS2B: IEEE dual-input stabilizer with input limits and a third lead-lag.
        Pss2b(Pss2bParams),
        /// PSS2C: IEEE 421.5-2016 dual-input stabilizer with an output switch.
        Pss2c(Pss2cParams),
        /// STAB1: speed-sensitive stabilizer.
        Stab1(Stab1Params),
    }
}

use crate::models::interface::{DynamicModel, StabilizerInputs, StabilizerModel};

/// Constants derived from a stabilizer's parameters once ([`StabilizerParams::consts`]).
#[derive(Debug, Clone, PartialEq)]
pub enum StabilizerConsts {
    None,
    Ieeest(ieeest::IeeestConsts),
}

impl StabilizerParams {
    /// Whether the model's equations cover this record's input signal: not for IEEEST with
    /// MODE 6 (derivative of bus voltage), MODE 5 on a remote bus or an unknown MODE; PSS2A,
    /// PSS2B and PSS2C with such an input code (or PSS2C's code 7, compensated frequency), or a
    /// ramp-tracking filter of more than 8 states. The engine refuses a record without them
    /// when it builds the unit, so the step never meets one.
    pub fn input_supported(&self) -> bool {
        match self {
            Self::Ieeest(p) => p.input_supported(),
            Self::Pss2a(p) => p.input_supported(),
            Self::Pss2b(p) => p.input_supported(),
            Self::Pss2c(p) => p.input_supported(),
            Self::Stab1(_) => true,
        }
    }

    /// The model's equations.
    pub fn model(&self) -> &dyn StabilizerModel {
        match self {
            Self::Ieeest(p) => p,
            Self::Pss2a(p) => p,
            Self::Pss2b(p) => p,
            Self::Pss2c(p) => p,
            Self::Stab1(p) => p,
        }
    }

    // The step loop's calls, by static dispatch (see `MachineParams::outputs_at`); only for
    // records whose input is supported (the engine checks that when it builds the unit).

    /// The constants the model derives from its parameters, for
    /// [`Self::output_and_derivatives_with`].
    pub fn consts(&self) -> StabilizerConsts {
        match self {
            Self::Ieeest(p) => StabilizerConsts::Ieeest(p.consts()),
            _ => StabilizerConsts::None,
        }
    }

    /// `c` is `self.consts()`, computed once per unit.
    #[inline]
    pub fn output_and_derivatives_with(&self, c: &StabilizerConsts, x: &[f64], inputs: &StabilizerInputs, dx: &mut [f64]) -> f64 {
        match (self, c) {
            (Self::Ieeest(p), StabilizerConsts::Ieeest(c)) => p.output_and_derivatives_with(c, x, inputs, dx),
            (Self::Ieeest(p), _) => p.output_and_derivatives(x, inputs, dx),
            (Self::Pss2a(p), _) => p.output_and_derivatives(x, inputs, dx),
            (Self::Pss2b(p), _) => p.output_and_derivatives(x, inputs, dx),
            (Self::Pss2c(p), _) => p.output_and_derivatives(x, inputs, dx),
            (Self::Stab1(p), _) => p.output_and_derivatives(x, inputs, dx),
        }
    }
    #[inline]
    pub fn enforce_limits(&self, x: &mut [f64]) {
        match self {
            Self::Ieeest(p) => p.enforce_limits(x),
            Self::Pss2a(p) => p.enforce_limits(x),
            Self::Pss2b(p) => p.enforce_limits(x),
            Self::Pss2c(p) => p.enforce_limits(x),
            Self::Stab1(p) => p.enforce_limits(x),
        }
    }
}
