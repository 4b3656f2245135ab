//! Excitation system models (they write the machine's field voltage EFD).
//!
//! One file per PSS/E model; the family enum below has one variant per model.
//!
//! Initial limit checks: every exciter's `init` reports each violated bound together with the
//! parameter it comes from (`check_limit_fields`, including scaled and affine bounds such as
//! VRMAX·ETERM0 or ETERM0·VRMAX − KC·XADIFD0), so the engine's "widen the violated bound"
//! policy ([`crate::dynamics::InitialLimitPolicy::Widen`]) resolves it. The only bounds without a
//! parameter are "VB > 0" (ESST4B, EXPIC1: the source cannot supply any field voltage) and the DC
//! exciters' limits under the VRMAX = 0 rule (computed from the saturation data); those stay
//! in the unresolved list.

mod common;
pub mod esac1a;
pub mod esac6a;
pub mod esdc1a;
pub mod esdc2a;
pub mod esst4b;
pub mod exac1;
pub mod exac2;
pub mod expic1;
pub mod exst1;
pub mod ieeet1;
pub mod scrx;
pub mod sexs;

pub use esac1a::Esac1aParams;
pub use esac6a::Esac6aParams;
pub use esdc1a::Esdc1aParams;
pub use esdc2a::Esdc2aParams;
pub use esst4b::Esst4bParams;
pub use exac1::Exac1Params;
pub use exac2::Exac2Params;
pub use expic1::Expic1Params;
pub use exst1::Exst1Params;
pub use ieeet1::Ieeet1Params;
pub use scrx::ScrxParams;
pub use sexs::SexsParams;

use crate::models::params::family_enum;

family_enum! {
    /// Parameters of one exciter model, one variant per PSS/E model.
    pub enum ExciterParams => Exciter {
        /// IEEET1: IEEE 1968 type 1 (DC exciter).
        Ieeet1(Ieeet1Params),
        /// ESDC1A: IEEE 421.5 DC1A.
        Esdc1a(Esdc1aParams),
        /// ESDC2A: IEEE 421.5 DC2A.
        Esdc2a(Esdc2aParams),
        /// EXAC1: IEEE 1981 type AC1.
        Exac1(Exac1Params),
        /// EXAC2: IEEE 1981 type AC2.
        Exac2(Exac2Params),
        /// ESAC1A: IEEE 421.5 AC1A.
        Esac1a(Esac1aParams),
        /// ESAC6A: IEEE 421.5 AC6A.
        Esac6a(Esac6aParams),
        /// ESST4B: IEEE 421.5 ST4B.
        Esst4b(Esst4bParams),
        /// EXPIC1: proportional/integral exciter.
        Expic1(Expic1Params),
        /// SCRX: bus- or solid-fed static exciter.
        Scrx(ScrxParams),
        /// SEXS: simplified excitation system.
        Sexs(SexsParams),
        /// EXST1: IEEE 1981 type ST1.
        Exst1(Exst1Params),
    }
}

use crate::models::interface::{DynamicModel, ExciterInputs, ExciterModel};

/// `each_exciter!(params, p => expr)`: `expr` for the model inside, by static dispatch.
macro_rules! each_exciter {
    ($params:expr, $p:ident => $e:expr) => {
        match $params {
            ExciterParams::Ieeet1($p) => $e,
            ExciterParams::Esdc1a($p) => $e,
            ExciterParams::Esdc2a($p) => $e,
            ExciterParams::Exac1($p) => $e,
            ExciterParams::Exac2($p) => $e,
            ExciterParams::Esac1a($p) => $e,
            ExciterParams::Esac6a($p) => $e,
            ExciterParams::Esst4b($p) => $e,
            ExciterParams::Expic1($p) => $e,
            ExciterParams::Scrx($p) => $e,
            ExciterParams::Sexs($p) => $e,
            ExciterParams::Exst1($p) => $e,
        }
    };
}

/// Constants derived from an exciter's parameters once ([`ExciterParams::consts`]).
#[derive(Debug, Clone, PartialEq)]
pub enum ExciterConsts {
    None,
    Ieeet1(ieeet1::Ieeet1Consts),
    Exac2(exac2::Exac2Consts),
}

impl ExciterParams {
    /// The constants the model derives from its parameters, for
    /// [`Self::efd_and_derivatives_with`] (IEEET1's saturation curve and regulator limits).
    pub fn consts(&self) -> ExciterConsts {
        match self {
            Self::Ieeet1(p) => ExciterConsts::Ieeet1(p.consts()),
            Self::Exac2(p) => ExciterConsts::Exac2(p.consts()),
            _ => ExciterConsts::None,
        }
    }

