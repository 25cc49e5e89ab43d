// mrta fleet page: draws the map, robots, tasks and routes; talks to the HTTP API.
// Plain JS, no build step. Two sources of plans share one drawing:
//   PlanSource  - static planning: POST /solve + /waypoints on an instance kept here;
//   FleetSource - the live fleet of the server (dispatcher + kinematic shift, events by SSE).
"use strict";

const COLOURS = ["#2563eb", "#db2777", "#059669", "#d97706", "#7c3aed", "#0891b2",
                 "#dc2626", "#65a30d", "#c026d3", "#0d9488", "#ea580c", "#4f46e5"];

const $ = (id) => document.getElementById(id);
const fmtS = (s) => (s == null || !isFinite(s) ? "–" : s < 600 ? `${s.toFixed(0)} s` : `${(s / 60).toFixed(1)} min`);
const fmtM = (m) => (m == null || !isFinite(m) ? "–" : `${m.toFixed(1)} m`);

// --- HTTP -------------------------------------------------------------------------
async function call(method, path, body) {
  const opts = { method, headers: {} };
  if (body !== undefined) {
    opts.headers["Content-Type"] = "application/json";
    opts.body = JSON.stringify(body);
  }
  const r = await fetch(path, opts);
  const text = await r.text();
  const data = text ? JSON.parse(text) : null;
  if (!r.ok) {
    const err = new Error(data && data.detail ? data.detail : `${method} ${path}: ${r.status}`);
    err.status = r.status;
    throw err;
  }
  return data;
}
const api = {
  get: (p) => call("GET", p),
  post: (p, b) => call("POST", p, b === undefined ? {} : b),
  patch: (p, b) => call("PATCH", p, b),
  del: (p) => call("DELETE", p),
};

// --- geometry of the polyline of a route, and times along it ----------------------
function pathLength(points) {
  let d = 0;
  for (let k = 1; k < points.length; k++) d += Math.hypot(points[k][0] - points[k - 1][0], points[k][1] - points[k - 1][1]);
  return d;
}

// --- static planning --------------------------------------------------------------
class PlanSource {
  constructor(info, map) {
    this.info = info;
    this.map = map;
    this.live = false;
    this.objective = info.objectives.includes("delivery") ? "delivery" : info.objectives[0];
    this.failed = new Set();
    this.replans = 0;
    this.added = 0;
  }

  async init() {
    this.instance = await api.get(`/scenario?tasks=8&seed=1&map=${encodeURIComponent(this.map.name)}`);
    return this.replan();
  }

  async replan() {
    const inst = { ...this.instance, robots: this.instance.robots.filter((r) => !this.failed.has(r.id)) };
    const robotsById = Object.fromEntries(this.instance.robots.map((r) => [r.id, r]));
    const view = {
      live: false, running: false, time: 0, map: this.map.name,
      robots: this.instance.robots.map((r) => ({
        id: r.id, x: r.start[0], y: r.start[1], status: this.failed.has(r.id) ? "failed" : "idle", task: null,
      })),
      tasks: this.instance.tasks.map((t) => ({ id: t.id, pickup: t.pickup, dropoff: t.dropoff, status: "open", robot: null })),
      routes: {},
      metrics: { replans: this.replans, distance_m: null, mean_delivery_s: null },
    };
    if (inst.robots.length === 0) return view;
    const plan = await api.post("/solve", { instance: inst, map: this.map.name, objective: this.objective, time_limit: 1, seed: 0 });
    const way = await api.post("/waypoints", { instance: inst, plan, map: this.map.name });
    this.replans += 1;
    const tasks = Object.fromEntries(view.tasks.map((t) => [t.id, t]));
    let sumDone = 0;
    for (const [rid, points] of Object.entries(way.routes)) {
      view.routes[rid] = points.map((w) => [w.x, w.y]);
      const speed = robotsById[rid].speed || 0.22;
      let travelled = 0;
      for (let k = 0; k < points.length; k++) {
        if (k > 0) travelled += Math.hypot(points[k].x - points[k - 1].x, points[k].y - points[k - 1].y);
        const w = points[k];
        if (!w.task) continue;
        const t = tasks[w.task];
        t.status = "assigned";
        t.robot = rid;
        if (w.kind === "pickup") t.pickup_s = travelled / speed;
        if (w.kind === "dropoff") t.dropoff_s = travelled / speed;
      }
    }
    if (plan.schedule) {
      for (const [tid, s] of Object.entries(plan.schedule)) Object.assign(tasks[tid], { pickup_s: s.pickup_s, dropoff_s: s.dropoff_s });
    }
    for (const t of view.tasks) sumDone += t.dropoff_s || 0;
    view.metrics = {
      replans: this.replans,
      distance_m: plan.total_distance,
      mean_delivery_s: plan.mean_delivery_time ?? (view.tasks.length ? sumDone / view.tasks.length : null),
    };
    view.plan = plan;
    return view;
  }

