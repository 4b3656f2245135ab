//! SCRX: bus-fed or solid-fed static exciter (PSS/E Model Library: SCRX; docs/models.md#scrx).

use crate::models::blocks::{lag_nonwindup, lead_lag, BlockOut};
use crate::models::interface::{check_limit_fields, DynamicModel, ExciterInputs, ExciterModel, LimitField, LimitViolation, StateLimits};
use crate::models::params::dyr_params;

use super::common::{div_or_zero, summed_signals, summing};
use crate::models::params::{limits_ordered, positive, CheckParams, ParamError};

dyr_params! {
    /// SCRX: bus-fed or solid-fed static exciter (PSS/E Model Library: SCRX; docs/models.md#scrx).
    pub struct ScrxParams = "SCRX" {
        icons {}
        cons {
            /// lead/lag time constant ratio.
            ta_tb = "TA/TB",
            /// lag time constant, s (> 0).
            tb = "TB",
            /// gain, pu.
            k = "K",
            /// exciter time constant, s (0 allowed).
            te = "TE",
            /// field voltage minimum, pu of the EFD base.
            emin = "EMIN",
            /// field voltage maximum, pu of the EFD base.
            emax = "EMAX",
            /// supply: 0 = bus fed (output × ETERM), 1 = solid fed.
            cswitch = "CSWITCH",
            /// crowbar resistance ratio: 0 = negative field current allowed.
            rc_rfd = "rc/rfd",
        }
    }
}

impl CheckParams for ScrxParams {
    /// What the equations cannot run with (see the doc comments of the fields).
    fn check(&self) -> Result<(), ParamError> {
        let m = Self::NAME;
        positive(m, "TB", self.tb, "the lag divides by TB")?;
        limits_ordered(m, ("EMIN", self.emin), ("EMAX", self.emax))?;
        Ok(())
    }
}

/// Indices of the states in the model's slice, in [`ScrxParams::STATES`] order.
const XLL: usize = 0;
const EBR: usize = 1;

/// SCRX dynamics (PSS/E Model Library: SCRX; docs/models.md#scrx).
///
/// Block diagram, in words: no transducer; `Verr = VREF − ECOMP + VS`,
/// `VS = VOTHSG + VUEL + VOEL` (summing point, non-finite = 0); lead-lag `(1+sTA)/(1+sTB)` with
/// `TA = (TA/TB)·TB` (state `xll`); `Ebr = K/(1+sTE)` with **non-windup** limits [EMIN, EMAX]
/// (state `ebr`; TE = 0: clamped gain, algebraic); `Ebridge = Ebr·ETERM` (CSWITCH = 0, bus fed)
/// or `Ebr` (CSWITCH ≠ 0, solid fed); negative field current logic: rc/rfd = 0 lets the
/// exciter carry negative current (EFD = Ebridge, docs/models.md#scrx, [E32]/[P]); rc/rfd > 0:
/// `EFD = Ebridge` if XADIFD ≥ 0, else `−(rc/rfd)·XADIFD`.
///
/// Init: Ebr0 = EFD0/ETERM0 (bus fed) or EFD0; xll0 = Ebr0/K; VREF = ECOMP0 − VS0 + Ebr0/K.
/// Initial violation: "EBR" against [EMIN, EMAX].
impl ScrxParams {
    /// Lead-lag state and bridge voltage (before the ETERM factor).
    pub const STATES: &'static [&'static str] = &["xll", "ebr"];

    fn bus_fed(&self) -> bool {
        self.cswitch == 0.0
    }

    fn verr(inputs: &ExciterInputs) -> f64 {
        inputs.vref - inputs.ecomp + summed_signals(inputs)
    }

    fn blocks(&self, x: &[f64], inputs: &ExciterInputs) -> (BlockOut, BlockOut) {
        let ll = lead_lag(x[XLL], Self::verr(inputs), self.ta_tb * self.tb, self.tb);
        let ebr = lag_nonwindup(x[EBR], ll.y, self.k, self.te, self.emin, self.emax);
        (ll, ebr)
    }
}

impl DynamicModel for ScrxParams {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        Self::STATES
    }
    fn state_limits(&self) -> Option<StateLimits> {
        Some(StateLimits::NONE.with_if(self.te != 0.0, EBR, self.emin, self.emax))
    }
}

