/* Studies: many runs from one base case (a preset, or the case in the New case editor), the
   fields to vary and their values, and a metric each run is measured by; then the live table of
   members (error against run time) and its plot. Uses app.js's helpers ($, el, api, fmt, ...). */
"use strict";

const STUDY_FINAL = new Set(["completed", "partial", "failed", "cancelled"]);
/* The inputs each metric kind takes (the labels carrying data-opt in #study-metric-options). */
const METRIC_OPTIONS = {
  still_water_wedge: [], dam_break_front: ["column_width"], spheric2: ["window"], spheric10_sensor1: ["window"],
  probe_reference: ["probe", "reference", "span", "window"], convergence: ["probe", "span", "window"],
};
/* The metric a preset is usually measured by, picked when that preset is chosen as the base. */
const METRIC_OF_PRESET = { dam_break_2d: "dam_break_front", still_water_wedge: "still_water_wedge",
  spheric_test2_dam_break_3d: "spheric2", spheric_test2_dam_break_3d_stl: "spheric2", spheric_test10_sloshing: "spheric10_sensor1" };
/* Keys not worth varying: labels, shape kinds, mesh bytes. */
const UNSWEPT_KEYS = new Set(["name", "type", "description", "data", "file", "format"]);
const studyForm = { presets: {}, presetsLoaded: false, base: {}, paths: new Map(), reference: null, baseTimer: null, baseSeq: 0 };

/* ------------------------------------------------------- values, paths ---- */
/* One value as typed: a number, true/false, or the text itself. */
function parseValue(text) {
  const t = text.trim();
  if (t === "true" || t === "false") return t === "true";
  const n = Number(t);
  return t !== "" && Number.isFinite(n) ? n : t;
}
/* A field's values: comma separated, or a JSON list (for values that are lists themselves). */
function parseValues(text) {
  const t = text.trim();
  if (t.startsWith("[")) {
    const list = JSON.parse(t);
    if (!Array.isArray(list)) throw new Error("a JSON list of values");
    return list;
  }
  return t.split(",").map(s => s.trim()).filter(s => s !== "").map(parseValue);
}
const isPlainObject = v => v !== null && typeof v === "object" && !Array.isArray(v);
/* Deep merge, as the API merges overrides: mappings merge, everything else replaces. */
function mergeCase(base, overrides) {
  const out = { ...base };
  for (const [k, v] of Object.entries(overrides)) out[k] = isPlainObject(v) && isPlainObject(out[k]) ? mergeCase(out[k], v) : v;
  return out;
}
/* Dotted path -> value of every scalar field of a case; list items by index (geometry.fluid.0.max.1). */
function flattenPaths(node, prefix = "", out = new Map()) {
  const entries = Array.isArray(node) ? node.map((v, i) => [String(i), v]) : Object.entries(node);
  for (const [k, v] of entries) {
    if (UNSWEPT_KEYS.has(k)) continue;
    const path = prefix ? `${prefix}.${k}` : k;
    if (v !== null && typeof v === "object") flattenPaths(v, path, out);
    else out.set(path, v);
  }
  return out;
}
/* Fallback for an invalid base case: its paths, and the case form's fields it may leave at
   their defaults. */
function studyPaths(caseObj) {
  const paths = flattenPaths(caseObj);
  document.querySelectorAll("#case-form [data-path]").forEach(i => { if (!paths.has(i.dataset.path)) paths.set(i.dataset.path, undefined); });
  return new Map([...paths].sort(([a], [b]) => a.localeCompare(b)));
}
const numberOrText = raw => raw.trim() === "" ? undefined : Number.isFinite(Number(raw)) ? Number(raw) : raw.trim();

