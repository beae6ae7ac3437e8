"use strict";
// Figures as files: a plot or the chart drawn again into SvgContext (the part of the canvas 2-D API
// that plot.js and chart.js use, written out as SVG elements), or the canvas itself as PNG.
// exportFigure(canvas, name, format, draw, width, height): draw(ctx) paints the figure into the context.

class SvgContext {
  constructor(width, height) {
    this.width = width; this.height = height; this.parts = [];
    this.strokeStyle = "#000"; this.fillStyle = "#000"; this.lineWidth = 1; this.font = "10px sans-serif";
    this.textAlign = "left"; this.globalAlpha = 1; this.dash = []; this.matrix = [1, 0, 0, 1, 0, 0];
    this.path = [];
  }

  // transforms: the chart scales by the device pixel ratio; a figure is in CSS pixels
  setTransform() { this.matrix = [1, 0, 0, 1, 0, 0]; }
  save() {} restore() {}
  setLineDash(dash) { this.dash = dash || []; }
  measureText(text) { return { width: 0.6 * parseFloat(this.font) * String(text).length }; }

  beginPath() { this.path = []; }
  moveTo(x, y) { this.path.push(`M${n(x)} ${n(y)}`); }
  lineTo(x, y) { this.path.push(`L${n(x)} ${n(y)}`); }
  closePath() { this.path.push("Z"); }
  arc(x, y, r, a0, a1) {
    const full = Math.abs(a1 - a0) >= 2 * Math.PI - 1e-9;
    if (full) {  // two half circles: one arc command cannot close on itself
      this.path.push(`M${n(x + r)} ${n(y)}A${n(r)} ${n(r)} 0 1 1 ${n(x - r)} ${n(y)}A${n(r)} ${n(r)} 0 1 1 ${n(x + r)} ${n(y)}`);
      return;
    }
    const large = ((a1 - a0) % (2 * Math.PI) + 2 * Math.PI) % (2 * Math.PI) > Math.PI ? 1 : 0;
    this.path.push(`${this.path.length ? "L" : "M"}${n(x + r * Math.cos(a0))} ${n(y + r * Math.sin(a0))}` +
                   `A${n(r)} ${n(r)} 0 ${large} 1 ${n(x + r * Math.cos(a1))} ${n(y + r * Math.sin(a1))}`);
  }
  stroke() { if (this.path.length) { this.parts.push(element("path", { d: this.path.join(""), fill: "none", ...this.strokeAttrs() })); } }
  fill() { if (this.path.length) { this.parts.push(element("path", { d: this.path.join(""), ...this.fillAttrs() })); } }

  clearRect() { this.parts = []; }
  fillRect(x, y, w, h) { this.parts.push(element("rect", { x: n(x), y: n(y), width: n(w), height: n(h), ...this.fillAttrs() })); }
  strokeRect(x, y, w, h) {
    this.parts.push(element("rect", { x: n(x), y: n(y), width: n(w), height: n(h), fill: "none", ...this.strokeAttrs() }));
  }
  fillText(text, x, y) {
    const anchor = { left: "start", start: "start", center: "middle", right: "end", end: "end" }[this.textAlign] || "start";
    this.parts.push(element("text", { x: n(x), y: n(y), "text-anchor": anchor, style: `font: ${this.font}`,
                                      ...this.fillAttrs() }, String(text)));
  }
  drawImage() {}  // basemap tiles stay out of a vector figure

  strokeAttrs() {
    const attrs = { stroke: this.strokeStyle, "stroke-width": n(this.lineWidth), ...alpha(this, "stroke-opacity") };
    if (this.dash.length) { attrs["stroke-dasharray"] = this.dash.join(" "); }
    return attrs;
  }
  fillAttrs() { return { fill: this.fillStyle, ...alpha(this, "fill-opacity") }; }

  toString() {
    return `<svg xmlns="http://www.w3.org/2000/svg" width="${this.width}" height="${this.height}" ` +
      `viewBox="0 0 ${this.width} ${this.height}">\n<rect width="100%" height="100%" fill="#ffffff"/>\n` +
      this.parts.join("\n") + "\n</svg>\n";
  }
}

function n(v) { return Number.isFinite(v) ? Number(v.toFixed(2)) : 0; }

function alpha(ctx, name) { return ctx.globalAlpha < 1 ? { [name]: n(ctx.globalAlpha) } : {}; }

function escapeXml(text) {  // names from users reach a figure: as text, never as markup
  return text.replace(/[<>&"']/g, (c) => ({ "<": "&lt;", ">": "&gt;", "&": "&amp;", '"': "&quot;", "'": "&apos;" })[c]);
}

function element(tag, attrs, text) {
  const list = Object.entries(attrs).map(([k, v]) => `${k}="${escapeXml(String(v))}"`).join(" ");
  return text === undefined ? `<${tag} ${list}/>` : `<${tag} ${list}>${escapeXml(text)}</${tag}>`;
}

function saveBlob(blob, filename) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob); a.download = filename; a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}

// format "png": the canvas as it is on screen; "svg": drawn again by draw(ctx) on a width x height page
function exportFigure(canvas, name, format, draw, width, height) {
  const stem = name.replace(/[^A-Za-z0-9_.-]+/g, "_") || "figure";
  if (format === "png") {
    canvas.toBlob((blob) => saveBlob(blob, `${stem}.png`), "image/png");
    return;
  }
  const ctx = new SvgContext(width, height);
  draw(ctx);
  saveBlob(new Blob([ctx.toString()], { type: "image/svg+xml" }), `${stem}.svg`);
}
