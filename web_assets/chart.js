"use strict";
// The chart: a 2-D plan view of the open mission, north up. With an origin it reads in latitude and
// longitude (graticule, cursor position, an optional offline basemap from `serve --tiles DIR`);
// without one, in metres. It draws the current field as arrows, walls, obstacles, the coverage area,
// the target track, the numbered route, the start, the flown tracks and the vehicle at the replay
// time, with a scale bar and a north arrow. Waypoints and circle obstacles drag as in 3-D; wheel
// zooms, dragging the water pans, a double click fits the mission. Text is drawn on the canvas,
// never put into the page. Tracks show the truth solid and the vehicle's navigation estimate dashed,
// with the true and the estimated current at the vehicle. Tests read canvas.dataset (waypoints,
// arrows, tracks, believed, geodetic, tiles) and
// window.studioChart.project().

const CHART = { route: "#e8590c", wall: "#1f2a37", obstacle: "#7b8796", track: ["#1c7ed6", "#2f9e44", "#ae3ec9",
  "#f08c00", "#e03131", "#0c8599"], target: "#9c36b5", current: "#0b7285", start: "#2b8a3e", grid: "#d5dce6",
  water: "#eef4fa", text: "#2d3a4b" };
const NICE = [1, 2, 5];

function niceStep(raw) {
  const mag = Math.pow(10, Math.floor(Math.log10(raw)));
  return NICE.map((m) => m * mag).concat(10 * mag).find((s) => s >= raw);
}

function currentAt(current, north, east, tS) {  // [north_mps, east_mps] of the mission's current
  if (!current || current.kind === "uniform") { return current ? current.velocity_mps || [0, 0] : [0, 0]; }
  if (current.kind === "time_series") {
    const s = current.samples, k = Math.max(0, s.findIndex((x) => x.t_s > tS) - 1);
    return s[s.findIndex((x) => x.t_s > tS) === -1 ? s.length - 1 : k].velocity_mps;
  }
  const times = current.times_s, pick = (a) => {
    if (!times) { return a; }
    let k = 0;
    while (k + 1 < times.length && times[k + 1] <= tS) { k += 1; }
    return a[k];
  };
  const u = pick(current.u_north_mps), v = pick(current.v_east_mps);
  const i = Math.round((north - current.origin_m[0]) / current.cell_m);
  const j = Math.round((east - current.origin_m[1]) / current.cell_m);
  if (i < 0 || j < 0 || i >= u.length || j >= u[0].length) { return null; }
  return [u[i][j], v[i][j]];
}

class MissionChart {
  constructor(canvas, onEdit) {
    this.canvas = canvas; this.ctx = canvas.getContext("2d"); this.onEdit = onEdit;
    this.doc = null; this.frame = null; this.tracks = []; this.tS = 0; this.tiles = false;
    this.scale = 1; this.centre = [0, 0]; this.drag = null; this.cursor = null; this.images = new Map();
    new ResizeObserver(() => this.resize()).observe(canvas);
    canvas.addEventListener("wheel", (ev) => this.wheel(ev), { passive: false });
    canvas.addEventListener("mousedown", (ev) => this.down(ev));
    window.addEventListener("mousemove", (ev) => this.move(ev));
    window.addEventListener("mouseup", () => this.up());
    canvas.addEventListener("dblclick", () => { this.fit(); this.draw(); });
    canvas.addEventListener("mouseleave", () => { this.cursor = null; this.draw(); });
  }

  resize() {
    const ratio = window.devicePixelRatio || 1;
    this.canvas.width = Math.max(1, Math.round(this.canvas.clientWidth * ratio));
    this.canvas.height = Math.max(1, Math.round(this.canvas.clientHeight * ratio));
    this.ratio = ratio;
    this.draw();
  }

  setMission(doc, refit) {
    const origin = doc && doc.origin;
    this.doc = doc;
    this.frame = origin ? new LocalFrame(origin) : null;
    if (refit) { this.tracks = []; this.fit(); }
    this.draw();
  }