/* ---------------------------------------------------------- base case ---- */
async function loadStudyPresets() {
  if (studyForm.presetsLoaded) return;
  const presets = await api("/presets");
  const sel = $("#study-base"), editorOption = sel.querySelector('option[value="@editor"]');
  sel.replaceChildren(...presets.map(p => el("option", { value: p.name }, `preset ${p.name} (${p.dimension}D)`)), editorOption);
  studyForm.presetsLoaded = true;
  pickMetricFor(sel.value);
}
function readOverrides() {
  const text = $("#study-overrides").value.trim();
  if (!text) return {};
  const obj = jsyaml.load(text);
  if (!isPlainObject(obj)) throw new Error("overrides must be a mapping of case fields");
  return obj;
}
async function baseCaseObject(name) {
  if (name === "@editor") return structuredClone(editor.caseObj);
  if (!studyForm.presets[name]) studyForm.presets[name] = await api(`/presets/${encodeURIComponent(name)}`);
  return structuredClone(studyForm.presets[name]);
}
/* Reload the base case (with its overrides): the path suggestions and the probe choices follow it. */
async function refreshBase() {
  const seq = ++studyForm.baseSeq, name = $("#study-base").value;
  let overrides = {};
  try { overrides = readOverrides(); setInlineError("base.overrides", null); }
  catch (e) { setInlineError("base.overrides", `not valid YAML or JSON: ${e.message.split("\n")[0]}`); }
  const caseObj = mergeCase(await baseCaseObject(name), overrides);
  const paths = await baseFields(name, overrides, caseObj);
  if (seq !== studyForm.baseSeq) return;
  studyForm.base = caseObj;
  studyForm.paths = paths;
  $('#study-base option[value="@editor"]').textContent = `the case in New case (${editor.caseObj.name || "case"})`;
  $("#study-paths").replaceChildren(...[...paths].map(([p, v]) => el("option", { value: p }, v === undefined || v === null ? "default" : String(v))));
  fillProbes(caseObj.probes || []);
  document.querySelectorAll("#study-fields .sweep-field").forEach(showBaseValue);
}
/* The fields a sweep can vary, with their base values, from the server (the case schema with
   its defaults filled in); while the base case is invalid, the paths the page can see. */
async function baseFields(name, overrides, caseObj) {
  const body = name === "@editor" ? { case: structuredClone(editor.caseObj), overrides } : { preset: name, overrides };
  try {
    const { fields } = await api("/studies/fields", { method: "POST", body });
    return new Map(fields.map(f => [f.path, f.value]));
  } catch (e) {
    if (e instanceof ApiError && e.status === 422) return studyPaths(caseObj);
    throw e;
  }
}
function fillProbes(probes) {
  const sel = $("#study-probe"), keep = sel.value;
  sel.replaceChildren(...probes.map(p => el("option", { value: p.name }, `${p.name} (${p.type})`)));
  if (probes.some(p => p.name === keep)) sel.value = keep;
}
function pickMetricFor(preset) {
  if (METRIC_OF_PRESET[preset]) { $("#study-metric").value = METRIC_OF_PRESET[preset]; showMetricOptions(); }
}
const scheduleBase = () => { clearTimeout(studyForm.baseTimer); studyForm.baseTimer = setTimeout(() => refreshBase().catch(reportError), 300); };

