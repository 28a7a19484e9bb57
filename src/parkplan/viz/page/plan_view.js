// parkplan's plan view: draws a lot, a plan and the car on a canvas, with pan, zoom and a clock.
// Shared by the viewer page (parkplan view) and the planner page (parkplan serve). No libraries:
// the page must open from a file, offline.
"use strict";
(function () {
  const FORWARD = "#1f77b4", REVERSE = "#ff7f0e";

  function footprint(vehicle, pose, margin) {
    const m = margin || 0;
    const front = vehicle.length - vehicle.rear_overhang + m, rear = -vehicle.rear_overhang - m;
    const half = vehicle.width / 2 + m, c = Math.cos(pose[2]), s = Math.sin(pose[2]);
    return [[rear, -half], [front, -half], [front, half], [rear, half]].map(
      ([u, w]) => [pose[0] + u * c - w * s, pose[1] + u * s + w * c]);
  }

  function poseAt(tl, t) {  // linear between samples, yaw the short way (as parkplan.viz.timeline)
    const n = tl.t.length;
    if (n === 0) return null;
    let lo = 0, hi = n - 1;
    if (t <= tl.t[0]) return { i: 0, pose: tl.poses[0].slice() };
    if (t >= tl.t[n - 1]) return { i: n - 1, pose: tl.poses[n - 1].slice() };
    while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (tl.t[mid] <= t) lo = mid; else hi = mid; }
    const a = tl.poses[lo], b = tl.poses[lo + 1];
    const f = (t - tl.t[lo]) / Math.max(tl.t[lo + 1] - tl.t[lo], 1e-12);
    let dyaw = b[2] - a[2];
    dyaw = ((dyaw + Math.PI) % (2 * Math.PI) + 2 * Math.PI) % (2 * Math.PI) - Math.PI;
    return { i: lo, pose: [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), a[2] + f * dyaw] };
  }

  // The timeline the page plays: the plan's trajectory, or its path at 1 m/s.
  function timelineOf(plan) {
    const tr = plan.trajectory;
    if (tr && tr.t && tr.t.length >= 2) {
      const t0 = tr.t[0];
      return { timed: true, t: tr.t.map((v) => v - t0), poses: tr.x.map((x, i) => [x, tr.y[i], tr.yaw[i]]),
               v: tr.v.slice(), steer: tr.steer.slice() };
    }
    const poses = plan.poses || [];
    if (poses.length === 0) return null;
    const t = [0], v = [], steer = [];
    for (let i = 1; i < poses.length; i++) {
      const dx = poses[i][0] - poses[i - 1][0], dy = poses[i][1] - poses[i - 1][1];
      t.push(t[i - 1] + Math.hypot(dx, dy));
      v.push(plan.directions[i - 1]);
      steer.push(plan.steering[i - 1]);
    }
    v.push(0); steer.push(steer.length ? steer[steer.length - 1] : 0);
    return { timed: false, t, poses, v, steer };
  }

  function extent(scenario) {
    if (scenario.bounds) {
      const b = scenario.bounds;
      return [b.xmin, b.xmax, b.ymin, b.ymax];
    }
    const xs = [], ys = [];
    for (const ob of scenario.obstacles) for (const [x, y] of ob.polygon) { xs.push(x); ys.push(y); }
    for (const p of [scenario.start, scenario.goal]) { xs.push(p.x); ys.push(p.y); }
    const pad = 3;
    return [Math.min(...xs) - pad, Math.max(...xs) + pad, Math.min(...ys) - pad, Math.max(...ys) + pad];
  }

  // A canvas that shows a world in metres: fit, pan by drag, zoom by wheel.
  class WorldCanvas {
    constructor(canvas, onDraw) {
      this.canvas = canvas; this.ctx = canvas.getContext("2d"); this.onDraw = onDraw;
      this.view = { cx: 0, cy: 0, scale: 20 };
      this.panning = null; this.dragHandler = null;
      canvas.addEventListener("wheel", (e) => {
        e.preventDefault();
        const before = this.toWorld(e.offsetX, e.offsetY);
        this.view.scale *= Math.exp(-e.deltaY * 0.0015);
        const after = this.toWorld(e.offsetX, e.offsetY);
        this.view.cx += before[0] - after[0]; this.view.cy += before[1] - after[1];
        this.draw();
      }, { passive: false });
      canvas.addEventListener("pointerdown", (e) => {
        const w = this.toWorld(e.offsetX, e.offsetY);
        if (this.dragHandler && this.dragHandler.down(w, e)) { canvas.setPointerCapture(e.pointerId); return; }
        this.panning = { x: e.offsetX, y: e.offsetY, cx: this.view.cx, cy: this.view.cy };
        canvas.setPointerCapture(e.pointerId);
      });
      canvas.addEventListener("pointermove", (e) => {
        if (this.dragHandler && this.dragHandler.active()) {
          this.dragHandler.move(this.toWorld(e.offsetX, e.offsetY), e); return;
        }
        if (!this.panning) return;
        this.view.cx = this.panning.cx - (e.offsetX - this.panning.x) / this.view.scale;
        this.view.cy = this.panning.cy + (e.offsetY - this.panning.y) / this.view.scale;
        this.draw();
      });
      const up = (e) => {
        if (this.dragHandler && this.dragHandler.active()) { this.dragHandler.up(this.toWorld(e.offsetX, e.offsetY), e); }
        this.panning = null;
      };
      canvas.addEventListener("pointerup", up);
      canvas.addEventListener("pointercancel", up);
      new ResizeObserver(() => this.resize()).observe(canvas);
    }
    resize() {
      const r = this.canvas.getBoundingClientRect(), dpr = window.devicePixelRatio || 1;
      this.canvas.width = Math.max(1, Math.round(r.width * dpr));
      this.canvas.height = Math.max(1, Math.round(r.height * dpr));
      this.dpr = dpr;
      this.draw();
    }
    fit(box) {
      const r = this.canvas.getBoundingClientRect();
      const w = Math.max(r.width, 50), h = Math.max(r.height, 50);
      this.view.cx = (box[0] + box[1]) / 2; this.view.cy = (box[2] + box[3]) / 2;
      this.view.scale = 0.95 * Math.min(w / (box[1] - box[0]), h / (box[3] - box[2]));
      this.draw();
    }
    toWorld(px, py) {
      const r = this.canvas.getBoundingClientRect();
      return [this.view.cx + (px - r.width / 2) / this.view.scale, this.view.cy - (py - r.height / 2) / this.view.scale];
    }
    toScreen(x, y) {
      const r = this.canvas.getBoundingClientRect();
      return [r.width / 2 + (x - this.view.cx) * this.view.scale, r.height / 2 - (y - this.view.cy) * this.view.scale];
    }
    draw() {
      const ctx = this.ctx, dpr = this.dpr || 1;
      ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
      const r = this.canvas.getBoundingClientRect();
      ctx.clearRect(0, 0, r.width, r.height);
      ctx.fillStyle = "#fcfcfc"; ctx.fillRect(0, 0, r.width, r.height);
      if (this.onDraw) this.onDraw(this);
    }
    polygon(points, style) {
      const ctx = this.ctx;
      ctx.beginPath();
      points.forEach(([x, y], k) => { const [sx, sy] = this.toScreen(x, y); if (k) ctx.lineTo(sx, sy); else ctx.moveTo(sx, sy); });
      ctx.closePath();
      if (style.fill) { ctx.fillStyle = style.fill; ctx.globalAlpha = style.alpha ?? 1; ctx.fill(); ctx.globalAlpha = 1; }
      if (style.stroke) {
        ctx.strokeStyle = style.stroke; ctx.lineWidth = style.width || 1; ctx.setLineDash(style.dash || []);
        ctx.stroke(); ctx.setLineDash([]);
      }
    }
    polyline(points, color, width, alpha) {
      if (points.length < 2) return;
      const ctx = this.ctx;
      ctx.beginPath();
      points.forEach(([x, y], k) => { const [sx, sy] = this.toScreen(x, y); if (k) ctx.lineTo(sx, sy); else ctx.moveTo(sx, sy); });
      ctx.strokeStyle = color; ctx.lineWidth = width || 1; ctx.globalAlpha = alpha ?? 1; ctx.stroke(); ctx.globalAlpha = 1;
    }
  }

  // What a plan view draws: lot, trees, path, car; options.layers toggles.
  function drawLot(wc, scenario, layers) {
    const ctx = wc.ctx;
    if (scenario.bounds) {
      const b = scenario.bounds;
      wc.polygon([[b.xmin, b.ymin], [b.xmax, b.ymin], [b.xmax, b.ymax], [b.xmin, b.ymax]], { stroke: "#555", dash: [3, 3] });
    }
    if (scenario.slot_polygon) wc.polygon(scenario.slot_polygon, { fill: "#e8f5e9", stroke: "green", width: 1 });
    scenario.obstacles.forEach((ob, i) => {
      const sel = layers.selected === i;
      wc.polygon(ob.polygon, { fill: sel ? "#9e7b7b" : "#8c8c8c", stroke: sel ? "#b00" : "#404040", width: sel ? 2 : 1 });
      if (layers.labels) {
        const cx = ob.polygon.reduce((a, p) => a + p[0], 0) / ob.polygon.length;
        const cy = ob.polygon.reduce((a, p) => a + p[1], 0) / ob.polygon.length;
        const [sx, sy] = wc.toScreen(cx, cy);
        ctx.fillStyle = "#fff"; ctx.font = "11px sans-serif"; ctx.textAlign = "center"; ctx.textBaseline = "middle";
        ctx.fillText(`#${i}`, sx, sy);
      }
    });
  }

  function drawPlan(wc, plan, layers) {
    const sc = plan.scenario, veh = sc.vehicle;
    if (layers.rrtTree && plan.trees && plan.trees.search) {
      const { nodes, parents } = plan.trees.search, ctx = wc.ctx;
      ctx.beginPath();
      for (let i = 1; i < nodes.length; i++) {
        const p = parents[i]; if (p < 0) continue;
        const a = wc.toScreen(nodes[p][0], nodes[p][1]), b = wc.toScreen(nodes[i][0], nodes[i][1]);
        ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]);
      }
      ctx.strokeStyle = "#999"; ctx.lineWidth = 0.6; ctx.stroke();
    }
    if (layers.targetTree && plan.trees && plan.trees.target) {
      for (const line of plan.trees.target) wc.polyline(line, "#2ca02c", 0.8, 0.7);
    }
    const poses = plan.poses || [];
    for (let i = 1; i < poses.length; i++) {
      wc.polyline([poses[i - 1], poses[i]], plan.directions[i - 1] > 0 ? FORWARD : REVERSE, 2.2);
    }
    const ctx = wc.ctx;
    for (let i = 1; i < (plan.directions || []).length; i++) {
      if (plan.directions[i] !== plan.directions[i - 1]) {
        const [sx, sy] = wc.toScreen(poses[i][0], poses[i][1]);
        ctx.strokeStyle = "#000"; ctx.lineWidth = 1.5; ctx.beginPath();
        ctx.moveTo(sx - 4, sy - 4); ctx.lineTo(sx + 4, sy + 4); ctx.moveTo(sx + 4, sy - 4); ctx.lineTo(sx - 4, sy + 4); ctx.stroke();
      }
    }
    void veh;
  }

  function drawEnds(wc, scenario) {
    const veh = scenario.vehicle;
    const goal = [scenario.goal.x, scenario.goal.y, scenario.goal.yaw];
    const start = [scenario.start.x, scenario.start.y, scenario.start.yaw];
    wc.polygon(footprint(veh, goal), { stroke: "green", width: 1.5, dash: [6, 4] });
    wc.polygon(footprint(veh, start), { stroke: "#000", width: 1.2 });
  }

  function drawCar(wc, vehicle, pose, forward) {
    const color = forward ? FORWARD : REVERSE;
    wc.polygon(footprint(vehicle, pose), { fill: color, alpha: 0.55, stroke: "#000", width: 1.2 });
    const mid = vehicle.length / 2 - vehicle.rear_overhang, sign = forward ? 1 : -1;
    const c = Math.cos(pose[2]), s = Math.sin(pose[2]);
    const a = [pose[0] + mid * c, pose[1] + mid * s];
    const reach = 0.6 * vehicle.wheelbase * sign;
    const b = [a[0] + reach * c, a[1] + reach * s];
    const ctx = wc.ctx, [ax, ay] = wc.toScreen(a[0], a[1]), [bx, by] = wc.toScreen(b[0], b[1]);
    ctx.strokeStyle = "#000"; ctx.lineWidth = 2; ctx.beginPath(); ctx.moveTo(ax, ay); ctx.lineTo(bx, by); ctx.stroke();
    const ang = Math.atan2(by - ay, bx - ax);
    ctx.beginPath(); ctx.moveTo(bx, by);
    ctx.lineTo(bx - 9 * Math.cos(ang - 0.45), by - 9 * Math.sin(ang - 0.45));
    ctx.lineTo(bx - 9 * Math.cos(ang + 0.45), by - 9 * Math.sin(ang + 0.45));
    ctx.closePath(); ctx.fillStyle = "#000"; ctx.fill();
  }

  // Speed and steering against time, a cursor at t; click or drag to scrub.
  class Plots {
    constructor(canvas, onScrub) {
      this.canvas = canvas; this.ctx = canvas.getContext("2d"); this.tl = null; this.t = 0;
      let down = false;
      const scrub = (e) => { if (this.tl) onScrub(this.timeAt(e.offsetX)); };
      canvas.addEventListener("pointerdown", (e) => { down = true; canvas.setPointerCapture(e.pointerId); scrub(e); });
      canvas.addEventListener("pointermove", (e) => { if (down) scrub(e); });
      canvas.addEventListener("pointerup", () => { down = false; });
      new ResizeObserver(() => this.draw()).observe(canvas);
    }
    set(tl, limits) { this.tl = tl; this.limits = limits || {}; this.draw(); }
    timeAt(px) {
      const r = this.canvas.getBoundingClientRect(), left = 52, right = 10;
      const dur = this.tl.t[this.tl.t.length - 1] || 1;
      return Math.min(dur, Math.max(0, ((px - left) / (r.width - left - right)) * dur));
    }
    draw() {
      const r = this.canvas.getBoundingClientRect(), dpr = window.devicePixelRatio || 1;
      this.canvas.width = Math.max(1, Math.round(r.width * dpr)); this.canvas.height = Math.max(1, Math.round(r.height * dpr));
      const ctx = this.ctx; ctx.setTransform(dpr, 0, 0, dpr, 0, 0); ctx.clearRect(0, 0, r.width, r.height);
      if (!this.tl) return;
      const tl = this.tl, dur = tl.t[tl.t.length - 1] || 1, left = 52, right = 10;
      const panels = [
        { name: "speed [m/s]", values: tl.v, limit: this.limits.max_speed },
        { name: "steering [deg]", values: tl.steer.map((s) => (s * 180) / Math.PI),
          limit: this.limits.max_steer != null ? (this.limits.max_steer * 180) / Math.PI : null },
      ];
      const ph = (r.height - 24) / panels.length;
      panels.forEach((p, k) => {
        const top = 6 + k * ph, h = ph - 14;
        let lo = Math.min(0, ...p.values), hi = Math.max(0, ...p.values);
        if (p.limit) { lo = Math.min(lo, -p.limit); hi = Math.max(hi, p.limit); }
        if (hi - lo < 1e-9) { hi += 1; lo -= 1; }
        const X = (t) => left + (t / dur) * (r.width - left - right), Y = (v) => top + h - ((v - lo) / (hi - lo)) * h;
        ctx.strokeStyle = "#ccc"; ctx.lineWidth = 1; ctx.strokeRect(left, top, r.width - left - right, h);
        ctx.beginPath(); ctx.moveTo(left, Y(0)); ctx.lineTo(r.width - right, Y(0)); ctx.strokeStyle = "#ddd"; ctx.stroke();
        if (p.limit) {
          ctx.setLineDash([4, 3]); ctx.strokeStyle = "#d62728";
          for (const s of [1, -1]) { ctx.beginPath(); ctx.moveTo(left, Y(s * p.limit)); ctx.lineTo(r.width - right, Y(s * p.limit)); ctx.stroke(); }
          ctx.setLineDash([]);
        }
        ctx.beginPath();
        p.values.forEach((v, i) => { const x = X(tl.t[i]), y = Y(v); if (i) ctx.lineTo(x, y); else ctx.moveTo(x, y); });
        ctx.strokeStyle = FORWARD; ctx.lineWidth = 1.4; ctx.stroke();
        ctx.fillStyle = "#333"; ctx.font = "11px sans-serif"; ctx.textAlign = "left"; ctx.textBaseline = "top";
        ctx.fillText(p.name, left + 4, top + 2);
        ctx.textAlign = "right"; ctx.textBaseline = "middle";
        ctx.fillText(hi.toFixed(1), left - 4, top + 4); ctx.fillText(lo.toFixed(1), left - 4, top + h - 4);
        ctx.strokeStyle = "#000"; ctx.lineWidth = 1.2;
        ctx.beginPath(); ctx.moveTo(X(this.t), top); ctx.lineTo(X(this.t), top + h); ctx.stroke();
      });
      ctx.fillStyle = "#333"; ctx.textAlign = "center"; ctx.textBaseline = "bottom";
      ctx.fillText(`time [s] (0 to ${dur.toFixed(1)})`, left + (r.width - left - right) / 2, r.height - 2);
    }
  }

  // A clock over a timeline: play / pause, rate, scrub; calls onTick(t) on every change.
  class Clock {
    constructor(onTick) { this.t = 0; this.duration = 0; this.rate = 1; this.playing = false; this.onTick = onTick; this.last = null; }
    setDuration(d) { this.duration = d; this.seek(0); }
    seek(t) { this.t = Math.min(this.duration, Math.max(0, t)); this.onTick(this.t); }
    play() {
      if (this.t >= this.duration) this.t = 0;
      this.playing = true; this.last = null;
      const step = (now) => {
        if (!this.playing) return;
        if (this.last !== null) this.t += ((now - this.last) / 1000) * this.rate;
        this.last = now;
        if (this.t >= this.duration) { this.t = this.duration; this.playing = false; }
        this.onTick(this.t);
        if (this.playing) requestAnimationFrame(step);
      };
      requestAnimationFrame(step);
    }
    pause() { this.playing = false; this.onTick(this.t); }
  }

  function fmt(v, digits, unit) {
    if (v === null || v === undefined || Number.isNaN(v)) return "n/a";
    return `${Number(v).toFixed(digits)}${unit ? " " + unit : ""}`;
  }

  // The rows of the stats table: the verdict first.
  function statsRows(plan) {
    const st = plan.stats || {};
    const rows = [
      ["status", plan.status],
      ["verifier", st.verified === undefined ? "not run" : st.verified ? "passed" : "FAILED"],
      ["trajectory verifier", st.trajectory_verified === undefined ? "not run" : st.trajectory_verified ? "passed" : "FAILED"],
      ["min clearance", fmt(st.min_clearance_m, 3, "m")],
      ["method", st.method],
      ["length", fmt(st.path_length_m, 2, "m")],
      ["direction changes", st.cusps],
      ["duration", fmt(st.duration_s, 1, "s")],
      ["TPCAP cost", fmt(st.tpcap_cost, 0)],
      ["planning time", fmt(st.total_time_s != null ? st.total_time_s * 1e3 : null, 1, "ms")],
      ["of which preparation", st.prepare_time_s == null ? undefined :
        fmt(st.prepare_time_s * 1e3, 1, "ms") + (st.prepared_again === false ? " (the lot's planner kept from the last plan)" : "")],
      ["RRT steps", st.rrt_steps],
      ["stop reason", st.stop_reason],
    ];
    return rows.filter(([, v]) => v !== undefined && v !== null);
  }

  function renderStats(table, plan, extra) {
    table.innerHTML = "";
    for (const [k, v] of [...statsRows(plan), ...(extra || [])]) {
      const tr = document.createElement("tr");
      const a = document.createElement("th"), b = document.createElement("td");
      a.textContent = k; b.textContent = String(v);
      if (String(v) === "FAILED") b.className = "bad";
      if (String(v) === "passed") b.className = "good";
      tr.append(a, b); table.append(tr);
    }
  }

  window.ParkplanView = { footprint, poseAt, timelineOf, extent, WorldCanvas, Plots, Clock, drawLot, drawPlan, drawEnds,
                          drawCar, renderStats, FORWARD, REVERSE };
})();
