// Time-series plots on canvas, no library: a cached data layer and a cursor; click -> frame.
"use strict";
(function () {
  const COLORS = { raw: "#7a9cc6", tracked: "#e0701b", measured: "#1f5fa8", predicted: "#c0392b", warn: "#d40000" };

  function Plot(container, opts) {
    this.opts = opts;
    const box = document.createElement("div");
    box.className = "plot";
    box.id = "plot-" + opts.id;
    const h = document.createElement("h3");
    h.textContent = opts.title;
    box.appendChild(h);
    this.canvas = document.createElement("canvas");
    box.appendChild(this.canvas);
    container.appendChild(box);
    this.series = [];
    this.marks = [];
    this.n = 1;
    this.cursor = 0;
    this.cache = null;
    this.canvas.addEventListener("click", (e) => {
      const r = this.canvas.getBoundingClientRect();
      const f = this.frameAt(e.clientX - r.left, r.width);
      if (f !== null && opts.onClick) opts.onClick(f);
    });
  }

  Plot.prototype.margins = { l: 44, r: 8, t: 6, b: 18 };

  Plot.prototype.frameAt = function (px, width) {
    const m = this.margins, w = width - m.l - m.r;
    if (w <= 0) return null;
    const f = Math.round(((px - m.l) / w) * (this.n - 1));
    return Math.max(0, Math.min(this.n - 1, f));
  };

  Plot.prototype.setData = function (n, series, marks) {
    this.n = Math.max(1, n);
    this.series = series;
    this.marks = marks || [];
    this.cache = null;
    this.draw();
  };

  Plot.prototype.setCursor = function (frame) {
    this.cursor = frame;
    this.draw();
  };

  Plot.prototype.render = function (w, h, dpr) {
    const c = document.createElement("canvas");
    c.width = w * dpr; c.height = h * dpr;
    const g = c.getContext("2d");
    g.scale(dpr, dpr);
    const m = this.margins, pw = w - m.l - m.r, ph = h - m.t - m.b;
    let lo = Infinity, hi = -Infinity;
    for (const s of this.series) for (const v of s.values) if (v !== null && isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    if (!isFinite(lo)) { lo = 0; hi = 1; }
    if (hi - lo < 1e-6) { lo -= 0.5; hi += 0.5; }
    const pad = 0.06 * (hi - lo); lo -= pad; hi += pad;
    const X = (i) => m.l + (this.n > 1 ? (i / (this.n - 1)) * pw : pw / 2);
    const Y = (v) => m.t + (1 - (v - lo) / (hi - lo)) * ph;
    this.X = X;
    g.fillStyle = "#fff"; g.fillRect(0, 0, w, h);
    g.strokeStyle = "#ccc"; g.strokeRect(m.l, m.t, pw, ph);
    g.fillStyle = "#444"; g.font = "10px sans-serif"; g.textAlign = "right";
    const digits = Math.max(0, Math.min(4, Math.ceil(1 - Math.log10(hi - lo - 2 * pad || 1))));
    for (const v of [lo + pad, (lo + hi) / 2, hi - pad]) g.fillText(v.toFixed(digits), m.l - 3, Y(v) + 3);
    g.textAlign = "left"; g.fillText(this.opts.xlabel ? this.opts.xlabel(0) : "0", m.l, h - 4);
    g.textAlign = "right"; g.fillText(this.opts.xlabel ? this.opts.xlabel(this.n - 1) : String(this.n - 1), m.l + pw, h - 4);
    g.strokeStyle = COLORS.warn; g.lineWidth = 1;   // warning frames on the time axis, one tick a pixel column
    g.beginPath();
    let lastTick = null;
    for (const f of this.marks) {
      const x = Math.round(X(f));
      if (x === lastTick) continue;
      lastTick = x; g.moveTo(x, m.t + ph); g.lineTo(x, m.t + ph - 6);
    }
    g.stroke();
    for (const s of this.series) {
      g.strokeStyle = g.fillStyle = COLORS[s.style] || "#333";
      g.lineWidth = 1.6;
      if (s.values.length > 2 * pw) { this.drawColumns(g, s, X, Y, pw); continue; }
      if (s.dots) {
        for (let i = 0; i < s.values.length; i++) { const v = s.values[i]; if (v !== null && isFinite(v)) g.fillRect(X(i) - 1, Y(v) - 1, 2, 2); }
        continue;
      }
      g.beginPath(); let pen = false;
      for (let i = 0; i < s.values.length; i++) {
        const v = s.values[i];
        if (v === null || !isFinite(v)) { pen = false; continue; }
        if (pen) g.lineTo(X(i), Y(v)); else { g.moveTo(X(i), Y(v)); pen = true; }
      }
      g.stroke();
    }
    return c;
  };

  // More frames than pixel columns (a long loop): each column drawn once, from the lowest to the
  // highest value of its frames (what drawing every frame would paint), so that redrawing a
  // 10,000-frame plot as frames arrive costs about as little as a short one.
  Plot.prototype.drawColumns = function (g, s, X, Y, pw) {
    const cols = Math.max(1, Math.ceil(pw)), x0 = X(0);
    const lo = new Float64Array(cols).fill(Infinity), hi = new Float64Array(cols).fill(-Infinity);
    for (let i = 0; i < s.values.length; i++) {
      const v = s.values[i];
      if (v === null || !isFinite(v)) continue;
      const c = Math.min(cols - 1, Math.max(0, Math.floor(X(i) - x0)));
      if (v < lo[c]) lo[c] = v;
      if (v > hi[c]) hi[c] = v;
    }
    if (s.dots) {
      for (let c = 0; c < cols; c++) if (hi[c] >= lo[c]) g.fillRect(x0 + c - 0.5, Y(hi[c]) - 1, 2, Y(lo[c]) - Y(hi[c]) + 2);
      return;
    }
    g.beginPath(); let pen = false;
    for (let c = 0; c < cols; c++) {
      if (!(hi[c] >= lo[c])) { pen = false; continue; }
      const x = x0 + c + 0.5;
      if (pen) g.lineTo(x, Y(lo[c])); else { g.moveTo(x, Y(lo[c])); pen = true; }
      g.lineTo(x, Y(hi[c]));
    }
    g.stroke();
  };

  Plot.prototype.draw = function () {
    const r = this.canvas.getBoundingClientRect();
    const w = Math.max(50, Math.round(r.width)), h = Math.max(40, Math.round(r.height));
    const dpr = window.devicePixelRatio || 1;
    if (!this.cache || this.cache.w !== w || this.cache.h !== h) this.cache = { w, h, img: this.render(w, h, dpr) };
    if (this.canvas.width !== w * dpr) { this.canvas.width = w * dpr; this.canvas.height = h * dpr; }
    const g = this.canvas.getContext("2d");
    g.setTransform(1, 0, 0, 1, 0, 0);
    g.drawImage(this.cache.img, 0, 0);
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    const x = this.X(this.cursor);
    g.strokeStyle = "#000"; g.lineWidth = 1; g.beginPath(); g.moveTo(x, this.margins.t); g.lineTo(x, h - this.margins.b); g.stroke();
  };

  window.PennaviewPlot = Plot;
})();
