"use strict";
// The experiment form: an auv-experiment/1 plan over saved missions (train on some, evaluate on
// others), sent as a job (POST /api/jobs {"kind": "experiment"}); "Extend" on an experiment job opens
// the form with that job's plan and takes its finished pieces ("reuse"); "Figures" draws a finished
// job's figures (auv-studio experiment's figures/, from the result's bands), each to export as PNG or
// SVG. Uses studio.js's api, $, S, say and labelled, results.js's showJobs and problemText, plot.js's
// drawPlot and svg_canvas.js's exportFigure.

const EXPERIMENT_PLANNERS = ["fixed_fuzzy", "pso_fuzzy", "aco_pso_fuzzy", "aco_pso_fuzzy+fql", "apf", "los",
                             "carrot", "fixed_fuzzy+fql", "pso_fuzzy+fql"];
const EXPERIMENT_ABLATIONS = ["no_repulsion", "no_guard", "random_rules", "no_wall_integral"];
const EXPERIMENT_METHODS = ["aco_pso", "pso"];
const TUNED_TASKS = ["wall_following", "target_following"];  // a tuning scope each (tune_by_task)
const EXPERIMENT_NUMBERS = { "exp-opt-seeds": ["seeds", 10], "exp-population": ["population", 60],
                             "exp-iterations": ["iterations", 150], "exp-episodes": ["episodes", 2] };

function checkboxes(holder, names, checked) {  // a labelled checkbox per name (text, never markup)
  $(holder).replaceChildren(...names.map((name) => {
    const box = document.createElement("input");
    box.type = "checkbox"; box.value = name; box.checked = checked.includes(name);
    const label = document.createElement("label");
    label.append(box, ` ${name}`);
    return label;
  }));
}

function checkedIn(holder) { return [...$(holder).querySelectorAll("input:checked")].map((b) => b.value); }

function savedIds(entries) {  // the saved missions a result's missions were: by id, else by name
  const saved = S.saved || [];
  return entries.flatMap((entry) => {
    const same = saved.find((m) => entry.mission_id && m.id === entry.mission_id);
    if (same) { return [same.id]; }
    const named = saved.find((m) => m.name === entry.name && m.task_kind === entry.task_kind);
    return named ? [named.id] : [];
  });
}

function fillMissionLists(train, evaluate) {  // every saved mission, those of a result chosen
  for (const [id, entries] of [["exp-train", train], ["exp-evaluate", evaluate]]) {
    const chosen = savedIds(entries);
    $(id).replaceChildren(...(S.saved || []).map((m) => {
      const option = new Option(`${m.name} (${m.task_kind})`, m.id);
      option.selected = chosen.includes(m.id);
      return option;
    }));
  }
}

async function fillReuse(chosen) {  // the experiment jobs whose pieces the new one may take
  const r = await api("GET", "/api/jobs?limit=200");
  const jobs = r.ok ? r.data.items.filter((job) => job.kind === "experiment") : [];
  $("exp-reuse").replaceChildren(new Option("(none: fly every piece)", ""),
    ...jobs.map((job) => new Option(`${job.id}: ${job.status}, ${job.progress.evaluations_done} episodes`, job.id)));
  $("exp-reuse").value = jobs.some((job) => job.id === chosen) ? chosen : "";
}

function showPlan(plan) {  // the form set to a plan (a job's result), or to the defaults
  checkboxes("exp-planners", EXPERIMENT_PLANNERS, plan ? plan.planners : ["fixed_fuzzy", "aco_pso_fuzzy", "los", "carrot"]);
  checkboxes("exp-methods", EXPERIMENT_METHODS, plan ? plan.optimiser.methods : ["aco_pso"]);
  checkboxes("exp-ablations", EXPERIMENT_ABLATIONS, plan ? plan.ablations : []);
  for (const [id, [key, fallback]] of Object.entries(EXPERIMENT_NUMBERS)) {
    $(id).value = String(plan ? plan.optimiser[key] : fallback);
  }
  $("exp-eval-seeds").value = String(plan ? plan.eval_seeds : 20);
  $("exp-seed").value = String(plan ? plan.seed : 0);  // a piece's outcome depends on it: kept to extend
  $("exp-pso-constants").value = plan && plan.optimiser.pso_constants ? plan.optimiser.pso_constants : "";
  const margin = plan ? plan.optimiser.clearance_margin_m : null;  // absent in plans made before the option
  $("exp-clearance").value = margin === null || margin === undefined ? "" : String(margin);
  $("exp-tune").value = plan && plan.optimiser.tune ? plan.optimiser.tune : "all";
  const byTask = plan && plan.optimiser.tune_by_task ? plan.optimiser.tune_by_task : {};
  for (const kind of TUNED_TASKS) { $(`exp-tune-${kind}`).value = byTask[kind] || ""; }
  const sweeps = plan ? Object.entries(plan.sweeps) : [];
  const shown = (v) => (typeof v === "object" ? JSON.stringify(v) : String(v));  // an object: its JSON
  $("exp-sweeps").value = sweeps.map(([path, values]) => `${path} = ${values.map(shown).join(", ")}`).join("\n");
}

async function openExperiment(job) {  // job: an experiment job to extend (its plan, its pieces), or none
  const result = job && job.result;
  fillMissionLists(result ? result.train : [], result ? result.evaluate : []);
  showPlan(result ? result.plan : null);
  await fillReuse(job ? job.id : "");
  $("exp-status").textContent = "";
  $("experiment").showModal();
}

