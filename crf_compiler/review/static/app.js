// crf operator review page: map (SVG), dialogue, dashboard. Plain JS, no build step.
"use strict";
const S = { token: "", scene: null, props: {}, order: [], current: null, marks: [], markMode: "none",
  draft: null, flight: null, flightState: null, flightEnd: 0, t: 0, playing: false, speed: 30,
  shownAlerts: new Set(), gen: 0, confirmed: null, view: null, planning: null };
const COLORS = ["#1f6feb", "#d1242f", "#8250df", "#bf8700", "#1a7f37", "#e16f24"];
const KW = new Set("after altitude and area as avoid base by center circle clearance constraints cover covered deadline done during fleet geofence goto hold in infrared inspector land laps lawnmower link margin mission object of orbit over pattern perimeter polygon radius rect relay return scan scene searcher sector separation spacing speed spiral station takeoff task time unmapped until wind_zones with zone".split(" "));
const NS = "http://www.w3.org/2000/svg";
const $ = (id) => document.getElementById(id);
const LAYERS = ["l-base", "l-sectors", "l-obst", "l-cover", "l-prev", "l-plan", "l-viol", "l-links", "l-sector-labels", "l-uavs", "l-marks", "l-labels"];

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
function status(text, bad, cls) {
  const e = $("status"); e.textContent = text; e.style.color = bad ? "#ffb3b3" : ""; e.className = cls || "";
}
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
const mmss = (s) => { s = Math.max(0, Math.floor(s)); return `${Math.floor(s / 60)}:${String(s % 60).padStart(2, "0")}`; };

// -- map: view (fitted to the zone, zoom, pan) -----------------------------------------
const X = (x) => x - S.scene.area.min[0];
const Y = (y) => S.scene.area.max[1] - y;
const pts = (list) => list.map((p) => `${X(p[0]).toFixed(1)},${Y(p[1]).toFixed(1)}`).join(" ");
function layer(id) { let g = $(id); if (!g) g = sv("g", { id }, $("map")); return g; }
function clear(id) { const g = layer(id); while (g.firstChild) g.removeChild(g.firstChild); return g; }
function areaSize() { const a = S.scene.area; return [a.max[0] - a.min[0], a.max[1] - a.min[1]]; }
function mapPx() { const r = $("map").getBoundingClientRect(); return [Math.max(1, r.width), Math.max(1, r.height)]; }
/** Map units (metres) per screen pixel at the current view. */
function upp() { return S.view ? S.view.w / mapPx()[0] : 1; }

