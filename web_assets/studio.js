"use strict";
// The studio page: talks to the REST API (/api) and drives the 3-D view (/api/live, shown in the iframe).
// State: the open document (`doc`), where it is stored (`missionId`, `revision`) and whether it has
// unsaved edits (`dirty`). Edits come from the form, the JSON text and the 3-D view (read back from
// /api/live/draft); every edit is validated by the API and its messages are shown at the field.

const S = { doc: null, missionId: null, revision: null, dirty: false, shownRevision: 0, runId: null,
            runs: [], table: null, validateTimer: null, token: sessionStorage.getItem("auv_studio_token") };

const $ = (id) => document.getElementById(id);

// Editable fields: [JSON path, label, kind, step]
const FIELDS = [
  ["name", "name", "text"],
  ["description", "description", "text"],
  ["origin.lat_deg", "origin lat deg", "number", 0.000001],  // ties the local frame to WGS-84 (both, or neither)
  ["origin.lon_deg", "origin lon deg", "number", 0.000001],
  ["task.wall_side", "wall side", "select:port,starboard", null, "wall_following"],
  ["task.wall_distance_m", "wall distance m", "number", 0.5, "wall_following"],
  ["task.follow_distance_m", "follow distance m", "number", 0.5, "target_following"],
  ["vehicle.cruise_speed_mps", "cruise speed m/s", "number", 0.1],
  ["vehicle.max_speed_mps", "max speed m/s", "number", 0.1],
  ["vehicle.safety_radius_m", "safety radius m", "number", 0.1],
  ["start.heading_deg", "start heading deg", "number", 1],
  ["start.speed_mps", "start speed m/s", "number", 0.1],
  ["sonar.range_m", "sonar range m", "number", 1],
  ["sonar.sector_deg", "sonar sector deg", "number", 1],
  ["sonar.range_noise_m", "range noise m", "number", 0.01],
  ["environment.current.velocity_mps.0", "current north m/s", "number", 0.05, null, "uniform"],
  ["environment.current.velocity_mps.1", "current east m/s", "number", 0.05, null, "uniform"],
  ["planner.kind", "planner", "select:fixed_fuzzy,pso_fuzzy,aco_pso_fuzzy,apf,los,carrot"],
  ["navigation.model", "navigation", "select:ideal,dead_reckoning"],
  ["planner.echo_bearing", "echo bearing", "select:axis,range_slope"],  // where on its beam an echo is put
  ["planner.guard.enabled", "collision guard", "checkbox:true"],  // checkbox:<default when unset>
  ["planner.wall_ahead_repels", "wall ahead repels", "checkbox:true"],  // at a corner: or left to the arc
  ["planner.astern_repels", "astern repels", "checkbox:true"],  // on a wall: or left behind beyond the standoff
  ["sim.max_time_s", "max time s", "number", 10],
  ["sim.dt_s", "time step s", "number", 0.05],
  ["sim.seed", "seed", "number", 1],
];

function getPath(obj, path) {
  return path.split(".").reduce((o, k) => (o === undefined || o === null ? undefined : o[k]), obj);
}

function setPath(obj, path, value) {
  const keys = path.split(".");
  let o = obj;
  keys.slice(0, -1).forEach((k, i) => {
    if (o[k] === undefined || o[k] === null) { o[k] = /^\d+$/.test(keys[i + 1]) ? [] : {}; }
    o = o[k];
  });
  o[keys[keys.length - 1]] = value;
}

// ---- what an omitted field is: its default and its range, from the API's schema of auv-mission/1 ----
async function loadSchema() {
  const r = await api("GET", "/openapi.json");
  if (r.ok && r.data && r.data.components) { S.schemas = r.data.components.schemas; }
}

function schemaAt(path) {  // the JSON schema of a field, through the $refs of its sections
  let schema = S.schemas && S.schemas.Mission;
  for (const key of path.split(".")) {
    if (!schema) { return undefined; }
    if (/^\d+$/.test(key)) { schema = schema.prefixItems ? schema.prefixItems[Number(key)] : schema.items; }
    else { schema = schema.properties ? schema.properties[key] : undefined; }
    const ref = schema && (schema.$ref || (schema.anyOf && (schema.anyOf.find((s) => s.$ref) || {}).$ref));
    if (ref) { schema = { ...S.schemas[ref.split("/").pop()], default: schema.default }; }
  }
  return schema;
}

function defaultOf(path) {  // a section's default holds its fields' defaults
  const [head, ...rest] = path.split(".");
  let value = schemaAt(head) ? schemaAt(head).default : undefined;
  for (const key of rest) { value = value === undefined || value === null ? undefined : value[key]; }
  return value === undefined ? (schemaAt(path) || {}).default : value;
}

