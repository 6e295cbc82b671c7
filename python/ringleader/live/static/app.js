// The ringleader page: a live swarm (ringleader swarm --live) or a finished run (ringleader view).
// Plain DOM and SVG, no library, nothing fetched but this page's own files and its WebSocket.
// The page's contract for tests (docs/live.md): every robot drawn is an element with
// data-robot="ID" and data-status (and data-x, data-y: its position, scenario units); every
// control has data-action (and data-robot where it acts on one robot); the mission time is the
// text of #mission-time. A unicycle (a frame's robot row with theta after its incarnation) is
// drawn at its axle centre with a heading triangle, and carries data-theta (rad).
"use strict";

const $ = (s) => document.querySelector(s);
const SVGNS = "http://www.w3.org/2000/svg";
const TRAIL = 120;            // points of a live trail (6 s at 20 Hz)
const SERIES_MAX = 4000;      // points kept per chart
const PANELS_MS = 200;       // the charts and the link matrix are redrawn at most this often
let lastPanels = 0;
const STEER = ["kill", "freeze", "unfreeze", "stop", "resume", "restart"];

let hello = null;
let ws = null;
let reqId = 0;
let addMode = false;
let lastFrame = null;
const robots = new Map();     // id -> {g, circle, text, trail, copy, pts, row, status}
const selected = new Set();
const view = { cx: 0, cy: 0, half: 10, init: false };
const series = { error: [], delivery: [] };
const replay = { playing: false, t: 0, waiting: false, last: 0, dragging: false };

function el(tag, attrs, parent) {
  const e = document.createElementNS(SVGNS, tag);
  for (const k in attrs) e.setAttribute(k, attrs[k]);
  if (parent) parent.appendChild(e);
  return e;
}

function fmt(v, d) { return v === null || v === undefined ? "-" : Number(v).toFixed(d); }

function say(text, ok) {
  const m = $("#message");
  m.textContent = text;
  m.dataset.ok = ok === undefined ? "" : String(ok);
}

// -- connection -----------------------------------------------------------------------------
function connect() {
  const proto = location.protocol === "https:" ? "wss" : "ws";
  ws = new WebSocket(`${proto}://${location.host}/ws`);
  ws.onmessage = (ev) => {
    const m = JSON.parse(ev.data);
    if (m.type === "hello") onHello(m);
    else if (m.type === "frame") onFrame(m);
    else if (m.type === "links") onLinks(m);
    else if (m.type === "reply") onReply(m);
  };
  ws.onclose = () => {
    $("#mode").textContent = hello && hello.mode === "live" ? "the run has ended (page closed)"
      : "disconnected";
  };
}

function send(obj) {
  if (!ws || ws.readyState !== WebSocket.OPEN) { say("not connected", false); return; }
  obj.type = obj.type || "action";
  obj.req = ++reqId;
  ws.send(JSON.stringify(obj));
}

function onReply(m) {
  if (m.ok) say(m.message || "done", true);
  else say("refused: " + m.message, false);
}

// -- the fixed scene --------------------------------------------------------------------------
function onHello(h) {
  hello = h;
  document.title = `ringleader: ${h.name}`;
  $("#name").textContent = h.name;
  $("#t-end").textContent = fmt(h.t_end, 1);
  $("#speed-set").textContent = h.speed_set === null ? "-" : String(h.speed_set);
  $("#mode").textContent = h.mode === "live" ? "live" : "replay";
  document.body.dataset.mode = h.mode;
  const g = $("#obstacles");
  g.textContent = "";
  for (const o of h.obstacles) {  // a rectangle, or a polygon with its turned ellipse
    const [hx, hy] = o.half_size;
    const [cx, cy] = o.ellipse_center || o.center;
    const turn = { transform: `rotate(${-(o.angle || 0) * 180 / Math.PI} ${cx} ${-cy})` };
    if (o.polygon) {
      el("polygon", { class: "obstacle", points: o.polygon.map(([x, y]) => `${x},${-y}`)
        .join(" ") }, g);
    } else {
      el("rect", { class: "obstacle", x: o.center[0] - hx, y: -(o.center[1] + hy),
                   width: 2 * hx, height: 2 * hy }, g);
    }
    el("ellipse", { class: "ellipse", cx: cx, cy: -cy, rx: o.ellipse[0], ry: o.ellipse[1],
                    ...turn }, g);
    if (o.active) el("ellipse", { class: "active-region", cx: cx, cy: -cy, rx: o.active[0],
                                  ry: o.active[1], ...turn }, g);
  }
  if (h.mode === "replay") {
    $("#steer").hidden = true;
    $("#replay").hidden = false;
    const tl = $("#timeline");
    tl.max = String(h.t_end);
    const marks = $("#marks");
    marks.textContent = "";
    for (const e of h.events || []) {
      const d = document.createElement("div");
      d.className = "event-mark";
      d.style.left = `${100 * e.t / Math.max(h.t_end, 1e-9)}%`;
      d.title = `t = ${fmt(e.t, 2)}: ${e.action}${e.robot ? " robot " + e.robot : ""}`
        + (e.source ? ` (${e.source})` : "");
      d.dataset.event = e.action;
      marks.appendChild(d);
    }
    series.error = h.series ? h.series.error : [];
    series.delivery = h.series ? h.series.delivery || [] : [];
    requestAt(0);
  }
}

