//! Power system stabilizer models (they write the exciter's auxiliary input VOTHSG).
//!
//! One file per PSS/E model; the family enum below has one variant per model.

pub mod ieeest;
pub mod pss2a;

pub use ieeest::IeeestParams;
pub use pss2a::Pss2aParams;

use crate::models::params::family_enum;

family_enum! {
    /// Parameters of one stabilizer model, one variant per PSS/E model.
    pub enum StabilizerParams => Stabilizer {
        /// IEEEST: IEEE standard stabilizer.
        Ieeest(IeeestParams),
        /// PSS2A: IEEE dual-input stabilizer.
        Pss2a(Pss2aParams),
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
    /// The model's equations, or `Err(model name)` where they are not implemented: IEEEST with
    /// MODE 6 (derivative of bus voltage), MODE 5 on a remote bus, or an unknown MODE; PSS2A
    /// with such an input code, or a ramp-tracking filter of more than 8 states.
    pub fn model(&self) -> Result<&dyn StabilizerModel, &'static str> {
        match self {
            Self::Ieeest(p) if p.input_supported() => Ok(p),
            Self::Ieeest(p) => Err(p.model_name()),
            Self::Pss2a(p) if p.input_supported() => Ok(p),
            Self::Pss2a(p) => Err(p.model_name()),
        }
    }

    // The step loop's calls, by static dispatch (see `MachineParams::outputs_at`); only for
    // parameters whose `model()` is Ok (the engine checks that when it builds the unit).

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
        }
    }
    #[inline]
    pub fn enforce_limits(&self, x: &mut [f64]) {
        match self {
            Self::Ieeest(p) => p.enforce_limits(x),
            Self::Pss2a(p) => p.enforce_limits(x),
        }
    }
}