  async addTask(pickup, dropoff) {
    this.added += 1;
    this.instance.tasks.push({ id: `c${this.added}`, pickup, dropoff });
    try {
      return await this.replan();
    } catch (e) {
      this.instance.tasks.pop();
      throw e;
    }
  }

  async setFailed(rid, failed) {
    if (failed) this.failed.add(rid); else this.failed.delete(rid);
    return this.replan();
  }

  async setObjective(name) {
    this.objective = name;
    return this.replan();
  }
}


// --- the live fleet of the server ---------------------------------------------------
class FleetSource {
  constructor(info, map, onState) {
    this.info = info;
    this.map = map;
    this.live = true;
    this.onState = onState;
    this.objective = "delivery";
    this.version = -1;
  }

  async init() {
    const m = location.hash.match(/fleet=([0-9a-f]+)/);
    let state = null;
    if (m) {
      try { state = await api.get(`/fleets/${m[1]}`); } catch (e) { state = null; }
    }
    if (!state) {
      const inst = await api.get(`/scenario?tasks=8&seed=1&map=${encodeURIComponent(this.map.name)}`);
      state = await api.post("/fleets", {
        map: this.map.name, tasks: inst.tasks, objective: this.objective, speed: Number($("speed").value),
      });
      history.replaceState(null, "", `#fleet=${state.id}`);
    }
    this.id = state.id;
    this.events = new EventSource(`/fleets/${this.id}/events`);
    this.events.addEventListener("state", (e) => {
      const view = this.toView(JSON.parse(e.data));
      if (view) this.onState(view);
    });
    return this.toView(state, true);
  }

  toView(s, force) {
    if (!force && s.version < this.version) return null; // an older state than the one shown
    this.version = s.version;
    this.objective = s.objective;
    $("speed").value = String(s.speed);
    const tasks = s.tasks.map((t) => ({
      id: t.id, pickup: t.pickup, dropoff: t.dropoff, status: t.status, robot: t.robot, reason: t.reason,
      release_s: t.release_s,
      pickup_s: t.status === "picked" || t.status === "delivered" ? t.pickup_s : t.eta_pickup_s,
      dropoff_s: t.status === "delivered" ? t.dropoff_s : t.eta_dropoff_s,
    }));
    const done = tasks.filter((t) => t.dropoff_s != null && t.status !== "rejected");
    const m = s.metrics;
    return {
      live: true, running: s.running, time: s.time, error: s.error, map: s.map,
      robots: s.robots.map((r) => ({ id: r.id, x: r.position[0], y: r.position[1], status: r.status, task: r.task })),
      tasks,
      routes: s.paths,
      plan: s.plan,
      metrics: {
        replans: m.num_replans,
        distance_m: m.distance_m,
        // delivered tasks at their real times, the others at their planned ones
        mean_delivery_s: done.length ? done.reduce((a, t) => a + t.dropoff_s - t.release_s, 0) / done.length : null,
      },
    };
  }

  async addTask(pickup, dropoff) {
    const r = await api.post(`/fleets/${this.id}/tasks`, { pickup, dropoff });
    if (r.rejected.length) throw Object.assign(new Error(r.rejected[0].reason), { view: this.toView(r.state, true) });
    return this.toView(r.state, true);
  }

