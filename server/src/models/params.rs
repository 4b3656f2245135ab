//! Parameter-declaration helper shared by every model file.
//!
//! A model's DYR record is a flat list of numbers: its ICONs (integers) first, then its CONs
//! (reals), in the order of the PSS/E data sheet. `dyr_params!` declares the `Params` struct for
//! such a record once, from one field list, and generates everything that follows from that list:
//!
//! * the struct itself (`Debug, Clone, PartialEq, serde::Serialize`), ICON fields as `i64` and
//!   CON fields as `f64`, each documented with its PSS/E symbol followed by the doc line written
//!   in the model file;
//! * `NAME`, `ICON_COUNT`, `CON_COUNT`, `VALUE_COUNT`, `FIELD_NAMES` (Rust field names) and
//!   `PSSE_NAMES` (PSS/E symbols), all in DYR order;
//! * `from_values(&[f64])` (checks the count and that every ICON is integral) and `to_values()`;
//! * an implementation of [`DyrParams`], which the registry in [`crate::models`] uses.
//!
//! ```ignore
//! dyr_params! {
//!     /// SEXS: simplified excitation system.
//!     pub struct SexsParams = "SEXS" {
//!         icons {}
//!         cons {
//!             /// lead/lag ratio, dimensionless.
//!             ta_tb = "TA/TB",
//!             // ...
//!         }
//!     }
//! }
//! ```

/// What a model's parameter list can be wrong about.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    #[error("{model}: expected {} values ({icons} ICONs + {cons} CONs), found {found}", icons + cons)]
    WrongCount { model: &'static str, icons: usize, cons: usize, found: usize },
    /// An ICON that is not an integer (e.g. 1.5). `index` is its 0-based position in DYR order.
    #[error("{model}: ICON {field} must be an integer, found {value}")]
    NotInteger { model: &'static str, field: &'static str, index: usize, value: f64 },
    /// A value the model cannot run with: a time constant it divides by that is not positive,
    /// limits given the wrong way round, a droop of zero. `field` is the PSS/E symbol; `rule`
    /// says what the value must be and why.
    #[error("{model}: {field} = {value} {rule}")]
    Invalid { model: &'static str, field: &'static str, value: f64, rule: String },
}

/// A model's own check of its parameter values, run once when a DYR record is read (every model
/// implements it, so each file says what it needs; a model that accepts any value returns
/// `Ok(())`). It rejects only what the model's equations cannot run with, never what PSS/E data
/// uses to switch a block off (a zero lag or transducer time constant is a pass-through, so those
/// are not checked here).
pub trait CheckParams {
    fn check(&self) -> Result<(), ParamError>;
}

/// `value > 0`: a time constant, inertia or gain that the model divides by.
pub fn positive(model: &'static str, field: &'static str, value: f64, why: &str) -> Result<(), ParamError> {
    if value > 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(ParamError::Invalid { model, field, value, rule: format!("must be > 0 ({why})") })
    }
}

/// `value >= 0` (finite): e.g. GENCLS's H, where 0 is an infinite bus.
pub fn non_negative(model: &'static str, field: &'static str, value: f64, why: &str) -> Result<(), ParamError> {
    if value >= 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(ParamError::Invalid { model, field, value, rule: format!("must be >= 0 ({why})") })
    }
}

/// `value != 0`: a droop or gain that the model divides by (either sign).
pub fn nonzero(model: &'static str, field: &'static str, value: f64, why: &str) -> Result<(), ParamError> {
    if value != 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(ParamError::Invalid { model, field, value, rule: format!("must not be 0 ({why})") })
    }
}

/// `low <= high` for a pair of limits, `(symbol, value)` each; reported on the upper one.
pub fn limits_ordered(model: &'static str, low: (&'static str, f64), high: (&'static str, f64)) -> Result<(), ParamError> {
    if low.1 <= high.1 {
        Ok(())
    } else {
        Err(ParamError::Invalid {
            model,
            field: high.0,
            value: high.1,
            rule: format!("is below {} = {} (the limits are the wrong way round)", low.0, low.1),
        })
    }
}

/// `a > b` strictly, `(symbol, value)` each, with the reason (e.g. a reactance ordering the
/// model's coefficients divide by); reported on `a`.
pub fn greater(model: &'static str, a: (&'static str, f64), b: (&'static str, f64), why: &str) -> Result<(), ParamError> {
    if a.1 > b.1 {
        Ok(())
    } else {
        Err(ParamError::Invalid { model, field: a.0, value: a.1, rule: format!("must be > {} = {} ({why})", b.0, b.1) })
    }
}

