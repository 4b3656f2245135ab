// gridsim dashboard: polls /api/sessions (the table) and /api/sessions/{id} (the chosen session's
// latest steps) and draws the charts as plain SVG. No library, no external request.
"use strict";

const LIST_PERIOD_MS = 1000;
const DETAIL_PERIOD_MS = 500;
const COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f"];
const SVG_NS = "http://www.w3.org/2000/svg";

// The token: given once as ?token=..., then kept for this tab and removed from the address bar.
const params = new URLSearchParams(location.search);
if (params.has("token")) {
  sessionStorage.setItem("gridsim-token", params.get("token"));
  params.delete("token");
  history.replaceState(null, "", location.pathname + (params.toString() ? "?" + params : ""));
}
const token = sessionStorage.getItem("gridsim-token");

let selected = params.get("session");   // the session the charts show
let chart = { id: null, episode: null, points: [], detail: null };

async function getJson(path) {
  const headers = token ? { Authorization: "Bearer " + token } : {};
  const r = await fetch(path, { headers, cache: "no-store" });
  if (!r.ok) throw new Error(path + ": HTTP " + r.status + " " + (await r.text()).trim());
  return r.json();
}

const fmt = (x, digits) => (x === null || x === undefined || !isFinite(x)) ? "" : Number(x).toFixed(digits);

function select(id) {
  selected = id;
  const p = new URLSearchParams(location.search);
  p.set("session", id);
  history.replaceState(null, "", location.pathname + "?" + p);
  refreshDetail();
}

function renderList(list) {
  const tbody = document.querySelector("#sessions tbody");
  document.getElementById("session-count").textContent = `(${list.sessions.length} of at most ${list.max_sessions})`;
  document.getElementById("no-sessions").hidden = list.sessions.length > 0;
  tbody.replaceChildren(...list.sessions.map((s) => {
    const tr = document.createElement("tr");
    tr.dataset.sessionId = s.id;
    if (s.id === selected) tr.className = "selected";
    const r = s.last_reward || {};
    const state = s.termination_reason ? "terminated: " + s.termination_reason : s.done ? "done" : "running";
    const cells = [s.id.slice(0, 8), s.case, s.episode, s.step, fmt(s.time_s, 1), fmt(s.return_so_far, 3),
      fmt(r.voltage, 4), fmt(r.action, 4), fmt(r.window_voltage, 4), fmt(r.window_rate, 4), fmt(r.divergence, 1), state];
    for (const c of cells) {
      const td = document.createElement("td");
      td.textContent = c;
      tr.appendChild(td);
    }
    tr.title = s.id;
    tr.addEventListener("click", () => select(s.id));
    return tr;
  }));
  if (!selected && list.sessions.length > 0) select(list.sessions[0].id);
}

async function refreshList() {
  try {
    const list = await getJson("/api/sessions");
    renderList(list);
    document.getElementById("server-status").textContent = "live · updated " + new Date().toLocaleTimeString();
  } catch (e) {
    document.getElementById("server-status").textContent = String(e.message || e);
  }
}

async function refreshDetail() {
  if (!selected) return;
  const sameEpisode = chart.id === selected && chart.points.length > 0;
  const after = sameEpisode ? "?after=" + chart.points[chart.points.length - 1].step : "";
  let d;
  try {
    d = await getJson("/api/sessions/" + encodeURIComponent(selected) + after);
  } catch (e) {
    document.getElementById("detail-summary").textContent = String(e.message || e);
    return;
  }
  if (d.id !== selected) return;   // the choice changed while the request was out
  if (chart.id !== d.id || chart.episode !== d.episode) {
    chart = { id: d.id, episode: d.episode, points: [], detail: d };
    if (after) return refreshDetail();   // a new episode: fetch all of its points
  }
  chart.detail = d;
  // Overlapping polls may bring the same steps twice: keep each step once.
  const last = chart.points.length ? chart.points[chart.points.length - 1].step : -1;
  chart.points.push(...d.points.filter((p) => p.step > last));
  renderDetail();
}