function describeField(input, path, shown) {  // an omitted field shows its default; every field its range
  const schema = schemaAt(path) || {};
  const fallback = defaultOf(path);
  const low = schema.minimum !== undefined ? schema.minimum : schema.exclusiveMinimum;
  const high = schema.maximum !== undefined ? schema.maximum : schema.exclusiveMaximum;
  const parts = [];
  if (fallback !== undefined && fallback !== null && typeof fallback !== "object") {
    if (!shown) { input.placeholder = String(fallback); }
    parts.push(`default ${fallback}${shown ? "" : " (omitted: the default applies)"}`);
  }
  if (low !== undefined || high !== undefined) { parts.push(`range ${low ?? "-inf"} .. ${high ?? "inf"}`); }
  input.title = parts.join("; ");
}

function jsonPathOf(fieldPath) {  // environment.current.velocity_mps.0 -> environment.current.velocity_mps[0]
  return fieldPath.replace(/\.(\d+)/g, "[$1]");
}

function live(path) {  // an /api/live URL of this tab's own scene (its session)
  return S.session ? `${path}${path.includes("?") ? "&" : "?"}session=${encodeURIComponent(S.session)}` : path;
}

async function openSession() {  // a 3-D scene of this tab's own: viser's page, its socket on the session
  const r = await api("POST", "/api/live/sessions");
  if (!r.ok) { say(`no 3-D view: ${r.data && r.data.detail}`, true); return; }
  S.session = r.data.id;
  const socket = new URL(r.data.viser_socket, window.location.href);
  socket.protocol = socket.protocol === "https:" ? "wss:" : "ws:";
  $("view3d").src = "/viser/?websocket=" + encodeURIComponent(socket.href);
  if (S.doc) { await showIn3d(); }
}

async function api(method, url, body, headers = {}) {  // body: JSON data, or a File/Blob sent as it is
  const init = { method, headers: { ...headers } };
  if (body instanceof Blob) { init.body = body; init.headers["content-type"] = "application/octet-stream"; }
  else if (body !== undefined) { init.body = JSON.stringify(body); init.headers["content-type"] = "application/json"; }
  if (S.token && method !== "GET") { init.headers.authorization = "Bearer " + S.token; }
  let response = await fetch(url, init);
  if (response.status === 401) {
    const token = window.prompt("This studio needs its access token for changes:");
    if (token) {
      S.token = token; sessionStorage.setItem("auv_studio_token", token);
      document.cookie = "auv_studio_token=" + encodeURIComponent(token) + "; path=/; samesite=strict";
      return api(method, url, body, headers);
    }
  }
  const text = await response.text();
  let data = null;
  try { data = text ? JSON.parse(text) : null; } catch (e) { data = text; }
  return { ok: response.ok, status: response.status, data, headers: response.headers };
}

function say(text, isError) {
  $("message").textContent = text || "";
  $("message").style.color = isError ? "#ffd7d7" : "#d7f0ff";
}

function setDirty(dirty) {
  S.dirty = dirty;
  $("save-state").dataset.state = S.doc ? (dirty ? "unsaved" : "saved") : "none";
  $("save").disabled = !S.doc || (!dirty && S.missionId !== null);
  $("save-as").disabled = !S.doc;
}

// ---- the library --------------------------------------------------------------------------------
// an element holding text (never markup: names come from users through the API)
function labelled(tag, text) {
  const el = document.createElement(tag);
  el.textContent = text;
  return el;
}

async function loadLibrary() {
  const examples = await api("GET", "/api/examples");
  $("examples").replaceChildren();
  for (const ex of examples.data.items) {
    const li = document.createElement("li");
    li.dataset.example = ex.name;
    li.append(ex.name, labelled("small", ex.task_kind));
    li.onclick = () => openExample(ex.name);
    $("examples").appendChild(li);
  }
  await loadSaved();
  const rules = await api("GET", "/api/rules?limit=200");
  const options = [new Option("(mission or bundled)", "")];
  const chosen = $("rules").value;
  S.rulesKinds = {}; S.rulesNames = {};
  for (const r of rules.data.items) {
    options.push(new Option(`${r.name} (${r.planner_kind})`, r.id));
    S.rulesKinds[r.id] = r.planner_kind; S.rulesNames[r.id] = r.name;
  }
  $("rules").replaceChildren(...options);
  $("rules").value = chosen in S.rulesKinds ? chosen : "";
  $("rules-rename").disabled = !$("rules").value;
}

async function loadSaved() {  // every stored mission, page by page (the API gives 200 at a time)
  const items = [];
  let cursor = null;
  do {
    const page = await api("GET", "/api/missions?limit=200" + (cursor ? `&cursor=${encodeURIComponent(cursor)}` : ""));
    if (!page.ok) { break; }
    items.push(...page.data.items);
    cursor = page.data.next_cursor;
  } while (cursor && items.length < 20000);
  S.saved = items;
  fillAlsoTrainOn();
  showSaved();
}