  async setFailed(rid, failed) {
    const r = await api.post(`/fleets/${this.id}/robots/${encodeURIComponent(rid)}/${failed ? "fail" : "recover"}`);
    return this.toView(r.state, true);
  }

  async toggle() {
    return this.toView(await api.post(`/fleets/${this.id}/${this.lastRunning ? "pause" : "start"}`), true);
  }

  async setSpeed(speed) {
    return this.toView(await api.patch(`/fleets/${this.id}`, { speed }), true);
  }

  async setObjective(objective) {
    return this.toView(await api.patch(`/fleets/${this.id}`, { objective }), true);
  }
}

// --- the page ---------------------------------------------------------------------
class Page {
  constructor() {
    this.canvas = $("map");
    this.ctx = this.canvas.getContext("2d");
    this.view = null;
    this.pending = null; // pickup of a task being added
    this.drawn = { routes: 0, points: 0 };
    this.busy = false;
    new ResizeObserver(() => this.draw()).observe(this.canvas);
    this.canvas.addEventListener("click", (e) => this.onClick(e));
    window.addEventListener("keydown", (e) => { if (e.key === "Escape") this.arm(null); });
  }

  async start() {
    this.info = await api.get("/info");
    await this.useMap(this.info.maps[0]);
    const sel = $("objective");
    for (const o of this.info.objectives) sel.add(new Option(o, o));
    sel.addEventListener("change", () => this.act(() => this.source.setObjective(sel.value)));
    $("run").addEventListener("click", () => this.act(() => this.source.toggle()));
    $("speed").addEventListener("change", () => this.source.setSpeed && this.act(() => this.source.setSpeed(Number($("speed").value))));
    const plan = new URLSearchParams(location.search).get("mode") === "plan";
    this.source = plan ? new PlanSource(this.info, this.mapInfo) : new FleetSource(this.info, this.mapInfo, (v) => this.show(v));
    const first = await this.source.init();
    const own = this.info.maps.find((m) => m.name === first.map);
    if (own && own !== this.mapInfo) await this.useMap(own); // a fleet made on another map
    this.show(first);
    window.mrta.ready = true;
  }

  async useMap(info) {
    this.mapInfo = info;
    this.image = await new Promise((resolve) => {
      const img = new Image();
      img.onload = () => resolve(img);
      img.onerror = () => resolve(null);
      img.src = info.image;
    });
  }

  async act(fn) {
    if (this.busy) return;
    this.busy = true;
    try {
      const view = await fn();
      if (view) this.show(view);
    } catch (e) {
      if (e.view) this.show(e.view);
      this.toast(e.message);
    } finally {
      this.busy = false;
    }
  }

  toast(text) {
    const t = $("toast");
    t.textContent = text;
    t.hidden = false;
    clearTimeout(this.toastTimer);
    this.toastTimer = setTimeout(() => { t.hidden = true; }, 6000);
  }

  colour(rid) {
    const k = this.view ? this.view.robots.findIndex((r) => r.id === rid) : 0;
    return COLOURS[(k < 0 ? 0 : k) % COLOURS.length];
  }

  // world (metres) <-> canvas (CSS pixels)
  frame() {
    const [x0, x1, y0, y1] = this.mapInfo.bounds;
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight, pad = 18;
    const s = Math.min((w - 2 * pad) / (x1 - x0), (h - 2 * pad) / (y1 - y0));
    const ox = (w - s * (x1 - x0)) / 2, oy = (h - s * (y1 - y0)) / 2;
    return { x0, x1, y0, y1, s, ox, oy };
  }
  toScreen(x, y) {
    const f = this.frame();
    return [f.ox + (x - f.x0) * f.s, f.oy + (f.y1 - y) * f.s];
  }
  toWorld(px, py) {
    const f = this.frame();
    return [f.x0 + (px - f.ox) / f.s, f.y1 - (py - f.oy) / f.s];
  }

