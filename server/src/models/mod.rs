//! The dynamic device library: one folder per family, one file per PSS/E model.
//!
//! * [`machine`] - GENCLS, GENROU, GENSAL, GENROE, GENSAE; CSVGN1 (static var compensator, a
//!   PSS/E machine model).
//! * [`exciter`] - IEEET1, ESDC1A, ESDC2A, EXAC1, EXAC2, ESAC1A, ESAC6A, ESST4B, EXPIC1, SCRX, SEXS,
//!   EXST1.
//! * [`governor`] - TGOV1, IEEEG1, IEESGO, HYGOV, GGOV1, GAST, DEGOV.
//! * [`stabilizer`] - IEEEST, PSS2A, PSS2B, PSS2C, STAB1.
//! * [`renewable`] - REGCA1, DERA1 (converters), REECA1, REECB1 (electrical control), REPCA1 (plant control):
//!   three families, one per role in a converter-interfaced unit.
//!
//! Each model file declares its DYR parameters with `params::dyr_params!`. [`REGISTRY`] is the
//! one list of supported DYR model names; the DYR reader ([`crate::io::dyr`]) looks names up there.
//!
//! Adding a model: write `models/<family>/<model>.rs`, add its variant to the family enum in
//! `models/<family>/mod.rs` and one line to [`REGISTRY`].

pub mod blocks;
pub mod exciter;
pub mod governor;
pub mod interface;
pub mod machine;
pub mod params;
pub mod renewable;
pub mod stabilizer;

pub use exciter::ExciterParams;
pub use governor::GovernorParams;
pub use machine::MachineParams;
pub use params::{CheckParams, DyrParams, ParamError};
pub use renewable::RenewableParams;
pub use stabilizer::StabilizerParams;

use exciter::*;
use governor::*;
use machine::*;
use renewable::*;
use stabilizer::*;

/// The component of a generator a model belongs to. A machine has at most one model per family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
pub enum ModelFamily {
    Machine,
    Exciter,
    Governor,
    Stabilizer,
    /// Renewable converter (REGCA1): takes the machine's place in a converter-interfaced unit.
    Converter,
    /// Renewable electrical control (REECB1).
    ElectricalControl,
    /// Renewable plant control (REPCA1).
    PlantControl,
}

impl ModelFamily {
    /// Lower-case name for messages ("machine", "exciter", ...).
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Machine => "machine",
            Self::Exciter => "exciter",
            Self::Governor => "governor",
            Self::Stabilizer => "stabilizer",
            Self::Converter => "converter",
            Self::ElectricalControl => "electrical control",
            Self::PlantControl => "plant control",
        }
    }
}

impl std::fmt::Display for ModelFamily {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The parameters of one DYR record, whatever its model.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub enum ModelParams {
    Machine(MachineParams),
    Exciter(ExciterParams),
    Governor(GovernorParams),
    Stabilizer(StabilizerParams),
    Renewable(RenewableParams),
}

impl ModelParams {
    /// PSS/E model name (e.g. `"GENROU"`).
    pub fn model_name(&self) -> &'static str {
        match self {
            Self::Machine(m) => m.model_name(),
            Self::Exciter(m) => m.model_name(),
            Self::Governor(m) => m.model_name(),
            Self::Stabilizer(m) => m.model_name(),
            Self::Renewable(m) => m.model_name(),
        }
    }

