//! The cases a server can simulate: the embedded IEEE 9-bus case and the case folders given with
//! `--case-dir`. A case is loaded once, on first use, through the engine's [`Case`] (the same
//! reading, checks and power flow as `gridsim simulate`); its sessions share it and start from
//! copies of its t = 0 simulation.

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use crate::case::{Case, CaseData, CaseError, Input};
use crate::dynamics::SimOptions;
use crate::io::dyr::{DyrData, DyrOptions};
use crate::models::ModelFamily;
use crate::network::Network;
use crate::powerflow::PowerFlowOptions;
use crate::scenario::{ControlledGenerator, ScenarioError, ScenarioFile, ScenarioParams};

use super::error::SessionError;

const IEEE9_RAW: &str = include_str!("../../../cases/ieee9/ieee9.raw");
const IEEE9_DYR: &str = include_str!("../../../cases/ieee9/ieee9.dyr");
/// The project's own scenarios, by case name: used when a case folder has no scenario.toml.
const BUILTIN_SCENARIOS: &[(&str, &str, &str)] = &[
    ("ieee9", "cases/ieee9/scenario.toml", include_str!("../../../cases/ieee9/scenario.toml")),
    ("ACTIVSg2000", "cases/ACTIVSg2000/scenario.toml", include_str!("../../../cases/ACTIVSg2000/scenario.toml")),
];
/// The project's own DYR files, by case name and file name: used when a scenario file names one
/// (`dyr`, `[variants.NAME]`) that the case folder does not hold.
const BUILTIN_DYR: &[(&str, &str, &str, &str)] =
    &[("ACTIVSg2000", "renewables.dyr", "cases/ACTIVSg2000/renewables.dyr", include_str!("../../../cases/ACTIVSg2000/renewables.dyr"))];

enum CaseSource {
    Embedded {
        raw: &'static str,
        dyr: &'static str,
    },
    /// A case folder's RAW file and its DYR files, read in order (a later file's records add to
    /// the earlier ones', as `gridsim simulate --dyr A --dyr B`).
    Files {
        raw: PathBuf,
        dyr: Vec<DyrSource>,
    },
}

#[derive(Clone)]
enum DyrSource {
    File(PathBuf),
    /// The project's file (BUILTIN_DYR): its repository path and text.
    Builtin {
        source: &'static str,
        text: &'static str,
    },
}

impl DyrSource {
    fn name(&self) -> String {
        match self {
            DyrSource::File(p) => p.display().to_string(),
            DyrSource::Builtin { source, .. } => source.to_string(),
        }
    }

    fn input(&self) -> Input<'_> {
        match self {
            DyrSource::File(p) => Input::Path(p),
            DyrSource::Builtin { source, text } => Input::Text { name: source, text },
        }
    }
}

/// A case, loaded on first use.
pub struct CaseEntry {
    pub name: String,
    /// The case a variant belongs to (its own name for a case itself).
    pub base: String,
    source: CaseSource,
    scenario_text: String,
    scenario_source: String,
    /// No scenario file: the monitored buses and controlled generators come from the case.
    default_scenario: bool,
    loaded: OnceLock<Result<Arc<LoadedCase>, LoadError>>,
}

#[derive(Debug, Clone)]
enum LoadError {
    Unsupported(String),
    Failed(String),
}

/// A parsed and solved case, shared by its sessions.
pub struct LoadedCase {
    pub name: String,
    pub source: String,
    /// The engine's case: network, DYR data, power flow, and the t = 0 simulation its episodes copy.
    pub case: Case,
    pub scenarios: ScenarioFile,
    /// The default scenario.
    pub scenario: ScenarioParams,
    /// The DYR files read, in order (the project's own by their repository path).
    pub dyr_files: Vec<String>,
    /// Initial Vref of every generator that has an exciter, by (bus, id).
    pub initial_vref: Vec<((u32, String), f64)>,
    pub n_buses: usize,
    pub n_generators: usize,
    /// Wall time of the load (parse, power flow, check), ms.
    pub load_ms: f64,
    /// Warmed-up simulations of this case's scenarios, forked on Reset.
    pub warmup_cache: crate::scenario::WarmupCache,
}