/* --------------------------------------------------------- field rows ---- */
function addFieldRow(path = "", values = "") {
  const box = $("#study-fields");
  const row = el("div", { class: "sweep-field" },
    el("input", { class: "path", type: "text", list: "study-paths", placeholder: "field, e.g. resolution.dp", "aria-label": "field to vary", spellcheck: "false" }),
    el("input", { class: "values", type: "text", placeholder: "values, comma separated", "aria-label": "values", spellcheck: "false" }),
    el("button", { type: "button", class: "small ghost", "aria-label": "remove field", "data-action": "remove-field",
      onclick: () => { row.remove(); updateCount(); } }, "✕"));
  row.querySelector(".path").value = path;
  row.querySelector(".values").value = values;
  box.append(row);
  showBaseValue(row);
  return row;
}
function showBaseValue(row) {
  const path = row.querySelector(".path").value.trim();
  row.dataset.errorFor = `sweep.fields.${path}`;
  const v = path && (studyForm.paths || new Map()).get(path);
  row.querySelector(".values").placeholder = v === undefined || v === null || v === "" ? "values, comma separated" : `values, comma separated (base: ${v})`;
}
/* The sweep as typed: path -> values (a row without a path is ignored; one without values sent empty). */
function readSweepFields() {
  const fields = {};
  for (const row of document.querySelectorAll("#study-fields .sweep-field")) {
    const path = row.querySelector(".path").value.trim();
    if (!path) continue;
    try { fields[path] = parseValues(row.querySelector(".values").value); }
    catch (e) { throw Object.assign(new Error(`values of ${path}: ${e.message}`), { field: `sweep.fields.${path}` }); }
  }
  return fields;
}
function memberCount(fields, mode) {
  const lengths = Object.values(fields).map(v => v.length);
  if (!lengths.length) return { n: 0, note: "add a field to vary" };
  if (mode === "zip") {
    if (new Set(lengths).size > 1) return { n: 0, note: `zip needs as many values for every field (${Object.entries(fields).map(([k, v]) => `${k}: ${v.length}`).join(", ")})` };
    return { n: lengths[0] };
  }
  return { n: lengths.reduce((a, b) => a * b, 1) };
}
function updateCount() {
  const out = $("#study-count");
  let fields;
  try { fields = readSweepFields(); } catch (e) { out.textContent = e.message; out.dataset.members = "0"; return; }
  const { n, note } = memberCount(fields, $("#study-mode").value);
  out.dataset.members = String(n);
  out.textContent = `${n} member${n === 1 ? "" : "s"}${note ? `: ${note}` : ""}`;
}

/* ------------------------------------------------------------- metric ---- */
function showMetricOptions() {
  const wanted = new Set(METRIC_OPTIONS[$("#study-metric").value] || []);
  document.querySelectorAll("#study-metric-options [data-opt]").forEach(l => { l.hidden = !wanted.has(l.dataset.opt); });
  $("#study-metric-options").hidden = !wanted.size;
  $("#study-reference-note").hidden = !wanted.has("reference") || !studyForm.reference;
}
/* A CSV of time,value: a header line, blank lines and # comments are skipped. */
function parseReferenceCsv(text) {
  const time = [], value = [];
  for (const line of text.split(/\r?\n/)) {
    const cells = line.trim().split(/[,;\t ]+/);
    if (!line.trim() || line.trim().startsWith("#")) continue;
    const [t, v] = cells.map(Number);
    if (cells.length < 2 || !Number.isFinite(t) || !Number.isFinite(v)) {
      if (!time.length) continue;                 // a header
      throw new Error(`not a time,value row: ${line.trim().slice(0, 60)}`);
    }
    time.push(t); value.push(v);
  }
  if (time.length < 2) throw new Error("it needs at least two time,value rows");
  return { time, value };
}
function readMetric() {
  const kind = $("#study-metric").value, opts = new Set(METRIC_OPTIONS[kind]), m = { kind };
  if (opts.has("probe")) m.probe = $("#study-probe").value;
  if (opts.has("reference") && studyForm.reference) m.reference = studyForm.reference.series;
  if (opts.has("span")) {
    const span = [numberOrText($("#study-span-0").value), numberOrText($("#study-span-1").value)];
    if (span.some(v => v !== undefined)) m.span = span;
  }
  if (opts.has("window") && numberOrText($("#study-window").value) !== undefined) m.window = numberOrText($("#study-window").value);
  if (opts.has("column_width") && numberOrText($("#study-column-width").value) !== undefined) m.column_width = numberOrText($("#study-column-width").value);
  return m;
}

/* ------------------------------------------------------ submit, errors ---- */
function studyBody() {
  const name = $("#study-base").value, overrides = readOverrides();
  return {
    name: $("#study-name").value.trim() || "study",
    base: name === "@editor" ? { case: structuredClone(editor.caseObj), overrides } : { preset: name, overrides },
    sweep: { mode: $("#study-mode").value, fields: readSweepFields() },
    metric: readMetric(), backend: $("#study-backend").value,
  };
}
function clearStudyErrors() {
  document.querySelectorAll("#study-form .invalid").forEach(i => i.classList.remove("invalid"));
  document.querySelectorAll("#study-form .field-error").forEach(p => p.remove());
  $("#study-errors").replaceChildren();
}
/* The form element an API field belongs to: metric.<kind>.x is metric.x; members[i].<swept
   path...> the row of that swept field; else the longest data-error-for that prefixes it. */