  arm(pickup) {
    this.pending = pickup;
    const hint = $("hint");
    hint.classList.toggle("armed", pickup !== null);
    hint.textContent = pickup
      ? `Pickup at (${pickup[0].toFixed(1)}, ${pickup[1].toFixed(1)}): now click the drop-off (Esc cancels).`
      : "Click the map twice to add a task: first the pickup, then the drop-off.";
    this.draw();
  }

  onClick(e) {
    if (!this.view || this.busy) return;
    const rect = this.canvas.getBoundingClientRect();
    const [x, y] = this.toWorld(e.clientX - rect.left, e.clientY - rect.top).map((v) => Math.round(v * 100) / 100);
    if (this.pending === null) {
      this.arm([x, y]);
      return;
    }
    const pickup = this.pending;
    this.arm(null);
    this.act(() => this.source.addTask(pickup, [x, y]));
  }

  show(view) {
    this.view = view;
    this.source.lastRunning = view.running;
    if (view.error) this.toast(view.error);
    window.mrta.view = view;
    const mode = $("mode");
    mode.textContent = view.live ? (view.running ? "live fleet · running" : "live fleet · paused") : "static plan";
    mode.classList.toggle("live", !!view.live);
    const run = $("run");
    run.disabled = !view.live;
    run.title = view.live ? "" : "needs the live fleet";
    run.textContent = view.running ? "❚❚ Pause" : "▶ Start";
    $("speed").disabled = !view.live;
    $("objective").value = this.source.objective;
    const m = view.metrics || {};
    const delivered = view.tasks.filter((t) => t.status === "delivered").length;
    $("m-time").textContent = fmtS(view.time || 0);
    $("m-delivery").textContent = fmtS(m.mean_delivery_s);
    $("m-distance").textContent = fmtM(m.distance_m);
    $("m-replans").textContent = String(m.replans ?? 0);
    $("m-open").textContent = String(view.tasks.length - delivered);
    $("m-done").textContent = String(delivered);
    this.renderRobots();
    this.renderTasks();
    this.draw();
  }

  renderRobots() {
    const ul = $("robots");
    ul.replaceChildren();
    for (const r of this.view.robots) {
      const li = document.createElement("li");
      li.dataset.robot = r.id;
      li.className = r.status;
      const planned = this.view.plan && this.view.plan.routes ? this.view.plan.routes[r.id] || [] : [];
      const detail = r.status === "failed" ? "failed" : planned.length ? `${r.status.replace("_", " ")} · ${planned.join(" → ")}` : r.status;
      const sw = document.createElement("span");
      sw.className = "swatch";
      sw.style.background = this.colour(r.id);
      const label = document.createElement("span");
      label.innerHTML = `<span class="name"></span><span class="detail"></span>`;
      label.firstChild.textContent = r.id;
      label.lastChild.textContent = detail;
      const btn = document.createElement("button");
      const failed = r.status === "failed";
      btn.className = "small" + (failed ? "" : " danger");
      btn.textContent = failed ? "Recover" : "Fail";
      btn.dataset.action = failed ? "recover" : "fail";
      btn.addEventListener("click", () => this.act(() => this.source.setFailed(r.id, !failed)));
      li.append(sw, label, btn);
      ul.append(li);
    }
  }

  renderTasks() {
    const body = $("tasks");
    body.replaceChildren();
    const now = this.view.time || 0;
    const order = { picked: 0, assigned: 1, open: 2, rejected: 3, delivered: 4 };
    const rows = [...this.view.tasks].sort((a, b) => (order[a.status] - order[b.status]) || ((a.dropoff_s ?? 1e18) - (b.dropoff_s ?? 1e18)));
    for (const t of rows) {
      const tr = document.createElement("tr");
      tr.dataset.task = t.id;
      tr.dataset.robot = t.robot || "";
      tr.dataset.state = t.status;
      if (t.reason) tr.title = t.reason;
      const cells = [t.id, "", t.robot || "–", t.status === "picked" || t.status === "delivered" ? "done" : eta(t.pickup_s, now), t.status === "delivered" ? `at ${fmtS(t.dropoff_s)}` : eta(t.dropoff_s, now)];
      cells.forEach((c, k) => {
        const td = document.createElement("td");
        if (k === 1) {
          const s = document.createElement("span");
          s.className = `state ${t.status}`;
          s.textContent = t.status;
          td.append(s);
        } else if (k === 2 && t.robot) {
          const dot = document.createElement("span");
          dot.className = "dot";
          dot.style.background = this.colour(t.robot);
          td.append(dot, document.createTextNode(c));
        } else td.textContent = c;
        tr.append(td);
      });
      body.append(tr);
    }
  }

