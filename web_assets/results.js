"use strict";
// Results in the studio: comparing planners over paired seeds (a sweep job: the table the CLI's compare
// prints, every seed with its run to replay, CSV), the jobs page (progress, time left, cancel), figures
// exported as PNG or SVG, mission builders and renaming rule sets. Uses studio.js's api, $, S, say,
// labelled, downloadFrom, problemsOf, openRun, openDocument, drawRunPlots and chart.

const PLANNER_NAMES = ["fixed_fuzzy", "apf", "los", "carrot", "pso_fuzzy", "aco_pso_fuzzy"];

function problemText(r) {  // a refusal in a line: each problem's path and message
  return problemsOf(r).map((e) => (e.path ? `${e.path}: ${e.message}` : e.message)).join("; ");
}

// ---- a job's progress in words: done of total, and the time left at the rate so far ----
function jobEtaS(job) {  // the service's own clock: started and last update, for the evaluations left
  const p = job.progress;
  if (job.status !== "running" || !job.started_at || !(p.evaluations_done > 0)) { return null; }
  const perEval = (Date.parse(job.updated_at) - Date.parse(job.started_at)) / p.evaluations_done;
  return Math.ceil(perEval * (p.evaluations_total - p.evaluations_done) / 1000);
}

function jobLine(job) {
  const p = job.progress, eta = jobEtaS(job);
  const unit = job.kind === "sweep" ? "episodes" : "evaluations";
  return `${job.status}: ${p.evaluations_done}/${p.evaluations_total} ${unit}` +
    (p.best_fitness !== null && p.best_fitness !== undefined ? `, best ${p.best_fitness.toFixed(4)} (lower is better)` : "") +
    (eta !== null ? `, about ${eta} s left` : "") + (job.note ? ` (${job.note})` : "");
}

function followJob(jobId, onEvent, onEnd) {  // a job's server-sent events until it is over
  const source = new EventSource(`/api/jobs/${jobId}/events`);
  const handle = (ev) => {
    const job = JSON.parse(ev.data);
    onEvent(job);
    if (ev.type === "status") { source.close(); onEnd(job); }
  };
  source.addEventListener("progress", handle);
  source.addEventListener("status", handle);
  return source;
}

// ---- comparing planners over paired seeds ---------------------------------------------------------
function fillSweepPlanners() {
  $("sweep-planners").replaceChildren(...PLANNER_NAMES.map((name) => {
    const box = document.createElement("input");
    box.type = "checkbox"; box.value = name; box.checked = ["fixed_fuzzy", "los"].includes(name);
    const label = document.createElement("label");
    label.append(box, ` ${name}`);
    return label;
  }));
}

async function comparePlanners() {
  const planners = [...$("sweep-planners").querySelectorAll("input:checked")].map((b) => b.value);
  if (planners.length < 2) { say("check two or more planners to compare", true); return; }
  const body = { kind: "sweep", missions: [S.missionId && !S.dirty ? S.missionId : S.doc], planners,
                 seeds: Number($("sweep-seeds").value) };
  const rulesKind = S.rulesKinds && S.rulesKinds[$("rules").value];
  if (rulesKind && planners.includes(rulesKind)) { body.rules = { [rulesKind]: $("rules").value }; }
  const r = await api("POST", "/api/jobs", body);
  if (!r.ok) { $("sweep-status").textContent = `refused: ${problemText(r)}`; return; }
  $("sweep").disabled = true;
  followJob(r.data.id, (job) => { $("sweep-status").textContent = jobLine(job); $("sweep-status").dataset.status = job.status; },
            (job) => { $("sweep").disabled = false; if (job.status === "succeeded") { showSweep(job); } });
}

function formatNumber(value) {  // as the CLI's compare prints them: three decimals
  if (value === null || value === undefined) { return "-"; }
  if (typeof value === "boolean") { return value ? "yes" : "no"; }
  return value.toFixed(3);
}

function formatValue(value) {  // one seed's value: counts as counts
  return typeof value === "number" && Number.isInteger(value) ? String(value) : formatNumber(value);
}

function headerRow(cells) {
  const tr = document.createElement("tr");
  tr.append(...cells.map((c) => labelled("th", c)));
  return tr;
}

function numberCellOf(text) {
  const td = labelled("td", text);
  td.className = "num";
  return td;
}

