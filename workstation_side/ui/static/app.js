// heeler's page: live view, target selection, e-stop. Plain JS, no build step, no network but its server.
//
// The server (workstation_side/ui/server.py) sends JSON text messages {type, robot, data} and binary
// image frames (workstation_side/ui/framing.py); this page acknowledges each frame once it has drawn
// it (credit-based flow), asks for the clock now and then (latency display), and POSTs commands.
// window.heeler exposes the counters that the browser tests and bench/ui.py read.
"use strict";

const HEADER_BYTES = 28;
const STREAM_NAMES = {1: "color", 2: "depth"};
const COLORS = {target: "#2ecc40", last: "#ffdc00", other: "#ff4136"};
const WINDOW_MS = 2000;

const $ = (id) => document.getElementById(id);

const heeler = window.heeler = {
  robots: [], robot: null, config: {}, connected: false, clockOffsetMs: 0, bestRttMs: Infinity,
  shown: {color: 0, depth: 0}, dropped: {color: 0, depth: 0}, badFrames: 0, messages: {},
  lastFrame: {color: null, depth: null}, lastShownAt: {color: null, depth: null}, imageSize: null, lastClick: null,
  commands: [],
  // The e-stop as the robot reports it: when the page sent one (server clock), when the robot's safety status
  // first said "engaged" after that, and how long that took.
  estop: {sentMs: null, confirmedMs: null, confirmMs: null, reported: null},
  state: {}, shownTimes: {color: [], depth: []}, latencies: [], serverLatencies: [],
  fps(stream) { return rate(this.shownTimes[stream]); },
};

let ws = null;
const pending = {color: null, depth: null};   // decoded, not yet drawn
const current = {color: null, depth: null};   // drawn last (kept to redraw the overlay)
let overlayDirty = false;
let lastTracked = null;                        // the target's box the last time it was TRACKING

// ---------------------------------------------------------------------------------- connection
function connect() {
  const url = (location.protocol === "https:" ? "wss://" : "ws://") + location.host + location.pathname.replace(/[^/]*$/, "") + "ws";
  ws = new WebSocket(url);
  ws.binaryType = "arraybuffer";
  ws.onopen = () => { heeler.connected = true; setDot("connection", true, "online"); };
  ws.onclose = () => {
    heeler.connected = false; setDot("connection", false, "offline");
    setTimeout(connect, 1000);
  };
  ws.onmessage = (ev) => (typeof ev.data === "string" ? onJson(JSON.parse(ev.data)) : onFrame(ev.data));
}

function send(obj) { if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(obj)); }

function watch() {
  const streams = ["color"];
  if ($("show-depth").checked) streams.push("depth");
  send({op: "watch", robot: heeler.robot, streams});
}

function ping() { send({op: "ping", t: Date.now()}); }

// ---------------------------------------------------------------------------------- messages
function onJson(msg) {
  heeler.messages[msg.type] = (heeler.messages[msg.type] || 0) + 1;
  if (msg.type === "hello") return onHello(msg);
  if (msg.type === "pong") return onPong(msg);
  if (msg.robot !== heeler.robot) return;      // a message from before a robot switch
  heeler.state[msg.type] = msg.data;
  const show = {alive: showAlive, status: showStatus, target: showTarget, detections: () => { overlayDirty = true; },
                scan: drawScan, odom: showOdom, stats: showStats}[msg.type];
  if (show) show(msg.data);
}

function onHello(msg) {
  heeler.robots = msg.robots;
  heeler.config = msg.config;
  const wanted = new URLSearchParams(location.search).get("robot");
  const sel = $("robot");
  sel.innerHTML = "";
  for (const ns of msg.robots) sel.add(new Option(ns, ns));
  heeler.robot = msg.robots.includes(heeler.robot) ? heeler.robot : (msg.robots.includes(wanted) ? wanted : msg.robots[0]);
  sel.value = heeler.robot;
  for (const id of ["estop", "release", "clear", "nearest", "resume"]) $(id).disabled = msg.config.read_only;
  watch();
  ping();
  showWaiting();
}

