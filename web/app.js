/* The SPH service page: submit cases, follow jobs live, download results, compare runs.
   Plain browser JavaScript over the REST API (/api/v1); uPlot and js-yaml are vendored. */
"use strict";

const API = "/api/v1";
const $ = (sel, root = document) => root.querySelector(sel);
const el = (tag, attrs = {}, ...kids) => {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") e.className = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else if (v !== undefined && v !== null) e.setAttribute(k, v);
  }
  for (const kid of kids) e.append(kid instanceof Node ? kid : document.createTextNode(String(kid)));
  return e;
};
/* Significant digits, never rounded to "0" or "-0": tiny and huge values in exponent form. */
const fmt = (v, digits = 4) => {
  if (v === null || v === undefined || Number.isNaN(v)) return "–";
  if (typeof v !== "number") return String(v);
  const a = Math.abs(v);
  if (a === 0) return "0";
  if (a >= 1e-3 && a < 1e7) return v.toLocaleString("en", { maximumSignificantDigits: digits });
  return v.toExponential(digits - 1);
};
const duration = s => s === null || s === undefined ? "unknown" : s < 90 ? `${fmt(s, 2)} s` : s < 5400 ? `${fmt(s / 60, 2)} min`
  : s < 2 * 86400 ? `${fmt(s / 3600, 2)} h` : `${fmt(s / 86400, 2)} days`;
/* The parameters that differ from the preset, short: "dp=0.005715 · time.end=0.6". */
const SHORT = { "resolution.dp": "dp", "resolution.h_over_dp": "h/dp", "physics.boundary": "boundary", "time.end": "end",
  "physics.density_diffusion.scheme": "diffusion", "physics.viscosity_alpha": "alpha" };
const changesText = changes => Object.entries(changes || {}).map(([k, v]) =>
  typeof v === "object" && v !== null ? `${SHORT[k] || k} changed` : `${SHORT[k] || k}=${typeof v === "number" ? fmt(v) : v}`).join(" · ");
const TERMINAL = new Set(["succeeded", "failed", "cancelled"]);

/* ---------------------------------------------------------------- API ---- */
class ApiError extends Error {
  constructor(status, detail) {
    super(ApiError.describe(status, detail));
    this.status = status; this.detail = detail;
  }
  static describe(status, detail) {
    if (Array.isArray(detail)) return detail.map(e => `${e.field}: ${e.message}`).join("; ");
    if (detail && typeof detail === "object") return JSON.stringify(detail);
    return detail || `HTTP ${status}`;
  }
  get fields() { return Array.isArray(this.detail) ? this.detail : []; }
}

const token = () => localStorage.getItem("sph-token") || "";
const authHeaders = () => ({ Authorization: `Bearer ${token()}` });

async function api(path, { method = "GET", body, signal } = {}) {
  const headers = authHeaders();
  if (body !== undefined) headers["Content-Type"] = "application/json";
  let r;
  try {
    r = await fetch(API + path, { method, headers, signal, body: body === undefined ? undefined : JSON.stringify(body) });
  } catch (e) {
    if (e.name === "AbortError") throw e;
    throw new ApiError(0, "the service cannot be reached");
  }
  const type = r.headers.get("content-type") || "";
  const data = r.status === 204 ? null : type.includes("json") ? await r.json() : await r.text();
  if (r.status === 401) askToken("The service did not accept the token: paste a valid one.");
  if (!r.ok) throw new ApiError(r.status, data && data.detail !== undefined ? data.detail : data);
  return data;
}

/* Server-Sent Events over fetch (EventSource cannot send the Authorization header). */
async function followEvents(jobId, onEvent, signal) {
  const r = await fetch(`${API}/jobs/${jobId}/events`, { headers: authHeaders(), signal });
  if (!r.ok) throw new ApiError(r.status, (await r.json().catch(() => ({}))).detail);
  const reader = r.body.pipeThrough(new TextDecoderStream()).getReader();
  let buf = "", ev = {};
  for (;;) {
    const { value, done } = await reader.read();
    if (done) return;
    buf += value;
    let nl;
    while ((nl = buf.indexOf("\n")) >= 0) {
      const line = buf.slice(0, nl).replace(/\r$/, "");
      buf = buf.slice(nl + 1);
      if (line === "") {
        if (ev.data !== undefined) onEvent(ev.event || "message", JSON.parse(ev.data), ev.id);
        ev = {};
      } else if (!line.startsWith(":")) {
        const i = line.indexOf(":");
        const key = i < 0 ? line : line.slice(0, i);
        let val = i < 0 ? "" : line.slice(i + 1);
        if (val.startsWith(" ")) val = val.slice(1);
        ev[key] = key === "data" && ev.data !== undefined ? `${ev.data}\n${val}` : val;
      }
    }
  }
}

async function download(path, filename) {
  const r = await fetch(API + path, { headers: authHeaders() });
  if (!r.ok) throw new ApiError(r.status, (await r.json().catch(() => ({}))).detail);
  saveBlob(await r.blob(), filename);
}