function errorTarget(field) {
  let f = field.replace(/^metric\.(\w+)\./, (m, kind) => (kind in METRIC_OPTIONS ? "metric." : m));
  const member = f.match(/^members\[\d+\]\.(.*)$/);
  if (member) {
    const rest = member[1].replace(/\[(\d+)\]/g, ".$1");
    return [...document.querySelectorAll("#study-fields .sweep-field")].find(r => {
      const p = r.querySelector(".path").value.trim();
      return p && (rest === p || rest.startsWith(`${p}.`));
    }) || null;
  }
  let best = null;
  for (const node of document.querySelectorAll("#study-form [data-error-for]")) {
    const key = node.dataset.errorFor;
    if ((f === key || f.startsWith(`${key}.`) || f.startsWith(`${key}[`)) && (!best || key.length > best.dataset.errorFor.length)) best = node;
  }
  if (!best && f.startsWith("sweep")) best = $("#study-fields");
  return best;
}
function setInlineError(field, message) {
  const target = errorTarget(field);
  if (!target) return false;
  target.querySelectorAll(":scope > .field-error").forEach(p => p.remove());
  target.querySelectorAll("input, select, textarea").forEach(i => i.classList.toggle("invalid", Boolean(message)));
  if (message) target.append(el("p", { class: "field-error", "data-testid": `study-error-${field}` }, message));
  return true;
}
function showStudyErrors(errors) {
  clearStudyErrors();
  for (const e of errors) {
    setInlineError(e.field, e.message);
    $("#study-errors").append(el("li", { "data-field": e.field }, el("code", {}, e.field), ` ${e.message}`));
  }
}
async function submitStudy(ev) {
  ev.preventDefault();
  let body;
  try { body = studyBody(); }
  catch (e) { showStudyErrors([{ field: e.field || "base.overrides", message: e.message.split("\n")[0] }]); return; }
  const button = $("#study-submit");
  button.disabled = true;
  try {
    const study = await api("/studies", { method: "POST", body });
    clearStudyErrors();
    location.hash = `#/study/${study.id}`;
  } catch (e) {
    if (e.status === 422 && e.fields.length) showStudyErrors(e.fields);
    showBanner(`Study not submitted: ${e.message}`);
  } finally { button.disabled = false; }
}

$("#study-form").addEventListener("submit", submitStudy);
$("#study-add-field").addEventListener("click", () => { addFieldRow().querySelector(".path").focus(); updateCount(); });
$("#study-fields").addEventListener("input", ev => { if (ev.target.classList.contains("path")) showBaseValue(ev.target.closest(".sweep-field")); updateCount(); });
$("#study-mode").addEventListener("change", updateCount);
$("#study-metric").addEventListener("change", showMetricOptions);
$("#study-base").addEventListener("change", ev => { pickMetricFor(ev.target.value); refreshBase().catch(reportError); });
$("#study-overrides").addEventListener("input", scheduleBase);
$("#study-reference").addEventListener("change", async ev => {
  const file = ev.target.files[0], note = $("#study-reference-note");
  studyForm.reference = null;
  setInlineError("metric.reference", null);
  if (file) {
    try {
      const series = parseReferenceCsv(await file.text());
      studyForm.reference = { name: file.name, series };
      note.textContent = `${file.name}: ${series.time.length} samples, t = ${fmt(series.time[0])} to ${fmt(series.time.at(-1))} s`;
    } catch (e) { setInlineError("metric.reference", `${file.name}: ${e.message}`); }
  }
  showMetricOptions();
});

