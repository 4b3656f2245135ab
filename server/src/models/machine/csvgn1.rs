//! CSVGN1: static var compensator, a fixed capacitor bank in parallel with a thyristor-
//! controlled reactor (PSS/E Model Library: CSVGN1; docs/models.md#csvgn1). 10 CONs. PSS/E treats it as a machine model: it sits
//! on a generator record of the RAW (PG = 0, QG = the SVC's initial output, MBASE = the reactor
//! rating, ZSORCE normally j9999).
//!
//! **Network representation**: a shunt susceptance `B(t) = CBASE/MBASE − R(t)` (pu on MBASE,
//! capacitive positive; R is the reactor in pu of MBASE) at its bus, i.e. the current
//! `I = −j·B·V` into the network. The engine keeps the generator record's source admittance
//! `1/ZSORCE` in the network matrix (negligible for j9999) and this model's Norton source makes
//! the net injection `−j·B·V`: `E = V·(1 − j·B·ZSORCE)` behind ZSORCE, at the engine's latest
//! estimate of V, re-evaluated with the network solution until it settles
//! ([`MachineModel::source_depends_on_voltage`]). The network solver itself is unchanged.

use faer::c64;

use crate::models::blocks::{lag_nonwindup, lead_lag};
use crate::models::interface::{DynamicModel, MachineInit, MachineModel, MachineOutputs, NortonSource};
use crate::models::params::dyr_params;

use super::{DELTA, SPEED_DEV};
use crate::models::params::{CheckParams, ParamError};

dyr_params! {
    /// CSVGN1: static var compensator (PSS/E Model Library: CSVGN1; docs/models.md#csvgn1).
    pub struct Csvgn1Params = "CSVGN1" {
        icons {}
        cons {
            /// regulator gain, pu of reactor (MBASE) per pu of voltage.
            k = "K",
            /// first lead time constant, s.
            t1 = "T1",
            /// second lead time constant, s.
            t2 = "T2",
            /// first lag time constant, s.
            t3 = "T3",
            /// second lag time constant, s.
            t4 = "T4",
            /// thyristor firing lag, s.
            t5 = "T5",
            /// reactor minimum, Mvar.
            rmin = "RMIN",
            /// regulator output maximum, pu of the reactor (MBASE).
            vmax = "VMAX",
            /// regulator output minimum, pu of the reactor.
            vmin = "VMIN",
            /// capacitor bank, Mvar.
            cbase = "CBASE",
        }
    }
}

impl CheckParams for Csvgn1Params {
    /// Every value runs (zero time constants bypass their blocks).
    fn check(&self) -> Result<(), ParamError> {
        Ok(())
    }
}

/// State names. δ and Δω first as in every machine (`machine/mod.rs`); the SVC has no rotor, so
/// both stay 0. The last three hold what initialisation derives (VREF, and CBASE and RMIN on
/// MBASE, which the DYR record does not know): constant, zero derivatives.
pub const STATES: &[&str] = &["delta", "speed_dev", "regulator_1", "regulator_2", "reactor", "vref", "capacitor_pu", "rmin_pu"];
const REG1: usize = 2;
const REG2: usize = 3;
const REACTOR: usize = 4;
const VREF: usize = 5;
const CAP: usize = 6;
const RMIN: usize = 7;

impl Csvgn1Params {
    /// Net susceptance B = CBASE/MBASE − R, pu on MBASE, at state `x` (R inside its limits).
    fn susceptance(x: &[f64]) -> f64 {
        x[CAP] - x[REACTOR].max(x[RMIN]).min(1.0)
    }

    /// The regulator chain at |V| = `vm`: the two lead-lags (limits [VMIN, VMAX] on the second's
    /// output, a static clamp) and the thyristor's non-windup lag [RMIN/MBASE, 1].
    fn blocks(&self, x: &[f64], vm: f64) -> [f64; 3] {
        let u = self.k * (vm - x[VREF]);
        let ll1 = lead_lag(x[REG1], u, self.t1, self.t3);
        let ll2 = lead_lag(x[REG2], ll1.y, self.t2, self.t4);
        let r = ll2.y.max(self.vmin.min(self.vmax)).min(self.vmax.max(self.vmin));
        let thy = lag_nonwindup(x[REACTOR], r, 1.0, self.t5, x[RMIN].min(1.0), 1.0);
        [ll1.dx, ll2.dx, thy.dx]
    }
}