// -- frames -------------------------------------------------------------------------------------
function robotOf(id) {
  let r = robots.get(id);
  if (r) return r;
  const trail = el("polyline", { class: "trail", stroke: color(id), points: "" }, $("#trails"));
  const g = el("g", { class: "robot", "data-robot": id, "data-status": "joining" }, $("#robots"));
  const circle = el("circle", { r: 0.3, cx: 0, cy: 0 }, g);
  const heading = el("path", { class: "heading", d: "" }, g);  // (unicycles: where it points)
  const text = el("text", { x: 0, y: 0 }, g);
  text.textContent = String(id);
  const copy = el("path", { class: "copy", d: "", "data-copy": id }, $("#copies"));
  circle.addEventListener("click", (ev) => {
    if (addMode) return;
    ev.stopPropagation();
    if (selected.has(id)) selected.delete(id); else selected.add(id);
    g.classList.toggle("selected", selected.has(id));
    r.row.classList.toggle("selected", selected.has(id));
  });
  const row = document.createElement("tr");
  row.dataset.robot = id;
  const buttons = hello && hello.mode === "live"
    ? STEER.map((a) => `<button data-action="${a}" data-robot="${id}">${a}</button>`).join("")
    : "";
  row.innerHTML = `<td>${id}</td><td class="status"></td><td>${buttons}</td>`;
  const tbody = $("#robot-table tbody");
  const after = [...tbody.children].find((tr) => Number(tr.dataset.robot) > id);
  tbody.insertBefore(row, after || null);
  r = { g, circle, heading, text, trail, copy, pts: [], row, status: "", rad: 0, th: null };
  robots.set(id, r);
  return r;
}

function color(id) {
  const c = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
             "#7f7f7f", "#bcbd22", "#17becf"];
  return c[(id - 1) % 10];
}

function fitView(f) {
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (const [, x, y, , , st] of f.robots) {
    if (st === "gone") continue;
    x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
  }
  if (f.leader) {
    const [x, y] = f.leader;
    x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
  }
  if (!isFinite(x0)) return;
  const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
  const half = Math.max(5, 0.6 * Math.max(x1 - x0, y1 - y0) + 2);
  if (!view.init || hello.mode === "replay") {
    view.cx = cx; view.cy = cy; view.half = half; view.init = true;
  } else {
    const k = 0.15;
    view.cx += k * (cx - view.cx); view.cy += k * (cy - view.cy);
    view.half += k * (half - view.half);
  }
  const h = view.half;
  $("#map").setAttribute("viewBox", `${view.cx - h} ${-view.cy - h} ${2 * h} ${2 * h}`);
}

