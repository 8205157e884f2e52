/* Willans EV Lab, Tune page: the four tuned parameters evaluated in the browser.
 *
 * The server (willans_core.closed_form.tune_sums) sends, once per vehicle, cycle set, cutoff and regen limit,
 * the few cycle sums the four tuned parameters act on. This file evaluates the core's closed form on them
 * (willans_core/closed_form.py: the same arithmetic, tested against simulate) and redraws every chart in
 * place with Plotly.react in the frame of the input event. The server learns the value at most every
 * SEND_INTERVAL_MS (the last value always goes), which updates the URL, the other pages and the exports.
 *
 * Streamlit's component protocol (streamlit-component-lib) is spoken directly: componentReady,
 * render, setComponentValue, setFrameHeight.
 */
"use strict";

const SEND_INTERVAL_MS = 250;
// The tuned parameters, in the registry's order (willans_core/params.py): sent with their specs.
const tuned = () => S.data.tuned;
const COLORS = {
  epa: "#D62728", model: "#1F77B4", propel: "#FF7F0E", brake: "#2CA02C", plausible: "#2CA02C",
};
const FONT = { family: "Arial, Helvetica, sans-serif", size: 13, color: "#222" };
const AXIS = { showline: true, linecolor: "#444", mirror: true, gridcolor: "#e5e5e5", zerolinecolor: "#bbb" };

// ---- Streamlit component protocol --------------------------------------------------------------------------------
function toStreamlit(type, data) {
  window.parent.postMessage(Object.assign({ isStreamlitMessage: true, type: type }, data), "*");
}
let lastHeight = -1;
function setFrameHeight() {
  const h = Math.ceil(document.getElementById("app").getBoundingClientRect().height) + 4;
  if (h !== lastHeight) { lastHeight = h; toStreamlit("streamlit:setFrameHeight", { height: h }); }
}

// ---- state ---------------------------------------------------------------------------------------------------------
const S = {
  data: null, dataId: null, rev: null, params: null, locks: new Set(),
  mount: Math.random().toString(36).slice(2, 10), seq: 0, lastSend: 0, timer: null, dirty: false,
  showSeconds: false, familyColor: "accessory_w", built: false,
};
// For tests and the benchmark: the last evaluation, the time from an input event to every chart redrawn, and
// when the charts were first drawn (firstDrawnAt: ms since the epoch, comparable with the page's own clock).
window.willansTune = { renders: 0, lastRender: null, evaluate: null, sums: null, sent: [] };