  draw() {
    if (!this.mapInfo) return;
    const c = this.canvas, ctx = this.ctx, dpr = window.devicePixelRatio || 1;
    const w = c.clientWidth, h = c.clientHeight;
    if (c.width !== Math.round(w * dpr) || c.height !== Math.round(h * dpr)) {
      c.width = Math.round(w * dpr);
      c.height = Math.round(h * dpr);
    }
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, w, h);
    const f = this.frame();
    // floor and a 1 m grid
    ctx.fillStyle = "#f8fafc";
    ctx.fillRect(f.ox, f.oy, f.s * (f.x1 - f.x0), f.s * (f.y1 - f.y0));
    ctx.strokeStyle = "rgba(148,163,184,.22)";
    ctx.lineWidth = 1;
    ctx.beginPath();
    for (let x = Math.ceil(f.x0); x <= f.x1; x++) { const [px] = this.toScreen(x, 0); ctx.moveTo(px, f.oy); ctx.lineTo(px, f.oy + f.s * (f.y1 - f.y0)); }
    for (let y = Math.ceil(f.y0); y <= f.y1; y++) { const [, py] = this.toScreen(0, y); ctx.moveTo(f.ox, py); ctx.lineTo(f.ox + f.s * (f.x1 - f.x0), py); }
    ctx.stroke();
    if (this.image) {
      ctx.imageSmoothingEnabled = false;
      ctx.drawImage(this.image, f.ox, f.oy, f.s * (f.x1 - f.x0), f.s * (f.y1 - f.y0));
    }
    this.drawScale(f);
    const v = this.view;
    this.drawn = { routes: 0, points: 0 };
    if (!v) return;
    // routes
    for (const [rid, pts] of Object.entries(v.routes || {})) {
      if (pts.length < 2) continue;
      ctx.strokeStyle = this.colour(rid);
      ctx.globalAlpha = 0.85;
      ctx.lineWidth = 3;
      ctx.lineJoin = "round";
      ctx.beginPath();
      pts.forEach(([x, y], k) => { const [px, py] = this.toScreen(x, y); k ? ctx.lineTo(px, py) : ctx.moveTo(px, py); });
      ctx.stroke();
      ctx.globalAlpha = 1;
      this.drawn.routes += 1;
      this.drawn.points += pts.length;
    }
    // tasks: pickup squares, drop-off diamonds, joined by a thin dashed line
    const now = v.time || 0;
    for (const t of v.tasks) {
      if (t.status === "delivered") continue;
      const col = t.robot ? this.colour(t.robot) : "#64748b";
      const [ax, ay] = this.toScreen(...t.pickup), [bx, by] = this.toScreen(...t.dropoff);
      const picked = t.status === "picked";
      if (!picked) {
        ctx.setLineDash([4, 4]);
        ctx.strokeStyle = col;
        ctx.globalAlpha = 0.45;
        ctx.lineWidth = 1.2;
        ctx.beginPath(); ctx.moveTo(ax, ay); ctx.lineTo(bx, by); ctx.stroke();
        ctx.setLineDash([]);
        ctx.globalAlpha = 1;
        ctx.fillStyle = "#fff";
        ctx.strokeStyle = col;
        ctx.lineWidth = 2.2;
        ctx.fillRect(ax - 5, ay - 5, 10, 10); ctx.strokeRect(ax - 5, ay - 5, 10, 10);
        if (t.status === "rejected") {
          ctx.beginPath(); ctx.moveTo(ax - 5, ay - 5); ctx.lineTo(ax + 5, ay + 5); ctx.moveTo(ax + 5, ay - 5); ctx.lineTo(ax - 5, ay + 5); ctx.stroke();
        }
        this.label(`${t.id} ${eta(t.pickup_s, now, true)}`, ax + 8, ay - 8, col);
      }
      ctx.beginPath(); ctx.moveTo(bx, by - 7); ctx.lineTo(bx + 7, by); ctx.lineTo(bx, by + 7); ctx.lineTo(bx - 7, by); ctx.closePath();
      ctx.fillStyle = col; ctx.fill();
      this.label(`${t.id} ⇣ ${eta(t.dropoff_s, now, true)}`, bx + 9, by + 4, col);
    }
    // robots
    for (const r of v.robots) {
      const [px, py] = this.toScreen(r.x, r.y);
      const col = this.colour(r.id);
      ctx.beginPath(); ctx.arc(px, py, 11, 0, 2 * Math.PI);
      ctx.fillStyle = r.status === "failed" ? "#fee2e2" : col;
      ctx.shadowColor = "rgba(0,0,0,.35)"; ctx.shadowBlur = 6;
      ctx.fill();
      ctx.shadowBlur = 0;
      ctx.lineWidth = 2.5; ctx.strokeStyle = r.status === "failed" ? "#dc2626" : "#fff"; ctx.stroke();
      ctx.fillStyle = r.status === "failed" ? "#dc2626" : "#fff";
      ctx.font = "bold 10px system-ui, sans-serif"; ctx.textAlign = "center"; ctx.textBaseline = "middle";
      ctx.fillText(r.status === "failed" ? "✕" : r.id, px, py + 0.5);
      ctx.textAlign = "start"; ctx.textBaseline = "alphabetic";
    }
    if (this.pending) {
      const [px, py] = this.toScreen(...this.pending);
      ctx.strokeStyle = "#0e7490"; ctx.lineWidth = 2.5;
      ctx.beginPath(); ctx.arc(px, py, 9, 0, 2 * Math.PI); ctx.stroke();
      ctx.beginPath(); ctx.moveTo(px - 13, py); ctx.lineTo(px + 13, py); ctx.moveTo(px, py - 13); ctx.lineTo(px, py + 13); ctx.stroke();
    }
  }

  label(text, x, y, col) {
    const ctx = this.ctx;
    ctx.font = "600 11px system-ui, sans-serif";
    const w = ctx.measureText(text).width;
    ctx.globalAlpha = 0.92;
    ctx.fillStyle = "#fff";
    ctx.fillRect(x - 3, y - 11, w + 6, 15);
    ctx.globalAlpha = 1;
    ctx.fillStyle = col;
    ctx.fillText(text, x, y);
  }

  drawScale(f) {
    const ctx = this.ctx, x = f.ox + 14, y = f.oy + f.s * (f.y1 - f.y0) - 14;
    ctx.strokeStyle = "#334155"; ctx.lineWidth = 2;
    ctx.beginPath(); ctx.moveTo(x, y); ctx.lineTo(x + f.s, y); ctx.moveTo(x, y - 4); ctx.lineTo(x, y + 4); ctx.moveTo(x + f.s, y - 4); ctx.lineTo(x + f.s, y + 4); ctx.stroke();
    ctx.fillStyle = "#334155"; ctx.font = "11px system-ui, sans-serif"; ctx.fillText("1 m", x + f.s + 6, y + 4);
  }
}

function eta(s, now, short) {
  if (s == null || !isFinite(s)) return short ? "" : "–";
  const left = s - (now || 0);
  return short ? `${Math.max(0, left).toFixed(0)}s` : fmtS(Math.max(0, left));
}

// A token given as /?token=T is now a cookie: keep it out of the address bar.
if (new URLSearchParams(location.search).has("token")) {
  const q = new URLSearchParams(location.search);
  q.delete("token");
  history.replaceState(null, "", location.pathname + (q.toString() ? `?${q}` : "") + location.hash);
}

window.mrta = { ready: false, view: null };
const page = new Page();
window.mrta.page = page;
window.mrta.toScreen = (x, y) => page.toScreen(x, y);
page.start().catch((e) => page.toast(e.message));