impl DynamicModel for Csvgn1Params {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        STATES
    }
    fn enforce_limits(&self, x: &mut [f64]) {
        if self.t5 != 0.0 {
            x[REACTOR] = x[REACTOR].max(x[RMIN]).min(1.0);
        }
    }
}

/// CSVGN1 equations (PSS/E Model Library: CSVGN1; docs/models.md#csvgn1; PSID and OpenIPSL agree on the sign):
/// ```text
/// u = K·(|V| − VREF)
/// r = (1+sT1)/(1+sT3) · (1+sT2)/(1+sT4) of u, clamped to [VMIN, VMAX]
/// R = 1/(1+sT5) of r, non-windup [RMIN/MBASE, 1]          reactor, pu of MBASE
/// B = CBASE/MBASE − R                                      pu on MBASE; Q = B·|V|²
/// ```
/// |V| is the SVC bus voltage (the generator record has no step-up transformer). Init from the
/// power flow: `B0 = Q0/|V0|²`, `R0 = CBASE/MBASE − B0`, every regulator state at R0,
/// `VREF = |V0| − R0/K`. A T5 = 0 makes the reactor follow r at once; the lead-lags bypass with
/// T3 = 0 / T4 = 0 (`blocks::lead_lag`). The model has no exciter or governor inputs: EFD and
/// PMECH are unused (0).
impl MachineModel for Csvgn1Params {
    fn source_impedance(&self, zsorce: c64) -> c64 {
        zsorce
    }

    /// CBASE and RMIN are in Mvar and the record does not know MBASE: without it (the engine
    /// calls [`init_on_base`](MachineModel::init_on_base)) the states are NaN, which the
    /// engine's divergence check reports.
    fn init(&self, zsorce: c64, v: c64, i: c64, x: &mut [f64]) -> MachineInit {
        self.init_on_base(zsorce, v, i, f64::NAN, x)
    }

    fn init_on_base(&self, _zsorce: c64, v: c64, i: c64, mbase_mva: f64, x: &mut [f64]) -> MachineInit {
        let vm = v.norm();
        let q0 = (v * i.conj()).im;
        let b0 = q0 / (vm * vm);
        x[DELTA] = 0.0;
        x[SPEED_DEV] = 0.0;
        x[CAP] = self.cbase / mbase_mva;
        x[RMIN] = self.rmin / mbase_mva;
        let r0 = x[CAP] - b0;
        x[REG1] = r0;
        x[REG2] = r0;
        x[REACTOR] = r0;
        x[VREF] = if self.k == 0.0 { vm } else { vm - r0 / self.k };
        MachineInit { efd0: 0.0, pmech0: 0.0 }
    }

    fn source_depends_on_voltage(&self) -> bool {
        true
    }

    fn norton_source(&self, zsorce: c64, x: &[f64]) -> NortonSource {
        // Without a voltage estimate: the source at 1 pu, 0°.
        self.norton_source_at(zsorce, x, c64::new(1.0, 0.0))
    }

    fn norton_source_at(&self, zsorce: c64, x: &[f64], v: c64) -> NortonSource {
        // (E − V)/Zs = −j·B·V.
        let e = v * (c64::new(1.0, 0.0) - c64::new(0.0, Self::susceptance(x)) * zsorce);
        NortonSource { e, e_dq: e, rotor: c64::new(1.0, 0.0) }
    }

    fn outputs_at(&self, _zsorce: c64, _source: &NortonSource, x: &[f64], v: c64) -> MachineOutputs {
        let b = Self::susceptance(x);
        let i = c64::new(0.0, -b) * v;
        let s = v * i.conj();
        MachineOutputs {
            v,
            eterm: v.norm(),
            i,
            pelec: s.re,
            qelec: s.im,
            // No rotor: the bus angle stands in for the angle-separation check.
            angle: v.arg(),
            ..Default::default()
        }
    }