/* -------------------------------------------------------------- list ---- */
const when = d => d ? new Date(/[Zz]|[+-]\d\d:?\d\d$/.test(d) ? d : `${d}Z`).toLocaleString() : "–";
function countsText(c) {
  const done = c.succeeded + c.failed + c.cancelled;
  const extra = [c.running && `${c.running} running`, c.failed && `${c.failed} failed`, c.cancelled && `${c.cancelled} cancelled`].filter(Boolean);
  return `${done} of ${c.total} done${extra.length ? ` (${extra.join(", ")})` : ""}`;
}
async function refreshStudyList(isStopped) {
  const page = await api("/studies?limit=100");
  if (isStopped()) return;
  $("#studies-count").textContent = `${page.count} stud${page.count === 1 ? "y" : "ies"}`;
  $("#studies-empty").hidden = page.count > 0;
  $("#studies-body").replaceChildren(...page.data.map(s => el("tr", { "data-study": s.id, "data-status": s.status },
    el("td", {}, el("a", { href: `#/study/${s.id}` }, s.name)),
    el("td", {}, el("span", { class: `badge ${s.status}` }, s.status)),
    el("td", {}, countsText(s.counts)), el("td", {}, when(s.created_at)))));
}
function showStudies() {
  let stopped = false;
  const isStopped = () => stopped;
  if (!$("#study-fields .sweep-field")) addFieldRow("resolution.dp");
  loadStudyPresets().then(refreshBase).catch(reportError);
  showMetricOptions(); updateCount();
  const tick = () => refreshStudyList(isStopped).catch(reportError);
  tick();
  const timer = setInterval(tick, 2000);
  leaveView = () => { stopped = true; clearInterval(timer); };
}