function onPong(msg) {
  const now = Date.now();
  const rtt = now - msg.t;
  if (rtt <= heeler.bestRttMs * 1.5 || rtt < 5) {   // the clock estimate from the quickest exchange
    heeler.bestRttMs = Math.min(heeler.bestRttMs, rtt);
    heeler.clockOffsetMs = msg.server_ms - (msg.t + rtt / 2);
  }
}

function serverNow() { return Date.now() + heeler.clockOffsetMs; }

// ---------------------------------------------------------------------------------- images
function onFrame(buf) {
  const dv = new DataView(buf);
  const stream = STREAM_NAMES[dv.getUint8(0)];
  if (!stream) { heeler.badFrames++; return; }
  const meta = {stream, frame: dv.getUint32(4, true), stampMs: dv.getFloat64(8, true),
                receivedMs: dv.getFloat64(16, true), scale: dv.getFloat32(24, true)};
  createImageBitmap(new Blob([new Uint8Array(buf, HEADER_BYTES)], {type: "image/jpeg"})).then((bitmap) => {
    if (pending[stream]) {                     // a newer frame came before the screen was drawn
      pending[stream].bitmap.close();
      heeler.dropped[stream]++;
      send({op: "ack", stream});
    }
    pending[stream] = {...meta, bitmap};
  }).catch(() => { heeler.badFrames++; send({op: "ack", stream}); });
}

function draw() {
  for (const stream of ["color", "depth"]) {
    const f = pending[stream];
    if (!f) continue;
    pending[stream] = null;
    if (current[stream]) current[stream].bitmap.close();
    current[stream] = f;
    if (stream === "color") drawColor(); else drawDepth(f);
    const now = Date.now();
    heeler.shown[stream]++;
    const first = heeler.lastShownAt[stream] === null;
    heeler.lastFrame[stream] = {frame: f.frame, stampMs: f.stampMs};
    heeler.lastShownAt[stream] = now;
    if (first) showWaiting();
    trim(heeler.shownTimes[stream], now).push(now);
    if (stream === "color") {
      trim(heeler.latencies, now).push([now, serverNow() - f.stampMs]);
      trim(heeler.serverLatencies, now).push([now, serverNow() - f.receivedMs]);
    }
    send({op: "ack", stream});
  }
  if (overlayDirty && current.color) drawColor();
  requestAnimationFrame(draw);
}

function drawColor() {
  overlayDirty = false;
  const f = current.color;
  const canvas = $("color");
  const w = Math.round(f.bitmap.width / f.scale), h = Math.round(f.bitmap.height / f.scale);
  if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
  heeler.imageSize = {width: w, height: h};
  const ctx = canvas.getContext("2d");
  ctx.drawImage(f.bitmap, 0, 0, w, h);
  drawOverlay(ctx, f);
}

function drawDepth(f) {
  const canvas = $("depth");
  if (canvas.width !== f.bitmap.width || canvas.height !== f.bitmap.height) {
    canvas.width = f.bitmap.width; canvas.height = f.bitmap.height;
  }
  canvas.getContext("2d").drawImage(f.bitmap, 0, 0);
}