// ---- the closed form (willans_core/closed_form.py, same arithmetic) ------------------------------------------------
function upperBound(sorted, x) { // number of entries <= x (bisect_right)
  let lo = 0, hi = sorted.length;
  while (lo < hi) { const mid = (lo + hi) >>> 1; if (sorted[mid] <= x) lo = mid + 1; else hi = mid; }
  return lo;
}
function regenJ(c, rf, pmax) {
  const total = c.regen_active_j;
  if (pmax === null || rf <= 0) return rf * total;
  const k = upperBound(c.clip_power_w, -pmax / rf);
  return rf * (total - c.clip_cum_pw[k]) - pmax * c.clip_cum_w[k];
}
function evaluateCycle(c, p, pmax, sums) {
  const me = p.marginal_efficiency, off = p.offset_w, acc = p.accessory_w, rf = p.regen_fraction;
  const eRegen = regenJ(c, rf, pmax);
  const e = {
    tractive_propel_j: c.tractive_propel_j,
    tractive_brake_j: c.tractive_brake_j,
    tractive_regen_j: eRegen,
    battery_propel_j: c.tractive_propel_j / me + (off + acc) * c.propel_s,
    battery_brake_j: eRegen * me + (off + acc) * c.brake_s,
    battery_idle_j: acc * c.idle_s,
  };
  e.tractive_net_j = e.tractive_propel_j + e.tractive_brake_j;
  e.battery_net_j = e.battery_propel_j + e.battery_brake_j + e.battery_idle_j;
  const miles = c.distance_m / sums.m_per_mi;
  const perMi = (j) => (miles > 0 ? j / sums.j_per_wh / miles : NaN);
  e.battery_net_wh_per_mi = perMi(e.battery_net_j);
  e.tractive_wh_per_mi = { net: perMi(e.tractive_net_j), propel: perMi(e.tractive_propel_j), brake: perMi(e.tractive_brake_j), regen: perMi(eRegen) };
  e.battery_wh_per_mi = { propel: perMi(e.battery_propel_j), brake: perMi(e.battery_brake_j), idle: perMi(e.battery_idle_j), net: e.battery_net_wh_per_mi };
  e.tractive_kw = e.tractive_net_j / c.duration_s / 1000.0;
  e.battery_kw = e.battery_net_j / c.duration_s / 1000.0;
  return e;
}
function linspace(a, b, n) { // numpy.linspace: a + i·step, the last point exactly b
  const out = new Array(n), step = (b - a) / (n - 1);
  for (let i = 0; i < n; i++) out[i] = a + i * step;
  if (n > 1) out[n - 1] = b;
  return out;
}
function evaluate(sums, p) {
  const pmax = sums.max_regen_w;
  const cycles = {}, byId = {};
  for (const c of sums.cycles) { cycles[c.id] = evaluateCycle(c, p, pmax, sums); byId[c.id] = c; }
  const out = { cycles: cycles };
  if (byId.udds && byId.hwfet) {
    const x1 = cycles.udds.tractive_kw, x2 = cycles.hwfet.tractive_kw;
    const slope = (cycles.hwfet.battery_kw - cycles.udds.battery_kw) / (x2 - x1);
    out.model_line = { slope: slope, offset_net_kw: cycles.udds.battery_kw - slope * x1 };
    if (byId.udds.epa_battery_kw !== null && byId.hwfet.epa_battery_kw !== null) {
      const s = (byId.hwfet.epa_battery_kw - byId.udds.epa_battery_kw) / (x2 - x1);
      out.epa_line = { slope: s, offset_net_kw: byId.udds.epa_battery_kw - s * x1 };
    }
    out.residual_pct = {};
    for (const cid of ["udds", "hwfet"]) {
      const epa = byId[cid].epa_wh_per_mi;
      if (epa) out.residual_pct[cid] = (cycles[cid].battery_net_wh_per_mi - epa) / epa * 100;
    }
  }
  // efficiency_curves: propel η = P/(P/ME + offset) (0 where the input is not positive), regen η = (P·ME − offset)/P
  const n = sums.efficiency_points, me = p.marginal_efficiency, off = p.offset_w, rf = p.regen_fraction;
  const maxRegen = Math.min(rf * -sums.efficiency_regen_active_min_w, pmax === null ? Infinity : pmax);
  const pp = linspace(0, Math.max(sums.efficiency_propel_max_w, 1.0), n);
  const rp = linspace(0, Math.max(maxRegen, 1.0), n).slice(1);
  out.efficiency = {
    propel_power_w: pp,
    propel_efficiency: pp.map((x) => { const pin = x * (1.0 / me) + off; return pin > 0 ? x / pin : 0.0; }),
    regen_power_w: rp,
    regen_efficiency: rp.map((x) => (x > 0 ? (x * me - off) / x : NaN)),
  };
  return out;
}
window.willansTune.evaluate = (p) => evaluate(S.data.sums, p);
window.willansTune.evaluateWith = (sums, p) => evaluate(sums, p); // for the test against simulate

// ---- controls ------------------------------------------------------------------------------------------------------
function decimalsOf(x) { const s = String(x); const i = s.indexOf("."); return i < 0 ? 0 : s.length - i - 1; }
function shown(name, valueSi) { // the display value, to the URL's 6 significant digits
  const spec = S.data.controls[name];
  return Number((valueSi * spec.factor).toPrecision(6));
}
function fmtInput(name, valueSi) {
  const spec = S.data.controls[name], v = shown(name, valueSi);
  return v.toFixed(Math.max(spec.decimals, decimalsOf(v)));
}
function toSi(name, display) { return Number((display / S.data.controls[name].factor).toPrecision(12)); }