function zoneBox() {
  const z = S.scene.zone, c = [X(z.center[0]), Y(z.center[1])], r = z.radius_m;
  return [c[0] - r, c[1] - r, c[0] + r, c[1] + r];
}
function fitBox(box, margin) {
  const [x0, y0, x1, y1] = box, m = margin * Math.max(x1 - x0, y1 - y0);
  setView({ x: x0 - m, y: y0 - m, w: x1 - x0 + 2 * m, h: y1 - y0 + 2 * m });
}
function fitZone() { fitBox(zoneBox(), 0.08); S.fit = fitZone; }
function fitArea() { const [w, h] = areaSize(); fitBox([0, 0, w, h], 0.01); S.fit = fitArea; }
/** A resized map keeps its fit (zone, area), or else its centre and scale. */
function resized() {
  if (!S.view) return;
  if (S.fit) { S.fit(); return; }
  const k = S.view.k || upp(), [pw, ph] = mapPx(), v = S.view;
  setView({ x: v.x + v.w / 2 - k * pw / 2, y: v.y + v.h / 2 - k * ph / 2, w: k * pw, h: k * ph });
}
/** The view takes the map's aspect ratio (so one pixel is the same distance either way). */
function setView(v) {
  const [pw, ph] = mapPx(), [aw, ah] = areaSize(), big = 3 * Math.max(aw, ah);
  const cx = v.x + v.w / 2, cy = v.y + v.h / 2;
  let w = Math.min(big, Math.max(20, v.w)), h = Math.min(big, Math.max(20, v.h));
  if (w / h < pw / ph) w = h * pw / ph; else h = w * ph / pw;
  S.view = { x: cx - w / 2, y: cy - h / 2, w, h, k: w / pw };
  S.fit = null;
  $("map").setAttribute("viewBox", `${S.view.x.toFixed(2)} ${S.view.y.toFixed(2)} ${w.toFixed(2)} ${h.toFixed(2)}`);
  restyle();
}
function zoomAt(f, px, py) {
  const [pw, ph] = mapPx(), v = S.view;
  const fx = px === undefined ? 0.5 : px / pw, fy = py === undefined ? 0.5 : py / ph;
  const ux = v.x + fx * v.w, uy = v.y + fy * v.h, w = v.w * f, h = v.h * f;
  setView({ x: ux - fx * w, y: uy - fy * h, w, h });
}
/** Sizes meant in screen pixels (markers, labels, crosses) follow the zoom. */
function restyle() {
  const k = upp();
  document.querySelectorAll("#map [data-r]").forEach((e) => e.setAttribute("r", (+e.dataset.r * k).toFixed(2)));
  document.querySelectorAll("#map [data-fs]").forEach((e) => { e.setAttribute("font-size", (+e.dataset.fs * k).toFixed(2)); e.setAttribute("stroke-width", (3 * k).toFixed(2)); });
  document.querySelectorAll("#map [data-at]").forEach((e) => {
    const [x, y, dx, dy] = e.dataset.at.split(",").map(Number);
    if (e.tagName === "g") e.setAttribute("transform", `translate(${x + dx * k},${y + dy * k}) scale(${k})`);
    else { e.setAttribute("x", x + dx * k); e.setAttribute("y", y + dy * k); }
  });
  document.querySelectorAll("#map [data-sq]").forEach((e) => {
    const [x, y, s] = e.dataset.sq.split(",").map(Number);
    e.setAttribute("x", x - s * k / 2); e.setAttribute("y", y - s * k / 2); e.setAttribute("width", s * k); e.setAttribute("height", s * k);
  });
  placeSectorLabels();
}
function wheel(ev) {
  ev.preventDefault();
  const r = $("map").getBoundingClientRect();
  zoomAt(ev.deltaY > 0 ? 1.2 : 1 / 1.2, ev.clientX - r.left, ev.clientY - r.top);
}
const drag = { on: false, moved: false, sx: 0, sy: 0, v: null, suppress: false };
function pointerDown(ev) {
  if (ev.button !== 0) return;
  Object.assign(drag, { on: true, moved: false, sx: ev.clientX, sy: ev.clientY, v: { ...S.view } });
}
function pointerMove(ev) {
  if (!drag.on) return;
  const dx = ev.clientX - drag.sx, dy = ev.clientY - drag.sy;
  if (!drag.moved && Math.hypot(dx, dy) < 4) return;
  if (!drag.moved) { drag.moved = true; $("map").classList.add("panning"); $("map").setPointerCapture(ev.pointerId); }
  const k = drag.v.w / mapPx()[0];
  setView({ ...drag.v, x: drag.v.x - dx * k, y: drag.v.y - dy * k });
}
function pointerUp() {
  if (drag.on && drag.moved) drag.suppress = true; // the click that ends a drag adds no mark
  drag.on = false; $("map").classList.remove("panning");
}

