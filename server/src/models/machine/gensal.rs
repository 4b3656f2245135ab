//! GENSAL: salient-pole synchronous machine, quadratic saturation on the d axis
//! (PSS/E Model Library: GENSAL; docs/models.md#gensal). Reactances are pu on MBASE; X''q = X''d = ZX.
//! The state layout, initialisation and equations follow the parameters below.

use faer::c64;

use crate::models::blocks::{MachineSaturation, QuadraticSaturation};
use crate::models::interface::{DynamicModel, MachineInit, MachineModel, MachineOutputs, NortonSource, StateLimits};
use crate::models::params::dyr_params;

use super::{rotor_frame, stator_admittance, stator_outputs, to_dq, DELTA, SPEED_DEV};
use crate::models::params::{at_least, greater, positive, CheckParams, ParamError};

dyr_params! {
    /// GENSAL: salient-pole synchronous machine, quadratic saturation on the d axis
    /// (PSS/E Model Library: GENSAL; docs/models.md#gensal). Reactances are pu on MBASE; X''q = X''d = ZX.
    pub struct GensalParams = "GENSAL" {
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

impl GensalParams {
    /// The checks of a salient-pole record (GENSAL's layout, also GENSAE's), reported under `m`.
    pub(crate) fn check_salient_pole(&self, m: &'static str) -> Result<(), ParamError> {
        positive(m, "H", self.h, "the swing equation divides by 2H")?;
        positive(m, "T'do", self.tpdo, "the field winding's lag")?;
        positive(m, "T''do", self.tppdo, "the d-axis damper lag")?;
        positive(m, "T''qo", self.tppqo, "the q-axis damper lag")?;
        greater(m, ("X'd", self.xpd), ("Xl", self.xl), "the flux coefficients divide by X'd − Xl")?;
        at_least(m, ("Xd", self.xd), ("X'd", self.xpd), "a machine reactance ordering")?;
        at_least(m, ("X'd", self.xpd), ("X''d", self.xppd), "a machine reactance ordering")?;
        greater(m, ("Xd", self.xd), ("Xl", self.xl), "the q-axis coefficient divides by Xd − Xl")?;
        Ok(())
    }
}

impl CheckParams for GensalParams {
    /// What the equations cannot run with (see the doc comments of the fields).
    fn check(&self) -> Result<(), ParamError> {
        self.check_salient_pole(Self::NAME)
    }
}

/// State names; δ and Δω first as in every machine (see `machine/mod.rs`).
pub const STATES: &[&str] = &["delta", "speed_dev", "epq", "psikd", "eppd"];

const EPQ: usize = 2;
const PSIKD: usize = 3;
const EPPD: usize = 4;

/// The algebraic quantities at one point.
struct Air {
    xadifd: f64,
    telec: f64,
    /// The q-axis saturation term of dE''d/dt (GENSAE's `Sat·γqd·E''d`; 0 for GENSAL).
    q_sat: f64,
}

/// Where a salient-pole machine saturates; GENSAL and GENSAE share every other equation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SalientSaturation {
    /// GENSAL: `SE(E'q)·E'q` added to XadIfd, d axis only (quadratic curve).
    Field(Option<QuadraticSaturation>),
    /// GENSAE: `Sat = SE(|ψ''|)` multiplies E''q in XadIfd and `γqd·E''d` in the q-axis
    /// subtransient equation (PSS/E Model Library: GENSAE; docs/models.md#gensae).
    AirGap(Option<MachineSaturation>),
}

impl GensalParams {
    /// γd1 = (X''−Xl)/(X'd−Xl), γd2 = (X'd−X'')/(X'd−Xl)².
    fn gammas(&self) -> (f64, f64) {
        let xpp = self.xppd;
        ((xpp - self.xl) / (self.xpd - self.xl), (self.xpd - xpp) / (self.xpd - self.xl).powi(2))
    }

    fn sat(&self) -> Option<QuadraticSaturation> {
        QuadraticSaturation::from_points(1.0, self.s10, 1.2, self.s12)
    }

    /// The saturation the equations use, computed once per unit ([`super::MachineConsts`]).
    pub(crate) fn saturation(&self) -> SalientSaturation {
        SalientSaturation::Field(self.sat())
    }

    /// `γqd = (Xq − Xl)/(Xd − Xl)`, which refers d-axis saturation to the q axis (GENSAE).
    fn gamma_qd(&self) -> f64 {
        (self.xq - self.xl) / (self.xd - self.xl)
    }

    /// E''d + jE''q from the states.
    fn epp_dq(&self, x: &[f64]) -> c64 {
        let (gd1, _) = self.gammas();
        c64::new(x[EPPD], gd1 * x[EPQ] + (1.0 - gd1) * x[PSIKD])
    }

    fn air(&self, sat: &SalientSaturation, x: &[f64], i_dq: c64) -> Air {
        let (_, gd2) = self.gammas();
        let epp = self.epp_dq(x);
        let (id, iq) = (i_dq.re, i_dq.im);
        let (d_sat, q_sat) = match sat {
            SalientSaturation::Field(s) => (s.as_ref().map_or(0.0, |s| s.excess(x[EPQ])), 0.0),
            SalientSaturation::AirGap(s) => {
                let f = s.as_ref().map_or(0.0, |s| s.factor(epp.norm()));
                (f * epp.im, f * self.gamma_qd() * epp.re)
            }
        };
        let xadifd = x[EPQ] + (self.xd - self.xpd) * (id + gd2 * (x[EPQ] - x[PSIKD] - (self.xpd - self.xl) * id)) + d_sat;
        Air { xadifd, telec: epp.im * iq + epp.re * id, q_sat }
    }

    /// [`MachineModel::init`] with saturation `sat`. The q-axis steady state is
    /// `k·E''d = (Xq − X'')·iq` with `k = 1 + Sat0·γqd` for GENSAE, `k = 1` for GENSAL.
    pub(crate) fn init_with(&self, sat: &SalientSaturation, zsorce: c64, v: c64, i: c64, x: &mut [f64]) -> MachineInit {
        let (gd1, _) = self.gammas();
        let psi_pp = v + self.source_impedance(zsorce) * i;
        // q-axis position: k·E''d = (Xq − X'')·iq (dE''d/dt = 0).
        let delta = match sat {
            SalientSaturation::Field(_) => (psi_pp + c64::new(0.0, self.xq - self.xppd) * i).arg(),
            SalientSaturation::AirGap(s) => {
                let k = 1.0 + s.as_ref().map_or(0.0, |s| s.factor(psi_pp.norm())) * self.gamma_qd();
                (k * psi_pp + c64::new(0.0, self.xq - self.xppd) * i).arg()
            }
        };
        let i_dq = to_dq(i, delta);
        let epp = to_dq(psi_pp, delta);
        let id = i_dq.re;
        let psikd = epp.im - gd1 * (self.xpd - self.xl) * id;
        x[DELTA] = delta;
        x[SPEED_DEV] = 0.0;
        x[PSIKD] = psikd;
        x[EPQ] = psikd + (self.xpd - self.xl) * id;
        x[EPPD] = epp.re;
        let a = self.air(sat, x, i_dq);
        MachineInit { efd0: a.xadifd, pmech0: a.telec }
    }

    /// [`MachineModel::outputs_at`] with saturation `sat`.
    /// `ys` is [`stator_admittance`] of [`MachineModel::source_impedance`].
    pub(crate) fn outputs_at_with(&self, sat: &SalientSaturation, ys: c64, source: &NortonSource, x: &[f64], v: c64) -> MachineOutputs {
        let mut out = stator_outputs(source.e, ys, v, x);
        out.i_dq = out.i * source.rotor.conj();
        let a = self.air(sat, x, out.i_dq);
        out.telec = a.telec;
        out.xadifd = a.xadifd;
        // The q-axis saturation term travels in the q-axis slot GENROU uses for XaqI1q.
        out.xaqi1q = a.q_sat;
        out
    }

    /// [`MachineModel::derivatives`]; `out.xaqi1q` carries the q-axis saturation term from
    /// [`Self::outputs_at_with`].
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn derivatives_of(&self, x: &[f64], out: &MachineOutputs, efd: f64, pmech: f64, omega0: f64, dx: &mut [f64]) {
        // The air-gap quantities at this state are in `out` (from `outputs_at`).
        let (id, iq) = (out.i_dq.re, out.i_dq.im);
        let dw = x[SPEED_DEV];
        dx[DELTA] = omega0 * dw;
        dx[SPEED_DEV] = ((pmech - self.d * dw) / (1.0 + dw) - out.telec) / (2.0 * self.h);
        dx[EPQ] = (efd - out.xadifd) / self.tpdo;
        dx[PSIKD] = (x[EPQ] - x[PSIKD] - (self.xpd - self.xl) * id) / self.tppdo;
        dx[EPPD] = (-x[EPPD] + (self.xq - self.xppd) * iq - out.xaqi1q) / self.tppqo;
    }
}

impl DynamicModel for GensalParams {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        STATES
    }
    fn state_limits(&self) -> Option<StateLimits> {
        Some(StateLimits::NONE)
    }
}