function renderDetail() {
  const d = chart.detail;
  document.getElementById("detail").hidden = false;
  document.getElementById("detail-id").textContent = d.id;
  document.getElementById("detail-case").textContent = d.case + " · episode " + d.episode;
  document.getElementById("detail-summary").textContent =
    `step ${d.step} · t = ${fmt(d.time_s, 2)} s · return ${fmt(d.return_so_far, 3)}` + (d.done ? " · " + (d.termination_reason || "done") : "");
  const [lo, hi] = d.voltage_band_pu;
  document.getElementById("band-label").textContent = `${lo}–${hi}`;
  const t = chart.points.map((p) => p.time_s);
  const series = (labels, key) => labels.map((label, k) => ({ label, values: chart.points.map((p) => p[key][k]) }));
  drawChart(document.getElementById("voltage-chart"), t, series(d.voltage_labels, "vm_pu"), [lo, hi]);
  drawChart(document.getElementById("action-chart"), t, series(d.action_labels, "vref_pu"), null);
  legend(document.getElementById("voltage-legend"), d.voltage_labels);
  legend(document.getElementById("action-legend"), d.action_labels);
}

function legend(div, labels) {
  div.replaceChildren(...labels.map((label, k) => {
    const s = document.createElement("span");
    s.style.setProperty("--c", COLORS[k % COLORS.length]);
    s.textContent = label;
    return s;
  }));
}

function el(name, attrs, text) {
  const e = document.createElementNS(SVG_NS, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}

// A line per series over time; `band` ([lo, hi]) is shaded and always in view.
function drawChart(svg, t, series, band) {
  const [W, H] = svg.getAttribute("viewBox").split(" ").slice(2).map(Number);
  const m = { left: 56, right: 30, top: 10, bottom: 26 };
  const finite = series.flatMap((s) => s.values).filter((v) => isFinite(v));
  let ymin = Math.min(...finite, ...(band || []));
  let ymax = Math.max(...finite, ...(band || []));
  if (!isFinite(ymin)) { ymin = 0; ymax = 1; }
  const pad = Math.max((ymax - ymin) * 0.08, 0.002);
  ymin -= pad; ymax += pad;
  const tmin = t.length ? t[0] : 0;
  const tmax = t.length > 1 ? t[t.length - 1] : tmin + 1;
  const x = (v) => m.left + (v - tmin) / (tmax - tmin || 1) * (W - m.left - m.right);
  const y = (v) => H - m.bottom - (v - ymin) / (ymax - ymin) * (H - m.top - m.bottom);
  const nodes = [];
  if (band) {
    nodes.push(el("rect", { class: "band", x: m.left, y: y(band[1]), width: W - m.left - m.right, height: y(band[0]) - y(band[1]) }));
    for (const b of band) nodes.push(el("line", { class: "band-edge", x1: m.left, x2: W - m.right, y1: y(b), y2: y(b) }));
  }
  for (let k = 0; k <= 4; k++) {
    const v = ymin + (ymax - ymin) * k / 4;
    nodes.push(el("line", { class: "grid", x1: m.left, x2: W - m.right, y1: y(v), y2: y(v) }));
    nodes.push(el("text", { x: m.left - 6, y: y(v) + 4, "text-anchor": "end" }, v.toFixed(3)));
  }
  for (let k = 0; k <= 5; k++) {
    const v = tmin + (tmax - tmin) * k / 5;
    nodes.push(el("text", { x: x(v), y: H - 8, "text-anchor": "middle" }, v.toFixed(1) + " s"));
  }
  nodes.push(el("line", { class: "axis", x1: m.left, x2: m.left, y1: m.top, y2: H - m.bottom }));
  nodes.push(el("line", { class: "axis", x1: m.left, x2: W - m.right, y1: H - m.bottom, y2: H - m.bottom }));
  series.forEach((s, k) => {
    const pts = s.values.map((v, i) => isFinite(v) ? `${x(t[i]).toFixed(1)},${y(v).toFixed(1)}` : null).filter((p) => p);
    nodes.push(el("polyline", { points: pts.join(" "), stroke: COLORS[k % COLORS.length], "data-label": s.label }));
  });
  svg.replaceChildren(...nodes);
  svg.dataset.points = String(t.length);
}

refreshList();
setInterval(refreshList, LIST_PERIOD_MS);
setInterval(refreshDetail, DETAIL_PERIOD_MS);