// Boxes: the identifier's people (green target, red others) when its verdict is fresh, else the
// detections; the last tracked box in yellow while the target is not tracked (paper Figs. 2, 15).
function drawOverlay(ctx, frame) {
  const stale = (heeler.config.stale_s || 3) * 1000;
  const t = heeler.state.target, d = heeler.state.detections;
  const fresh = (x) => x && Math.abs(frame.stampMs - x.stamp_ms) < stale;
  ctx.lineWidth = Math.max(2, ctx.canvas.width / 320);
  ctx.font = `${Math.round(ctx.canvas.width / 45)}px system-ui, sans-serif`;
  let age = null;
  if (fresh(t) && t.people.length) {
    for (const p of t.people) if (p.box) box(ctx, p.box, p.is_target ? COLORS.target : COLORS.other, label(p.track_id, p.score));
    age = frame.stampMs - t.stamp_ms;
  } else if (fresh(d)) {
    for (const b of d.boxes) if (b.box) box(ctx, b.box, COLORS.other, label(b.track_id, b.score));
    age = frame.stampMs - d.stamp_ms;
  }
  if (fresh(t) && t.state === "TRACKING" && t.box) box(ctx, t.box, COLORS.target, `target #${t.track_id}`);
  else if (fresh(t) && t.state === "LOST" && t.box) box(ctx, t.box, COLORS.last, `last #${t.track_id}`, [8, 6]);
  else if (lastTracked) box(ctx, lastTracked.box, COLORS.last, `last #${lastTracked.track_id}`, [8, 6]);
  $("overlay-age").textContent = age === null ? "" : `· boxes ${Math.round(age)} ms older than the image`;
  if (heeler.lastClick && Date.now() - heeler.lastClick.at < 1500) {
    const {u, v} = heeler.lastClick;
    ctx.strokeStyle = "#fff"; ctx.beginPath();
    ctx.moveTo(u - 12, v); ctx.lineTo(u + 12, v); ctx.moveTo(u, v - 12); ctx.lineTo(u, v + 12); ctx.stroke();
    overlayDirty = true;
  }
}

function label(trackId, score) {
  return (trackId === null || trackId < 0 ? "" : `#${trackId} `) + (score === null ? "" : score.toFixed(2));
}

function box(ctx, [u0, v0, u1, v1], color, text, dash = []) {
  ctx.setLineDash(dash);
  ctx.strokeStyle = color;
  ctx.strokeRect(u0, v0, u1 - u0, v1 - v0);
  ctx.setLineDash([]);
  if (text) {
    const pad = 3, th = parseInt(ctx.font, 10) + 2 * pad;
    ctx.fillStyle = color;
    ctx.fillRect(u0, Math.max(0, v0 - th), ctx.measureText(text).width + 2 * pad, th);
    ctx.fillStyle = "#000";
    ctx.fillText(text, u0 + pad, Math.max(0, v0 - th) + th - pad - 2);
  }
}

// A click on the color view selects the person there: the pixel in camera coordinates, whatever
// size the canvas is displayed at.
function onColorClick(ev) {
  const canvas = $("color");
  const rect = canvas.getBoundingClientRect();
  const u = Math.round((ev.clientX - rect.left) * canvas.width / rect.width);
  const v = Math.round((ev.clientY - rect.top) * canvas.height / rect.height);
  heeler.lastClick = {u, v, at: Date.now()};
  overlayDirty = true;
  command("select", {mode: "pixel", u, v});
}

// ---------------------------------------------------------------------------------- panels
function showAlive(a) {
  setDot("alive-robot", a.robot);
  setDot("alive-workstation", a.workstation);
}

function setDot(id, on, text) {
  const el = $(id);
  el.classList.toggle("on", !!on);
  el.classList.toggle("off", !on);
  if (text) el.textContent = text;
}

function fmt(x, digits = 2, unit = "") { return x === null || x === undefined ? "—" : x.toFixed(digits) + unit; }

function showTarget(t) {
  if (t.state === "TRACKING" && t.box) lastTracked = {box: t.box, track_id: t.track_id};
  if (t.state === "WAITING") lastTracked = null;
  const st = $("target-state");
  st.textContent = t.state;
  st.className = "state " + t.state;
  $("target-track").textContent = t.track_id >= 0 ? `#${t.track_id}` : "none";
  $("target-confidence").textContent = fmt(t.confidence);
  $("target-distance").textContent = fmt(t.distance_m, 2, " m");
  $("target-angle").textContent = fmt(t.angle_deg, 1, "°");
  $("target-frame").textContent = t.frame;
  const rows = t.people.map((p) => `<tr class="${p.is_target ? "is-target" : ""}" data-track="${p.track_id}">` +
    `<td>#${p.track_id}${p.is_target ? " ◀" : ""}</td><td>${fmt(p.score)}</td><td>${fmt(p.color)}</td>` +
    `<td>${fmt(p.height)}</td><td>${fmt(p.location)}</td><td>${fmt(p.iou)}</td>` +
    `<td>${fmt(p.distance_m)}</td><td>${fmt(p.height_m)}</td></tr>`);
  $("people").tBodies[0].innerHTML = rows.join("");
  overlayDirty = true;
}

