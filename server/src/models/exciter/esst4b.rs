//! ESST4B: IEEE 421.5 ST4B static excitation system, potential/compound source and
//! controlled rectifier (IEEE 421.5-2005 ST4B; PSS/E Model Library: ESST4B; docs/models.md#esst4b). No ICONs: 17 CONs.

use faer::c64;

use crate::models::blocks::{lag, limit, pi_nonwindup_sum, rectified_voltage, BlockOut};
use crate::models::interface::{
    check_limit, check_limit_fields, DynamicModel, ExciterInputs, ExciterModel, LimitField, LimitViolation, StateLimits,
};
use crate::models::params::dyr_params;

use super::common::{div_or_zero, lv_gate, summing};
use crate::models::params::{limits_ordered, CheckParams, ParamError};

dyr_params! {
    /// ESST4B: IEEE 421.5 ST4B static excitation system, potential/compound source and
    /// controlled rectifier (IEEE 421.5-2005 ST4B; PSS/E Model Library: ESST4B; docs/models.md#esst4b). No ICONs: 17 CONs.
    pub struct Esst4bParams = "ESST4B" {
        icons {}
        cons {
            /// voltage transducer time constant, s.
            tr = "TR",
            /// voltage regulator (outer PI) proportional gain, pu.
            kpr = "KPR",
            /// voltage regulator (outer PI) integral gain, pu/s.
            kir = "KIR",
            /// voltage regulator output maximum, pu.
            vrmax = "VRMAX",
            /// voltage regulator output minimum, pu.
            vrmin = "VRMIN",
            /// bridge firing lag time constant, s.
            ta = "TA",
            /// field current regulator (inner PI) proportional gain, pu.
            kpm = "KPM",
            /// field current regulator (inner PI) integral gain, pu/s.
            kim = "KIM",
            /// field current regulator output maximum, pu.
            vmmax = "VMMAX",
            /// field current regulator output minimum, pu.
            vmmin = "VMMIN",
            /// inner loop feedback gain, pu.
            kg = "KG",
            /// potential source gain, pu.
            kp = "KP",
            /// current source gain, pu.
            ki = "KI",
            /// exciter source voltage maximum, pu.
            vbmax = "VBMAX",
            /// rectifier loading factor, pu.
            kc = "KC",
            /// potential source reactance, pu on MBASE.
            xl = "XL",
            /// potential source phase angle, degrees.
            thetap = "THETAP",
        }
    }
}

impl CheckParams for Esst4bParams {
    /// What the equations cannot run with (see the doc comments of the fields).
    fn check(&self) -> Result<(), ParamError> {
        let m = Self::NAME;
        limits_ordered(m, ("VRMIN", self.vrmin), ("VRMAX", self.vrmax))?;
        limits_ordered(m, ("VMMIN", self.vmmin), ("VMMAX", self.vmmax))?;
        Ok(())
    }
}

/// Indices of the states in the model's slice, in [`Esst4bParams::STATES`] order.
const VM: usize = 0;
const XR: usize = 1;
const VR: usize = 2;
const XM: usize = 3;