function buildControls() {
  const root = document.getElementById("controls");
  root.textContent = "";
  for (const name of tuned()) {
    const spec = S.data.controls[name];
    const div = document.createElement("div");
    div.className = "ctl";
    div.innerHTML =
      '<div class="head"><span class="name"></span>' +
      '<input type="number"> <label class="lock"><input type="checkbox"> lock</label></div>' +
      '<div class="err" role="alert" hidden></div>' +
      '<input type="range"><div class="range"><span></span><span></span></div>';
    div.querySelector(".name").innerHTML = "";
    const nm = div.querySelector(".name");
    nm.textContent = spec.label + " ";
    const unit = document.createElement("small"); unit.textContent = "[" + spec.unit + "]"; nm.appendChild(unit);
    nm.title = spec.help;
    const num = div.querySelector("input[type=number]");
    const range = div.querySelector("input[type=range]");
    const lock = div.querySelector("input[type=checkbox]");
    for (const el of [num, range]) { el.min = spec.low; el.max = spec.high; }
    range.step = spec.slider_step; num.step = spec.input_step;
    range.setAttribute("aria-label", spec.label + " [" + spec.unit + "]");
    num.setAttribute("aria-label", spec.label + " exact [" + spec.unit + "]");
    lock.setAttribute("aria-label", "lock " + spec.label);
    lock.title = "Auto-fit keeps a locked value";
    div.querySelectorAll(".range span")[0].textContent = spec.low + " " + spec.unit;
    div.querySelectorAll(".range span")[1].textContent = spec.high + " " + spec.unit;
    range.dataset.name = num.dataset.name = lock.dataset.name = name;
    div.dataset.name = name;
    range.addEventListener("input", (ev) => {
      if (num.classList.contains("bad")) showProblem(div, num, null); // the slider replaces a refused entry
      onValue(name, Number(range.value), ev, "slider");
    });
    range.addEventListener("change", () => flush(false));
    // A value the box refuses stays in the box, with what is wrong and what is allowed beside it, until corrected.
    num.addEventListener("input", (ev) => {
      const problem = boxProblem(spec, num);
      showProblem(div, num, problem);
      if (problem === null) onValue(name, Number(num.value), ev, "input");
    });
    num.addEventListener("change", () => {
      const problem = boxProblem(spec, num);
      showProblem(div, num, problem);
      if (problem === null) { syncControls(); flush(false); }
    });
    lock.addEventListener("change", () => {
      if (lock.checked) S.locks.add(name); else S.locks.delete(name);
      queueSend();
    });
    root.appendChild(div);
  }
}
function boxProblem(spec, num) { // null when the box holds an allowed value, else what is wrong in words
  const allowed = "allowed " + spec.low + " to " + spec.high + " " + spec.unit;
  if (num.value === "" || (num.validity && num.validity.badInput)) return "Not a number: " + allowed + ". Not applied.";
  const v = Number(num.value);
  if (!isFinite(v)) return "Not a number: " + allowed + ". Not applied.";
  if (v < spec.low || v > spec.high) return num.value + " " + spec.unit + " is out of range: " + allowed + ". Not applied.";
  return null;
}
function showProblem(div, num, problem) {
  const err = div.querySelector(".err");
  num.classList.toggle("bad", problem !== null);
  num.setAttribute("aria-invalid", problem !== null ? "true" : "false");
  err.textContent = problem || "";
  err.hidden = problem === null;
  setFrameHeight();
}
function syncControls(except, force) {
  for (const name of tuned()) {
    const div = document.querySelector('.ctl[data-name="' + name + '"]');
    const num = div.querySelector("input[type=number]"), range = div.querySelector("input[type=range]");
    const v = S.params[name];
    if (force && num.classList.contains("bad")) showProblem(div, num, null); // the server set the values: they win
    // A refused entry stays in its box for correction (only the server's own change replaces it).
    if (num !== except && !num.classList.contains("bad")) num.value = fmtInput(name, v);
    if (range !== except) range.value = String(shown(name, v));
    div.querySelector("input[type=checkbox]").checked = S.locks.has(name);
  }
}
function onValue(name, display, ev, source) {
  S.params = Object.assign({}, S.params, { [name]: toSi(name, display) });
  syncControls(ev.target);
  scheduleRender(ev.timeStamp);
  queueSend();
}
// Inputs faster than the screen (a drag fires an input event per mouse move) are drawn once per frame, before that
// frame is painted: the view never falls behind the thumb, and no step is lost (the last value is drawn and sent).
function scheduleRender(eventTime) {
  S.pendingSince = S.pendingSince === null || S.pendingSince === undefined ? eventTime : Math.min(S.pendingSince, eventTime);
  if (S.raf) return;
  S.raf = requestAnimationFrame(() => {
    const since = S.pendingSince;
    S.raf = null; S.pendingSince = null;
    render(since);
  });
}