function splitValues(text) {  // "a, {"x": 1, "y": 2}, b" -> ["a", "{...}", "b"]: an object's commas stay
  const out = [];
  let depth = 0;
  let quoted = false;
  let start = 0;
  for (let k = 0; k < text.length; k += 1) {
    const c = text[k];
    if (quoted) {
      if (c === "\\") { k += 1; } else if (c === '"') { quoted = false; }
    } else if (c === '"') { quoted = true; } else if (c === "{") { depth += 1; } else if (c === "}") {
      depth -= 1;
    } else if (c === "," && depth === 0) { out.push(text.slice(start, k)); start = k + 1; }
  }
  out.push(text.slice(start));
  return out.map((v) => v.trim()).filter(Boolean);
}

function sweepValue(v) {  // true/false, a number, a JSON object (several fields at once), else text
  if (v === "true" || v === "false") { return v === "true"; }
  if (v.startsWith("{")) {
    try { return JSON.parse(v); } catch (err) { throw new Error(`a sweep's object value is JSON: ${v}`); }
  }
  return Number.isFinite(Number(v)) ? Number(v) : v;
}

// "sonar.range_m = 50, 100" a line -> {"sonar.range_m": [50, 100]};
// 'planner = {"wall_ahead_repels": false, "astern_repels": false}' -> {"planner": [{...}]}
function parseSweeps(text) {
  const sweeps = {};
  for (const line of text.split("\n").map((l) => l.trim()).filter(Boolean)) {
    const at = line.indexOf("=");
    if (at < 1) { throw new Error(`a sweep is "field.path = value, value": ${line}`); }
    sweeps[line.slice(0, at).trim()] = splitValues(line.slice(at + 1)).map(sweepValue);
  }
  return sweeps;
}

function planOfForm() {
  const optimiser = { methods: checkedIn("exp-methods") };
  for (const [id, [key]] of Object.entries(EXPERIMENT_NUMBERS)) { optimiser[key] = Number($(id).value); }
  if ($("exp-pso-constants").value) { optimiser.pso_constants = $("exp-pso-constants").value; }
  if ($("exp-clearance").value !== "") { optimiser.clearance_margin_m = Number($("exp-clearance").value); }
  if ($("exp-tune").value !== "all") { optimiser.tune = $("exp-tune").value; }
  const byTask = Object.fromEntries(TUNED_TASKS.map((k) => [k, $(`exp-tune-${k}`).value]).filter(([, v]) => v));
  if (Object.keys(byTask).length) { optimiser.tune_by_task = byTask; }
  return { format: "auv-experiment/1",
           train: [...$("exp-train").selectedOptions].map((o) => o.value),
           evaluate: [...$("exp-evaluate").selectedOptions].map((o) => o.value),
           planners: checkedIn("exp-planners"), optimiser, eval_seeds: Number($("exp-eval-seeds").value),
           ablations: checkedIn("exp-ablations"), sweeps: parseSweeps($("exp-sweeps").value),
           seed: Number($("exp-seed").value) };
}

async function submitExperiment() {
  let plan;
  try { plan = planOfForm(); } catch (e) { $("exp-status").textContent = e.message; return; }
  const body = { kind: "experiment", plan };
  if ($("exp-reuse").value) { body.reuse = $("exp-reuse").value; }
  const r = await api("POST", "/api/jobs", body);
  if (!r.ok) { $("exp-status").textContent = `refused: ${problemText(r)}`; return; }
  $("experiment").close();
  say(`experiment job ${r.data.id} submitted: ${r.data.title}`);
  await showJobs();
  $("jobs").showModal();
}

function figureCanvas(bands, key, yTitle, stem) {  // one panel: each planner's median and 10-90 % band
  const canvas = document.createElement("canvas");
  canvas.width = 720; canvas.height = 230; canvas.dataset.series = key;
  const series = bands.filter((b) => b[key]).map((b) => ({ x: b.t_s, y: b[key].p50, lo: b[key].p10, hi: b[key].p90,
                                                           label: b.planner }));
  drawPlot(canvas, series, { xTitle: "time (s)", yTitle });
  const exports = document.createElement("span");
  exports.className = "fig-export";
  for (const format of ["png", "svg"]) {
    const button = labelled("button", format.toUpperCase());
    button.type = "button"; button.dataset.format = format;
    button.title = `save this figure as ${format.toUpperCase()}`;
    button.onclick = () => exportFigure(canvas, stem, format, (ctx) => drawPlot(
      { getContext: () => ctx, width: canvas.width, height: canvas.height, dataset: {} }, ...canvas.lastPlot),
      canvas.width, canvas.height);
    exports.append(button);
  }
  const box = document.createElement("div");
  box.append(exports, canvas);
  return box;
}

function showExperimentFigures(job) {  // per evaluation mission: distance and heading against time
  const result = job.result;
  const sections = [];
  result.evaluate.forEach((mission, k) => {
    const bands = result.bands.filter((b) => b.mission === mission.name);
    if (!bands.length) { return; }
    const section = document.createElement("section");
    section.dataset.mission = String(k);
    const target = mission.task_kind === "wall_following" ? "wall" : "target";
    section.append(labelled("h3", `${mission.name}: median and 10-90 % over episodes`),
                   figureCanvas(bands, "distance_m", `distance to the ${target} (m)`, `${mission.name}-distance`),
                   figureCanvas(bands, "heading_deg", "heading (deg, unwrapped)", `${mission.name}-heading`));
    sections.push(section);
  });
  $("exp-figures-body").replaceChildren(...sections);
  $("exp-figures-title").textContent = `Figures of ${job.id}`;
  $("experiment-figures").showModal();
}

function wireExperiment() {
  $("exp-figures-close").onclick = () => $("experiment-figures").close();
  $("experiment-open").onclick = () => openExperiment(null);
  $("exp-submit").onclick = submitExperiment;
  $("exp-close").onclick = () => $("experiment").close();
}