function showSaved() {  // the saved missions whose name holds the filter's text
  const needle = $("mission-filter").value.trim().toLowerCase();
  const shown = (S.saved || []).filter((m) => !needle || m.name.toLowerCase().includes(needle));
  $("missions").replaceChildren();
  $("missions").dataset.count = String(shown.length);
  for (const m of shown) {
    const li = document.createElement("li");
    li.dataset.missionId = m.id;
    li.append(m.name, labelled("small", `${m.task_kind}, rev ${m.revision}`));
    li.onclick = () => openMission(m.id);
    if (m.id === S.missionId) { li.classList.add("open"); }
    $("missions").appendChild(li);
  }
}

// the saved missions a rule set can be trained on besides the open one: same task kind, not itself
function fillAlsoTrainOn() {
  const kind = S.doc && S.doc.task ? S.doc.task.kind : null;
  const chosen = new Set([...$("opt-also").selectedOptions].map((o) => o.value));
  $("opt-also").replaceChildren();
  for (const m of S.saved || []) {
    if (m.id === S.missionId || m.task_kind !== kind) { continue; }
    const option = document.createElement("option");
    option.value = m.id;
    option.textContent = m.name;
    option.selected = chosen.has(m.id);
    $("opt-also").appendChild(option);
  }
}

function confirmDiscard() {
  return !S.dirty || window.confirm("Discard the unsaved changes to this mission?");
}

async function openExample(name) {
  if (!confirmDiscard()) { return; }
  const r = await api("GET", `/api/examples/${name}`);
  await openDocument(r.data, null, null);
  setDirty(true);  // an example is not stored until saved
  say(`example ${name}: save it to keep your changes`);
}

async function openMission(id) {
  if (!confirmDiscard()) { return; }
  const r = await api("GET", `/api/missions/${id}`);
  await openDocument(r.data.mission, id, r.data.revision);
  setDirty(false);
}

async function openDocument(doc, missionId, revision) {
  S.doc = doc; S.missionId = missionId; S.revision = revision;
  $("mission-title").textContent = doc.name;
  renderEditor();
  chart.setMission(doc, true);
  $("export-track").disabled = true;
  await showIn3d();
  await loadRuns();
  for (const id of ["run", "download", "add-waypoint", "add-obstacle", "optimise", "export", "sweep"]) { $(id).disabled = false; }
  $("import-current").disabled = !missionId;
  fillAlsoTrainOn();
  document.querySelectorAll("#missions li").forEach((li) => li.classList.toggle("open", li.dataset.missionId === missionId));
}

// ---- the editor ---------------------------------------------------------------------------------
function renderEditor() {
  const form = $("fields");
  form.replaceChildren();
  const doc = S.doc;
  for (const [path, label, kind, step, taskKind, currentKind] of FIELDS) {
    if (taskKind && doc.task.kind !== taskKind) { continue; }
    if (currentKind && getPath(doc, "environment.current.kind") !== currentKind) { continue; }
    const row = document.createElement("label");
    row.append(labelled("span", label));
    let input;
    if (kind.startsWith("select:")) {
      input = document.createElement("select");
      input.replaceChildren(...kind.slice(7).split(",").map((v) => new Option(v, v)));
    } else if (kind.startsWith("checkbox:")) {
      input = document.createElement("input");
      input.type = "checkbox";
    } else {
      input = document.createElement("input");
      input.type = kind;
      if (step) { input.step = String(step); }
    }
    input.id = "field-" + path.replace(/\./g, "-");
    input.dataset.path = path;
    const value = getPath(doc, path);
    if (kind.startsWith("select:")) {  // an omitted choice shows its default, as the other fields do
      const fallback = defaultOf(path);
      input.value = value === undefined || value === null ? (fallback === undefined ? "" : String(fallback)) : String(value);
      input.title = fallback === undefined ? "" : `default ${fallback}${value === undefined ? " (omitted: the default applies)" : ""}`;
      input.onchange = () => { setPath(S.doc, path, input.value); edited(); };
    } else if (kind.startsWith("checkbox:")) {
      input.checked = value === undefined || value === null ? kind.slice(9) === "true" : Boolean(value);
      input.onchange = () => { setPath(S.doc, path, input.checked); edited(); };
    } else {
      input.value = value === undefined || value === null ? "" : String(value);
      describeField(input, path, !(value === undefined || value === null));
      input.onchange = () => {
        const raw = input.value;
        const v = kind === "number" ? (raw === "" ? undefined : Number(raw)) : raw;
        setPath(S.doc, path, v);
        if (path.startsWith("origin.") && S.doc.origin.lat_deg === undefined && S.doc.origin.lon_deg === undefined) {
          delete S.doc.origin;  // both cleared: a mission in its local frame only
        }
        edited();
      };
    }
    row.appendChild(input);
    const err = document.createElement("div");
    err.className = "error"; err.dataset.path = jsonPathOf(path);
    form.appendChild(row); form.appendChild(err);
  }
  renderWaypoints(); renderObstacles();
  $("json").value = JSON.stringify(doc, null, 2);
}

