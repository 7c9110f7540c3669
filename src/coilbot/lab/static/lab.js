// coilbot lab: the operator page. Vanilla JS and canvas; everything comes from this server.
"use strict";
(() => {
  const token = new URLSearchParams(location.search).get("token") || "";
  const auth = "token=" + encodeURIComponent(token);
  const $ = (id) => document.getElementById(id);
  const COLOURS = ["#ffd400", "#00e5ff", "#ff6d00", "#76ff03", "#ff4081", "#b388ff"];
  const HISTORY = 240;
  const PICK_PX = 14;  // a click this close (frame pixels) to a waypoint picks it

  // State the tests and the benchmark read.
  const lab = window.coilbotLab = {
    connected: false, connects: 0, instance: null, you: null, controller: null, viewers: 0,
    config: null, state: null, framesDrawn: 0, fps: 0, lastAck: null, lastError: null,
    estopClickedAt: null, estopReply: null,
  };
  let ws = null, retryMs = 300, image = null, decoding = false, queued = null, hover = null;
  const history = { offset: [], period: [], work: [] };
  const frameTimes = [];

  // -- connection -------------------------------------------------------------------
  function connect() {
    const proto = location.protocol === "https:" ? "wss" : "ws";
    ws = new WebSocket(`${proto}://${location.host}/ws?${auth}`);
    ws.binaryType = "blob";
    ws.onopen = () => { retryMs = 300; lab.connects += 1; setConnected(true); };
    ws.onclose = () => {
      ws = null;
      setConnected(false);
      setTimeout(connect, retryMs);
      retryMs = Math.min(retryMs * 1.6, 3000);
    };
    ws.onmessage = (ev) => {
      if (typeof ev.data === "string") onText(JSON.parse(ev.data));
      else onFrame(ev.data);
    };
  }

  function setConnected(ok) {
    lab.connected = ok;
    $("conn").textContent = ok ? "connected" : "disconnected, reconnecting…";
    $("conn").className = ok ? "ok" : "bad";
    if (!ok) { lab.controller = null; showRole(); }
  }

  function send(doc) {
    if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(doc));
    else note("not connected: command not sent", true);
  }

  function onText(doc) {
    if (doc.type === "hello") {
      lab.you = doc.you; lab.instance = doc.instance; lab.config = doc.config;
      setup(doc.config); roles(doc);
    } else if (doc.type === "roles") roles(doc);
    else if (doc.type === "state") showState(doc);
    else if (doc.type === "ack") { lab.lastAck = doc; note(`${doc.command}: ok`); }
    else if (doc.type === "error") { lab.lastError = doc; note(`refused: ${doc.error}`, true); }
  }

  function onFrame(blob) {
    if (decoding) { queued = blob; return; }  // keep only the newest frame
    decoding = true;
    createImageBitmap(blob).then((bmp) => {
      if (image) image.close();
      image = bmp;
      drawCamera();
      countFrame();
    }).catch(() => {}).finally(() => {
      decoding = false;
      if (queued) { const b = queued; queued = null; onFrame(b); }
    });
  }

  function countFrame() {
    const now = performance.now();
    lab.framesDrawn += 1;
    frameTimes.push(now);
    while (frameTimes.length && now - frameTimes[0] > 2000) frameTimes.shift();
    lab.fps = frameTimes.length > 1 ? (frameTimes.length - 1) / ((now - frameTimes[0]) / 1000) : 0;
    $("fps").textContent = `${lab.fps.toFixed(1)} frames/s`;
  }

  // -- roles and controls -------------------------------------------------------------
  function roles(doc) { lab.controller = doc.controller; lab.viewers = doc.viewers; showRole(); }

  function showRole() {
    const mine = lab.controller !== null && lab.controller === lab.you;
    const who = lab.controller === null ? "nobody controls" : mine ? "you control" : `viewer ${lab.controller} controls`;
    $("role").textContent = `viewer ${lab.you ?? "?"} · ${who} · ${lab.viewers} watching`;
    for (const b of document.querySelectorAll(".ctl")) b.disabled = !mine;
    $("release").disabled = !mine;
    $("claim").disabled = mine;
  }

  function setup(cfg) {
    const cam = $("camera");
    cam.width = cfg.frame[0]; cam.height = cfg.frame[1];
    const sel = $("robot");
    sel.textContent = "";
    for (let k = 0; k < cfg.robots; k++) sel.add(new Option(`R${k}`, String(k)));
    $("limit").textContent = cfg.total_limit_a;
    $("total-meter").max = cfg.total_limit_a;
  }

  // -- state ---------------------------------------------------------------------------
  function showState(st) {
    lab.state = st;
    $("mode").textContent = st.mode;
    $("mode").className = "mode " + st.mode;
    $("message").textContent = st.message;
    if (st.estop) showEstop(st.estop);
    showRobots(st.robots);
    drawHeat(st);
    push(history.offset, st.robots.map((r) => r.offset_mm));
    push(history.period, [st.timing.period_ms]);
    push(history.work, [st.timing.work_ms]);
    drawPlot($("plot-error"), [history.offset], [COLOURS]);
    drawPlot($("plot-timing"), [history.period, history.work], [["#7cf"], ["#fb6"]]);
    showRun(st.run);
  }

  function push(series, values) { series.push(values); if (series.length > HISTORY) series.shift(); }

  function showRobots(robots) {
    const body = $("robots").tBodies[0];
    while (body.rows.length > robots.length) body.deleteRow(-1);
    robots.forEach((r, k) => {
      const row = body.rows[k] || body.insertRow();
      row.id = `robot-${r.robot}`;
      const cells = [`R${r.robot}`, r.state ?? "—", r.goal ?? "—", r.status,
        r.offset_mm === null ? "—" : r.offset_mm.toFixed(3)];
      while (row.cells.length < cells.length) row.insertCell();
      cells.forEach((v, i) => { row.cells[i].textContent = v; });
      row.cells[0].style.color = COLOURS[k % COLOURS.length];
      row.cells[3].className = "status " + r.status;
    });
  }

  function showEstop(info) {
    $("estop-info").textContent = info.acked
      ? `ALL_OFF acknowledged by the board in ${info.ack_ms} ms; ${info.energised_coils} coils energised`
      : `emergency stop NOT acknowledged: ${info.error}`;
  }

  function showRun(run) {
    $("run").textContent = run.steps ? `run ${run.id}: ${run.steps} steps${run.finished ? ", finished" : ""}` : "no run yet";
    for (const [id, path] of [["csv", "run.csv"], ["video", "run.avi"]]) {
      $(id).hidden = !run.steps;
      $(id).href = `/api/${path}?${auth}`;
    }
  }

  // -- drawing -------------------------------------------------------------------------
  function waypointPixel(n) { const w = lab.config.waypoints[n - 1]; return [w[1], w[2]]; }

  function drawCamera() {
    const cam = $("camera"), ctx = cam.getContext("2d");
    ctx.drawImage(image, 0, 0, cam.width, cam.height);
    if (!lab.config) return;
    ctx.fillStyle = "rgba(255,255,255,0.25)";
    for (const [, u, v] of lab.config.waypoints) ctx.fillRect(u - 1, v - 1, 2, 2);
    if (hover) { ctx.strokeStyle = "#fff"; circle(ctx, ...waypointPixel(hover), 6); ctx.stroke(); }
    const st = lab.state;
    if (!st) return;
    st.robots.forEach((r, k) => drawRobot(ctx, r, COLOURS[k % COLOURS.length]));
  }

  function drawRobot(ctx, r, colour) {
    ctx.lineWidth = 2;
    ctx.strokeStyle = colour; ctx.fillStyle = colour;
    if (r.path.length > 1) {
      ctx.setLineDash([5, 4]);
      ctx.beginPath();
      r.path.forEach((s, i) => { const [u, v] = waypointPixel(s); if (i) ctx.lineTo(u, v); else ctx.moveTo(u, v); });
      ctx.stroke();
      ctx.setLineDash([]);
    }
    if (r.goal !== null) {
      const [u, v] = waypointPixel(r.goal);
      ctx.beginPath(); ctx.moveTo(u - 7, v - 7); ctx.lineTo(u + 7, v + 7); ctx.moveTo(u + 7, v - 7); ctx.lineTo(u - 7, v + 7);
      ctx.stroke();
      ctx.fillText(`goal ${r.goal}`, u + 9, v - 6);
    }
    if (r.pixel) {
      const [u, v] = r.pixel;
      circle(ctx, u, v, 13); ctx.stroke();
      ctx.font = "12px system-ui";
      ctx.fillText(`R${r.robot} · ${r.state}${r.status === "reached" ? " · reached" : ""}`, u + 15, v + 4);
    }
  }

  function circle(ctx, u, v, radius) { ctx.beginPath(); ctx.arc(u, v, radius, 0, 2 * Math.PI); }

  function drawHeat(st) {
    const cfg = lab.config;
    if (!cfg) return;
    const c = $("heat"), ctx = c.getContext("2d"), n = cfg.n, pad = 6;
    const cell = (c.width - 2 * pad) / n;
    ctx.fillStyle = "#0d2a12"; ctx.fillRect(0, 0, c.width, c.height);
    for (let i = 0; i < n; i++) {
      for (let j = 0; j < n; j++) {
        const a = st.currents[i * n + j] / cfg.coil_limit_a;
        const m = Math.min(1, Math.abs(a));
        ctx.fillStyle = a > 0 ? `rgb(${60 + 195 * m},${60 - 40 * m},${40 - 20 * m})`
          : a < 0 ? `rgb(${40 - 20 * m},${60 + 60 * m},${60 + 195 * m})` : "#2b3a2e";
        ctx.fillRect(pad + j * cell + 1, pad + i * cell + 1, cell - 2, cell - 2);
      }
    }
    ctx.strokeStyle = "#c8a060"; ctx.lineWidth = 2;
    ctx.strokeRect(pad - 1, pad - 1, n * cell + 2, n * cell + 2);
    $("total").textContent = st.total_current_a.toFixed(2);
    $("total-meter").value = st.total_current_a;
  }

  function drawPlot(c, seriesList, colourLists) {
    const ctx = c.getContext("2d"), w = c.width, h = c.height;
    ctx.fillStyle = "#111"; ctx.fillRect(0, 0, w, h);
    let top = 0;
    for (const s of seriesList) for (const vals of s) for (const v of vals) if (v !== null && v > top) top = v;
    top = top > 0 ? top * 1.1 : 1;
    seriesList.forEach((s, k) => {
      const width = s[0] ? s[0].length : 0;
      for (let j = 0; j < width; j++) {
        ctx.strokeStyle = colourLists[k][j % colourLists[k].length];
        ctx.beginPath();
        let started = false;
        s.forEach((vals, i) => {
          const v = vals[j];
          if (v === null || v === undefined) { started = false; return; }
          const x = (i / (HISTORY - 1)) * w, y = h - (v / top) * (h - 4) - 2;
          if (started) ctx.lineTo(x, y); else { ctx.moveTo(x, y); started = true; }
        });
        ctx.stroke();
      }
    });
    ctx.fillStyle = "#9aa"; ctx.font = "10px system-ui";
    ctx.fillText(top.toPrecision(3), 2, 10);
  }

  // -- input ---------------------------------------------------------------------------
  function framePoint(ev) {
    const cam = $("camera"), rect = cam.getBoundingClientRect();
    return [(ev.clientX - rect.left) * cam.width / rect.width, (ev.clientY - rect.top) * cam.height / rect.height];
  }

  function nearestWaypoint(u, v) {
    if (!lab.config) return null;
    let best = null, bestD = PICK_PX * PICK_PX;
    for (const [n, wu, wv] of lab.config.waypoints) {
      const d = (wu - u) ** 2 + (wv - v) ** 2;
      if (d < bestD) { best = n; bestD = d; }
    }
    return best;
  }

  function robot() { return Number($("robot").value || 0); }

  $("camera").addEventListener("click", (ev) => {
    const n = nearestWaypoint(...framePoint(ev));
    if (n === null) { note("no waypoint there: click closer to a dot"); return; }
    send({ type: "goal", robot: robot(), waypoint: n });
  });
  $("camera").addEventListener("mousemove", (ev) => { hover = nearestWaypoint(...framePoint(ev)); });
  $("camera").addEventListener("mouseleave", () => { hover = null; });
  $("claim").onclick = () => send({ type: "claim" });
  $("release").onclick = () => send({ type: "release" });
  $("start").onclick = () => send({ type: "start" });
  $("pause").onclick = () => send({ type: "pause" });
  $("reset").onclick = () => send({ type: "reset" });
  for (const b of document.querySelectorAll("[data-action]")) {
    b.onclick = () => send({ type: "jog", robot: robot(), action: b.dataset.action });
  }

  // The emergency stop: its own HTTP request, sent on the first touch of the button (or Esc).
  let lastStop = 0;
  async function emergencyStop() {
    const now = performance.now();
    if (now - lastStop < 300) return;  // pointerdown and its click are one press
    lastStop = now;
    lab.estopClickedAt = performance.timeOrigin + now;
    try {
      const reply = await fetch(`/api/estop?${auth}`, { method: "POST", cache: "no-store", keepalive: true });
      const info = await reply.json();
      lab.estopReply = info;
      if (reply.ok) showEstop(info); else note(`emergency stop refused: ${info.detail}`, true);
    } catch (err) {
      note(`emergency stop request failed (${err}); the board watchdog switches coils off if the host is gone`, true);
    }
  }
  $("estop").addEventListener("pointerdown", emergencyStop);
  $("estop").addEventListener("click", emergencyStop);
  document.addEventListener("keydown", (ev) => { if (ev.key === "Escape") emergencyStop(); });

  function note(text, bad = false) {
    const li = document.createElement("li");
    li.textContent = `${new Date().toLocaleTimeString()} ${text}`;
    if (bad) li.className = "bad";
    const log = $("log");
    log.prepend(li);
    while (log.children.length > 30) log.lastChild.remove();
  }

  showRole();
  connect();
})();