/// ESST4B dynamics (IEEE 421.5-2005 ST4B; PSS/E Model Library: ESST4B; docs/models.md#esst4b).
///
/// Block diagram, in words:
/// * transducer `Vm = 1/(1+sTR) · ECOMP`;
/// * `Verr = VREF − Vm + VOTHSG + VUEL` (VUEL summed as on the data sheet; non-finite = 0);
/// * outer PI `VRPI = KPR·Verr + xR`, `dxR/dt = KIR·Verr`, **non-windup** output limits
///   [VRMIN, VRMAX] (the integrator freezes when the output is at a limit and pushed outward, and
///   `enforce_limits` keeps xR inside [VRMIN, VRMAX]);
/// * bridge firing lag `VR = 1/(1+sTA) · VRPI` (TA = 0: VR = VRPI; no limits on it);
/// * inner PI `VM = KPM·uM + xM`, `uM = VR − KG·EFD`, `dxM/dt = KIM·uM`, **non-windup** limits
///   [VMMIN, VMMAX]; then the LV gate with VOEL (non-finite VOEL = no limiter);
/// * source `VE = |KP·e^{jθP}·VT + j(KI + KP·e^{jθP}·XL)·IT|`, THETAP in **degrees**
///   (docs/models.md#esst4b), `VB = min(VE·FEX(KC·XADIFD/VE), VBMAX)`;
/// * `EFD = VB·VM`, computed algebraically from the states and the present inputs.
///
/// Decisions:
/// * KIM = 0 (all ACTIVSg2000 records; docs/models.md#esst4b): the adopted **pure-gain** form.
///   With KIM = 0 the inner PI is `VM = clamp(KPM·uM, VMMIN, VMMAX)`, the xM state is unused
///   (held at 0, derivative 0), and `VR0 = VM0/KPM + KG·EFD0`. The same rule is applied to the
///   outer PI with KIR = 0 (`VRPI = clamp(KPR·Verr)`, xR held at 0, `VREF = Vm0 + VR0/KPR`).
/// * KG ≠ 0 makes EFD = VB·VM and VM = clamp(KPM(VR − KG·EFD) + xM) an algebraic loop; it is solved
///   exactly (the fixed point of a decreasing piecewise-linear map:
///   `VM = clamp((KPM·VR + xM)/(1 + KPM·KG·VB))`). The VOEL gate is applied after that solution.
/// * Initial violations reported: "VR" (the outer PI output VR0) against [VRMIN, VRMAX] and "VM"
///   against [VMMIN, VMMAX], both naming their parameters (the "widen" policy moves them); "VB"
///   when the source gives VB0 ≤ 0 (no EFD can be produced): that bound has no parameter and
///   stays unresolved.
impl Esst4bParams {
    /// Transducer, outer PI integrator, bridge lag output, inner PI integrator.
    pub const STATES: &'static [&'static str] = &["vm", "xr", "vr", "xm"];

    /// Exciter source voltage VE from the terminal phasors.
    fn ve(&self, inputs: &ExciterInputs) -> f64 {
        // THETAP = 0 (every ACTIVSg2000 record) is the real KP exactly, without a sin/cos.
        let kp = if self.thetap == 0.0 { c64::new(self.kp, 0.0) } else { c64::from_polar(self.kp, self.thetap.to_radians()) };
        let j = c64::new(0.0, 1.0);
        // |·| as the square root of the squared magnitude: no overflow is possible at these
        // magnitudes, and it is several times cheaper than hypot.
        (kp * inputs.v + j * (kp * self.xl + self.ki) * inputs.i).norm_sqr().sqrt()
    }

    /// VB = min(VE·FEX(IN), VBMAX).
    fn vb(&self, inputs: &ExciterInputs) -> f64 {
        let ve = self.ve(inputs);
        (rectified_voltage(ve, self.kc, inputs.xadifd)).min(self.vbmax)
    }

    /// One of the two PI stages (outer: VRPI from Verr; inner: VM from uM), non-windup on the
    /// sum ([`pi_nonwindup_sum`]); with KI = 0 the pure-gain form (the state reads as 0).
    fn pi_stage(x: f64, u: f64, kp: f64, ki: f64, lo: f64, hi: f64) -> BlockOut {
        pi_nonwindup_sum(if ki == 0.0 { 0.0 } else { x }, u, kp, ki, lo, hi)
    }

    /// The regulator ahead of the inner loop: transducer, outer PI and bridge lag (the Vm, VRPI
    /// and VR blocks), which do not see the source VB.
    fn regulator(&self, x: &[f64], inputs: &ExciterInputs) -> (BlockOut, BlockOut, BlockOut) {
        let vm = lag(x[VM], inputs.ecomp, 1.0, self.tr);
        let verr = inputs.vref - vm.y + inputs.vothsg + summing(inputs.vuel);
        let vrpi = Self::pi_stage(x[XR], verr, self.kpr, self.kir, self.vrmin, self.vrmax);
        let vr = lag(x[VR], vrpi.y, 1.0, self.ta);
        (vm, vrpi, vr)
    }

    /// The derivatives when KG = 0, without the source VB: the same values as [`Self::signals`]
    /// gives, whose inner PI input `VR − KG·EFD` is then VR (but for the sign of a zero VR).
    fn regulator_derivatives(&self, x: &[f64], inputs: &ExciterInputs, dx: &mut [f64]) {
        let (vm, vrpi, vr) = self.regulator(x, inputs);
        dx[VM] = vm.dx;
        dx[XR] = vrpi.dx;
        dx[VR] = vr.dx;
        dx[XM] = Self::pi_stage(x[XM], vr.y, self.kpm, self.kim, self.vmmin, self.vmmax).dx;
    }

    /// All signals: (EFD, VRPI block, VR block, inner PI block).
    fn signals(&self, x: &[f64], inputs: &ExciterInputs) -> (f64, BlockOut, BlockOut, BlockOut) {
        let (_, vrpi, vr) = self.regulator(x, inputs);
        let vb = self.vb(inputs);
        let xm = if self.kim == 0.0 { 0.0 } else { x[XM] };
        // Solve the KG loop: VM = clamp(KPM·(VR − KG·VB·VM) + xM).
        // (KG = 0, every ACTIVSg2000 record: no loop, and no division by exactly 1.)
        let vm_free = if self.kg == 0.0 { self.kpm * vr.y + xm } else { (self.kpm * vr.y + xm) / (1.0 + self.kpm * self.kg * vb) };
        let efd_loop = vb * limit(vm_free, self.vmmin, self.vmmax);
        let inner = Self::pi_stage(x[XM], vr.y - self.kg * efd_loop, self.kpm, self.kim, self.vmmin, self.vmmax);
        let vm_out = lv_gate(inner.y, inputs.voel);
        let efd = vb * vm_out;
        (efd, vrpi, vr, BlockOut { y: vm_out, dx: inner.dx })
    }
}

