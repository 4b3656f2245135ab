//! Renewable (converter-interfaced) models, WECC second generation (WECC REGC_A, REEC_A, REEC_B, REPC_A; docs/models.md#renewables).
//!
//! A renewable unit sits on a RAW generator record without a machine model. Its models play
//! three roles, each a family of its own ([`crate::models::ModelFamily`]):
//!
//! * **converter** ([`ConverterModel`]): REGCA1, the current source the network sees; DERA1
//!   (DER_A), a current source with its own controls, which takes no controllers;
//! * **electrical control** ([`ElectricalControlModel`]): REECA1, REECB1, Pref/Qext to current
//!   commands (their shared equations in [`common`]);
//! * **plant control** ([`PlantControlModel`]): REPCA1, the plant's voltage/reactive-power and
//!   active-power/frequency loops.
//!
//! Evaluation order in one step: network solution (the converter's current) → plant control →
//! electrical control → converter derivatives. A unit needs a converter; without an electrical
//! controller its current commands stay at their initial values, without a plant controller
//! Pref and Qext do.
//!
//! One file per PSS/E model; the family enum below has one variant per model.

pub mod common;
pub mod dera1;
pub mod reeca1;
pub mod reecb1;
pub mod regca1;
pub mod repca1;

pub use dera1::Dera1Params;
pub use reeca1::Reeca1Params;
pub use reecb1::Reecb1Params;
pub use regca1::Regca1Params;
pub use repca1::Repca1Params;

use crate::models::interface::{ConverterModel, ElectricalControlModel, PlantControlModel};
use crate::models::params::family_enum;
use crate::models::ModelFamily;

family_enum! {
    /// Parameters of one renewable model, one variant per PSS/E model.
    pub enum RenewableParams => Renewable {
        /// REGCA1: renewable generator/converter (current source).
        Regca1(Regca1Params),
        /// DERA1: aggregated distributed energy resources (current source, its own control).
        Dera1(Dera1Params),
        /// REECA1: renewable electrical control, type A.
        Reeca1(Reeca1Params),
        /// REECB1: renewable electrical control, type B.
        Reecb1(Reecb1Params),
        /// REPCA1: renewable plant controller, type A.
        Repca1(Repca1Params),
    }
}

impl RenewableParams {
    /// The role the model plays in its unit.
    pub fn family(&self) -> ModelFamily {
        match self {
            Self::Regca1(_) | Self::Dera1(_) => ModelFamily::Converter,
            Self::Reeca1(_) | Self::Reecb1(_) => ModelFamily::ElectricalControl,
            Self::Repca1(_) => ModelFamily::PlantControl,
        }
    }

    /// The model sorted into its role, with that role's API (done once, when a unit is built;
    /// the step then calls each role's model without a lookup that could fail).
    pub fn into_role(self) -> RenewableRole {
        match self {
            Self::Regca1(p) => RenewableRole::Converter(Converter::Regca1(p)),
            Self::Dera1(p) => RenewableRole::Converter(Converter::Dera1(p)),
            Self::Reeca1(p) => RenewableRole::ElectricalControl(ElectricalControl::Reeca1(p)),
            Self::Reecb1(p) => RenewableRole::ElectricalControl(ElectricalControl::Reecb1(p)),
            Self::Repca1(p) => RenewableRole::PlantControl(PlantControl::Repca1(p)),
        }
    }

    /// State names of the model inside.
    pub fn state_names(&self) -> &'static [&'static str] {
        use crate::models::interface::DynamicModel;
        match self {
            Self::Regca1(p) => p.state_names(),
            Self::Dera1(p) => p.state_names(),
            Self::Reeca1(p) => p.state_names(),
            Self::Reecb1(p) => p.state_names(),
            Self::Repca1(p) => p.state_names(),
        }
    }
}

/// A renewable model in its role ([`RenewableParams::into_role`]).
#[derive(Debug, Clone)]
pub enum RenewableRole {
    Converter(Converter),
    ElectricalControl(ElectricalControl),
    PlantControl(PlantControl),
}

/// A converter model: the current source the network sees.
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)] // one per converter unit, inside its boxed `RenewableUnit`
pub enum Converter {
    Regca1(Regca1Params),
    Dera1(Dera1Params),
}

/// An electrical-control model: Pref/Qext to the converter's current commands.
#[derive(Debug, Clone)]
pub enum ElectricalControl {
    Reeca1(Reeca1Params),
    Reecb1(Reecb1Params),
}

/// A plant-control model: the plant's references for its electrical controllers.
#[derive(Debug, Clone)]
pub enum PlantControl {
    Repca1(Repca1Params),
}

/// A remote IREG (REECA1, REECB1): the electrical controls regulate their own terminal only.
const REMOTE_IREG: &str = "a remote IREG is not supported yet; set it to 0";

impl Converter {
    pub fn model(&self) -> &dyn ConverterModel {
        match self {
            Self::Regca1(p) => p,
            Self::Dera1(p) => p,
        }
    }
    /// Why the engine cannot run this record yet (data the model does not implement), if it
    /// cannot.
    pub fn unsupported(&self) -> Option<&'static str> {
        match self {
            Self::Regca1(_) => None,
            Self::Dera1(p) => p.unsupported(),
        }
    }
}

impl ElectricalControl {
    pub fn model(&self) -> &dyn ElectricalControlModel {
        match self {
            Self::Reeca1(p) => p,
            Self::Reecb1(p) => p,
        }
    }
    /// As [`Converter::unsupported`].
    pub fn unsupported(&self) -> Option<&'static str> {
        match self {
            Self::Reeca1(p) if p.ireg != 0 => Some(REMOTE_IREG),
            Self::Reeca1(p) => p.unsupported(),
            Self::Reecb1(p) if p.ireg != 0 => Some(REMOTE_IREG),
            Self::Reecb1(_) => None,
        }
    }
}

impl PlantControl {
    pub fn model(&self) -> &dyn PlantControlModel {
        match self {
            Self::Repca1(p) => p,
        }
    }
    /// As [`Converter::unsupported`].
    pub fn unsupported(&self) -> Option<&'static str> {
        match self {
            Self::Repca1(p) if p.brch_from != 0 || p.brch_to != 0 => {
                Some("branch measurement (FROMBUS/TOBUS) is not supported yet; set them to 0")
            }
            Self::Repca1(_) => None,
        }
    }
}