/// `a >= b`, as [`greater`] but allowing equality.
pub fn at_least(model: &'static str, a: (&'static str, f64), b: (&'static str, f64), why: &str) -> Result<(), ParamError> {
    if a.1 >= b.1 {
        Ok(())
    } else {
        Err(ParamError::Invalid { model, field: a.0, value: a.1, rule: format!("must be >= {} = {} ({why})", b.0, b.1) })
    }
}

/// The interface every generated `Params` struct implements.
pub trait DyrParams: Sized {
    /// The PSS/E model name as written in DYR files (upper case).
    const NAME: &'static str;
    const ICON_COUNT: usize;
    const CON_COUNT: usize;
    /// Rust field names in DYR order (ICONs first).
    const FIELD_NAMES: &'static [&'static str];
    /// PSS/E symbols of the fields in DYR order (ICONs first), for messages.
    const PSSE_NAMES: &'static [&'static str];
    fn from_values(values: &[f64]) -> Result<Self, ParamError>;
    fn to_values(&self) -> Vec<f64>;
}

/// Converts an ICON read as a number to an integer, rejecting fractions and non-finite values.
pub fn icon_value(model: &'static str, field: &'static str, index: usize, value: f64) -> Result<i64, ParamError> {
    // 2^53: beyond that an f64 no longer holds every integer exactly.
    if value.is_finite() && value.fract() == 0.0 && value.abs() <= 9_007_199_254_740_992.0 {
        Ok(value as i64)
    } else {
        Err(ParamError::NotInteger { model, field, index, value })
    }
}