impl DynamicModel for Esst4bParams {
    fn model_name(&self) -> &'static str {
        Self::NAME
    }
    fn state_names(&self) -> &'static [&'static str] {
        Self::STATES
    }
    fn state_limits(&self) -> Option<StateLimits> {
        Some(StateLimits::NONE.with_if(self.kir != 0.0, XR, self.vrmin, self.vrmax).with_if(self.kim != 0.0, XM, self.vmmin, self.vmmax))
    }
}

impl ExciterModel for Esst4bParams {
    fn init(&self, efd0: f64, inputs: &ExciterInputs, x: &mut [f64], violations: &mut Vec<LimitViolation>) -> f64 {
        let vb0 = self.vb(inputs);
        if vb0 <= 0.0 {
            check_limit(violations, "VB", vb0, f64::MIN_POSITIVE, self.vbmax);
        }
        let vm0 = div_or_zero(efd0, vb0);
        let (xm0, vr0) = if self.kim != 0.0 { (vm0, self.kg * efd0) } else { (0.0, div_or_zero(vm0, self.kpm) + self.kg * efd0) };
        let vmeas0 = inputs.ecomp;
        x[VM] = vmeas0;
        x[VR] = vr0;
        x[XM] = xm0;
        let vs = inputs.vothsg + summing(inputs.vuel);
        let vref = if self.kir != 0.0 {
            x[XR] = vr0;
            vmeas0 - vs
        } else {
            x[XR] = 0.0;
            vmeas0 - vs + div_or_zero(vr0, self.kpr)
        };
        check_limit_fields(violations, "VR", vr0, (self.vrmin, Some(LimitField::of("vrmin"))), (self.vrmax, Some(LimitField::of("vrmax"))));
        check_limit_fields(violations, "VM", vm0, (self.vmmin, Some(LimitField::of("vmmin"))), (self.vmmax, Some(LimitField::of("vmmax"))));
        vref
    }

    fn efd(&self, x: &[f64], inputs: &ExciterInputs) -> f64 {
        self.signals(x, inputs).0
    }

    fn derivatives(&self, x: &[f64], inputs: &ExciterInputs, dx: &mut [f64]) {
        self.efd_and_derivatives(x, inputs, dx);
    }

    /// VB (rectifier loading, |VE|) and the KG loop once for both.
    fn efd_and_derivatives(&self, x: &[f64], inputs: &ExciterInputs, dx: &mut [f64]) -> f64 {
        let (efd, vrpi, vr, vm) = self.signals(x, inputs);
        dx[VM] = lag(x[VM], inputs.ecomp, 1.0, self.tr).dx;
        dx[XR] = vrpi.dx;
        dx[VR] = vr.dx;
        dx[XM] = vm.dx;
        efd
    }

