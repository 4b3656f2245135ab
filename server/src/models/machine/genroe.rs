//! GENROE: round-rotor synchronous machine with exponential saturation (PSS/E Model Library: GENROE; docs/models.md#genroe).
//! The record, the states and every equation are GENROU's (`genrou.rs`); only the saturation
//! curve differs: `SE(x) = B·x^A` through (1.0, S(1.0)) and (1.2, S(1.2))
//! ([`ExponentialSaturation`](crate::models::blocks::ExponentialSaturation)) instead of the
//! quadratic one. The equations are not written twice: this model runs GENROU's with that curve.
//!
//! Network: a Norton source E'' behind Ra + jX'' (Ra = ZR of the RAW ZSORCE, X'' = the DYR X''d),
//! exactly as GENROU.

use faer::c64;

use crate::models::blocks::MachineSaturation;
use crate::models::interface::{DynamicModel, MachineInit, MachineModel, MachineOutputs, NortonSource};
use crate::models::params::dyr_params;

use super::genrou::{GenrouConsts, GenrouParams, STATES};
use crate::models::params::{CheckParams, ParamError};

dyr_params! {
    /// GENROE: round-rotor synchronous machine with exponential saturation (PSS/E Model Library: GENROE; docs/models.md#genroe).
    /// The record layout is GENROU's. Reactances are pu on MBASE; X''q = X''d = ZX of ZSORCE.
    pub struct GenroeParams = "GENROE" {
        icons {}
        cons {
            /// d-axis transient open-circuit time constant, s (> 0).
            tpdo = "T'do",
            /// d-axis subtransient open-circuit time constant, s (> 0).
            tppdo = "T''do",
            /// q-axis transient open-circuit time constant, s (> 0).
            tpqo = "T'qo",
            /// q-axis subtransient open-circuit time constant, s (> 0).
            tppqo = "T''qo",
            /// inertia constant, MW·s/MVA on MBASE.
            h = "H",
            /// speed damping, pu on MBASE.
            d = "D",
            /// d-axis synchronous reactance, pu on MBASE.
            xd = "Xd",
            /// q-axis synchronous reactance, pu on MBASE.
            xq = "Xq",
            /// d-axis transient reactance, pu on MBASE.
            xpd = "X'd",
            /// q-axis transient reactance, pu on MBASE.
            xpq = "X'q",
            /// subtransient reactance (= X''q), pu on MBASE.
            xppd = "X''d",
            /// stator leakage reactance, pu on MBASE.
            xl = "Xl",
            /// saturation factor at 1.0 pu flux.
            s10 = "S(1.0)",
            /// saturation factor at 1.2 pu flux.
            s12 = "S(1.2)",
        }
    }
}

impl CheckParams for GenroeParams {
    /// GENROU's checks: the record is the same (only the saturation differs).
    fn check(&self) -> Result<(), ParamError> {
        self.round_rotor().check_round_rotor(Self::NAME)
    }
}

/// GENROU's parameters and constants with GENROE's exponential curve: what the step loop calls
/// GENROU's `*_with` equations with (computed once per unit, [`GenroeParams::consts`]).
#[derive(Debug, Clone, PartialEq)]
pub struct GenroeConsts {
    pub(crate) machine: GenrouParams,
    pub(crate) consts: GenrouConsts,
}

impl GenroeParams {
    /// The same record read as GENROU's (the two layouts are identical).
    fn round_rotor(&self) -> GenrouParams {
        GenrouParams {
            tpdo: self.tpdo,
            tppdo: self.tppdo,
            tpqo: self.tpqo,
            tppqo: self.tppqo,
            h: self.h,
            d: self.d,
            xd: self.xd,
            xq: self.xq,
            xpd: self.xpd,
            xpq: self.xpq,
            xppd: self.xppd,
            xl: self.xl,
            s10: self.s10,
            s12: self.s12,
        }
    }

    /// GENROU's equations with the exponential saturation curve (S(1.0) ≤ 0 or S(1.2) ≤ 0: none).
    pub fn consts(&self) -> GenroeConsts {
        let machine = self.round_rotor();
        let consts = machine.consts_with_saturation(MachineSaturation::exponential(self.s10, self.s12));
        GenroeConsts { machine, consts }
    }
}

impl DynamicModel for GenroeParams {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        STATES
    }
}

/// GENROU's equations (see the doc comment on its `MachineModel` implementation) with
/// `Sat = SE_e(|ψ''|) = S(1.0)·|ψ''|^A`; the initialisation is GENROU's closed form with that
/// curve (`k = 1 + SE_e(|ψ''|)·γqd`). States as GENROU: δ, Δω, E'q, ψkd, ψkq, E'd.
impl MachineModel for GenroeParams {
    fn source_impedance(&self, zsorce: c64) -> c64 {
        c64::new(zsorce.re, self.xppd)
    }

    fn init(&self, zsorce: c64, v: c64, i: c64, x: &mut [f64]) -> MachineInit {
        let c = self.consts();
        c.machine.init_with(&c.consts, zsorce, v, i, x)
    }

    fn norton_source(&self, _zsorce: c64, x: &[f64]) -> NortonSource {
        let c = self.consts();
        c.machine.norton_source_with(&c.consts, x)
    }

    fn outputs_at(&self, zsorce: c64, source: &NortonSource, x: &[f64], v: c64) -> MachineOutputs {
        let c = self.consts();
        c.machine.outputs_at_with(&c.consts, super::stator_admittance(self.source_impedance(zsorce)), source, x, v)
    }