  setTracks(tracks) { this.tracks = tracks; this.draw(); }
  setTime(tS) { this.tS = tS; this.draw(); }
  setLive(point, headingDeg) {  // a live run's track as its events come ([] to start, null to end)
    if (point === null) { this.live = null; } else { this.live = this.live || []; this.live.push(point); this.liveHeading = headingDeg; }
    this.draw();
  }

  points() {  // everything placed, for fitting the view
    const d = this.doc, pts = [d.start.position_m, ...((d.route && d.route.waypoints_m) || [])];
    for (const w of (d.environment && d.environment.walls) || []) { pts.push(...w.points_m); }
    for (const o of (d.environment && d.environment.obstacles) || []) {
      if (o.shape === "circle") { pts.push([o.center_m[0] - o.radius_m, o.center_m[1] - o.radius_m],
        [o.center_m[0] + o.radius_m, o.center_m[1] + o.radius_m]); } else { pts.push(...o.points_m); }
    }
    if (d.task && d.task.target) { pts.push(...d.task.target.track.map((s) => s.position_m)); }
    if (d.task && d.task.area_m) { pts.push(...d.task.area_m); }
    return pts;
  }

  fit() {
    if (!this.doc) { return; }
    const pts = this.points(), ns = pts.map((p) => p[0]), es = pts.map((p) => p[1]);
    const [n0, n1, e0, e1] = [Math.min(...ns), Math.max(...ns), Math.min(...es), Math.max(...es)];
    this.centre = [(n0 + n1) / 2, (e0 + e1) / 2];
    const w = this.canvas.clientWidth || 400, h = this.canvas.clientHeight || 300;
    this.scale = 0.85 * Math.min(w / Math.max(e1 - e0, 20), h / Math.max(n1 - n0, 20));  // px per metre
  }

  project(north, east) {  // CSS pixels
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    return [w / 2 + (east - this.centre[1]) * this.scale, h / 2 - (north - this.centre[0]) * this.scale];
  }

  unproject(x, y) {
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    return [this.centre[0] - (y - h / 2) / this.scale, this.centre[1] + (x - w / 2) / this.scale];
  }

  // ---- interaction ----
  at(ev) { const r = this.canvas.getBoundingClientRect(); return [ev.clientX - r.left, ev.clientY - r.top]; }

  handleAt(x, y) {  // the waypoint or circle obstacle under the pointer
    const d = this.doc, near = (p) => Math.hypot(p[0] - x, p[1] - y) < 10;
    const wps = (d.route && d.route.waypoints_m) || [];
    for (let i = wps.length - 1; i >= 0; i -= 1) {
      if (near(this.project(...wps[i]))) { return { list: wps, index: i, key: null }; }
    }
    const obstacles = (d.environment && d.environment.obstacles) || [];
    for (let i = obstacles.length - 1; i >= 0; i -= 1) {
      const o = obstacles[i];
      if (o.shape === "circle" && near(this.project(...o.center_m))) { return { list: obstacles, index: i, key: "center_m" }; }
    }
    return null;
  }

  down(ev) {
    if (!this.doc) { return; }
    const [x, y] = this.at(ev);
    const handle = this.handleAt(x, y);
    this.drag = handle ? { handle, moved: false } : { pan: [x, y, ...this.centre] };
    ev.preventDefault();
  }

  move(ev) {
    if (!this.doc) { return; }
    const [x, y] = this.at(ev);
    const inside = x >= 0 && y >= 0 && x <= this.canvas.clientWidth && y <= this.canvas.clientHeight;
    this.cursor = inside ? this.unproject(x, y) : null;
    if (this.drag && this.drag.handle) {
      const p = this.unproject(x, y).map((v) => Math.round(v * 100) / 100), h = this.drag.handle;
      if (h.key) { h.list[h.index][h.key] = p; } else { h.list[h.index] = p; }
      this.drag.moved = true;
    } else if (this.drag && this.drag.pan) {
      const [x0, y0, n0, e0] = this.drag.pan;
      this.centre = [n0 + (y - y0) / this.scale, e0 - (x - x0) / this.scale];
    }
    if (inside || this.drag) { this.draw(); }
  }

