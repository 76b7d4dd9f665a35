"""An interactive 3D replay as one self-contained HTML file (no network, no libraries).

The page draws the recorded episodes with a small perspective renderer on a 2D canvas: ground
grid, the task's scenery to scale (gates, the target zone, markers), each drone's trail and the
drone itself (four arms, rotors, the front arms red, a short body-z stalk) at its attitude. A time
slider, play/pause and a speed choice drive it; the thrusts and the task's quantities are plotted
against time below, with a cursor at the slider's time (click a plot to jump there). Drag to orbit,
wheel to zoom, "follow" to chase the selected drone. ``#t=SECONDS`` in the URL sets the start time,
``#slider=0..1000`` moves the slider (an input event, as a user's drag).

Several episodes (pilots, seeds) in one page share the clock, one colour each.
"""

from __future__ import annotations

import html
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from agilequad.files import atomic_write
from agilequad.tasks.presentation import Episode, GateShape, MarkerShape, TimePlot, ZoneShape

COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf")


def _r(values, digits: int = 4) -> list:
    return np.round(np.asarray(values, dtype=np.float64), digits).tolist()


def _shape(shape) -> dict:
    if isinstance(shape, GateShape):
        return {"kind": "gate", "centre": _r(shape.centre), "normal": _r(shape.normal), "hw": shape.half_width,
                "hh": shape.half_height, "label": shape.label}  # fmt: skip
    if isinstance(shape, ZoneShape):
        return {"kind": "zone", "centre": _r(shape.centre), "radius": shape.radius, "hh": shape.half_height,
                "label": shape.label}  # fmt: skip
    if isinstance(shape, MarkerShape):
        return {"kind": "marker", "centre": _r(shape.position), "label": shape.label}
    raise TypeError(f"no replay drawing for {type(shape).__name__}")


def _charts(ep: Episode) -> list[dict]:
    charts = []
    for plot in ep.task.presentation.plots:
        if not isinstance(plot, TimePlot):
            continue
        for lines, ylabel, suffix in ((plot.lines, plot.ylabel, ""), (plot.right, plot.right_ylabel, " (right axis)")):
            if lines:
                charts.append({"title": plot.title + suffix, "ylabel": ylabel,
                               "lines": [{"label": ln.label, "values": _r(ln.values(ep), 3)} for ln in lines]})  # fmt: skip
    return charts


def episode_record(label: str, ep: Episode, success: bool, summary: str) -> dict:
    """What the page needs of one episode."""
    states = ep.states
    return {
        "label": label,
        "success": bool(success),
        "summary": summary,
        "time": _r(ep.time, 3),
        "position": _r(states[:, :3]),
        "quaternion": _r(states[:, 6:10], 5),
        "thrusts": _r(ep.thrusts, 3),
        "max_thrust": float(ep.params.max_thrust_n),
        "arm": float(ep.params.rotor_spacing_m) / 2**0.5,
        "scenery": [_shape(s) for s in ep.task.scenery(ep.data)],
        "charts": _charts(ep),
    }


def replay_html(title: str, records: Sequence[dict]) -> str:
    if not records:
        raise ValueError("a replay needs at least one episode")
    data = json.dumps({"title": title, "episodes": list(records), "colours": COLOURS}, separators=(",", ":"))
    return _PAGE.replace("__TITLE__", html.escape(title)).replace("__DATA__", data.replace("</", "<\\/"))


def write_replay(path: Path, title: str, records: Sequence[dict]) -> Path:
    """Write the page atomically; returns its path."""
    text = replay_html(title, records)
    return atomic_write(Path(path), lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))


