//! GENROU: round-rotor synchronous machine with quadratic saturation (PSS/E Model Library: GENROU; docs/models.md#genrou).
//! Reactances are pu on MBASE; X''q = X''d, which must equal ZX of the RAW ZSORCE.
//! The state layout, initialisation and equations follow the parameters below.

use faer::c64;

use crate::models::blocks::MachineSaturation;
use crate::models::interface::{DynamicModel, MachineInit, MachineModel, MachineOutputs, NortonSource, StateLimits};
use crate::models::params::dyr_params;

use super::{rotor_frame, stator_admittance, stator_outputs, to_dq, DELTA, SPEED_DEV};
use crate::models::params::{at_least, greater, positive, CheckParams, ParamError};

dyr_params! {
    /// GENROU: round-rotor synchronous machine with quadratic saturation (PSS/E Model Library: GENROU; docs/models.md#genrou).
    /// Reactances are pu on MBASE; X''q = X''d, which must equal ZX of the RAW ZSORCE.
    pub struct GenrouParams = "GENROU" {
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

impl GenrouParams {
    /// The checks of a round-rotor record (GENROU's layout, also GENROE's), reported under `m`.
    pub(crate) fn check_round_rotor(&self, m: &'static str) -> Result<(), ParamError> {
        positive(m, "H", self.h, "the swing equation divides by 2H")?;
        positive(m, "T'do", self.tpdo, "the field winding's lag")?;
        positive(m, "T''do", self.tppdo, "the d-axis damper lag")?;
        positive(m, "T'qo", self.tpqo, "the q-axis field lag")?;
        positive(m, "T''qo", self.tppqo, "the q-axis damper lag")?;
        greater(m, ("X'd", self.xpd), ("Xl", self.xl), "the flux coefficients divide by X'd − Xl")?;
        greater(m, ("X'q", self.xpq), ("Xl", self.xl), "the flux coefficients divide by X'q − Xl")?;
        at_least(m, ("Xd", self.xd), ("X'd", self.xpd), "a machine reactance ordering")?;
        at_least(m, ("X'd", self.xpd), ("X''d", self.xppd), "a machine reactance ordering")?;
        at_least(m, ("Xq", self.xq), ("X'q", self.xpq), "a machine reactance ordering")?;
        at_least(m, ("X'q", self.xpq), ("X''d", self.xppd), "a machine reactance ordering")?;
        Ok(())
    }
}

impl CheckParams for GenrouParams {
    /// What the equations cannot run with (see the doc comments of the fields).
    fn check(&self) -> Result<(), ParamError> {
        self.check_round_rotor(Self::NAME)
    }
}

/// State names; δ and Δω first as in every machine (see `machine/mod.rs`).
pub const STATES: &[&str] = &["delta", "speed_dev", "epq", "psikd", "psikq", "epd"];

const EPQ: usize = 2;
const PSIKD: usize = 3;
const PSIKQ: usize = 4;
const EPD: usize = 5;

/// Constants derived from the parameters (docs/models.md#genrou, and the reciprocals of the time constants and
/// of 2H). The trait methods compute them on every call; the engine computes them once per unit
/// ([`GenrouParams::consts`]) and calls the `*_with` forms, the same equations.
#[derive(Debug, Clone, PartialEq)]
pub struct GenrouConsts {
    gd1: f64,
    gq1: f64,
    gd2: f64,
    gq2: f64,
    gqd: f64,
    sat: Option<MachineSaturation>,
    inv_tpdo: f64,
    inv_tppdo: f64,
    inv_tpqo: f64,
    inv_tppqo: f64,
    inv_2h: f64,
}

/// The algebraic quantities at one point.
struct Air {
    xadifd: f64,
    xaqi1q: f64,
    telec: f64,
}

impl GenrouParams {
    /// The derived constants (see [`GenrouConsts`]).
    pub fn consts(&self) -> GenrouConsts {
        self.consts_with_saturation(MachineSaturation::quadratic(self.s10, self.s12))
    }

    /// The derived constants with the saturation curve `sat` (GENROE shares these equations
    /// with its exponential curve).
    pub(crate) fn consts_with_saturation(&self, sat: Option<MachineSaturation>) -> GenrouConsts {
        let xpp = self.xppd;
        GenrouConsts {
            gd1: (xpp - self.xl) / (self.xpd - self.xl),
            gq1: (xpp - self.xl) / (self.xpq - self.xl),
            gd2: (self.xpd - xpp) / (self.xpd - self.xl).powi(2),
            gq2: (self.xpq - xpp) / (self.xpq - self.xl).powi(2),
            gqd: (self.xq - self.xl) / (self.xd - self.xl),
            sat,
            inv_tpdo: 1.0 / self.tpdo,
            inv_tppdo: 1.0 / self.tppdo,
            inv_tpqo: 1.0 / self.tpqo,
            inv_tppqo: 1.0 / self.tppqo,
            inv_2h: 1.0 / (2.0 * self.h),
        }
    }

    /// γd1 and γq1 alone (what the source voltage needs, when there are no stored constants).
    fn gammas1(&self) -> (f64, f64) {
        let xpp = self.xppd;
        ((xpp - self.xl) / (self.xpd - self.xl), (xpp - self.xl) / (self.xpq - self.xl))
    }

    /// E''d + jE''q from the states, given (γd1, γq1).
    fn epp_dq(&(gd1, gq1): &(f64, f64), x: &[f64]) -> c64 {
        c64::new(gq1 * x[EPD] + (1.0 - gq1) * x[PSIKQ], gd1 * x[EPQ] + (1.0 - gd1) * x[PSIKD])
    }

    fn source_from(gammas: &(f64, f64), x: &[f64]) -> NortonSource {
        let rotor = rotor_frame(x[DELTA]);
        let e_dq = Self::epp_dq(gammas, x);
        NortonSource { e: e_dq * rotor, e_dq, rotor }
    }

    /// [`MachineModel::norton_source`] with stored constants.
    pub fn norton_source_with(&self, c: &GenrouConsts, x: &[f64]) -> NortonSource {
        Self::source_from(&(c.gd1, c.gq1), x)
    }

    /// [`MachineModel::outputs_at`] with stored constants.
    /// `ys` is [`stator_admittance`] of [`MachineModel::source_impedance`].
    pub fn outputs_at_with(&self, c: &GenrouConsts, ys: c64, source: &NortonSource, x: &[f64], v: c64) -> MachineOutputs {
        let mut out = stator_outputs(source.e, ys, v, x);
        out.i_dq = out.i * source.rotor.conj();
        let a = self.air(c, source.e_dq, x, out.i_dq);
        out.telec = a.telec;
        out.xadifd = a.xadifd;
        out.xaqi1q = a.xaqi1q;
        out
    }

    /// [`MachineModel::derivatives`] with stored constants.
    #[allow(clippy::too_many_arguments)]
    pub fn derivatives_with(&self, c: &GenrouConsts, x: &[f64], out: &MachineOutputs, efd: f64, pmech: f64, omega0: f64, dx: &mut [f64]) {
        // The air-gap quantities at this state are in `out` (from `outputs_at`).
        let (id, iq) = (out.i_dq.re, out.i_dq.im);
        let dw = x[SPEED_DEV];
        dx[DELTA] = omega0 * dw;
        dx[SPEED_DEV] = ((pmech - self.d * dw) / (1.0 + dw) - out.telec) * c.inv_2h;
        dx[EPQ] = (efd - out.xadifd) * c.inv_tpdo;
        dx[PSIKD] = (x[EPQ] - x[PSIKD] - (self.xpd - self.xl) * id) * c.inv_tppdo;
        dx[PSIKQ] = (x[EPD] - x[PSIKQ] + (self.xpq - self.xl) * iq) * c.inv_tppqo;
        dx[EPD] = -out.xaqi1q * c.inv_tpqo;
    }

    /// The algebraic quantities at state `x` with E'' = `epp` (from [`Self::epp_dq`]).
    fn air(&self, c: &GenrouConsts, epp: c64, x: &[f64], i_dq: c64) -> Air {
        let (id, iq) = (i_dq.re, i_dq.im);
        let sat = c.sat.as_ref().map_or(0.0, |s| s.factor(epp.norm_sqr().sqrt()));
        let xadifd = x[EPQ] + (self.xd - self.xpd) * (id + c.gd2 * (x[EPQ] - x[PSIKD] - (self.xpd - self.xl) * id)) + sat * epp.im;
        let xaqi1q = x[EPD] - (self.xq - self.xpq) * (iq - c.gq2 * (x[EPD] - x[PSIKQ] + (self.xpq - self.xl) * iq)) + sat * c.gqd * epp.re;
        Air { xadifd, xaqi1q, telec: epp.im * iq + epp.re * id }
    }
}

impl DynamicModel for GenrouParams {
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

/// GENROU equations (docs/models.md#swing-equation, docs/models.md#genrou; all confirmed against PSS/E traces).
///
/// States ([`STATES`]): δ (rad), Δω (pu), E'q, ψkd, ψkq, E'd (pu). δ and Δω come first as in
/// every machine (see `machine/mod.rs`).
///
/// Constants (X'' = X''d = X''q):
/// `γd1 = (X''−Xl)/(X'd−Xl)`, `γq1 = (X''−Xl)/(X'q−Xl)`, `γd2 = (X'd−X'')/(X'd−Xl)²`,
/// `γq2 = (X'q−X'')/(X'q−Xl)²`, `γqd = (Xq−Xl)/(Xd−Xl)`.
///
/// Algebraic part (dq frame of docs/models.md#per-unit-and-signs, `Xd + jXq = X·exp(−j(δ − π/2))`):
/// ```text
/// E''q = γd1·E'q + (1−γd1)·ψkd        E''d = γq1·E'd + (1−γq1)·ψkq
/// Sat  = SE(|E''|)                     (QuadraticSaturation through (1.0, S(1.0)), (1.2, S(1.2)))
/// XadIfd = E'q + (Xd−X'd)·[id + γd2·(E'q − ψkd − (X'd−Xl)·id)] + Sat·E''q
/// XaqI1q = E'd − (Xq−X'q)·[iq − γq2·(E'd − ψkq + (X'q−Xl)·iq)] + Sat·γqd·E''d
/// TELEC  = E''q·iq + E''d·id
/// ```
/// Differential equations:
/// ```text
/// dδ/dt   = ω0·Δω
/// dΔω/dt  = [(PMECH − D·Δω)/(1 + Δω) − TELEC] / (2H)
/// dE'q/dt = (EFD − XadIfd)/T'do
/// dψkd/dt = (E'q − ψkd − (X'd−Xl)·id)/T''do
/// dψkq/dt = (E'd − ψkq + (X'q−Xl)·iq)/T''qo
/// dE'd/dt = −XaqI1q/T'qo
/// ```
/// Decisions: the network sees E'' = ψ'' behind Ra + jX'' with no speed factor (docs/models.md#genrou, PSS/E);
/// Ra = ZR of the RAW ZSORCE and X'' = the DYR X''d (ZX should equal it). S(1.0) = 0 or
/// S(1.2) = 0 switches saturation off (`QuadraticSaturation::from_points` returns None). H = 0
/// has no meaning here (only GENCLS is an infinite bus); the swing equation divides by 2H.
impl MachineModel for GenrouParams {
    fn source_impedance(&self, zsorce: c64) -> c64 {
        c64::new(zsorce.re, self.xppd)
    }

    fn init(&self, zsorce: c64, v: c64, i: c64, x: &mut [f64]) -> MachineInit {
        self.init_with(&self.consts(), zsorce, v, i, x)
    }

    fn norton_source(&self, _zsorce: c64, x: &[f64]) -> NortonSource {
        Self::source_from(&self.gammas1(), x)
    }

    fn outputs_at(&self, zsorce: c64, source: &NortonSource, x: &[f64], v: c64) -> MachineOutputs {
        self.outputs_at_with(&self.consts(), stator_admittance(self.source_impedance(zsorce)), source, x, v)
    }

    fn derivatives(&self, x: &[f64], out: &MachineOutputs, efd: f64, pmech: f64, omega0: f64, dx: &mut [f64]) {
        self.derivatives_with(&self.consts(), x, out, efd, pmech, omega0, dx);
    }
}

impl GenrouParams {
    /// [`MachineModel::init`] with stored constants.
    pub fn init_with(&self, c: &GenrouConsts, zsorce: c64, v: c64, i: c64, x: &mut [f64]) -> MachineInit {
        let psi_pp = v + self.source_impedance(zsorce) * i;
        let sat0 = c.sat.as_ref().map_or(0.0, |s| s.factor(psi_pp.norm()));
        let k = 1.0 + sat0 * c.gqd;
        // q-axis position: k·E''d = (Xq − X'')·iq (dE'd/dt = dψkq/dt = 0).
        let delta = (k * psi_pp + c64::new(0.0, self.xq - self.xppd) * i).arg();
        let i_dq = to_dq(i, delta);
        let epp = to_dq(psi_pp, delta);
        let (id, iq) = (i_dq.re, i_dq.im);
        let psikd = epp.im - c.gd1 * (self.xpd - self.xl) * id;
        let psikq = epp.re + c.gq1 * (self.xpq - self.xl) * iq;
        x[DELTA] = delta;
        x[SPEED_DEV] = 0.0;
        x[PSIKD] = psikd;
        x[EPQ] = psikd + (self.xpd - self.xl) * id;
        x[PSIKQ] = psikq;
        x[EPD] = psikq - (self.xpq - self.xl) * iq;
        let a = self.air(c, Self::epp_dq(&(c.gd1, c.gq1), x), x, i_dq);
        MachineInit { efd0: a.xadifd, pmech0: a.telec }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::machine::test_support::{check_equilibrium, delta0_deg, operating_point, psse_case, validation_dir};
    use crate::models::params::test_util::parse_one;
    use crate::models::params::ParamError;
    use crate::models::{MachineParams, ModelParams};

    /// From shared/cases/ACTIVSg2000/ACTIVSg2000.dyr.
    const RECORD: &str = r#"  1048 'GENROU' 1  6.528700  0.050000  1.262800  0.081400  5.000000  0.000000  2.121400
  1.983200  0.170200  0.449500  0.101700  0.076700  0.140100  0.665300  /"#;

    #[test]
    fn parses_a_real_record() {
        let ModelParams::Machine(MachineParams::Genrou(p)) = parse_one(RECORD) else {
            panic!("not a GENROU record");
        };
        assert_eq!(p.tpdo, 6.5287);
        assert_eq!(p.h, 5.0);
        assert_eq!(p.xppd, 0.1017);
        assert_eq!(p.s12, 0.6653);
    }

    #[test]
    fn rejects_a_wrong_value_count() {
        assert_eq!((GenrouParams::ICON_COUNT, GenrouParams::CON_COUNT), (0, 14));
        for n in [GenrouParams::VALUE_COUNT - 1, GenrouParams::VALUE_COUNT + 1] {
            let e = GenrouParams::from_values(&vec![0.0; n]).unwrap_err();
            assert!(matches!(e, ParamError::WrongCount { found, .. } if found == n), "{e}");
        }
    }

    fn record() -> GenrouParams {
        let ModelParams::Machine(MachineParams::Genrou(p)) = parse_one(RECORD) else {
            panic!("not a GENROU record");
        };
        p
    }

    const OMEGA0: f64 = 2.0 * std::f64::consts::PI * 60.0;

    #[test]
    fn initialises_at_equilibrium() {
        let (v, i) = operating_point();
        let sat = record();
        let no_sat = GenrouParams { s10: 0.0, ..sat.clone() };
        for p in [&sat, &no_sat] {
            for zsorce in [c64::new(0.0, p.xppd), c64::new(0.003, p.xppd)] {
                let (x, init, out) = check_equilibrium(p, zsorce, v, i);
                let loss = zsorce.re * i.norm_sqr();
                assert!((init.pmech0 - (0.8 + loss)).abs() < 1e-12, "{}", init.pmech0);
                assert!((out.telec - init.pmech0).abs() < 1e-12);
                assert!((out.xadifd - init.efd0).abs() < 1e-12);
                assert!(init.efd0 > 1.5 && init.efd0 < 4.0, "efd0 {}", init.efd0);
                let d = x[0].to_degrees();
                assert!(d > 10.0 && d < 90.0, "delta {d}");
            }
        }
        // Saturation needs more field current at the same operating point.
        let e_sat = check_equilibrium(&sat, c64::new(0.0, sat.xppd), v, i).1.efd0;
        let e_lin = check_equilibrium(&no_sat, c64::new(0.0, sat.xppd), v, i).1.efd0;
        assert!(e_sat > e_lin + 0.05, "{e_sat} vs {e_lin}");
    }

    #[test]
    fn step_response_at_t0() {
        let p = record();
        let (v, i) = operating_point();
        let zs = c64::new(0.0, p.xppd);
        let (x, init, out) = check_equilibrium(&p, zs, v, i);
        let mut dx = vec![0.0; STATES.len()];
        p.derivatives(&x, &out, init.efd0 + 0.1, init.pmech0, OMEGA0, &mut dx);
        assert!((dx[EPQ] - 0.1 / p.tpdo).abs() < 1e-12, "{}", dx[EPQ]);
        for k in [DELTA, SPEED_DEV, PSIKD, PSIKQ, EPD] {
            assert!(dx[k].abs() < 1e-10, "{}: {}", STATES[k], dx[k]);
        }
        p.derivatives(&x, &out, init.efd0, init.pmech0 + 0.1, OMEGA0, &mut dx);
        assert!((dx[SPEED_DEV] - 0.1 / (2.0 * p.h)).abs() < 1e-12, "{}", dx[SPEED_DEV]);
        // A speed deviation moves δ at ω0·Δω, and the mechanical torque falls as PMECH/(1 + Δω).
        let mut x2 = x.clone();
        x2[SPEED_DEV] = 0.01;
        p.derivatives(&x2, &out, init.efd0, init.pmech0, OMEGA0, &mut dx);
        assert!((dx[DELTA] - OMEGA0 * 0.01).abs() < 1e-12);
        let expect = (init.pmech0 / 1.01 - out.telec) / (2.0 * p.h);
        assert!((dx[SPEED_DEV] - expect).abs() < 1e-12);
    }

    #[test]
    fn dispatch_through_the_family_enum() {
        let m = MachineParams::Genrou(record());
        assert_eq!(m.model().model_name(), "GENROU");
        assert_eq!(m.model().n_states(), 6);
        assert_eq!(m.model().source_impedance(c64::new(0.01, 0.3)), c64::new(0.01, 0.1017));
        assert!(!m.model().is_infinite_bus());
    }

    /// PSS/E's initial rotor angle of the three-bus GENROU cases (docs/models.md#validation).
    #[test]
    fn delta0_matches_psse() {
        let Some(dir) = validation_dir() else { return };
        let dir = dir.join("GENROU");
        for (dyr, csv) in [
            ("ThreeBus_GENROU.dyr", "TEST_GENROU.csv"),
            ("ThreeBus_GENROU_HIGH_SAT.dyr", "TEST_GENROU_HIGH_SAT.csv"),
            ("ThreeBus_GENROU_NO_SAT.dyr", "TEST_GENROU_NO_SAT.csv"),
        ] {
            let case = psse_case(&dir, "ThreeBusMulti.raw", dyr, csv, 102);
            assert!(matches!(case.model, MachineParams::Genrou(_)));
            let d = delta0_deg(&case);
            eprintln!("{dyr}: delta0 {d:.5} deg, PSS/E {:.4} deg", case.delta0_deg);
            assert!((d - case.delta0_deg).abs() < 1e-3, "{dyr}: {d} vs PSS/E {}", case.delta0_deg);
        }
    }
}