impl ExciterModel for ScrxParams {
    fn init(&self, efd0: f64, inputs: &ExciterInputs, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> f64 {
        let ebr0 = if self.bus_fed() { div_or_zero(efd0, inputs.eterm) } else { efd0 };
        let vll0 = div_or_zero(ebr0, self.k);
        x[XLL] = vll0;
        x[EBR] = ebr0;
        check_limit_fields(violations, "EBR", ebr0, (self.emin, Some(LimitField::of("emin"))), (self.emax, Some(LimitField::of("emax"))));
        inputs.ecomp - inputs.vothsg - summing(inputs.vuel) - summing(inputs.voel) + vll0
    }

    fn efd(&self, x: &[f64], inputs: &ExciterInputs) -> f64 {
        let ebr = self.blocks(x, inputs).1.y;
        let ebridge = if self.bus_fed() { ebr * inputs.eterm } else { ebr };
        if self.rc_rfd > 0.0 && inputs.xadifd < 0.0 {
            -self.rc_rfd * inputs.xadifd
        } else {
            ebridge
        }
    }

    fn derivatives(&self, x: &[f64], inputs: &ExciterInputs, dx: &mut [f64]) {
        let (ll, ebr) = self.blocks(x, inputs);
        dx[XLL] = ll.dx;
        dx[EBR] = ebr.dx;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::params::test_util::parse_one;
    use crate::models::params::ParamError;
    use crate::models::{ExciterParams, ModelParams};

    /// From shared/cases/ACTIVSg2000/ACTIVSg2000.dyr.
    const RECORD: &str = r#"  3105 'SCRX' 1  0.1  10.01  100  0  -4  5  0  0  /"#;

    #[test]
    fn parses_a_real_record() {
        let ModelParams::Exciter(ExciterParams::Scrx(p)) = parse_one(RECORD) else {
            panic!("not a SCRX record");
        };
        assert_eq!(p.ta_tb, 0.1);
        assert_eq!(p.tb, 10.01);
        assert_eq!(p.k, 100.0);
        assert_eq!(p.emin, -4.0);
        assert_eq!(p.emax, 5.0);
        assert_eq!(p.cswitch, 0.0);
        assert_eq!(p.rc_rfd, 0.0);
    }

    #[test]
    fn rejects_a_wrong_value_count() {
        assert_eq!((ScrxParams::ICON_COUNT, ScrxParams::CON_COUNT), (0, 8));
        for n in [ScrxParams::VALUE_COUNT - 1, ScrxParams::VALUE_COUNT + 1] {
            let e = ScrxParams::from_values(&vec![0.0; n]).unwrap_err();
            assert!(matches!(e, ParamError::WrongCount { found, .. } if found == n), "{e}");
        }
    }

    use super::super::common::test_util::{derivs, init_at_rest, inputs};
    use crate::models::interface::{DynamicModel, ExciterModel};

    fn record() -> ScrxParams {
        let ModelParams::Exciter(ExciterParams::Scrx(p)) = parse_one(RECORD) else {
            panic!("not a SCRX record");
        };
        p
    }

    #[test]
    fn initialises_at_rest() {
        let p = record();
        let (x, _, viol) = init_at_rest(&p, 2.0, inputs(2.0));
        assert!(viol.is_empty(), "{viol:?}");
        assert!((x[EBR] - 2.0 / 1.02).abs() < 1e-12, "bus fed: Ebr0 = EFD0/ETERM0");
        let mut q = p.clone();
        q.te = 0.05;
        q.cswitch = 1.0;
        init_at_rest(&q, 2.0, inputs(2.0));
    }

    #[test]
    fn vref_step() {
        let p = record();
        let (x, mut inp, _) = init_at_rest(&p, 2.0, inputs(2.0));
        inp.vref += 0.01;
        let dx = derivs(&p, &x, &inp);
        assert!((dx[XLL] - 0.01 / p.tb).abs() < 1e-12);
        // TE = 0: the lead acts on EFD at once.
        let efd = p.efd(&x, &inp);
        assert!((efd - (2.0 + p.k * p.ta_tb * 0.01 * inp.eterm)).abs() < 1e-12, "EFD {efd}");
    }

    #[test]
    fn limits_and_negative_current() {
        let mut p = record();
        p.te = 0.05;
        let (mut x, mut inp, _) = init_at_rest(&p, 2.0, inputs(2.0));
        x[EBR] = 100.0;
        p.enforce_limits(&mut x);
        assert_eq!(x[EBR], p.emax);
        inp.vref += 1.0;
        assert_eq!(derivs(&p, &x, &inp)[1], 0.0);
        inp.vref -= 2.0;
        assert!(derivs(&p, &x, &inp)[1] < 0.0);
        // rc/rfd = 0: negative field current passes; rc/rfd > 0: crowbar.
        inp.xadifd = -0.5;
        assert_eq!(p.efd(&x, &inp), p.emax * inp.eterm);
        p.rc_rfd = 10.0;
        assert_eq!(p.efd(&x, &inp), 5.0);
    }

    /// ACTIVSg2000 buses 3105 and 6266 (SCRX, bus fed, EMAX = 5): the power flow asks for
    /// EBR0 = EFD0/ETERM0 above EMAX. Before the EBR check named its parameters the violation
    /// stayed and EFD fell from 6.46 to EMAX·ETERM = 4.8 at t = 0+ (bus 3105); with EMAX widened
    /// the unit starts at rest.
    #[test]
    fn activsg2000_units_above_emax_start_at_rest_once_widened() {
        use super::super::common::test_util::{inputs_at, widened_at_rest};
        use faer::c64;
        let rec = |bus: &str| format!("{bus} 'SCRX' 1  0.1  10.01  100  0  -4  5  0  0  /");
        let cases = [
            (
                "3105",
                c64::new(0.7466978811454115, -0.6749085729652268),
                c64::new(1.8495949076103984, -1.6167132370808008),
                6.4594125216811555,
            ),
            ("6266", c64::new(0.7895602493734839, -0.641416133566956), c64::new(1.315541019954005, -2.2782418897037733), 5.193082085109879),
        ];
        for (bus, v, i, ifd) in cases {
            let p = parse_one(&rec(bus));
            let ModelParams::Exciter(e) = &p else { panic!() };
            let (viol, _, efd_kept) = widened_at_rest(e, ifd, inputs_at(v, i, ifd));
            assert_eq!(viol[0].quantity, "EBR");
            assert!((efd_kept - 5.0 * v.norm()).abs() < 1e-12, "bus {bus}: EFD(0+) {efd_kept} with EMAX kept");
        }
    }
}
