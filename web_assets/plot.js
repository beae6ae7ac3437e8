"use strict";
// Line plots on a <canvas>: drawPlot(canvas, series, options). series: [{x: [...], y: [...], colour, label,
// lo, hi}]: lo and hi (optional) shade the series' band in its colour. Nulls break a line. options: {cursor: x, band: [lo, hi], xTitle, yTitle}. Labels make a legend right of the
// plot. canvas.dataset.points says how many points were drawn (tests read it).

const PLOT_COLOURS = ["#e8590c", "#1c7ed6", "#2f9e44", "#ae3ec9", "#f08c00", "#5c7cfa"];

function niceTicks(lo, hi, n) {
  if (!(hi > lo)) { hi = lo + 1; }
  const raw = (hi - lo) / n;
  const mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= raw) || raw;
  const ticks = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-9; v += step) { ticks.push(v); }
  return ticks;
}

function tickLabel(value, ticks) {  // as many decimals as the ticks' step needs (0.6105 and 0.6110 differ)
  const step = ticks.length > 1 ? Math.abs(ticks[1] - ticks[0]) : 1;
  const digits = Math.min(8, Math.max(0, -Math.floor(Math.log10(step) + 1e-9)));
  return value.toFixed(digits);
}

function drawPlot(canvas, series, options = {}) {
  const ctx = canvas.getContext("2d");
  canvas.lastPlot = [series, options];  // the figure's export draws it again (svg_canvas.js)
  const labelled = series.some((s) => s.label);  // a legend beside the plot, never over its curves
  const w = canvas.width, h = canvas.height, left = 44, right = labelled ? 112 : 8, top = 8, bottom = 22;
  ctx.clearRect(0, 0, w, h);
  let xs = [], ys = [];
  for (const s of series) {
    s.x.forEach((x, i) => { if (s.y[i] !== null && Number.isFinite(s.y[i])) { xs.push(x); ys.push(s.y[i]); } });
    for (const edge of [s.lo, s.hi]) {
      if (edge) { edge.forEach((v) => { if (v !== null && Number.isFinite(v)) { ys.push(v); } }); }
    }
  }
  if (options.band) { ys.push(options.band[0], options.band[1]); }
  canvas.dataset.points = String(xs.length);
  if (xs.length === 0) {
    ctx.fillStyle = "#8a94a6"; ctx.fillText("no data", w / 2 - 20, h / 2); return;
  }
  let x0 = Math.min(...xs), x1 = Math.max(...xs), y0 = Math.min(...ys), y1 = Math.max(...ys);
  if (x1 === x0) { x1 = x0 + 1; }
  if (y1 === y0) { y0 -= 1; y1 += 1; }
  const pad = 0.05 * (y1 - y0); y0 -= pad; y1 += pad;
  const px = (x) => left + (x - x0) / (x1 - x0) * (w - left - right);
  const py = (y) => top + (1 - (y - y0) / (y1 - y0)) * (h - top - bottom);
  ctx.strokeStyle = "#d9dee7"; ctx.fillStyle = "#5b6678"; ctx.lineWidth = 1; ctx.font = "10px sans-serif";
  const yTicks = niceTicks(y0, y1, 4), xTicks = niceTicks(x0, x1, 6);
  for (const t of yTicks) {
    ctx.beginPath(); ctx.moveTo(left, py(t)); ctx.lineTo(w - right, py(t)); ctx.stroke();
    ctx.fillText(tickLabel(t, yTicks), 2, py(t) + 3);
  }
  for (const t of xTicks) { ctx.fillText(tickLabel(t, xTicks), px(t) - 8, h - 6); }
  if (options.xTitle) { ctx.textAlign = "right"; ctx.fillText(options.xTitle, w - right, h - 6 - 10); ctx.textAlign = "left"; }
  if (options.yTitle) { ctx.fillText(options.yTitle, left + 4, top + 10); }
  if (options.band) {
    ctx.fillStyle = "rgba(47, 158, 68, 0.12)";
    ctx.fillRect(left, py(options.band[1]), w - left - right, py(options.band[0]) - py(options.band[1]));
  }
  series.forEach((s, k) => {
    if (s.lo && s.hi) { shadeBand(ctx, s, s.colour || PLOT_COLOURS[k % PLOT_COLOURS.length], px, py); }
  });
  series.forEach((s, k) => {
    ctx.strokeStyle = s.colour || PLOT_COLOURS[k % PLOT_COLOURS.length]; ctx.lineWidth = 1.4;
    ctx.beginPath();
    let pen = false;
    s.x.forEach((x, i) => {
      const y = s.y[i];
      if (y === null || !Number.isFinite(y)) { pen = false; return; }
      if (pen) { ctx.lineTo(px(x), py(y)); } else { ctx.moveTo(px(x), py(y)); pen = true; }
    });
    ctx.stroke();
    if (s.label) {
      ctx.fillStyle = ctx.strokeStyle; ctx.fillRect(w - right + 6, top + 8 + 12 * k, 10, 2);
      ctx.fillText(s.label.length > 16 ? s.label.slice(0, 15) + "\u2026" : s.label, w - right + 20, top + 12 + 12 * k);
    }
  });
  if (options.cursor !== undefined && options.cursor !== null) {
    ctx.strokeStyle = "#143c64"; ctx.beginPath(); ctx.moveTo(px(options.cursor), top);
    ctx.lineTo(px(options.cursor), h - bottom); ctx.stroke();
  }
}

function shadeBand(ctx, s, colour, px, py) {  // between s.lo and s.hi, a polygon per run of known values
  let run = [];
  const flush = () => {
    if (run.length > 1) {
      ctx.beginPath();
      run.forEach((i, j) => { if (j === 0) { ctx.moveTo(px(s.x[i]), py(s.hi[i])); } else { ctx.lineTo(px(s.x[i]), py(s.hi[i])); } });
      for (let j = run.length - 1; j >= 0; j--) { ctx.lineTo(px(s.x[run[j]]), py(s.lo[run[j]])); }
      ctx.closePath(); ctx.fillStyle = colour; ctx.globalAlpha = 0.18; ctx.fill(); ctx.globalAlpha = 1;
    }
    run = [];
  };
  s.x.forEach((_, i) => {
    const known = [s.lo[i], s.hi[i]].every((v) => v !== null && Number.isFinite(v));
    if (known) { run.push(i); } else { flush(); }
  });
  flush();
}