function numberCell(value, onchange, id) {
  const td = document.createElement("td");
  const input = document.createElement("input");
  input.type = "number"; input.step = "0.5"; input.value = String(value); input.id = id;
  input.onchange = () => onchange(Number(input.value));
  td.appendChild(input);
  return td;
}

function deleteCell(ondelete) {  // the row's delete button
  const td = document.createElement("td");
  const button = labelled("button", "\u00d7");
  button.type = "button";
  button.title = "delete";
  button.onclick = ondelete;
  td.append(button);
  return td;
}

function renderWaypoints() {
  const body = $("waypoints").querySelector("tbody");
  body.replaceChildren();
  const wps = getPath(S.doc, "route.waypoints_m") || [];
  wps.forEach((wp, i) => {
    const tr = document.createElement("tr");
    tr.append(labelled("td", String(i)));
    tr.appendChild(numberCell(wp[0], (v) => { wps[i][0] = v; edited(); }, `wp-${i}-north`));
    tr.appendChild(numberCell(wp[1], (v) => { wps[i][1] = v; edited(); }, `wp-${i}-east`));
    tr.appendChild(deleteCell(() => { wps.splice(i, 1); edited(true); }));
    body.appendChild(tr);
  });
}

function renderObstacles() {
  const body = $("obstacles").querySelector("tbody");
  body.replaceChildren();
  const obstacles = getPath(S.doc, "environment.obstacles") || [];
  obstacles.forEach((o, i) => {
    const tr = document.createElement("tr");
    tr.append(labelled("td", String(i)));
    if (o.shape === "circle") {
      tr.appendChild(numberCell(o.center_m[0], (v) => { o.center_m[0] = v; edited(); }, `ob-${i}-north`));
      tr.appendChild(numberCell(o.center_m[1], (v) => { o.center_m[1] = v; edited(); }, `ob-${i}-east`));
      tr.appendChild(numberCell(o.radius_m, (v) => { o.radius_m = v; edited(); }, `ob-${i}-radius`));
    } else {
      const cell = labelled("td", `polygon, ${o.points_m.length} points`);
      cell.colSpan = 3;
      tr.append(cell);
    }
    tr.appendChild(deleteCell(() => { obstacles.splice(i, 1); edited(true); }));
    body.appendChild(tr);
  });
}

function edited(structural = false) {  // structural: rows were added or removed, redraw the tables
  setDirty(true);
  chart.setMission(S.doc, false);
  if (structural) { renderWaypoints(); renderObstacles(); }
  $("json").value = JSON.stringify(S.doc, null, 2);
  clearTimeout(S.validateTimer);
  S.validateTimer = setTimeout(validateAndShow, 250);
}

function showErrors(errors) {
  document.querySelectorAll(".error").forEach((e) => { e.textContent = ""; });
  document.querySelectorAll(".invalid").forEach((e) => e.classList.remove("invalid"));
  $("errors").replaceChildren();
  for (const e of errors) {
    const slot = [...document.querySelectorAll(".error")].find((el) => el.dataset.path === e.path);
    if (slot) { slot.textContent = e.message; slot.previousSibling?.querySelector?.("input,select")?.classList.add("invalid"); }
    const li = document.createElement("li");
    li.textContent = `${e.path || "(document)"}: ${e.message}`;
    $("errors").appendChild(li);
  }
}

async function validateAndShow() {
  const r = await api("POST", "/api/missions/validate", S.doc);
  if (r.status === 422) { showErrors(r.data.detail); $("run").disabled = true; return false; }
  showErrors([]);
  $("run").disabled = false;
  $("mission-title").textContent = S.doc.name;
  await showIn3d();
  return true;
}

async function showIn3d() {
  if (S.liveRun) { return; }  // the 3-D view follows the live run until it ends
  S.showing = (S.showing || 0) + 1;
  try {
    const r = await api("POST", live("/api/live/show"), { mission: S.doc });
    if (r.ok) { S.shownRevision = Math.max(S.shownRevision, r.data.draft_revision); }
  } finally { S.showing -= 1; }
}

async function pollDraft() {  // edits made in the 3-D view come back as a new draft revision
  if (!S.doc || S.showing) { return; }
  const r = await api("GET", live("/api/live/draft"));
  if (r.ok && r.data.mission && r.data.edited_in_3d && r.data.revision > S.shownRevision && !S.showing) {
    S.shownRevision = r.data.revision;
    S.doc = r.data.mission;
    renderEditor();
    chart.setMission(S.doc, false);
    setDirty(true);
    const check = await api("POST", "/api/missions/validate", S.doc);
    showErrors(check.status === 422 ? check.data.detail : []);
  }
}