/// GENSAL equations (docs/models.md#swing-equation, docs/models.md#gensal; confirmed against PSS/E traces).
///
/// States ([`STATES`]): δ (rad), Δω (pu), E'q, ψkd, E''d (pu). There is no q-axis transient
/// circuit.
///
/// With X'' = X''d = X''q, `γd1 = (X''−Xl)/(X'd−Xl)`, `γd2 = (X'd−X'')/(X'd−Xl)²` and the dq frame
/// of docs/models.md#per-unit-and-signs:
/// ```text
/// E''q   = γd1·E'q + (1−γd1)·ψkd            (E''d is a state)
/// XadIfd = E'q + (Xd−X'd)·[id + γd2·(E'q − ψkd − (X'd−Xl)·id)] + SE(E'q)·E'q
/// TELEC  = E''q·iq + E''d·id
/// dδ/dt    = ω0·Δω
/// dΔω/dt   = [(PMECH − D·Δω)/(1 + Δω) − TELEC] / (2H)
/// dE'q/dt  = (EFD − XadIfd)/T'do
/// dψkd/dt  = (E'q − ψkd − (X'd−Xl)·id)/T''do
/// dE''d/dt = (−E''d + (Xq−X'')·iq)/T''qo
/// ```
/// Decisions: saturation is a function of E'q and multiplies E'q, d axis only (PSS/E; docs/models.md#validation shows
/// |ψ''| or ψ''d as argument is far off). `SE(E'q)·E'q = B(E'q − A)²` is
/// `QuadraticSaturation::excess`. E'' is not multiplied by speed; Ra = ZR, X'' = DYR X''d.
impl MachineModel for GensalParams {
    fn source_impedance(&self, zsorce: c64) -> c64 {
        c64::new(zsorce.re, self.xppd)
    }

