// The planner page (parkplan serve): drag the start, the goal or obstacles; a new plan when you let go.
// State for tests and the latency benchmark: window.parkplan.
"use strict";
(function () {
  const V = window.ParkplanView;
  const $ = (id) => document.getElementById(id);
  const HANDLE_PX = 9;
  let scenario = JSON.parse($("scenario-data").textContent);
  const layers = { targetTree: false, rrtTree: false, labels: false, selected: null };
  const state = { plan: null, tl: null, t: 0, plans: 0, errors: 0, pending: false, latencies: [], lastLatencyMs: null,
                  car: null, message: "" };
  let drag = null, inflight = null;

  const pose = (p) => [p.x, p.y, p.yaw];
  const headPoint = (p) => {  // the heading handle: ahead of the car's front, on its axis
    const veh = scenario.vehicle, reach = veh.length - veh.rear_overhang + 0.6;
    return [p.x + reach * Math.cos(p.yaw), p.y + reach * Math.sin(p.yaw)];
  };
  function inside(poly, [x, y]) {
    let hit = false;
    for (let i = 0, j = poly.length - 1; i < poly.length; j = i++) {
      const [xi, yi] = poly[i], [xj, yj] = poly[j];
      if ((yi > y) !== (yj > y) && x < ((xj - xi) * (y - yi)) / (yj - yi) + xi) hit = !hit;
    }
    return hit;
  }

  const world = new V.WorldCanvas($("world"), (wc) => {
    V.drawLot(wc, scenario, layers);
    if (state.plan && !drag) V.drawPlan(wc, state.plan, layers);
    V.drawEnds(wc, scenario);
    for (const p of [scenario.start, scenario.goal]) {
      const [hx, hy] = wc.toScreen(...headPoint(p)), ctx = wc.ctx;
      ctx.beginPath(); ctx.arc(hx, hy, HANDLE_PX * 0.7, 0, 2 * Math.PI);
      ctx.fillStyle = p === scenario.start ? "#000" : "green"; ctx.globalAlpha = 0.7; ctx.fill(); ctx.globalAlpha = 1;
    }
    if (state.tl && !drag) {
      const at = V.poseAt(state.tl, state.t), v = state.tl.v[at.i];
      const forward = Math.abs(v) > 1e-9 ? v > 0 : (at.i === 0 || state.tl.v[Math.max(at.i - 1, 0)] >= 0);
      V.drawCar(wc, scenario.vehicle, at.pose, forward);
      state.car = V.footprint(scenario.vehicle, at.pose);
    }
  });
  const plots = new V.Plots($("plots"), (t) => { clock.pause(); clock.seek(t); });
  const clock = new V.Clock((t) => {
    state.t = t;
    $("slider").value = String(t);
    $("clock").textContent = state.tl ? `${t.toFixed(2)} s of ${clock.duration.toFixed(2)} s` : "no plan";
    $("play").textContent = clock.playing ? "Pause" : "Play";
    plots.t = t; plots.draw(); world.draw();
  });

  world.dragHandler = {
    active: () => drag !== null,
    down(w) {
      const scale = world.view.scale;
      for (const [key, p] of [["start", scenario.start], ["goal", scenario.goal]]) {
        const h = headPoint(p);
        if (Math.hypot(w[0] - h[0], w[1] - h[1]) * scale <= HANDLE_PX * 1.4) { drag = { kind: "turn", key }; break; }
      }
      if (!drag) {
        for (const [key, p] of [["start", scenario.start], ["goal", scenario.goal]]) {
          if (inside(V.footprint(scenario.vehicle, pose(p)), w)) { drag = { kind: "move", key, dx: p.x - w[0], dy: p.y - w[1] }; break; }
        }
      }
      if (!drag) {
        for (let i = scenario.obstacles.length - 1; i >= 0; i--) {
          if (inside(scenario.obstacles[i].polygon, w)) { drag = { kind: "obstacle", i, last: w, moved: false }; break; }
        }
      }
      if (!drag) { if (layers.selected !== null) { layers.selected = null; $("delete").disabled = true; world.draw(); } return false; }
      drag.changed = false;
      return true;
    },
    move(w) {
      if (drag.kind === "turn") {
        const p = scenario[drag.key]; p.yaw = Math.atan2(w[1] - p.y, w[0] - p.x);
      } else if (drag.kind === "move") {
        const p = scenario[drag.key]; p.x = w[0] + drag.dx; p.y = w[1] + drag.dy;
      } else {
        const dx = w[0] - drag.last[0], dy = w[1] - drag.last[1];
        for (const q of scenario.obstacles[drag.i].polygon) { q[0] += dx; q[1] += dy; }
        drag.last = w; drag.moved = true;
      }
      drag.changed = true;
      if (drag.key === "goal" || drag.kind === "obstacle") delete scenario.slot_polygon;  // the slot is no longer the drawn one
      world.draw();
    },
    up() {
      const d = drag; drag = null;
      if (d.kind === "obstacle" && !d.moved) { layers.selected = d.i; $("delete").disabled = false; world.draw(); return; }
      if (d.changed) replan(); else world.draw();
    },
  };

  function options() {
    return { method: $("method").value, stop: $("stop").value, seed: Number($("seed").value) || 0,
             time_limit_s: Number($("time-limit").value) || 2, trees: layers.targetTree || layers.rrtTree };
  }

  async function replan() {
    const t0 = performance.now();
    if (inflight) inflight.abort();
    const ctrl = new AbortController(); inflight = ctrl;
    state.pending = true; $("busy").textContent = "planning…";
    let reply, body;
    try {
      reply = await fetch("plan", { method: "POST", headers: { "content-type": "application/json" },
                                    body: JSON.stringify({ scenario, ...options() }), signal: ctrl.signal });
      body = await reply.json();
    } catch (err) {
      if (err.name === "AbortError") return;
      show(null, `server: ${err.message}`); state.pending = false; return;
    }
    if (inflight !== ctrl) return;
    inflight = null;
    if (!reply.ok) { state.errors += 1; show(null, body.error || `HTTP ${reply.status}`); }
    else show(body, "");
    requestAnimationFrame(() => {  // timed once the new plan is on screen
      state.lastLatencyMs = performance.now() - t0; state.latencies.push(state.lastLatencyMs);
      state.pending = false;
      $("busy").textContent = `last plan drawn ${state.lastLatencyMs.toFixed(0)} ms after release`;
    });
  }

  function show(plan, message) {
    state.plan = plan; state.message = message; state.car = null;
    $("message").textContent = message;
    state.tl = plan ? V.timelineOf(plan) : null;
    if (plan) {
      state.plans += 1;
      V.renderStats($("stats"), plan);
      plots.set(state.tl, (plan.trajectory && plan.trajectory.limits) || { max_steer: scenario.vehicle.max_steer_deg * Math.PI / 180 });
    } else {
      $("stats").innerHTML = ""; plots.set(null);
    }
    const dur = state.tl ? state.tl.t[state.tl.t.length - 1] : 0;
    $("slider").max = String(dur);
    clock.pause(); clock.setDuration(dur);
  }

  function setScenario(next) { scenario = next; layers.selected = null; $("delete").disabled = true; world.fit(V.extent(scenario)); replan(); }

  const lots = JSON.parse($("lots-data").textContent);
  for (const name of lots) { const o = document.createElement("option"); o.value = name; o.textContent = name; $("lot").append(o); }
  const served = JSON.parse(JSON.stringify(scenario));
  $("lot").addEventListener("change", async (e) => {
    if (!e.target.value) { setScenario(JSON.parse(JSON.stringify(served))); return; }
    const reply = await fetch(`lots/${encodeURIComponent(e.target.value)}`);
    setScenario(await reply.json());
  });
  $("add").addEventListener("click", () => {
    const cx = world.view.cx, cy = world.view.cy;
    scenario.obstacles.push({ polygon: [[cx - 1.0, cy - 1.0], [cx + 1.0, cy - 1.0], [cx + 1.0, cy + 1.0], [cx - 1.0, cy + 1.0]] });
    layers.selected = scenario.obstacles.length - 1; $("delete").disabled = false; replan();
  });
  const remove = () => {
    if (layers.selected === null) return;
    scenario.obstacles.splice(layers.selected, 1); layers.selected = null; $("delete").disabled = true; replan();
  };
  $("delete").addEventListener("click", remove);
  document.addEventListener("keydown", (e) => { if ((e.key === "Delete" || e.key === "Backspace") && e.target === document.body) remove(); });
  $("save").addEventListener("click", () => {
    const blob = new Blob([JSON.stringify(scenario, null, 1)], { type: "application/json" });
    const a = document.createElement("a"); a.href = URL.createObjectURL(blob); a.download = `${scenario.name || "scenario"}.json`;
    document.body.append(a); a.click(); a.remove();
  });
  for (const id of ["method", "stop", "seed", "time-limit"]) $(id).addEventListener("change", replan);
  $("replan").addEventListener("click", replan);
  $("slider").addEventListener("input", (e) => { const t = Number(e.target.value); clock.pause(); clock.seek(t); });
  $("play").addEventListener("click", () => (clock.playing ? clock.pause() : clock.play()));
  $("fit").addEventListener("click", () => world.fit(V.extent(scenario)));
  for (const [id, key] of [["show-target", "targetTree"], ["show-rrt", "rrtTree"], ["show-labels", "labels"]]) {
    $(id).addEventListener("change", (e) => {
      layers[key] = e.target.checked;
      const trees = state.plan && state.plan.trees && Object.keys(state.plan.trees).length;
      if (key !== "labels" && e.target.checked && !trees) replan();  // plans come without trees unless shown
      else world.draw();
    });
  }

  world.resize();
  world.fit(V.extent(scenario));
  window.parkplan = {
    state, layers,
    scenario: () => scenario,
    toScreen: (x, y) => world.toScreen(x, y),
    headPoint: (key) => headPoint(scenario[key]),
    replan, load: setScenario, seek: (t) => { clock.pause(); clock.seek(t); return state.car; },
  };
  document.body.dataset.ready = "1";
  replan();
})();