  up() {
    const moved = this.drag && this.drag.handle && this.drag.moved;
    this.drag = null;
    if (moved) { this.onEdit(); }
  }

  wheel(ev) {
    if (!this.doc) { return; }
    ev.preventDefault();
    const [x, y] = this.at(ev), before = this.unproject(x, y);
    this.scale *= Math.exp(-ev.deltaY * 0.0015);
    this.scale = Math.min(200, Math.max(1e-4, this.scale));
    const after = this.unproject(x, y);
    this.centre = [this.centre[0] + before[0] - after[0], this.centre[1] + before[1] - after[1]];
    this.draw();
  }

  // ---- drawing ----
  draw() {
    const c = this.ctx, w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    c.setTransform(this.ratio || 1, 0, 0, this.ratio || 1, 0, 0);
    c.fillStyle = CHART.water; c.fillRect(0, 0, w, h);
    Object.assign(this.canvas.dataset, { waypoints: "0", arrows: "0", tracks: "0" });
    if (!this.doc || !this.doc.start) { return; }
    this.canvas.dataset.tiles = String(this.drawTiles());
    if (this.frame) { this.drawGraticule(); } else { this.drawMetreGrid(); }
    this.canvas.dataset.geodetic = String(Boolean(this.frame));
    this.drawCurrent(); this.drawEnvironment(); this.drawTask(); this.drawRoute(); this.drawTracks(); this.drawLive();
    this.drawScaleBar(); this.drawNorthArrow(); this.drawReadout();
  }

  line(points, colour, width, dash) {
    const c = this.ctx;
    c.beginPath();
    points.forEach((p, i) => { const [x, y] = this.project(p[0], p[1]); if (i) { c.lineTo(x, y); } else { c.moveTo(x, y); } });
    c.strokeStyle = colour; c.lineWidth = width; c.setLineDash(dash || []); c.stroke(); c.setLineDash([]);
  }

  label(text, x, y, colour, align) {
    const c = this.ctx;
    c.font = "11px system-ui, sans-serif"; c.textAlign = align || "left"; c.fillStyle = colour || CHART.text;
    c.fillText(text, x, y);
  }

  viewBounds() {  // [nMin, nMax, eMin, eMax] of the visible water
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    const a = this.unproject(0, h), b = this.unproject(w, 0);
    return [a[0], b[0], a[1], b[1]];
  }

  drawMetreGrid() {
    const [n0, n1, e0, e1] = this.viewBounds(), step = niceStep(80 / this.scale);
    for (let n = Math.ceil(n0 / step) * step; n <= n1; n += step) { this.line([[n, e0], [n, e1]], CHART.grid, 1); }
    for (let e = Math.ceil(e0 / step) * step; e <= e1; e += step) { this.line([[n0, e], [n1, e]], CHART.grid, 1); }
    this.label(`grid ${step} m`, 6, 12);
  }

  geoBounds() {
    const [n0, n1, e0, e1] = this.viewBounds();
    const corners = [[n0, e0], [n0, e1], [n1, e0], [n1, e1]].map((p) => this.frame.toGeodetic(p[0], p[1]));
    const lats = corners.map((p) => p[0]), lons = corners.map((p) => p[1]);
    return [Math.min(...lats), Math.max(...lats), Math.min(...lons), Math.max(...lons)];
  }