async function save(asNew) {
  let doc = S.doc;
  if (asNew) {
    const name = window.prompt("Save as (mission name):", doc.name + "-copy");
    if (!name) { return; }
    doc = { ...doc, name };
  }
  const r = (S.missionId && !asNew)
    ? await api("PUT", `/api/missions/${S.missionId}`, doc, { "if-match": `"${S.revision}"` })
    : await api("POST", "/api/missions", doc);
  if (r.status === 422) { showErrors(r.data.detail); say("not saved: see the problems listed", true); return; }
  if (r.status === 412) { say("someone saved this mission meanwhile: reload it", true); return; }
  if (!r.ok) { say(`not saved: ${r.data && r.data.detail}`, true); return; }
  S.doc = r.data.mission; S.missionId = r.data.id; S.revision = r.data.revision;
  setDirty(false);
  $("import-current").disabled = false;
  $("mission-title").textContent = S.doc.name;
  say(`saved as ${r.data.id} (revision ${r.data.revision})`);
  await loadSaved();
}

// ---- runs, replay, plots --------------------------------------------------------------------------
async function run() {
  if (!(await validateAndShow())) { say("fix the mission first", true); return; }
  const body = { planner: $("planner").value, seed: Number($("seed").value) };
  if ($("rules").value) { body.rules_id = $("rules").value; }
  if (S.missionId && !S.dirty) { body.mission_id = S.missionId; } else { body.mission = S.doc; }
  if ($("live").checked) { body.live = true; body.speed = speedValue(); body.session_id = S.session; }
  const r = await api("POST", "/api/runs", body);
  if (!r.ok) {
    const detail = Array.isArray(r.data.detail) ? r.data.detail.map((e) => `${e.path}: ${e.message}`).join("; ") : r.data.detail;
    $("run-status").textContent = `refused: ${detail}`; return;
  }
  if (body.live) { watchLive(r.data.id); return; }
  $("run-status").textContent = "queued";
  let status = r.data;
  while (status.status === "queued" || status.status === "running") {
    await new Promise((ok) => setTimeout(ok, 300));
    status = (await api("GET", `/api/runs/${r.data.id}`)).data;
    $("run-status").textContent = status.note ? `${status.status}: ${status.note}` : status.status;
  }
  if (status.status !== "succeeded") { $("run-status").textContent = `${status.status}: ${status.error || ""}`; return; }
  const m = status.metrics;
  const headline = m.wall_distance_rmse_m !== null ? `wall RMSE ${m.wall_distance_rmse_m.toFixed(2)} m`
    : m.target_band_frac !== null ? `target band ${(100 * m.target_band_frac).toFixed(0)} %` : `path ${m.path_length_m.toFixed(0)} m`;
  $("run-status").textContent = `succeeded: ${headline}, ${m.collisions} collisions, goal ${m.reached_goal ? "reached" : "not reached"}`;
  $("run-status").dataset.runId = status.id;
  await loadRuns();
  await openRun(status.id);
}

function headlineOf(m) {
  if (!m) { return ""; }
  if (m.wall_distance_rmse_m !== null && m.wall_distance_rmse_m !== undefined) { return `wall RMSE ${m.wall_distance_rmse_m.toFixed(2)} m`; }
  if (m.target_band_frac !== null && m.target_band_frac !== undefined) { return `target band ${(100 * m.target_band_frac).toFixed(0)} %`; }
  return m.path_length_m !== undefined ? `path ${m.path_length_m.toFixed(0)} m` : "";
}

function watchLive(runId) {  // a live run: its events as it flies (the 3-D view is the session's)
  S.liveRun = runId; S.runId = null; S.playing = true;
  $("play").disabled = false; $("play").textContent = "Pause"; $("stop").disabled = false;
  $("scrub").disabled = true;
  chart.setTracks([]); chart.setLive(null);
  $("live-changes").hidden = false; $("chg-status").textContent = "";
  const events = new EventSource(`/api/runs/${runId}/events`);
  events.addEventListener("change", (ev) => {
    const d = JSON.parse(ev.data);
    $("chg-status").textContent = `${d.kind.replace("_", " ")} at ${d.t_s.toFixed(1)} s`;
  });
  events.addEventListener("step", (ev) => {
    const d = JSON.parse(ev.data);
    $("clock").textContent = `${d.t_s.toFixed(1)} s live`;
    $("run-status").textContent = `live${d.paused ? " (paused)" : ""}: ${headlineOf(d.metrics)}`;
    if (d.position_m[0] !== null) { chart.setLive(d.position_m, d.heading_deg); }
  });
  events.addEventListener("end", async (ev) => {
    events.close();
    const d = JSON.parse(ev.data);
    S.liveRun = null; $("stop").disabled = true; $("play").disabled = true; chart.setLive(null);
    $("live-changes").hidden = true;
    $("run-status").textContent = d.status === "succeeded"
      ? `${d.stopped ? "stopped" : "succeeded"}: ${headlineOf(d.metrics)}, ${d.metrics.collisions} collisions`
      : `${d.status}: ${d.error || ""}`;
    $("run-status").dataset.runId = runId;
    await loadRuns();
    if (d.status === "succeeded") {
      const t = await api("GET", `/api/runs/${runId}/trajectory`);
      S.table = t.data; drawRunPlots([{ label: runId, table: t.data }]); chart.setTracks([{ label: runId, table: t.data }]);
    }
  });
}