    /// With KG = 0 the regulator (transducer, outer PI, bridge lag, inner PI) does not see the
    /// source VB, which only EFD needs: the derivatives come from the regulator alone at the
    /// present inputs, and VB and EFD from one evaluation at the lagged ones.
    fn efd_lagged_and_derivatives(&self, x: &[f64], now: &ExciterInputs, lagged: &ExciterInputs, dx: &mut [f64]) -> f64 {
        if self.kg != 0.0 {
            self.efd_and_derivatives(x, now, dx);
            return self.efd(x, lagged);
        }
        self.regulator_derivatives(x, now, dx);
        self.signals(x, lagged).0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::blocks::{fex, rectifier_load};
    use crate::models::params::test_util::parse_one;
    use crate::models::params::ParamError;
    use crate::models::{ExciterParams, ModelParams};

    /// From shared/cases/ACTIVSg2000/ACTIVSg2000.dyr.
    const RECORD: &str = r#"  1048 'ESST4B' 1  0  3.9436  3.9436  1  -1  0  1  0  1  -1  0  6.8885  0  8.7286  0.08  0  0  /"#;

    #[test]
    fn parses_a_real_record() {
        let ModelParams::Exciter(ExciterParams::Esst4b(p)) = parse_one(RECORD) else {
            panic!("not a ESST4B record");
        };
        assert_eq!(p.tr, 0.0);
        assert_eq!(p.kpr, 3.9436);
        assert_eq!(p.vrmin, -1.0);
        assert_eq!(p.kim, 0.0);
        assert_eq!(p.kp, 6.8885);
        assert_eq!(p.vbmax, 8.7286);
        assert_eq!(p.kc, 0.08);
        assert_eq!(p.thetap, 0.0);
    }

    #[test]
    fn shares_its_evaluations_to_the_bit() {
        use super::super::common::test_util::{assert_shared_evaluations_match, init_at_rest, inputs, moved_point};
        let ModelParams::Exciter(ExciterParams::Esst4b(record)) = parse_one(RECORD) else {
            panic!("not a ESST4B record");
        };
        // The ACTIVSg2000 record (TR = 0, KG = 0, KIM = 0: the regulator-only derivatives), then
        // with a transducer lag and the inner integrator, then with the KG loop (two evaluations).
        let mut variants = vec![record.clone()];
        variants.push(Esst4bParams { tr: 0.02, kim: 0.5, ta: 0.01, ..record.clone() });
        variants.push(Esst4bParams { kg: 0.2, ..record.clone() });
        for p in &variants {
            let (x, lagged, _) = init_at_rest(p, 2.0, inputs(2.0));
            let (x, now, lagged) = moved_point(&x, &lagged);
            assert_shared_evaluations_match(p, &x, &now, &lagged);
        }
    }

    #[test]
    fn rejects_a_wrong_value_count() {
        assert_eq!((Esst4bParams::ICON_COUNT, Esst4bParams::CON_COUNT), (0, 17));
        for n in [Esst4bParams::VALUE_COUNT - 1, Esst4bParams::VALUE_COUNT + 1] {
            let e = Esst4bParams::from_values(&vec![0.0; n]).unwrap_err();
            assert!(matches!(e, ParamError::WrongCount { found, .. } if found == n), "{e}");
        }
    }

    use super::super::common::test_util::{derivs, init_at_rest, inputs};
    use crate::models::interface::{DynamicModel, ExciterModel};

    fn record() -> Esst4bParams {
        let ModelParams::Exciter(ExciterParams::Esst4b(p)) = parse_one(RECORD) else {
            panic!("not a ESST4B record");
        };
        p
    }

    #[test]
    fn initialises_at_rest() {
        let p = record();
        let (x, inp, viol) = init_at_rest(&p, 2.0, inputs(2.0));
        assert!(viol.is_empty(), "{viol:?}");
        // KIM = 0: pure gain, VR0 = VM0/KPM; KIR ≠ 0: VREF = Vm0.
        assert_eq!(x[XM], 0.0);
        assert!((inp.vref - inp.ecomp).abs() < 1e-15);
        let vb = (p.kp * 1.02 * fex(rectifier_load(p.kc, 2.0, p.kp * 1.02))).min(p.vbmax);
        assert!((x[VR] - 2.0 / vb).abs() < 1e-12);
        // The other forms: inner integrator, KIR = 0, the KG loop, TA and TR, a source angle.
        let mut q = p.clone();
        q.kim = 2.0;
        q.kg = 0.3;
        q.ta = 0.02;
        q.tr = 0.01;
        q.thetap = 10.0;
        q.ki = 0.5;
        q.xl = 0.1;
        init_at_rest(&q, 2.0, inputs(2.0));
        q.kir = 0.0;
        init_at_rest(&q, 2.0, inputs(2.0));
    }

    #[test]
    fn vref_step() {
        let p = record();
        let (x, mut inp, _) = init_at_rest(&p, 2.0, inputs(2.0));
        let vb = p.efd(&x, &inp) / x[VR];
        inp.vref += 0.01;
        let dx = derivs(&p, &x, &inp);
        assert!((dx[XR] - p.kir * 0.01).abs() < 1e-12, "dxR/dt {}", dx[XR]);
        // TA = 0, KIM = 0: the proportional paths act on EFD at once.
        let efd = p.efd(&x, &inp);
        assert!((efd - (2.0 + vb * p.kpm * p.kpr * 0.01)).abs() < 1e-12, "EFD {efd}");
        // With a firing lag the lag moves first.
        let mut q = p.clone();
        q.ta = 0.05;
        let (x, mut inp, _) = init_at_rest(&q, 2.0, inputs(2.0));
        inp.vref += 0.01;
        let dx = derivs(&q, &x, &inp);
        assert!((dx[VR] - q.kpr * 0.01 / q.ta).abs() < 1e-12);
    }

    #[test]
    fn regulator_is_non_windup() {
        let p = record();
        let (mut x, mut inp, _) = init_at_rest(&p, 2.0, inputs(2.0));
        x[XR] = 50.0;
        p.enforce_limits(&mut x);
        assert_eq!(x[XR], p.vrmax);
        inp.vref += 1.0;
        assert_eq!(derivs(&p, &x, &inp)[1], 0.0, "frozen at VRMAX");
        inp.vref -= 0.2;
        // Output still at VRMAX (KPR·0.8 + 1 > 1), pushed outward: still frozen.
        assert_eq!(derivs(&p, &x, &inp)[1], 0.0);
        inp.vref -= 0.9;
        assert!(derivs(&p, &x, &inp)[1] < 0.0, "leaves the limit when the error turns back");
        inp.vref -= 2.0;
        assert_eq!(derivs(&p, &x, &inp)[1], 0.0, "output at VRMIN, pushed down: frozen");
        inp.vref += 2.9;
        // The inner loop clamps VM: EFD ≤ VB·VMMAX.
        inp.vref += 100.0;
        let vb = p.vb(&inp);
        assert!((p.efd(&x, &inp) - vb * p.vmmax).abs() < 1e-12);
        // VOEL gate.
        inp.voel = 0.1;
        assert!((p.efd(&x, &inp) - vb * 0.1).abs() < 1e-12);
    }

    /// ACTIVSg2000 ESST4B units whose power-flow field voltage needs VM0 = EFD0/VB0 > 1 = VMMAX
    /// (and, KIM = 0, VR0 = VM0/KPM > VRMAX): buses 4093 (VR only: VMMAX = 4.6), 6079, 7422 id 1
    /// and 4192 id 4. With the bounds kept EFD drops at t = 0+ (bus 4093: 1.67 → VB0·VRMAX =
    /// 0.92); the checks name VRMAX and VMMAX, and the widened units start at rest.
    #[test]
    fn activsg2000_units_above_their_limits_start_at_rest_once_widened() {
        use super::super::common::test_util::{inputs_at, widened_at_rest};
        let cases = [
            (
                "  4093 'ESST4B' 1  0  21.3722  0.7781  1  -1  0  1  0  4.6  -4.6  0  1  0  6.4053  0.0874  0  0  /",
                c64::new(0.49081591971440963, -0.8827229083664354),
                c64::new(0.3345610878854214, -0.7553944622834753),
                1.6695806030914921,
                &["VR"][..],
            ),
            (
                "  6079 'ESST4B' 1  0  51.3589  1.1043  1  -1  0  1  0  1  -1  0  1  0  7.4281  0.1145  0  0  /",
                c64::new(0.866421716463135, -0.5236263722348327),
                c64::new(0.46328602444171074, -0.1626427177144413),
                1.3148788659985113,
                &["VR", "VM"][..],
            ),
            (
                "  7422 'ESST4B' 1  0  3.0668  3.0668  1  -1  0  1  0  1  -1  0  5.4205  0  8.5241  0.08  0  0  /",
                c64::new(0.9220639151993597, -0.4810386016602285),
                c64::new(-2.2846795832070232, -4.905649708429249),
                22.58686474906761,
                &["VR", "VM"][..],
            ),
            (
                "  4192 'ESST4B' 4  0  3.8204  3.8204  1  -1  0  1  0  1  -1  0  5.5548  0  8.2122  0.08  0  0  /",
                c64::new(0.6456870762131109, -0.7896126896215411),
                c64::new(-0.6696648422232425, -1.6000294397598915),
                5.723475530296752,
                &["VR", "VM"][..],
            ),
        ];
        for (rec, v, i, ifd, expect) in cases {
            let ModelParams::Exciter(e) = parse_one(rec) else { panic!() };
            let (viol, _, efd_kept) = widened_at_rest(&e, ifd, inputs_at(v, i, ifd));
            let names: Vec<_> = viol.iter().map(|v| v.quantity).collect();
            assert_eq!(names, expect, "{rec}");
            assert!(efd_kept < ifd - 0.1, "EFD(0+) {efd_kept} with the limits kept vs EFD0 {ifd}");
        }
    }
}