// -- map: layers -------------------------------------------------------------------
/** Sectors with the same boundary (a letter and its quadrant name) get one label. */
function sectorGroups() {
  const groups = new Map();
  for (const s of S.scene.sectors) {
    const key = JSON.stringify(s.boundary.map((p) => p.map((c) => Math.round(c))));
    if (!groups.has(key)) groups.set(key, { boundary: s.boundary, labels: [] });
    groups.get(key).labels.push(s.label);
  }
  for (const g of groups.values()) {
    g.label = g.labels.filter((l, i) => !g.labels.some((o, j) => j !== i && o.includes(l) && o !== l))
      .filter((l, i, a) => a.indexOf(l) === i).join(" / ");
  }
  return [...groups.values()];
}
function centroid(poly) {
  let a = 0, cx = 0, cy = 0;
  for (let i = 0; i < poly.length; i++) {
    const [x0, y0] = poly[i], [x1, y1] = poly[(i + 1) % poly.length], c = x0 * y1 - x1 * y0;
    a += c; cx += (x0 + x1) * c; cy += (y0 + y1) * c;
  }
  if (Math.abs(a) < 1e-9) return poly[0];
  return [cx / (3 * a), cy / (3 * a)];
}
function drawScene() {
  const sc = S.scene, [w, h] = areaSize();
  LAYERS.forEach(layer);
  const g = clear("l-base");
  sv("rect", { x: 0, y: 0, width: w, height: h, fill: "#eef2e6", stroke: "#99a", "vector-effect": "non-scaling-stroke" }, g);
  sv("circle", { cx: X(sc.zone.center[0]), cy: Y(sc.zone.center[1]), r: sc.zone.radius_m, fill: "#ffffff88", stroke: "#4a7", "stroke-width": 2.5, "vector-effect": "non-scaling-stroke", class: "zone" }, g);
  const b = sc.base.position;
  const base = sv("rect", { fill: "#1f2d3d", class: "base", "data-sq": `${X(b[0])},${Y(b[1])},14` }, g);
  sv("title", {}, base).textContent = "base";
  for (const u of sc.uavs) sv("circle", { cx: X(u.position[0]), cy: Y(u.position[1]), "data-r": 4, fill: "#fff", stroke: "#333", "vector-effect": "non-scaling-stroke" }, g);
  const gs = clear("l-sectors"), gsl = clear("l-sector-labels"); // labels above the tracks
  for (const s of sectorGroups()) {
    const p = sv("polygon", { points: pts(s.boundary), fill: "none", stroke: "#8a8", "stroke-dasharray": "6 6", "vector-effect": "non-scaling-stroke", class: "sector" }, gs);
    sv("title", {}, p).textContent = `sector ${s.label}`;
    const c = centroid(s.boundary);
    const t = sv("text", { class: "sector-label", "data-fs": 13, fill: "#4d6b4d", "text-anchor": "middle", "dominant-baseline": "middle", "data-home": `${X(c[0])},${Y(c[1])}` }, gsl);
    t.textContent = s.label;
  }
  const go = clear("l-obst");
  for (const o of sc.obstacles) {
    const p = sv("polygon", { points: pts(o.footprint), fill: "#6e7781", stroke: "#333", "vector-effect": "non-scaling-stroke", class: "obstacle" }, go);
    sv("title", {}, p).textContent = `${o.label || o.id}: ${o.kind}, ${o.height_m} m`;
  }
  for (const z of sc.wind_zones) {
    const c = sv("circle", { cx: X(z.center[0]), cy: Y(z.center[1]), r: z.radius_m, fill: "#bf870033", stroke: "#bf8700", "vector-effect": "non-scaling-stroke", class: "wind" }, go);
    sv("title", {}, c).textContent = `wind zone ${z.id}`;
  }
  $("scene-name").textContent = `scene ${sc.name}`;
  fitZone();
}
/** Sector labels at their sectors' centroids, moved apart (then hidden) so none overlap. */
function placeSectorLabels() {
  const labels = [...document.querySelectorAll("#l-sector-labels .sector-label")];
  if (!labels.length || $("l-sectors").style.display === "none") return;
  const boxes = labels.map((t) => {
    const [x, y] = t.dataset.home.split(",").map(Number);
    t.setAttribute("x", x); t.setAttribute("y", y); t.removeAttribute("visibility");
    const bb = t.getBBox();
    return { t, x, y, w: bb.width + 4 * upp(), h: bb.height, hidden: false };
  });
  const hit = (a, b) => Math.abs(a.x - b.x) * 2 < a.w + b.w && Math.abs(a.y - b.y) * 2 < a.h + b.h;
  for (let it = 0; it < 30; it++) {
    let any = false;
    for (let i = 0; i < boxes.length; i++) for (let j = i + 1; j < boxes.length; j++) {
      const a = boxes[i], b = boxes[j]; if (!hit(a, b)) continue;
      any = true;
      const dy = (b.y - a.y) || 1, push = ((a.h + b.h) / 2 - Math.abs(b.y - a.y)) / 2 + 0.5;
      a.y -= Math.sign(dy) * push; b.y += Math.sign(dy) * push;
    }
    if (!any) break;
  }
  for (let i = 0; i < boxes.length; i++) for (let j = 0; j < i; j++)
    if (!boxes[j].hidden && hit(boxes[i], boxes[j])) boxes[i].hidden = true;
  for (const b of boxes) { b.t.setAttribute("x", b.x); b.t.setAttribute("y", b.y); if (b.hidden) b.t.setAttribute("visibility", "hidden"); }
}
function uavColor(uid) { const ids = Object.keys(S.scene.limits.roles || {}).sort(); const i = Math.max(0, ids.indexOf(uid)); return COLORS[i % COLORS.length]; }