    fn init(&self, zsorce: c64, v: c64, i: c64, x: &mut [f64]) -> MachineInit {
        self.init_with(&SalientSaturation::Field(self.sat()), zsorce, v, i, x)
    }

    fn norton_source(&self, _zsorce: c64, x: &[f64]) -> NortonSource {
        let rotor = rotor_frame(x[DELTA]);
        let e_dq = self.epp_dq(x);
        NortonSource { e: e_dq * rotor, e_dq, rotor }
    }

    fn outputs_at(&self, zsorce: c64, source: &NortonSource, x: &[f64], v: c64) -> MachineOutputs {
        self.outputs_at_with(&SalientSaturation::Field(self.sat()), stator_admittance(self.source_impedance(zsorce)), source, x, v)
    }

    fn derivatives(&self, x: &[f64], out: &MachineOutputs, efd: f64, pmech: f64, omega0: f64, dx: &mut [f64]) {
        self.derivatives_of(x, out, efd, pmech, omega0, dx);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::machine::test_support::{check_equilibrium, delta0_deg, operating_point, psse_case, validation_dir};
    use crate::models::params::test_util::parse_one;
    use crate::models::params::ParamError;
    use crate::models::{MachineParams, ModelParams};

    /// From shared/validation/psse/GENSAL/ThreeBus_GENSAL.dyr.
    const RECORD: &str = r#"102 'GENSAL'  1     5.0000      0.50000E-01  0.20000       5.0000    
        0.0000       1.0000      0.75000      0.40000      0.25000    
        0.10000      0.11000      0.62000    /"#;

    #[test]
    fn parses_a_real_record() {
        let ModelParams::Machine(MachineParams::Gensal(p)) = parse_one(RECORD) else {
            panic!("not a GENSAL record");
        };
        assert_eq!(p.tpdo, 5.0);
        assert_eq!(p.tppdo, 0.05);
        assert_eq!(p.h, 5.0);
        assert_eq!(p.xq, 0.75);
        assert_eq!(p.s12, 0.62);
    }

    #[test]
    fn rejects_a_wrong_value_count() {
        assert_eq!((GensalParams::ICON_COUNT, GensalParams::CON_COUNT), (0, 12));
        for n in [GensalParams::VALUE_COUNT - 1, GensalParams::VALUE_COUNT + 1] {
            let e = GensalParams::from_values(&vec![0.0; n]).unwrap_err();
            assert!(matches!(e, ParamError::WrongCount { found, .. } if found == n), "{e}");
        }
    }

    fn record() -> GensalParams {
        let ModelParams::Machine(MachineParams::Gensal(p)) = parse_one(RECORD) else {
            panic!("not a GENSAL record");
        };
        p
    }

    const OMEGA0: f64 = 2.0 * std::f64::consts::PI * 60.0;

    #[test]
    fn initialises_at_equilibrium() {
        let (v, i) = operating_point();
        let sat = record();
        let no_sat = GensalParams { s10: 0.0, ..sat.clone() };
        for p in [&sat, &no_sat] {
            for zsorce in [c64::new(0.0, p.xppd), c64::new(0.003, p.xppd)] {
                let (x, init, out) = check_equilibrium(p, zsorce, v, i);
                let loss = zsorce.re * i.norm_sqr();
                assert!((init.pmech0 - (0.8 + loss)).abs() < 1e-12, "{}", init.pmech0);
                assert!((out.telec - init.pmech0).abs() < 1e-12);
                assert!((out.xadifd - init.efd0).abs() < 1e-12);
                assert!(init.efd0 > 1.0 && init.efd0 < 3.0, "efd0 {}", init.efd0);
                let d = x[0].to_degrees();
                assert!(d > 10.0 && d < 90.0, "delta {d}");
                // E''d0 = (Xq − X'')·iq.
                let iq = to_dq(i, x[DELTA]).im;
                assert!((x[EPPD] - (p.xq - p.xppd) * iq).abs() < 1e-12);
            }
        }
        let e_sat = check_equilibrium(&sat, c64::new(0.0, sat.xppd), v, i).1.efd0;
        let e_lin = check_equilibrium(&no_sat, c64::new(0.0, sat.xppd), v, i).1.efd0;
        assert!(e_sat > e_lin + 0.01, "{e_sat} vs {e_lin}");
    }

    #[test]
    fn step_response_at_t0() {
        let p = record();
        let (v, i) = operating_point();
        let (x, init, out) = check_equilibrium(&p, c64::new(0.0, p.xppd), v, i);
        let mut dx = vec![0.0; STATES.len()];
        p.derivatives(&x, &out, init.efd0 + 0.1, init.pmech0, OMEGA0, &mut dx);
        assert!((dx[EPQ] - 0.1 / p.tpdo).abs() < 1e-12, "{}", dx[EPQ]);
        for k in [DELTA, SPEED_DEV, PSIKD, EPPD] {
            assert!(dx[k].abs() < 1e-10, "{}: {}", STATES[k], dx[k]);
        }
        p.derivatives(&x, &out, init.efd0, init.pmech0 + 0.1, OMEGA0, &mut dx);
        assert!((dx[SPEED_DEV] - 0.1 / (2.0 * p.h)).abs() < 1e-12, "{}", dx[SPEED_DEV]);
    }

    #[test]
    fn dispatch_through_the_family_enum() {
        let m = MachineParams::Gensal(record());
        assert_eq!(m.model().model_name(), "GENSAL");
        assert_eq!(m.model().state_names(), STATES);
        assert!(!m.model().is_infinite_bus());
    }

    /// PSS/E's initial rotor angle of the three-bus GENSAL case.
    #[test]
    fn delta0_matches_psse() {
        let Some(dir) = validation_dir() else { return };
        let case = psse_case(&dir.join("GENSAL"), "ThreeBusMulti.raw", "ThreeBus_GENSAL.dyr", "TEST_GENSAL.csv", 102);
        assert!(matches!(case.model, MachineParams::Gensal(_)));
        let d = delta0_deg(&case);
        eprintln!("GENSAL: delta0 {d:.5} deg, PSS/E {:.4} deg", case.delta0_deg);
        assert!((d - case.delta0_deg).abs() < 1e-3, "{d} vs PSS/E {}", case.delta0_deg);
    }
}