impl LoadedCase {
    pub fn network(&self) -> &Network {
        self.case.network()
    }

    pub fn initial_vref(&self, bus: u32, id: &str) -> f64 {
        let id = crate::network::normalize_id(id);
        self.initial_vref.iter().find(|((b, i), _)| *b == bus && *i == id).map(|(_, v)| *v).unwrap_or(f64::NAN)
    }
}

/// What the server can simulate.
pub struct CaseSet {
    entries: Vec<CaseEntry>,
}

impl CaseSet {
    /// The embedded IEEE 9-bus case plus the case folders of `case_dirs`. Each `--case-dir` is a
    /// case folder itself (it holds a RAW file) or a parent of case folders (the usual
    /// `--case-dir ../shared/cases`). A case folder holds a RAW file and a DYR file, and
    /// optionally `scenario.toml`; without one the project's scenario for a case of that name is
    /// used, or else the default scenario ([`default_scenario`]). The scenario file's `dyr` list
    /// names the case's DYR files, read in order (a later file's records add to the earlier ones',
    /// then one [`DyrData::check_against`], as `gridsim simulate --dyr A --dyr B`), and each of its
    /// `[variants.NAME]` adds a case `<folder>-NAME` reading the case's DYR files and then the
    /// variant's; a named file the folder lacks is the project's of that name ([`BUILTIN_DYR`]).
    /// A variant is an entry of its own: its own loaded data and warm-up cache.
    ///
    /// Errors (the server does not start): a `--case-dir` that cannot be read or holds no case
    /// folder, a case folder with a RAW file but no DYR file, a scenario file that does not parse
    /// or names a DYR file that is neither in the folder nor the project's.
    /// A subfolder of a parent without a RAW file is not a case: it is skipped with a warning.
    pub fn discover(case_dirs: &[PathBuf]) -> Result<Self, String> {
        let (_, src, text) = BUILTIN_SCENARIOS[0];
        let mut entries = vec![CaseEntry {
            name: "ieee9".into(),
            base: "ieee9".into(),
            source: CaseSource::Embedded { raw: IEEE9_RAW, dyr: IEEE9_DYR },
            scenario_text: text.into(),
            scenario_source: src.into(),
            default_scenario: false,
            loaded: OnceLock::new(),
        }];
        for dir in case_dirs {
            let case_folders = if find_file(dir, "", "raw")?.is_some() {
                vec![dir.clone()]
            } else {
                let rd = std::fs::read_dir(dir).map_err(|e| format!("--case-dir {}: {e}", dir.display()))?;
                let mut subdirs: Vec<PathBuf> = rd.filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.is_dir()).collect();
                subdirs.sort();
                let mut cases = Vec::new();
                for sub in subdirs {
                    if sub.file_name().is_some_and(|n| n.to_string_lossy().starts_with('.')) {
                        continue; // .git and the like
                    }
                    if find_file(&sub, "", "raw")?.is_some() {
                        cases.push(sub);
                    } else {
                        tracing::warn!(dir = %sub.display(), "no RAW file in this folder of --case-dir {}: not a case, skipped", dir.display());
                    }
                }
                if cases.is_empty() {
                    return Err(format!(
                        "--case-dir {}: no case in it (a case folder holds a RAW file and a DYR file; give the case folder or a folder of case folders)",
                        dir.display()
                    ));
                }
                cases
            };
            for sub in case_folders {
                let mut folder_entries = CaseEntry::from_folder(&sub)?.into_iter();
                let entry = folder_entries.next().expect("a case folder gives its case first");
                let name = entry.name.clone();
                if let Some(k) = entries.iter().position(|e| e.name.eq_ignore_ascii_case(&name)) {
                    tracing::info!(case = %name, dir = %sub.display(), "case folder replaces the case of the same name");
                    entries[k] = entry;
                    // and its variants (the new folder's scenario names its own).
                    entries.retain(|e| e.name == e.base || !e.base.eq_ignore_ascii_case(&name));
                } else {
                    entries.push(entry);
                }
                for v in folder_entries {
                    match entries.iter().position(|e| e.name.eq_ignore_ascii_case(&v.name)) {
                        Some(k) => entries[k] = v,
                        None => entries.push(v),
                    }
                }
            }
        }
        // A scenario file that does not parse is a configuration error: report it at start.
        for e in &entries {
            ScenarioFile::parse(&e.scenario_text, &e.scenario_source)?;
        }
        Ok(Self { entries })
    }

    pub fn entries(&self) -> &[CaseEntry] {
        &self.entries
    }

    pub fn names(&self) -> String {
        self.entries.iter().map(|e| e.name.as_str()).collect::<Vec<_>>().join(", ")
    }

    /// The entry for a name (case-insensitive).
    pub fn find(&self, name: &str) -> Result<&CaseEntry, SessionError> {
        self.entries
            .iter()
            .find(|e| e.name.eq_ignore_ascii_case(name.trim()))
            .ok_or_else(|| SessionError::CaseNotFound { name: name.into(), known: self.names() })
    }
}

