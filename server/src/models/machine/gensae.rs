//! GENSAE: salient-pole synchronous machine with exponential saturation (PSS/E Model Library: GENSAE; docs/models.md#gensae).
//! The record and the states are GENSAL's (`gensal.rs`), and so are the stator, the swing
//! equation and the d-axis circuits. Saturation differs in both curve and place: the
//! exponential `SE(x) = B·x^A` of |ψ''| multiplies E''q in XadIfd and adds `Sat·γqd·E''d` to the
//! q-axis subtransient equation (GENSAL saturates on E'q, d axis only). GENSAL's code runs with
//! that saturation ([`SalientSaturation::AirGap`]); nothing is written twice.
//!
//! Network: a Norton source E'' behind Ra + jX'' (Ra = ZR of the RAW ZSORCE, X'' = the DYR X''d),
//! exactly as GENSAL.

use faer::c64;

use crate::models::blocks::MachineSaturation;
use crate::models::interface::{DynamicModel, MachineInit, MachineModel, MachineOutputs, NortonSource};
use crate::models::params::dyr_params;

use super::gensal::{GensalParams, SalientSaturation, STATES};
use crate::models::params::{CheckParams, ParamError};

dyr_params! {
    /// GENSAE: salient-pole synchronous machine with exponential saturation (PSS/E Model Library: GENSAE; docs/models.md#gensae).
    /// The record layout is GENSAL's. Reactances are pu on MBASE; X''q = X''d = ZX of ZSORCE.
    pub struct GensaeParams = "GENSAE" {
        icons {}
        cons {
            /// d-axis transient open-circuit time constant, s (> 0).
            tpdo = "T'do",
            /// d-axis subtransient open-circuit time constant, s (> 0).
            tppdo = "T''do",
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

impl CheckParams for GensaeParams {
    /// GENSAL's checks: the record is the same (only the saturation differs).
    fn check(&self) -> Result<(), ParamError> {
        self.salient_pole().check_salient_pole(Self::NAME)
    }
}

impl GensaeParams {
    /// The same record read as GENSAL's (the two layouts are identical).
    fn salient_pole(&self) -> GensalParams {
        GensalParams {
            tpdo: self.tpdo,
            tppdo: self.tppdo,
            tppqo: self.tppqo,
            h: self.h,
            d: self.d,
            xd: self.xd,
            xq: self.xq,
            xpd: self.xpd,
            xppd: self.xppd,
            xl: self.xl,
            s10: self.s10,
            s12: self.s12,
        }
    }

    /// The exponential curve on |ψ''| (S(1.0) ≤ 0 or S(1.2) ≤ 0: none).
    fn saturation(&self) -> SalientSaturation {
        SalientSaturation::AirGap(MachineSaturation::exponential(self.s10, self.s12))
    }
}

impl DynamicModel for GensaeParams {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        STATES
    }
}

/// GENSAE equations (PSS/E Model Library: GENSAE; docs/models.md#gensae; states δ, Δω, E'q, ψkd, E''d as GENSAL):
/// ```text
/// E''q   = γd1·E'q + (1−γd1)·ψkd          Sat = S(1.0)·|ψ''|^A,  |ψ''| = |E''d + jE''q|
/// XadIfd = E'q + (Xd−X'd)·[id + γd2·(E'q − ψkd − (X'd−Xl)·id)] + Sat·E''q
/// dE''d/dt = (−E''d + (Xq−X'')·iq − Sat·γqd·E''d)/T''qo        γqd = (Xq−Xl)/(Xd−Xl)
/// ```
/// the rest as GENSAL. Init: `δ = arg((1 + Sat0·γqd)·ψ'' + j(Xq−X'')·I)`, Sat0 = SE(|V + Zs·I|).
impl MachineModel for GensaeParams {
    fn source_impedance(&self, zsorce: c64) -> c64 {
        c64::new(zsorce.re, self.xppd)
    }

    fn init(&self, zsorce: c64, v: c64, i: c64, x: &mut [f64]) -> MachineInit {
        self.salient_pole().init_with(&self.saturation(), zsorce, v, i, x)
    }

    fn norton_source(&self, zsorce: c64, x: &[f64]) -> NortonSource {
        self.salient_pole().norton_source(zsorce, x)
    }

    fn outputs_at(&self, zsorce: c64, source: &NortonSource, x: &[f64], v: c64) -> MachineOutputs {
        self.salient_pole().outputs_at_with(&self.saturation(), super::stator_admittance(self.source_impedance(zsorce)), source, x, v)
    }

    fn derivatives(&self, x: &[f64], out: &MachineOutputs, efd: f64, pmech: f64, omega0: f64, dx: &mut [f64]) {
        self.salient_pole().derivatives_of(x, out, efd, pmech, omega0, dx);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::machine::test_support::{check_equilibrium, delta0_deg, operating_point, psse_case, validation_dir};
    use crate::models::machine::to_dq;
    use crate::models::params::test_util::parse_one;
    use crate::models::{MachineParams, ModelParams};

    /// From shared/validation/psse/GENSAE/ThreeBus_GENSAE.dyr.
    const RECORD: &str = r#"102 'GENSAE'  1     5.0000      0.50000E-01  0.20000       5.0000
        0.0000       1.0000      0.75000      0.40000      0.25000
        0.10000      0.11000      0.62000    /"#;

    fn record() -> GensaeParams {
        let ModelParams::Machine(MachineParams::Gensae(p)) = parse_one(RECORD) else {
            panic!("not a GENSAE record");
        };
        p
    }

    const OMEGA0: f64 = 2.0 * std::f64::consts::PI * 60.0;

    #[test]
    fn parses_a_real_record() {
        let p = record();
        assert_eq!((GensaeParams::ICON_COUNT, GensaeParams::CON_COUNT), (0, 12));
        assert_eq!((p.tpdo, p.tppqo, p.xq, p.s10, p.s12), (5.0, 0.2, 0.75, 0.11, 0.62));
    }

    #[test]
    fn initialises_at_equilibrium_with_zero_derivatives() {
        let (v, i) = operating_point();
        let p = record();
        for zsorce in [c64::new(0.0, p.xppd), c64::new(0.003, p.xppd)] {
            let (x, init, out) = check_equilibrium(&p, zsorce, v, i);
            assert!((out.telec - init.pmech0).abs() < 1e-12);
            assert!((out.xadifd - init.efd0).abs() < 1e-12);
            // The q-axis steady state with saturation: (1 + Sat·γqd)·E''d = (Xq − X'')·iq.
            let iq = to_dq(i, x[0]).im;
            assert!(out.xaqi1q.abs() > 1e-4, "{}", out.xaqi1q);
            assert!((x[4] + out.xaqi1q - (p.xq - p.xppd) * iq).abs() < 1e-12);
        }
        // Without saturation GENSAE is GENSAL.
        let lin = GensaeParams { s10: 0.0, ..p.clone() };
        let zs = c64::new(0.0, p.xppd);
        let (xa, ia, _) = check_equilibrium(&lin, zs, v, i);
        let (xb, ib, _) = check_equilibrium(&GensalParams { s10: 0.0, ..p.salient_pole() }, zs, v, i);
        assert_eq!((xa, ia.efd0), (xb, ib.efd0));
    }

    #[test]
    fn step_response_at_t0() {
        let p = record();
        let (v, i) = operating_point();
        let (x, init, out) = check_equilibrium(&p, c64::new(0.0, p.xppd), v, i);
        let mut dx = vec![0.0; STATES.len()];
        p.derivatives(&x, &out, init.efd0 + 0.1, init.pmech0, OMEGA0, &mut dx);
        assert!((dx[2] - 0.1 / p.tpdo).abs() < 1e-12, "{}", dx[2]);
        for k in [0, 1, 3, 4] {
            assert!(dx[k].abs() < 1e-10, "{}: {}", STATES[k], dx[k]);
        }
        p.derivatives(&x, &out, init.efd0, init.pmech0 + 0.1, OMEGA0, &mut dx);
        assert!((dx[1] - 0.1 / (2.0 * p.h)).abs() < 1e-12, "{}", dx[1]);
    }

    /// PSS/E's initial rotor angle of the three-bus GENSAE case.
    #[test]
    fn delta0_matches_psse() {
        let Some(dir) = validation_dir() else { return };
        let case = psse_case(&dir.join("GENSAE"), "ThreeBusMulti.raw", "ThreeBus_GENSAE.dyr", "TEST_GENSAE.csv", 102);
        assert!(matches!(case.model, MachineParams::Gensae(_)));
        let d = delta0_deg(&case);
        eprintln!("GENSAE: delta0 {d:.5} deg, PSS/E {:.4} deg", case.delta0_deg);
        assert!((d - case.delta0_deg).abs() < 1e-3, "{d} vs PSS/E {}", case.delta0_deg);
    }
}
