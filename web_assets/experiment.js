"use strict";
// The experiment form: an auv-experiment/1 plan over saved missions (train on some, evaluate on
// others), sent as a job (POST /api/jobs {"kind": "experiment"}); "Extend" on an experiment job opens
// the form with that job's plan and takes its finished pieces ("reuse"). Uses studio.js's api, $, S,
// say and labelled, and results.js's showJobs and problemText.

const EXPERIMENT_PLANNERS = ["fixed_fuzzy", "pso_fuzzy", "aco_pso_fuzzy", "aco_pso_fuzzy+fql", "apf", "los",
                             "carrot", "fixed_fuzzy+fql", "pso_fuzzy+fql"];
const EXPERIMENT_ABLATIONS = ["no_repulsion", "no_guard", "random_rules", "no_wall_integral"];
const EXPERIMENT_METHODS = ["aco_pso", "pso"];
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

function fillMissionLists(train, evaluate) {  // every saved mission, the named ones chosen
  for (const [id, chosen] of [["exp-train", train], ["exp-evaluate", evaluate]]) {
    $(id).replaceChildren(...(S.saved || []).map((m) => {
      const option = new Option(`${m.name} (${m.task_kind})`, m.id);
      option.selected = chosen.includes(m.name);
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
  const sweeps = plan ? Object.entries(plan.sweeps) : [];
  $("exp-sweeps").value = sweeps.map(([path, values]) => `${path} = ${values.join(", ")}`).join("\n");
}

async function openExperiment(job) {  // job: an experiment job to extend (its plan, its pieces), or none
  const result = job && job.result;
  fillMissionLists(result ? result.train.map((m) => m.name) : [], result ? result.evaluate.map((m) => m.name) : []);
  showPlan(result ? result.plan : null);
  await fillReuse(job ? job.id : "");
  $("exp-status").textContent = "";
  $("experiment").showModal();
}

function parseSweeps(text) {  // "sonar.range_m = 50, 100" a line -> {"sonar.range_m": [50, 100]}
  const sweeps = {};
  for (const line of text.split("\n").map((l) => l.trim()).filter(Boolean)) {
    const at = line.indexOf("=");
    if (at < 1) { throw new Error(`a sweep is "field.path = value, value": ${line}`); }
    const values = line.slice(at + 1).split(",").map((v) => v.trim()).filter(Boolean).map((v) => {
      if (v === "true" || v === "false") { return v === "true"; }
      return v !== "" && Number.isFinite(Number(v)) ? Number(v) : v;
    });
    sweeps[line.slice(0, at).trim()] = values;
  }
  return sweeps;
}

function planOfForm() {
  const optimiser = { methods: checkedIn("exp-methods") };
  for (const [id, [key]] of Object.entries(EXPERIMENT_NUMBERS)) { optimiser[key] = Number($(id).value); }
  return { format: "auv-experiment/1",
           train: [...$("exp-train").selectedOptions].map((o) => o.value),
           evaluate: [...$("exp-evaluate").selectedOptions].map((o) => o.value),
           planners: checkedIn("exp-planners"), optimiser, eval_seeds: Number($("exp-eval-seeds").value),
           ablations: checkedIn("exp-ablations"), sweeps: parseSweeps($("exp-sweeps").value) };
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

function wireExperiment() {
  $("experiment-open").onclick = () => openExperiment(null);
  $("exp-submit").onclick = submitExperiment;
  $("exp-close").onclick = () => $("experiment").close();
}