function onFrame(f) {
  lastFrame = f;
  window.ringleaderFrames = (window.ringleaderFrames || 0) + 1;  // (read by bench_live.py)
  if (!hello) return;
  $("#mission-time").textContent = f.t === null ? "-" : f.t.toFixed(2);
  $("#speed").textContent = f.speed === null || f.speed === undefined ? "-" : "x" + fmt(f.speed, 2);
  $("#error").textContent = f.error === null ? "-" : (100 * f.error).toFixed(1) + " %";
  $("#delivery").textContent = f.delivery === null || f.delivery === undefined ? "-"
    : (100 * f.delivery).toFixed(1) + " %";
  fitView(f);
  const rad = view.half / 45;
  const seen = new Set();
  for (const [id, x, y, lx, ly, st, , th] of f.robots) {
    const r = robotOf(id);
    seen.add(id);
    r.g.setAttribute("data-status", st);
    r.g.setAttribute("data-x", x);
    r.g.setAttribute("data-y", y);
    r.g.setAttribute("transform", `translate(${x} ${-y})`);
    if (Math.abs(r.rad - rad) > 0.02 * rad) {  // (a size change restyles: only when it shows)
      r.rad = rad;
      r.circle.setAttribute("r", rad);
      r.text.setAttribute("y", -1.4 * rad);
      r.text.style.fontSize = `${1.6 * rad}px`;
      r.th = null;  // (the heading's size too)
    }
    const uni = th !== undefined && th !== null;
    if (uni !== (r.th !== null) || (uni && th !== r.th)) {
      if (uni) {  // a triangle from the rim ahead of the axle centre, turned to theta
        r.g.setAttribute("data-theta", th);
        r.heading.setAttribute("d", `M${2 * rad},0L${0.7 * rad},${-0.7 * rad}`
          + `L${0.7 * rad},${0.7 * rad}Z`);
        r.heading.setAttribute("transform", `rotate(${-th * 180 / Math.PI})`);
      } else {
        r.g.removeAttribute("data-theta");
        r.heading.setAttribute("d", "");
      }
      r.th = uni ? th : null;
    }
    if (r.status !== st) { r.row.querySelector(".status").textContent = st; r.status = st; }
    if (hello.mode === "live") {
      const last = r.pts[r.pts.length - 1];
      if (st !== "gone" && (!last || last[0] !== x || last[1] !== y)) {
        r.pts.push([x, y]);
        if (r.pts.length > TRAIL) r.pts.shift();
      }
    } else {
      r.pts = (f.trails && f.trails[id]) || [];
    }
    r.trail.setAttribute("points", r.pts.map((p) => `${p[0]},${-p[1]}`).join(" "));
    const s = 0.6 * rad;
    r.copy.setAttribute("d", lx === null || st === "gone" || st === "hung" ? ""
      : `M${lx - s},${-ly}H${lx + s}M${lx},${-ly - s}V${-ly + s}`);
  }
  for (const [id, r] of robots) {
    if (!seen.has(id)) {   // not in this frame (a replay moved before its start): not drawn
      r.g.setAttribute("data-status", "gone");
      r.g.setAttribute("visibility", "hidden");
      r.trail.setAttribute("points", "");
      r.copy.setAttribute("d", "");
    } else {
      r.g.removeAttribute("visibility");
    }
  }
  const lg = $("#leader");
  lg.textContent = "";
  if (f.leader) {
    const [x, y] = f.leader, s = rad;
    el("path", { class: "lead", d: `M${x - s},${-y - s}L${x + s},${-y + s}M${x - s},${-y + s}`
                 + `L${x + s},${-y - s}` }, lg);
  }
  if (hello.mode === "live") {
    addOptions(f.add_ids || []);
    if (f.t !== null) {
      push(series.error, [f.t, f.error]);
      push(series.delivery, [f.t, f.delivery]);
    }
  } else {
    replay.waiting = false;
    if (!replay.dragging) $("#timeline").value = String(f.t);
    replay.t = f.t;
  }
  const now = performance.now();
  if (now - lastPanels >= PANELS_MS || hello.mode === "replay") {  // the charts and the matrix
    lastPanels = now;                                                // at 5 Hz: they move slowly
    drawChart($("#chart-error"), series.error, f.t, null);
    drawChart($("#chart-delivery"), series.delivery, f.t, 1);
    drawLinks(f);
  }
}

function push(arr, p) {
  if (arr.length && p[0] < arr[arr.length - 1][0]) return;
  arr.push(p);
  if (arr.length > SERIES_MAX) arr.splice(0, arr.length - SERIES_MAX);
}

function addOptions(ids) {
  const sel = $("#add-id");
  const want = ids.join(",");
  if (sel.dataset.ids === want) return;
  sel.dataset.ids = want;
  sel.innerHTML = ids.map((i) => `<option value="${i}">${i}</option>`).join("")
    || "<option value=\"\">(no free id)</option>";
}

function drawChart(cv, data, tNow, yMax) {
  const c = cv.getContext("2d"), W = cv.width, H = cv.height;
  c.clearRect(0, 0, W, H);
  const tEnd = hello.t_end || 1;
  let ym = yMax;
  if (ym === null) {
    ym = 0.1;
    for (const [, v] of data) if (v !== null && v > ym) ym = v;
    ym = Math.min(ym, 2);
  }
  c.strokeStyle = "#ddd"; c.beginPath(); c.moveTo(0, H - 1); c.lineTo(W, H - 1); c.stroke();
  c.strokeStyle = "#2a7ab8"; c.beginPath();
  let pen = false;
  for (const [t, v] of data) {
    if (v === null) { pen = false; continue; }
    const x = W * t / tEnd, y = H - 2 - (H - 4) * Math.min(v, ym) / ym;
    if (pen) c.lineTo(x, y); else c.moveTo(x, y);
    pen = true;
  }
  c.stroke();
  if (tNow !== null) {
    c.strokeStyle = "#d33"; c.beginPath();
    c.moveTo(W * tNow / tEnd, 0); c.lineTo(W * tNow / tEnd, H); c.stroke();
  }
  c.fillStyle = "#555"; c.font = "10px sans-serif";
  c.fillText(yMax === 1 ? "100 %" : (100 * ym).toFixed(0) + " %", 2, 10);
}