function showStatus(statuses) {
  const now = serverNow();
  const stale = (heeler.config.stale_s || 3) * 1000;
  const names = Object.keys(statuses).sort();
  $("status").tBodies[0].innerHTML = names.map((name) => {
    const s = statuses[name];
    const old = now - s.received_ms > stale;
    const lvl = ["OK", "WARN", "ERROR", "STALE"][s.level] || s.level;
    const values = Object.entries(s.values).map(([k, v]) => `<tr><td>${esc(k)}</td><td>${esc(v)}</td></tr>`).join("");
    return `<tr class="${old ? "stale" : ""}" data-name="${esc(name)}"><td><details><summary>${esc(name)}</summary>` +
      `<table>${values}</table></details></td><td class="lvl lvl${s.level}">${old ? "STALE" : lvl}</td>` +
      `<td>${esc(s.message)}</td></tr>`;
  }).join("");
  showStateBar(statuses, now, stale);
  const safety = statuses["robot/safety"];
  const estop = safety ? safety.values.estop : null;
  confirmEstop(safety);
  const el = $("safety-estop");
  el.textContent = estop ? `e-stop ${estop}` : "—";
  el.className = "state " + (estop || "");
  const banner = $("estop-banner");
  banner.hidden = estop !== "engaged";
  if (estop === "engaged") banner.textContent = `E-STOP ENGAGED by ${safety.values.estop_source || "?"} — Release to drive again`;
}

// The top of the page: what the follow controller does, and beside it what the robot's own safety layer
// stops or limits right now (a robot held by its LiDAR stop zone says so here, whatever control asks for).
function showStateBar(statuses, now, stale) {
  const pill = (id, textId, s, text) => {
    const el = $(id);
    el.className = "pill " + (s ? `lvl${s.level}` : "") + (s && now - s.received_ms > stale ? " stale" : "");
    $(textId).textContent = text;
  };
  const c = statuses["control"];
  pill("control-state", "control-text", c, c ? c.message : "no report (is the workstation's control running?)");
  const s = statuses["robot/safety"];
  let text = "no report from the robot";
  if (s) {
    const v = s.values;
    text = v.stop_reason ? `stopped: ${v.stop_reason}` : v.limits ? `limited: ${v.limits}` : "clear: nothing stops or limits it";
  }
  pill("safety-limits", "limits-text", s, text);
}

// E-STOP: sent by the button or Esc; confirmed only when the robot's own safety status says "engaged".
function engageEstop() {
  const e = heeler.estop;
  e.sentMs = serverNow(); e.confirmedMs = null; e.confirmMs = null;
  showEstop();
  command("estop", {engage: true});
}

function confirmEstop(safety) {
  const e = heeler.estop;
  e.reported = safety ? {estop: safety.values.estop, source: safety.values.estop_source, atMs: safety.received_ms} : null;
  if (e.sentMs !== null && e.confirmedMs === null && e.reported && e.reported.estop === "engaged" &&
      e.reported.atMs >= e.sentMs) {
    e.confirmedMs = e.reported.atMs;
    e.confirmMs = Math.max(0, e.confirmedMs - e.sentMs);
  }
  showEstop();
}

function showEstop() {
  const e = heeler.estop, el = $("estop-confirm");
  const waitS = heeler.config.stale_s || 3;
  let text = "robot's e-stop: no report yet", cls = "confirm";
  const r = e.reported;
  if (e.sentMs !== null && e.confirmedMs === null) {
    const waited = (serverNow() - e.sentMs) / 1000;
    [text, cls] = waited > waitS ? [`NOT confirmed by the robot after ${waited.toFixed(0)} s`, "confirm error"]
      : ["sent: waiting for the robot to confirm…", "confirm pending"];
  } else if (r && r.estop === "engaged") {
    text = e.confirmMs !== null && e.sentMs !== null ? `ENGAGED: the robot confirmed in ${Math.round(e.confirmMs)} ms`
      : `ENGAGED by ${r.source || "?"} (the robot's report)`;
    cls = "confirm engaged";
  } else if (r && r.estop) {
    text = `robot's e-stop: ${r.estop}`;
  }
  el.textContent = text;
  el.className = cls;
}