/// The file of a folder with extension `ext` (case-insensitive), the one named `stem` first.
fn find_file(dir: &Path, stem: &str, ext: &str) -> Result<Option<PathBuf>, String> {
    let mut found: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| format!("--case-dir {}: {e}", dir.display()))?
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.is_file() && p.extension().is_some_and(|x| x.eq_ignore_ascii_case(ext)))
        .collect();
    found.sort();
    let preferred = found.iter().position(|p| p.file_stem().is_some_and(|s| s.to_string_lossy().eq_ignore_ascii_case(stem)));
    Ok(match preferred {
        Some(k) => Some(found.swap_remove(k)),
        None => found.into_iter().next(),
    })
}

/// The scenario of a case folder without a scenario.toml, when the project has none for it
/// either: the built-in defaults (1 s agent steps after a 5 s warm-up, 50 steps, no disturbance,
/// Vref bounds 0.9 to 1.3 pu), every bus with an in-service load monitored (every bus if none has
/// one) and every in-service generator with an exciter controlled. Every field can be overridden
/// per Reset, or set for good in the folder's scenario.toml.
fn default_scenario(scenarios: &mut ScenarioFile, net: &Network, dyr: &DyrData) {
    let mut monitored: Vec<u32> = Vec::new();
    for l in net.loads.iter().filter(|l| l.in_service) {
        if !monitored.contains(&l.bus) {
            monitored.push(l.bus);
        }
    }
    if monitored.is_empty() {
        monitored = net.raw_buses().map(|b| b.number).collect();
    }
    let has_exciter =
        |bus: u32, id: &str| dyr.records.iter().any(|r| r.bus == bus && r.machine_id == id && r.model.family() == ModelFamily::Exciter);
    let controlled = net
        .generators
        .iter()
        .filter(|g| g.in_service && has_exciter(g.bus, &g.id))
        .map(|g| ControlledGenerator { bus: g.bus, id: g.id.clone(), vref_min: 0.9, vref_max: 1.3 })
        .collect();
    scenarios.base.monitored_buses = monitored;
    scenarios.base.controlled_generators = controlled;
}

