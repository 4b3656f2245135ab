//! `gridsim`: the offline tool — power flow (`pf`), case summaries (`info`), dynamic simulation
//! (`simulate`), RAW revision conversion (`convert`) — and `health`, a gridsim-server's grpc.health.v1 status (the container's HEALTHCHECK).

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use gridsim::case::{Case, CaseData, CaseError, Input};
use gridsim::io::dyr::{DyrError, DyrOptions};
use gridsim::io::raw::read_raw;
use gridsim::network::{BusType, Network};
use gridsim::powerflow::{PowerFlow, PowerFlowOptions, PowerFlowSolution};

/// `simulate --events` in full (`gridsim simulate --help`); the kinds are those of
/// `gridsim::dynamics::events::EventKind`.
const EVENTS_HELP: &str = "\
TOML file of events, one [[event]] table each: `time` (s of simulated time, t = 0 at the power
flow) and `kind`, with the kind's fields. Buses are RAW bus numbers; ids and circuits are the RAW's
(default \"1\"). Events at the same time apply in file order.
  change_load     bus, delta_p_mw, delta_q_mvar: MW/Mvar added to the bus's load at its
                  pre-event voltage (default 0); id: optional, must name a load at the bus
  trip_branch     from_bus, to_bus, circuit: opens a line or transformer
  trip_generator  bus, id: takes a generator out of service
  bus_fault       bus, r, x: fault to ground of impedance r + jx, pu on the system base
                  (default 0: a bolted fault)
  clear_fault     bus: removes the bus's fault
  set_vref        bus, id, value: the exciter's voltage reference, absolute pu
  set_pref        bus, id, value: the governor's load reference, pu as the model defines it
Unknown kinds or fields are errors. Example: a 0.1 s fault at bus 7, then +90 Mvar at bus 8:
  [[event]]
  time = 1.0
  kind = \"bus_fault\"
  bus = 7
  x = 0.01

  [[event]]
  time = 1.1
  kind = \"clear_fault\"
  bus = 7

  [[event]]
  time = 5.0
  kind = \"change_load\"
  bus = 8
  delta_q_mvar = 90.0";

#[derive(Parser)]
#[command(name = "gridsim", version, about = "Power-system simulation from PSS/E data")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Solve the power flow of a RAW case (Newton–Raphson).
    Pf {
        /// PSS/E RAW file (revisions 30 to 35).
        #[arg(long)]
        raw: PathBuf,
        /// Start from 1 pu / 0° instead of the voltages stored in the RAW.
        #[arg(long)]
        flat_start: bool,
        /// Ignore generator reactive limits.
        #[arg(long)]
        no_q_limits: bool,
        /// Convergence tolerance on the largest mismatch, MW/Mvar.
        #[arg(long, default_value_t = 1e-4)]
        tolerance: f64,
        /// Newton iterations allowed per limit-switching round.
        #[arg(long, default_value_t = 30)]
        max_iterations: usize,
        /// Write the solution as JSON to this file, or `-` for standard output.
        #[arg(long)]
        json: Option<String>,
        /// Solve N times and report the best and median solve time (parsing excluded).
        #[arg(long, default_value_t = 1)]
        repeat: usize,
    },
    /// Run a dynamic (transient-stability) simulation and write the channels to CSV.
    Simulate {
        /// PSS/E RAW file (revisions 30 to 35): the network and its power flow starting point.
        #[arg(long)]
        raw: PathBuf,
        /// PSS/E DYR file: the dynamic models (machines, exciters, governors, stabilizers, renewable converters and their controls) of the
        /// RAW's generators; `gridsim info --raw R --dyr D` lists what it holds. Repeatable: the
        /// records of a later file add to the earlier ones' (e.g. a case's DYR and a file of models
        /// for its renewable units); a model given twice for the same unit and slot is an error
        /// naming both file:line.
        #[arg(long, required = true)]
        dyr: Vec<PathBuf>,
        /// TOML file of `[[event]]` tables (time, kind and the kind's fields; --help shows them).
        #[arg(long, long_help = EVENTS_HELP)]
        events: Option<PathBuf>,
        /// End time, s.
        #[arg(long, default_value_t = 10.0)]
        t_end: f64,
        /// Integration step, s (default half a cycle at 60 Hz).
        #[arg(long, default_value_t = 1.0 / 120.0)]
        dt: f64,
        /// Load representation `P,Q`, each of z (constant admittance), i (constant current) or p
        /// (constant power, admittance below 0.7 pu).
        #[arg(long, default_value = "i,z")]
        load_model: String,
        /// Output channel: vm:BUS, va:BUS, vm:*, angle|speed|omega|pelec|qelec|pmech|efd:BUS:ID,
        /// flow_p|flow_q:FROM:TO:CKT. Repeatable.
        #[arg(long = "channel")]
        channels: Vec<String>,
        /// CSV output (default: standard output).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Report and skip DYR records of models gridsim does not know, instead of failing.
        #[arg(long)]
        skip_unknown_models: bool,
        /// Initial states outside a controller's limits: `widen` moves the violated bound out to
        /// the initial value (flat start); `keep` keeps it, as PSS/E does (the case may drift).
        #[arg(long, default_value = "widen")]
        initial_limits: String,
        /// Integration method: `ab2` (PSS/E's: second-order Adams–Bashforth, one network solution
        /// per step) or `heun` (explicit trapezoidal predictor–corrector, two per step).
        #[arg(long, default_value = "ab2")]
        integration: String,
        /// Decimals of the channel values in the CSV (0-17; 17 writes every f64 exactly enough
        /// to compare two runs bit for bit).
        #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u8).range(0..=17))]
        digits: u8,
    },
    /// Write a RAW case in another RAW revision (33, 34 or 35), as gridsim reads it: read back, it
    /// solves to the same power flow. Converted values are written with the codes that say so
    /// (transformer CW = 1, CZ = 1, CM = 1; impedance corrections applied, TAB = 0);
    /// docs/raw-format.md lists what is written.
    Convert {
        /// PSS/E RAW file (revisions 30 to 35).
        #[arg(long)]
        raw: PathBuf,
        /// RAW revision to write: 33, 34 or 35.
        #[arg(long, default_value_t = 35)]
        to_version: u32,
        /// Output RAW file.
        #[arg(long)]
        out: PathBuf,
    },
    /// Print record counts of a RAW case and, with --dyr, model counts of its dynamic data.
    Info {
        /// PSS/E RAW file (revisions 30 to 35).
        #[arg(long)]
        raw: PathBuf,
        /// PSS/E DYR file of the case: also count its dynamic models and check them against the RAW.
        /// Repeatable, as in `simulate`: the files are read in order (a later file's records add to
        /// the earlier ones'), each file's record count is printed and the model counts and the
        /// check are over all of them.
        #[arg(long)]
        dyr: Vec<PathBuf>,
        /// Report and skip DYR records of models gridsim does not know, instead of failing.
        #[arg(long)]
        skip_unknown_models: bool,
    },
    /// Ask a running gridsim-server whether it serves (grpc.health.v1 Check over plaintext gRPC):
    /// prints the status; exit 0 when SERVING, 1 otherwise (NOT_SERVING, unknown service, no
    /// answer within --timeout). The server images' HEALTHCHECK.
    Health {
        /// The server's HOST:PORT (or http://HOST:PORT).
        #[arg(long, default_value = "127.0.0.1:50051")]
        target: String,
        /// The service to ask about: "" is the server as a whole; gridsim.v1.GridSim the API.
        #[arg(long, default_value = "")]
        service: String,
        /// Seconds allowed for connecting and for the answer.
        #[arg(long, default_value_t = 5.0)]
        timeout: f64,
    },
}