function showSweep(job) {  // the table the CLI's compare prints, for the sweep's (first) mission
  const mission = job.result.missions[0];
  S.sweep = job;
  $("results").hidden = false;
  $("results-title").textContent = `${mission.mission_name}: ${job.result.seeds.length} paired seeds, median [IQR]`;
  $("compare-table").tHead.replaceChildren(headerRow(["planner", ...mission.columns, "p vs fixed", ""]));
  const rows = mission.planners.map((entry) => {
    const tr = document.createElement("tr");
    tr.dataset.planner = entry.planner;
    tr.append(labelled("td", entry.planner));
    for (const column of mission.columns) {
      const median = entry.median[column], iqr = entry.iqr[column];
      const cell = numberCellOf(median === null || median === undefined ? "-" : `${formatNumber(median)} [${formatNumber(iqr)}]`);
      cell.dataset.metric = column;
      tr.append(cell);
    }
    tr.append(numberCellOf(entry.p_value_vs_fixed === null ? "-" : entry.p_value_vs_fixed.toPrecision(3)));
    tr.append(labelled("td", entry.speed_mismatch ? "speed differs > 5 %" : ""));
    if (entry.speed_mismatch) { tr.classList.add("speed-mismatch"); }
    return tr;
  });
  $("compare-table").tBodies[0].replaceChildren(...rows);
  $("compare-note").textContent = `p: Wilcoxon signed-rank test of ${mission.columns[0]} against fixed_fuzzy over the ` +
    "paired seeds (two-sided; - when it cannot be computed). A highlighted planner flies at a mean speed more than " +
    "5 % from fixed_fuzzy's: compare its accuracy with care.";
  $("sweep-csv").hidden = false;
  $("sweep-csv").onclick = () => downloadFrom(`/api/jobs/${job.id}/seeds?format=csv`, { method: "GET" }, `sweep-${job.id}.csv`);
  showSweepSeeds(job, mission);
}

function showSweepSeeds(job, mission) {  // every seed of every planner, each replayable as a stored run
  const headline = mission.columns[0];
  $("seed-table").tHead.replaceChildren(headerRow(["planner", "seed", headline, "collisions", "mean_speed_mps", "run", ""]));
  const rows = [];
  for (const entry of mission.planners) {
    entry.runs.forEach((run, k) => {
      const metrics = entry.per_seed[k];
      const tr = document.createElement("tr");
      tr.dataset.planner = entry.planner; tr.dataset.seed = String(run.seed);
      const runCell = labelled("td", run.run_id || "-");
      const button = labelled("button", "replay");
      button.onclick = () => replaySeed(job.id, entry.planner, run.seed, runCell, button);
      const action = document.createElement("td");
      action.append(button);
      tr.append(labelled("td", entry.planner), numberCellOf(String(run.seed)), numberCellOf(formatValue(metrics[headline])),
                numberCellOf(formatValue(metrics.collisions)), numberCellOf(formatValue(metrics.mean_speed_mps)), runCell, action);
      rows.push(tr);
    });
  }
  $("seed-table").tBodies[0].replaceChildren(...rows);
  $("seeds-box").hidden = false;
}

async function replaySeed(jobId, planner, seed, runCell, button) {  // the seed's run: made once, then replayed
  button.disabled = true;
  try {
    const r = await api("POST", `/api/jobs/${jobId}/runs`, { mission: 0, planner, seed });
    if (!r.ok) { say(`cannot replay: ${problemText(r)}`, true); return; }
    runCell.textContent = r.data.id;
    let run = r.data;
    while (run.status === "queued" || run.status === "running") {
      runCell.textContent = `${r.data.id} (${run.status})`;
      await new Promise((ok) => setTimeout(ok, 300));
      run = (await api("GET", `/api/runs/${r.data.id}`)).data;
    }
    runCell.textContent = run.id;
    if (run.status !== "succeeded") { say(`run ${run.id} ${run.status}: ${run.error || ""}`, true); return; }
    await loadRuns();
    await openRun(run.id);
    say(`replaying ${planner} seed ${seed} (run ${run.id})`);
  } finally { button.disabled = false; }
}

function showCheckedRuns(entries, records) {  // stored runs side by side: each metric a row
  $("results").hidden = false;
  $("results-title").textContent = `${records.length} runs of ${S.doc.name}, side by side`;
  $("compare-table").tHead.replaceChildren(headerRow(["metric", ...entries.map((e) => e.label)]));
  const keys = Object.keys(records[0].metrics || {}).filter((k) =>
    records.some((r) => r.metrics && (typeof r.metrics[k] === "number" || typeof r.metrics[k] === "boolean")));
  $("compare-table").tBodies[0].replaceChildren(...keys.map((key) => {
    const tr = document.createElement("tr");
    tr.append(labelled("td", key), ...records.map((r) => numberCellOf(formatValue(r.metrics[key]))));
    return tr;
  }));
  $("compare-note").textContent = "one run each: for medians and a test over many seeds, compare planners";
  $("sweep-csv").hidden = true; $("seeds-box").hidden = true;
}

// ---- the jobs page ---------------------------------------------------------------------------------
async function loadJobs() {  // every job, newest first
  const items = [];
  let cursor = null;
  do {
    const page = await api("GET", "/api/jobs?limit=200" + (cursor ? `&cursor=${encodeURIComponent(cursor)}` : ""));
    if (!page.ok) { break; }
    items.push(...page.data.items);
    cursor = page.data.next_cursor;
  } while (cursor && items.length < 5000);
  return items.reverse();
}