// The measured links (live.links: robot i's count of robot j's states it accepted, over what j
// said, in the last few seconds), newest first; kept until the next one.
let links = null;
const LINKS_FRESH_MS = 3000;   // measured figures older than this (wall) are not shown
let linksFresh = false;        // (set once per drawing of the matrix)
const linkCells = new Map();   // "j,i" -> [got, said, span_s]
const linkLoss = new Map();    // "j,i" -> loss set on that link apart from the default
function onLinks(m) {
  links = m;
  links.at = performance.now();
  linkCells.clear();
  for (const [j, i, got, said, span] of m.cells || []) linkCells.set(`${j},${i}`, [got, said, span]);
  linkLoss.clear();
  for (const [j, i, loss] of m.loss_set || []) linkLoss.set(`${j},${i}`, loss);
  if (lastFrame && hello) drawLinks(lastFrame);
}

// A partition as the robots apply it (transport/impair.py Partition): robots in no group are
// one more group, ranked last; two-way: blocked across groups; one-way: blocked from an earlier
// group to a later one only.
let rankOf = { groups: null, map: new Map() };
function blocked(net, a, b) {
  const gs = net.groups || [];
  if (!gs.length) return false;
  if (rankOf.groups !== gs) {  // (a new frame's groups: ranks once per frame, not per cell)
    rankOf = { groups: gs, map: new Map() };
    gs.forEach((g, k) => g.forEach((id) => rankOf.map.set(id, k)));
  }
  const rank = (id) => (rankOf.map.has(id) ? rankOf.map.get(id) : gs.length);
  const ra = rank(a), rb = rank(b);
  return net.oneway ? ra < rb : ra !== rb;
}

const linksView = { ids: [], pad: 0, s: 1, hover: null };

// What the link from sender a to receiver b is: [colour, text for its title] (the text only
// when asked for: the matrix draws 4096 cells at 64 robots, the title is one).
function linkOf(f, st, a, b, wantText) {
  const net = f.net || {};
  const bad = (x) => x === "gone" || x === "hung";
  if (a === b) {
    const h = f.heard ? f.heard[String(a)] : undefined;
    return [h === undefined || bad(st.get(a)) ? "#bbb"
      : `hsl(${Math.round(120 * Math.min(1, h))}, 60%, 45%)`,
      `robot ${a}: the observer heard ${h === undefined ? "-" : Math.round(100 * Math.min(1, h))} %`
      + " of its messages over the last second"];
  }
  const cut = blocked(net, a, b);
  const key = `${a},${b}`;
  const loss = linkLoss.has(key) ? linkLoss.get(key) : (net.loss || 0);
  const m = links && linksFresh ? linkCells.get(key) : undefined;
  const down = bad(st.get(a)) || bad(st.get(b));
  const r = m && m[1] > 0 ? Math.min(1, m[0] / m[1]) : null;
  const col = down ? "#bbb" : r !== null ? `hsl(${Math.round(120 * r)}, 60%, 45%)`
    : cut ? "#e70" : loss > 0 ? "#9c6" : "#3a3";
  if (!wantText) return [col, ""];
  let text = `${a} -> ${b}: `;
  if (r !== null) {
    text += `${(100 * r).toFixed(0)} % delivered (measured: ${m[0]} of ${m[1]} states in the `
      + `last ${m[2].toFixed(1)} s)`;
  } else {
    text += m ? `not measured (${a} said nothing in the last ${m[2].toFixed(1)} s)`
      : "not measured";
  }
  if (down) text += `; robot ${bad(st.get(a)) ? a : b} ${bad(st.get(a)) ? st.get(a) : st.get(b)}`;
  const set = (cut ? (net.oneway ? "partitioned (one-way)" : "partitioned") : "not partitioned")
    + (loss > 0 ? `, loss ${loss} set` : "");
  return [col, `${text}; ${set}`];
}