function drawPlan(prop) {
  const prev = prop && prop.parent ? S.props[prop.parent] : null;
  const gp = clear("l-prev"), gc = clear("l-cover"), g = clear("l-plan"), gv = clear("l-viol");
  if (prev && prev.plan) for (const tr of Object.values(prev.plan.uavs))
    sv("polyline", { points: pts(tr.waypoints.map((w) => w.p)), fill: "none", stroke: "#888", "stroke-width": 1.5, "stroke-dasharray": "4 6", "vector-effect": "non-scaling-stroke", class: "prev-track" }, gp);
  const legend = $("legend"); legend.innerHTML = "";
  if (!prop || !prop.plan) { setDuration(0); return; }
  const ratio = (S.scene.limits.footprint_ratio || {});
  for (const [uid, tr] of Object.entries(prop.plan.uavs)) {
    const col = uavColor(uid), wps = tr.waypoints;
    // one group per UAV at low opacity: overlapping footprints do not darken into a blot
    const cover = sv("g", { opacity: 0.1, "data-uav": uid }, gc);
    for (let k = 0; k + 1 < wps.length; k++) {
      const a = wps[k], b = wps[k + 1];
      if (a.sensor !== "off") {
        const width = 2 * a.p[2] * (ratio[a.sensor] || 1);
        sv("line", { x1: X(a.p[0]), y1: Y(a.p[1]), x2: X(b.p[0]), y2: Y(b.p[1]), stroke: col, "stroke-width": width, "stroke-linecap": "round", class: "coverage" }, cover);
      }
    }
    const line = pts(wps.map((w) => w.p));
    sv("polyline", { points: line, fill: "none", stroke: "#fff", "stroke-width": 5, "stroke-linejoin": "round", "vector-effect": "non-scaling-stroke", class: "track-casing" }, g);
    sv("polyline", { points: line, fill: "none", stroke: col, "stroke-width": 2.5, "stroke-linejoin": "round", "vector-effect": "non-scaling-stroke", class: "track", "data-uav": uid }, g);
    for (let k = 0; k + 1 < wps.length; k++) if (wps[k].provisional)
      sv("line", { x1: X(wps[k].p[0]), y1: Y(wps[k].p[1]), x2: X(wps[k + 1].p[0]), y2: Y(wps[k + 1].p[1]), stroke: "#fff", "stroke-width": 2, "stroke-dasharray": "5 5", "vector-effect": "non-scaling-stroke" }, g);
    legend.appendChild(el("span", { style: `color:${col}` }, `\u25CF ${uid} ${tr.role || ""}`));
  }
  legend.appendChild(el("span", { class: "key" }, "dashed white: provisional \u00b7 grey dashed: previous plan \u00b7 \u2716 violation"));
  (prop.report.diagnostics || []).forEach((d, i) => {
    const ce = d.counterexample; if (!ce || !ce.positions) return;
    for (const [who, p] of Object.entries(ce.positions)) {
      const gx = sv("g", { class: "violation", "data-diag": i, "data-at": `${X(p[0])},${Y(p[1])},0,0` }, gv);
      sv("path", { d: "M-8,-8L8,8M-8,8L8,-8", stroke: "#fff", "stroke-width": 6 }, gx);
      sv("path", { d: "M-8,-8L8,8M-8,8L8,-8", stroke: "#cf222e", "stroke-width": 3.5 }, gx);
      sv("title", {}, gx).textContent = `${d.code} ${who} t=${ce.t_s} s: ${d.message}`;
      gx.addEventListener("click", (ev) => { ev.stopPropagation(); focusDiag(prop, i); });
    }
  });
  restyle();
  setDuration(prop.plan.duration_s);
}
function flightShown() { return S.flight && S.flight.id === S.current ? S.flight : null; }
function setDuration(d) {
  const s = $("time"), fl = flightShown();
  s.max = fl ? Math.max(d, S.flightEnd) : d;
  if (+s.value > +s.max) s.value = 0;
  setTime(+s.value);
}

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
  const fl = flightShown();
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
  S.t = t; $("time").value = t; $("time-label").textContent = `${t.toFixed(0)} s (${mmss(t)})`;
  const pos = positionsAt(t), g = clear("l-uavs"), gl = clear("l-links"), gt = clear("l-labels"), lim = S.scene.limits, roles = lim.roles || {};
  const relay = Object.keys(pos).find((u) => roles[u] === "relay");
  if (relay) {
    const r = pos[relay].p;
    for (const [u, v] of Object.entries(pos)) {
      if (u === relay || v.p[2] <= 0.5 || r[2] <= 0.5) continue;
      const d = Math.hypot(v.p[0] - r[0], v.p[1] - r[1], v.p[2] - r[2]);
      sv("line", { x1: X(r[0]), y1: Y(r[1]), x2: X(v.p[0]), y2: Y(v.p[1]), stroke: d <= lim.relay_link_m ? "#1a7f37" : "#cf222e", "stroke-width": 1.5, "stroke-dasharray": "2 4", "vector-effect": "non-scaling-stroke", class: "link" }, gl);
    }
    const b = S.scene.base.position;
    if (r[2] > 0.5) {
      const d = Math.hypot(b[0] - r[0], b[1] - r[1], r[2]);
      sv("line", { x1: X(r[0]), y1: Y(r[1]), x2: X(b[0]), y2: Y(b[1]), stroke: d <= lim.relay_base_m ? "#1a7f37" : "#cf222e", "stroke-width": 1.5, "stroke-dasharray": "8 4", "vector-effect": "non-scaling-stroke", class: "link" }, gl);
    }
  }
  const fl = flightShown(), prop = S.props[S.current];
  $("uavs-title").textContent = !prop ? "UAVs" : fl ? `UAVs: flight of ${fl.id} at ${mmss(t)}` : `UAVs: plan ${prop.id} (planned positions at ${mmss(t)})`;
  const tbody = $("uavs").querySelector("tbody"); tbody.innerHTML = "";
  const k = upp();
  for (const [u, v] of Object.entries(pos)) {
    const cx = X(v.p[0]), cy = Y(v.p[1]);
    const c = sv("circle", { cx, cy, "data-r": 7, r: 7 * k, fill: uavColor(u), stroke: "#fff", "stroke-width": 2, "vector-effect": "non-scaling-stroke", class: "uav-marker" }, g);
    sv("title", {}, c).textContent = `${u} ${v.p.map((x) => x.toFixed(0)).join(", ")}`;
    const tx = sv("text", { class: "uav-label", "data-fs": 12, "font-size": 12 * k, "stroke-width": 3 * k, fill: "#111", "data-at": `${cx},${cy},9,-8`, x: cx + 9 * k, y: cy - 8 * k }, gt);
    tx.textContent = u;
    const tr = el("tr"); [u, roles[u] || "", v.p[2].toFixed(0), v.sensor || "off", v.mode || ""].forEach((x) => tr.appendChild(el("td", {}, x)));
    tbody.appendChild(tr);
  }
  renderFlightState();
  if (fl && fl.events) liveMetrics(t);
}
function applyLayers() {
  document.querySelectorAll("[data-layer]").forEach((c) => {
    for (const id of c.dataset.layer.split(" ")) layer(id).style.display = c.checked ? "" : "none";
  });
  placeSectorLabels();
}