function jobActions(job) {
  const td = document.createElement("td");
  if (job.status === "queued" || job.status === "running" || job.status === "interrupted") {
    const cancel = labelled("button", "Cancel");
    cancel.onclick = async () => { cancel.disabled = true; await api("DELETE", `/api/jobs/${job.id}`); await showJobs(); };
    td.append(cancel);
  }
  if (job.status === "interrupted") {
    const resume = labelled("button", "Resume");
    resume.onclick = async () => { await api("POST", `/api/jobs/${job.id}/resume`); await showJobs(); };
    td.append(resume);
  }
  if (job.status === "succeeded" && job.kind === "sweep") {
    const show = labelled("button", "Show results");
    show.onclick = () => { $("jobs").close(); showSweep(job); $("results").scrollIntoView(); };
    td.append(show);
  }
  if (job.status === "succeeded" && job.kind === "experiment" && job.result) {
    // an experiment's report and results, as auv-studio experiment writes them
    const { report_md: report, ...results } = job.result;
    const figures = labelled("button", "Figures");
    figures.title = "distance and heading against time per mission: median and 10-90 % band over episodes";
    figures.onclick = () => { $("jobs").close(); showExperimentFigures(job); };
    td.append(figures);
    for (const [name, text, type] of [["report.md", report, "text/markdown"],
                                      ["results.json", JSON.stringify(results, null, 1), "application/json"]]) {
      const save = labelled("button", name);
      save.onclick = () => {
        const a = document.createElement("a");
        a.href = URL.createObjectURL(new Blob([text], { type })); a.download = name; a.click();
      };
      td.append(save);
    }
  }
  if (job.kind === "experiment") {
    const extend = labelled("button", "Extend");
    extend.title = "a new experiment from this one's plan, taking the pieces it finished";
    extend.onclick = () => { $("jobs").close(); openExperiment(job); };
    td.append(extend);
  }
  if (job.status === "succeeded" && job.kind === "optimize" && job.result && job.result.rules_id) {
    const use = labelled("button", "Use rules");
    use.onclick = () => { $("rules").value = job.result.rules_id; $("jobs").close(); say(`rules ${job.result.rules_id} chosen`); };
    td.append(use);
  }
  return td;
}

async function showJobs() {
  const jobs = await loadJobs();
  $("jobs-table").tBodies[0].replaceChildren(...jobs.map((job) => {
    const tr = document.createElement("tr");
    tr.dataset.jobId = job.id; tr.dataset.status = job.status;
    const title = labelled("td", job.title || job.kind);
    title.append(labelled("small", ` ${job.id}`));
    const progress = document.createElement("td");
    const bar = document.createElement("progress");
    bar.max = job.progress.evaluations_total; bar.value = job.progress.evaluations_done;
    progress.append(bar, ` ${job.progress.evaluations_done}/${job.progress.evaluations_total}`);
    const eta = jobEtaS(job);
    tr.append(title, labelled("td", job.error ? `${job.status}: ${job.error}` : job.status), progress,
              labelled("td", eta === null ? "" : `about ${eta} s`), labelled("td", job.created_at.replace("T", " ").slice(0, 19)),
              jobActions(job));
    return tr;
  }));
  if (!jobs.length) { $("jobs-table").tBodies[0].replaceChildren(labelled("tr", "no jobs yet")); }
}

// ---- figures: PNG as shown, SVG drawn again ----------------------------------------------------------
function figureDrawer(name) {
  if (name === "chart") {
    const canvas = $("chart");
    return { canvas, width: canvas.clientWidth, height: canvas.clientHeight, ready: Boolean(S.doc),
             draw: (ctx) => { const real = chart.ctx; chart.ctx = ctx; try { chart.draw(); } finally { chart.ctx = real; } } };
  }
  const canvas = $(name);
  return { canvas, width: canvas.width, height: canvas.height, ready: Boolean(canvas.lastPlot),
           draw: (ctx) => drawPlot({ getContext: () => ctx, width: canvas.width, height: canvas.height, dataset: {} }, ...canvas.lastPlot) };
}

function wireFigureExports() {
  for (const slot of document.querySelectorAll(".fig-export")) {
    for (const format of ["png", "svg"]) {
      const button = labelled("button", format.toUpperCase());
      button.type = "button"; button.dataset.format = format;
      button.title = `save this figure as ${format.toUpperCase()}`;
      button.onclick = () => {
        const figure = figureDrawer(slot.dataset.figure);
        if (!figure.ready) { say("nothing drawn there yet", true); return; }
        const stem = `${S.doc ? S.doc.name : "studio"}-${slot.dataset.figure.replace("plot-", "")}`;
        exportFigure(figure.canvas, stem, format, figure.draw, figure.width, figure.height);
      };
      slot.append(button);
    }
  }
}