  drawGraticule() {
    const [la0, la1, lo0, lo1] = this.geoBounds();
    const step = niceStep(Math.max(la1 - la0, lo1 - lo0) / 5), digits = Math.max(0, -Math.floor(Math.log10(step)));
    const local = (lat, lon) => this.frame.toLocal(lat, lon);
    for (let lat = Math.ceil(la0 / step) * step; lat <= la1; lat += step) {
      const pts = [...Array(9).keys()].map((k) => local(lat, lo0 + (lo1 - lo0) * k / 8));
      this.line(pts, CHART.grid, 1);
      const [, y] = this.project(...local(lat, (lo0 + lo1) / 2));
      this.label(`${Math.abs(lat).toFixed(digits)}\u00b0${lat >= 0 ? "N" : "S"}`, 4, y - 2);
    }
    for (let lon = Math.ceil(lo0 / step) * step; lon <= lo1; lon += step) {
      const pts = [...Array(9).keys()].map((k) => local(la0 + (la1 - la0) * k / 8, lon));
      this.line(pts, CHART.grid, 1);
      const [x] = this.project(...local((la0 + la1) / 2, lon));
      this.label(`${Math.abs(lon).toFixed(digits)}\u00b0${lon >= 0 ? "E" : "W"}`, x + 2, 12);
    }
  }

  drawTiles() {  // an offline XYZ basemap (Web Mercator tiles) under everything, when served
    if (!this.tiles || !this.frame) { return 0; }
    const [la0, la1, lo0, lo1] = this.geoBounds();
    const metresPerPx = 1 / this.scale, lat = this.frame.lat0 * DEG;
    const z = Math.max(0, Math.min(19, Math.round(Math.log2(156543.03 * Math.cos(lat) / metresPerPx))));
    const n = 2 ** z, tx = (lon) => Math.floor((lon + 180) / 360 * n);
    const ty = (la) => Math.floor((1 - Math.log(Math.tan(la * DEG) + 1 / Math.cos(la * DEG)) / Math.PI) / 2 * n);
    const lonOf = (x) => x / n * 360 - 180, latOf = (y) => Math.atan(Math.sinh(Math.PI * (1 - 2 * y / n))) / DEG;
    let drawn = 0;
    for (let x = tx(lo0); x <= tx(lo1) && drawn < 64; x += 1) {
      for (let y = ty(la1); y <= ty(la0) && drawn < 64; y += 1) {
        const key = `${z}/${x}/${y}`;
        let image = this.images.get(key);
        if (!image) {
          image = new Image(); image.onload = () => this.draw(); image.src = `/tiles/${key}.png`;
          this.images.set(key, image);
        }
        if (!image.complete || !image.naturalWidth) { continue; }
        const [ax, ay] = this.project(...this.frame.toLocal(latOf(y), lonOf(x)));
        const [bx, by] = this.project(...this.frame.toLocal(latOf(y + 1), lonOf(x + 1)));
        this.ctx.drawImage(image, ax, ay, bx - ax, by - ay);
        drawn += 1;
      }
    }
    return drawn;
  }

  drawCurrent() {
    const current = this.doc.environment && this.doc.environment.current;
    if (!current) { return; }
    const [n0, n1, e0, e1] = this.viewBounds(), step = (n1 - n0) / 8, arrows = [];
    for (let n = n0 + step / 2; n < n1; n += step) {
      for (let e = e0 + step / 2; e < e1; e += step) {
        const v = currentAt(current, n, e, this.tS);
        if (v && Math.hypot(v[0], v[1]) > 1e-6) { arrows.push([n, e, v]); }
      }
    }
    this.canvas.dataset.arrows = String(arrows.length);
    if (!arrows.length) { return; }
    const top = Math.max(...arrows.map((a) => Math.hypot(a[2][0], a[2][1]))), c = this.ctx;
    const px = 0.8 * step * this.scale / top;  // the strongest arrow spans most of its cell
    c.strokeStyle = CHART.current; c.fillStyle = CHART.current; c.lineWidth = 1.5;
    for (const [n, e, v] of arrows) {
      const [x, y] = this.project(n, e), dx = v[1] * px, dy = -v[0] * px, a = Math.atan2(dy, dx);
      c.beginPath(); c.moveTo(x - dx / 2, y - dy / 2); c.lineTo(x + dx / 2, y + dy / 2); c.stroke();
      c.beginPath(); c.moveTo(x + dx / 2, y + dy / 2);
      c.lineTo(x + dx / 2 - 6 * Math.cos(a - 0.4), y + dy / 2 - 6 * Math.sin(a - 0.4));
      c.lineTo(x + dx / 2 - 6 * Math.cos(a + 0.4), y + dy / 2 - 6 * Math.sin(a + 0.4)); c.fill();
    }
    this.label(`current: longest arrow ${top.toFixed(2)} m/s`, 12, this.canvas.clientHeight - 24, CHART.current);
  }