    fn derivatives(&self, x: &[f64], out: &MachineOutputs, _efd: f64, _pmech: f64, _omega0: f64, dx: &mut [f64]) {
        let [d1, d2, d3] = self.blocks(x, out.eterm);
        dx[DELTA] = 0.0;
        dx[SPEED_DEV] = 0.0;
        dx[REG1] = d1;
        dx[REG2] = d2;
        dx[REACTOR] = d3;
        dx[VREF] = 0.0;
        dx[CAP] = 0.0;
        dx[RMIN] = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::params::test_util::parse_one;
    use crate::models::{MachineParams, ModelParams};

    /// shared/validation/psse/CSVGN1/3_BUS_System_CSVGN1_psid.dyr (PSID's test model).
    const RECORD: &str = "3 'CSVGN1' 1   20.0   0.0   1.0   0.154833   1.0   0.005167   0.0   1.0   0.0   60.0 /";

    fn params() -> Csvgn1Params {
        let ModelParams::Machine(MachineParams::Csvgn1(p)) = parse_one(RECORD) else {
            panic!("not a CSVGN1 record");
        };
        p
    }

    /// The PSID case's initial point: V3 = 1.015 pu, SVC 21.79 Mvar; MBASE 500 MVA.
    fn initial() -> (Csvgn1Params, Vec<f64>, c64, c64) {
        let p = params();
        let v = c64::from_polar(1.015, (-13.5328f64).to_radians());
        let s = c64::new(0.0, 21.79 / 500.0);
        let i = (s / v).conj();
        let mut x = vec![f64::NAN; STATES.len()];
        p.init_on_base(c64::new(0.0, 9999.0), v, i, 500.0, &mut x);
        (p, x, v, i)
    }

    #[test]
    fn parses_a_real_record() {
        let p = params();
        assert_eq!((Csvgn1Params::ICON_COUNT, Csvgn1Params::CON_COUNT), (0, 10));
        assert_eq!((p.k, p.t3, p.t5, p.cbase), (20.0, 0.154833, 0.005167, 60.0));
    }

    #[test]
    fn initialises_at_equilibrium_with_psids_reactor_state() {
        let (p, x, v, i) = initial();
        // PSID's initial thyristor state for this case is 0.0777 (manifest).
        assert!((x[REACTOR] - 0.0777).abs() < 1e-4, "{}", x[REACTOR]);
        let zs = c64::new(0.0, 9999.0);
        let src = p.norton_source_at(zs, &x, v);
        // The Norton source behind ZSORCE gives the SVC current at V.
        assert!(((src.e - v) / zs - i).norm() < 1e-12);
        let out = p.outputs_at(zs, &src, &x, v);
        assert!((out.qelec - 21.79 / 500.0).abs() < 1e-12 && out.pelec.abs() < 1e-15);
        let mut dx = vec![f64::NAN; STATES.len()];
        p.derivatives(&x, &out, 0.0, 0.0, 0.0, &mut dx);
        assert!(dx.iter().all(|d| d.abs() < 1e-12), "{dx:?}");
    }

    #[test]
    fn voltage_rise_increases_the_reactor() {
        let (p, x, v, _) = initial();
        let zs = c64::new(0.0, 9999.0);
        let v2 = v * 1.01;
        let out = p.outputs_at(zs, &p.norton_source_at(zs, &x, v2), &x, v2);
        let mut dx = vec![0.0; STATES.len()];
        p.derivatives(&x, &out, 0.0, 0.0, 0.0, &mut dx);
        // u = K·ΔV: the first lead-lag (T1 = 0) starts moving at ΔU/T3; its output, the second
        // lead-lag and the reactor have not moved yet.
        let du = p.k * (v2.norm() - v.norm());
        assert!((dx[REG1] - du / p.t3).abs() < 1e-9, "{dx:?}");
        assert_eq!(dx[REACTOR], 0.0);
        // A reactor state above its start lowers the susceptance.
        let mut x2 = x.clone();
        x2[REACTOR] += 0.01;
        assert!((Csvgn1Params::susceptance(&x2) - (Csvgn1Params::susceptance(&x) - 0.01)).abs() < 1e-15);
    }
}