_PAGE = r"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>__TITLE__</title>
<meta name="viewport" content="width=device-width, initial-scale=1">
<style>
body{font:14px system-ui,sans-serif;margin:0;background:#f4f5f7;color:#222}
header{padding:8px 14px;background:#20242c;color:#fff}header h1{font-size:17px;margin:0}
#legend span{margin-right:14px;white-space:nowrap}
main{display:flex;flex-wrap:wrap;gap:10px;padding:10px}
#scene{background:#fff;border:1px solid #ccc;cursor:grab;flex:1 1 640px;max-width:100%}
#side{flex:1 1 420px;display:flex;flex-direction:column;gap:8px}
canvas.plot{background:#fff;border:1px solid #ccc;width:100%}
#controls{display:flex;align-items:center;gap:8px;padding:0 14px 10px;flex-wrap:wrap}
#slider{flex:1 1 300px}button,select{font:inherit}
.ok{color:#2a7a2a}.fail{color:#b22}
</style></head>
<body data-status="loading">
<header><h1>__TITLE__</h1><div id="legend"></div></header>
<div id="controls">
<button id="play">&#9654; play</button>
<label>speed <select id="speed"><option>0.25</option><option>0.5</option><option selected>1</option><option>2</option><option>4</option></select>&times;</label>
<input id="slider" type="range" min="0" max="1000" value="0" step="1" aria-label="time">
<span id="clock">t = 0.00 s</span>
<label>drone <select id="which"></select></label>
<label><input id="follow" type="checkbox"> follow</label>
<label>plot <select id="chart"></select></label>
</div>
<main><canvas id="scene" width="760" height="560"></canvas>
<div id="side"><canvas class="plot" id="chase" width="460" height="230"></canvas><canvas class="plot" id="thrusts" width="460" height="250"></canvas>
<canvas class="plot" id="quantity" width="460" height="250"></canvas><div id="info"></div></div></main>
<script>
// Errors and console errors are written onto <body data-errors> (what the browser test reads).
const noteError = (msg) => { document.body.dataset.errors = (document.body.dataset.errors || "") + msg + ";"; };
window.onerror = (msg) => noteError(msg);
const consoleError = console.error.bind(console);
console.error = (...args) => { noteError(args.join(" ")); consoleError(...args); };
</script>
<script>
"use strict";
const DATA = __DATA__;
const E = DATA.episodes, C = DATA.colours;
const T_END = Math.max(...E.map(e => e.time[e.time.length - 1]));
const $ = (id) => document.getElementById(id);
let t = 0, playing = false, last = null, sel = 0;
const view = {az: -1.95, el: 0.5, dist: 0, target: [0, 0, 0]};

// ----- scene bounds: every position and shape, for the initial camera
(function frame() {
  const lo = [1e9, 1e9, 0], hi = [-1e9, -1e9, 1];
  const grow = (p, r) => { for (let k = 0; k < 3; k++) { lo[k] = Math.min(lo[k], p[k] - r); hi[k] = Math.max(hi[k], p[k] + r); } };
  for (const e of E) { for (const p of e.position) grow(p, 0.3); for (const s of e.scenery) grow(s.centre, s.radius || s.hw || 0.2); }
  view.target = [0, 1, 2].map(k => (lo[k] + hi[k]) / 2);
  const diag = Math.max(3, Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]));
  view.dist = 1.05 * diag; view.lo = lo; view.hi = hi;
  view.scale = Math.max(1, Math.round(diag / 12)); // the drone drawn this many times its size in the overview
})();

function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
function norm(a) { const n = Math.hypot(...a) || 1; return [a[0] / n, a[1] / n, a[2] / n]; }
function rotate(q, v) { // body -> world by quaternion [w, x, y, z]
  const [w, x, y, z] = q, u = [x, y, z], c1 = cross(u, v), c2 = cross(u, c1);
  return [v[0] + 2 * (w * c1[0] + c2[0]), v[1] + 2 * (w * c1[1] + c2[1]), v[2] + 2 * (w * c1[2] + c2[2])];
}
function index(e, time) { // last sample at or before time
  const n = e.time.length, dt = n > 1 ? e.time[1] - e.time[0] : 1;
  return Math.max(0, Math.min(n - 1, Math.floor(time / dt + 1e-6)));
}
function camera(canvas, chase) {
  const follow = chase || $("follow").checked;
  const target = follow ? E[sel].position[index(E[sel], t)] : view.target;
  const d = chase ? 1.6 : follow ? Math.min(view.dist, 8) : view.dist;
  const eye = [target[0] + d * Math.cos(view.el) * Math.cos(view.az), target[1] + d * Math.cos(view.el) * Math.sin(view.az),
               target[2] + d * Math.sin(view.el)];
  const fwd = norm(sub(target, eye)), right = norm(cross(fwd, [0, 0, 1])), up = cross(right, fwd);
  const f = 0.5 * canvas.height / Math.tan(0.5 * 50 * Math.PI / 180);
  return (p) => { const v = sub(p, eye), z = dot(v, fwd);
    return z < 0.05 ? null : [canvas.width / 2 + f * dot(v, right) / z, canvas.height / 2 - f * dot(v, up) / z, z]; };
}
function polyline(ctx, proj, pts, close) {
  ctx.beginPath(); let started = false;
  for (const p of pts) { const s = proj(p); if (!s) { started = false; continue; }
    if (started) ctx.lineTo(s[0], s[1]); else { ctx.moveTo(s[0], s[1]); started = true; } }
  if (close && started) ctx.closePath();
}
function drawScene(cv, chase) {
  const ctx = cv.getContext("2d"), proj = camera(cv, chase), scale = chase ? 1 : view.scale;
  ctx.fillStyle = "#eef3f8"; ctx.fillRect(0, 0, cv.width, cv.height);
  // ground grid at z = 0, 1 m or 5 m spacing
  const span = Math.max(view.hi[0] - view.lo[0], view.hi[1] - view.lo[1]), step = span > 30 ? 5 : 1;
  const gx0 = Math.floor((view.lo[0] - 2) / step) * step, gx1 = Math.ceil((view.hi[0] + 2) / step) * step;
  const gy0 = Math.floor((view.lo[1] - 2) / step) * step, gy1 = Math.ceil((view.hi[1] + 2) / step) * step;
  ctx.strokeStyle = "#cfd6de"; ctx.lineWidth = 1;
  for (let x = gx0; x <= gx1; x += step) { polyline(ctx, proj, [[x, gy0, 0], [x, gy1, 0]]); ctx.stroke(); }
  for (let y = gy0; y <= gy1; y += step) { polyline(ctx, proj, [[gx0, y, 0], [gx1, y, 0]]); ctx.stroke(); }
  ctx.font = "12px system-ui";
  for (const e of E.slice(0, 1)) for (const s of e.scenery) drawShape(ctx, proj, s);
  E.forEach((e, k) => {
    const i = index(e, t), col = C[k % C.length];
    ctx.globalAlpha = 0.25; ctx.strokeStyle = col; ctx.lineWidth = 1; polyline(ctx, proj, e.position); ctx.stroke();
    ctx.globalAlpha = 1; ctx.lineWidth = 2.5; polyline(ctx, proj, e.position.slice(0, i + 1)); ctx.stroke();
    const shadow = e.position[i].slice(); shadow[2] = 0; const sh = proj(shadow);
    if (sh) { ctx.fillStyle = "rgba(0,0,0,0.15)"; ctx.beginPath(); ctx.arc(sh[0], sh[1], 4, 0, 7); ctx.fill(); }
    drawDrone(ctx, proj, e, i, col, scale);
  });
  ctx.fillStyle = "#333";
  ctx.fillText(chase ? "chase view of " + E[sel].label + " (to scale; front arms red)"
    : "drag: orbit, wheel: zoom" + (scale > 1 ? "; drones drawn " + scale + "x their size" : ""), 10, cv.height - 10);
}
function drawShape(ctx, proj, s) {
  const c = s.centre;
  if (s.kind === "gate") {
    const n = s.normal, side = [-n[1], n[0], 0], pt = (a, b) => [c[0] + a * side[0], c[1] + a * side[1], c[2] + b];
    ctx.strokeStyle = "#e08a00"; ctx.lineWidth = 4;
    polyline(ctx, proj, [pt(-s.hw, -s.hh), pt(s.hw, -s.hh), pt(s.hw, s.hh), pt(-s.hw, s.hh)], true); ctx.stroke();
    ctx.lineWidth = 1.5; ctx.strokeStyle = "#b0b0b0";
    polyline(ctx, proj, [pt(-s.hw, -s.hh), [c[0] - s.hw * side[0], c[1] - s.hw * side[1], 0]]); ctx.stroke();
    polyline(ctx, proj, [pt(s.hw, -s.hh), [c[0] + s.hw * side[0], c[1] + s.hw * side[1], 0]]); ctx.stroke();
    const p = proj(pt(0, s.hh + 0.4)); if (p) { ctx.fillStyle = "#a65f00"; ctx.fillText("gate " + s.label, p[0] - 18, p[1]); }
  } else if (s.kind === "zone") {
    const ring = (z) => Array.from({length: 41}, (_, k) => [c[0] + s.radius * Math.cos(k * Math.PI / 20), c[1] + s.radius * Math.sin(k * Math.PI / 20), z]);
    ctx.fillStyle = "rgba(40,160,70,0.18)"; polyline(ctx, proj, ring(c[2] - s.hh), true); ctx.fill();
    ctx.strokeStyle = "rgba(40,140,60,0.8)"; ctx.lineWidth = 1.5;
    for (const z of [c[2] - s.hh, c[2] + s.hh]) { polyline(ctx, proj, ring(z)); ctx.stroke(); }
    const p = proj([c[0] + s.radius, c[1], c[2] + s.hh]); if (p) { ctx.fillStyle = "#286; "; ctx.fillText(s.label || "target zone", p[0] + 4, p[1]); }
  } else {
    const p = proj(c); if (!p) return;
    ctx.strokeStyle = "#444"; ctx.lineWidth = 1.5; ctx.beginPath();
    ctx.moveTo(p[0] - 6, p[1]); ctx.lineTo(p[0] + 6, p[1]); ctx.moveTo(p[0], p[1] - 6); ctx.lineTo(p[0], p[1] + 6); ctx.stroke();
    if (s.label) { ctx.fillStyle = "#444"; ctx.fillText(s.label, p[0] + 8, p[1] - 4); }
  }
}
function drawDrone(ctx, proj, e, i, col, scale) {
  const p = e.position[i], q = e.quaternion[i], a = e.arm * scale;
  const rotors = [[a, -a, 0], [-a, a, 0], [a, a, 0], [-a, -a, 0]]; // FR, RL, FL, RR (x forward)
  const f = i < e.thrusts.length ? e.thrusts[i] : e.thrusts[e.thrusts.length - 1] || [0, 0, 0, 0];
  rotors.forEach((r, m) => {
    const w = rotate(q, r), tip = [p[0] + w[0], p[1] + w[1], p[2] + w[2]];
    ctx.strokeStyle = r[0] > 0 ? "#d62728" : "#222"; ctx.lineWidth = 3; polyline(ctx, proj, [p, tip]); ctx.stroke();
    const ring = Array.from({length: 17}, (_, k) => { const v = rotate(q, [r[0] + 0.5 * a * Math.cos(k * Math.PI / 8), r[1] + 0.5 * a * Math.sin(k * Math.PI / 8), 0]);
      return [p[0] + v[0], p[1] + v[1], p[2] + v[2]]; });
    ctx.fillStyle = col; ctx.globalAlpha = 0.25 + 0.6 * Math.min(1, f[m] / e.max_thrust); polyline(ctx, proj, ring, true); ctx.fill();
    ctx.globalAlpha = 1;
  });
  const up = rotate(q, [0, 0, 1.2 * a]); ctx.strokeStyle = col; ctx.lineWidth = 2;
  polyline(ctx, proj, [p, [p[0] + up[0], p[1] + up[1], p[2] + up[2]]]); ctx.stroke();
}
function axes(ctx, cv, x0, x1, y0, y1, title, ylabel) {
  const L = 46, R = 10, T = 22, B = 26, w = cv.width - L - R, h = cv.height - T - B;
  ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, cv.width, cv.height);
  ctx.strokeStyle = "#999"; ctx.lineWidth = 1; ctx.strokeRect(L, T, w, h);
  ctx.fillStyle = "#222"; ctx.font = "12px system-ui"; ctx.fillText(title + (ylabel ? "  [" + ylabel + "]" : ""), 4, 14);
  for (const v of [y0, (y0 + y1) / 2, y1]) {
    const text = v.toFixed(Math.abs(y1 - y0) < 5 ? 2 : 0).replace(/^-(0\.?0*)$/, "$1"); // no "-0"
    ctx.fillText(text, 4, T + h - (v - y0) / (y1 - y0 || 1) * h + 4);
  }
  ctx.fillText("0 s", L, cv.height - 8); ctx.fillText(x1.toFixed(1) + " s", L + w - 34, cv.height - 8);
  const X = (x) => L + (x - x0) / (x1 - x0 || 1) * w, Y = (y) => T + h - (y - y0) / (y1 - y0 || 1) * h;
  return {X, Y, L, T, w, h};
}
function series(ctx, ax, time, values, col, dash) {
  ctx.strokeStyle = col; ctx.setLineDash(dash || []); ctx.lineWidth = 1.5; ctx.beginPath();
  values.forEach((v, k) => { const x = ax.X(time[k]), y = ax.Y(v); k ? ctx.lineTo(x, y) : ctx.moveTo(x, y); });
  ctx.stroke(); ctx.setLineDash([]);
}
function cursor(ctx, ax) { ctx.strokeStyle = "#000"; ctx.lineWidth = 1; ctx.beginPath(); ctx.moveTo(ax.X(t), ax.T); ctx.lineTo(ax.X(t), ax.T + ax.h); ctx.stroke(); }
const DASHES = [[], [7, 3], [2, 3], [9, 3, 2, 3]], DASH_TEXT = ["——", "– –", "·····", "–·–"];
const MOTORS = ["FR", "RL", "FL", "RR"], MOTOR_COL = ["#d62728", "#1f77b4", "#ff7f0e", "#2ca02c"];
function drawPlots() {
  const e = E[sel], cv = $("thrusts"), ctx = cv.getContext("2d");
  const ax = axes(ctx, cv, 0, T_END, 0, e.max_thrust, "thrusts of " + e.label, "N");
  MOTORS.forEach((m, j) => { series(ctx, ax, e.time.slice(1), e.thrusts.map(f => f[j]), MOTOR_COL[j]);
    ctx.fillStyle = MOTOR_COL[j]; ctx.fillText(m, ax.L + ax.w - 120 + 28 * j, ax.T + 14); });
  cursor(ctx, ax);
  const k = +$("chart").value, cq = $("quantity"), cx = cq.getContext("2d");
  let lo = 1e9, hi = -1e9;
  for (const ep of E) { const ch = ep.charts[k]; if (ch) for (const ln of ch.lines) for (const v of ln.values) { if (isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); } } }
  if (!(hi > lo)) { lo -= 1; hi += 1; }
  const pad = 0.05 * (hi - lo), chart = E[0].charts[k];
  const aq = axes(cx, cq, 0, T_END, lo - pad, hi + pad, chart ? chart.title : "", chart ? chart.ylabel : "");
  E.forEach((ep, n) => { const ch = ep.charts[k]; if (!ch) return;
    ch.lines.forEach((ln, j) => { series(cx, aq, ep.time, ln.values.map(v => isFinite(v) ? v : lo), C[n % C.length], DASHES[j % 4]);
      if (n === 0) { cx.fillStyle = "#333"; cx.fillText(DASH_TEXT[j % 4] + " " + ln.label, aq.L + 6, aq.T + 14 + 14 * j); } }); });
  cursor(cx, aq);
}
function drawInfo() {
  $("clock").textContent = "t = " + t.toFixed(2) + " s";
  $("info").innerHTML = E.map((e, k) => `<div><b style="color:${C[k % C.length]}">${e.label}</b>: <span class="${e.success ? "ok" : "fail"}">${e.success ? "success" : "no success"}</span> ${e.summary}</div>`).join("");
}
function draw() { drawScene($("scene"), false); drawScene($("chase"), true); drawPlots(); drawInfo(); document.body.dataset.status = "drawn"; document.body.dataset.time = t.toFixed(3); }
function setTime(v) { t = Math.max(0, Math.min(T_END, v)); $("slider").value = Math.round(1000 * t / (T_END || 1)); draw(); }
function tick(now) {
  if (!playing) return;
  if (last !== null) { t += (now - last) / 1000 * +$("speed").value; if (t >= T_END) { t = T_END; playing = false; $("play").innerHTML = "&#9654; play"; } }
  last = now; setTime(t); if (playing) requestAnimationFrame(tick);
}
$("play").onclick = () => { playing = !playing; last = null; if (playing && t >= T_END) t = 0;
  $("play").innerHTML = playing ? "&#10074;&#10074; pause" : "&#9654; play"; if (playing) requestAnimationFrame(tick); };