// ---- telling the server (at most every SEND_INTERVAL_MS; the last value always goes) ---------------------------------
function send() {
  S.timer = null; S.dirty = false; S.lastSend = performance.now(); S.seq += 1;
  const value = { seq: S.mount + ":" + S.seq, params: Object.assign({}, S.params), locks: Array.from(S.locks).sort() };
  window.willansTune.sent.push({ t: S.lastSend, value: value });
  toStreamlit("streamlit:setComponentValue", { value: value, dataType: "json" });
}
function queueSend() {
  S.dirty = true;
  if (S.timer !== null) return;
  const wait = SEND_INTERVAL_MS - (performance.now() - S.lastSend);
  S.timer = setTimeout(send, Math.max(0, wait));
}
function flush() { if (S.dirty && S.timer === null) queueSend(); }

// ---- charts --------------------------------------------------------------------------------------------------------
// The band across a chart's top that Plotly's toolbar (the modebar, shown on hover) takes [px], as
// ui.figures.MODEBAR_PX: the title and its subtitle start below it, so the toolbar never covers them.
const MODEBAR_PX = 30;
const TOP_PX = MODEBAR_PX + 54; // the band, a 15 px title and a 12 px subtitle
// title: {text, subtitle}; the subtitle (vehicle and cycle) on a line of its own fits a narrow column.
function baseLayout(title, xTitle, yTitle, height, extra) {
  return Object.assign({
    title: {
      text: title.text, subtitle: { text: title.subtitle || "", font: { size: 12, color: "#555" } },
      x: 0, xanchor: "left", xref: "container", y: 1, yanchor: "top", yref: "container",
      pad: { l: 8, t: MODEBAR_PX + 4 }, font: { size: 15 },
    },
    font: FONT, paper_bgcolor: "white", plot_bgcolor: "white", height: height,
    margin: { l: 70, r: 16, t: TOP_PX, b: 52 },
    xaxis: Object.assign({ title: { text: xTitle, standoff: 6 } }, AXIS),
    yaxis: Object.assign({ title: { text: yTitle, standoff: 6 } }, AXIS),
    legend: { orientation: "h", yanchor: "top", y: -0.2, xanchor: "left", x: 0 },
  }, extra || {});
}
function config(name) { return Object.assign({ responsive: true, displaylogo: false }, S.data.toolbar[name]); }
const pct = (x, d) => (100 * x).toFixed(d);
function signedPct(v, d) { // as ui.components.signed_pct: never "-0.00 %"
  const r = Number(v.toFixed(d));
  return r === 0 ? "+" + (0).toFixed(d) + " %" : (r > 0 ? "+" : "") + r.toFixed(d) + " %";
}
function fixed(x, d) { const r = Number(x.toFixed(d)); return (r === 0 ? 0 : r).toFixed(d); }