// -- marks on the map ----------------------------------------------------------
function mapPoint(ev) {
  const m = $("map"), p = m.createSVGPoint(); p.x = ev.clientX; p.y = ev.clientY;
  const q = p.matrixTransform(m.getScreenCTM().inverse());
  return [Math.round(q.x + S.scene.area.min[0]), Math.round(S.scene.area.max[1] - q.y)];
}
function onMapClick(ev) {
  if (drag.suppress) { drag.suppress = false; return; }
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
    const attrs = { fill: "#1f6feb22", stroke: "#1f6feb", "stroke-width": 2.5, "vector-effect": "non-scaling-stroke", class: "mark" };
    if (m.kind === "point") sv("circle", { ...attrs, cx: X(m.center[0]), cy: Y(m.center[1]), "data-r": 6, r: 6 * upp() }, g);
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
  if (d.counterexample && d.counterexample.t_s !== undefined && d.counterexample.t_s !== null) { setPlaying(false); setTime(+d.counterexample.t_s); }
  document.querySelectorAll(".violation").forEach((v) => v.setAttribute("opacity", v.dataset.diag == i ? 1 : 0.35));
}
function details(title, child, open) { const d = el("details"); if (open) d.open = true; d.appendChild(el("summary", {}, title)); d.appendChild(child); return d; }
function addMessage(cls, node) { const m = el("div", { class: `msg ${cls}` }); m.appendChild(node); $("messages").appendChild(m); m.scrollIntoView({ block: "end" }); return m; }
function textNode(t) { const d = el("div"); d.textContent = t; return d; }