    /// A copy with the bounds named by `violations` moved out to the violating initial values
    /// (the "widen the violated limit" policy). Bounds not tied to a parameter stay.
    pub fn with_limits_widened(&self, violations: &[interface::LimitViolation]) -> ModelParams {
        let entry = lookup(self.model_name()).expect("every params type is registered");
        let mut values = self.to_values();
        for v in violations {
            let sides = [(v.value > v.high, v.high_from), (v.value < v.low, v.low_from)];
            for (violated, from) in sides {
                let (true, Some(f)) = (violated, from) else { continue };
                let Some(k) = entry.rust_field_names.iter().position(|n| *n == f.field) else { continue };
                if f.scale == 0.0 {
                    continue;
                }
                // A hair beyond the initial value, so the state sits inside the new bound.
                let target = v.value + 1e-9 * v.value.abs().max(1.0) * (if v.value > v.high { 1.0 } else { -1.0 });
                values[k] = (target - f.offset) / f.scale;
            }
        }
        let rebuilt = (entry.build)(&values).unwrap_or_else(|_| self.clone());
        // PowerWorld's reading of a DEGOV record has no registry entry of its own (the registry
        // builds PSS/E's): it stays PowerWorld's.
        match (self, rebuilt) {
            (Self::Governor(GovernorParams::DegovPowerWorld(_)), Self::Governor(GovernorParams::Degov(p))) => {
                governor::DegovPowerWorld(p).into()
            }
            (_, rebuilt) => rebuilt,
        }
    }

    pub fn family(&self) -> ModelFamily {
        match self {
            Self::Machine(_) => ModelFamily::Machine,
            Self::Exciter(_) => ModelFamily::Exciter,
            Self::Governor(_) => ModelFamily::Governor,
            Self::Stabilizer(_) => ModelFamily::Stabilizer,
            Self::Renewable(m) => m.family(),
        }
    }

    /// The record's values in DYR order (ICONs as reals).
    pub fn to_values(&self) -> Vec<f64> {
        match self {
            Self::Machine(m) => m.to_values(),
            Self::Exciter(m) => m.to_values(),
            Self::Governor(m) => m.to_values(),
            Self::Stabilizer(m) => m.to_values(),
            Self::Renewable(m) => m.to_values(),
        }
    }
}

/// One supported DYR model: its name, family, record layout and constructor.
#[derive(Debug, Clone, Copy)]
pub struct ModelEntry {
    /// Model name as PSS/E writes it (upper case).
    pub name: &'static str,
    /// Other names accepted for the same model and record layout.
    pub aliases: &'static [&'static str],
    pub family: ModelFamily,
    /// Number of integer parameters (ICONs); they come first in the record.
    pub icon_count: usize,
    /// Number of real parameters (CONs).
    pub con_count: usize,
    /// PSS/E symbols of the parameters in DYR order (ICONs first), for messages.
    pub field_names: &'static [&'static str],
    /// Rust field names of the parameters in DYR order (as the params struct names them).
    pub rust_field_names: &'static [&'static str],
    /// Builds the model from the record's values (ICONs first).
    pub build: fn(&[f64]) -> Result<ModelParams, ParamError>,
}

impl ModelEntry {
    /// Values a record of this model carries after the machine id.
    pub fn value_count(&self) -> usize {
        self.icon_count + self.con_count
    }

    /// True if `name` is this model's name or one of its aliases (case-insensitive).
    pub fn matches(&self, name: &str) -> bool {
        self.name.eq_ignore_ascii_case(name) || self.aliases.iter().any(|a| a.eq_ignore_ascii_case(name))
    }
}

/// Reads a record's values into the model's parameters and checks them ([`CheckParams`]).
fn build<P: DyrParams + CheckParams + Into<ModelParams>>(values: &[f64]) -> Result<ModelParams, ParamError> {
    let params = P::from_values(values)?;
    params.check()?;
    Ok(params.into())
}

const fn same_str(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut k = 0;
    while k < a.len() {
        if a[k] != b[k] {
            return false;
        }
        k += 1;
    }
    true
}

/// One registry line. The name and counts are written out so the list reads as a table; they are
/// checked at compile time against the params struct, so they cannot drift from it.
macro_rules! entry {
    ($name:literal, $family:ident, $icons:literal, $cons:literal, $params:ty $(, aliases = [$($alias:literal),*])?) => {{
        assert!(same_str($name, <$params>::NAME), "registry name differs from the params struct");
        assert!($icons == <$params>::ICON_COUNT, "registry ICON count differs from the params struct");
        assert!($cons == <$params>::CON_COUNT, "registry CON count differs from the params struct");
        ModelEntry {
            name: $name,
            aliases: &[$($($alias),*)?],
            family: ModelFamily::$family,
            icon_count: $icons,
            con_count: $cons,
            field_names: <$params>::PSSE_NAMES,
            rust_field_names: <$params>::FIELD_NAMES,
            build: build::<$params>,
        }
    }};
}

