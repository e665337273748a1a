// pennaview view: the page. Plain JavaScript, no build step, nothing fetched from elsewhere.
"use strict";
(function () {
  const TOKEN = new URLSearchParams(location.search).get("token") || "";
  const $ = (id) => document.getElementById(id);
  const SVGNS = "http://www.w3.org/2000/svg";
  const url = (path, params) => {
    const q = new URLSearchParams(params || {});
    q.set("token", TOKEN);
    return path + "?" + q.toString();
  };

  const S = {                       // the page's state (window.pennaview.state, for tests too)
    info: null, frame: 0, roi: null, rise: "auto", shown: null, seq: 0, shownSeq: 0,
    records: [], generation: 0, tracked: null, playing: false, loading: false,
    inFlight: false, pending: null, done: false, plots: {}, lastTrackedN: -1,
  };
  window.pennaview = { state: S };

  // -- numbers --------------------------------------------------------------------------
  const fmt = (v, d) => (v === null || v === undefined || !isFinite(v) ? "n/a" : Number(v).toFixed(d));
  function renderNumbers(m, warnings) {
    const mm = (px, v) => (v === null || v === undefined ? "" : " = " + fmt(v, 2) + " mm");
    const rows = m ? [
      ["fascicle angle", "fascicle_angle_deg", fmt(m.fascicle_angle_deg, 2) + " deg"],
      ["pennation angle", "pennation_angle_deg", fmt(m.pennation_angle_deg, 2) + " deg"],
      ["superficial aponeurosis", "superficial_aponeurosis_angle_deg", fmt(m.superficial_aponeurosis_angle_deg, 2) + " deg"],
      ["deep aponeurosis", "deep_aponeurosis_angle_deg", fmt(m.deep_aponeurosis_angle_deg, 2) + " deg"],
      ["thickness", "thickness_px", fmt(m.thickness_px, 1) + " px" + mm(m.thickness_px, m.thickness_mm)],
      ["fascicle length", "fascicle_length_px", fmt(m.fascicle_length_px, 1) + " px" + mm(m.fascicle_length_px, m.fascicle_length_mm)],
      ["fascicles rise", "fascicles_rise", m.fascicles_rise + " (" + m.rise_source + ")"],
      ["region", "roi", m.roi.join(",")],
      ["quality (0..1)", "quality", fmt(m.quality, 2)],
    ] : [];
    const tb = $("numbers").tBodies[0];
    tb.textContent = "";
    for (const [label, key, text] of rows) {
      const tr = tb.insertRow();
      tr.insertCell().textContent = label;
      const td = tr.insertCell();
      td.className = "v"; td.id = "v-" + key; td.textContent = text;
      const raw = m[key];
      td.dataset.value = raw === null || raw === undefined ? "" : String(raw);
    }
    const ul = $("warnings");
    ul.textContent = "";
    for (const w of warnings || []) { const li = document.createElement("li"); li.textContent = w; ul.appendChild(li); }
    if (!m && !(warnings || []).length) { const li = document.createElement("li"); li.textContent = "no measurement for this frame yet"; ul.appendChild(li); }
  }

  // The loop's own warnings (a run's, as `cine` prints them), whatever frame is shown.
  function renderRunWarnings(warnings) {
    if (S.runWarnings && S.runWarnings.join("\n") === warnings.join("\n")) return;
    S.runWarnings = warnings.slice();
    const ul = $("run-warnings");
    ul.textContent = "";
    for (const w of warnings) { const li = document.createElement("li"); li.textContent = "loop: " + w; ul.appendChild(li); }
  }

  // -- overlay --------------------------------------------------------------------------
  function el(tag, attrs, parent) {
    const e = document.createElementNS(SVGNS, tag);
    for (const k in attrs) e.setAttribute(k, attrs[k]);
    if (parent) parent.appendChild(e);
    return e;
  }
  const strokeW = () => Math.max(1.5, S.info.width / 350);
  function drawRegion() {
    const g = $("layer-region");
    g.textContent = "";
    if (!S.roi) return;
    const [x, y, w, h] = S.roi, sw = strokeW(), hs = 4 * sw;
    el("rect", { x, y, width: w, height: h, class: "roi", id: "roi-rect", "stroke-width": sw }, g);
    // corner handles drawn inside the region, so that one at the image's edge can still be grabbed
    for (const [name, cx, cy] of [["nw", x, y], ["ne", x + w - 2 * hs, y], ["sw", x, y + h - 2 * hs], ["se", x + w - 2 * hs, y + h - 2 * hs]]) {
      el("rect", { x: cx, y: cy, width: 2 * hs, height: 2 * hs, class: "handle " + name, id: "handle-" + name,
        "data-handle": name, "stroke-width": sw / 3 }, g);
    }
    $("roi-text").value = S.roi.join(",");
  }
  function drawGeometry(geo) {
    const ap = $("layer-aponeuroses"), fa = $("layer-fascicle"), se = $("layer-segments");
    ap.textContent = fa.textContent = se.textContent = "";
    if (!geo) return;
    const sw = strokeW();
    for (const [key, cls] of [["superficial", "sup"], ["deep", "deep"]]) {
      if (geo[key]) el("polyline", { points: geo[key].map((p) => p.join(",")).join(" "), class: cls, "stroke-width": 1.5 * sw, id: "line-" + key }, ap);
    }
    if (geo.fascicle) {
      const [x1, y1, x2, y2] = geo.fascicle;
      el("line", { x1, y1, x2, y2, class: "fas", "stroke-width": 1.5 * sw, id: "line-fascicle" }, fa);
    }
    for (const s of geo.segments || []) el("line", { x1: s[0], y1: s[1], x2: s[2], y2: s[3], class: "seg", "stroke-width": sw * 0.7 }, se);
  }
  function show(m, warnings, note) {
    S.shown = m;
    if (m) { S.roiShown = m.roi; if (!S.dragging) S.roi = m.roi.slice(); }
    drawRegion();
    drawGeometry(m ? m.geometry : null);
    renderNumbers(m, warnings);
    $("source-note").textContent = note || "";
    updateExportLinks();
  }

  // -- measuring ------------------------------------------------------------------------
  async function post(path, body) {
    const r = await fetch(url(path), { method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify(body) });
    const data = await r.json();
    if (!r.ok) throw new Error(data.error || r.statusText);
    return data;
  }
  // At most one measurement in flight; the latest request wins (a drag sends many).
  function requestMeasure(apply) {
    S.pending = { frame: S.frame, roi: S.roi ? S.roi.slice() : null, rise: S.rise, apply: !!apply || (S.pending && S.pending.apply) };
    pump();
  }
  async function pump() {
    if (S.inFlight || !S.pending) return;
    const req = S.pending; S.pending = null; S.inFlight = true;
    const seq = ++S.seq;
    setStatus("measuring...");
    try {
      const m = await post("/api/measure", req);
      if (seq > S.shownSeq && m.frame === S.frame) {
        S.shownSeq = seq;
        const note = S.info.kind === "loop" ? (req.apply ? "this frame alone; the loop is being measured again with this region and direction"
          : "this frame alone (single-frame measurement)") : "";
        show(m, m.warnings, note);
      }
      if (req.apply) {
        $("command").textContent = m.command;
        if (S.info.kind === "loop" && m.generation !== S.generation) resetSeries(m.generation);
      }
      setStatus("");
    } catch (e) {
      setStatus("error: " + e.message);
    } finally {
      S.inFlight = false;
      if (S.pending) pump();
      else document.body.dataset.idle = "1";
    }
  }

  // -- dragging the region ----------------------------------------------------------------
  function imagePoint(e) {
    const svg = $("overlay"), r = svg.getBoundingClientRect();
    return [(e.clientX - r.left) * S.info.width / r.width, (e.clientY - r.top) * S.info.height / r.height];
  }
  function startDrag(e) {
    const t = e.target;
    if (!S.roi || !(t.id === "roi-rect" || t.dataset.handle)) return;
    e.preventDefault();
    $("overlay").setPointerCapture(e.pointerId);
    S.dragging = { handle: t.dataset.handle || "move", start: imagePoint(e), roi: S.roi.slice() };
    document.body.dataset.idle = "0";
  }
  function moveDrag(e) {
    const d = S.dragging;
    if (!d) return;
    const [px, py] = imagePoint(e), dx = px - d.start[0], dy = py - d.start[1];
    const W = S.info.width, H = S.info.height, MIN = 16;
    let [x, y, w, h] = d.roi, x2 = x + w, y2 = y + h;
    if (d.handle === "move") {
      x = Math.min(Math.max(0, x + dx), W - w); y = Math.min(Math.max(0, y + dy), H - h); x2 = x + w; y2 = y + h;
    } else {
      if (d.handle.includes("w")) x = Math.min(Math.max(0, x + dx), x2 - MIN);
      if (d.handle.includes("e")) x2 = Math.max(Math.min(W, x2 + dx), x + MIN);
      if (d.handle.includes("n")) y = Math.min(Math.max(0, y + dy), y2 - MIN);
      if (d.handle.includes("s")) y2 = Math.max(Math.min(H, y2 + dy), y + MIN);
    }
    x = Math.round(x); y = Math.round(y);
    S.roi = [x, y, Math.round(x2) - x, Math.round(y2) - y];
    drawRegion();
    requestMeasure(S.info.kind === "still");
  }
  function endDrag(e) {
    if (!S.dragging) return;
    S.dragging = null;
    requestMeasure(true);
  }

  // -- frames of a loop -------------------------------------------------------------------------
  function frameTime(k) {
    const r = S.records[k];
    if (r && r.time_s !== null) return r.time_s;
    return S.info.frame_rate_hz ? k / S.info.frame_rate_hz : null;
  }
  function setFrame(k, opts) {
    const n = S.info.n_frames || Math.max(1, S.records.length);
    k = Math.max(0, Math.min(n - 1, k | 0));
    S.frame = k;
    $("slider").value = String(k);
    const t = frameTime(k);
    $("frame-label").textContent = "frame " + k + " / " + (n - 1) + (t === null ? "" : "  t = " + t.toFixed(3) + " s");
    S.loading = true;
    $("frame-img").src = url("/api/frame", { k });
    for (const id in S.plots) S.plots[id].setCursor(k);
    showRecord(k, opts && opts.playing);
    updateExportLinks();
  }
  function showRecord(k, playing) {
    const r = S.records[k];
    if (r) {
      S.shownSeq = S.seq;
      show(r.m, r.warnings, "frame " + k + " as the loop analysis measured it (as `cine` does)");
      if (!playing && r.m) loadSegments(k);
      return;
    }
    if (k === 0 && S.info.first && S.generation === S.info.generation) { show(S.info.first, S.info.first.warnings, "frame 0 (the loop's reference frame)"); return; }
    if (playing) { show(null, [], "not measured yet"); return; }
    requestMeasure(false);
  }
  // A loop's frames are measured without the detected segments; those of the frame shown are asked for.
  async function loadSegments(k) {
    if (!document.querySelector("#layers input[data-layer=segments]").checked) return;
    const gen = S.generation;
    try {
      const d = await (await fetch(url("/api/segments", { frame: k }))).json();
      if (S.frame !== k || S.generation !== gen || S.playing || !d.segments) return;
      const se = $("layer-segments"), sw = strokeW();
      se.textContent = "";
      for (const s of d.segments) el("line", { x1: s[0], y1: s[1], x2: s[2], y2: s[3], class: "seg", "stroke-width": sw * 0.7 }, se);
      se.dataset.frame = String(k);
    } catch (e) { /* the overlay stays without them */ }
  }
  function resetSeries(gen) {
    S.generation = gen; S.records = []; S.tracked = null; S.lastTrackedN = -1; S.done = false; S.trackedFinal = false;
    document.body.dataset.loopDone = "0";
    updatePlots();
    poll();
  }
  async function poll() {
    if (S.polling) return;
    S.polling = true;
    try {
      while (true) {
        const r = await fetch(url("/api/series", { since: S.records.length }));
        const d = await r.json();
        if (d.generation !== S.generation) { S.generation = d.generation; S.records = []; S.tracked = null; S.lastTrackedN = -1; S.trackedFinal = false; continue; }
        const before = S.records.length;
        for (const f of d.frames) S.records[f.frame] = f;
        const n = d.n_frames || S.records.length;
        if (!S.info.n_frames) $("slider").max = String(Math.max(0, S.records.length - 1));  // a video that did not say
        setStatus(d.error ? "loop analysis stopped: " + d.error
          : d.done ? "all " + S.records.length + " frames measured" : "measuring frames in the background: " + S.records.length + " / " + n);
        renderRunWarnings(d.warnings || []);
        if (S.records.length !== before) {
          if (before <= S.frame && S.frame < S.records.length && !S.dragging && !S.inFlight) showRecord(S.frame, S.playing);
          updatePlots();
          refreshTracked(false);  // not awaited: tracking a long loop takes the server seconds
        }
        if (d.done) { S.done = true; await refreshTracked(true); document.body.dataset.loopDone = "1"; break; }
        await new Promise((res) => setTimeout(res, 300));
      }
    } finally { S.polling = false; }
  }
  async function refreshTracked(final) {
    // one request at a time; while frames arrive at most every 1.5 s; once done, the complete series
    while (S.trackingInFlight) await new Promise((res) => setTimeout(res, 100));
    const now = performance.now();
    if (!final && S.trackedAt && now - S.trackedAt < 1500) return;
    if (S.lastTrackedN === S.records.length && (!final || S.trackedFinal)) return;
    S.trackingInFlight = true;
    S.trackedAt = now;
    try {
      const d = await (await fetch(url("/api/tracked"))).json();
      if (d.generation === S.generation) { S.tracked = d; S.lastTrackedN = d.n; S.trackedFinal = final && d.n === S.records.length; updatePlots(); }
    } finally { S.trackingInFlight = false; }
  }

  // -- plots ------------------------------------------------------------------------------------
  function buildPlots() {
    const box = $("plots");
    box.hidden = false;
    const scaled = S.info.mm_per_px !== null;
    const xlabel = (i) => { const t = frameTime(i); return t === null ? String(i) : t.toFixed(2) + " s"; };
    const defs = [
      ["fascicle", "fascicle angle (deg): raw dots, tracked line", "fascicle_angle_deg"],
      ["pennation", "pennation angle (deg)", "pennation_angle_deg"],
      ["thickness", "thickness (" + (scaled ? "mm" : "px") + ")", scaled ? "thickness_mm" : "thickness_px"],
      ["length", "fascicle length (" + (scaled ? "mm" : "px") + ")", scaled ? "fascicle_length_mm" : "fascicle_length_px"],
    ];
    if (S.info.compare) defs.push(["compare", "pennation (deg): measured (blue) vs model (red), from --compare", null]);
    for (const [id, title, key] of defs) {
      S.plots[id] = new window.PennaviewPlot(box, { id, title, xlabel, onClick: (f) => { pause(); setFrame(f); } });
      S.plots[id].key = key;
    }
  }
  function updatePlots() {
    const n = S.info.n_frames || S.records.length;
    const marks = [];
    for (let i = 0; i < S.records.length; i++) if (S.records[i] && S.records[i].warnings.length) marks.push(i);
    for (const id in S.plots) {
      const p = S.plots[id];
      if (id === "compare") {
        const c = S.info.compare, meas = [], pred = [];
        c.frame.forEach((f, i) => { meas[f] = c.pennation_measured_deg[i]; pred[f] = c.pennation_predicted_deg[i]; });
        p.setData(n, [{ values: meas, style: "measured" }, { values: pred, style: "predicted" }], marks);
        continue;
      }
      const raw = S.records.map((r) => (r && r.m ? r.m[p.key] : null));
      const series = [{ values: raw, style: "raw", dots: true }];
      if (S.tracked && S.tracked[p.key]) series.push({ values: S.tracked[p.key], style: "tracked" });
      p.setData(n, series, marks);
      p.setCursor(S.frame);
    }
  }

  // -- playback ------------------------------------------------------------------------------------
  function play() {
    const n = S.info.n_frames || S.records.length;
    if (S.frame >= n - 1) setFrame(0);
    S.playing = true; $("play").textContent = "Pause";
    const fps = S.info.frame_rate_hz || 25, t0 = performance.now(), f0 = S.frame;
    const step = () => {
      if (!S.playing) return;
      const target = f0 + Math.floor(((performance.now() - t0) / 1000) * fps);
      if (target >= n) { pause(); setFrame(n - 1); return; }
      if (target !== S.frame && !S.loading) setFrame(target, { playing: true });  // a slow frame is skipped, time kept
      requestAnimationFrame(step);
    };
    requestAnimationFrame(step);
  }
  function pause() {
    if (!S.playing) return;
    S.playing = false; $("play").textContent = "Play";
    showRecord(S.frame, false);
  }

  // -- exports, status ------------------------------------------------------------------------------
  function updateExportLinks() {
    $("export-json").href = url("/export/result.json");
    $("export-csv").href = url("/export/result.csv");
    $("export-xlsx").href = url("/export/result.xlsx");
    $("export-png").href = url("/export/overlay.png", { frame: S.frame });
    $("export-command").href = url("/export/command.txt");
  }
  function setStatus(text) { if (text || !S.info || S.info.kind === "still") $("status").textContent = text; }

  // -- start ----------------------------------------------------------------------------------------
  async function start() {
    const r = await fetch(url("/api/info"));
    if (!r.ok) { $("status").textContent = "refused: " + (await r.text()); return; }
    const info = S.info = await r.json();
    $("input-name").textContent = info.input + " (" + info.kind + ", " + info.width + "x" + info.height + " px"
      + (info.mm_per_px ? ", " + info.mm_per_px + " mm/px" : ", no mm scale") + ")";
    const svg = $("overlay");
    svg.setAttribute("viewBox", "0 0 " + info.width + " " + info.height);
    // The image as large as fits: the column's width, at most 80 % of the window's height (60 % beside a loop's plots).
    const tall = info.kind === "loop" ? 0.6 : 0.8;
    const fit = () => { $("stage").style.width = Math.min($("left").clientWidth, tall * innerHeight * info.width / info.height) + "px"; };
    fit(); addEventListener("resize", () => { fit(); for (const id in S.plots) S.plots[id].draw(); });
    S.rise = info.rise || "auto";
    document.querySelector('input[name=rise][value="' + S.rise + '"]').checked = true;
    $("frame-img").addEventListener("load", () => { S.loading = false; });
    $("frame-img").addEventListener("error", () => { S.loading = false; });
    $("frame-img").src = url("/api/frame", { k: 0 });
    $("command").textContent = info.command;
    S.generation = info.generation;
    show(info.first, info.first.warnings, info.kind === "loop" ? "frame 0 (the loop's reference frame)" : "");
    svg.addEventListener("pointerdown", startDrag);
    svg.addEventListener("pointermove", moveDrag);
    svg.addEventListener("pointerup", endDrag);
    svg.addEventListener("pointercancel", endDrag);
    for (const r of document.querySelectorAll("input[name=rise]")) r.addEventListener("change", (e) => { S.rise = e.target.value; requestMeasure(true); });
    for (const c of document.querySelectorAll("#layers input")) {
      c.addEventListener("change", (e) => {
        svg.classList.toggle("hide-" + e.target.dataset.layer, !e.target.checked);
        if (info.kind === "loop" && e.target.checked && e.target.dataset.layer === "segments" && S.records[S.frame]) loadSegments(S.frame);
      });
    }
    $("roi-set").addEventListener("click", () => {
      const v = $("roi-text").value.split(",").map((s) => parseInt(s, 10));
      if (v.length !== 4 || v.some((x) => !isFinite(x))) { setStatus("error: the region is x,y,w,h in pixels"); return; }
      S.roi = v; drawRegion(); requestMeasure(true);
    });
    if (info.kind === "loop") {
      $("loop-controls").hidden = false;
      $("slider").max = String((info.n_frames || 1) - 1);
      $("slider").addEventListener("input", (e) => { pause(); setFrame(parseInt(e.target.value, 10)); });
      $("prev").addEventListener("click", () => { pause(); setFrame(S.frame - 1); });
      $("next").addEventListener("click", () => { pause(); setFrame(S.frame + 1); });
      $("play").addEventListener("click", () => (S.playing ? pause() : play()));
      document.addEventListener("keydown", (e) => {
        if (e.target.tagName === "INPUT" && e.target.type === "text") return;
        if (e.key === "ArrowLeft") { pause(); setFrame(S.frame - 1); }
        else if (e.key === "ArrowRight") { pause(); setFrame(S.frame + 1); }
        else if (e.key === " ") { e.preventDefault(); S.playing ? pause() : play(); }
      });
      buildPlots();
      setFrame(0);
      poll();
    }
    updateExportLinks();
    document.body.dataset.ready = "1";
    document.body.dataset.idle = "1";
  }
  start();
})();
