// The operator's page (GET /): one HTML document, no external resources,
// that reads /status every second and shows per session what is learning,
// how fast, and what went wrong. Plain DOM and inline SVG; values are set
// with textContent only.
#include "dashboard.hpp"

namespace wirefit::server {

const char* dashboard_html() noexcept {
  return R"html(<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>wirefit-server</title>
<style>
  body { font: 14px/1.4 system-ui, sans-serif; margin: 1.5em; color: #1d2125; background: #f6f7f9; }
  h1 { font-size: 1.4em; margin: 0 0 .3em; }
  .muted { color: #5c6670; }
  .bad { color: #b3261e; font-weight: 600; }
  .good { color: #1b7f3b; font-weight: 600; }
  #sessions { display: flex; flex-wrap: wrap; gap: 1em; margin-top: 1em; }
  .session { background: #fff; border: 1px solid #d6dbe0; border-radius: 6px; padding: .8em 1em; min-width: 21em; }
  .session h2 { font-size: 1.1em; margin: 0 0 .4em; }
  table { border-collapse: collapse; }
  td { padding: 1px 8px 1px 0; vertical-align: top; }
  td.value { text-align: right; font-variant-numeric: tabular-nums; }
  svg { display: block; margin: .3em 0; background: #fbfcfd; border: 1px solid #e3e7eb; }
  .legend { font-size: 12px; }
</style>
</head>
<body>
<h1>wirefit-server <span id="server-id" class="muted"></span></h1>
<div id="summary" class="muted">waiting for /status …</div>
<div id="rejected" class="muted"></div>
<div id="error" class="bad"></div>
<div id="sessions"></div>
<p class="muted">Read from <a href="/status">/status</a> every second (<span id="polls">0</span> reads);
Prometheus metrics at <a href="/metrics">/metrics</a>, health at <a href="/healthz">/healthz</a>.</p>
<script>
"use strict";
const history = new Map();   // session id -> samples for rates and sparklines
const keep = 120;            // samples per sparkline (two minutes)
let polls = 0;

function el(tag, attrs, text) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}
function fmt(x, digits) {
  if (x === null || x === undefined || Number.isNaN(x)) return "–";
  if (typeof x !== "number") return String(x);
  if (digits !== undefined) return x.toFixed(digits);
  return Math.abs(x) >= 1e4 ? x.toLocaleString("en") : String(Math.round(x * 1000) / 1000);
}
function reasons(obj) {
  const parts = Object.entries(obj || {}).filter(([, n]) => n > 0).map(([k, n]) => k + " " + n);
  return parts.length ? parts.join(", ") : "none";
}
function sparkline(values, colour) {
  const w = 300, h = 48, ns = "http://www.w3.org/2000/svg";
  const svg = document.createElementNS(ns, "svg");
  svg.setAttribute("width", w); svg.setAttribute("height", h); svg.setAttribute("viewBox", `0 0 ${w} ${h}`);
  const finite = values.filter(Number.isFinite);
  const top = Math.max(1e-9, ...finite);
  const points = values.map((v, i) => `${(i / (keep - 1)) * w},${h - 2 - (Number.isFinite(v) ? v / top : 0) * (h - 4)}`);
  const line = document.createElementNS(ns, "polyline");
  line.setAttribute("points", points.join(" ")); line.setAttribute("fill", "none");
  line.setAttribute("stroke", colour); line.setAttribute("stroke-width", "1.5");
  svg.appendChild(line);
  return svg;
}

function render(status, now) {
  document.getElementById("server-id").textContent = "sender " + status.server_id + ", udp " + status.udp_port;
  const persist = status.can_persist ? "can persist" : "cannot persist: " + status.persist_problem;
  document.getElementById("summary").textContent =
    `up ${fmt(status.uptime_seconds, 0)} s · ${status.think_threads} think thread(s), ` +
    `${status.budgeted ? "budgeted" : "real time"} · ${status.sessions.length} session(s) · ` +
    `${persist} · memory reserved ${fmt(status.memory_reserved_bytes / 1048576, 1)} of ` +
    `${fmt(status.memory_budget_bytes / 1048576, 0)} MiB · ${fmt(status.datagrams_received)} datagrams received`;
  document.getElementById("rejected").textContent = "datagrams rejected: " + reasons(status.datagrams_rejected);
  const box = document.getElementById("sessions");
  box.replaceChildren();
  for (const s of status.sessions) {
    let h = history.get(s.session);
    if (!h) { h = { t: [], experiences: [], replays: [], exp_rate: [], replay_rate: [], id: -1, id_at: now }; history.set(s.session, h); }
    const last = h.t.length - 1;
    let exp_rate = NaN, replay_rate = NaN;
    if (last >= 0 && now > h.t[last]) {
      exp_rate = (s.experiences - h.experiences[last]) / (now - h.t[last]);
      replay_rate = (s.replays - h.replays[last]) / (now - h.t[last]);
    }
    h.t.push(now); h.experiences.push(s.experiences); h.replays.push(s.replays);
    h.exp_rate.push(exp_rate); h.replay_rate.push(replay_rate);
    for (const k of ["t", "experiences", "replays", "exp_rate", "replay_rate"]) if (h[k].length > keep) h[k].shift();
    if (s.snapshot_id !== h.id) { h.id = s.snapshot_id; h.id_at = now; }
    const card = el("section", { class: "session", id: "session-" + s.session, "data-session": s.session });
    card.appendChild(el("h2", {}, `session ${s.session} · ${s.state_size} states, ${s.action_size} actions, ` +
                                  `${s.hidden} hidden, ${s.wires} wires`));
    const health = el("div", { class: s.health === "ok" ? "good" : "bad" }, "health: " + s.health);
    card.appendChild(health);
    const rows = [
      ["clients", s.clients, "clients"],
      ["experiences", s.experiences, "experiences"],
      ["experiences per second", exp_rate, "experience-rate"],
      ["replays", s.replays, "replays"],
      ["replays per second", replay_rate, "replay-rate"],
      ["replays per experience", s.experiences > 0 ? s.replays / s.experiences : NaN, "replays-per-experience"],
      ["recent reward (raw, mean of about 1,000)", s.recent_reward, "reward"],
      ["snapshot id", s.snapshot_id, "snapshot-id"],
      ["weights age, s", now - h.id_at, "weight-age"],
      ["quality figure (error of new experiences; lower is better)", s.quality, "quality"],
      ["learning rate", s.alpha, "alpha"],
      ["weights taken from a better server", s.pbt_adopted, "pbt-adopted"],
      ["divergence resets", s.divergence_resets, "divergence-resets"],
      ["non-finite rounds undone", s.nonfinite_restores, "nonfinite"],
      ["datagrams lost", s.datagrams_lost, "lost"],
      ["queue drops", s.queue_dropped, "queue-dropped"],
      ["replay overwrites", s.replay_overwritten, "overwritten"],
      ["experiences refused", reasons(s.rejected), "rejected"],
    ];
    const table = el("table");
    for (const [label, value, key] of rows) {
      const tr = el("tr");
      tr.appendChild(el("td", {}, label));
      tr.appendChild(el("td", { class: "value", id: `s${s.session}-${key}` },
                        typeof value === "number" || value === null ? fmt(value, key.endsWith("rate") || key === "weight-age" ? 1 : undefined) : value));
      table.appendChild(tr);
    }
    card.appendChild(table);
    card.appendChild(el("div", { class: "legend" }, "experiences per second"));
    card.appendChild(sparkline(h.exp_rate, "#1f6feb"));
    card.appendChild(el("div", { class: "legend" }, "replays per second"));
    card.appendChild(sparkline(h.replay_rate, "#bf5b04"));
    box.appendChild(card);
  }
}

async function poll() {
  try {
    const response = await fetch("/status", { cache: "no-store" });
    if (!response.ok) throw new Error("/status answered " + response.status);
    render(await response.json(), performance.now() / 1000);
    document.getElementById("error").textContent = "";
    polls += 1;
    document.getElementById("polls").textContent = polls;
  } catch (e) {
    document.getElementById("error").textContent = "cannot read /status: " + e.message;
  }
  setTimeout(poll, 1000);
}
poll();
</script>
</body>
</html>
)html";
}

}  // namespace wirefit::server