/// `println!` into a String.
macro_rules! outln {
    ($out:expr, $($arg:tt)*) => {{
        use std::fmt::Write as _;
        let _ = writeln!($out, $($arg)*);
    }};
}

/// Writes to standard output; a reader that went away (broken pipe) is not an error.
fn write_stdout(text: &str) -> Result<ExitCode, String> {
    let mut stdout = std::io::stdout().lock();
    match stdout.write_all(text.as_bytes()).and_then(|_| stdout.flush()) {
        Ok(()) => Ok(ExitCode::SUCCESS),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(ExitCode::SUCCESS),
        Err(e) => Err(format!("writing to standard output: {e}")),
    }
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
        .with_writer(std::io::stderr)
        // Colours only on a terminal: a log written to a file or a pipe stays plain text.
        .with_ansi(std::io::stderr().is_terminal())
        .init();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Pf { raw, flat_start, no_q_limits, tolerance, max_iterations, json, repeat } => {
            let opts = PowerFlowOptions {
                flat_start,
                enforce_q_limits: !no_q_limits,
                tolerance_mva: tolerance,
                max_iterations,
                ..Default::default()
            };
            run_pf(&raw, &opts, json.as_deref(), repeat.max(1))
        }
        Command::Convert { raw, to_version, out } => run_convert(&raw, to_version, &out),
        Command::Info { raw, dyr, skip_unknown_models } => run_info(&raw, &dyr, skip_unknown_models),
        Command::Simulate {
            raw,
            dyr,
            events,
            t_end,
            dt,
            load_model,
            channels,
            out,
            skip_unknown_models,
            initial_limits,
            integration,
            digits,
        } => run_simulate(
            &raw,
            &dyr,
            events.as_deref(),
            t_end,
            dt,
            &load_model,
            &initial_limits,
            &integration,
            &channels,
            out.as_deref(),
            skip_unknown_models,
            usize::from(digits),
        ),
        // Exit codes of a health check: 0 healthy, 1 not (Docker reserves 2).
        Command::Health { target, service, timeout } => Ok(run_health(&target, &service, timeout).unwrap_or_else(|message| {
            eprintln!("error: {message}");
            ExitCode::from(1)
        })),
    };
    match result {
        Ok(code) => code,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::from(2)
        }
    }
}

