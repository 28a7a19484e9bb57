// The viewer page (parkplan view): one plan, played and scrubbed. State for tests: window.parkplan.
"use strict";
(function () {
  const V = window.ParkplanView;
  const plan = JSON.parse(document.getElementById("plan-data").textContent);
  const sc = plan.scenario;
  const tl = V.timelineOf(plan);
  const layers = { targetTree: false, rrtTree: false, labels: false };
  const state = { t: 0, car: null, pose: null, duration: tl ? tl.t[tl.t.length - 1] : 0, playing: false,
                  timed: tl ? tl.timed : false, frames: 0 };
  const $ = (id) => document.getElementById(id);

  const world = new V.WorldCanvas($("world"), (wc) => {
    V.drawLot(wc, sc, layers);
    V.drawPlan(wc, plan, layers);
    V.drawEnds(wc, sc);
    if (tl) {
      const at = V.poseAt(tl, state.t);
      const v = tl.v[at.i], forward = Math.abs(v) > 1e-9 ? v > 0 : (at.i === 0 || tl.v[Math.max(at.i - 1, 0)] >= 0);
      V.drawCar(wc, sc.vehicle, at.pose, forward);
      state.pose = at.pose; state.car = V.footprint(sc.vehicle, at.pose); state.forward = forward;
      state.index = at.i;
    }
    state.frames += 1;
  });
  const plots = new V.Plots($("plots"), (t) => { clock.pause(); clock.seek(t); });
  const clock = new V.Clock((t) => {
    state.t = t; state.playing = clock.playing;
    $("slider").value = String(t);
    $("clock").textContent = `${t.toFixed(2)} s of ${state.duration.toFixed(2)} s`;
    $("play").textContent = clock.playing ? "Pause" : "Play";
    plots.t = t; plots.draw();
    if (tl) {
      const at = V.poseAt(tl, t), i = at.i;
      $("readout").textContent = `speed ${tl.v[i].toFixed(2)} m/s, steering ${(tl.steer[i] * 180 / Math.PI).toFixed(1)} deg` +
        (tl.timed ? "" : " (path played at 1 m/s: the plan has no trajectory)");
    }
    world.draw();
  });

  $("slider").max = String(state.duration);
  $("slider").addEventListener("input", (e) => { const t = Number(e.target.value); clock.pause(); clock.seek(t); });
  $("play").addEventListener("click", () => (clock.playing ? clock.pause() : clock.play()));
  $("rate").addEventListener("change", (e) => { clock.rate = Number(e.target.value); });
  $("fit").addEventListener("click", () => world.fit(V.extent(sc)));
  for (const [id, key] of [["show-target", "targetTree"], ["show-rrt", "rrtTree"], ["show-labels", "labels"]]) {
    $(id).addEventListener("change", (e) => { layers[key] = e.target.checked; world.draw(); });
  }
  V.renderStats($("stats"), plan);
  world.resize();
  world.fit(V.extent(sc));
  plots.set(tl, (plan.trajectory && plan.trajectory.limits) || { max_steer: sc.vehicle.max_steer_deg * Math.PI / 180 });
  clock.setDuration(state.duration);

  window.parkplan = {
    state, layers, plan,
    seek: (t) => { clock.pause(); clock.seek(t); return state.car; },
    play: () => clock.play(),
    pause: () => clock.pause(),
    toScreen: (x, y) => world.toScreen(x, y),
  };
  document.body.dataset.ready = "1";
})();