impl CaseEntry {
    /// A case folder: its RAW and DYR files (those named after the folder first, or the scenario
    /// file's `dyr` list) and scenario; then one entry per variant of its scenario file
    /// (`[variants.NAME]`: case `<folder>-NAME`, the folder's DYR files and the variant's).
    fn from_folder(dir: &Path) -> Result<Vec<Self>, String> {
        // The folder's name as given (a link keeps its own name); `.` and `..` resolved.
        let name = dir
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .or_else(|| dir.canonicalize().ok().and_then(|p| p.file_name().map(|n| n.to_string_lossy().to_string())))
            .ok_or_else(|| format!("--case-dir {}: the folder has no name to serve it under", dir.display()))?;
        let raw = find_file(dir, &name, "raw")?.ok_or_else(|| format!("case folder {}: no RAW file", dir.display()))?;
        let own = dir.join("scenario.toml");
        let (scenario_text, scenario_source, default_scenario) = if own.is_file() {
            (std::fs::read_to_string(&own).map_err(|e| format!("{}: {e}", own.display()))?, own.display().to_string(), false)
        } else if let Some((_, s, t)) = BUILTIN_SCENARIOS.iter().find(|(n, _, _)| n.eq_ignore_ascii_case(&name)) {
            (t.to_string(), s.to_string(), false)
        } else {
            tracing::info!(case = %name, dir = %dir.display(), "no scenario.toml: served with the default scenario (load buses monitored, generators with an exciter controlled)");
            (String::new(), format!("the default scenario ({} has no scenario.toml)", dir.display()), true)
        };
        let file = ScenarioFile::parse(&scenario_text, &scenario_source)?;
        // A DYR file a scenario file names: in the case folder, else the project's of that name.
        let named = |f: &str, what: &str| -> Result<DyrSource, String> {
            let p = dir.join(f);
            if p.is_file() {
                return Ok(DyrSource::File(p));
            }
            BUILTIN_DYR
                .iter()
                .find(|(case, n, _, _)| case.eq_ignore_ascii_case(&name) && n.eq_ignore_ascii_case(f))
                .map(|(_, _, source, text)| DyrSource::Builtin { source, text })
                .ok_or_else(|| format!("{scenario_source}: {what} names DYR file '{f}', which is not in case folder {}", dir.display()))
        };
        let dyr = if file.dyr.is_empty() {
            let found = find_file(dir, &name, "dyr")?.ok_or_else(|| {
                format!(
                    "case folder {}: no DYR file (a case needs the dynamic data of its generators beside {})",
                    dir.display(),
                    raw.display()
                )
            })?;
            vec![DyrSource::File(found)]
        } else {
            file.dyr.iter().map(|f| named(f, "dyr")).collect::<Result<Vec<_>, _>>()?
        };
        let mut entries = vec![CaseEntry {
            name: name.clone(),
            base: name.clone(),
            source: CaseSource::Files { raw: raw.clone(), dyr: dyr.clone() },
            scenario_text: scenario_text.clone(),
            scenario_source: scenario_source.clone(),
            default_scenario,
            loaded: OnceLock::new(),
        }];
        for (v, variant) in &file.variants {
            if variant.dyr.is_empty() {
                return Err(format!(
                    "{scenario_source}: variants.{v}.dyr is empty (a variant names the DYR files it reads after the case's)"
                ));
            }
            let mut files = dyr.clone();
            for f in &variant.dyr {
                files.push(named(f, &format!("variants.{v}.dyr"))?);
            }
            entries.push(CaseEntry {
                name: format!("{name}-{v}"),
                base: name.clone(),
                source: CaseSource::Files { raw: raw.clone(), dyr: files },
                scenario_text: scenario_text.clone(),
                scenario_source: scenario_source.clone(),
                default_scenario,
                loaded: OnceLock::new(),
            });
        }
        Ok(entries)
    }

    /// The loaded case (loads it the first time: blocking, call off the async reactor).
    pub fn load(&self) -> Result<Arc<LoadedCase>, SessionError> {
        let r = self.loaded.get_or_init(|| {
            let _span = tracing::info_span!("load_case", case = %self.name).entered();
            let t = std::time::Instant::now();
            let r = self.load_uncached(t);
            match &r {
                Ok(c) => tracing::info!(buses = c.n_buses, generators = c.n_generators, dyr = %c.dyr_files.join(", "), ms = c.load_ms, "case loaded"),
                Err(e) => tracing::warn!(error = ?e, "case cannot be served"),
            }
            r
        });
        match r {
            Ok(c) => Ok(c.clone()),
            Err(LoadError::Unsupported(reason)) => Err(SessionError::CaseUnsupported { name: self.name.clone(), reason: reason.clone() }),
            Err(LoadError::Failed(reason)) => Err(SessionError::CaseLoadFailed { name: self.name.clone(), reason: reason.clone() }),
        }
    }