/// `gridsim convert`: reads `raw` and writes it as RAW revision `version` to `out`.
fn run_convert(raw: &std::path::Path, version: u32, out: &std::path::Path) -> Result<ExitCode, String> {
    let net = read_raw(raw).map_err(|e| e.to_string())?;
    let text =
        gridsim::io::raw_writer::write_raw(&net, version).map_err(|e| format!("{}: cannot write RAW {version}: {e}", raw.display()))?;
    std::fs::write(out, text).map_err(|e| format!("{}: {e}", out.display()))?;
    write_stdout(&format!(
        "{}: RAW revision {} written as revision {version} to {} ({} buses, {} branches, {} transformers of which {} three-winding)\n",
        raw.display(),
        net.version,
        out.display(),
        net.raw_buses().count(),
        net.lines.len() + net.jumpers.len(),
        net.transformers.len() - 2 * net.three_winding_count,
        net.three_winding_count
    ))
}

/// `gridsim health`: one grpc.health.v1 Check of `service` at `target`.
fn run_health(target: &str, service: &str, timeout_s: f64) -> Result<ExitCode, String> {
    use std::time::Duration;
    use tonic_health::pb::health_check_response::ServingStatus;
    use tonic_health::pb::health_client::HealthClient;
    use tonic_health::pb::HealthCheckRequest;

    if !(timeout_s.is_finite() && timeout_s > 0.0) {
        return Err(format!("--timeout must be a positive number of seconds, not {timeout_s}"));
    }
    let timeout = Duration::from_secs_f64(timeout_s);
    let uri = if target.contains("://") { target.to_string() } else { format!("http://{target}") };
    // The causes of a transport error ("transport error" alone says little), each said once.
    let chain = |e: &dyn std::error::Error| {
        let mut s = e.to_string();
        let mut last = s.clone();
        let mut source = e.source();
        while let Some(c) = source {
            let text = c.to_string();
            if text != last {
                s.push_str(&format!(": {text}"));
            }
            last = text;
            source = c.source();
        }
        s
    };
    let endpoint = tonic::transport::Endpoint::from_shared(uri)
        .map_err(|e| format!("--target {target}: {}", chain(&e)))?
        .connect_timeout(timeout)
        .timeout(timeout);
    let runtime = tokio::runtime::Builder::new_current_thread().enable_all().build().map_err(|e| format!("starting the runtime: {e}"))?;
    let status = runtime.block_on(async {
        let channel = tokio::time::timeout(timeout, endpoint.connect())
            .await
            .map_err(|_| format!("{target}: no connection within {timeout_s} s"))?
            .map_err(|e| format!("{target}: {}", chain(&e)))?;
        let request = HealthCheckRequest { service: service.to_string() };
        match tokio::time::timeout(timeout, HealthClient::new(channel).check(request)).await {
            Err(_) => Err(format!("{target}: no answer within {timeout_s} s")),
            Ok(Err(status)) => Err(format!("{target}: health check of {service:?}: {:?}: {}", status.code(), status.message())),
            Ok(Ok(response)) => Ok(response.into_inner().status),
        }
    })?;
    let name = ServingStatus::try_from(status).map(|s| s.as_str_name()).unwrap_or("UNKNOWN_VALUE");
    write_stdout(&format!("{name}\n"))?;
    Ok(if status == ServingStatus::Serving as i32 { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

/// A case error's message; an unknown DYR model also gets the flag that skips such records.
fn case_error(e: CaseError) -> String {
    match e {
        CaseError::Dyr(e @ DyrError::UnknownModel { .. }) => {
            format!("{e}\n  (pass --skip-unknown-models to report and skip the records of models gridsim does not know)")
        }
        other => other.to_string(),
    }
}

/// Reads a case's RAW and DYR files and cross-checks them ([`CaseData::read`]).
fn read_case(raw: &std::path::Path, dyr: &[PathBuf], skip_unknown: bool) -> Result<CaseData, String> {
    let dyr: Vec<Input> = dyr.iter().map(|p| Input::Path(p)).collect();
    CaseData::read(Input::Path(raw), &dyr, &DyrOptions { skip_unknown_models: skip_unknown, ..Default::default() }).map_err(case_error)
}

fn run_pf(raw: &std::path::Path, opts: &PowerFlowOptions, json: Option<&str>, repeat: usize) -> Result<ExitCode, String> {
    let net = read_raw(raw).map_err(|e| e.to_string())?;
    let mut times = Vec::with_capacity(repeat);
    let mut solution = None;
    for _ in 0..repeat {
        let start = Instant::now();
        let s = PowerFlow::new(&net).solve(opts).map_err(|e| e.to_string())?;
        times.push(start.elapsed().as_secs_f64());
        solution = Some(s);
    }
    let solution = solution.expect("repeat >= 1");
    times.sort_by(f64::total_cmp);
    let best = times[0];
    let n = times.len();
    let median = if n % 2 == 1 { times[n / 2] } else { 0.5 * (times[n / 2 - 1] + times[n / 2]) };

    // The human summary goes to stderr when the JSON goes to stdout.
    let timing = if repeat > 1 {
        format!("solve best {:.2} ms, median {:.2} ms of {repeat}", best * 1e3, median * 1e3)
    } else {
        format!("solve {:.2} ms", best * 1e3)
    };
    let summary = summary(&net, &solution, &timing);
    if json == Some("-") {
        eprint!("{summary}");
    } else {
        write_stdout(&summary)?;
    }
    if let Some(target) = json {
        let mut doc = solution_json(&net, &solution);
        if repeat > 1 {
            doc["solve_seconds_best"] = best.into();
            doc["solve_seconds_median"] = median.into();
            doc["repeat"] = repeat.into();
        }
        let text = serde_json::to_string_pretty(&doc).map_err(|e| e.to_string())?;
        if target == "-" {
            write_stdout(&(text + "\n"))?;
        } else {
            std::fs::write(target, text + "\n").map_err(|e| format!("{target}: {e}"))?;
        }
    }
    Ok(if solution.converged { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

/// The human summary; `timing` is "solve X ms" (or the best and median of a --repeat).
fn summary(net: &Network, s: &PowerFlowSolution, timing: &str) -> String {
    let (mut vmin, mut vmax) = ((f64::INFINITY, 0), (0.0f64, 0));
    for (b, &v) in net.buses.iter().zip(&s.vm) {
        if b.is_star_point || b.kind == BusType::Isolated {
            continue;
        }
        if v < vmin.0 {
            vmin = (v, b.number);
        }
        if v > vmax.0 {
            vmax = (v, b.number);
        }
    }
    let status = if s.converged { "converged".to_string() } else { format!("NOT converged: {}", s.message.as_deref().unwrap_or("")) };
    let p_gen: f64 = s.gen_p_mw.iter().sum();
    let q_gen: f64 = s.gen_q_mvar.iter().sum();
    let mut dc = String::new();
    for r in &s.dc.two_terminal {
        dc += &format!(
            "  DC line '{}': Id {:.2} A, Vdr {:.3} kV, Vdi {:.3} kV, alpha {:.3} deg, gamma {:.3} deg, taps {:.5}/{:.5}, {}{}; rectifier {:.3} MW {:.3} Mvar, inverter {:.3} MW {:.3} Mvar (drawn)\n",
            r.name,
            r.id_a,
            r.vdr_kv,
            r.vdi_kv,
            r.alpha_deg,
            r.gamma_deg,
            r.tap_rect,
            r.tap_inv,
            r.mode.name(),
            if r.vcmod_switched { " (power to current control below VCMOD)" } else { "" },
            r.p_rect_mw,
            r.q_rect_mvar,
            r.p_inv_mw,
            r.q_inv_mvar
        );
    }
    for r in &s.dc.vsc {
        dc += &format!(
            "  VSC line '{}': Id {:.2} A, Vdc {:.3}/{:.3} kV; converters {:.3} MW {:.3} Mvar{} and {:.3} MW {:.3} Mvar{} (drawn)\n",
            r.name,
            r.id_a,
            r.vdc_kv[0],
            r.vdc_kv[1],
            r.p_mw[0],
            r.q_mvar[0],
            if r.at_rating[0] { " (at its rating)" } else { "" },
            r.p_mw[1],
            r.q_mvar[1],
            if r.at_rating[1] { " (at its rating)" } else { "" }
        );
    }
    let mut out = format!(
        "{file}: {status} in {it} iterations, max mismatch {mm:.2e} MVA, {timing}\n  \
         |V| from {vlo:.4} pu (bus {blo}) to {vhi:.4} pu (bus {bhi}); generation {p_gen:.1} MW, {q_gen:.1} Mvar; \
         {nl} generator bus(es) at a reactive limit\n",
        file = net.source,
        it = s.iterations,
        mm = s.max_mismatch_mva,
        vlo = vmin.0,
        blo = vmin.1,
        vhi = vmax.0,
        bhi = vmax.1,
        nl = s.buses_at_q_limit.len(),
    );
    out += &dc;
    out
}

fn solution_json(net: &Network, s: &PowerFlowSolution) -> serde_json::Value {
    let buses: Vec<_> = net
        .buses
        .iter()
        .enumerate()
        .filter(|(_, b)| !b.is_star_point)
        .map(|(i, b)| serde_json::json!({"number": b.number, "vm": s.vm[i], "va_deg": s.va[i].to_degrees()}))
        .collect();
    let generators: Vec<_> = net
        .generators
        .iter()
        .enumerate()
        .map(|(k, g)| serde_json::json!({"bus": g.bus, "id": g.id, "p_mw": s.gen_p_mw[k], "q_mvar": s.gen_q_mvar[k]}))
        .collect();
    // Infinite ratings (none given) as null.
    let finite = |x: f64| if x.is_finite() { serde_json::json!(x) } else { serde_json::Value::Null };
    let two_terminal: Vec<_> =
        s.dc.two_terminal
            .iter()
            .map(|r| {
                serde_json::json!({
                    "name": r.name, "id_a": r.id_a, "vdr_kv": r.vdr_kv, "vdi_kv": r.vdi_kv,
                    "alpha_deg": r.alpha_deg, "gamma_deg": r.gamma_deg, "tap_rect": r.tap_rect, "tap_inv": r.tap_inv,
                    "mode": r.mode.name(), "vcmod_switched": r.vcmod_switched,
                    "p_rect_mw": r.p_rect_mw, "q_rect_mvar": r.q_rect_mvar, "p_inv_mw": r.p_inv_mw, "q_inv_mvar": r.q_inv_mvar,
                })
            })
            .collect();
    let vsc: Vec<_> =
        s.dc.vsc
            .iter()
            .map(|r| {
                serde_json::json!({
                    "name": r.name, "id_a": r.id_a, "vdc_kv": r.vdc_kv, "p_mw": r.p_mw, "q_mvar": r.q_mvar,
                    "loss_mw": r.loss_mw, "mw_order": r.mw_order,
                    "s_limit_mva": [finite(r.s_limit_mva[0]), finite(r.s_limit_mva[1])], "at_rating": r.at_rating,
                })
            })
            .collect();
    serde_json::json!({
        "converged": s.converged,
        "iterations": s.iterations,
        "max_mismatch_mva": if s.max_mismatch_mva.is_finite() { s.max_mismatch_mva } else { f64::MAX },
        "message": s.message,
        "buses": buses,
        "generators": generators,
        "buses_at_q_limit": s.buses_at_q_limit,
        "two_terminal_dc": two_terminal,
        "vsc_dc": vsc,
    })
}

fn run_info(raw: &std::path::Path, dyr: &[PathBuf], skip_unknown: bool) -> Result<ExitCode, String> {
    // As `simulate`: later DYR files' records add to the earlier ones', one check over all.
    let case = read_case(raw, dyr, skip_unknown)?;
    let (net, data) = (case.network(), case.dyr());
    // Collected, then written once: a closed pipe (`gridsim info ... | head`) is not an error.
    let mut out = String::new();
    let in_service = |n: usize, total: usize| if n == total { format!("{total}") } else { format!("{total} ({n} in service)") };
    outln!(out, "{}: PSS/E revision {}, {} MVA base, {} Hz", net.source, net.version, net.sbase_mva, net.frequency_hz);
    for t in net.title.iter().filter(|t| !t.is_empty()) {
        outln!(out, "  {t}");
    }
    let raw_buses = net.raw_buses().count();
    let by_type = |k: BusType| net.raw_buses().filter(|b| b.kind == k).count();
    outln!(
        out,
        "  buses               {raw_buses} (load {}, generator {}, swing {}, isolated {})",
        by_type(BusType::Load),
        by_type(BusType::Generator),
        by_type(BusType::Swing),
        by_type(BusType::Isolated)
    );
    outln!(out, "  loads               {}", in_service(net.loads.iter().filter(|l| l.in_service).count(), net.loads.len()));
    outln!(out, "  fixed shunts        {}", in_service(net.fixed_shunts.iter().filter(|l| l.in_service).count(), net.fixed_shunts.len()));
    outln!(out, "  generators          {}", in_service(net.generators.iter().filter(|l| l.in_service).count(), net.generators.len()));
    outln!(out, "  lines               {}", in_service(net.lines.iter().filter(|l| l.in_service).count(), net.lines.len()));
    let two_winding: Vec<_> = net.transformers.iter().filter(|t| t.three_winding_of.is_none()).collect();
    outln!(out, "  2-winding transf.   {}", in_service(two_winding.iter().filter(|t| t.in_service).count(), two_winding.len()));
    outln!(out, "  3-winding transf.   {}", net.three_winding_count);
    outln!(
        out,
        "  switched shunts     {}",
        in_service(net.switched_shunts.iter().filter(|l| l.in_service).count(), net.switched_shunts.len())
    );
    outln!(out, "  areas               {}", net.areas.len());
    outln!(out, "  zones               {}", net.zones.len());
    outln!(out, "  owners              {}", net.owners.len());
    if !net.two_terminal_dc.is_empty() {
        outln!(
            out,
            "  2-terminal DC lines {}",
            in_service(net.two_terminal_dc.iter().filter(|d| d.mdc != 0).count(), net.two_terminal_dc.len())
        );
    }
    if !net.vsc_dc.is_empty() {
        outln!(out, "  VSC DC lines        {}", in_service(net.vsc_dc.iter().filter(|d| d.mdc != 0).count(), net.vsc_dc.len()));
    }
    for (name, total, active) in &net.unsupported_counts {
        outln!(out, "  {name:<19} {total} ({active} in service; not modelled)");
    }
    for w in &net.warnings {
        outln!(out, "  warning: {w}");
    }
    if let Some(first) = dyr.first() {
        if dyr.len() == 1 {
            outln!(out, "{}: {} dynamic records", first.display(), data.records.len());
        } else {
            for (k, p) in dyr.iter().enumerate() {
                outln!(out, "{}: {} dynamic records", p.display(), data.records.iter().filter(|r| r.file == k).count());
            }
            outln!(out, "all {} DYR files: {} dynamic records", dyr.len(), data.records.len());
        }
        for (model, count) in data.model_counts() {
            outln!(out, "  {model:<10} {count}");
        }
        for s in &data.skipped {
            outln!(
                out,
                "  skipped {}:{}: unknown model {} at bus {} machine {}",
                data.file_of(s.file),
                s.line,
                s.model_name,
                s.bus,
                s.machine_id
            );
        }
        let with_machine: std::collections::HashSet<(u32, String)> = data
            .records
            .iter()
            .filter(|r| matches!(r.model.family(), gridsim::models::ModelFamily::Machine | gridsim::models::ModelFamily::Converter))
            .map(|r| (r.bus, r.machine_id.clone()))
            .collect();
        let without: Vec<_> = net.generators.iter().filter(|g| g.in_service && !with_machine.contains(&(g.bus, g.id.clone()))).collect();
        outln!(out, "  in-service generators without a machine model: {}", without.len());
        for g in without {
            outln!(out, "    bus {} id {} ({:.1} MW)", g.bus, g.id, g.pg_mw);
        }
    }
    write_stdout(&out)
}

#[allow(clippy::too_many_arguments)]
fn run_simulate(
    raw: &std::path::Path,
    dyr: &[PathBuf],
    events: Option<&std::path::Path>,
    t_end: f64,
    dt: f64,
    load_model: &str,
    initial_limits: &str,
    integration: &str,
    channels: &[String],
    out: Option<&std::path::Path>,
    skip_unknown: bool,
    digits: usize,
) -> Result<ExitCode, String> {
    use gridsim::dynamics::{channels as ch, events::read_events, SimOptions};
    let load_model: gridsim::dynamics::LoadModel = load_model.parse().map_err(|e| format!("--load-model: {e}"))?;
    let integration: gridsim::dynamics::Integration = integration.parse().map_err(|e| format!("--integration: {e}"))?;
    if !(t_end.is_finite() && t_end >= 0.0) {
        return Err(format!("--t-end {t_end}: must be a finite time >= 0"));
    }
    let data = read_case(raw, dyr, skip_unknown)?;
    for s in &data.dyr().skipped {
        eprintln!(
            "warning: {}:{}: skipped unknown model {} at bus {} id {}",
            data.dyr().file_of(s.file),
            s.line,
            s.model_name,
            s.bus,
            s.machine_id
        );
    }
    let event_list = match events {
        Some(p) => read_events(p).map_err(|e| e.to_string())?,
        None => Vec::new(),
    };
    let initial_limits = match initial_limits {
        "widen" => gridsim::dynamics::InitialLimitPolicy::Widen,
        "keep" => gridsim::dynamics::InitialLimitPolicy::Keep,
        other => return Err(format!("--initial-limits '{other}': expected widen or keep")),
    };
    let opts = SimOptions { dt, load_model, initial_limits, integration, ..Default::default() };
    let start = Instant::now();
    let mut sim = Case::prepare(data, &PowerFlowOptions::default(), opts).map_err(case_error)?.into_simulation();
    let specs: Vec<String> = if channels.is_empty() { vec!["vm:*".to_string()] } else { channels.to_vec() };
    let chans = ch::parse_channels(&specs, &sim).map_err(|e| e.to_string())?;
    let report = &sim.init_report;
    eprintln!("initialised: t=0 network mismatch {:.2e} pu; {} generator(s) without a machine model (constant source behind ZSORCE); {} unit(s) with initial limit violations",
        report.network_mismatch_pu, report.unmodelled_generators.len(), report.limit_violations.len());
    let unresolved = |bus: &u32, id: &str, q: &str| {
        report.unresolved_violations.iter().any(|(b, i, _, v)| b == bus && i == id && v.iter().any(|lv| lv.quantity == q))
    };
    let widened = initial_limits == gridsim::dynamics::InitialLimitPolicy::Widen;
    for (bus, id, model, v) in &report.limit_violations {
        for lv in v {
            let action = if !widened {
                "bound kept"
            } else if unresolved(bus, id, lv.quantity) {
                "bound not tied to a parameter: kept"
            } else {
                "bound widened to the initial value"
            };
            eprintln!(
                "  initial condition suspect: bus {bus} id {id} {model}: {} = {:.4} outside [{:.4}, {:.4}]: {action}",
                lv.quantity, lv.value, lv.low, lv.high
            );
        }
    }
    sim.schedule(&event_list);

    let mut writer: Box<dyn Write> = match out {
        Some(p) => Box::new(std::io::BufWriter::new(std::fs::File::create(p).map_err(|e| format!("{}: {e}", p.display()))?)),
        None => Box::new(std::io::BufWriter::new(std::io::stdout().lock())),
    };
    let header: Vec<&str> = std::iter::once("time").chain(chans.iter().map(|c| c.header.as_str())).collect();
    writeln!(writer, "{}", header.join(",")).map_err(|e| e.to_string())?;
    let mut row = Vec::with_capacity(chans.len());
    let mut line = String::new();
    let mut write_row = |sim: &gridsim::dynamics::Simulation, w: &mut Box<dyn Write>| -> Result<(), String> {
        ch::sample(&chans, sim, &mut row).map_err(|e| e.to_string())?;
        line.clear();
        use std::fmt::Write as _;
        let _ = write!(line, "{:.6}", sim.time());
        for v in &row {
            let _ = write!(line, ",{v:.digits$}");
        }
        writeln!(w, "{line}").map_err(|e| e.to_string())
    };
    write_row(&sim, &mut writer)?;
    let mut failure = None;
    while sim.time() < t_end - 0.5 * dt {
        if let Err(e) = sim.step() {
            failure = Some(e.to_string());
            break;
        }
        write_row(&sim, &mut writer)?;
    }
    writer.flush().map_err(|e| e.to_string())?;
    let c = sim.counters();
    eprintln!(
        "simulated {:.3} s in {} steps, {:.3} s wall; {} network solutions ({} iterations), {} factorisations",
        sim.time(),
        c.steps,
        start.elapsed().as_secs_f64(),
        c.network_solutions,
        c.network_iterations,
        c.factorisations
    );
    match failure {
        Some(reason) => {
            eprintln!("error: {reason}");
            Ok(ExitCode::from(1))
        }
        None => Ok(ExitCode::SUCCESS),
    }
}