function netFigure(ev) {
  const sums = S.data.sums, pts = ["udds", "hwfet"];
  const xs = pts.map((c) => ev.cycles[c].tractive_kw);
  const xMax = 1.15 * Math.max.apply(null, xs);
  const traces = [];
  for (const key of ["epa", "model"]) {
    const line = key === "epa" ? ev.epa_line : ev.model_line;
    if (!line) continue;
    const label = key === "epa" ? "EPA" : "Model";
    const ys = key === "epa" ? pts.map((c) => sums.cycles.find((x) => x.id === c).epa_battery_kw) : pts.map((c) => ev.cycles[c].battery_kw);
    traces.push({
      x: [0, xMax], y: [line.offset_net_kw, line.slope * xMax + line.offset_net_kw], mode: "lines", type: "scatter",
      line: { color: COLORS[key], dash: key === "epa" ? "solid" : "dash", width: 2 },
      name: label + " line",
    });
    traces.push({
      x: xs, y: ys, mode: key === "epa" ? "markers+text" : "markers", type: "scatter", text: S.data.point_labels,
      textposition: "top left",
      marker: { color: COLORS[key], size: 12, symbol: key === "epa" ? "circle" : "x" }, name: label + " points",
    });
  }
  return {
    data: traces,
    layout: baseLayout(S.data.titles.net_line, "cycle-average net tractive power P_TR [kW]", "cycle-average battery power P_bat [kW]", S.data.net_height,
      { legend: { orientation: "v", yanchor: "top", y: 0.99, xanchor: "left", x: 0.01, bgcolor: "rgba(255,255,255,0.8)", font: { size: 11 } } }),
  };
}
function metricsHtml(ev) {
  const res = ev.residual_pct || {};
  const items = [];
  const names = S.data.cycle_names;
  for (const cid of ["udds", "hwfet"]) {
    if (res[cid] !== undefined) items.push([names[cid] + " residual", signedPct(res[cid], 2), "model vs EPA, % of EPA"]);
  }
  if (ev.epa_line) items.push(["EPA ME_net", pct(1 / ev.epa_line.slope, 2) + " %", "offset " + fixed(ev.epa_line.offset_net_kw, 3) + " kW"]);
  if (ev.model_line) items.push(["model ME_net", pct(1 / ev.model_line.slope, 2) + " %", "offset " + fixed(ev.model_line.offset_net_kw, 3) + " kW"]);
  return items.map((m) => '<div class="metric" data-metric="' + m[0] + '" title="' + (m[2].startsWith("model") ? "model minus EPA net battery energy, in % of EPA" : m[0]) + '"><div class="label">' + m[0] + '</div><div class="value">' + m[1] + '</div><div class="sub">' + m[2] + "</div></div>").join("");
}
function bidirFigure(ev) {
  const p = S.params, cur = S.data.current, c = S.data.sums.cycles.find((x) => x.id === cur);
  const pmax = S.data.sums.max_regen_w, base = p.offset_w + p.accessory_w, me = p.marginal_efficiency, rf = p.regen_fraction;
  const n = S.data.sums.line_points;
  // willans_lines_kw: propel P_bat = P_TR/ME + base, brake P_bat = max(RF·P_TR, −P_max)·ME + base
  const xp = linspace(0, Math.max(c.p_max_w, 1.0), n), xb = linspace(Math.min(c.p_min_w, -1.0), 0, n);
  const clip = (x) => Math.max(rf * x, pmax === null ? -Infinity : -pmax);
  const traces = [];
  if (S.showSeconds) {
    const st = S.data.steps, prop = { x: [], y: [] }, brk = { x: [], y: [] };
    for (let i = 0; i < st.p_w.length; i++) {
      const x = st.p_w[i], k = st.kind[i];
      if (k === "p") { prop.x.push(x / 1000); prop.y.push((x / me + base) / 1000); }
      else { brk.x.push(x / 1000); brk.y.push(((k === "r" ? clip(x) * me : 0) + base) / 1000); }
    }
    for (const [name, d] of [["propel", prop], ["brake", brk]]) {
      traces.push({ x: d.x, y: d.y, mode: "markers", type: "scatter", name: name + " seconds",
        marker: { color: COLORS[name], size: 6, opacity: 0.5, line: { width: 0.5, color: "#333" } } });
    }
  }
  traces.push({ x: xp.map((x) => x / 1000), y: xp.map((x) => (x / me + base) / 1000), mode: "lines", type: "scatter",
    line: { color: COLORS.propel, width: 2 }, name: "propel Willans line (slope 1/ME)" });
  traces.push({ x: xb.map((x) => x / 1000), y: xb.map((x) => (clip(x) * me + base) / 1000), mode: "lines", type: "scatter",
    line: { color: COLORS.brake, width: 2 }, name: "brake Willans line (slope RF·ME)" });
  const e = ev.cycles[cur];
  traces.push({ x: [e.tractive_kw], y: [e.battery_kw], mode: "markers", type: "scatter", name: "Model cycle average (" + S.data.cycle_names[cur] + ")",
    marker: { color: COLORS.model, size: 14, symbol: "diamond", line: { color: "white" } } });
  if (c.epa_battery_kw !== null) {
    traces.push({ x: [e.tractive_kw], y: [c.epa_battery_kw], mode: "markers", type: "scatter", name: "EPA cycle average (" + S.data.cycle_names[cur] + ")",
      marker: { color: COLORS.epa, size: 14, symbol: "diamond", line: { color: "white" } } });
  }
  return { data: traces, layout: baseLayout(S.data.titles.bidirectional, "tractive power P_TR [kW]", "battery power P_bat [kW]", 430,
    { legend: { orientation: "v", x: 0.01, y: 0.99, xanchor: "left", yanchor: "top", bgcolor: "rgba(255,255,255,0.7)", font: { size: 12 } } }) };
}
function efficiencyFigure(ev) {
  const f = ev.efficiency, me = S.params.marginal_efficiency;
  const data = [
    { x: f.propel_power_w.map((x) => x / 1000), y: f.propel_efficiency.map((x) => 100 * x), type: "scatter", mode: "lines",
      name: "propel: P_out/(P_out/ME + offset)", line: { color: COLORS.propel, width: 3 } },
    { x: f.regen_power_w.map((x) => x / 1000), y: f.regen_efficiency.map((x) => 100 * x), type: "scatter", mode: "lines",
      name: "regen: (P_in·ME − offset)/P_in", line: { color: COLORS.brake, width: 3 } },
  ];
  const layout = baseLayout(S.data.titles.efficiency, "power at the wheel [kW] (out: propel, in: regen)", "efficiency [%]", 430, {
    shapes: [{ type: "line", xref: "paper", x0: 0, x1: 1, y0: 100 * me, y1: 100 * me, line: { dash: "dot", color: "#444" } }],
    annotations: [{ xref: "paper", x: 1, y: 100 * me, xanchor: "right", yanchor: "top", showarrow: false, text: "ME = " + pct(me, 1) + " %" }],
    legend: { orientation: "h", yanchor: "bottom", y: 0.02, xanchor: "right", x: 1, bgcolor: "rgba(255,255,255,0.8)", font: { size: 12 } },
  });
  layout.yaxis.range = [0, 100];
  return { data: data, layout: layout };
}
function familyTraces() { // built once per data and colour: Plotly.react then sees the same arrays and skips them
  const f = S.data.family, color = S.familyColor;
  const key = S.dataId + ":" + color;
  if (S.familyKey === key) return S.familyData;
  const z = f[color], label = color === "accessory_w" ? "accessory load [W]" : "offset [W]";
  const shownZ = z.map((row, i) => row.map((v, j) => (f.plausible[i][j] ? v : null)));
  const hover = "ME %{x:.2f} %<br>RF %{y:.1f} %<br>" + label + " %{z:.0f}";
  S.familyKey = key;
  S.familyData = [
    { type: "heatmap", x: f.me_pct, y: f.rf_pct, z: z, colorscale: "Greys", showscale: false, opacity: 0.35,
      hovertemplate: hover + "<extra>not plausible</extra>", name: "all exact fits" },
    { type: "heatmap", x: f.me_pct, y: f.rf_pct, z: shownZ, colorscale: "Viridis", colorbar: { title: { text: label } },
      hovertemplate: hover + "<extra>plausible</extra>", name: "plausible exact fits" },
    { type: "contour", x: f.me_pct, y: f.rf_pct, z: f.plausible, contours: { start: 0.5, end: 0.5, size: 1, coloring: "none" },
      line: { color: COLORS.plausible, width: 3 }, showscale: false, hoverinfo: "skip", name: "plausible region", showlegend: true },
    { type: "scatter", mode: "markers", x: [null], y: [null], name: "current ME, RF", hoverinfo: "skip",
      marker: { symbol: "star", size: 16, color: COLORS.epa, line: { color: "white", width: 1 } } },
  ];
  return S.familyData;
}
function familyFigure() {
  const layout = baseLayout(S.data.titles.family, "marginal efficiency ME [%]", "regen fraction RF [%]", 470,
    { legend: { orientation: "h", yanchor: "top", y: -0.16, xanchor: "left", x: 0, font: { size: 12 } }, margin: { l: 70, r: 16, t: TOP_PX, b: 100 } });
  const f = S.data.family;
  layout.xaxis.range = [f.me_pct[0], f.me_pct[f.me_pct.length - 1]];
  layout.yaxis.range = [f.rf_pct[0], f.rf_pct[f.rf_pct.length - 1]];
  return { data: familyTraces(), layout: layout };
}
function energyTable(ev) {
  const ids = S.data.table_cycles;
  let html = "<thead><tr><th>quantity [Wh/mi]</th>" + ids.map((c) => "<th>" + S.data.cycle_names[c] + "</th>").join("") + "</tr></thead><tbody>";
  for (const [label, kind, key] of S.data.table_rows) {
    html += "<tr><td>" + label + "</td>" + ids.map((c) => {
      const e = ev.cycles[c], v = (kind === "tractive" ? e.tractive_wh_per_mi : e.battery_wh_per_mi)[key];
      return "<td>" + fixed(v, 2) + "</td>";
    }).join("") + "</tr>";
  }
  return html + "</tbody>";
}

