//! GENCLS: classical machine, constant voltage behind the RAW source reactance ZSORCE
//! (PSS/E Model Library: GENCLS; docs/models.md#gencls). H = 0 makes it an infinite bus.
//! The state layout, initialisation and equations follow the parameters below.

use faer::c64;

use crate::models::interface::{DynamicModel, MachineInit, MachineModel, MachineOutputs, NortonSource};
use crate::models::params::dyr_params;

use super::{stator_outputs, DELTA, SPEED_DEV};
use crate::models::params::{non_negative, CheckParams, ParamError};

dyr_params! {
    /// GENCLS: classical machine, constant voltage behind the RAW source reactance ZSORCE
    /// (PSS/E Model Library: GENCLS; docs/models.md#gencls). H = 0 makes it an infinite bus.
    pub struct GenclsParams = "GENCLS" {
        icons {}
        cons {
            /// inertia constant, MW·s/MVA on MBASE (0 = infinite bus).
            h = "H",
            /// speed damping, pu torque / pu speed deviation on MBASE.
            d = "D",
        }
    }
}

impl CheckParams for GenclsParams {
    /// What the equations cannot run with (see the doc comments of the fields).
    fn check(&self) -> Result<(), ParamError> {
        let m = Self::NAME;
        non_negative(m, "H", self.h, "0 is an infinite bus")?;
        Ok(())
    }
}

/// State names; δ and Δω first as in every machine (see `machine/mod.rs`). `e_mag` is |E'|, set at
/// initialisation and constant (zero derivative): it is not a DYR parameter, so it lives in the
/// state vector and the model stays pure.
pub const STATES: &[&str] = &["delta", "speed_dev", "e_mag"];

const E_MAG: usize = 2;

impl DynamicModel for GenclsParams {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        STATES
    }
}

/// GENCLS equations (docs/models.md#swing-equation, docs/models.md#gencls; confirmed against the PSS/E OMIB trace).
///
/// A constant-magnitude voltage E' behind the RAW source impedance Zs = ZR + jZX:
/// ```text
/// E'_RI  = |E'|·exp(jδ)                 (network frame; δ is the angle of E' itself)
/// I      = (E'_RI − V)/Zs,  PELEC + jQELEC = V·I*
/// dδ/dt  = ω0·Δω
/// dΔω/dt = (PMECH − PELEC − D·Δω)/(2H)   (no division by speed)
/// ```
/// Init: `E'_RI = V + Zs·I`, δ0 = arg E'_RI, |E'| stored in state `e_mag`, PMECH0 = PELEC0.
/// H = 0 is an infinite bus: `is_infinite_bus` is true and every derivative is 0.
/// Decisions: there is no field, so XADIFD = 0 and EFD0 = 0 (an exciter on a GENCLS has no
/// effect); TELEC is reported as PELEC (the swing equation uses PELEC).
impl MachineModel for GenclsParams {
    fn source_impedance(&self, zsorce: c64) -> c64 {
        zsorce
    }

    fn is_infinite_bus(&self) -> bool {
        self.h == 0.0
    }

    fn init(&self, zsorce: c64, v: c64, i: c64, x: &mut [f64]) -> MachineInit {
        let e = v + zsorce * i;
        x[DELTA] = e.arg();
        x[SPEED_DEV] = 0.0;
        x[E_MAG] = e.norm();
        MachineInit { efd0: 0.0, pmech0: (v * i.conj()).re }
    }

    fn norton_source(&self, _zsorce: c64, x: &[f64]) -> NortonSource {
        let e = c64::from_polar(x[E_MAG], x[DELTA]);
        NortonSource { e, e_dq: e, rotor: c64::new(1.0, 0.0) }
    }

    fn outputs_at(&self, zsorce: c64, source: &NortonSource, x: &[f64], v: c64) -> MachineOutputs {
        let mut out = stator_outputs(source.e, super::stator_admittance(zsorce), v, x);
        out.telec = out.pelec;
        out
    }