/** Why the page does not offer confirmation for this proposal ("" when it does). */
function whyNotConfirmable(prop) {
  if (S.confirmed && S.confirmed !== prop.id) return `proposal ${S.confirmed} is already confirmed: a session confirms one plan`;
  if (prop.state !== "proposed") return `this proposal is ${prop.state}`;
  if (!prop.confirmable || prop.verdict !== "valid" || !prop.plan_hash)
    return prop.not_confirmable || `only a valid plan can be confirmed (verdict ${prop.verdict})`;
  return "";
}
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
  box.addEventListener("click", (ev) => { if (!["BUTTON", "INPUT"].includes(ev.target.tagName)) showProposal(prop.id); });
  return box;
}
function actions(prop) {
  const wrap = el("div");
  const why = whyNotConfirmable(prop);
  if (why) {
    const nc = el("div", { class: "not-confirmable", id: `noconfirm-${prop.id}` });
    nc.appendChild(el("b", {}, "Cannot be confirmed. ")); nc.appendChild(document.createTextNode(why));
    wrap.appendChild(nc);
  }
  const row = el("div", { class: "row actions" });
  if (!why) {
    const ok = el("button", { class: "confirm", id: `confirm-${prop.id}` }, "Confirm this plan");
    ok.addEventListener("click", () => confirmProp(prop));
    row.appendChild(ok);
  }
  const fb = el("input", { id: `feedback-${prop.id}`, placeholder: "feedback, e.g. avoid the north-west quadrant", "aria-label": `feedback on ${prop.id}` });
  const no = el("button", { id: `reject-${prop.id}`, class: "reject" }, "Reject with feedback");
  no.addEventListener("click", () => rejectProp(prop, fb.value));
  fb.addEventListener("keydown", (e) => { if (e.key === "Enter") rejectProp(prop, fb.value); });
  row.append(fb, no);
  wrap.appendChild(row);
  return wrap;
}
function showProposal(pid, force) {
  if (S.current === pid && !force) return;
  S.current = pid; const prop = S.props[pid];
  document.querySelectorAll(".msg.current").forEach((m) => m.classList.remove("current"));
  const node = $(`msg-${pid}`); if (node && node.parentElement) node.parentElement.classList.add("current");
  if (!flightShown()) { setPlaying(false, true); $("time").value = 0; }
  drawPlan(prop);
  const newest = S.order[S.order.length - 1];
  const owner = $("dash-owner");
  owner.textContent = `Proposal ${pid} \u00b7 ${prop.verdict} \u00b7 ${prop.state}` + (pid !== newest ? ` (newest is ${newest})` : "");
  owner.classList.toggle("stale", pid !== newest);
  const dl = $("task"); dl.innerHTML = "";
  const rows = [["proposal", pid], ["verdict", prop.verdict], ["mission", prop.report.mission || ""],
    ["duration", prop.plan ? `${prop.plan.duration_s.toFixed(0)} s` : "-"], ["segments", prop.report.stats ? prop.report.stats.segments : ""],
    ["plan", prop.plan_hash || "-"], ["program", prop.hashes.program || "-"], ["scene", prop.hashes.scene], ["kb", prop.hashes.kb]];
  for (const [k, v] of rows) { dl.appendChild(el("dt", {}, k)); dl.appendChild(el("dd", {}, v === undefined || v === null ? "" : String(v))); }
  renderFlightState();
}
function accept(prop) {
  const isNew = !S.props[prop.id];
  S.props[prop.id] = prop;
  if (isNew) S.order.push(prop.id);
  const old = $(`msg-${prop.id}`); const node = renderProposal(prop);
  if (old) old.replaceWith(node); else addMessage("sys", node);
  showProposal(prop.id, true); refreshAudit();
}
function rerenderAll() { for (const pid of S.order) { const old = $(`msg-${pid}`); if (old) old.replaceWith(renderProposal(S.props[pid])); } }