async function openRun(runId) {
  const t = await api("GET", `/api/runs/${runId}/trajectory`);
  S.runId = runId; S.table = t.data;
  drawRunPlots([{ label: runId, table: t.data }]);
  chart.setTracks([{ label: runId, table: t.data }]);
  $("export-track").disabled = !(S.doc && S.doc.origin);
  await api("POST", live("/api/live/play"), { run_id: runId, speed: speedValue() });
  S.playing = true;
  $("play").disabled = false; $("play").textContent = "Pause";
  $("scrub").disabled = false;
  $("scrub").max = String(t.data.series.t_s[t.data.rows - 1]);
}

function speedValue() { const v = $("speed").value; return v === "max" ? "max" : Number(v); }

function distanceSeries(table) {
  const s = table.series;
  if (S.doc && S.doc.task.kind === "target_following") {
    const y = s.t_s.map((_, i) => {
      const n = s.target_est_north_m[i], e = s.target_est_east_m[i];
      return n === null || e === null ? null : Math.hypot(n - s.north_m[i], e - s.east_m[i]);
    });
    return { y, title: "target distance (m, tracker estimate)", band: [S.doc.task.follow_distance_m - 1.0, S.doc.task.follow_distance_m + 1.5] };
  }
  const d = S.doc ? S.doc.task.wall_distance_m : undefined;
  return { y: s.wall_sensed_m, title: "wall distance (m, sensed)", band: d ? [d - 1, d + 1] : undefined };
}

function breakAtWrap(headings) {  // 359 -> 1 deg is a small turn, not a line across the plot
  return headings.map((h, i) => (i > 0 && h !== null && headings[i - 1] !== null && Math.abs(h - headings[i - 1]) > 180 ? null : h));
}

function drawRunPlots(entries, cursor) {
  S.plotted = entries;
  // a transit has no wall or target to keep a distance from: no distance plot
  $("distance-box").hidden = !(S.doc && ["wall_following", "target_following"].includes(S.doc.task.kind));
  const dist = entries.map((e) => ({ x: e.table.series.t_s, y: distanceSeries(e.table).y, label: e.label }));
  const first = distanceSeries(entries[0].table);
  $("distance-title").textContent = first.title;
  const xTitle = "time (s)";
  drawPlot($("plot-distance"), dist, { cursor, band: first.band, xTitle });
  drawPlot($("plot-heading"), entries.map((e) => ({ x: e.table.series.t_s, y: breakAtWrap(e.table.series.heading_deg), label: e.label })), { cursor, xTitle });
  drawPlot($("plot-speed"), entries.map((e) => ({ x: e.table.series.t_s, y: e.table.series.speed_mps, label: e.label })), { cursor, xTitle });
}

async function loadRuns() {
  if (!S.missionId) { $("runs").replaceChildren(labelled("li", "(save the mission to keep its runs together)")); return; }
  const r = await api("GET", `/api/runs?mission_id=${S.missionId}&limit=200`);
  S.runs = r.data.items.filter((x) => x.status === "succeeded");
  $("runs").replaceChildren();
  for (const x of S.runs) {
    const li = document.createElement("li");
    const box = document.createElement("input");
    box.type = "checkbox";
    box.value = x.id;
    const label = document.createElement("label");
    label.append(box, ` ${x.planner} seed ${x.seed}`);
    const replay = labelled("a", "replay");
    replay.href = "#";
    replay.dataset.run = x.id;
    replay.onclick = (ev) => { ev.preventDefault(); openRun(x.id); };
    li.append(label, " ", replay);
    $("runs").appendChild(li);
  }
  $("compare").disabled = S.runs.length < 2;
}

async function compareChecked() {
  const ids = [...$("runs").querySelectorAll("input:checked")].map((i) => i.value);
  if (ids.length < 2) { say("check two or more runs to compare", true); return; }
  const entries = [];
  for (const id of ids) {
    const t = await api("GET", `/api/runs/${id}/trajectory`);
    const meta = S.runs.find((x) => x.id === id);
    entries.push({ label: `${meta.planner} s${meta.seed}`, table: t.data });
  }
  drawRunPlots(entries);
  chart.setTracks(entries);
  showCheckedRuns(entries, ids.map((id) => S.runs.find((x) => x.id === id)));
  await api("POST", live("/api/live/compare"), { run_ids: ids });
  S.playing = false;
}

async function pollLive() {
  if (!S.runId) { return; }
  const r = await api("GET", live("/api/live"));
  if (!r.ok || r.data.run_id !== S.runId) { return; }
  S.playing = r.data.playing;
  $("play").textContent = r.data.playing ? "Pause" : "Play";
  if (document.activeElement !== $("scrub")) { $("scrub").value = String(r.data.t_s); }
  $("clock").textContent = `${r.data.t_s.toFixed(1)} / ${r.data.duration_s.toFixed(0)} s`;
  chart.setTime(r.data.t_s);
  if (S.plotted && S.plotted.length === 1) { drawRunPlots(S.plotted, r.data.t_s); }
}

