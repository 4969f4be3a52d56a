// trussclimb's report page: summary, 3D replay (three.js), plots (uPlot) and contacts, all
// from the JSON in #report-data. window.trussclimbReport is a small hook for tests.
"use strict";
(function () {
  const errors = [];
  window.addEventListener("error", (e) => errors.push(String(e.message || e)));
  window.addEventListener("unhandledrejection", (e) => errors.push(String(e.reason)));
  const D = JSON.parse(document.getElementById("report-data").textContent);
  const hook = { errors, ready: false, data: D };
  window.trussclimbReport = hook;
  const T_END = Math.max(D.t_end, 1e-3);
  let now = 0;
  const listeners = [];
  const el = (tag, attrs, text) => {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
    if (text !== undefined) e.textContent = text;
    return e;
  };
  const fmt = (x, d) => (x === null || x === undefined ? "–" : Number(x).toFixed(d));
  const mm = (x) => (x === null || x === undefined ? "–" : (x * 1e3).toFixed(2) + " mm");

  // ---- summary ----------------------------------------------------------------------
  function verdictOf() {
    const v = D.verdict;
    if (!v || typeof v.pass !== "boolean") return ["none", "NO VERDICT"];
    return v.pass ? ["pass", "PASS"] : ["fail", "FAIL"];
  }
  function summary() {
    const h = document.getElementById("summary");
    const [cls, word] = verdictOf();
    const h1 = el("h1");
    h1.append(el("span", { class: "badge " + cls, id: "verdict" }, word), D.source);
    h.append(h1);
    const m = D.metadata || {};
    const what = [m.world && "world " + m.world, m.robot && "robot " + m.robot,
      m.seed && "seed " + m.seed, "recorded " + fmt(D.t_end, 3) + " s"].filter(Boolean);
    h.append(el("div", {}, what.join(" · ")));
    if (!D.complete) {
      const why = D.truncated
        ? "the file is cut after " + fmt(D.t_end, 3) + " s" + (D.stopped_by ? " (" + D.stopped_by + ")" : "")
        : "the recorder did not finish it (the run stopped early)";
      h.append(el("div", { class: "banner", id: "incomplete" },
        "Incomplete recording: " + why + ". Shown as far as it goes."));
    }
    h.append(stepTable());
    if (m.command_line) h.append(el("div", { class: "hint" }, m.command_line));
  }
  function stepTable() {
    const t = el("table", { id: "steps" });
    const head = el("tr");
    for (const c of ["step", "gait", "time (s)", "verdict", "min clearance", "max grasp error", "contacts"])
      head.append(el("th", {}, c));
    t.append(head);
    const reports = (D.verdict && D.verdict.steps) || [];
    for (const s of D.steps) {
      const r = reports.find((x) => x.step === s.id) || {};
      const row = el("tr");
      const cells = [s.id, s.gait, fmt(s.start, 3) + " – " + (s.end === null ? "…" : fmt(s.end, 3)),
        s.verdict || (s.end === null ? "cut" : "–"),
        r.clearance ? mm(r.clearance.min_m) : "–",
        r.tracking ? mm(r.tracking.max_grasp_position_error_m) : "–",
        r.contacts ? String(r.contacts.length) : String(D.contacts.filter((c) => c.step === s.id).length)];
      for (const c of cells) row.append(el("td", {}, c));
      t.append(row);
    }
    const climb = D.verdict && D.verdict.climb;
    if (climb && typeof climb === "object") {
      const row = el("tr");
      row.append(el("td", { colspan: 7 }, "climb: " + JSON.stringify(climb).slice(0, 300)));
      t.append(row);
    }
    return t;
  }

  // ---- time ---------------------------------------------------------------------------
  function setTime(t) {
    now = Math.min(Math.max(Number(t) || 0, 0), T_END);
    slider.value = String(now);
    document.getElementById("clock").textContent = now.toFixed(3) + " s";
    for (const f of listeners) f(now);
  }
  const slider = document.getElementById("slider");
  slider.max = String(T_END);
  slider.addEventListener("input", () => setTime(Number(slider.value)));
  let playing = false, lastFrame = 0;
  const playBtn = document.getElementById("play");
  const speed = document.getElementById("speed");
  function tick(ts) {
    if (!playing) return;
    const dt = lastFrame ? (ts - lastFrame) / 1000 : 0;
    lastFrame = ts;
    let t = now + dt * Number(speed.value);
    if (t >= T_END) { t = T_END; playing = false; playBtn.textContent = "Play"; }
    setTime(t);
    if (playing) requestAnimationFrame(tick);
  }
  playBtn.addEventListener("click", () => {
    playing = !playing;
    playBtn.textContent = playing ? "Pause" : "Play";
    if (playing) {
      if (now >= T_END) setTime(0);
      lastFrame = 0;
      requestAnimationFrame(tick);
    }
  });

  // ---- contacts -------------------------------------------------------------------------
  function contacts() {
    const tl = document.getElementById("timeline");
    const list = document.getElementById("contact-list");
    const nowBar = el("div", { class: "now" });
    tl.append(nowBar);
    listeners.push((t) => { nowBar.style.left = (100 * t / T_END) + "%"; });
    if (!D.contacts.length) {
      list.append(el("p", { id: "no-contacts" }, "No contact in the recording."));
      return;
    }
    const table = el("table");
    const head = el("tr");
    for (const c of ["#", "time (s)", "step", "link", "with", "deepest", "messages"]) head.append(el("th", {}, c));
    table.append(head);
    const select = (i) => {
      document.querySelectorAll(".selected").forEach((e) => e.classList.remove("selected"));
      document.querySelectorAll('[data-index="' + i + '"]').forEach((e) => e.classList.add("selected"));
      setTime(D.contacts[i].t0);
    };
    D.contacts.forEach((c, i) => {
      const title = c.link + " with " + c.other + " at " + fmt(c.t0, 3) + " s";
      const entry = el("div", { class: "tl-entry", "data-index": i, "data-t": c.t0, title });
      entry.style.left = (100 * c.t0 / T_END) + "%";
      entry.style.width = (100 * (c.t1 - c.t0) / T_END) + "%";
      entry.addEventListener("click", () => select(i));
      tl.append(entry);
      const row = el("tr", { class: "contact-row", "data-index": i });
      for (const v of [c.index, fmt(c.t0, 3), c.step, c.link, c.other, mm(c.max_depth), c.count])
        row.append(el("td", {}, String(v)));
      row.addEventListener("click", () => select(i));
      table.append(row);
    });
    list.append(table);
    if (D.contact_messages > 0)
      list.append(el("p", { class: "hint" }, D.contact_messages + " contact messages in " +
        D.contacts.length + " runs (one per step, link and other side, split by gaps over 50 ms)."));
  }

  // ---- plots ----------------------------------------------------------------------------
  const plots = {};
  const PALETTE = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22"];
  function cursorPlugin() {
    return {
      hooks: {
        draw: (u) => {
          const x = u.valToPos(now, "x", true);
          const ctx = u.ctx;
          ctx.save();
          ctx.strokeStyle = "#2952a3";
          ctx.lineWidth = 2;
          ctx.beginPath();
          ctx.moveTo(x, u.bbox.top);
          ctx.lineTo(x, u.bbox.top + u.bbox.height);
          ctx.stroke();
          ctx.restore();
        },
      },
    };
  }
  function plot(id, s, style, axes) {
    const div = document.getElementById(id);
    div.dataset.points = String(s.t.length);
    div.dataset.recorded = String(s.recorded);
    if (!s.t.length) { div.textContent = "No samples recorded."; return; }
    const series = [{ label: "t (s)" }].concat(s.series.map((x, i) => Object.assign({ label: x[0] }, style(x[0], i))));
    const opts = {
      width: Math.max(div.clientWidth, 400), height: 220,
      scales: { x: { time: false } }, series, axes, plugins: [cursorPlugin()],
      legend: { live: true },
    };
    if (axes.length > 2) opts.scales.rad = {};
    const u = new uPlot(opts, [s.t].concat(s.series.map((x) => x[1])), div);
    u.over.addEventListener("click", () => {
      if (u.cursor.left >= 0) setTime(u.posToVal(u.cursor.left, "x"));
    });
    plots[id] = u;
    listeners.push(() => u.redraw(false, false));
  }
  function allPlots() {
    const mAxis = (label) => ({ label, values: (u, v) => v.map((x) => (x * 1e3).toFixed(1)) });
    plot("plot-clearance", D.clearance, (name, i) => ({
      stroke: i === 0 ? "#000" : PALETTE[(i - 1) % PALETTE.length], width: i === 0 ? 2.5 : 1,
      value: (u, v) => mm(v),
    }), [{ label: "t (s)" }, mAxis("clearance (mm)")]);
    plot("plot-joints", D.joints, (name, i) => ({
      stroke: PALETTE[Math.floor(i / 2) % PALETTE.length], width: i % 2 ? 2.5 : 1,
      dash: i % 2 ? undefined : [4, 3], value: (u, v) => fmt(v, 4),
    }), [{ label: "t (s)" }, { label: "position (rad)" }]);
    // The grasp position error is recorded in metres and read in millimetres, as its axis.
    plot("plot-tracking", D.tracking, (name, i) => (name.includes("(m)") ? {
      stroke: PALETTE[i], width: 1.5, scale: "y", label: name.replace("(m)", "(mm)"),
      value: (u, v) => mm(v),
    } : {
      stroke: PALETTE[i], width: 1.5, scale: "rad",
      value: (u, v) => (v === null ? "–" : Number(v).toExponential(2)),
    }), [{ label: "t (s)" }, mAxis("grasp position error (mm)"),
      { label: "error (rad)", scale: "rad", side: 1, grid: { show: false },
        values: (u, v) => v.map((x) => Number(x).toPrecision(2)) }]);
  }

  // ---- 3D -------------------------------------------------------------------------------
  const view = { markers: [], groups: [] };
  function quatSlerp(T, a, b, f) {
    const q = new T.Quaternion(a[3], a[4], a[5], a[6]);
    return q.slerp(new T.Quaternion(b[3], b[4], b[5], b[6]), f);
  }
  function mesh(T, s, material) {
    let g;
    if (s.kind === "cube") g = new T.BoxGeometry(s.size[0], s.size[1], s.size[2]);
    else if (s.kind === "cylinder") {
      g = new T.CylinderGeometry(s.size[0] / 2, s.size[0] / 2, s.size[2], 24);
      g.rotateX(Math.PI / 2); // three's cylinders run along y, the recording's along z
    } else g = new T.SphereGeometry(s.size[0] / 2, 16, 12);
    const m = new T.Mesh(g, material);
    m.position.set(s.pose[0], s.pose[1], s.pose[2]);
    m.quaternion.set(s.pose[3], s.pose[4], s.pose[5], s.pose[6]);
    return m;
  }
  function poseAt(k, t) {
    const R = D.replay, n = R.t.length;
    if (!n) return null;
    let lo = 0, hi = n - 1;
    if (t <= R.t[0]) hi = 0;
    else if (t >= R.t[n - 1]) lo = hi = n - 1;
    else while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (R.t[mid] <= t) lo = mid; else hi = mid; }
    const p = R.pose[k];
    const a = p.slice(7 * lo, 7 * lo + 7), b = p.slice(7 * hi, 7 * hi + 7);
    const f = hi === lo ? 0 : (t - R.t[lo]) / (R.t[hi] - R.t[lo]);
    return [a, b, f];
  }
  function build3d(T) {
    const canvas = document.getElementById("canvas");
    const renderer = new T.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    const scene = new T.Scene();
    scene.background = new T.Color(0xeef1f5);
    scene.add(new T.HemisphereLight(0xffffff, 0x667788, 2.2));
    const sun = new T.DirectionalLight(0xffffff, 1.6);
    sun.position.set(3, -4, 6);
    scene.add(sun);
    const poleMat = new T.MeshLambertMaterial({ color: 0x9ea0a8 });
    const truss = new T.Group();
    for (const b of D.truss) for (const s of b.solids) truss.add(mesh(T, s, poleMat));
    scene.add(truss);
    const linkMat = new T.MeshLambertMaterial({ color: 0x3f73cc });
    const robot = new T.Group();
    D.replay.frames.forEach((name) => {
      const body = D.links.find((b) => b.id === name);
      const g = new T.Group();
      for (const s of body.solids) g.add(mesh(T, s, linkMat));
      robot.add(g);
      view.groups.push(g);
    });
    scene.add(robot);
    const pathMat = new T.LineBasicMaterial({ color: 0x19d94d });
    const paths = D.paths.map((p) => {
      const g = new T.BufferGeometry().setFromPoints(p.points.map((q) => new T.Vector3(q[0], q[1], q[2])));
      const line = new T.Line(g, pathMat);
      scene.add(line);
      return line;
    });
    const markMat = new T.MeshBasicMaterial({ color: 0xff1a1a, depthTest: false });
    for (const c of D.contacts) {
      const m = new T.Mesh(new T.SphereGeometry(0.02, 16, 12), markMat);
      m.position.set(c.point[0], c.point[1], c.point[2]);
      m.renderOrder = 10;
      scene.add(m);
      view.markers.push(m);
    }
    const camera = new T.PerspectiveCamera(45, 1, 0.01, 200);
    camera.up.set(0, 0, 1);
    const orbit = fitCamera(T, truss);
    const place = () => {
      const { az, el: e, r, target } = orbit;
      camera.position.set(target.x + r * Math.cos(e) * Math.cos(az), target.y + r * Math.cos(e) * Math.sin(az), target.z + r * Math.sin(e));
      camera.lookAt(target);
    };
    const render = () => {
      const w = canvas.clientWidth, h = canvas.clientHeight;
      if (canvas.width !== Math.floor(w * renderer.getPixelRatio()) || canvas.height !== Math.floor(h * renderer.getPixelRatio())) {
        renderer.setSize(w, h, false);
        camera.aspect = w / Math.max(h, 1);
        camera.updateProjectionMatrix();
      }
      place();
      renderer.render(scene, camera);
    };
    const update = (t) => {
      view.groups.forEach((g, k) => {
        const at = poseAt(k, t);
        if (!at) return;
        const [a, b, f] = at;
        g.position.set(a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2]));
        g.quaternion.copy(quatSlerp(T, a, b, f));
      });
      let shown = -1;
      D.paths.forEach((p, i) => { if (p.t <= t + 1e-9) shown = i; });
      paths.forEach((l, i) => { l.visible = i === shown; });
      view.markers.forEach((m, i) => { m.visible = D.contacts[i].t0 <= t + 1e-9; });
      render();
    };
    orbitControls(canvas, orbit, render);
    listeners.push(update);
    window.addEventListener("resize", render);
    view.camera = camera;
    view.canvas = canvas;
    view.robot = robot;
    view.T = T;
    view.render = render;
  }
  // Frames where the robot goes: every recorded link position, the paths and the contacts,
  // with room around them (the whole truss when nothing moves).
  function fitCamera(T, truss) {
    const box = new T.Box3();
    for (const p of D.replay.pose) for (let i = 0; i < p.length; i += 7) box.expandByPoint(new T.Vector3(p[i], p[i + 1], p[i + 2]));
    for (const p of D.paths) for (const q of p.points) box.expandByPoint(new T.Vector3(q[0], q[1], q[2]));
    for (const c of D.contacts) box.expandByPoint(new T.Vector3(c.point[0], c.point[1], c.point[2]));
    if (box.isEmpty()) box.expandByObject(truss);
    else box.expandByScalar(0.35);
    const target = box.isEmpty() ? new T.Vector3() : box.getCenter(new T.Vector3());
    const size = box.isEmpty() ? 2 : box.getSize(new T.Vector3()).length();
    return { az: -Math.PI / 3, el: 0.45, r: Math.max(size, 0.5) * 1.25, target };
  }
  function orbitControls(canvas, orbit, render) {
    let drag = null;
    canvas.addEventListener("pointerdown", (e) => { drag = [e.clientX, e.clientY]; canvas.setPointerCapture(e.pointerId); });
    canvas.addEventListener("pointerup", () => { drag = null; });
    canvas.addEventListener("pointermove", (e) => {
      if (!drag) return;
      orbit.az -= (e.clientX - drag[0]) * 0.008;
      orbit.el = Math.min(1.5, Math.max(-1.5, orbit.el + (e.clientY - drag[1]) * 0.008));
      drag = [e.clientX, e.clientY];
      render();
    });
    canvas.addEventListener("wheel", (e) => {
      e.preventDefault();
      orbit.r *= Math.exp(e.deltaY * 0.001);
      render();
    }, { passive: false });
  }
  // Page-pixel position of a world point (CSS px, relative to the page's viewport).
  function screenOf(v) {
    const p = v.clone().project(view.camera);
    const r = view.canvas.getBoundingClientRect();
    return { x: r.left + (p.x + 1) / 2 * r.width, y: r.top + (1 - p.y) / 2 * r.height, inView: Math.abs(p.x) <= 1 && Math.abs(p.y) <= 1 && p.z <= 1 };
  }
  async function load3d() {
    const src = document.getElementById("three-src").textContent;
    const url = URL.createObjectURL(new Blob([src], { type: "text/javascript" }));
    try {
      const T = await import(url);
      build3d(T);
    } catch (e) {
      document.getElementById("view-note").textContent = "3D view unavailable: " + e;
      throw e;
    } finally {
      URL.revokeObjectURL(url);
    }
  }

  // ---- test hook --------------------------------------------------------------------------
  Object.assign(hook, {
    setTime,
    time: () => now,
    pointCounts: () => Object.fromEntries(Object.entries(plots).map(([k, u]) => [k, u.data[0].length])),
    markerWorld: (i) => view.markers[i] && view.markers[i].position.toArray(),
    markerScreen: (i) => view.markers[i] && Object.assign(screenOf(view.markers[i].position), { visible: view.markers[i].visible }),
    robotScreenBox: () => {
      const box = new view.T.Box3().setFromObject(view.robot);
      let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
      for (let k = 0; k < 8; k++) {
        const c = new view.T.Vector3(k & 1 ? box.max.x : box.min.x, k & 2 ? box.max.y : box.min.y, k & 4 ? box.max.z : box.min.z);
        const s = screenOf(c);
        x0 = Math.min(x0, s.x); y0 = Math.min(y0, s.y); x1 = Math.max(x1, s.x); y1 = Math.max(y1, s.y);
      }
      return { x0, y0, x1, y1 };
    },
  });

  summary();
  contacts();
  allPlots();
  load3d().then(() => {
    setTime(0);
    hook.ready = true;
  }, () => { hook.ready = true; });
})();