/* --------------------------------------------------------- one study ---- */
const unitText = u => (u === "1" ? "-" : u);
const valueText = v => (v !== null && typeof v === "object" ? JSON.stringify(v) : String(v));
const secondsText = s => (s === null || s === undefined ? "–" : `${fmt(s, 3)}`);
function studyHead(table) {
  const th = (text, cls) => el("th", cls ? { class: cls } : {}, text);
  return el("tr", {}, th("#"), ...table.fields.map(f => th(f)), th("Status"), th("Particles", "num"), th("Steps", "num"),
    th("Device"), th("Run time [s]", "num"),
    ...table.columns.map(c => el("th", { class: "num", "data-column": c.key, title: c.key }, `${c.label} [${unitText(c.unit)}]`)),
    th("Pareto"), th("Message"));
}
function studyRow(table, r) {
  const td = (v, cls) => el("td", cls ? { class: cls } : {}, v);
  const note = r.metric_error || r.message || (r.verdict && r.verdict !== "completed" ? r.verdict : "");
  return el("tr", { "data-index": r.index, "data-status": r.status, "data-job": r.job_id },
    td(el("a", { href: `#/job/${r.job_id}`, title: "open the member's job" }, r.index)),
    ...table.fields.map(f => td(valueText(r.values[f]))),
    td(el("span", { class: `badge ${r.status}` }, r.status)),
    td(r.particles === null ? "–" : r.particles.toLocaleString("en"), "num"),
    td(r.steps ? r.steps.toLocaleString("en") : "–", "num"), td(r.device || "–"), td(secondsText(r.run_time_s), "num"),
    ...table.columns.map(c => el("td", { class: "num", "data-column": c.key }, fmt(r.errors[c.key]))),
    el("td", { class: "pareto", title: r.pareto.length ? `on the Pareto front of: ${r.pareto.join(", ")}` : "" }, r.pareto.length ? `★ ${r.pareto.length}/${table.columns.length}` : ""),
    el("td", { class: r.metric_error || r.status === "failed" ? "message-cell bad" : "message-cell" }, note));
}
function studyParams(spec) {
  const base = spec.base.preset ? `preset ${spec.base.preset}` : `own case ${spec.base.case?.name || ""}`;
  const overrides = Object.keys(spec.base.overrides || {}).length ? ` with overrides ${JSON.stringify(spec.base.overrides)}` : "";
  const metric = Object.entries(spec.metric).filter(([k, v]) => k !== "kind" && k !== "reference" && v !== null)
    .map(([k, v]) => `${k}=${valueText(v)}`).join(", ");
  return `${base}${overrides} · ${spec.sweep.mode} of ${Object.keys(spec.sweep.fields).join(", ")} · metric ${spec.metric.kind}` +
    `${metric ? ` (${metric})` : ""}${spec.metric.reference ? `, reference of ${spec.metric.reference.time.length} samples` : ""} · backend ${spec.backend}`;
}
function studyActions(study, reload) {
  const box = el("div", { class: "actions" });
  if (!STUDY_FINAL.has(study.status)) {
    box.append(el("button", { type: "button", class: "small danger", "data-action": "cancel-study", onclick: async () => {
      try { reload(await api(`/studies/${study.id}/cancel`, { method: "POST" })); } catch (e) { reportError(e); }
    } }, "Cancel study"));
  } else {
    box.append(el("button", { type: "button", class: "small", "data-action": "delete-study", onclick: async () => {
      if (!confirm(`Delete study ${study.name}, its ${study.counts.total} member jobs and their files?`)) return;
      try { await api(`/studies/${study.id}`, { method: "DELETE" }); location.hash = "#/studies"; } catch (e) { reportError(e); }
    } }, "Delete study"));
  }
  return box;
}
function renderStudy(study, reload) {
  $("#study-title").textContent = study.name;
  const badge = $("#study-status"); badge.textContent = study.status; badge.className = `badge ${study.status}`;
  const c = study.counts;
  $("#study-progress").style.width = `${(100 * (c.succeeded + c.failed + c.cancelled) / (c.total || 1)).toFixed(1)}%`;
  $("#study-counts").textContent = `${c.total} members: ${c.queued} queued, ${c.running} running, ${c.succeeded} succeeded, ` +
    `${c.failed} failed, ${c.cancelled} cancelled · created ${when(study.created_at)}${study.finished_at ? ` · finished ${when(study.finished_at)}` : ""}`;
  $("#study-params").textContent = studyParams(study.spec);
  $("#study-metric-name").textContent = `metric ${study.table.metric}`;
  $("#study-head").replaceChildren(studyHead(study.table));
  $("#study-rows").replaceChildren(...study.table.rows.map(r => studyRow(study.table, r)));
  $("#study-actions").replaceChildren(studyActions(study, reload));
}
/* The plot (PNG from the API, with the token): fetched as a blob, shown by a blob URL. */
async function loadStudyPlot(id, signal) {
  const r = await fetch(`${API}/studies/${id}/plot.png`, { headers: authHeaders(), signal });
  if (!r.ok) throw new ApiError(r.status, (await r.json().catch(() => ({}))).detail);
  const img = $("#study-plot"), old = img.dataset.url;
  img.dataset.url = URL.createObjectURL(await r.blob());
  img.onload = () => { img.hidden = false; img.dataset.loaded = String(Number(img.dataset.loaded || 0) + 1); if (old) URL.revokeObjectURL(old); };
  img.src = img.dataset.url;
}
function clearStudyPlot() {
  const img = $("#study-plot");
  if (img.dataset.url) URL.revokeObjectURL(img.dataset.url);
  img.removeAttribute("src"); delete img.dataset.url; delete img.dataset.loaded; img.hidden = true;
}
function showStudy(id) {
  const ctrl = new AbortController();
  let timer = null, plotKey = "";
  clearStudyPlot();
  $("#study-rows").replaceChildren(); $("#study-head").replaceChildren(); $("#study-actions").replaceChildren();
  $("#study-plot-note").textContent = "the plot appears when the first member finishes";
  const render = study => {
    renderStudy(study, render);
    const finished = study.table.rows.filter(r => TERMINAL.has(r.status)).length;
    const key = `${finished}/${study.status}`;
    if (finished && key !== plotKey) {
      plotKey = key;
      $("#study-plot-note").textContent = `${finished} of ${study.counts.total} members`;
      loadStudyPlot(id, ctrl.signal).catch(reportError);
    }
    clearTimeout(timer);
    if (!STUDY_FINAL.has(study.status)) timer = setTimeout(poll, 2000);
  };
  const poll = () => api(`/studies/${id}`, { signal: ctrl.signal }).then(render).catch(e => {
    reportError(e);
    if (!ctrl.signal.aborted && e.status !== 404) timer = setTimeout(poll, 4000);   // a passing outage: try again
  });
  poll();
  leaveView = () => { ctrl.abort(); clearTimeout(timer); };
}

VIEWS.studies = () => showStudies();
VIEWS.study = id => showStudy(id);
NAV_OF.study = "studies";