  drawEnvironment() {
    const env = this.doc.environment || {}, c = this.ctx;
    for (const w of env.walls || []) { this.line(w.points_m, CHART.wall, 3); }
    for (const o of env.obstacles || []) {
      c.beginPath();
      if (o.shape === "circle") {
        const [x, y] = this.project(...o.center_m);
        c.arc(x, y, Math.max(3, o.radius_m * this.scale), 0, 2 * Math.PI);
      } else {
        o.points_m.forEach((p, i) => { const [x, y] = this.project(...p); if (i) { c.lineTo(x, y); } else { c.moveTo(x, y); } });
        c.closePath();
      }
      c.fillStyle = o.charted ? "rgba(90,100,115,0.75)" : "rgba(123,135,150,0.45)"; c.fill();
      c.strokeStyle = CHART.obstacle; c.lineWidth = 1; c.stroke();
    }
  }

  drawTask() {
    const task = this.doc.task || {};
    if (task.area_m) { this.line([...task.area_m, task.area_m[0]], CHART.start, 1.5, [4, 3]); }
    if (task.target) {
      const track = task.target.track.map((s) => s.position_m);
      this.line(track, CHART.target, 2, [6, 4]);
      const [x, y] = this.project(...track[0]);
      this.label("target", x + 6, y - 6, CHART.target);
    }
  }

  drawRoute() {
    const c = this.ctx, start = this.doc.start, wps = (this.doc.route && this.doc.route.waypoints_m) || [];
    this.line([start.position_m, ...wps], CHART.route, 2);
    wps.forEach((p, i) => {
      const [x, y] = this.project(...p);
      c.beginPath(); c.arc(x, y, 8, 0, 2 * Math.PI); c.fillStyle = CHART.route; c.fill();
      c.font = "bold 10px system-ui, sans-serif"; c.textAlign = "center"; c.fillStyle = "#fff";
      c.fillText(String(i), x, y + 3.5);
    });
    this.canvas.dataset.waypoints = String(wps.length);
    this.vehicle(start.position_m, (start.heading_deg || 0) * DEG, CHART.start);
  }

  vehicle(p, yaw, colour) {  // a triangle pointing along the heading, findable at any zoom
    const c = this.ctx, [x, y] = this.project(...p), s = 9;
    const pt = (a, r) => [x + r * Math.sin(yaw + a), y - r * Math.cos(yaw + a)];
    c.beginPath(); c.moveTo(...pt(0, s * 1.4)); c.lineTo(...pt(2.5, s)); c.lineTo(...pt(-2.5, s)); c.closePath();
    c.fillStyle = colour; c.fill(); c.strokeStyle = "#fff"; c.lineWidth = 1; c.stroke();
  }

  drawTracks() {  // the true track (solid) and, where it differs, what the vehicle believed (dashed)
    this.canvas.dataset.tracks = String(this.tracks.length);
    this.canvas.dataset.believed = "0";
    this.tracks.forEach((track, k) => {
      const s = track.table.series, colour = CHART.track[k % CHART.track.length];
      const pts = s.north_m.map((n, i) => [n, s.east_m[i]]);
      let i = s.t_s.findIndex((t) => t > this.tS);
      i = i === -1 ? s.t_s.length - 1 : Math.max(0, i - 1);
      const believed = s.nav_north_m ? s.nav_north_m.map((n, j) => [n, s.nav_east_m[j]]) : null;
      if (believed && believed.some((p, j) => Math.hypot(p[0] - pts[j][0], p[1] - pts[j][1]) > 0.01)) {
        this.line(believed, colour, 1.5, [5, 4]);
        this.vehicleOutline(believed[i], (s.nav_heading_deg[i] || 0) * DEG, colour);
        this.canvas.dataset.believed = String(Number(this.canvas.dataset.believed) + 1);
      }
      this.line(pts, colour, 2);
      this.vehicle(pts[i], (s.heading_deg[i] || 0) * DEG, colour);
      if (k === 0) { this.drawCurrentAtVehicle(s, i, pts[i]); }
      if (this.tracks.length > 1) { this.label(track.label, 6, 44 + 14 * k, colour); }
    });
  }