/// Declares a model's parameter struct from its DYR field list; see the module documentation.
macro_rules! dyr_params {
    (
        $(#[doc = $sdoc:literal])*
        pub struct $name:ident = $model:literal {
            icons { $( $(#[doc = $idoc:literal])* $ifield:ident = $isym:literal, )* }
            cons { $( $(#[doc = $cdoc:literal])* $cfield:ident = $csym:literal, )* }
        }
    ) => {
        $(#[doc = $sdoc])*
        #[derive(Debug, Clone, PartialEq, serde::Serialize)]
        pub struct $name {
            $(
                #[doc = concat!("`", $isym, "` (ICON):")]
                $(#[doc = $idoc])*
                pub $ifield: i64,
            )*
            $(
                #[doc = concat!("`", $csym, "`:")]
                $(#[doc = $cdoc])*
                pub $cfield: f64,
            )*
        }

        impl $name {
            /// PSS/E model name as written in DYR files.
            pub const NAME: &'static str = $model;
            pub const ICON_COUNT: usize = <[&str]>::len(&[$(stringify!($ifield)),*]);
            pub const CON_COUNT: usize = <[&str]>::len(&[$(stringify!($cfield)),*]);
            /// Number of values after the machine id in a DYR record.
            pub const VALUE_COUNT: usize = Self::ICON_COUNT + Self::CON_COUNT;
            /// Rust field names in DYR order (ICONs first).
            pub const FIELD_NAMES: &'static [&'static str] =
                &[$(stringify!($ifield),)* $(stringify!($cfield),)*];
            /// PSS/E symbols in DYR order (ICONs first).
            pub const PSSE_NAMES: &'static [&'static str] = &[$($isym,)* $($csym,)*];

            /// Builds the parameters from the values of a DYR record (ICONs first, then CONs).
            pub fn from_values(values: &[f64]) -> Result<Self, $crate::models::params::ParamError> {
                if values.len() != Self::VALUE_COUNT {
                    return Err($crate::models::params::ParamError::WrongCount {
                        model: Self::NAME,
                        icons: Self::ICON_COUNT,
                        cons: Self::CON_COUNT,
                        found: values.len(),
                    });
                }
                #[allow(unused_mut, unused_variables)]
                let mut next = 0usize..;
                Ok(Self {
                    $(
                        $ifield: {
                            let k = next.next().unwrap_or(0);
                            $crate::models::params::icon_value(Self::NAME, $isym, k, values[k])?
                        },
                    )*
                    $(
                        $cfield: values[next.next().unwrap_or(0)],
                    )*
                })
            }

            /// The values in DYR order (ICONs as reals), the inverse of [`Self::from_values`].
            pub fn to_values(&self) -> Vec<f64> {
                vec![$(self.$ifield as f64,)* $(self.$cfield,)*]
            }
        }

        impl $crate::models::params::DyrParams for $name {
            const NAME: &'static str = $name::NAME;
            const ICON_COUNT: usize = $name::ICON_COUNT;
            const CON_COUNT: usize = $name::CON_COUNT;
            const FIELD_NAMES: &'static [&'static str] = $name::FIELD_NAMES;
            const PSSE_NAMES: &'static [&'static str] = $name::PSSE_NAMES;
            fn from_values(values: &[f64]) -> Result<Self, $crate::models::params::ParamError> {
                $name::from_values(values)
            }
            fn to_values(&self) -> Vec<f64> {
                $name::to_values(self)
            }
        }
    };
}
pub(crate) use dyr_params;

/// Declares a family enum (one variant per model), its `model_name()`, and the `From`
/// conversions from each model's params into the family enum and into [`super::ModelParams`].
macro_rules! family_enum {
    (
        $(#[doc = $edoc:literal])*
        pub enum $enum:ident => $top:ident {
            $( $(#[doc = $vdoc:literal])* $variant:ident($params:ty), )*
        }
    ) => {
        $(#[doc = $edoc])*
        #[derive(Debug, Clone, PartialEq, serde::Serialize)]
        pub enum $enum {
            $( $(#[doc = $vdoc])* $variant($params), )*
        }

        impl $enum {
            /// PSS/E model name (e.g. `"GENROU"`).
            pub fn model_name(&self) -> &'static str {
                match self {
                    $( Self::$variant(_) => <$params>::NAME, )*
                }
            }

            /// The record's values in DYR order (ICONs as reals).
            pub fn to_values(&self) -> Vec<f64> {
                match self {
                    $( Self::$variant(p) => p.to_values(), )*
                }
            }
        }

        $(
            impl From<$params> for $enum {
                fn from(p: $params) -> Self {
                    Self::$variant(p)
                }
            }
            impl From<$params> for $crate::models::ModelParams {
                fn from(p: $params) -> Self {
                    $crate::models::ModelParams::$top($enum::$variant(p))
                }
            }
        )*
    };
}
pub(crate) use family_enum;

#[cfg(test)]
pub(crate) mod test_util {
    use crate::io::dyr::{parse_dyr, DyrOptions};
    use crate::models::ModelParams;

    /// Parses a single-record DYR text and returns its model.
    pub(crate) fn parse_one(text: &str) -> ModelParams {
        let data = parse_dyr(text, "test.dyr", &DyrOptions::default()).unwrap_or_else(|e| panic!("record failed to parse: {e}"));
        assert_eq!(data.records.len(), 1, "expected exactly one record");
        data.records.into_iter().next().map(|r| r.model).unwrap()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    dyr_params! {
        /// A test model with two ICONs and two CONs.
        pub struct DemoParams = "DEMO" {
            icons {
                /// first ICON.
                mode = "MODE",
                /// second ICON.
                bus = "BUSR",
            }
            cons {
                /// a gain, pu.
                k = "K",
                /// a time constant, s.
                t = "T",
            }
        }
    }

    #[test]
    fn generated_constants_follow_the_field_list() {
        assert_eq!(DemoParams::NAME, "DEMO");
        assert_eq!(DemoParams::ICON_COUNT, 2);
        assert_eq!(DemoParams::CON_COUNT, 2);
        assert_eq!(DemoParams::FIELD_NAMES, &["mode", "bus", "k", "t"]);
        assert_eq!(DemoParams::PSSE_NAMES, &["MODE", "BUSR", "K", "T"]);
    }

    #[test]
    fn from_values_fills_fields_in_order_and_round_trips() {
        let p = DemoParams::from_values(&[1.0, 0.0, 3.5, 0.25]).unwrap();
        assert_eq!(p, DemoParams { mode: 1, bus: 0, k: 3.5, t: 0.25 });
        assert_eq!(p.to_values(), vec![1.0, 0.0, 3.5, 0.25]);
    }

    #[test]
    fn from_values_rejects_wrong_count() {
        let e = DemoParams::from_values(&[1.0, 0.0, 3.5]).unwrap_err();
        assert_eq!(e, ParamError::WrongCount { model: "DEMO", icons: 2, cons: 2, found: 3 });
        assert_eq!(e.to_string(), "DEMO: expected 4 values (2 ICONs + 2 CONs), found 3");
    }

    #[test]
    fn from_values_rejects_fractional_or_non_finite_icons() {
        let e = DemoParams::from_values(&[1.5, 0.0, 3.5, 0.25]).unwrap_err();
        assert_eq!(e, ParamError::NotInteger { model: "DEMO", field: "MODE", index: 0, value: 1.5 });
        assert!(e.to_string().contains("MODE"), "{e}");
        let e = DemoParams::from_values(&[1.0, f64::NAN, 3.5, 0.25]).unwrap_err();
        assert!(matches!(e, ParamError::NotInteger { field: "BUSR", index: 1, .. }), "{e:?}");
    }
}