    /// `c` is `self.consts()`, computed once per unit.
    #[inline]
    pub fn efd_and_derivatives_with(&self, c: &ExciterConsts, x: &[f64], inputs: &ExciterInputs, dx: &mut [f64]) -> f64 {
        match (self, c) {
            (Self::Ieeet1(p), ExciterConsts::Ieeet1(c)) => p.efd_and_derivatives_with(c, x, inputs, dx),
            (Self::Exac2(p), ExciterConsts::Exac2(c)) => {
                p.derivatives_with(c, x, inputs, dx);
                p.efd(x, inputs)
            }
            _ => self.efd_and_derivatives(x, inputs, dx),
        }
    }

    /// [`ExciterModel::derivatives`] with `c = self.consts()` (the sub-stepped exciters' calls).
    #[inline]
    pub fn derivatives_with(&self, c: &ExciterConsts, x: &[f64], inputs: &ExciterInputs, dx: &mut [f64]) {
        match (self, c) {
            (Self::Ieeet1(p), ExciterConsts::Ieeet1(c)) => p.derivatives_with(c, x, inputs, dx),
            (Self::Exac2(p), ExciterConsts::Exac2(c)) => p.derivatives_with(c, x, inputs, dx),
            _ => each_exciter!(self, p => p.derivatives(x, inputs, dx)),
        }
    }

    /// [`ExciterModel::efd_lagged_and_derivatives`] with `c = self.consts()`.
    #[inline]
    pub fn efd_lagged_and_derivatives_with(
        &self,
        c: &ExciterConsts,
        x: &[f64],
        now: &ExciterInputs,
        lagged: &ExciterInputs,
        dx: &mut [f64],
    ) -> f64 {
        match (self, c) {
            (Self::Ieeet1(p), ExciterConsts::Ieeet1(c)) => {
                p.efd_and_derivatives_with(c, x, now, dx);
                p.efd(x, lagged)
            }
            (Self::Exac2(p), ExciterConsts::Exac2(c)) => {
                p.derivatives_with(c, x, now, dx);
                p.efd(x, lagged)
            }
            _ => each_exciter!(self, p => p.efd_lagged_and_derivatives(x, now, lagged, dx)),
        }
    }

    // The step loop's calls, by static dispatch (see `MachineParams::outputs_at`).

    #[inline]
    pub fn efd_and_derivatives(&self, x: &[f64], inputs: &ExciterInputs, dx: &mut [f64]) -> f64 {
        each_exciter!(self, p => p.efd_and_derivatives(x, inputs, dx))
    }
    #[inline]
    pub fn efd(&self, x: &[f64], inputs: &ExciterInputs) -> f64 {
        each_exciter!(self, p => p.efd(x, inputs))
    }
    #[inline]
    pub fn enforce_limits(&self, x: &mut [f64]) {
        each_exciter!(self, p => p.enforce_limits(x))
    }

    /// The model's dynamics (every exciter in the family is implemented in full, so this cannot
    /// fail; a model added to the enum must come with its equations).
    pub fn model(&self) -> &dyn ExciterModel {
        each_exciter!(self, p => p as &dyn ExciterModel)
    }
}

#[cfg(test)]
mod tests {
    use super::ExciterParams;
    use crate::models::{lookup, ModelParams};

    /// Every exciter of the registry, built from the registry's sample values.
    fn sample_exciters() -> impl Iterator<Item = (&'static str, ExciterParams)> {
        crate::models::REGISTRY.iter().filter(|e| e.family == crate::models::ModelFamily::Exciter).map(|e| {
            let ModelParams::Exciter(p) = (lookup(e.name).unwrap().build)(&crate::models::tests::sample_values(e)).unwrap() else {
                panic!("{} is not an exciter", e.name);
            };
            (e.name, p)
        })
    }

    #[test]
    fn every_exciter_has_dynamics_with_named_states() {
        for (name, p) in sample_exciters() {
            let m = p.model();
            assert_eq!(m.model_name(), name);
            assert!(m.n_states() > 0);
        }
    }

    #[test]
    fn every_exciter_shares_its_evaluations_to_the_bit() {
        use super::common::test_util::{assert_shared_evaluations_match, efd_and_dx_bits, inputs, moved_point};
        for (name, p) in sample_exciters() {
            let m = p.model();
            let mut x = vec![0.0; m.n_states()];
            let mut lagged = inputs(2.0);
            lagged.vref = m.init(2.0, &lagged, &mut x, &mut Vec::new());
            let (x, now, lagged) = moved_point(&x, &lagged);
            assert_shared_evaluations_match(m, &x, &now, &lagged);
            // The family's form with the prepared constants (IEEET1's) too.
            let mut dx = vec![f64::NAN; m.n_states()];
            let mut dx_apart = vec![f64::NAN; m.n_states()];
            let efd = p.efd_lagged_and_derivatives_with(&p.consts(), &x, &now, &lagged, &mut dx);
            m.derivatives(&x, &now, &mut dx_apart);
            assert_eq!(efd_and_dx_bits(efd, &dx), efd_and_dx_bits(m.efd(&x, &lagged), &dx_apart), "{name}");
        }
    }
}