function drawLinks(f) {
  const cv = $("#links"), c = cv.getContext("2d"), W = cv.width;
  c.clearRect(0, 0, W, W);
  const st = new Map(f.robots.map((r) => [r[0], r[5]]));
  const ids = [...st.keys()].sort((a, b) => a - b);
  const n = ids.length;
  if (!n) return;
  const pad = n <= 24 ? 16 : 0, s = (W - pad) / n;
  Object.assign(linksView, { ids, pad, s, st, f });
  linksFresh = links !== null && performance.now() - links.at < LINKS_FRESH_MS;
  for (let i = 0; i < n; i++) {
    for (let j = 0; j < n; j++) {
      c.fillStyle = linkOf(f, st, ids[i], ids[j], false)[0];
      c.fillRect(pad + j * s, pad + i * s, Math.max(1, s - 1), Math.max(1, s - 1));
    }
  }
  hoverLink();
  if (pad) {
    c.fillStyle = "#333"; c.font = `${Math.min(11, s)}px sans-serif`;
    ids.forEach((id, k) => {
      c.fillText(String(id), pad + k * s + 1, 11);
      c.fillText(String(id), 1, pad + k * s + s * 0.8);
    });
  }
}

// The cell under the pointer: its figure as the matrix's title (the tooltip), and
// data-from / data-to on the canvas.
function hoverLink() {
  const cv = $("#links"), h = linksView.hover, v = linksView;
  if (!h || !v.f) { cv.title = ""; delete cv.dataset.from; delete cv.dataset.to; return; }
  const k = cv.width / cv.clientWidth;
  const col = Math.floor((h.x * k - v.pad) / v.s), row = Math.floor((h.y * k - v.pad) / v.s);
  if (row < 0 || col < 0 || row >= v.ids.length || col >= v.ids.length) {
    cv.title = ""; delete cv.dataset.from; delete cv.dataset.to; return;
  }
  const a = v.ids[row], b = v.ids[col];
  cv.title = linkOf(v.f, v.st, a, b, true)[1];
  cv.dataset.from = a; cv.dataset.to = b;
}
$("#links").addEventListener("mousemove", (ev) => {
  linksView.hover = { x: ev.offsetX, y: ev.offsetY };
  hoverLink();
});
$("#links").addEventListener("mouseleave", () => { linksView.hover = null; hoverLink(); });

// -- replay -----------------------------------------------------------------------------------
function requestAt(t) {
  replay.waiting = true;
  send({ type: "frame_at", t: t });
}

function tick(now) {
  if (replay.playing && hello) {
    const dt = replay.last ? (now - replay.last) / 1000 : 0;
    const sp = Number($("#replay-speed").value) || 1;
    if (!replay.waiting) {
      let t = replay.t + dt * sp;
      if (t >= hello.t_end) { t = hello.t_end; setPlaying(false); }
      replay.t = t;
      requestAt(t);
    }
  }
  replay.last = now;
  requestAnimationFrame(tick);
}

function setPlaying(on) {
  replay.playing = on;
  $("#play").textContent = on ? "pause" : "play";
  $("#play").dataset.playing = String(on);
}

// -- controls -----------------------------------------------------------------------------------
document.addEventListener("click", (ev) => {
  const b = ev.target.closest("[data-action]");
  if (!b || b.tagName === "INPUT") return;
  const a = b.dataset.action;
  if (STEER.includes(a)) send({ action: a, robot: Number(b.dataset.robot) });
  else if (a === "partition") send({ action: "partition", robots: [...selected].sort((x, y) => x - y) });
  else if (a === "heal") send({ action: "heal" });
  else if (a === "impair") send({ action: "impair", loss: Number($("#loss").value),
                                  latency: Number($("#latency").value) });
  else if (a === "clear-selection") {
    selected.clear();
    for (const r of robots.values()) { r.g.classList.remove("selected"); r.row.classList.remove("selected"); }
  } else if (a === "add") {
    addMode = !addMode;
    b.classList.toggle("on", addMode);
    say(addMode ? "click the map where the robot is to start" : "");
  } else if (a === "play") setPlaying(!replay.playing);
});

$("#map").addEventListener("click", (ev) => {
  if (!addMode) return;
  const svg = $("#map");
  const p = svg.createSVGPoint();
  p.x = ev.clientX; p.y = ev.clientY;
  const w = p.matrixTransform(svg.getScreenCTM().inverse());
  const id = Number($("#add-id").value);
  addMode = false;
  $("#add-button").classList.remove("on");
  send({ action: "add", robot: id, position: [Number(w.x.toFixed(3)), Number((-w.y).toFixed(3))] });
});

const tl = $("#timeline");
tl.addEventListener("input", () => { replay.dragging = true; replay.t = Number(tl.value); requestAt(replay.t); });
tl.addEventListener("change", () => { replay.dragging = false; replay.t = Number(tl.value); requestAt(replay.t); });

connect();
requestAnimationFrame(tick);