  drawLive() {  // the live run flown so far
    this.canvas.dataset.live = String(this.live ? this.live.length : 0);
    if (!this.live || this.live.length === 0) { return; }
    this.line(this.live, CHART.track[0], 2);
    this.vehicle(this.live[this.live.length - 1], (this.liveHeading || 0) * DEG, CHART.track[0]);
  }

  vehicleOutline(p, yaw, colour) {  // where the vehicle believes it is: the same triangle, hollow
    const c = this.ctx, [x, y] = this.project(...p), s = 9;
    const pt = (a, r) => [x + r * Math.sin(yaw + a), y - r * Math.cos(yaw + a)];
    c.beginPath(); c.moveTo(...pt(0, s * 1.4)); c.lineTo(...pt(2.5, s)); c.lineTo(...pt(-2.5, s)); c.closePath();
    c.strokeStyle = colour; c.lineWidth = 1.5; c.stroke();
  }

  drawCurrentAtVehicle(s, i, p) {  // the true current at the vehicle and the one it corrected for
    const pairs = [["current_north_mps", "current_east_mps", CHART.current, []],
      ["current_est_north_mps", "current_est_east_mps", CHART.route, [3, 2]]];
    const [x, y] = this.project(...p), c = this.ctx, px = 80;  // px per m/s
    const text = [];
    for (const [kn, ke, colour, dash] of pairs) {
      const vn = s[kn] && s[kn][i], ve = s[ke] && s[ke][i];
      if (vn === null || vn === undefined || ve === null || ve === undefined) { continue; }
      c.beginPath(); c.moveTo(x, y); c.lineTo(x + ve * px, y - vn * px);
      c.strokeStyle = colour; c.lineWidth = 2; c.setLineDash(dash); c.stroke(); c.setLineDash([]);
      text.push(`${kn.includes("est") ? "estimated" : "true"} ${Math.hypot(vn, ve).toFixed(2)}`);
    }
    if (text.length) { this.label(`current at the vehicle (m/s): ${text.join(", ")}`, 12, this.canvas.clientHeight - 38); }
  }

  drawScaleBar() {
    const metres = niceStep(this.canvas.clientWidth / 5 / this.scale), px = metres * this.scale;
    const x = 12, y = this.canvas.clientHeight - 12, c = this.ctx;
    c.fillStyle = CHART.text; c.fillRect(x, y - 4, px, 4);
    c.fillStyle = "#fff"; c.fillRect(x + px / 2, y - 4, px / 2, 4);
    c.strokeStyle = CHART.text; c.lineWidth = 1; c.strokeRect(x, y - 4, px, 4);
    this.label(metres >= 1000 ? `${metres / 1000} km` : `${metres} m`, x + px + 6, y);
  }

  drawNorthArrow() {
    const c = this.ctx, x = this.canvas.clientWidth - 20, y = 16;
    c.beginPath(); c.moveTo(x, y); c.lineTo(x + 7, y + 22); c.lineTo(x, y + 16); c.lineTo(x - 7, y + 22); c.closePath();
    c.fillStyle = CHART.text; c.fill();
    this.label("N", x, y + 34, CHART.text, "center");
  }

  drawReadout() {
    if (!this.cursor) { return; }
    const [n, e] = this.cursor;
    let text = `N ${n.toFixed(1)} m  E ${e.toFixed(1)} m`;
    if (this.frame) { text += "   " + formatLatLon(...this.frame.toGeodetic(n, e)); }
    this.label(text, this.canvas.clientWidth - 8, this.canvas.clientHeight - 8, CHART.text, "right");
  }
}