// ---- mission builders -------------------------------------------------------------------------------
function builderKind() { return $("build-kind").value; }

function showBuilderFields() {
  document.querySelectorAll("[data-builder]").forEach((el) => { el.hidden = el.dataset.builder !== builderKind(); });
}

function describeBuilderFields() {  // each omitted number shows the builder's default, from the API's schema
  const specs = { canal: S.schemas && S.schemas.CanalSpec, target: S.schemas && S.schemas.TargetSpec };
  document.querySelectorAll("[data-builder] [data-field]").forEach((input) => {
    const spec = specs[input.closest("[data-builder]").dataset.builder];
    const field = spec && spec.properties ? spec.properties[input.dataset.field] : undefined;
    if (field && field.default !== undefined && field.default !== null && input.tagName === "INPUT") {
      input.placeholder = String(field.default); input.title = `default ${field.default}`;
    }
  });
}

function parsePoints(text) {  // "0,0 150,0" -> [[0, 0], [150, 0]] (what the API then checks)
  return text.trim().split(/[\s;]+/).filter(Boolean).map((pair) => pair.split(",").map(Number));
}

async function buildMission() {
  if (!confirmDiscard()) { return; }
  const kind = builderKind(), body = { kind };
  if (kind === "canal") { body.centreline_m = parsePoints($("build-centreline").value); }
  document.querySelectorAll(`[data-builder="${kind}"] [data-field]`).forEach((input) => {
    if (input.value !== "") { body[input.dataset.field] = input.tagName === "SELECT" ? input.value : Number(input.value); }
  });
  const r = await api("POST", "/api/missions/build", body);
  if (!r.ok) { showErrors(problemsOf(r).map((e) => ({ path: `new ${kind}: ${e.path}`, message: e.message }))); say(`no ${kind} mission made: see the problems listed`, true); return; }
  await openDocument(r.data.mission, null, null);
  setDirty(true);
  say(`made a ${kind} mission: edit it, run it, save it to keep it`);
  await validateAndShow();
}

// ---- rule sets: a name of your own ------------------------------------------------------------------
async function renameRules() {
  const id = $("rules").value;
  if (!id) { say("choose a stored rule set to rename", true); return; }
  const current = S.rulesNames ? S.rulesNames[id] : "";
  const name = window.prompt("New name for this rule set:", current);
  if (!name || name === current) { return; }
  const r = await api("PATCH", `/api/rules/${id}`, { name });
  if (!r.ok) { say(`not renamed: ${problemText(r)}`, true); return; }
  await loadLibrary();
  $("rules").value = id;
  say(`rule set ${id} is now "${r.data.name}"`);
}

// ---- a live run's world changed by the operator --------------------------------------------------
async function changeLive(body) {
  if (!S.liveRun) { return; }
  const r = await api("POST", `/api/runs/${S.liveRun}/changes`, body);
  if (!r.ok) { $("chg-status").textContent = `refused: ${problemText(r)}`; return; }
  const changes = r.data.live ? r.data.live.changes : [];
  const last = changes[changes.length - 1];
  $("chg-status").textContent = last ? `${last.kind.replace("_", " ")} at ${last.t_s.toFixed(1)} s` : "recorded";
}

function obstacleField() {  // "north,east,radius" -> numbers (the API checks them)
  const [north, east, radius] = $("chg-obstacle").value.split(",").map((v) => Number(v.trim()));
  return { north, east, radius };
}

function wireLiveChanges() {
  $("chg-current").onclick = () => changeLive({ kind: "current",
    velocity_mps: [Number($("chg-current-n").value), Number($("chg-current-e").value)] });
  $("chg-add").onclick = () => {
    const o = obstacleField();
    changeLive({ kind: "add_obstacle", obstacle: { shape: "circle", center_m: [o.north, o.east], radius_m: o.radius } });
  };
  $("chg-move").onclick = () => {
    const o = obstacleField();
    changeLive({ kind: "move_obstacle", index: Number($("chg-index").value), center_m: [o.north, o.east] });
  };
}

function wireResults() {
  fillSweepPlanners();
  wireFigureExports();
  $("sweep").onclick = comparePlanners;
  $("build-kind").onchange = showBuilderFields;
  $("build").onclick = buildMission;
  $("rules-rename").onclick = renameRules;
  $("rules").addEventListener("change", () => { $("rules-rename").disabled = !$("rules").value; });
  $("jobs-open").onclick = async () => { await showJobs(); $("jobs").showModal(); };
  $("jobs-close").onclick = () => $("jobs").close();
  setInterval(() => { if ($("jobs").open) { showJobs(); } }, 2000);
}