// ---- one evaluation, every chart redrawn ---------------------------------------------------------------------------
const drawn = {}; // chart id -> signature of what it shows
function react(id, signature, build, name) {
  if (drawn[id] === signature) return null; // nothing it shows has changed
  drawn[id] = signature;
  const fig = build();
  return Plotly.react(id, fig.data, fig.layout, config(name));
}
function placeStar() { // the current (ME, RF) over the heat map: an overlay, so no heat map is redrawn
  const gd = document.getElementById("chart-family"), fl = gd._fullLayout;
  const star = document.getElementById("family-star");
  if (!fl || !fl.xaxis || !fl.xaxis.l2p) return;
  const x = 100 * S.params.marginal_efficiency, y = 100 * S.params.regen_fraction;
  const xa = fl.xaxis, ya = fl.yaxis, r = xa.range, q = ya.range;
  const inside = x >= Math.min(r[0], r[1]) && x <= Math.max(r[0], r[1]) && y >= Math.min(q[0], q[1]) && y <= Math.max(q[0], q[1]);
  star.style.display = inside ? "block" : "none";
  star.style.left = (xa._offset + xa.l2p(x)) + "px";
  star.style.top = (ya._offset + ya.l2p(y)) + "px";
  star.title = "current ME " + pct(S.params.marginal_efficiency, 2) + " %, RF " + pct(S.params.regen_fraction, 2) + " %";
}
function equations(ev) {
  const rows = [];
  for (const [label, line] of [["EPA", ev.epa_line], ["Model", ev.model_line]]) {
    if (line) rows.push(label + " line: P_bat = " + line.slope.toFixed(4) + "·P_TR + " + fixed(line.offset_net_kw, 3) + " kW (ME_net " + pct(1 / line.slope, 2) + " %)");
  }
  return rows.join("<br>");
}
function render(eventTime) {
  const started = eventTime === undefined ? performance.now() : eventTime;
  const p = S.params;
  const ev = evaluate(S.data.sums, p);
  window.willansTune.last = ev;
  document.getElementById("metrics").innerHTML = metricsHtml(ev);
  document.getElementById("net-equations").innerHTML = equations(ev);
  document.getElementById("energy-table").innerHTML = energyTable(ev);
  const all = S.dataId + JSON.stringify(tuned().map((name) => p[name]));
  const done = [
    react("chart-net", all, () => netFigure(ev), "net_line"),
    react("chart-bidirectional", all + S.showSeconds, () => bidirFigure(ev), "bidirectional"),
    react("chart-efficiency", S.dataId + JSON.stringify([p.marginal_efficiency, p.offset_w, p.regen_fraction]), () => efficiencyFigure(ev), "efficiency"),
    react("chart-family", S.dataId + S.familyColor, familyFigure, "family"),
  ].filter((x) => x !== null);
  placeStar();
  const renders = ++window.willansTune.renders;
  Promise.all(done).then(() => requestAnimationFrame(() => {
    placeStar();
    window.willansTune.lastRender = { n: renders, ms: performance.now() - started, params: Object.assign({}, S.params) };
    if (window.willansTune.firstDrawnAt === undefined) window.willansTune.firstDrawnAt = performance.timeOrigin + performance.now();
    document.body.dataset.renders = String(renders);
    setFrameHeight();
  }));
}