    fn derivatives(&self, x: &[f64], out: &MachineOutputs, efd: f64, pmech: f64, omega0: f64, dx: &mut [f64]) {
        let c = self.consts();
        c.machine.derivatives_with(&c.consts, x, out, efd, pmech, omega0, dx);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::machine::test_support::{check_equilibrium, delta0_deg, operating_point, psse_case, validation_dir};
    use crate::models::params::test_util::parse_one;
    use crate::models::{MachineParams, ModelParams};

    /// From shared/validation/psse/GENROE/ThreeBus_GENROE.dyr.
    const RECORD: &str = r#"    102 'GENROE' 1     8.0000      0.30000E-01  0.40000      0.50000E-01
          6.1750      0.50000E-01   1.8000       1.7000      0.30000
         0.55000      0.25000      0.20000      0.03920      0.2672      /"#;

    fn record() -> GenroeParams {
        let ModelParams::Machine(MachineParams::Genroe(p)) = parse_one(RECORD) else {
            panic!("not a GENROE record");
        };
        p
    }

    const OMEGA0: f64 = 2.0 * std::f64::consts::PI * 60.0;

    #[test]
    fn parses_a_real_record() {
        let p = record();
        assert_eq!((GenroeParams::ICON_COUNT, GenroeParams::CON_COUNT), (0, 14));
        assert_eq!((p.tpdo, p.h, p.xppd, p.s10, p.s12), (8.0, 6.175, 0.25, 0.0392, 0.2672));
    }

    #[test]
    fn initialises_at_equilibrium_with_zero_derivatives() {
        let (v, i) = operating_point();
        let p = record();
        for zsorce in [c64::new(0.0, p.xppd), c64::new(0.003, p.xppd)] {
            let (x, init, out) = check_equilibrium(&p, zsorce, v, i);
            assert!((out.telec - init.pmech0).abs() < 1e-12);
            assert!((out.xadifd - init.efd0).abs() < 1e-12);
            assert!(x[0].to_degrees() > 10.0 && x[0].to_degrees() < 90.0);
        }
        // The exponential curve has no knee: at |ψ''| ≈ 1.1 it needs a different field current
        // than GENROU with the same data, so the two models are not interchangeable.
        let zs = c64::new(0.0, p.xppd);
        let e_exp = check_equilibrium(&p, zs, v, i).1.efd0;
        let e_quad = check_equilibrium(&p.round_rotor(), zs, v, i).1.efd0;
        assert!((e_exp - e_quad).abs() > 1e-3, "{e_exp} vs {e_quad}");
    }

    #[test]
    fn step_response_at_t0() {
        let p = record();
        let (v, i) = operating_point();
        let (x, init, out) = check_equilibrium(&p, c64::new(0.0, p.xppd), v, i);
        let mut dx = vec![0.0; STATES.len()];
        p.derivatives(&x, &out, init.efd0 + 0.1, init.pmech0, OMEGA0, &mut dx);
        assert!((dx[2] - 0.1 / p.tpdo).abs() < 1e-12, "{}", dx[2]);
        for k in [0, 1, 3, 4, 5] {
            assert!(dx[k].abs() < 1e-10, "{}: {}", STATES[k], dx[k]);
        }
        p.derivatives(&x, &out, init.efd0, init.pmech0 + 0.1, OMEGA0, &mut dx);
        assert!((dx[1] - 0.1 / (2.0 * p.h)).abs() < 1e-12, "{}", dx[1]);
    }

    #[test]
    fn family_enum_dispatch_matches_the_trait() {
        let p = record();
        let m = MachineParams::Genroe(p.clone());
        assert_eq!(m.model().model_name(), "GENROE");
        assert_eq!(m.model().n_states(), 6);
        let (v, i) = operating_point();
        let zs = c64::new(0.0, p.xppd);
        let (x, init, out) = check_equilibrium(&p, zs, v, i);
        let c = m.consts();
        let src = m.norton_source_with(&c, zs, &x, v);
        assert_eq!(src.e, p.norton_voltage(zs, &x));
        let out2 = m.outputs_at_with(&c, zs, crate::models::machine::stator_admittance(p.source_impedance(zs)), &src, &x, v);
        assert_eq!((out2.telec, out2.xadifd), (out.telec, out.xadifd));
        let (mut d1, mut d2) = (vec![0.0; 6], vec![0.0; 6]);
        m.derivatives_with(&c, &x, &out2, init.efd0 + 0.1, init.pmech0, OMEGA0, &mut d1);
        p.derivatives(&x, &out, init.efd0 + 0.1, init.pmech0, OMEGA0, &mut d2);
        assert_eq!(d1, d2);
    }

    /// PSS/E's initial rotor angle of the three-bus GENROE case.
    #[test]
    fn delta0_matches_psse() {
        let Some(dir) = validation_dir() else { return };
        let case = psse_case(&dir.join("GENROE"), "ThreeBusMulti.raw", "ThreeBus_GENROE.dyr", "TEST_GENROE.csv", 102);
        assert!(matches!(case.model, MachineParams::Genroe(_)));
        let d = delta0_deg(&case);
        eprintln!("GENROE: delta0 {d:.5} deg, PSS/E {:.4} deg", case.delta0_deg);
        assert!((d - case.delta0_deg).abs() < 1e-3, "{d} vs PSS/E {}", case.delta0_deg);
    }
}