    /// Whether the case was loaded (successfully or not) already.
    pub fn is_loaded(&self) -> bool {
        self.loaded.get().is_some()
    }

    fn load_uncached(&self, t0: std::time::Instant) -> Result<Arc<LoadedCase>, LoadError> {
        let failed = |e: String| LoadError::Failed(e);
        // The engine's loading, as `gridsim simulate --dyr A --dyr B`: later files' records add to
        // the earlier ones', the DYR is cross-checked against the RAW (a record for a machine the
        // RAW lacks, or two models of one family on a machine, is an error naming the DYR's line),
        // the power flow solved and the simulation built (what it cannot simulate yet is
        // CASE_UNSUPPORTED, every other error CASE_LOAD_FAILED).
        let (raw, dyr_sources, source, dyr_files) = match &self.source {
            CaseSource::Embedded { raw, dyr } => (
                Input::Text { name: "ieee9.raw", text: raw },
                vec![Input::Text { name: "ieee9.dyr", text: dyr }],
                "embedded".to_string(),
                vec!["ieee9.dyr".to_string()],
            ),
            CaseSource::Files { raw, dyr: files } => (
                Input::Path(raw),
                files.iter().map(DyrSource::input).collect(),
                raw.display().to_string(),
                files.iter().map(DyrSource::name).collect(),
            ),
        };
        let data = CaseData::read(raw, &dyr_sources, &DyrOptions::default()).map_err(|e| failed(e.to_string()))?;
        let mut scenarios = ScenarioFile::parse(&self.scenario_text, &self.scenario_source).map_err(failed)?;
        if self.default_scenario {
            default_scenario(&mut scenarios, data.network(), data.dyr());
        }
        let scenario = scenarios.scenario();
        // The t = 0 template with the episodes' integration method, so that they clone it.
        let opts = SimOptions { integration: crate::scenario::STUDY_INTEGRATION, ..SimOptions::default() };
        let case = Case::prepare(data, &PowerFlowOptions::default(), opts).map_err(|e| match e {
            CaseError::Unsupported(_) => LoadError::Unsupported(e.to_string()),
            other => failed(other.to_string()),
        })?;
        let net = case.network();
        // Disturbance errors name the file's line (`file:line: field …`).
        let at = |preset: Option<&str>, e: &ScenarioError| match crate::scenario::disturbance_line(&self.scenario_text, preset, &e.field)
            .filter(|_| e.field.starts_with("disturbance"))
        {
            Some(line) => format!("{}:{line}", self.scenario_source),
            None => self.scenario_source.clone(),
        };
        scenario.validate(net).map_err(|e| failed(format!("{}: {e}", at(None, &e))))?;
        for p in scenarios.presets.keys() {
            let preset = scenarios.with_preset(p).map_err(|e| failed(format!("{}: {e}", self.scenario_source)))?;
            preset.validate(net).map_err(|e| failed(format!("{}: preset {p}: {e}", at(Some(p), &e))))?;
        }
        let sim = case.template();
        let initial_vref = sim.unit_ids().map(|(unit, b, id)| ((b, id.to_string()), sim.signals(unit).vref)).collect();
        let n_generators = sim.units().count();
        let n_buses = net.raw_buses().count();
        Ok(Arc::new(LoadedCase {
            name: self.name.clone(),
            source,
            n_buses,
            n_generators,
            case,
            scenarios,
            scenario,
            dyr_files,
            initial_vref,
            load_ms: t0.elapsed().as_secs_f64() * 1e3,
            warmup_cache: Default::default(),
        }))
    }
}