// ---- render messages from the server -------------------------------------------------------------------------------
function onRender(args) {
  // Parameters and locks come as JSON text (ui/tune_component/__init__.py says why).
  if (typeof args.params === "string") args = Object.assign({}, args, { params: JSON.parse(args.params), locks: JSON.parse(args.locks) });
  if (window.willansTune.firstArgsAt === undefined) window.willansTune.firstArgsAt = performance.now();
  if (args.data_id !== S.dataId) {
    const bytes = args.data;
    S.data = JSON.parse(typeof bytes === "string" ? bytes : new TextDecoder().decode(bytes));
    S.dataId = args.data_id;
    window.willansTune.sums = S.data.sums;
    if (S.params === null) S.params = args.params;
    buildControls();
    document.getElementById("n-seconds").textContent = S.data.steps.p_w.length.toLocaleString("en-US");
    document.getElementById("family-caption").textContent = S.data.family.caption;
  }
  const serverChange = args.rev !== S.rev;
  if (serverChange) { // a change made on the server (Auto-fit, reset, a link, a saved tuning): it wins
    S.rev = args.rev;
    S.params = Object.assign({}, args.params);
    S.locks = new Set(args.locks);
    if (S.timer !== null) { clearTimeout(S.timer); S.timer = null; }
    S.dirty = false;
  }
  const changed = args.data_id !== S.shownData || args.rev !== S.shownRev;
  S.shownData = args.data_id; S.shownRev = args.rev;
  syncControls(undefined, serverChange);
  if (changed) render(); // a rerun after our own value repeats the arguments: nothing to redraw
}

document.getElementById("show-seconds").addEventListener("change", (ev) => { S.showSeconds = ev.target.checked; scheduleRender(ev.timeStamp); });
for (const r of document.querySelectorAll('input[name="family-color"]')) {
  r.addEventListener("change", (ev) => { S.familyColor = ev.target.value; scheduleRender(ev.timeStamp); });
}
window.addEventListener("message", (event) => {
  const msg = event.data;
  if (msg && msg.type === "streamlit:render") onRender(msg.args);
});
window.addEventListener("resize", setFrameHeight);
window.willansTune.readyAt = performance.now();
toStreamlit("streamlit:componentReady", { apiVersion: 1 });