function saveBlob(blob, filename) {
  const url = URL.createObjectURL(blob);
  const a = el("a", { href: url, download: filename });
  document.body.append(a); a.click(); a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

/* ------------------------------------------------------------- banner ---- */
function showBanner(message, kind = "error") {
  const b = $("#banner");
  b.textContent = message; b.className = `banner ${kind === "info" ? "info" : ""}`; b.hidden = false;
  clearTimeout(showBanner.timer);
  showBanner.timer = setTimeout(() => { b.hidden = true; }, kind === "info" ? 4000 : 12000);
}
const reportError = e => { if (e.name !== "AbortError") showBanner(e.message); };
window.addEventListener("unhandledrejection", ev => { ev.preventDefault(); reportError(ev.reason || new Error("unexpected error")); });

/* -------------------------------------------------------------- token ---- */
function askToken(reason) {
  const d = $("#token-dialog");
  if (reason) showBanner(reason);
  $("#token-input").value = token();
  if (!d.open) d.showModal();
}
$("#token-form").addEventListener("submit", () => {
  localStorage.setItem("sph-token", $("#token-input").value.trim());
  route();
});
$("#token-button").addEventListener("click", () => askToken());

/* ------------------------------------------------------------ routing ---- */
/* View name -> show(arg); each view is the section #view-<name>. Other scripts (studies.js) add
   theirs; NAV_OF names the nav entry lit for a view that has none of its own. */
const VIEWS = { submit: () => showSubmit(), jobs: () => showJobs(), job: arg => showJob(arg),
  compare: () => showCompare(), tokens: () => showTokens() };
const NAV_OF = {};
let leaveView = () => {};
function route() {
  leaveView(); leaveView = () => {};
  const [, name = "submit", arg] = location.hash.match(/^#\/(\w+)\/?([\w-]*)/) || [];
  const view = Object.hasOwn(VIEWS, name) ? name : "submit";
  document.querySelectorAll(".view").forEach(v => { v.hidden = v.id !== `view-${view}`; });
  document.querySelectorAll("[data-nav]").forEach(a => a.classList.toggle("on", a.dataset.nav === (NAV_OF[view] || view)));
  if (!token()) { askToken(); return; }
  VIEWS[view](arg);
}
window.addEventListener("hashchange", route);

/* ------------------------------------------------------------- submit ---- */
const BLANK = {
  name: "my_case", dimension: 2,
  resolution: { dp: 0.02, h_over_dp: 2.0 },
  geometry: {
    fluid: [{ type: "box", name: "water", min: [0.0, 0.0], max: [0.4, 0.3] }],
    solids: [{ type: "tank", name: "tank", min: [0.0, 0.0], max: [1.0, 0.6], open: ["top"] }],
  },
  physics: { boundary: "mdbc" },
  time: { end: 1.0, output_interval: 0.02, probe_interval: 0.005 },
  probes: [{ type: "pressure", name: "p_wall", position: [0.99, 0.02] },
           { type: "water_height", name: "h_mid", position: [0.5] }],
};
const editor = { caseObj: structuredClone(BLANK), format: "yaml", checkTimer: null, checkSeq: 0, valid: false, presetsLoaded: false };

const getPath = (obj, path) => path.split(".").reduce((o, k) => (o == null ? undefined : o[k]), obj);
function setPath(obj, path, value) {
  const keys = path.split(".");
  let o = obj;
  for (const k of keys.slice(0, -1)) { if (typeof o[k] !== "object" || o[k] === null) o[k] = {}; o = o[k]; }
  if (value === undefined) delete o[keys.at(-1)]; else o[keys.at(-1)] = value;
}
function readField(input) {
  const raw = input.value.trim();
  if (raw === "") return undefined;
  if (input.dataset.kind === "number" || input.dataset.kind === "int") {
    const n = Number(raw);
    return Number.isFinite(n) ? n : raw;   // a non-number goes to the API, which names the field
  }
  return raw;
}

function caseText(obj) {
  return editor.format === "json" ? JSON.stringify(obj, null, 2) : jsyaml.dump(obj, { lineWidth: 100, flowLevel: 3 });
}
function parseCaseText(text) {
  const obj = text.trim().startsWith("{") ? JSON.parse(text) : jsyaml.load(text);
  if (!obj || typeof obj !== "object" || Array.isArray(obj)) throw new Error("the case must be a mapping of fields");
  return obj;
}

function fillForm() {
  document.querySelectorAll("#case-form [data-path]").forEach(input => {
    const v = getPath(editor.caseObj, input.dataset.path);
    if (input.tagName === "SELECT") {
      const fallback = input.options[0].value;
      input.value = v === undefined ? fallback : String(v);
    } else input.value = v === undefined ? "" : String(v);
  });
}
function setCase(obj, { from } = {}) {
  editor.caseObj = obj;
  if (from !== "form") fillForm();
  if (from !== "text") { $("#case-text").value = caseText(obj); $("#text-error").textContent = ""; }
  updatePreview(obj);
  updateMeshTargets(obj);
  scheduleCheck();
}

function scheduleCheck() {
  clearTimeout(editor.checkTimer);
  editor.valid = false;
  $("#submit-button").disabled = true;
  editor.checkTimer = setTimeout(checkCase, 250);
}
function clearFieldErrors() {
  document.querySelectorAll("#case-form .invalid").forEach(i => i.classList.remove("invalid"));
  document.querySelectorAll("#case-form .field-error").forEach(p => p.remove());
  $("#case-errors").replaceChildren();
}
function showFieldErrors(errors) {
  clearFieldErrors();
  for (const e of errors) {
    const path = e.field.replace(/^case\./, "");
    const input = document.querySelector(`#case-form [data-path="${CSS.escape(path)}"]`);
    if (input) {
      input.classList.add("invalid");
      input.closest("label").append(el("p", { class: "field-error", "data-testid": `error-${path}` }, e.message));
    } else $("#case-errors").append(el("li", {}, `${path}: ${e.message}`));
  }
}
async function checkCase() {
  const seq = ++editor.checkSeq;
  try {
    const res = await api("/cases/check", { method: "POST", body: { case: editor.caseObj } });
    if (seq !== editor.checkSeq) return;
    if (res.valid) {
      clearFieldErrors();
      const p = res.particles;
      $("#check-summary").textContent = `${p.total.toLocaleString("en")} particles (${p.fluid.toLocaleString("en")} fluid, ` +
        `${p.boundary.toLocaleString("en")} boundary), about ${fmt(res.memory_bytes / 2 ** 20, 3)} MiB`;
      $("#estimate-summary").textContent = estimateText(res.estimate);
    } else {
      showFieldErrors(res.errors);
      $("#estimate-summary").textContent = "";
      $("#check-summary").textContent = `${res.errors.length} problem${res.errors.length > 1 ? "s" : ""} to fix before submitting`;
    }
    editor.valid = res.valid;
    $("#submit-button").disabled = !res.valid;
  } catch (e) {
    if (seq === editor.checkSeq) { $("#check-summary").textContent = "could not check the case"; reportError(e); }
  }
}

function estimateText(e) {
  if (!e) return "";
  const w = e.workers, parts = [];
  for (const [kind, label] of [["cpu", "a CPU worker"], ["gpu", "a GPU worker"]]) {
    if (w[kind]) parts.push(`${duration(w[kind].run_s)} on ${label} (${w[kind].source})`);
  }
  return `Estimated run: ${e.steps.toLocaleString("en")} steps of about ${fmt(e.dt_s, 2)} s; ${parts.join("; ")}.`;
}
const readTags = () => $("#tags-input").value.split(",").map(t => t.trim()).filter(Boolean);

async function loadPresets() {
  if (editor.presetsLoaded) return;
  const presets = await api("/presets");
  const sel = $("#preset-select");
  for (const p of presets) sel.append(el("option", { value: p.name }, `${p.name} (${p.dimension}D)`));
  editor.presetsLoaded = true;
}

function showSubmit() {
  loadPresets().catch(reportError);
  if (!$("#case-text").value) setCase(structuredClone(BLANK)); else scheduleCheck();
}

$("#preset-select").addEventListener("change", async ev => {
  try {
    const obj = ev.target.value ? await api(`/presets/${encodeURIComponent(ev.target.value)}`) : structuredClone(BLANK);
    delete obj.description;
    setCase(obj);
  } catch (e) { reportError(e); }
});
$("#case-form").addEventListener("input", ev => {
  const input = ev.target.closest("[data-path]");
  if (!input) return;
  const obj = structuredClone(editor.caseObj);
  setPath(obj, input.dataset.path, readField(input));
  setCase(obj, { from: "form" });
});
$("#case-text").addEventListener("input", ev => {
  try {
    setCase(parseCaseText(ev.target.value), { from: "text" });
    $("#text-error").textContent = "";
  } catch (e) {
    $("#text-error").textContent = `Not a valid case file: ${e.message.split("\n")[0]}`;
    $("#submit-button").disabled = true;
  }
});
document.querySelectorAll("[data-format]").forEach(b => b.addEventListener("click", () => {
  editor.format = b.dataset.format;
  document.querySelectorAll("[data-format]").forEach(x => x.classList.toggle("on", x === b));
  $("#case-text").value = caseText(editor.caseObj);
}));
$("#upload").addEventListener("change", async ev => {
  const file = ev.target.files[0];
  if (!file) return;
  try { setCase(parseCaseText(await file.text())); showBanner(`Loaded ${file.name}`, "info"); }
  catch (e) { showBanner(`${file.name} is not a valid case file: ${e.message.split("\n")[0]}`); }
  ev.target.value = "";
});
$("#download-case").addEventListener("click", () => {
  const ext = editor.format === "json" ? "json" : "yaml";
  saveBlob(new Blob([caseText(editor.caseObj)], { type: "text/plain" }), `${editor.caseObj.name || "case"}.${ext}`);
});
$("#case-form").addEventListener("submit", async ev => {
  ev.preventDefault();
  if (!editor.valid) { showBanner("Fix the case's problems before submitting."); return; }
  const button = $("#submit-button");
  button.disabled = true;
  try {
    const job = await api("/jobs", { method: "POST", body: { case: editor.caseObj, backend: $("#backend-select").value, tags: readTags() } });
    location.hash = `#/job/${job.id}`;
  } catch (e) {
    if (e.status === 422 && e.fields.length) showFieldErrors(e.fields);
    showBanner(e.status === 429 ? `Not queued: ${e.message}` : `Not submitted: ${e.message}`);
  } finally { button.disabled = !editor.valid; }
});

/* --------------------------------------------------- geometry preview ---- */
function sideView(v, dim) { return dim === 3 ? [v[0], v[2]] : [v[0], v[1]]; }
function shapeOutline(shape, dim) {
  if (shape.type === "polygon") return shape.vertices.map(v => sideView(v, 2));
  const [x0, z0] = sideView(shape.min, dim), [x1, z1] = sideView(shape.max, dim);
  return [[x0, z0], [x1, z0], [x1, z1], [x0, z1]];
}
function tankWalls(tank, dim, t) {
  const [x0, z0] = sideView(tank.min, dim), [x1, z1] = sideView(tank.max, dim);
  const open = new Set(tank.open || ["top"]);
  const rects = [];
  if (!open.has("left")) rects.push([x0 - t, z0 - t, x0, z1 + t]);
  if (!open.has("right")) rects.push([x1, z0 - t, x1 + t, z1 + t]);
  if (!open.has("bottom")) rects.push([x0 - t, z0 - t, x1 + t, z0]);
  if (!open.has("top")) rects.push([x0 - t, z1, x1 + t, z1 + t]);
  return rects.map(([a, b, c, d]) => [[a, b], [c, b], [c, d], [a, d]]);
}
function drawPreview(c) {
  const canvas = $("#preview");
  const ctx = fitCanvas(canvas);
  const W = canvas.clientWidth, H = canvas.clientHeight;
  ctx.clearRect(0, 0, W, H);
  const geo = c.geometry || {}, dim = c.dimension === 3 ? 3 : 2;
  const dp = Number(getPath(c, "resolution.dp")) || 0.02, hdp = Number(getPath(c, "resolution.h_over_dp")) || 2;
  const t = Math.ceil(2 * hdp - 1e-9) * dp;
  const polys = [];
  try {
    for (const f of geo.fluid || []) polys.push(["fluid", shapeOutline(f, dim)]);
    for (const s of geo.solids || []) {
      if (s.type === "tank") tankWalls(s, dim, t).forEach(p => polys.push(["solid", p]));
      else polys.push(["solid", shapeOutline(s, dim)]);
    }
  } catch { $("#preview-note").textContent = "the geometry is incomplete"; return; }
  const pts = polys.flatMap(p => p[1]);
  if (c.domain && c.domain.min && c.domain.max) { pts.push(sideView(c.domain.min, dim), sideView(c.domain.max, dim)); }
  if (!pts.length || pts.some(p => !p.every(Number.isFinite))) { $("#preview-note").textContent = "nothing to draw yet"; return; }
  $("#preview-note").textContent = dim === 3 ? "side view (x, z)" : "x, z";
  const xs = pts.map(p => p[0]), zs = pts.map(p => p[1]);
  const [xmin, xmax, zmin, zmax] = [Math.min(...xs), Math.max(...xs), Math.min(...zs), Math.max(...zs)];
  const { X, Z, s } = fitView(W, H, [xmin, xmax, zmin, zmax], 18);
  const colors = { fluid: "rgba(47,129,247,.55)", solid: "#8c959f" };
  for (const [kind, poly] of polys) {
    ctx.beginPath();
    poly.forEach(([x, z], i) => (i ? ctx.lineTo(X(x), Z(z)) : ctx.moveTo(X(x), Z(z))));
    ctx.closePath(); ctx.fillStyle = colors[kind]; ctx.fill();
  }
  if (c.domain && c.domain.min) {
    const [a, b] = sideView(c.domain.min, dim), [d, e] = sideView(c.domain.max, dim);
    ctx.setLineDash([4, 4]); ctx.strokeStyle = "#5f6b78"; ctx.strokeRect(X(a), Z(e), (d - a) * s, (e - b) * s); ctx.setLineDash([]);
  }
  for (const p of c.probes || []) {
    if (!Array.isArray(p.position)) continue;
    if (p.type === "water_height") {
      ctx.strokeStyle = "#8250df"; ctx.lineWidth = 2;
      ctx.beginPath(); ctx.moveTo(X(p.position[0]), Z(zmin)); ctx.lineTo(X(p.position[0]), Z(zmax)); ctx.stroke(); ctx.lineWidth = 1;
    } else if (p.type === "pressure") {
      const [x, z] = sideView(p.position, dim);
      ctx.fillStyle = "#d1242f"; ctx.beginPath(); ctx.arc(X(x), Z(z), 4, 0, 2 * Math.PI); ctx.fill();
    }
  }
}
function fitCanvas(canvas) {
  const ratio = window.devicePixelRatio || 1, w = canvas.clientWidth, h = canvas.clientHeight;
  if (canvas.width !== Math.round(w * ratio)) { canvas.width = Math.round(w * ratio); canvas.height = Math.round(h * ratio); }
  const ctx = canvas.getContext("2d");
  ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
  return ctx;
}
/* Map model (x, z) in [xmin, xmax] x [zmin, zmax] onto a W x H canvas, centred, equal scales. */
function fitView(W, H, [xmin, xmax, zmin, zmax], pad) {
  const s = Math.min((W - 2 * pad) / (xmax - xmin || 1), (H - 2 * pad) / (zmax - zmin || 1));
  const ox = pad + ((W - 2 * pad) - s * (xmax - xmin)) / 2, oz = H - pad - ((H - 2 * pad) - s * (zmax - zmin)) / 2;
  return { X: x => ox + (x - xmin) * s, Z: z => oz - (z - zmin) * s, s };
}
window.addEventListener("resize", () => { if (!$("#view-submit").hidden && editor.caseObj.dimension !== 3) drawPreview(editor.caseObj); });

/* A 3D case gets the rotatable preview (preview3d.js, three.js) fed by POST /cases/scene as the
   case changes (debounced); a 2D case, or a browser without WebGL, the side view above. */
const preview3d = { timer: null, seq: 0, abort: null,
  ready: new Promise(resolve => {
    if (window.sphPreview3d) resolve(window.sphPreview3d);
    else window.addEventListener("sph-preview3d", () => resolve(window.sphPreview3d), { once: true });
  }) };
function showPreviewKind(three) {
  $("#preview").hidden = three;
  $("#preview3d").hidden = !three;
  $("#legend-3d").hidden = !three;
}
function updatePreview(obj) {
  clearTimeout(preview3d.timer);
  if (obj.dimension !== 3) { showPreviewKind(false); drawPreview(obj); return; }
  if ($("#preview3d").hidden) drawPreview(obj);      // the side view until the 3D scene arrives
  preview3d.timer = setTimeout(() => loadScene(obj), 400);
}
async function loadScene(obj) {
  const seq = ++preview3d.seq;
  preview3d.abort?.abort();
  preview3d.abort = new AbortController();
  try {
    const scene = await api("/cases/scene", { method: "POST", body: { case: obj }, signal: preview3d.abort.signal });
    const viewer = await preview3d.ready;
    if (seq !== preview3d.seq) return;
    showPreviewKind(true);
    if (!viewer.show(scene)) { showPreviewKind(false); drawPreview(obj); $("#preview-note").textContent = "side view (x, z): this browser has no WebGL for the 3D view"; return; }
    const big = scene.shapes.filter(s => s.decimated).map(s => `${s.name}: ${s.decimated.triangles.toLocaleString("en")} triangles shown as ${s.decimated.sent.toLocaleString("en")}`);
    $("#preview-note").textContent = ["3D view (z up)", ...big].join(" · ");
  } catch (e) {
    if (e.name === "AbortError" || seq !== preview3d.seq) return;
    $("#preview-note").textContent = e.status === 422 ? `the geometry cannot be drawn yet: ${e.message}` : "the 3D preview is unavailable";
    if (e.status !== 422) reportError(e);
  }
}

/* Attach a mesh file (.stl, .obj) to a mesh shape, or to a new solid: the browser reads the file
   and puts its bytes, base64-encoded, in the shape's data (the API never reads paths). */
function meshShapes(obj) {
  const geo = obj.geometry || {}, out = [];
  for (const group of ["solids", "fluid"]) (geo[group] || []).forEach((s, i) => { if (s && s.type === "mesh") out.push([group, i, s]); });
  return out;
}
function updateMeshTargets(obj) {
  $("#mesh-row").hidden = obj.dimension !== 3;
  const sel = $("#mesh-target"), keep = sel.value;
  sel.replaceChildren(el("option", { value: "new" }, "a new solid"),
    ...meshShapes(obj).map(([g, i, s]) => el("option", { value: `${g}.${i}` }, `${g}[${i}]${s.name ? ` (${s.name})` : ""}`)));
  sel.value = [...sel.options].some(o => o.value === keep) ? keep : "new";
}
function toBase64(bytes) {
  let bin = "";
  for (let i = 0; i < bytes.length; i += 0x8000) bin += String.fromCharCode.apply(null, bytes.subarray(i, i + 0x8000));
  return btoa(bin);
}
$("#mesh-target").addEventListener("change", ev => {
  const [g, i] = ev.target.value.split(".");
  const s = g !== "new" && editor.caseObj.geometry?.[g]?.[Number(i)];
  if (s && s.units) $("#mesh-units").value = s.units;
});
$("#mesh-file").addEventListener("change", async ev => {
  const file = ev.target.files[0];
  if (!file) return;
  try {
    const data = toBase64(new Uint8Array(await file.arrayBuffer()));
    const format = file.name.toLowerCase().endsWith(".obj") ? "obj" : "stl";
    const obj = structuredClone(editor.caseObj);
    obj.geometry = obj.geometry || {};
    const target = $("#mesh-target").value, units = $("#mesh-units").value;
    let where;
    if (target === "new") {
      obj.geometry.solids = obj.geometry.solids || [];
      const name = file.name.replace(/\.[^.]*$/, "").replace(/[^A-Za-z0-9_.-]+/g, "_") || "mesh";
      obj.geometry.solids.push({ type: "mesh", name, format, units, data });
      where = `solids[${obj.geometry.solids.length - 1}]`;
    } else {
      const [g, i] = target.split(".");
      const s = obj.geometry[g][Number(i)];
      delete s.file;
      Object.assign(s, { data, format, units });
      where = `${g}[${i}]`;
    }
    setCase(obj);
    $("#mesh-target").value = where.replace(/\[(\d+)\]/, ".$1");
    showBanner(`Attached ${file.name} (${fmt(file.size / 1024, 3)} KiB, ${units}) to ${where}`, "info");
  } catch (e) { showBanner(`Could not read ${file.name}: ${e.message}`); }
  ev.target.value = "";
});

/* --------------------------------------------------------------- jobs ---- */
function progressText(job) {
  const p = job.progress;
  return `${fmt(p.time, 3)} / ${fmt(p.t_end, 3)} s · ${p.steps.toLocaleString("en")} steps`;
}
const eta = s => (s === null || s === undefined) ? "–" : s < 90 ? `${Math.round(s)} s` : `${Math.round(s / 60)} min`;
function jobActions(job, onChange) {
  const box = el("div", { class: "actions" });
  if (!TERMINAL.has(job.status)) {
    box.append(el("button", { type: "button", class: "small danger", "data-action": "cancel", onclick: async () => {
      try { await api(`/jobs/${job.id}/cancel`, { method: "POST" }); onChange(); } catch (e) { reportError(e); }
    } }, "Cancel"));
  } else {
    box.append(el("button", { type: "button", class: "small", "data-action": "delete", onclick: async () => {
      if (!confirm(`Delete job ${job.name} and its files?`)) return;
      try { await api(`/jobs/${job.id}`, { method: "DELETE" }); onChange(); } catch (e) { reportError(e); }
    } }, "Delete"));
  }
  return box;
}
function tagBadges(tags) { return el("span", { class: "tags" }, ...(tags || []).map(t => el("span", { class: "tag" }, t))); }
function showJobs() {
  let stopped = false, timer;
  const refresh = async () => {
    try {
      const tag = $("#jobs-tag").value.trim();
      const page = await api(`/jobs?limit=100${tag ? `&tag=${encodeURIComponent(tag)}` : ""}`);
      if (stopped) return;
      $("#jobs-count").textContent = `${page.count} job${page.count === 1 ? "" : "s"}`;
      $("#jobs-empty").hidden = page.count > 0;
      $("#jobs-body").replaceChildren(...page.data.map(job => el("tr", { "data-job": job.id, "data-status": job.status },
        el("td", {}, el("a", { href: `#/job/${job.id}` }, job.name || job.id.slice(0, 8)), tagBadges(job.tags)),
        el("td", { class: "params", "data-testid": "job-changes" }, changesText(job.changes) || (job.preset ? "as the preset" : "")),
        el("td", {}, el("span", { class: `badge ${job.status}` }, job.status)),
        el("td", {}, el("div", { class: "progress" }, el("div", { style: `width:${(100 * job.progress.fraction).toFixed(1)}%` })),
          el("small", {}, progressText(job))),
        el("td", {}, job.status === "running" ? eta(job.progress.eta_s) : "–"),
        el("td", {}, new Date(job.created_at + "Z").toLocaleString()),
        el("td", {}, jobActions(job, refresh)))));
    } catch (e) { reportError(e); }
  };
  refresh();
  timer = setInterval(refresh, 1000);
  $("#jobs-tag").oninput = refresh;
  leaveView = () => { stopped = true; clearInterval(timer); };
}

/* ------------------------------------------------------------ one job ---- */
const PROBE_COLORS = ["#1f6feb", "#d1242f", "#1a7f37", "#8250df", "#9a6700", "#bf3989"];
/* A time plot; xRange [t0, t1] fixes the time axis (a live plot spans 0 to the end time). */
function makePlot(container, title, units, seriesLabels, { xRange, xLabel = "time [s]" } = {}) {
  const box = el("div", { class: "plot", "data-probe": title, "data-points": "0", "data-units": units }, el("h3", {}, title));
  container.append(box);
  const width = Math.max(box.clientWidth, 320);
  const plot = new uPlot({
    width, height: 220, legend: { show: seriesLabels.length > 1 },
    scales: { x: { time: false, ...(xRange ? { range: () => xRange } : {}) } },
    axes: [{ label: xLabel, size: 40 }, { label: units, size: 64 }],
    series: [{ label: "t [s]" }, ...seriesLabels.map((label, i) => ({ label, stroke: PROBE_COLORS[i % PROBE_COLORS.length], width: 1.5, spanGaps: true }))],
  }, [[], ...seriesLabels.map(() => [])], box);
  new ResizeObserver(() => { const w = Math.max(box.clientWidth, 320); if (Math.abs(w - plot.width) > 4) plot.setSize({ width: w, height: 220 }); }).observe(box);
  box.dataset.xmin = xRange ? xRange[0] : ""; box.dataset.xmax = xRange ? xRange[1] : "";
  return { box, plot };
}
const PROBE_UNITS = { pressure: "pressure [Pa]", wall_pressure: "wall pressure [Pa]", water_height: "water level [m]", kinetic_energy: "kinetic energy [J]", surge_front: "front position [m]" };

function showJob(id) {
  const ctrl = new AbortController();
  const state = { job: null, plots: {}, data: {}, frames: [], dirty: false, lastFrameFetch: 0 };
  leaveView = () => ctrl.abort();
  $("#plots").replaceChildren(); $("#downloads").replaceChildren(el("li", { class: "muted" }, "Files appear when the job ends."));
  $("#job-message").hidden = true; $("#job-timings").replaceChildren(); $("#frame-slider").max = 0; $("#frame-label").textContent = "";
  clearSnapshot();

  const render = job => {
    state.job = job;
    $("#job-title").textContent = job.name || job.id;
    const badge = $("#job-status"); badge.textContent = job.status; badge.className = `badge ${job.status}`;
    $("#job-progress").style.width = `${(100 * job.progress.fraction).toFixed(1)}%`;
    $("#job-progress-text").textContent = `${progressText(job)} · ${job.progress.particles.toLocaleString("en")} particles` +
      (job.status === "running" ? ` · ETA ${eta(job.progress.eta_s)}` : "") + (job.attempts > 1 ? ` · attempt ${job.attempts}` : "");
    const msg = $("#job-message");
    msg.hidden = !job.message; msg.textContent = job.verdict ? `${job.verdict}: ${job.message}` : job.message;
    msg.className = `message ${job.status === "failed" ? "failed" : ""}`;
    const t = job.timings || {};
    const items = [["backend", t.device || job.backend], ["wall time", t.wall_time_s && `${fmt(t.wall_time_s, 3)} s`],
      ["compile", t.compile_time_s !== undefined && `${fmt(t.compile_time_s, 3)} s`], ["steps", t.steps],
      ["particle-steps/s", t.particle_steps_per_s && fmt(t.particle_steps_per_s, 3)], ["excluded", t.n_excluded]];
    $("#job-timings").replaceChildren(...items.filter(([, v]) => v !== undefined && v !== null && v !== false)
      .map(([k, v]) => el("div", {}, el("dt", {}, k), el("dd", {}, typeof v === "number" ? v.toLocaleString("en") : v))));
    renderParams(job);
    $("#job-actions").replaceChildren(jobActions(job, refreshJob), continueActions(job));
    if (TERMINAL.has(job.status)) loadDownloads(job).catch(reportError);
  };
  const refreshJob = () => api(`/jobs/${id}`, { signal: ctrl.signal }).then(render).catch(reportError);

  const ensurePlot = (name, units) => {
    if (!state.plots[name]) {
      state.plots[name] = makePlot($("#plots"), name, units, [name], { xRange: [0, state.job.progress.t_end] });
      state.data[name] = [[], []];
    }
    return state.plots[name];
  };
  /* Every probe's series so far (a continuation's include its parent's up to the checkpoint). */
  const loadSeries = async () => {
    const series = await api(`/jobs/${id}/probes`, { signal: ctrl.signal });
    for (const [name, s] of Object.entries(series)) {
      ensurePlot(name, PROBE_UNITS[s.type] ? `${PROBE_UNITS[s.type].split(" [")[0]} [${s.units}]` : s.units);
      if (s.time.length >= state.data[name][0].length) state.data[name] = [s.time, s.value];
    }
    flush();
  };
  const flush = () => {
    state.dirty = false;
    for (const [name, p] of Object.entries(state.plots)) {
      p.plot.setData(state.data[name]);
      p.box.dataset.points = String(state.data[name][0].length);
    }
  };

  (async () => {
    try {
      render(await api(`/jobs/${id}`, { signal: ctrl.signal }));
      await loadSeries();
      await followEvents(id, (kind, data) => {
        if (kind === "probe") {
          const d = state.data[data.probe] || (ensurePlot(data.probe, ""), state.data[data.probe]);
          if (data.index === d[0].length) { d[0].push(data.t); d[1].push(data.value); }
          // A continuation's stream starts after its parent's samples: fetch those first.
          else if (data.index > d[0].length && !state.resyncing) {
            state.resyncing = true;
            loadSeries().catch(reportError).finally(() => { state.resyncing = false; });
          }
          if (!state.dirty) { state.dirty = true; requestAnimationFrame(flush); }
        } else if (TERMINAL.has(state.job?.status)) {
          // a finished job's replayed history: its final state is already shown
        } else if (kind === "status") {
          refreshJob();
        } else if (kind === "progress" && state.job) {
          state.job.progress = { ...state.job.progress, time: data.time, steps: data.steps, eta_s: data.eta_s,
            fraction: Math.min(data.time / data.t_end, 1) };
          if (state.job.status === "queued") state.job.status = "running";
          render(state.job);
        } else if (kind === "frame") {
          onFrame();
        }
      }, ctrl.signal);
      refreshJob();
      onFrame(true);
    } catch (e) { reportError(e); }
  })();

  /* Particles: the latest frame while running (at most once a second), any frame by the slider. */
  const onFrame = async (force = false) => {
    const now = performance.now();
    if (!force && now - state.lastFrameFetch < 1000) return;
    state.lastFrameFetch = now;
    try {
      const frames = await api(`/jobs/${id}/frames`, { signal: ctrl.signal });
      const slider = $("#frame-slider");
      const atEnd = Number(slider.value) >= state.frames.length - 1;
      state.frames = frames;
      slider.max = Math.max(frames.length - 1, 0);
      if (atEnd && frames.length) { slider.value = frames.length - 1; drawFrame(); }
    } catch (e) { reportError(e); }
  };
  const drawFrame = async () => {
    const f = state.frames[Number($("#frame-slider").value)];
    if (!f) return;
    $("#frame-label").textContent = `t = ${fmt(f.time, 4)} s`;
    try {
      const frame = await api(`/jobs/${id}/frames/${f.index}?field=${$("#frame-field").value}`, { signal: ctrl.signal });
      drawSnapshot(frame);
    } catch (e) { reportError(e); }
  };
  $("#frame-slider").oninput = drawFrame;
  $("#frame-field").onchange = drawFrame;
  /* Play: one frame every 200 ms from the slider's place (from the start at the end). */
  const play = $("#frame-play");
  let playing = null;
  const stop = () => { clearInterval(playing); playing = null; play.textContent = "▶ Play"; play.dataset.playing = "no"; };
  stop();
  play.onclick = () => {
    if (playing) { stop(); return; }
    const slider = $("#frame-slider");
    if (Number(slider.value) >= Number(slider.max)) slider.value = 0;
    play.textContent = "❚❚ Pause"; play.dataset.playing = "yes"; drawFrame();
    playing = setInterval(() => {
      if (Number(slider.value) >= Number(slider.max)) { stop(); return; }
      slider.value = Number(slider.value) + 1; drawFrame();
    }, 200);
  };
  const leave = leaveView;
  leaveView = () => { stop(); leave(); };
}

function renderParams(job) {
  const bits = [];
  bits.push(job.preset ? `preset ${job.preset}${Object.keys(job.changes).length ? `, changed: ${changesText(job.changes)}` : ", unchanged"}` : "own case");
  if (job.parent_id) bits.push(el("span", {}, `${job.continuation} of `, el("a", { href: `#/job/${job.parent_id}`, "data-testid": "parent-link" }, job.parent_id.slice(0, 8))));
  if (job.queue_position) bits.push(`queued: position ${job.queue_position} on ${job.queue}`);
  if (job.estimate && !TERMINAL.has(job.status)) {
    const w = job.estimate.workers[job.queue === "gpu" ? "gpu" : "cpu"];
    bits.push(`estimated run ${duration(w && w.run_s)}`);
  }
  if (job.storage_bytes) bits.push(`${fmt(job.storage_bytes / 2 ** 20, 3)} MiB stored`);
  const box = $("#job-params");
  box.replaceChildren();
  bits.forEach((b, i) => { if (i) box.append(" · "); box.append(b); });
  box.append(" ", tagBadges(job.tags));
}
function continueActions(job) {
  const box = el("div", { class: "actions" });
  if (!TERMINAL.has(job.status)) return box;
  const input = el("input", { type: "number", step: "any", min: "0", "aria-label": "new end time", id: "extend-end",
    placeholder: `end > ${fmt(job.progress.time)} s`, style: "width:9em" });
  const go = async (path, body) => {
    try { const child = await api(path, { method: "POST", body }); location.hash = `#/job/${child.id}`; }
    catch (e) { reportError(e); }
  };
  box.append(input, el("button", { type: "button", class: "small", "data-action": "extend", onclick: () => {
    const t = Number(input.value);
    if (!input.value || !Number.isFinite(t)) { showBanner("Give the new end time in seconds."); return; }
    go(`/jobs/${job.id}/extend`, { t_end: t });
  } }, "Extend to end time"));
  if (job.status !== "succeeded") box.append(el("button", { type: "button", class: "small", "data-action": "restart",
    onclick: () => go(`/jobs/${job.id}/restart`) }, "Restart from checkpoint"));
  return box;
}

async function loadDownloads(job) {
  const files = await api(`/jobs/${job.id}/files`);
  const labels = { "result.h5": "Results (HDF5)", "vtk.zip": "VTK frames (zip, with .pvd)", "probes.csv": "Probe series (CSV)",
    "report.json": "Run report (JSON)", "case.json": "Case (JSON)" };
  $("#downloads").replaceChildren(...files.map(f => el("li", {},
    el("a", { href: "#", "data-file": f.name, onclick: ev => { ev.preventDefault();
      download(f.url.replace(API, ""), `${job.name || "job"}-${job.id.slice(0, 8)}-${f.name}`).catch(reportError); } }, labels[f.name] || f.name),
    el("small", {}, f.size === null ? "built on request" : `${fmt(f.size / 1024, 3)} KiB`))));
}

/* Viridis, sampled at five stops and interpolated. */
const VIRIDIS = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
function viridis(u) {
  const x = Math.min(Math.max(u, 0), 1) * (VIRIDIS.length - 1), i = Math.min(Math.floor(x), VIRIDIS.length - 2), f = x - i;
  const c = VIRIDIS[i].map((a, k) => Math.round(a + f * (VIRIDIS[i + 1][k] - a)));
  return `rgb(${c[0]},${c[1]},${c[2]})`;
}
function clearSnapshot() {
  const canvas = $("#snapshot"); const ctx = fitCanvas(canvas);
  ctx.clearRect(0, 0, canvas.clientWidth, canvas.clientHeight);
  $("#cb-min").textContent = ""; $("#cb-max").textContent = "";
}
function drawSnapshot(frame) {
  const canvas = $("#snapshot"), ctx = fitCanvas(canvas), W = canvas.clientWidth, H = canvas.clientHeight;
  ctx.clearRect(0, 0, W, H);
  const n = frame.x.length;
  if (!n) return;
  let [xmin, xmax, zmin, zmax] = [Infinity, -Infinity, Infinity, -Infinity];
  let vmin = Infinity, vmax = -Infinity;
  for (let i = 0; i < n; i++) {
    xmin = Math.min(xmin, frame.x[i]); xmax = Math.max(xmax, frame.x[i]); zmin = Math.min(zmin, frame.z[i]); zmax = Math.max(zmax, frame.z[i]);
    if (frame.kind[i] === 1) { vmin = Math.min(vmin, frame.value[i]); vmax = Math.max(vmax, frame.value[i]); }
  }
  if (!Number.isFinite(vmin)) { vmin = 0; vmax = 1; }
  const { X, Z, s } = fitView(W, H, [xmin, xmax, zmin, zmax], 44);
  const r = Math.max(1.2, Math.min(4, s * (frame.dp || (xmax - xmin) / Math.sqrt(n)) * 0.5));
  for (let i = 0; i < n; i++) {
    ctx.fillStyle = frame.kind[i] === 1 ? viridis((frame.value[i] - vmin) / (vmax - vmin || 1)) : "#b1bac4";
    ctx.fillRect(X(frame.x[i]) - r, Z(frame.z[i]) - r, 2 * r, 2 * r);
  }
  drawAxes(ctx, X, Z, [xmin, xmax, zmin, zmax], frame.dimension === 3 ? "side view: x [m]" : "x [m]", "z [m]");
  const unit = { pressure: "Pa", density: "kg/m³", speed: "m/s" }[frame.field];
  $("#cb-min").textContent = `${fmt(vmin, 3)} ${unit}`; $("#cb-max").textContent = `${fmt(vmax, 3)} ${unit}`;
}

/* Axes in metres along the bottom and left of the particles, with ticks at round steps. */
function niceStep(span) {
  const raw = span / 5, p = 10 ** Math.floor(Math.log10(raw)), m = raw / p;
  return (m < 1.5 ? 1 : m < 3.5 ? 2 : m < 7.5 ? 5 : 10) * p;
}
function drawAxes(ctx, X, Z, [xmin, xmax, zmin, zmax], xLabel, zLabel) {
  ctx.strokeStyle = "#5f6b78"; ctx.fillStyle = "#5f6b78"; ctx.lineWidth = 1; ctx.font = "11px system-ui, sans-serif";
  const y0 = Z(zmin) + 8, x0 = X(xmin) - 8;
  ctx.beginPath(); ctx.moveTo(X(xmin), y0); ctx.lineTo(X(xmax), y0); ctx.moveTo(x0, Z(zmin)); ctx.lineTo(x0, Z(zmax)); ctx.stroke();
  const sx = niceStep(xmax - xmin || 1), sz = niceStep(zmax - zmin || 1);
  ctx.textAlign = "center"; ctx.textBaseline = "top";
  for (let v = Math.ceil(xmin / sx) * sx; v <= xmax + 1e-9; v += sx) {
    ctx.beginPath(); ctx.moveTo(X(v), y0); ctx.lineTo(X(v), y0 + 4); ctx.stroke(); ctx.fillText(fmt(v, 3), X(v), y0 + 5);
  }
  ctx.fillText(xLabel, (X(xmin) + X(xmax)) / 2, y0 + 18);
  ctx.textAlign = "right"; ctx.textBaseline = "middle";
  for (let v = Math.ceil(zmin / sz) * sz; v <= zmax + 1e-9; v += sz) {
    ctx.beginPath(); ctx.moveTo(x0, Z(v)); ctx.lineTo(x0 - 4, Z(v)); ctx.stroke(); ctx.fillText(fmt(v, 3), x0 - 6, Z(v));
  }
  ctx.save(); ctx.translate(10, (Z(zmin) + Z(zmax)) / 2); ctx.rotate(-Math.PI / 2); ctx.textAlign = "center"; ctx.fillText(zLabel, 0, 0); ctx.restore();
  $("#snapshot").dataset.axes = `${xLabel}|${zLabel}|${fmt(sx, 3)}`;
}

/* ------------------------------------------------------------ compare ---- */
const compareState = { probesByJob: {}, references: [], order: [] };
async function showCompare() {
  try {
    const [page, refs] = await Promise.all([api("/jobs?limit=100&status=succeeded"), api("/references")]);
    compareState.references = refs;
    compareState.order = [];
    $("#compare-jobs").replaceChildren(...(page.data.length ? page.data.map(job => el("li", {},
      el("label", {}, el("input", { type: "checkbox", value: job.id, "data-name": job.name, onchange: ev => {
          compareState.order = compareState.order.filter(id => id !== job.id);
          if (ev.target.checked) compareState.order.push(job.id);   // the first checked is the base
          updateProbeChoices();
        } }),
        `${job.name} · ${job.id.slice(0, 8)}${job.changes && Object.keys(job.changes).length ? ` · ${changesText(job.changes)}` : ""} · ${new Date(job.created_at + "Z").toLocaleString()}`,
        tagBadges(job.tags))))
      : [el("li", { class: "muted" }, "No finished jobs yet.")]));
    const refSel = $("#compare-reference");
    refSel.replaceChildren(el("option", { value: "" }, "none"), ...refs.map(r => el("option", { value: r.name }, r.title)));
    updateProbeChoices();
  } catch (e) { reportError(e); }
}
async function updateProbeChoices() {
  const names = new Set();
  for (const id of compareState.order) {
    if (!compareState.probesByJob[id]) compareState.probesByJob[id] = Object.keys(await api(`/jobs/${id}/probes`).catch(() => ({})));
    compareState.probesByJob[id].forEach(n => names.add(n));
  }
  const ref = compareState.references.find(r => r.name === $("#compare-reference").value);
  if (ref) Object.keys(ref.series).forEach(n => names.add(n));
  const sel = $("#compare-probe"), keep = sel.value;
  sel.replaceChildren(...[...names].sort().map(n => el("option", { value: n }, n)));
  if (names.has(keep)) sel.value = keep;
}
function clearCompare() {
  $("#compare-body").replaceChildren(); $("#compare-plot").replaceChildren(); $("#compare-base").textContent = "";
  $("#compare-note").hidden = true;
}
function compareLabel(s) { return s.changes && Object.keys(s.changes).length ? `${s.label} (${changesText(s.changes)})` : s.label; }
$("#compare-reference").addEventListener("change", updateProbeChoices);
$("#compare-button").addEventListener("click", async () => {
  clearCompare();
  const ids = compareState.order;
  if (!ids.length) { showBanner("Pick at least one job to compare."); return; }
  const q = new URLSearchParams();
  ids.forEach(id => q.append("job", id));
  q.set("probe", $("#compare-probe").value);
  if ($("#compare-reference").value) q.set("reference", $("#compare-reference").value);
  try {
    const res = await api(`/compare?${q}`);
    const vu = res.value_units, tu = res.time_units;
    $("#compare-base").textContent = `Differences against ${res.base}, on its sampling times where the series overlap; values in ${vu}, times in ${tu}.`;
    $("#compare-head").replaceChildren(el("tr", {}, ...["Series", "Samples", `Peak [${vu}]`, `Peak time [${tu}]`, `RMS diff. [${vu}]`,
      `Peak diff. [${vu}]`, `Peak-time diff. [${tu}]`].map(h => el("th", {}, h))));
    $("#compare-body").replaceChildren(...res.series.map(s => el("tr", {},
      el("td", {}, compareLabel(s)), el("td", { class: "num" }, s.samples), el("td", { class: "num" }, fmt(s.peak)),
      el("td", { class: "num" }, fmt(s.peak_time)), el("td", { class: "num" }, s.label === res.base ? "base" : fmt(s.rms_difference)),
      el("td", { class: "num" }, s.label === res.base ? "" : fmt(s.peak_difference)),
      el("td", { class: "num" }, s.label === res.base ? "" : fmt(s.peak_time_difference)))));
    if (res.note) {
      const note = $("#compare-note");
      note.textContent = `Nothing to plot: ${res.note}.`; note.hidden = false;
      return;
    }
    const { plot } = makePlot($("#compare-plot"), `${res.probe}: ${res.series.length} series`, vu, res.series.map(compareLabel), { xLabel: tu });
    plot.setData([res.time, ...res.series.map(s => s.values)]);
  } catch (e) { clearCompare(); reportError(e); }
});

/* ------------------------------------------------------------- tokens ---- */
async function showTokens() {
  try {
    const me = await api("/me");
    $("#me-summary").textContent = `signed in as ${me.name}${me.is_admin ? " (admin)" : ""} · ${fmt(me.used_bytes / 2 ** 20, 3)} MiB of ${fmt(me.quota_bytes / 2 ** 30, 3)} GiB used`;
    $("#token-user").hidden = !me.is_admin; $("#tokens-all-label").hidden = !me.is_admin;
    const list = await api(`/tokens${me.is_admin && $("#tokens-all").checked ? "?all=true" : ""}`);
    const when = d => d ? new Date(d + "Z").toLocaleString() : "never";
    $("#tokens-body").replaceChildren(...list.map(t => el("tr", { "data-token": t.id },
      el("td", {}, t.user), el("td", {}, t.label || "–"), el("td", {}, when(t.created_at)), el("td", {}, when(t.last_used_at)),
      el("td", {}, t.revoked ? "revoked" : "active"),
      el("td", {}, t.revoked ? "" : el("button", { type: "button", class: "small danger", "data-action": "revoke", onclick: async () => {
        try { await api(`/tokens/${t.id}`, { method: "DELETE" }); showTokens(); } catch (e) { reportError(e); }
      } }, "Revoke")))));
  } catch (e) { reportError(e); }
}
$("#tokens-all").addEventListener("change", showTokens);
$("#token-create").addEventListener("submit", async ev => {
  ev.preventDefault();
  const body = { label: $("#token-label").value.trim() };
  if (!$("#token-user").hidden && $("#token-user").value.trim()) body.user = $("#token-user").value.trim();
  try {
    const t = await api("/tokens", { method: "POST", body });
    const box = $("#token-new");
    box.replaceChildren(`New token for ${t.user} (shown once): `, el("code", { "data-testid": "token-value" }, t.token));
    box.hidden = false;
    showTokens();
  } catch (e) { reportError(e); }
});

/* Once every script has registered its views (studies.js runs after this file). */
document.addEventListener("DOMContentLoaded", route);