// "Waiting for frames from ROBOT" over a pane until its first frame, and again when frames stop coming.
function showWaiting() {
  const now = Date.now(), stale = (heeler.config.stale_s || 3) * 1000, robot = heeler.robot || "the robot";
  for (const stream of ["color", "depth"]) {
    const last = heeler.lastShownAt[stream];
    let text = null;
    if (stream === "depth" && !$("show-depth").checked) text = "depth view off";
    else if (stream === "depth" && heeler.config.depth_fps === 0) text = "depth view off ([ui] depth_fps = 0)";
    else if (last === null) text = `Waiting for frames from ${robot}`;
    else if (now - last > stale) text = `No frames from ${robot} for ${Math.round((now - last) / 1000)} s`;
    const el = $(`${stream}-waiting`);
    el.hidden = text === null;
    if (text !== null) el.textContent = text;
  }
}

function esc(s) {
  return String(s).replace(/[&<>"']/g, (c) => ({"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;"})[c]);
}

function showOdom(o) {
  $("odom").textContent = `· odom x ${fmt(o.x)} y ${fmt(o.y)} m, ${fmt(o.yaw_deg, 0)}°, ${fmt(o.vx)} m/s`;
}

function showStats(s) {
  const short = (topic) => topic.replace(/^camera\/(\w+)\/image_raw\/.*$/, "$1");   // camera/color/... → color
  $("streams").tBodies[0].innerHTML = s.streams.map((r) => `<tr title="${esc(r.topic)}"><td>${esc(short(r.topic))}</td>` +
    `<td>${r.fps.toFixed(1)}</td>` +
    `<td>${r.kbytes_per_s.toFixed(0)}</td><td>${fmt(r.latency_p50_ms, 1, " ms")}</td>` +
    `<td>${fmt(r.latency_p99_ms, 1, " ms")}</td><td>${r.skipped}</td></tr>`).join("");
  refreshRates();
}

function refreshRates() {
  const now = Date.now();
  $("fps-color").textContent = `${heeler.fps("color").toFixed(1)} fps (${heeler.dropped.color} dropped in the page)`;
  $("fps-depth").textContent = `${heeler.fps("depth").toFixed(1)} fps`;
  $("latency-shown").textContent = fmt(median(trim(heeler.latencies, now).map((x) => x[1])), 0, " ms p50");
  $("latency-server").textContent = fmt(median(trim(heeler.serverLatencies, now).map((x) => x[1])), 0, " ms p50");
}

// The LiDAR scan from above: the robot at the centre, forward up, left to the left.
function drawScan(scan) {
  const canvas = $("scan");
  const ctx = canvas.getContext("2d");
  const W = canvas.width, H = canvas.height, cx = W / 2, cy = H / 2;
  const viewM = Math.min(scan.range_max || 8, 8);
  const k = (Math.min(W, H) / 2 - 4) / viewM;
  const yaw = (heeler.config.lidar_yaw_deg || 0) * Math.PI / 180;   // the scan's 0° in the base frame
  ctx.fillStyle = "#000"; ctx.fillRect(0, 0, W, H);
  ctx.strokeStyle = "#333"; ctx.lineWidth = 1;
  for (let r = 1; r <= viewM; r++) { ctx.beginPath(); ctx.arc(cx, cy, r * k, 0, 2 * Math.PI); ctx.stroke(); }
  ctx.fillStyle = "#4aa3ff";
  scan.ranges.forEach((r, i) => {
    if (r === null || r > viewM) return;
    const a = scan.angle_min + i * scan.angle_increment + yaw;
    ctx.fillRect(cx - r * Math.sin(a) * k - 1, cy - r * Math.cos(a) * k - 1, 2.5, 2.5);
  });
  const t = heeler.state.target;
  if (t && t.state === "TRACKING" && t.distance_m !== null && t.angle_deg !== null) {
    const a = t.angle_deg * Math.PI / 180;
    ctx.fillStyle = COLORS.target;
    ctx.beginPath(); ctx.arc(cx - t.distance_m * Math.sin(a) * k, cy - t.distance_m * Math.cos(a) * k, 6, 0, 2 * Math.PI); ctx.fill();
  }
  ctx.fillStyle = "#ddd";
  ctx.beginPath(); ctx.moveTo(cx, cy - 12); ctx.lineTo(cx - 7, cy + 7); ctx.lineTo(cx + 7, cy + 7); ctx.closePath(); ctx.fill();
}

// ---------------------------------------------------------------------------------- commands
async function command(name, body) {
  const entry = {name, body, at: Date.now(), ok: null};
  heeler.commands.push(entry);
  try {
    const r = await fetch(`api/robots/${encodeURIComponent(heeler.robot).replace(/%2F/g, "/")}/${name}`,
      {method: "POST", headers: {"Content-Type": "application/json"}, body: JSON.stringify(body)});
    const text = await r.text();
    entry.ok = r.ok;
    toast(r.ok ? `${name} → ${JSON.parse(text).published}` : `${name} refused: ${text}`, !r.ok);
  } catch (e) {
    entry.ok = false;
    toast(`${name} failed: ${e}`, true);
  }
}

let toastTimer = null;
function toast(text, error) {
  const el = $("toast");
  el.textContent = text; el.hidden = false; el.classList.toggle("error", !!error);
  clearTimeout(toastTimer);
  toastTimer = setTimeout(() => { el.hidden = true; }, 2500);
}

// ---------------------------------------------------------------------------------- helpers
function trim(list, now) {
  while (list.length && (Array.isArray(list[0]) ? list[0][0] : list[0]) < now - WINDOW_MS) list.shift();
  return list;
}

function rate(times) { return trim(times, Date.now()).length / (WINDOW_MS / 1000); }

function median(xs) {
  if (!xs.length) return null;
  const s = [...xs].sort((a, b) => a - b);
  return s[Math.floor(s.length / 2)];
}

// ---------------------------------------------------------------------------------- start
$("color").addEventListener("click", onColorClick);
$("estop").addEventListener("click", engageEstop);
document.addEventListener("keydown", (ev) => {       // Esc engages the e-stop wherever the focus is
  if (ev.key === "Escape" && !heeler.config.read_only) { ev.preventDefault(); engageEstop(); }
});
$("release").addEventListener("click", () => command("estop", {engage: false}));
$("clear").addEventListener("click", () => { lastTracked = null; command("select", {mode: "clear"}); });
$("nearest").addEventListener("click", () => command("select", {mode: "nearest"}));
$("resume").addEventListener("click", () => command("resume", {}));
$("robot").addEventListener("change", (ev) => {
  heeler.robot = ev.target.value;
  heeler.state = {};
  lastTracked = null;
  for (const id of ["people", "streams", "status"]) $(id).tBodies[0].innerHTML = "";
  $("target-state").textContent = "—";
  $("safety-estop").textContent = "—";
  $("estop-banner").hidden = true;
  heeler.lastShownAt = {color: null, depth: null};
  heeler.estop = {sentMs: null, confirmedMs: null, confirmMs: null, reported: null};
  showWaiting(); showEstop();
  history.replaceState(null, "", `?robot=${encodeURIComponent(heeler.robot)}`);
  watch();
});
$("show-depth").addEventListener("change", () => { heeler.lastShownAt.depth = null; watch(); showWaiting(); });
setInterval(ping, 2000);
setInterval(refreshRates, 500);
setInterval(() => { showWaiting(); showEstop(); }, 250);
requestAnimationFrame(draw);
connect();