/// Every DYR model this crate reads. DYR names not listed here are unknown models.
pub static REGISTRY: &[ModelEntry] = &[
    //     DYR name   family      ICONs CONs  parameters
    entry!("GENCLS", Machine, 0, 2, GenclsParams),
    entry!("GENROU", Machine, 0, 14, GenrouParams),
    entry!("GENSAL", Machine, 0, 12, GensalParams),
    entry!("GENROE", Machine, 0, 14, GenroeParams),
    entry!("GENSAE", Machine, 0, 12, GensaeParams),
    entry!("CSVGN1", Machine, 0, 10, Csvgn1Params),
    entry!("IEEET1", Exciter, 0, 14, Ieeet1Params),
    entry!("ESDC1A", Exciter, 0, 16, Esdc1aParams),
    entry!("ESDC2A", Exciter, 0, 16, Esdc2aParams),
    entry!("EXAC1", Exciter, 0, 17, Exac1Params),
    entry!("EXAC2", Exciter, 0, 23, Exac2Params),
    entry!("ESAC1A", Exciter, 0, 19, Esac1aParams),
    entry!("ESAC6A", Exciter, 0, 23, Esac6aParams),
    entry!("ESST4B", Exciter, 0, 17, Esst4bParams),
    entry!("EXPIC1", Exciter, 0, 24, Expic1Params),
    entry!("SCRX", Exciter, 0, 8, ScrxParams),
    entry!("SEXS", Exciter, 0, 6, SexsParams),
    entry!("EXST1", Exciter, 0, 12, Exst1Params),
    entry!("TGOV1", Governor, 0, 7, Tgov1Params),
    entry!("IEEEG1", Governor, 2, 20, Ieeeg1Params),
    entry!("IEESGO", Governor, 0, 11, IeesgoParams),
    entry!("HYGOV", Governor, 0, 12, HygovParams),
    entry!("GGOV1", Governor, 2, 33, Ggov1Params),
    entry!("GAST", Governor, 0, 9, GastParams),
    entry!("DEGOV", Governor, 0, 10, DegovParams),
    entry!("IEEEST", Stabilizer, 2, 17, IeeestParams),
    entry!("PSS2A", Stabilizer, 6, 17, Pss2aParams),
    entry!("PSS2B", Stabilizer, 6, 23, Pss2bParams),
    entry!("PSS2C", Stabilizer, 6, 29, Pss2cParams),
    entry!("STAB1", Stabilizer, 0, 7, Stab1Params),
    entry!("REGCA1", Converter, 1, 14, Regca1Params),
    entry!("REECA1", ElectricalControl, 6, 45, Reeca1Params),
    entry!("REECB1", ElectricalControl, 5, 25, Reecb1Params),
    entry!("REPCA1", PlantControl, 7, 27, Repca1Params),
    entry!("DERA1", Converter, 6, 41, Dera1Params),
];

/// The registry entry for a DYR model name or alias (case-insensitive, surrounding blanks ignored).
pub fn lookup(name: &str) -> Option<&'static ModelEntry> {
    let name = name.trim();
    REGISTRY.iter().find(|e| e.matches(name))
}

/// The registry name closest to an unknown model name, for a "did you mean" hint: within one
/// edit (an insertion, deletion, substitution or swap of neighbours; two for names of 7 or more
/// characters), case-insensitive. None when nothing is that close: a model gridsim lacks is not
/// to be mistaken for another.
pub fn nearest_name(name: &str) -> Option<&'static str> {
    let name = name.trim().to_ascii_uppercase();
    let limit = if name.chars().count() >= 7 { 2 } else { 1 };
    REGISTRY
        .iter()
        .flat_map(|e| std::iter::once(e.name).chain(e.aliases.iter().copied()).map(move |n| (n, e.name)))
        .map(|(n, canonical)| (edit_distance(&name, &n.to_ascii_uppercase()), canonical))
        .filter(|&(d, _)| d <= limit)
        .min_by_key(|&(d, _)| d)
        .map(|(_, canonical)| canonical)
}