// -- planning indicator --------------------------------------------------------------
function setPlanningUi(on) {
  $("planning").hidden = !on;
  $("send").disabled = on;
  document.querySelectorAll("button.reject, button.confirm").forEach((b) => { b.disabled = on; });
}
function renderPlanning() {
  const P = S.planning; if (!P) return;
  const srv = P.server;
  const elapsed = srv ? srv.elapsed_s + (performance.now() - P.fetched) / 1000 : (performance.now() - P.t0) / 1000;
  $("planning-title").textContent = srv && srv.kind === "reject" ? `Re-planning ${srv.parent} with your feedback` : P.label;
  $("planning-elapsed").textContent = mmss(elapsed);
  if (srv) {
    $("planning-stage").textContent = `stage: ${srv.stage}` + (srv.detail ? ` \u2014 ${srv.detail}` : "") + ` (${mmss(srv.stage_elapsed_s + (performance.now() - P.fetched) / 1000)})`;
    const names = []; for (const s of srv.stages) if (!names.includes(s.stage)) names.push(s.stage);
    $("planning-steps").textContent = `started ${new Date(srv.started_at).toLocaleTimeString()} \u00b7 ` + names.join(" \u2192 ");
  }
  status(`planning ${mmss(elapsed)}` + (srv ? ` \u00b7 ${srv.stage}` : ""), false, "planning");
}
async function pollStatus() {
  try {
    const st = await api("GET", "/api/status");
    if (S.planning) { S.planning.server = st.planning; S.planning.fetched = performance.now(); renderPlanning(); }
    return st;
  } catch (e) { return null; }
}
async function planning(label, fn) {
  S.planning = { label, t0: performance.now(), server: null, fetched: performance.now() };
  $("planning-stage").textContent = "stage: sending the request"; $("planning-steps").textContent = "";
  setPlanningUi(true); renderPlanning();
  const poll = setInterval(pollStatus, 1000), tick = setInterval(renderPlanning, 250);
  pollStatus();
  try { await fn(); status("ready"); } catch (e) { status(e.message, true); addMessage("sys", textNode("error: " + e.message)); }
  finally { clearInterval(poll); clearInterval(tick); S.planning = null; setPlanningUi(false); }
}
/** A proposal planned when the page was (re)loaded: show it until it ends, then load it. */
async function watchServerPlanning(st) {
  if (!st || !st.planning) return;
  await planning("Planning (started before this page loaded)", async () => {
    for (;;) {
      await new Promise((r) => setTimeout(r, 1000));
      const s = await api("GET", "/api/status"); if (!s.planning) break;
    }
    const snap = await api("GET", "/api/session");
    for (const p of snap.proposals) accept(await api("GET", `/api/proposals/${p.id}`));
  });
}
async function busy(label, fn) {
  status(label + "\u2026"); document.body.style.cursor = "progress";
  try { await fn(); status("ready"); } catch (e) { status(e.message, true); addMessage("sys", textNode("error: " + e.message)); }
  finally { document.body.style.cursor = ""; }
}
function propose(ev) {
  ev.preventDefault();
  if (S.planning) return;
  const intent = $("intent").value.trim(); if (!intent) return;
  addMessage("op", textNode(intent + (S.marks.length ? ` [${S.marks.length} mark(s)]` : "")));
  planning("Planning your request", async () => {
    const prop = await api("POST", "/api/propose", { intent, marks: S.marks });
    $("intent").value = ""; S.marks = []; drawMarks(); accept(prop);
  });
}
function proposeAudio() {
  const f = $("audio").files[0]; if (!f || S.planning) return;
  const fd = new FormData(); fd.append("audio", f);
  planning("Transcribing and planning", async () => {
    const prop = await api("POST", "/api/propose/audio", fd, true);
    addMessage("op", textNode(`(audio) heard: ${prop.heard}`)); accept(prop);
  });
}
function rejectProp(prop, feedback) {
  if (S.planning) return;
  if (!feedback.trim()) { status("say what to change", true); return; }
  addMessage("op", textNode("reject " + prop.id + ": " + feedback));
  planning(`Re-planning ${prop.id} with your feedback`, async () => {
    const next = await api("POST", `/api/proposals/${prop.id}/reject`, { feedback });
    prop.state = "rejected"; accept(prop); accept(next);
  });
}
function confirmProp(prop) {
  busy("confirming", async () => {
    const c = await api("POST", `/api/proposals/${prop.id}/confirm`, { plan_hash: prop.plan_hash });
    prop.state = "confirmed"; S.confirmed = prop.id; accept(prop); rerenderAll();
    addMessage("sys", textNode(`confirmed ${prop.id}: plan ${c.hashes.plan}`));
    pollFlight();
  });
}

