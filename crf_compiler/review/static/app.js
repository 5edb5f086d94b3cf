// crf operator review page: map (SVG), dialogue, dashboard. Plain JS, no build step.
"use strict";
const S = { token: "", scene: null, props: {}, current: null, marks: [], markMode: "none",
  draft: null, flight: null, t: 0, playing: false, speed: 30, shownAlerts: new Set(), gen: 0 };
const COLORS = ["#1f6feb", "#d1242f", "#8250df", "#bf8700", "#1a7f37", "#e16f24"];
const KW = new Set("after altitude and area as avoid base by center circle clearance constraints cover covered deadline done during fleet geofence goto hold in infrared inspector land laps lawnmower link margin mission object of orbit over pattern perimeter polygon radius rect relay return scan scene searcher sector separation spacing speed spiral station takeoff task time unmapped until wind_zones with zone".split(" "));
const NS = "http://www.w3.org/2000/svg";
const $ = (id) => document.getElementById(id);

function tokenFromUrl() {
  const m = /token=([^&]+)/.exec(location.hash);
  if (m) { sessionStorage.setItem("crf-token", decodeURIComponent(m[1])); history.replaceState(null, "", "/"); }
  S.token = sessionStorage.getItem("crf-token") || "";
}
async function api(method, path, body, isForm) {
  const opt = { method, headers: {} };
  if (S.token) opt.headers.Authorization = "Bearer " + S.token;
  if (body !== undefined) {
    if (isForm) opt.body = body;
    else { opt.headers["Content-Type"] = "application/json"; opt.body = JSON.stringify(body); }
  }
  const r = await fetch(path, opt);
  const data = await r.json().catch(() => ({}));
  if (!r.ok) throw new Error(`${r.status}: ${data.error || r.statusText}`);
  return data;
}
function status(text, bad) { const el = $("status"); el.textContent = text; el.style.color = bad ? "#ffb3b3" : "#fff"; }
function el(tag, attrs, text) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}
function sv(tag, attrs, parent) {
  const e = document.createElementNS(NS, tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

// -- map ---------------------------------------------------------------------
const X = (x) => x - S.scene.area.min[0];
const Y = (y) => S.scene.area.max[1] - y;
const pts = (list) => list.map((p) => `${X(p[0]).toFixed(1)},${Y(p[1]).toFixed(1)}`).join(" ");
function layer(id) { let g = $(id); if (!g) g = sv("g", { id }, $("map")); return g; }
function clear(id) { const g = layer(id); while (g.firstChild) g.removeChild(g.firstChild); return g; }

function drawScene() {
  const sc = S.scene, w = sc.area.max[0] - sc.area.min[0], h = sc.area.max[1] - sc.area.min[1];
  const map = $("map");
  map.setAttribute("viewBox", `0 0 ${w} ${h}`);
  ["l-base", "l-prev", "l-cover", "l-plan", "l-viol", "l-links", "l-uavs", "l-marks"].forEach(layer);
  const g = clear("l-base");
  sv("rect", { x: 0, y: 0, width: w, height: h, fill: "#eef2e6", stroke: "#99a" }, g);
  for (const s of sc.sectors) {
    sv("polygon", { points: pts(s.boundary), fill: "none", stroke: "#8a8", "stroke-dasharray": "6 6" }, g);
    const c = s.boundary[Math.floor(s.boundary.length / 2)], z = sc.zone.center;
    const t = sv("text", { x: X((c[0] + 2 * z[0]) / 3), y: Y((c[1] + 2 * z[1]) / 3), "font-size": 28, fill: "#686", "text-anchor": "middle" }, g);
    t.textContent = s.label;
  }
  sv("circle", { cx: X(sc.zone.center[0]), cy: Y(sc.zone.center[1]), r: sc.zone.radius_m, fill: "none", stroke: "#4a7", "stroke-width": 3, class: "zone" }, g);
  for (const o of sc.obstacles) {
    const p = sv("polygon", { points: pts(o.footprint), fill: "#6e7781", stroke: "#333", class: "obstacle" }, g);
    sv("title", {}, p).textContent = `${o.label || o.id}: ${o.kind}, ${o.height_m} m`;
  }
  for (const z of sc.wind_zones) sv("circle", { cx: X(z.center[0]), cy: Y(z.center[1]), r: z.radius_m, fill: "#bf870033", stroke: "#bf8700" }, g);
  const b = sc.base.position;
  sv("rect", { x: X(b[0]) - 12, y: Y(b[1]) - 12, width: 24, height: 24, fill: "#1f2d3d" }, g);
  for (const u of sc.uavs) sv("circle", { cx: X(u.position[0]), cy: Y(u.position[1]), r: 6, fill: "#fff", stroke: "#333" }, g);
  $("scene-name").textContent = `scene ${sc.name}`;
}
function uavColor(uid) { const ids = Object.keys(S.scene.limits.roles || {}).sort(); const i = Math.max(0, ids.indexOf(uid)); return COLORS[i % COLORS.length]; }

function drawPlan(prop) {
  const prev = prop && prop.parent ? S.props[prop.parent] : null;
  const gp = clear("l-prev"), gc = clear("l-cover"), g = clear("l-plan"), gv = clear("l-viol");
  if (prev && prev.plan) for (const tr of Object.values(prev.plan.uavs))
    sv("polyline", { points: pts(tr.waypoints.map((w) => w.p)), fill: "none", stroke: "#999", "stroke-width": 2, "stroke-dasharray": "4 6", class: "prev-track" }, gp);
  const legend = $("legend"); legend.innerHTML = "";
  if (!prop || !prop.plan) { setDuration(0); return; }
  const ratio = (S.scene.limits.footprint_ratio || {});
  for (const [uid, tr] of Object.entries(prop.plan.uavs)) {
    const col = uavColor(uid), wps = tr.waypoints;
    for (let k = 0; k + 1 < wps.length; k++) {
      const a = wps[k], b = wps[k + 1];
      if (a.sensor !== "off") {
        const width = 2 * a.p[2] * (ratio[a.sensor] || 1);
        sv("line", { x1: X(a.p[0]), y1: Y(a.p[1]), x2: X(b.p[0]), y2: Y(b.p[1]), stroke: col, "stroke-opacity": 0.12, "stroke-width": width, "stroke-linecap": "round", class: "coverage" }, gc);
      }
    }
    sv("polyline", { points: pts(wps.map((w) => w.p)), fill: "none", stroke: col, "stroke-width": 2.5, class: "track", "data-uav": uid }, g);
    for (let k = 0; k + 1 < wps.length; k++) if (wps[k].provisional)
      sv("line", { x1: X(wps[k].p[0]), y1: Y(wps[k].p[1]), x2: X(wps[k + 1].p[0]), y2: Y(wps[k + 1].p[1]), stroke: "#fff", "stroke-width": 2, "stroke-dasharray": "5 5" }, g);
    legend.appendChild(el("span", { style: `color:${col}` }, `\u25CF ${uid} ${tr.role || ""}`));
  }
  legend.appendChild(el("span", {}, "dashed white: provisional, grey: previous plan, \u2716 violation"));
  (prop.report.diagnostics || []).forEach((d, i) => {
    const ce = d.counterexample; if (!ce || !ce.positions) return;
    for (const [who, p] of Object.entries(ce.positions)) {
      const gx = sv("g", { class: "violation", "data-diag": i, transform: `translate(${X(p[0])},${Y(p[1])})` }, gv);
      sv("path", { d: "M-14,-14L14,14M-14,14L14,-14", stroke: "#cf222e", "stroke-width": 5 }, gx);
      sv("title", {}, gx).textContent = `${d.code} ${who} t=${ce.t_s} s: ${d.message}`;
      gx.addEventListener("click", () => focusDiag(prop, i));
    }
  });
  setDuration(prop.plan.duration_s);
}
function setDuration(d) { const s = $("time"); s.max = Math.max(d, S.flightEnd || 0); if (+s.value > s.max) s.value = 0; setTime(+s.value); }

function interp(wps, t) {
  if (t <= wps[0].t_s) return wps[0];
  if (t >= wps[wps.length - 1].t_s) return wps[wps.length - 1];
  let lo = 0, hi = wps.length - 1;
  while (hi - lo > 1) { const m = (lo + hi) >> 1; if (wps[m].t_s <= t) lo = m; else hi = m; }
  const a = wps[lo], b = wps[hi], s = (t - a.t_s) / Math.max(1e-9, b.t_s - a.t_s);
  return { p: a.p.map((c, i) => c + s * (b.p[i] - c)), sensor: a.sensor };
}
function positionsAt(t) {
  const out = {};
  const fl = S.flight;
  if (fl && fl.states && fl.states.length) {
    const st = fl.states; let lo = 0, hi = st.length - 1;
    if (t >= st[hi].t_s) lo = hi; else while (hi - lo > 1) { const m = (lo + hi) >> 1; if (st[m].t_s <= t) lo = m; else hi = m; }
    for (const [u, v] of Object.entries(st[lo].uavs)) out[u] = { p: v.p, sensor: v.sensor, mode: v.mode };
    return out;
  }
  const prop = S.props[S.current];
  if (prop && prop.plan) for (const [u, tr] of Object.entries(prop.plan.uavs)) out[u] = { ...interp(tr.waypoints, t), mode: "plan" };
  return out;
}
function setTime(t) {
  S.t = t; $("time").value = t; $("time-label").textContent = `${t.toFixed(0)} s (${(t / 60).toFixed(1)} min)`;
  const pos = positionsAt(t), g = clear("l-uavs"), gl = clear("l-links"), lim = S.scene.limits, roles = lim.roles || {};
  const relay = Object.keys(pos).find((u) => roles[u] === "relay");
  if (relay) {
    const r = pos[relay].p;
    for (const [u, v] of Object.entries(pos)) {
      if (u === relay || v.p[2] <= 0.5 || r[2] <= 0.5) continue;
      const d = Math.hypot(v.p[0] - r[0], v.p[1] - r[1], v.p[2] - r[2]);
      sv("line", { x1: X(r[0]), y1: Y(r[1]), x2: X(v.p[0]), y2: Y(v.p[1]), stroke: d <= lim.relay_link_m ? "#1a7f37" : "#cf222e", "stroke-width": 2, "stroke-dasharray": "2 4", class: "link" }, gl);
    }
    const b = S.scene.base.position;
    if (r[2] > 0.5) {
      const d = Math.hypot(b[0] - r[0], b[1] - r[1], r[2]);
      sv("line", { x1: X(r[0]), y1: Y(r[1]), x2: X(b[0]), y2: Y(b[1]), stroke: d <= lim.relay_base_m ? "#1a7f37" : "#cf222e", "stroke-width": 1.5, "stroke-dasharray": "8 4", class: "link" }, gl);
    }
  }
  const tbody = $("uavs").querySelector("tbody"); tbody.innerHTML = "";
  for (const [u, v] of Object.entries(pos)) {
    const c = sv("circle", { cx: X(v.p[0]), cy: Y(v.p[1]), r: 14, fill: uavColor(u), stroke: "#fff", "stroke-width": 3, class: "uav-marker" }, g);
    sv("title", {}, c).textContent = `${u} ${v.p.map((x) => x.toFixed(0)).join(", ")}`;
    const tx = sv("text", { x: X(v.p[0]) + 16, y: Y(v.p[1]) - 10, "font-size": 26, fill: "#111" }, g); tx.textContent = u;
    const tr = el("tr"); [u, roles[u] || "", v.p[2].toFixed(0), v.sensor || "off", v.mode || ""].forEach((x) => tr.appendChild(el("td", {}, x)));
    tbody.appendChild(tr);
  }
  if (S.flight && S.flight.events) liveMetrics(t);
}

// -- marks on the map ----------------------------------------------------------
function mapPoint(ev) {
  const m = $("map"), p = m.createSVGPoint(); p.x = ev.clientX; p.y = ev.clientY;
  const q = p.matrixTransform(m.getScreenCTM().inverse());
  return [Math.round(q.x + S.scene.area.min[0]), Math.round(S.scene.area.max[1] - q.y)];
}
function onMapClick(ev) {
  if (S.markMode === "none") return;
  const p = mapPoint(ev), id = `mark-${S.marks.length + 1}`;
  if (S.markMode === "point") S.marks.push({ id, kind: "point", center: p });
  else if (S.markMode === "circle") {
    if (!S.draft) { S.draft = { id, kind: "circle", center: p, radius_m: 1 }; }
    else { S.draft.radius_m = Math.max(1, Math.round(Math.hypot(p[0] - S.draft.center[0], p[1] - S.draft.center[1]))); S.marks.push(S.draft); S.draft = null; }
  } else if (S.markMode === "polygon") {
    if (!S.draft) S.draft = { id, kind: "polygon", vertices: [] };
    S.draft.vertices.push(p);
  }
  drawMarks();
}
function finishPolygon() { if (S.draft && S.draft.kind === "polygon" && S.draft.vertices.length >= 3) S.marks.push(S.draft); S.draft = null; drawMarks(); }
function drawMarks() {
  const g = clear("l-marks");
  for (const m of [...S.marks, ...(S.draft ? [S.draft] : [])]) {
    const attrs = { fill: "#1f6feb22", stroke: "#1f6feb", "stroke-width": 3, class: "mark" };
    if (m.kind === "point") sv("circle", { ...attrs, cx: X(m.center[0]), cy: Y(m.center[1]), r: 10 }, g);
    if (m.kind === "circle") sv("circle", { ...attrs, cx: X(m.center[0]), cy: Y(m.center[1]), r: m.radius_m }, g);
    if (m.kind === "polygon") sv("polygon", { ...attrs, points: pts(m.vertices) }, g);
  }
  $("marks-count").textContent = S.marks.length ? `${S.marks.length} mark(s) go with the next request` : "";
}

// -- dialogue --------------------------------------------------------------------
function highlight(line) {
  const out = document.createDocumentFragment();
  const re = /(#.*$)|("[^"]*")|(\b\d+(?:\.\d+)?\s*(?:m|s|min|km|deg|%)?(?![\w]))|(\bUAV\d+\b)|([A-Za-z_]\w*)|(\s+|.)/g;
  let m;
  while ((m = re.exec(line)) !== null) {
    const [tok, cm, str, num, uav, word] = m;
    const cls = cm ? "cm" : str ? "str" : num ? "num" : uav ? "uav" : word && KW.has(word) ? "kw" : null;
    out.appendChild(cls ? el("span", { class: cls }, tok) : document.createTextNode(tok));
    if (!tok) break;
  }
  return out;
}
function programView(prop) {
  const pre = el("pre", { class: "program", id: `prog-${prop.id}` });
  prop.program.split("\n").forEach((line, i) => {
    const row = el("span", { "data-line": i + 1 }); row.appendChild(el("span", { class: "ln" }, String(i + 1)));
    row.appendChild(highlight(line)); row.appendChild(document.createTextNode("\n")); pre.appendChild(row);
  });
  return pre;
}
function focusDiag(prop, i) {
  const d = prop.report.diagnostics[i];
  showProposal(prop.id);
  const pre = $(`prog-${prop.id}`);
  if (pre && d.span) {
    pre.closest("details").open = true;
    pre.querySelectorAll(".hl").forEach((x) => x.classList.remove("hl"));
    for (let l = d.span.line; l <= (d.span.end_line || d.span.line); l++) {
      const row = pre.querySelector(`[data-line="${l}"]`); if (row) { row.classList.add("hl"); row.scrollIntoView({ block: "nearest" }); }
    }
  }
  if (d.counterexample && d.counterexample.t_s !== undefined && d.counterexample.t_s !== null) setTime(+d.counterexample.t_s);
  document.querySelectorAll(".violation").forEach((v) => v.setAttribute("opacity", v.dataset.diag == i ? 1 : 0.35));
}
function details(title, child, open) { const d = el("details"); if (open) d.open = true; d.appendChild(el("summary", {}, title)); d.appendChild(child); return d; }
function addMessage(cls, node) { const m = el("div", { class: `msg ${cls}` }); m.appendChild(node); $("messages").appendChild(m); m.scrollIntoView({ block: "end" }); return m; }
function textNode(t) { const d = el("div"); d.textContent = t; return d; }

function renderProposal(prop) {
  const box = el("div", { id: `msg-${prop.id}`, class: "proposal" });
  const head = el("div");
  head.appendChild(el("span", { class: `badge ${prop.verdict}` }, prop.verdict));
  head.appendChild(document.createTextNode(` ${prop.id}: ${prop.summary || prop.question || prop.status}`));
  box.appendChild(head);
  if (prop.question) box.appendChild(textNode("question: " + prop.question));
  const rs = Object.entries(prop.reasoning || {});
  if (rs.length) { const ol = el("ol"); rs.forEach(([k, v]) => ol.appendChild(el("li", {}, `${k}: ${v}`))); box.appendChild(details("reasoning", ol)); }
  if (prop.changes && prop.changes.length) {
    const pre = el("pre", { class: "diff" }); prop.changes.forEach((c) => pre.appendChild(el("div", { class: c[0] === "+" ? "add" : "del" }, c)));
    box.appendChild(details(`what changed against ${prop.parent} (${prop.changes.length} lines)`, pre, true));
  }
  (prop.revisions || []).filter((r) => !r.honoured).forEach((r) => box.appendChild(textNode(`feedback not honoured: ${(r.conflict || r.clarification || {}).message || (r.clarification || {}).question || r.text}`)));
  if (prop.program) box.appendChild(details("mission program", programView(prop)));
  const diags = prop.report.diagnostics || [];
  const rep = el("div", { class: "report" });
  rep.appendChild(textNode(`verification: ${prop.verdict}, ${diags.length} diagnostic(s)` + (prop.plan ? `, ${(prop.plan.duration_s / 60).toFixed(1)} min` : "")));
  diags.forEach((d, i) => {
    const line = d.span ? `line ${d.span.line}` : "rules";
    const t = d.counterexample && d.counterexample.t_s != null ? ` t=${d.counterexample.t_s} s` : "";
    const div = el("div", { class: `diag ${d.severity}` }, `${d.code} ${line}${t}: ${d.message}`);
    div.addEventListener("click", () => focusDiag(prop, i));
    rep.appendChild(div);
  });
  box.appendChild(details("verification report", rep, diags.length > 0));
  if (prop.state === "proposed") box.appendChild(actions(prop));
  else box.appendChild(el("div", { class: "state" }, prop.state));
  box.addEventListener("click", (ev) => { if (ev.target.tagName !== "BUTTON") showProposal(prop.id); });
  return box;
}
function actions(prop) {
  const row = el("div", { class: "row actions" });
  const ok = el("button", { class: "confirm", id: `confirm-${prop.id}` }, "Confirm this plan");
  if (!prop.confirmable) { ok.disabled = true; ok.title = "only a valid plan can be confirmed"; }
  ok.addEventListener("click", () => confirmProp(prop));
  const fb = el("input", { id: `feedback-${prop.id}`, placeholder: "feedback, e.g. avoid the north-west quadrant", size: 34 });
  const no = el("button", { id: `reject-${prop.id}` }, "Reject with feedback");
  no.addEventListener("click", () => rejectProp(prop, fb.value));
  row.append(ok, fb, no);
  return row;
}
function showProposal(pid) {
  if (S.current === pid && !S.flight) return;
  S.current = pid; const prop = S.props[pid];
  drawPlan(prop);
  const dl = $("task"); dl.innerHTML = "";
  const rows = [["proposal", pid], ["verdict", prop.verdict], ["mission", prop.report.mission || ""],
    ["duration", prop.plan ? `${prop.plan.duration_s.toFixed(0)} s` : "-"], ["segments", prop.report.stats ? prop.report.stats.segments : ""],
    ["plan", prop.plan_hash || "-"], ["program", prop.hashes.program || "-"], ["scene", prop.hashes.scene], ["kb", prop.hashes.kb]];
  for (const [k, v] of rows) { dl.appendChild(el("dt", {}, k)); dl.appendChild(el("dd", {}, v === undefined ? "" : String(v))); }
}
function accept(prop) {
  S.props[prop.id] = prop;
  const old = $(`msg-${prop.id}`); const node = renderProposal(prop);
  if (old) old.replaceWith(node); else addMessage("sys", node);
  S.current = null; showProposal(prop.id); refreshAudit();
}
async function busy(label, fn) {
  status(label + "\u2026"); document.body.style.cursor = "progress";
  try { await fn(); status("ready"); } catch (e) { status(e.message, true); addMessage("sys", textNode("error: " + e.message)); }
  finally { document.body.style.cursor = ""; }
}
function propose(ev) {
  ev.preventDefault();
  const intent = $("intent").value.trim(); if (!intent) return;
  addMessage("op", textNode(intent + (S.marks.length ? ` [${S.marks.length} mark(s)]` : "")));
  busy("planning", async () => {
    const prop = await api("POST", "/api/propose", { intent, marks: S.marks });
    $("intent").value = ""; S.marks = []; drawMarks(); accept(prop);
  });
}
function proposeAudio() {
  const f = $("audio").files[0]; if (!f) return;
  const fd = new FormData(); fd.append("audio", f);
  busy("transcribing and planning", async () => {
    const prop = await api("POST", "/api/propose/audio", fd, true);
    addMessage("op", textNode(`(audio) heard: ${prop.heard}`)); accept(prop);
  });
}
function rejectProp(prop, feedback) {
  if (!feedback.trim()) { status("say what to change", true); return; }
  addMessage("op", textNode("reject " + prop.id + ": " + feedback));
  busy("re-planning", async () => {
    const next = await api("POST", `/api/proposals/${prop.id}/reject`, { feedback });
    prop.state = "rejected"; accept(prop); accept(next);
  });
}
function confirmProp(prop) {
  busy("confirming", async () => {
    const c = await api("POST", `/api/proposals/${prop.id}/confirm`, { plan_hash: prop.plan_hash });
    prop.state = "confirmed"; accept(prop);
    addMessage("sys", textNode(`confirmed ${prop.id}: plan ${c.hashes.plan}`));
    $("flight-controls").hidden = false; pollFlight();
  });
}

// -- flight playback -------------------------------------------------------------------
async function pollFlight() {
  const f = await api("GET", "/api/flight");
  $("flight").textContent = `${f.state}` + (f.error ? `: ${f.error}` : "") + (f.abort_s != null ? `, aborted at ${f.abort_s} s` : "");
  if (f.state === "simulating" || f.state === "starting") { setTimeout(pollFlight, 700); return; }
  if (f.state !== "done") return;
  S.flight = f; S.gen = f.generation;
  S.flightEnd = f.states.length ? f.states[f.states.length - 1].t_s : 0;
  setDuration(S.flightEnd);
  if (!S.playing) { S.playing = true; $("play").textContent = "pause"; requestAnimationFrame(tick); }
  refreshAudit();
}
let lastFrame = null;
function tick(now) {
  if (!S.playing) { lastFrame = null; return; }
  if (lastFrame !== null) {
    const t = Math.min(S.flightEnd, S.t + ((now - lastFrame) / 1000) * S.speed);
    setTime(t);
    if (t >= S.flightEnd) { S.playing = false; $("play").textContent = "play"; $("flight").textContent = "playback finished"; }
  }
  lastFrame = now;
  requestAnimationFrame(tick);
}
function liveMetrics(t) {
  const ev = S.flight.events.filter((e) => e.t_s <= t);
  const found = new Set(ev.filter((e) => e.type === "survivor_detected").map((e) => e.survivor));
  const maps = ev.filter((e) => e.type === "map_update"); const viol = ev.filter((e) => e.kind === "violation");
  const repl = ev.filter((e) => e.type === "replan");
  const m = S.flight.metrics || {};
  const rows = [["t", `${t.toFixed(0)} s`], ["survivors found", `${found.size} / ${m.survivors_total ?? "?"}`],
    ["mapped cells", maps.length ? maps[maps.length - 1].mapped_cells : 0], ["violations", viol.length], ["re-plans", repl.length]];
  if (t >= S.flightEnd) rows.push(["success", String(m.success)], ["search coverage", m.search_coverage], ["mapping coverage", m.mapping_coverage]);
  const dl = $("metrics"); dl.innerHTML = "";
  for (const [k, v] of rows) { dl.appendChild(el("dt", {}, k)); dl.appendChild(el("dd", {}, String(v))); }
  for (const e of ev) {
    const key = `${S.gen}:${e.t_s}:${e.type}`;
    if (!["wind_alert", "replan", "refine_rejected", "refine_declined", "failsafe_return", "failsafe_hold"].includes(e.type) || S.shownAlerts.has(key)) continue;
    S.shownAlerts.add(key); showAlert(e);
  }
}
function showAlert(e) {
  const box = el("div", { class: "alert" });
  const what = e.type === "wind_alert" ? `wind alert: zone ${e.zone} radius ${e.radius_m} m, active from ${e.active_s} s`
    : e.type === "replan" ? `re-plan swapped in (${e.event}), verified plan ${e.plan_digest}` : `${e.type}: ${e.reason || e.event || ""} ${(e.uavs || []).join(" ")}`;
  box.appendChild(textNode(`t=${e.t_s} s ${what}`));
  const ref = (S.flight.refinements || []).find((r) => Math.abs(r.t_s - e.t_s) < 1e-6);
  if (ref) box.appendChild(textNode(`refinement ${ref.outcome}: verdict ${ref.verdict || "-"}, audit ${ref.audit_hash.slice(0, 18)}\u2026`));
  if (e.type === "wind_alert" || e.type === "replan") {
    setPlaying(false);
    const go = el("button", {}, "continue"), ab = el("button", { class: "danger" }, "abort: all home");
    go.addEventListener("click", () => { box.querySelectorAll("button").forEach((b) => b.remove()); setPlaying(true); });
    ab.addEventListener("click", () => { box.querySelectorAll("button").forEach((b) => b.remove()); abortFlight(); });
    box.append(go, ab);
  }
  $("alerts").appendChild(box);
}
function setPlaying(on) {
  if (on === S.playing) return;
  S.playing = on; $("play").textContent = on ? "pause" : "play";
  api("POST", on ? "/api/flight/resume" : "/api/flight/pause", on ? undefined : { t_s: S.t }).then(refreshAudit).catch((e) => status(e.message, true));
  if (on) requestAnimationFrame(tick);
}
function abortFlight() {
  busy("aborting", async () => {
    S.playing = false; await api("POST", "/api/flight/abort", { t_s: S.t });
    addMessage("sys", textNode(`abort at t=${S.t.toFixed(0)} s: every UAV home`)); pollFlight();
  });
}
async function refreshAudit() {
  try {
    const a = await api("GET", "/api/audit"); const box = $("audit"); box.innerHTML = "";
    box.appendChild(textNode(a.chain.ok ? `chain ok, ${a.chain.entries} entries` : `CHAIN BROKEN at line ${a.chain.line}: ${a.chain.message}`));
    for (const e of a.entries.slice(-12).reverse()) box.appendChild(textNode(`#${e.seq} ${e.kind} ${e.id || ""} ${e.verdict || e.outcome || ""}`));
  } catch (e) { status(e.message, true); }
}

async function main() {
  tokenFromUrl();
  S.scene = await api("GET", "/api/scene"); drawScene(); setTime(0);
  $("intent-form").addEventListener("submit", propose);
  $("intent").addEventListener("keydown", (e) => { if (e.key === "Enter" && !e.shiftKey) propose(e); });
  $("audio").addEventListener("change", proposeAudio);
  $("time").addEventListener("input", (e) => { setPlaying(false); setTime(+e.target.value); });
  $("map").addEventListener("click", onMapClick);
  $("map").addEventListener("dblclick", finishPolygon);
  document.querySelectorAll("[data-mark]").forEach((b) => b.addEventListener("click", () => {
    finishPolygon(); S.markMode = b.dataset.mark;
    document.querySelectorAll("[data-mark]").forEach((x) => x.classList.toggle("on", x === b));
  }));
  $("marks-clear").addEventListener("click", () => { S.marks = []; S.draft = null; drawMarks(); });
  $("play").addEventListener("click", () => setPlaying(!S.playing));
  $("speed").addEventListener("change", (e) => { S.speed = +e.target.value; });
  $("abort").addEventListener("click", abortFlight);
  const snap = await api("GET", "/api/session");
  for (const p of snap.proposals) accept(await api("GET", `/api/proposals/${p.id}`));
  if (snap.flight) { $("flight-controls").hidden = false; pollFlight(); }
  status(S.token ? "ready" : "no token: open the URL the server printed", !S.token); refreshAudit();
}
main().catch((e) => status(e.message, true));