    fn derivatives(&self, x: &[f64], out: &MachineOutputs, _efd: f64, pmech: f64, omega0: f64, dx: &mut [f64]) {
        dx[E_MAG] = 0.0;
        if self.is_infinite_bus() {
            dx[DELTA] = 0.0;
            dx[SPEED_DEV] = 0.0;
            return;
        }
        let dw = x[SPEED_DEV];
        dx[DELTA] = omega0 * dw;
        dx[SPEED_DEV] = (pmech - out.pelec - self.d * dw) / (2.0 * self.h);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::machine::test_support::{check_equilibrium, delta0_deg, operating_point, psse_case, validation_dir};
    use crate::models::params::test_util::parse_one;
    use crate::models::params::ParamError;
    use crate::models::{MachineParams, ModelParams};

    /// From shared/validation/psse/Test01/OMIB.dyr.
    const RECORD: &str = r#"102 'GENCLS' 1  3.1480000  2.000000  /"#;

    #[test]
    fn parses_a_real_record() {
        let ModelParams::Machine(MachineParams::Gencls(p)) = parse_one(RECORD) else {
            panic!("not a GENCLS record");
        };
        assert_eq!(p.h, 3.148);
        assert_eq!(p.d, 2.0);
    }

    #[test]
    fn rejects_a_wrong_value_count() {
        assert_eq!((GenclsParams::ICON_COUNT, GenclsParams::CON_COUNT), (0, 2));
        for n in [GenclsParams::VALUE_COUNT - 1, GenclsParams::VALUE_COUNT + 1] {
            let e = GenclsParams::from_values(&vec![0.0; n]).unwrap_err();
            assert!(matches!(e, ParamError::WrongCount { found, .. } if found == n), "{e}");
        }
    }

    fn record() -> GenclsParams {
        let ModelParams::Machine(MachineParams::Gencls(p)) = parse_one(RECORD) else {
            panic!("not a GENCLS record");
        };
        p
    }

    const OMEGA0: f64 = 2.0 * std::f64::consts::PI * 60.0;

    #[test]
    fn initialises_at_equilibrium() {
        let p = record();
        let (v, i) = operating_point();
        for zsorce in [c64::new(0.0, 0.2995), c64::new(0.003, 0.2995)] {
            let (x, init, out) = check_equilibrium(&p, zsorce, v, i);
            assert!((init.pmech0 - 0.8).abs() < 1e-12);
            assert_eq!((init.efd0, out.xadifd), (0.0, 0.0));
            assert_eq!(out.telec, out.pelec);
            let e = v + zsorce * i;
            assert!((x[E_MAG] - e.norm()).abs() < 1e-14 && (x[DELTA] - e.arg()).abs() < 1e-14);
            assert_eq!(p.source_impedance(zsorce), zsorce);
        }
    }

    #[test]
    fn step_response_at_t0() {
        let p = record();
        let (v, i) = operating_point();
        let zs = c64::new(0.0, 0.2995);
        let (x, init, out) = check_equilibrium(&p, zs, v, i);
        let mut dx = vec![0.0; STATES.len()];
        p.derivatives(&x, &out, 0.1, init.pmech0 + 0.1, OMEGA0, &mut dx);
        assert!((dx[SPEED_DEV] - 0.1 / (2.0 * p.h)).abs() < 1e-12);
        assert_eq!((dx[DELTA], dx[E_MAG]), (0.0, 0.0));
        // Damping acts on Δω without division by speed.
        let mut x2 = x.clone();
        x2[SPEED_DEV] = 0.01;
        p.derivatives(&x2, &out, 0.0, init.pmech0, OMEGA0, &mut dx);
        assert!((dx[SPEED_DEV] - (-p.d * 0.01) / (2.0 * p.h)).abs() < 1e-12);
        assert!((dx[DELTA] - OMEGA0 * 0.01).abs() < 1e-12);
    }

    #[test]
    fn h_zero_is_an_infinite_bus() {
        let p = GenclsParams { h: 0.0, d: 0.0 };
        assert!(p.is_infinite_bus() && !record().is_infinite_bus());
        let (v, i) = operating_point();
        let zs = c64::new(0.0, 1e-5);
        let (x, init, out) = check_equilibrium(&p, zs, v, i);
        let mut dx = vec![f64::NAN; STATES.len()];
        let mut x2 = x.clone();
        x2[SPEED_DEV] = 0.01;
        p.derivatives(&x2, &out, 0.0, init.pmech0 + 1.0, OMEGA0, &mut dx);
        assert_eq!(dx, vec![0.0; 3]);
        assert_eq!(MachineParams::Gencls(p).model().n_states(), 3);
    }

    /// PSS/E's initial rotor angle of the OMIB case (docs/models.md#gencls: 9.65576°).
    #[test]
    fn delta0_matches_psse() {
        let Some(dir) = validation_dir() else { return };
        let case = psse_case(&dir.join("Test01"), "OMIB.raw", "OMIB.dyr", "Test01_delta.csv", 102);
        assert!(matches!(case.model, MachineParams::Gencls(_)));
        let d = delta0_deg(&case);
        eprintln!("GENCLS: delta0 {d:.5} deg, PSS/E {:.5} deg", case.delta0_deg);
        assert!((d - case.delta0_deg).abs() < 1e-3, "{d} vs PSS/E {}", case.delta0_deg);
    }
}