// -- flight playback -------------------------------------------------------------------
/** The flight as it truly is: simulating, failed, or playback playing/paused at t, done only at the end. */
function renderFlightState() {
  const box = $("flight"), owner = $("flight-owner"), show = $("show-flight"), fs = S.flightState;
  const controls = $("flight-controls");
  box.className = "";
  if (!fs) { box.textContent = "not confirmed"; owner.textContent = ""; controls.hidden = true; show.hidden = true; return; }
  const mine = fs.id === S.current;
  owner.textContent = mine ? `flight of ${fs.id} (the proposal shown)` : `flight of ${fs.id}, not of the proposal shown (${S.current}); the map shows ${S.current}'s plan`;
  show.hidden = mine; show.textContent = `show the flight of ${fs.id}`;
  $("metrics").hidden = !mine; $("alerts").hidden = !mine;
  controls.hidden = !(mine && S.flight);
  const aborted = fs.abort_s != null ? ` \u00b7 aborted at ${mmss(fs.abort_s)}` : "";
  if (fs.state === "failed") { box.textContent = `simulation failed: ${fs.error}`; box.className = "failed"; return; }
  if (fs.state !== "done" || !S.flight) { box.textContent = `simulating the flight\u2026 (playback starts when it is computed)${aborted}`; return; }
  if (!mine) { box.textContent = `flown: ${S.flight.metrics && S.flight.metrics.success ? "success" : "see its dashboard"}${aborted}`; return; }
  const end = S.flightEnd, at = `${mmss(S.t)} of ${mmss(end)}`;
  if (S.t >= end - 1e-6) { box.textContent = `playback done: the flight ended at ${mmss(end)}${aborted}`; box.className = "done"; }
  else if (S.playing) box.textContent = `playback: playing at ${at} (x${S.speed})${aborted}`;
  else { box.textContent = `playback: paused at ${at}${aborted}`; box.className = "paused"; }
  $("play").textContent = S.playing ? "pause" : S.t >= end - 1e-6 ? "replay" : "play";
}
async function pollFlight() {
  let f;
  try { f = await api("GET", "/api/flight"); } catch (e) { status(e.message, true); return; }
  S.flightState = f; renderFlightState();
  if (f.state === "simulating" || f.state === "starting") { setTimeout(pollFlight, 700); return; }
  if (f.state !== "done") return;
  S.flight = f; S.gen = f.generation;
  S.flightEnd = f.states.length ? f.states[f.states.length - 1].t_s : 0;
  if (S.current === f.id) { setDuration(S.flightEnd); setPlaying(true, true); }
  renderFlightState(); refreshAudit();
}
let lastFrame = null;
function tick(now) {
  if (!S.playing) { lastFrame = null; return; }
  if (lastFrame !== null) {
    const t = Math.min(S.flightEnd, S.t + ((now - lastFrame) / 1000) * S.speed);
    if (t >= S.flightEnd) S.playing = false;
    setTime(t);
  }
  lastFrame = now;
  if (S.playing) requestAnimationFrame(tick); else lastFrame = null;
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
/** Playback on or off; the server hears pause/resume of the confirmed flight (not `local`). */
function setPlaying(on, local) {
  const fl = flightShown();
  if (on && !fl) return;
  if (on === S.playing) { renderFlightState(); return; }
  if (on && S.t >= S.flightEnd - 1e-6) setTime(0);
  S.playing = on;
  if (fl && !local) api("POST", on ? "/api/flight/resume" : "/api/flight/pause", on ? undefined : { t_s: S.t }).then(refreshAudit).catch((e) => status(e.message, true));
  if (on) requestAnimationFrame(tick);
  renderFlightState();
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
  const map = $("map");
  map.addEventListener("click", onMapClick);
  map.addEventListener("dblclick", finishPolygon);
  map.addEventListener("wheel", wheel, { passive: false });
  map.addEventListener("pointerdown", pointerDown);
  map.addEventListener("pointermove", pointerMove);
  map.addEventListener("pointerup", pointerUp);
  map.addEventListener("pointercancel", pointerUp);
  $("zoom-in").addEventListener("click", () => zoomAt(1 / 1.5));
  $("zoom-out").addEventListener("click", () => zoomAt(1.5));
  $("zoom-fit").addEventListener("click", fitZone);
  $("zoom-area").addEventListener("click", fitArea);
  new ResizeObserver(resized).observe($("map-wrap"));
  document.querySelectorAll("[data-layer]").forEach((c) => c.addEventListener("change", applyLayers));
  document.querySelectorAll("[data-mark]").forEach((b) => b.addEventListener("click", () => {
    finishPolygon(); S.markMode = b.dataset.mark;
    document.querySelectorAll("[data-mark]").forEach((x) => x.classList.toggle("on", x === b));
    map.classList.toggle("marking", S.markMode !== "none");
  }));
  $("marks-clear").addEventListener("click", () => { S.marks = []; S.draft = null; drawMarks(); });
  $("play").addEventListener("click", () => setPlaying(!S.playing));
  $("speed").addEventListener("change", (e) => { S.speed = +e.target.value; renderFlightState(); });
  $("abort").addEventListener("click", abortFlight);
  $("show-flight").addEventListener("click", () => { if (S.flightState) { showProposal(S.flightState.id, true); if (S.flight) setDuration(S.flightEnd); } });
  const snap = await api("GET", "/api/session");
  S.confirmed = snap.confirmation ? snap.confirmation.id : null;
  for (const p of snap.proposals) accept(await api("GET", `/api/proposals/${p.id}`));
  if (snap.flight) pollFlight();
  status(S.token ? "ready" : "no token: open the URL the server printed", !S.token); refreshAudit();
  if (snap.planning) watchServerPlanning(await api("GET", "/api/status"));
}
main().catch((e) => status(e.message, true));