$("slider").oninput = () => setTime(+$("slider").value / 1000 * T_END);
E.forEach((e, k) => { const o = document.createElement("option"); o.value = k; o.textContent = e.label; $("which").appendChild(o);
  const s = document.createElement("span"); s.innerHTML = `<b style="color:${C[k % C.length]}">&#9632;</b> ${e.label}`; $("legend").appendChild(s); });
E[0].charts.forEach((c, k) => { const o = document.createElement("option"); o.value = k; o.textContent = c.title; $("chart").appendChild(o); });
$("which").onchange = () => { sel = +$("which").value; draw(); };
$("chart").onchange = draw; $("follow").onchange = draw;
for (const id of ["thrusts", "quantity"]) $(id).onclick = (ev) => { // the plots' x axis: 46 px margin left, 10 right
  const cv = $(id), r = cv.getBoundingClientRect(), x = (ev.clientX - r.left) / r.width * cv.width;
  setTime((x - 46) / (cv.width - 56) * T_END); };
let drag = null; const sc = $("scene");
sc.onmousedown = (ev) => { drag = [ev.clientX, ev.clientY]; };
window.onmouseup = () => { drag = null; };
window.onmousemove = (ev) => { if (!drag) return; view.az -= (ev.clientX - drag[0]) * 0.01;
  view.el = Math.max(-0.2, Math.min(1.5, view.el + (ev.clientY - drag[1]) * 0.01)); drag = [ev.clientX, ev.clientY]; draw(); };
sc.onwheel = (ev) => { ev.preventDefault(); view.dist *= Math.exp(0.001 * ev.deltaY); draw(); };
// #t=SECONDS starts at that time; #slider=0..1000 moves the slider as a user would (input event).
function fromHash() {
  const time = /t=([0-9.]+)/.exec(location.hash), pos = /slider=([0-9]+)/.exec(location.hash);
  if (pos) { $("slider").value = pos[1]; $("slider").dispatchEvent(new Event("input")); }
  else setTime(time ? parseFloat(time[1]) : 0);
}
fromHash();
window.addEventListener("hashchange", fromHash);
</script></body></html>
"""

__all__ = ["episode_record", "replay_html", "write_replay"]