// ---- other tools' files --------------------------------------------------------------------------
const SUFFIX_FORMATS = { geojson: "geojson", json: "geojson", plan: "qgc-plan", waypoints: "qgc-wpl", txt: "qgc-wpl" };

function showWarnings(warnings) {
  $("warnings").replaceChildren(...warnings.map((w) => labelled("li", w)));
}

function problemsOf(r) {
  return Array.isArray(r.data && r.data.detail) ? r.data.detail : [{ path: "", message: String(r.data && r.data.detail) }];
}

async function importFile() {
  const file = $("import-file").files[0];
  $("import-file").value = "";
  if (!file || !confirmDiscard()) { return; }
  const format = $("import-format").value || SUFFIX_FORMATS[file.name.split(".").pop().toLowerCase()];
  if (!format) { say(`cannot tell the format of ${file.name}: choose one`, true); return; }
  const query = new URLSearchParams({ format, name: file.name.replace(/\.[^.]*$/, "") || "imported" });
  if ($("import-origin").value.trim()) { query.set("origin", $("import-origin").value.trim()); }
  const r = await api("POST", `/api/missions/import?${query}`, file);
  if (!r.ok) {
    showErrors(problemsOf(r).map((e) => ({ path: `${file.name}: ${e.path}`, message: e.message })));
    say(`${file.name} was not imported: see the problems listed`, true); return;
  }
  await openDocument(r.data.mission, null, null);
  setDirty(true);
  showWarnings(r.data.warnings);
  say(`imported ${file.name} (${format}): save it to keep it`);
  await validateAndShow();
}

async function importCurrent() {
  const file = $("import-current").files[0];
  $("import-current").value = "";
  if (!file) { return; }
  if (!S.missionId || S.dirty) { say("save the mission first: the current is read into the stored mission", true); return; }
  say(`reading ${file.name} ...`);
  const r = await api("POST", `/api/missions/${S.missionId}/current`, file);
  if (!r.ok) { showErrors(problemsOf(r)); say(`${file.name}: no current read`, true); return; }
  S.doc = r.data.mission;
  renderEditor(); edited(true);
  showWarnings(r.data.warnings);
  say(`current from ${file.name}: save to keep it`);
}

async function downloadFrom(url, init, fallbackName) {  // a file answer of the API, saved by the browser
  init.headers = { ...(init.headers || {}) };
  if (S.token && init.method !== "GET") { init.headers.authorization = "Bearer " + S.token; }
  const response = await fetch(url, init);
  if (!response.ok) {
    let detail = await response.text();
    try { detail = JSON.parse(detail).detail; } catch (e) { /* text as it came */ }
    const problems = Array.isArray(detail) ? detail : [{ path: "", message: String(detail) }];
    showErrors(problems); say("not exported: see the problems listed", true); return null;
  }
  const match = /filename="([^"]+)"/.exec(response.headers.get("content-disposition") || "");
  const a = document.createElement("a");
  a.href = URL.createObjectURL(await response.blob()); a.download = match ? match[1] : fallbackName; a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
  return response;
}

async function exportMission() {
  const format = $("export-format").value;
  const response = await downloadFrom(`/api/missions/export?format=${format}`, {
    method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify(S.doc) }, `${S.doc.name}.${format}`);
  if (response) {
    showWarnings(JSON.parse(response.headers.get("x-export-warnings") || "[]"));
    say(`exported ${S.doc.name} as ${format}`);
  }
}

async function exportTrack() {
  if (!S.runId) { return; }
  const response = await downloadFrom(`/api/runs/${S.runId}/trajectory?format=geojson`, { method: "GET" },
    `${S.runId}.geojson`);
  if (response) { say(`exported the track of run ${S.runId}`); }
}

// ---- optimisation --------------------------------------------------------------------------------
async function optimise() {
  const body = { kind: "optimize", method: $("opt-method").value, population: Number($("opt-population").value),
                 iterations: Number($("opt-iterations").value), episodes: 1 };
  if ($("opt-clearance").value !== "") { body.clearance_margin_m = Number($("opt-clearance").value); }
  if (S.missionId && !S.dirty) { body.mission_id = S.missionId; } else { body.mission = S.doc; }
  const also = [...$("opt-also").selectedOptions].map((o) => o.value);
  if (also.length) { body.also_mission_ids = also; }
  const r = await api("POST", "/api/jobs", body);
  if (!r.ok) { $("opt-status").textContent = `refused: ${JSON.stringify(r.data.detail)}`; return; }
  const jobId = r.data.id;
  $("opt-cancel").disabled = false;
  $("opt-cancel").onclick = () => api("DELETE", `/api/jobs/${jobId}`);
  followJob(jobId, (job) => {
    const p = job.progress;
    $("opt-status").textContent = jobLine(job);
    $("opt-status").dataset.status = job.status;
    drawPlot($("plot-convergence"), [{ x: p.history.map((_, i) => i + 1), y: p.history, label: "best fitness" }],
             { xTitle: "iteration", yTitle: "best fitness (lower is better)" });
  }, () => { $("opt-cancel").disabled = true; loadLibrary(); });
}