/// Optimal-string-alignment distance: Levenshtein plus the swap of two neighbouring characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    // d[i][j]: distance between the first i characters of a and the first j of b.
    let mut d = vec![vec![0usize; b.len() + 1]; a.len() + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    for j in 0..=b.len() {
        d[0][j] = j;
    }
    for i in 1..=a.len() {
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            d[i][j] = (d[i - 1][j] + 1).min(d[i][j - 1] + 1).min(d[i - 1][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                d[i][j] = d[i][j].min(d[i - 2][j - 2] + 1);
            }
        }
    }
    d[a.len()][b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    /// Values every model accepts ([`CheckParams`]): ICONs 0, CONs 1, but for the machine
    /// reactances (Xd ≥ X'd > X''d > Xl) and REGCA1's Lvpnt0 < Lvpnt1.
    pub(crate) fn sample_values(e: &ModelEntry) -> Vec<f64> {
        (0..e.value_count())
            .map(|k| match (k < e.icon_count, e.rust_field_names[k]) {
                (true, _) => 0.0,
                (false, "xl") => 0.1,
                (false, "xppd") => 0.2,
                (false, "xpd") => 0.3,
                (false, "xpq") => 0.5,
                (false, "lvpnt0") => 0.5,
                _ => 1.0,
            })
            .collect()
    }

    #[test]
    fn nearest_name_suggests_typos_only() {
        assert_eq!(nearest_name("IEET1"), Some("IEEET1")); // a letter missing
        assert_eq!(nearest_name("genrou "), Some("GENROU"));
        assert_eq!(nearest_name("GENRUO"), Some("GENROU")); // neighbours swapped
        assert_eq!(nearest_name("SEXSS"), Some("SEXS"));
        // Real PSS/E models gridsim does not have are not taken for another.
        assert_eq!(nearest_name("GAST"), Some("GAST")); // built now: the exact name
        assert_eq!(nearest_name("ESST1A"), None);
        assert_eq!(nearest_name("STAB2A"), None);
        // (PSS3B is one substitution from PSS2B since PSS2B is built: it gets that hint.)
        assert_eq!(nearest_name("PSS3B"), Some("PSS2B"));
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "ab"), 2);
    }

    #[test]
    fn registry_names_and_aliases_are_unique() {
        let mut seen = HashSet::new();
        for e in REGISTRY {
            for n in std::iter::once(&e.name).chain(e.aliases) {
                assert!(seen.insert(n.to_ascii_uppercase()), "{n} listed twice");
            }
        }
        assert_eq!(REGISTRY.len(), 35);
    }

    #[test]
    fn lookup_is_case_insensitive() {
        assert_eq!(lookup("genrou").map(|e| e.name), Some("GENROU"));
        assert_eq!(lookup(" Ggov1 ").map(|e| (e.family, e.icon_count, e.con_count)), Some((ModelFamily::Governor, 2, 33)));
        assert!(lookup("TGOV5").is_none());
        assert!(lookup("").is_none());
    }

    /// The models that share a record layout share its checks, reported under their own name.
    #[test]
    fn shared_checks_report_the_model_they_ran_for() {
        let broken = [
            ("GENROU", "tpdo", 0.0, "T'do"),
            ("GENROE", "tpdo", 0.0, "T'do"),
            ("GENSAL", "h", 0.0, "H"),
            ("GENSAE", "h", 0.0, "H"),
            ("REECA1", "qmax", -10.0, "Qmax"),
            ("REECB1", "qmax", -10.0, "Qmax"),
            ("PSS2A", "vstmax", -10.0, "VSTMAX"),
            ("PSS2B", "vs1max", -10.0, "VS1MAX"),
            ("PSS2C", "tw3", 0.0, "TW3"),
            ("GENCLS", "h", -1.0, "H"),
        ];
        for (name, rust_field, value, symbol) in broken {
            let e = lookup(name).unwrap();
            let mut values = sample_values(e);
            values[e.rust_field_names.iter().position(|f| *f == rust_field).unwrap()] = value;
            match (e.build)(&values) {
                Err(ParamError::Invalid { model, field, .. }) => assert_eq!((model, field), (name, symbol)),
                other => panic!("{name} with {rust_field} = {value}: {other:?}"),
            }
        }
    }

    /// Every model that declares its limits as bounds on single states
    /// ([`interface::DynamicModel::state_limits`], which the engine applies in one pass) clamps
    /// exactly those in `enforce_limits` (which the sub-stepping and the models' own tests
    /// call): at points inside, outside and far beyond the bounds, for the registry's sample
    /// values and for values spread out so that the bounds differ.
    #[test]
    fn declared_state_limits_are_what_enforce_limits_does() {
        use interface::DynamicModel;
        let mut declared = 0;
        let mut seed = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = move || {
            // xorshift64*: a fixed sequence, no dependency.
            seed ^= seed >> 12;
            seed ^= seed << 25;
            seed ^= seed >> 27;
            (seed.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
        };
        for e in REGISTRY {
            let sample = sample_values(e);
            let mut value_sets = vec![sample.clone()];
            for set in 0..20 {
                // Positive values spread over (0.1, 3); in half of the sets the lower bounds
                // ("…min" fields) negative, so that the limits straddle zero.
                let spread = sample.iter().zip(e.rust_field_names).enumerate().map(|(k, (&v, name))| {
                    let negate = set % 2 == 1 && name.ends_with("min");
                    if k < e.icon_count {
                        v
                    } else {
                        v * (0.1 + 2.9 * next()) * if negate { -1.0 } else { 1.0 }
                    }
                });
                value_sets.push(spread.collect());
            }
            let mut accepted = 0;
            for values in value_sets {
                let Ok(params) = (e.build)(&values) else { continue };
                let model: &dyn DynamicModel = match &params {
                    ModelParams::Machine(p) => p.model(),
                    ModelParams::Exciter(p) => p.model(),
                    ModelParams::Governor(p) => p.model(),
                    ModelParams::Stabilizer(p) => p.model(),
                    ModelParams::Renewable(_) => continue,
                };
                let Some(limits) = model.state_limits() else { continue };
                accepted += 1;
                let n = model.n_states();
                assert!(limits.iter().all(|l| l.state < n && l.lo <= l.hi), "{}: {limits:?}", e.name);
                for _ in 0..50 {
                    let scale = [1.0, 10.0, 1e300][(3.0 * next()) as usize % 3];
                    let x: Vec<f64> = (0..n).map(|_| scale * (2.0 * next() - 1.0)).collect();
                    let (mut by_model, mut declared_only) = (x.clone(), x.clone());
                    model.enforce_limits(&mut by_model);
                    limits.apply(&mut declared_only);
                    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&by_model), bits(&declared_only), "{} at {x:?}", e.name);
                }
            }
            if accepted > 0 {
                assert!(accepted >= 5, "{}: only {accepted} value sets were tried", e.name);
                declared += 1;
            }
        }
        // GENROU, GENSAL, IEEEST, ESST4B, EXPIC1, IEEET1, ESDC1A, ESDC2A, EXAC1, EXAC2, ESAC1A,
        // ESAC6A, SCRX, GGOV1, IEEEG1, HYGOV (and the registry's aliases of them).
        assert!(declared >= 16, "only {declared} models declare their limits");
    }

    #[test]
    fn every_entry_builds_its_own_model() {
        for e in REGISTRY {
            let m = (e.build)(&sample_values(e)).unwrap();
            assert_eq!(m.model_name(), e.name);
            assert_eq!(m.family(), e.family);
            assert_eq!(m.to_values().len(), e.value_count());
            assert_eq!(e.field_names.len(), e.value_count());
            assert!((e.build)(&vec![0.0; e.value_count() + 1]).is_err());
        }
    }

    #[test]
    fn params_serialize_externally_tagged() {
        let m = (lookup("GENCLS").unwrap().build)(&[3.0, 0.5]).unwrap();
        let json = serde_json::to_string(&m).unwrap();
        assert_eq!(json, r#"{"Machine":{"Gencls":{"h":3.0,"d":0.5}}}"#);
    }
}