// ---- wiring -----------------------------------------------------------------------------------------
const chart = new MissionChart($("chart"), () => { renderWaypoints(); renderObstacles(); edited(); });
window.studioChart = chart;  // the browser tests read chart.project()

function wire() {
  wireResults();
  wireExperiment();
  $("import-file").onchange = importFile;
  $("mission-filter").oninput = showSaved;
  $("import-current").onchange = importCurrent;
  $("export").onclick = exportMission;
  $("export-track").onclick = exportTrack;
  for (const [box, view] of [["show-3d", "view3d"], ["show-chart", "chart"]]) {
    $(box).onchange = () => { $(view).style.display = $(box).checked ? "" : "none"; };
  }
  $("save").onclick = () => save(false);
  $("save-as").onclick = () => save(true);
  $("run").onclick = run;
  $("compare").onclick = compareChecked;
  $("optimise").onclick = optimise;
  $("add-waypoint").onclick = () => {
    const wps = getPath(S.doc, "route.waypoints_m") || [];
    const last = wps[wps.length - 1] || S.doc.start.position_m;
    wps.push([last[0] + 10, last[1]]); setPath(S.doc, "route.waypoints_m", wps); edited(true);
  };
  $("add-obstacle").onclick = () => {
    const obstacles = getPath(S.doc, "environment.obstacles") || [];
    const wps = getPath(S.doc, "route.waypoints_m") || [S.doc.start.position_m];
    const at = wps[Math.floor(wps.length / 2)];
    obstacles.push({ shape: "circle", center_m: [at[0], at[1]], radius_m: 2.0 });
    setPath(S.doc, "environment.obstacles", obstacles); edited(true);
  };
  $("apply-json").onclick = () => {
    try { S.doc = JSON.parse($("json").value); } catch (e) { showErrors([{ path: "", message: "not JSON: " + e.message }]); return; }
    renderEditor(); edited(true);
  };
  $("download").onclick = () => {
    const blob = new Blob([JSON.stringify(S.doc, null, 2) + "\n"], { type: "application/json" });
    const a = document.createElement("a");
    a.href = URL.createObjectURL(blob); a.download = `${S.doc.name}.json`; a.click();
    URL.revokeObjectURL(a.href);
  };
  $("upload").onchange = async () => {
    const file = $("upload").files[0];
    if (!file || !confirmDiscard()) { return; }
    let doc;
    try { doc = JSON.parse(await file.text()); } catch (e) { say(`${file.name} is not JSON`, true); return; }
    await openDocument(doc, null, null);
    setDirty(true);
    await validateAndShow();
  };
  document.querySelectorAll("#edit-tools button[data-mode]").forEach((b) => {
    b.onclick = async () => {
      document.querySelectorAll("#edit-tools button[data-mode]").forEach((x) => x.classList.toggle("active", x === b));
      await api("POST", live("/api/live/mode"), { mode: b.dataset.mode });
      if (S.doc && (!S.runId || !S.playing)) { await showIn3d(); }
    };
  });
  $("view").onchange = () => api("POST", live("/api/live/camera"), { view: $("view").value });
  $("follow").onchange = () => api("POST", live("/api/live/camera"), { follow: $("follow").checked });
  $("stop").onclick = () => { if (S.liveRun) { api("POST", `/api/runs/${S.liveRun}/stop`); } };
  wireLiveChanges();
  $("play").onclick = async () => {
    if (S.liveRun) {
      const r = await api("POST", `/api/runs/${S.liveRun}/${S.playing ? "pause" : "resume"}`);
      if (r.ok) { S.playing = !r.data.live.paused; $("play").textContent = S.playing ? "Pause" : "Play"; }
      return;
    }
    const r = await api("POST", live("/api/live/control"), { playing: !S.playing });
    if (r.ok) { S.playing = r.data.playing; $("play").textContent = S.playing ? "Pause" : "Play"; }
  };
  $("speed").onchange = () => api("POST", live("/api/live/control"), { speed: speedValue() });
  $("scrub").onchange = () => api("POST", live("/api/live/control"), { t_s: Number($("scrub").value) });
  window.addEventListener("beforeunload", (ev) => { if (S.dirty) { ev.preventDefault(); ev.returnValue = ""; } });
  setInterval(pollDraft, 800);
  setInterval(pollLive, 500);
}

wire();
openSession();
loadSchema().then(() => { describeBuilderFields(); if (S.doc) { renderEditor(); } });
api("GET", "/api/health").then((r) => { chart.tiles = Boolean(r.ok && r.data.tiles); chart.draw(); });
loadLibrary().catch((e) => say(`cannot reach the studio API: ${e}`, true));
